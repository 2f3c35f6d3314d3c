//! Small SDPs with known optima.

use crate::common::*;
use lmi::*;
use nalgebra::DMatrix;

/// Clarabel's documented SDP example (clarabel 0.11.1, `examples/rust/example_sdp.rs`; the
/// same problem in the Clarabel user guide's "SDP example"): with `x` the upper triangle of
/// a symmetric 3×3 `X`, minimize `tr X` subject to `X ⪰ 0` and
/// `X₀₀ + 4X₀₁ + 3X₁₁ + 8X₀₂ + 10X₁₂ + 6X₂₂ = 1`, i.e. `⟨C, X⟩ = 1` with
/// `C = [[1,2,4],[2,3,5],[4,5,6]]`. By duality (`max y` s.t. `yC ⪯ I`) the optimum is
/// `1/λ_max(C)`, computed here by nalgebra; the raw example is also solved by Clarabel
/// directly as a third route.
#[test]
fn clarabel_documented_sdp_example() {
    let c = DMatrix::from_row_slice(3, 3, &[1.0, 2.0, 4.0, 2.0, 3.0, 5.0, 4.0, 5.0, 6.0]);
    let mut pb = Problem::new();
    let x = pb.symmetric("X", 3);
    pb.positive_definite("X >= 0", x.expr(), 0.0).unwrap();
    pb.bound("<C,X> = 1", x.expr().left_mul(&c).unwrap().trace().unwrap(), Relation::Eq, 1.0).unwrap();
    pb.minimize(x.expr().trace().unwrap()).unwrap();
    let sol = pb.solve(&SolverSettings::default()).unwrap();
    assert_eq!(sol.status, Status::Solved);
    let expected = 1.0 / lambda_max(&c);
    let obj = sol.objective.unwrap();
    // Clarabel's gap tolerances are 1e-8 (absolute and relative).
    assert!((obj - expected).abs() < 1e-7, "objective {obj} vs 1/lambda_max(C) = {expected}");
    // X ⪰ 0 with margin 0 is only checked to tolerance: the optimum is rank one.
    assert!(sol.certified(), "{}", sol.summary());
    let xm = sol.symmetric(&x);
    assert!(((&c * &xm).trace() - 1.0).abs() < 1e-7);
    assert!(lambda_min(&xm) > -1e-7);

    // The raw example, straight into Clarabel.
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::*;
    let r2 = 2f64.sqrt();
    let a = CscMatrix::from(&[
        [-1., 0., 0., 0., 0., 0.],
        [0., -r2, 0., 0., 0., 0.],
        [0., 0., -1., 0., 0., 0.],
        [0., 0., 0., -r2, 0., 0.],
        [0., 0., 0., 0., -r2, 0.],
        [0., 0., 0., 0., 0., -1.],
        [1., 4., 3., 8., 10., 6.],
    ]);
    let mut b = vec![0.0; 6];
    b.push(1.0);
    let cones = vec![PSDTriangleConeT(3), ZeroConeT(1)];
    let settings = DefaultSettings { verbose: false, ..Default::default() };
    let mut raw = DefaultSolver::new(&CscMatrix::zeros((6, 6)), &[1., 0., 1., 0., 0., 1.], &a, &b, &cones, settings).unwrap();
    raw.solve();
    assert!((raw.solution.obj_val - obj).abs() < 1e-7, "raw Clarabel {} vs lmi {obj}", raw.solution.obj_val);
}

/// `max t` s.t. `x ⪰ t` (1×1 LMI, common margin), `x ≤ 3`, cap 10: `t* = 3`.
/// And the homogeneous Lyapunov pair with a common margin runs into the cap.
#[test]
fn maximize_margin_hits_bound_or_cap() {
    let mut pb = Problem::new();
    let x = pb.scalar("x");
    pb.lmi("x >= t", x.expr(), Definiteness::Positive, Margin::Common).unwrap();
    pb.bound("x <= 3", x.expr(), Relation::Le, 3.0).unwrap();
    pb.maximize_margin(10.0, 1.0).unwrap();
    let sol = pb.solve(&SolverSettings::default()).unwrap();
    assert!(sol.certified(), "{}", sol.summary());
    assert!((sol.margin.unwrap() - 3.0).abs() < 1e-6);
    assert!((sol.objective.unwrap() - 3.0).abs() < 1e-6);
    assert!((sol.lmis[0].achieved_margin - 3.0).abs() < 1e-6);

    let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -2.0, -3.0]);
    let mut pb = Problem::new();
    let p = pb.symmetric("P", 2);
    pb.lmi("lyap", p.expr().right_mul(&a).unwrap().he().unwrap(), Definiteness::Negative, Margin::Common).unwrap();
    pb.lmi("P", p.expr(), Definiteness::Positive, Margin::Common).unwrap();
    pb.maximize_margin(1.0, 1e-3).unwrap();
    let sol = pb.solve(&SolverSettings::default()).unwrap();
    assert!(sol.certified(), "{}", sol.summary());
    assert!((sol.margin.unwrap() - 1.0).abs() < 1e-6, "homogeneous problem must reach the cap");
    assert!(sol.worst_margin() > 1.0 - 1e-6);
}

/// Minimize `tr P` subject to `AᵀP + PA ⪯ −I`: the optimum is `tr` of the Lyapunov solution
/// `AᵀP + PA = −I`, computed here by a Kronecker-vectorized linear solve.
#[test]
fn minimal_trace_lyapunov_matches_linear_solve() {
    let a = DMatrix::from_row_slice(3, 3, &[-1.0, 2.0, 0.0, 0.0, -2.0, 1.0, 0.5, 0.0, -3.0]);
    let n = 3;
    let mut pb = Problem::new();
    let p = pb.symmetric("P", n);
    pb.lmi(
        "A'P+PA+I",
        p.expr().right_mul(&a).unwrap().he().unwrap().add_constant(DMatrix::<f64>::identity(n, n)).unwrap(),
        Definiteness::Negative,
        Margin::Fixed(0.0),
    )
    .unwrap();
    pb.minimize(p.expr().trace().unwrap()).unwrap();
    let sol = pb.solve(&SolverSettings::default()).unwrap();
    assert_eq!(sol.status, Status::Solved);
    // (I ⊗ Aᵀ + Aᵀ ⊗ I) vec(P) = −vec(I).
    let id = DMatrix::<f64>::identity(n, n);
    let k = id.kronecker(&a.transpose()) + a.transpose().kronecker(&id);
    let rhs = -DMatrix::<f64>::identity(n, n).reshape_generic(nalgebra::Dyn(n * n), nalgebra::Dyn(1));
    let vecp = k.lu().solve(&rhs).unwrap();
    let exact_trace: f64 = (0..n).map(|i| vecp[i * n + i]).sum();
    assert!((sol.objective.unwrap() - exact_trace).abs() < 1e-6 * exact_trace.abs().max(1.0));
    assert!(sol.certified(), "{}", sol.summary());
}
