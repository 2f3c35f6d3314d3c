//! The sector certificate (docs/robustness.md#a-sector-bound-for-the-velocity-dependent-residual)
//! on the shipped scenarios: where it closes its fixed point and what it refuses, with its
//! numbers. (The sector bound itself is property-tested against the simulated plant in
//! `src/robust/sector.rs`.)

use std::path::{Path, PathBuf};

use uuvlmi::{
    app::envelope::{check_envelope, EnvelopeRequest},
    Failure, Scenario,
};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn request(s: &Scenario) -> EnvelopeRequest {
    EnvelopeRequest::new((s.clone(), "test".into()), None, None, None, None).unwrap()
}

#[test]
fn near_formation_keeps_its_bounded_input_certificate_and_the_sector_path_closes_but_refuses_the_thrust() {
    let s = Scenario::from_path(root().join("examples/scenarios/real-vehicle/near-formation.json")).unwrap();
    let r = request(&s);
    // The bounded-input certificate holds, so the sector path is not taken: not worse.
    let plain = check_envelope(&r).unwrap().certificate;
    assert!(plain.certified, "{:?}", plain.reason);
    assert!(plain.sector.is_none() && plain.sector_refusal.is_none());
    assert!(plain.ultimate_bound.unwrap().position_m <= 0.0426 * (1.0 + 1e-3));
    // The sector path alone reaches a fixed point with about the same ultimate bound, but its one
    // set through the initial state (no superposition: the sector term is nonlinear) has a large
    // V(0), so its transient envelope's thrust exceeds the limits: refused, by the thrust.
    let sector = r.problem.certify_sector(&lmi::SolverSettings::default()).unwrap().expect("the fixed point closes");
    assert_eq!(sector.failed, Some(Failure::Thrust), "{:?}", sector.reason);
    let report = sector.sector.as_ref().unwrap();
    assert!(report.initial_level > 1.0, "{}", report.initial_level);
    assert_eq!(report.set.margin, 1e-8);
    let ultimate = sector.ultimate_bound.unwrap().position_m;
    assert!(ultimate > 0.0 && ultimate < 0.06, "{ultimate}");
}

/// The robust fleet with a constant 1 s delay, its vehicles already at the target with its
/// velocity, exact model and still water: the most favourable variant of docs/robustness.md.
fn fleet_in_formation_exact(dir: &Path) -> Scenario {
    let text = std::fs::read_to_string(root().join("examples/bluerov2-fleet-robust.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["delay"] = serde_json::json!({"kind": "constant", "tau": 1.0});
    let target = v["target"]["initial"]["velocity"].clone();
    let one = serde_json::json!({"eta": [0.0, 0.0, 0.0], "surge": target[0], "sway": target[1]});
    v["initial"] = serde_json::json!([one.clone(), one.clone(), one.clone(), one]);
    v["uncertainty"] = serde_json::json!({"all": 0.0});
    v["current"] = serde_json::json!([0.0, 0.0]);
    v["current_max"] = serde_json::json!(0.0);
    Scenario::from_json_str(&v.to_string(), &dir.join("examples")).unwrap()
}

#[test]
fn the_robust_fleet_in_formation_is_refused_by_the_bounded_part_not_the_sector() {
    let s = fleet_in_formation_exact(&root());
    let out = check_envelope(&request(&s)).unwrap().certificate;
    assert!(!out.certified);
    assert_eq!(out.failed, Some(Failure::Envelope), "{:?}", out.reason);
    // The sector path was tried and says why it refused: at the first envelope (the target's
    // speed) the sector is strictly dissipative (centre −0.36, radius 0.29 /s) and its set
    // verifies, but the residual at the target's velocity, 0.32 m/s² (the uncancelled drag
    // (1 − κ) D̂(v0) v0), still drives sup ‖e_v‖ to 3.5 m/s: the envelope grows.
    let why = out.sector_refusal.expect("the sector path was tried");
    assert!(why.contains("1: speed ≤ 0.894 m/s, sector centre -0.358 radius 0.287"), "{why}");
}
