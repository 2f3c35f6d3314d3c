//! Balancing before the Bessel–Legendre LMIs (src/lkf/balance.rs): the certified delay does not
//! depend on the units of the data (scaled and similar copies of the textbook system, whose
//! exact margins follow in closed form), the badly scaled 3×3 system of Olgac & Sipahi certifies
//! within the bisection tolerance of what the LMI certifies at a tight tolerance, and the
//! certificate reported for the user's data is a certificate of the user's data (rebuilt by the
//! independent dense assembly of `lkf_common` and checked with nalgebra eigenvalues).

use nalgebra::DMatrix;
use serde_json::Value;

use crate::common::{example, lambda_max, lambda_min, uuvlmi};
use crate::lkf_common::rebuild;
use uuvlmi::{balance_pair, exact_delay_margin, Balancing, BesselLegendre, DelaySystem, LkfCheck, LkfSettings, LkfSystem, TimeScale};

/// The textbook system's exact delay margin (docs/lkf.md; `delay_exact` checks it).
const TEXTBOOK_EXACT: f64 = 6.172581;
/// The promise of docs/lkf.md: the certified delay is within this relative distance of the
/// largest delay the LMI certifies (the bisection's `rel_tol`).
const PROMISE: f64 = 1e-4;

fn textbook() -> DelaySystem {
    DelaySystem::from_rows(&[vec![-2.0, 0.0], vec![0.0, -0.9]], &[vec![-1.0, 0.0], vec![-1.0, -1.0]]).unwrap()
}

fn olgac_sipahi() -> DelaySystem {
    DelaySystem::from_path(example("systems/olgac-sipahi.json")).unwrap()
}

fn exact(system: &DelaySystem) -> f64 {
    exact_delay_margin(system).unwrap().max_tau().expect("finite exact margin")
}

/// `x_user = D₀ x`: `A ↦ D₀ A D₀⁻¹` (the same system in other units of the state).
fn similar(system: &DelaySystem, d0: &[f64]) -> DelaySystem {
    let t = |m: &DMatrix<f64>| DMatrix::from_fn(m.nrows(), m.ncols(), |i, j| d0[i] * m[(i, j)] / d0[j]);
    DelaySystem::new(t(&system.a), t(&system.ad)).unwrap()
}

fn certified(system: &DelaySystem, order: usize, settings: &LkfSettings) -> f64 {
    BesselLegendre::new(&LkfSystem::full(system), order, settings)
        .and_then(|bl| bl.max_delay())
        .unwrap()
        .certified
        .expect("some delay certified")
}

/// `λ_max` of `M` after the symmetric diagonal scaling to a unit diagonal: the sign of the
/// extreme eigenvalue of a badly scaled matrix, with nalgebra (not the `lmi` crate's faer route).
fn equilibrated_lambda_max(m: &DMatrix<f64>) -> f64 {
    let w: Vec<f64> = (0..m.nrows()).map(|i| 1.0 / m[(i, i)].abs().sqrt()).collect();
    lambda_max(&DMatrix::from_fn(m.nrows(), m.ncols(), |i, j| w[i] * m[(i, j)] * w[j]))
}

/// The user's certificate of `check` rebuilt on the user's data: `Φ ≺ 0`, positivity, `S, R ≻ 0`.
fn assert_certificate_of_user_data(system: &DelaySystem, check: &LkfCheck) {
    let sol = &check.solution;
    let (p, s, r) = (sol.symmetric(&check.vars.p), sol.symmetric(&check.vars.s), sol.symmetric(&check.vars.r));
    let n = system.dim();
    let (phi, pos) = rebuild(&system.a, &system.ad, &DMatrix::identity(n, n), check.order, check.h, &p, &s, &r);
    assert!(equilibrated_lambda_max(&phi) < 0.0, "Phi not negative definite at h = {}", check.h);
    assert!(equilibrated_lambda_max(&(-pos)) < 0.0, "V > 0 fails at h = {}", check.h);
    assert!(lambda_min(&s) > 0.0 && lambda_min(&r) > 0.0);
}

