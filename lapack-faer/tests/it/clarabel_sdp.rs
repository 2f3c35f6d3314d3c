//! Solves semidefinite programs through clarabel, whose PSD cone calls this crate's
//! BLAS/LAPACK symbols (blocks larger than 3 × 3 go to `dsyevr`, `dpotrf`, `dgesdd`,
//! `dgemm`, `dsyrk`, `dsyr2k`; clarabel uses closed forms for 1 × 1 to 3 × 3 blocks).
//!
//! The problems are "minimize tr X subject to tr(M X) = 1, X ⪰ 0", whose optimum is
//! 1/λ_max(M) when λ_max(M) > 0 (the minimizer is v vᵀ/λ_max for the top eigenvector v).
//! The n = 3 instance is clarabel's documented SDP example (clarabel 0.11.1,
//! `examples/rust/example_sdp.rs`, also in the Clarabel user guide): its data
//! `c = [1,0,1,0,0,1]`, `A[6] = [1,4,3,8,10,6]` is exactly tr X and tr(M X) for
//! M = [[1,2,4],[2,3,5],[4,5,6]]. Larger instances use M = Q diag(λ) Qᵀ with a Householder
//! reflection Q, so λ_max is known by construction, not computed by the code under test.
#![allow(non_snake_case)]

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use lapack_faer as _;

/// Clarabel's PSD triangle vectorization: upper triangle, column by column.
fn triu_pairs(n: usize) -> Vec<(usize, usize)> {
    (0..n).flat_map(|j| (0..=j).map(move |i| (i, j))).collect()
}

/// Builds and solves "min tr X s.t. tr(M X) = 1, X ⪰ 0" with x = the upper-triangle entries
/// of X, s = svec(X) = b - A x in the PSD cone and one equality row.
fn solve_min_trace(m: &[Vec<f64>]) -> (SolverStatus, f64, Vec<f64>) {
    let n = m.len();
    let pairs = triu_pairs(n);
    let nvec = pairs.len();
    let sqrt2 = 2f64.sqrt();
    let c: Vec<f64> = pairs.iter().map(|&(i, j)| if i == j { 1.0 } else { 0.0 }).collect();
    // Rows 0..nvec: -svec scaling (s = svec(X)); row nvec: tr(M X) = Σ_ii M_ii X_ii + 2 Σ_i<j M_ij X_ij.
    let mut dense = vec![vec![0.0; nvec]; nvec + 1];
    for (k, &(i, j)) in pairs.iter().enumerate() {
        dense[k][k] = if i == j { -1.0 } else { -sqrt2 };
        dense[nvec][k] = if i == j { m[i][i] } else { 2.0 * m[i][j] };
    }
    let A = CscMatrix::from(&dense);
    let P = CscMatrix::zeros((nvec, nvec));
    let mut b = vec![0.0; nvec];
    b.push(1.0);
    let cones = vec![SupportedConeT::PSDTriangleConeT(n), SupportedConeT::ZeroConeT(1)];
    let settings = DefaultSettings { verbose: false, ..DefaultSettings::default() };
    let mut solver = DefaultSolver::<f64>::new(&P, &c, &A, &b, &cones, settings).unwrap();
    solver.solve();
    (solver.solution.status, solver.solution.obj_val, solver.solution.x.clone())
}

/// Largest eigenvalue by power iteration on M + shift I (shift makes it positive
/// definite), an independent route that does not touch the provider.
fn lambda_max_power(m: &[Vec<f64>]) -> f64 {
    let n = m.len();
    let shift: f64 = m.iter().map(|r| r.iter().map(|x| x.abs()).sum::<f64>()).fold(0.0, f64::max);
    let mut v = vec![1.0; n];
    let mut lambda = 0.0;
    for _ in 0..20000 {
        let w: Vec<f64> = (0..n).map(|i| (0..n).map(|j| m[i][j] * v[j]).sum::<f64>() + shift * v[i]).collect();
        let norm = w.iter().map(|x| x * x).sum::<f64>().sqrt();
        let next = norm - shift;
        v = w.iter().map(|x| x / norm).collect();
        if (next - lambda).abs() < 1e-15 * next.abs() {
            return next;
        }
        lambda = next;
    }
    lambda
}

/// M = Q diag(λ) Qᵀ with Q = I - 2 u uᵀ/‖u‖², a symmetric orthogonal reflection.
fn with_spectrum(lambda: &[f64]) -> Vec<Vec<f64>> {
    let n = lambda.len();
    let u: Vec<f64> = (0..n).map(|i| 1.0 + 0.37 * i as f64 - 0.05 * (i * i) as f64).collect();
    let uu: f64 = u.iter().map(|x| x * x).sum();
    let q = |i: usize, j: usize| (if i == j { 1.0 } else { 0.0 }) - 2.0 * u[i] * u[j] / uu;
    (0..n).map(|i| (0..n).map(|j| (0..n).map(|k| q(i, k) * lambda[k] * q(j, k)).sum()).collect()).collect()
}

