//! The nominal tracking loop: paper (31)/(33) with `W̃ = 0`,
//! `Ė = A0 E + A1 E(t − τ)`, `A0 = M⊗I − NK⊗L`, `A1 = −NK⊗B`, `E = [E_p; E_v]`,
//! `M = [[0,1],[0,0]]`, `N = [0;1]`, `K = [Kp Kv]` (`kron(small, graph)` convention).
//!
//! Its characteristic function factors through the n×n matrix
//! `det(sI − A0 − A1 e^{−sτ}) = det(s²I + (Kp + Kv s)(L + B e^{−sτ}))` (block determinant with
//! the commuting block `sI`). With `c = Kp + Kv s` and `X(s) = s²I + cL`, a root with delay τ is
//! an `s` at which `μ = e^{sτ}` is an eigenvalue of `−c X^{−1} B`. At `s = jω`, ω > 0,
//! `X = −ω²I + cL` is invertible (`Im(cλ) = Kv ω λ ≠ 0` for λ > 0, and `−ω² ≠ 0` for λ = 0). The
//! crossing values `z = 1/μ` are the finite generalized eigenvalues of `(−ω²I + cL, −cB)`
//! (docs/derivations.md#characteristic-equation-and-the-n-by-n-reduction); they are computed without a generalized eigensolver, as the eigenvalues of an m×m
//! matrix (m informed vehicles, `b_i > 0`) built from the Schur complement of the uninformed block
//! (see `TrackingProblem::mu`). The z form stays bounded as ω → 0, where the λ = 0 mode's μ blows
//! up, so no accuracy is lost there.
//!
//! Frequency bound: `ω² v = c (L + zB) v` with `|z| = 1`, `‖v‖ = 1` gives `ω² ≤ |c| ρ`,
//! `ρ = λ_max(L) + max b_i`, so `ω² ≤ (Kv²ρ² + √(Kv⁴ρ⁴ + 4Kp²ρ²))/2`.

use faer::c64;
use faer::Mat;
use nalgebra::{DMatrix, SymmetricEigen};

use super::exact::{analyze, MuProblem, RootsAtZero};
use super::linalg::{complex_eigenvalues, smallest_singular_value};
use super::{DelayError, DelayMarginReport, DelaySystem};
use crate::Graph;

fn check_gains(kp: f64, kv: f64) -> Result<(), DelayError> {
    for (name, value) in [("Kp", kp), ("Kv", kv)] {
        if !value.is_finite() || value <= 0.0 {
            return Err(DelayError::InvalidGain { name, value });
        }
    }
    Ok(())
}

/// The 2n-dimensional delay system `Ė = A0 E + A1 E(t − τ)` of the nominal loop (31)/(33).
pub fn tracking_delay_system(graph: &Graph, kp: f64, kv: f64) -> Result<DelaySystem, DelayError> {
    check_gains(kp, kv)?;
    // A0 = M ⊗ I − NK ⊗ L (neighbours, undelayed), A1 = −NK ⊗ B (the delayed target term).
    let a0 = crate::closed_loop::closed_loop(kp, kv, &graph.laplacian());
    let a1 = -crate::closed_loop::feedback(kp, kv, &graph.pinning());
    DelaySystem::new(a0, a1)
}

