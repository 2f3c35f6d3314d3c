//! The largest certified `τ2`: bisection from the exact bracket, warm-started across orders and
//! for sets of systems, and the hierarchy over orders.

use std::time::Instant;

use serde::Serialize;

use super::check::check_common;
use super::{DelayRange, RateBound, TvdError, TvdSettings, MAX_ORDER};
use crate::delay::{DelayMarginReport, StabilityWindow};
use crate::lkf::{BracketKind, LkfSystem};

/// The largest certified `τ2` of one order for a given `τ1` and rate bound.
#[derive(Clone, Debug, Serialize)]
pub struct MaxRangeEnd {
    /// The Bessel–Legendre order `N`.
    pub order: usize,
    /// The given `τ1`.
    pub tau_min: f64,
    /// The given rate bound.
    pub rate: RateBound,
    /// The largest `τ2` that passed verification (`None` if none did).
    pub certified: Option<f64>,
    /// The smallest tested `τ2` above `certified` that failed.
    pub failed_above: Option<f64>,
    /// The search's upper bracket: no certificate can exceed it (the constant delays of the
    /// range must all be stable, so it is the end of the exact stability window containing `τ1`).
    pub upper: f64,
    /// The LMI margin `ε` used ([`TvdSettings::margin`]).
    pub margin: f64,
    /// The search's relative tolerance used ([`TvdSettings::rel_tol`]).
    pub rel_tol: f64,
    /// Every `(τ2, certified)` tested, in order.
    pub tested: Vec<(f64, bool)>,
    /// Wall-clock time of the search, in s.
    pub seconds: f64,
}

impl MaxRangeEnd {
    /// The report of a search from its tests: `certified` is the largest `τ2` that passed,
    /// `failed_above` the smallest failure above it.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn from_tests(
        order: usize,
        tau_min: f64,
        rate: RateBound,
        upper: f64,
        settings: &TvdSettings,
        tested: Vec<(f64, bool)>,
        started: Instant,
    ) -> Self {
        let certified = tested.iter().filter(|t| t.1).map(|t| t.0).reduce(f64::max);
        let failed_above = tested.iter().filter(|&&(v, ok)| !ok && certified.is_none_or(|p| v > p)).map(|t| t.0).reduce(f64::min);
        MaxRangeEnd {
            order,
            tau_min,
            rate,
            certified,
            failed_above,
            upper,
            margin: settings.margin,
            rel_tol: settings.rel_tol,
            tested,
            seconds: started.elapsed().as_secs_f64(),
        }
    }
}

/// Bisects for the largest certified `τ2 ∈ (τ1, upper]`: `upper·(1 − rel_tol)` first (high orders
/// usually pass there), then midpoints until `hi − lo ≤ rel_tol · hi`. Assumes the certified set
/// of `τ2` is an interval above `τ1` (the ranges are nested, so a certificate for `[τ1, τ2]`
/// certifies every smaller range only if the functional carries over, which it need not);
/// only verified points are ever reported.
pub fn max_certified_range_end(
    system: &LkfSystem,
    order: usize,
    tau_min: f64,
    rate: RateBound,
    upper: f64,
    settings: &TvdSettings,
) -> Result<MaxRangeEnd, TvdError> {
    max_certified_range_end_from(system, order, tau_min, rate, upper, None, settings)
}

/// [`max_certified_range_end`] with a hint tried first (e.g. the previous order's value, which the
/// nesting of the orders makes likely to pass): it becomes the lower bracket if it passes.
pub(super) fn max_certified_range_end_from(
    system: &LkfSystem,
    order: usize,
    tau_min: f64,
    rate: RateBound,
    upper: f64,
    hint: Option<f64>,
    settings: &TvdSettings,
) -> Result<MaxRangeEnd, TvdError> {
    max_common_range_end(std::slice::from_ref(system), order, tau_min, rate, upper, hint, settings)
}

