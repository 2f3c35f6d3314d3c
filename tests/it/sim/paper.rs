//! The paper's examples, the damping sign, determinism, the command's contract and input errors.

use crate::common;

use std::path::{Path, PathBuf};
use std::process::Command;

use proptest::prelude::*;
use uuvlmi::{Estimator, RunVerdict, Scenario, VehicleModel, VehicleParams};

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples")
}

fn example(n: u32) -> Scenario {
    Scenario::from_path(examples().join(format!("paper-example{n}.json"))).unwrap()
}

fn ultimate(summary: &uuvlmi::Summary) -> f64 {
    summary.ultimate_position_bound.expect("the run reached 0.8 T")
}

#[test]
fn paper_example1_is_bounded_and_the_estimator_helps() {
    // What happens (docs/simulator.md): with the paper's gains on the assumed topology (path,
    // vehicle 1 informed) the errors fall from ~60 m to a few tenths of a metre but do not
    // converge to zero within 200 s: the estimates ŵ wander (the paper's gains violate Theorem 1's
    // condition, docs/paper-gains.md), so the verdict is "bounded", not the paper's "converges to zero".
    let s = example(1);
    let adaptive = uuvlmi::simulate(&s).unwrap().summary;
    assert_eq!(adaptive.verdict, RunVerdict::Bounded, "{}", adaptive.reason);
    let peak = adaptive.vehicles.iter().map(|v| v.peak_position_error).fold(0.0, f64::max);
    assert!(peak > 50.0 && ultimate(&adaptive) < 0.5, "peak {peak}, ultimate {:?}", adaptive.ultimate_position_bound);

    let mut off = s.clone();
    off.estimator = Estimator::Off;
    let off = uuvlmi::simulate(&off).unwrap().summary;
    assert!(ultimate(&adaptive) < 0.5 * ultimate(&off), "adaptive {} vs off {}", ultimate(&adaptive), ultimate(&off));

    let mut known = s;
    known.estimator = Estimator::Known;
    let known = uuvlmi::simulate(&known).unwrap().summary;
    assert_eq!(known.verdict, RunVerdict::Converged, "{}", known.reason);
}

#[test]
fn paper_example2_is_bounded_with_the_leaky_update_law() {
    // With ρ1 = 6 the leakage of (37) keeps ŵ near 0, so the errors are those of the loop
    // without feedforward (a few metres at the uninformed end of the path): "bounded" (Theorem 2
    // claims uniform ultimate boundedness); the nominal loop (ŵ = w) converges.
    let s = example(2);
    let adaptive = uuvlmi::simulate(&s).unwrap().summary;
    assert_eq!(adaptive.verdict, RunVerdict::Bounded, "{}", adaptive.reason);
    assert!(ultimate(&adaptive) < 6.0, "{:?}", adaptive.ultimate_position_bound);
    let mut off = s.clone();
    off.estimator = Estimator::Off;
    let off = uuvlmi::simulate(&off).unwrap().summary;
    assert!(ultimate(&adaptive) <= ultimate(&off), "adaptive {} vs off {}", ultimate(&adaptive), ultimate(&off));
    let mut known = s;
    known.estimator = Estimator::Known;
    let known = uuvlmi::simulate(&known).unwrap().summary;
    assert_eq!(known.verdict, RunVerdict::Converged, "{}", known.reason);
}

