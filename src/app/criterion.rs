//! The certification criteria behind `check --criterion` and `design --criterion`, as one trait
//! and one registry.
//!
//! Adding a criterion: a module in `src/app/criteria/` with a type implementing [`Criterion`]
//! (check, the design objective, how designed gains are completed and re-checked), and one
//! entry in `REGISTRY`. Nothing else matches on criteria.

use crate::app::design::{DesignRequest, Found};
use crate::app::margin::Method;
use crate::app::AppError;
use crate::report::CheckReport;
use crate::search::Progress;
use crate::sim::{Estimator, Law};
use crate::{Gains, Graph};

/// Designed gains (a file ready for `check` and `simulate`) and their re-check.
#[derive(Debug, Clone)]
pub struct Designed {
    /// The gains file: Kp, Kv and what the criterion adds (e.g. Theorem 2's r, ρ1, ρ2).
    pub gains: Gains,
    /// The objective at the designed gains (a certified delay τ*, or Theorem 1's margin).
    pub value: f64,
    /// The criterion's check from the gains file, at the requested τ (at τ* when τ > τ*).
    pub certificate: CheckReport,
    /// The requested τ is certified by the re-check.
    pub certified: bool,
}

/// One certification criterion.
pub trait Criterion: Send + Sync + std::fmt::Debug {
    /// The name in `--criterion` and in JSON, e.g. `theorem2`, `bessel-legendre:2`.
    fn name(&self) -> String;
    /// The name in sentences, e.g. "Theorem 2", "the order-2 Bessel-Legendre LKF".
    fn label(&self) -> String;
    /// Rejects a delay the criterion is not stated for (the message says which to use).
    fn validate_tau(&self, tau: f64) -> Result<(), String>;
    /// Certifies `gains` on `graph` at delay `tau` (verified independently of the solver).
    fn check(&self, graph: &Graph, gains: &Gains, tau: f64) -> Result<CheckReport, AppError>;

    /// What the design maximizes, in words.
    fn objective_name(&self) -> &'static str;
    /// The design objective at (Kp, Kv): a certified delay or margin, `None` when nothing is.
    fn objective(&self, graph: &Graph, kp: f64, kv: f64, request: &DesignRequest) -> Result<Option<f64>, AppError>;
    /// Whether the screened search (`crate::search::screened_search`) applies.
    fn supports_screened(&self) -> bool {
        false
    }
    /// The screened search, for criteria where [`Criterion::supports_screened`] holds.
    fn screened_search(&self, _graph: &Graph, _request: &DesignRequest, _progress: &(dyn Fn(Progress) + Sync)) -> Result<Found, AppError> {
        Err(AppError::invalid("search", format!("the screened search does not apply to {}; use full", self.name())))
    }
    /// Completes the gains file at the best (Kp, Kv) and re-checks it at the requested τ.
    fn complete(&self, graph: &Graph, kp: f64, kv: f64, request: &DesignRequest) -> Result<Designed, AppError>;
    /// The delay bounds a design with this criterion reports by default.
    fn default_methods(&self) -> Vec<Method> {
        vec![Method::Exact, Method::Theorem2]
    }
    /// The Bessel–Legendre order the bounds use, when the criterion fixes one.
    fn bessel_legendre_order(&self) -> Option<usize> {
        None
    }
    /// Whether the criterion's certificate covers the law with integral action (`ki` in the
    /// gains file); a criterion that certifies only the PD law refuses such gains by name.
    fn certifies_integral_action(&self) -> bool {
        false
    }
    /// The `margin` method that reports this criterion's certified delay (its size limit applies
    /// to a design with it), `None` when there is none (Theorem 1).
    fn bound_method(&self) -> Option<Method> {
        None
    }
    /// The order of the common Bessel–Legendre functional when this criterion designs one Kp, Kv
    /// for a set of graphs (`design --graphs`); `None`: it does not apply to sets.
    fn set_order(&self) -> Option<usize> {
        None
    }
    /// What [`Designed::value`] is, in a report: `tau*` (a certified delay) unless the criterion
    /// says otherwise.
    fn value_name(&self) -> &'static str {
        "tau*"
    }
    /// Whether the criterion certifies the loop with gains (Kp, Kv) for every delay up to `tau`:
    /// the constraint the performance objectives (`l2`, `decay`) put on every point of their
    /// search, at `delay_factor × τ`. By default the criterion's largest certified delay (its
    /// design objective) is at least `tau`; a criterion whose check at one delay is cheaper than
    /// that overrides it.
    fn certifies_at(&self, graph: &Graph, kp: f64, kv: f64, tau: f64, request: &DesignRequest) -> Result<bool, AppError> {
        Ok(self.objective(graph, kp, kv, request)?.is_some_and(|t| t >= tau))
    }
    /// The law and estimator of the loop the certificate covers (for `design --validate`).
    fn simulated_loop(&self) -> (Law, Estimator);
    /// The sentence that concludes a design, `designed = None` when the search found nothing.
    fn conclusion(&self, designed: Option<&Designed>, tau: f64, evaluations: usize) -> String {
        conclusion(&self.label(), designed, tau, evaluations)
    }
}

