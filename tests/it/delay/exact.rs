//! Exact delay margin of generic `ẋ = A x + A_d x(t − h)`: closed forms, the textbook system by
//! its factorization, stability windows, and the spectral (Breda–Maset–Vermiglio) cross-check.

use crate::common;

use std::f64::consts::PI;

use nalgebra::{dmatrix, DMatrix};
use proptest::prelude::*;
use uuvlmi::{exact_delay_margin, rightmost_roots, spectral_abscissa, CrossingDirection, DelayError, DelayMargin, DelaySystem};

fn system(a: DMatrix<f64>, ad: DMatrix<f64>) -> DelaySystem {
    DelaySystem::new(a, ad).expect("valid system")
}

/// Closed form for the scalar `ẋ = a x + b x(t − h)` (Hayes, J. London Math. Soc. 25, 1950;
/// e.g. Gu, Kharitonov & Chen, Stability of Time-Delay Systems, 2003, Sec. 2.2): at `s = jω`,
/// `jω − a = b e^{−jωh}` needs `ω² = b² − a²`, and `cos ωh = −a/b`, `sin ωh = −ω/b`. Stable at
/// h = 0 iff `a + b < 0`; then the margin is `arccos(−a/b)/√(b² − a²)` when `b < −|a|` and there
/// is no crossing (stable for every delay) when `|b| ≤ −a`.
fn scalar_margin(a: f64, b: f64) -> Option<Option<(f64, f64)>> {
    if a + b >= 0.0 {
        return None; // unstable at 0
    }
    if b.abs() <= -a {
        return Some(None);
    }
    let omega = (b * b - a * a).sqrt();
    Some(Some(((-a / b).acos() / omega, omega)))
}

#[test]
fn pure_delay_margin_is_half_pi() {
    let report = exact_delay_margin(&system(dmatrix![0.0], dmatrix![-1.0])).unwrap();
    assert!(report.stable_at_zero);
    let DelayMargin::Finite { tau, omega } = report.margin else { panic!("{:?}", report.margin) };
    assert!((tau - PI / 2.0).abs() < 1e-11, "tau = {tau}");
    assert!((omega - 1.0).abs() < 1e-11, "omega = {omega}");
    assert_eq!(report.crossings.len(), 1);
    assert_eq!(report.crossings[0].direction, CrossingDirection::Destabilizing);
    assert_eq!(report.stability_windows.len(), 1);
    assert_eq!(report.stability_windows[0].start, 0.0);
    assert!((report.stability_windows[0].end.unwrap() - PI / 2.0).abs() < 1e-11);
    assert_eq!(report.sweep.unresolved_cells, 0);
}

#[test]
fn textbook_system_factorizes_into_two_scalar_systems() {
    // A_d lower triangular: det(sI − A − A_d e^{−sh}) = (s + 2 + e^{−sh})(s + 0.9 + e^{−sh}).
    let sys = system(dmatrix![-2.0, 0.0; 0.0, -0.9], dmatrix![-1.0, 0.0; -1.0, -1.0]);
    let report = exact_delay_margin(&sys).unwrap();
    assert!(report.stable_at_zero);
    // Second route, by hand: the first factor (a, b) = (−2, −1) never crosses (|b| < −a); the
    // second, (−0.9, −1), crosses at ω = √0.19, h = arccos(−0.9)/√0.19.
    assert_eq!(scalar_margin(-2.0, -1.0), Some(None));
    let (hand_tau, hand_omega) = scalar_margin(-0.9, -1.0).unwrap().unwrap();
    let DelayMargin::Finite { tau, omega } = report.margin else { panic!("{:?}", report.margin) };
    assert!((tau - hand_tau).abs() < 1e-10, "{tau} vs {hand_tau}");
    assert!((omega - hand_omega).abs() < 1e-10);
    // The published value (e.g. Seuret & Gouaisbaut, Automatica 49, 2013, Table 1).
    assert!((tau - 6.17258).abs() < 5e-6, "tau = {tau}");
    assert_eq!(report.crossings.len(), 1);
    assert_eq!(report.stability_windows.len(), 1);
}

