//! Inputs an audit used to break the tool with: every one must end in exit 2 with one line that
//! names what is wrong (never a panic, an abort or a hang), and the tool must not write what
//! it was not asked to.

use std::process::Output;

use crate::common::{example, temp_file, uuvlmi};

const TAG: &str = "hostile_inputs";

fn refused(o: &Output, needles: &[&str]) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "expected exit 2, stderr: {err}");
    assert_eq!(err.lines().count(), 1, "one line: {err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "stderr lacks {n:?}: {err}");
    }
}

#[test]
fn absurd_magnitudes_are_refused_at_the_boundary() {
    let graph = temp_file(TAG, "huge-weight.json", r#"{"adjacency": [[0, 1e308], [1e308, 0]], "informed": [1, 0]}"#);
    let gains = example("gains/paper-example2.json");
    refused(&uuvlmi(&["check", "--graph", &graph, "--gains", &gains, "--theorem", "2", "--tau", "0.1"]), &["adjacency[0][1]", "1e308"]);
    let informed = temp_file(TAG, "huge-b.json", r#"{"adjacency": [[0, 1], [1, 0]], "informed": [1e308, 0]}"#);
    refused(&uuvlmi(&["check", "--graph", &informed, "--gains", &gains, "--theorem", "2", "--tau", "0.1"]), &["informed[0]"]);
    let system = temp_file(TAG, "huge-system.json", r#"{"a": [[-1e308, 0], [0, -1]], "ad": [[0, 0], [0, 1e308]]}"#);
    refused(&uuvlmi(&["delay-system", "--system", &system]), &["a[0][0]"]);
    let phi = temp_file(TAG, "huge-phi.json", r#"{"kp": 1.5, "kv": 3, "phi_sq_max": 1e308}"#);
    refused(
        &uuvlmi(&["check", "--graph", &example("graphs/path-end.json"), "--gains", &phi, "--theorem", "2", "--tau", "0.1"]),
        &["phi_sq_max"],
    );
}

/// Gains at the documented limit 1e6 put 2e6 into this graph's loop: the error names the gain
/// and the largest one the graph admits, not `a[4][1]`; a design range reaching past it is
/// refused by its flag before any search (was `NoConvergence` from the exact analysis).
#[test]
fn gains_too_large_for_the_graph_are_named_with_the_largest_admitted() {
    let gains = temp_file(TAG, "huge-gains.json", r#"{"kp": 1e6, "kv": 1e6}"#);
    let graph = example("graphs/path-ends.json");
    for cmd in [&["margin"][..], &["check", "--criterion", "bessel-legendre", "--tau", "0.1"][..]] {
        let o = uuvlmi(&[cmd, &["--graph", &graph, "--gains", &gains]].concat());
        refused(&o, &["Kp = 1e6", "use Kp <= 500000"]);
        assert!(!String::from_utf8_lossy(&o.stderr).contains("a[4][1]"));
    }
    let o = uuvlmi(&["design", "--graph", &graph, "--tau", "0.1", "--kp-range", "1e-300:1e300"]);
    refused(&o, &["--kp-range", "1e300", "at most 500000"]);
}

/// A current of 1e308 m/s reached the simulator's step-size check as NaN ("could not compute the
/// Jacobian's eigenvalues"): the scenario refuses it by name, as it does `current_max`.
#[test]
fn an_absurd_current_is_refused_by_name() {
    for (key, value) in [("current", serde_json::json!([1e308, 0.0])), ("current_max", serde_json::json!(1e308))] {
        let scenario = ScenarioCopy::new(key, |s| s[key] = value.clone());
        let dir = std::path::PathBuf::from(temp_file(&format!("{TAG}-{key}"), ".keep", "")).parent().unwrap().join("run");
        let o = uuvlmi(&["simulate", "--scenario", &scenario.0, "--out", dir.to_str().unwrap()]);
        refused(&o, &[key, "at most 10 m/s"]);
        assert!(!dir.exists(), "a refused scenario writes nothing");
    }
}

/// A rotary current is refused by the field at fault: an amplitude or period that is not
/// positive, a current faster than the stated bounds, a stated rate below the simulated one, a
/// turn too fast for the integrator's step, or a rate bound on a current bounded by 0 m/s.
#[test]
fn a_bad_rotary_current_is_refused_by_name() {
    let cases: [(&str, serde_json::Value, &[&str]); 7] = [
        ("amplitude", serde_json::json!({"rotary_current": {"amplitude": -0.1, "period": 60}}), &["rotary_current.amplitude", "> 0"]),
        ("period", serde_json::json!({"rotary_current": {"amplitude": 0.1, "period": 0}}), &["rotary_current.period", "> 0"]),
        ("unknown", serde_json::json!({"rotary_current": {"amplitude": 0.1, "period": 60, "speed": 1}}), &["unknown field", "speed"]),
        (
            "speed",
            serde_json::json!({"rotary_current": {"amplitude": 0.1, "period": 60}, "current": [0.05, 0.0], "current_max": 0.12}),
            &["current_max", "0.15"],
        ),
        (
            "rate",
            serde_json::json!({"rotary_current": {"amplitude": 0.1, "period": 60}, "current_rate_max": 0.001}),
            &["current_rate_max", "0.0104"],
        ),
        (
            "aliased",
            serde_json::json!({"rotary_current": {"amplitude": 0.001, "period": 0.01}}),
            &["rotary_current.period", "steps of `dt`"],
        ),
        ("still", serde_json::json!({"current_rate_max": 0.01}), &["current_rate_max", "no current"]),
    ];
    for (tag, patch, words) in cases {
        let scenario = ScenarioCopy::new(&format!("rotary-{tag}"), |s| {
            for (k, v) in patch.as_object().unwrap() {
                s[k] = v.clone();
            }
        });
        let dir = std::path::PathBuf::from(temp_file(&format!("{TAG}-rotary-{tag}"), ".keep", "")).parent().unwrap().join("run");
        let o = uuvlmi(&["simulate", "--scenario", &scenario.0, "--out", dir.to_str().unwrap()]);
        refused(&o, words);
        assert!(!dir.exists(), "a refused scenario writes nothing");
    }
}

/// A search box of Kp down to 1e-300: every loop in it is numerically marginal. The search ends
/// (it ran past ten minutes: an L2 sweep over hundreds of decades at each point, then a
/// certificate search at every grid point) and says what it did not try or check, without
/// claiming the criterion failed where it never ran.
#[test]
fn a_search_box_of_marginal_loops_ends_and_says_what_it_skipped() {
    let g = example("graphs/path-ends.json");
    let o = uuvlmi(&["design", "--graph", &g, "--tau", "0.1", "--kp-range", "1e-300:1e-200", "--grid", "6"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(1), "{out}{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.contains("was checked at none") && out.contains("more not tried"), "{out}");
    assert!(out.contains("Kp in [1e-300, 1e-200]"), "{out}");
}

/// 200,000 one-sided blocks made the report's first line 600 KB long (the audit): the sizes
/// are listed as runs, at most twelve of them.
#[test]
fn many_blocks_are_summarized_in_the_report() {
    let sdpa = |sizes: &[&str]| format!("1\n{}\n{}\n1.0\n0 1 1 1 1.0\n1 1 1 1 1.0\n", sizes.len(), sizes.join(" "));
    let equal = temp_file(TAG, "many-blocks.dat-s", &sdpa(&vec!["1"; 200_000]));
    let alternating: Vec<&str> = (0..100).map(|k| if k % 2 == 0 { "1" } else { "-2" }).collect();
    let mixed = temp_file(TAG, "mixed-blocks.dat-s", &sdpa(&alternating));
    for (file, needle) in [(&equal, "blocks [1 x 200000]"), (&mixed, "... 100 blocks in all]")] {
        let o = uuvlmi(&["sdp", "--file", file]);
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(out.lines().all(|l| l.len() < 400), "a line of {} chars", out.lines().map(str::len).max().unwrap_or(0));
        assert!(out.contains(needle), "{}", out.lines().next().unwrap_or(""));
    }
}

#[test]
fn a_device_or_a_link_to_one_is_read_with_a_bound() {
    // /dev/zero never ends: every input file is read through a bound (docs/sdplib.md#size-limits
    // for .dat-s), also through a symbolic link, whose metadata says 0 bytes.
    if !std::path::Path::new("/dev/zero").exists() {
        eprintln!("skipped: no /dev/zero on this machine");
        return;
    }
    let dir = std::env::temp_dir().join(format!("uuvlmi-{TAG}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let link = dir.join("zero.json");
    let _ = std::fs::remove_file(&link);
    std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
    let link = link.to_string_lossy().into_owned();
    let gains = example("gains/paper-example2.json");
    let too_large = "larger than";
    refused(&uuvlmi(&["simulate", "--scenario", &link, "--out", &dir.join("out").to_string_lossy()]), &[too_large]);
    refused(&uuvlmi(&["check", "--graph", &link, "--gains", &gains, "--criterion", "theorem2", "--tau", "0.1"]), &[too_large]);
    refused(&uuvlmi(&["delay-system", "--system", &link]), &[too_large]);
    refused(&uuvlmi(&["sdp", "--file", "/dev/zero"]), &["--file", too_large]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn messages_name_the_flag_the_user_wrote_and_say_what_is_wrong() {
    // A hostile audit: `--feasibility-tol` for the flag `--feas-tol`; "File exists (os error 17)" for an
    // output folder that is a file.
    let sdp = temp_file(TAG, "tiny.dat-s", "1\n1\n1\n1.0\n0 1 1 1 1.0\n1 1 1 1 1.0\n");
    refused(&uuvlmi(&["sdp", "--file", &sdp, "--feas-tol", "-1"]), &["--feas-tol"]);
    let file = temp_file(TAG, "not-a-folder", "");
    let scenario = example("scenarios/real-vehicle/nominal.json");
    for extra in [&[][..], &["--monte-carlo", "2"][..]] {
        let mut args = vec!["simulate", "--scenario", &scenario, "--out", &file];
        args.extend_from_slice(extra);
        refused(&uuvlmi(&args), &["--out", "is not a folder"]);
    }
    let graph = example("graphs/path-end.json");
    refused(&uuvlmi(&["design", "--graph", &graph, "--tau", "0.1", "--export-sdpa", &file]), &["--export-sdpa", "is not a folder"]);
    // Silently ignored input is refused: --dwell-at without --graphs, an unknown key in a graph
    // set (and serde's "untagged enum GraphSetFile" is not shown).
    let gains = example("gains/paper-example2.json");
    refused(&uuvlmi(&["margin", "--graph", &graph, "--gains", &gains, "--dwell-at", "0.1"]), &["--dwell-at", "--graphs"]);
    let set = temp_file(TAG, "set.json", &format!(r#"{{"graphs": ["{graph}"], "bogus": 1}}"#));
    let o = uuvlmi(&["margin", "--graphs", &set, "--gains", &gains]);
    refused(&o, &["--graphs", "no other key"]);
    assert!(!String::from_utf8_lossy(&o.stderr).contains("untagged"));
    // A delay the exact analysis refuses is blamed on the flag that gave it.
    let three = example("graph-sets/path-three.json");
    refused(&uuvlmi(&["margin", "--graphs", &three, "--gains", &gains, "--dwell-at", "1e9"]), &["--dwell-at", "too long"]);
}

#[test]
fn tolerances_and_sizes_are_bounded() {
    let system = example("systems/textbook.json");
    refused(&uuvlmi(&["delay-system", "--system", &system, "--order", "1", "--rel-tol", "1e-17"]), &["--rel-tol", "1e-17"]);
    refused(&uuvlmi(&["delay-system", "--system", &system, "--order", "1", "--lkf-margin", "1e308"]), &["--lkf-margin", "scale"]);
    let graph = example("graphs/path-end.json");
    refused(&uuvlmi(&["design", "--graph", &graph, "--tau", "0.1", "--grid", "99999999999"]), &["--grid"]);
    refused(&uuvlmi(&["design", "--graph", &graph, "--tau", "0.1", "--starts", "100000"]), &["--starts"]);
    refused(&uuvlmi(&["design", "--graph", &graph, "--tau", "-1"]), &["--tau", "-1", ">= 0"]);
    // A hostile audit: the error named `rho1` (the designed gain), which the user did not write.
    refused(&uuvlmi(&["design", "--graph", &graph, "--tau", "0.1", "--rho1-safety", "1e300"]), &["--rho1-safety", "1e300"]);
}

#[test]
fn json_type_errors_name_the_field() {
    let graph = temp_file(TAG, "typed.json", r#"{"adjacency": [[0, 1], [1, "x"]], "informed": [1, 0]}"#);
    let gains = example("gains/paper-example1-pd.json");
    refused(&uuvlmi(&["check", "--graph", &graph, "--gains", &gains, "--theorem", "1"]), &["adjacency[1][1]", "invalid type"]);
    let gains = temp_file(TAG, "typed-gains.json", r#"{"kp": [1], "kv": 3}"#);
    refused(&uuvlmi(&["check", "--graph", &example("graphs/path-end.json"), "--gains", &gains, "--theorem", "1"]), &["kp: invalid type"]);
}

#[test]
fn missing_files_say_the_os_error_once() {
    let o = uuvlmi(&["check", "--graph", "/nonexistent/g.json", "--gains", &example("gains/paper-example1-pd.json"), "--theorem", "1"]);
    refused(&o, &["/nonexistent/g.json"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.matches("os error").count(), 1, "{err}");
}

#[test]
fn simulation_sizes_are_checked_before_allocating() {
    for (field, value, says) in [("duration", 1e9, "`duration`"), ("tau", 1e6, "`tau`"), ("dt", 1e-300, "`duration` / `dt`")] {
        let scenario = ScenarioCopy::new(field, |s| s[field] = serde_json::json!(value));
        let out = temp_file(&format!("{TAG}-sim-{field}"), ".keep", "");
        let o = uuvlmi(&["simulate", "--scenario", &scenario.0, "--out", out.trim_end_matches("/.keep")]);
        refused(&o, &[says]);
    }
}

#[test]
fn a_large_trajectory_needs_force_and_the_estimate_matches_what_is_written() {
    // 1000 s sampled every 1 ms: 10⁶ rows x 62 columns, about 1.1 GB of CSV.
    let big = ScenarioCopy::new("big-csv", |s| {
        s["duration"] = serde_json::json!(1000.0);
        s["sample_dt"] = serde_json::json!(0.001);
    });
    let out = temp_file(&format!("{TAG}-big"), ".keep", "");
    let dir = out.trim_end_matches("/.keep");
    let o = uuvlmi(&["simulate", "--scenario", &big.0, "--out", dir]);
    refused(&o, &["--force", "MB", "`sample_dt`"]);
    assert!(!std::path::Path::new(dir).join("trajectory.csv").exists(), "nothing is written before the refusal");

    // The estimate against the bytes a short run writes (the second route): within 15 %.
    let small = ScenarioCopy::new("small-csv", |s| s["duration"] = serde_json::json!(20.0));
    let request = uuvlmi::app::simulate::SimulateRequest::from_path(std::path::Path::new(&small.0)).unwrap();
    let estimate = request.estimated_csv_bytes();
    let mut outcome = uuvlmi::app::simulate::simulate(&request, &mut |_| {}).unwrap();
    uuvlmi::app::simulate::write_outputs(&mut outcome, std::path::Path::new(dir), false).unwrap();
    let written = std::fs::metadata(std::path::Path::new(dir).join("trajectory.csv")).unwrap().len() as f64;
    assert!((estimate - written).abs() <= 0.15 * written, "estimated {estimate} bytes, wrote {written}");
}

#[test]
fn design_out_writes_only_a_certified_design() {
    let graph = example("graphs/path-end.json");
    let path = temp_file(TAG, "not-certified.json", "");
    std::fs::remove_file(&path).unwrap();
    // 1000 s is beyond the exact margin of every gains in the box: nothing can certify it.
    let o = uuvlmi(&["design", "--graph", &graph, "--tau", "1000", "--grid", "4", "--starts", "1", "--objective", "delay", "--out", &path]);
    assert_eq!(o.status.code(), Some(1), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!std::path::Path::new(&path).exists(), "a gains file was written for an uncertified design");
    assert!(String::from_utf8_lossy(&o.stdout).contains("did not write"));
    let o = uuvlmi(&[
        "design",
        "--graph",
        &graph,
        "--tau",
        "1000",
        "--grid",
        "4",
        "--starts",
        "1",
        "--objective",
        "delay",
        "--out",
        &path,
        "--out-anyway",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let written: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert!(written["kp"].as_f64().is_some());
}

#[test]
fn no_figures_leaves_no_stale_figures() {
    let out = temp_file(&format!("{TAG}-stale"), "position-error-north.svg", "<svg/>");
    let dir = std::path::Path::new(&out).parent().unwrap().to_path_buf();
    let scenario = ScenarioCopy::new("short", |s| s["duration"] = serde_json::json!(2.0));
    let o = uuvlmi(&["simulate", "--scenario", &scenario.0, "--out", dir.to_str().unwrap(), "--no-figures"]);
    assert!(matches!(o.status.code(), Some(0 | 1)), "{}", String::from_utf8_lossy(&o.stderr));
    let svgs: Vec<_> =
        std::fs::read_dir(&dir).unwrap().filter_map(|e| e.ok()).filter(|e| e.path().extension().is_some_and(|x| x == "svg")).collect();
    assert!(svgs.is_empty(), "stale figures remain: {svgs:?}");
    assert!(dir.join("summary.json").exists() && dir.join("trajectory.csv").exists());
    assert!(!std::fs::read_dir(&dir).unwrap().any(|e| e.unwrap().path().extension().is_some_and(|x| x == "partial")));
}

#[test]
fn the_exact_margin_says_why_it_is_null() {
    let o = uuvlmi(&[
        "margin",
        "--graph",
        &example("graphs/path-end.json"),
        "--gains",
        &example("gains/paper-example2.json"),
        "--methods",
        "exact",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["max_tau_exact_kind"], "finite");
    assert!(v["max_tau"]["exact"].as_f64().is_some());
}

/// A copy of the paper's Example 2 scenario, edited, beside the shipped ones (its relative paths
/// resolve there), removed on drop.
struct ScenarioCopy(String);

impl ScenarioCopy {
    fn new(tag: &str, edit: impl Fn(&mut serde_json::Value)) -> Self {
        let mut s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(example("paper-example2.json")).unwrap()).unwrap();
        edit(&mut s);
        let path = format!("{}/examples/.hostile-{tag}-{}.json", env!("CARGO_MANIFEST_DIR"), std::process::id());
        std::fs::write(&path, s.to_string()).unwrap();
        ScenarioCopy(path)
    }
}

impl Drop for ScenarioCopy {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// Runs `uuvlmi ARGS`, sends `signal` (a `kill` flag such as `-TERM`) after `after_ms`, and
/// returns what it printed and how it ended.
fn interrupted(args: &[&str], signal: &str, after_ms: u64) -> std::process::Output {
    let child = crate::common::bin().args(args).stdout(std::process::Stdio::piped()).stderr(std::process::Stdio::piped()).spawn().unwrap();
    std::thread::sleep(std::time::Duration::from_millis(after_ms));
    assert!(std::process::Command::new("kill").args([signal, &child.id().to_string()]).status().unwrap().success());
    child.wait_with_output().unwrap()
}

#[test]
fn an_interrupted_simulation_leaves_no_partial_run() {
    // 2e7 steps: far longer than the second it is given.
    let scenario = ScenarioCopy::new("long", |s| s["dt"] = serde_json::json!(1e-5));
    let dir = std::path::PathBuf::from(temp_file(&format!("{TAG}-sigint"), ".keep", "")).parent().unwrap().to_path_buf();
    let out = interrupted(&["simulate", "--scenario", &scenario.0, "--out", dir.to_str().unwrap()], "-INT", 1500);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(!dir.join("summary.json").exists() && !dir.join("trajectory.csv").exists());
}

#[test]
fn an_output_name_that_is_a_link_is_replaced_not_followed() {
    let scenario = ScenarioCopy::new("link", |s| s["duration"] = serde_json::json!(1.0));
    let victim = temp_file(&format!("{TAG}-victim"), "precious.txt", "keep me");
    let dir = std::path::PathBuf::from(temp_file(&format!("{TAG}-link"), ".keep", "")).parent().unwrap().to_path_buf();
    let link = dir.join("summary.json");
    let _ = std::fs::remove_file(&link);
    std::os::unix::fs::symlink(&victim, &link).unwrap();
    let o = uuvlmi(&["simulate", "--scenario", &scenario.0, "--out", dir.to_str().unwrap(), "--no-figures"]);
    assert!(matches!(o.status.code(), Some(0 | 1)), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep me");
    assert!(!link.symlink_metadata().unwrap().file_type().is_symlink());
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&link).unwrap()).unwrap();
    assert!(summary["verdict"].is_string());
}

/// Every command, not only `simulate`, ends on SIGINT, SIGTERM and SIGHUP with one line and
/// the shell's status 128 + n (the audit: `margin`, `design`, `sdp`, `delay-system` died
/// silently, and SIGTERM during `simulate` left a `trajectory.partial`).
#[test]
fn every_signal_ends_every_command_with_one_line_and_its_status() {
    let scenario = crate::common::example("scenarios/real-vehicle/near-formation.json");
    // A robust design runs for about a minute: long past the second it is given.
    for (signal, status) in [("-TERM", 143), ("-HUP", 129), ("-INT", 130)] {
        let args = ["design", "--objective", "robust", "--scenario", &scenario, "--tau", "0.3", "--json"];
        let out = interrupted(&args, signal, 1000);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(status), "{signal}: {err}");
        assert_eq!(err.lines().count(), 1, "{signal}: {err}");
        assert!(err.starts_with("interrupted by SIG") && out.stdout.is_empty(), "{signal}: {err}");
    }
    // SIGTERM during a simulation's run leaves no partial file either.
    let long = ScenarioCopy::new("term", |s| s["dt"] = serde_json::json!(1e-5));
    let dir = std::path::PathBuf::from(temp_file(&format!("{TAG}-sigterm"), ".keep", "")).parent().unwrap().to_path_buf();
    let out = interrupted(&["simulate", "--scenario", &long.0, "--out", dir.to_str().unwrap()], "-TERM", 1500);
    assert_eq!(out.status.code(), Some(143), "{}", String::from_utf8_lossy(&out.stderr));
    let left: Vec<String> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert!(left.iter().all(|f| f == ".keep"), "left behind: {left:?}");
}

/// On a graph with weights of 1e5 the largest admitted gain is about 5: the default search box
/// (0.05:20, which the user did not write) used to be refused by the `--kp-range` flag. It is
/// now shrunk to end at the limit, and a range the user writes past the limit is still refused
/// by its flag; the same for a set of graphs (`design --graphs`), at its members' smallest limit.
#[test]
fn the_default_search_box_shrinks_to_a_heavy_graphs_limit_and_a_written_one_is_refused() {
    use uuvlmi::app::design::{DesignOptions, DesignRequest};
    let graph = uuvlmi::Graph::new(vec![vec![0.0, 1e5, 0.0], vec![1e5, 0.0, 1e5], vec![0.0, 1e5, 0.0]], vec![1e5, 0.0, 1e5]).unwrap();
    let limit = graph.max_gain();
    assert!(limit < 20.0 && limit > 0.05, "{limit}");
    // The box ends at the limit, its lower end at most the default's, the note says so, and gains
    // at its top are admitted by the loop's own check (the second route).
    let shrunk = |kp: (f64, f64), kv: (f64, f64), note: Option<&str>, subject: &str| {
        assert_eq!((kp.1, kv.1), (limit, limit));
        assert!(kp.0 > 0.0 && kp.0 <= 0.05 && kp.0 < kp.1, "{kp:?}");
        let note = note.expect("the shrunk box is said");
        assert!(note.contains("--kp-range 0.05:20 shrunk to") && note.contains(&format!("{subject} admits gains up to")), "{note}");
        assert!(uuvlmi::LkfSystem::tracking(&graph, kp.1, kv.1).is_ok());
    };
    let refused = |err: Option<uuvlmi::app::AppError>| {
        let err = err.expect("a written range past the limit is refused").to_string();
        assert!(err.contains("kp") && err.contains("at most"), "{err}");
    };
    let written = DesignOptions { kp_range: (0.05, 30.0), ..DesignOptions::default() };
    let request = DesignRequest::new(graph.clone(), 0.1, &DesignOptions::default()).unwrap();
    shrunk(request.search.bounds.kp, request.search.bounds.kv, request.box_note.as_deref(), "this graph");
    refused(DesignRequest::new(graph.clone(), 0.1, &written).err());

    // A set of graphs (`design --graphs`): the box ends at the smallest member limit, and says so.
    use uuvlmi::app::switching_design::SwitchingDesignRequest;
    let light = uuvlmi::Graph::path(3, &[0]).unwrap();
    assert!(light.max_gain() > 20.0);
    let set = vec![("heavy".to_string(), graph.clone()), ("light".to_string(), light)];
    let request = SwitchingDesignRequest::new(set.clone(), 0.1, &DesignOptions::default()).unwrap();
    shrunk(request.search.bounds.kp, request.search.bounds.kv, request.box_note.as_deref(), "every graph of the set");
    refused(SwitchingDesignRequest::new(set, 0.1, &written).err());
    // A set within every limit keeps the default box, without a note.
    let light_set =
        vec![("a".to_string(), uuvlmi::Graph::path(3, &[0]).unwrap()), ("b".to_string(), uuvlmi::Graph::path(3, &[2]).unwrap())];
    assert!(SwitchingDesignRequest::new(light_set, 0.1, &DesignOptions::default()).unwrap().box_note.is_none());
}
