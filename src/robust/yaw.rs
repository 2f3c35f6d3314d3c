//! The heading loop's invariant ellipsoid (docs/robustness.md#the-heading-loop).
//!
//! The simulator holds the heading with `a_r = −k_p ψ̃ − k_d r` (`ψ̃ = ψ − ψ_d`), so with the
//! residual `|Δ_r| ≤ w̄` the heading error obeys `ẋ = A x + b Δ_r`, `x = (ψ̃, r)`,
//! `A = [[0, 1], [−k_p, −k_d]]`, `b = (0, 1)`. A quadratic `V = xᵀPx` with
//! `[[AᵀP + PA + αP, P b w̄], [w̄ bᵀP, −α]] ⪯ 0` gives `V̇ ≤ −α (V − 1)` (the S-procedure for
//! `|Δ_r/w̄| ≤ 1`; Boyd et al., *Linear Matrix Inequalities in System and Control Theory*,
//! SIAM 1994, §6.1.3), so `{V ≤ max(1, V(0))}` is invariant and every linear output `gᵀx`
//! stays below `√(max(1, V(0)) gᵀP⁻¹g)`. The LMI is solved on a grid of α (for the smallest
//! bound on `r`) with `x0ᵀ P x0 ≤ 1`, and the point is checked by `lmi`.
//!
//! With heading integral action `k_i > 0` (an extension beyond the paper: the PID autopilot of
//! Fossen, *Handbook of Marine Craft Hydrodynamics and Motion Control*, Wiley 2011, §12) the law
//! is `a_r = −k_p ψ̃ − k_d r − k_i ∫ψ̃` and the same LMI is posed on the 3-state loop
//! `x = (∫ψ̃, ψ̃, r)`, `A = [[0, 1, 0], [0, 0, 1], [−k_i, −k_p, −k_d]]`, `b = (0, 0, 1)`, Hurwitz
//! iff `k_d k_p > k_i` (Routh–Hurwitz of `s³ + k_d s² + k_p s + k_i`). The integrator starts at
//! 0, as in the simulator; `|a_r|` is bounded by the output `(k_i, k_p, k_d)·x` of the same set.

use lmi::{Expr, Problem, Relation, SolverSettings, SparseMatrix};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// Margin of the heading-loop LMIs (reported).
pub(crate) const YAW_MARGIN: f64 = 1e-9;
/// Relative increases of the bound on `r²` tried, in order, when the PID loop's optimum does
/// not verify.
const YAW_BACKOFFS: [f64; 3] = [1e-3, 1e-2, 1e-1];

/// A verified invariant ellipsoid of the heading loop.
#[derive(Clone, Debug, Serialize)]
pub struct YawBound {
    /// `sup |ψ̃|` \[rad\].
    pub heading: f64,
    /// `sup |r|` [rad/s].
    pub yaw_rate: f64,
    /// `sup |a_r|` [rad/s²], the commanded yaw acceleration.
    pub yaw_accel: f64,
    /// `sup |∫ψ̃|` [rad s], the heading integrator (present with heading integral action).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub integral: Option<f64>,
    /// The α of the verified LMI, `V̇ ≤ −α (V − 1)` [1/s] (0 for a loop at rest).
    pub alpha: f64,
    /// The LMI margin (`YAW_MARGIN`).
    pub margin: f64,
}

impl YawBound {
    /// The larger of each bound of two vehicles' sets (the fleet's envelope needs the worst
    /// vehicle); the α and margin stay `self`'s.
    pub(crate) fn worst(self, other: &YawBound) -> YawBound {
        YawBound {
            heading: self.heading.max(other.heading),
            yaw_rate: self.yaw_rate.max(other.yaw_rate),
            yaw_accel: self.yaw_accel.max(other.yaw_accel),
            integral: match (self.integral, other.integral) {
                (Some(a), Some(b)) => Some(a.max(b)),
                (a, b) => a.or(b),
            },
            ..self
        }
    }
}

