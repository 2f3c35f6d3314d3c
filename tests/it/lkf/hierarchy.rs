//! The Bessel–Legendre hierarchy (src/lkf/functional/) against independent routes: the exact delay margin
//! (an upper bound on any LKF certificate), the published Jensen and Wirtinger values on the
//! textbook system, an independent dense re-assembly of the LMI at the certificate with
//! nalgebra eigenvalues, and the hierarchy's nesting (certified delay non-decreasing in N).

use std::f64::consts::PI;

use crate::common::{lambda_max, lambda_min};
use crate::lkf_common::rebuild;
use uuvlmi::{exact_delay_margin, BesselLegendre, DelaySystem, LkfError, LkfSettings, LkfSystem, UpperBracket};

fn textbook() -> DelaySystem {
    DelaySystem::from_rows(&[vec![-2.0, 0.0], vec![0.0, -0.9]], &[vec![-1.0, 0.0], vec![-1.0, -1.0]]).unwrap()
}

fn scalar() -> DelaySystem {
    DelaySystem::from_rows(&[vec![0.0]], &[vec![-1.0]]).unwrap()
}

fn exact(system: &DelaySystem) -> f64 {
    exact_delay_margin(system).unwrap().max_tau().expect("finite exact margin")
}

/// Orders 0..=3 bisected independently (no seeding), each from 0 up to the exact margin.
fn independent_orders(system: &DelaySystem) -> (f64, Vec<f64>) {
    let e = exact(system);
    let settings = LkfSettings::default();
    let hs = (0..=3)
        .map(|order| {
            let m = BesselLegendre::new(&LkfSystem::full(system), order, &settings)
                .and_then(|bl| bl.max_delay_in(UpperBracket::Exact(e), None))
                .unwrap();
            // The reported value was itself tested and passed.
            let h = m.certified.expect("some delay certified");
            assert!(m.tested.contains(&(h, true)), "order {order}: {h} not among the passed tests");
            if let Some(f) = m.failed_above {
                assert!(f > h && f - h <= settings.rel_tol * e * 1.0001, "order {order}: bracket [{h}, {f}]");
            }
            h
        })
        .collect();
    (e, hs)
}

#[test]
fn textbook_below_exact_non_decreasing_and_close() {
    let (e, hs) = independent_orders(&textbook());
    // The exact margin from src/delay agrees with the textbook value.
    assert!((e - 6.17258).abs() < 1e-5, "{e}");
    // Values computed by this code (4.47158, 6.05895, 6.16881, 6.17221 when recorded), less the
    // bisection resolution 1e-4 * exact, as lower bounds; the exact margin is the upper bound.
    let recorded = [4.4709, 6.0583, 6.1682, 6.1716];
    for (order, (&h, &low)) in hs.iter().zip(&recorded).enumerate() {
        assert!(h <= e, "order {order}: certified {h} above the exact margin {e}");
        assert!(h >= low, "order {order}: certified {h} below the recorded {low}");
    }
    // Nesting of the hierarchy: non-decreasing in N, up to the bisection tolerance.
    for w in hs.windows(2) {
        assert!(w[1] >= w[0] - 1e-4 * e, "{hs:?}");
    }
    assert!(hs[3] / e >= 0.995, "ratio at N = 3: {}", hs[3] / e);
    // Published values (Seuret & Gouaisbaut, Automatica 2013 / SCL 2015): Jensen 4.472,
    // Wirtinger 6.059 (printed to 3 decimals).
    assert!((hs[0] - 4.472).abs() < 1.5e-3, "Jensen {}", hs[0]);
    assert!((hs[1] - 6.059).abs() < 1.5e-3, "Wirtinger {}", hs[1]);
}

#[test]
fn scalar_below_pi_over_2() {
    let (e, hs) = independent_orders(&scalar());
    assert!((e - PI / 2.0).abs() < 1e-9, "{e}");
    for w in hs.windows(2) {
        assert!(w[1] >= w[0] - 1e-4 * e, "{hs:?}");
    }
    assert!(hs.iter().all(|&h| h <= e), "{hs:?}");
    assert!(hs[3] / e >= 0.995, "{hs:?}");
}

#[test]
fn seeded_hierarchy_matches_independent_bisections() {
    let system = textbook();
    let (e, independent) = independent_orders(&system);
    let seeded = BesselLegendre::new(&LkfSystem::full(&system), 3, &LkfSettings::default())
        .and_then(|bl| bl.hierarchy())
        .map(|(_, levels)| levels)
        .unwrap();
    for (m, &h) in seeded.iter().zip(&independent) {
        let c = m.certified.unwrap();
        assert!(c <= e && (c - h).abs() <= 2e-4 * e, "order {}: seeded {c}, independent {h}", m.order);
        assert_eq!(m.upper, Some(UpperBracket::Exact(e)));
    }
    for w in seeded.windows(2) {
        assert!(w[1].certified.unwrap() >= w[0].certified.unwrap());
    }
}

