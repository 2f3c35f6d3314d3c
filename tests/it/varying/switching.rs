//! Switching topologies: `design --graphs` (one Kp, Kv for a set of graphs) against the
//! `margin --graphs` route, a direct solve and the members' exact margins.

use std::path::Path;

use uuvlmi::{
    app::design::{DesignObjective, DesignOptions},
    app::switching::{read_graph_set, set_settings, switching, SwitchingRequest, SET_REL_TOL},
    app::switching_design::{switching_design, SwitchingDesignRequest},
    app::AppError,
    check_common, tracking_all_outputs, DelayRange, RateBound, TvdSettings,
};

fn path_three() -> Vec<(String, uuvlmi::Graph)> {
    read_graph_set(Path::new(&crate::common::example("graph-sets/path-three.json"))).unwrap()
}

fn order0() -> DesignOptions {
    DesignOptions { criterion: Some("bessel-legendre:0".into()), ..DesignOptions::default() }
}

/// The designed gains' switching delay: re-checked by the `margin --graphs` route (the same value
/// to the search's tolerance), solved and verified directly at that delay, below every member's
/// exact margin computed here from the graphs, and at least what the paper's gains reach.
#[test]
fn designed_set_gains_reach_their_delay_below_every_member() {
    let graphs = path_three();
    let out = switching_design(&SwitchingDesignRequest::new(graphs.clone(), 0.3, &order0()).unwrap(), &|_| {}).unwrap();
    assert!(out.certified, "{:?}", out.notes);
    let gains = out.gains.clone().expect("gains");
    let tau_star = out.tau_star.expect("a certified switching delay");
    // The margin --graphs route at the designed gains.
    let again = switching(&SwitchingRequest::new(graphs.clone(), gains.clone(), 0, None).unwrap()).unwrap();
    let by_margin = again.max_tau.switching.certified.by_order[0].unwrap();
    assert!(by_margin >= tau_star * (1.0 - 1e-9), "margin --graphs {by_margin} < design {tau_star}");
    // The search's own value is a bisection from another bracket: the same boundary to 2 rel_tol.
    let searched = out.search.best.value.unwrap();
    assert!((searched - tau_star).abs() <= 2.0 * SET_REL_TOL * tau_star, "search {searched} vs re-check {tau_star}");
    // One solve at tau* itself, verified.
    let systems: Vec<_> = graphs.iter().map(|g| tracking_all_outputs(&g.1, gains.kp, gains.kv).unwrap()).collect();
    let range = DelayRange::new(0.0, tau_star, RateBound::Bounded(0.0)).unwrap();
    assert!(check_common(&systems, 0, &range, &set_settings()).unwrap().certified);
    // The LMIs are homogeneous: the margin of the set's settings is a scale, margin 1 certifies it too.
    assert!(check_common(&systems, 0, &range, &TvdSettings::default()).unwrap().certified);
    // Never above the smallest exact member margin (computed here, not taken from the outcome).
    let exact_min = graphs
        .iter()
        .map(|g| uuvlmi::tracking_exact_margin(&g.1, gains.kp, gains.kv).unwrap().max_tau().unwrap())
        .fold(f64::INFINITY, f64::min);
    assert!(tau_star < exact_min, "{tau_star} vs {exact_min}");
    assert_eq!(out.max_tau.as_ref().unwrap().exact_min, Some(exact_min));
    // The design beats (or matches) the paper's Example 2 gains on the same set.
    let paper = uuvlmi::Gains::from_path(crate::common::example("gains/paper-example2.json")).unwrap();
    let at_paper =
        switching(&SwitchingRequest::new(graphs, paper, 0, None).unwrap()).unwrap().max_tau.switching.certified.by_order[0].unwrap();
    assert!(tau_star >= at_paper * (1.0 - 2.0 * SET_REL_TOL), "designed {tau_star} < paper gains {at_paper}");
}

