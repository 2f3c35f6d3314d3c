//! `uuvlmi design` end to end: the designed gains re-checked by `check` through the binary (a
//! second route), bounded below by the paper's gains and above by the exact margin, the
//! not-certifiable path, bad inputs, determinism.

/// Its Bessel–Legendre options.
mod bessel_legendre;

use serde_json::Value;
use uuvlmi::{
    theorem2::{self, MaxDelayOptions},
    Graph,
};

use crate::common::{bin, example};

fn tmp_path(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("uuvlmi-cli-design-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// `design ARGS --json`: its exit code and its one JSON object.
fn design_json(args: &[&str]) -> (Option<i32>, Value) {
    let out = bin().arg("design").args(args).arg("--json").output().unwrap();
    let v = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("one JSON object on stdout ({e}); stderr: {}", String::from_utf8_lossy(&out.stderr)));
    (out.status.code(), v)
}

/// `design --json` maximizing the certified delay (these tests are about that objective; the
/// default for τ > 0, l2, is tested in performance.rs).
fn design(args: &[&str]) -> (Option<i32>, Value) {
    design_json(&[args, &["--objective", "delay"]].concat())
}

#[test]
fn designed_gains_are_certified_by_check_and_sit_between_the_paper_and_the_exact_margin() {
    let graph_path = example("graphs/path-all.json");
    let gains_path = tmp_path("path-all-gains.json");
    let (code, v) = design(&["--graph", &graph_path, "--tau", "0.1", "--out", gains_path.to_str().unwrap(), "--criterion", "theorem2"]);
    assert_eq!(code, Some(0), "{v:#}");
    assert_eq!(v["certified"], true);
    assert_eq!(v["criterion"], "theorem2");
    let (kp, kv) = (v["gains"]["kp"].as_f64().unwrap(), v["gains"]["kv"].as_f64().unwrap());
    for key in ["r", "rho1", "rho2", "phi_sq_max"] {
        assert!(v["gains"][key].as_f64().is_some(), "gains file lacks {key}: {:#}", v["gains"]);
    }
    let tau_star = v["max_tau"]["theorem2"].as_f64().unwrap();
    let exact = v["max_tau"]["exact"].as_f64().unwrap();
    assert!(tau_star >= 0.1 && tau_star <= exact, "0.1 <= {tau_star} <= {exact}");
    assert!((v["ratio_to_exact"]["theorem2"].as_f64().unwrap() - tau_star / exact).abs() < 1e-12);

    // Second route: `check` on the written file, at the requested delay and at 0.99 tau*.
    for tau in [0.1, 0.99 * tau_star] {
        let out = bin()
            .args([
                "check",
                "--theorem",
                "2",
                "--tau",
                &tau.to_string(),
                "--graph",
                &graph_path,
                "--gains",
                gains_path.to_str().unwrap(),
                "--json",
            ])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(0), "check at tau = {tau}: {}", String::from_utf8_lossy(&out.stdout));
        let c: Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(c["certified"], true);
        assert!(c["conditions"].as_array().unwrap().iter().all(|c| c["max_eig"].as_f64().unwrap() < 0.0));
    }

    // The library agrees on the designed gains, and the bisection (Q free, no congruence) brackets tau*.
    let g = Graph::from_path(&graph_path).unwrap();
    let opts = MaxDelayOptions::default();
    assert_eq!(theorem2::max_delay(&g, kp, kv, 2.0, &opts).unwrap().tau, Some(tau_star));
    let bis = theorem2::bisect_max_delay(&g, kp, kv, 1e-4, &opts).unwrap();
    assert!(tau_star >= bis.tau.unwrap() * (1.0 - 2e-4) && tau_star <= bis.tau_infeasible.unwrap() * (1.0 + 2e-4));
    // At least as good as the paper's Example 2 gains on the same graph.
    let paper = theorem2::max_delay(&g, 1.5, 3.0, 2.0, &opts).unwrap().tau.unwrap();
    assert!(tau_star >= paper, "design {tau_star} < paper {paper}");
    // Below the exact margin of the designed gains, computed by the library.
    let lib_exact = uuvlmi::tracking_exact_margin(&g, kp, kv).unwrap().max_tau().unwrap();
    assert_eq!(lib_exact, exact);
    assert_eq!(v["certificate"]["certified"], true);
    assert_eq!(v["certificate"]["tau"].as_f64(), Some(0.1));
}

