//! Theorem 1 by two routes: the full 2n×2n matrices and the exact reduction to
//! `λ_min(H)`, `λ_max(H)` (docs/derivations.md#theorem-1-exact-reduction), for checks and for the SDP search.

use crate::common::{self, lambda_max, lambda_min, EnsureInformed, GraphLaw, Pinning};

use nalgebra::{DMatrix, SymmetricEigen};
use proptest::prelude::*;
use uuvlmi::{
    theorem1::{self, WeightFormulation, WeightSearchSettings},
    Gains, Graph, Render,
};

/// A random connected weighted graph: a random spanning tree plus random extra edges, weights
/// in [0.2, 2], and a random nonempty informed set with b_i in [0.3, 1.5].
fn graph_strategy() -> impl Strategy<Value = Graph> {
    common::connected_graph(GraphLaw {
        vehicles: 2..=7,
        weights: 0.2..2.0,
        extra_edge: 0.3,
        informed: 0.4,
        pinning: Pinning::Uniform(0.3..1.5),
        ensure_informed: EnsureInformed::RandomIfNone,
    })
}

/// Solver-route tolerance: Clarabel's gap and feasibility tolerances are 1e-8 (relative), and
/// the margin t is O(1e-3..1) here, so optimal margins of two formulations agree to ~1e-7;
/// 1e-6 relative leaves a factor 10.
const OPT_TOL: f64 = 1e-6;

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..common::proptest_config() })]

    /// The reduction's λ_max(PE + E'P) equals the assembled matrix's, for any P0 (not only the
    /// sign): λ_max S(λ) is convex in λ, so its maximum over spec(H) sits at an endpoint.
    #[test]
    fn reduction_equals_full_matrix(
        g in graph_strategy(),
        kp in 0.1f64..5.0, kv in 0.1f64..5.0,
        k1 in 0.1f64..5.0, k2 in -2.0f64..2.0, k3 in 0.1f64..5.0,
    ) {
        let p0 = theorem1::lyapunov_weight(k1, k2, k3);
        let ev = theorem1::evaluate(&g, kp, kv, &p0);
        let scale = theorem1::full_condition_matrix(&g, kp, kv, &p0).abs().max().max(1.0);
        prop_assert!((ev.lyapunov_max_eig - ev.reduced_lyapunov_max_eig()).abs() <= 1e-12 * scale * g.n() as f64,
            "full {} vs reduced {}", ev.lyapunov_max_eig, ev.reduced_lyapunov_max_eig());
        prop_assert!((ev.p_max_eig - ev.reduced_p_max_eig).abs() <= 1e-13 * p0.abs().max().max(1.0));
        // Third route: the reduction at every eigenvalue of H, not only the endpoints.
        let eig = SymmetricEigen::new(g.h()).eigenvalues;
        let every = eig.iter().map(|&l| lambda_max(&theorem1::reduced_condition_matrix(kp, kv, l, &p0)))
            .fold(f64::NEG_INFINITY, f64::max);
        prop_assert!((every - ev.lyapunov_max_eig).abs() <= 1e-12 * scale * g.n() as f64);
    }

    /// The closed-form interval of λ where S(λ) ≺ 0 agrees with eigenvalues of S(λ).
    #[test]
    fn negative_interval_matches_eigenvalues(
        kp in 0.1f64..5.0, kv in 0.1f64..5.0,
        k1 in 0.1f64..5.0, k2 in 0.01f64..2.0, k3 in 0.01f64..5.0,
        lambda in 0.01f64..10.0,
    ) {
        let p0 = theorem1::lyapunov_weight(k1, k2, k3);
        let top = lambda_max(&theorem1::reduced_condition_matrix(kp, kv, lambda, &p0));
        let inside = theorem1::negative_interval(kp, kv, k1, k2, k3).is_some_and(|(lo, hi)| lo < lambda && lambda < hi);
        let scale = theorem1::reduced_condition_matrix(kp, kv, lambda, &p0).abs().max();
        prop_assume!(top.abs() > 1e-9 * scale); // not on the boundary
        prop_assert_eq!(inside, top < 0.0, "lambda {} top {} interval {:?}", lambda, top,
            theorem1::negative_interval(kp, kv, k1, k2, k3));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 8, ..common::proptest_config() })]

    /// Both formulations reach the same optimal margin; where it clears the required margin,
    /// each certificate passes the other formulation's check and the rebuilt 2n×2n matrices
    /// prove it by eigenvalues. E is always Hurwitz here, but that does NOT make Theorem 1
    /// feasible: its P = P0 ⊗ I_n is structured, and one P0 must serve every eigenvalue of H
    /// (e.g. H with λ_min ≈ 0.07, λ_max ≈ 1.4 and Kp ≈ 0.7, Kv ≈ 0.77 has optimal margin ≈ 0).
    #[test]
    fn search_formulations_agree_and_certificates_check(g in graph_strategy(), kp in 0.2f64..4.0, kv in 0.2f64..4.0) {
        let settings = WeightSearchSettings::default();
        let full = theorem1::search_weights(&g, kp, kv, &WeightSearchSettings { formulation: WeightFormulation::Full, ..Default::default() }).unwrap();
        let reduced = theorem1::search_weights(&g, kp, kv, &settings).unwrap();
        let (tf, tr) = (full.margin.unwrap(), reduced.margin.unwrap());
        // Absolute 5e-8 ‖E‖_F: each solve's optimum is accurate to Clarabel's gap and
        // feasibility tolerances (1e-8 each), which are relative to the data's scale (P0 ⪯ I
        // is O(1), but PE + E'P carries ‖E‖), and two solves may err in opposite directions
        // (recorded cases: 2.3e-8 at t = 3.3e-3; 1.4e-7 at t = 4.4e-3 on a heavy graph).
        let e_norm = theorem1::error_matrix(&g, kp, kv).norm().max(1.0);
        prop_assert!((tf - tr).abs() <= OPT_TOL * tf.abs().max(tr.abs()).max(1e-3) + 5e-8 * e_norm,
            "full t = {} vs reduced t = {} (‖E‖_F = {})", tf, tr, e_norm);
        // Within a factor 10 of the required margin the two solves may fall either side of it.
        prop_assume!(tf.min(tr) > 10.0 * settings.min_margin || tf.max(tr) < 0.1 * settings.min_margin);
        if tf.max(tr) < 0.1 * settings.min_margin {
            prop_assert!(!full.lmi_certified && !reduced.lmi_certified, "{}\n{}", full.summary, reduced.summary);
            return Ok(());
        }
        prop_assert!(full.lmi_certified, "{}", full.summary);
        prop_assert!(reduced.lmi_certified, "{}", reduced.summary);
        // Clarabel's feasibility tolerance (1e-8) is relative to the data's scale: in PE + E'P
        // the unknown P0 (normalized to P0 ≤ I) is multiplied by E, so the margin the solver
        // reports can exceed the rebuilt one by about 1e-8 ‖E‖ (a recorded case: 1.1e-7 at
        // ‖E‖_F ≈ 13). P > t I involves no data: the O(1) normalization alone.
        let e_scale = e_norm;
        let (lyap_tol, p_tol) = (1e-7 * e_scale, 1e-7);
        for (name, s) in [("full", &full), ("reduced", &reduced)] {
            let ev = theorem1::evaluate(&g, kp, kv, &s.p0);
            let t = s.margin.unwrap();
            // Each certificate, rebuilt on the other route, proves the margin it claims (to the
            // solver's feasibility tolerance, scaled as above).
            prop_assert!(ev.lyapunov_max_eig <= -t + lyap_tol, "{}: full check {} vs t {}", name, ev.lyapunov_max_eig, t);
            prop_assert!(ev.reduced_lyapunov_max_eig() <= -t + lyap_tol, "{}: reduced check {} vs t {}", name, ev.reduced_lyapunov_max_eig(), t);
            prop_assert!(ev.p_max_eig <= -t + p_tol && ev.reduced_p_max_eig <= -t + p_tol);
            // Independent rebuild: P0 ⊗ I_n and PE + E'P assembled here, not by the module.
            let n = g.n();
            let p = s.p0.kronecker(&DMatrix::identity(n, n));
            let e = theorem1::error_matrix(&g, kp, kv);
            let lyap = &p * &e + e.transpose() * &p;
            prop_assert!(lambda_max(&lyap) < 0.0 && lambda_min(&p) > 0.0);
            prop_assert!(lambda_max(&(&s.p0 - DMatrix::identity(2, 2))) <= 1e-7, "normalization P0 <= I");
            // k2 > 0 is implied by S ≺ 0 (S_11 = −2 k2 Kp λ); k1, k3 > 0 by P0 ≻ 0.
            let (k1, k2, k3) = s.weights();
            prop_assert!(k1 > 0.0 && k2 > 0.0 && k3 > 0.0);
        }
        // E is Hurwitz (the reason the search is feasible), by its eigenvalues.
        let e = theorem1::error_matrix(&g, kp, kv);
        let abscissa = e.complex_eigenvalues().iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max);
        prop_assert!(abscissa < 0.0);
    }
}

