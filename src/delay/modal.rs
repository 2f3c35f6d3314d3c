//! The modal route of the exact performance analysis of the tracking loop (large fleets;
//! docs/performance.md#the-modal-route-large-fleets): the same decay rate and L2 gain as the
//! dense route of [`super::performance`], with the n-sized work reduced to the m informed
//! vehicles and the eigenvectors of `L_UU` (the Schur complement of the exact margin,
//! [`super::tracking`]).
//!
//! In the orthonormal basis `Q = diag(I_m, V)`, `L_UU = V Λ Vᵀ`, `P = L_IU V`, the characteristic
//! matrix `T(s) = s²I + c(L + Be^{−sτ})` (`c = Kp + Kv s`) is
//! `QᵀTQ = [[T_II, cP], [cPᵀ, D]]`, `T_II = s²I + cL_II + c e^{−sτ} B_I`, `D = diag(d_k)`,
//! `d_k = s² + cλ_k` (the uninformed vehicles are not delayed). With the Schur complement
//! `S = T_II − c²P D⁻¹Pᵀ` (m×m):
//!
//! - `det T = Π_k d_k · det S`, so `tr(T⁻¹T′) = Σ_k d_k′/d_k + tr(S⁻¹S′)`: Newton's step on
//!   `det T` costs two m×m×(n − m) products and an m×m solve.
//! - A root is confirmed by a witness vector: `x = Q[x_I; −cD⁻¹Pᵀx_I]`, `x_I` the smallest right
//!   singular vector of `S`, for which `‖T x‖/‖x‖ ≥ σ_min(T)` (and the mode vector `Q e_k` of the
//!   smallest `|d_k|`, `‖T Q e_k‖ = (|c|²‖P e_k‖² + |d_k|²)^{1/2}`); the relative residual
//!   reported is that upper bound on `σ_min(T)`, and the n×n SVD decides only when both fail
//!   (n ≤ [`DENSE_CHECK_MAX_N`]).
//! - `(QᵀTQ)⁻¹ = E₀ + W S⁻¹ Wᵀ` with `E₀ = diag(0, D⁻¹)` and `W = [I; −cD⁻¹Pᵀ]` (n×m), so
//!   `G' = QᵀGQ = Δ + F S⁻¹ Wᵀ`, `Δ = [E₀; β(s²E₀ − I)]`, `F = [W; βs²W]`: a matrix with
//!   orthogonal columns plus rank m. `G'ᴴG' = Σ² + Y C Yᴴ` with `Σ² = ΔᴴΔ` diagonal,
//!   `Y = [ΔᴴF, W̄]` (n×2m) and `C⁻¹ = [[−FᴴF, Sᴴ], [S, 0]]`. By Haynsworth's inertia additivity
//!   applied to `[[Σ² − λ, Y], [Yᴴ, −C⁻¹]]` both ways, the number of eigenvalues of `G'ᴴG'`
//!   above λ (λ ∉ spec Σ²) is `#{Σ²_j > λ} + π(E(λ)) − m`, `E(λ) = −C⁻¹ − Yᴴ(Σ² − λ)⁻¹Y`
//!   (2m×2m Hermitian; `π(−C⁻¹) = m` since S is nonsingular). `σ_max(G(jω))²` is the largest
//!   Ritz value θ of Lanczos on `G'ᴴG'` (a Rayleigh quotient: `θ ≤ σ_max²`), accepted only when
//!   that count is 0 at `θ(1 + 10⁻¹²)` (or 10⁻¹¹, 10⁻¹⁰, 10⁻⁹): then
//!   `θ ≤ σ_max² ≤ θ(1 + 10⁻⁹)`, proved up to the rounding of the 2m×2m eigenvalues (an
//!   eigenvalue of E within 10³ε‖E‖ of 0 decides nothing). Otherwise the count is bisected
//!   from θ upward, and its proven upper end returned.
//!
//! Cost per frequency at n vehicles, m informed: `S` (two real m×m×(n − m) products), a few
//! dozen Lanczos steps of O(nm) each, and the count (O(nm²) and a 2m×2m eigenvalue problem).
//! The candidates of the decay rate come from the same factored Chebyshev generator as the
//! dense route (`2n + N m` square): its dense eigenvalue problem is what limits n
//! ([`MAX_MODAL_GENERATOR`]).

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64 as C;

