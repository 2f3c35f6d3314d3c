//! `check --criterion envelope`: the operating-envelope certificate of the paper's adaptive
//! loop on the real vehicle (`crate::robust`, docs/robustness.md), from a scenario that
//! states the model error (`uncertainty`), the current (`current_max`) and the thrust limits
//! (`thrust_limit`, else the vehicle file's `thrust_max`).

use std::collections::BTreeMap;

use serde::Serialize;

use super::adaptive::{AdaptiveRequest, AxisTarget};
use super::AppError;
use crate::robust::{CoefficientBox, EnvelopeAxis, EnvelopeBound, EnvelopeCertificate, EnvelopeProblem, Failure, HeadingLoop};
use crate::sim::{Estimator, InitialErrors, Law, Scenario, ThrustLimit};
use crate::{Gains, Graph};

/// A validated envelope request.
#[derive(Debug, Clone)]
pub struct EnvelopeRequest {
    /// The adaptive loop (graph, gains, update law, τ, order, target model) the envelope is of.
    pub adaptive: AdaptiveRequest,
    /// The envelope problem: both axes, the coefficient box, the current, the heading loop, the
    /// thrust limits and the initial state.
    pub problem: EnvelopeProblem,
    /// What the certificate assumes (echoed in the outcome).
    pub assumptions: Assumptions,
    /// Where the scenario came from.
    pub source: String,
}

/// What the certificate assumes about the vehicles and the target (echoed in the outcome).
#[derive(Debug, Clone, Serialize)]
pub struct Assumptions {
    /// Relative bound per coefficient (`true = model (1 + ε)`, `|ε| ≤ bound`).
    pub uncertainty: BTreeMap<String, f64>,
    /// `sup ‖V_c‖` [m/s], a uniform current of unknown direction.
    pub current_max: f64,
    /// `sup ‖V̇_c‖` [m/s²], how fast it may change (0: constant).
    pub current_rate_max: f64,
    /// The thrust limits checked; `None`: none stated (the thrust is bounded, not checked).
    pub thrust_limit: Option<ThrustLimit>,
    /// Where the limits come from (the scenario's `thrust_limit`, the vehicle file's `thrust_max`),
    /// or that none is stated.
    pub thrust_source: String,
    /// Per axis: φ's box and the target's input bounds.
    pub target: Vec<AxisTarget>,
    /// `sup ‖v0(t)‖` [m/s].
    pub target_speed_m_s: f64,
    /// The fraction of the modelled damping and Coriolis forces cancelled (1: the paper's law).
    pub cancellation: f64,
    /// The delays covered.
    pub delay: DelayCovered,
    /// The stated bounds on every vehicle's initial errors the certificate covers; absent: the
    /// scenario's own initial state.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub initial_errors: Option<InitialErrors>,
}

/// The delays the certificate covers: one constant `τ`, or every `τ(t)` in `[tau_min, tau_max]`
/// however it varies (docs/robustness.md#a-time-varying-delay).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct DelayCovered {
    /// `constant`, or the scenario's profile kind (`sampled`, `random`, …).
    pub kind: DelayKind,
    /// The smallest delay \[s\].
    pub tau_min: f64,
    /// The largest delay \[s\].
    pub tau_max: f64,
    /// The update law's `τ` (its `τ r` terms and the bound on `δ`): the largest delay \[s\].
    pub law_tau: f64,
    /// The functional's delay `h` \[s\], the middle of the range.
    pub reference: f64,
    /// `sup |τ(t) − h|` \[s\] (0 for a constant delay).
    pub deviation: f64,
}

pub use crate::sim::DelayKind;

