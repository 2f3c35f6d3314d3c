//! Facial reduction on a face found numerically.
//!
//! When the dual `{Y ⪰ 0 : tr(Fᵢ Y) = cᵢ}` is feasible but has no strictly feasible point, a
//! theorem of the alternative gives a direction `d` with `S = Σ dᵢ Fᵢ ⪰ 0`, `S ≠ 0` and
//! `cᵀd = 0`. Then `tr(S Y) = cᵀd = 0` for every dual-feasible `Y`, so `S Y = 0`: the dual lives
//! on the face `{Y_b = V_b Z_b V_bᵀ}`, `V_b` a basis of the null space of `S_b`
//! (Borwein and Wolkowicz, 1981). [`super::facial`] handles the faces the data give exactly
//! (`F_k = a u uᵀ`); the faces of SDPLIB's H∞ problems are not of that kind (hinf3's `S` has
//! rank 2 with eigenvectors that are not coordinate vectors), so here the face is found
//! numerically:
//!
//! 1. **Exposing direction**: the auxiliary SDP `maximize tr S` subject to `0 ⪯ S_b ⪯ I` for
//!    every block and `cᵀd = 0` (eliminated: the unknown with the largest `|c_p|` is solved
//!    for), solved by Clarabel. A face exists iff its optimum is at least 1 (scale any exposing
//!    `S` to `λ_max = 1`); without one it is 0. Below [`FACE_MIN_TRACE`] the search stops.
//! 2. **Rank**: eigenvectors of `S_b` with eigenvalue at most [`FACE_RANK_THRESHOLD`] times
//!    `λ_max(S)` (over all blocks) span `V_b`, orthonormal; a block with none is `Y_b = 0` and
//!    removed, a diagonal block keeps the entries with `S_jj` at most the threshold. Then `d` is
//!    refined: projected onto the right singular vectors of the linear map
//!    `d ↦ ((Σ dᵢ Fᵢ_b) V_b)_b, cᵀd` whose singular values are at most [`FACE_REFINE_THRESHOLD`]
//!    times the largest (on an exact face the map is singular and `d` lies in its null space up
//!    to the solver's error), and `V` recomputed from the refined `S`; the refinement is kept only
//!    if the face has the same sides and `‖S V‖` decreased, and repeated while it is (at most
//!    `FACE_REFINEMENTS` times). This is what lets the lift below use a
//!    large `t`: `X(x + t d)` also grows by `t V ᵀ S V`, which is only as small as `d` is exact.
//! 3. **Reduced problem**: `F'ᵢ = V_bᵀ Fᵢ V_b`, and the constraint with the largest `|d_p|` is
//!    dropped. On the face `Σ dᵢ tr(F'ᵢ Z) = tr(Vᵀ S V Z) = 0 = cᵀd`, so that equality follows
//!    from the others (up to the small eigenvalues of `S` kept in the face); in the reduced
//!    primal `d` is a direction of constancy, so fixing `x_p = 0` loses nothing. The search is
//!    repeated on the reduced problem, at most [`MAX_FACE_STEPS`] steps in all.
//! 4. **Lift**: `Z → Y = V Z Vᵀ`; `x'` (with `x_p = 0`) `→ x' + t d`, because
//!    `X(x' + t d) = X(x') + t S` grows on the range of `S` at the same cost. `t` maximizes the
//!    proved `λ_min(X)` (a concave function of `t`): doubled while it improves, then refined by
//!    golden sections.
//!
//! Nothing here is trusted. `V` is only approximately a basis of the true face, the dropped
//! equality only approximately implied: the lifted points are checked **on the original data**
//! by the same tolerance check and the same proofs as every other point ([`super::solve`]), and
//! when none passes, the outcome is that of the unreduced solve.

use super::solve::{BlockValue, Formulation, RouteCheck, MAX_DUAL_FORM_UNKNOWNS};
use super::{Block, Entry, SdpaProblem};
use crate::error::Result;
use crate::solve::{SolverSettings, Status};
use nalgebra::DMatrix;
use std::collections::BTreeMap;

