//! Solving with Clarabel, mapping its status, and certifying the result.

use crate::canon::CanonicalForm;
use crate::error::{LmiError, Result, Shape};
use crate::expr::{Expr, MatrixVar, Scalar, SymMatrixVar};
use crate::problem::Problem;
use crate::verify::{self, BoundReport, InfeasibilityCertificate, LmiReport, VerifySettings};
use nalgebra::DMatrix;
use std::ops::Range;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// Solves started in this process ([`Problem::solve_canonical`]): a long search's progress display
/// reads it, since one step of the search may be many solves.
static SOLVES_STARTED: AtomicUsize = AtomicUsize::new(0);

/// The number of SDP solves started in this process so far (every thread).
pub fn solves_started() -> usize {
    SOLVES_STARTED.load(Ordering::Relaxed)
}

/// Solver and verification settings. Defaults are Clarabel 0.11.1's (tolerances 1e-8,
/// 200 iterations, no time limit, chordal decomposition on), except `verbose = false`.
#[derive(Clone, Debug)]
pub struct SolverSettings {
    /// Maximum number of interior-point iterations.
    pub max_iter: u32,
    /// Seconds; `f64::INFINITY` for none.
    pub time_limit: f64,
    /// Whether Clarabel prints its iteration log.
    pub verbose: bool,
    /// Clarabel's absolute duality-gap tolerance.
    pub tol_gap_abs: f64,
    /// Clarabel's relative duality-gap tolerance.
    pub tol_gap_rel: f64,
    /// Clarabel's primal and dual feasibility tolerance.
    pub tol_feas: f64,
    /// Clarabel's absolute tolerance for declaring infeasibility.
    pub tol_infeas_abs: f64,
    /// Clarabel's relative tolerance for declaring infeasibility.
    pub tol_infeas_rel: f64,
    /// Clarabel's chordal decomposition of PSD cones (exploits the aggregate sparsity of
    /// the LMIs; on by default: a planning prototype found it decisive for large sparse LMIs,
    /// docs/derivations.md#solver-psd-cone-and-chordal-decomposition).
    pub chordal_decomposition: bool,
    /// Threads of Clarabel's KKT factorization (faer): 0 lets it choose (rayon's pool), 1 is
    /// sequential, which is faster for small KKT systems and inside parallel searches.
    pub max_threads: u32,
    /// Clarabel's iterative refinement of each KKT solve (on by default). Off, each iteration
    /// is cheaper (about a fifth on small dense LMIs) at the price of less accurate steps.
    /// Soundness never depends on it, since every point is verified independently: less
    /// accurate steps can only turn passes into failures.
    pub iterative_refinement: bool,
    /// Settings of the independent check of the returned point.
    pub verify: VerifySettings,
    /// Where to write every canonical form before it is solved (`None`: nowhere, unless a
    /// [`crate::sdpa::ExportScope`] is alive).
    pub export: Option<std::sync::Arc<crate::sdpa::SdpaExport>>,
}

impl Default for SolverSettings {
    fn default() -> Self {
        let d = clarabel::solver::DefaultSettings::<f64>::default();
        SolverSettings {
            max_iter: d.max_iter,
            time_limit: d.time_limit,
            verbose: false,
            tol_gap_abs: d.tol_gap_abs,
            tol_gap_rel: d.tol_gap_rel,
            tol_feas: d.tol_feas,
            tol_infeas_abs: d.tol_infeas_abs,
            tol_infeas_rel: d.tol_infeas_rel,
            chordal_decomposition: d.chordal_decomposition_enable,
            max_threads: d.max_threads,
            iterative_refinement: d.iterative_refinement_enable,
            verify: VerifySettings::default(),
            export: None,
        }
    }
}

impl SolverSettings {
    fn to_clarabel(&self) -> clarabel::solver::DefaultSettings<f64> {
        clarabel::solver::DefaultSettings {
            max_iter: self.max_iter,
            time_limit: self.time_limit,
            verbose: self.verbose,
            tol_gap_abs: self.tol_gap_abs,
            tol_gap_rel: self.tol_gap_rel,
            tol_feas: self.tol_feas,
            tol_infeas_abs: self.tol_infeas_abs,
            tol_infeas_rel: self.tol_infeas_rel,
            chordal_decomposition_enable: self.chordal_decomposition,
            max_threads: self.max_threads,
            iterative_refinement_enable: self.iterative_refinement,
            ..Default::default()
        }
    }
}