/// The heading loop's gains.
#[derive(Clone, Copy, Debug)]
pub struct HeadingLoop {
    /// Proportional gain `k_p` [1/s²].
    pub kp: f64,
    /// Derivative gain `k_d` [1/s].
    pub kd: f64,
    /// Integral gain `k_i` [1/s³] (0: the PD loop, 2 states; > 0: the PID loop, 3 states).
    pub ki: f64,
}

impl HeadingLoop {
    /// The invariant ellipsoid for residual `|Δ_r| ≤ residual` from the initial error
    /// `x0 = (ψ̃(0), r(0))` (the heading integrator, if any, starts at 0): `None` when no α of the
    /// grid gives a verified point.
    pub fn bound(&self, residual: f64, x0: [f64; 2], solver: &SolverSettings) -> Result<Option<YawBound>, lmi::LmiError> {
        let integral = (self.ki > 0.0).then_some(0.0);
        // With no residual and no initial error the loop stays at rest.
        if residual <= 0.0 && x0 == [0.0, 0.0] {
            return Ok(Some(YawBound { heading: 0.0, yaw_rate: 0.0, yaw_accel: 0.0, integral, alpha: 0.0, margin: YAW_MARGIN }));
        }
        // Normalize: the loop is linear, so pose it for a unit residual (or a unit initial
        // error when there is no residual) and scale the bounds back. The PID loop is posed
        // with the larger of the two at 1 (its residual then `w ≤ 1`): an initial error far
        // above the residual would otherwise leave the solver a badly scaled P.
        let initial = x0[0].hypot(x0[1]);
        let (scale, w) = match self.ki > 0.0 {
            true => (residual.max(initial), residual.max(0.0) / residual.max(initial)),
            false if residual > 0.0 => (residual, 1.0),
            false => (initial, 1.0),
        };
        let x0: Vec<f64> = integral.into_iter().chain([x0[0] / scale, x0[1] / scale]).collect();
        // α up to the loop's decay rate scale: 2 Re(λ) for V = xᵀPx.
        let rate = self.decay_rate();
        let mut best: Option<YawBound> = None;
        for k in 1..=12 {
            let alpha = 2.0 * rate * k as f64 / 13.0;
            if let Some(b) = self.at_alpha(alpha, &x0, w, solver)? {
                if best.as_ref().is_none_or(|c| b.yaw_rate < c.yaw_rate) {
                    best = Some(b);
                }
            }
        }
        Ok(best.map(|b| YawBound {
            heading: b.heading * scale,
            yaw_rate: b.yaw_rate * scale,
            yaw_accel: b.yaw_accel * scale,
            integral: b.integral.map(|z| z * scale),
            ..b
        }))
    }

    /// The loop's state dimension: 2 (PD) or 3 (PID).
    fn dim(&self) -> usize {
        if self.ki > 0.0 {
            3
        } else {
            2
        }
    }

