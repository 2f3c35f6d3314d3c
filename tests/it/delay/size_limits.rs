//! Large graphs: the exact margin's witness check against the dense SVD it replaced (the second
//! route), and the size limits refused up front (exit 2 naming the limit; `margin`'s defaults skip
//! the method with the reason instead).

use uuvlmi::{
    app::margin::MarginRequest, tracking_exact_margin, tracking_exact_margin_checked, CrossingCheck, DelayError, Gains, Graph,
    DENSE_CHECK_MAX_N, MAX_UNEQUAL_INFORMED, TRACKING_MAX_N,
};

use crate::common::{self, example, temp_file, uuvlmi, Draws, EnsureInformed, GraphLaw, Pinning};

const TAG: &str = "size_limits";
const CROSSING_RESIDUAL_TOL: f64 = 1e-8;

/// A path on `n` vehicles with pinning weights `b`, as graph JSON.
fn path_json(b: &[f64]) -> String {
    graph_json(b, false)
}

/// A path, or (`cycle`) the path closed into a ring (bandwidth n − 1 in this order), as graph JSON.
fn graph_json(b: &[f64], cycle: bool) -> String {
    let n = b.len();
    let rows: Vec<String> = (0..n)
        .map(|i| {
            let row: Vec<&str> = (0..n).map(|j| if i.abs_diff(j) == 1 || (cycle && i.abs_diff(j) == n - 1) { "1" } else { "0" }).collect();
            format!("[{}]", row.join(","))
        })
        .collect();
    let b: Vec<String> = b.iter().map(|v| v.to_string()).collect();
    format!(r#"{{"adjacency": [{}], "informed": [{}]}}"#, rows.join(","), b.join(","))
}

/// A few informed vehicles with unequal weights on a sparse random graph of 301 vehicles (above
/// the size where the old dense check was the only one): the witness bound and the dense SVD
/// accept the same crossings (the sweep is shared, so bit for bit), and every witness bound is
/// at least σ_min (it bounds it from above; 1e-12 relative allows the SVD's own rounding) and
/// below the tolerance.
#[test]
fn witness_check_agrees_with_the_dense_svd_at_n_301() {
    let law = GraphLaw {
        vehicles: 301..=301,
        weights: 0.5..2.0,
        extra_edge: 0.01,
        informed: 0.01,
        pinning: Pinning::Uniform(0.3..3.0),
        ensure_informed: EnsureInformed::RandomAlways,
    };
    let graph = Draws::new(7).draw(common::connected_graph(law));
    let informed = graph.informed().iter().filter(|&&b| b > 0.0).count();
    assert!((2..=10).contains(&informed), "{informed} informed");
    assert!(graph.n() <= DENSE_CHECK_MAX_N);
    for (kp, kv) in [(1.5, 3.0), (0.5, 0.4)] {
        let witness = tracking_exact_margin_checked(&graph, kp, kv, CrossingCheck::Witness).unwrap();
        let svd = tracking_exact_margin_checked(&graph, kp, kv, CrossingCheck::Svd).unwrap();
        assert!(!witness.crossings.is_empty());
        assert_eq!(witness.margin, svd.margin);
        assert_eq!(witness.stability_windows, svd.stability_windows);
        assert_eq!(witness.crossings.len(), svd.crossings.len());
        for (w, s) in witness.crossings.iter().zip(&svd.crossings) {
            assert_eq!((w.omega, w.tau0, w.direction), (s.omega, s.tau0, s.direction));
            assert!(w.matrix_residual >= s.matrix_residual * (1.0 - 1e-12) - 1e-15, "{w:?} vs {s:?}");
            assert!(w.matrix_residual <= CROSSING_RESIDUAL_TOL && s.matrix_residual <= CROSSING_RESIDUAL_TOL, "{w:?} {s:?}");
        }
    }
}

/// The limits are refused before any decomposition, with typed errors naming the limit.
#[test]
fn library_refuses_beyond_the_limits() {
    let unequal: Vec<f64> = (0..=MAX_UNEQUAL_INFORMED).map(|i| 1.0 + (i % 2) as f64).collect();
    let graph = Graph::from_json_str(&path_json(&unequal)).unwrap();
    let e = tracking_exact_margin(&graph, 1.5, 3.0).unwrap_err();
    assert!(
        matches!(e, DelayError::TooManyInformed { informed, limit, .. } if informed == MAX_UNEQUAL_INFORMED + 1 && limit == MAX_UNEQUAL_INFORMED),
        "{e}"
    );
    // Zero exclusion stops earlier than the exact margin: above its own limit it is refused by
    // name, while the exact margin still takes the graph.
    let between: Vec<f64> = (0..=uuvlmi::ZERO_EXCLUSION_MAX_UNEQUAL_INFORMED).map(|i| 1.0 + (i % 2) as f64).collect();
    let between = Graph::from_json_str(&path_json(&between)).unwrap();
    let Err(e) = uuvlmi::ZeroExclusion::new(&between, 1.5, 3.0) else { panic!("zero exclusion accepted 101 unequal informed weights") };
    assert!(matches!(e, DelayError::TooManyInformed { limit, .. } if limit == uuvlmi::ZERO_EXCLUSION_MAX_UNEQUAL_INFORMED), "{e}");
    assert!(uuvlmi::app::margin::Method::Exact.size_limit_error(&between).is_none());
    assert!(uuvlmi::app::margin::Method::ZeroExclusion.size_limit_error(&between).is_some_and(|r| r.contains("--methods exact")));
    // The same size with one weight for everyone is the closed form per mode: no limit.
    let uniform = Graph::from_json_str(&path_json(&vec![2.0; MAX_UNEQUAL_INFORMED + 1])).unwrap();
    assert!(tracking_exact_margin(&uniform, 1.5, 3.0).unwrap().max_tau().is_some());

    let mut b = vec![0.0; TRACKING_MAX_N + 1];
    b[0] = 1.0;
    let graph = Graph::from_json_str(&path_json(&b)).unwrap();
    let e = uuvlmi::BesselLegendre::tracking(&graph, 1.5, 3.0, 2, &Default::default()).and_then(|bl| bl.max_delay()).unwrap_err();
    assert!(matches!(e, uuvlmi::LkfError::TooLarge { limit, .. } if limit == TRACKING_MAX_N), "{e}");
    let gains = Gains::from_path(example("gains/paper-example2.json")).unwrap();
    let request = MarginRequest::new::<&str>(graph, gains, None, None).unwrap();
    assert_eq!(request.skipped.len(), 1);
    assert_eq!(request.skipped[0].method.name(), "bessel-legendre");
}

fn refused(args: &[&str], needles: &[&str]) {
    let o = uuvlmi(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: stderr lacks {n:?}: {err}");
    }
}

/// Through the binary: an explicitly requested method over its limit, and `design`, are exit 2
/// with the limit named; `margin` with the default methods skips it with the reason and computes
/// the rest.
#[test]
fn binary_refuses_or_skips_beyond_the_limits() {
    let gains = example("gains/paper-example2.json");
    let mut b = vec![0.0; TRACKING_MAX_N + 1];
    b[0] = 1.0;
    b[5] = 2.0;
    let big = temp_file(TAG, "path-13.json", &path_json(&b));
    let limit = format!("exceeds the limit {TRACKING_MAX_N}");
    refused(&["margin", "--graph", &big, "--gains", &gains, "--methods", "bessel-legendre"], &[&limit]);
    refused(&["check", "--graph", &big, "--gains", &gains, "--criterion", "bessel-legendre", "--tau", "0.1"], &[&limit]);
    refused(
        &["design", "--graph", &big, "--tau", "0.1", "--criterion", "bessel-legendre"],
        &["--graph", &limit, "--criterion zero-exclusion"],
    );
    // Without a criterion, design picks the certificate that fits: zero exclusion above the limit.
    let o = uuvlmi(&["design", "--graph", &big, "--tau", "0.1", "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["criterion"], "zero-exclusion", "{v}");
    // `performance` above the functional's limit: the exact values, no certificates, said so.
    let o = uuvlmi(&["performance", "--graph", &big, "--gains", &gains, "--tau", "0.1", "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let g = uuvlmi::Graph::from_path(&big).unwrap();
    let exact = uuvlmi::tracking_decay_rate(&g, 1.5, 3.0, 0.1).unwrap().exact;
    assert_eq!(v["decay_rate"]["exact"].as_f64(), Some(exact), "{v}");
    assert!(v["notes"].as_array().unwrap().iter().any(|n| n.as_str().unwrap().contains("no certificates")), "{v}");

    let o = uuvlmi(&["margin", "--graph", &big, "--gains", &gains, "--json"]);
    assert!(matches!(o.status.code(), Some(0 | 1)), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["methods"], serde_json::json!(["exact", "zero-exclusion", "theorem2"]));
    assert_eq!(v["skipped"][0]["method"], "bessel-legendre");
    assert!(v["skipped"][0]["reason"].as_str().unwrap().contains(&limit));
    assert!(v["max_tau"]["exact"].is_number() && v["max_tau"].get("bessel_legendre").is_none(), "{v}");
    let human = uuvlmi(&["margin", "--graph", &big, "--gains", &gains]);
    assert!(String::from_utf8_lossy(&human.stdout).contains("bessel-legendre: skipped (default methods)"));

    let unequal: Vec<f64> = (0..=MAX_UNEQUAL_INFORMED).map(|i| 1.0 + (i % 2) as f64).collect();
    let many = temp_file(TAG, "path-101-unequal.json", &path_json(&unequal));
    let limit = format!("above the limit {MAX_UNEQUAL_INFORMED}");
    refused(&["margin", "--graph", &many, "--gains", &gains, "--methods", "exact"], &[&limit]);
    refused(&["design", "--graph", &many, "--tau", "0.1", "--criterion", "theorem2"], &["--graph", &limit]);
}

/// Theorem 2 beyond its limits (a ring of 31: bandwidth 30 in the file's order) is refused by
/// the library and the binary; a path of the same size (bandwidth 1) is not. When every default
/// method of `margin` is beyond its limit, `margin` is refused with every reason.
#[test]
fn theorem2_limits_depend_on_the_bandwidth() {
    use uuvlmi::theorem2::{size_check, Theorem2Error, MAX_N_ANY_STRUCTURE};
    let mut b = vec![0.0; MAX_N_ANY_STRUCTURE + 1];
    b[0] = 1.0;
    let ring = Graph::from_json_str(&graph_json(&b, true)).unwrap();
    let e = size_check(&ring).unwrap_err();
    assert!(
        matches!(e, Theorem2Error::TooLarge { n, bandwidth } if n == MAX_N_ANY_STRUCTURE + 1 && bandwidth == MAX_N_ANY_STRUCTURE),
        "{e}"
    );
    assert!(size_check(&Graph::from_json_str(&path_json(&b)).unwrap()).is_ok());

    let gains = example("gains/paper-example2.json");
    let ring_file = temp_file(TAG, "ring-31.json", &graph_json(&b, true));
    refused(&["margin", "--graph", &ring_file, "--gains", &gains, "--methods", "theorem2"], &["bandwidth 30", "exceeds the limits"]);
    refused(&["check", "--graph", &ring_file, "--gains", &gains, "--criterion", "theorem2", "--tau", "0.1"], &["bandwidth 30"]);
    refused(&["design", "--graph", &ring_file, "--tau", "0.1", "--criterion", "theorem2"], &["--graph", "bandwidth 30"]);

    let unequal: Vec<f64> = (0..=MAX_UNEQUAL_INFORMED).map(|i| 1.0 + (i % 2) as f64).collect();
    let hopeless = temp_file(TAG, "ring-101-unequal.json", &graph_json(&unequal, true));
    refused(
        &["margin", "--graph", &hopeless, "--gains", &gains],
        &["every method is beyond its size limit", "exact:", "theorem2:", "bessel-legendre:"],
    );
}
