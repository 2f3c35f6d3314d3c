//! `uuvlmi sdp --file F.dat-s [--json]`: solve one SDP in the SDPA sparse format and report what
//! is proved ([`uuvlmi::app::sdp`] documents the JSON keys).

use std::path::PathBuf;

use uuvlmi::app::sdp::{sdp, SdpRequest};

use super::Outcome;

const ABOUT: &str = "\
Solve one SDP given in the SDPA sparse format (.dat-s, as SDPLIB and every SDP solver write it),
in SDPA's convention:
  minimize c'x  subject to  X(x) = sum_i x_i F_i - F_0 >= 0     (diagonal blocks: X >= 0 entrywise)
  dual:  maximize tr(F_0 Y)  subject to  tr(F_i Y) = c_i,  Y >= 0.

The answer is checked independently of the solver, and each status claims only what is proved
(docs/sdplib.md):
  optimal             the returned x and Y, rebuilt from the file, are feasible to feas-tol
                      (smallest eigenvalues >= -feas-tol * scale, equality residual <= feas-tol *
                      (1 + max|c|)), the gap |c'x - tr(F_0 Y)| is at most gap-tol * (1 + |c'x| +
                      |tr(F_0 Y)|), AND an x with X(x) proved >= 0 (no tolerance) gives an upper
                      bound within the gap tolerance of tr(F_0 Y).
  primal_infeasible   a Farkas certificate proved without tolerances: no x at all.
  dual_infeasible     a ray proved without tolerances: no Y at all.
  enclosed            the optimum is proved (without tolerances) to lie in proved_enclosure.
  no_x_within_radius  a checked certificate excludes every x of norm below its radius, not every x.
  no_y_within_radius  a checked ray excludes every Y of trace below its radius, not every Y.
  epsilon_feasible    points pass the tolerance check, but no feasible x is proved at their value
                      (e.g. a problem with a duality gap): evidence, not a proof.
  unverified          nothing of the above; only the proved bounds given.";

const EXIT: &str = "\
Exit codes:
  0  optimal (verified, upper bound proved)
  1  any other status: infeasible (proved), enclosed, excluded within a radius, epsilon-feasible,
     or not verified
  2  bad file (the message names the line), solver error, or bad usage";

#[derive(Debug, clap::Args)]
#[command(about = "Solve an SDP in SDPA format (.dat-s) and verify the optimum independently", long_about = ABOUT, after_help = EXIT)]
pub(crate) struct Args {
    /// The SDPA sparse file.
    #[arg(long, value_name = "F.dat-s")]
    pub file: PathBuf,
    /// Relative feasibility tolerance of the check.
    #[arg(long, allow_negative_numbers = true)]
    pub feas_tol: Option<f64>,
    /// Relative duality-gap tolerance of the check.
    #[arg(long, allow_negative_numbers = true)]
    pub gap_tol: Option<f64>,
    /// Print one JSON object (keys: status, objective, verified, proved_enclosure, seconds, epsilon_upper_bound, epsilon_lower_bound, checks, certificate, tolerances, x).
    #[arg(long)]
    pub json: bool,
}

pub(crate) fn run(args: &Args) -> anyhow::Result<Outcome> {
    let request = SdpRequest::from_path(&args.file, args.feas_tol, args.gap_tol).map_err(super::flag_error)?;
    let outcome = sdp(&request)?;
    super::emit(&outcome, args.json)?;
    Ok(Outcome::from_bool(outcome.succeeded()))
}
