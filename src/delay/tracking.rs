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
//! `ρ ≥ λ_max(L) + max b_i`, so `ω² ≤ (Kv²ρ² + √(Kv⁴ρ⁴ + 4Kp²ρ²))/2`. With every vehicle informed
//! with one weight ρ is that sum; otherwise `λ_max(H) + max b_i` (H = L + B ⪰ L), which spares an
//! n×n eigenvalue problem (seconds at n = 2000).
//!
//! Cost per frequency at m informed vehicles: the Schur complement's `P diag(d) Pᵀ`, two real
//! products of m²(n − m) each, and the m×m complex eigenvalue problem.

use faer::linalg::matmul::matmul;
use faer::{c64, Accum, Mat, Par};
use nalgebra::DMatrix;

use super::exact::{analyze, slowest_root, MuProblem, RootsAtZero, CROSSING_RESIDUAL_TOL};
use super::linalg::{complex_eigenvalues, smallest_right_singular_vector, smallest_singular_value, symmetric_eigen};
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
    // The loop's entries are the gains times those of L and B: name the gain, not an entry the
    // user never wrote, when they exceed what the system accepts.
    let (l, b) = (graph.laplacian(), graph.pinning());
    let graph_scale = graph.gain_scale();
    for (name, value) in [("Kp", kp), ("Kv", kv)] {
        let entry = value * graph_scale;
        if entry > super::system::MAX_ENTRY {
            return Err(DelayError::GainTooLarge { name, value, entry, graph_scale });
        }
    }
    // A0 = M ⊗ I − NK ⊗ L (neighbours, undelayed), A1 = −NK ⊗ B (the delayed target term).
    let a0 = crate::model::closed_loop(kp, kv, &l);
    let a1 = -crate::model::feedback(kp, kv, &b);
    DelaySystem::new(a0, a1)
}

/// Most informed vehicles the sweep accepts when their weights differ (or not every vehicle is
/// informed): every frequency then costs an m×m complex eigenvalue problem and the Schur
/// complement's two m×m×(n−m) products (m informed vehicles), and a sweep takes about 500
/// frequencies. Measured (release, 2 cores, idle, medians of 3; docs/scale.md): n = 1000 with
/// m = 100 in 1.0 s, n = 2000 with m = 200 in 6.1 s (22 s under a load average of 6–7), the m×m
/// eigenvalue problem the largest part (it grows as m³). With every vehicle informed with one weight the closed
/// form per mode has no such limit.
pub const MAX_UNEQUAL_INFORMED: usize = 200;

/// The cost behind [`MAX_UNEQUAL_INFORMED`], as the refusal states it.
const EXACT_COST: &str = "every frequency of the exact sweep costs an m×m complex eigenvalue problem, m informed (measured: n = 2000 \
     with m = 200 took 6.1 s on 2 idle cores, and the eigenvalue problem grows as m³)";

/// Smallest `λ_min(H)/λ_max(H)` (`H = L + B`) the exact analysis accepts. The slow mode crosses
/// the axis near `√(Kp λ_min(H))`, where the crossing's phase is computed to about `ε·cond(H)`, and
/// the delay `phase/ω` to that relative accuracy. Measured on the unit path with one informed
/// vehicle (Kp = 1, Kv = 2, margin → 2 s as the weight b → 0): b = 1e-9 (ratio 1.1e-10) gives
/// 2 s to 1e-9; b = 1e-11 gave 1.99997 s, 1e-15 gave 1.797 s; and before the sweep reached below
/// 1e-6 ω_max, b ≤ 1e-10 printed "stable for every delay".
pub(crate) const MIN_PINNING_CONDITIONING: f64 = 1e-10;

