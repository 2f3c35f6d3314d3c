//! Canonicalization: the problem in Clarabel's standard form, and the maps back.
//!
//! Clarabel solves `min ½xᵀPx + qᵀx  s.t.  A x + s = b,  s ∈ K`. Here `P = 0` and
//!
//! * columns: the user's unknowns `x₀ … x_{N−1}` in order, then the common margin `t`
//!   (only with [`Objective::MaximizeMargin`]);
//! * rows, in this order: equality bounds (`ZeroConeT`), inequality bounds and the cap
//!   `t ≤ cap` (`NonnegativeConeT`), then one `PSDTriangleConeT(n)` per LMI;
//! * an LMI `σ F(x) ⪰ ε I` with `F = C₀ + Σ xₖ Cₖ` has slack `S = σ F(x) − ε I`, so
//!   `b = svec(σ C₀ − ε I)` and column `k` of `A` is `−σ svec(Cₖ)`; with the common margin,
//!   `S = σ F(x) − t I`, `b = svec(σ C₀)` and column `t` is `svec(I)`;
//! * a bound `a·x + c ≤ r` has slack `r − c − a·x` (row `a`, `b = r − c`); `≥` flips signs.
//!
//! The vectorization is [`crate::svec`]'s; this module never scales entries itself.

use crate::error::{LmiError, Result};
use crate::problem::{Margin, Objective, Problem, Relation};
use crate::sparse::SparseMatrix;
use crate::svec;
use nalgebra::DMatrix;
use std::ops::Range;

/// Clarabel's problem data `(P, q, A, b, cones)`, as [`CanonicalForm::to_clarabel`] returns it.
pub(crate) type ClarabelData =
    (clarabel::algebra::CscMatrix<f64>, Vec<f64>, clarabel::algebra::CscMatrix<f64>, Vec<f64>, Vec<clarabel::solver::SupportedConeT<f64>>);

/// A cone of the standard form (mirrors the Clarabel cones used).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cone {
    /// `ZeroConeT(n)`: `n` equality rows, slack `= 0`.
    Zero(usize),
    /// `NonnegativeConeT(n)`: `n` inequality rows, slack `≥ 0`.
    Nonnegative(usize),
    /// `PSDTriangleConeT(n)`: `n(n+1)/2` rows.
    PsdTriangle(usize),
}

/// The problem in Clarabel's standard form, with the bookkeeping to map results back.
#[derive(Clone, Debug)]
pub struct CanonicalForm {
    /// Number of user unknowns (columns `0..num_unknowns`).
    pub num_unknowns: usize,
    /// Column of the common margin `t`, if the objective maximizes it.
    pub margin_column: Option<usize>,
    /// Linear cost `q` (length = number of columns).
    pub q: Vec<f64>,
    /// Constant added to `qᵀx` to get the user's objective value (after `objective_sign`).
    pub objective_constant: f64,
    /// The user's objective is `objective_sign · qᵀx + objective_constant`.
    pub objective_sign: f64,
    /// Constraint matrix `A` (`m × n`).
    pub a: SparseMatrix,
    /// Right-hand side `b` (length `m`).
    pub b: Vec<f64>,
    /// The cones, in row order; their row counts add up to `m`.
    pub cones: Vec<Cone>,
    /// Row of each scalar bound, in the problem's order.
    pub bound_rows: Vec<usize>,
    /// Row of `t ≤ cap`.
    pub cap_row: Option<usize>,
    /// Rows of each LMI's PSD cone, in the problem's order.
    pub lmi_rows: Vec<Range<usize>>,
}

