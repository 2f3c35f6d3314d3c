//! The free response from one initial state: a verified invariant set through it
//! ([`TransientBound`]).

use lmi::{Expr, Problem, Relation, SolverSettings, SparseMatrix};
use nalgebra::DMatrix;

use super::bound::FunctionalValues;
use super::functional::{add_functional, lower_form, Setting};
use super::{validate, Form, BACKOFFS, BOUND_MARGIN};
use crate::adaptive::system::{AugmentedAxis, BasisBox};
use crate::lkf::LkfError;

/// The cap on `P̃` (for the initial state normalized to norm 1) of [`TransientBound::new`].
pub(crate) const TRANSIENT_CAP: f64 = 1e3;

/// A verified invariant set of the unforced loop through one initial state (the state held
/// constant before `t = 0`): `V̇ ≤ 0` at every vertex of the box and `V(0) ≤ 1`, with `V`
/// chosen to make the largest of the given outputs' peaks smallest. The free response of the
/// loop from that state stays in `{V ≤ 1}` (docs/robustness.md#superposition).
#[derive(Clone, Debug)]
pub(crate) struct TransientBound {
    /// The initial state was divided by this for the solve (the loop is linear).
    multiplier: f64,
    values: FunctionalValues,
}

impl TransientBound {
    /// The set for `x0` (`[E_p; E_v; Ŵ]`), minimizing `max_k sup |g_kᵀx|`; `None` when no point
    /// passes the independent check.
    pub(crate) fn new(
        axis: &AugmentedAxis,
        basis: &BasisBox,
        order: usize,
        x0: &[f64],
        outputs: &[Vec<f64>],
        solver: &SolverSettings,
    ) -> Result<Option<TransientBound>, LkfError> {
        validate(axis, basis)?;
        let scale = x0.iter().map(|v| v * v).sum::<f64>().sqrt();
        // Minimizing the peak puts the point on the boundary of `V̇ ≤ 0`, where the solver's
        // tolerance decides the check; when it fails, the peak is fixed slightly above the
        // optimum and the (then strictly feasible) problem solved again.
        let values = |pb_x0: &[f64], fixed_t: Option<f64>| -> Result<(Option<FunctionalValues>, Option<f64>), LkfError> {
            let setting =
                Setting { axis, order, alpha: 0.0, margin: BOUND_MARGIN, inputs: None, form: Form::Full, sector: None, outputs: None };
            let mut pb = Problem::new();
            let t_var = if fixed_t.is_none() { Some(pb.scalar("t")) } else { None };
            let t_expr = match (t_var, fixed_t) {
                (Some(t), _) => t.expr(),
                (None, Some(v)) => Expr::scalar_constant(v),
                (None, None) => unreachable!("t is either a variable or fixed"),
            };
            let f = add_functional(&mut pb, &setting, basis, None)?;
            let (nx, mi) = (axis.dim(), axis.c.nrows());
            let nz = nx + order * mi;
            let x = nalgebra::DVector::from_column_slice(pb_x0);
            let y = &axis.c * &x;
            let mut z0 = DMatrix::zeros(nz, 1);
            for j in 0..nx {
                z0[(j, 0)] = x[j];
            }
            if order > 0 {
                for r in 0..mi {
                    z0[(nx + r, 0)] = axis.tau * y[r];
                }
            }
            let y_row = DMatrix::from_fn(mi, 1, |r, _| axis.tau.sqrt() * y[r]);
            let v0 = f.p.congruence(&z0)?.add(&f.s.expr().congruence(&y_row)?)?;
            pb.bound("V(0) <= 1", v0, Relation::Le, 1.0)?;
            let lower = lower_form(&f, &setting)?;
            for (k, g) in outputs.iter().enumerate() {
                let col = Expr::constant(SparseMatrix::from_triplets(
                    nz,
                    1,
                    g.iter().enumerate().filter(|(_, v)| **v != 0.0).map(|(i, v)| (i, 0, *v)),
                ));
                let block = Expr::block(&[&[Some(&lower), Some(&col)], &[Some(&col.transpose()), Some(&t_expr)]])?;
                pb.positive_definite(&format!("peak {k}"), block, BOUND_MARGIN)?;
            }
            // The peaks shrink as P̃ grows away from x0's direction: without a cap the optimum is
            // at infinity and the solver stalls. Any capped point is as good a certificate.
            pb.negative_definite("P~ <= cap I", lower.sub(&Expr::identity(nz).scale(TRANSIENT_CAP))?, BOUND_MARGIN)?;
            match t_var {
                Some(t) => pb.minimize(t.expr())?,
                None => pb.feasibility(),
            }
            let solution = pb.solve(solver)?;
            let t_value = t_var.filter(|_| solution.status.has_point()).map(|t| solution.scalar(t));
            if !solution.certified() {
                return Ok((None, t_value));
            }
            Ok((
                Some(FunctionalValues {
                    lower: solution.value(&lower),
                    p: solution.value(&f.p),
                    s: solution.symmetric(&f.s),
                    c: axis.c.clone(),
                    h: axis.tau,
                }),
                t_value,
            ))
        };
        if scale == 0.0 {
            return Ok(None);
        }
        let normalized: Vec<f64> = x0.iter().map(|v| v / scale).collect();
        let (mut found, t_opt) = values(&normalized, None)?;
        if let Some(t_opt) = t_opt.filter(|t| found.is_none() && t.is_finite() && *t > 0.0) {
            for backoff in BACKOFFS {
                found = values(&normalized, Some(t_opt * (1.0 + backoff)))?.0;
                if found.is_some() {
                    break;
                }
            }
        }
        Ok(found.map(|values| TransientBound { multiplier: scale, values }))
    }

    /// `V(0)` of the initial state `x0` (real units) on this set: `≤ 1` is covered by its peaks
    /// (docs/robustness.md#the-initial-states-it-covers).
    pub(crate) fn level(&self, x0: &[f64]) -> f64 {
        self.values.initial_level(x0, self.multiplier)
    }

    /// `sup gᵀx` [real units] of the free response.
    pub(crate) fn peak(&self, g: &[f64]) -> Option<f64> {
        self.values.peak(g, 1.0, self.multiplier)
    }
}
