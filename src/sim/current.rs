//! The ocean current's rotary part (docs/simulator.md#ocean-current).
//!
//! The current is uniform and irrotational in the earth frame, `V_c(t) = c + a e(θ(t))`,
//! `e(θ) = (cos θ, sin θ)`, `θ(t) = 2π t / T + φ`: a constant part `c` (the scenario's
//! `current`) and a part of constant speed `a` that turns from north toward east (clockwise seen
//! from above, the sense of most rotary tidal currents of the northern hemisphere: Bowditch,
//! *The American Practical Navigator*, NGA Pub. 9, 2019, ch. 9 "Tidal currents"). Its bounds are
//! exact, with no sampling: `sup ‖V_c‖ = ‖c‖ + a` (e sweeps the whole circle, so it lines up
//! with `c`), and `‖V̇_c‖ = 2π a / T` at every instant.
//!
//! A rotary tidal stream turns once in 12.42 h (a rate of about 1.4·10⁻⁵ m/s² per 0.1 m/s);
//! shorter periods stand for what a vehicle meets moving through a sheared or eddying current,
//! and for stress tests.

use serde::{Deserialize, Serialize};

use super::SimError;

/// The rotary part of the current (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RotaryCurrent {
    /// Its speed `a` [m/s] (> 0).
    pub amplitude: f64,
    /// The time `T` of one turn \[s\] (> 0).
    pub period: f64,
    /// Its direction at t = 0, `φ` [degrees from north toward east].
    #[serde(default)]
    pub phase_deg: f64,
}

impl RotaryCurrent {
    /// `a e(θ(t))` [m/s], earth frame `[north, east]`.
    pub fn offset(&self, t: f64) -> [f64; 2] {
        let theta = std::f64::consts::TAU * t / self.period + self.phase_deg.to_radians();
        let (s, c) = theta.sin_cos();
        [self.amplitude * c, self.amplitude * s]
    }

    /// `‖V̇_c‖ = 2π a / T` [m/s²], the same at every instant.
    pub fn rate(&self) -> f64 {
        std::f64::consts::TAU * self.amplitude / self.period
    }

    /// Checks that the amplitude and the period are finite and positive, the phase finite.
    pub fn validate(&self) -> Result<(), SimError> {
        let field = |name: &str, value: f64| SimError::Input(format!("`rotary_current.{name}` = {value} must be finite and > 0"));
        if !(self.amplitude.is_finite() && self.amplitude > 0.0) {
            return Err(field("amplitude", self.amplitude));
        }
        if !(self.period.is_finite() && self.period > 0.0) {
            return Err(field("period", self.period));
        }
        if !self.phase_deg.is_finite() {
            return Err(SimError::Input(format!("`rotary_current.phase_deg` = {} must be finite", self.phase_deg)));
        }
        Ok(())
    }
}

/// `V_c(t) = c + a e(θ(t))` [m/s]: the constant part plus the rotary part when there is one.
pub(crate) fn current_at(constant: [f64; 2], rotary: Option<&RotaryCurrent>, t: f64) -> [f64; 2] {
    match rotary {
        None => constant,
        Some(r) => {
            let o = r.offset(t);
            [constant[0] + o[0], constant[1] + o[1]]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The bounds the certificate reads are the sampled ones: the speed of `c + a e(θ)`
        /// never exceeds `‖c‖ + a` and reaches it where `e` lines up with `c`; the rate, by a
        /// central difference, is `2π a / T` (to the difference's O(h²) error).
        #[test]
        fn speed_and_rate_bounds_are_attained(
            cx in -0.5..0.5f64, cy in -0.5..0.5f64, a in 0.01..0.5f64, period in 5.0..5000.0f64, phase in -360.0..360.0f64,
        ) {
            let rotary = RotaryCurrent { amplitude: a, period, phase_deg: phase };
            let speed = |t: f64| { let o = rotary.offset(t); (cx + o[0]).hypot(cy + o[1]) };
            let bound = cx.hypot(cy) + a;
            let mut largest = 0.0f64;
            for k in 0..2000 {
                let t = period * k as f64 / 2000.0;
                largest = largest.max(speed(t));
                let h = period * 1e-5;
                let (p, m) = (rotary.offset(t + h), rotary.offset(t - h));
                let rate = ((p[0] - m[0]) / (2.0 * h)).hypot((p[1] - m[1]) / (2.0 * h));
                // Relative error of the central difference: (2π h / T)² / 6 ≈ 7e-10.
                prop_assert!((rate - rotary.rate()).abs() <= 1e-8 * rotary.rate(), "{rate} {}", rotary.rate());
            }
            prop_assert!(largest <= bound * (1.0 + 1e-12));
            // 2000 samples per turn: the largest sampled speed is within a (π/2000)²/2 of the top.
            prop_assert!(largest >= bound - a * 2e-6, "{largest} {bound}");
        }
    }

    #[test]
    fn bad_fields_are_named() {
        let ok = RotaryCurrent { amplitude: 0.1, period: 60.0, phase_deg: 0.0 };
        assert!(ok.validate().is_ok());
        for (bad, name) in [
            (RotaryCurrent { amplitude: 0.0, ..ok }, "amplitude"),
            (RotaryCurrent { period: f64::NAN, ..ok }, "period"),
            (RotaryCurrent { period: -1.0, ..ok }, "period"),
            (RotaryCurrent { phase_deg: f64::INFINITY, ..ok }, "phase_deg"),
        ] {
            let e = bad.validate().unwrap_err().to_string();
            assert!(e.contains(&format!("rotary_current.{name}")), "{e}");
        }
    }
}
