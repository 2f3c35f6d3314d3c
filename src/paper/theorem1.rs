//! Theorem 1 of the paper (no delay): control law (7), update law (13), error dynamics (12).
//!
//! With the per-axis state `ε = [ξ; ζ]` stacked over the n vehicles,
//!
//! ```text
//! E = [[0, I_n], [−Kp H, −Kv H]] = M ⊗ I_n − (N K) ⊗ H,     P = P0 ⊗ I_n,   P0 = [[k3, k2], [k2, k1]],
//! ```
//!
//! and the printed condition "PE < 0" is read as the Lyapunov inequality `P E + Eᵀ P ≺ 0`
//! (`P E` is not symmetric; (17) is `V̇ = 2εᵀ P E ε = εᵀ (P E + Eᵀ P) ε`), together with `P ≻ 0`.
//!
//! **Exact reduction.** `H = U Λ Uᵀ` with U orthogonal, so `(I_2 ⊗ U)ᵀ (P E + Eᵀ P) (I_2 ⊗ U)`
//! is, after a permutation, `diag_i S(λ_i)` with the 2×2 blocks
//!
//! ```text
//! S(λ) = P0 E_λ + E_λᵀ P0,    E_λ = [[0, 1], [−Kp λ, −Kv λ]]
//!      = [[−2 k2 Kp λ,  k3 − (k2 Kv + k1 Kp) λ], [k3 − (k2 Kv + k1 Kp) λ,  2 k2 − 2 k1 Kv λ]].
//! ```
//!
//! `S` is affine in λ, so `λ ↦ λ_max(S(λ))` is convex and its maximum over the eigenvalues of H
//! is attained at `λ_min(H)` or `λ_max(H)`: `λ_max(P E + Eᵀ P) = max(λ_max S(λ_min), λ_max S(λ_max))`
//! exactly (not only its sign). Any n reduces to two 2×2 matrices.
//!
//! **Positivity of k2.** `S(λ)₁₁ = −2 k2 Kp λ`, so `S ≺ 0` forces `k2 > 0`; with `P0 ≻ 0`
//! (k1, k3 > 0) every certificate has the paper's `k1, k2, k3 > 0`.
//!
//! **Update-law gains.** k1 and k2 also multiply the update law (13), whose cross terms cancel
//! `2 εᵀ P Δ` in (15) only when the law uses P's own entries. A certificate therefore fixes the
//! update-law gains, up to a common factor: the conditions are homogeneous in P0, so
//! `c·(k1, k2, k3)` certifies for every `c > 0` (a faster or slower adaptation).
//!
//! **Search.** With k1, k2, k3 absent, they are searched as the symmetric 2×2 variable P0,
//! normalized by `P0 ⪯ I` (the conditions are homogeneous, so some normalization is needed for a
//! bounded margin), maximizing the common margin t of `P0 ⪰ t I` and `P E + Eᵀ P ⪯ −t I`. Two
//! formulations: the full 2n×2n LMI ([`WeightFormulation::Full`]) and the exact reduction
//! ([`WeightFormulation::Reduced`], two 2×2 LMIs at `λ_min(H)`, `λ_max(H)`). They have the same optimum
//! by the reduction above. `Kp, Kv > 0` and `H ≻ 0` make `E` Hurwitz (each `E_λ` has
//! characteristic polynomial `s² + Kv λ s + Kp λ`), but that does not make the search feasible:
//! it needs one `P0` common to `E_λmin` and `E_λmax`, which small `Kv` or a wide spectrum of H
//! rule out (docs/derivations.md#theorem-1-when-the-condition-is-feasible).

use lmi::{Definiteness, Expr, Margin, Problem, SolverSettings, SparseMatrix};
use nalgebra::{DMatrix, SymmetricEigen};

use crate::model::GainsError;
use crate::report::{Certificate, CheckReport, Condition, SolverInfo, Value};
use crate::{Gains, Graph};

/// Margin a searched certificate must prove, relative to the normalization `P0 ⪯ I`:
/// `P0 ⪰ t I` and `P E + Eᵀ P ⪯ −t I` with `t ≥ 1e-6`. Clarabel's feasibility tolerance is 1e-8
/// (relative), so a point proved at 1e-6 is not an artefact of the solver's tolerance.
pub const DEFAULT_MIN_MARGIN: f64 = 1e-6;

/// Unit roundoff of f64.
const UNIT_ROUNDOFF: f64 = f64::EPSILON / 2.0;

