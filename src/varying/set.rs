//! The largest delay certified for a set of systems (one functional for all, arbitrary switching
//! among them, [`crate::varying::tvd_problem_common`]) by constraint generation over the derivative
//! conditions `(system, vertex)`: a solve keeps only some of them.
//!
//! * Fewer conditions relax the problem: when a subset is not certified, neither is the whole
//!   set (a failed test claims nothing; it only bounds the search).
//! * A point the subset certifies is checked by the `lmi` crate against every condition of every
//!   system ([`lmi::Problem::check_point`] on the full problem, which has the same unknowns). The
//!   test passes only if all of them hold with the margin `ε`; otherwise the most violated
//!   condition joins the active set and the subset is solved again. The active set is kept
//!   across the tests of a search and across orders (at a new order, every vertex of each system
//!   in it), so most tests take one solve.
//! * Near the boundary a few conditions carry the whole infeasibility certificate (the dual
//!   matrices of an infeasible solve vanish on the others): its support. Once known, the search
//!   bisects on the support alone — a cheap relaxation whose infeasibility is a failed test — and
//!   when the bracket is closed it checks the largest `τ2` where the support was feasible with
//!   every condition (the active set). If that fails too, the support's boundary is above the
//!   set's: the condition its point violated most there joins the support (constraint
//!   generation on the support itself) and the bisection goes on below, on the larger support.
//!
//! * With [`TvdSettings::parallel_probes`], the bisection on the support tests two `τ2` at once
//!   (at the thirds of the bracket, each solve on its own thread; above the previous order's
//!   value `k`, `1.015 k` beside `1.03 k`): a round narrows the bracket to a third instead of a
//!   half, in about the wall time of one solve.
//!
//! A test passes exactly when a point certified against every condition was found, as with the
//! plain solve of every condition; only the number and the size of the solves differ. Tests on
//! the support whose point did not pass every condition decide nothing and are not listed.

use std::collections::BTreeSet;
use std::time::Instant;

use lmi::Solution;

use crate::lkf::{LkfError, LkfSystem};
use crate::varying::{tvd_problem_common, tvd_problem_subset, DelayRange, MaxRangeEnd, RateBound, TvdError, TvdSettings};

/// Conditions added per round when a subset's point violates some: the most violated ones.
pub(super) const ADDED_PER_ROUND: usize = 1;

/// A condition is in the support of an infeasibility certificate when the trace of its dual
/// matrix is at least this fraction of the largest one's.
pub(super) const SUPPORT_FRACTION: f64 = 1e-3;

/// Relative steps above a known value (the previous order's) at which [`max_set_range_end`]
/// looks for the first failure before bisecting.
pub(super) const SET_EXPANSION: [f64; 3] = [0.03, 0.1, 0.3];

type Condition = (usize, usize);

/// The derivative conditions `(system, vertex)` a search on a set keeps in its solves, and the
/// support of the last infeasibility certificate.
#[derive(Clone, Debug, Default)]
pub struct ActiveSet {
    kept: BTreeSet<Condition>,
    support: BTreeSet<Condition>,
    /// The condition the support's last undecided point violated most.
    relaxed_violation: Option<Condition>,
    order: Option<usize>,
    /// Solves so far.
    pub solves: usize,
}

impl ActiveSet {
    /// An empty set: no condition kept, no support, no solves.
    pub fn new() -> ActiveSet {
        ActiveSet::default()
    }

    /// Conditions kept.
    pub fn len(&self) -> usize {
        self.kept.len()
    }

    /// Whether no condition is kept.
    pub fn is_empty(&self) -> bool {
        self.kept.is_empty()
    }

    /// Whether the derivative condition of vertex `vertex` of system `system` is kept.
    pub fn contains(&self, system: usize, vertex: usize) -> bool {
        self.kept.contains(&(system, vertex))
    }

    /// Takes in another search's set (of the same systems, e.g. another evaluation of a design
    /// run beside this one): the conditions either kept, its support and order, the larger count of solves.
    pub fn absorb(&mut self, other: ActiveSet) {
        self.kept.extend(other.kept);
        (self.support, self.relaxed_violation, self.order) = (other.support, other.relaxed_violation, other.order);
        self.solves = self.solves.max(other.solves);
    }

