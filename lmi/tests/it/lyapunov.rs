//! The Lyapunov LMI `AᵀP + PA ⪯ −εI, P ⪰ εI` is certified exactly when `A` is Hurwitz,
//! and an unstable `A` yields a checked infeasibility certificate.

use crate::common::*;
use lmi::*;
use nalgebra::DMatrix;
use proptest::prelude::*;

/// The LMI pair is homogeneous in `P`, so the margin only fixes a scale: with `ε = 1` the
/// infeasibility certificate's value `−ε(tr Z₁ + tr Z₂)` is well scaled, whereas with
/// `ε = 1e-6` Clarabel's relative infeasibility test sees a near-zero `b` and can stop with
/// `InsufficientProgress` on unstable `A` (observed). Certification is tested with a tiny
/// margin separately.
const EPS: f64 = 1.0;

/// Independent re-check of a certificate with nalgebra (not the crate's verifier).
fn assert_certificate(a: &DMatrix<f64>, pm: &DMatrix<f64>) {
    assert_certificate_with(a, pm, EPS)
}

fn assert_certificate_with(a: &DMatrix<f64>, pm: &DMatrix<f64>, eps: f64) {
    let lyap = a.transpose() * pm + pm * a;
    let scale = pm.abs().max().max(1.0);
    assert!(lambda_max(&lyap) <= -eps + 1e-7 * scale * a.abs().max().max(1.0), "lambda_max(A'P+PA) = {}", lambda_max(&lyap));
    assert!(lambda_min(pm) >= eps - 1e-7 * scale, "lambda_min(P) = {}", lambda_min(pm));
}

/// Checks the dual certificate in closed form: for the Lyapunov pair, Farkas' conditions
/// read `Z₁ ⪰ 0`, `Z₂ ⪰ 0`, `Z₂ = A Z₁ + Z₁ Aᵀ` (the coefficient of every `P` vanishes),
/// and `−ε(tr Z₁ + tr Z₂) < 0`.
fn assert_dual_certificate(a: &DMatrix<f64>, sol: &Solution) {
    let cert = sol.infeasibility.as_ref().expect("infeasibility certificate");
    assert!(cert.verified, "{}", sol.summary());
    let (z1, z2) = (sol.lmi_dual(0).expect("solver duals"), sol.lmi_dual(1).expect("solver duals"));
    let scale = z1.abs().max().max(z2.abs().max());
    assert!(scale > 0.0);
    assert!(lambda_min(&z1) >= -1e-7 * scale, "Z1 not PSD: {}", lambda_min(&z1));
    assert!(lambda_min(&z2) >= -1e-7 * scale, "Z2 not PSD: {}", lambda_min(&z2));
    let farkas = &z2 - (a * &z1 + &z1 * a.transpose());
    assert!(farkas.abs().max() <= 1e-6 * scale * a.abs().max().max(1.0), "Farkas residual {}", farkas.abs().max());
    assert!(z1.trace() + z2.trace() > 0.0);
    assert!(cert.dual_value < 0.0);
}

/// `A₀ − (α(A₀) − target) I`: spectral abscissa exactly `target` (shifting moves every
/// eigenvalue by the same real amount).
fn with_abscissa(a0: DMatrix<f64>, target: f64) -> DMatrix<f64> {
    let n = a0.nrows();
    let shift = spectral_abscissa(&a0) - target;
    a0 - DMatrix::<f64>::identity(n, n) * shift
}

fn matrix_strategy() -> impl Strategy<Value = (DMatrix<f64>, f64)> {
    (2usize..=6).prop_flat_map(|n| {
        (prop::collection::vec(-2.0f64..2.0, n * n).prop_map(move |v| DMatrix::from_vec(n, n, v)), prop_oneof![-1.5f64..-0.1, 0.1f64..1.5])
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..proptest_config() })]

    #[test]
    fn certified_exactly_when_hurwitz((a0, target) in matrix_strategy()) {
        let a = with_abscissa(a0, target);
        let alpha = spectral_abscissa(&a);
        prop_assume!(alpha.abs() > 0.1 - 1e-9);
        let hurwitz = alpha < 0.0;
        let (pb, p) = lyapunov_problem(&a, EPS);
        let sol = pb.solve(&SolverSettings::default()).unwrap();
        prop_assert_eq!(sol.certified(), hurwitz, "alpha = {}, A = {}, {}", alpha, a, sol.summary());
        if hurwitz {
            assert_certificate(&a, &sol.symmetric(&p));
        } else {
            prop_assert_eq!(sol.verdict, Verdict::Infeasible, "{}", sol.summary());
            assert_dual_certificate(&a, &sol);
        }
    }
}