/// Why Theorem 1 could not be evaluated.
#[derive(Debug, thiserror::Error)]
pub enum Theorem1Error {
    /// Some but not all of k1, k2, k3 are given (all three are checked; none, searched).
    #[error(
        "Theorem 1 needs all of k1, k2, k3 (to check them) or none of them (to search them); \
         the gains give only {given}"
    )]
    PartialWeights {
        /// The weights that were given, e.g. `"k1, k3"`.
        given: String,
    },
    /// The gains are invalid.
    #[error(transparent)]
    Gains(#[from] GainsError),
    /// The `lmi` crate rejected the LMI while it was built or solved.
    #[error("building or solving the Theorem 1 LMI failed: {0}")]
    Lmi(#[from] lmi::LmiError),
    /// The search's `min_margin` is not in `(0, 1]`; the payload is the value given.
    #[error("min_margin = {0} must be finite and in (0, 1] (the normalization P0 <= I caps the margin at 1)")]
    BadMinMargin(f64),
}

/// `P0 = [[k3, k2], [k2, k1]]`.
pub fn lyapunov_weight(k1: f64, k2: f64, k3: f64) -> DMatrix<f64> {
    DMatrix::from_row_slice(2, 2, &[k3, k2, k2, k1])
}

/// `(k1, k2, k3)` read back from `P0` (its (2,2), (1,2) and (1,1) entries).
pub fn weights_of(p0: &DMatrix<f64>) -> (f64, f64, f64) {
    (p0[(1, 1)], 0.5 * (p0[(0, 1)] + p0[(1, 0)]), p0[(0, 0)])
}

/// The closed-loop matrix of (12), `E = M ⊗ I_n − (N K) ⊗ H` (2n×2n, state `[ξ; ζ]`).
pub fn error_matrix(graph: &Graph, kp: f64, kv: f64) -> DMatrix<f64> {
    crate::model::closed_loop(kp, kv, &graph.h())
}

/// [`error_matrix`] in sparse form, for the LMI.
fn error_matrix_sparse(graph: &Graph, kp: f64, kv: f64) -> SparseMatrix {
    SparseMatrix::from_dense(&error_matrix(graph, kp, kv))
}

/// `E_λ = [[0, 1], [−Kp λ, −Kv λ]]`, the 2×2 block of E on the eigenvector of H for λ.
pub fn reduced_error_matrix(kp: f64, kv: f64, lambda: f64) -> DMatrix<f64> {
    DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -kp * lambda, -kv * lambda])
}

/// `P E + Eᵀ P` with `P = P0 ⊗ I_n`, assembled densely (2n×2n).
pub fn full_condition_matrix(graph: &Graph, kp: f64, kv: f64, p0: &DMatrix<f64>) -> DMatrix<f64> {
    let n = graph.n();
    let p = p0.kronecker(&DMatrix::identity(n, n));
    let e = error_matrix(graph, kp, kv);
    let pe = &p * &e;
    &pe + pe.transpose()
}

/// `S(λ) = P0 E_λ + E_λᵀ P0` (2×2).
pub fn reduced_condition_matrix(kp: f64, kv: f64, lambda: f64, p0: &DMatrix<f64>) -> DMatrix<f64> {
    let pe = p0 * reduced_error_matrix(kp, kv, lambda);
    &pe + pe.transpose()
}

/// Eigenvalues (ascending) of a symmetric matrix, and the allowance `side · u · ‖M‖_F` for the
/// error of a backward-stable symmetric eigensolver (at most `p(n) u ‖M‖₂`, p modest).
fn symmetric_spectrum(m: &DMatrix<f64>) -> (Vec<f64>, f64) {
    let sym = (m + m.transpose()) * 0.5;
    let mut eig: Vec<f64> = SymmetricEigen::new(sym.clone()).eigenvalues.iter().copied().collect();
    eig.sort_by(f64::total_cmp);
    (eig, sym.nrows() as f64 * UNIT_ROUNDOFF * sym.norm())
}

