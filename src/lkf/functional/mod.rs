//! Bessel–Legendre Lyapunov–Krasovskii certificates for `ẋ = A x + A_d x(t − h)`
//! (Seuret & Gouaisbaut, "Hierarchy of LMI conditions for the stability analysis of time-delay
//! systems", Systems & Control Letters 81, 2015). Order 0 is the Jensen-based criterion, order 1
//! the Wirtinger-based one (Seuret & Gouaisbaut, Automatica 49, 2013); the certified delay grows
//! with the order towards the exact delay margin ([`crate::delay::exact_delay_margin`]).
//!
//! # Derivation (order `N ≥ 0`, state dimension `n`)
//!
//! *Legendre polynomials shifted to `[−h, 0]`*: `L_k(θ) = P_k(2(θ + h)/h − 1)`, orthogonal with
//! `∫_{−h}^0 L_j L_k dθ = h/(2k+1) δ_jk`, `L_k(0) = 1`, `L_k(−h) = (−1)^k`, and
//! `L_k' = (2/h) Σ_{j<k, k−j odd} (2j+1) L_j`.
//!
//! *Vectors*: `Ω_k = (1/h) ∫_{−h}^0 L_k(θ) x(t+θ) dθ` (averages, same units as `x`);
//! `ζ = [x(t); x(t−h); Ω_0; …; Ω_{N−1}]` (`(N+2)n` entries);
//! `z = [x(t); hΩ_0; …; hΩ_{N−1}]` (`(N+1)n` entries), so `z = G ζ` with
//! `G = diag(I, hI, …, hI)` acting on the blocks `x(t), Ω_0, …` of `ζ` (the `x(t−h)` block has
//! zero columns).
//!
//! *Derivatives*: `d/dt (hΩ_k) = d/dt ∫_{t−h}^t L_k(s − t) x(s) ds
//! = x(t) − (−1)^k x(t−h) − ∫_{−h}^0 L_k'(θ) x(t+θ) dθ = Ê_k ζ` with
//! `Ê_k ζ = x(t) − (−1)^k x(t−h) − 2 Σ_{j<k, k−j odd} (2j+1) Ω_j`.
//! Integrating by parts, `∫_{−h}^0 L_k(θ) ẋ(t+θ) dθ = Ê_k ζ` as well. With
//! `F_0 ζ = A x(t) + A_d x(t−h) = ẋ(t)`, `ż = F ζ`, `F = [F_0; Ê_0; …; Ê_{N−1}]`.
//!
//! *Functional*: `V = zᵀ P z + ∫_{t−h}^t xᵀ S x ds + h ∫_{−h}^0 ∫_{t+θ}^t ẋᵀ R ẋ ds dθ`,
//! `P` symmetric `(N+1)n`, `S, R ≻ 0` of side `n`. Along solutions
//! `V̇ = 2 zᵀ P ż + xᵀ S x − x(t−h)ᵀ S x(t−h) + h² ẋᵀ R ẋ − h ∫_{t−h}^t ẋᵀ R ẋ`.
//!
//! *Bessel–Legendre inequality* (Bessel's inequality for the orthogonal family `L_0..L_N` in the
//! `R`-weighted `L²` space): `h ∫_{−h}^0 ẋᵀ R ẋ ≥ Σ_{k=0}^{N} (2k+1) (Ê_k ζ)ᵀ R (Ê_k ζ)`.
//! Hence `V̇ ≤ ζᵀ Φ_N(h) ζ` with
//!
//! `Φ_N(h) = He(Gᵀ P F) + e_xᵀ S e_x − e_hᵀ S e_h + h² F_0ᵀ R F_0 − Σ_{k=0}^{N} (2k+1) Ê_kᵀ R Ê_k`,
//!
//! (`e_x ζ = x(t)`, `e_h ζ = x(t−h)`), of side `(N+2)n`, affine in `(P, S, R)` for fixed `h`.
//!
//! *Positivity (relaxed)*: Bessel's inequality of order `N−1` on the `S` term gives
//! `∫ xᵀ S x ≥ Σ_{k<N} ((2k+1)/h) (hΩ_k)ᵀ S (hΩ_k)`, so `V ≥ zᵀ (P + diag(0, S, 3S, …, (2N−1)S)/h) z`
//! (the `R` term is nonnegative). The functional is positive definite when
//! `P + diag(0, S, 3S, …, (2N−1)S)/h ≻ 0`; `P ≻ 0` itself is not required.
//!
//! *The LMI* solved at a given `h` ([`bessel_legendre_problem`]): with a margin `ε > 0`,
//! `Φ_N(h) ⪯ −εI`, `P + diag(0, S, …)/h ⪰ εI`, `S ⪰ εI`, `R ⪰ εI`. All four are homogeneous in
//! `(P, S, R)`, so every `ε > 0` defines the same feasible set of directions: `ε` only fixes the
//! scale of the returned certificate (and makes infeasibility certificates well scaled). A
//! certificate is a point the `lmi` crate's independent check accepted (each matrix rebuilt
//! from the expression, definiteness with margin `ε` proved by eigenvalues or Cholesky).
//!
//! # Low-rank delayed term
//! When `A_d = B_d C` (`B_d` n×m, `C` m×n, `m < n`; e.g. the tracking loop, where only the `m`
//! informed vehicles see the delayed target, [`LkfSystem::tracking`]), write
//! `ẋ = A x + B_d y(t−h)`, `y = C x`, and put only `y`'s history in the functional:
//! `Ω_k = (1/h) ∫ L_k(θ) y(t+θ) dθ` (m entries), `ζ = [x(t); y(t−h); Ω_0; …; Ω_{N−1}]`,
//! `z = [x(t); hΩ_0; …]`, `V = zᵀPz + ∫ yᵀSy + h ∫∫ ẏᵀRẏ` with `S, R` of side `m`. Every step
//! above goes through with `x` replaced by `y` in the integral terms: `Ê_k ζ = C x(t) −
//! (−1)^k y(t−h) − 2 Σ_{j<k, k−j odd} (2j+1) Ω_j`, `ẏ = C F_0 ζ`, `F_0 = [A, B_d, 0, …]`, and
//! `Φ_N(h) = He(GᵀPF) + (Ce_x)ᵀS(Ce_x) − e_hᵀSe_h + h² (CF_0)ᵀR(CF_0) − Σ_{k=0}^{N} (2k+1)
//! Ê_kᵀRÊ_k`, positivity `P + diag(0_n, S, 3S, …)/h ≻ 0`. `V ≥ ε|x(t)|²` and `V̇ ≤ −ε|ζ|² ≤
//! −ε|x(t)|²` are what the Lyapunov–Krasovskii theorem needs, so the certificate is a proof for the
//! system `ẋ = A x + (B_d C) x(t−h)`. `C = I`, `B_d = A_d` ([`LkfSystem::full`]) is the plain
//! hierarchy above. The LMI side drops from `(N+2)n` to `n + (N+1)m`, the unknowns from
//! `O((N+1)²n²)` to `O((n+Nm)²)`; Clarabel's work grows with the cube of the PSD block's triangle
//! size, so this is what makes larger teams tractable. The reduced functional is a special case of
//! the full one up to the choice of `Ω`, so it can certify less at a given order; measured on the
//! tracking loop in docs/lkf.md.
//!
//! # Maximum certified delay
//! [`max_certified_delay`] bisects on `h ∈ [lo, hi]`, `hi` the exact delay margin (no
//! Lyapunov–Krasovskii certificate of the nominal system can exceed it); it first tries
//! `hi (1 − rel_tol)`, which high orders usually pass (one solve then decides). Bisection assumes the
//! certified set is an interval `(0, h_N]` below `hi`; this is not guaranteed for LKF criteria in
//! general, so the reported value is only ever the last `h` that actually passed verification
//! (never a bracket end that was not checked), and every tested `h` is kept in the result.

