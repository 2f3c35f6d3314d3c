//! The fleet-scale table of docs/scale.md: seconds and peak memory of each method for fleets of
//! n = 3 … 2000 vehicles, and each certificate's ratio to the exact margin.
//!
//! ```text
//! cargo run --release --example scale_table                 # the whole table (minutes)
//! cargo run --release --example scale_table -- --sizes 3,50 --limit 60
//! cargo run --release --example scale_table -- --write-graphs   # examples/graphs/fleets/fleet-{50,200}.json
//! cargo run --release --example scale_table -- --sweep 1000      # the exact sweep's counts, 3 runs
//! cargo run --release --example scale_table -- --performance 200  # exact decay rate and L2 gain, 3 runs
//! ```
//!
//! Each (n, method) runs in a child process of this binary (`--one N METHOD`), so its peak
//! resident memory (`VmHWM` of /proc/self/status, read by the child at its end) is its own; a
//! child past `--limit` seconds (default 300) is killed and reported as such. The graphs are
//! random geometric graphs: n vehicles uniform in a square of side 100 √n m (one per 100 m × 100 m
//! on average), linked when within an acoustic range of 150 m (raised by 10 % until the graph is
//! connected), every tenth vehicle informed with a weight drawn in [0.5, 1.5) (unequal weights:
//! the hard case of the exact analysis). Seeded: the same graphs on every machine. n = 3 is the
//! paper's path with both ends informed. Gains: the paper's Example 2 (Kp = 1.5, Kv = 3).

use std::io::Read;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use uuvlmi::{
    app::margin::{compute, Method},
    Gains, Graph, SplitMix64,
};

const SEED: u64 = 2026;
const METHODS: [&str; 6] = ["exact", "zero-exclusion", "theorem2", "bessel-legendre:1", "bessel-legendre:2", "performance"];

/// A seeded random geometric graph (module docs), or the paper's path for n = 3.
fn fleet(n: usize) -> Graph {
    if n == 3 {
        return Graph::path(3, &[0, 2]).expect("the paper's path");
    }
    let mut rng = SplitMix64::new(SEED ^ n as u64);
    let side = 100.0 * (n as f64).sqrt();
    let at: Vec<(f64, f64)> = (0..n).map(|_| (rng.uniform(0.0, side), rng.uniform(0.0, side))).collect();
    let informed: Vec<f64> = (0..n).map(|i| if i % 10 == 0 { rng.uniform(0.5, 1.5) } else { 0.0 }).collect();
    let mut range = 150.0;
    loop {
        let adjacency: Vec<Vec<f64>> = (0..n)
            .map(|i| (0..n).map(|j| if i != j && (at[i].0 - at[j].0).hypot(at[i].1 - at[j].1) <= range { 1.0 } else { 0.0 }).collect())
            .collect();
        if let Ok(g) = Graph::new(adjacency, informed.clone()) {
            return g;
        }
        range *= 1.1;
    }
}

