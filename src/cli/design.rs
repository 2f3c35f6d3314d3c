//! `uuvlmi design --graph G.json --tau T [--criterion theorem1|theorem2|bessel-legendre[:N]|zero-exclusion]
//! [--json] [--out F] [--validate]`: search Kp, Kv (and the certificate) for a graph and a
//! required delay ([`uuvlmi::app::design`] documents the search, the gains file and the JSON);
//! `--graphs SET` instead of `--graph`: one Kp, Kv for a set of graphs under arbitrary switching
//! ([`uuvlmi::app::switching_design`]).
//! Exit 0 when the requested τ is certified, 1 when it is not (with the best τ reached and
//! where), 2 on bad input.

use std::path::PathBuf;

use uuvlmi::app::adaptive_design::read_scenario;
use uuvlmi::app::design::{DesignObjective, DesignOptions, DesignRequest, SearchMode};
use uuvlmi::app::design_job::DesignJob;
use uuvlmi::app::switching::read_graph_set;
use uuvlmi::app::switching_design::{switching_design, SwitchingDesignRequest};
use uuvlmi::app::Progress;
use uuvlmi::Graph;

use super::Outcome;

fn parse_range(s: &str) -> Result<(f64, f64), String> {
    let (lo, hi) = s.split_once(':').ok_or_else(|| format!("`{s}`: expected LO:HI, e.g. 0.05:20"))?;
    let p = |x: &str| x.trim().parse::<f64>().map_err(|e| format!("`{x}`: {e}"));
    Ok((p(lo)?, p(hi)?))
}

