//! Solve one SDP given in the SDPA sparse format and report what is proved about it
//! (`uuvlmi sdp`): SDPA's convention, minimize `cᵀx` subject to `Σ xᵢ Fᵢ − F₀ ⪰ 0` (diagonal
//! blocks as nonnegative vectors), its dual `max tr(F₀ Y)` s.t. `tr(Fᵢ Y) = cᵢ`, `Y ⪰ 0`.
//!
//! `status` claims only what is proved (docs/sdplib.md, "What each status proves"):
//! `optimal` when the primal point, the dual point and the gap passed the independent check of
//! [`lmi::sdpa::solve`] *and* an upper bound proved without tolerances lies within the gap
//! tolerance of the checked dual objective; `primal_infeasible` / `dual_infeasible` only with a
//! certificate proved without tolerances (it excludes every point); `enclosed` when both sides
//! of `proved_enclosure` are proved; `no_x_within_radius` / `no_y_within_radius` for a checked
//! certificate that excludes only the points within its radius; `epsilon_feasible` when a pair
//! passes the tolerance check but nothing above is proved; otherwise `unverified`. The
//! ε-feasible points' objectives are `epsilon_upper_bound` (from an `x` feasible to the
//! tolerance) and `epsilon_lower_bound` (from such a `Y`): evidence, not proofs.

use std::path::Path;

use lmi::sdpa::{Formulation, SdpaOutcome, SdpaSolution, SdpaTolerances};
use lmi::{SdpaProblem, SolverSettings};
use serde::Serialize;

use crate::app::error::require;
use crate::app::AppError;

/// Largest `.dat-s` file read, in bytes: 500 MB (the size limits of the format's reader,
/// `lmi::sdpa::MAX_ENTRY_LINES` lines of entries, are reached first).
pub const MAX_SDPA_BYTES: u64 = 500_000_000;

/// A validated request: a parsed problem and the check's tolerances.
#[derive(Debug, Clone)]
pub struct SdpRequest {
    /// The parsed problem.
    pub problem: SdpaProblem,
    /// Where the problem came from (a path), for the report.
    pub source: Option<String>,
    /// The independent check's tolerances.
    pub tolerances: SdpaTolerances,
}

impl SdpRequest {
    /// Parses `.dat-s` text (`file` names the request field of a parse error); `feasibility_tol`
    /// and `gap_tol` default to [`SdpaTolerances::default`] and must be finite and > 0.
    pub fn from_text(text: &str, source: Option<String>, feasibility_tol: Option<f64>, gap_tol: Option<f64>) -> Result<Self, AppError> {
        let problem = SdpaProblem::parse(text).map_err(|e| AppError::invalid("file", e.to_string()))?;
        let defaults = SdpaTolerances::default();
        let tolerances = SdpaTolerances {
            feasibility: require("feasibility_tol", feasibility_tol.unwrap_or(defaults.feasibility), 0.0, true)?,
            gap: require("gap_tol", gap_tol.unwrap_or(defaults.gap), 0.0, true)?,
            ..defaults
        };
        Ok(SdpRequest { problem, source, tolerances })
    }

    /// Reads and parses a file (at most [`MAX_SDPA_BYTES`]).
    pub fn from_path(path: &Path, feasibility_tol: Option<f64>, gap_tol: Option<f64>) -> Result<Self, AppError> {
        let text = crate::model::json::read_bounded(path, MAX_SDPA_BYTES)
            .map_err(|e| AppError::invalid("file", format!("{}: {e}", path.display())))?;
        Self::from_text(&text, Some(path.display().to_string()), feasibility_tol, gap_tol)
    }
}

