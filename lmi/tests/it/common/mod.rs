//! Shared helpers of the integration tests.

use lmi::{Problem, SymMatrixVar};
use nalgebra::DMatrix;

/// Spectral abscissa `max Re λ(A)`, by nalgebra's eigenvalues (the "by eigenvalues" route,
/// independent of any LMI).
pub fn spectral_abscissa(a: &DMatrix<f64>) -> f64 {
    a.complex_eigenvalues().iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max)
}

/// `AᵀP + PA ⪯ −εI`, `P ⪰ εI`.
pub fn lyapunov_problem(a: &DMatrix<f64>, eps: f64) -> (Problem, SymMatrixVar) {
    let n = a.nrows();
    let mut pb = Problem::new();
    let p = pb.symmetric("P", n);
    let lyap = p.expr().right_mul(a).unwrap().he().unwrap();
    pb.negative_definite("A'P+PA", lyap, eps).unwrap();
    pb.positive_definite("P", p.expr(), eps).unwrap();
    (pb, p)
}

/// Largest eigenvalue of a symmetric matrix (nalgebra).
pub fn lambda_max(m: &DMatrix<f64>) -> f64 {
    m.clone().symmetric_eigen().eigenvalues.max()
}
/// Smallest eigenvalue of a symmetric matrix (nalgebra).
pub fn lambda_min(m: &DMatrix<f64>) -> f64 {
    m.clone().symmetric_eigen().eigenvalues.min()
}

/// proptest's default configuration, with failing cases persisted beside the test's module as
/// `<module>.proptest-regressions` and replayed from there (proptest's own default,
/// `SourceParallel`, would use `tests/proptest-regressions/<module>.txt` here, since the modules
/// sit beside a `main.rs`).
pub fn proptest_config() -> proptest::test_runner::Config {
    proptest::test_runner::Config {
        failure_persistence: Some(Box::new(proptest::test_runner::FileFailurePersistence::WithSource("proptest-regressions"))),
        ..proptest::test_runner::Config::default()
    }
}