    /// The support of the last infeasibility certificate.
    pub fn support(&self) -> Vec<(usize, usize)> {
        self.support.iter().copied().collect()
    }

    /// Prepares for a test of `range` at `order`. At a new order the conditions differ, the
    /// binding systems rarely do: every vertex of each kept system is kept, and the support
    /// becomes the vertices at `τ2` of its systems.
    fn enter(&mut self, order: usize, range: &DelayRange) {
        if self.order == Some(order) {
            return;
        }
        let vertices = range.vertices();
        let kept: BTreeSet<usize> = self.kept.iter().map(|c| c.0).collect();
        self.kept.extend(kept.into_iter().flat_map(|s| (0..vertices.len()).map(move |v| (s, v))));
        let support: BTreeSet<usize> = self.support.iter().map(|c| c.0).collect();
        let at_top: Vec<usize> = (0..vertices.len()).filter(|&v| vertices[v].0 == range.tau_max).collect();
        self.support = support.into_iter().flat_map(|s| at_top.iter().map(move |&v| (s, v))).collect();
        self.order = Some(order);
    }

    /// Whether bisecting on the support alone is worthwhile: at most half the active set (a
    /// support nearly as large saves little, and a loose one costs a test with every condition
    /// at the end).
    fn support_helps(&self) -> bool {
        !self.support.is_empty() && 2 * self.support.len() <= self.kept.len()
    }
}

/// What a test found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SetOutcome {
    /// A point certified against every condition of every system.
    Certified,
    /// Not certified (a subset, hence the set, is infeasible, or the solver did not certify).
    NotCertified,
    /// The support alone was feasible, but its point violates other conditions: undecided.
    RelaxedOnly,
}

/// The solver's settings and the systems of one test.
struct Tester<'a> {
    systems: &'a [LkfSystem],
    order: usize,
    range: DelayRange,
    settings: &'a TvdSettings,
    full: lmi::Problem,
}

impl<'a> Tester<'a> {
    /// The tester of `range`, with `active` prepared for it ([`ActiveSet::enter`]).
    fn entered(
        systems: &'a [LkfSystem],
        order: usize,
        range: &DelayRange,
        active: &mut ActiveSet,
        settings: &'a TvdSettings,
    ) -> Result<Tester<'a>, TvdError> {
        active.enter(order, range);
        let full = tvd_problem_common(systems, order, range, settings.margin)?;
        Ok(Tester { systems, order, range: *range, settings, full })
    }

    /// Solves the conditions `conditions` (and the shared ones); an infeasible solve's
    /// certificate becomes the support.
    fn solve(&self, conditions: &BTreeSet<Condition>, active: &mut ActiveSet) -> Result<Solution, TvdError> {
        let keep = |s: usize, v: usize| conditions.contains(&(s, v));
        let subset = tvd_problem_subset(self.systems, self.order, &self.range, self.settings.margin, &keep)?;
        let solution = subset.solve(&self.settings.solver).map_err(LkfError::from)?;
        active.solves += 1;
        if let Some(certificate) = &solution.infeasibility {
            // The subset's derivative conditions come first, in the set's order.
            let traces: Vec<f64> = certificate.lmi_duals.iter().take(conditions.len()).map(|d| d.trace()).collect();
            let largest = traces.iter().copied().fold(0.0, f64::max);
            if largest > 0.0 && traces.len() == conditions.len() {
                active.support =
                    conditions.iter().zip(&traces).filter(|&(_, &t)| t >= SUPPORT_FRACTION * largest).map(|(&c, _)| c).collect();
            }
        }
        Ok(solution)
    }

    /// Solves the subset `conditions`; `None` when it is not certified (so neither is the set),
    /// else the independent check of its point against every condition.
    fn solve_checked(&self, conditions: &BTreeSet<Condition>, active: &mut ActiveSet) -> Result<Option<Solution>, TvdError> {
        let solution = self.solve(conditions, active)?;
        if !solution.certified() {
            return Ok(None);
        }
        Ok(Some(self.full.check_point(solution.point().to_vec(), &solution, &self.settings.solver.verify)?))
    }

    /// The test on the active set, growing it until its point passes every condition or it is
    /// not certified.
    fn with_active_set(&self, active: &mut ActiveSet) -> Result<SetOutcome, TvdError> {
        loop {
            let kept = active.kept.clone();
            let Some(check) = self.solve_checked(&kept, active)? else { return Ok(SetOutcome::NotCertified) };
            if check.certified() {
                return Ok(SetOutcome::Certified);
            }
            let violated = self.violations(&check, &kept);
            if violated.is_empty() {
                return Ok(SetOutcome::NotCertified);
            }
            active.kept.extend(violated.into_iter().take(ADDED_PER_ROUND));
        }
    }

    /// The derivative conditions outside `kept` that the checked point violates, most violated
    /// first. The full problem's derivative conditions come first, system by system, vertex by
    /// vertex; the shared ones are every subset's own.
    fn violations(&self, check: &Solution, kept: &BTreeSet<Condition>) -> Vec<Condition> {
        let vertices = self.range.vertices().len();
        let mut violated: Vec<(f64, Condition)> = (0..self.systems.len() * vertices)
            .map(|k| (k, (k / vertices, k % vertices)))
            .filter(|&(k, c)| !check.lmis[k].passed && !kept.contains(&c))
            .map(|(k, c)| (check.lmis[k].achieved_margin, c))
            .collect();
        violated.sort_by(|a, b| a.0.total_cmp(&b.0));
        violated.into_iter().map(|v| v.1).collect()
    }

    /// The test on the support alone.
    fn with_support(&self, active: &mut ActiveSet) -> Result<SetOutcome, TvdError> {
        let support = active.support.clone();
        let Some(check) = self.solve_checked(&support, active)? else { return Ok(SetOutcome::NotCertified) };
        if check.certified() {
            return Ok(SetOutcome::Certified);
        }
        active.relaxed_violation = self.violations(&check, &support).first().copied();
        Ok(SetOutcome::RelaxedOnly)
    }
}

