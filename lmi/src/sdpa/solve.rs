//! Solving an SDPA problem and proving what the returned point shows, independently of the
//! solver.
//!
//! Clarabel solves [`SdpaProblem::to_problem`]; its `x` is SDPA's `x` and its cone multipliers
//! are SDPA's `Y` (the LMI duals for PSD blocks, the bound duals for diagonal ones: the slack
//! of block `b` is `X_b(x)`, and Clarabel's dual `Aᵀz + q = 0` reads `tr(Fᵢ Y) = cᵢ`). Every
//! check below rebuilds `X(x)`, `tr(Fᵢ Y)` and `Σ dᵢ Fᵢ` from the parsed entries, not from the
//! solver's data:
//!
//! * **optimal** (`verified`): `λ_min(X_b(x)) ≥ −tol_feas · (1 + max|F₀|)` for every block,
//!   `λ_min(Y_b) ≥ −tol_feas · (1 + max|c|)`, `maxᵢ |tr(Fᵢ Y) − cᵢ| ≤ tol_feas · (1 + max|c|)`
//!   and `|cᵀx − tr(F₀ Y)| ≤ tol_gap · (1 + |cᵀx| + |tr(F₀ Y)|)`. The scales are the data's,
//!   as in the DIMACS error measures for SDP solvers (Mittelmann 2003), not the point's: a
//!   point with huge entries does not loosen its own check. Then `cᵀx` is an upper and
//!   `tr(F₀ Y)` a lower bound on the optimum, both up to the feasibility tolerance, and they
//!   agree to the gap tolerance. If only one side passes, only its bound is reported. When no
//!   solver point passes, each is refined by our own linear algebra (`Y` projected onto the
//!   equalities, `x` moved along a proved ascent direction; [`super::enclosure`]) and checked
//!   again. A passing check is still not `optimal` when the proved enclosure contradicts it
//!   ([`Enclosure::admits`]).
//! * **enclosed**: no admitted check passed, but [`super::enclosure`] proved both a lower and an
//!   upper bound on the optimum, without tolerances.
//! * **primal infeasible**: `Y` projected onto the PSD cone (negative eigenvalues clipped),
//!   `aᵢ = tr(Fᵢ Y)`, `a₀ = tr(F₀ Y) > 0`. Every feasible `x` has
//!   `0 ≤ tr(X(x) Y) = aᵀx − a₀`, so `‖x‖₂ ≥ a₀ / ‖a‖₂`: no feasible `x` lies within that
//!   radius (∞ if `a = 0`); accepted when it is at least the stated radius.
//! * **dual infeasible**: Clarabel's ray `d`, scaled to `cᵀd = −1`, with
//!   `λ_min(Σ dᵢ Fᵢ) ≥ −δ` (`δ ≥ 0`, roundoff allowance included). Every dual-feasible `Y` has
//!   `−1 = Σ dᵢ cᵢ = tr((Σ dᵢ Fᵢ) Y) ≥ −δ tr(Y)`, so `tr(Y) ≥ 1/δ`: no feasible `Y` with a
//!   smaller trace (∞ if `δ = 0`); accepted when that radius is at least the stated one.
//!
//! Eigenvalues are faer's, less the backward-error allowance of the point check (`verify.rs`, [`crate::VerifySettings`]).

use super::enclosure::Enclosure;
use super::facial::DataFace;
use super::numerical_face::{lifted_routes, FaceSearch, MAX_FACE_UNKNOWNS};
use super::{Block, SdpaProblem};
use crate::error::Result;
use crate::solve::{Solution, SolverSettings, Status};
use crate::sparse::SparseMatrix;
use crate::verify::lambda_min_dense;
use nalgebra::DMatrix;
use std::time::Instant;

/// The tolerances of the independent check (module docs). Defaults: feasibility and gap
/// 1e-7 (ten times Clarabel's default 1e-8, which it applies to scaled residuals), radius 1e4
/// (as [`crate::VerifySettings::infeasibility_radius`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SdpaTolerances {
    /// Relative feasibility tolerance `tol_feas` of `X(x)`, `Y` and `tr(Fᵢ Y) = cᵢ`.
    pub feasibility: f64,
    /// Relative tolerance `tol_gap` on `|cᵀx − tr(F₀ Y)|`.
    pub gap: f64,
    /// Least radius (norm of `x`, or trace of `Y`) an infeasibility certificate must exclude.
    pub infeasibility_radius: f64,
}

impl Default for SdpaTolerances {
    fn default() -> Self {
        SdpaTolerances { feasibility: 1e-7, gap: 1e-7, infeasibility_radius: 1e4 }
    }
}

