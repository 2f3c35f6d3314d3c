//! The exact delay margin, every imaginary-axis crossing and the stability windows of a generic
//! `ẋ = A x + A_d x(t − h)`, and optionally its Bessel–Legendre certificates
//! (`uuvlmi delay-system`): the largest certified delay from 0 per order, the certified
//! sub-interval of every stability window when there is more than the first one or the system is
//! unstable at `h = 0` (`crate::lkf`), or with a delay `tau` the verdicts at that delay
//! alone.

use serde::Serialize;

use crate::app::error::require;
use crate::app::time_varying::{falsification_of, time_varying, TimeVaryingDetails, TimeVaryingMaxTau, VariationSpec};
use crate::app::AppError;
use crate::delay::{exact_delay_margin, DelayMarginReport, DelaySystem, StabilityWindow};
use crate::falsify::CertificateGap;
use crate::lkf::{has_windows_beyond_first, window_hierarchy, WindowCertificate, WindowReport};
use crate::lkf::{Balancing, TimeScale};
use crate::lkf::{BesselLegendre, LkfSettings, LkfSystem, MaxDelay, OrderReport};
use crate::report::number;

/// A validated request.
#[derive(Debug, Clone)]
pub struct DelaySystemRequest {
    /// The delay system `ẋ = A x + A_d x(t − h)`.
    pub system: DelaySystem,
    /// Also certify with the Bessel–Legendre hierarchy of orders `0..=order`.
    pub order: Option<usize>,
    /// Settings of the LKF searches (LMI margin ε, bisection tolerance, balancing).
    pub lkf: LkfSettings,
    /// Test this one delay instead of searching ([`DelaySystemRequest::with_tau`]).
    pub tau: Option<f64>,
    /// Write every SDP solved to this directory (SDPA format, `--export-sdpa`).
    pub export_sdpa: Option<std::path::PathBuf>,
    /// Also the largest certified upper bound of a time-varying delay (`crate::varying`; orders
    /// `0..=order`, order 1 when none is given).
    pub time_varying: Option<VariationSpec>,
    /// With `time_varying`: search delay profiles for counterexamples at 0.95 of the highest
    /// order's certified bound and above it ([`crate::falsify`]).
    pub falsify: bool,
}

impl DelaySystemRequest {
    /// `lkf_margin`: the ε of every LKF LMI (they are homogeneous, so it only fixes the scale);
    /// `rel_tol`: relative tolerance of the delay bisection.
    pub fn new(system: DelaySystem, order: Option<usize>, lkf_margin: Option<f64>, rel_tol: Option<f64>) -> Result<Self, AppError> {
        if let Some(n) = order.filter(|&n| n > crate::app::criteria::bessel_legendre::MAX_ORDER) {
            return Err(AppError::invalid("order", format!("{n}: the Bessel-Legendre order must be 0, 1, 2 or 3")));
        }
        let defaults = LkfSettings::default();
        let margin = require("lkf_margin", lkf_margin.unwrap_or(1.0), 0.0, true)?;
        if !(1e-6..=1e6).contains(&margin) {
            return Err(AppError::invalid(
                "lkf_margin",
                format!("{} must be in [1e-6, 1e6] (the LMIs are homogeneous: the margin only fixes their scale)", number(margin)),
            ));
        }
        let rel_tol = require("rel_tol", rel_tol.unwrap_or(defaults.rel_tol), 0.0, true)?;
        if !(1e-12..1.0).contains(&rel_tol) {
            return Err(AppError::invalid("rel_tol", format!("{} must be in [1e-12, 1)", number(rel_tol))));
        }
        Ok(DelaySystemRequest {
            system,
            order,
            lkf: LkfSettings { margin, rel_tol, ..defaults },
            tau: None,
            export_sdpa: None,
            time_varying: None,
            falsify: false,
        })
    }

    /// Also search the largest certified `τ2` for delays varying as `spec` says.
    pub fn with_time_varying(mut self, spec: Option<VariationSpec>) -> Self {
        self.time_varying = spec;
        self
    }

    /// Test the one delay `tau` (finite, > 0; needs an order): the exact verdict there and the
    /// LMI of each order at `tau`, instead of the searches.
    pub fn with_tau(mut self, tau: Option<f64>) -> Result<Self, AppError> {
        if let Some(t) = tau {
            require("tau", t, 0.0, true)?;
            if self.order.is_none() {
                return Err(AppError::invalid("tau", "needs an order (--order N): the Bessel-Legendre verdict at tau is per order"));
            }
        }
        self.tau = tau;
        Ok(self)
    }

    /// Whether the LMIs are solved on balanced data (the default) or on the data as given
    /// (`crate::lkf`; certificates are verified on the data as given either way).
    pub fn with_balance(mut self, balance: bool) -> Self {
        self.lkf.balance = balance;
        self
    }
}

