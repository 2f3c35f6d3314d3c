//! Lyapunov–Krasovskii certificates for time-varying and interval delays:
//! `ẋ = A x + B_d y(t − τ(t))`, `y = C x`, with `τ(t) ∈ [τ1, τ2]` (`0 ≤ τ1 < τ2`) and either
//! `|τ̇| ≤ μ` (a bounded rate) or no bound on the rate at all (any piecewise-continuous `τ(t)`
//! in the interval, which covers sampled and held measurements, [`DelayRange::sampled`]).
//!
//! The functional is the Bessel–Legendre functional of [`crate::lkf`] split at `t − τ1` and
//! `t − τ(t)`, with the reciprocally convex combination for the two pieces of
//! `[t − τ2, t − τ1]` (Park, Ko & Jeong, "Reciprocally convex approach to stability of systems
//! with time-varying delays", Automatica 47, 2011; with the Bessel–Legendre inequality in place of
//! Jensen's as in Seuret & Gouaisbaut, "Stability of linear systems with time-varying delays using
//! Bessel–Legendre inequalities", IEEE TAC 63, 2018). The derivation is in docs/time-varying.md;
//! in short:
//!
//! * Segments `[t − b, t − a]` of length `λ = b − a`: the fixed one `[t − τ1, t]` (only when
//!   `τ1 > 0`), the near one `[t − τ, t − τ1]` and the far one `[t − τ2, t − τ]`. On each, the
//!   shifted Legendre polynomials `ℓ_k(u) = P_k(2u − 1)`, `u = (s − t + b)/λ ∈ [0, 1]`, and the
//!   averages `Ω_k = ∫₀¹ ℓ_k(u) y(s(u)) du`.
//! * `ζ = [x(t); y(t−τ1); y(t−τ); y(t−τ2); Ω^fixed_{0..N−1}; Ω^near_{0..N−1}; Ω^far_{0..N−1}]`
//!   (without the fixed segment's entries when `τ1 = 0`, where `y(t − τ1) = C x(t)`).
//! * `V = zᵀPz + ∫_fixed yᵀS₀y + ∫_{t−τ}^{t−τ1} yᵀQy + ∫_{t−τ2}^{t−τ1} yᵀS y
//!   + τ1 ∫∫_fixed ẏᵀR₀ẏ + δ ∫_{−τ2}^{−τ1} ∫_{t+θ}^t ẏᵀRẏ`, `δ = τ2 − τ1`, with
//!   `z = [x; λ·Ω^fixed; λ·Ω^near; λ·Ω^far]` (the unnormalized integrals `I_k = λΩ_k`). With an
//!   unknown rate, `Q = 0` and `z = [x; λ·Ω^fixed]`: then `V` does not depend on `τ(t)` except
//!   through the integrals over the fixed interval `[t − τ2, t − τ1]`, so it is continuous when
//!   `τ` jumps.
//! * `d/dt I_k = (1 − ȧ) y(t−a) − (−1)^k (1 − ḃ) y(t−b) + Σ_j (c⁰_kj + ḃ c¹_kj + ȧ c²_kj) Ω_j`
//!   with `c⁰_kj = −(2j+1)∫ℓ_k'ℓ_j`, `c¹_kj = (2j+1)∫ℓ_k'(1−u)ℓ_j`, `c²_kj = (2j+1)∫ℓ_k' u ℓ_j`
//!   ([`segment_coefficients`]): `ż = F(τ̇)ζ`, affine in `τ̇`, and `z = G(τ)ζ`, affine in `τ`.
//! * Bessel–Legendre on each segment: `λ ∫ ẏᵀRẏ ≥ Σ_{k≤N} (2k+1) η_kᵀRη_k`,
//!   `η_k = y(t−a) − (−1)^k y(t−b) + Σ_j c⁰_kj Ω_j`; for the near and far pieces
//!   `δ∫ = (δ/λ_near)∫ + (δ/λ_far)∫ ≥ [η^near; η^far]ᵀ [R_N X; Xᵀ R_N] [η^near; η^far]` whenever
//!   `[R_N X; Xᵀ R_N] ⪰ 0` (`R_N = diag((2k+1)R)`), the reciprocally convex combination.
//! * Hence `V̇ ≤ ζᵀΦ(τ, τ̇)ζ` with `Φ` affine in `τ` for fixed `τ̇` and affine in `τ̇` for fixed
//!   `τ`; such a matrix is negative definite on the box `[τ1, τ2] × [−μ, μ]` when it is at its four
//!   vertices (two when `μ = 0`; one LMI with an unknown rate, where `Φ` depends on neither).
//! * Positivity (relaxed as in [`crate::lkf`]): `P + diag(0, S₀_N/τ1, (Q+S)_N/δ, S_N/δ) ⪰ εI`.
//!
//! Every LMI has the explicit margin `ε` ([`TvdSettings::margin`]); a certificate is a point the
//! `lmi` crate's independent check accepted on the system as given.
//!
//! # Files
//! This file holds the delay range, the settings and the error; `polynomial.rs` the shifted
//! Legendre polynomials and the rates of their integrals, `problem.rs` the LMIs (the layout of
//! `ζ`, the derivative conditions at the vertices, positivity) and the tracking loop in their
//! shape, `check.rs` one solve and its verification, `search.rs` the largest certified `τ2`
//! (bisection, the hierarchy over orders, the exact bracket), `sampled.rs` sampled, delayed and
//! lost measurements.