/// `A, A_d ↦ c A, c A_d` has exact margin `exact/c` (time in other units); order 2 (and 1)
/// certifies the same `c τ*` for `c = 10⁻³ … 10³` to the promised 1e-4, never above `exact/c`.
#[test]
fn scaled_copies_certify_the_same_delay() {
    let settings = LkfSettings::default();
    for order in [1, 2] {
        let mut normalized = Vec::new();
        for k in -3..=3 {
            let c = 10f64.powi(k);
            let sys = DelaySystem::new(textbook().a * c, textbook().ad * c).unwrap();
            let e = exact(&sys);
            assert!((e * c - TEXTBOOK_EXACT).abs() < 1e-5, "c = {c}: exact {e}");
            let h = certified(&sys, order, &settings);
            assert!(h <= e, "order {order}, c = {c}: certified {h} above the exact margin {e}");
            normalized.push(h * c);
        }
        let (lo, hi) = normalized.iter().fold((f64::INFINITY, 0.0f64), |(l, h), &v| (l.min(v), h.max(v)));
        assert!(hi - lo <= PROMISE * hi, "order {order}: c·τ* over c = 1e-3..1e3: {normalized:?}");
    }
}

/// The same system in state units from 10⁻³ to 10³ (a diagonal similarity): the same order-2
/// delay as the plain system to 1e-4, below the (unchanged) exact margin, and the reported
/// certificate holds on the user's badly scaled data.
#[test]
fn similar_copies_certify_the_same_delay_with_a_user_certificate() {
    let settings = LkfSettings::default();
    let plain = certified(&textbook(), 2, &settings);
    for d0 in [[1e-3, 1e3], [1e3, 1e-3], [1.0, 1e3]] {
        let sys = similar(&textbook(), &d0);
        let e = exact(&sys);
        assert!((e - TEXTBOOK_EXACT).abs() < 1e-5, "{d0:?}: exact {e}");
        let h = certified(&sys, 2, &settings);
        assert!(h <= e && (h - plain).abs() <= PROMISE * plain, "{d0:?}: {h} vs plain {plain}");
        let check = BesselLegendre::new(&LkfSystem::full(&sys), 2, &settings).and_then(|bl| bl.check(h)).unwrap();
        assert!(check.certified, "{d0:?}: {}", check.solution.summary());
        assert_certificate_of_user_data(&sys, &check);
    }
}

/// Olgac & Sipahi's 3×3 system (entries up to 70.3): the exact margin is the published 0.1624
/// (to the 4 digits printed), and the order-2 delay certified with the default tolerance is
/// within 1e-4 of the reference, established by a second route: the bisection at rel_tol 1e-7,
/// and direct checks (certified at τ*, not at τ*(1 + 2e-4)).
#[test]
fn olgac_sipahi_order_2_within_the_promise() {
    let sys = olgac_sipahi();
    let e = exact(&sys);
    assert!((e - 0.1624).abs() < 1e-4, "exact {e}");
    let default = LkfSettings::default();
    let tau = certified(&sys, 2, &default);
    let tight = certified(&sys, 2, &LkfSettings { rel_tol: 1e-7, ..LkfSettings::default() });
    assert!(tau <= e && tight <= e);
    assert!(tau >= tight * (1.0 - PROMISE), "default {tau}, tight reference {tight}");
    let lkf = LkfSystem::full(&sys);
    let at = BesselLegendre::new(&lkf, 2, &default).and_then(|bl| bl.check(tau)).unwrap();
    assert!(at.certified, "{}", at.solution.summary());
    assert_certificate_of_user_data(&sys, &at);
    let above = BesselLegendre::new(&lkf, 2, &default).and_then(|bl| bl.check(tau * (1.0 + 2.0 * PROMISE))).unwrap();
    assert!(!above.certified, "certified at {} = τ*(1 + 2e-4)", above.h);
    // What balancing changed (docs/lkf.md): the data as given certified 0.162013, 5e-4 short.
    let unbalanced = certified(&sys, 2, &LkfSettings { balance: false, ..LkfSettings::default() });
    assert!(unbalanced <= tau, "unbalanced {unbalanced} above balanced {tau}");
}

