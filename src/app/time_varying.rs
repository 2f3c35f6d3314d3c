//! Time-varying, interval and sampled delays (`crate::varying`) for `delay-system` and `margin`:
//! validated specifications, and the JSON they add.
//!
//! JSON: `max_tau.time_varying = {"mu": number|null, "rate": "bounded"|"unknown", "tau_min",
//! "by_order": [τ2 or null, …]}` (index = order); `time_varying` (details per order: `certified`,
//! `failed_above`, `solves`, `seconds`, the bracket `upper`/`upper_kind`, `note`);
//! `sampled = {"quantity": "delay"|"period", "given", "max_drops", "certified", …}`.

use serde::Serialize;

use crate::app::error::require;
use crate::app::AppError;
use crate::delay::{DelayMarginReport, DelaySystem};
use crate::falsify::{certificate_gap, CertificateGap, FalsifySettings};
use crate::lkf::LkfSystem;
use crate::report::number;
use crate::varying::{
    max_certified_sample_period, max_certified_sampled_delay, time_varying_hierarchy, upper_bracket, RateBound, SampledSearch,
    TimeVaryingReport, TvdSettings,
};

/// Largest accepted rate bound (`|τ̇| ≤ μ`); above 1 the bounded-rate functional's `Q` term is
/// useless anyway, and `unknown` covers every rate.
pub const MAX_MU: f64 = 1e3;
/// Largest accepted `τ1`, `T_s` and given delay \[s\].
pub const MAX_DELAY: f64 = 1e6;
/// Most consecutive lost packets accepted.
pub const MAX_DROPS: u32 = 1000;

/// `τ(t) ∈ [tau_min, τ2]`, `|τ̇| ≤ μ` or any rate; `τ2` is what the search finds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VariationSpec {
    /// The lower end τ1 ≥ 0 of the delay interval \[s\].
    pub tau_min: f64,
    /// How fast the delay may vary: `|τ̇| ≤ μ`, or any rate.
    pub rate: RateBound,
}

impl VariationSpec {
    /// `mu`: `None` for an unknown rate (fields `mu`, `tau_min`).
    pub fn new(mu: Option<f64>, tau_min: Option<f64>) -> Result<Self, AppError> {
        let rate = match mu {
            None => RateBound::Unknown,
            Some(mu) => {
                let mu = require("mu", mu, 0.0, false)?;
                if mu > MAX_MU {
                    return Err(AppError::invalid("mu", format!("{} exceeds {MAX_MU}; use `unknown` for any rate", number(mu))));
                }
                RateBound::Bounded(mu)
            }
        };
        Ok(VariationSpec { tau_min: bounded_delay("tau_min", tau_min.unwrap_or(0.0), false)?, rate })
    }
}

/// Parses a rate bound: a number `≥ 0` or `unknown` (`None`).
pub fn parse_mu(text: &str) -> Result<Option<f64>, AppError> {
    let t = text.trim();
    if t.eq_ignore_ascii_case("unknown") {
        return Ok(None);
    }
    t.parse::<f64>().map(Some).map_err(|_| AppError::invalid("mu", format!("`{t}` is neither a number nor `unknown`")))
}

fn bounded_delay(field: &str, value: f64, strict: bool) -> Result<f64, AppError> {
    let v = require(field, value, 0.0, strict)?;
    if v > MAX_DELAY {
        return Err(AppError::invalid(field, format!("{} exceeds {MAX_DELAY} s", number(v))));
    }
    Ok(v)
}

/// Packets every `T_s`, delayed by `τ`, up to `max_drops` lost in a row: either the period is given
/// (the largest certified `τ` is searched) or the delay (the largest certified `T_s`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SamplingSpec {
    /// The period is given: the largest certified delay `τ` is searched.
    LargestDelay {
        /// The sample period `T_s` > 0 \[s\].
        period: f64,
        /// Most consecutive lost packets (at most [`MAX_DROPS`]).
        max_drops: u32,
    },
    /// The delay is given: the largest certified period `T_s` is searched.
    LargestPeriod {
        /// The delay `τ` ≥ 0 of every packet \[s\].
        tau: f64,
        /// Most consecutive lost packets (at most [`MAX_DROPS`]).
        max_drops: u32,
    },
}

impl SamplingSpec {
    /// Exactly one of `period` (fields `sample_period`) and `tau` (field `tau`) is given.
    pub fn new(period: Option<f64>, tau: Option<f64>, max_drops: u32) -> Result<Self, AppError> {
        if max_drops > MAX_DROPS {
            return Err(AppError::invalid("max_drops", format!("{max_drops} exceeds {MAX_DROPS}")));
        }
        match (period, tau) {
            (Some(p), None) => Ok(SamplingSpec::LargestDelay { period: bounded_delay("sample_period", p, true)?, max_drops }),
            (None, Some(t)) => Ok(SamplingSpec::LargestPeriod { tau: bounded_delay("tau", t, false)?, max_drops }),
            (Some(_), Some(_)) => Err(AppError::invalid(
                "sample_period",
                "give either the sample period (to find the largest delay) or the delay --tau (to find the largest period), not both",
            )),
            (None, None) => Err(AppError::invalid("sample_period", "give the sample period or the delay --tau")),
        }
    }
}

/// Whether a delay range's rate is bounded (`rate` in JSON, beside `mu`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RateKind {
    /// `|τ̇| ≤ mu`.
    Bounded,
    /// Any rate, jumps included (`mu` is `null`).
    Unknown,
}