/// The data the LKF LMIs were solved on, in `balancing`: absent without LMIs, `null` as given,
/// else the balancing.
#[derive(Debug, Clone, Default)]
pub enum LmiData {
    /// No LMI was solved (no order requested): the key is left out.
    #[default]
    NotApplicable,
    /// The data as given (`--no-balance`): `null`.
    AsGiven,
    /// Balanced data.
    Balanced(BalancingReport),
}

impl LmiData {
    /// Whether no LMI was solved (the key is left out).
    pub fn is_not_applicable(&self) -> bool {
        matches!(self, LmiData::NotApplicable)
    }
}

impl Serialize for LmiData {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match self {
            LmiData::Balanced(b) => serializer.serialize_some(b),
            LmiData::NotApplicable | LmiData::AsGiven => serializer.serialize_none(),
        }
    }
}

/// The balancing the LKF LMIs were solved with (`crate::lkf`); the time unit of the LMI at
/// delay `h` is `time_scale` (`delay`: `s = h`).
#[derive(Debug, Clone, Serialize)]
pub struct BalancingReport {
    /// How the time unit of the balanced LMI was chosen.
    pub time_scale: TimeScale,
    /// The diagonal of `D` in `x = D z` (powers of 2).
    pub state_scaling: Vec<f64>,
    /// The diagonal of `E` in `y = E ỹ` (here `E = D`: the whole state is delayed).
    pub output_scaling: Vec<f64>,
}

/// `max_tau`: the largest delay \[s\] each method proves.
#[derive(Debug, Clone, Default, Serialize)]
pub struct SystemMaxTau {
    /// The exact delay margin (`null`: stable for every delay, or unstable at h = 0).
    pub exact: Option<f64>,
    /// The largest certified delay \[s\] per Bessel–Legendre order (index = order; `None`: nothing
    /// certified at that order); `None` without an order, or with `tau`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bessel_legendre: Option<Vec<Option<f64>>>,
    /// The largest certified upper end τ2 of a time-varying delay; `None` when not requested.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_varying: Option<TimeVaryingMaxTau>,
}

/// `ratio_to_exact`: the certified delays over the exact margin.
#[derive(Debug, Clone, Serialize)]
pub struct SystemRatios {
    /// Per order (index = order); `None` where nothing is certified or the margin is not exact.
    pub bessel_legendre: Vec<Option<f64>>,
}

/// The answer: `max_tau`, the exact analysis's details (flattened), and with an order the
/// per-order certificates.
#[derive(Debug, Clone, Serialize)]
pub struct DelaySystemOutcome {
    /// Where the system came from (a path), when the caller says.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
    /// The largest delay each method proves.
    pub max_tau: SystemMaxTau,
    /// The exact analysis (flattened: its keys are this object's): the margin, every
    /// imaginary-axis crossing, the stability windows.
    #[serde(flatten)]
    pub exact: DelayMarginReport,
    /// The certified delays over the exact margin; `None` without an order, or with `tau`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ratio_to_exact: Option<SystemRatios>,
    /// The search of each order `0..=N` from h = 0; `None` without an order, or with `tau`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bessel_legendre: Option<Vec<OrderReport>>,
    /// With an order, when the system is unstable at `h = 0` or has more than one stability
    /// window: `[order][window]` (`crate::lkf`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bessel_legendre_windows: Option<Vec<Vec<WindowReport>>>,
    /// With a delay `tau`: the verdicts at that delay (the searches are not run).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub at_tau: Option<SystemAtTau>,
    /// With an order: the balancing of the LMIs (`null` when solved on the data as given).
    #[serde(skip_serializing_if = "LmiData::is_not_applicable")]
    pub balancing: LmiData,
    /// What a certificate covers, in words; `None` without an order.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub covers: Option<&'static str>,
    /// The searches of a time-varying delay, per order; `None` when not requested.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_varying: Option<TimeVaryingDetails>,
    /// `--falsify`: the search below and above the certified bound.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub falsification: Option<CertificateGap>,
    /// A certificate of constant delays that no exact stability window contains (from 0, in a
    /// window, at `tau`, or the constant delays of a time-varying range): the two routes
    /// disagree and one is wrong (`crate::app::margin::contradictions`); empty when they agree.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub contradictions: Vec<String>,
    /// The per-order results (for the human table).
    #[serde(skip)]
    pub levels: Vec<MaxDelay>,
}