/// `check` certifies the searched gains and re-reports the verified numbers; re-checking the
/// certificate's own (k1, k2, k3) with the no-solver route certifies them too.
#[test]
fn searched_certificate_passes_the_given_gains_check() {
    let g = Graph::path(4, &[1]).unwrap();
    let report = theorem1::check(&g, &Gains::pd(1.5, 4.0)).unwrap();
    assert!(report.certified, "{}", report.human());
    assert!(report.solver.is_some());
    let cert = &report.certificate;
    let mut given = Gains::pd(1.5, 4.0);
    given.k1 = cert.scalar("k1");
    given.k2 = cert.scalar("k2");
    given.k3 = cert.scalar("k3");
    let recheck = theorem1::check(&g, &given).unwrap();
    assert!(recheck.certified, "{}", recheck.human());
    assert!(recheck.solver.is_none());
    for (a, b) in report.conditions.iter().zip(&recheck.conditions) {
        assert_eq!(a.name, b.name);
        assert!((a.max_eig - b.max_eig).abs() < 1e-12, "{} vs {}", a.max_eig, b.max_eig);
        assert!(a.max_eig <= -cert.scalar("margin").unwrap() + 1e-7);
    }
    assert!(report.notes.iter().any(|n| n.contains("update-law gains")));
}

