//! A certificate of the nominal tracking loop whose cost grows with the informed vehicles, not
//! the fleet: zero exclusion on the m×m reduction of the characteristic matrix
//! (docs/scale.md#the-zero-exclusion-certificate).
//!
//! Claim: the loop (31)/(33) with `W̃ = 0` is asymptotically stable for every constant delay in
//! `[0, τ]`. Proof: it is stable at τ = 0 (the modes `s² + Kv λ s + Kp λ`, λ ∈ spec(H), H ≻ 0);
//! its characteristic roots move continuously with τ and, the equation being retarded, none comes
//! from infinity (Michiels & Niculescu 2007, *Stability and Stabilization of Time-Delay Systems*,
//! §2.2), so stability can only be lost at a delay where a root lies on the imaginary axis. `s = 0`
//! never is one (`det(Kp H) ≠ 0`). At `s = jω`, ω > 0, with `f = ω²/(Kp + jKvω)`, the
//! characteristic matrix is `c(L − fI + zB)`, `z = e^{−jωτ'}`, and its determinant is
//! `det(X_UU) cᵐ det(B_I) det(zI − Z(f))` with the m×m matrix
//!
//! ```text
//! Z(f) = −B_I^{−1/2} (L_II − f I − P diag(1/(λ'_k − f)) Pᵀ) B_I^{−1/2},   P = L_IU V,
//! ```
//!
//! (`L_UU = V Λ' Vᵀ`; `X_UU` is invertible for ω > 0). So no root reaches the axis for any
//! τ' ≤ τ when `σ_min(e^{−jθ} I − Z(f(ω))) > 0` on the region `0 < ω`, `0 ≤ θ ≤ min(ωτ, 2π)`: the
//! zero-exclusion principle (Barmish 1994, *New Tools for Robustness of Linear Systems*, ch. 7)
//! over a compact set covered by finitely many cells. Each cell is proved by one smallest singular
//! value and explicit Lipschitz bounds:
//!
//! - in θ: `|e^{−jθ} − e^{−jθ'}| ≤ |θ − θ'|`, so σ_min moves by at most `|θ − θ'|`;
//! - in ω: `Z(f) − Z(f') = (f − f') B_I^{−1/2}(I + P diag(1/((λ'_k − f)(λ'_k − f'))) Pᵀ) B_I^{−1/2}`,
//!   bounded by `|f − f'| (β + min(π / (d d'), Σ_k w_k / (d_k d'_k)))`, `β = max 1/b_i`,
//!   `π = ‖B_I^{−1/2} P‖₂²`, `w_k = ‖B_I^{−1/2} p_k‖²`, `d_k`, `d'_k` the distances of f and f' to
//!   λ'_k (d, d' the smallest); `|f'(ω)| ≤ 2ω/|c| + Kv ω²/|c|²`; and `|λ' − f| ≥ |Im f|
//!   = Kv ω³/|c|²`.
//!
//! Above `ω_max` (the sweep's bound, `ω² > |c|(‖L‖ + ‖B‖)`) the matrix is nonsingular; below a
//! frequency `ω_lo` with `ω_lo τ ≤ π/2` one bound covers the band: `Z(0)` is the (negated,
//! scaled) Kron reduction of L, symmetric negative semidefinite, so `σ_min(zI − Z(0)) ≥ 1` for
//! `Re z ≥ 0`, and `‖Z(f) − Z(0)‖ ≤ |f|(β + π/(λ'_min(λ'_min − |f|))) ≤ 1/2` there.
//!
//! Floating point: each cell's bound must exceed an explicit roundoff allowance
//! (`ROUNDOFF_FACTOR · (n + m) · ε ·` the scale of Z and of its sensitivity to L), reported as
//! `largest_allowance`; the bounds are evaluated in double precision, not interval arithmetic.

use faer::c64;
use faer::Mat;
use serde::Serialize;

use super::linalg::{smallest_singular_value, symmetric_eigen};
use super::tracking::{CrossingCheck, TrackingProblem};
use super::DelayError;
use crate::Graph;

/// The roundoff allowance per unit of `(n + m) · ε ·` scale a cell's bound must exceed.
pub(crate) const ROUNDOFF_FACTOR: f64 = 64.0;

/// Initial frequency cells per decade of the band `[ω_lo, ω_max]` (split where needed).
const CELLS_PER_DECADE: f64 = 16.0;