    /// `A` of `ẋ = A x + b Δ_r` (row-major), `b` the last unit vector.
    fn matrix(&self) -> DMatrix<f64> {
        if self.ki > 0.0 {
            DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, 0.0, 0.0, 1.0, -self.ki, -self.kp, -self.kd])
        } else {
            DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -self.kp, -self.kd])
        }
    }

    /// The diagonal `s` of the scaling `x̂ = diag(s) x` the LMI is posed in: 1 for the PD loop
    /// (its numbers unchanged), `(k_i, k_p, k_d)` for the PID loop, whose entries are then each
    /// term's share of `a_r` and of one scale (unscaled, a slow integrator's `∫ψ̃ ≈ Δ_r/k_i`
    /// dwarfs the other entries and the solver stalls at the boundary of the LMI).
    fn scaling(&self) -> Vec<f64> {
        if self.ki > 0.0 {
            vec![self.ki, self.kp, self.kd]
        } else {
            vec![1.0, 1.0]
        }
    }

    /// The row of `−a_r` in the state: `(k_i, k_p, k_d)` or `(k_p, k_d)`.
    fn law_row(&self) -> Vec<f64> {
        if self.ki > 0.0 {
            vec![self.ki, self.kp, self.kd]
        } else {
            vec![self.kp, self.kd]
        }
    }

    /// `−max Re λ(A)`.
    fn decay_rate(&self) -> f64 {
        if self.ki > 0.0 {
            return -self.matrix().complex_eigenvalues().iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max);
        }
        let disc = self.kd * self.kd - 4.0 * self.kp;
        if disc >= 0.0 {
            (self.kd - disc.sqrt()) / 2.0
        } else {
            self.kd / 2.0
        }
    }

    /// The set at `α` for `|Δ_r| ≤ w` from `x0`.
    fn at_alpha(&self, alpha: f64, x0: &[f64], w: f64, solver: &SolverSettings) -> Result<Option<YawBound>, lmi::LmiError> {
        let d = self.dim();
        // Posed in x̂ = S x: Â = S A S⁻¹, b̂ = S b, x̂0 = S x0, and an output gᵀx = (S⁻¹g)ᵀx̂.
        let sc = self.scaling();
        let unscaled = self.matrix();
        let a = DMatrix::from_fn(d, d, |i, j| sc[i] * unscaled[(i, j)] / sc[j]);
        let x0: Vec<f64> = x0.iter().zip(&sc).map(|(x, s)| x * s).collect();
        let unscale = |g: &[f64]| -> Vec<f64> { g.iter().zip(&sc).map(|(g, s)| g / s).collect() };
        // The LMI, minimizing the bound t on r², or (with a cap) for any point with t ≤ cap.
        let pose = |cap: Option<f64>| -> Result<(lmi::Solution, lmi::SymMatrixVar), lmi::LmiError> {
            let mut pb = Problem::new();
            let p = pb.symmetric("P", d);
            let t = pb.scalar("t");
            let pa = p.expr().right_mul(&a)?;
            let top = pa.he()?.add(&p.expr().scale(alpha))?;
            let mut b = DMatrix::zeros(d, 1);
            b[(d - 1, 0)] = sc[d - 1] * w;
            let pb_col = p.expr().right_mul(b)?;
            let corner = Expr::scalar_constant(-alpha);
            let lmi = Expr::block(&[&[Some(&top), Some(&pb_col)], &[Some(&pb_col.transpose()), Some(&corner)]])?;
            pb.negative_definite("dV/dt + alpha V - alpha w^2", lmi, YAW_MARGIN)?;
            pb.positive_definite("P", p.expr(), YAW_MARGIN)?;
            // x0ᵀ P x0 ≤ 1: the initial error inside the level-1 set.
            let x0m = DMatrix::from_column_slice(d, 1, &x0);
            pb.bound("V(0) <= 1", p.expr().congruence(&x0m)?, Relation::Le, 1.0)?;
            // r² ≤ t on the set: [[P, e_r], [e_rᵀ, t]] ⪰ 0.
            let e_r = Expr::constant(SparseMatrix::from_triplets(d, 1, [(d - 1, 0, 1.0 / sc[d - 1])]));
            let corner = Expr::block(&[&[Some(&p.expr()), Some(&e_r)], &[Some(&e_r.transpose()), Some(&t.expr())]])?;
            pb.positive_definite("r bound", corner, YAW_MARGIN)?;
            match cap {
                None => pb.minimize(t.expr())?,
                Some(cap) => {
                    pb.bound("t <= cap", t.expr(), Relation::Le, cap)?;
                }
            }
            Ok((pb.solve(solver)?, p))
        };
        let (mut solution, mut p) = pose(None)?;
        if !solution.certified() && self.ki > 0.0 {
            // The optimum sits on the LMI's boundary, where the solver's point may miss the
            // margin: re-solve with t capped slightly above it for a well-centred point, as the
            // adaptive certificate does (`BACKOFFS`). The PD loop keeps its single solve.
            if let Some(t_opt) = solution.objective.filter(|t| t.is_finite() && *t > 0.0) {
                for backoff in YAW_BACKOFFS {
                    let (retry, q) = pose(Some(t_opt * (1.0 + backoff)))?;
                    if retry.certified() {
                        (solution, p) = (retry, q);
                        break;
                    }
                }
            }
        }
        if !solution.certified() {
            return Ok(None);
        }
        let p_val = solution.symmetric(&p);
        let Some(chol) = nalgebra::Cholesky::new(p_val.clone()) else { return Ok(None) };
        let x0v = DVector::from_column_slice(&x0);
        let level = (x0v.transpose() * &p_val * &x0v)[(0, 0)].max(1.0);
        let peak = |g: &[f64]| {
            let g = DVector::from_column_slice(&unscale(g));
            (level * g.dot(&chol.solve(&g))).sqrt()
        };
        let unit = |k: usize| -> Vec<f64> { (0..d).map(|j| if j == k { 1.0 } else { 0.0 }).collect() };
        Ok(Some(YawBound {
            heading: peak(&unit(d - 2)),
            yaw_rate: peak(&unit(d - 1)),
            yaw_accel: peak(&self.law_row()),
            integral: (d == 3).then(|| peak(&unit(0))),
            alpha,
            margin: YAW_MARGIN,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings() -> SolverSettings {
        SolverSettings::default()
    }

    #[test]
    fn the_pid_loop_has_a_verified_set_with_an_integrator_bound() {
        let pid = HeadingLoop { kp: 1.0, kd: 2.0, ki: 0.5 };
        let b = pid.bound(0.2, [0.1, 0.0], &settings()).unwrap().expect("a verified set");
        let z = b.integral.expect("the integrator's bound");
        // The constant residual 0.2 is held by k_i ∫ψ̃ in steady state: |∫ψ̃| reaches 0.2 / k_i.
        assert!(z >= 0.2 / 0.5, "|∫ψ̃| <= {z} below the steady value 0.4");
        assert!(b.heading >= 0.1 && b.yaw_rate > 0.0 && b.yaw_accel >= 0.2);
        // Without integral action there is no integrator bound.
        let pd = HeadingLoop { ki: 0.0, ..pid };
        assert!(pd.bound(0.2, [0.1, 0.0], &settings()).unwrap().unwrap().integral.is_none());
    }

    #[test]
    fn the_decay_rate_is_the_cubic_s_rightmost_root() {
        // s³ + 2s² + s + 0.5: one real root and a pair; the pair is the rightmost.
        let pid = HeadingLoop { kp: 1.0, kd: 2.0, ki: 0.5 };
        let rate = pid.decay_rate();
        // Re of the pair = −(k_d + σ)/2 with σ the real root; σ ≈ −1.5652.
        let sigma = {
            let (mut lo, mut hi) = (-2.0f64, -1.0f64);
            for _ in 0..100 {
                let mid = 0.5 * (lo + hi);
                let f = |s: f64| s * s * s + 2.0 * s * s + s + 0.5;
                if f(mid) > 0.0 {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            0.5 * (lo + hi)
        };
        assert!((rate - (2.0 + sigma) / 2.0).abs() < 1e-9, "rate {rate}, σ {sigma}");
    }

    #[test]
    fn an_unstable_pid_loop_has_no_set() {
        // k_d k_p = 2 ≤ k_i: not Hurwitz (Routh–Hurwitz), so no α of the grid is positive.
        let bad = HeadingLoop { kp: 1.0, kd: 2.0, ki: 2.5 };
        assert!(bad.bound(0.1, [0.0, 0.0], &settings()).unwrap().is_none());
    }
}
