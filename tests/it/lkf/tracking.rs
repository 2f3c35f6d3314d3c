//! The Bessel–Legendre hierarchy on the nominal tracking loop (paper (31)/(33) with W̃ = 0):
//! the factorization of the delayed term is exact, the certified delay stays below the loop's
//! exact margin (src/delay, n×n reduction), it does not decrease with the order, the certificate
//! passes an independent dense re-assembly, and the factored and full functionals agree in
//! ordering with the exact bound.

use crate::common::{self, lambda_max, lambda_min};
use crate::lkf_common::rebuild;

use uuvlmi::{exact_delay_margin, tracking_delay_system, tracking_exact_margin, BesselLegendre, Graph, LkfSettings, LkfSystem};

const KP: f64 = 1.5;
const KV: f64 = 3.0;

fn graphs() -> Vec<(String, Graph)> {
    common::shipped_topologies()
}

#[test]
fn factorization_is_exact() {
    for (name, graph) in graphs() {
        let full = tracking_delay_system(&graph, KP, KV).unwrap();
        let f = LkfSystem::tracking(&graph, KP, KV).unwrap();
        assert_eq!(&f.bd * &f.c, full.ad, "{name}");
        assert_eq!(f.a, full.a, "{name}");
        assert_eq!(f.delayed_dim(), graph.informed().iter().filter(|&&b| b > 0.0).count());
    }
}

#[test]
fn shipped_topologies_below_exact_and_close() {
    let settings = LkfSettings::default();
    for (name, graph) in graphs() {
        let (report, levels) = BesselLegendre::tracking(&graph, KP, KV, 3, &settings).and_then(|bl| bl.hierarchy()).unwrap();
        let exact = report.max_tau().unwrap();
        // The two exact routes of src/delay agree (2n generic sweep vs n×n reduction).
        let generic = exact_delay_margin(&tracking_delay_system(&graph, KP, KV).unwrap()).unwrap().max_tau().unwrap();
        assert!((generic - exact).abs() <= 1e-8 * exact, "{name}: {generic} vs {exact}");
        let hs: Vec<f64> = levels.iter().map(|m| m.certified.unwrap_or(0.0)).collect();
        for (order, &h) in hs.iter().enumerate() {
            assert!(h <= exact, "{name} order {order}: {h} above the exact margin {exact}");
        }
        assert!(hs.windows(2).all(|w| w[1] >= w[0]), "{name}: {hs:?}");
        assert!(hs[3] / exact >= 0.99, "{name}: ratio at order 3 = {}", hs[3] / exact);
    }
}

#[test]
fn certificate_rechecked_by_independent_assembly() {
    let settings = LkfSettings::default();
    for (name, graph) in graphs().into_iter().take(3) {
        let exact = tracking_exact_margin(&graph, KP, KV).unwrap().max_tau().unwrap();
        let system = LkfSystem::tracking(&graph, KP, KV).unwrap();
        let h = 0.99 * exact;
        let check = BesselLegendre::new(&system, 3, &settings).and_then(|bl| bl.check(h)).unwrap();
        assert!(check.certified, "{name}: {}", check.solution.summary());
        let (p, s, r) =
            (check.solution.symmetric(&check.vars.p), check.solution.symmetric(&check.vars.s), check.solution.symmetric(&check.vars.r));
        let (phi, pos) = rebuild(&system.a, &system.bd, &system.c, 3, h, &p, &s, &r);
        let tol = 1e-6 * phi.abs().max().max(pos.abs().max()).max(1.0);
        assert!(lambda_max(&phi) <= -check.margin + tol, "{name}: {}", lambda_max(&phi));
        assert!(lambda_min(&pos) >= check.margin - tol, "{name}: {}", lambda_min(&pos));
        assert!(lambda_min(&s) >= check.margin - tol && lambda_min(&r) >= check.margin - tol);
        // And above the exact margin nothing is certified.
        assert!(!BesselLegendre::new(&system, 3, &settings).and_then(|bl| bl.check(1.01 * exact)).unwrap().certified, "{name}");
    }
}

#[test]
fn full_functional_also_below_exact() {
    // The full-state functional (C = I) on one topology: below the exact margin, non-decreasing.
    let (_, graph) = graphs().into_iter().find(|(n, _)| n == "path-end").unwrap();
    let report = tracking_exact_margin(&graph, KP, KV).unwrap();
    let exact = report.max_tau().unwrap();
    let full = LkfSystem::full(&tracking_delay_system(&graph, KP, KV).unwrap());
    let levels = BesselLegendre::new(&full, 2, &LkfSettings::default()).and_then(|bl| bl.hierarchy_with_margin(&report.margin)).unwrap();
    let hs: Vec<f64> = levels.iter().map(|m| m.certified.unwrap()).collect();
    assert!(hs.iter().all(|&h| h <= exact) && hs.windows(2).all(|w| w[1] >= w[0]), "{hs:?} vs {exact}");
    assert!(hs[2] / exact >= 0.99, "{hs:?}");
}