/// Both conditions of Theorem 1 at a given P0, computed by two routes.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// `(λ_min(H), λ_max(H))`.
    pub h_range: (f64, f64),
    /// `−λ_min(P0 ⊗ I_n)` from the assembled 2n×2n matrix (negative means `P ≻ 0`).
    pub p_max_eig: f64,
    /// Roundoff allowance of `p_max_eig`.
    pub p_roundoff: f64,
    /// `λ_max(P E + Eᵀ P)` from the assembled 2n×2n matrix.
    pub lyapunov_max_eig: f64,
    /// Roundoff allowance of `lyapunov_max_eig`.
    pub lyapunov_roundoff: f64,
    /// `−λ_min(P0)` from the 2×2 matrix (the reduction of `P ≻ 0`).
    pub reduced_p_max_eig: f64,
    /// `λ_max S(λ_min(H))` and `λ_max S(λ_max(H))` (the reduction).
    pub reduced_at_endpoints: (f64, f64),
    /// Whether the 2n×2n matrices were assembled (n ≤ [`FULL_ROUTE_MAX_N`]); otherwise
    /// `p_max_eig` and `lyapunov_max_eig` are the exact reduction's.
    pub full_route: bool,
}

/// Largest n for which [`evaluate`] also assembles the 2n×2n matrices (two dense symmetric
/// eigenproblems of side 600 here, ~0.1 s). Above it the exact reduction decides alone: the
/// spectrum of `P0 ⊗ I` is that of `P0`, and `λ_max S(λ)` is convex in λ, so its maximum over the
/// spectrum of H is at `λ_min(H)` or `λ_max(H)` (docs/derivations.md#theorem-1-exact-reduction),
/// which costs one n×n eigenproblem instead of two of side 2n.
pub const FULL_ROUTE_MAX_N: usize = 300;

/// The description of how the conditions were evaluated, for notes.
fn route_note(ev: &Evaluation) -> String {
    if ev.full_route {
        "evaluated by eigenvalues of the assembled 2n x 2n matrices (no solver), cross-checked by the exact reduction to \
         lambda_min(H), lambda_max(H)"
            .into()
    } else {
        format!(
            "n > {FULL_ROUTE_MAX_N}: evaluated by the exact reduction to lambda_min(H), lambda_max(H) alone (eigenvalues of P0 \
             and of two 2x2 matrices; the 2n x 2n matrices are not assembled), no solver"
        )
    }
}

impl Evaluation {
    /// The reduction's `λ_max(P E + Eᵀ P)`: the larger endpoint value.
    pub fn reduced_lyapunov_max_eig(&self) -> f64 {
        self.reduced_at_endpoints.0.max(self.reduced_at_endpoints.1)
    }
}

/// Evaluates `P ≻ 0` and `P E + Eᵀ P ≺ 0` at `P0` from the assembled 2n×2n matrices and from the
/// exact reduction (no solver). The two routes agree to roundoff (module docs).
pub fn evaluate(graph: &Graph, kp: f64, kv: f64, p0: &DMatrix<f64>) -> Evaluation {
    let n = graph.n();
    let h_range = graph.h_eigen_range();
    let (p0_eig, p0_roundoff) = symmetric_spectrum(p0);
    let at = |lambda: f64| symmetric_spectrum(&reduced_condition_matrix(kp, kv, lambda, p0));
    let (lo, hi) = (at(h_range.0), at(h_range.1));
    let reduced_at_endpoints = (lo.0[1], hi.0[1]);
    let reduced_p_max_eig = -p0_eig[0];
    if n > FULL_ROUTE_MAX_N {
        // S(λ) is affine in λ, so an error δ in λ_min/λ_max(H) moves it by ‖S(1) − S(0)‖ δ.
        let slope = (reduced_condition_matrix(kp, kv, 1.0, p0) - reduced_condition_matrix(kp, kv, 0.0, p0)).norm();
        let h_error = n as f64 * UNIT_ROUNDOFF * graph.h().norm();
        return Evaluation {
            h_range,
            p_max_eig: reduced_p_max_eig,
            p_roundoff: p0_roundoff,
            lyapunov_max_eig: reduced_at_endpoints.0.max(reduced_at_endpoints.1),
            lyapunov_roundoff: lo.1.max(hi.1) + slope * h_error,
            reduced_p_max_eig,
            reduced_at_endpoints,
            full_route: false,
        };
    }
    let (p_eig, p_roundoff) = symmetric_spectrum(&p0.kronecker(&DMatrix::identity(n, n)));
    let (lyap_eig, lyapunov_roundoff) = symmetric_spectrum(&full_condition_matrix(graph, kp, kv, p0));
    Evaluation {
        h_range,
        p_max_eig: -p_eig[0],
        p_roundoff,
        lyapunov_max_eig: lyap_eig[lyap_eig.len() - 1],
        lyapunov_roundoff,
        reduced_p_max_eig,
        reduced_at_endpoints,
        full_route: true,
    }
}