/// The check's numbers at the reported point (see [`lmi::sdpa::OptimalityCheck`]).
#[derive(Debug, Clone, Serialize)]
pub struct PointCheck {
    /// Which model the solver was given: `primal` (unknowns x) or `dual` (unknowns Y).
    #[serde(serialize_with = "formulation_name")]
    pub formulation: Formulation,
    /// The point is the facially reduced problem's (`facial_reduction`), lifted and checked on
    /// this problem's data.
    pub reduced: bool,
    /// For a point of a numerical face: the index (0-based, into `checks`) of the unreduced
    /// check whose x is paired with the face's Y (`null`: x is the lifted one).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unreduced_x: Option<usize>,
    /// Clarabel's status on that model (not a proof of anything).
    pub solver_status: String,
    /// Clarabel's iterations.
    pub iterations: u32,
    /// `cᵀx`.
    pub primal_objective: f64,
    /// `tr(F₀ Y)`.
    pub dual_objective: f64,
    /// `|cᵀx − tr(F₀ Y)|`.
    pub gap: f64,
    /// The gap allowed: `gap_tol · (1 + |cᵀx| + |tr(F₀ Y)|)`.
    pub gap_tolerance: f64,
    /// Smallest proved eigenvalue of `X(x)` over the blocks.
    pub primal_min_eig: f64,
    /// How far below 0 it may be: `feasibility_tol · (1 + max|F₀|)`.
    pub primal_tolerance: f64,
    /// Smallest proved eigenvalue of `Y` over the blocks.
    pub dual_min_eig: f64,
    /// How far below 0 it may be: `feasibility_tol · (1 + max|c|)`.
    pub dual_tolerance: f64,
    /// `maxᵢ |tr(Fᵢ Y) − cᵢ|`.
    pub dual_residual: f64,
    /// The residual allowed: `feasibility_tol · (1 + max|c|)`.
    pub dual_residual_tolerance: f64,
    /// `primal_min_eig ≥ −primal_tolerance`.
    pub primal_feasible: bool,
    /// `dual_min_eig ≥ −dual_tolerance` and `dual_residual ≤ dual_residual_tolerance`.
    pub dual_feasible: bool,
    /// Both feasible and the gap within its tolerance.
    pub verified: bool,
}

/// A checked infeasibility certificate: no feasible point within `radius` (`null`: none at all,
/// proved without tolerances).
#[derive(Debug, Clone, Serialize)]
pub struct CertificateCheck {
    /// `farkas` (a `Y` proving no `x` exists; the radius bounds ‖x‖₂) or `ray` (a direction `d`
    /// proving no `Y` exists; the radius bounds tr Y).
    pub kind: CertificateKind,
    /// The proved radius; `None`: infinite (no feasible point at all).
    pub radius: Option<f64>,
    /// The radius a certificate must reach (`tolerances.infeasibility_radius`).
    pub required_radius: f64,
    /// The radius is at least the required one.
    pub verified: bool,
    /// Proved without tolerances: no feasible point at all.
    pub proved: bool,
}

/// Which infeasibility certificate a [`CertificateCheck`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CertificateKind {
    /// A `Y` proving no `x` exists.
    Farkas,
    /// A direction `d` proving no `Y` exists.
    Ray,
}

crate::report::named_kinds! {
    CertificateKind { Farkas => "farkas", Ray => "ray" }
}

/// `formulation` as in reports: `primal` or `dual`.
fn formulation_name<S: serde::Serializer>(f: &Formulation, serializer: S) -> Result<S::Ok, S::Error> {
    serializer.serialize_str(f.name())
}

/// `status` as in reports: the outcome's name ([`SdpaOutcome::name`]).
fn outcome_name<S: serde::Serializer>(outcome: &SdpaOutcome, serializer: S) -> Result<S::Ok, S::Error> {
    serializer.serialize_str(outcome.name())
}

/// The tolerances the check used.
#[derive(Debug, Clone, Serialize)]
pub struct Tolerances {
    /// Feasibility tolerance, relative to the data's scale (module docs of [`lmi::sdpa::solve`]).
    pub feasibility: f64,
    /// Duality-gap tolerance, relative to `1 + |cᵀx| + |tr(F₀ Y)|`.
    pub gap: f64,
    /// The radius an infeasibility certificate must reach to be accepted.
    pub infeasibility_radius: f64,
}