#[test]
fn scalar_closed_forms() {
    for &(a, b) in &[(0.0, -1.0), (-0.5, -2.0), (0.5, -1.0), (1.0, -3.0), (-1.0, -0.5), (-3.0, 2.0), (0.2, 0.5), (-0.1, -10.0)] {
        let report = exact_delay_margin(&system(dmatrix![a], dmatrix![b])).unwrap();
        match scalar_margin(a, b) {
            None => {
                assert!(!report.stable_at_zero, "a = {a}, b = {b}");
                assert_eq!(report.margin, DelayMargin::UnstableAtZero);
            }
            Some(None) => {
                assert_eq!(report.margin, DelayMargin::StableForAllDelays, "a = {a}, b = {b}");
                assert!(report.crossings.is_empty());
            }
            Some(Some((hand_tau, hand_omega))) => {
                let DelayMargin::Finite { tau, omega } = report.margin else { panic!("a = {a}, b = {b}: {:?}", report.margin) };
                assert!((tau - hand_tau).abs() < 1e-10 * hand_tau.max(1.0), "a = {a}, b = {b}: {tau} vs {hand_tau}");
                assert!((omega - hand_omega).abs() < 1e-10 * hand_omega.max(1.0));
            }
        }
    }
}

/// `ẍ + 2ζẋ + x + k x(t − τ) = 0`, the second-order equation with stability switches studied by
/// Cooke & Grossman (J. Math. Anal. Appl. 86, 1982). Hand route: crossings where
/// `F(y) = (1 − y)² + 4ζ²y − k² = 0`, `y = ω²`; `e^{−jωτ} = −(1 − ω² + 2jζω)/k`; the direction
/// is `sign F'(ω²)` (Cooke & van den Driessche, Funkcial. Ekvac. 29, 1986).
fn oscillator(zeta: f64, k: f64) -> DelaySystem {
    system(dmatrix![0.0, 1.0; -1.0, -2.0 * zeta], dmatrix![0.0, 0.0; -k, 0.0])
}

fn oscillator_hand_crossings(zeta: f64, k: f64) -> Vec<(f64, f64, i64)> {
    let p = 1.0 - 2.0 * zeta * zeta;
    let disc = p * p - (1.0 - k * k);
    assert!(disc > 0.0 && k < 1.0);
    [p + disc.sqrt(), p - disc.sqrt()]
        .iter()
        .map(|&y| {
            let omega = y.sqrt();
            let z = -num_complex::Complex64::new(1.0 - y, 2.0 * zeta * omega) / k;
            let tau0 = (-z.arg()).rem_euclid(2.0 * PI) / omega;
            let slope = -2.0 * (1.0 - y) + 4.0 * zeta * zeta;
            (omega, tau0, if slope > 0.0 { 1 } else { -1 })
        })
        .collect()
}

#[test]
fn oscillator_regains_stability_several_windows() {
    let (zeta, k) = (0.05, 0.5);
    let sys = oscillator(zeta, k);
    let report = exact_delay_margin(&sys).unwrap();
    assert!(report.stable_at_zero);
    let hand = oscillator_hand_crossings(zeta, k);
    assert_eq!(report.crossings.len(), 2);
    for (c, &(omega, tau0, dir)) in report.crossings.iter().rev().zip(&hand) {
        assert!((c.omega - omega).abs() < 1e-11, "{} vs {omega}", c.omega);
        assert!((c.tau0 - tau0).abs() < 1e-10, "{} vs {tau0}", c.tau0);
        assert_eq!(c.direction.sign(), dir);
    }
    assert!(report.stability_windows.len() >= 2, "{:?}", report.stability_windows);
    assert!(report.windows_horizon.is_none());
    assert!(report.stability_windows.last().unwrap().end.is_some());
    // Spectral check at the midpoints of the windows and of the gaps between them.
    let windows = &report.stability_windows;
    for (i, w) in windows.iter().enumerate() {
        let end = w.end.unwrap();
        let mid = 0.5 * (w.start + end);
        let nodes = 40 + (4.0 * mid) as usize;
        assert!(spectral_abscissa(&sys, mid, nodes).unwrap() < 0.0, "window {i} at {mid}");
        let gap_end = windows.get(i + 1).map_or(end + 3.0, |n| n.start);
        let gap_mid = 0.5 * (end + gap_end);
        let nodes = 40 + (4.0 * gap_mid) as usize;
        assert!(spectral_abscissa(&sys, gap_mid, nodes).unwrap() > 0.0, "gap after window {i} at {gap_mid}");
    }
    // `is_stable_at` reads the same windows.
    for tau in [0.1, 1.0, 4.5, 5.0, 6.0, 20.0] {
        let spectral = spectral_abscissa(&sys, tau, 40 + (4.0 * tau) as usize).unwrap() < 0.0;
        assert_eq!(report.is_stable_at(tau), Some(spectral), "tau = {tau}");
    }
    eprintln!("oscillator zeta = {zeta}, k = {k}: windows {:?}", report.stability_windows);
}

