//! Bessel–Legendre Lyapunov–Krasovskii certificates for `ẋ = A x + A_d x(t − h)`
//! (Seuret & Gouaisbaut, "Hierarchy of LMI conditions for the stability analysis of time-delay
//! systems", Systems & Control Letters 81, 2015). Order 0 is the Jensen-based criterion, order 1
//! the Wirtinger-based one (Seuret & Gouaisbaut, Automatica 49, 2013); the certified delay grows
//! with the order towards the exact delay margin ([`crate::delay::exact_delay_margin`]).
//!
//! # Derivation (order `N ≥ 0`, state dimension `n`)
//!
//! *Legendre polynomials shifted to `[−h, 0]`*: `L_k(θ) = P_k(2(θ + h)/h − 1)`, orthogonal with
//! `∫_{−h}^0 L_j L_k dθ = h/(2k+1) δ_jk`, `L_k(0) = 1`, `L_k(−h) = (−1)^k`, and
//! `L_k' = (2/h) Σ_{j<k, k−j odd} (2j+1) L_j`.
//!
//! *Vectors*: `Ω_k = (1/h) ∫_{−h}^0 L_k(θ) x(t+θ) dθ` (averages, same units as `x`);
//! `ζ = [x(t); x(t−h); Ω_0; …; Ω_{N−1}]` (`(N+2)n` entries);
//! `z = [x(t); hΩ_0; …; hΩ_{N−1}]` (`(N+1)n` entries), so `z = G ζ` with
//! `G = diag(I, hI, …, hI)` acting on the blocks `x(t), Ω_0, …` of `ζ` (the `x(t−h)` block has
//! zero columns).
//!
//! *Derivatives*: `d/dt (hΩ_k) = d/dt ∫_{t−h}^t L_k(s − t) x(s) ds
//! = x(t) − (−1)^k x(t−h) − ∫_{−h}^0 L_k'(θ) x(t+θ) dθ = Ê_k ζ` with
//! `Ê_k ζ = x(t) − (−1)^k x(t−h) − 2 Σ_{j<k, k−j odd} (2j+1) Ω_j`.
//! Integrating by parts, `∫_{−h}^0 L_k(θ) ẋ(t+θ) dθ = Ê_k ζ` as well. With
//! `F_0 ζ = A x(t) + A_d x(t−h) = ẋ(t)`, `ż = F ζ`, `F = [F_0; Ê_0; …; Ê_{N−1}]`.
//!
//! *Functional*: `V = zᵀ P z + ∫_{t−h}^t xᵀ S x ds + h ∫_{−h}^0 ∫_{t+θ}^t ẋᵀ R ẋ ds dθ`,
//! `P` symmetric `(N+1)n`, `S, R ≻ 0` of side `n`. Along solutions
//! `V̇ = 2 zᵀ P ż + xᵀ S x − x(t−h)ᵀ S x(t−h) + h² ẋᵀ R ẋ − h ∫_{t−h}^t ẋᵀ R ẋ`.
//!
//! *Bessel–Legendre inequality* (Bessel's inequality for the orthogonal family `L_0..L_N` in the
//! `R`-weighted `L²` space): `h ∫_{−h}^0 ẋᵀ R ẋ ≥ Σ_{k=0}^{N} (2k+1) (Ê_k ζ)ᵀ R (Ê_k ζ)`.
//! Hence `V̇ ≤ ζᵀ Φ_N(h) ζ` with
//!
//! `Φ_N(h) = He(Gᵀ P F) + e_xᵀ S e_x − e_hᵀ S e_h + h² F_0ᵀ R F_0 − Σ_{k=0}^{N} (2k+1) Ê_kᵀ R Ê_k`,
//!
//! (`e_x ζ = x(t)`, `e_h ζ = x(t−h)`), of side `(N+2)n`, affine in `(P, S, R)` for fixed `h`.
//!
//! *Positivity (relaxed)*: Bessel's inequality of order `N−1` on the `S` term gives
//! `∫ xᵀ S x ≥ Σ_{k<N} ((2k+1)/h) (hΩ_k)ᵀ S (hΩ_k)`, so `V ≥ zᵀ (P + diag(0, S, 3S, …, (2N−1)S)/h) z`
//! (the `R` term is nonnegative). The functional is positive definite when
//! `P + diag(0, S, 3S, …, (2N−1)S)/h ≻ 0`; `P ≻ 0` itself is not required.
//!
//! *The LMI* solved at a given `h` ([`bessel_legendre_problem`]): with a margin `ε > 0`,
//! `Φ_N(h) ⪯ −εI`, `P + diag(0, S, …)/h ⪰ εI`, `S ⪰ εI`, `R ⪰ εI`. All four are homogeneous in
//! `(P, S, R)`, so every `ε > 0` defines the same feasible set of directions: `ε` only fixes the
//! scale of the returned certificate (and makes infeasibility certificates well scaled). A
//! certificate is a point the `lmi` crate's independent check accepted (each matrix rebuilt
//! from the expression, definiteness with margin `ε` proved by eigenvalues or Cholesky).
//!
//! # Low-rank delayed term
//! When `A_d = B_d C` (`B_d` n×m, `C` m×n, `m < n`; e.g. the tracking loop, where only the `m`
//! informed vehicles see the delayed target, [`LkfSystem::tracking`]), write
//! `ẋ = A x + B_d y(t−h)`, `y = C x`, and put only `y`'s history in the functional:
//! `Ω_k = (1/h) ∫ L_k(θ) y(t+θ) dθ` (m entries), `ζ = [x(t); y(t−h); Ω_0; …; Ω_{N−1}]`,
//! `z = [x(t); hΩ_0; …]`, `V = zᵀPz + ∫ yᵀSy + h ∫∫ ẏᵀRẏ` with `S, R` of side `m`. Every step
//! above goes through with `x` replaced by `y` in the integral terms: `Ê_k ζ = C x(t) −
//! (−1)^k y(t−h) − 2 Σ_{j<k, k−j odd} (2j+1) Ω_j`, `ẏ = C F_0 ζ`, `F_0 = [A, B_d, 0, …]`, and
//! `Φ_N(h) = He(GᵀPF) + (Ce_x)ᵀS(Ce_x) − e_hᵀSe_h + h² (CF_0)ᵀR(CF_0) − Σ_{k=0}^{N} (2k+1)
//! Ê_kᵀRÊ_k`, positivity `P + diag(0_n, S, 3S, …)/h ≻ 0`. `V ≥ ε|x(t)|²` and `V̇ ≤ −ε|ζ|² ≤
//! −ε|x(t)|²` are what the Lyapunov–Krasovskii theorem needs, so the certificate is a proof for the
//! system `ẋ = A x + (B_d C) x(t−h)`. `C = I`, `B_d = A_d` ([`LkfSystem::full`]) is the plain
//! hierarchy above. The LMI side drops from `(N+2)n` to `n + (N+1)m`, the unknowns from
//! `O((N+1)²n²)` to `O((n+Nm)²)`; Clarabel's work grows with the cube of the PSD block's triangle
//! size, so this is what makes larger teams tractable. The reduced functional is a special case of
//! the full one up to the choice of `Ω`, so it can certify less at a given order; measured on the
//! tracking loop in docs/lkf.md.
//!
//! # Maximum certified delay
//! [`max_certified_delay`] bisects on `h ∈ [lo, hi]`, `hi` the exact delay margin (no
//! Lyapunov–Krasovskii certificate of the nominal system can exceed it); it first tries
//! `hi (1 − rel_tol)`, which high orders usually pass (one solve then decides). Bisection assumes the
//! certified set is an interval `(0, h_N]` below `hi`; this is not guaranteed for LKF criteria in
//! general, so the reported value is only ever the last `h` that actually passed verification
//! (never a bracket end that was not checked), and every tested `h` is kept in the result.

