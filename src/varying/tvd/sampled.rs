//! Sampled, delayed and possibly lost measurements as a sawtooth delay
//! ([`DelayRange::sampled`]): the largest certified transport delay or sampling period.

use std::time::Instant;

use serde::Serialize;

use super::check::check_time_varying;
use super::search::{bisect_largest, max_certified_range_end, BisectionTests};
use super::{DelayRange, RateBound, TvdError, TvdSettings};
use crate::lkf::LkfSystem;

/// What a sampled-measurement search looked for.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SampledQuantity {
    /// The largest transport delay `τ` for a given period.
    Delay,
    /// The largest sampling period `T_s` for a given transport delay.
    Period,
}

/// The largest certified `τ` (for a period) or `T_s` (for a delay) of sampled, delayed and
/// possibly lost measurements ([`DelayRange::sampled`]), at one order.
#[derive(Clone, Debug, Serialize)]
pub struct SampledSearch {
    /// The Bessel–Legendre order `N`.
    pub order: usize,
    /// What was searched for: the delay or the period.
    pub quantity: SampledQuantity,
    /// The given period (quantity `delay`) or the given delay (quantity `period`).
    pub given: f64,
    /// Consecutive lost packets allowed (the last received value is held).
    pub max_drops: u32,
    /// The largest value of `quantity` that passed verification.
    pub certified: Option<f64>,
    /// The smallest tested value above `certified` that failed.
    pub failed_above: Option<f64>,
    /// The search's upper bracket for `quantity` (from the exact window: every constant delay in
    /// the range must be stable).
    pub upper: f64,
    /// Every `(value, certified)` tested, in order.
    pub tested: Vec<(f64, bool)>,
    /// Wall-clock time of the search, in s.
    pub seconds: f64,
}

/// The largest `τ ∈ [0, upper − (d+1)T_s)` with `[τ, τ + (d+1)T_s]` certified (rate unknown), where
/// `upper` bounds every certifiable range (the end of the first exact stability window). `None`
/// when even `τ = 0` fails.
pub(crate) fn max_certified_sampled_delay(
    system: &LkfSystem,
    order: usize,
    period: f64,
    max_drops: u32,
    upper: f64,
    settings: &TvdSettings,
) -> Result<SampledSearch, TvdError> {
    let started = Instant::now();
    let width = DelayRange::sampled(0.0, period, max_drops)?.tau_max;
    let mut passes = |tau: f64| Ok(check_time_varying(system, order, &DelayRange::sampled(tau, period, max_drops)?, settings)?.certified);
    let bracket = upper - width;
    let search = if bracket <= 0.0 {
        BisectionTests { failed_above: Some(0.0), ..BisectionTests::default() }
    } else if passes(0.0)? {
        let mut s = bisect_largest(0.0, bracket, settings.rel_tol, &mut passes)?;
        s.tested.insert(0, (0.0, true));
        s.passed = s.passed.or(Some(0.0));
        s
    } else {
        BisectionTests { failed_above: Some(0.0), tested: vec![(0.0, false)], ..BisectionTests::default() }
    };
    Ok(SampledSearch {
        order,
        quantity: SampledQuantity::Delay,
        given: period,
        max_drops,
        certified: search.passed,
        failed_above: search.failed_above,
        upper: bracket.max(0.0),
        tested: search.tested,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// The largest period `T_s` with `[τ, τ + (d+1)T_s]` certified (rate unknown); `upper` is the end
/// of the exact stability window containing `τ`.
pub(crate) fn max_certified_sample_period(
    system: &LkfSystem,
    order: usize,
    tau: f64,
    max_drops: u32,
    upper: f64,
    settings: &TvdSettings,
) -> Result<SampledSearch, TvdError> {
    let m = max_certified_range_end(system, order, tau, RateBound::Unknown, upper, settings)?;
    let per_period = f64::from(max_drops) + 1.0;
    let to_period = |tau_max: f64| (tau_max - tau) / per_period;
    Ok(SampledSearch {
        order,
        quantity: SampledQuantity::Period,
        given: tau,
        max_drops,
        certified: m.certified.map(to_period),
        failed_above: m.failed_above.map(to_period),
        upper: to_period(upper),
        tested: m.tested.iter().map(|&(h, ok)| (to_period(h), ok)).collect(),
        seconds: m.seconds,
    })
}
