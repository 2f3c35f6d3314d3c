//! The largest certified delay of one order by a verified bisection below the exact margin, and
//! the hierarchy of orders; every tested delay is kept.

use super::*;

/// Where the bisection's upper bracket came from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum UpperBracket {
    /// The exact delay margin.
    Exact(f64),
    /// The system is stable for every delay: [`LkfSettings::h_cap`].
    Cap(f64),
    /// Given by the caller.
    Given(f64),
}

/// Where a search's upper bracket came from, without its value (`upper_kind`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BracketKind {
    /// The exact delay margin.
    Exact,
    /// A cap: nothing destabilizes below it.
    Cap,
    /// Given by the caller.
    Given,
}

crate::report::named_kinds! {
    BracketKind { Exact => "exact", Cap => "cap", Given => "given" }
}

impl UpperBracket {
    /// Where it came from.
    pub fn kind(self) -> BracketKind {
        match self {
            UpperBracket::Exact(_) => BracketKind::Exact,
            UpperBracket::Cap(_) => BracketKind::Cap,
            UpperBracket::Given(_) => BracketKind::Given,
        }
    }

    /// The bracket's delay, whatever its source.
    pub fn value(self) -> f64 {
        match self {
            UpperBracket::Exact(h) | UpperBracket::Cap(h) | UpperBracket::Given(h) => h,
        }
    }
}

/// The maximum certified delay of one order.
#[derive(Clone, Debug)]
pub struct MaxDelay {
    /// The Bessel–Legendre order `N`.
    pub order: usize,
    /// The largest `h` that passed verification (`None` if none did).
    pub certified: Option<f64>,
    /// The smallest tested `h` above `certified` that failed (`None` if none failed).
    pub failed_above: Option<f64>,
    /// The bisection's upper bracket (`None` when the system is unstable at `h = 0`).
    pub upper: Option<UpperBracket>,
    /// The LMI margin `ε` used ([`LkfSettings::margin`]).
    pub margin: f64,
    /// The bisection's relative tolerance used ([`LkfSettings::rel_tol`]).
    pub rel_tol: f64,
    /// Every `(h, certified)` tested, in order.
    pub tested: Vec<(f64, bool)>,
    /// Wall-clock time of the whole search, in s.
    pub seconds: f64,
    /// Why nothing could be certified, when that is known before solving.
    pub note: Option<String>,
}

impl MaxDelay {
    /// `certified / exact` when the upper bracket is the exact margin.
    pub fn ratio_to_exact(&self) -> Option<f64> {
        match (self.certified, self.upper) {
            (Some(h), Some(UpperBracket::Exact(e))) => Some(h / e),
            _ => None,
        }
    }
}

/// A search whose every test failed stops once `h` is below this fraction of the upper bracket:
/// nothing that small is worth certifying (the LMI's margin, not the system, is then at fault).
pub(crate) const MIN_RELATIVE_DELAY: f64 = 1e-6;

/// One order's search for the largest certified `h`: every solve is recorded, the last `h` that
/// passed verification is the certified value, nothing untested is ever claimed.
pub(super) struct DelaySearch<'a> {
    system: &'a LkfSystem,
    settings: &'a LkfSettings,
    out: MaxDelay,
    started: Instant,
}

impl<'a> DelaySearch<'a> {
    fn new(system: &'a LkfSystem, order: usize, upper: UpperBracket, settings: &'a LkfSettings) -> Self {
        let out = MaxDelay {
            order,
            certified: None,
            failed_above: None,
            upper: Some(upper),
            margin: settings.margin,
            rel_tol: settings.rel_tol,
            tested: Vec::new(),
            seconds: 0.0,
            note: None,
        };
        DelaySearch { system, settings, out, started: Instant::now() }
    }

    /// Solves and verifies the order-`N` LMI at `h`.
    fn passes(&mut self, h: f64) -> Result<bool, LkfError> {
        let ok = check_bessel_legendre(self.system, self.out.order, h, self.settings)?.certified;
        self.out.tested.push((h, ok));
        if ok {
            self.out.certified = Some(h);
        }
        Ok(ok)
    }

    /// Bisects `(lo, hi]` (a pass at `lo` or `lo = 0`, a failure or the bracket at `hi`) until
    /// `hi − lo ≤ rel_tol · hi`, or [`MAX_BISECTIONS`] steps. Assumes the certified set is an
    /// interval below `hi` (module docs); only verified points are ever reported.
    fn bisect(&mut self, lo: f64, hi: f64) -> Result<(), LkfError> {
        let smallest = MIN_RELATIVE_DELAY * hi;
        let tol = self.settings.rel_tol;
        crate::search::bisect_between(lo, hi, |lo, hi| hi - lo <= tol * hi || (lo == 0.0 && hi < smallest), |h| self.passes(h))?;
        Ok(())
    }

    /// The result; `failed_above` is the smallest failure above the certified value.
    fn finish(mut self) -> MaxDelay {
        let certified = self.out.certified;
        self.out.failed_above =
            self.out.tested.iter().filter(|&&(h, ok)| !ok && certified.is_none_or(|c| h > c)).map(|t| t.0).reduce(f64::min);
        self.out.seconds = self.started.elapsed().as_secs_f64();
        self.out
    }
}