impl Problem {
    /// Builds the standard form (see the module docs). Errors if the common margin is used
    /// without the margin objective or vice versa, or if there is nothing to constrain.
    pub fn canonicalize(&self) -> Result<CanonicalForm> {
        if self.lmis.is_empty() && self.bounds.is_empty() {
            return Err(LmiError::NoConstraints);
        }
        let uses_common = self.lmis.iter().filter(|l| l.margin == Margin::Common).count();
        let cap = match self.objective {
            Objective::MaximizeMargin { cap, .. } => {
                if uses_common == 0 {
                    return Err(LmiError::MarginObjectiveWithoutConstraint);
                }
                Some(cap)
            }
            _ => {
                if let Some(l) = self.lmis.iter().find(|l| l.margin == Margin::Common) {
                    return Err(LmiError::CommonMarginWithoutObjective { name: l.name.clone() });
                }
                None
            }
        };
        let nu = self.num_unknowns;
        let margin_column = cap.map(|_| nu);
        let ncols = nu + usize::from(cap.is_some());

        let mut triplets: Vec<(usize, usize, f64)> = Vec::new();
        let mut b = Vec::new();
        let mut cones = Vec::new();
        let mut bound_rows = vec![0; self.bounds.len()];

        let push_bound = |i: usize, triplets: &mut Vec<(usize, usize, f64)>, b: &mut Vec<f64>| {
            let bd = &self.bounds[i];
            let sign = if bd.relation == Relation::Ge { -1.0 } else { 1.0 };
            let row = b.len();
            for (k, c) in bd.expr.coefficients() {
                triplets.push((row, k, sign * c.get(0, 0)));
            }
            b.push(sign * (bd.rhs - bd.expr.constant_term().get(0, 0)));
            row
        };
        let eq: Vec<usize> = (0..self.bounds.len()).filter(|&i| self.bounds[i].relation == Relation::Eq).collect();
        let ineq: Vec<usize> = (0..self.bounds.len()).filter(|&i| self.bounds[i].relation != Relation::Eq).collect();
        for &i in &eq {
            bound_rows[i] = push_bound(i, &mut triplets, &mut b);
        }
        if !eq.is_empty() {
            cones.push(Cone::Zero(eq.len()));
        }
        for &i in &ineq {
            bound_rows[i] = push_bound(i, &mut triplets, &mut b);
        }
        let mut cap_row = None;
        if let (Some(cap), Some(tc)) = (cap, margin_column) {
            cap_row = Some(b.len());
            triplets.push((b.len(), tc, 1.0));
            b.push(cap);
        }
        let nonneg = ineq.len() + usize::from(cap_row.is_some());
        if nonneg > 0 {
            cones.push(Cone::Nonnegative(nonneg));
        }

        let mut lmi_rows = Vec::with_capacity(self.lmis.len());
        for l in &self.lmis {
            let n = l.expr.nrows();
            let r0 = b.len();
            let sigma = l.definiteness.sign();
            let mut bl = vec![0.0; svec::len(n)];
            for (k, v) in svec::svec_entries(l.expr.constant_term().iter()) {
                bl[k] += sigma * v;
            }
            match l.margin {
                Margin::Fixed(eps) => {
                    for (k, v) in svec::svec_entries((0..n).map(|i| (i, i, 1.0))) {
                        bl[k] -= eps * v;
                    }
                }
                Margin::Common => {
                    let tc = margin_column.expect("checked above");
                    for (k, v) in svec::svec_entries((0..n).map(|i| (i, i, 1.0))) {
                        triplets.push((r0 + k, tc, v));
                    }
                }
            }
            for (col, c) in l.expr.coefficients() {
                for (k, v) in svec::svec_entries(c.iter()) {
                    triplets.push((r0 + k, col, -sigma * v));
                }
            }
            b.extend(bl);
            cones.push(Cone::PsdTriangle(n));
            lmi_rows.push(r0..b.len());
        }

        let mut q = vec![0.0; ncols];
        let (mut objective_constant, mut objective_sign) = (0.0, 1.0);
        match &self.objective {
            Objective::Feasibility => {}
            Objective::Minimize(e) | Objective::Maximize(e) => {
                let s = if matches!(self.objective, Objective::Maximize(_)) { -1.0 } else { 1.0 };
                for (k, c) in e.coefficients() {
                    q[k] = s * c.get(0, 0);
                }
                objective_constant = e.constant_term().get(0, 0);
                objective_sign = s;
            }
            Objective::MaximizeMargin { .. } => {
                q[margin_column.expect("set")] = -1.0;
                objective_sign = -1.0;
            }
        }
        let m = b.len();
        Ok(CanonicalForm {
            num_unknowns: nu,
            margin_column,
            q,
            objective_constant,
            objective_sign,
            a: SparseMatrix::from_triplets(m, ncols, triplets),
            b,
            cones,
            bound_rows,
            cap_row,
            lmi_rows,
        })
    }
}