use std::time::Instant;

use lmi::{LmiError, Problem, Solution, SolverSettings, SparseMatrix, SymMatrixVar, Verdict};
use nalgebra::DMatrix;

use crate::delay::{DelayError, DelayMargin, DelaySystem};
use crate::lkf::{Balancing, TimeScale};

/// Why a Bessel–Legendre computation could not be carried out (a "not certified" outcome is
/// not an error).
#[derive(Debug, thiserror::Error)]
pub enum LkfError {
    /// The delay `h` is not finite and positive.
    #[error("delay h = {0} must be finite and > 0")]
    InvalidDelay(f64),
    /// The LMI margin `ε` ([`LkfSettings::margin`]) is not finite and positive.
    #[error("LKF margin {0} must be finite and > 0")]
    InvalidMargin(f64),
    /// The bisection's relative tolerance ([`LkfSettings::rel_tol`]) is outside `(0, 0.5)`.
    #[error("relative tolerance {0} must be in (0, 0.5)")]
    InvalidTolerance(f64),
    /// The bisection bracket is not `0 ≤ lo < hi < ∞`.
    #[error("bisection bracket [{lo}, {hi}] is not a valid 0 <= lo < hi < inf")]
    InvalidBracket {
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
    },
    /// The factors of `A_d = B_d C` do not have the shapes `n×n`, `n×m`, `m×n` with `n, m ≥ 1`.
    #[error("factored delayed term: A is {a:?}, Bd {bd:?}, C {c:?}; need n x n, n x m, m x n with n, m >= 1")]
    FactorShapes {
        /// `(rows, cols)` of `A`.
        a: (usize, usize),
        /// `(rows, cols)` of `B_d`.
        bd: (usize, usize),
        /// `(rows, cols)` of `C`.
        c: (usize, usize),
    },
    /// `A`, `B_d` or `C` has a non-finite entry.
    #[error("the factored system has a non-finite entry")]
    NonFinite,
    /// The `lmi` crate could not build or solve the problem.
    #[error("building the Bessel-Legendre LMI: {0}")]
    Lmi(#[from] LmiError),
    /// The fleet is larger than [`TRACKING_MAX_N`], refused before any LMI is built.
    #[error(
        "n = {n} vehicles exceeds the limit {limit}: the functional's P is a full (2n + N m)-sided variable block, so \
         Clarabel's KKT system grows like the cube of its triangle (measured on a path with 3 informed: n = 10 took \
         7.5 s of CPU for orders 0..3, n = 20 did not finish in 150 s, n = 300 ran out of memory); use the exact \
         margin and theorem2 (margin --methods exact,theorem2; design --criterion theorem2)"
    )]
    TooLarge {
        /// The vehicle count.
        n: usize,
        /// The largest count accepted.
        limit: usize,
    },
    /// The exact delay margin, the bisection's upper bracket, could not be computed.
    #[error("exact delay margin (the bisection's upper bracket): {0}")]
    Delay(#[from] DelayError),
}

