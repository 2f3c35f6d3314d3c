//! `theorem2::check`: the paper's Example 2 gains on every shipped 3-vehicle topology, the
//! printed conditions rebuilt by a second, dense route (nalgebra Kronecker products written
//! out from the paper's formulas), and the failure paths.

use crate::common;

use nalgebra::DMatrix;
use uuvlmi::{
    theorem2::{self, EigRoute, Theorem2Data, Theorem2Error},
    Gains, Graph, Render,
};

fn graphs() -> Vec<(String, Graph)> {
    let out = common::shipped_topologies();
    assert_eq!(out.len(), 8, "every connected 3-vehicle topology is shipped");
    out
}

fn example2() -> Gains {
    Gains::from_path(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/gains/paper-example2.json")).unwrap()
}

fn dense_max_eig(m: &DMatrix<f64>) -> f64 {
    let sym = (m + m.transpose()) * 0.5;
    sym.symmetric_eigen().eigenvalues.max()
}

/// C1 written out densely from the paper's formula with nalgebra, independent of the sparse
/// code in the crate.
fn c1_dense(g: &Graph, kp: f64, kv: f64, p: &DMatrix<f64>, q: &DMatrix<f64>, r: f64, tau: f64) -> DMatrix<f64> {
    let n = g.n();
    let (l, b, h) = (g.laplacian(), g.pinning(), g.h());
    let i = DMatrix::<f64>::identity(n, n);
    let m = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
    let nn = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
    let k = DMatrix::from_row_slice(1, 2, &[kp, kv]);
    let nk = &nn * &k;
    let a = m.kronecker(&i) - nk.kronecker(&h);
    let ph = p.kronecker(&h);
    let t = &ph * &a + a.transpose() * &ph;
    let s = (m.transpose() * &m).kronecker(&i) + (k.transpose() * &k).kronecker(&(&l * &l)) + DMatrix::identity(2 * n, 2 * n);
    let xx = (p * &nn * &k * k.transpose() * nn.transpose() * p).kronecker(&(&h * &b * b.transpose() * &h));
    t + q + s * (tau * r) + xx * (tau / r)
}

fn c2m_dense(g: &Graph, kp: f64, kv: f64) -> DMatrix<f64> {
    let (l, b) = (g.laplacian(), g.pinning());
    let k = DMatrix::from_row_slice(1, 2, &[kp, kv]);
    let ktk = k.transpose() * &k;
    ktk.kronecker(&(&b * &b)) + (&ktk * &ktk).kronecker(&(&b * &l * &l * &b))
}

#[test]
fn example2_gains_on_every_topology_rebuilt_densely() {
    let gains = example2();
    let tau = 0.1;
    let phi_sq = gains.phi_sq_max_or_default();
    for (name, g) in graphs() {
        let rep = theorem2::check(&g, &gains, tau).unwrap();
        let names: Vec<&str> = rep.conditions.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["P' > 0", "Q > 0", "C1", "C2", "C3"], "{name}");
        assert_eq!(rep.certified, rep.conditions.iter().all(|c| c.satisfied), "{name}: {}", rep.human());
        // Second route: rebuild C1, C2, C3 densely from the certificate.
        let p = rep.certificate.matrix("P'").unwrap().clone();
        let q = rep.certificate.matrix("Q").unwrap().clone();
        let r = rep.certificate.scalar("r").unwrap();
        assert_eq!(r, 0.1);
        let delta = rep.certificate.scalar("delta").unwrap();
        let q_expected = c2m_dense(&g, 1.5, 3.0) * (tau * r) + DMatrix::identity(6, 6) * delta;
        assert!((&q - &q_expected).abs().max() < 1e-12, "{name}: Q is tau r C2m + delta I");
        let c1 = dense_max_eig(&c1_dense(&g, 1.5, 3.0, &p, &q, r, tau));
        let c1_rep = rep.conditions[2].max_eig;
        // The checker adds a roundoff allowance of order n u |M|_F (~1e-14 here).
        assert!((c1 - c1_rep).abs() < 1e-9 * (1.0 + c1.abs()), "{name}: C1 dense {c1} vs reported {c1_rep}");
        let c2 = dense_max_eig(&(c2m_dense(&g, 1.5, 3.0) * (tau * r) - &q));
        assert!((c2 - rep.conditions[3].max_eig).abs() < 1e-9, "{name}: C2");
        // C3's largest eigenvalue in closed form: −ρ1 + τ(r + ‖P'N‖²) sup‖φ‖².
        let pn2 = p[(0, 1)].powi(2) + p[(1, 1)].powi(2);
        let c3 = -6.0 + tau * (r + pn2) * phi_sq;
        assert!((c3 - rep.conditions[4].max_eig).abs() < 1e-9 * (1.0 + c3.abs()), "{name}: C3 {c3} vs {}", rep.conditions[4].max_eig);
        eprintln!("{name:>16}: certified {} margin {:?} C1 {c1:.4e}", rep.certified, rep.certificate.scalar("common_margin"));
    }
}

