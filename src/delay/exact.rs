//! The exact delay margin by frequency sweeping, and the stability windows.
//!
//! # Method
//! The characteristic roots of `ẋ = A x + A_d x(t − τ)` are the zeros of
//! `det(sI − A − A_d e^{−sτ})`. A root reaches the imaginary axis at `s = jω` (ω > 0) exactly when
//! `z = e^{−jωτ}` solves `det(jωI − A − A_d z) = 0` with `|z| = 1`; for invertible `jωI − A` these
//! `z` are `1/μ` for the eigenvalues `μ(ω)` of `G(ω) = (jωI − A)^{−1} A_d`. (`s = 0` is never a
//! root when `A + A_d` is nonsingular, and `ω < 0` mirrors `ω > 0` for real systems.) So the
//! crossing frequencies are the `ω` at which some `|μ(ω)| = 1`, and their delays are
//! `τ_k = (arg μ mod 2π)/ω + 2πk/ω`, `k = 0, 1, …`.
//!
//! Bound: at a crossing, `jω v = (A + z A_d) v` with `|z| = 1`, so `ω ≤ ‖A‖₂ + ‖A_d‖₂`. The
//! sweep covers `(0, ω_max]`: a geometric grid from `ω_max·1e−8` up to the first cell of a uniform
//! grid of [`BASE_CELLS`] cells (crossings below `ω_max·1e−8`, i.e. with delays above
//! `≈ 1e8/ω_max`, are out of range).
//!
//! Not missing a crossing: the moduli `|μ|` sorted in decreasing order, `r_1(ω) ≥ … ≥ r_n(ω)`, are
//! continuous in ω, and each crossing is a zero of some `r_k − 1`. A cell whose endpoints have
//! opposite signs of `r_k − 1` brackets a crossing, which is refined by the Illinois method to
//! ~1e−13 relative in ω. A pair of crossings inside one cell (no sign change) is guarded against
//! by splitting every cell where some `r_k` comes close enough to 1 to touch it: with the slope
//! `ℓ` of `r_k` estimated on the cell and its two neighbours, the cell is split when
//! `|r_k(a) − 1| + |r_k(b) − 1| ≤ κ ℓ (b − a)` (`κ =` [`LIPSCHITZ_SAFETY`]), down to a width of
//! `ω_max·1e−10`. Cells still suspicious at that width (tangential touches, which do not change
//! stability) are counted in [`SweepStats::unresolved_cells`].
//!
//! Accepting a crossing: the refined point `(ω, z = e^{−jωτ₀})` must be a root, checked on the
//! characteristic matrix itself, independently of the eigenvalue route that found it:
//! `σ_min(jωI − A − zA_d) ≤ ` [`CROSSING_RESIDUAL_TOL`] `· (ω + ‖A‖₂ + ‖A_d‖₂)` (the tracking
//! loop uses its n×n matrix `−ω²I + c(L + zB)`, see [`Crossing::matrix_residual`]). A sign change
//! of `r_k − 1` across a *jump* of the computed moduli (two eigenvalue routes disagreeing, or one
//! failing silently) refines to the jump, not to a root, and fails this test. Such a bracket is
//! re-bracketed with a single route throughout (`MuProblem::mu_single_route`); if that still
//! fails the test it is rejected and counted in [`SweepStats::rejected_brackets`], never reported.
//!
//! # Crossing direction
//! On a branch `μ(s)` (an eigenvalue of `G(s)`, analytic in s), a root satisfies `μ(s) = e^{sτ}`,
//! so `ds/dτ = sμ/(μ'(s) − τμ)` and `(ds/dτ)^{−1} = μ'/(sμ) − τ/s`. At `s = jω` the term `τ/s` is
//! imaginary and `μ' = −j dμ/dω`, hence
//! `sign Re ds/dτ = −sign d|μ|/dω`, the same for every k (Cooke & van den Driessche, 1986, for
//! the scalar case). A root pair enters the right half-plane as τ increases through `τ_k` where
//! `|μ|` decreases through 1 as ω increases, and leaves where it increases.
//!
//! # Stability windows
//! For a retarded system the number of right half-plane roots at `τ = 0+` equals that of
//! `A + A_d`, and it changes only at the crossing delays, by ±2 (a conjugate pair). Summing the
//! events gives the delay intervals of stability. With the destabilizing "rate"
//! `D = Σ dᵢ ωᵢ > 0`, the count is at least `U₀ + τD/π − Σ_{d=+1} ωᵢ τ₀ᵢ/π − 2 n₋`, so past a
//! computable horizon the system is unstable for good; the windows are therefore complete.

use std::f64::consts::PI;
use std::sync::atomic::{AtomicUsize, Ordering};

use faer::c64;
use faer::linalg::solvers::Solve;
use faer::Mat;
use rayon::prelude::*;

use super::linalg::{complex_eigenvalues, mobius_mu, real_eigenvalues, smallest_singular_value, spectral_norm, to_faer};
use super::{DelayError, DelaySystem};