/// A cell narrower than this, relative to its frequency, is not split further: the certificate
/// fails there rather than chase a root it cannot exclude.
const MIN_RELATIVE_WIDTH: f64 = 1e-12;

/// Smallest step in θ: a radius below it fails (or splits) the cell.
const MIN_THETA_STEP: f64 = 1e-13;

/// Tries of a step in θ before the cell is split (or fails).
const MAX_STEP_TRIES: usize = 60;

/// Fractions `1 − δ` of the exact margin [`ZeroExclusion::max_delay`] tries, closest first.
pub(crate) const MARGIN_FRACTIONS: [f64; 6] = [1.0 - 1e-4, 1.0 - 1e-3, 0.99, 0.9, 0.8, 0.5];

/// Evaluations (smallest singular values) the default settings allow one certificate.
pub(crate) const DEFAULT_MAX_EVALUATIONS: usize = 2_000_000;

/// What a certificate may spend.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZeroExclusionSettings {
    /// Most smallest-singular-value evaluations, after which the certificate gives up
    /// ([`ExclusionVerdict::Budget`], never a claim about the loop).
    pub max_evaluations: usize,
}

impl Default for ZeroExclusionSettings {
    fn default() -> Self {
        Self { max_evaluations: DEFAULT_MAX_EVALUATIONS }
    }
}

crate::report::named_kinds! {
    ExclusionVerdict { Certified => "certified", NotExcluded => "not-excluded", Budget => "budget" }
}

/// How a zero-exclusion certificate ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExclusionVerdict {
    /// Every cell of the region is proved: no characteristic root on the axis for τ' ≤ τ.
    Certified,
    /// At `closest` the bound did not exceed the allowance even on the narrowest cell: a root
    /// may lie in the region (it does when τ is past the exact margin). Not a proof of a root.
    NotExcluded,
    /// The evaluation budget ran out first: nothing is claimed either way.
    Budget,
}

/// A point of the region and the smallest singular value there.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RegionPoint {
    /// Frequency ω (rad/s).
    pub omega: f64,
    /// Phase θ = ωτ' of the delay factor `z = e^{−jθ}`.
    pub theta: f64,
    /// `σ_min(e^{−jθ} I − Z(f(ω)))`.
    pub sigma: f64,
}

/// The outcome of [`ZeroExclusion::certify`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ZeroExclusionCertificate {
    /// The delay bound τ: the claim covers every constant delay in `[0, τ]`.
    pub tau: f64,
    /// True only with [`ExclusionVerdict::Certified`].
    pub certified: bool,
    /// How it ended.
    pub verdict: ExclusionVerdict,
    /// `(0, ω_lo]` is proved by one bound (no cells).
    pub omega_low: f64,
    /// Above `ω_max` the characteristic matrix is nonsingular by a norm bound.
    pub omega_max: f64,
    /// Frequency cells proved (after splits).
    pub cells: usize,
    /// Cells split because the frequency bound dominated.
    pub splits: usize,
    /// Smallest singular values evaluated.
    pub evaluations: usize,
    /// The evaluated point with the smallest σ_min: where the certificate is tightest, or where it
    /// failed (`verdict` not certified).
    pub closest: Option<RegionPoint>,
    /// The largest roundoff allowance a cell's bound had to exceed.
    pub largest_allowance: f64,
    /// Informed vehicles m (the size of Z) and vehicles n.
    pub informed: usize,
    /// Vehicles n.
    pub vehicles: usize,
}

/// The largest certified fraction of a given delay (the exact margin), from [`ZeroExclusion::max_delay`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MaxZeroExclusion {
    /// The largest certified delay tried, `None` when none of `MARGIN_FRACTIONS` was.
    pub tau: Option<f64>,
    /// Its certificate (of the last one tried when none certified).
    pub certificate: ZeroExclusionCertificate,
    /// Every delay tried and whether it certified, in order.
    pub tried: Vec<TriedDelay>,
}

/// One delay [`ZeroExclusion::max_delay`] tried.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TriedDelay {
    /// The delay \[s\].
    pub tau: f64,
    /// Its fraction of the upper bracket (the exact margin).
    pub fraction: f64,
    /// How its certificate ended.
    pub verdict: ExclusionVerdict,
}

