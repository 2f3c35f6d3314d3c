//! `design --objective ultimate-bound`: Kp, Kv and the update law's r, ρ1, ρ2 (P′ the paper's
//! default, `P′A + AᵀP′ = −I`) chosen for the smallest certified ultimate position bound of the
//! adaptive loop (53) at τ ([`crate::app::adaptive`], docs/adaptive.md#design).
//!
//! The search reuses `crate::search::search` (log grid, then Nelder–Mead on the logs) three
//! times on a cheap screen of the certificate — one SDP solve (two when its optimum lands far
//! from 1, see `crate::adaptive::certificate::T_WINDOW`): the bound of the axis with the larger
//! inputs at `α = 0.85 σ` ([`crate::adaptive::best_bound`]'s scale), no stability solve, no α
//! search:
//! 1. (Kp, Kv) with the paper's update law, only where the nominal loop's exact delay margin is at
//!    least `delay_factor · τ` and the simulator's default step is stable;
//! 2. (ρ1, ρ2) at the best (Kp, Kv);
//! 3. r on three values around the paper's.
//!
//! The designed gains and the paper's Example 2 parameters are then certified in full
//! ([`check_adaptive`]); when the paper's bound is smaller, its update law (or gains) is kept.

use std::time::Instant;

use serde::Serialize;

use crate::adaptive::bound_at_alpha;
use crate::app::adaptive::{check_adaptive, AdaptiveReport, AdaptiveRequest, UltimateBound};
use crate::app::design::{DesignRequest, SearchReport};
use crate::app::AppError;
use crate::search::{self, Progress, SearchBox, SearchResult, SearchSettings};
use crate::sim::{Scenario, Summary};
use crate::{Gains, Graph};

/// The paper's Example 2 parameters: the reference and the first stage's update law.
pub const PAPER: (f64, f64, f64, f64, f64) = (1.5, 3.0, 0.1, 6.0, 2.0);
/// The box of (ρ1, ρ2) of the second stage.
pub const LAW_BOX: SearchBox = SearchBox { kp: (0.5, 60.0), kv: (0.05, 20.0) };
/// Values of r tried in the third stage (the paper's 0.1 and a factor 3 either side).
pub const R_VALUES: [f64; 3] = [0.03, 0.1, 0.3];
/// Grid points per axis of the (Kp, Kv) and (ρ1, ρ2) stages, and Nelder–Mead settings (kept
/// small: every point is an SDP solve).
const GAINS_GRID: usize = 4;
const LAW_GRID: usize = 3;
const STARTS: usize = 1;
const MAX_ITERATIONS: usize = 4;
const REL_TOL: f64 = 1e-2;

/// A validated `design --objective ultimate-bound` request.
#[derive(Debug, Clone)]
pub struct UltimateBoundDesignRequest {
    /// The graph.
    pub graph: Graph,
    /// The constant delay τ \[s\] the bound is certified at.
    pub tau: f64,
    /// Order of the adaptive certificate (default 1).
    pub order: Option<usize>,
    /// The target model (default: the default validation scenario's).
    pub scenario: Option<(Scenario, String)>,
    /// Certify every weight vector with `‖w‖ ≤ w_max` per axis instead of the scenario's weights;
    /// `None`: the scenario's weights only.
    pub w_max: Option<f64>,
    /// The (Kp, Kv) box of the first stage.
    pub bounds: SearchBox,
    /// The first stage admits only (Kp, Kv) whose nominal exact delay margin is at least this × τ.
    pub delay_factor: f64,
    /// Also simulate the designed gains on the default scenario.
    pub validate: bool,
}

