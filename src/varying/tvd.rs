//! Lyapunov–Krasovskii certificates for time-varying and interval delays:
//! `ẋ = A x + B_d y(t − τ(t))`, `y = C x`, with `τ(t) ∈ [τ1, τ2]` (`0 ≤ τ1 < τ2`) and either
//! `|τ̇| ≤ μ` (a bounded rate) or no bound on the rate at all (any piecewise-continuous `τ(t)`
//! in the interval, which covers sampled and held measurements, [`DelayRange::sampled`]).
//!
//! The functional is the Bessel–Legendre functional of [`crate::lkf`] split at `t − τ1` and
//! `t − τ(t)`, with the reciprocally convex combination for the two pieces of
//! `[t − τ2, t − τ1]` (Park, Ko & Jeong, "Reciprocally convex approach to stability of systems
//! with time-varying delays", Automatica 47, 2011; with the Bessel–Legendre inequality in place of
//! Jensen's as in Seuret & Gouaisbaut, "Stability of linear systems with time-varying delays using
//! Bessel–Legendre inequalities", IEEE TAC 63, 2018). The derivation is in docs/time-varying.md;
//! in short:
//!
//! * Segments `[t − b, t − a]` of length `λ = b − a`: the fixed one `[t − τ1, t]` (only when
//!   `τ1 > 0`), the near one `[t − τ, t − τ1]` and the far one `[t − τ2, t − τ]`. On each, the
//!   shifted Legendre polynomials `ℓ_k(u) = P_k(2u − 1)`, `u = (s − t + b)/λ ∈ [0, 1]`, and the
//!   averages `Ω_k = ∫₀¹ ℓ_k(u) y(s(u)) du`.
//! * `ζ = [x(t); y(t−τ1); y(t−τ); y(t−τ2); Ω^fixed_{0..N−1}; Ω^near_{0..N−1}; Ω^far_{0..N−1}]`
//!   (without the fixed segment's entries when `τ1 = 0`, where `y(t − τ1) = C x(t)`).
//! * `V = zᵀPz + ∫_fixed yᵀS₀y + ∫_{t−τ}^{t−τ1} yᵀQy + ∫_{t−τ2}^{t−τ1} yᵀS y
//!   + τ1 ∫∫_fixed ẏᵀR₀ẏ + δ ∫_{−τ2}^{−τ1} ∫_{t+θ}^t ẏᵀRẏ`, `δ = τ2 − τ1`, with
//!   `z = [x; λ·Ω^fixed; λ·Ω^near; λ·Ω^far]` (the unnormalized integrals `I_k = λΩ_k`). With an
//!   unknown rate, `Q = 0` and `z = [x; λ·Ω^fixed]`: then `V` does not depend on `τ(t)` except
//!   through the integrals over the fixed interval `[t − τ2, t − τ1]`, so it is continuous when
//!   `τ` jumps.
//! * `d/dt I_k = (1 − ȧ) y(t−a) − (−1)^k (1 − ḃ) y(t−b) + Σ_j (c⁰_kj + ḃ c¹_kj + ȧ c²_kj) Ω_j`
//!   with `c⁰_kj = −(2j+1)∫ℓ_k'ℓ_j`, `c¹_kj = (2j+1)∫ℓ_k'(1−u)ℓ_j`, `c²_kj = (2j+1)∫ℓ_k' u ℓ_j`
//!   ([`segment_coefficients`]): `ż = F(τ̇)ζ`, affine in `τ̇`, and `z = G(τ)ζ`, affine in `τ`.
//! * Bessel–Legendre on each segment: `λ ∫ ẏᵀRẏ ≥ Σ_{k≤N} (2k+1) η_kᵀRη_k`,
//!   `η_k = y(t−a) − (−1)^k y(t−b) + Σ_j c⁰_kj Ω_j`; for the near and far pieces
//!   `δ∫ = (δ/λ_near)∫ + (δ/λ_far)∫ ≥ [η^near; η^far]ᵀ [R_N X; Xᵀ R_N] [η^near; η^far]` whenever
//!   `[R_N X; Xᵀ R_N] ⪰ 0` (`R_N = diag((2k+1)R)`), the reciprocally convex combination.
//! * Hence `V̇ ≤ ζᵀΦ(τ, τ̇)ζ` with `Φ` affine in `τ` for fixed `τ̇` and affine in `τ̇` for fixed
//!   `τ`; such a matrix is negative definite on the box `[τ1, τ2] × [−μ, μ]` when it is at its four
//!   vertices (two when `μ = 0`; one LMI with an unknown rate, where `Φ` depends on neither).
//! * Positivity (relaxed as in [`crate::lkf`]): `P + diag(0, S₀_N/τ1, (Q+S)_N/δ, S_N/δ) ⪰ εI`.
//!
//! Every LMI has the explicit margin `ε` ([`TvdSettings::margin`]); a certificate is a point the
//! `lmi` crate's independent check accepted on the system as given.

use std::time::Instant;

use lmi::{Expr, Problem, Solution, SolverSettings, Verdict};
use nalgebra::DMatrix;
use serde::Serialize;

use crate::delay::{DelayMarginReport, StabilityWindow};
use crate::lkf::{BracketKind, LkfError, LkfSystem};

/// How fast the delay may vary.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", content = "mu", rename_all = "snake_case")]
pub enum RateBound {
    /// `|τ̇(t)| ≤ μ` (`μ = 0`: a constant delay anywhere in the interval).
    Bounded(f64),
    /// Any piecewise-continuous `τ(t)` in the interval (jumps included).
    Unknown,
}

impl RateBound {
    /// `μ`, or `None` for an unknown rate.
    pub fn mu(self) -> Option<f64> {
        match self {
            RateBound::Bounded(mu) => Some(mu),
            RateBound::Unknown => None,
        }
    }
}

