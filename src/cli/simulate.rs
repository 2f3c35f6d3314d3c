//! `uuvlmi simulate --scenario S.json --out DIR [--json] [--no-figures]`: runs one closed-loop
//! scenario and writes `trajectory.csv`, `summary.json` and the SVG figures into DIR.
//! Exit 0 when the verdict is "converged" or "bounded", 1 when "diverged", 2 on errors,
//! 130 when interrupted (then no partial output is left). With `--monte-carlo N [--seed K]`, N
//! runs drawn from the scenario's uncertainty (`uuvlmi::app::monte_carlo`); exit 1 when a run
//! diverged or exceeded the certified envelope bound.

use std::path::PathBuf;
use std::time::Instant;

use uuvlmi::app::monte_carlo::InitialStates;
use uuvlmi::app::simulate::{remove_partial_outputs, simulate, write_outputs, SimulateRequest};

use super::Outcome;

#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// Scenario JSON (see docs/simulator.md); its relative paths are resolved against its directory.
    #[arg(long)]
    pub scenario: PathBuf,
    /// Output directory (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Print the summary as one JSON object on stdout (the same object as summary.json).
    #[arg(long)]
    pub json: bool,
    /// Skip the SVG figures.
    #[arg(long)]
    pub no_figures: bool,
    /// Run even when trajectory.csv would exceed 500 MB (estimated from duration, sample_dt and
    /// the number of columns before anything runs; without it such a run is refused, exit 2).
    #[arg(long)]
    pub force: bool,
    /// Also certify the adaptive loop (check --criterion adaptive) and report its certified bound
    /// beside the measured errors, with position-error-bound.svg (law theorem2, tau > 0).
    #[arg(long)]
    pub certify: bool,
    /// Run N simulations drawn from the scenario's `uncertainty` and `current_max` (corners of the
    /// coefficient box first, then the largest current in 8 directions; currents that turn when
    /// the scenario states `current_rate_max` > 0), in parallel; writes
    /// summary.json (the distribution of the ultimate position error, per-run rows, the envelope
    /// certificate's bound when it certifies) and monte_carlo.svg (the empirical CDF) into DIR.
    #[arg(long, value_name = "N", conflicts_with_all = ["certify", "force"])]
    pub monte_carlo: Option<usize>,
    /// The Monte-Carlo seed (every run's draws follow from it and the run's index).
    #[arg(long, default_value_t = 0, requires = "monte_carlo")]
    pub seed: u64,
    /// Where the Monte-Carlo runs start: `scenario` (its initial state, the default) or
    /// `boundary`: each run's position and velocity errors drawn on the boundary of the set of
    /// initial states the envelope certificate covers (the hardest states it claims; refused
    /// when the scenario is not certified), or `region`: every vehicle at the scenario's
    /// `initial_errors` bounds, in random directions. Headings and yaw rates stay the scenario's.
    #[arg(long, value_name = "FROM", default_value = "scenario", value_parser = parse_initial_states, requires = "monte_carlo")]
    pub initial_states: InitialStates,
}

fn parse_initial_states(word: &str) -> Result<InitialStates, String> {
    InitialStates::from_name(word).ok_or_else(|| format!("{word}: expected scenario, boundary or region"))
}

pub(crate) fn run(args: &Args) -> anyhow::Result<Outcome> {
    if let Some(n) = args.monte_carlo {
        return run_monte_carlo(args, n);
    }
    let started = Instant::now();
    let request = SimulateRequest::from_path(&args.scenario)?.force(args.force);
    if args.certify {
        uuvlmi::app::simulate::check_certifiable(&request.scenario).map_err(super::flag_error)?;
    }
    let out_dir = args.out.clone();
    // A signal (cli/interrupt.rs): leave no partial output behind and say so.
    super::interrupt::on_interrupt(move || {
        remove_partial_outputs(&out_dir);
        Some(format!("no complete run was written to {}", out_dir.display()))
    });
    let long = request.scenario.steps() >= 100_000;
    let bar = long.then(|| super::progress_bar(1000, "simulating {bar:40} {percent:>3}% ({elapsed} / ~{duration})", args.json)).flatten();
    let mut outcome = simulate(&request, &mut |fraction| {
        if let Some(bar) = &bar {
            bar.set_position((fraction * 1000.0) as u64);
        }
    })
    .map_err(super::flag_error)?;
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
    if args.certify {
        uuvlmi::app::simulate::certify(&mut outcome, &request.scenario).map_err(super::flag_error)?;
    }
    write_outputs(&mut outcome, &args.out, !args.no_figures)?;
    super::emit(&outcome, args.json)?;
    if !args.json {
        super::write_stdout(&format!("wall time {:.3} s\n", started.elapsed().as_secs_f64()))?;
    }
    Ok(Outcome::from_bool(outcome.succeeded()))
}

/// `--monte-carlo N`: N runs in parallel, a progress bar on a terminal, summary.json and the figure.
fn run_monte_carlo(args: &Args, n: usize) -> anyhow::Result<Outcome> {
    use uuvlmi::app::monte_carlo::{monte_carlo, write_outputs, MonteCarloRequest};
    let started = Instant::now();
    let request = MonteCarloRequest::from_path(&args.scenario, n, args.seed)
        .and_then(|r| r.initial_states(args.initial_states))
        .map_err(super::flag_error)?;
    let bar = super::progress_bar(n as u64, "monte-carlo {bar:40} {pos}/{len} runs ({elapsed} / ~{duration})", args.json);
    let mut outcome = monte_carlo(&request, &|done| {
        if let Some(bar) = &bar {
            bar.set_position(done as u64);
        }
    })
    .map_err(super::flag_error)?;
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
    write_outputs(&mut outcome, &args.out, !args.no_figures)?;
    super::emit(&outcome, args.json)?;
    if !args.json {
        super::write_stdout(&format!("wall time {:.3} s\n", started.elapsed().as_secs_f64()))?;
    }
    Ok(Outcome::from_bool(outcome.succeeded()))
}