#[test]
fn unstable_at_zero_is_reported() {
    let report = exact_delay_margin(&system(dmatrix![1.0, 0.0; 0.0, -1.0], dmatrix![0.0, 0.0; 0.0, -0.5])).unwrap();
    assert!(!report.stable_at_zero);
    assert_eq!(report.unstable_roots_at_zero, 1);
    assert_eq!(report.margin, DelayMargin::UnstableAtZero);
    assert!(report.stability_windows.is_empty());
    assert_eq!(report.max_tau(), None);
}

#[test]
fn spectral_method_puts_a_root_on_the_axis_at_the_margin() {
    let sys = system(dmatrix![-2.0, 0.0; 0.0, -0.9], dmatrix![-1.0, 0.0; -1.0, -1.0]);
    let report = exact_delay_margin(&sys).unwrap();
    let (tau, omega) = (report.max_tau().unwrap(), report.crossing_omega().unwrap());
    let roots = rightmost_roots(&sys, tau, 60).unwrap();
    let on_axis = roots.iter().any(|r| r.re.abs() < 1e-9 && (r.im.abs() - omega).abs() < 1e-9);
    assert!(on_axis, "rightmost {:?}", &roots[..4]);
    assert!(spectral_abscissa(&sys, 0.99 * tau, 60).unwrap() < 0.0);
    assert!(spectral_abscissa(&sys, 1.01 * tau, 60).unwrap() > 0.0);
    // Doubling the nodes changes nothing that matters: the discretization has converged.
    let fine = rightmost_roots(&sys, tau, 120).unwrap();
    assert!((fine[0] - roots[0]).norm() < 1e-9);
}

