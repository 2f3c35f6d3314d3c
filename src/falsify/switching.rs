//! Falsification of switching certificates: a search for switching signals among a set of
//! delay systems `ẋ = A_i x + A_d,i x(t − τ)` (the members' loops, one constant delay `τ`) under
//! which the state grows. The common functional of `margin --graphs` covers every switching
//! signal, so at a certified delay the search must find nothing; above it, the smallest delay at
//! which it finds growth bounds the certificate's conservatism from the other side.
//!
//! Signals (every dwell at least `min_dwell`; the simulator reads the mode at the start of each
//! step, so a switch takes effect on the step grid and a dwell may come out up to one step
//! shorter, which the certificate, covering every signal, allows):
//! * each member alone (no switching: above a member's exact margin this one grows);
//! * random switching: dwell times drawn uniformly between `min_dwell` and twice a mean that is
//!   itself drawn log-uniformly (from `min_dwell` up to the larger of 20 `min_dwell` and 8 τ),
//!   each next member drawn among the others;
//! * periodic switching between two members with drawn dwell times (the classic destabilizing
//!   pattern of switched systems whose members are all stable).
//!
//! Random search over the families (seeded, [`crate::sim::rng`]; at least
//! [`FalsifySettings::samples`] signals), then a local refinement of the best three (dwell times
//! perturbed with shrinking relative steps, members flipped with that probability, while the
//! growth rate increases). The growth rate and the counterexample threshold are those of
//! [`crate::falsify::delay_range`] (the windowed fit of [`crate::sim::simulate_switched_dde`]). It simulates;
//! it never solves an SDP.

use serde::Serialize;

use crate::delay::DelaySystem;
use crate::falsify::{first_divergence, growth_of, refine_best, run_grid, FalsifySettings};
use crate::sim::rng::SplitMix64;
use crate::sim::{simulate_switched_dde, SimError};
use crate::varying::{DelayRange, RateBound};

/// Shortest dwell time of the searched signals when none is given \[s\]: the certificate allows
/// any, and 0.05 s is five default integration steps.
pub const DEFAULT_MIN_DWELL: f64 = 0.05;

/// Switches listed in a report (the schedule of a 60 s run may hold a thousand).
const LISTED_SWITCHES: usize = 20;

/// A switching signal: `(dwell, member)` intervals from `t = 0`, the last one held.
#[derive(Clone, Debug, PartialEq)]
struct Schedule {
    intervals: Vec<(f64, usize)>,
    /// The start of each interval (cumulative dwell times).
    starts: Vec<f64>,
}

impl Schedule {
    fn new(intervals: Vec<(f64, usize)>) -> Self {
        let mut t = 0.0;
        let starts = intervals
            .iter()
            .map(|&(d, _)| {
                let s = t;
                t += d;
                s
            })
            .collect();
        Schedule { intervals, starts }
    }

    fn member_at(&self, t: f64) -> usize {
        let k = self.starts.partition_point(|&s| s <= t).max(1) - 1;
        self.intervals[k].1
    }

    fn summary(&self) -> ScheduleSummary {
        let mut members: Vec<usize> = self.intervals.iter().map(|i| i.1).collect();
        members.sort_unstable();
        members.dedup();
        let held = &self.intervals[..self.intervals.len().saturating_sub(1)];
        ScheduleSummary {
            switches: self.intervals.len() - 1,
            shortest_dwell: held.iter().map(|i| i.0).reduce(f64::min),
            members,
            first_switches: self.starts.iter().zip(&self.intervals).take(LISTED_SWITCHES).map(|(&t, i)| (t, i.1)).collect(),
        }
    }
}

/// A switching signal as reported (JSON).
#[derive(Clone, Debug, Serialize)]
pub struct ScheduleSummary {
    /// How many switches the signal makes.
    pub switches: usize,
    /// The shortest dwell between two switches \[s\] (`None` without switches).
    pub shortest_dwell: Option<f64>,
    /// The members (indices into the set) it visits.
    pub members: Vec<usize>,
    /// `(t, member)`: the member in force from `t` on, for the first switches.
    pub first_switches: Vec<(f64, usize)>,
}

/// What the search found at one delay.
#[derive(Clone, Debug, Serialize)]
pub struct SwitchingFalsification {
    /// The delay \[s\].
    pub tau: f64,
    /// The shortest dwell between switches allowed in the draws \[s\].
    pub min_dwell: f64,
    /// The largest fitted growth rate \[1/s\] and the signal that gave it.
    pub max_growth: f64,
    /// The signal with the largest growth rate.
    pub worst: ScheduleSummary,
    /// A signal with growth above the threshold was found.
    pub diverged: bool,
    /// How many signals were simulated.
    pub simulations: usize,
    /// The growth rate \[1/s\] above which a run counts as diverging.
    pub growth_threshold: f64,
    /// Length of each simulation \[s\].
    pub duration: f64,
    /// Step of each simulation \[s\].
    pub dt: f64,
}

fn draw(rng: &mut SplitMix64, members: usize, min_dwell: f64, tau: f64, duration: f64) -> Schedule {
    let pick = |rng: &mut SplitMix64| (rng.next_u64() % members as u64) as usize;
    let other =
        |rng: &mut SplitMix64, m: usize| if members > 1 { (m + 1 + (rng.next_u64() % (members as u64 - 1)) as usize) % members } else { m };
    let top = (20.0 * min_dwell).max(8.0 * tau);
    let mut intervals = Vec::new();
    let mut t = 0.0;
    if rng.next_unit() < 0.5 {
        let mean = rng.uniform(min_dwell.ln(), top.ln()).exp();
        let mut m = pick(rng);
        while t < duration {
            let d = rng.uniform(min_dwell, min_dwell.max(2.0 * mean - min_dwell));
            intervals.push((d, m));
            t += d;
            m = other(rng, m);
        }
    } else {
        let (a, b) = {
            let a = pick(rng);
            (a, other(rng, a))
        };
        let (da, db) = (rng.uniform(min_dwell, top), rng.uniform(min_dwell, top));
        while t < duration {
            intervals.push((da, a));
            intervals.push((db, b));
            t += da + db;
        }
    }
    Schedule::new(intervals)
}

