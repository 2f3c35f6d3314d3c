//! The best bound over decay rates: a parabolic search on `ln α` ([`best_bound`]).

use lmi::SolverSettings;

use super::bound::AxisBound;
use super::functional::Setting;
use super::solve::{input_norm, scaled_attempt, search_solver, unit_norm_estimate, verified_bound};
use super::{validate, Form, InputBounds, BOUND_MARGIN};
use crate::adaptive::system::{AugmentedAxis, BasisBox};
use crate::lkf::LkfError;

/// Starting decay rates of the search for the best bound (on `ln α`) without a scale.
pub(crate) const ALPHA_START: [f64; 3] = [0.02, 0.2, 2.0];
/// Parabola steps after bracketing from [`ALPHA_START`].
const ALPHA_STEPS: usize = 3;
/// Starting points relative to the loop's decay-rate scale `σ` (`best_bound`'s `scale`): the
/// functional's `V` is quadratic, so `V̇ ≤ −αV` allows `α` up to twice the decay rate, and for a
/// first-order loop the best bound is at `α = σ`; measured on Example 2 (five topologies) the best
/// `α` is 0.7–1.05 `σ` (docs/adaptive.md).
const SCALED_ALPHA_START: [f64; 3] = [0.6, 0.85, 1.2];
/// Parabola steps from a scaled start: the bound is within 2.5 % of its best for `α` within
/// ±25 %, and one parabola through a bracket this narrow lands within a few per cent of the best
/// `α`.
const SCALED_ALPHA_STEPS: usize = 1;
/// Most moves of the starting points to bracket the minimum.
const MAX_BRACKET_MOVES: usize = 4;

/// The best bound over decay rates: a parabolic search of the solver's optimum on `ln α` (a
/// search, not a proof), then the bound at the best `α` verified: the search's own point if it
/// passes the independent check, else a re-solve with `t` fixed slightly above the optimum.
///
/// `scale`: the loop's expected decay rate `σ` (e.g. the nominal loop's exact decay rate, capped
/// by the leakage `ρ1`); the search starts at `SCALED_ALPHA_START` `× σ` and takes
/// `SCALED_ALPHA_STEPS` step. `None`: from `ALPHA_START`, `ALPHA_STEPS` steps.
pub fn best_bound(
    axis: &AugmentedAxis,
    basis: &BasisBox,
    inputs: InputBounds,
    order: usize,
    scale: Option<f64>,
    solver: &SolverSettings,
) -> Result<Option<AxisBound>, LkfError> {
    validate(axis, basis)?;
    if input_norm(inputs).is_none() {
        return Ok(None);
    }
    let (start, steps) = alpha_start(scale);
    searched_bound(axis, basis, inputs, order, start, steps, None, None, solver)
}

impl AxisBound {
    /// [`best_bound`] with a sector term of radius `radius` per vehicle (the `Setting::sector` of
    /// functional.rs): `axis` must already carry the sector's centre in its state matrix, and the
    /// bound holds for the sum `V_x + V_y` of two axes with this same loop and these inputs (the
    /// budget is `α/2`). Every point returned passed the independent check of its own LMIs.
    pub(crate) fn with_sector(
        axis: &AugmentedAxis,
        basis: &BasisBox,
        inputs: InputBounds,
        radius: f64,
        order: usize,
        scale: Option<f64>,
        solver: &SolverSettings,
    ) -> Result<Option<AxisBound>, LkfError> {
        validate(axis, basis)?;
        if input_norm(inputs).is_none() || !(radius.is_finite() && radius >= 0.0) {
            return Ok(None);
        }
        let (start, steps) = alpha_start(scale);
        searched_bound(axis, basis, inputs, order, start, steps, Some(radius), None, solver)
    }

    /// [`best_bound`] with the set sized for the outputs `outputs` (vectors in the state's
    /// coordinates) instead of the positions: `max_g gᵀP̃⁻¹g` minimized. Any verified invariant
    /// set bounds every output, so a set sized for, say, the commanded accelerations bounds them
    /// more tightly than the position-sized one, and each output may take the smaller of the two
    /// (docs/robustness.md#sets-sized-per-output).
    pub(crate) fn best_for_outputs(
        axis: &AugmentedAxis,
        basis: &BasisBox,
        inputs: InputBounds,
        outputs: &[Vec<f64>],
        order: usize,
        scale: Option<f64>,
        solver: &SolverSettings,
    ) -> Result<Option<AxisBound>, LkfError> {
        validate(axis, basis)?;
        if input_norm(inputs).is_none() || outputs.is_empty() || outputs.iter().any(|g| g.len() != axis.dim()) {
            return Ok(None);
        }
        let (start, steps) = alpha_start(scale);
        searched_bound(axis, basis, inputs, order, start, steps, None, Some(outputs), solver)
    }
}

