//! The consensus tracking loop's matrices, built in one place for every analysis (Theorem 1's
//! error matrix (12), Theorem 2's `A_H`, the nominal delay loop (31)/(33) of the exact margin and
//! the LKF). State `[E_p; E_v]`, `kron(small 2×2, n×n)` ordering, `M = [[0, 1], [0, 0]]`,
//! `N K = [[0, 0], [Kp, Kv]]` (docs/derivations.md#states-and-kronecker-ordering).

use nalgebra::DMatrix;

/// `M = [[0, 1], [0, 0]]`: the double integrator.
pub(super) fn double_integrator() -> DMatrix<f64> {
    DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0])
}

/// `N K = [[0, 0], [Kp, Kv]]`: the PD feedback into the acceleration.
pub(super) fn pd_feedback(kp: f64, kv: f64) -> DMatrix<f64> {
    DMatrix::from_row_slice(2, 2, &[0.0, 0.0, kp, kv])
}

/// `(N K) ⊗ G` (2n×2n) for an n×n graph matrix `G` (L, B or H).
pub(crate) fn feedback(kp: f64, kv: f64, g: &DMatrix<f64>) -> DMatrix<f64> {
    pd_feedback(kp, kv).kronecker(g)
}

/// `M ⊗ I_n − (N K) ⊗ G` (2n×2n): the loop closed through `G`.
pub(crate) fn closed_loop(kp: f64, kv: f64, g: &DMatrix<f64>) -> DMatrix<f64> {
    let n = g.nrows();
    double_integrator().kronecker(&DMatrix::identity(n, n)) - feedback(kp, kv, g)
}
