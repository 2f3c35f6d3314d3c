//! A rigorous two-sided enclosure of the optimal value, proved independently of the
//! tolerance check of [`solve`](super::solve) — after Jansson, Chaykin and Keil ("Rigorous
//! error bounds for the optimal value in semidefinite programming", SIAM J. Numer. Anal.
//! 46(1), 2007), without interval arithmetic: every rounding error is bounded a priori
//! (the private `rigorous` module). Nothing here uses the solver's data, only the file's entries and the
//! returned numbers.
//!
//! * **Upper bound** `cᵀx` (rounded up) from a point `x` whose `X(x) = Σ xᵢ Fᵢ − F₀` is *proved*
//!   positive semidefinite, block by block: the assembly error of `X(x)` (`γ_{m+1} Σ|xᵢ||Fᵢ|`
//!   entrywise) and the factorization's are both subtracted from the proved smallest
//!   eigenvalue. No tolerance: the bound is `min cᵀx ≤ cᵀx`. Candidates: the returned points,
//!   the same moved along a direction `d` with `Σ dᵢ Fᵢ` proved positive definite when there is
//!   one (the least-squares fit of `I` in their span, when it is definite), and blends (below).
//! * **Lower bound** `tr(F₀ Y*)` (rounded down) from a `Y*` that is proved dual feasible
//!   *exactly*: the returned `Y` is moved onto `tr(Fᵢ Y) = cᵢ` by two least-squares steps
//!   `Y ← Y + Σ wᵢ Fᵢ`, `G w = c − tr(F Y)` with the Gram matrix `Gᵢⱼ = tr(Fᵢ Fⱼ)`, giving `Y₁`.
//!   The exact `Y* = Y₁ + Σ δᵢ Fᵢ` with `G δ = c − tr(F Y₁)` satisfies every equality; its size
//!   is bounded by `‖δ‖₂ ≤ ‖c − tr(F Y₁)‖₂ / λ_min(G)` (residual with its rounding bound, `λ_min(G)`
//!   proved), so `λ_min(Y*_b) ≥ λ_min(Y₁_b) − ‖δ‖₂ (Σᵢ ‖Fᵢ_b‖_F²)^½` and
//!   `tr(F₀ Y*) ≥ tr(F₀ Y₁) − ‖F₀‖_F ‖δ‖₂ (Σᵢ ‖Fᵢ‖_F²)^½`. If every block is proved `⪰ 0`, weak
//!   duality gives `tr(F₀ Y*) ≤ max tr(F₀ Y) ≤ min cᵀx`.
//! * **Perturbed problems**, when the returned points sit on the boundary of the cone (a point
//!   of an interior-point method is feasible only to its tolerance): the same SDP with
//!   `X(x) ⪰ η I` (`F₀ + η I`) has points strictly inside the original cone, and the one with
//!   `Y ⪰ η I` (`Y = Y' + η I`, `cᵢ − η tr(Fᵢ)`) dual points strictly inside, whose margin `η`
//!   absorbs the projection. The enclosure loses about `η` times the trace of the other side's
//!   solution, so `η` is tried from small to large ([`PERTURBATIONS`], relative to the data).
//! * **Blends**: `λ_min` is concave, so a returned point with deficit `ε` blended with a proved
//!   feasible one of margin `μ`, `(1 − θ) x + θ x_f` with `θ` just above `ε / (ε + μ)`, is
//!   feasible while its objective stays near the returned one; the blend is proved afresh.
//! * **No strictly feasible point**: when one side of the SDP has none (the dual of most of
//!   SDPLIB's H∞ problems, and of gpp100), its perturbed problems are infeasible and that side
//!   stays unproved: a floating-point point cannot be proved to lie in a face of the cone
//!   unless the face is exact in the data. The [`ConditionalLower`] bound is then reported,
//!   under its stated a-priori assumption, and never as proved.

use super::rigorous::{gamma, inflate, proved_lambda_min, U};
use super::solve::{BlockValue, OptimalityCheck};
use super::{Block, Entry, SdpaProblem};
use crate::error::Result;
use crate::solve::SolverSettings;
use nalgebra::{DMatrix, DVector};
use std::collections::BTreeMap;

