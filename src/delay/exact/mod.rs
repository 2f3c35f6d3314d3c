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
//!
//! # Files
//! This file holds the report types and the sweep's parameters; `problem.rs` the μ form of a
//! crossing problem and the generic system's, `sweep.rs` the frequency sweep and the crossing
//! search, `windows.rs` the stability windows from the crossings, `json.rs` the JSON form.

mod json;
mod problem;
mod sweep;
mod windows;

use std::f64::consts::PI;

use faer::c64;

pub use json::MarginKind;
pub use problem::exact_delay_margin;
pub(crate) use problem::{slowest_root, MuProblem, RootsAtZero};
pub(crate) use sweep::analyze;
pub use windows::windows_text;

/// Uniform cells of the base grid on `(0, ω_max]`.
pub(super) const BASE_CELLS: usize = 240;
/// Geometric cells between `ω_max·1e−8` and the first uniform point.
pub(super) const GEOMETRIC_CELLS: usize = 24;
/// Safety factor κ on the slope estimate in the pair-crossing guard.
pub(super) const LIPSCHITZ_SAFETY: f64 = 4.0;
/// Smallest cell the guard splits, relative to `ω_max`.
pub(super) const MIN_CELL_RELATIVE: f64 = 1e-10;
/// Lower end of the sweep, relative to `ω_max` (lowered to [`SLOW_ROOT_FRACTION`] of the slowest
/// root at τ = 0 when that is below).
pub(super) const OMEGA_MIN_RELATIVE: f64 = 1e-6;
/// The sweep reaches down to this fraction of the smallest nonzero root modulus at τ = 0: a
/// weakly pinned fleet (an informed weight of 1e-12) has a slow mode `s ≈ ±j√(Kp λ_min(H))` that
/// crosses the axis near that frequency, six decades below `ω_max·1e-6`; a sweep stopping above
/// it reported "stable for every delay" for a loop whose margin is 2 s.
pub(super) const SLOW_ROOT_FRACTION: f64 = 1e-2;
/// Geometric cells per decade below the uniform grid (at least [`GEOMETRIC_CELLS`] in all).
pub(super) const GEOMETRIC_CELLS_PER_DECADE: f64 = 4.0;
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