use super::linalg::{smallest_right_singular_vector, smallest_singular_value};
use super::performance::{spectral_nodes, Characteristic, TrackingLoop, ROOT_RESIDUAL};
use super::tracking::{CrossingCheck, TrackingProblem, DENSE_CHECK_MAX_N};
use super::DelayError;
use crate::Graph;

/// Largest factored Chebyshev generator (`2n + 1.5 N m` square, the finer of the two
/// discretizations) the modal route builds: its real eigenvalue problem is O(size³).
pub const MAX_MODAL_GENERATOR: usize = 2400;

/// The cost behind [`MAX_MODAL_GENERATOR`], as the refusal states it.
pub(super) const MODAL_COST: &str = "the decay rate's candidates are the eigenvalues of two dense Chebyshev generators of the 2n-state loop";

/// The tracking loop with its modal reduction (module docs).
pub(super) struct ModalLoop {
    pub(super) dense: TrackingLoop,
    modes: TrackingProblem,
    /// The informed weights `b_i`, in `modes.informed` order.
    b_i: Vec<f64>,
}

const ZERO: C = C::new(0.0, 0.0);

impl ModalLoop {
    pub(super) fn new(graph: &Graph, kp: f64, kv: f64, tau: f64) -> Result<Self, DelayError> {
        let dense = TrackingLoop::unlimited(graph, kp, kv, tau)?;
        let b = graph.informed();
        let m = b.iter().filter(|&&v| v > 0.0).count();
        let nodes = spectral_nodes(kp, kv, tau, dense.rho);
        let size = 2 * graph.n() + (nodes + nodes / 2) * m;
        if tau > 0.0 && size > MAX_MODAL_GENERATOR {
            return Err(DelayError::ModalGeneratorTooLarge { n: graph.n(), informed: m, size, limit: MAX_MODAL_GENERATOR, cost: MODAL_COST });
        }
        let modes = TrackingProblem::new(graph, kp, kv, CrossingCheck::Witness)?;
        let b_i = modes.informed.iter().map(|&i| b[i]).collect();
        Ok(ModalLoop { dense, modes, b_i })
    }

    fn c(&self, s: C) -> C {
        C::new(self.modes.kp, 0.0) + s * self.modes.kv
    }

    /// `S(s) = s²I + cL_II + c e^{−sτ}B_I − c²P D⁻¹Pᵀ` and `D⁻¹` (`1/d_k`).
    fn schur(&self, s: C) -> (DMatrix<C>, Vec<C>) {
        let (c, z, s2) = (self.c(s), (-s * self.dense.tau).exp(), s * s);
        let dinv: Vec<C> = self.modes.lambda_uu.iter().map(|&l| (s2 + c * l).inv()).collect();
        let weights: Vec<C> = dinv.iter().map(|d| c * c * d).collect();
        let coupling = self.modes.coupling(&weights);
        let m = self.b_i.len();
        let matrix = DMatrix::from_fn(m, m, |r, q| {
            let diagonal = if r == q { s2 + c * z * self.b_i[r] } else { ZERO };
            c * self.modes.l_ii[(r, q)] - coupling[(r, q)] + diagonal
        });
        (matrix, dinv)
    }

