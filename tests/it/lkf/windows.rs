//! Bessel–Legendre certificates in stability windows away from `h = 0` (src/lkf/windows.rs) and
//! `delay-system --tau`, against second routes: the closed-form crossings and the published
//! window of the Gu–Kharitonov–Chen system, the spectral discretization of the generator
//! (stability at every certified end), fresh solves at the reported ends, and soundness (no
//! certificate at a delay where the exact analysis finds the system unstable).

use std::f64::consts::PI;

use serde_json::Value;
use uuvlmi::{
    app::delay_system::{delay_system, DelaySystemRequest},
    app::AppError,
    exact_delay_margin, spectral_abscissa, window_brackets, window_hierarchy, BesselLegendre, DelayMarginReport, DelaySystem, LkfSettings,
    LkfSystem, WindowCertificate,
};

use crate::common::{example, uuvlmi, Draws};

/// `A = [[0, 1], [−k, c]]`, `A_d = [[0, 0], [d, 0]]`: characteristic function
/// `s² − c s + k − d e^{−sh}`. `(k, c, d) = (2, 0.1, 1)` is the Gu–Kharitonov–Chen system.
fn second_order(k: f64, c: f64, d: f64) -> DelaySystem {
    DelaySystem::from_rows(&[vec![0.0, 1.0], vec![-k, c]], &[vec![0.0, 0.0], vec![d, 0.0]]).unwrap()
}

fn gkc() -> DelaySystem {
    DelaySystem::from_path(example("systems/gu-kharitonov-chen.json")).unwrap()
}

/// Chebyshev nodes enough for the rightmost roots at these delays (|s| ≤ 2, h ≤ 3): 20 + 2·h·|s|
/// with room to spare (src/delay/spectral.rs).
const NODES: usize = 48;

/// Every order 0..=max_order in every window, as `delay-system` computes them.
fn windows_of(system: &DelaySystem, max_order: usize) -> (DelayMarginReport, Vec<Vec<WindowCertificate>>) {
    let settings = LkfSettings::default();
    let report = exact_delay_margin(system).unwrap();
    let lkf = LkfSystem::full(system);
    let from_zero = BesselLegendre::new(&lkf, max_order, &settings).and_then(|bl| bl.hierarchy_with_margin(&report.margin)).unwrap();
    let windows = window_hierarchy(&lkf, max_order, &report, &from_zero, &settings).unwrap();
    (report, windows)
}

/// The closed form of the crossings: at `s = jω`, `e^{−jωh} = 2 − ω² − 0.1jω` needs
/// `(2 − ω²)² + 0.01ω² = 1`, i.e. `ω² = (3.99 ∓ √3.9201)/2`, and `h = (−arg(2 − ω² − 0.1jω) mod 2π)/ω`.
#[test]
fn gkc_window_matches_the_closed_form_and_the_published_values() {
    let report = exact_delay_margin(&gkc()).unwrap();
    assert!(!report.stable_at_zero && report.unstable_roots_at_zero == 2);
    let delay = |w2: f64| {
        let w: f64 = w2.sqrt();
        let arg = (-0.1 * w).atan2(2.0 - w2);
        (-arg).rem_euclid(2.0 * PI) / w
    };
    let disc = 3.99f64.powi(2) - 12.0;
    let (lo, hi) = (delay((3.99 - disc.sqrt()) / 2.0), delay((3.99 + disc.sqrt()) / 2.0));
    assert_eq!(report.stability_windows.len(), 1, "{:?}", report.stability_windows);
    let w = report.stability_windows[0];
    // The sweep refines crossings to ~1e-13 relative in ω (src/delay/exact/sweep.rs).
    assert!((w.start - lo).abs() < 1e-9 && (w.end.unwrap() - hi).abs() < 1e-9, "{w:?} vs ({lo}, {hi})");
    // Gu, Kharitonov & Chen, Stability of Time-Delay Systems (2003): stable exactly for
    // h ∈ (0.10017, 1.71785), printed to 5 decimals; the closed form gives 0.1001683 and
    // 1.7178582, so the upper end is cut rather than rounded: within one unit of the last digit.
    assert!((w.start - 0.10017).abs() <= 1e-5 && (w.end.unwrap() - 1.71785).abs() <= 1e-5, "{w:?}");
    // The spectral route: unstable just outside, stable just inside.
    for (h, stable) in [(0.99 * lo, false), (1.01 * lo, true), (0.99 * hi, true), (1.01 * hi, false)] {
        assert_eq!(spectral_abscissa(&gkc(), h, NODES).unwrap() < 0.0, stable, "h = {h}");
    }
}

