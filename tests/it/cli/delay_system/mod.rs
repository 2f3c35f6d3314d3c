//! `uuvlmi delay-system` end to end: the shipped example systems, the JSON contract, exit codes.

/// Its Bessel–Legendre options.
mod bessel_legendre;

use std::f64::consts::PI;

use serde_json::Value;

use crate::common::{self, example, uuvlmi};

fn temp_file(name: &str, contents: &str) -> String {
    common::temp_file("delay_cli", name, contents)
}

fn json_of(output: &std::process::Output) -> Value {
    serde_json::from_slice(&output.stdout).expect("stdout is exactly one JSON object")
}

#[test]
fn textbook_json() {
    let out = uuvlmi(&["delay-system", "--system", &example("systems/textbook.json"), "--json"]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let v = json_of(&out);
    let tau = v["max_tau"]["exact"].as_f64().unwrap();
    // Hand route: the factor s + 0.9 + e^{−sh} crosses at ω = √0.19, h = arccos(−0.9)/ω.
    let omega = 0.19f64.sqrt();
    assert!((tau - (-0.9f64).acos() / omega).abs() < 1e-10, "{tau}");
    assert!((v["crossing_omega"].as_f64().unwrap() - omega).abs() < 1e-10);
    assert_eq!(v["stable_at_zero"], Value::Bool(true));
    let windows = v["stability_windows"].as_array().unwrap();
    assert_eq!(windows.len(), 1);
    assert_eq!(windows[0][0].as_f64(), Some(0.0));
    assert!((windows[0][1].as_f64().unwrap() - tau).abs() < 1e-12);
}

#[test]
fn scalar_human_output() {
    let out = uuvlmi(&["delay-system", "--system", &example("systems/scalar.json")]);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains(&format!("{:.9}", PI / 2.0)), "{text}");
    assert!(text.contains("stable"), "{text}");
}

#[test]
fn stable_for_all_delays_and_unstable_at_zero() {
    let all = temp_file("all.json", r#"{"a": [[-2]], "ad": [[1]]}"#);
    let v = json_of(&uuvlmi(&["delay-system", "--system", &all, "--json"]));
    assert_eq!(v["max_tau"]["exact"], Value::Null);
    assert_eq!(v["stable_for_all_delays"], Value::Bool(true));
    assert_eq!(v["stability_windows"][0][1], Value::Null);
    let unstable = temp_file("unstable.json", r#"{"a": [[1]], "ad": [[0.5]]}"#);
    let out = uuvlmi(&["delay-system", "--system", &unstable, "--json"]);
    assert_eq!(out.status.code(), Some(0));
    let v = json_of(&out);
    assert_eq!(v["stable_at_zero"], Value::Bool(false));
    assert_eq!(v["max_tau"]["exact"], Value::Null);
    assert_eq!(v["stability_windows"].as_array().unwrap().len(), 0);
}

#[test]
fn bad_input_exits_2_with_a_message() {
    let cases = [
        ("missing", "/nonexistent/system.json".to_string(), "cannot read"),
        ("unknown", temp_file("unknown.json", r#"{"a": [[0]], "ad": [[-1]], "h": 1}"#), "unknown field"),
        ("mismatch", temp_file("mismatch.json", r#"{"a": [[0]], "ad": [[-1, 0], [0, -1]]}"#), "same size"),
        ("ragged", temp_file("ragged.json", r#"{"a": [[0, 1], [1]], "ad": [[0, 0], [0, 0]]}"#), "row 1"),
        ("malformed", temp_file("malformed.json", "{"), "malformed"),
    ];
    for (what, path, message) in cases {
        let out = uuvlmi(&["delay-system", "--system", &path, "--json"]);
        assert_eq!(out.status.code(), Some(2), "{what}");
        assert!(out.stdout.is_empty(), "{what}: nothing on stdout");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(message), "{what}: {err}");
    }
}

/// The audit's panic: `--performance` at a delay far beyond what the discretization resolves
/// made `e^{−sτ}` overflow into an SVD of NaNs. It is now refused up front, naming tau and the
/// longest delay the analysis takes (exit 2, no panic), for every shipped system.
#[test]
fn performance_at_an_unresolvable_delay_is_refused_not_a_panic() {
    for system in ["oscillator-performance", "textbook", "scalar"] {
        for tau in ["1e6", "1e308"] {
            let path = example(&format!("systems/{system}.json"));
            let out = crate::common::uuvlmi(&["delay-system", "--system", &path, "--performance", "--tau", tau]);
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{system} at {tau}: {err}");
            assert!(err.contains("tau = ") && err.contains("too long") && !err.contains("panicked"), "{system}: {err}");
        }
    }
}