    /// `S′(s) = 2sI + Kv L_II + (Kv − τc) e^{−sτ} B_I − P diag((c²/d_k)′) Pᵀ`.
    fn schur_prime(&self, s: C, dinv: &[C]) -> DMatrix<C> {
        let (kv, tau) = (self.modes.kv, self.dense.tau);
        let (c, z) = (self.c(s), (-s * tau).exp());
        let weights: Vec<C> = self
            .modes
            .lambda_uu
            .iter()
            .zip(dinv)
            .map(|(&l, &di)| (c * kv * 2.0 - c * c * (s * 2.0 + kv * l) * di) * di)
            .collect();
        let coupling = self.modes.coupling(&weights);
        let m = self.b_i.len();
        DMatrix::from_fn(m, m, |r, q| {
            let diagonal = if r == q { s * 2.0 + (C::new(kv, 0.0) - c * tau) * z * self.b_i[r] } else { ZERO };
            C::new(kv * self.modes.l_ii[(r, q)], 0.0) - coupling[(r, q)] + diagonal
        })
    }

    /// `T(s) x` from L's nonzeros.
    fn apply_t(&self, s: C, x: &[C]) -> Vec<C> {
        let (c, z, s2) = (self.c(s), (-s * self.dense.tau).exp(), s * s);
        let mut y: Vec<C> = x.iter().zip(&self.modes.pinning).map(|(&xi, &b)| (s2 + c * z * b) * xi).collect();
        for &(i, j, l) in &self.modes.laplacian_entries {
            y[i] += c * l * x[j];
        }
        y
    }

    /// `V y` scattered onto the uninformed vehicles of an n-vector (the informed entries zero).
    fn from_modes(&self, y: &[C]) -> Vec<C> {
        let mut x = vec![ZERO; self.modes.n];
        for (q, &u) in self.modes.uninformed.iter().enumerate() {
            x[u] = y.iter().enumerate().map(|(k, &yk)| yk * self.modes.v_uu[(q, k)]).sum();
        }
        x
    }

    /// The witness bound on `σ_min(T(s))` (module docs), relative to the residual scale.
    fn witness_residual(&self, s: C) -> Result<f64, DelayError> {
        let scale = self.dense.residual_scale(s).max(f64::MIN_POSITIVE);
        let c = self.c(s);
        let (schur, dinv) = self.schur(s);
        let mut best = f64::INFINITY;
        let norm = |v: &[C]| v.iter().map(|e| e.norm_sqr()).sum::<f64>().sqrt();
        if !self.b_i.is_empty() && schur.iter().all(|v| v.is_finite()) {
            let faer_s = faer::Mat::from_fn(schur.nrows(), schur.ncols(), |r, q| schur[(r, q)]);
            let x_i = smallest_right_singular_vector(faer_s.as_ref())?;
            let modes: Vec<C> = (0..dinv.len())
                .map(|k| -c * dinv[k] * x_i.iter().enumerate().map(|(r, &x)| x * self.modes.p[(r, k)]).sum::<C>())
                .collect();
            let mut x = self.from_modes(&modes);
            for (r, &i) in self.modes.informed.iter().enumerate() {
                x[i] = x_i[r];
            }
            let ratio = norm(&self.apply_t(s, &x)) / norm(&x);
            if ratio.is_finite() {
                best = ratio / scale;
            }
        }
        // The mode closest to its own root: ‖T Q e_k‖ = (|c|²‖P e_k‖² + |d_k|²)^{1/2}.
        if let Some(k) = (0..dinv.len()).max_by(|&a, &b| dinv[a].norm().total_cmp(&dinv[b].norm())) {
            let coupling: f64 = (0..self.b_i.len()).map(|r| self.modes.p[(r, k)].powi(2)).sum();
            let ratio = (c.norm_sqr() * coupling + dinv[k].inv().norm_sqr()).sqrt();
            if ratio.is_finite() {
                best = best.min(ratio / scale);
            }
        }
        Ok(best)
    }
}

impl Characteristic for ModalLoop {
    fn t(&self, s: C) -> DMatrix<C> {
        self.dense.t(s)
    }

    fn t_prime(&self, s: C) -> DMatrix<C> {
        self.dense.t_prime(s)
    }

    fn residual_scale(&self, s: C) -> f64 {
        self.dense.residual_scale(s)
    }