/// The n×n reduction of the tracking loop's crossing problem, in the z form (module docs).
pub(super) struct TrackingProblem {
    pub(super) kp: f64,
    pub(super) kv: f64,
    /// `L_II`, m×m (informed rows and columns).
    pub(super) l_ii: DMatrix<f64>,
    /// Eigenvalues λ' of `L_UU` (uninformed block; positive definite for a connected graph).
    pub(super) lambda_uu: Vec<f64>,
    /// `V`, the orthonormal eigenvectors of `L_UU = V Λ' Vᵀ` (for the witness vector).
    pub(super) v_uu: Mat<f64>,
    /// `P = L_IU V`, m×(n−m).
    pub(super) p: Mat<f64>,
    pub(super) informed: Vec<usize>,
    pub(super) uninformed: Vec<usize>,
    /// `b_i^{−1/2}` of the informed vehicles.
    pub(super) inv_sqrt_b: Vec<f64>,
    /// `(λ_min(H), λ_max(H))`, H = L + B: the loop at τ = 0 has modes s² + Kv λ s + Kp λ.
    h_range: (f64, f64),
    /// Every vehicle informed with the same weight b (B = bI, the only case where L and B
    /// commute on a connected graph): `(b, spec(L))`, for the per-mode closed form of `mu`.
    pub(super) uniform: Option<(f64, Vec<f64>)>,
    /// The nonzero entries `(i, j, L_ij)` of L and the b_i, for the characteristic matrix
    /// `−ω²I + c(L + zB)` applied to a witness vector.
    pub(super) laplacian_entries: Vec<(usize, usize, f64)>,
    pub(super) pinning: Vec<f64>,
    /// `‖L‖₂ + ‖B‖₂`.
    pub(super) norm_sum: f64,
    pub(super) omega_max: f64,
    pub(super) n: usize,
    check: CrossingCheck,
}

/// How a refined crossing is confirmed on the characteristic matrix `M = −ω²I + c(L + zB)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CrossingCheck {
    /// `‖M x‖/‖x‖` for a witness vector x (the null vector the reduction predicts, from the m×m
    /// Schur complement's smallest singular vector): an upper bound on `σ_min(M)`, so a small value
    /// proves M singular to that accuracy; O(n²) per crossing. Falls back to [`CrossingCheck::Svd`]
    /// when the bound fails the tolerance and n ≤ [`DENSE_CHECK_MAX_N`].
    Witness,
    /// `σ_min(M)` by a dense SVD of the n×n matrix, O(n³) per crossing (n = 1000: seconds each).
    Svd,
}

/// Largest n for which a failed witness bound is re-decided by the dense SVD of M.
pub const DENSE_CHECK_MAX_N: usize = 400;

/// Refuses, before any decomposition, a graph beyond [`MAX_UNEQUAL_INFORMED`]; returns whether
/// every vehicle is informed with one weight (the closed form per mode, no limit).
pub(crate) fn exact_margin_size_check(graph: &Graph) -> Result<bool, DelayError> {
    let b = graph.informed();
    let informed = b.iter().filter(|&&v| v > 0.0).count();
    let uniform = informed == graph.n() && b.max() == b.min();
    if !uniform && informed > MAX_UNEQUAL_INFORMED {
        return Err(DelayError::TooManyInformed { informed, n: graph.n(), limit: MAX_UNEQUAL_INFORMED, cost: EXACT_COST });
    }
    Ok(uniform)
}

