//! Exact delay margin of the nominal tracking loop (paper (31)/(33), W̃ = 0): the n×n reduction
//! against the generic 2n computation, the all-informed closed form per mode, the spectral
//! discretization, and the paper's gains on every connected 3-vehicle topology.

use crate::common::{self, EnsureInformed, GraphLaw, Pinning};

use std::f64::consts::PI;

use num_complex::Complex64;
use proptest::prelude::*;
use uuvlmi::{
    exact_delay_margin, rightmost_roots, spectral_abscissa, tracking_delay_system, tracking_exact_margin, CrossingDirection, DelayError,
    DelayMargin, DelayMarginReport, Graph,
};

const PATH: [[f64; 3]; 3] = [[0.0, 1.0, 0.0], [1.0, 0.0, 1.0], [0.0, 1.0, 0.0]];
const TRIANGLE: [[f64; 3]; 3] = [[0.0, 1.0, 1.0], [1.0, 0.0, 1.0], [1.0, 1.0, 0.0]];

/// Every connected 3-vehicle topology with unit weights, as shipped in `examples/graphs`.
fn three_vehicle_topologies() -> Vec<(&'static str, Graph)> {
    let g = |adj: [[f64; 3]; 3], informed: [f64; 3]| Graph::new(adj.iter().map(|r| r.to_vec()).collect(), informed.to_vec()).unwrap();
    vec![
        ("path-end", g(PATH, [1.0, 0.0, 0.0])),
        ("path-middle", g(PATH, [0.0, 1.0, 0.0])),
        ("path-ends", g(PATH, [1.0, 0.0, 1.0])),
        ("path-end-middle", g(PATH, [1.0, 1.0, 0.0])),
        ("path-all", g(PATH, [1.0, 1.0, 1.0])),
        ("triangle-one", g(TRIANGLE, [1.0, 0.0, 0.0])),
        ("triangle-two", g(TRIANGLE, [1.0, 1.0, 0.0])),
        ("triangle-all", g(TRIANGLE, [1.0, 1.0, 1.0])),
    ]
}

/// Crossings of one all-informed mode `s² + (Kp + Kv s)(μ + e^{−sτ}) = 0` in closed form: at
/// `s = jω`, `z = ω²/c − μ` with `c = Kp + jKvω`, and `|z| = 1` reads
/// `q(y) = y² + (Kv²(μ² − 1) − 2Kpμ) y + Kp²(μ² − 1) = 0`, `y = ω²`. `|z|² − 1 = q/|c|²`, so the
/// root pair enters the right half-plane (|z| grows with ω) where `q'(y) > 0`.
fn mode_crossings(kp: f64, kv: f64, mu: f64) -> Vec<(f64, f64, CrossingDirection)> {
    let (b, c0) = (kv * kv * (mu * mu - 1.0) - 2.0 * kp * mu, kp * kp * (mu * mu - 1.0));
    let disc = b * b - 4.0 * c0;
    if disc < 0.0 {
        return vec![];
    }
    [(-b + disc.sqrt()) / 2.0, (-b - disc.sqrt()) / 2.0]
        .into_iter()
        .filter(|&y| y > 1e-12)
        .map(|y| {
            let omega = y.sqrt();
            let z = Complex64::new(y, 0.0) / Complex64::new(kp, kv * omega) - mu;
            let tau0 = (-z.arg()).rem_euclid(2.0 * PI) / omega;
            let dir = if 2.0 * y + b > 0.0 { CrossingDirection::Destabilizing } else { CrossingDirection::Stabilizing };
            (omega, tau0, dir)
        })
        .collect()
}

