//! The nominal loop is the linear delay system, checked by an independent route.
//!
//! With a perfect model (no mismatch, current or thrust limit) the feedback linearization is
//! exact, so each vehicle is a double integrator in the earth frame, and with W̃ = 0 (estimator
//! `known`, or `off` with an unaccelerated target) the errors E = [E_p; E_v] of each axis obey
//! (31): Ė = A0 E + A1 E(t−τ), A0 = M⊗I − NK⊗L, A1 = −NK⊗B. Here that system is integrated
//! by a different method from the simulator's (exponential integrator with the delayed term
//! linear in time over each step, from a Van Loan block exponential, instead of RK4 with cubic
//! Hermite history) and compared with the simulated nonlinear vehicles.

use std::f64::consts::PI;
use std::path::Path;

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;
use uuvlmi::{Estimator, Gains, Graph, RunVerdict, Scenario};

/// A scenario with three vehicles at nontrivial headings and yaw rates (so R(ψ) is exercised).
fn scenario_json(graph: &str, gains: &str, tau: f64, duration: f64, estimator: &str, accelerated: bool) -> String {
    let acceleration = if accelerated {
        r#"{"x": [{"kind": "sin", "omega_pi": 0.1, "weight": 0.4}, {"kind": "cos", "omega_pi": 0.05, "weight": 0.2}],
            "y": [{"kind": "cos", "omega_pi": 0.1, "weight": 0.8}, {"kind": "sin", "omega_pi": 0.05, "weight": 0.4}]}"#
    } else {
        r#"{"x": [{"kind": "sin", "omega_pi": 0.1, "weight": 0.0}], "y": [{"kind": "const", "weight": 0.0}]}"#
    };
    format!(
        r#"{{
        "graph": {graph}, "gains": {gains}, "law": "theorem2", "tau": {tau}, "duration": {duration}, "dt": 0.001,
        "sample_dt": 0.05,
        "initial": [{{"eta": [30, 47, 0.5], "surge": 1, "sway": 0.2, "yaw_rate": 0.1}},
                    {{"eta": [17, 40, -1.0], "surge": 0.5}},
                    {{"eta": [31, 20, 2.0], "surge": 1, "yaw_rate": -0.2}}],
        "target": {{"initial": {{"position": [3, -4], "velocity": [0.3, 0.1]}}, "acceleration": {acceleration}}},
        "estimator": "{estimator}"
    }}"#
    )
}

fn initial_errors(s: &Scenario, axis: usize) -> DVector<f64> {
    let n = s.initial.len();
    let mut e = DVector::zeros(2 * n);
    for (i, v) in s.initial.iter().enumerate() {
        let (sn, cs) = v.eta[2].sin_cos();
        let ground = [cs * v.surge - sn * v.sway, sn * v.surge + cs * v.sway];
        e[i] = v.eta[axis] - s.target.position[axis];
        e[n + i] = ground[axis] - s.target.velocity[axis];
    }
    e
}

/// Samples E(t_k), t_k = k h, of Ė = A0 E + A1 E(t − m h) with E(θ) = E(0) for θ ≤ 0, using
/// E_{k+1} = e^{A0 h} E_k + F1 A1 E_{k−m} + F2 A1 (E_{k−m+1} − E_{k−m}) where
/// F1 = ∫₀ʰ e^{A0(h−s)} ds and F2 = ∫₀ʰ e^{A0(h−s)} (s/h) ds come from one block exponential.
fn linear_delay_solution(a0: &DMatrix<f64>, a1: &DMatrix<f64>, e0: &DVector<f64>, h: f64, m: usize, steps: usize) -> Vec<DVector<f64>> {
    let d = a0.nrows();
    if m == 0 {
        let phi = (a0 + a1).scale(h).exp();
        let mut out = vec![e0.clone()];
        for k in 0..steps {
            out.push(&phi * &out[k]);
        }
        return out;
    }
    let mut z = DMatrix::zeros(3 * d, 3 * d);
    z.view_mut((0, 0), (d, d)).copy_from(a0);
    z.view_mut((0, d), (d, d)).fill_with_identity();
    z.view_mut((d, 2 * d), (d, d)).copy_from(&DMatrix::<f64>::identity(d, d).scale(1.0 / h));
    let big = z.scale(h).exp();
    let phi = big.view((0, 0), (d, d)).into_owned();
    let f1a1 = big.view((0, d), (d, d)).into_owned() * a1;
    let f2a1 = big.view((0, 2 * d), (d, d)).into_owned() * a1;
    let mut out: Vec<DVector<f64>> = vec![e0.clone()];
    let past = |out: &Vec<DVector<f64>>, j: isize| if j <= 0 { out[0].clone() } else { out[j as usize].clone() };
    for k in 0..steps {
        let (lo, hi) = (past(&out, k as isize - m as isize), past(&out, k as isize - m as isize + 1));
        let next = &phi * &out[k] + &f1a1 * &lo + &f2a1 * (&hi - &lo);
        out.push(next);
    }
    out
}