/// The set of λ > 0 where `S(λ) ≺ 0` for given gains: an open interval `(lo, hi)` (hi may be
/// ∞), or `None` when empty. By convexity of `λ_max S(λ)` the set is an interval; the given
/// (k1, k2, k3) certify a graph exactly when the spectrum of H lies inside it.
///
/// A 2×2 symmetric S is negative definite iff `S₁₁ < 0` and `det S > 0`. `S₁₁ = −2 k2 Kp λ < 0`
/// iff `k2 > 0`; `det S(λ) = a λ² + b λ + c` with `a = 4 k1 k2 Kp Kv − (k2 Kv + k1 Kp)²`,
/// `b = 2 k3 (k2 Kv + k1 Kp) − 4 k2² Kp`, `c = −k3²`.
pub fn negative_interval(kp: f64, kv: f64, k1: f64, k2: f64, k3: f64) -> Option<(f64, f64)> {
    if k2 <= 0.0 {
        return None;
    }
    let s = k2 * kv + k1 * kp;
    let a = 4.0 * k1 * k2 * kp * kv - s * s;
    let b = 2.0 * k3 * s - 4.0 * k2 * k2 * kp;
    let c = -k3 * k3;
    // Roots of a λ² + b λ + c, computed stably.
    let roots = |a: f64, b: f64, c: f64| -> Option<(f64, f64)> {
        let disc = b * b - 4.0 * a * c;
        if disc < 0.0 {
            return None;
        }
        let q = -0.5 * (b + b.signum() * disc.sqrt());
        let (r1, r2) = if q == 0.0 { (0.0, 0.0) } else { (q / a, c / q) };
        Some((r1.min(r2), r1.max(r2)))
    };
    let (lo, hi) = if a < 0.0 {
        // det > 0 strictly between the roots.
        let (r1, r2) = roots(a, b, c)?;
        (r1.max(0.0), r2)
    } else if a > 0.0 {
        // det > 0 outside the roots; det(0) = −k3² ≤ 0, so for λ > 0 it is (r2, ∞).
        let (_, r2) = roots(a, b, c)?;
        (r2.max(0.0), f64::INFINITY)
    } else if b > 0.0 {
        ((-c / b).max(0.0), f64::INFINITY)
    } else {
        return None;
    };
    (hi > lo).then_some((lo, hi))
}

/// Which LMI the search solves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WeightFormulation {
    /// `P0 ⊗ I_n ⪰ t I`, `(P0 ⊗ I_n) E + Eᵀ (P0 ⊗ I_n) ⪯ −t I` (2n×2n).
    Full,
    /// `P0 ⪰ t I`, `S(λ) ⪯ −t I` at `λ_min(H)` and `λ_max(H)` (2×2 each).
    Reduced,
}

impl WeightFormulation {
    /// A short description for reports.
    pub fn name(self) -> &'static str {
        match self {
            WeightFormulation::Full => "full 2n x 2n LMI",
            WeightFormulation::Reduced => "exact reduction (2x2 LMIs at lambda_min(H), lambda_max(H))",
        }
    }
}

/// Settings of the weight search.
#[derive(Debug, Clone)]
pub struct WeightSearchSettings {
    /// Which LMI to solve (default: the exact reduction).
    pub formulation: WeightFormulation,
    /// Margin to prove, relative to `P0 ⪯ I` (see [`DEFAULT_MIN_MARGIN`]).
    pub min_margin: f64,
    /// Settings of the solver and of the `lmi` crate's independent check.
    pub solver: SolverSettings,
}

impl Default for WeightSearchSettings {
    fn default() -> Self {
        Self { formulation: WeightFormulation::Reduced, min_margin: DEFAULT_MIN_MARGIN, solver: SolverSettings::default() }
    }
}

