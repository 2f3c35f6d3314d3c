//! How fast and how accurately the nominal loop tracks at a delay τ (`uuvlmi performance`):
//! the exact decay rate and the exact L2 gain from the acceleration mismatch w to
//! `[E_p; β u]` (`crate::delay::performance` documents both computations).
//!
//! JSON: `{"graph", "n", "kp", "kv", "tau", "decay_rate": {"exact", "certified", "order",
//! "by_order", "rightmost_roots", "nodes"}, "l2_gain": {"exact", "certified", "order",
//! "peak_omega", "effort_weight", "omega_bound", "evaluations"}, "stable", "notes"}`.
//! `l2_gain.exact` is `null` when the loop is not exponentially stable at τ (the gain is
//! infinite). `decay_rate.certified` is the largest decay rate a verified Bessel–Legendre
//! certificate of the requested `order` proves (`crate::lkf`, with its LMI
//! `solves`); `null` when none certifies (or τ = 0). `l2_gain.certified` is the smallest L2 gain
//! a verified certificate of that order proves (`crate::lkf`).

use serde::Serialize;

use crate::app::AppError;
use crate::delay::{tracking_decay_rate, tracking_l2_gain, CharacteristicRoot, PerformanceRoute};
use crate::lkf::{BesselLegendre, CertifiedL2};
use crate::lkf::{DelayRoute, LkfError, LkfSettings, LkfSystem};
use crate::varying::{certified_decay_rate_at, l2_gain_at};
use crate::{Gains, Graph};

/// A validated `performance` request.
#[derive(Debug, Clone)]
pub struct PerformanceRequest {
    /// The graph.
    pub graph: Graph,
    /// The gains; only Kp and Kv enter (integral action is refused).
    pub gains: Gains,
    /// The constant delay τ ≥ 0 \[s\].
    pub tau: f64,
    /// β ≥ 0: the weight of the feedback acceleration in the performance output.
    pub effort_weight: f64,
    /// Bessel–Legendre order of the certificates (0..=3).
    pub order: usize,
    /// Write every SDP solved to this directory (SDPA format, `--export-sdpa`).
    pub export_sdpa: Option<std::path::PathBuf>,
}

/// Default order of `performance`'s certificates: order 2 is within 10⁻³ of the exact decay
/// rate and 10⁻⁶ of the exact L2 gain on the shipped topologies (docs/derivations.md).
pub const DEFAULT_PERFORMANCE_ORDER: usize = 2;

impl PerformanceRequest {
    /// Validates the request: `order` defaults to [`DEFAULT_PERFORMANCE_ORDER`]; refuses integral
    /// action, τ < 0 and β outside \[0, 10⁶\]. (Above 40 vehicles the modal route runs; its own
    /// limits are refused by the analysis, naming them.)
    pub fn new(graph: Graph, gains: Gains, tau: f64, effort_weight: f64, order: Option<usize>) -> Result<Self, AppError> {
        let order = order.unwrap_or(DEFAULT_PERFORMANCE_ORDER);
        if order > 3 {
            return Err(AppError::invalid("order", format!("order = {order}: the Bessel-Legendre orders are 0..=3")));
        }
        gains.validate()?;
        crate::app::error::refuse_integral(&gains, "performance")?;
        if !(tau.is_finite() && tau >= 0.0) {
            return Err(AppError::invalid("tau", format!("tau = {tau} must be finite and >= 0")));
        }
        if !(effort_weight.is_finite() && (0.0..=1e6).contains(&effort_weight)) {
            return Err(AppError::invalid("effort_weight", format!("effort weight = {effort_weight} must be in [0, 1e6]")));
        }
        Ok(PerformanceRequest { graph, gains, tau, effort_weight, order, export_sdpa: None })
    }
}

