//! Falsification of delay-range certificates: a search for delay profiles inside the bounds a
//! certificate covers under which `ẋ = A x + A_d x(t − τ(t))` grows. A certificate is a proof,
//! so at a certified range the search must find nothing; above it, the smallest range where it
//! finds growth bounds the certificate's conservatism from the other side.
//!
//! Profiles (each respecting `τ(t) ∈ [τ1, τ2]` and the rate bound):
//! * constant delays in the range;
//! * triangle waves between two levels at the largest allowed rate `μ` (bounded rate);
//! * sinusoids `c + a sin(ωt + φ)` with `aω ≤ μ`;
//! * with an unknown rate also square waves between two levels (period and duty cycle drawn),
//!   the classic worst case of fast-varying delays, and sawtooths (rate 1, then a jump down: the
//!   sampled-and-held measurement).
//!
//! Random search over the families and their parameters (seeded, [`crate::sim::rng`]), then a
//! local refinement of the best profiles (parameters perturbed with shrinking steps while the
//! growth rate increases). Growth is the fitted exponential rate of
//! [`crate::sim::simulate_linear_dde`]; a profile counts as a counterexample when the rate exceeds
//! [`FalsifySettings::growth_threshold`] (fit noise near the boundary is of order 1/duration).

use serde::Serialize;

use crate::delay::DelaySystem;
use crate::sim::rng::SplitMix64;
use crate::sim::{simulate_linear_dde, SimError};
use crate::varying::{DelayRange, RateBound};

/// Most RK4 steps one simulation of the search may take (a range of delays of hundreds of
/// seconds, or a very fast system, is refused with the numbers instead of running for hours).
pub(crate) const MAX_STEPS_PER_RUN: f64 = 1e5;

/// How hard to search.
#[derive(Clone, Debug)]
pub struct FalsifySettings {
    /// Random profiles tried (each with a random initial state).
    pub samples: usize,
    /// Refinement rounds on each of the best profiles.
    pub refinements: usize,
    /// Simulated time \[s\]: at least this, and at least 40 τ2.
    pub duration: f64,
    /// Integration step \[s\] (at most τ2/50 is used).
    pub dt: f64,
    /// A fitted growth rate above this [1/s] is a counterexample.
    pub growth_threshold: f64,
    /// Seeds the random profiles and initial states: the same seed gives the same search.
    pub seed: u64,
}

impl Default for FalsifySettings {
    fn default() -> Self {
        FalsifySettings { samples: 100, refinements: 8, duration: 60.0, dt: 0.01, growth_threshold: 5e-4, seed: 1 }
    }
}

/// One delay profile of the search.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Profile {
    /// τ(t) = `tau`.
    Constant {
        /// The delay \[s\].
        tau: f64,
    },
    /// Between `low` and `high` at rate `rate`, starting at `low`.
    Triangle {
        /// The lower level \[s\].
        low: f64,
        /// The upper level \[s\].
        high: f64,
        /// `|τ̇|` on both slopes (s per s).
        rate: f64,
    },
    /// `center + amplitude · sin(omega t + phase)`.
    Sinusoid {
        /// The mean delay \[s\].
        center: f64,
        /// The amplitude \[s\].
        amplitude: f64,
        /// The angular frequency [rad/s].
        omega: f64,
        /// The phase at t = 0 \[rad\].
        phase: f64,
    },
    /// `high` for `duty·period`, then `low`.
    Square {
        /// The lower level \[s\].
        low: f64,
        /// The upper level \[s\].
        high: f64,
        /// The period \[s\].
        period: f64,
        /// The fraction of each period at `high`, in `[0, 1]`.
        duty: f64,
    },
    /// From `low` up at rate 1 to `high`, then back to `low`.
    Sawtooth {
        /// The level after each jump \[s\].
        low: f64,
        /// The level before each jump \[s\].
        high: f64,
    },
}

impl Profile {
    /// τ(t) \[s\], before it is clamped into the searched range.
    pub fn value(&self, t: f64) -> f64 {
        match *self {
            Profile::Constant { tau } => tau,
            Profile::Triangle { low, high, .. } | Profile::Sawtooth { low, high } if high - low <= 0.0 => low,
            Profile::Triangle { low, high, rate } => {
                let half = (high - low) / rate;
                let phase = (t / half).rem_euclid(2.0);
                if phase < 1.0 {
                    low + (high - low) * phase
                } else {
                    high - (high - low) * (phase - 1.0)
                }
            }
            Profile::Sinusoid { center, amplitude, omega, phase } => center + amplitude * (omega * t + phase).sin(),
            Profile::Square { low, high, period, duty } => {
                if (t / period).rem_euclid(1.0) < duty {
                    high
                } else {
                    low
                }
            }
            Profile::Sawtooth { low, high } => low + (t).rem_euclid(high - low),
        }
    }