#[test]
fn design_beats_the_paper_gains_on_every_shipped_topology_where_they_certify() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/graphs");
    // The 3-vehicle topologies (the fleets' folder beside them is not one).
    let mut names: Vec<_> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).filter(|p| p.extension().is_some_and(|x| x == "json")).collect();
    names.sort();
    for p in names {
        let g = Graph::from_path(&p).unwrap();
        let paper = theorem2::max_delay(&g, 1.5, 3.0, 2.0, &MaxDelayOptions::default()).unwrap().tau;
        let (code, v) = design(&["--graph", p.to_str().unwrap(), "--tau", "0.01", "--grid", "8", "--criterion", "theorem2"]);
        let designed = v["max_tau"]["theorem2"].as_f64();
        eprintln!("{}: paper {paper:?}, designed {designed:?}", p.display());
        if let Some(t) = paper {
            let d = designed.expect("the design certifies where the paper's gains do");
            assert!(d >= t, "{}: design {d} < paper {t}", p.display());
        }
        if let Some(d) = designed {
            assert!(d <= v["max_tau"]["exact"].as_f64().unwrap_or(f64::INFINITY));
            assert_eq!(code, Some(if d >= 0.01 { 0 } else { 1 }), "{v:#}");
        }
    }
}

#[test]
fn a_delay_beyond_reach_exits_1_with_the_best_tau_and_where() {
    let (code, v) = design(&["--graph", &example("graphs/path-end.json"), "--tau", "5", "--criterion", "theorem2"]);
    assert_eq!(code, Some(1), "{v:#}");
    assert_eq!(v["certified"], false);
    let best = v["max_tau"]["theorem2"].as_f64().expect("some delay is certified on this graph");
    assert!(best < 5.0);
    let notes = v["notes"].to_string();
    assert!(notes.contains("NOT CERTIFIED") && notes.contains("tau*") && notes.contains("Kp ="), "{notes}");
    // The certificate shown is the one at tau* (what is certified), and it verifies.
    assert_eq!(v["certificate"]["certified"], true);
    assert_eq!(v["certificate"]["tau"].as_f64(), Some(best));
}

