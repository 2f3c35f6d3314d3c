//! uuvlmi: LMI certificates, exact delay margins, gain design and closed-loop simulation for
//! consensus-based target tracking by a team of underwater vehicles over an undirected graph.
//!
//! See `ARCHITECTURE.md` for the data flow and the code map.

pub mod adaptive;
pub mod app;
pub mod balance;
pub mod closed_loop;
pub mod decay_certificate;
pub mod delay;
pub mod design;
pub mod dwell;
pub mod falsify;
pub mod falsify_switching;
pub mod gains;
pub mod graph;
pub mod json;
pub mod l2_certificate;
pub mod lkf;
pub mod lkf_windows;
pub mod render;
pub mod report;
pub mod sim;
pub mod theorem1;
pub mod theorem2;
pub mod tvd;
pub mod tvd_set;

pub use gains::Gains;
pub use graph::Graph;