/// The nominal loop's zero-exclusion problem for given gains: the m×m reduction and the constants
/// of its Lipschitz bounds, computed once.
pub struct ZeroExclusion {
    problem: TrackingProblem,
    /// `β = max_i 1/b_i` over the informed vehicles (`‖B_I^{−1}‖`).
    beta: f64,
    /// `π ≥ ‖B_I^{−1/2} P‖₂²` (0 with every vehicle informed).
    coupling: f64,
    /// `w_k = ‖B_I^{−1/2} p_k‖²` per uninformed mode k (`p_k` the k-th column of P): the
    /// per-mode form of the coupling bound, tighter where f passes near a weakly coupled mode.
    mode_weights: Vec<f64>,
    /// `λ'_min(L_UU)` (∞ with every vehicle informed).
    lambda_uu_min: f64,
    /// `‖L‖₂`.
    laplacian_norm: f64,
}

impl std::fmt::Debug for ZeroExclusion {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ZeroExclusion").field("n", &self.problem.n).field("m", &self.informed()).finish_non_exhaustive()
    }
}

/// Z at one frequency, in the form σ_min is cheapest for.
enum ZMatrix {
    /// The m×m matrix.
    Dense(Mat<c64>),
    /// Every vehicle informed with one weight: Z is normal with eigenvalues `−(λ − f)/b`, and
    /// `σ_min(zI − Z)` is the distance of z to them.
    Normal(Vec<c64>),
}

/// Most informed vehicles with unequal weights zero exclusion accepts: below the exact margin's
/// [`super::MAX_UNEQUAL_INFORMED`], since its search evaluates an m×m complex SVD tens of
/// thousands of times (docs/scale.md: 125 s at n = 1000 with m = 100).
pub const ZERO_EXCLUSION_MAX_UNEQUAL_INFORMED: usize = 100;

/// Refuses, before any decomposition, a graph beyond [`ZERO_EXCLUSION_MAX_UNEQUAL_INFORMED`]
/// (and beyond the exact analysis's own limit).
pub(crate) fn zero_exclusion_size_check(graph: &Graph) -> Result<(), DelayError> {
    let uniform = super::exact_margin_size_check(graph)?;
    let informed = graph.informed().iter().filter(|&&v| v > 0.0).count();
    if !uniform && informed > ZERO_EXCLUSION_MAX_UNEQUAL_INFORMED {
        let cost = "the zero-exclusion certificate's search costs tens of thousands of m×m complex SVDs, m informed (measured: n = 1000 \
             with m = 100 took 125 s on 2 shared cores); the exact margin (`--methods exact`) accepts up to 200";
        return Err(DelayError::TooManyInformed { informed, n: graph.n(), limit: ZERO_EXCLUSION_MAX_UNEQUAL_INFORMED, cost });
    }
    Ok(())
}

impl ZeroExclusion {
    /// The reduction of `graph`'s loop at gains (Kp, Kv) (the exact analysis's), refused above
    /// [`ZERO_EXCLUSION_MAX_UNEQUAL_INFORMED`] informed vehicles with unequal weights.
    pub fn new(graph: &Graph, kp: f64, kv: f64) -> Result<Self, DelayError> {
        zero_exclusion_size_check(graph)?;
        let problem = TrackingProblem::new(graph, kp, kv, CrossingCheck::Witness)?;
        let beta = problem.inv_sqrt_b.iter().map(|s| s * s).fold(0.0, f64::max);
        let m = problem.l_ii.nrows();
        let ppt = problem.coupling(&vec![c64::new(1.0, 0.0); problem.p.ncols()]);
        let gram = nalgebra::DMatrix::from_fn(m, m, |r, q| ppt[(r, q)].re * problem.inv_sqrt_b[r] * problem.inv_sqrt_b[q]);
        let (gram_eigenvalues, _) = symmetric_eigen(&gram, false)?;
        // An upper bound with the eigensolver's relative error covered.
        let coupling = gram_eigenvalues.last().copied().unwrap_or(0.0).max(0.0) * (1.0 + 1e-10) + f64::MIN_POSITIVE;
        let mode_weights = (0..problem.p.ncols())
            .map(|k| (0..m).map(|r| (problem.p[(r, k)] * problem.inv_sqrt_b[r]).powi(2)).sum::<f64>() * (1.0 + 1e-12))
            .collect();
        let lambda_uu_min = problem.lambda_uu.first().copied().unwrap_or(f64::INFINITY);
        let laplacian_norm = (problem.norm_sum - problem.pinning.iter().copied().fold(0.0, f64::max)).max(0.0);
        Ok(Self { problem, beta, coupling, mode_weights, lambda_uu_min, laplacian_norm })
    }

