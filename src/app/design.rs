//! Gain design: search Kp, Kv maximizing a criterion's certified delay (or Theorem 1's margin)
//! for a graph and a required delay, complete the gains file, re-check it, report the delay
//! bounds of the designed gains (`uuvlmi design`).
//!
//! The search is [`crate::search::search`] (a log grid over the box, then Nelder–Mead on the
//! log-gains; deterministic) or, for Bessel–Legendre, [`crate::search::screened_search`] (the
//! exact margin screens the box, the LKF is solved only near its best points).

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::app::bounds::{self, Bounds, Method};
use crate::app::criterion::{self, Criterion, Designed};
use crate::app::error::require;
use crate::app::measured::{self, MeasuredPerformance};
use crate::app::performance::{performance, PerformanceOutcome, PerformanceRequest};
use crate::app::AppError;
use crate::model::DEFAULT_PHI_SQ_MAX;
use crate::report::CheckReport;
use crate::search::{self as design, Point, Progress, Refinement, ScreenSettings, ScreenedResult, SearchBox, SearchResult, SearchSettings};
use crate::sim::{self, Summary};
use crate::{Gains, Graph};

/// Largest `grid` accepted (grid² criterion evaluations).
pub const MAX_GRID: usize = 200;
/// Largest `starts` accepted.
pub const MAX_STARTS: usize = 50;

/// What `design` optimizes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DesignObjective {
    /// The criterion's certified delay (or Theorem 1's margin at τ = 0).
    Delay,
    /// The L2 gain from the acceleration mismatch w to [E_p; β u] at τ (minimized).
    L2,
    /// The decay rate at τ (maximized).
    Decay,
    /// The adaptive loop's certified ultimate position bound at τ (minimized; Kp, Kv, r, ρ1, ρ2:
    /// [`crate::app::adaptive_design`]).
    #[serde(rename = "ultimate-bound")]
    UltimateBound,
    /// The envelope certificate's ultimate position bound on the real vehicle of a scenario
    /// (minimized; Kp, Kv: [`crate::app::robust_design`]).
    Robust,
}

impl DesignObjective {
    /// The `--objective` name (also in JSON).
    pub fn name(self) -> &'static str {
        match self {
            DesignObjective::Delay => "delay",
            DesignObjective::L2 => "l2",
            DesignObjective::Decay => "decay",
            DesignObjective::UltimateBound => "ultimate-bound",
            DesignObjective::Robust => "robust",
        }
    }

    /// Every objective, in the order `--help` lists them.
    pub const ALL: [DesignObjective; 5] =
        [DesignObjective::L2, DesignObjective::Decay, DesignObjective::Delay, DesignObjective::UltimateBound, DesignObjective::Robust];
}

impl std::str::FromStr for DesignObjective {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let names = || DesignObjective::ALL.map(|o| o.name()).join(", ");
        DesignObjective::ALL.into_iter().find(|o| o.name() == s).ok_or_else(|| format!("`{s}`: expected one of {}", names()))
    }
}

/// Default `delay_factor`: the designed loop must stay stable for every delay in [0, 2τ].
pub const DEFAULT_DELAY_FACTOR: f64 = 2.0;

/// How the gains are searched.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SearchMode {
    /// Grid + Nelder-Mead on the criterion itself.
    Full,
    /// Bessel-Legendre only: grid + Nelder-Mead on the exact margin, the LKF near its best points.
    Screened,
}

/// The options of a design, as the CLI's flags and Python's keywords name them; every field has
/// a default.
#[derive(Debug, Clone, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DesignOptions {
    /// `theorem1`, `theorem2`, `bessel-legendre[:N]`; default: theorem1 at τ = 0, else
    /// bessel-legendre (the strongest certificate offered).
    pub criterion: Option<String>,
    /// The search box's Kp range `(lo, hi)`, 0 < lo ≤ hi.
    pub kp_range: (f64, f64),
    /// The search box's Kv range `(lo, hi)`, 0 < lo ≤ hi.
    pub kv_range: (f64, f64),
    /// Grid points per axis.
    pub grid: usize,
    /// Nelder–Mead starts.
    pub starts: usize,
    /// Default: screened for bessel-legendre, full otherwise.
    pub search: Option<SearchMode>,
    /// sup‖φ‖² of the target basis (what C3 needs of ρ1 scales with it).
    pub phi_sq_max: f64,
    /// ρ1 = this × the smallest ρ1 C3 admits at τ* (> 1).
    pub rho1_safety: f64,
    /// ρ2 of the update law (any ρ2 ≥ 0 satisfies C3).
    pub rho2: f64,
    /// Delay bounds reported for the designed gains (default: the criterion's).
    pub methods: Option<Vec<String>>,
    /// Also simulate the designed gains on the default scenario for the graph.
    pub validate: bool,
    /// `l2`, `decay`, `delay` or `ultimate-bound`; default [`default_objective`] (`l2` for τ > 0).
    pub objective: Option<DesignObjective>,
    /// β of the L2 objective's output [E_p; β u].
    pub effort_weight: f64,
    /// For `l2` and `decay`: the designed loop must be stable for every delay in [0, k τ].
    pub delay_factor: f64,
    /// Write every SDP solved to this directory (SDPA format, `--export-sdpa`).
    pub export_sdpa: Option<std::path::PathBuf>,
}

impl Default for DesignOptions {
    fn default() -> Self {
        let b = SearchBox::default();
        DesignOptions {
            criterion: None,
            kp_range: b.kp,
            kv_range: b.kv,
            grid: 12,
            starts: 3,
            search: None,
            phi_sq_max: DEFAULT_PHI_SQ_MAX,
            rho1_safety: 1.1,
            rho2: 1.0,
            methods: None,
            validate: false,
            objective: None,
            effort_weight: 1.0,
            delay_factor: DEFAULT_DELAY_FACTOR,
            export_sdpa: None,
        }
    }
}