/// An eigenvalue of `S_b` at most this times `λ_max(S)` (largest over the blocks) puts its
/// eigenvector in the face.
pub const FACE_RANK_THRESHOLD: f64 = 1e-6;
/// The auxiliary optimum `tr S` (with `S_b ⪯ I`) below which no face is taken: a face gives at
/// least 1, none gives 0.
pub const FACE_MIN_TRACE: f64 = 0.5;
/// Clarabel's gap and feasibility tolerances for the auxiliary SDP (its default is 1e-8): the
/// eigenvalues of `S` that should be 0 come out at about this size relative to `λ_max(S)`, and
/// `V` is correspondingly closer to the face (on SDPLIB's hinf3: 1e-8 at the default, 1e-10
/// here).
pub const FACE_SEARCH_TOLERANCE: f64 = 1e-10;
/// A right singular vector of `d ↦ (S(d) V_b)_b, cᵀd` with singular value at most this times
/// the largest spans the subspace `d` is refined in (step 2): where the face is exact that map
/// is singular, up to the error of `V` (itself of the order of [`FACE_SEARCH_TOLERANCE`]), and
/// the solver's error in `d` is removed.
pub const FACE_REFINE_THRESHOLD: f64 = 1e-8;
/// Most refinements of `d` per step (each recomputes `V` from the refined `S`, so the null
/// space it projects on is sharper the next time).
const FACE_REFINEMENTS: usize = 3;
/// Most reduction steps (auxiliary SDPs that found a face).
pub const MAX_FACE_STEPS: usize = 2;
/// Largest problem searched, in unknowns of the `Y`-form (as [`MAX_DUAL_FORM_UNKNOWNS`]): the
/// auxiliary SDP has twice the blocks of the problem.
pub const MAX_FACE_UNKNOWNS: usize = MAX_DUAL_FORM_UNKNOWNS;
/// Golden-section steps refining the lift's `t` after doubling.
const LIFT_REFINEMENTS: usize = 30;
/// Range of the doubling of `t`: `2^LIFT_EXPONENTS.start … 2^LIFT_EXPONENTS.end`.
const LIFT_EXPONENTS: std::ops::Range<i32> = -30..64;

/// How one block of `Y` lives on the face.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Basis {
    /// `Y_b` unchanged (no eigenvalue of `S_b` above the threshold).
    Whole,
    /// `Y_b = V Z Vᵀ`, `V` of side `n × r` with orthonormal columns, `1 ≤ r < n`.
    Psd(DMatrix<f64>),
    /// A diagonal block: the entries kept (the others are 0), at least one, not all.
    Coordinates(Vec<usize>),
    /// `Y_b = 0`: the block is removed.
    Zero,
}

impl Basis {
    /// The side of the block on the face (`usize::MAX` for a whole block: unchanged).
    fn side(&self) -> usize {
        match self {
            Basis::Whole => usize::MAX,
            Basis::Psd(v) => v.ncols(),
            Basis::Coordinates(k) => k.len(),
            Basis::Zero => 0,
        }
    }
}

/// One block of one step, as reported.
#[derive(Clone, Debug, PartialEq)]
pub struct BlockReduction {
    /// The block (0-based) of the problem this step reduces.
    pub block: usize,
    /// Its side before the step.
    pub side: usize,
    /// Its side after the step (on the face; 0 when the block is removed).
    pub reduced_side: usize,
    /// Largest eigenvalue of `S_b` kept in the face, relative to `λ_max(S)` (`None`: none kept).
    pub largest_kept: Option<f64>,
    /// Smallest eigenvalue of `S_b` removed, relative to `λ_max(S)` (`None`: none removed).
    pub smallest_removed: Option<f64>,
}

/// One reduction step.
#[derive(Clone, Debug, PartialEq)]
pub struct FaceStep {
    /// The exposing direction: `Σ dᵢ Fᵢ = S ⪰ 0` and `cᵀd = 0` (as computed).
    pub direction: Vec<f64>,
    /// `tr S` at the auxiliary optimum (at least [`FACE_MIN_TRACE`]).
    pub exposing_trace: f64,
    /// Every block of the problem this step reduces.
    pub blocks: Vec<BlockReduction>,
    /// The constraint dropped (1-based, of the problem this step reduces).
    pub dropped: usize,
    pub(super) bases: Vec<Basis>,
    /// The problem this step reduces (the original for the first step).
    pub(super) from: SdpaProblem,
}

/// The outcome of the search for a numerical face ([module docs](self)).
#[derive(Clone, Debug, PartialEq)]
pub struct FaceSearch {
    /// The steps taken (none: no face was found).
    pub steps: Vec<FaceStep>,
    /// The auxiliary optimum `tr S` that stopped the search, when it was below
    /// [`FACE_MIN_TRACE`] (`None`: stopped by [`MAX_FACE_STEPS`], or the auxiliary SDP or
    /// the rank decision declined).
    pub stopping_trace: Option<f64>,
    /// [`FACE_RANK_THRESHOLD`].
    pub threshold: f64,
    /// The number of unknowns `m` of the final reduced problem.
    pub reduced_m: usize,
    /// The block sizes of the final reduced problem.
    pub reduced_blocks: Vec<Block>,
}

/// A point of a solve of the reduced problem: its model, the solver's status, `x` and `Y`.
pub(super) struct ReducedPoint {
    pub(super) formulation: Formulation,
    pub(super) status: Status,
    pub(super) iterations: u32,
    pub(super) x: Vec<f64>,
    pub(super) y: Vec<BlockValue>,
}

