//! The order-N LMI near the largest certified delay, with and without balancing: for each
//! delay the lmi verdict, Clarabel's status, and the proved worst margin on the user's data.
//!
//! Run: `cargo run --release --example lkf_balance_probe -- system.json order h1 h2 ... [--margin eps]`.

use uuvlmi::{BesselLegendre, DelaySystem, LkfSettings, LkfSystem, TimeScale};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let system = DelaySystem::from_path(&args[0]).expect("system file");
    let order: usize = args[1].parse().expect("order");
    let mut margin = 1.0;
    let mut hs = Vec::new();
    let mut it = args[2..].iter();
    while let Some(a) = it.next() {
        if a == "--margin" {
            margin = it.next().expect("margin value").parse().expect("margin");
        } else {
            hs.push(a.parse::<f64>().expect("delay"));
        }
    }
    let lkf = LkfSystem::full(&system);
    for h in hs {
        for (balance, time_scale) in [(false, TimeScale::Delay), (true, TimeScale::Rate), (true, TimeScale::Delay)] {
            let settings = LkfSettings { margin, balance, time_scale, ..LkfSettings::default() };
            let c = BesselLegendre::new(&lkf, order, &settings).and_then(|bl| bl.check(h)).expect("check");
            let inner = c.balanced.as_ref().map(|b| format!(" balanced verdict {}", b.verdict)).unwrap_or_default();
            println!(
                "h = {h:.7} balance {balance:<5} {time_scale:?}: verdict {:<9} status {:<14} worst margin {:.3e} iters {}{inner}",
                c.verdict.to_string(),
                c.solution.status.to_string(),
                c.worst_margin,
                c.solution.iterations
            );
        }
    }
}
