//! The modal route of the exact performance analysis (the Schur complement onto the informed
//! vehicles, docs/performance.md#the-modal-route-large-fleets) against second routes: the dense
//! route on random graphs of 3 to 40 vehicles, and at n = 200 a star, whose characteristic
//! matrix splits exactly into a 2×2 block (the hub and the leaves' mean, analysed as a generic
//! 4-state delay system by the dense generic route) and n − 2 decoupled leaf modes
//! `s² + Kv s + Kp` (closed form).

use nalgebra::DMatrix;
use proptest::prop_assert;
use uuvlmi::{decay_rate, l2_gain, tracking_decay_rate, tracking_decay_rate_by, tracking_exact_margin, tracking_l2_gain};
use uuvlmi::{DelayError, DelayMargin, DelaySystem, Graph, PerformanceRoute, MAX_MODAL_GENERATOR};

/// Relative agreement asked of the two routes. Both refine the same candidates by Newton on
/// `det T` to steps of 1e-15 relative and confirm them on T, so the rates agree to rounding
/// (~1e-14 measured); both sweeps refine every local maximum by golden section to 1e-10 in ω,
/// where the peak is flat to second order, and evaluate `σ_max` to rounding (dense SVD) or to
/// `r/(2ρ) ≤ 5e-10` relative (the modal route's proved Lanczos bracket; ~1e-13 measured). 1e-9
/// is that bracket with a factor 2 of room.
const AGREEMENT: f64 = 1e-9;

fn random_graph() -> impl proptest::strategy::Strategy<Value = Graph> {
    crate::common::connected_graph(crate::common::GraphLaw {
        vehicles: 3..=40,
        weights: 0.5..1.5,
        extra_edge: 0.1,
        informed: 0.25,
        pinning: crate::common::Pinning::Uniform(0.5..1.5),
        ensure_informed: crate::common::EnsureInformed::RandomAlways,
    })
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 12, ..crate::common::proptest_config() })]

    /// Random connected graphs (3–40 vehicles, unequal informed weights), gains and a delay
    /// inside the stability region: the modal route's decay rate and L2 gain are the dense ones.
    #[test]
    fn the_modal_route_agrees_with_the_dense_one(
        g in random_graph(),
        kp in 0.3f64..3.0,
        kv in 0.5f64..4.0,
        fraction in 0.2f64..0.8,
        beta in 0.0f64..1.0,
    ) {
        let tau = match tracking_exact_margin(&g, kp, kv).unwrap().margin {
            DelayMargin::Finite { tau, .. } => fraction * tau,
            _ => fraction,
        };
        let Ok(dense) = tracking_decay_rate_by(&g, kp, kv, tau, PerformanceRoute::Dense) else { return Ok(()) };
        let modal = tracking_decay_rate_by(&g, kp, kv, tau, PerformanceRoute::Modal).unwrap();
        prop_assert!(modal.route == PerformanceRoute::Modal && dense.route == PerformanceRoute::Dense);
        let tolerance = (AGREEMENT * dense.exact.abs()).max(dense.resolution);
        prop_assert!((modal.exact - dense.exact).abs() <= tolerance, "decay rate: modal {} dense {}", modal.exact, dense.exact);
        let (a, b) = (tracking_l2_gain(&g, kp, kv, tau, beta, &dense).unwrap(), tracking_l2_gain(&g, kp, kv, tau, beta, &modal).unwrap());
        match (a.exact, b.exact) {
            (Some(x), Some(y)) => prop_assert!((x - y).abs() <= AGREEMENT * x, "L2 gain (beta {beta}): dense {x} modal {y}"),
            (x, y) => prop_assert!(x == y, "L2 gain: dense {x:?} modal {y:?}"),
        }
    }
}

/// A star of `n` vehicles: the hub (vehicle 0) informed with weight `b`, every leaf linked to it.
fn star(n: usize, b: f64) -> Graph {
    let adjacency = (0..n).map(|i| (0..n).map(|j| if i != j && (i == 0 || j == 0) { 1.0 } else { 0.0 }).collect()).collect();
    Graph::new(adjacency, (0..n).map(|i| if i == 0 { b } else { 0.0 }).collect()).unwrap()
}

