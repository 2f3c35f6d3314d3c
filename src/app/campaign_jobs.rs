//! The jobs a campaign runs (docs/campaigns.md#the-jobs), each through its own library request:
//! a point's inputs resolved (the job's defaults filled in), validated by building that
//! request, hashed into the job's key, run, and its outcome flattened into typed columns.
//!
//! - `margin`: [`MarginRequest`] (kp, kv, `methods`) → [`margin`];
//! - `performance`: [`PerformanceRequest`] (kp, kv, tau, effort_weight, order) → [`performance`];
//! - `design`: [`DesignRequest`] (tau and [`DesignOptions`]), routed by [`DesignJob`] to the
//!   criterion's gains search (the objectives `l2`, `decay`, `delay`) → its [`DesignOutcome`];
//! - `check`: [`CheckRequest`] (kp, kv, tau, `criterion`) → [`check`]'s [`CheckReport`];
//! - `delay-system`: [`DelaySystemRequest`] (the system of `fixed.system`, order, tau) →
//!   [`delay_system`]'s [`DelaySystemOutcome`] (the exact analysis and the verdicts at tau);
//! - `simulate`: the scenario of `fixed.scenario` with Kp, Kv, tau replaced ([`with_loop`]) and
//!   draw i of seed K ([`random_draw`]) → [`run_draw`]'s [`RunRow`], the Monte-Carlo run's row.

use serde::Serialize;

use crate::app::campaign::{CampaignCell, CampaignValue};
use crate::app::check::{check, CheckRequest};
use crate::app::delay_system::{delay_system, DelaySystemOutcome, DelaySystemRequest};
use crate::app::design::{DesignObjective, DesignOptions, DesignOutcome, DesignRequest, SearchMode};
use crate::app::design_job::{DesignJob, DesignJobOutcome};
use crate::app::margin::{margin, MarginOutcome, MarginRequest, Method};
use crate::app::monte_carlo::{random_draw, run_draw, Draw, RunRow};
use crate::app::performance::{performance, PerformanceOutcome, PerformanceRequest, DEFAULT_PERFORMANCE_ORDER};
use crate::app::simulate::with_loop;
use crate::app::AppError;
use crate::campaign::{fnv1a_128, CampaignError, CampaignJob, CampaignPoint, CampaignSpec, JobSubject};
use crate::delay::DelaySystem;
use crate::report::CheckReport;
use crate::sim::Scenario;
use crate::{Gains, Graph};

/// What a campaign's points are about besides their numbers, loaded once per campaign: graphs
/// (the plan's), or the one file of a job that takes no graph.
#[derive(Debug, Clone)]
pub(crate) enum Subject {
    /// Each point's graph, from the plan.
    Graphs,
    /// `fixed.system`: the delay system, its path as written, and the FNV-1a hash of its text
    /// (what the keys hash, so an edited file makes other jobs).
    System { label: String, system: DelaySystem, digest: String },
    /// `fixed.scenario`: the scenario (its graph is the points'), its path as written, and the
    /// FNV-1a hash of its text.
    Scenario { label: String, scenario: Box<Scenario>, digest: String },
}

/// The spec's field `field` refused (a campaign error, as the spec's own).
fn refused(field: &str, message: String) -> AppError {
    AppError::Campaign(CampaignError::Invalid { field: field.to_string(), message })
}

/// A file the job reads once (`fixed.system`): its text, an error naming `field`.
fn read_fixed(spec: &CampaignSpec, field: &str, path: &std::path::Path) -> Result<String, AppError> {
    let full = spec.base.join(path);
    crate::model::json::read_bounded(&full, crate::model::json::MAX_INPUT_BYTES)
        .map_err(|e| refused(field, format!("{}: {e}", full.display())))
}