impl TrackingProblem {
    pub(super) fn new(graph: &Graph, kp: f64, kv: f64, check: CrossingCheck) -> Result<Self, DelayError> {
        check_gains(kp, kv)?;
        let n = graph.n();
        let l = graph.laplacian();
        let b = graph.informed();
        let informed: Vec<usize> = (0..n).filter(|&i| b[i] > 0.0).collect();
        let uninformed: Vec<usize> = (0..n).filter(|&i| b[i] == 0.0).collect();
        let uniform = exact_margin_size_check(graph)?;
        let sub = |rows: &[usize], cols: &[usize]| DMatrix::from_fn(rows.len(), cols.len(), |r, k| l[(rows[r], cols[k])]);
        // The two decompositions side by side (at n = 2000 each takes seconds). With every vehicle
        // informed with one weight b, spec(H) = spec(L) + b; otherwise only H's is needed (`rho`).
        let l_uu = sub(&uninformed, &uninformed);
        let (uu, spectrum) = rayon::join(
            || symmetric_eigen(&l_uu, true),
            || if uniform { symmetric_eigen(&l, false) } else { symmetric_eigen(&graph.h(), false) },
        );
        let ((lambda_uu, v_uu), (spectrum, _)) = (uu?, spectrum?);
        let v_uu = v_uu.ok_or_else(|| DelayError::Eigen("eigenvectors of L_UU were not returned".into()))?;
        let (l_eigenvalues, h_eigenvalues) = if uniform {
            let h = spectrum.iter().map(|l| l + b[0]).collect();
            (Some(spectrum), h)
        } else {
            (None, spectrum)
        };
        let l_iu = sub(&informed, &uninformed);
        let l_iu = Mat::from_fn(l_iu.nrows(), l_iu.ncols(), |r, q| l_iu[(r, q)]);
        let mut p = Mat::zeros(informed.len(), uninformed.len());
        matmul(p.as_mut(), Accum::Replace, l_iu.as_ref(), v_uu.as_ref(), 1.0, Par::Seq);
        // ρ ≥ ‖L‖₂ + max b_i: λ_max(L) when it is computed, else λ_max(H) ≥ λ_max(L) (B ⪰ 0).
        let top = l_eigenvalues.as_ref().unwrap_or(&h_eigenvalues).last().copied().unwrap_or(0.0);
        let rho = top + b.max();
        let (kv2r2, kp2r2) = (kv * kv * rho * rho, kp * kp * rho * rho);
        let omega_max = ((kv2r2 + (kv2r2 * kv2r2 + 4.0 * kp2r2).sqrt()) / 2.0).sqrt();
        // The slow mode s ≈ ±j√(Kp λ_min(H)) crosses the axis near that frequency; with λ_min(H)
        // within rounding of 0 relative to λ_max(H), neither it nor its crossing delay is
        // resolved in double precision (measured: an informed weight of 1e-15 on a unit path gave
        // a margin of 1.80 s for the true 2.0 s, and 1e-20 "stable for every delay"): refused.
        let conditioning = h_eigenvalues[0] / h_eigenvalues[n - 1];
        if conditioning.is_nan() || conditioning < MIN_PINNING_CONDITIONING {
            return Err(DelayError::PinningUnresolved { ratio: conditioning, limit: MIN_PINNING_CONDITIONING });
        }
        let laplacian_entries =
            (0..n).flat_map(|j| (0..n).map(move |i| (i, j))).filter(|&(i, j)| l[(i, j)] != 0.0).map(|(i, j)| (i, j, l[(i, j)])).collect();
        Ok(Self {
            kp,
            kv,
            l_ii: sub(&informed, &informed),
            lambda_uu,
            v_uu,
            p,
            inv_sqrt_b: informed.iter().map(|&i| 1.0 / b[i].sqrt()).collect(),
            informed,
            uninformed,
            h_range: (h_eigenvalues[0], h_eigenvalues[n - 1]),
            omega_max,
            n,
            uniform: l_eigenvalues.map(|l| (b[0], l)),
            laplacian_entries,
            pinning: b.iter().copied().collect(),
            norm_sum: rho,
            check,
        })
    }

    /// `S = cL_II − ω²I − c² P diag(1/(cλ' − ω²)) Pᵀ`, the Schur complement of the uninformed
    /// block of `X = cL − ω²I` (m×m).
    fn schur_complement(&self, omega: f64) -> Mat<c64> {
        let c = c64::new(self.kp, self.kv * omega);
        let w2 = omega * omega;
        let weights: Vec<c64> = self.lambda_uu.iter().map(|&l| c * c / (c * l - w2)).collect();
        let mut s = self.coupling(&weights);
        for r in 0..s.nrows() {
            for q in 0..s.ncols() {
                s[(r, q)] = c * self.l_ii[(r, q)] - if r == q { w2 } else { 0.0 } - s[(r, q)];
            }
        }
        s
    }