fn loop_matrices(graph: &Graph, kp: f64, kv: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = graph.n();
    let (l, b) = (graph.laplacian(), graph.pinning());
    let mut a0 = DMatrix::zeros(2 * n, 2 * n);
    a0.view_mut((0, n), (n, n)).fill_with_identity();
    a0.view_mut((n, 0), (n, n)).copy_from(&(-kp * &l));
    a0.view_mut((n, n), (n, n)).copy_from(&(-kv * &l));
    let mut a1 = DMatrix::zeros(2 * n, 2 * n);
    a1.view_mut((n, 0), (n, n)).copy_from(&(-kp * &b));
    a1.view_mut((n, n), (n, n)).copy_from(&(-kv * &b));
    (a0, a1)
}

/// Largest deviation between the simulated errors and the linear prediction, over both axes and
/// all samples, and the largest error magnitude (for a relative tolerance).
fn compare_with_linear(text: &str, kp: f64, kv: f64) -> (f64, f64) {
    compare_with_linear_at(text, kp, kv, 1)
}

/// As [`compare_with_linear`], with the reference integrated at step dt / `refine`.
fn compare_with_linear_at(text: &str, kp: f64, kv: f64, refine: usize) -> (f64, f64) {
    let s = Scenario::from_json_str(text, Path::new(".")).unwrap();
    let run = uuvlmi::simulate(&s).unwrap();
    let n = s.graph.n();
    let (a0, a1) = loop_matrices(&s.graph, kp, kv);
    let h = s.dt / refine as f64;
    let m = (s.tau / h).round() as usize;
    assert!((m as f64 * h - s.tau).abs() < 1e-12, "the reference needs tau = m h");
    let every = s.sample_every() * refine;
    let t = run.trajectory.column("t").unwrap();
    let (mut worst, mut scale) = (0.0f64, 0.0f64);
    for (axis, (pe, ve)) in [(0, ("ex", "evx")), (1, ("ey", "evy"))] {
        let lin = linear_delay_solution(&a0, &a1, &initial_errors(&s, axis), h, m, s.steps() * refine);
        for i in 0..n {
            let sim_p = run.trajectory.column(&format!("uuv{}_{pe}", i + 1)).unwrap();
            let sim_v = run.trajectory.column(&format!("uuv{}_{ve}", i + 1)).unwrap();
            for (k, tk) in t.iter().enumerate() {
                let step = (tk / h).round() as usize;
                assert_eq!(step, (k * every).min(s.steps() * refine));
                worst = worst.max((sim_p[k] - lin[step][i]).abs()).max((sim_v[k] - lin[step][n + i]).abs());
                scale = scale.max(lin[step][i].abs()).max(lin[step][n + i].abs());
            }
        }
    }
    eprintln!("linear comparison: worst deviation {worst:.3e}, scale {scale:.3e}");
    (worst, scale)
}

const PATH3_LEADER1: &str = r#"{"adjacency": [[0,1,0],[1,0,1],[0,1,0]], "informed": [1,0,0]}"#;
const EX2_GAINS: &str = r#"{"kp": 1.5, "kv": 3, "r": 0.1, "rho1": 6, "rho2": 2}"#;

// Tolerance: the reference integrator's delayed term is linear in time over each step, an
// O(h²) approximation (h = 1 ms) of a smooth signal; the simulator's RK4 + Hermite history is
// O(h⁴). Observed: 2.2e-7 of the largest error with τ > 0, 2.5e-12 with τ = 0. A relative 2e-6
// leaves a 10x margin and is far below what a wrong sign, index or delay produces (O(1), see
// `a_wrong_delay_is_detected_by_the_comparison`).
const REL_TOL: f64 = 2e-6;

#[test]
fn known_estimator_follows_the_linear_delay_system_with_an_accelerating_target() {
    let (worst, scale) = compare_with_linear(&scenario_json(PATH3_LEADER1, EX2_GAINS, 0.1, 30.0, "known", true), 1.5, 3.0);
    assert!(scale > 10.0, "the comparison must see sizeable errors: {scale}");
    assert!(worst <= REL_TOL * scale, "deviation {worst:.3e} vs scale {scale:.3e}");
}