/// The signal with its dwell times perturbed by the relative `step` (at least `min_dwell`) and
/// each member replaced with probability `step / 2`.
fn perturb(s: &Schedule, rng: &mut SplitMix64, step: f64, members: usize, min_dwell: f64) -> Schedule {
    let intervals = s
        .intervals
        .iter()
        .map(|&(d, m)| {
            let d = (d * (1.0 + rng.uniform(-step, step))).max(min_dwell);
            let m = if members > 1 && rng.next_unit() < 0.5 * step { (rng.next_u64() % members as u64) as usize } else { m };
            (d, m)
        })
        .collect();
    Schedule::new(intervals)
}

/// Searches switching signals among `systems` at the constant delay `tau` for a growing solution
/// (module docs). `systems` must share one dimension.
pub fn falsify_switching(
    systems: &[DelaySystem],
    tau: f64,
    min_dwell: f64,
    settings: &FalsifySettings,
) -> Result<SwitchingFalsification, SimError> {
    let first = systems.first().ok_or_else(|| SimError::Input("no systems to switch among".into()))?;
    if !(min_dwell.is_finite() && min_dwell > 0.0) {
        return Err(SimError::Input(format!("min_dwell = {min_dwell} must be finite and > 0")));
    }
    let n = first.dim();
    let rate = systems.iter().map(|s| s.a.norm() + s.ad.norm()).fold(0.0, f64::max);
    let range = DelayRange::new(0.0, tau, RateBound::Bounded(0.0)).map_err(|e| SimError::Input(e.to_string()))?;
    let (duration, dt) = run_grid(rate, &range, settings)?;
    let modes: Vec<_> = systems.iter().map(|s| (s.a.clone(), s.ad.clone())).collect();
    let mut rng = SplitMix64::new(settings.seed);
    let mut simulations = 0;
    let mut growth = |s: &Schedule, rng: &mut SplitMix64| -> Result<f64, SimError> {
        let x0: Vec<f64> = (0..n).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let run = simulate_switched_dde(&modes, &|t| s.member_at(t), &|_| tau, tau, &x0, duration, dt)?;
        simulations += 1;
        growth_of(&run, &|| format!("a switching signal with {} switches", s.intervals.len() - 1))
    };
    let mut scored: Vec<(f64, Schedule)> = Vec::with_capacity(settings.samples + systems.len());
    for m in 0..systems.len() {
        let alone = Schedule::new(vec![(duration, m)]);
        scored.push((growth(&alone, &mut rng)?, alone));
    }
    for _ in 0..settings.samples {
        let s = draw(&mut rng, systems.len(), min_dwell, tau, duration);
        scored.push((growth(&s, &mut rng)?, s));
    }
    let members = systems.len();
    let (max_growth, worst) =
        refine_best(scored, settings.refinements, &mut rng, |s, rng, step| perturb(s, rng, step, members, min_dwell), &mut growth)?;
    Ok(SwitchingFalsification {
        tau,
        min_dwell,
        max_growth,
        worst: worst.summary(),
        diverged: max_growth > settings.growth_threshold,
        simulations,
        growth_threshold: settings.growth_threshold,
        duration,
        dt,
    })
}

/// The gap between a switching certificate and counterexamples: the search at
/// `below · certified` (expected: nothing) and the smallest delay on a grid of `steps` values
/// from `certified` up to `ceiling` at which it finds a growing signal.
#[derive(Clone, Debug, Serialize)]
pub struct SwitchingGap {
    /// The certified delay the gap is measured from \[s\].
    pub certified: f64,
    /// "no divergence found at the certified bound" when `at_certified.diverged` is false.
    pub verdict: String,
    /// The search at `below · certified`.
    pub at_certified: SwitchingFalsification,
    /// The smallest delay of the grid with a growing signal (`None`: none up to `ceiling`).
    pub smallest_counterexample: Option<f64>,
    /// The search at `smallest_counterexample`.
    pub counterexample: Option<SwitchingFalsification>,
    /// The largest delay of the grid \[s\].
    pub ceiling: f64,
    /// Grid values between `certified` and `ceiling` (at least 1).
    pub steps: usize,
}

/// Runs the search below the certificate and up the grid (see [`SwitchingGap`]).
pub(crate) fn switching_gap(
    systems: &[DelaySystem],
    certified: f64,
    below: f64,
    ceiling: f64,
    steps: usize,
    min_dwell: f64,
    settings: &FalsifySettings,
) -> Result<SwitchingGap, SimError> {
    let at_certified = falsify_switching(systems, below * certified, min_dwell, settings)?;
    let verdict = if at_certified.diverged {
        format!(
            "DIVERGENCE FOUND at {below} x the certified bound: the certificate is contradicted (growth {:.3e} 1/s)",
            at_certified.max_growth
        )
    } else {
        format!("no divergence found at the certified bound ({below} x {certified:.6}, {} simulations)", at_certified.simulations)
    };
    let steps = steps.max(1);
    let found = first_divergence(certified, ceiling, steps, |t| falsify_switching(systems, t, min_dwell, settings), |f| f.diverged)?;
    let (smallest_counterexample, counterexample) = found.map_or((None, None), |(t, f)| (Some(t), Some(f)));
    Ok(SwitchingGap { certified, verdict, at_certified, smallest_counterexample, counterexample, ceiling, steps })
}