/// The n×n reduction of the tracking loop's crossing problem, in the z form (module docs).
struct TrackingProblem {
    kp: f64,
    kv: f64,
    /// `L_II`, m×m (informed rows and columns).
    l_ii: DMatrix<f64>,
    /// Eigenvalues λ' of `L_UU` (uninformed block; positive definite for a connected graph).
    lambda_uu: Vec<f64>,
    /// `P = L_IU V`, m×(n−m), with `L_UU = V Λ' Vᵀ`.
    p: DMatrix<f64>,
    /// `b_i^{−1/2}` of the informed vehicles.
    inv_sqrt_b: Vec<f64>,
    /// Eigenvalues of H = L + B (the loop at τ = 0 has modes s² + Kv λ s + Kp λ).
    h_eigenvalues: Vec<f64>,
    /// Every vehicle informed with the same weight b (B = bI, the only case where L and B
    /// commute on a connected graph): `(b, spec(L))`, for the per-mode closed form of `mu`.
    uniform: Option<(f64, Vec<f64>)>,
    /// L and the b_i, for the residual of the characteristic matrix `−ω²I + c(L + zB)`.
    laplacian: DMatrix<f64>,
    pinning: Vec<f64>,
    /// `‖L‖₂ + ‖B‖₂`.
    norm_sum: f64,
    omega_max: f64,
    n: usize,
}

impl TrackingProblem {
    fn new(graph: &Graph, kp: f64, kv: f64) -> Result<Self, DelayError> {
        check_gains(kp, kv)?;
        let n = graph.n();
        let l = graph.laplacian();
        let b = graph.informed();
        let informed: Vec<usize> = (0..n).filter(|&i| b[i] > 0.0).collect();
        let uninformed: Vec<usize> = (0..n).filter(|&i| b[i] == 0.0).collect();
        let sub = |rows: &[usize], cols: &[usize]| DMatrix::from_fn(rows.len(), cols.len(), |r, k| l[(rows[r], cols[k])]);
        // nalgebra's eigensolver rejects an empty matrix (every vehicle informed).
        let (lambda_uu, p) = if uninformed.is_empty() {
            (Vec::new(), DMatrix::zeros(informed.len(), 0))
        } else {
            let l_uu = SymmetricEigen::new(sub(&uninformed, &uninformed));
            (l_uu.eigenvalues.iter().copied().collect(), sub(&informed, &uninformed) * &l_uu.eigenvectors)
        };
        let l_eigenvalues: Vec<f64> = SymmetricEigen::new(l.clone()).eigenvalues.iter().copied().collect();
        let rho = l_eigenvalues.iter().copied().fold(f64::NEG_INFINITY, f64::max) + b.max();
        let norm_sum = rho;
        let uniform = (uninformed.is_empty() && b.max() == b.min()).then(|| (b[0], l_eigenvalues));
        let (kv2r2, kp2r2) = (kv * kv * rho * rho, kp * kp * rho * rho);
        let omega_max = ((kv2r2 + (kv2r2 * kv2r2 + 4.0 * kp2r2).sqrt()) / 2.0).sqrt();
        Ok(Self {
            kp,
            kv,
            l_ii: sub(&informed, &informed),
            lambda_uu,
            p,
            inv_sqrt_b: informed.iter().map(|&i| 1.0 / b[i].sqrt()).collect(),
            h_eigenvalues: SymmetricEigen::new(graph.h()).eigenvalues.iter().copied().collect(),
            omega_max,
            n,
            uniform,
            laplacian: l.clone(),
            pinning: b.iter().copied().collect(),
            norm_sum,
        })
    }
}