/// Uniform cells of the base grid on `(0, ω_max]`.
pub(super) const BASE_CELLS: usize = 240;
/// Geometric cells between `ω_max·1e−8` and the first uniform point.
pub(super) const GEOMETRIC_CELLS: usize = 24;
/// Safety factor κ on the slope estimate in the pair-crossing guard.
pub(super) const LIPSCHITZ_SAFETY: f64 = 4.0;
/// Smallest cell the guard splits, relative to `ω_max`.
pub(super) const MIN_CELL_RELATIVE: f64 = 1e-10;
/// Lower end of the sweep, relative to `ω_max`.
pub(super) const OMEGA_MIN_RELATIVE: f64 = 1e-6;
/// `|r_k − 1|` below this is numerical noise: such values neither bracket a crossing nor trigger
/// the guard (the moduli are computed to about 1e−14 where they matter).
pub(super) const NOISE_FLOOR: f64 = 1e-12;
/// A refined crossing is accepted when the smallest singular value of the characteristic matrix
/// at `(jω, z)`, relative to the matrix's scale, is at most this (see the module docs). True
/// crossings refine to about 1e−15 (the moduli are computed to ~1e−14 and `|z| = 1` exactly);
/// a bracket across a jump of the moduli leaves a residual of the size of the jump (2e−3 on the
/// 20-vehicle loop that exposed it). 1e−8 separates the two by several orders each way.
pub(super) const CROSSING_RESIDUAL_TOL: f64 = 1e-8;
/// Evaluation budget of the guard, as a multiple of the base grid size.
const SPLIT_BUDGET_FACTOR: usize = 40;

/// Which way the root pair moves as τ increases through a crossing delay.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CrossingDirection {
    /// Re ds/dτ > 0: a pair enters the right half-plane.
    Destabilizing,
    /// Re ds/dτ < 0: a pair returns to the left half-plane.
    Stabilizing,
}

impl CrossingDirection {
    /// +1 destabilizing, −1 stabilizing.
    pub fn sign(self) -> i64 {
        match self {
            CrossingDirection::Destabilizing => 1,
            CrossingDirection::Stabilizing => -1,
        }
    }

    /// `destabilizing` or `stabilizing`, as reported.
    pub fn as_str(self) -> &'static str {
        match self {
            CrossingDirection::Destabilizing => "destabilizing",
            CrossingDirection::Stabilizing => "stabilizing",
        }
    }
}

/// One imaginary-axis crossing: roots `±jω` at the delays `tau0 + 2πk/ω`, k = 0, 1, ….
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crossing {
    /// Crossing frequency ω > 0 (rad per unit time).
    pub omega: f64,
    /// The smallest crossing delay, in `[0, 2π/ω)`.
    pub tau0: f64,
    /// `z = e^{−jω tau0}`, the delayed term's factor at the crossing.
    pub z: c64,
    /// Same for every k.
    pub direction: CrossingDirection,
    /// `| |μ| − 1 |` at the refined frequency (how exactly the root sits on the axis).
    pub residual: f64,
    /// Smallest singular value of the characteristic matrix at `(jω, z)`, relative to its scale:
    /// `σ_min(jωI − A − zA_d)/(ω + ‖A‖₂ + ‖A_d‖₂)` for a generic system,
    /// `σ_min(−ω²I + c(L + zB))/(ω² + |c|(‖L‖₂ + ‖B‖₂))`, `c = Kp + jKvω`, for the tracking loop.
    /// At most `CROSSING_RESIDUAL_TOL` for every reported crossing.
    pub matrix_residual: f64,
}

impl Crossing {
    /// Period `2π/ω` of the crossing delays.
    pub fn period(&self) -> f64 {
        2.0 * PI / self.omega
    }

    /// The k-th crossing delay `tau0 + 2πk/ω`.
    pub fn delay(&self, k: u64) -> f64 {
        self.tau0 + k as f64 * self.period()
    }
}

/// A delay interval of asymptotic stability, open at crossing delays (closed at 0 when it starts
/// there); `end = None` means stable for every larger delay.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StabilityWindow {
    /// The smallest delay of the window (0 or a crossing delay).
    pub start: f64,
    /// The crossing delay that ends it; `None`: it never ends.
    pub end: Option<f64>,
}

/// The delay margin proper.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DelayMargin {
    /// Stable for `0 ≤ τ < tau`; a root pair reaches `±jω` at `tau`.
    Finite {
        /// The delay margin: the smallest crossing delay.
        tau: f64,
        /// The crossing frequency at `tau` (rad per unit time).
        omega: f64,
    },
    /// Stable at `τ = 0` and no root ever reaches the imaginary axis: stable for every delay.
    StableForAllDelays,
    /// Not asymptotically stable at `τ = 0` (see `unstable_roots_at_zero`, `marginal_at_zero`).
    UnstableAtZero,
}

/// What the frequency sweep did (for honesty and benchmarks).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SweepStats {
    /// Lower end of the swept band.
    pub omega_min: f64,
    /// Upper end of the swept band (an upper bound on every crossing frequency).
    pub omega_max: f64,
    /// Eigenvalue problems solved, base grid + guard splits + refinement.
    pub evaluations: usize,
    /// Cells the pair-crossing guard split (in the sweep whose crossings are reported).
    pub split_cells: usize,
    /// Cells still suspicious at the minimum width or when the budget ran out.
    pub unresolved_cells: usize,
    /// Brackets whose refined point failed the residual test with the default route and were
    /// refined again with a single eigenvalue route (see the module docs).
    pub rebracketed: usize,
    /// Brackets rejected because no route refined them to a root (a jump of the computed moduli,
    /// not a crossing), over every sweep run. Nonzero is worth a look: a numerically failed
    /// route, never a true crossing the characteristic matrix confirms.
    pub rejected_brackets: usize,
    /// Whether a rejected bracket made the whole sweep run again with a single eigenvalue route
    /// (module docs); the crossings reported are then that sweep's.
    pub single_route_resweep: bool,
}

