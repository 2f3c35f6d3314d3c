//! Switching topologies: one set of gains on several graphs, certified for arbitrary switching
//! among them by one functional ([`crate::varying::tvd_problem_common`]; `uuvlmi margin --graphs`).
//!
//! JSON: `graphs` (names), `n`, `kp`, `kv`, `max_tau` {`exact_min`: the smallest exact
//! constant-delay margin among the members (no certificate of the set can exceed it), `exact`
//! (each member's), `switching` {`mu`, `rate`, `tau_min`, `by_order`}}, `details` (the searches).

use std::path::Path;

use serde::Serialize;

use crate::app::time_varying::{TimeVaryingMaxTau, VariationSpec, COVERS, FUNCTIONAL};
use crate::app::AppError;
use crate::delay::tracking_exact_margin;
use crate::falsify::FalsifySettings;
use crate::falsify::{switching_gap, SwitchingGap, DEFAULT_MIN_DWELL};
use crate::lkf::LkfError;
use crate::model::GraphError;
use crate::varying::DwellTime;
use crate::varying::{max_set_range_end, ActiveSet};
use crate::varying::{tracking_all_outputs, upper_bracket, MaxRangeEnd, TvdSettings};
use crate::{Gains, Graph};

/// The margin of every LMI of a set's certificates. The LMIs are homogeneous in the unknowns,
/// so any margin `ε > 0` certifies the same delays (a point with margin ε scaled by 1/ε has margin
/// 1); 10⁻³ keeps the solution near unit scale, which takes the solver about a quarter fewer
/// iterations than ε = 1 on the shipped sets.
pub const SET_MARGIN: f64 = 1e-3;
/// The searches stop when the bracket is below this fraction of the delay (10⁻³: the third
/// significant digit; the bisection of a single system uses 10⁻⁴).
pub const SET_REL_TOL: f64 = 1e-3;

/// The certificate settings of every job on a set ([`SET_MARGIN`], [`SET_REL_TOL`]), with a
/// sequential KKT factorization: a set's KKT systems are small (a few thousand rows), where
/// faer's parallel LDL costs more than it saves (on all-3-vehicle at order 1: 10 % more wall
/// time and 20 % more CPU time), and the design searches on sets already run in parallel.
/// Without Clarabel's iterative refinement: on all-3-vehicle the solves take the same
/// iterations to the same verdicts, and the search 24 % less time; every certified point is
/// still checked against every member's conditions by `lmi`.
pub fn set_settings() -> TvdSettings {
    let mut settings = TvdSettings { margin: SET_MARGIN, rel_tol: SET_REL_TOL, ..TvdSettings::default() };
    settings.solver.max_threads = 1;
    settings.solver.iterative_refinement = false;
    settings
}

/// The order of a set's common functional when none is asked for (`margin --graphs`,
/// `design --graphs`): on the 8-graph set order 1 certifies 2.4 % more than order 0 in under 2 s,
/// and orders 2 and 3 certify no more there in 10 and 18 s more (docs/time-varying.md).
pub const DEFAULT_SET_ORDER: usize = 1;

/// Most graphs in one set.
pub const MAX_GRAPHS: usize = 64;

/// One entry of a graph set: a file (relative to the set's file) or a graph object.
#[derive(Debug, serde::Deserialize)]
#[serde(untagged)]
enum GraphItem {
    File(String),
    Inline { adjacency: Vec<Vec<f64>>, informed: Vec<f64> },
}

/// `{"graphs": [...]}` or a bare list.
#[derive(Debug, serde::Deserialize)]
#[serde(untagged, deny_unknown_fields)]
enum GraphSetFile {
    Wrapped {
        graphs: Vec<GraphItem>,
        /// Free text (where the set comes from); ignored by the computations.
        #[serde(default)]
        #[allow(dead_code)]
        note: Option<String>,
    },
    Bare(Vec<GraphItem>),
}