/// Which model of the SDP the solver was given.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Formulation {
    /// Unknowns `x`: [`SdpaProblem::to_problem`].
    Primal,
    /// Unknowns `Y` (see `dual_form.rs`), tried when the primal form's point is not verified
    /// and `Y` has at most [`MAX_DUAL_FORM_UNKNOWNS`] entries.
    Dual,
}

impl Formulation {
    /// The name used in reports: `primal` or `dual`.
    pub fn name(self) -> &'static str {
        match self {
            Formulation::Primal => "primal",
            Formulation::Dual => "dual",
        }
    }
}

/// One solve of one formulation and the check of its point.
#[derive(Clone, Debug)]
pub struct RouteCheck {
    /// The model the solver was given.
    pub formulation: Formulation,
    /// Clarabel's status on this formulation.
    pub status: Status,
    /// Clarabel's iterations on this formulation.
    pub iterations: u32,
    /// The optimality check of `(x, Y)` on this problem's data.
    pub check: OptimalityCheck,
    /// The checked `x` (SDPA's unknowns, length `m`).
    pub x: Vec<f64>,
    /// The solver's point was refined by our own linear algebra before this check (the
    /// [`enclosure`](super::enclosure) module's): `Y` moved onto `tr(Fᵢ Y) = cᵢ` by
    /// least-squares steps, and `x` moved along a direction `d` with `Σ dᵢ Fᵢ ≻ 0`, when there
    /// is one, until `X(x)` is proved `⪰ 0`. The solver's status and iterations are those of
    /// the route it came from.
    pub projected: bool,
    /// The point is that of the facially reduced problem ([`SdpaSolution::face`]), lifted to
    /// this one and checked on this problem's data.
    pub reduced: bool,
    /// For a `reduced` point of a numerical face: `x` is not the lifted one but that of the
    /// unreduced route with this index (the face's `Y` paired with the unreduced solve's `x`).
    pub unreduced_x: Option<usize>,
    /// The checked `Y`, block by block.
    pub(super) y: Vec<BlockValue>,
}

impl RouteCheck {
    /// The check of a solver's point `(x, y)` as it came, neither refined nor reduced.
    pub(super) fn of_solve(
        formulation: Formulation,
        sol: &Solution,
        check: OptimalityCheck,
        x: Vec<f64>,
        y: Vec<BlockValue>,
    ) -> RouteCheck {
        let (status, iterations) = (sol.status, sol.iterations);
        RouteCheck { formulation, status, iterations, check, x, projected: false, reduced: false, unreduced_x: None, y }
    }
}

/// The dual formulation is tried only up to this many unknowns (entries of `Y`): its PSD
/// blocks are dense unknowns, so chordal decomposition cannot help and the KKT system grows
/// like the square of that count (SDPLIB's arch0, 13 041 entries, ran for over ten minutes).
pub const MAX_DUAL_FORM_UNKNOWNS: usize = 2000;

/// What was proved, strongest first.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SdpaOutcome {
    /// Primal and dual feasible and the gap closed, all checked (module docs), not
    /// contradicted by the proved enclosure, **and** an upper bound proved without tolerances
    /// ([`super::enclosure`]: an `x` with `X(x)` proved `⪰ 0`) within the gap tolerance of the
    /// checked `tr(F₀ Y)`. The checked pair alone is evidence about a perturbed problem: on a
    /// problem without a strictly feasible `x` (a duality gap) it can pass the check at a value
    /// no feasible `x` attains, so it is [`SdpaOutcome::EpsilonFeasible`] instead. A
    /// tolerance-feasible point can also overstate its bound on an ill-posed problem (SDPLIB's
    /// hinf4: `tr(F₀ Y)` 3e-4 above a proved upper bound), and then the optimum is not claimed.
    Optimal,
    /// A Farkas certificate proved without tolerances (`Y*` meeting `tr(Fᵢ Y*) = 0` exactly,
    /// proved `⪰ 0`, `tr(F₀ Y*)` proved `> 0`): no `x` makes `X(x) ⪰ 0`, of any norm.
    PrimalInfeasible,
    /// A ray proved without tolerances (`Σ dᵢ Fᵢ` proved `⪰ 0`, `cᵀd` proved `< 0`): no `Y` is
    /// dual feasible, of any trace; the primal is unbounded or infeasible.
    DualInfeasible,
    /// Not optimal by the check, but the optimal value is proved to lie in
    /// [`SdpaSolution::enclosure`] (both sides proved without tolerances).
    Enclosed,
    /// A checked Farkas certificate that excludes every `x` of norm below its radius (at
    /// least the stated one), but not every `x`: the problem may be feasible far out.
    NoPrimalPointWithin,
    /// A checked ray that excludes every dual-feasible `Y` of trace below its radius, but not
    /// every `Y`.
    NoDualPointWithin,
    /// A pair `(x, Y)` passes the tolerance check (feasible to the tolerance, gap closed), but
    /// neither side's bound is proved well enough for [`SdpaOutcome::Optimal`] or
    /// [`SdpaOutcome::Enclosed`]: `cᵀx` is the objective of an ε-feasible point, not of a
    /// feasible one.
    EpsilonFeasible,
    /// Nothing of the above was proved; see the bounds and the solver's status.
    Unverified,
}

