//! The heading loop's invariant ellipsoid (`HeadingLoop`, docs/robustness.md#the-heading-loop)
//! against second routes: the PD loop's numbers pinned to the release before heading integral
//! action, and the PID loop's bounds against simulations of the 3-state loop under bounded
//! residuals.

use std::path::PathBuf;

use proptest::prelude::*;
use uuvlmi::{
    app::envelope::{check_envelope, EnvelopeRequest},
    EnvelopeCertificate, HeadingLoop, Scenario,
};

use crate::common;

/// examples/scenarios/real-vehicle/near-formation.json with the yaw coefficients uncertain
/// (n_r, n_rr ±20 %, n_rdot ±10 %) and initial heading errors, so that the heading loop has a
/// residual to bound; `ki` the heading's integral gain (None: the key absent).
fn yawing_formation(ki: Option<f64>) -> Scenario {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples/scenarios/real-vehicle");
    let text = std::fs::read_to_string(dir.join("near-formation.json")).unwrap();
    let mut file: serde_json::Value = serde_json::from_str(&text).unwrap();
    for (k, v) in [("n_r", 0.2), ("n_rr", 0.2), ("n_rdot", 0.1)] {
        file["uncertainty"][k] = v.into();
    }
    for (i, psi) in [0.1, -0.05, 0.08].into_iter().enumerate() {
        file["initial"][i]["eta"][2] = psi.into();
    }
    file["heading"] = serde_json::json!({"kp": 1.0, "kd": 2.0, "psi": 0.0});
    if let Some(ki) = ki {
        file["heading"]["ki"] = ki.into();
    }
    Scenario::from_json_str(&file.to_string(), &dir).unwrap()
}

fn certify(s: &Scenario) -> EnvelopeCertificate {
    let request = EnvelopeRequest::new((s.clone(), "test".into()), None, None, None, None).unwrap();
    check_envelope(&request).unwrap().certificate
}

#[test]
fn without_integral_action_the_heading_bound_is_the_pd_loops_to_the_last_digit() {
    // Pinned from `check --criterion envelope --json` of the release before heading integral
    // action, on this scenario (the JSON was byte-identical apart from `seconds`). The relative
    // 1e-12 only allows for another CPU's rounding in the solver.
    let absent = certify(&yawing_formation(None));
    assert!(absent.certified, "{:?}", absent.reason);
    let h = absent.heading.clone().expect("the heading set");
    let pinned = [(h.heading, 0.11317459811110932), (h.yaw_rate, 0.055142534324848176), (h.yaw_accel, 0.11524812688231434)];
    for (got, want) in pinned {
        assert!((got - want).abs() <= 1e-12 * want, "{got} against {want}");
    }
    assert_eq!(h.alpha, 2.0 / 13.0);
    assert!(h.integral.is_none());
    let json = serde_json::to_value(&h).unwrap();
    assert!(json.get("integral").is_none(), "a new key in the PD loop's report: {json}");
    // `"ki": 0` is the PD law exactly.
    let zero = certify(&yawing_formation(Some(0.0))).heading.unwrap();
    assert_eq!((zero.heading, zero.yaw_rate, zero.yaw_accel, zero.alpha), (h.heading, h.yaw_rate, h.yaw_accel, h.alpha));
}

#[test]
fn with_integral_action_the_envelope_certifies_the_three_state_loop() {
    // Measured: heading 0.1231 rad, yaw rate 0.0720 rad/s, |a_r| 0.1208 rad/s², |∫ψ̃| 0.2575 rad s
    // at ki = 0.5 (PD: 0.1132, 0.0551, 0.1152). The peak bounds are no smaller: integral action
    // removes the steady error, it does not shrink the transient.
    let pid = certify(&yawing_formation(Some(0.5)));
    assert!(pid.certified, "{:?}", pid.reason);
    let h = pid.heading.expect("the heading set");
    let z = h.integral.expect("the integrator's bound");
    assert!(z > 0.0 && h.heading > 0.0 && h.yaw_rate > 0.0 && h.yaw_accel > 0.0);
    // Every vehicle starts with |ψ̃(0)| ≤ 0.1 inside the set.
    assert!(h.heading >= 0.1);
}

