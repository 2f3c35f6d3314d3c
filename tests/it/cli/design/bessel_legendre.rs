//! `uuvlmi design --criterion bessel-legendre[:N]`: the designed gains' LKF certificate, re-checked
//! by the library; the exact margin bounds it; Theorem 2's number still reported; errors.

use std::process::Command;

use serde_json::Value;
use uuvlmi::{tracking_exact_margin, BesselLegendre, Graph, LkfSettings};

use crate::common::example;

fn design(args: &[&str]) -> (Option<i32>, Value, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_uuvlmi")).arg("design").args(args).args(["--objective", "delay"]).output().unwrap();
    let v = serde_json::from_slice(&out.stdout).unwrap_or(Value::Null);
    (out.status.code(), v, String::from_utf8_lossy(&out.stderr).to_string())
}

const SMALL_BOX: [&str; 8] = ["--kp-range", "0.5:4", "--kv-range", "0.5:4", "--grid", "4", "--starts", "1"];

#[test]
fn designed_gains_are_lkf_certified_below_the_exact_margin() {
    let graph = example("graphs/path-ends.json");
    let mut args = vec!["--graph", graph.as_str(), "--tau", "0.5", "--criterion", "bessel-legendre:1", "--json"];
    args.extend(SMALL_BOX);
    let (code, v, err) = design(&args);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(v["criterion"], "bessel-legendre:1");
    assert_eq!(v["certified"], true);
    let (kp, kv) = (v["gains"]["kp"].as_f64().unwrap(), v["gains"]["kv"].as_f64().unwrap());
    let g = Graph::from_path(&graph).unwrap();
    // Second route: the library at the designed gains.
    let tau_star = v["tau_star"].as_f64().unwrap();
    let lib = BesselLegendre::tracking(&g, kp, kv, 1, &LkfSettings::default()).and_then(|bl| bl.max_delay()).unwrap();
    assert_eq!(lib.certified, Some(tau_star));
    let exact = tracking_exact_margin(&g, kp, kv).unwrap().max_tau().unwrap();
    assert_eq!(v["max_tau"]["exact"].as_f64(), Some(exact));
    assert!(tau_star <= exact && tau_star >= 0.5);
    let check = BesselLegendre::tracking(&g, kp, kv, 1, &LkfSettings::default()).and_then(|bl| bl.check(0.5)).unwrap();
    assert!(check.certified);
    assert_eq!(v["certificate"]["certified"], true);
    assert!(v["certificate"]["conditions"].as_array().unwrap().iter().all(|l| l["max_eig"].as_f64().unwrap() < 0.0));
    // Reported beside it: the hierarchy of orders 0..1 and Theorem 2 (adaptive loop).
    assert_eq!(v["max_tau"]["bessel_legendre"].as_array().unwrap().len(), 2);
    assert!(v["max_tau"].get("theorem2").is_some());
    let notes = v["notes"].to_string();
    assert!(notes.contains("NOMINAL loop") && notes.contains("adaptive loop"), "{notes}");
}

#[test]
fn beyond_reach_exits_1_and_bad_uses_exit_2() {
    let graph = example("graphs/path-all.json");
    let mut args = vec!["--graph", graph.as_str(), "--tau", "50", "--criterion", "bessel-legendre:0", "--json"];
    args.extend(SMALL_BOX);
    let (code, v, _) = design(&args);
    assert_eq!(code, Some(1));
    assert_eq!(v["certified"], false);
    assert!(v["notes"].to_string().contains("NOT CERTIFIED"));
    for (bad, msg) in [
        (vec!["--tau", "0.1", "--criterion", "bessel-legendre:4"], "order"),
        (vec!["--tau", "0", "--criterion", "bessel-legendre"], "tau > 0"),
    ] {
        let mut a = vec!["--graph", graph.as_str()];
        a.extend(bad);
        let (code, _, err) = design(&a);
        assert_eq!(code, Some(2), "{a:?}");
        assert!(err.contains(msg), "{err}");
    }
}

