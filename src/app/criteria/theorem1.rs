//! Theorem 1 (no delay): `P = P0 ⊗ I ≻ 0`, `PE + EᵀP ≺ 0` ([`crate::paper::theorem1`]).

use crate::app::criterion::{Criterion, Designed};
use crate::app::design::DesignRequest;
use crate::app::AppError;
use crate::paper::theorem1;
use crate::report::CheckReport;
use crate::sim::{Estimator, Law};
use crate::{Gains, Graph};

/// Theorem 1 (`theorem1`): the loop without delay, τ = 0 only.
#[derive(Debug, Clone, Copy)]
pub struct Theorem1;

/// Parses `theorem1`; `None` for any other name.
pub fn parse(name: &str) -> Option<Result<Box<dyn Criterion>, String>> {
    (name == "theorem1").then(|| Ok(Box::new(Theorem1) as Box<dyn Criterion>))
}

impl Criterion for Theorem1 {
    fn name(&self) -> String {
        "theorem1".into()
    }
    fn label(&self) -> String {
        "Theorem 1".into()
    }
    fn validate_tau(&self, tau: f64) -> Result<(), String> {
        if tau == 0.0 {
            Ok(())
        } else {
            Err(format!("{tau}: Theorem 1 has no delay (tau = 0); use theorem2 or bessel-legendre for tau > 0"))
        }
    }
    fn check(&self, graph: &Graph, gains: &Gains, _tau: f64) -> Result<CheckReport, AppError> {
        Ok(theorem1::check(graph, gains)?)
    }
    fn objective_name(&self) -> &'static str {
        "Theorem 1 margin t (P0 <= I, P > tI, PE + E'P < -tI)"
    }
    fn objective(&self, graph: &Graph, kp: f64, kv: f64, _: &DesignRequest) -> Result<Option<f64>, AppError> {
        let w = theorem1::search_weights(graph, kp, kv, &theorem1::WeightSearchSettings::default())?;
        Ok(if w.lmi_certified { w.margin } else { None })
    }
    fn complete(&self, graph: &Graph, kp: f64, kv: f64, _: &DesignRequest) -> Result<Designed, AppError> {
        let w = theorem1::search_weights(graph, kp, kv, &theorem1::WeightSearchSettings::default())?;
        let (k1, k2, k3) = w.weights();
        let margin = w.margin.unwrap_or(f64::NAN);
        let gains = Gains {
            k1: Some(k1),
            k2: Some(k2),
            k3: Some(k3),
            note: Some(format!(
                "uuvlmi design --criterion theorem1: Theorem 1 margin t = {margin:.6e} (P0 = [[k3,k2],[k2,k1]] <= I); \
                 any common positive multiple of (k1, k2, k3) certifies as well"
            )),
            ..Gains::pd(kp, kv)
        };
        let certificate = theorem1::check(graph, &gains)?;
        let certified = certificate.certified;
        Ok(Designed { gains, value: margin, certificate, certified })
    }
    fn value_name(&self) -> &'static str {
        "margin t"
    }
    fn simulated_loop(&self) -> (Law, Estimator) {
        (Law::Theorem1, Estimator::Adaptive)
    }
}