/// The search's starting decay rates and parabola steps: scaled by the loop's decay rate `σ`
/// when there is one, else the fixed start.
fn alpha_start(scale: Option<f64>) -> ([f64; 3], usize) {
    match scale.filter(|a| a.is_finite() && *a > 0.0) {
        Some(a) => (SCALED_ALPHA_START.map(|k| k * a), SCALED_ALPHA_STEPS),
        None => (ALPHA_START, ALPHA_STEPS),
    }
}

#[allow(clippy::too_many_arguments)]
fn searched_bound(
    axis: &AugmentedAxis,
    basis: &BasisBox,
    inputs: InputBounds,
    order: usize,
    start: [f64; 3],
    steps: usize,
    sector: Option<f64>,
    outputs: Option<&[Vec<f64>]>,
    solver: &SolverSettings,
) -> Result<Option<AxisBound>, LkfError> {
    let setting = |ln_alpha: f64| Setting {
        axis,
        order,
        alpha: ln_alpha.exp(),
        margin: BOUND_MARGIN,
        inputs: Some(inputs),
        form: Form::Symmetric,
        sector,
        outputs,
    };
    let mut seen: Vec<(f64, Option<AxisBound>)> = Vec::new();
    let mut unit = unit_norm_estimate(start[1]);
    let mut solves = 0;
    let search = search_solver(solver);
    let evaluate = |ln_alpha: f64| -> Result<f64, LkfError> {
        let (a, n) = scaled_attempt(&setting(ln_alpha), basis, &mut unit, &search)?;
        solves += n;
        seen.push((ln_alpha, a.bound));
        Ok(a.t.unwrap_or(f64::INFINITY))
    };
    let best = parabolic_minimum(evaluate, start.map(f64::ln), steps)?;
    let Some((ln_alpha, t_opt)) = best else { return Ok(None) };
    match seen.into_iter().find(|(x, _)| *x == ln_alpha).and_then(|(_, b)| b) {
        Some(b) => Ok(Some(AxisBound { solves, ..b })),
        None => {
            Ok(verified_bound(&setting(ln_alpha), basis, t_opt, solver)?
                .map(|b| AxisBound { solves: solves + b.solves, ..b.with_unit(unit) }))
        }
    }
}

/// Successive parabolic interpolation for the minimum of `f` (infinite where infeasible): the
/// three starting points are moved until the middle one is lowest (at most
/// [`MAX_BRACKET_MOVES`] moves, by the outer spacing), then `steps` vertices of the parabola
/// through the best three are evaluated. Returns the best point seen and its value.
fn parabolic_minimum<E>(mut f: impl FnMut(f64) -> Result<f64, E>, start: [f64; 3], steps: usize) -> Result<Option<(f64, f64)>, E> {
    let mut points: Vec<(f64, f64)> = Vec::new();
    for x in start {
        points.push((x, f(x)?));
    }
    for _ in 0..MAX_BRACKET_MOVES {
        points.sort_by(|a, b| a.0.total_cmp(&b.0));
        let best = points.iter().enumerate().min_by(|a, b| a.1 .1.total_cmp(&b.1 .1)).map(|(i, _)| i).unwrap_or(1);
        let (first, last) = (points[0], points[points.len() - 1]);
        let spacing = points[1].0 - first.0;
        let next = match best {
            0 if first.1.is_finite() => first.0 - spacing,
            b if b == points.len() - 1 && last.1.is_finite() => last.0 + spacing,
            // All infeasible, or the lowest point inside: nothing to extend.
            _ => break,
        };
        points.push((next, f(next)?));
    }
    for _ in 0..steps {
        points.sort_by(|a, b| a.0.total_cmp(&b.0));
        let best = points.iter().enumerate().min_by(|a, b| a.1 .1.total_cmp(&b.1 .1)).map(|(i, _)| i).unwrap_or(0);
        if best == 0 || best == points.len() - 1 || !points[best].1.is_finite() {
            break;
        }
        let ((a, fa), (b, fb), (c, fc)) = (points[best - 1], points[best], points[best + 1]);
        let x = if fa.is_finite() && fc.is_finite() {
            let (p, q) = ((b - a) * (fb - fc), (b - c) * (fb - fa));
            let denominator = 2.0 * (p - q);
            if denominator.abs() > 0.0 {
                b - ((b - a) * p - (b - c) * q) / denominator
            } else {
                0.5 * (a + b)
            }
        } else if fa.is_finite() {
            0.5 * (b + c)
        } else {
            0.5 * (a + b)
        };
        // Keep the new point inside the bracket and away from the known ones.
        let x = x.clamp(a + 0.1 * (b - a), c - 0.1 * (c - b));
        if points.iter().any(|p| (p.0 - x).abs() < 1e-3) {
            break;
        }
        points.push((x, f(x)?));
    }
    Ok(points.into_iter().filter(|p| p.1.is_finite()).min_by(|a, b| a.1.total_cmp(&b.1)))
}

