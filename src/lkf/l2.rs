//! A certified L2 gain of the nominal tracking loop at a fixed delay: the factored
//! Bessel–Legendre functional of [`crate::lkf`] with a disturbance input
//! (docs/derivations.md#certified-l2-gain).
//!
//! Per axis, `ẋ = A x + B_d y(t − h) + B_w w`, `y = C x`, `x = [E_p; E_v]`, `B_w = [0; I]`, and the
//! output `z = [E_p; β u]` with `u = S_v(A x + B_d y(t − h))` the feedback acceleration (`S_v`
//! the velocity rows). With `ζ_w = [ζ; w]` and the selectors of the delay certificate widened by
//! the `w` columns, `V̇ + zᵀz − γ² wᵀw ≤ ζ_wᵀ (Φ_N(h) + C_zᵀC_z − γ² E_wᵀE_w) ζ_w`; if that matrix
//! is `⪯ −εI` (with `V` positive), integrating from a zero history gives `‖z‖₂ ≤ γ ‖w‖₂`. The
//! LMI is affine in `(P, S, R, γ²)`; `γ²` is minimized, then fixed slightly above the optimum and
//! solved again for a well-centred point that the `lmi` crate's independent check must accept.
//! The returned γ is that checked value.

use nalgebra::DMatrix;
use serde::Serialize;

use lmi::{Problem, SparseMatrix};

use crate::delay::Io;
use crate::lkf::{LkfError, LkfSettings, LkfSystem, Selectors};

/// The margin ε of every LMI of the L2 certificate. Unlike the delay LMIs these are not
/// homogeneous (`zᵀz` is a constant term), so ε enters the bound: it is kept small, and reported.
pub(crate) const L2_MARGIN: f64 = 1e-7;

/// Relative increases of γ² tried, in order, until the fixed-γ² LMI verifies.
const BACKOFFS: [f64; 5] = [1e-6, 1e-5, 1e-4, 1e-3, 1e-2];

/// The certified L2 gain of one order.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CertifiedL2 {
    /// The Bessel–Legendre order `N`.
    pub order: usize,
    /// The γ whose LMI passed the independent check; `None` when none did.
    pub certified: Option<f64>,
    /// The solver's optimum of γ² (not a certificate by itself).
    pub solver_gamma_squared: Option<f64>,
    /// The relative increase of γ² that verified.
    pub backoff: Option<f64>,
    /// The margin ε of the LMIs (`L2_MARGIN`).
    pub margin: f64,
    /// LMI solves: the optimization of γ² and each fixed-γ² check tried.
    pub solves: usize,
}

impl CertifiedL2 {
    /// Nothing certified at `order`, nothing solved (e.g. a system without a performance channel).
    pub(crate) fn none(order: usize) -> Self {
        CertifiedL2 { order, certified: None, solver_gamma_squared: None, backoff: None, margin: L2_MARGIN, solves: 0 }
    }
}

/// A copy of `m` with `extra` zero columns on the right.
pub(crate) fn widen(m: &SparseMatrix, extra: usize) -> SparseMatrix {
    SparseMatrix::from_triplets(m.nrows(), m.ncols() + extra, m.iter())
}

/// `m` widened, plus the entries `extra` (absolute positions).
pub(crate) fn widen_with(m: &SparseMatrix, extra_cols: usize, extra: impl IntoIterator<Item = (usize, usize, f64)>) -> SparseMatrix {
    SparseMatrix::from_triplets(m.nrows(), m.ncols() + extra_cols, m.iter().chain(extra))
}

/// The performance channel of an L2 certificate: `ẋ = … + B_w w`, and `z` as a function of
/// `ζ_w = [ζ; w]`.
pub(crate) struct L2Channel<'a> {
    /// `B_w`, n × m_w.
    pub b_w: &'a DMatrix<f64>,
    /// The output `z = C_z ζ_w`, given `F_0` widened by `w` (`ẋ = F_0 ζ_w`) and `dim ζ`.
    pub output: &'a dyn Fn(&SparseMatrix, usize) -> DMatrix<f64>,
}

/// The tracking loop's channel: `B_w = [0; I]`, `z = [E_p; β(S_v F_0 ζ_w − w)]`.
pub(crate) fn tracking_channel_output(n: usize, beta: f64) -> impl Fn(&SparseMatrix, usize) -> DMatrix<f64> {
    move |f0: &SparseMatrix, cols: usize| {
        let mut cz: Vec<(usize, usize, f64)> = (0..n).map(|i| (i, i, 1.0)).collect();
        if beta > 0.0 {
            cz.extend(f0.iter().filter(|&(i, _, _)| i >= n).map(|(i, j, v)| (i, j, beta * v)));
            cz.extend((0..n).map(|i| (n + i, cols + i, -beta)));
        }
        let rows_z = if beta > 0.0 { 2 * n } else { n };
        SparseMatrix::from_triplets(rows_z, cols + n, cz).to_dense()
    }
}

