//! Bessel–Legendre certificates in every stability window of `ẋ = A x + A_d x(t − h)`, not only
//! in the first one from `h = 0`.
//!
//! The LMI of [`crate::lkf`] at a fixed delay `h` ([`check_bessel_legendre`]) is a
//! Lyapunov–Krasovskii certificate for that `h` alone: nothing in it assumes stability at
//! `h = 0`. A system can be unstable at `h = 0` and stable on an interval of delays away from 0
//! (the delay *stabilizes* it; e.g. `examples/systems/gu-kharitonov-chen.json`, stable exactly for
//! `h ∈ (0.10017, 1.71785)`), or stable again after an unstable interval. The exact analysis
//! ([`crate::delay::exact_delay_margin`]) finds these windows; this module finds, per order,
//! the sub-interval of each window the functional certifies.
//!
//! # Search in one window `(lo, hi)`, `lo > 0`
//! 1. *Seed*: the previous order's certified `[a, b]` in the same window, when both ends pass at
//!    this order too (the hierarchy is nested, so they should); otherwise a coarse scan of
//!    [`WINDOW_SCAN_POINTS`] points spaced geometrically inside the window (geometric so that an
//!    unbounded window capped at `h_cap` is sampled near its start too). The scan's longest run of
//!    consecutive passes is kept (the LMI is most clearly feasible there); the failures next to it
//!    bracket its ends. A certified stretch narrower than the scan spacing can be missed: then the
//!    window is reported with nothing certified, and a note says so.
//! 2. *Outward bisection* from the run's ends to the window's ends (or to the failed scan points
//!    next to the run): a probe at relative distance `rel_tol` from an untested window end first
//!    (high orders come that close), then midpoints until `|pass − fail| ≤ rel_tol · max`, or
//!    [`crate::lkf::MAX_BISECTIONS`] steps.
//!
//! As in [`crate::lkf::BesselLegendre::max_delay_in`], the reported ends are always points that passed
//! verification, never an untested bracket end; that every `h` between them is certified too is
//! the bisection's assumption (the certified set of an LKF criterion need not be an interval), and
//! every tested `h` is kept in the result.
//!
//! # The first window of a system stable at `h = 0`
//! It is not searched again: the certified interval is `[0, h_N]` from the existing
//! [`crate::lkf::BesselLegendre::hierarchy_with_margin`], where `0` stands for "every `h` in `(0, h_N]`" by that
//! bisection's assumption (`h = 0` itself is not an LMI of this functional).

use std::time::Instant;

use crate::delay::DelayMarginReport;
use crate::lkf::{check_bessel_legendre, LkfError, LkfSettings, LkfSystem, MaxDelay};

/// Points of the coarse scan of a window with no seed from the previous order.
pub(super) const WINDOW_SCAN_POINTS: usize = 7;

/// A stability window as the searches see it: `(lo, hi)` open at crossing delays; `capped` when
/// `hi` is not a crossing but [`LkfSettings::h_cap`] (an unbounded last window) or the horizon up to
/// which the windows are established.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct WindowBracket {
    /// The window's lower end \[s\].
    pub lo: f64,
    /// The window's upper end \[s\].
    pub hi: f64,
    /// `hi` is a cap, not a crossing delay.
    pub capped: bool,
}

/// The windows of the exact analysis, each bounded: an unbounded last window ends at `h_cap` (or at
/// the windows' horizon when they are established only up to it); windows starting at or beyond
/// that cap are left out. No window is claimed when the system is marginal at `h = 0`.
pub fn window_brackets(report: &DelayMarginReport, settings: &LkfSettings) -> Vec<WindowBracket> {
    let cap = report.windows_horizon.map_or(settings.h_cap, |h| h.min(settings.h_cap));
    report
        .stability_windows
        .iter()
        .filter(|w| w.start < cap)
        .map(|w| match w.end {
            Some(end) if end <= cap => WindowBracket { lo: w.start, hi: end, capped: false },
            _ => WindowBracket { lo: w.start, hi: cap, capped: true },
        })
        .collect()
}

