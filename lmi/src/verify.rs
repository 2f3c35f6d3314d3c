//! Independent verification of a returned point, and of an infeasibility certificate.
//!
//! Nothing here reads Clarabel's `A`/`b`: each constrained matrix `F(x*)` is rebuilt in f64
//! from the user's expression ([`Expr::evaluate`]), symmetrized (the expression was checked
//! symmetric to 1e-12 relative at construction), and its definiteness is proved:
//!
//! * **Dense route** (side ≤ [`VerifySettings::dense_threshold`]): all eigenvalues of
//!   `M = σ F(x*)` with faer; the achieved margin is `λ_min(M) − n·u·‖M‖_F` (u the unit
//!   roundoff), the computed eigenvalue less an allowance for the backward-stable
//!   eigensolver's error, which is at most `p(n)·u·‖M‖₂` with a modest `p`.
//!   When `M`'s diagonal spans orders of magnitude, the same bound is also computed for the
//!   exactly equilibrated `W M W` (`W` diagonal, powers of 2) and mapped back; the better of
//!   the two is reported (`lambda_min_dense_equilibrated`).
//! * **Sparse route** (larger sides): a sparse Cholesky `LLᵀ` (faer, fill-reducing
//!   ordering) of `B = M − m I`. If it completes in floating point, then (Higham, *Accuracy
//!   and Stability of Numerical Algorithms*, Thm 10.5) `B + ΔB = L̂L̂ᵀ` with
//!   `|ΔB| ≤ γ_{n+1}|L̂||L̂ᵀ|`, and `‖|L̂||L̂ᵀ|‖₂ ≤ ‖L̂‖_F² = tr(B + ΔB) ≤ (1+γ_{n+1}) tr B`, so
//!   `λ_min(M) ≥ m − γ_{n+1}(1+γ_{n+1}) tr(B)`, `γ_k = k u/(1 − k u)`. The shift `m` is
//!   first the requested margin, then bisected ([`VerifySettings::cholesky_steps`] steps)
//!   between the best proved bound and `min_i M_ii` (an upper bound on `λ_min`) to report the
//!   largest proved margin. Gershgorin's bound `min_i (M_ii − Σ_{j≠i} |M_ij|)` is the
//!   starting proved bound.
//!
//! An LMI passes if `achieved ≥ requested − margin_tolerance · max(1, max|M_ij|)` and, when
//! the requested margin is positive, `achieved > 0` (so a strict inequality is proved,
//! whatever the tolerance). The tolerance exists because an interior-point method returns
//! points on the boundary `λ_min = ε` only to its own feasibility tolerance (Clarabel's
//! `tol_feas = 1e-8`, relative); the default 1e-7 leaves a factor 10.
//! Assembling `F(x*)` itself rounds at the level `u · Σₖ |xₖ| ‖Cₖ‖`, far below that.

use crate::expr::Expr;
use crate::problem::{Definiteness, Margin, Objective, Problem, Relation};
use crate::sparse::SparseMatrix;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Mat, Side};
use nalgebra::DMatrix;

/// Settings of the independent check.
#[derive(Clone, Debug)]
pub struct VerifySettings {
    /// LMIs with side above this are checked by sparse Cholesky instead of dense eigenvalues.
    pub dense_threshold: usize,
    /// Relative tolerance on the margin (see the module docs).
    pub margin_tolerance: f64,
    /// Relative tolerance on scalar bounds: `a·x + c ≤ rhs` passes if the violation is at most
    /// `bound_tolerance · max(1, |rhs|, |c| + Σ|aₖ xₖ|)`.
    pub bound_tolerance: f64,
    /// Bisection steps of the sparse route after the first factorization.
    pub cholesky_steps: usize,
    /// An infeasibility certificate is accepted if it excludes every point with
    /// `‖x‖₂ <` this radius (see [`InfeasibilityCertificate`]).
    pub infeasibility_radius: f64,
}

impl Default for VerifySettings {
    fn default() -> Self {
        VerifySettings {
            dense_threshold: 1500,
            margin_tolerance: 1e-7,
            bound_tolerance: 1e-7,
            cholesky_steps: 30,
            infeasibility_radius: 1e4,
        }
    }
}

