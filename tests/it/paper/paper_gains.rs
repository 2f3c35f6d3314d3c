//! The paper's own gains on every shipped 3-vehicle topology, each outcome
//! asserted against a second route computed here:
//!
//! 1. Theorem 1 with the printed Kp = 1.5, Kv = 4, k1 = 4, k2 = 1, k3 = 0.4 (Example 1):
//!    the reported λ_max(PE + EᵀP) must equal the eigenvalues of the 2n×2n matrix assembled
//!    here, and the verdict must follow its sign.
//! 2. Theorem 1 with Kp = 1.5, Kv = 4 and k1, k2, k3 searched: the certificate is rebuilt
//!    here as P0 ⊗ I_n and PE + EᵀP and proved by eigenvalues; the 2×2 reduction's margin
//!    must match the full 2n×2n search.
//! 3. Theorem 2 with Kp = 1.5, Kv = 3, r = 0.1, ρ1 = 6, ρ2 = 2 at τ = 0.1, sup‖φ‖² = 2 (the
//!    larger of Example 2's two axes): the verdict must agree with the one-SDP largest
//!    certified delay τ* (certified at 0.1 ⇔ τ* ≥ 0.1, away from the boundary), τ* must
//!    agree with bisection, and it must not exceed the exact delay margin.
//!
//! The numbers are tabled in `docs/paper-gains.md` by `examples/paper_gains_table.rs`.

use crate::common;

use nalgebra::{DMatrix, SymmetricEigen};
use uuvlmi::{
    theorem1::{self, WeightFormulation, WeightSearchSettings},
    theorem2::{self, MaxDelayOptions},
    tracking_exact_margin, Gains, Graph, Render,
};

fn topologies() -> Vec<(String, Graph)> {
    let out = common::shipped_topologies();
    assert_eq!(out.len(), 8, "every connected unit-weight 3-vehicle topology (2 shapes, 8 informed sets)");
    out
}

