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

/// `design` holds the designed τ* against the exact margin of the designed gains, like its
/// bounds: none is above it here, and the second route (the spectral discretization of the
/// designed loop) finds the loop stable at τ*, for the performance objective and for the delay
/// objective.
#[test]
fn designed_delays_show_no_contradiction_and_are_stable() {
    use uuvlmi::app::design::{design, DesignObjective, DesignOptions, DesignRequest};
    let g = uuvlmi::Graph::from_path(crate::common::example("graphs/path-ends.json")).unwrap();
    let runs = [
        (0.1, DesignOptions { grid: 4, starts: 1, ..DesignOptions::default() }),
        (
            0.05,
            DesignOptions {
                grid: 3,
                starts: 1,
                criterion: Some("bessel-legendre:1".into()),
                objective: Some(DesignObjective::Delay),
                ..DesignOptions::default()
            },
        ),
    ];
    for (tau, options) in runs {
        let out = design(&DesignRequest::new(g.clone(), tau, &options).unwrap(), &|_| {}).unwrap();
        assert!(out.bounds.contradictions.is_empty(), "tau = {tau}: {:?}", out.bounds.contradictions);
        assert!(out.performance.as_ref().is_none_or(|p| p.contradictions.is_empty()), "tau = {tau}");
        let (gains, tau_star) = (out.gains.unwrap(), out.value.unwrap());
        assert!(tau_star <= out.bounds.max_tau.exact.value().unwrap(), "tau = {tau}");
        let system = uuvlmi::tracking_delay_system(&g, gains.kp, gains.kv).unwrap();
        let abscissa = uuvlmi::spectral_abscissa(&system, tau_star, 64).unwrap();
        assert!(abscissa < 0.0, "tau = {tau}: the designed loop at tau* = {tau_star} has abscissa {abscissa}");
    }
}
