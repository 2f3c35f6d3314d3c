//! Integral action (`ki`, docs/robustness.md#integral-action) against second routes: the 3n
//! loop's matrices against the closed-form characteristic polynomial per mode, its exact margin
//! against the spectrum on either side, its Bessel–Legendre certificate below that margin, the
//! simulator's steady error under a current, and the jobs that refuse it by name.

use std::path::PathBuf;

use nalgebra::{Complex, DMatrix, SymmetricEigen};
use uuvlmi::{
    app::check::CheckRequest,
    app::margin::{margin, MarginRequest},
    app::performance::PerformanceRequest,
    exact_delay_margin, rightmost_roots, simulate, Gains, Graph, LkfSystem, RunVerdict, Scenario,
};

fn ring() -> Graph {
    // The BlueROV2 fleet's ring of four, vehicles 1 and 3 informed.
    Graph::from_json_str(r#"{"adjacency": [[0,1,0,1],[1,0,1,0],[0,1,0,1],[1,0,1,0]], "informed": [1,0,1,0]}"#).unwrap()
}

fn fleet_gains(ki: f64) -> Gains {
    Gains { ki: Some(ki), ..Gains::pd(0.248204, 0.891787) }
}

#[test]
fn the_integral_loop_has_the_closed_form_spectrum_at_zero_delay() {
    // Per eigenvalue λ of H = L + diag(b), the loop ë = −(1 + K_i/s)(Kp + Kv s) λ e has the
    // characteristic polynomial s³ + λKv s² + λ(Kp + K_i Kv) s + λ K_i Kp: every eigenvalue of
    // A + A_d must be a root of one of them.
    let (graph, (kp, kv, ki)) = (ring(), (0.248204, 0.891787, 0.2));
    let system = LkfSystem::tracking_with_integral(&graph, kp, kv, ki).unwrap().delay_system().unwrap();
    let h = graph.laplacian() + DMatrix::from_diagonal(graph.informed());
    let lambdas = SymmetricEigen::new(h).eigenvalues;
    let eig = (&system.a + &system.ad).complex_eigenvalues();
    assert_eq!(eig.len(), 3 * graph.n());
    for mu in eig.iter() {
        let residual = lambdas
            .iter()
            .map(|&l| {
                let p = mu * mu * mu + mu * mu * (l * kv) + mu * (l * (kp + ki * kv)) + Complex::new(l * ki * kp, 0.0);
                p.norm() / (1.0 + mu.norm().powi(3))
            })
            .fold(f64::INFINITY, f64::min);
        assert!(residual < 1e-10, "eigenvalue {mu} is no root of the per-mode polynomial (residual {residual:e})");
    }
}

#[test]
fn the_exact_margin_of_the_integral_loop_is_where_the_spectrum_crosses() {
    let gains = fleet_gains(0.2);
    let system = LkfSystem::tracking_with_integral(&ring(), gains.kp, gains.kv, 0.2).unwrap().delay_system().unwrap();
    let margin = exact_delay_margin(&system).unwrap().max_tau().expect("a finite margin");
    // The spectral route (a discretized solution operator) is independent of the sweep; 3 %
    // either side is far outside its discretization error at 40 nodes.
    let abscissa = |tau: f64| rightmost_roots(&system, tau, 40).unwrap().iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max);
    assert!(abscissa(0.97 * margin) < 0.0, "unstable below the margin {margin}");
    assert!(abscissa(1.03 * margin) > 0.0, "stable above the margin {margin}");
    // Without integral action the margin is the PD loop's, which the integrator lowers here.
    let pd = uuvlmi::tracking_exact_margin(&ring(), gains.kp, gains.kv).unwrap().max_tau().unwrap();
    assert!(margin < pd, "integral action lowered no margin: {margin} vs {pd}");
}

#[test]
fn margin_certifies_the_integral_loop_below_its_exact_margin() {
    let request = MarginRequest::new(ring(), fleet_gains(0.2), Some(&["exact", "bessel-legendre"]), Some(1)).unwrap();
    let out = margin(&request).unwrap();
    assert_eq!(out.ki, Some(0.2));
    let exact = out.bounds.max_tau.exact.value().unwrap();
    let by_order = out.bounds.max_tau.bessel_legendre.clone().unwrap();
    let top = by_order[1].expect("order 1 certifies a delay");
    // A verified certificate of the same loop can never pass its exact margin; order 1 reaches
    // 0.99 of it on this loop (measured 2.3142 of 2.3158 at ki = 0.02, 1.5458 of 1.5541 here).
    assert!(top <= exact && top >= 0.95 * exact, "order 1: {top} against the exact margin {exact}");
    assert!(out.bounds.rows.iter().all(|r| r.notes.iter().any(|n| n.contains("integral action"))));
}