/// Everything the exact computation found.
#[derive(Debug, Clone, PartialEq)]
pub struct DelayMarginReport {
    /// State dimension of the delay system (2n for the tracking loop).
    pub dim: usize,
    /// Whether the system is asymptotically stable at `τ = 0` (`A + A_d` Hurwitz).
    pub stable_at_zero: bool,
    /// Right half-plane roots at `τ = 0` (eigenvalues of `A + A_d` with Re > 0).
    pub unstable_roots_at_zero: usize,
    /// An eigenvalue of `A + A_d` on the imaginary axis (to 1e−12 relative): no windows claimed.
    pub marginal_at_zero: bool,
    /// Spectral abscissa of `A + A_d` (the rightmost root at τ = 0).
    pub abscissa_at_zero: f64,
    /// Every crossing found, sorted by frequency (repeated for multiple roots).
    pub crossings: Vec<Crossing>,
    /// The crossing with the smallest delay `tau0` (the margin when stable at 0).
    pub first_crossing: Option<Crossing>,
    /// The delay margin: finite, stable for every delay, or unstable at `τ = 0`.
    pub margin: DelayMargin,
    /// Delay intervals of stability, increasing; complete unless `windows_horizon` is set.
    pub stability_windows: Vec<StabilityWindow>,
    /// Set when the windows could only be enumerated up to this delay.
    pub windows_horizon: Option<f64>,
    /// What the frequency sweep that found the crossings did.
    pub sweep: SweepStats,
}

impl DelayMarginReport {
    /// The delay margin as a number: `Some(τ)` when finite, `None` when stable for every delay
    /// or unstable at 0 (see `margin`).
    pub fn max_tau(&self) -> Option<f64> {
        match self.margin {
            DelayMargin::Finite { tau, .. } => Some(tau),
            _ => None,
        }
    }

    /// Frequency of the first crossing when the margin is finite.
    pub fn crossing_omega(&self) -> Option<f64> {
        match self.margin {
            DelayMargin::Finite { omega, .. } => Some(omega),
            _ => None,
        }
    }

    /// Whether the system is asymptotically stable at delay `tau` according to the windows.
    /// `None` beyond `windows_horizon`, exactly at a crossing delay, or when a root at `τ = 0`
    /// lies within the tolerance of the axis (no windows are claimed then).
    pub fn is_stable_at(&self, tau: f64) -> Option<bool> {
        if self.marginal_at_zero {
            return None;
        }
        if let Some(h) = self.windows_horizon {
            if tau > h {
                return None;
            }
        }
        for w in &self.stability_windows {
            let after_start = if w.start == 0.0 { tau >= 0.0 } else { tau > w.start };
            if after_start && w.end.is_none_or(|e| tau < e) {
                return Some(true);
            }
        }
        Some(false)
    }
}

/// Roots of the undelayed system, as needed for the count at τ = 0+.
#[derive(Debug, Clone, Copy)]
pub(crate) struct RootsAtZero {
    pub unstable: usize,
    pub marginal: bool,
    pub abscissa: f64,
}

impl RootsAtZero {
    pub(crate) fn from_eigenvalues(eigenvalues: &[c64], scale: f64) -> Self {
        let tol = 1e-12 * scale.max(1.0);
        let abscissa = eigenvalues.iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max);
        Self {
            unstable: eigenvalues.iter().filter(|l| l.re > tol).count(),
            marginal: eigenvalues.iter().any(|l| l.re.abs() <= tol),
            abscissa,
        }
    }
}

/// A crossing problem in the μ form: roots at `s = jω` with delay τ exactly when `e^{jωτ}` is an
/// eigenvalue `μ(ω)` of a matrix analytic in `s = jω` (see the module docs).
pub(crate) trait MuProblem: Sync {
    /// Every eigenvalue μ(ω).
    fn mu(&self, omega: f64) -> Result<Vec<c64>, DelayError>;
    /// An upper bound on every crossing frequency.
    fn omega_max(&self) -> f64;
    /// State dimension of the delay system.
    fn dim(&self) -> usize;
    fn roots_at_zero(&self) -> Result<RootsAtZero, DelayError>;
    /// The eigenvalues μ(ω) by one and the same route at every ω (no switch between routes), for
    /// re-bracketing; the default is [`MuProblem::mu`] (problems with a single route).
    fn mu_single_route(&self, omega: f64) -> Result<Vec<c64>, DelayError> {
        self.mu(omega)
    }
    /// Whether [`MuProblem::mu_single_route`] differs from [`MuProblem::mu`] somewhere.
    fn has_distinct_single_route(&self) -> bool {
        false
    }
    /// Smallest singular value of the characteristic matrix at `s = jω` and delay factor `z`,
    /// relative to the matrix's scale (see [`Crossing::matrix_residual`]).
    fn matrix_residual(&self, omega: f64, z: c64) -> Result<f64, DelayError>;
}

/// Largest Frobenius norm of `G(ω)` for which its standard eigenvalues are used: the absolute
/// error of the eigenvalues is about `ε‖G‖`, so past this the moduli near 1 are recomputed from
/// the pencil through a bounded Blaschke transform ([`mobius_mu`]; this happens as ω → 0 when A,
/// or the graph Laplacian, is singular).
pub(crate) const WELL_SCALED_NORM: f64 = 1e3;

pub(crate) fn is_well_scaled(g: &Mat<c64>) -> bool {
    let norm2: f64 = g.col_iter().flat_map(|c| c.iter().map(|v| v.norm_sqr()).collect::<Vec<_>>()).sum();
    norm2.is_finite() && norm2 <= WELL_SCALED_NORM * WELL_SCALED_NORM
}

/// The generic system's μ problem: `G(ω) = (jωI − A)^{−1} A_d`.
struct GenericProblem {
    a: Mat<c64>,
    ad: Mat<c64>,
    undelayed: Mat<f64>,
    undelayed_scale: f64,
    /// `‖A‖₂ + ‖A_d‖₂`, the scale of the characteristic matrix (plus ω).
    norm_sum: f64,
    omega_max: f64,
}