impl SdpaProblem {
    /// The auxiliary SDP of step 1 (module docs) in SDPA form, and `p` (1-based) when `cᵀd = 0`
    /// was eliminated by solving for `d_p`. Unknowns: `d` without `d_p`; blocks `2b` (`S_b ⪰ 0`)
    /// and `2b + 1` (`I − S_b ⪰ 0`) for each block `b`; objective `−tr S`.
    fn exposing_problem(&self) -> Result<(SdpaProblem, Option<usize>)> {
        let m = self.m();
        let p = (1..=m).filter(|&i| self.c[i - 1] != 0.0).max_by(|&a, &b| self.c[a - 1].abs().total_cmp(&self.c[b - 1].abs()));
        // Unknown i of the original is unknown column(i) of the auxiliary problem.
        let column = |i: usize| match p {
            Some(p) if i > p => i - 1,
            _ => i,
        };
        let mut sum: BTreeMap<(usize, usize, usize, usize), f64> = BTreeMap::new();
        for e in self.entries.iter().filter(|e| e.matrix > 0) {
            let mut add = |j: usize, v: f64| {
                *sum.entry((j, 2 * e.block, e.row, e.col)).or_default() += v;
                *sum.entry((j, 2 * e.block + 1, e.row, e.col)).or_default() -= v;
            };
            match p {
                // F_p's share: d_p = −Σ_{i≠p} cᵢ dᵢ / c_p, so Gᵢ = Fᵢ − (cᵢ / c_p) F_p.
                Some(p) if e.matrix == p => {
                    for i in (1..=m).filter(|&i| i != p && self.c[i - 1] != 0.0) {
                        add(column(i), -self.c[i - 1] / self.c[p - 1] * e.value);
                    }
                }
                _ => add(column(e.matrix), e.value),
            }
        }
        let unknowns = if p.is_some() { m - 1 } else { m };
        let mut c = vec![0.0; unknowns];
        let mut entries = Vec::with_capacity(sum.len());
        for ((matrix, block, row, col), value) in sum.into_iter().filter(|(_, v)| *v != 0.0) {
            if row == col && block % 2 == 0 {
                c[matrix - 1] -= value;
            }
            entries.push(Entry { matrix, block, row, col, value });
        }
        let mut blocks = Vec::with_capacity(2 * self.blocks.len());
        for (b, block) in self.blocks.iter().enumerate() {
            blocks.extend([*block, *block]);
            entries.extend((0..block.side()).map(|j| Entry { matrix: 0, block: 2 * b + 1, row: j, col: j, value: -1.0 }));
        }
        Ok((SdpaProblem::new(c, blocks, entries)?, p))
    }

    /// An exposing direction `d` and `tr S` (step 1), if the auxiliary SDP returned a point.
    fn exposing_direction(&self, settings: &SolverSettings) -> Result<Option<(Vec<f64>, f64)>> {
        let (aux, p) = self.exposing_problem()?;
        let tol = FACE_SEARCH_TOLERANCE;
        let settings = SolverSettings { tol_gap_abs: tol, tol_gap_rel: tol, tol_feas: tol, ..settings.clone() };
        let Some((w, _)) = aux.solve_for_points(&settings)? else { return Ok(None) };
        let mut d = w;
        if let Some(p) = p {
            let dp = -(1..=self.m()).filter(|&i| i != p).map(|i| self.c[i - 1] * d[if i > p { i - 2 } else { i - 1 }]).sum::<f64>()
                / self.c[p - 1];
            d.insert(p - 1, dp);
        }
        let trace: f64 = self
            .combination(&std::iter::once(0.0).chain(d.iter().copied()).collect::<Vec<_>>())
            .iter()
            .map(|b| match b {
                BlockValue::Dense(m) => m.trace(),
                BlockValue::Diagonal(v) => v.iter().sum(),
            })
            .sum();
        Ok(trace.is_finite().then_some((d, trace)))
    }

