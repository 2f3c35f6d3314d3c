//! Is `dt` inside RK4's stability region for what RK4 integrates?
//!
//! The estimator's stiff linear part is integrated exactly (`stiff.rs`); everything else is
//! explicit RK4, which amplifies a linear mode `ẏ = λ y` per step by
//! `R(z) = 1 + z + z²/2 + z³/6 + z⁴/24`, `z = λ dt`. A decaying mode (`Re λ ≤ 0`) with
//! `|R(λ dt)| > 1` grows in the computed solution although it decays in the loop: the run would
//! report "diverged" for a property of the integrator, not of the vehicles. So before a run the
//! engine takes the Jacobian of the explicitly integrated right-hand side (finite differences at
//! the initial state, at a few times so that the basis φ(t) varies) and refuses a `dt` that puts
//! one of its decaying modes outside the region, naming the largest `dt` that would not.
//! This is a check of the linearization: it is exact for the linear parts (the tracking gains on
//! the graph, the heading loop) and an estimate for the nonlinear ones (damping at the initial
//! speed, saturated thrust), which is said in the report.

use faer::c64;
use serde::Serialize;

/// Above this many states the dense eigenvalue problem is skipped (and the report says so).
pub(crate) const MAX_CHECKED_STATES: usize = 800;

/// Modes with `Re λ` above `−SLOW_MODE_TOLERANCE · |λ|` are treated as non-decaying: the loop
/// itself grows (or is neutral) there, so RK4 amplifying them is not an artefact.
const SLOW_MODE_TOLERANCE: f64 = 1e-9;

/// A decaying mode counts as inside the region while `|R(λ dt)| ≤ 1 + AMPLIFICATION_TOLERANCE`.
/// Nearly neutral modes (the target's and the vehicles' positions, integrators of the loop, and
/// finite-difference noise around them) have `|R|` = 1 up to rounding; a growth of 1e-9 per
/// step is e^0.05 over the longest allowed run (5·10⁷ steps), not a blow-up.
const AMPLIFICATION_TOLERANCE: f64 = 1e-9;

fn inside(lambda: c64, dt: f64) -> bool {
    rk4_amplification(lambda * dt) <= 1.0 + AMPLIFICATION_TOLERANCE
}

/// What the check found, reported in `summary.json` as `step_check`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepCheck {
    /// False when the state was too large for the eigenvalue problem (see `note`).
    pub checked: bool,
    /// Largest |λ| among the decaying modes of the explicit part [1/s].
    pub fastest_decaying_mode: Option<f64>,
    /// Largest |R(λ dt)| over the decaying modes: ≤ 1 is stable.
    pub worst_amplification: Option<f64>,
    /// Largest dt for which every decaying mode has |R(λ dt)| ≤ 1 \[s\].
    pub max_stable_dt: Option<f64>,
    /// How the eigenvalues were obtained (Jacobian, times, graphs), or why they were not.
    pub note: String,
}

/// RK4's amplification factor of one step of `ẏ = λ y` with `z = λ dt`.
pub(crate) fn rk4_amplification(z: c64) -> f64 {
    let one = c64::new(1.0, 0.0);
    (one + z * (one + z * (c64::new(0.5, 0.0) + z * (c64::new(1.0 / 6.0, 0.0) + z / 24.0)))).norm()
}

fn decaying(lambda: &c64) -> bool {
    lambda.re < 0.0 && lambda.re <= -SLOW_MODE_TOLERANCE * lambda.norm()
}

fn worst(decaying_modes: &[c64], dt: f64) -> f64 {
    decaying_modes.iter().map(|&l| rk4_amplification(l * dt)).fold(0.0, f64::max)
}

/// The largest `dt` (to 1e-6 relative) with every decaying mode inside the region. Along each
/// ray into the left half-plane the region is one segment from 0, ending before |z| = 2.96 (both
/// checked by a test on 1,800 rays), so bisection on the scale is sound for each mode and the
/// minimum over modes is the answer.
fn max_stable_dt(decaying_modes: &[c64]) -> Option<f64> {
    decaying_modes
        .iter()
        .map(|&l| {
            let (mut lo, mut hi) = (0.0, 3.0 / l.norm());
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if inside(l, mid) {
                    lo = mid;
                } else {
                    hi = mid;
                }
                if hi - lo <= 1e-6 * hi {
                    break;
                }
            }
            lo
        })
        .min_by(f64::total_cmp)
}

