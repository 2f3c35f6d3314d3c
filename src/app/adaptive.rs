//! The adaptive loop's own certificate (`check --criterion adaptive`, `margin --methods adaptive`):
//! the paper's closed loop (53) — law (29) with the update law (37) — certified robustly in the
//! basis φ(t), with a certified ultimate bound on every vehicle's tracking error in metres
//! (docs/adaptive.md).
//!
//! The target model (basis functions, their weights, the target's initial velocity) comes from a
//! scenario, or from the default validation scenario ([`crate::sim::default_scenario`]); with
//! `w_max` the certificate covers every target with that basis whose weights have `‖w‖ ≤ w_max`
//! on each axis, instead of the scenario's weights only.

use serde::Serialize;

use crate::adaptive::{
    best_bound, bound_at_alpha_like, check_stability, transfer_bound, AugmentedAxis, AxisBound, BasisBox, InputBounds, StabilityCheck,
    UpdateLaw,
};
use crate::app::AppError;
use crate::report::Condition;
use crate::search::bisect_between;
use crate::sim::{AxisBasis, BasisKind, Scenario};
use crate::{Gains, Graph};

/// Order of the functional when none is asked for: order 1 (Wirtinger) is where the robust
/// certificate first reaches the delays the nominal loop tolerates (docs/adaptive.md).
pub const DEFAULT_ADAPTIVE_ORDER: usize = 1;
/// Highest order offered (the LMI grows by one delayed-output block per order).
pub const MAX_ADAPTIVE_ORDER: usize = 2;

/// A horizontal axis of the target's motion (its own certificate each: the loop decouples).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    /// The scenario's `x` axis.
    X,
    /// The scenario's `y` axis.
    Y,
}

crate::report::named_kinds! {
    Axis { X => "x", Y => "y" }
}

/// What the certificate assumes about the target on one axis.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AxisTarget {
    /// `x` or `y`.
    pub axis: Axis,
    /// A box containing φ(t)'s range: each function's own range (sin, cos: [−1, 1]).
    pub basis_box: BasisBox,
    /// `sup |a0(t)|` [m/s²] and `sup |δ(t)|` that the bound uses.
    pub inputs: InputBounds,
    /// `sup |v0(t)|` [m/s] on this axis (enters `δ`).
    pub v_max: f64,
    /// The weights' norm the inputs were computed for: the scenario's `‖w‖`, or `w_max`.
    pub w_norm: f64,
}

/// A validated adaptive-loop certificate request.
#[derive(Debug, Clone)]
pub struct AdaptiveRequest {
    /// The graph.
    pub graph: Graph,
    /// Position gain Kp.
    pub kp: f64,
    /// Velocity gain Kv.
    pub kv: f64,
    /// The integral gain (0: none). Only the envelope certificate covers integral action;
    /// [`check_adaptive`] and [`max_certified_tau`] refuse it.
    pub ki: f64,
    /// The update law (37): r, ρ1, ρ2 from the gains, and P′'s entries (the scenario's, or the
    /// default for Kp, Kv).
    pub law: UpdateLaw,
    /// The constant delay τ ∈ (0, 10³\] \[s\].
    pub tau: f64,
    /// Order of the robust functional, 0..=[`MAX_ADAPTIVE_ORDER`].
    pub order: usize,
    /// The target model of each axis (`x`, then `y`) and its number of basis functions.
    pub axes: Vec<(AxisTarget, usize)>,
    /// Where the target model came from, in words.
    pub target_source: String,
    /// Why the simulated loop of the scenario is not the certified one (mismatch, current,
    /// thrust limits), if it is not.
    pub not_covered: Vec<String>,
}

fn positive(field: &str, v: Option<f64>) -> Result<f64, AppError> {
    match v {
        Some(x) if x.is_finite() && x > 0.0 => Ok(x),
        Some(x) => Err(AppError::invalid(field, format!("{x} must be finite and > 0"))),
        None => Err(AppError::invalid(field, "required by the adaptive loop's update law (37): give it in the gains file")),
    }
}

/// `sup |φ_k|`, the range box side and `sup |∫_0^t φ_k|` of one basis term (∞ when unbounded).
fn term_ranges(kind: BasisKind, omega: f64) -> ((f64, f64), f64) {
    match kind {
        BasisKind::Sin if omega == 0.0 => ((0.0, 0.0), 0.0),
        BasisKind::Sin => ((-1.0, 1.0), 2.0 / omega.abs()),
        BasisKind::Cos if omega == 0.0 => ((1.0, 1.0), f64::INFINITY),
        BasisKind::Cos => ((-1.0, 1.0), 1.0 / omega.abs()),
        BasisKind::Const => ((1.0, 1.0), f64::INFINITY),
    }
}

