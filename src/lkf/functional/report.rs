//! A search's and a check's results as the JSON and certificate reports.

use super::*;

/// One order's result in the `--json` form: `order`, `certified` (number|null),
/// `ratio_to_exact`, `failed_above`, `upper`, `upper_kind` (exact|cap|given), `margin`,
/// `rel_tol`, `solves`, `seconds`, `note`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct OrderReport {
    /// The Bessel–Legendre order `N`.
    pub order: usize,
    /// [`MaxDelay::certified`].
    pub certified: Option<f64>,
    /// [`MaxDelay::ratio_to_exact`].
    pub ratio_to_exact: Option<f64>,
    /// [`MaxDelay::failed_above`].
    pub failed_above: Option<f64>,
    /// The upper bracket's value ([`UpperBracket::value`]).
    pub upper: Option<f64>,
    /// Where it came from: `exact`, `cap` or `given`.
    pub upper_kind: Option<BracketKind>,
    /// [`MaxDelay::margin`].
    pub margin: f64,
    /// [`MaxDelay::rel_tol`].
    pub rel_tol: f64,
    /// How many delays were tested (the length of [`MaxDelay::tested`]).
    pub solves: usize,
    /// [`MaxDelay::seconds`].
    pub seconds: f64,
    /// [`MaxDelay::note`].
    pub note: Option<String>,
}

impl From<&MaxDelay> for OrderReport {
    fn from(m: &MaxDelay) -> Self {
        let (upper_kind, upper) = (m.upper.map(UpperBracket::kind), m.upper.map(UpperBracket::value));
        OrderReport {
            order: m.order,
            certified: m.certified,
            ratio_to_exact: m.ratio_to_exact(),
            failed_above: m.failed_above,
            upper,
            upper_kind,
            margin: m.margin,
            rel_tol: m.rel_tol,
            solves: m.tested.len(),
            seconds: m.seconds,
            note: m.note.clone(),
        }
    }
}

/// A check as the common certificate report ([`crate::report::CheckReport`]): one condition per
/// LMI (`max_eig` in the "≺ 0" sign convention, negative means satisfied; `description` says
/// which verification route proved it), the certificate `order`, `h`, `margin`, `P`, `S`, `R`.
pub(crate) fn check_report(c: &LkfCheck, covers: &str) -> crate::report::CheckReport {
    use crate::report::{Certificate, CheckReport, Condition, SolverInfo};
    let sol = &c.solution;
    let conditions = sol.lmis.iter().map(Condition::from_lmi).collect();
    let mut certificate = Certificate::new().scalar_entry("order", c.order as f64).scalar_entry("h", c.h).scalar_entry("margin", c.margin);
    if !sol.lmis.is_empty() {
        certificate = certificate
            .matrix_entry("P", &sol.symmetric(&c.vars.p))
            .matrix_entry("S", &sol.symmetric(&c.vars.s))
            .matrix_entry("R", &sol.symmetric(&c.vars.r));
    }
    CheckReport {
        criterion: format!("bessel-legendre:{}", c.order),
        title: format!("Bessel-Legendre LKF (order {}) of the nominal loop", c.order),
        theorem: None,
        certified: c.certified,
        tau: c.h,
        conditions,
        certificate,
        solver: Some(SolverInfo { status: sol.status.to_string(), iterations: sol.iterations, solve_time_s: c.seconds }),
        covers: Some(covers.to_string()),
        notes: check_notes(c),
    }
}

/// The lmi verdict, and for a balanced solve what was solved and how the certificate was mapped.
pub(super) fn check_notes(c: &LkfCheck) -> Vec<String> {
    let mut notes = vec![format!("lmi verdict {}", c.verdict)];
    if let Some(b) = &c.balanced {
        notes.push(format!(
            "solved on balanced data ({}) at h/s = {} with margin {} ({} solve(s), lmi verdict there {}); P, S, R are that \
             certificate mapped to these data and multiplied by {} so that the margin {} holds here too, and the conditions above \
             were re-verified on these data",
            b.balancing.describe(),
            crate::report::number(b.h),
            crate::report::number(b.margin),
            b.solves,
            b.verdict,
            crate::report::number(b.margin_rescale),
            crate::report::number(c.margin)
        ));
    }
    notes
}
