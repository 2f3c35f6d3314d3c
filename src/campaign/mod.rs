//! Campaigns: sweeps of one job over many cases. What exists so far is the first axis a fleet
//! sweep needs, every topology of a small team up to isomorphism ([`connected_topologies`]);
//! the campaign description, its local runner and its Parquet results are still to come.

mod topologies;

pub use topologies::{connected_topologies, count_graphs, TopologyError, MAX_ENUMERATED_VEHICLES};