/// Orders ≥ 1 certify a sub-interval strictly inside the window, order 0 (Jensen) nothing; the
/// reported ends pass a fresh solve; the hierarchy is nested.
#[test]
fn gkc_orders_certify_inside_the_window() {
    let (report, windows) = windows_of(&gkc(), 3);
    let w = report.stability_windows[0];
    let (lo, hi) = (w.start, w.end.unwrap());
    assert!(windows.iter().all(|row| row.len() == 1));
    assert_eq!(windows[0][0].certified, None, "Jensen certifies no delay of this system");
    let settings = LkfSettings::default();
    let lkf = LkfSystem::full(&gkc());
    let mut previous: Option<(f64, f64)> = None;
    for (order, row) in windows.iter().enumerate().skip(1) {
        let (a, b) = row[0].certified.unwrap_or_else(|| panic!("order {order} certifies nothing"));
        assert!(lo < a && a < b && b < hi, "order {order}: [{a}, {b}] not strictly inside ({lo}, {hi})");
        for h in [a, b] {
            assert!(row[0].tested.contains(&(h, true)), "order {order}: {h} not among the passed tests");
            assert!(BesselLegendre::new(&lkf, order, &settings).and_then(|bl| bl.check(h)).unwrap().certified, "order {order} at {h}");
        }
        // Nested up to the bisection's resolution (rel_tol at each end).
        if let Some((pa, pb)) = previous {
            assert!(a <= pa * (1.0 + 2e-4) && b >= pb * (1.0 - 2e-4), "order {order}: [{a}, {b}] inside [{pa}, {pb}]");
        }
        previous = Some((a, b));
    }
    // Values measured by this code when recorded (docs/lkf.md), as bounds less the resolution.
    let (a2, b2) = windows[2][0].certified.unwrap();
    assert!(a2 <= 0.10019 && b2 >= 1.7120, "order 2: [{a2}, {b2}]");
    let (a1, b1) = windows[1][0].certified.unwrap();
    assert!(a1 <= 0.10053 && b1 >= 1.5403, "order 1: [{a1}, {b1}]");
}

/// Soundness: wherever the exact analysis finds the system unstable, no order certifies.
#[test]
fn gkc_no_certificate_outside_the_window() {
    let system = gkc();
    let report = exact_delay_margin(&system).unwrap();
    let lkf = LkfSystem::full(&system);
    let w = report.stability_windows[0];
    let outside = [0.02, 0.05, 0.999 * w.start, 1.001 * w.end.unwrap(), 2.0, 3.0, 6.4];
    for h in outside {
        assert_eq!(report.is_stable_at(h), Some(false), "h = {h}");
        assert!(spectral_abscissa(&system, h, NODES).unwrap() > 0.0, "h = {h}: the spectral route finds it stable");
        for order in 0..=3 {
            let c = BesselLegendre::new(&lkf, order, &LkfSettings::default()).and_then(|bl| bl.check(h)).unwrap();
            assert!(!c.certified, "order {order} certified h = {h}, where the system is unstable");
        }
    }
}

/// The functional with the factored delayed term (the route `check --criterion bessel-legendre`
/// takes for the tracking loop, `LkfSystem::factored`) needs no stability at `h = 0` either:
/// `A_d = [0; 1][1, 0]` certifies inside the window and not outside. (The tracking loop itself
/// is always stable at τ = 0: `s² + (Kp + Kv s)λ` with `λ > 0` the eigenvalues of `H = L + B`.)
#[test]
fn factored_functional_certifies_a_system_unstable_at_zero() {
    let system = gkc();
    let factored = LkfSystem::factored(system.a.clone(), nalgebra::dmatrix![0.0; 1.0], nalgebra::dmatrix![1.0, 0.0]).unwrap();
    assert_eq!(factored.delay_system().unwrap().ad, system.ad);
    let s = LkfSettings::default();
    assert!(BesselLegendre::new(&factored, 2, &s).and_then(|bl| bl.check(0.5)).unwrap().certified);
    assert!(!BesselLegendre::new(&factored, 2, &s).and_then(|bl| bl.check(2.0)).unwrap().certified);
}

