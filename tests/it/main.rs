//! The integration tests of `uuvlmi`, in one test binary (one link of the crate and its
//! dependencies instead of one per test file). Each module below was a file `tests/<module>.rs`;
//! `common` and `lkf_common` are the fixtures they share, reached as `crate::common`. A new test
//! file belongs here as a module too: a file `tests/*.rs` would be a binary of its own.

mod common;
mod lkf_common;

mod adaptive;
mod adaptive_design;
mod adaptive_symmetry;
mod app_layer;
mod architecture;
mod cli_check;
mod cli_design;
mod cli_margin;
mod cli_sdp;
mod delay_cli;
mod delay_exact;
mod delay_tracking;
mod examples_parse;
mod hostile_inputs;
mod input_fuzz;
mod lkf_balance;
mod lkf_cli;
mod lkf_design_cli;
mod lkf_hierarchy;
mod lkf_margin_cli;
mod lkf_tracking;
mod lkf_windows;
mod margin_invariant;
mod paper_gains;
mod performance;
mod sim_channel;
mod sim_linear;
mod sim_linear_dde;
mod sim_paper;
mod sim_stiff;
mod size_limits;
mod switching;
mod switching_active_set;
mod system_performance;
mod theorem1_routes;
mod theorem2_check;
mod theorem2_margin;
mod tvd;