impl Subject {
    /// Reads the job's own file, if it has one (relative paths start at the spec's folder).
    pub(crate) fn load(spec: &CampaignSpec) -> Result<Subject, AppError> {
        let path = match spec.job.subject() {
            JobSubject::Graph => None,
            JobSubject::System => spec.fixed.system.as_ref(),
            JobSubject::Scenario => spec.fixed.scenario.as_ref(),
        };
        match (spec.job.subject(), path) {
            (JobSubject::Graph, _) => Ok(Subject::Graphs),
            (JobSubject::System, None) => Err(refused("fixed.system", "missing".into())),
            (JobSubject::System, Some(path)) => {
                let text = read_fixed(spec, "fixed.system", path)?;
                let system = DelaySystem::from_json_str(&text).map_err(|e| refused("fixed.system", format!("{}: {e}", path.display())))?;
                Ok(Subject::System { label: path.display().to_string(), system, digest: fnv1a_128(text.as_bytes()) })
            }
            (JobSubject::Scenario, None) => Err(refused("fixed.scenario", "missing".into())),
            (JobSubject::Scenario, Some(path)) => {
                let text = read_fixed(spec, "fixed.scenario", path)?;
                let base = spec.base.join(path);
                let scenario = Scenario::from_json_str(&text, base.parent().unwrap_or(std::path::Path::new(".")))
                    .map_err(|e| refused("fixed.scenario", format!("{}: {e}", path.display())))?;
                Ok(Subject::Scenario {
                    label: path.display().to_string(),
                    scenario: Box::new(scenario),
                    digest: fnv1a_128(text.as_bytes()),
                })
            }
        }
    }

    /// The scenario's graph, labelled by the scenario's path: the points' one graph.
    pub(crate) fn graph(&self) -> Option<crate::app::campaign::CampaignGraph> {
        match self {
            Subject::Scenario { label, scenario, .. } => {
                Some(crate::app::campaign::CampaignGraph { label: label.clone(), graph: scenario.graph.clone() })
            }
            _ => None,
        }
    }

    /// The common input columns of a job without a graph (`system`: the file as written, `n`:
    /// the state dimension); `None` for graphs.
    pub(crate) fn cells(&self) -> Option<Vec<CampaignCell>> {
        match self {
            Subject::Graphs | Subject::Scenario { .. } => None,
            Subject::System { label, system, .. } => Some(vec![text("system", Some(label.clone())), int("n", Some(system.dim()))]),
        }
    }

    /// The field an error of the subject names: `graph`, or the job's own file.
    pub(crate) fn field(&self) -> &'static str {
        match self {
            Subject::Graphs => "graph",
            Subject::System { .. } => "fixed.system",
            Subject::Scenario { .. } => "fixed.scenario",
        }
    }

    /// The subject in words, for a point's error (`None` for graphs).
    pub(crate) fn words(&self) -> Option<String> {
        match self {
            Subject::Graphs => None,
            Subject::System { label, .. } => Some(format!("system = {label}")),
            Subject::Scenario { label, .. } => Some(format!("scenario = {label}")),
        }
    }
}