/// Above order 1 the design runs in two stages: the order-1 search of the box is reported as
/// `screening`, and the design's order is never worse than the screening stage's best value (the
/// hierarchy: order 2 certifies what order 1 does at the same gains), solved and verified at its
/// delay directly, and below every member's exact margin.
#[test]
fn a_high_order_set_design_screens_at_order_one_and_is_never_worse() {
    let graphs = path_three();
    // A small box keeps the test short (each order-2 solve over three graphs takes a while).
    let options = DesignOptions {
        criterion: Some("bessel-legendre:2".into()),
        kp_range: (1.0, 2.0),
        kv_range: (2.0, 4.0),
        ..DesignOptions::default()
    };
    let out = switching_design(&SwitchingDesignRequest::new(graphs.clone(), 0.2, &options).unwrap(), &|_| {}).unwrap();
    let stage = out.screening.as_ref().expect("a screening stage at order 2");
    assert_eq!(stage.order, 1);
    let screened = stage.search.best.value.expect("order 1 certifies a delay on path-three");
    let tau_star = out.tau_star.expect("a certified switching delay");
    assert!(tau_star >= screened * (1.0 - 2.0 * SET_REL_TOL), "order 2 at the design {tau_star} < order 1's best {screened}");
    let gains = out.gains.clone().unwrap();
    // One order-2 solve at tau* itself, verified (not the search's own route).
    let systems: Vec<_> = graphs.iter().map(|g| tracking_all_outputs(&g.1, gains.kp, gains.kv).unwrap()).collect();
    let range = DelayRange::new(0.0, tau_star, RateBound::Bounded(0.0)).unwrap();
    assert!(check_common(&systems, 2, &range, &set_settings()).unwrap().certified);
    let exact_min = graphs
        .iter()
        .map(|g| uuvlmi::tracking_exact_margin(&g.1, gains.kp, gains.kv).unwrap().max_tau().unwrap())
        .fold(f64::INFINITY, f64::min);
    assert!(tau_star < exact_min, "{tau_star} vs {exact_min}");
    assert!(out.notes.iter().any(|n| n.contains("two stages")), "{:?}", out.notes);
}