    /// `P diag(d) Pᵀ` (m×m) for complex weights `d`, one per uninformed mode: two real products
    /// (the real and imaginary parts of `d`), each `P D Pᵀ` by faer's blocked matrix product,
    /// sequential like every kernel here. This is the cost of a frequency at many informed
    /// vehicles (m²(n − m) per part).
    pub(super) fn coupling(&self, d: &[c64]) -> Mat<c64> {
        let (m, u) = (self.p.nrows(), self.p.ncols());
        let mut parts = [Mat::<f64>::zeros(m, m), Mat::<f64>::zeros(m, m)];
        let mut scaled = Mat::<f64>::zeros(m, u);
        for (k, part) in parts.iter_mut().enumerate() {
            let weight = |j: usize| if k == 0 { d[j].re } else { d[j].im };
            for j in 0..u {
                let w = weight(j);
                for r in 0..m {
                    scaled[(r, j)] = self.p[(r, j)] * w;
                }
            }
            matmul(part.as_mut(), Accum::Replace, scaled.as_ref(), self.p.transpose(), 1.0, Par::Seq);
        }
        Mat::from_fn(m, m, |r, q| c64::new(parts[0][(r, q)], parts[1][(r, q)]))
    }

    /// The vector the reduction predicts in the null space of `M = X + czB` at a crossing:
    /// `x_I` the smallest right singular vector of `S + czB_I`, and `x_U = −X_UU^{−1} X_UI x_I =
    /// −V diag(c/(cλ' − ω²)) Pᵀ x_I` (the uninformed rows of `M x = 0`).
    fn witness(&self, omega: f64, z: c64) -> Result<Vec<c64>, DelayError> {
        let c = c64::new(self.kp, self.kv * omega);
        let w2 = omega * omega;
        let mut s = self.schur_complement(omega);
        for (r, &i) in self.informed.iter().enumerate() {
            s[(r, r)] += c * z * self.pinning[i];
        }
        let x_i = smallest_right_singular_vector(s.as_ref())?;
        let t: Vec<c64> = (0..self.uninformed.len())
            .map(|k| {
                let ptx: c64 = x_i.iter().enumerate().map(|(r, &x)| x * self.p[(r, k)]).sum();
                ptx * c / (c * self.lambda_uu[k] - w2)
            })
            .collect();
        let mut x = vec![c64::new(0.0, 0.0); self.n];
        for (r, &i) in self.informed.iter().enumerate() {
            x[i] = x_i[r];
        }
        for (q, &u) in self.uninformed.iter().enumerate() {
            x[u] = -t.iter().enumerate().map(|(k, &tk)| tk * self.v_uu[(q, k)]).sum::<c64>();
        }
        Ok(x)
    }

    /// `‖M x‖/‖x‖` with `M = −ω²I + c(L + zB)` applied entry by entry from L's nonzeros.
    fn residual_ratio(&self, omega: f64, z: c64, x: &[c64]) -> f64 {
        let c = c64::new(self.kp, self.kv * omega);
        let w2 = omega * omega;
        let mut y: Vec<c64> = x.iter().zip(&self.pinning).map(|(&xi, &b)| (c * z * b - w2) * xi).collect();
        for &(i, j, l) in &self.laplacian_entries {
            y[i] += c * l * x[j];
        }
        let norm = |v: &[c64]| v.iter().map(|e| e.norm_sqr()).sum::<f64>().sqrt();
        norm(&y) / norm(x)
    }

