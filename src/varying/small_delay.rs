//! Constant delays too small for the constant-delay LMI (docs/time-varying.md#tiny-delays).
//!
//! The Bessel–Legendre functional of a constant delay `h` ([`check_bessel_legendre`]) mixes
//! terms of order 1 with terms of order `h` and `1/h`. At `h ‖A‖` near 10⁻⁹ the solver can no
//! longer resolve them: the LMI of a loop that is certainly stable at that delay comes back
//! infeasible or stalled (path-ends with the paper's gains: certified at 10⁻⁸, not at 10⁻⁹).
//! The time-varying functional on the range `[0, h]` with any rate ([`check_time_varying`])
//! has no such terms and stays well posed down to 10⁻³⁰⁰ (measured). Its certificate holds for
//! every delay function `τ(t) ∈ [0, h]`, the constant `τ ≡ h` among them, so it proves the same
//! statement at `h` (and more). [`check_constant_delay`] uses it when the constant-delay LMI
//! fails at a delay below [`SMALL_DELAY`], and says so.

use super::tvd::{check_common, check_time_varying, DelayRange, RateBound, TvdCheck, TvdError, TvdSettings};
use crate::lkf::{
    certified_decay_rate_of, check_bessel_legendre, check_report, decay_search, shifted, CertifiedDecay, CertifiedL2, DelayRoute, LkfCheck,
    LkfSettings, LkfSystem, DECAY_REL_TOL,
};
use crate::report::{Certificate, CheckReport, Condition, SolverInfo};

/// `h` times the loop's rate scale (the larger Frobenius norm of `A` and `B_d C`) below which a
/// failed constant-delay LMI is retried as a delay range: 10⁻⁵ (the constant LMI still
/// certifies at 2·10⁻⁸ on path-ends, so the range is tried only where needed, two decades
/// before the constant LMI stops resolving the loop).
pub(crate) const SMALL_DELAY: f64 = 1e-5;

/// How a constant delay was certified (one per check, so the variants' sizes do not matter).
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)]
pub enum ConstantDelayCheck {
    /// The constant-delay functional at `h`.
    Constant(LkfCheck),
    /// The constant-delay functional failed at a small `h`; the time-varying functional on
    /// `[0, h]` (any rate) was tried.
    Range {
        /// The constant-delay check that failed.
        constant: LkfCheck,
        /// The check of the time-varying functional on the range `[0, h]`.
        range: TvdCheck,
    },
}

/// The loop's rate scale: `max(‖A‖_F, ‖B_d C‖_F)`.
pub(crate) fn rate_scale(system: &LkfSystem) -> f64 {
    system.a.norm().max((&system.bd * &system.c).norm())
}

/// Whether `h` is small enough for the range fallback ([`SMALL_DELAY`]).
pub(crate) fn is_small_delay(system: &LkfSystem, h: f64) -> bool {
    h > 0.0 && h * rate_scale(system) < SMALL_DELAY
}

/// Certifies the constant delay `h`: the constant-delay functional, and when it fails at a
/// small delay, the delay range `[0, h]` (module docs).
pub fn check_constant_delay(system: &LkfSystem, order: usize, h: f64, settings: &LkfSettings) -> Result<ConstantDelayCheck, TvdError> {
    let constant = check_bessel_legendre(system, order, h, settings)?;
    if constant.certified || !is_small_delay(system, h) {
        return Ok(ConstantDelayCheck::Constant(constant));
    }
    let range = DelayRange::new(0.0, h, RateBound::Unknown)?;
    let tvd = TvdSettings { margin: settings.margin, solver: settings.solver.clone(), ..TvdSettings::default() };
    let range = check_time_varying(system, order, &range, &tvd)?;
    Ok(ConstantDelayCheck::Range { constant, range })
}

/// The certified decay rate at a constant delay `τ > 0`: the constant-delay functional on the
/// α-shifted loop ([`crate::lkf::BesselLegendre::certified_decay_rate`]), and when it does not certify near the exact
/// rate at a small delay (`is_small_delay`), also the range functional on `[0, τ]` of any rate
/// with one certificate for both ends of the shift (the larger certified α is kept). Why that proves decay α at τ: with `x_α = e^{αt} x`, a delay
/// `τ(t) ∈ [0, τ]` gives `ẋ_α = (A + αI) x_α + e^{α τ(t)} B_d C x_α(t − τ(t))`, whose delayed
/// gain lies between `B_d` and `e^{ατ} B_d`. The range LMI is matrix-convex in `B_d` (its
/// `B_d`-terms are `He(Gᵀ P F(B_d))`, affine, and `δ² ẏᵀ R ẏ` with `R ⪰ 0`; the Legendre
/// projections see only `C`), so holding at both ends it holds at every gain between, at every
/// instant. So `‖x(t)‖ ≤ c e^{−αt}` for every delay function in `[0, τ]`, the constant `τ` among
/// them.
pub fn certified_decay_rate_at(
    system: &LkfSystem,
    tau: f64,
    order: usize,
    exact_alpha: f64,
    settings: &LkfSettings,
) -> Result<CertifiedDecay, TvdError> {
    let constant = certified_decay_rate_of(system, tau, order, exact_alpha, settings)?;
    // Near the solver's resolution the constant route may pass at a poor α only: the range is
    // tried too, and the better of the two kept.
    let near_exact = constant.certified.is_some_and(|a| a >= exact_alpha * (1.0 - DECAY_REL_TOL) * (1.0 - 1e-12));
    if near_exact || !is_small_delay(system, tau) {
        return Ok(constant);
    }
    let range = DelayRange::new(0.0, tau, RateBound::Unknown)?;
    let tvd = TvdSettings { margin: settings.margin, solver: settings.solver.clone(), ..TvdSettings::default() };
    let certifies = |alpha: f64| -> Result<bool, TvdError> {
        let ends = [shifted(system, alpha, 0.0)?, shifted(system, alpha, tau)?];
        Ok(check_common(&ends, order, &range, &tvd)?.certified)
    };
    let (certified, solves) = decay_search(exact_alpha, certifies)?;
    let solves = constant.solves + solves;
    Ok(match (constant.certified, certified) {
        (Some(c), Some(r)) if c >= r => CertifiedDecay { solves, ..constant },
        (Some(_), None) => CertifiedDecay { solves, ..constant },
        _ => CertifiedDecay { order, certified, solves, route: DelayRoute::Range },
    })
}