/// How an LMI was checked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CheckMethod {
    /// All eigenvalues by faer, also of the diagonally equilibrated matrix when its diagonal is
    /// badly scaled (side ≤ `dense_threshold`).
    DenseEigenvalues,
    /// Shifted sparse Cholesky factorizations with Higham's roundoff bound (larger sides).
    SparseCholesky,
}

/// The independent check of one LMI at the returned point.
#[derive(Clone, Debug)]
pub struct LmiReport {
    /// Name of the LMI.
    pub name: String,
    /// The sign `σ` it was checked with.
    pub definiteness: Definiteness,
    /// Side of the matrix.
    pub size: usize,
    /// The margin that had to be proved (`ε`, or `min_margin` for the common margin).
    pub requested_margin: f64,
    /// Largest proved `m` with `σ F(x*) ⪰ m I`: `λ_min(F)` for `⪰`, `−λ_max(F)` for `⪯`,
    /// roundoff allowance subtracted (module docs).
    pub achieved_margin: f64,
    /// Absolute tolerance used: `margin_tolerance · max(1, max|F_ij|)`.
    pub tolerance: f64,
    /// `achieved_margin ≥ requested_margin − tolerance`, and `achieved_margin > 0` when the
    /// requested margin is positive (a finite achieved margin is required either way).
    pub passed: bool,
    /// Which route proved `achieved_margin`.
    pub method: CheckMethod,
    /// Cholesky factorizations performed (sparse route).
    pub factorizations: usize,
}

impl LmiReport {
    /// The largest eigenvalue of the matrix written in "≺ 0" form (`F` for `⪯`, `−F` for
    /// `⪰`), as proved: `−achieved_margin`. Negative means definite.
    pub fn max_eig_neg_form(&self) -> f64 {
        -self.achieved_margin
    }
}

/// The check of one scalar bound.
#[derive(Clone, Debug)]
pub struct BoundReport {
    /// Name of the bound.
    pub name: String,
    /// `≤`, `≥` or `=`.
    pub relation: Relation,
    /// The right-hand side.
    pub rhs: f64,
    /// `a·x* + c`.
    pub value: f64,
    /// Violation (0 if satisfied exactly): `max(0, value − rhs)` for `≤`, etc.
    pub violation: f64,
    /// Absolute tolerance used: `bound_tolerance · max(1, |rhs|, |c| + Σ|aₖ xₖ|)`.
    pub tolerance: f64,
    /// `violation ≤ tolerance` (and finite).
    pub passed: bool,
}

const U: f64 = f64::EPSILON / 2.0;

fn gamma(k: usize) -> f64 {
    let ku = k as f64 * U;
    ku / (1.0 - ku)
}

/// `σ · sym(F(x))` for LMI `i`.
fn signed_matrix(e: &Expr, sigma: f64, x: &[f64]) -> SparseMatrix {
    e.evaluate(x).symmetric_part().scaled(sigma)
}

fn dense_faer(m: &SparseMatrix) -> Mat<f64> {
    let mut d = Mat::<f64>::zeros(m.nrows(), m.ncols());
    for (i, j, v) in m.iter() {
        d[(i, j)] = v;
    }
    d
}

/// Smallest eigenvalue of a symmetric matrix by faer, less the roundoff allowance.
pub(crate) fn lambda_min_dense(m: &SparseMatrix) -> f64 {
    let n = m.nrows();
    if n == 0 {
        return f64::INFINITY;
    }
    let d = dense_faer(m);
    // Without converged eigenvalues nothing is proved: NaN fails every margin comparison.
    let Ok(eig) = d.self_adjoint_eigenvalues(Side::Lower) else { return f64::NAN };
    let fro = m.values().iter().map(|v| v * v).sum::<f64>().sqrt();
    eig[0] - n as f64 * U * fro
}

/// The power of 2 nearest to `1/√|d|` (1 for a zero or non-finite `d`): the diagonal
/// equilibration `W` of [`lambda_min_dense_equilibrated`]. Powers of 2 make `W M W` exact in f64.
fn equilibrating_power_of_two(d: f64) -> f64 {
    if d.is_finite() && d != 0.0 {
        (-0.5 * d.abs().log2()).round().exp2()
    } else {
        1.0
    }
}