/// A point's numeric inputs, every one of the job's (defaults filled in), in the job's order.
pub(crate) type Resolved = Vec<(&'static str, f64)>;

/// The default of an optional numeric input: the job's request's own.
fn default_of(job: CampaignJob, name: &str) -> Option<f64> {
    let design = DesignOptions::default();
    match (job, name) {
        (CampaignJob::Performance, "effort_weight") => Some(0.0),
        (CampaignJob::Performance, "order") => Some(DEFAULT_PERFORMANCE_ORDER as f64),
        (CampaignJob::Design, "effort_weight") => Some(design.effort_weight),
        (CampaignJob::Design, "delay_factor") => Some(design.delay_factor),
        (CampaignJob::Design, "grid") => Some(design.grid as f64),
        (CampaignJob::Design, "starts") => Some(design.starts as f64),
        (CampaignJob::Design, "phi_sq_max") => Some(design.phi_sq_max),
        (CampaignJob::Design, "rho1_safety") => Some(design.rho1_safety),
        (CampaignJob::Design, "rho2") => Some(design.rho2),
        // Theorem 1's delay; the delay criteria refuse it, naming `tau`.
        (CampaignJob::Check, "tau") => Some(0.0),
        // `simulate --monte-carlo`'s seed, and its first run.
        (CampaignJob::Simulate, "seed" | "draw") => Some(0.0),
        (CampaignJob::DelaySystem, "order") => Some(crate::app::criterion::DEFAULT_CRITERION_ORDER as f64),
        _ => None,
    }
}

/// The `simulate` job's defaults of Kp, Kv and τ: the scenario's own.
fn scenario_default(subject: &Subject, name: &str) -> Option<f64> {
    let Subject::Scenario { scenario, .. } = subject else { return None };
    match name {
        "kp" => Some(scenario.gains.kp),
        "kv" => Some(scenario.gains.kv),
        "tau" => Some(scenario.tau),
        _ => None,
    }
}

/// Every numeric input of the point's job, given or defaulted; an integer input whose value is
/// not a whole number ≥ 0 is refused naming it.
pub(crate) fn resolve(job: CampaignJob, subject: &Subject, point: &CampaignPoint) -> Result<Resolved, AppError> {
    job.inputs()
        .iter()
        .map(|input| {
            let value = point.value(input.name).or_else(|| scenario_default(subject, input.name)).or_else(|| default_of(job, input.name));
            let value = value.ok_or_else(|| AppError::invalid(input.name, "missing"))?;
            if input.integer && !((0.0..=1e9).contains(&value) && value.fract() == 0.0) {
                return Err(AppError::invalid(input.name, format!("{value}: must be a whole number >= 0")));
            }
            Ok((input.name, value))
        })
        .collect()
}

fn get(values: &Resolved, name: &str) -> f64 {
    values.iter().find(|(n, _)| *n == name).map_or(f64::NAN, |(_, v)| *v)
}

/// The `design` job's options: the spec's fixed ones and the point's numbers.
fn design_options(spec: &CampaignSpec, values: &Resolved) -> Result<DesignOptions, AppError> {
    let fixed = &spec.fixed;
    let defaults = DesignOptions::default();
    let objective = match fixed.objective.as_deref() {
        None => None,
        Some(word) => {
            let objective: DesignObjective = word.parse().map_err(|e: String| AppError::invalid("fixed.objective", e))?;
            if matches!(objective, DesignObjective::UltimateBound | DesignObjective::Robust) {
                return Err(AppError::invalid(
                    "fixed.objective",
                    format!("{word}: a design campaign runs the objectives l2, decay and delay (the gains search of a criterion)"),
                ));
            }
            Some(objective)
        }
    };
    let search = match fixed.search.as_deref() {
        None => None,
        Some("full") => Some(SearchMode::Full),
        Some("screened") => Some(SearchMode::Screened),
        Some(other) => return Err(AppError::invalid("fixed.search", format!("`{other}`: expected full or screened"))),
    };
    Ok(DesignOptions {
        criterion: fixed.criterion.clone(),
        kp_range: fixed.kp_range.unwrap_or(defaults.kp_range),
        kv_range: fixed.kv_range.unwrap_or(defaults.kv_range),
        grid: get(values, "grid") as usize,
        starts: get(values, "starts") as usize,
        search,
        phi_sq_max: get(values, "phi_sq_max"),
        rho1_safety: get(values, "rho1_safety"),
        rho2: get(values, "rho2"),
        methods: fixed.methods.clone(),
        validate: false,
        objective,
        effort_weight: get(values, "effort_weight"),
        delay_factor: get(values, "delay_factor"),
        export_sdpa: None,
    })
}

/// A point's validated request.
#[derive(Debug)]
pub(crate) enum JobRequest {
    /// `margin`.
    Margin(Box<MarginRequest>),
    /// `performance`.
    Performance(Box<PerformanceRequest>),
    /// `design` (the gains search of a criterion).
    Design(Box<DesignRequest>),
    /// `check`.
    Check(Box<CheckRequest>),
    /// `delay-system`.
    DelaySystem(Box<DelaySystemRequest>),
    /// `simulate`: the scenario with the point's loop, the draw and its index.
    Simulate(Box<(Scenario, Draw, usize)>),
}

/// The canonical inputs of a `margin` job, whose JSON is hashed into its key.
#[derive(Serialize)]
struct MarginKeyInputs<'a> {
    job: CampaignJob,
    methods: &'a [Method],
    graph: &'a Graph,
    kp: f64,
    kv: f64,
}

