//! Switching with an average dwell time: one Bessel–Legendre functional `V_i` per graph
//! (docs/time-varying.md, "Dwell time").
//!
//! For a constant delay `h` and a decay rate `α > 0`, each mode's functional is a certificate of
//! the α-shifted loop `(A_i + αI, e^{αh} B_d,i, C)` ([`crate::lkf::decay`]), so along
//! mode `i` the shifted functional `W(t) = V_i(x_α, t)`, `x_α = e^{αt} x`, does not increase.
//! The functionals are tied by `P_i ⪯ μ P_j`, `S_i ⪯ μ S_j`, `R_i ⪯ μ R_j` for all `i ≠ j`: every
//! term of `V` is a quadratic form of the same state history (the common delayed output of
//! [`crate::varying::tracking_all_outputs`]), so `V_i ≤ μ V_j` and `W` grows at most by `μ` at a
//! switch. With `N(t)` switches in `[0, t]` and `N(t) ≤ N_0 + t/τ_a` (average dwell time `τ_a`),
//! `|x(t)|² ≤ c μ^{N_0} e^{−(2α − ln μ/τ_a) t}`: exponential stability for every switching signal
//! with `τ_a > ln μ / (2α)`. `μ = 1` is a common functional (arbitrary switching, `τ_a = 0`).
//!
//! The search: `α` on a grid below the smallest exact decay rate of the members at `h` (no mode
//! can be certified faster than it decays), for each `α` the smallest `μ` by bisection on
//! `ln μ`, and the smallest `ln μ / (2α)` over the grid. Every reported point passed the `lmi`
//! crate's independent check.

use std::time::Instant;

use lmi::Problem;
use serde::Serialize;

use crate::lkf::shifted;
use crate::lkf::{add_bessel_legendre, LkfError, LkfSettings, LkfSystem};

/// How the dwell-time search runs.
#[derive(Clone, Debug)]
pub struct DwellSettings {
    /// Decay rates tried: `α_k = α_max · k / (alphas + 1)`, `k = 1..=alphas`.
    pub alphas: usize,
    /// Largest `μ` tried.
    pub mu_max: f64,
    /// Bisection steps on `ln μ`.
    pub bisections: usize,
    /// The Bessel–Legendre settings: the margin `ε` and the solver.
    pub lkf: LkfSettings,
}

impl Default for DwellSettings {
    fn default() -> Self {
        DwellSettings { alphas: 6, mu_max: 1e4, bisections: 10, lkf: LkfSettings::default() }
    }
}

/// One decay rate's result.
#[derive(Clone, Debug, Serialize)]
pub struct DwellPoint {
    /// The decay rate α \[1/s\].
    pub alpha: f64,
    /// The smallest `μ` certified (`None`: not even `mu_max`).
    pub mu: Option<f64>,
    /// `ln μ / (2α)` \[s\].
    pub dwell_time: Option<f64>,
    /// LMI solves spent at this α.
    pub solves: usize,
}

/// The smallest certified average dwell time at a delay.
#[derive(Clone, Debug, Serialize)]
pub struct DwellTime {
    /// The constant delay `h`, in s.
    pub tau: f64,
    /// The Bessel–Legendre order `N` of every mode's functional.
    pub order: usize,
    /// The grid's top: the smallest exact decay rate of the members at `tau`.
    pub alpha_max: f64,
    /// The point with the smallest dwell time (`None`: nothing certified).
    pub best: Option<DwellPoint>,
    /// Every decay rate of the grid, in increasing order of `α`.
    pub points: Vec<DwellPoint>,
    /// The LMI margin `ε` used.
    pub margin: f64,
    /// Wall-clock time of the whole search, in s.
    pub seconds: f64,
}

/// The LMIs for decay rate `alpha` and jump factor `mu` at delay `h`, one functional per system.
pub fn dwell_problem(systems: &[LkfSystem], order: usize, h: f64, alpha: f64, mu: f64, margin: f64) -> Result<Problem, LkfError> {
    let mut pb = Problem::new();
    let mut vars = Vec::with_capacity(systems.len());
    for (i, system) in systems.iter().enumerate() {
        vars.push(add_bessel_legendre(&mut pb, &shifted(system, alpha, h)?, order, h, margin, &format!("[{i}]"))?);
    }
    for (i, vi) in vars.iter().enumerate() {
        for (j, vj) in vars.iter().enumerate().filter(|(j, _)| *j != i) {
            for (name, a, b) in [("P", &vi.p, &vj.p), ("S", &vi.s, &vj.s), ("R", &vi.r, &vj.r)] {
                pb.positive_definite(&format!("mu {name}[{j}] - {name}[{i}]"), b.expr().scale(mu).sub(&a.expr())?, margin)?;
            }
        }
    }
    Ok(pb)
}

fn certifies(systems: &[LkfSystem], order: usize, h: f64, alpha: f64, mu: f64, settings: &LkfSettings) -> Result<bool, LkfError> {
    Ok(dwell_problem(systems, order, h, alpha, mu, settings.margin)?.solve(&settings.solver)?.certified())
}

/// The smallest `μ` for one `α` (module docs), `μ = 1` first.
fn smallest_mu(systems: &[LkfSystem], order: usize, h: f64, alpha: f64, settings: &DwellSettings) -> Result<DwellPoint, LkfError> {
    let mut solves = 0;
    let mut test = |mu: f64| {
        solves += 1;
        certifies(systems, order, h, alpha, mu, &settings.lkf)
    };
    let mu = if test(1.0)? {
        Some(1.0)
    } else if !test(settings.mu_max)? {
        None
    } else {
        // ln μ: passes at ln mu_max, fails at 0; `bisections` halvings of that bracket.
        let width = settings.mu_max.ln() / 2f64.powi(settings.bisections as i32);
        let ln_mu =
            crate::search::bisect_between(settings.mu_max.ln(), 0.0, |p, f| p - f <= width * (1.0 + 1e-12), |v| test(v.exp()))?.pass;
        Some(ln_mu.exp())
    };
    Ok(DwellPoint { alpha, mu, dwell_time: mu.map(|m| m.ln() / (2.0 * alpha)), solves })
}

/// The smallest certified average dwell time at delay `h` for switching among `systems`
/// (module docs); `alpha_max` is the smallest exact decay rate of the members at `h`.
pub fn min_dwell_time(
    systems: &[LkfSystem],
    order: usize,
    h: f64,
    alpha_max: f64,
    settings: &DwellSettings,
) -> Result<DwellTime, LkfError> {
    let started = Instant::now();
    if !(alpha_max.is_finite() && alpha_max > 0.0) {
        return Err(LkfError::InvalidMargin(alpha_max));
    }
    let mut points = Vec::with_capacity(settings.alphas);
    for k in 1..=settings.alphas.max(1) {
        let alpha = alpha_max * k as f64 / (settings.alphas.max(1) + 1) as f64;
        points.push(smallest_mu(systems, order, h, alpha, settings)?);
    }
    let best = points
        .iter()
        .filter(|p| p.dwell_time.is_some())
        .min_by(|a, b| a.dwell_time.unwrap_or(f64::INFINITY).total_cmp(&b.dwell_time.unwrap_or(f64::INFINITY)))
        .cloned();
    Ok(DwellTime { tau: h, order, alpha_max, best, points, margin: settings.lkf.margin, seconds: started.elapsed().as_secs_f64() })
}