impl DelayCovered {
    /// The scenario's delay, or the constant `tau` when given (refused for a scenario whose
    /// delay varies, unless it is the range's top, the update law's own `τ`).
    fn of(scenario: &Scenario, tau: Option<f64>) -> Result<DelayCovered, AppError> {
        let varying = scenario.delay.as_ref().filter(|p| !matches!(p, crate::sim::DelayProfile::Constant { .. }));
        let Some(profile) = varying else {
            let tau = tau.unwrap_or(scenario.tau);
            return Ok(DelayCovered {
                kind: DelayKind::Constant,
                tau_min: tau,
                tau_max: tau,
                law_tau: tau,
                reference: tau,
                deviation: 0.0,
            });
        };
        let (lo, hi) = profile.bounds();
        if let Some(t) = tau.filter(|t| *t != scenario.tau) {
            return Err(AppError::invalid(
                "tau",
                format!(
                    "this scenario's delay is {} between {} and {} s, and the certificate covers that range; a constant tau = {} would be another loop: remove `delay` from the scenario to certify a constant delay",
                    profile.kind(),
                    crate::report::number(lo),
                    crate::report::number(hi),
                    crate::report::number(t)
                ),
            ));
        }
        let reference = 0.5 * (lo + hi);
        Ok(DelayCovered { kind: profile.kind(), tau_min: lo, tau_max: hi, law_tau: scenario.tau, reference, deviation: 0.5 * (hi - lo) })
    }

    /// What the certificate covers of the delay, in words.
    fn covers(&self) -> String {
        match self.deviation > 0.0 {
            false => "constant delay tau".to_string(),
            true => format!(
                "every delay tau(t) in [{}, {}] s however it varies ({} profile: sampled packets, losses and jumps included)",
                crate::report::number(self.tau_min),
                crate::report::number(self.tau_max),
                self.kind
            ),
        }
    }
}

/// The scenario's initial errors on axis `ax` (0 north, 1 east), `[E_p; E_v]` padded with zeros
/// to `dim`: the estimates and integrators start at 0, as in the simulator. `initial` surge and
/// sway are over ground (the simulator stores them minus the current), so the ground velocity
/// is `R(ψ)(u, v)` whatever the current.
pub(crate) fn initial_errors(scenario: &Scenario, ax: usize, dim: usize) -> Vec<f64> {
    let (n, target) = (scenario.initial.len(), &scenario.target);
    let mut x = vec![0.0; dim.max(2 * n)];
    for (i, v) in scenario.initial.iter().enumerate() {
        let (s, c) = v.eta[2].sin_cos();
        let ground = [c * v.surge - s * v.sway, s * v.surge + c * v.sway];
        x[i] = v.eta[ax] - target.position[ax];
        x[n + i] = ground[ax] - target.velocity[ax];
    }
    x
}

/// Places the initial errors `[E_p; E_v]` of both axes (the first `2n` entries of each; the
/// rest, the estimates and integrators, start at 0) into the scenario's vehicles: positions
/// `p0(0) + E_p,i` and ground velocities `v0(0) + E_v,i`, in body axes at each vehicle's own
/// heading. Headings and yaw rates are kept. The inverse of the mapping the certificate reads.
pub fn place_initial_errors(scenario: &mut Scenario, errors: [&[f64]; 2]) {
    let (n, target) = (scenario.initial.len(), scenario.target.clone());
    for (i, v) in scenario.initial.iter_mut().enumerate() {
        let at = |ax: usize, k: usize| errors[ax].get(k).copied().unwrap_or(0.0);
        v.eta[0] = target.position[0] + at(0, i);
        v.eta[1] = target.position[1] + at(1, i);
        let ground = [target.velocity[0] + at(0, n + i), target.velocity[1] + at(1, n + i)];
        let (s, c) = v.eta[2].sin_cos();
        v.surge = c * ground[0] + s * ground[1];
        v.sway = -s * ground[0] + c * ground[1];
    }
}