#[test]
fn validation_errors_name_the_input() {
    let e = DelaySystem::new(DMatrix::zeros(2, 3), DMatrix::zeros(2, 2)).unwrap_err();
    assert!(matches!(e, DelayError::NotSquare { name: "a", .. }), "{e}");
    let e = DelaySystem::new(DMatrix::zeros(2, 2), DMatrix::zeros(3, 3)).unwrap_err();
    assert!(matches!(e, DelayError::SizeMismatch { a: 2, ad: 3 }), "{e}");
    let e = DelaySystem::new(dmatrix![0.0], dmatrix![f64::NAN]).unwrap_err();
    assert!(matches!(e, DelayError::NonFinite { name: "ad", i: 0, j: 0, .. }), "{e}");
    let e = DelaySystem::new(DMatrix::zeros(0, 0), DMatrix::zeros(0, 0)).unwrap_err();
    assert!(matches!(e, DelayError::EmptySystem), "{e}");
    let e = DelaySystem::from_json_str(r#"{"a": [[1, 2], [3]], "ad": [[0, 0], [0, 0]]}"#).unwrap_err();
    assert!(matches!(e, DelayError::RaggedRows { name: "a", row: 1, .. }), "{e}");
    let e = DelaySystem::from_json_str(r#"{"a": [[1]], "ad": [[0]], "delay": 1}"#).unwrap_err();
    assert!(matches!(e, DelayError::Json(_)) && e.to_string().contains("delay"), "{e}");
    let e = DelaySystem::from_json_str(r#"{"a": [[1]]}"#).unwrap_err();
    assert!(e.to_string().contains("ad"), "{e}");
    let ok = DelaySystem::from_json_str(r#"{"a": [[-2, 0], [0, -0.9]], "ad": [[-1, 0], [-1, -1]], "note": "x"}"#).unwrap();
    assert_eq!(DelaySystem::from_json_str(&serde_json::to_string(&ok).unwrap()).unwrap(), ok);
    assert!(matches!(rightmost_roots(&ok, -1.0, 10), Err(DelayError::InvalidDelay(_))));
    assert!(matches!(rightmost_roots(&ok, 1.0, 1), Err(DelayError::TooFewNodes(1))));
}

fn random_system(n: usize) -> impl Strategy<Value = DelaySystem> {
    (proptest::collection::vec(-2.0f64..2.0, n * n), proptest::collection::vec(-2.0f64..2.0, n * n))
        .prop_map(move |(a, ad)| system(DMatrix::from_vec(n, n, a), DMatrix::from_vec(n, n, ad)))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..common::proptest_config() })]

    /// The sweep against the spectral discretization: stable at sample delays below the margin,
    /// a root on the axis at ±jω at the margin; stable at sample delays when no crossing exists;
    /// and every window checked at its midpoint.
    #[test]
    fn sweep_agrees_with_spectral_method(sys in (2usize..=3).prop_flat_map(random_system)) {
        let abscissa0 = spectral_abscissa(&sys, 0.0, 2).unwrap();
        prop_assume!(abscissa0 < -1e-3);
        let report = exact_delay_margin(&sys).unwrap();
        prop_assert!(report.stable_at_zero);
        match report.margin {
            DelayMargin::Finite { tau, omega } => {
                let nodes = 40 + (6.0 * tau * report.sweep.omega_max) as usize;
                prop_assume!(nodes <= 400);
                for f in [0.3, 0.7, 0.97] {
                    let a = spectral_abscissa(&sys, f * tau, nodes).unwrap();
                    prop_assert!(a < 0.0, "abscissa {a} at {f} * margin {tau}");
                }
                let roots = rightmost_roots(&sys, tau, nodes).unwrap();
                let hit = roots.iter().any(|r| r.re.abs() < 1e-7 && (r.im.abs() - omega).abs() < 1e-6);
                prop_assert!(hit, "no root at ±j{omega} at tau {tau}: {:?}", &roots[..2.min(roots.len())]);
            }
            DelayMargin::StableForAllDelays => {
                for tau in [0.5, 2.0, 8.0] {
                    let nodes = 40 + (6.0 * tau * report.sweep.omega_max) as usize;
                    let a = spectral_abscissa(&sys, tau, nodes).unwrap();
                    prop_assert!(a < 0.0, "abscissa {a} at tau {tau} but no crossing was found");
                }
            }
            DelayMargin::UnstableAtZero => prop_assert!(false, "stable at 0 by the spectral check"),
        }
        for w in report.stability_windows.iter().skip(1) {
            let mid = w.end.map_or(w.start + 1.0, |e| 0.5 * (w.start + e));
            let nodes = 40 + (6.0 * mid * report.sweep.omega_max) as usize;
            if nodes <= 400 {
                prop_assert!(spectral_abscissa(&sys, mid, nodes).unwrap() < 0.0);
            }
        }
    }

    /// Scalar systems against the closed form.
    #[test]
    fn scalar_margin_matches_closed_form(a in -3.0f64..3.0, b in -3.0f64..3.0) {
        prop_assume!((a + b).abs() > 1e-3 && (b.abs() - a.abs()).abs() > 1e-3);
        let report = exact_delay_margin(&system(dmatrix![a], dmatrix![b])).unwrap();
        match scalar_margin(a, b) {
            None => prop_assert_eq!(report.margin, DelayMargin::UnstableAtZero),
            Some(None) => prop_assert_eq!(report.margin, DelayMargin::StableForAllDelays),
            Some(Some((tau, omega))) => {
                prop_assert!((report.max_tau().unwrap() - tau).abs() < 1e-9 * tau.max(1.0));
                prop_assert!((report.crossing_omega().unwrap() - omega).abs() < 1e-9 * omega.max(1.0));
            }
        }
    }
}