/// Peak resident memory of this process [kB].
fn vm_hwm_kb() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// The child: one method on one fleet; prints `seconds kB value` (value: the certified or exact
/// delay, `none`, or the error's first line).
fn one(n: usize, method: &str) {
    let graph = fleet(n);
    let gains = Gains::pd(1.5, 3.0);
    let t0 = Instant::now();
    let value = match method {
        "performance" => {
            let request = uuvlmi::app::performance::PerformanceRequest::new(graph, gains, 0.1, 0.0, Some(1));
            match request.and_then(|r| uuvlmi::app::performance::performance(&r)) {
                Ok(p) => format!("decay {:.4} l2 {}", p.decay_rate.exact, p.l2_gain.exact.map_or("inf".into(), |g| format!("{g:.4}"))),
                Err(e) => format!("error: {e}"),
            }
        }
        _ => {
            let (m, order) = match method {
                "exact" => (Method::Exact, 1),
                "zero-exclusion" => (Method::ZeroExclusion, 1),
                "theorem2" => (Method::Theorem2, 1),
                "bessel-legendre:1" => (Method::BesselLegendre, 1),
                _ => (Method::BesselLegendre, 2),
            };
            match compute(&[m], &graph, &gains, order) {
                Ok(b) => {
                    let t = &b.max_tau;
                    let v = match m {
                        Method::Exact => t.exact.value(),
                        Method::ZeroExclusion => t.zero_exclusion.value(),
                        Method::Theorem2 => t.theorem2.value(),
                        _ => t.bessel_legendre.as_ref().and_then(|v| v.last().copied().flatten()),
                    };
                    let skipped = b.skipped.first().map(|s| format!("skipped: {}", s.reason));
                    v.map_or_else(|| skipped.unwrap_or("none".into()), |x| format!("{x:.6}"))
                }
                Err(e) => format!("error: {e}"),
            }
        }
    };
    // A refusal by a documented size limit is named as such (its message is in the CLI's output).
    let limits = ["exceeds the limit", "takes at most", "above the limit"];
    let value = match value.strip_prefix("error: ") {
        Some(e) if limits.iter().any(|l| e.contains(l)) => {
            let e = e.strip_prefix("graph: ").unwrap_or(e);
            let clause = e.split(['(', ';']).next().unwrap_or(e);
            let clause: String = clause.split(": the ").next().unwrap_or(clause).chars().take(90).collect();
            format!("refused: {}", clause.trim())
        }
        _ => value,
    };
    let value = value.lines().next().unwrap_or("").replace('|', "\\|");
    println!("{:.3}\t{}\t{value}", t0.elapsed().as_secs_f64(), vm_hwm_kb().unwrap_or(0));
}