#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// Graph JSON (adjacency, informed); default with --scenario: the scenario's graph.
    #[arg(long, required_unless_present_any = ["graphs", "scenario"], conflicts_with = "graphs")]
    pub graph: Option<PathBuf>,
    /// A set of graphs, `{"graphs": [graph or file, ...]}`: one Kp, Kv for all of them, maximizing
    /// the delay certified for arbitrary switching among them by one functional (order from
    /// --criterion bessel-legendre:N, default 1), re-checked as `margin --graphs` does.
    #[arg(long, value_name = "FILE")]
    pub graphs: Option<PathBuf>,
    /// Required detection delay tau [s] (>= 0; 0 selects Theorem 1 by default).
    #[arg(long, allow_negative_numbers = true)]
    pub tau: f64,
    /// Also write every SDP solved as DIR/NNNN-<label>.dat-s (SDPA sparse format), to re-solve
    /// with any SDP solver or `uuvlmi sdp --file`.
    #[arg(long, value_name = "DIR")]
    pub export_sdpa: Option<PathBuf>,
    /// What to maximize (default: theorem1 when tau = 0, else bessel-legendre:2, the strongest
    /// certificate offered, up to 12 vehicles and zero-exclusion above): theorem1, theorem2 (the
    /// paper's; covers the adaptive loop), bessel-legendre[:N] (N = 0..3, default 2; covers the
    /// nominal loop W~ = 0), zero-exclusion (the nominal loop, for fleets of hundreds).
    #[arg(long)]
    pub criterion: Option<String>,
    /// Search box of Kp, log-spaced grid, LO:HI.
    #[arg(long, value_parser = parse_range, default_value = "0.05:20")]
    pub kp_range: (f64, f64),
    /// Search box of Kv, LO:HI.
    #[arg(long, value_parser = parse_range, default_value = "0.05:20")]
    pub kv_range: (f64, f64),
    /// Grid points per axis of the coarse search (2..=200).
    #[arg(long, default_value_t = 12)]
    pub grid: usize,
    /// Nelder-Mead starts (best grid points, 1..=50).
    #[arg(long, default_value_t = 3)]
    pub starts: usize,
    /// Search method: screened (default for bessel-legendre: the exact margin screens the box,
    /// the LKF is solved only near its best points) or full (the criterion on the whole grid;
    /// the only method for theorem1, theorem2).
    #[arg(long, value_enum)]
    pub search: Option<SearchArg>,
    /// sup_t |phi(t)|^2 of the target basis (what C3 needs of rho1 scales with it).
    #[arg(long, default_value_t = uuvlmi::DEFAULT_PHI_SQ_MAX, allow_negative_numbers = true)]
    pub phi_sq_max: f64,
    /// rho1 = this factor x the smallest rho1 C3 admits at tau* (1 to 1000).
    #[arg(long, default_value_t = 1.1, allow_negative_numbers = true)]
    pub rho1_safety: f64,
    /// rho2 of the update law (any rho2 >= 0 satisfies C3).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub rho2: f64,
    /// Delay bounds reported for the designed gains, as in `margin --methods` (default:
    /// exact,theorem2, and bessel-legendre for that criterion).
    #[arg(long, value_delimiter = ',')]
    pub methods: Option<Vec<String>>,
    /// Write the designed gains file (for `check` and `simulate`) here, when the requested tau
    /// is certified.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// With --out: write the best gains found even when the requested tau is not certified.
    #[arg(long, requires = "out")]
    pub out_anyway: bool,
    /// Also simulate the designed gains on the default scenario (and measure l2/decay designs;
    /// with --objective robust: Monte-Carlo runs of the scenario, see --objective).
    #[arg(long)]
    pub validate: bool,
    /// l2 (default for tau > 0: minimize the L2 gain from the acceleration mismatch to [E_p; B u]
    /// at tau), decay (maximize the decay rate at tau), delay (the largest certified delay;
    /// default at tau = 0): l2 and decay keep the exact margin >= K tau (--delay-factor K).
    /// ultimate-bound: Kp, Kv, r, rho1, rho2 minimizing the adaptive loop's certified bound.
    /// robust (needs --scenario): Kp, Kv minimizing the envelope certificate's ultimate position
    /// bound on the scenario's real vehicles (model error, current, thrust limits), subject to
    /// the certificate holding from its initial state (check --criterion envelope's JSON, with
    /// gains; --validate adds a 32-run Monte-Carlo of the designed gains from the scenario's
    /// initial state and 16 runs from the boundary of the set of initial states it certifies).
    #[arg(long, value_parser = str::parse::<DesignObjective>)]
    pub objective: Option<DesignObjective>,
    /// ultimate-bound: the target model from this scenario (default: Example 2's target).
    /// robust: the vehicles, model error, current, thrust limits, initial state and update law.
    #[arg(long, value_name = "S.json")]
    pub scenario: Option<PathBuf>,
    /// ultimate-bound: cover every target whose weights have norm <= W on each axis.
    #[arg(long, value_name = "W", allow_negative_numbers = true)]
    pub w_max: Option<f64>,
    /// B >= 0 of the l2 objective's output [E_p; B u].
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub effort_weight: f64,
    /// K >= 1: l2 and decay designs must keep the exact delay margin >= K tau.
    #[arg(long, default_value_t = uuvlmi::app::design::DEFAULT_DELAY_FACTOR, allow_negative_numbers = true)]
    pub delay_factor: f64,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// `--search` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum SearchArg {
    /// Grid + Nelder-Mead on the criterion itself (every grid point costs the criterion).
    Full,
    /// Bessel-Legendre only: grid + Nelder-Mead on the exact delay margin (no solver), then the
    /// LKF at the best points and a compass search on it.
    Screened,
}

fn options(args: &Args) -> DesignOptions {
    DesignOptions {
        criterion: args.criterion.clone(),
        kp_range: args.kp_range,
        kv_range: args.kv_range,
        grid: args.grid,
        starts: args.starts,
        search: args.search.map(|s| match s {
            SearchArg::Full => SearchMode::Full,
            SearchArg::Screened => SearchMode::Screened,
        }),
        phi_sq_max: args.phi_sq_max,
        rho1_safety: args.rho1_safety,
        rho2: args.rho2,
        methods: args.methods.clone(),
        validate: args.validate,
        objective: args.objective,
        effort_weight: args.effort_weight,
        delay_factor: args.delay_factor,
        export_sdpa: args.export_sdpa.clone(),
    }
}

