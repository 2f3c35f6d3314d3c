//! One bound at a decay rate: the bound LMI solved with the search's tolerances for inputs
//! rescaled so that its optimum is near 1, verified at its own point or re-solved with `t` fixed
//! above the optimum; and a twin axis's verified point carried over ([`transfer_bound`]).

use lmi::{SolverSettings, Status};

use super::bound::{bound_problem, certified_bound, AxisBound, Verification};
use super::functional::{solve_posed, Posed, Setting};
use super::{validate, Form, InputBounds, BACKOFFS, BOUND_MARGIN};
use crate::adaptive::system::{AugmentedAxis, BasisBox};
use crate::lkf::LkfError;

/// One solve of the bound LMI: the value of `t` it reached (`None` when the solve did not
/// converge and its point did not verify: a stalled solve's objective can lie below the
/// optimum) and the bound its point proves, when the independent check accepts it.
pub(super) struct Attempt {
    pub(super) t: Option<f64>,
    pub(super) bound: Option<AxisBound>,
}

fn attempt(setting: &Setting, basis: &BasisBox, fixed_t: Option<f64>, solver: &SolverSettings) -> Result<Attempt, LkfError> {
    let (posed, solution) = solve_posed(setting, basis, |s| bound_problem(s, basis, fixed_t), solver)?;
    if !solution.status.has_point() {
        return Ok(Attempt { t: None, bound: None });
    }
    let (f, t) = (&posed.f, posed.t);
    let bound = if solution.certified() { certified_bound(setting, f, &solution, t, fixed_t)? } else { None };
    let converged = matches!(solution.status, Status::Solved | Status::AlmostSolved) || bound.is_some();
    let value = fixed_t.or(t.map(|t| solution.scalar(t)));
    Ok(Attempt { t: value.filter(|v| converged && v.is_finite() && *v > 0.0), bound })
}

/// Relative duality gap and feasibility tolerance at which the search's solves stop: the search
/// needs `t` to a few digits, and a point short of the optimum is strictly inside the feasible
/// set, where the independent check (margin [`BOUND_MARGIN`]) usually accepts it without a
/// second solve. Measured on Example 2 (path-end, order 1): 20 instead of 26 iterations, and 8
/// of 10 search points verified instead of 3. These tolerances are relative only for `t` of
/// order 1 (see [`T_WINDOW`]).
pub(crate) const SEARCH_GAP_REL: f64 = 1e-4;
/// See [`SEARCH_GAP_REL`].
pub(crate) const SEARCH_FEAS: f64 = 1e-6;

pub(super) fn search_solver(solver: &SolverSettings) -> SolverSettings {
    SolverSettings { tol_gap_rel: solver.tol_gap_rel.max(SEARCH_GAP_REL), tol_feas: solver.tol_feas.max(SEARCH_FEAS), ..solver.clone() }
}

/// The range of the bound LMI's optimum `t` that a search solve accepts; outside it the solve is
/// repeated once with the inputs rescaled for `t ≈ 1`.
///
/// The loop is linear (`x` is a trajectory for the inputs `d` exactly when `x/s` is one for
/// `d/s`), so the LMI is posed for the inputs scaled to a norm `u` and the bounds are multiplied
/// back; its optimum `t` grows as `u²`. Clarabel solves it well only for `t` of order 1: its
/// stopping test divides the duality gap by `max(1, |objective|)`, so below 1 the relative gap
/// tolerance acts as an absolute one, and a search solve stopped at `t ≈ 0.02` (path-all with
/// the inputs at norm 0.2) 16 % above the optimum `t` — 7 % on the bound — while its dual
/// residual was still within the loose [`SEARCH_FEAS`] and its dual objective no lower bound;
/// above about 30 the solves stall. `u` starts from a first guess (`unit_norm_estimate`) and is corrected
/// after every solve to `u/√t`.
pub(crate) const T_WINDOW: (f64, f64) = (0.3, 3.0);
/// The range `u` is kept in.
const UNIT_RANGE: (f64, f64) = (1e-4, 1e4);

/// A first guess of the input norm `u` at which the bound LMI's optimum is `t ≈ 1` at decay rate
/// `alpha`: measured on Example 2 (all shipped topologies, α near the loop's decay rate σ), the
/// position bound is 0.19–0.59 times `|d|/σ²`, so `u = α²/0.6` puts `t` in about 0.1–1, where the
/// solves converge (those below [`T_WINDOW`] are repeated at the corrected norm).
pub(super) fn unit_norm_estimate(alpha: f64) -> f64 {
    let u = alpha * alpha / 0.6;
    if u.is_finite() {
        u.clamp(UNIT_RANGE.0, UNIT_RANGE.1)
    } else {
        1.0
    }
}

