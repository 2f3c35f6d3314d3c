//! A certified decay rate for the nominal tracking loop at a fixed delay, by the Bessel–Legendre
//! functional on the α-shifted system (docs/derivations.md#certified-decay-rate).
//!
//! With `x_α(t) = e^{αt} x(t)`, `ẋ = A x + A_d x(t − h)` becomes
//! `ẋ_α = (A + αI) x_α + e^{αh} A_d x_α(t − h)`. A Lyapunov–Krasovskii certificate of the shifted
//! system at `h = τ` proves `‖x_α‖` bounded, i.e. `‖x(t)‖ ≤ C e^{−αt}`: decay rate at least α. The
//! tracking loop's factored delayed term `A_d = B_d C` shifts to `(e^{αh} B_d) C`, so the smaller
//! factored LMI ([`LkfSystem::tracking`]) is kept. The largest certified α is found by bisection on
//! `[0, α_exact]` (nothing above the exact decay rate can be certified); the reported value is the
//! last α whose LMI passed the `lmi` crate's independent check, never an unchecked bracket end.

use nalgebra::DMatrix;
use serde::Serialize;

use crate::lkf::{check_bessel_legendre, DelayRoute, LkfCheck, LkfError, LkfSettings, LkfSystem};

/// The bisection on α stops when `hi − lo ≤ DECAY_REL_TOL · hi`.
pub const DECAY_REL_TOL: f64 = 1e-3;

/// The certified decay rate of one order.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CertifiedDecay {
    /// The Bessel–Legendre order `N`.
    pub order: usize,
    /// The largest α whose shifted LMI was certified; `None` when not even α = 0 (stability at τ)
    /// is certified at this order.
    pub certified: Option<f64>,
    /// LMI solves of the bisection.
    pub solves: usize,
    /// Which functional certified it: the constant-delay one, or the delay range `[0, τ]` of
    /// any rate at a delay too small for it (`varying::certified_decay_rate_at`).
    pub route: DelayRoute,
}

/// The α-shifted factored system `(A + αI, e^{αh} B_d, C)`.
pub(crate) fn shifted(system: &LkfSystem, alpha: f64, h: f64) -> Result<LkfSystem, LkfError> {
    let n = system.dim();
    LkfSystem::factored(&system.a + DMatrix::identity(n, n) * alpha, &system.bd * (alpha * h).exp(), system.c.clone())
}

fn certifies(system: &LkfSystem, order: usize, alpha: f64, tau: f64, settings: &LkfSettings) -> Result<bool, LkfError> {
    Ok(check_bessel_legendre(&shifted(system, alpha, tau)?, order, tau, settings)?.certified)
}

/// One solve: does the order-`order` functional certify decay rate `alpha` for `system` at
/// delay `tau`? (The check report carries the verified certificate.)
pub(crate) fn check_decay_rate_of(
    system: &LkfSystem,
    order: usize,
    tau: f64,
    alpha: f64,
    settings: &LkfSettings,
) -> Result<LkfCheck, LkfError> {
    check_bessel_legendre(&shifted(system, alpha, tau)?, order, tau, settings)
}

/// The largest α certified at `order` for any factored system (e.g. [`LkfSystem::full`] of a
/// generic delay system) at delay `tau > 0`, searched below the exact decay rate `exact_alpha`.
pub(crate) fn certified_decay_rate_of(
    system: &LkfSystem,
    tau: f64,
    order: usize,
    exact_alpha: f64,
    settings: &LkfSettings,
) -> Result<CertifiedDecay, LkfError> {
    if !(tau.is_finite() && tau > 0.0) {
        return Err(LkfError::InvalidDelay(tau));
    }
    let (certified, solves) = decay_search(exact_alpha, |alpha| certifies(system, order, alpha, tau, settings))?;
    Ok(CertifiedDecay { order, certified, solves, route: DelayRoute::Constant })
}

/// The largest α below the exact rate `exact_alpha` that `certifies` passes, with the number of
/// tests: one near the exact rate (high orders usually pass there, and one solve decides), one
/// at 0 (stability at all), then a bisection to [`DECAY_REL_TOL`]. `None` when not even 0 passes
/// (or the exact rate is not positive: nothing to certify).
pub(crate) fn decay_search<E>(exact_alpha: f64, mut certifies: impl FnMut(f64) -> Result<bool, E>) -> Result<(Option<f64>, usize), E> {
    if exact_alpha.is_nan() || exact_alpha <= 0.0 {
        return Ok((None, 0));
    }
    let near = exact_alpha * (1.0 - DECAY_REL_TOL);
    if certifies(near)? {
        return Ok((Some(near), 1));
    }
    if !certifies(0.0)? {
        return Ok((None, 2));
    }
    let mut solves = 2;
    let counted = |alpha: f64| {
        solves += 1;
        certifies(alpha)
    };
    let lo = crate::search::bisect_between(0.0, near, |lo, hi| hi - lo <= DECAY_REL_TOL * hi, counted)?.pass;
    Ok((Some(lo), solves))
}
