//! What the user describes: the communication topology (`Graph`, the paper's Assumptions 1–2),
//! the controller gains (`Gains`), the consensus tracking loop's matrices built from both, and
//! the JSON reading that names the offending field.

mod closed_loop;
mod gains;
mod graph;
pub(crate) mod json;

pub(crate) use closed_loop::{closed_loop, feedback};
pub use gains::{Gains, GainsError, DEFAULT_PHI_SQ_MAX};
pub use graph::{Graph, GraphError};
