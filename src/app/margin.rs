//! The largest tolerable delay for given gains, by every requested bound side by side
//! (`uuvlmi margin`; also reported by `design` for the designed gains).
//!
//! JSON: `methods`, `max_tau` (`exact`: the exact delay margin of the nominal loop, `null` when
//! it is stable for every delay; `theorem2`; `bessel_legendre`: an array indexed by order),
//! `ratio_to_exact` (every non-exact bound over the exact margin), `crossing_omega`,
//! `stability_windows` (`[[start, end | null], …]`), `details` (per method).

use serde::Serialize;

use crate::app::time_varying::{
    falsification_of, sampled, time_varying, SampledDetails, SamplingSpec, TimeVaryingDetails, TimeVaryingMaxTau, VariationSpec,
};
use crate::app::AppError;
use crate::delay::{tracking_exact_margin, windows_text, DelayMargin, DelayMarginReport, StabilityWindow};
use crate::falsify::CertificateGap;
use crate::lkf::{self, LkfSettings, OrderReport};
use crate::paper::theorem2::{self, MaxDelayOptions};
use crate::report::{Certificate, Condition, SolverInfo};
use crate::{Gains, Graph};

/// Default highest Bessel–Legendre order of `margin`: 3. On the shipped 3-vehicle topologies
/// with the paper's Example 2 gains order 3 reaches ≥ 0.9999 of the exact margin (order 2:
/// ≥ 0.997) and the whole hierarchy 0..3 takes ~0.2 s (docs/lkf.md).
pub const DEFAULT_HIERARCHY_ORDER: usize = 3;

crate::report::named_kinds! {
    Method {
        Exact => "exact",
        ZeroExclusion => "zero-exclusion",
        Theorem2 => "theorem2",
        BesselLegendre => "bessel-legendre",
        Adaptive => "adaptive",
        Envelope => "envelope",
    }
}

/// The delay bounds `margin` knows (`--methods`; `name()` is the flag's word).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// The exact delay margin of the nominal loop (W̃ = 0): the physical limit.
    Exact,
    /// The zero-exclusion certificate of the nominal loop ([`crate::ZeroExclusion`]): an m×m
    /// reduction (m informed vehicles), so it runs wherever the exact analysis does.
    ZeroExclusion,
    /// Theorem 2's C1–C2 as one SDP (a sufficient, conservative bound).
    Theorem2,
    /// The Bessel–Legendre LKF hierarchy on the nominal loop (sufficient, near the exact margin).
    BesselLegendre,
    /// The robust functional of the adaptive loop (53) itself ([`crate::app::adaptive`]); asked
    /// for by name only (it needs the update law's r, ρ1, ρ2).
    Adaptive,
    /// The operating-envelope certificate on the real vehicle ([`crate::app::envelope`]): asked
    /// for by name only, with a scenario stating the model error, current and thrust limits.
    Envelope,
}

impl Method {
    /// The default list.
    pub const ALL: &'static [Method] = &[Method::Exact, Method::ZeroExclusion, Method::Theorem2, Method::BesselLegendre];
    /// Every method `--methods` accepts.
    pub const KNOWN: &'static [Method] =
        &[Method::Exact, Method::ZeroExclusion, Method::Theorem2, Method::BesselLegendre, Method::Adaptive, Method::Envelope];

    /// Why this method refuses `graph` up front (its size limit, with the reason), or `None`.
    pub fn size_limit_error(self, graph: &Graph) -> Option<String> {
        match self {
            Method::Exact => crate::delay::exact_margin_size_check(graph).err().map(|e| e.to_string()),
            Method::ZeroExclusion => crate::delay::zero_exclusion_size_check(graph).err().map(|e| e.to_string()),
            Method::Theorem2 => theorem2::size_check(graph).err().map(|e| e.to_string()),
            Method::BesselLegendre | Method::Adaptive | Method::Envelope => {
                let n = graph.n();
                (n > lkf::TRACKING_MAX_N).then(|| lkf::LkfError::TooLarge { n, limit: lkf::TRACKING_MAX_N }.to_string())
            }
        }
    }

    /// Parses a `methods` list (deduplicated, in the given order); `None` means all.
    pub fn parse_list<S: AsRef<str>>(list: Option<&[S]>) -> Result<Vec<Method>, AppError> {
        let Some(list) = list else { return Ok(Method::ALL.to_vec()) };
        let mut out = Vec::new();
        for s in list {
            let s = s.as_ref().trim();
            let m = Method::KNOWN.iter().copied().find(|m| m.name() == s).ok_or_else(|| {
                let valid: Vec<&str> = Method::KNOWN.iter().map(|m| m.name()).collect();
                AppError::invalid("methods", format!("unknown method `{s}`; valid methods: {}", valid.join(", ")))
            })?;
            if !out.contains(&m) {
                out.push(m);
            }
        }
        if out.is_empty() {
            return Err(AppError::invalid("methods", "the list is empty"));
        }
        Ok(out)
    }
}

/// A validated `margin` request.
#[derive(Debug, Clone)]
pub struct MarginRequest {
    /// The graph.
    pub graph: Graph,
    /// The gains; `ki` > 0 restricts the methods to those of the loop with integral action.
    pub gains: Gains,
    /// The bounds to compute, in the order reported (without those in `skipped`).
    pub methods: Vec<Method>,
    /// Highest Bessel–Legendre order (orders `0..=order` are reported).
    pub order: usize,
    /// Default methods left out because the graph is beyond their size limit (an explicitly
    /// requested method over its limit is an error instead: the user asked for that number).
    pub skipped: Vec<Skipped>,
    /// Write every SDP solved to this directory (SDPA format, `--export-sdpa`).
    pub export_sdpa: Option<std::path::PathBuf>,
    /// Also the largest certified upper bound of a time-varying delay (`crate::varying`).
    pub time_varying: Option<VariationSpec>,
    /// Also sampled, delayed and lost measurements ([`crate::varying::DelayRange::sampled`]).
    pub sampling: Option<SamplingSpec>,
    /// With `time_varying`: the counterexample search on the nominal loop ([`crate::falsify`]).
    pub falsify: bool,
    /// The scenario of the `envelope` method (vehicles, model error, current, thrust limits,
    /// initial state), and the words the report uses for it.
    pub scenario: Option<(crate::sim::Scenario, String)>,
    /// The `envelope` method's order (`--order` capped at the adaptive certificate's highest,
    /// else that certificate's default).
    pub envelope_order: Option<usize>,
}