    fn candidates(&self, nodes: usize) -> Result<Vec<C>, DelayError> {
        self.dense.candidates(nodes)
    }

    /// The witness bound; when it fails [`ROOT_RESIDUAL`], the dense `σ_min(T)` at
    /// n ≤ [`DENSE_CHECK_MAX_N`].
    fn residual(&self, s: C) -> f64 {
        if !(-s * self.dense.tau).exp().is_finite() {
            return f64::INFINITY;
        }
        let bound = self.witness_residual(s).unwrap_or(f64::INFINITY);
        if bound <= ROOT_RESIDUAL || self.modes.n > DENSE_CHECK_MAX_N {
            return bound;
        }
        let t = self.dense.t(s);
        let faer_t = faer::Mat::from_fn(t.nrows(), t.ncols(), |i, j| t[(i, j)]);
        let dense = smallest_singular_value(faer_t.as_ref()).map_or(f64::INFINITY, |v| v / self.residual_scale(s).max(f64::MIN_POSITIVE));
        bound.min(dense)
    }

    /// Newton on `det T` with `tr(T⁻¹T′) = Σ d_k′/d_k + tr(S⁻¹S′)`.
    fn newton(&self, mut s: C, multiplicity: f64) -> C {
        for _ in 0..50 {
            let (schur, dinv) = self.schur(s);
            let prime = self.schur_prime(s, &dinv);
            let Some(inverse) = schur.try_inverse() else { return s };
            let modal: C = self.modes.lambda_uu.iter().zip(&dinv).map(|(&l, &di)| (s * 2.0 + self.modes.kv * l) * di).sum();
            let step = (inverse * prime).trace() + modal;
            if !step.is_finite() || step.norm() == 0.0 {
                return s;
            }
            let next = s - step.inv() * multiplicity;
            let done = (next - s).norm() <= 1e-15 * (1.0 + s.norm());
            s = next;
            if done {
                break;
            }
        }
        s
    }
}

/// One frequency's factored response (module docs); vectors in the basis `Q`: the m informed
/// vehicles first, then the n − m modes of `L_UU`.
struct Frequency {
    m: usize,
    beta: f64,
    s2: C,
    dinv: Vec<C>,
    /// `−cD⁻¹Pᵀ` (n − m)×m: the lower block of W.
    wu: DMatrix<C>,
    schur: DMatrix<C>,
    lu: nalgebra::LU<C, nalgebra::Dyn, nalgebra::Dyn>,
    lu_adjoint: nalgebra::LU<C, nalgebra::Dyn, nalgebra::Dyn>,
    /// `Σ² = diag(ΔᴴΔ)`.
    sigma2: Vec<f64>,
}

impl Frequency {
    fn new(problem: &ModalLoop, omega: f64, beta: f64) -> Result<Self, DelayError> {
        let s = C::new(0.0, omega);
        let c = problem.c(s);
        let (schur, dinv) = problem.schur(s);
        let m = schur.nrows();
        let p = &problem.modes.p;
        let wu = DMatrix::from_fn(dinv.len(), m, |k, r| -c * dinv[k] * p[(r, k)]);
        let lu = schur.clone().lu();
        let lu_adjoint = schur.adjoint().lu();
        let invertible = schur.iter().all(|v| v.is_finite()) && lu.is_invertible() && lu_adjoint.is_invertible();
        if !invertible {
            return Err(DelayError::SingularOnAxis { omega });
        }
        let s2 = s * s;
        let sigma2 = (0..m).map(|_| beta * beta).chain(dinv.iter().map(|&d| d.norm_sqr() + beta * beta * (s2 * d - 1.0).norm_sqr())).collect();
        Ok(Frequency { m, beta, s2, dinv, wu, schur, lu, lu_adjoint, sigma2 })
    }

