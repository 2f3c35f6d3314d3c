//! Robust Bessel–Legendre certificates of the augmented loop (53) of one axis: exponential
//! stability of the unforced loop for every φ(t) in a box, and an invariant set of the
//! functional under the bounded inputs `w`, `δ` that bounds the tracking error
//! (docs/adaptive.md#the-certificate).
//!
//! The functional is [`crate::lkf`]'s factored one with exponential weights,
//! `V = zᵀPz + ∫_{t−h}^t e^{α(s−t)} yᵀSy ds + h ∫_{−h}^0 ∫_{t+θ}^t e^{α(s−t)} ẏᵀRẏ ds dθ`, so that
//! `V̇ + αV ≤ ζ_dᵀ Ψ ζ_d + h² ẏᵀRẏ` with `ζ_d = [ζ; d̂]` and
//!
//! `Ψ = He(ĜᵀPF̂) + αĜᵀPĜ + e_yᵀSe_y − e^{−αh}(e_hᵀSe_h + Σ_k (2k+1) Ê_kᵀRÊ_k) − diag(0, λ_a, λ_δ)`
//!
//! (the Bessel–Legendre inequality applied to the weighted integral, whose weight is at least
//! `e^{−αh}`). `ẏ = C ẋ` contains `C A(φ)`, so `h² ẏᵀRẏ` is quadratic in φ; its Schur complement
//!
//! `[[Ψ, XᵀR], [RX, −R]] ⪯ −εI`,  `X = h [C F_0, C B_f]`,
//!
//! is affine in φ, hence holds on the whole box when it holds at the vertices. The inputs are
//! normalized, `d̂ = [a0 / ā; δ / δ̄]` with `|a0| ≤ ā`, `|δ| ≤ δ̄`; with `λ_a + λ_δ ≤ α` the
//! inequality gives `V̇ ≤ −α(V − 1)`, so `V(t) ≤ 1 + (V(0) − 1)e^{−αt}` and `lim sup V ≤ 1`. As
//! `V ≥ zᵀP̃z`, `P̃ = P + e^{−αh} diag(0, S, 3S, …)/h`, every output `cᵀz` satisfies
//! `lim sup |cᵀz|² ≤ cᵀP̃⁻¹c`, which `[[P̃, c], [cᵀ, t]] ⪰ 0` bounds by `t`.
//!
//! Without inputs and with `α = 0`, the same LMI with margin `ε` is the robust stability
//! certificate (`V̇ ≤ −ε|ζ|²` for every φ in the box, any variation in time).

use std::time::Instant;

use lmi::{Expr, LmiError, Problem, Relation, Scalar, Solution, SolverSettings, SparseMatrix, Status, SymMatrixVar};
use nalgebra::DMatrix;
use serde::Serialize;

use super::system::{AugmentedAxis, BasisBox};
use crate::lkf::{widen, widen_with};
use crate::lkf::{LkfError, Selectors};

/// Margin ε of the robust stability LMIs (homogeneous, so ε only fixes the scale).
pub const STABILITY_MARGIN: f64 = 1e-3;
/// Margin ε of the bound LMIs (not homogeneous: kept small, and reported).
pub const BOUND_MARGIN: f64 = 1e-8;
/// Relative increases of the bound `t` tried, in order, until the fixed-`t` LMI verifies (when the
/// search's own point does not).
const BACKOFFS: [f64; 3] = [1e-3, 1e-2, 1e-1];

/// The inputs' bounds on one axis: `|a0(t)| ≤ a_max`, `|δ(t)| ≤ delta_max`, and on every
/// vehicle's residual acceleration `|Δ_i(t)| ≤ residual_max` (the real vehicle's departure from
/// the double integrator, docs/robustness.md; 0 for the nominal loop).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct InputBounds {
    /// The bound on the target's acceleration `|a0(t)|` [m/s²].
    pub a_max: f64,
    /// The bound on the delayed-target term `|δ(t)|` of the update law.
    pub delta_max: f64,
    /// The bound on every vehicle's residual acceleration `|Δ_i(t)|` [m/s²] (not serialized when 0).
    #[serde(skip_serializing_if = "is_zero")]
    pub residual_max: f64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

impl InputBounds {
    /// No input at all: the unforced loop, whose verified exponential stability alone gives
    /// the ultimate bound 0 (no bound LMI is posed for it).
    pub fn is_zero(&self) -> bool {
        self.a_max == 0.0 && self.delta_max == 0.0 && self.residual_max == 0.0
    }

    /// The nominal loop's inputs: the target's acceleration and the delayed-target term.
    pub fn nominal(a_max: f64, delta_max: f64) -> InputBounds {
        InputBounds { a_max, delta_max, residual_max: 0.0 }
    }

    /// Every bound divided by `s`.
    fn divided(self, s: f64) -> InputBounds {
        InputBounds { a_max: self.a_max / s, delta_max: self.delta_max / s, residual_max: self.residual_max / s }
    }