fn request(system: DelaySystem, order: usize, tau: Option<f64>) -> Result<DelaySystemRequest, AppError> {
    DelaySystemRequest::new(system, Some(order), None, None)?.with_tau(tau)
}

#[test]
fn at_tau_inside_and_outside() {
    let inside = delay_system(&request(gkc(), 2, Some(0.5)).unwrap()).unwrap();
    let at = inside.at_tau.as_ref().unwrap();
    assert_eq!(at.exact_stable, Some(true));
    assert!(at.window.is_some_and(|w| w.start < 0.5 && w.end.is_some_and(|e| e > 0.5)));
    let certified: Vec<bool> = at.bessel_legendre.iter().map(|v| v.certified).collect();
    assert_eq!(certified, [false, true, true], "Jensen fails, orders 1 and 2 certify h = 0.5");
    for v in at.bessel_legendre.iter().filter(|v| v.certified) {
        assert!(v.worst_margin.unwrap() >= v.margin * (1.0 - 1e-9), "{v:?}");
    }
    assert!(inside.succeeded() && at.note.is_none());
    // The searches are not run with tau.
    assert!(inside.bessel_legendre.is_none() && inside.bessel_legendre_windows.is_none());

    let outside = delay_system(&request(gkc(), 2, Some(2.0)).unwrap()).unwrap();
    let at = outside.at_tau.as_ref().unwrap();
    assert_eq!(at.exact_stable, Some(false));
    assert!(at.window.is_none() && at.bessel_legendre.iter().all(|v| !v.certified));
    assert!(!outside.succeeded());
}

/// Every certificate `delay-system` prints (each order from 0, each window, at one delay, a
/// time-varying range's constant delays) is held against the exact windows, and none is outside
/// them here: no CONTRADICTION line. The second route: the spectral discretization finds the
/// system stable at both ends of every certified interval.
#[test]
fn delay_system_certificates_lie_inside_the_exact_windows() {
    let stable = |system: &DelaySystem, h: f64| spectral_abscissa(system, h, NODES).unwrap() < 0.0;
    // Unstable at 0, one window away from it (the window search).
    let out = delay_system(&request(gkc(), 2, None).unwrap()).unwrap();
    assert!(out.contradictions.is_empty(), "{:?}", out.contradictions);
    let windows = out.bessel_legendre_windows.as_ref().expect("a window away from 0");
    let certified: Vec<[f64; 2]> = windows.iter().flatten().filter_map(|w| w.certified).collect();
    assert!(!certified.is_empty());
    for [a, b] in certified {
        assert!(stable(&gkc(), a) && stable(&gkc(), b), "[{a}, {b}]");
    }
    // Stable at 0: each order from 0, then a time-varying range of rate 0.5 from 0.1.
    let textbook = DelaySystem::from_path(example("systems/textbook.json")).unwrap();
    let spec = uuvlmi::app::time_varying::VariationSpec::new(Some(0.5), Some(0.1)).unwrap();
    let out = delay_system(&request(textbook.clone(), 1, None).unwrap().with_time_varying(Some(spec))).unwrap();
    assert!(out.contradictions.is_empty(), "{:?}", out.contradictions);
    let from_zero: Vec<f64> = out.max_tau.bessel_legendre.iter().flatten().flatten().copied().collect();
    let ranges: Vec<f64> = out.max_tau.time_varying.as_ref().unwrap().by_order.iter().flatten().copied().collect();
    assert!(!from_zero.is_empty() && !ranges.is_empty());
    for h in from_zero.into_iter().chain(ranges) {
        assert!(stable(&textbook, h), "h = {h}");
    }
    // At one delay inside the window: certified, no contradiction, no note.
    let out = delay_system(&request(gkc(), 2, Some(0.5)).unwrap()).unwrap();
    assert!(out.contradictions.is_empty() && out.at_tau.as_ref().unwrap().note.is_none(), "{:?}", out.contradictions);
}

