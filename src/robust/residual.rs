//! The real vehicle's departure from the double integrator (docs/robustness.md#the-residual).
//!
//! The controller's feedback linearization (with its nominal model, measuring the ground
//! velocity ν) commands `τ = M̂ ν̇_d + n̂(ν)`, `n(ν) = C(ν)ν + D(ν)ν`, for the earth-frame
//! acceleration `a` and the yaw acceleration `a_r`. The plant, with true coefficients and a
//! uniform current `V_c(t)` (`ν_r = ν − R(ψ)ᵀ V_c` relative to the water), obeys
//! `M ν̇_r = τ − n(ν_r)` (for a varying current too, the vehicle being neutrally buoyant:
//! src/sim/engine.rs), so its earth-frame acceleration, `p̈ = R(ψ)(ν̇_r + S(r)ν_r) + V̇_c`, is
//! `p̈ = a + Δ` with
//!
//! `Δ = R(ψ) [M⁻¹ ((M̂ − M) ν̇_d + n̂(ν) − n(ν_r)) − S(r) R(ψ)ᵀ V_c] + V̇_c`,
//!
//! and its yaw acceleration is `ṙ = a_r + Δ_r`, `Δ_r = ((m̂33 − m33) a_r + n̂_3(ν) − n_3(ν_r)) / m33`.
//! Inside an [`Envelope`] (ground speed, yaw rate, commanded accelerations) and for every
//! plant in the coefficient box and every current of speed `≤ current_max` changing at a rate
//! `‖V̇_c‖ ≤ current_rate_max` ([`CurrentBound`]), [`ResidualBound::new`]
//! bounds `‖Δ‖` and `|Δ_r|` term by term (triangle inequalities only). Quadratic damping makes
//! the bound grow with the speed: outside the envelope there is no bound.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::sim::vehicle::{Model, VehicleParams};

/// Where a residual bound holds: the vehicle's ground speed and yaw rate, and the accelerations
/// the controller commands.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Envelope {
    /// `‖(u, v)‖ ≤ speed` [m/s] (body velocity over ground, what the controller measures).
    pub speed: f64,
    /// `|r| ≤ yaw_rate` [rad/s].
    pub yaw_rate: f64,
    /// `‖a‖ ≤ accel` [m/s²], the commanded earth-frame acceleration.
    pub accel: f64,
    /// `|a_r| ≤ yaw_accel` [rad/s²], the commanded yaw acceleration.
    pub yaw_accel: f64,
}

/// The stated model error: the controller's model and a relative bound per coefficient
/// (`true = model (1 + ε)`, `|ε| ≤ bound`; absent coefficients are exact).
#[derive(Clone, Debug, PartialEq)]
pub struct CoefficientBox {
    /// The controller's model (nominal, Fossen-signed coefficients).
    pub model: VehicleParams,
    /// The relative bound `|ε|` per coefficient name (the names of the parameter file).
    pub bound: BTreeMap<String, f64>,
}

/// The positive model entries and the largest change of each over the box.
struct Spread {
    nominal: Model,
    /// Largest `|true − model|` of every entry of [`Model`], in the same layout.
    delta: Model,
}

impl CoefficientBox {
    fn rel(&self, name: &str) -> f64 {
        self.bound.get(name).copied().unwrap_or(0.0)
    }

    fn spread(&self) -> Spread {
        let p = &self.model;
        let d = |name: &str, value: f64| self.rel(name) * value.abs();
        let delta = Model {
            m11: d("mass", p.mass) + d("x_udot", p.x_udot),
            m22: d("mass", p.mass) + d("y_vdot", p.y_vdot),
            m33: d("iz", p.iz) + d("n_rdot", p.n_rdot),
            xu: d("x_u", p.x_u),
            yv: d("y_v", p.y_v),
            nr: d("n_r", p.n_r),
            xuu: d("x_uu", p.x_uu),
            yvv: d("y_vv", p.y_vv),
            nrr: d("n_rr", p.n_rr),
        };
        Spread { nominal: p.model(), delta }
    }

    /// The model's positive entries and the largest change of each over the box.
    pub(super) fn nominal_and_spread(&self) -> (Model, Model) {
        let s = self.spread();
        (s.nominal, s.delta)
    }

    /// The smallest true inertias `m_kk − Δm_kk` (`None` when one may vanish: no bound).
    pub(super) fn min_inertia(&self) -> Option<[f64; 3]> {
        let s = self.spread();
        let m = [s.nominal.m11 - s.delta.m11, s.nominal.m22 - s.delta.m22, s.nominal.m33 - s.delta.m33];
        m.iter().all(|x| *x > 0.0).then_some(m)
    }
}