    /// The bound of each input column of `B_f` on a loop of `n` vehicles: `a0`, `δ`, then one
    /// residual per vehicle when `residual_max > 0`.
    fn column_bounds(self, n: usize) -> Vec<f64> {
        let mut b = vec![self.a_max, self.delta_max];
        if self.residual_max > 0.0 {
            b.extend(std::iter::repeat_n(self.residual_max, n));
        }
        b
    }
}

/// How the LMIs are posed (docs/adaptive.md#symmetry).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Form {
    /// A free `P` and the vertex LMI at every vertex of the box.
    Full,
    /// `P` block-diagonal over the sign classes of the box's symmetric sides and the vertex LMI
    /// at one vertex per orbit of their sign flips ([`BasisBox::orbit_vertices`]): the same
    /// optimum as [`Form::Full`] (every flip `φ_k → −φ_k` is a symmetry of the loop), with fewer
    /// and smaller blocks. Its point is lifted to the full form and checked there: the
    /// certificate is always the full form's.
    Symmetric,
}

/// The unknowns of the robust functional: `P = Σ_c Π_cᵀ P_c Π_c` over the sign classes `c`
/// (one class, a free `P`, in [`Form::Full`]).
struct Functional {
    p: Expr,
    p_blocks: Vec<SymMatrixVar>,
    classes: Vec<Vec<usize>>,
    s: SymMatrixVar,
    r: SymMatrixVar,
}

/// A posed problem and its unknowns.
struct Posed {
    pb: Problem,
    f: Functional,
    t: Option<Scalar>,
    lambdas: Option<Vec<Scalar>>,
}

/// The rows of `I_nz` that pick the entries `idx`.
fn picker(idx: &[usize], nz: usize) -> SparseMatrix {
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
struct Setting<'a> {
    axis: &'a AugmentedAxis,
    order: usize,
    alpha: f64,
    margin: f64,
    /// The input bounds that normalize `B_f`'s columns; `None`: unforced.
    inputs: Option<InputBounds>,
    form: Form,
}

