//! Gains for a set of graphs (`uuvlmi design --graphs SET --tau T`): one Kp, Kv for every
//! member, maximizing the delay certified for arbitrary switching among them by one common
//! Bessel–Legendre functional ([`crate::varying::tvd_problem_common`]).
//!
//! The search is `design`'s screened search (`crate::search::screened_search`) with the set's
//! quantities in place of one graph's: the bound is the smallest exact stability-window end of
//! the members (no common certificate can exceed it, and it needs no solver), the objective the
//! common functional's largest certified delay, asked only whether it beats the incumbent.
//! Above order [`SCREENING_ORDER`] it runs in two stages, since every solve of a high-order
//! common functional over many graphs takes seconds: the box is searched at order 1, then the
//! design's order searches a box of ±[`POLISH_HALF_WIDTH`] (in `ln`) about the best gains, with
//! a coarser compass step. The designed gains are the best the design's order certified (never
//! the screening stage's value); the screening stage is reported as `screening`. The
//! designed gains are then re-checked by the `margin --graphs` route ([`switching`]: every order,
//! each member's exact margin) and by one verified solve at the requested delay.
//!
//! JSON: `graphs`, `n`, `criterion`, `tau`, `certified`, `gains` (the file `--out` writes; `null`
//! when nothing was certified), `tau_star` (the switching delay certified at the designed gains),
//! `max_tau` and `details` (the `margin --graphs` outcome at the designed gains), `at_tau` (the
//! verified solve at the requested delay), `search`, `screening` (two stages only), `notes`.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use serde::Serialize;

use crate::app::criterion;
use crate::app::design::{
    check_count, check_range, shrunk_box_note, DesignObjective, DesignOptions, SearchMode, SearchReport, MAX_GRID, MAX_STARTS,
};
use crate::app::error::require;
use crate::app::switching::{
    set_loops, set_settings, switching, validate_set, SwitchingDetails, SwitchingMaxTau, SwitchingRequest, DEFAULT_SET_ORDER,
};
use crate::app::time_varying::VariationSpec;
use crate::app::AppError;
use crate::search::{self, Progress, ScreenSettings, SearchBox, SearchSettings};
use crate::varying::{check_common, DelayRange, TvdSettings};
use crate::varying::{max_set_range_end, max_set_range_end_above, ActiveSet};
use crate::{Gains, Graph};

const OBJECTIVE: &str = "largest delay certified for arbitrary switching among the graphs by one Bessel-Legendre functional \
                         (nominal loops, verified), screened by the smallest exact margin of the members";

/// A validated request: the set, the required delay, the order and the search.
#[derive(Debug, Clone)]
pub struct SwitchingDesignRequest {
    /// The set's graphs, named, all with the same number of vehicles.
    pub graphs: Vec<(String, Graph)>,
    /// The required delay: certified when the common functional holds for every constant delay
    /// in `[0, tau]` at the designed gains.
    pub tau: f64,
    /// Order of the common Bessel–Legendre functional.
    pub order: usize,
    /// The search box (within every member's gain limit), grid and starts.
    pub search: SearchSettings,
    /// How the delay varies (a constant delay in `[0, τ2]`, like `margin --graphs` by default).
    pub variation: VariationSpec,
    /// The default search box shrunk to the members' smallest gain limit, when it was (the
    /// user did not write it: said in a note, not refused).
    pub box_note: Option<String>,
}

impl SwitchingDesignRequest {
    /// Validates the set and the design options that apply to it; the others (another objective,
    /// `search = full`, `methods`, `validate`) are refused naming the option.
    pub fn new(graphs: Vec<(String, Graph)>, tau: f64, options: &DesignOptions) -> Result<Self, AppError> {
        let tau = require("tau", tau, 0.0, true)?;
        let order = match &options.criterion {
            None => DEFAULT_SET_ORDER,
            Some(name) => {
                let c = criterion::parse(name).map_err(|e| AppError::invalid("criterion", e))?;
                c.set_order().ok_or_else(|| {
                    AppError::invalid("criterion", format!("{}: a set of graphs is designed with bessel-legendre[:N] only", c.name()))
                })?
            }
        };
        validate_set(&graphs, order)?;
        let refused = [
            ("objective", options.objective.is_some_and(|o| o != DesignObjective::Delay)),
            ("search", options.search == Some(SearchMode::Full)),
            ("methods", options.methods.is_some()),
            ("validate", options.validate),
            ("export_sdpa", options.export_sdpa.is_some()),
        ];
        if let Some((field, _)) = refused.iter().find(|r| r.1) {
            return Err(AppError::invalid(field, "not available with graphs (a set is designed for its switching delay, screened search)"));
        }
        let limit = graphs.iter().map(|(_, g)| g.max_gain()).fold(f64::INFINITY, f64::min);
        let search = SearchSettings {
            bounds: SearchBox {
                kp: check_range("kp_range", options.kp_range, SearchBox::default().kp, limit)?,
                kv: check_range("kv_range", options.kv_range, SearchBox::default().kv, limit)?,
            },
            grid: check_count("grid", options.grid, 2, MAX_GRID)?,
            starts: check_count("starts", options.starts, 1, MAX_STARTS)?,
            ..SearchSettings::default()
        };
        let box_note = shrunk_box_note((options.kp_range, options.kv_range), &search.bounds, limit, "every graph of the set");
        Ok(SwitchingDesignRequest { graphs, tau, order, search, variation: VariationSpec::new(Some(0.0), None)?, box_note })
    }
}

