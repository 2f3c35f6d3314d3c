//! One classical RK4 step on a fixed grid, shared by the vehicle simulator (`engine.rs`) and the
//! bare linear delay system (`linear_dde.rs`).
//!
//! The caller evaluates the slope at the grid point itself (both record it: the delay line stores
//! it, the engine's metrics and samples read what that evaluation measured) and passes it in; the
//! step evaluates the three later stages through a closure given the stage's node `c` (its time
//! is `t + c h`) and its state. A block of states at the end of the vector may instead be advanced
//! by ETDRK4 (`stiff.rs`), whose stages are RK4's with exact propagators: the engine's estimator
//! under the adaptive law (37).

use std::convert::Infallible;

use super::stiff::LinearFlow;

/// The slopes and stage states of one step, kept between steps so a run allocates once.
pub(super) struct Rk4 {
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    stage: Vec<f64>,
    /// ETDRK4's first half stage of the stiff block (its fourth stage starts from it).
    half: Vec<f64>,
    /// ETDRK4's scratch: the fourth stage's forcing, then the advanced block.
    scratch: Vec<f64>,
}

impl Rk4 {
    /// Scratch for states of `len` entries.
    pub(super) fn new(len: usize) -> Self {
        let zeros = || vec![0.0; len];
        Self { k2: zeros(), k3: zeros(), k4: zeros(), stage: zeros(), half: zeros(), scratch: zeros() }
    }

    /// [`Rk4::try_step`] for a right-hand side that cannot fail.
    pub(super) fn step(
        &mut self,
        y: &mut [f64],
        k1: &[f64],
        h: f64,
        stiff: Option<(usize, &LinearFlow)>,
        mut f: impl FnMut(f64, &[f64], &mut [f64]),
    ) {
        let Ok(()) = self.try_step(y, k1, h, stiff, |c, stage, out| {
            f(c, stage, out);
            Ok::<(), Infallible>(())
        });
    }

    /// Advances `y` by `h`, given `k1 = f(t, y)`: `f(c, stage, out)` writes the slope at the
    /// stage state at time `t + c h` (c = 1/2, 1/2, 1). With `stiff = Some((start, flow))` the
    /// states from `start` on are advanced by ETDRK4 with `flow` instead: the same stages and
    /// weights where the linear part is absent. The first error of `f` ends the step (`y` is then
    /// unchanged).
    pub(super) fn try_step<E>(
        &mut self,
        y: &mut [f64],
        k1: &[f64],
        h: f64,
        stiff: Option<(usize, &LinearFlow)>,
        mut f: impl FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    ) -> Result<(), E> {
        let len = y.len();
        let explicit = stiff.map_or(len, |(start, _)| start);
        let w = explicit..len;
        let Self { k2, k3, k4, stage, half, scratch } = self;
        for q in 0..explicit {
            stage[q] = y[q] + 0.5 * h * k1[q];
        }
        if let Some((_, flow)) = stiff {
            flow.half_stage(&y[w.clone()], &k1[w.clone()], &mut stage[w.clone()]);
            half[w.clone()].copy_from_slice(&stage[w.clone()]);
        }
        f(0.5, stage, k2)?;
        for q in 0..explicit {
            stage[q] = y[q] + 0.5 * h * k2[q];
        }
        if let Some((_, flow)) = stiff {
            flow.half_stage(&y[w.clone()], &k2[w.clone()], &mut stage[w.clone()]);
        }
        f(0.5, stage, k3)?;
        for q in 0..explicit {
            stage[q] = y[q] + h * k3[q];
        }
        if let Some((_, flow)) = stiff {
            // c = e^{A h/2} a + (h/2) φ1(A h/2) (2 k3 − k1).
            for q in w.clone() {
                scratch[q] = 2.0 * k3[q] - k1[q];
            }
            flow.half_stage(&half[w.clone()], &scratch[w.clone()], &mut stage[w.clone()]);
        }
        f(1.0, stage, k4)?;
        for q in 0..explicit {
            y[q] += h / 6.0 * (k1[q] + 2.0 * (k2[q] + k3[q]) + k4[q]);
        }
        if let Some((_, flow)) = stiff {
            flow.full_step(&y[w.clone()], [&k1[w.clone()], &k2[w.clone()], &k3[w.clone()], &k4[w.clone()]], &mut scratch[w.clone()]);
            y[w.clone()].copy_from_slice(&scratch[w]);
        }
        Ok(())
    }
}
