//! Modelling mistakes are typed errors that name what is wrong.

use lmi::*;
use nalgebra::DMatrix;

#[test]
fn constraint_shape_and_symmetry_errors() {
    let mut pb = Problem::new();
    let p = pb.symmetric("P", 2);
    let rect = p.expr().right_mul(DMatrix::<f64>::zeros(2, 3)).unwrap();
    let e = pb.negative_definite("rect", rect, 1e-6).unwrap_err();
    assert_eq!(e, LmiError::ConstraintNotSquare { name: "rect".into(), shape: Shape(2, 3) });
    assert!(e.to_string().contains("'rect'") && e.to_string().contains("2x3"));

    // P A without the transpose term is not symmetric.
    let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -2.0, -3.0]);
    let e = pb.negative_definite("PA", p.expr().right_mul(&a).unwrap(), 1e-6).unwrap_err();
    assert!(matches!(&e, LmiError::NotSymmetric { name, .. } if name == "PA"), "{e}");

    let e = pb.positive_definite("P", p.expr(), -1.0).unwrap_err();
    assert!(matches!(e, LmiError::BadMargin { .. }));
    let e = pb.positive_definite("P", p.expr(), f64::NAN).unwrap_err();
    assert!(matches!(e, LmiError::BadMargin { .. }));

    let e = pb.bound("b", p.expr(), Relation::Le, 1.0).unwrap_err();
    assert_eq!(e, LmiError::NotScalar { name: "b".into(), shape: Shape(2, 2) });
    let e = pb.minimize(p.expr()).unwrap_err();
    assert!(matches!(e, LmiError::NotScalar { .. }));
    assert!(matches!(pb.maximize_margin(0.0, 0.0), Err(LmiError::BadMarginObjective { .. })));
    assert!(matches!(pb.maximize_margin(1.0, 2.0), Err(LmiError::BadMarginObjective { .. })));
}

#[test]
fn non_finite_constants_are_rejected_by_name() {
    let mut pb = Problem::new();
    let p = pb.symmetric("P", 2);
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, bad, -3.0]);
        let lyap = p.expr().right_mul(&a).unwrap().he().unwrap();
        assert_eq!(pb.negative_definite("PA", lyap, 1e-6).unwrap_err(), LmiError::NonFinite { name: "PA".into() });
        let shifted = p.expr().add(&Expr::constant(SparseMatrix::from_dense(&DMatrix::from_element(2, 2, bad)))).unwrap();
        assert!(matches!(pb.positive_definite("P+c", shifted, 1e-6), Err(LmiError::NonFinite { .. })));
        let x = pb.scalar("x");
        assert!(matches!(pb.bound("x", x.expr().scale(bad), Relation::Le, 1.0), Err(LmiError::NonFinite { .. })));
        assert!(matches!(pb.minimize(x.expr().scale(bad)), Err(LmiError::NonFinite { .. })));
    }
}

#[test]
fn expression_shape_errors() {
    let mut pb = Problem::new();
    let p = pb.symmetric("P", 2);
    let k = DMatrix::<f64>::zeros(3, 3);
    let e = p.expr().left_mul(&k).unwrap_err();
    assert_eq!(e, LmiError::ShapeMismatch { op: "left multiplication L*E", left: Shape(3, 3), right: Shape(2, 2) });
    assert!(matches!(p.expr().right_mul(&k), Err(LmiError::ShapeMismatch { .. })));
    assert!(matches!(p.expr().sub(&Expr::identity(4)), Err(LmiError::ShapeMismatch { op: "sub", .. })));
    assert!(matches!(p.expr().entry(2, 0), Err(LmiError::EntryOutOfRange { .. })));
    let ragged = Expr::block(&[&[Some(&p.expr()), None], &[Some(&p.expr())]]).unwrap_err();
    assert!(matches!(ragged, LmiError::BlockRagged { row: 1, found: 1, expected: 2 }));
    assert_eq!(Expr::block(&[]).unwrap_err(), LmiError::BlockEmpty);
}

#[test]
fn variables_of_another_problem_are_rejected() {
    let mut first = Problem::new();
    let p = first.symmetric("P", 2);
    let mut second = Problem::new();
    let q = second.symmetric("Q", 2);
    assert_eq!(p.expr().add(&q.expr()).unwrap_err(), LmiError::ForeignVariable);
    let e = second.positive_definite("P in second", p.expr(), 1.0).unwrap_err();
    assert_eq!(e, LmiError::VariableOfAnotherProblem { name: "P in second".into() });
}