/// The decay rate at one delay (of the nominal loop, or of a generic system): exact, and
/// certified from below.
#[derive(Debug, Clone, Serialize)]
pub struct DecayRateReport {
    /// α = −max Re s over the characteristic roots [1/s]; > 0 iff exponentially stable, when
    /// `resolved`.
    pub exact: f64,
    /// The absolute accuracy of `exact` [1/s].
    pub resolution: f64,
    /// `|exact| > resolution`: otherwise its sign is not known, and `stable` comes from the exact
    /// margin's stability windows.
    pub resolved: bool,
    /// The largest decay rate \[1/s\] a verified certificate of `order` proves (≤ `exact`); `None`:
    /// nothing certified (τ = 0, not stable at τ, or no certificate found).
    pub certified: Option<f64>,
    /// The Bessel–Legendre order of `certified`; `None` when nothing is certified.
    pub order: Option<usize>,
    /// Which functional certified it (`constant`, or `range`: the delay range `[0, τ]` of any
    /// rate, at a delay too small for the constant-delay LMI); `None` when nothing is certified.
    pub route: Option<DelayRoute>,
    /// LMI solves of the decay-rate search.
    pub solves: usize,
    /// The rightmost characteristic roots with `Im ≥ 0` (conjugates omitted), rightmost first.
    pub rightmost_roots: Vec<CharacteristicRoot>,
    /// Chebyshev nodes of the two discretizations whose rightmost roots agreed.
    pub nodes: [usize; 2],
    /// `dense` (n×n matrices, n ≤ 40) or `modal` (the Schur complement onto the informed
    /// vehicles, above): the same exact quantities.
    pub exact_route: PerformanceRoute,
}

/// The nominal loop's L2 gain from w to `[E_p; β u]` at τ: exact, and certified from above.
#[derive(Debug, Clone, Serialize)]
pub struct L2GainReport {
    /// sup_ω σ_max G(jω); `null` = infinite (unstable at τ).
    pub exact: Option<f64>,
    /// The smallest L2 gain a verified certificate proves (≥ `exact`); `None`: nothing certified
    /// (τ = 0, not stable at τ, or no certificate found).
    pub certified: Option<f64>,
    /// The Bessel–Legendre order of `certified` (at a tiny delay order 0 can stand in for the
    /// requested one, said in `notes`); `None` when nothing is certified.
    pub order: Option<usize>,
    /// The solver's γ² optimum, the back-off that verified, the LMI margin and solves.
    pub certificate: Option<CertifiedL2>,
    /// The frequency ω* \[rad/s\] where `σ_max G(jω)` peaks; `None` when the gain is infinite.
    pub peak_omega: Option<f64>,
    /// β, the weight of the feedback acceleration in the output `[E_p; β u]`.
    pub effort_weight: f64,
    /// The frequency \[rad/s\] above which no gain can exceed `‖G(0)‖` (where the sweep stops);
    /// `None` when the gain is infinite.
    pub omega_bound: Option<f64>,
    /// Frequencies at which `σ_max G(jω)` was evaluated (0 when the gain is infinite).
    pub evaluations: usize,
}

/// The answer of `performance`.
#[derive(Debug, Clone, Serialize)]
pub struct PerformanceOutcome {
    /// The graph file, when the caller knows it.
    pub graph: Option<String>,
    /// Number of vehicles.
    pub n: usize,
    /// Position gain Kp.
    pub kp: f64,
    /// Velocity gain Kv.
    pub kv: f64,
    /// The delay τ \[s\].
    pub tau: f64,
    /// Exponentially stable at τ (decay rate > 0).
    pub stable: bool,
    /// The decay rate.
    pub decay_rate: DecayRateReport,
    /// The L2 gain.
    pub l2_gain: L2GainReport,
    /// How the numbers were obtained, and why any is missing.
    pub notes: Vec<String>,
    /// An exact value on the wrong side of its verified certificate (see `contradictions`).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub contradictions: Vec<String>,
}

/// Stability at τ: the decay rate's sign when it is resolved; otherwise (a rate within its
/// resolution of 0 decides nothing) the exact margin's stability windows, a second,
/// crossing-based route, and then no rate or gain is claimed.
pub(crate) struct Stability {
    pub stable: bool,
    decided_by: DecidedBy,
}

/// Which route decided [`Stability`].
enum DecidedBy {
    /// The resolved decay rate's sign.
    DecayRate,
    /// With an unresolved rate, the exact margin's windows: stable or not, or `None` when they
    /// do not decide either (beyond their horizon, or a root within their tolerance of the axis
    /// at h = 0).
    Windows(Option<bool>),
}