fn assert_reports_agree(what: &str, reduced: &DelayMarginReport, generic: &DelayMarginReport) {
    assert_eq!(reduced.stable_at_zero, generic.stable_at_zero, "{what}");
    match (reduced.margin, generic.margin) {
        (DelayMargin::Finite { tau: t1, omega: w1 }, DelayMargin::Finite { tau: t2, omega: w2 }) => {
            assert!((t1 - t2).abs() <= 1e-9 * t1, "{what}: tau {t1} vs {t2}");
            assert!((w1 - w2).abs() <= 1e-9 * w1, "{what}: omega {w1} vs {w2}");
        }
        (a, b) => assert_eq!(a, b, "{what}"),
    }
    assert_eq!(reduced.crossings.len(), generic.crossings.len(), "{what}: {:?} vs {:?}", reduced.crossings, generic.crossings);
    for (c1, c2) in reduced.crossings.iter().zip(&generic.crossings) {
        assert!((c1.omega - c2.omega).abs() <= 1e-9 * c1.omega, "{what}: {c1:?} vs {c2:?}");
        assert!((c1.tau0 - c2.tau0).abs() <= 1e-8 * c1.tau0.max(1.0), "{what}: {c1:?} vs {c2:?}");
        assert_eq!(c1.direction, c2.direction, "{what}");
    }
    assert_eq!(reduced.stability_windows.len(), generic.stability_windows.len(), "{what}");
}

#[test]
fn reduction_agrees_with_generic_2n_computation_on_3_vehicle_graphs() {
    for (name, graph) in three_vehicle_topologies() {
        for (kp, kv) in [(1.5, 3.0), (1.5, 4.0), (0.3, 0.4), (5.0, 0.5)] {
            let reduced = tracking_exact_margin(&graph, kp, kv).unwrap();
            let generic = exact_delay_margin(&tracking_delay_system(&graph, kp, kv).unwrap()).unwrap();
            assert_eq!(reduced.dim, 6);
            assert_reports_agree(&format!("{name} Kp={kp} Kv={kv}"), &reduced, &generic);
        }
    }
}

#[test]
fn all_informed_margin_is_the_min_over_scalar_modes() {
    let graphs = [
        ("path3", Graph::path(3, &[0, 1, 2]).unwrap()),
        ("triangle", Graph::complete(3, &[0, 1, 2]).unwrap()),
        ("path6", Graph::path(6, &[0, 1, 2, 3, 4, 5]).unwrap()),
        ("complete5", Graph::complete(5, &[0, 1, 2, 3, 4]).unwrap()),
    ];
    for (name, graph) in graphs {
        let spectrum = nalgebra::SymmetricEigen::new(graph.laplacian()).eigenvalues;
        for (kp, kv) in [(1.5, 3.0), (1.5, 4.0), (0.5, 0.2), (3.0, 1.0)] {
            let mut hand: Vec<(f64, f64, CrossingDirection)> =
                spectrum.iter().flat_map(|&mu| mode_crossings(kp, kv, mu.max(0.0))).collect();
            hand.sort_by(|a, b| a.0.total_cmp(&b.0));
            let first = hand.iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
            assert_eq!(first.2, CrossingDirection::Destabilizing);
            let report = tracking_exact_margin(&graph, kp, kv).unwrap();
            let DelayMargin::Finite { tau, omega } = report.margin else { panic!("{name}: {:?}", report.margin) };
            assert!((tau - first.1).abs() < 1e-10 * first.1, "{name} Kp={kp} Kv={kv}: {tau} vs {}", first.1);
            assert!((omega - first.0).abs() < 1e-10 * first.0);
            assert_eq!(report.crossings.len(), hand.len(), "{name} Kp={kp} Kv={kv}");
            for (c, h) in report.crossings.iter().zip(&hand) {
                assert!((c.omega - h.0).abs() < 1e-10 * h.0 && (c.tau0 - h.1).abs() < 1e-9 * h.1.max(1.0), "{c:?} vs {h:?}");
                assert_eq!(c.direction, h.2);
            }
            // The hand check (docs/derivations.md#hand-check-the-consensus-mode): the μ = 0 mode alone bounds the margin.
            let omega0 = ((kv.powi(2) + (kv.powi(4) + 4.0 * kp * kp).sqrt()) / 2.0).sqrt();
            let tau0 = (kv * omega0 / kp).atan() / omega0;
            assert!(tau <= tau0 * (1.0 + 1e-12), "{name}: {tau} > {tau0}");
        }
    }
}

