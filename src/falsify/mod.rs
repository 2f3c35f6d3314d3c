//! Counterexample searches beside the certificates: delay profiles inside a certified range, and
//! switching signals among a certified set, under which the loop grows. They simulate; they
//! never solve an SDP.

mod delay_range;
mod switching;

pub use delay_range::{certificate_gap, falsify, CertificateGap, Falsification, FalsifySettings, Profile};

pub(crate) use delay_range::{first_divergence, growth_of, refine_best, run_grid};
pub(crate) use switching::switching_gap;
pub use switching::{falsify_switching, ScheduleSummary, SwitchingFalsification, SwitchingGap, DEFAULT_MIN_DWELL};
