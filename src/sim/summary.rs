//! Error metrics accumulated along a run, and the verdict.
//!
//! Per vehicle, at every RK4 grid point, the position error `‖p_i − p0‖` and the velocity error
//! `‖v_i − v0‖` (Euclidean norms in the horizontal plane, earth frame, current target state).
//! The ultimate bound is the maximum over the last 20% of the horizon, `t ≥ 0.8 T`.
//!
//! The run verdict ([`RunVerdict`]; thresholds in [`super::Thresholds`], scenario field `verdict`):
//! - `diverged`: a state became non-finite, or the ultimate position bound exceeds both the
//!   position threshold and `growth` × the peak position error over `t < 0.8 T` (the errors were
//!   still setting records at the end of the horizon);
//! - `converged`: not diverged, and the ultimate position and velocity bounds are within the
//!   position and velocity thresholds;
//! - `bounded`: otherwise (uniformly ultimately bounded over the horizon, as Theorem 2 claims).
//!
//! A slowly growing instability whose growth has not overtaken the initial transient by the end
//! of the horizon is reported `bounded`: lengthen `duration` to tell.

use serde::Serialize;

use super::scenario::Thresholds;

/// The outcome class of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum RunVerdict {
    /// The ultimate position and velocity bounds are within their thresholds.
    Converged,
    /// Neither converged nor diverged: the errors stayed bounded over the horizon.
    Bounded,
    /// A state became non-finite, or the errors were still growing at the end (module docs).
    Diverged,
}

impl RunVerdict {
    /// Exit-code meaning: converged and bounded are successes.
    pub fn is_success(self) -> bool {
        self != RunVerdict::Diverged
    }

    /// The JSON name: `converged`, `bounded`, `diverged`.
    pub fn as_str(self) -> &'static str {
        match self {
            RunVerdict::Converged => "converged",
            RunVerdict::Bounded => "bounded",
            RunVerdict::Diverged => "diverged",
        }
    }
}

/// Error statistics of one vehicle.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VehicleSummary {
    /// 0-based index (position in the graph's arrays).
    pub index: usize,
    /// ‖p_i − p0‖ at t = 0 \[m\].
    pub initial_position_error: f64,
    /// max ‖p_i − p0‖ over the run \[m\].
    pub peak_position_error: f64,
    /// ‖p_i − p0‖ at the last grid point \[m\].
    pub final_position_error: f64,
    /// max ‖p_i − p0‖ over t ≥ 0.8 T; `null` if the run blew up before 0.8 T.
    pub ultimate_position_bound: Option<f64>,
    /// ‖v_i − v0‖ at t = 0 [m/s].
    pub initial_velocity_error: f64,
    /// max ‖v_i − v0‖ over the run [m/s].
    pub peak_velocity_error: f64,
    /// ‖v_i − v0‖ at the last grid point [m/s].
    pub final_velocity_error: f64,
    /// max ‖v_i − v0‖ over t ≥ 0.8 T; `null` if the run blew up before 0.8 T.
    pub ultimate_velocity_bound: Option<f64>,
    /// Peak |τ_u|, |τ_v|, |τ_r| applied [N, N, N m].
    pub peak_thrust: [f64; 3],
}

