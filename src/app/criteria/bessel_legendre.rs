//! The Bessel–Legendre Lyapunov–Krasovskii functional of order N on the nominal tracking loop
//! (W̃ = 0: target acceleration known or perfectly estimated), `crate::lkf`.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use crate::app::criterion::{Criterion, Designed};
use crate::app::design::{DesignRequest, Found, SearchReport};
use crate::app::AppError;
use crate::lkf::{self, LkfSettings};
use crate::paper::theorem2::{self, MaxDelayOptions};
use crate::report::CheckReport;
use crate::search::{self, Progress, ScreenSettings};
use crate::sim::{Estimator, Law};
use crate::{Gains, Graph};

/// Highest order offered (the LMI grows as (N + 2) n).
pub const MAX_ORDER: usize = 3;

/// What a certificate of this criterion proves.
pub const COVERS: &str = "the nominal tracking loop (W~ = 0): asymptotic stability for every delay up to tau";
/// What the certificate covers with the gains' integral action (`ki`).
pub const COVERS_INTEGRAL: &str =
    "the nominal tracking loop with integral action (W~ = 0, states E_p, E_v, Z): asymptotic stability for every delay up to tau";

/// The order-N Bessel–Legendre LKF on the nominal loop (`bessel-legendre[:N]`): a delay τ > 0,
/// with or without integral action.
#[derive(Debug, Clone, Copy)]
pub struct BesselLegendreCriterion {
    /// The order N, 0..=[`MAX_ORDER`].
    pub order: usize,
}

/// Parses `bessel-legendre` (order [`crate::app::criterion::DEFAULT_CRITERION_ORDER`]) and
/// `bessel-legendre:N`; `None` when `name` is not this criterion's, an error for a bad order.
pub fn parse(name: &str) -> Option<Result<Box<dyn Criterion>, String>> {
    let rest = name.strip_prefix("bessel-legendre")?;
    let order = match rest.strip_prefix(':') {
        None if rest.is_empty() => Ok(crate::app::criterion::DEFAULT_CRITERION_ORDER),
        None => return None,
        Some(n) => n
            .parse::<usize>()
            .ok()
            .filter(|&n| n <= MAX_ORDER)
            .ok_or_else(|| format!("`{name}`: the Bessel-Legendre order must be 0, 1, 2 or 3")),
    };
    Some(order.map(|order| Box::new(BesselLegendreCriterion { order }) as Box<dyn Criterion>))
}

const OBJECTIVE: &str = "largest delay certified by the Bessel-Legendre LKF (nominal loop, verified)";

