//! Theorem 2 of the paper (detection delay τ): conditions C1–C3 as SDPs, the check of given
//! gains at a τ, and the largest τ the theorem certifies for given `Kp`, `Kv`.
//!
//! Conventions (docs/derivations.md#states-and-kronecker-ordering): state `E = [E_p; E_v] ∈ R^{2n}`, matrices `kron(small 2×2, n×n)`,
//! `M = [[0,1],[0,0]]`, `N = [0;1]`, `K = [Kp Kv]`, `H = L + B`. Error dynamics (33):
//! `Ė = (M⊗I − NK⊗L)E − (NK⊗B)E(t−τ) + (N⊗I)ΦᵀW̃`. Conditions, with `R = rI`, `P'` 2×2:
//!
//! * C1: `T(P') + Q + τ r S + (τ/r)(P'NKKᵀNᵀP')⊗(HBBᵀH) ≺ 0`, where
//!   `T(P') = He((P'⊗H)(M⊗I − NK⊗H))` and `S = (MᵀM)⊗I + (KᵀK)⊗(LL) + I`.
//! * C2: `τ r ((KᵀK)⊗(BB) + (KᵀKKᵀK)⊗(BLLB)) − Q ≺ 0`; write it `τ r C2m − Q ≺ 0`.
//! * C3: `−ρ1 I − 2ρ2 (L⊗I₂) + τ r ΦΦᵀ + τ Φ((NᵀP'P'N)⊗I)Φᵀ ≺ 0` for all t.
//!
//! How they become LMIs here:
//! * `KKᵀ = Kp² + Kv²` is a scalar, so the τ/r term is `XXᵀ` with the 2n×n factor
//!   `X = √(Kp²+Kv²) (P'N)⊗(HB)`, and C1 is the Schur block
//!   `[[T + Q + τ r S, √τ X], [√τ Xᵀ, −r I]] ≺ 0` of side 3n. (A 2n×2n factor `X = (P'NK)⊗(HB)`
//!   gives the same Schur complement with side 4n, docs/derivations.md#theorem-2-schur-form-of-c1. The 3n form is used
//!   because PSD-cone work in Clarabel grows fast with the block side.)
//! * Q is eliminated: C1 only grows with Q and C2 only asks `Q ≻ τ r C2m`, so if any
//!   `(P', Q, r)` is feasible, so is `(P', τ r C2m + δI, r)` with `δ = λ_min(Q − τ r C2m) > 0`.
//!   The variable is the scalar δ; no 2n×2n block of unknowns fills the sparsity pattern that
//!   Clarabel's chordal decomposition exploits.
//! * C3: `L⊗I₂ ⪰ 0` has `1⊗φ` in its kernel and `ΦΦᵀ = I⊗φφᵀ`, so the largest eigenvalue of
//!   the C3 matrix at time t is exactly `−ρ1 + τ(r + ‖P'N‖²)‖φ(t)‖²` (for ρ2 ≥ 0, which the
//!   gains validation enforces). C3 holds for all t iff `ρ1 > τ(r + ‖P'N‖²) sup‖φ‖²`; with
//!   `s = sup‖φ‖²` this is the 3×3 LMI `[[ρ1 − τ r s, √(τs)(P'N)ᵀ], [√(τs) P'N, I₂]] ≻ 0`.
//!
//! Every result is re-checked independently of the solver: the printed (non-Schur) matrices
//! are rebuilt in f64 from the certificate and their largest eigenvalues proved (dense
//! eigenvalues, or a shifted sparse Cholesky for sides above the dense threshold).

use crate::model::Graph;
use crate::model::{Gains, GainsError};
use crate::report::{Certificate, CheckReport, Condition, SolverInfo};
use lmi::{Definiteness, Expr, LmiError, Margin, Problem, SolverSettings, SparseMatrix, Verdict, VerifySettings};
use nalgebra::DMatrix;

/// What Theorem 2 proves when C1–C3 hold.
pub const COVERS: &str =
    "the adaptive loop (29)/(37): uniform ultimate boundedness for every delay up to tau (C1-C2; C3 then bounds rho1 from below)";

/// Margin asked of every LMI of the fixed-margin problems (maximum delay, bisection):
/// `F ⪯ −ε I`. The data have entries of order one (`S` contains `I`), so this is a relative
/// margin well above Clarabel's tolerances (1e-8) and far below anything that moves τ* at
/// the 1e-4 level.
pub const FIXED_MARGIN: f64 = 1e-6;

/// Common margin that `check` must prove for the point to certify (the margin objective
/// maximizes it up to [`CHECK_MARGIN_CAP`]).
pub const CHECK_MIN_MARGIN: f64 = 1e-8;

/// Cap of the common margin in `check` (homogeneous cases, r and ρ1 searched, would
/// otherwise be unbounded).
pub const CHECK_MARGIN_CAP: f64 = 1.0;

/// Certificates whose matrices are reported entry by entry up to this many vehicles.
const FULL_MATRIX_MAX_N: usize = 20;

