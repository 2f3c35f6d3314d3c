//! Time-varying detection delays: what the acoustic channel does to the target information.
//!
//! A [`DelayProfile`] is what the scenario's `delay` field says; [`DelayProfile::realize`] draws
//! it for one run (seeded) as a [`DelayRealization`], a function τ(t) the engine reads at every
//! RK4 stage. Profiles with jumps (a packet arriving, a switch) are evaluated from the right at
//! grid points and from the left inside a step ([`Side`]), so a jump that falls on a grid point
//! belongs wholly to the step it starts: each step then sees a smooth delayed signal, as RK4
//! needs. A jump between grid points costs RK4 its order on that step, like any discontinuity.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::rng::SplitMix64;
use super::SimError;

/// Most segments a random profile may have (16 bytes each).
pub(crate) const MAX_PROFILE_KNOTS: usize = 2_000_000;

/// Largest `delays.csv` read (bytes), checked before reading it.
const MAX_CSV_BYTES: u64 = 100_000_000;

/// Events within this fraction of a period (or of a packet interval) of a time count as at it:
/// grid times and event times that agree up to rounding are the same instant.
const EVENT_TOLERANCE: f64 = 1e-9;

/// A delay profile as the scenario file gives it (`"delay": {"kind": …}`).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum DelayProfile {
    /// τ(t) = tau: the legacy `tau` field.
    Constant {
        /// The delay, in s.
        tau: f64,
    },
    /// Packets sampled every `period`, each arriving `tau` later, each lost with probability
    /// `drop_probability` but never more than `max_drops` in a row; the last received sample is
    /// held. τ(t) = t − (sample time of the last received packet), a sawtooth in
    /// [tau, tau + (max_drops + 1) period].
    Sampled {
        /// The sampling period, in s.
        period: f64,
        /// The transport delay of every packet, in s.
        tau: f64,
        /// The most consecutive packets lost.
        max_drops: u32,
        /// The probability that a packet is lost (while fewer than `max_drops` in a row are).
        drop_probability: f64,
    },
    /// Piecewise linear between random targets in [min, max], moving at exactly `max_rate`.
    Random {
        /// The smallest delay, in s.
        min: f64,
        /// The largest delay, in s.
        max: f64,
        /// `|τ̇|` while moving (s per s).
        max_rate: f64,
    },
    /// A square wave of period `period`: `max` on the first half of every period, `min` on the
    /// second (the fast-varying pattern delay-dependent certificates find hardest).
    Switching {
        /// The delay on the second half of every period, in s.
        min: f64,
        /// The delay on the first half of every period, in s.
        max: f64,
        /// The square wave's period, in s.
        period: f64,
    },
    /// Linear interpolation of the (t, tau) rows of a CSV file, the end values held outside.
    Csv {
        /// The file (a relative path in the scenario is taken from the scenario file's folder).
        file: PathBuf,
        /// Its `(t, τ)` rows in s, `t` strictly increasing (not serialized).
        #[serde(skip)]
        points: Vec<(f64, f64)>,
    },
}

/// The `delay` object as written: every kind's fields, checked per kind by [`Self::resolve`]
/// (one struct rather than a tagged enum, so a mistyped field's error names it).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct DelaySpec {
    kind: String,
    tau: Option<f64>,
    period: Option<f64>,
    max_drops: Option<u32>,
    drop_probability: Option<f64>,
    min: Option<f64>,
    max: Option<f64>,
    max_rate: Option<f64>,
    file: Option<String>,
}

fn bad(message: impl Into<String>) -> SimError {
    SimError::Input(message.into())
}