    /// `f(ω) = ω²/(Kp + jKvω)`.
    fn f(&self, omega: f64) -> c64 {
        c64::new(self.problem.kp, self.problem.kv * omega).inv() * (omega * omega)
    }

    /// `|c(ω)| = |Kp + jKvω|`.
    fn c_norm(&self, omega: f64) -> f64 {
        self.problem.kp.hypot(self.problem.kv * omega)
    }

    fn z_matrix(&self, f: c64) -> ZMatrix {
        let p = &self.problem;
        if let Some((b, lambdas)) = &p.uniform {
            return ZMatrix::Normal(lambdas.iter().map(|&l| -(c64::new(l, 0.0) - f) / *b).collect());
        }
        let m = p.l_ii.nrows();
        let inv_d: Vec<c64> = p.lambda_uu.iter().map(|&l| (c64::new(l, 0.0) - f).inv()).collect();
        let coupling = p.coupling(&inv_d);
        ZMatrix::Dense(Mat::from_fn(m, m, |r, q| {
            let s = c64::new(p.l_ii[(r, q)], 0.0) - if r == q { f } else { c64::new(0.0, 0.0) } - coupling[(r, q)];
            -s * (p.inv_sqrt_b[r] * p.inv_sqrt_b[q])
        }))
    }

    /// `σ_min(e^{−jθ} I − Z)`.
    fn sigma(z: &ZMatrix, theta: f64) -> Result<f64, DelayError> {
        let e = c64::new(theta.cos(), -theta.sin());
        match z {
            ZMatrix::Normal(eigenvalues) => Ok(eigenvalues.iter().map(|&zeta| (e - zeta).norm()).fold(f64::INFINITY, f64::min)),
            ZMatrix::Dense(zm) => {
                let m = zm.nrows();
                let a = Mat::from_fn(m, m, |r, q| if r == q { e - zm[(r, q)] } else { -zm[(r, q)] });
                smallest_singular_value(a.as_ref())
            }
        }
    }

    fn frobenius(z: &ZMatrix) -> f64 {
        match z {
            ZMatrix::Normal(e) => e.iter().map(|v| v.norm()).fold(0.0, f64::max),
            ZMatrix::Dense(m) => m.norm_l2(),
        }
    }

    /// `min_k |λ'_k − f|` (∞ with every vehicle informed).
    fn distance_to_uninformed_spectrum(&self, f: c64) -> f64 {
        self.problem.lambda_uu.iter().map(|&l| (c64::new(l, 0.0) - f).norm()).fold(f64::INFINITY, f64::min)
    }

    /// `ω_lo`: the largest ω ≤ min(ω_max, π/(2τ)) with `|f|(β + π/(λ'_min(λ'_min − |f|))) ≤ 1/2`
    /// (the left side increases with ω).
    fn low_band(&self, tau: f64) -> f64 {
        let cap = self.problem.omega_max.min(if tau > 0.0 { std::f64::consts::FRAC_PI_2 / tau } else { f64::INFINITY });
        let bound = |omega: f64| {
            let f = self.f(omega).norm();
            if f >= self.lambda_uu_min {
                return f64::INFINITY;
            }
            f * (self.beta + self.coupling_bound(|l| (l, l - f)))
        };
        if bound(cap) <= 0.5 {
            return cap;
        }
        let (mut lo, mut hi) = (0.0, cap);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if bound(mid) <= 0.5 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    }

    /// Proves, or fails to prove, that no characteristic root reaches the imaginary axis for any
    /// constant delay in `[0, tau]` (module docs).
    pub fn certify(&self, tau: f64, settings: &ZeroExclusionSettings) -> Result<ZeroExclusionCertificate, DelayError> {
        if !tau.is_finite() || tau < 0.0 {
            return Err(DelayError::InvalidDelay(tau));
        }
        let omega_max = self.problem.omega_max * (1.0 + 1e-6);
        let omega_low = if tau == 0.0 { omega_max } else { self.low_band(tau) };
        let mut run = Run::new(self, tau, settings);
        let mut stack = initial_cells(omega_low, omega_max);
        while let Some((w1, w2)) = stack.pop() {
            match run.cell(w1, w2)? {
                CellOutcome::Proved => run.cells += 1,
                CellOutcome::Split => {
                    run.splits += 1;
                    let mid = 0.5 * (w1 + w2);
                    stack.push((mid, w2));
                    stack.push((w1, mid));
                }
                CellOutcome::Stop(verdict) => return Ok(run.finish(verdict, omega_low, omega_max)),
            }
        }
        Ok(run.finish(ExclusionVerdict::Certified, omega_low, omega_max))
    }

