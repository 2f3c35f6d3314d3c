//! Theorem 2 (delay τ): conditions C1–C3 for the adaptive loop (29)/(37) ([`crate::paper::theorem2`]).

use crate::app::criterion::{Criterion, Designed};
use crate::app::design::DesignRequest;
use crate::app::AppError;
use crate::paper::theorem2::{self, MaxDelayOptions};
use crate::report::CheckReport;
use crate::sim::{Estimator, Law};
use crate::{Gains, Graph};

/// Theorem 2 (`theorem2`): the adaptive loop (29)/(37) at a delay τ > 0.
#[derive(Debug, Clone, Copy)]
pub struct Theorem2;

/// Parses `theorem2`; `None` for any other name.
pub fn parse(name: &str) -> Option<Result<Box<dyn Criterion>, String>> {
    (name == "theorem2").then(|| Ok(Box::new(Theorem2) as Box<dyn Criterion>))
}

/// Theorem 2's r and ρ1 for gains whose largest certified delay is `tau_star` with C3 bound
/// `need` at τ*: `r = 1/τ*`, `ρ1 = safety × need` (C3 is strict), `ρ2` as requested.
pub fn update_law(tau_star: f64, need: f64, request: &DesignRequest) -> (f64, f64, f64) {
    (1.0 / tau_star, request.rho1_safety * need, request.rho2)
}

impl Criterion for Theorem2 {
    fn name(&self) -> String {
        "theorem2".into()
    }
    fn label(&self) -> String {
        "Theorem 2".into()
    }
    fn validate_tau(&self, tau: f64) -> Result<(), String> {
        if tau > 0.0 {
            Ok(())
        } else {
            Err(format!("{tau}: Theorem 2 needs a delay tau > 0; use theorem1 at tau = 0"))
        }
    }
    fn check(&self, graph: &Graph, gains: &Gains, tau: f64) -> Result<CheckReport, AppError> {
        Ok(theorem2::check(graph, gains, tau)?)
    }
    fn objective_name(&self) -> &'static str {
        "largest delay certified by Theorem 2 (C1-C2, one SDP, verified)"
    }
    fn objective(&self, graph: &Graph, kp: f64, kv: f64, request: &DesignRequest) -> Result<Option<f64>, AppError> {
        Ok(theorem2::max_delay(graph, kp, kv, request.phi_sq_max, &MaxDelayOptions::default())?.tau)
    }
    fn complete(&self, graph: &Graph, kp: f64, kv: f64, request: &DesignRequest) -> Result<Designed, AppError> {
        let m = theorem2::max_delay(graph, kp, kv, request.phi_sq_max, &MaxDelayOptions::default())?;
        let (Some(tau_star), Some(need)) = (m.tau, m.rho1_needed) else {
            return Err(AppError::Inconsistent(format!(
                "Theorem 2 certified a delay at Kp = {kp}, Kv = {kv} during the search but not on re-evaluation"
            )));
        };
        let (r, rho1, rho2) = update_law(tau_star, need, request);
        let gains = Gains {
            r: Some(r),
            rho1: Some(rho1),
            rho2: Some(rho2),
            phi_sq_max: Some(request.phi_sq_max),
            note: Some(format!(
                "uuvlmi design --criterion theorem2: Theorem 2 certifies every tau <= {tau_star:.9} for these gains \
                 (r = 1/tau*, rho1 = {} x the C3 bound (1 + tau* |P'N|^2) sup|phi|^2 = {need:.6} at tau*)",
                request.rho1_safety
            )),
            ..Gains::pd(kp, kv)
        };
        let certificate = theorem2::check(graph, &gains, request.tau.min(tau_star))?;
        let certified = request.tau <= tau_star && certificate.certified;
        Ok(Designed { gains, value: tau_star, certificate, certified })
    }
    fn bound_method(&self) -> Option<crate::app::margin::Method> {
        Some(crate::app::margin::Method::Theorem2)
    }
    fn simulated_loop(&self) -> (Law, Estimator) {
        (Law::Theorem2, Estimator::Adaptive)
    }
    fn conclusion(&self, designed: Option<&Designed>, tau: f64, evaluations: usize) -> String {
        match designed {
            Some(d) if d.certified => format!(
                "certified: Theorem 2 holds at tau = {} (and every tau <= {:.9}) with the gains file; re-checked from the file",
                crate::report::number(tau),
                d.value
            ),
            None => format!("NOT CERTIFIED: Theorem 2 certifies no tau > 0 for any gains evaluated in the box ({evaluations} evaluations)"),
            _ => crate::app::criterion::conclusion(&self.label(), designed, tau, evaluations),
        }
    }
}
