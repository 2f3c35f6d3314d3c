//! The adaptive loop's certificate (`uuvlmi::adaptive`, `app::adaptive`): the augmented system
//! against the simulator, the certified bound against simulated errors, the certified delay
//! against the nominal loop's exact margin, and the request's failure paths.

use uuvlmi::{
    app::adaptive::{check_adaptive, max_certified_tau, AdaptiveRequest},
    simulate, AugmentedAxis, Gains, Graph, PPrime, Scenario, UpdateLaw,
};

const EXAMPLE2: &str = "examples/paper-example2.json";

fn example2(graph: &str) -> Scenario {
    let mut s = Scenario::from_path(EXAMPLE2).expect("scenario");
    s.graph = Graph::from_path(format!("examples/graphs/{graph}.json")).expect("graph");
    s
}

fn law_of(s: &Scenario) -> UpdateLaw {
    let p = PPrime::lyapunov_default(s.gains.kp, s.gains.kv);
    UpdateLaw { r: s.gains.r.unwrap(), rho1: s.gains.rho1.unwrap(), rho2: s.gains.rho2.unwrap(), p12: p.p12, p22: p.p22 }
}

/// The target's velocity on one axis in closed form (`v0(0) + Σ w ∫φ`).
fn target_velocity(basis: &uuvlmi::AxisBasis, v0: f64, t: f64) -> f64 {
    use uuvlmi::BasisKind;
    v0 + basis
        .terms
        .iter()
        .map(|term| {
            let w = term.omega;
            term.weight
                * match term.kind {
                    BasisKind::Sin => (1.0 - (w * t).cos()) / w,
                    BasisKind::Cos => (w * t).sin() / w,
                    BasisKind::Const => t,
                }
        })
        .sum::<f64>()
}