impl GenericProblem {
    /// On the balanced pair `D⁻¹AD`, `D⁻¹A_dD` ([`crate::lkf::balance_pair`]: same roots,
    /// exact in floating point), so that `ω_max = ‖A‖ + ‖A_d‖` and the sweep's lower end
    /// `ω_max · OMEGA_MIN_RELATIVE` do not depend on the units of the state.
    fn new(system: &DelaySystem) -> Self {
        let to_c = |m: &nalgebra::DMatrix<f64>| Mat::from_fn(m.nrows(), m.ncols(), |i, j| c64::new(m[(i, j)], 0.0));
        let (_, a, ad) = crate::lkf::balance_pair(&system.a, &system.ad);
        let undelayed = &a + &ad;
        Self {
            a: to_c(&a),
            ad: to_c(&ad),
            undelayed_scale: spectral_norm(&undelayed),
            undelayed: to_faer(&undelayed),
            norm_sum: spectral_norm(&a) + spectral_norm(&ad),
            omega_max: spectral_norm(&a) + spectral_norm(&ad),
        }
    }

    /// `jωI − A`.
    fn x(&self, omega: f64) -> Mat<c64> {
        let n = self.a.nrows();
        Mat::from_fn(n, n, |i, j| if i == j { c64::new(0.0, omega) } else { c64::new(0.0, 0.0) } - self.a[(i, j)])
    }

    fn g(&self, omega: f64) -> Mat<c64> {
        self.x(omega).partial_piv_lu().solve(&self.ad)
    }
}

impl MuProblem for GenericProblem {
    fn mu(&self, omega: f64) -> Result<Vec<c64>, DelayError> {
        let g = self.g(omega);
        if is_well_scaled(&g) {
            return complex_eigenvalues(g.as_ref());
        }
        // jωI − A (nearly) singular: the bounded Blaschke form keeps the moduli near 1 accurate.
        self.mu_single_route(omega)
    }

    /// The Blaschke route at every ω: accurate near the unit circle whatever ‖G‖.
    fn mu_single_route(&self, omega: f64) -> Result<Vec<c64>, DelayError> {
        mobius_mu(self.ad.as_ref(), self.x(omega).as_ref())
    }

    fn has_distinct_single_route(&self) -> bool {
        true
    }

    fn matrix_residual(&self, omega: f64, z: c64) -> Result<f64, DelayError> {
        let n = self.a.nrows();
        let m = Mat::from_fn(n, n, |i, j| {
            let diag = if i == j { c64::new(0.0, omega) } else { c64::new(0.0, 0.0) };
            diag - self.a[(i, j)] - z * self.ad[(i, j)]
        });
        Ok(smallest_singular_value(m.as_ref())? / (omega + self.norm_sum).max(f64::MIN_POSITIVE))
    }

    fn omega_max(&self) -> f64 {
        self.omega_max
    }

    fn dim(&self) -> usize {
        self.a.nrows()
    }

    fn roots_at_zero(&self) -> Result<RootsAtZero, DelayError> {
        let eig = real_eigenvalues(self.undelayed.as_ref())?;
        Ok(RootsAtZero::from_eigenvalues(&eig, self.undelayed_scale))
    }
}

/// The exact delay margin, every crossing and the stability windows of `ẋ = A x + A_d x(t − τ)`.
pub fn exact_delay_margin(system: &DelaySystem) -> Result<DelayMarginReport, DelayError> {
    analyze(&GenericProblem::new(system))
}

/// One evaluated frequency: ω, the eigenvalues μ and their moduli sorted decreasingly.
#[derive(Debug, Clone)]
struct Sample {
    omega: f64,
    mu: Vec<c64>,
    moduli: Vec<f64>,
}

fn sample(problem: &dyn MuProblem, omega: f64) -> Result<Sample, DelayError> {
    let mu = problem.mu(omega)?;
    let mut moduli: Vec<f64> = mu.iter().map(|m| m.norm()).collect();
    moduli.sort_by(|a, b| b.total_cmp(a));
    Ok(Sample { omega, mu, moduli })
}

fn sample_all(problem: &dyn MuProblem, omegas: &[f64]) -> Result<Vec<Sample>, DelayError> {
    omegas.par_iter().map(|&w| sample(problem, w)).collect()
}

/// Counts the eigenvalue problems solved through it (for [`SweepStats::evaluations`]).
struct Counted<'a, P: MuProblem + ?Sized> {
    inner: &'a P,
    count: AtomicUsize,
}

impl<P: MuProblem + ?Sized> MuProblem for Counted<'_, P> {
    fn mu(&self, omega: f64) -> Result<Vec<c64>, DelayError> {
        self.count.fetch_add(1, Ordering::Relaxed);
        self.inner.mu(omega)
    }
    fn omega_max(&self) -> f64 {
        self.inner.omega_max()
    }
    fn dim(&self) -> usize {
        self.inner.dim()
    }
    fn roots_at_zero(&self) -> Result<RootsAtZero, DelayError> {
        self.inner.roots_at_zero()
    }
    fn mu_single_route(&self, omega: f64) -> Result<Vec<c64>, DelayError> {
        self.count.fetch_add(1, Ordering::Relaxed);
        self.inner.mu_single_route(omega)
    }
    fn has_distinct_single_route(&self) -> bool {
        self.inner.has_distinct_single_route()
    }
    fn matrix_residual(&self, omega: f64, z: c64) -> Result<f64, DelayError> {
        self.inner.matrix_residual(omega, z)
    }
}

/// A problem evaluated by its single route only (re-bracketing, see the module docs).
struct SingleRoute<'a>(&'a dyn MuProblem);