/// A method `margin` left out of its defaults, and why.
#[derive(Debug, Clone, Serialize)]
pub struct Skipped {
    /// The method (its `--methods` name in JSON).
    pub method: Method,
    /// Why it was left out: its size limit, or integral action it does not cover.
    pub reason: String,
}

/// With integral action (`ki > 0`) only the methods whose certificate is of that loop run:
/// `exact` (the generic sweep of the 3n loop), `bessel-legendre` (its factored functional) and
/// `envelope`. Theorem 2 and the adaptive certificate are of the paper's law without the
/// integrator: asked for, they are an error naming `ki`; among the defaults they are skipped.
fn integral_action_methods(methods: Vec<Method>, gains: &Gains, defaults: bool) -> Result<(Vec<Method>, Vec<Skipped>), AppError> {
    let Some(ki) = gains.integral() else { return Ok((methods, Vec::new())) };
    let covers = |m: &Method| matches!(m, Method::Exact | Method::BesselLegendre | Method::Envelope);
    let reason = |m: &Method| format!("{}'s certificate is of the law without integral action (ki = {ki})", m.name());
    if let Some(m) = methods.iter().find(|m| !covers(m)).filter(|_| !defaults) {
        return Err(AppError::invalid("ki", format!("{}; methods for it: exact, bessel-legendre, envelope", reason(m))));
    }
    let skipped = methods.iter().filter(|m| !covers(m)).map(|m| Skipped { method: *m, reason: reason(m) }).collect();
    Ok((methods.into_iter().filter(covers).collect(), skipped))
}

/// The nominal loop (`W̃ = 0`) of `gains` as a factored delay system: the paper's PD loop
/// ([`lkf::LkfSystem::tracking`]), or with `ki` the loop with integral action
/// ([`lkf::LkfSystem::tracking_with_integral`]).
pub(crate) fn nominal_system(graph: &Graph, gains: &Gains) -> Result<lkf::LkfSystem, AppError> {
    Ok(match gains.integral() {
        None => lkf::LkfSystem::tracking(graph, gains.kp, gains.kv)?,
        Some(ki) => lkf::LkfSystem::tracking_with_integral(graph, gains.kp, gains.kv, ki)?,
    })
}

/// The exact delay margin of [`nominal_system`]: the structured sweep of the PD loop, or the
/// generic sweep of the 3n loop with integral action.
pub(crate) fn nominal_exact_margin(graph: &Graph, gains: &Gains) -> Result<DelayMarginReport, AppError> {
    Ok(match gains.integral() {
        None => tracking_exact_margin(graph, gains.kp, gains.kv)?,
        Some(_) => crate::delay::exact_delay_margin(&nominal_system(graph, gains)?.delay_system()?)?,
    })
}

/// Splits the default methods into those that run on `graph` and those beyond their size limit.
fn within_size_limits(methods: Vec<Method>, graph: &Graph) -> (Vec<Method>, Vec<Skipped>) {
    let mut kept = Vec::new();
    let mut skipped = Vec::new();
    for m in methods {
        match m.size_limit_error(graph) {
            Some(reason) => skipped.push(Skipped { method: m, reason }),
            None => kept.push(m),
        }
    }
    (kept, skipped)
}

impl MarginRequest {
    /// Validates the request: `methods` by name (`None`: the defaults [`Method::ALL`], minus those
    /// beyond their size limit or not covering integral action), `order` defaults to
    /// [`DEFAULT_HIERARCHY_ORDER`].
    pub fn new<S: AsRef<str>>(graph: Graph, gains: Gains, methods: Option<&[S]>, order: Option<usize>) -> Result<Self, AppError> {
        gains.validate()?;
        let order_given = order;
        let order = order.unwrap_or(DEFAULT_HIERARCHY_ORDER);
        if order > crate::app::criteria::bessel_legendre::MAX_ORDER {
            return Err(AppError::invalid("order", format!("{order}: the Bessel-Legendre order must be 0, 1, 2 or 3")));
        }
        let defaults = methods.is_none();
        let (methods, mut skipped) = match methods {
            Some(list) => (Method::parse_list(Some(list))?, Vec::new()),
            None => within_size_limits(Method::ALL.to_vec(), &graph),
        };
        let (methods, without_integral) = integral_action_methods(methods, &gains, defaults)?;
        skipped.extend(without_integral);
        if methods.is_empty() {
            let reasons: Vec<String> = skipped.iter().map(|k| format!("{}: {}", k.method, k.reason)).collect();
            return Err(AppError::invalid("graph", format!("every method is beyond its size limit; {}", reasons.join("; "))));
        }
        let envelope_order = order_given.map(|o| o.min(crate::app::adaptive::MAX_ADAPTIVE_ORDER));
        Ok(MarginRequest {
            graph,
            gains,
            methods,
            order,
            skipped,
            export_sdpa: None,
            time_varying: None,
            sampling: None,
            falsify: false,
            scenario: None,
            envelope_order,
        })
    }

    /// The scenario the `envelope` method needs (an error when given without that method, or
    /// when that method is asked for without it).
    pub fn with_scenario(mut self, scenario: Option<(crate::sim::Scenario, String)>) -> Result<Self, AppError> {
        let wants = self.methods.contains(&Method::Envelope);
        match (&scenario, wants) {
            (None, true) => {
                return Err(AppError::invalid("scenario", "the envelope method needs a scenario (model error, current, thrust limits)"))
            }
            (Some(_), false) => return Err(AppError::invalid("scenario", "applies to the envelope method only (--methods ...,envelope)")),
            _ => {}
        }
        self.scenario = scenario;
        Ok(self)
    }

    /// Also search the largest certified `τ2` for delays varying as `spec` says.
    pub fn with_time_varying(mut self, spec: Option<VariationSpec>) -> Self {
        self.time_varying = spec;
        self
    }

    /// Also the sampled-measurement search of `spec` (at the highest order).
    pub fn with_sampling(mut self, spec: Option<SamplingSpec>) -> Self {
        self.sampling = spec;
        self
    }
}