#[test]
fn estimator_off_with_a_constant_velocity_target_is_the_same_linear_system() {
    let (worst, scale) = compare_with_linear(&scenario_json(PATH3_LEADER1, EX2_GAINS, 0.25, 30.0, "off", false), 1.5, 3.0);
    assert!(worst <= REL_TOL * scale, "deviation {worst:.3e} vs scale {scale:.3e}");
}

#[test]
fn undelayed_loop_is_the_linear_system_with_h() {
    let (worst, scale) = compare_with_linear(&scenario_json(PATH3_LEADER1, EX2_GAINS, 0.0, 20.0, "known", true), 1.5, 3.0);
    assert!(worst <= REL_TOL * scale, "deviation {worst:.3e} vs scale {scale:.3e}");
}

#[test]
fn a_delay_between_grid_points_is_interpolated_to_fourth_order() {
    // τ = 0.1234 s is not a multiple of dt = 1 ms: the half-step and full-step stages all read
    // the delay line between grid points (cubic Hermite). The reference runs at h = 0.1 ms, where
    // τ = 1234 h and its own O(h²) error is ~100x below the tolerance.
    let text = scenario_json(PATH3_LEADER1, EX2_GAINS, 0.1234, 20.0, "known", true);
    let (worst, scale) = compare_with_linear_at(&text, 1.5, 3.0, 10);
    assert!(worst <= REL_TOL * scale, "deviation {worst:.3e} vs scale {scale:.3e}");
}

#[test]
fn a_wrong_delay_is_detected_by_the_comparison() {
    // Guard against a vacuous comparison: simulating τ = 0.2 against the τ = 0.1 prediction
    // must fail the tolerance by orders of magnitude.
    let text = scenario_json(PATH3_LEADER1, EX2_GAINS, 0.2, 30.0, "known", true);
    let s = Scenario::from_json_str(&text, Path::new(".")).unwrap();
    let run = uuvlmi::simulate(&s).unwrap();
    let (a0, a1) = loop_matrices(&s.graph, 1.5, 3.0);
    let lin = linear_delay_solution(&a0, &a1, &initial_errors(&s, 0), s.dt, 100, s.steps());
    let sim_p = run.trajectory.column("uuv1_ex").unwrap();
    let every = s.sample_every();
    let worst = sim_p.iter().enumerate().map(|(k, v)| (v - lin[(k * every).min(s.steps())][0]).abs()).fold(0.0, f64::max);
    assert!(worst > 1e3 * REL_TOL * 40.0, "{worst}");
}

// ---------------------------------------------------------------------------------------------
// Delay margin of the all-informed loop, computed here by a 1-D root find.

/// Crossing delays of the mode s² + (Kp + Kv s)(μ + e^{−sτ}): at s = jω,
/// e^{−jωτ} = z(ω) = ω²/(Kp + jKvω) − μ must have |z| = 1; each root ω > 0 of |z(ω)| − 1 gives
/// τ = (−arg z mod 2π)/ω (the smallest of the τ + 2πk/ω family).
fn mode_crossing_delays(kp: f64, kv: f64, mu: f64) -> Vec<(f64, f64)> {
    let z = |w: f64| Complex64::new(w * w, 0.0) / Complex64::new(kp, kv * w) - mu;
    let g = |w: f64| z(w).norm() - 1.0;
    let mut out = Vec::new();
    let (lo, hi, cells) = (1e-6, 10.0 * (1.0 + kp + kv + mu), 200_000);
    let mut prev = (lo, g(lo));
    for c in 1..=cells {
        let w = lo + (hi - lo) * c as f64 / cells as f64;
        let gw = g(w);
        if prev.1 == 0.0 || prev.1.signum() != gw.signum() {
            let (mut a, mut b) = (prev.0, w);
            for _ in 0..200 {
                let mid = 0.5 * (a + b);
                if g(a).signum() == g(mid).signum() {
                    a = mid
                } else {
                    b = mid
                }
            }
            let w0 = 0.5 * (a + b);
            let tau = (-z(w0).arg()).rem_euclid(2.0 * PI) / w0;
            out.push((w0, tau));
        }
        prev = (w, gw);
    }
    out
}

fn all_informed_margin(graph: &Graph, kp: f64, kv: f64) -> f64 {
    let eig = nalgebra::SymmetricEigen::new(graph.laplacian()).eigenvalues;
    eig.iter().flat_map(|&mu| mode_crossing_delays(kp, kv, mu.max(0.0))).map(|(_, tau)| tau).fold(f64::INFINITY, f64::min)
}