/// The relative sizes `η / (1 + max|data|)` of the perturbed problems, tried in this order
/// (from 1e-9 to 1e-2 in steps of √10: the enclosure's loss grows with `η`, so the first `η`
/// that works is kept).
pub const PERTURBATIONS: [f64; 15] =
    [1e-9, 3.16e-9, 1e-8, 3.16e-8, 1e-7, 3.16e-7, 1e-6, 3.16e-6, 1e-5, 3.16e-5, 1e-4, 3.16e-4, 1e-3, 3.16e-3, 1e-2];

/// Which point a proved bound comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BoundSource {
    /// A point of the solve of the problem itself (index into [`super::SdpaSolution::routes`],
    /// whose first entries are the solver's points).
    Route(usize),
    /// The point of the perturbed problem with this `η` (module docs).
    Perturbed {
        /// The absolute perturbation `η` (a [`PERTURBATIONS`] entry times the data's scale).
        eta: f64,
    },
    /// `(1 − weight)` times the point of route `route` plus `weight` times the proved feasible
    /// point found before (module docs).
    Blend {
        /// Index of the blended route's point (as in [`BoundSource::Route`]).
        route: usize,
        /// The weight `θ ∈ (0, 1]` of the proved feasible point.
        weight: f64,
    },
    /// The facially reduced problem's proved bound ([`super::facial`]), which holds for this
    /// problem: the reduced dual feasible set is this one's, exactly.
    Reduced {
        /// The constraint that exposed the face ([`super::DataFace::constraint`], 1-based).
        constraint: usize,
    },
}

/// A proved upper bound `min cᵀx ≤ value`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProvedUpper {
    /// `cᵀx` at the proved feasible point, rounded up.
    pub value: f64,
    /// Proved smallest eigenvalue of `X(x)` over the blocks (≥ 0).
    pub min_eig: f64,
    /// The point the bound comes from.
    pub source: BoundSource,
}

/// A proved lower bound `value ≤ max tr(F₀ Y) ≤ min cᵀx`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProvedLower {
    /// The proved lower bound on `tr(F₀ Y*)`, rounded down.
    pub value: f64,
    /// Proved smallest eigenvalue of the exactly feasible `Y*` (≥ 0).
    pub min_eig: f64,
    /// The bound on `‖δ‖₂`, the distance of the computed `Y₁` to `Y*` in the weights of `Fᵢ`.
    pub correction: f64,
    /// The point the bound comes from.
    pub source: BoundSource,
}

/// A lower bound that holds under a stated a-priori assumption, as in Jansson, Chaykin and
/// Keil's bounds with user-given bounds on the primal solution: `value ≤ min cᵀx` **if** some
/// optimal `x*` has `tr X_b(x*) ≤ trace_bound[b]` for every block `b`. From an exactly
/// feasible but not proved semidefinite `Y*` (module docs): for such an `x*`,
/// `cᵀx* = tr(F₀ Y*) + tr(X(x*) Y*) ≥ tr(F₀ Y*) + Σ_b min(0, λ_min(Y*_b)) tr X_b(x*)`.
/// The assumed bound is [`A_PRIORI_TRACE_FACTOR`] times the traces at the solver's returned
/// points (at least 1), so it is an assumption read off the solver's near-optimal points, not a
/// proof; it is reported only when no proved lower bound exists, and never makes the outcome
/// `enclosed`.
#[derive(Clone, Debug, PartialEq)]
pub struct ConditionalLower {
    /// The bound: `value ≤ min cᵀx` under the assumption on `trace_bound`.
    pub value: f64,
    /// The assumed bound on `tr X_b(x*)` of each block `b`.
    pub trace_bound: Vec<f64>,
    /// The most negative proved eigenvalue bound of `Y*` over the blocks.
    pub min_eig: f64,
    /// The dual point the bound comes from.
    pub source: BoundSource,
}

/// The assumed trace bound of [`ConditionalLower`], relative to the feasible point's traces.
pub const A_PRIORI_TRACE_FACTOR: f64 = 10.0;

/// The exactly feasible `Y*` near a returned `Y`: a proved lower bound on `tr(F₀ Y*)` and on the
/// smallest eigenvalue of each block (module docs).
pub(super) struct ExactDual {
    pub(super) objective: f64,
    pub(super) block_min_eig: Vec<f64>,
    pub(super) correction: f64,
}

impl ExactDual {
    pub(super) fn min_eig(&self) -> f64 {
        self.block_min_eig.iter().copied().fold(f64::INFINITY, f64::min)
    }
}

