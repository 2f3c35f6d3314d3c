//! Benchmark (release): exact delay margin of the tracking loop on path graphs, n = 3 and n = 100,
//! several informed sets, through the n×n reduction, plus the generic 2n route for n = 3. Prints medians.
//!
//! `cargo run --release --example bench_delay_margin [-- debug]`

use std::time::Instant;

use uuvlmi::{exact_delay_margin, tracking_delay_system, tracking_exact_margin, Graph};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    if std::env::args().any(|a| a == "debug") {
        let g = Graph::complete(5, &[0, 1, 2, 3, 4]).unwrap();
        let r = tracking_exact_margin(&g, 1.5, 3.0).unwrap();
        println!("{:#?}", r.crossings);
        return;
    }
    let cases: Vec<(&str, Graph, usize)> = vec![
        ("path n=3, vehicle 0 informed", Graph::path(3, &[0]).unwrap(), 50),
        ("path n=3, all informed", Graph::path(3, &[0, 1, 2]).unwrap(), 50),
        ("path n=100, vehicle 0 informed", Graph::path(100, &[0]).unwrap(), 5),
        ("path n=100, all informed", Graph::path(100, &(0..100).collect::<Vec<_>>()).unwrap(), 5),
        ("path n=100, every other informed", Graph::path(100, &(0..100).step_by(2).collect::<Vec<_>>()).unwrap(), 3),
    ];
    for (kp, kv) in [(1.5, 3.0), (1.5, 4.0)] {
        for (name, graph, reps) in &cases {
            let mut times = Vec::new();
            let mut report = None;
            for _ in 0..*reps {
                let t = Instant::now();
                report = Some(tracking_exact_margin(graph, kp, kv).unwrap());
                times.push(t.elapsed().as_secs_f64());
            }
            let r = report.unwrap();
            println!(
                "Kp={kp} Kv={kv} {name:32} median {:9.3} ms  (min {:8.3}, max {:8.3}; {reps} runs)  margin {:.9} at omega {:.6}; {} crossings, {} eigenproblems, {} splits",
                1e3 * median(times.clone()),
                1e3 * times.iter().cloned().fold(f64::INFINITY, f64::min),
                1e3 * times.iter().cloned().fold(0.0, f64::max),
                r.max_tau().unwrap_or(f64::NAN),
                r.crossing_omega().unwrap_or(f64::NAN),
                r.crossings.len(),
                r.sweep.evaluations,
                r.sweep.split_cells,
            );
        }
        let graph = Graph::path(3, &[0]).unwrap();
        let sys = tracking_delay_system(&graph, kp, kv).unwrap();
        let times: Vec<f64> = (0..50)
            .map(|_| {
                let t = Instant::now();
                exact_delay_margin(&sys).unwrap();
                t.elapsed().as_secs_f64()
            })
            .collect();
        println!("Kp={kp} Kv={kv} {:32} median {:9.3} ms (generic 2n route)", "path n=3, vehicle 0 informed", 1e3 * median(times));
    }
}
