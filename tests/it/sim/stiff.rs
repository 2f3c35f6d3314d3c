//! A stiff update law is a property of the integrator, not of the vehicles: the gains file
//! `design --out` writes for the README's command (ρ1 ≈ 2·10⁴, so ρ1·dt = 20 at dt = 1 ms, beyond
//! RK4's stability) must give the same verdict and ultimate bounds at dt = 1 ms and 0.1 ms, as
//! must the paper's own examples.

use uuvlmi::app::simulate::{simulate, SimulateRequest};

use crate::common::example;

/// Summary of the scenario at `path` with `dt` (and `edit` applied to its JSON).
fn run(path: &str, dt: f64, edit: impl Fn(&mut serde_json::Value)) -> uuvlmi::Summary {
    let mut s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    s["dt"] = serde_json::json!(dt);
    edit(&mut s);
    let base = std::path::Path::new(path).parent().unwrap();
    let request = SimulateRequest::from_json_str(&s.to_string(), base).unwrap();
    simulate(&request, &mut |_| {}).unwrap().summary
}

fn assert_same(a: &uuvlmi::Summary, b: &uuvlmi::Summary, rel: f64, what: &str) {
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
    assert_ne!(coarse.verdict, uuvlmi::RunVerdict::Diverged, "{}", coarse.reason);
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

/// Path 1-2-3, everyone informed, τ = 0, the feedforward known: with the plant equal to the
/// controller's model the explicit part is the linear loop ë = −(Kp + Kv d/dt) H e with
/// H = L + I (eigenvalues 1, 2, 4), so its fastest mode is the larger root of
/// s² + 4 Kv s + 4 Kp = 0; RK4 is stable for |s| dt ≤ 2.7853 on the real axis.
fn fast_gains(s: &mut serde_json::Value, dt: f64) {
    s["graph"] = serde_json::json!("graphs/path-all.json");
    s["gains"] = serde_json::json!({ "kp": 100.0, "kv": 400.0 });
    s["tau"] = serde_json::json!(0.0);
    s["estimator"] = serde_json::json!("known");
    s["duration"] = serde_json::json!(5000.0 * dt);
}

fn request(dt: f64) -> Result<SimulateRequest, uuvlmi::app::AppError> {
    let path = example("paper-example2.json");
    let mut s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    s["dt"] = serde_json::json!(dt);
    fast_gains(&mut s, dt);
    SimulateRequest::from_json_str(&s.to_string(), std::path::Path::new(&path).parent().unwrap())
}

#[test]
fn the_step_check_finds_the_fastest_tracking_mode_and_refuses_a_step_beyond_rk4s_region() {
    let (kp, kv, mu): (f64, f64, f64) = (100.0, 400.0, 4.0);
    let fastest = (kv * mu + ((kv * mu) * (kv * mu) - 4.0 * kp * mu).sqrt()) / 2.0;
    let fine = simulate(&request(1e-4).unwrap(), &mut |_| {}).unwrap().summary;
    let check = &fine.step_check;
    assert!(check.checked && check.worst_amplification.unwrap() <= 1.0 + 1e-9, "{check:?}");
    // Finite differences (relative step 1e-6) and the heading loop's slower modes: 1e-4 relative.
    let found = check.fastest_decaying_mode.unwrap();
    assert!((found - fastest).abs() <= 1e-4 * fastest, "fastest mode {found} vs closed form {fastest}");
    let limit = check.max_stable_dt.unwrap();
    assert!((limit - 2.785293563 / fastest).abs() <= 1e-4 * limit, "max stable dt {limit}");

    // Just inside the region the run is the same as at a tenth of the step (it converges).
    let inside = simulate(&request(0.95 * limit).unwrap(), &mut |_| {}).unwrap().summary;
    assert_eq!(inside.verdict, fine.verdict, "{} vs {}", inside.reason, fine.reason);
    // Just outside it is refused before the run, naming the field and the largest stable dt.
    let refused = simulate(&request(1.05 * limit).unwrap(), &mut |_| {}).unwrap_err().to_string();
    assert!(refused.contains("`dt`") && refused.contains("outside RK4's stability region"), "{refused}");
    assert!(refused.contains(&format!("{limit:.4e}")), "{refused}");
}