impl DelaySpec {
    /// The profile, with a CSV file read relative to `base`; a field missing for the kind, or
    /// given but not the kind's, is an error naming it.
    pub(crate) fn resolve(self, base: &Path) -> Result<DelayProfile, SimError> {
        let fields: [(&str, bool); 8] = [
            ("tau", self.tau.is_some()),
            ("period", self.period.is_some()),
            ("max_drops", self.max_drops.is_some()),
            ("drop_probability", self.drop_probability.is_some()),
            ("min", self.min.is_some()),
            ("max", self.max.is_some()),
            ("max_rate", self.max_rate.is_some()),
            ("file", self.file.is_some()),
        ];
        let kind = self.kind.as_str();
        let wanted: &[&str] = match kind {
            "constant" => &["tau"],
            "sampled" => &["period", "tau", "max_drops", "drop_probability"],
            "random" => &["min", "max", "max_rate"],
            "switching" => &["min", "max", "period"],
            "csv" => &["file"],
            other => {
                return Err(bad(format!(
                    "`delay.kind` = {other:?}: expected \"constant\", \"sampled\", \"random\", \"switching\" or \"csv\""
                )))
            }
        };
        for (name, given) in fields {
            match (wanted.contains(&name), given) {
                (true, false) => return Err(bad(format!("`delay.{name}` is required for kind {kind:?}"))),
                (false, true) => {
                    return Err(bad(format!("`delay.{name}` is not a field of kind {kind:?} (it takes {})", wanted.join(", "))))
                }
                _ => {}
            }
        }
        let f = |v: Option<f64>| v.unwrap_or(f64::NAN);
        Ok(match kind {
            "constant" => DelayProfile::Constant { tau: f(self.tau) },
            "sampled" => DelayProfile::Sampled {
                period: f(self.period),
                tau: f(self.tau),
                max_drops: self.max_drops.unwrap_or(0),
                drop_probability: f(self.drop_probability),
            },
            "random" => DelayProfile::Random { min: f(self.min), max: f(self.max), max_rate: f(self.max_rate) },
            "switching" => DelayProfile::Switching { min: f(self.min), max: f(self.max), period: f(self.period) },
            _ => {
                let path = super::scenario::resolve_path(base, self.file.as_deref().unwrap_or_default());
                let points = read_csv(&path)?;
                DelayProfile::Csv { file: path, points }
            }
        })
    }
}

/// Reads `t,tau` rows (a header line `t,tau` first), t strictly increasing, tau finite ≥ 0.
fn read_csv(path: &Path) -> Result<Vec<(f64, f64)>, SimError> {
    let field = format!("`delay.file` ({})", path.display());
    let size = std::fs::metadata(path).map_err(|e| bad(format!("{field}: cannot read: {e}")))?.len();
    if size > MAX_CSV_BYTES {
        return Err(bad(format!("{field}: {size} bytes, at most {MAX_CSV_BYTES} are read")));
    }
    let text = crate::model::json::read_bounded(path, MAX_CSV_BYTES).map_err(|e| bad(format!("{field}: cannot read: {e}")))?;
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    match lines.next() {
        Some((_, header)) if header.split(',').map(str::trim).eq(["t", "tau"]) => {}
        _ => return Err(bad(format!("{field}: the first line must be the header `t,tau`"))),
    }
    let mut points: Vec<(f64, f64)> = Vec::new();
    for (index, line) in lines {
        let at = || format!("{field} line {}", index + 1);
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        let [t, tau] = cells[..] else {
            return Err(bad(format!("{}: expected two columns t,tau, found {}", at(), cells.len())));
        };
        let number = |cell: &str, name: &str| -> Result<f64, SimError> {
            cell.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(format!("{}: `{name}` = {cell:?} is not a finite number", at())))
        };
        let (t, tau) = (number(t, "t")?, number(tau, "tau")?);
        if tau < 0.0 {
            return Err(bad(format!("{}: `tau` = {tau} must be >= 0", at())));
        }
        if let Some(&(previous, _)) = points.last() {
            if t <= previous {
                return Err(bad(format!("{}: `t` = {t} must be greater than the previous row's {previous}", at())));
            }
        }
        points.push((t, tau));
    }
    if points.is_empty() {
        return Err(bad(format!("{field}: no data rows")));
    }
    Ok(points)
}