#[test]
fn tau_is_validated() {
    let field = |r: Result<DelaySystemRequest, AppError>| match r.unwrap_err() {
        AppError::Invalid { field, .. } => field,
        other => panic!("{other}"),
    };
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert_eq!(field(request(gkc(), 1, Some(bad))), "tau", "tau = {bad}");
    }
    assert_eq!(field(DelaySystemRequest::new(gkc(), None, None, None).unwrap().with_tau(Some(0.5))), "tau");
}

fn json(args: &[&str]) -> (Option<i32>, Value) {
    let out = uuvlmi(args);
    let v = serde_json::from_slice(&out.stdout).unwrap_or(Value::Null);
    (out.status.code(), v)
}

#[test]
fn cli_windows_and_exit_codes() {
    let gkc = example("systems/gu-kharitonov-chen.json");
    let (code, v) = json(&["delay-system", "--system", &gkc, "--order", "2", "--json"]);
    assert_eq!(code, Some(0));
    assert_eq!(v["max_tau"]["bessel_legendre"], serde_json::json!([null, null, null]), "nothing from h = 0");
    let windows = v["bessel_legendre_windows"].as_array().unwrap();
    assert_eq!(windows.len(), 3);
    // The binary prints what the library computes.
    let (_, lib) = windows_of(&gkc_system(&gkc), 2);
    for (order, row) in windows.iter().enumerate() {
        let entry = &row.as_array().unwrap()[0];
        assert!(entry["window"][0].as_f64().unwrap() > 0.1 && entry["solves"].as_u64().unwrap() >= 1);
        match lib[order][0].certified {
            None => assert_eq!(entry["certified"], Value::Null, "order {order}"),
            Some((a, b)) => {
                assert_eq!(entry["certified"][0].as_f64(), Some(a), "order {order}");
                assert_eq!(entry["certified"][1].as_f64(), Some(b), "order {order}");
            }
        }
    }
    // Jensen alone certifies nothing: exit 1.
    let (code, v) = json(&["delay-system", "--system", &gkc, "--order", "0", "--json"]);
    assert_eq!(code, Some(1));
    assert_eq!(v["bessel_legendre_windows"][0][0]["certified"], Value::Null);
    // --tau: exit 0 when the highest order certifies it, 1 otherwise, 2 without --order or at 0.
    let (code, v) = json(&["delay-system", "--system", &gkc, "--order", "1", "--tau", "0.5", "--json"]);
    assert_eq!(code, Some(0));
    assert_eq!(v["at_tau"]["exact_stable"], Value::Bool(true));
    assert_eq!(v["at_tau"]["bessel_legendre"][1]["certified"], Value::Bool(true));
    assert!(v.get("bessel_legendre_windows").is_none() && v["max_tau"].get("bessel_legendre").is_none());
    let (code, v) = json(&["delay-system", "--system", &gkc, "--order", "2", "--tau", "0.05", "--json"]);
    assert_eq!((code, &v["at_tau"]["exact_stable"]), (Some(1), &Value::Bool(false)));
    assert_eq!(uuvlmi(&["delay-system", "--system", &gkc, "--tau", "0.5"]).status.code(), Some(2));
    assert_eq!(uuvlmi(&["delay-system", "--system", &gkc, "--order", "1", "--tau", "0"]).status.code(), Some(2));
    // The human report shows the windows and the verdicts at tau.
    let text = String::from_utf8(uuvlmi(&["delay-system", "--system", &gkc, "--order", "1"]).stdout).unwrap();
    assert!(text.contains("in each stability window") && text.contains("(0.100168, 1.717858)"), "{text}");
    let text = String::from_utf8(uuvlmi(&["delay-system", "--system", &gkc, "--order", "1", "--tau", "0.5"]).stdout).unwrap();
    assert!(text.contains("At h = 0.5: exact analysis STABLE") && text.contains("CERTIFIED"), "{text}");
}

fn gkc_system(path: &str) -> DelaySystem {
    DelaySystem::from_path(path).unwrap()
}