impl MuProblem for SingleRoute<'_> {
    fn mu(&self, omega: f64) -> Result<Vec<c64>, DelayError> {
        self.0.mu_single_route(omega)
    }
    fn omega_max(&self) -> f64 {
        self.0.omega_max()
    }
    fn dim(&self) -> usize {
        self.0.dim()
    }
    fn roots_at_zero(&self) -> Result<RootsAtZero, DelayError> {
        self.0.roots_at_zero()
    }
    fn matrix_residual(&self, omega: f64, z: c64) -> Result<f64, DelayError> {
        self.0.matrix_residual(omega, z)
    }
}

/// The base grid on `(0, ω_max]`.
fn base_grid(omega_max: f64) -> Vec<f64> {
    let h = omega_max / BASE_CELLS as f64;
    let lo = omega_max * OMEGA_MIN_RELATIVE;
    let mut grid: Vec<f64> = (0..GEOMETRIC_CELLS).map(|i| lo * (h / lo).powf(i as f64 / GEOMETRIC_CELLS as f64)).collect();
    grid.extend((1..=BASE_CELLS).map(|i| h * i as f64));
    grid
}

/// Whether cell `i` (between samples i and i+1) might hide a pair of crossings of some `r_k`.
fn cell_is_suspicious(samples: &[Sample], i: usize) -> bool {
    let (a, b) = (&samples[i], &samples[i + 1]);
    let width = b.omega - a.omega;
    let slope = |j: usize, k: usize| -> f64 {
        let (p, q) = (&samples[j], &samples[j + 1]);
        (q.moduli[k] - p.moduli[k]).abs() / (q.omega - p.omega)
    };
    (0..a.moduli.len()).any(|k| {
        let (sa, sb) = (a.moduli[k] - 1.0, b.moduli[k] - 1.0);
        if sa * sb <= 0.0 || (sa.abs() < NOISE_FLOOR && sb.abs() < NOISE_FLOOR) {
            return false;
        }
        let mut l = slope(i, k);
        if i > 0 {
            l = l.max(slope(i - 1, k));
        }
        if i + 2 < samples.len() {
            l = l.max(slope(i + 1, k));
        }
        sa.abs() + sb.abs() <= LIPSCHITZ_SAFETY * l * width
    })
}

/// Illinois (modified regula falsi) on `r_k(ω) − 1` from a bracket; returns the last sample,
/// the one with the smallest `|r_k − 1|` seen.
fn refine(problem: &dyn MuProblem, k: usize, lo: &Sample, hi: &Sample) -> Result<Sample, DelayError> {
    let f = |s: &Sample| s.moduli[k] - 1.0;
    let (mut a, mut fa) = (lo.omega, f(lo));
    let (mut b, mut fb) = (hi.omega, f(hi));
    let mut best = if fa.abs() <= fb.abs() { lo.clone() } else { hi.clone() };
    let mut side = 0i8;
    for _ in 0..100 {
        if (b - a).abs() <= 2e-15 * b.abs().max(a.abs()) || best.moduli[k] == 1.0 {
            break;
        }
        let mut c = (fa * b - fb * a) / (fa - fb);
        if !(c > a.min(b) && c < a.max(b)) {
            c = 0.5 * (a + b);
        }
        let s = sample(problem, c)?;
        let fc = f(&s);
        if fc.abs() <= f(&best).abs() {
            best = s;
        }
        if fc * fb > 0.0 {
            b = c;
            fb = fc;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        } else if fa * fc > 0.0 {
            a = c;
            fa = fc;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        } else {
            break;
        }
        if fc.abs() < 1e-15 {
            break;
        }
    }
    Ok(best)
}

/// Refines the bracket of `r_k − 1` between `lo` and `hi` and returns the crossing when the
/// refined point passes the residual test (module docs), `None` when it does not, and also when
/// `lo`, `hi` no longer bracket a sign change of `r_k − 1` (a re-bracket by another route).
fn refined_crossing(problem: &dyn MuProblem, k: usize, lo: &Sample, hi: &Sample) -> Result<Option<Crossing>, DelayError> {
    let (sa, sb) = (lo.moduli[k] - 1.0, hi.moduli[k] - 1.0);
    if !brackets_sign_change(sa, sb) {
        return Ok(None);
    }
    let direction = if lo.moduli[k] > hi.moduli[k] { CrossingDirection::Destabilizing } else { CrossingDirection::Stabilizing };
    let s = refine(problem, k, lo, hi)?;
    let mu = *s
        .mu
        .iter()
        .min_by(|p, q| (p.norm() - 1.0).abs().total_cmp(&(q.norm() - 1.0).abs()))
        .expect("a sample has at least one eigenvalue");
    let phase = mu.arg().rem_euclid(2.0 * PI);
    let z = c64::from_polar(1.0, -phase);
    let matrix_residual = problem.matrix_residual(s.omega, z)?;
    if matrix_residual.is_nan() || matrix_residual > CROSSING_RESIDUAL_TOL {
        return Ok(None);
    }
    Ok(Some(Crossing { omega: s.omega, tau0: phase / s.omega, z, direction, residual: (mu.norm() - 1.0).abs(), matrix_residual }))
}

/// Whether `r_k − 1` changes sign between two samples with values `sa`, `sb` (and not only within
/// the noise floor).
fn brackets_sign_change(sa: f64, sb: f64) -> bool {
    let resolved = sa.abs().max(sb.abs()) > NOISE_FLOOR;
    resolved && ((sa > 0.0 && sb <= 0.0) || (sa < 0.0 && sb >= 0.0) || (sa == 0.0 && sb != 0.0))
}