/// An L2-gain certificate at a constant delay `τ`: `certify(order)`, and when it certifies nothing
/// at a small delay ([`is_small_delay`]), `certify(0)`. The order-`N ≥ 1` functional has terms
/// `S/τ` in `V > 0` that the solver cannot resolve near 10⁻³⁰⁰ (path-ends: none certified at
/// order 2), while order 0 (Jensen) has none: its certificate at `τ` is the same statement, and
/// the returned `order` says which order proved it.
pub(crate) fn l2_gain_at<E>(
    system: &LkfSystem,
    tau: f64,
    order: usize,
    certify: impl Fn(usize) -> Result<CertifiedL2, E>,
) -> Result<CertifiedL2, E> {
    let first = certify(order)?;
    if first.certified.is_some() || order == 0 || !is_small_delay(system, tau) {
        return Ok(first);
    }
    let zero = certify(0)?;
    let solves = first.solves + zero.solves;
    // Neither certified: the requested order's attempt is the one reported.
    Ok(match zero.certified {
        Some(_) => CertifiedL2 { solves, ..zero },
        None => CertifiedL2 { solves, ..first },
    })
}

impl ConstantDelayCheck {
    /// True exactly when the route's independent check passed.
    pub fn certified(&self) -> bool {
        match self {
            ConstantDelayCheck::Constant(c) => c.certified,
            ConstantDelayCheck::Range { range, .. } => range.certified,
        }
    }

    /// Which functional decided: [`DelayRoute::Constant`] or [`DelayRoute::Range`].
    pub fn route(&self) -> DelayRoute {
        match self {
            ConstantDelayCheck::Constant(_) => DelayRoute::Constant,
            ConstantDelayCheck::Range { .. } => DelayRoute::Range,
        }
    }

    /// The common certificate report; `covers` says which loop.
    pub fn report(&self, covers: &str) -> CheckReport {
        match self {
            ConstantDelayCheck::Constant(c) => check_report(c, covers),
            ConstantDelayCheck::Range { constant, range } => range_report(constant, range, covers),
        }
    }
}

fn range_report(constant: &LkfCheck, range: &TvdCheck, covers: &str) -> CheckReport {
    let h = range.range.tau_max;
    let sol = &range.solution;
    let certificate = Certificate::new()
        .scalar_entry("order", range.order as f64)
        .scalar_entry("h", h)
        .scalar_entry("margin", range.margin)
        .text_entry("route", "time-varying functional on the delay range [0, h], any rate (the constant-delay LMI failed at this small h)");
    CheckReport {
        criterion: format!("bessel-legendre:{}", range.order),
        title: format!("Bessel-Legendre LKF (order {}, delay range [0, h], any rate) of the nominal loop", range.order),
        theorem: None,
        certified: range.certified,
        tau: h,
        conditions: sol.lmis.iter().map(Condition::from_lmi).collect(),
        certificate,
        solver: Some(SolverInfo { status: sol.status.to_string(), iterations: sol.iterations, solve_time_s: range.seconds }),
        covers: Some(format!("{covers}; proved for every delay tau(t) in [0, tau] of any rate, which contains the constant tau")),
        notes: vec![
            format!(
                "the constant-delay LMI at tau = {} (tau x rate scale < {}) is beyond the solver's resolution (lmi verdict {}); \
                 the time-varying functional on [0, tau] was solved instead (lmi verdict {}): its certificate covers every delay \
                 function in that range, the constant delay among them (docs/time-varying.md#tiny-delays)",
                crate::report::number(h),
                SMALL_DELAY,
                constant.verdict,
                range.verdict
            ),
            format!("lmi verdict {}", range.verdict),
        ],
    }
}

/// `range` with a lower end `τ1 > 0` too small for the functional's fixed segment `[0, τ1]`
/// (`τ1` times the largest rate scale of `systems` below [`SMALL_DELAY`]: its terms in `1/τ1`
/// swamp the rest, measured on path-ends: order 1 certifies `τ2` = 0.617 from `τ1` = 0 but 0.162
/// from 10⁻⁹) moved to 0. Every delay function in `[τ1, τ2]` lies in `[0, τ2]` with the same
/// rate bound, so a certificate of the widened range proves the asked one; the check reports the
/// range it certified (`TvdCheck::range`).
///
/// A whole range that small (`τ2` below the same threshold) is taken with any rate as well: a
/// bounded rate adds terms the solver cannot resolve there either (design --graphs at
/// τ = 10⁻³⁰⁰ with rate 0 stalled), and any rate contains every bounded one.
pub(super) fn widened(systems: &[LkfSystem], range: &DelayRange) -> DelayRange {
    let scale = systems.iter().map(rate_scale).fold(0.0, f64::max);
    let tiny = |h: f64| h > 0.0 && h * scale < SMALL_DELAY;
    let mut out = *range;
    if tiny(range.tau_min) {
        out.tau_min = 0.0;
    }
    if tiny(range.tau_max) {
        out.rate = RateBound::Unknown;
    }
    out
}