/// The canonical inputs of a `performance` job.
#[derive(Serialize)]
struct PerformanceKeyInputs<'a> {
    job: CampaignJob,
    graph: &'a Graph,
    kp: f64,
    kv: f64,
    tau: f64,
    effort_weight: f64,
    order: usize,
}

/// The canonical inputs of a `design` job: the graph, τ and every option, defaults filled in.
#[derive(Serialize)]
struct DesignKeyInputs<'a> {
    job: CampaignJob,
    graph: &'a Graph,
    tau: f64,
    options: &'a DesignOptions,
}

/// The canonical inputs of a `check` job: the criterion by its full name (`bessel-legendre`
/// is `bessel-legendre:2`), the graph and the numbers.
#[derive(Serialize)]
struct CheckKeyInputs<'a> {
    job: CampaignJob,
    criterion: String,
    graph: &'a Graph,
    kp: f64,
    kv: f64,
    tau: f64,
}

/// The PD gains (Kp, Kv), validated as the requests validate them, an error naming `kp` or `kv`.
fn pd_gains(kp: f64, kv: f64) -> Result<Gains, AppError> {
    let gains = Gains::pd(kp, kv);
    if let Err(e) = gains.validate() {
        let field = if Gains::pd(kp, 1.0).validate().is_err() { "kp" } else { "kv" };
        return Err(AppError::invalid(field, e.to_string()));
    }
    Ok(gains)
}

/// The `check` job's request, as `uuvlmi check` builds it ([`CheckRequest::new`]: the same
/// criterion parsing), its errors about the criterion naming `fixed.criterion`.
fn check_request(spec: &CampaignSpec, graph: &Graph, kp: f64, kv: f64, tau: f64) -> Result<CheckRequest, AppError> {
    let criterion = spec.fixed.criterion.as_deref().unwrap_or_default();
    CheckRequest::new(graph.clone(), pd_gains(kp, kv)?, criterion, Some(tau)).map_err(|e| match e {
        AppError::Invalid { field, message } if field == "criterion" => AppError::invalid("fixed.criterion", message),
        other => other,
    })
}

/// The canonical inputs of a `delay-system` job: the system file's hash and the numbers.
#[derive(Serialize)]
struct DelaySystemKeyInputs<'a> {
    job: CampaignJob,
    system: &'a str,
    tau: f64,
    order: usize,
}

/// The `delay-system` job's request, as `uuvlmi delay-system --order N --tau T` builds it
/// (the CLI's defaults of `--lkf-margin` and `--rel-tol`).
fn delay_system_request(system: &DelaySystem, order: usize, tau: f64) -> Result<DelaySystemRequest, AppError> {
    DelaySystemRequest::new(system.clone(), Some(order), None, None)?.with_tau(Some(tau))
}

/// The canonical inputs of a `simulate` job: the scenario file's hash and the numbers.
#[derive(Serialize)]
struct SimulateKeyInputs<'a> {
    job: CampaignJob,
    scenario: &'a str,
    kp: f64,
    kv: f64,
    tau: f64,
    seed: u64,
    draw: usize,
}