/// Most vehicles [`LkfSystem::tracking`] accepts (see [`LkfError::TooLarge`]): refused before any
/// LMI is built.
pub const TRACKING_MAX_N: usize = 12;

/// Settings of the certificate and of the bisection.
#[derive(Clone, Debug)]
pub struct LkfSettings {
    /// The margin `ε` of every LMI (module docs: a scale, since the LMIs are homogeneous).
    pub margin: f64,
    /// Bisection stops when `hi − lo ≤ rel_tol · hi`.
    pub rel_tol: f64,
    /// Upper bracket when the system is stable for every delay (no finite exact margin).
    pub h_cap: f64,
    /// Solve the LMI on the balanced system (`crate::lkf::balance`) and map the certificate back
    /// to the user's data, where it is re-verified; `false` solves the user's data directly.
    pub balance: bool,
    /// The balanced system's time unit ([`TimeScale`]).
    pub time_scale: TimeScale,
    /// The interior-point solver's settings and the tolerances of the independent check.
    pub solver: SolverSettings,
}

impl Default for LkfSettings {
    fn default() -> Self {
        LkfSettings {
            margin: 1.0,
            rel_tol: 1e-4,
            h_cap: 1e3,
            balance: true,
            time_scale: TimeScale::Delay,
            solver: SolverSettings::default(),
        }
    }
}

impl LkfSettings {
    pub(crate) fn validate(&self) -> Result<(), LkfError> {
        if !(self.margin.is_finite() && self.margin > 0.0) {
            return Err(LkfError::InvalidMargin(self.margin));
        }
        if !(self.rel_tol > 0.0 && self.rel_tol < 0.5) {
            return Err(LkfError::InvalidTolerance(self.rel_tol));
        }
        if !(self.h_cap.is_finite() && self.h_cap > 0.0) {
            return Err(LkfError::InvalidBracket { lo: 0.0, hi: self.h_cap });
        }
        Ok(())
    }
}

/// The unknowns of the order-`N` LMI.
#[derive(Clone, Debug)]
pub struct BesselLegendreVars {
    /// `(n+Nm) × (n+Nm)`.
    pub p: SymMatrixVar,
    pub s: SymMatrixVar,
    pub r: SymMatrixVar,
}

/// `ẋ = A x + B_d y(t − h)`, `y = C x`: the delay system `ẋ = A x + A_d x(t − h)` with a
/// factored delayed term `A_d = B_d C` (`B_d` n×m, `C` m×n). The functional then uses only
/// the delayed output's history (module docs, "Low-rank delayed term"), so the LMI has side
/// `n + (N+1)m` instead of `(N+2)n`. `C = I`, `B_d = A_d` is the plain hierarchy.
#[derive(Clone, Debug, PartialEq)]
pub struct LkfSystem {
    /// `A` (n×n), the undelayed state matrix.
    pub a: DMatrix<f64>,
    /// `B_d` (n×m), the input of the delayed output.
    pub bd: DMatrix<f64>,
    /// `C` (m×n), the delayed output `y = C x`.
    pub c: DMatrix<f64>,
}

impl LkfSystem {
    /// `B_d = A_d`, `C = I`: the functional on the full state's history.
    pub fn full(system: &DelaySystem) -> LkfSystem {
        let n = system.dim();
        LkfSystem { a: system.a.clone(), bd: system.ad.clone(), c: DMatrix::identity(n, n) }
    }

    /// Checks the shapes (`A` n×n, `B_d` n×m, `C` m×n, `m ≥ 1`) and finiteness.
    pub fn factored(a: DMatrix<f64>, bd: DMatrix<f64>, c: DMatrix<f64>) -> Result<LkfSystem, LkfError> {
        let n = a.nrows();
        let m = c.nrows();
        if n == 0 || a.ncols() != n || bd.nrows() != n || bd.ncols() != m || c.ncols() != n || m == 0 {
            return Err(LkfError::FactorShapes { a: (a.nrows(), a.ncols()), bd: (bd.nrows(), bd.ncols()), c: (c.nrows(), c.ncols()) });
        }
        if a.iter().chain(bd.iter()).chain(c.iter()).any(|v| !v.is_finite()) {
            return Err(LkfError::NonFinite);
        }
        Ok(LkfSystem { a, bd, c })
    }

    /// The nominal tracking loop `Ė = A0 E + A1 E(t − τ)` (paper (31)/(33), `W̃ = 0`, the full
    /// `2n` state, [`crate::delay::tracking_delay_system`]) with the exact factorization
    /// `A1 = −NK⊗B = B_d C`, `B_d = −N⊗S_Iᵀ` (2n×m), `C = K⊗(diag(b_I) S_I)` (m×2n), `S_I` the
    /// rows of the `m` informed vehicles (`b_i > 0`). The products `−Kp b_i`, `−Kv b_i` are the
    /// same floating-point numbers as in `A1`, so `B_d C = A1` exactly.
    pub fn tracking(graph: &crate::Graph, kp: f64, kv: f64) -> Result<LkfSystem, LkfError> {
        let n = graph.n();
        if n > TRACKING_MAX_N {
            return Err(LkfError::TooLarge { n, limit: TRACKING_MAX_N });
        }
        let full = crate::delay::tracking_delay_system(graph, kp, kv)?;
        let b = graph.informed();
        let informed: Vec<usize> = (0..n).filter(|&i| b[i] > 0.0).collect();
        let m = informed.len();
        let mut bd = DMatrix::zeros(2 * n, m);
        let mut c = DMatrix::zeros(m, 2 * n);
        for (r, &i) in informed.iter().enumerate() {
            bd[(n + i, r)] = -1.0;
            c[(r, i)] = kp * b[i];
            c[(r, n + i)] = kv * b[i];
        }
        let sys = LkfSystem::factored(full.a, bd, c)?;
        debug_assert_eq!(sys.delay_system().ok().map(|d| d.ad), Some(full.ad));
        Ok(sys)
    }