/// Largest `rho1_safety` (`--rho1-safety`): 10³ already makes the update law 1000 times stiffer
/// than Theorem 2's C3 needs.
pub const MAX_RHO1_SAFETY: f64 = 1e3;

/// A validated design request.
#[derive(Debug)]
pub struct DesignRequest {
    /// The graph.
    pub graph: Graph,
    /// The required delay.
    pub tau: f64,
    /// The criterion that certifies the designed gains.
    pub criterion: Box<dyn Criterion>,
    /// The search box (shrunk to the graph's gain limit when it is the default), grid and starts.
    pub search: SearchSettings,
    /// Full or screened search.
    pub mode: SearchMode,
    /// sup‖φ‖² of the target basis (what C3 needs of ρ1 scales with it).
    pub phi_sq_max: f64,
    /// ρ1 = this × the smallest ρ1 C3 admits at τ*; > 1 and at most [`MAX_RHO1_SAFETY`].
    pub rho1_safety: f64,
    /// ρ2 ≥ 0 of the update law.
    pub rho2: f64,
    /// The delay bounds reported for the designed gains.
    pub methods: Vec<Method>,
    /// Highest Bessel–Legendre order of the reported bounds.
    pub bounds_order: usize,
    /// Also simulate the designed gains on the default scenario for the graph.
    pub validate: bool,
    /// What the search optimizes.
    pub objective: DesignObjective,
    /// Why the objective was chosen, when the caller did not choose it.
    pub objective_note: Option<String>,
    /// The default search box shrunk to the graph's gain limit (by `check_range`), when it was.
    pub box_note: Option<String>,
    /// β ≥ 0 of the L2 objective's output `[E_p; β u]`.
    pub effort_weight: f64,
    /// k ∈ \[1, 10³\]: for `l2` and `decay`, the designed loop must be stable, and certified, for
    /// every delay in \[0, k τ\].
    pub delay_factor: f64,
    /// Write every SDP solved to this directory (SDPA format, `--export-sdpa`).
    pub export_sdpa: Option<std::path::PathBuf>,
}

/// The objective when none is requested: `l2` for τ > 0 (a control engineer designs for
/// tracking under a delay constraint, not for the delay alone), `delay` at τ = 0 (no performance
/// at a delay to optimize) or beyond the exact performance analysis' size limit; the note says
/// which and why.
pub fn default_objective(tau: f64, n: usize) -> (DesignObjective, Option<String>) {
    if tau == 0.0 {
        (DesignObjective::Delay, None)
    } else if n > crate::delay::MAX_PERFORMANCE_VEHICLES {
        let note = format!(
            "objective delay (the default l2 needs the exact performance analysis, at most {} vehicles; this graph has {n})",
            crate::delay::MAX_PERFORMANCE_VEHICLES
        );
        (DesignObjective::Delay, Some(note))
    } else {
        (DesignObjective::L2, None)
    }
}

/// A gain range `LO:HI` of the search: positive, ordered, and at most `limit` (the graphs'
/// [`Graph::max_gain`]: above it the closed loop has entries the analysis refuses).
///
/// The default box (`default`, which the user did not write) is not refused on a graph whose
/// limit is below its top: it is shrunk to end at the limit (the search box is reported), with
/// its lower end kept when it is below the limit's 1/400 (the default box's ratio), else moved
/// there.
pub(crate) fn check_range(field: &str, (lo, hi): (f64, f64), default: (f64, f64), limit: f64) -> Result<(f64, f64), AppError> {
    let number = crate::report::number;
    if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi) {
        return Err(AppError::invalid(field, format!("{}:{}: need 0 < LO <= HI, both finite", number(lo), number(hi))));
    }
    if (lo, hi) == default && hi > limit {
        let ratio = default.1 / default.0;
        return Ok((lo.min(limit / ratio), limit));
    }
    if hi > limit {
        return Err(AppError::invalid(
            field,
            format!(
                "{}:{}: HI must be at most {} (larger gains put entries above 1e6 into this graph's closed loop, which the analysis refuses)",
                number(lo),
                number(hi),
                number(limit)
            ),
        ));
    }
    Ok((lo, hi))
}

/// The note on a search box [`check_range`] shrank: which range, to what, and why.
pub(crate) fn shrunk_box_note(given: ((f64, f64), (f64, f64)), used: &SearchBox, limit: f64) -> Option<String> {
    let number = crate::report::number;
    let changed: Vec<String> = [("--kp-range", given.0, used.kp), ("--kv-range", given.1, used.kv)]
        .iter()
        .filter(|(_, g, u)| g != u)
        .map(|(flag, g, u)| format!("{flag} {}:{} shrunk to {}:{}", number(g.0), number(g.1), number(u.0), number(u.1)))
        .collect();
    (!changed.is_empty()).then(|| {
        format!(
            "search box {}: this graph admits gains up to {} (larger ones put entries above 1e6 into its closed loop)",
            changed.join(", "),
            number(limit)
        )
    })
}

pub(crate) fn check_count(field: &str, value: usize, min: usize, max: usize) -> Result<usize, AppError> {
    if (min..=max).contains(&value) {
        Ok(value)
    } else {
        Err(AppError::invalid(field, format!("{value} must be between {min} and {max}")))
    }
}

