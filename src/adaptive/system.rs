//! The paper's closed loop (53) on one axis as a delay system affine in the basis φ(t)
//! (docs/adaptive.md#the-augmented-system).
//!
//! State `x = [E_p; E_v; Ŵ]` (`n + n + n m` entries, the estimates `Ŵ = [ŵ_1; …; ŵ_n]`
//! vehicle-major), delayed output `y = C x` (one row per informed vehicle,
//! `y_r = b_i (Kp e_p,i + Kv e_v,i)`, the same factorization as the nominal loop's
//! [`crate::lkf::LkfSystem::tracking`]), and the disturbance `d = [a0; δ]`:
//!
//! `ẋ = A(φ) x + B_d(φ) y(t − τ) + B_f(φ) d`,  `a0 = φᵀw`,
//! `δ = p12 (p0(t) − p0(t−τ)) + p22 (v0(t) − v0(t−τ))`,
//!
//! each of `A`, `B_d`, `B_f` affine in `φ`: `M(φ) = M_0 + Σ_k φ_k M_k`. Per vehicle, from law (29)
//! and the update law (37) (with `a_ij` on neighbour terms and `b_i` on target terms, as the
//! simulator runs them):
//! - `ė_p,i = e_v,i`,
//! - `ė_v,i = φᵀŵ_i − a0 − Kp (L E_p)_i − Kv (L E_v)_i − y_i(t − τ)`,
//! - `dŵ_i/dt = φ g_i − ρ1 ŵ_i − ρ2 Σ_j a_ij (ŵ_i − ŵ_j)`,
//!   `g_i = τ r (Kp (L E_p)_i + Kv (L E_v)_i + y_i(t − τ)) − p12 (H E_p)_i − p22 (H E_v)_i − b_i δ`,
//!
//! with `L` the Laplacian of the neighbour graph and `H = L + diag(b)`. This is the paper's (53)
//! in the coordinates `Ŵ = W̃ + 1 ⊗ w`: the leakage `−ρ1 ŵ_i` pulls the estimates towards 0, so
//! `W̃` is driven by the constant `ρ1 w`; in `Ŵ` the same input is the target's acceleration `a0`,
//! one bounded scalar per axis, which is what the bound below needs.

use nalgebra::DMatrix;

use crate::lkf::{append_integrator, grow};
use crate::Graph;

/// The update law (37)'s parameters and P′'s entries it uses.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct UpdateLaw {
    /// `r` of `R = rI`, the weight of the delayed terms `τ r (…)` in `g_i`.
    pub r: f64,
    /// `ρ1`, the leakage `−ρ1 ŵ_i`.
    pub rho1: f64,
    /// `ρ2`, the consensus of the estimates `−ρ2 Σ_j a_ij (ŵ_i − ŵ_j)`.
    pub rho2: f64,
    /// `P′₁₂`, the weight of the position errors `(H E_p)_i` in `g_i`.
    pub p12: f64,
    /// `P′₂₂`, the weight of the velocity errors `(H E_v)_i` in `g_i`.
    pub p22: f64,
}

/// `M(φ) = M_0 + Σ_k φ_k M_k`.
#[derive(Clone, Debug, PartialEq)]
pub struct Affine {
    /// `M_0`.
    pub constant: DMatrix<f64>,
    /// `M_1, …, M_m`, one per basis function, each of `M_0`'s shape.
    pub slopes: Vec<DMatrix<f64>>,
}

impl Affine {
    fn zeros(rows: usize, cols: usize, m: usize) -> Affine {
        Affine { constant: DMatrix::zeros(rows, cols), slopes: vec![DMatrix::zeros(rows, cols); m] }
    }

    /// `M(φ)`.
    pub fn at(&self, phi: &[f64]) -> DMatrix<f64> {
        let mut value = self.constant.clone();
        for (slope, &p) in self.slopes.iter().zip(phi) {
            value += slope * p;
        }
        value
    }
}

