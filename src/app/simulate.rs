//! One closed-loop simulation (`uuvlmi simulate`): run a scenario, optionally write
//! `trajectory.csv`, `summary.json` and the SVG figures into a folder.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::app::AppError;
use crate::sim::{self, figures, Run, Scenario, SimError, Summary, Trajectory};

/// A `trajectory.csv` estimated above this many bytes needs [`SimulateRequest::force`] (or a
/// coarser `sample_dt`): 500 MB is ~250 times the paper's 200 s examples.
pub const MAX_CSV_BYTES_WITHOUT_FORCE: f64 = 500e6;

/// Bytes per number in `trajectory.csv`, measured on the paper's examples (17.6 with the comma;
/// the shortest round-trip form of an f64 is at most 24).
const CSV_BYTES_PER_NUMBER: f64 = 18.0;

/// A validated scenario (relative paths already resolved).
#[derive(Debug, Clone)]
pub struct SimulateRequest {
    /// The scenario to run.
    pub scenario: Scenario,
    /// Run even if `trajectory.csv` would exceed [`MAX_CSV_BYTES_WITHOUT_FORCE`].
    pub force: bool,
}

impl SimulateRequest {
    /// A scenario built in code (validated by its constructors or [`Scenario::validate`]).
    pub fn new(scenario: Scenario) -> Self {
        SimulateRequest { scenario, force: false }
    }

    /// A scenario file; its relative paths are resolved against the file's folder.
    pub fn from_path(path: &Path) -> Result<Self, AppError> {
        Ok(Self::new(Scenario::from_path(path)?))
    }

    /// A scenario given as JSON text; its relative paths are resolved against `base`.
    pub fn from_json_str(text: &str, base: &Path) -> Result<Self, AppError> {
        Ok(Self::new(Scenario::from_json_str(text, base)?))
    }

    /// Allows (or not) a `trajectory.csv` above [`MAX_CSV_BYTES_WITHOUT_FORCE`].
    pub fn force(self, force: bool) -> Self {
        SimulateRequest { force, ..self }
    }

    /// The estimated size of `trajectory.csv` \[bytes\].
    pub fn estimated_csv_bytes(&self) -> f64 {
        let (rows, columns) = self.scenario.trajectory_shape();
        rows * columns as f64 * CSV_BYTES_PER_NUMBER
    }

    /// Refuses, before anything runs, a trajectory larger than the limit without `force`, and
    /// names the `sample_dt` that would fit.
    fn check_output_size(&self) -> Result<(), AppError> {
        let bytes = self.estimated_csv_bytes();
        if self.force || bytes <= MAX_CSV_BYTES_WITHOUT_FORCE {
            return Ok(());
        }
        let (rows, columns) = self.scenario.trajectory_shape();
        let fits = self.scenario.sample_dt * bytes / MAX_CSV_BYTES_WITHOUT_FORCE;
        Err(AppError::invalid(
            "force",
            format!(
                "required: trajectory.csv would be about {:.1} MB ({rows:.0} rows x {columns} columns at ~{CSV_BYTES_PER_NUMBER} bytes \
                 a number), and runs above {:.0} MB need it; or raise `sample_dt` to about {fits:.3e} s or more",
                bytes / 1e6,
                MAX_CSV_BYTES_WITHOUT_FORCE / 1e6
            ),
        ))
    }
}

/// The answer: the summary (the JSON form, as `summary.json`) and the sampled trajectory.
#[derive(Debug, Clone, Serialize)]
pub struct SimulationOutcome {
    /// The run's summary; its fields are the outcome's JSON keys (`summary.json`).
    #[serde(flatten)]
    pub summary: Summary,
    /// The sampled trajectory (`trajectory.csv`; not in the JSON).
    #[serde(skip)]
    pub trajectory: Trajectory,
    /// Files written by [`write_outputs`], in order.
    #[serde(skip)]
    pub written: Vec<PathBuf>,
    /// `--certify`: the adaptive loop's certified ultimate bound beside the measured errors.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub certified_bound: Option<BoundComparison>,
}

/// The certified ultimate bound of the scenario's loop ([`crate::app::adaptive`]) next to what
/// the run measured.
#[derive(Debug, Clone, Serialize)]
pub struct BoundComparison {
    /// The unforced loop is certified (robust in φ(t)).
    pub certified: bool,
    /// The Bessel–Legendre order of the adaptive loop's certificate.
    pub order: usize,
    /// `lim sup ‖e_p,i‖` per vehicle \[m\]; `None` when no bound verified.
    pub position_m: Option<Vec<f64>>,
    /// The run's ultimate position error per vehicle \[m\] (max over the last 20 %).
    pub measured_m: Vec<Option<f64>>,
    /// Every measured error is at or below its certified bound.
    pub measured_inside: Option<bool>,
    /// The certificate covers this run's loop (no mismatch, current, saturation, delay profile
    /// or switching topology).
    pub covers_run: bool,
    /// The certificate's notes (what it assumes, why a bound did not verify).
    pub notes: Vec<String>,
}