/// One frequency sweep: base grid, pair-crossing guard, brackets, refinement and the residual
/// test. Adds its work to `stats` (not `evaluations`, counted by the caller).
fn sweep(problem: &dyn MuProblem, stats: &mut SweepStats) -> Result<Vec<Crossing>, DelayError> {
    let omega_max = stats.omega_max;
    let grid = base_grid(omega_max);
    let mut samples = sample_all(problem, &grid)?;

    // Pair-crossing guard: split suspicious cells until none is left (or too narrow / budget).
    let min_width = omega_max * MIN_CELL_RELATIVE;
    let budget = SPLIT_BUDGET_FACTOR * grid.len();
    loop {
        let mut mids = Vec::new();
        let mut unresolved = 0;
        for i in 0..samples.len() - 1 {
            if cell_is_suspicious(&samples, i) {
                if samples[i + 1].omega - samples[i].omega > min_width && stats.split_cells < budget {
                    mids.push(0.5 * (samples[i].omega + samples[i + 1].omega));
                } else {
                    unresolved += 1;
                }
            }
        }
        stats.unresolved_cells = unresolved;
        if mids.is_empty() {
            break;
        }
        stats.split_cells += mids.len();
        samples.extend(sample_all(problem, &mids)?);
        samples.sort_by(|a, b| a.omega.total_cmp(&b.omega));
    }

    // Brackets: every (cell, k) with a sign change of r_k − 1.
    let mut brackets = Vec::new();
    for i in 0..samples.len() - 1 {
        for k in 0..samples[i].moduli.len() {
            if brackets_sign_change(samples[i].moduli[k] - 1.0, samples[i + 1].moduli[k] - 1.0) {
                brackets.push((i, k));
            }
        }
    }
    let outcomes: Vec<Option<(Crossing, bool)>> = brackets
        .par_iter()
        .map(|&(i, k)| {
            let (lo, hi) = (&samples[i], &samples[i + 1]);
            if let Some(c) = refined_crossing(problem, k, lo, hi)? {
                return Ok(Some((c, false)));
            }
            // The refined point is not a root: the sign change of r_k − 1 was (or went, during the
            // refinement) across a jump of the computed moduli, typically where the default route
            // switches eigenvalue method and one of them is off. Bracket again with one route at
            // every point, so a sign change there is one of a continuous function.
            let single = SingleRoute(problem);
            let (lo, hi) = (sample(&single, lo.omega)?, sample(&single, hi.omega)?);
            Ok(refined_crossing(&single, k, &lo, &hi)?.map(|c| (c, true)))
        })
        .collect::<Result<_, DelayError>>()?;
    let mut crossings = Vec::with_capacity(outcomes.len());
    for outcome in outcomes {
        match outcome {
            Some((c, rebracketed)) => {
                stats.rebracketed += usize::from(rebracketed);
                crossings.push(c);
            }
            None => {
                stats.rebracketed += 1;
                stats.rejected_brackets += 1;
            }
        }
    }
    Ok(crossings)
}

/// The sweep, the crossings, the windows: shared by the generic system and the tracking loop.
pub(crate) fn analyze(problem: &(impl MuProblem + ?Sized)) -> Result<DelayMarginReport, DelayError> {
    let counted = Counted { inner: problem, count: AtomicUsize::new(0) };
    let problem: &dyn MuProblem = &counted;
    let roots0 = problem.roots_at_zero()?;
    let omega_max = problem.omega_max() * (1.0 + 1e-6) + 1e-300;
    let mut stats = SweepStats {
        omega_min: omega_max * OMEGA_MIN_RELATIVE,
        omega_max,
        evaluations: 0,
        split_cells: 0,
        unresolved_cells: 0,
        rebracketed: 0,
        rejected_brackets: 0,
        single_route_resweep: false,
    };
    let mut crossings = sweep(problem, &mut stats)?;
    if stats.rejected_brackets > 0 && problem.has_distinct_single_route() {
        // A rejected bracket means the default route's moduli jump somewhere. A jump can also
        // hide a crossing (r_k − 1 jumping back over zero next to a true root leaves no sign
        // change to bracket), so re-bracketing the rejected cells alone is not enough: sweep
        // again with one route throughout, and report that sweep.
        stats.single_route_resweep = true;
        stats.split_cells = 0;
        crossings = sweep(&SingleRoute(problem), &mut stats)?;
    }
    stats.evaluations = counted.count.load(Ordering::Relaxed);
    crossings.sort_by(|a, b| a.omega.total_cmp(&b.omega));

    let first_crossing = crossings.iter().copied().min_by(|a, b| a.tau0.total_cmp(&b.tau0));
    let (stability_windows, windows_horizon) =
        if roots0.marginal { (Vec::new(), None) } else { stability_windows(roots0.unstable, &crossings)? };
    let stable_at_zero = roots0.unstable == 0 && !roots0.marginal;
    let margin = if !stable_at_zero {
        DelayMargin::UnstableAtZero
    } else {
        match stability_windows.first().and_then(|w| w.end) {
            None => DelayMargin::StableForAllDelays,
            Some(tau) => {
                let omega = first_crossing.map_or(f64::NAN, |c| c.omega);
                DelayMargin::Finite { tau, omega }
            }
        }
    };
    Ok(DelayMarginReport {
        dim: problem.dim(),
        stable_at_zero,
        unstable_roots_at_zero: roots0.unstable,
        marginal_at_zero: roots0.marginal,
        abscissa_at_zero: roots0.abscissa,
        crossings,
        first_crossing,
        margin,
        stability_windows,
        windows_horizon,
        sweep: stats,
    })
}

/// Most crossing delays enumerated when counting unstable roots.
const MAX_EVENTS: usize = 2_000_000;

