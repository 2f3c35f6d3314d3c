//! `sim::simulate_linear_dde`, the bare linear delay system under a delay profile: its fitted
//! growth rate against exact rightmost characteristic roots (Lambert W for the scalar system,
//! and the spectral discretization of `src/delay/` as a second route), and the textbook
//! system's exact delay margin.

use nalgebra::{dmatrix, DMatrix};
use num_complex::Complex64;
use uuvlmi::{simulate_linear_dde, spectral_abscissa, DelaySystem};

/// The principal branch W0(z) of the Lambert W function, w e^w = z, by Newton's method from the
/// branch-point series `w ≈ −1 + p − p²/3`, `p = √(2(e z + 1))` (upper half-plane for z < −1/e).
fn lambert_w0(z: f64) -> Complex64 {
    let z = Complex64::new(z, 0.0);
    let p = (2.0 * (std::f64::consts::E * z + 1.0)).sqrt();
    let mut w = -1.0 + p - p * p / 3.0;
    for _ in 0..100 {
        let e = w.exp();
        let step = (w * e - z) / (e * (w + 1.0));
        w -= step;
        if step.norm() < 1e-15 * w.norm().max(1.0) {
            break;
        }
    }
    w
}

/// The rightmost root of s + a e^{−sh} = 0: s = W0(−a h)/h (Hayes; e.g. Asl & Ulsoy, 2003).
fn scalar_rightmost_root(a: f64, h: f64) -> Complex64 {
    let s = lambert_w0(-a * h) / h;
    let residual = s + a * (-s * h).exp();
    assert!(residual.norm() < 1e-12, "Lambert W residual {residual}");
    s
}

#[test]
fn the_scalar_delay_equation_decays_at_its_lambert_w_rate() {
    // x' = −a x(t − h): a h = 1 > 1/e gives an oscillating pair (W0(−1) = −0.31813 + 1.33724 i),
    // a h = 0.2 a real dominant root (W0(−0.2) = −0.25917).
    // Tolerances: 10x the observed fit errors (1.7e-5 with the oscillation, 2e-14 without).
    for (a, h, tolerance) in [(1.0, 1.0, 2e-4), (0.2, 1.0, 1e-10)] {
        let exact = scalar_rightmost_root(a, h);
        let spectral = spectral_abscissa(&DelaySystem::new(dmatrix![0.0], dmatrix![-a]).unwrap(), h, 40).unwrap();
        assert!((spectral - exact.re).abs() < 1e-9, "second route: {spectral} vs {}", exact.re);
        let run = simulate_linear_dde(&dmatrix![0.0], &dmatrix![-a], &|_| h, h, &[1.0], 400.0, 0.01).unwrap();
        // The fit sees e^{σt} times a bounded periodic factor (module docs of linear_dde.rs),
        // whose leftover slope shrinks like 1/T; the subdominant roots (Re <= -1.5) are gone by
        // the last half; RK4's error at dt = 0.01 is far below either.
        assert!((run.growth_rate - exact.re).abs() < tolerance, "a = {a}: fitted {} vs exact {}", run.growth_rate, exact.re);
        assert!(run.blew_up_at.is_none() && run.times.len() == run.norms.len());
    }
}

#[test]
fn the_textbook_system_is_stable_just_below_its_margin_and_unstable_just_above() {
    // ẋ = A x + A_d x(t − h) with A = [[−2, 0], [0, −0.9]], A_d = [[−1, 0], [−1, −1]]: the exact
    // margin arccos(−0.9)/√0.19 = 6.17258 (the published value), the second factor
    // s + 0.9 + e^{−sh} crossing at ω = √0.19.
    let (a, ad) = (dmatrix![-2.0, 0.0; 0.0, -0.9], dmatrix![-1.0, 0.0; -1.0, -1.0]);
    let margin = (-0.9f64).acos() / 0.19f64.sqrt();
    assert!((margin - 6.17258).abs() < 5e-6);
    let system = DelaySystem::new(a.clone(), ad.clone()).unwrap();
    for (factor, stable) in [(0.995, true), (1.005, false)] {
        let h = factor * margin;
        let exact = spectral_abscissa(&system, h, 60).unwrap();
        let run = simulate_linear_dde(&a, &ad, &|_| h, h, &[1.0, 1.0], 3000.0, 0.02).unwrap();
        assert_eq!(run.growth_rate < 0.0, stable, "h = {h}: fitted rate {}", run.growth_rate);
        // |σ| ≈ 1.2e-4 at 0.5% from the margin: the fit resolves it to 1% (observed 1.1e-5 and
        // 1.8e-6 relative; the spectral value is stable to 4e-10 from 60 to 120 nodes).
        assert!((run.growth_rate - exact).abs() < 0.01 * exact.abs(), "h = {h}: fitted {} vs spectral {exact}", run.growth_rate);
    }
}

