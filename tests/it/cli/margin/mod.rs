//! `uuvlmi margin` end to end: JSON contract, human table, exit codes, input errors.

/// Its Bessel–Legendre options.
mod bessel_legendre;

use uuvlmi::{
    theorem2::{self, MaxDelayOptions},
    Graph,
};

use crate::common::{self, bin, example};

fn tmp_file(name: &str, text: &str) -> std::path::PathBuf {
    common::temp_file("cli_margin", name, text).into()
}

#[test]
fn json_reports_the_theorem2_bound_and_it_matches_the_library() {
    let out = bin()
        .args(["margin", "--graph", &example("graphs/path-all.json"), "--gains", &example("gains/paper-example2.json"), "--json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("exactly one JSON object on stdout");
    let tau = v["max_tau"]["theorem2"].as_f64().expect("a number");
    let g = Graph::from_path(example("graphs/path-all.json")).unwrap();
    let lib = theorem2::max_delay(&g, 1.5, 3.0, 2.0, &MaxDelayOptions::default()).unwrap();
    assert_eq!(Some(tau), lib.tau);
    // Second route: the bisection brackets the same value.
    let bis = theorem2::bisect_max_delay(&g, 1.5, 3.0, 1e-4, &MaxDelayOptions::default()).unwrap();
    assert!(tau >= bis.tau.unwrap() * (1.0 - 2e-4) && tau <= bis.tau_infeasible.unwrap() * (1.0 + 2e-4));
    let d = &v["details"]["theorem2"];
    assert_eq!(d["certified"], true);
    assert!(d["rho1_needed"].as_f64().unwrap() > 0.0);
    assert!(d["rho1_needed_at_gains_r"].as_f64().is_some(), "the gains give r = 0.1");
    assert_eq!(d["conditions"].as_array().unwrap().len(), 4);
    assert!(d["conditions"].as_array().unwrap().iter().all(|c| c["max_eig"].as_f64().unwrap() < 0.0));
    assert_eq!(v["methods"], serde_json::json!(["exact", "zero-exclusion", "theorem2", "bessel-legendre"]), "default: every method");
}

#[test]
fn json_reports_exact_margin_windows_and_ratio() {
    let out = bin()
        .args(["margin", "--graph", &example("graphs/path-end.json"), "--gains", &example("gains/paper-example2.json"), "--json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let g = Graph::from_path(example("graphs/path-end.json")).unwrap();
    let lib = uuvlmi::tracking_exact_margin(&g, 1.5, 3.0).unwrap();
    let exact = v["max_tau"]["exact"].as_f64().expect("a finite exact margin");
    assert_eq!(Some(exact), lib.max_tau());
    assert_eq!(v["crossing_omega"].as_f64(), lib.crossing_omega());
    // Second route for the exact margin: the rightmost root by spectral discretization of the
    // generator is in the left half-plane just below it and in the right half-plane just above.
    let sys = uuvlmi::tracking_delay_system(&g, 1.5, 3.0).unwrap();
    assert!(uuvlmi::spectral_abscissa(&sys, 0.98 * exact, 24).unwrap() < 0.0);
    assert!(uuvlmi::spectral_abscissa(&sys, 1.02 * exact, 24).unwrap() > 0.0);
    // Windows: the first starts at 0 and ends at the margin.
    let w = v["stability_windows"].as_array().expect("windows");
    assert_eq!(w[0][0].as_f64(), Some(0.0));
    assert_eq!(w[0][1].as_f64(), Some(exact));
    match v["max_tau"]["theorem2"].as_f64() {
        Some(t2) => {
            assert!(t2 <= exact, "Theorem 2 {t2} above the exact margin {exact}");
            let ratio = v["ratio_to_exact"]["theorem2"].as_f64().unwrap();
            assert!((ratio - t2 / exact).abs() <= 1e-15 * ratio.abs().max(1.0));
        }
        None => assert!(v["ratio_to_exact"]["theorem2"].is_null()),
    }
    assert_eq!(v["details"]["exact"]["margin"], "finite");
}

#[test]
fn exact_alone_skips_the_sdp() {
    let out = bin()
        .args([
            "margin",
            "--graph",
            &example("graphs/triangle-one.json"),
            "--gains",
            &example("gains/paper-example2.json"),
            "--methods",
            "exact",
            "--json",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["methods"], serde_json::json!(["exact"]));
    assert!(v["max_tau"]["exact"].as_f64().is_some());
    assert!(v["max_tau"].get("theorem2").is_none() && v["details"].get("theorem2").is_none());
    assert_eq!(v["ratio_to_exact"], serde_json::json!({}));
}

#[test]
fn human_table_by_default_and_explicit_method_list() {
    let out = bin()
        .args([
            "margin",
            "--graph",
            &example("graphs/triangle-all.json"),
            "--gains",
            &example("gains/paper-example2.json"),
            "--methods",
            "theorem2",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("theorem2") && text.contains("certified") && text.contains("max tau"), "{text}");
    assert!(!text.lines().any(|l| l.trim_start().starts_with("exact")), "only the requested method: {text}");
    let out = bin()
        .args(["margin", "--graph", &example("graphs/triangle-all.json"), "--gains", &example("gains/paper-example2.json")])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("exact") && text.contains("/ exact") && text.contains("stability windows"), "{text}");
}

#[test]
fn unknown_method_is_an_error_listing_the_valid_ones() {
    let out = bin()
        .args([
            "margin",
            "--graph",
            &example("graphs/path-all.json"),
            "--gains",
            &example("gains/paper-example2.json"),
            "--methods",
            "theorem2,bogus",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bogus") && err.contains("valid methods: exact, zero-exclusion, theorem2, bessel-legendre"), "{err}");
}

#[test]
fn bad_input_files_exit_2() {
    let bad = tmp_file("asym.json", r#"{"adjacency": [[0,1],[0,0]], "informed": [1,0]}"#);
    let out = bin().args(["margin", "--graph", bad.to_str().unwrap(), "--gains", &example("gains/paper-example2.json")]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let out = bin().args(["margin", "--graph", &example("graphs/path-all.json"), "--gains", "/nonexistent.json"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn no_certified_delay_exits_1_with_a_reason() {
    // A 12-vehicle path informed at one end: λ(H) spreads so far (λ_min(H) = 2 − 2cos(π/25) ≈ 0.016) that no
    // common P' satisfies the delay-free part of C1 (the library decides; the CLI must agree).
    let n = 12;
    let adj: Vec<Vec<f64>> = (0..n).map(|i: usize| (0..n).map(|j: usize| if i.abs_diff(j) == 1 { 1.0 } else { 0.0 }).collect()).collect();
    let informed: Vec<f64> = (0..n).map(|i| if i == 0 { 1.0 } else { 0.0 }).collect();
    let g = Graph::new(adj.clone(), informed.clone()).unwrap();
    let lib = theorem2::max_delay(&g, 1.5, 3.0, 2.0, &MaxDelayOptions::default()).unwrap();
    assert_eq!(lib.tau, None, "this graph must be one where Theorem 2 certifies nothing: {:?}", lib.notes);
    let gf = tmp_file("path12.json", &serde_json::json!({"adjacency": adj, "informed": informed}).to_string());
    let out = bin()
        .args(["margin", "--graph", gf.to_str().unwrap(), "--gains", &example("gains/paper-example2.json"), "--json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["max_tau"]["theorem2"].is_null());
    let notes = v["details"]["theorem2"]["notes"].to_string();
    assert!(notes.contains("no tau > 0"), "{notes}");
}

#[test]
fn envelope_method_reports_each_tested_delay_with_its_failing_constraint() {
    // The shipped nominal BlueROV2 scenario: at its own delay (1 s) the envelope certificate is
    // refused by the thrust limit (the library says the same at that delay).
    let scenario = example("scenarios/real-vehicle/nominal.json");
    let s = uuvlmi::Scenario::from_path(&scenario).unwrap();
    let gains = tmp_file("nominal-gains.json", &serde_json::to_string(&s.gains).unwrap());
    let args = ["margin", "--graph", &example("graphs/path-ends.json"), "--gains", gains.to_str().unwrap(), "--json"];
    let out = bin().args(args).args(["--methods", "exact,envelope", "--scenario", &scenario]).output().unwrap();
    assert_eq!(out.status.code(), Some(1), "no tested delay certified: {}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["max_tau"]["envelope"].is_null() && v["max_tau"]["exact"].as_f64().is_some(), "{v}");
    let tested = v["details"]["envelope"]["tested"].as_array().unwrap();
    let own = tested.iter().find(|t| t["tau"].as_f64() == Some(s.tau)).expect("the scenario's own delay is tested");
    assert_eq!(own["failed"], "thrust");
    let request = uuvlmi::app::envelope::EnvelopeRequest::new((s.clone(), "lib".into()), None, None, None, None).unwrap();
    let lib = uuvlmi::app::envelope::check_envelope(&request).unwrap().certificate;
    assert_eq!(lib.failed, Some(uuvlmi::Failure::Thrust));
    // The method needs the scenario, and the scenario needs the method (exit 2, named).
    for extra in [&["--methods", "envelope"][..], &["--scenario", &scenario][..]] {
        let out = bin().args(args).args(extra).output().unwrap();
        assert_eq!(out.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&out.stderr).contains("scenario"), "{}", String::from_utf8_lossy(&out.stderr));
    }
}