    /// `σ_min(M)` by a dense SVD.
    fn dense_smallest_singular_value(&self, omega: f64, z: c64) -> Result<f64, DelayError> {
        let c = c64::new(self.kp, self.kv * omega);
        let w2 = omega * omega;
        let mut m = Mat::from_fn(self.n, self.n, |i, j| if i == j { c * z * self.pinning[i] - w2 } else { c64::new(0.0, 0.0) });
        for &(i, j, l) in &self.laplacian_entries {
            m[(i, j)] += c * l;
        }
        smallest_singular_value(m.as_ref())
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
        let scale = -c.inv();
        let s = self.schur_complement(omega);
        let z = Mat::from_fn(s.nrows(), s.ncols(), |r, q| scale * s[(r, q)] * (self.inv_sqrt_b[r] * self.inv_sqrt_b[q]));
        Ok(complex_eigenvalues(z.as_ref())?
            .into_iter()
            .map(|z| if z == c64::new(0.0, 0.0) { c64::new(f64::INFINITY, 0.0) } else { z.inv() })
            .collect())
    }

    /// `σ_min(M) / (ω² + |c|(‖L‖₂ + ‖B‖₂))`, `M = −ω²I + c(L + zB)`, or (the default check) the
    /// upper bound `‖M x‖/‖x‖` on it at the witness vector x: a value below the tolerance proves M
    /// that close to singular whatever route produced x. With `B = bI` the matrix is diagonalized
    /// by the (orthogonal) eigenvectors of L, so `σ_min = min_λ |−ω² + c(λ + bz)|` exactly.
    fn matrix_residual(&self, omega: f64, z: c64) -> Result<f64, DelayError> {
        let c = c64::new(self.kp, self.kv * omega);
        let w2 = omega * omega;
        let scale = (w2 + c.norm() * self.norm_sum).max(f64::MIN_POSITIVE);
        if let Some((b, lambdas)) = &self.uniform {
            let s = lambdas.iter().map(|&l| (c * (l + b * z) - w2).norm()).fold(f64::INFINITY, f64::min);
            return Ok(s / scale);
        }
        let bound = self.residual_ratio(omega, z, &self.witness(omega, z)?) / scale;
        let dense = self.check == CrossingCheck::Svd || (bound > CROSSING_RESIDUAL_TOL && self.n <= DENSE_CHECK_MAX_N);
        if dense {
            return Ok(self.dense_smallest_singular_value(omega, z)? / scale);
        }
        Ok(bound)
    }

    fn omega_max(&self) -> f64 {
        self.omega_max
    }

    fn dim(&self) -> usize {
        2 * self.n
    }

    /// The modes s² + Kv λ s + Kp λ, λ ∈ spec(H), at the two ends of the spectrum only: the real
    /// part of a mode's rightmost root is −Kv λ/2 (decreasing) for λ ≤ 4Kp/Kv² and
    /// −2Kp/(Kv + √(Kv² − 4Kp/λ)) (increasing) above, so its maximum over spec(H) (the abscissa,
    /// and the mode closest to the axis) is at λ_min(H) or λ_max(H).
    fn roots_at_zero(&self) -> Result<RootsAtZero, DelayError> {
        // The modes s² + Kv λ s + Kp λ at the ends of spec(H) (the rightmost root over λ is at an
        // end). A real pair is computed without cancellation (the small root by Vieta, q / big):
        // with Kp ≪ Kv² λ the textbook formula returns 0 for the root ≈ −Kp/Kv.
        let mut roots = Vec::with_capacity(4);
        for l in [self.h_range.0, self.h_range.1] {
            let (p, q) = (self.kv * l, self.kp * l);
            let disc = p * p - 4.0 * q;
            if disc >= 0.0 {
                let big = -(p + disc.sqrt()) / 2.0;
                roots.push(c64::new(big, 0.0));
                roots.push(c64::new(if big != 0.0 { q / big } else { 0.0 }, 0.0));
            } else {
                let im = (-disc).sqrt() / 2.0;
                roots.push(c64::new(-p / 2.0, im));
                roots.push(c64::new(-p / 2.0, -im));
            }
        }
        let scale = self.h_range.1.max(1.0) * (self.kp + self.kv);
        let counted = RootsAtZero::from_eigenvalues(&roots, scale);
        // A validated graph is connected with an informed vehicle (Assumptions 1 and 2), so
        // H = L + B is positive definite exactly (xᵀHx = ½Σ a_ij (x_i − x_j)² + Σ b_i x_i² vanishes
        // only at x = 0), whatever its computed λ_min rounds to at extreme weights. With Kp, Kv > 0
        // both coefficients of every mode are positive, so every root lies in the open left
        // half-plane (Routh–Hurwitz) however close to the axis: no tolerance decides it.
        // (The abscissa computed from a rounded λ_min can come out positive: it is then within
        // rounding of the axis, and reported as 0 rather than beside the verdict "stable".)
        debug_assert!(self.kp > 0.0 && self.kv > 0.0, "gains are checked positive");
        Ok(RootsAtZero { unstable: 0, marginal: false, abscissa: counted.abscissa.min(0.0), slowest: slowest_root(&roots) })
    }
}

