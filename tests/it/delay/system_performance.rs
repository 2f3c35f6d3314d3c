//! The exact and certified performance of a generic delay system (`uuvlmi::{decay_rate,
//! l2_gain}`, `delay-system --performance`) against second routes: the tracking routine on the
//! same loop written as a generic 2n-state system; the Lambert-W closed form of the rightmost
//! root of a scalar equation; at h = 0 the eigenvalues of A + A_d and the H∞ norm of the
//! undelayed state-space system by Hamiltonian bisection; certified decay ≤ exact and certified
//! γ ≥ exact; and the failure paths.

use nalgebra::DMatrix;
use num_complex::Complex64 as C;
use uuvlmi::{
    app::system_performance::{system_performance, SystemPerformanceRequest},
    decay_rate, l2_gain, tracking_decay_rate, tracking_delay_system, tracking_l2_gain, DelaySystem, Graph,
};

use crate::common::example;

fn m(rows: &[&[f64]]) -> DMatrix<f64> {
    DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

/// The principal branch of the Lambert W function, `W e^W = z`, by Halley's iteration from the
/// usual starting points (Corless et al., "On the Lambert W function", Adv. Comput. Math. 5, 1996:
/// the branch-point series within 1 of `z = −1/e`, `ln z − ln ln z` for large `z`, `ln(1 + z)`
/// between). Checked against W₀(−1) = −0.318132 + 1.337236i.
fn lambert_w0(z: C) -> C {
    let e = std::f64::consts::E;
    let mut w = if (z + 1.0 / e).norm() <= 1.0 {
        let p = (C::new(2.0, 0.0) * (C::new(e, 0.0) * z + 1.0)).sqrt();
        p - 1.0 - p * p / 3.0
    } else if z.norm() > 3.0 {
        z.ln() - z.ln().ln()
    } else {
        (z + 1.0).ln()
    };
    for _ in 0..100 {
        let ew = w.exp();
        let f = w * ew - z;
        let step = f / (ew * (w + 1.0) - (w + 2.0) * f / (w * 2.0 + 2.0));
        w -= step;
        if step.norm() <= 1e-15 * (1.0 + w.norm()) {
            break;
        }
    }
    w
}

#[test]
fn the_scalar_rightmost_root_is_the_principal_lambert_w_branch() {
    let w = lambert_w0(C::new(-1.0, 0.0));
    assert!((w - C::new(-0.318_131_505_204_764_2, 1.337_235_701_430_689)).norm() < 1e-12, "W0(-1) = {w}");
    // ẋ = −a x − b x(t − h): s = W₀(−b h e^{a h})/h − a is the rightmost root (the principal branch
    // is rightmost for real coefficients: Shinozaki & Mori, Automatica 42, 2006).
    for (a, b, h) in [(1.0, 0.5, 1.0), (0.0, 1.0, 1.0), (1.0, 2.0, 0.5), (-0.5, 1.0, 0.3), (2.0, -1.0, 1.5), (0.5, 3.0, 1.0)] {
        let system = DelaySystem::new(m(&[&[-a]]), m(&[&[-b]])).unwrap();
        let s = lambert_w0(C::new(-b * h * (a * h).exp(), 0.0)) / h - a;
        assert!(((s + a) + b * (-s * h).exp()).norm() < 1e-10, "the closed form solves the equation");
        let decay = decay_rate(&system, h).unwrap();
        let top = decay.rightmost_roots[0];
        assert!((-decay.exact - s.re).abs() <= 1e-9 * (1.0 + s.norm()), "a={a} b={b} h={h}: {} vs Lambert {}", -decay.exact, s.re);
        assert!((top.im - s.im.abs()).abs() <= 1e-8 * (1.0 + s.norm()), "a={a} b={b} h={h}: Im {} vs {}", top.im, s.im);
    }
}

#[test]
fn a_rank_deficient_delayed_term_gives_the_same_roots_as_its_full_form() {
    // A_d of rank 1 (a delayed feedback force): the generator is discretized on one delayed
    // signal; the same system with A_d perturbed to full rank by 1e-9 (the full discretization)
    // must have the same rightmost root to ~1e-6, and that root must solve the scalar
    // characteristic equation.
    let a = m(&[&[0.0, 1.0], &[-1.0, -0.4]]);
    let low = m(&[&[0.0, 0.0], &[-0.6, -0.3]]);
    let full = m(&[&[1e-9, 0.0], &[-0.6, -0.3]]);
    for h in [0.3, 1.0, 2.5] {
        let r_low = decay_rate(&DelaySystem::new(a.clone(), low.clone()).unwrap(), h).unwrap();
        let r_full = decay_rate(&DelaySystem::new(a.clone(), full.clone()).unwrap(), h).unwrap();
        assert!((r_low.exact - r_full.exact).abs() <= 1e-6, "h = {h}: {} vs {}", r_low.exact, r_full.exact);
        // The root solves det(s² + 0.4 s + 1 + e^{−sh}(0.3 s + 0.6)) = 0, the scalar form.
        let top = r_low.rightmost_roots[0];
        let s = C::new(top.re, top.im);
        let f = s * s + s * 0.4 + 1.0 + (-s * h).exp() * (s * 0.3 + 0.6);
        assert!(f.norm() <= 1e-9 * (1.0 + s.norm_sqr()), "h = {h}: |f(s)| = {}", f.norm());
    }
}

#[test]
fn the_tracking_loop_as_a_generic_system_has_the_tracking_routines_decay_rate_and_gain() {
    for name in ["path-end", "triangle-two", "path-end-middle"] {
        let path = example(&format!("graphs/{name}.json"));
        let g = Graph::from_path(&path).unwrap();
        let n = g.n();
        let (kp, kv, tau) = (1.5, 3.0, 0.2);
        // w enters the velocity errors (B_w = [0; I]), z = E_p (C = [I 0]).
        let b_w = DMatrix::from_fn(2 * n, n, |r, i| if r == n + i { 1.0 } else { 0.0 });
        let c = DMatrix::from_fn(n, 2 * n, |i, j| if i == j { 1.0 } else { 0.0 });
        let system = tracking_delay_system(&g, kp, kv).unwrap().with_io(b_w, c, None).unwrap();
        let generic = decay_rate(&system, tau).unwrap();
        let tracking = tracking_decay_rate(&g, kp, kv, tau).unwrap();
        assert!(
            (generic.exact - tracking.exact).abs() <= 1e-9 * tracking.exact.abs().max(1.0),
            "{name}: {} vs {}",
            generic.exact,
            tracking.exact
        );
        let gamma = l2_gain(&system, tau, &generic).unwrap().unwrap().exact.unwrap();
        let gamma_tracking = tracking_l2_gain(&g, kp, kv, tau, 0.0, &tracking).unwrap().exact.unwrap();
        assert!((gamma - gamma_tracking).abs() <= 1e-7 * gamma_tracking, "{name}: {gamma} vs {gamma_tracking}");
    }
}

/// `‖C(sI − A)⁻¹B + D‖∞` of a stable state-space system by bisection on the Hamiltonian
/// (Boyd, Balakrishnan & Kabamba, Math. Control Signals Systems 2, 1989): γ > σ_max(D) is above
/// the norm iff `H(γ)` has no imaginary eigenvalue.
fn hinf_by_hamiltonian(a: &DMatrix<f64>, b: &DMatrix<f64>, c: &DMatrix<f64>, d: &DMatrix<f64>) -> f64 {
    let n = a.nrows();
    let has_imaginary = |gamma: f64| {
        let r = DMatrix::identity(d.ncols(), d.ncols()) * (gamma * gamma) - d.transpose() * d;
        let r_inv = r.try_inverse().unwrap();
        let a_h = a + b * &r_inv * d.transpose() * c;
        let mut h = DMatrix::zeros(2 * n, 2 * n);
        h.view_mut((0, 0), (n, n)).copy_from(&a_h);
        h.view_mut((0, n), (n, n)).copy_from(&(b * &r_inv * b.transpose()));
        let p = DMatrix::identity(d.nrows(), d.nrows()) + d * &r_inv * d.transpose();
        h.view_mut((n, 0), (n, n)).copy_from(&(-(c.transpose() * p * c)));
        h.view_mut((n, n), (n, n)).copy_from(&(-a_h.transpose()));
        let scale = h.norm().max(1.0);
        h.complex_eigenvalues().iter().any(|l| l.re.abs() <= 1e-9 * scale)
    };
    let mut lo = d.singular_values().max().max(1e-12);
    let mut hi = lo.max(1.0);
    while has_imaginary(hi) {
        hi *= 2.0;
    }
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if has_imaginary(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn without_delay_the_decay_rate_and_gain_are_those_of_the_state_space_system() {
    let a = m(&[&[-1.0, 2.0, 0.0], &[-0.5, -0.3, 1.0], &[0.0, -1.0, -2.0]]);
    let ad = m(&[&[-0.2, 0.0, 0.1], &[0.0, -0.4, 0.0], &[0.3, 0.0, -0.1]]);
    let b_w = m(&[&[1.0, 0.0], &[0.0, 0.5], &[1.0, 1.0]]);
    let c = m(&[&[1.0, 0.0, -1.0], &[0.0, 2.0, 0.0]]);
    for d in [DMatrix::zeros(2, 2), m(&[&[0.1, 0.0], &[0.2, 0.05]])] {
        let system = DelaySystem::new(a.clone(), ad.clone()).unwrap().with_io(b_w.clone(), c.clone(), Some(d.clone())).unwrap();
        let decay = decay_rate(&system, 0.0).unwrap();
        let slowest = (&a + &ad).complex_eigenvalues().iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max);
        assert!((-decay.exact - slowest).abs() <= 1e-10 * slowest.abs().max(1.0), "{} vs {slowest}", -decay.exact);
        let gamma = l2_gain(&system, 0.0, &decay).unwrap().unwrap().exact.unwrap();
        let reference = hinf_by_hamiltonian(&(&a + &ad), &b_w, &c, &d);
        assert!((gamma - reference).abs() <= 1e-7 * reference, "{gamma} vs Hamiltonian {reference}");
    }
}

#[test]
fn the_certificates_bound_the_exact_values_from_the_safe_side() {
    // A 2-state oscillator with delayed damping and a scalar with feedthrough.
    let cases = [
        (m(&[&[0.0, 1.0], &[-2.0, -0.5]]), m(&[&[0.0, 0.0], &[0.0, -0.5]]), m(&[&[0.0], &[1.0]]), m(&[&[1.0, 0.0]]), None, 0.4),
        (m(&[&[-1.0]]), m(&[&[-0.5]]), m(&[&[1.0]]), m(&[&[1.0]]), Some(m(&[&[0.3]])), 1.0),
    ];
    for (a, ad, b_w, c, d, h) in cases {
        let system = DelaySystem::new(a, ad).unwrap().with_io(b_w, c, d).unwrap();
        let request = SystemPerformanceRequest::new(system, Some(h), Some(2)).unwrap();
        let out = system_performance(&request).unwrap();
        let (exact, certified) = (out.decay_rate.exact, out.decay_rate.certified.expect("order 2 certifies a decay rate"));
        assert!(out.stable && certified <= exact && certified >= 0.9 * exact, "decay {certified} vs exact {exact}");
        let l2 = out.l2_gain.unwrap();
        let (exact, certified) = (l2.exact.unwrap(), l2.certified.expect("order 2 certifies an L2 gain"));
        assert!(certified >= exact && certified <= 1.01 * exact, "gamma {certified} vs exact {exact}");
    }
}

fn write_system(name: &str, text: &str) -> String {
    let dir = std::env::temp_dir().join(format!("uuvlmi-system-performance-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

#[test]
fn the_performance_flag_reports_json_exits_by_stability_and_names_bad_fields() {
    let stable = write_system("stable.json", r#"{"a": [[-1.0]], "ad": [[-0.5]], "b_w": [[1.0]], "c": [[1.0]]}"#);
    let o = crate::common::uuvlmi(&["delay-system", "--system", &stable, "--performance", "--tau", "1", "--order", "1", "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["tau"].as_f64(), Some(1.0));
    for key in ["exact", "certified", "order", "rightmost_roots"] {
        assert!(v["decay_rate"].get(key).is_some(), "decay_rate.{key}");
    }
    for key in ["exact", "certified", "order", "peak_omega"] {
        assert!(v["l2_gain"].get(key).is_some(), "l2_gain.{key}");
    }
    let s = lambert_w0(C::new(-0.5 * 1f64.exp(), 0.0)) - 1.0;
    assert!((v["decay_rate"]["exact"].as_f64().unwrap() + s.re).abs() < 1e-9);
    // Unstable at h (ẋ = x(t) − 0.5 x(t−h) has a real root > 0): exit 1, infinite gain, the root.
    let unstable = write_system("unstable.json", r#"{"a": [[1.0]], "ad": [[-0.5]], "b_w": [[1.0]], "c": [[1.0]]}"#);
    let o = crate::common::uuvlmi(&["delay-system", "--system", &unstable, "--performance", "--tau", "1", "--json"]);
    assert_eq!(o.status.code(), Some(1), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["l2_gain"]["exact"].is_null() && v["decay_rate"]["rightmost_roots"][0]["re"].as_f64().unwrap() > 0.0);
    // Without b_w: no L2 gain, the decay rate still.
    let no_io = write_system("no-io.json", r#"{"a": [[-1.0]], "ad": [[-0.5]]}"#);
    let o = crate::common::uuvlmi(&["delay-system", "--system", &no_io, "--performance", "--tau", "0.5", "--order", "0", "--json"]);
    assert_eq!(o.status.code(), Some(0));
    assert!(serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()["l2_gain"].is_null());
    // Bad input: exit 2, the field named.
    for (text, field) in [
        (r#"{"a": [[-1.0]], "ad": [[-0.5]], "b_w": [[1.0], [2.0]], "c": [[1.0]]}"#, "b_w"),
        (r#"{"a": [[-1.0]], "ad": [[-0.5]], "b_w": [[1.0]], "c": [[1.0, 2.0]]}"#, "`c`"),
        (r#"{"a": [[-1.0]], "ad": [[-0.5]], "b_w": [[1.0]], "c": [[1.0]], "d": [[1.0, 0.0]]}"#, "`d`"),
        (r#"{"a": [[-1.0]], "ad": [[-0.5]], "c": [[1.0]]}"#, "b_w"),
        (r#"{"a": [[-1.0]], "ad": [[-0.5]], "b_w": [[1e300]], "c": [[1.0]]}"#, "b_w[0][0]"),
    ] {
        let path = write_system("bad.json", text);
        let o = crate::common::uuvlmi(&["delay-system", "--system", &path, "--performance", "--tau", "1"]);
        assert_eq!(o.status.code(), Some(2), "{text}");
        assert!(String::from_utf8_lossy(&o.stderr).contains(field), "{text}: {}", String::from_utf8_lossy(&o.stderr));
    }
    // A generator too large to discretize densely is refused, not answered: 40 states, full-rank
    // A_d, h = 10 (1.5 N = 81 nodes of 40 states each).
    let rows = |v: f64| {
        format!(
            "[{}]",
            (0..40)
                .map(|i| format!("[{}]", (0..40).map(|j| if i == j { v } else { 0.0 }.to_string()).collect::<Vec<_>>().join(",")))
                .collect::<Vec<_>>()
                .join(",")
        )
    };
    let big = write_system("big.json", &format!(r#"{{"a": {}, "ad": {}}}"#, rows(-1.0), rows(-0.5)));
    let o = crate::common::uuvlmi(&["delay-system", "--system", &big, "--performance", "--tau", "10"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("too long"), "{}", String::from_utf8_lossy(&o.stderr));
    let o = crate::common::uuvlmi(&["delay-system", "--system", &stable, "--performance"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--tau"), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn a_transfer_function_vanishing_at_zero_frequency_still_has_its_gain_found() {
    // G(s) = 1/(s + 1) − 2.5/(s + 2 + 0.5 e^{−sh}): G(0) = 0, so the bandwidth level comes from
    // probes; the sweep must match a dense grid (20,001 points on [0, 50]; beyond 50 the bound
    // |G| ≤ 3.5/(ω − 2.5) is below the peak).
    let h = 0.7;
    let system = DelaySystem::new(m(&[&[-1.0, 0.0], &[0.0, -2.0]]), m(&[&[0.0, 0.0], &[0.0, -0.5]]))
        .unwrap()
        .with_io(m(&[&[1.0], &[1.0]]), m(&[&[1.0, -2.5]]), None)
        .unwrap();
    let decay = decay_rate(&system, h).unwrap();
    let gamma = l2_gain(&system, h, &decay).unwrap().unwrap().exact.unwrap();
    let g = |w: f64| {
        let s = C::new(0.0, w);
        (1.0 / (s + 1.0) - 2.5 / (s + 2.0 + (-s * h).exp() * 0.5)).norm()
    };
    let grid = (0..=20_000).map(|k| g(50.0 * k as f64 / 20_000.0)).fold(0.0, f64::max);
    assert!(g(0.0) < 1e-15 && 3.5 / (50.0 - 2.5) < grid);
    assert!(gamma >= grid * (1.0 - 1e-12) && gamma <= grid * (1.0 + 1e-5), "{gamma} vs grid {grid}");
}

#[test]
fn the_tds_control_manual_example_2_1_has_the_closed_form_spectral_abscissa() {
    // The retarded 4-state system of the TDS-CONTROL manual, Example 2.1 (Appeltans & Michiels,
    // TDS-CONTROL manual, Section 2.1; data as quoted in the example files of the toolbox's Python
    // port), x' = A0 x + A1 x(t − 1). No published spectral abscissa could be read here; the
    // closed form below is the second route. A0 and A1 are block upper triangular in
    // (x1 | x2 | x3, x4) after reordering to (x2; x3, x4; x1): x2' = x2 − 1.5 x2(t − 1) alone,
    // (x3, x4) driven by x2, x1 driven by all. So the roots are those of the three diagonal blocks:
    // - x1: s = −1 + 3 e^{−s}, rightmost s = W₀(3e) − 1 (real, 0.617642…);
    // - x2: s = 1 − 1.5 e^{−s}, rightmost s = W₀(−1.5/e) + 1 (Re 0.272775…);
    // - (x3, x4): [−10 −4; 4 −10] is normal with eigenvalues −10 ± 4i, so a root needs
    //   min|s − (−10 ± 4i)| ≤ ‖[3 −5; 5 5]‖ e^{−Re s} = 7.40 e^{−Re s}: none with Re s ≥ 0.
    let a0 = m(&[&[-1.0, 0.0, 0.0, 0.0], &[0.0, 1.0, 0.0, 0.0], &[0.0, 0.0, -10.0, -4.0], &[0.0, 0.0, 4.0, -10.0]]);
    let a1 = m(&[&[3.0, 3.0, 3.0, 3.0], &[0.0, -1.5, 0.0, 0.0], &[0.0, 0.0, 3.0, -5.0], &[0.0, 5.0, 5.0, 5.0]]);
    let e = std::f64::consts::E;
    let x1 = lambert_w0(C::new(3.0 * e, 0.0)) - 1.0;
    let x2 = lambert_w0(C::new(-1.5 / e, 0.0)) + 1.0;
    assert!(x1.im.abs() < 1e-15 && x2.re < x1.re && (m(&[&[3.0, -5.0], &[5.0, 5.0]]).singular_values().max() - 7.4).abs() < 0.01);
    let decay = decay_rate(&DelaySystem::new(a0, a1).unwrap(), 1.0).unwrap();
    assert!((-decay.exact - x1.re).abs() <= 1e-9, "spectral abscissa {} vs W0(3e) - 1 = {}", -decay.exact, x1.re);
    let second = decay.rightmost_roots.iter().find(|r| r.im > 0.1).expect("a complex root");
    assert!((second.re - x2.re).abs() <= 1e-9 && (second.im - x2.im).abs() <= 1e-9, "{second:?} vs {x2}");
}

/// `ẋ = −1e-300 x`: stable, with a rate far below the discretization's resolution. The rate is
/// not resolved, the exact margin's windows cannot decide either (the root is within their
/// tolerance of the axis at h = 0), so no stability, rate or gain is claimed, and the report
/// never says "UNSTABLE" (it did: "decay rate … (UNSTABLE)", "inf (unstable)").
#[test]
fn an_unresolved_rate_of_a_generic_system_claims_nothing() {
    let json = r#"{"a": [[-1e-300]], "ad": [[0.0]], "b_w": [[1.0]], "c": [[1.0]]}"#;
    let system = DelaySystem::from_json_str(json).unwrap();
    let out = system_performance(&SystemPerformanceRequest::new(system, Some(0.1), Some(1)).unwrap()).unwrap();
    assert!(!out.decay_rate.resolved && !out.stable, "{:?}", out.decay_rate);
    assert!(out.l2_gain.as_ref().unwrap().exact.is_none() && out.decay_rate.certified.is_none());
    assert!(out.notes.iter().any(|n| n.contains("not decided either")), "{:?}", out.notes);
    let human = uuvlmi::Render::human(&out);
    assert!(!human.to_lowercase().contains("unstable") && human.contains("not proved stable"), "{human}");
}

/// The audit's 200-output system allocated 4.2 GB (measured here: 18 GB after 2 minutes) before
/// any answer: the channel counts are bounded up front, naming the field and the limit, and a
/// system at the limit is accepted (the bound is the refusal's, not a smaller hidden one).
#[test]
fn too_many_performance_channels_are_refused_before_any_work() {
    use uuvlmi::app::system_performance::MAX_PERFORMANCE_CHANNELS;
    let with = |inputs: usize, outputs: usize| {
        let b_w = DMatrix::from_fn(2, inputs, |i, _| i as f64);
        let c = DMatrix::from_fn(outputs, 2, |_, j| if j == 0 { 1.0 } else { 0.0 });
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -2.0, -0.5]);
        let ad = DMatrix::from_row_slice(2, 2, &[0.0, 0.0, 0.0, -0.5]);
        DelaySystem::new(a, ad).unwrap().with_io(b_w, c, None).unwrap()
    };
    let limit = MAX_PERFORMANCE_CHANNELS;
    assert!(SystemPerformanceRequest::new(with(limit, limit), Some(0.4), None).is_ok());
    for (inputs, outputs) in [(limit + 1, 1), (1, limit + 1), (200, 200)] {
        let e = SystemPerformanceRequest::new(with(inputs, outputs), Some(0.4), None).unwrap_err().to_string();
        assert!(e.contains("system") && e.contains(&format!("at most {limit}")), "{e}");
    }
}