/// The verdicts at one delay `tau`.
#[derive(Debug, Clone, Serialize)]
pub struct SystemAtTau {
    /// The delay tested \[s\].
    pub tau: f64,
    /// From the exact stability windows: asymptotically stable at `tau` (`null`: not decided,
    /// beyond the windows' horizon or with an eigenvalue of `A + A_d` on the imaginary axis).
    pub exact_stable: Option<bool>,
    /// The stability window containing `tau` (`[start, end|null]`).
    pub window: Option<StabilityWindow>,
    /// The LMI of each order `0..=N` at `tau`, solved and verified.
    pub bessel_legendre: Vec<PointVerdict>,
    /// Set when a certificate and the exact verdict disagree (a certificate at an unstable delay
    /// would be a bug: report it); the same lines are the outcome's `contradictions`.
    pub note: Option<String>,
}

/// One order's LMI at `tau`.
#[derive(Debug, Clone, Serialize)]
pub struct PointVerdict {
    /// The Bessel–Legendre order.
    pub order: usize,
    /// The independent check on the given data passed.
    pub certified: bool,
    /// The `lmi` crate's verdict (`certified`, `infeasible`, ...).
    pub verdict: String,
    /// The smallest margin proved over the four LMIs on the given data (`null` without a point);
    /// at least `margin` when certified.
    pub worst_margin: Option<f64>,
    /// The margin `ε` each LMI was required to hold with.
    pub margin: f64,
    /// Wall time of the solves \[s\].
    pub seconds: f64,
    /// `constant`: the constant-delay functional at tau; `range`: it failed at this small tau
    /// and the time-varying functional on `[0, tau]` decided ([`crate::varying::check_constant_delay`]).
    pub route: crate::varying::DelayRoute,
}

impl DelaySystemOutcome {
    /// Exit 0: computed, and with an order, the highest order certifies some delay (in the first
    /// window from 0 or in any stability window), or with `tau` the highest order certifies `tau`.
    pub fn succeeded(&self) -> bool {
        if let Some(at) = &self.at_tau {
            return at.bessel_legendre.last().is_some_and(|v| v.certified);
        }
        let from_zero = self.bessel_legendre.as_ref().is_none_or(|l| l.last().is_some_and(|m| m.certified.is_some()));
        let in_windows =
            self.bessel_legendre_windows.as_ref().is_some_and(|w| w.last().is_some_and(|row| row.iter().any(|c| c.certified.is_some())));
        (from_zero || in_windows) && self.max_tau.time_varying.as_ref().is_none_or(|t| t.by_order.last().copied().flatten().is_some())
    }
}

/// What a certificate of `delay-system` covers: the first window from 0, and the windows' ends.
const COVERS: &str = "the nominal system x' = A x + Ad x(t-h): every certified delay h (and every smaller one, by the bisection's \
     assumption) is a verified Lyapunov-Krasovskii certificate; in bessel_legendre_windows both ends of each certified [a, b] are \
     verified certificates and the delays between them are covered by the same assumption (a = 0: every h in (0, b])";
const COVERS_AT_TAU: &str = "the nominal system x' = A x + Ad x(t-h) at the one delay tau: a certified order is a verified \
     Lyapunov-Krasovskii certificate of asymptotic stability at that delay";

/// Runs the exact analysis and, with an order, the certificates the request asks for.
pub fn delay_system(request: &DelaySystemRequest) -> Result<DelaySystemOutcome, AppError> {
    let _export = crate::app::export::export_scope(request.export_sdpa.as_deref(), "delay-system")?;
    let exact = exact_delay_margin(&request.system)?;
    let system = LkfSystem::full(&request.system);
    let at_tau = match (request.order, request.tau) {
        (Some(order), Some(tau)) => Some(verdicts_at(&system, order, tau, &exact, &request.lkf)?),
        _ => None,
    };
    let search = request.order.filter(|_| at_tau.is_none());
    let levels = match search {
        Some(order) => BesselLegendre::new(&system, order, &request.lkf)?.hierarchy_with_margin(&exact.margin)?,
        None => Vec::new(),
    };
    let windows = match search.filter(|_| has_windows_beyond_first(&exact)) {
        Some(order) => Some(window_hierarchy(&system, order, &exact, &levels, &request.lkf)?),
        None => None,
    };
    let with_lkf = request.order.is_some();
    let varying = match &request.time_varying {
        Some(spec) => Some(time_varying(&system, request.order.unwrap_or(1), spec, &exact)?),
        None => None,
    };
    let (varying_max, varying_details) = varying.unzip();
    let falsification = match (&varying_max, &request.time_varying) {
        (Some(max), Some(spec)) if request.falsify => falsification_of(&request.system, spec, max, exact.max_tau())?,
        _ => None,
    };
    let searched = search.is_some();
    let balancing = (with_lkf && request.lkf.balance).then(|| {
        // D and E do not depend on the delay; the time scale is reported by kind.
        let b = Balancing::of(&system, 1.0, request.lkf.time_scale);
        BalancingReport { time_scale: request.lkf.time_scale, state_scaling: b.state_scaling, output_scaling: b.output_scaling }
    });
    let contradictions = contradictions(&exact, &levels, windows.as_deref(), at_tau.as_ref(), varying_max.as_ref());
    Ok(DelaySystemOutcome {
        contradictions,
        source: None,
        max_tau: SystemMaxTau {
            exact: exact.max_tau(),
            bessel_legendre: searched.then(|| levels.iter().map(|m| m.certified).collect()),
            time_varying: varying_max,
        },
        time_varying: varying_details,
        falsification,
        ratio_to_exact: searched.then(|| SystemRatios { bessel_legendre: levels.iter().map(MaxDelay::ratio_to_exact).collect() }),
        bessel_legendre: searched.then(|| levels.iter().map(OrderReport::from).collect()),
        bessel_legendre_windows: windows.map(|w| w.iter().map(|row| row.iter().map(WindowReport::from).collect()).collect()),
        balancing: match (with_lkf, balancing) {
            (false, _) => LmiData::NotApplicable,
            (true, None) => LmiData::AsGiven,
            (true, Some(b)) => LmiData::Balanced(b),
        },
        covers: with_lkf.then_some(if at_tau.is_some() { COVERS_AT_TAU } else { COVERS }),
        at_tau,
        exact,
        levels,
    })
}