/// Tests `range` for all of `systems` with the active set (module docs): certified or not,
/// never [`SetOutcome::RelaxedOnly`].
pub fn check_set(
    systems: &[LkfSystem],
    order: usize,
    range: &DelayRange,
    active: &mut ActiveSet,
    settings: &TvdSettings,
) -> Result<SetOutcome, TvdError> {
    Tester::entered(systems, order, range, active, settings)?.with_active_set(active)
}

/// Tests `range` on the support of the last infeasibility certificate alone when there is one
/// (smaller than the active set), otherwise as [`check_set`].
pub(super) fn check_support(
    systems: &[LkfSystem],
    order: usize,
    range: &DelayRange,
    active: &mut ActiveSet,
    settings: &TvdSettings,
) -> Result<SetOutcome, TvdError> {
    let tester = Tester::entered(systems, order, range, active, settings)?;
    if active.support_helps() {
        tester.with_support(active)
    } else {
        tester.with_active_set(active)
    }
}

/// The largest `τ2 ∈ (tau_min, upper]` certified for all of `systems` (module docs). With
/// `known` (e.g. the previous order's value, which this order usually exceeds) `known` is taken
/// as the lower end — tested only if nothing above it passes — and the first failure is looked
/// for at `known·(1 + d)`, `d` in `SET_EXPANSION` (with two probes a round, `1.015 known`
/// beside the first); the bracket is then cut in halves (or thirds, two probes a round) until
/// `hi − lo ≤ rel_tol · hi`. The certified value is the largest tested `τ2` that passed; the
/// search assumes the certified `τ2` form an interval.
#[allow(clippy::too_many_arguments)]
pub fn max_set_range_end(
    systems: &[LkfSystem],
    order: usize,
    tau_min: f64,
    rate: RateBound,
    upper: f64,
    known: Option<f64>,
    active: &mut ActiveSet,
    settings: &TvdSettings,
) -> Result<MaxRangeEnd, TvdError> {
    let mut run = Run::new(systems, order, tau_min, rate, upper, active, settings)?;
    let known = known.filter(|&k| k > tau_min && k < upper);
    search(&mut run, known, active)?;
    if let Some(k) = known.filter(|_| !run.tested.iter().any(|t| t.1)) {
        // Nothing above `known` passed: it was only assumed. Tested now; when it fails, the
        // bisection below it (everything above it failed already).
        if run.test(k, false, active)? != SetOutcome::Certified {
            let done = run.stopping_rule();
            crate::search::bisect_between(tau_min, k, done, |t| Ok::<_, TvdError>(run.test(t, false, active)? == SetOutcome::Certified))?;
        }
    }
    Ok(run.finish())
}