/// A lower bound on `λ_min(M)` that stays sharp when `M`'s diagonal spans many orders of
/// magnitude (a certificate mapped back from balanced data): the better of
/// [`lambda_min_dense`] on `M` and on `M_W = W M W`, `W` diagonal with powers of 2 so that
/// `M_W`'s diagonal is near ±1 (formed exactly). `M = W⁻¹ M_W W⁻¹ ⪰ λ W⁻²` with `λ` the bound
/// for `M_W`, so `λ_min(M) ≥ λ · min_i W_ii⁻²` when `λ ≥ 0` and `≥ λ · max_i W_ii⁻²` otherwise.
/// The plain bound alone loses `n·u·‖M‖_F`, which for a diagonal ratio of 10¹² exceeds any
/// margin; the equilibrated one loses `n·u·‖M_W‖_F` on the scale of the margin itself.
pub(crate) fn lambda_min_dense_equilibrated(m: &SparseMatrix) -> f64 {
    let plain = lambda_min_dense(m);
    let n = m.nrows();
    let w: Vec<f64> = (0..n).map(|i| equilibrating_power_of_two(m.get(i, i))).collect();
    if w.iter().all(|&v| v == 1.0) {
        return plain;
    }
    let scaled = SparseMatrix::from_triplets(n, n, m.iter().map(|(i, j, v)| (i, j, v * w[i] * w[j])));
    let bound = lambda_min_dense(&scaled);
    let inv_sq = w.iter().map(|v| 1.0 / (v * v));
    let factor = if bound >= 0.0 { inv_sq.fold(f64::INFINITY, f64::min) } else { inv_sq.fold(0.0, f64::max) };
    // NaN (no converged eigenvalues) on either side proves nothing more than the other side.
    match (plain.is_nan(), (bound * factor).is_nan()) {
        (_, true) => plain,
        (true, false) => bound * factor,
        (false, false) => plain.max(bound * factor),
    }
}

/// Whether `M − shift·I` factors by sparse Cholesky; on success the proved lower bound on
/// `λ_min(M)`.
struct ShiftedCholesky {
    n: usize,
    lower: Vec<(usize, usize, f64)>,
    diag_pos: Vec<usize>,
    trace: f64,
    symbolic: Option<SymbolicLlt<usize>>,
    factorizations: usize,
}

impl ShiftedCholesky {
    fn new(m: &SparseMatrix) -> Self {
        let n = m.nrows();
        // Lower triangle plus an explicit diagonal (so every shift has the same pattern).
        let mut lower: Vec<(usize, usize, f64)> = (0..n).map(|i| (i, i, 0.0)).collect();
        for (i, j, v) in m.iter() {
            if i == j {
                lower[i].2 = v;
            } else if i > j {
                lower.push((i, j, v));
            }
        }
        ShiftedCholesky { n, diag_pos: (0..n).collect(), lower, trace: m.trace(), symbolic: None, factorizations: 0 }
    }

    fn try_shift(&mut self, shift: f64) -> Option<f64> {
        let mut entries: Vec<Triplet<usize, usize, f64>> = self.lower.iter().map(|&(i, j, v)| Triplet::new(i, j, v)).collect();
        for &p in &self.diag_pos {
            entries[p].val -= shift;
        }
        let mat = SparseColMat::<usize, f64>::try_new_from_triplets(self.n, self.n, &entries).ok()?;
        if self.symbolic.is_none() {
            self.symbolic = Some(SymbolicLlt::try_new(mat.symbolic(), Side::Lower).ok()?);
        }
        self.factorizations += 1;
        let sym = self.symbolic.clone().expect("set above");
        Llt::try_new_with_symbolic(sym, mat.as_ref(), Side::Lower).ok()?;
        let trace_b = self.trace - self.n as f64 * shift;
        let g = gamma(self.n + 1);
        Some(shift - g * (1.0 + g) * trace_b.max(0.0))
    }
}

fn gershgorin_lower(m: &SparseMatrix) -> f64 {
    let n = m.nrows();
    let mut diag = vec![0.0; n];
    let mut off = vec![0.0; n];
    for (i, j, v) in m.iter() {
        if i == j {
            diag[i] = v;
        } else {
            off[i] += v.abs();
        }
    }
    (0..n).map(|i| diag[i] - off[i]).fold(f64::INFINITY, f64::min)
}

