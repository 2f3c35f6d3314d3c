//! A structured fuzz run of every input-file parser (graph, gains, delay system, vehicle,
//! scenario and its channel keys, SDPA `.dat-s`): 2.2·10⁵ generated documents, valid and
//! malformed, with hostile numbers (±1e308, subnormals, huge integers), wrong types, ragged and
//! empty arrays, unknown keys; 1.2·10⁵ of them are SDPA files (8·10⁴) and channel keys (4·10⁴). Each
//! parser must return a value or a typed error, never panic; a graph or system that parses must
//! be usable (its H spectrum, its undelayed matrix are finite); an SDPA file built from known
//! parts is read exactly when it is valid, as built. Drawn from a fixed seed ([`FUZZ_SEED`]);
//! failing cases persist beside this module. The whole file runs in about 9 s in release on two
//! busy cores (measured by hand: the SDPA fuzzes 1.3 s, the channel keys 2.9 s).

use proptest::prelude::*;
use proptest::test_runner::RngSeed;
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

/// The seed every fuzz here draws from: the same documents on every run, in CI and on a
/// desk; `PROPTEST_RNG_SEED=K` draws other ones (a failing case is also kept beside this file).
const FUZZ_SEED: u64 = 0x5eed_0ff0_2222;

fn cases(n: u32) -> ProptestConfig {
    let base = proptest_config();
    let rng_seed = match base.rng_seed {
        RngSeed::Random => RngSeed::Fixed(FUZZ_SEED),
        given => given,
    };
    ProptestConfig { cases: n, rng_seed, ..base }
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

/// A field that no stage of the reader accepts, wherever it is put (`m`, the block count, a
/// block size, an entry of `c`, an entry's index or value: neither an integer nor a finite
/// number): the oracle of [`StructuredSdpa`].
fn sdpa_bad_field() -> impl Strategy<Value = &'static str> {
    prop::sample::select(vec!["x", "1.5e", "nan", "NaN", "inf", "-inf", "1e999", "-1e999", "=", "--1", "0x1"])
}

/// A value of `c` or of an entry: ordinary, extreme (all finite), in SDPA's spellings.
fn sdpa_value() -> impl Strategy<Value = &'static str> {
    prop::sample::select(vec![
        "0", "-0", "1", "-1", "2", "0.5", "-2.5", "1.0e+00", "1e308", "-1e308", "1e-320", "5e-324", "1e10", "-1e-10", "3",
    ])
}