    /// Clamped into the range (rounding in the formulas above may step outside by an ulp).
    fn clamped(&self, t: f64, range: &DelayRange) -> f64 {
        self.value(t).clamp(range.tau_min, range.tau_max)
    }
}

/// What the search found.
#[derive(Clone, Debug, Serialize)]
pub struct Falsification {
    /// The range searched.
    pub range: DelayRange,
    /// The largest fitted growth rate [1/s] and the profile that gave it.
    pub max_growth: f64,
    /// The profile with the largest growth rate.
    pub worst: Profile,
    /// A profile with growth above the threshold was found.
    pub diverged: bool,
    /// Simulations run (random profiles and refinements).
    pub simulations: usize,
    /// The growth threshold applied, in 1/s ([`FalsifySettings::growth_threshold`]).
    pub growth_threshold: f64,
    /// The simulated time used \[s\] (at least 40 τ2).
    pub duration: f64,
    /// The RK4 step used \[s\] (reduced for the range and the system's rates).
    pub dt: f64,
}

fn draw(rng: &mut SplitMix64, range: &DelayRange) -> Profile {
    let (lo, hi) = (range.tau_min, range.tau_max);
    let level = |rng: &mut SplitMix64| rng.uniform(lo, hi);
    let pick = rng.next_u64() % if range.rate == RateBound::Unknown { 5 } else { 3 };
    match (pick, range.rate) {
        (0, _) => Profile::Constant { tau: if rng.next_unit() < 0.5 { hi } else { level(rng) } },
        (1, RateBound::Bounded(mu)) if mu > 0.0 => {
            let low = if rng.next_unit() < 0.5 { lo } else { level(rng) };
            // Any rate up to μ: a slower wave is not dominated by the fastest one.
            Profile::Triangle { low, high: rng.uniform(low, hi), rate: rng.uniform(0.05 * mu, mu) }
        }
        (2, RateBound::Bounded(mu)) if mu > 0.0 => {
            let amplitude = rng.uniform(0.0, 0.5 * (hi - lo));
            let center = rng.uniform(lo + amplitude, hi - amplitude);
            let omega = if amplitude > 0.0 { rng.uniform(0.05, 1.0) * mu / amplitude } else { 0.0 };
            Profile::Sinusoid { center, amplitude, omega, phase: rng.uniform(0.0, 6.3) }
        }
        (_, RateBound::Bounded(_)) => Profile::Constant { tau: level(rng) },
        (1 | 2, RateBound::Unknown) => {
            let low = if rng.next_unit() < 0.5 { lo } else { level(rng) };
            let high = if rng.next_unit() < 0.5 { hi } else { rng.uniform(low, hi) };
            Profile::Square { low, high, period: rng.uniform(0.05, 4.0) * hi.max(0.05), duty: rng.uniform(0.1, 0.9) }
        }
        (3, RateBound::Unknown) => Profile::Sawtooth { low: lo, high: hi },
        _ => Profile::Sinusoid { center: 0.5 * (lo + hi), amplitude: 0.5 * (hi - lo), omega: rng.uniform(0.1, 20.0), phase: 0.0 },
    }
}