/// The exact verdict at `tau` and the LMI of every order `0..=max_order` there.
fn verdicts_at(
    system: &LkfSystem,
    max_order: usize,
    tau: f64,
    exact: &DelayMarginReport,
    settings: &LkfSettings,
) -> Result<SystemAtTau, AppError> {
    let exact_stable = if exact.marginal_at_zero { None } else { exact.is_stable_at(tau) };
    let window = exact.stability_windows.iter().copied().find(|w| tau > w.start && w.end.is_none_or(|e| tau < e));
    let mut verdicts = Vec::with_capacity(max_order + 1);
    for order in 0..=max_order {
        let checked = crate::varying::check_constant_delay(system, order, tau, settings)?;
        let verdict = match &checked {
            crate::varying::ConstantDelayCheck::Constant(c) => PointVerdict {
                order,
                certified: c.certified,
                verdict: c.verdict.to_string(),
                worst_margin: c.worst_margin.is_finite().then_some(c.worst_margin),
                margin: c.margin,
                seconds: c.seconds,
                route: checked.route(),
            },
            crate::varying::ConstantDelayCheck::Range { constant, range } => PointVerdict {
                order,
                certified: range.certified,
                verdict: range.verdict.to_string(),
                worst_margin: None,
                margin: range.margin,
                seconds: constant.seconds + range.seconds,
                route: checked.route(),
            },
        };
        verdicts.push(verdict);
    }
    let mut at = SystemAtTau { tau, exact_stable, window, bessel_legendre: verdicts, note: None };
    let lines = contradictions(exact, &[], None, Some(&at), None);
    at.note = (!lines.is_empty()).then(|| lines.join("; "));
    Ok(at)
}

/// Every certificate of constant delays the outcome holds, against the exact stability windows
/// ([`crate::app::margin::contradictions`]'s rule): each order's `[0, h]`, each window's `[a, b]`,
/// each order certified at `tau`, and the constant delays `[τ1, τ2]` of each order's
/// time-varying range (a delay held constant is one of its profiles). Nothing is compared when
/// the exact analysis decides nothing at 0 (an eigenvalue of `A + A_d` on the axis).
fn contradictions(
    exact: &DelayMarginReport,
    levels: &[MaxDelay],
    windows: Option<&[Vec<WindowCertificate>]>,
    at_tau: Option<&SystemAtTau>,
    varying: Option<&TimeVaryingMaxTau>,
) -> Vec<String> {
    if exact.marginal_at_zero {
        return Vec::new();
    }
    let order_name = |order: usize| format!("bessel-legendre order {order}");
    let mut certified: Vec<(String, [f64; 2])> = Vec::new();
    certified.extend(levels.iter().filter_map(|m| m.certified.map(|h| (order_name(m.order), [0.0, h]))));
    for w in windows.into_iter().flatten().flatten() {
        certified.extend(w.certified.map(|(a, b)| (format!("{} in its window", order_name(w.order)), [a, b])));
    }
    if let Some(at) = at_tau {
        certified.extend(at.bessel_legendre.iter().filter(|v| v.certified).map(|v| (order_name(v.order), [at.tau, at.tau])));
    }
    if let Some(tv) = varying {
        for (order, tau2) in tv.by_order.iter().enumerate() {
            certified.extend(tau2.map(|t| (format!("the time-varying {}", order_name(order)), [tv.tau_min, t])));
        }
    }
    certified
        .into_iter()
        .filter_map(|(name, ab)| {
            crate::app::margin::certificate_outside_windows(&name, ab, &exact.stability_windows, exact.windows_horizon)
        })
        .collect()
}