/// The outcome of a weight search.
#[derive(Debug, Clone)]
pub struct WeightSearch {
    /// The LMI that was solved.
    pub formulation: WeightFormulation,
    /// The returned `P0 = [[k3, k2], [k2, k1]]` (normalized, `P0 ⪯ I`).
    pub p0: DMatrix<f64>,
    /// The solver's common margin t (None without a point).
    pub margin: Option<f64>,
    /// The lmi crate's own independent check of its LMIs at the point.
    pub lmi_certified: bool,
    /// Clarabel's termination status.
    pub status: lmi::Status,
    /// The `lmi` crate's verdict on the point.
    pub verdict: lmi::Verdict,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Clarabel's setup and solve time, in seconds.
    pub solve_time_s: f64,
    /// The lmi crate's summary (per-LMI achieved margins), for diagnostics.
    pub summary: String,
}

impl WeightSearch {
    /// `(k1, k2, k3)` of the returned `P0` (see [`weights_of`]).
    pub fn weights(&self) -> (f64, f64, f64) {
        weights_of(&self.p0)
    }
}

/// Searches `(k1, k2, k3)` for the given `Kp, Kv`: maximize t subject to `P0 ⪯ I`, `P ⪰ t I`,
/// `P E + Eᵀ P ⪯ −t I` (module docs), in the chosen formulation.
pub fn search_weights(graph: &Graph, kp: f64, kv: f64, settings: &WeightSearchSettings) -> Result<WeightSearch, Theorem1Error> {
    let min_margin = settings.min_margin;
    if !(min_margin.is_finite() && min_margin > 0.0 && min_margin <= 1.0) {
        return Err(Theorem1Error::BadMinMargin(min_margin));
    }
    let mut pb = Problem::new();
    let p0 = pb.symmetric("P0", 2);
    let identity2 = DMatrix::<f64>::identity(2, 2);
    pb.lmi("P0 <= I", Expr::constant(&identity2).sub(&p0.expr())?, Definiteness::Positive, Margin::Fixed(0.0))?;
    match settings.formulation {
        WeightFormulation::Full => {
            let n = graph.n();
            let p = p0.expr().kron_right(SparseMatrix::identity(n));
            let lyapunov = p.right_mul(error_matrix_sparse(graph, kp, kv))?.he()?;
            pb.lmi("P > 0", p, Definiteness::Positive, Margin::Common)?;
            pb.lmi("PE + E'P < 0", lyapunov, Definiteness::Negative, Margin::Common)?;
        }
        WeightFormulation::Reduced => {
            pb.lmi("P0 > 0", p0.expr(), Definiteness::Positive, Margin::Common)?;
            let (lo, hi) = graph.h_eigen_range();
            let mut lambdas = vec![lo];
            if hi - lo > 1e-12 * hi {
                lambdas.push(hi);
            }
            for lambda in lambdas {
                let s = p0.expr().right_mul(reduced_error_matrix(kp, kv, lambda))?.he()?;
                pb.lmi(&format!("S(lambda = {lambda:.6})"), s, Definiteness::Negative, Margin::Common)?;
            }
        }
    }
    // P0 ⪰ t I and P0 ⪯ I bound t by 1, so the cap is never the active constraint.
    pb.maximize_margin(1.0, min_margin)?;
    let sol = pb.solve(&settings.solver)?;
    Ok(WeightSearch {
        formulation: settings.formulation,
        p0: sol.symmetric(&p0),
        margin: sol.margin,
        lmi_certified: sol.certified(),
        status: sol.status,
        verdict: sol.verdict,
        iterations: sol.iterations,
        solve_time_s: sol.timings.setup + sol.timings.solve,
        summary: sol.summary(),
    })
}

/// Whether a reported `max_eig` proves `M ⪯ −requested I` (the `lmi` crate's rule): the
/// proved margin `−max_eig − roundoff` must be positive and at least `requested` up to the
/// solver's tolerance, `1e-7 · max(1, scale)` (Clarabel's tol_feas is 1e-8, relative).
fn proves(max_eig: f64, roundoff: f64, requested: f64, scale: f64) -> bool {
    let proved = -max_eig - roundoff;
    proved.is_finite() && proved > 0.0 && proved >= requested - 1e-7 * scale.max(1.0)
}