/// Blend weights `θ` that make up a deficit `ε` from a margin `μ`: `θ = ε / (ε + μ)` would
/// just reach 0, so 1.1 and 2 times that (capped at 1) are tried, in this order; none when
/// there is no deficit.
fn blend_weights(deficit: f64, margin: f64) -> impl Iterator<Item = f64> {
    let base = if deficit > 0.0 && margin > 0.0 { deficit / (deficit + margin) } else { f64::NAN };
    [1.1, 2.0].into_iter().map(move |f| (f * base).min(1.0)).filter(|t| t.is_finite())
}

/// What was proved about the optimal value, independently of the solver.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Enclosure {
    /// The best proved lower bound, if any.
    pub lower: Option<ProvedLower>,
    /// The best proved upper bound, if any.
    pub upper: Option<ProvedUpper>,
    /// Reported only when `lower` is not proved.
    pub conditional_lower: Option<ConditionalLower>,
    /// The perturbed problems solved to get there.
    pub perturbed_solves: usize,
    /// `λ_min(G)` proved for the Gram matrix (`None`: the `Fᵢ` are not proved independent, and no
    /// lower bound can be proved this way).
    pub gram_min_eig: Option<f64>,
}

impl Enclosure {
    /// Both sides proved.
    pub fn two_sided(&self) -> bool {
        self.lower.is_some() && self.upper.is_some()
    }
    /// `upper − lower` when both are proved.
    pub fn width(&self) -> Option<f64> {
        Some(self.upper?.value - self.lower?.value)
    }

    /// Whether a tolerance check's objectives are consistent with the proved bounds, to its gap
    /// tolerance: `tr(F₀ Y) ≤ upper` and `cᵀx ≥ lower`.
    pub fn admits(&self, check: &OptimalityCheck) -> bool {
        let below_upper = self.upper.is_none_or(|u| check.dual_objective <= u.value + check.gap_tolerance);
        let above_lower = self.lower.is_none_or(|l| check.primal_objective >= l.value - check.gap_tolerance);
        below_upper && above_lower
    }

    /// The bounds of `other` where they are better (both are proved on the same problem), its
    /// route indices moved by `offset` (its points are appended after this one's).
    pub(super) fn merge(&mut self, other: Enclosure, offset: usize) {
        let shift = |s: BoundSource| match s {
            BoundSource::Route(k) => BoundSource::Route(k + offset),
            BoundSource::Blend { route, weight } => BoundSource::Blend { route: route + offset, weight },
            other => other,
        };
        if let Some(u) = other.upper.filter(|u| self.upper.is_none_or(|s| u.value < s.value)) {
            self.upper = Some(ProvedUpper { source: shift(u.source), ..u });
        }
        if let Some(l) = other.lower.filter(|l| self.lower.is_none_or(|s| l.value > s.value)) {
            self.lower = Some(ProvedLower { source: shift(l.source), ..l });
        }
        if self.lower.is_some() {
            self.conditional_lower = None;
        } else if let Some(c) = other.conditional_lower.filter(|c| self.conditional_lower.as_ref().is_none_or(|s| c.value > s.value)) {
            self.conditional_lower = Some(ConditionalLower { source: shift(c.source), ..c });
        }
        self.perturbed_solves += other.perturbed_solves;
    }

    /// Keeps the better upper bound; whether `candidate` was kept.
    fn consider_upper(&mut self, candidate: Option<ProvedUpper>) -> bool {
        let better = candidate.is_some_and(|c| self.upper.is_none_or(|u| c.value < u.value));
        if better {
            self.upper = candidate;
        }
        better
    }

    /// Keeps the better proved lower bound (and says whether `dual` gave it), or the better
    /// conditional one (`traces`: the feasible point's slack traces, if there is one).
    fn consider_dual(&mut self, dual: Option<ExactDual>, source: BoundSource, traces: Option<&[f64]>) -> bool {
        let Some(d) = dual else { return false };
        let min_eig = d.min_eig();
        if min_eig >= 0.0 {
            let better = self.lower.is_none_or(|l| d.objective > l.value);
            if better {
                self.lower = Some(ProvedLower { value: d.objective, min_eig, correction: d.correction, source });
            }
            return better;
        }
        let Some(traces) = traces else { return false };
        let trace_bound: Vec<f64> = traces.iter().map(|t| A_PRIORI_TRACE_FACTOR * t.max(1.0)).collect();
        let shift: f64 = d.block_min_eig.iter().zip(&trace_bound).map(|(l, t)| l.min(0.0) * t).sum();
        let value = d.objective + inflate(shift);
        if value.is_finite() && self.conditional_lower.as_ref().is_none_or(|c| value > c.value) {
            self.conditional_lower = Some(ConditionalLower { value, trace_bound, min_eig, source });
        }
        false
    }
}