impl SdpaOutcome {
    /// The name used in reports: `optimal`, `primal_infeasible`, `dual_infeasible`, `enclosed`,
    /// `no_x_within_radius`, `no_y_within_radius`, `epsilon_feasible`, `unverified`.
    pub fn name(self) -> &'static str {
        match self {
            SdpaOutcome::Optimal => "optimal",
            SdpaOutcome::PrimalInfeasible => "primal_infeasible",
            SdpaOutcome::DualInfeasible => "dual_infeasible",
            SdpaOutcome::Enclosed => "enclosed",
            SdpaOutcome::NoPrimalPointWithin => "no_x_within_radius",
            SdpaOutcome::NoDualPointWithin => "no_y_within_radius",
            SdpaOutcome::EpsilonFeasible => "epsilon_feasible",
            SdpaOutcome::Unverified => "unverified",
        }
    }

    /// An optimum or an infeasibility is proved (the statuses a user may act on as facts).
    pub fn proved(self) -> bool {
        matches!(self, SdpaOutcome::Optimal | SdpaOutcome::PrimalInfeasible | SdpaOutcome::DualInfeasible)
    }
}

/// The optimality check at a returned point (module docs); every number is reported.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OptimalityCheck {
    /// `cᵀx`.
    pub primal_objective: f64,
    /// `tr(F₀ Y)`.
    pub dual_objective: f64,
    /// `|cᵀx − tr(F₀ Y)|`.
    pub gap: f64,
    /// `tol_gap · (1 + |cᵀx| + |tr(F₀ Y)|)`.
    pub gap_tolerance: f64,
    /// Smallest proved eigenvalue of `X(x)` over the blocks.
    pub primal_min_eig: f64,
    /// `tol_feas · (1 + max|F₀|)`: `X(x)` passes if `primal_min_eig ≥ −primal_tolerance`.
    pub primal_tolerance: f64,
    /// Smallest proved eigenvalue of `Y` over the blocks.
    pub dual_min_eig: f64,
    /// `tol_feas · (1 + max|c|)`: `Y` passes if `dual_min_eig ≥ −dual_tolerance`.
    pub dual_tolerance: f64,
    /// `maxᵢ |tr(Fᵢ Y) − cᵢ|`.
    pub dual_residual: f64,
    /// `tol_feas · (1 + max|c|)`: the equalities pass if `dual_residual ≤ dual_residual_tolerance`.
    pub dual_residual_tolerance: f64,
}

impl OptimalityCheck {
    /// `X(x)` is positive semidefinite to the tolerance: `primal_min_eig ≥ −primal_tolerance`.
    pub fn primal_feasible(&self) -> bool {
        self.primal_min_eig >= -self.primal_tolerance
    }
    /// `Y` is positive semidefinite and meets `tr(Fᵢ Y) = cᵢ`, both to the tolerance.
    pub fn dual_feasible(&self) -> bool {
        self.dual_min_eig >= -self.dual_tolerance && self.dual_residual <= self.dual_residual_tolerance
    }
    /// `gap ≤ gap_tolerance`.
    pub fn gap_closed(&self) -> bool {
        self.gap <= self.gap_tolerance
    }
    /// Primal feasible, dual feasible and the gap closed: the tolerance check passes.
    pub fn verified(&self) -> bool {
        self.primal_feasible() && self.dual_feasible() && self.gap_closed()
    }
}

/// The primal-infeasibility certificate check (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FarkasCertificate {
    /// `tr(F₀ Y)` with `Y` projected (positive for a certificate).
    pub f0_inner: f64,
    /// `‖(tr(Fᵢ Y))ᵢ‖₂`.
    pub residual_norm: f64,
    /// Smallest eigenvalue of `Y` before projection, relative to its largest absolute one.
    pub min_eig_relative: f64,
    /// No feasible `x` has `‖x‖₂ <` radius.
    pub radius: f64,
    /// `radius` is at least the stated one.
    pub verified: bool,
    /// Proved without tolerances: no feasible `x` at all (module docs of [`super::enclosure`]).
    pub proved: bool,
}