impl DesignRequest {
    /// Validates the options for a required delay `tau` ≥ 0 on `graph`, filling in the defaults
    /// (criterion, search mode, objective, methods); refuses up front what a later step would.
    pub fn new(graph: Graph, tau: f64, options: &DesignOptions) -> Result<Self, AppError> {
        let tau = require("tau", tau, 0.0, false)?;
        let criterion = match &options.criterion {
            Some(name) => criterion::parse(name).map_err(|e| AppError::invalid("criterion", e))?,
            None => criterion::default_for(tau),
        };
        criterion.validate_tau(tau).map_err(|e| AppError::invalid("tau", e))?;
        let mode = match (options.search, criterion.supports_screened()) {
            (None, true) => SearchMode::Screened,
            (None, false) => SearchMode::Full,
            (Some(SearchMode::Screened), false) => {
                return Err(AppError::invalid(
                    "search",
                    format!(
                        "screened is for bessel-legendre (the exact margin bounds the LKF delay tightly); use full with {}",
                        criterion.name()
                    ),
                ))
            }
            (Some(m), _) => m,
        };
        let rho1_safety = require("rho1_safety", options.rho1_safety, 1.0, true)?;
        if rho1_safety > MAX_RHO1_SAFETY {
            // Beyond it the designed rho1 (this factor times C3's bound) leaves the gains' range
            // and the error would name rho1, which the user did not write.
            return Err(AppError::invalid(
                "rho1_safety",
                format!("{} must be at most {MAX_RHO1_SAFETY} (rho1 = this factor x C3's bound)", crate::report::number(rho1_safety)),
            ));
        }
        let methods = match &options.methods {
            Some(list) => Method::parse_list(Some(list.as_slice()))?,
            None => criterion.default_methods(),
        };
        // Refuse up front what some step would refuse (or not finish) after the search.
        let mut used = methods.clone();
        used.extend(criterion.bound_method());
        if mode == SearchMode::Screened {
            used.push(Method::Exact);
        }
        if let Some(reason) = used.iter().find_map(|m| m.size_limit_error(&graph).map(|r| format!("{}: {r}", m.name()))) {
            return Err(AppError::invalid("graph", format!("design with {}: {reason}", criterion.name())));
        }
        let search = SearchSettings {
            bounds: SearchBox {
                kp: check_range("kp_range", options.kp_range, SearchBox::default().kp, graph.max_gain())?,
                kv: check_range("kv_range", options.kv_range, SearchBox::default().kv, graph.max_gain())?,
            },
            grid: check_count("grid", options.grid, 2, MAX_GRID)?,
            starts: check_count("starts", options.starts, 1, MAX_STARTS)?,
            ..SearchSettings::default()
        };
        let (objective, objective_note) = match options.objective {
            Some(objective) => (objective, None),
            None => default_objective(tau, graph.n()),
        };
        if matches!(objective, DesignObjective::L2 | DesignObjective::Decay) {
            if tau == 0.0 {
                return Err(AppError::invalid("objective", format!("{} is a performance at a delay: it needs tau > 0", objective.name())));
            }
            if graph.n() > crate::delay::MAX_PERFORMANCE_VEHICLES {
                return Err(AppError::invalid(
                    "objective",
                    format!(
                        "{}: at most {} vehicles (the exact performance analysis)",
                        objective.name(),
                        crate::delay::MAX_PERFORMANCE_VEHICLES
                    ),
                ));
            }
        }
        let effort_weight = require("effort_weight", options.effort_weight, 0.0, false)?;
        let delay_factor = require("delay_factor", options.delay_factor, 1.0, false)?;
        if delay_factor > 1e3 || effort_weight > 1e6 {
            return Err(AppError::invalid(
                if delay_factor > 1e3 { "delay_factor" } else { "effort_weight" },
                "delay_factor must be in [1, 1e3] and effort_weight in [0, 1e6]",
            ));
        }
        let box_note = shrunk_box_note((options.kp_range, options.kv_range), &search.bounds, graph.max_gain());
        Ok(DesignRequest {
            objective,
            objective_note,
            box_note,
            effort_weight,
            delay_factor,
            graph,
            tau,
            bounds_order: criterion.bessel_legendre_order().unwrap_or(bounds::DEFAULT_HIERARCHY_ORDER),
            criterion,
            search,
            mode,
            phi_sq_max: require("phi_sq_max", options.phi_sq_max, 0.0, false)?,
            rho1_safety,
            rho2: require("rho2", options.rho2, 0.0, false)?,
            methods,
            validate: options.validate,
            export_sdpa: options.export_sdpa.clone(),
        })
    }
}

impl DesignRequest {
    /// The delay the search's constraint requires the criterion to certify: `delay_factor × τ`
    /// for `l2` and `decay`, 0 (none) otherwise. A criterion's [`Criterion::complete`] reports a
    /// largest certified delay of at least this (its bisection starts above it).
    pub fn certified_floor(&self) -> f64 {
        match self.objective {
            DesignObjective::L2 | DesignObjective::Decay => self.delay_factor * self.tau,
            _ => 0.0,
        }
    }
}

/// One Nelder–Mead (or compass) run in the search report.
#[derive(Debug, Clone, Serialize)]
pub struct RefinementReport {
    /// What it ran on: `objective` or `bound`.
    pub on: SearchedValue,
    /// Where it started.
    pub start: Point,
    /// Where it ended.
    pub end: Point,
    /// Iterations run.
    pub iterations: usize,
    /// Evaluations of what it ran on.
    pub evaluations: usize,
    /// It stopped on the tolerance (false: on the iteration limit).
    pub converged: bool,
}

impl RefinementReport {
    fn new(r: &Refinement, on: SearchedValue) -> Self {
        RefinementReport { on, start: r.start, end: r.end, iterations: r.iterations, evaluations: r.evaluations, converged: r.converged }
    }
}