/// Clarabel's termination status, mapped one to one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// Converged to the full tolerances.
    Solved,
    /// Converged to Clarabel's reduced tolerances.
    AlmostSolved,
    /// A certificate of primal infeasibility was found.
    PrimalInfeasible,
    /// A primal infeasibility certificate to reduced tolerances.
    AlmostPrimalInfeasible,
    /// A certificate of dual infeasibility (unbounded objective) was found.
    DualInfeasible,
    /// A dual infeasibility certificate to reduced tolerances.
    AlmostDualInfeasible,
    /// Stopped at [`SolverSettings::max_iter`].
    MaxIterations,
    /// Stopped at [`SolverSettings::time_limit`].
    MaxTime,
    /// Stopped by a numerical failure (e.g. of the KKT factorization).
    NumericalError,
    /// Stopped because the iterates no longer improved.
    InsufficientProgress,
    /// Stopped by a user callback.
    CallbackTerminated,
    /// The solver did not run to any conclusion.
    Unsolved,
}

impl Status {
    /// Whether the solver returned a point: not a certificate of primal or dual infeasibility
    /// (exact or almost).
    pub fn has_point(self) -> bool {
        !matches!(self, Status::PrimalInfeasible | Status::AlmostPrimalInfeasible | Status::DualInfeasible | Status::AlmostDualInfeasible)
    }
}

impl From<clarabel::solver::SolverStatus> for Status {
    fn from(s: clarabel::solver::SolverStatus) -> Self {
        use clarabel::solver::SolverStatus as C;
        match s {
            C::Solved => Status::Solved,
            C::AlmostSolved => Status::AlmostSolved,
            C::PrimalInfeasible => Status::PrimalInfeasible,
            C::AlmostPrimalInfeasible => Status::AlmostPrimalInfeasible,
            C::DualInfeasible => Status::DualInfeasible,
            C::AlmostDualInfeasible => Status::AlmostDualInfeasible,
            C::MaxIterations => Status::MaxIterations,
            C::MaxTime => Status::MaxTime,
            C::NumericalError => Status::NumericalError,
            C::InsufficientProgress => Status::InsufficientProgress,
            C::CallbackTerminated => Status::CallbackTerminated,
            C::Unsolved => Status::Unsolved,
        }
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        std::fmt::Debug::fmt(self, f)
    }
}

/// What the run established. The status says how far to trust optimality; the verdict is
/// about validity, decided by the independent check.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// The returned point passed every check: a certificate (see [`Solution::status`]).
    Certified,
    /// The solver called the point solved (`Solved`/`AlmostSolved`) but it failed the check.
    Rejected,
    /// The solver reports primal infeasibility; see [`Solution::infeasibility`] for the
    /// independently checked dual certificate.
    Infeasible,
    /// The solver reports dual infeasibility: the objective is unbounded below.
    Unbounded,
    /// The solver stopped early (iterations, time, numerical trouble, no progress) and its
    /// last point failed the check.
    Stopped,
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        std::fmt::Debug::fmt(self, f)
    }
}

/// Where the time went, in seconds.
#[derive(Clone, Copy, Debug, Default)]
pub struct Timings {
    /// Building the standard form ([`Problem::canonicalize`]).
    pub canonicalize: f64,
    /// Clarabel's setup (presolve, chordal decomposition, equilibration, KKT setup).
    pub setup: f64,
    /// Clarabel's iterations.
    pub solve: f64,
    /// The independent check of the point, or of the infeasibility certificate.
    pub verify: f64,
}

/// The result of [`Problem::solve`].
#[derive(Clone, Debug)]
pub struct Solution {
    /// Clarabel's termination status.
    pub status: Status,
    /// What the independent check established; only [`Verdict::Certified`] is a certificate.
    pub verdict: Verdict,
    /// Per-LMI checks (empty for infeasible/unbounded outcomes, which have no point).
    pub lmis: Vec<LmiReport>,
    /// Per-bound checks.
    pub bounds: Vec<BoundReport>,
    /// For `PrimalInfeasible`/`AlmostPrimalInfeasible`.
    pub infeasibility: Option<InfeasibilityCertificate>,
    /// The user's objective at the point (0 for feasibility problems; `None` without a point).
    pub objective: Option<f64>,
    /// The solver's common margin `t` (margin objective only).
    pub margin: Option<f64>,
    /// Clarabel's iteration count.
    pub iterations: u32,
    /// Time per phase.
    pub timings: Timings,
    /// Clarabel's primal residual at exit.
    pub primal_residual: f64,
    /// Clarabel's dual residual at exit.
    pub dual_residual: f64,
    x: Vec<f64>,
    z: Vec<f64>,
    lmi_rows: Vec<Range<usize>>,
    bound_rows: Vec<usize>,
}