/// The dual-infeasibility ray check (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DualRay {
    /// `λ_min(Σ dᵢ Fᵢ)` for `d` scaled to `cᵀd = −1` (roundoff allowance included).
    pub min_eig: f64,
    /// No dual-feasible `Y` has `tr(Y) <` radius.
    pub radius: f64,
    /// `radius` is at least the stated one.
    pub verified: bool,
    /// Proved without tolerances: no dual-feasible `Y` at all.
    pub proved: bool,
}

/// The result of [`SdpaProblem::solve`].
#[derive(Clone, Debug)]
pub struct SdpaSolution {
    /// What was proved (the strongest applicable outcome).
    pub outcome: SdpaOutcome,
    /// Clarabel's own status (not a proof of anything).
    pub status: Status,
    /// Clarabel's iterations on the first solve (of the reduced problem when a face is exact
    /// in the data, else of the primal formulation).
    pub iterations: u32,
    /// Wall-clock seconds of the whole solve, checks included.
    pub seconds: f64,
    /// The tolerances the checks used.
    pub tolerances: SdpaTolerances,
    /// The checked points, primal formulation first; the dual formulation is tried only when
    /// the primal one returned a point that is not verified.
    pub routes: Vec<RouteCheck>,
    /// The check of the primal-infeasibility certificate, when Clarabel reported primal
    /// infeasibility.
    pub farkas: Option<FarkasCertificate>,
    /// The check of the dual-infeasibility ray, when Clarabel reported dual infeasibility.
    pub ray: Option<DualRay>,
    /// The rigorous bounds on the optimal value ([`super::enclosure`]), when the solver
    /// returned points: from the routes' points, and, unless the outcome is optimal, from
    /// perturbed problems.
    pub enclosure: Option<Enclosure>,
    /// The face the data expose exactly, when the points checked are those of the reduced
    /// problem ([`super::facial`]).
    pub face: Option<DataFace>,
    /// The search for a numerical face ([`super::numerical_face`]), made when the unreduced
    /// solve was not verified optimal: its lifted points are the routes marked `reduced`,
    /// appended to the unreduced ones and checked the same way, and their proved bounds are
    /// merged into [`Self::enclosure`].
    pub face_search: Option<FaceSearch>,
}

impl SdpaSolution {
    /// The route the outcome rests on: the verified one (not contradicted by the enclosure),
    /// else the primal formulation's.
    pub fn route(&self) -> Option<&RouteCheck> {
        self.routes.iter().find(|r| r.check.verified() && self.admitted(&r.check)).or(self.routes.first())
    }
    /// Whether the proved enclosure (if any) admits the check's objectives (see
    /// [`SdpaOutcome::Optimal`]).
    fn admitted(&self, check: &OptimalityCheck) -> bool {
        self.enclosure.as_ref().is_none_or(|e| e.admits(check))
    }
    /// The check of [`Self::route`].
    pub fn optimality(&self) -> Option<OptimalityCheck> {
        self.route().map(|r| r.check)
    }
    /// An upper bound on the optimum: the proved one of [`Self::enclosure`] if there is one,
    /// else [`Self::epsilon_upper`] (a bound only to the feasibility tolerance).
    pub fn upper_bound(&self) -> Option<f64> {
        self.enclosure.as_ref().and_then(|e| e.upper).map(|u| u.value).or_else(|| self.epsilon_upper())
    }
    /// A lower bound on the optimum: the proved one of [`Self::enclosure`] if there is one,
    /// else [`Self::epsilon_lower`] (a bound only to the feasibility tolerance).
    pub fn lower_bound(&self) -> Option<f64> {
        self.enclosure.as_ref().and_then(|e| e.lower).map(|l| l.value).or_else(|| self.epsilon_lower())
    }
    /// The least `cᵀx` over the routes whose `x` passed the feasibility check and that the
    /// enclosure admits: the objective of an ε-feasible point, evidence about a problem
    /// perturbed by the tolerance, not a proved bound on this one.
    pub fn epsilon_upper(&self) -> Option<f64> {
        let feasible = self.routes.iter().map(|r| r.check).filter(|c| c.primal_feasible() && self.admitted(c));
        feasible.map(|o| o.primal_objective).reduce(f64::min)
    }
    /// The greatest `tr(F₀ Y)` over the routes whose `Y` passed the feasibility check and that
    /// the enclosure admits (as [`Self::epsilon_upper`], not a proof).
    pub fn epsilon_lower(&self) -> Option<f64> {
        let feasible = self.routes.iter().map(|r| r.check).filter(|c| c.dual_feasible() && self.admitted(c));
        feasible.map(|o| o.dual_objective).reduce(f64::max)
    }
}

/// One block of a combination `Σ wᵢ Fᵢ`.
#[derive(Clone, Debug)]
pub(super) enum BlockValue {
    Dense(DMatrix<f64>),
    Diagonal(Vec<f64>),
}

