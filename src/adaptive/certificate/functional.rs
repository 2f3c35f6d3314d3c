//! The robust functional's unknowns and LMIs (module docs of `certificate`): the vertex LMI, the
//! sign classes of [`Form::Symmetric`], and the solve of a posed problem in either form, its
//! point always checked on the full form.

use lmi::{Expr, LmiError, Problem, Scalar, Solution, SolverSettings, SparseMatrix, SymMatrixVar};
use nalgebra::DMatrix;

use super::{Form, InputBounds, InputColumn};
use crate::adaptive::system::{AugmentedAxis, BasisBox};
use crate::lkf::{widen, widen_with};
use crate::lkf::{LkfError, Selectors};

/// The unknowns of the robust functional: `P = Σ_c Π_cᵀ P_c Π_c` over the sign classes `c`
/// (one class, a free `P`, in [`Form::Full`]).
pub(super) struct Functional {
    pub(super) p: Expr,
    p_blocks: Vec<SymMatrixVar>,
    pub(super) classes: Vec<Vec<usize>>,
    pub(super) s: SymMatrixVar,
    r: SymMatrixVar,
}

/// A posed problem and its unknowns.
pub(super) struct Posed {
    pub(super) pb: Problem,
    pub(super) f: Functional,
    pub(super) t: Option<Scalar>,
    pub(super) lambdas: Option<Vec<Scalar>>,
}

/// The rows of `I_nz` that pick the entries `idx`.
pub(super) fn picker(idx: &[usize], nz: usize) -> SparseMatrix {
    SparseMatrix::from_triplets(idx.len(), nz, idx.iter().enumerate().map(|(a, &j)| (a, j, 1.0)))
}

/// The entries of `z = [E_p; E_v; Ŵ; Legendre blocks]` grouped by how the sign flips of the
/// box's symmetric sides act on them: class 0 (first) is left alone by every flip (the errors,
/// the delayed output's Legendre states, the estimates of non-symmetric sides); for each
/// symmetric side `k`, the estimates `ŵ_{i,k}` form one class, negated by the flip of `k` only.
/// [`Form::Full`]: one class.
fn sign_classes(setting: &Setting, basis: &BasisBox) -> Vec<Vec<usize>> {
    let axis = setting.axis;
    let (n, m) = (axis.n, axis.m);
    let nz = axis.dim() + setting.order * axis.c.nrows();
    if setting.form == Form::Full {
        return vec![(0..nz).collect()];
    }
    let flipped: Vec<usize> = (0..m).filter(|&k| basis.is_symmetric(k)).collect();
    let mut classes = vec![Vec::new(); 1 + flipped.len()];
    for j in 0..nz {
        let class =
            if (2 * n..2 * n + n * m).contains(&j) { flipped.iter().position(|&k| k == (j - 2 * n) % m).map_or(0, |c| c + 1) } else { 0 };
        classes[class].push(j);
    }
    classes.retain(|c| !c.is_empty());
    classes
}

/// Whether [`Form::Symmetric`] differs from [`Form::Full`] on this box.
fn reducible(basis: &BasisBox) -> bool {
    (0..basis.upper.len()).any(|k| basis.is_symmetric(k))
}

/// What the LMIs need besides the unknowns.
#[derive(Clone, Copy)]
pub(super) struct Setting<'a> {
    pub(super) axis: &'a AugmentedAxis,
    pub(super) order: usize,
    pub(super) alpha: f64,
    pub(super) margin: f64,
    /// The input bounds that normalize `B_f`'s columns; `None`: unforced.
    pub(super) inputs: Option<InputBounds>,
    pub(super) form: Form,
    /// A sector term per vehicle (docs/robustness.md#a-sector-bound-for-the-velocity-dependent-residual):
    /// the radius `γ` of `‖u_i‖ ≤ γ ‖e_v,i‖` (earth-frame 2-vectors), `u_i` entering `ė_v,i` as
    /// one more input column per vehicle with its own multiplier `μ_i` and the S-procedure term
    /// `μ_i (γ² e_v,i² − u_i²)`. The multipliers are shared by the two axes (the same LMI
    /// serves both), so the two axes' terms add up to `μ_i (γ² ‖e_v,i‖² − ‖u_i‖²) ≥ 0`, and the
    /// bounded inputs' budget is `Σ λ_j ≤ α/2` per axis: `V_x + V_y` then obeys
    /// `V̇ ≤ −α (V − 1)`.
    pub(super) sector: Option<f64>,
    /// The outputs `g` (in the state `x`'s coordinates) whose largest peak `max_g gᵀP̃⁻¹g ≤ t`
    /// the bound LMI minimizes; `None`: every vehicle's position (the ultimate bound).
    pub(super) outputs: Option<&'a [Vec<f64>]>,
}

