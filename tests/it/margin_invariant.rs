//! Invariant of issue 5: on random connected graphs and gains, the delay Theorem 2 certifies
//! (one SDP, verified by rebuilt matrices) never exceeds the exact delay margin of the nominal
//! loop (frequency sweep). A certified τ above the physical limit would be a bug in one of them.

use crate::common;

use proptest::prelude::*;
use uuvlmi::delay::{tracking_exact_margin, DelayMargin};
use uuvlmi::theorem2::{self, MaxDelayOptions};
use uuvlmi::Graph;

/// Raw material of a connected weighted graph on n vehicles: for each vehicle i ≥ 1 a tree
/// parent (a fraction of i) and its edge weight, a chance and a weight per vertex pair for
/// extra edges, per-vehicle pinning (chance, weight), and one vehicle that is always informed.
type GraphParts = (usize, Vec<(f64, f64)>, Vec<(f64, f64)>, Vec<(f64, f64)>, f64);

fn graph_parts() -> impl Strategy<Value = GraphParts> {
    (2usize..=6).prop_flat_map(|n| {
        let w = || (0.0f64..1.0, 0.5f64..1.5);
        (
            Just(n),
            prop::collection::vec(w(), n - 1),
            prop::collection::vec(w(), n * (n - 1) / 2),
            prop::collection::vec(w(), n),
            0.0f64..1.0,
        )
    })
}

fn build_graph((n, tree, extra, pins, always): &GraphParts) -> Graph {
    let n = *n;
    let mut a = vec![vec![0.0; n]; n];
    for (k, &(u, w)) in tree.iter().enumerate() {
        let (i, j) = (k + 1, (u * (k + 1) as f64) as usize);
        a[i][j] = w;
        a[j][i] = w;
    }
    let pairs = (0..n).flat_map(|i| (0..i).map(move |j| (i, j)));
    for ((i, j), &(u, w)) in pairs.zip(extra) {
        if a[i][j] == 0.0 && u < 0.3 {
            a[i][j] = w;
            a[j][i] = w;
        }
    }
    let mut informed: Vec<f64> = pins.iter().map(|&(u, w)| if u < 0.4 { w } else { 0.0 }).collect();
    informed[((always * n as f64) as usize).min(n - 1)] = 1.0;
    Graph::new(a, informed).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, ..common::proptest_config() })]

    #[test]
    fn theorem2_never_exceeds_the_exact_margin(parts in graph_parts(), kp in 0.2f64..5.0, kv in 0.2f64..6.0) {
        let g = build_graph(&parts);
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