    /// The nominal tracking loop with integral action (docs/robustness.md#integral-action):
    /// state `[E_p; E_v; Z]` (3n), `ż_i = s_i`, `ė_v,i = −s_i − K_i z_i` with the PD consensus
    /// signal `s = Kp L E_p + Kv L E_v + y(t − τ)` and the same delayed output `y` as
    /// [`LkfSystem::tracking`]: its `B_d` gains a `+1` in each informed vehicle's `ż` row.
    pub fn tracking_with_integral(graph: &crate::Graph, kp: f64, kv: f64, ki: f64) -> Result<LkfSystem, LkfError> {
        let pd = LkfSystem::tracking(graph, kp, kv)?;
        if !(ki.is_finite() && ki >= 0.0) {
            return Err(LkfError::NonFinite);
        }
        let (a, bd, c) = append_integrator(&pd.a, &pd.bd, &pd.c, graph.n(), ki);
        LkfSystem::factored(a, bd, c)
    }

    /// State dimension `n`.
    pub fn dim(&self) -> usize {
        self.a.nrows()
    }
    /// Delayed-output dimension `m`.
    pub fn delayed_dim(&self) -> usize {
        self.c.nrows()
    }
    /// `ẋ = A x + (B_d C) x(t − h)`.
    pub fn delay_system(&self) -> Result<DelaySystem, LkfError> {
        Ok(DelaySystem::new(self.a.clone(), &self.bd * &self.c)?)
    }
}

/// `(A, B_d, C)` of a loop whose first `2n` states are `[E_p; E_v]`, with `n` integrator states
/// appended last: `ż_i = s_i`, the PD consensus signal (minus the feedback part of `ė_v,i`'s
/// row, delayed term included), and `ė_v,i −= K_i z_i` (docs/robustness.md#integral-action).
/// Shared by the nominal loop and the adaptive loop's axes, whose further states (`Ŵ`) the
/// integrator does not read.
pub(crate) fn append_integrator(
    a: &DMatrix<f64>,
    bd: &DMatrix<f64>,
    c: &DMatrix<f64>,
    n: usize,
    ki: f64,
) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let (nx, m) = (a.nrows(), c.nrows());
    let mut a_z = grow(a, nx + n, nx + n);
    let mut bd_z = grow(bd, nx + n, m);
    for i in 0..n {
        for j in 0..2 * n {
            a_z[(nx + i, j)] = -a[(n + i, j)];
        }
        a_z[(n + i, nx + i)] = -ki;
        for r in 0..m {
            bd_z[(nx + i, r)] = -bd[(n + i, r)];
        }
    }
    (a_z, bd_z, grow(c, m, nx + n))
}

/// `m` padded with zeros to `rows × cols`.
pub(crate) fn grow(m: &DMatrix<f64>, rows: usize, cols: usize) -> DMatrix<f64> {
    let mut out = DMatrix::zeros(rows, cols);
    out.view_mut((0, 0), (m.nrows(), m.ncols())).copy_from(m);
    out
}

/// `rows × cols` selector with the dense blocks `m` placed at `(row, col)` offsets.
fn place(rows: usize, cols: usize, blocks: &[(usize, usize, &DMatrix<f64>)]) -> SparseMatrix {
    let mut t = Vec::new();
    for &(r0, c0, m) in blocks {
        for i in 0..m.nrows() {
            for j in 0..m.ncols() {
                if m[(i, j)] != 0.0 {
                    t.push((r0 + i, c0 + j, m[(i, j)]));
                }
            }
        }
    }
    SparseMatrix::from_triplets(rows, cols, t)
}

/// The coefficients `c_j` of `Ê_k ζ = y(t) − (−1)^k y(t−h) + Σ_j c_j Ω_j`:
/// `c_j = −2(2j+1)` for `j < k` with `k − j` odd (module docs).
pub fn legendre_derivative_coefficients(k: usize) -> Vec<(usize, f64)> {
    (0..k).filter(|j| (k - j) % 2 == 1).map(|j| (j, -2.0 * (2 * j + 1) as f64)).collect()
}

/// The selector matrices of the order-`N` LMI at delay `h` (module docs), on
/// `ζ = [x; y(t−h); Ω_0; …; Ω_{N−1}]` (`n + (N+1)m` entries; `y = x`, `m = n` for
/// [`LkfSystem::full`]).
pub struct Selectors {
    /// `G`: `(n+Nm) × dim ζ`, `Gζ = z`.
    pub g: SparseMatrix,
    /// `F`: `(n+Nm) × dim ζ`, `Fζ = ż`.
    pub f: SparseMatrix,
    /// `F_0 = [A, B_d, 0, …]`: `ẋ = F_0 ζ`.
    pub f0: SparseMatrix,
    /// `C F_0`: `ẏ`.
    pub f0_y: SparseMatrix,
    /// `Ê_0, …, Ê_N`, each `m × dim ζ`.
    pub e_hat: Vec<SparseMatrix>,
    /// `y(t) = [C, 0, …] ζ`.
    pub e_y: SparseMatrix,
    /// `y(t−h)`.
    pub e_h: SparseMatrix,
}

