//! The exact analysis (`uuvlmi::delay`): margins, windows, decay rate and L2 gain.

mod exact;
mod modal;
mod performance;
mod size_limits;
mod system_performance;
mod tracking;
mod zero_exclusion;
