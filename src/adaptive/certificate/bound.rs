//! The ultimate bound: the bound LMI at a decay rate (the S-procedure on the normalized inputs
//! and the corner LMIs of `P̃`), and [`AxisBound`], what a verified point of it proves.

use lmi::{Expr, Problem, Relation, Scalar, Solution, SparseMatrix};
use nalgebra::DMatrix;
use serde::Serialize;

use super::functional::{add_functional, lower_form, picker, Functional, Posed, Setting};
use super::solve::input_norm;
use super::{InputBounds, BOUND_MARGIN};
use crate::adaptive::system::BasisBox;
use crate::lkf::LkfError;

/// How a bound's point was verified.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verification {
    /// The search's own solve at the best α (stopped at a relative gap of `SEARCH_GAP_REL`,
    /// so strictly inside the feasible set) passed the independent check.
    SearchPoint,
    /// Re-solved with `t` fixed slightly above the search's optimum (`backoff`).
    FixedT,
    /// Another axis's point (same matrices, proportional inputs) passed the independent check of
    /// this axis's own LMIs.
    Transferred,
}

/// A certified invariant set on one axis: the bounds it proves on every vehicle's errors.
#[derive(Clone, Debug, Serialize)]
pub struct AxisBound {
    /// The Bessel–Legendre order `N`.
    pub order: usize,
    /// The loop's delay τ \[s\].
    pub tau: f64,
    /// The decay rate α of the functional used.
    pub alpha: f64,
    /// The input bounds the set is invariant under.
    pub inputs: InputBounds,
    /// `lim sup |e_p,i|` on this axis \[m\], per vehicle, at the verified point.
    pub position: Vec<f64>,
    /// `lim sup |e_v,i|` on this axis [m/s], per vehicle, at the verified point.
    pub velocity: Vec<f64>,
    /// The LMI margin ε (`BOUND_MARGIN`).
    pub margin: f64,
    /// SDP solves of this axis's bound (search and verification; 0 when transferred).
    pub solves: usize,
    /// Which point passed the independent check.
    pub verified_by: Verification,
    /// For [`Verification::FixedT`]: the relative increase of `t` that verified.
    pub backoff: Option<f64>,
    #[serde(skip)]
    pub(super) witness: Witness,
}

/// The verified point behind a bound and how to pose its problem again (for
/// [`transfer_bound`](super::transfer_bound)).
#[derive(Clone, Debug)]
pub(super) struct Witness {
    /// The LMIs were posed for the real inputs divided by this.
    pub(super) multiplier: f64,
    /// The input norm at which this axis's bound LMI has `t ≈ 1` (see [`T_WINDOW`](super::T_WINDOW)).
    pub(super) unit: f64,
    pub(super) fixed_t: Option<f64>,
    /// The corner LMIs were on other outputs than the positions (`Setting::outputs`).
    pub(super) outputs_optimized: bool,
    pub(super) solution: Solution,
    /// The functional's matrices at the verified point (normalized units).
    values: FunctionalValues,
}

/// `P̃` (the lower form, `V ≥ zᵀP̃z`), `P` and `S` at a verified point, and what `z` is made of.
#[derive(Clone, Debug)]
pub(super) struct FunctionalValues {
    pub(super) lower: DMatrix<f64>,
    pub(super) p: DMatrix<f64>,
    pub(super) s: DMatrix<f64>,
    /// `y = C x`.
    pub(super) c: DMatrix<f64>,
    pub(super) h: f64,
}

impl AxisBound {
    /// `V(0)` in the certificate's normalized units (where `{V ≤ 1}` is the ultimate set) for
    /// the state `x0` (`[E_p; E_v; Ŵ]`, real units) held constant before `t = 0`, as the
    /// simulator's delay line holds it: then `hΩ_0 = h y0`, `hΩ_k = 0` for `k ≥ 1`, the `S`
    /// term is at most `h y0ᵀ S y0` (its weight `e^{α(s−t)} ≤ 1`) and the `R` term is 0.
    pub fn initial_level(&self, x0: &[f64]) -> f64 {
        // A bound without input ([`AxisBound::without_input`]) is the point 0: level 0 there,
        // and no finite level elsewhere.
        if self.witness.multiplier == 0.0 {
            return if x0.iter().all(|x| *x == 0.0) { 0.0 } else { f64::INFINITY };
        }
        self.witness.values.initial_level(x0, self.witness.multiplier)
    }

