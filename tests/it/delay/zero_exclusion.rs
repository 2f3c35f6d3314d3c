//! The zero-exclusion certificate ([`uuvlmi::ZeroExclusion`]) against second routes: its m×m
//! matrix Z against the Schur complement formed with a dense complex inverse (no eigenvectors),
//! its zero at the exact analysis's crossing, its Lipschitz bound against sampled singular values,
//! and its certified delays against the exact margin (never above it, within 10 % of it below).

use crate::common::{self, EnsureInformed, GraphLaw, Pinning};

use nalgebra::DMatrix;
use num_complex::Complex64;
use proptest::prelude::*;
use uuvlmi::{tracking_exact_margin, DelayError, ExclusionVerdict, Graph, ZeroExclusion, ZeroExclusionSettings};

/// `σ_min(e^{−jθ} I − Z(f))`, `f = ω²/(Kp + jKvω)`, with Z formed as
/// `−B_I^{−1/2} (L_II − fI − L_IU (L_UU − fI)^{−1} L_UI) B_I^{−1/2}` by a dense complex inverse.
fn dense_sigma(g: &Graph, kp: f64, kv: f64, omega: f64, theta: f64) -> f64 {
    let l = g.laplacian().map(|x| Complex64::new(x, 0.0));
    let b = g.informed();
    let informed: Vec<usize> = (0..g.n()).filter(|&i| b[i] > 0.0).collect();
    let uninformed: Vec<usize> = (0..g.n()).filter(|&i| b[i] == 0.0).collect();
    let f = Complex64::new(omega * omega, 0.0) / Complex64::new(kp, kv * omega);
    let sub = |r: &[usize], c: &[usize]| DMatrix::from_fn(r.len(), c.len(), |i, j| l[(r[i], c[j])]);
    let m = informed.len();
    let mut schur = sub(&informed, &informed) - DMatrix::from_diagonal_element(m, m, f);
    if !uninformed.is_empty() {
        let k = uninformed.len();
        let x_uu = sub(&uninformed, &uninformed) - DMatrix::from_diagonal_element(k, k, f);
        let inv = x_uu.try_inverse().expect("L_UU - fI is invertible for omega > 0");
        schur -= sub(&informed, &uninformed) * inv * sub(&uninformed, &informed);
    }
    let z = DMatrix::from_fn(m, m, |r, q| -schur[(r, q)] / (b[informed[r]] * b[informed[q]]).sqrt());
    let e = Complex64::new(theta.cos(), -theta.sin());
    let a = DMatrix::from_diagonal_element(m, m, e) - z;
    a.singular_values().iter().copied().fold(f64::INFINITY, f64::min)
}

fn random_graph(vehicles: std::ops::RangeInclusive<usize>, informed: f64) -> impl Strategy<Value = Graph> {
    common::connected_graph(GraphLaw {
        vehicles,
        weights: 0.5..1.5,
        extra_edge: 0.2,
        informed,
        pinning: Pinning::Uniform(0.5..1.5),
        ensure_informed: EnsureInformed::RandomAlways,
    })
}

fn path_end() -> Graph {
    Graph::path(3, &[0]).unwrap()
}

#[test]
fn z_agrees_with_the_dense_schur_complement_and_vanishes_at_the_exact_crossing() {
    let (kp, kv) = (1.5, 3.0);
    for g in [path_end(), Graph::path(3, &[0, 2]).unwrap(), Graph::path(6, &[1, 4]).unwrap(), Graph::path(4, &[0, 1, 2, 3]).unwrap()] {
        let ze = ZeroExclusion::new(&g, kp, kv).unwrap();
        for &(omega, theta) in &[(0.05, 0.0), (0.7, 1.0), (1.3, 2.5), (4.0, 6.0), (11.0, 3.3)] {
            let (ours, dense) = (ze.sigma_at(omega, theta).unwrap(), dense_sigma(&g, kp, kv, omega, theta));
            // Both are backward stable O(ε‖A‖) computations of a well-scaled m×m matrix.
            assert!((ours - dense).abs() <= 1e-10 * (1.0 + dense), "n = {}: {ours} vs {dense} at ({omega}, {theta})", g.n());
        }
        let report = tracking_exact_margin(&g, kp, kv).unwrap();
        let (tau, omega) = (report.max_tau().unwrap(), report.crossing_omega().unwrap());
        let theta = (omega * tau).rem_euclid(std::f64::consts::TAU);
        // The exact margin is bisected to ~1e-12 relative; σ is Lipschitz-1 in θ.
        assert!(ze.sigma_at(omega, theta).unwrap() < 1e-7, "no zero at the crossing ({omega}, {theta})");
    }
}

