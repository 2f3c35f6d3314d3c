//! The LMIs: where each block of `ζ` sits ([`Layout`]), the derivative conditions at the
//! vertices of `(τ, τ̇)` for one or several systems, the reciprocally convex combination and
//! positivity ([`tvd_problem_common`]); and the tracking loop in the shape they need.

use lmi::{Expr, Problem};
use nalgebra::DMatrix;

use super::polynomial::{integral_rates, segment_coefficients};
use super::{DelayRange, TvdError, MAX_ORDER};
use crate::lkf::{LkfError, LkfSystem};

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
pub(crate) fn tvd_problem_subset(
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