/// One method's entry in `max_tau`, `ratio_to_exact` or `max_sample_period`: the key is absent
/// when the method was not requested, and `null` when it was but gave no number (the method's
/// details say why: nothing certified, or for `exact` no finite margin).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub enum MethodValue {
    /// Not requested: the key is left out.
    #[default]
    NotRequested,
    /// Requested, no number: `null`.
    NoValue,
    /// Requested: the delay in seconds (or, in `ratio_to_exact`, the ratio).
    Value(f64),
}

impl MethodValue {
    /// The number, when there is one.
    pub fn value(self) -> Option<f64> {
        match self {
            MethodValue::Value(v) => Some(v),
            MethodValue::NotRequested | MethodValue::NoValue => None,
        }
    }

    /// Whether the method was not requested (its key is left out).
    pub fn is_not_requested(&self) -> bool {
        matches!(self, MethodValue::NotRequested)
    }
}

/// A requested method's answer: its number or `null`.
impl From<Option<f64>> for MethodValue {
    fn from(v: Option<f64>) -> Self {
        v.map_or(MethodValue::NoValue, MethodValue::Value)
    }
}

impl Serialize for MethodValue {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        self.value().serialize(serializer)
    }
}

/// `max_tau`: one entry per requested method (absent when not requested, `null` when none).
#[derive(Debug, Clone, Default, Serialize)]
pub struct MaxTau {
    /// The exact delay margin of the nominal loop \[s\]; `null` when it is stable for every delay or
    /// unstable at τ = 0 (`max_tau_exact_kind` says which).
    #[serde(skip_serializing_if = "MethodValue::is_not_requested")]
    pub exact: MethodValue,
    /// The largest delay Theorem 2 (C1–C2) certifies \[s\]; `null`: none.
    #[serde(skip_serializing_if = "MethodValue::is_not_requested")]
    pub theorem2: MethodValue,
    /// The largest delay the Bessel–Legendre LKF certifies \[s\], per order (index = order; `null`:
    /// none at that order).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bessel_legendre: Option<Vec<Option<f64>>>,
    /// The largest delay the zero-exclusion certificate proves \[s\] (a fraction of the exact
    /// margin, [`crate::delay::ZeroExclusion::max_delay`]); `null`: none.
    #[serde(skip_serializing_if = "MethodValue::is_not_requested")]
    pub zero_exclusion: MethodValue,
    /// The largest certified upper end τ2 of a time-varying delay, per order.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_varying: Option<TimeVaryingMaxTau>,
    /// The largest certified transport delay of sampled measurements (`--sample-period`).
    #[serde(skip_serializing_if = "MethodValue::is_not_requested")]
    pub sampled: MethodValue,
    /// The largest delay certified for the adaptive loop (53) itself.
    #[serde(skip_serializing_if = "MethodValue::is_not_requested")]
    pub adaptive: MethodValue,
    /// The largest delay with a certified operating envelope from the scenario's initial state.
    #[serde(skip_serializing_if = "MethodValue::is_not_requested")]
    pub envelope: MethodValue,
}

/// `ratio_to_exact`: every non-exact bound divided by the exact margin.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Ratios {
    /// The zero-exclusion certificate's delay over the exact margin; `null` without both.
    #[serde(skip_serializing_if = "MethodValue::is_not_requested")]
    pub zero_exclusion: MethodValue,
    /// Theorem 2's certified delay over the exact margin; `null` without both.
    #[serde(skip_serializing_if = "MethodValue::is_not_requested")]
    pub theorem2: MethodValue,
    /// Each order's certified delay over the exact margin (index = order; `null` without both).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bessel_legendre: Option<Vec<Option<f64>>>,
    /// The adaptive loop's certified delay over the exact margin; `null` without both.
    #[serde(skip_serializing_if = "MethodValue::is_not_requested")]
    pub adaptive: MethodValue,
    /// The envelope's certified delay over the exact margin; `null` without both.
    #[serde(skip_serializing_if = "MethodValue::is_not_requested")]
    pub envelope: MethodValue,
}

/// `details.exact`: the exact analysis of the nominal loop.
#[derive(Debug, Clone, Serialize)]
pub struct ExactDetails {
    /// The exact analysis (flattened): the margin, every imaginary-axis crossing, the stability
    /// windows.
    #[serde(flatten)]
    pub report: DelayMarginReport,
    /// What the exact margin describes, in words.
    pub covers: &'static str,
}

/// `details.theorem2`: Theorem 2's largest certified delay and its certificate at τ*.
#[derive(Debug, Clone, Serialize)]
pub struct Theorem2Details {
    /// A delay τ* > 0 is certified (the conditions rebuilt at τ* passed the independent check).
    pub certified: bool,
    /// The certified delay τ* \[s\]; `None` if none.
    pub tau: Option<f64>,
    /// The SDP's optimum `γ* = 1/τ²` before any back-off (`notes` says when τ* was backed off).
    pub gamma: Option<f64>,
    /// `P'`, the form of Q, `delta`, `r` at τ*.
    pub certificate: Certificate,
    /// What C3 then asks of ρ1 at `r = 1/τ*`: `ρ1 > (1 + τ*‖P'N‖²) phi_sq_max`.
    pub rho1_needed: Option<f64>,
    /// What C3 asks of ρ1 with the certificate rescaled to the gains' `r`; `None` without `r` or τ*.
    pub rho1_needed_at_gains_r: Option<f64>,
    /// The bound `sup ‖φ‖²` of C3.
    pub phi_sq_max: f64,
    /// The conditions `P' > 0`, `Q > 0`, C1, C2 rebuilt at τ* and checked independently.
    pub conditions: Vec<Condition>,
    /// Clarabel's status, iterations and solve time.
    pub solver: SolverInfo,
    /// The `lmi` crate's verdict on the SDP's point (`certified`, `infeasible`, …).
    pub verdict: String,
    /// Time spent on the independent rebuild-and-check at τ* \[s\].
    pub verify_time_s: f64,
    /// The margin ε every LMI is required to hold with (`F ⪯ −ε I`).
    pub margin_eps: f64,
    /// What Theorem 2 proves when C1–C3 hold.
    pub covers: &'static str,
    /// Back-offs, the C3 requirement at the gains' `r`, and other remarks.
    pub notes: Vec<String>,
}