/// The search box (`search.box`).
#[derive(Debug, Clone, Serialize)]
pub struct BoxReport {
    /// Kp range `[lo, hi]`.
    pub kp: (f64, f64),
    /// Kv range `[lo, hi]`.
    pub kv: (f64, f64),
    /// Spacing of the grid: `log`.
    pub spacing: Spacing,
}

/// How a search box's grid is spaced (`box.spacing`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Spacing {
    /// Evenly in `(ln Kp, ln Kv)`.
    Log,
}

/// What a search's grid values and Nelder–Mead runs are (`grid_values`, `refinements[].on`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SearchedValue {
    /// The design objective itself.
    Objective,
    /// The screened search's bound on it (the exact delay margin).
    Bound,
}

/// Where the criterion's certificate was required in the `l2` and `decay` searches
/// (`criterion_checked_at`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CheckedAt {
    /// The criterion certifies the best point under the margin alone, so it is the best under
    /// both constraints.
    BestPoint,
    /// It did not, and the search ran again with the certificate required wherever the margin
    /// holds.
    EveryPoint,
    /// No point keeps the margin, so nothing was checked.
    Nowhere,
}

crate::report::named_kinds! {
    Spacing { Log => "log" }
    SearchedValue { Objective => "objective", Bound => "bound" }
    CheckedAt { BestPoint => "best point", EveryPoint => "every point", Nowhere => "none" }
}

/// What the search did (`search` in the JSON).
#[derive(Debug, Clone, Serialize)]
pub struct SearchReport {
    /// What the search maximizes, in words (`l2`: minus the L2 gain).
    pub objective: &'static str,
    /// `full` or `screened`.
    pub method: SearchMode,
    /// The search box.
    #[serde(rename = "box")]
    pub bounds: BoxReport,
    /// Grid points per axis (the grid has their square).
    pub grid_points_per_axis: usize,
    /// What the grid values are: `objective` or `bound`.
    pub grid_values: SearchedValue,
    /// Grid points with a value.
    pub grid_certified: usize,
    /// The grid point with the largest value (of `grid_values`); `None` when none has one.
    pub best_grid_point: Option<Point>,
    /// How the grid's best points were refined, in words.
    pub refinement: &'static str,
    /// Relative spread of the objective over the simplex at which a Nelder–Mead run stops.
    pub rel_tol: f64,
    /// Every refinement run, in order.
    pub refinements: Vec<RefinementReport>,
    /// The best point found (its value is the objective, never the screening bound).
    pub best: Point,
    /// The best gains lie on the box boundary: the optimum may be outside the box.
    pub at_box_boundary: bool,
    /// Evaluations in all (objective, plus the bound for a screened search).
    pub evaluations: usize,
    /// Wall time of the search \[s\].
    pub search_seconds: f64,
    /// Screened search only: the bound, the compass step, the candidates and the counts.
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub screened: Option<ScreenedReport>,
    /// `l2` and `decay` only: the constraints every accepted point met, and how many met them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub constraints: Option<ConstraintReport>,
}

/// The constraints of the `l2` and `decay` searches (`search.constraints`): gains are accepted
/// only if the nominal loop's exact delay margin is at least `exact_margin_at_least` and the
/// criterion certifies every delay up to `certified_at` there (both `delay_factor × τ`, so in
/// particular the requested τ). The certificate is applied lazily (`criterion_checked_at`).
#[derive(Debug, Clone, Serialize)]
pub struct ConstraintReport {
    /// `delay_factor × τ`, in seconds.
    pub exact_margin_at_least: f64,
    /// The criterion that must certify the delay (its `--criterion` name).
    pub certified_by: String,
    /// The delay it must certify, `delay_factor × τ`, in seconds.
    pub certified_at: f64,
    /// `best point`: the criterion certifies the best point of the search under the margin
    /// alone, so it is the best under both constraints; `every point`: it did not, and the search
    /// ran again with the certificate required wherever the margin holds (the search reported);
    /// `none`: no point keeps the margin, so nothing was checked.
    pub criterion_checked_at: CheckedAt,
    /// With `every point`: the best point under the margin alone, which the criterion did not
    /// certify.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub uncertified_best: Option<Point>,
    /// Points of the search reported whose exact margin is at least `exact_margin_at_least`.
    pub keeps_margin: usize,
    /// Points the criterion was checked at.
    pub criterion_checks: usize,
    /// Points it certified at `certified_at`.
    pub certified: usize,
}

/// What the screened search adds to `search` (flattened into it).
#[derive(Debug, Clone, Serialize)]
pub struct ScreenedReport {
    /// The bound that screens the box, in words (the exact delay margin).
    pub bound: &'static str,
    /// The compass search stops when its step, in `ln Kp` / `ln Kv` units, falls below this.
    pub compass_min_step: f64,
    /// The objective at the screening's Nelder–Mead end points, best bound first (value `None`: not
    /// certified above the incumbent, or skipped because its bound was not above it).
    pub candidates: Vec<Point>,
    /// Evaluations of the bound (screening and compass search).
    pub bound_evaluations: usize,
    /// Evaluations of the objective.
    pub objective_evaluations: usize,
    /// LKF LMI solves in all.
    pub lkf_solves: usize,
    /// Grid points never tried because the tries ran out before one certified (0: none left).
    pub untried_grid_points: usize,
    /// The tries allowed before one certifies ([`ScreenSettings::max_grid_tries`]).
    pub max_grid_tries: usize,
}

