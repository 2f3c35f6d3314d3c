//! `uuvlmi margin` with the Bessel–Legendre bound: the per-order array beside `exact` and
//! `theorem2`, ratios, `--order`, `--methods bessel-legendre`; the library is the second route.

use std::process::Command;

use serde_json::Value;
use uuvlmi::{BesselLegendre, Graph, LkfSettings};

use crate::common::example;

fn margin(args: &[&str]) -> (Option<i32>, Value) {
    let out = Command::new(env!("CARGO_BIN_EXE_uuvlmi")).arg("margin").args(args).output().unwrap();
    let v = serde_json::from_slice(&out.stdout).unwrap_or(Value::Null);
    (out.status.code(), v)
}

#[test]
fn default_reports_orders_0_to_3_below_exact() {
    for graph in ["graphs/path-end.json", "graphs/triangle-two.json"] {
        let (code, v) = margin(&["--graph", &example(graph), "--gains", &example("gains/paper-example2.json"), "--json"]);
        assert_eq!(code, Some(0), "{graph}");
        assert_eq!(v["methods"], serde_json::json!(["exact", "zero-exclusion", "theorem2", "bessel-legendre"]));
        let exact = v["max_tau"]["exact"].as_f64().unwrap();
        let bl = v["max_tau"]["bessel_legendre"].as_array().unwrap();
        let ratios = v["ratio_to_exact"]["bessel_legendre"].as_array().unwrap();
        assert_eq!(bl.len(), 4);
        let g = Graph::from_path(example(graph)).unwrap();
        let (_, lib) = BesselLegendre::tracking(&g, 1.5, 3.0, 3, &LkfSettings::default()).and_then(|bl| bl.hierarchy()).unwrap();
        for (k, h) in bl.iter().enumerate() {
            let h = h.as_f64().unwrap();
            assert!(h <= exact, "{graph} order {k}");
            assert_eq!(Some(h), lib[k].certified, "{graph} order {k}");
            assert!((ratios[k].as_f64().unwrap() - h / exact).abs() < 1e-12);
        }
        assert!(bl[3].as_f64().unwrap() / exact >= 0.99);
        // Theorem 2 (adaptive loop) stays far below; both are reported.
        if let Some(t2) = v["max_tau"]["theorem2"].as_f64() {
            assert!(t2 <= exact);
        }
        assert!(v["details"]["bessel_legendre"]["covers"].as_str().unwrap().contains("nominal"));
    }
}

#[test]
fn order_and_methods_select() {
    let (code, v) = margin(&[
        "--graph",
        &example("graphs/path-all.json"),
        "--gains",
        &example("gains/paper-example2.json"),
        "--methods",
        "bessel-legendre",
        "--order",
        "1",
        "--json",
    ]);
    assert_eq!(code, Some(0));
    assert_eq!(v["methods"], serde_json::json!(["bessel-legendre"]));
    assert_eq!(v["max_tau"]["bessel_legendre"].as_array().unwrap().len(), 2);
    // Without `exact` requested there is no ratio at the top level; the details still carry the
    // bracket used.
    assert!(v["ratio_to_exact"]["bessel_legendre"].as_array().unwrap().iter().all(Value::is_null));
    assert_eq!(v["details"]["bessel_legendre"]["orders"][1]["upper_kind"], "exact");
    let (code, _) =
        margin(&["--graph", &example("graphs/path-all.json"), "--gains", &example("gains/paper-example2.json"), "--order", "7"]);
    assert_eq!(code, Some(2));
}