/// The augmented loop of one axis at delay `tau` with a basis of `m` functions.
#[derive(Clone, Debug, PartialEq)]
pub struct AugmentedAxis {
    /// Vehicles.
    pub n: usize,
    /// Basis functions of this axis.
    pub m: usize,
    /// The delay τ \[s\] at which the delayed output is read (the functionals' delay): the
    /// update law's own τ unless [`AugmentedAxis::read_at`] moved it.
    pub tau: f64,
    /// `A(φ)`, the undelayed state matrix.
    pub a: Affine,
    /// `B_d(φ)`, the input of the delayed output `y(t − τ)`.
    pub bd: Affine,
    /// `y = C x` (does not depend on φ).
    pub c: DMatrix<f64>,
    /// Columns: `a0`, then `δ`.
    pub bf: Affine,
    /// The integral gain of [`AugmentedAxis::with_integral`] (0: no integrator states).
    pub ki: f64,
}

impl AugmentedAxis {
    /// The loop (53) for `graph`, gains `kp`, `kv`, the update law and delay `tau`, on an axis
    /// whose basis has `m ≥ 1` functions.
    pub fn new(graph: &Graph, kp: f64, kv: f64, law: &UpdateLaw, tau: f64, m: usize) -> AugmentedAxis {
        let n = graph.n();
        let nx = 2 * n + n * m;
        let lap = graph.laplacian();
        let b = graph.informed();
        let h = graph.h();
        let informed: Vec<usize> = (0..n).filter(|&i| b[i] > 0.0).collect();
        let mi = informed.len();
        let w = |i: usize, k: usize| 2 * n + i * m + k;

        let mut a = Affine::zeros(nx, nx, m);
        for i in 0..n {
            a.constant[(i, n + i)] = 1.0;
            for j in 0..n {
                a.constant[(n + i, j)] = -kp * lap[(i, j)];
                a.constant[(n + i, n + j)] = -kv * lap[(i, j)];
                for k in 0..m {
                    a.constant[(w(i, k), w(j, k))] = -law.rho2 * lap[(i, j)];
                }
            }
            for k in 0..m {
                a.constant[(w(i, k), w(i, k))] -= law.rho1;
                a.slopes[k][(n + i, w(i, k))] = 1.0;
                for j in 0..n {
                    a.slopes[k][(w(i, k), j)] = tau * law.r * kp * lap[(i, j)] - law.p12 * h[(i, j)];
                    a.slopes[k][(w(i, k), n + j)] = tau * law.r * kv * lap[(i, j)] - law.p22 * h[(i, j)];
                }
            }
        }
        let mut bd = Affine::zeros(nx, mi, m);
        let mut c = DMatrix::zeros(mi, nx);
        for (row, &i) in informed.iter().enumerate() {
            bd.constant[(n + i, row)] = -1.0;
            c[(row, i)] = kp * b[i];
            c[(row, n + i)] = kv * b[i];
            for k in 0..m {
                bd.slopes[k][(w(i, k), row)] = tau * law.r;
            }
        }
        let mut bf = Affine::zeros(nx, 2, m);
        for i in 0..n {
            bf.constant[(n + i, 0)] = -1.0;
            for k in 0..m {
                bf.slopes[k][(w(i, k), 1)] = -b[i];
            }
        }
        AugmentedAxis { n, m, tau, a, bd, c, bf, ki: 0.0 }
    }