    /// `(QᵀTQ)⁻¹ x = E₀x + W S⁻¹ Wᵀx`, or its adjoint `E₀ᴴx + W̄ S⁻ᴴ Wᴴx`.
    fn t_inverse(&self, x: &[C], adjoint: bool) -> Vec<C> {
        let m = self.m;
        let conj = |v: C| if adjoint { v.conj() } else { v };
        let mut y = DVector::from_fn(m, |r, _| x[r]);
        for k in 0..self.dinv.len() {
            for r in 0..m {
                y[r] += conj(self.wu[(k, r)]) * x[m + k];
            }
        }
        let r = if adjoint { self.lu_adjoint.solve(&y) } else { self.lu.solve(&y) }.unwrap_or_else(|| DVector::from_element(m, C::new(f64::NAN, 0.0)));
        let mut out: Vec<C> = r.iter().copied().collect();
        out.extend((0..self.dinv.len()).map(|k| conj(self.dinv[k]) * x[m + k] + (0..m).map(|q| conj(self.wu[(k, q)]) * r[q]).sum::<C>()));
        out
    }

    /// `G'ᴴG' x`, with `G' = [T'⁻¹; β(s²T'⁻¹ − I)]`.
    fn gram(&self, x: &[C]) -> Vec<C> {
        let t = self.t_inverse(x, false);
        let y2: Vec<C> = t.iter().zip(x).map(|(&ti, &xi)| (self.s2 * ti - xi) * self.beta).collect();
        let q: Vec<C> = t.iter().zip(&y2).map(|(&ti, &yi)| ti + self.s2.conj() * yi * self.beta).collect();
        self.t_inverse(&q, true).into_iter().zip(&y2).map(|(v, &yi)| v - yi * self.beta).collect()
    }

    /// The number of eigenvalues of `G'ᴴG'` above λ (module docs), or `None` when the count is
    /// not decided in floating point (λ within 10⁻⁹ of a `Σ²_j`, or an eigenvalue of `E(λ)`
    /// within 10³ε‖E‖ of 0).
    fn count_above(&self, lambda: f64) -> Option<usize> {
        let (m, beta) = (self.m, self.beta);
        if self.sigma2.iter().any(|&s| (s - lambda).abs() <= 1e-9 * lambda.abs().max(f64::MIN_POSITIVE)) {
            return None;
        }
        let n = self.sigma2.len();
        let w = |j: usize, r: usize| if j < m { if j == r { C::new(1.0, 0.0) } else { ZERO } } else { self.wu[(j - m, r)] };
        let lift = 1.0 + beta * beta * self.s2.norm_sqr();
        // ΔᴴF = diag(g) W: g_j = conj(E₀_jj)(1 + β²|s²|²) − β²s².
        let g = |j: usize| if j < m { -self.s2 * beta * beta } else { self.dinv[j - m].conj() * lift - self.s2 * beta * beta };
        let y = DMatrix::from_fn(n, 2 * m, |j, r| if r < m { g(j) * w(j, r) } else { w(j, r - m).conj() });
        let scaled = DMatrix::from_fn(n, 2 * m, |j, r| y[(j, r)] * (1.0 / (self.sigma2[j] - lambda)));
        let middle = y.adjoint() * scaled;
        let wtw = DMatrix::from_fn(m, m, |r, q| w(r, q).conj()) + self.wu.adjoint() * &self.wu;
        let e = DMatrix::from_fn(2 * m, 2 * m, |r, q| {
            let constant = match (r < m, q < m) {
                (true, true) => wtw[(r, q)] * lift,
                (true, false) => -self.schur[(q - m, r)].conj(),
                (false, true) => -self.schur[(r - m, q)],
                (false, false) => ZERO,
            };
            constant - middle[(r, q)]
        });
        let hermitian = (&e + e.adjoint()) * C::new(0.5, 0.0);
        let eigenvalues = hermitian.symmetric_eigenvalues();
        let top = eigenvalues.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if !top.is_finite() || eigenvalues.iter().any(|v| v.abs() <= 1e3 * f64::EPSILON * top) {
            return None;
        }
        let positive = eigenvalues.iter().filter(|&&v| v > 0.0).count();
        let above = self.sigma2.iter().filter(|&&s| s > lambda).count();
        (above + positive).checked_sub(m)
    }

