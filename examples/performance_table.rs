//! The table and figures of docs/tracking.md: for every shipped topology at τ = 0.1 s, the
//! paper's Example 2 gains against the gains `design` returns by default (objective l2, β = 1,
//! delay factor 2): decay rate and L2 gain (exact and certified), the maximum tolerable delay
//! (exact, Bessel–Legendre, Theorem 2) and the simulated ultimate error in Example 2; then, on
//! path-ends, the trade-off between the gain to the positions and the gain to the effort as β
//! varies, and the decay rate against the delay.
//! `cargo run --release --example performance_table [FIGURE_DIR]`.
use std::path::Path;

use uuvlmi::{
    app::design::{design, DesignOptions, DesignRequest},
    app::margin::{self, Method},
    app::performance::{performance, PerformanceOutcome, PerformanceRequest},
    curves_figure, simulate, tracking_decay_rate, BesselLegendre, Curve, Gains, Graph, LkfSettings, Scenario,
};

const TAU: f64 = 0.1;
/// The effort gain is bounded by ε·γ(β = 1/ε): ‖[εE_p; u]‖ ≥ ‖u‖, and it exceeds the effort gain
/// by at most ε × the position gain.
const EPSILON: f64 = 1e-3;

fn designed(graph: &Graph, beta: f64) -> anyhow::Result<Gains> {
    let options = DesignOptions { effort_weight: beta, ..DesignOptions::default() };
    let outcome = design(&DesignRequest::new(graph.clone(), TAU, &options)?, &|_| {})?;
    outcome.gains.ok_or_else(|| anyhow::anyhow!("no design at beta {beta}"))
}

fn perf(graph: &Graph, gains: &Gains, beta: f64) -> anyhow::Result<PerformanceOutcome> {
    Ok(performance(&PerformanceRequest::new(graph.clone(), gains.clone(), TAU, beta, Some(2))?)?)
}

/// One row half: decay exact/certified, L2 exact/certified, max τ exact/BL/Theorem 2, simulated.
fn row(graph: &Graph, gains: &Gains) -> anyhow::Result<String> {
    let p = perf(graph, gains, 1.0)?;
    let b = margin::compute(&[Method::Exact, Method::BesselLegendre, Method::Theorem2], graph, gains, 2)?;
    let mut s = Scenario::from_path("examples/paper-example2.json")?;
    s.graph = graph.clone();
    s.gains = gains.clone();
    s.p_prime = uuvlmi::PPrime::lyapunov_default(gains.kp, gains.kv);
    let simulated = simulate(&s)?.summary.ultimate_position_bound;
    let f = |x: Option<f64>| x.map_or("-".to_string(), |x| format!("{x:.3}"));
    let bl = b.max_tau.bessel_legendre.as_ref().and_then(|v| v.last().copied().flatten());
    Ok(format!(
        "Kp {:.2}, Kv {:.2} | {:.3} / {} | {} / {} | {} / {} / {} | {}",
        gains.kp,
        gains.kv,
        p.decay_rate.exact,
        f(p.decay_rate.certified),
        f(p.l2_gain.exact),
        f(p.l2_gain.certified),
        f(b.max_tau.exact.value()),
        f(bl),
        f(b.max_tau.theorem2.value()),
        f(simulated)
    ))
}

fn table() -> anyhow::Result<()> {
    println!("| topology | gains | decay rate [1/s] exact / certified | L2 gain (β = 1) exact / certified | max τ [s] exact / BL / Thm 2 | Example 2 ultimate error [m] |");
    println!("|---|---|---|---|---|---|");
    let paper = Gains::from_path("examples/gains/paper-example2.json")?;
    let mut graphs: Vec<_> = std::fs::read_dir("examples/graphs")?.map(|e| e.map(|e| e.path())).collect::<Result<_, _>>()?;
    graphs.sort();
    for path in graphs {
        let name = path.file_stem().and_then(|s| s.to_str()).unwrap_or("?").to_string();
        let graph = Graph::from_path(&path)?;
        println!("| {name} | paper: {} |", row(&graph, &paper)?);
        println!("| | designed: {} |", row(&graph, &designed(&graph, 1.0)?)?);
    }
    Ok(())
}