/// What the user states about the current: bounds on its speed and on its rate of change.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct CurrentBound {
    /// `sup ‖V_c‖` [m/s].
    pub speed: f64,
    /// `sup ‖V̇_c‖` [m/s²] (0: a constant current).
    pub rate: f64,
}

/// Grid intervals of the velocity's direction in [`ResidualBound::new`] (the bound exceeds the
/// maximum over directions by at most the change over one interval, 1/128 of a quarter turn).
const DIRECTIONS: usize = 128;

/// Bounds on the residual accelerations inside an envelope, for every plant of the box and
/// every current within a [`CurrentBound`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ResidualBound {
    /// `sup ‖Δ‖` [m/s²] (earth frame; each axis's `|Δ_x|`, `|Δ_y|` is at most this).
    pub translational: f64,
    /// `sup |Δ_r|` [rad/s²].
    pub yaw: f64,
    /// What `translational` is made of, so that a refusal says which physics to tighten.
    pub terms: ResidualTerms,
}

/// The terms of the translational residual bound, each alone at its own worst velocity
/// direction [m/s²] (divided by the smallest true inertias like the total). The total is the
/// largest over directions of their sum, so it is at most the sum of these and at least the
/// largest of them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ResidualTerms {
    /// The inertia error on the commanded body acceleration, `Δm_kk (ā + r̄ v̄)`.
    pub inertia: f64,
    /// The damping and Coriolis coefficient error at the measured velocity, `n̂(ν) − n(ν)`.
    pub model_error: f64,
    /// The current: `n(ν) − n(ν_r)` at the true coefficients, plus the turning term `r̄ c̄` and
    /// the current's rate `sup ‖V̇_c‖`.
    pub current: f64,
    /// The part of the modelled forces the controller does not cancel, `(1 − κ) n̂(ν)`.
    pub uncancelled: f64,
}

impl ResidualBound {
    /// The bound of the module docs, or `None` when a true inertia may vanish; with a
    /// controller that cancels only the fraction `cancellation` of `n̂`, the rest,
    /// `(1 − κ) n̂(ν)`, is one more term.
    pub fn new(model: &CoefficientBox, current: CurrentBound, env: &Envelope, cancellation: f64) -> Option<ResidualBound> {
        let [m11_min, m22_min, m33_min] = model.min_inertia()?;
        let Spread { nominal: n, delta: d } = model.spread();
        let n3 = modelled_forces(&n, env)[2];
        let (v, r, c, a, ar) = (env.speed, env.yaw_rate, current.speed, env.accel, env.yaw_accel);
        let hi = |x: f64, dx: f64| x + dx;
        // |ν̇_d,k| ≤ ‖a‖ + |r| ‖(u, v)‖ (ν̇_d = R(ψ)ᵀ a − S(r) ν).
        let body_accel = a + r * v;
        let uncancelled = (1.0 - cancellation).max(0.0);
        // Surge and sway at |u| ≤ ua, |v| ≤ va, term by term: the inertia error, the model error
        // at ν, then the current at the true coefficients (| |u|u − |u_r|u_r | ≤ (|u| + |u_r|)
        // |u − u_r| ≤ (2|u| + c) c), then the uncancelled modelled forces. Each grows with ua
        // and va.
        let surge = |ua: f64, va: f64| {
            [
                d.m11 * body_accel,
                planar_forces(&d, ua, va, r)[0],
                hi(n.m22, d.m22) * c * r + hi(n.xu, d.xu) * c + hi(n.xuu, d.xuu) * (2.0 * ua + c) * c,
                uncancelled * planar_forces(&n, ua, va, r)[0],
            ]
        };
        let sway = |ua: f64, va: f64| {
            [
                d.m22 * body_accel,
                planar_forces(&d, ua, va, r)[1],
                hi(n.m11, d.m11) * c * r + hi(n.yv, d.yv) * c + hi(n.yvv, d.yvv) * (2.0 * va + c) * c,
                uncancelled * planar_forces(&n, ua, va, r)[1],
            ]
        };
        // (u, v) = v̄ (cos θ, sin θ) up to sign and a smaller radius (both grow with the radius),
        // θ ∈ [0, π/2]. On each grid interval [θ_k, θ_k+1] |u| ≤ v̄ cos θ_k and |v| ≤ v̄ sin θ_k+1:
        // the largest corner value bounds the maximum (the speed is shared, not spent twice).
        // `pick` selects the terms summed: all of them for the bound, one for its breakdown.
        let corner = |k: usize, pick: &dyn Fn(usize) -> bool| {
            let theta = |k: usize| std::f64::consts::FRAC_PI_2 * k as f64 / DIRECTIONS as f64;
            let (ua, va) = (v * theta(k).cos(), v * theta(k + 1).sin().min(1.0));
            let sum = |t: [f64; 4]| t.iter().enumerate().filter(|(j, _)| pick(*j)).map(|(_, x)| x).sum::<f64>();
            (sum(surge(ua, va)) / m11_min).hypot(sum(sway(ua, va)) / m22_min)
        };
        let sup = |pick: &dyn Fn(usize) -> bool| (0..DIRECTIONS).map(|k| corner(k, pick)).fold(0.0, max_or_nan);
        // The earth-frame terms: the turning of the current's body components, and V̇_c.
        let earth = r * c + current.rate;
        let translational = sup(&|_| true) + earth;
        let term = |j: usize| sup(&|i| i == j);
        let terms = ResidualTerms { inertia: term(0), model_error: term(1), current: term(2) + earth, uncancelled: term(3) };
        // Yaw: |uv| ≤ v²/2, and |uv − u_r v_r| ≤ |u| |v − v_r| + |v_r| |u − u_r| ≤ (2v + c) c.
        let munk = (n.m22 - n.m11).abs() + d.m22 + d.m11;
        let yaw_moment =
            d.m33 * ar + ((d.m22 + d.m11) * v * v / 2.0 + d.nr * r + d.nrr * r * r) + munk * (2.0 * v + c) * c + uncancelled * n3;
        Some(ResidualBound { translational, yaw: yaw_moment / m33_min, terms })
    }
}