/// Why Theorem 2 could not be evaluated.
#[derive(Debug, thiserror::Error)]
pub enum Theorem2Error {
    /// The delay τ is not finite and positive; the payload is the value given.
    #[error("tau = {0} must be finite and > 0 for Theorem 2")]
    BadTau(f64),
    /// The gains are invalid.
    #[error(transparent)]
    Gains(#[from] GainsError),
    /// The `lmi` crate rejected the SDP while it was built or solved.
    #[error("building the Theorem 2 SDP: {0}")]
    Model(#[from] LmiError),
    /// The bisection's relative tolerance is not in `(0, 1)`; the payload is the value given.
    #[error("relative tolerance {0} must be in (0, 1)")]
    BadTolerance(f64),
    /// The graph is too large for Clarabel to hold C1 in memory (see [`size_check`]).
    #[error(
        "n = {n} vehicles with graph bandwidth {bandwidth} (the largest |i - j| over the edges, in the file's vehicle \
         order) exceeds the limits: n <= {MAX_N_ANY_STRUCTURE} for any graph, or bandwidth <= {MAX_BANDWIDTH} above \
         that. Clarabel's chordal decomposition of the 3n-sided C1 keeps blocks of the size of the graph's two-hop \
         cliques, and its PSD cone allocates the square of each block's triangle (measured on random sparse graphs: \
         n = 30 took 3.5 s of CPU, n = 50 did not finish in 60 s (1 GB), n = 100 took 5 GB and did not finish in \
         100 s, n = 300 aborted on a 107 GB allocation; paths, bandwidth 1, \
         run to n = 2000 in 32 s); number the vehicles along the graph if it is banded, or use the exact margin \
         (--methods exact)"
    )]
    TooLarge {
        /// Number of vehicles.
        n: usize,
        /// The largest `|i − j|` over the edges, in the file's vehicle order.
        bandwidth: usize,
    },
}

/// Largest n Theorem 2 accepts whatever the graph's structure (see [`Theorem2Error::TooLarge`]).
pub const MAX_N_ANY_STRUCTURE: usize = 30;
/// Largest graph bandwidth (in the file's vehicle order) accepted above [`MAX_N_ANY_STRUCTURE`]:
/// the sparsity pattern of C1 is then banded, and so are its chordal blocks (a path: 1).
pub const MAX_BANDWIDTH: usize = 2;

/// Refuses, before any matrix is built, a graph whose SDP Clarabel cannot hold in memory.
pub fn size_check(graph: &Graph) -> Result<(), Theorem2Error> {
    let n = graph.n();
    let a = graph.adjacency();
    let bandwidth =
        (0..n).flat_map(|j| (0..n).map(move |i| (i, j))).filter(|&(i, j)| a[(i, j)] != 0.0).map(|(i, j)| i.abs_diff(j)).max().unwrap_or(0);
    if n > MAX_N_ANY_STRUCTURE && bandwidth > MAX_BANDWIDTH {
        return Err(Theorem2Error::TooLarge { n, bandwidth });
    }
    Ok(())
}

/// The constant matrices of Theorem 2 for one graph and one `K = [Kp Kv]`, sparse.
#[derive(Clone, Debug)]
pub struct Theorem2Data {
    /// Number of vehicles.
    pub n: usize,
    /// Position feedback gain `Kp`.
    pub kp: f64,
    /// Velocity feedback gain `Kv`.
    pub kv: f64,
    /// Laplacian `L` (n×n).
    pub l: SparseMatrix,
    /// Pinning matrix `B = diag(b_i)` (n×n).
    pub b: SparseMatrix,
    /// `H = L + B` (n×n).
    pub h: SparseMatrix,
    /// `M⊗I − NK⊗H` (2n×2n).
    pub a_h: SparseMatrix,
    /// `S = (MᵀM)⊗I + (KᵀK)⊗(LL) + I` (2n×2n).
    pub s: SparseMatrix,
    /// `C2m = (KᵀK)⊗(BB) + (KᵀKKᵀK)⊗(BLLB)` (2n×2n).
    pub c2m: SparseMatrix,
    /// `HB` (n×n).
    pub hb: SparseMatrix,
}

fn small(rows: usize, cols: usize, v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_row_slice(rows, cols, v)
}

impl Theorem2Data {
    /// Builds every constant matrix for the graph and `K = [Kp Kv]`.
    pub fn new(graph: &Graph, kp: f64, kv: f64) -> Self {
        let n = graph.n();
        let l = SparseMatrix::from_dense(&graph.laplacian());
        let b = SparseMatrix::from_dense(&graph.pinning());
        let h = SparseMatrix::lin_comb(1.0, &l, 1.0, &b);
        let i_n = SparseMatrix::identity(n);
        let k = small(1, 2, &[kp, kv]);
        let ktk = &k.transpose() * &k;
        let mtm = SparseMatrix::from_dense(&small(2, 2, &[0.0, 0.0, 0.0, 1.0]));
        let ll = l.matmul(&l);
        let bb = b.matmul(&b);
        let bllb = b.matmul(&ll).matmul(&b);
        let ktk_s = SparseMatrix::from_dense(&ktk);
        // KᵀK KᵀK = Kᵀ(KKᵀ)K = (Kp²+Kv²) KᵀK.
        let ktkktk = SparseMatrix::from_dense(&(&ktk * &ktk));
        let a_h = SparseMatrix::from_dense(&crate::model::closed_loop(kp, kv, &graph.h()));
        let s = SparseMatrix::lin_comb(
            1.0,
            &SparseMatrix::lin_comb(1.0, &SparseMatrix::kron(&mtm, &i_n), 1.0, &SparseMatrix::kron(&ktk_s, &ll)),
            1.0,
            &SparseMatrix::identity(2 * n),
        );
        let c2m = SparseMatrix::lin_comb(1.0, &SparseMatrix::kron(&ktk_s, &bb), 1.0, &SparseMatrix::kron(&ktkktk, &bllb));
        let hb = h.matmul(&b);
        Theorem2Data { n, kp, kv, l, b, h, a_h, s, c2m, hb }
    }