/// [`max_set_range_end`] asked only whether something above `floor` (`> tau_min`) is certified,
/// for a search that must beat an incumbent: `None` when `[τ1, floor]` itself fails (one test
/// with the active set), otherwise the search above it with `floor` as its tested lower end.
#[allow(clippy::too_many_arguments)]
pub(crate) fn max_set_range_end_above(
    systems: &[LkfSystem],
    order: usize,
    tau_min: f64,
    rate: RateBound,
    upper: f64,
    floor: f64,
    active: &mut ActiveSet,
    settings: &TvdSettings,
) -> Result<Option<MaxRangeEnd>, TvdError> {
    if !(floor > tau_min && floor < upper) {
        return Ok(None);
    }
    let mut run = Run::new(systems, order, tau_min, rate, upper, active, settings)?;
    if run.test(floor, false, active)? != SetOutcome::Certified {
        return Ok(None);
    }
    search(&mut run, Some(floor), active)?;
    Ok(Some(run.finish()))
}

/// The search above `known` (or from `tau_min`): expansion, then bisection on the support or
/// the active set, and the closing tests of undecided points.
fn search(run: &mut Run, known: Option<f64>, active: &mut ActiveSet) -> Result<(), TvdError> {
    let (upper, rel_tol) = (run.upper, run.settings.rel_tol);
    // `lo`: the largest pass (or `known`); `hi`: the smallest failure (or `upper`); `relaxed`:
    // the largest τ2 where the support alone was feasible (undecided); `on_support`: tests may
    // use the support alone (off once the support is no longer smaller than the active set).
    let mut b = Bracket::new(run.tau_min, upper);
    let mut on_support = true;
    if let Some(k) = known {
        b.lo = k;
        let (t1, t2) = (k * (1.0 + 0.5 * SET_EXPANSION[0]), k * (1.0 + SET_EXPANSION[0]));
        if run.pair_helps(on_support, active) && t2 < upper * (1.0 - rel_tol) {
            // The first step's midpoint is tested beside it (the next order usually gains less).
            b.record_pair(t1, t2, run.test_pair(t1, t2, active)?);
        }
        for d in SET_EXPANSION {
            let t = k * (1.0 + d);
            if t <= b.lo.max(b.relaxed) {
                continue;
            }
            if t >= b.hi.min(upper * (1.0 - rel_tol)) {
                break;
            }
            if b.record(t, run.test(t, on_support, active)?) == SetOutcome::NotCertified {
                break;
            }
        }
    }
    for _ in 0..crate::lkf::MAX_BISECTIONS {
        let base = b.lo.max(b.relaxed);
        if run.done(base, b.hi) {
            if b.relaxed <= b.lo {
                break;
            }
            // The support was feasible at `relaxed`: the test with every condition decides.
            let t = b.relaxed;
            b.relaxed = f64::NEG_INFINITY;
            let violation = active.relaxed_violation;
            if b.record(t, run.test(t, false, active)?) == SetOutcome::NotCertified {
                // The support's boundary is above the set's: the condition its point violated
                // most joins it, and the bisection below goes on with the larger support (with
                // every condition once it is no longer smaller than the active set).
                active.support.extend(violation);
                active.kept.extend(violation);
                on_support = active.support_helps();
            }
            continue;
        }
        if run.pair_helps(on_support, active) {
            let (t1, t2) = (base + (b.hi - base) / 3.0, base + 2.0 * (b.hi - base) / 3.0);
            b.record_pair(t1, t2, run.test_pair(t1, t2, active)?);
        } else {
            let t = 0.5 * (base + b.hi);
            b.record(t, run.test(t, on_support, active)?);
        }
    }
    Ok(())
}

