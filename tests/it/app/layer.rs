//! The application layer (`uuvlmi::app`) against second routes: the theorem modules called
//! directly, the binary's JSON (one renderer), request validation naming the field, and the
//! command line's behaviour on a closed or full stdout.

use std::path::PathBuf;
use std::process::{Command, Stdio};

use uuvlmi::{
    app::check::{check, CheckRequest},
    app::delay_system::DelaySystemRequest,
    app::design::{design, DesignObjective, DesignOptions, DesignRequest},
    app::design_job::DesignJob,
    app::margin::{margin, MarginRequest},
    app::AppError,
    theorem2, DelaySystem, Gains, Graph, LkfSettings,
};

fn example(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples").join(rel)
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_uuvlmi"))
}

fn field_of(e: AppError) -> String {
    match e {
        AppError::Invalid { field, .. } => field,
        other => panic!("expected an input error naming a field, got {other}"),
    }
}

#[test]
fn check_dispatches_to_the_theorem_it_names() {
    let g = Graph::from_path(example("graphs/path-all.json")).unwrap();
    let gains = Gains::from_path(example("gains/paper-example2.json")).unwrap();
    let via_app = check(&CheckRequest::new(g.clone(), gains.clone(), "theorem2", Some(0.1)).unwrap()).unwrap();
    let direct = theorem2::check(&g, &gains, 0.1).unwrap();
    assert_eq!(via_app.criterion, "theorem2");
    assert_eq!(via_app.certified, direct.certified);
    for (a, b) in via_app.conditions.iter().zip(&direct.conditions) {
        assert_eq!((a.name.as_str(), a.max_eig), (b.name.as_str(), b.max_eig));
    }
    assert_eq!(via_app.certificate.matrix("P'"), direct.certificate.matrix("P'"));
}

#[test]
fn the_bessel_legendre_check_agrees_with_the_lkf_bisection() {
    // Below the LKF's largest certified delay the check passes; well above it, it fails.
    let g = Graph::from_path(example("graphs/path-end.json")).unwrap();
    let m = uuvlmi::BesselLegendre::tracking(&g, 1.5, 3.0, 2, &LkfSettings::default()).and_then(|bl| bl.max_delay()).unwrap();
    let tau_star = m.certified.expect("the paper's gains are certified for some delay");
    let gains = Gains::pd(1.5, 3.0);
    let below = check(&CheckRequest::new(g.clone(), gains.clone(), "bessel-legendre:2", Some(0.9 * tau_star)).unwrap()).unwrap();
    assert!(below.certified, "{:?}", below.conditions);
    assert!(below.conditions.iter().all(|c| c.satisfied && c.max_eig < 0.0));
    assert!(below.certificate.matrix("P").is_some());
    let above = check(&CheckRequest::new(g, gains, "bessel-legendre:2", Some(1.5 * tau_star)).unwrap()).unwrap();
    assert!(!above.certified);
}

#[test]
fn designed_gains_pass_the_check_of_their_criterion() {
    let g = Graph::from_path(example("graphs/path-ends.json")).unwrap();
    let options = DesignOptions { grid: 4, starts: 1, ..DesignOptions::default() };
    let out = design(&DesignRequest::new(g.clone(), 0.1, &options).unwrap(), &|_| {}).unwrap();
    assert_eq!(out.criterion, "bessel-legendre:2");
    assert!(out.certified);
    let gains = out.gains.clone().unwrap();
    let tau_star = out.tau_star.unwrap();
    // The reported tau* is the LKF's largest certified delay for the file's gains, below the exact margin.
    let again = uuvlmi::BesselLegendre::tracking(&g, gains.kp, gains.kv, 2, &LkfSettings::default()).and_then(|bl| bl.max_delay()).unwrap();
    assert_eq!(again.certified, Some(tau_star));
    assert!(tau_star <= out.bounds.max_tau.exact.value().unwrap());
    let report = check(&CheckRequest::new(g, gains, "bessel-legendre:2", Some(0.1)).unwrap()).unwrap();
    assert!(report.certified);
}

/// One routing of `design` for the command line and the bindings: the objective robust needs a
/// scenario, a weight bound selects the ultimate-bound design, anything else is the gains search,
/// whose outcome is the one `design` returns (same JSON).
#[test]
fn a_design_job_routes_by_objective_and_inputs() {
    let g = Graph::from_path(example("graphs/path-ends.json")).unwrap();
    let request = |objective| {
        let options = DesignOptions { grid: 3, starts: 1, objective, ..DesignOptions::default() };
        DesignRequest::new(g.clone(), 0.1, &options).unwrap()
    };
    assert_eq!(field_of(DesignJob::new(request(Some(DesignObjective::Robust)), None, None).unwrap_err()), "scenario");
    assert!(matches!(DesignJob::new(request(Some(DesignObjective::UltimateBound)), None, None).unwrap(), DesignJob::UltimateBound(_)));
    // A weight bound belongs to the ultimate-bound design only: with another objective it is refused by name.
    assert_eq!(field_of(DesignJob::new(request(Some(DesignObjective::Delay)), None, Some(1.0)).unwrap_err()), "w_max");
    let job = DesignJob::new(request(Some(DesignObjective::Delay)), None, None).unwrap();
    assert!(matches!(job, DesignJob::Gains(_)));
    assert_eq!(job.grid_points(), Some(9));
    let routed = job.run(&|_| {}).unwrap();
    let direct = design(&request(Some(DesignObjective::Delay)), &|_| {}).unwrap();
    // Timings differ between runs; the answer does not.
    let answer = |v: serde_json::Value| ["criterion", "certified", "tau_star", "gains", "max_tau", "notes"].map(|k| v[k].clone());
    assert_eq!(answer(serde_json::to_value(&routed).unwrap()), answer(serde_json::to_value(&direct).unwrap()));
    assert_eq!(routed.certified(), direct.certified);
    assert_eq!(routed.gains().map(|g| (g.kp, g.kv)), direct.gains.as_ref().map(|g| (g.kp, g.kv)));
}