    /// `KKᵀ = Kp² + Kv²`.
    pub fn kkt(&self) -> f64 {
        self.kp * self.kp + self.kv * self.kv
    }

    /// `T(P') = He((P'⊗H)(M⊗I − NK⊗H))` as an expression in the 2×2 variable `P'`.
    fn t_expr(&self, p: &Expr) -> Result<Expr, LmiError> {
        p.kron_right(&self.h).right_mul(&self.a_h)?.he()
    }

    /// `X = √(KKᵀ) (P'N)⊗(HB)` (2n×n), so that `XXᵀ = (P'NKKᵀNᵀP')⊗(HBBᵀH)`.
    fn x_expr(&self, p: &Expr) -> Result<Expr, LmiError> {
        Ok(p.right_mul(small(2, 1, &[0.0, 1.0]))?.kron_right(&self.hb).scale(self.kkt().sqrt()))
    }

    /// C1's Schur block `[[T + Q + τ r S, √τ X], [√τ Xᵀ, corner]]` from its top-left block, the
    /// (scaled) `X` and the corner (`−r I`, `−I`, or `−γ I` after the congruence of [`max_delay`]).
    fn c1_schur(top_left: &Expr, x: &Expr, corner: &Expr) -> Result<Expr, LmiError> {
        Expr::block(&[&[Some(top_left), Some(x)], &[Some(&x.transpose()), Some(corner)]])
    }

    /// C1 as printed, rebuilt in f64 at `(P', Q, r)` and τ (the independent check):
    /// `T(P') + Q + τ r S + (τ/r)(P'NKKᵀNᵀP')⊗(HBBᵀH)`.
    pub fn c1_matrix(&self, p: &DMatrix<f64>, q: &SparseMatrix, r: f64, tau: f64) -> SparseMatrix {
        let ph = SparseMatrix::kron(&SparseMatrix::from_dense(p), &self.h);
        let t = ph.matmul(&self.a_h);
        let t = SparseMatrix::lin_comb(1.0, &t, 1.0, &t.transpose());
        let nmat = small(2, 1, &[0.0, 1.0]);
        let k = small(1, 2, &[self.kp, self.kv]);
        let pnkknp = p * &nmat * &k * k.transpose() * nmat.transpose() * p;
        let hbbh = self.hb.matmul(&self.hb.transpose());
        let xxt = SparseMatrix::kron(&SparseMatrix::from_dense(&pnkknp), &hbbh);
        let sum = SparseMatrix::lin_comb(1.0, &t, 1.0, q);
        let sum = SparseMatrix::lin_comb(1.0, &sum, tau * r, &self.s);
        SparseMatrix::lin_comb(1.0, &sum, tau / r, &xxt).symmetric_part()
    }

    /// C2 as printed: `τ r C2m − Q`.
    pub fn c2_matrix(&self, q: &SparseMatrix, r: f64, tau: f64) -> SparseMatrix {
        SparseMatrix::lin_comb(tau * r, &self.c2m, -1.0, q)
    }

    /// C3 as printed, `−ρ1 I − 2ρ2 (L⊗I₂) + τ r ΦΦᵀ + τ Φ((NᵀP'P'N)⊗I)Φᵀ` (2n×2n), at a φ
    /// with `‖φ‖² = phi_sq` (the largest eigenvalue does not depend on φ's direction).
    pub fn c3_matrix(&self, p: &DMatrix<f64>, r: f64, rho1: f64, rho2: f64, tau: f64, phi_sq: f64) -> SparseMatrix {
        let n = self.n;
        let phi = small(2, 1, &[(phi_sq / 2.0).sqrt(), (phi_sq / 2.0).sqrt()]);
        // Φ = I_n ⊗ φ (2n×n), the estimator stacking W = [w_1; …; w_n].
        let big_phi = SparseMatrix::kron(&SparseMatrix::identity(n), &SparseMatrix::from_dense(&phi));
        let nmat = small(2, 1, &[0.0, 1.0]);
        let pn_sq = (nmat.transpose() * p * p * &nmat)[(0, 0)];
        let inner = SparseMatrix::identity(n).scaled(tau * r + tau * pn_sq);
        let phi_term = big_phi.matmul(&inner).matmul(&big_phi.transpose());
        let l_i2 = SparseMatrix::kron(&self.l, &SparseMatrix::identity(2));
        let m = SparseMatrix::lin_comb(-rho1, &SparseMatrix::identity(2 * n), -2.0 * rho2, &l_i2);
        SparseMatrix::lin_comb(1.0, &m, 1.0, &phi_term).symmetric_part()
    }
}

/// Which route proves a largest eigenvalue.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EigRoute {
    /// Dense eigenvalues up to the lmi crate's dense threshold, sparse Cholesky above.
    Auto,
    /// Dense eigenvalues at every size.
    Dense,
    /// Shifted sparse Cholesky at every size.
    SparseCholesky,
}

fn verify_settings(route: EigRoute) -> VerifySettings {
    let mut v = VerifySettings::default();
    match route {
        EigRoute::Auto => {}
        EigRoute::Dense => v.dense_threshold = usize::MAX,
        EigRoute::SparseCholesky => v.dense_threshold = 0,
    }
    v
}