    /// `sup gᵀx` [real units] over the invariant set `{V ≤ level}` (`level ≥ 1`): `g` weighs
    /// the state `x = [E_p; E_v; Ŵ]`; `None` when `P̃` is numerically singular.
    pub fn peak(&self, g: &[f64], level: f64) -> Option<f64> {
        self.witness.values.peak(g, level, self.witness.multiplier)
    }
}

impl FunctionalValues {
    pub(super) fn initial_level(&self, x0: &[f64], m: f64) -> f64 {
        let v = self;
        let x = nalgebra::DVector::from_iterator(x0.len(), x0.iter().map(|xi| xi / m));
        let y = &v.c * &x;
        let mut z = nalgebra::DVector::zeros(v.p.nrows());
        z.rows_mut(0, x.len()).copy_from(&x);
        if z.len() > x.len() {
            z.rows_mut(x.len(), y.len()).copy_from(&(&y * v.h));
        }
        (z.transpose() * &v.p * &z)[(0, 0)] + v.h * (y.transpose() * &v.s * &y)[(0, 0)]
    }

    pub(super) fn peak(&self, g: &[f64], level: f64, multiplier: f64) -> Option<f64> {
        let v = self;
        let chol = nalgebra::Cholesky::new(v.lower.clone())?;
        let mut gz = nalgebra::DVector::zeros(v.lower.nrows());
        gz.rows_mut(0, g.len()).copy_from_slice(g);
        let q = gz.dot(&chol.solve(&gz)).max(0.0);
        Some(multiplier * (level.max(1.0) * q).sqrt())
    }
}

impl AxisBound {
    /// The bound for the inputs `inputs = factor × (the problem's)`: the loop is linear, so every
    /// bound scales with the inputs.
    pub(super) fn scaled(self, factor: f64, inputs: InputBounds) -> AxisBound {
        AxisBound {
            inputs,
            position: self.position.iter().map(|x| x * factor).collect(),
            velocity: self.velocity.iter().map(|x| x * factor).collect(),
            witness: Witness { multiplier: self.witness.multiplier * factor, ..self.witness },
            ..self
        }
    }

    /// The same loop without any input: the trajectory from rest stays at 0, so every bound is
    /// 0 (this set scaled to a point). Used where an axis's target has no input at all.
    pub fn without_input(self) -> AxisBound {
        self.scaled(0.0, InputBounds::nominal(0.0, 0.0))
    }

    pub(super) fn with_unit(self, unit: f64) -> AxisBound {
        AxisBound { witness: Witness { unit, ..self.witness }, ..self }
    }
}

/// The bound LMI at decay rate `alpha`: `t` minimized when `fixed_t` is `None`, else fixed.
///
/// In [`Form::Symmetric`](super::Form::Symmetric), `P̃` is block-diagonal over the sign classes and the positions lie in
/// class 0, so each corner LMI is posed on class 0's block, and the other blocks are
/// `P̃_c ⪰ εI` (the same condition, as a block-diagonal matrix is positive exactly when its
/// blocks are).
pub(super) fn bound_problem(setting: &Setting, basis: &BasisBox, fixed_t: Option<f64>) -> Result<Posed, LkfError> {
    let mut pb = Problem::new();
    let t = if fixed_t.is_none() { Some(pb.scalar("t")) } else { None };
    // One S-procedure multiplier per input column: V̇ + αV − Σ λ_j d_j² ≤ 0 with |d_j| ≤ 1 and
    // Σ λ_j ≤ α gives V̇ ≤ −α (V − 1).
    // The sector multipliers μ_i (after the bounded columns) are outside the budget: their
    // constraint `γ² e_v,i² − u_i² ≥ 0` is homogeneous (functional.rs, `Setting::sector`).
    let bounded = setting.bounded_columns();
    let mut names: Vec<String> = setting.bounded_input_columns().iter().map(|(kind, _)| kind.multiplier_name()).collect();
    names.extend((bounded..setting.input_columns()).map(|j| format!("mu_sector{}", j - bounded)));
    let lambdas: Vec<Scalar> = names.iter().map(|name| pb.scalar(name)).collect();
    let f = add_functional(&mut pb, setting, basis, Some(&lambdas))?;
    let mut sum = Expr::scalar_constant(0.0);
    for (j, (lambda, name)) in lambdas.iter().zip(&names).enumerate() {
        pb.bound(&format!("{name} >= 0"), lambda.expr(), Relation::Ge, 0.0)?;
        if j < bounded {
            sum = sum.add(&lambda.expr())?;
        }
    }
    // With sector terms the two axes share one LMI and add up (`Setting::sector`): α/2 each.
    let budget = if setting.sector.is_some() { 0.5 * setting.alpha } else { setting.alpha };
    pb.bound("sum of lambdas <= alpha", sum, Relation::Le, budget)?;
    let full_lower = lower_form(&f, setting)?;
    let mut lower = full_lower.clone();
    if f.classes.len() > 1 {
        let nz = lower.nrows();
        for (c, idx) in f.classes.iter().enumerate().skip(1) {
            pb.positive_definite(&format!("V>0 block {c}"), lower.congruence(picker(idx, nz).transpose())?, BOUND_MARGIN)?;
        }
        // Class 0 lists the positions first (entries 0..n of z, in order).
        lower = lower.congruence(picker(&f.classes[0], nz).transpose())?;
    }
    // The corners: each position on class 0's block, or each output on the whole `P̃`.
    let corners: Vec<(String, Expr, SparseMatrix)> = match setting.outputs {
        None => (0..setting.axis.n)
            .map(|i| (format!("bound e_p{i}"), lower.clone(), SparseMatrix::from_triplets(lower.nrows(), 1, [(i, 0, 1.0)])))
            .collect(),
        Some(outputs) => outputs
            .iter()
            .enumerate()
            .map(|(k, g)| {
                let entries = g.iter().enumerate().filter(|(_, v)| **v != 0.0).map(|(j, v)| (j, 0, *v));
                (format!("bound output {k}"), full_lower.clone(), SparseMatrix::from_triplets(full_lower.nrows(), 1, entries))
            })
            .collect(),
    };
    for (name, lower, c) in corners {
        let corner = match (t, fixed_t) {
            (Some(t), _) => t.expr(),
            (None, Some(value)) => Expr::scalar_constant(value),
            (None, None) => unreachable!("t is either a variable or fixed"),
        };
        let col = Expr::constant(c);
        let row = col.transpose();
        let block = Expr::block(&[&[Some(&lower), Some(&col)], &[Some(&row), Some(&corner)]])?;
        pb.positive_definite(&name, block, BOUND_MARGIN)?;
    }
    if let Some(t) = t {
        pb.minimize(t.expr())?;
    }
    Ok(Posed { pb, f, t, lambdas: Some(lambdas) })
}

