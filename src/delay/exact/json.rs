//! The JSON form of the report (`--json`), and [`MarginKind`], the margin's name in it.

use super::{DelayMargin, DelayMarginReport, StabilityWindow, SweepStats, CROSSING_RESIDUAL_TOL};

/// The details in the `--json` form: `dim`, `stable_at_zero`, `unstable_roots_at_zero`,
/// `marginal_at_zero`, `abscissa_at_zero`, `margin` (`"finite"`, `"stable_for_all_delays"`,
/// `"unstable_at_zero"`), `crossing_omega`, `stable_for_all_delays`, `first_crossing`
/// (`{tau, omega}` or null), `stability_windows` (`[start, end|null]`), `windows_horizon`,
/// `crossings`, `sweep`.
impl serde::Serialize for DelayMarginReport {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        #[derive(serde::Serialize)]
        struct FirstCrossing {
            tau: f64,
            omega: f64,
        }
        #[derive(serde::Serialize)]
        struct CrossingJson {
            omega: f64,
            tau0: f64,
            period: f64,
            direction: &'static str,
            residual: f64,
            matrix_residual: f64,
        }
        #[derive(serde::Serialize)]
        struct Sweep {
            #[serde(flatten)]
            stats: SweepStats,
            residual_tolerance: f64,
        }
        #[derive(serde::Serialize)]
        struct Report<'a> {
            dim: usize,
            stable_at_zero: bool,
            unstable_roots_at_zero: usize,
            marginal_at_zero: bool,
            abscissa_at_zero: f64,
            margin: MarginKind,
            crossing_omega: Option<f64>,
            stable_for_all_delays: bool,
            first_crossing: Option<FirstCrossing>,
            stability_windows: &'a [StabilityWindow],
            windows_horizon: Option<f64>,
            crossings: Vec<CrossingJson>,
            sweep: Sweep,
        }
        let margin = self.margin.kind();
        let crossings = self
            .crossings
            .iter()
            .map(|c| CrossingJson {
                omega: c.omega,
                tau0: c.tau0,
                period: c.period(),
                direction: c.direction.as_str(),
                residual: c.residual,
                matrix_residual: c.matrix_residual,
            })
            .collect();
        Report {
            dim: self.dim,
            stable_at_zero: self.stable_at_zero,
            unstable_roots_at_zero: self.unstable_roots_at_zero,
            marginal_at_zero: self.marginal_at_zero,
            abscissa_at_zero: self.abscissa_at_zero,
            margin,
            crossing_omega: self.crossing_omega(),
            stable_for_all_delays: self.margin == DelayMargin::StableForAllDelays,
            first_crossing: self.first_crossing.map(|c| FirstCrossing { tau: c.tau0, omega: c.omega }),
            stability_windows: &self.stability_windows,
            windows_horizon: self.windows_horizon,
            crossings,
            sweep: Sweep { stats: self.sweep, residual_tolerance: CROSSING_RESIDUAL_TOL },
        }
        .serialize(s)
    }
}

/// Which [`DelayMargin`] it is, without the numbers (the JSON's `margin` and
/// `max_tau_exact_kind`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MarginKind {
    /// A first crossing destabilizes.
    Finite,
    /// No delay destabilizes.
    StableForAllDelays,
    /// Unstable already at τ = 0: nothing to certify.
    UnstableAtZero,
}

crate::report::named_kinds! {
    MarginKind { Finite => "finite", StableForAllDelays => "stable_for_all_delays", UnstableAtZero => "unstable_at_zero" }
}

impl DelayMargin {
    /// Which margin it is.
    pub fn kind(&self) -> MarginKind {
        match self {
            DelayMargin::Finite { .. } => MarginKind::Finite,
            DelayMargin::StableForAllDelays => MarginKind::StableForAllDelays,
            DelayMargin::UnstableAtZero => MarginKind::UnstableAtZero,
        }
    }
}

/// JSON `[start, end|null]`.
impl serde::Serialize for StabilityWindow {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        (self.start, self.end).serialize(s)
    }
}
