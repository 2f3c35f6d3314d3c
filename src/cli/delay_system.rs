//! `uuvlmi delay-system --system S.json [--order N] [--tau h] [--mu M|unknown [--tau-min T1]] [--json]`:
//! the exact delay margin, every imaginary-axis crossing and the stability windows of a generic
//! `ẋ = A x + A_d x(t − h)`, with `--order` the Bessel–Legendre certificates of orders 0..N (in
//! every stability window when there is more than the first), or with `--tau h` the verdicts at
//! that one delay (with `--performance` its exact and certified decay rate and L2 gain there,
//! [`uuvlmi::app::system_performance`]), and with `--mu` the certificates for a delay varying in `[T1, τ2]`
//! ([`uuvlmi::app::delay_system`] documents the JSON keys).
//! Exit 0 when computed (and, with `--order`, when the highest order certifies some delay, or
//! with `--tau` that delay), 1 when `--order` was given and that was not certified, 2 on bad input.

use std::path::PathBuf;

use anyhow::Context;
use uuvlmi::app::delay_system::{delay_system, DelaySystemRequest};
use uuvlmi::app::system_performance::{system_performance, SystemPerformanceRequest};
use uuvlmi::app::DelaySystem;

use super::Outcome;

#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// JSON file `{"a": [[...]], "ad": [[...]]}` for x' = A x + Ad x(t-h).
    #[arg(long)]
    pub system: PathBuf,
    /// Also certify with the Bessel-Legendre LKF hierarchy of orders 0..=N (largest certified
    /// delay per order, by bisection below the exact margin).
    #[arg(long, value_parser = clap::value_parser!(u8).range(0..=3))]
    pub order: Option<u8>,
    /// Test only this delay h > 0 (needs --order or --performance): the exact verdict at h and
    /// the LKF LMI of each order at h, instead of the searches.
    #[arg(long, allow_negative_numbers = true)]
    pub tau: Option<f64>,
    /// With --tau H: the exact decay rate and L2 gain (w -> z, from b_w, c, d in the file) at H and
    /// their certificates of order --order (default 2), instead of the margin; exit 1 if unstable.
    #[arg(long, requires = "tau")]
    pub performance: bool,
    /// Margin eps of every LKF LMI (they are homogeneous, so eps only fixes the scale).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub lkf_margin: f64,
    /// Relative tolerance of the delay bisection, in [1e-12, 1).
    #[arg(long, default_value_t = 1e-4, allow_negative_numbers = true)]
    pub rel_tol: f64,
    /// Solve the LKF LMIs on the data as given instead of on balanced data (a diagonal
    /// similarity and the delay as time unit; certificates are verified on the given data
    /// either way).
    #[arg(long)]
    pub no_balance: bool,
    #[command(flatten)]
    pub variation: super::variation::VariationArgs,
    /// Also write every SDP solved as DIR/NNNN-<label>.dat-s (SDPA sparse format), to re-solve
    /// with any SDP solver or `uuvlmi sdp --file`.
    #[arg(long, value_name = "DIR")]
    pub export_sdpa: Option<PathBuf>,
    /// Print one JSON object on stdout instead of the human summary.
    #[arg(long)]
    pub json: bool,
}

pub(crate) fn run(args: &Args) -> anyhow::Result<Outcome> {
    let system = DelaySystem::from_path(&args.system)?;
    if args.performance {
        let mut request = SystemPerformanceRequest::new(system, args.tau, args.order.map(usize::from)).map_err(super::flag_error)?;
        request.export_sdpa = args.export_sdpa.clone();
        let mut outcome = system_performance(&request).with_context(|| format!("delay system {}", args.system.display()))?;
        outcome.source = Some(args.system.display().to_string());
        super::emit(&outcome, args.json)?;
        return Ok(Outcome::from_bool(outcome.stable));
    }
    let variation = args.variation.spec()?;
    let mut request = DelaySystemRequest::new(system, args.order.map(usize::from), Some(args.lkf_margin), Some(args.rel_tol))
        .map_err(super::flag_error)?
        .with_balance(!args.no_balance)
        .with_time_varying(variation)
        .with_tau(args.tau)
        .map_err(super::flag_error)?;
    request.export_sdpa = args.export_sdpa.clone();
    request.falsify = args.variation.falsify;
    let mut outcome = delay_system(&request).with_context(|| format!("delay system {}", args.system.display()))?;
    outcome.source = Some(args.system.display().to_string());
    super::emit(&outcome, args.json)?;
    Ok(Outcome::from_bool(outcome.succeeded()))
}
