//! A stiff update law is a property of the integrator, not of the vehicles: the gains file
//! `design --out` writes for the README's command (ρ1 ≈ 2·10⁴, so ρ1·dt = 20 at dt = 1 ms, beyond
//! RK4's stability) must give the same verdict and ultimate bounds at dt = 1 ms and 0.1 ms, as
//! must the paper's own examples.

use uuvlmi::app::simulate::{simulate, SimulateRequest};

use crate::common::example;

/// Summary of the scenario at `path` with `dt` (and `edit` applied to its JSON).
fn run(path: &str, dt: f64, edit: impl Fn(&mut serde_json::Value)) -> uuvlmi::sim::Summary {
    let mut s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    s["dt"] = serde_json::json!(dt);
    edit(&mut s);
    let base = std::path::Path::new(path).parent().unwrap();
    let request = SimulateRequest::from_json_str(&s.to_string(), base).unwrap();
    simulate(&request, &mut |_| {}).unwrap().summary
}

fn assert_same(a: &uuvlmi::sim::Summary, b: &uuvlmi::sim::Summary, rel: f64, what: &str) {
    assert_eq!(a.verdict, b.verdict, "{what}: {} vs {}", a.reason, b.reason);
    for (x, y) in [(a.ultimate_position_bound, b.ultimate_position_bound), (a.ultimate_velocity_bound, b.ultimate_velocity_bound)] {
        let (x, y) = (x.unwrap(), y.unwrap());
        assert!((x - y).abs() <= rel * y.abs(), "{what}: ultimate bound {x} at dt = 1 ms vs {y} at 0.1 ms");
    }
}

#[test]
fn the_designed_stiff_law_does_not_depend_on_the_step() {
    let scenario = example("paper-example2.json");
    let designed = |s: &mut serde_json::Value| {
        s["graph"] = serde_json::json!("graphs/path-ends.json");
        s["gains"] = serde_json::json!("gains/designed-path-ends-tau0.1.json");
    };
    let coarse = run(&scenario, 1e-3, designed);
    let fine = run(&scenario, 1e-4, designed);
    assert_ne!(coarse.verdict, uuvlmi::sim::Verdict::Diverged, "{}", coarse.reason);
    // ETDRK4 is exact on the stiff part; what remains is RK4's O(dt^4) on the rest.
    assert_same(&coarse, &fine, 1e-5, "designed gains, path-ends");
}

#[test]
fn the_paper_examples_do_not_depend_on_the_step() {
    for file in ["paper-example1.json", "paper-example2.json"] {
        let path = example(file);
        // 50 s keeps the test short; the ultimate window is the last fifth of the run.
        let short = |s: &mut serde_json::Value| s["duration"] = serde_json::json!(50.0);
        assert_same(&run(&path, 1e-3, short), &run(&path, 1e-4, short), 1e-4, file);
    }
}