/// Whether windows other than "the first one from 0" exist or matter: the system is not stable at
/// `h = 0`, or it has more than one stability window.
pub(crate) fn has_windows_beyond_first(report: &DelayMarginReport) -> bool {
    !report.stable_at_zero || report.stability_windows.len() > 1
}

/// What one order certifies in one window.
#[derive(Clone, Debug)]
pub struct WindowCertificate {
    /// The Bessel–Legendre order `N`.
    pub order: usize,
    /// The stability window searched, as a bounded bracket.
    pub window: WindowBracket,
    /// `[a, b]`, both ends verified (module docs); `a = 0` in the first window of a system stable
    /// at `h = 0` means every `h ∈ (0, b]`. `None` when no tested point passed.
    pub certified: Option<(f64, f64)>,
    /// The largest tested `h` below `a` that failed.
    pub failed_below: Option<f64>,
    /// The smallest tested `h` above `b` that failed.
    pub failed_above: Option<f64>,
    /// Every `(h, certified)` tested, in order.
    pub tested: Vec<(f64, bool)>,
    /// Wall-clock time of this window's search, in s.
    pub seconds: f64,
    /// Why nothing was certified (no scan point passed), or that the scan certified several
    /// separate stretches and only the longest was extended.
    pub note: Option<String>,
}

impl WindowCertificate {
    /// The first window of a system stable at `h = 0`, from its bisection from 0.
    fn from_zero(window: WindowBracket, m: &MaxDelay) -> Self {
        WindowCertificate {
            order: m.order,
            window,
            certified: m.certified.map(|h| (0.0, h)),
            failed_below: None,
            failed_above: m.failed_above,
            tested: m.tested.clone(),
            seconds: m.seconds,
            note: m.note.clone(),
        }
    }
}

/// The searches of one order in one window: every solve is recorded.
struct WindowSearch<'a> {
    system: &'a LkfSystem,
    order: usize,
    settings: &'a LkfSettings,
    tested: Vec<(f64, bool)>,
}

impl WindowSearch<'_> {
    /// Solves and verifies the order-`N` LMI at `h`.
    fn passes(&mut self, h: f64) -> Result<bool, LkfError> {
        let ok = check_bessel_legendre(self.system, self.order, h, self.settings)?.certified;
        self.tested.push((h, ok));
        Ok(ok)
    }

    /// Moves a verified `pass` towards `fail` (a failed point, or the window's end when
    /// `fail_untested`): the probe next to an untested end first, then bisection until
    /// `|pass − fail| ≤ rel_tol · max(pass, fail)`. Returns the last point that passed.
    fn extend(&mut self, pass: f64, mut fail: f64, fail_untested: bool) -> Result<f64, LkfError> {
        let tol = self.settings.rel_tol;
        if fail_untested {
            let probe = fail + (pass - fail).signum() * tol * fail;
            if (probe - fail) * (pass - probe) > 0.0 {
                if self.passes(probe)? {
                    return Ok(probe);
                }
                fail = probe;
            }
        }
        crate::search::bisect_between(pass, fail, |pass, fail| (pass - fail).abs() <= tol * pass.max(fail), |h| self.passes(h))
            .map(|b| b.pass)
    }

    /// The previous order's interval, if both its ends pass at this order.
    fn seeded(&mut self, seed: (f64, f64)) -> Result<Option<Run>, LkfError> {
        let (a, b) = seed;
        if !self.passes(a)? || (b != a && !self.passes(b)?) {
            return Ok(None);
        }
        Ok(Some(Run { first: a, last: b, below: None, above: None, runs: 1 }))
    }

    /// The coarse scan's longest run of consecutive passes, with the failed scan points next to it.
    fn scanned(&mut self, window: WindowBracket) -> Result<Option<Run>, LkfError> {
        let points = scan_points(window);
        let mut passed = Vec::with_capacity(points.len());
        for &h in &points {
            passed.push(self.passes(h)?);
        }
        Ok(longest_run(&points, &passed))
    }
}

