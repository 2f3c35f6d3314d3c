//! The zero-exclusion certificate of the nominal tracking loop (W̃ = 0) on the m×m reduction of
//! its characteristic matrix ([`crate::ZeroExclusion`]): its cost follows the informed vehicles,
//! so it certifies fleets the LMIs cannot hold.

use crate::app::criterion::{Criterion, Designed};
use crate::app::design::DesignRequest;
use crate::app::margin::{upper_bracket, Method, ZERO_EXCLUSION_COVERS};
use crate::app::AppError;
use crate::delay::{ZeroExclusion, ZeroExclusionCertificate};
use crate::report::{CheckReport, Condition};
use crate::sim::{Estimator, Law};
use crate::{Certificate, Gains, Graph};

/// `zero-exclusion`: no characteristic root on the imaginary axis for any delay in `[0, τ]`.
#[derive(Debug, Clone, Copy)]
pub struct ZeroExclusionCriterion;

/// Parses `zero-exclusion`; `None` for any other name.
pub fn parse(name: &str) -> Option<Result<Box<dyn Criterion>, String>> {
    (name == "zero-exclusion").then(|| Ok(Box::new(ZeroExclusionCriterion) as Box<dyn Criterion>))
}

const OBJECTIVE: &str = "largest delay the zero-exclusion certificate proves (a fraction of the exact margin, nominal loop)";

/// The PD law only: the reduction is of `s² + (Kp + Kv s)(L + B e^{−sτ})`.
fn refuse_integral(gains: &Gains) -> Result<(), AppError> {
    match gains.integral() {
        Some(ki) => Err(AppError::invalid(
            "ki",
            format!("{ki}: the zero-exclusion certificate is of the PD law without integral action; use bessel-legendre:N or exact"),
        )),
        None => Ok(()),
    }
}

/// The check's report: one condition (every cell's bound above its allowance) and, as the second
/// route, the exact margin the certified delay must not exceed.
fn report(c: &ZeroExclusionCertificate, exact: Option<f64>, seconds: f64) -> CheckReport {
    let closest = c.closest.map_or(f64::NAN, |p| p.sigma);
    let certificate = Certificate::new()
        .scalar_entry("omega_low", c.omega_low)
        .scalar_entry("omega_max", c.omega_max)
        .scalar_entry("cells", c.cells as f64)
        .scalar_entry("evaluations", c.evaluations as f64)
        .scalar_entry("closest_omega", c.closest.map(|p| p.omega))
        .scalar_entry("closest_theta", c.closest.map(|p| p.theta))
        .scalar_entry("closest_sigma", c.closest.map(|p| p.sigma))
        .scalar_entry("largest_allowance", c.largest_allowance)
        .scalar_entry("seconds", seconds)
        .text_entry("verdict", c.verdict.name());
    let condition = Condition {
        name: "sigma_min(e^{-j theta} I - Z(f(omega))) > bounds".into(),
        description: format!(
            "every one of {} frequency cells on ({:.3e}, {:.4}] rad/s, theta in [0, omega tau]: the sampled smallest singular value \
             exceeds the cell's Lipschitz bounds plus the roundoff allowance (max_eig: minus the smallest sampled value)",
            c.cells, c.omega_low, c.omega_max
        ),
        max_eig: -closest,
        requested_margin: c.largest_allowance,
        satisfied: c.certified,
    };
    let mut notes = vec![format!("Z is {} x {} ({} vehicles); verdict {}", c.informed, c.informed, c.vehicles, c.verdict)];
    match exact {
        Some(e) if c.certified && c.tau > e * (1.0 + crate::app::margin::CONTRADICTION_SLACK) => notes.push(format!(
            "CONTRADICTION: the certificate covers tau = {} above the exact margin {e:.9}: one of the two routes is wrong (please report it)",
            c.tau
        )),
        Some(e) => notes.push(format!("second route: the exact margin is {e:.9} s (ratio {:.6})", c.tau / e)),
        None => notes.push("second route: the exact analysis finds no destabilizing delay".into()),
    }
    if let (false, Some(p)) = (c.certified, c.closest) {
        notes.push(format!(
            "not excluded near omega = {:.6} rad/s, theta = {:.6} (sigma {:.3e}): a root may reach the axis there; not a proof of one",
            p.omega, p.theta, p.sigma
        ));
    }
    CheckReport {
        criterion: "zero-exclusion".into(),
        title: "Zero exclusion of the nominal loop's characteristic roots (m x m reduction)".into(),
        theorem: None,
        certified: c.certified,
        tau: c.tau,
        conditions: vec![condition],
        certificate,
        solver: None,
        covers: Some(ZERO_EXCLUSION_COVERS.into()),
        notes,
    }
}