/// The kinds of delay profile, as a scenario's `delay.kind` names them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DelayKind {
    /// One constant delay.
    Constant,
    /// Sampled packets, delayed, some lost.
    Sampled,
    /// Piecewise linear between random targets.
    Random,
    /// Switching among given values.
    Switching,
    /// Read from a CSV file.
    Csv,
}

crate::report::named_kinds! {
    DelayKind { Constant => "constant", Sampled => "sampled", Random => "random", Switching => "switching", Csv => "csv" }
}

impl DelayProfile {
    /// The profile's kind (its name as in the file: `kind().name()`).
    pub fn kind(&self) -> DelayKind {
        match self {
            DelayProfile::Constant { .. } => DelayKind::Constant,
            DelayProfile::Sampled { .. } => DelayKind::Sampled,
            DelayProfile::Random { .. } => DelayKind::Random,
            DelayProfile::Switching { .. } => DelayKind::Switching,
            DelayProfile::Csv { .. } => DelayKind::Csv,
        }
    }

    /// The smallest and largest delay the profile can take \[s\].
    pub fn bounds(&self) -> (f64, f64) {
        match self {
            DelayProfile::Constant { tau } => (*tau, *tau),
            DelayProfile::Sampled { period, tau, max_drops, .. } => (*tau, tau + (f64::from(*max_drops) + 1.0) * period),
            DelayProfile::Random { min, max, .. } | DelayProfile::Switching { min, max, .. } => (*min, *max),
            DelayProfile::Csv { points, .. } => {
                points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &(_, tau)| (lo.min(tau), hi.max(tau)))
            }
        }
    }

    /// Every rule on the profile's parameters for a run of `duration` at step `dt`, naming the
    /// field; also bounds what [`Self::realize`] allocates. Every delay must be ≥ dt (a delayed
    /// point inside the step being computed is not known yet), except a constant 0.
    pub fn validate(&self, dt: f64, duration: f64) -> Result<(), SimError> {
        let finite = |name: &str, v: f64, lower: f64| {
            if v.is_finite() && v >= lower {
                Ok(())
            } else {
                Err(bad(format!("`delay.{name}` = {v} must be finite and >= {lower}")))
            }
        };
        match self {
            DelayProfile::Constant { tau } => {
                finite("tau", *tau, 0.0)?;
                if *tau > 0.0 && *tau < dt * (1.0 - 1e-9) {
                    return Err(bad(format!("`delay.tau` = {tau} is below `dt` = {dt}: use 0 or dt <= tau")));
                }
                return Ok(());
            }
            DelayProfile::Sampled { period, tau, drop_probability, .. } => {
                finite("period", *period, dt * (1.0 - 1e-9))?;
                finite("tau", *tau, dt * (1.0 - 1e-9))?;
                if !(0.0..=1.0).contains(drop_probability) {
                    return Err(bad(format!("`delay.drop_probability` = {drop_probability} must be in [0, 1]")));
                }
                if duration / period > super::scenario::MAX_STEPS as f64 {
                    return Err(bad(format!("`delay.period` = {period}: more than {:e} packets", super::scenario::MAX_STEPS as f64)));
                }
            }
            DelayProfile::Random { min, max, max_rate } => {
                finite("min", *min, dt * (1.0 - 1e-9))?;
                finite("max", *max, *min)?;
                finite("max_rate", *max_rate, 0.0)?;
                // A segment covers on average a third of the range (uniform targets).
                let expected = if max > min { 3.0 * duration * max_rate / (max - min) } else { 1.0 };
                if expected > 0.5 * MAX_PROFILE_KNOTS as f64 {
                    return Err(bad(format!(
                        "`delay.max_rate` = {max_rate}: about {expected:e} segments over `duration` in [{min}, {max}], at most {:e} \
                         (a smaller rate, a wider range or a shorter duration)",
                        0.5 * MAX_PROFILE_KNOTS as f64
                    )));
                }
            }
            DelayProfile::Switching { min, max, period } => {
                finite("min", *min, dt * (1.0 - 1e-9))?;
                finite("max", *max, *min)?;
                finite("period", *period, 2.0 * dt * (1.0 - 1e-9))?;
            }
            DelayProfile::Csv { file, .. } => {
                let (lo, _) = self.bounds();
                if lo < dt * (1.0 - 1e-9) {
                    return Err(bad(format!("`delay.file` ({}): the smallest tau, {lo}, is below `dt` = {dt}", file.display())));
                }
            }
        }
        Ok(())
    }

    /// Draws the profile for one run over [0, `horizon`] (random choices from `seed`).
    pub fn realize(&self, seed: u64, horizon: f64) -> Result<DelayRealization, SimError> {
        let mut rng = SplitMix64::new(seed);
        Ok(match *self {
            DelayProfile::Constant { tau } => DelayRealization::Constant(tau),
            DelayProfile::Sampled { period, tau, max_drops, drop_probability } => {
                let packets = (horizon / period).floor() as usize + 2;
                let mut lost = vec![false; packets];
                let mut run = 0u32;
                for flag in &mut lost {
                    // One draw per packet whatever the cap does, so packet k's draw is fixed by the seed.
                    let unlucky = rng.next_unit() < drop_probability;
                    *flag = unlucky && run < max_drops;
                    run = if *flag { run + 1 } else { 0 };
                }
                DelayRealization::Sampled { period, tau, lost }
            }
            DelayProfile::Random { min, max, max_rate } => DelayRealization::Knots(random_knots(&mut rng, min, max, max_rate, horizon)?),
            DelayProfile::Switching { min, max, period } => DelayRealization::Switching { min, max, period },
            DelayProfile::Csv { ref points, .. } => DelayRealization::Knots(points.clone()),
        })
    }
}