/// Proves a lower bound on `λ_min(M)` by shifted sparse Cholesky factorizations.
/// Returns `(proved bound, factorizations)`.
pub(crate) fn lambda_min_sparse(m: &SparseMatrix, target: f64, steps: usize) -> (f64, usize) {
    let n = m.nrows();
    if n == 0 {
        return (f64::INFINITY, 0);
    }
    let mut best = gershgorin_lower(m);
    let mut hi = (0..n).map(|i| m.get(i, i)).fold(f64::INFINITY, f64::min);
    let mut chol = ShiftedCholesky::new(m);
    let mut lo = best;
    if target > best && target <= hi {
        match chol.try_shift(target) {
            Some(bound) => {
                best = best.max(bound);
                lo = target;
            }
            None => hi = target,
        }
    }
    for _ in 0..steps {
        // Stop unless the gap is clearly positive (a NaN gap stops too).
        let tol = 1e-15 * (1.0 + hi.abs().max(lo.abs()));
        if (hi - lo).partial_cmp(&tol) != Some(std::cmp::Ordering::Greater) {
            break;
        }
        let mid = 0.5 * (lo + hi);
        match chol.try_shift(mid) {
            Some(bound) => {
                best = best.max(bound);
                lo = mid;
            }
            None => hi = mid,
        }
    }
    (best, chol.factorizations)
}

/// Checks every LMI and bound of `problem` at the user point `x` (length
/// `problem.num_unknowns()`).
pub fn verify_point(problem: &Problem, x: &[f64], settings: &VerifySettings) -> (Vec<LmiReport>, Vec<BoundReport>) {
    let common_min = match problem.objective {
        Objective::MaximizeMargin { min_margin, .. } => min_margin,
        _ => 0.0,
    };
    let lmis = problem
        .lmis
        .iter()
        .map(|l| {
            let sigma = l.definiteness.sign();
            let m = signed_matrix(&l.expr, sigma, x);
            let n = m.nrows();
            let requested = match l.margin {
                Margin::Fixed(eps) => eps,
                Margin::Common => common_min,
            };
            let (achieved, method, factorizations) = if n <= settings.dense_threshold {
                (lambda_min_dense_equilibrated(&m), CheckMethod::DenseEigenvalues, 0)
            } else {
                let (b, f) = lambda_min_sparse(&m, requested, settings.cholesky_steps);
                (b, CheckMethod::SparseCholesky, f)
            };
            let tolerance = settings.margin_tolerance * m.max_abs().max(1.0);
            let passed = achieved.is_finite() && achieved >= requested - tolerance && (requested <= 0.0 || achieved > 0.0);
            LmiReport {
                name: l.name.clone(),
                definiteness: l.definiteness,
                size: n,
                requested_margin: requested,
                achieved_margin: achieved,
                tolerance,
                passed,
                method,
                factorizations,
            }
        })
        .collect();
    let bounds = problem
        .bounds
        .iter()
        .map(|b| {
            let c = b.expr.constant_term().get(0, 0);
            let mut value = c;
            let mut mag = c.abs();
            for (k, a) in b.expr.coefficients() {
                let t = a.get(0, 0) * x[k];
                value += t;
                mag += t.abs();
            }
            let violation = match b.relation {
                Relation::Le => (value - b.rhs).max(0.0),
                Relation::Ge => (b.rhs - value).max(0.0),
                Relation::Eq => (value - b.rhs).abs(),
            };
            let tolerance = settings.bound_tolerance * mag.max(b.rhs.abs()).max(1.0);
            BoundReport {
                name: b.name.clone(),
                relation: b.relation,
                rhs: b.rhs,
                value,
                violation,
                tolerance,
                passed: violation.is_finite() && violation <= tolerance,
            }
        })
        .collect();
    (lmis, bounds)
}

