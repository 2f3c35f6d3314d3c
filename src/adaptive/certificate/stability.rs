//! Robust exponential stability of the unforced loop: [`check_stability`].

use std::time::Instant;

use lmi::{Problem, Solution, SolverSettings};
use serde::Serialize;

use super::functional::{add_functional, solve_posed, Posed, Setting};
use super::{validate, Form, STABILITY_MARGIN};
use crate::adaptive::system::{AugmentedAxis, BasisBox};
use crate::lkf::LkfError;

/// One robust stability solve of the unforced loop.
#[derive(Clone, Debug, Serialize)]
pub struct StabilityCheck {
    /// The Bessel–Legendre order `N`.
    pub order: usize,
    /// The loop's delay τ \[s\].
    pub tau: f64,
    /// How many vertices φ's box has (a degenerate side counted once).
    pub vertices: usize,
    /// The LMI margin ε (`STABILITY_MARGIN`).
    pub margin: f64,
    /// True exactly when the `lmi` crate's independent check accepted the point.
    pub certified: bool,
    /// Smallest proved margin over the LMIs (NaN without a point).
    pub worst_margin: f64,
    /// Every LMI as checked at the returned point (empty without a point).
    pub conditions: Vec<crate::report::Condition>,
    /// Wall-clock time of the solve(s) and the check \[s\].
    pub seconds: f64,
}

/// Robust exponential stability of the unforced loop (53) at its delay for every φ(t) in `basis`
/// (solved in [`Form::Symmetric`], checked in full).
pub fn check_stability(axis: &AugmentedAxis, basis: &BasisBox, order: usize, solver: &SolverSettings) -> Result<StabilityCheck, LkfError> {
    check_stability_in(axis, basis, order, Form::Symmetric, solver)
}

/// [`check_stability`] solved in `form`.
pub fn check_stability_in(
    axis: &AugmentedAxis,
    basis: &BasisBox,
    order: usize,
    form: Form,
    solver: &SolverSettings,
) -> Result<StabilityCheck, LkfError> {
    validate(axis, basis)?;
    let t0 = Instant::now();
    let setting = Setting { axis, order, alpha: 0.0, margin: STABILITY_MARGIN, inputs: None, form, sector: None, outputs: None };
    let build = |setting: &Setting| -> Result<Posed, LkfError> {
        let mut pb = Problem::new();
        let f = add_functional(&mut pb, setting, basis, None)?;
        Ok(Posed { pb, f, t: None, lambdas: None })
    };
    let (_, solution) = solve_posed(&setting, basis, build, solver)?;
    Ok(StabilityCheck {
        order,
        tau: axis.tau,
        vertices: basis.vertices().len(),
        margin: STABILITY_MARGIN,
        certified: solution.certified(),
        worst_margin: worst_margin(&solution),
        conditions: solution.lmis.iter().map(crate::report::Condition::from_lmi).collect(),
        seconds: t0.elapsed().as_secs_f64(),
    })
}

fn worst_margin(solution: &Solution) -> f64 {
    if solution.lmis.is_empty() {
        f64::NAN
    } else {
        solution.worst_margin()
    }
}
