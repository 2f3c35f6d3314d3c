//! `uuvlmi delay-system --order N` end to end: the Bessel–Legendre keys beside the exact margin,
//! the human table, exit codes, and the library route as the second computation.

use serde_json::Value;
use uuvlmi::{BesselLegendre, DelaySystem, LkfSettings, LkfSystem};

use crate::common::{self, example, uuvlmi};

fn temp_file(name: &str, contents: &str) -> String {
    common::temp_file("lkf_cli", name, contents)
}

#[test]
fn textbook_json_order_3() {
    let out = uuvlmi(&["delay-system", "--system", &example("systems/textbook.json"), "--order", "3", "--json"]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let exact = v["max_tau"]["exact"].as_f64().unwrap();
    let bl: Vec<f64> = v["max_tau"]["bessel_legendre"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert_eq!(bl.len(), 4);
    let ratios = v["ratio_to_exact"]["bessel_legendre"].as_array().unwrap();
    // The library computes the same numbers (same deterministic bisection).
    let system = DelaySystem::from_path(example("systems/textbook.json")).unwrap();
    let lib = BesselLegendre::new(&LkfSystem::full(&system), 3, &LkfSettings::default())
        .and_then(|bl| bl.hierarchy())
        .map(|(_, levels)| levels)
        .unwrap();
    for (order, h) in bl.iter().enumerate() {
        assert!(*h <= exact, "order {order}");
        assert!((ratios[order].as_f64().unwrap() - h / exact).abs() < 1e-12);
        assert!((lib[order].certified.unwrap() - h).abs() <= 1e-9 * exact, "order {order}: {h} vs {:?}", lib[order].certified);
        let detail = &v["bessel_legendre"][order];
        assert_eq!(detail["order"].as_u64(), Some(order as u64));
        assert_eq!(detail["upper_kind"], "exact");
        assert_eq!(detail["margin"].as_f64(), Some(1.0));
        assert_eq!(detail["rel_tol"].as_f64(), Some(1e-4));
    }
    assert!(bl.windows(2).all(|w| w[1] >= w[0]), "{bl:?}");
    // The existing keys stay.
    assert!(v["crossing_omega"].is_number() && v["stability_windows"].is_array());
}

#[test]
fn without_order_no_lkf_keys() {
    let out = uuvlmi(&["delay-system", "--system", &example("systems/scalar.json"), "--json"]);
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["max_tau"].get("bessel_legendre").is_none());
    assert!(v.get("bessel_legendre").is_none());
}

#[test]
fn human_table() {
    let out = uuvlmi(&["delay-system", "--system", &example("systems/scalar.json"), "--order", "1"]);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("Bessel-Legendre LKF certificates"), "{text}");
    assert!(text.contains("certified h") && text.contains("/ exact"), "{text}");
}

#[test]
fn unstable_at_zero_exits_1_with_message() {
    let path = temp_file("unstable.json", r#"{"a": [[1]], "ad": [[0.5]]}"#);
    let out = uuvlmi(&["delay-system", "--system", &path, "--order", "2", "--json"]);
    assert_eq!(out.status.code(), Some(1));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["max_tau"]["bessel_legendre"], serde_json::json!([null, null, null]));
    assert!(v["bessel_legendre"][2]["note"].as_str().unwrap().contains("not asymptotically stable"));
    let out = uuvlmi(&["delay-system", "--system", &path, "--order", "0"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8(out.stdout).unwrap().contains("not certified"));
}

#[test]
fn order_out_of_range_exits_2() {
    let out = uuvlmi(&["delay-system", "--system", &example("systems/scalar.json"), "--order", "4"]);
    assert_eq!(out.status.code(), Some(2));
    let out = uuvlmi(&["delay-system", "--system", &example("systems/scalar.json"), "--order", "1", "--lkf-margin", "0"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8(out.stderr).unwrap().contains("margin"));
}