/// Every vehicle informed with the same weight b (B = bI): the reduction then uses the per-mode
/// closed form of its crossing values. Checked against the generic 2n computation (no
/// reduction) on a small weighted graph, and on a larger path against this file's own closed
/// form per mode: `s² + c(λ + b e^{−sτ})` is the unit-pinning mode of gains (b Kp, b Kv) at
/// μ = λ/b.
#[test]
fn uniform_pinning_agrees_with_the_generic_route_and_the_modes() {
    let n = 8;
    let adj: Vec<Vec<f64>> = (0..n)
        .map(|i: usize| {
            (0..n)
                .map(
                    |j: usize| {
                        if i != j && (i.abs_diff(j) == 1 || (i + j).is_multiple_of(5)) {
                            0.5 + ((i * j) % 3) as f64 * 0.4
                        } else {
                            0.0
                        }
                    },
                )
                .collect()
        })
        .collect();
    let weighted = Graph::new(adj, vec![0.6; n]).unwrap();
    for (kp, kv) in [(1.5, 3.0), (0.5, 0.2)] {
        let reduced = tracking_exact_margin(&weighted, kp, kv).unwrap();
        let generic = exact_delay_margin(&tracking_delay_system(&weighted, kp, kv).unwrap()).unwrap();
        assert_reports_agree(&format!("weighted8 b=0.6 Kp={kp} Kv={kv}"), &reduced, &generic);
    }
    let n = 20;
    let b = 2.0;
    let adj: Vec<Vec<f64>> = (0..n).map(|i: usize| (0..n).map(|j: usize| if i.abs_diff(j) == 1 { 1.0 } else { 0.0 }).collect()).collect();
    let path = Graph::new(adj, vec![b; n]).unwrap();
    let spectrum = nalgebra::SymmetricEigen::new(path.laplacian()).eigenvalues;
    for (kp, kv) in [(1.5, 3.0), (0.5, 0.2)] {
        let mut hand: Vec<(f64, f64, CrossingDirection)> =
            spectrum.iter().flat_map(|&l| mode_crossings(b * kp, b * kv, l.max(0.0) / b)).collect();
        hand.sort_by(|a, b| a.0.total_cmp(&b.0));
        let report = tracking_exact_margin(&path, kp, kv).unwrap();
        assert_eq!(report.crossings.len(), hand.len(), "path20 b=2 Kp={kp} Kv={kv}");
        for (c, h) in report.crossings.iter().zip(&hand) {
            assert!((c.omega - h.0).abs() < 1e-10 * h.0 && (c.tau0 - h.1).abs() < 1e-9 * h.1.max(1.0), "{c:?} vs {h:?}");
            assert_eq!(c.direction, h.2);
        }
        let first = hand.iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
        assert_eq!(report.max_tau(), Some(report.crossings.iter().map(|c| c.tau0).fold(f64::INFINITY, f64::min)));
        assert!((report.max_tau().unwrap() - first.1).abs() < 1e-9 * first.1);
    }
}