impl SearchReport {
    /// The report of a full search (grid and Nelder–Mead on the objective itself).
    pub fn full(r: &SearchResult, s: &SearchSettings, objective: &'static str, seconds: f64) -> Self {
        let with_value = r.grid.iter().filter(|p| p.value.is_some());
        SearchReport {
            objective,
            method: SearchMode::Full,
            bounds: BoxReport { kp: s.bounds.kp, kv: s.bounds.kv, spacing: Spacing::Log },
            grid_points_per_axis: s.grid,
            grid_values: SearchedValue::Objective,
            grid_certified: with_value.clone().count(),
            best_grid_point: with_value.max_by(|a, b| a.value.partial_cmp(&b.value).unwrap_or(std::cmp::Ordering::Equal)).copied(),
            refinement: "Nelder-Mead on (ln Kp, ln Kv), projected onto the box",
            rel_tol: s.rel_tol,
            refinements: r.refinements.iter().map(|x| RefinementReport::new(x, SearchedValue::Objective)).collect(),
            best: r.best,
            at_box_boundary: r.at_box_boundary,
            evaluations: r.evaluations,
            search_seconds: seconds,
            screened: None,
            constraints: None,
        }
    }

    /// The screened search: the grid and the Nelder–Mead runs are on the bound (`grid_values`
    /// says so; `grid_certified` counts the points where the loop is stable at τ = 0).
    pub fn screened(
        r: &ScreenedResult,
        s: &SearchSettings,
        sc: &ScreenSettings,
        objective: &'static str,
        seconds: f64,
        lkf_solves: usize,
    ) -> Self {
        let mut report = SearchReport::full(&r.screen, s, objective, seconds);
        report.method = SearchMode::Screened;
        report.grid_values = SearchedValue::Bound;
        report.refinement = "Nelder-Mead on the bound from the best grid points; the objective at their ends (candidates); \
                             compass search on the objective from the best, skipping points whose bound does not beat the incumbent";
        report.refinements = r.screen.refinements.iter().map(|x| RefinementReport::new(x, SearchedValue::Bound)).collect();
        report.refinements.extend(r.refinement.iter().map(|x| RefinementReport::new(x, SearchedValue::Objective)));
        report.best = r.best;
        report.at_box_boundary = r.at_box_boundary;
        report.evaluations = r.bound_evaluations + r.objective_evaluations;
        report.screened = Some(ScreenedReport {
            bound: "exact delay margin of the nominal loop (no solver; no LKF certificate can exceed it)",
            compass_min_step: sc.min_step,
            candidates: r.candidates.clone(),
            bound_evaluations: r.bound_evaluations,
            objective_evaluations: r.objective_evaluations,
            lkf_solves,
            untried_grid_points: r.untried_grid_points,
            max_grid_tries: sc.max_grid_tries,
        });
        report
    }
}

/// What a search found, whichever method.
#[derive(Debug, Clone)]
pub struct Found {
    /// The best point (value `None`: nothing certified anywhere evaluated).
    pub best: Point,
    /// The best gains lie on the box boundary.
    pub at_box_boundary: bool,
    /// Evaluations in all.
    pub evaluations: usize,
    /// What the search did.
    pub report: SearchReport,
}

/// The answer of `design`.
#[derive(Debug, Clone, Serialize)]
pub struct DesignOutcome {
    /// Where the graph came from (a path), when the caller says.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub graph: Option<String>,
    /// Number of vehicles.
    pub n: usize,
    /// `delay`, `l2` or `decay`.
    pub objective: DesignObjective,
    /// The criterion (its `--criterion` name).
    pub criterion: String,
    /// The required delay τ \[s\].
    pub tau: f64,
    /// The requested τ is certified (re-checked from the gains file).
    pub certified: bool,
    /// The designed gains file (`None` when nothing was certified anywhere in the box).
    pub gains: Option<Gains>,
    /// Delay bounds of the designed gains (empty when there are none).
    #[serde(flatten)]
    pub bounds: Bounds,
    /// The criterion's check of the gains file (at τ, or at τ* when τ > τ*); `None` without gains.
    pub certificate: Option<CheckReport>,
    /// What the search did.
    pub search: SearchReport,
    /// `--validate`: what the simulation measured; `None` when not requested or not simulated
    /// (`notes` says why).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub validation: Option<Validation>,
    /// For `l2` and `decay`: the `performance` outcome of the designed gains at τ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub performance: Option<PerformanceOutcome>,
    /// The conclusion and remarks (search box, constraints, stiffness, validation).
    pub notes: Vec<String>,
    /// The largest delay the criterion certifies for the designed gains (absent for Theorem 1).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tau_star: Option<f64>,
    /// The objective at the designed gains (τ*, or Theorem 1's margin).
    #[serde(skip)]
    pub value: Option<f64>,
    /// What `value` is in a report ([`Criterion::value_name`]: `tau*`, `margin t`).
    #[serde(skip)]
    pub value_name: &'static str,
    /// `l2` and `decay` when no gains in the box meet the search's constraints: the largest delay
    /// the criterion certifies anywhere in the box, and where (the `--objective delay` search).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub criterion_best: Option<CriterionBest>,
}

/// The best a criterion reaches in the box (`criterion_best`): the largest delay it certifies,
/// found by the search `--objective delay` runs.
#[derive(Debug, Clone, Serialize)]
pub struct CriterionBest {
    /// The largest certified delay τ* in seconds; `None` when the criterion certifies no delay at any
    /// point evaluated.
    pub tau_star: Option<f64>,
    /// Kp of that point (`None` with `tau_star`).
    pub kp: Option<f64>,
    /// Kv of that point (`None` with `tau_star`).
    pub kv: Option<f64>,
    /// Evaluations of that search.
    pub evaluations: usize,
    /// Grid points of that search never tried (its tries ran out first): with `tau_star` `None`,
    /// "nothing certified" is then about the points tried only.
    pub untried_grid_points: usize,
}