/// Knots of a path that starts at a uniform draw in [min, max] and moves at `rate` to successive
/// uniform targets, until past `horizon`.
fn random_knots(rng: &mut SplitMix64, min: f64, max: f64, rate: f64, horizon: f64) -> Result<Vec<(f64, f64)>, SimError> {
    let start = rng.uniform(min, max);
    let mut knots = vec![(0.0, start)];
    if rate == 0.0 || max == min {
        return Ok(knots);
    }
    let (mut t, mut tau) = (0.0, start);
    while t <= horizon {
        let target = rng.uniform(min, max);
        t += (target - tau).abs() / rate;
        tau = target;
        knots.push((t, tau));
        if knots.len() > MAX_PROFILE_KNOTS {
            return Err(bad(format!("`delay.max_rate` = {rate}: the random profile needs more than {MAX_PROFILE_KNOTS} segments")));
        }
    }
    Ok(knots)
}

/// Which one-sided value a profile with jumps gives at a jump.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Events at t have happened (the value at a grid point, where a step starts).
    After,
    /// Events at t have not happened yet (the left limit: inside a step, and at its end).
    Before,
}

/// One run's delay τ(t), drawn from a [`DelayProfile`].
#[derive(Debug, Clone, PartialEq)]
pub enum DelayRealization {
    /// τ(t) = the value, in s.
    Constant(f64),
    /// The sawtooth of sampled, delayed and possibly lost packets ([`DelayProfile::Sampled`]).
    Sampled {
        /// The sampling period, in s.
        period: f64,
        /// The transport delay of every packet, in s.
        tau: f64,
        /// Whether packet k (sampled at k·period) was lost.
        lost: Vec<bool>,
    },
    /// Piecewise linear through (t, τ) knots, t increasing; the end values held outside.
    Knots(Vec<(f64, f64)>),
    /// The square wave of [`DelayProfile::Switching`].
    Switching {
        /// The delay on the second half of every period, in s.
        min: f64,
        /// The delay on the first half of every period, in s.
        max: f64,
        /// The square wave's period, in s.
        period: f64,
    },
}