/// Stability windows from the count of right half-plane roots at 0+ and the crossings (see the
/// module docs); returns the windows and, when they could not be completed, the horizon.
pub(crate) fn stability_windows(
    unstable_at_zero: usize,
    crossings: &[Crossing],
) -> Result<(Vec<StabilityWindow>, Option<f64>), DelayError> {
    let rate: f64 = crossings.iter().map(|c| c.direction.sign() as f64 * c.omega).sum();
    let n_stabilizing = crossings.iter().filter(|c| c.direction == CrossingDirection::Stabilizing).count();
    if crossings.is_empty() || rate <= 0.0 {
        // No crossing: the count never changes. (rate ≤ 0 with crossings would drive the count
        // negative: report it through the event sweep below with a finite horizon.)
        if crossings.is_empty() {
            let windows = if unstable_at_zero == 0 { vec![StabilityWindow { start: 0.0, end: None }] } else { vec![] };
            return Ok((windows, None));
        }
    }
    let (mut horizon, complete) = if rate > 0.0 {
        let lead: f64 = crossings.iter().filter(|c| c.direction == CrossingDirection::Destabilizing).map(|c| c.omega * c.tau0).sum();
        let bound = (PI * (1.0 + 2.0 * n_stabilizing as f64 - unstable_at_zero as f64) + lead) / rate;
        (bound.max(0.0), true)
    } else {
        let longest = crossings.iter().map(|c| c.tau0 + 64.0 * c.period()).fold(0.0, f64::max);
        (longest, false)
    };
    let expected: f64 = crossings.iter().map(|c| horizon / c.period() + 1.0).sum();
    let mut truncated = !complete;
    if expected > MAX_EVENTS as f64 {
        horizon *= MAX_EVENTS as f64 / expected;
        truncated = true;
    }
    let mut events: Vec<(f64, i64)> = Vec::new();
    for c in crossings {
        let mut k = 0u64;
        loop {
            let t = c.delay(k);
            if t > horizon {
                break;
            }
            events.push((t, 2 * c.direction.sign()));
            k += 1;
        }
    }
    events.sort_by(|a, b| a.0.total_cmp(&b.0));

    let mut windows = Vec::new();
    let mut count = unstable_at_zero as i64;
    let mut open: Option<f64> = if count == 0 { Some(0.0) } else { None };
    let mut i = 0;
    while i < events.len() {
        let t = events[i].0;
        let mut delta = 0;
        while i < events.len() && events[i].0 - t <= 1e-12 * t.max(1.0) {
            delta += events[i].1;
            i += 1;
        }
        let before = count;
        count += delta;
        if count < 0 {
            return Err(DelayError::InconsistentCrossings { tau: t });
        }
        if before == 0 && count > 0 {
            if let Some(start) = open.take() {
                if t > start {
                    windows.push(StabilityWindow { start, end: Some(t) });
                }
            }
        } else if before > 0 && count == 0 {
            open = Some(t);
        }
    }
    if let Some(start) = open {
        windows.push(StabilityWindow { start, end: None });
    }
    Ok((windows, if truncated { Some(horizon) } else { None }))
}

/// The details in the `--json` form: `dim`, `stable_at_zero`, `unstable_roots_at_zero`,
/// `marginal_at_zero`, `abscissa_at_zero`, `margin` (`"finite"`, `"stable_for_all_delays"`,
/// `"unstable_at_zero"`), `crossing_omega`, `stable_for_all_delays`, `first_crossing`
/// (`{tau, omega}` or null), `stability_windows` (`[start, end|null]`), `windows_horizon`,
/// `crossings`, `sweep`.
impl serde::Serialize for DelayMarginReport {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        #[derive(serde::Serialize)]
        struct FirstCrossing {
            tau: f64,
            omega: f64,
        }
        #[derive(serde::Serialize)]
        struct CrossingJson {
            omega: f64,
            tau0: f64,
            period: f64,
            direction: &'static str,
            residual: f64,
            matrix_residual: f64,
        }
        #[derive(serde::Serialize)]
        struct Sweep {
            #[serde(flatten)]
            stats: SweepStats,
            residual_tolerance: f64,
        }
        #[derive(serde::Serialize)]
        struct Report<'a> {
            dim: usize,
            stable_at_zero: bool,
            unstable_roots_at_zero: usize,
            marginal_at_zero: bool,
            abscissa_at_zero: f64,
            margin: MarginKind,
            crossing_omega: Option<f64>,
            stable_for_all_delays: bool,
            first_crossing: Option<FirstCrossing>,
            stability_windows: &'a [StabilityWindow],
            windows_horizon: Option<f64>,
            crossings: Vec<CrossingJson>,
            sweep: Sweep,
        }
        let margin = self.margin.kind();
        let crossings = self
            .crossings
            .iter()
            .map(|c| CrossingJson {
                omega: c.omega,
                tau0: c.tau0,
                period: c.period(),
                direction: c.direction.as_str(),
                residual: c.residual,
                matrix_residual: c.matrix_residual,
            })
            .collect();
        Report {
            dim: self.dim,
            stable_at_zero: self.stable_at_zero,
            unstable_roots_at_zero: self.unstable_roots_at_zero,
            marginal_at_zero: self.marginal_at_zero,
            abscissa_at_zero: self.abscissa_at_zero,
            margin,
            crossing_omega: self.crossing_omega(),
            stable_for_all_delays: self.margin == DelayMargin::StableForAllDelays,
            first_crossing: self.first_crossing.map(|c| FirstCrossing { tau: c.tau0, omega: c.omega }),
            stability_windows: &self.stability_windows,
            windows_horizon: self.windows_horizon,
            crossings,
            sweep: Sweep { stats: self.sweep, residual_tolerance: CROSSING_RESIDUAL_TOL },
        }
        .serialize(s)
    }
}