/// `details.bessel_legendre`: the search of each order of the hierarchy.
#[derive(Debug, Clone, Serialize)]
pub struct BesselLegendreDetails {
    /// The highest order; orders `0..=order` were searched.
    pub order: usize,
    /// Each order's search: certified delay, bracket, solves, time.
    pub orders: Vec<OrderReport>,
    /// The functional, in words.
    pub functional: &'static str,
    /// What a certificate proves, in words.
    pub covers: &'static str,
    /// The certified delay of every order, and the searches' remarks.
    pub notes: Vec<String>,
}

/// `details.zero_exclusion`: the certificates tried, and the one that proved the delay.
#[derive(Debug, Clone, Serialize)]
pub struct ZeroExclusionDetails {
    /// The search over fractions of the exact margin and its certificate (flattened).
    #[serde(flatten)]
    pub search: crate::delay::MaxZeroExclusion,
    /// What the upper bracket is (the exact margin, or a cap when no delay destabilizes).
    pub upper: &'static str,
    /// What a certificate proves, in words.
    pub covers: &'static str,
    /// Seconds spent on the certificates (the exact margin not included).
    pub seconds: f64,
}

/// `details`: what each method computed.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Details {
    /// The exact analysis; `None` when `exact` was not requested.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub exact: Option<ExactDetails>,
    /// The zero-exclusion certificate at the largest delay it proves (or the last one tried);
    /// `None` when not requested.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub zero_exclusion: Option<ZeroExclusionDetails>,
    /// Theorem 2's search; `None` when not requested.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub theorem2: Option<Theorem2Details>,
    /// The Bessel–Legendre hierarchy; `None` when not requested.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bessel_legendre: Option<BesselLegendreDetails>,
    /// The time-varying delay searches (`--mu`); `None` when not requested.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_varying: Option<TimeVaryingDetails>,
    /// The sampled-measurement search (`--sample-period` or `--max-drops` with `--tau`); `None`
    /// when not requested.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sampled: Option<SampledDetails>,
    /// The adaptive loop's search; `None` when not requested.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub adaptive: Option<crate::app::adaptive::AdaptiveMaxTau>,
    /// The operating envelope's search; `None` when not requested.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub envelope: Option<crate::app::envelope::EnvelopeMaxTau>,
    /// `--falsify`: delay profiles searched for growth of the nominal loop below and above the
    /// time-varying certificate's bound.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub falsification: Option<CertificateGap>,
}

/// One row of the human table.
#[derive(Debug, Clone)]
pub struct BoundRow {
    /// The method's name ([`Method::name`], or `time-varying`, `sampled`).
    pub method: &'static str,
    /// The row's delay \[s\] (for `exact` the exact margin); `None`: none certified, or no finite
    /// margin.
    pub max_tau: Option<f64>,
    /// The exact analysis found no crossing: stable for every delay.
    pub stable_for_all_delays: bool,
    /// `max_tau / exact` (`None` without both numbers; the exact row has none).
    pub ratio: Option<f64>,
    /// One line on the outcome (certified, not certified, stable for every delay, …).
    pub status: String,
    /// Further lines: the orders' values, the brackets, the assumptions.
    pub notes: Vec<String>,
    /// The bound certifies no τ > 0.
    pub negative: bool,
}

impl BoundRow {
    /// The row of a certificate of all delays up to `max_tau` (`None`: none certified), with its
    /// ratio to the exact margin `exact`.
    fn certificate(method: &'static str, max_tau: Option<f64>, exact: Option<f64>, status: String, notes: Vec<String>) -> Self {
        BoundRow { method, max_tau, stable_for_all_delays: false, ratio: ratio(max_tau, exact), status, notes, negative: max_tau.is_none() }
    }
}

/// Every requested bound, in the order requested.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Bounds {
    /// The methods run, by name, in the order requested.
    pub methods: Vec<Method>,
    /// The largest delay of each method.
    pub max_tau: MaxTau,
    /// Why `max_tau.exact` is what it is: `finite`, `stable_for_all_delays` (null: no delay
    /// destabilizes) or `unstable_at_zero` (null: nothing to certify).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_tau_exact_kind: Option<crate::delay::MarginKind>,
    /// The largest certified sampling period for a given delay (`--max-drops` with `--tau`).
    #[serde(skip_serializing_if = "MethodValue::is_not_requested")]
    pub max_sample_period: MethodValue,
    /// Every non-exact bound over the exact margin.
    pub ratio_to_exact: Ratios,
    /// The frequency \[rad/s\] at which the roots reach the imaginary axis at the exact margin;
    /// `None` when the margin is not finite or `exact` was not requested.
    pub crossing_omega: Option<f64>,
    /// The delay intervals of stability, increasing; `None` when `exact` was not requested.
    pub stability_windows: Option<Vec<StabilityWindow>>,
    /// What each method computed.
    pub details: Details,
    /// Default methods not run (size limits), with the reason.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub skipped: Vec<Skipped>,
    /// A certificate of every delay in `[0, τ]` above the exact margin: the two routes disagree
    /// and one is wrong ([`contradictions`]); empty when they agree.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub contradictions: Vec<String>,
    /// The human table, one row per bound (not in the JSON).
    #[serde(skip)]
    pub rows: Vec<BoundRow>,
}

/// Relative slack of [`contradictions`]: the exact margin is refined to about 1e-9 relative and
/// the certificates are verified points, so a certificate above `exact (1 + 1e-6)` is no rounding.
pub const CONTRADICTION_SLACK: f64 = 1e-6;

/// Every certificate of all delays in `[0, τ]` (Theorem 2, Bessel–Legendre at each order, the
/// adaptive loop, the envelope: each contains the nominal loop) must lie at or below the exact
/// margin, the first delay at which a root reaches the axis; one above it means the exact
/// analysis missed a stable stretch or a certificate is wrong, and the tool says so rather than
/// print both as facts. (Time-varying and sampled rows cover other delay sets: not compared.)
pub fn contradictions(max_tau: &MaxTau) -> Vec<String> {
    let mut named: Vec<(String, f64)> = Vec::new();
    let mut add = |name: &str, tau: MethodValue| {
        if let MethodValue::Value(t) = tau {
            named.push((name.to_string(), t));
        }
    };
    add("zero-exclusion", max_tau.zero_exclusion);
    add("theorem2", max_tau.theorem2);
    add("adaptive", max_tau.adaptive);
    add("envelope", max_tau.envelope);
    for (order, t) in max_tau.bessel_legendre.iter().flatten().enumerate() {
        add(&format!("bessel-legendre order {order}"), MethodValue::from(*t));
    }
    certificates_above_margin(max_tau.exact, named)
}