/// The verified solve at the requested delay.
#[derive(Debug, Clone, Serialize)]
pub struct SetAtTau {
    /// The requested delay \[s\].
    pub tau: f64,
    /// The common functional holds for every constant delay in `[0, tau]` (verified).
    pub certified: bool,
    /// The `lmi` crate's verdict (`Certified` only after its independent check).
    pub verdict: String,
    /// The margin ε every LMI was required to hold with.
    pub margin: f64,
}

/// The answer of `design --graphs`.
#[derive(Debug, Clone, Serialize)]
pub struct SwitchingDesignOutcome {
    /// Where the set came from (a path), when the caller says.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub graph_set: Option<String>,
    /// The members' names, in the set's order.
    pub graphs: Vec<String>,
    /// Number of vehicles (of every member).
    pub n: usize,
    /// What the search maximizes: `switching delay`.
    pub objective: &'static str,
    /// `bessel-legendre:N`, N the order of the common functional.
    pub criterion: String,
    /// The requested delay τ \[s\].
    pub tau: f64,
    /// The requested τ is certified for arbitrary switching (`at_tau`, re-solved at the gains).
    pub certified: bool,
    /// The designed gains file; `None` when the search certified nothing in the box.
    pub gains: Option<Gains>,
    /// The largest switching delay certified at the designed gains (the `margin --graphs`
    /// route's value at the design's order).
    pub tau_star: Option<f64>,
    /// `margin --graphs` at the designed gains: each member's exact margin, the smallest, and
    /// the certified switching delay of every order up to the design's.
    pub max_tau: Option<SwitchingMaxTau>,
    /// The searches of `margin --graphs` at the designed gains; `None` without gains.
    pub details: Option<SwitchingDetails>,
    /// The verified solve at the requested delay; `None` without gains.
    pub at_tau: Option<SetAtTau>,
    /// What the search did (at an order above [`SCREENING_ORDER`]: the polishing stage, whose box
    /// is the one about the screening stage's best gains).
    pub search: SearchReport,
    /// At an order above [`SCREENING_ORDER`]: the screening stage over the whole box.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub screening: Option<ScreeningStage>,
    /// The conclusion and remarks (search box, untried grid points).
    pub notes: Vec<String>,
}

/// Orders above this are designed in two stages (module docs): the box is searched with the
/// common functional of this order, then the design's order polishes the best point.
pub const SCREENING_ORDER: usize = 1;

/// Half-width of the polishing stage's box about the screening stage's best gains, in `ln Kp`
/// and `ln Kv` (±15 %): the orders' optima are close on the shipped sets (docs/time-varying.md).
pub const POLISH_HALF_WIDTH: f64 = 0.15;

/// The design's order polishes the screening stage's best gains only when it certifies at least
/// this much more there (relative): below it the orders agree, and so do their optima.
pub const POLISH_GAIN: f64 = 0.01;

/// What bounds a set's certified delay in the screened search.
const SET_BOUND: &str = "smallest exact delay margin of the members (no solver; no common certificate can exceed it)";

/// Smallest compass step of the polishing stage, in `ln` units (a 2 % change of a gain): finer
/// steps at a high order cost seconds each and move the certified delay by less than `rel_tol`.
pub const POLISH_MIN_STEP: f64 = 0.02;