/// One search's systems and tests.
struct Run<'a> {
    systems: &'a [LkfSystem],
    order: usize,
    tau_min: f64,
    rate: RateBound,
    upper: f64,
    settings: &'a TvdSettings,
    tested: Vec<(f64, bool)>,
    started: Instant,
}

impl<'a> Run<'a> {
    fn new(
        systems: &'a [LkfSystem],
        order: usize,
        tau_min: f64,
        rate: RateBound,
        upper: f64,
        active: &mut ActiveSet,
        settings: &'a TvdSettings,
    ) -> Result<Run<'a>, TvdError> {
        active.enter(order, &DelayRange::new(tau_min, upper, rate)?);
        Ok(Run { systems, order, tau_min, rate, upper, settings, tested: Vec::new(), started: Instant::now() })
    }

    /// The bracket `[p, f]` is closed.
    fn done(&self, p: f64, f: f64) -> bool {
        self.stopping_rule()(p, f)
    }

    /// When a bisection between a pass `p` and a failure `f` stops: within the relative
    /// tolerance, or the failure below 10⁻⁶ of the bracket above `tau_min`.
    fn stopping_rule(&self) -> impl Fn(f64, f64) -> bool + use<> {
        let smallest = self.tau_min + crate::lkf::MIN_RELATIVE_DELAY * (self.upper - self.tau_min);
        let rel_tol = self.settings.rel_tol;
        move |p, f| f - p <= rel_tol * f.abs() || f <= smallest
    }

    fn finish(self) -> MaxRangeEnd {
        MaxRangeEnd::from_tests(self.order, self.tau_min, self.rate, self.upper, self.settings, self.tested, self.started)
    }

    /// Whether the next round tests two `τ2` at once: asked for, on the support, the support
    /// smaller than the active set, and no SDP export (whose files are numbered in solve order).
    fn pair_helps(&self, on_support: bool, active: &ActiveSet) -> bool {
        let exporting = self.settings.solver.export.is_some() || lmi::sdpa::ExportScope::active();
        self.settings.parallel_probes && on_support && active.support_helps() && !exporting
    }

    /// Tests `t1 < t2` on the support on two threads (one after the other if no thread can be
    /// started), each with a copy of the active set, and merges them: the support of the lower
    /// fresh failure's certificate, the violation of the higher undecided point that is below
    /// every failure, the conditions either kept, the solves of both.
    fn test_pair(&mut self, t1: f64, t2: f64, active: &mut ActiveSet) -> Result<(SetOutcome, SetOutcome), TvdError> {
        let (mut a1, mut a2) = (active.clone(), active.clone());
        let (systems, order, settings) = (self.systems, self.order, self.settings);
        let (r1, r2) = (DelayRange::new(self.tau_min, t1, self.rate)?, DelayRange::new(self.tau_min, t2, self.rate)?);
        let (o1, o2) = std::thread::scope(|scope| {
            let spawned = std::thread::Builder::new().spawn_scoped(scope, || check_support(systems, order, &r2, &mut a2, settings));
            let first = check_support(systems, order, &r1, &mut a1, settings);
            let second = spawned.map(|handle| handle.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic)));
            (first, second)
        });
        let o2 = match o2 {
            Ok(outcome) => outcome,
            Err(_) => {
                // No thread: the second test runs here, after the first.
                a2 = active.clone();
                check_support(systems, order, &r2, &mut a2, settings)
            }
        };
        let (o1, o2) = (o1?, o2?);
        let solves = a1.solves + a2.solves - active.solves;
        let higher_undecided = o2 == SetOutcome::RelaxedOnly && o1 != SetOutcome::NotCertified;
        let relaxed_violation = if higher_undecided { a2.relaxed_violation } else { a1.relaxed_violation };
        let kept = a1.kept.union(&a2.kept).copied().collect();
        let fresh_first = o1 == SetOutcome::NotCertified && a1.support != active.support;
        let mut merged = if fresh_first || o2 != SetOutcome::NotCertified { a1 } else { a2 };
        (merged.relaxed_violation, merged.kept, merged.solves) = (relaxed_violation, kept, solves);
        *active = merged;
        for (t, o) in [(t1, o1), (t2, o2)] {
            if o != SetOutcome::RelaxedOnly {
                self.tested.push((t, o == SetOutcome::Certified));
            }
        }
        Ok((o1, o2))
    }

    /// Tests `[tau_min, tau_max]` on the support (when `on_support`) or with the active set;
    /// decided tests are listed.
    fn test(&mut self, tau_max: f64, on_support: bool, active: &mut ActiveSet) -> Result<SetOutcome, TvdError> {
        let range = DelayRange::new(self.tau_min, tau_max, self.rate)?;
        let outcome = if on_support {
            check_support(self.systems, self.order, &range, active, self.settings)?
        } else {
            check_set(self.systems, self.order, &range, active, self.settings)?
        };
        if outcome != SetOutcome::RelaxedOnly {
            self.tested.push((tau_max, outcome == SetOutcome::Certified));
        }
        Ok(outcome)
    }
}