impl Selectors {
    /// The selectors of `system` at order `order` (`N`) and delay `h`.
    pub fn new(system: &LkfSystem, order: usize, h: f64) -> Selectors {
        let (n, m) = (system.dim(), system.delayed_dim());
        let cols = n + (order + 1) * m;
        let omega = |j: usize| n + m + j * m;
        let id = DMatrix::<f64>::identity(m, m);
        let e_y = place(m, cols, &[(0, 0, &system.c)]);
        let e_h = place(m, cols, &[(0, n, &id)]);
        let f0 = place(n, cols, &[(0, 0, &system.a), (0, n, &system.bd)]);
        let (ca, cb) = (&system.c * &system.a, &system.c * &system.bd);
        let f0_y = place(m, cols, &[(0, 0, &ca), (0, n, &cb)]);
        let e_hat: Vec<SparseMatrix> = (0..=order)
            .map(|k| {
                let sign = if k % 2 == 0 { -1.0 } else { 1.0 };
                let scaled: Vec<(usize, DMatrix<f64>)> =
                    legendre_derivative_coefficients(k).into_iter().map(|(j, c)| (omega(j), &id * c)).collect();
                let signed = &id * sign;
                let mut blocks = vec![(0, 0, &system.c), (0, n, &signed)];
                blocks.extend(scaled.iter().map(|(c0, b)| (0, *c0, b)));
                place(m, cols, &blocks)
            })
            .collect();
        let nz = n + order * m;
        let id_n = DMatrix::<f64>::identity(n, n);
        let id_h = &id * h;
        let mut g_blocks = vec![(0, 0, &id_n)];
        g_blocks.extend((0..order).map(|k| (n + k * m, omega(k), &id_h)));
        let g = place(nz, cols, &g_blocks);
        // F stacks F_0 and Ê_0 … Ê_{N−1}.
        let mut f_t: Vec<(usize, usize, f64)> = f0.iter().collect();
        for (k, e) in e_hat.iter().take(order).enumerate() {
            f_t.extend(e.iter().map(|(i, j, v)| (n + k * m + i, j, v)));
        }
        let f = SparseMatrix::from_triplets(nz, cols, f_t);
        Selectors { g, f, f0, f0_y, e_hat, e_y, e_h }
    }
}

/// The order-`N` LMI at delay `h` with margin `ε` (module docs): constraints in the order
/// derivative, positivity, S, R; feasibility objective.
pub(super) fn bessel_legendre_problem(
    system: &LkfSystem,
    order: usize,
    h: f64,
    margin: f64,
) -> Result<(Problem, BesselLegendreVars), LkfError> {
    let mut pb = Problem::new();
    let vars = add_bessel_legendre(&mut pb, system, order, h, margin, "")?;
    Ok((pb, vars))
}

/// Adds the order-`N` LMI at delay `h` to `pb` with new unknowns `P`, `S`, `R` (names and
/// constraint names suffixed by `tag`, so several functionals can share one problem, e.g. one per
/// mode of a switched system).
pub fn add_bessel_legendre(
    pb: &mut Problem,
    system: &LkfSystem,
    order: usize,
    h: f64,
    margin: f64,
    tag: &str,
) -> Result<BesselLegendreVars, LkfError> {
    if !(h.is_finite() && h > 0.0) {
        return Err(LkfError::InvalidDelay(h));
    }
    if !(margin.is_finite() && margin > 0.0) {
        return Err(LkfError::InvalidMargin(margin));
    }
    let (n, m) = (system.dim(), system.delayed_dim());
    let sel = Selectors::new(system, order, h);
    let nz = n + order * m;
    let p = pb.symmetric(&format!("P{tag}"), nz);
    let s = pb.symmetric(&format!("S{tag}"), m);
    let r = pb.symmetric(&format!("R{tag}"), m);
    let (pe, se, re) = (p.expr(), s.expr(), r.expr());

    // Φ_N(h) = He(Gᵀ P F) + e_yᵀ S e_y − e_hᵀ S e_h + h² (CF_0)ᵀ R (CF_0) − Σ (2k+1) Ê_kᵀ R Ê_k.
    let mut phi = pe.sandwich(sel.g.transpose(), &sel.f)?.he()?;
    phi = phi.add(&se.congruence(&sel.e_y)?)?;
    phi = phi.sub(&se.congruence(&sel.e_h)?)?;
    phi = phi.add(&re.congruence(&sel.f0_y)?.scale(h * h))?;
    for (k, e) in sel.e_hat.iter().enumerate() {
        phi = phi.sub(&re.congruence(e)?.scale((2 * k + 1) as f64))?;
    }
    pb.negative_definite(&format!("dV/dt{tag}"), phi, margin)?;

    // P + diag(0_n, S, 3S, …, (2N−1)S)/h.
    let mut pos = pe.clone();
    let id = DMatrix::<f64>::identity(m, m);
    for k in 0..order {
        let sel_k = place(m, nz, &[(0, n + k * m, &id)]);
        pos = pos.add(&se.congruence(&sel_k)?.scale((2 * k + 1) as f64 / h))?;
    }
    pb.positive_definite(&format!("V>0{tag}"), pos, margin)?;
    pb.positive_definite(&format!("S{tag}"), se, margin)?;
    pb.positive_definite(&format!("R{tag}"), re, margin)?;
    Ok(BesselLegendreVars { p, s, r })
}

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