/// A stretch of consecutive passes: its ends, the failed neighbours (`None`: the window's end), and
/// how many separate stretches the scan found.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Run {
    first: f64,
    last: f64,
    below: Option<f64>,
    above: Option<f64>,
    runs: usize,
}

/// `WINDOW_SCAN_POINTS` points strictly inside `(lo, hi)`, geometrically spaced.
fn scan_points(window: WindowBracket) -> Vec<f64> {
    let ratio = window.hi / window.lo;
    let k = WINDOW_SCAN_POINTS + 1;
    (1..k).map(|i| window.lo * ratio.powf(i as f64 / k as f64)).filter(|&h| h > window.lo && h < window.hi).collect()
}

/// The longest run of `true` in `passed` (the first of equal length).
fn longest_run(points: &[f64], passed: &[bool]) -> Option<Run> {
    let mut best: Option<(usize, usize)> = None;
    let mut runs = 0;
    let mut i = 0;
    while i < passed.len() {
        if !passed[i] {
            i += 1;
            continue;
        }
        let start = i;
        while i < passed.len() && passed[i] {
            i += 1;
        }
        runs += 1;
        if best.is_none_or(|(s, e)| i - start > e - s) {
            best = Some((start, i));
        }
    }
    best.map(|(s, e)| Run {
        first: points[s],
        last: points[e - 1],
        below: s.checked_sub(1).map(|j| points[j]),
        above: points.get(e).copied(),
        runs,
    })
}

/// The order-`N` certified sub-interval of one window with `lo > 0` (module docs), seeded with the
/// previous order's interval there when given.
pub(super) fn certify_window(
    system: &LkfSystem,
    order: usize,
    window: WindowBracket,
    seed: Option<(f64, f64)>,
    settings: &LkfSettings,
) -> Result<WindowCertificate, LkfError> {
    settings.validate()?;
    if !(window.lo > 0.0 && window.lo < window.hi && window.hi.is_finite()) {
        return Err(LkfError::InvalidBracket { lo: window.lo, hi: window.hi });
    }
    let started = Instant::now();
    let mut search = WindowSearch { system, order, settings, tested: Vec::new() };
    let seeded = match seed.filter(|&(a, b)| window.lo < a && a <= b && b < window.hi) {
        Some(s) => search.seeded(s)?,
        None => None,
    };
    let run = match seeded {
        Some(r) => Some(r),
        None => search.scanned(window)?,
    };
    let mut note = None;
    let certified = match run {
        None => {
            note = Some(format!(
                "none of the {} scan points passed{}; a certified stretch narrower than the scan spacing would be missed",
                WINDOW_SCAN_POINTS,
                if seed.is_some() { " (nor the previous order's ends)" } else { "" }
            ));
            None
        }
        Some(r) => {
            if r.runs > 1 {
                note = Some(format!(
                    "the scan certified {} separate stretches of this window; the longest one was extended (the certified set of an \
                     LKF criterion need not be an interval)",
                    r.runs
                ));
            }
            let a = search.extend(r.first, r.below.unwrap_or(window.lo), r.below.is_none())?;
            let b = search.extend(r.last, r.above.unwrap_or(window.hi), r.above.is_none())?;
            Some((a, b))
        }
    };
    let failures = || search.tested.iter().filter(|t| !t.1).map(|t| t.0);
    let (failed_below, failed_above) = match certified {
        Some((a, b)) => (failures().filter(|&h| h < a).reduce(f64::max), failures().filter(|&h| h > b).reduce(f64::min)),
        None => (None, None),
    };
    Ok(WindowCertificate {
        order,
        window,
        certified,
        failed_below,
        failed_above,
        tested: search.tested,
        seconds: started.elapsed().as_secs_f64(),
        note,
    })
}