/// A proved upper bound on `λ_max(m)` (roundoff accounted for), by the lmi crate's
/// independent checker applied to the constant matrix `m`.
pub fn proved_max_eig(m: &SparseMatrix, route: EigRoute) -> Result<f64, LmiError> {
    let mut pb = Problem::new();
    pb.negative_definite("matrix", Expr::constant(m), 0.0)?;
    let (reports, _) = lmi::verify_point(&pb, &[], &verify_settings(route));
    Ok(reports[0].max_eig_neg_form())
}

fn condition(name: &str, description: &str, m: &SparseMatrix, requested: f64, route: EigRoute) -> Result<Condition, LmiError> {
    let max_eig = proved_max_eig(m, route)?;
    Ok(Condition { name: name.into(), description: description.into(), max_eig, requested_margin: requested, satisfied: max_eig < 0.0 })
}

fn sym2(p: &DMatrix<f64>) -> SparseMatrix {
    SparseMatrix::from_dense(p)
}

/// The printed conditions "P' > 0", "Q > 0", "C1", "C2" at a certificate, rebuilt in f64.
fn delay_conditions(
    data: &Theorem2Data,
    p: &DMatrix<f64>,
    q: &SparseMatrix,
    r: f64,
    tau: f64,
    requested: f64,
    route: EigRoute,
) -> Result<Vec<Condition>, LmiError> {
    Ok(vec![
        condition("P' > 0", "-P' < 0 (2x2)", &sym2(p).scaled(-1.0), requested, route)?,
        condition("Q > 0", "-Q < 0 (2n x 2n)", &q.scaled(-1.0), requested, route)?,
        condition(
            "C1",
            "T(P') + Q + tau r S + (tau/r)(P'NKK'N'P')(x)(HBB'H) < 0, rebuilt without the Schur complement",
            &data.c1_matrix(p, q, r, tau),
            requested,
            route,
        )?,
        condition("C2", "tau r ((K'K)(x)(BB) + (K'KK'K)(x)(BLLB)) - Q < 0", &data.c2_matrix(q, r, tau), requested, route)?,
    ])
}

fn solver_info(sol: &lmi::Solution) -> SolverInfo {
    SolverInfo { status: sol.status.to_string(), iterations: sol.iterations, solve_time_s: sol.timings.setup + sol.timings.solve }
}

/// A scalar that is either given (a constant) or searched (a variable).
enum Param {
    Given(f64),
    Searched(lmi::Scalar),
}

impl Param {
    /// `value · C` as an expression.
    fn times(&self, c: &SparseMatrix) -> Expr {
        match self {
            Param::Given(v) => Expr::constant(c.scaled(*v)),
            Param::Searched(s) => s.times(c),
        }
    }
    fn value(&self, sol: &lmi::Solution) -> f64 {
        match self {
            Param::Given(v) => *v,
            Param::Searched(s) => sol.scalar(*s),
        }
    }
}

/// Checks Theorem 2 (C1–C3) for the gains at delay τ.
///
/// `kp`, `kv` are fixed; `r`, `ρ1` are used if given and searched otherwise (ρ2 does not
/// enter the sufficient form of C3: any ρ2 ≥ 0 works, the given one is used in the
/// rebuilt C3 matrix, 0 if absent). The SDP searches `P' ≻ 0`, `Q = τ r C2m + δI` (module
/// docs: no loss) and the missing scalars, maximizing the common margin `t` of every LMI
/// (`t ≤ CHECK_MARGIN_CAP`). The report lists the printed conditions rebuilt in f64 at the
/// returned point with their proved largest eigenvalues; `certified` needs the solver's
/// point to pass the lmi crate's check with margin [`CHECK_MIN_MARGIN`] AND every rebuilt
/// condition to have a negative largest eigenvalue.
pub fn check(graph: &Graph, gains: &Gains, tau: f64) -> Result<CheckReport, Theorem2Error> {
    check_with(graph, gains, tau, &SolverSettings::default(), EigRoute::Auto)
}