#[test]
fn certificate_rechecked_by_independent_assembly() {
    let system = textbook();
    for (order, h) in [(0, 4.4), (1, 6.0), (2, 6.16), (3, 6.17)] {
        let check = BesselLegendre::new(&LkfSystem::full(&system), order, &LkfSettings::default()).and_then(|bl| bl.check(h)).unwrap();
        assert!(check.certified, "order {order}, h = {h}: {}", check.solution.summary());
        let p = check.solution.symmetric(&check.vars.p);
        let s = check.solution.symmetric(&check.vars.s);
        let r = check.solution.symmetric(&check.vars.r);
        let (phi, pos) = rebuild(&system.a, &system.ad, &nalgebra::DMatrix::identity(2, 2), order, h, &p, &s, &r);
        let scale = phi.abs().max().max(pos.abs().max()).max(1.0);
        let eps = check.margin;
        let tol = 1e-6 * scale;
        assert!(lambda_max(&phi) <= -eps + tol, "order {order}: lambda_max(Phi) = {}", lambda_max(&phi));
        assert!(lambda_min(&pos) >= eps - tol, "order {order}: lambda_min(V>0) = {}", lambda_min(&pos));
        assert!(lambda_min(&s) >= eps - tol && lambda_min(&r) >= eps - tol);
        assert!(check.worst_margin >= eps * (1.0 - 1e-6), "{}", check.worst_margin);
    }
}

#[test]
fn above_the_exact_margin_is_never_certified() {
    let system = textbook();
    let e = exact(&system);
    for order in 0..=3 {
        let check =
            BesselLegendre::new(&LkfSystem::full(&system), order, &LkfSettings::default()).and_then(|bl| bl.check(1.01 * e)).unwrap();
        assert!(!check.certified, "order {order} certified above the exact margin");
    }
}

#[test]
fn unstable_at_zero_is_not_certified_with_a_message() {
    let system = DelaySystem::from_rows(&[vec![1.0]], &[vec![0.5]]).unwrap();
    let m = BesselLegendre::new(&LkfSystem::full(&system), 2, &LkfSettings::default()).and_then(|bl| bl.max_delay()).unwrap();
    assert_eq!(m.certified, None);
    assert_eq!(m.upper, None);
    assert!(m.note.as_deref().unwrap().contains("not asymptotically stable at h = 0"), "{:?}", m.note);
    // And the LMI itself fails at a positive delay.
    let check = BesselLegendre::new(&LkfSystem::full(&system), 1, &LkfSettings::default()).and_then(|bl| bl.check(0.1)).unwrap();
    assert!(!check.certified, "{}", check.solution.summary());
}

#[test]
fn invalid_inputs_are_typed_errors() {
    let system = scalar();
    let s = LkfSettings::default();
    assert!(matches!(BesselLegendre::new(&LkfSystem::full(&system), 1, &s).and_then(|bl| bl.check(0.0)), Err(LkfError::InvalidDelay(_))));
    assert!(matches!(
        BesselLegendre::new(&LkfSystem::full(&system), 1, &s).and_then(|bl| bl.check(f64::NAN)),
        Err(LkfError::InvalidDelay(_))
    ));
    let bad = LkfSettings { margin: 0.0, ..LkfSettings::default() };
    assert!(matches!(
        BesselLegendre::new(&LkfSystem::full(&system), 1, &bad).and_then(|bl| bl.check(1.0)),
        Err(LkfError::InvalidMargin(_))
    ));
    let bad = LkfSettings { rel_tol: 0.0, ..LkfSettings::default() };
    assert!(matches!(
        BesselLegendre::new(&LkfSystem::full(&system), 1, &bad).and_then(|bl| bl.max_delay()),
        Err(LkfError::InvalidTolerance(_))
    ));
}

/// `max_certified_delay_above` (narrowing from the top, floor test first) against the plain
/// bisection from 0: the same value to the tolerance with a floor of 0 or below it, a fresh solve
/// certifies it, and a floor above the certified delay is refused in one solve.
#[test]
fn above_a_floor_agrees_with_the_bisection_and_refuses_floors_above_it() {
    let system = textbook();
    let e = exact(&system);
    let settings = LkfSettings::default();
    let lkf = LkfSystem::full(&system);
    for order in 0..=2 {
        let plain = BesselLegendre::new(&lkf, order, &settings)
            .and_then(|bl| bl.max_delay_in(UpperBracket::Exact(e), None))
            .unwrap()
            .certified
            .unwrap();
        for floor in [0.0, 0.5 * plain] {
            let m = BesselLegendre::new(&lkf, order, &settings).and_then(|bl| bl.max_delay_above(UpperBracket::Exact(e), floor)).unwrap();
            let h = m.certified.expect("certified above the floor");
            assert!(h >= floor && h <= e, "order {order}: {h} outside [{floor}, {e}]");
            assert!((h - plain).abs() <= 2.0 * settings.rel_tol * e, "order {order}, floor {floor}: {h} vs bisection {plain}");
            assert!(m.tested.contains(&(h, true)));
            if let Some(f) = m.failed_above {
                assert!(f > h && f - h <= settings.rel_tol * e * 1.0001, "order {order}: bracket [{h}, {f}]");
            }
            assert!(BesselLegendre::new(&lkf, order, &settings).and_then(|bl| bl.check(h)).unwrap().certified);
        }
        let floor = plain + 3.0 * settings.rel_tol * e;
        let m = BesselLegendre::new(&lkf, order, &settings).and_then(|bl| bl.max_delay_above(UpperBracket::Exact(e), floor)).unwrap();
        assert_eq!(m.certified, None, "order {order}: certified above {floor}");
        assert_eq!(m.tested, vec![(floor, false)]);
        assert_eq!(m.failed_above, Some(floor));
        // A floor at or above the bracket: nothing solved.
        let m = BesselLegendre::new(&lkf, order, &settings).and_then(|bl| bl.max_delay_above(UpperBracket::Exact(e), e)).unwrap();
        assert!(m.certified.is_none() && m.tested.is_empty() && m.note.is_some());
    }
}