/// The two conditions of an evaluation, as report entries.
fn conditions(ev: &Evaluation, p0: &DMatrix<f64>, requested: f64) -> Vec<Condition> {
    let scale = p0.abs().max();
    vec![
        Condition {
            name: "P > 0".into(),
            description: format!(
                "-lambda_min(P), P = [[k3,k2],[k2,k1]] (x) I_n, {}",
                if ev.full_route { "2n x 2n" } else { "= -lambda_min(P0)" }
            ),
            max_eig: ev.p_max_eig,
            requested_margin: requested,
            satisfied: proves(ev.p_max_eig, ev.p_roundoff, requested, scale),
        },
        Condition {
            name: "PE + E'P < 0".into(),
            description: format!(
                "lambda_max(P E + E'P), E = [[0,I],[-Kp H,-Kv H]], {}",
                if ev.full_route { "2n x 2n" } else { "by the exact reduction at lambda_min(H), lambda_max(H)" }
            ),
            max_eig: ev.lyapunov_max_eig,
            requested_margin: requested,
            satisfied: proves(ev.lyapunov_max_eig, ev.lyapunov_roundoff, requested, scale),
        },
    ]
}

fn certificate_of(ev: &Evaluation, p0: &DMatrix<f64>) -> Certificate {
    let (k1, k2, k3) = weights_of(p0);
    let reduction = Certificate::new()
        .scalar_entry("max_eig_S_at_lambda_min_H", ev.reduced_at_endpoints.0)
        .scalar_entry("max_eig_S_at_lambda_max_H", ev.reduced_at_endpoints.1)
        .scalar_entry("minus_lambda_min_P0", ev.reduced_p_max_eig);
    Certificate::new()
        .scalar_entry("k1", k1)
        .scalar_entry("k2", k2)
        .scalar_entry("k3", k3)
        .matrix_entry("P0", p0)
        .scalar_entry("lambda_min_H", ev.h_range.0)
        .scalar_entry("lambda_max_H", ev.h_range.1)
        .with("reduction", Value::Group(reduction))
}

/// What Theorem 1 proves when it holds.
const COVERS: &str = "the loop (7)/(13) without delay: asymptotic stability of the tracking errors";

const UPDATE_LAW_NOTE: &str = "k1 and k2 are also the update-law gains of (13): the law must use \
     P's own entries; any common positive multiple c*(k1, k2, k3) certifies as well (the \
     conditions are homogeneous in P).";

fn interval_note(kp: f64, kv: f64, (k1, k2, k3): (f64, f64, f64), h_range: (f64, f64)) -> String {
    match negative_interval(kp, kv, k1, k2, k3) {
        Some((lo, hi)) => format!(
            "these (k1, k2, k3) satisfy S(lambda) < 0 exactly for lambda in ({lo:.6}, {hi:.6}); \
             the spectrum of H is [{:.6}, {:.6}]",
            h_range.0, h_range.1
        ),
        None => "these (k1, k2, k3) satisfy S(lambda) < 0 for no lambda > 0".to_string(),
    }
}

/// Theorem 1 for a graph and gains: checks the given (k1, k2, k3), or searches them when all
/// three are absent (exact reduction, then rebuilt and re-checked on the 2n×2n matrices).
pub fn check(graph: &Graph, gains: &Gains) -> Result<CheckReport, Theorem1Error> {
    check_with(graph, gains, &WeightSearchSettings::default())
}

