//! Gains for a set of graphs (`uuvlmi design --graphs SET --tau T`): one Kp, Kv for every
//! member, maximizing the delay certified for arbitrary switching among them by one common
//! Bessel–Legendre functional ([`crate::varying::tvd_problem_common`]).
//!
//! The search is `design`'s screened search ([`crate::search::screened_search`]) with the set's
//! quantities in place of one graph's: the bound is the smallest exact stability-window end of
//! the members (no common certificate can exceed it, and it needs no solver), the objective the
//! common functional's largest certified delay, asked only whether it beats the incumbent. The
//! designed gains are then re-checked by the `margin --graphs` route ([`switching`]: every order,
//! each member's exact margin) and by one verified solve at the requested delay.
//!
//! JSON: `graphs`, `n`, `criterion`, `tau`, `certified`, `gains` (the file `--out` writes; `null`
//! when nothing was certified), `tau_star` (the switching delay certified at the designed gains),
//! `max_tau` and `details` (the `margin --graphs` outcome at the designed gains), `at_tau` (the
//! verified solve at the requested delay), `search`, `notes`.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use serde::Serialize;

use crate::app::criterion;
use crate::app::design::{check_count, check_range, DesignObjective, DesignOptions, SearchMode, SearchReport, MAX_GRID, MAX_STARTS};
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
        Ok(SwitchingDesignRequest { graphs, tau, order, search, variation: VariationSpec::new(Some(0.0), None)? })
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
    /// What the search did.
    pub search: SearchReport,
    /// The conclusion and remarks (search box, untried grid points).
    pub notes: Vec<String>,
}

/// Designs one pair of gains for the set (module docs); `progress` receives the search's events.
pub fn switching_design(
    request: &SwitchingDesignRequest,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<SwitchingDesignOutcome, AppError> {
    let started = Instant::now();
    let settings = set_settings();
    let spec = request.variation;
    let order = request.order;
    let screen = ScreenSettings::default();
    let solves = AtomicUsize::new(0);
    let bound = |kp: f64, kv: f64| -> Result<Option<f64>, AppError> {
        Ok(set_loops(&request.graphs, kp, kv, spec.tau_min, settings.h_cap)?.upper.ok())
    };
    // The conditions that bound one evaluation usually bound the next (the binding members and
    // vertices change little with the gains): each evaluation starts from the last one's.
    let seed = Mutex::new(ActiveSet::new());
    let objective = |kp: f64, kv: f64, floor: f64| -> Result<Option<f64>, AppError> {
        let loops = set_loops(&request.graphs, kp, kv, spec.tau_min, settings.h_cap)?;
        let Ok(upper) = loops.upper else { return Ok(None) };
        let mut active = seed.lock().map_or_else(|_| ActiveSet::new(), |s| s.clone());
        let before = active.solves;
        let (systems, tau_min, rate) = (&loops.systems, spec.tau_min, spec.rate);
        let found = if floor > tau_min {
            max_set_range_end_above(systems, order, tau_min, rate, upper, floor, &mut active, &settings)?
        } else {
            Some(max_set_range_end(systems, order, tau_min, rate, upper, None, &mut active, &settings)?)
        };
        solves.fetch_add(active.solves - before, Ordering::Relaxed);
        if let Ok(mut s) = seed.lock() {
            s.absorb(active);
        }
        // Every pass above `floor` was tested, `floor` too: the value is `floor` or above.
        Ok(found.and_then(|m| m.certified))
    };
    let r = search::screened_search(bound, objective, &request.search, &screen, progress)??;
    let mut report = SearchReport::screened(&r, &request.search, &screen, OBJECTIVE, 0.0, solves.load(Ordering::Relaxed));
    report.search_seconds = started.elapsed().as_secs_f64();
    if let Some(s) = report.screened.as_mut() {
        s.bound = "smallest exact delay margin of the members (no solver; no common certificate can exceed it)";
    }
    let mut notes = Vec::new();
    if r.at_box_boundary {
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