/// What `summary.json` holds (and `--json` prints).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// The outcome class of the run.
    pub verdict: RunVerdict,
    /// One sentence: why this verdict.
    pub reason: String,
    /// The scenario's tracking law.
    pub law: super::Law,
    /// The scenario's feedforward.
    pub estimator: super::Estimator,
    /// The scenario's detection delay τ \[s\] (with a delay profile, the τ of the update law).
    pub tau: f64,
    /// The horizon T \[s\].
    pub duration: f64,
    /// The RK4 step \[s\].
    pub dt: f64,
    /// RK4 steps completed.
    pub steps: usize,
    /// Time the run ended (< duration when a state became non-finite).
    pub end_time: f64,
    /// Max over vehicles of the ultimate position bound \[m\]; `null` if the run blew up before 0.8 T.
    pub ultimate_position_bound: Option<f64>,
    /// Max over vehicles of the ultimate velocity bound [m/s]; `null` likewise.
    pub ultimate_velocity_bound: Option<f64>,
    /// The thresholds the verdict applied.
    pub thresholds: Thresholds,
    /// P' entries (p12, p22) for the update law (37), and where they came from (or that they
    /// were not used).
    pub p_prime: [f64; 2],
    /// `scenario`, the default's equation, or why P' was not used.
    pub p_prime_source: &'static str,
    /// The plant's departures from the controller's model: mismatch fractions, current [m/s],
    /// thrust limits.
    pub mismatch: std::collections::BTreeMap<String, f64>,
    /// The current in the earth frame [m/s] (its constant part).
    pub current: [f64; 2],
    /// The current's rotary part; `None`: the current is constant.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rotary_current: Option<super::RotaryCurrent>,
    /// The thrust saturation; `None`: unlimited.
    pub thrust_limit: Option<super::ThrustLimit>,
    /// The target's initial position and velocity (resolved from a seed if random).
    pub target_initial: [f64; 4],
    /// `dt` against RK4's stability region for the explicitly integrated part (`step_check.rs`).
    pub step_check: super::StepCheck,
    /// Each vehicle's error statistics, in graph order.
    pub vehicles: Vec<VehicleSummary>,
    /// The delay profile and what the run realized of it (only when the scenario gives `delay`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub delay: Option<super::DelayReport>,
    /// The switches the run made (only when the scenario gives `topology`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub topology: Option<super::TopologyReport>,
}

/// Running maxima along a run.
#[derive(Debug, Clone)]
pub(crate) struct Metrics {
    pub per_vehicle: Vec<VehicleSummary>,
    /// Peak position error over t < 0.8 T, per vehicle.
    pub early_peak_position: Vec<f64>,
    pub ultimate_start: f64,
    pub nonfinite_at: Option<f64>,
    pub end_time: f64,
}

impl Metrics {
    pub(super) fn new(n: usize, duration: f64) -> Self {
        let blank = |index| VehicleSummary {
            index,
            initial_position_error: f64::NAN,
            peak_position_error: 0.0,
            final_position_error: f64::NAN,
            ultimate_position_bound: None,
            initial_velocity_error: f64::NAN,
            peak_velocity_error: 0.0,
            final_velocity_error: f64::NAN,
            ultimate_velocity_bound: None,
            peak_thrust: [0.0; 3],
        };
        Self {
            per_vehicle: (0..n).map(blank).collect(),
            early_peak_position: vec![0.0; n],
            ultimate_start: 0.8 * duration,
            nonfinite_at: None,
            end_time: 0.0,
        }
    }

    /// Records vehicle i's errors at time t (first call per vehicle is t = 0).
    pub(super) fn record(&mut self, t: f64, i: usize, ep: f64, ev: f64, thrust: [f64; 3]) {
        let s = &mut self.per_vehicle[i];
        if s.initial_position_error.is_nan() {
            s.initial_position_error = ep;
            s.initial_velocity_error = ev;
        }
        s.peak_position_error = s.peak_position_error.max(ep);
        s.peak_velocity_error = s.peak_velocity_error.max(ev);
        s.final_position_error = ep;
        s.final_velocity_error = ev;
        for (peak, applied) in s.peak_thrust.iter_mut().zip(thrust) {
            *peak = peak.max(applied.abs());
        }
        // A tiny tolerance so t = 0.8 T on the grid counts as the last 20%.
        if t >= self.ultimate_start * (1.0 - 1e-12) {
            s.ultimate_position_bound = Some(s.ultimate_position_bound.unwrap_or(0.0).max(ep));
            s.ultimate_velocity_bound = Some(s.ultimate_velocity_bound.unwrap_or(0.0).max(ev));
        } else {
            self.early_peak_position[i] = self.early_peak_position[i].max(ep);
        }
        self.end_time = t;
    }