/// The balanced solve behind an [`LkfCheck`] ([`crate::lkf::balance`]).
#[derive(Clone, Debug)]
pub struct BalancedSolve {
    pub balancing: Balancing,
    /// The delay of the balanced LMI, `h/s`.
    pub h: f64,
    /// The `lmi` crate's verdict on the balanced LMI (informative: the user's data decide).
    pub verdict: Verdict,
    /// The margin of the balanced LMI whose point was mapped (`ε`, or smaller after a stall).
    pub margin: f64,
    /// Solves of the balanced LMI (1 + retries after stalls, [`BALANCED_RETRY_MARGINS`]).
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
fn point_of(len: usize, values: &[(&SymMatrixVar, &DMatrix<f64>)]) -> Vec<f64> {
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

fn lkf_check(order: usize, h: f64, margin: f64, solution: Solution, vars: BesselLegendreVars) -> LkfCheck {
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
fn check_unbalanced(system: &LkfSystem, order: usize, h: f64, settings: &LkfSettings) -> Result<LkfCheck, LkfError> {
    let t0 = Instant::now();
    let (pb, vars) = bessel_legendre_problem(system, order, h, settings.margin)?;
    let solution = pb.solve(&settings.solver)?;
    Ok(LkfCheck { seconds: t0.elapsed().as_secs_f64(), ..lkf_check(order, h, settings.margin, solution, vars) })
}

/// Where the bisection's upper bracket came from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum UpperBracket {
    /// The exact delay margin.
    Exact(f64),
    /// The system is stable for every delay: [`LkfSettings::h_cap`].
    Cap(f64),
    /// Given by the caller.
    Given(f64),
}

/// Where a search's upper bracket came from, without its value (`upper_kind`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BracketKind {
    /// The exact delay margin.
    Exact,
    /// A cap: nothing destabilizes below it.
    Cap,
    /// Given by the caller.
    Given,
}

crate::report::named_kinds! {
    BracketKind { Exact => "exact", Cap => "cap", Given => "given" }
}

impl UpperBracket {
    /// Where it came from.
    pub fn kind(self) -> BracketKind {
        match self {
            UpperBracket::Exact(_) => BracketKind::Exact,
            UpperBracket::Cap(_) => BracketKind::Cap,
            UpperBracket::Given(_) => BracketKind::Given,
        }
    }

    /// The bracket's delay, whatever its source.
    pub fn value(self) -> f64 {
        match self {
            UpperBracket::Exact(h) | UpperBracket::Cap(h) | UpperBracket::Given(h) => h,
        }
    }
}

/// The maximum certified delay of one order.
#[derive(Clone, Debug)]
pub struct MaxDelay {
    /// The Bessel–Legendre order `N`.
    pub order: usize,
    /// The largest `h` that passed verification (`None` if none did).
    pub certified: Option<f64>,
    /// The smallest tested `h` above `certified` that failed (`None` if none failed).
    pub failed_above: Option<f64>,
    /// The bisection's upper bracket (`None` when the system is unstable at `h = 0`).
    pub upper: Option<UpperBracket>,
    /// The LMI margin `ε` used ([`LkfSettings::margin`]).
    pub margin: f64,
    /// The bisection's relative tolerance used ([`LkfSettings::rel_tol`]).
    pub rel_tol: f64,
    /// Every `(h, certified)` tested, in order.
    pub tested: Vec<(f64, bool)>,
    /// Wall-clock time of the whole search, in s.
    pub seconds: f64,
    /// Why nothing could be certified, when that is known before solving.
    pub note: Option<String>,
}

impl MaxDelay {
    /// `certified / exact` when the upper bracket is the exact margin.
    pub fn ratio_to_exact(&self) -> Option<f64> {
        match (self.certified, self.upper) {
            (Some(h), Some(UpperBracket::Exact(e))) => Some(h / e),
            _ => None,
        }
    }
}

/// A search whose every test failed stops once `h` is below this fraction of the upper bracket:
/// nothing that small is worth certifying (the LMI's margin, not the system, is then at fault).
pub const MIN_RELATIVE_DELAY: f64 = 1e-6;

/// One order's search for the largest certified `h`: every solve is recorded, the last `h` that
/// passed verification is the certified value, nothing untested is ever claimed.
struct DelaySearch<'a> {
    system: &'a LkfSystem,
    settings: &'a LkfSettings,
    out: MaxDelay,
    started: Instant,
}

impl<'a> DelaySearch<'a> {
    fn new(system: &'a LkfSystem, order: usize, upper: UpperBracket, settings: &'a LkfSettings) -> Self {
        let out = MaxDelay {
            order,
            certified: None,
            failed_above: None,
            upper: Some(upper),
            margin: settings.margin,
            rel_tol: settings.rel_tol,
            tested: Vec::new(),
            seconds: 0.0,
            note: None,
        };
        DelaySearch { system, settings, out, started: Instant::now() }
    }

    /// Solves and verifies the order-`N` LMI at `h`.
    fn passes(&mut self, h: f64) -> Result<bool, LkfError> {
        let ok = check_bessel_legendre(self.system, self.out.order, h, self.settings)?.certified;
        self.out.tested.push((h, ok));
        if ok {
            self.out.certified = Some(h);
        }
        Ok(ok)
    }