/// Solver tolerance: clarabel's default `tol_gap_abs = tol_gap_rel = 1e-8` and
/// `tol_feas = 1e-8` bound the duality gap and residuals; 1e-6 relative leaves margin for
/// the conditioning of these small problems.
const TOL: f64 = 1e-6;

fn check(m: &[Vec<f64>], lambda_max: f64) {
    let (status, obj, x) = solve_min_trace(m);
    assert_eq!(status, SolverStatus::Solved, "n = {}", m.len());
    let want = 1.0 / lambda_max;
    assert!((obj - want).abs() <= TOL * want, "n = {}: objective {obj}, want 1/λmax = {want}", m.len());
    // The returned X is feasible: tr(M X) = 1.
    let n = m.len();
    let pairs = triu_pairs(n);
    let tr_mx: f64 = pairs.iter().zip(&x).map(|(&(i, j), xv)| if i == j { m[i][i] * xv } else { 2.0 * m[i][j] * xv }).sum();
    assert!((tr_mx - 1.0).abs() <= TOL, "tr(MX) = {tr_mx}");
}

#[test]
fn clarabel_documented_sdp_example_3x3() {
    let m = vec![vec![1.0, 2.0, 4.0], vec![2.0, 3.0, 5.0], vec![4.0, 5.0, 6.0]];
    check(&m, lambda_max_power(&m));
}

#[test]
fn min_trace_sdp_through_blas_sizes_4_to_12() {
    for n in [4usize, 5, 8, 12] {
        let lambda: Vec<f64> = (0..n).map(|k| -1.0 + 0.5 * k as f64 + 0.1 * (k % 3) as f64).collect();
        let lambda_max = lambda.iter().cloned().fold(f64::MIN, f64::max);
        let m = with_spectrum(&lambda);
        // Cross-check the construction against the independent power iteration.
        assert!((lambda_max_power(&m) - lambda_max).abs() < 1e-9);
        check(&m, lambda_max);
    }
}

#[test]
fn clarabel_basic_sdp_reference_solution() {
    // clarabel 0.11.1 tests/basic_sdp.rs `test_sdp_feasible`, with its reference solution
    // (a 3 × 3 block: exercises the closed-form path and the rest of the solver).
    let P = CscMatrix::identity(6);
    let A = CscMatrix::identity(6);
    let c = vec![0.0; 6];
    let b = vec![-3., 1., 4., 1., 2., 5.];
    let cones = vec![SupportedConeT::PSDTriangleConeT(3)];
    let settings = DefaultSettings { verbose: false, ..DefaultSettings::default() };
    let mut solver = DefaultSolver::<f64>::new(&P, &c, &A, &b, &cones, settings).unwrap();
    solver.solve();
    let refsol =
        [-3.0729833267361095, 0.3696004167288786, -0.022226685581313674, 0.31441213129613066, -0.026739700851545107, -0.016084530571308823];
    assert_eq!(solver.solution.status, SolverStatus::Solved);
    let dist: f64 = solver.solution.x.iter().zip(refsol).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
    assert!(dist <= 1e-6, "distance to reference {dist}");
    assert!((solver.info.cost_primal - 4.840076866013861).abs() <= 1e-6);
}

#[test]
fn sdp_infeasible_detected_with_4x4_block() {
    // X ⪰ 0 and -X ⪰ 0 with tr X = 1 is infeasible; clarabel must say so (its infeasibility
    // path also runs through the dense PSD routines for a 4 × 4 block).
    let n = 4;
    let pairs = triu_pairs(n);
    let nvec = pairs.len();
    let sqrt2 = 2f64.sqrt();
    let mut dense = vec![vec![0.0; nvec]; 2 * nvec + 1];
    for (k, &(i, j)) in pairs.iter().enumerate() {
        let s = if i == j { 1.0 } else { sqrt2 };
        dense[k][k] = -s;
        dense[nvec + k][k] = s;
        dense[2 * nvec][k] = if i == j { 1.0 } else { 0.0 };
    }
    let A = CscMatrix::from(&dense);
    let P = CscMatrix::zeros((nvec, nvec));
    let mut b = vec![0.0; 2 * nvec];
    b.push(1.0);
    let c = vec![0.0; nvec];
    let cones = vec![SupportedConeT::PSDTriangleConeT(n), SupportedConeT::PSDTriangleConeT(n), SupportedConeT::ZeroConeT(1)];
    let settings = DefaultSettings { verbose: false, ..DefaultSettings::default() };
    let mut solver = DefaultSolver::<f64>::new(&P, &c, &A, &b, &cones, settings).unwrap();
    solver.solve();
    assert_eq!(solver.solution.status, SolverStatus::PrimalInfeasible);
}
