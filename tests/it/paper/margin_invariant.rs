//! Invariant: on random connected graphs and gains, the delay Theorem 2 certifies
//! (one SDP, verified by rebuilt matrices) never exceeds the exact delay margin of the nominal
//! loop (frequency sweep). A certified τ above the physical limit would be a bug in one of them.

use crate::common::{self, EnsureInformed, GraphLaw, Pinning};

use proptest::prelude::*;
use uuvlmi::{
    theorem2::{self, MaxDelayOptions},
    tracking_exact_margin, DelayMargin, Graph,
};

/// A random connected weighted graph on 2 to 6 vehicles: a random spanning tree, extra edges,
/// weights in [0.5, 1.5], each vehicle pinned with probability 0.4 (weight in [0.5, 1.5]), and
/// one vehicle that is always informed.
fn random_graph() -> impl Strategy<Value = Graph> {
    common::connected_graph(GraphLaw {
        vehicles: 2..=6,
        weights: 0.5..1.5,
        extra_edge: 0.3,
        informed: 0.4,
        pinning: Pinning::Uniform(0.5..1.5),
        ensure_informed: EnsureInformed::RandomAlways,
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, ..common::proptest_config() })]

    #[test]
    fn theorem2_never_exceeds_the_exact_margin(g in random_graph(), kp in 0.2f64..5.0, kv in 0.2f64..6.0) {
        let exact = tracking_exact_margin(&g, kp, kv).unwrap();
        // Connected with an informed vehicle: H ≻ 0, so the loop is stable at τ = 0.
        prop_assert!(exact.stable_at_zero);
        let t2 = theorem2::max_delay(&g, kp, kv, 2.0, &MaxDelayOptions::default()).unwrap();
        eprintln!("n = {}, Kp = {kp:.3}, Kv = {kv:.3}: Theorem 2 {:?}, exact {:?}", g.n(), t2.tau, exact.max_tau());
        if let Some(t) = t2.tau {
            prop_assert!(t2.conditions.iter().all(|c| c.satisfied));
            match exact.margin {
                DelayMargin::Finite { tau, .. } => prop_assert!(t <= tau, "Theorem 2 certifies {} above the exact margin {}", t, tau),
                DelayMargin::StableForAllDelays => {}
                DelayMargin::UnstableAtZero => prop_assert!(false, "certified a delay for a loop unstable at 0"),
            }
        }
    }
}