/// Assesses `dt` against the eigenvalues of the explicit part's Jacobian.
pub(super) fn assess(eigenvalues: &[c64], dt: f64, note: &str) -> StepCheck {
    let modes: Vec<c64> = eigenvalues.iter().copied().filter(decaying).collect();
    StepCheck {
        checked: true,
        fastest_decaying_mode: modes.iter().map(|l| l.norm()).max_by(f64::total_cmp),
        worst_amplification: (!modes.is_empty()).then(|| worst(&modes, dt)),
        max_stable_dt: max_stable_dt(&modes),
        note: note.to_string(),
    }
}

impl StepCheck {
    /// The report when the state is too large to check.
    pub fn skipped(states: usize) -> Self {
        StepCheck {
            checked: false,
            fastest_decaying_mode: None,
            worst_amplification: None,
            max_stable_dt: None,
            note: format!(
                "not checked: {states} states is above the {MAX_CHECKED_STATES} for which the Jacobian's eigenvalues are computed"
            ),
        }
    }

    /// True unless a decaying mode is amplified by RK4 at this `dt`.
    pub fn passes(&self) -> bool {
        self.worst_amplification.is_none_or(|a| a <= 1.0 + AMPLIFICATION_TOLERANCE)
    }

    /// The error message for a failing `dt`.
    pub fn refusal(&self, dt: f64) -> String {
        format!(
            "`dt` = {dt} s is outside RK4's stability region for this loop: its fastest decaying mode has |λ| = {:.4e} 1/s \
             and RK4 amplifies it by |R(λ dt)| = {:.4} > 1 per step, so the run would diverge for a reason of the integrator, \
             not of the vehicles; use `dt` <= {:.4e} s ({})",
            self.fastest_decaying_mode.unwrap_or(f64::NAN),
            self.worst_amplification.unwrap_or(f64::NAN),
            self.max_stable_dt.unwrap_or(f64::NAN),
            self.note
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_real_axis_limit_is_2_785() {
        // RK4's stability interval on the negative real axis is [−2.7853, 0] (|R(−2.7853)| = 1;
        // Hairer & Wanner, Solving Ordinary Differential Equations II, Section IV.2).
        let dt = max_stable_dt(&[c64::new(-1.0, 0.0)]).unwrap();
        assert!((dt - 2.785293563).abs() < 1e-5, "{dt}");
        // On the imaginary axis |R(iy)|² = 1 − y⁶/72 + y⁸/576: the limit is y = 2√2.
        let dt = max_stable_dt(&[c64::new(-1e-6, 1.0)]).unwrap();
        assert!((dt - 8f64.sqrt()).abs() < 1e-3, "{dt}");
    }

    #[test]
    fn along_every_left_ray_the_region_is_one_segment_shorter_than_3() {
        for k in 1..1800 {
            let angle = std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * k as f64 / 1800.0;
            let direction = c64::from_polar(1.0, angle);
            let inside: Vec<bool> = (1..=4000).map(|s| rk4_amplification(direction * (s as f64 / 1000.0)) <= 1.0).collect();
            let last = inside.iter().rposition(|&v| v).map_or(0, |i| i + 1);
            assert!(inside[..last].iter().all(|&v| v), "a gap along the ray at angle {angle}");
            assert!(last < 3000, "the region reaches |z| = {} at angle {angle}", last as f64 / 1000.0);
        }
    }

    #[test]
    fn growing_modes_are_the_loop_not_the_integrator() {
        let check = assess(&[c64::new(5.0, 0.0), c64::new(-1.0, 0.0)], 1.0, "test");
        assert!(check.passes());
        assert_eq!(check.fastest_decaying_mode, Some(1.0));
        let check = assess(&[c64::new(-1.0, 0.0)], 3.0, "test");
        assert!(!check.passes());
        assert!(check.refusal(3.0).contains("use `dt` <= 2.785"), "{}", check.refusal(3.0));
        // A neutral mode (an integrator) constrains nothing.
        assert_eq!(assess(&[c64::new(0.0, 0.0)], 1e3, "test").max_stable_dt, None);
    }
}