#[test]
fn a_time_varying_delay_is_read_between_grid_points_and_below_one_step() {
    // x' = −x(t − τ(t)) with τ(t) = 0.5 + 0.3 sin t against the same run at dt/10 (fourth order
    // where τ ≥ dt): 1e-7 relative at the end.
    let (a, ad) = (dmatrix![0.0], dmatrix![-1.0]);
    let profile = |t: f64| 0.5 + 0.3 * t.sin();
    let coarse = simulate_linear_dde(&a, &ad, &profile, 0.8, &[1.0], 20.0, 0.01).unwrap();
    let fine = simulate_linear_dde(&a, &ad, &profile, 0.8, &[1.0], 20.0, 0.001).unwrap();
    let (c, f) = (coarse.norms.last().unwrap(), fine.norms.last().unwrap());
    assert!((c - f).abs() < 1e-7 * f.abs().max(1e-3), "{c} vs {f}");
    // τ = 0 is the ODE x' = (A + A_d) x exactly (the stage's own state is used).
    let ode = simulate_linear_dde(&dmatrix![-0.3], &dmatrix![-0.7], &|_| 0.0, 0.0, &[2.0], 10.0, 0.01).unwrap();
    assert!((ode.norms.last().unwrap() - 2.0 * (-10.0f64).exp()).abs() < 1e-12);
}

#[test]
fn bad_arguments_name_themselves() {
    let one = dmatrix![-1.0];
    let two = DMatrix::<f64>::zeros(2, 2);
    let cases: Vec<(Result<_, _>, &str)> = vec![
        (simulate_linear_dde(&two, &one, &|_| 0.1, 0.1, &[1.0, 1.0], 1.0, 0.01), "`ad`"),
        (simulate_linear_dde(&DMatrix::zeros(2, 3), &one, &|_| 0.1, 0.1, &[1.0], 1.0, 0.01), "`a`"),
        (simulate_linear_dde(&one, &one, &|_| 0.1, 0.1, &[1.0, 2.0], 1.0, 0.01), "`x0`"),
        (simulate_linear_dde(&one, &one, &|_| 0.1, 0.1, &[0.0], 1.0, 0.01), "`x0`"),
        (simulate_linear_dde(&one, &one, &|_| 0.1, -0.1, &[1.0], 1.0, 0.01), "`tau_max`"),
        (simulate_linear_dde(&one, &one, &|_| 0.1, 0.1, &[1.0], 1.0, 0.0), "`dt`"),
        (simulate_linear_dde(&one, &one, &|_| 0.1, 0.1, &[1.0], f64::NAN, 0.01), "`duration`"),
        (simulate_linear_dde(&one, &one, &|_| 0.1, 1e9, &[1.0], 1.0, 0.01), "`tau_max`"),
        (simulate_linear_dde(&one, &one, &|t| if t > 0.5 { 0.2 } else { 0.1 }, 0.1, &[1.0], 1.0, 0.01), "`profile`"),
        (simulate_linear_dde(&one, &one, &|_| f64::NAN, 0.1, &[1.0], 1.0, 0.01), "`profile`"),
    ];
    for (result, needle) in cases {
        let e = result.expect_err(needle).to_string();
        assert!(e.contains(needle), "expected {needle} in: {e}");
    }
}