/// The CLI writes the gains file only when the required delay is certified: above the smallest
/// exact margin it cannot be (exit 1, no file).
#[test]
fn design_graphs_cli_writes_gains_only_when_certified() {
    let set = crate::common::example("graph-sets/path-three.json");
    let dir = std::env::temp_dir().join(format!("uuvlmi-switch-design-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("gains.json");
    let _ = std::fs::remove_file(&file);
    let run = |tau: &str| {
        let path = file.to_str().unwrap();
        let args = [
            "design",
            "--graphs",
            &set,
            "--tau",
            tau,
            "--criterion",
            "bessel-legendre:0",
            "--grid",
            "4",
            "--starts",
            "1",
            "--out",
            path,
            "--json",
        ];
        crate::common::uuvlmi(&args)
    };
    let out = run("0.2");
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["certified"], true);
    let written = uuvlmi::Gains::from_path(&file).expect("the gains file");
    assert_eq!(written.kp, v["gains"]["kp"].as_f64().unwrap());
    assert!(v["tau_star"].as_f64().unwrap() <= v["max_tau"]["exact_min"].as_f64().unwrap());
    std::fs::remove_file(&file).unwrap();
    let out = run("5");
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(!file.exists(), "a gains file for an uncertified design");
}

/// Bad requests name the field.
#[test]
fn design_graphs_bad_input_names_the_field() {
    let field =
        |graphs: Vec<(String, uuvlmi::Graph)>, tau: f64, options: DesignOptions| match SwitchingDesignRequest::new(graphs, tau, &options) {
            Err(AppError::Invalid { field, .. }) => field,
            other => panic!("expected an input error, got {other:?}"),
        };
    let four = uuvlmi::Graph::new(
        vec![vec![0.0, 1.0, 0.0, 0.0], vec![1.0, 0.0, 1.0, 0.0], vec![0.0, 1.0, 0.0, 1.0], vec![0.0, 0.0, 1.0, 0.0]],
        vec![1.0, 0.0, 0.0, 0.0],
    )
    .unwrap();
    let mut mixed = path_three();
    mixed.push(("four".into(), four));
    assert_eq!(field(mixed, 0.2, DesignOptions::default()), "graphs");
    assert_eq!(field(Vec::new(), 0.2, DesignOptions::default()), "graphs");
    assert_eq!(field(path_three(), 0.0, DesignOptions::default()), "tau");
    assert_eq!(field(path_three(), f64::NAN, DesignOptions::default()), "tau");
    assert_eq!(field(path_three(), 0.2, DesignOptions { criterion: Some("theorem2".into()), ..Default::default() }), "criterion");
    assert_eq!(field(path_three(), 0.2, DesignOptions { criterion: Some("bessel-legendre:9".into()), ..Default::default() }), "criterion");
    assert_eq!(field(path_three(), 0.2, DesignOptions { objective: Some(DesignObjective::L2), ..Default::default() }), "objective");
    assert_eq!(field(path_three(), 0.2, DesignOptions { validate: true, ..Default::default() }), "validate");
    assert_eq!(field(path_three(), 0.2, DesignOptions { grid: 1, ..Default::default() }), "grid");
    assert_eq!(field(path_three(), 0.2, DesignOptions { kv_range: (3.0, 1.0), ..Default::default() }), "kv_range");
    let out = crate::common::uuvlmi(&[
        "design",
        "--graphs",
        &crate::common::example("graph-sets/path-three.json"),
        "--tau",
        "0.2",
        "--criterion",
        "theorem1",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--criterion"));
}

/// The switched linear DDE: with identical modes it is the unswitched run bit for bit; with
/// `ẋ = −x` and `ẋ = x/2` (no delayed term) alternating every 2 s its growth rate is the time
/// average −0.25 (exact for the log-norm; the windowed fit's leftover oscillation is below 0.01).
#[test]
fn switched_dde_matches_the_unswitched_run_and_averages_rates() {
    use nalgebra::DMatrix;
    use uuvlmi::{simulate_linear_dde, simulate_switched_dde};
    let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -2.0, -0.5]);
    let ad = DMatrix::from_row_slice(2, 2, &[0.0, 0.0, -0.3, 0.0]);
    let one = simulate_linear_dde(&a, &ad, &|_| 0.4, 0.4, &[1.0, 0.0], 20.0, 0.01).unwrap();
    let modes = [(a.clone(), ad.clone()), (a, ad)];
    let two = simulate_switched_dde(&modes, &|t| ((t / 0.7) as usize) % 2, &|_| 0.4, 0.4, &[1.0, 0.0], 20.0, 0.01).unwrap();
    assert_eq!(one, two);
    let scalar = |v: f64| DMatrix::from_element(1, 1, v);
    let modes = [(scalar(-1.0), scalar(0.0)), (scalar(0.5), scalar(0.0))];
    let run = simulate_switched_dde(&modes, &|t| ((t / 2.0) as usize) % 2, &|_| 0.0, 0.0, &[1.0], 80.0, 0.01).unwrap();
    assert!((run.growth_rate + 0.25).abs() < 0.01, "{}", run.growth_rate);
    let err = simulate_switched_dde(&modes, &|_| 2, &|_| 0.0, 0.0, &[1.0], 1.0, 0.01).unwrap_err().to_string();
    assert!(err.contains("mode"), "{err}");
}

/// Falsification of the switching certificate (three-graph set, paper gains, order 0): no
/// signal grows at 0.95 of the certified delay (at least 100 signals besides the members alone),
/// the smallest delay with a growing signal lies above the certificate, and above the smallest
/// exact member margin the search finds divergence (that member alone grows). The CLI reports the
/// same search under max_tau.switching.falsification.
#[test]
fn switching_falsification_finds_nothing_below_the_certificate() {
    use uuvlmi::FalsifySettings;
    use uuvlmi::{falsify_switching, DEFAULT_MIN_DWELL};
    let graphs = path_three();
    let gains = uuvlmi::Gains::from_path(crate::common::example("gains/paper-example2.json")).unwrap();
    let mut request = SwitchingRequest::new(graphs.clone(), gains.clone(), 0, None).unwrap();
    request.falsify = true;
    let out = switching(&request).unwrap();
    let certified = out.max_tau.switching.certified.by_order[0].unwrap();
    let gap = out.max_tau.switching.falsification.clone().unwrap().gap.expect("a search");
    let inside = &gap.at_certified;
    assert!(!inside.diverged && inside.max_growth < 0.0, "growth {} with {:?}", inside.max_growth, inside.worst);
    assert!(inside.simulations >= 100 + graphs.len());
    assert!((inside.tau - 0.95 * certified).abs() <= 1e-12 * certified);
    assert!(gap.verdict.starts_with("no divergence found at the certified bound"), "{}", gap.verdict);
    let t = gap.smallest_counterexample.expect("a counterexample below 1.2 x the smallest exact margin");
    let exact_min = out.max_tau.exact_min.unwrap();
    assert!(t > certified && t <= 1.2 * exact_min * (1.0 + 1e-12), "{t} vs certified {certified}, exact {exact_min}");
    let loops: Vec<_> = graphs.iter().map(|g| uuvlmi::tracking_delay_system(&g.1, gains.kp, gains.kv).unwrap()).collect();
    let above = falsify_switching(&loops, 1.05 * exact_min, DEFAULT_MIN_DWELL, &FalsifySettings::default()).unwrap();
    assert!(above.diverged && above.max_growth > above.growth_threshold, "{above:?}");
    let set = crate::common::example("graph-sets/path-three.json");
    let gains_file = crate::common::example("gains/paper-example2.json");
    let cli = crate::common::uuvlmi(&["margin", "--graphs", &set, "--gains", &gains_file, "--order", "0", "--falsify", "--json"]);
    assert_eq!(cli.status.code(), Some(0), "{}", String::from_utf8_lossy(&cli.stderr));
    let v: serde_json::Value = serde_json::from_slice(&cli.stdout).unwrap();
    let f = &v["max_tau"]["switching"]["falsification"];
    assert_eq!(f["at_certified"]["diverged"], false);
    assert_eq!(f["smallest_counterexample"].as_f64(), Some(t));
    assert_eq!(v["max_tau"]["switching"]["by_order"][0].as_f64(), Some(certified));
}