impl Setting<'_> {
    pub(super) fn input_columns(&self) -> usize {
        self.bounded_columns() + self.sector.map_or(0, |_| self.axis.n)
    }

    /// The columns of bounded inputs (`a0`, `δ`, the residuals), before the sector columns.
    pub(super) fn bounded_columns(&self) -> usize {
        self.bounded_input_columns().len()
    }

    /// The bounded input columns with their bounds (`InputBounds::columns`).
    pub(super) fn bounded_input_columns(&self) -> Vec<(InputColumn, f64)> {
        self.inputs.map_or_else(Vec::new, |b| b.columns(self.axis.n, self.axis.c.nrows()))
    }

    /// `B_f(φ)` with its columns scaled by the input bounds; the residual `Δ_i` enters
    /// `ė_v,i` (row `n + i`) like the target's acceleration, vehicle by vehicle, and the jitter
    /// `j_r` of a delayed channel like the delayed output itself (column `r` of `B_d(φ)`).
    fn scaled_inputs(&self, phi: &[f64]) -> Option<DMatrix<f64>> {
        self.inputs?;
        let columns = self.bounded_input_columns();
        let target = self.axis.bf.at(phi);
        let delayed = self.axis.bd.at(phi);
        let mut bf = DMatrix::zeros(target.nrows(), self.input_columns());
        for (j, &(kind, bound)) in columns.iter().enumerate() {
            match kind {
                InputColumn::Target => bf.column_mut(j).copy_from(&target.column(0)),
                InputColumn::Delta => bf.column_mut(j).copy_from(&target.column(1)),
                InputColumn::Residual(i) => bf[(self.axis.n + i, j)] = 1.0,
                InputColumn::Jitter(r) => bf.column_mut(j).copy_from(&delayed.column(r)),
            }
            bf.column_mut(j).scale_mut(bound);
        }
        // The sector columns `u_i` (unnormalized: their constraint is homogeneous).
        if self.sector.is_some() {
            for i in 0..self.axis.n {
                bf[(self.axis.n + i, columns.len() + i)] = 1.0;
            }
        }
        Some(bf)
    }
}

fn dense_triplets(m: &DMatrix<f64>, row0: usize, col0: usize) -> Vec<(usize, usize, f64)> {
    let mut t = Vec::new();
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            if m[(i, j)] != 0.0 {
                t.push((row0 + i, col0 + j, m[(i, j)]));
            }
        }
    }
    t
}

/// `P̃ = P + e^{−αh} diag(0, S, 3S, …)/h`: `V ≥ zᵀP̃z`.
pub(super) fn lower_form(f: &Functional, setting: &Setting) -> Result<Expr, LmiError> {
    let (nx, mi) = (setting.axis.dim(), setting.axis.c.nrows());
    let h = setting.axis.tau;
    let nz = nx + setting.order * mi;
    let weight = (-setting.alpha * h).exp();
    let mut pos = f.p.clone();
    for k in 0..setting.order {
        let pick = SparseMatrix::from_triplets(mi, nz, (0..mi).map(|i| (i, nx + k * mi + i, 1.0)));
        pos = pos.add(&f.s.expr().congruence(pick)?.scale(weight * (2 * k + 1) as f64 / h))?;
    }
    Ok(pos)
}