#[test]
fn theorem1_is_the_default_at_tau_0_and_its_gains_pass_check() {
    let graph_path = example("graphs/triangle-one.json");
    let gains_path = tmp_path("triangle-one-t1.json");
    let (code, v) = design(&["--graph", &graph_path, "--tau", "0", "--out", gains_path.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{v:#}");
    assert_eq!(v["criterion"], "theorem1");
    for key in ["k1", "k2", "k3"] {
        assert!(v["gains"][key].as_f64().is_some());
    }
    let out = bin()
        .args(["check", "--theorem", "1", "--graph", &graph_path, "--gains", gains_path.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stdout));
    assert!(v["max_tau"]["exact"].as_f64().is_some());
}

#[test]
fn bad_inputs_exit_2() {
    let g = example("graphs/path-all.json");
    for args in [
        vec!["--graph", &g, "--tau", "-0.1"],
        vec!["--graph", &g, "--tau", "NaN"],
        vec!["--graph", &g, "--tau", "inf"],
        vec!["--graph", &g, "--tau", "0.1", "--criterion", "theorem1"],
        vec!["--graph", &g, "--tau", "0", "--criterion", "theorem2"],
        vec!["--graph", &g, "--tau", "0.1", "--kp-range", "2:1"],
        vec!["--graph", &g, "--tau", "0.1", "--grid", "1"],
        vec!["--graph", "/nonexistent.json", "--tau", "0.1"],
        vec!["--graph", &g, "--tau", "0.1", "--methods", "bogus"],
    ] {
        let out = bin().arg("design").args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", String::from_utf8_lossy(&out.stdout));
        assert!(!out.stderr.is_empty(), "{args:?}: an error message");
    }
}

/// Drops the wall-clock fields (every key naming a time), which differ between runs.
fn without_timings(v: &mut Value) {
    match v {
        Value::Object(m) => {
            m.retain(|k, _| !(k.contains("time") || k.contains("seconds")));
            m.values_mut().for_each(without_timings);
        }
        Value::Array(a) => a.iter_mut().for_each(without_timings),
        _ => {}
    }
}

#[test]
fn two_runs_give_the_same_json() {
    let args = ["--graph", &example("graphs/triangle-two.json"), "--tau", "0.05", "--grid", "8"];
    let (c1, mut a) = design(&args);
    let (c2, mut b) = design(&args);
    assert_eq!(c1, c2);
    without_timings(&mut a);
    without_timings(&mut b);
    assert_eq!(a, b);
}

#[test]
fn validate_adds_the_simulation_verdict() {
    let (code, v) =
        design(&["--graph", &example("graphs/triangle-all.json"), "--tau", "0.1", "--grid", "6", "--validate", "--criterion", "theorem2"]);
    assert_eq!(code, Some(0), "{v:#}");
    let verdict = v["validation"]["verdict"].as_str().expect("a verdict");
    assert!(["converged", "bounded", "diverged"].contains(&verdict), "{verdict}");
    assert_eq!(v["validation"]["tau"].as_f64(), Some(0.1));
}

#[test]
fn methods_select_the_reported_bounds() {
    let g = example("graphs/triangle-two.json");
    let (_, v) = design(&["--graph", &g, "--tau", "0.05", "--grid", "6", "--criterion", "theorem2"]);
    assert_eq!(v["methods"], serde_json::json!(["exact", "theorem2"]), "the default");
    let (code, v) = design(&["--graph", &g, "--tau", "0.05", "--grid", "6", "--methods", "exact", "--criterion", "theorem2"]);
    assert_eq!(code, Some(0));
    assert_eq!(v["methods"], serde_json::json!(["exact"]));
    assert!(v["max_tau"]["exact"].as_f64().is_some() && v["max_tau"].get("theorem2").is_none());
    assert_eq!(v["certified"], true, "what is certified does not depend on what is reported");
}

/// With the l2 objective, `--criterion theorem2` is a constraint of the search: the designed
/// gains are certified by Theorem 2 on [0, 2τ] (the delay factor), and `check --criterion
/// theorem2 --tau 0.1` on the written file certifies them through the binary (a second route);
/// the library's one-SDP largest delay agrees with the reported τ*.
#[test]
fn the_l2_objective_designs_gains_its_criterion_certifies_and_check_agrees() {
    let graph_path = example("graphs/path-all.json");
    let gains_path = tmp_path("path-all-l2-theorem2.json");
    let (code, v) =
        design_json(&["--graph", &graph_path, "--tau", "0.1", "--criterion", "theorem2", "--out", gains_path.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{v:#}");
    assert_eq!(v["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!((v["objective"].as_str(), v["criterion"].as_str(), v["certified"].as_bool()), (Some("l2"), Some("theorem2"), Some(true)));
    let c = &v["search"]["constraints"];
    assert_eq!(
        (c["certified_by"].as_str(), c["certified_at"].as_f64(), c["exact_margin_at_least"].as_f64()),
        (Some("theorem2"), Some(0.2), Some(0.2))
    );
    assert!(c["certified"].as_u64().unwrap() >= 1, "{c}");
    let tau_star = v["tau_star"].as_f64().unwrap();
    assert!(tau_star >= 0.2, "Theorem 2 certifies the delay factor's 2 tau: {tau_star}");
    assert_eq!(v["max_tau"]["theorem2"].as_f64(), Some(tau_star));
    assert!(v["notes"].to_string().contains("delay constraint: certified"), "{}", v["notes"]);

    let out = bin()
        .args([
            "check",
            "--criterion",
            "theorem2",
            "--tau",
            "0.1",
            "--graph",
            &graph_path,
            "--gains",
            gains_path.to_str().unwrap(),
            "--json",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "check: {}", String::from_utf8_lossy(&out.stdout));
    let check: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(check["certified"], true);
    assert!(check["conditions"].as_array().unwrap().iter().all(|c| c["max_eig"].as_f64().unwrap() < 0.0), "{check:#}");

    let g = Graph::from_path(&graph_path).unwrap();
    let (kp, kv) = (v["gains"]["kp"].as_f64().unwrap(), v["gains"]["kv"].as_f64().unwrap());
    assert_eq!(theorem2::max_delay(&g, kp, kv, 2.0, &MaxDelayOptions::default()).unwrap().tau, Some(tau_star));
}

/// When no gains in the box meet the l2 objective's constraints (Theorem 2 reaches 0.355 s on
/// path-all, below τ = 0.5 s), `design` says so: exit 1, no gains, the counts of the search's
/// constraints, and the best Theorem 2 reaches in the box (`criterion_best`), which is what
/// `--objective delay` designs and what the library computes at those gains.
#[test]
fn a_performance_design_its_criterion_cannot_certify_says_so_and_shows_the_best_it_reaches() {
    let graph_path = example("graphs/path-all.json");
    let (code, v) = design_json(&["--graph", &graph_path, "--tau", "0.5", "--criterion", "theorem2"]);
    assert_eq!(code, Some(1), "{v:#}");
    assert_eq!((v["certified"].as_bool(), v["objective"].as_str()), (Some(false), Some("l2")));
    assert!(v["gains"].is_null() && v["certificate"].is_null(), "{v:#}");
    let c = &v["search"]["constraints"];
    assert!(c["keeps_margin"].as_u64().unwrap() > 0, "the margin alone admits gains: {c}");
    assert_eq!((c["certified"].as_u64(), c["criterion_checked_at"].as_str()), (Some(0), Some("every point")), "{c}");
    assert!(c["uncertified_best"]["kp"].as_f64().is_some(), "{c}");

    let best = &v["criterion_best"];
    let (tau_star, kp, kv) = (best["tau_star"].as_f64().unwrap(), best["kp"].as_f64().unwrap(), best["kv"].as_f64().unwrap());
    assert!(tau_star > 0.1 && tau_star < 0.5, "{best}");
    let g = Graph::from_path(&graph_path).unwrap();
    assert_eq!(theorem2::max_delay(&g, kp, kv, 2.0, &MaxDelayOptions::default()).unwrap().tau, Some(tau_star));
    let (_, delay) = design(&["--graph", &graph_path, "--tau", "0.5", "--criterion", "theorem2"]);
    assert_eq!(delay["max_tau"]["theorem2"].as_f64(), Some(tau_star), "the --objective delay design reaches the same");
    let notes = v["notes"].to_string();
    assert!(notes.contains("NOT CERTIFIED") && notes.contains(&format!("{tau_star:.9}")) && notes.contains("at none of them"), "{notes}");

    // The human report says it too.
    let out = bin().args(["design", "--graph", &graph_path, "--tau", "0.5", "--criterion", "theorem2"]).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("designed: none") && text.contains("NOT CERTIFIED") && text.contains(&format!("{tau_star:.6}")), "{text}");
}

#[test]
fn validate_keeps_the_design_when_the_gains_have_no_update_law() {
    // A hostile audit: `design --objective decay --validate` exited 2 ("needs gain r") and lost the
    // design: the gains of a Bessel–Legendre design that Theorem 2 does not certify have no r,
    // and the validation scenario asked for the adaptive estimator. The criterion covers the
    // nominal loop, which is what is simulated now; its measured decay rate is the second route.
    let graph = example("graphs/path-end.json");
    let (code, v) = design_json(&["--graph", &graph, "--tau", "0.1", "--objective", "decay", "--validate"]);
    assert_eq!(code, Some(0), "{v}");
    assert!(v["gains"]["kp"].is_number() && v["gains"]["r"].is_null(), "{}", v["gains"]);
    let validation = &v["validation"];
    assert!(validation["verdict"].as_str().is_some_and(|s| s != "diverged"), "{validation}");
    let measured = validation["performance"]["decay_rate"]["measured"].as_f64().expect("the measured decay rate");
    let certified = v["performance"]["decay_rate"]["certified"].as_f64().unwrap();
    assert!(measured >= certified - 0.01, "measured {measured} below certified {certified}");
}
