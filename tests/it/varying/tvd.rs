//! Time-varying and interval delay certificates (src/varying/tvd/) against independent routes (the
//! polynomial algebra behind them is unit-tested in src/varying/tvd/polynomial.rs): the published
//! Jensen and Wirtinger values at μ = 0, the exact constant-delay margin (no certificate may exceed it), and simulations of the delay equation
//! with delay profiles inside the certified range.

use nalgebra::DMatrix;
use proptest::prelude::*;

use crate::common::proptest_config;
use uuvlmi::{
    check_time_varying, exact_delay_margin, max_certified_range_end, time_varying_hierarchy, DelayRange, DelaySystem, LkfSystem, RateBound,
    TvdSettings,
};

fn textbook() -> DelaySystem {
    DelaySystem::from_rows(&[vec![-2.0, 0.0], vec![0.0, -0.9]], &[vec![-1.0, 0.0], vec![-1.0, -1.0]]).unwrap()
}

/// Gu, Kharitonov & Chen, Stability of Time-Delay Systems (2003): stable exactly for constant
/// delays in (0.10017, 1.71785).
fn gu_kharitonov_chen() -> DelaySystem {
    DelaySystem::from_rows(&[vec![0.0, 1.0], vec![-2.0, 0.1]], &[vec![0.0, 0.0], vec![1.0, 0.0]]).unwrap()
}

fn exact(system: &DelaySystem) -> f64 {
    exact_delay_margin(system).unwrap().max_tau().expect("finite exact margin")
}

/// At μ = 0 the range `[0, h]` holds constant delays only, and with the reciprocally convex
/// combination the criterion gives the constant-delay values: Jensen 4.472 and Wirtinger 6.059
/// (Seuret & Gouaisbaut, Automatica 49, 2013; SCL 81, 2015, Table 1).
#[test]
fn constant_rate_reproduces_the_published_jensen_and_wirtinger_bounds() {
    let system = LkfSystem::full(&textbook());
    let e = exact(&textbook());
    for (order, published) in [(0, 4.472), (1, 6.059)] {
        let m = max_certified_range_end(&system, order, 0.0, RateBound::Bounded(0.0), e, &TvdSettings::default()).unwrap();
        let h = m.certified.expect("certified");
        assert!((h - published).abs() < 1e-3, "order {order}: {h} vs {published}");
        assert!(m.tested.contains(&(h, true)));
    }
}

/// Every certified `τ2` is below the exact constant-delay margin (constant delays are among the
/// profiles covered), non-increasing in the rate bound, and the reported value re-verifies.
#[test]
fn textbook_rates_below_exact_and_ordered() {
    let delay_system = textbook();
    let system = LkfSystem::full(&delay_system);
    let report = exact_delay_margin(&delay_system).unwrap();
    let e = report.max_tau().unwrap();
    let settings = TvdSettings::default();
    let mut previous: Option<Vec<Option<f64>>> = None;
    for rate in [RateBound::Bounded(0.0), RateBound::Bounded(0.5), RateBound::Unknown] {
        let r = time_varying_hierarchy(&system, 1, 0.0, rate, &report, &settings).unwrap();
        assert_eq!(r.upper, Some(e));
        let values = r.by_order();
        for (order, v) in values.iter().enumerate() {
            let h = v.expect("certified");
            assert!(h < e, "{rate:?} order {order}: {h} >= exact {e}");
            let again = check_time_varying(&system, order, &DelayRange::new(0.0, h, rate).unwrap(), &settings).unwrap();
            assert!(again.certified, "{rate:?} order {order}: {h} does not re-verify");
            if let Some(prev) = &previous {
                let p = prev[order].unwrap();
                // A larger set of delay profiles: at most the previous bound (to the bisection tolerance).
                assert!(h <= p * (1.0 + 2.0 * settings.rel_tol), "{rate:?} order {order}: {h} > {p}");
            }
        }
        previous = Some(values);
    }
}

/// A system unstable at delay 0 has no range starting at 0, but a range inside its stability
/// window (0.10017, 1.71785) is certified from a delay inside it, never beyond the window.
#[test]
fn interval_delay_inside_a_window_of_a_system_unstable_at_zero() {
    let delay_system = gu_kharitonov_chen();
    let report = exact_delay_margin(&delay_system).unwrap();
    assert!(!report.stable_at_zero);
    let w = report.stability_windows[0];
    assert!((w.start - 0.10017).abs() < 1e-5 && (w.end.unwrap() - 1.71785).abs() < 1e-5, "{w:?}");
    let system = LkfSystem::full(&delay_system);
    let settings = TvdSettings::default();
    let at_zero = time_varying_hierarchy(&system, 1, 0.0, RateBound::Bounded(0.0), &report, &settings).unwrap();
    assert!(at_zero.orders.is_empty() && at_zero.note.as_deref().is_some_and(|n| n.contains("not asymptotically stable")));
    let inside = time_varying_hierarchy(&system, 2, 0.3, RateBound::Bounded(0.0), &report, &settings).unwrap();
    assert_eq!(inside.upper, w.end);
    let best = inside.orders.last().unwrap().certified.expect("order 2 certifies a range inside the window");
    assert!(best > 0.3 && best < w.end.unwrap(), "{best}");
    // Soundness: a range reaching past the window is never certified.
    let beyond = DelayRange::new(0.3, w.end.unwrap() * 1.01, RateBound::Bounded(0.0)).unwrap();
    assert!(!check_time_varying(&system, 2, &beyond, &settings).unwrap().certified);
}