mod check;
mod polynomial;
mod problem;
mod sampled;
mod search;

use lmi::SolverSettings;
use serde::Serialize;

use crate::lkf::LkfError;

pub use check::{check_common, check_time_varying, TvdCheck};
pub(crate) use problem::tvd_problem_subset;
pub use problem::{tracking_all_outputs, tvd_problem_common};
pub(crate) use sampled::{max_certified_sample_period, max_certified_sampled_delay};
pub use sampled::{SampledQuantity, SampledSearch};
pub(crate) use search::upper_bracket;
pub use search::{max_certified_range_end, max_common_range_end_warm, time_varying_hierarchy, MaxRangeEnd, TimeVaryingReport};

/// How fast the delay may vary.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", content = "mu", rename_all = "snake_case")]
pub enum RateBound {
    /// `|τ̇(t)| ≤ μ` (`μ = 0`: a constant delay anywhere in the interval).
    Bounded(f64),
    /// Any piecewise-continuous `τ(t)` in the interval (jumps included).
    Unknown,
}

impl RateBound {
    /// `μ`, or `None` for an unknown rate.
    pub fn mu(self) -> Option<f64> {
        match self {
            RateBound::Bounded(mu) => Some(mu),
            RateBound::Unknown => None,
        }
    }
}

/// `τ(t) ∈ [tau_min, tau_max]` with a rate bound.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct DelayRange {
    /// `τ1`, the smallest delay (≥ 0).
    pub tau_min: f64,
    /// `τ2`, the largest delay (> `tau_min`).
    pub tau_max: f64,
    /// The bound on `τ̇`, or none.
    pub rate: RateBound,
}