/// Given gains that violate the condition are reported not certified, with the violated
/// condition's eigenvalue matching an independent rebuild, and P > 0 kept separate.
#[test]
fn violating_gains_are_not_certified() {
    let g = Graph::complete(3, &[0, 1, 2]).unwrap(); // H = L + I: spectrum {1, 4, 4}
    let mut gains = Gains::pd(1.5, 4.0);
    (gains.k1, gains.k2, gains.k3) = (Some(4.0), Some(1.0), Some(0.4)); // certifies λ in (0.1, 0.4) only
    let report = theorem1::check(&g, &gains).unwrap();
    assert!(!report.certified);
    let p_cond = &report.conditions[0];
    let lyap = &report.conditions[1];
    assert!(p_cond.satisfied && p_cond.max_eig < 0.0);
    assert!(!lyap.satisfied && lyap.max_eig > 0.0);
    let p0 = theorem1::lyapunov_weight(4.0, 1.0, 0.4);
    let at_one = lambda_max(&theorem1::reduced_condition_matrix(1.5, 4.0, 1.0, &p0));
    let at_four = lambda_max(&theorem1::reduced_condition_matrix(1.5, 4.0, 4.0, &p0));
    assert!((lyap.max_eig - at_one.max(at_four)).abs() < 1e-12);
    // −λ_min(P0) in closed form: λ_min = (tr − √(tr² − 4 det))/2 with tr = 4.4, det = 0.6.
    let lmin = (4.4 - (4.4f64 * 4.4 - 2.4).sqrt()) / 2.0;
    assert!((p_cond.max_eig + lmin).abs() < 1e-12);
}

/// A P0 that is not positive definite fails "P > 0" even when the given k's are finite.
#[test]
fn indefinite_p_fails_the_positivity_condition() {
    let g = Graph::path(3, &[0]).unwrap();
    let mut gains = Gains::pd(1.0, 1.0);
    (gains.k1, gains.k2, gains.k3) = (Some(1.0), Some(2.0), Some(1.0)); // det = −3
    let report = theorem1::check(&g, &gains).unwrap();
    assert!(!report.certified);
    assert!(!report.conditions[0].satisfied);
    assert!((report.conditions[0].max_eig - 1.0).abs() < 1e-12, "-lambda_min = -(1 - 2) = 1");
}

#[test]
fn bad_min_margin_is_rejected() {
    let g = Graph::path(2, &[0]).unwrap();
    let s = WeightSearchSettings { min_margin: 0.0, ..Default::default() };
    assert!(theorem1::search_weights(&g, 1.0, 1.0, &s).unwrap_err().to_string().contains("min_margin"));
}

/// Above `FULL_ROUTE_MAX_N` the check is the exact reduction alone; on a graph just above it the
/// assembled 2n×2n matrices (built here) agree with it to roundoff, and n = 1000 is a fast check.
#[test]
fn large_graphs_are_checked_by_the_reduction_and_it_matches_the_full_matrices() {
    let n = theorem1::FULL_ROUTE_MAX_N + 1;
    let g = Graph::path(n, &[0, n / 2]).unwrap();
    let (kp, kv, (k1, k2, k3)) = (1.5, 4.0, (4.0, 1.0, 0.4));
    let p0 = theorem1::lyapunov_weight(k1, k2, k3);
    let ev = theorem1::evaluate(&g, kp, kv, &p0);
    assert!(!ev.full_route);
    let full = lambda_max(&theorem1::full_condition_matrix(&g, kp, kv, &p0));
    assert!((full - ev.lyapunov_max_eig).abs() <= 1e-9 * (1.0 + full.abs()), "full {full} vs reduced {}", ev.lyapunov_max_eig);
    let p_full = -lambda_min(&p0.kronecker(&DMatrix::identity(n, n)));
    assert!((p_full - ev.p_max_eig).abs() <= 1e-12);

    let big = Graph::path(1000, &[0]).unwrap();
    let gains = Gains { k1: Some(k1), k2: Some(k2), k3: Some(k3), ..Gains::pd(kp, kv) };
    let report = theorem1::check(&big, &gains).unwrap();
    assert_eq!(report.conditions.len(), 2);
    assert!(report.notes.iter().any(|n| n.contains("exact reduction") && n.contains("alone")));
}
