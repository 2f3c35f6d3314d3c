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
        let Some(b) = bound else {
            return Err(TestCaseError::fail(format!("no verified set for kp {kp}, kd {kd}, ki {ki}, w {w}")));
        };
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
