//! Designing gains from Rust, the way `uuvlmi design --graph … --tau 0.1` does: build a graph,
//! validate a request, call the library, print the outcome as the CLI would (human report), and
//! re-check the designed gains with another criterion.
//!
//! ```text
//! cargo run --release --example design_gains
//! ```

use uuvlmi::{
    app::check::{check, CheckRequest},
    app::design::{design, DesignOptions, DesignRequest},
    Graph, Render,
};

fn main() -> anyhow::Result<()> {
    // Three vehicles on a path; the two end vehicles see the target (b = 1).
    let graph = Graph::new(vec![vec![0.0, 1.0, 0.0], vec![1.0, 0.0, 1.0], vec![0.0, 1.0, 0.0]], vec![1.0, 0.0, 1.0])?;
    let options = DesignOptions { criterion: Some("bessel-legendre:2".into()), ..DesignOptions::default() };
    let request = DesignRequest::new(graph.clone(), 0.1, &options)?;
    let outcome = design(&request, &|_| {})?;
    print!("{}", outcome.human());

    // The designed gains file, checked again by the paper's Theorem 2 at the same delay.
    if let Some(gains) = outcome.gains {
        let report = check(&CheckRequest::new(graph, gains, "theorem2", Some(0.1))?)?;
        println!("Theorem 2 at tau = 0.1 for the designed gains: certified = {}", report.certified);
    }
    Ok(())
}