/// The profile with its parameters perturbed by the relative `step` (staying admissible).
fn perturb(p: &Profile, rng: &mut SplitMix64, step: f64, range: &DelayRange) -> Profile {
    let (lo, hi) = (range.tau_min, range.tau_max);
    let mut jitter = |v: f64, scale: f64| v + rng.uniform(-step, step) * scale;
    let w = hi - lo;
    match *p {
        Profile::Constant { tau } => Profile::Constant { tau: jitter(tau, w).clamp(lo, hi) },
        Profile::Triangle { low, high, rate } => {
            let low = jitter(low, w).clamp(lo, hi);
            let top = range.rate.mu().unwrap_or(rate);
            Profile::Triangle { low, high: jitter(high, w).clamp(low, hi), rate: jitter(rate, rate).clamp(1e-3 * top, top) }
        }
        Profile::Sinusoid { center, amplitude, omega, phase } => {
            let amplitude = jitter(amplitude, w).clamp(0.0, 0.5 * w);
            let center = jitter(center, w).clamp(lo + amplitude, hi - amplitude);
            let omega = match range.rate {
                RateBound::Bounded(mu) if amplitude > 0.0 => jitter(omega, omega).clamp(0.0, mu / amplitude),
                RateBound::Bounded(_) => 0.0,
                RateBound::Unknown => jitter(omega, omega).max(0.0),
            };
            Profile::Sinusoid { center, amplitude, omega, phase: jitter(phase, 3.0) }
        }
        Profile::Square { low, high, period, duty } => {
            let low = jitter(low, w).clamp(lo, hi);
            Profile::Square {
                low,
                high: jitter(high, w).clamp(low, hi),
                period: jitter(period, period).max(1e-3),
                duty: jitter(duty, 0.5).clamp(0.02, 0.98),
            }
        }
        Profile::Sawtooth { low, high } => {
            let low = jitter(low, w).clamp(lo, hi);
            Profile::Sawtooth { low, high: jitter(high, w).clamp(low + 1e-9 * w.max(1e-9), hi) }
        }
    }
}

/// The simulated time and the RK4 step of a search over `range` for systems whose right-hand
/// side has rates at most `rate` (e.g. `‖A‖_F + ‖A_d‖_F`): at least `settings.duration` and 40 τ2;
/// the step at most `settings.dt`, τ2/50 and `0.5/rate`, so that RK4 resolves the system's own
/// rates (`|λ dt| ≤ 0.5`, well inside its stability region: a blow-up of the integrator would
/// otherwise be reported as a counterexample). More than [`MAX_STEPS_PER_RUN`] steps is refused.
pub(crate) fn run_grid(rate: f64, range: &DelayRange, settings: &FalsifySettings) -> Result<(f64, f64), SimError> {
    let duration = settings.duration.max(40.0 * range.tau_max);
    let dt = settings.dt.min(range.tau_max / 50.0).min(0.5 / rate.max(1e-12));
    let steps = duration / dt;
    if steps > MAX_STEPS_PER_RUN {
        return Err(SimError::Input(format!(
            "falsification of [{}, {}]: {steps:.0} RK4 steps per simulation (duration {duration} s, dt {dt:.3e} s from the system's rates \
             and the range) exceed the limit {MAX_STEPS_PER_RUN:.0}; falsify a shorter range",
            range.tau_min, range.tau_max
        )));
    }
    Ok((duration, dt))
}

/// The fitted growth rate of a run: `+∞` when it blew up, `−∞` when it decayed to underflow
/// (its log-fit is not a number then); `what` names the signal in the error of a failed fit.
pub(crate) fn growth_of(run: &crate::sim::LinearDdeRun, what: &dyn Fn() -> String) -> Result<f64, SimError> {
    if run.blew_up_at.is_some() {
        return Ok(f64::INFINITY);
    }
    if run.growth_rate.is_finite() {
        return Ok(run.growth_rate);
    }
    match run.segment_norms.last() {
        Some(&v) if v < 1e-200 => Ok(f64::NEG_INFINITY),
        _ => Err(SimError::Input(format!("the growth fit failed for {}", what()))),
    }
}

/// Searches `range` for a growing solution of `system` (module docs).
pub fn falsify(system: &DelaySystem, range: &DelayRange, settings: &FalsifySettings) -> Result<Falsification, SimError> {
    let n = system.dim();
    let (duration, dt) = run_grid(system.a.norm() + system.ad.norm(), range, settings)?;
    let mut rng = SplitMix64::new(settings.seed);
    let mut simulations = 0;
    let mut growth = |p: &Profile, rng: &mut SplitMix64| -> Result<f64, SimError> {
        let x0: Vec<f64> = (0..n).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let run = simulate_linear_dde(&system.a, &system.ad, &|t| p.clamped(t, range), range.tau_max, &x0, duration, dt)?;
        simulations += 1;
        growth_of(&run, &|| format!("the delay profile {p:?}"))
    };
    let mut scored: Vec<(f64, Profile)> = Vec::with_capacity(settings.samples + 1);
    // The constant delay at the top of the range first: the one profile every range contains.
    let top = Profile::Constant { tau: range.tau_max };
    scored.push((growth(&top, &mut rng)?, top));
    for _ in 0..settings.samples {
        let p = draw(&mut rng, range);
        scored.push((growth(&p, &mut rng)?, p));
    }
    let (max_growth, worst) =
        refine_best(scored, settings.refinements, &mut rng, |p, rng, step| perturb(p, rng, step, range), &mut growth)?;
    Ok(Falsification {
        range: *range,
        max_growth,
        worst,
        diverged: max_growth > settings.growth_threshold,
        simulations,
        growth_threshold: settings.growth_threshold,
        duration,
        dt,
    })
}