/// Regression: the generic 2n route on a 20-vehicle path, every vehicle informed at b = 2
/// (Kp = 1.5, Kv = 3), reported 26 false crossings at ω ≈ 0.0831 (|μ| − 1 = 2.2e−3): below that
/// ω the sweep switched from standard eigenvalues to faer's QZ, which silently returned garbage
/// (∞ moduli), and the sign change of r_k − 1 across the jump was refined as a root. Checked
/// here against routes that share nothing with the sweep: the crossings in closed form per mode
/// (λ_k = 2 − 2cos(kπ/n) for the path), the characteristic matrix's smallest singular value at
/// each reported crossing (nalgebra SVD), and the spectral discretization of the generator.
#[test]
fn generic_route_has_no_false_crossings_on_a_20_vehicle_all_informed_path() {
    let (n, b, kp, kv) = (20usize, 2.0, 1.5, 3.0);
    let adj: Vec<Vec<f64>> = (0..n).map(|i: usize| (0..n).map(|j: usize| if i.abs_diff(j) == 1 { 1.0 } else { 0.0 }).collect()).collect();
    let graph = Graph::new(adj, vec![b; n]).unwrap();
    let sys = tracking_delay_system(&graph, kp, kv).unwrap();
    let report = exact_delay_margin(&sys).unwrap();
    assert_eq!(report.sweep.rejected_brackets, 0, "{:?}", report.sweep);

    // Closed form per mode s² + c(λ + b e^{−sτ}).
    let mut hand: Vec<(f64, f64, CrossingDirection)> =
        (0..n).map(|k| 2.0 - 2.0 * (PI * k as f64 / n as f64).cos()).flat_map(|l| mode_crossings(b * kp, b * kv, l.max(0.0) / b)).collect();
    hand.sort_by(|a, b| a.0.total_cmp(&b.0));
    assert_eq!(report.crossings.len(), hand.len(), "{:#?}", report.crossings);
    for (c, h) in report.crossings.iter().zip(&hand) {
        assert!((c.omega - h.0).abs() < 1e-9 * h.0 && (c.tau0 - h.1).abs() < 1e-8 * h.1.max(1.0), "{c:?} vs {h:?}");
        assert_eq!(c.direction, h.2);
    }

    // Each reported crossing is a root: det(jωI − A − A_d e^{−jωτ0}) = 0, to rounding.
    let scale = sys.a.singular_values().max() + sys.ad.singular_values().max();
    for c in &report.crossings {
        let z = Complex64::from_polar(1.0, -c.omega * c.tau0);
        let m = nalgebra::DMatrix::from_fn(2 * n, 2 * n, |i, j| {
            let diag = if i == j { Complex64::new(0.0, c.omega) } else { Complex64::new(0.0, 0.0) };
            diag - sys.a[(i, j)] - z * sys.ad[(i, j)]
        });
        let sigma = m.singular_values().min() / (c.omega + scale);
        assert!(sigma < 1e-12, "crossing {c:?}: relative sigma_min {sigma:e}");
        assert!(c.matrix_residual <= 1e-12, "{c:?}");
    }

    // Spectral route: a root on the axis at the first crossing (the margin), stability windows
    // (here [0, margin)) against the spectral abscissa at sample delays.
    let (tau, omega) = (report.max_tau().unwrap(), report.crossing_omega().unwrap());
    assert_eq!(report.stability_windows.len(), 1);
    let nodes = 36;
    let roots = rightmost_roots(&sys, tau, nodes).unwrap();
    assert!(roots.iter().any(|r| r.re.abs() < 1e-8 && (r.im.abs() - omega).abs() < 1e-8), "{:?}", &roots[..2]);
    for t in [0.5 * tau, 0.97 * tau, 1.03 * tau, 2.0 * tau] {
        let stable = spectral_abscissa(&sys, t, nodes).unwrap() < 0.0;
        assert_eq!(report.is_stable_at(t), Some(stable), "tau = {t}");
    }
}

/// The same failure hit every tracking loop with n ≥ 20 tried (2n ≥ 40; n ≤ 15 was fine), with
/// any informed set: the generic route must agree with the n×n reduction there too.
#[test]
fn generic_route_agrees_with_the_reduction_on_larger_loops() {
    let n = 25;
    let adj: Vec<Vec<f64>> = (0..n)
        .map(|i: usize| (0..n).map(|j: usize| if i.abs_diff(j) == 1 || (i != j && i.abs_diff(j) == 7) { 1.0 } else { 0.0 }).collect())
        .collect();
    for informed in [(0..n).map(|i| if i % 3 == 0 { 1.0 } else { 0.0 }).collect::<Vec<f64>>(), vec![1.0; n]] {
        let graph = Graph::new(adj.clone(), informed).unwrap();
        let (kp, kv) = (1.5, 3.0);
        let reduced = tracking_exact_margin(&graph, kp, kv).unwrap();
        let generic = exact_delay_margin(&tracking_delay_system(&graph, kp, kv).unwrap()).unwrap();
        assert_eq!(generic.sweep.rejected_brackets, 0, "{:?}", generic.sweep);
        assert_reports_agree(&format!("n = 25, informed {:?}", graph.informed().as_slice()), &reduced, &generic);
    }
}

