//! The bare linear delay system `ẋ = A x + A_d x(t − τ(t))` under any delay profile: a cheap
//! time-domain verdict for falsification searches (is there a delay pattern within the bounds a
//! certificate covers under which the system grows?).
//!
//! Classical RK4 on a fixed grid (`rk4.rs`, the vehicle simulator's step too); the delayed term
//! comes from the same delay line as the vehicle simulator's (`history.rs`: the states and their
//! derivatives at the grid points, cubic Hermite in between, fourth order like RK4). A delayed
//! point inside the step being computed (τ < dt) is not in the line yet: it is interpolated
//! linearly between the step's start and the stage's own state (first order, exact for τ = 0).
//! The initial function is the constant `x0`.
//!
//! The growth rate is the least-squares slope of `ln ‖x_t‖` over the last half of the run, where
//! `‖x_t‖ = max |x(s)|` over the trailing window `s ∈ [t − w, t]`, `w = max(τ_max, T/20)`: the
//! norm of the delay system's state (its history segment) rather than the pointwise `|x(t)|`,
//! which passes near zero twice per period of an oscillating mode and would put spikes of
//! `ln 0` into the fit. For a solution `e^{σt}` times anything periodic with period below 2w,
//! the windowed maximum is `e^{σt}` times a bounded periodic factor, so its log-slope is σ up to
//! the leftover oscillation, which shrinks like 1/T.

use serde::Serialize;

use nalgebra::DMatrix;

use super::history::DelayLine;
use super::rk4::Rk4;
use super::scenario::{MAX_DELAY_STEPS, MAX_STEPS};
use super::SimError;

/// Most samples a run returns (every k-th step is kept beyond this).
const MAX_RETURNED_SAMPLES: usize = 100_000;

/// |x| beyond this stops the run (`blew_up_at`): the growth is established, and the next steps
/// would overflow.
const BLOW_UP: f64 = 1e150;

/// The sampled run and its fitted growth rate.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LinearDdeRun {
    /// Sample times \[s\]: every `sample_every` steps and the last step run.
    pub times: Vec<f64>,
    /// The Euclidean |x(t)| at `times`.
    pub norms: Vec<f64>,
    /// The state norm `max |x(s)|, s ∈ [t − window, t]` at `times`.
    pub segment_norms: Vec<f64>,
    /// The trailing window w of `segment_norms` \[s\].
    pub window: f64,
    /// Least-squares slope of `ln segment_norms` over the last half of the run [1/s]: < 0
    /// decays, > 0 grows.
    pub growth_rate: f64,
    /// Time at which |x| exceeded 1e150 (the run stopped there), if it did.
    pub blew_up_at: Option<f64>,
}

fn bad(message: impl Into<String>) -> SimError {
    SimError::Input(message.into())
}

/// The checked inputs as row-major data: one `(A, A_d)` per mode and the mode in force at
/// each time.
struct Dde<'a> {
    n: usize,
    modes: Vec<(Vec<f64>, Vec<f64>)>,
    mode: &'a dyn Fn(f64) -> usize,
    profile: &'a dyn Fn(f64) -> f64,
    tau_max: f64,
    dt: f64,
}

impl Dde<'_> {
    fn delay(&self, t: f64) -> Result<f64, SimError> {
        let tau = (self.profile)(t);
        if tau.is_finite() && tau >= 0.0 && tau <= self.tau_max * (1.0 + 1e-12) {
            Ok(tau)
        } else {
            Err(bad(format!("`profile` gave tau({t}) = {tau}, outside [0, tau_max = {}]", self.tau_max)))
        }
    }

    /// The mode at `t`, checked.
    fn mode_at(&self, t: f64) -> Result<usize, SimError> {
        let m = (self.mode)(t);
        if m < self.modes.len() {
            Ok(m)
        } else {
            Err(bad(format!("`mode` gave {m} at t = {t}: there are {} modes", self.modes.len())))
        }
    }

    /// out = A x + A_d xd in mode `m`.
    fn rhs(&self, m: usize, x: &[f64], xd: &[f64], out: &mut [f64]) {
        let (a, ad) = &self.modes[m];
        for (i, o) in out.iter_mut().enumerate() {
            let row = i * self.n..(i + 1) * self.n;
            *o = a[row.clone()].iter().zip(x).map(|(m, v)| m * v).sum::<f64>() + ad[row].iter().zip(xd).map(|(m, v)| m * v).sum::<f64>();
        }
    }
}