/// A system stable at 0 with one window keeps its output; with a second window (Olgac–Sipahi) the
/// first window's entry is the bisection from 0 (`[0, max_tau]`).
#[test]
fn stable_at_zero_systems() {
    let (_, v) = json(&["delay-system", "--system", &example("systems/textbook.json"), "--order", "1", "--json"]);
    assert!(v.get("bessel_legendre_windows").is_none());
    let (code, v) = json(&["delay-system", "--system", &example("systems/olgac-sipahi.json"), "--order", "3", "--json"]);
    assert_eq!(code, Some(0));
    let windows = v["bessel_legendre_windows"].as_array().unwrap();
    for (order, row) in windows.iter().enumerate() {
        let row = row.as_array().unwrap();
        assert_eq!(row.len(), 2, "order {order}: two stability windows");
        assert_eq!(row[0]["certified"][0].as_f64(), Some(0.0));
        assert_eq!(row[0]["certified"][1], v["max_tau"]["bessel_legendre"][order]);
    }
    // Order 3 certifies the second window (0.1859, 0.2220) too.
    let second = &windows[3][1];
    let (a, b) = (second["certified"][0].as_f64().unwrap(), second["certified"][1].as_f64().unwrap());
    let (lo, hi) = (second["window"][0].as_f64().unwrap(), second["window"][1].as_f64().unwrap());
    assert!(lo < a && a < b && b < hi && (b - a) > 0.9 * (hi - lo), "[{a}, {b}] in ({lo}, {hi})");
}

/// Property: on random second-order systems `s² − c s + k − d e^{−sh}` (many unstable at 0 and
/// stabilized by the delay, some with several windows), every certified interval lies inside an
/// exact stability window, its ends are stable by the spectral route too, and no order certifies
/// the middle of an unstable gap or just outside a window.
#[test]
fn every_certified_interval_lies_inside_an_exact_window() {
    let mut draws = Draws::new(20_240_611);
    let settings = LkfSettings::default();
    let (mut certified_windows, mut away_from_zero) = (0, 0);
    for case in 0..8 {
        let (k, c, d) = draws.draw((1.2f64..3.0, -0.3f64..0.15, 0.5f64..1.2));
        let system = second_order(k, c, d);
        let lkf = LkfSystem::full(&system);
        let (report, windows) = windows_of(&system, 2);
        let brackets = window_brackets(&report, &settings);
        for cert in windows.iter().flatten() {
            let Some((a, b)) = cert.certified else { continue };
            certified_windows += 1;
            let w = cert.window;
            away_from_zero += usize::from(w.lo > 0.0);
            let inside = if w.lo == 0.0 { a == 0.0 } else { w.lo < a };
            assert!(inside && a <= b && b < w.hi, "case {case} ({k}, {c}, {d}): [{a}, {b}] vs {w:?}");
            assert!(brackets.contains(&w));
            for h in [a, b].into_iter().filter(|&h| h > 0.0) {
                assert_eq!(report.is_stable_at(h), Some(true), "case {case}: h = {h}");
                assert!(spectral_abscissa(&system, h, NODES).unwrap() < 0.0, "case {case}: h = {h} unstable by the spectral route");
            }
        }
        // Soundness between and around the windows.
        let mut unstable_points: Vec<f64> = brackets.windows(2).map(|p| 0.5 * (p[0].hi + p[1].lo)).collect();
        unstable_points.extend(brackets.iter().filter(|w| w.lo > 0.0).map(|w| 0.99 * w.lo));
        unstable_points.extend(brackets.iter().filter(|w| !w.capped).map(|w| 1.01 * w.hi));
        for h in unstable_points.into_iter().filter(|&h| report.is_stable_at(h) == Some(false)) {
            for order in 0..=2 {
                assert!(
                    !BesselLegendre::new(&lkf, order, &settings).and_then(|bl| bl.check(h)).unwrap().certified,
                    "case {case}: order {order} at {h}"
                );
            }
        }
    }
    // With this seed: 20 certified (order, window) pairs, 8 of them in windows away from 0.
    assert!(certified_windows >= 10 && away_from_zero >= 4, "too few certified windows: {certified_windows}, {away_from_zero} away from 0");
}
