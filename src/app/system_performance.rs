//! How fast and how well a generic delay system `ẋ = A x + A_d x(t − h) + B_w w`, `z = C x + D w`
//! behaves at one delay (`uuvlmi delay-system --system S --performance --tau H`): the exact
//! decay rate and, when the file has `b_w` and `c`, the exact L2 gain from `w` to `z`
//! ([`crate::delay::decay_rate`], [`crate::delay::l2_gain`]), with their Bessel–Legendre
//! certificates of the requested order on the full-state functional ([`crate::lkf::LkfSystem::full`]).
//!
//! JSON: `{"tau", "n", "stable", "decay_rate": {"exact", "certified", "order", "solves",
//! "rightmost_roots", "nodes"}, "l2_gain": {"exact", "certified", "order", "certificate",
//! "peak_omega", "omega_bound", "evaluations"} | null, "notes"}`. `l2_gain` is `null` without
//! `b_w`; `l2_gain.exact` is `null` when the system is not exponentially stable at `tau` (the
//! gain is infinite); `peak_omega` is `null` when the supremum is `‖D‖`, reached only as ω → ∞.

use serde::Serialize;

use crate::app::performance::{DecayRateReport, Stability, DEFAULT_PERFORMANCE_ORDER};
use crate::app::AppError;
use crate::delay::{decay_rate, l2_gain, DelaySystem, FEEDTHROUGH_SLACK, MAX_PERFORMANCE_STATES, ROOT_RESIDUAL};
use crate::lkf::{BesselLegendre, CertifiedL2, L2_MARGIN};
use crate::lkf::{LkfSettings, LkfSystem};
use crate::varying::certified_decay_rate_at;

/// A validated request.
#[derive(Debug, Clone)]
pub struct SystemPerformanceRequest {
    /// The delay system.
    pub system: DelaySystem,
    /// The constant delay h ≥ 0 at which it is analysed \[s\].
    pub tau: f64,
    /// Bessel–Legendre order of the certificates (0..=3).
    pub order: usize,
    /// Write every SDP solved to this directory (SDPA format, `--export-sdpa`).
    pub export_sdpa: Option<std::path::PathBuf>,
}

impl SystemPerformanceRequest {
    /// Validates the request: `tau` is required (≥ 0), `order` defaults to
    /// [`DEFAULT_PERFORMANCE_ORDER`], and at most `MAX_PERFORMANCE_STATES` states are taken.
    pub fn new(system: DelaySystem, tau: Option<f64>, order: Option<usize>) -> Result<Self, AppError> {
        let Some(tau) = tau else {
            return Err(AppError::invalid("tau", "the performance analysis is at one delay: give --tau H (H >= 0)"));
        };
        if !(tau.is_finite() && tau >= 0.0) {
            return Err(AppError::invalid("tau", format!("tau = {tau} must be finite and >= 0")));
        }
        let order = order.unwrap_or(DEFAULT_PERFORMANCE_ORDER);
        if order > 3 {
            return Err(AppError::invalid("order", format!("order = {order}: the Bessel-Legendre orders are 0..=3")));
        }
        if system.dim() > MAX_PERFORMANCE_STATES {
            return Err(AppError::invalid(
                "system",
                format!("{} states: the exact performance analysis takes at most {MAX_PERFORMANCE_STATES}", system.dim()),
            ));
        }
        if let Some(io) = &system.io {
            let (inputs, outputs) = (io.b_w.ncols(), io.c.nrows());
            if inputs.max(outputs) > MAX_PERFORMANCE_CHANNELS {
                return Err(AppError::invalid(
                    "system",
                    format!(
                        "{inputs} disturbance inputs (b_w's columns) and {outputs} outputs (c's rows): the L2-gain analysis takes at most \
                         {MAX_PERFORMANCE_CHANNELS} of each (its certificate grows steeply with them: measured on a 2-state system, 20 \
                         channels took 1.8 s, 50 took 52 s, 200 passed 18 GB of memory in 2 minutes); bound a few outputs at a time"
                    ),
                ));
            }
        }
        Ok(SystemPerformanceRequest { system, tau, order, export_sdpa: None })
    }
}

/// Most disturbance inputs, and most outputs, `delay-system --performance` accepts (measured
/// costs in the refusal's message and docs/performance.md).
pub const MAX_PERFORMANCE_CHANNELS: usize = 32;

/// The exact and certified L2 gain from `w` to `z`.
#[derive(Debug, Clone, Serialize)]
pub struct SystemL2Report {
    /// `sup_ω σ_max(C(jωI − A − A_d e^{−jωh})⁻¹B_w + D)`; `null` = infinite (unstable at h).
    pub exact: Option<f64>,
    /// The smallest L2 gain a verified certificate proves (≥ `exact`); `None`: nothing certified
    /// (h = 0, not stable at h, or no certificate found).
    pub certified: Option<f64>,
    /// The Bessel–Legendre order of `certified` (at a tiny delay order 0 can stand in for the
    /// requested one, said in `notes`); `None` when nothing is certified.
    pub order: Option<usize>,
    /// The solver's γ² optimum, the back-off that verified, the LMI margin and solves.
    pub certificate: Option<CertifiedL2>,
    /// Where the peak is; `null` when the supremum is `‖D‖` (ω → ∞) or the gain is infinite.
    pub peak_omega: Option<f64>,
    /// No frequency above this exceeds the reported gain (or `(1 + 1e-6)‖D‖`).
    pub omega_bound: Option<f64>,
    /// Frequencies at which `σ_max G(jω)` was evaluated.
    pub evaluations: usize,
}