#[test]
fn the_certificate_stops_at_the_exact_margin_on_the_shipped_three_vehicle_graphs() {
    let (kp, kv) = (1.5, 3.0);
    for (name, g) in common::shipped_topologies() {
        let exact = tracking_exact_margin(&g, kp, kv).unwrap().max_tau().unwrap();
        let ze = ZeroExclusion::new(&g, kp, kv).unwrap();
        let settings = ZeroExclusionSettings::default();
        let below = ze.certify((1.0 - 1e-4) * exact, &settings).unwrap();
        assert!(below.certified, "{name}: not certified at 0.9999 x exact {exact}: {below:?}");
        let above = ze.certify(1.001 * exact, &settings).unwrap();
        assert_eq!(above.verdict, ExclusionVerdict::NotExcluded, "{name}: 1.001 x exact {exact}");
        // Where it fails it found the crossing: σ there is below the allowance scale.
        let closest = above.closest.unwrap();
        assert!(closest.sigma < 1e-6, "{name}: failed at sigma {}", closest.sigma);
        let search = ze.max_delay(exact, &settings).unwrap();
        assert_eq!(search.tau, Some((1.0 - 1e-4) * exact), "{name}");
    }
}

#[test]
fn invalid_delays_are_errors_and_the_budget_is_no_verdict() {
    let ze = ZeroExclusion::new(&path_end(), 1.5, 3.0).unwrap();
    for tau in [-1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(ze.certify(tau, &Default::default()), Err(DelayError::InvalidDelay(_))), "{tau}");
    }
    let tight = ZeroExclusionSettings { max_evaluations: 10 };
    let c = ze.certify(1.3, &tight).unwrap();
    assert_eq!(c.verdict, ExclusionVerdict::Budget);
    assert!(!c.certified);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..common::proptest_config() })]

    /// The cell bound covers the true change of Z: `|σ(ω, θ) − σ(ω_c, θ)| ≤ ‖Z(ω) − Z(ω_c)‖ ≤`
    /// the bound, at sampled ω in cells of every size, anywhere in the band.
    #[test]
    fn the_frequency_bound_covers_sampled_singular_values(
        g in random_graph(2..=12, 0.3),
        kp in 0.2f64..5.0,
        kv in 0.2f64..6.0,
        log_w in -2.0f64..1.5,
        log_width in -6.0f64..-0.5,
        t in 0.0f64..1.0,
        theta in 0.0f64..std::f64::consts::TAU,
    ) {
        let ze = ZeroExclusion::new(&g, kp, kv).unwrap();
        let w1 = 10f64.powf(log_w);
        let w2 = w1 * (1.0 + 10f64.powf(log_width));
        let wc = 0.5 * (w1 + w2);
        let bound = ze.frequency_bound(w1, w2);
        let omega = w1 + t * (w2 - w1);
        let change = (ze.sigma_at(omega, theta).unwrap() - ze.sigma_at(wc, theta).unwrap()).abs();
        prop_assert!(change <= bound * (1.0 + 1e-9) + 1e-12, "change {change} > bound {bound} on [{w1}, {w2}]");
    }

    /// Never above the exact margin, and not far below it: on random graphs of 3 to 60 vehicles
    /// with unequal informed weights, 1.01 × the exact margin is never certified and 0.9 × it is.
    #[test]
    fn certified_delays_lie_below_the_exact_margin_and_near_it(
        g in random_graph(3..=60, 0.15),
        kp in 0.3f64..4.0,
        kv in 0.5f64..5.0,
    ) {
        let Some(exact) = tracking_exact_margin(&g, kp, kv).unwrap().max_tau() else { return Ok(()) };
        let ze = ZeroExclusion::new(&g, kp, kv).unwrap();
        let settings = ZeroExclusionSettings::default();
        let above = ze.certify(1.01 * exact, &settings).unwrap();
        prop_assert!(!above.certified, "n = {}: certified 1.01 x exact {exact}", g.n());
        let below = ze.certify(0.9 * exact, &settings).unwrap();
        prop_assert!(below.certified, "n = {}: 0.9 x exact {exact} not certified: {:?}", g.n(), below.verdict);
    }
}

#[test]
fn margin_reports_the_fleet_certificate_with_its_ratio_to_the_exact_margin() {
    use uuvlmi::app::margin::{compute, Method};
    // The shipped 50-vehicle fleet (5 unequal informed weights): far beyond the LMIs' limit of 12.
    let g = Graph::from_path(common::example("graphs/fleets/fleet-50.json")).unwrap();
    let b = compute(&[Method::Exact, Method::ZeroExclusion], &g, &uuvlmi::Gains::pd(1.5, 3.0), 1).unwrap();
    let exact = b.max_tau.exact.value().unwrap();
    let ze = b.max_tau.zero_exclusion.value().expect("certified");
    let ratio = b.ratio_to_exact.zero_exclusion.value().unwrap();
    assert!((0.8..=1.0).contains(&ratio) && (ze / exact - ratio).abs() < 1e-12, "{ze} / {exact} = {ratio}");
    assert!(b.contradictions.is_empty(), "{:?}", b.contradictions);
    let details = b.details.zero_exclusion.as_ref().unwrap();
    assert_eq!(details.search.certificate.informed, 5);
    assert_eq!(details.search.certificate.vehicles, 50);
}