/// [`contradictions`] of named certificates, each of every delay in `[0, τ]`, against the exact
/// margin `exact` (nothing to compare unless it is a value).
pub(crate) fn certificates_above_margin(exact: MethodValue, named: impl IntoIterator<Item = (String, f64)>) -> Vec<String> {
    let MethodValue::Value(exact) = exact else { return Vec::new() };
    let from_zero = [StabilityWindow { start: 0.0, end: Some(exact) }];
    named.into_iter().filter_map(|(name, tau)| certificate_outside_windows(&name, [0.0, tau], &from_zero, None)).collect()
}

/// The CONTRADICTION line of a certificate (`name`) of every constant delay in `[a, b]` (a
/// single delay when `a = b`) that no exact stability window contains, by more than
/// [`CONTRADICTION_SLACK`] (relative); `None` when one does, or when `b` lies beyond the
/// `horizon` the windows are established to (nothing is claimed there).
pub(crate) fn certificate_outside_windows(
    name: &str,
    [a, b]: [f64; 2],
    windows: &[StabilityWindow],
    horizon: Option<f64>,
) -> Option<String> {
    let slack = CONTRADICTION_SLACK;
    let inside = |w: &StabilityWindow| a >= w.start * (1.0 - slack) && w.end.is_none_or(|e| b <= e * (1.0 + slack));
    if windows.iter().any(inside) || horizon.is_some_and(|h| b > h) {
        return None;
    }
    let number = crate::report::number;
    let what = if a == 0.0 {
        format!("every delay up to {} s", number(b))
    } else if a == b {
        format!("the delay {} s", number(a))
    } else {
        format!("every delay in [{}, {}] s", number(a), number(b))
    };
    let margin = windows.iter().find(|w| w.start == 0.0).and_then(|w| w.end).filter(|_| a == 0.0);
    let exact = match margin {
        Some(e) => format!("above the exact margin {} s", number(e)),
        None => format!("outside the exact stability windows {}", windows_text(windows, 6)),
    };
    Some(format!(
        "CONTRADICTION: {name} certifies {what}, {exact}: one of the two routes is wrong, so neither number should be relied on \
         (please report it)"
    ))
}

impl Bounds {
    /// True when every requested bound certifies some τ > 0 (exit 0 of `margin`).
    pub fn all_certify(&self) -> bool {
        self.rows.iter().all(|r| !r.negative)
    }
}

/// The answer of `margin`.
#[derive(Debug, Clone, Serialize)]
pub struct MarginOutcome {
    /// Where the graph came from (a path), when the caller says.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub graph: Option<String>,
    /// Number of vehicles.
    pub n: usize,
    /// Position gain Kp.
    pub kp: f64,
    /// Velocity gain Kv.
    pub kv: f64,
    /// The integral gain when the loop has integral action (every bound is then of that loop).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ki: Option<f64>,
    /// The bounds (flattened: their keys are this object's).
    #[serde(flatten)]
    pub bounds: Bounds,
}

/// Computes every requested bound.
pub fn margin(request: &MarginRequest) -> Result<MarginOutcome, AppError> {
    let _export = crate::app::export::export_scope(request.export_sdpa.as_deref(), "margin")?;
    let mut bounds = compute(&request.methods, &request.graph, &request.gains, request.order)?;
    if request.methods.contains(&Method::Envelope) {
        envelope_row(request, &mut bounds)?;
    }
    bounds.skipped = request.skipped.clone();
    if request.time_varying.is_some() || request.sampling.is_some() {
        varying_rows(request, &mut bounds)?;
    }
    if let Some(ki) = request.gains.integral() {
        for row in &mut bounds.rows {
            row.notes.push(format!("of the loop with integral action ki = {ki} (3n states, docs/robustness.md#integral-action)"));
        }
    }
    bounds.contradictions = contradictions(&bounds.max_tau);
    let ki = request.gains.integral();
    Ok(MarginOutcome { graph: None, n: request.graph.n(), kp: request.gains.kp, kv: request.gains.kv, ki, bounds })
}

fn ratio(tau: Option<f64>, exact: Option<f64>) -> Option<f64> {
    tau.zip(exact).map(|(t, e)| t / e)
}

/// The bounds for `methods` (`order`: highest Bessel–Legendre order).
pub fn compute(methods: &[Method], graph: &Graph, gains: &Gains, order: usize) -> Result<Bounds, AppError> {
    let mut out = Bounds { methods: methods.to_vec(), ..Bounds::default() };
    // The exact margin first: every other bound's ratio refers to it.
    let exact = if methods.contains(&Method::Exact) { Some(nominal_exact_margin(graph, gains)?) } else { None };
    let exact_tau = exact.as_ref().and_then(DelayMarginReport::max_tau);
    for &method in methods {
        let row = match (method, &exact) {
            (Method::Exact, Some(report)) => exact_row(report.clone(), &mut out),
            (Method::Exact, None) => continue,
            (Method::ZeroExclusion, _) => zero_exclusion_row(graph, gains, exact_tau, &mut out)?,
            (Method::Theorem2, _) => theorem2_row(graph, gains, exact_tau, &mut out)?,
            (Method::BesselLegendre, _) => bessel_legendre_row(graph, gains, order, exact.as_ref(), &mut out)?,
            (Method::Adaptive, _) => adaptive_row(graph, gains, order, exact_tau, &mut out)?,
            // Needs the request's scenario: added by [`margin`] after the others.
            (Method::Envelope, _) => continue,
        };
        out.rows.push(row);
    }
    out.contradictions = contradictions(&out.max_tau);
    Ok(out)
}

