//! Characteristic roots of `ẋ = A x + A_d x(t − τ)` by Chebyshev spectral discretization of the
//! infinitesimal generator of the solution semigroup (Breda, Maset & Vermiglio, "Pseudospectral
//! differencing methods for characteristic roots of delay differential equations", SIAM J. Sci.
//! Comput. 27(2), 2005).
//!
//! The state is the history segment `u(θ)`, θ ∈ [−τ, 0]; the generator is `u ↦ u'` with the
//! boundary condition `u'(0) = A u(0) + A_d u(−τ)`. Collocating at the Chebyshev extremal nodes
//! `θ_j = τ (cos(jπ/N) − 1)/2`, j = 0..N (θ₀ = 0, θ_N = −τ), gives the `n(N+1)` square matrix
//! whose first block row is `[A, 0, …, 0, A_d]` and whose other block rows are the scaled
//! differentiation matrix `(2/τ) D ⊗ I`. Its rightmost eigenvalues converge spectrally to the
//! rightmost characteristic roots. This is independent of the frequency sweep: it is what the
//! tests use to check margins and windows.

use faer::c64;
use faer::Mat;
use nalgebra::DMatrix;

use super::linalg::{real_eigenvalues, to_faer};
use super::{DelayError, DelaySystem};

/// Chebyshev differentiation matrix on the nodes `x_j = cos(jπ/N)` (Trefethen, Spectral Methods
/// in MATLAB, 2000, `cheb.m`), with the negative-sum trick for the diagonal.
fn chebyshev_differentiation(n_cells: usize) -> (Vec<f64>, Vec<Vec<f64>>) {
    let n = n_cells;
    let x: Vec<f64> = (0..=n).map(|j| (std::f64::consts::PI * j as f64 / n as f64).cos()).collect();
    let c = |j: usize| if j == 0 || j == n { 2.0 } else { 1.0 };
    let mut d = vec![vec![0.0; n + 1]; n + 1];
    for i in 0..=n {
        for j in 0..=n {
            if i != j {
                let sign = if (i + j) % 2 == 0 { 1.0 } else { -1.0 };
                d[i][j] = c(i) / c(j) * sign / (x[i] - x[j]);
            }
        }
        d[i][i] = -(0..=n).filter(|&j| j != i).map(|j| d[i][j]).sum::<f64>();
    }
    (x, d)
}

/// Approximate characteristic roots at delay `tau`, sorted by decreasing real part, from `nodes`
/// Chebyshev cells (`nodes + 1` collocation points). Only the rightmost ones are accurate; take
/// `nodes` ≳ 20 + 2·τ·|s| for a root `s` (check by doubling it). At `tau = 0` these are the
/// eigenvalues of `A + A_d`.
pub fn rightmost_roots(system: &DelaySystem, tau: f64, nodes: usize) -> Result<Vec<c64>, DelayError> {
    rightmost_roots_factored(&system.a, &system.ad, None, tau, nodes)
}

/// [`rightmost_roots`] for `ẋ = A x + B_d y(t − τ)`, `y = C x` (`C = None`: the identity,
/// `B_d = A_d`). Only the delayed output's history is discretized: the state is `x` and `y` at
/// the nodes `θ_1, …, θ_N` (at `θ_0 = 0`, `y = C x`), so the matrix is `n + N m` square instead
/// of `n(N + 1)`: block row `x` is `[A, 0, …, 0, B_d]`, block row `j ≥ 1` is
/// `(2/τ)[D_{j0} C, D_{j1} I_m, …, D_{jN} I_m]`. It is the same generator (its characteristic
/// equation is `det(sI − A − B_d C e^{−sτ}) = 0`), and with `C = I` the same matrix.
/// `τ (‖A‖_F + ‖B_d C‖_F)` below which [`rightmost_roots_factored`] returns the delay-free
/// eigenvalues: 10⁻¹² (the delay then moves a root by less than 10⁻¹² of its modulus).
pub(crate) const TINY_DELAY: f64 = 1e-12;

pub(crate) fn rightmost_roots_factored(
    a: &DMatrix<f64>,
    bd: &DMatrix<f64>,
    c: Option<&DMatrix<f64>>,
    tau: f64,
    nodes: usize,
) -> Result<Vec<c64>, DelayError> {
    if !tau.is_finite() || tau < 0.0 {
        return Err(DelayError::InvalidDelay(tau));
    }
    let n = a.nrows();
    let identity = DMatrix::<f64>::identity(n, n);
    let c = c.unwrap_or(&identity);
    let m = c.nrows();
    // At a delay this small against the loop's rates the discretization's 2/τ entries swamp
    // the rest (at 10⁻³⁰⁰ they overflow), while the roots that matter are those of `A + B_d C`
    // moved by about `τ ‖·‖ |s|` relative: below double precision. Those eigenvalues seed the
    // refinement on `T(s)` as well as any discretization would.
    let scale = a.norm() + (bd * c).norm();
    let mut roots = if tau == 0.0 || tau * scale < TINY_DELAY {
        real_eigenvalues(to_faer(&(a + bd * c)).as_ref())?
    } else {
        if nodes < 2 {
            return Err(DelayError::TooFewNodes(nodes));
        }
        let (_, d) = chebyshev_differentiation(nodes);
        let size = n + nodes * m;
        // y at node k ≥ 1 is entry n + (k − 1) m + r.
        let y = |k: usize, r: usize| n + (k - 1) * m + r;
        let mut g = Mat::<f64>::zeros(size, size);
        for i in 0..n {
            for j in 0..n {
                g[(i, j)] = a[(i, j)];
            }
            for r in 0..m {
                g[(i, y(nodes, r))] = bd[(i, r)];
            }
        }
        let scale = 2.0 / tau;
        for (row, drow) in d.iter().enumerate().skip(1) {
            for r in 0..m {
                for j in 0..n {
                    g[(y(row, r), j)] = scale * drow[0] * c[(r, j)];
                }
                for (col, &dij) in drow.iter().enumerate().skip(1) {
                    g[(y(row, r), y(col, r))] = scale * dij;
                }
            }
        }
        real_eigenvalues(g.as_ref())?
    };
    roots.sort_by(|a, b| b.re.total_cmp(&a.re));
    Ok(roots)
}

/// Real part of the rightmost approximate root at delay `tau` (< 0 means asymptotically stable).
pub fn spectral_abscissa(system: &DelaySystem, tau: f64, nodes: usize) -> Result<f64, DelayError> {
    Ok(rightmost_roots(system, tau, nodes)?.first().map_or(f64::NEG_INFINITY, |r| r.re))
}