impl BlockValue {
    /// `self += other` (same shape).
    pub(super) fn add(&mut self, other: &BlockValue) {
        match (self, other) {
            (BlockValue::Dense(a), BlockValue::Dense(b)) => *a += b,
            (BlockValue::Diagonal(a), BlockValue::Diagonal(b)) => a.iter_mut().zip(b).for_each(|(a, b)| *a += b),
            _ => {}
        }
    }
    /// `self + eta I`.
    pub(super) fn shift_diagonal(&mut self, eta: f64) {
        match self {
            BlockValue::Dense(a) => (0..a.nrows()).for_each(|i| a[(i, i)] += eta),
            BlockValue::Diagonal(a) => a.iter_mut().for_each(|v| *v += eta),
        }
    }
    /// The upper triangle copied onto the lower (no arithmetic): the one symmetric matrix that
    /// both the inner products (upper triangle) and the Cholesky proof (lower) then read.
    pub(super) fn symmetrized_from_upper(&self) -> BlockValue {
        match self {
            BlockValue::Dense(a) => BlockValue::Dense(DMatrix::from_fn(a.nrows(), a.ncols(), |i, j| a[(i.min(j), i.max(j))])),
            BlockValue::Diagonal(_) => self.clone(),
        }
    }
    /// `(1 − theta) self + theta other` (same shape).
    pub(super) fn blend(&self, other: &BlockValue, theta: f64) -> BlockValue {
        match (self, other) {
            (BlockValue::Dense(a), BlockValue::Dense(b)) => BlockValue::Dense(a * (1.0 - theta) + b * theta),
            (BlockValue::Diagonal(a), BlockValue::Diagonal(b)) => {
                BlockValue::Diagonal(a.iter().zip(b).map(|(a, b)| (1.0 - theta) * a + theta * b).collect())
            }
            _ => self.clone(),
        }
    }
    /// Entrywise absolute values.
    pub(super) fn abs(&self) -> BlockValue {
        match self {
            BlockValue::Dense(a) => BlockValue::Dense(a.abs()),
            BlockValue::Diagonal(a) => BlockValue::Diagonal(a.iter().map(|v| v.abs()).collect()),
        }
    }
    fn min_eig(&self) -> f64 {
        match self {
            BlockValue::Dense(m) => lambda_min_dense(&SparseMatrix::from_dense(m)),
            BlockValue::Diagonal(d) => d.iter().copied().fold(f64::INFINITY, f64::min),
        }
    }
    fn max_abs(&self) -> f64 {
        match self {
            BlockValue::Dense(m) => m.amax(),
            BlockValue::Diagonal(d) => d.iter().fold(0.0, |a, v| a.max(v.abs())),
        }
    }
}

fn min_eig(blocks: &[BlockValue]) -> f64 {
    blocks.iter().map(BlockValue::min_eig).fold(f64::INFINITY, f64::min)
}

fn max_abs(blocks: &[BlockValue]) -> f64 {
    blocks.iter().map(BlockValue::max_abs).fold(0.0, f64::max)
}

impl SdpaProblem {
    /// `Σᵢ wᵢ Fᵢ` block by block (`w[0]` weighs `F₀`).
    pub(super) fn combination(&self, w: &[f64]) -> Vec<BlockValue> {
        let mut out: Vec<BlockValue> = self
            .blocks
            .iter()
            .map(|b| match *b {
                Block::Psd(n) => BlockValue::Dense(DMatrix::zeros(n, n)),
                Block::Diagonal(n) => BlockValue::Diagonal(vec![0.0; n]),
            })
            .collect();
        for e in &self.entries {
            let v = w[e.matrix] * e.value;
            match &mut out[e.block] {
                BlockValue::Dense(m) => {
                    m[(e.row, e.col)] += v;
                    if e.row != e.col {
                        m[(e.col, e.row)] += v;
                    }
                }
                BlockValue::Diagonal(d) => d[e.row] += v,
            }
        }
        out
    }

    /// `X(x) = Σ xᵢ Fᵢ − F₀`.
    fn slack(&self, x: &[f64]) -> Vec<BlockValue> {
        let w: Vec<f64> = std::iter::once(-1.0).chain(x.iter().copied()).collect();
        self.combination(&w)
    }

    /// `(tr(F₀ Y), tr(F₁ Y), …, tr(F_m Y))`.
    pub(super) fn inner_products(&self, y: &[BlockValue]) -> Vec<f64> {
        let mut a = vec![0.0; self.m() + 1];
        for e in &self.entries {
            a[e.matrix] += match &y[e.block] {
                BlockValue::Dense(m) if e.row != e.col => 2.0 * e.value * m[(e.row, e.col)],
                BlockValue::Dense(m) => e.value * m[(e.row, e.row)],
                BlockValue::Diagonal(d) => e.value * d[e.row],
            };
        }
        a
    }