/// The scenario's `initial_errors` as the certificate takes them (`[position, velocity]` per
/// vehicle), refused naming the field when a vehicle of `initial` lies outside: the certificate
/// must cover the run the scenario simulates.
fn stated_initial_errors(scenario: &Scenario) -> Result<Option<[f64; 2]>, AppError> {
    let Some(e) = scenario.initial_errors else { return Ok(None) };
    let n = scenario.initial.len();
    let (x, y) = (initial_errors(scenario, 0, 2 * n), initial_errors(scenario, 1, 2 * n));
    for i in 0..n {
        let (p, v) = (x[i].hypot(y[i]), x[n + i].hypot(y[n + i]));
        let slack = |b: f64| b * (1.0 + 1e-12);
        if p > slack(e.position_m) || v > slack(e.velocity_m_s) {
            return Err(AppError::invalid(
                "initial_errors",
                format!(
                    "vehicle {} starts {} m and {} m/s from the target, outside position_m = {} m, velocity_m_s = {} m/s: the certificate must cover the run the scenario simulates",
                    i + 1,
                    crate::report::number(p),
                    crate::report::number(v),
                    crate::report::number(e.position_m),
                    crate::report::number(e.velocity_m_s)
                ),
            ));
        }
    }
    Ok(Some([e.position_m, e.velocity_m_s]))
}

/// `wrap(a)` into `[−π, π)`.
fn wrap(a: f64) -> f64 {
    use std::f64::consts::PI;
    (a + PI).rem_euclid(2.0 * PI) - PI
}

impl EnvelopeRequest {
    /// The request for `scenario` (its graph and gains unless given), at `tau` (the
    /// scenario's unless given), order `order` of the functional.
    pub fn new(
        scenario: (Scenario, String),
        graph: Option<Graph>,
        gains: Option<Gains>,
        tau: Option<f64>,
        order: Option<usize>,
    ) -> Result<Self, AppError> {
        let (scenario, source) = scenario;
        if scenario.law != Law::Theorem2 || scenario.estimator != Estimator::Adaptive {
            return Err(AppError::invalid(
                "scenario",
                "the envelope certificate covers the paper's adaptive loop (law theorem2, estimator adaptive); this scenario runs another",
            ));
        }
        // The certificate is for one graph: a scenario whose topology switches is outside what
        // it proves (refused, not certified wrongly). A delay that varies is covered by its range.
        let delay = DelayCovered::of(&scenario, tau)?;
        if scenario.topology.is_some() {
            return Err(AppError::invalid(
                "topology",
                "the envelope certificate covers one fixed graph; this scenario switches topology (margin --graphs certifies switching for the nominal loop)",
            ));
        }
        let graph = graph.unwrap_or_else(|| scenario.graph.clone());
        let gains = gains.unwrap_or_else(|| scenario.gains.clone());
        let tau = delay.law_tau;
        let adaptive = AdaptiveRequest::new(graph, &gains, tau, order, Some((&scenario, source.clone())), None)?;
        let initial_axis = |ax: usize, dim: usize| initial_errors(&scenario, ax, dim);
        let axes: Vec<EnvelopeAxis> = adaptive
            .axes
            .iter()
            .enumerate()
            .map(|(k, (t, m))| EnvelopeAxis {
                axis: adaptive.axis(*m, tau).read_at(delay.reference),
                basis: t.basis_box.clone(),
                target: t.inputs,
                initial: initial_axis(k, adaptive.axis(*m, tau).dim()),
            })
            .collect();
        let target_speed = adaptive.axes[0].0.v_max.hypot(adaptive.axes[1].0.v_max);
        let (thrust, thrust_source) = match (scenario.thrust_limit, scenario.nominal.thrust_max) {
            (Some(l), _) => (Some(l), "the scenario's thrust_limit".to_string()),
            (None, Some(l)) => (Some(l), "the vehicle file's thrust_max".to_string()),
            (None, None) => (None, "none stated: the thrust is bounded but not checked against a limit".to_string()),
        };
        let heading = HeadingLoop { kp: scenario.heading.kp, kd: scenario.heading.kd, ki: scenario.heading.ki };
        let (current_max, current_rate_max) = scenario.current_bounds();
        let heading_initial = scenario.initial.iter().map(|v| [wrap(v.eta[2] - scenario.heading.psi), v.yaw_rate]).collect();
        let problem = EnvelopeProblem {
            axes: [axes[0].clone(), axes[1].clone()],
            order: adaptive.order,
            decay_scale: adaptive.decay_scale(),
            target_speed,
            model: CoefficientBox { model: scenario.nominal.clone(), bound: scenario.uncertainty.clone() },
            current_max,
            current_rate_max,
            heading,
            heading_initial,
            thrust,
            cancellation: scenario.cancellation,
            delay_deviation: delay.deviation,
            initial_errors: stated_initial_errors(&scenario)?,
        };
        let assumptions = Assumptions {
            uncertainty: scenario.uncertainty.clone(),
            current_max,
            current_rate_max,
            thrust_limit: thrust,
            thrust_source,
            target: adaptive.axes.iter().map(|(t, _)| t.clone()).collect(),
            target_speed_m_s: target_speed,
            cancellation: scenario.cancellation,
            delay,
            initial_errors: scenario.initial_errors,
        };
        Ok(EnvelopeRequest { adaptive, problem, assumptions, source })
    }
}

