//! Measured performance of the nominal tracking loop, by simulation (`design --validate`): the
//! second route for the decay rate and the L2 gain that `performance` computes exactly and
//! certifies.
//!
//! - **Decay rate**: the 2n-state loop `ẋ = A x + A_d x(t − τ)` (positions then velocities, the
//!   exact margin's form) is integrated from a generic initial state; the measured rate is the
//!   slope of `ln max |x|` over windows of one period of the rightmost root (or `1/α` for a real
//!   one), taken a whole number of periods apart after `200/α` (at least `40/α` where the step
//!   budget is short), so the window maxima sit at the same phase and the faster modes, even
//!   one within a few per cent, have faded (their share biases the slope upwards).
//! - **L2 gain**: a sinusoid at the peak frequency ω* along the top right singular vector of
//!   `G(jω*)` is fed in (an oscillator appended to the state, so the integrator is the same);
//!   after `40/α` the square root of the ratio of the output's and input's mean squares over
//!   five periods is `σ_max G(jω*)`, the gain. The output `[E_p; β u]` reads `u = Ė_v − w` from the derivative.
//!
//! Both use RK4 with Hermite-interpolated delayed values (`sim::simulate_observed_dde`) at
//! `dt = min(τ/20, 0.05/(‖A‖_F + ‖A_d‖_F))` (and `≤ 0.05/ω*` for the gain). A peak at ω* < α/10
//! is measured as the DC gain: the constant input `Re v` (the phase of `v` turned so that this
//! is largest), averaged over `1/α`.

use nalgebra::DMatrix;
use num_complex::Complex64 as C;
use serde::Serialize;

use crate::app::performance::PerformanceOutcome;
use crate::app::AppError;
use crate::delay::{tracking_delay_system, tracking_response, DelaySystem};
use crate::sim::simulate_observed_dde;
use crate::Graph;

/// Relative slack of the comparisons "measured decay ≥ certified" and "measured gain ≤
/// certified": the measurement's own error (integration, finite horizon, neighbouring roots).
pub const MEASUREMENT_REL_TOL: f64 = 1e-2;

/// Most steps one measurement integrates (the run is refused beyond it, with the numbers).
const MAX_STEPS: usize = 2_000_000;

/// One measured number beside the exact and certified ones.
#[derive(Debug, Clone, Serialize)]
pub struct Measured {
    /// The value measured by simulation (a decay rate \[1/s\] or an L2 gain).
    pub measured: f64,
    /// The exact value of `performance`, the reference of the measurement.
    pub exact: Option<f64>,
    /// The verified certificate's value; `None`: nothing certified.
    pub certified: Option<f64>,
    /// The measurement agrees with the certificate within [`MEASUREMENT_REL_TOL`]: decay
    /// measured ≥ (1 − tol) × certified, gain measured ≤ (1 + tol) × certified.
    pub consistent_with_certificate: Option<bool>,
    /// Integration step \[s\].
    pub dt: f64,
    /// Time integrated \[s\].
    pub horizon: f64,
}

/// The nominal loop's measured decay rate and L2 gain (module docs).
#[derive(Debug, Clone, Serialize)]
pub struct MeasuredPerformance {
    /// The decay rate α \[1/s\]: the slope of the state's envelope `ln max |x|`.
    pub decay_rate: Measured,
    /// `None` when the loop has no finite gain (unstable at τ).
    pub l2_gain: Option<Measured>,
    /// The slack of `consistent_with_certificate`, [`MEASUREMENT_REL_TOL`].
    pub relative_tolerance: f64,
    /// How both numbers were measured, in words.
    pub method: &'static str,
}