    /// The largest of `MARGIN_FRACTIONS · upper` that certifies, closest to `upper` first (`upper`
    /// is the exact margin: no certificate may exceed it).
    pub fn max_delay(&self, upper: f64, settings: &ZeroExclusionSettings) -> Result<MaxZeroExclusion, DelayError> {
        if !upper.is_finite() || upper <= 0.0 {
            return Err(DelayError::InvalidDelay(upper));
        }
        let mut tried = Vec::new();
        let mut last = None;
        for fraction in MARGIN_FRACTIONS {
            let certificate = self.certify(fraction * upper, settings)?;
            tried.push(TriedDelay { tau: certificate.tau, fraction, verdict: certificate.verdict });
            if certificate.certified {
                return Ok(MaxZeroExclusion { tau: Some(certificate.tau), certificate, tried });
            }
            last = Some(certificate);
        }
        let certificate = last.expect("MARGIN_FRACTIONS is not empty");
        Ok(MaxZeroExclusion { tau: None, certificate, tried })
    }

    /// Vehicles n.
    pub fn vehicles(&self) -> usize {
        self.problem.n
    }

    /// Informed vehicles m.
    pub fn informed(&self) -> usize {
        self.problem.l_ii.nrows()
    }

    /// `σ_min(e^{−jθ} I − Z(f(ω)))` at one point (for tests and second routes).
    pub fn sigma_at(&self, omega: f64, theta: f64) -> Result<f64, DelayError> {
        Self::sigma(&self.z_matrix(self.f(omega)), theta)
    }

    /// The bound on `‖Z(f(ω)) − Z(f(ω_c))‖₂` the certificate uses over the cell `[w1, w2]` (ω_c its
    /// middle), for tests of the bound.
    pub fn frequency_bound(&self, w1: f64, w2: f64) -> f64 {
        self.cell_bounds(w1, w2).1
    }

    /// A bound on `‖B_I^{−1/2} P diag(1/(a_k b_k)) Pᵀ B_I^{−1/2}‖₂` given lower bounds
    /// `(a_k, b_k) = distances(λ'_k)`: the smaller of `π / (min a · min b)` and the per-mode sum
    /// `Σ w_k / (a_k b_k)` (triangle inequality over the rank-one terms).
    fn coupling_bound(&self, distances: impl Fn(f64) -> (f64, f64)) -> f64 {
        let (mut sum, mut min_a, mut min_b) = (0.0, f64::INFINITY, f64::INFINITY);
        for (&l, &w) in self.problem.lambda_uu.iter().zip(&self.mode_weights) {
            let (a, b) = distances(l);
            sum += w / (a * b);
            min_a = min_a.min(a);
            min_b = min_b.min(b);
        }
        if self.mode_weights.is_empty() {
            return 0.0;
        }
        sum.min(self.coupling / (min_a * min_b))
    }

    /// `(f(ω_c), the frequency bound, d_c)` of the cell `[w1, w2]`.
    fn cell_bounds(&self, w1: f64, w2: f64) -> (c64, f64, f64) {
        let (wc, hw) = (0.5 * (w1 + w2), 0.5 * (w2 - w1));
        let c1 = self.c_norm(w1);
        let kv = self.problem.kv;
        let df = hw * (2.0 * w2 / c1 + kv * w2 * w2 / (c1 * c1));
        let fc = self.f(wc);
        let dc = self.distance_to_uninformed_spectrum(fc);
        let im_floor = kv * w1 * w1 * w1 / (c1 * c1);
        let tail = self.coupling_bound(|l| {
            let d = (c64::new(l, 0.0) - fc).norm();
            (d, (d - df).max(im_floor))
        });
        (fc, df * (self.beta + tail), dc)
    }
}

/// Geometric cells from `lo` to `hi`, returned so that popping takes the lowest first.
fn initial_cells(lo: f64, hi: f64) -> Vec<(f64, f64)> {
    if lo >= hi {
        return Vec::new();
    }
    let decades = (hi / lo).log10();
    let count = ((decades * CELLS_PER_DECADE).ceil() as usize).max(16);
    let ratio = (hi / lo).powf(1.0 / count as f64);
    let mut edges: Vec<f64> = (0..=count).map(|k| lo * ratio.powi(k as i32)).collect();
    edges[0] = lo;
    edges[count] = hi;
    edges.windows(2).rev().map(|w| (w[0], w[1])).collect()
}

