//! Certify given gains on a graph with one criterion at one delay (`uuvlmi check`).

use crate::app::criterion::{self, Criterion};
use crate::app::AppError;
use crate::report::CheckReport;
use crate::{Gains, Graph};

/// A validated check: the criterion is stated for this delay and the gains are in range.
#[derive(Debug)]
pub struct CheckRequest {
    /// The graph the gains are certified on.
    pub graph: Graph,
    /// The gains to certify (validated, in range).
    pub gains: Gains,
    /// The criterion that certifies them ([`criterion::parse`]).
    pub criterion: Box<dyn Criterion>,
    /// The delay (0 for Theorem 1).
    pub tau: f64,
    /// Write every SDP solved to this directory (SDPA format, `--export-sdpa`).
    pub export_sdpa: Option<std::path::PathBuf>,
}

impl CheckRequest {
    /// `criterion` by name (`theorem1`, `theorem2`, `bessel-legendre[:N]`); `tau` is required
    /// by the delay criteria and must be absent or 0 for Theorem 1.
    pub fn new(graph: Graph, gains: Gains, criterion: &str, tau: Option<f64>) -> Result<Self, AppError> {
        let criterion = criterion::parse(criterion).map_err(|e| AppError::invalid("criterion", e))?;
        gains.validate()?;
        if let (Some(ki), false) = (gains.integral(), criterion.certifies_integral_action()) {
            return Err(AppError::invalid(
                "ki",
                format!(
                    "{ki}: {}'s certificate is of the law without integral action; criteria for it: bessel-legendre[:N], envelope",
                    criterion.name()
                ),
            ));
        }
        let tau = match tau {
            Some(t) => t,
            None if criterion.validate_tau(0.0).is_ok() => 0.0,
            None => {
                return Err(AppError::invalid(
                    "tau",
                    format!("required with criterion {} (the detection delay in seconds)", criterion.name()),
                ))
            }
        };
        if !tau.is_finite() {
            return Err(AppError::invalid("tau", format!("{tau} must be finite")));
        }
        criterion.validate_tau(tau).map_err(|e| AppError::invalid("tau", e))?;
        Ok(CheckRequest { graph, gains, criterion, tau, export_sdpa: None })
    }
}

/// Certifies the gains; `certified` is true only when the independent check passed.
pub fn check(request: &CheckRequest) -> Result<CheckReport, AppError> {
    let _export = crate::app::export::export_scope(request.export_sdpa.as_deref(), &format!("check-{}", request.criterion.name()))?;
    request.criterion.check(&request.graph, &request.gains, request.tau)
}