/// Reads a set of graphs: `{"graphs": [g, …]}` or `[g, …]`, each `g` a graph object (today's
/// format) or a path to a graph file (relative to the set's file). Names are the file stems, or
/// `graphs[i]` for inline graphs.
pub fn read_graph_set(path: &Path) -> Result<Vec<(String, Graph)>, AppError> {
    let text = crate::model::json::read_bounded(path, crate::model::json::MAX_INPUT_BYTES)
        .map_err(|e| AppError::invalid("graphs", format!("cannot read {}: {e}", path.display())))?;
    let list = match crate::model::json::from_str::<GraphSetFile>(&text) {
        Ok(GraphSetFile::Wrapped { graphs, .. } | GraphSetFile::Bare(graphs)) => graphs,
        Err(e) => {
            return Err(AppError::invalid(
                "graphs",
                format!(
                    "{}: expected {{\"graphs\": [graph object or file name, ...]}} with no other key than `note`, or a list{}",
                    path.display(),
                    // serde's own words for an untagged mismatch name a Rust type, not the file.
                    if e.inner.is_data() && e.to_string().contains("untagged") { String::new() } else { format!(" ({e})") }
                ),
            ));
        }
    };
    if list.is_empty() || list.len() > MAX_GRAPHS {
        return Err(AppError::invalid("graphs", format!("{} graphs: give 1 to {MAX_GRAPHS}", list.len())));
    }
    let base = path.parent().unwrap_or(Path::new("."));
    list.into_iter()
        .enumerate()
        .map(|(i, item)| {
            let named = |e: GraphError| AppError::invalid("graphs", format!("graphs[{i}]: {e}"));
            match item {
                GraphItem::File(file) => {
                    let p = base.join(&file);
                    let name = p.file_stem().map_or(file.clone(), |s| s.to_string_lossy().into_owned());
                    Ok((name, Graph::from_path(&p).map_err(named)?))
                }
                GraphItem::Inline { adjacency, informed } => Ok((format!("graphs[{i}]"), Graph::new(adjacency, informed).map_err(named)?)),
            }
        })
        .collect()
}

/// Checks what every job on a set needs: at least one graph, the same number of vehicles in
/// each (within the LKF's size limit) and an order the functional offers (field `order`).
pub fn validate_set(graphs: &[(String, Graph)], order: usize) -> Result<usize, AppError> {
    if order > crate::varying::MAX_ORDER {
        return Err(AppError::invalid("order", format!("{order}: the Bessel-Legendre order must be 0, 1, 2 or 3")));
    }
    let n = graphs.first().map(|g| g.1.n()).ok_or_else(|| AppError::invalid("graphs", "the set is empty"))?;
    if let Some((name, g)) = graphs.iter().find(|g| g.1.n() != n) {
        return Err(AppError::invalid("graphs", format!("{name} has {} vehicles, the first graph {n}: all must have the same", g.n())));
    }
    if n > crate::lkf::TRACKING_MAX_N {
        return Err(LkfError::TooLarge { n, limit: crate::lkf::TRACKING_MAX_N }.into());
    }
    Ok(n)
}

/// A validated request: the graphs (same number of vehicles), the gains, the highest order and
/// how the delay varies (default: constant, unknown, in `[0, τ2]`).
#[derive(Debug, Clone)]
pub struct SwitchingRequest {
    /// The set's graphs, named, all with the same number of vehicles.
    pub graphs: Vec<(String, Graph)>,
    /// The gains, one pair (Kp, Kv) for every graph (integral action refused).
    pub gains: Gains,
    /// The highest Bessel–Legendre order (orders `0..=order` are searched).
    pub order: usize,
    /// How the delay varies: `τ(t) ∈ [tau_min, τ2]` and its rate bound.
    pub variation: VariationSpec,
    /// Also the smallest certified average dwell time at this constant delay (`crate::varying`,
    /// at the highest order).
    pub dwell_at: Option<f64>,
    /// Also search switching signals for a counterexample ([`crate::falsify`]): at
    /// 0.95 of the highest order's certified delay, and on a grid above it.
    pub falsify: bool,
}

impl SwitchingRequest {
    /// Also the dwell-time search at the constant delay `tau` (field `dwell_at`; finite, > 0).
    pub fn with_dwell_at(mut self, tau: Option<f64>) -> Result<Self, AppError> {
        if let Some(t) = tau {
            crate::app::error::require("dwell_at", t, 0.0, true)?;
        }
        self.dwell_at = tau;
        Ok(self)
    }