/// The answer (the `--json` form).
#[derive(Debug, Clone, Serialize)]
pub struct SdpOutcome {
    /// Where the problem came from (a path), when known.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
    /// `optimal`, `primal_infeasible`, `dual_infeasible`, `enclosed`, `no_x_within_radius`,
    /// `no_y_within_radius`, `epsilon_feasible` or `unverified` (module docs).
    #[serde(serialize_with = "outcome_name")]
    pub status: SdpaOutcome,
    /// `cᵀx` when `optimal`, else `null`.
    pub objective: Option<f64>,
    /// An optimum or an infeasibility proved by the independent check (not for `enclosed`: the
    /// optimum is then only known to lie in `proved_enclosure`).
    pub verified: bool,
    /// Bounds on the optimal value proved without tolerances (rounding errors bounded a priori):
    /// `lower` from a `Y` meeting the equalities exactly and proved `⪰ 0`, `upper` from an `x`
    /// with `X(x)` proved `⪰ 0`; `null` on a side not proved.
    pub proved_enclosure: ProvedEnclosure,
    /// Wall-clock seconds: solves and checks.
    pub seconds: f64,
    /// Number of unknowns `x`.
    pub m: usize,
    /// SDPA block sizes (negative: diagonal).
    pub blocks: Vec<i64>,
    /// Clarabel's status on the primal model.
    pub solver_status: String,
    /// The objectives of the ε-feasible points: `cᵀx` of an `x` feasible to the tolerance
    /// (upper) and `tr(F₀ Y)` of such a `Y` (lower). Bounds on a problem perturbed by the
    /// tolerance, not on this one: `proved_enclosure` holds the proved bounds.
    pub epsilon_upper_bound: Option<f64>,
    /// `tr(F₀ Y)` of a `Y` feasible to the tolerance (see `epsilon_upper_bound`); `None`: no such `Y`.
    pub epsilon_lower_bound: Option<f64>,
    /// Every point checked, primal model first.
    pub checks: Vec<PointCheck>,
    /// The checked infeasibility certificate; `None` when the solver returned none.
    pub certificate: Option<CertificateCheck>,
    /// The tolerances of the check.
    pub tolerances: Tolerances,
    /// The face of the PSD cone the checked points were reduced to: one the data expose exactly,
    /// or one found numerically (docs/sdplib.md#facial-reduction).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub facial_reduction: Option<FacialReduction>,
    /// The returned x (when the status is `optimal`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub x: Option<Vec<f64>>,
}

impl SdpOutcome {
    /// Exit 0: an optimum, verified.
    pub fn succeeded(&self) -> bool {
        self.status == SdpaOutcome::Optimal
    }
}

fn point_check(r: &lmi::sdpa::RouteCheck) -> PointCheck {
    let c = r.check;
    PointCheck {
        formulation: r.formulation,
        reduced: r.reduced,
        unreduced_x: r.unreduced_x,
        solver_status: r.status.to_string(),
        iterations: r.iterations,
        primal_objective: c.primal_objective,
        dual_objective: c.dual_objective,
        gap: c.gap,
        gap_tolerance: c.gap_tolerance,
        primal_min_eig: c.primal_min_eig,
        primal_tolerance: c.primal_tolerance,
        dual_min_eig: c.dual_min_eig,
        dual_tolerance: c.dual_tolerance,
        dual_residual: c.dual_residual,
        dual_residual_tolerance: c.dual_residual_tolerance,
        primal_feasible: c.primal_feasible(),
        dual_feasible: c.dual_feasible(),
        verified: c.verified(),
    }
}

fn certificate(s: &SdpaSolution) -> Option<CertificateCheck> {
    let finite = |r: f64| r.is_finite().then_some(r);
    let required_radius = s.tolerances.infeasibility_radius;
    s.farkas
        .map(|f| CertificateCheck {
            kind: CertificateKind::Farkas,
            radius: finite(f.radius),
            required_radius,
            verified: f.verified,
            proved: f.proved,
        })
        .or(s.ray.map(|r| CertificateCheck {
            kind: CertificateKind::Ray,
            radius: finite(r.radius),
            required_radius,
            verified: r.verified,
            proved: r.proved,
        }))
}

/// The face of the PSD cone the SDP was solved on (1-based indices, as in the file).
#[derive(Debug, Clone, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum FacialReduction {
    /// `tr(F_k Y) = 0` with `F_k = a u uᵀ` on one block forces `Y u = 0`, exactly: the checked
    /// points are those of the reduced problem, with block `block` of side `reduced_side`.
    Data {
        /// The constraint `k` that exposes the face (1-based).
        constraint: usize,
        /// The block it acts on (1-based).
        block: usize,
        /// The block's side on the face (one less than before).
        reduced_side: usize,
        /// How many entries of `u` are nonzero (each is ±1).
        u_support: usize,
    },
    /// A face found numerically (an exposing `S = Σ dᵢFᵢ ⪰ 0` with `cᵀd = 0` from an auxiliary
    /// SDP; eigenvalues of `S` at most `threshold · λ_max(S)` span the face). Its lifted points
    /// are the checks marked `reduced`, held to the same check as the others;
    /// `lifted_verified` says whether one of them is the verified optimum.
    Numerical {
        /// Eigenvalues of `S` at most this × `λ_max(S)` span the face.
        threshold: f64,
        /// The reduction steps, in order.
        steps: Vec<NumericalStep>,
        /// The auxiliary optimum tr S that ended the search (below 0.5: no further face).
        stopping_trace: Option<f64>,
        /// Number of unknowns of the final reduced problem.
        reduced_m: usize,
        /// SDPA block sizes of the final reduced problem (negative: diagonal).
        reduced_blocks: Vec<i64>,
        /// The verified optimum is one of the lifted points.
        lifted_verified: bool,
    },
}