#[test]
fn requests_name_the_field_they_reject() {
    let g = Graph::from_path(example("graphs/path-end.json")).unwrap();
    let gains = Gains::pd(1.5, 3.0);
    assert_eq!(field_of(CheckRequest::new(g.clone(), gains.clone(), "theorem9", None).unwrap_err()), "criterion");
    assert_eq!(field_of(CheckRequest::new(g.clone(), gains.clone(), "theorem2", None).unwrap_err()), "tau");
    assert_eq!(field_of(CheckRequest::new(g.clone(), gains.clone(), "theorem1", Some(0.1)).unwrap_err()), "tau");
    assert_eq!(field_of(CheckRequest::new(g.clone(), gains.clone(), "bessel-legendre:7", Some(0.1)).unwrap_err()), "criterion");
    assert_eq!(field_of(MarginRequest::new(g.clone(), gains.clone(), Some(&["exact", "psychic"]), None).unwrap_err()), "methods");
    let design_field = |options: DesignOptions, tau: f64| field_of(DesignRequest::new(g.clone(), tau, &options).unwrap_err());
    assert_eq!(design_field(DesignOptions::default(), -1.0), "tau");
    assert_eq!(design_field(DesignOptions { grid: 99_999_999_999, ..Default::default() }, 0.1), "grid");
    assert_eq!(design_field(DesignOptions { starts: 0, ..Default::default() }, 0.1), "starts");
    assert_eq!(design_field(DesignOptions { kp_range: (2.0, 1.0), ..Default::default() }, 0.1), "kp_range");
    assert_eq!(design_field(DesignOptions { rho1_safety: 1.0, ..Default::default() }, 0.1), "rho1_safety");
    assert_eq!(design_field(DesignOptions { criterion: Some("theorem1".into()), ..Default::default() }, 0.1), "tau");
    let sys = DelaySystem::from_path(example("systems/textbook.json")).unwrap();
    assert_eq!(field_of(DelaySystemRequest::new(sys.clone(), Some(1), None, Some(1e-17)).unwrap_err()), "rel_tol");
    assert_eq!(field_of(DelaySystemRequest::new(sys, Some(1), Some(f64::INFINITY), None).unwrap_err()), "lkf_margin");
}

#[test]
fn the_binary_prints_what_the_library_serializes() {
    let g = Graph::from_path(example("graphs/path-end.json")).unwrap();
    let gains = Gains::from_path(example("gains/paper-example2.json")).unwrap();
    let lib = margin(&MarginRequest::new(g, gains, Some(&["exact", "theorem2"]), None).unwrap()).unwrap();
    let out = bin()
        .args(["margin", "--graph"])
        .arg(example("graphs/path-end.json"))
        .arg("--gains")
        .arg(example("gains/paper-example2.json"))
        .args(["--methods", "exact,theorem2", "--json"])
        .output()
        .unwrap();
    let mut cli: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    cli.as_object_mut().unwrap().remove("graph");
    // The library's outcome through the one renderer (which puts the software's version first).
    let mut lib: serde_json::Value = serde_json::from_str(&uuvlmi::json(&lib).unwrap()).unwrap();
    assert_eq!(lib["version"], env!("CARGO_PKG_VERSION"));
    // Timings differ from run to run; everything else is deterministic.
    for v in [&mut cli, &mut lib] {
        let t2 = v["details"]["theorem2"].as_object_mut().unwrap();
        t2.remove("verify_time_s");
        t2.get_mut("solver").unwrap().as_object_mut().unwrap().remove("solve_time_s");
    }
    assert_eq!(cli, lib);
}

#[test]
fn the_theorem_alias_is_the_criterion() {
    let run = |flag: &[&str]| {
        let out = bin()
            .arg("check")
            .arg("--graph")
            .arg(example("graphs/path-all.json"))
            .arg("--gains")
            .arg(example("gains/paper-example1-pd.json"))
            .args(flag)
            .arg("--json")
            .output()
            .unwrap();
        let mut v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        v["solver"]["solve_time_s"] = serde_json::Value::Null;
        (out.status.code(), v)
    };
    assert_eq!(run(&["--theorem", "1"]), run(&["--criterion", "theorem1"]));
}

#[test]
fn a_closed_stdout_is_not_a_crash() {
    // The reader goes away after 10 bytes: exit with the answer (0 here), no panic.
    let mut child = bin()
        .arg("margin")
        .arg("--graph")
        .arg(example("graphs/path-end.json"))
        .arg("--gains")
        .arg(example("gains/paper-example2.json"))
        .args(["--methods", "exact", "--json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(matches!(out.status.code(), Some(0 | 1)), "exit {:?}: {stderr}", out.status.code());
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn a_full_disk_is_one_line_and_exit_2() {
    let Ok(full) = std::fs::OpenOptions::new().write(true).open("/dev/full") else {
        eprintln!("skipped: no /dev/full on this machine");
        return;
    };
    let out = bin().args(["delay-system", "--system"]).arg(example("systems/textbook.json")).stdout(full).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains("cannot write to stdout"), "{stderr}");
}