    /// Validates the set ([`validate_set`]) and the gains; `variation` defaults to a delay of rate 0
    /// (constant, unknown) in `[0, τ2]`.
    pub fn new(graphs: Vec<(String, Graph)>, gains: Gains, order: usize, variation: Option<VariationSpec>) -> Result<Self, AppError> {
        gains.validate()?;
        crate::app::error::refuse_integral(&gains, "the switching certificate")?;
        validate_set(&graphs, order)?;
        let variation = match variation {
            Some(v) => v,
            None => VariationSpec::new(Some(0.0), None)?,
        };
        Ok(SwitchingRequest { graphs, gains, order, variation, dwell_at: None, falsify: false })
    }
}

/// `max_tau`: the members' exact margins and the set's certified delays.
#[derive(Debug, Clone, Serialize)]
pub struct SwitchingMaxTau {
    /// The smallest exact constant-delay margin of the members (`null`: every member is stable
    /// for every delay).
    pub exact_min: Option<f64>,
    /// Each member's exact margin, in the set's order.
    pub exact: Vec<Option<f64>>,
    /// The delays certified for arbitrary switching among the members.
    pub switching: SwitchingTau,
}

/// `max_tau.switching`: the certified delays (`mu`, `rate`, `tau_min`, `by_order`) and, with
/// `falsify`, the counterexample search.
#[derive(Debug, Clone, Serialize)]
pub struct SwitchingTau {
    /// The largest certified `τ2` per order (flattened: `mu`, `rate`, `tau_min`, `by_order`).
    #[serde(flatten)]
    pub certified: TimeVaryingMaxTau,
    /// The counterexample search; `None` when not requested.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub falsification: Option<FalsificationReport>,
}

/// The counterexample search, or why it was not run.
#[derive(Debug, Clone, Serialize)]
pub struct FalsificationReport {
    /// The search below and above the certified delay (flattened); `None` when it was not run.
    #[serde(flatten)]
    pub gap: Option<SwitchingGap>,
    /// Why it was not run (nothing certified); `None` when it ran.
    pub note: Option<String>,
    /// What was searched.
    pub signals: &'static str,
}

/// `details`: the searches behind `max_tau.switching`.
#[derive(Debug, Clone, Serialize)]
pub struct SwitchingDetails {
    /// Each order's search.
    pub orders: Vec<MaxRangeEnd>,
    /// The search's bracket: the smallest window end among the members.
    pub upper: Option<f64>,
    /// Why nothing was searched (no bracket); `None` when the searches ran.
    pub note: Option<String>,
    /// Members whose loop equals an earlier member's (the same LMIs, solved once). A member that
    /// is another relabelled is not one: a common functional must hold for both orderings.
    pub duplicates: Vec<String>,
    /// Solves per order: a test solves only the derivative conditions kept so far, and again
    /// with more when its point violates others (`crate::varying`).
    pub solves: Vec<usize>,
    /// Derivative conditions `(member, vertex)` kept at the end, of members × vertices.
    pub conditions_kept: usize,
    /// The functional, in words.
    pub functional: &'static str,
    /// What a certificate proves, in words.
    pub covers: String,
}

/// The answer of `margin --graphs`.
#[derive(Debug, Clone, Serialize)]
pub struct SwitchingOutcome {
    /// The members' names, in the set's order.
    pub graphs: Vec<String>,
    /// Number of vehicles (of every member).
    pub n: usize,
    /// Position gain Kp.
    pub kp: f64,
    /// Velocity gain Kv.
    pub kv: f64,
    /// The exact margins and the certified delays.
    pub max_tau: SwitchingMaxTau,
    /// The searches.
    pub details: SwitchingDetails,
    /// `--dwell-at`: the smallest certified average dwell time at that delay.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dwell_time: Option<DwellReport>,
}

/// The dwell-time search, or why it was not run.
#[derive(Debug, Clone, Serialize)]
pub struct DwellReport {
    /// The search (flattened); `None` when it was not run (`note` says why).
    #[serde(flatten)]
    pub search: Option<DwellTime>,
    /// Why it was not run (a member unstable at the delay), or at which order it certified when
    /// not the requested one; `None` otherwise.
    pub note: Option<String>,
    /// What a certified dwell time proves, in words.
    pub covers: &'static str,
}

