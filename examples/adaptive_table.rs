//! The table and figure of docs/adaptive.md: for the paper's Example 2 parameters on every
//! shipped topology, Theorem 2's verdict, the adaptive certificate's verdict, its largest delay,
//! its certified ultimate bound and the simulated ultimate error.
//! `cargo run --release --example adaptive_table [figure.svg]`.
use uuvlmi::{
    app::adaptive::{check_adaptive, max_certified_tau, AdaptiveRequest},
    app::check::{check, CheckRequest},
    simulate, Graph, Scenario,
};

fn main() -> anyhow::Result<()> {
    let figure = std::env::args().nth(1);
    println!("| topology | Theorem 2 at 0.1 s | adaptive (order 1) at 0.1 s | largest certified tau [s] (exact) | certified bound [m] | simulated [m] | ratio |");
    println!("|---|---|---|---|---|---|---|");
    let mut graphs: Vec<_> = std::fs::read_dir("examples/graphs")?.map(|e| e.map(|e| e.path())).collect::<Result<_, _>>()?;
    graphs.sort();
    for path in graphs {
        let name = path.file_stem().and_then(|s| s.to_str()).unwrap_or("?").to_string();
        let mut s = Scenario::from_path("examples/paper-example2.json")?;
        s.graph = Graph::from_path(&path)?;
        let t2 = check(&CheckRequest::new(s.graph.clone(), s.gains.clone(), "theorem2", Some(0.1))?)?;
        let request = AdaptiveRequest::new(s.graph.clone(), &s.gains, 0.1, Some(1), Some((&s, "Example 2".into())), None)?;
        let report = check_adaptive(&request)?;
        let exact = uuvlmi::tracking_exact_margin(&s.graph, s.gains.kp, s.gains.kv)?.max_tau().unwrap_or(f64::INFINITY);
        let tau = max_certified_tau(&request, exact, "exact", 1e-3)?.certified;
        let run = simulate(&s)?;
        let simulated = run.summary.ultimate_position_bound.unwrap_or(f64::NAN);
        let bound = report.ultimate_bound.as_ref().map(|b| b.position_m);
        let verdict = |c: bool| if c { "certified" } else { "not certified" };
        println!(
            "| {name} | {} | {} | {} ({exact:.4}) | {} | {simulated:.3} | {} |",
            verdict(t2.certified),
            verdict(report.certified),
            tau.map_or("none".into(), |t| format!("{t:.4}")),
            bound.map_or("none".into(), |b| format!("{b:.3}")),
            bound.map_or("-".into(), |b| format!("{:.2}", b / simulated)),
        );
        if let (Some(file), "path-end", Some(b)) = (&figure, name.as_str(), &report.ultimate_bound) {
            let title = "Example 2 on path-end: simulated |e_p,i| and the certified ultimate bounds (dashed)";
            uuvlmi::bound_figure(&run, &b.per_vehicle_position_m, std::path::Path::new(file), title)?;
        }
    }
    Ok(())
}
