//! Large Kronecker-structured LMIs: built sparse, solved, and verified by the sparse
//! Cholesky route, with the achieved margins checked against the closed form
//! `spec(S ⊗ T) = {σᵢ τⱼ}`.

use crate::common::*;
use lmi::*;
use nalgebra::DMatrix;

/// `tridiag(−1, 3, −1)` of side m: eigenvalues `3 − 2cos(kπ/(m+1))`, k = 1..m.
fn tridiag(m: usize) -> (SparseMatrix, f64, f64) {
    let mut t = Vec::new();
    for i in 0..m {
        t.push((i, i, 3.0));
        if i + 1 < m {
            t.push((i, i + 1, -1.0));
            t.push((i + 1, i, -1.0));
        }
    }
    let h = std::f64::consts::PI / (m as f64 + 1.0);
    (SparseMatrix::from_triplets(m, m, t), 3.0 - 2.0 * h.cos(), 3.0 + 2.0 * h.cos())
}

#[test]
fn kronecker_lmi_verified_sparse_matches_closed_form() {
    let m = 300;
    let (t, tmin, _tmax) = tridiag(m);
    let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -2.0, -3.0]);
    let mut pb = Problem::new();
    let p = pb.symmetric("P", 2);
    let lyap = p.expr().right_mul(&a).unwrap().he().unwrap();
    pb.negative_definite("kron(A'P+PA, T)", lyap.kron_right(&t), 1e-2).unwrap();
    pb.positive_definite("kron(P, T)", p.expr().kron_right(&t), 1e-2).unwrap();
    let mut settings = SolverSettings::default();
    settings.verify.dense_threshold = 100; // force the sparse route (sides are 600)
    let sol = pb.solve(&settings).unwrap();
    assert!(sol.certified(), "{}", sol.summary());
    println!("{}", sol.summary());
    assert!(sol.lmis.iter().all(|l| l.method == CheckMethod::SparseCholesky && l.size == 2 * m));

    let pm = sol.symmetric(&p);
    let l2 = a.transpose() * &pm + &pm * &a;
    // λ_max(L ⊗ T) = λ_max(L) τ_min for L ≺ 0, T ≻ 0; λ_min(P ⊗ T) = λ_min(P) τ_min.
    let exact = [-lambda_max(&l2) * tmin, lambda_min(&pm) * tmin];
    for (r, e) in sol.lmis.iter().zip(exact) {
        assert!(r.achieved_margin <= e + 1e-10 * e.abs().max(1.0), "{}: proved {} above exact {e}", r.name, r.achieved_margin);
        assert!(e - r.achieved_margin < 1e-7 * e.abs().max(1.0), "{}: proved {} vs exact {e}", r.name, r.achieved_margin);
    }
    // The expression of the solution, evaluated, agrees with the Kronecker product.
    let v = sol.value(&p.expr().kron_right(&t));
    assert!((v - pm.kronecker(&t.to_dense())).abs().max() < 1e-12);
}
