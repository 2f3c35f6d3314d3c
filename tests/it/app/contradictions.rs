//! A certificate on the wrong side of the exact value is said, not printed as two facts: the
//! pure checks on planted numbers, and real runs that must show none.

use uuvlmi::app::margin::{contradictions, margin, MarginRequest, MaxTau, MethodValue, CONTRADICTION_SLACK};

#[test]
fn a_certificate_above_the_exact_margin_is_a_contradiction() {
    let max_tau = MaxTau {
        exact: MethodValue::Value(1.0),
        theorem2: MethodValue::Value(0.5),
        // Order 1 within the slack (rounding), order 2 beyond it.
        bessel_legendre: Some(vec![Some(0.9), Some(1.0 + 0.5 * CONTRADICTION_SLACK), Some(1.01)]),
        adaptive: MethodValue::NoValue,
        ..MaxTau::default()
    };
    let found = contradictions(&max_tau);
    assert_eq!(found.len(), 1, "{found:?}");
    assert!(found[0].starts_with("CONTRADICTION: bessel-legendre order 2") && found[0].contains("1.01"), "{}", found[0]);
    // Without an exact margin there is nothing to compare.
    assert!(contradictions(&MaxTau { exact: MethodValue::NoValue, ..max_tau.clone() }).is_empty());
    assert!(contradictions(&MaxTau { envelope: MethodValue::Value(2.0), ..max_tau }).iter().any(|c| c.contains("envelope")));
}

#[test]
fn the_shipped_gains_show_no_contradiction() {
    for (graph, gains) in [("path-ends", "paper-example2"), ("path-end", "paper-example2"), ("path-ends", "designed-path-ends-tau0.1")] {
        let g = uuvlmi::Graph::from_path(crate::common::example(&format!("graphs/{graph}.json"))).unwrap();
        let k = uuvlmi::Gains::from_path(crate::common::example(&format!("gains/{gains}.json"))).unwrap();
        let request = MarginRequest::new(g, k, Some(&["exact", "theorem2", "bessel-legendre"]), Some(1)).unwrap();
        let out = margin(&request).unwrap();
        assert!(out.bounds.max_tau.exact.value().is_some(), "{graph}");
        assert!(out.bounds.contradictions.is_empty(), "{graph}, {gains}: {:?}", out.bounds.contradictions);
    }
}