/// RK4 of the augmented axis system with the simulator's conventions: the delay line holds the
/// t = 0 values for t ≤ 0, `δ` from the target in closed form; returns `x` at each multiple of
/// `every` steps.
fn integrate_axis(axis: &AugmentedAxis, s: &Scenario, ax: usize, x0: Vec<f64>, steps: usize, every: usize) -> Vec<Vec<f64>> {
    let basis = if ax == 0 { &s.target.x } else { &s.target.y };
    let (p0, v0) = (s.target.position[ax], s.target.velocity[ax]);
    let dt = s.dt;
    let lag = (s.tau / dt).round() as usize;
    let law = law_of(s);
    let c = &axis.c;
    let output = |x: &[f64]| (c * nalgebra::DVector::from_column_slice(x)).as_slice().to_vec();
    let mut history = vec![output(&x0)];
    let delayed = |history: &Vec<Vec<f64>>, stage: f64| -> Vec<f64> {
        let at = (stage - lag as f64).max(0.0);
        let (k, frac) = (at.floor() as usize, at - at.floor());
        let (a, b) = (&history[k.min(history.len() - 1)], &history[(k + 1).min(history.len() - 1)]);
        a.iter().zip(b).map(|(a, b)| a + frac * (b - a)).collect()
    };
    let rhs = |x: &[f64], stage: f64, history: &Vec<Vec<f64>>| -> Vec<f64> {
        let t = stage * dt;
        let mut phi = vec![0.0; basis.len()];
        basis.eval(t, &mut phi);
        let td = (t - s.tau).max(0.0);
        let delta_p = basis.exact_position(p0, v0, t) - basis.exact_position(p0, v0, td);
        let delta_v = target_velocity(basis, v0, t) - target_velocity(basis, v0, td);
        let d = [basis.acceleration(t), law.p12 * delta_p + law.p22 * delta_v];
        axis.rhs(&phi, x, &delayed(history, stage), &d)
    };
    let mut x = x0;
    let mut out = vec![x.clone()];
    for step in 0..steps {
        let s0 = step as f64;
        let k1 = rhs(&x, s0, &history);
        let mid = |k: &[f64], h: f64| x.iter().zip(k).map(|(x, k)| x + h * k).collect::<Vec<_>>();
        let k2 = rhs(&mid(&k1, 0.5 * dt), s0 + 0.5, &history);
        let k3 = rhs(&mid(&k2, 0.5 * dt), s0 + 0.5, &history);
        let k4 = rhs(&mid(&k3, dt), s0 + 1.0, &history);
        for i in 0..x.len() {
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        history.push(output(&x));
        if (step + 1) % every == 0 {
            out.push(x.clone());
        }
    }
    out
}

/// The augmented system (53) of each axis reproduces the simulator's nonlinear closed loop
/// (BlueROV2 models with exact feedback linearization): same errors and estimates after 5 s.
#[test]
fn augmented_system_reproduces_the_simulated_loop() {
    let mut s = example2("path-end");
    s.duration = 5.0;
    let run = simulate(&s).expect("simulate");
    let traj = &run.trajectory;
    let n = s.graph.n();
    let every = (s.sample_dt / s.dt).round() as usize;
    let steps = (s.duration / s.dt).round() as usize;
    for (ax, name) in [(0, "x"), (1, "y")] {
        let m = if ax == 0 { s.target.x.len() } else { s.target.y.len() };
        let axis = AugmentedAxis::new(&s.graph, s.gains.kp, s.gains.kv, &law_of(&s), s.tau, m);
        let col = |q: String| traj.column(&q).unwrap_or_else(|| panic!("column {q}"));
        let mut columns: Vec<Vec<f64>> = (1..=n).map(|i| col(format!("uuv{i}_e{name}"))).collect();
        columns.extend((1..=n).map(|i| col(format!("uuv{i}_ev{name}"))));
        for i in 1..=n {
            columns.extend((0..m).map(|k| col(format!("uuv{i}_what_{name}{k}"))));
        }
        let x0: Vec<f64> = columns.iter().map(|c| c[0]).collect();
        let ours = integrate_axis(&axis, &s, ax, x0, steps, every);
        let rows = columns[0].len();
        assert_eq!(ours.len(), rows, "sample count");
        let mut worst: f64 = 0.0;
        for r in [rows / 2, rows - 1] {
            for (j, c) in columns.iter().enumerate() {
                worst = worst.max((ours[r][j] - c[r]).abs() / (1.0 + c[r].abs()));
            }
        }
        // RK4 at dt = 1 ms on both routes; they differ in how the update law's linear part and the
        // delayed half-step values are integrated (exact flow and the simulator's delay line vs
        // plain RK4 with linear interpolation here): O(dt²) ≈ 1e-6 over 5 s.
        assert!(worst < 1e-4, "axis {name}: largest relative difference {worst:e}");
    }
}

fn request(graph: &str, tau: f64, order: usize) -> AdaptiveRequest {
    let s = example2(graph);
    AdaptiveRequest::new(s.graph.clone(), &s.gains, tau, Some(order), Some((&s, EXAMPLE2.to_string())), None).expect("request")
}

/// Example 2 with its target weights multiplied by `scale` (`flip`: the x axis's first weight
/// negated) and its initial states moved by `shift` metres (vehicle i by `shift·(i + 1)`
/// north, the target by `−shift` east): another target of the same basis, other initial states.
fn variant(graph: &Graph, scale: f64, flip: bool, shift: f64) -> Scenario {
    let mut s = Scenario::from_path(EXAMPLE2).expect("scenario");
    s.graph = graph.clone();
    for term in s.target.x.terms.iter_mut().chain(s.target.y.terms.iter_mut()) {
        term.weight *= scale;
    }
    if flip {
        s.target.x.terms[0].weight *= -1.0;
    }
    for (i, v) in s.initial.iter_mut().enumerate() {
        v.eta[0] += shift * (i + 1) as f64;
    }
    s.target.position[1] -= shift;
    s
}

/// The certified ultimate bound is never below what the simulator measures for the same
/// scenario (200 s, max error over the last 20 %): every shipped topology, Example 2 and a
/// second target (weights ×1.5, one sign flipped), each from two sets of initial states. The
/// ultimate bound does not depend on the initial state, so each certificate is checked against
/// both runs.
#[test]
fn certified_bound_is_above_the_simulated_ultimate_error() {
    for (name, graph) in crate::common::shipped_topologies() {
        for (scale, flip) in [(1.0, false), (1.5, true)] {
            let s = variant(&graph, scale, flip, 0.0);
            let request =
                AdaptiveRequest::new(s.graph.clone(), &s.gains, 0.1, Some(1), Some((&s, EXAMPLE2.to_string())), None).expect("request");
            let report = check_adaptive(&request).expect("certificate");
            assert!(report.certified, "{name} x{scale}: {:?}", report.notes);
            assert!(report.conditions.iter().all(|c| c.satisfied && c.max_eig < 0.0), "{name}: a reported condition fails");
            let bound = report.ultimate_bound.expect("bound");
            for shift in [0.0, 15.0] {
                let run = simulate(&variant(&graph, scale, flip, shift)).expect("simulate");
                for (i, v) in run.summary.vehicles.iter().enumerate() {
                    let measured = v.ultimate_position_bound.expect("bounded run");
                    let certified = bound.per_vehicle_position_m[i];
                    let case = format!("{name} weights x{scale} shift {shift} vehicle {i}");
                    assert!(measured <= certified, "{case}: simulated {measured} m above certified {certified} m");
                    // Not vacuous: within a factor of 5 of the simulation (docs/adaptive.md's table: 1.4–1.7).
                    assert!(certified <= 5.0 * measured.max(0.2), "{case}: certified {certified} m vs simulated {measured} m");
                }
            }
        }
    }
}

/// With `w_max` the certificate covers every weight vector of that norm, so its bound is at
/// least the bound for the scenario's own weights (same basis).
#[test]
fn weight_ball_bound_contains_the_scenario_bound() {
    let s = example2("path-ends");
    let own = check_adaptive(&request("path-ends", 0.1, 0)).expect("own").ultimate_bound.expect("bound");
    let w = s.target.y.weights().iter().map(|w| w * w).sum::<f64>().sqrt();
    let ball = AdaptiveRequest::new(s.graph.clone(), &s.gains, 0.1, Some(0), Some((&s, EXAMPLE2.to_string())), Some(w)).expect("request");
    let ball = check_adaptive(&ball).expect("ball").ultimate_bound.expect("bound");
    assert_eq!(ball.w_max, [w, w]);
    // Solver tolerance on each bound: the verified t is within 1 % of the solver's optimum.
    assert!(ball.position_m >= 0.99 * own.position_m, "ball {} < own {}", ball.position_m, own.position_m);
}

/// `--w-max 0` on the default scenario: the y axis (target at rest there) has no input at all,
/// so its verified stability gives it the bound 0 and the ultimate bound is the x axis's alone
/// (was "certified ultimate bound: none"). Second route: a larger ball never bounds less, and the
/// source says the scenario's weights were replaced.
#[test]
fn an_axis_without_input_has_the_bound_zero() {
    let s = example2("path-ends");
    let at = |w: f64| {
        let r = AdaptiveRequest::new(s.graph.clone(), &s.gains, 0.1, Some(1), Some((&s, EXAMPLE2.to_string())), Some(w)).expect("request");
        check_adaptive(&r).expect("check")
    };
    let zero = at(0.0);
    assert!(zero.certified);
    assert!(zero.target_source.contains("--w-max"), "{}", zero.target_source);
    let y = &zero.axes[1];
    assert!(y.target.inputs.is_zero(), "{:?}", y.target.inputs);
    assert!(y.bound.is_none());
    let bound = zero.ultimate_bound.as_ref().expect("a bound: y contributes 0");
    let x = zero.axes[0].bound.as_ref().expect("x bound");
    for (i, p) in bound.per_vehicle_position_m.iter().enumerate() {
        assert!((p - x.position[i]).abs() <= 1e-12 * p.max(1.0), "vehicle {i}: {p} vs x axis {}", x.position[i]);
    }
    assert!(!uuvlmi::Render::human(&zero).contains("ultimate bound: none"));
    let ball = at(0.05).ultimate_bound.expect("bound");
    assert!(ball.position_m >= 0.99 * zero.ultimate_bound.unwrap().position_m);
}

/// The largest certified delay of the unforced adaptive loop never exceeds the nominal loop's
/// exact margin (φ = 0 is in the box, where the loop contains the nominal one), and reaches far
/// beyond Theorem 2's (0.02 s on this graph, docs/paper-gains.md).
#[test]
fn certified_delay_is_below_the_exact_margin() {
    let s = example2("path-end");
    let exact = uuvlmi::tracking_exact_margin(&s.graph, s.gains.kp, s.gains.kv).expect("exact").max_tau().expect("finite");
    let search = max_certified_tau(&request("path-end", 0.1, 1), exact, "exact", 1e-2).expect("search");
    let tau = search.certified.expect("certified");
    assert!(tau < exact, "certified {tau} >= exact {exact}");
    assert!(tau > 0.5, "certified only {tau}");
    assert!(search.tested.iter().any(|&(t, ok)| t == tau && ok));
}

#[test]
fn adaptive_request_failure_paths_name_the_field() {
    let s = example2("path-end");
    let err = |gains: &Gains, tau: f64, order: Option<usize>, w: Option<f64>| {
        AdaptiveRequest::new(s.graph.clone(), gains, tau, order, Some((&s, EXAMPLE2.to_string())), w).unwrap_err().to_string()
    };
    let no_rho1 = Gains { rho1: None, ..s.gains.clone() };
    assert!(err(&no_rho1, 0.1, None, None).starts_with("rho1:"));
    assert!(err(&s.gains, 0.1, Some(3), None).starts_with("order:"));
    assert!(err(&s.gains, -1.0, None, None).starts_with("tau:"));
    assert!(err(&s.gains, 0.1, None, Some(-2.0)).starts_with("w_max:"));
    let mut constant = s.clone();
    constant.target.x.terms[0].kind = uuvlmi::BasisKind::Const;
    let e = AdaptiveRequest::new(s.graph.clone(), &s.gains, 0.1, None, Some((&constant, "c".into())), None).unwrap_err().to_string();
    assert!(e.starts_with("scenario:") && e.contains("unbounded"), "{e}");
}

use crate::common::cli;

/// `check --criterion adaptive --json`: the documented keys, exit 0 when certified, and the
/// bound's numbers are the library's.
#[test]
fn check_adaptive_cli_reports_the_bound_in_json() {
    let graph = crate::common::example("graphs/path-ends.json");
    let gains = crate::common::example("gains/paper-example2.json");
    let (code, out, err) = cli(&["check", "--criterion", "adaptive:0", "--graph", &graph, "--gains", &gains, "--tau", "0.1", "--json"]);
    assert_eq!(code, 0, "{out}{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("json");
    assert_eq!(v["certified"], true);
    assert_eq!(v["order"], 0);
    for key in ["position_m", "velocity_m_s", "w_max", "per_vehicle_position_m"] {
        assert!(!v["ultimate_bound"][key].is_null(), "ultimate_bound.{key} missing: {out}");
    }
    assert!(v["conditions"].as_array().is_some_and(|c| !c.is_empty()));
    let (code, _, err) = cli(&["check", "--criterion", "adaptive:1", "--order", "2", "--graph", &graph, "--gains", &gains, "--tau", "0.1"]);
    assert_eq!(code, 2);
    assert!(err.contains("--order 2 contradicts"), "{err}");
    let (code, _, err) = cli(&[
        "check",
        "--criterion",
        "adaptive",
        "--graph",
        &graph,
        "--gains",
        &crate::common::example("gains/paper-example1.json"),
        "--tau",
        "0.1",
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("r:") || err.contains("rho1:"), "{err}");
}

/// `margin --methods exact,adaptive`: `max_tau.adaptive` below `max_tau.exact`.
#[test]
fn margin_reports_the_adaptive_delay() {
    let graph = crate::common::example("graphs/path-end.json");
    let gains = crate::common::example("gains/paper-example2.json");
    let (code, out, err) = cli(&["margin", "--graph", &graph, "--gains", &gains, "--methods", "exact,adaptive", "--json"]);
    assert_eq!(code, 0, "{out}{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("json");
    let (adaptive, exact) = (v["max_tau"]["adaptive"].as_f64().expect("adaptive"), v["max_tau"]["exact"].as_f64().expect("exact"));
    assert!(adaptive > 0.9 * exact && adaptive < exact, "adaptive {adaptive}, exact {exact}");
}

/// `simulate --certify`: the certified bound beside the measured errors (Example 2 on path-end,
/// every vehicle inside), the bound figure written; refused for a Theorem 1 scenario.
#[test]
fn simulate_certify_reports_the_bound_beside_the_measured_errors() {
    let out = std::env::temp_dir().join(format!("uuvlmi-adaptive-certify-{}", std::process::id()));
    let dir = out.to_string_lossy().into_owned();
    let (code, json, err) =
        cli(&["simulate", "--scenario", &crate::common::example("paper-example2.json"), "--out", &dir, "--certify", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&json).expect("json");
    let c = &v["certified_bound"];
    assert_eq!(c["certified"], true);
    assert_eq!(c["measured_inside"], true, "{c}");
    assert_eq!(c["covers_run"], true);
    assert_eq!(c["position_m"].as_array().map(Vec::len), Some(3));
    assert!(out.join("position-error-bound.svg").is_file());
    let _ = std::fs::remove_dir_all(&out);
    let (code, _, err) =
        cli(&["simulate", "--scenario", &crate::common::example("paper-example1.json"), "--out", &dir, "--certify", "--no-figures"]);
    assert_eq!(code, 2);
    assert!(err.contains("certify"), "{err}");
    let _ = std::fs::remove_dir_all(&out);
}