impl Solution {
    /// True exactly when the verdict is [`Verdict::Certified`].
    pub fn certified(&self) -> bool {
        self.verdict == Verdict::Certified
    }
    /// The user's unknowns at the returned point (for infeasible/unbounded outcomes,
    /// Clarabel's certificate vector instead).
    pub fn point(&self) -> &[f64] {
        &self.x
    }
    /// The value of a scalar variable at the returned point.
    pub fn scalar(&self, s: Scalar) -> f64 {
        self.x[s.index()]
    }
    /// The value of a symmetric matrix variable at the returned point (symmetric by construction).
    pub fn symmetric(&self, p: &SymMatrixVar) -> DMatrix<f64> {
        DMatrix::from_fn(p.size(), p.size(), |i, j| self.x[p.index(i, j)])
    }
    /// The value of a general matrix variable at the returned point.
    pub fn matrix(&self, m: &MatrixVar) -> DMatrix<f64> {
        let (r, c) = m.shape();
        DMatrix::from_fn(r, c, |i, j| self.x[m.index(i, j)])
    }
    /// Any expression at the returned point.
    pub fn value(&self, e: &Expr) -> DMatrix<f64> {
        e.evaluate(&self.x).to_dense()
    }
    /// Clarabel's dual matrix `Zᵢ` of LMI `i` (multiplier of `σF − εI ⪰ 0`); `None` for a point
    /// checked by [`Problem::check_point`] (no solve of this problem) or an unknown `i`.
    pub fn lmi_dual(&self, i: usize) -> Option<DMatrix<f64>> {
        self.lmi_rows.get(i).map(|r| crate::svec::smat(&self.z[r.clone()]))
    }
    /// Clarabel's multiplier `z` of scalar bound `j` (`≥ 0` for `≤`/`≥` bounds at an interior
    /// point; free for equalities); `None` as for [`Solution::lmi_dual`].
    pub fn bound_dual(&self, j: usize) -> Option<f64> {
        self.bound_rows.get(j).map(|&r| self.z[r])
    }
    /// Smallest achieved margin over the LMIs (∞ without LMIs).
    pub fn worst_margin(&self) -> f64 {
        self.lmis.iter().map(|l| l.achieved_margin).fold(f64::INFINITY, f64::min)
    }
    /// A short human-readable account.
    pub fn summary(&self) -> String {
        let mut out = format!(
            "verdict {} (Clarabel {}, {} iterations, {:.3} s setup + {:.3} s solve, {:.3} s verify)\n",
            self.verdict, self.status, self.iterations, self.timings.setup, self.timings.solve, self.timings.verify
        );
        for l in &self.lmis {
            out.push_str(&format!(
                "  LMI {:<20} {:?} side {:>5}: requested margin {:.3e}, achieved {:.6e} ({:?}) {}\n",
                l.name,
                l.definiteness,
                l.size,
                l.requested_margin,
                l.achieved_margin,
                l.method,
                if l.passed { "ok" } else { "FAILED" }
            ));
        }
        for b in &self.bounds {
            out.push_str(&format!(
                "  bound {:<18} {:?} {}: value {:.6e}, violation {:.1e} {}\n",
                b.name,
                b.relation,
                b.rhs,
                b.value,
                b.violation,
                if b.passed { "ok" } else { "FAILED" }
            ));
        }
        if let Some(c) = &self.infeasibility {
            out.push_str(&format!(
                "  infeasibility certificate: g0 = {:.3e}, residual {:.1e}, excludes ||x|| < {:.3e}: {}\n",
                c.dual_value,
                c.residual_norm,
                c.radius,
                if c.verified { "verified" } else { "NOT verified" }
            ));
        }
        out
    }
}

impl Problem {
    /// The independent check at `x` and the verdict it gives a point the solver returned with
    /// `status`.
    fn verdict_at(&self, x: &[f64], status: Status, settings: &VerifySettings) -> (Verdict, Vec<LmiReport>, Vec<BoundReport>) {
        let (lmis, bounds) = verify::verify_point(self, x, settings);
        let ok = lmis.iter().all(|r| r.passed) && bounds.iter().all(|r| r.passed);
        let verdict = match (ok, status) {
            (true, _) => Verdict::Certified,
            (false, Status::Solved | Status::AlmostSolved) => Verdict::Rejected,
            (false, _) => Verdict::Stopped,
        };
        (verdict, lmis, bounds)
    }

