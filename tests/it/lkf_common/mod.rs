//! Shared by the LKF tests: an independent dense re-assembly of the Bessel–Legendre LMI.

use nalgebra::DMatrix;

/// `Φ_N(h)` and `P + diag(0_n, S, 3S, …)/h` for `ẋ = A x + B_d y(t−h)`, `y = C x`, rebuilt
/// block by block from the derivation in src/lkf/functional/'s docs with dense nalgebra code, independent
/// of the module's selectors. `ζ = [x; y(t−h); Ω_0; …; Ω_{N−1}]`.
#[allow(clippy::too_many_arguments)]
pub fn rebuild(
    a: &DMatrix<f64>,
    bd: &DMatrix<f64>,
    c: &DMatrix<f64>,
    order: usize,
    h: f64,
    p: &DMatrix<f64>,
    s: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> (DMatrix<f64>, DMatrix<f64>) {
    let (n, m) = (a.nrows(), c.nrows());
    let dim = n + (order + 1) * m;
    let om = |j: usize| n + m + j * m;
    let id = DMatrix::<f64>::identity(m, m);
    let put = |target: &mut DMatrix<f64>, row: usize, col: usize, b: &DMatrix<f64>| {
        target.view_mut((row, col), (b.nrows(), b.ncols())).copy_from(b);
    };
    // ẋ = F_0 ζ, ẏ = C F_0 ζ.
    let mut f0 = DMatrix::zeros(n, dim);
    put(&mut f0, 0, 0, a);
    put(&mut f0, 0, n, bd);
    let f0y = c * &f0;
    // ∫ L_k ẏ = y − (−1)^k y_h − 2 Σ_{j<k, k−j odd} (2j+1) Ω_j.
    let e_hat = |k: usize| {
        let mut e = DMatrix::zeros(m, dim);
        put(&mut e, 0, 0, c);
        put(&mut e, 0, n, &(&id * -(-1f64).powi(k as i32)));
        for j in 0..k {
            if (k - j) % 2 == 1 {
                put(&mut e, 0, om(j), &(&id * (-2.0 * (2 * j + 1) as f64)));
            }
        }
        e
    };
    let nz = n + order * m;
    let mut g = DMatrix::zeros(nz, dim);
    let mut f = DMatrix::zeros(nz, dim);
    put(&mut g, 0, 0, &DMatrix::identity(n, n));
    put(&mut f, 0, 0, &f0);
    for k in 0..order {
        put(&mut g, n + k * m, om(k), &(&id * h));
        put(&mut f, n + k * m, 0, &e_hat(k));
    }
    let mut ey = DMatrix::zeros(m, dim);
    put(&mut ey, 0, 0, c);
    let mut eh = DMatrix::zeros(m, dim);
    put(&mut eh, 0, n, &id);
    let gpf = g.transpose() * p * &f;
    let mut phi = &gpf + gpf.transpose() + ey.transpose() * s * &ey - eh.transpose() * s * &eh + f0y.transpose() * r * &f0y * (h * h);
    for k in 0..=order {
        let e = e_hat(k);
        phi -= e.transpose() * r * &e * (2 * k + 1) as f64;
    }
    let mut pos = p.clone();
    for k in 0..order {
        let mut v = pos.view_mut((n + k * m, n + k * m), (m, m));
        v += s * ((2 * k + 1) as f64 / h);
    }
    (phi, pos)
}