    /// The verdict and its reason.
    pub(super) fn verdict(&self, thresholds: &Thresholds) -> (RunVerdict, String, Option<f64>, Option<f64>) {
        let max = |f: fn(&VehicleSummary) -> Option<f64>| self.per_vehicle.iter().map(f).try_fold(0.0f64, |acc, v| v.map(|v| acc.max(v)));
        let (ubp_opt, ubv_opt) = (max(|s| s.ultimate_position_bound), max(|s| s.ultimate_velocity_bound));
        if let Some(t) = self.nonfinite_at {
            return (
                RunVerdict::Diverged,
                format!("a state became non-finite or exceeded 1e12 at t = {t}: the run stopped there"),
                ubp_opt,
                ubv_opt,
            );
        }
        let (ubp, ubv) = (ubp_opt.unwrap_or(0.0), ubv_opt.unwrap_or(0.0));
        let early = self.early_peak_position.iter().copied().fold(0.0, f64::max);
        if ubp > thresholds.position && ubp > thresholds.growth * early {
            return (
                RunVerdict::Diverged,
                format!(
                    "the position error over the last 20% of the horizon ({ubp:.4} m) exceeds {} x its \
                     peak before ({early:.4} m): still growing",
                    thresholds.growth
                ),
                ubp_opt,
                ubv_opt,
            );
        }
        if ubp <= thresholds.position && ubv <= thresholds.velocity {
            return (
                RunVerdict::Converged,
                format!(
                    "over the last 20% of the horizon every position error is <= {ubp:.3e} m (threshold {}) \
                     and every velocity error <= {ubv:.3e} m/s (threshold {})",
                    thresholds.position, thresholds.velocity
                ),
                ubp_opt,
                ubv_opt,
            );
        }
        (
            RunVerdict::Bounded,
            format!(
                "errors stay bounded but above the convergence thresholds: ultimate bounds {ubp:.4} m and \
                 {ubv:.4} m/s (thresholds {} m, {} m/s); peak position error before 0.8 T was {early:.4} m",
                thresholds.position, thresholds.velocity
            ),
            ubp_opt,
            ubv_opt,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Feeds one vehicle's error history e(t) on t = 0, 0.1, …, 100 and returns the verdict.
    fn verdict_of(e: impl Fn(f64) -> (f64, f64)) -> (RunVerdict, Option<f64>) {
        let mut m = Metrics::new(1, 100.0);
        for k in 0..=1000 {
            let t = k as f64 * 0.1;
            let (ep, ev) = e(t);
            m.record(t, 0, ep, ev, [0.0; 3]);
        }
        let (v, _, ubp, _) = m.verdict(&Thresholds::default());
        (v, ubp)
    }

    #[test]
    fn verdicts_follow_the_documented_thresholds() {
        let (v, ubp) = verdict_of(|t| (40.0 * (-0.2 * t).exp(), 5.0 * (-0.2 * t).exp()));
        assert_eq!(v, RunVerdict::Converged);
        // The ultimate bound is the maximum over t >= 80: the value at t = 80.
        assert!((ubp.unwrap() - 40.0 * (-16.0f64).exp()).abs() < 1e-15);
        // Settles into a persistent oscillation of 0.5 m: bounded.
        let (v, ubp) = verdict_of(|t| (0.5 * (0.3 * t).sin().abs() + 40.0 * (-0.5 * t).exp(), 0.05));
        assert_eq!(v, RunVerdict::Bounded);
        assert!((ubp.unwrap() - 0.5).abs() < 1e-3);
        // Position fine, velocity above its threshold: bounded, not converged.
        assert_eq!(verdict_of(|_| (0.01, 0.2)).0, RunVerdict::Bounded);
        // Still growing at the end: diverged.
        assert_eq!(verdict_of(|t| (1.0 + 0.05 * t, 0.0)).0, RunVerdict::Diverged);
        // Growth that has not overtaken the initial transient: bounded (documented limitation).
        assert_eq!(verdict_of(|t| (40.0 * (-t).exp() + 0.05 * (0.05 * t).exp(), 0.0)).0, RunVerdict::Bounded);
    }

    #[test]
    fn a_blow_up_is_diverged_with_undefined_ultimate_bounds() {
        let mut m = Metrics::new(2, 100.0);
        for k in 0..10 {
            m.record(k as f64, 0, 1.0, 1.0, [0.0; 3]);
            m.record(k as f64, 1, 1.0, 1.0, [0.0; 3]);
        }
        m.nonfinite_at = Some(10.0);
        let (v, reason, ubp, ubv) = m.verdict(&Thresholds::default());
        assert_eq!(v, RunVerdict::Diverged);
        assert!(reason.contains("t = 10") && ubp.is_none() && ubv.is_none(), "{reason}");
    }
}
