//! One solve of the LMIs for one delay range, and its independent check.

use std::time::Instant;

use lmi::{Solution, Verdict};

use super::problem::tvd_problem_common;
use super::{DelayRange, TvdError, TvdSettings};
use crate::lkf::{LkfError, LkfSystem};

/// One solve for one delay range.
#[derive(Clone, Debug)]
pub struct TvdCheck {
    /// The Bessel–Legendre order `N`.
    pub order: usize,
    /// The delay range certified.
    pub range: DelayRange,
    /// The LMI margin ε (every strict inequality is `⪯ −εI`).
    pub margin: f64,
    /// The `lmi` crate's independent check passed at the returned point.
    pub certified: bool,
    /// The `lmi` crate's verdict on the returned point.
    pub verdict: Verdict,
    /// Wall time of the solve and the check \[s\].
    pub seconds: f64,
    /// The solver's point.
    pub solution: Solution,
}

/// Solves and verifies the order-`N` LMI for `range`.
pub fn check_time_varying(system: &LkfSystem, order: usize, range: &DelayRange, settings: &TvdSettings) -> Result<TvdCheck, TvdError> {
    check_common(std::slice::from_ref(system), order, range, settings)
}

/// Solves and verifies the order-`N` LMI of one functional for all of `systems`
/// ([`tvd_problem_common`]).
pub fn check_common(systems: &[LkfSystem], order: usize, range: &DelayRange, settings: &TvdSettings) -> Result<TvdCheck, TvdError> {
    // A lower end too small for its own segment's terms: certify [0, τ2], which contains it.
    let widened = crate::varying::small_delay::widened(systems, range);
    let range = &widened;
    let t0 = Instant::now();
    let pb = tvd_problem_common(systems, order, range, settings.margin)?;
    let solution = pb.solve(&settings.solver).map_err(LkfError::from)?;
    Ok(TvdCheck {
        order,
        range: *range,
        margin: settings.margin,
        certified: solution.certified(),
        verdict: solution.verdict,
        seconds: t0.elapsed().as_secs_f64(),
        solution,
    })
}