impl DelayRealization {
    /// τ(t) \[s\].
    pub fn delay(&self, t: f64, side: Side) -> f64 {
        match self {
            DelayRealization::Constant(tau) => *tau,
            DelayRealization::Sampled { period, tau, .. } => tau.max(t - self.last_received(t, side) as f64 * period),
            DelayRealization::Knots(knots) => interpolate(knots, t),
            DelayRealization::Switching { min, max, period } => {
                if half_period_index(t, *period, side).is_multiple_of(2) {
                    *max
                } else {
                    *min
                }
            }
        }
    }

    /// An identifier of the continuous piece of τ that t lies on: two times on the same piece
    /// have no jump between them.
    pub fn piece(&self, t: f64, side: Side) -> u64 {
        match self {
            DelayRealization::Constant(_) | DelayRealization::Knots(_) => 0,
            DelayRealization::Sampled { .. } => self.last_received(t, side),
            DelayRealization::Switching { period, .. } => half_period_index(t, *period, side),
        }
    }

    /// Index of the last packet received by t (0 when none has arrived yet: the delay line's
    /// initial function is the t = 0 reading, which packet 0 carries).
    fn last_received(&self, t: f64, side: Side) -> u64 {
        let DelayRealization::Sampled { period, tau, lost } = self else { return 0 };
        // Packet k arrives at k·period + tau.
        let Some(newest) = last_event_index((t - tau) / period, side) else { return 0 };
        (0..=newest).rev().find(|&k| !lost.get(k as usize).copied().unwrap_or(false)).unwrap_or(0)
    }

    /// Packets sent in [0, horizon] whose arrival falls in it, those lost, and the longest run of
    /// consecutive losses among them (sampled profiles only).
    pub fn packet_counts(&self, horizon: f64) -> Option<PacketCounts> {
        let DelayRealization::Sampled { period, tau, lost } = self else { return None };
        let arrived = if horizon >= *tau { ((horizon - tau) / period + EVENT_TOLERANCE).floor() as usize + 1 } else { 0 };
        let lost = &lost[..arrived.min(lost.len())];
        let (mut run, mut longest) = (0u32, 0u32);
        for &l in lost {
            run = if l { run + 1 } else { 0 };
            longest = longest.max(run);
        }
        Some(PacketCounts { sent: lost.len(), lost: lost.iter().filter(|&&l| l).count(), longest_loss_run: longest })
    }
}

/// The largest integer k ≤ x (`After`) or k < x (`Before`), events within [`EVENT_TOLERANCE`]
/// of x counting as at it; `None` below 0. Casts instead of `floor`/`ceil`, which are library
/// calls on the baseline x86-64 target and were 6% of a sampled-profile run.
fn last_event_index(x: f64, side: Side) -> Option<u64> {
    match side {
        Side::After => {
            let y = x + EVENT_TOLERANCE;
            (y >= 0.0).then_some(y as u64)
        }
        Side::Before => {
            let z = x - EVENT_TOLERANCE;
            (z > 0.0).then(|| {
                let k = z as u64;
                if k as f64 == z {
                    k - 1
                } else {
                    k
                }
            })
        }
    }
}

fn half_period_index(t: f64, period: f64, side: Side) -> u64 {
    last_event_index(2.0 * t / period, side).unwrap_or(0)
}

fn interpolate(knots: &[(f64, f64)], t: f64) -> f64 {
    let after = knots.partition_point(|&(tk, _)| tk <= t);
    match (after.checked_sub(1).map(|i| knots[i]), knots.get(after)) {
        (None, Some(&(_, first))) => first,
        (Some((_, last)), None) => last,
        (Some((t0, v0)), Some(&(t1, v1))) => v0 + (v1 - v0) * (t - t0) / (t1 - t0),
        (None, None) => 0.0,
    }
}

/// What the packet channel did in one run (`summary.json`, `delay.realized.packets`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct PacketCounts {
    /// Packets whose arrival time (sample time + `tau`) falls within the run.
    pub sent: usize,
    /// How many of them were lost.
    pub lost: usize,
    /// The most consecutive losses among them.
    pub longest_loss_run: u32,
}