#[test]
fn paper_gains_on_every_3_vehicle_topology_spectral_check() {
    for (kp, kv) in [(1.5, 3.0), (1.5, 4.0)] {
        for (name, graph) in three_vehicle_topologies() {
            let report = tracking_exact_margin(&graph, kp, kv).unwrap();
            assert!(report.stable_at_zero);
            let (tau, omega) = (report.max_tau().unwrap(), report.crossing_omega().unwrap());
            let sys = tracking_delay_system(&graph, kp, kv).unwrap();
            let nodes = 40;
            assert!(spectral_abscissa(&sys, 0.97 * tau, nodes).unwrap() < 0.0, "{name}");
            assert!(spectral_abscissa(&sys, 1.03 * tau, nodes).unwrap() > 0.0, "{name}");
            let roots = rightmost_roots(&sys, tau, nodes).unwrap();
            assert!(roots.iter().any(|r| r.re.abs() < 1e-9 && (r.im.abs() - omega).abs() < 1e-9), "{name}: {:?}", &roots[..2]);
            let windows: Vec<String> = report
                .stability_windows
                .iter()
                .map(|w| format!("[{:.6}, {})", w.start, w.end.map_or("inf".into(), |e| format!("{e:.6}"))))
                .collect();
            eprintln!("Kp={kp} Kv={kv} {name:16} exact margin {tau:.9} at omega {omega:.9}; windows {}", windows.join(" "));
        }
    }
}

#[test]
fn invalid_gains_are_errors() {
    let graph = Graph::path(3, &[0]).unwrap();
    for (kp, kv, name) in [(0.0, 1.0, "Kp"), (1.0, -1.0, "Kv"), (f64::NAN, 1.0, "Kp"), (1.0, f64::INFINITY, "Kv")] {
        let e = tracking_exact_margin(&graph, kp, kv).unwrap_err();
        assert!(matches!(e, DelayError::InvalidGain { name: n, .. } if n == name), "{e}");
        assert!(tracking_delay_system(&graph, kp, kv).is_err());
    }
}

/// A random connected graph: a random spanning tree plus random extra edges, random weights, and
/// a nonempty random informed set.
fn random_graph() -> impl Strategy<Value = Graph> {
    common::connected_graph(GraphLaw {
        vehicles: 2..=5,
        weights: 0.2..2.0,
        extra_edge: 0.3,
        informed: 0.5,
        pinning: Pinning::Uniform(0.3..2.0),
        ensure_informed: EnsureInformed::FirstIfNone,
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, ..common::proptest_config() })]

    #[test]
    fn reduction_agrees_with_generic_on_random_graphs(graph in random_graph(), kp in 0.2f64..5.0, kv in 0.2f64..5.0) {
        let reduced = tracking_exact_margin(&graph, kp, kv).unwrap();
        let generic = exact_delay_margin(&tracking_delay_system(&graph, kp, kv).unwrap()).unwrap();
        prop_assert!(reduced.stable_at_zero);
        assert_reports_agree(&format!("{:?} Kp={kp} Kv={kv}", serde_json::to_string(&graph).unwrap()), &reduced, &generic);
    }
}