fn check_inputs(a: &DMatrix<f64>, ad: &DMatrix<f64>, tau_max: f64, x0: &[f64], duration: f64, dt: f64) -> Result<usize, SimError> {
    let n = a.nrows();
    if n == 0 || a.ncols() != n {
        return Err(bad(format!("`a` must be square and nonempty, got {}x{}", a.nrows(), a.ncols())));
    }
    if ad.shape() != (n, n) {
        return Err(bad(format!("`ad` must be {n}x{n} like `a`, got {}x{}", ad.nrows(), ad.ncols())));
    }
    if !a.iter().chain(ad.iter()).all(|v| v.is_finite()) {
        return Err(bad("`a` and `ad` entries must be finite"));
    }
    if x0.len() != n || !x0.iter().all(|v| v.is_finite()) || x0.iter().all(|&v| v == 0.0) {
        return Err(bad(format!("`x0` must hold {n} finite entries, not all zero (got {} entries)", x0.len())));
    }
    for (name, v) in [("dt", dt), ("duration", duration)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(bad(format!("`{name}` = {v} must be finite and > 0")));
        }
    }
    if !(tau_max.is_finite() && tau_max >= 0.0) {
        return Err(bad(format!("`tau_max` = {tau_max} must be finite and >= 0")));
    }
    let steps = duration / dt;
    if !(4.0..=MAX_STEPS as f64).contains(&steps) {
        return Err(bad(format!("`duration` / `dt` = {steps:e} steps: between 4 and {MAX_STEPS:e} are run")));
    }
    if tau_max / dt > MAX_DELAY_STEPS as f64 || (tau_max / dt) * n as f64 > 2.0 * MAX_DELAY_STEPS as f64 {
        return Err(bad(format!(
            "`tau_max` / `dt` = {:e} steps of history for {n} states: at most {MAX_DELAY_STEPS:e} steps (and 2e7 numbers) are kept",
            tau_max / dt
        )));
    }
    Ok(n)
}

/// Integrates `ẋ = A x + A_d x(t − τ(t))`, `τ(t) = profile(t) ∈ [0, tau_max]`, from the constant
/// initial function `x0` over `[0, duration]` with step `dt` (`duration` is rounded to a whole
/// number of steps), and fits the growth rate (module docs). Errors name the offending argument;
/// a profile value outside `[0, tau_max]` is an error at the time it occurs.
pub fn simulate_linear_dde(
    a: &DMatrix<f64>,
    ad: &DMatrix<f64>,
    profile: &dyn Fn(f64) -> f64,
    tau_max: f64,
    x0: &[f64],
    duration: f64,
    dt: f64,
) -> Result<LinearDdeRun, SimError> {
    simulate_switched_dde(&[(a.clone(), ad.clone())], &|_| 0, profile, tau_max, x0, duration, dt)
}

/// [`simulate_linear_dde`] for a switched system: `ẋ = A_σ x + A_d,σ x(t − τ(t))` with the
/// piecewise-constant mode `σ = mode(t)` indexing `modes`. The mode is read at the start of
/// every step and held for its four stages (a switching time is rounded up to the step grid, so
/// RK4 never integrates across a discontinuity of the right-hand side); the delay line holds the
/// state, which is continuous at a switch. A mode outside `modes` is an error at its time.
pub fn simulate_switched_dde(
    modes: &[(DMatrix<f64>, DMatrix<f64>)],
    mode: &dyn Fn(f64) -> usize,
    profile: &dyn Fn(f64) -> f64,
    tau_max: f64,
    x0: &[f64],
    duration: f64,
    dt: f64,
) -> Result<LinearDdeRun, SimError> {
    integrate(modes, mode, profile, tau_max, x0, duration, dt, &mut |_, _, _| {})
}

