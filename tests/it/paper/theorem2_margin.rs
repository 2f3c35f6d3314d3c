//! The largest delay certified by Theorem 2 (C1–C2): the one-SDP route (`max_delay`) against
//! the bisection on fixed-τ feasibility (`bisect_max_delay`, Q free, r = 1, no congruence),
//! on every shipped 3-vehicle topology and on random connected graphs; the exact delay margin
//! as an upper bound; dense eigenvalues and sparse Cholesky agreeing on the verification.

use crate::common::{self, Draws, EnsureInformed, GraphLaw, Pinning};

use proptest::strategy::Strategy;
use uuvlmi::{
    theorem2::{self, EigRoute, MaxDelayOptions},
    Gains, Graph, Render,
};

/// Bisection tolerance (relative 1e-4), as in docs/performance.md.
const BISECT_TOL: f64 = 1e-4;

fn graphs() -> Vec<(String, Graph)> {
    common::shipped_topologies()
}

/// A random connected graph on `n` vehicles: a random spanning tree plus extra edges, random
/// weights in [0.5, 1.5], a random nonempty informed set (b_i = 1).
fn random_graph(n: usize) -> impl Strategy<Value = Graph> {
    common::connected_graph(GraphLaw {
        vehicles: n..=n,
        weights: 0.5..1.5,
        extra_edge: 0.3,
        informed: 0.4,
        pinning: Pinning::Unit,
        ensure_informed: EnsureInformed::RandomAlways,
    })
}

/// Both routes on one graph; returns (one-SDP τ*, bisection τ) or None if neither certifies.
fn both_routes(name: &str, g: &Graph, kp: f64, kv: f64) -> Option<(f64, f64)> {
    let opts = MaxDelayOptions::default();
    let sdp = theorem2::max_delay(g, kp, kv, 2.0, &opts).unwrap();
    let bis = theorem2::bisect_max_delay(g, kp, kv, BISECT_TOL, &opts).unwrap();
    match (sdp.tau, bis.tau) {
        (None, None) => {
            eprintln!("{name:>16}: no tau certified by either route ({:?})", sdp.notes);
            None
        }
        (Some(t), Some(b)) => {
            let hi = bis.tau_infeasible.expect("bracketed");
            eprintln!("{name:>16}: one SDP {t:.6}, bisection [{b:.6}, {hi:.6}] in {} solves", bis.solves);
            assert!(sdp.certified && sdp.conditions.iter().all(|c| c.satisfied), "{name}");
            // The bisection's bracket holds the true τ* to 1e-4; the margins ε = 1e-6 of the
            // two formulations and the solver's 1e-8 tolerances move it far less.
            assert!(t >= b * (1.0 - 2e-4) && t <= hi * (1.0 + 2e-4), "{name}: one SDP {t} outside bisection [{b}, {hi}]");
            Some((t, b))
        }
        (s, b) => panic!("{name}: the routes disagree on existence: one SDP {s:?}, bisection {b:?}"),
    }
}

#[test]
fn one_sdp_agrees_with_bisection_on_every_shipped_topology() {
    let mut certified = 0;
    for (name, g) in graphs() {
        for (kp, kv) in [(1.5, 3.0), (1.5, 4.0)] {
            if both_routes(&format!("{name} {kp}/{kv}"), &g, kp, kv).is_some() {
                certified += 1;
            }
        }
    }
    assert!(certified >= 2, "at least the all-informed topologies certify a delay");
}

#[test]
fn one_sdp_agrees_with_bisection_on_random_connected_graphs() {
    // A seed whose four cases all certify a delay, so that each compares two values of tau*.
    let mut draws = Draws::new(0x9e37_79b9_7f4a_7c18);
    for case in 0..4 {
        let n = 3 + case;
        let g = draws.draw(random_graph(n));
        let kp = draws.draw(0.5..2.5);
        let kv = draws.draw(1.0..4.0);
        both_routes(&format!("random n={n}"), &g, kp, kv);
    }
}

#[test]
fn certified_delay_is_below_the_exact_delay_margin() {
    for (name, g) in graphs() {
        let m = theorem2::max_delay(&g, 1.5, 3.0, 2.0, &MaxDelayOptions::default()).unwrap();
        let exact = uuvlmi::tracking_exact_margin(&g, 1.5, 3.0).unwrap();
        if let (Some(t), Some(e)) = (m.tau, exact.max_tau()) {
            assert!(t < e, "{name}: Theorem 2 certifies {t} above the exact margin {e}");
        }
    }
}

