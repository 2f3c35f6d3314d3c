//! `uuvlmi check`: certify gains on a graph with one criterion.

use std::path::PathBuf;

use anyhow::Context;
use uuvlmi::app::check::{check, CheckRequest};
use uuvlmi::{Gains, Graph};

use super::Outcome;

const ABOUT: &str = "\
Certify gains on a communication graph with one criterion: the paper's Theorem 1 (no delay),
Theorem 2 (delay tau), or the Bessel-Legendre functional of order N (delay tau).

Theorem 1 (tau = 0): control law (7) and update law (13) are stable if
  P = [[k3,k2],[k2,k1]] (x) I_n > 0  and  P E + E'P < 0,  E = [[0, I],[-Kp H, -Kv H]],
with H = L + B. With k1, k2, k3 in the gains file they are checked by eigenvalues (no solver);
without them they are searched by an SDP (P0 normalized by P0 <= I, maximizing the margin) and
the certificate is re-checked by eigenvalues of the rebuilt 2n x 2n matrices. k1 and k2 are also
the update-law gains.

Theorem 2 (tau > 0): conditions C1-C3 for control law (29) and update law (37), with r, rho1,
rho2 and phi_sq_max from the gains file (searched when absent).

bessel-legendre[:N] (tau > 0, N = 0..3, default 2): the Lyapunov-Krasovskii functional of order
N on the nominal loop (W~ = 0), solved and verified at tau; only kp, kv of the gains file are used
(so it checks the file `design` writes). At most 12 vehicles.

zero-exclusion (tau > 0): no characteristic root of the nominal loop (W~ = 0) reaches the
imaginary axis for any delay in [0, tau], proved on the m x m reduction (m informed vehicles) by
smallest singular values over frequency cells with explicit Lipschitz bounds; no solver, for
fleets of hundreds (docs/scale.md). The exact margin is reported beside it as the second route.

