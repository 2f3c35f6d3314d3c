//! Heading integral action in the simulator (`heading.ki`, docs/robustness.md#the-heading-loop):
//! the steady heading error of a constant residual yaw moment, the recorded integrator, its
//! anti-windup, and the refusals that name the field.

use std::path::PathBuf;

use uuvlmi::{simulate, RunVerdict, Scenario};

/// examples/scenarios/real-vehicle/near-formation.json with the target at constant velocity
/// (0.1, 0) m/s and a current (−0.05, 0.05) m/s: in steady state each vehicle moves through the
/// water at (0.15, −0.05) m/s, and the Munk moment (m22 − m11) u_r v_r, which the controller (it
/// does not know the current) leaves uncancelled, is a constant residual yaw moment. `heading`
/// replaces the scenario's heading object.
fn munk_formation(heading: serde_json::Value, edit: impl FnOnce(&mut serde_json::Value)) -> Result<Scenario, String> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples/scenarios/real-vehicle");
    let text = std::fs::read_to_string(dir.join("near-formation.json")).unwrap();
    let mut file: serde_json::Value = serde_json::from_str(&text).unwrap();
    file["target"].as_object_mut().unwrap().remove("acceleration");
    file["current"] = serde_json::json!([-0.05, 0.05]);
    file["duration"] = 100.into();
    file["heading"] = heading;
    edit(&mut file);
    Scenario::from_json_str(&file.to_string(), &dir).map_err(|e| e.to_string())
}

/// The largest |ψ − ψ_d| over the vehicles at the end of the run, and the run.
fn final_heading_error(s: &Scenario) -> (f64, uuvlmi::Run) {
    let run = simulate(s).unwrap();
    assert_eq!(run.summary.verdict, RunVerdict::Converged, "{}", run.summary.reason);
    let worst = (1..=s.graph.n()).map(|i| run.trajectory.column(&format!("uuv{i}_psi")).unwrap().last().unwrap().abs()).fold(0.0, f64::max);
    (worst, run)
}

#[test]
fn heading_integral_action_removes_the_steady_error_of_a_constant_yaw_moment() {
    // Measured (100 s): the PD law holds 0.2299 rad (k_p ψ̃ balances the Munk moment), the PID
    // law with ki = 0.5 ends within 1.3e-6 rad, still decaying (its slowest pole pair decays at
    // about 0.12/s with the position loop attached). Asserted: the PD error is large (> 0.2 rad)
    // and the PID error 1000× smaller, which leaves a factor of about 180 to the measured ratio.
    let (pd, without) = final_heading_error(&munk_formation(serde_json::json!({"kp": 1, "kd": 2}), |_| {}).unwrap());
    let (pid, with) = final_heading_error(&munk_formation(serde_json::json!({"kp": 1, "kd": 2, "ki": 0.5}), |_| {}).unwrap());
    assert!(pd > 0.2, "the PD law's steady heading error {pd} rad: no residual to remove");
    assert!(pid < pd / 1000.0, "PID {pid} rad against PD {pd} rad");
    // The integrator holds the moment: k_i ∫ψ̃ is the residual yaw acceleration (≈ 0.19 rad/s²),
    // recorded per vehicle; the PD run records no such column.
    let z = with.trajectory.column("uuv1_zpsi").expect("the heading integrator column");
    assert!((0.5 * z.last().unwrap()).abs() > 0.1);
    assert!(without.trajectory.column("uuv1_zpsi").is_none());
    assert_eq!(with.trajectory.width(), without.trajectory.width() + 3);
}

#[test]
fn a_clamped_yaw_thrust_holds_the_heading_integrator() {
    // A 1 rad initial heading error commands |τ_r| ≈ m33 k_p = 0.28 N m > 0.1 N m: the yaw thrust
    // is clamped from the start, so the integrator stays at 0 (conditional integration) until
    // the heading error has come down.
    let s = munk_formation(serde_json::json!({"kp": 1, "kd": 2, "ki": 0.5}), |f| {
        f["thrust_limit"]["yaw"] = 0.1.into();
        f["initial"][0]["eta"][2] = 1.0.into();
    })
    .unwrap();
    let run = simulate(&s).unwrap();
    let (t, z, tau) =
        (run.trajectory.column("t").unwrap(), run.trajectory.column("uuv1_zpsi").unwrap(), run.trajectory.column("uuv1_tau_r").unwrap());
    assert!(tau[1].abs() >= 0.1 - 1e-12, "not clamped at t = {}: τ_r = {}", t[1], tau[1]);
    assert_eq!(z[1], 0.0, "the integrator moved while the yaw thrust was clamped");
    // Vehicle 2 started at the held heading and is not clamped: its integrator runs.
    assert!(run.trajectory.column("uuv2_zpsi").unwrap().last().unwrap().abs() > 0.0);
}

#[test]
fn heading_gains_outside_the_routh_region_are_refused_by_name() {
    for (heading, field) in [
        (serde_json::json!({"kp": 1, "kd": 2, "ki": -0.1}), "heading.ki"),
        (serde_json::json!({"kp": 1, "kd": 2, "ki": 2.0}), "heading.ki"),
        (serde_json::json!({"kp": 1, "kd": 2, "ki": 3.0}), "heading.ki"),
        (serde_json::json!({"kp": 1, "kd": 2, "ki": 0.5, "kx": 1}), "kx"),
    ] {
        let err = munk_formation(heading.clone(), |_| {}).expect_err(&heading.to_string());
        assert!(err.contains(field), "{heading}: {err}");
    }
    // Not finite (JSON has no such number; a scenario edited in code).
    let mut s = munk_formation(serde_json::json!({"kp": 1, "kd": 2}), |_| {}).unwrap();
    for ki in [f64::NAN, f64::INFINITY] {
        s.heading.ki = ki;
        let err = s.validate().expect_err("a non-finite ki").to_string();
        assert!(err.contains("heading.ki") && err.contains("finite"), "{err}");
    }
    // The Routh refusal names the gains it compares.
    let err = munk_formation(serde_json::json!({"kp": 1, "kd": 2, "ki": 2.0}), |_| {}).unwrap_err();
    assert!(err.contains("heading.kd") && err.contains("heading.kp"), "{err}");
}