impl CanonicalForm {
    /// Number of rows `m`.
    pub fn num_rows(&self) -> usize {
        self.b.len()
    }
    /// Number of columns `n`.
    pub fn num_columns(&self) -> usize {
        self.q.len()
    }
    /// The user's unknowns in Clarabel's `x`.
    pub fn user_point<'a>(&self, x: &'a [f64]) -> &'a [f64] {
        &x[..self.num_unknowns]
    }
    /// The common margin `t` in Clarabel's `x`.
    pub fn margin_value(&self, x: &[f64]) -> Option<f64> {
        self.margin_column.map(|c| x[c])
    }
    /// The user's objective value at Clarabel's `x`.
    pub fn objective_value(&self, x: &[f64]) -> f64 {
        let qx: f64 = self.q.iter().zip(x).map(|(a, b)| a * b).sum();
        self.objective_sign * qx + self.objective_constant
    }
    /// LMI `i`'s block of a cone vector (Clarabel's `s` or `z`) as a symmetric matrix:
    /// for `s` it is the slack `σF − εI`, for `z` the dual matrix.
    pub fn lmi_matrix(&self, i: usize, v: &[f64]) -> DMatrix<f64> {
        svec::smat(&v[self.lmi_rows[i].clone()])
    }
    /// `A x` (for residual checks of the standard form itself).
    pub fn a_times(&self, x: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.num_rows()];
        for (i, j, v) in self.a.iter() {
            out[i] += v * x[j];
        }
        out
    }

    /// Clarabel's data: `(P, q, A, b, cones)`.
    pub fn to_clarabel(&self) -> ClarabelData {
        use clarabel::solver::SupportedConeT::*;
        let n = self.num_columns();
        let p = clarabel::algebra::CscMatrix::zeros((n, n));
        let a = clarabel::algebra::CscMatrix::new(
            self.a.nrows(),
            self.a.ncols(),
            self.a.col_ptr().to_vec(),
            self.a.row_indices().to_vec(),
            self.a.values().to_vec(),
        );
        let cones = self
            .cones
            .iter()
            .map(|c| match *c {
                Cone::Zero(k) => ZeroConeT(k),
                Cone::Nonnegative(k) => NonnegativeConeT(k),
                Cone::PsdTriangle(k) => PSDTriangleConeT(k),
            })
            .collect();
        (p, self.q.clone(), a, self.b.clone(), cones)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expr::Expr;
    use crate::problem::Definiteness;

    /// `P ⪰ 0.5 I` for a 2×2 symmetric `P`, by hand: x = (P00, P01, P11),
    /// S = P − 0.5 I, svec(S) = (P00 − 0.5, √2 P01, P11 − 0.5) = b − A x.
    #[test]
    fn tiny_positive_lmi_by_hand() {
        let mut p = Problem::new();
        let v = p.symmetric("P", 2);
        p.positive_definite("P>0", v.expr(), 0.5).unwrap();
        let c = p.canonicalize().unwrap();
        assert_eq!(c.cones, vec![Cone::PsdTriangle(2)]);
        assert_eq!(c.b, vec![-0.5, 0.0, -0.5]);
        let a = c.a.to_dense();
        let r2 = 2f64.sqrt();
        let expected = DMatrix::from_row_slice(3, 3, &[-1.0, 0.0, 0.0, 0.0, -r2, 0.0, 0.0, 0.0, -1.0]);
        assert!((a - expected).abs().max() < 1e-15);
        // Map back: the slack at x is svec(P − 0.5I).
        let x = [2.0, 0.25, 3.0];
        let ax = c.a_times(&x);
        let s: Vec<f64> = c.b.iter().zip(ax).map(|(b, ax)| b - ax).collect();
        let sm = c.lmi_matrix(0, &s);
        assert!((sm - DMatrix::from_row_slice(2, 2, &[1.5, 0.25, 0.25, 2.5])).abs().max() < 1e-15);
    }

    /// `x ⪯ −0.1` as a 1×1 LMI plus bounds `x ≥ −3`, `y = 2`, minimizing `x + y`, and a margin
    /// objective: checks rows, signs, cone order and the objective map.
    #[test]
    fn bounds_and_objectives_by_hand() {
        let mut p = Problem::new();
        let x = p.scalar("x");
        let y = p.scalar("y");
        p.negative_definite("x<0", x.expr(), 0.1).unwrap();
        p.bound("x>=-3", x.expr(), Relation::Ge, -3.0).unwrap();
        p.bound("y=2", y.expr().add(&Expr::scalar_constant(1.0)).unwrap(), Relation::Eq, 3.0).unwrap();
        p.minimize(x.expr().add(&y.expr()).unwrap().add(&Expr::scalar_constant(5.0)).unwrap()).unwrap();
        let c = p.canonicalize().unwrap();
        assert_eq!(c.cones, vec![Cone::Zero(1), Cone::Nonnegative(1), Cone::PsdTriangle(1)]);
        assert_eq!(c.bound_rows, vec![1, 0]);
        // Rows: y = 2 → (0,1 | 2); x ≥ −3 → −x ≤ 3 → (−1, 0 | 3); x ⪯ −0.1: S = −x − 0.1 → (1, 0 | −0.1).
        assert_eq!(c.a.to_dense(), DMatrix::from_row_slice(3, 2, &[0.0, 1.0, -1.0, 0.0, 1.0, 0.0]));
        assert_eq!(c.b, vec![2.0, 3.0, -0.1]);
        assert_eq!(c.q, vec![1.0, 1.0]);
        assert_eq!(c.objective_value(&[-1.0, 2.0]), 6.0);

        let mut p = Problem::new();
        let x = p.scalar("x");
        p.lmi("common", x.expr(), Definiteness::Positive, Margin::Common).unwrap();
        p.maximize_margin(10.0, 0.0).unwrap();
        let c = p.canonicalize().unwrap();
        assert_eq!(c.margin_column, Some(1));
        // t ≤ 10 → (0, 1 | 10); x − t ⪰ 0 → S = x − t = 0 − (−x + t).
        assert_eq!(c.a.to_dense(), DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -1.0, 1.0]));
        assert_eq!(c.b, vec![10.0, 0.0]);
        assert_eq!(c.q, vec![0.0, -1.0]);
        assert_eq!(c.objective_value(&[0.0, 4.0]), 4.0);
    }

    #[test]
    fn margin_objective_consistency_errors() {
        let mut p = Problem::new();
        let x = p.scalar("x");
        p.lmi("c", x.expr(), Definiteness::Positive, Margin::Common).unwrap();
        assert_eq!(p.canonicalize().unwrap_err(), LmiError::CommonMarginWithoutObjective { name: "c".into() });
        let mut q = Problem::new();
        let y = q.scalar("y");
        q.positive_definite("f", y.expr(), 1.0).unwrap();
        q.maximize_margin(1.0, 0.0).unwrap();
        assert_eq!(q.canonicalize().unwrap_err(), LmiError::MarginObjectiveWithoutConstraint);
        assert_eq!(Problem::new().canonicalize().unwrap_err(), LmiError::NoConstraints);
    }
}