/// A position gain far below the velocity gain leaves a slow real mode `s ≈ −Kp/Kv` per
/// eigenvalue of H: stable at τ = 0 however small (both coefficients of `s² + Kv λ s + Kp λ` are
/// positive). The textbook quadratic formula cancels it to 0 and the loop was reported
/// "UNSTABLE at tau = 0" for Kp ≤ 1e-12. Second route: the series of the small root,
/// `s = −(Kp/Kv)(1 + Kp/(Kv² λ) + …)`, at the two ends of spec(H).
#[test]
fn a_tiny_position_gain_is_stable_at_zero_with_the_slow_mode_resolved() {
    let g = Graph::new(PATH.iter().map(|r| r.to_vec()).collect(), vec![1.0, 0.0, 1.0]).unwrap();
    for kp in [1e-12, 1e-100, 1e-300] {
        let kv = 1.0;
        let report = tracking_exact_margin(&g, kp, kv).unwrap();
        assert!(report.stable_at_zero && !report.marginal_at_zero, "kp = {kp:e}");
        let slow = -kp / kv;
        let rel = (report.abscissa_at_zero - slow).abs() / slow.abs();
        assert!(rel < 1e-9, "kp = {kp:e}: abscissa {:e} against {slow:e}", report.abscissa_at_zero);
        assert!(matches!(report.margin, DelayMargin::Finite { .. }), "kp = {kp:e}: {:?}", report.margin);
    }
}

/// A validated graph makes H = L + B positive definite exactly, but at extreme weights its
/// computed λ_min is rounding noise (for b = 1e-12 it comes out as −1.5e-10 against
/// λ_max ≈ 3e6), and stability at τ = 0 was decided by its sign: this loop was reported not
/// stable at zero. It is decided by the structure now (connected, an informed vehicle:
/// xᵀHx = ½Σ a_ij (x_i − x_j)² + Σ b_i x_i² > 0 for x ≠ 0, so each mode s² + Kv λ s + Kp λ has
/// positive Routh–Hurwitz coefficients).
#[test]
fn extreme_weights_do_not_turn_rounding_of_lambda_min_into_a_marginal_verdict() {
    for b in [1e-12, 1e-15, 1e-18] {
        let g = Graph::new(vec![vec![0.0, 1e6, 0.0], vec![1e6, 0.0, 1e6], vec![0.0, 1e6, 0.0]], vec![b, 0.0, 0.0]).unwrap();
        let (lo, hi) = g.h_eigen_range();
        assert!(lo.abs() < 1e-6 * hi, "b = {b:e}: the computed lambda_min {lo:e} is not at the noise level of {hi:e}");
        // Either refused (λ_min(H)/λ_max(H) below what resolves the slow mode: no margin
        // claimed) or decided stable at zero, never marginal.
        let report = match tracking_exact_margin(&g, 1.0, 2.0) {
            Err(DelayError::PinningUnresolved { ratio, .. }) => {
                assert!(ratio < 1e-10, "b = {b:e}: refused at ratio {ratio:e}");
                continue;
            }
            other => other.unwrap(),
        };
        assert!(report.stable_at_zero && !report.marginal_at_zero, "b = {b:e}: lambda_min computed as {lo:e}");
        assert!(report.abscissa_at_zero <= 0.0, "b = {b:e}: a positive abscissa {:e} beside 'stable'", report.abscissa_at_zero);
    }
}

/// The second route to "H = L + B is positive definite", with no arithmetic on the weights:
/// xᵀHx = ½Σ a_ij (x_i − x_j)² + Σ b_i x_i² vanishes exactly when x is constant on each
/// connected component (edges a_ij > 0) and zero on every informed vehicle (b_i > 0), so H is
/// positive definite iff every component has an informed vehicle.
fn h_is_positive_definite_by_structure(adjacency: &[Vec<f64>], informed: &[f64]) -> bool {
    let n = adjacency.len();
    let mut component = vec![usize::MAX; n];
    for start in 0..n {
        if component[start] != usize::MAX {
            continue;
        }
        let mut stack = vec![start];
        component[start] = start;
        while let Some(i) = stack.pop() {
            for j in 0..n {
                if adjacency[i][j] > 0.0 && component[j] == usize::MAX {
                    component[j] = start;
                    stack.push(j);
                }
            }
        }
    }
    (0..n).filter(|&c| component[c] == c).all(|c| (0..n).any(|i| component[i] == c && informed[i] > 0.0))
}