enum CellOutcome {
    Proved,
    Split,
    Stop(ExclusionVerdict),
}

/// One certificate's running state.
struct Run<'a> {
    problem: &'a ZeroExclusion,
    tau: f64,
    settings: &'a ZeroExclusionSettings,
    cells: usize,
    splits: usize,
    evaluations: usize,
    closest: Option<RegionPoint>,
    largest_allowance: f64,
}

impl<'a> Run<'a> {
    fn new(problem: &'a ZeroExclusion, tau: f64, settings: &'a ZeroExclusionSettings) -> Self {
        Self { problem, tau, settings, cells: 0, splits: 0, evaluations: 0, closest: None, largest_allowance: 0.0 }
    }

    fn finish(self, verdict: ExclusionVerdict, omega_low: f64, omega_max: f64) -> ZeroExclusionCertificate {
        ZeroExclusionCertificate {
            tau: self.tau,
            certified: verdict == ExclusionVerdict::Certified,
            verdict,
            omega_low,
            omega_max,
            cells: self.cells,
            splits: self.splits,
            evaluations: self.evaluations,
            closest: self.closest,
            largest_allowance: self.largest_allowance,
            informed: self.problem.informed(),
            vehicles: self.problem.vehicles(),
        }
    }

    fn evaluate(&mut self, z: &ZMatrix, omega: f64, theta: f64) -> Result<f64, DelayError> {
        self.evaluations += 1;
        let sigma = ZeroExclusion::sigma(z, theta)?;
        if self.closest.is_none_or(|c| sigma < c.sigma) {
            self.closest = Some(RegionPoint { omega, theta, sigma });
        }
        Ok(sigma)
    }

    /// Covers `θ ∈ [0, min(w2 τ, 2π)]` for every ω in `[w1, w2]` by balls around samples at the
    /// cell's middle, or says why not.
    fn cell(&mut self, w1: f64, w2: f64) -> Result<CellOutcome, DelayError> {
        let ze = self.problem;
        let wc = 0.5 * (w1 + w2);
        let (fc, e_omega, dc) = ze.cell_bounds(w1, w2);
        let z = ze.z_matrix(fc);
        let sensitivity = if dc.is_finite() { ze.coupling * (1.0 / dc + ze.laplacian_norm / (dc * dc)) } else { 0.0 };
        let scale = 1.0 + ZeroExclusion::frobenius(&z) + ze.beta * (ze.laplacian_norm + fc.norm()) + sensitivity;
        let allowance = ROUNDOFF_FACTOR * (ze.problem.n + ze.informed()) as f64 * f64::EPSILON * scale;
        self.largest_allowance = self.largest_allowance.max(allowance);
        let theta_end = (w2 * self.tau).min(std::f64::consts::TAU);
        let splittable = 0.5 * (w2 - w1) > MIN_RELATIVE_WIDTH * wc;
        // Why a sample's radius is too small: the frequency bound (split) or σ itself (stop).
        let too_small = |sigma: f64| {
            if splittable && e_omega >= 0.25 * sigma {
                CellOutcome::Split
            } else {
                CellOutcome::Stop(ExclusionVerdict::NotExcluded)
            }
        };
        let mut covered;
        let mut step;
        {
            let sigma = self.evaluate(&z, wc, 0.0)?;
            let r = sigma - e_omega - allowance;
            if r <= MIN_THETA_STEP {
                return Ok(too_small(sigma));
            }
            covered = r;
            step = r;
        }
        while covered < theta_end {
            if self.evaluations >= self.settings.max_evaluations {
                return Ok(CellOutcome::Stop(ExclusionVerdict::Budget));
            }
            let mut tries = 0;
            loop {
                let theta = (covered + step).min(theta_end);
                let sigma = self.evaluate(&z, wc, theta)?;
                let r = sigma - e_omega - allowance;
                if r > theta - covered {
                    covered = theta + r;
                    step = r;
                    break;
                }
                tries += 1;
                // Halve toward the covered edge (a step of r itself can stall where σ falls at
                // the Lipschitz rate).
                step = 0.5 * if r > 0.0 { r } else { theta - covered };
                if step <= MIN_THETA_STEP || tries >= MAX_STEP_TRIES {
                    return Ok(too_small(sigma));
                }
            }
        }
        Ok(CellOutcome::Proved)
    }
}