fn rk4_unforced(model: &VehicleModel, nu: [f64; 3], h: f64) -> [f64; 3] {
    let f = |x: [f64; 3]| model.acceleration(x, [0.0; 3]);
    let add = |x: [f64; 3], k: [f64; 3], c: f64| [x[0] + c * k[0], x[1] + c * k[1], x[2] + c * k[2]];
    let k1 = f(nu);
    let k2 = f(add(nu, k1, h / 2.0));
    let k3 = f(add(nu, k2, h / 2.0));
    let k4 = f(add(nu, k3, h));
    [0, 1, 2].map(|i| nu[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

proptest! {
    #![proptest_config(common::proptest_config())]

    /// With τ = 0, d/dt ½νᵀMν = −νᵀD(ν)ν ≤ 0 (C(ν) is skew-symmetric); the Fossen-signed file
    /// must make D positive, so the energy never increases along RK4 steps either.
    #[test]
    fn unforced_kinetic_energy_never_increases(u in -3.0..3.0f64, v in -3.0..3.0f64, r in -3.0..3.0f64) {
        let model = VehicleParams::bluerov2().model();
        let nu = [u, v, r];
        let cd = model.coriolis_plus_damping(nu);
        let power = -(nu[0] * cd[0] + nu[1] * cd[1] + nu[2] * cd[2]);
        let d = model.damping(nu);
        let dissipation = d[0] * u * u + d[1] * v * v + d[2] * r * r;
        prop_assert!((power + dissipation).abs() <= 1e-12 * (1.0 + dissipation), "C(ν) does work: {power} vs {dissipation}");
        prop_assert!(power <= 0.0);
        let mut x = nu;
        let mut energy = model.kinetic_energy(x);
        for _ in 0..2000 {
            x = rk4_unforced(&model, x, 1e-3);
            let next = model.kinetic_energy(x);
            prop_assert!(next <= energy * (1.0 + 1e-14) + 1e-300, "{next} > {energy}");
            energy = next;
        }
    }
}

#[test]
fn a_wrong_damping_sign_would_generate_energy() {
    // The negative control of the test above: the paper's printed d11 = X_u + X_u|u||u| with
    // Fossen-signed (negative) data gives negative damping, and the energy test catches it.
    let mut model = VehicleParams::bluerov2().model();
    for c in [&mut model.xu, &mut model.yv, &mut model.nr, &mut model.xuu, &mut model.yvv, &mut model.nrr] {
        *c = -*c;
    }
    let nu = [0.5, 0.2, 0.1];
    assert!(model.kinetic_energy(rk4_unforced(&model, nu, 1e-2)) > model.kinetic_energy(nu));
}

#[test]
fn the_simulated_plant_with_zero_thrust_dissipates() {
    // End to end: a thrust limit of 1e-300 makes τ = 0; the plant columns of trajectory.csv must
    // have a kinetic energy that never increases.
    let mut s = example(2);
    s.duration = 20.0;
    s.thrust_limit = Some(uuvlmi::ThrustLimit { surge: 1e-300, sway: 1e-300, yaw: 1e-300 });
    for (i, v) in s.initial.iter_mut().enumerate() {
        v.sway = 0.3 * i as f64 - 0.2;
        v.yaw_rate = 0.5 - 0.4 * i as f64;
    }
    let run = uuvlmi::simulate(&s).unwrap();
    let model = s.plant.model();
    for i in 1..=3 {
        let [u, v, r] = ["u", "v", "r"].map(|q| run.trajectory.column(&format!("uuv{i}_{q}")).unwrap());
        let energy: Vec<f64> = (0..u.len()).map(|k| model.kinetic_energy([u[k], v[k], r[k]])).collect();
        assert!(energy[0] > 1.0);
        for k in 1..energy.len() {
            assert!(energy[k] <= energy[k - 1] * (1.0 + 1e-14), "vehicle {i}, row {k}: {} > {}", energy[k], energy[k - 1]);
        }
        assert!(energy.last().unwrap() < &(0.5 * energy[0]));
    }
}

/// A scenario file in a fresh temporary directory, with absolute paths to the shipped files.
fn temp_scenario(name: &str, edit: impl FnOnce(&mut serde_json::Value)) -> (PathBuf, PathBuf) {
    let dir = std::env::temp_dir().join(format!("uuvlmi-sim-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(examples().join("paper-example2.json")).unwrap();
    let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
    for key in ["graph", "gains", "vehicle"] {
        let rel = value[key].as_str().unwrap().to_string();
        value[key] = examples().join(rel).display().to_string().into();
    }
    value["duration"] = 20.0.into();
    edit(&mut value);
    let path = dir.join("scenario.json");
    std::fs::write(&path, value.to_string()).unwrap();
    (dir, path)
}

fn simulate_cli(scenario: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_uuvlmi"))
        .args(["simulate", "--scenario"])
        .arg(scenario)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn same_scenario_gives_the_same_bytes() {
    let (dir, scenario) = temp_scenario("determinism", |_| {});
    let (a, b) = (dir.join("a"), dir.join("b"));
    for out in [&a, &b] {
        let o = simulate_cli(&scenario, out, &[]);
        assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    }
    for file in ["trajectory.csv", "summary.json", "trajectories.svg", "position-error-north.svg"] {
        let (x, y) = (std::fs::read(a.join(file)).unwrap(), std::fs::read(b.join(file)).unwrap());
        assert!(!x.is_empty() && x == y, "{file} differs between identical runs");
    }
    let svg = std::fs::read_to_string(a.join("trajectories.svg")).unwrap();
    assert!(["target", "UUV1", "UUV2", "UUV3", "east y [m]", "north x [m]"].iter().all(|t| svg.contains(t)));
    let svg = std::fs::read_to_string(a.join("velocity-error-east.svg")).unwrap();
    assert!(svg.contains("Velocity errors in east (tau = 0.1 s)") && svg.matches("<polyline").count() >= 3);
    let csv = std::fs::read_to_string(a.join("trajectory.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 201, "header + samples every 0.1 s over 20 s");
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn json_output_is_the_summary_and_exit_codes_follow_the_verdict() {
    let (dir, scenario) = temp_scenario("json", |_| {});
    let o = simulate_cli(&scenario, &dir.join("out"), &["--json", "--no-figures"]);
    assert_eq!(o.status.code(), Some(0));
    let printed: serde_json::Value = serde_json::from_slice(&o.stdout).expect("stdout is one JSON object");
    let file: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("out/summary.json")).unwrap()).unwrap();
    assert_eq!(printed, file);
    assert!(!dir.join("out/trajectories.svg").exists(), "--no-figures writes no figures");

    // Far beyond this loop's delay margin: diverged, exit 1.
    let (dir1, diverging) = temp_scenario("diverging", |v| {
        v["tau"] = 2.0.into();
        v["duration"] = 100.0.into();
    });
    let o = simulate_cli(&diverging, &dir1.join("out"), &["--json", "--no-figures"]);
    let printed: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(printed["verdict"], "diverged", "{printed}");
    assert_eq!(o.status.code(), Some(1));

    // An input error: exit 2 with the field named.
    let (dir2, bad) = temp_scenario("bad", |v| v["durration"] = 1.0.into());
    let o = simulate_cli(&bad, &dir2.join("out"), &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("durration"));
    for d in [dir, dir1, dir2] {
        std::fs::remove_dir_all(d).ok();
    }
}

fn rejection(edit: impl FnOnce(&mut serde_json::Value)) -> String {
    let text = std::fs::read_to_string(examples().join("paper-example2.json")).unwrap();
    let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
    edit(&mut value);
    Scenario::from_json_str(&value.to_string(), &examples()).unwrap_err().to_string()
}

#[test]
fn malformed_scenarios_are_rejected_with_the_field_named() {
    assert!(rejection(|v| v["estimatr"] = "off".into()).contains("unknown field `estimatr`"));
    assert!(rejection(|v| v["law"] = "theorem1".into()).contains("needs `tau` = 0"));
    assert!(rejection(|v| v["tau"] = 0.0005.into()).contains("below `dt`"));
    assert!(rejection(|v| v["duration"] = 0.0105.into()).contains("multiple of `dt`"));
    assert!(rejection(|v| v["initial"].as_array_mut().unwrap().truncate(2)).contains("2 vehicles but the graph has 3"));
    assert!(rejection(|v| v["graph"] = "graphs/nonexistent.json".into()).contains("nonexistent.json"));
    assert!(rejection(|v| v["gains"] = serde_json::json!({"kp": 1.5, "kv": 3})).contains("needs gain `r`"));
    assert!(rejection(|v| v["target"]["initial"]["position"] = serde_json::json!([1, 2])).contains("not both"));
    assert!(rejection(|v| v["mismatch"] = serde_json::json!({"x_uu": -1.5})).contains("`x_uu`"));
    assert!(rejection(|v| v["target"]["acceleration"]["x"][0]["kind"] = "tan".into()).contains("unknown variant `tan`"));
    assert!(rejection(|v| v["thrust_limit"] = serde_json::json!({"surge": 10, "sway": 0, "yaw": 1})).contains("thrust_limit.sway"));
    // The seeded draw lands in the paper's ranges.
    let s = example(2);
    assert!(s.target.position.iter().all(|x| (-10.0..10.0).contains(x)));
    assert!((0.0..0.5).contains(&s.target.velocity[0]) && s.target.velocity[1] == 0.0);
}

#[test]
fn with_little_leakage_update_law_37_learns_the_target_weights() {
    // A check of (37)'s signs: with ρ1 = 0.01, ρ2 = 0 (instead of the paper's 6 and 2) every
    // vehicle's estimate moves most of the way to w = [0.4, 0.2 | 0.8, 0.4] in 200 s and the
    // errors drop far below those without feedforward. A sign error would push ŵ away.
    let mut s = example(2);
    s.gains.rho1 = Some(0.01);
    s.gains.rho2 = Some(0.0);
    let run = uuvlmi::simulate(&s).unwrap();
    let mut off = example(2);
    off.estimator = Estimator::Off;
    let off = uuvlmi::simulate(&off).unwrap().summary;
    assert!(
        ultimate(&run.summary) < 0.25 * ultimate(&off),
        "{:?} vs {:?}",
        run.summary.ultimate_position_bound,
        off.ultimate_position_bound
    );
    let last = run.trajectory.rows() - 1;
    let w = [0.4, 0.2, 0.8, 0.4];
    let norm_w = w.iter().map(|x| x * x).sum::<f64>().sqrt();
    for i in 1..=3 {
        let what: Vec<f64> = ["what_x0", "what_x1", "what_y0", "what_y1"]
            .iter()
            .map(|q| run.trajectory.column(&format!("uuv{i}_{q}")).unwrap()[last])
            .collect();
        let miss = what.iter().zip(&w).map(|(a, b)| (a - b) * (a - b)).sum::<f64>().sqrt();
        assert!(miss < 0.5 * norm_w, "UUV{i}: ŵ = {what:?}, |ŵ − w| = {miss}");
    }
}

#[test]
fn validate_names_missing_update_law_gains() {
    let graph = uuvlmi::Graph::path(3, &[0]).unwrap();
    let e = uuvlmi::validate(&graph, &uuvlmi::Gains::pd(1.5, 4.0), uuvlmi::Law::Theorem1, 0.0).unwrap_err().to_string();
    assert!(e.contains("`k1`"), "{e}");
    let e = uuvlmi::validate(&graph, &uuvlmi::Gains::pd(1.5, 4.0), uuvlmi::Law::Theorem1, 0.1).unwrap_err().to_string();
    assert!(e.contains("needs `tau` = 0"), "{e}");
}

#[test]
fn mismatch_current_and_thrust_limits_change_the_outcome() {
    // Not a tautology: the validation plant differs from the controller's model. On Example 2's
    // operating point (targets reaching several m/s, initial errors of 30-60 m) a 0.2 m/s current
    // costs metres of tracking error, and a BlueROV2-sized thrust limit loses the target.
    let base = ultimate(&uuvlmi::simulate(&example(2)).unwrap().summary);
    let mut current = example(2);
    current.current = [0.2, 0.1];
    let with_current = ultimate(&uuvlmi::simulate(&current).unwrap().summary);
    assert!(with_current > base + 1.0, "{with_current} vs {base}");
    let mut limited = example(2);
    limited.thrust_limit = Some(uuvlmi::ThrustLimit { surge: 80.0, sway: 80.0, yaw: 20.0 });
    let limited = uuvlmi::simulate(&limited).unwrap().summary;
    assert_eq!(limited.verdict, RunVerdict::Diverged, "{}", limited.reason);
    assert!(limited.vehicles.iter().all(|v| v.peak_thrust[0] <= 80.0 && v.peak_thrust[1] <= 80.0));
}