fn exact_row(report: DelayMarginReport, out: &mut Bounds) -> BoundRow {
    let mut notes = vec![format!("stability windows (delay intervals): {}", windows_text(&report.stability_windows, 6))];
    if let Some(h) = report.windows_horizon {
        notes.push(format!("windows established up to tau = {h:.6} only"));
    }
    let status = match report.margin {
        DelayMargin::Finite { omega, .. } => format!("roots +/-j{omega:.6} reach the axis (nominal loop, W~ = 0)"),
        DelayMargin::StableForAllDelays => "stable for every delay (nominal loop, W~ = 0)".into(),
        DelayMargin::UnstableAtZero if report.unstable_roots_at_zero == 0 => format!(
            "NOT DECIDED at tau = 0: a root within 1e-12 (relative) of the imaginary axis, spectral abscissa {} (nominal loop)",
            crate::report::number(report.abscissa_at_zero)
        ),
        DelayMargin::UnstableAtZero => "UNSTABLE at tau = 0 (nominal loop)".into(),
    };
    out.max_tau.exact = report.max_tau().into();
    out.max_tau_exact_kind = Some(report.margin.kind());
    out.crossing_omega = report.crossing_omega();
    out.stability_windows = Some(report.stability_windows.clone());
    let row = BoundRow {
        method: Method::Exact.name(),
        max_tau: report.max_tau(),
        stable_for_all_delays: report.margin == DelayMargin::StableForAllDelays,
        ratio: None,
        status,
        notes,
        negative: report.margin == DelayMargin::UnstableAtZero,
    };
    out.details.exact = Some(ExactDetails {
        report,
        covers: "the nominal tracking loop (W~ = 0): asymptotic stability of E' = A0 E + A1 E(t - tau) exactly for the delays in stability_windows",
    });
    row
}

/// What a zero-exclusion certificate proves.
pub(crate) const ZERO_EXCLUSION_COVERS: &str = "the nominal tracking loop (W~ = 0): no characteristic root reaches the imaginary axis \
     for any constant delay in [0, tau], so it is asymptotically stable for all of them (double precision with the reported roundoff \
     allowance, not interval arithmetic)";

/// The zero-exclusion row: the largest fraction of the exact margin (or the cap) it proves.
fn zero_exclusion_row(graph: &Graph, gains: &Gains, exact: Option<f64>, out: &mut Bounds) -> Result<BoundRow, AppError> {
    let started = std::time::Instant::now();
    // Its own size limit first: the upper bracket (the exact margin) costs seconds at this size.
    let problem = crate::delay::ZeroExclusion::new(graph, gains.kp, gains.kv)?;
    let (upper, source) = nominal_upper(graph, gains, exact)?;
    let search = problem.max_delay(upper, &Default::default())?;
    let seconds = started.elapsed().as_secs_f64();
    let top = search.tau;
    let c = &search.certificate;
    let notes = vec![format!(
        "Z is {} x {} ({} vehicles): {} frequency cells on ({:.3e}, {:.4}] rad/s, {} singular values, largest roundoff \
         allowance {:.1e}, {:.3} s; tried {}",
        c.informed,
        c.informed,
        c.vehicles,
        c.cells,
        c.omega_low,
        c.omega_max,
        c.evaluations,
        c.largest_allowance,
        seconds,
        search.tried.iter().map(|t| format!("{:.6} ({})", t.tau, t.verdict)).collect::<Vec<_>>().join(", ")
    )];
    let status = match top {
        Some(_) => "zero exclusion proved on the m x m reduction (nominal loop, W~ = 0)".to_string(),
        None => format!("no delay proved (last tried {:.6}: {})", c.tau, c.verdict),
    };
    out.max_tau.zero_exclusion = top.into();
    out.ratio_to_exact.zero_exclusion = ratio(top, exact).into();
    out.details.zero_exclusion = Some(ZeroExclusionDetails { search, upper: source, covers: ZERO_EXCLUSION_COVERS, seconds });
    Ok(BoundRow::certificate(Method::ZeroExclusion.name(), top, exact, status, notes))
}

fn theorem2_row(graph: &Graph, gains: &Gains, exact: Option<f64>, out: &mut Bounds) -> Result<BoundRow, AppError> {
    let m = theorem2::max_delay(graph, gains.kp, gains.kv, gains.phi_sq_max_or_default(), &MaxDelayOptions::default())?;
    let mut notes = m.notes.clone();
    let rho1_at_given_r = gains.r.and_then(|r| m.rho1_needed_at(r));
    if let (Some(r), Some(need)) = (gains.r, rho1_at_given_r) {
        notes.push(format!("with the gains' r = {r}, C3 at tau* needs rho1 > {need:.6}"));
    }
    let mut certificate = Certificate::new();
    if let Some(p) = &m.p_prime {
        certificate = certificate.matrix_entry("P'", p);
    }
    certificate = certificate.text_entry("Q_form", "Q = C2m + delta*I (tau*r = 1)").scalar_entry("delta", m.delta).scalar_entry("r", m.r);
    let status = format!("{} (Clarabel {})", if m.certified { "certified" } else { "no tau > 0 certified" }, m.solver.status);
    out.max_tau.theorem2 = m.tau.into();
    out.ratio_to_exact.theorem2 = ratio(m.tau, exact).into();
    out.details.theorem2 = Some(Theorem2Details {
        certified: m.certified,
        tau: m.tau,
        gamma: m.gamma,
        certificate,
        rho1_needed: m.rho1_needed,
        rho1_needed_at_gains_r: rho1_at_given_r,
        phi_sq_max: m.phi_sq_max,
        conditions: m.conditions.clone(),
        solver: m.solver.clone(),
        verdict: m.verdict.clone(),
        verify_time_s: m.verify_time_s,
        margin_eps: theorem2::FIXED_MARGIN,
        covers: theorem2::COVERS,
        notes: notes.clone(),
    });
    Ok(BoundRow::certificate(Method::Theorem2.name(), m.tau, exact, status, notes))
}