/// The point's request for `job` (validated as the job's library request validates it), and
/// the canonical JSON of its inputs (the job, its options, the graph and the numbers) that the
/// key hashes. `methods`: the margin job's.
pub(crate) fn request_and_key(
    spec: &CampaignSpec,
    methods: &[Method],
    subject: &Subject,
    graph: Option<&Graph>,
    values: &Resolved,
    build: bool,
) -> Result<(Option<JobRequest>, String), AppError> {
    let (kp, kv, tau) = (get(values, "kp"), get(values, "kv"), get(values, "tau"));
    if let Subject::System { system, digest, .. } = subject {
        let order = get(values, "order") as usize;
        let request = delay_system_request(system, order, tau)?;
        let key = key_text(&DelaySystemKeyInputs { job: spec.job, system: digest, tau, order })?;
        return Ok((build.then(|| JobRequest::DelaySystem(Box::new(request))), key));
    }
    if let Subject::Scenario { scenario, digest, .. } = subject {
        let (seed, draw) = (get(values, "seed") as u64, get(values, "draw") as usize);
        let scenario = with_loop(scenario, kp, kv, tau)?;
        let key = key_text(&SimulateKeyInputs { job: spec.job, scenario: digest, kp, kv, tau, seed, draw })?;
        let request = build.then(|| {
            let d = random_draw(&scenario, seed, draw);
            JobRequest::Simulate(Box::new((scenario, d, draw)))
        });
        return Ok((request, key));
    }
    let graph = graph.ok_or_else(|| AppError::Inconsistent(format!("a {} job without a graph", spec.job.name())))?;
    match spec.job {
        CampaignJob::Margin => {
            // Checked as MarginRequest::new checks them, without cloning the graph (the graph's
            // size limit is checked once per graph by the caller).
            pd_gains(kp, kv)?;
            let key = key_text(&MarginKeyInputs { job: spec.job, methods, graph, kp, kv })?;
            let request = match build {
                true => {
                    let names: Vec<&str> = methods.iter().map(|m| m.name()).collect();
                    Some(JobRequest::Margin(Box::new(MarginRequest::new(graph.clone(), Gains::pd(kp, kv), Some(&names), None)?)))
                }
                false => None,
            };
            Ok((request, key))
        }
        CampaignJob::Performance => {
            let (effort_weight, order) = (get(values, "effort_weight"), get(values, "order") as usize);
            let request = PerformanceRequest::new(graph.clone(), Gains::pd(kp, kv), tau, effort_weight, Some(order))?;
            let key = key_text(&PerformanceKeyInputs { job: spec.job, graph, kp, kv, tau, effort_weight, order })?;
            Ok((build.then(|| JobRequest::Performance(Box::new(request))), key))
        }
        CampaignJob::Design => {
            let options = design_options(spec, values)?;
            let request = DesignRequest::new(graph.clone(), tau, &options)?;
            let key = key_text(&DesignKeyInputs { job: spec.job, graph, tau, options: &options })?;
            Ok((build.then(|| JobRequest::Design(Box::new(request))), key))
        }
        CampaignJob::Check => {
            let request = check_request(spec, graph, kp, kv, tau)?;
            let key = key_text(&CheckKeyInputs { job: spec.job, criterion: request.criterion.name(), graph, kp, kv, tau })?;
            Ok((build.then(|| JobRequest::Check(Box::new(request))), key))
        }
        CampaignJob::DelaySystem | CampaignJob::Simulate => {
            Err(AppError::Inconsistent(format!("a {} job without its file", spec.job.name())))
        }
    }
}

/// A kind's JSON word (its serde form without the quotes).
fn json_word<T: Serialize>(kind: &T) -> String {
    serde_json::to_string(kind).unwrap_or_default().trim_matches('"').to_string()
}

/// The JSON text of a key's inputs (which always serialize).
fn key_text<T: Serialize>(inputs: &T) -> Result<String, AppError> {
    serde_json::to_string(inputs).map_err(|e| AppError::Inconsistent(format!("a job's key: {e}")))
}