    /// Clarabel's multipliers as SDPA's `Y`, block by block (the constraint order of
    /// [`SdpaProblem::to_problem`]: one LMI per PSD block, one bound per diagonal entry).
    pub(super) fn dual_blocks(&self, sol: &Solution) -> Vec<BlockValue> {
        let (mut lmi, mut bound) = (0, 0);
        self.blocks
            .iter()
            .map(|b| match *b {
                Block::Psd(_) => {
                    lmi += 1;
                    BlockValue::Dense(sol.lmi_dual(lmi - 1).unwrap_or_else(|| DMatrix::zeros(0, 0)))
                }
                Block::Diagonal(n) => {
                    bound += n;
                    BlockValue::Diagonal((bound - n..bound).map(|j| sol.bound_dual(j).unwrap_or(f64::NAN)).collect())
                }
            })
            .collect()
    }

    /// Solves with Clarabel and proves what it can (module docs of [`solve`](self)).
    pub fn solve(&self, settings: &SolverSettings, tolerances: &SdpaTolerances) -> Result<SdpaSolution> {
        let t0 = Instant::now();
        if let Some(mut on_face) = self.solve_on_face(settings, tolerances)? {
            on_face.seconds = t0.elapsed().as_secs_f64();
            return Ok(on_face);
        }
        let mut out = self.solve_as_given(settings, tolerances, t0)?;
        let undecided = matches!(out.outcome, SdpaOutcome::Unverified | SdpaOutcome::Enclosed) && out.enclosure.is_some();
        if undecided && self.dual_form_unknowns() <= MAX_FACE_UNKNOWNS {
            self.solve_on_numerical_face(settings, tolerances, &mut out)?;
            out.seconds = t0.elapsed().as_secs_f64();
        }
        Ok(out)
    }

    /// Searches a numerical face ([`super::numerical_face`]); when one is found, solves the
    /// reduced problem, appends its lifted points, the lifted `Y` paired with each unreduced
    /// route's `x`, and (when none is verified) their projections onto the equalities to
    /// `out.routes`, each checked on this problem, merges the bounds they prove, and decides
    /// the outcome again by the same rule.
    pub(super) fn solve_on_numerical_face(
        &self,
        settings: &SolverSettings,
        tolerances: &SdpaTolerances,
        out: &mut SdpaSolution,
    ) -> Result<()> {
        let (search, reduced) = self.numerical_face(settings)?;
        if search.steps.is_empty() {
            out.face_search = Some(search);
            return Ok(());
        }
        let points = reduced.reduced_points(settings)?;
        let mut routes = lifted_routes(self, &search, &points, tolerances);
        // The face's Y with the unreduced solve's x (the primal is the original problem; its
        // points need no lift).
        let paired: Vec<RouteCheck> = routes
            .iter()
            .flat_map(|r| out.routes.iter().enumerate().map(move |(k, a)| (r, k, a)))
            .map(|(r, k, a)| RouteCheck {
                check: self.check_optimality(&a.x, &r.y, tolerances),
                x: a.x.clone(),
                unreduced_x: Some(k),
                ..r.clone()
            })
            .collect();
        routes.extend(paired);
        let gram = self.gram();
        if let Some(gram) = gram.as_ref().filter(|_| !routes.iter().any(|r| r.check.verified())) {
            let projected: Vec<RouteCheck> = routes
                .iter()
                .map(|r| {
                    let y = self.project(&r.y, gram);
                    RouteCheck { check: self.check_optimality(&r.x, &y, tolerances), projected: true, y, ..r.clone() }
                })
                .collect();
            routes.extend(projected);
        }
        let lifted: Vec<(Vec<f64>, Vec<BlockValue>)> = routes.iter().map(|r| (r.x.clone(), r.y.clone())).collect();
        let on_face = self.enclose_with(&lifted, gram.as_ref(), false, settings)?;
        let offset = out.routes.len();
        out.routes.extend(routes);
        let enclosure = out.enclosure.get_or_insert_with(Enclosure::default);
        enclosure.merge(on_face, offset);
        out.outcome = outcome_of(&out.routes, enclosure);
        out.face_search = Some(search);
        Ok(())
    }

