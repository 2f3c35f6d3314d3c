//! A structured fuzz run of every input-file parser (graph, gains, delay system, vehicle,
//! scenario and its channel keys, SDPA `.dat-s`): 1.5·10⁵ generated documents, valid and malformed, with hostile numbers (±1e308,
//! subnormals, huge integers), wrong types, ragged and empty arrays, unknown keys. Each parser must
//! return a value or a typed error, never panic; a graph or system that parses must be usable
//! (its H spectrum, its undelayed matrix are finite). Failing seeds persist beside this module.

use proptest::prelude::*;
use serde_json::{json, Value};

use crate::common::proptest_config;

/// Numbers an adversary would pick, and ordinary ones.
fn number() -> impl Strategy<Value = Value> + Clone {
    prop_oneof![
        3 => (0.0f64..3.0).prop_map(|x| json!(x)),
        1 => Just(json!(0)),
        1 => Just(json!(-1)),
        1 => Just(json!(1e308)),
        1 => Just(json!(-1e308)),
        1 => Just(json!(5e-324)),
        1 => Just(json!(1e-320)),
        1 => Just(json!(1e20)),
        1 => Just(json!(u64::MAX)),
        1 => Just(json!(i64::MIN)),
    ]
}

/// A number, or sometimes something that is not one.
fn entry() -> impl Strategy<Value = Value> + Clone {
    prop_oneof![
        12 => number(),
        1 => Just(json!("x")),
        1 => Just(Value::Null),
        1 => Just(json!([1])),
        1 => Just(json!({"a": 1})),
        1 => Just(json!(true)),
    ]
}

fn row(max: usize) -> impl Strategy<Value = Value> {
    prop::collection::vec(entry(), 0..=max).prop_map(Value::Array)
}

fn matrix(max: usize) -> impl Strategy<Value = Value> {
    prop_oneof![
        8 => prop::collection::vec(row(max), 0..=max).prop_map(Value::Array),
        1 => entry(),
    ]
}

/// An object with some of `keys` (each an arbitrary value) and maybe an unknown key.
fn object(keys: &'static [&'static str], value: impl Strategy<Value = Value> + Clone) -> impl Strategy<Value = Value> {
    (prop::collection::vec(prop::option::of(value), keys.len()), any::<bool>()).prop_map(move |(vals, extra)| {
        let mut m = serde_json::Map::new();
        for (k, v) in keys.iter().zip(vals) {
            if let Some(v) = v {
                m.insert((*k).into(), v);
            }
        }
        if extra {
            m.insert("unexpected".into(), json!(1));
        }
        Value::Object(m)
    })
}

fn cases(n: u32) -> ProptestConfig {
    ProptestConfig { cases: n, ..proptest_config() }
}

proptest! {
    #![proptest_config(cases(25_000))]

    #[test]
    fn graph_files_parse_or_say_why(adjacency in matrix(4), informed in row(4), drop in 0..3usize) {
        let mut doc = json!({"adjacency": adjacency, "informed": informed});
        if drop == 1 {
            doc.as_object_mut().unwrap().remove("informed");
        }
        if let Ok(g) = uuvlmi::Graph::from_json_str(&doc.to_string()) {
            let (lo, hi) = g.h_eigen_range();
            prop_assert!(lo.is_finite() && hi.is_finite() && lo > 0.0, "valid graph with H spectrum [{lo}, {hi}]");
        }
    }

    #[test]
    fn delay_system_files_parse_or_say_why(a in matrix(3), ad in matrix(3)) {
        let doc = json!({"a": a, "ad": ad});
        if let Ok(s) = uuvlmi::DelaySystem::from_json_str(&doc.to_string()) {
            prop_assert!(s.undelayed().iter().all(|x| x.is_finite()));
        }
    }

    #[test]
    fn gains_files_parse_or_say_why(doc in object(&["kp", "kv", "k1", "k2", "k3", "r", "rho1", "rho2", "phi_sq_max"], entry())) {
        if let Ok(g) = uuvlmi::Gains::from_json_str(&doc.to_string()) {
            prop_assert!(g.validate().is_ok());
        }
    }

    #[test]
    fn scenario_and_vehicle_files_parse_or_say_why(
        top in object(&["law", "tau", "duration", "dt", "sample_dt", "estimator", "seed"], entry()),
        vehicle in object(&["m11", "m22", "m33", "d11", "d22", "d33"], entry()),
        law in prop_oneof![Just("theorem1"), Just("theorem2"), Just("psychic")],
    ) {
        let mut doc = top;
        let m = doc.as_object_mut().unwrap();
        m.insert("graph".into(), json!("graphs/path-end.json"));
        m.insert("gains".into(), json!("gains/paper-example2.json"));
        m.entry("law").or_insert(json!(law));
        let base = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/examples"));
        let _ = uuvlmi::Scenario::from_json_str(&doc.to_string(), base);
        let _ = uuvlmi::VehicleParams::from_json_str(&vehicle.to_string());
    }
}