/// `ẋ = A x + A_d x(t − τ(t))` by Heun's method with linear interpolation of the history; the
/// largest `|x|` over the last fifth of the run relative to the first.
fn decay_ratio(system: &DelaySystem, tau: &dyn Fn(f64) -> f64, tau_max: f64, duration: f64) -> f64 {
    let dt = 1e-3;
    let n = system.dim();
    let lag = (tau_max / dt).ceil() as usize + 2;
    let steps = (duration / dt) as usize;
    let mut xs: Vec<DMatrix<f64>> = vec![DMatrix::from_element(n, 1, 1.0); lag + 1];
    let at = |xs: &[DMatrix<f64>], t_index: f64| -> DMatrix<f64> {
        let i = t_index.floor() as usize;
        let f = t_index - i as f64;
        &xs[i] * (1.0 - f) + &xs[(i + 1).min(xs.len() - 1)] * f
    };
    for k in 0..steps {
        let t = k as f64 * dt;
        let now = xs.len() - 1;
        let d0 = at(&xs, now as f64 - tau(t) / dt);
        let f0 = &system.a * &xs[now] + &system.ad * d0;
        let predictor = &xs[now] + &f0 * dt;
        xs.push(predictor.clone());
        let d1 = at(&xs, (now + 1) as f64 - tau(t + dt) / dt);
        let f1 = &system.a * &predictor + &system.ad * d1;
        let last = xs.len() - 1;
        xs[last] = &xs[now] + (f0 + f1) * (0.5 * dt);
    }
    let tail = steps / 5;
    let late = xs[xs.len() - tail..].iter().map(|x| x.norm()).fold(0.0, f64::max);
    late / xs[lag].norm()
}

/// Simulated profiles inside the certified ranges decay: a fast-switching delay (rate unknown)
/// and a sinusoid at the rate bound.
#[test]
fn simulations_inside_certified_ranges_decay() {
    let delay_system = textbook();
    let system = LkfSystem::full(&delay_system);
    let settings = TvdSettings::default();
    let e = exact(&delay_system);
    let unknown = max_certified_range_end(&system, 1, 0.0, RateBound::Unknown, e, &settings).unwrap().certified.unwrap();
    let h = 0.95 * unknown;
    let switching = move |t: f64| if (t / 0.37).floor() as i64 % 2 == 0 { h } else { 0.0 };
    assert!(decay_ratio(&delay_system, &switching, h, 60.0) < 1e-3);
    let mu = 0.5;
    let bounded = max_certified_range_end(&system, 1, 0.0, RateBound::Bounded(mu), e, &settings).unwrap().certified.unwrap();
    let h = 0.95 * bounded;
    // τ(t) = h/2 (1 + sin(ωt)) has |τ̇| ≤ hω/2 = μ.
    let omega = 2.0 * mu / h;
    let sinusoid = move |t: f64| 0.5 * h * (1.0 + (omega * t).sin());
    assert!(decay_ratio(&delay_system, &sinusoid, h, 60.0) < 1e-3);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, ..proptest_config() })]

    /// Random stable 2×2 systems: any certified τ2 (τ1 = 0, any rate bound) is below the exact
    /// constant-delay margin.
    #[test]
    fn certified_range_end_never_exceeds_the_exact_margin(
        a in proptest::collection::vec(-2.0f64..1.0, 4),
        ad in proptest::collection::vec(-1.5f64..1.5, 4),
        mu in prop_oneof![Just(None), (0.0f64..1.5).prop_map(Some)],
        order in 0usize..=2,
    ) {
        let system = DelaySystem::from_rows(&[a[0..2].to_vec(), a[2..4].to_vec()], &[ad[0..2].to_vec(), ad[2..4].to_vec()]).unwrap();
        let report = exact_delay_margin(&system).unwrap();
        prop_assume!(report.stable_at_zero);
        let rate = mu.map_or(RateBound::Unknown, RateBound::Bounded);
        let settings = TvdSettings { rel_tol: 1e-2, h_cap: 50.0, ..TvdSettings::default() };
        let r = time_varying_hierarchy(&LkfSystem::full(&system), order, 0.0, rate, &report, &settings).unwrap();
        if let (Some(h), Some(exact)) = (r.orders.last().and_then(|m| m.certified), report.max_tau()) {
            prop_assert!(h < exact, "certified {} >= exact {}", h, exact);
        }
    }
}