/// What `--validate` measured: the default scenario's simulation (its keys at the top level)
/// and, for `l2` and `decay`, the nominal loop's measured decay rate and L2 gain beside the
/// certified ones.
#[derive(Debug, Clone, Serialize)]
pub struct Validation {
    /// The default scenario's summary (flattened: its keys are this object's).
    #[serde(flatten)]
    pub scenario: Summary,
    /// `l2` and `decay`: the measured decay rate and L2 gain; `None` otherwise, or when the loop is
    /// unstable at τ or the measurement failed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub performance: Option<MeasuredPerformance>,
}

/// How many points of a performance search met each constraint (atomic: the grid and the
/// Nelder–Mead starts run in parallel; the counts do not depend on the order).
#[derive(Debug, Default)]
struct Tally {
    keeps_margin: AtomicUsize,
    certified: AtomicUsize,
}

/// The exact performance objective at (Kp, Kv), to maximize: the decay rate, or −(L2 gain);
/// `None` where a constraint fails — the exact delay margin is below `delay_factor · τ`, or (with
/// `with_criterion`) the request's criterion does not certify `delay_factor · τ`
/// ([`Criterion::certifies_at`]; its certificates cover every delay up to the one certified, so
/// τ too) — or where the loop is unstable at τ.
fn performance_objective(request: &DesignRequest, kp: f64, kv: f64, with_criterion: bool, tally: &Tally) -> Result<Option<f64>, AppError> {
    use crate::delay::{tracking_decay_rate, tracking_exact_margin, tracking_l2_gain_of_stable_loop, DelayError, DelayMargin};
    let (g, tau) = (&request.graph, request.tau);
    // The constraint: stable for every delay in [0, k τ], k ≥ 1 (so in particular at τ).
    let keeps_margin = match tracking_exact_margin(g, kp, kv)?.margin {
        DelayMargin::Finite { tau: margin, .. } => margin >= request.delay_factor * tau && margin > tau,
        DelayMargin::StableForAllDelays => true,
        DelayMargin::UnstableAtZero => false,
    };
    if !keeps_margin {
        return Ok(None);
    }
    tally.keeps_margin.fetch_add(1, Ordering::Relaxed);
    // The criterion's certificate of [0, k τ]: the design is for gains it certifies, not only
    // stable ones ([`performance_search`] asks for it when the margin alone is not enough).
    if with_criterion {
        if !request.criterion.certifies_at(g, kp, kv, request.certified_floor(), request)? {
            return Ok(None);
        }
        tally.certified.fetch_add(1, Ordering::Relaxed);
    }
    let value = match request.objective {
        // A rate within its resolution of 0 is no value to rank (docs/performance.md).
        DesignObjective::Decay => tracking_decay_rate(g, kp, kv, tau).map(|d| d.resolved().then_some(d.exact)),
        _ => tracking_l2_gain_of_stable_loop(g, kp, kv, tau, request.effort_weight).map(|l2| l2.exact.map(|gamma| -gamma)),
    };
    match value {
        // Gains so fast that the discretization cannot resolve them at this τ: outside the search.
        Err(DelayError::DelayTooLong { .. }) => Ok(None),
        // A loop numerically on the axis (Kp near 0): its L2 gain is not finite, no candidate.
        Err(DelayError::SingularOnAxis { .. } | DelayError::RateNotResolved { .. }) => Ok(None),
        other => Ok(other?),
    }
}

/// Runs the search for the request's objective, with progress events for a bar.
pub fn search(request: &DesignRequest, progress: &(dyn Fn(Progress) + Sync)) -> Result<Found, AppError> {
    if request.objective == DesignObjective::UltimateBound {
        return Err(AppError::invalid("objective", "ultimate-bound: see crate::app::adaptive_design::design_ultimate_bound"));
    }
    if request.objective == DesignObjective::Robust {
        return Err(AppError::invalid(
            "objective",
            "robust needs a scenario: run `uuvlmi design --objective robust --scenario S` (app::robust_design)",
        ));
    }
    if request.objective != DesignObjective::Delay {
        return performance_search(request, progress);
    }
    delay_search(request, progress)
}

/// The search of `l2` and `decay` under both constraints (the exact margin, the criterion's
/// certificate of `delay_factor × τ`), the certificate applied lazily: the search runs under the
/// margin alone and the criterion checks its best point; if it certifies it, that point is the
/// best under both constraints too (every point they admit, the margin admits). Otherwise the
/// search runs again with the certificate required at every point that keeps the margin.
fn performance_search(request: &DesignRequest, progress: &(dyn Fn(Progress) + Sync)) -> Result<Found, AppError> {
    let started = Instant::now();
    let required = request.certified_floor();
    let run = |with_criterion: bool, tally: &Tally| {
        design::search(|kp: f64, kv: f64| performance_objective(request, kp, kv, with_criterion, tally), &request.search, progress)
    };
    let name = match request.objective {
        DesignObjective::Decay => {
            "exact decay rate at tau, with the exact margin >= delay_factor x tau and the criterion certifying delay_factor x tau"
        }
        _ => "minus the exact L2 gain at tau, with the exact margin >= delay_factor x tau and the criterion certifying delay_factor x tau",
    };
    let tally = Tally::default();
    let first = run(false, &tally)??;
    let margin_only = first.best;
    let certifies_best = match margin_only.value {
        Some(_) => request.criterion.certifies_at(&request.graph, margin_only.kp, margin_only.kv, required, request)?,
        None => false,
    };
    let constraints = |checked_at, uncertified_best, tally: Tally, checks: usize, certified: usize| ConstraintReport {
        exact_margin_at_least: required,
        certified_by: request.criterion.name(),
        certified_at: required,
        criterion_checked_at: checked_at,
        uncertified_best,
        keeps_margin: tally.keeps_margin.into_inner(),
        criterion_checks: checks,
        certified,
    };
    if margin_only.value.is_none() || certifies_best {
        let mut report = SearchReport::full(&first, &request.search, name, started.elapsed().as_secs_f64());
        let (checked_at, checks) = if certifies_best { (CheckedAt::BestPoint, 1) } else { (CheckedAt::Nowhere, 0) };
        report.constraints = Some(constraints(checked_at, None, tally, checks, checks));
        return Ok(Found { best: first.best, at_box_boundary: first.at_box_boundary, evaluations: first.evaluations, report });
    }
    let tally = Tally::default();
    let r = run(true, &tally)??;
    let evaluations = first.evaluations + r.evaluations;
    let mut report = SearchReport::full(&r, &request.search, name, started.elapsed().as_secs_f64());
    report.evaluations = evaluations;
    let (checks, certified) = (tally.keeps_margin.load(Ordering::Relaxed), tally.certified.load(Ordering::Relaxed));
    report.constraints = Some(constraints(CheckedAt::EveryPoint, Some(margin_only), tally, checks, certified));
    Ok(Found { best: r.best, at_box_boundary: r.at_box_boundary, evaluations, report })
}

