//! One closed-loop simulation (`uuvlmi simulate`): run a scenario, optionally write
//! `trajectory.csv`, `summary.json` and the SVG figures into a folder.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::app::AppError;
use crate::sim::{self, figures, Run, Scenario, SimError, Summary, Trajectory};

/// A validated scenario (relative paths already resolved).
#[derive(Debug, Clone)]
pub struct SimulateRequest {
    pub scenario: Scenario,
}

impl SimulateRequest {
    pub fn from_path(path: &Path) -> Result<Self, AppError> {
        Ok(SimulateRequest { scenario: Scenario::from_path(path)? })
    }

    /// A scenario given as JSON text; its relative paths are resolved against `base`.
    pub fn from_json_str(text: &str, base: &Path) -> Result<Self, AppError> {
        Ok(SimulateRequest { scenario: Scenario::from_json_str(text, base)? })
    }
}

/// The answer: the summary (the JSON form, as `summary.json`) and the sampled trajectory.
#[derive(Debug, Clone, Serialize)]
pub struct SimulationOutcome {
    #[serde(flatten)]
    pub summary: Summary,
    #[serde(skip)]
    pub trajectory: Trajectory,
    /// Files written by [`write_outputs`], in order.
    #[serde(skip)]
    pub written: Vec<PathBuf>,
}

impl SimulationOutcome {
    /// Exit 0 of `simulate`: converged or bounded.
    pub fn succeeded(&self) -> bool {
        self.summary.verdict.is_success()
    }
}

/// Runs the scenario; `progress` receives the fraction done.
pub fn simulate(request: &SimulateRequest, progress: &mut dyn FnMut(f64)) -> Result<SimulationOutcome, AppError> {
    let Run { summary, trajectory } = sim::simulate_with_progress(&request.scenario, progress)?;
    Ok(SimulationOutcome { summary, trajectory, written: Vec::new() })
}

fn output_error(path: &Path, e: impl std::fmt::Display) -> AppError {
    AppError::Sim(SimError::Output(format!("cannot write {}: {e}", path.display())))
}

/// Writes `bytes` to a temporary name beside `path`, then renames it: an interrupted run never
/// leaves a file that parses as a complete one.
fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
) -> Result<(), AppError> {
    use std::io::Write;
    let tmp = path.with_extension("partial");
    let result = std::fs::File::create(&tmp).and_then(|f| {
        let mut w = std::io::BufWriter::new(f);
        write(&mut w)?;
        w.flush()
    });
    match result.and_then(|()| std::fs::rename(&tmp, path)) {
        Ok(()) => Ok(()),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(output_error(path, e))
        }
    }
}

/// Writes `trajectory.csv`, `summary.json` and (with `figures`) the SVG figures into `dir`
/// (created if missing); records the paths in `outcome.written`.
pub fn write_outputs(outcome: &mut SimulationOutcome, dir: &Path, with_figures: bool) -> Result<(), AppError> {
    std::fs::create_dir_all(dir).map_err(|e| output_error(dir, e))?;
    let csv = dir.join("trajectory.csv");
    write_atomically(&csv, |w| outcome.trajectory.write_csv(w))?;
    let summary = dir.join("summary.json");
    let text = serde_json::to_string_pretty(&outcome.summary).map_err(|e| output_error(&summary, e))? + "\n";
    write_atomically(&summary, |w| std::io::Write::write_all(w, text.as_bytes()))?;
    outcome.written = vec![csv, summary];
    if with_figures {
        let run = Run { summary: outcome.summary.clone(), trajectory: outcome.trajectory.clone() };
        outcome.written.extend(figures::write_figures(&run, dir)?);
    } else {
        // The folder describes one run: figures of an earlier run would contradict it.
        for name in figures::FIGURE_FILES {
            let stale = dir.join(name);
            if stale.exists() {
                std::fs::remove_file(&stale).map_err(|e| output_error(&stale, e))?;
            }
        }
    }
    Ok(())
}
