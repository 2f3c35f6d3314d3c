//! Polynomial maths, exact for the degrees involved: the shifted Legendre polynomials and the
//! coefficients `c⁰, c¹, c²` of the rates of their integrals over a moving segment (module docs
//! of `tvd`).

use nalgebra::DMatrix;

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
pub(crate) fn shifted_legendre(k: usize) -> Poly {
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
pub(crate) fn segment_coefficients(order: usize) -> [DMatrix<f64>; 3] {
    let weights: [Poly; 3] = [vec![-1.0], vec![1.0, -1.0], vec![0.0, 1.0]];
    weights.map(|w| {
        DMatrix::from_fn(order, order, |k, j| {
            let integrand = poly_mul(&poly_mul(&derivative(&shifted_legendre(k)), &w), &shifted_legendre(j));
            (2 * j + 1) as f64 * poly_integral_01(&integrand)
        })
    })
}

/// `d/dt I_k`, `k < N`, of the integral `I_k = ∫_{t−b(t)}^{t−a(t)} ℓ_k(u) y(s) ds` over a moving
/// segment (module docs): `top[k]·y(t − a) + bottom[k]·y(t − b) + Σ_j omega[(k, j)]·Ω_j`.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct IntegralRates {
    /// The coefficients of `y(t − a)`, one per `k`.
    pub top: Vec<f64>,
    /// The coefficients of `y(t − b)`, one per `k`.
    pub bottom: Vec<f64>,
    /// The coefficients of the averages `Ω_j` (`N×N`, row `k`).
    pub omega: DMatrix<f64>,
}

/// [`IntegralRates`] of order `N` for end rates `ȧ`, `ḃ`: `top = 1 − ȧ`,
/// `bottom = −(−1)^k (1 − ḃ)`, `omega = c⁰ + ḃ c¹ + ȧ c²` ([`segment_coefficients`]).
pub(crate) fn integral_rates(order: usize, a_dot: f64, b_dot: f64) -> IntegralRates {
    let [c0, c1, c2] = segment_coefficients(order);
    IntegralRates {
        top: vec![1.0 - a_dot; order],
        bottom: (0..order).map(|k| if k % 2 == 0 { -(1.0 - b_dot) } else { 1.0 - b_dot }).collect(),
        omega: c0 + c1 * b_dot + c2 * a_dot,
    }
}

/// Against independent routes: Legendre orthogonality and the moving-segment derivative formula
/// by Simpson quadrature and central differences; the fixed-delay hierarchy's coefficients.
#[cfg(test)]
mod tests {
    use super::*;
    use crate::lkf::legendre_derivative_coefficients;

    fn poly_eval(p: &[f64], u: f64) -> f64 {
        p.iter().rev().fold(0.0, |acc, c| acc * u + c)
    }

    #[test]
    fn segment_coefficients_reduce_to_the_fixed_delay_hierarchy() {
        for order in 1..=4 {
            let [c0, c1, c2] = segment_coefficients(order);
            for k in 0..order {
                let mut expected = vec![0.0; order];
                for (j, c) in legendre_derivative_coefficients(k) {
                    expected[j] = c;
                }
                for j in 0..order {
                    assert!((c0[(k, j)] - expected[j]).abs() < 1e-12, "c0[{k},{j}] = {} vs {}", c0[(k, j)], expected[j]);
                    // ℓ_k'·(1 − u) + ℓ_k'·u = ℓ_k': c¹ + c² = −c⁰.
                    assert!((c1[(k, j)] + c2[(k, j)] + c0[(k, j)]).abs() < 1e-12);
                }
            }
        }
        // ℓ_k(1) = 1, ℓ_k(0) = (−1)^k, and orthogonality ∫ℓ_jℓ_k = δ_jk/(2k+1) by Simpson's rule.
        for k in 0..6 {
            let l = shifted_legendre(k);
            assert_eq!(poly_eval(&l, 1.0), 1.0);
            assert_eq!(poly_eval(&l, 0.0), if k % 2 == 0 { 1.0 } else { -1.0 });
            for j in 0..6 {
                let lj = shifted_legendre(j);
                let v = simpson(|u| poly_eval(&l, u) * poly_eval(&lj, u), 0.0, 1.0, 2000);
                let expected = if j == k { 1.0 / (2 * k + 1) as f64 } else { 0.0 };
                assert!((v - expected).abs() < 1e-10, "<l{j}, l{k}> = {v}");
            }
        }
    }

    fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, intervals: usize) -> f64 {
        let n = intervals + intervals % 2;
        let h = (b - a) / n as f64;
        let mut s = f(a) + f(b);
        for i in 1..n {
            s += f(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        s * h / 3.0
    }

    /// `d/dt ∫_{t−b(t)}^{t−a(t)} ℓ_k(u) y(s) ds` by central differences of Simpson quadratures,
    /// against [`integral_rates`] for the near and far segments of a moving delay.
    #[test]
    fn moving_segment_rates_match_quadrature_and_finite_differences() {
        let y = |s: f64| (1.3 * s).sin() + 0.5 * (0.4 * s).cos() + 0.1 * s * s;
        let tau = |t: f64| 1.0 + 0.3 * (2.0 * t).sin();
        let tau_dot = |t: f64| 0.6 * (2.0 * t).cos();
        let (tau1, tau2) = (0.4, 1.6);
        let order = 4;
        let integral = |t: f64, a: f64, b: f64, k: usize| {
            let l = shifted_legendre(k);
            simpson(|s| poly_eval(&l, (s - t + b) / (b - a)) * y(s), t - b, t - a, 4000)
        };
        for &t in &[0.3, 1.7, 4.2] {
            // near: a = τ1, b = τ(t); far: a = τ(t), b = τ2.
            type Ends<'a> = &'a dyn Fn(f64) -> (f64, f64);
            let segments: [(Ends, f64, f64); 2] = [(&|t| (tau1, tau(t)), 0.0, tau_dot(t)), (&|t| (tau(t), tau2), tau_dot(t), 0.0)];
            for (ends, a_dot, b_dot) in segments {
                let rates = integral_rates(order, a_dot, b_dot);
                let (a, b) = ends(t);
                let omega: Vec<f64> = (0..order).map(|j| integral(t, a, b, j) / (b - a)).collect();
                for k in 0..order {
                    let dt = 1e-4;
                    let (ap, bp) = ends(t + dt);
                    let (am, bm) = ends(t - dt);
                    let numeric = (integral(t + dt, ap, bp, k) - integral(t - dt, am, bm, k)) / (2.0 * dt);
                    let formula = rates.top[k] * y(t - a)
                        + rates.bottom[k] * y(t - b)
                        + (0..order).map(|j| rates.omega[(k, j)] * omega[j]).sum::<f64>();
                    assert!((numeric - formula).abs() < 1e-6 * (1.0 + numeric.abs()), "t {t} k {k}: {numeric} vs {formula}");
                }
            }
        }
    }
}