/// Weights 300 decades apart (the largest accepted weight is 1e6): λ_min(H) is far below the
/// rounding of λ_max, so its computed value is noise of either sign. The verdict at τ = 0 agrees
/// with the structural route on every one, through the exact margin and `performance`, and the
/// abscissa is never reported positive beside "stable". (Only the verdict at 0 is tested: a
/// uniformly tiny graph, or a subnormal b, makes the sweep itself fail with a typed error, and
/// the margin's crossings at frequencies of order √(Kp b) are not all found for such b.)
#[test]
fn stability_at_zero_at_weights_300_decades_apart_is_decided_by_the_structure() {
    let path = |w01: f64, w12: f64| vec![vec![0.0, w01, 0.0], vec![w01, 0.0, w12], vec![0.0, w12, 0.0]];
    let cases = vec![
        ("heavy path, one informed at 1e-300", path(1e6, 1e6), vec![1e-300, 0.0, 0.0]),
        ("heavy path, informed at 1e-300 in the middle", path(1e6, 1e6), vec![0.0, 1e-300, 0.0]),
        ("a vehicle hanging by an edge of 1e-300", path(1e6, 1e-300), vec![1e6, 0.0, 0.0]),
        ("informed through an edge of 1e-300", path(1e-300, 1e6), vec![1e6, 0.0, 0.0]),
        ("edges of 1e-300, all informed at 1e6", path(1e-300, 1e-300), vec![1e6, 1e6, 1e6]),
        ("unequal pinning 1e6 and 1e-300", path(1e6, 1e6), vec![1e6, 0.0, 1e-300]),
    ];
    for (what, adjacency, informed) in cases {
        assert!(h_is_positive_definite_by_structure(&adjacency, &informed), "{what}");
        let g = Graph::new(adjacency, informed).unwrap();
        // Gains within what the graph admits (its largest entries times the gains stay <= 1e6).
        let s = (g.max_gain() / 3.0).min(1.0);
        for (kp, kv) in [(s, 2.0 * s), (1e-6 * s, 3.0 * s), (3.0 * s, 1e-3 * s)] {
            // Below a conditioning of 1e-10 the slow mode's crossings are not resolved: refused
            // (typed) rather than a margin claimed; otherwise decided stable at zero.
            let report = match tracking_exact_margin(&g, kp, kv) {
                Err(DelayError::PinningUnresolved { .. }) => continue,
                other => other.unwrap_or_else(|e| panic!("{what}, Kp = {kp}, Kv = {kv}: {e}")),
            };
            assert!(report.stable_at_zero && !report.marginal_at_zero, "{what}, Kp = {kp}, Kv = {kv}: {:?}", g.h_eigen_range());
            assert_eq!(report.unstable_roots_at_zero, 0, "{what}");
            assert!(report.abscissa_at_zero <= 0.0, "{what}: abscissa {:e} beside 'stable'", report.abscissa_at_zero);
            assert_eq!(report.is_stable_at(0.0), Some(true), "{what}, Kp = {kp}, Kv = {kv}");
        }
        // `performance` at τ = 0 never says "not stable" here. Where its spectral route cannot
        // resolve the near-double root at 0 (a Jordan-like pair moves by √(ε‖A‖) ≈ 1e-5 in
        // floating point), it refuses with a typed error rather than claim a rate.
        let request = uuvlmi::app::performance::PerformanceRequest::new(g.clone(), uuvlmi::Gains::pd(s, 2.0 * s), 0.0, 1.0, None).unwrap();
        match uuvlmi::app::performance::performance(&request) {
            Ok(outcome) => assert!(outcome.stable, "{what}: performance at tau = 0 says not stable ({:?})", outcome.notes),
            Err(e) => assert!(e.to_string().contains("did not converge") || e.to_string().contains("no margin is claimed"), "{what}: {e}"),
        }
    }
    // The structural route refuses what it should: an uninformed component, an isolated vehicle.
    assert!(!h_is_positive_definite_by_structure(&path(1.0, 0.0), &[1.0, 0.0, 0.0]));
    assert!(!h_is_positive_definite_by_structure(&path(1e-300, 0.0), &[0.0, 0.0, 1e6]));
    assert!(h_is_positive_definite_by_structure(&path(1e-300, 0.0), &[5e-324, 0.0, 1e6]));
}

