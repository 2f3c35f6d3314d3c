//! Lyapunov–Krasovskii certificates of the constant-delay loop beyond the paper: the
//! Bessel–Legendre hierarchy for `ẋ = A x + A_d x(t − h)` (its LMIs, the verified check, the
//! largest certified delay), balancing before the LMIs are built, the certificate in every
//! stability window, and the certified decay rate and L2 gain at a delay.

mod balance;
mod bessel_legendre;
mod decay;
mod functional;
mod l2;
mod windows;

/// The cap on one search's bisection steps (shared by every search: [`crate::search`]).
pub(crate) use crate::search::MAX_BISECTIONS;
pub use balance::{balance_pair, Balancing, TimeScale};
pub use bessel_legendre::BesselLegendre;
pub(crate) use decay::{certified_decay_rate_of, decay_search, shifted};
pub use decay::{CertifiedDecay, DECAY_REL_TOL};

#[cfg(test)]
pub(crate) use functional::legendre_derivative_coefficients;
pub(crate) use functional::{
    add_bessel_legendre, append_integrator, check_bessel_legendre, check_report, grow, Selectors, MIN_RELATIVE_DELAY,
};
pub use functional::{
    BalancedSolve, BesselLegendreVars, BracketKind, DelayRoute, LkfCheck, LkfError, LkfSettings, LkfSystem, MaxDelay, OrderReport,
    UpperBracket, TRACKING_MAX_N,
};
pub use l2::CertifiedL2;
pub(crate) use l2::{widen, widen_with, L2_MARGIN};
pub(crate) use windows::has_windows_beyond_first;
pub use windows::{window_brackets, window_hierarchy, WindowBracket, WindowCertificate, WindowReport};