impl Stability {
    pub(crate) fn decide(
        decay: &crate::delay::DecayRate,
        tau: f64,
        margin: impl FnOnce() -> Result<crate::delay::DelayMarginReport, crate::delay::DelayError>,
    ) -> Result<Stability, crate::delay::DelayError> {
        Ok(match decay.resolved() {
            true => Stability { stable: decay.exact > 0.0, decided_by: DecidedBy::DecayRate },
            false => {
                let w = margin()?.is_stable_at(tau);
                Stability { stable: w == Some(true), decided_by: DecidedBy::Windows(w) }
            }
        })
    }

    /// The note of an unresolved rate (`None` when it is resolved); `subject`: "loop" or
    /// "system", `delay`: the delay's name in that report ("tau" or "h").
    pub(crate) fn unresolved_note(&self, decay: &crate::delay::DecayRate, subject: &str, delay: &str, tau: f64) -> Option<String> {
        let DecidedBy::Windows(w) = self.decided_by else { return None };
        Some(format!(
            "the rightmost root's real part {} is within the discretization's resolution {} of 0: its sign is not resolved, so \
             no decay rate or L2 gain is claimed; the exact delay margin's stability windows find the {subject} {} at {delay} = {}",
            crate::report::number(-decay.exact),
            crate::report::number(decay.resolution),
            match w {
                Some(true) => "stable",
                Some(false) => "not stable",
                None => "not decided either (no stability is claimed)",
            },
            crate::report::number(tau)
        ))
    }
}

/// A verified certificate bounds the true value from one side: the decay rate from below
/// (`certified ≤ α`), the L2 gain from above (`γ ≤ certified`). An exact value beyond its
/// certificate by more than [`crate::app::margin::CONTRADICTION_SLACK`] (relative) means one of
/// the two routes is wrong: said, not printed as two facts.
pub(crate) fn contradictions(decay: (f64, Option<f64>), gain: (Option<f64>, Option<f64>)) -> Vec<String> {
    let slack = crate::app::margin::CONTRADICTION_SLACK;
    let number = crate::report::number;
    let mut out = Vec::new();
    if let (exact, Some(certified)) = decay {
        if certified > exact * (1.0 + slack) + f64::MIN_POSITIVE {
            out.push(format!(
                "CONTRADICTION: the certified decay rate {} exceeds the exact one {}: a root right of the reported one was missed, \
                 or the certificate is wrong (please report it)",
                number(certified),
                number(exact)
            ));
        }
    }
    if let (Some(exact), Some(certified)) = gain {
        if exact > certified * (1.0 + slack) {
            out.push(format!(
                "CONTRADICTION: the exact L2 gain {} exceeds its verified upper bound {}: one of the two routes is wrong (please report it)",
                number(exact),
                number(certified)
            ));
        }
    }
    out
}

