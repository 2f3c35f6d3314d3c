//! The `uuvlmi` command: parse, validate into a config, dispatch one function per subcommand.

#![warn(missing_docs, unreachable_pub)]

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cli;

const EXIT_CODES: &str = "\
Exit codes:
  0  certified / computed / simulation converged or bounded
  1  not certified / simulation diverged
  2  input error, solver error, or bad usage";

/// LMI certificates, exact delay margins, gain design and simulation for consensus target
/// tracking by teams of underwater vehicles (Theorems 1 and 2 of the paper, and beyond).
#[derive(Debug, Parser)]
#[command(name = "uuvlmi", version, after_help = EXIT_CODES)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    // `check` documents itself (long help, file formats and exit codes) in cli/check.rs.
    Check(cli::check::Args),
    /// Largest tolerable delay for given gains: every bound side by side.
    #[command(after_help = EXIT_CODES)]
    Margin(cli::margin::Args),
    /// Decay rate and L2 gain of the nominal loop at a delay (how fast, how accurately it tracks).
    #[command(after_help = EXIT_CODES)]
    Performance(cli::performance::Args),
    /// Design Kp, Kv (and the certificate) for a graph and a required delay.
    #[command(after_help = EXIT_CODES)]
    Design(cli::design::Args),
    /// Closed-loop simulation of nonlinear 3-DOF vehicles tracking a target.
    #[command(after_help = EXIT_CODES)]
    Simulate(cli::simulate::Args),
    /// Exact delay margin (and LKF certificates) of a generic system x' = A x + Ad x(t-h).
    #[command(after_help = EXIT_CODES)]
    DelaySystem(cli::delay_system::Args),
    // `campaign` documents itself (the description, resuming, exit codes) in cli/campaign.rs.
    Campaign(cli::campaign::Args),
    // `sdp` documents itself (convention, check, exit codes) in cli/sdp.rs.
    Sdp(cli::sdp::Args),
}

fn main() -> ExitCode {
    cli::interrupt::install();
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Check(args) => cli::check::run(args),
        Command::Margin(args) => cli::margin::run(args),
        Command::Design(args) => cli::design::run(args),
        Command::Performance(args) => cli::performance::run(args),
        Command::Simulate(args) => cli::simulate::run(args),
        Command::DelaySystem(args) => cli::delay_system::run(args),
        Command::Sdp(args) => cli::sdp::run(args),
        Command::Campaign(args) => cli::campaign::run(args),
    };
    match result {
        Ok(cli::Outcome::Ok) => ExitCode::from(0),
        Ok(cli::Outcome::Negative) => ExitCode::from(1),
        Err(error) => {
            use std::io::Write;
            let text = match error.downcast_ref::<uuvlmi::app::AppError>() {
                // A request field's error that reached here unmapped names its flag too.
                Some(uuvlmi::app::AppError::Invalid { field, message }) if error.chain().count() == 1 => {
                    format!("--{}: {message}", cli::flag_of(field))
                }
                _ => one_line(&error),
            };
            let _ = writeln!(std::io::stderr(), "error: {text}");
            ExitCode::from(2)
        }
    }
}

/// The error and its causes on one line, each said once: a message already quoted by another
/// (a library error that quotes its OS error, a context that a deeper message repeats) is
/// left out.
fn one_line(error: &anyhow::Error) -> String {
    let texts: Vec<String> = error.chain().map(|c| c.to_string()).collect();
    let mut parts: Vec<&str> = Vec::new();
    for (i, text) in texts.iter().enumerate() {
        let quoted_later = texts[i + 1..].iter().any(|t| t.contains(text.as_str()));
        let quoted_before = parts.iter().any(|p| p.contains(text.as_str()));
        if !quoted_later && !quoted_before {
            parts.push(text);
        }
    }
    parts.join(": ")
}