/// A job's answer.
#[derive(Debug)]
pub(crate) enum JobOutcome {
    /// `margin`.
    Margin(Box<MarginOutcome>),
    /// `performance`.
    Performance(Box<PerformanceOutcome>),
    /// `design`.
    Design(Box<DesignOutcome>),
    /// `check`.
    Check(Box<CheckReport>),
    /// `delay-system`.
    DelaySystem(Box<DelaySystemOutcome>),
    /// `simulate`: the Monte-Carlo run's row.
    Simulate(Box<RunRow>),
}

/// Runs the job.
pub(crate) fn run(request: JobRequest) -> Result<JobOutcome, AppError> {
    Ok(match request {
        JobRequest::Margin(r) => JobOutcome::Margin(Box::new(margin(&r)?)),
        JobRequest::Performance(r) => JobOutcome::Performance(Box::new(performance(&r)?)),
        JobRequest::Design(r) => match DesignJob::new(*r, None, None)?.run(&|_| {})? {
            DesignJobOutcome::Gains(o) => JobOutcome::Design(o),
            _ => return Err(AppError::Inconsistent("a design campaign ran another search than the gains search".into())),
        },
        JobRequest::Check(r) => JobOutcome::Check(Box::new(check(&r)?)),
        JobRequest::DelaySystem(r) => JobOutcome::DelaySystem(Box::new(delay_system(&r)?)),
        JobRequest::Simulate(r) => {
            let (scenario, draw, index) = *r;
            JobOutcome::Simulate(Box::new(run_draw(&scenario, draw, index)?))
        }
    })
}

fn float(name: &'static str, value: Option<f64>) -> CampaignCell {
    CampaignCell { name, value: CampaignValue::Float(value) }
}
fn int(name: &'static str, value: Option<usize>) -> CampaignCell {
    CampaignCell { name, value: CampaignValue::Int(value.and_then(|v| i64::try_from(v).ok())) }
}
fn text(name: &'static str, value: Option<String>) -> CampaignCell {
    CampaignCell { name, value: CampaignValue::Text(value) }
}
fn boolean(name: &'static str, value: Option<bool>) -> CampaignCell {
    CampaignCell { name, value: CampaignValue::Bool(value) }
}

/// The job's numeric input columns (integers as `INT64`, the others `DOUBLE`).
pub(crate) fn input_cells(job: CampaignJob, values: &Resolved) -> Vec<CampaignCell> {
    job.inputs()
        .iter()
        .map(|input| {
            let v = get(values, input.name);
            if input.integer {
                int(input.name, Some(v as usize))
            } else {
                float(input.name, Some(v))
            }
        })
        .collect()
}