/// The Gram matrix `Gᵢⱼ = tr(Fᵢ Fⱼ)` (i, j ≥ 1), factored, with its proved smallest eigenvalue.
pub(super) struct Gram {
    cholesky: nalgebra::Cholesky<f64, nalgebra::Dyn>,
    pub(super) min_eig: f64,
}

/// Square of the Frobenius norm of a block value.
fn frobenius_sq(b: &BlockValue) -> f64 {
    match b {
        BlockValue::Dense(m) => m.norm_squared(),
        BlockValue::Diagonal(d) => d.iter().map(|v| v * v).sum(),
    }
}

/// The entrywise-error weight of an entry in `tr(F Y)`: off-diagonal entries of a PSD block
/// count twice.
fn trace_weight(blocks: &[Block], e: &Entry) -> f64 {
    if e.row != e.col && matches!(blocks[e.block], Block::Psd(_)) {
        2.0
    } else {
        1.0
    }
}

impl SdpaProblem {
    /// The same problem with every entry replaced by its absolute value: evaluating it on
    /// absolute values gives the scale of the rounding errors.
    fn abs_problem(&self) -> SdpaProblem {
        let entries = self.entries.iter().map(|e| Entry { value: e.value.abs(), ..*e }).collect();
        SdpaProblem { c: self.c.clone(), blocks: self.blocks.clone(), entries, comments: Vec::new() }
    }

    /// Proved `λ_min(Σ wᵢ Fᵢ)` over the blocks (`w[0]` weighs `F₀`), the rounding of the sum
    /// (`γ_{m+1} Σ |wᵢ| |Fᵢ|` entrywise) included.
    pub(super) fn proved_combination_min_eig(&self, w: &[f64]) -> f64 {
        let abs_w: Vec<f64> = w.iter().map(|v| v.abs()).collect();
        Self::proved_min_eig(&self.combination(w), Some((&self.abs_problem().combination(&abs_w), gamma(self.m() + 1))))
    }

    /// Proved smallest eigenvalue over the blocks of `values`, each exact to within `γ_k` times
    /// the matching block of `scale` (entrywise).
    fn proved_min_eig(values: &[BlockValue], scale: Option<(&[BlockValue], f64)>) -> f64 {
        let mut worst = f64::INFINITY;
        for (b, v) in values.iter().enumerate() {
            let bound = match (v, scale.map(|(s, g)| (&s[b], g))) {
                (BlockValue::Dense(m), Some((s, g))) => proved_lambda_min(m, inflate(g * frobenius_sq(s).sqrt())),
                (BlockValue::Dense(m), None) => proved_lambda_min(m, 0.0),
                (BlockValue::Diagonal(d), Some((BlockValue::Diagonal(s), g))) => {
                    d.iter().zip(s).map(|(d, s)| d - inflate(g * s)).fold(f64::INFINITY, f64::min)
                }
                (BlockValue::Diagonal(d), _) => d.iter().copied().fold(f64::INFINITY, f64::min),
            };
            worst = worst.min(if bound.is_nan() { f64::NEG_INFINITY } else { bound });
        }
        worst
    }

    /// The proved upper bound from `x`, if `X(x) ⪰ 0` is proved (module docs).
    pub(super) fn proved_upper(&self, x: &[f64], source: BoundSource) -> Option<ProvedUpper> {
        if x.len() != self.m() || !x.iter().all(|v| v.is_finite()) {
            return None;
        }
        let min_eig = self.slack_min_eig(x);
        if min_eig < 0.0 {
            return None;
        }
        let objective: f64 = self.c.iter().zip(x).map(|(c, x)| c * x).sum();
        let scale: f64 = self.c.iter().zip(x).map(|(c, x)| (c * x).abs()).sum();
        Some(ProvedUpper { value: objective + inflate(gamma(self.m()) * scale + U * objective.abs()), min_eig, source })
    }