/// The target model of one axis: φ's box, and the bounds on `a0` and `v0` for the scenario's
/// weights, or for every weight vector with `‖w‖ ≤ w_max`.
fn axis_target(axis: Axis, basis: &AxisBasis, v0: f64, w_max: Option<f64>, tau: f64, law: &UpdateLaw) -> Result<AxisTarget, AppError> {
    if basis.is_empty() {
        return Err(AppError::invalid(
            "scenario",
            format!("target.acceleration.{axis}: the adaptive loop needs at least one basis function"),
        ));
    }
    let ranges: Vec<((f64, f64), f64)> = basis.terms.iter().map(|t| term_ranges(t.kind, t.omega)).collect();
    let sup_phi = |(lo, hi): (f64, f64)| f64::max(f64::abs(lo), f64::abs(hi));
    let weights = basis.weights();
    let (a_max, v_max, w_norm) = match w_max {
        None => {
            let a_max: f64 = ranges.iter().zip(&weights).map(|(r, w)| w.abs() * sup_phi(r.0)).sum();
            // v0(t) = v0(0) + Σ w_k ∫_0^t φ_k: a sin term adds w/ω − (w/ω) cos ωt, a cos term
            // (w/ω) sin ωt, a constant one w t (unbounded unless w = 0).
            let mut centre = v0;
            let mut swing = 0.0;
            for (term, w) in basis.terms.iter().zip(&weights) {
                match term.kind {
                    BasisKind::Sin if term.omega == 0.0 => {}
                    BasisKind::Sin => {
                        centre += w / term.omega;
                        swing += (w / term.omega).abs();
                    }
                    BasisKind::Cos if term.omega != 0.0 => swing += (w / term.omega).abs(),
                    _ if *w == 0.0 => {}
                    _ => swing = f64::INFINITY,
                }
            }
            (a_max, centre.abs() + swing, weights.iter().map(|w| w * w).sum::<f64>().sqrt())
        }
        Some(w) => {
            let a_max = w * ranges.iter().map(|r| sup_phi(r.0).powi(2)).sum::<f64>().sqrt();
            let v_max = v0.abs() + w * ranges.iter().map(|r| r.1.powi(2)).sum::<f64>().sqrt();
            (a_max, v_max, w)
        }
    };
    if !v_max.is_finite() {
        return Err(AppError::invalid(
            "scenario",
            format!("target.acceleration.{axis}: a constant (or zero-frequency cos) term makes the target's velocity unbounded, so the delayed-target term has no bound"),
        ));
    }
    let delta_max = tau * (law.p12.abs() * v_max + law.p22.abs() * a_max);
    let basis_box = BasisBox { lower: ranges.iter().map(|r| r.0 .0).collect(), upper: ranges.iter().map(|r| r.0 .1).collect() };
    Ok(AxisTarget { axis, basis_box, inputs: InputBounds::nominal(a_max, delta_max), v_max, w_norm })
}

/// Parts of a scenario's simulated loop that the certificate (exact feedback linearization of
/// the nominal model) does not cover.
fn uncovered(scenario: &Scenario) -> Vec<String> {
    let mut out = Vec::new();
    if scenario.plant != scenario.nominal {
        out.push("the plant's parameters differ from the controller's model (mismatch)".to_string());
    }
    if scenario.current != [0.0, 0.0] {
        out.push(format!("a current {:?} m/s", scenario.current));
    }
    if let Some(r) = &scenario.rotary_current {
        out.push(format!("a turning current ({} m/s, one turn in {} s)", r.amplitude, r.period));
    }
    if scenario.thrust_limit.is_some() {
        out.push("thrust limits (saturation)".to_string());
    }
    if scenario.delay.is_some() {
        out.push("a time-varying delay profile (the certificate is for the constant tau)".to_string());
    }
    if scenario.topology.is_some() {
        out.push("a switching topology".to_string());
    }
    out
}

/// The order from a criterion name's suffix (`""` or `":N"`) and an `--order` flag, which must
/// agree when both are given.
pub fn order_of(suffix: &str, flag: Option<usize>) -> Result<Option<usize>, AppError> {
    let named = match suffix {
        "" => None,
        s => Some(
            s.strip_prefix(':')
                .and_then(|n| n.parse::<usize>().ok())
                .ok_or_else(|| AppError::invalid("criterion", format!("`adaptive{s}`: write adaptive or adaptive:N")))?,
        ),
    };
    match (named, flag) {
        (Some(a), Some(b)) if a != b => Err(AppError::invalid("order", format!("--order {b} contradicts --criterion adaptive:{a}"))),
        (a, b) => Ok(a.or(b)),
    }
}