/// Designs one pair of gains for the set (module docs); `progress` receives the search's events.
pub fn switching_design(
    request: &SwitchingDesignRequest,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<SwitchingDesignOutcome, AppError> {
    let started = Instant::now();
    let order = request.order;
    let settings = set_settings();
    let screen = ScreenSettings::default();
    let solves = AtomicUsize::new(0);
    let (r, mut report, screening, stage_note) = staged_search(request, &settings, &screen, progress, &solves, started)?;
    let mut notes: Vec<String> = request.box_note.iter().cloned().collect();
    notes.extend(stage_note);
    let at_request_boundary = on_boundary(&request.search.bounds, r.best.kp, r.best.kv);
    if r.at_box_boundary && !at_request_boundary {
        notes.push(format!(
            "the best order-{order} gains lie on the boundary of the polishing box: the order-{order} optimum may lie further from the \
             order-{SCREENING_ORDER} one"
        ));
    }
    report.at_box_boundary = at_request_boundary;
    if at_request_boundary {
        let b = &request.search.bounds;
        notes.push(format!(
            "the best gains lie on the boundary of the search box (Kp in [{}, {}], Kv in [{}, {}]): a larger box may do better (--kp-range, --kv-range)",
            b.kp.0, b.kp.1, b.kv.0, b.kv.1
        ));
    }
    let criterion = format!("bessel-legendre:{order}");
    let mut outcome = SwitchingDesignOutcome {
        graph_set: None,
        graphs: request.graphs.iter().map(|g| g.0.clone()).collect(),
        n: request.graphs[0].1.n(),
        objective: "switching delay",
        criterion,
        tau: request.tau,
        certified: false,
        gains: None,
        tau_star: None,
        max_tau: None,
        details: None,
        at_tau: None,
        search: report,
        screening,
        notes,
    };
    if r.best.value.is_none() {
        let untried = match r.untried_grid_points {
            0 => String::new(),
            k => format!("; {k} grid points were not tried (the tries stop after {}, largest margin first)", screen.max_grid_tries),
        };
        outcome.notes.push(format!(
            "NOT CERTIFIED: the order-{order} common functional certifies no delay for any gains evaluated in the box ({} evaluations{untried})",
            outcome.search.evaluations
        ));
        return Ok(outcome);
    }
    recheck(request, Gains::pd(r.best.kp, r.best.kv), &settings, &mut outcome)?;
    Ok(outcome)
}

/// The search behind [`switching_design`]: at [`SCREENING_ORDER`] or below, one screened search
/// at the design's order. Above it, the screening order searches the box; the design's order is
/// then evaluated at its best gains (by the hierarchy it certifies at least the same delay, one
/// solve; then the search above it), and only when it certifies [`POLISH_GAIN`] more does a
/// polishing search at the design's order run in the box of ±[`POLISH_HALF_WIDTH`] about them
/// (the optimum can move only when the orders differ). Returns the final result, its report,
/// the screening stage and a note saying what ran.
#[allow(clippy::type_complexity)]
fn staged_search(
    request: &SwitchingDesignRequest,
    settings: &TvdSettings,
    screen: &ScreenSettings,
    progress: &(dyn Fn(Progress) + Sync),
    solves: &AtomicUsize,
    started: Instant,
) -> Result<(search::ScreenedResult, SearchReport, Option<ScreeningStage>, Option<String>), AppError> {
    let order = request.order;
    let report_of = |r: &search::ScreenedResult, box_settings: &SearchSettings, sc: &ScreenSettings, solves: usize, since: Instant| {
        let mut report = SearchReport::screened(r, box_settings, sc, OBJECTIVE, 0.0, solves);
        report.search_seconds = since.elapsed().as_secs_f64();
        if let Some(s) = report.screened.as_mut() {
            s.bound = SET_BOUND;
        }
        report
    };
    if order <= SCREENING_ORDER {
        let r = search_at_order(request, order, &request.search, screen, settings, progress, solves)?;
        let report = report_of(&r, &request.search, screen, solves.load(Ordering::Relaxed), started);
        return Ok((r, report, None, None));
    }
    let mut first = search_at_order(request, SCREENING_ORDER, &request.search, screen, settings, progress, solves)?;
    let stage = ScreeningStage {
        order: SCREENING_ORDER,
        search: report_of(&first, &request.search, screen, solves.load(Ordering::Relaxed), started),
    };
    let (Some(v1), best) = (first.best.value, first.best) else {
        // Nothing certified at the screening order: the design's order searches the whole box.
        let since = (Instant::now(), solves.load(Ordering::Relaxed));
        let r = search_at_order(request, order, &request.search, screen, settings, progress, solves)?;
        let report = report_of(&r, &request.search, screen, solves.load(Ordering::Relaxed) - since.1, since.0);
        let note = format!("the order-{SCREENING_ORDER} screening certified nothing in the box: order {order} searched it");
        return Ok((r, report, Some(stage), Some(note)));
    };
    let since = (Instant::now(), solves.load(Ordering::Relaxed));
    let seed = Mutex::new(ActiveSet::new());
    let at_best = set_delay_above(request, order, settings, (best.kp, best.kv), v1, &seed, solves)?;
    let gain = at_best.map(|v| v / v1 - 1.0);
    if let Some(g) = gain.filter(|&g| g < POLISH_GAIN) {
        first.best.value = at_best;
        let report = report_of(&first, &request.search, screen, solves.load(Ordering::Relaxed) - since.1, since.0);
        let note = format!(
            "searched in two stages: the order-{SCREENING_ORDER} common functional over the box ({} evaluations, {:.1} s); at its best \
             gains order {order} certifies {:.4} % more ({:.6} s against {v1:.6} s), below the {:.0} % that would start a polishing \
             search at order {order} ({:.1} s)",
            stage.search.evaluations,
            stage.search.search_seconds,
            100.0 * g,
            at_best.unwrap_or(v1),
            100.0 * POLISH_GAIN,
            report.search_seconds
        );
        return Ok((first, report, Some(stage), Some(note)));
    }
    let polish =
        SearchSettings { bounds: polish_box(&request.search.bounds, best.kp, best.kv), grid: 2, starts: 1, ..request.search.clone() };
    let polish_screen = ScreenSettings { min_step: POLISH_MIN_STEP, ..screen.clone() };
    let mut r = search_at_order(request, order, &polish, &polish_screen, settings, progress, solves)?;
    if better_than(at_best, r.best.value) {
        // The polish starts from the box's corners; the screening stage's best is kept if better.
        r.best = search::Point { value: at_best, ..best };
    }
    let report = report_of(&r, &polish, &polish_screen, solves.load(Ordering::Relaxed) - since.1, since.0);
    let note = format!(
        "searched in two stages: the order-{SCREENING_ORDER} common functional over the box ({} evaluations, {:.1} s), then order \
         {order} within ±{:.0} % of its best gains ({} evaluations, {:.1} s)",
        stage.search.evaluations,
        stage.search.search_seconds,
        100.0 * POLISH_HALF_WIDTH,
        report.evaluations,
        report.search_seconds
    );
    Ok((r, report, Some(stage), Some(note)))
}

/// `a` is a value and beats `b` (or `b` has none).
fn better_than(a: Option<f64>, b: Option<f64>) -> bool {
    match (a, b) {
        (Some(a), Some(b)) => a > b,
        (Some(_), None) => true,
        _ => false,
    }
}

/// The first stage of a two-stage design: the order it searched the box with, and its search.
#[derive(Debug, Clone, Serialize)]
pub struct ScreeningStage {
    /// The common functional's order of this stage ([`SCREENING_ORDER`]).
    pub order: usize,
    /// Its search over the requested box.
    pub search: SearchReport,
}

/// The screened search of the box `box_settings` with the order-`order` common functional as the
/// objective and the members' smallest exact margin as the bound; counts the LMI solves.
#[allow(clippy::too_many_arguments)]
fn search_at_order(
    request: &SwitchingDesignRequest,
    order: usize,
    box_settings: &SearchSettings,
    screen: &ScreenSettings,
    settings: &TvdSettings,
    progress: &(dyn Fn(Progress) + Sync),
    solves: &AtomicUsize,
) -> Result<search::ScreenedResult, AppError> {
    let spec = request.variation;
    let bound = |kp: f64, kv: f64| -> Result<Option<f64>, AppError> {
        Ok(set_loops(&request.graphs, kp, kv, spec.tau_min, settings.h_cap)?.upper.ok())
    };
    // The conditions that bound one evaluation usually bound the next (the binding members and
    // vertices change little with the gains): each evaluation starts from the last one's.
    let seed = Mutex::new(ActiveSet::new());
    let objective = |kp: f64, kv: f64, floor: f64| set_delay_above(request, order, settings, (kp, kv), floor, &seed, solves);
    search::screened_search(bound, objective, box_settings, screen, progress)?
}

/// The largest delay the order-`order` common functional certifies at `gains` when it is above
/// `floor` (`floor = 0`: whenever certified), `None` otherwise; `seed` carries the conditions
/// that bound one evaluation to the next, `solves` counts the LMI solves.
fn set_delay_above(
    request: &SwitchingDesignRequest,
    order: usize,
    settings: &TvdSettings,
    (kp, kv): (f64, f64),
    floor: f64,
    seed: &Mutex<ActiveSet>,
    solves: &AtomicUsize,
) -> Result<Option<f64>, AppError> {
    let spec = request.variation;
    let loops = set_loops(&request.graphs, kp, kv, spec.tau_min, settings.h_cap)?;
    let Ok(upper) = loops.upper else { return Ok(None) };
    let mut active = seed.lock().map_or_else(|_| ActiveSet::new(), |s| s.clone());
    let before = active.solves;
    let (systems, tau_min, rate) = (&loops.systems, spec.tau_min, spec.rate);
    let found = if floor > tau_min {
        max_set_range_end_above(systems, order, tau_min, rate, upper, floor, &mut active, settings)?
    } else {
        Some(max_set_range_end(systems, order, tau_min, rate, upper, None, &mut active, settings)?)
    };
    solves.fetch_add(active.solves - before, Ordering::Relaxed);
    if let Ok(mut s) = seed.lock() {
        s.absorb(active);
    }
    // Every pass above `floor` was tested, `floor` too: the value is `floor` or above.
    Ok(found.and_then(|m| m.certified))
}

/// The polishing box: `±POLISH_HALF_WIDTH` in `ln` about `(kp, kv)`, inside the requested box.
fn polish_box(bounds: &SearchBox, kp: f64, kv: f64) -> SearchBox {
    let clip = |x: f64, (lo, hi): (f64, f64)| {
        let w = POLISH_HALF_WIDTH.exp();
        ((x / w).max(lo), (x * w).min(hi))
    };
    SearchBox { kp: clip(kp, bounds.kp), kv: clip(kv, bounds.kv) }
}

/// `(kp, kv)` lies on the boundary of `bounds` (to a relative 10⁻⁹).
fn on_boundary(bounds: &SearchBox, kp: f64, kv: f64) -> bool {
    let at = |x: f64, (lo, hi): (f64, f64)| (x - lo).abs() <= 1e-9 * lo.abs() || (x - hi).abs() <= 1e-9 * hi.abs();
    at(kp, bounds.kp) || at(kv, bounds.kv)
}

/// Re-checks the designed gains by the `margin --graphs` route and at the requested delay, and
/// completes the outcome (gains file, verdict, conclusion).
fn recheck(
    request: &SwitchingDesignRequest,
    gains: Gains,
    settings: &TvdSettings,
    out: &mut SwitchingDesignOutcome,
) -> Result<(), AppError> {
    let order = request.order;
    let checked = switching(&SwitchingRequest::new(request.graphs.clone(), gains.clone(), order, Some(request.variation))?)?;
    let tau_star = checked.max_tau.switching.certified.by_order.last().copied().flatten();
    let loops = set_loops(&request.graphs, gains.kp, gains.kv, request.variation.tau_min, settings.h_cap)?;
    let range = DelayRange::new(request.variation.tau_min, request.tau, request.variation.rate)?;
    let at = check_common(&loops.systems, order, &range, settings)?;
    out.at_tau = Some(SetAtTau { tau: request.tau, certified: at.certified, verdict: at.verdict.to_string(), margin: at.margin });
    out.certified = at.certified;
    let star = tau_star.map_or("none".to_string(), |t| format!("{t:.9}"));
    out.notes.push(if at.certified {
        format!(
            "certified: the order-{order} common functional holds for every constant delay in [0, {}] under arbitrary switching among \
             the {} graphs (NOMINAL loops, W~ = 0), re-solved and verified at the designed gains; largest such delay tau* = {star}",
            crate::report::number(request.tau),
            request.graphs.len()
        )
    } else {
        format!(
            "NOT CERTIFIED: at the designed gains the order-{order} common functional does not certify tau = {} (verdict {}); the \
             largest switching delay it certifies there is tau* = {star}",
            crate::report::number(request.tau),
            at.verdict
        )
    });
    out.gains = Some(Gains {
        phi_sq_max: None,
        note: Some(format!(
            "uuvlmi design --graphs: one order-{order} Bessel-Legendre functional certifies the nominal loops (W~ = 0) of the {} graphs \
             {} for arbitrary switching among them, every constant delay up to {star}",
            request.graphs.len(),
            out.graphs.join(", ")
        )),
        ..gains
    });
    out.tau_star = tau_star;
    out.max_tau = Some(checked.max_tau);
    out.details = Some(checked.details);
    Ok(())
}