/// The star's 2×2 block on the orthonormal pair (hub, leaves' mean) as a 4-state delay system
/// `x = [e; ė]`, `ẍ = −(Kp + Kv d/dt)(L₂ e + B₂ e(t − τ))`, input w on the accelerations and
/// output the positions (the L2 gain's `z = E_p` at β = 0).
fn star_block(n: usize, b: f64, kp: f64, kv: f64) -> DelaySystem {
    let r = ((n - 1) as f64).sqrt();
    let l2 = [[(n - 1) as f64, -r], [-r, 1.0]];
    let b2 = [[b, 0.0], [0.0, 0.0]];
    let a = DMatrix::from_fn(4, 4, |i, j| match (i < 2, j < 2) {
        (true, false) => f64::from(u8::from(j - 2 == i)),
        (false, true) => -kp * l2[i - 2][j],
        (false, false) => -kv * l2[i - 2][j - 2],
        _ => 0.0,
    });
    let ad = DMatrix::from_fn(4, 4, |i, j| match (i < 2, j < 2) {
        (false, true) => -kp * b2[i - 2][j],
        (false, false) => -kv * b2[i - 2][j - 2],
        _ => 0.0,
    });
    let b_w = DMatrix::from_fn(4, 2, |i, j| f64::from(u8::from(i == j + 2)));
    let c = DMatrix::from_fn(2, 4, |i, j| f64::from(u8::from(i == j)));
    DelaySystem::new(a, ad).unwrap().with_io(b_w, c, None).unwrap()
}

/// n = 200 (the modal route): the star's decay rate and L2 gain (β = 0) are the larger of its
/// two parts': the leaf modes `s² + Kv s + Kp` (rate Kv/2 when underdamped; gain
/// `1/(Kv √(Kp − Kv²/4))` at `ω² = Kp − Kv²/2` when `Kv² < 2Kp`) and the 2×2 block by the generic
/// dense analysis (`T = Q diag(T₂, (s² + c) I) Qᵀ` with Q orthogonal, so the roots are the union
/// and `σ_max G` the larger of the blocks').
#[test]
fn a_200_vehicle_star_matches_its_two_block_reduction() {
    let (n, b, kp, kv, tau) = (200, 0.8, 1.5, 1.0, 0.05);
    let g = star(n, b);
    let decay = tracking_decay_rate(&g, kp, kv, tau).unwrap();
    assert_eq!(decay.route, PerformanceRoute::Modal);
    let block = star_block(n, b, kp, kv);
    let block_decay = decay_rate(&block, tau).unwrap();
    assert!(kv * kv < 4.0 * kp, "underdamped leaves");
    let expected_rate = block_decay.exact.min(kv / 2.0);
    assert!(expected_rate > 0.0, "stable at tau: {expected_rate}");
    assert!((decay.exact - expected_rate).abs() <= AGREEMENT * expected_rate, "modal {} vs reduction {expected_rate}", decay.exact);

    let gain = tracking_l2_gain(&g, kp, kv, tau, 0.0, &decay).unwrap().exact.unwrap();
    let block_gain = l2_gain(&block, tau, &block_decay).unwrap().unwrap().exact.unwrap();
    let leaf_gain = 1.0 / (kv * (kp - kv * kv / 4.0).sqrt());
    let expected_gain = block_gain.max(leaf_gain);
    assert!(
        (gain - expected_gain).abs() <= AGREEMENT * expected_gain,
        "modal {gain} vs reduction {expected_gain} (block {block_gain}, leaves {leaf_gain})"
    );
}

/// Above [`MAX_MODAL_GENERATOR`] the modal route is refused before any decomposition, and the
/// refusal names the sizes, the limit and the method that scales; `performance` says the same.
#[test]
fn a_generator_beyond_the_modal_limit_is_refused_with_its_cost() {
    // 150 vehicles on a path, every other one informed with unequal weights: m = 75, and the
    // finer generator is 300 + 1.5 N 75 > 2400 rows for any N ≥ 24.
    let n = 150;
    let adjacency = (0..n).map(|i: usize| (0..n).map(|j: usize| if i.abs_diff(j) == 1 { 1.0 } else { 0.0 }).collect()).collect();
    let g = Graph::new(adjacency, (0..n).map(|i| if i % 2 == 0 { 1.0 + 0.01 * i as f64 } else { 0.0 }).collect()).unwrap();
    let err = tracking_decay_rate(&g, 1.5, 3.0, 0.1).unwrap_err();
    assert!(matches!(err, DelayError::ModalGeneratorTooLarge { n: 150, informed: 75, limit: MAX_MODAL_GENERATOR, .. }), "{err:?}");
    let text = err.to_string();
    for part in [&format!("above the limit {MAX_MODAL_GENERATOR}") as &str, "75 informed", "measured", "margin --methods exact"] {
        assert!(text.contains(part), "{text}");
    }
    let request = uuvlmi::app::performance::PerformanceRequest::new(g, uuvlmi::Gains::pd(1.5, 3.0), 0.1, 0.0, Some(1)).unwrap();
    let app = uuvlmi::app::performance::performance(&request).unwrap_err().to_string();
    assert!(app.contains(&format!("above the limit {MAX_MODAL_GENERATOR}")), "{app}");
    // The dense route keeps its own limit.
    let err = tracking_decay_rate_by(&star(41, 1.0), 1.5, 3.0, 0.1, PerformanceRoute::Dense).unwrap_err();
    assert!(matches!(err, DelayError::TooManyVehicles { n: 41, limit: 40 }), "{err:?}");
}
