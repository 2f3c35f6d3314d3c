//! Switching sets (`margin --graphs`, `design --graphs`, `--falsify`) with wall times: the
//! largest delay certified for arbitrary switching among the 8 shipped 3-vehicle graphs (paper
//! Example 2 gains, orders 0 and 1, median of 3 runs, with the solves per order), and the
//! switching falsification on the three-graph set (`cargo run --release --example
//! bench_switching`; docs/time-varying.md has the CLI's times). With `-- --plain`, also the plain route
//! for comparison: every member's conditions in every solve, the warm bisection
//! ([`uuvlmi::max_common_range_end_warm`]), as `margin --graphs` searched before
//! [`uuvlmi::set`].

use std::path::Path;
use std::time::Instant;

use uuvlmi::{
    app::switching::{read_graph_set, set_loops, set_settings, switching, SwitchingRequest},
    max_common_range_end_warm, RateBound,
};

/// CPU seconds of this process so far (user + system, all threads; Linux `/proc/self/stat`,
/// `NaN` elsewhere).
fn cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else { return f64::NAN };
    let after = stat.rsplit_once(')').map_or("", |p| p.1);
    let fields: Vec<&str> = after.split_whitespace().collect();
    let ticks = |i: usize| fields.get(i).and_then(|f| f.parse::<f64>().ok()).unwrap_or(f64::NAN);
    // utime and stime are fields 14 and 15 of the line, 12 and 13 after the name; 100 ticks/s.
    (ticks(11) + ticks(12)) / 100.0
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let gains = uuvlmi::Gains::from_path("examples/gains/paper-example2.json").expect("gains");
    let all = read_graph_set(Path::new("examples/graph-sets/all-3-vehicle.json")).expect("set");
    for order in [0, 1] {
        let (mut times, mut cpu) = (Vec::new(), Vec::new());
        let mut last = None;
        for _ in 0..3 {
            let request = SwitchingRequest::new(all.clone(), gains.clone(), order, None).expect("request");
            let (t0, c0) = (Instant::now(), cpu_seconds());
            last = Some(switching(&request).expect("switching"));
            times.push(t0.elapsed().as_secs_f64());
            cpu.push(cpu_seconds() - c0);
        }
        let out = last.expect("three runs");
        let tests: Vec<usize> = out.details.orders.iter().map(|m| m.tested.len()).collect();
        println!(
            "all-3-vehicle, order 0..={order}: by_order {:?}, tests per order {tests:?}, solves per order {:?} ({} of {} conditions kept), \
             median of 3: {:.2} s wall, {:.2} s CPU",
            out.max_tau.switching.certified.by_order,
            out.details.solves,
            out.details.conditions_kept,
            2 * all.len(),
            median(times),
            median(cpu)
        );
    }
    if std::env::args().any(|a| a == "--plain") {
        let settings = set_settings();
        for order in [0, 1] {
            let (mut times, mut cpu) = (Vec::new(), Vec::new());
            let mut by_order = Vec::new();
            for _ in 0..3 {
                let (t0, c0) = (Instant::now(), cpu_seconds());
                let loops = set_loops(&all, gains.kp, gains.kv, 0.0, settings.h_cap).expect("loops");
                let upper = loops.upper.expect("a bracket");
                by_order.clear();
                for o in 0..=order {
                    let hint = by_order.last().copied().flatten();
                    let m =
                        max_common_range_end_warm(&loops.systems, o, 0.0, RateBound::Bounded(0.0), upper, hint, &settings).expect("search");
                    by_order.push(m.certified);
                }
                times.push(t0.elapsed().as_secs_f64());
                cpu.push(cpu_seconds() - c0);
            }
            println!(
                "plain route, all-3-vehicle, order 0..={order}: by_order {by_order:?}, median of 3: {:.2} s wall, {:.2} s CPU",
                median(times),
                median(cpu)
            );
        }
    }
    let three = read_graph_set(Path::new("examples/graph-sets/path-three.json")).expect("set");
    let mut request = SwitchingRequest::new(three, gains, 0, None).expect("request");
    request.falsify = true;
    let t0 = Instant::now();
    let out = switching(&request).expect("switching");
    let gap = out.max_tau.switching.falsification.and_then(|f| f.gap).expect("a search");
    println!(
        "path-three, order 0: certified {:.6}; {}; largest growth there {:.3e}; smallest counterexample {:?}; {:.2} s",
        gap.certified,
        gap.verdict,
        gap.at_certified.max_growth,
        gap.smallest_counterexample,
        t0.elapsed().as_secs_f64()
    );
}
