//! `uuvlmi check` end to end: exit codes, human and JSON output, input errors.

use std::process::Output;

use crate::common::{self, example, uuvlmi as run};

fn code(o: &Output) -> i32 {
    o.status.code().expect("exited normally")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn tmp_file(name: &str, text: &str) -> String {
    common::temp_file("cli_check", name, text)
}

#[test]
fn searched_gains_are_certified_with_exit_0() {
    let o =
        run(&["check", "--graph", &example("graphs/path-end.json"), "--gains", &example("gains/paper-example1-pd.json"), "--theorem", "1"]);
    assert_eq!(code(&o), 0, "{}{}", stdout(&o), stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("Theorem 1 at tau = 0: CERTIFIED"), "{out}");
    assert!(out.contains("PE + E'P < 0") && out.contains("P > 0"), "{out}");
    assert!(out.contains("update-law gains"), "{out}");
}

#[test]
fn json_is_one_object_with_the_contract_keys() {
    let o = run(&[
        "check",
        "--graph",
        &example("graphs/triangle-one.json"),
        "--gains",
        &example("gains/paper-example1-pd.json"),
        "--theorem",
        "1",
        "--json",
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).expect("stdout is exactly one JSON value");
    assert!(v.is_object());
    assert_eq!(v["version"], env!("CARGO_PKG_VERSION"), "the software's version, the first key");
    assert!(stdout(&o).starts_with("{\n  \"version\": "), "{}", stdout(&o));
    assert_eq!(v["certified"], serde_json::json!(true));
    assert_eq!(v["theorem"], serde_json::json!(1));
    let conds = v["conditions"].as_array().unwrap();
    assert_eq!(conds.len(), 2);
    for c in conds {
        assert!(c["name"].is_string());
        let max_eig = c["max_eig"].as_f64().unwrap();
        assert!(max_eig < 0.0, "certified means every max_eig is negative: {c}");
    }
    let cert = &v["certificate"];
    for key in ["k1", "k2", "k3", "P0", "margin"] {
        assert!(!cert[key].is_null(), "certificate lacks {key}: {cert}");
    }
    // The certificate's P0 is [[k3, k2], [k2, k1]].
    assert_eq!(cert["P0"][0][0], cert["k3"]);
    assert_eq!(cert["P0"][1][1], cert["k1"]);
}

#[test]
fn paper_gains_on_a_path_are_not_certified_with_exit_1() {
    let o = run(&[
        "check",
        "--graph",
        &example("graphs/path-end.json"),
        "--gains",
        &example("gains/paper-example1.json"),
        "--theorem",
        "1",
        "--json",
    ]);
    assert_eq!(code(&o), 1, "{}{}", stdout(&o), stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["certified"], serde_json::json!(false));
    let lyap = v["conditions"].as_array().unwrap().iter().find(|c| c["name"] == "PE + E'P < 0").unwrap();
    assert!(lyap["max_eig"].as_f64().unwrap() > 0.0);
    assert_eq!(lyap["satisfied"], serde_json::json!(false));
    let human =
        run(&["check", "--graph", &example("graphs/path-end.json"), "--gains", &example("gains/paper-example1.json"), "--theorem", "1"]);
    assert_eq!(code(&human), 1);
    assert!(stdout(&human).contains("NOT CERTIFIED") && stdout(&human).contains("VIOLATED"), "{}", stdout(&human));
}

#[test]
fn bad_inputs_exit_2_and_name_the_problem() {
    let gains = example("gains/paper-example1-pd.json");
    let asym = tmp_file("asym.json", r#"{"adjacency": [[0,1,0],[0,0,1],[0,1,0]], "informed": [1,0,0]}"#);
    let o = run(&["check", "--graph", &asym, "--gains", &gains, "--theorem", "1"]);
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("adjacency[0][1] = 1 but adjacency[1][0] = 0"), "{}", stderr(&o));
    assert!(stdout(&o).is_empty());

    let missing = run(&["check", "--graph", "/nonexistent/g.json", "--gains", &gains, "--theorem", "1"]);
    assert_eq!(code(&missing), 2);
    assert!(stderr(&missing).contains("/nonexistent/g.json"), "{}", stderr(&missing));

    let bad_gain = tmp_file("gain.json", r#"{"kp": -1.5, "kv": 4}"#);
    let o = run(&["check", "--graph", &example("graphs/path-end.json"), "--gains", &bad_gain, "--theorem", "1"]);
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("`kp`"), "{}", stderr(&o));

    let partial = tmp_file("partial.json", r#"{"kp": 1.5, "kv": 4, "k1": 4}"#);
    let o = run(&["check", "--graph", &example("graphs/path-end.json"), "--gains", &partial, "--theorem", "1"]);
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("k1, k2, k3") && stderr(&o).contains("only k1"), "{}", stderr(&o));
}

#[test]
fn tau_rules_are_enforced() {
    let (g, f) = (example("graphs/path-end.json"), example("gains/paper-example1-pd.json"));
    let o = run(&["check", "--graph", &g, "--gains", &f, "--theorem", "1", "--tau", "0.1"]);
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("Theorem 1 has no delay"), "{}", stderr(&o));
    let o = run(&["check", "--graph", &g, "--gains", &f, "--theorem", "1", "--tau", "0"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let o = run(&["check", "--graph", &g, "--gains", &example("gains/paper-example2.json"), "--theorem", "2"]);
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("--tau") && stderr(&o).contains("required"), "{}", stderr(&o));
    let o = run(&["check", "--graph", &g, "--gains", &f, "--theorem", "3"]);
    assert_eq!(code(&o), 2, "clap usage errors exit 2");
}

#[test]
fn help_explains_theorems_files_and_exit_codes() {
    let o = run(&["check", "--help"]);
    assert_eq!(code(&o), 0);
    let h = stdout(&o);
    for needle in ["Theorem 1", "Theorem 2", "P E + E'P < 0", "--graph", "--gains", "--tau", "Exit codes", "not certified"] {
        assert!(h.contains(needle), "help lacks {needle:?}:\n{h}");
    }
}

#[test]
fn envelope_exit_codes_json_and_the_failing_constraint() {
    // Certified: exit 0, and the JSON is the library's outcome (the bound re-derived by the
    // library route, same numbers).
    let scenario = example("scenarios/real-vehicle/near-formation.json");
    let o = run(&["check", "--criterion", "envelope", "--scenario", &scenario, "--json"]);
    assert_eq!(code(&o), 0, "{}{}", stdout(&o), stderr(&o));
    let json: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(json["certified"], true);
    let s = uuvlmi::Scenario::from_path(&scenario).unwrap();
    let request = uuvlmi::app::envelope::EnvelopeRequest::new((s, "lib".into()), None, None, None, None).unwrap();
    let lib = uuvlmi::app::envelope::check_envelope(&request).unwrap();
    let bound = json["ultimate_bound"]["position_m"].as_f64().unwrap();
    assert!((bound - lib.certificate.ultimate_bound.unwrap().position_m).abs() <= 1e-9 * bound, "{bound}");
    // Not certified: exit 1, and the human report names the constraint.
    let o = run(&["check", "--criterion", "envelope", "--scenario", &example("scenarios/real-vehicle/damping-minus-20.json")]);
    assert_eq!(code(&o), 1, "{}{}", stdout(&o), stderr(&o));
    assert!(stdout(&o).contains("NOT CERTIFIED") && stdout(&o).contains("fails: envelope"), "{}", stdout(&o));
    // Errors: exit 2 with one line naming what is missing or wrong.
    let o = run(&["check", "--criterion", "envelope", "--tau", "0.1"]);
    assert_eq!(code(&o), 2);
    let bad = tmp_file(
        "bad-uncertainty.json",
        &std::fs::read_to_string(&scenario).unwrap().replacen("\"uncertainty\": {", "\"uncertainty\": {\"x_uuu\": 0.1, ", 1),
    );
    let o = run(&["check", "--criterion", "envelope", "--scenario", &bad]);
    assert_eq!(code(&o), 2, "{}", stdout(&o));
    assert!(stderr(&o).contains("uncertainty: unknown coefficient `x_uuu`"), "{}", stderr(&o));
}

#[test]
fn zero_exclusion_certifies_below_the_exact_margin_and_refuses_above_it() {
    // path-end at the paper's Example 2 gains: exact margin 1.342124 s (tests/it/delay/tracking.rs
    // checks it against the generic 2n sweep and the spectral route).
    let graph = example("graphs/path-end.json");
    let gains = example("gains/paper-example2.json");
    let exact = uuvlmi::tracking_exact_margin(&uuvlmi::Graph::from_path(&graph).unwrap(), 1.5, 3.0).unwrap().max_tau().unwrap();
    let below = format!("{}", 0.999 * exact);
    let o = run(&["check", "--graph", &graph, "--gains", &gains, "--criterion", "zero-exclusion", "--tau", &below, "--json"]);
    assert_eq!(code(&o), 0, "{}{}", stdout(&o), stderr(&o));
    let json: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(json["certified"], true);
    assert_eq!(json["criterion"], "zero-exclusion");
    let above = format!("{}", 1.001 * exact);
    let o = run(&["check", "--graph", &graph, "--gains", &gains, "--criterion", "zero-exclusion", "--tau", &above]);
    assert_eq!(code(&o), 1, "{}{}", stdout(&o), stderr(&o));
    assert!(stdout(&o).contains("not excluded near omega"), "{}", stdout(&o));
    // Integral action is not the loop it covers: exit 2 naming `ki`.
    let with_ki = tmp_file("ze-ki.json", r#"{"kp": 1.5, "kv": 3.0, "ki": 0.1}"#);
    let o = run(&["check", "--graph", &graph, "--gains", &with_ki, "--criterion", "zero-exclusion", "--tau", "0.5"]);
    assert_eq!(code(&o), 2, "{}{}", stdout(&o), stderr(&o));
    assert!(stderr(&o).contains("ki"), "{}", stderr(&o));
}