impl SwitchingOutcome {
    /// Exit 0: the highest order certifies some range for the whole set.
    pub fn certified(&self) -> bool {
        self.max_tau.switching.certified.by_order.last().copied().flatten().is_some()
    }
}

/// The members' loops at one pair of gains, their exact margins and the search bracket.
pub struct SetLoops {
    /// Each member's loop with every vehicle's delayed output ([`tracking_all_outputs`]), once:
    /// a member whose loop equals an earlier one's adds the same LMIs and is left out.
    pub systems: Vec<crate::lkf::LkfSystem>,
    /// The members left out of `systems` as duplicates.
    pub duplicates: Vec<String>,
    /// Each member's exact constant-delay margin.
    pub exact: Vec<Option<f64>>,
    /// The smallest end of the exact stability windows containing `tau_min` (no certificate of
    /// the set can exceed it), or why there is none.
    pub upper: Result<f64, String>,
}

/// The loops of every member at `(kp, kv)` and the bracket above `tau_min` (`h_cap` when every
/// member is stable for every delay).
pub fn set_loops(graphs: &[(String, Graph)], kp: f64, kv: f64, tau_min: f64, h_cap: f64) -> Result<SetLoops, AppError> {
    let mut systems = Vec::with_capacity(graphs.len());
    let mut exact = Vec::with_capacity(graphs.len());
    let mut upper: Result<f64, String> = Ok(f64::INFINITY);
    let mut duplicates = Vec::new();
    for (name, graph) in graphs {
        let system = tracking_all_outputs(graph, kp, kv)?;
        if systems.iter().any(|s: &crate::lkf::LkfSystem| s.a == system.a && s.bd == system.bd && s.c == system.c) {
            duplicates.push(name.clone());
        } else {
            systems.push(system);
        }
        let report = tracking_exact_margin(graph, kp, kv)?;
        exact.push(report.max_tau());
        let member = upper_bracket(&report, tau_min, h_cap).map(|u| u.0).map_err(|note| format!("{name}: {note}"));
        upper = match (upper, member) {
            (Ok(a), Ok(b)) => Ok(a.min(b)),
            (Err(e), _) | (_, Err(e)) => Err(e),
        };
    }
    Ok(SetLoops { systems, exact, upper, duplicates })
}

/// The largest `τ2` certified for arbitrary switching among the graphs, orders `0..=order`.
pub fn switching(request: &SwitchingRequest) -> Result<SwitchingOutcome, AppError> {
    let (kp, kv) = (request.gains.kp, request.gains.kv);
    let spec = &request.variation;
    // One search at a time here: its bisection may use both cores.
    let settings = TvdSettings { parallel_probes: true, ..set_settings() };
    let SetLoops { systems, exact, upper, duplicates } = set_loops(&request.graphs, kp, kv, spec.tau_min, settings.h_cap)?;
    let mut orders: Vec<MaxRangeEnd> = Vec::new();
    let mut solves = Vec::new();
    let mut active = ActiveSet::new();
    if let Ok(u) = upper {
        for order in 0..=request.order {
            let hint = orders.last().and_then(|m| m.certified);
            let before = active.solves;
            orders.push(max_set_range_end(&systems, order, spec.tau_min, spec.rate, u, hint, &mut active, &settings)?);
            solves.push(active.solves - before);
        }
    }
    let exact_min = exact.iter().flatten().copied().reduce(f64::min);
    let certified = orders.last().and_then(|m| m.certified);
    let falsification =
        if request.falsify { Some(falsification(request, certified, exact_min, upper.as_ref().ok().copied())?) } else { None };
    let dwell_time = match request.dwell_at {
        Some(tau) => Some(dwell_report(request, &systems, tau).map_err(|e| match e {
            // The exact analysis' refusal of a delay is about the flag that gave it.
            AppError::Delay(d) => AppError::invalid("dwell_at", d.to_string()),
            other => other,
        })?),
        None => None,
    };
    Ok(SwitchingOutcome {
        graphs: request.graphs.iter().map(|g| g.0.clone()).collect(),
        n: request.graphs[0].1.n(),
        kp,
        kv,
        max_tau: SwitchingMaxTau {
            exact_min,
            exact,
            switching: SwitchingTau {
                certified: TimeVaryingMaxTau {
                    mu: spec.rate.mu(),
                    rate: crate::app::time_varying::RateKind::of(spec.rate),
                    tau_min: spec.tau_min,
                    by_order: orders.iter().map(|m| m.certified).collect(),
                },
                falsification,
            },
        },
        details: SwitchingDetails {
            orders,
            upper: upper.as_ref().ok().copied(),
            note: upper.err(),
            duplicates,
            solves,
            conditions_kept: active.len(),
            functional: FUNCTIONAL,
            covers: format!("{COVERS}, and arbitrary switching among the graphs at any time (one functional for all of them)"),
        },
        dwell_time,
    })
}