#[test]
fn searched_r_and_rho1_certify_a_small_delay_and_c3_needs_are_met() {
    let gains = Gains::pd(1.5, 3.0);
    let g = Graph::path(3, &[0, 1, 2]).unwrap();
    let rep = theorem2::check(&g, &gains, 0.01).unwrap();
    assert!(rep.certified, "{}", rep.human());
    let rho1 = rep.certificate.scalar("rho1").unwrap();
    let need = rep.certificate.scalar("rho1_needed").unwrap();
    assert!(rho1 > need, "searched rho1 {rho1} must exceed what C3 needs, {need}");
}

#[test]
fn a_large_delay_is_not_certified_and_the_numbers_say_why() {
    // τ = 5 s is far beyond the exact delay margin of this loop (at most arctan(Kv ω/Kp)/ω
    // ≈ 0.46 s by the hand check of docs/derivations.md#hand-check-the-consensus-mode), so no certificate can exist.
    let g = Graph::path(3, &[0, 1, 2]).unwrap();
    let rep = theorem2::check(&g, &Gains::pd(1.5, 3.0), 5.0).unwrap();
    assert!(!rep.certified);
    assert!(rep.conditions.iter().any(|c| !c.satisfied && c.max_eig >= 0.0), "{}", rep.human());
}

#[test]
fn bad_tau_and_bad_gains_are_errors() {
    let g = Graph::path(3, &[0]).unwrap();
    for tau in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(theorem2::check(&g, &Gains::pd(1.0, 1.0), tau), Err(Theorem2Error::BadTau(_))));
    }
    let mut bad = Gains::pd(1.0, 1.0);
    bad.r = Some(-1.0);
    let e = theorem2::check(&g, &bad, 0.1).unwrap_err();
    assert!(e.to_string().contains("`r`"), "{e}");
}

#[test]
fn sparse_cholesky_and_dense_eigenvalues_agree_on_the_rebuilt_c1() {
    let gains = Gains::pd(1.5, 3.0);
    let g = Graph::path(12, &(0..12).collect::<Vec<_>>()).unwrap();
    let data = Theorem2Data::new(&g, 1.5, 3.0);
    let rep = theorem2::check(&g, &gains, 0.02).unwrap();
    assert!(rep.certified, "{}", rep.human());
    let p = rep.certificate.matrix("P'").unwrap().clone();
    let q = lmi::SparseMatrix::from_dense(&rep.certificate.matrix("Q").unwrap().clone());
    let r = rep.certificate.scalar("r").unwrap();
    let c1 = data.c1_matrix(&p, &q, r, 0.02);
    let dense = theorem2::proved_max_eig(&c1, EigRoute::Dense).unwrap();
    let sparse = theorem2::proved_max_eig(&c1, EigRoute::SparseCholesky).unwrap();
    // The sparse route proves an upper bound on λ_max by bisection on the shift.
    assert!(sparse >= dense - 1e-12, "sparse bound {sparse} below dense {dense}");
    assert!(sparse - dense < 1e-8 * (1.0 + dense.abs()), "sparse {sparse} vs dense {dense}");
}