/// The generic conclusion of a design (criteria override [`Criterion::conclusion`] to say more).
pub fn conclusion(label: &str, designed: Option<&Designed>, tau: f64, evaluations: usize) -> String {
    match designed {
        None => format!("NOT CERTIFIED: {label} certifies nothing for any gains evaluated in the box ({evaluations} evaluations)"),
        Some(d) if d.certified => {
            format!("certified: {label} holds at tau = {} with the gains file; re-checked from the file", crate::report::number(tau))
        }
        Some(d) if tau > d.value => format!(
            "NOT CERTIFIED: the requested tau = {tau} exceeds the best delay {label} certifies in the box, tau* = {:.9} at Kp = {:.6}, Kv = {:.6}",
            d.value, d.gains.kp, d.gains.kv
        ),
        Some(d) => format!("NOT CERTIFIED: the designed gains failed the re-check at tau = {} (see certificate)", d.certificate.tau),
    }
}

/// The registry: each entry parses the names of one criterion (`None`: not its name).
type Parser = fn(&str) -> Option<Result<Box<dyn Criterion>, String>>;
const REGISTRY: &[(&str, Parser)] = &[
    ("theorem1", super::criteria::theorem1::parse),
    ("theorem2", super::criteria::theorem2::parse),
    ("bessel-legendre[:N] (N = 0..3)", super::criteria::bessel_legendre::parse),
    ("zero-exclusion", super::criteria::zero_exclusion::parse),
];

/// Parses a criterion name: `theorem1`, `theorem2`, `bessel-legendre[:N]`, `zero-exclusion`.
pub fn parse(name: &str) -> Result<Box<dyn Criterion>, String> {
    let name = name.trim();
    for (_, parser) in REGISTRY {
        if let Some(result) = parser(name) {
            return result;
        }
    }
    if name.starts_with("adaptive") {
        return Err(format!(
            "`{name}`: the adaptive loop's certificate needs a target model, so it is its own job: \
             uuvlmi::app::adaptive (command line: check --criterion adaptive; Python: adaptive_check)"
        ));
    }
    let known: Vec<&str> = REGISTRY.iter().map(|(k, _)| *k).collect();
    Err(format!("`{name}`: unknown criterion; known: {}", known.join(", ")))
}

/// The default criterion for a required delay on `graph`: Theorem 1 at τ = 0, otherwise the
/// strongest certificate offered that fits the graph: Bessel–Legendre of
/// [`DEFAULT_CRITERION_ORDER`] up to its size limit, zero exclusion above it.
pub fn default_for(tau: f64, graph: &Graph) -> Box<dyn Criterion> {
    if tau == 0.0 {
        Box::new(super::criteria::theorem1::Theorem1)
    } else if Method::BesselLegendre.size_limit_error(graph).is_some() {
        Box::new(super::criteria::zero_exclusion::ZeroExclusionCriterion)
    } else {
        Box::new(super::criteria::bessel_legendre::BesselLegendreCriterion { order: DEFAULT_CRITERION_ORDER })
    }
}

/// Order of the criterion `bessel-legendre` written without `:N` (in `check` and `design`): 2.
/// It reaches ≥ 0.997 of the exact margin on the shipped graphs with the paper's gains
/// (docs/lkf.md), and a design evaluates the criterion many times, so the cheaper order is the
/// default. (`margin` reports the whole hierarchy up to
/// [`crate::app::margin::DEFAULT_HIERARCHY_ORDER`].)
pub const DEFAULT_CRITERION_ORDER: usize = 2;