/// Which [`DelayMargin`] it is, without the numbers (the JSON's `margin` and
/// `max_tau_exact_kind`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MarginKind {
    /// A first crossing destabilizes.
    Finite,
    /// No delay destabilizes.
    StableForAllDelays,
    /// Unstable already at τ = 0: nothing to certify.
    UnstableAtZero,
}

crate::report::named_kinds! {
    MarginKind { Finite => "finite", StableForAllDelays => "stable_for_all_delays", UnstableAtZero => "unstable_at_zero" }
}

impl DelayMargin {
    /// Which margin it is.
    pub fn kind(&self) -> MarginKind {
        match self {
            DelayMargin::Finite { .. } => MarginKind::Finite,
            DelayMargin::StableForAllDelays => MarginKind::StableForAllDelays,
            DelayMargin::UnstableAtZero => MarginKind::UnstableAtZero,
        }
    }
}

impl StabilityWindow {
    /// The window as an interval with `decimals` decimals, e.g. `[0.000000, 0.430000)`.
    pub fn text(&self, decimals: usize) -> String {
        let open = if self.start == 0.0 { "[" } else { "(" };
        match self.end {
            Some(e) => format!("{open}{:.*}, {:.*})", decimals, self.start, decimals, e),
            None => format!("{open}{:.*}, inf)", decimals, self.start),
        }
    }
}

/// Stability windows as delay intervals, e.g. `[0, 0.43) U (1.2, 1.5)`.
pub fn windows_text(windows: &[StabilityWindow], decimals: usize) -> String {
    if windows.is_empty() {
        return "none (unstable for every delay)".into();
    }
    windows.iter().map(|w| w.text(decimals)).collect::<Vec<_>>().join(" U ")
}

/// JSON `[start, end|null]`.
impl serde::Serialize for StabilityWindow {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        (self.start, self.end).serialize(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scalar `ẋ = a x + b x(t − τ)`, `μ(ω) = b/(jω − a)`, with a silently failing default
    /// route: `scale·μ` for ω in `band`. The single route is exact unless `single_faulty`.
    struct FaultyScalar {
        a: f64,
        b: f64,
        band: (f64, f64),
        scale: f64,
        single_faulty: bool,
    }

    impl FaultyScalar {
        fn exact(&self, omega: f64) -> c64 {
            c64::new(self.b, 0.0) / c64::new(-self.a, omega)
        }
    }

    impl MuProblem for FaultyScalar {
        fn mu(&self, omega: f64) -> Result<Vec<c64>, DelayError> {
            let wrong = omega > self.band.0 && omega < self.band.1;
            Ok(vec![self.exact(omega) * if wrong { self.scale } else { 1.0 }])
        }
        fn mu_single_route(&self, omega: f64) -> Result<Vec<c64>, DelayError> {
            if self.single_faulty {
                self.mu(omega)
            } else {
                Ok(vec![self.exact(omega)])
            }
        }
        fn has_distinct_single_route(&self) -> bool {
            true
        }
        fn omega_max(&self) -> f64 {
            self.a.abs() + self.b.abs()
        }
        fn dim(&self) -> usize {
            1
        }
        fn roots_at_zero(&self) -> Result<RootsAtZero, DelayError> {
            Ok(RootsAtZero::from_eigenvalues(&[c64::new(self.a + self.b, 0.0)], (self.a + self.b).abs()))
        }
        fn matrix_residual(&self, omega: f64, z: c64) -> Result<f64, DelayError> {
            Ok((c64::new(-self.a, omega) - z * self.b).norm() / (omega + self.omega_max()))
        }
    }

    /// A jump of the moduli across 1 where there is no crossing (|b| < −a: stable for every
    /// delay, Hayes) is a bracket, refined to the jump; the residual test rejects it, whether or
    /// not the single route is sound.
    #[test]
    fn bracket_across_a_jump_is_rejected() {
        for single_faulty in [false, true] {
            let p = FaultyScalar { a: -2.0, b: -1.0, band: (0.0, 0.5), scale: 10.0, single_faulty };
            let r = analyze(&p).unwrap();
            assert!(r.crossings.is_empty(), "{:?}", r.crossings);
            assert_eq!(r.margin, DelayMargin::StableForAllDelays);
            assert!(r.sweep.rejected_brackets >= 1 && r.sweep.single_route_resweep, "{:?}", r.sweep);
        }
    }

    /// A failing band next to a true crossing hides it from the default route (r − 1 jumps back
    /// over zero: no sign change at the root). The rejected bracket at the band's edge makes the
    /// whole sweep run again on the single route, which finds the crossing of the closed form
    /// `ω = √(b² − a²)`, `τ = arccos(−a/b)/ω`.
    #[test]
    fn crossing_hidden_by_a_failing_band_is_found_by_the_single_route_sweep() {
        let (a, b) = (-0.9f64, -1.0f64);
        let p = FaultyScalar { a, b, band: (0.40, 0.45), scale: 0.1, single_faulty: false };
        let r = analyze(&p).unwrap();
        let omega = (b * b - a * a).sqrt();
        let tau = (-a / b).acos() / omega;
        assert!(r.sweep.single_route_resweep && r.sweep.rejected_brackets >= 1, "{:?}", r.sweep);
        assert_eq!(r.crossings.len(), 1, "{:?}", r.crossings);
        assert!((r.crossings[0].omega - omega).abs() < 1e-11 && (r.max_tau().unwrap() - tau).abs() < 1e-10, "{:?}", r.crossings);
        assert!(r.crossings[0].matrix_residual <= 1e-14);
    }
}