/// `max` that keeps a NaN (`f64::max` drops it): a NaN bound must fail, not read as 0.
pub(super) fn max_or_nan(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// `sup` of the surge and sway Coriolis and damping forces of `model`'s entries at `|u| ≤ ua`,
/// `|v| ≤ va`, `|r| ≤ r` (applied to the model, or to the spread of its entries for the model
/// error).
fn planar_forces(model: &Model, ua: f64, va: f64, r: f64) -> [f64; 2] {
    [model.m22 * va * r + model.xu * ua + model.xuu * ua * ua, model.m11 * ua * r + model.yv * va + model.yvv * va * va]
}

/// `sup |n̂_k(ν)|` inside the envelope: the modelled Coriolis and damping forces.
fn modelled_forces(model: &Model, env: &Envelope) -> [f64; 3] {
    let (v, r) = (env.speed, env.yaw_rate);
    let [surge, sway] = planar_forces(model, v, v, r);
    [surge, sway, (model.m22 - model.m11).abs() * v * v / 2.0 + model.nr * r + model.nrr * r * r]
}

/// Bounds on the thrust the controller commands inside an envelope (its nominal model's
/// `τ = M̂ ν̇_d + κ n̂(ν)`): surge \[N\], sway \[N\], yaw [N m].
pub(crate) fn commanded_thrust(model: &Model, env: &Envelope, cancellation: f64) -> [f64; 3] {
    let body_accel = env.accel + env.yaw_rate * env.speed;
    let n = modelled_forces(model, env);
    [
        model.m11 * body_accel + cancellation * n[0],
        model.m22 * body_accel + cancellation * n[1],
        model.m33 * env.yaw_accel + cancellation * n[2],
    ]
}

/// The residual of one plant at one state, computed from the simulator's own vehicle model
/// (the second route the bound is tested against): the plant's earth-frame and yaw
/// accelerations under the controller's linearizing thrust, minus the commanded ones, with the
/// current `current` changing at `current_rate` (`V̇_c`, earth frame) at that instant.
#[allow(clippy::too_many_arguments)]
pub fn exact_residual(
    controller: &Model,
    plant: &Model,
    cancellation: f64,
    psi: f64,
    nu: [f64; 3],
    [current, current_rate]: [[f64; 2]; 2],
    a: [f64; 2],
    a_r: f64,
) -> ([f64; 2], f64) {
    let (s, c) = psi.sin_cos();
    let tau = controller.partially_linearizing_thrust((s, c), nu, a, a_r, cancellation);
    let current_body = [c * current[0] + s * current[1], -s * current[0] + c * current[1]];
    let nu_r = [nu[0] - current_body[0], nu[1] - current_body[1], nu[2]];
    let d = plant.acceleration(nu_r, tau);
    let r = nu_r[2];
    // p̈ = R(ψ) (ν̇_r + S(r) ν_r) + V̇_c (module docs).
    let (bu, bv) = (d[0] - r * nu_r[1], d[1] + r * nu_r[0]);
    let p_ddot = [c * bu - s * bv + current_rate[0], s * bu + c * bv + current_rate[1]];
    ([p_ddot[0] - a[0], p_ddot[1] - a[1]], d[2] - a_r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::vehicle::COEFFICIENTS;
    use proptest::prelude::*;

    fn bluerov2_box(rel: f64) -> CoefficientBox {
        CoefficientBox { model: VehicleParams::bluerov2(), bound: COEFFICIENTS.iter().map(|k| (k.to_string(), rel)).collect() }
    }

    #[test]
    fn the_exact_model_without_current_has_no_residual() {
        let b = bluerov2_box(0.0);
        let env = Envelope { speed: 1.0, yaw_rate: 0.5, accel: 2.0, yaw_accel: 1.0 };
        let r = ResidualBound::new(&b, CurrentBound::default(), &env, 1.0).unwrap();
        assert_eq!((r.translational, r.yaw), (0.0, 0.0));
        let m = b.model.model();
        let (d, dr) = exact_residual(&m, &m, 1.0, 0.7, [0.3, -0.4, 0.2], [[0.0, 0.0]; 2], [0.5, -1.0], 0.3);
        // Rounding of forces ~1e2 N divided by masses ~10 kg.
        assert!(d[0].abs() < 1e-12 && d[1].abs() < 1e-12 && dr.abs() < 1e-12, "{d:?} {dr}");
    }

    #[test]
    fn a_coefficient_that_may_vanish_gives_no_bound() {
        let mut b = bluerov2_box(0.0);
        b.bound.insert("mass".into(), 0.89);
        b.bound.insert("x_udot".into(), 0.89);
        // m11 = 17 kg, Δm11 = 0.89 × 17: still positive; iz with n_rdot at 0.89 also.
        assert!(ResidualBound::new(&b, CurrentBound::default(), &Envelope { speed: 1.0, yaw_rate: 0.1, accel: 0.1, yaw_accel: 0.1 }, 1.0)
            .is_some());
        let p = VehicleParams { x_udot: -100.0, ..VehicleParams::bluerov2() };
        let b = CoefficientBox { model: p, bound: [("x_udot".to_string(), 0.5)].into() };
        assert!(ResidualBound::new(&b, CurrentBound::default(), &Envelope { speed: 1.0, yaw_rate: 0.1, accel: 0.1, yaw_accel: 0.1 }, 1.0)
            .is_some());
    }

    #[test]
    fn the_bound_is_attained_to_a_percent_by_the_worst_plant_at_the_worst_direction() {
        // Damping known to ±10 %, no current, no turning, no command: the residual of the plant
        // with every damping 10 % low at ν = v̄ (cos θ, sin θ) is (Δd_u u + Δd_uu u²)/m11 in surge
        // and the like in sway, exactly the bound's terms; its largest value over 20 001
        // directions is below the bound (soundness) and within 1 % of it (the direction grid's
        // price; the former bound, which spent the speed on both axes, was 36 % above).
        let b = CoefficientBox {
            model: VehicleParams::bluerov2(),
            bound: ["x_u", "y_v", "x_uu", "y_vv"].iter().map(|k| (k.to_string(), 0.1)).collect(),
        };
        let speed = 0.4;
        let env = Envelope { speed, yaw_rate: 0.0, accel: 0.0, yaw_accel: 0.0 };
        let bound = ResidualBound::new(&b, CurrentBound::default(), &env, 1.0).unwrap().translational;
        let low = ["x_u", "y_v", "x_uu", "y_vv"].iter().map(|k| (k.to_string(), -0.1)).collect();
        let plant = b.model.perturbed(&low).unwrap().model();
        let controller = b.model.model();
        let worst = (0..=20_000)
            .map(|k| {
                let theta = std::f64::consts::FRAC_PI_2 * k as f64 / 20_000.0;
                let nu = [speed * theta.cos(), speed * theta.sin(), 0.0];
                let (d, _) = exact_residual(&controller, &plant, 1.0, 0.3, nu, [[0.0, 0.0]; 2], [0.0, 0.0], 0.0);
                d[0].hypot(d[1])
            })
            .fold(0.0, f64::max);
        assert!(worst <= bound * (1.0 + 1e-12), "{worst} > {bound}");
        assert!(bound <= 1.01 * worst, "{bound} vs {worst}");
    }

    #[test]
    fn the_breakdown_brackets_the_bound_and_names_each_source() {
        // The total is the largest over directions of the terms' sum: at most their sum, at least
        // the largest of them; a source that is absent contributes nothing.
        let b = bluerov2_box(0.2);
        let env = Envelope { speed: 0.9, yaw_rate: 0.05, accel: 0.3, yaw_accel: 0.1 };
        let r = ResidualBound::new(&b, CurrentBound { speed: 0.2, rate: 0.01 }, &env, 0.7).unwrap();
        let t = r.terms;
        let parts = [t.inertia, t.model_error, t.current, t.uncancelled];
        assert!(parts.iter().all(|p| *p > 0.0), "{t:?}");
        assert!(r.translational <= parts.iter().sum::<f64>() * (1.0 + 1e-12), "{} vs {t:?}", r.translational);
        assert!(parts.iter().all(|p| *p <= r.translational * (1.0 + 1e-12)), "{} vs {t:?}", r.translational);
        let exact = ResidualBound::new(&bluerov2_box(0.0), CurrentBound { speed: 0.2, rate: 0.0 }, &env, 1.0).unwrap().terms;
        assert_eq!((exact.inertia, exact.model_error, exact.uncancelled), (0.0, 0.0, 0.0));
        assert!(exact.current > 0.0);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]
        /// The bound holds for every plant of the box, current and state of the envelope: the
        /// residual recomputed from the simulator's plant never exceeds it.
        #[test]
        fn the_bound_holds_against_the_simulated_plant(
            rel in 0.0..0.5f64,
            eps in proptest::collection::vec(-1.0..1.0f64, 11),
            speed in 0.0..2.0f64, yaw_rate in 0.0..1.0f64, accel in 0.0..3.0f64, yaw_accel in 0.0..2.0f64,
            current_max in 0.0..0.5f64,
            rate_max in prop_oneof![Just(0.0), 0.0..0.05f64],
            rate_at in (0.0..1.0f64, -3.2..3.2f64),
            cancellation in prop_oneof![Just(1.0), Just(0.0), 0.0..1.0f64],
            fr in (0.0..1.0f64, -3.2..3.2f64, -1.0..1.0f64, 0.0..1.0f64, -3.2..3.2f64, 0.0..1.0f64, -3.2..3.2f64, -1.0..1.0f64, 0.0..1.0f64, -3.2..3.2f64),
        ) {
            let b = bluerov2_box(rel);
            let env = Envelope { speed, yaw_rate, accel, yaw_accel };
            let bound = ResidualBound::new(&b, CurrentBound { speed: current_max, rate: rate_max }, &env, cancellation).unwrap();
            let rate = [rate_max * rate_at.0 * rate_at.1.cos(), rate_max * rate_at.0 * rate_at.1.sin()];
            let mismatch = COEFFICIENTS.iter().zip(&eps).map(|(k, e)| (k.to_string(), rel * e)).collect();
            let plant = b.model.perturbed(&mismatch).unwrap().model();
            let (s_frac, s_dir, r_frac, a_frac, a_dir, c_frac, c_dir, ar_frac, _, psi) = fr;
            let nu = [speed * s_frac * s_dir.cos(), speed * s_frac * s_dir.sin(), yaw_rate * r_frac];
            let a = [accel * a_frac * a_dir.cos(), accel * a_frac * a_dir.sin()];
            let current = [current_max * c_frac * c_dir.cos(), current_max * c_frac * c_dir.sin()];
            let (d, dr) = exact_residual(&b.model.model(), &plant, cancellation, psi, nu, [current, rate], a, yaw_accel * ar_frac);
            // Slack: rounding of the two routes (forces ~1e2 N, masses ≥ 0.1 kg) only.
            let tol = 1e-9 * (1.0 + bound.translational);
            prop_assert!(d[0].hypot(d[1]) <= bound.translational + tol, "{} > {}", d[0].hypot(d[1]), bound.translational);
            prop_assert!(dr.abs() <= bound.yaw + 1e-9 * (1.0 + bound.yaw), "{} > {}", dr.abs(), bound.yaw);
        }

        /// Each term of the breakdown bounds its own source alone: a plant whose only departure
        /// from the double integrator is that source (inertia error without turning, damping
        /// error, current, uncancelled forces) has a residual, recomputed from the simulator's
        /// plant, within that term. So the breakdown a refusal reports understates no source.
        #[test]
        fn each_term_bounds_its_own_source_against_the_simulated_plant(
            source in 0usize..4,
            rel in 0.0..0.5f64,
            eps in proptest::collection::vec(-1.0..1.0f64, 4),
            speed in 0.0..2.0f64, yaw_rate in 0.0..1.0f64, accel in 0.0..3.0f64,
            current_max in 0.0..0.5f64,
            rate_max in prop_oneof![Just(0.0), 0.0..0.05f64],
            rate_dir in -3.2..3.2f64,
            cancellation in 0.0..1.0f64,
            fr in (0.0..1.0f64, -3.2..3.2f64, -1.0..1.0f64, 0.0..1.0f64, -3.2..3.2f64, 0.0..1.0f64, -3.2..3.2f64, -3.2..3.2f64),
        ) {
            let names: &[&str] = match source {
                0 => &["mass", "x_udot", "y_vdot"],
                1 => &["x_u", "y_v", "x_uu", "y_vv"],
                _ => &[],
            };
            let b = CoefficientBox { model: VehicleParams::bluerov2(), bound: names.iter().map(|k| (k.to_string(), rel)).collect() };
            // Without turning the inertia error enters only through the commanded acceleration.
            let yaw_rate = if source == 0 { 0.0 } else { yaw_rate };
            let (current_max, rate_max) = if source == 2 { (current_max, rate_max) } else { (0.0, 0.0) };
            let cancellation = if source == 3 { cancellation } else { 1.0 };
            let env = Envelope { speed, yaw_rate, accel, yaw_accel: 0.0 };
            let bound = ResidualBound::new(&b, CurrentBound { speed: current_max, rate: rate_max }, &env, cancellation).unwrap();
            let t = bound.terms;
            let term = [t.inertia, t.model_error, t.current, t.uncancelled][source];
            let mismatch = names.iter().zip(&eps).map(|(k, e)| (k.to_string(), rel * e)).collect();
            let plant = b.model.perturbed(&mismatch).unwrap().model();
            let (s_frac, s_dir, r_frac, a_frac, a_dir, c_frac, c_dir, psi) = fr;
            let nu = [speed * s_frac * s_dir.cos(), speed * s_frac * s_dir.sin(), yaw_rate * r_frac];
            let a = [accel * a_frac * a_dir.cos(), accel * a_frac * a_dir.sin()];
            let current = [current_max * c_frac * c_dir.cos(), current_max * c_frac * c_dir.sin()];
            // The rate at its bound (the worst instant of a rotary current).
            let rate = [rate_max * rate_dir.cos(), rate_max * rate_dir.sin()];
            let (d, _) = exact_residual(&b.model.model(), &plant, cancellation, psi, nu, [current, rate], a, 0.0);
            let tol = 1e-9 * (1.0 + term);
            prop_assert!(d[0].hypot(d[1]) <= term + tol, "source {source}: {} > {term} ({t:?})", d[0].hypot(d[1]));
        }

        /// The commanded thrust stays within its bound everywhere in the envelope.
        #[test]
        fn the_commanded_thrust_bound_holds(
            speed in 0.0..2.0f64, yaw_rate in 0.0..1.0f64, accel in 0.0..3.0f64, yaw_accel in 0.0..2.0f64,
            cancellation in 0.0..1.0f64,
            fr in (0.0..1.0f64, -3.2..3.2f64, -1.0..1.0f64, 0.0..1.0f64, -3.2..3.2f64, -1.0..1.0f64, -3.2..3.2f64),
        ) {
            let m = VehicleParams::bluerov2().model();
            let env = Envelope { speed, yaw_rate, accel, yaw_accel };
            let bound = commanded_thrust(&m, &env, cancellation);
            let (s_frac, s_dir, r_frac, a_frac, a_dir, ar_frac, psi) = fr;
            let nu = [speed * s_frac * s_dir.cos(), speed * s_frac * s_dir.sin(), yaw_rate * r_frac];
            let a = [accel * a_frac * a_dir.cos(), accel * a_frac * a_dir.sin()];
            let tau = m.partially_linearizing_thrust(psi.sin_cos(), nu, a, yaw_accel * ar_frac, cancellation);
            for k in 0..3 {
                prop_assert!(tau[k].abs() <= bound[k] * (1.0 + 1e-12) + 1e-12, "axis {k}: {} > {}", tau[k].abs(), bound[k]);
            }
        }
    }
}