    /// A direction `d` with `D = Σ dᵢ Fᵢ` proved positive definite, and that proved `λ_min(D)`:
    /// the least-squares fit of `I` in the span of the `Fᵢ` (`G d = (tr Fᵢ)ᵢ`), when it is
    /// definite (e.g. when `I` itself is a combination of the `Fᵢ`, as in SDPLIB's gpp and mcp
    /// problems). `None` otherwise: then the primal has no such uniform direction of ascent.
    pub(super) fn interior_direction(&self, gram: &Gram) -> Option<(Vec<f64>, f64)> {
        let mut trace = vec![0.0; self.m() + 1];
        for e in self.entries.iter().filter(|e| e.row == e.col) {
            trace[e.matrix] += e.value;
        }
        let d: Vec<f64> = gram.cholesky.solve(&DVector::from_column_slice(&trace[1..])).iter().copied().collect();
        let w: Vec<f64> = std::iter::once(0.0).chain(d.iter().copied()).collect();
        let min_eig = self.proved_combination_min_eig(&w);
        (min_eig > 0.0 && d.iter().all(|v| v.is_finite())).then_some((d, min_eig))
    }

    /// `x + t d` with `t = 2 max(0, −λ_min(X(x))) / λ_min(D)` (proved eigenvalues): `X` rises by
    /// at least twice its proved deficit, so the repaired point is feasible with room for the
    /// rounding of its own check; `x` itself when it is already proved feasible.
    pub(super) fn repair_primal(&self, x: &[f64], direction: &(Vec<f64>, f64)) -> Vec<f64> {
        let deficit = -self.slack_min_eig(x);
        if deficit.is_nan() || deficit <= 0.0 || deficit.is_infinite() {
            return x.to_vec();
        }
        let t = 2.0 * deficit / direction.1;
        x.iter().zip(&direction.0).map(|(x, d)| x + t * d).collect()
    }

    /// Largest number of entries of one matrix `Fᵢ`, plus 2: the term count of its inner products.
    fn terms_per_inner_product(&self) -> usize {
        let mut count = vec![0usize; self.m() + 1];
        for e in &self.entries {
            count[e.matrix] += 1;
        }
        count.into_iter().max().unwrap_or(0) + 2
    }

    /// `Gᵢⱼ = tr(Fᵢ Fⱼ)` with its proved smallest eigenvalue; `None` if it is not proved
    /// positive definite or does not factor.
    pub(super) fn gram(&self) -> Option<Gram> {
        let m = self.m();
        let mut at: BTreeMap<(usize, usize, usize), Vec<(usize, f64)>> = BTreeMap::new();
        for e in self.entries.iter().filter(|e| e.matrix > 0) {
            at.entry((e.block, e.row, e.col)).or_default().push((e.matrix - 1, e.value * trace_weight(&self.blocks, e).sqrt()));
        }
        let (mut g, mut abs) = (DMatrix::<f64>::zeros(m, m), DMatrix::<f64>::zeros(m, m));
        for list in at.values() {
            for &(i, a) in list {
                for &(j, b) in list {
                    g[(i, j)] += a * b;
                    abs[(i, j)] += (a * b).abs();
                }
            }
        }
        // The weight √2 squared is 2(1 ± 2u): one more rounding per term than a plain product.
        let err = inflate(gamma(self.terms_per_inner_product() + 2) * abs.norm());
        let min_eig = proved_lambda_min(&g, err);
        let cholesky = g.cholesky()?;
        (min_eig > 0.0).then_some(Gram { cholesky, min_eig })
    }

    /// `Y + Σ wᵢ Fᵢ` with `G w = c − tr(F Y)`, twice (module docs).
    pub(super) fn project(&self, y: &[BlockValue], gram: &Gram) -> Vec<BlockValue> {
        let mut y: Vec<BlockValue> = y.iter().map(BlockValue::symmetrized_from_upper).collect();
        for _ in 0..2 {
            let a = self.inner_products(&y);
            let r = DVector::from_iterator(self.m(), self.c.iter().zip(&a[1..]).map(|(c, a)| c - a));
            let w = gram.cholesky.solve(&r);
            let weights: Vec<f64> = std::iter::once(0.0).chain(w.iter().copied()).collect();
            for (yb, db) in y.iter_mut().zip(self.combination(&weights)) {
                yb.add(&db);
            }
        }
        y
    }