mod check;
mod conditions;
mod report;
mod search;
mod system;

use std::time::Instant;

use lmi::{LmiError, Problem, Solution, SolverSettings, SparseMatrix, SymMatrixVar, Verdict};
use nalgebra::DMatrix;

use crate::delay::{DelayError, DelayMargin, DelaySystem};
use crate::lkf::{Balancing, TimeScale};

pub(crate) use check::check_bessel_legendre;
pub use check::{BalancedSolve, DelayRoute, LkfCheck};
use conditions::bessel_legendre_problem;
#[cfg(test)]
pub(crate) use conditions::legendre_derivative_coefficients;
pub(crate) use conditions::{add_bessel_legendre, Selectors};
pub(crate) use report::check_report;
pub use report::OrderReport;
pub(crate) use search::{
    bracket_from_margin, hierarchy_with_margin, max_certified_delay_above, max_certified_delay_in, not_certifiable, MIN_RELATIVE_DELAY,
};
pub use search::{BracketKind, MaxDelay, UpperBracket};
use system::place;
pub use system::LkfSystem;
pub(crate) use system::{append_integrator, grow};

/// Why a Bessel–Legendre computation could not be carried out (a "not certified" outcome is
/// not an error).
#[derive(Debug, thiserror::Error)]
pub enum LkfError {
    /// The delay `h` is not finite and positive.
    #[error("delay h = {0} must be finite and > 0")]
    InvalidDelay(f64),
    /// The LMI margin `ε` ([`LkfSettings::margin`]) is not finite and positive.
    #[error("LKF margin {0} must be finite and > 0")]
    InvalidMargin(f64),
    /// The bisection's relative tolerance ([`LkfSettings::rel_tol`]) is outside `(0, 0.5)`.
    #[error("relative tolerance {0} must be in (0, 0.5)")]
    InvalidTolerance(f64),
    /// The bisection bracket is not `0 ≤ lo < hi < ∞`.
    #[error("bisection bracket [{lo}, {hi}] is not a valid 0 <= lo < hi < inf")]
    InvalidBracket {
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
    },
    /// The factors of `A_d = B_d C` do not have the shapes `n×n`, `n×m`, `m×n` with `n, m ≥ 1`.
    #[error("factored delayed term: A is {a:?}, Bd {bd:?}, C {c:?}; need n x n, n x m, m x n with n, m >= 1")]
    FactorShapes {
        /// `(rows, cols)` of `A`.
        a: (usize, usize),
        /// `(rows, cols)` of `B_d`.
        bd: (usize, usize),
        /// `(rows, cols)` of `C`.
        c: (usize, usize),
    },
    /// `A`, `B_d` or `C` has a non-finite entry.
    #[error("the factored system has a non-finite entry")]
    NonFinite,
    /// The `lmi` crate could not build or solve the problem.
    #[error("building the Bessel-Legendre LMI: {0}")]
    Lmi(#[from] LmiError),
    /// The fleet is larger than [`TRACKING_MAX_N`], refused before any LMI is built.
    #[error(
        "n = {n} vehicles exceeds the limit {limit}: the functional's P is a full (2n + N m)-sided variable block, so \
         Clarabel's KKT system grows like the cube of its triangle (measured on a path with 3 informed: n = 10 took \
         7.5 s of CPU for orders 0..3, n = 20 did not finish in 150 s, n = 300 ran out of memory); use the exact \
         margin and zero exclusion, which follow the informed vehicles only (margin --methods exact,zero-exclusion; \
         check or design --criterion zero-exclusion)"
    )]
    TooLarge {
        /// The vehicle count.
        n: usize,
        /// The largest count accepted.
        limit: usize,
    },
    /// The exact delay margin, the bisection's upper bracket, could not be computed.
    #[error("exact delay margin (the bisection's upper bracket): {0}")]
    Delay(#[from] DelayError),
}