    /// A point of this problem's unknowns obtained elsewhere — typically the solution of an
    /// equivalent, better scaled problem mapped back — checked independently against this
    /// problem's own expressions, exactly as [`Problem::solve`] checks Clarabel's point.
    /// `origin` is the solve that produced it: its status, iterations, residuals and timings
    /// are kept (the verify time is this check's); the verdict, LMI and bound reports are this
    /// problem's. There are no duals or slacks of this problem ([`Solution::lmi_dual`] is
    /// `None`). `x` must have [`Problem::num_unknowns`] entries.
    pub fn check_point(&self, x: Vec<f64>, origin: &Solution, settings: &VerifySettings) -> Result<Solution> {
        if x.len() != self.num_unknowns() {
            let found = Shape(x.len(), 1);
            return Err(LmiError::ShapeMismatch { op: "check_point", left: found, right: Shape(self.num_unknowns(), 1) });
        }
        let t0 = Instant::now();
        let (verdict, lmis, bounds) = self.verdict_at(&x, origin.status, settings);
        let timings = Timings { verify: t0.elapsed().as_secs_f64(), ..origin.timings };
        Ok(Solution {
            status: origin.status,
            verdict,
            lmis,
            bounds,
            infeasibility: None,
            objective: None,
            margin: None,
            bound_rows: Vec::new(),
            iterations: origin.iterations,
            timings,
            primal_residual: origin.primal_residual,
            dual_residual: origin.dual_residual,
            x,
            z: Vec::new(),
            lmi_rows: Vec::new(),
        })
    }

    /// Canonicalizes, solves with Clarabel, and checks the result independently.
    pub fn solve(&self, settings: &SolverSettings) -> Result<Solution> {
        let t0 = Instant::now();
        let canon = self.canonicalize()?;
        let canonicalize = t0.elapsed().as_secs_f64();
        if let Some(sink) = crate::sdpa::export::sink_for(settings.export.as_ref()) {
            sink.write(&canon)?;
        }
        self.solve_canonical(&canon, settings, canonicalize)
    }

    /// Solves an already canonicalized form of this problem (see [`Problem::canonicalize`]).
    pub fn solve_canonical(&self, canon: &CanonicalForm, settings: &SolverSettings, canonicalize_time: f64) -> Result<Solution> {
        SOLVES_STARTED.fetch_add(1, Ordering::Relaxed);
        use clarabel::solver::IPSolver;
        let (p, q, a, b, cones) = canon.to_clarabel();
        let t1 = Instant::now();
        let mut solver = clarabel::solver::DefaultSolver::new(&p, &q, &a, &b, &cones, settings.to_clarabel())
            .map_err(|e| LmiError::Solver(e.to_string()))?;
        let setup = t1.elapsed().as_secs_f64();
        let t2 = Instant::now();
        solver.solve();
        let solve = t2.elapsed().as_secs_f64();
        let sol = &solver.solution;
        let status = Status::from(sol.status);

        let t3 = Instant::now();
        let user_x = canon.user_point(&sol.x).to_vec();
        let has_point = status.has_point();
        let (mut lmis, mut bounds, mut infeasibility) = (Vec::new(), Vec::new(), None);
        let verdict = if has_point {
            let (v, l, bd) = self.verdict_at(&user_x, status, &settings.verify);
            lmis = l;
            bounds = bd;
            v
        } else if matches!(status, Status::PrimalInfeasible | Status::AlmostPrimalInfeasible) {
            infeasibility = Some(verify::check_infeasibility(self, canon, &sol.z, &settings.verify));
            Verdict::Infeasible
        } else {
            Verdict::Unbounded
        };
        let verify_time = t3.elapsed().as_secs_f64();
        Ok(Solution {
            status,
            verdict,
            lmis,
            bounds,
            infeasibility,
            objective: has_point.then(|| canon.objective_value(&sol.x)),
            margin: if has_point { canon.margin_value(&sol.x) } else { None },
            iterations: sol.iterations,
            timings: Timings { canonicalize: canonicalize_time, setup, solve, verify: verify_time },
            primal_residual: sol.r_prim,
            dual_residual: sol.r_dual,
            x: user_x,
            z: sol.z.clone(),
            lmi_rows: canon.lmi_rows.clone(),
            bound_rows: canon.bound_rows.clone(),
        })
    }
}
