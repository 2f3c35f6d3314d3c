//! Benchmark of the simulator on the paper's Example 2 (3 vehicles, 200 s, dt = 1 ms).
//!
//! `cargo run --release --example sim_bench [runs]`
//!
//! Reports medians (the machine is noisy) of: the simulation alone, the CSV write, the figures;
//! and the whole job `uuvlmi simulate` runs (`app::simulate` + `write_outputs`) without and
//! with figures. Targets: < 0.5 s without figures, < 1.5 s with figures.

use std::path::Path;
use std::time::Instant;

use uuvlmi::{
    app::simulate::{simulate, write_outputs, SimulateRequest},
    Scenario,
};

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
        let run = uuvlmi::simulate(&scenario).expect("runs");
        sim_t.push(t0.elapsed().as_secs_f64());
        let t1 = Instant::now();
        let file = std::fs::File::create(out.join("trajectory.csv")).expect("create");
        run.trajectory.write_csv(std::io::BufWriter::new(file)).expect("write");
        csv_t.push(t1.elapsed().as_secs_f64());
        let t2 = Instant::now();
        uuvlmi::write_figures(&run, &out).expect("figures");
        fig_t.push(t2.elapsed().as_secs_f64());
    }
    println!("Example 2: {} steps, {} vehicles", scenario.steps(), scenario.graph.n());
    report("in-process simulate()", sim_t);
    report("in-process trajectory.csv write", csv_t);
    report("in-process five SVG figures", fig_t);

    // The acoustic channel's cost: the same run with a sampled delay profile (10 ms packets,
    // 0.1 s latency, up to 2 lost in a row with probability 0.2) instead of the constant 0.1 s.
    let mut sampled = scenario.clone();
    sampled.delay = Some(uuvlmi::DelayProfile::Sampled { period: 0.01, tau: 0.1, max_drops: 2, drop_probability: 0.2 });
    sampled.tau = 0.13;
    let (mut constant_t, mut sampled_t) = (Vec::new(), Vec::new());
    for _ in 0..runs {
        for (s, times) in [(&scenario, &mut constant_t), (&sampled, &mut sampled_t)] {
            let t0 = Instant::now();
            uuvlmi::simulate(s).expect("runs");
            times.push(t0.elapsed().as_secs_f64());
        }
    }
    let overhead = median(sampled_t.clone()) / median(constant_t.clone()) - 1.0;
    report("in-process simulate(), constant tau (interleaved)", constant_t);
    report("in-process simulate(), sampled profile", sampled_t);
    println!("sampled-profile overhead: {:+.1}% of the median", 100.0 * overhead);

    // What `uuvlmi simulate` runs, through the library: simulate, then write every output.
    let request = SimulateRequest::new(scenario.clone());
    for (label, with_figures) in [("app::simulate + outputs, no figures", false), ("app::simulate + outputs, with figures", true)] {
        let mut times = Vec::new();
        for _ in 0..runs {
            let t0 = Instant::now();
            let mut outcome = simulate(&request, &mut |_| {}).expect("runs");
            write_outputs(&mut outcome, &out, with_figures).expect("writes");
            times.push(t0.elapsed().as_secs_f64());
        }
        report(label, times);
    }
    std::fs::remove_dir_all(&out).ok();
}