impl AdaptiveRequest {
    /// `scenario`: the target model (and P′ if it gives one); `None` is the default validation
    /// scenario. `w_max`: certify every weight vector with `‖w‖ ≤ w_max` per axis.
    pub fn new(
        graph: Graph,
        gains: &Gains,
        tau: f64,
        order: Option<usize>,
        scenario: Option<(&Scenario, String)>,
        w_max: Option<f64>,
    ) -> Result<Self, AppError> {
        gains.validate()?;
        let order = order.unwrap_or(DEFAULT_ADAPTIVE_ORDER);
        if order > MAX_ADAPTIVE_ORDER {
            return Err(AppError::invalid(
                "order",
                format!("order = {order}: the adaptive certificate offers orders 0..={MAX_ADAPTIVE_ORDER}"),
            ));
        }
        if !(tau.is_finite() && tau > 0.0 && tau <= 1e3) {
            return Err(AppError::invalid("tau", format!("tau = {tau} must be in (0, 1e3] s")));
        }
        if let Some(w) = w_max {
            if !(w.is_finite() && (0.0..=1e6).contains(&w)) {
                return Err(AppError::invalid("w_max", format!("w_max = {w} must be in [0, 1e6]")));
            }
        }
        let (r, rho1) = (positive("r", gains.r)?, positive("rho1", gains.rho1)?);
        let rho2 = match gains.rho2 {
            Some(x) if x.is_finite() && x >= 0.0 => x,
            Some(x) => return Err(AppError::invalid("rho2", format!("{x} must be finite and >= 0"))),
            None => return Err(AppError::invalid("rho2", "required by the adaptive loop's update law (37): give it in the gains file")),
        };
        let default;
        let (scenario, source) = match scenario {
            Some((s, source)) => (s, source),
            None => {
                default = crate::sim::default_scenario(&graph, gains, crate::sim::Law::Theorem2, tau)
                    .map_err(|e| AppError::invalid("scenario", e.to_string()))?;
                (&default, "the default validation scenario's target (the paper's Example 2 basis and weights)".to_string())
            }
        };
        if scenario.graph.n() != graph.n() {
            return Err(AppError::invalid("scenario", format!("its graph has {} vehicles, the graph {}", scenario.graph.n(), graph.n())));
        }
        let p = if scenario.p_prime_given { scenario.p_prime } else { crate::sim::PPrime::lyapunov_default(gains.kp, gains.kv) };
        let law = UpdateLaw { r, rho1, rho2, p12: p.p12, p22: p.p22 };
        let target = &scenario.target;
        let axes = vec![
            (axis_target(Axis::X, &target.x, target.velocity[0], w_max, tau, &law)?, target.x.len()),
            (axis_target(Axis::Y, &target.y, target.velocity[1], w_max, tau, &law)?, target.y.len()),
        ];
        let source = match w_max {
            Some(w) => {
                format!("{source} with its weights replaced by every weight vector of norm <= {} (--w-max)", crate::report::number(w))
            }
            None => source,
        };
        let not_covered = uncovered(scenario);
        let ki = gains.integral().unwrap_or(0.0);
        Ok(AdaptiveRequest { graph, kp: gains.kp, kv: gains.kv, ki, law, tau, order, axes, target_source: source, not_covered })
    }

    pub(crate) fn axis(&self, m: usize, tau: f64) -> AugmentedAxis {
        AugmentedAxis::new(&self.graph, self.kp, self.kv, &self.law, tau, m).with_integral(self.ki)
    }

    /// The bound search's decay-rate scale: the loop frozen at φ = 0 (in every box) is the
    /// nominal loop beside estimates decaying at ρ1 or faster.
    pub(crate) fn decay_scale(&self) -> Option<f64> {
        let rate = match self.ki > 0.0 {
            false => crate::delay::tracking_decay_rate(&self.graph, self.kp, self.kv, self.tau).ok(),
            true => crate::lkf::LkfSystem::tracking_with_integral(&self.graph, self.kp, self.kv, self.ki)
                .ok()
                .and_then(|s| s.delay_system().ok())
                .and_then(|s| crate::delay::decay_rate(&s, self.tau).ok()),
        };
        rate.map(|d| d.exact.min(self.law.rho1)).filter(|s| s.is_finite() && *s > 0.0)
    }
}