/// The search for the criterion's own objective (the largest certified delay, or Theorem 1's
/// margin): `--objective delay`, and what the performance objectives report when no gains meet
/// their constraints.
fn delay_search(request: &DesignRequest, progress: &(dyn Fn(Progress) + Sync)) -> Result<Found, AppError> {
    let criterion = request.criterion.as_ref();
    if request.mode == SearchMode::Screened {
        return criterion.screened_search(&request.graph, request, progress);
    }
    let started = Instant::now();
    let objective = |kp: f64, kv: f64| criterion.objective(&request.graph, kp, kv, request);
    let r = design::search(objective, &request.search, progress)??;
    let report = SearchReport::full(&r, &request.search, criterion.objective_name(), started.elapsed().as_secs_f64());
    Ok(Found { best: r.best, at_box_boundary: r.at_box_boundary, evaluations: r.evaluations, report })
}

/// Designs gains (module docs); `progress` receives the search's events.
pub fn design(request: &DesignRequest, progress: &(dyn Fn(Progress) + Sync)) -> Result<DesignOutcome, AppError> {
    let _export = crate::app::export::export_scope(request.export_sdpa.as_deref(), &format!("design-{}", request.criterion.name()))?;
    let found = search(request, progress)?;
    let mut notes: Vec<String> = request.objective_note.iter().chain(&request.box_note).cloned().collect();
    if found.at_box_boundary {
        let b = &request.search.bounds;
        notes.push(format!(
            "the best gains lie on the boundary of the search box (Kp in [{}, {}], Kv in [{}, {}]): a larger box may do better (--kp-range, --kv-range)",
            b.kp.0, b.kp.1, b.kv.0, b.kv.1
        ));
    }
    let criterion = request.criterion.as_ref();
    let designed: Option<Designed> = match found.best.value {
        Some(_) => Some(criterion.complete(&request.graph, found.best.kp, found.best.kv, request)?),
        None => None,
    };
    let mut criterion_best = None;
    match (&designed, &found.report.constraints) {
        (None, Some(constraints)) => {
            let best = delay_search(request, progress)?;
            let best = CriterionBest {
                tau_star: best.best.value,
                kp: best.best.value.map(|_| best.best.kp),
                kv: best.best.value.map(|_| best.best.kv),
                evaluations: best.evaluations,
                untried_grid_points: best.report.screened.as_ref().map_or(0, |r| r.untried_grid_points),
            };
            notes.extend(unmet_constraints(request, constraints, &best, found.evaluations));
            criterion_best = Some(best);
        }
        _ => notes.push(criterion.conclusion(designed.as_ref(), request.tau, found.evaluations)),
    }
    if let Some(r) = found.report.screened.as_ref().filter(|r| r.untried_grid_points > 0 && designed.is_none()) {
        notes.push(format!(
            "{} grid points were not tried: when no point certifies, the tries stop after {} (largest exact margin first), so \
             'nothing certified' is about the points tried",
            r.untried_grid_points, r.max_grid_tries
        ));
    }
    let bounds = match &designed {
        Some(d) => bounds::compute(&request.methods, &request.graph, &d.gains, request.bounds_order)?,
        None => Bounds::default(),
    };
    let performance = match (&designed, request.objective) {
        (Some(d), DesignObjective::L2 | DesignObjective::Decay) => {
            let outcome =
                performance(&PerformanceRequest::new(request.graph.clone(), d.gains.clone(), request.tau, request.effort_weight, None)?)?;
            notes.push(constraint_note(request, d.value));
            Some(outcome)
        }
        _ => None,
    };
    if let Some(note) = designed.as_ref().and_then(|d| stiffness_note(&d.gains)) {
        notes.push(note);
    }
    let validation = match (&designed, request.validate) {
        (Some(d), true) => 'validation: {
            let (law, mut estimator) = criterion.simulated_loop();
            if estimator == sim::Estimator::Adaptive && law == sim::Law::Theorem2 && d.gains.r.is_none() {
                // Gains without the update law's r (Theorem 2 certifies no delay for them): the
                // nominal loop the criterion covers, with the target acceleration known.
                estimator = sim::Estimator::Known;
                notes.push("validation: the gains have no update law (r), so the nominal loop was simulated (estimator known)".into());
            }
            let scenario = match sim::validate_with(&request.graph, &d.gains, law, request.tau, estimator) {
                Ok(scenario) => scenario,
                Err(e) => {
                    // The design stands; only its simulation could not run.
                    notes.push(format!("validation: not simulated: {e}"));
                    break 'validation None;
                }
            };
            let measured = performance.as_ref().filter(|p| p.stable).map(|p| measured::measure(&request.graph, p));
            let performance = match measured {
                Some(Err(e)) => {
                    notes.push(format!("validation: the nominal loop's performance was not measured: {e}"));
                    None
                }
                other => other.and_then(Result::ok),
            };
            Some(Validation { scenario, performance })
        }
        _ => None,
    };
    Ok(DesignOutcome {
        graph: None,
        n: request.graph.n(),
        objective: request.objective,
        performance,
        criterion: criterion.name(),
        tau: request.tau,
        certified: designed.as_ref().is_some_and(|d| d.certified),
        value: designed.as_ref().map(|d| d.value),
        tau_star: designed.as_ref().filter(|_| request.tau > 0.0).map(|d| d.value),
        value_name: criterion.value_name(),
        criterion_best,
        gains: designed.as_ref().map(|d| d.gains.clone()),
        bounds,
        certificate: designed.map(|d| d.certificate),
        search: found.report,
        validation,
        notes,
    })
}