/// One grid point of an observed run: time, state and its derivative there.
pub(crate) type Observer<'a> = dyn FnMut(f64, &[f64], &[f64]) + 'a;

/// [`simulate_linear_dde`] for a constant delay `tau`, calling `observe(t, x, ẋ)` at every grid
/// point but the last (an output of the loop, e.g. its acceleration, is read from `ẋ`).
pub(crate) fn simulate_observed_dde(
    a: &DMatrix<f64>,
    ad: &DMatrix<f64>,
    tau: f64,
    x0: &[f64],
    duration: f64,
    dt: f64,
    observe: &mut Observer,
) -> Result<LinearDdeRun, SimError> {
    integrate(&[(a.clone(), ad.clone())], &|_| 0, &|_| tau, tau, x0, duration, dt, observe)
}

#[allow(clippy::too_many_arguments)]
fn integrate(
    modes: &[(DMatrix<f64>, DMatrix<f64>)],
    mode: &dyn Fn(f64) -> usize,
    profile: &dyn Fn(f64) -> f64,
    tau_max: f64,
    x0: &[f64],
    duration: f64,
    dt: f64,
    observe: &mut Observer,
) -> Result<LinearDdeRun, SimError> {
    let (a0, ad0) = modes.first().ok_or_else(|| bad("`modes` is empty"))?;
    let n = check_inputs(a0, ad0, tau_max, x0, duration, dt)?;
    let row_major = |m: &DMatrix<f64>| (0..n).flat_map(|i| (0..n).map(move |j| (i, j))).map(|ij| m[ij]).collect::<Vec<f64>>();
    let mut rows = Vec::with_capacity(modes.len());
    for (i, (a, ad)) in modes.iter().enumerate() {
        check_inputs(a, ad, tau_max, x0, duration, dt).map_err(|e| bad(format!("modes[{i}]: {e}")))?;
        rows.push((row_major(a), row_major(ad)));
    }
    let dde = Dde { n, modes: rows, mode, profile, tau_max, dt };
    let steps = (duration / dt).round() as usize;
    let window = tau_max.max(steps as f64 * dt / 20.0);
    let sample_every = steps.div_ceil(MAX_RETURNED_SAMPLES).max(1);
    let mut history = DelayLine::new(n, tau_max / dt);
    history.set_initial(x0);
    let mut envelope = WindowMax::new((window / dt).ceil() as usize);

    let mut x = x0.to_vec();
    // x at the start of the latest step: the previous grid point's until this step's stages.
    let mut start = x0.to_vec();
    let mut k1 = vec![0.0; n];
    let mut rk4 = Rk4::new(n);
    let mut delayed = vec![0.0; n];
    let (mut times, mut norms, mut segment_norms) = (Vec::new(), Vec::new(), Vec::new());
    let mut blew_up_at = None;
    for step in 0..=steps {
        let t = step as f64 * dt;
        let norm = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        let segment = envelope.push(step, norm);
        let blown_up = norm.is_nan() || norm > BLOW_UP;
        if step % sample_every == 0 || step == steps || blown_up {
            times.push(t);
            norms.push(norm);
            segment_norms.push(segment);
        }
        if blown_up {
            blew_up_at = Some(t);
            break;
        }
        if step == steps {
            break;
        }
        // Stage 0: the line holds steps < `step`; the last interval is linear to x itself.
        let sd = step as f64 - dde.delay(t)? / dt;
        if sd > step as f64 - 1.0 && step > 0 {
            let theta = sd - (step as f64 - 1.0);
            for j in 0..n {
                delayed[j] = start[j] + theta * (x[j] - start[j]);
            }
        } else {
            history.lookup(sd, dt, &mut delayed);
        }
        let m = dde.mode_at(t)?;
        dde.rhs(m, &x, &delayed, &mut k1);
        observe(t, &x, &k1);
        history.push(step, &x, &k1);
        start.copy_from_slice(&x);
        let mut stages = Stages { dde: &dde, mode: m, history: &history, delayed: &mut delayed, step, x: &start };
        rk4.try_step(&mut x, &k1, dt, None, |c, stage, out| stages.rhs(c, stage, out))?;
    }
    let growth_rate = fit_growth_rate(&times, &segment_norms);
    Ok(LinearDdeRun { times, norms, segment_norms, window, growth_rate, blew_up_at })
}