#[test]
fn root_find_reproduces_the_hand_formula_and_solves_the_characteristic_equation() {
    let (kp, kv) = (1.5f64, 3.0f64);
    // The μ = 0 mode crosses (docs/derivations.md#hand-check-the-consensus-mode) at ω² = (Kv² + √(Kv⁴ + 4Kp²))/2, τ0 = arctan(Kv ω/Kp)/ω.
    let w = ((kv * kv + (kv.powi(4) + 4.0 * kp * kp).sqrt()) / 2.0).sqrt();
    let tau0 = (kv * w / kp).atan() / w;
    let found = mode_crossing_delays(kp, kv, 0.0);
    assert_eq!(found.len(), 1);
    assert!((found[0].0 - w).abs() < 1e-9 && (found[0].1 - tau0).abs() < 1e-9, "{found:?} vs {w} {tau0}");
    for mu in [0.0, 1.0, 3.0] {
        for (w, tau) in mode_crossing_delays(kp, kv, mu) {
            let s = Complex64::new(0.0, w);
            let residual = s * s + (kp + kv * s) * (mu + (-s * tau).exp());
            assert!(residual.norm() < 1e-7, "mu={mu} w={w} tau={tau}: {residual}");
        }
    }
}

fn margin_run(tau: f64, duration: f64) -> (uuvlmi::Summary, Vec<f64>, Vec<f64>) {
    let graph = r#"{"adjacency": [[0,1,0],[1,0,1],[0,1,0]], "informed": [1,1,1]}"#;
    let text = scenario_json(graph, EX2_GAINS, tau, duration, "known", true).replace("\"dt\": 0.001", "\"dt\": 0.002");
    let s = Scenario::from_json_str(&text, Path::new(".")).unwrap();
    assert_eq!(s.estimator, Estimator::Known);
    let run = uuvlmi::simulate(&s).unwrap();
    let t = run.trajectory.column("t").unwrap();
    let e = run.trajectory.column("uuv2_ex").unwrap();
    (run.summary, t, e)
}

fn window_max(t: &[f64], e: &[f64], from: f64, to: f64) -> f64 {
    t.iter().zip(e).filter(|(tk, _)| **tk >= from && **tk <= to).map(|(_, v)| v.abs()).fold(0.0, f64::max)
}

#[test]
fn errors_converge_just_below_the_exact_delay_margin_and_grow_just_above() {
    let graph = Graph::path(3, &[0, 1, 2]).unwrap();
    let margin = all_informed_margin(&graph, 1.5, 3.0);
    // The μ = 0 (consensus) mode bounds the margin from above (docs/derivations.md#hand-check-the-consensus-mode).
    let w = ((9.0 + (81.0f64 + 9.0).sqrt()) / 2.0).sqrt();
    assert!(margin <= (3.0 * w / 1.5).atan() / w + 1e-12);
    assert!(margin > 0.1 && margin < 1.0, "{margin}");

    // Just below: decays to the convergence threshold. Just above: grows without bound (the run
    // stops at the 1e12 blow-up guard or ends far above its start).
    let duration = 200.0;
    let (below, t, e) = margin_run(0.95 * margin, duration);
    assert_eq!(below.verdict, RunVerdict::Converged, "{}", below.reason);
    assert!(window_max(&t, &e, 0.8 * duration, duration) < 1e-3 * window_max(&t, &e, 0.0, 0.2 * duration));

    let (above, t, e) = margin_run(1.05 * margin, duration);
    assert_eq!(above.verdict, RunVerdict::Diverged, "{}", above.reason);
    let last = t.len() - 1;
    assert!(window_max(&t, &e, t[last] - 20.0, t[last]) > 1e3 * window_max(&t, &e, 0.0, 20.0), "{}", above.reason);
}

#[test]
fn validate_runs_the_default_scenario() {
    let graph = Graph::path(3, &[0]).unwrap();
    let gains = Gains::from_json_str(EX2_GAINS).unwrap();
    let summary = uuvlmi::validate(&graph, &gains, uuvlmi::Law::Theorem2, 0.1).unwrap();
    assert_eq!(summary.vehicles.len(), 3);
    assert!(summary.verdict.is_success(), "{}", summary.reason);
    // Far beyond the margin of this loop the same call reports divergence.
    let summary = uuvlmi::validate(&graph, &gains, uuvlmi::Law::Theorem2, 2.0).unwrap();
    assert_eq!(summary.verdict, RunVerdict::Diverged, "{}", summary.reason);
}
