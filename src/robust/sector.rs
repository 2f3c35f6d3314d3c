//! The velocity-dependent part of the residual as a sector term
//! (docs/robustness.md#a-sector-bound-for-the-velocity-dependent-residual).
//!
//! Hold a vehicle's heading ψ, yaw rate r, commanded acceleration `a` and the current fixed,
//! and let `Δ(v)` be its residual ([`crate::robust::exact_residual`]) as a function of its
//! earth-frame ground velocity `v`. For two velocities `v0`, `v0 + e` inside the envelope the
//! increment `w = Δ(v0 + e) − Δ(v0)` obeys
//!
//! `‖w − c e‖ ≤ γ ‖e‖`
//!
//! with the centre `c` and radius `γ` of [`SectorBound::new`]. Proof: `Δ(v) = b + R(ψ) g(R(ψ)ᵀ v)`
//! with `b` independent of `v` and `g` the body-frame acceleration's velocity-dependent part,
//! which is Lipschitz, so `w = R J̄ Rᵀ e` with `J̄ = ∫₀¹ ∂g(ν0 + s R ᵀe) ds` (every point of the
//! segment is inside the envelope's disc). Each entry of `∂g` lies in an interval (below), so
//! `J̄`'s do; `‖J̄ − cI‖ ≤ max(|J̄11 − c|, |J̄22 − c|) + max(|J̄12|, |J̄21|) ≤ γ`, and `R` is
//! orthogonal. With `u_r = u − c_u` (the current in body axes, `|c_u| ≤ c̄`),
//!
//! `∂g1/∂u = (κ(d̂_u + 2 d̂_uu |u|) − (d_u + 2 d_uu |u_r|)) / m11`,
//! `∂g1/∂v = r (m̂11 − κ m̂22 + m22 − m11) / m11`,
//!
//! and the same in sway with the indices swapped (`∂g2/∂u = r (κ m̂11 − m̂22 + m22 − m11) / m22`).
//! The diagonal slope is piecewise linear in `|u| ∈ [0, v̄]` once `|u_r|` is replaced by its
//! extreme `|u| + c̄` (smallest slope) or `max(|u| − c̄, 0)` (largest), so its extremes over the
//! interval are at `|u| ∈ {0, min(c̄, v̄), v̄}`, for the extreme coefficients of the box.

use serde::Serialize;

use super::residual::{CoefficientBox, Envelope};

/// The slope bounds of the velocity-dependent residual inside an envelope, for every plant of
/// the box and every current up to `current_max` (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SectorBound {
    /// `[min, max]` of `∂g1/∂u` [1/s] (surge slope; negative: dissipative).
    pub surge: [f64; 2],
    /// `[min, max]` of `∂g2/∂v` [1/s] (sway slope).
    pub sway: [f64; 2],
    /// `max |∂g1/∂v|, |∂g2/∂u|` [1/s] (the turning couples the axes).
    pub cross: f64,
    /// The centre `c` [1/s]: the midpoint of the diagonal slopes' hull.
    pub centre: f64,
    /// The radius `γ` [1/s]: `‖w − c e‖ ≤ γ ‖e‖`.
    pub radius: f64,
}

/// `x / m` over `m ∈ [lo, hi]` (`0 < lo ≤ hi`), the smaller (`lower`) or larger end.
fn divide(x: f64, [lo, hi]: [f64; 2], lower: bool) -> f64 {
    match (lower, x < 0.0) {
        (true, true) | (false, false) => x / lo,
        _ => x / hi,
    }
}