/// [`check`] with explicit search settings.
pub fn check_with(graph: &Graph, gains: &Gains, settings: &WeightSearchSettings) -> Result<CheckReport, Theorem1Error> {
    gains.validate()?;
    let (kp, kv) = (gains.kp, gains.kv);
    let given = [("k1", gains.k1), ("k2", gains.k2), ("k3", gains.k3)];
    let count = given.iter().filter(|(_, v)| v.is_some()).count();
    if count == 3 {
        let (k1, k2, k3) = gains.theorem1_weights().expect("all three given");
        let p0 = lyapunov_weight(k1, k2, k3);
        let ev = evaluate(graph, kp, kv, &p0);
        let conds = conditions(&ev, &p0, 0.0);
        let certified = conds.iter().all(|c| c.satisfied);
        let mut notes = vec![format!("k1, k2, k3 given: {}", route_note(&ev)), interval_note(kp, kv, (k1, k2, k3), ev.h_range)];
        if !certified {
            notes.push(format!(
                "the given gains do not satisfy Theorem 1 on this graph; omit k1, k2, k3 to search \
                 them for Kp = {kp}, Kv = {kv}"
            ));
        }
        notes.push(UPDATE_LAW_NOTE.into());
        return Ok(CheckReport {
            criterion: "theorem1".into(),
            title: "Theorem 1".into(),
            theorem: Some(1),
            covers: Some(COVERS.into()),
            certified,
            tau: 0.0,
            conditions: conds,
            certificate: certificate_of(&ev, &p0),
            solver: None,
            notes,
        });
    }
    if count != 0 {
        let names: Vec<&str> = given.iter().filter(|(_, v)| v.is_some()).map(|(n, _)| *n).collect();
        return Err(Theorem1Error::PartialWeights { given: names.join(", ") });
    }
    let search = search_weights(graph, kp, kv, settings)?;
    let ev = evaluate(graph, kp, kv, &search.p0);
    let conds = conditions(&ev, &search.p0, settings.min_margin);
    let certified = conds.iter().all(|c| c.satisfied);
    let certificate = certificate_of(&ev, &search.p0)
        .text_entry("normalization", "P0 <= I")
        .scalar_entry("margin", search.margin)
        .text_entry("formulation", search.formulation.name());
    let mut notes = vec![
        format!(
            "k1, k2, k3 searched for Kp = {kp}, Kv = {kv}: P0 = [[k3,k2],[k2,k1]] normalized by P0 <= I, \
             maximizing the common margin t of P > t I and PE + E'P < -t I ({}); the point is then \
             rebuilt and checked with required margin {:e}: {}",
            search.formulation.name(),
            settings.min_margin,
            route_note(&ev)
        ),
        format!(
            "solver margin t = {}; lmi crate verdict {}",
            search.margin.map_or("none".to_string(), |t| format!("{t:.6e}")),
            search.verdict
        ),
    ];
    if !certified {
        notes.push(format!(
            "the search did not return a certificate with margin >= {:e}: no common P0 for E at \
             lambda_min(H) and lambda_max(H) exists for these Kp, Kv (a larger Kv helps), or the \
             solver stopped ({})",
            settings.min_margin, search.status
        ));
    }
    notes.push(UPDATE_LAW_NOTE.into());
    Ok(CheckReport {
        criterion: "theorem1".into(),
        title: "Theorem 1".into(),
        theorem: Some(1),
        covers: Some(COVERS.into()),
        certified,
        tau: 0.0,
        conditions: conds,
        certificate,
        solver: Some(SolverInfo { status: search.status.to_string(), iterations: search.iterations, solve_time_s: search.solve_time_s }),
        notes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reduced_condition_matches_closed_form() {
        let (kp, kv, k1, k2, k3, lambda) = (1.5, 4.0, 4.0, 1.0, 0.4, 0.7);
        let s = reduced_condition_matrix(kp, kv, lambda, &lyapunov_weight(k1, k2, k3));
        let off = k3 - (k2 * kv + k1 * kp) * lambda;
        let expected = DMatrix::from_row_slice(2, 2, &[-2.0 * k2 * kp * lambda, off, off, 2.0 * k2 - 2.0 * k1 * kv * lambda]);
        assert!((s - expected).abs().max() < 1e-14);
    }

    #[test]
    fn error_matrix_has_the_paper_blocks() {
        let g = Graph::path(3, &[0]).unwrap();
        let e = error_matrix(&g, 1.5, 4.0);
        let h = g.h();
        for i in 0..3 {
            for j in 0..3 {
                assert_eq!(e[(i, j)], 0.0);
                assert_eq!(e[(i, 3 + j)], if i == j { 1.0 } else { 0.0 });
                assert_eq!(e[(3 + i, j)], -1.5 * h[(i, j)]);
                assert_eq!(e[(3 + i, 3 + j)], -4.0 * h[(i, j)]);
            }
        }
    }

    #[test]
    fn partial_weights_are_an_error_naming_what_was_given() {
        let g = Graph::path(3, &[0]).unwrap();
        let mut gains = Gains::pd(1.5, 4.0);
        gains.k1 = Some(4.0);
        gains.k3 = Some(0.4);
        let e = check(&g, &gains).unwrap_err().to_string();
        assert!(e.contains("only k1, k3"), "{e}");
    }

    #[test]
    fn negative_interval_of_the_paper_gains_is_closed_form() {
        // det S(λ) = −4λ² + 2λ − 0.16 for Kp=1.5, Kv=4, k1=4, k2=1, k3=0.4: roots 0.1 and 0.4.
        let (lo, hi) = negative_interval(1.5, 4.0, 4.0, 1.0, 0.4).unwrap();
        assert!((lo - 0.1).abs() < 1e-12 && (hi - 0.4).abs() < 1e-12, "({lo}, {hi})");
        assert!(negative_interval(1.5, 4.0, 4.0, -1.0, 0.4).is_none());
    }
}