/// The map of a balanced certificate to the user's data is the congruence of the module docs,
/// checked on arbitrary (not solver-produced) matrices: `Φ_user = (κ/s) Uᵀ Φ̃ U` and
/// `pos_user = κ Tᵀ pos̃ T`, with both sides rebuilt by the independent dense assembly.
#[test]
fn certificate_map_is_the_stated_congruence() {
    let sys = olgac_sipahi();
    let lkf = LkfSystem::full(&sys);
    let (order, h) = (2, 0.15);
    let b = Balancing::of(&lkf, h, TimeScale::Delay);
    let bal = b.balanced(&lkf);
    assert_eq!(bal.c, DMatrix::identity(3, 3), "C = I stays I (E = D)");
    assert!(b.state_scaling.iter().all(|d| d.log2().fract() == 0.0), "powers of 2: {:?}", b.state_scaling);
    let sym = |k: usize, seed: f64| {
        let m = DMatrix::from_fn(k, k, |i, j| ((i * 7 + j * 3) as f64 * seed).sin());
        &m * m.transpose() + DMatrix::identity(k, k)
    };
    let (pt, st, rt) = (sym(3 * (order + 1), 0.37), sym(3, 0.91), sym(3, 1.3));
    let (p, s, r) = b.certificate_to_user(order, &pt, &st, &rt);
    let (phi, pos) = rebuild(&sys.a, &sys.ad, &DMatrix::identity(3, 3), order, h, &p, &s, &r);
    let (phit, post) = rebuild(&bal.a, &bal.bd, &bal.c, order, b.balanced_delay(h), &pt, &st, &rt);
    let kappa = b.margin_rescale(order);
    let dinv: Vec<f64> = b.state_scaling.iter().map(|d| 1.0 / d).collect();
    let u: Vec<f64> = dinv.iter().cycle().take(3 * (order + 2)).copied().collect();
    let t: Vec<f64> = (0..3 * (order + 1)).map(|i| if i < 3 { dinv[i] } else { dinv[i % 3] / b.time_scale }).collect();
    let expect_phi = DMatrix::from_fn(phi.nrows(), phi.ncols(), |i, j| kappa / b.time_scale * u[i] * phit[(i, j)] * u[j]);
    let expect_pos = DMatrix::from_fn(pos.nrows(), pos.ncols(), |i, j| kappa * t[i] * post[(i, j)] * t[j]);
    assert!((&phi - &expect_phi).abs().max() <= 1e-12 * phi.abs().max(), "Phi map");
    assert!((&pos - &expect_pos).abs().max() <= 1e-12 * pos.abs().max(), "positivity map");
}

/// Balancing on or off never certifies an unstable system, and `--no-balance` / the JSON
/// `balancing` key say how the LMIs were solved.
#[test]
fn failure_paths_and_the_json_contract() {
    let unstable = DelaySystem::from_rows(&[vec![1.0, 0.0], vec![0.0, -1.0]], &[vec![0.5, 0.0], vec![0.0, 0.0]]).unwrap();
    for balance in [true, false] {
        let check = BesselLegendre::new(&LkfSystem::full(&unstable), 1, &LkfSettings { balance, ..LkfSettings::default() })
            .and_then(|bl| bl.check(0.1))
            .unwrap();
        assert!(!check.certified, "balance {balance}: {}", check.solution.summary());
    }
    let path = example("systems/olgac-sipahi.json");
    let out = uuvlmi(&["delay-system", "--system", &path, "--order", "1", "--json"]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["balancing"]["time_scale"], "delay");
    assert_eq!(v["balancing"]["state_scaling"].as_array().map(Vec::len), Some(3));
    let out = uuvlmi(&["delay-system", "--system", &path, "--order", "1", "--json", "--no-balance"]);
    assert_eq!(out.status.code(), Some(0));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["balancing"], Value::Null);
    let out = uuvlmi(&["delay-system", "--system", &path, "--json"]);
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v.get("balancing").is_none(), "no LKF, no balancing key");
}

/// Entries whose squared norms would overflow are not balanced (no endless loop in the
/// balancing's norm comparisons); `D = I` leaves the data as they are.
#[test]
fn huge_entries_are_left_unbalanced() {
    let a = DMatrix::from_row_slice(2, 2, &[-1e200, 0.0, 0.0, -1.0]);
    let ad = DMatrix::from_row_slice(2, 2, &[0.0, 1e200, 0.0, -0.5]);
    let (d, ab, adb) = balance_pair(&a, &ad);
    assert_eq!(d, vec![1.0, 1.0]);
    assert_eq!((ab, adb), (a, ad));
}
