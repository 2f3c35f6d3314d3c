//! The acoustic channel in the simulator: time-varying delay profiles, lost packets, switching
//! topologies (docs/simulator.md, "The acoustic channel"). Each profile is checked against what
//! it promises (bounds, rate, loss cap, reproducible seeds); the new paths against the legacy
//! ones where they must agree bit for bit; bad inputs against the field they name.

use std::path::{Path, PathBuf};

use serde_json::{json, Value};
use uuvlmi::{DelayProfile, Run, Scenario, Side};

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples")
}

/// Example 2 as JSON with absolute paths (so it can be parsed from any folder), `duration` s.
fn example2(duration: f64) -> Value {
    let text = std::fs::read_to_string(examples().join("paper-example2.json")).unwrap();
    let mut value: Value = serde_json::from_str(&text).unwrap();
    for key in ["graph", "gains", "vehicle"] {
        let rel = value[key].as_str().unwrap().to_string();
        value[key] = examples().join(rel).display().to_string().into();
    }
    value["duration"] = duration.into();
    value
}

fn parse(value: &Value) -> Result<Scenario, uuvlmi::SimError> {
    Scenario::from_json_str(&value.to_string(), &examples())
}

fn with_delay(duration: f64, delay: Value) -> Value {
    let mut v = example2(duration);
    v.as_object_mut().unwrap().remove("tau");
    v["delay"] = delay;
    v
}

fn graph_path(name: &str) -> String {
    examples().join("graphs").join(name).display().to_string()
}

fn column(run: &Run, name: &str) -> Vec<f64> {
    run.trajectory.column(name).unwrap_or_else(|| panic!("column {name} missing"))
}