    /// The bases of the face `S` exposes (step 2), with the reported numbers; `None` when `S` is
    /// not positive semidefinite to the threshold, or the face is the whole cone or `{0}`.
    fn face_bases(&self, d: &[f64]) -> Option<(Vec<Basis>, Vec<BlockReduction>)> {
        let s = self.combination(&std::iter::once(0.0).chain(d.iter().copied()).collect::<Vec<_>>());
        let spectra: Vec<(Vec<f64>, Option<DMatrix<f64>>)> = s
            .iter()
            .map(|b| match b {
                BlockValue::Dense(m) => {
                    let eig = m.clone().symmetric_eigen();
                    (eig.eigenvalues.iter().copied().collect(), Some(eig.eigenvectors))
                }
                BlockValue::Diagonal(v) => (v.clone(), None),
            })
            .collect();
        let top = spectra.iter().flat_map(|(l, _)| l.iter().copied()).fold(f64::NEG_INFINITY, f64::max);
        if !(top > 0.0 && top.is_finite()) {
            return None;
        }
        let cut = FACE_RANK_THRESHOLD * top;
        if spectra.iter().flat_map(|(l, _)| l.iter()).any(|&l| l < -cut || l.is_nan()) {
            return None;
        }
        let mut bases = Vec::with_capacity(s.len());
        let mut report = Vec::with_capacity(s.len());
        for (b, (values, vectors)) in spectra.iter().enumerate() {
            let kept: Vec<usize> = (0..values.len()).filter(|&j| values[j] <= cut).collect();
            let (largest_kept, smallest_removed) = (
                kept.iter().map(|&j| values[j] / top).reduce(f64::max),
                (0..values.len()).filter(|&j| values[j] > cut).map(|j| values[j] / top).reduce(f64::min),
            );
            let n = values.len();
            let basis = match (kept.len(), vectors) {
                (r, _) if r == n => Basis::Whole,
                (0, _) => Basis::Zero,
                (_, Some(v)) => Basis::Psd(v.select_columns(&kept)),
                (_, None) => Basis::Coordinates(kept.clone()),
            };
            let reduced_side = if basis == Basis::Whole { n } else { kept.len() };
            report.push(BlockReduction { block: b, side: n, reduced_side, largest_kept, smallest_removed });
            bases.push(basis);
        }
        let whole = bases.iter().all(|b| *b == Basis::Whole);
        let zero = bases.iter().all(|b| *b == Basis::Zero);
        (!whole && !zero).then_some((bases, report))
    }

    /// The rows of `d ↦ ((Σ dᵢ Fᵢ_b) V_b)_b, cᵀd` (module docs, step 2) as a dense matrix with
    /// `m` columns: `S_b V_b` for a dense basis, `S_jj` for the kept entries of a diagonal block,
    /// all of `S_b` for a whole block, nothing for a removed one.
    fn face_map(&self, bases: &[Basis]) -> DMatrix<f64> {
        let m = self.m();
        let mut blocks: Vec<Vec<DMatrix<f64>>> = self.blocks.iter().map(|b| vec![DMatrix::zeros(b.side(), b.side()); m]).collect();
        for e in self.entries.iter().filter(|e| e.matrix > 0) {
            let f = &mut blocks[e.block][e.matrix - 1];
            f[(e.row, e.col)] = e.value;
            f[(e.col, e.row)] = e.value;
        }
        let mut rows: Vec<Vec<f64>> = vec![self.c.clone()];
        for (basis, per_matrix) in bases.iter().zip(&blocks) {
            let columns: Vec<Vec<f64>> = per_matrix
                .iter()
                .map(|f| match basis {
                    Basis::Whole => f.iter().copied().collect(),
                    Basis::Psd(v) => (f * v).iter().copied().collect(),
                    Basis::Coordinates(kept) => kept.iter().map(|&j| f[(j, j)]).collect(),
                    Basis::Zero => Vec::new(),
                })
                .collect();
            let len = columns.first().map_or(0, Vec::len);
            rows.extend((0..len).map(|r| columns.iter().map(|col| col[r]).collect()));
        }
        DMatrix::from_fn(rows.len(), m, |r, i| rows[r][i])
    }

    /// `d` projected onto the near-null right singular vectors of [`Self::face_map`], with the
    /// bases of its face, when that face has the same sides and a smaller `‖S V‖` (module docs).
    fn refined(&self, d: &[f64], bases: &[Basis]) -> Option<(Vec<f64>, Vec<Basis>, Vec<BlockReduction>)> {
        let map = self.face_map(bases);
        let svd = nalgebra::linalg::SVD::new(map.clone(), false, true);
        let v_t = svd.v_t?;
        let top = svd.singular_values.max();
        let d0 = nalgebra::DVector::from_column_slice(d);
        let mut d1 = nalgebra::DVector::zeros(d.len());
        for (k, sigma) in svd.singular_values.iter().enumerate() {
            if *sigma <= FACE_REFINE_THRESHOLD * top {
                let row = v_t.row(k).transpose();
                d1 += &row * row.dot(&d0);
            }
        }
        // Right singular vectors beyond the rank of a wide map are not in `v_t`: they are null.
        if map.nrows() < d.len() {
            return None;
        }
        let d1: Vec<f64> = d1.iter().copied().collect();
        let (bases1, report) = self.face_bases(&d1)?;
        let sides = |b: &[Basis]| b.iter().map(Basis::side).collect::<Vec<_>>();
        let residual = |d: &[f64], b: &[Basis]| (self.face_map(b) * nalgebra::DVector::from_column_slice(d)).norm();
        let better = sides(&bases1) == sides(bases) && residual(&d1, &bases1) < residual(d, bases);
        better.then_some((d1, bases1, report))
    }