    /// The largest Ritz value of Lanczos (full reorthogonalization) on `G'ᴴG'`.
    fn lanczos(&self) -> f64 {
        let n = self.sigma2.len();
        let steps = n.min(60);
        let norm = |v: &[C]| v.iter().map(|e| e.norm_sqr()).sum::<f64>().sqrt();
        let mut v: Vec<C> = (0..n).map(|j| C::new(1.0 + 0.1 * (j % 7) as f64, 0.05 * (j % 3) as f64)).collect();
        let first = norm(&v);
        v.iter_mut().for_each(|e| *e /= first);
        let mut basis: Vec<Vec<C>> = vec![v];
        let (mut alpha, mut beta) = (Vec::<f64>::new(), Vec::<f64>::new());
        let mut theta = 0.0;
        for j in 0..steps {
            let mut w = self.gram(&basis[j]);
            let a: C = basis[j].iter().zip(&w).map(|(b, x)| b.conj() * x).sum();
            alpha.push(a.re);
            for _ in 0..2 {
                for b in &basis {
                    let h: C = b.iter().zip(&w).map(|(bi, wi)| bi.conj() * wi).sum();
                    w.iter_mut().zip(b).for_each(|(wi, bi)| *wi -= h * bi);
                }
            }
            let next = norm(&w);
            let k = alpha.len();
            // The tridiagonal's eigenvalues every fifth step (they cost k³).
            let last = j + 1 == steps || !next.is_finite() || next <= 1e-300;
            if k % 5 != 0 && !last {
                beta.push(next);
                w.iter_mut().for_each(|e| *e /= next);
                basis.push(w);
                continue;
            }
            let tri = DMatrix::from_fn(k, k, |r, q| {
                if r == q {
                    alpha[r]
                } else if r.abs_diff(q) == 1 {
                    beta[r.min(q)]
                } else {
                    0.0
                }
            });
            let eigen = nalgebra::SymmetricEigen::new(tri);
            let (top, &value) = eigen.eigenvalues.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).expect("k >= 1");
            theta = value;
            let residual = next * eigen.eigenvectors[(k - 1, top)].abs();
            if last || residual <= 1e-14 * value.abs() {
                break;
            }
            beta.push(next);
            w.iter_mut().for_each(|e| *e /= next);
            basis.push(w);
        }
        theta
    }

    /// `σ_max(G(jω))`: the Lanczos value when the count proves it to 10⁻⁹ relative, else the
    /// proven upper end of a bisection of the count.
    fn sigma_max(&self) -> Result<f64, DelayError> {
        let theta = self.lanczos();
        if !theta.is_finite() {
            return Err(DelayError::Eigen("Lanczos on the modal response returned a non-finite value".into()));
        }
        let floor = f64::MIN_POSITIVE.sqrt();
        for rel in [1e-12, 1e-11, 1e-10, 1e-9] {
            if self.count_above(theta.max(floor) * (1.0 + rel)) == Some(0) {
                return Ok(theta.max(0.0).sqrt());
            }
        }
        let (mut lo, mut hi) = (theta.max(floor), theta.max(floor) * 2.0);
        let mut doublings = 0;
        while self.count_above(hi) != Some(0) {
            (lo, hi) = (hi, hi * 2.0);
            doublings += 1;
            if doublings > 200 {
                return Err(DelayError::Eigen("no upper bound on sigma_max of the modal response was proved".into()));
            }
        }
        while hi - lo > 1e-12 * hi {
            let mid = 0.5 * (lo + hi);
            if self.count_above(mid) == Some(0) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        Ok(hi.sqrt())
    }
}

impl ModalLoop {
    /// `σ_max G(jω)` (module docs).
    pub(super) fn response_norm(&self, omega: f64, beta: f64) -> Result<f64, DelayError> {
        Frequency::new(self, omega, beta)?.sigma_max()
    }
}
