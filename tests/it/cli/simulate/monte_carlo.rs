//! `uuvlmi simulate --monte-carlo N [--seed K]` through the binary: its `--json` is the
//! library's [`monte_carlo`] outcome for the same request (every row, to the last bit), the files
//! it writes, and exit 2 for a bad N (named) and for the flags it does not combine with.

use std::path::{Path, PathBuf};

use serde_json::Value;
use uuvlmi::app::monte_carlo::{monte_carlo, MonteCarloRequest, FIGURE};

use crate::common::{bin, example};

const SCENARIO: &str = "scenarios/real-vehicle/near-formation.json";

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("simulate-monte-carlo-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// (exit code, stdout, stderr) of `uuvlmi ARGS`.
fn run(args: &[&str]) -> (i32, String, String) {
    let o = bin().args(args).output().expect("the binary runs");
    (o.status.code().expect("exit code"), String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
}

/// The outcome without its wall time.
fn without_timing(mut v: Value) -> Value {
    v.as_object_mut().expect("an object").remove("seconds").expect("seconds");
    v
}

#[test]
fn monte_carlo_json_is_the_librarys_outcome_and_writes_its_files() {
    let scenario = example(SCENARIO);
    let out = scratch("json");
    let (code, stdout, stderr) =
        run(&["simulate", "--scenario", &scenario, "--monte-carlo", "4", "--seed", "7", "--json", "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    let cli: Value = serde_json::from_str(&stdout).expect("one JSON object on stdout");

    // The same request in-process; both sides parsed from the one renderer's text, so equal
    // numbers are equal bits.
    let request = MonteCarloRequest::from_path(Path::new(&scenario), 4, 7).unwrap();
    let outcome = monte_carlo(&request, &|_| {}).unwrap();
    assert!(outcome.succeeded());
    let lib: Value = serde_json::from_str(&uuvlmi::json(&outcome).unwrap()).unwrap();
    assert_eq!(cli["rows"], lib["rows"]);
    assert_eq!(cli["rows"].as_array().unwrap().len(), 4);
    assert_eq!(without_timing(cli.clone()), without_timing(lib));
    assert_eq!((cli["scenario"].as_str(), cli["runs"].as_u64(), cli["seed"].as_u64()), (Some(scenario.as_str()), Some(4), Some(7)));
    assert_eq!((cli["diverged"].as_u64(), cli["envelope"]["runs_exceeding"].as_u64()), (Some(0), Some(0)), "{cli}");

    // summary.json is the printed object; the figure is beside it; nothing partial is left.
    let summary: Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(without_timing(summary), without_timing(cli));
    assert!(out.join(FIGURE).is_file());
    let mut names: Vec<String> = std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    assert_eq!(names, ["monte_carlo.svg", "summary.json"]);
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn monte_carlo_bad_n_and_flags_exit_2_named() {
    let scenario = example(SCENARIO);
    let out = scratch("bad");
    let dir = out.to_str().unwrap();
    for n in ["0", "100001"] {
        let (code, stdout, stderr) = run(&["simulate", "--scenario", &scenario, "--monte-carlo", n, "--out", dir, "--json"]);
        assert_eq!(code, 2, "--monte-carlo {n}: {stderr}");
        assert!(stderr.contains(&format!("--monte-carlo: {n} runs: must be in 1..=100000")), "{stderr}");
        assert!(stdout.is_empty(), "{stdout}");
    }
    // clap's rules: --seed needs --monte-carlo, which excludes --certify and --force.
    let (code, _, stderr) = run(&["simulate", "--scenario", &scenario, "--seed", "7", "--out", dir]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("--monte-carlo"), "{stderr}");
    for flag in ["--certify", "--force"] {
        let (code, _, stderr) = run(&["simulate", "--scenario", &scenario, "--monte-carlo", "2", flag, "--out", dir]);
        assert_eq!(code, 2, "{flag}: {stderr}");
        assert!(stderr.contains(flag) && stderr.contains("--monte-carlo"), "{stderr}");
    }
    // --initial-states: a word of its own, and only with --monte-carlo.
    let (code, _, stderr) = run(&["simulate", "--scenario", &scenario, "--monte-carlo", "2", "--initial-states", "edge", "--out", dir]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("--initial-states") && stderr.contains("expected scenario, boundary or region"), "{stderr}");
    let (code, _, stderr) = run(&["simulate", "--scenario", &scenario, "--initial-states", "boundary", "--out", dir]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("--monte-carlo"), "{stderr}");
    assert!(!out.exists(), "nothing written for a refused run");
}