/// The vertex LMI `[[Ψ, XᵀR], [RX, −R]]` at basis value `phi` (module docs).
fn vertex_lmi(f: &Functional, setting: &Setting, phi: &[f64], lambdas: Option<&[Scalar]>) -> Result<Expr, LmiError> {
    let axis = setting.axis;
    let (nx, mi) = (axis.dim(), axis.c.nrows());
    let h = axis.tau;
    let sel = Selectors::new(&axis.frozen(phi), setting.order, h);
    let cols = nx + (setting.order + 1) * mi;
    let q = setting.input_columns();
    let bf = setting.scaled_inputs(phi);
    let bf_t = bf.as_ref().map(|b| dense_triplets(b, 0, cols)).unwrap_or_default();
    let cbf_t = bf.as_ref().map(|b| dense_triplets(&(&axis.c * b), 0, cols)).unwrap_or_default();
    let g = widen(&sel.g, q);
    let fmat = widen_with(&sel.f, q, bf_t);
    let (pe, se, re) = (&f.p, f.s.expr(), f.r.expr());
    let decay = (-setting.alpha * h).exp();
    let mut psi = pe.sandwich(g.transpose(), &fmat)?.he()?;
    if setting.alpha > 0.0 {
        psi = psi.add(&pe.congruence(&g)?.scale(setting.alpha))?;
    }
    psi = psi.add(&se.congruence(widen(&sel.e_y, q))?)?;
    psi = psi.sub(&se.congruence(widen(&sel.e_h, q))?.scale(decay))?;
    for (k, e) in sel.e_hat.iter().enumerate() {
        psi = psi.sub(&re.congruence(widen(e, q))?.scale(decay * (2 * k + 1) as f64))?;
    }
    for (j, lambda) in lambdas.unwrap_or_default().iter().enumerate() {
        let e = SparseMatrix::from_triplets(cols + q, cols + q, [(cols + j, cols + j, 1.0)]);
        psi = psi.sub(&lambda.expr().kron_right(&e))?;
    }
    // The sector terms `+ μ_i γ² e_v,i²` (`e_v,i` is entry `n + i` of `ζ = [x; …]`); the
    // `− μ_i u_i²` is the loop above on the sector columns.
    if let (Some(radius), Some(lambdas)) = (setting.sector, lambdas) {
        let first = setting.bounded_columns();
        for (i, mu) in lambdas.iter().skip(first).enumerate() {
            let k = axis.n + i;
            let e = SparseMatrix::from_triplets(cols + q, cols + q, [(k, k, radius * radius)]);
            psi = psi.add(&mu.expr().kron_right(&e))?;
        }
    }
    let x = widen_with(&sel.f0_y, q, cbf_t).scaled(h);
    let xt_r = re.left_mul(x.transpose())?;
    let rx = xt_r.transpose();
    let neg_r = re.neg();
    Expr::block(&[&[Some(&psi), Some(&xt_r)], &[Some(&rx), Some(&neg_r)]])
}