    /// Per block, `Σᵢ ‖Fᵢ_b‖_F²` over `i ≥ 1`; and `‖F₀‖_F`.
    fn coefficient_norms(&self) -> (Vec<f64>, f64) {
        let mut per_block = vec![0.0; self.blocks.len()];
        let mut f0 = 0.0;
        for e in &self.entries {
            let sq = trace_weight(&self.blocks, e) * e.value * e.value;
            if e.matrix == 0 {
                f0 += sq;
            } else {
                per_block[e.block] += sq;
            }
        }
        (per_block, f0.sqrt())
    }

    /// `|tr(Fᵢ Y)|`'s scale `Σ |Fᵢ| |Y|`, for `i = 0 … m`.
    fn abs_inner_products(&self, y: &[BlockValue]) -> Vec<f64> {
        let abs_y: Vec<BlockValue> = y.iter().map(BlockValue::abs).collect();
        self.abs_problem().inner_products(&abs_y)
    }

    /// The exactly feasible `Y*` near `y` (module docs), described by proved numbers.
    pub(super) fn exact_dual(&self, y: &[BlockValue], gram: &Gram) -> Option<ExactDual> {
        let y1 = self.project(y, gram);
        let a = self.inner_products(&y1);
        let scale = self.abs_inner_products(&y1);
        let g = gamma(self.terms_per_inner_product());
        let residual_sq: f64 =
            self.c.iter().zip(&a[1..]).zip(&scale[1..]).map(|((c, a), s)| ((c - a).abs() * (1.0 + U) + g * s).powi(2)).sum();
        let correction = inflate(residual_sq.sqrt() / gram.min_eig);
        let (per_block, f0_norm) = self.coefficient_norms();
        let block_min_eig: Vec<f64> = y1
            .iter()
            .zip(&per_block)
            .map(|(yb, fb)| Self::proved_min_eig(std::slice::from_ref(yb), None) - inflate(correction * fb.sqrt()))
            .collect();
        let total: f64 = per_block.iter().sum();
        let objective = a[0] - inflate(g * scale[0] + U * a[0].abs() + f0_norm * correction * total.sqrt());
        (objective.is_finite() && block_min_eig.iter().all(|v| !v.is_nan())).then_some(ExactDual { objective, block_min_eig, correction })
    }

    /// Per block, the largest `|tr X_b(x)|` over the routes' points (the solver's near-optimal
    /// points): the observed scale behind [`ConditionalLower`]'s assumption.
    fn route_traces(&self, points: &[(Vec<f64>, Vec<BlockValue>)]) -> Option<Vec<f64>> {
        let traces = points.iter().map(|(x, _)| self.slack_traces(x));
        traces.reduce(|a, b| a.iter().zip(&b).map(|(a, b)| a.abs().max(b.abs())).collect())
    }

    /// `tr X_b(x)` per block, rounded up.
    fn slack_traces(&self, x: &[f64]) -> Vec<f64> {
        let w: Vec<f64> = std::iter::once(-1.0).chain(x.iter().copied()).collect();
        let abs = self.abs_problem().combination(&w.iter().map(|v| v.abs()).collect::<Vec<_>>());
        let g = gamma(self.m() + 1);
        self.combination(&w)
            .iter()
            .zip(&abs)
            .map(|(b, s)| match (b, s) {
                (BlockValue::Dense(m), BlockValue::Dense(s)) => m.trace() + inflate(g * s.trace()),
                (BlockValue::Diagonal(d), BlockValue::Diagonal(s)) => d.iter().sum::<f64>() + inflate(g * s.iter().sum::<f64>()),
                _ => f64::INFINITY,
            })
            .collect()
    }