/// Certified gains to the positions and to the effort of the gains designed for each β.
fn trade_off(graph: &Graph, dir: &Path) -> anyhow::Result<()> {
    let point = |gains: &Gains| -> anyhow::Result<(f64, f64)> {
        let position = perf(graph, gains, 0.0)?.l2_gain.certified.ok_or_else(|| anyhow::anyhow!("no position gain"))?;
        let effort = perf(graph, gains, 1.0 / EPSILON)?.l2_gain.certified.ok_or_else(|| anyhow::anyhow!("no effort gain"))?;
        Ok((position, EPSILON * effort))
    };
    let mut curve = Vec::new();
    println!("\n| β | Kp | Kv | certified gain to E_p | certified gain to u |\n|---:|---:|---:|---:|---:|");
    for beta in [0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0] {
        let gains = designed(graph, beta)?;
        let (p, e) = point(&gains)?;
        println!("| {beta} | {:.3} | {:.3} | {p:.4} | {e:.4} |", gains.kp, gains.kv);
        curve.push((p, e));
    }
    let paper = point(&Gains::from_path("examples/gains/paper-example2.json")?)?;
    println!("| paper | 1.5 | 3 | {:.4} | {:.4} |", paper.0, paper.1);
    let curves = [
        Curve { label: "designed for beta = 0.05 ... 10 (l2, tau = 0.1 s, margin >= 0.2 s)".into(), points: curve, markers_only: false },
        Curve { label: "paper's Kp = 1.5, Kv = 3".into(), points: vec![paper], markers_only: true },
    ];
    let title = "path-ends, tau = 0.1 s: certified L2 gains from the acceleration mismatch";
    curves_figure(
        &dir.join("tradeoff-path-ends.svg"),
        title,
        ("gain to the position errors E_p", "gain to the feedback effort u"),
        &curves,
    )?;
    Ok(())
}

/// Exact decay rate against the delay, and the order-1 certificate at a few delays.
fn decay_against_delay(graph: &Graph, dir: &Path) -> anyhow::Result<()> {
    let paper = Gains::from_path("examples/gains/paper-example2.json")?;
    let ours = designed(graph, 1.0)?;
    let mut curves = Vec::new();
    for (label, gains) in [("designed (l2 at tau = 0.1 s)", &ours), ("paper's Kp = 1.5, Kv = 3", &paper)] {
        let margin = uuvlmi::tracking_exact_margin(graph, gains.kp, gains.kv)?.max_tau().unwrap_or(2.0);
        let taus: Vec<f64> = (1..=40).map(|k| margin * k as f64 / 40.0).collect();
        let exact: Vec<(f64, f64)> =
            taus.iter().map(|&t| tracking_decay_rate(graph, gains.kp, gains.kv, t).map(|d| (t, d.exact))).collect::<Result<_, _>>()?;
        // Certified points: the largest α among 0.999, 0.99, 0.95, 0.9 × exact that the order-1
        // functional proves.
        let mut certified = Vec::new();
        for &(t, alpha) in exact.iter().step_by(4).filter(|p| p.1 > 0.0) {
            for f in [0.999, 0.99, 0.95, 0.9] {
                if BesselLegendre::tracking(graph, gains.kp, gains.kv, 1, &LkfSettings::default())
                    .and_then(|bl| bl.check_decay_rate(t, f * alpha))?
                    .certified
                {
                    certified.push((t, f * alpha));
                    break;
                }
            }
        }
        curves.push(Curve { label: format!("{label}: exact"), points: exact, markers_only: false });
        curves.push(Curve { label: format!("{label}: certified (order 1)"), points: certified, markers_only: true });
    }
    let title = "path-ends: decay rate of the nominal loop against the delay";
    curves_figure(&dir.join("decay-vs-delay-path-ends.svg"), title, ("delay tau [s]", "decay rate [1/s]"), &curves)?;
    Ok(())
}

fn main() -> anyhow::Result<()> {
    table()?;
    if let Some(dir) = std::env::args().nth(1) {
        let graph = Graph::from_path("examples/graphs/path-ends.json")?;
        trade_off(&graph, Path::new(&dir))?;
        decay_against_delay(&graph, Path::new(&dir))?;
    }
    Ok(())
}