#[cfg(test)]
mod tests {
    use super::parabolic_minimum;
    use super::*;
    use crate::adaptive::system::UpdateLaw;

    /// The sector plumbing: with radius 0 the sector columns carry nothing, and the budget α/2
    /// of the two-axis sum is the plain LMI with the inputs scaled by √2 (`λ' = 2λ`), so the
    /// bound is √2 times the plain one (from above: `μ` is finite); a positive radius only
    /// loosens it; and a sector wider than the loop's damping has no set.
    #[test]
    fn a_zero_sector_costs_the_two_axis_budget_and_a_wider_one_more() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/graphs/path-ends.json");
        let graph = crate::model::Graph::from_path(path).unwrap();
        let (kp, kv) = (1.5, 3.0);
        let law = UpdateLaw { r: 0.1, rho1: 6.0, rho2: 2.0, p12: 1.0 / (2.0 * kp), p22: (1.0 + kp) / (2.0 * kp * kv) };
        let basis = BasisBox { lower: vec![-1.0; 2], upper: vec![1.0; 2] };
        let axis = AugmentedAxis::new(&graph, kp, kv, &law, 0.1, 2);
        let solver = SolverSettings::default();
        let inputs = InputBounds { residual_max: 0.1, ..InputBounds::nominal(0.6, 0.16) };
        let worst = |b: &AxisBound| b.position.iter().copied().fold(0.0, f64::max);
        let plain = worst(&best_bound(&axis, &basis, inputs, 0, Some(0.5), &solver).unwrap().unwrap());
        let zero = worst(&AxisBound::with_sector(&axis, &basis, inputs, 0.0, 0, Some(0.5), &solver).unwrap().unwrap());
        let ratio = zero / plain;
        let two_axes = 1f64.hypot(1.0); // ‖(1, 1)‖: the budget shared by both axes
        assert!((two_axes * 0.97..=two_axes * 1.1).contains(&ratio), "{zero} / {plain} = {ratio}");
        let some = worst(&AxisBound::with_sector(&axis, &basis, inputs, 0.2, 0, Some(0.5), &solver).unwrap().unwrap());
        assert!(some >= zero * (1.0 - 1e-3), "{some} < {zero}");
        assert!(AxisBound::with_sector(&axis, &basis, inputs, 100.0, 0, Some(0.5), &solver).unwrap().is_none());
    }

    /// The search finds the minimum of a smooth unimodal function from a bracket that misses it,
    /// and of one that is infinite (infeasible) on one side, as the bound is for large α.
    #[test]
    fn parabolic_search_finds_the_minimum() {
        let smooth = |x: f64| Ok::<f64, ()>((x - 1.3).powi(2) + 2.0);
        let (x, f) = parabolic_minimum(smooth, [-4.0, -1.6, 0.7], 3).unwrap().unwrap();
        assert!((x - 1.3).abs() < 1e-2 && (f - 2.0).abs() < 1e-4, "x = {x}, f = {f}");
        let cliff = |x: f64| Ok::<f64, ()>(if x > 0.5 { f64::INFINITY } else { (x + 0.2f64).powi(2) + (x - 0.5).powi(2) * 0.5 });
        let (x, _) = parabolic_minimum(cliff, [-3.0, -1.0, 1.0], 3).unwrap().unwrap();
        // Minimum at x = 1/30 (3x − 0.1 = 0), inside the feasible side.
        assert!((x - 1.0 / 30.0).abs() < 1e-2, "x = {x}");
        let nowhere = |_: f64| Ok::<f64, ()>(f64::INFINITY);
        assert!(parabolic_minimum(nowhere, [-1.0, 0.0, 1.0], 3).unwrap().is_none());
    }
}