/// The outcome of `check --criterion envelope`: the certificate ([`EnvelopeCertificate`]:
/// `certified`, `failed`, `reason`, `envelope`, `ultimate_bound`, `residual`, `ultimate`,
/// `heading`, `iterations`, flattened into the JSON) with what it assumed and covers.
#[derive(Debug, Clone, Serialize)]
pub struct EnvelopeOutcome {
    /// `envelope:N`, N the order of the functional.
    pub criterion: String,
    /// The update law's τ \[s\]: the constant delay, or the top of a varying delay's range (`assumptions.delay`).
    pub tau: f64,
    /// Position gain Kp.
    pub kp: f64,
    /// Velocity gain Kv.
    pub kv: f64,
    /// The integral gain when the law has integral action.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ki: Option<f64>,
    /// The certificate (flattened: its keys are this object's).
    #[serde(flatten)]
    pub certificate: EnvelopeCertificate,
    /// What the certificate assumed.
    pub assumptions: Assumptions,
    /// What a positive answer covers, and what it does not.
    pub covers: String,
    /// What it does not cover, in words.
    pub not_covered: String,
    /// Where the scenario came from, in words.
    pub scenario: String,
    /// Wall time \[s\].
    pub seconds: f64,
}

/// The stated current in words: `current up to 0.2 m/s`, `…, changing at most 0.001 m/s²`.
pub(crate) fn current_words(speed: f64, rate: f64) -> String {
    let shown = crate::report::number;
    match rate > 0.0 {
        false => format!("current up to {} m/s", shown(speed)),
        true => format!("current up to {} m/s changing at most {rate:.3e} m/s²", shown(speed)),
    }
}

/// What a positive answer covers, around the delay's words and the initial states.
fn covers(delay: &DelayCovered, initial: Option<InitialErrors>) -> String {
    let start = match initial {
        None => "the scenario's initial state (held before t = 0)".to_string(),
        Some(e) => format!(
            "every initial state with each vehicle within {} m and {} m/s of the target, the headings and yaw rates the scenario's (held before t = 0)",
            crate::report::number(e.position_m),
            crate::report::number(e.velocity_m_s)
        ),
    };
    format!(
        "the paper's adaptive loop (53) on the 3-DOF vehicles: law (29) and update law (37) through the controller's nominal \
feedback linearization, every plant whose coefficients lie in the stated box, every uniform current up to current_max changing \
at most current_rate_max (a constant one when 0), the heading loop, {}, {start}: the state stays in the envelope, the commanded thrust \
within the limits, and the errors converge to the ultimate bound",
        delay.covers()
    )
}

/// What it does not cover.
fn not_covered(delay: &DelayCovered) -> String {
    let delays = if delay.deviation > 0.0 { "delays outside that range" } else { "time-varying delays, lost packets" };
    format!(
        "currents changing faster than current_rate_max or not uniform over the vehicle (shear), a vehicle that is not neutrally \
buoyant in a changing current, waves, unmodelled dynamics (thruster lag, coupling to heave, roll and pitch), {delays} and \
switching topologies"
    )
}