impl SectorBound {
    /// The bounds of the module docs inside `env` (only its speed and yaw rate are read), or
    /// `None` when a true inertia may vanish.
    pub fn new(model: &CoefficientBox, current_max: f64, env: &Envelope, cancellation: f64) -> Option<SectorBound> {
        let [m11_min, m22_min, _] = model.min_inertia()?;
        let (n, d) = model.nominal_and_spread();
        let (v, r, c, k) = (env.speed.max(0.0), env.yaw_rate.abs(), current_max.max(0.0), cancellation);
        // One diagonal slope: κ(lin + 2 quad |u|) − (lin_true + 2 quad_true |u_r|), over m.
        let slope = |lin: f64, dlin: f64, quad: f64, dquad: f64, m: [f64; 2]| {
            let speeds = [0.0, c.min(v), v];
            let low = speeds
                .iter()
                .map(|s| k * (lin + 2.0 * quad * s) - (lin + dlin) - 2.0 * (quad + dquad) * (s + c))
                .fold(f64::INFINITY, f64::min);
            let high = speeds
                .iter()
                .map(|s| k * (lin + 2.0 * quad * s) - (lin - dlin) - 2.0 * (quad - dquad) * (s - c).max(0.0))
                .fold(f64::NEG_INFINITY, f64::max);
            [divide(low, m, true), divide(high, m, false)]
        };
        let m11 = [m11_min, n.m11 + d.m11];
        let m22 = [m22_min, n.m22 + d.m22];
        let surge = slope(n.xu, d.xu, n.xuu, d.xuu, m11);
        let sway = slope(n.yv, d.yv, n.yvv, d.yvv, m22);
        // |m̂11 − κ m̂22 + m22 − m11| ≤ |m̂11 − m11| + |m22 − m̂22| + (1 − κ) m̂22, and the like.
        let cross_surge = r * (d.m11 + d.m22 + (1.0 - k).abs() * n.m22) / m11_min;
        let cross_sway = r * (d.m11 + d.m22 + (1.0 - k).abs() * n.m11) / m22_min;
        let cross = cross_surge.max(cross_sway);
        let (lo, hi) = (surge[0].min(sway[0]), surge[1].max(sway[1]));
        let centre = 0.5 * (lo + hi);
        let radius = 0.5 * (hi - lo) + cross;
        Some(SectorBound { surge, sway, cross, centre, radius })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robust::exact_residual;
    use crate::sim::vehicle::{VehicleParams, COEFFICIENTS};
    use proptest::prelude::*;

    fn bluerov2_box(rel: f64) -> CoefficientBox {
        CoefficientBox { model: VehicleParams::bluerov2(), bound: COEFFICIENTS.iter().map(|k| (k.to_string(), rel)).collect() }
    }

    #[test]
    fn the_exact_vehicle_in_still_water_is_dissipative_below_full_cancellation() {
        // Exact model, no current, κ = 0.7: the slope is −(1 − κ) d(u)/m and its derivative,
        // negative everywhere; with κ = 1 and no turning it is exactly 0.
        let env = Envelope { speed: 0.9, yaw_rate: 0.0, accel: 0.0, yaw_accel: 0.0 };
        let s = SectorBound::new(&bluerov2_box(0.0), 0.0, &env, 0.7).unwrap();
        assert!(s.surge[1] < 0.0 && s.sway[1] < 0.0 && s.centre < 0.0, "{s:?}");
        assert!(s.radius < -s.centre, "{s:?}");
        let s = SectorBound::new(&bluerov2_box(0.0), 0.0, &env, 1.0).unwrap();
        assert_eq!((s.surge, s.sway, s.cross, s.radius), ([0.0, 0.0], [0.0, 0.0], 0.0, 0.0));
    }

    #[test]
    fn the_robust_fleet_has_the_slopes_of_the_hand_estimate() {
        // Coefficients ±20 %, current 0.2 m/s, κ = 0.7, speed ≤ 1.18 m/s (the first envelope of
        // docs/robustness.md): the positive end is the over-cancellation at small speed through
        // the water, ≈ +0.23 /s as by hand; the negative end is wider than the hand estimate at
        // one point (it covers the whole envelope).
        let env = Envelope { speed: 1.177, yaw_rate: 0.0, accel: 0.0, yaw_accel: 0.0 };
        let s = SectorBound::new(&bluerov2_box(0.2), 0.2, &env, 0.7).unwrap();
        assert!(s.surge[1] > 0.1 && s.surge[1] < 0.6, "{s:?}");
        assert!(s.surge[0] < -1.63, "{s:?}");
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]
        /// The sector holds for every plant of the box, current and pair of velocities of the
        /// envelope at the same heading, yaw rate and command: the increment of the residual,
        /// recomputed from the simulator's plant, satisfies ‖w − c e‖ ≤ γ ‖e‖.
        #[test]
        fn the_sector_holds_against_the_simulated_plant(
            rel in 0.0..0.5f64,
            eps in proptest::collection::vec(-1.0..1.0f64, 11),
            speed in 0.0..2.0f64, yaw_rate in 0.0..1.0f64,
            current_max in 0.0..0.5f64,
            cancellation in prop_oneof![Just(1.0), Just(0.7), 0.0..1.0f64],
            fr in (0.0..1.0f64, -3.2..3.2f64, 0.0..1.0f64, -3.2..3.2f64, -1.0..1.0f64, 0.0..1.0f64, -3.2..3.2f64, -3.2..3.2f64),
            command in (-3.0..3.0f64, -3.0..3.0f64, -2.0..2.0f64),
        ) {
            let b = bluerov2_box(rel);
            let env = Envelope { speed, yaw_rate, accel: 0.0, yaw_accel: 0.0 };
            let s = SectorBound::new(&b, current_max, &env, cancellation).unwrap();
            let mismatch = COEFFICIENTS.iter().zip(&eps).map(|(k, e)| (k.to_string(), rel * e)).collect();
            let plant = b.model.perturbed(&mismatch).unwrap().model();
            let (f0, d0, f1, d1, r_frac, c_frac, c_dir, psi) = fr;
            let (sn, cs) = psi.sin_cos();
            // Earth-frame ground velocities inside the disc, as body velocities at heading ψ.
            let body = |f: f64, dir: f64| {
                let (x, y) = (speed * f * dir.cos(), speed * f * dir.sin());
                (x, y, [cs * x + sn * y, -sn * x + cs * y])
            };
            let r = yaw_rate * r_frac;
            let (x0, y0, b0) = body(f0, d0);
            let (x1, y1, b1) = body(f1, d1);
            let current = [current_max * c_frac * c_dir.cos(), current_max * c_frac * c_dir.sin()];
            let a = [command.0, command.1];
            let res = |nu: [f64; 2]| exact_residual(&b.model.model(), &plant, cancellation, psi, [nu[0], nu[1], r], [current, [0.01, -0.02]], a, command.2).0;
            let (w0, w1) = (res(b0), res(b1));
            let e = [x1 - x0, y1 - y0];
            let w = [w1[0] - w0[0], w1[1] - w0[1]];
            let lhs = (w[0] - s.centre * e[0]).hypot(w[1] - s.centre * e[1]);
            let rhs = s.radius * e[0].hypot(e[1]);
            // Rounding: residuals ~1e1 m/s² computed in two routes.
            prop_assert!(lhs <= rhs + 1e-9 * (1.0 + w0[0].hypot(w0[1]) + w1[0].hypot(w1[1])), "{lhs} > {rhs} ({s:?})");
        }
    }
}