    /// Bisects `(lo, hi]` (a pass at `lo` or `lo = 0`, a failure or the bracket at `hi`) until
    /// `hi − lo ≤ rel_tol · hi`, or [`MAX_BISECTIONS`] steps. Assumes the certified set is an
    /// interval below `hi` (module docs); only verified points are ever reported.
    fn bisect(&mut self, lo: f64, hi: f64) -> Result<(), LkfError> {
        let smallest = MIN_RELATIVE_DELAY * hi;
        let tol = self.settings.rel_tol;
        crate::search::bisect_between(lo, hi, |lo, hi| hi - lo <= tol * hi || (lo == 0.0 && hi < smallest), |h| self.passes(h))?;
        Ok(())
    }

    /// The result; `failed_above` is the smallest failure above the certified value.
    fn finish(mut self) -> MaxDelay {
        let certified = self.out.certified;
        self.out.failed_above =
            self.out.tested.iter().filter(|&&(h, ok)| !ok && certified.is_none_or(|c| h > c)).map(|t| t.0).reduce(f64::min);
        self.out.seconds = self.started.elapsed().as_secs_f64();
        self.out
    }
}

/// Bisection for the largest certified `h` of order `N` on `(0, upper]`.
///
/// `lo_hint`, if given, is tried first (e.g. the certified value of order `N − 1`, which the
/// hierarchy's nesting makes feasible at order `N` too); it is used as the lower bracket only if
/// it passes verification at this order, otherwise the bisection starts from 0. The exact
/// margin is an upper bracket and high orders come within the tolerance of it, so the top of the
/// bracket is tried next (one solve decides then); else midpoints are tested until
/// `hi − lo ≤ rel_tol · hi`.
pub(crate) fn max_certified_delay_in(
    system: &LkfSystem,
    order: usize,
    upper: UpperBracket,
    lo_hint: Option<f64>,
    settings: &LkfSettings,
) -> Result<MaxDelay, LkfError> {
    let hi0 = upper.value();
    if !(hi0.is_finite() && hi0 > 0.0) {
        return Err(LkfError::InvalidBracket { lo: 0.0, hi: hi0 });
    }
    let mut search = DelaySearch::new(system, order, upper, settings);
    let (mut lo, mut hi) = (0.0, hi0);
    if let Some(h) = lo_hint.filter(|&h| h > 0.0 && h < hi0) {
        if search.passes(h)? {
            lo = h;
        }
    }
    let top = hi * (1.0 - settings.rel_tol);
    if top > lo {
        if search.passes(top)? {
            lo = top;
        } else {
            hi = top;
        }
    }
    search.bisect(lo, hi)?;
    Ok(search.finish())
}

/// The largest certified `h` of order `N` **if it exceeds `floor`**: for searches that only need to
/// know whether a point beats an incumbent (`design`'s screened search). `floor > 0` is tested
/// first; if it fails, the result has `certified: None`, `failed_above: Some(floor)` (nothing
/// above `floor` is claimed, and nothing below it was looked for). Otherwise (or with
/// `floor = 0`) the bracket `(floor, hi]` is narrowed from the top: `hi (1 − g)` for
/// `g = rel_tol, 10 rel_tol, 100 rel_tol, …` while above `floor` (order 2 usually passes within
/// 1% of the exact margin, so this takes a few solves instead of a bisection from 0), then
/// bisection until `hi − lo ≤ rel_tol · hi`. As in [`max_certified_delay_in`], the reported value
/// is the last `h` that passed verification, and every tested `h` is kept.
pub(crate) fn max_certified_delay_above(
    system: &LkfSystem,
    order: usize,
    upper: UpperBracket,
    floor: f64,
    settings: &LkfSettings,
) -> Result<MaxDelay, LkfError> {
    let hi0 = upper.value();
    if !(hi0.is_finite() && hi0 > 0.0 && floor.is_finite() && floor >= 0.0) {
        return Err(LkfError::InvalidBracket { lo: floor, hi: hi0 });
    }
    let mut search = DelaySearch::new(system, order, upper, settings);
    if floor >= hi0 {
        let mut out = search.finish();
        out.note = Some(format!("the floor {floor} is at or above the upper bracket {hi0}: nothing above it can be certified"));
        out.failed_above = Some(floor);
        return Ok(out);
    }
    if floor > 0.0 && !search.passes(floor)? {
        return Ok(search.finish());
    }
    // Narrow from the top: the first pass is the lower bracket, the failures above it the upper.
    let (mut lo, mut hi) = (floor, hi0);
    let mut gap = settings.rel_tol;
    while gap < 1.0 {
        let h = hi0 * (1.0 - gap);
        if h <= lo {
            break;
        }
        if search.passes(h)? {
            lo = h;
            break;
        }
        hi = h;
        gap *= 10.0;
    }
    search.bisect(lo, hi)?;
    Ok(search.finish())
}

/// The upper bracket from an exact margin: the margin, the cap when stable for every delay,
/// `Err(note)` when unstable at `h = 0`.
pub(crate) fn bracket_from_margin(margin: &DelayMargin, settings: &LkfSettings) -> Result<UpperBracket, String> {
    match *margin {
        DelayMargin::Finite { tau, .. } => Ok(UpperBracket::Exact(tau)),
        DelayMargin::StableForAllDelays => Ok(UpperBracket::Cap(settings.h_cap)),
        DelayMargin::UnstableAtZero => Err("not certified from h = 0: the system is not asymptotically stable at h = 0 (A + Ad is not \
             Hurwitz), so no interval of delays (0, h] is stable; a stability window away from 0 can still be certified at fixed \
             delays (delay-system: bessel_legendre_windows)"
            .to_string()),
    }
}