impl Criterion for BesselLegendreCriterion {
    fn name(&self) -> String {
        format!("bessel-legendre:{}", self.order)
    }
    fn label(&self) -> String {
        format!("the order-{} Bessel-Legendre LKF", self.order)
    }
    fn validate_tau(&self, tau: f64) -> Result<(), String> {
        if tau > 0.0 {
            Ok(())
        } else {
            Err(format!("{tau}: a Bessel-Legendre functional certifies a delay tau > 0; use theorem1 at tau = 0"))
        }
    }
    fn check(&self, graph: &Graph, gains: &Gains, tau: f64) -> Result<CheckReport, AppError> {
        let covers = if gains.integral().is_some() { COVERS_INTEGRAL } else { COVERS };
        let system = crate::app::margin::nominal_system(graph, gains)?;
        Ok(crate::varying::check_constant_delay(&system, self.order, tau, &LkfSettings::default())?.report(covers))
    }
    fn objective_name(&self) -> &'static str {
        OBJECTIVE
    }
    fn objective(&self, graph: &Graph, kp: f64, kv: f64, _: &DesignRequest) -> Result<Option<f64>, AppError> {
        Ok(lkf::BesselLegendre::tracking(graph, kp, kv, self.order, &LkfSettings::default())?.max_delay()?.certified)
    }
    fn supports_screened(&self) -> bool {
        true
    }
    fn screened_search(&self, graph: &Graph, request: &DesignRequest, progress: &(dyn Fn(Progress) + Sync)) -> Result<Found, AppError> {
        let started = Instant::now();
        let settings = LkfSettings::default();
        let screen = ScreenSettings::default();
        let solves = AtomicUsize::new(0);
        let functional = |kp: f64, kv: f64| lkf::BesselLegendre::tracking(graph, kp, kv, self.order, &settings);
        let bound = |kp: f64, kv: f64| functional(kp, kv)?.upper_bracket().map(|u| u.ok().map(|u| u.value()));
        let objective = |kp: f64, kv: f64, floor: f64| -> Result<Option<f64>, lkf::LkfError> {
            let functional = functional(kp, kv)?;
            let Ok(upper) = functional.upper_bracket()? else { return Ok(None) };
            let m = functional.max_delay_above(upper, floor)?;
            solves.fetch_add(m.tested.len(), Ordering::Relaxed);
            Ok(m.certified.filter(|&c| c >= floor))
        };
        let r = search::screened_search(bound, objective, &request.search, &screen, progress)??;
        let seconds = started.elapsed().as_secs_f64();
        let report = SearchReport::screened(&r, &request.search, &screen, OBJECTIVE, seconds, solves.load(Ordering::Relaxed));
        Ok(Found { best: r.best, at_box_boundary: r.at_box_boundary, evaluations: report.evaluations, report })
    }
    fn complete(&self, graph: &Graph, kp: f64, kv: f64, request: &DesignRequest) -> Result<Designed, AppError> {
        let order = self.order;
        let settings = LkfSettings::default();
        // Under a performance objective's constraint the gains were certified at the floor: the
        // bisection starts above it (the same check), so tau* agrees with the search.
        let floor = request.certified_floor();
        let functional = lkf::BesselLegendre::tracking(graph, kp, kv, order, &settings)?;
        let mut above = None;
        if floor > 0.0 {
            if let Ok(upper) = functional.upper_bracket()? {
                above = Some(functional.max_delay_above(upper, floor)?);
            }
        }
        let m = match above.filter(|m| m.certified.is_some()) {
            Some(m) => m,
            None => functional.max_delay()?,
        };
        let Some(tau_star) = m.certified else {
            return Err(AppError::Inconsistent(format!(
                "the Bessel-Legendre LKF certified a delay at Kp = {kp}, Kv = {kv} during the search but not on re-evaluation"
            )));
        };
        // So that the file also runs the adaptive law (29)/(37) in `simulate` and `check
        // --criterion theorem2`, add Theorem 2's r = 1/τ2* and ρ1 from C3 when Theorem 2
        // certifies these gains at all.
        let t2 = theorem2::max_delay(graph, kp, kv, request.phi_sq_max, &MaxDelayOptions::default())?;
        let (law, t2_note) = match (t2.tau, t2.rho1_needed) {
            (Some(t), Some(need)) => (
                Some(super::theorem2::update_law(t, need, request)),
                format!(
                    "Theorem 2 certifies the adaptive loop for tau <= {t:.9} with r = 1/tau2*, rho1 = {} x its C3 bound",
                    request.rho1_safety
                ),
            ),
            _ => {
                (None, "Theorem 2 certifies no delay for these gains, so the file has no r, rho1 (the adaptive law is uncertified)".into())
            }
        };
        let gains = Gains {
            r: law.map(|l| l.0),
            rho1: law.map(|l| l.1),
            rho2: law.map(|l| l.2),
            phi_sq_max: Some(request.phi_sq_max),
            note: Some(format!(
                "uuvlmi design --criterion bessel-legendre:{order}: the order-{order} Bessel-Legendre LKF certifies the nominal loop \
                 (W~ = 0: target acceleration known or perfectly estimated) for every tau <= {tau_star:.9}; {t2_note}"
            )),
            ..Gains::pd(kp, kv)
        };
        let certificate = self.check(graph, &gains, request.tau.min(tau_star))?;
        let certified = request.tau <= tau_star && certificate.certified;
        Ok(Designed { gains, value: tau_star, certificate, certified })
    }
    fn default_methods(&self) -> Vec<crate::app::margin::Method> {
        use crate::app::margin::Method;
        vec![Method::Exact, Method::Theorem2, Method::BesselLegendre]
    }
    fn bessel_legendre_order(&self) -> Option<usize> {
        Some(self.order)
    }
    /// The functional is built on the loop augmented with the integrator.
    fn certifies_integral_action(&self) -> bool {
        true
    }
    fn bound_method(&self) -> Option<crate::app::margin::Method> {
        Some(crate::app::margin::Method::BesselLegendre)
    }
    fn set_order(&self) -> Option<usize> {
        Some(self.order)
    }
    /// One LKF check at `tau` (what `check --criterion bessel-legendre:N` solves), not the
    /// bisection for the largest delay.
    fn certifies_at(&self, graph: &Graph, kp: f64, kv: f64, tau: f64, _: &DesignRequest) -> Result<bool, AppError> {
        let system = lkf::LkfSystem::tracking(graph, kp, kv)?;
        Ok(crate::varying::check_constant_delay(&system, self.order, tau, &LkfSettings::default())?.certified())
    }
    fn simulated_loop(&self) -> (Law, Estimator) {
        // The certificate covers the nominal loop: law (29) with the target acceleration known.
        (Law::Theorem2, Estimator::Known)
    }
    fn conclusion(&self, designed: Option<&Designed>, tau: f64, evaluations: usize) -> String {
        match designed {
            Some(d) if d.certified => format!(
                "certified: {} holds at tau = {} (and every tau <= {:.9}) for the NOMINAL loop (W~ = 0: target \
                 acceleration known or perfectly estimated); re-checked from the file's gains. Theorem 2's number \
                 (max_tau.theorem2) is the certificate of the adaptive loop (uniform ultimate boundedness)",
                self.label(),
                crate::report::number(tau),
                d.value
            ),
            None => format!(
                "NOT CERTIFIED: {} certifies no tau > 0 for any gains evaluated in the box ({evaluations} evaluations)",
                self.label()
            ),
            _ => crate::app::criterion::conclusion(&self.label(), designed, tau, evaluations),
        }
    }
}