    /// The reduced problem of step 3: blocks by `bases`, constraint `dropped` (1-based) removed.
    fn reduce_on(&self, bases: &[Basis], dropped: usize) -> Result<SdpaProblem> {
        let mut block_index = vec![usize::MAX; bases.len()];
        let mut blocks = Vec::new();
        for (b, basis) in bases.iter().enumerate() {
            let side = match basis {
                Basis::Whole => self.blocks[b].side(),
                Basis::Psd(v) => v.ncols(),
                Basis::Coordinates(k) => k.len(),
                Basis::Zero => continue,
            };
            block_index[b] = blocks.len();
            blocks.push(match self.blocks[b] {
                Block::Psd(_) => Block::Psd(side),
                Block::Diagonal(_) => Block::Diagonal(side),
            });
        }
        let renumber = |i: usize| if i > dropped { i - 1 } else { i };
        let mut entries = Vec::new();
        // Dense blocks of Fᵢ on the blocks reduced by a dense V.
        let mut dense: BTreeMap<(usize, usize), DMatrix<f64>> = BTreeMap::new();
        for e in self.entries.iter().filter(|e| e.matrix != dropped) {
            let matrix = renumber(e.matrix);
            match &bases[e.block] {
                Basis::Whole => entries.push(Entry { matrix, block: block_index[e.block], ..*e }),
                Basis::Zero => {}
                Basis::Coordinates(kept) => {
                    if let Ok(j) = kept.binary_search(&e.row) {
                        entries.push(Entry { matrix, block: block_index[e.block], row: j, col: j, value: e.value });
                    }
                }
                Basis::Psd(_) => {
                    let n = self.blocks[e.block].side();
                    let f = dense.entry((matrix, e.block)).or_insert_with(|| DMatrix::zeros(n, n));
                    f[(e.row, e.col)] = e.value;
                    f[(e.col, e.row)] = e.value;
                }
            }
        }
        for ((matrix, b), f) in dense {
            let Basis::Psd(v) = &bases[b] else { continue };
            let r = v.transpose() * f * v;
            for col in 0..r.ncols() {
                for row in 0..=col {
                    let value = 0.5 * (r[(row, col)] + r[(col, row)]);
                    if value != 0.0 {
                        entries.push(Entry { matrix, block: block_index[b], row, col, value });
                    }
                }
            }
        }
        let mut c = self.c.clone();
        c.remove(dropped - 1);
        SdpaProblem::new(c, blocks, entries)
    }

    /// Steps 1–3 repeated (module docs): the face search and the final reduced problem.
    pub(super) fn numerical_face(&self, settings: &SolverSettings) -> Result<(FaceSearch, SdpaProblem)> {
        let mut steps = Vec::new();
        let mut current = self.clone();
        let mut stopping_trace = None;
        while steps.len() < MAX_FACE_STEPS && current.m() > 1 {
            let Some((d, trace)) = current.exposing_direction(settings)? else { break };
            if trace < FACE_MIN_TRACE {
                stopping_trace = Some(trace);
                break;
            }
            let Some((bases, blocks)) = current.face_bases(&d) else { break };
            let (mut d, mut bases, mut blocks) = (d, bases, blocks);
            for _ in 0..FACE_REFINEMENTS {
                let Some(better) = current.refined(&d, &bases) else { break };
                (d, bases, blocks) = better;
            }
            let dropped = 1 + (0..d.len()).max_by(|&a, &b| d[a].abs().total_cmp(&d[b].abs())).expect("m > 1");
            let reduced = current.reduce_on(&bases, dropped)?;
            steps.push(FaceStep { direction: d, exposing_trace: trace, blocks, dropped, bases, from: current });
            current = reduced;
        }
        let search = FaceSearch {
            steps,
            stopping_trace,
            threshold: FACE_RANK_THRESHOLD,
            reduced_m: current.m(),
            reduced_blocks: current.blocks.clone(),
        };
        Ok((search, current))
    }

    /// The points of the reduced problem: the `x`-form's and the `Y`-form's.
    pub(super) fn reduced_points(&self, settings: &SolverSettings) -> Result<Vec<ReducedPoint>> {
        let mut out = Vec::new();
        let sol = self.to_problem()?.solve(settings)?;
        if sol.status.has_point() {
            out.push(ReducedPoint {
                formulation: Formulation::Primal,
                status: sol.status,
                iterations: sol.iterations,
                x: sol.point().to_vec(),
                y: self.dual_blocks(&sol),
            });
        }
        let form = self.dual_form()?;
        let sol = form.problem.solve(settings)?;
        if sol.status.has_point() {
            out.push(ReducedPoint {
                formulation: Formulation::Dual,
                status: sol.status,
                iterations: sol.iterations,
                x: form.x(&sol),
                y: form.y(&sol),
            });
        }
        Ok(out)
    }
}