/// Refuses, before anything runs, a scenario [`certify`] does not apply to.
pub fn check_certifiable(scenario: &Scenario) -> Result<(), AppError> {
    if scenario.law != sim::Law::Theorem2 || scenario.estimator != sim::Estimator::Adaptive || scenario.tau <= 0.0 {
        return Err(AppError::invalid("certify", "needs a scenario with law theorem2, the adaptive estimator and tau > 0"));
    }
    Ok(())
}

/// Certifies the scenario's adaptive loop ([`crate::app::adaptive::check_adaptive`], order
/// [`crate::app::adaptive::DEFAULT_ADAPTIVE_ORDER`]) and records its bound beside the measured
/// errors; also drawn as `position-error-bound.svg` by [`write_outputs`].
pub fn certify(outcome: &mut SimulationOutcome, scenario: &Scenario) -> Result<(), AppError> {
    use crate::app::adaptive::{check_adaptive, AdaptiveRequest};
    check_certifiable(scenario)?;
    let request =
        AdaptiveRequest::new(scenario.graph.clone(), &scenario.gains, scenario.tau, None, Some((scenario, "this scenario".into())), None)?;
    let report = check_adaptive(&request)?;
    let measured: Vec<Option<f64>> = outcome.summary.vehicles.iter().map(|v| v.ultimate_position_bound).collect();
    let position = report.ultimate_bound.as_ref().map(|b| b.per_vehicle_position_m.clone());
    let inside = position.as_ref().map(|p| p.iter().zip(&measured).all(|(b, m)| m.is_some_and(|m| m <= *b)));
    outcome.certified_bound = Some(BoundComparison {
        certified: report.certified,
        order: report.order,
        position_m: position,
        measured_m: measured,
        measured_inside: inside,
        covers_run: request.not_covered.is_empty(),
        notes: report.notes,
    });
    Ok(())
}

/// `scenario` with its loop's Kp, Kv and constant delay τ replaced (a campaign's axes), the
/// other gains kept; P' follows the gains when the scenario does not state it (as when it is
/// read). A scenario with a delay profile keeps it: another τ is refused naming `tau`. Validated
/// again: a τ the scenario refuses (below `dt`, or above 0 with law `theorem1`) names `tau`.
pub fn with_loop(scenario: &Scenario, kp: f64, kv: f64, tau: f64) -> Result<Scenario, AppError> {
    for (name, value) in [("kp", kp), ("kv", kv)] {
        if !(value.is_finite() && value > 0.0) {
            return Err(AppError::invalid(name, format!("{value} must be finite and > 0")));
        }
    }
    if scenario.delay.is_some() && tau != scenario.tau {
        return Err(AppError::invalid("tau", format!("{tau}: the scenario has a delay profile (its tau is {})", scenario.tau)));
    }
    let mut s = scenario.clone();
    s.gains.kp = kp;
    s.gains.kv = kv;
    if !s.p_prime_given {
        s.p_prime = sim::PPrime::lyapunov_default(kp, kv);
    }
    s.tau = tau;
    s.validate().map_err(|e| AppError::invalid(if tau != scenario.tau { "tau" } else { "fixed.scenario" }, e.to_string()))?;
    Ok(s)
}

impl SimulationOutcome {
    /// Exit 0 of `simulate`: converged or bounded.
    pub fn succeeded(&self) -> bool {
        self.summary.verdict.is_success()
    }
}

/// Runs the scenario; `progress` receives the fraction done.
pub fn simulate(request: &SimulateRequest, progress: &mut dyn FnMut(f64)) -> Result<SimulationOutcome, AppError> {
    request.check_output_size()?;
    let Run { summary, trajectory } = sim::simulate_with_progress(&request.scenario, progress)?;
    Ok(SimulationOutcome { summary, trajectory, written: Vec::new(), certified_bound: None })
}

/// Creates the output folder `dir`; an existing file or device there is an error naming `out`
/// (`create_dir_all` would only say "File exists").
pub(crate) fn output_dir(dir: &Path) -> Result<(), AppError> {
    if dir.exists() && !dir.is_dir() {
        return Err(AppError::invalid("out", format!("{} exists and is not a folder: the outputs go into a folder", dir.display())));
    }
    std::fs::create_dir_all(dir).map_err(|e| output_error(dir, e))
}

fn output_error(path: &Path, e: impl std::fmt::Display) -> AppError {
    AppError::Sim(SimError::Output(format!("cannot write {}: {e}", path.display())))
}