#[test]
fn check_certifies_with_the_rho1_that_max_delay_reports() {
    // Second route for the C3 bookkeeping: feed max_delay's r = 1/τ and a ρ1 just above what it
    // says C3 needs into `check` at 0.999 τ*; it must certify all five conditions.
    let g = Graph::path(3, &[0, 1, 2]).unwrap();
    let m = theorem2::max_delay(&g, 1.5, 3.0, 2.0, &MaxDelayOptions::default()).unwrap();
    let tau = m.tau.expect("path with all informed certifies a delay");
    let mut gains = Gains::pd(1.5, 3.0);
    gains.r = m.r;
    gains.rho1 = Some(m.rho1_needed.unwrap() * 1.01);
    gains.phi_sq_max = Some(2.0);
    let rep = theorem2::check(&g, &gains, 0.999 * tau).unwrap();
    assert!(rep.certified, "{}", rep.human());
    // And beyond τ* the check must fail (τ* is the optimum over all certificates).
    gains.rho1 = Some(1e3);
    let rep = theorem2::check(&g, &gains, 1.01 * tau).unwrap();
    assert!(!rep.certified, "{}", rep.human());
}

#[test]
fn sparse_cholesky_and_dense_eigenvalues_agree_on_the_verification() {
    let informed: Vec<usize> = (0..40).collect();
    let g = Graph::path(40, &informed).unwrap();
    let dense = theorem2::max_delay(&g, 1.5, 3.0, 2.0, &MaxDelayOptions { route: EigRoute::Dense, ..Default::default() }).unwrap();
    let sparse =
        theorem2::max_delay(&g, 1.5, 3.0, 2.0, &MaxDelayOptions { route: EigRoute::SparseCholesky, ..Default::default() }).unwrap();
    assert!(dense.certified && sparse.certified);
    assert_eq!(dense.tau, sparse.tau);
    for (d, s) in dense.conditions.iter().zip(&sparse.conditions) {
        // Sparse: a proved upper bound on λ_max, found by 30 halvings (lmi's default
        // `cholesky_steps`) of the shift interval [Gershgorin bound, min diagonal], whose
        // width here is below 100: resolution 100 / 2^30 < 1e-7.
        assert!(s.max_eig >= d.max_eig - 1e-12 && s.max_eig - d.max_eig < 1e-7, "{}: {} vs {}", d.name, s.max_eig, d.max_eig);
    }
}

#[test]
fn bad_inputs_are_errors() {
    let g = Graph::path(3, &[0]).unwrap();
    let o = MaxDelayOptions::default();
    assert!(theorem2::max_delay(&g, -1.0, 3.0, 2.0, &o).is_err());
    assert!(theorem2::bisect_max_delay(&g, 1.0, 3.0, 0.0, &o).is_err());
    assert!(theorem2::feasible_at(&g, 1.0, 3.0, 0.0, &o).is_err());
}

/// The bisection with Q eliminated (`Q = τ C2m + δI`) lands on the same τ* as the bisection
/// with a free Q (up to the bisection tolerance): the elimination loses nothing.
#[test]
fn eliminating_q_in_the_bisection_loses_nothing() {
    use uuvlmi::theorem2::QForm;
    let free = MaxDelayOptions::default();
    let elim = MaxDelayOptions { q_form: QForm::Eliminated, ..Default::default() };
    let mut draws = Draws::new(0x2545_f491_4f6c_dd1d);
    let mut cases: Vec<(String, Graph)> = graphs();
    cases.extend((0..3).map(|k| (format!("random n={}", 4 + k), draws.draw(random_graph(4 + k)))));
    for (name, g) in cases {
        let a = theorem2::bisect_max_delay(&g, 1.5, 3.0, BISECT_TOL, &free).unwrap();
        let b = theorem2::bisect_max_delay(&g, 1.5, 3.0, BISECT_TOL, &elim).unwrap();
        match (a.tau, b.tau) {
            (Some(x), Some(y)) => assert!((x - y).abs() <= 2.0 * BISECT_TOL * x, "{name}: Q free {x} vs eliminated {y}"),
            (None, None) => {}
            other => panic!("{name}: {other:?}"),
        }
    }
}
