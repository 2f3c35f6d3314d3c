//! Falsification of the time-varying delay certificates (`src/falsify/delay_range.rs`) on the textbook
//! system: the search at 0.95 of the certified bound and the smallest counterexample above it,
//! with wall times (`cargo run --release --example bench_falsify`).

use std::time::Instant;

use uuvlmi::{
    certificate_gap, exact_delay_margin, falsify, max_certified_range_end, DelayRange, DelaySystem, FalsifySettings, LkfSystem, RateBound,
    TvdSettings,
};

fn main() {
    let textbook = DelaySystem::from_rows(&[vec![-2.0, 0.0], vec![0.0, -0.9]], &[vec![-1.0, 0.0], vec![-1.0, -1.0]]).unwrap();
    let exact = exact_delay_margin(&textbook).unwrap().max_tau().unwrap();
    let settings = FalsifySettings::default();
    for rate in [RateBound::Bounded(0.0), RateBound::Bounded(0.5), RateBound::Bounded(0.9), RateBound::Unknown] {
        let certified =
            max_certified_range_end(&LkfSystem::full(&textbook), 1, 0.0, rate, exact, &TvdSettings::default()).unwrap().certified.unwrap();
        let t0 = Instant::now();
        let below = falsify(&textbook, &DelayRange::new(0.0, 0.95 * certified, rate).unwrap(), &settings).unwrap();
        let t_below = t0.elapsed().as_secs_f64();
        let gap = certificate_gap(&textbook, 0.0, rate, certified, 0.95, 1.2 * exact, 24, &settings).unwrap();
        println!(
            "{:?}: certified {certified:.4}; at 0.95x max growth {:.2e} ({} sims, {t_below:.2} s); smallest counterexample {:?} ({:?}), total {:.1} s",
            rate, below.max_growth, below.simulations, gap.smallest_counterexample, gap.counterexample.map(|c| (c.max_growth, c.worst)), t0.elapsed().as_secs_f64()
        );
    }
}