/// The job's outcome columns (every one nullable: null on error, or when the job has no such
/// value); `None`: the job failed.
pub(crate) fn outcome_cells(job: CampaignJob, outcome: Option<&JobOutcome>) -> Vec<CampaignCell> {
    match job {
        CampaignJob::Margin => {
            let o = match outcome {
                Some(JobOutcome::Margin(o)) => Some(&o.bounds),
                _ => None,
            };
            vec![
                float("max_tau_exact", o.and_then(|b| b.max_tau.exact.value())),
                text("max_tau_exact_kind", o.and_then(|b| b.max_tau_exact_kind).map(|k| k.name().to_string())),
                float("crossing_omega", o.and_then(|b| b.crossing_omega)),
                float("max_tau_zero_exclusion", o.and_then(|b| b.max_tau.zero_exclusion.value())),
                float("zero_exclusion_ratio", o.and_then(|b| b.ratio_to_exact.zero_exclusion.value())),
            ]
        }
        CampaignJob::Performance => {
            let o = match outcome {
                Some(JobOutcome::Performance(o)) => Some(o.as_ref()),
                _ => None,
            };
            performance_cells(o)
        }
        CampaignJob::Design => {
            let o = match outcome {
                Some(JobOutcome::Design(o)) => Some(o.as_ref()),
                _ => None,
            };
            let gains = o.and_then(|o| o.gains.as_ref());
            let bounds = o.map(|o| &o.bounds).filter(|_| gains.is_some());
            let p = o.and_then(|o| o.performance.as_ref());
            vec![
                text("objective", o.map(|o| o.objective.name().to_string())),
                text("criterion", o.map(|o| o.criterion.clone())),
                boolean("certified", o.map(|o| o.certified)),
                float("design_kp", gains.map(|g| g.kp)),
                float("design_kv", gains.map(|g| g.kv)),
                float("design_r", gains.and_then(|g| g.r)),
                float("design_rho1", gains.and_then(|g| g.rho1)),
                float("tau_star", o.and_then(|o| o.tau_star)),
                float("max_tau_exact", bounds.and_then(|b| b.max_tau.exact.value())),
                text("max_tau_exact_kind", bounds.and_then(|b| b.max_tau_exact_kind).map(|k| k.name().to_string())),
                float("crossing_omega", bounds.and_then(|b| b.crossing_omega)),
                float("l2_gain_exact", p.and_then(|p| p.l2_gain.exact)),
                float("l2_gain_certified", p.and_then(|p| p.l2_gain.certified)),
                float("decay_rate_exact", p.map(|p| p.decay_rate.exact)),
                float("decay_rate_certified", p.and_then(|p| p.decay_rate.certified)),
                int("evaluations", o.map(|o| o.search.evaluations)),
                boolean("at_box_boundary", o.map(|o| o.search.at_box_boundary)),
            ]
        }
        CampaignJob::Check => check_cells(match outcome {
            Some(JobOutcome::Check(o)) => Some(o.as_ref()),
            _ => None,
        }),
        CampaignJob::DelaySystem => delay_system_cells(match outcome {
            Some(JobOutcome::DelaySystem(o)) => Some(o.as_ref()),
            _ => None,
        }),
        CampaignJob::Simulate => simulate_cells(match outcome {
            Some(JobOutcome::Simulate(o)) => Some(o.as_ref()),
            _ => None,
        }),
    }
}

/// The `simulate` job's outcome columns: the run's verdict and errors (maxima over the
/// vehicles), its peak thrust per axis, and what was drawn (the coefficient errors ε as JSON
/// text, the current's constant part, its rotary part as JSON text, the channel's seed).
fn simulate_cells(o: Option<&RunRow>) -> Vec<CampaignCell> {
    vec![
        text("verdict", o.map(|o| o.verdict.as_str().to_string())),
        float("ultimate_position_error_m", o.and_then(|o| o.ultimate_position_error_m)),
        float("peak_position_error_m", o.map(|o| o.peak_position_error_m)),
        float("peak_velocity_error_m_s", o.map(|o| o.peak_velocity_error_m_s)),
        float("peak_thrust_surge", o.map(|o| o.peak_thrust[0])),
        float("peak_thrust_sway", o.map(|o| o.peak_thrust[1])),
        float("peak_thrust_yaw", o.map(|o| o.peak_thrust[2])),
        text("mismatch", o.map(|o| serde_json::to_string(&o.mismatch).unwrap_or_default())),
        float("current_x", o.map(|o| o.current[0])),
        float("current_y", o.map(|o| o.current[1])),
        text("rotary_current", o.and_then(|o| o.rotary_current.as_ref()).map(|r| serde_json::to_string(r).unwrap_or_default())),
        text("channel_seed", o.map(|o| o.seed.to_string())),
    ]
}