/// The exact decay rate and L2 gain of the nominal loop at τ, and their certificates of the
/// requested order.
pub fn performance(request: &PerformanceRequest) -> Result<PerformanceOutcome, AppError> {
    let (g, kp, kv, tau, beta) = (&request.graph, request.gains.kp, request.gains.kv, request.tau, request.effort_weight);
    let _export = crate::app::export::export_scope(request.export_sdpa.as_deref(), "performance")?;
    let settings = LkfSettings::default();
    // Above the functional's size limit the exact values stand alone (the note says so).
    let lkf_fits = g.n() <= crate::lkf::TRACKING_MAX_N;
    // The L2 certificate needs nothing exact, the decay certificate only the exact rate: the
    // certificate of the gain runs beside the exact analysis and the decay certificate (two
    // cores nearly halve the wall time), in order when the SDPs are exported (their files are
    // numbered in the order they are solved, and no speculative SDP is exported). A certificate
    // is kept only where the loop is stable at τ > 0.
    let parallel = request.export_sdpa.is_none() && !lmi::sdpa::ExportScope::active();
    let (exact, l2_certificate) = join(
        parallel,
        || -> Result<_, AppError> {
            let decay = tracking_decay_rate(g, kp, kv, tau)?;
            let order = (decay.exact > 0.0 && decay.resolved() && tau > 0.0 && lkf_fits).then_some(request.order);
            let certificate =
                order.map(|k| certified_decay_rate_at(&LkfSystem::tracking(g, kp, kv)?, tau, k, decay.exact, &settings)).transpose()?;
            let gain = tracking_l2_gain(g, kp, kv, tau, beta, &decay)?;
            Ok((decay, certificate, gain))
        },
        || {
            let certify = |k: usize| -> Result<CertifiedL2, crate::lkf::LkfError> {
                let gain = BesselLegendre::tracking(g, kp, kv, k, &settings)?.with_effort_weight(beta).certified_l2_gain(tau)?;
                Ok(gain.unwrap_or_else(|| CertifiedL2::none(k)))
            };
            (tau > 0.0 && lkf_fits).then(|| l2_gain_at(&LkfSystem::tracking(g, kp, kv)?, tau, request.order, certify)).transpose()
        },
        |(decay, _, _)| decay.exact > 0.0 && decay.resolved() && tau > 0.0,
    );
    let (decay, decay_certificate, gain) = exact?;
    let verdict = Stability::decide(&decay, tau, || crate::delay::tracking_exact_margin(g, kp, kv))?;
    let stable = verdict.stable;
    let order = (stable && decay.resolved() && tau > 0.0 && lkf_fits).then_some(request.order);
    // (Unstable at τ: the speculative certificate, and any error of it, is dropped.)
    let l2_certificate = if order.is_some() { l2_certificate? } else { None };
    let mut notes = vec![format!(
        "exact analysis of the nominal loop (the feedforward error as the input w, per axis); roots confirmed on \
         det(s^2 I + (Kp + Kv s)(L + B e^(-s tau))) to a relative residual of {:.0e}",
        crate::delay::ROOT_RESIDUAL
    )];
    if decay.route == PerformanceRoute::Modal {
        notes.push(
            "modal route (n > 40): Newton and the sweep through the m x m Schur complement onto the informed vehicles and the \
             eigenvectors of L_UU; roots confirmed by a witness vector (an upper bound on sigma_min(T)), sigma_max G(jw) by Lanczos \
             proved to 1e-9 by an inertia count (where the largest eigenvalue is multiple, a proved upper bound)"
                .into(),
        );
    }
    match verdict.unresolved_note(&decay, "loop", "tau", tau) {
        Some(note) => notes.push(note),
        None if !stable => notes
            .push(format!("unstable at tau = {tau}: the rightmost root has real part {:.6e} > 0, the L2 gain is infinite", -decay.exact)),
        None => {}
    }
    if tau == 0.0 {
        notes.push("no delay: the certificates need tau > 0".into());
    }
    if !lkf_fits {
        notes.push(format!(
            "no certificates of the decay rate and L2 gain: n = {} vehicles is above the Bessel-Legendre functional's limit {} \
             (its P is a full (2n + N m)-sided block); the exact values stand alone",
            g.n(),
            crate::lkf::TRACKING_MAX_N
        ));
    }
    let decay_best = decay_certificate.as_ref().and_then(|c| c.certified);
    let l2_best = l2_certificate.as_ref().and_then(|c| c.certified);
    // The L2 order is the certificate's: at a tiny delay order 0 may have proved it (`l2_gain_at`).
    let (decay_order, l2_order) = (decay_best.and(order), l2_best.and(order).and(l2_certificate.as_ref().map(|c| c.order)));
    let decay_route = decay_best.and(decay_certificate.as_ref().map(|c| c.route));
    if let (Some(b), Some(o), Some(route)) = (decay_best, decay_order, decay_route) {
        notes.push(decay_note(b, o, decay.exact, route));
    }
    if let Some(o) = l2_order.filter(|&o| o != request.order) {
        notes.push(small_delay_l2_note(request.order, o));
    }
    if let (Some(b), Some(o), Some(exact)) = (l2_best, l2_order, gain.exact) {
        notes.push(format!(
            "certified L2 gain {b:.6} at order {o} = {:.6} x the exact gain (Bessel-Legendre with \
             V' + z'z - gamma^2 w'w <= -{:.0e} |zeta|^2)",
            b / exact,
            crate::lkf::L2_MARGIN
        ));
    }
    Ok(PerformanceOutcome {
        graph: None,
        n: g.n(),
        kp,
        kv,
        tau,
        stable,
        decay_rate: DecayRateReport {
            exact: decay.exact,
            resolution: decay.resolution,
            resolved: decay.resolved(),
            certified: decay_best,
            order: decay_order,
            route: decay_route,
            solves: decay_certificate.map_or(0, |c| c.solves),
            rightmost_roots: decay.rightmost_roots,
            nodes: decay.nodes,
            exact_route: decay.route,
        },
        l2_gain: L2GainReport {
            exact: gain.exact,
            certified: l2_best,
            order: l2_order,
            certificate: l2_certificate,
            peak_omega: gain.peak_omega,
            effort_weight: gain.effort_weight,
            omega_bound: gain.omega_bound,
            evaluations: gain.evaluations,
        },
        notes,
        contradictions: contradictions((decay.exact, decay_best), (gain.exact, l2_best)),
    })
}