/// Measures the decay rate and L2 gain of the loop `outcome` describes (its gains, τ, β).
pub fn measure(graph: &Graph, outcome: &PerformanceOutcome) -> Result<MeasuredPerformance, AppError> {
    let (kp, kv, tau) = (outcome.kp, outcome.kv, outcome.tau);
    let alpha = outcome.decay_rate.exact;
    if !(alpha > 0.0 && tau > 0.0) {
        return Err(AppError::invalid("tau", format!("the loop is not stable at tau = {tau} (decay rate {alpha}): nothing to measure")));
    }
    let system = tracking_delay_system(graph, kp, kv)?;
    let spread = system.a.norm() + system.ad.norm();
    let dt = (tau / 20.0).min(0.05 / spread.max(1e-12));
    let im = outcome.decay_rate.rightmost_roots.first().map_or(0.0, |r| r.im);
    let decay = measure_decay(&system.a, &system.ad, tau, alpha, im, dt)?;
    let certified = outcome.decay_rate.certified;
    let decay_rate = Measured {
        consistent_with_certificate: certified.map(|c| decay.0 >= (1.0 - MEASUREMENT_REL_TOL) * c),
        measured: decay.0,
        exact: Some(alpha),
        certified,
        dt,
        horizon: decay.1,
    };
    let l2_gain = match (outcome.l2_gain.exact, outcome.l2_gain.peak_omega) {
        (Some(_), Some(omega)) => Some(measure_gain(graph, &system, outcome, omega, dt)?),
        _ => None,
    };
    Ok(MeasuredPerformance {
        decay_rate,
        l2_gain,
        relative_tolerance: MEASUREMENT_REL_TOL,
        method: "RK4 simulation of the nominal loop (Hermite-interpolated delay): envelope slope for the decay rate, \
                 mean-square amplification of the worst sinusoid at the peak frequency for the gain",
    })
}

fn steps_or_refuse(horizon: f64, dt: f64) -> Result<(), AppError> {
    let steps = horizon / dt;
    if steps.is_finite() && steps <= MAX_STEPS as f64 {
        Ok(())
    } else {
        Err(AppError::invalid(
            "tau",
            format!("measuring needs {steps:.3e} steps (horizon {horizon:.3e} s at dt {dt:.3e} s), over {MAX_STEPS}"),
        ))
    }
}

/// The envelope slope (module docs) and the horizon integrated.
fn measure_decay(a: &DMatrix<f64>, ad: &DMatrix<f64>, tau: f64, alpha: f64, im: f64, dt: f64) -> Result<(f64, f64), AppError> {
    let window = if im > 1e-6 { 2.0 * std::f64::consts::PI / im } else { 1.0 / alpha };
    // Late enough for a neighbouring root within a few % to have faded too, where the step budget
    // allows (the norms stay far above underflow: e^{-400} at t2).
    // t2 ≈ 2 t1 and the run ends one window after it: t1 ≤ (0.9 M dt − 2 window)/2.
    let budget = (0.9 * MAX_STEPS as f64 * dt - 2.0 * window) / 2.0;
    let t1 = (200.0 / alpha).min(budget).max(40.0 / alpha);
    let periods = (t1 / window).round().max(1.0);
    let t2 = t1 + periods * window;
    let horizon = t2 + window + dt;
    steps_or_refuse(horizon, dt)?;
    // A generic start (no symmetry of the graph can hide the slowest mode from it).
    let x0: Vec<f64> = (0..a.nrows()).map(|k| 1.0 + 0.37 * (k as f64 * 1.3).sin()).collect();
    let mut norms = Vec::with_capacity((horizon / dt) as usize + 1);
    simulate_observed_dde(a, ad, tau, &x0, horizon, dt, &mut |_, x, _| norms.push(x.iter().fold(0.0f64, |m, v| m.max(v.abs()))))?;
    let envelope = |t: f64| {
        let (from, to) = ((t / dt) as usize, (((t + window) / dt) as usize).min(norms.len()));
        norms[from.min(to)..to].iter().fold(0.0f64, |m, v| m.max(*v))
    };
    Ok(((envelope(t1).ln() - envelope(t2).ln()) / (t2 - t1), horizon))
}