impl UltimateBoundDesignRequest {
    /// From a validated design request (its box, delay factor, `--validate`) and the target model.
    pub fn from_design(request: &DesignRequest, scenario: Option<(Scenario, String)>, w_max: Option<f64>) -> Result<Self, AppError> {
        if request.objective != crate::app::design::DesignObjective::UltimateBound {
            let field = if scenario.is_some() { "scenario" } else { "w_max" };
            return Err(AppError::invalid(field, "applies to the objective ultimate-bound only"));
        }
        let r = UltimateBoundDesignRequest {
            graph: request.graph.clone(),
            tau: request.tau,
            order: None,
            scenario,
            w_max,
            bounds: request.search.bounds,
            delay_factor: request.delay_factor,
            validate: request.validate,
        };
        // Refuse a bad target model or τ now rather than after the search.
        r.adaptive_request(&paper_gains(), r.order)?;
        Ok(r)
    }

    fn adaptive_request(&self, gains: &Gains, order: Option<usize>) -> Result<AdaptiveRequest, AppError> {
        let scenario = self.scenario.as_ref().map(|(s, d)| (s, d.clone()));
        AdaptiveRequest::new(self.graph.clone(), gains, self.tau, order, scenario, self.w_max)
    }
}

fn gains_of(kp: f64, kv: f64, r: f64, rho1: f64, rho2: f64) -> Gains {
    Gains { kp, kv, ki: None, k1: None, k2: None, k3: None, r: Some(r), rho1: Some(rho1), rho2: Some(rho2), phi_sq_max: None, note: None }
}

fn paper_gains() -> Gains {
    let (kp, kv, r, rho1, rho2) = PAPER;
    gains_of(kp, kv, r, rho1, rho2)
}

/// One certified gain set of the outcome.
#[derive(Debug, Clone, Serialize)]
pub struct DesignedBound {
    /// The gains file: Kp, Kv, r, ρ1, ρ2.
    pub gains: Gains,
    /// `None`: not certified.
    pub ultimate_bound: Option<UltimateBound>,
    /// Robust stability on both axes is certified.
    pub certified: bool,
}

impl DesignedBound {
    fn of(gains: Gains, report: &AdaptiveReport) -> Self {
        DesignedBound { gains, ultimate_bound: report.ultimate_bound.clone(), certified: report.certified }
    }
    fn position(&self) -> f64 {
        self.ultimate_bound.as_ref().map_or(f64::INFINITY, |b| b.position_m)
    }
}

/// One stage of the search.
#[derive(Debug, Clone, Serialize)]
pub struct StageReport {
    /// What it varied.
    pub over: &'static str,
    /// What the search of that stage did.
    pub report: SearchReport,
}

/// The answer of `design --objective ultimate-bound`.
#[derive(Debug, Clone, Serialize)]
pub struct UltimateBoundDesignOutcome {
    /// Where the graph came from (a path), when the caller says.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub graph: Option<String>,
    /// Number of vehicles.
    pub n: usize,
    /// `ultimate-bound`.
    pub objective: crate::app::design::DesignObjective,
    /// The delay τ \[s\].
    pub tau: f64,
    /// The designed gains are certified (robust stability on both axes, re-checked in full).
    pub certified: bool,
    /// The designed gains (all update-law parameters) and their certified bound.
    pub designed: DesignedBound,
    /// The paper's Example 2 parameters, certified the same way, for reference.
    pub paper: DesignedBound,
    /// The full certificate of the designed gains (as `check --criterion adaptive` prints it).
    pub certificate: AdaptiveReport,
    /// The simulator's default step is stable for the designed gains (RK4's stability check of
    /// the explicitly integrated part), so the gains file runs in `simulate` unchanged.
    pub default_step_ok: bool,
    /// The designed gains simulated on the default scenario (`--validate`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub validation: Option<Summary>,
    /// The (Kp, Kv) and (ρ1, ρ2) stages of the search on the screen (module docs).
    pub search: Vec<StageReport>,
    /// The third stage: the screened bound \[m\] at each r (`null`: not certified).
    pub r_values: Vec<(f64, Option<f64>)>,
    /// Screen evaluations (SDP solves) in all.
    pub screen_solves: usize,
    /// Remarks: gains on the box boundary, what was kept of the paper's parameters, a failed
    /// certificate or step check, the simulated error beside the bound.
    pub notes: Vec<String>,
    /// Wall time \[s\].
    pub seconds: f64,
}

