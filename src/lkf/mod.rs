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
pub use crate::search::MAX_BISECTIONS;
pub use balance::{balance_pair, Balancing, TimeScale};
pub use bessel_legendre::BesselLegendre;
pub(crate) use decay::{certified_decay_rate_of, decay_search, shifted};
pub use decay::{CertifiedDecay, DECAY_REL_TOL};
pub use functional::{
    add_bessel_legendre, check_report, legendre_derivative_coefficients, BracketKind, DelayRoute, LkfCheck, LkfError, LkfSettings,
    LkfSystem, MaxDelay, OrderReport, Selectors, UpperBracket, MIN_RELATIVE_DELAY, TRACKING_MAX_N,
};
pub(crate) use functional::{append_integrator, check_bessel_legendre, grow};
pub(crate) use l2::{widen, widen_with};
pub use l2::{CertifiedL2, L2_MARGIN};
pub use windows::{has_windows_beyond_first, window_brackets, window_hierarchy, WindowCertificate, WindowReport};