/// One axis's certificate.
#[derive(Debug, Clone, Serialize)]
pub struct AxisReport {
    /// What the certificate assumes about the target on this axis.
    pub target: AxisTarget,
    /// The robust stability certificate of the unforced loop on this axis.
    pub stability: StabilityCheck,
    /// `None` when no invariant set verified.
    pub bound: Option<AxisBound>,
}

/// The certified ultimate bound over both axes: `lim sup ‖e_p,i(t)‖ ≤ position_m[i]`.
#[derive(Debug, Clone, Serialize)]
pub struct UltimateBound {
    /// Max over vehicles \[m\].
    pub position_m: f64,
    /// Max over vehicles [m/s].
    pub velocity_m_s: f64,
    /// `lim sup ‖e_p,i‖` per vehicle \[m\].
    pub per_vehicle_position_m: Vec<f64>,
    /// `lim sup ‖e_v,i‖` per vehicle \[m/s\].
    pub per_vehicle_velocity_m_s: Vec<f64>,
    /// The weight bound per axis the inputs were computed for (`[x, y]`).
    pub w_max: [f64; 2],
}

/// The outcome of `check --criterion adaptive`.
#[derive(Debug, Clone, Serialize)]
pub struct AdaptiveReport {
    /// `adaptive:N`, N the order.
    pub criterion: String,
    /// Robust exponential stability of the unforced loop on both axes, verified.
    pub certified: bool,
    /// Order of the robust functional.
    pub order: usize,
    /// The delay τ \[s\].
    pub tau: f64,
    /// Position gain Kp.
    pub kp: f64,
    /// Velocity gain Kv.
    pub kv: f64,
    /// The update law (37)'s parameters and P′'s entries it uses.
    pub update_law: UpdateLaw,
    /// The certified ultimate bound over both axes; `None` when an axis has none verified.
    pub ultimate_bound: Option<UltimateBound>,
    /// Each axis's certificate (`x`, then `y`).
    pub axes: Vec<AxisReport>,
    /// Every LMI of the stability certificates, axis-prefixed, in the "M ≺ 0" convention.
    pub conditions: Vec<Condition>,
    /// Where the target model came from, in words.
    pub target_source: String,
    /// What the certificate covers, in words.
    pub covers: String,
    /// Remarks: a bound that did not verify, and what of the scenario's loop is not covered.
    pub notes: Vec<String>,
    /// Wall time \[s\].
    pub seconds: f64,
}

fn combine(axes: &[AxisReport], n: usize) -> Option<UltimateBound> {
    // Per axis `(position, velocity)` per vehicle: the verified bound, or 0 on an axis without
    // input whose unforced loop is certified exponentially stable.
    let per_axis: Vec<(Vec<f64>, Vec<f64>)> = axes
        .iter()
        .map(|a| match &a.bound {
            Some(b) => Some((b.position.clone(), b.velocity.clone())),
            None if a.stability.certified && a.target.inputs.is_zero() => Some((vec![0.0; n], vec![0.0; n])),
            None => None,
        })
        .collect::<Option<_>>()?;
    let position: Vec<f64> = (0..n).map(|i| per_axis.iter().map(|b| b.0[i].powi(2)).sum::<f64>().sqrt()).collect();
    let velocity: Vec<f64> = (0..n).map(|i| per_axis.iter().map(|b| b.1[i].powi(2)).sum::<f64>().sqrt()).collect();
    Some(UltimateBound {
        position_m: position.iter().copied().fold(0.0, f64::max),
        velocity_m_s: velocity.iter().copied().fold(0.0, f64::max),
        per_vehicle_position_m: position,
        per_vehicle_velocity_m_s: velocity,
        w_max: [axes[0].target.w_norm, axes[1].target.w_norm],
    })
}

const COVERS: &str = "the paper's closed loop (53) per axis: law (29) with the update law (37), constant delay tau, every \
variation of phi(t) inside the stated box, exact feedback linearization of the vehicles (plant = the controller's model, \
no current, no saturation)";