impl Setting<'_> {
    fn input_columns(&self) -> usize {
        self.inputs.map_or(0, |b| b.column_bounds(self.axis.n).len())
    }

    /// `B_f(φ)` with its columns scaled by the input bounds; the residual `Δ_i` enters
    /// `ė_v,i` (row `n + i`) like the target's acceleration, vehicle by vehicle.
    fn scaled_inputs(&self, phi: &[f64]) -> Option<DMatrix<f64>> {
        let bounds = self.inputs?.column_bounds(self.axis.n);
        let target = self.axis.bf.at(phi);
        let mut bf = DMatrix::zeros(target.nrows(), bounds.len());
        bf.columns_mut(0, 2).copy_from(&target);
        for i in 0..bounds.len() - 2 {
            bf[(self.axis.n + i, 2 + i)] = 1.0;
        }
        for (j, b) in bounds.iter().enumerate() {
            bf.column_mut(j).scale_mut(*b);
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
fn lower_form(f: &Functional, setting: &Setting) -> Result<Expr, LmiError> {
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
    let x = widen_with(&sel.f0_y, q, cbf_t).scaled(h);
    let xt_r = re.left_mul(x.transpose())?;
    let rx = xt_r.transpose();
    let neg_r = re.neg();
    Expr::block(&[&[Some(&psi), Some(&xt_r)], &[Some(&rx), Some(&neg_r)]])
}

/// Adds the functional's unknowns and its LMIs at every vertex of `basis` ([`Form::Full`]) or at
/// one vertex per orbit ([`Form::Symmetric`]).
fn add_functional(pb: &mut Problem, setting: &Setting, basis: &BasisBox, lambdas: Option<&[Scalar]>) -> Result<Functional, LkfError> {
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
fn solve_posed(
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

/// One robust stability solve of the unforced loop.
#[derive(Clone, Debug, Serialize)]
pub struct StabilityCheck {
    /// The Bessel–Legendre order `N`.
    pub order: usize,
    /// The loop's delay τ \[s\].
    pub tau: f64,
    /// How many vertices φ's box has (a degenerate side counted once).
    pub vertices: usize,
    /// The LMI margin ε ([`STABILITY_MARGIN`]).
    pub margin: f64,
    /// True exactly when the `lmi` crate's independent check accepted the point.
    pub certified: bool,
    /// Smallest proved margin over the LMIs (NaN without a point).
    pub worst_margin: f64,
    /// Every LMI as checked at the returned point (empty without a point).
    pub conditions: Vec<crate::report::Condition>,
    /// Wall-clock time of the solve(s) and the check \[s\].
    pub seconds: f64,
}

/// Robust exponential stability of the unforced loop (53) at its delay for every φ(t) in `basis`
/// (solved in [`Form::Symmetric`], checked in full).
pub fn check_stability(axis: &AugmentedAxis, basis: &BasisBox, order: usize, solver: &SolverSettings) -> Result<StabilityCheck, LkfError> {
    check_stability_in(axis, basis, order, Form::Symmetric, solver)
}

/// [`check_stability`] solved in `form`.
pub fn check_stability_in(
    axis: &AugmentedAxis,
    basis: &BasisBox,
    order: usize,
    form: Form,
    solver: &SolverSettings,
) -> Result<StabilityCheck, LkfError> {
    validate(axis, basis)?;
    let t0 = Instant::now();
    let setting = Setting { axis, order, alpha: 0.0, margin: STABILITY_MARGIN, inputs: None, form };
    let build = |setting: &Setting| -> Result<Posed, LkfError> {
        let mut pb = Problem::new();
        let f = add_functional(&mut pb, setting, basis, None)?;
        Ok(Posed { pb, f, t: None, lambdas: None })
    };
    let (_, solution) = solve_posed(&setting, basis, build, solver)?;
    Ok(StabilityCheck {
        order,
        tau: axis.tau,
        vertices: basis.vertices().len(),
        margin: STABILITY_MARGIN,
        certified: solution.certified(),
        worst_margin: worst_margin(&solution),
        conditions: solution.lmis.iter().map(crate::report::Condition::from_lmi).collect(),
        seconds: t0.elapsed().as_secs_f64(),
    })
}

fn worst_margin(solution: &Solution) -> f64 {
    if solution.lmis.is_empty() {
        f64::NAN
    } else {
        solution.worst_margin()
    }
}

fn validate(axis: &AugmentedAxis, basis: &BasisBox) -> Result<(), LkfError> {
    if !(axis.tau.is_finite() && axis.tau > 0.0) {
        return Err(LkfError::InvalidDelay(axis.tau));
    }
    if axis.c.nrows() == 0 || basis.lower.len() != axis.m || basis.upper.len() != axis.m {
        return Err(LkfError::FactorShapes {
            a: (axis.dim(), axis.dim()),
            bd: (axis.dim(), axis.c.nrows()),
            c: (axis.c.nrows(), axis.dim()),
        });
    }
    Ok(())
}

/// How a bound's point was verified.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verification {
    /// The search's own solve at the best α (stopped at a relative gap of [`SEARCH_GAP_REL`],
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
    /// The LMI margin ε ([`BOUND_MARGIN`]).
    pub margin: f64,
    /// SDP solves of this axis's bound (search and verification; 0 when transferred).
    pub solves: usize,
    /// Which point passed the independent check.
    pub verified_by: Verification,
    /// For [`Verification::FixedT`]: the relative increase of `t` that verified.
    pub backoff: Option<f64>,
    #[serde(skip)]
    witness: Witness,
}

/// The verified point behind a bound and how to pose its problem again (for
/// [`transfer_bound`]).
#[derive(Clone, Debug)]
struct Witness {
    /// The LMIs were posed for the real inputs divided by this.
    multiplier: f64,
    /// The input norm at which this axis's bound LMI has `t ≈ 1` (see [`T_WINDOW`]).
    unit: f64,
    fixed_t: Option<f64>,
    solution: Solution,
    /// The functional's matrices at the verified point (normalized units).
    values: FunctionalValues,
}

/// `P̃` (the lower form, `V ≥ zᵀP̃z`), `P` and `S` at a verified point, and what `z` is made of.
#[derive(Clone, Debug)]
struct FunctionalValues {
    lower: DMatrix<f64>,
    p: DMatrix<f64>,
    s: DMatrix<f64>,
    /// `y = C x`.
    c: DMatrix<f64>,
    h: f64,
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
    fn initial_level(&self, x0: &[f64], m: f64) -> f64 {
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

    fn peak(&self, g: &[f64], level: f64, multiplier: f64) -> Option<f64> {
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
    fn scaled(self, factor: f64, inputs: InputBounds) -> AxisBound {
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

    fn with_unit(self, unit: f64) -> AxisBound {
        AxisBound { witness: Witness { unit, ..self.witness }, ..self }
    }
}

/// The bound LMI at decay rate `alpha`: `t` minimized when `fixed_t` is `None`, else fixed.
///
/// In [`Form::Symmetric`], `P̃` is block-diagonal over the sign classes and the positions lie in
/// class 0, so each corner LMI is posed on class 0's block, and the other blocks are
/// `P̃_c ⪰ εI` (the same condition, as a block-diagonal matrix is positive exactly when its
/// blocks are).
fn bound_problem(setting: &Setting, basis: &BasisBox, fixed_t: Option<f64>) -> Result<Posed, LkfError> {
    let mut pb = Problem::new();
    let t = if fixed_t.is_none() { Some(pb.scalar("t")) } else { None };
    // One S-procedure multiplier per input column: V̇ + αV − Σ λ_j d_j² ≤ 0 with |d_j| ≤ 1 and
    // Σ λ_j ≤ α gives V̇ ≤ −α (V − 1).
    let names: Vec<String> = (0..setting.input_columns())
        .map(|j| match j {
            0 => "lambda_a".to_string(),
            1 => "lambda_delta".to_string(),
            j => format!("lambda_residual{}", j - 2),
        })
        .collect();
    let lambdas: Vec<Scalar> = names.iter().map(|name| pb.scalar(name)).collect();
    let f = add_functional(&mut pb, setting, basis, Some(&lambdas))?;
    let mut sum = Expr::scalar_constant(0.0);
    for (lambda, name) in lambdas.iter().zip(&names) {
        pb.bound(&format!("{name} >= 0"), lambda.expr(), Relation::Ge, 0.0)?;
        sum = sum.add(&lambda.expr())?;
    }
    pb.bound("sum of lambdas <= alpha", sum, Relation::Le, setting.alpha)?;
    let mut lower = lower_form(&f, setting)?;
    if f.classes.len() > 1 {
        let nz = lower.nrows();
        for (c, idx) in f.classes.iter().enumerate().skip(1) {
            pb.positive_definite(&format!("V>0 block {c}"), lower.congruence(picker(idx, nz).transpose())?, BOUND_MARGIN)?;
        }
        // Class 0 lists the positions first (entries 0..n of z, in order).
        lower = lower.congruence(picker(&f.classes[0], nz).transpose())?;
    }
    let nz = lower.nrows();
    let n = setting.axis.n;
    for i in 0..n {
        let c = SparseMatrix::from_triplets(nz, 1, [(i, 0, 1.0)]);
        let corner = match (t, fixed_t) {
            (Some(t), _) => t.expr(),
            (None, Some(value)) => Expr::scalar_constant(value),
            (None, None) => unreachable!("t is either a variable or fixed"),
        };
        let col = Expr::constant(c);
        let row = col.transpose();
        let block = Expr::block(&[&[Some(&lower), Some(&col)], &[Some(&row), Some(&corner)]])?;
        pb.positive_definite(&format!("bound e_p{i}"), block, BOUND_MARGIN)?;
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
fn certified_bound(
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
        // Each position bound is at most √t by the verified corner LMIs; report the tighter value.
        position: position.into_iter().map(|b| b.min(corner.sqrt())).collect(),
        velocity,
        margin: BOUND_MARGIN,
        solves: 1,
        verified_by: if fixed_t.is_some() { Verification::FixedT } else { Verification::SearchPoint },
        backoff: None,
        witness: Witness {
            multiplier: 1.0,
            unit: input_norm(setting.inputs.expect("a bound setting has inputs")).unwrap_or(1.0),
            fixed_t,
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

/// One solve of the bound LMI: the value of `t` it reached (`None` when the solve did not
/// converge and its point did not verify: a stalled solve's objective can lie below the
/// optimum) and the bound its point proves, when the independent check accepts it.
struct Attempt {
    t: Option<f64>,
    bound: Option<AxisBound>,
}

fn attempt(setting: &Setting, basis: &BasisBox, fixed_t: Option<f64>, solver: &SolverSettings) -> Result<Attempt, LkfError> {
    let (posed, solution) = solve_posed(setting, basis, |s| bound_problem(s, basis, fixed_t), solver)?;
    if !solution.status.has_point() {
        return Ok(Attempt { t: None, bound: None });
    }
    let (f, t) = (&posed.f, posed.t);
    let bound = if solution.certified() { certified_bound(setting, f, &solution, t, fixed_t)? } else { None };
    let converged = matches!(solution.status, Status::Solved | Status::AlmostSolved) || bound.is_some();
    let value = fixed_t.or(t.map(|t| solution.scalar(t)));
    Ok(Attempt { t: value.filter(|v| converged && v.is_finite() && *v > 0.0), bound })
}

/// Relative duality gap and feasibility tolerance at which the search's solves stop: the search
/// needs `t` to a few digits, and a point short of the optimum is strictly inside the feasible
/// set, where the independent check (margin [`BOUND_MARGIN`]) usually accepts it without a
/// second solve. Measured on Example 2 (path-end, order 1): 20 instead of 26 iterations, and 8
/// of 10 search points verified instead of 3. These tolerances are relative only for `t` of
/// order 1 (see [`T_WINDOW`]).
pub const SEARCH_GAP_REL: f64 = 1e-4;
/// See [`SEARCH_GAP_REL`].
pub const SEARCH_FEAS: f64 = 1e-6;

fn search_solver(solver: &SolverSettings) -> SolverSettings {
    SolverSettings { tol_gap_rel: solver.tol_gap_rel.max(SEARCH_GAP_REL), tol_feas: solver.tol_feas.max(SEARCH_FEAS), ..solver.clone() }
}

/// The range of the bound LMI's optimum `t` that a search solve accepts; outside it the solve is
/// repeated once with the inputs rescaled for `t ≈ 1`.
///
/// The loop is linear (`x` is a trajectory for the inputs `d` exactly when `x/s` is one for
/// `d/s`), so the LMI is posed for the inputs scaled to a norm `u` and the bounds are multiplied
/// back; its optimum `t` grows as `u²`. Clarabel solves it well only for `t` of order 1: its
/// stopping test divides the duality gap by `max(1, |objective|)`, so below 1 the relative gap
/// tolerance acts as an absolute one, and a search solve stopped at `t ≈ 0.02` (path-all with
/// the inputs at norm 0.2) 16 % above the optimum `t` — 7 % on the bound — while its dual
/// residual was still within the loose [`SEARCH_FEAS`] and its dual objective no lower bound;
/// above about 30 the solves stall. `u` starts from a first guess (`unit_norm_estimate`) and is corrected
/// after every solve to `u/√t`.
pub const T_WINDOW: (f64, f64) = (0.3, 3.0);
/// The range `u` is kept in.
const UNIT_RANGE: (f64, f64) = (1e-4, 1e4);

/// A first guess of the input norm `u` at which the bound LMI's optimum is `t ≈ 1` at decay rate
/// `alpha`: measured on Example 2 (all shipped topologies, α near the loop's decay rate σ), the
/// position bound is 0.19–0.59 times `|d|/σ²`, so `u = α²/0.6` puts `t` in about 0.1–1, where the
/// solves converge (those below [`T_WINDOW`] are repeated at the corrected norm).
fn unit_norm_estimate(alpha: f64) -> f64 {
    let u = alpha * alpha / 0.6;
    if u.is_finite() {
        u.clamp(UNIT_RANGE.0, UNIT_RANGE.1)
    } else {
        1.0
    }
}

/// Verifies a bound near the solver's optimum `t_opt`: the LMI with `t` fixed slightly above it
/// is solved for a well-centred point, which the `lmi` crate's check must accept. The LMI is
/// posed for the inputs divided by `s = √t_opt` (its optimum is then `t ≈ 1`, see [`T_WINDOW`]),
/// and the bounds it proves are multiplied by `s`.
fn verified_bound(setting: &Setting, basis: &BasisBox, t_opt: f64, solver: &SolverSettings) -> Result<Option<AxisBound>, LkfError> {
    let inputs = setting.inputs.expect("a bound setting has inputs");
    let scale = t_opt.sqrt();
    let normalized = inputs.divided(scale);
    let setting = Setting { inputs: Some(normalized), ..*setting };
    for (k, backoff) in BACKOFFS.iter().enumerate() {
        if let Some(b) = attempt(&setting, basis, Some(1.0 + backoff), solver)?.bound {
            return Ok(Some(AxisBound { solves: k + 1, backoff: Some(*backoff), ..b.scaled(scale, inputs) }));
        }
    }
    Ok(None)
}

/// `|d|` when the inputs can be bounded (finite and not both 0), else `None`.
fn input_norm(inputs: InputBounds) -> Option<f64> {
    Some(inputs.a_max.hypot(inputs.delta_max).hypot(inputs.residual_max)).filter(|n| n.is_finite() && *n > 0.0)
}

/// A solve of the bound LMI (with `search`'s settings) for the real inputs of `setting`, posed
/// for the inputs scaled to norm `*unit` and once more at the corrected norm when its `t` lands
/// outside [`T_WINDOW`]; `*unit` is left at the norm for `t ≈ 1`. The attempt is in real units
/// (`t` times the scale squared, the bound multiplied back); also returns the solves used.
fn scaled_attempt(setting: &Setting, basis: &BasisBox, unit: &mut f64, search: &SolverSettings) -> Result<(Attempt, usize), LkfError> {
    let inputs = setting.inputs.expect("a bound setting has inputs");
    let Some(norm) = input_norm(inputs) else { return Ok((Attempt { t: None, bound: None }, 0)) };
    let mut solves = 0;
    // The first solve's result, kept when the re-solve at the corrected scale fails.
    let mut first: Option<Attempt> = None;
    loop {
        let scale = norm / *unit;
        let posed = inputs.divided(scale);
        let a = attempt(&Setting { inputs: Some(posed), ..*setting }, basis, None, search)?;
        solves += 1;
        let Some(t) = a.t else { return Ok((first.unwrap_or(a), solves)) };
        *unit = (*unit / t.sqrt()).clamp(UNIT_RANGE.0, UNIT_RANGE.1);
        let real = Attempt { t: Some(t * scale * scale), bound: a.bound.map(|b| b.scaled(scale, inputs).with_unit(*unit)) };
        if solves >= 2 || (T_WINDOW.0..=T_WINDOW.1).contains(&t) {
            return Ok((real, solves));
        }
        first = Some(real);
    }
}

/// The smallest certified position bound at decay rate `alpha` (`None` when no point verified;
/// solved in [`Form::Symmetric`], checked in full).
pub fn bound_at_alpha(
    axis: &AugmentedAxis,
    basis: &BasisBox,
    inputs: InputBounds,
    order: usize,
    alpha: f64,
    solver: &SolverSettings,
) -> Result<Option<AxisBound>, LkfError> {
    bound_at_alpha_in(axis, basis, inputs, order, alpha, BoundOptions::default(), solver)
}

/// How a bound is solved: [`bound_at_alpha`] uses `Form::Symmetric` and the search tolerances.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BoundOptions {
    /// How the LMIs are posed.
    pub form: Form,
    /// Stop at [`SEARCH_GAP_REL`] / [`SEARCH_FEAS`] when the solver's own tolerances are
    /// tighter (`false`: the solver's settings as given, e.g. a reference solve).
    pub search_tolerances: bool,
}

impl Default for BoundOptions {
    fn default() -> Self {
        BoundOptions { form: Form::Symmetric, search_tolerances: true }
    }
}

/// [`bound_at_alpha`] with `options`.
pub fn bound_at_alpha_in(
    axis: &AugmentedAxis,
    basis: &BasisBox,
    inputs: InputBounds,
    order: usize,
    alpha: f64,
    options: BoundOptions,
    solver: &SolverSettings,
) -> Result<Option<AxisBound>, LkfError> {
    let search = if options.search_tolerances { search_solver(solver) } else { solver.clone() };
    let setting = Setting { axis, order, alpha, margin: BOUND_MARGIN, inputs: Some(inputs), form: options.form };
    scaled_bound(&setting, basis, unit_norm_estimate(alpha), &search, solver)
}

/// The bound of another axis's loop `like` carried to `axis` at its order and decay rate, with
/// its input scaling as the first guess (for a twin axis: the same loop, other inputs).
pub fn bound_at_alpha_like(
    like: &AxisBound,
    axis: &AugmentedAxis,
    basis: &BasisBox,
    inputs: InputBounds,
    solver: &SolverSettings,
) -> Result<Option<AxisBound>, LkfError> {
    let setting = Setting { axis, order: like.order, alpha: like.alpha, margin: BOUND_MARGIN, inputs: Some(inputs), form: Form::Symmetric };
    scaled_bound(&setting, basis, like.witness.unit, &search_solver(solver), solver)
}

/// One bound at `setting` (real inputs): a solve with `search`'s tolerances from the input
/// scaling `unit`, verified at its own point or else by [`verified_bound`].
fn scaled_bound(
    setting: &Setting,
    basis: &BasisBox,
    mut unit: f64,
    search: &SolverSettings,
    solver: &SolverSettings,
) -> Result<Option<AxisBound>, LkfError> {
    validate(setting.axis, basis)?;
    if setting.inputs.and_then(input_norm).is_none() {
        // No input (or an unbounded one): nothing for an invariant set to bound.
        return Ok(None);
    }
    let (first, solves) = scaled_attempt(setting, basis, &mut unit, search)?;
    match (first.bound, first.t) {
        (Some(b), _) => Ok(Some(AxisBound { solves, ..b })),
        (None, Some(t_opt)) => {
            Ok(verified_bound(setting, basis, t_opt, solver)?.map(|b| AxisBound { solves: b.solves + solves, ..b.with_unit(unit) }))
        }
        (None, None) => Ok(None),
    }
}

/// Another axis's certificate carried over: when the two axes' loops have the same matrices and
/// box and their inputs are proportional (to 1e-9), this axis's normalized LMIs are the other's
/// up to rounding, so the other's point is checked independently on this axis's own LMIs and,
/// if it passes, proves the other's bounds times the inputs' ratio. `None` when the inputs are
/// not proportional or the check fails (then solve this axis).
pub fn transfer_bound(
    from: &AxisBound,
    axis: &AugmentedAxis,
    basis: &BasisBox,
    inputs: InputBounds,
    solver: &SolverSettings,
) -> Result<Option<AxisBound>, LkfError> {
    validate(axis, basis)?;
    let (x, y) = (from.inputs, inputs);
    let (vx, vy) = ([x.a_max, x.delta_max, x.residual_max], [y.a_max, y.delta_max, y.residual_max]);
    let (norm_x, norm_y) = (input_norm(x).unwrap_or(0.0), input_norm(y).unwrap_or(f64::INFINITY));
    let cross = (0..3).flat_map(|i| (0..3).map(move |j| (i, j))).map(|(i, j)| (vy[i] * vx[j] - vy[j] * vx[i]).abs()).fold(0.0, f64::max);
    if !(norm_x > 0.0 && norm_y.is_finite() && norm_y > 0.0 && cross <= 1e-9 * norm_x * norm_y) {
        return Ok(None);
    }
    let w = &from.witness;
    let multiplier = w.multiplier * norm_y / norm_x;
    let problem_inputs = y.divided(multiplier);
    let setting =
        Setting { axis, order: from.order, alpha: from.alpha, margin: BOUND_MARGIN, inputs: Some(problem_inputs), form: Form::Full };
    let Posed { pb, f, t, .. } = bound_problem(&setting, basis, w.fixed_t)?;
    if pb.num_unknowns() != w.solution.point().len() {
        return Ok(None);
    }
    let solution = pb.check_point(w.solution.point().to_vec(), &w.solution, &solver.verify)?;
    if !solution.certified() {
        return Ok(None);
    }
    Ok(certified_bound(&setting, &f, &solution, t, w.fixed_t)?.map(|b| AxisBound {
        solves: 0,
        verified_by: Verification::Transferred,
        backoff: from.backoff,
        ..b.scaled(multiplier, inputs)
    }))
}

/// Starting decay rates of the search for the best bound (on `ln α`) without a scale.
pub const ALPHA_START: [f64; 3] = [0.02, 0.2, 2.0];
/// Parabola steps after bracketing from [`ALPHA_START`].
const ALPHA_STEPS: usize = 3;
/// Starting points relative to the loop's decay-rate scale `σ` (`best_bound`'s `scale`): the
/// functional's `V` is quadratic, so `V̇ ≤ −αV` allows `α` up to twice the decay rate, and for a
/// first-order loop the best bound is at `α = σ`; measured on Example 2 (five topologies) the best
/// `α` is 0.7–1.05 `σ` (docs/adaptive.md).
const SCALED_ALPHA_START: [f64; 3] = [0.6, 0.85, 1.2];
/// Parabola steps from a scaled start: the bound is within 2.5 % of its best for `α` within
/// ±25 %, and one parabola through a bracket this narrow lands within a few per cent of the best
/// `α`.
const SCALED_ALPHA_STEPS: usize = 1;
/// Most moves of the starting points to bracket the minimum.
const MAX_BRACKET_MOVES: usize = 4;

/// The best bound over decay rates: a parabolic search of the solver's optimum on `ln α` (a
/// search, not a proof), then the bound at the best `α` verified: the search's own point if it
/// passes the independent check, else a re-solve with `t` fixed slightly above the optimum.
///
/// `scale`: the loop's expected decay rate `σ` (e.g. the nominal loop's exact decay rate, capped
/// by the leakage `ρ1`); the search starts at `SCALED_ALPHA_START` `× σ` and takes
/// `SCALED_ALPHA_STEPS` step. `None`: from [`ALPHA_START`], `ALPHA_STEPS` steps.
pub fn best_bound(
    axis: &AugmentedAxis,
    basis: &BasisBox,
    inputs: InputBounds,
    order: usize,
    scale: Option<f64>,
    solver: &SolverSettings,
) -> Result<Option<AxisBound>, LkfError> {
    validate(axis, basis)?;
    if input_norm(inputs).is_none() {
        return Ok(None);
    }
    let (start, steps) = match scale.filter(|a| a.is_finite() && *a > 0.0) {
        Some(a) => (SCALED_ALPHA_START.map(|k| k * a), SCALED_ALPHA_STEPS),
        None => (ALPHA_START, ALPHA_STEPS),
    };
    searched_bound(axis, basis, inputs, order, start, steps, solver)
}

fn searched_bound(
    axis: &AugmentedAxis,
    basis: &BasisBox,
    inputs: InputBounds,
    order: usize,
    start: [f64; 3],
    steps: usize,
    solver: &SolverSettings,
) -> Result<Option<AxisBound>, LkfError> {
    let setting =
        |ln_alpha: f64| Setting { axis, order, alpha: ln_alpha.exp(), margin: BOUND_MARGIN, inputs: Some(inputs), form: Form::Symmetric };
    let mut seen: Vec<(f64, Option<AxisBound>)> = Vec::new();
    let mut unit = unit_norm_estimate(start[1]);
    let mut solves = 0;
    let search = search_solver(solver);
    let evaluate = |ln_alpha: f64| -> Result<f64, LkfError> {
        let (a, n) = scaled_attempt(&setting(ln_alpha), basis, &mut unit, &search)?;
        solves += n;
        seen.push((ln_alpha, a.bound));
        Ok(a.t.unwrap_or(f64::INFINITY))
    };
    let best = parabolic_minimum(evaluate, start.map(f64::ln), steps)?;
    let Some((ln_alpha, t_opt)) = best else { return Ok(None) };
    match seen.into_iter().find(|(x, _)| *x == ln_alpha).and_then(|(_, b)| b) {
        Some(b) => Ok(Some(AxisBound { solves, ..b })),
        None => {
            Ok(verified_bound(&setting(ln_alpha), basis, t_opt, solver)?
                .map(|b| AxisBound { solves: solves + b.solves, ..b.with_unit(unit) }))
        }
    }
}

/// Successive parabolic interpolation for the minimum of `f` (infinite where infeasible): the
/// three starting points are moved until the middle one is lowest (at most
/// [`MAX_BRACKET_MOVES`] moves, by the outer spacing), then `steps` vertices of the parabola
/// through the best three are evaluated. Returns the best point seen and its value.
fn parabolic_minimum<E>(mut f: impl FnMut(f64) -> Result<f64, E>, start: [f64; 3], steps: usize) -> Result<Option<(f64, f64)>, E> {
    let mut points: Vec<(f64, f64)> = Vec::new();
    for x in start {
        points.push((x, f(x)?));
    }
    for _ in 0..MAX_BRACKET_MOVES {
        points.sort_by(|a, b| a.0.total_cmp(&b.0));
        let best = points.iter().enumerate().min_by(|a, b| a.1 .1.total_cmp(&b.1 .1)).map(|(i, _)| i).unwrap_or(1);
        let (first, last) = (points[0], points[points.len() - 1]);
        let spacing = points[1].0 - first.0;
        let next = match best {
            0 if first.1.is_finite() => first.0 - spacing,
            b if b == points.len() - 1 && last.1.is_finite() => last.0 + spacing,
            // All infeasible, or the lowest point inside: nothing to extend.
            _ => break,
        };
        points.push((next, f(next)?));
    }
    for _ in 0..steps {
        points.sort_by(|a, b| a.0.total_cmp(&b.0));
        let best = points.iter().enumerate().min_by(|a, b| a.1 .1.total_cmp(&b.1 .1)).map(|(i, _)| i).unwrap_or(0);
        if best == 0 || best == points.len() - 1 || !points[best].1.is_finite() {
            break;
        }
        let ((a, fa), (b, fb), (c, fc)) = (points[best - 1], points[best], points[best + 1]);
        let x = if fa.is_finite() && fc.is_finite() {
            let (p, q) = ((b - a) * (fb - fc), (b - c) * (fb - fa));
            let denominator = 2.0 * (p - q);
            if denominator.abs() > 0.0 {
                b - ((b - a) * p - (b - c) * q) / denominator
            } else {
                0.5 * (a + b)
            }
        } else if fa.is_finite() {
            0.5 * (b + c)
        } else {
            0.5 * (a + b)
        };
        // Keep the new point inside the bracket and away from the known ones.
        let x = x.clamp(a + 0.1 * (b - a), c - 0.1 * (c - b));
        if points.iter().any(|p| (p.0 - x).abs() < 1e-3) {
            break;
        }
        points.push((x, f(x)?));
    }
    Ok(points.into_iter().filter(|p| p.1.is_finite()).min_by(|a, b| a.1.total_cmp(&b.1)))
}

#[cfg(test)]
mod tests {
    use super::parabolic_minimum;

    /// The search finds the minimum of a smooth unimodal function from a bracket that misses it,
    /// and of one that is infinite (infeasible) on one side, as the bound is for large α.
    #[test]
    fn parabolic_search_finds_the_minimum() {
        let smooth = |x: f64| Ok::<f64, ()>((x - 1.3).powi(2) + 2.0);
        let (x, f) = parabolic_minimum(smooth, [-4.0, -1.6, 0.7], 3).unwrap().unwrap();
        assert!((x - 1.3).abs() < 1e-2 && (f - 2.0).abs() < 1e-4, "x = {x}, f = {f}");
        let cliff = |x: f64| Ok::<f64, ()>(if x > 0.5 { f64::INFINITY } else { (x + 0.2f64).powi(2) + (x - 0.5).powi(2) * 0.5 });
        let (x, _) = parabolic_minimum(cliff, [-3.0, -1.0, 1.0], 3).unwrap().unwrap();
        // Minimum at x = 1/30 (3x − 0.1 = 0), inside the feasible side.
        assert!((x - 1.0 / 30.0).abs() < 1e-2, "x = {x}");
        let nowhere = |_: f64| Ok::<f64, ()>(f64::INFINITY);
        assert!(parabolic_minimum(nowhere, [-1.0, 0.0, 1.0], 3).unwrap().is_none());
    }
}

/// The cap on `P̃` (for the initial state normalized to norm 1) of [`TransientBound::new`].
pub const TRANSIENT_CAP: f64 = 1e3;

/// A verified invariant set of the unforced loop through one initial state (the state held
/// constant before `t = 0`): `V̇ ≤ 0` at every vertex of the box and `V(0) ≤ 1`, with `V`
/// chosen to make the largest of the given outputs' peaks smallest. The free response of the
/// loop from that state stays in `{V ≤ 1}` (docs/robustness.md#superposition).
#[derive(Clone, Debug)]
pub struct TransientBound {
    /// The Bessel–Legendre order `N`.
    pub order: usize,
    /// The LMI margin ε ([`BOUND_MARGIN`]).
    pub margin: f64,
    /// The initial state was divided by this for the solve (the loop is linear).
    multiplier: f64,
    values: FunctionalValues,
}

impl TransientBound {
    /// The set for `x0` (`[E_p; E_v; Ŵ]`), minimizing `max_k sup |g_kᵀx|`; `None` when no point
    /// passes the independent check.
    pub fn new(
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
            let setting = Setting { axis, order, alpha: 0.0, margin: BOUND_MARGIN, inputs: None, form: Form::Full };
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
        Ok(found.map(|values| TransientBound { order, margin: BOUND_MARGIN, multiplier: scale, values }))
    }

    /// `sup gᵀx` [real units] of the free response.
    pub fn peak(&self, g: &[f64]) -> Option<f64> {
        self.values.peak(g, 1.0, self.multiplier)
    }

    /// `V(0)` of `x0` (real units) in this set's units (at most 1 for its own state, up to the
    /// solver's feasibility tolerance; the independent check held the bound).
    pub fn initial_level(&self, x0: &[f64]) -> f64 {
        self.values.initial_level(x0, self.multiplier)
    }
}
