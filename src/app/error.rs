//! The one error type of the application layer.

use crate::delay::DelayError;
use crate::lkf::LkfError;
use crate::model::GainsError;
use crate::model::GraphError;
use crate::paper::theorem1::Theorem1Error;
use crate::paper::theorem2::Theorem2Error;
use crate::search::DesignError;
use crate::sim::SimError;
use crate::varying::TvdError;

/// Why a job could not run. Input errors name the field (the CLI's flag, the Python keyword).
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    /// A request field is out of range or inconsistent with another.
    #[error("{field}: {message}")]
    Invalid {
        /// The field at fault: the command line's flag, the Python keyword.
        field: String,
        /// What is wrong with its value.
        message: String,
    },
    /// The graph file is unreadable, malformed or not a valid topology.
    #[error(transparent)]
    Graph(#[from] GraphError),
    /// The gains file is unreadable, malformed or out of range.
    #[error(transparent)]
    Gains(#[from] GainsError),
    /// Theorem 1 could not be checked (a bad input, or its SDP).
    #[error("Theorem 1: {0}")]
    Theorem1(#[from] Theorem1Error),
    /// Theorem 2 could not be checked or searched (a bad input, a size limit, or its SDP).
    #[error("Theorem 2: {0}")]
    Theorem2(#[from] Theorem2Error),
    /// A Bessel–Legendre certificate could not be computed (a bad input, or its SDP).
    #[error("Bessel-Legendre certificate: {0}")]
    Lkf(#[from] LkfError),
    /// A time-varying delay certificate could not be computed (a bad input, or its SDP).
    #[error("time-varying delay certificate: {0}")]
    TimeVarying(#[from] TvdError),
    /// The exact delay analysis could not run (a bad input, or a numerical failure).
    #[error("exact delay analysis: {0}")]
    Delay(#[from] DelayError),
    /// A simulation's input is malformed, or writing its outputs failed.
    #[error("simulation: {0}")]
    Sim(#[from] SimError),
    /// The gain search's settings are invalid (box, grid, tolerance).
    #[error("gain search: {0}")]
    Design(#[from] DesignError),
    /// An SDP could not be built, solved or exported; never an input error.
    #[error("SDP: {0}")]
    Sdp(#[from] lmi::LmiError),
    /// A campaign is refused (its spec, a point, the job count) or its results folder failed.
    #[error(transparent)]
    Campaign(#[from] crate::campaign::CampaignError),
    /// A computation disagreed with itself (e.g. a point certified during a search but not on
    /// re-evaluation); never an input error.
    #[error("{0}")]
    Inconsistent(String),
}

impl AppError {
    /// An [`AppError::Invalid`] naming `field`.
    pub fn invalid(field: &str, message: impl Into<String>) -> Self {
        AppError::Invalid { field: field.to_string(), message: message.into() }
    }

    /// Whether the caller's input is at fault (bad or inconsistent values: Python's
    /// `ValueError`) rather than a solver or numerical failure. Every variant is classified
    /// here, so a new one must be.
    pub fn is_input_error(&self) -> bool {
        use crate::lkf::LkfError as L;
        match self {
            AppError::Invalid { .. } | AppError::Graph(_) | AppError::Gains(_) | AppError::Design(_) => true,
            AppError::Theorem1(t) => !matches!(t, Theorem1Error::Lmi(_)),
            AppError::Theorem2(t) => !matches!(t, Theorem2Error::Model(_)),
            AppError::Lkf(l) => matches!(l, L::InvalidDelay(_) | L::InvalidMargin(_) | L::InvalidTolerance(_)),
            AppError::TimeVarying(t) => !matches!(t, TvdError::Lkf(_) | TvdError::Lmi(_)),
            AppError::Delay(d) => !matches!(d, DelayError::Eigen(_) | DelayError::InconsistentCrossings { .. }),
            AppError::Sim(s) => matches!(s, SimError::Input(_)),
            AppError::Campaign(c) => c.is_input_error(),
            AppError::Sdp(_) | AppError::Inconsistent(_) => false,
        }
    }
}

/// Checks that `value` is finite and at least `min` (`strict`: greater than).
pub(crate) fn require(field: &str, value: f64, min: f64, strict: bool) -> Result<f64, AppError> {
    let ok = value.is_finite() && if strict { value > min } else { value >= min };
    if ok {
        Ok(value)
    } else {
        Err(AppError::invalid(
            field,
            format!("{} must be finite and {} {min}", crate::report::number(value), if strict { ">" } else { ">=" }),
        ))
    }
}

/// An error naming `ki` when the gains have integral action and `job`'s certificate is of the
/// paper's law without it (the jobs that cover it: `margin --methods exact,bessel-legendre,envelope`,
/// `check --criterion bessel-legendre[:N]` or `envelope`, `simulate`).
pub(crate) fn refuse_integral(gains: &crate::Gains, job: &str) -> Result<(), AppError> {
    refuse_ki(gains.integral().unwrap_or(0.0), job)
}

/// [`refuse_integral`] for a request that carries `ki` itself (0 = none).
pub(crate) fn refuse_ki(ki: f64, job: &str) -> Result<(), AppError> {
    match ki > 0.0 {
        true => Err(AppError::invalid(
            "ki",
            format!("{ki}: {job} is computed for the law without integral action; margin and check --criterion bessel-legendre or envelope cover it"),
        )),
        false => Ok(()),
    }
}
