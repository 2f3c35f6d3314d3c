//! `uuvlmi margin --graph G.json --gains F.json [--methods exact,zero-exclusion,theorem2,bessel-legendre]
//! [--order N] [--mu M|unknown [--tau-min T1]] [--scenario S.json] [--sample-period TS --max-drops D | --tau T
//! --max-drops D] [--json]`: the largest tolerable delay for the gains' Kp, Kv, by every requested
//! bound side by side, and for time-varying delays and sampled measurements when asked ([`uuvlmi::app::margin`] documents the JSON keys).
//!
//! Exit 0 when every requested bound was computed, 1 when a bound certifies no τ > 0 (Theorem 2
//! infeasible for every τ, or the nominal loop unstable at τ = 0), 2 on errors.

use std::path::PathBuf;

use uuvlmi::app::margin::{margin, MarginRequest};
use uuvlmi::app::switching::{read_graph_set, switching, SwitchingRequest, DEFAULT_SET_ORDER};
use uuvlmi::app::time_varying::SamplingSpec;
use uuvlmi::{Gains, Graph};

use super::Outcome;

#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// Graph JSON (adjacency, informed).
    #[arg(long, required_unless_present = "graphs", conflicts_with = "graphs")]
    pub graph: Option<PathBuf>,
    /// A set of graphs, `{"graphs": [graph or file, ...]}`: the largest delay certified for
    /// arbitrary switching among them with the same gains (one functional for all; delays as
    /// --mu/--tau-min say, default constant), below the smallest exact margin (max_tau.switching);
    /// with --falsify also a search of switching signals for a counterexample.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["methods", "sample_period", "max_drops"])]
    pub graphs: Option<PathBuf>,
    /// With --graphs: also the smallest certified average dwell time at this constant delay
    /// [s] (one functional per graph, decay rate alpha and jump factor mu between them:
    /// tau_a > ln(mu)/(2 alpha); dwell_time in the JSON).
    #[arg(long, value_name = "TAU", allow_negative_numbers = true, requires = "graphs")]
    pub dwell_at: Option<f64>,
    /// Gains JSON (kp, kv; phi_sq_max and r are used for what C3 needs of rho1).
    #[arg(long)]
    pub gains: PathBuf,
    /// Comma-separated bounds to compute (default: exact, zero-exclusion, theorem2,
    /// bessel-legendre, less those past their size limits). Known: exact, zero-exclusion (no root
    /// on the axis for any delay up to a fraction of the exact margin, on the m x m reduction: for
    /// fleets of hundreds), theorem2, bessel-legendre, adaptive (the adaptive loop (53) itself, robust in phi(t); needs
    /// r, rho1, rho2 in the gains file; order min(--order, 2)), envelope (the operating-envelope
    /// certificate on the real vehicle of --scenario: the largest delay at which it holds from the
    /// scenario's initial state, max_tau.envelope; order min(--order, 2), default 1).
    #[arg(long, value_delimiter = ',')]
    pub methods: Option<Vec<String>>,
    /// With --methods ...,envelope: the scenario stating the vehicles, model error
    /// (uncertainty), current (current_max, current_rate_max), thrust limits and initial state (its graph and gains
    /// are replaced by --graph and --gains).
    #[arg(long, value_name = "S.json", conflicts_with = "graphs")]
    pub scenario: Option<PathBuf>,
    /// Highest order of the Bessel-Legendre hierarchy, orders 0..=N reported (default 3; 1 with --graphs).
    #[arg(long, value_parser = clap::value_parser!(u8).range(0..=3))]
    pub order: Option<u8>,
    #[command(flatten)]
    pub variation: super::variation::VariationArgs,
    /// Sampled measurements: packets every TS seconds, each delayed, up to --max-drops lost in a
    /// row and the last one held; reports the largest certified transport delay (max_tau.sampled).
    #[arg(long, value_name = "TS", allow_negative_numbers = true)]
    pub sample_period: Option<f64>,
    /// Consecutive packets that may be lost (with --sample-period, or with --tau to get the largest
    /// certified sampling period, max_sample_period).
    #[arg(long, value_name = "D")]
    pub max_drops: Option<u32>,
    /// The transport delay for which --max-drops reports the largest certified sampling period [s].
    #[arg(long, allow_negative_numbers = true, requires = "max_drops")]
    pub tau: Option<f64>,
    /// Also write every SDP solved as DIR/NNNN-<label>.dat-s (SDPA sparse format), to re-solve
    /// with any SDP solver or `uuvlmi sdp --file`.
    #[arg(long, value_name = "DIR")]
    pub export_sdpa: Option<PathBuf>,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

pub(crate) fn run(args: &Args) -> anyhow::Result<Outcome> {
    if args.graphs.is_none() && args.dwell_at.is_some() {
        anyhow::bail!("--dwell-at: applies with --graphs only (the dwell time of switching among a set of graphs)");
    }
    let gains = Gains::from_path(&args.gains)?;
    if let Some(set) = &args.graphs {
        let variation = args.variation.spec_for_set()?;
        let (graphs, order) = (read_graph_set(set).map_err(super::flag_error)?, args.order.map_or(DEFAULT_SET_ORDER, usize::from));
        let mut request = SwitchingRequest::new(graphs, gains, order, variation)
            .map_err(super::flag_error)?
            .with_dwell_at(args.dwell_at)
            .map_err(super::flag_error)?;
        request.falsify = args.variation.falsify;
        let outcome = switching(&request)?;
        super::emit(&outcome, args.json)?;
        return Ok(Outcome::from_bool(outcome.certified()));
    }
    let variation = args.variation.spec()?;
    let graph_path = args.graph.as_ref().expect("clap: --graph or --graphs");
    let graph = Graph::from_path(graph_path)?;
    let sampling = (args.sample_period.is_some() || args.max_drops.is_some())
        .then(|| SamplingSpec::new(args.sample_period, args.tau, args.max_drops.unwrap_or(0)))
        .transpose()
        .map_err(super::flag_error)?;
    let mut request = MarginRequest::new(graph, gains, args.methods.as_deref(), args.order.map(usize::from))
        .map_err(super::flag_error)?
        .with_scenario(args.scenario.as_deref().map(uuvlmi::app::adaptive_design::read_scenario).transpose()?)
        .map_err(super::flag_error)?
        .with_time_varying(variation)
        .with_sampling(sampling);
    request.falsify = args.variation.falsify;
    request.export_sdpa = args.export_sdpa.clone();
    let mut outcome = margin(&request)?;
    outcome.graph = Some(graph_path.display().to_string());
    super::emit(&outcome, args.json)?;
    Ok(Outcome::from_bool(outcome.bounds.all_certify()))
}