/// The exact delay margin of the nominal tracking loop (and every crossing, and its stability
/// windows), through the n×n reduction, crossings confirmed by [`CrossingCheck::Witness`].
/// `report.dim` is 2n. Refused up front ([`DelayError::TooManyInformed`]) above
/// [`MAX_UNEQUAL_INFORMED`] informed vehicles unless all are informed with one weight.
pub fn tracking_exact_margin(graph: &Graph, kp: f64, kv: f64) -> Result<DelayMarginReport, DelayError> {
    tracking_exact_margin_checked(graph, kp, kv, CrossingCheck::Witness)
}

/// [`tracking_exact_margin`] with the crossings confirmed by `check` (the dense SVD is the
/// second route of the tests).
pub fn tracking_exact_margin_checked(graph: &Graph, kp: f64, kv: f64, check: CrossingCheck) -> Result<DelayMarginReport, DelayError> {
    analyze(&TrackingProblem::new(graph, kp, kv, check)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `coupling` (two blocked real products) against the sum it stands for,
    /// `Σ_k d_k p_k p_kᵀ`, on a graph with unequal informed weights.
    #[test]
    fn the_coupling_is_the_weighted_sum_of_the_outer_products() {
        let n: usize = 12;
        let adjacency: Vec<Vec<f64>> =
            (0..n).map(|i| (0..n).map(|j| if i != j && (i + 2 * j) % 5 < 2 || i.abs_diff(j) == 1 { 1.0 } else { 0.0 }).collect()).collect();
        let adjacency: Vec<Vec<f64>> = (0..n).map(|i| (0..n).map(|j| adjacency[i][j].max(adjacency[j][i])).collect()).collect();
        let informed: Vec<f64> = (0..n).map(|i| if i % 3 == 0 { 0.5 + 0.1 * i as f64 } else { 0.0 }).collect();
        let graph = Graph::new(adjacency, informed).unwrap();
        let problem = TrackingProblem::new(&graph, 1.5, 3.0, CrossingCheck::Witness).unwrap();
        let (m, u) = (problem.p.nrows(), problem.p.ncols());
        let d: Vec<c64> = (0..u).map(|k| c64::new(1.0 / (1.0 + k as f64), (k as f64 - 3.5) * 0.3)).collect();
        let fast = problem.coupling(&d);
        for r in 0..m {
            for q in 0..m {
                let sum: c64 = (0..u).map(|k| d[k] * (problem.p[(r, k)] * problem.p[(q, k)])).sum();
                assert!((fast[(r, q)] - sum).norm() <= 1e-12 * (1.0 + sum.norm()), "({r}, {q}): {:?} vs {sum:?}", fast[(r, q)]);
            }
        }
    }
}