envelope[:N] (N = 0..2, default 1): the adaptive loop on the real vehicle: the scenario (--scenario,
required) states the model error (\"uncertainty\": {\"all\": 0.2} or per coefficient), the current
(\"current_max\" in m/s, \"current_rate_max\" in m/s^2 for one that changes) and the thrust limits (\"thrust_limit\", else the vehicle file's thrust_max);
certified when an envelope of speed, yaw rate and commanded acceleration exists in which the
residual of the real vehicle keeps the loop inside it, from the scenario's initial state, with the
commanded thrust within its limits. Not certified names the constraint that fails (delay,
residual, heading, envelope, thrust). Graph, gains and tau default to the scenario's
(docs/robustness.md).

adaptive[:N] (tau > 0, N = 0..2, default 1): the paper's adaptive loop (53) itself (law (29),
update law (37) with r, rho1, rho2 from the gains file), certified for every variation of the
basis phi(t) inside the box of its range, with a certified ultimate bound on every vehicle's
position and velocity error (lim sup, metres). The target model (basis, weights, initial velocity,
P') comes from --scenario (default: the default validation scenario, the paper's Example 2
target); --w-max W covers every weight vector of norm <= W instead (docs/adaptive.md).

Every condition is reported as the largest eigenvalue of its matrix in \"M < 0\" form: negative
means satisfied.";

const FILES: &str = "\
Files:
  --graph  {\"adjacency\": [[0,1,0],[1,0,1],[0,1,0]], \"informed\": [1,0,0]}
           symmetric nonnegative weights, zero diagonal, connected, some informed vehicle (b_i > 0)
  --gains  {\"kp\": 1.5, \"kv\": 4, \"k1\": 4, \"k2\": 1, \"k3\": 0.4}          (Theorem 1, check k's)
           {\"kp\": 1.5, \"kv\": 4}                                       (Theorem 1, search k's)
           {\"kp\": 1.5, \"kv\": 3, \"r\": 0.1, \"rho1\": 6, \"rho2\": 2, \"phi_sq_max\": 2}  (Theorem 2)
  Examples: examples/graphs/*.json, examples/gains/*.json

Exit codes:
  0  certified
  1  not certified (the report says which condition fails and by how much)
  2  input error (the message names the bad file or entry), solver error, or bad usage";

#[derive(Debug, clap::Args)]
#[command(about = "Certify given gains with Theorem 1, Theorem 2 or a Bessel-Legendre functional", long_about = ABOUT, after_help = FILES)]
pub(crate) struct Args {
    /// Graph JSON file (adjacency and informed vehicles); envelope: the scenario's by default.
    #[arg(long, value_name = "G.json", required_unless_present = "scenario")]
    pub graph: Option<PathBuf>,
    /// Gains JSON file; envelope: the scenario's by default.
    #[arg(long, value_name = "F.json", required_unless_present = "scenario")]
    pub gains: Option<PathBuf>,
    /// Criterion: theorem1, theorem2, bessel-legendre[:N], zero-exclusion, adaptive[:N], envelope[:N].
    #[arg(long, conflicts_with = "theorem", required_unless_present = "theorem")]
    pub criterion: Option<String>,
    /// Alias: --theorem 1 is --criterion theorem1, --theorem 2 is --criterion theorem2.
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=2))]
    pub theorem: Option<u8>,
    /// Delay tau in seconds: required by theorem2 and bessel-legendre; theorem1 is tau = 0.
    #[arg(long, value_name = "T", allow_negative_numbers = true)]
    pub tau: Option<f64>,
    /// Criterion adaptive: the target model from this scenario (default: Example 2's target);
    /// envelope (required): the vehicles, model error, current, thrust limits and initial state.
    #[arg(long, value_name = "S.json")]
    pub scenario: Option<PathBuf>,
    /// Criterion adaptive: certify every target whose weights have norm <= W on each axis.
    #[arg(long, value_name = "W", allow_negative_numbers = true)]
    pub w_max: Option<f64>,
    /// Criterion adaptive: order of the robust functional, 0..=2 (default 1; also adaptive:N).
    #[arg(long, value_name = "N")]
    pub order: Option<usize>,
    /// Also write every SDP solved as DIR/NNNN-<label>.dat-s (SDPA sparse format), to re-solve
    /// with any SDP solver or `uuvlmi sdp --file`.
    #[arg(long, value_name = "DIR")]
    pub export_sdpa: Option<PathBuf>,
    /// Print one JSON object (keys: criterion, theorem, certified, tau, conditions, certificate, solver, covers, notes).
    #[arg(long)]
    pub json: bool,
}

fn read_graph(args: &Args) -> anyhow::Result<Option<Graph>> {
    args.graph.as_ref().map(|p| Graph::from_path(p).with_context(|| format!("graph file {}", p.display()))).transpose()
}

fn read_gains(args: &Args) -> anyhow::Result<Option<Gains>> {
    args.gains.as_ref().map(|p| Gains::from_path(p).with_context(|| format!("gains file {}", p.display()))).transpose()
}

pub(crate) fn run(args: &Args) -> anyhow::Result<Outcome> {
    let criterion = match (&args.criterion, args.theorem) {
        (Some(c), _) => c.clone(),
        (None, Some(t)) => format!("theorem{t}"),
        (None, None) => anyhow::bail!("--criterion is required"),
    };
    if let Some(order) = criterion.trim().strip_prefix("envelope") {
        return run_envelope(args, order);
    }
    let graph = read_graph(args)?.context("--graph is required")?;
    let gains = read_gains(args)?.context("--gains is required")?;
    if let Some(order) = criterion.trim().strip_prefix("adaptive") {
        return run_adaptive(args, graph, gains, order);
    }
    if args.scenario.is_some() || args.w_max.is_some() || args.order.is_some() {
        anyhow::bail!("--scenario, --w-max and --order apply to --criterion adaptive only");
    }
    let mut request = CheckRequest::new(graph, gains, &criterion, args.tau).map_err(super::flag_error)?;
    request.export_sdpa = args.export_sdpa.clone();
    let report = check(&request)?;
    super::emit(&report, args.json)?;
    Ok(Outcome::from_bool(report.certified))
}

/// `--criterion adaptive[:N]`: the adaptive loop's own certificate and ultimate bound.
fn run_adaptive(args: &Args, graph: Graph, gains: Gains, suffix: &str) -> anyhow::Result<Outcome> {
    let order = uuvlmi::app::adaptive::order_of(suffix, args.order).map_err(super::flag_error)?;
    let tau = args.tau.context("--tau is required with --criterion adaptive (the detection delay in seconds)")?;
    let scenario = args.scenario.as_deref().map(uuvlmi::app::adaptive_design::read_scenario).transpose()?;
    let request =
        uuvlmi::app::adaptive::AdaptiveRequest::new(graph, &gains, tau, order, scenario.as_ref().map(|(s, d)| (s, d.clone())), args.w_max)
            .map_err(super::flag_error)?;
    let report = uuvlmi::app::adaptive::check_adaptive(&request)?;
    super::emit(&report, args.json)?;
    Ok(Outcome::from_bool(report.certified))
}

/// `--criterion envelope[:N]`: the operating-envelope certificate on the real vehicle.
fn run_envelope(args: &Args, suffix: &str) -> anyhow::Result<Outcome> {
    let order = uuvlmi::app::adaptive::order_of(suffix, args.order).map_err(super::flag_error)?;
    if args.w_max.is_some() {
        anyhow::bail!("--w-max applies to --criterion adaptive only (the envelope reads the target from --scenario)");
    }
    let path = args.scenario.as_deref().context("--scenario is required with --criterion envelope")?;
    let scenario = uuvlmi::app::adaptive_design::read_scenario(path)?;
    let request = uuvlmi::app::envelope::EnvelopeRequest::new(scenario, read_graph(args)?, read_gains(args)?, args.tau, order)
        .map_err(super::flag_error)?;
    let outcome = uuvlmi::app::envelope::check_envelope(&request)?;
    super::emit(&outcome, args.json)?;
    Ok(Outcome::from_bool(outcome.certificate.certified))
}