/// The `delay-system` job's outcome columns: the exact analysis (margin, its kind, the
/// crossing frequency, stability and abscissa at 0, crossings and windows counted), the exact
/// verdict at τ and its window, and the Bessel–Legendre verdicts there (the highest order's,
/// and the lowest order that certifies τ).
fn delay_system_cells(o: Option<&DelaySystemOutcome>) -> Vec<CampaignCell> {
    let exact = o.map(|o| &o.exact);
    let at = o.and_then(|o| o.at_tau.as_ref());
    let window = at.and_then(|a| a.window);
    let highest = at.and_then(|a| a.bessel_legendre.last());
    vec![
        float("max_tau_exact", exact.and_then(|e| e.max_tau())),
        text("max_tau_exact_kind", exact.map(|e| e.margin.kind().name().to_string())),
        float("crossing_omega", exact.and_then(|e| e.crossing_omega())),
        boolean("stable_at_zero", exact.map(|e| e.stable_at_zero)),
        float("abscissa_at_zero", exact.map(|e| e.abscissa_at_zero)),
        int("crossings", exact.map(|e| e.crossings.len())),
        int("stability_windows", exact.map(|e| e.stability_windows.len())),
        boolean("exact_stable", at.and_then(|a| a.exact_stable)),
        float("window_start", window.map(|w| w.start)),
        float("window_end", window.and_then(|w| w.end)),
        boolean("certified", highest.map(|v| v.certified)),
        int("certified_order", at.and_then(|a| a.bessel_legendre.iter().find(|v| v.certified)).map(|v| v.order)),
        text("verdict", highest.map(|v| v.verdict.clone())),
        float("worst_margin", highest.and_then(|v| v.worst_margin)),
        text("route", highest.map(|v| json_word(&v.route))),
        text("contradictions", o.filter(|o| !o.contradictions.is_empty()).map(|o| o.contradictions.join("; "))),
    ]
}

/// The `check` job's outcome columns: the verdict, the criterion, the worst condition (its
/// largest eigenvalue in the "≺ 0" form: the slack, negative when satisfied), how many
/// conditions failed, the solver, and the certificate's scalars as JSON text.
fn check_cells(o: Option<&CheckReport>) -> Vec<CampaignCell> {
    let worst = o.and_then(|o| o.conditions.iter().max_by(|a, b| a.max_eig.total_cmp(&b.max_eig)));
    let scalars = o.map(|o| {
        let entries: std::collections::BTreeMap<&str, Option<f64>> = o
            .certificate
            .names()
            .filter(|n| matches!(o.certificate.get(n), Some(crate::report::Value::Scalar(_))))
            .map(|n| (n, o.certificate.scalar(n)))
            .collect();
        serde_json::to_string(&entries).unwrap_or_default()
    });
    vec![
        boolean("certified", o.map(|o| o.certified)),
        text("criterion", o.map(|o| o.criterion.clone())),
        float("max_condition_eig", worst.map(|c| c.max_eig)),
        text("worst_condition", worst.map(|c| c.name.clone())),
        int("conditions", o.map(|o| o.conditions.len())),
        int("conditions_failed", o.map(|o| o.conditions.iter().filter(|c| !c.satisfied).count())),
        text("solver_status", o.and_then(|o| o.solver.as_ref()).map(|s| s.status.clone())),
        int("solver_iterations", o.and_then(|o| o.solver.as_ref()).map(|s| s.iterations as usize)),
        text("certificate_scalars", scalars),
    ]
}

/// The `performance` job's outcome columns.
fn performance_cells(o: Option<&PerformanceOutcome>) -> Vec<CampaignCell> {
    vec![
        boolean("stable", o.map(|o| o.stable)),
        float("decay_rate_exact", o.map(|o| o.decay_rate.exact)),
        float("decay_rate_resolution", o.map(|o| o.decay_rate.resolution)),
        float("decay_rate_certified", o.and_then(|o| o.decay_rate.certified)),
        int("decay_rate_order", o.and_then(|o| o.decay_rate.order)),
        float("l2_gain_exact", o.and_then(|o| o.l2_gain.exact)),
        float("l2_gain_certified", o.and_then(|o| o.l2_gain.certified)),
        int("l2_gain_order", o.and_then(|o| o.l2_gain.order)),
        float("peak_omega", o.and_then(|o| o.l2_gain.peak_omega)),
        text("contradictions", o.filter(|o| !o.contradictions.is_empty()).map(|o| o.contradictions.join("; "))),
    ]
}