/// The answer.
#[derive(Debug, Clone, Serialize)]
pub struct SystemPerformanceOutcome {
    /// Where the system came from (a path), when the caller says.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
    /// The delay h \[s\].
    pub tau: f64,
    /// Number of states (the dimension of `x`).
    pub n: usize,
    /// Exponentially stable at `tau` (decay rate > 0).
    pub stable: bool,
    /// The decay rate.
    pub decay_rate: DecayRateReport,
    /// The L2 gain from `w` to `z`; `None` when the system has no `b_w`, `c`.
    pub l2_gain: Option<SystemL2Report>,
    /// How the numbers were obtained, and why any is missing.
    pub notes: Vec<String>,
    /// An exact value on the wrong side of its verified certificate
    /// (`crate::app::performance::contradictions`).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub contradictions: Vec<String>,
}

/// The exact decay rate and L2 gain at `tau`, and their certificates of the requested order.
pub fn system_performance(request: &SystemPerformanceRequest) -> Result<SystemPerformanceOutcome, AppError> {
    let (system, tau) = (&request.system, request.tau);
    let _export = crate::app::export::export_scope(request.export_sdpa.as_deref(), "system-performance")?;
    let decay = decay_rate(system, tau)?;
    let gain = l2_gain(system, tau, &decay)?;
    let verdict = Stability::decide(&decay, tau, || crate::delay::exact_delay_margin(system))?;
    let stable = verdict.stable;
    let mut notes = vec![format!(
        "exact analysis: roots confirmed on det(sI - A - Ad e^(-s h)) to a relative residual of {ROOT_RESIDUAL:.0e}, \
         two Chebyshev discretizations ({} and {} nodes) agreeing",
        decay.nodes[0], decay.nodes[1]
    )];
    if let Some(note) = verdict.unresolved_note(&decay, "system", "h", tau) {
        notes.push(note);
    } else if !stable {
        let root = decay.rightmost_roots.first().map_or(String::new(), |r| format!(" at {:.6e} {:+.6e}i", r.re, r.im));
        notes.push(format!(
            "unstable at tau = {tau}: the rightmost root{root} has real part {:.6e} >= 0, the L2 gain is infinite",
            -decay.exact
        ));
    }
    if system.io.is_none() {
        notes.push("no b_w/c in the system file: no L2 gain".into());
    }
    let certify = stable && decay.resolved() && tau > 0.0;
    if tau == 0.0 {
        notes.push("no delay: the certificates need tau > 0".into());
    }
    let settings = LkfSettings::default();
    let order = certify.then_some(request.order);
    let decay_certificate = order.map(|k| certified_decay_rate_at(&LkfSystem::full(system), tau, k, decay.exact, &settings)).transpose()?;
    let l2_certificate = match order {
        Some(k) if gain.is_some() => {
            let certify = |k: usize| BesselLegendre::of_system(system, k, &settings)?.certified_l2_gain(tau);
            let certified = |k: usize| certify(k).map(|c| c.unwrap_or_else(|| CertifiedL2::none(k)));
            Some(crate::varying::l2_gain_at(&LkfSystem::full(system), tau, k, certified)?)
        }
        _ => None,
    };
    let decay_best = decay_certificate.as_ref().and_then(|c| c.certified);
    let decay_route = decay_best.and(decay_certificate.as_ref().map(|c| c.route));
    if let (Some(b), Some(o), Some(route)) = (decay_best, order, decay_route) {
        notes.push(crate::app::performance::decay_note(b, o, decay.exact, route));
    }
    let l2_best = l2_certificate.as_ref().and_then(|c| c.certified);
    // The certificate's order: at a tiny delay order 0 may have proved it (`l2_gain_at`).
    let l2_order = l2_best.and(order).and(l2_certificate.as_ref().map(|c| c.order));
    if let (Some(o), Some(requested)) = (l2_order, order) {
        if o != requested {
            notes.push(crate::app::performance::small_delay_l2_note(requested, o));
        }
    }
    if let (Some(b), Some(o), Some(exact)) = (l2_best, l2_order, gain.as_ref().and_then(|g| g.exact)) {
        notes.push(format!(
            "certified L2 gain {b:.6} at order {o} = {:.6} x the exact gain (Bessel-Legendre with V' + z'z - gamma^2 w'w <= -{L2_MARGIN:.0e} |zeta|^2)",
            b / exact
        ));
    }
    if let Some(g) = gain.as_ref().filter(|g| g.peak_omega == Some(f64::INFINITY)) {
        notes.push(format!(
            "the gain is |D| = {:.6}, approached as omega -> infinity; below omega_bound = {:.3e} nothing exceeds it by more than {FEEDTHROUGH_SLACK:.0e} relative",
            g.exact.unwrap_or(f64::NAN),
            g.omega_bound.unwrap_or(f64::NAN)
        ));
    }
    let l2_gain = gain.map(|g| SystemL2Report {
        exact: g.exact,
        certified: l2_best,
        order: l2_order,
        certificate: l2_certificate,
        peak_omega: g.peak_omega.filter(|w| w.is_finite()),
        omega_bound: g.omega_bound,
        evaluations: g.evaluations,
    });
    let contradictions = crate::app::performance::contradictions(
        (decay.exact, decay_best),
        (l2_gain.as_ref().and_then(|g| g.exact), l2_gain.as_ref().and_then(|g| g.certified)),
    );
    Ok(SystemPerformanceOutcome {
        source: None,
        tau,
        n: system.dim(),
        stable,
        decay_rate: DecayRateReport {
            exact: decay.exact,
            resolution: decay.resolution,
            resolved: decay.resolved(),
            certified: decay_best,
            order: decay_best.and(order),
            route: decay_route,
            solves: decay_certificate.map_or(0, |c| c.solves),
            rightmost_roots: decay.rightmost_roots,
            nodes: decay.nodes,
            exact_route: decay.route,
        },
        l2_gain,
        notes,
        contradictions,
    })
}
