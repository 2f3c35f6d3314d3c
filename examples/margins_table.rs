//! Prints the tables of `docs/margins.md`: on every shipped 3-vehicle topology, the delay
//! Theorem 2 certifies, the exact delay margin of the nominal loop, their ratio, the crossing
//! frequency and the stability windows, for the paper's Example 2 gains (Kp = 1.5, Kv = 3), then
//! the same for the gains `uuvlmi design` finds (Theorem 2 criterion, default box and grid).
//!
//! ```text
//! cargo run --release --example margins_table
//! ```

use std::path::PathBuf;

use uuvlmi::{
    app::design::{search, DesignOptions, DesignRequest},
    theorem2::{self, MaxDelayOptions},
    tracking_exact_margin, windows_text, Graph, SearchSettings, DEFAULT_PHI_SQ_MAX,
};

/// The shipped topologies, in the order of `docs/topologies.md`.
const TOPOLOGIES: [&str; 8] =
    ["path-end", "path-middle", "path-ends", "path-end-middle", "path-all", "triangle-one", "triangle-two", "triangle-all"];

fn fmt(x: Option<f64>) -> String {
    x.map_or("none".into(), |t| format!("{t:.6}"))
}

fn row(name: &str, g: &Graph, kp: f64, kv: f64) -> anyhow::Result<String> {
    let t2 = theorem2::max_delay(g, kp, kv, DEFAULT_PHI_SQ_MAX, &MaxDelayOptions::default())?.tau;
    let exact = tracking_exact_margin(g, kp, kv)?;
    let ratio = t2.zip(exact.max_tau()).map(|(t, e)| t / e);
    Ok(format!(
        "| {name} | {kp:.4} | {kv:.4} | {} | {} | {} | {} | {} |",
        fmt(t2),
        fmt(exact.max_tau()),
        fmt(exact.crossing_omega()),
        ratio.map_or("-".into(), |r| format!("{r:.4}")),
        windows_text(&exact.stability_windows, 4)
    ))
}

fn main() -> anyhow::Result<()> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples/graphs");
    let header = "| topology | Kp | Kv | Theorem 2 τ* [s] | exact margin [s] | ω at crossing [rad/s] | τ* / exact | stability windows (τ) |\n|---|---|---|---|---|---|---|---|";
    println!("### The paper's Example 2 gains, Kp = 1.5, Kv = 3\n\n{header}");
    let mut graphs = Vec::new();
    for name in TOPOLOGIES {
        let g = Graph::from_path(root.join(format!("{name}.json")))?;
        println!("{}", row(name, &g, 1.5, 3.0)?);
        graphs.push((name, g));
    }
    let s = SearchSettings::default();
    println!(
        "\n### Gains designed for the largest Theorem 2 delay (`uuvlmi design`, box Kp, Kv ∈ [{}, {}], {}×{} grid + Nelder–Mead)\n\n{header}",
        s.bounds.kp.0, s.bounds.kp.1, s.grid, s.grid
    );
    for (name, g) in &graphs {
        // The search `uuvlmi design --criterion theorem2` runs (the requested tau does not
        // enter the objective).
        let options = DesignOptions { criterion: Some("theorem2".into()), ..DesignOptions::default() };
        let found = search(&DesignRequest::new(g.clone(), 0.1, &options)?, &|_| {})?;
        let b = found.best;
        if b.value.is_some() {
            println!("{}", row(name, g, b.kp, b.kv)?);
        } else {
            println!("| {name} | - | - | none in the box | - | - | - | - |");
        }
    }
    Ok(())
}