/// The exact margin at (Kp, Kv) (`None`: stable for every delay): the search's upper bracket
/// and the check's second route, computed once for both.
fn exact_margin(graph: &Graph, kp: f64, kv: f64) -> Result<Option<f64>, AppError> {
    Ok(crate::delay::tracking_exact_margin(graph, kp, kv)?.max_tau())
}

/// The largest proved delay at (Kp, Kv) ([`ZeroExclusion::max_delay`] below the exact margin
/// `exact`).
fn max_delay(graph: &Graph, kp: f64, kv: f64, exact: Option<f64>) -> Result<Option<f64>, AppError> {
    let (upper, _) = upper_bracket(exact);
    Ok(ZeroExclusion::new(graph, kp, kv)?.max_delay(upper, &Default::default())?.tau)
}

/// The check at `tau` against a known exact margin.
fn check_against(graph: &Graph, gains: &Gains, tau: f64, exact: Option<f64>) -> Result<CheckReport, AppError> {
    refuse_integral(gains)?;
    let started = std::time::Instant::now();
    let certificate = ZeroExclusion::new(graph, gains.kp, gains.kv)?.certify(tau, &Default::default())?;
    Ok(report(&certificate, exact, started.elapsed().as_secs_f64()))
}

impl Criterion for ZeroExclusionCriterion {
    fn name(&self) -> String {
        "zero-exclusion".into()
    }
    fn label(&self) -> String {
        "the zero-exclusion certificate".into()
    }
    fn validate_tau(&self, tau: f64) -> Result<(), String> {
        if tau > 0.0 {
            Ok(())
        } else {
            Err(format!("{tau}: zero exclusion certifies a delay range [0, tau], tau > 0; use theorem1 at tau = 0"))
        }
    }
    fn check(&self, graph: &Graph, gains: &Gains, tau: f64) -> Result<CheckReport, AppError> {
        refuse_integral(gains)?;
        check_against(graph, gains, tau, exact_margin(graph, gains.kp, gains.kv)?)
    }
    fn objective_name(&self) -> &'static str {
        OBJECTIVE
    }
    fn objective(&self, graph: &Graph, kp: f64, kv: f64, _: &DesignRequest) -> Result<Option<f64>, AppError> {
        max_delay(graph, kp, kv, exact_margin(graph, kp, kv)?)
    }
    fn complete(&self, graph: &Graph, kp: f64, kv: f64, request: &DesignRequest) -> Result<Designed, AppError> {
        // Under a performance objective's constraint the gains were certified at the floor, which
        // may lie above the fractions of the exact margin tried: it is then tau*.
        let floor = request.certified_floor();
        let exact = exact_margin(graph, kp, kv)?;
        let mut tau_star = max_delay(graph, kp, kv, exact)?;
        if floor > 0.0 && tau_star.is_none_or(|t| t < floor) && self.certifies_at(graph, kp, kv, floor, request)? {
            tau_star = Some(floor);
        }
        let Some(tau_star) = tau_star else {
            return Err(AppError::Inconsistent(format!(
                "zero exclusion proved a delay at Kp = {kp}, Kv = {kv} during the search but not on re-evaluation"
            )));
        };
        let gains = Gains {
            note: Some(format!(
                "uuvlmi design --criterion zero-exclusion: zero exclusion proves the nominal loop (W~ = 0: target acceleration \
                 known or perfectly estimated) stable for every constant tau <= {tau_star:.9}"
            )),
            ..Gains::pd(kp, kv)
        };
        let certificate = check_against(graph, &gains, request.tau.min(tau_star), exact)?;
        let certified = request.tau <= tau_star && certificate.certified;
        Ok(Designed { gains, value: tau_star, certificate, certified })
    }
    fn default_methods(&self) -> Vec<Method> {
        vec![Method::Exact, Method::ZeroExclusion]
    }
    fn bound_method(&self) -> Option<Method> {
        Some(Method::ZeroExclusion)
    }
    /// One certificate at `tau`, not the search for the largest delay.
    fn certifies_at(&self, graph: &Graph, kp: f64, kv: f64, tau: f64, _: &DesignRequest) -> Result<bool, AppError> {
        Ok(ZeroExclusion::new(graph, kp, kv)?.certify(tau, &Default::default())?.certified)
    }
    fn simulated_loop(&self) -> (Law, Estimator) {
        // The certificate covers the nominal loop: law (29) with the target acceleration known.
        (Law::Theorem2, Estimator::Known)
    }
}