/// For tau > 0 the default criterion is the strongest certificate (order 2); the written gains
/// carry Theorem 2's r, rho1 when Theorem 2 certifies them, so `check --theorem 2` (a second
/// route) certifies the file below Theorem 2's own tau*; `--validate` simulates the nominal
/// loop the LKF covers (known target acceleration) and it converges.
#[test]
fn default_criterion_for_a_delay_is_bessel_legendre_and_validates_by_simulation() {
    let graph = example("graphs/path-ends.json");
    let out_file = std::env::temp_dir().join(format!("uuvlmi-lkf-default-{}.json", std::process::id()));
    let mut args = vec!["--graph", graph.as_str(), "--tau", "0.1", "--validate", "--json", "--out", out_file.to_str().unwrap()];
    args.extend(SMALL_BOX);
    let (code, v, err) = design(&args);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(v["criterion"], "bessel-legendre:2");
    let lkf_tau = v["max_tau"]["bessel_legendre"][2].as_f64().unwrap();
    let exact = v["max_tau"]["exact"].as_f64().unwrap();
    assert!(0.1 <= lkf_tau && lkf_tau <= exact, "0.1 <= {lkf_tau} <= {exact}");
    assert_eq!(v["validation"]["verdict"], "converged", "{:#}", v["validation"]);
    let t2 = v["max_tau"]["theorem2"].as_f64().expect("Theorem 2 certifies path-ends in this box");
    let gains: Value = serde_json::from_str(&std::fs::read_to_string(&out_file).unwrap()).unwrap();
    assert!(gains["r"].as_f64().is_some() && gains["rho1"].as_f64().is_some(), "{gains:#}");
    let check = Command::new(env!("CARGO_BIN_EXE_uuvlmi"))
        .args(["check", "--theorem", "2", "--tau", &(0.99 * t2).to_string(), "--graph", &graph, "--gains", out_file.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(check.status.code(), Some(0), "{}", String::from_utf8_lossy(&check.stdout));
}

/// The default (screened) search against the full-grid search (`--search full`, the LKF at every
/// grid point and Nelder-Mead on it), computed here on two shipped graphs: the screened search's
/// certified delay is at least the full search's, to 1e-3 relative; it is re-certified by the
/// library (a fresh LMI solve at tau*) and at most the exact margin the library computes.
#[test]
fn screened_search_certifies_at_least_the_full_search() {
    for name in ["path-end", "path-middle"] {
        let graph = example(&format!("graphs/{name}.json"));
        let base = ["--graph", graph.as_str(), "--tau", "0.1", "--json"];
        let (code, fast, err) = design(&base);
        assert_eq!(code, Some(0), "{name}: {err}");
        assert_eq!(fast["criterion"], "bessel-legendre:2");
        assert_eq!(fast["search"]["method"], "screened");
        let mut full_args = base.to_vec();
        full_args.extend(["--search", "full"]);
        let (code, full, err) = design(&full_args);
        assert_eq!(code, Some(0), "{name}: {err}");
        assert_eq!(full["search"]["method"], "full");
        let t_fast = fast["tau_star"].as_f64().unwrap();
        let t_full = full["tau_star"].as_f64().unwrap();
        eprintln!(
            "{name}: screened {t_fast} ({} LKF evaluations), full {t_full} ({} evaluations)",
            fast["search"]["objective_evaluations"], full["search"]["evaluations"]
        );
        assert!(t_fast >= t_full * (1.0 - 1e-3), "{name}: screened {t_fast} < full {t_full}");
        assert!(
            fast["search"]["objective_evaluations"].as_u64().unwrap() * 4 < full["search"]["evaluations"].as_u64().unwrap(),
            "{name}: the screening saved little"
        );
        let g = Graph::from_path(&graph).unwrap();
        let (kp, kv) = (fast["gains"]["kp"].as_f64().unwrap(), fast["gains"]["kv"].as_f64().unwrap());
        let exact = tracking_exact_margin(&g, kp, kv).unwrap().max_tau().unwrap();
        assert!(t_fast <= exact, "{name}: {t_fast} above the exact margin {exact}");
        assert!(
            BesselLegendre::tracking(&g, kp, kv, 2, &LkfSettings::default()).and_then(|bl| bl.check(t_fast)).unwrap().certified,
            "{name}"
        );
        assert_eq!(fast["certificate"]["certified"], true);
    }
}

#[test]
fn screened_search_is_for_the_lkf_criterion_only() {
    let graph = example("graphs/path-ends.json");
    let (code, _, err) = design(&["--graph", graph.as_str(), "--tau", "0.1", "--criterion", "theorem2", "--search", "screened"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("--search") && err.contains("screened is for bessel-legendre"), "{err}");
}
