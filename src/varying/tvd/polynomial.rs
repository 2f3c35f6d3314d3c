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