/// The order-`N` L2 LMI at delay `h` for the channel; `gamma_squared` fixed, or `None` to
/// minimize it (then the problem's first scalar unknown is γ²).
fn l2_problem(system: &LkfSystem, channel: &L2Channel, order: usize, h: f64, gamma_squared: Option<f64>) -> Result<Problem, LkfError> {
    let (nx, m) = (system.dim(), system.delayed_dim());
    let mw = channel.b_w.ncols();
    let sel = Selectors::new(system, order, h);
    let cols = nx + (order + 1) * m;
    let w = |i: usize| cols + i;
    // ẋ gains B_w w; ẏ = C ẋ gains C B_w w.
    let bw: Vec<(usize, usize, f64)> =
        (0..nx).flat_map(|r| (0..mw).map(move |i| (r, i))).map(|(r, i)| (r, w(i), channel.b_w[(r, i)])).filter(|t| t.2 != 0.0).collect();
    let f0 = widen_with(&sel.f0, mw, bw.clone());
    let c_bw = &system.c * channel.b_w;
    let cbw: Vec<(usize, usize, f64)> =
        (0..m).flat_map(|r| (0..mw).map(move |i| (r, i))).map(|(r, i)| (r, w(i), c_bw[(r, i)])).filter(|t| t.2 != 0.0).collect();
    let f0_y = widen_with(&sel.f0_y, mw, cbw);
    let f = widen_with(&sel.f, mw, bw);
    let g = widen(&sel.g, mw);
    let cz = (channel.output)(&f0, cols);
    let ew = SparseMatrix::from_triplets(cols + mw, cols + mw, (0..mw).map(|i| (w(i), w(i), 1.0)));
    let n = mw;

    let mut pb = Problem::new();
    let gamma2 = match gamma_squared {
        None => Some(pb.scalar("gamma^2")),
        Some(_) => None,
    };
    let nz = nx + order * m;
    let (p, s, r) = (pb.symmetric("P", nz), pb.symmetric("S", m), pb.symmetric("R", m));
    let (pe, se, re) = (p.expr(), s.expr(), r.expr());
    let mut phi = pe.sandwich(g.transpose(), &f)?.he()?;
    phi = phi.add(&se.congruence(widen(&sel.e_y, n))?)?;
    phi = phi.sub(&se.congruence(widen(&sel.e_h, n))?)?;
    phi = phi.add(&re.congruence(&f0_y)?.scale(h * h))?;
    for (k, e) in sel.e_hat.iter().enumerate() {
        phi = phi.sub(&re.congruence(widen(e, n))?.scale((2 * k + 1) as f64))?;
    }
    phi = phi.add_constant(cz.transpose() * &cz)?;
    phi = match (gamma2, gamma_squared) {
        (Some(g2), _) => phi.sub(&g2.expr().kron_right(&ew))?,
        (None, Some(value)) => phi.add_constant(ew.scaled(-value))?,
        (None, None) => unreachable!("gamma^2 is either a variable or fixed"),
    };
    pb.negative_definite("dV/dt + z'z - gamma^2 w'w", phi, L2_MARGIN)?;
    // V > 0 as in the delay certificate: P + diag(0, S, 3S, …)/h.
    let mut pos = pe;
    for k in 0..order {
        let pick = SparseMatrix::from_triplets(m, nz, (0..m).map(|i| (i, nx + k * m + i, 1.0)));
        pos = pos.add(&se.congruence(pick)?.scale((2 * k + 1) as f64 / h))?;
    }
    pb.positive_definite("V>0", pos, L2_MARGIN)?;
    pb.positive_definite("S", se, L2_MARGIN)?;
    pb.positive_definite("R", re, L2_MARGIN)?;
    if let Some(g2) = gamma2 {
        pb.minimize(g2.expr())?;
    }
    Ok(pb)
}

/// A generic system's channel: `z = [C, 0, …, 0, D] ζ_w` (`n` the state's dimension).
pub(crate) fn system_channel_output(io: &Io, n: usize) -> impl Fn(&SparseMatrix, usize) -> DMatrix<f64> + '_ {
    move |_: &SparseMatrix, cols: usize| {
        let mut cz = DMatrix::zeros(io.c.nrows(), cols + io.d.ncols());
        cz.view_mut((0, 0), (io.c.nrows(), n)).copy_from(&io.c);
        cz.view_mut((0, cols), (io.d.nrows(), io.d.ncols())).copy_from(&io.d);
        cz
    }
}

/// γ² minimized, then fixed just above the optimum until the independent check accepts it.
pub(crate) fn certified_l2_gain_of(
    system: &LkfSystem,
    channel: &L2Channel,
    tau: f64,
    order: usize,
    settings: &LkfSettings,
) -> Result<CertifiedL2, LkfError> {
    let none = |solves, solver_gamma_squared| CertifiedL2 {
        order,
        certified: None,
        solver_gamma_squared,
        backoff: None,
        margin: L2_MARGIN,
        solves,
    };
    let optimum = l2_problem(system, channel, order, tau, None)?.solve(&settings.solver)?;
    let Some(gamma2) = optimum.point().first().copied().filter(|g| g.is_finite() && *g > 0.0) else {
        return Ok(none(1, None));
    };
    for (k, backoff) in BACKOFFS.iter().enumerate() {
        let fixed = gamma2 * (1.0 + backoff);
        if l2_problem(system, channel, order, tau, Some(fixed))?.solve(&settings.solver)?.certified() {
            return Ok(CertifiedL2 {
                order,
                certified: Some(fixed.sqrt()),
                solver_gamma_squared: Some(gamma2),
                backoff: Some(*backoff),
                margin: L2_MARGIN,
                solves: k + 2,
            });
        }
    }
    Ok(none(1 + BACKOFFS.len(), Some(gamma2)))
}