impl FaceStep {
    /// `Y` of [`Self::from`] from `Z` of the reduced problem: `V Z Vᵀ`, zeros for removed
    /// entries and blocks.
    pub(super) fn lift_dual(&self, z: &[BlockValue]) -> Vec<BlockValue> {
        let mut z = z.iter();
        self.bases
            .iter()
            .zip(&self.from.blocks)
            .map(|(basis, block)| match basis {
                Basis::Whole => z.next().cloned().expect("one reduced block per kept block"),
                Basis::Zero => match *block {
                    Block::Psd(n) => BlockValue::Dense(DMatrix::zeros(n, n)),
                    Block::Diagonal(n) => BlockValue::Diagonal(vec![0.0; n]),
                },
                Basis::Psd(v) => match z.next() {
                    Some(BlockValue::Dense(m)) => BlockValue::Dense(v * m * v.transpose()),
                    _ => BlockValue::Dense(DMatrix::from_element(v.nrows(), v.nrows(), f64::NAN)),
                },
                Basis::Coordinates(kept) => {
                    let mut out = vec![0.0; block.side()];
                    if let Some(BlockValue::Diagonal(v)) = z.next() {
                        kept.iter().zip(v).for_each(|(&j, v)| out[j] = *v);
                    }
                    BlockValue::Diagonal(out)
                }
            })
            .collect()
    }

    /// `x` of [`Self::from`] from `x'` of the reduced problem: `x_p = 0` inserted, then moved
    /// along `d` by the `t ≥ 0` that maximizes the proved `λ_min(X)` (module docs).
    pub(super) fn lift_primal(&self, x_reduced: &[f64]) -> Vec<f64> {
        let mut x = x_reduced.to_vec();
        x.insert(self.dropped - 1, 0.0);
        let at = |t: f64| -> Vec<f64> { x.iter().zip(&self.direction).map(|(x, d)| x + t * d).collect() };
        let f = |t: f64| {
            let v = self.from.slack_min_eig(&at(t));
            if v.is_nan() {
                f64::NEG_INFINITY
            } else {
                v
            }
        };
        // Every doubling (λ_min is flat where t S is below X's rounding, so no early stop),
        // then golden sections between the best one's neighbours.
        let mut ts = vec![0.0];
        ts.extend(LIFT_EXPONENTS.map(|k| 2f64.powi(k)));
        let values: Vec<f64> = ts.iter().map(|&t| f(t)).collect();
        let best = (0..values.len()).max_by(|&a, &b| values[a].total_cmp(&values[b])).expect("at least t = 0");
        let (mut lo, mut hi) = (ts[best.saturating_sub(1)], ts[(best + 1).min(values.len() - 1)]);
        let (mut t_best, mut f_best) = (ts[best], values[best]);
        let ratio = (5f64.sqrt() - 1.0) / 2.0;
        for _ in 0..LIFT_REFINEMENTS {
            let (a, b) = (hi - ratio * (hi - lo), lo + ratio * (hi - lo));
            let (fa, fb) = (f(a), f(b));
            for (t, v) in [(a, fa), (b, fb)] {
                if v > f_best {
                    (t_best, f_best) = (t, v);
                }
            }
            if fa >= fb {
                hi = b;
            } else {
                lo = a;
            }
        }
        at(t_best)
    }
}

impl FaceSearch {
    /// `(x, Y)` of the original problem from a point of the final reduced problem, lifted
    /// through every step in reverse.
    pub(super) fn lift(&self, x: &[f64], y: &[BlockValue]) -> (Vec<f64>, Vec<BlockValue>) {
        let (mut x, mut y) = (x.to_vec(), y.to_vec());
        for step in self.steps.iter().rev() {
            x = step.lift_primal(&x);
            y = step.lift_dual(&y);
        }
        (x, y)
    }
}