/// [`check`] with explicit solver settings and eigenvalue route.
pub fn check_with(
    graph: &Graph,
    gains: &Gains,
    tau: f64,
    settings: &SolverSettings,
    route: EigRoute,
) -> Result<CheckReport, Theorem2Error> {
    if !(tau.is_finite() && tau > 0.0) {
        return Err(Theorem2Error::BadTau(tau));
    }
    gains.validate()?;
    size_check(graph)?;
    let data = Theorem2Data::new(graph, gains.kp, gains.kv);
    let n = data.n;
    let phi_sq = gains.phi_sq_max_or_default();
    let rho2 = gains.rho2.unwrap_or(0.0);

    let mut pb = Problem::new();
    let p = pb.symmetric("P'", 2);
    let delta = pb.scalar("delta");
    let r = match gains.r {
        Some(v) => Param::Given(v),
        None => Param::Searched(pb.scalar("r")),
    };
    let rho1 = match gains.rho1 {
        Some(v) => Param::Given(v),
        None => Param::Searched(pb.scalar("rho1")),
    };
    let pe = p.expr();
    // Q = τ r C2m + δ I.
    let q = r.times(&data.c2m.scaled(tau)).add(&delta.times(SparseMatrix::identity(2 * n)))?;
    let top_left = Expr::sum(&[&data.t_expr(&pe)?, &q, &r.times(&data.s.scaled(tau))])?;
    let x = data.x_expr(&pe)?.scale(tau.sqrt());
    let minus_r = r.times(&SparseMatrix::identity(n)).neg();
    let c1 = Theorem2Data::c1_schur(&top_left, &x, &minus_r)?;
    let c2 = r.times(&data.c2m.scaled(tau)).sub(&q)?;
    // C3: [[ρ1 − τ r s, √(τs)(P'N)ᵀ], [√(τs) P'N, I₂]] ≻ 0.
    let one = SparseMatrix::identity(1);
    let c3_corner = rho1.times(&one).sub(&r.times(&one.scaled(tau * phi_sq)))?;
    let pn = pe.right_mul(small(2, 1, &[0.0, 1.0]))?.scale((tau * phi_sq).sqrt());
    let c3 = Expr::block(&[&[Some(&c3_corner), Some(&pn.transpose())], &[Some(&pn), Some(&Expr::identity(2))]])?;

    pb.lmi("P' > 0", pe.clone(), Definiteness::Positive, Margin::Common)?;
    pb.lmi("Q > 0", q, Definiteness::Positive, Margin::Common)?;
    pb.lmi("C1 (Schur form)", c1, Definiteness::Negative, Margin::Common)?;
    pb.lmi("C2", c2, Definiteness::Negative, Margin::Common)?;
    pb.lmi("C3 (Schur form, worst t)", c3, Definiteness::Positive, Margin::Common)?;
    pb.maximize_margin(CHECK_MARGIN_CAP, CHECK_MIN_MARGIN)?;
    let sol = pb.solve(settings)?;

    let mut notes = vec![format!(
        "Kp = {}, Kv = {} fixed; searched: P' (2x2), Q = tau r C2m + delta I (optimal form of Q, no loss){}{}",
        gains.kp,
        gains.kv,
        if gains.r.is_none() { ", r" } else { "" },
        if gains.rho1.is_none() { ", rho1" } else { "" },
    )];
    notes.push(format!(
        "C3 holds for all t iff rho1 > tau (r + |P'N|^2) sup|phi|^2 with sup|phi|^2 = {phi_sq}{}",
        if gains.phi_sq_max.is_none() { " (default)" } else { "" }
    ));
    if gains.rho2.is_none() {
        notes.push("rho2 not given: any rho2 >= 0 satisfies C3 equally; 0 is used in the rebuilt C3".into());
    }

    let has_point = !matches!(sol.verdict, Verdict::Infeasible | Verdict::Unbounded);
    if !has_point {
        notes.push(format!("Clarabel reported {} ; no point to evaluate", sol.status));
        return Ok(CheckReport {
            criterion: "theorem2".into(),
            title: "Theorem 2".into(),
            theorem: Some(2),
            covers: Some(COVERS.into()),
            certified: false,
            tau,
            conditions: vec![],
            certificate: Certificate::new(),
            solver: Some(solver_info(&sol)),
            notes,
        });
    }
    let pm = sol.symmetric(&p);
    let dv = sol.scalar(delta);
    let rv = r.value(&sol);
    let rho1v = rho1.value(&sol);
    let q_num = SparseMatrix::lin_comb(tau * rv, &data.c2m, dv, &SparseMatrix::identity(2 * n));
    let requested = CHECK_MIN_MARGIN;
    let mut conditions = delay_conditions(&data, &pm, &q_num, rv, tau, requested, route)?;
    conditions.push(condition(
        "C3",
        "-rho1 I - 2 rho2 (L(x)I2) + tau r Phi Phi' + tau Phi((N'P'P'N)(x)I)Phi' < 0 at |phi|^2 = sup",
        &data.c3_matrix(&pm, rv, rho1v, rho2, tau, phi_sq),
        requested,
        route,
    )?);
    let all_ok = conditions.iter().all(|c| c.satisfied);
    let certified = sol.certified() && all_ok;
    if !sol.certified() {
        notes.push(format!(
            "best common margin found t = {:.3e} (needs >= {:.0e}); verdict {} (Clarabel {})",
            sol.margin.unwrap_or(f64::NAN),
            CHECK_MIN_MARGIN,
            sol.verdict,
            sol.status
        ));
    }
    if sol.certified() && !all_ok {
        notes.push("the Schur-form LMIs passed but a rebuilt printed condition did not: not certified".into());
    }
    let pn2 = pn_norm_sq(&pm);
    let mut cert = Certificate::new()
        .matrix_entry("P'", &pm)
        .text_entry("Q_form", "Q = tau*r*C2m + delta*I")
        .scalar_entry("delta", dv)
        .scalar_entry("r", rv)
        .scalar_entry("rho1", rho1v)
        .scalar_entry("rho2", rho2)
        .scalar_entry("phi_sq_max", phi_sq)
        .scalar_entry("rho1_needed", tau * (rv + pn2) * phi_sq)
        .scalar_entry("common_margin", sol.margin);
    if n <= FULL_MATRIX_MAX_N {
        cert = cert.matrix_entry("Q", &q_num.to_dense());
    }
    Ok(CheckReport {
        criterion: "theorem2".into(),
        title: "Theorem 2".into(),
        theorem: Some(2),
        covers: Some(COVERS.into()),
        certified,
        tau,
        conditions,
        certificate: cert,
        solver: Some(solver_info(&sol)),
        notes,
    })
}

/// `‖P'N‖² = p12² + p22²` (`N = [0; 1]`), what C3 asks of ρ1 beyond `r`.
pub fn pn_norm_sq(p: &DMatrix<f64>) -> f64 {
    p[(0, 1)].powi(2) + p[(1, 1)].powi(2)
}