/// Certifies the adaptive loop at `request.tau` and bounds its tracking error.
pub fn check_adaptive(request: &AdaptiveRequest) -> Result<AdaptiveReport, AppError> {
    crate::app::error::refuse_ki(request.ki, "the adaptive loop's certificate")?;
    let t0 = std::time::Instant::now();
    let solver = lmi::SolverSettings::default();
    let scale = request.decay_scale();
    let mut axes: Vec<AxisReport> = Vec::new();
    let mut solved: Vec<AugmentedAxis> = Vec::new();
    for (target, m) in &request.axes {
        let axis = request.axis(*m, request.tau);
        // An earlier axis with the same loop and box: its stability LMIs are these, bit for bit.
        let twin = solved.iter().zip(&axes).find(|(a, r)| **a == axis && r.target.basis_box == target.basis_box).map(|(_, r)| r);
        let stability = match twin {
            Some(r) => StabilityCheck { seconds: 0.0, ..r.stability.clone() },
            None => check_stability(&axis, &target.basis_box, request.order, &solver)?,
        };
        let transferred = match twin.and_then(|r| r.bound.as_ref()) {
            Some(b) if stability.certified => transfer_bound(b, &axis, &target.basis_box, target.inputs, &solver)?,
            _ => None,
        };
        // The twin's best α is this axis's too (same loop; only the inputs' ratio differs): one solve.
        let at_twin = match (&transferred, twin.and_then(|r| r.bound.as_ref())) {
            (None, Some(b)) if stability.certified => bound_at_alpha_like(b, &axis, &target.basis_box, target.inputs, &solver)?,
            _ => None,
        };
        let bound = match transferred.or(at_twin) {
            Some(b) => Some(b),
            None if stability.certified => best_bound(&axis, &target.basis_box, target.inputs, request.order, scale, &solver)?,
            None => None,
        };
        axes.push(AxisReport { target: target.clone(), stability, bound });
        solved.push(axis);
    }
    let certified = axes.iter().all(|a| a.stability.certified);
    let conditions = axes
        .iter()
        .flat_map(|a| a.stability.conditions.iter().map(move |c| Condition { name: format!("{}: {}", a.target.axis, c.name), ..c.clone() }))
        .collect();
    let mut notes = Vec::new();
    if certified && axes.iter().any(|a| a.bound.is_none() && !a.target.inputs.is_zero()) {
        notes.push("stable, but no invariant set verified for the ultimate bound (the bound LMI failed the independent check)".to_string());
    }
    for reason in &request.not_covered {
        notes.push(format!("the scenario's simulated loop has {reason}: the bound does not cover it"));
    }
    Ok(AdaptiveReport {
        criterion: format!("adaptive:{}", request.order),
        certified,
        order: request.order,
        tau: request.tau,
        kp: request.kp,
        kv: request.kv,
        update_law: request.law,
        ultimate_bound: combine(&axes, request.graph.n()),
        axes,
        conditions,
        target_source: request.target_source.clone(),
        covers: COVERS.to_string(),
        notes,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// The largest delay at which the unforced adaptive loop is certified.
#[derive(Debug, Clone, Serialize)]
pub struct AdaptiveMaxTau {
    /// Order of the robust functional.
    pub order: usize,
    /// The largest τ that passed verification on both axes (`None` if none did).
    pub certified: Option<f64>,
    /// The bisection's upper bracket and where it came from.
    pub upper: f64,
    /// Where `upper` came from, in words.
    pub upper_source: &'static str,
    /// Relative tolerance of the bisection.
    pub rel_tol: f64,
    /// Every delay tested \[s\], in order, and whether both axes passed there.
    pub tested: Vec<(f64, bool)>,
    /// Wall time \[s\].
    pub seconds: f64,
}

/// Bisects `(0, upper]` for the largest τ certified on both axes (the update law's τ r terms
/// change with τ, so each τ is a new system); `upper` is the nominal loop's exact margin, which no
/// certificate of a loop containing the nominal one (φ = 0 is in the box) can exceed.
pub fn max_certified_tau(
    request: &AdaptiveRequest,
    upper: f64,
    upper_source: &'static str,
    rel_tol: f64,
) -> Result<AdaptiveMaxTau, AppError> {
    crate::app::error::refuse_ki(request.ki, "the adaptive loop's certificate")?;
    let t0 = std::time::Instant::now();
    let solver = lmi::SolverSettings::default();
    let mut tested = Vec::new();
    let mut passes = |tau: f64| -> Result<bool, AppError> {
        let mut ok = true;
        for (target, m) in &request.axes {
            if ok {
                ok = check_stability(&request.axis(*m, tau), &target.basis_box, request.order, &solver)?.certified;
            }
        }
        tested.push((tau, ok));
        Ok(ok)
    };
    let top = upper * (1.0 - rel_tol);
    let pass =
        if passes(top)? { top } else { bisect_between(0.0, top, |lo, hi| hi - lo <= rel_tol * hi || hi < 1e-6 * upper, &mut passes)?.pass };
    let certified = (pass > 0.0).then_some(pass);
    Ok(AdaptiveMaxTau { order: request.order, certified, upper, upper_source, rel_tol, tested, seconds: t0.elapsed().as_secs_f64() })
}