/// The lifted routes of a face search (`reduced: true`), checked on `problem`.
pub(super) fn lifted_routes(
    problem: &SdpaProblem,
    search: &FaceSearch,
    points: &[ReducedPoint],
    tolerances: &super::SdpaTolerances,
) -> Vec<RouteCheck> {
    points
        .iter()
        .map(|p| {
            let (x, y) = search.lift(&p.x, &p.y);
            RouteCheck {
                formulation: p.formulation,
                status: p.status,
                iterations: p.iterations,
                check: problem.check_optimality(&x, &y, tolerances),
                x,
                projected: false,
                reduced: true,
                unreduced_x: None,
                y,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sdpa::{SdpaOutcome, SdpaTolerances};

    /// The Householder reflection `Q = I − 2 v vᵀ`, `v = (1, 2, 2) / 3`: orthogonal, and `Q 𝟙`
    /// and `Q eᵢ` are not vectors of `{0, ±1}`, so no face of the rotated problem is a coordinate
    /// one and [`SdpaProblem::data_face`] finds none.
    fn q() -> DMatrix<f64> {
        let v = nalgebra::DVector::from_column_slice(&[1.0, 2.0, 2.0]) / 3.0;
        DMatrix::identity(3, 3) - 2.0 * &v * v.transpose()
    }

    /// gpp3 (the `GPP3` of `lmi/tests/it/sdpa.rs`: `W` below) rotated by `Q`: `F₁ = Q 𝟙𝟙ᵀ Qᵀ`
    /// (`c₁ = 0`, only `with_face`), `F_{i+1} = Q eᵢeᵢᵀ Qᵀ` (`cᵢ₊₁ = 1`), `F₀ = Q W Qᵀ`. With
    /// `Y = Q Y' Qᵀ` it is gpp3, whose only feasible `Y'` is `(3/2) I − (1/2) 𝟙𝟙ᵀ`: the optimum
    /// is `(3/2) tr W − (1/2) 𝟙ᵀW𝟙 = 3 − 2 = 1`, in closed form. Without `F₁` it is the max-cut
    /// SDP, whose dual has the interior point `Y = Q I Qᵀ = I`.
    fn rotated(with_face: bool) -> SdpaProblem {
        let w = DMatrix::from_row_slice(3, 3, &[1.0, 0.5, -0.25, 0.5, 2.0, 0.75, -0.25, 0.75, -1.0]);
        let q = q();
        let mut matrices = vec![&q * w * q.transpose()];
        if with_face {
            matrices.push(&q * DMatrix::from_element(3, 3, 1.0) * q.transpose());
        }
        for i in 0..3 {
            let e = DMatrix::from_fn(3, 3, |r, c| if r == i && c == i { 1.0 } else { 0.0 });
            matrices.push(&q * e * q.transpose());
        }
        let mut entries = Vec::new();
        for (matrix, f) in matrices.iter().enumerate() {
            for col in 0..3 {
                for row in 0..=col {
                    let value = 0.5 * (f[(row, col)] + f[(col, row)]);
                    if value != 0.0 {
                        entries.push(Entry { matrix, block: 0, row, col, value });
                    }
                }
            }
        }
        let c = if with_face { vec![0.0, 1.0, 1.0, 1.0] } else { vec![1.0; 3] };
        SdpaProblem::new(c, vec![Block::Psd(3)], entries).unwrap()
    }

    /// The face `Y Q𝟙 = 0` is found numerically (rank 1 removed: the block goes from 3 to 2), the
    /// reduced problem's points lifted to the original pass the tolerance check there at the
    /// closed-form optimum 1, and the search stops after one step (the reduced dual has an
    /// interior point).
    #[test]
    fn a_rotated_face_is_found_and_the_lifted_optimum_verified() {
        let p = rotated(true);
        assert_eq!(p.data_face(), None);
        let settings = SolverSettings::default();
        let (search, reduced) = p.numerical_face(&settings).unwrap();
        assert_eq!(search.steps.len(), 1, "{search:?}");
        let step = &search.steps[0];
        assert_eq!((step.blocks[0].side, step.blocks[0].reduced_side), (3, 2));
        assert!(step.blocks[0].largest_kept.unwrap() <= FACE_RANK_THRESHOLD, "{:?}", step.blocks);
        assert!(search.stopping_trace.unwrap() < FACE_MIN_TRACE, "{search:?}");
        // S is a multiple of (Q𝟙)(Q𝟙)ᵀ: d is a multiple of e₁, and constraint 1 is dropped.
        assert_eq!(step.dropped, 1);
        let scale = step.direction[0];
        assert!(step.direction[1..].iter().all(|d| d.abs() <= 1e-6 * scale.abs()), "{:?}", step.direction);
        assert_eq!((reduced.m(), reduced.blocks()), (3, &[Block::Psd(2)][..]));
        // The face route as `solve` takes it after an unverified unreduced solve (here the
        // unreduced Y-form happens to pass the check itself, so `solve` would not need it): a
        // point whose Y is the face's, lifted, is verified on the original data at 1.
        let tol = SdpaTolerances::default();
        let mut s = p.solve_as_given(&settings, &tol, std::time::Instant::now()).unwrap();
        let unreduced = s.routes.len();
        p.solve_on_numerical_face(&settings, &tol, &mut s).unwrap();
        // The lifted pair passes the check at 1, but the primal optimum is not attained (x₁
        // grows without bound: 5e7 at the dual route's point), so the best proved upper bound
        // (a blend, 1 + 1.5e-6) lies more than the gap tolerance (3e-7) above the checked dual
        // value: ε-feasible, not optimal (the rule of `SdpaOutcome::Optimal`).
        assert_eq!(s.outcome, SdpaOutcome::EpsilonFeasible, "{s:?}");
        let upper = s.enclosure.as_ref().and_then(|e| e.upper).expect("a proved upper bound").value;
        assert!((1.0..1.0 + 1e-5).contains(&upper), "{upper}");
        let e = s.enclosure.clone().unwrap();
        let on_face: Vec<&RouteCheck> = s.routes[unreduced..].iter().filter(|r| r.check.verified() && e.admits(&r.check)).collect();
        assert!(!on_face.is_empty(), "{:?}", &s.routes[unreduced..]);
        for r in on_face {
            assert!(r.reduced, "{r:?}");
            let o = r.check;
            assert!((o.primal_objective - 1.0).abs() < 1e-6 && (o.dual_objective - 1.0).abs() < 1e-6, "{o:?}");
        }
        if let Some(e) = &s.enclosure {
            assert!(e.upper.is_none_or(|u| u.value >= 1.0) && e.lower.is_none_or(|l| l.value <= 1.0), "{e:?}");
        }
    }

    /// The reduced data are `VᵀFᵢV` with the dropped constraint implied: for `Z = B Bᵀ`,
    /// `tr(F'ᵢ Z) = tr(Fᵢ V Z Vᵀ)` for the kept `i`, and `tr(F_p V Z Vᵀ)` equals what the others
    /// and `d` imply (`Σ dᵢ tr(Fᵢ Y) = tr(S Y) ≈ 0`).
    #[test]
    fn the_reduced_problem_is_the_original_on_the_numerical_face() {
        let p = rotated(true);
        let (search, reduced) = p.numerical_face(&SolverSettings::default()).unwrap();
        let step = &search.steps[0];
        let b = DMatrix::from_row_slice(2, 2, &[1.0, 0.25, -0.5, 2.0]);
        let z = vec![BlockValue::Dense(&b * b.transpose())];
        let y = step.lift_dual(&z);
        let (original, on_face) = (p.inner_products(&y), reduced.inner_products(&z));
        let kept: Vec<f64> = (0..original.len()).filter(|&i| i != step.dropped).map(|i| original[i]).collect();
        for (a, b) in kept.iter().zip(&on_face) {
            assert!((a - b).abs() <= 1e-12 * (1.0 + a.abs()), "{kept:?} vs {on_face:?}");
        }
        let implied: f64 = step.direction.iter().zip(&original[1..]).map(|(d, a)| d * a).sum();
        assert!(implied.abs() < 1e-9, "tr(S Y) = {implied}");
    }

    /// With an interior point in the dual (max-cut: `Y = I`) every exposing `S` is 0: the search
    /// stops at once with an auxiliary optimum near 0 and reduces nothing.
    #[test]
    fn without_a_face_the_search_declines() {
        let p = rotated(false);
        let (search, reduced) = p.numerical_face(&SolverSettings::default()).unwrap();
        assert!(search.steps.is_empty(), "{search:?}");
        assert!(search.stopping_trace.unwrap() < 1e-6, "{search:?}");
        assert_eq!(reduced, p);
    }

    /// When the lifted points fail the check (here: tolerances of 1e-14 that no computed point
    /// meets), nothing is claimed: the outcome is not optimal, the lifted routes are reported
    /// unverified, and every bound still encloses the optimum 1.
    #[test]
    fn lifted_points_that_fail_the_check_claim_nothing() {
        let p = rotated(true);
        let tight = SdpaTolerances { feasibility: 1e-14, gap: 1e-14, ..SdpaTolerances::default() };
        let s = p.solve(&SolverSettings::default(), &tight).unwrap();
        assert_ne!(s.outcome, SdpaOutcome::Optimal, "{s:?}");
        let search = s.face_search.as_ref().expect("the unreduced solve failed, so a face was searched");
        assert_eq!(search.steps.len(), 1);
        let lifted: Vec<&RouteCheck> = s.routes.iter().filter(|r| r.reduced).collect();
        assert!(!lifted.is_empty() && lifted.iter().all(|r| !r.check.verified()), "{lifted:?}");
        let e = s.enclosure.as_ref().unwrap();
        assert!(e.upper.is_none_or(|u| u.value >= 1.0) && e.lower.is_none_or(|l| l.value <= 1.0), "{e:?}");
    }
}