/// The figure `--certify` adds: position error norms under the certified bounds.
pub const BOUND_FIGURE: &str = "position-error-bound.svg";

/// Where a run's outputs are written before they are renamed into place (inside the output
/// folder, so the renames never cross file systems). An interrupted run leaves only this folder
/// and `*.partial` files, which [`remove_partial_outputs`] deletes.
pub const PARTIAL_DIR: &str = ".uuvlmi-partial";

/// Deletes what an interrupted or failed [`write_outputs`] into `dir` left behind.
pub fn remove_partial_outputs(dir: &Path) {
    let _ = std::fs::remove_dir_all(dir.join(PARTIAL_DIR));
    for name in ["trajectory.partial", "summary.partial"] {
        let _ = std::fs::remove_file(dir.join(name));
    }
}

/// Writes `trajectory.csv`, `summary.json` and (with `figures`) the SVG figures into `dir`
/// (created if missing), each first under a temporary name and renamed into place at the end,
/// `summary.json` last (an earlier run's is removed first, so a folder with a `summary.json` holds
/// one complete run); records the paths in `outcome.written`. Without figures, figures of an
/// earlier run in `dir` are removed: the folder describes one run. A rename replaces a symbolic
/// link at an output name instead of writing through it.
pub fn write_outputs(outcome: &mut SimulationOutcome, dir: &Path, with_figures: bool) -> Result<(), AppError> {
    let result = write_all(outcome, dir, with_figures);
    if result.is_err() {
        remove_partial_outputs(dir);
    }
    result
}

fn write_all(outcome: &mut SimulationOutcome, dir: &Path, with_figures: bool) -> Result<(), AppError> {
    output_dir(dir)?;
    // A folder holds a complete run exactly when it has a summary.json: the old one goes first.
    let summary = dir.join("summary.json");
    if summary.symlink_metadata().is_ok() {
        std::fs::remove_file(&summary).map_err(|e| output_error(&summary, e))?;
    }
    let csv = dir.join("trajectory.csv");
    let csv_tmp = dir.join("trajectory.partial");
    write_file(&csv_tmp, |w| outcome.trajectory.write_csv(w))?;
    let summary_tmp = dir.join("summary.partial");
    // The one renderer's JSON (with the software's `version`), as `simulate --json` prints it.
    let text = crate::render::json(&outcome.summary).map_err(|e| output_error(&summary, e))?;
    write_file(&summary_tmp, |w| std::io::Write::write_all(w, text.as_bytes()))?;
    let mut figures_written = Vec::new();
    if with_figures {
        let tmp = dir.join(PARTIAL_DIR);
        std::fs::create_dir_all(&tmp).map_err(|e| output_error(&tmp, e))?;
        let run = Run { summary: outcome.summary.clone(), trajectory: outcome.trajectory.clone() };
        let mut drawn_files = figures::write_figures(&run, &tmp)?;
        if let Some(bounds) = outcome.certified_bound.as_ref().and_then(|c| c.position_m.as_ref()) {
            let title = "Position errors and their certified ultimate bounds (dashed)";
            drawn_files.push(figures::bound_figure(&run, bounds, &tmp.join(BOUND_FIGURE), title)?);
        }
        for drawn in drawn_files {
            let name = drawn.file_name().map(PathBuf::from).unwrap_or_default();
            figures_written.push((drawn, dir.join(name)));
        }
    }
    rename(&csv_tmp, &csv)?;
    for (from, to) in &figures_written {
        rename(from, to)?;
    }
    if !with_figures {
        for name in figures::FIGURE_FILES.iter().chain([&BOUND_FIGURE]) {
            let stale = dir.join(name);
            if stale.symlink_metadata().is_ok() {
                std::fs::remove_file(&stale).map_err(|e| output_error(&stale, e))?;
            }
        }
    }
    rename(&summary_tmp, &summary)?;
    let _ = std::fs::remove_dir(dir.join(PARTIAL_DIR));
    outcome.written = std::iter::once(csv).chain(std::iter::once(summary)).chain(figures_written.into_iter().map(|(_, to)| to)).collect();
    Ok(())
}

fn write_file(path: &Path, write: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>) -> Result<(), AppError> {
    use std::io::Write;
    let _ = std::fs::remove_file(path);
    let file = std::fs::OpenOptions::new().write(true).create_new(true).open(path).map_err(|e| output_error(path, e))?;
    let mut w = std::io::BufWriter::new(file);
    write(&mut w).and_then(|()| w.flush()).map_err(|e| output_error(path, e))
}

fn rename(from: &Path, to: &Path) -> Result<(), AppError> {
    std::fs::rename(from, to).map_err(|e| output_error(to, e))
}
