//! The free response from one initial state: a verified invariant set through it
//! ([`TransientBound`]).

use lmi::{Expr, Problem, Relation, SolverSettings, SparseMatrix};
use nalgebra::DMatrix;

use super::bound::FunctionalValues;
use super::functional::{add_functional, lower_form, Setting};
use super::{validate, Form, BACKOFFS, BOUND_MARGIN};
use crate::adaptive::system::{AugmentedAxis, BasisBox};
use crate::lkf::LkfError;

/// The cap on `P̃` (for the initial state normalized to norm 1) of [`TransientBound::through`].
pub(crate) const TRANSIENT_CAP: f64 = 1e3;

/// The initial states a [`TransientBound`] passes through.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Start<'a> {
    /// One state `[E_p; E_v; Ŵ]`, held constant before `t = 0`.
    Point(&'a [f64]),
    /// Every state with `‖E_p‖ ≤ position` and `‖E_v‖ ≤ velocity` (the `n` entries of each,
    /// this axis; the estimates and integrators at 0), held constant before `t = 0`.
    Ball {
        /// Vehicles.
        n: usize,
        /// Radius of the position errors (0: they are 0).
        position: f64,
        /// Radius of the velocity errors (0: they are 0).
        velocity: f64,
    },
}

impl Start<'_> {
    /// The size the problem is normalized by (the loop is linear).
    fn scale(&self) -> f64 {
        match self {
            Start::Point(x0) => x0.iter().map(|v| v * v).sum::<f64>().sqrt(),
            Start::Ball { position, velocity, .. } => position.hypot(*velocity),
        }
    }
}

/// `V(0) ≤ 1` on the whole ball (S-procedure): with `M` the form of `V(0)` on the position and
/// velocity errors whose radius is positive, `M ⪯ diag(t_p/r_p² I, t_v/r_v² I)`, `t_p + t_v ≤ 1`,
/// `t ≥ 0`; then `xᵀMx ≤ t_p ‖E_p‖²/r_p² + t_v ‖E_v‖²/r_v² ≤ 1` on the ball.
fn add_ball(
    pb: &mut Problem,
    nx: usize,
    n: usize,
    radii: [f64; 2],
    v0_form: &dyn Fn(&DMatrix<f64>) -> Result<Expr, LkfError>,
) -> Result<(), LkfError> {
    let blocks: Vec<(usize, f64)> = radii.iter().enumerate().filter(|(_, r)| **r > 0.0).map(|(k, r)| (k * n, *r)).collect();
    let k = blocks.len() * n;
    let mut basis = DMatrix::zeros(nx, k);
    for (b, (offset, _)) in blocks.iter().enumerate() {
        for i in 0..n {
            basis[(offset + i, b * n + i)] = 1.0;
        }
    }
    let form = v0_form(&basis)?;
    let mut multipliers = Vec::new();
    let mut bound: Option<Expr> = None;
    for (b, (_, r)) in blocks.iter().enumerate() {
        let t = pb.scalar(&format!("t{b}"));
        pb.bound(&format!("t{b} >= 0"), t.expr(), Relation::Ge, 0.0)?;
        let mut select = DMatrix::zeros(k, k);
        for i in 0..n {
            select[(b * n + i, b * n + i)] = 1.0 / (r * r);
        }
        let term = t.times(SparseMatrix::from_dense(&select));
        bound = Some(match bound {
            None => term,
            Some(acc) => acc.add(&term)?,
        });
        multipliers.push(t.expr());
    }
    let Some(bound) = bound else { return Ok(()) };
    pb.positive_definite("V(0) <= 1 on the ball", bound.sub(&form)?, BOUND_MARGIN)?;
    let total = Expr::sum(&multipliers.iter().collect::<Vec<_>>())?;
    pb.bound("sum t <= 1", total, Relation::Le, 1.0)?;
    Ok(())
}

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
    /// The set through every initial state of `start` ([`Start`]), minimizing
    /// `max_k sup |g_kᵀx|` over the free responses; `None` when no point passes the independent
    /// check.
    pub(crate) fn through(
        axis: &AugmentedAxis,
        basis: &BasisBox,
        order: usize,
        start: Start<'_>,
        outputs: &[Vec<f64>],
        solver: &SolverSettings,
    ) -> Result<Option<TransientBound>, LkfError> {
        validate(axis, basis)?;
        let scale = start.scale();
        // Minimizing the peak puts the point on the boundary of `V̇ ≤ 0`, where the solver's
        // tolerance decides the check; when it fails, the peak is fixed slightly above the
        // optimum and the (then strictly feasible) problem solved again.
        let values = |pb_start: Start<'_>, fixed_t: Option<f64>| -> Result<(Option<FunctionalValues>, Option<f64>), LkfError> {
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
            // `V(0)` as a form in the columns of `x` (one column: the state; several: a basis).
            let v0_form = |x: &DMatrix<f64>| -> Result<Expr, LkfError> {
                let y = &axis.c * x;
                let mut z0 = DMatrix::zeros(nz, x.ncols());
                z0.rows_mut(0, nx).copy_from(x);
                if order > 0 {
                    z0.rows_mut(nx, mi).copy_from(&(&y * axis.tau));
                }
                let y_row = &y * axis.tau.sqrt();
                Ok(f.p.congruence(&z0)?.add(&f.s.expr().congruence(&y_row)?)?)
            };
            match pb_start {
                Start::Point(x0) => {
                    let v0 = v0_form(&DMatrix::from_column_slice(nx, 1, x0))?;
                    pb.bound("V(0) <= 1", v0, Relation::Le, 1.0)?;
                }
                Start::Ball { n, position, velocity } => add_ball(&mut pb, nx, n, [position, velocity], &v0_form)?,
            }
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
        if !(scale.is_finite() && scale > 0.0) {
            return Ok(None);
        }
        let normalized_point: Vec<f64>;
        let normalized = match start {
            Start::Point(x0) => {
                normalized_point = x0.iter().map(|v| v / scale).collect();
                Start::Point(&normalized_point)
            }
            Start::Ball { n, position, velocity } => Start::Ball { n, position: position / scale, velocity: velocity / scale },
        };
        let (mut found, t_opt) = values(normalized, None)?;
        if let Some(t_opt) = t_opt.filter(|t| found.is_none() && t.is_finite() && *t > 0.0) {
            for backoff in BACKOFFS {
                found = values(normalized, Some(t_opt * (1.0 + backoff)))?.0;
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