#[test]
fn stable_matrix_certified_with_tiny_margin() {
    let a = DMatrix::from_row_slice(3, 3, &[-0.2, 5.0, 0.0, -5.0, -0.2, 1.0, 0.0, 0.0, -0.15]);
    let (pb, p) = lyapunov_problem(&a, 1e-6);
    let sol = pb.solve(&SolverSettings::default()).unwrap();
    assert!(sol.certified(), "{}", sol.summary());
    assert_certificate_with(&a, &sol.symmetric(&p), 1e-6);
}

#[test]
fn unstable_matrix_reports_infeasible_with_checked_dual() {
    // Eigenvalues 0.5 and −2.
    let a = DMatrix::from_row_slice(2, 2, &[0.5, 1.0, 0.0, -2.0]);
    let (pb, _) = lyapunov_problem(&a, EPS);
    let sol = pb.solve(&SolverSettings::default()).unwrap();
    assert_eq!(sol.status, Status::PrimalInfeasible);
    assert_eq!(sol.verdict, Verdict::Infeasible);
    assert!(!sol.certified());
    assert!(sol.lmis.is_empty() && sol.objective.is_none());
    assert_dual_certificate(&a, &sol);
}

#[test]
fn dense_and_sparse_verification_routes_agree() {
    let a = with_abscissa(DMatrix::from_fn(8, 8, |i, j| ((i * 7 + j * 3) % 5) as f64 * 0.3 - 0.6 + if i == j { -1.0 } else { 0.0 }), -0.4);
    let (pb, _) = lyapunov_problem(&a, EPS);
    let dense = pb.solve(&SolverSettings::default()).unwrap();
    let mut s = SolverSettings::default();
    s.verify.dense_threshold = 0;
    let sparse = pb.solve(&s).unwrap();
    assert!(dense.certified() && sparse.certified(), "{}\n{}", dense.summary(), sparse.summary());
    for (d, sp) in dense.lmis.iter().zip(&sparse.lmis) {
        assert_eq!(d.method, CheckMethod::DenseEigenvalues);
        assert_eq!(sp.method, CheckMethod::SparseCholesky);
        // The Cholesky route proves a lower bound within its bisection resolution and
        // roundoff bound of the eigenvalue route.
        let scale = d.achieved_margin.abs().max(1.0);
        assert!(sp.achieved_margin <= d.achieved_margin + 1e-9 * scale, "{} > {}", sp.achieved_margin, d.achieved_margin);
        assert!(d.achieved_margin - sp.achieved_margin < 1e-7 * scale, "{} vs {}", sp.achieved_margin, d.achieved_margin);
    }
}

#[test]
fn iteration_limit_is_its_own_status() {
    let a = DMatrix::from_row_slice(3, 3, &[-1.0, 2.0, 0.0, 0.0, -2.0, 1.0, 0.5, 0.0, -3.0]);
    let (mut pb, p) = lyapunov_problem(&a, EPS);
    pb.minimize(p.expr().trace().unwrap()).unwrap();
    let s = SolverSettings { max_iter: 2, ..Default::default() };
    let sol = pb.solve(&s).unwrap();
    assert_eq!(sol.status, Status::MaxIterations);
    // Whatever the point, the verdict follows the check, never the status alone.
    let all_pass = sol.lmis.iter().all(|l| l.passed);
    assert_eq!(sol.verdict, if all_pass { Verdict::Certified } else { Verdict::Stopped });
}

#[test]
fn rejected_point_is_not_certified() {
    // A stable A, but verify with an absurd margin tolerance of zero and a requested margin
    // the solver can only meet to tolerance: minimize tr P pushes λ_min(P) onto ε.
    let a = DMatrix::from_row_slice(2, 2, &[-1.0, 0.0, 0.0, -1.0]);
    let (mut pb, p) = lyapunov_problem(&a, 1.0);
    pb.minimize(p.expr().trace().unwrap()).unwrap();
    let mut s = SolverSettings::default();
    s.verify.margin_tolerance = -1e-3; // demand more than was asked: must fail the check
    let sol = pb.solve(&s).unwrap();
    assert_eq!(sol.status, Status::Solved);
    assert_eq!(sol.verdict, Verdict::Rejected);
    assert!(!sol.certified());
}

/// Every solve counts in `solves_started` (what a long search's progress display reads): the
/// count grows by at least the solves of this test (other tests run beside it, so by at least,
/// not exactly).
#[test]
fn solves_are_counted_for_progress_displays() {
    let a = DMatrix::from_row_slice(2, 2, &[-1.0, 0.5, 0.0, -2.0]);
    let (pb, _) = lyapunov_problem(&a, EPS);
    let before = solves_started();
    for _ in 0..3 {
        assert!(pb.solve(&SolverSettings::default()).unwrap().certified());
    }
    assert!(solves_started() >= before + 3);
}
