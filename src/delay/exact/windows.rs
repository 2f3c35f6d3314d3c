//! The stability windows: the delay intervals of stability from the count of unstable roots at
//! `τ = 0+` and the crossings, and their text form.

use std::f64::consts::PI;

use super::{Crossing, CrossingDirection, StabilityWindow};
use crate::delay::DelayError;

/// Most crossing delays enumerated when counting unstable roots.
const MAX_EVENTS: usize = 2_000_000;

/// Stability windows from the count of right half-plane roots at 0+ and the crossings (see the
/// module docs); returns the windows and, when they could not be completed, the horizon.
pub(crate) fn stability_windows(
    unstable_at_zero: usize,
    crossings: &[Crossing],
) -> Result<(Vec<StabilityWindow>, Option<f64>), DelayError> {
    let rate: f64 = crossings.iter().map(|c| c.direction.sign() as f64 * c.omega).sum();
    let n_stabilizing = crossings.iter().filter(|c| c.direction == CrossingDirection::Stabilizing).count();
    if crossings.is_empty() || rate <= 0.0 {
        // No crossing: the count never changes. (rate ≤ 0 with crossings would drive the count
        // negative: report it through the event sweep below with a finite horizon.)
        if crossings.is_empty() {
            let windows = if unstable_at_zero == 0 { vec![StabilityWindow { start: 0.0, end: None }] } else { vec![] };
            return Ok((windows, None));
        }
    }
    let (mut horizon, complete) = if rate > 0.0 {
        let lead: f64 = crossings.iter().filter(|c| c.direction == CrossingDirection::Destabilizing).map(|c| c.omega * c.tau0).sum();
        let bound = (PI * (1.0 + 2.0 * n_stabilizing as f64 - unstable_at_zero as f64) + lead) / rate;
        (bound.max(0.0), true)
    } else {
        let longest = crossings.iter().map(|c| c.tau0 + 64.0 * c.period()).fold(0.0, f64::max);
        (longest, false)
    };
    let expected: f64 = crossings.iter().map(|c| horizon / c.period() + 1.0).sum();
    let mut truncated = !complete;
    if expected > MAX_EVENTS as f64 {
        horizon *= MAX_EVENTS as f64 / expected;
        truncated = true;
    }
    let mut events: Vec<(f64, i64)> = Vec::new();
    for c in crossings {
        let mut k = 0u64;
        loop {
            let t = c.delay(k);
            if t > horizon {
                break;
            }
            events.push((t, 2 * c.direction.sign()));
            k += 1;
        }
    }
    events.sort_by(|a, b| a.0.total_cmp(&b.0));

    let mut windows = Vec::new();
    let mut count = unstable_at_zero as i64;
    let mut open: Option<f64> = if count == 0 { Some(0.0) } else { None };
    let mut i = 0;
    while i < events.len() {
        let t = events[i].0;
        let mut delta = 0;
        while i < events.len() && events[i].0 - t <= 1e-12 * t.max(1.0) {
            delta += events[i].1;
            i += 1;
        }
        let before = count;
        count += delta;
        if count < 0 {
            return Err(DelayError::InconsistentCrossings { tau: t });
        }
        if before == 0 && count > 0 {
            if let Some(start) = open.take() {
                if t > start {
                    windows.push(StabilityWindow { start, end: Some(t) });
                }
            }
        } else if before > 0 && count == 0 {
            open = Some(t);
        }
    }
    if let Some(start) = open {
        windows.push(StabilityWindow { start, end: None });
    }
    Ok((windows, if truncated { Some(horizon) } else { None }))
}

impl StabilityWindow {
    /// The window as an interval with `decimals` decimals, e.g. `[0.000000, 0.430000)`.
    pub fn text(&self, decimals: usize) -> String {
        let open = if self.start == 0.0 { "[" } else { "(" };
        match self.end {
            Some(e) => format!("{open}{:.*}, {:.*})", decimals, self.start, decimals, e),
            None => format!("{open}{:.*}, inf)", decimals, self.start),
        }
    }
}

/// Stability windows as delay intervals, e.g. `[0, 0.43) U (1.2, 1.5)`.
pub fn windows_text(windows: &[StabilityWindow], decimals: usize) -> String {
    if windows.is_empty() {
        return "none (unstable for every delay)".into();
    }
    windows.iter().map(|w| w.text(decimals)).collect::<Vec<_>>().join(" U ")
}