    /// The same SDP with `X(x) ⪰ eta_x I` and `Y ⪰ eta_y I` (module docs): `F₀ + eta_x I`, and
    /// `cᵢ − eta_y tr(Fᵢ)` for `Y' = Y − eta_y I`.
    pub(super) fn perturbed(&self, eta_x: f64, eta_y: f64) -> Result<SdpaProblem> {
        let mut trace = vec![0.0; self.m() + 1];
        let mut entries = self.entries.clone();
        let mut f0_diagonal: BTreeMap<(usize, usize), usize> = BTreeMap::new();
        for (k, e) in self.entries.iter().enumerate() {
            if e.row == e.col {
                trace[e.matrix] += e.value;
                if e.matrix == 0 {
                    f0_diagonal.insert((e.block, e.row), k);
                }
            }
        }
        for (b, block) in self.blocks.iter().enumerate() {
            for j in 0..block.side() {
                match f0_diagonal.get(&(b, j)) {
                    Some(&k) => entries[k].value += eta_x,
                    None => entries.push(Entry { matrix: 0, block: b, row: j, col: j, value: eta_x }),
                }
            }
        }
        entries.retain(|e| e.value != 0.0);
        let c = self.c.iter().zip(&trace[1..]).map(|(c, t)| c - eta_y * t).collect();
        SdpaProblem::new(c, self.blocks.clone(), entries)
    }

    /// Scales of the perturbations: `1 + max|F₀|` for `X`, `1 + max|c|` for `Y`.
    fn perturbation_scales(&self) -> (f64, f64) {
        let f0 = self.entries.iter().filter(|e| e.matrix == 0).fold(0.0, |m: f64, e| m.max(e.value.abs()));
        let c = self.c.iter().fold(0.0, |m: f64, v| m.max(v.abs()));
        (1.0 + f0, 1.0 + c)
    }

    /// The enclosure from the routes' points and perturbed problems for the sides still
    /// unproved (module docs): each `η` of [`PERTURBATIONS`] in turn until that side is proved.
    /// Perturbed problems only when the `Y`-form has at most
    /// [`super::solve::MAX_DUAL_FORM_UNKNOWNS`] unknowns: on larger ones each costs as much as
    /// the first solve (minutes on SDPLIB's gpp100).
    pub(super) fn enclose(
        &self,
        points: &[(Vec<f64>, Vec<BlockValue>)],
        gram: Option<&Gram>,
        settings: &SolverSettings,
    ) -> Result<Enclosure> {
        let perturb = self.dual_form_unknowns() <= super::solve::MAX_DUAL_FORM_UNKNOWNS;
        self.enclose_with(points, gram, perturb, settings)
    }

    /// [`Self::enclose`], with perturbed problems only if `perturb`.
    pub(super) fn enclose_with(
        &self,
        points: &[(Vec<f64>, Vec<BlockValue>)],
        gram: Option<&Gram>,
        perturb: bool,
        settings: &SolverSettings,
    ) -> Result<Enclosure> {
        let mut e = Enclosure { gram_min_eig: gram.map(|g| g.min_eig), ..Enclosure::default() };
        self.enclose_upper(&mut e, points, gram, perturb, settings)?;
        if let Some(gram) = gram {
            let traces = self.route_traces(points);
            self.enclose_lower(&mut e, points, gram, traces.as_deref(), perturb, settings)?;
        }
        if e.lower.is_some() {
            e.conditional_lower = None;
        }
        Ok(e)
    }

    /// The upper side of [`Self::enclose`]: the routes' points (and their repairs along
    /// [`Self::interior_direction`]), perturbed problems, then each route's point blended with
    /// the proved feasible one just enough to make up its deficit (`λ_min` is concave, so
    /// `(1 − θ) x + θ x_f` has `λ_min ≥ −(1 − θ) ε + θ μ`; the blend is proved afresh).
    pub(super) fn enclose_upper(
        &self,
        e: &mut Enclosure,
        points: &[(Vec<f64>, Vec<BlockValue>)],
        gram: Option<&Gram>,
        perturb: bool,
        settings: &SolverSettings,
    ) -> Result<()> {
        let mut feasible = None;
        let consider = |e: &mut Enclosure, x: Vec<f64>, source, feasible: &mut Option<Vec<f64>>| {
            if e.consider_upper(self.proved_upper(&x, source)) {
                *feasible = Some(x);
            }
        };
        let direction = gram.and_then(|g| self.interior_direction(g));
        for (k, (x, _)) in points.iter().enumerate() {
            consider(e, x.clone(), BoundSource::Route(k), &mut feasible);
            if let Some(d) = &direction {
                consider(e, self.repair_primal(x, d), BoundSource::Route(k), &mut feasible);
            }
        }
        let scale_x = self.perturbation_scales().0;
        for eta in PERTURBATIONS.iter().map(|r| r * scale_x) {
            if !perturb || e.upper.is_some() {
                break;
            }
            e.perturbed_solves += 1;
            if let Some((x, _)) = self.perturbed(eta, 0.0)?.solve_for_points(settings)? {
                consider(e, x, BoundSource::Perturbed { eta }, &mut feasible);
            }
        }
        if let (Some(f), Some(margin)) = (feasible.clone(), e.upper.map(|u| u.min_eig)) {
            for (k, (x, _)) in points.iter().enumerate() {
                let deficit = -self.slack_min_eig(x);
                for theta in blend_weights(deficit, margin) {
                    let blend: Vec<f64> = x.iter().zip(&f).map(|(x, f)| (1.0 - theta) * x + theta * f).collect();
                    if self.proved_upper(&blend, BoundSource::Route(k)).is_some() {
                        consider(e, blend, BoundSource::Blend { route: k, weight: theta }, &mut feasible);
                        break;
                    }
                }
            }
        }
        Ok(())
    }