fn json_of(out: &std::process::Output) -> serde_json::Value {
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&out.stderr)))
}

/// `delay-system --mu`: the JSON keys, the library's numbers, exit codes and field-naming errors.
#[test]
fn delay_system_cli_time_varying() {
    let system = crate::common::example("systems/textbook.json");
    let out = crate::common::uuvlmi(&["delay-system", "--system", &system, "--mu", "0.5", "--order", "1", "--json"]);
    assert_eq!(out.status.code(), Some(0));
    let v = json_of(&out);
    let tv = &v["max_tau"]["time_varying"];
    assert_eq!(tv["mu"], 0.5);
    assert_eq!(tv["rate"], "bounded");
    assert_eq!(tv["tau_min"], 0.0);
    let by_order: Vec<f64> = tv["by_order"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let lib = max_certified_range_end(
        &LkfSystem::full(&textbook()),
        1,
        0.0,
        RateBound::Bounded(0.5),
        exact(&textbook()),
        &TvdSettings::default(),
    )
    .unwrap()
    .certified
    .unwrap();
    // The CLI seeds order 1 with order 0's value, so the two bisections differ within the tolerance.
    assert!((by_order[1] - lib).abs() <= 2e-4 * lib, "{} vs {lib}", by_order[1]);
    assert!(by_order[1] < v["max_tau"]["exact"].as_f64().unwrap());
    assert_eq!(v["time_varying"]["orders"][1]["order"], 1);
    let unknown = json_of(&crate::common::uuvlmi(&["delay-system", "--system", &system, "--mu", "unknown", "--order", "0", "--json"]));
    assert_eq!(unknown["max_tau"]["time_varying"]["rate"], "unknown");
    assert!(unknown["max_tau"]["time_varying"]["mu"].is_null());
    for (args, field) in
        [(vec!["--mu", "-1"], "--mu"), (vec!["--mu", "fast"], "--mu"), (vec!["--mu", "0.1", "--tau-min", "-2"], "--tau-min")]
    {
        let mut all = vec!["delay-system", "--system", system.as_str()];
        all.extend(args.iter().copied());
        let out = crate::common::uuvlmi(&all);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(String::from_utf8_lossy(&out.stderr).contains(field), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    }
}

/// `margin --mu` on every shipped topology with the paper's Example 2 gains: the certified τ2
/// never exceeds the exact margin of the nominal loop; `--sample-period` and `--tau --max-drops`
/// are two routes to the same boundary (the largest delay for a period, the largest period for
/// that delay).
#[test]
fn margin_cli_time_varying_and_sampled() {
    let gains = crate::common::example("gains/paper-example2.json");
    for (name, _) in crate::common::shipped_topologies() {
        let graph = crate::common::example(&format!("graphs/{name}.json"));
        let v = json_of(&crate::common::uuvlmi(&[
            "margin",
            "--graph",
            &graph,
            "--gains",
            &gains,
            "--methods",
            "exact",
            "--mu",
            "unknown",
            "--order",
            "1",
            "--json",
        ]));
        let exact = v["max_tau"]["exact"].as_f64().unwrap();
        for h in v["max_tau"]["time_varying"]["by_order"].as_array().unwrap() {
            let h = h.as_f64().expect("certified");
            assert!(h > 0.0 && h < exact, "{name}: {h} vs exact {exact}");
        }
    }
    let graph = crate::common::example("graphs/path-ends.json");
    let base = ["margin", "--graph", graph.as_str(), "--gains", gains.as_str(), "--methods", "exact", "--order", "1", "--json"];
    let mut args = base.to_vec();
    args.extend(["--sample-period", "0.05", "--max-drops", "2"]);
    let v = json_of(&crate::common::uuvlmi(&args));
    let tau = v["max_tau"]["sampled"].as_f64().expect("some delay certified");
    assert_eq!(v["details"]["sampled"]["quantity"], "delay");
    let tau_text = format!("{tau}");
    let mut args = base.to_vec();
    args.extend(["--tau", tau_text.as_str(), "--max-drops", "2"]);
    let v = json_of(&crate::common::uuvlmi(&args));
    let period = v["max_sample_period"].as_f64().expect("some period certified");
    // Both searches stop within rel_tol 1e-4 of the boundary τ + 3 T_s = const.
    assert!((tau + 3.0 * period - (tau + 3.0 * 0.05)).abs() < 1e-3, "period {period} at tau {tau}");
    let mut args = base.to_vec();
    args.extend(["--tau", "0.1", "--sample-period", "0.05", "--max-drops", "1"]);
    let out = crate::common::uuvlmi(&args);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--sample-period"));
}

/// The all-vehicles output form of the tracking loop is an exact factorization of the delayed term.
#[test]
fn all_outputs_factorization_is_exact() {
    let gains = uuvlmi::Gains::from_path(crate::common::example("gains/paper-example2.json")).unwrap();
    for (name, graph) in crate::common::shipped_topologies() {
        let s = uuvlmi::tracking_all_outputs(&graph, gains.kp, gains.kv).unwrap();
        let full = uuvlmi::tracking_delay_system(&graph, gains.kp, gains.kv).unwrap();
        assert_eq!(&s.bd * &s.c, full.ad, "{name}");
        assert_eq!(s.a, full.a, "{name}");
    }
}

/// `margin --graphs`: the certified delay of a set is below the smallest exact margin of its
/// members, a set of one graph certifies at least what the set of three does, and a simulation
/// that switches among the three loops every 0.3 s with a constant delay at 0.95 of the
/// certified bound decays.
#[test]
fn switching_set_below_smallest_member_and_simulated() {
    let gains = crate::common::example("gains/paper-example2.json");
    let set = crate::common::example("graph-sets/path-three.json");
    let out = crate::common::uuvlmi(&["margin", "--graphs", &set, "--gains", &gains, "--order", "0", "--json"]);
    assert_eq!(out.status.code(), Some(0));
    let v = json_of(&out);
    let exact_min = v["max_tau"]["exact_min"].as_f64().unwrap();
    let exact: Vec<f64> = v["max_tau"]["exact"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert_eq!(exact_min, exact.iter().copied().fold(f64::INFINITY, f64::min));
    let h = v["max_tau"]["switching"]["by_order"][0].as_f64().expect("certified");
    assert!(h > 0.0 && h < exact_min, "{h} vs {exact_min}");
    let single = crate::common::example("graphs/path-ends.json");
    let one = tempfile_set(&single);
    let v1 = json_of(&crate::common::uuvlmi(&["margin", "--graphs", &one, "--gains", &gains, "--order", "0", "--json"]));
    let h1 = v1["max_tau"]["switching"]["by_order"][0].as_f64().unwrap();
    assert!(h1 >= h * (1.0 - 2.0 * uuvlmi::app::switching::SET_REL_TOL), "one graph {h1} < set {h}");
    let g = uuvlmi::Gains::from_path(&gains).unwrap();
    let loops: Vec<DelaySystem> = ["path-end", "path-ends", "path-middle"]
        .iter()
        .map(|n| {
            let graph = uuvlmi::Graph::from_path(crate::common::example(&format!("graphs/{n}.json"))).unwrap();
            uuvlmi::tracking_delay_system(&graph, g.kp, g.kv).unwrap()
        })
        .collect();
    assert!(switched_decay_ratio(&loops, 0.3, 0.95 * h, 80.0) < 1e-2);
    // Bad sets name the field.
    let bad = crate::common::temp_file("tvd", "bad-set.json", "{\"graphs\": []}");
    let out = crate::common::uuvlmi(&["margin", "--graphs", &bad, "--gains", &gains]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--graphs"));
}

fn tempfile_set(graph: &str) -> String {
    crate::common::temp_file("tvd", "one-graph-set.json", &format!("{{\"graphs\": [{:?}]}}", graph))
}

/// Heun integration of `ẋ = A_σ x + A_d,σ x(t − h)`, `σ` cycling through `systems` every `dwell`.
fn switched_decay_ratio(systems: &[DelaySystem], dwell: f64, h: f64, duration: f64) -> f64 {
    let dt = 1e-3;
    let n = systems[0].dim();
    let lag = (h / dt).round() as usize;
    let steps = (duration / dt) as usize;
    let mut xs: Vec<DMatrix<f64>> = vec![DMatrix::from_element(n, 1, 1.0); lag + 1];
    for k in 0..steps {
        let s = &systems[((k as f64 * dt / dwell).floor() as usize) % systems.len()];
        let now = xs.len() - 1;
        let f0 = &s.a * &xs[now] + &s.ad * &xs[now - lag];
        let predictor = &xs[now] + &f0 * dt;
        let f1 = &s.a * &predictor + &s.ad * &xs[now + 1 - lag];
        let next = &xs[now] + (f0 + f1) * (0.5 * dt);
        xs.push(next);
    }
    let tail = steps / 5;
    xs[xs.len() - tail..].iter().map(|x| x.norm()).fold(0.0, f64::max) / xs[lag].norm()
}

/// Falsification: no profile inside a certified range grows (0.95 of the order-1 bound, bounded and
/// unknown rate, 100 seeds plus refinement), and every counterexample found lies above the
/// certified bound; for an unknown rate a sawtooth destabilizes the textbook system well below
/// its exact constant-delay margin (time variation itself is destabilizing), which the search
/// finds.
#[test]
fn falsification_finds_nothing_inside_certified_ranges() {
    use uuvlmi::{certificate_gap, falsify, FalsifySettings};
    let delay_system = textbook();
    let system = LkfSystem::full(&delay_system);
    let e = exact(&delay_system);
    let settings = FalsifySettings::default();
    for rate in [RateBound::Bounded(0.5), RateBound::Unknown] {
        let certified = max_certified_range_end(&system, 1, 0.0, rate, e, &TvdSettings::default()).unwrap().certified.unwrap();
        let inside = falsify(&delay_system, &DelayRange::new(0.0, 0.95 * certified, rate).unwrap(), &settings).unwrap();
        assert!(!inside.diverged && inside.max_growth < 0.0, "{rate:?}: growth {} with {:?}", inside.max_growth, inside.worst);
        assert!(inside.simulations >= 100);
    }
    let certified = max_certified_range_end(&system, 1, 0.0, RateBound::Unknown, e, &TvdSettings::default()).unwrap().certified.unwrap();
    let gap = certificate_gap(&delay_system, 0.0, RateBound::Unknown, certified, 0.95, e, 12, &settings).unwrap();
    let t = gap.smallest_counterexample.expect("a destabilizing fast-varying delay below the exact margin");
    assert!(t > certified && t < e, "{t} vs certified {certified}, exact {e}");
    // The CLI reports the same search.
    let out = crate::common::uuvlmi(&[
        "delay-system",
        "--system",
        &crate::common::example("systems/textbook.json"),
        "--mu",
        "unknown",
        "--order",
        "1",
        "--falsify",
        "--json",
    ]);
    let v = json_of(&out);
    assert_eq!(v["falsification"]["at_certified"]["diverged"], false);
    assert!(v["falsification"]["smallest_counterexample"].as_f64().unwrap() > v["falsification"]["certified"].as_f64().unwrap());
}

/// `margin --falsify`: on the nominal tracking loop nothing grows at 0.95 of the unknown-rate
/// certificate, and any counterexample found lies above the certified bound.
#[test]
fn margin_falsify_on_the_tracking_loop() {
    let out = crate::common::uuvlmi(&[
        "margin",
        "--graph",
        &crate::common::example("graphs/path-ends.json"),
        "--gains",
        &crate::common::example("gains/paper-example2.json"),
        "--methods",
        "exact",
        "--mu",
        "unknown",
        "--order",
        "0",
        "--falsify",
        "--json",
    ]);
    let v = json_of(&out);
    let f = &v["details"]["falsification"];
    assert_eq!(f["at_certified"]["diverged"], false);
    assert!(f["at_certified"]["max_growth"].as_f64().unwrap() < 0.0);
    if let Some(t) = f["smallest_counterexample"].as_f64() {
        assert!(t > f["certified"].as_f64().unwrap());
    }
    // The human report carries the same search (it was left out of it).
    let args = [
        "margin",
        "--graph",
        &crate::common::example("graphs/path-ends.json"),
        "--gains",
        &crate::common::example("gains/paper-example2.json"),
    ];
    let human = crate::common::uuvlmi(&[&args[..], &["--methods", "exact", "--mu", "unknown", "--order", "0", "--falsify"]].concat());
    let text = String::from_utf8_lossy(&human.stdout);
    let simulations = f["at_certified"]["simulations"].as_u64().unwrap();
    assert!(text.contains(&format!("Falsification ({simulations} simulations")), "{text}");
    assert!(text.contains("no divergence found"), "{text}");
}

/// Average dwell time: at τ = 0.6 (above what one functional certifies for the three-graph set,
/// below every member's exact margin) one functional per graph certifies switching with a dwell
/// time `ln μ/(2α)`; the reported point re-verifies, and a simulation switching periodically at
/// 1.2 × that dwell time decays.
#[test]
fn dwell_time_certificate_and_simulation() {
    use uuvlmi::{dwell_problem, min_dwell_time, DwellSettings};
    let g = uuvlmi::Gains::from_path(crate::common::example("gains/paper-example2.json")).unwrap();
    let graphs: Vec<uuvlmi::Graph> = ["path-end", "path-ends", "path-middle"]
        .iter()
        .map(|n| uuvlmi::Graph::from_path(crate::common::example(&format!("graphs/{n}.json"))).unwrap())
        .collect();
    let tau = 0.6;
    let systems: Vec<LkfSystem> = graphs.iter().map(|gr| uuvlmi::tracking_all_outputs(gr, g.kp, g.kv).unwrap()).collect();
    let alpha_max = graphs.iter().map(|gr| uuvlmi::tracking_decay_rate(gr, g.kp, g.kv, tau).unwrap().exact).fold(f64::INFINITY, f64::min);
    assert!(alpha_max > 0.0);
    let settings = DwellSettings { alphas: 2, bisections: 6, ..DwellSettings::default() };
    let d = min_dwell_time(&systems, 1, tau, alpha_max, &settings).unwrap();
    let best = d.best.expect("a dwell time is certified");
    let (alpha, mu, dwell) = (best.alpha, best.mu.unwrap(), best.dwell_time.unwrap());
    assert!(mu > 1.0 && dwell > 0.0 && alpha < alpha_max, "{best:?}");
    let again = dwell_problem(&systems, 1, tau, alpha, mu, settings.lkf.margin).unwrap().solve(&settings.lkf.solver).unwrap();
    assert!(again.certified());
    let loops: Vec<DelaySystem> = graphs.iter().map(|gr| uuvlmi::tracking_delay_system(gr, g.kp, g.kv).unwrap()).collect();
    assert!(switched_decay_ratio(&loops, 1.2 * dwell, tau, 120.0) < 1e-2);
}

/// The search refuses work it cannot do honestly: a range of delays so long (or a system so fast)
/// that one simulation would need more than the step limit is an error with the numbers, and a
/// fast system gets a step that resolves it (no integrator blow-up posing as a counterexample).
#[test]
fn falsification_bounds_its_work_and_resolves_fast_systems() {
    use uuvlmi::{falsify, FalsifySettings};
    let settings = FalsifySettings { samples: 5, refinements: 1, ..FalsifySettings::default() };
    let long = DelayRange::new(0.0, 900.0, RateBound::Unknown).unwrap();
    let err = falsify(&textbook(), &long, &settings).unwrap_err().to_string();
    assert!(err.contains("RK4 steps") && err.contains("limit"), "{err}");
    // ẋ = −400 x − 100 x(t − τ): stable for every delay (|A_d| < |A|); dt = 0.01 would be far
    // outside RK4's region (|λ dt| = 4).
    let fast = DelaySystem::from_rows(&[vec![-400.0]], &[vec![-100.0]]).unwrap();
    let f = falsify(&fast, &DelayRange::new(0.0, 0.5, RateBound::Unknown).unwrap(), &settings).unwrap();
    assert!(!f.diverged && f.max_growth < 0.0 && f.dt <= 0.5 / 500.0, "{f:?}");
}

#[test]
fn tiny_constant_delays_are_certified_through_the_delay_range_and_say_so() {
    // The constant-delay LMI stops resolving path-ends with the paper's gains between 1e-8 and
    // 1e-9 s (measured: Infeasible / Stopped); the range [0, tau] of any rate certifies down to
    // 1e-300, and its certificate covers the constant tau. Second route: the exact analysis
    // finds the loop stable at every one of these delays.
    use uuvlmi::app::check::{check, CheckRequest};
    use uuvlmi::{check_constant_delay, DelayRoute};
    let graph = uuvlmi::Graph::from_path(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/graphs/path-ends.json")).unwrap();
    let system = uuvlmi::LkfSystem::tracking(&graph, 1.5, 3.0).unwrap();
    let exact = uuvlmi::tracking_exact_margin(&graph, 1.5, 3.0).unwrap();
    for tau in [1e-9, 1e-12, 1e-300] {
        assert_eq!(exact.is_stable_at(tau), Some(true));
        for order in 0..=2 {
            let c = check_constant_delay(&system, order, tau, &Default::default()).unwrap();
            assert!(c.certified(), "order {order} at {tau:e}");
            if order > 0 {
                assert_eq!(c.route(), DelayRoute::Range, "order {order} at {tau:e}: the constant LMI was expected to fail");
            }
        }
        let report =
            check(&CheckRequest::new(graph.clone(), uuvlmi::Gains::pd(1.5, 3.0), "bessel-legendre:2", Some(tau)).unwrap()).unwrap();
        assert!(report.certified && report.tau == tau);
        assert!(report.covers.as_deref().unwrap().contains("every delay tau(t) in [0, tau]"));
        assert!(report.notes.iter().any(|n| n.contains("time-varying functional on [0, tau]")), "{:?}", report.notes);
    }
    // Where the constant LMI resolves the loop it decides, and a failure there is not retried.
    assert_eq!(check_constant_delay(&system, 2, 1e-3, &Default::default()).unwrap().route(), DelayRoute::Constant);
    let unstable = check_constant_delay(&system, 1, 1.5 * exact.max_tau().unwrap(), &Default::default()).unwrap();
    assert!(!unstable.certified() && unstable.route() == DelayRoute::Constant);
}

#[test]
fn the_exact_decay_rate_at_a_tiny_delay_is_the_delay_free_one() {
    // At tau = 1e-300 the roots are those of A + A_d to double precision (second route: the
    // delay-free eigenvalues, computed here by nalgebra).
    let graph = uuvlmi::Graph::from_path(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/graphs/path-ends.json")).unwrap();
    let system = uuvlmi::tracking_delay_system(&graph, 1.5, 3.0).unwrap();
    let abscissa = (&system.a + &system.ad).complex_eigenvalues().iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max);
    for tau in [1e-15, 1e-300] {
        let rate = uuvlmi::tracking_decay_rate(&graph, 1.5, 3.0, tau).unwrap();
        assert!((rate.exact + abscissa).abs() < 1e-9, "tau {tau:e}: {} against {}", rate.exact, -abscissa);
    }
}

#[test]
fn a_tiny_lower_end_or_a_tiny_range_is_certified_as_the_range_containing_it() {
    // [1e-9, 0.5] with |tau'| <= 0.5 on path-ends: the segment [0, 1e-9] of the functional is
    // beyond the solver (order 1 reached tau_max = 0.162 from 1e-9 against 0.617 from 0); the
    // range [0, 0.5] contains it and is what the check certifies and reports.
    use uuvlmi::{check_time_varying, DelayRange, RateBound, TvdSettings};
    let graph = uuvlmi::Graph::from_path(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/graphs/path-ends.json")).unwrap();
    let system = uuvlmi::LkfSystem::tracking(&graph, 1.5, 3.0).unwrap();
    let asked = DelayRange::new(1e-9, 0.5, RateBound::Bounded(0.5)).unwrap();
    let c = check_time_varying(&system, 1, &asked, &TvdSettings::default()).unwrap();
    assert!(c.certified);
    assert_eq!((c.range.tau_min, c.range.tau_max, c.range.rate), (0.0, 0.5, RateBound::Bounded(0.5)));
    // A range of tiny delays with a bounded rate is certified with any rate (a superset).
    let tiny = DelayRange::new(0.0, 1e-300, RateBound::Bounded(0.0)).unwrap();
    let c = check_time_varying(&system, 1, &tiny, &TvdSettings::default()).unwrap();
    assert!(c.certified && c.range.rate == RateBound::Unknown);
    // A lower end the solver resolves is kept.
    let kept = DelayRange::new(0.1, 0.5, RateBound::Bounded(0.5)).unwrap();
    assert_eq!(check_time_varying(&system, 1, &kept, &TvdSettings::default()).unwrap().range, kept);
}

#[test]
fn tiny_delays_get_a_certified_decay_rate_from_the_range_with_both_ends_of_the_shift() {
    // The constant-delay LMI of the α-shifted loop stops resolving path-ends between 1e-8 and
    // 1e-9 s, so the certified decay rate was none there. The range [0, tau] of any rate, with one
    // certificate for the delayed gains B_d and e^(alpha tau) B_d, certifies it down to 1e-300.
    // Second routes: the exact rate bounds it from above (and the constant route at 1e-5 agrees
    // to the bisection's tolerance), and the certified point satisfies the LMI of a gain strictly
    // between the two ends, which is what the convexity argument claims.
    use uuvlmi::{certified_decay_rate_at, check_common, tvd_problem_common};
    use uuvlmi::{BesselLegendre, DelayRoute, LkfSettings, DECAY_REL_TOL};
    let graph = uuvlmi::Graph::from_path(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/graphs/path-ends.json")).unwrap();
    let system = LkfSystem::tracking(&graph, 1.5, 3.0).unwrap();
    let settings = LkfSettings::default();
    let rate_at = |tau: f64| uuvlmi::tracking_decay_rate(&graph, 1.5, 3.0, tau).unwrap().exact;
    let reference = BesselLegendre::new(&system, 2, &settings).and_then(|bl| bl.certified_decay_rate(1e-5, rate_at(1e-5))).unwrap();
    assert_eq!(reference.route, DelayRoute::Constant);
    let reference = reference.certified.unwrap();
    for tau in [1e-9, 1e-12, 1e-300] {
        let exact = rate_at(tau);
        let out = certified_decay_rate_at(&system, tau, 2, exact, &settings).unwrap();
        // The constant route cannot resolve 1e-300 (S/tau terms); at 1e-9 and 1e-12 it fails
        // today (measured), and whichever route decides must certify.
        if tau < 1e-100 {
            assert_eq!(out.route, DelayRoute::Range);
        }
        let alpha = out.certified.unwrap_or_else(|| panic!("nothing certified at {tau:e}"));
        assert!(alpha <= exact && alpha >= exact * (1.0 - 2.0 * DECAY_REL_TOL), "{alpha} vs exact {exact} at {tau:e}");
        assert!((alpha - reference).abs() <= 2.0 * DECAY_REL_TOL * reference, "{alpha} vs the constant route's {reference}");
        // The point certified for both ends also satisfies the LMI of the shift's midpoint gain.
        let shift = |c: f64| {
            let n = system.dim();
            LkfSystem::factored(&system.a + DMatrix::identity(n, n) * alpha, &system.bd * c, system.c.clone()).unwrap()
        };
        let range = DelayRange::new(0.0, tau, RateBound::Unknown).unwrap();
        let ends = [shift(1.0), shift((alpha * tau).exp())];
        let both = check_common(&ends, 2, &range, &TvdSettings::default()).unwrap();
        assert!(both.certified);
        let middle = tvd_problem_common(&[shift((0.5 * alpha * tau).exp())], 2, &range, TvdSettings::default().margin).unwrap();
        let at_middle = middle.check_point(both.solution.point().to_vec(), &both.solution, &Default::default()).unwrap();
        assert!(at_middle.certified(), "{:?}", at_middle.verdict);
    }
    // The convexity claim where it has teeth (at the tiny delays above the two end gains differ
    // by 1e-10 or not at all): one certificate of the range [0, 0.1] for the delayed gains B_d and
    // 1.5 B_d satisfies the LMI of every gain between, checked at three interior points.
    let range = DelayRange::new(0.0, 0.1, RateBound::Unknown).unwrap();
    let gain = |c: f64| LkfSystem::factored(system.a.clone(), &system.bd * c, system.c.clone()).unwrap();
    let both = check_common(&[gain(1.0), gain(1.5)], 2, &range, &TvdSettings::default()).unwrap();
    assert!(both.certified, "{:?}", both.verdict);
    for c in [1.1, 1.25, 1.43] {
        let inner = tvd_problem_common(&[gain(c)], 2, &range, TvdSettings::default().margin).unwrap();
        let at = inner.check_point(both.solution.point().to_vec(), &both.solution, &Default::default()).unwrap();
        assert!(at.certified(), "gain {c}: {:?}", at.verdict);
    }
}

#[test]
fn tiny_delays_get_a_certified_l2_gain_from_order_zero_and_say_so() {
    // At 1e-300 the order-2 L2 LMI (S/tau in V > 0) certified nothing; order 0 has no such terms.
    // Second route: the exact L2 gain (frequency sweep) bounds the certificate from below, and
    // at 1e-9, where order 2 still resolves the loop, the two orders agree to 2e-4.
    use uuvlmi::app::performance::{performance, PerformanceRequest};
    let graph = uuvlmi::Graph::from_path(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/graphs/path-ends.json")).unwrap();
    let at =
        |tau: f64| performance(&PerformanceRequest::new(graph.clone(), uuvlmi::Gains::pd(1.5, 3.0), tau, 0.0, Some(2)).unwrap()).unwrap();
    let small = at(1e-9);
    assert_eq!(small.l2_gain.order, Some(2));
    let reference = small.l2_gain.certified.unwrap();
    let tiny = at(1e-300);
    assert_eq!(tiny.l2_gain.order, Some(0), "{:?}", tiny.notes);
    let (gamma, exact) = (tiny.l2_gain.certified.unwrap(), tiny.l2_gain.exact.unwrap());
    assert!(gamma >= exact && gamma <= exact * (1.0 + 1e-3), "{gamma} vs exact {exact}");
    assert!((gamma - reference).abs() <= 2e-4 * reference, "{gamma} vs order 2 at 1e-9: {reference}");
    assert!(tiny.notes.iter().any(|n| n.contains("certified at order 0")), "{:?}", tiny.notes);
    assert!(tiny.contradictions.is_empty(), "{:?}", tiny.contradictions);
}

#[test]
fn a_dwell_time_at_a_tiny_delay_falls_back_to_order_zero_and_says_so() {
    // `margin --graphs --dwell-at 1e-300` certified nothing at the default order 1 (S/tau terms);
    // order 0 certifies, and its dwell time agrees with order 1's at 1e-9, where order 1 still
    // resolves the loops (the second route: the same set, another functional).
    let dwell = |tau: &str| {
        let o = crate::common::uuvlmi(&[
            "margin",
            "--graphs",
            &crate::common::example("graph-sets/path-three.json"),
            "--gains",
            &crate::common::example("gains/paper-example2.json"),
            "--dwell-at",
            tau,
            "--json",
        ]);
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        v["dwell_time"].clone()
    };
    let (small, tiny) = (dwell("1e-9"), dwell("1e-300"));
    assert_eq!(small["order"], 1, "{small}");
    assert_eq!(tiny["order"], 0, "{tiny}");
    assert!(tiny["note"].as_str().unwrap().contains("certified at order 0"), "{tiny}");
    let (a, b) = (small["best"]["dwell_time"].as_f64().unwrap(), tiny["best"]["dwell_time"].as_f64().unwrap());
    assert!((a - b).abs() <= 0.01 * a, "{a} at 1e-9 (order 1) vs {b} at 1e-300 (order 0)");
}