/// Verifies a bound near the solver's optimum `t_opt`: the LMI with `t` fixed slightly above it
/// is solved for a well-centred point, which the `lmi` crate's check must accept. The LMI is
/// posed for the inputs divided by `s = √t_opt` (its optimum is then `t ≈ 1`, see [`T_WINDOW`]),
/// and the bounds it proves are multiplied by `s`.
pub(super) fn verified_bound(
    setting: &Setting,
    basis: &BasisBox,
    t_opt: f64,
    solver: &SolverSettings,
) -> Result<Option<AxisBound>, LkfError> {
    let inputs = setting.inputs.expect("a bound setting has inputs");
    let scale = t_opt.sqrt();
    let normalized = inputs.divided(scale);
    let setting = Setting { inputs: Some(normalized), ..*setting };
    for (k, backoff) in BACKOFFS.iter().enumerate() {
        if let Some(b) = attempt(&setting, basis, Some(1.0 + backoff), solver)?.bound {
            return Ok(Some(AxisBound { solves: k + 1, backoff: Some(*backoff), ..b.scaled(scale, inputs) }));
        }
    }
    Ok(None)
}

/// `|d|` when the inputs can be bounded (finite and not both 0), else `None`.
pub(super) fn input_norm(inputs: InputBounds) -> Option<f64> {
    Some(inputs.as_array().iter().fold(0.0, |acc: f64, b| acc.hypot(*b))).filter(|n| n.is_finite() && *n > 0.0)
}

/// A solve of the bound LMI (with `search`'s settings) for the real inputs of `setting`, posed
/// for the inputs scaled to norm `*unit` and once more at the corrected norm when its `t` lands
/// outside [`T_WINDOW`]; `*unit` is left at the norm for `t ≈ 1`. The attempt is in real units
/// (`t` times the scale squared, the bound multiplied back); also returns the solves used.
pub(super) fn scaled_attempt(
    setting: &Setting,
    basis: &BasisBox,
    unit: &mut f64,
    search: &SolverSettings,
) -> Result<(Attempt, usize), LkfError> {
    let inputs = setting.inputs.expect("a bound setting has inputs");
    let Some(norm) = input_norm(inputs) else { return Ok((Attempt { t: None, bound: None }, 0)) };
    let mut solves = 0;
    // The first solve's result, kept when the re-solve at the corrected scale fails.
    let mut first: Option<Attempt> = None;
    loop {
        let scale = norm / *unit;
        let posed = inputs.divided(scale);
        let a = attempt(&Setting { inputs: Some(posed), ..*setting }, basis, None, search)?;
        solves += 1;
        let Some(t) = a.t else { return Ok((first.unwrap_or(a), solves)) };
        *unit = (*unit / t.sqrt()).clamp(UNIT_RANGE.0, UNIT_RANGE.1);
        let real = Attempt { t: Some(t * scale * scale), bound: a.bound.map(|b| b.scaled(scale, inputs).with_unit(*unit)) };
        if solves >= 2 || (T_WINDOW.0..=T_WINDOW.1).contains(&t) {
            return Ok((real, solves));
        }
        first = Some(real);
    }
}

/// The smallest certified position bound at decay rate `alpha` (`None` when no point verified;
/// solved in [`Form::Symmetric`], checked in full).
pub fn bound_at_alpha(
    axis: &AugmentedAxis,
    basis: &BasisBox,
    inputs: InputBounds,
    order: usize,
    alpha: f64,
    solver: &SolverSettings,
) -> Result<Option<AxisBound>, LkfError> {
    bound_at_alpha_in(axis, basis, inputs, order, alpha, BoundOptions::default(), solver)
}

/// How a bound is solved: [`bound_at_alpha`] uses `Form::Symmetric` and the search tolerances.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BoundOptions {
    /// How the LMIs are posed.
    pub form: Form,
    /// Stop at `SEARCH_GAP_REL` / `SEARCH_FEAS` when the solver's own tolerances are
    /// tighter (`false`: the solver's settings as given, e.g. a reference solve).
    pub search_tolerances: bool,
}

impl Default for BoundOptions {
    fn default() -> Self {
        BoundOptions { form: Form::Symmetric, search_tolerances: true }
    }
}