/// The notes of a performance design whose search accepted no point: which constraint failed
/// (the exact margin everywhere, or the criterion's certificate at k τ where the margin held),
/// then the NOT CERTIFIED conclusion with the best the criterion reaches in the box.
fn unmet_constraints(request: &DesignRequest, c: &ConstraintReport, best: &CriterionBest, evaluations: usize) -> Vec<String> {
    let label = request.criterion.label();
    let (k, objective) = (request.delay_factor, request.objective.name());
    let tau = request.tau;
    let tau_text = crate::report::number(tau);
    let why = if c.keeps_margin == 0 {
        format!(
            "no gains in the box keep the exact delay margin >= {k} x tau = {} s (the {objective} objective's constraint; \
             {evaluations} points evaluated): a larger box, a smaller --delay-factor, or --objective delay (the largest certified delay)",
            crate::report::number(c.exact_margin_at_least)
        )
    } else if c.criterion_checks == 0 {
        format!(
            "{} of the {evaluations} points evaluated keep the exact delay margin >= {k} x tau = {} s, but the {objective} objective \
             has a value at none of them (a gain or rate floating point does not resolve, e.g. with Kp near 0), so {label} was \
             checked at none",
            c.keeps_margin,
            crate::report::number(c.exact_margin_at_least)
        )
    } else {
        format!(
            "{} of the {evaluations} points evaluated keep the exact delay margin >= {k} x tau = {} s, but {label} certifies \
             {k} x tau = {} s at none of them (the {objective} objective accepts only gains the criterion certifies up to {k} x tau)",
            c.keeps_margin,
            crate::report::number(c.exact_margin_at_least),
            crate::report::number(c.certified_at)
        )
    };
    let reach = match (best.tau_star, best.kp, best.kv) {
        (Some(t), Some(kp), Some(kv)) => format!(
            "NOT CERTIFIED: no gains in the box meet the {objective} objective's constraints at tau = {tau_text}; the best {label} reaches \
             in the box is tau* = {t:.9} at Kp = {kp:.6}, Kv = {kv:.6} (the --objective delay search, {} evaluations){}",
            best.evaluations,
            match t {
                t if t >= c.certified_at => ": --objective delay designs for it".to_string(),
                t if t >= tau =>
                    format!(": --delay-factor {} or --objective delay certifies tau", ((t / tau * 1e4).floor() / 1e4).max(1.0)),
                _ => String::new(),
            }
        ),
        _ => format!(
            "NOT CERTIFIED: no gains in the box meet the {objective} objective's constraints at tau = {tau_text}, and {label} certifies no \
             delay for any gains the --objective delay search evaluated ({} evaluations)",
            best.evaluations
        ),
    };
    vec![why, reach]
}

/// Says when Theorem 2's ρ1 makes the update law (37) stiff at `simulate`'s default step, and
/// what that means: the file still runs (the simulator integrates that linear part exactly), but
/// the estimate is pulled to zero within 1/ρ1 s, so the law hardly adapts.
fn stiffness_note(gains: &Gains) -> Option<String> {
    let rho1 = gains.rho1?;
    let dt = 1e-3;
    (sim::rk4_amplification(num_complex::Complex64::new(-rho1 * dt, 0.0)) > 1.0).then(|| {
        format!(
            "rho1 = {rho1:.4e} (what Theorem 2's C3 needs at tau*) makes the update law stiff: rho1 x dt = {:.1} at simulate's default \
             dt = 1 ms, beyond RK4's stability (2.785 on the real axis); simulate integrates that linear part exactly (exponential integrator), so \
             the gains file runs at the default step, but the leakage pulls the estimate to 0 within 1/rho1 = {:.2e} s: the law \
             hardly adapts (check --criterion adaptive certifies the adaptive loop with a chosen rho1 instead)",
            rho1 * dt,
            1.0 / rho1
        )
    })
}

/// Whether the designed loop's certified delay covers the constraint [0, k τ].
fn constraint_note(request: &DesignRequest, certified_delay: f64) -> String {
    let required = request.delay_factor * request.tau;
    if certified_delay >= required {
        format!(
            "delay constraint: certified tau* = {certified_delay:.6} s >= {} x tau = {} s",
            request.delay_factor,
            crate::report::number(required)
        )
    } else {
        format!(
            "delay constraint NOT certified: the exact margin is >= {} s but the certificate reaches tau* = {certified_delay:.6} s \
             (< {} x tau)",
            crate::report::number(required),
            request.delay_factor
        )
    }
}