impl MuProblem for TrackingProblem {
    /// `μ = 1/z` for the eigenvalues z of `Z = −(1/c) B_I^{−1/2} S B_I^{−1/2}`, where
    /// `S = cL_II − ω²I − c² P diag(1/(cλ' − ω²)) Pᵀ` is the Schur complement of the uninformed
    /// block of `X = cL − ω²I`: `det(X + czB) = det(X_UU) det(S + czB_I)`. Z stays bounded as
    /// ω → 0 (where the μ of the λ = 0 mode blows up), so the moduli near 1 are accurate.
    ///
    /// With `B = bI` (every vehicle informed, equal weights) L and B commute and Z is
    /// `−(L − (ω²/c) I)/b`: its eigenvalues are `z = −(λ − ω²/c)/b`, λ ∈ spec(L), one per mode
    /// `s² + c(λ + b e^{−sτ})`, with no eigenvalue problem per frequency.
    fn mu(&self, omega: f64) -> Result<Vec<c64>, DelayError> {
        let c = c64::new(self.kp, self.kv * omega);
        let w2 = omega * omega;
        if let Some((b, lambdas)) = &self.uniform {
            let shift = c.inv() * w2;
            return Ok(lambdas
                .iter()
                .map(|&l| {
                    let z = (shift - l) / *b;
                    if z == c64::new(0.0, 0.0) {
                        c64::new(f64::INFINITY, 0.0)
                    } else {
                        z.inv()
                    }
                })
                .collect());
        }
        let m = self.l_ii.nrows();
        let c2_inv_d: Vec<c64> = self.lambda_uu.iter().map(|&l| c * c / (c * l - w2)).collect();
        let scale = -c.inv();
        let z = Mat::from_fn(m, m, |r, q| {
            let mut s = c * self.l_ii[(r, q)] - if r == q { w2 } else { 0.0 };
            for (k, &d) in c2_inv_d.iter().enumerate() {
                s -= d * (self.p[(r, k)] * self.p[(q, k)]);
            }
            scale * s * (self.inv_sqrt_b[r] * self.inv_sqrt_b[q])
        });
        Ok(complex_eigenvalues(z.as_ref())?
            .into_iter()
            .map(|z| if z == c64::new(0.0, 0.0) { c64::new(f64::INFINITY, 0.0) } else { z.inv() })
            .collect())
    }

    /// `σ_min(−ω²I + c(L + zB)) / (ω² + |c|(‖L‖₂ + ‖B‖₂))`; with `B = bI` the matrix is
    /// diagonalized by the (orthogonal) eigenvectors of L, so `σ_min = min_λ |−ω² + c(λ + bz)|`.
    fn matrix_residual(&self, omega: f64, z: c64) -> Result<f64, DelayError> {
        let c = c64::new(self.kp, self.kv * omega);
        let w2 = omega * omega;
        let scale = (w2 + c.norm() * self.norm_sum).max(f64::MIN_POSITIVE);
        if let Some((b, lambdas)) = &self.uniform {
            let s = lambdas.iter().map(|&l| (c * (l + b * z) - w2).norm()).fold(f64::INFINITY, f64::min);
            return Ok(s / scale);
        }
        let n = self.n;
        let m = Mat::from_fn(n, n, |i, j| {
            let diagonal = if i == j { c * z * self.pinning[i] - w2 } else { c64::new(0.0, 0.0) };
            c * self.laplacian[(i, j)] + diagonal
        });
        Ok(smallest_singular_value(m.as_ref())? / scale)
    }

    fn omega_max(&self) -> f64 {
        self.omega_max
    }

    fn dim(&self) -> usize {
        2 * self.n
    }

    fn roots_at_zero(&self) -> Result<RootsAtZero, DelayError> {
        // Modes s² + Kv λ s + Kp λ, λ ∈ spec(H).
        let mut roots = Vec::with_capacity(2 * self.n);
        for &l in &self.h_eigenvalues {
            let (p, q) = (self.kv * l, self.kp * l);
            let disc = c64::new(p * p - 4.0 * q, 0.0).sqrt();
            roots.push((c64::new(-p, 0.0) + disc) / 2.0);
            roots.push((c64::new(-p, 0.0) - disc) / 2.0);
        }
        let scale = self.h_eigenvalues.iter().fold(1.0f64, |a, &l| a.max(l)) * (self.kp + self.kv);
        Ok(RootsAtZero::from_eigenvalues(&roots, scale))
    }
}

/// The exact delay margin of the nominal tracking loop (and every crossing, and its stability
/// windows), through the n×n reduction. `report.dim` is 2n.
pub fn tracking_exact_margin(graph: &Graph, kp: f64, kv: f64) -> Result<DelayMarginReport, DelayError> {
    analyze(&TrackingProblem::new(graph, kp, kv)?)
}