/// Most vehicles [`LkfSystem::tracking`] accepts (see [`LkfError::TooLarge`]): refused before any
/// LMI is built.
pub const TRACKING_MAX_N: usize = 12;

/// Settings of the certificate and of the bisection.
#[derive(Clone, Debug)]
pub struct LkfSettings {
    /// The margin `ε` of every LMI (module docs: a scale, since the LMIs are homogeneous).
    pub margin: f64,
    /// Bisection stops when `hi − lo ≤ rel_tol · hi`.
    pub rel_tol: f64,
    /// Upper bracket when the system is stable for every delay (no finite exact margin).
    pub h_cap: f64,
    /// Solve the LMI on the balanced system (`crate::lkf::balance`) and map the certificate back
    /// to the user's data, where it is re-verified; `false` solves the user's data directly.
    pub balance: bool,
    /// The balanced system's time unit ([`TimeScale`]).
    pub time_scale: TimeScale,
    /// The interior-point solver's settings and the tolerances of the independent check.
    pub solver: SolverSettings,
}

impl Default for LkfSettings {
    fn default() -> Self {
        LkfSettings {
            margin: 1.0,
            rel_tol: 1e-4,
            h_cap: 1e3,
            balance: true,
            time_scale: TimeScale::Delay,
            solver: SolverSettings::default(),
        }
    }
}

impl LkfSettings {
    pub(crate) fn validate(&self) -> Result<(), LkfError> {
        if !(self.margin.is_finite() && self.margin > 0.0) {
            return Err(LkfError::InvalidMargin(self.margin));
        }
        if !(self.rel_tol > 0.0 && self.rel_tol < 0.5) {
            return Err(LkfError::InvalidTolerance(self.rel_tol));
        }
        if !(self.h_cap.is_finite() && self.h_cap > 0.0) {
            return Err(LkfError::InvalidBracket { lo: 0.0, hi: self.h_cap });
        }
        Ok(())
    }
}

/// The unknowns of the order-`N` LMI.
#[derive(Clone, Debug)]
pub struct BesselLegendreVars {
    /// `(n+Nm) × (n+Nm)`.
    pub p: SymMatrixVar,
    /// `S`, the weight of `∫ yᵀS y` over the delay interval (m × m, `y = C x`).
    pub s: SymMatrixVar,
    /// `R`, the weight of `h ∫ ẏᵀR ẏ` over the delay interval (m × m).
    pub r: SymMatrixVar,
}