/// Runs `--one n method` with a time limit; `(seconds, MB, value)`.
fn child(n: usize, method: &str, limit: f64) -> (String, String, String) {
    let exe = std::env::current_exe().expect("this binary");
    let spawned = Command::new(exe).args(["--one", &n.to_string(), method]).stdout(Stdio::piped()).stderr(Stdio::null()).spawn();
    let Ok(mut c) = spawned else { return ("-".into(), "-".into(), "could not start".into()) };
    let t0 = Instant::now();
    loop {
        if let Ok(Some(_)) = c.try_wait() {
            break;
        }
        if t0.elapsed().as_secs_f64() > limit {
            let _ = c.kill();
            let _ = c.wait();
            return (format!("> {limit:.0}"), "-".into(), "killed at the limit".into());
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let mut out = String::new();
    if let Some(mut s) = c.stdout.take() {
        let _ = s.read_to_string(&mut out);
    }
    let mut parts = out.trim().splitn(3, '\t');
    let (s, kb, v) = (parts.next().unwrap_or("-"), parts.next().unwrap_or("0"), parts.next().unwrap_or("no output"));
    let mb = kb.parse::<f64>().map_or("-".into(), |k| format!("{:.0}", k / 1024.0));
    (s.to_string(), mb, v.to_string())
}

fn write_graphs() {
    for n in [50, 200] {
        let g = fleet(n);
        let adjacency: Vec<Vec<f64>> = (0..n).map(|i| (0..n).map(|j| g.adjacency()[(i, j)]).collect()).collect();
        let informed: Vec<f64> = g.informed().iter().map(|b| (b * 1e6).round() / 1e6).collect();
        let note = format!(
            "{n} vehicles, random geometric graph (examples/scale_table.rs, seed {SEED} ^ n): uniform in a square of side 100 sqrt(n) m, \
             linked within the acoustic range, every tenth vehicle informed with a weight in [0.5, 1.5)"
        );
        let json = serde_json::json!({ "note": note, "adjacency": adjacency, "informed": informed });
        let path = format!("examples/graphs/fleets/fleet-{n}.json");
        std::fs::write(&path, serde_json::to_string(&json).expect("json")).expect("write the graph");
        println!("wrote {path}: {} links", adjacency.iter().flatten().filter(|a| **a > 0.0).count() / 2);
    }
}

/// The exact margin's sweep on one fleet, three runs: the median seconds, and what the sweep
/// evaluated (eigenvalue problems, split cells, crossings).
fn sweep(n: usize) {
    let graph = fleet(n);
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..3 {
        let t0 = Instant::now();
        last = Some(uuvlmi::tracking_exact_margin(&graph, 1.5, 3.0).expect("the exact margin"));
        times.push(t0.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    let r = last.expect("three runs");
    println!(
        "n = {n}: median {:.3} s (runs {:?}); margin {:.9} s; {} eigenvalue problems, {} split cells, {} crossings",
        times[1],
        times,
        r.max_tau().unwrap_or(f64::NAN),
        r.sweep.evaluations,
        r.sweep.split_cells,
        r.crossings.len()
    );
}

/// The exact decay rate and L2 gain (β = 0 and 1) at τ = 0.1 on one fleet, three runs each: the
/// median seconds of each part, the route and what it computed.
fn performance(n: usize) {
    let graph = fleet(n);
    let median = |mut t: Vec<f64>| {
        t.sort_by(f64::total_cmp);
        t[t.len() / 2]
    };
    let (mut decay_times, mut gain_times) = (Vec::new(), vec![Vec::new(), Vec::new()]);
    let mut last = None;
    for _ in 0..3 {
        let t0 = Instant::now();
        let decay = uuvlmi::tracking_decay_rate(&graph, 1.5, 3.0, 0.1).expect("the exact decay rate");
        decay_times.push(t0.elapsed().as_secs_f64());
        let mut gains = Vec::new();
        for (k, beta) in [0.0, 1.0].into_iter().enumerate() {
            let t0 = Instant::now();
            gains.push(uuvlmi::tracking_l2_gain(&graph, 1.5, 3.0, 0.1, beta, &decay).expect("the exact L2 gain"));
            gain_times[k].push(t0.elapsed().as_secs_f64());
        }
        last = Some((decay, gains));
    }
    let (decay, gains) = last.expect("three runs");
    let (d, g0, g1) = (median(decay_times), median(gain_times[0].clone()), median(gain_times[1].clone()));
    println!(
        "n = {n} ({} informed), route {}: decay rate {:.9} in {d:.3} s (nodes {:?}); L2 gain beta = 0 {:.9} in {g0:.3} s ({} frequencies), \
         beta = 1 {:.9} in {g1:.3} s ({} frequencies); medians of 3, decay + gain(beta = 0) {:.3} s",
        graph.informed().iter().filter(|&&b| b > 0.0).count(),
        decay.route,
        decay.exact,
        decay.nodes,
        gains[0].exact.unwrap_or(f64::INFINITY),
        gains[0].evaluations,
        gains[1].exact.unwrap_or(f64::INFINITY),
        gains[1].evaluations,
        d + g0
    );
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("--one") {
        let n = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(3);
        one(n, args.get(2).map_or("exact", String::as_str));
        return;
    }
    if args.first().map(String::as_str) == Some("--sweep") {
        sweep(args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1000));
        return;
    }
    if args.first().map(String::as_str) == Some("--performance") {
        performance(args.get(1).and_then(|s| s.parse().ok()).unwrap_or(200));
        return;
    }
    if args.iter().any(|a| a == "--write-graphs") {
        write_graphs();
        return;
    }
    let value_of = |flag: &str| args.iter().position(|a| a == flag).and_then(|i| args.get(i + 1)).cloned();
    let sizes: Vec<usize> = value_of("--sizes")
        .map(|s| s.split(',').filter_map(|x| x.parse().ok()).collect())
        .unwrap_or_else(|| vec![3, 12, 50, 100, 200, 1000, 2000]);
    let limit: f64 = value_of("--limit").and_then(|s| s.parse().ok()).unwrap_or(300.0);
    println!("| n | informed | method | seconds | peak MB | value | ratio to exact |");
    println!("|---|---|---|---|---|---|---|");
    for n in sizes {
        let informed = fleet(n).informed().iter().filter(|b| **b > 0.0).count();
        let mut exact: Option<f64> = None;
        for method in METHODS {
            let (s, mb, v) = child(n, method, limit);
            let value: Option<f64> = v.parse().ok();
            if method == "exact" {
                exact = value;
            }
            let ratio = match (value, exact, method) {
                (Some(x), Some(e), m) if m != "exact" && m != "performance" => format!("{:.3}", x / e),
                _ => "—".into(),
            };
            println!("| {n} | {informed} | {method} | {s} | {mb} | {v} | {ratio} |");
        }
    }
}