/// The local refinement of a random search: the best three of `scored` (growth, signal), each
/// perturbed `refinements` times with a relative step from 0.2, kept when the growth increases
/// and shrunk by 0.6 when it does not; returns the best. `scored` must not be empty.
pub(crate) fn refine_best<P>(
    mut scored: Vec<(f64, P)>,
    refinements: usize,
    rng: &mut SplitMix64,
    perturb: impl Fn(&P, &mut SplitMix64, f64) -> P,
    growth: &mut impl FnMut(&P, &mut SplitMix64) -> Result<f64, SimError>,
) -> Result<(f64, P), SimError> {
    scored.sort_by(|a, b| b.0.total_cmp(&a.0));
    scored.truncate(3);
    for entry in &mut scored {
        let mut step = 0.2;
        for _ in 0..refinements {
            let candidate = perturb(&entry.1, rng, step);
            let g = growth(&candidate, rng)?;
            if g > entry.0 {
                *entry = (g, candidate);
            } else {
                step *= 0.6;
            }
        }
    }
    scored.into_iter().max_by(|a, b| a.0.total_cmp(&b.0)).ok_or_else(|| SimError::Input("nothing to refine".into()))
}

/// The gap between a certificate and counterexamples: the search at `below · certified`
/// (expected: nothing), and the smallest `τ2` on a grid of `steps` values from `certified` up to
/// `ceiling` (e.g. 1.2 × the exact constant-delay margin) at which the search finds growth.
#[derive(Clone, Debug, Serialize)]
pub struct CertificateGap {
    /// The certified `τ2` the gap is measured from.
    pub certified: f64,
    /// The search inside the certified range, up to `below · certified`.
    pub at_certified: Falsification,
    /// The smallest `τ2` found with a growing profile (`None`: none up to `ceiling`).
    pub smallest_counterexample: Option<f64>,
    /// The search at `smallest_counterexample`.
    pub counterexample: Option<Falsification>,
    /// The largest `τ2` tried.
    pub ceiling: f64,
}

/// Measures the [`CertificateGap`] of a delay-range certificate of `system` with lower end
/// `tau_min` and rate bound `rate`: one search at `below · certified`, then one per grid value
/// upwards until one finds growth.
#[allow(clippy::too_many_arguments)]
pub fn certificate_gap(
    system: &DelaySystem,
    tau_min: f64,
    rate: RateBound,
    certified: f64,
    below: f64,
    ceiling: f64,
    steps: usize,
    settings: &FalsifySettings,
) -> Result<CertificateGap, SimError> {
    let range = |t: f64| DelayRange::new(tau_min, t, rate).map_err(|e| SimError::Input(e.to_string()));
    // Inside the range (at least a sliver above τ1, which every range must exceed).
    let inside = (below * certified).max(tau_min + 1e-9 * (certified - tau_min));
    let at_certified = falsify(system, &range(inside)?, settings)?;
    let found = first_divergence(certified, ceiling, steps, |t| falsify(system, &range(t)?, settings), |f| f.diverged)?;
    let (smallest_counterexample, counterexample) = found.map_or((None, None), |(t, f)| (Some(t), Some(f)));
    Ok(CertificateGap { certified, at_certified, smallest_counterexample, counterexample, ceiling })
}

/// The first of `steps` evenly spaced bounds above `certified`, up to `ceiling`, at which
/// `search` finds growth (`diverged`), with what it found there.
pub(crate) fn first_divergence<F>(
    certified: f64,
    ceiling: f64,
    steps: usize,
    mut search: impl FnMut(f64) -> Result<F, SimError>,
    diverged: impl Fn(&F) -> bool,
) -> Result<Option<(f64, F)>, SimError> {
    let steps = steps.max(1);
    for k in 1..=steps {
        let t = certified + (ceiling - certified) * k as f64 / steps as f64;
        let f = search(t)?;
        if diverged(&f) {
            return Ok(Some((t, f)));
        }
    }
    Ok(None)
}
