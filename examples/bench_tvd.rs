//! Largest certified upper delay bound `τ2` for time-varying delays (`src/varying/tvd/`) on the
//! textbook system (per order and rate bound, and for interval delays), and on the shipped
//! 3-vehicle topologies with the paper's Example 2 gains (order 1), with wall times
//! (`cargo run --release --example bench_tvd`; the tables of docs/time-varying.md).

use std::time::Instant;

use uuvlmi::{
    check_time_varying, exact_delay_margin, max_certified_range_end, time_varying_hierarchy, tracking_exact_margin, DelayRange,
    DelaySystem, LkfSystem, RateBound, TvdSettings,
};

fn cell(v: Option<f64>) -> String {
    v.map_or("-".into(), |h| format!("{h:.4}"))
}

fn rate_name(rate: RateBound) -> String {
    rate.mu().map_or("unknown".to_string(), |m| m.to_string())
}

fn main() {
    let settings = TvdSettings::default();
    let textbook = DelaySystem::from_rows(&[vec![-2.0, 0.0], vec![0.0, -0.9]], &[vec![-1.0, 0.0], vec![-1.0, -1.0]]).unwrap();
    let report = exact_delay_margin(&textbook).unwrap();
    println!("textbook: exact constant-delay margin {:.6}", report.max_tau().unwrap());
    let system = LkfSystem::full(&textbook);
    let rates = [RateBound::Bounded(0.0), RateBound::Bounded(0.1), RateBound::Bounded(0.5), RateBound::Bounded(0.9), RateBound::Unknown];
    println!("| mu | order 0 | order 1 | order 2 | seconds (orders 0..2) |");
    for rate in rates {
        let t0 = Instant::now();
        let r = time_varying_hierarchy(&system, 2, 0.0, rate, &report, &settings).unwrap();
        let cells: Vec<String> = r.by_order().into_iter().map(cell).collect();
        println!("| {} | {} | {:.2} |", rate_name(rate), cells.join(" | "), t0.elapsed().as_secs_f64());
    }
    println!("interval delays tau(t) in [tau1, tau2], order 1:");
    println!("| tau1 | mu = 0.3 | unknown |");
    for tau1 in [0.5, 1.0, 2.0, 3.0] {
        let cells: Vec<String> = [RateBound::Bounded(0.3), RateBound::Unknown]
            .into_iter()
            .map(|rate| cell(time_varying_hierarchy(&system, 1, tau1, rate, &report, &settings).unwrap().orders[1].certified))
            .collect();
        println!("| {tau1} | {} |", cells.join(" | "));
    }
    let gains = uuvlmi::Gains::from_path("examples/gains/paper-example2.json").unwrap();
    println!("tracking loop, paper Example 2 gains, order 1 (tau2 / exact):");
    println!("| topology | exact | mu = 0 | mu = 0.5 | unknown | one check at 0.9 x tau2(mu=0.5) [s] |");
    let mut names: Vec<_> = std::fs::read_dir("examples/graphs").unwrap().map(|e| e.unwrap().path()).collect();
    names.sort();
    for path in names {
        let graph = uuvlmi::Graph::from_path(&path).unwrap();
        let loop_system = LkfSystem::tracking(&graph, gains.kp, gains.kv).unwrap();
        let rep = tracking_exact_margin(&graph, gains.kp, gains.kv).unwrap();
        let exact = rep.max_tau().unwrap();
        let values: Vec<Option<f64>> = [RateBound::Bounded(0.0), RateBound::Bounded(0.5), RateBound::Unknown]
            .into_iter()
            .map(|rate| max_certified_range_end(&loop_system, 1, 0.0, rate, exact, &settings).unwrap().certified)
            .collect();
        let mut times: Vec<f64> = (0..3)
            .map(|_| {
                let range = DelayRange::new(0.0, 0.9 * values[1].unwrap_or(0.1 * exact), RateBound::Bounded(0.5)).unwrap();
                check_time_varying(&loop_system, 1, &range, &settings).unwrap().seconds
            })
            .collect();
        times.sort_by(f64::total_cmp);
        let cells: Vec<String> = values.iter().map(|v| v.map_or("-".into(), |h| format!("{h:.4} ({:.3})", h / exact))).collect();
        println!("| {} | {exact:.4} | {} | {:.3} |", path.file_stem().unwrap().to_string_lossy(), cells.join(" | "), times[1]);
    }
}