/// The bisection's bracket, and the failures seen (to reopen it when a pass lands above one).
#[derive(Debug)]
struct Bracket {
    lo: f64,
    hi: f64,
    relaxed: f64,
    upper: f64,
    failures: Vec<f64>,
}

impl Bracket {
    fn new(lo: f64, upper: f64) -> Bracket {
        Bracket { lo, hi: upper, relaxed: f64::NEG_INFINITY, upper, failures: Vec::new() }
    }

    /// Records a test. The two tests of a pair may contradict the interval the search assumes (a
    /// failure below a pass): then the pass stands, and `hi` becomes the smallest failure above
    /// it (or the upper end), so the search goes on above the pass. An undecided `τ2` at or
    /// above a failure is ignored.
    fn record(&mut self, t: f64, outcome: SetOutcome) -> SetOutcome {
        match outcome {
            SetOutcome::Certified => {
                self.lo = self.lo.max(t);
                if self.lo >= self.hi {
                    self.hi = self.failures.iter().copied().filter(|&f| f > self.lo).fold(self.upper, f64::min);
                }
            }
            SetOutcome::NotCertified => {
                self.failures.push(t);
                if t > self.lo {
                    self.hi = self.hi.min(t);
                }
            }
            SetOutcome::RelaxedOnly if t < self.hi => self.relaxed = self.relaxed.max(t),
            SetOutcome::RelaxedOnly => {}
        }
        if self.relaxed >= self.hi || self.relaxed <= self.lo {
            self.relaxed = f64::NEG_INFINITY;
        }
        outcome
    }

    /// Records the two tests of a pair, lower first.
    fn record_pair(&mut self, t1: f64, t2: f64, (o1, o2): (SetOutcome, SetOutcome)) {
        self.record(t1, o1);
        self.record(t2, o2);
    }
}

#[cfg(test)]
mod tests {
    use super::{Bracket, SetOutcome};

    #[test]
    fn a_pair_that_crosses_reopens_the_bracket_above_its_pass() {
        let mut b = Bracket::new(0.0, 1.0);
        b.record_pair(0.3, 0.6, (SetOutcome::NotCertified, SetOutcome::Certified));
        assert_eq!((b.lo, b.hi), (0.6, 1.0));
        b.record_pair(0.7, 0.8, (SetOutcome::NotCertified, SetOutcome::NotCertified));
        assert_eq!((b.lo, b.hi), (0.6, 0.7));
        b.record(0.75, SetOutcome::Certified);
        assert_eq!((b.lo, b.hi), (0.75, 0.8), "the smallest failure above the pass");
    }

    #[test]
    fn an_undecided_point_above_a_failure_keeps_the_earlier_one() {
        let mut b = Bracket::new(0.0, 1.0);
        b.record(0.4, SetOutcome::RelaxedOnly);
        b.record_pair(0.5, 0.7, (SetOutcome::NotCertified, SetOutcome::RelaxedOnly));
        assert_eq!((b.relaxed, b.hi), (0.4, 0.5));
        b.record(0.45, SetOutcome::Certified);
        assert_eq!(b.relaxed, f64::NEG_INFINITY, "an undecided point below a pass is moot");
    }
}