impl UltimateBoundDesignOutcome {
    /// The gains file to write.
    pub fn gains(&self) -> Option<&Gains> {
        self.certified.then_some(&self.designed.gains)
    }
}

/// The screen: the certified position bound of the axis with the larger inputs at
/// `α = 0.85 σ`, one solve or two (`None` where it is not certified).
fn screen(request: &UltimateBoundDesignRequest, gains: &Gains) -> Result<Option<f64>, AppError> {
    let adaptive = request.adaptive_request(gains, request.order)?;
    let Some(scale) = adaptive.decay_scale() else { return Ok(None) };
    let norm = |t: &crate::app::adaptive::AxisTarget| t.inputs.a_max.hypot(t.inputs.delta_max);
    let Some((target, m)) = adaptive.axes.iter().max_by(|a, b| norm(&a.0).total_cmp(&norm(&b.0))) else { return Ok(None) };
    let axis = adaptive.axis(*m, request.tau);
    let solver = lmi::SolverSettings::default();
    let bound = bound_at_alpha(&axis, &target.basis_box, target.inputs, adaptive.order, 0.85 * scale, &solver)?;
    Ok(bound.map(|b| b.position.iter().copied().fold(0.0, f64::max)))
}

/// The first stage's constraint: the nominal loop keeps its exact delay margin at
/// `delay_factor · τ` or more, and the simulator's default step is stable for it.
fn admissible(request: &UltimateBoundDesignRequest, kp: f64, kv: f64) -> Result<bool, AppError> {
    use crate::delay::DelayMargin;
    let margin_ok = match crate::delay::tracking_exact_margin(&request.graph, kp, kv)?.margin {
        DelayMargin::Finite { tau, .. } => tau >= request.delay_factor * request.tau && tau > request.tau,
        DelayMargin::StableForAllDelays => true,
        DelayMargin::UnstableAtZero => false,
    };
    if !margin_ok {
        return Ok(false);
    }
    let scenario =
        crate::sim::default_scenario(&request.graph, &gains_of(kp, kv, PAPER.2, PAPER.3, PAPER.4), crate::sim::Law::Theorem2, request.tau)?;
    Ok(crate::sim::check_step(&scenario)?.passes())
}