/// Bisection for the largest certified `h` of order `N` on `(0, upper]`.
///
/// `lo_hint`, if given, is tried first (e.g. the certified value of order `N − 1`, which the
/// hierarchy's nesting makes feasible at order `N` too); it is used as the lower bracket only if
/// it passes verification at this order, otherwise the bisection starts from 0. The exact
/// margin is an upper bracket and high orders come within the tolerance of it, so the top of the
/// bracket is tried next (one solve decides then); else midpoints are tested until
/// `hi − lo ≤ rel_tol · hi`.
pub(crate) fn max_certified_delay_in(
    system: &LkfSystem,
    order: usize,
    upper: UpperBracket,
    lo_hint: Option<f64>,
    settings: &LkfSettings,
) -> Result<MaxDelay, LkfError> {
    let hi0 = upper.value();
    if !(hi0.is_finite() && hi0 > 0.0) {
        return Err(LkfError::InvalidBracket { lo: 0.0, hi: hi0 });
    }
    let mut search = DelaySearch::new(system, order, upper, settings);
    let (mut lo, mut hi) = (0.0, hi0);
    if let Some(h) = lo_hint.filter(|&h| h > 0.0 && h < hi0) {
        if search.passes(h)? {
            lo = h;
        }
    }
    let top = hi * (1.0 - settings.rel_tol);
    if top > lo {
        if search.passes(top)? {
            lo = top;
        } else {
            hi = top;
        }
    }
    search.bisect(lo, hi)?;
    Ok(search.finish())
}

/// The largest certified `h` of order `N` **if it exceeds `floor`**: for searches that only need to
/// know whether a point beats an incumbent (`design`'s screened search). `floor > 0` is tested
/// first; if it fails, the result has `certified: None`, `failed_above: Some(floor)` (nothing
/// above `floor` is claimed, and nothing below it was looked for). Otherwise (or with
/// `floor = 0`) the bracket `(floor, hi]` is narrowed from the top: `hi (1 − g)` for
/// `g = rel_tol, 10 rel_tol, 100 rel_tol, …` while above `floor` (order 2 usually passes within
/// 1% of the exact margin, so this takes a few solves instead of a bisection from 0), then
/// bisection until `hi − lo ≤ rel_tol · hi`. As in [`max_certified_delay_in`], the reported value
/// is the last `h` that passed verification, and every tested `h` is kept.
pub(crate) fn max_certified_delay_above(
    system: &LkfSystem,
    order: usize,
    upper: UpperBracket,
    floor: f64,
    settings: &LkfSettings,
) -> Result<MaxDelay, LkfError> {
    let hi0 = upper.value();
    if !(hi0.is_finite() && hi0 > 0.0 && floor.is_finite() && floor >= 0.0) {
        return Err(LkfError::InvalidBracket { lo: floor, hi: hi0 });
    }
    let mut search = DelaySearch::new(system, order, upper, settings);
    if floor >= hi0 {
        let mut out = search.finish();
        out.note = Some(format!("the floor {floor} is at or above the upper bracket {hi0}: nothing above it can be certified"));
        out.failed_above = Some(floor);
        return Ok(out);
    }
    if floor > 0.0 && !search.passes(floor)? {
        return Ok(search.finish());
    }
    // Narrow from the top: the first pass is the lower bracket, the failures above it the upper.
    let (mut lo, mut hi) = (floor, hi0);
    let mut gap = settings.rel_tol;
    while gap < 1.0 {
        let h = hi0 * (1.0 - gap);
        if h <= lo {
            break;
        }
        if search.passes(h)? {
            lo = h;
            break;
        }
        hi = h;
        gap *= 10.0;
    }
    search.bisect(lo, hi)?;
    Ok(search.finish())
}

/// The upper bracket from an exact margin: the margin, the cap when stable for every delay,
/// `Err(note)` when unstable at `h = 0`.
pub(crate) fn bracket_from_margin(margin: &DelayMargin, settings: &LkfSettings) -> Result<UpperBracket, String> {
    match *margin {
        DelayMargin::Finite { tau, .. } => Ok(UpperBracket::Exact(tau)),
        DelayMargin::StableForAllDelays => Ok(UpperBracket::Cap(settings.h_cap)),
        DelayMargin::UnstableAtZero => Err("not certified from h = 0: the system is not asymptotically stable at h = 0 (A + Ad is not \
             Hurwitz), so no interval of delays (0, h] is stable; a stability window away from 0 can still be certified at fixed \
             delays (delay-system: bessel_legendre_windows)"
            .to_string()),
    }
}

/// The maximum certified delay of every order `0..=max_order`, each bisection bracketed by
/// `margin` (the exact delay margin of the system) and seeded with the previous order's value.
pub(crate) fn hierarchy_with_margin(
    system: &LkfSystem,
    max_order: usize,
    margin: &DelayMargin,
    settings: &LkfSettings,
) -> Result<Vec<MaxDelay>, LkfError> {
    let upper = match bracket_from_margin(margin, settings) {
        Ok(u) => u,
        Err(note) => return Ok((0..=max_order).map(|order| not_certifiable(order, &note, settings)).collect()),
    };
    let mut out: Vec<MaxDelay> = Vec::with_capacity(max_order + 1);
    for order in 0..=max_order {
        let hint = out.last().and_then(|m| m.certified);
        out.push(max_certified_delay_in(system, order, upper, hint, settings)?);
    }
    Ok(out)
}

pub(crate) fn not_certifiable(order: usize, note: &str, settings: &LkfSettings) -> MaxDelay {
    MaxDelay {
        order,
        certified: None,
        failed_above: None,
        upper: None,
        margin: settings.margin,
        rel_tol: settings.rel_tol,
        tested: Vec::new(),
        seconds: 0.0,
        note: Some(note.to_string()),
    }
}
