//! Bessel–Legendre hierarchy: timing of the maximum-certified-delay bisection per order.
//!
//! Run: `cargo run --release --example bench_lkf [-- system.json ...]` (default: the shipped
//! textbook and scalar systems). Each order is bisected from 0 on `(0, exact margin]` with
//! relative tolerance 1e-4, `runs` times; the median wall time and the time of one solve are
//! printed.

use std::time::Instant;

use uuvlmi::{exact_delay_margin, BesselLegendre, DelaySystem, LkfSettings, LkfSystem, UpperBracket};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn main() {
    let mut paths: Vec<String> = std::env::args().skip(1).collect();
    if paths.is_empty() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/systems");
        paths = vec![format!("{dir}/textbook.json"), format!("{dir}/scalar.json")];
    }
    let settings = LkfSettings::default();
    let runs = 5;
    for path in paths {
        let system = DelaySystem::from_path(&path).expect("system file");
        let exact = exact_delay_margin(&system).expect("exact margin").max_tau().expect("finite exact margin");
        let lkf = LkfSystem::full(&system);
        println!("{path}: n = {}, exact margin {exact:.6}", system.dim());
        for order in 0..=3 {
            let mut times = Vec::new();
            let mut last = None;
            for _ in 0..runs {
                let t0 = Instant::now();
                let m =
                    BesselLegendre::new(&lkf, order, &settings).and_then(|bl| bl.max_delay_in(UpperBracket::Exact(exact), None)).unwrap();
                times.push(t0.elapsed().as_secs_f64());
                last = Some(m);
            }
            let m = last.unwrap();
            let t = median(times);
            println!(
                "  order {order}: certified h = {:>10.6} (ratio {:.6}), {} solves, median {:.4} s ({:.2} ms/solve)",
                m.certified.unwrap_or(f64::NAN),
                m.ratio_to_exact().unwrap_or(f64::NAN),
                m.tested.len(),
                t,
                1e3 * t / m.tested.len() as f64
            );
        }
    }
}
