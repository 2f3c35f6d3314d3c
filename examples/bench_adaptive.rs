//! Timing and values of the adaptive-loop certificate (docs/adaptive.md):
//! `cargo run --release --example bench_adaptive [graph.json]`: the robust stability check per
//! order, the verified bound against the decay rate α, and the whole search per order.
use std::time::Instant;

use uuvlmi::{best_bound, bound_at_alpha, check_stability, AugmentedAxis, BasisBox, InputBounds, UpdateLaw};

fn main() {
    let path = std::env::args().nth(1).unwrap_or_else(|| "examples/graphs/path-end.json".into());
    let graph = uuvlmi::Graph::from_path(&path).expect("graph");
    let (kp, kv) = (1.5, 3.0);
    let law = UpdateLaw { r: 0.1, rho1: 6.0, rho2: 2.0, p12: 1.0 / (2.0 * kp), p22: (1.0 + kp) / (2.0 * kp * kv) };
    let basis = BasisBox { lower: vec![-1.0; 2], upper: vec![1.0; 2] };
    let solver = lmi::SolverSettings::default();
    let axis = AugmentedAxis::new(&graph, kp, kv, &law, 0.1, 2);
    for order in 0..3 {
        let t0 = Instant::now();
        let s = check_stability(&axis, &basis, order, &solver).expect("solve");
        println!("stability order {order}: {} (worst margin {:.3e}) {:.3} s", s.certified, s.worst_margin, t0.elapsed().as_secs_f64());
    }
    // Example 2's x axis (docs/adaptive.md).
    let inputs = InputBounds::nominal(0.6, 0.16);
    for &alpha in &[0.05, 0.1, 0.15, 0.2, 0.26, 0.35, 0.5, 0.8] {
        let t0 = Instant::now();
        let b = bound_at_alpha(&axis, &basis, inputs, 1, alpha, &solver).expect("bound");
        let worst = b.as_ref().map(|b| b.position.iter().copied().fold(0.0, f64::max));
        println!("order 1 alpha {alpha}: bound {worst:?} m {:.3} s", t0.elapsed().as_secs_f64());
    }
    for order in 0..3 {
        let t0 = Instant::now();
        let b = best_bound(&axis, &basis, inputs, order, None, &solver).expect("bound");
        let worst = b.as_ref().map(|b| (b.alpha, b.position.iter().copied().fold(0.0, f64::max)));
        println!("best bound order {order}: (alpha, m) {worst:?} {:.3} s", t0.elapsed().as_secs_f64());
    }
}