/// One step of a numerical facial reduction.
#[derive(Debug, Clone, Serialize)]
pub struct NumericalStep {
    /// tr S at the auxiliary optimum (0 ⪯ S_b ⪯ I; a face gives at least 1).
    pub exposing_trace: f64,
    /// The constraint dropped (implied on the face), numbered in the problem this step reduces.
    pub dropped_constraint: usize,
    /// Every block of the problem this step reduces.
    pub blocks: Vec<BlockStep>,
}

/// One block of a step: its side before and after, and the eigenvalues of S at the cut
/// (relative to λ_max(S)).
#[derive(Debug, Clone, Serialize)]
pub struct BlockStep {
    /// The block (1-based).
    pub block: usize,
    /// Its side before the step.
    pub side: usize,
    /// Its side after the step.
    pub reduced_side: usize,
    /// Largest eigenvalue of `S_b` kept in the face, relative to `λ_max(S)` (`None`: none kept).
    pub largest_kept: Option<f64>,
    /// Smallest eigenvalue of `S_b` removed, relative to `λ_max(S)` (`None`: none removed).
    pub smallest_removed: Option<f64>,
}

fn facial_reduction(s: &SdpaSolution) -> Option<FacialReduction> {
    if let Some(face) = &s.face {
        return Some(FacialReduction::Data {
            constraint: face.constraint,
            block: face.block + 1,
            reduced_side: face.u.len() - 1,
            u_support: face.u.iter().filter(|v| **v != 0.0).count(),
        });
    }
    let search = s.face_search.as_ref().filter(|f| !f.steps.is_empty())?;
    let steps = search.steps.iter().map(|st| NumericalStep {
        exposing_trace: st.exposing_trace,
        dropped_constraint: st.dropped,
        blocks: st
            .blocks
            .iter()
            .map(|b| BlockStep {
                block: b.block + 1,
                side: b.side,
                reduced_side: b.reduced_side,
                largest_kept: b.largest_kept,
                smallest_removed: b.smallest_removed,
            })
            .collect(),
    });
    Some(FacialReduction::Numerical {
        threshold: search.threshold,
        steps: steps.collect(),
        stopping_trace: search.stopping_trace,
        reduced_m: search.reduced_m,
        reduced_blocks: search.reduced_blocks.iter().map(|b| b.sdpa_size()).collect(),
        lifted_verified: s.outcome == SdpaOutcome::Optimal && s.route().is_some_and(|r| r.reduced),
    })
}

/// Both sides of the proved enclosure (`null`: not proved).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ProvedEnclosure {
    /// The proved lower bound on the optimal value; `None`: not proved.
    pub lower: Option<f64>,
    /// The proved upper bound on the optimal value; `None`: not proved.
    pub upper: Option<f64>,
    /// A lower bound that holds only if some optimal `Y`'s trace is at most the stated bound
    /// (an assumption, never counted as proved); only when `lower` is not proved.
    pub conditional_lower: Option<f64>,
}

/// Solves and checks (module docs).
pub fn sdp(request: &SdpRequest) -> Result<SdpOutcome, AppError> {
    let s = request.problem.solve(&SolverSettings::default(), &request.tolerances)?;
    let optimal = s.outcome == SdpaOutcome::Optimal;
    let t = s.tolerances;
    Ok(SdpOutcome {
        source: request.source.clone(),
        status: s.outcome,
        objective: if optimal { s.optimality().map(|o| o.primal_objective) } else { None },
        verified: s.outcome.proved(),
        proved_enclosure: ProvedEnclosure {
            lower: s.enclosure.as_ref().and_then(|e| e.lower.as_ref()).map(|l| l.value),
            upper: s.enclosure.as_ref().and_then(|e| e.upper.as_ref()).map(|u| u.value),
            conditional_lower: s.enclosure.as_ref().and_then(|e| e.conditional_lower.as_ref()).map(|c| c.value),
        },
        seconds: s.seconds,
        m: request.problem.m(),
        blocks: request.problem.blocks().iter().map(|b| b.sdpa_size()).collect(),
        solver_status: s.status.to_string(),
        epsilon_upper_bound: s.epsilon_upper(),
        epsilon_lower_bound: s.epsilon_lower(),
        checks: s.routes.iter().map(point_check).collect(),
        certificate: certificate(&s),
        tolerances: Tolerances { feasibility: t.feasibility, gap: t.gap, infeasibility_radius: t.infeasibility_radius },
        facial_reduction: facial_reduction(&s),
        x: if optimal { s.route().map(|r| r.x.clone()) } else { None },
    })
}