/// `cᵀ P̃⁻¹ c` for every unit `c` at the first `2n` entries of `z` (position then velocity).
fn output_bounds(lower: &DMatrix<f64>, n: usize) -> Option<(Vec<f64>, Vec<f64>)> {
    let chol = nalgebra::Cholesky::new(lower.clone())?;
    let inv_diag = |i: usize| {
        let mut e = nalgebra::DVector::zeros(lower.nrows());
        e[i] = 1.0;
        chol.solve(&e)[i]
    };
    let pos = (0..n).map(|i| inv_diag(i).sqrt()).collect();
    let vel = (0..n).map(|i| inv_diag(n + i).sqrt()).collect();
    Some((pos, vel))
}

/// The bounds a point that passed the independent check proves (`None` if `P̃` is numerically
/// singular there).
pub(super) fn certified_bound(
    setting: &Setting,
    f: &Functional,
    solution: &Solution,
    t: Option<Scalar>,
    fixed_t: Option<f64>,
) -> Result<Option<AxisBound>, LkfError> {
    let lower = solution.value(&lower_form(f, setting)?);
    let Some((position, velocity)) = output_bounds(&lower, setting.axis.n) else { return Ok(None) };
    let corner = fixed_t.or(t.map(|t| solution.scalar(t))).unwrap_or(f64::INFINITY);
    Ok(Some(AxisBound {
        order: setting.order,
        tau: setting.axis.tau,
        alpha: setting.alpha,
        inputs: setting.inputs.expect("a bound setting has inputs"),
        // Each position bound is at most √t by the verified corner LMIs when they are the
        // positions'; report the tighter value.
        position: match setting.outputs {
            None => position.into_iter().map(|b| b.min(corner.sqrt())).collect(),
            Some(_) => position,
        },
        velocity,
        margin: BOUND_MARGIN,
        solves: 1,
        verified_by: if fixed_t.is_some() { Verification::FixedT } else { Verification::SearchPoint },
        backoff: None,
        witness: Witness {
            multiplier: 1.0,
            unit: input_norm(setting.inputs.expect("a bound setting has inputs")).unwrap_or(1.0),
            fixed_t,
            outputs_optimized: setting.outputs.is_some(),
            solution: solution.clone(),
            values: FunctionalValues {
                lower,
                p: solution.value(&f.p),
                s: solution.symmetric(&f.s),
                c: setting.axis.c.clone(),
                h: setting.axis.tau,
            },
        },
    }))
}