/// Why a time-varying-delay computation could not be carried out.
#[derive(Debug, thiserror::Error)]
pub enum TvdError {
    /// The interval is not `0 ≤ tau_min < tau_max < ∞` (or a sampling period is not positive).
    #[error("delay interval [{tau_min}, {tau_max}] must satisfy 0 <= tau_min < tau_max < inf")]
    InvalidInterval {
        /// `τ1` as given.
        tau_min: f64,
        /// `τ2` as given.
        tau_max: f64,
    },
    /// The rate bound `μ` is negative or not finite.
    #[error("delay rate bound mu = {0} must be finite and >= 0")]
    InvalidRate(f64),
    /// A switching set was given no system.
    #[error("a switching set needs at least one system")]
    NoSystems,
    /// A system of a set has a state or delayed-output dimension unlike the first one's.
    #[error("system {index} has n = {n}, m = {m}; a common functional needs every system like the first (n = {n0}, m = {m0})")]
    ShapeMismatch {
        /// Its index in the set.
        index: usize,
        /// Its state dimension.
        n: usize,
        /// Its delayed-output dimension.
        m: usize,
        /// The first system's state dimension.
        n0: usize,
        /// The first system's delayed-output dimension.
        m0: usize,
    },
    /// The Bessel–Legendre order is above `MAX_ORDER`.
    #[error("order {0} must be 0, 1, 2 or 3")]
    InvalidOrder(usize),
    /// An error of the constant-delay machinery (settings, system, exact margin).
    #[error(transparent)]
    Lkf(#[from] LkfError),
    /// The `lmi` crate could not build or solve the problem.
    #[error("building the time-varying-delay LMI: {0}")]
    Lmi(#[from] lmi::LmiError),
}

/// Highest Bessel–Legendre order offered.
pub(crate) const MAX_ORDER: usize = 3;

impl DelayRange {
    /// Checks `0 ≤ tau_min < tau_max < ∞` and, for a bounded rate, `μ` finite and `≥ 0`.
    pub fn new(tau_min: f64, tau_max: f64, rate: RateBound) -> Result<DelayRange, TvdError> {
        if !(tau_min.is_finite() && tau_max.is_finite() && tau_min >= 0.0 && tau_max > tau_min) {
            return Err(TvdError::InvalidInterval { tau_min, tau_max });
        }
        if let RateBound::Bounded(mu) = rate {
            if !(mu.is_finite() && mu >= 0.0) {
                return Err(TvdError::InvalidRate(mu));
            }
        }
        Ok(DelayRange { tau_min, tau_max, rate })
    }

    /// Packets every `period`, each delayed by `tau`, up to `drops` consecutive ones lost and the
    /// last one held: the delay of the held value is a sawtooth in `[tau, tau + (drops + 1)·period]`
    /// (the input-delay approach), which jumps down at each arrival, so its rate is unknown.
    pub fn sampled(tau: f64, period: f64, drops: u32) -> Result<DelayRange, TvdError> {
        let width = (f64::from(drops) + 1.0) * period;
        if !(period.is_finite() && period > 0.0) {
            return Err(TvdError::InvalidInterval { tau_min: tau, tau_max: tau + width });
        }
        DelayRange::new(tau, tau + width, RateBound::Unknown)
    }

    fn has_fixed_segment(&self) -> bool {
        self.tau_min > 0.0
    }
    fn bounded_rate(&self) -> bool {
        matches!(self.rate, RateBound::Bounded(_))
    }
    /// The vertices `(τ, τ̇)` at which `Φ` must be negative definite (module docs), in the
    /// order of the derivative conditions of [`tvd_problem_common`].
    pub fn vertices(&self) -> Vec<(f64, f64)> {
        match self.rate {
            RateBound::Unknown => vec![(self.tau_max, 0.0)],
            RateBound::Bounded(0.0) => vec![(self.tau_min, 0.0), (self.tau_max, 0.0)],
            RateBound::Bounded(mu) => {
                vec![(self.tau_min, -mu), (self.tau_min, mu), (self.tau_max, -mu), (self.tau_max, mu)]
            }
        }
    }
}

/// Settings of the certificate and of the search for the largest `τ2`.
#[derive(Clone, Debug)]
pub struct TvdSettings {
    /// The margin `ε` of every LMI (homogeneous, so a scale).
    pub margin: f64,
    /// The search stops when `hi − lo ≤ rel_tol · hi`.
    pub rel_tol: f64,
    /// Upper bracket when every constant delay above `τ1` is stable.
    pub h_cap: f64,
    /// The interior-point solver's settings and the tolerances of the independent check.
    pub solver: SolverSettings,
    /// Searches on sets ([`crate::varying::max_set_range_end`]) test two `τ2` at once on two
    /// threads where they bisect on the support (off by default; never while exporting).
    pub parallel_probes: bool,
}

impl Default for TvdSettings {
    fn default() -> Self {
        TvdSettings { margin: 1.0, rel_tol: 1e-4, h_cap: 1e3, solver: SolverSettings::default(), parallel_probes: false }
    }
}
