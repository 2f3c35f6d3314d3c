//! Benchmark (release): `uuvlmi design` as a whole process on every shipped 3-vehicle graph
//! (examples/graphs/*.json; target < 2 s wall), median of 5 runs each, with the default
//! criterion (`bessel-legendre:2` for τ > 0) unless other design arguments are given after the
//! binary. Build the binary first:
//!
//! ```text
//! cargo build --release --bin uuvlmi && cargo run --release --example bench_design [-- path/to/uuvlmi [design args…]]
//! ```
//!
//! e.g. `-- target/release/uuvlmi --search full` times the full-grid search, `-- target/release/uuvlmi
//! --criterion theorem2` the Theorem 2 design. Wall time is measured around the spawned process
//! (start to exit), so it includes loading, the search, the re-check, the reported bounds and the
//! JSON output. Printed beside it: the search's evaluations, the certified delay τ* of the
//! criterion (`certificate.tau_star` for the LKF, `max_tau.theorem2` otherwise), the exact
//! margin and whether the requested τ = 0.1 is certified.

use std::path::PathBuf;
use std::process::Command;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut args = std::env::args().skip(1);
    let bin = args.next().map(PathBuf::from).unwrap_or_else(|| root.join("target/release/uuvlmi"));
    let extra: Vec<String> = args.collect();
    assert!(bin.exists(), "{} not found: run `cargo build --release --bin uuvlmi` first", bin.display());
    let mut graphs: Vec<PathBuf> = std::fs::read_dir(root.join("examples/graphs"))
        .expect("examples/graphs")
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    graphs.sort();
    let tau = "0.1";
    println!("design --tau {tau} {}", extra.join(" "));
    println!("{:<18} {:>10} {:>10} {:>12} {:>12} {:>12}  certified", "graph", "median s", "min s", "evaluations", "tau*", "exact");
    for path in graphs {
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        let mut times = Vec::new();
        let mut last = serde_json::Value::Null;
        for _ in 0..5 {
            let t = Instant::now();
            let out = Command::new(&bin)
                .args(["design", "--graph", path.to_str().unwrap(), "--tau", tau, "--json"])
                .args(&extra)
                .output()
                .expect("the binary runs");
            times.push(t.elapsed().as_secs_f64());
            last = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
        }
        let min = times.iter().copied().fold(f64::INFINITY, f64::min);
        let tau_star = last["certificate"]["tau_star"].as_f64().or_else(|| last["max_tau"]["theorem2"].as_f64());
        println!(
            "{:<18} {:>10.3} {:>10.3} {:>12} {:>12.6} {:>12.6}  {}",
            name,
            median(times),
            min,
            last["search"]["evaluations"],
            tau_star.unwrap_or(f64::NAN),
            last["max_tau"]["exact"].as_f64().unwrap_or(f64::NAN),
            last["certified"]
        );
    }
}