/// How a generated line is spoiled, if it is.
#[derive(Clone, Debug)]
enum Spoil {
    /// A field replaced by one the reader refuses there.
    Field(usize, &'static str),
    /// An entry with a field too few or too many.
    Arity(bool),
    /// An entry index one past its range (matrix, block, row or column), or 0 where 1 is the first.
    Index(usize, bool),
}

/// A `.dat-s` document built from its parts, mostly well formed: the header's sizes, the `c`
/// entries and entry lines inside their ranges, with SDPA's separators (`{ } ( ) ,`), labels
/// after the sizes and `c`, comments and blank lines; some lines spoiled (`Spoil`), some
/// entries repeated. It knows whether it is valid: exactly then the reader must accept it, with
/// the sizes, costs and entries it was built from (the second route).
#[derive(Clone, Debug)]
struct StructuredSdpa {
    text: String,
    /// `Some((m, block sizes, c, entries))` when no line is spoiled and no position repeats.
    valid: Option<(usize, Vec<i64>, Vec<f64>, usize)>,
}

fn structured_sdpa() -> impl Strategy<Value = StructuredSdpa> {
    let spoil = || prop::option::weighted(0.04, (0usize..5, sdpa_bad_field()).prop_map(|(k, f)| Spoil::Field(k, f)));
    let entry_spoil = prop_oneof![
        20 => Just(None),
        1 => sdpa_bad_field().prop_flat_map(|f| (0usize..5).prop_map(move |k| Some(Spoil::Field(k, f)))),
        1 => any::<bool>().prop_map(|more| Some(Spoil::Arity(more))),
        1 => (0usize..4, any::<bool>()).prop_map(|(k, zero)| Some(Spoil::Index(k, zero))),
    ];
    let entry = (any::<u8>(), any::<u8>(), any::<u8>(), any::<u8>(), sdpa_value(), entry_spoil, 0u8..8);
    (
        1usize..=4,
        prop::collection::vec(prop_oneof![3 => 1i64..=4, 2 => -4i64..=-1], 1..=3),
        (spoil(), spoil(), spoil(), spoil()),
        prop::collection::vec(sdpa_value(), 4),
        prop::collection::vec(entry, 0..16),
        (0u8..4, 0u8..4, any::<bool>()),
    )
        .prop_map(|(m, sizes, (m_spoil, nb_spoil, size_spoil, c_spoil), c, entries, (sep, label, comment))| {
            let mut ok = m_spoil.is_none() && nb_spoil.is_none() && size_spoil.is_none() && c_spoil.is_none();
            let spoilt = |fields: Vec<String>, spoil: &Option<Spoil>| match spoil {
                Some(Spoil::Field(k, bad)) => {
                    let mut f = fields;
                    let k = k % f.len();
                    f[k] = (*bad).to_string();
                    f
                }
                _ => fields,
            };
            let join = |f: &[String]| match sep {
                0 => f.join(" "),
                1 => format!("{{{}}}", f.join(", ")),
                2 => format!("({})", f.join(",")),
                _ => f.join("\t"),
            };
            let tail = |what: &str| match label {
                0 => String::new(),
                1 => format!(" = {what}"),
                2 => " \"a label\"".to_string(),
                _ => "   ".to_string(),
            };
            let mut lines = Vec::new();
            if comment {
                lines.push("\"a comment: m, blocks, sizes, c, entries\"".to_string());
            }
            lines.push(format!("{}{}", spoilt(vec![m.to_string()], &m_spoil)[0], tail("mDIM")));
            lines.push(format!("{}{}", spoilt(vec![sizes.len().to_string()], &nb_spoil)[0], tail("nBLOCK")));
            lines.push(format!("{}{}", join(&spoilt(sizes.iter().map(i64::to_string).collect(), &size_spoil)), tail("bLOCKsTRUCT")));
            let c: Vec<&str> = c[..m].to_vec();
            lines.push(format!("{}{}", join(&spoilt(c.iter().map(|v| v.to_string()).collect(), &c_spoil)), tail("c")));
            let mut seen = std::collections::HashSet::new();
            let count = entries.len();
            for (a, b, i, j, value, spoil, blank) in entries {
                if blank == 0 {
                    lines.push(if comment { "* a comment among the entries".into() } else { String::new() });
                }
                let block = usize::from(b) % sizes.len();
                let side = sizes[block].unsigned_abs() as usize;
                let (mut i, mut j) = (usize::from(i) % side, usize::from(j) % side);
                if sizes[block] < 0 {
                    j = i;
                } else if i > j {
                    std::mem::swap(&mut i, &mut j);
                }
                let mut index = [usize::from(a) % (m + 1), block + 1, i + 1, j + 1];
                let mut fields: Vec<String> = index.iter().map(usize::to_string).collect();
                fields.push(value.to_string());
                match &spoil {
                    None => ok &= seen.insert(index),
                    Some(Spoil::Field(k, bad)) => fields[*k] = (*bad).to_string(),
                    Some(Spoil::Arity(true)) => fields.push("1".into()),
                    Some(Spoil::Arity(false)) => {
                        fields.pop();
                    }
                    Some(Spoil::Index(k, zero)) => {
                        let past = [m + 1, sizes.len() + 1, side + 1, side + 1];
                        index[*k] = if *zero && *k > 0 { 0 } else { past[*k] };
                        // Row past the side in a PSD block is also below the diagonal; both refused.
                        fields[*k] = index[*k].to_string();
                    }
                }
                ok &= spoil.is_none();
                lines.push(join(&fields));
            }
            let text = format!("{}\n", lines.join("\n"));
            let parsed_c = c.iter().map(|v| v.parse::<f64>().unwrap()).collect();
            StructuredSdpa { text, valid: ok.then_some((m, sizes, parsed_c, count)) }
        })
}

/// What every parsed or refused document must satisfy: a problem writes back to itself and
/// builds its LMI model; an error is typed and names a line of the document (or the one after
/// its end).
fn sdpa_case(doc: &str) -> Result<Option<lmi::SdpaProblem>, TestCaseError> {
    match lmi::SdpaProblem::parse(doc) {
        Ok(p) => {
            prop_assert_eq!(lmi::SdpaProblem::parse(&p.to_sdpa_string()).unwrap(), p.clone());
            prop_assert!(p.to_problem().is_ok());
            Ok(Some(p))
        }
        Err(e) => {
            let last = doc.lines().count() + 1;
            prop_assert!(matches!(e, lmi::LmiError::SdpaParse { line, .. } if (1..=last).contains(&line)), "{e}");
            Ok(None)
        }
    }
}

/// Cases of each SDPA fuzz: 60 000 of the structured documents, 20 000 of the field soup.
const SDPA_STRUCTURED_CASES: u32 = 60_000;
const SDPA_SOUP_CASES: u32 = 20_000;

proptest! {
    #![proptest_config(cases(SDPA_SOUP_CASES))]

    /// The SDPA reader on a soup of hostile fields: a problem or a typed error naming a line,
    /// never a panic ([`sdpa_case`]).
    #[test]
    fn sdpa_files_parse_or_say_why(doc in sdpa_document()) {
        sdpa_case(&doc)?;
    }
}

proptest! {
    #![proptest_config(cases(SDPA_STRUCTURED_CASES))]

    /// The SDPA reader on documents built from their parts ([`StructuredSdpa`]): accepted exactly
    /// when valid, with the sizes, costs and entries the document was built from.
    #[test]
    fn structured_sdpa_files_are_read_as_built(doc in structured_sdpa()) {
        let parsed = sdpa_case(&doc.text)?;
        match (&doc.valid, parsed) {
            (Some((m, sizes, c, entries)), Some(p)) => {
                prop_assert_eq!(p.m(), *m);
                prop_assert_eq!(p.blocks().iter().map(|b| b.sdpa_size()).collect::<Vec<_>>(), sizes.clone());
                prop_assert!(p.c().iter().zip(c).all(|(a, b)| a.to_bits() == b.to_bits()), "{:?} against {:?}", p.c(), c);
                prop_assert_eq!(p.entries().len(), *entries);
            }
            (None, None) => {}
            (Some(_), None) => prop_assert!(false, "a valid document was refused:\n{}", doc.text),
            (None, Some(_)) => prop_assert!(false, "a spoiled document was accepted:\n{}", doc.text),
        }
    }
}

/// The structured fuzz is not vacuous: both valid and spoiled documents are drawn in a good
/// share, and the valid ones have entries.
#[test]
fn structured_sdpa_fuzz_reaches_both_sides() {
    let (valid, with_entries) = (std::cell::Cell::new(0usize), std::cell::Cell::new(0usize));
    let mut runner = proptest::test_runner::TestRunner::new(cases(2_000));
    runner
        .run(&structured_sdpa(), |doc| {
            if let Some((.., entries)) = doc.valid {
                valid.set(valid.get() + 1);
                with_entries.set(with_entries.get() + usize::from(entries > 0));
            }
            Ok(())
        })
        .unwrap();
    let (valid, with_entries) = (valid.get(), with_entries.get());
    assert!((300..=1700).contains(&valid), "{valid} of 2000 structured documents are valid");
    assert!(with_entries >= valid / 2, "only {with_entries} of {valid} valid documents have entries");
}

proptest! {
    #![proptest_config(cases(2_000))]

    /// Small hostile problems that parse also solve to an outcome (extreme values included):
    /// about 300 of these documents are solved (1–2 ms each).
    #[test]
    fn parsed_sdpa_problems_solve_without_panicking(doc in prop_oneof![1 => sdpa_document(), 3 => structured_sdpa().prop_map(|d| d.text)]) {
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

/// Cases of the channel-key fuzz.
const CHANNEL_CASES: u32 = 40_000;

proptest! {
    #![proptest_config(cases(CHANNEL_CASES))]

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
