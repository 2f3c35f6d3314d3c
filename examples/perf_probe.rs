use std::time::Instant;
use uuvlmi::{tracking_decay_rate_by, tracking_l2_gain, Graph, PerformanceRoute, SplitMix64};
fn fleet(n: usize) -> Graph {
    let mut rng = SplitMix64::new(2026 ^ n as u64);
    let side = 100.0 * (n as f64).sqrt();
    let at: Vec<(f64, f64)> = (0..n).map(|_| (rng.uniform(0.0, side), rng.uniform(0.0, side))).collect();
    let informed: Vec<f64> = (0..n).map(|i| if i % 10 == 0 { rng.uniform(0.5, 1.5) } else { 0.0 }).collect();
    let mut range = 150.0;
    loop {
        let adjacency: Vec<Vec<f64>> = (0..n)
            .map(|i| (0..n).map(|j| if i != j && (at[i].0 - at[j].0).hypot(at[i].1 - at[j].1) <= range { 1.0 } else { 0.0 }).collect())
            .collect();
        if let Ok(g) = Graph::new(adjacency, informed.clone()) { return g; }
        range *= 1.1;
    }
}
fn main() {
    let n: usize = std::env::args().nth(1).unwrap().parse().unwrap();
    let route = if std::env::args().nth(2).as_deref() == Some("dense") { PerformanceRoute::Dense } else { PerformanceRoute::Modal };
    let beta: f64 = std::env::args().nth(3).map_or(0.0, |b| b.parse().unwrap());
    let g = fleet(n);
    let t = Instant::now();
    let d = tracking_decay_rate_by(&g, 1.5, 3.0, 0.1, route).unwrap();
    println!("decay {:.15} nodes {:?} roots {:?} in {:.3}s", d.exact, d.nodes, d.rightmost_roots.first(), t.elapsed().as_secs_f64());
    let t = Instant::now();
    let l = tracking_l2_gain(&g, 1.5, 3.0, 0.1, beta, &d).unwrap();
    println!("l2 {:.15} peak {:?} evals {} in {:.3}s", l.exact.unwrap(), l.peak_omega, l.evaluations, t.elapsed().as_secs_f64());
}