/// Every order `0..=max_order` in every window of `report` ([`window_brackets`]): indexed
/// `[order][window]`. `from_zero` holds the bisections from 0 of a system stable at `h = 0`
/// ([`crate::lkf::BesselLegendre::hierarchy_with_margin`], one per order), which stand for its first window;
/// the other windows are searched here, each order seeded with the previous one's interval.
pub fn window_hierarchy(
    system: &LkfSystem,
    max_order: usize,
    report: &DelayMarginReport,
    from_zero: &[MaxDelay],
    settings: &LkfSettings,
) -> Result<Vec<Vec<WindowCertificate>>, LkfError> {
    settings.validate()?;
    let windows = window_brackets(report, settings);
    let mut out: Vec<Vec<WindowCertificate>> = Vec::with_capacity(max_order + 1);
    for order in 0..=max_order {
        let mut row = Vec::with_capacity(windows.len());
        for (i, &w) in windows.iter().enumerate() {
            let cert = match from_zero.get(order).filter(|_| w.lo == 0.0) {
                Some(m) => WindowCertificate::from_zero(w, m),
                None => {
                    let seed = out.last().and_then(|prev| prev[i].certified);
                    certify_window(system, order, w, seed, settings)?
                }
            };
            row.push(cert);
        }
        out.push(row);
    }
    Ok(out)
}

/// One order in one window in the `--json` form: `window` (`[lo, hi]`), `capped`, `certified`
/// (`[a, b]` or null), `failed_below`, `failed_above`, `solves`, `seconds`, `note`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct WindowReport {
    /// The Bessel–Legendre order `N`.
    pub order: usize,
    /// The window's bracket `[lo, hi]`.
    pub window: [f64; 2],
    /// `hi` is the cap (unbounded window) or the windows' horizon, not a crossing delay.
    pub capped: bool,
    /// [`WindowCertificate::certified`], as `[a, b]`.
    pub certified: Option<[f64; 2]>,
    /// [`WindowCertificate::failed_below`].
    pub failed_below: Option<f64>,
    /// [`WindowCertificate::failed_above`].
    pub failed_above: Option<f64>,
    /// How many delays were tested (the length of [`WindowCertificate::tested`]).
    pub solves: usize,
    /// [`WindowCertificate::seconds`].
    pub seconds: f64,
    /// [`WindowCertificate::note`].
    pub note: Option<String>,
}

impl From<&WindowCertificate> for WindowReport {
    fn from(c: &WindowCertificate) -> Self {
        WindowReport {
            order: c.order,
            window: [c.window.lo, c.window.hi],
            capped: c.window.capped,
            certified: c.certified.map(|(a, b)| [a, b]),
            failed_below: c.failed_below,
            failed_above: c.failed_above,
            solves: c.tested.len(),
            seconds: c.seconds,
            note: c.note.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scan_points_lie_strictly_inside_and_increase() {
        let w = WindowBracket { lo: 0.1, hi: 1000.0, capped: true };
        let p = scan_points(w);
        assert_eq!(p.len(), WINDOW_SCAN_POINTS);
        assert!(p.windows(2).all(|x| x[0] < x[1]) && p[0] > 0.1 && p[p.len() - 1] < 1000.0, "{p:?}");
    }

    #[test]
    fn longest_run_picks_the_longest_stretch_and_its_failed_neighbours() {
        let p = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let r = longest_run(&p, &[true, false, true, true, true, false]).unwrap();
        assert_eq!(r, Run { first: 3.0, last: 5.0, below: Some(2.0), above: Some(6.0), runs: 2 });
        let r = longest_run(&p, &[true, true, false, false, false, false]).unwrap();
        assert_eq!((r.below, r.above, r.runs), (None, Some(3.0), 1));
        assert_eq!(longest_run(&p, &[false; 6]), None);
    }
}