#[test]
fn jobs_whose_certificate_is_of_the_law_without_integral_action_refuse_it_by_name() {
    let gains = fleet_gains(0.2);
    let field = |e: uuvlmi::app::AppError| e.to_string();
    let e = field(CheckRequest::new(ring(), gains.clone(), "theorem2", Some(0.5)).unwrap_err());
    assert!(e.starts_with("ki:"), "{e}");
    let e = field(MarginRequest::new(ring(), gains.clone(), Some(&["exact", "theorem2"]), None).unwrap_err());
    assert!(e.starts_with("ki:"), "{e}");
    let e = field(PerformanceRequest::new(ring(), gains.clone(), 0.5, 1.0, None).unwrap_err());
    assert!(e.starts_with("ki:"), "{e}");
    // Among the defaults, the methods without it are skipped and say why.
    let defaults = MarginRequest::new(ring(), gains.clone(), None::<&[&str]>, None).unwrap();
    let skipped: Vec<&str> = defaults.skipped.iter().map(|s| s.method.name()).collect();
    assert_eq!(skipped, ["zero-exclusion", "theorem2"]);
    assert!(!defaults.methods.iter().any(|m| m.name() == "theorem2"));
    // The Bessel–Legendre check is of the loop with the integrator.
    assert!(CheckRequest::new(ring(), gains, "bessel-legendre:1", Some(0.5)).is_ok());
}

fn current_scenario(ki: f64, cancellation: f64) -> Scenario {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples/scenarios/real-vehicle");
    let mut file: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("current.json")).unwrap()).unwrap();
    file["gains"]["ki"] = ki.into();
    file["cancellation"] = cancellation.into();
    Scenario::from_json_str(&file.to_string(), &dir).unwrap()
}

#[test]
fn integral_action_takes_out_most_of_a_currents_steady_error() {
    // The current scenario (0.2 m/s, path-ends, τ = 1 s) with partial cancellation κ = 0.6: the
    // drag the controller leaves is a near-constant disturbance, which the PD loop answers with
    // a steady offset and the integrator drives out (measured 0.89 m → 0.26 m at 300 s).
    let without = simulate(&current_scenario(0.0, 0.6)).unwrap();
    let with = simulate(&current_scenario(0.1, 0.6)).unwrap();
    for run in [&without, &with] {
        assert_eq!(run.summary.verdict, RunVerdict::Bounded, "{}", run.summary.reason);
    }
    let (e0, e1) = (without.summary.ultimate_position_bound.unwrap(), with.summary.ultimate_position_bound.unwrap());
    assert!(e1 < 0.5 * e0, "with ki: {e1} m, without: {e0} m");
    // The integrators are recorded, and they hold what the drag needs: nonzero at the end.
    let zx = with.trajectory.column("uuv1_zx").expect("the integrator column");
    assert!(zx.last().unwrap().abs() > 1e-3);
    assert!(without.trajectory.column("uuv1_zx").is_none());
}

/// The shipped robust fleet (examples/bluerov2-fleet-robust.json) does what its note says, on a
/// CI-sized campaign (24 draws, seed 7; docs/robustness.md has 500): no draw diverges, the worst
/// ultimate error stays below the 0.5 m aimed at, and the nominal loop with the integrator is
/// certified for the scenario's 1 s transport delay with its lost packets (the sampled search is
/// bracketed by the same loop's exact margin, so staying below it is a guard, not a second route;
/// the second route of the fleet's claim is the simulation).
#[test]
fn the_shipped_robust_fleet_stays_within_half_a_metre_and_keeps_its_certificate() {
    use uuvlmi::app::monte_carlo::{monte_carlo, MonteCarloRequest};
    use uuvlmi::app::time_varying::SamplingSpec;
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples/bluerov2-fleet-robust.json");
    let request = MonteCarloRequest::from_path(&path, 24, 7).unwrap().with_envelope(false);
    let out = monte_carlo(&request, &|_| {}).unwrap();
    assert_eq!(out.diverged, 0, "{:?}", out.rows.iter().filter(|r| r.verdict == RunVerdict::Diverged).map(|r| r.index).collect::<Vec<_>>());
    let worst = out.ultimate_position_error.as_ref().unwrap().worst_m;
    assert!(worst <= 0.5, "worst ultimate error {worst} m");
    let fleet = Scenario::from_path(&path).unwrap();
    let mut request = MarginRequest::new(fleet.graph.clone(), fleet.gains.clone(), Some(&["exact"]), None).unwrap();
    request.sampling = Some(SamplingSpec::new(Some(0.25), None, 1).unwrap());
    let b = margin(&request).unwrap().bounds;
    let sampled = b.max_tau.sampled.value().expect("a sampled certificate");
    assert!(sampled >= 1.0, "certified transport delay {sampled} s below the scenario's 1 s");
    assert!(sampled < b.max_tau.exact.value().unwrap());
}