fn error_of(value: &Value) -> String {
    match parse(value).and_then(|s| uuvlmi::simulate(&s).map(|_| ())) {
        Ok(()) => panic!("accepted: {value}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_constant_profile_is_the_legacy_tau_bit_for_bit() {
    // The paper's Example 2 in full (200 s): `"delay": {"kind": "constant", "tau": 0.1}` must
    // run the legacy `"tau": 0.1` code path exactly; it only adds the channel columns and report.
    let legacy = uuvlmi::simulate(&parse(&example2(200.0)).unwrap()).unwrap();
    let profiled = uuvlmi::simulate(&parse(&with_delay(200.0, json!({"kind": "constant", "tau": 0.1}))).unwrap()).unwrap();
    let width = legacy.trajectory.width();
    assert_eq!(profiled.trajectory.columns[..width], legacy.trajectory.columns[..]);
    assert_eq!(profiled.trajectory.columns[width..], ["tau", "graph"]);
    assert!(!legacy.trajectory.columns.iter().any(|c| c == "tau" || c == "graph"));
    for k in 0..legacy.trajectory.rows() {
        let (a, b) = (legacy.trajectory.row(k), profiled.trajectory.row(k));
        assert!(a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()), "row {k} differs");
        assert_eq!(&b[width..], [0.1, 0.0]);
    }
    let mut report = serde_json::to_value(&profiled.summary).unwrap();
    let delay = report.as_object_mut().unwrap().remove("delay").expect("the profile is reported");
    assert_eq!(report, serde_json::to_value(&legacy.summary).unwrap());
    assert_eq!(delay["profile"], json!({"kind": "constant", "tau": 0.1}));
    assert_eq!((delay["realized"]["min"].as_f64(), delay["realized"]["max"].as_f64()), (Some(0.1), Some(0.1)));
}

#[test]
fn a_sampled_profile_stays_in_its_sawtooth_and_never_loses_more_than_d_in_a_row() {
    let (period, tau, d) = (0.05, 0.1, 3u32);
    let profile = DelayProfile::Sampled { period, tau, max_drops: d, drop_probability: 0.4 };
    let horizon = 1000.0;
    let r = profile.realize(7, horizon).unwrap();
    let upper = tau + f64::from(d + 1) * period;
    assert_eq!(profile.bounds(), (tau, upper));
    // Every 1 ms, and at every arrival from both sides.
    let mut previous: Option<(f64, f64, u64)> = None;
    for k in 0..=1_000_000 {
        let t = k as f64 * 1e-3;
        for side in [Side::Before, Side::After] {
            let value = r.delay(t, side);
            assert!(value >= tau - 1e-12 && value <= upper + 1e-9, "tau({t}) = {value} outside [{tau}, {upper}]");
        }
        // Between arrivals the held sample ages: slope exactly 1 once the first packet is in.
        let (value, piece) = (r.delay(t, Side::After), r.piece(t, Side::After));
        if let Some((t0, v0, p0)) = previous.filter(|&(t0, _, p0)| p0 == piece && t0 > tau + period) {
            assert!((value - v0 - (t - t0)).abs() < 1e-9, "rate at {t}: {} (piece {p0})", (value - v0) / (t - t0));
        }
        previous = Some((t, value, piece));
    }
    let packets = r.packet_counts(horizon).unwrap();
    assert_eq!(packets.longest_loss_run, d, "with p = 0.4 over 20 000 packets the cap binds");
    assert_eq!(packets.sent, 20_000 - 1, "arrivals k*0.05 + 0.1 <= 1000");
    // Without the cap binding (d large) the loss fraction is p: 0.4 +- 5 sigma (sigma = 0.0035).
    let free = DelayProfile::Sampled { period, tau, max_drops: 1000, drop_probability: 0.4 }.realize(7, horizon).unwrap();
    let counts = free.packet_counts(horizon).unwrap();
    let fraction = counts.lost as f64 / counts.sent as f64;
    assert!((fraction - 0.4).abs() < 5.0 * (0.4f64 * 0.6 / 20_000.0).sqrt(), "loss fraction {fraction}");
    // Seeds reproduce exactly and differ from each other.
    assert_eq!(profile.realize(7, horizon).unwrap(), r);
    assert_ne!(profile.realize(8, horizon).unwrap(), r);
}

#[test]
fn a_random_profile_stays_in_its_bounds_below_its_rate_and_reproduces() {
    let (lo, hi, mu) = (0.05, 0.4, 0.3);
    let profile = DelayProfile::Random { min: lo, max: hi, max_rate: mu };
    let r = profile.realize(11, 500.0).unwrap();
    let (mut seen_lo, mut seen_hi, mut fastest) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    let h = 1e-3;
    for k in 0..500_000 {
        let t = k as f64 * h;
        let (a, b) = (r.delay(t, Side::After), r.delay(t + h, Side::After));
        assert!((lo..=hi).contains(&a), "tau({t}) = {a}");
        seen_lo = seen_lo.min(a);
        seen_hi = seen_hi.max(a);
        fastest = fastest.max((b - a).abs() / h);
    }
    assert!(fastest <= mu * (1.0 + 1e-9) && fastest > 0.99 * mu, "fastest |tau'| = {fastest}");
    // Uniform targets over 500 s (about 1300 segments) come within 1% of either bound.
    assert!(seen_lo < lo + 0.01 * (hi - lo) && seen_hi > hi - 0.01 * (hi - lo), "[{seen_lo}, {seen_hi}]");
    assert_eq!(profile.realize(11, 500.0).unwrap(), r);
    assert_ne!(profile.realize(12, 500.0).unwrap(), r);
}

#[test]
fn realized_profiles_in_a_run_keep_their_promises_and_the_seed_reproduces_the_run() {
    let cases = [
        (json!({"kind": "sampled", "period": 0.02, "tau": 0.05, "max_drops": 2, "drop_probability": 0.3}), 0.05, 0.05 + 3.0 * 0.02),
        (json!({"kind": "random", "min": 0.02, "max": 0.3, "max_rate": 0.5}), 0.02, 0.3),
        (json!({"kind": "switching", "min": 0.02, "max": 0.3, "period": 1.0}), 0.02, 0.3),
    ];
    for (delay, lo, hi) in cases {
        let mut v = with_delay(20.0, delay.clone());
        v["seed"] = 5.into();
        let scenario = parse(&v).unwrap();
        assert_eq!(scenario.tau, hi, "the update law's tau is the profile's upper bound");
        let run = uuvlmi::simulate(&scenario).unwrap();
        let report = run.summary.delay.as_ref().expect("reported");
        let realized = &report.realized;
        assert!(realized.min >= lo - 1e-12 && realized.max <= hi + 1e-12, "{delay}: {realized:?}");
        let taus = column(&run, "tau");
        assert!(taus.iter().all(|&t| t >= realized.min && t <= realized.max), "{delay}: the tau column leaves the report's range");
        match delay["kind"].as_str().unwrap() {
            "sampled" => {
                let packets = realized.packets.expect("packet counts");
                assert!(packets.longest_loss_run <= 2 && packets.lost > 0, "{packets:?}");
                // The sawtooth ages at rate 1 between arrivals; every arrival is a jump.
                assert!((realized.max_rate - 1.0).abs() < 1e-6, "{realized:?}");
                // (packet 0 carries the initial reading, so its arrival changes nothing)
                let received = packets.sent - packets.lost;
                assert!(realized.jumps == received || realized.jumps + 1 == received, "{realized:?}");
            }
            "random" => assert!(realized.max_rate <= 0.5 * (1.0 + 1e-9) && realized.jumps == 0, "{realized:?}"),
            _ => {
                assert_eq!(realized.jumps, 40, "a switch every 0.5 s over 20 s, the last on the final grid point");
                assert!(taus.iter().all(|&t| t == 0.02 || t == 0.3) && realized.max_rate == 0.0);
            }
        }
        let again = uuvlmi::simulate(&parse(&v).unwrap()).unwrap();
        assert_eq!(again.trajectory, run.trajectory, "{delay}: the same seed gives the same run");
        v["seed"] = 6.into();
        let other = uuvlmi::simulate(&parse(&v).unwrap()).unwrap();
        if delay["kind"] != "switching" {
            assert_ne!(other.trajectory, run.trajectory, "{delay}: another seed draws another channel");
        }
    }
}

#[test]
fn a_csv_profile_is_read_relative_to_the_scenario_file_and_interpolated_linearly() {
    let dir = std::env::temp_dir().join(format!("uuvlmi-sim-channel-csv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("delays.csv"), "t,tau\n0,0.1\n4,0.3\n10,0.2\n").unwrap();
    let path = dir.join("scenario.json");
    std::fs::write(&path, with_delay(12.0, json!({"kind": "csv", "file": "delays.csv"})).to_string()).unwrap();
    let run = uuvlmi::simulate(&Scenario::from_path(&path).unwrap()).unwrap();
    let (t, tau) = (column(&run, "t"), column(&run, "tau"));
    for (t, tau) in t.iter().zip(&tau) {
        let expected = if *t <= 4.0 {
            0.1 + 0.05 * t
        } else if *t <= 10.0 {
            0.3 - (t - 4.0) / 60.0
        } else {
            0.2
        };
        assert!((tau - expected).abs() < 1e-12, "tau({t}) = {tau}, expected {expected}");
    }
    let realized = &run.summary.delay.as_ref().unwrap().realized;
    assert!((realized.max - 0.3).abs() < 1e-12 && (realized.max_rate - 0.05).abs() < 1e-9, "{realized:?}");
    // Malformed files name the field and the line.
    for (text, needle) in [
        ("0,0.1\n", "header"),
        ("t,tau\n0,0.1\n0,0.2\n", "line 3"),
        ("t,tau\n0,abc\n", "line 2"),
        ("t,tau\n0,-1\n", "`tau` = -1"),
        ("t,tau\n0,0.0001\n", "below `dt`"),
    ] {
        std::fs::write(dir.join("delays.csv"), text).unwrap();
        let e = Scenario::from_path(&path).unwrap_err().to_string();
        assert!(e.contains("delay.file") && e.contains(needle), "{text:?}: {e}");
    }
    std::fs::remove_dir_all(dir).ok();
}

fn schedule(entries: &[(f64, &str)]) -> Value {
    json!({"schedule": entries.iter().map(|(t, g)| json!({"t": t, "graph": graph_path(g)})).collect::<Vec<_>>()})
}

fn with_topology(duration: f64, topology: Value) -> Value {
    let mut v = example2(duration);
    v.as_object_mut().unwrap().remove("graph");
    v["topology"] = topology;
    v
}

#[test]
fn a_schedule_switches_at_its_times_and_is_causal() {
    let legacy = uuvlmi::simulate(&parse(&example2(20.0)).unwrap()).unwrap();
    // One entry: the legacy graph, bit for bit.
    let single = uuvlmi::simulate(&parse(&with_topology(20.0, schedule(&[(0.0, "path-end.json")]))).unwrap()).unwrap();
    let width = legacy.trajectory.width();
    for k in 0..legacy.trajectory.rows() {
        assert_eq!(legacy.trajectory.row(k), &single.trajectory.row(k)[..width]);
    }
    // path-end until 5 s, path-all until 12.3 s, path-end again: switches at 5 and 12.3.
    let entries = [(0.0, "path-end.json"), (5.0, "path-all.json"), (12.3, "path-end.json")];
    let run = uuvlmi::simulate(&parse(&with_topology(20.0, schedule(&entries))).unwrap()).unwrap();
    let report = run.summary.topology.as_ref().unwrap();
    assert_eq!((report.graphs, report.sequence.clone()), (3, vec![0, 1, 2]));
    assert!(report.switch_times.iter().zip([5.0, 12.3]).all(|(a, b)| (a - b).abs() < 1e-9), "{:?}", report.switch_times);
    let (t, graph) = (column(&run, "t"), column(&run, "graph"));
    for (t, g) in t.iter().zip(&graph) {
        let expected = if *t < 5.0 - 1e-9 {
            0.0
        } else if *t < 12.3 - 1e-9 {
            1.0
        } else {
            2.0
        };
        assert_eq!(*g, expected, "graph at t = {t}");
    }
    // Causality: up to the switch the run is the legacy one; after it, not.
    for (k, &at) in t.iter().enumerate() {
        let same = legacy.trajectory.row(k) == &run.trajectory.row(k)[..width];
        // (the row at 5 s holds the thrust the new graph's law applies from then on)
        assert_eq!(same, at < 5.0 - 1e-9, "row {k} (t = {at})");
    }
    // Informing every vehicle for 7.3 s pulls the uninformed ones in: the error at 12.3 s is
    // smaller than the legacy run's.
    let at = t.iter().position(|&x| (x - 12.3).abs() < 1e-9).unwrap();
    let e3 = |r: &Run| column(r, "uuv3_ex")[at].abs() + column(r, "uuv3_ey")[at].abs();
    assert!(e3(&run) < e3(&legacy), "{} vs {}", e3(&run), e3(&legacy));
}

#[test]
fn a_random_topology_respects_its_dwell_and_its_seed() {
    let graphs: Vec<String> = ["path-end.json", "path-all.json", "triangle-one.json"].iter().map(|g| graph_path(g)).collect();
    let mut v = with_topology(30.0, json!({"random": {"graphs": graphs, "min_dwell": 2.0}}));
    v["seed"] = 3.into();
    let run = uuvlmi::simulate(&parse(&v).unwrap()).unwrap();
    let report = run.summary.topology.clone().unwrap();
    // Dwells in [2, 4] s over 30 s: between 7 and 15 switches.
    assert!((7..=15).contains(&report.switch_times.len()), "{report:?}");
    let mut last = 0.0;
    for (k, &at) in report.switch_times.iter().enumerate() {
        assert!(at - last >= 2.0 - 1e-9 && at - last <= 4.0 + 2e-3, "dwell {} before switch {k}", at - last);
        assert_ne!(report.sequence[k], report.sequence[k + 1], "a switch changes the graph");
        last = at;
    }
    assert!(run.summary.step_check.note.contains("3 distinct graphs"), "{}", run.summary.step_check.note);
    assert_eq!(uuvlmi::simulate(&parse(&v).unwrap()).unwrap().summary.topology.unwrap(), report);
    v["seed"] = 4.into();
    assert_ne!(uuvlmi::simulate(&parse(&v).unwrap()).unwrap().summary.topology.unwrap().switch_times, report.switch_times);
}

#[test]
fn the_error_figures_mark_the_switches() {
    let entries = [(0.0, "path-end.json"), (5.0, "path-all.json"), (12.3, "path-end.json")];
    let run = uuvlmi::simulate(&parse(&with_topology(20.0, schedule(&entries))).unwrap()).unwrap();
    let plain = uuvlmi::simulate(&parse(&example2(20.0)).unwrap()).unwrap();
    let dir = std::env::temp_dir().join(format!("uuvlmi-sim-channel-fig-{}", std::process::id()));
    let lines = |r: &Run, sub: &str| {
        let d = dir.join(sub);
        std::fs::create_dir_all(&d).unwrap();
        uuvlmi::write_figures(r, &d).unwrap();
        let svg = std::fs::read_to_string(d.join("position-error-north.svg")).unwrap();
        (svg.matches("<polyline").count(), svg)
    };
    let ((with, svg), (without, _)) = (lines(&run, "switching"), lines(&plain, "plain"));
    assert_eq!(with, without + 2, "one vertical line per switch");
    assert!(svg.contains("topology switch"), "the caption explains the lines");
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn bad_channel_inputs_name_the_field() {
    let sampled = |key: &str, value: Value| {
        let mut d = json!({"kind": "sampled", "period": 0.02, "tau": 0.05, "max_drops": 2, "drop_probability": 0.3});
        d[key] = value;
        with_delay(5.0, d)
    };
    let mut both = example2(5.0);
    both["delay"] = json!({"kind": "constant", "tau": 0.1});
    let mut theorem1 = with_delay(5.0, json!({"kind": "random", "min": 0.01, "max": 0.02, "max_rate": 0.1}));
    theorem1["law"] = "theorem1".into();
    theorem1["gains"] = examples().join("gains/paper-example1.json").display().to_string().into();
    let mut graph_and_topology = with_topology(5.0, schedule(&[(0.0, "path-end.json")]));
    graph_and_topology["graph"] = graph_path("path-end.json").into();
    let cases: Vec<(Value, &str)> = vec![
        (sampled("period", json!(-1.0)), "`delay.period`"),
        (sampled("tau", json!(0.0001)), "`delay.tau`"),
        (sampled("drop_probability", json!(1.5)), "`delay.drop_probability`"),
        (sampled("max_drops", json!(-1)), "delay.max_drops"),
        (sampled("min", json!(0.1)), "`delay.min` is not a field of kind \"sampled\""),
        (sampled("max_drops", json!(4_000_000_000u64)), "largest delay of `delay`"),
        (with_delay(5.0, json!({"kind": "sampled", "period": 0.02})), "`delay.tau` is required"),
        (with_delay(5.0, json!({"kind": "gaussian"})), "`delay.kind` = \"gaussian\""),
        (with_delay(5.0, json!({"kind": "random", "min": 0.3, "max": 0.1, "max_rate": 1.0})), "`delay.max`"),
        (with_delay(5.0, json!({"kind": "random", "min": 0.01, "max": 0.02, "max_rate": 1e9})), "`delay.max_rate`"),
        (with_delay(5.0, json!({"kind": "switching", "min": 0.01, "max": 0.02, "period": 0.0})), "`delay.period`"),
        (with_delay(5.0, json!({"kind": "constant", "tau": 0.1, "extra": 1})), "unknown field `extra`"),
        (both, "not both"),
        (theorem1, "theorem1"),
        (graph_and_topology, "not both"),
        (with_topology(5.0, json!({})), "exactly one of `schedule` and `random`"),
        (with_topology(5.0, schedule(&[(1.0, "path-end.json")])), "`topology.schedule[0].t`"),
        (
            with_topology(5.0, schedule(&[(0.0, "path-end.json"), (2.0, "path-all.json"), (2.0, "path-end.json")])),
            "`topology.schedule[2].t`",
        ),
        (with_topology(5.0, schedule(&[(0.0, "path-end.json"), (1.0, "missing.json")])), "`topology.schedule[1].graph`"),
        (
            with_topology(5.0, json!({"random": {"graphs": [graph_path("path-end.json")], "min_dwell": 1e-9}})),
            "`topology.random.min_dwell`",
        ),
        (with_topology(5.0, json!({"random": {"graphs": [], "min_dwell": 1.0}})), "`topology.random.graphs`"),
    ];
    for (value, needle) in cases {
        let e = error_of(&value);
        assert!(e.contains(needle), "expected {needle:?} in: {e}");
    }
    // Graphs of different sizes: the error names the offending entry.
    let four = json!({"adjacency": [[0, 1, 0, 0], [1, 0, 1, 0], [0, 1, 0, 1], [0, 0, 1, 0]], "informed": [1, 0, 0, 0]});
    let v = with_topology(5.0, json!({"schedule": [{"t": 0, "graph": graph_path("path-end.json")}, {"t": 1, "graph": four}]}));
    let e = error_of(&v);
    assert!(e.contains("`topology.schedule[1].graph` has 4 vehicles") && e.contains("`topology.schedule[0].graph` has 3"), "{e}");
}