/// A hostile value for a numeric flag.
fn flag_value() -> impl Strategy<Value = &'static str> {
    prop::sample::select(vec!["nan", "inf", "-inf", "1e308", "-1e308", "-1", "0", "1e-320", "abc", "", "0.1", "2", "1e6", "3:1", "0:0"])
}

/// Every numeric flag of every command, with the rest of the command line valid and cheap.
fn command_line() -> impl Strategy<Value = Vec<String>> {
    let g = crate::common::example("graphs/path-end.json");
    let gains = crate::common::example("gains/paper-example2.json");
    let system = crate::common::example("systems/textbook.json");
    let lines: Vec<(Vec<String>, &'static str)> = vec![
        (vec!["check", "--graph", &g, "--gains", &gains, "--theorem", "2"].into_iter().map(String::from).collect(), "--tau"),
        (vec!["margin", "--graph", &g, "--gains", &gains, "--methods", "exact"].into_iter().map(String::from).collect(), "--order"),
        (vec!["delay-system", "--system", &system, "--order", "0"].into_iter().map(String::from).collect(), "--rel-tol"),
        (vec!["delay-system", "--system", &system, "--order", "0"].into_iter().map(String::from).collect(), "--lkf-margin"),
        (vec!["performance", "--graph", &g, "--gains", &gains, "--effort-weight", "1"].into_iter().map(String::from).collect(), "--tau"),
        (vec!["performance", "--graph", &g, "--gains", &gains, "--tau", "0.1"].into_iter().map(String::from).collect(), "--effort-weight"),
    ];
    let design = |flag: &'static str| {
        (
            vec!["design", "--graph", &g, "--tau", "0.1", "--grid", "2", "--starts", "1"].into_iter().map(String::from).collect::<Vec<_>>(),
            flag,
        )
    };
    let mut all = lines;
    for flag in ["--tau", "--grid", "--starts", "--kp-range", "--kv-range", "--phi-sq-max", "--rho1-safety", "--rho2"] {
        all.push(design(flag));
    }
    (prop::sample::select(all), flag_value()).prop_map(|((mut args, flag), value)| {
        args.push(flag.to_string());
        args.push(value.to_string());
        args
    })
}