/// The delay actually applied in a run, over its RK4 grid points.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RealizedDelay {
    /// The smallest τ at a grid point, in s.
    pub min: f64,
    /// The largest τ at a grid point, in s.
    pub max: f64,
    /// Largest |τ(t_{k+1}) − τ(t_k)| / dt over the grid steps without a jump.
    pub max_rate: f64,
    /// Grid steps containing a jump of τ.
    pub jumps: usize,
    /// Largest |τ(t_{k+1}) − τ(t_k)| over the steps containing a jump \[s\].
    pub largest_jump: f64,
    /// What the packet channel did (`None` unless the profile is sampled).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub packets: Option<PacketCounts>,
}

impl RealizedDelay {
    /// What a constant delay realizes.
    pub fn constant(tau: f64) -> Self {
        Self { min: tau, max: tau, max_rate: 0.0, jumps: 0, largest_jump: 0.0, packets: None }
    }
}

/// Accumulates [`RealizedDelay`] along a run, one grid point at a time.
#[derive(Debug, Clone)]
pub(crate) struct DelayRecorder {
    stats: RealizedDelay,
    previous: Option<(f64, f64, u64)>,
}

impl DelayRecorder {
    pub(crate) fn new() -> Self {
        Self {
            stats: RealizedDelay { min: f64::INFINITY, max: f64::NEG_INFINITY, max_rate: 0.0, jumps: 0, largest_jump: 0.0, packets: None },
            previous: None,
        }
    }

    /// τ at grid time t (from [`Side::After`]) and its piece.
    pub(crate) fn record(&mut self, t: f64, tau: f64, piece: u64) {
        let s = &mut self.stats;
        s.min = s.min.min(tau);
        s.max = s.max.max(tau);
        if let Some((t0, tau0, piece0)) = self.previous {
            let change = (tau - tau0).abs();
            if piece == piece0 {
                s.max_rate = s.max_rate.max(change / (t - t0));
            } else {
                s.jumps += 1;
                s.largest_jump = s.largest_jump.max(change);
            }
        }
        self.previous = Some((t, tau, piece));
    }

    pub(crate) fn finish(mut self, realization: &DelayRealization, end_time: f64) -> RealizedDelay {
        self.stats.packets = realization.packet_counts(end_time);
        self.stats
    }
}

/// The scenario's delay profile and what one run realized of it (`summary.json`, `delay`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DelayReport {
    /// The profile as the scenario gives it.
    pub profile: DelayProfile,
    /// The scenario's `seed` (random choices of the profile).
    pub seed: u64,
    /// What the run applied.
    pub realized: RealizedDelay,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sampled_profile_holds_the_last_received_packet() {
        // period 1, tau 0.5, packet 1 lost: at t = 2.2 the newest received is packet 0.
        let r = DelayRealization::Sampled { period: 1.0, tau: 0.5, lost: vec![false, true, false, false] };
        assert_eq!(r.delay(0.2, Side::After), 0.5);
        assert!((r.delay(1.2, Side::After) - 1.2).abs() < 1e-15);
        assert!((r.delay(2.2, Side::After) - 2.2).abs() < 1e-15);
        // Packet 2 arrives at 2.5: from the right it counts, from the left not yet.
        assert!((r.delay(2.5, Side::After) - 0.5).abs() < 1e-15);
        assert!((r.delay(2.5, Side::Before) - 2.5).abs() < 1e-15);
        assert_ne!(r.piece(2.5, Side::After), r.piece(2.5, Side::Before));
    }

    #[test]
    fn knots_interpolate_linearly_and_hold_the_ends() {
        let knots = [(1.0, 2.0), (3.0, 4.0)];
        assert_eq!(interpolate(&knots, 0.0), 2.0);
        assert_eq!(interpolate(&knots, 2.0), 3.0);
        assert_eq!(interpolate(&knots, 5.0), 4.0);
    }
}