/// The maximum certified delay of every order `0..=max_order`, each bisection bracketed by
/// `margin` (the exact delay margin of the system) and seeded with the previous order's value.
pub(crate) fn hierarchy_with_margin(
    system: &LkfSystem,
    max_order: usize,
    margin: &DelayMargin,
    settings: &LkfSettings,
) -> Result<Vec<MaxDelay>, LkfError> {
    let upper = match bracket_from_margin(margin, settings) {
        Ok(u) => u,
        Err(note) => return Ok((0..=max_order).map(|order| not_certifiable(order, &note, settings)).collect()),
    };
    let mut out: Vec<MaxDelay> = Vec::with_capacity(max_order + 1);
    for order in 0..=max_order {
        let hint = out.last().and_then(|m| m.certified);
        out.push(max_certified_delay_in(system, order, upper, hint, settings)?);
    }
    Ok(out)
}

pub(crate) fn not_certifiable(order: usize, note: &str, settings: &LkfSettings) -> MaxDelay {
    MaxDelay {
        order,
        certified: None,
        failed_above: None,
        upper: None,
        margin: settings.margin,
        rel_tol: settings.rel_tol,
        tested: Vec::new(),
        seconds: 0.0,
        note: Some(note.to_string()),
    }
}

/// One order's result in the `--json` form: `order`, `certified` (number|null),
/// `ratio_to_exact`, `failed_above`, `upper`, `upper_kind` (exact|cap|given), `margin`,
/// `rel_tol`, `solves`, `seconds`, `note`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct OrderReport {
    /// The Bessel–Legendre order `N`.
    pub order: usize,
    /// [`MaxDelay::certified`].
    pub certified: Option<f64>,
    /// [`MaxDelay::ratio_to_exact`].
    pub ratio_to_exact: Option<f64>,
    /// [`MaxDelay::failed_above`].
    pub failed_above: Option<f64>,
    /// The upper bracket's value ([`UpperBracket::value`]).
    pub upper: Option<f64>,
    /// Where it came from: `exact`, `cap` or `given`.
    pub upper_kind: Option<BracketKind>,
    /// [`MaxDelay::margin`].
    pub margin: f64,
    /// [`MaxDelay::rel_tol`].
    pub rel_tol: f64,
    /// How many delays were tested (the length of [`MaxDelay::tested`]).
    pub solves: usize,
    /// [`MaxDelay::seconds`].
    pub seconds: f64,
    /// [`MaxDelay::note`].
    pub note: Option<String>,
}

impl From<&MaxDelay> for OrderReport {
    fn from(m: &MaxDelay) -> Self {
        let (upper_kind, upper) = (m.upper.map(UpperBracket::kind), m.upper.map(UpperBracket::value));
        OrderReport {
            order: m.order,
            certified: m.certified,
            ratio_to_exact: m.ratio_to_exact(),
            failed_above: m.failed_above,
            upper,
            upper_kind,
            margin: m.margin,
            rel_tol: m.rel_tol,
            solves: m.tested.len(),
            seconds: m.seconds,
            note: m.note.clone(),
        }
    }
}

/// A check as the common certificate report ([`crate::report::CheckReport`]): one condition per
/// LMI (`max_eig` in the "≺ 0" sign convention, negative means satisfied; `description` says
/// which verification route proved it), the certificate `order`, `h`, `margin`, `P`, `S`, `R`.
pub fn check_report(c: &LkfCheck, covers: &str) -> crate::report::CheckReport {
    use crate::report::{Certificate, CheckReport, Condition, SolverInfo};
    let sol = &c.solution;
    let conditions = sol.lmis.iter().map(Condition::from_lmi).collect();
    let mut certificate = Certificate::new().scalar_entry("order", c.order as f64).scalar_entry("h", c.h).scalar_entry("margin", c.margin);
    if !sol.lmis.is_empty() {
        certificate = certificate
            .matrix_entry("P", &sol.symmetric(&c.vars.p))
            .matrix_entry("S", &sol.symmetric(&c.vars.s))
            .matrix_entry("R", &sol.symmetric(&c.vars.r));
    }
    CheckReport {
        criterion: format!("bessel-legendre:{}", c.order),
        title: format!("Bessel-Legendre LKF (order {}) of the nominal loop", c.order),
        theorem: None,
        certified: c.certified,
        tau: c.h,
        conditions,
        certificate,
        solver: Some(SolverInfo { status: sol.status.to_string(), iterations: sol.iterations, solve_time_s: c.seconds }),
        covers: Some(covers.to_string()),
        notes: check_notes(c),
    }
}

/// The lmi verdict, and for a balanced solve what was solved and how the certificate was mapped.
fn check_notes(c: &LkfCheck) -> Vec<String> {
    let mut notes = vec![format!("lmi verdict {}", c.verdict)];
    if let Some(b) = &c.balanced {
        notes.push(format!(
            "solved on balanced data ({}) at h/s = {} with margin {} ({} solve(s), lmi verdict there {}); P, S, R are that \
             certificate mapped to these data and multiplied by {} so that the margin {} holds here too, and the conditions above \
             were re-verified on these data",
            b.balancing.describe(),
            crate::report::number(b.h),
            crate::report::number(b.margin),
            b.solves,
            b.verdict,
            crate::report::number(b.margin_rescale),
            crate::report::number(c.margin)
        ));
    }
    notes
}
