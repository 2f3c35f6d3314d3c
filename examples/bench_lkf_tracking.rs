//! Bessel–Legendre hierarchy on the nominal tracking loop (2n state): conservatism ratio per
//! order on the shipped 3-vehicle topologies with the paper's Example 2 gains (Kp = 1.5, Kv = 3),
//! for the factored functional (history of the m informed outputs only, `LkfSystem::tracking`) and
//! the full one (history of the whole 2n state), and the cost of the order-2 bisection at n = 3
//! and on a path of `n_large` vehicles with one end informed (and, if `all`, all informed).
//!
//! Run: `cargo run --release --example bench_lkf_tracking [-- n_large [max_order [all]]]`
//! (default n_large = 20, max_order 3).

use std::time::Instant;

use uuvlmi::{tracking_delay_system, tracking_exact_margin, BesselLegendre, Graph, LkfSettings, LkfSystem, UpperBracket};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn cost(label: &str, graph: &Graph, kp: f64, kv: f64, runs: usize, settings: &LkfSettings) {
    let system = LkfSystem::tracking(graph, kp, kv).unwrap();
    let exact = tracking_exact_margin(graph, kp, kv).unwrap().max_tau().unwrap();
    let t1 = Instant::now();
    let one = BesselLegendre::new(&system, 2, settings).and_then(|bl| bl.check(0.5 * exact)).unwrap();
    let s = &one.solution;
    println!(
        "{label}: order-2 LMI side {}, {} unknowns; one solve at tau = exact/2: {:.3} s (certified {}; canon {:.3}, setup {:.3}, solve {:.3} s, {} iterations, verify {:.3} s)",
        s.lmis[0].size,
        one.solution.point().len(),
        t1.elapsed().as_secs_f64(),
        one.certified,
        s.timings.canonicalize,
        s.timings.setup,
        s.timings.solve,
        s.iterations,
        s.timings.verify
    );
    let mut off = settings.clone();
    off.solver.chordal_decomposition = false;
    let t2 = Instant::now();
    let one_off = BesselLegendre::new(&system, 2, &off).and_then(|bl| bl.check(0.5 * exact)).unwrap();
    println!(
        "{label}: the same solve with Clarabel's chordal decomposition off: {:.3} s (certified {}, {} iterations)",
        t2.elapsed().as_secs_f64(),
        one_off.certified,
        one_off.solution.iterations
    );
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..runs {
        let t0 = Instant::now();
        last = Some(BesselLegendre::new(&system, 2, settings).and_then(|bl| bl.max_delay_in(UpperBracket::Exact(exact), None)).unwrap());
        times.push(t0.elapsed().as_secs_f64());
    }
    let m = last.unwrap();
    println!(
        "{label}: order-2 max-delay bisection (from 0, top probe first): median {:.3} s over {runs} run(s), {} solves, certified {:.6} / exact {:.6} = {:.5}",
        median(times),
        m.tested.len(),
        m.certified.unwrap_or(f64::NAN),
        exact,
        m.ratio_to_exact().unwrap_or(f64::NAN)
    );
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let n_large: usize = args.first().map_or(20, |s| s.parse().unwrap());
    let max_order: usize = args.get(1).map_or(3, |s| s.parse().unwrap());
    let all = args.get(2).is_some_and(|s| s == "all");
    let (kp, kv) = (1.5, 3.0);
    let settings = LkfSettings::default();
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/graphs");
    let mut paths: Vec<_> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    paths.sort();
    println!("Kp = {kp}, Kv = {kv}: certified tau / exact per order 0..={max_order} (seeded hierarchy)");
    for path in &paths {
        let graph = Graph::from_path(path).unwrap();
        let report = tracking_exact_margin(&graph, kp, kv).unwrap();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        for (form, system) in [
            ("factored", LkfSystem::tracking(&graph, kp, kv).unwrap()),
            ("full", LkfSystem::full(&tracking_delay_system(&graph, kp, kv).unwrap())),
        ] {
            let t0 = Instant::now();
            let levels =
                BesselLegendre::new(&system, max_order, &settings).and_then(|bl| bl.hierarchy_with_margin(&report.margin)).unwrap();
            let ratios: Vec<String> = levels.iter().map(|m| format!("{:.5}", m.ratio_to_exact().unwrap_or(f64::NAN))).collect();
            println!(
                "  {name:<22} {form:<8} exact {:.6}  ratios [{}]  ({:.2} s, {} solves)",
                report.max_tau().unwrap_or(f64::NAN),
                ratios.join(", "),
                t0.elapsed().as_secs_f64(),
                levels.iter().map(|m| m.tested.len()).sum::<usize>()
            );
        }
    }
    cost("path n = 3, end informed", &Graph::path(3, &[0]).unwrap(), kp, kv, 5, &settings);
    cost(&format!("path n = {n_large}, end informed"), &Graph::path(n_large, &[0]).unwrap(), kp, kv, 1, &settings);
    if all {
        let informed: Vec<usize> = (0..n_large).collect();
        cost(&format!("path n = {n_large}, all informed"), &Graph::path(n_large, &informed).unwrap(), kp, kv, 1, &settings);
    }
}
