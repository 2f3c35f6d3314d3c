//! One solve at a fixed delay and its independent check on the user's data, balanced first
//! (`crate::lkf::balance`) unless switched off.

use super::*;

/// How a constant delay was certified: the constant-delay functional at `h`, or, at a delay too
/// small for its LMI, the time-varying functional on the range `[0, h]` of any rate, which
/// contains the constant delay (`varying::check_constant_delay`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum DelayRoute {
    /// The constant-delay Bessel–Legendre functional at `h`.
    Constant,
    /// The time-varying functional on the delay range `[0, h]`, any rate.
    Range,
}

/// The outcome of one solve at a fixed `h`.
#[derive(Clone, Debug)]
pub struct LkfCheck {
    /// The Bessel–Legendre order `N`.
    pub order: usize,
    /// The delay the LMI was posed at (the system's time unit).
    pub h: f64,
    /// The margin `ε` of the LMI on the user's data.
    pub margin: f64,
    /// True exactly when the independent check on the user's data passed ([`Verdict::Certified`]).
    pub certified: bool,
    /// The `lmi` crate's verdict on the user's data.
    pub verdict: Verdict,
    /// Smallest proved margin over the four LMIs on the user's data (NaN without a point).
    pub worst_margin: f64,
    /// Wall-clock time of the solve(s) and checks, in s.
    pub seconds: f64,
    /// The check on the user's data: `P`, `S`, `R` (through `vars`) are the user's certificate,
    /// also when the LMI was solved on balanced data.
    pub solution: Solution,
    /// The unknowns `P`, `S`, `R`, to read from `solution`.
    pub vars: BesselLegendreVars,
    /// How the balanced LMI was solved (`None` with [`LkfSettings::balance`] off).
    pub balanced: Option<BalancedSolve>,
}

/// The balanced solve behind an [`LkfCheck`] (`crate::lkf::balance`).
#[derive(Clone, Debug)]
pub struct BalancedSolve {
    /// The time and state scaling applied before the solve.
    pub balancing: Balancing,
    /// The delay of the balanced LMI, `h/s`.
    pub h: f64,
    /// The `lmi` crate's verdict on the balanced LMI (informative: the user's data decide).
    pub verdict: Verdict,
    /// The margin of the balanced LMI whose point was mapped (`ε`, or smaller after a stall).
    pub margin: f64,
    /// Solves of the balanced LMI (1 + retries after stalls, `BALANCED_RETRY_MARGINS`).
    pub solves: usize,
    /// The factor applied to the mapped certificate so that it has the margin `ε` on the user's
    /// data: `κ` ([`Balancing::margin_rescale`]) times `ε / margin`.
    pub margin_rescale: f64,
}

/// Margins (relative to `ε`) of the retries of a balanced solve that did not certify: close to
/// the largest certifiable delay (where the certificate's norm grows without bound) Clarabel
/// stops at isolated delays with `InsufficientProgress` or `AlmostPrimalInfeasible`; a different
/// margin of the same homogeneous LMI moves its iterates away from that (measured in
/// docs/lkf.md). One retry: a failing bisection step costs two solves.
pub(super) const BALANCED_RETRY_MARGINS: [f64; 1] = [0.1];

/// Solves the order-`N` LMI at `h` and reports whether it is certified: on the balanced system
/// with the certificate mapped back and re-verified on the user's data (`crate::lkf::balance`),
/// or directly with [`LkfSettings::balance`] off.
pub(crate) fn check_bessel_legendre(system: &LkfSystem, order: usize, h: f64, settings: &LkfSettings) -> Result<LkfCheck, LkfError> {
    settings.validate()?;
    if !settings.balance {
        return check_unbalanced(system, order, h, settings);
    }
    let t0 = Instant::now();
    let balancing = Balancing::of(system, h, settings.time_scale);
    let balanced_system = balancing.balanced(system);
    let mut inner = check_unbalanced(&balanced_system, order, balancing.balanced_delay(h), settings)?;
    let mut solves = 1;
    // A solve that did not certify is retried with a smaller margin of the balanced LMI (an
    // infeasibility certificate only excludes points of bounded norm, and near the largest delay
    // the certificate's norm is unbounded): homogeneity makes it the same LMI, and the rescaling
    // below restores ε on the user's data.
    for factor in BALANCED_RETRY_MARGINS {
        if inner.certified {
            break;
        }
        let retry = LkfSettings { margin: settings.margin * factor, ..settings.clone() };
        inner = check_unbalanced(&balanced_system, order, balancing.balanced_delay(h), &retry)?;
        solves += 1;
    }
    let (pb, vars) = bessel_legendre_problem(system, order, h, settings.margin)?;
    // Without a point (an infeasibility certificate of the equivalent balanced LMI) nothing is
    // mapped: the solution stays the balanced one, with no LMI reports.
    let solution = if inner.solution.lmis.is_empty() {
        inner.solution
    } else {
        let value = |v: &SymMatrixVar| inner.solution.symmetric(v) * (settings.margin / inner.margin);
        let (p, s, r) = balancing.certificate_to_user(order, &value(&inner.vars.p), &value(&inner.vars.s), &value(&inner.vars.r));
        let x = point_of(pb.num_unknowns(), &[(&vars.p, &p), (&vars.s, &s), (&vars.r, &r)]);
        pb.check_point(x, &inner.solution, &settings.solver.verify)?
    };
    let margin_rescale = balancing.margin_rescale(order) * settings.margin / inner.margin;
    let balanced = BalancedSolve { h: inner.h, verdict: inner.verdict, margin: inner.margin, solves, margin_rescale, balancing };
    Ok(LkfCheck { seconds: t0.elapsed().as_secs_f64(), balanced: Some(balanced), ..lkf_check(order, h, settings.margin, solution, vars) })
}

/// The unknowns' vector with each symmetric variable set to its matrix.
pub(super) fn point_of(len: usize, values: &[(&SymMatrixVar, &DMatrix<f64>)]) -> Vec<f64> {
    let mut x = vec![0.0; len];
    for (var, m) in values {
        for j in 0..var.size() {
            for i in 0..=j {
                x[var.index(i, j)] = 0.5 * (m[(i, j)] + m[(j, i)]);
            }
        }
    }
    x
}

pub(super) fn lkf_check(order: usize, h: f64, margin: f64, solution: Solution, vars: BesselLegendreVars) -> LkfCheck {
    let worst_margin = if solution.lmis.is_empty() { f64::NAN } else { solution.worst_margin() };
    LkfCheck {
        order,
        h,
        margin,
        certified: solution.certified(),
        verdict: solution.verdict,
        worst_margin,
        seconds: 0.0,
        solution,
        vars,
        balanced: None,
    }
}

/// The order-`N` LMI of `system` at `h`, solved and verified as given.
pub(super) fn check_unbalanced(system: &LkfSystem, order: usize, h: f64, settings: &LkfSettings) -> Result<LkfCheck, LkfError> {
    let t0 = Instant::now();
    let (pb, vars) = bessel_legendre_problem(system, order, h, settings.margin)?;
    let solution = pb.solve(&settings.solver)?;
    Ok(LkfCheck { seconds: t0.elapsed().as_secs_f64(), ..lkf_check(order, h, settings.margin, solution, vars) })
}