/// A Farkas certificate of primal infeasibility, rebuilt from the solver's dual `z` and
/// checked against the user's expressions.
///
/// With the duals projected onto their cones (`Zᵢ ⪰ 0` by clipping negative eigenvalues,
/// `yⱼ ≥ 0` for inequality rows), every feasible point has
/// `g(x) = Σᵢ ⟨Zᵢ, Sᵢ(x)⟩ + Σⱼ yⱼ sⱼ(x) ≥ 0`, where `Sᵢ`, `sⱼ` are the slacks. `g` is affine,
/// `g(x) = g₀ + gᵀx`; if `g₀ < 0`, no feasible point has `‖x‖₂ < |g₀| / ‖g‖₂ =` `radius`
/// (∞ when `g = 0`). `verified` means `radius ≥ VerifySettings::infeasibility_radius`.
#[derive(Clone, Debug)]
pub struct InfeasibilityCertificate {
    /// The projected dual matrices, one per LMI (empty matrix if too large to check).
    pub lmi_duals: Vec<DMatrix<f64>>,
    /// Smallest eigenvalue of each dual matrix before projection, relative to its largest
    /// absolute eigenvalue (should be ≥ −tolerance).
    pub lmi_dual_min_eig: Vec<f64>,
    /// The projected multipliers of the scalar bounds, in the problem's order.
    pub bound_duals: Vec<f64>,
    /// Multiplier of `t ≤ cap`.
    pub cap_dual: Option<f64>,
    /// `g₀` (negative for a certificate).
    pub dual_value: f64,
    /// `‖g‖₂` over all unknowns (including the common margin).
    pub residual_norm: f64,
    /// No feasible point has `‖x‖₂ <` this: `−g₀ / ‖g‖₂` if `g₀ < 0` (∞ when `g = 0`), else 0.
    pub radius: f64,
    /// Every dual was checked, `g₀ < 0` and `radius ≥ VerifySettings::infeasibility_radius`.
    pub verified: bool,
    /// Why the certificate could not be checked, if it could not.
    pub unchecked_reason: Option<String>,
}