/// `exact`: the nominal loop's exact analysis when `compute` ran it (the integral loop's search
/// is bracketed by it; computed here otherwise).
fn bessel_legendre_row(
    graph: &Graph,
    gains: &Gains,
    order: usize,
    exact_report: Option<&DelayMarginReport>,
    out: &mut Bounds,
) -> Result<BoundRow, AppError> {
    let exact = exact_report.and_then(DelayMarginReport::max_tau);
    let levels = match gains.integral() {
        None => lkf::BesselLegendre::tracking(graph, gains.kp, gains.kv, order, &LkfSettings::default())?.hierarchy()?.1,
        Some(_) => {
            let margin = match exact_report {
                Some(report) => report.margin,
                None => nominal_exact_margin(graph, gains)?.margin,
            };
            lkf::BesselLegendre::new(&nominal_system(graph, gains)?, order, &LkfSettings::default())?.hierarchy_with_margin(&margin)?
        }
    };
    let by_order: Vec<Option<f64>> = levels.iter().map(|m| m.certified).collect();
    let top = by_order.last().copied().flatten();
    let values: Vec<String> = by_order.iter().map(|h| h.map_or("none".into(), |h| format!("{h:.6}"))).collect();
    let mut notes = vec![format!("orders 0..{order}: {}", values.join(", "))];
    notes.extend(levels.iter().find_map(|m| m.note.clone()));
    out.ratio_to_exact.bessel_legendre = Some(by_order.iter().map(|t| ratio(*t, exact)).collect());
    out.max_tau.bessel_legendre = Some(by_order);
    out.details.bessel_legendre = Some(BesselLegendreDetails {
        order,
        orders: levels.iter().map(OrderReport::from).collect(),
        functional: "V = z'Pz + int y'Sy + h int int y_dot'R y_dot over the delayed output y = (K kron B_I) E of the informed vehicles (exact factorization A1 = Bd C), z = [E; h Omega_0..h Omega_{N-1}]; relaxed positivity P + diag(0, S, 3S, ...)/h > 0",
        covers: "the nominal tracking loop (W~ = 0, target acceleration known or perfectly estimated): asymptotic stability for every delay up to the certified value (verified LKF certificate)",
        notes: notes.clone(),
    });
    let status = match top {
        Some(_) => format!("order {order}: verified LKF certificate (nominal loop, W~ = 0)"),
        None => format!("order {order}: no delay certified"),
    };
    Ok(BoundRow::certificate(Method::BesselLegendre.name(), top, exact, status, notes))
}

/// The adaptive loop's row: the largest τ its robust functional certifies (order `min(order, 2)`,
/// φ's box from the default scenario's basis), bisected below the nominal loop's exact margin.
fn adaptive_row(graph: &Graph, gains: &Gains, order: usize, exact: Option<f64>, out: &mut Bounds) -> Result<BoundRow, AppError> {
    use crate::app::adaptive::{max_certified_tau, AdaptiveRequest, MAX_ADAPTIVE_ORDER};
    let order = order.min(MAX_ADAPTIVE_ORDER);
    let (upper, source) = nominal_upper(graph, gains, exact)?;
    let request = AdaptiveRequest::new(graph.clone(), gains, 0.5 * upper, Some(order), None, None)?;
    let search = max_certified_tau(&request, upper, source, ADAPTIVE_REL_TOL)?;
    let top = search.certified;
    out.max_tau.adaptive = top.into();
    out.ratio_to_exact.adaptive = ratio(top, exact).into();
    let notes = vec![format!(
        "law (29) with the update law (37) (r = {}, rho1 = {}, rho2 = {}), robust for every phi(t) in the box of the default scenario's basis; {} LMI solves",
        request.law.r,
        request.law.rho1,
        request.law.rho2,
        2 * search.tested.len()
    )];
    out.details.adaptive = Some(search);
    Ok(BoundRow::certificate(
        Method::Adaptive.name(),
        top,
        exact,
        match top {
            Some(_) => format!("order {order}: verified robust certificate of the adaptive loop (53)"),
            None => format!("order {order}: no delay certified for the adaptive loop"),
        },
        notes,
    ))
}

/// The upper bracket of a certificate containing the nominal loop: its exact margin (the one
/// `compute` found, else computed now), or the LKF search's cap when no delay destabilizes it.
pub(crate) fn nominal_upper(graph: &Graph, gains: &Gains, exact: Option<f64>) -> Result<(f64, &'static str), AppError> {
    Ok(match exact {
        Some(e) => upper_bracket(Some(e)),
        None => upper_bracket(nominal_exact_margin(graph, gains)?.max_tau()),
    })
}

/// The upper bracket a computed exact margin gives (`None`: stable for every delay, the cap).
pub(crate) fn upper_bracket(exact: Option<f64>) -> (f64, &'static str) {
    match exact {
        Some(e) => (e, "exact margin of the nominal loop"),
        None => (LkfSettings::default().h_cap, "cap (no finite exact margin)"),
    }
}

/// The envelope row (`--methods ...,envelope --scenario S`): [`crate::app::envelope::max_envelope_tau`].
fn envelope_row(request: &MarginRequest, out: &mut Bounds) -> Result<(), AppError> {
    let scenario = request.scenario.as_ref().ok_or_else(|| AppError::invalid("scenario", "the envelope method needs a scenario"))?;
    let exact = out.max_tau.exact.value();
    let upper = nominal_upper(&request.graph, &request.gains, exact)?;
    let search = crate::app::envelope::max_envelope_tau(scenario, &request.graph, &request.gains, request.envelope_order, upper)?;
    let top = search.certified;
    let mut notes = vec![format!(
        "{} ({} envelope certificates, {:.1} s): model error, {}, thrust limits from {}",
        search.scenario,
        search.tested.len(),
        search.seconds,
        super::envelope::current_words(search.assumptions.current_max, search.assumptions.current_rate_max),
        search.assumptions.thrust_source
    )];
    if let Some(u) = &search.ultimate_bound {
        notes.push(format!("at that delay: lim sup |e_p| <= {:.4} m, lim sup |e_v| <= {:.4} m/s", u.position_m, u.velocity_m_s));
    }
    if top.is_none() {
        let each: Vec<String> =
            search.tested.iter().map(|t| format!("{:.6} ({})", t.tau, t.failed.map_or("not certified", |k| k.name()))).collect();
        notes.push(format!("tested tau = {} (the failing constraint in brackets; details.envelope.tested)", each.join(", ")));
    }
    if let Some(f) = &search.failed_above {
        let what = f.failed.map_or("not certified", |k| k.name());
        notes.push(format!("at tau = {:.6} it fails ({what}): {}", f.tau, f.reason.clone().unwrap_or_default()));
    }
    let row = BoundRow::certificate(
        Method::Envelope.name(),
        top,
        exact,
        match top {
            Some(_) => format!("order {}: certified operating envelope on the real vehicle (module robust)", search.order),
            None => format!("order {}: no tested delay has a certified envelope from the scenario's initial state", search.order),
        },
        notes,
    );
    let position = request.methods.iter().position(|m| *m == Method::Envelope).unwrap_or(out.rows.len()).min(out.rows.len());
    out.rows.insert(position, row);
    out.max_tau.envelope = top.into();
    out.ratio_to_exact.envelope = ratio(top, exact).into();
    out.details.envelope = Some(search);
    Ok(())
}