/// Settings of the maximum-delay computations.
#[derive(Clone, Debug)]
pub struct MaxDelayOptions {
    /// Margin ε of every LMI (`F ⪯ −εI`, `P' ⪰ εI`, `δ ≥ ε`).
    pub margin: f64,
    /// Settings of the solver and of the `lmi` crate's independent check.
    pub solver: SolverSettings,
    /// Route of the independent check of the rebuilt conditions.
    pub route: EigRoute,
    /// How [`feasible_at`] (and so [`bisect_max_delay`]) poses Q.
    pub q_form: QForm,
}

/// How the fixed-τ feasibility problem poses Q.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QForm {
    /// A free symmetric 2n×2n Q, exactly as printed: the most independent second route for
    /// [`max_delay`], but a dense block of variables that fills the aggregate sparsity
    /// pattern Clarabel's chordal decomposition needs (slow from n ≈ 20).
    Free,
    /// `Q = τ r C2m + δI` with a scalar δ ≥ ε: no loss (C1 grows with Q and C2 only asks
    /// `Q ≻ τ r C2m`, module docs), and sparse.
    Eliminated,
}

impl Default for MaxDelayOptions {
    fn default() -> Self {
        MaxDelayOptions { margin: FIXED_MARGIN, solver: SolverSettings::default(), route: EigRoute::Auto, q_form: QForm::Free }
    }
}

/// The largest delay Theorem 2 (C1–C2) certifies for given `Kp`, `Kv`, and its certificate.
#[derive(Clone, Debug)]
pub struct Theorem2MaxDelay {
    /// The certified delay τ* (verified by the rebuilt conditions), `None` if none.
    pub tau: Option<f64>,
    /// The SDP's optimum `γ* = 1/τ²` (before any back-off, see `notes`).
    pub gamma: Option<f64>,
    /// Certificate at τ*: `P'`, `Q = C2m + δI` (τ r = 1), `r = 1/τ*`.
    pub p_prime: Option<DMatrix<f64>>,
    /// `δ` of `Q = C2m + δI` at the SDP's point (`None` when the SDP gave no usable point).
    pub delta: Option<f64>,
    /// `r = 1/τ*` (`None` when no delay is certified).
    pub r: Option<f64>,
    /// What C3 then asks of ρ1 at `r = 1/τ*`: `ρ1 > τ*(r + ‖P'N‖²) sup‖φ‖² = (1 + τ*‖P'N‖²) s`,
    /// for `s = sup‖φ‖²` = `phi_sq_max`.
    pub rho1_needed: Option<f64>,
    /// `s = sup_t ‖φ(t)‖²` used for `rho1_needed`.
    pub phi_sq_max: f64,
    /// The printed conditions "P' > 0", "Q > 0", "C1", "C2" rebuilt at τ*.
    pub conditions: Vec<Condition>,
    /// A delay was certified: `tau` is `Some` and every rebuilt condition holds there.
    pub certified: bool,
    /// Clarabel's status, iterations and time for the one SDP.
    pub solver: SolverInfo,
    /// The `lmi` crate's verdict on the SDP's point (the rebuilt conditions decide `certified`).
    pub verdict: String,
    /// The SDP's timings, from the `lmi` crate.
    pub timings: lmi::Timings,
    /// Seconds spent on the independent rebuild-and-check at τ*.
    pub verify_time_s: f64,
    /// Plain-language remarks: infeasibility, back-off of τ, what C3 then needs.
    pub notes: Vec<String>,
}

impl Theorem2MaxDelay {
    /// `ρ1` that C3 needs if the certificate is rescaled to a given `r` (scaling invariance:
    /// `(P', Q, r) → α(P', Q, r)`, α = r τ*): `τ*(r + α²‖P'N‖²) s`.
    pub fn rho1_needed_at(&self, r: f64) -> Option<f64> {
        let (tau, p) = (self.tau?, self.p_prime.as_ref()?);
        let alpha = r * tau;
        let pn2 = pn_norm_sq(p);
        Some(tau * (r + alpha * alpha * pn2) * self.phi_sq_max)
    }
}

