//! The target (3): a double integrator `ṗ0 = v0`, `v̇0 = a0(t)`, with the acceleration of each
//! axis linear in known basis functions, `a0(t) = φ(t)ᵀ w` (4). The basis is data: each term is
//! `sin(ω t)`, `cos(ω t)` or a constant, with its weight (the true w the estimators try to learn).

use serde::{Deserialize, Serialize};

use super::SimError;

/// The function of one basis term.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BasisKind {
    /// `sin(ω t)`.
    Sin,
    /// `cos(ω t)`.
    Cos,
    /// The constant 1.
    Const,
}

/// One basis term as written in a scenario: `{"kind": "sin", "omega_pi": 0.02, "weight": 0.2}`
/// is `0.2 sin(0.02 π t)`. Give the angular frequency as `omega` [rad/s] or as `omega_pi`
/// (multiples of π rad/s), not both; `const` takes neither.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct BasisTermSpec {
    /// The function.
    pub kind: BasisKind,
    /// The angular frequency [rad/s].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub omega: Option<f64>,
    /// The angular frequency in multiples of π rad/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub omega_pi: Option<f64>,
    /// The true weight w_k [m/s²].
    pub weight: f64,
}

/// A validated term: kind, angular frequency [rad/s] and weight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BasisTerm {
    /// The function.
    pub kind: BasisKind,
    /// The angular frequency [rad/s] (0 for `const`).
    pub omega: f64,
    /// The true weight w_k [m/s²].
    pub weight: f64,
}

impl BasisTermSpec {
    /// Checks the term (a finite weight; exactly one of `omega`, `omega_pi` for `sin`/`cos`,
    /// neither for `const`) and converts it; `axis` and `index` name it in the error.
    pub(crate) fn resolve(&self, axis: &str, index: usize) -> Result<BasisTerm, SimError> {
        let at = || format!("target.acceleration.{axis}[{index}]");
        if !self.weight.is_finite() {
            return Err(SimError::Input(format!("{}: weight {} is not finite", at(), self.weight)));
        }
        let omega = match (self.kind, self.omega, self.omega_pi) {
            (BasisKind::Const, None, None) => 0.0,
            (BasisKind::Const, _, _) => return Err(SimError::Input(format!("{}: a `const` term takes no `omega`/`omega_pi`", at()))),
            (_, Some(w), None) => w,
            (_, None, Some(w)) => w * std::f64::consts::PI,
            (_, Some(_), Some(_)) => return Err(SimError::Input(format!("{}: give `omega` or `omega_pi`, not both", at()))),
            (_, None, None) => return Err(SimError::Input(format!("{}: a `sin`/`cos` term needs `omega` or `omega_pi`", at()))),
        };
        if !omega.is_finite() {
            return Err(SimError::Input(format!("{}: angular frequency {omega} is not finite", at())));
        }
        Ok(BasisTerm { kind: self.kind, omega, weight: self.weight })
    }
}

impl BasisTerm {
    /// φ_k(t).
    #[inline]
    pub fn value(&self, t: f64) -> f64 {
        match self.kind {
            BasisKind::Sin => (self.omega * t).sin(),
            BasisKind::Cos => (self.omega * t).cos(),
            BasisKind::Const => 1.0,
        }
    }
}

/// The basis of one axis.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AxisBasis {
    /// The terms, in the order of the axis's w.
    pub terms: Vec<BasisTerm>,
}

impl AxisBasis {
    /// Number of basis functions (length of this axis's w).
    pub fn len(&self) -> usize {
        self.terms.len()
    }

    /// Whether the axis has no basis function (zero target acceleration).
    pub fn is_empty(&self) -> bool {
        self.terms.is_empty()
    }

    /// Writes φ(t) into `out` (length `len()`).
    #[inline]
    pub fn eval(&self, t: f64, out: &mut [f64]) {
        for (o, term) in out.iter_mut().zip(&self.terms) {
            *o = term.value(t);
        }
    }

    /// a0(t) = φ(t)ᵀ w.
    #[inline]
    pub fn acceleration(&self, t: f64) -> f64 {
        self.terms.iter().map(|term| term.weight * term.value(t)).sum()
    }

    /// The true weights w.
    pub fn weights(&self) -> Vec<f64> {
        self.terms.iter().map(|term| term.weight).collect()
    }

    /// Closed-form position of the target along this axis, `p0(0) + v0(0) t + ∫∫ a0`, used by
    /// tests as an independent check of the integrator.
    pub fn exact_position(&self, p0: f64, v0: f64, t: f64) -> f64 {
        let twice_integrated: f64 = self
            .terms
            .iter()
            .map(|term| {
                let w = term.omega;
                term.weight
                    * match term.kind {
                        BasisKind::Const => 0.5 * t * t,
                        BasisKind::Sin if w == 0.0 => 0.0,
                        BasisKind::Sin => t / w - (w * t).sin() / (w * w),
                        BasisKind::Cos if w == 0.0 => 0.5 * t * t,
                        BasisKind::Cos => (1.0 - (w * t).cos()) / (w * w),
                    }
            })
            .sum();
        p0 + v0 * t + twice_integrated
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn term(kind: BasisKind, omega_pi: Option<f64>, weight: f64) -> BasisTermSpec {
        BasisTermSpec { kind, omega: None, omega_pi, weight }
    }

    #[test]
    fn example1_x_axis_input_is_expressible() {
        // Example 1: a0x = 0.2 sin(0.02πt) + 0.1 cos(0.01πt).
        let basis = AxisBasis {
            terms: vec![
                term(BasisKind::Sin, Some(0.02), 0.2).resolve("x", 0).unwrap(),
                term(BasisKind::Cos, Some(0.01), 0.1).resolve("x", 1).unwrap(),
            ],
        };
        let t = 17.3;
        let pi = std::f64::consts::PI;
        let expected = 0.2 * (0.02 * pi * t).sin() + 0.1 * (0.01 * pi * t).cos();
        assert!((basis.acceleration(t) - expected).abs() < 1e-15);
        assert_eq!(basis.weights(), vec![0.2, 0.1]);
    }

    #[test]
    fn malformed_terms_are_rejected() {
        assert!(term(BasisKind::Sin, None, 1.0).resolve("x", 0).unwrap_err().to_string().contains("x[0]"));
        assert!(term(BasisKind::Const, Some(1.0), 1.0).resolve("y", 2).unwrap_err().to_string().contains("y[2]"));
        let both = BasisTermSpec { kind: BasisKind::Cos, omega: Some(1.0), omega_pi: Some(1.0), weight: 1.0 };
        assert!(both.resolve("x", 0).unwrap_err().to_string().contains("not both"));
    }

    #[test]
    fn exact_position_has_the_basis_as_second_derivative() {
        let basis = AxisBasis {
            terms: vec![
                BasisTerm { kind: BasisKind::Sin, omega: 0.3, weight: 0.7 },
                BasisTerm { kind: BasisKind::Cos, omega: 1.1, weight: -0.4 },
                BasisTerm { kind: BasisKind::Const, omega: 0.0, weight: 0.05 },
            ],
        };
        let (h, t) = (1e-3, 4.2);
        let p = |t| basis.exact_position(1.0, 0.5, t);
        let second = (p(t + h) - 2.0 * p(t) + p(t - h)) / (h * h);
        assert!((second - basis.acceleration(t)).abs() < 1e-5, "{second}");
        let first = (p(h) - p(-h)) / (2.0 * h);
        assert!((first - 0.5).abs() < 1e-6 && p(0.0) == 1.0);
    }
}