/// Relative tolerance of the adaptive row's bisection.
const ADAPTIVE_REL_TOL: f64 = 1e-3;

/// The time-varying and sampled rows (`--mu`, `--sample-period`/`--max-drops`): the nominal loop's
/// factored functional, bracketed by its exact stability windows.
fn varying_rows(request: &MarginRequest, out: &mut Bounds) -> Result<(), AppError> {
    let (graph, gains, order) = (&request.graph, &request.gains, request.order);
    let system = nominal_system(graph, gains)?;
    // The exact analysis when `margin` already ran it, else now (every bracket comes from it).
    let report = match &out.details.exact {
        Some(d) => d.report.clone(),
        None => nominal_exact_margin(graph, gains)?,
    };
    let exact = report.max_tau();
    if let Some(spec) = &request.time_varying {
        let (max_tau, details) = time_varying(&system, order, spec, &report)?;
        let top = max_tau.by_order.last().copied().flatten();
        let values: Vec<String> = max_tau.by_order.iter().map(|h| h.map_or("none".into(), |h| format!("{h:.6}"))).collect();
        let rate = spec.rate.mu().map_or("any rate".to_string(), |mu| format!("|tau'| <= {mu}"));
        let mut notes = vec![format!("tau(t) in [{}, tau_max], {rate}; orders 0..{order}: {}", spec.tau_min, values.join(", "))];
        notes.extend(details.report.note.clone());
        out.rows.push(BoundRow::certificate(
            "time-varying",
            top,
            exact,
            match top {
                Some(_) => format!("order {order}: verified certificate for every delay profile in the range"),
                None => format!("order {order}: no range certified"),
            },
            notes,
        ));
        if request.falsify {
            let nominal = system.delay_system()?;
            out.details.falsification = falsification_of(&nominal, spec, &max_tau, exact)?;
        }
        out.max_tau.time_varying = Some(max_tau);
        out.details.time_varying = Some(details);
    }
    if let Some(spec) = &request.sampling {
        let details = sampled(&system, order, spec, &report)?;
        let certified = details.search.as_ref().and_then(|s| s.certified);
        let (status, max_tau) = match spec {
            SamplingSpec::LargestDelay { period, max_drops } => {
                out.max_tau.sampled = certified.into();
                (format!("largest transport delay with packets every {period} s, up to {max_drops} lost in a row"), certified)
            }
            SamplingSpec::LargestPeriod { tau, max_drops } => {
                out.max_sample_period = certified.into();
                let s = format!(
                    "largest sampling period {} s with transport delay {tau} s, up to {max_drops} lost in a row",
                    certified.map_or("none".into(), |p| format!("{p:.6}"))
                );
                (s, Some(*tau).filter(|_| certified.is_some()))
            }
        };
        out.rows.push(BoundRow {
            method: "sampled",
            max_tau,
            stable_for_all_delays: false,
            ratio: None,
            status,
            notes: details.note.iter().cloned().collect(),
            negative: certified.is_none(),
        });
        out.details.sampled = Some(details);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{certificate_outside_windows, certificates_above_margin, MethodValue, CONTRADICTION_SLACK};
    use crate::delay::StabilityWindow;

    fn w(start: f64, end: Option<f64>) -> StabilityWindow {
        StabilityWindow { start, end }
    }

    #[test]
    fn certificates_beyond_the_exact_windows_are_contradictions() {
        let named = |t: f64| vec![("x".to_string(), t)];
        // Below, at, and within the slack of the margin: none; above it: one, naming both numbers.
        for t in [0.5, 1.0, 1.0 + 0.5 * CONTRADICTION_SLACK] {
            assert!(certificates_above_margin(MethodValue::Value(1.0), named(t)).is_empty(), "{t}");
        }
        let above = certificates_above_margin(MethodValue::Value(1.0), named(1.01));
        assert_eq!(above.len(), 1);
        assert!(above[0].starts_with("CONTRADICTION: x certifies every delay up to 1.01 s, above the exact margin 1 s"), "{}", above[0]);
        // No finite margin (stable for every delay, or not requested): nothing to compare.
        assert!(certificates_above_margin(MethodValue::NoValue, named(1e9)).is_empty());
        assert!(certificates_above_margin(MethodValue::NotRequested, named(1e9)).is_empty());
        // Windows away from 0: an interval inside one is fine, across a gap or outside all is not.
        let windows = [w(0.0, Some(1.0)), w(2.0, Some(3.0))];
        assert!(certificate_outside_windows("x", [2.1, 2.9], &windows, None).is_none());
        assert!(certificate_outside_windows("x", [2.5, 2.5], &windows, None).is_none());
        let across = certificate_outside_windows("x", [0.5, 2.5], &windows, None).expect("across the gap");
        assert!(across.contains("every delay in [0.5, 2.5] s, outside the exact stability windows"), "{across}");
        let point = certificate_outside_windows("x", [1.5, 1.5], &windows, None).expect("in the gap");
        assert!(point.contains("the delay 1.5 s"), "{point}");
        // Unstable at 0 with no window: any certificate is one, unless beyond the windows' horizon.
        assert!(certificate_outside_windows("x", [0.0, 0.1], &[], None).is_some());
        assert!(certificate_outside_windows("x", [4.0, 5.0], &windows, Some(3.5)).is_none());
        assert!(certificate_outside_windows("x", [0.0, 1e9], &[w(0.0, None)], None).is_none());
    }
}
