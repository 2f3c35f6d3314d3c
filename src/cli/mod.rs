//! The command line: one module per subcommand, each parsing its flags (clap) into a request
//! of [`uuvlmi::app`], calling the library, and handing the outcome to [`uuvlmi::render`].
//! Nothing here computes; everything here is parsing, progress display and printing.

pub(crate) mod campaign;
pub(crate) mod campaign_report;
pub(crate) mod check;
pub(crate) mod delay_system;
pub(crate) mod design;
pub(crate) mod interrupt;
pub(crate) mod margin;
pub(crate) mod performance;
pub(crate) mod sdp;
pub(crate) mod simulate;
pub(crate) mod variation;

use std::io::Write;

use uuvlmi::Render;

/// What a successful run concluded; mapped to the process exit code by `main`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Outcome {
    /// Exit 0: certified, computed, or (for `simulate`) converged/bounded.
    Ok,
    /// Exit 1: not certified (or, for `simulate`, diverged).
    Negative,
}

impl Outcome {
    pub(crate) fn from_bool(ok: bool) -> Self {
        if ok {
            Outcome::Ok
        } else {
            Outcome::Negative
        }
    }
}

/// Output could not be written (a full disk, a bad descriptor): exit 2 with one line.
#[derive(Debug, thiserror::Error)]
#[error("cannot write to stdout: {0}")]
pub(crate) struct OutputError(std::io::Error);

/// Prints an outcome (human report, or JSON with `as_json`) on stdout.
pub(crate) fn emit<T: Render>(outcome: &T, as_json: bool) -> anyhow::Result<()> {
    let text = uuvlmi::render(outcome, as_json)?;
    write_stdout(&text)?;
    Ok(())
}

/// Writes to stdout without panicking. A closed pipe (the reader went away, e.g. `| head`) is
/// not an error: the rest is dropped quietly and the answer's exit code stands.
pub(crate) fn write_stdout(text: &str) -> Result<(), OutputError> {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(OutputError(e)),
        _ => Ok(()),
    }
}

/// A progress bar on stderr when it is a terminal and the output is for a person.
pub(crate) fn progress_bar(len: u64, template: &str, as_json: bool) -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    if as_json || !std::io::stderr().is_terminal() {
        return None;
    }
    let style = indicatif::ProgressStyle::with_template(template).ok()?;
    Some(indicatif::ProgressBar::new(len).with_style(style))
}

/// Shows the number of SDP solves since it started as `bar`'s message, four times a second,
/// until dropped: one step of a long search (a design's evaluation) can be many solves, and
/// the bar's own counters would stand still meanwhile.
pub(crate) struct SolveTicker {
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl SolveTicker {
    pub(crate) fn start(bar: Option<&indicatif::ProgressBar>) -> SolveTicker {
        use std::sync::atomic::{AtomicBool, Ordering};
        let stop = std::sync::Arc::new(AtomicBool::new(false));
        let thread = bar.cloned().map(|bar| {
            let (stop, first) = (stop.clone(), uuvlmi::app::solves_started());
            std::thread::spawn(move || {
                while !stop.load(Ordering::Relaxed) {
                    bar.set_message(format!("{} LMI solves", uuvlmi::app::solves_started() - first));
                    bar.tick();
                    std::thread::sleep(std::time::Duration::from_millis(250));
                }
            })
        });
        SolveTicker { stop, thread }
    }
}

impl Drop for SolveTicker {
    fn drop(&mut self) {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// A request error as the flag that caused it (`rho1_safety` → `--rho1-safety`).
/// The command-line flag of a request field: the field with `-` for `_`, except where the
/// flag is spelled otherwise.
pub(crate) fn flag_of(field: &str) -> String {
    match field {
        "feasibility_tol" => "feas-tol".into(),
        other => other.replace('_', "-"),
    }
}

pub(crate) fn flag_error(e: uuvlmi::app::AppError) -> anyhow::Error {
    match e {
        uuvlmi::app::AppError::Invalid { field, message } => anyhow::anyhow!("--{}: {message}", flag_of(&field)),
        other => other.into(),
    }
}