fn stage(
    over: &'static str,
    bounds: SearchBox,
    grid: usize,
    objective: impl Fn(f64, f64) -> Result<Option<f64>, AppError> + Sync,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<(SearchResult, StageReport), AppError> {
    let settings = SearchSettings { bounds, grid, starts: STARTS, rel_tol: REL_TOL, max_iterations: MAX_ITERATIONS };
    let started = Instant::now();
    let r = search::search(objective, &settings, progress)??;
    let report = SearchReport::full(&r, &settings, "minus the screened certified position bound [m]", started.elapsed().as_secs_f64());
    Ok((r, StageReport { over, report }))
}

/// Designs Kp, Kv, r, ρ1, ρ2 for the smallest certified ultimate bound (module docs).
pub fn design_ultimate_bound(
    request: &UltimateBoundDesignRequest,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<UltimateBoundDesignOutcome, AppError> {
    let t0 = Instant::now();
    let (_, r0, rho1_0, rho2_0) = (PAPER.0, PAPER.2, PAPER.3, PAPER.4);
    let solves = std::sync::atomic::AtomicUsize::new(0);
    let count = || solves.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let negated = |g: &Gains| -> Result<Option<f64>, AppError> {
        count();
        Ok(screen(request, g)?.map(|b| -b))
    };
    // Stage 1: (Kp, Kv) with the paper's update law.
    let (s1, report1) = stage(
        "kp, kv",
        request.bounds,
        GAINS_GRID,
        |kp, kv| if admissible(request, kp, kv)? { negated(&gains_of(kp, kv, r0, rho1_0, rho2_0)) } else { Ok(None) },
        progress,
    )?;
    let mut notes = Vec::new();
    if s1.at_box_boundary {
        let b = &request.bounds;
        notes.push(format!(
            "the best Kp, Kv lie on the boundary of the box (Kp in [{}, {}], Kv in [{}, {}]): a larger box may do better",
            b.kp.0, b.kp.1, b.kv.0, b.kv.1
        ));
    }
    let (kp, kv) = match s1.best.value {
        Some(_) => (s1.best.kp, s1.best.kv),
        None => {
            notes.push("no (Kp, Kv) of the box passed the screen: the paper's Kp, Kv are kept".to_string());
            (PAPER.0, PAPER.1)
        }
    };
    // Stage 2: (ρ1, ρ2) at those gains.
    let (s2, report2) = stage("rho1, rho2", LAW_BOX, LAW_GRID, |rho1, rho2| negated(&gains_of(kp, kv, r0, rho1, rho2)), progress)?;
    let (rho1, rho2) = match s2.best.value {
        Some(_) => (s2.best.kp, s2.best.kv),
        None => (rho1_0, rho2_0),
    };
    // Stage 3: r.
    let mut best_r = (r0, s2.best.value);
    let mut r_points = Vec::new();
    for r in R_VALUES {
        let value = if r == r0 && s2.best.value.is_some() { s2.best.value } else { negated(&gains_of(kp, kv, r, rho1, rho2))? };
        r_points.push((r, value.map(|v| -v)));
        if value.is_some() && value > best_r.1 {
            best_r = (r, value);
        }
    }
    let mut designed_gains = gains_of(kp, kv, best_r.0, rho1, rho2);
    designed_gains.note = Some(format!("uuvlmi design --objective ultimate-bound at tau = {} s", request.tau));
    // Full certificates of the designed gains and of the paper's parameters.
    let mut certificate = check_adaptive(&request.adaptive_request(&designed_gains, request.order)?)?;
    let paper_report = check_adaptive(&request.adaptive_request(&paper_gains(), request.order)?)?;
    let paper = DesignedBound::of(paper_gains(), &paper_report);
    let mut designed = DesignedBound::of(designed_gains, &certificate);
    if paper.position() < designed.position() {
        notes.push(format!(
            "the paper's parameters certify a smaller bound ({:.4} m) than the screened design ({:.4} m): kept the paper's",
            paper.position(),
            designed.position()
        ));
        designed = DesignedBound { gains: Gains { note: designed.gains.note.clone(), ..paper_gains() }, ..paper.clone() };
        certificate = paper_report;
    }
    if !designed.certified {
        notes.push("the designed gains are not certified (the full certificate failed): no gains file is written".to_string());
    }
    let step_scenario = crate::sim::default_scenario(&request.graph, &designed.gains, crate::sim::Law::Theorem2, request.tau)?;
    let default_step_ok = crate::sim::check_step(&step_scenario)?.passes();
    if !default_step_ok {
        notes.push("the simulator's default step is not stable for the designed gains: simulate them with a smaller dt".to_string());
    }
    let validation = if request.validate {
        Some(crate::sim::validate_with(
            &request.graph,
            &designed.gains,
            crate::sim::Law::Theorem2,
            request.tau,
            crate::sim::Estimator::Adaptive,
        )?)
    } else {
        None
    };
    if let (Some(v), Some(b)) = (&validation, &designed.ultimate_bound) {
        if let Some(e) = v.ultimate_position_bound {
            notes.push(format!("simulated ultimate error {e:.4} m against the certified bound {:.4} m", b.position_m));
        }
    }
    Ok(UltimateBoundDesignOutcome {
        graph: None,
        n: request.graph.n(),
        objective: crate::app::design::DesignObjective::UltimateBound,
        tau: request.tau,
        certified: designed.certified,
        designed,
        paper,
        certificate,
        default_step_ok,
        validation,
        search: vec![report1, report2],
        r_values: r_points,
        screen_solves: solves.load(std::sync::atomic::Ordering::Relaxed),
        notes,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// A scenario file for `--scenario`, with the words the report uses for it.
pub fn read_scenario(path: &std::path::Path) -> Result<(Scenario, String), AppError> {
    Ok((Scenario::from_path(path)?, format!("scenario {}", path.display())))
}