/// Largest τ certified by C1–C2 as ONE SDP (docs/derivations.md#theorem-2-largest-certified-delay-as-one-sdp).
///
/// By the scaling invariance fix `r = 1/τ`; then τ r = 1, `Q = C2m + δI` is optimal, and the
/// congruence `diag(I, τ^{-1/2} I)` of the Schur form of C1 gives
/// `[[T(P') + C2m + δI + S, X], [Xᵀ, −γ I]] ⪯ −εI`, `γ = 1/τ²`, linear in `(P', δ, γ)`.
/// Minimize γ subject to that, `P' ⪰ εI`, `δ ≥ ε`; τ* = 1/√γ*. The result is then verified
/// independently at τ*: C1 (without Schur complement), C2, P' > 0, Q > 0 are rebuilt in f64 at
/// `(P', C2m + δI, r = 1/τ*)` and their largest eigenvalues proved. If that check fails at τ*
/// (the solver's point is only accurate to its tolerances), τ is backed off by relative steps
/// of 1e-6 … 1e-2 with the same certificate (every τ term of C1 is PSD, so C1 only improves)
/// and the first τ that verifies is reported, with a note.
pub fn max_delay(graph: &Graph, kp: f64, kv: f64, phi_sq_max: f64, opts: &MaxDelayOptions) -> Result<Theorem2MaxDelay, Theorem2Error> {
    Gains::pd(kp, kv).validate()?;
    size_check(graph)?;
    let data = Theorem2Data::new(graph, kp, kv);
    let n = data.n;
    let eps = opts.margin;
    let mut pb = Problem::new();
    let p = pb.symmetric("P'", 2);
    let delta = pb.scalar("delta");
    let gamma = pb.scalar("gamma");
    let pe = p.expr();
    let top_left = Expr::sum(&[
        &data.t_expr(&pe)?,
        &Expr::constant(SparseMatrix::lin_comb(1.0, &data.c2m, 1.0, &data.s)),
        &delta.times(SparseMatrix::identity(2 * n)),
    ])?;
    let x = data.x_expr(&pe)?;
    let corner = gamma.times(SparseMatrix::identity(n)).neg();
    let c1 = Theorem2Data::c1_schur(&top_left, &x, &corner)?;
    pb.negative_definite("C1 (Schur form, r = 1/tau, congruence diag(I, tau^-1/2 I))", c1, eps)?;
    pb.positive_definite("P' > 0", pe, eps)?;
    pb.bound("delta >= eps (C2, Q > 0)", delta.expr(), lmi::Relation::Ge, eps)?;
    pb.minimize(gamma.expr())?;
    let sol = pb.solve(&opts.solver)?;
    let solver = solver_info(&sol);
    let mut notes = Vec::new();
    let phi_sq = phi_sq_max;
    let mut out = Theorem2MaxDelay {
        tau: None,
        gamma: None,
        p_prime: None,
        delta: None,
        r: None,
        rho1_needed: None,
        phi_sq_max: phi_sq,
        conditions: vec![],
        certified: false,
        solver,
        verdict: sol.verdict.to_string(),
        timings: sol.timings,
        verify_time_s: 0.0,
        notes: vec![],
    };
    if matches!(sol.verdict, Verdict::Infeasible | Verdict::Unbounded) {
        let farkas = sol.infeasibility.as_ref().map(|c| c.verified).unwrap_or(false);
        notes.push(format!(
            "Theorem 2 certifies no tau > 0 for Kp = {kp}, Kv = {kv}: the SDP is infeasible for every gamma (Clarabel {}, Farkas certificate {})",
            sol.status,
            if farkas { "verified" } else { "not verified" }
        ));
        out.notes = notes;
        return Ok(out);
    }
    let g = sol.scalar(gamma);
    let pm = sol.symmetric(&p);
    let dv = sol.scalar(delta);
    out.gamma = Some(g);
    if !(g.is_finite() && g > 0.0) {
        notes.push(format!("the SDP returned gamma = {g}: no delay derived"));
        out.notes = notes;
        return Ok(out);
    }
    if !sol.certified() {
        notes.push(format!(
            "the SDP point's own LMIs missed their margin in the lmi crate's check (verdict {}, Clarabel {}); the printed conditions rebuilt at tau* below decide",
            sol.verdict, sol.status
        ));
    }
    let q = SparseMatrix::lin_comb(1.0, &data.c2m, dv, &SparseMatrix::identity(2 * n));
    let tau_opt = 1.0 / g.sqrt();
    let t0 = std::time::Instant::now();
    let mut conditions = vec![];
    let mut certified_tau = None;
    for backoff in [0.0, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2] {
        let tau = tau_opt * (1.0 - backoff);
        conditions = delay_conditions(&data, &pm, &q, 1.0 / tau, tau, eps, opts.route)?;
        if conditions.iter().all(|c| c.satisfied) {
            certified_tau = Some(tau);
            if backoff > 0.0 {
                notes.push(format!(
                    "the rebuilt conditions failed at the SDP's tau = {tau_opt:.9}; the same certificate verifies at tau = {tau:.9} (backed off by {backoff:e} relative)"
                ));
            }
            break;
        }
    }
    out.verify_time_s = t0.elapsed().as_secs_f64();
    if certified_tau.is_none() {
        notes.push(format!(
            "the rebuilt conditions fail at tau = {tau_opt:.6} and down to 1% below it: no certified delay (Clarabel {})",
            sol.status
        ));
    }
    if let Some(tau) = certified_tau {
        let pn2 = pn_norm_sq(&pm);
        out.rho1_needed = Some((1.0 + tau * pn2) * phi_sq);
        out.r = Some(1.0 / tau);
        notes.push(format!(
            "C3 then needs rho1 > tau (r + |P'N|^2) sup|phi|^2 = {:.6} at r = 1/tau (sup|phi|^2 = {phi_sq}); rho2 >= 0 is free",
            (1.0 + tau * pn2) * phi_sq
        ));
    }
    out.tau = certified_tau;
    out.certified = certified_tau.is_some();
    out.p_prime = Some(pm);
    out.delta = Some(dv);
    out.conditions = conditions;
    out.notes = notes;
    Ok(out)
}

/// Outcome of one fixed-τ feasibility solve of C1–C2.
#[derive(Clone, Debug)]
pub struct Feasibility {
    /// The delay τ tried (s).
    pub tau: f64,
    /// The solver's point passed the lmi crate's check AND the rebuilt printed conditions.
    pub feasible: bool,
    /// Clarabel's termination status.
    pub status: String,
    /// Clarabel's setup and solve time, in seconds.
    pub solve_time_s: f64,
}