    /// The lower side of [`Self::enclose`], as [`Self::enclose_upper`] with `Y` for `x`.
    fn enclose_lower(
        &self,
        e: &mut Enclosure,
        points: &[(Vec<f64>, Vec<BlockValue>)],
        gram: &Gram,
        traces: Option<&[f64]>,
        perturb: bool,
        settings: &SolverSettings,
    ) -> Result<()> {
        let mut feasible: Option<Vec<BlockValue>> = None;
        let mut deficits = Vec::new();
        for (k, (_, y)) in points.iter().enumerate() {
            let dual = self.exact_dual(y, gram);
            deficits.push(dual.as_ref().map_or(f64::NAN, |d| -d.min_eig()));
            if e.consider_dual(dual, BoundSource::Route(k), traces) {
                feasible = Some(y.clone());
            }
        }
        let scale_y = self.perturbation_scales().1;
        for eta in PERTURBATIONS.iter().map(|r| r * scale_y) {
            if !perturb || e.lower.is_some() {
                break;
            }
            e.perturbed_solves += 1;
            if let Some((_, mut y)) = self.perturbed(0.0, eta)?.solve_for_dual_points(settings)? {
                y.iter_mut().for_each(|b| b.shift_diagonal(eta));
                if e.consider_dual(self.exact_dual(&y, gram), BoundSource::Perturbed { eta }, traces) {
                    feasible = Some(y);
                }
            }
        }
        let (Some(f), Some(margin)) = (feasible, e.lower.map(|l| l.min_eig)) else { return Ok(()) };
        for (k, ((_, y), deficit)) in points.iter().zip(deficits).enumerate() {
            for theta in blend_weights(deficit, margin) {
                let blend: Vec<BlockValue> = y.iter().zip(&f).map(|(y, f)| y.blend(f, theta)).collect();
                let dual = self.exact_dual(&blend, gram).filter(|d| d.min_eig() >= 0.0);
                if dual.is_some() {
                    e.consider_dual(dual, BoundSource::Blend { route: k, weight: theta }, traces);
                    break;
                }
            }
        }
        Ok(())
    }

    /// Proved `λ_min(X(x))` over the blocks.
    pub(super) fn slack_min_eig(&self, x: &[f64]) -> f64 {
        let w: Vec<f64> = std::iter::once(-1.0).chain(x.iter().copied()).collect();
        self.proved_combination_min_eig(&w)
    }

    /// `x` and `Y` of a solve of the `x`-form, unless the solver reports infeasibility.
    pub(super) fn solve_for_points(&self, settings: &SolverSettings) -> Result<Option<(Vec<f64>, Vec<BlockValue>)>> {
        let sol = self.to_problem()?.solve(settings)?;
        if !sol.status.has_point() {
            return Ok(None);
        }
        Ok(Some((sol.point().to_vec(), self.dual_blocks(&sol))))
    }

    /// `x` and `Y` of a solve of the `Y`-form: its `Y` meets the equalities to the solver's
    /// primal tolerance, usually far better than the `x`-form's multipliers (SDPLIB's hinf2:
    /// residual 6e-6 from the `x`-form, too large for the margin `η` to absorb).
    fn solve_for_dual_points(&self, settings: &SolverSettings) -> Result<Option<(Vec<f64>, Vec<BlockValue>)>> {
        let form = self.dual_form()?;
        let sol = form.problem.solve(settings)?;
        if !sol.status.has_point() {
            return Ok(None);
        }
        Ok(Some((form.x(&sol), form.y(&sol))))
    }
}