/// The stages after the first of one RK4 step from grid point `step` (state `x`).
struct Stages<'a, 'b> {
    dde: &'a Dde<'b>,
    mode: usize,
    history: &'a DelayLine,
    delayed: &'a mut [f64],
    step: usize,
    x: &'a [f64],
}

impl Stages<'_, '_> {
    /// out = f at the stage state `stage`, at time (step + c) dt.
    fn rhs(&mut self, c: f64, stage: &[f64], out: &mut [f64]) -> Result<(), SimError> {
        let (dt, base) = (self.dde.dt, self.step as f64);
        let sd = base + c - self.dde.delay((base + c) * dt)? / dt;
        if sd > base {
            // Inside this step (τ < c dt): linear from the step's start to the stage.
            let theta = (sd - base) / c;
            for ((d, x), s) in self.delayed.iter_mut().zip(self.x).zip(stage) {
                *d = x + theta * (s - x);
            }
        } else {
            self.history.lookup(sd, dt, self.delayed);
        }
        self.dde.rhs(self.mode, stage, self.delayed, out);
        Ok(())
    }
}

/// Least-squares slope of ln y against t over the samples with t ≥ half the last time.
fn fit_growth_rate(times: &[f64], values: &[f64]) -> f64 {
    let end = times.last().copied().unwrap_or(0.0);
    let points: Vec<(f64, f64)> =
        times.iter().zip(values).filter(|&(&t, &v)| t >= 0.5 * end && v > 0.0 && v.is_finite()).map(|(&t, &v)| (t, v.ln())).collect();
    let count = points.len() as f64;
    if points.len() < 2 {
        return f64::NAN;
    }
    let (mt, my) = points.iter().fold((0.0, 0.0), |(a, b), &(t, y)| (a + t / count, b + y / count));
    let (sty, stt) = points.iter().fold((0.0, 0.0), |(a, b), &(t, y)| (a + (t - mt) * (y - my), b + (t - mt) * (t - mt)));
    sty / stt
}

/// The maximum of the last `width + 1` pushed values (a monotone deque: O(1) amortized).
struct WindowMax {
    width: usize,
    deque: std::collections::VecDeque<(usize, f64)>,
}

impl WindowMax {
    fn new(width: usize) -> Self {
        Self { width, deque: std::collections::VecDeque::new() }
    }

    fn push(&mut self, index: usize, value: f64) -> f64 {
        while self.deque.back().is_some_and(|&(_, v)| v <= value) {
            self.deque.pop_back();
        }
        self.deque.push_back((index, value));
        while self.deque.front().is_some_and(|&(i, _)| i + self.width < index) {
            self.deque.pop_front();
        }
        self.deque.front().map_or(value, |&(_, v)| v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_undelayed_scalar_decays_at_its_eigenvalue() {
        // x' = -0.5 x - 0.5 x(t - 0): rate -1 exactly; RK4 with dt = 0.01 is accurate to 1e-9.
        let a = DMatrix::from_element(1, 1, -0.5);
        let run = simulate_linear_dde(&a, &a, &|_| 0.0, 0.0, &[1.0], 20.0, 0.01).unwrap();
        assert!((run.growth_rate + 1.0).abs() < 1e-8, "{}", run.growth_rate);
        assert!((run.norms.last().unwrap() - (-20.0f64).exp()).abs() < 1e-15);
    }

    #[test]
    fn the_window_maximum_follows_the_trailing_window() {
        let mut w = WindowMax::new(2);
        let got: Vec<f64> = [3.0, 1.0, 2.0, 0.5, 0.2, 0.1].iter().enumerate().map(|(i, &v)| w.push(i, v)).collect();
        assert_eq!(got, [3.0, 3.0, 3.0, 2.0, 2.0, 0.5]);
    }
}
