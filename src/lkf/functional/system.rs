//! The factored delay system `ẋ = A x + B_d y(t − h)`, `y = C x` the functional is built on:
//! from a generic delay system, from factors, or from the nominal tracking loop (with or without
//! the integrator).

use super::*;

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
pub(super) fn place(rows: usize, cols: usize, blocks: &[(usize, usize, &DMatrix<f64>)]) -> SparseMatrix {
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