crate::report::named_kinds! {
    RateKind { Bounded => "bounded", Unknown => "unknown" }
}

impl RateKind {
    /// The kind of a rate bound.
    pub fn of(rate: RateBound) -> Self {
        match rate {
            RateBound::Bounded(_) => RateKind::Bounded,
            RateBound::Unknown => RateKind::Unknown,
        }
    }
}

/// `max_tau.time_varying`.
#[derive(Debug, Clone, Serialize)]
pub struct TimeVaryingMaxTau {
    /// The rate bound μ on `|τ̇|`; `None`: the rate is unknown (any rate, jumps included).
    pub mu: Option<f64>,
    /// `bounded` (`|τ̇| ≤ mu`) or `unknown`.
    pub rate: RateKind,
    /// The lower end τ1 of the delay interval \[s\].
    pub tau_min: f64,
    /// The largest certified upper end τ2 \[s\] per Bessel–Legendre order (index = order); `None`:
    /// nothing certified at that order.
    pub by_order: Vec<Option<f64>>,
}

/// `time_varying`: the searches behind `max_tau.time_varying`.
#[derive(Debug, Clone, Serialize)]
pub struct TimeVaryingDetails {
    /// The per-order searches (flattened: their keys are this object's).
    #[serde(flatten)]
    pub report: TimeVaryingReport,
    /// The functional, in words ([`FUNCTIONAL`]).
    pub functional: &'static str,
    /// What a certificate proves ([`COVERS`]).
    pub covers: &'static str,
}

/// What the functional is (for the JSON).
pub const FUNCTIONAL: &str = "Bessel-Legendre functional split at t - tau_min and t - tau(t), reciprocally convex combination of the two \
     varying pieces, conditions at the vertices tau in {tau_min, tau_max} x tau' in {-mu, mu} (one condition with an unknown rate, \
     where the functional does not depend on tau(t))";

/// What a certificate proves.
pub const COVERS: &str = "asymptotic stability for every delay profile tau(t) in [tau_min, tau_max] with |tau'| <= mu (any piecewise \
     continuous profile, jumps included, when the rate is unknown)";

/// The largest certified `τ2` of orders `0..=max_order` for `spec`, bracketed by the exact
/// analysis `report` of the constant-delay system.
pub fn time_varying(
    system: &LkfSystem,
    max_order: usize,
    spec: &VariationSpec,
    report: &DelayMarginReport,
) -> Result<(TimeVaryingMaxTau, TimeVaryingDetails), AppError> {
    let r = time_varying_hierarchy(system, max_order, spec.tau_min, spec.rate, report, &TvdSettings::default())?;
    let max_tau = TimeVaryingMaxTau { mu: spec.rate.mu(), rate: RateKind::of(spec.rate), tau_min: spec.tau_min, by_order: r.by_order() };
    Ok((max_tau, TimeVaryingDetails { report: r, functional: FUNCTIONAL, covers: COVERS }))
}

/// `sampled`: the search for the sampled-measurement spec at one order.
#[derive(Debug, Clone, Serialize)]
pub struct SampledDetails {
    /// The search (flattened); `None` when there was nothing to search below (`note` says why).
    #[serde(flatten)]
    pub search: Option<SampledSearch>,
    /// Why nothing was searched (no upper bracket above the start); `None` when the search ran.
    pub note: Option<String>,
    /// What a certificate proves, in words.
    pub covers: &'static str,
}

/// The largest certified `τ` or `T_s` for `spec` at `order` (rate unknown: the held value's
/// delay is a sawtooth that jumps down at each received packet).
pub fn sampled(system: &LkfSystem, order: usize, spec: &SamplingSpec, report: &DelayMarginReport) -> Result<SampledDetails, AppError> {
    let settings = TvdSettings::default();
    let covers = "packets every T_s, each delayed by tau, up to max_drops lost in a row and the last value held: the delay of the held \
                  value is a sawtooth in [tau, tau + (max_drops + 1) T_s]; certified for every such sequence (the functional allows \
                  any delay profile in that range)";
    let start = match *spec {
        SamplingSpec::LargestDelay { .. } => 0.0,
        SamplingSpec::LargestPeriod { tau, .. } => tau,
    };
    let upper = match upper_bracket(report, start, settings.h_cap) {
        Ok((u, _)) => u,
        Err(note) => return Ok(SampledDetails { search: None, note: Some(note), covers }),
    };
    let search = match *spec {
        SamplingSpec::LargestDelay { period, max_drops } => {
            max_certified_sampled_delay(system, order, period, max_drops, upper, &settings)?
        }
        SamplingSpec::LargestPeriod { tau, max_drops } => max_certified_sample_period(system, order, tau, max_drops, upper, &settings)?,
    };
    Ok(SampledDetails { search: Some(search), note: None, covers })
}

/// Counterexample search for the highest order's certified `τ2` (at 0.95 of it, and on a grid up
/// to 1.2 × the exact margin, or 2 × the bound when there is none); `None` when nothing was
/// certified.
pub fn falsification_of(
    system: &DelaySystem,
    spec: &VariationSpec,
    max: &TimeVaryingMaxTau,
    exact: Option<f64>,
) -> Result<Option<CertificateGap>, AppError> {
    let Some(certified) = max.by_order.last().copied().flatten() else { return Ok(None) };
    let ceiling = exact.map_or(2.0 * certified, |e| 1.2 * e).max(1.2 * certified);
    Ok(Some(certificate_gap(system, spec.tau_min, spec.rate, certified, 0.95, ceiling, 24, &FalsifySettings::default())?))
}