/// Certifies the envelope.
pub fn check_envelope(request: &EnvelopeRequest) -> Result<EnvelopeOutcome, AppError> {
    let t0 = std::time::Instant::now();
    let certificate = request.problem.certify(&lmi::SolverSettings::default())?;
    let a = &request.adaptive;
    Ok(EnvelopeOutcome {
        criterion: format!("envelope:{}", a.order),
        tau: a.tau,
        kp: a.kp,
        kv: a.kv,
        ki: Some(a.ki).filter(|&k| k > 0.0),
        certificate,
        assumptions: request.assumptions.clone(),
        covers: {
            let mut text = covers(&request.assumptions.delay, request.assumptions.initial_errors);
            if a.ki > 0.0 {
                text.push_str(&format!("; the law with integral action ki = {} (states Z appended to each axis)", a.ki));
            }
            let heading_ki = request.problem.heading.ki;
            if heading_ki > 0.0 {
                text.push_str(&format!("; the heading law with integral action heading.ki = {heading_ki} (its 3-state loop)"));
            }
            text
        },
        not_covered: not_covered(&request.assumptions.delay),
        scenario: request.source.clone(),
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// Relative tolerance of [`max_envelope_tau`]'s bisection: each test is a full envelope
/// certificate (0.4–4 s), so 1 % (seven tests from the exact margin) rather than the LKF
/// searches' 10⁻³.
pub const ENVELOPE_REL_TOL: f64 = 1e-2;

/// The smallest delay [`max_envelope_tau`] tests, as a fraction of its upper bracket: when the
/// certificate fails there too the search stops (two tests instead of twenty on the way to
/// zero) and reports that no tested delay is certified.
pub const ENVELOPE_FLOOR: f64 = 1e-3;

/// One τ tested by [`max_envelope_tau`].
#[derive(Debug, Clone, Serialize)]
pub struct EnvelopeTest {
    /// The delay tested \[s\].
    pub tau: f64,
    /// The envelope certificate passed there.
    pub certified: bool,
    /// The constraint that failed there.
    pub failed: Option<Failure>,
}

/// `margin --methods envelope --scenario S` (`details.envelope`): the largest delay at which the
/// envelope certificate holds from the scenario's initial state.
#[derive(Debug, Clone, Serialize)]
pub struct EnvelopeMaxTau {
    /// Order of the functional.
    pub order: usize,
    /// The largest τ whose envelope certificate passed (`None` if none did).
    pub certified: Option<f64>,
    /// The certified ultimate bound at that τ.
    pub ultimate_bound: Option<EnvelopeBound>,
    /// The smallest τ tested above the certified one that failed, with the constraint and its
    /// numbers (`None` when nothing is certified: then `tested` lists each failure).
    pub failed_above: Option<FailedAt>,
    /// The bisection's upper bracket (the nominal loop's exact margin: no certificate of a loop
    /// containing the nominal one exceeds it) and where it came from.
    pub upper: f64,
    /// Where `upper` came from, in words.
    pub upper_source: &'static str,
    /// Relative tolerance of the bisection ([`ENVELOPE_REL_TOL`]).
    pub rel_tol: f64,
    /// Every delay tested, in order.
    pub tested: Vec<EnvelopeTest>,
    /// What the certificates assume.
    pub assumptions: Assumptions,
    /// Where the scenario came from, in words.
    pub scenario: String,
    /// Wall time \[s\].
    pub seconds: f64,
}

/// Where the envelope search's first failure above the certified τ lies.
#[derive(Debug, Clone, Serialize)]
pub struct FailedAt {
    /// The delay \[s\].
    pub tau: f64,
    /// The constraint that failed there.
    pub failed: Option<Failure>,
    /// The failure in words, with its numbers.
    pub reason: Option<String>,
}

/// The largest τ below `upper` at which the envelope certificate (graph and gains as given, the
/// scenario's vehicles, model error, current, thrust limits and initial state) holds: tested at
/// `upper (1 − ENVELOPE_REL_TOL)`, else at the scenario's own τ, else at
/// [`ENVELOPE_FLOOR`]` · upper`, and bisected between the largest that passes and the failure
/// above it. The certificate is not proved monotone in τ: what is reported is
/// the largest τ that passed among those tested, each one certified in full; nothing untested
/// is claimed.
pub fn max_envelope_tau(
    scenario: &(Scenario, String),
    graph: &Graph,
    gains: &Gains,
    order: Option<usize>,
    upper: (f64, &'static str),
) -> Result<EnvelopeMaxTau, AppError> {
    let t0 = std::time::Instant::now();
    if let Some(profile) = scenario.0.delay.as_ref().filter(|p| !matches!(p, crate::sim::DelayProfile::Constant { .. })) {
        let (lo, hi) = profile.bounds();
        return Err(AppError::invalid(
            "delay",
            format!(
                "max_tau.envelope is the largest constant delay with a certified envelope; this scenario's delay is {} between {} and {} s: check --criterion envelope certifies that range",
                profile.kind(),
                crate::report::number(lo),
                crate::report::number(hi)
            ),
        ));
    }
    let request_at = |tau: f64| EnvelopeRequest::new(scenario.clone(), Some(graph.clone()), Some(gains.clone()), Some(tau), order);
    // Refuse a bad scenario, graph or gains before any solve (at a τ inside the bracket).
    let first = request_at(0.5 * upper.0)?;
    let mut tested: Vec<EnvelopeTest> = Vec::new();
    let mut best: Option<(f64, EnvelopeCertificate)> = None;
    let mut failed_above: Option<FailedAt> = None;
    let mut passes = |tau: f64| -> Result<bool, AppError> {
        let certificate = request_at(tau)?.problem.certify(&lmi::SolverSettings::default())?;
        let certified = certificate.certified;
        tested.push(EnvelopeTest { tau, certified, failed: certificate.failed });
        if certified {
            if best.as_ref().is_none_or(|(t, _)| tau > *t) {
                best = Some((tau, certificate));
            }
        } else if failed_above.as_ref().is_none_or(|f| tau < f.tau) {
            failed_above = Some(FailedAt { tau, failed: certificate.failed, reason: certificate.reason });
        }
        Ok(certified)
    };
    let top = upper.0 * (1.0 - ENVELOPE_REL_TOL);
    let floor = ENVELOPE_FLOOR * upper.0;
    let own = scenario.0.tau;
    let bisect = |pass: f64, fail: f64, passes: &mut dyn FnMut(f64) -> Result<bool, AppError>| {
        crate::search::bisect_between(pass, fail, |lo, hi| hi - lo <= ENVELOPE_REL_TOL * hi, passes).map(|b| b.pass)
    };
    if !passes(top)? {
        if own > floor && own < top {
            if passes(own)? {
                bisect(own, top, &mut passes)?;
            } else if passes(floor)? {
                bisect(floor, own, &mut passes)?;
            }
        } else if passes(floor)? {
            bisect(floor, top, &mut passes)?;
        }
    }
    // Only a failure above a certified delay brackets it.
    let failed_above = failed_above.filter(|f| best.as_ref().is_some_and(|(t, _)| f.tau > *t));
    Ok(EnvelopeMaxTau {
        order: first.adaptive.order,
        certified: best.as_ref().map(|(t, _)| *t),
        ultimate_bound: best.and_then(|(_, c)| c.ultimate_bound),
        failed_above,
        upper: upper.0,
        upper_source: upper.1,
        rel_tol: ENVELOPE_REL_TOL,
        tested,
        assumptions: first.assumptions,
        scenario: scenario.1.clone(),
        seconds: t0.elapsed().as_secs_f64(),
    })
}