/// `(∫ψ̃, ψ̃, r)` of the PID loop `ṙ = −k_i ∫ψ̃ − k_p ψ̃ − k_d r + Δ_r`, one RK4 step of `h` with
/// `Δ_r` held.
fn rk4_step(x: [f64; 3], (kp, kd, ki): (f64, f64, f64), delta: f64, h: f64) -> [f64; 3] {
    let f = |x: [f64; 3]| [x[1], x[2], -ki * x[0] - kp * x[1] - kd * x[2] + delta];
    let add = |x: [f64; 3], k: [f64; 3], c: f64| [x[0] + c * k[0], x[1] + c * k[1], x[2] + c * k[2]];
    let k1 = f(x);
    let k2 = f(add(x, k1, h / 2.0));
    let k3 = f(add(x, k2, h / 2.0));
    let k4 = f(add(x, k3, h));
    std::array::from_fn(|j| x[j] + h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..common::proptest_config() })]

    /// Second route for the 3-state certificate: from the initial error it was posed for (the
    /// integrator at 0), under residuals |Δ_r| ≤ w̄ held over random intervals (mostly at ±w̄,
    /// the inputs that push furthest), the simulated loop never leaves the certified bounds on
    /// ψ̃, r, ∫ψ̃ and a_r = −k_p ψ̃ − k_d r − k_i ∫ψ̃.
    #[test]
    fn the_pid_loop_stays_within_its_certified_bounds(
        kp in 0.3..3.0f64, kd in 0.5..4.0f64, routh in 0.05..0.9f64, w in 0.01..1.0f64,
        psi0 in -0.5..0.5f64, r0 in -0.5..0.5f64,
        inputs in prop::collection::vec((-1.0..1.0f64, 0.2..4.0f64), 30),
    ) {
        let ki = routh * kd * kp;
        let pid = HeadingLoop { kp, kd, ki };
        let bound = pid.bound(w, [psi0, r0], &lmi::SolverSettings::default()).unwrap();
        // Soundness, not completeness: near the Routh boundary the LMI may not verify (seen at
        // kp 0.3, kd 2.9, ki 0.75 = 0.86 kd kp, w 0.67), and the envelope then refuses by the
        // `heading` constraint; such a case has no bound to test. Rare: none of 300 draws of
        // this distribution (seed 5) was without a set.
        prop_assume!(bound.is_some());
        let b = bound.expect("assumed");
        let z_max = b.integral.expect("the integrator's bound");
        let h = 0.005;
        let mut x = [0.0, psi0, r0];
        let slack = |bound: f64| bound * (1.0 + 1e-6) + 1e-12;
        for (level, length) in inputs {
            let delta = w * (3.0 * level).clamp(-1.0, 1.0);
            for _ in 0..(length / h) as usize {
                x = rk4_step(x, (kp, kd, ki), delta, h);
                let a_r = -ki * x[0] - kp * x[1] - kd * x[2];
                prop_assert!(x[0].abs() <= slack(z_max), "|∫ψ̃| = {} > {z_max}", x[0].abs());
                prop_assert!(x[1].abs() <= slack(b.heading), "|ψ̃| = {} > {}", x[1].abs(), b.heading);
                prop_assert!(x[2].abs() <= slack(b.yaw_rate), "|r| = {} > {}", x[2].abs(), b.yaw_rate);
                prop_assert!(a_r.abs() <= slack(b.yaw_accel), "|a_r| = {} > {}", a_r.abs(), b.yaw_accel);
            }
        }
    }
}

/// The shipped near-formation-heading.json (the scenario above, with `ki` = 0.5) against the
/// nonlinear simulator: certified, and the heading error and yaw rate of plants at the corners
/// of the yaw coefficients' box, recorded at every step, stay within the certified bounds (a
/// second route through the real vehicle's yaw dynamics, not the 3-state linear loop).
#[test]
fn the_shipped_heading_scenario_stays_within_its_certified_heading_bounds_on_the_nonlinear_plant() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples/scenarios/real-vehicle/near-formation-heading.json");
    let base = Scenario::from_path(&path).unwrap();
    assert_eq!(base.heading.ki, yawing_formation(Some(0.5)).heading.ki);
    let out = certify(&base);
    assert!(out.certified, "{:?}", out.reason);
    let heading = out.heading.clone().unwrap();
    let (mut psi_peak, mut r_peak) = (0.0f64, 0.0f64);
    for corner in 0..8u32 {
        let sign = |bit: u32| if corner >> bit & 1 == 1 { 1.0 } else { -1.0 };
        let mismatch: std::collections::BTreeMap<String, f64> =
            [("n_r", 0.2 * sign(0)), ("n_rr", 0.2 * sign(1)), ("n_rdot", 0.1 * sign(2))]
                .into_iter()
                .map(|(k, v)| (k.to_string(), v))
                .collect();
        let mut s = base.clone();
        s.plant = s.nominal.perturbed(&mismatch).unwrap();
        s.mismatch = mismatch;
        (s.duration, s.sample_dt) = (40.0, s.dt);
        let run = uuvlmi::simulate_with_progress(&s, &mut |_| {}).unwrap();
        for i in 1..=s.graph.n() {
            let col = |q: &str| run.trajectory.column(&format!("uuv{i}_{q}")).unwrap();
            psi_peak = col("psi").iter().fold(psi_peak, |m, p| m.max((p - s.heading.psi).abs()));
            r_peak = col("r").iter().fold(r_peak, |m, r| m.max(r.abs()));
        }
    }
    assert!(psi_peak <= heading.heading, "|ψ̃| {psi_peak} > {}", heading.heading);
    assert!(r_peak <= heading.yaw_rate, "|r| {r_peak} > {}", heading.yaw_rate);
    // Not vacuous (measured: |ψ̃| 0.100 against 0.123 rad, the initial error; |r| 0.054 against
    // 0.072 rad/s).
    assert!(psi_peak >= 0.5 * heading.heading, "{psi_peak} vs {}", heading.heading);
    assert!(r_peak >= 0.5 * heading.yaw_rate, "{r_peak} vs {}", heading.yaw_rate);
}