    /// [`Self::solve`] without looking for a face (the reduced problem of
    /// [`super::facial`] is solved this way: one reduction step, no recursion).
    pub(super) fn solve_as_given(&self, settings: &SolverSettings, tolerances: &SdpaTolerances, t0: Instant) -> Result<SdpaSolution> {
        let sol = self.to_problem()?.solve(settings)?;
        let mut out = SdpaSolution {
            outcome: SdpaOutcome::Unverified,
            status: sol.status,
            iterations: sol.iterations,
            seconds: 0.0,
            tolerances: *tolerances,
            farkas: None,
            ray: None,
            routes: Vec::new(),
            enclosure: None,
            face: None,
            face_search: None,
        };
        match sol.status {
            Status::PrimalInfeasible | Status::AlmostPrimalInfeasible => {
                let f = self.check_farkas(&self.dual_blocks(&sol), tolerances);
                out.outcome = match (f.proved, f.verified) {
                    (true, _) => SdpaOutcome::PrimalInfeasible,
                    (false, true) => SdpaOutcome::NoPrimalPointWithin,
                    (false, false) => SdpaOutcome::Unverified,
                };
                out.farkas = Some(f);
            }
            Status::DualInfeasible | Status::AlmostDualInfeasible => {
                let r = self.check_ray(sol.point(), tolerances);
                out.outcome = match (r.proved, r.verified) {
                    (true, _) => SdpaOutcome::DualInfeasible,
                    (false, true) => SdpaOutcome::NoDualPointWithin,
                    (false, false) => SdpaOutcome::Unverified,
                };
                out.ray = Some(r);
            }
            _ => self.prove_optimum(&sol, settings, tolerances, &mut out)?,
        }
        out.seconds = t0.elapsed().as_secs_f64();
        Ok(out)
    }

    /// The routes, their refined points when none is verified, and the enclosure (module docs
    /// of [`super::enclosure`]).
    fn prove_optimum(&self, sol: &Solution, settings: &SolverSettings, tolerances: &SdpaTolerances, out: &mut SdpaSolution) -> Result<()> {
        let y = self.dual_blocks(sol);
        let check = self.check_optimality(sol.point(), &y, tolerances);
        let x = sol.point().to_vec();
        let mut points = vec![(x.clone(), y.clone())];
        out.routes.push(RouteCheck::of_solve(Formulation::Primal, sol, check, x, y));
        if !check.verified() && self.dual_form_unknowns() <= MAX_DUAL_FORM_UNKNOWNS {
            if let Some((route, y)) = self.solve_dual_form(settings, tolerances)? {
                points.push((route.x.clone(), y));
                out.routes.push(route);
            }
        }
        let gram = self.gram();
        if let Some(gram) = gram.as_ref().filter(|_| !out.routes.iter().any(|r| r.check.verified())) {
            let direction = self.interior_direction(gram);
            let refined: Vec<RouteCheck> = points
                .iter()
                .zip(&out.routes)
                .map(|((x, y), route)| {
                    let x = direction.as_ref().map_or_else(|| x.clone(), |d| self.repair_primal(x, d));
                    let y = self.project(y, gram);
                    RouteCheck { check: self.check_optimality(&x, &y, tolerances), projected: true, x, y, ..route.clone() }
                })
                .collect();
            out.routes.extend(refined);
        }
        let enclosure = self.enclose(&points, gram.as_ref(), settings)?;
        out.outcome = outcome_of(&out.routes, &enclosure);
        out.enclosure = Some(enclosure);
        Ok(())
    }

    /// Number of unknowns of the dual formulation (`Σ n(n+1)/2` over PSD blocks, `Σ n` over
    /// diagonal ones).
    pub fn dual_form_unknowns(&self) -> usize {
        self.blocks.iter().map(|b| if let Block::Psd(n) = *b { n * (n + 1) / 2 } else { b.side() }).sum()
    }

    /// The dual formulation's point and its check, if the solver returned a point.
    fn solve_dual_form(&self, settings: &SolverSettings, tolerances: &SdpaTolerances) -> Result<Option<(RouteCheck, Vec<BlockValue>)>> {
        let form = self.dual_form()?;
        let sol = form.problem.solve(settings)?;
        if !sol.status.has_point() {
            return Ok(None);
        }
        let x = form.x(&sol);
        let y = form.y(&sol);
        let check = self.check_optimality(&x, &y, tolerances);
        Ok(Some((RouteCheck::of_solve(Formulation::Dual, &sol, check, x, y.clone()), y)))
    }

