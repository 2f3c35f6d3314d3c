//! `design --objective ultimate-bound` (`app::adaptive_design`) and the bound's shortcuts
//! (`adaptive::transfer_bound`): the designed bound against the paper's parameters, the written
//! gains file re-checked by `check --criterion adaptive`, and the simulated error below the bound.

use uuvlmi::{best_bound, bound_at_alpha, transfer_bound, AugmentedAxis, BasisBox, InputBounds, UpdateLaw, Verification};

use crate::common::cli;

/// On path-end (Example 2's parameters certify 8.2 m there): the designed gains' certified bound
/// is at most the paper's (both certified), the gains file it writes re-checks with
/// `check --criterion adaptive` to the same bound, and the simulator's ultimate error of the
/// designed gains on the default scenario lies below it.
#[test]
fn ultimate_bound_design_beats_the_paper_and_rechecks() {
    let graph = crate::common::example("graphs/path-end.json");
    let dir = std::env::temp_dir().join(format!("uuvlmi-ub-design-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let out = dir.join("gains.json");
    let out_s = out.to_string_lossy().into_owned();
    let args = ["design", "--graph", &graph, "--tau", "0.1", "--objective", "ultimate-bound", "--validate", "--out", &out_s, "--json"];
    let (code, stdout, err) = cli(&args);
    assert_eq!(code, 0, "{stdout}{err}");
    let v: serde_json::Value = serde_json::from_str(&stdout).expect("json");
    assert_eq!(v["objective"], "ultimate-bound");
    assert_eq!(v["designed"]["certified"], true);
    assert_eq!(v["paper"]["certified"], true);
    let designed = v["designed"]["ultimate_bound"]["position_m"].as_f64().expect("designed bound");
    let paper = v["paper"]["ultimate_bound"]["position_m"].as_f64().expect("paper bound");
    assert!(designed <= paper, "designed {designed} m > paper {paper} m");
    assert_eq!(v["default_step_ok"], true);
    for key in ["r", "rho1", "rho2", "kp", "kv"] {
        assert!(v["designed"]["gains"][key].is_number(), "designed.gains.{key} missing");
    }
    // The simulator (an independent route: the nonlinear vehicles) stays inside the bound.
    let simulated = v["validation"]["ultimate_position_bound"].as_f64().expect("simulated error");
    assert!(simulated < designed, "simulated {simulated} m >= certified {designed} m");
    // The file re-checks to the same bound.
    let (code, stdout, err) = cli(&["check", "--criterion", "adaptive", "--graph", &graph, "--gains", &out_s, "--tau", "0.1", "--json"]);
    assert_eq!(code, 0, "{stdout}{err}");
    let c: serde_json::Value = serde_json::from_str(&stdout).expect("json");
    let rechecked = c["ultimate_bound"]["position_m"].as_f64().expect("bound");
    assert!((rechecked - designed).abs() <= 1e-9 * designed, "re-checked {rechecked} m, designed {designed} m");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A bound carried to proportional inputs (the x axis's point re-checked on the other axis's
/// LMIs) is the bound of a direct solve there (the largest vehicle's, which the LMI minimizes), to
/// 1 %, and scales with the inputs.
#[test]
fn transferred_bound_matches_a_direct_solve() {
    let graph = uuvlmi::Graph::from_path(crate::common::example("graphs/path-ends.json")).expect("graph");
    let (kp, kv) = (1.5, 3.0);
    let law = UpdateLaw { r: 0.1, rho1: 6.0, rho2: 2.0, p12: 1.0 / (2.0 * kp), p22: (1.0 + kp) / (2.0 * kp * kv) };
    let basis = BasisBox { lower: vec![-1.0; 2], upper: vec![1.0; 2] };
    let axis = AugmentedAxis::new(&graph, kp, kv, &law, 0.1, 2);
    let solver = lmi::SolverSettings::default();
    let x = InputBounds::nominal(0.6, 0.16);
    let bx = best_bound(&axis, &basis, x, 0, Some(0.5), &solver).expect("solve").expect("x bound");
    let y = InputBounds::nominal(2.5 * x.a_max, 2.5 * x.delta_max);
    let by = transfer_bound(&bx, &axis, &basis, y, &solver).expect("check").expect("transferred");
    assert_eq!(by.verified_by, Verification::Transferred);
    assert_eq!(by.solves, 0);
    let direct = bound_at_alpha(&axis, &basis, y, 0, bx.alpha, &solver).expect("solve").expect("direct bound");
    // The LMI minimizes the largest vehicle's bound; the others are wherever the interior point
    // stopped inside the optimal face, so only the largest is compared with the direct solve.
    let worst = |p: &[f64]| p.iter().copied().fold(0.0, f64::max);
    let (t, d) = (worst(&by.position), worst(&direct.position));
    assert!((t - d).abs() <= 0.01 * d, "transferred {t} m, direct {d} m");
    for (t, b) in by.position.iter().zip(&bx.position) {
        assert!((t - 2.5 * b).abs() <= 1e-9 * t, "transferred {t} m, 2.5 x {b} m");
    }
    // Not proportional: no transfer.
    let z = InputBounds::nominal(2.0 * x.a_max, 1.5 * x.delta_max);
    assert!(transfer_bound(&bx, &axis, &basis, z, &solver).expect("check").is_none());
}
