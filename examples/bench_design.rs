//! Benchmark (release): a whole design (`uuvlmi::app::design::design`, what `uuvlmi design`
//! runs: the search, the gains completion, the re-check and the reported bounds) on every
//! shipped 3-vehicle graph (examples/graphs/*.json; target < 2 s), median of 5 runs each, with
//! the default criterion (`bessel-legendre:2` for τ > 0) unless a criterion or search is given:
//!
//! ```text
//! cargo run --release --example bench_design [-- [--criterion NAME] [--search full|screened]]
//! ```
//!
//! Printed beside the times: the search's evaluations, the criterion's certified delay τ*, the
//! exact margin and whether the requested τ = 0.1 is certified.

use std::path::PathBuf;
use std::time::Instant;

use uuvlmi::{
    app::design::{design, DesignOptions, DesignRequest, SearchMode},
    Graph,
};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn options_from_args() -> DesignOptions {
    let mut options = DesignOptions::default();
    let args: Vec<String> = std::env::args().skip(1).collect();
    for pair in args.chunks(2) {
        match (pair[0].as_str(), pair.get(1).map(String::as_str)) {
            ("--criterion", Some(c)) => options.criterion = Some(c.to_string()),
            ("--search", Some("full")) => options.search = Some(SearchMode::Full),
            ("--search", Some("screened")) => options.search = Some(SearchMode::Screened),
            (flag, value) => panic!("unknown argument {flag} {value:?}: use --criterion NAME, --search full|screened"),
        }
    }
    options
}

fn main() -> anyhow::Result<()> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let options = options_from_args();
    let mut graphs: Vec<PathBuf> = std::fs::read_dir(root.join("examples/graphs"))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    graphs.sort();
    let tau = 0.1;
    println!("design --tau {tau}, criterion {:?}, search {:?}", options.criterion, options.search);
    println!("{:<18} {:>10} {:>10} {:>12} {:>12} {:>12}  certified", "graph", "median s", "min s", "evaluations", "tau*", "exact");
    for path in graphs {
        let name = path.file_stem().unwrap_or_default().to_string_lossy().to_string();
        let graph = Graph::from_path(&path)?;
        let mut times = Vec::new();
        let mut last = None;
        for _ in 0..5 {
            let t = Instant::now();
            let request = DesignRequest::new(graph.clone(), tau, &options)?;
            last = Some(design(&request, &|_| {})?);
            times.push(t.elapsed().as_secs_f64());
        }
        let out = last.expect("five runs");
        let min = times.iter().copied().fold(f64::INFINITY, f64::min);
        println!(
            "{:<18} {:>10.3} {:>10.3} {:>12} {:>12.6} {:>12.6}  {}",
            name,
            median(times),
            min,
            out.search.evaluations,
            out.value.unwrap_or(f64::NAN),
            out.bounds.max_tau.exact.value().unwrap_or(f64::NAN),
            out.certified
        );
    }
    Ok(())
}