/// [`max_certified_range_end_from`] for one functional common to all of `systems` (arbitrary
/// switching among them).
pub(super) fn max_common_range_end(
    systems: &[LkfSystem],
    order: usize,
    tau_min: f64,
    rate: RateBound,
    upper: f64,
    hint: Option<f64>,
    settings: &TvdSettings,
) -> Result<MaxRangeEnd, TvdError> {
    DelayRange::new(tau_min, upper, rate)?;
    let started = Instant::now();
    let mut passes = |tau_max: f64| Ok(check_common(systems, order, &DelayRange::new(tau_min, tau_max, rate)?, settings)?.certified);
    let mut lo = tau_min;
    let mut hinted = None;
    if let Some(h) = hint.filter(|&h| h > tau_min && h < upper) {
        let ok = passes(h)?;
        hinted = Some((h, ok));
        if ok {
            lo = h;
        }
    }
    let mut search = bisect_largest(lo, upper, settings.rel_tol, &mut passes)?;
    if let Some((h, ok)) = hinted {
        search.tested.insert(0, (h, ok));
        if ok && search.passed.is_none() {
            search.passed = Some(h);
        }
        if !ok && search.passed.is_none_or(|p| h > p) {
            search.failed_above = Some(search.failed_above.map_or(h, |f| f.min(h)));
        }
    }
    Ok(MaxRangeEnd {
        order,
        tau_min,
        rate,
        certified: search.passed,
        failed_above: search.failed_above,
        upper,
        margin: settings.margin,
        rel_tol: settings.rel_tol,
        tested: search.tested,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// Relative steps above a known passing `τ2` at which [`max_common_range_end_warm`] looks for the
/// first failure: the next order's value is usually within a few percent of the previous one's.
pub(super) const WARM_EXPANSION: [f64; 4] = [0.005, 0.02, 0.08, 0.32];

/// `max_common_range_end` with a warm bracket, for sets of systems whose every solve is
/// expensive. `known` (e.g. the previous order's certified value) is solved at this order first;
/// when it passes, the first failure above it is looked for at `known·(1 + d)`, `d` in
/// `WARM_EXPANSION` (below `upper`), and the bracket so found is bisected until
/// `hi − lo ≤ rel_tol · hi`. Without `known`, or when it fails, `(tau_min, upper)` (or
/// `(tau_min, known)`) is bisected directly: no first test at the top, which a set almost never
/// reaches. The same report and guarantee as `max_common_range_end`: the certified value is the
/// largest tested `τ2` that passed verification, nothing untested is claimed, and the search
/// assumes the certified `τ2` form an interval.
pub fn max_common_range_end_warm(
    systems: &[LkfSystem],
    order: usize,
    tau_min: f64,
    rate: RateBound,
    upper: f64,
    known: Option<f64>,
    settings: &TvdSettings,
) -> Result<MaxRangeEnd, TvdError> {
    DelayRange::new(tau_min, upper, rate)?;
    let started = Instant::now();
    let mut tested: Vec<(f64, bool)> = Vec::new();
    let mut test = |tau_max: f64| -> Result<bool, TvdError> {
        let ok = check_common(systems, order, &DelayRange::new(tau_min, tau_max, rate)?, settings)?.certified;
        tested.push((tau_max, ok));
        Ok(ok)
    };
    let (mut pass, mut fail) = (tau_min, upper);
    if let Some(k) = known.filter(|&k| k > tau_min && k < upper) {
        if test(k)? {
            pass = k;
            for d in WARM_EXPANSION {
                let t = k * (1.0 + d);
                if t >= upper * (1.0 - settings.rel_tol) {
                    break;
                }
                if test(t)? {
                    pass = t;
                } else {
                    fail = t;
                    break;
                }
            }
        } else {
            fail = k;
        }
    }
    let smallest = tau_min + crate::lkf::MIN_RELATIVE_DELAY * (upper - tau_min);
    crate::search::bisect_between(pass, fail, |p, f| f - p <= settings.rel_tol * f.abs() || f <= smallest, &mut test)?;
    Ok(MaxRangeEnd::from_tests(order, tau_min, rate, upper, settings, tested, started))
}

/// What [`bisect_largest`] found: the largest value that passed, the smallest failure above it,
/// and every test in order.
#[derive(Clone, Debug, Default)]
pub(super) struct BisectionTests {
    pub passed: Option<f64>,
    pub failed_above: Option<f64>,
    pub tested: Vec<(f64, bool)>,
}

/// The largest `v ∈ (lo, hi]` for which `passes(v)`, assuming the passing set is an interval
/// starting at `lo`: `hi·(1 − rel_tol)` first (high orders usually pass there), then midpoints
/// until `hi − lo ≤ rel_tol · hi`, or [`crate::lkf::MAX_BISECTIONS`] steps (the shared loop
/// [`crate::lkf`] bisects with), or the bracket shrinks below
/// 10⁻⁶ of its width above `lo`. Only tested values are reported.
pub(super) fn bisect_largest(
    lo: f64,
    hi: f64,
    rel_tol: f64,
    mut passes: impl FnMut(f64) -> Result<bool, TvdError>,
) -> Result<BisectionTests, TvdError> {
    let mut out = BisectionTests::default();
    let mut test = |v: f64, out: &mut BisectionTests| -> Result<bool, TvdError> {
        let ok = passes(v)?;
        out.tested.push((v, ok));
        if ok {
            out.passed = Some(v);
        }
        Ok(ok)
    };
    let (floor, mut lo, mut hi) = (lo, lo, hi);
    let top = hi - rel_tol * hi.abs();
    if top > lo {
        if test(top, &mut out)? {
            lo = top;
        } else {
            hi = top;
        }
    }
    let smallest = floor + 1e-6 * (hi - floor);
    crate::search::bisect_between(lo, hi, |p, f| f - p <= rel_tol * f.abs() || f <= smallest, |v| test(v, &mut out))?;
    let passed = out.passed;
    out.failed_above = out.tested.iter().filter(|&&(v, ok)| !ok && passed.is_none_or(|p| v > p)).map(|t| t.0).reduce(f64::min);
    Ok(out)
}

/// The end of the exact stability window (of constant delays) that contains `tau_min`: every
/// constant delay in `[τ1, τ2]` is one of the delay profiles a certificate covers, so no
/// certified `τ2` can exceed it. `h_cap` when the window is unbounded; `Err(note)` when `τ1` is in
/// no window (then nothing can be certified).
pub(crate) fn upper_bracket(report: &DelayMarginReport, tau_min: f64, h_cap: f64) -> Result<(f64, BracketKind), String> {
    let inside = |w: &&StabilityWindow| (w.start < tau_min || (w.start == 0.0 && tau_min == 0.0)) && w.end.is_none_or(|e| tau_min < e);
    match report.stability_windows.iter().find(inside) {
        Some(StabilityWindow { end: Some(e), .. }) => Ok((*e, BracketKind::Exact)),
        Some(StabilityWindow { end: None, .. }) if report.windows_horizon.is_none() => Ok((h_cap.max(2.0 * tau_min), BracketKind::Cap)),
        Some(_) => Err(format!(
            "the exact analysis enumerated the stability windows only up to {}: no upper bracket above tau_min",
            crate::report::number(report.windows_horizon.unwrap_or(f64::NAN))
        )),
        None => Err(format!(
            "not certifiable: the system is not asymptotically stable for the constant delay tau_min = {} (no exact stability \
             window contains it), so no delay range starting there can be certified",
            crate::report::number(tau_min)
        )),
    }
}

/// The largest certified `τ2` of orders `0..=max_order` for `τ1 = tau_min` and a rate bound.
#[derive(Clone, Debug, Serialize)]
pub struct TimeVaryingReport {
    /// The given `τ1`.
    pub tau_min: f64,
    /// The given rate bound.
    pub rate: RateBound,
    /// The bracket (the exact window's end, or the cap) and its kind (`exact`, `cap`).
    pub upper: Option<f64>,
    /// The kind of `upper`: `exact` or `cap`; `None` with it.
    pub upper_kind: Option<BracketKind>,
    /// One search per order, `0..=max_order` (empty when nothing was searched).
    pub orders: Vec<MaxRangeEnd>,
    /// Why nothing was searched, when that is known before solving.
    pub note: Option<String>,
}

impl TimeVaryingReport {
    /// The certified `τ2` per order (`None` where nothing passed).
    pub fn by_order(&self) -> Vec<Option<f64>> {
        self.orders.iter().map(|m| m.certified).collect()
    }
}

/// [`max_certified_range_end`] for every order up to `max_order`, bracketed by the exact analysis
/// `report` of the constant-delay system (`upper_bracket`).
pub fn time_varying_hierarchy(
    system: &LkfSystem,
    max_order: usize,
    tau_min: f64,
    rate: RateBound,
    report: &DelayMarginReport,
    settings: &TvdSettings,
) -> Result<TimeVaryingReport, TvdError> {
    if max_order > MAX_ORDER {
        return Err(TvdError::InvalidOrder(max_order));
    }
    let mut out = TimeVaryingReport { tau_min, rate, upper: None, upper_kind: None, orders: Vec::new(), note: None };
    match upper_bracket(report, tau_min, settings.h_cap) {
        Err(note) => out.note = Some(note),
        Ok((upper, kind)) => {
            out.upper = Some(upper);
            out.upper_kind = Some(kind);
            for order in 0..=max_order {
                let hint = out.orders.last().and_then(|m: &MaxRangeEnd| m.certified);
                out.orders.push(max_certified_range_end_from(system, order, tau_min, rate, upper, hint, settings)?);
            }
        }
    }
    Ok(out)
}