/// A weakly pinned path (one informed weight b on a unit path, Kp = 1, Kv = 2): the margin tends
/// to 2 s as b → 0 (the slow mode s ≈ ±j√(b/3) crosses near that frequency). Where the analysis
/// answers it finds that crossing — the second route is the limit and the b = 1e-3 value, and the
/// crossing frequency against √(Kp λ_min(H)) — and where it cannot resolve it, it refuses: it
/// used to print "stable for every delay" for b ≤ 1e-10 (the sweep stopped at 1e-6 ω_max), and
/// with the sweep lowered the phase of the crossing loses digits as ε·cond(H) (1.99997 s at
/// b = 1e-11, 1.797 s at 1e-15).
#[test]
fn a_weakly_pinned_fleet_keeps_its_slow_crossing_or_is_refused() {
    let path = vec![vec![0.0, 1.0, 0.0], vec![1.0, 0.0, 1.0], vec![0.0, 1.0, 0.0]];
    let reference = tracking_exact_margin(&Graph::new(path.clone(), vec![1e-3, 0.0, 0.0]).unwrap(), 1.0, 2.0).unwrap();
    let tau_ref = reference.max_tau().unwrap();
    assert!((tau_ref - 2.0).abs() < 1e-3, "{tau_ref}");
    for b in [1e-6, 1e-8, 1e-9] {
        let g = Graph::new(path.clone(), vec![b, 0.0, 0.0]).unwrap();
        let r = tracking_exact_margin(&g, 1.0, 2.0).unwrap();
        let tau = r.max_tau().unwrap_or_else(|| panic!("b = {b:e}: no finite margin ({:?})", r.margin));
        // The margin moves towards 2 as b shrinks (2.00022 at 1e-3): within 1e-6 of it here.
        assert!((tau - 2.0).abs() < 1e-6, "b = {b:e}: {tau}");
        let omega = r.crossing_omega().unwrap();
        let slow = (g.h_eigen_range().0).sqrt();
        assert!(omega > 0.5 * slow && omega < 2.0 * slow, "b = {b:e}: crossing at {omega:e}, slow mode {slow:e}");
    }
    for b in [1e-10, 1e-11, 1e-12, 1e-15, 1e-20, 1e-300] {
        let g = Graph::new(path.clone(), vec![b, 0.0, 0.0]).unwrap();
        let e = tracking_exact_margin(&g, 1.0, 2.0).unwrap_err();
        assert!(matches!(e, DelayError::PinningUnresolved { .. }), "b = {b:e}: {e}");
        assert!(e.to_string().contains("no margin is claimed"), "{e}");
    }
}

/// Gains whose loop has entries above what the analysis accepts are refused naming the gain
/// and the largest one the graph admits (1e6 over the graph's largest entry of L and B).
#[test]
fn a_gain_too_large_for_the_graph_names_itself() {
    let g = Graph::new(PATH.iter().map(|r| r.to_vec()).collect(), vec![1.0, 0.0, 1.0]).unwrap();
    assert_eq!(g.gain_scale(), 2.0);
    assert_eq!(g.max_gain(), 5e5);
    assert!(tracking_delay_system(&g, 5e5, 5e5).is_ok());
    let e = tracking_delay_system(&g, 1.0, 5.000001e5).unwrap_err();
    assert!(matches!(e, DelayError::GainTooLarge { name: "Kv", .. }), "{e}");
    assert!(e.to_string().contains("use Kv <= 500000"), "{e}");
}