    /// The loop with integral action (docs/robustness.md#integral-action): `n` states `Z`
    /// appended after `Ŵ`, `ż_i = s_i = Kp (L E_p)_i + Kv (L E_v)_i + y_i(t − τ)` (the PD
    /// consensus signal: minus the feedback part of `ė_v,i`'s row) and `ė_v,i −= K_i z_i`.
    /// `ki = 0` returns the loop unchanged.
    pub fn with_integral(self, ki: f64) -> AugmentedAxis {
        if ki <= 0.0 || self.ki > 0.0 {
            return self;
        }
        let (n, nx) = (self.n, self.dim());
        let grow_affine = |f: &Affine, rows: usize, cols: usize| Affine {
            constant: grow(&f.constant, rows, cols),
            slopes: f.slopes.iter().map(|s| grow(s, rows, cols)).collect(),
        };
        let mi = self.c.nrows();
        let (a0, bd0, c) = append_integrator(&self.a.constant, &self.bd.constant, &self.c, n, ki);
        let a = Affine { constant: a0, ..grow_affine(&self.a, nx + n, nx + n) };
        let bd = Affine { constant: bd0, ..grow_affine(&self.bd, nx + n, mi) };
        AugmentedAxis { c, bf: grow_affine(&self.bf, nx + n, self.bf.constant.ncols()), a, bd, ki, ..self }
    }

    /// The same loop (its update law's `τ r` terms unchanged) with the delayed output read at
    /// `h` instead of the law's `τ`: the functionals' delay, when the real delay varies about `h`
    /// and the difference is a bounded input (docs/robustness.md#a-time-varying-delay).
    pub fn read_at(self, h: f64) -> AugmentedAxis {
        AugmentedAxis { tau: h, ..self }
    }

    /// State dimension `2n + n m` (`+ n` integrators with [`AugmentedAxis::with_integral`]).
    pub fn dim(&self) -> usize {
        2 * self.n + self.n * self.m + if self.ki > 0.0 { self.n } else { 0 }
    }

    /// `ẋ` at `x`, the delayed output `y(t − τ)`, the disturbance `d` and basis value `phi`.
    pub fn rhs(&self, phi: &[f64], x: &[f64], y_delayed: &[f64], d: &[f64]) -> Vec<f64> {
        let dx = self.a.at(phi) * nalgebra::DVector::from_column_slice(x)
            + self.bd.at(phi) * nalgebra::DVector::from_column_slice(y_delayed)
            + self.bf.at(phi) * nalgebra::DVector::from_column_slice(d);
        dx.as_slice().to_vec()
    }

    /// The unforced loop frozen at `phi` with `W̃`'s delayed part folded in, as a factored
    /// delay system for the Bessel–Legendre selectors.
    pub fn frozen(&self, phi: &[f64]) -> crate::lkf::LkfSystem {
        crate::lkf::LkfSystem { a: self.a.at(phi), bd: self.bd.at(phi), c: self.c.clone() }
    }
}

/// A box containing the range of φ(t) on one axis.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct BasisBox {
    /// The lower bound of each `φ_k`.
    pub lower: Vec<f64>,
    /// The upper bound of each `φ_k`.
    pub upper: Vec<f64>,
}

impl BasisBox {
    /// Its vertices (a degenerate side, `lower = upper`, is not doubled).
    pub fn vertices(&self) -> Vec<Vec<f64>> {
        self.vertices_where(|_| false)
    }

    /// Whether side `k` is symmetric about 0 (`lower = −upper`; sin and cos terms, and a
    /// zero-frequency sin's `[0, 0]`).
    pub fn is_symmetric(&self, k: usize) -> bool {
        self.lower[k] == -self.upper[k]
    }

    /// One vertex per orbit of the sign flips `φ_k → −φ_k` of the symmetric sides: those sides
    /// at their upper end, the others at both ends (docs/adaptive.md#symmetry).
    pub fn orbit_vertices(&self) -> Vec<Vec<f64>> {
        self.vertices_where(|k| self.is_symmetric(k))
    }

    fn vertices_where(&self, upper_only: impl Fn(usize) -> bool) -> Vec<Vec<f64>> {
        let mut out = vec![Vec::new()];
        for (k, (&lo, &hi)) in self.lower.iter().zip(&self.upper).enumerate() {
            let ends: &[f64] = if lo == hi || upper_only(k) { &[hi] } else { &[lo, hi] };
            out = out.into_iter().flat_map(|v| ends.iter().map(move |&e| [v.clone(), vec![e]].concat())).collect();
        }
        out
    }
}
