//! Theorem 2 timings (docs/performance.md). Run:
//! `cargo run --release --example bench_theorem2 [-- max_n]`
//!
//! Path graph, every vehicle informed, Kp = 1.5, Kv = 3:
//! * one fixed-τ feasibility solve (`feasible_at` at τ = τ*/2) and the whole bisection
//!   (`bisect_max_delay`, relative tolerance 1e-4), with Q eliminated (n = 3 … 40) and with
//!   a free Q as printed (n = 3, 10, 20);
//! * the one-SDP maximum delay (`max_delay`, Q eliminated, chordal decomposition on) with its
//!   independent verification, n = 3 … 1000.
//!
//! Medians over repeated runs (the machine is shared and noisy), with the split between model
//! building + canonicalization, Clarabel setup, Clarabel iterations and verification.

use std::time::Instant;
use uuvlmi::{
    theorem2::{self, MaxDelayOptions, QForm},
    Graph,
};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn path_all(n: usize) -> Graph {
    Graph::path(n, &(0..n).collect::<Vec<_>>()).unwrap()
}

fn main() {
    let max_n: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(1000);
    let (kp, kv) = (1.5, 3.0);
    let opts = MaxDelayOptions::default();

    for (form, sizes, label) in [
        (QForm::Eliminated, &[3usize, 10, 20, 40][..], "Q = tau C2m + delta I"),
        (QForm::Free, &[3usize, 10, 20][..], "Q free, as printed"),
    ] {
        let fopts = MaxDelayOptions { q_form: form, ..Default::default() };
        println!("# bisection route ({label}, r = 1): one feasibility solve and the whole bisection");
        println!("{:>5} {:>12} {:>12} {:>8} {:>12}", "n", "feasible_s", "bisection_s", "solves", "tau");
        for &n in sizes.iter().filter(|&&n| n <= max_n) {
            let g = path_all(n);
            let tau_star = theorem2::max_delay(&g, kp, kv, 2.0, &opts).unwrap().tau.unwrap();
            // The free-Q bisection at n = 20 takes minutes: time it once.
            let heavy = form == QForm::Free && n >= 20;
            let reps = if heavy {
                1
            } else if n <= 10 {
                5
            } else {
                3
            };
            let feas: Vec<f64> = (0..reps)
                .map(|_| {
                    let t = Instant::now();
                    let f = theorem2::feasible_at(&g, kp, kv, 0.5 * tau_star, &fopts).unwrap();
                    assert!(f.feasible);
                    t.elapsed().as_secs_f64()
                })
                .collect();
            let mut solves = 0;
            let mut tau = 0.0;
            let bis: Vec<f64> = (0..if heavy { 1 } else { 3 })
                .map(|_| {
                    let t = Instant::now();
                    let b = theorem2::bisect_max_delay(&g, kp, kv, 1e-4, &fopts).unwrap();
                    solves = b.solves;
                    tau = b.tau.unwrap();
                    t.elapsed().as_secs_f64()
                })
                .collect();
            println!("{n:>5} {:>12.4} {:>12.3} {solves:>8} {tau:>12.6}", median(feas), median(bis));
        }
        println!();
    }

    println!("# one SDP (Q eliminated, r = 1/tau, minimize gamma = 1/tau^2), verified at tau*");
    println!(
        "{:>5} {:>10} {:>9} {:>9} {:>9} {:>9} {:>9} {:>5} {:>14} {:>10} {:>10}",
        "n", "total_s", "canon_s", "setup_s", "iter_s", "verify_s", "reverify", "its", "status", "certified", "tau"
    );
    for n in [3usize, 10, 20, 40, 100, 200, 400, 1000].into_iter().filter(|&n| n <= max_n) {
        let g = path_all(n);
        let reps = match n {
            0..=40 => 7,
            41..=200 => 5,
            _ => 3,
        };
        let mut rows = Vec::new();
        for _ in 0..reps {
            let t = Instant::now();
            let m = theorem2::max_delay(&g, kp, kv, 2.0, &opts).unwrap();
            rows.push((t.elapsed().as_secs_f64(), m));
        }
        let total = median(rows.iter().map(|r| r.0).collect());
        let pick = |f: &dyn Fn(&theorem2::Theorem2MaxDelay) -> f64| median(rows.iter().map(|r| f(&r.1)).collect());
        let m = &rows[0].1;
        println!(
            "{n:>5} {total:>10.4} {:>9.4} {:>9.4} {:>9.4} {:>9.4} {:>9.4} {:>5} {:>14} {:>10} {:>10}",
            pick(&|m| m.timings.canonicalize),
            pick(&|m| m.timings.setup),
            pick(&|m| m.timings.solve),
            pick(&|m| m.timings.verify),
            pick(&|m| m.verify_time_s),
            m.solver.iterations,
            m.solver.status,
            m.certified,
            m.tau.map_or("none".into(), |t| format!("{t:.6}")),
        );
        for note in &m.notes {
            if note.contains("backed off") || note.contains("fail") || note.contains("missed their margin") {
                println!("      note: {note}");
            }
        }
    }
}
