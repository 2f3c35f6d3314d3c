//! Certificates when the delay or the topology changes in time: time-varying and interval
//! delays (and sampled, lost packets as a sawtooth delay), one functional for a set of
//! topologies under arbitrary switching, and switching with an average dwell time.

mod dwell;
mod set;
mod small_delay;
mod tvd;

pub(crate) use crate::lkf::DelayRoute;
pub use dwell::{dwell_problem, min_dwell_time, DwellPoint, DwellSettings, DwellTime};

pub(crate) use set::max_set_range_end_above;
pub use set::{check_set, max_set_range_end, ActiveSet, SetOutcome};
pub use small_delay::{certified_decay_rate_at, check_constant_delay, ConstantDelayCheck};
pub(crate) use small_delay::{is_small_delay, l2_gain_at, SMALL_DELAY};
pub use tvd::{
    check_common, check_time_varying, max_certified_range_end, max_common_range_end_warm, time_varying_hierarchy, tracking_all_outputs,
    tvd_problem_common, DelayRange, MaxRangeEnd, RateBound, SampledQuantity, SampledSearch, TimeVaryingReport, TvdCheck, TvdError,
    TvdSettings,
};
pub(crate) use tvd::{max_certified_sample_period, max_certified_sampled_delay, tvd_problem_subset, upper_bracket, MAX_ORDER};
