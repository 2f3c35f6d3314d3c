//! Benchmark of the simulator on the paper's Example 2 (3 vehicles, 200 s, dt = 1 ms).
//!
//! `cargo build --release --bin uuvlmi && cargo run --release --example sim_bench [runs]`
//!
//! Reports medians (the machine is noisy) of: the in-process simulation alone, the CSV write,
//! the figures; and, when `target/release/uuvlmi` exists, the whole `uuvlmi simulate` process
//! with `--no-figures` and with figures. Targets (issue 4): whole process < 0.5 s without
//! figures, < 1.5 s with figures.

use std::path::Path;
use std::process::Command;
use std::time::Instant;

use uuvlmi::sim::{self, figures, Scenario};

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(|a, b| a.partial_cmp(b).expect("finite timings"));
    let n = xs.len();
    if n % 2 == 1 {
        xs[n / 2]
    } else {
        0.5 * (xs[n / 2 - 1] + xs[n / 2])
    }
}

fn report(label: &str, xs: Vec<f64>) {
    let (lo, hi) = (xs.iter().copied().fold(f64::INFINITY, f64::min), xs.iter().copied().fold(0.0, f64::max));
    println!("{label:<44} median {:>8.3} s   (min {lo:.3}, max {hi:.3}, {} runs)", median(xs.clone()), xs.len());
}

fn main() {
    let runs: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(11);
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let scenario_path = root.join("examples/paper-example2.json");
    let scenario = Scenario::from_path(&scenario_path).expect("the shipped example parses");
    let out = std::env::temp_dir().join(format!("uuvlmi-sim-bench-{}", std::process::id()));
    std::fs::create_dir_all(&out).expect("temp dir");

    let (mut sim_t, mut csv_t, mut fig_t) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..runs {
        let t0 = Instant::now();
        let run = sim::simulate(&scenario).expect("runs");
        sim_t.push(t0.elapsed().as_secs_f64());
        let t1 = Instant::now();
        let file = std::fs::File::create(out.join("trajectory.csv")).expect("create");
        run.trajectory.write_csv(std::io::BufWriter::new(file)).expect("write");
        csv_t.push(t1.elapsed().as_secs_f64());
        let t2 = Instant::now();
        figures::write_figures(&run, &out).expect("figures");
        fig_t.push(t2.elapsed().as_secs_f64());
    }
    println!("Example 2: {} steps, {} vehicles", scenario.steps(), scenario.graph.n());
    report("in-process simulate()", sim_t);
    report("in-process trajectory.csv write", csv_t);
    report("in-process five SVG figures", fig_t);

    let exe = root.join("target/release/uuvlmi");
    if !exe.exists() {
        println!("(build `cargo build --release --bin uuvlmi` to time the whole process)");
        return;
    }
    for (label, extra) in [("whole process, --no-figures", vec!["--no-figures"]), ("whole process, with figures", vec![])] {
        let mut times = Vec::new();
        for _ in 0..runs {
            let t0 = Instant::now();
            let status = Command::new(&exe)
                .args(["simulate", "--json", "--scenario"])
                .arg(&scenario_path)
                .arg("--out")
                .arg(&out)
                .args(&extra)
                .stdout(std::process::Stdio::null())
                .status()
                .expect("spawn uuvlmi");
            times.push(t0.elapsed().as_secs_f64());
            assert!(status.success());
        }
        report(label, times);
    }
    std::fs::remove_dir_all(&out).ok();
}