/// Checks Clarabel's `z` (in the canonical row layout) as an infeasibility certificate.
pub(crate) fn check_infeasibility(
    problem: &Problem,
    canon: &crate::canon::CanonicalForm,
    z: &[f64],
    settings: &VerifySettings,
) -> InfeasibilityCertificate {
    let ncols = canon.num_columns();
    let mut g = vec![0.0; ncols];
    let mut g0 = 0.0;
    let mut lmi_duals = Vec::new();
    let mut min_eigs = Vec::new();
    let mut unchecked = None;
    for (i, l) in problem.lmis.iter().enumerate() {
        let n = l.expr.nrows();
        if n > settings.dense_threshold {
            unchecked = Some(format!("LMI '{}' has side {n} > dense_threshold; its dual is not checked", l.name));
            lmi_duals.push(DMatrix::zeros(0, 0));
            min_eigs.push(f64::NAN);
            continue;
        }
        let zi = canon.lmi_matrix(i, z);
        let eig = zi.clone().symmetric_eigen();
        let scale = eig.eigenvalues.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(f64::MIN_POSITIVE);
        min_eigs.push(eig.eigenvalues.iter().copied().fold(f64::INFINITY, f64::min) / scale);
        let clipped = eig.eigenvalues.map(|v| v.max(0.0));
        let zp = &eig.eigenvectors * DMatrix::from_diagonal(&clipped) * eig.eigenvectors.transpose();
        let zp = (&zp + zp.transpose()) * 0.5;
        let sigma = l.definiteness.sign();
        let inner = |c: &SparseMatrix| c.iter().map(|(r, s, v)| v * zp[(r, s)]).sum::<f64>();
        g0 += sigma * inner(l.expr.constant_term());
        match l.margin {
            Margin::Fixed(eps) => g0 -= eps * zp.trace(),
            Margin::Common => g[canon.margin_column.expect("common margin column")] -= zp.trace(),
        }
        for (k, c) in l.expr.coefficients() {
            g[k] += sigma * inner(c);
        }
        lmi_duals.push(zp);
    }
    let mut bound_duals = Vec::new();
    for (j, b) in problem.bounds.iter().enumerate() {
        let raw = z[canon.bound_rows[j]];
        let y = if b.relation == Relation::Eq { raw } else { raw.max(0.0) };
        // Slack: Le/Eq: rhs − c − a·x; Ge: a·x + c − rhs.
        let s = if b.relation == Relation::Ge { -1.0 } else { 1.0 };
        g0 += y * s * (b.rhs - b.expr.constant_term().get(0, 0));
        for (k, a) in b.expr.coefficients() {
            g[k] -= y * s * a.get(0, 0);
        }
        bound_duals.push(y);
    }
    let mut cap_dual = None;
    if let (Some(row), Some(tc), Objective::MaximizeMargin { cap, .. }) = (canon.cap_row, canon.margin_column, &problem.objective) {
        let y = z[row].max(0.0);
        g0 += y * cap;
        g[tc] -= y;
        cap_dual = Some(y);
    }
    let residual_norm = g.iter().map(|v| v * v).sum::<f64>().sqrt();
    let radius = if g0 >= 0.0 {
        0.0
    } else if residual_norm == 0.0 {
        f64::INFINITY
    } else {
        -g0 / residual_norm
    };
    InfeasibilityCertificate {
        lmi_duals,
        lmi_dual_min_eig: min_eigs,
        bound_duals,
        cap_dual,
        dual_value: g0,
        residual_norm,
        radius,
        verified: unchecked.is_none() && g0 < 0.0 && radius >= settings.infeasibility_radius,
        unchecked_reason: unchecked,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `M = W₀ K W₀` with `K = [[2, −1], [−1, 2]]` and `W₀ = diag(10⁶, 10⁻⁶)`: `λ_min(M) = det M /
    /// λ_max(M) ≈ 3 / 2·10¹²` is far below the plain bound's allowance `n·u·‖M‖_F ≈ 4·10⁻⁴`;
    /// the equilibrated bound proves it positive and stays below it.
    #[test]
    fn equilibrated_bound_proves_badly_scaled_definiteness() {
        let m = SparseMatrix::from_triplets(2, 2, [(0, 0, 2e12), (0, 1, -1.0), (1, 0, -1.0), (1, 1, 2e-12)]);
        let exact = 3.0 / (2e12 + 2e-12);
        assert!(lambda_min_dense(&m) < 0.0, "the plain bound cannot see it");
        let eq = lambda_min_dense_equilibrated(&m);
        assert!(eq > 0.0 && eq <= exact * (1.0 + 1e-9), "{eq} vs {exact}");
        assert!(eq >= 0.1 * exact, "{eq}: the equilibrated bound should be within the diagonal rounding to 2^k of the truth");
        // An indefinite badly scaled matrix is never proved positive.
        let indefinite = SparseMatrix::from_triplets(2, 2, [(0, 0, 2e12), (0, 1, -2.0), (1, 0, -2.0), (1, 1, 1e-12)]);
        assert!(lambda_min_dense_equilibrated(&indefinite) < 0.0);
    }

    /// Tridiagonal `2 on the diagonal, −1 off it` (side n): eigenvalues
    /// `2 − 2cos(kπ/(n+1))`, so `λ_min = 2 − 2cos(π/(n+1))` in closed form.
    fn laplacian_1d(n: usize) -> SparseMatrix {
        let mut t = Vec::new();
        for i in 0..n {
            t.push((i, i, 2.0));
            if i + 1 < n {
                t.push((i, i + 1, -1.0));
                t.push((i + 1, i, -1.0));
            }
        }
        SparseMatrix::from_triplets(n, n, t)
    }

    #[test]
    fn dense_and_sparse_routes_agree_with_closed_form() {
        for n in [1usize, 2, 5, 40, 200] {
            let m = laplacian_1d(n);
            let exact = 2.0 - 2.0 * (std::f64::consts::PI / (n as f64 + 1.0)).cos();
            let dense = lambda_min_dense(&m);
            let (sparse, f) = lambda_min_sparse(&m, 0.5 * exact, 40);
            assert!(dense <= exact + 1e-14 && exact - dense < 1e-11, "n={n}: dense {dense} vs {exact}");
            assert!(sparse <= exact + 1e-14, "n={n}: sparse bound {sparse} exceeds exact {exact}");
            assert!(exact - sparse < 1e-9 * (1.0 + exact), "n={n}: sparse {sparse} vs {exact} after {f} factorizations");
        }
    }

    #[test]
    fn sparse_route_rejects_indefinite_and_reports_negative_margin() {
        // Shift the 1-D Laplacian by −1: λ_min = 1 − 2cos(π/(n+1)) < 0.
        let n = 50;
        let m = SparseMatrix::lin_comb(1.0, &laplacian_1d(n), -1.0, &SparseMatrix::identity(n));
        let exact = 1.0 - 2.0 * (std::f64::consts::PI / (n as f64 + 1.0)).cos();
        let (b, _) = lambda_min_sparse(&m, 1e-6, 40);
        assert!(b <= exact + 1e-14 && exact - b < 1e-8, "bound {b} vs {exact}");
    }
}
