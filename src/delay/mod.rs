//! The physical limit: exact delay margins of linear time-delay systems
//! (docs/derivations.md#exact-delay-margin).
//!
//! - [`DelaySystem`]: `ẋ = A x + A_d x(t − h)`, validated, with a JSON form.
//! - [`exact_delay_margin`]: every imaginary-axis crossing of the characteristic roots, the first
//!   crossing (the delay margin) and the delay intervals of stability (stability windows).
//! - [`tracking_delay_system`] / [`tracking_exact_margin`]: the nominal tracking loop (paper (31)
//!   and (33) with `W̃ = 0`), the second through the n×n reduction of the characteristic equation
//!   `det(s² I + (Kp + Kv s)(L + B e^{−sτ})) = 0`.
//! - [`tracking_decay_rate`] / [`tracking_l2_gain`]: the exact decay rate and L2 gain of the
//!   nominal loop at a fixed delay (rightmost roots refined on `T(s)`, and a frequency sweep with
//!   a proven bandwidth).
//! - [`rightmost_roots`]: an independent route, the characteristic roots by Chebyshev spectral
//!   discretization of the infinitesimal generator (Breda, Maset & Vermiglio 2005), used to
//!   cross-check the margin and the windows.
//!
//! These margins cover the nominal loop (`W̃ = 0`): any Lyapunov–Krasovskii certificate of it, and
//! Theorem 2's certified delay, must stay at or below them.

mod exact;
pub(crate) mod linalg;
mod performance;
mod spectral;
mod system;
mod tracking;

pub use exact::{
    exact_delay_margin, windows_text, Crossing, CrossingDirection, DelayMargin, DelayMarginReport, MarginKind, StabilityWindow, SweepStats,
};
pub use performance::{
    decay_rate, l2_gain, tracking_decay_rate, tracking_l2_gain, tracking_l2_gain_of_stable_loop, tracking_response, tracking_sensitivity,
    CharacteristicRoot, DecayRate, L2Gain, FEEDTHROUGH_SLACK, MAX_PERFORMANCE_STATES, MAX_PERFORMANCE_VEHICLES, ROOT_RESIDUAL,
};
pub use spectral::{rightmost_roots, spectral_abscissa};
pub use system::{DelaySystem, Io};
pub use tracking::{
    exact_margin_size_check, tracking_delay_system, tracking_exact_margin, tracking_exact_margin_checked, CrossingCheck, DENSE_CHECK_MAX_N,
    MAX_UNEQUAL_INFORMED,
};

/// Why a delay system or a margin computation was rejected.
#[derive(Debug, thiserror::Error)]
pub enum DelayError {
    #[error("cannot read delay-system file {path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("delay-system JSON is malformed: {0}")]
    Json(#[from] crate::model::json::JsonError),
    #[error("the delay system is empty: `a` has no rows")]
    EmptySystem,
    #[error("`{name}` row {row} has {len} entries, expected {expected} (rows must have equal length)")]
    RaggedRows { name: &'static str, row: usize, len: usize, expected: usize },
    #[error("`{name}` is not square: it is {rows}x{cols}")]
    NotSquare { name: &'static str, rows: usize, cols: usize },
    #[error("`a` is {a}x{a} but `ad` is {ad}x{ad}: both must have the same size")]
    SizeMismatch { a: usize, ad: usize },
    #[error("`{name}` is {rows}x{cols}, expected {expected}")]
    IoShape { name: &'static str, rows: usize, cols: usize, expected: String },
    #[error("`{given}` is given without `{missing}`: the L2 gain needs both b_w and c (d defaults to 0)")]
    IoMissing { missing: &'static str, given: &'static str },
    #[error("{name}[{i}][{j}] = {} is not a finite number of magnitude <= 1e6", crate::report::number(*.value))]
    NonFinite { name: &'static str, i: usize, j: usize, value: f64 },
    #[error("gain {name} = {value} must be finite and > 0 (the tracking loop needs Kp > 0, Kv > 0)")]
    InvalidGain { name: &'static str, value: f64 },
    #[error(
        "gain {name} = {} is too large for this graph: it puts {} into the closed loop ({name} times the largest \
         entry {} of L and B), above the 1e6 the exact analysis and the certificates accept; use {name} <= {}",
        crate::report::number(*.value), crate::report::number(*.entry), crate::report::number(*.graph_scale),
        crate::report::number(1e6 / *.graph_scale)
    )]
    GainTooLarge { name: &'static str, value: f64, entry: f64, graph_scale: f64 },
    #[error(
        "T(j{omega}) is singular to working precision: a root on the imaginary axis, or a loop so close to it \
         (e.g. a gain near 0) that its L2 gain is not finite in floating point"
    )]
    SingularOnAxis { omega: f64 },
    #[error(
        "the rightmost characteristic root has real part {} within the resolution {} of the axis: the L2 gain is not resolved",
        crate::report::number(*.abscissa), crate::report::number(*.resolution)
    )]
    RateNotResolved { abscissa: f64, resolution: f64 },
    #[error("delay tau = {0} must be finite and >= 0")]
    InvalidDelay(f64),
    #[error("the exact performance analysis takes at most {limit} vehicles (its discretized generator is dense), got {n}")]
    TooManyVehicles { n: usize, limit: usize },
    #[error(
        "tau = {tau:e} s is too long for the exact performance analysis of this loop: at most {longest:.4} s \
         (its Chebyshev discretization would need more than 160 nodes to resolve the roots that matter)"
    )]
    DelayTooLong { tau: f64, longest: f64 },
    #[error(
        "the exact performance analysis of a generic system takes at most {limit} states (its discretized generator is dense), got {n}"
    )]
    TooManyStates { n: usize, limit: usize },
    #[error(
        "h = {tau} is too long for the exact performance analysis of this system: its discretized generator \
         would be {size} square (at most {limit}); the nodes grow with h (||A|| + ||Ad||)"
    )]
    GeneratorTooLarge { size: usize, limit: usize, tau: f64 },
    #[error("effort weight beta = {0} must be finite and >= 0")]
    InvalidWeight(f64),
    #[error("spectral discretization needs at least 2 Chebyshev nodes, got {0}")]
    TooFewNodes(usize),
    #[error(
        "{informed} of the {n} vehicles are informed with unequal weights, above the limit {limit}: every \
         frequency of the sweep then costs a {informed}x{informed} complex eigenvalue problem (measured: 100 informed took \
         11 s, 300 did not finish in 120 s); give fewer vehicles a nonzero weight, or every vehicle the same one"
    )]
    TooManyInformed { informed: usize, n: usize, limit: usize },
    #[error("eigenvalue computation did not converge ({0})")]
    Eigen(String),
    #[error(
        "the crossings found are inconsistent: the count of unstable roots would become negative at \
         tau = {tau}; a crossing was missed or misclassified (please report this system)"
    )]
    InconsistentCrossings { tau: f64 },
}