/// The dwell-time search at the constant delay `tau`, below the smallest exact decay rate of the
/// members there (a member unstable at `tau` makes every dwell time uncertifiable).
fn dwell_report(request: &SwitchingRequest, systems: &[crate::lkf::LkfSystem], tau: f64) -> Result<DwellReport, AppError> {
    let covers = "exponential stability for every switching signal among the graphs whose average dwell time exceeds dwell_time \
                  (N(t) <= N0 + t / tau_a switches in [0, t]), at the constant delay tau";
    let (kp, kv) = (request.gains.kp, request.gains.kv);
    let mut alpha_max = f64::INFINITY;
    for (name, graph) in &request.graphs {
        let rate = crate::delay::tracking_decay_rate(graph, kp, kv, tau)?;
        if rate.exact <= 0.0 {
            let note =
                format!("{name} is not asymptotically stable at tau = {tau} (exact decay rate {:.6}): no dwell time helps", rate.exact);
            return Ok(DwellReport { search: None, note: Some(note), covers });
        }
        alpha_max = alpha_max.min(rate.exact);
    }
    let settings = crate::varying::DwellSettings::default();
    let search = crate::varying::min_dwell_time(systems, request.order, tau, alpha_max, &settings)?;
    // At a tiny delay the order-N functional's S/tau terms are beyond the solver (path-three:
    // nothing certified at 1e-300 at order 1); order 0 has none and proves the same statement.
    let tiny = systems.iter().any(|s| crate::varying::is_small_delay(s, tau));
    if search.best.is_none() && tiny && request.order > 0 {
        let zero = crate::varying::min_dwell_time(systems, 0, tau, alpha_max, &settings)?;
        if zero.best.is_some() {
            let note = format!(
                "certified at order 0: the order-{} LMIs (terms S/tau) are beyond the solver's resolution at this small tau, order 0 has no such terms",
                request.order
            );
            return Ok(DwellReport { search: Some(zero), note: Some(note), covers });
        }
    }
    Ok(DwellReport { search: Some(search), note: None, covers })
}

/// Fraction of the certified delay at which the falsification must find nothing.
pub const FALSIFY_BELOW: f64 = 0.95;
/// Delays tried above the certificate, up to 1.2 x the smallest exact member margin.
pub const FALSIFY_STEPS: usize = 24;

/// The switching-signal search at `FALSIFY_BELOW` of the certified delay and up the grid to 1.2 ×
/// the smallest exact margin (or 1.2 × the bracket, or 2 × the certificate).
fn falsification(
    request: &SwitchingRequest,
    certified: Option<f64>,
    exact_min: Option<f64>,
    upper: Option<f64>,
) -> Result<FalsificationReport, AppError> {
    let signals = "switching among the members at random times (every dwell >= min_dwell) and periodically between two, each member \
                   alone, at a constant delay; 100 random signals plus the members, the best three refined";
    let Some(certified) = certified else {
        return Ok(FalsificationReport { gap: None, note: Some("nothing certified: no bound to falsify".into()), signals });
    };
    let (kp, kv) = (request.gains.kp, request.gains.kv);
    let systems = request.graphs.iter().map(|(_, g)| crate::delay::tracking_delay_system(g, kp, kv)).collect::<Result<Vec<_>, _>>()?;
    let ceiling = 1.2 * exact_min.or(upper.filter(|u| u.is_finite())).unwrap_or(certified / 0.6);
    let gap = switching_gap(&systems, certified, FALSIFY_BELOW, ceiling, FALSIFY_STEPS, DEFAULT_MIN_DWELL, &FalsifySettings::default())?;
    Ok(FalsificationReport { gap: Some(gap), note: None, signals })
}