/// `τ(t) ∈ [tau_min, tau_max]` with a rate bound.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct DelayRange {
    /// `τ1`, the smallest delay (≥ 0).
    pub tau_min: f64,
    /// `τ2`, the largest delay (> `tau_min`).
    pub tau_max: f64,
    /// The bound on `τ̇`, or none.
    pub rate: RateBound,
}

/// Why a time-varying-delay computation could not be carried out.
#[derive(Debug, thiserror::Error)]
pub enum TvdError {
    /// The interval is not `0 ≤ tau_min < tau_max < ∞` (or a sampling period is not positive).
    #[error("delay interval [{tau_min}, {tau_max}] must satisfy 0 <= tau_min < tau_max < inf")]
    InvalidInterval {
        /// `τ1` as given.
        tau_min: f64,
        /// `τ2` as given.
        tau_max: f64,
    },
    /// The rate bound `μ` is negative or not finite.
    #[error("delay rate bound mu = {0} must be finite and >= 0")]
    InvalidRate(f64),
    /// A switching set was given no system.
    #[error("a switching set needs at least one system")]
    NoSystems,
    /// A system of a set has a state or delayed-output dimension unlike the first one's.
    #[error("system {index} has n = {n}, m = {m}; a common functional needs every system like the first (n = {n0}, m = {m0})")]
    ShapeMismatch {
        /// Its index in the set.
        index: usize,
        /// Its state dimension.
        n: usize,
        /// Its delayed-output dimension.
        m: usize,
        /// The first system's state dimension.
        n0: usize,
        /// The first system's delayed-output dimension.
        m0: usize,
    },
    /// The Bessel–Legendre order is above [`MAX_ORDER`].
    #[error("order {0} must be 0, 1, 2 or 3")]
    InvalidOrder(usize),
    /// An error of the constant-delay machinery (settings, system, exact margin).
    #[error(transparent)]
    Lkf(#[from] LkfError),
    /// The `lmi` crate could not build or solve the problem.
    #[error("building the time-varying-delay LMI: {0}")]
    Lmi(#[from] lmi::LmiError),
}

/// Highest Bessel–Legendre order offered.
pub const MAX_ORDER: usize = 3;

impl DelayRange {
    /// Checks `0 ≤ tau_min < tau_max < ∞` and, for a bounded rate, `μ` finite and `≥ 0`.
    pub fn new(tau_min: f64, tau_max: f64, rate: RateBound) -> Result<DelayRange, TvdError> {
        if !(tau_min.is_finite() && tau_max.is_finite() && tau_min >= 0.0 && tau_max > tau_min) {
            return Err(TvdError::InvalidInterval { tau_min, tau_max });
        }
        if let RateBound::Bounded(mu) = rate {
            if !(mu.is_finite() && mu >= 0.0) {
                return Err(TvdError::InvalidRate(mu));
            }
        }
        Ok(DelayRange { tau_min, tau_max, rate })
    }

    /// Packets every `period`, each delayed by `tau`, up to `drops` consecutive ones lost and the
    /// last one held: the delay of the held value is a sawtooth in `[tau, tau + (drops + 1)·period]`
    /// (the input-delay approach), which jumps down at each arrival, so its rate is unknown.
    pub fn sampled(tau: f64, period: f64, drops: u32) -> Result<DelayRange, TvdError> {
        let width = (f64::from(drops) + 1.0) * period;
        if !(period.is_finite() && period > 0.0) {
            return Err(TvdError::InvalidInterval { tau_min: tau, tau_max: tau + width });
        }
        DelayRange::new(tau, tau + width, RateBound::Unknown)
    }

    fn has_fixed_segment(&self) -> bool {
        self.tau_min > 0.0
    }
    fn bounded_rate(&self) -> bool {
        matches!(self.rate, RateBound::Bounded(_))
    }
    /// The vertices `(τ, τ̇)` at which `Φ` must be negative definite (module docs), in the
    /// order of the derivative conditions of [`tvd_problem_common`].
    pub fn vertices(&self) -> Vec<(f64, f64)> {
        match self.rate {
            RateBound::Unknown => vec![(self.tau_max, 0.0)],
            RateBound::Bounded(0.0) => vec![(self.tau_min, 0.0), (self.tau_max, 0.0)],
            RateBound::Bounded(mu) => {
                vec![(self.tau_min, -mu), (self.tau_min, mu), (self.tau_max, -mu), (self.tau_max, mu)]
            }
        }
    }
}

/// A polynomial in `u` by its coefficients (lowest degree first).
type Poly = Vec<f64>;

fn poly_mul(a: &[f64], b: &[f64]) -> Poly {
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

fn poly_integral_01(p: &[f64]) -> f64 {
    p.iter().enumerate().map(|(i, c)| c / (i + 1) as f64).sum()
}

fn binomial(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// `ℓ_k(u) = P_k(2u − 1) = Σ_i (−1)^{k+i} C(k,i) C(k+i,i) uⁱ` (integer coefficients, exact).
pub fn shifted_legendre(k: usize) -> Poly {
    (0..=k).map(|i| if (k + i).is_multiple_of(2) { 1.0 } else { -1.0 } * binomial(k, i) * binomial(k + i, i)).collect()
}

fn derivative(p: &[f64]) -> Poly {
    if p.len() <= 1 {
        return vec![0.0];
    }
    p.iter().enumerate().skip(1).map(|(i, c)| c * i as f64).collect()
}

/// `(c⁰, c¹, c²)` of the module docs, each `order × order` (row `k`, column `j`), exact for the
/// polynomial degrees involved.
pub fn segment_coefficients(order: usize) -> [DMatrix<f64>; 3] {
    let weights: [Poly; 3] = [vec![-1.0], vec![1.0, -1.0], vec![0.0, 1.0]];
    weights.map(|w| {
        DMatrix::from_fn(order, order, |k, j| {
            let integrand = poly_mul(&poly_mul(&derivative(&shifted_legendre(k)), &w), &shifted_legendre(j));
            (2 * j + 1) as f64 * poly_integral_01(&integrand)
        })
    })
}

/// The three pieces of `[t − τ2, t]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Segment {
    /// `[t − τ1, t]`.
    Fixed,
    /// `[t − τ(t), t − τ1]`.
    Near,
    /// `[t − τ2, t − τ(t)]`.
    Far,
}

/// Where each block of `ζ` sits, and the selectors of the module docs.
struct Layout {
    n: usize,
    m: usize,
    order: usize,
    fixed: bool,
    cols: usize,
    y_min: Option<usize>,
    y_tau: usize,
    y_max: usize,
    omega: [Option<usize>; 3],
}

impl Layout {
    fn new(n: usize, m: usize, order: usize, fixed: bool) -> Layout {
        let mut next = n;
        let mut take = |len: usize| {
            let at = next;
            next += len;
            at
        };
        let y_min = fixed.then(|| take(m));
        let y_tau = take(m);
        let y_max = take(m);
        let omega = [fixed.then(|| take(order * m)), Some(take(order * m)), Some(take(order * m))];
        Layout { n, m, order, fixed, cols: next, y_min, y_tau, y_max, omega }
    }

    fn index(segment: Segment) -> usize {
        match segment {
            Segment::Fixed => 0,
            Segment::Near => 1,
            Segment::Far => 2,
        }
    }

    /// `m × dim ζ` selector of `Ω^segment_j`.
    fn omega(&self, segment: Segment, j: usize) -> DMatrix<f64> {
        let mut s = DMatrix::zeros(self.m, self.cols);
        let at = self.omega[Layout::index(segment)].expect("segment present") + j * self.m;
        s.view_mut((0, at), (self.m, self.m)).fill_with_identity();
        s
    }

    fn identity_at(&self, at: usize) -> DMatrix<f64> {
        let mut s = DMatrix::zeros(self.m, self.cols);
        s.view_mut((0, at), (self.m, self.m)).fill_with_identity();
        s
    }

    fn y_now(&self, system: &LkfSystem) -> DMatrix<f64> {
        let mut s = DMatrix::zeros(self.m, self.cols);
        s.view_mut((0, 0), (self.m, self.n)).copy_from(&system.c);
        s
    }

    /// `(y(t − a), y(t − b))` of a segment `[t − b, t − a]`.
    fn ends(&self, system: &LkfSystem, segment: Segment) -> (DMatrix<f64>, DMatrix<f64>) {
        let y_min = self.y_min.map_or_else(|| self.y_now(system), |at| self.identity_at(at));
        match segment {
            Segment::Fixed => (self.y_now(system), y_min),
            Segment::Near => (y_min, self.identity_at(self.y_tau)),
            Segment::Far => (self.identity_at(self.y_tau), self.identity_at(self.y_max)),
        }
    }

    /// `ẋ = A x + B_d y(t − τ)`.
    fn x_dot(&self, system: &LkfSystem) -> DMatrix<f64> {
        let mut s = DMatrix::zeros(self.n, self.cols);
        s.view_mut((0, 0), (self.n, self.n)).copy_from(&system.a);
        s.view_mut((0, self.y_tau), (self.n, self.m)).copy_from(&system.bd);
        s
    }

    /// `η_0, …, η_N` of a segment (the Bessel–Legendre projections of `ẏ`).
    fn eta(&self, system: &LkfSystem, segment: Segment) -> Vec<DMatrix<f64>> {
        let (top, bottom) = self.ends(system, segment);
        let [full_c0, _, _] = segment_coefficients(self.order + 1);
        (0..=self.order)
            .map(|k| {
                let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
                let mut e = &top - &bottom * sign;
                for j in 0..k {
                    e += self.omega(segment, j) * full_c0[(k, j)];
                }
                e
            })
            .collect()
    }

    /// Segments whose integrals are in `z`.
    fn z_segments(&self, range: &DelayRange) -> Vec<Segment> {
        let mut s = Vec::new();
        if self.fixed {
            s.push(Segment::Fixed);
        }
        if range.bounded_rate() {
            s.extend([Segment::Near, Segment::Far]);
        }
        s
    }

    /// `G(τ)`: `z = G ζ`.
    fn g(&self, range: &DelayRange, tau: f64) -> DMatrix<f64> {
        let segments = self.z_segments(range);
        let mut rows = vec![DMatrix::identity(self.n, self.cols)];
        for seg in segments {
            let length = match seg {
                Segment::Fixed => range.tau_min,
                Segment::Near => tau - range.tau_min,
                Segment::Far => range.tau_max - tau,
            };
            rows.extend((0..self.order).map(|j| self.omega(seg, j) * length));
        }
        stack(&rows, self.cols)
    }

    /// `F(τ̇)`: `ż = F ζ`.
    fn f(&self, system: &LkfSystem, range: &DelayRange, tau_dot: f64) -> DMatrix<f64> {
        let mut rows = vec![self.x_dot(system)];
        for seg in self.z_segments(range) {
            let (a_dot, b_dot) = match seg {
                Segment::Fixed => (0.0, 0.0),
                Segment::Near => (0.0, tau_dot),
                Segment::Far => (tau_dot, 0.0),
            };
            let rates = integral_rates(self.order, a_dot, b_dot);
            let (top, bottom) = self.ends(system, seg);
            for k in 0..self.order {
                let mut row = &top * rates.top[k] + &bottom * rates.bottom[k];
                for j in 0..self.order {
                    if rates.omega[(k, j)] != 0.0 {
                        row += self.omega(seg, j) * rates.omega[(k, j)];
                    }
                }
                rows.push(row);
            }
        }
        stack(&rows, self.cols)
    }
}

/// `d/dt I_k`, `k < N`, of the integral `I_k = ∫_{t−b(t)}^{t−a(t)} ℓ_k(u) y(s) ds` over a moving
/// segment (module docs): `top[k]·y(t − a) + bottom[k]·y(t − b) + Σ_j omega[(k, j)]·Ω_j`.
#[derive(Clone, Debug, PartialEq)]
pub struct IntegralRates {
    /// The coefficients of `y(t − a)`, one per `k`.
    pub top: Vec<f64>,
    /// The coefficients of `y(t − b)`, one per `k`.
    pub bottom: Vec<f64>,
    /// The coefficients of the averages `Ω_j` (`N×N`, row `k`).
    pub omega: DMatrix<f64>,
}

/// [`IntegralRates`] of order `N` for end rates `ȧ`, `ḃ`: `top = 1 − ȧ`,
/// `bottom = −(−1)^k (1 − ḃ)`, `omega = c⁰ + ḃ c¹ + ȧ c²` ([`segment_coefficients`]).
pub fn integral_rates(order: usize, a_dot: f64, b_dot: f64) -> IntegralRates {
    let [c0, c1, c2] = segment_coefficients(order);
    IntegralRates {
        top: vec![1.0 - a_dot; order],
        bottom: (0..order).map(|k| if k % 2 == 0 { -(1.0 - b_dot) } else { 1.0 - b_dot }).collect(),
        omega: c0 + c1 * b_dot + c2 * a_dot,
    }
}

fn stack(rows: &[DMatrix<f64>], cols: usize) -> DMatrix<f64> {
    let total: usize = rows.iter().map(|r| r.nrows()).sum();
    let mut out = DMatrix::zeros(total, cols);
    let mut at = 0;
    for r in rows {
        out.view_mut((at, 0), (r.nrows(), cols)).copy_from(r);
        at += r.nrows();
    }
    out
}

/// `diag(1·X, 3·X, …, (2K−1)·X)` for `K` copies.
fn legendre_weighted(x: &Expr, copies: usize) -> Result<Expr, lmi::LmiError> {
    let scaled: Vec<Expr> = (0..copies).map(|k| x.scale((2 * k + 1) as f64)).collect();
    Expr::block_diag(&scaled.iter().collect::<Vec<_>>())
}

/// Settings of the certificate and of the search for the largest `τ2`.
#[derive(Clone, Debug)]
pub struct TvdSettings {
    /// The margin `ε` of every LMI (homogeneous, so a scale).
    pub margin: f64,
    /// The search stops when `hi − lo ≤ rel_tol · hi`.
    pub rel_tol: f64,
    /// Upper bracket when every constant delay above `τ1` is stable.
    pub h_cap: f64,
    /// The interior-point solver's settings and the tolerances of the independent check.
    pub solver: SolverSettings,
    /// Searches on sets ([`crate::varying::max_set_tau_max`]) test two `τ2` at once on two
    /// threads where they bisect on the support (off by default; never while exporting).
    pub parallel_probes: bool,
}

impl Default for TvdSettings {
    fn default() -> Self {
        TvdSettings { margin: 1.0, rel_tol: 1e-4, h_cap: 1e3, solver: SolverSettings::default(), parallel_probes: false }
    }
}

/// Names of the constraints of [`tvd_problem_common`], in order after the vertex conditions.
pub(super) const LMI_POSITIVITY: &str = "V>0";
pub(super) const LMI_RECIPROCAL: &str = "[R_N X; X' R_N] > 0";

/// Systems of one switching set must share `n` and `m` (one functional for all of them).
fn common_shape(systems: &[LkfSystem]) -> Result<(usize, usize), TvdError> {
    let first = systems.first().ok_or(TvdError::NoSystems)?;
    let shape = (first.dim(), first.delayed_dim());
    match systems.iter().position(|s| (s.dim(), s.delayed_dim()) != shape) {
        Some(i) => Err(TvdError::ShapeMismatch { index: i, n: systems[i].dim(), m: systems[i].delayed_dim(), n0: shape.0, m0: shape.1 }),
        None => Ok(shape),
    }
}

/// [`tvd_problem_common`] with one functional for every system of `systems` (the same `P`, `S`, `R`, …):
/// its derivative conditions at every vertex for each system. `V` depends only on the state's
/// history, so it is continuous when the system switches, and the certificate holds for
/// arbitrary switching among them (constraint names carry the system's index). The derivative
/// conditions come first, system by system and vertex by vertex ([`DelayRange::vertices`]),
/// then the shared conditions.
pub fn tvd_problem_common(systems: &[LkfSystem], order: usize, range: &DelayRange, margin: f64) -> Result<Problem, TvdError> {
    tvd_problem_subset(systems, order, range, margin, &|_, _| true)
}

/// [`tvd_problem_common`] with only the derivative conditions `keep(system, vertex)` accepts
/// (the shared conditions are always there). The unknowns are laid out as in
/// [`tvd_problem_common`] whatever is kept, so a point of one is a point of the other. Fewer
/// derivative conditions relax the problem: infeasible here means infeasible with all of them.
pub fn tvd_problem_subset(
    systems: &[LkfSystem],
    order: usize,
    range: &DelayRange,
    margin: f64,
    keep: &dyn Fn(usize, usize) -> bool,
) -> Result<Problem, TvdError> {
    if order > MAX_ORDER {
        return Err(TvdError::InvalidOrder(order));
    }
    let (n, m) = common_shape(systems)?;
    let layout = Layout::new(n, m, order, range.has_fixed_segment());
    let z_segments = layout.z_segments(range);
    let nz = n + z_segments.len() * order * m;
    let mut pb = Problem::new();
    let p = pb.symmetric("P", nz).expr();
    let s = pb.symmetric("S", m).expr();
    let r = pb.symmetric("R", m).expr();
    let x = pb.matrix("X", (order + 1) * m, (order + 1) * m).expr();
    let fixed = range.has_fixed_segment().then(|| (pb.symmetric("S0", m).expr(), pb.symmetric("R0", m).expr()));
    let q = range.bounded_rate().then(|| pb.symmetric("Q", m).expr());
    let delta = range.tau_max - range.tau_min;
    let r_n = legendre_weighted(&r, order + 1)?;
    let reciprocal = Expr::block(&[&[Some(&r_n), Some(&x)], &[Some(&x.transpose()), Some(&r_n)]])?;
    let vertices = range.vertices();

    for (index, system) in systems.iter().enumerate() {
        if !(0..vertices.len()).any(|v| keep(index, v)) {
            continue;
        }
        // The parts of Φ that depend on neither τ nor τ̇ (except Q's, added per vertex).
        let y_dot = &system.c * layout.x_dot(system);
        let y_min = layout.ends(system, Segment::Near).0;
        let mut constant = s.congruence(&y_min)?.sub(&s.congruence(layout.identity_at(layout.y_max))?)?;
        constant = constant.add(&r.congruence(&y_dot)?.scale(delta * delta))?;
        let mut eta_stack = layout.eta(system, Segment::Near);
        eta_stack.extend(layout.eta(system, Segment::Far));
        constant = constant.sub(&reciprocal.congruence(stack(&eta_stack, layout.cols))?)?;
        if let Some((s0, r0)) = &fixed {
            let (top, bottom) = layout.ends(system, Segment::Fixed);
            constant = constant.add(&s0.congruence(&top)?)?.sub(&s0.congruence(&bottom)?)?;
            constant = constant.add(&r0.congruence(&y_dot)?.scale(range.tau_min * range.tau_min))?;
            for (k, eta) in layout.eta(system, Segment::Fixed).iter().enumerate() {
                constant = constant.sub(&r0.congruence(eta)?.scale((2 * k + 1) as f64))?;
            }
        }
        for (v, &(tau, tau_dot)) in vertices.iter().enumerate() {
            if !keep(index, v) {
                continue;
            }
            let mut phi = p.sandwich(layout.g(range, tau).transpose(), layout.f(system, range, tau_dot))?.he()?.add(&constant)?;
            if let Some(q) = &q {
                phi = phi.add(&q.congruence(&y_min)?)?.sub(&q.congruence(layout.identity_at(layout.y_tau))?.scale(1.0 - tau_dot))?;
            }
            let which = if systems.len() > 1 { format!(" (system {index})") } else { String::new() };
            pb.negative_definite(&format!("dV/dt at tau={}, tau'={tau_dot}{which}", crate::report::number(tau)), phi, margin)?;
        }
    }

    // P + diag(0, S0_N/τ1, (Q+S)_N/δ, S_N/δ).
    let mut blocks = vec![Expr::zeros(n, n)];
    for seg in &z_segments {
        let (weight, length) = match seg {
            Segment::Fixed => (fixed.as_ref().map(|f| f.0.clone()).expect("fixed segment"), range.tau_min),
            Segment::Near => (q.as_ref().map_or_else(|| s.clone(), |q| q.add(&s).expect("same size")), delta),
            Segment::Far => (s.clone(), delta),
        };
        if order > 0 {
            blocks.push(legendre_weighted(&weight, order)?.scale(1.0 / length));
        }
    }
    let diag = Expr::block_diag(&blocks.iter().collect::<Vec<_>>())?;
    pb.positive_definite(LMI_POSITIVITY, p.add(&diag)?, margin)?;
    pb.positive_definite(LMI_RECIPROCAL, reciprocal, margin)?;
    pb.positive_definite("S", s, margin)?;
    pb.positive_definite("R", r, margin)?;
    if let Some((s0, r0)) = fixed {
        pb.positive_definite("S0", s0, margin)?;
        pb.positive_definite("R0", r0, margin)?;
    }
    if let Some(q) = q {
        pb.positive_definite("Q", q, margin)?;
    }
    Ok(pb)
}

/// One solve for one delay range.
#[derive(Clone, Debug)]
pub struct TvdCheck {
    pub order: usize,
    pub range: DelayRange,
    pub margin: f64,
    /// The `lmi` crate's independent check passed at the returned point.
    pub certified: bool,
    pub verdict: Verdict,
    pub seconds: f64,
    pub solution: Solution,
}

/// Solves and verifies the order-`N` LMI for `range`.
pub fn check_time_varying(system: &LkfSystem, order: usize, range: &DelayRange, settings: &TvdSettings) -> Result<TvdCheck, TvdError> {
    check_common(std::slice::from_ref(system), order, range, settings)
}

/// Solves and verifies the order-`N` LMI of one functional for all of `systems`
/// ([`tvd_problem_common`]).
pub fn check_common(systems: &[LkfSystem], order: usize, range: &DelayRange, settings: &TvdSettings) -> Result<TvdCheck, TvdError> {
    // A lower end too small for its own segment's terms: certify [0, τ2], which contains it.
    let widened = super::small_delay::widened(systems, range);
    let range = &widened;
    let t0 = Instant::now();
    let pb = tvd_problem_common(systems, order, range, settings.margin)?;
    let solution = pb.solve(&settings.solver).map_err(LkfError::from)?;
    Ok(TvdCheck {
        order,
        range: *range,
        margin: settings.margin,
        certified: solution.certified(),
        verdict: solution.verdict,
        seconds: t0.elapsed().as_secs_f64(),
        solution,
    })
}

/// The largest certified `τ2` of one order for a given `τ1` and rate bound.
#[derive(Clone, Debug, Serialize)]
pub struct MaxTauMax {
    /// The Bessel–Legendre order `N`.
    pub order: usize,
    /// The given `τ1`.
    pub tau_min: f64,
    /// The given rate bound.
    pub rate: RateBound,
    /// The largest `τ2` that passed verification (`None` if none did).
    pub certified: Option<f64>,
    /// The smallest tested `τ2` above `certified` that failed.
    pub failed_above: Option<f64>,
    /// The search's upper bracket: no certificate can exceed it (the constant delays of the
    /// range must all be stable, so it is the end of the exact stability window containing `τ1`).
    pub upper: f64,
    /// The LMI margin `ε` used ([`TvdSettings::margin`]).
    pub margin: f64,
    /// The search's relative tolerance used ([`TvdSettings::rel_tol`]).
    pub rel_tol: f64,
    /// Every `(τ2, certified)` tested, in order.
    pub tested: Vec<(f64, bool)>,
    /// Wall-clock time of the search, in s.
    pub seconds: f64,
}

impl MaxTauMax {
    /// The report of a search from its tests: `certified` is the largest `τ2` that passed,
    /// `failed_above` the smallest failure above it.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn from_tests(
        order: usize,
        tau_min: f64,
        rate: RateBound,
        upper: f64,
        settings: &TvdSettings,
        tested: Vec<(f64, bool)>,
        started: Instant,
    ) -> Self {
        let certified = tested.iter().filter(|t| t.1).map(|t| t.0).reduce(f64::max);
        let failed_above = tested.iter().filter(|&&(v, ok)| !ok && certified.is_none_or(|p| v > p)).map(|t| t.0).reduce(f64::min);
        MaxTauMax {
            order,
            tau_min,
            rate,
            certified,
            failed_above,
            upper,
            margin: settings.margin,
            rel_tol: settings.rel_tol,
            tested,
            seconds: started.elapsed().as_secs_f64(),
        }
    }
}

/// Bisects for the largest certified `τ2 ∈ (τ1, upper]`: `upper·(1 − rel_tol)` first (high orders
/// usually pass there), then midpoints until `hi − lo ≤ rel_tol · hi`. Assumes the certified set
/// of `τ2` is an interval above `τ1` (the ranges are nested, so a certificate for `[τ1, τ2]`
/// certifies every smaller range only if the functional carries over, which it need not);
/// only verified points are ever reported.
pub fn max_certified_tau_max(
    system: &LkfSystem,
    order: usize,
    tau_min: f64,
    rate: RateBound,
    upper: f64,
    settings: &TvdSettings,
) -> Result<MaxTauMax, TvdError> {
    max_certified_tau_max_from(system, order, tau_min, rate, upper, None, settings)
}

/// [`max_certified_tau_max`] with a hint tried first (e.g. the previous order's value, which the
/// nesting of the orders makes likely to pass): it becomes the lower bracket if it passes.
pub(super) fn max_certified_tau_max_from(
    system: &LkfSystem,
    order: usize,
    tau_min: f64,
    rate: RateBound,
    upper: f64,
    hint: Option<f64>,
    settings: &TvdSettings,
) -> Result<MaxTauMax, TvdError> {
    max_common_tau_max(std::slice::from_ref(system), order, tau_min, rate, upper, hint, settings)
}

/// [`max_certified_tau_max_from`] for one functional common to all of `systems` (arbitrary
/// switching among them).
pub(super) fn max_common_tau_max(
    systems: &[LkfSystem],
    order: usize,
    tau_min: f64,
    rate: RateBound,
    upper: f64,
    hint: Option<f64>,
    settings: &TvdSettings,
) -> Result<MaxTauMax, TvdError> {
    DelayRange::new(tau_min, upper, rate)?;
    let started = Instant::now();
    let mut passes = |tau_max: f64| Ok(check_common(systems, order, &DelayRange::new(tau_min, tau_max, rate)?, settings)?.certified);
    let mut lo = tau_min;
    let mut hinted = None;
    if let Some(h) = hint.filter(|&h| h > tau_min && h < upper) {
        let ok = passes(h)?;
        hinted = Some((h, ok));
        if ok {
            lo = h;
        }
    }
    let mut search = bisect_largest(lo, upper, settings.rel_tol, &mut passes)?;
    if let Some((h, ok)) = hinted {
        search.tested.insert(0, (h, ok));
        if ok && search.passed.is_none() {
            search.passed = Some(h);
        }
        if !ok && search.passed.is_none_or(|p| h > p) {
            search.failed_above = Some(search.failed_above.map_or(h, |f| f.min(h)));
        }
    }
    Ok(MaxTauMax {
        order,
        tau_min,
        rate,
        certified: search.passed,
        failed_above: search.failed_above,
        upper,
        margin: settings.margin,
        rel_tol: settings.rel_tol,
        tested: search.tested,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// Relative steps above a known passing `τ2` at which [`max_common_tau_max_warm`] looks for the
/// first failure: the next order's value is usually within a few percent of the previous one's.
pub(super) const WARM_EXPANSION: [f64; 4] = [0.005, 0.02, 0.08, 0.32];

/// `max_common_tau_max` with a warm bracket, for sets of systems whose every solve is
/// expensive. `known` (e.g. the previous order's certified value) is solved at this order first;
/// when it passes, the first failure above it is looked for at `known·(1 + d)`, `d` in
/// `WARM_EXPANSION` (below `upper`), and the bracket so found is bisected until
/// `hi − lo ≤ rel_tol · hi`. Without `known`, or when it fails, `(tau_min, upper)` (or
/// `(tau_min, known)`) is bisected directly: no first test at the top, which a set almost never
/// reaches. The same report and guarantee as `max_common_tau_max`: the certified value is the
/// largest tested `τ2` that passed verification, nothing untested is claimed, and the search
/// assumes the certified `τ2` form an interval.
pub fn max_common_tau_max_warm(
    systems: &[LkfSystem],
    order: usize,
    tau_min: f64,
    rate: RateBound,
    upper: f64,
    known: Option<f64>,
    settings: &TvdSettings,
) -> Result<MaxTauMax, TvdError> {
    DelayRange::new(tau_min, upper, rate)?;
    let started = Instant::now();
    let mut tested: Vec<(f64, bool)> = Vec::new();
    let mut test = |tau_max: f64| -> Result<bool, TvdError> {
        let ok = check_common(systems, order, &DelayRange::new(tau_min, tau_max, rate)?, settings)?.certified;
        tested.push((tau_max, ok));
        Ok(ok)
    };
    let (mut pass, mut fail) = (tau_min, upper);
    if let Some(k) = known.filter(|&k| k > tau_min && k < upper) {
        if test(k)? {
            pass = k;
            for d in WARM_EXPANSION {
                let t = k * (1.0 + d);
                if t >= upper * (1.0 - settings.rel_tol) {
                    break;
                }
                if test(t)? {
                    pass = t;
                } else {
                    fail = t;
                    break;
                }
            }
        } else {
            fail = k;
        }
    }
    let smallest = tau_min + crate::lkf::MIN_RELATIVE_DELAY * (upper - tau_min);
    crate::search::bisect_between(pass, fail, |p, f| f - p <= settings.rel_tol * f.abs() || f <= smallest, &mut test)?;
    Ok(MaxTauMax::from_tests(order, tau_min, rate, upper, settings, tested, started))
}

/// What [`bisect_largest`] found: the largest value that passed, the smallest failure above it,
/// and every test in order.
#[derive(Clone, Debug, Default)]
pub(super) struct BisectionTests {
    pub passed: Option<f64>,
    pub failed_above: Option<f64>,
    pub tested: Vec<(f64, bool)>,
}

/// The largest `v ∈ (lo, hi]` for which `passes(v)`, assuming the passing set is an interval
/// starting at `lo`: `hi·(1 − rel_tol)` first (high orders usually pass there), then midpoints
/// until `hi − lo ≤ rel_tol · hi`, or [`crate::lkf::MAX_BISECTIONS`] steps (the shared loop
/// [`crate::lkf`] bisects with), or the bracket shrinks below
/// 10⁻⁶ of its width above `lo`. Only tested values are reported.
pub(super) fn bisect_largest(
    lo: f64,
    hi: f64,
    rel_tol: f64,
    mut passes: impl FnMut(f64) -> Result<bool, TvdError>,
) -> Result<BisectionTests, TvdError> {
    let mut out = BisectionTests::default();
    let mut test = |v: f64, out: &mut BisectionTests| -> Result<bool, TvdError> {
        let ok = passes(v)?;
        out.tested.push((v, ok));
        if ok {
            out.passed = Some(v);
        }
        Ok(ok)
    };
    let (floor, mut lo, mut hi) = (lo, lo, hi);
    let top = hi - rel_tol * hi.abs();
    if top > lo {
        if test(top, &mut out)? {
            lo = top;
        } else {
            hi = top;
        }
    }
    let smallest = floor + 1e-6 * (hi - floor);
    crate::search::bisect_between(lo, hi, |p, f| f - p <= rel_tol * f.abs() || f <= smallest, |v| test(v, &mut out))?;
    let passed = out.passed;
    out.failed_above = out.tested.iter().filter(|&&(v, ok)| !ok && passed.is_none_or(|p| v > p)).map(|t| t.0).reduce(f64::min);
    Ok(out)
}

/// The end of the exact stability window (of constant delays) that contains `tau_min`: every
/// constant delay in `[τ1, τ2]` is one of the delay profiles a certificate covers, so no
/// certified `τ2` can exceed it. `h_cap` when the window is unbounded; `Err(note)` when `τ1` is in
/// no window (then nothing can be certified).
pub fn upper_bracket(report: &DelayMarginReport, tau_min: f64, h_cap: f64) -> Result<(f64, BracketKind), String> {
    let inside = |w: &&StabilityWindow| (w.start < tau_min || (w.start == 0.0 && tau_min == 0.0)) && w.end.is_none_or(|e| tau_min < e);
    match report.stability_windows.iter().find(inside) {
        Some(StabilityWindow { end: Some(e), .. }) => Ok((*e, BracketKind::Exact)),
        Some(StabilityWindow { end: None, .. }) if report.windows_horizon.is_none() => Ok((h_cap.max(2.0 * tau_min), BracketKind::Cap)),
        Some(_) => Err(format!(
            "the exact analysis enumerated the stability windows only up to {}: no upper bracket above tau_min",
            crate::report::number(report.windows_horizon.unwrap_or(f64::NAN))
        )),
        None => Err(format!(
            "not certifiable: the system is not asymptotically stable for the constant delay tau_min = {} (no exact stability \
             window contains it), so no delay range starting there can be certified",
            crate::report::number(tau_min)
        )),
    }
}

/// The largest certified `τ2` of orders `0..=max_order` for `τ1 = tau_min` and a rate bound.
#[derive(Clone, Debug, Serialize)]
pub struct TimeVaryingReport {
    /// The given `τ1`.
    pub tau_min: f64,
    /// The given rate bound.
    pub rate: RateBound,
    /// The bracket (the exact window's end, or the cap) and its kind (`exact`, `cap`).
    pub upper: Option<f64>,
    /// The kind of `upper`: `exact` or `cap`; `None` with it.
    pub upper_kind: Option<BracketKind>,
    /// One search per order, `0..=max_order` (empty when nothing was searched).
    pub orders: Vec<MaxTauMax>,
    /// Why nothing was searched, when that is known before solving.
    pub note: Option<String>,
}

impl TimeVaryingReport {
    /// The certified `τ2` per order (`None` where nothing passed).
    pub fn by_order(&self) -> Vec<Option<f64>> {
        self.orders.iter().map(|m| m.certified).collect()
    }
}

/// [`max_certified_tau_max`] for every order up to `max_order`, bracketed by the exact analysis
/// `report` of the constant-delay system ([`upper_bracket`]).
pub fn time_varying_hierarchy(
    system: &LkfSystem,
    max_order: usize,
    tau_min: f64,
    rate: RateBound,
    report: &DelayMarginReport,
    settings: &TvdSettings,
) -> Result<TimeVaryingReport, TvdError> {
    if max_order > MAX_ORDER {
        return Err(TvdError::InvalidOrder(max_order));
    }
    let mut out = TimeVaryingReport { tau_min, rate, upper: None, upper_kind: None, orders: Vec::new(), note: None };
    match upper_bracket(report, tau_min, settings.h_cap) {
        Err(note) => out.note = Some(note),
        Ok((upper, kind)) => {
            out.upper = Some(upper);
            out.upper_kind = Some(kind);
            for order in 0..=max_order {
                let hint = out.orders.last().and_then(|m: &MaxTauMax| m.certified);
                out.orders.push(max_certified_tau_max_from(system, order, tau_min, rate, upper, hint, settings)?);
            }
        }
    }
    Ok(out)
}

/// What a sampled-measurement search looked for.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SampledQuantity {
    /// The largest transport delay `τ` for a given period.
    Delay,
    /// The largest sampling period `T_s` for a given transport delay.
    Period,
}

/// The largest certified `τ` (for a period) or `T_s` (for a delay) of sampled, delayed and
/// possibly lost measurements ([`DelayRange::sampled`]), at one order.
#[derive(Clone, Debug, Serialize)]
pub struct SampledSearch {
    /// The Bessel–Legendre order `N`.
    pub order: usize,
    /// What was searched for: the delay or the period.
    pub quantity: SampledQuantity,
    /// The given period (quantity `delay`) or the given delay (quantity `period`).
    pub given: f64,
    /// Consecutive lost packets allowed (the last received value is held).
    pub max_drops: u32,
    /// The largest value of `quantity` that passed verification.
    pub certified: Option<f64>,
    /// The smallest tested value above `certified` that failed.
    pub failed_above: Option<f64>,
    /// The search's upper bracket for `quantity` (from the exact window: every constant delay in
    /// the range must be stable).
    pub upper: f64,
    /// Every `(value, certified)` tested, in order.
    pub tested: Vec<(f64, bool)>,
    /// Wall-clock time of the search, in s.
    pub seconds: f64,
}

/// The largest `τ ∈ [0, upper − (d+1)T_s)` with `[τ, τ + (d+1)T_s]` certified (rate unknown), where
/// `upper` bounds every certifiable range (the end of the first exact stability window). `None`
/// when even `τ = 0` fails.
pub fn max_certified_sampled_delay(
    system: &LkfSystem,
    order: usize,
    period: f64,
    max_drops: u32,
    upper: f64,
    settings: &TvdSettings,
) -> Result<SampledSearch, TvdError> {
    let started = Instant::now();
    let width = DelayRange::sampled(0.0, period, max_drops)?.tau_max;
    let mut passes = |tau: f64| Ok(check_time_varying(system, order, &DelayRange::sampled(tau, period, max_drops)?, settings)?.certified);
    let bracket = upper - width;
    let search = if bracket <= 0.0 {
        BisectionTests { failed_above: Some(0.0), ..BisectionTests::default() }
    } else if passes(0.0)? {
        let mut s = bisect_largest(0.0, bracket, settings.rel_tol, &mut passes)?;
        s.tested.insert(0, (0.0, true));
        s.passed = s.passed.or(Some(0.0));
        s
    } else {
        BisectionTests { failed_above: Some(0.0), tested: vec![(0.0, false)], ..BisectionTests::default() }
    };
    Ok(SampledSearch {
        order,
        quantity: SampledQuantity::Delay,
        given: period,
        max_drops,
        certified: search.passed,
        failed_above: search.failed_above,
        upper: bracket.max(0.0),
        tested: search.tested,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// The largest period `T_s` with `[τ, τ + (d+1)T_s]` certified (rate unknown); `upper` is the end
/// of the exact stability window containing `τ`.
pub fn max_certified_sample_period(
    system: &LkfSystem,
    order: usize,
    tau: f64,
    max_drops: u32,
    upper: f64,
    settings: &TvdSettings,
) -> Result<SampledSearch, TvdError> {
    let m = max_certified_tau_max(system, order, tau, RateBound::Unknown, upper, settings)?;
    let per_period = f64::from(max_drops) + 1.0;
    let to_period = |tau_max: f64| (tau_max - tau) / per_period;
    Ok(SampledSearch {
        order,
        quantity: SampledQuantity::Period,
        given: tau,
        max_drops,
        certified: m.certified.map(to_period),
        failed_above: m.failed_above.map(to_period),
        upper: to_period(upper),
        tested: m.tested.iter().map(|&(h, ok)| (to_period(h), ok)).collect(),
        seconds: m.seconds,
    })
}

/// The nominal tracking loop of `graph` with the delayed output `y = Kp e_p + Kv e_v` of every
/// vehicle (`m = n`): `B_d = [0; −diag(b)]`, `C = [Kp I, Kv I]`, so `B_d C = A1` exactly and `C`
/// does not depend on the graph. Loops on different graphs (same `n`) then share the shape a
/// common functional needs ([`tvd_problem_common`]).
pub fn tracking_all_outputs(graph: &crate::Graph, kp: f64, kv: f64) -> Result<LkfSystem, TvdError> {
    let n = graph.n();
    if n > crate::lkf::TRACKING_MAX_N {
        return Err(LkfError::TooLarge { n, limit: crate::lkf::TRACKING_MAX_N }.into());
    }
    let full = crate::delay::tracking_delay_system(graph, kp, kv).map_err(LkfError::from)?;
    let b = graph.informed();
    let mut bd = DMatrix::zeros(2 * n, n);
    let mut c = DMatrix::zeros(n, 2 * n);
    for i in 0..n {
        bd[(n + i, i)] = -b[i];
        c[(i, i)] = kp;
        c[(i, n + i)] = kv;
    }
    Ok(LkfSystem::factored(full.a, bd, c)?)
}
