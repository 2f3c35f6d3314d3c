//! Exact performance: the decay rate and L2 gain of the nominal tracking loop on a path of `n`
//! vehicles (one end informed, paper gains Kp = 1.5, Kv = 3, τ = 0.1), and of the generic
//! systems of docs/performance.md ("Generic delay systems and TDS-CONTROL"): the exact values
//! alone and the whole `delay-system --performance` job with its order-2 certificates.
//!
//! Run: `cargo run --release --example bench_performance [-- n [runs]]` (default n = 20, 7 runs).

use std::time::Instant;

use nalgebra::DMatrix;
use uuvlmi::{
    app::system_performance::{system_performance, SystemPerformanceRequest},
    decay_rate, l2_gain, tracking_decay_rate, tracking_l2_gain, DelaySystem, Graph,
};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn time<T>(runs: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..runs {
        let t = Instant::now();
        last = Some(f());
        times.push(t.elapsed().as_secs_f64());
    }
    (median(times), last.expect("runs >= 1"))
}

fn m(rows: &[&[f64]]) -> DMatrix<f64> {
    DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(20);
    let runs: usize = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(7).max(1);
    let (kp, kv, tau) = (1.5, 3.0, 0.1);

    let graph = Graph::path(n, &[0])?;
    let (t_decay, decay) = time(runs, || tracking_decay_rate(&graph, kp, kv, tau).unwrap());
    let (t_gain, gain) = time(runs, || tracking_l2_gain(&graph, kp, kv, tau, 0.0, &decay).unwrap());
    println!(
        "tracking path n = {n}, tau = {tau}: decay rate {:.6} ({:.3} s, nodes {:?}), L2 gain {:.6} ({:.3} s, {} evaluations); whole {:.3} s (medians of {runs})",
        decay.exact,
        t_decay,
        decay.nodes,
        gain.exact.unwrap_or(f64::INFINITY),
        t_gain,
        gain.evaluations,
        t_decay + t_gain
    );

    let systems = [
        (
            "scalar x' = -x - 0.5 x(t-1), z = x",
            DelaySystem::new(m(&[&[-1.0]]), m(&[&[-0.5]]))?.with_io(m(&[&[1.0]]), m(&[&[1.0]]), None)?,
            1.0,
        ),
        (
            "oscillator with delayed damping, h = 0.4",
            DelaySystem::new(m(&[&[0.0, 1.0], &[-2.0, -0.5]]), m(&[&[0.0, 0.0], &[0.0, -0.5]]))?.with_io(
                m(&[&[0.0], &[1.0]]),
                m(&[&[1.0, 0.0]]),
                Some(m(&[&[0.1]])),
            )?,
            0.4,
        ),
        (
            "TDS-CONTROL manual example 2.1 (4 states, h = 1)",
            DelaySystem::new(
                m(&[&[-1.0, 0.0, 0.0, 0.0], &[0.0, 1.0, 0.0, 0.0], &[0.0, 0.0, -10.0, -4.0], &[0.0, 0.0, 4.0, -10.0]]),
                m(&[&[3.0, 3.0, 3.0, 3.0], &[0.0, -1.5, 0.0, 0.0], &[0.0, 0.0, 3.0, -5.0], &[0.0, 5.0, 5.0, 5.0]]),
            )?,
            1.0,
        ),
    ];
    for (label, system, h) in systems {
        let (t_exact, decay) = time(runs, || {
            let d = decay_rate(&system, h).unwrap();
            let g = l2_gain(&system, h, &d).unwrap();
            (d, g)
        });
        let (t_job, out) =
            time(runs.min(5), || system_performance(&SystemPerformanceRequest::new(system.clone(), Some(h), Some(2)).unwrap()).unwrap());
        let gain = decay.1.as_ref().and_then(|g| g.exact);
        let top = decay.0.rightmost_roots.first().map(|r| (r.re, r.im));
        println!(
            "{label}: rightmost root {top:?}, decay rate {:.6}, L2 gain {gain:?} (exact {t_exact:.4} s); certified decay {:?}, certified gain {:?} (order 2; whole job {t_job:.3} s)",
            decay.0.exact,
            out.decay_rate.certified,
            out.l2_gain.as_ref().and_then(|g| g.certified),
        );
    }
    Ok(())
}