/// A progress bar for the search's events (`None` off a terminal or with --json), with the
/// number of LMI solves as its message.
fn progress(points: Option<u64>, json: bool) -> (SearchBar, impl Fn(Progress) + Sync) {
    let bar = match points {
        Some(points) => super::progress_bar(points, "grid {bar:40} {pos}/{len}, {msg} ({elapsed})", json),
        None => super::progress_bar(0, "searching {spinner} {msg} ({elapsed})", json),
    };
    let ticker = super::SolveTicker::start(bar.as_ref());
    let handle = bar.clone();
    let on_progress = move |p: Progress| {
        let Some(bar) = &handle else { return };
        match p {
            Progress::Grid { .. } | Progress::Refine => bar.inc(1),
            Progress::RefineStart { starts } => {
                if let Ok(style) = indicatif::ProgressStyle::with_template(&format!(
                    "refining {{spinner}} {{pos}} evaluations from {starts} starts, {{msg}} ({{elapsed}})"
                )) {
                    bar.set_style(style);
                }
            }
        }
    };
    (SearchBar { bar, ticker }, on_progress)
}

/// The search's bar and the thread that writes its message.
struct SearchBar {
    bar: Option<indicatif::ProgressBar>,
    ticker: super::SolveTicker,
}

impl SearchBar {
    fn finish(self) {
        drop(self.ticker);
        self.bar.iter().for_each(|b| b.finish_and_clear());
    }
}

/// Writes the gains file to --out when the design is certified (or --out-anyway).
fn write_gains(args: &Args, gains: Option<&uuvlmi::Gains>, certified: bool, notes: &mut Vec<String>) -> anyhow::Result<()> {
    Ok(uuvlmi::app::gains_file::write(gains, args.out.as_deref(), certified || args.out_anyway, notes)?)
}

fn run_set(args: &Args, set: &std::path::Path) -> anyhow::Result<Outcome> {
    let graphs = read_graph_set(set).map_err(super::flag_error)?;
    let request = SwitchingDesignRequest::new(graphs, args.tau, &options(args)).map_err(super::flag_error)?;
    let (bar, on_progress) = progress(Some((request.search.grid * request.search.grid) as u64), args.json);
    let mut outcome = switching_design(&request, &on_progress)?;
    bar.finish();
    outcome.graph_set = Some(set.display().to_string());
    write_gains(args, outcome.gains.as_ref(), outcome.certified, &mut outcome.notes)?;
    super::emit(&outcome, args.json)?;
    Ok(Outcome::from_bool(outcome.certified))
}

pub(crate) fn run(args: &Args) -> anyhow::Result<Outcome> {
    if let Some(set) = &args.graphs {
        return run_set(args, set);
    }
    let scenario = args.scenario.as_deref().map(read_scenario).transpose()?;
    let (graph, graph_name) = match (&args.graph, &scenario) {
        (Some(path), _) => (Graph::from_path(path)?, path.display().to_string()),
        (None, Some((s, source))) => (s.graph.clone(), format!("the graph of {source}")),
        (None, None) => anyhow::bail!("--graph is required (clap enforces --graph, --graphs or --scenario)"),
    };
    let request = DesignRequest::new(graph, args.tau, &options(args)).map_err(super::flag_error)?;
    let job = DesignJob::new(request, scenario, args.w_max).map_err(super::flag_error)?;
    let (bar, on_progress) = progress(job.grid_points(), args.json);
    let mut outcome = job.run(&on_progress)?;
    bar.finish();
    outcome.set_graph_name(graph_name);
    let certified = outcome.certified();
    let gains = outcome.gains().cloned();
    write_gains(args, gains.as_ref(), certified, outcome.notes_mut())?;
    super::emit(&outcome, args.json)?;
    Ok(Outcome::from_bool(certified))
}