/// [`bound_at_alpha`] with `options`.
pub fn bound_at_alpha_in(
    axis: &AugmentedAxis,
    basis: &BasisBox,
    inputs: InputBounds,
    order: usize,
    alpha: f64,
    options: BoundOptions,
    solver: &SolverSettings,
) -> Result<Option<AxisBound>, LkfError> {
    let search = if options.search_tolerances { search_solver(solver) } else { solver.clone() };
    let setting =
        Setting { axis, order, alpha, margin: BOUND_MARGIN, inputs: Some(inputs), form: options.form, sector: None, outputs: None };
    scaled_bound(&setting, basis, unit_norm_estimate(alpha), &search, solver)
}

/// The bound of another axis's loop `like` carried to `axis` at its order and decay rate, with
/// its input scaling as the first guess (for a twin axis: the same loop, other inputs).
pub(crate) fn bound_at_alpha_like(
    like: &AxisBound,
    axis: &AugmentedAxis,
    basis: &BasisBox,
    inputs: InputBounds,
    solver: &SolverSettings,
) -> Result<Option<AxisBound>, LkfError> {
    let setting = Setting {
        axis,
        order: like.order,
        alpha: like.alpha,
        margin: BOUND_MARGIN,
        inputs: Some(inputs),
        form: Form::Symmetric,
        sector: None,
        outputs: None,
    };
    scaled_bound(&setting, basis, like.witness.unit, &search_solver(solver), solver)
}

/// One bound at `setting` (real inputs): a solve with `search`'s tolerances from the input
/// scaling `unit`, verified at its own point or else by [`verified_bound`].
fn scaled_bound(
    setting: &Setting,
    basis: &BasisBox,
    mut unit: f64,
    search: &SolverSettings,
    solver: &SolverSettings,
) -> Result<Option<AxisBound>, LkfError> {
    validate(setting.axis, basis)?;
    if setting.inputs.and_then(input_norm).is_none() {
        // No input (or an unbounded one): nothing for an invariant set to bound.
        return Ok(None);
    }
    let (first, solves) = scaled_attempt(setting, basis, &mut unit, search)?;
    match (first.bound, first.t) {
        (Some(b), _) => Ok(Some(AxisBound { solves, ..b })),
        (None, Some(t_opt)) => {
            Ok(verified_bound(setting, basis, t_opt, solver)?.map(|b| AxisBound { solves: b.solves + solves, ..b.with_unit(unit) }))
        }
        (None, None) => Ok(None),
    }
}

/// Another axis's certificate carried over: when the two axes' loops have the same matrices and
/// box and their inputs are proportional (to 1e-9), this axis's normalized LMIs are the other's
/// up to rounding, so the other's point is checked independently on this axis's own LMIs and,
/// if it passes, proves the other's bounds times the inputs' ratio. `None` when the inputs are
/// not proportional or the check fails (then solve this axis).
pub fn transfer_bound(
    from: &AxisBound,
    axis: &AugmentedAxis,
    basis: &BasisBox,
    inputs: InputBounds,
    solver: &SolverSettings,
) -> Result<Option<AxisBound>, LkfError> {
    validate(axis, basis)?;
    // A set sized for other outputs poses other corner LMIs: not this problem's point.
    if from.witness.outputs_optimized {
        return Ok(None);
    }
    let (x, y) = (from.inputs, inputs);
    let (vx, vy) = (x.as_array(), y.as_array());
    let (norm_x, norm_y) = (input_norm(x).unwrap_or(0.0), input_norm(y).unwrap_or(f64::INFINITY));
    let cross = (0..4).flat_map(|i| (0..4).map(move |j| (i, j))).map(|(i, j)| (vy[i] * vx[j] - vy[j] * vx[i]).abs()).fold(0.0, f64::max);
    if !(norm_x > 0.0 && norm_y.is_finite() && norm_y > 0.0 && cross <= 1e-9 * norm_x * norm_y) {
        return Ok(None);
    }
    let w = &from.witness;
    let multiplier = w.multiplier * norm_y / norm_x;
    let problem_inputs = y.divided(multiplier);
    let setting = Setting {
        axis,
        order: from.order,
        alpha: from.alpha,
        margin: BOUND_MARGIN,
        inputs: Some(problem_inputs),
        form: Form::Full,
        sector: None,
        outputs: None,
    };
    let Posed { pb, f, t, .. } = bound_problem(&setting, basis, w.fixed_t)?;
    if pb.num_unknowns() != w.solution.point().len() {
        return Ok(None);
    }
    let solution = pb.check_point(w.solution.point().to_vec(), &w.solution, &solver.verify)?;
    if !solution.certified() {
        return Ok(None);
    }
    Ok(certified_bound(&setting, &f, &solution, t, w.fixed_t)?.map(|b| AxisBound {
        solves: 0,
        verified_by: Verification::Transferred,
        backoff: from.backoff,
        ..b.scaled(multiplier, inputs)
    }))
}