/// Why an L2 certificate has another order than the requested one (`varying::l2_gain_at`).
pub(crate) fn small_delay_l2_note(requested: usize, used: usize) -> String {
    format!(
        "the L2 gain is certified at order {used}: the order-{requested} LMI (terms S/tau in V > 0) is beyond the solver's \
         resolution at this small tau, order {used} has no such terms and proves the same bound at tau"
    )
}

/// The note on a certified decay rate `b` of order `o`, by the functional that certified it.
pub(crate) fn decay_note(b: f64, o: usize, exact: f64, route: DelayRoute) -> String {
    let functional = match route {
        DelayRoute::Constant => "Bessel-Legendre on the alpha-shifted system".to_string(),
        DelayRoute::Range => format!(
            "the constant-delay LMI is beyond the solver's resolution at this small tau; the time-varying functional on \
             [0, tau] of any rate, one certificate for both ends of the shift's delayed gain [1, e^(alpha tau)], proves it for \
             every delay in [0, tau], the constant tau among them (tau x rate scale < {})",
            crate::varying::SMALL_DELAY
        ),
    };
    format!(
        "certified decay rate {b:.6} 1/s at order {o} = {:.4} of the exact rate ({functional}, bisection to {:.0e})",
        b / exact,
        crate::lkf::DECAY_REL_TOL
    )
}

/// `rayon::join` when `parallel`; else `a`, then `b` only where `a` found the loop stable at τ > 0
/// (no speculative SDP is solved, or exported, for an unstable loop).
fn join<A: Send, B: Send>(
    parallel: bool,
    a: impl FnOnce() -> Result<A, AppError> + Send,
    b: impl FnOnce() -> Result<Option<B>, LkfError> + Send,
    needs_b: impl Fn(&A) -> bool,
) -> (Result<A, AppError>, Result<Option<B>, LkfError>) {
    if parallel {
        return rayon::join(a, b);
    }
    let first = a();
    let second = if first.as_ref().is_ok_and(&needs_b) { b() } else { Ok(None) };
    (first, second)
}

#[cfg(test)]
mod tests {
    use super::contradictions;

    #[test]
    fn values_beyond_their_certificates_are_contradictions() {
        // Consistent: certified decay below the exact, exact gain below its bound.
        assert!(contradictions((2.0, Some(1.9)), (Some(3.0), Some(3.1))).is_empty());
        // Within the slack (rounding of two verified numbers): consistent too.
        assert!(contradictions((2.0, Some(2.0 * (1.0 + 1e-7))), (Some(3.0 * (1.0 + 1e-7)), Some(3.0))).is_empty());
        let both = contradictions((2.0, Some(2.1)), (Some(3.2), Some(3.0)));
        assert_eq!(both.len(), 2, "{both:?}");
        assert!(both[0].contains("decay rate 2.1") && both[1].contains("L2 gain 3.2"), "{both:?}");
        // No certificate: nothing to compare.
        assert!(contradictions((2.0, None), (Some(3.0), None)).is_empty());
    }
}