proptest! {
    #![proptest_config(cases(120))]

    /// Through the binary: exit 0, 1 or 2, never a panic (101) or a signal.
    #[test]
    fn every_numeric_flag_exits_0_1_or_2(args in command_line()) {
        let out = crate::common::bin().args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        prop_assert!(matches!(out.status.code(), Some(0..=2)), "{args:?}: exit {:?}: {err}", out.status.code());
        prop_assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

/// A field of a hostile `.dat-s` line.
fn sdpa_field() -> impl Strategy<Value = &'static str> {
    prop::sample::select(vec![
        "0",
        "1",
        "1",
        "2",
        "2",
        "3",
        "-1",
        "-2",
        "0.5",
        "-0",
        "1e308",
        "-1e308",
        "1e-320",
        "nan",
        "inf",
        "1e999",
        "99999999999999999999",
        "-9223372036854775808",
        "4096",
        "4097",
        "-10000001",
        "x",
        "=",
        "{",
        "}",
        ",",
        "(",
        ")",
        "\"c",
        "*",
        "1.5e",
    ])
}

/// A document: sometimes a valid header (so the entries are reached), then hostile lines.
fn sdpa_document() -> impl Strategy<Value = String> {
    let line = prop::collection::vec(sdpa_field(), 0..7).prop_map(|f| f.join(" "));
    (any::<bool>(), prop::collection::vec(line, 0..14)).prop_map(|(header, lines)| {
        let head = if header { "2\n2\n{2, -2}\n1 -1\n" } else { "" };
        format!("{head}{}\n", lines.join("\n"))
    })
}

proptest! {
    #![proptest_config(cases(20_000))]

    /// The SDPA reader: a problem or a typed error naming a line, never a panic; a problem that
    /// parses writes back to itself and builds its LMI model.
    #[test]
    fn sdpa_files_parse_or_say_why(doc in sdpa_document()) {
        match lmi::SdpaProblem::parse(&doc) {
            Ok(p) => {
                prop_assert_eq!(lmi::SdpaProblem::parse(&p.to_sdpa_string()).unwrap(), p.clone());
                prop_assert!(p.to_problem().is_ok());
            }
            Err(e) => prop_assert!(matches!(e, lmi::LmiError::SdpaParse { line, .. } if line >= 1), "{e}"),
        }
    }
}

proptest! {
    #![proptest_config(cases(300))]

    /// Small hostile problems that parse also solve to an outcome (extreme values included).
    #[test]
    fn parsed_sdpa_problems_solve_without_panicking(doc in sdpa_document()) {
        if let Ok(p) = lmi::SdpaProblem::parse(&doc) {
            if p.m() <= 3 && p.blocks().iter().all(|b| b.side() <= 3) {
                let _ = p.solve(&lmi::SolverSettings::default(), &lmi::sdpa::SdpaTolerances::default());
            }
        }
    }
}

/// A scenario's `delay` (the channel: constant, sampled with losses, random, switching, a CSV
/// file): mostly a kind with its own keys (so the realization is reached), each an ordinary or a
/// hostile value; sometimes any keys, and kinds that do not exist.
fn delay_object() -> impl Strategy<Value = Value> {
    // Mostly plausible values (drop probabilities and counts included), else hostile ones.
    let value = prop_oneof![
        4 => (0.0f64..1.0).prop_map(|x| json!(x)),
        2 => (0u32..4).prop_map(|k| json!(k)),
        1 => entry(),
    ];
    let own = move |kind: &'static str, keys: &'static [&'static str]| {
        prop::collection::vec(value.clone(), keys.len()).prop_map(move |vals| {
            let mut m = serde_json::Map::new();
            m.insert("kind".into(), json!(kind));
            for (k, v) in keys.iter().zip(vals) {
                m.insert((*k).into(), v);
            }
            Value::Object(m)
        })
    };
    let keys = &["tau", "period", "max_drops", "drop_probability", "min", "max", "max_rate", "file"];
    let kind = prop::sample::select(vec!["constant", "sampled", "random", "switching", "csv", "lossy", ""]);
    let any_keys = (kind, object(keys, entry())).prop_map(|(kind, mut obj)| {
        obj["kind"] = json!(kind);
        obj
    });
    prop_oneof![
        2 => own("constant", &["tau"]),
        4 => own("sampled", &["period", "tau", "max_drops", "drop_probability"]),
        3 => own("random", &["min", "max", "max_rate"]),
        3 => own("switching", &["min", "max", "period"]),
        1 => own("csv", &["file"]),
        3 => any_keys,
    ]
}

/// One channel document: it parses or says why; one that parses realizes a delay (or says why)
/// whose τ(t) is finite and inside the profile's own bounds. `Ok(true)` when it was realized.
fn channel_case(delay: Value, seed: u64) -> Result<bool, TestCaseError> {
    // The paper's Example 2 scenario, its `tau` replaced by the channel, one second long.
    static EXAMPLE: std::sync::OnceLock<Value> = std::sync::OnceLock::new();
    let mut doc = EXAMPLE
        .get_or_init(|| serde_json::from_str(&std::fs::read_to_string(crate::common::example("paper-example2.json")).unwrap()).unwrap())
        .clone();
    let m = doc.as_object_mut().unwrap();
    m.remove("tau");
    m.insert("duration".into(), json!(1.0));
    m.insert("dt".into(), json!(0.01));
    m.insert("delay".into(), delay);
    let base = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/examples"));
    let s = match uuvlmi::Scenario::from_json_str(&doc.to_string(), base) {
        Ok(s) => s,
        Err(e) => {
            prop_assert!(!e.to_string().is_empty());
            return Ok(false);
        }
    };
    let profile = s.delay.expect("a parsed delay");
    let (lo, hi) = profile.bounds();
    let r = match profile.realize(seed, s.duration) {
        Ok(r) => r,
        Err(e) => {
            prop_assert!(!e.to_string().is_empty());
            return Ok(false);
        }
    };
    for k in 0..=20 {
        let t = s.duration * k as f64 / 20.0;
        for side in [uuvlmi::Side::After, uuvlmi::Side::Before] {
            let tau = r.delay(t, side);
            prop_assert!(tau.is_finite() && tau >= lo - 1e-9 && tau <= hi + 1e-9, "{doc}: tau({t}) = {tau} outside [{lo}, {hi}]");
        }
    }
    Ok(true)
}

proptest! {
    #![proptest_config(cases(25_000))]

    /// The channel keys ([`channel_case`]).
    #[test]
    fn channel_keys_parse_or_say_why(delay in delay_object(), seed in any::<u64>()) {
        channel_case(delay, seed)?;
    }
}

/// The channel fuzz is not vacuous: a good share of its documents parse and are realized.
#[test]
fn channel_fuzz_reaches_the_realization() {
    let parsed = std::cell::Cell::new(0usize);
    let mut runner = proptest::test_runner::TestRunner::new(cases(2_000));
    runner
        .run(&(delay_object(), any::<u64>()), |(d, seed)| {
            parsed.set(parsed.get() + usize::from(channel_case(d, seed)?));
            Ok(())
        })
        .unwrap();
    assert!(parsed.get() >= 200, "only {} of 2000 channel documents were realized", parsed.get());
}