/// Adds the functional's unknowns and its LMIs at every vertex of `basis` ([`Form::Full`]) or at
/// one vertex per orbit ([`Form::Symmetric`]).
pub(super) fn add_functional(
    pb: &mut Problem,
    setting: &Setting,
    basis: &BasisBox,
    lambdas: Option<&[Scalar]>,
) -> Result<Functional, LkfError> {
    let (nx, mi) = (setting.axis.dim(), setting.axis.c.nrows());
    let nz = nx + setting.order * mi;
    let classes = sign_classes(setting, basis);
    let mut p = Expr::zeros(nz, nz);
    let mut p_blocks = Vec::new();
    for (c, idx) in classes.iter().enumerate() {
        let block = if classes.len() == 1 { pb.symmetric("P", nz) } else { pb.symmetric(&format!("P{c}"), idx.len()) };
        p = if classes.len() == 1 { block.expr() } else { p.add(&block.expr().congruence(picker(idx, nz))?)? };
        p_blocks.push(block);
    }
    let f = Functional { p, p_blocks, classes, s: pb.symmetric("S", mi), r: pb.symmetric("R", mi) };
    let vertices = if setting.form == Form::Full { basis.vertices() } else { basis.orbit_vertices() };
    for (v, phi) in vertices.iter().enumerate() {
        pb.negative_definite(&format!("dV/dt+aV at vertex {v}"), vertex_lmi(&f, setting, phi, lambdas)?, setting.margin)?;
    }
    // With inputs, the bound's corner LMIs `[[P̃, c], [cᵀ, t]] ⪰ εI` contain `P̃ ⪰ εI`.
    if setting.inputs.is_none() {
        let lower = lower_form(&f, setting)?;
        if f.classes.len() == 1 {
            pb.positive_definite("V>0", lower, setting.margin)?;
        } else {
            // P̃ is block-diagonal over the classes: positive exactly when every block is.
            for (c, idx) in f.classes.iter().enumerate() {
                pb.positive_definite(&format!("V>0 block {c}"), lower.congruence(picker(idx, nz).transpose())?, setting.margin)?;
            }
        }
    }
    pb.positive_definite("S", f.s.expr(), setting.margin)?;
    pb.positive_definite("R", f.r.expr(), setting.margin)?;
    Ok(f)
}

/// The point of `from` (a [`Form::Symmetric`] problem) as a point of `to` (the same problem in
/// [`Form::Full`]): the same `t`, multipliers, `S`, `R`, and `P`'s value.
fn lift(from: &Posed, solution: &Solution, to: &Posed) -> Vec<f64> {
    let mut x = vec![0.0; to.pb.num_unknowns()];
    let mut put = |var: &SymMatrixVar, value: &DMatrix<f64>| {
        for j in 0..var.size() {
            for i in 0..=j {
                x[var.index(i, j)] = value[(i, j)];
            }
        }
    };
    put(&to.f.p_blocks[0], &solution.value(&from.f.p));
    put(&to.f.s, &solution.symmetric(&from.f.s));
    put(&to.f.r, &solution.symmetric(&from.f.r));
    if let (Some(a), Some(b)) = (from.t, to.t) {
        x[b.index()] = solution.scalar(a);
    }
    if let (Some(from_l), Some(to_l)) = (&from.lambdas, &to.lambdas) {
        for (a, b) in from_l.iter().zip(to_l) {
            x[b.index()] = solution.scalar(*a);
        }
    }
    x
}

/// Solves the problem `build` poses: in `setting.form` = [`Form::Symmetric`] (on a box with a
/// symmetric side) the reduced problem is solved and its point, lifted, is checked on the full
/// form's own LMIs, so the returned solution is always the full form's (`Posed`) — except
/// without a point (infeasible), when it is the reduced solve's, with no LMI reports. A lifted
/// point that fails the full check is replaced by a solve of the full form.
pub(super) fn solve_posed(
    setting: &Setting,
    basis: &BasisBox,
    build: impl Fn(&Setting) -> Result<Posed, LkfError>,
    solver: &SolverSettings,
) -> Result<(Posed, Solution), LkfError> {
    let full_setting = Setting { form: Form::Full, ..*setting };
    let full = build(&full_setting)?;
    if setting.form == Form::Full || !reducible(basis) {
        let solution = full.pb.solve(solver)?;
        return Ok((full, solution));
    }
    let reduced = build(setting)?;
    let solution = reduced.pb.solve(solver)?;
    if !solution.status.has_point() {
        return Ok((full, solution));
    }
    let x = lift(&reduced, &solution, &full);
    let checked = full.pb.check_point(x, &solution, &solver.verify)?;
    if checked.certified() {
        return Ok((full, checked));
    }
    // The lifted point missed a full-form LMI (the solver's tolerance, not the symmetry): the
    // full form itself, as before the reduction.
    let solution = full.pb.solve(solver)?;
    Ok((full, solution))
}
