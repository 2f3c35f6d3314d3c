//! Certificates when the delay or the topology changes in time: time-varying and interval
//! delays (and sampled, lost packets as a sawtooth delay), one functional for a set of
//! topologies under arbitrary switching, and switching with an average dwell time.

mod dwell;
mod set;
mod small_delay;
mod tvd;

pub use crate::lkf::DelayRoute;
pub use dwell::{dwell_problem, min_dwell_time, DwellSettings, DwellTime};
pub use set::{check_set, max_set_range_end, max_set_range_end_above, ActiveSet, SetOutcome};
pub use small_delay::{
    certified_decay_rate_at, check_constant_delay, is_small_delay, l2_gain_at, rate_scale, ConstantDelayCheck, SMALL_DELAY,
};
pub use tvd::{
    check_common, check_time_varying, integral_rates, max_certified_range_end, max_certified_sample_period, max_certified_sampled_delay,
    max_common_range_end_warm, segment_coefficients, shifted_legendre, time_varying_hierarchy, tracking_all_outputs, tvd_problem_common,
    tvd_problem_subset, upper_bracket, DelayRange, IntegralRates, MaxRangeEnd, RateBound, SampledSearch, TimeVaryingReport, TvdError,
    TvdSettings, MAX_ORDER,
};