fn gains(name: &str) -> Gains {
    Gains::from_path(format!("{}/examples/gains/{name}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

fn eig(m: &DMatrix<f64>) -> (f64, f64) {
    let e = SymmetricEigen::new((m + m.transpose()) * 0.5).eigenvalues;
    (e.min(), e.max())
}

/// `P0 ⊗ I_n` and `PE + EᵀP`, `E = [[0, I], [−Kp H, −Kv H]]`, assembled here from the paper.
fn theorem1_matrices(g: &Graph, kp: f64, kv: f64, k1: f64, k2: f64, k3: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = g.n();
    let i = DMatrix::<f64>::identity(n, n);
    let p = DMatrix::from_row_slice(2, 2, &[k3, k2, k2, k1]).kronecker(&i);
    let mut e = DMatrix::<f64>::zeros(2 * n, 2 * n);
    e.view_mut((0, n), (n, n)).copy_from(&i);
    e.view_mut((n, 0), (n, n)).copy_from(&(g.h() * -kp));
    e.view_mut((n, n), (n, n)).copy_from(&(g.h() * -kv));
    let lyap = &p * &e + e.transpose() * &p;
    (p, lyap)
}

/// Clarabel's relative gap/feasibility tolerances are 1e-8; the conditions here are O(1), so
/// two routes agree to ~1e-7 and an eigenvalue computed twice agrees to ~1e-12.
const EIG_TOL: f64 = 1e-10;
const SOLVER_TOL: f64 = 1e-6;

#[test]
fn theorem1_printed_gains_verdict_follows_the_assembled_eigenvalues() {
    let printed = gains("paper-example1.json");
    let (k1, k2, k3) = printed.theorem1_weights().unwrap();
    let mut certified_somewhere = false;
    for (name, g) in topologies() {
        let report = theorem1::check(&g, &printed).unwrap();
        let (p, lyap) = theorem1_matrices(&g, printed.kp, printed.kv, k1, k2, k3);
        let (p_min, _) = eig(&p);
        let (_, lyap_max) = eig(&lyap);
        let reported = |key: &str| report.conditions.iter().find(|c| c.name.contains(key)).unwrap().max_eig;
        assert!((reported("E") - lyap_max).abs() < EIG_TOL * lyap_max.abs().max(1.0), "{name}: {} vs {lyap_max}", reported("E"));
        assert!((reported("P >") + p_min).abs() < EIG_TOL, "{name}: -lambda_min(P) {} vs {}", reported("P >"), -p_min);
        assert_eq!(report.certified, lyap_max < 0.0 && p_min > 0.0, "{name}: verdict must follow the signs");
        // The closed-form interval of λ where S(λ) ≺ 0 explains the verdict: H's spectrum
        // must lie inside it.
        let (lo, hi) = theorem1::negative_interval(printed.kp, printed.kv, k1, k2, k3).unwrap();
        let spec = SymmetricEigen::new(g.h()).eigenvalues;
        assert_eq!(report.certified, spec.min() > lo && spec.max() < hi, "{name}: interval ({lo}, {hi}) vs spec {spec}");
        certified_somewhere |= report.certified;
        eprintln!("Theorem 1 printed gains on {name}: lambda_max(PE+E'P) = {lyap_max:.6}, certified = {}", report.certified);
    }
    // What the toolkit finds (docs/paper-gains.md): the printed k's certify no shipped topology.
    eprintln!("printed Example 1 gains certified on some topology: {certified_somewhere}");
}

#[test]
fn theorem1_searched_weights_certify_and_rebuild() {
    let pd = gains("paper-example1-pd.json");
    for (name, g) in topologies() {
        let report = theorem1::check(&g, &pd).unwrap();
        let c = &report.certificate;
        let (k1, k2, k3) = (c.scalar("k1").unwrap(), c.scalar("k2").unwrap(), c.scalar("k3").unwrap());
        let (p, lyap) = theorem1_matrices(&g, pd.kp, pd.kv, k1, k2, k3);
        let (p_min, _) = eig(&p);
        let (_, lyap_max) = eig(&lyap);
        // E is Hurwitz with Kp, Kv > 0 and H ≻ 0; on these small graphs a common P0 exists.
        assert!(report.certified, "{name}: {}", report.human());
        assert!(p_min > 0.0 && lyap_max < 0.0, "{name}: rebuilt lambda_min(P) {p_min}, lambda_max {lyap_max}");
        let full = theorem1::search_weights(
            &g,
            pd.kp,
            pd.kv,
            &WeightSearchSettings { formulation: WeightFormulation::Full, ..Default::default() },
        )
        .unwrap();
        let reduced = c.scalar("margin").unwrap();
        assert!(
            (full.margin.unwrap() - reduced).abs() <= SOLVER_TOL * reduced.abs().max(1e-3),
            "{name}: full {:?} vs reduced {reduced}",
            full.margin
        );
        // The certificate proves at least its margin (solver feasibility tolerance).
        assert!(lyap_max <= -reduced + 1e-7 && p_min >= reduced - 1e-7, "{name}");
    }
}

#[test]
fn theorem2_example2_gains_agree_with_the_largest_certified_delay() {
    let ex2 = gains("paper-example2.json");
    let tau = 0.1;
    let opts = MaxDelayOptions::default();
    for (name, g) in topologies() {
        let report = theorem2::check(&g, &ex2, tau).unwrap();
        let best = theorem2::max_delay(&g, ex2.kp, ex2.kv, ex2.phi_sq_max_or_default(), &opts).unwrap();
        let exact = tracking_exact_margin(&g, ex2.kp, ex2.kv).unwrap().max_tau().unwrap();
        if let Some(star) = best.tau {
            assert!(star <= exact, "{name}: Theorem 2 tau* {star} above the exact margin {exact}");
            let bis = theorem2::bisect_max_delay(&g, ex2.kp, ex2.kv, 1e-4, &opts).unwrap();
            let b = bis.tau.unwrap();
            assert!((b - star).abs() <= 2e-4 * star, "{name}: one SDP {star} vs bisection {b}");
        }
        let star = best.tau.unwrap_or(0.0);
        // Away from the boundary the fixed-(r, ρ) check at τ = 0.1 and the free-(P', Q, r)
        // optimum must agree on C1–C2 (r only rescales P', Q; C3 is met by ρ1 = 6 on every
        // topology, see the C3 row).
        if (star - tau).abs() > 1e-3 {
            assert_eq!(report.certified, star > tau, "{name}: check at 0.1 says {}, tau* = {star}", report.certified);
        }
        let c3 = report.conditions.iter().find(|c| c.name == "C3").unwrap();
        assert!(c3.max_eig < 0.0, "{name}: C3 with rho1 = 6 {}", c3.max_eig);
        eprintln!("Theorem 2 Example 2 on {name}: certified at 0.1 = {}, tau* = {star:.6}, exact = {exact:.6}", report.certified);
    }
}
