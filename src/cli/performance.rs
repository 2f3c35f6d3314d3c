//! `uuvlmi performance --graph G.json --gains F.json --tau T [--effort-weight B] [--json]`: how
//! fast (decay rate) and how accurately (L2 gain from the acceleration mismatch to the position
//! errors and B times the feedback acceleration) the nominal loop tracks at the delay T
//! ([`uuvlmi::app::performance`] documents the JSON keys).
//!
//! Exit 0 when the loop is exponentially stable at T, 1 when it is not (the rightmost root is
//! printed), 2 on errors.

use std::path::PathBuf;

use uuvlmi::app::performance::{performance, PerformanceRequest, DEFAULT_PERFORMANCE_ORDER};
use uuvlmi::{Gains, Graph};

use super::Outcome;

#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// Graph JSON (adjacency, informed).
    #[arg(long)]
    pub graph: PathBuf,
    /// Gains JSON (kp, kv are used).
    #[arg(long)]
    pub gains: PathBuf,
    /// The communication (detection) delay tau [s], >= 0.
    #[arg(long, allow_negative_numbers = true)]
    pub tau: f64,
    /// Weight beta >= 0 of the feedback acceleration u in the output [E_p; beta u] (0: positions only).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub effort_weight: f64,
    /// Bessel-Legendre order of the certificates (0..3; 2 is within 1e-3 of the exact values here).
    #[arg(long, default_value_t = DEFAULT_PERFORMANCE_ORDER as u8, value_parser = clap::value_parser!(u8).range(0..=3))]
    pub order: u8,
    /// Also write every SDP solved (the certificates' LMIs) as DIR/NNNN-<label>.dat-s (SDPA sparse
    /// format), to re-solve with any SDP solver or `uuvlmi sdp --file`.
    #[arg(long, value_name = "DIR")]
    pub export_sdpa: Option<PathBuf>,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

pub(crate) fn run(args: &Args) -> anyhow::Result<Outcome> {
    let graph = Graph::from_path(&args.graph)?;
    let gains = Gains::from_path(&args.gains)?;
    let mut request =
        PerformanceRequest::new(graph, gains, args.tau, args.effort_weight, Some(args.order as usize)).map_err(super::flag_error)?;
    request.export_sdpa = args.export_sdpa.clone();
    let mut outcome = performance(&request)?;
    outcome.graph = Some(args.graph.display().to_string());
    super::emit(&outcome, args.json)?;
    Ok(Outcome::from_bool(outcome.stable))
}