    /// The optimality check of `x` and `Y` (module docs).
    pub(super) fn check_optimality(&self, x: &[f64], y: &[BlockValue], tol: &SdpaTolerances) -> OptimalityCheck {
        let slack = self.slack(x);
        let a = self.inner_products(y);
        let primal_objective: f64 = self.c.iter().zip(x).map(|(c, x)| c * x).sum();
        let dual_objective = a[0];
        let dual_residual = self.c.iter().zip(&a[1..]).map(|(c, a)| (a - c).abs()).fold(0.0, f64::max);
        let c_max = self.c.iter().fold(0.0, |m: f64, v| m.max(v.abs()));
        let f0_max = self.entries.iter().filter(|e| e.matrix == 0).fold(0.0, |m: f64, e| m.max(e.value.abs()));
        OptimalityCheck {
            primal_objective,
            dual_objective,
            gap: (primal_objective - dual_objective).abs(),
            gap_tolerance: tol.gap * (1.0 + primal_objective.abs() + dual_objective.abs()),
            primal_min_eig: min_eig(&slack),
            primal_tolerance: tol.feasibility * (1.0 + f0_max),
            dual_min_eig: min_eig(y),
            dual_tolerance: tol.feasibility * (1.0 + c_max),
            dual_residual,
            dual_residual_tolerance: tol.feasibility * (1.0 + c_max),
        }
    }

    /// The Farkas check of `Y` (module docs).
    fn check_farkas(&self, y: &[BlockValue], tol: &SdpaTolerances) -> FarkasCertificate {
        let scale = max_abs(y).max(f64::MIN_POSITIVE);
        let min_eig_relative = min_eig(y) / scale;
        let projected: Vec<BlockValue> = y.iter().map(project_psd).collect();
        let a = self.inner_products(&projected);
        let residual_norm = a[1..].iter().map(|v| v * v).sum::<f64>().sqrt();
        let f0_inner = a[0];
        let radius = radius(f0_inner, residual_norm);
        let proved = f0_inner > 0.0 && self.proves_farkas(&projected);
        FarkasCertificate {
            f0_inner,
            residual_norm,
            min_eig_relative,
            radius: if proved { f64::INFINITY } else { radius },
            verified: proved || radius >= tol.infeasibility_radius,
            proved,
        }
    }

    /// The ray check of `d` (module docs).
    fn check_ray(&self, d: &[f64], tol: &SdpaTolerances) -> DualRay {
        let cost: f64 = self.c.iter().zip(d).map(|(c, d)| c * d).sum();
        if cost.is_nan() || cost >= 0.0 {
            return DualRay { min_eig: f64::NAN, radius: 0.0, verified: false, proved: false };
        }
        let w: Vec<f64> = std::iter::once(0.0).chain(d.iter().map(|v| v / -cost)).collect();
        let min_eig = min_eig(&self.combination(&w));
        let proved = self.proves_ray(&w);
        let radius = if proved { f64::INFINITY } else { radius(1.0, (-min_eig).max(0.0)) };
        DualRay { min_eig, radius, verified: proved || radius >= tol.infeasibility_radius, proved }
    }
}

/// Optimal when a route passed the check, the enclosure admits it and its proved upper bound
/// lies within the route's gap tolerance of the checked `tr(F₀ Y)` ([`SdpaOutcome::Optimal`]);
/// else enclosed when both bounds are proved; else ε-feasible when a route passed the check;
/// else unverified.
pub(super) fn outcome_of(routes: &[RouteCheck], enclosure: &Enclosure) -> SdpaOutcome {
    let checked = |r: &&RouteCheck| r.check.verified() && enclosure.admits(&r.check);
    let closes = |r: &&RouteCheck| enclosure.upper.is_some_and(|u| u.value - r.check.dual_objective <= r.check.gap_tolerance);
    if routes.iter().filter(checked).any(|r| closes(&r)) {
        SdpaOutcome::Optimal
    } else if enclosure.two_sided() {
        SdpaOutcome::Enclosed
    } else if routes.iter().any(|r| checked(&r)) {
        SdpaOutcome::EpsilonFeasible
    } else {
        SdpaOutcome::Unverified
    }
}

/// `value / per_unit` for a positive `value` (∞ when `per_unit = 0`), else 0; NaN gives 0.
fn radius(value: f64, per_unit: f64) -> f64 {
    if value.is_nan() || value <= 0.0 || per_unit.is_nan() {
        0.0
    } else if per_unit == 0.0 {
        f64::INFINITY
    } else {
        value / per_unit
    }
}

/// The nearest PSD matrix (negative eigenvalues clipped); a diagonal block clipped at 0.
fn project_psd(b: &BlockValue) -> BlockValue {
    match b {
        BlockValue::Dense(m) => {
            let eig = m.clone().symmetric_eigen();
            let clipped = eig.eigenvalues.map(|v| v.max(0.0));
            let p = &eig.eigenvectors * DMatrix::from_diagonal(&clipped) * eig.eigenvectors.transpose();
            BlockValue::Dense((&p + p.transpose()) * 0.5)
        }
        BlockValue::Diagonal(d) => BlockValue::Diagonal(d.iter().map(|v| v.max(0.0)).collect()),
    }
}
