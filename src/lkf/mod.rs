//! Lyapunov–Krasovskii certificates of the constant-delay loop beyond the paper: the
//! Bessel–Legendre hierarchy for `ẋ = A x + A_d x(t − h)` (its LMIs, the verified check, the
//! largest certified delay), balancing before the LMIs are built, the certificate in every
//! stability window, and the certified decay rate and L2 gain at a delay.

mod balance;
mod decay;
mod functional;
mod l2;
mod windows;

/// The cap on one search's bisection steps (shared by every search: [`crate::search`]).
pub use crate::search::MAX_BISECTIONS;
pub use balance::{balance_pair, Balancing, TimeScale};
pub use decay::{certified_decay_rate, certified_decay_rate_of, check_decay_rate, CertifiedDecay, DECAY_REL_TOL};
pub(crate) use decay::{decay_search, shifted};
pub use functional::{
    add_bessel_legendre, check_bessel_legendre, check_report, hierarchy, hierarchy_with_margin, legendre_derivative_coefficients,
    max_certified_delay, max_certified_delay_above, max_certified_delay_in, tracking_check, tracking_hierarchy, tracking_max_delay,
    tracking_max_delay_above, tracking_upper_bracket, BracketKind, DelayRoute, LkfCheck, LkfError, LkfSettings, LkfSystem, MaxDelay,
    OrderReport, Selectors, UpperBracket, MIN_RELATIVE_DELAY, TRACKING_MAX_N,
};
pub(crate) use functional::{append_integrator, grow};
pub use l2::{certified_l2_gain, certified_l2_gain_of_system, CertifiedL2, L2_MARGIN};
pub(crate) use l2::{widen, widen_with};
pub use windows::{has_windows_beyond_first, window_brackets, window_hierarchy, WindowCertificate, WindowReport};