/// The worst input direction at ω: the top right singular vector of `G(jω)`, turned by a phase
/// so that its real part is largest (at ω = 0 the input is `Re v`, a constant).
fn worst_direction(graph: &Graph, outcome: &PerformanceOutcome, omega: f64) -> Result<Vec<C>, AppError> {
    let beta = outcome.l2_gain.effort_weight;
    let g = tracking_response(graph, outcome.kp, outcome.kv, outcome.tau, beta, omega)?;
    let n = g.ncols();
    let svd = g.svd(false, true);
    let v_t = svd.v_t.ok_or_else(|| AppError::Inconsistent("no singular vectors of G(jw)".into()))?;
    let top = (0..n).max_by(|&i, &j| svd.singular_values[i].total_cmp(&svd.singular_values[j])).unwrap_or(0);
    let v: Vec<C> = (0..n).map(|j| v_t[(top, j)].conj()).collect();
    // Re(e^{-jθ} v) is largest at θ = arg(Σ v_j²)/2.
    let theta = v.iter().map(|x| x * x).sum::<C>().arg() / 2.0;
    Ok(v.iter().map(|x| x * C::from_polar(1.0, -theta)).collect())
}

/// The mean-square amplification of `w(t) = Re(v e^{jωt})` (module docs) on the loop `system`.
fn measure_gain(graph: &Graph, system: &DelaySystem, outcome: &PerformanceOutcome, omega: f64, dt: f64) -> Result<Measured, AppError> {
    let (n, tau, beta) = (graph.n(), outcome.tau, outcome.l2_gain.effort_weight);
    let alpha = outcome.decay_rate.exact;
    let settle = 40.0 / alpha;
    // A peak at (or within α/10 of) ω = 0: the constant input Re v, averaged over 1/α.
    let (omega, window) = if omega < 0.1 * alpha { (0.0, 1.0 / alpha) } else { (omega, 10.0 * std::f64::consts::PI / omega) };
    let v = worst_direction(graph, outcome, omega)?;
    // State [E_p; E_v; c; s], ċ = −ω s, ṡ = ω c from (1, 0): w = Re(v) c − Im(v) s = Re(v e^{jωt}).
    let m = 2 * n + 2;
    let mut a = DMatrix::zeros(m, m);
    a.view_mut((0, 0), (2 * n, 2 * n)).copy_from(&system.a);
    for (i, vi) in v.iter().enumerate() {
        a[(n + i, 2 * n)] = vi.re;
        a[(n + i, 2 * n + 1)] = -vi.im;
    }
    let mut ad = DMatrix::zeros(m, m);
    ad.view_mut((0, 0), (2 * n, 2 * n)).copy_from(&system.ad);
    let mut x0 = vec![0.0; m];
    x0[2 * n] = 1.0;
    a[(2 * n, 2 * n + 1)] = -omega;
    a[(2 * n + 1, 2 * n)] = omega;
    // The oscillator's step must resolve ω as well.
    let dt = dt.min(0.05 / omega.max(1e-12));
    let horizon = settle + window + dt;
    steps_or_refuse(horizon, dt)?;
    let (mut out, mut inp) = (0.0, 0.0);
    let end = settle + window;
    simulate_observed_dde(&a, &ad, tau, &x0, horizon, dt, &mut |t, x, dx| {
        if t < settle || t >= end {
            return;
        }
        for i in 0..n {
            let w = v[i].re * x[2 * n] - v[i].im * x[2 * n + 1];
            let u = dx[n + i] - w;
            out += x[i] * x[i] + beta * beta * u * u;
            inp += w * w;
        }
    })?;
    let measured = (out / inp).sqrt();
    let certified = outcome.l2_gain.certified;
    Ok(Measured {
        consistent_with_certificate: certified.map(|c| measured <= (1.0 + MEASUREMENT_REL_TOL) * c),
        measured,
        exact: outcome.l2_gain.exact,
        certified,
        dt,
        horizon,
    })
}