/// Feasibility of C1–C2 at τ, posed as printed (the second route for [`max_delay`]): `r = 1`
/// (no loss by the scaling invariance), `P'` and `Q`, the 3n Schur form
/// `[[T + Q + τS, √τ X], [√τ Xᵀ, −I]] ⪯ −εI`, `τ C2m − Q ⪯ −εI`, `P' ⪰ εI`, `Q ⪰ εI`.
/// With [`QForm::Free`] Q is a free symmetric 2n×2n matrix (no elimination); with
/// [`QForm::Eliminated`] `Q = τ C2m + δI`, δ ≥ ε, so C2 and `Q ≻ 0` hold by construction.
pub fn feasible_at(graph: &Graph, kp: f64, kv: f64, tau: f64, opts: &MaxDelayOptions) -> Result<Feasibility, Theorem2Error> {
    if !(tau.is_finite() && tau > 0.0) {
        return Err(Theorem2Error::BadTau(tau));
    }
    let data = Theorem2Data::new(graph, kp, kv);
    let n = data.n;
    let eps = opts.margin;
    let mut pb = Problem::new();
    let p = pb.symmetric("P'", 2);
    let pe = p.expr();
    enum QVar {
        Free(lmi::SymMatrixVar),
        Eliminated(lmi::Scalar),
    }
    let q_var = match opts.q_form {
        QForm::Free => QVar::Free(pb.symmetric("Q", 2 * n)),
        QForm::Eliminated => QVar::Eliminated(pb.scalar("delta")),
    };
    let qe = match &q_var {
        QVar::Free(qv) => qv.expr(),
        QVar::Eliminated(delta) => Expr::sum(&[&Expr::constant(data.c2m.scaled(tau)), &delta.times(SparseMatrix::identity(2 * n))])?,
    };
    let top_left = Expr::sum(&[&data.t_expr(&pe)?, &qe, &Expr::constant(data.s.scaled(tau))])?;
    let x = data.x_expr(&pe)?.scale(tau.sqrt());
    let c1 = Theorem2Data::c1_schur(&top_left, &x, &Expr::identity(n).neg())?;
    pb.negative_definite("C1 (Schur form, r = 1)", c1, eps)?;
    match &q_var {
        QVar::Free(_) => {
            pb.negative_definite("C2", Expr::constant(data.c2m.scaled(tau)).sub(&qe)?, eps)?;
            pb.positive_definite("Q > 0", qe, eps)?;
        }
        QVar::Eliminated(delta) => {
            pb.bound("delta >= eps (C2, Q > 0)", delta.expr(), lmi::Relation::Ge, eps)?;
        }
    }
    pb.positive_definite("P' > 0", pe, eps)?;
    let sol = pb.solve(&opts.solver)?;
    let mut feasible = sol.certified();
    if feasible {
        let q = match &q_var {
            QVar::Free(qv) => SparseMatrix::from_dense(&sol.symmetric(qv)),
            QVar::Eliminated(delta) => SparseMatrix::lin_comb(tau, &data.c2m, sol.scalar(*delta), &SparseMatrix::identity(2 * n)),
        };
        let conds = delay_conditions(&data, &sol.symmetric(&p), &q, 1.0, tau, eps, opts.route)?;
        feasible = conds.iter().all(|c| c.satisfied);
    }
    Ok(Feasibility { tau, feasible, status: sol.status.to_string(), solve_time_s: sol.timings.setup + sol.timings.solve })
}

/// Result of [`bisect_max_delay`].
#[derive(Clone, Debug)]
pub struct Theorem2Bisection {
    /// Largest τ found feasible (`None`: not even `TAU_MIN`).
    pub tau: Option<f64>,
    /// Smallest τ found infeasible above it.
    pub tau_infeasible: Option<f64>,
    /// Number of calls of [`feasible_at`].
    pub solves: usize,
}

/// Smallest delay the bisection tries.
pub const TAU_MIN: f64 = 1e-6;

/// Largest τ certified by C1–C2 by bisection on [`feasible_at`], to relative tolerance
/// `rel_tol`.
///
/// Why bisection is valid: with r fixed (no loss: C1–C2 are invariant under
/// `(P', Q, r) → α(P', Q, r)`), every τ-dependent term of C1 and C2 (`τ r S`,
/// `(τ/r)XXᵀ`, `τ r C2m`) is positive semidefinite, so a point `(P', Q)` feasible at τ2 is
/// feasible, with the same margins, at every τ1 < τ2: the feasible set of τ is an interval.
pub fn bisect_max_delay(graph: &Graph, kp: f64, kv: f64, rel_tol: f64, opts: &MaxDelayOptions) -> Result<Theorem2Bisection, Theorem2Error> {
    if !(rel_tol > 0.0 && rel_tol < 1.0) {
        return Err(Theorem2Error::BadTolerance(rel_tol));
    }
    let mut solves = 0;
    let mut feas = |tau: f64| -> Result<bool, Theorem2Error> {
        solves += 1;
        Ok(feasible_at(graph, kp, kv, tau, opts)?.feasible)
    };
    let (mut lo, mut hi) = (None::<f64>, None::<f64>);
    let mut tau = 0.1;
    if feas(tau)? {
        lo = Some(tau);
        while hi.is_none() && tau < 1e3 {
            tau *= 2.0;
            if feas(tau)? {
                lo = Some(tau)
            } else {
                hi = Some(tau)
            }
        }
    } else {
        hi = Some(tau);
        while lo.is_none() && tau > TAU_MIN {
            tau = (tau / 4.0).max(TAU_MIN);
            if feas(tau)? {
                lo = Some(tau)
            } else {
                hi = Some(tau)
            }
        }
    }
    if let (Some(l), Some(h)) = (lo, hi) {
        let b = crate::search::bisect_between(l, h, |l, h| h - l <= rel_tol * l, &mut feas)?;
        lo = Some(b.pass);
        hi = Some(b.fail);
    }
    Ok(Theorem2Bisection { tau: lo, tau_infeasible: hi, solves })
}
