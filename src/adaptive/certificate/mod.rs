//! Robust Bessel–Legendre certificates of the augmented loop (53) of one axis: exponential
//! stability of the unforced loop for every φ(t) in a box, and an invariant set of the
//! functional under the bounded inputs `w`, `δ` that bounds the tracking error
//! (docs/adaptive.md#the-certificate).
//!
//! The functional is [`crate::lkf`]'s factored one with exponential weights,
//! `V = zᵀPz + ∫_{t−h}^t e^{α(s−t)} yᵀSy ds + h ∫_{−h}^0 ∫_{t+θ}^t e^{α(s−t)} ẏᵀRẏ ds dθ`, so that
//! `V̇ + αV ≤ ζ_dᵀ Ψ ζ_d + h² ẏᵀRẏ` with `ζ_d = [ζ; d̂]` and
//!
//! `Ψ = He(ĜᵀPF̂) + αĜᵀPĜ + e_yᵀSe_y − e^{−αh}(e_hᵀSe_h + Σ_k (2k+1) Ê_kᵀRÊ_k) − diag(0, λ_a, λ_δ)`
//!
//! (the Bessel–Legendre inequality applied to the weighted integral, whose weight is at least
//! `e^{−αh}`). `ẏ = C ẋ` contains `C A(φ)`, so `h² ẏᵀRẏ` is quadratic in φ; its Schur complement
//!
//! `[[Ψ, XᵀR], [RX, −R]] ⪯ −εI`,  `X = h [C F_0, C B_f]`,
//!
//! is affine in φ, hence holds on the whole box when it holds at the vertices. The inputs are
//! normalized, `d̂ = [a0 / ā; δ / δ̄]` with `|a0| ≤ ā`, `|δ| ≤ δ̄`; with `λ_a + λ_δ ≤ α` the
//! inequality gives `V̇ ≤ −α(V − 1)`, so `V(t) ≤ 1 + (V(0) − 1)e^{−αt}` and `lim sup V ≤ 1`. As
//! `V ≥ zᵀP̃z`, `P̃ = P + e^{−αh} diag(0, S, 3S, …)/h`, every output `cᵀz` satisfies
//! `lim sup |cᵀz|² ≤ cᵀP̃⁻¹c`, which `[[P̃, c], [cᵀ, t]] ⪰ 0` bounds by `t`.
//!
//! Without inputs and with `α = 0`, the same LMI with margin `ε` is the robust stability
//! certificate (`V̇ ≤ −ε|ζ|²` for every φ in the box, any variation in time).
//!
//! # Files
//! This file holds the inputs' bounds, the LMIs' forms and margins, and the validation every
//! entry point starts with; `functional.rs` poses the functional's LMIs and solves them in either
//! form, `stability.rs` the robust stability check, `bound.rs` the bound LMI and what a verified
//! point proves, `solve.rs` one bound at a decay rate (input scaling, search tolerances,
//! verification, transfer to a twin axis), `search.rs` the search over decay rates, and
//! `transient.rs` the invariant set through one initial state.

mod bound;
mod functional;
mod search;
mod solve;
mod stability;
mod transient;

use serde::Serialize;

use super::system::{AugmentedAxis, BasisBox};
use crate::lkf::LkfError;

pub use bound::{AxisBound, Verification};

pub use search::best_bound;
pub(crate) use solve::bound_at_alpha_like;
pub use solve::{bound_at_alpha, bound_at_alpha_in, transfer_bound, BoundOptions};
pub use stability::{check_stability, check_stability_in, StabilityCheck};

pub(crate) use transient::{Start, TransientBound};

/// Margin ε of the robust stability LMIs (homogeneous, so ε only fixes the scale).
pub(crate) const STABILITY_MARGIN: f64 = 1e-3;
/// Margin ε of the bound LMIs (not homogeneous: kept small, and reported).
pub(crate) const BOUND_MARGIN: f64 = 1e-8;
/// Relative increases of the bound `t` tried, in order, until the fixed-`t` LMI verifies (when the
/// search's own point does not).
const BACKOFFS: [f64; 3] = [1e-3, 1e-2, 1e-1];

/// The inputs' bounds on one axis: `|a0(t)| ≤ a_max`, `|δ(t)| ≤ delta_max`, on every
/// vehicle's residual acceleration `|Δ_i(t)| ≤ residual_max` (the real vehicle's departure from
/// the double integrator, docs/robustness.md; 0 for the nominal loop), and on every delayed
/// channel's jitter `|j_r(t)| ≤ jitter_max`, `j = y(t − τ(t)) − y(t − h)`, when the delay varies
/// about the functional's `h` (docs/robustness.md#a-time-varying-delay; 0 for a constant delay).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct InputBounds {
    /// The bound on the target's acceleration `|a0(t)|` [m/s²].
    pub a_max: f64,
    /// The bound on the delayed-target term `|δ(t)|` of the update law.
    pub delta_max: f64,
    /// The bound on every vehicle's residual acceleration `|Δ_i(t)|` [m/s²] (not serialized when 0).
    #[serde(skip_serializing_if = "is_zero")]
    pub residual_max: f64,
    /// The bound on every delayed channel's jitter `|j_r(t)|` (the delayed output's units; not
    /// serialized when 0). It enters like the delayed output itself, through `B_d(φ)`.
    #[serde(skip_serializing_if = "is_zero")]
    pub jitter_max: f64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

impl InputBounds {
    /// No input at all: the unforced loop, whose verified exponential stability alone gives
    /// the ultimate bound 0 (no bound LMI is posed for it).
    pub fn is_zero(&self) -> bool {
        self.a_max == 0.0 && self.delta_max == 0.0 && self.residual_max == 0.0 && self.jitter_max == 0.0
    }

    /// The nominal loop's inputs: the target's acceleration and the delayed-target term.
    pub fn nominal(a_max: f64, delta_max: f64) -> InputBounds {
        InputBounds { a_max, delta_max, residual_max: 0.0, jitter_max: 0.0 }
    }

    /// A unit residual on every vehicle and nothing else.
    pub fn unit_residual() -> InputBounds {
        InputBounds { residual_max: 1.0, ..InputBounds::nominal(0.0, 0.0) }
    }

    /// A unit jitter on every delayed channel and nothing else.
    pub fn unit_jitter() -> InputBounds {
        InputBounds { jitter_max: 1.0, ..InputBounds::nominal(0.0, 0.0) }
    }

    /// The bounds as one vector (for norms and proportionality).
    fn as_array(self) -> [f64; 4] {
        [self.a_max, self.delta_max, self.residual_max, self.jitter_max]
    }

    /// Every bound divided by `s`.
    fn divided(self, s: f64) -> InputBounds {
        InputBounds {
            a_max: self.a_max / s,
            delta_max: self.delta_max / s,
            residual_max: self.residual_max / s,
            jitter_max: self.jitter_max / s,
        }
    }

    /// The input columns on a loop of `n` vehicles and `channels` delayed channels, each with
    /// its kind and bound: `a0`, `δ`, then one residual per vehicle when `residual_max > 0`,
    /// then one jitter per channel when `jitter_max > 0`.
    fn columns(self, n: usize, channels: usize) -> Vec<(InputColumn, f64)> {
        let mut b = vec![(InputColumn::Target, self.a_max), (InputColumn::Delta, self.delta_max)];
        if self.residual_max > 0.0 {
            b.extend((0..n).map(|i| (InputColumn::Residual(i), self.residual_max)));
        }
        if self.jitter_max > 0.0 {
            b.extend((0..channels).map(|r| (InputColumn::Jitter(r), self.jitter_max)));
        }
        b
    }
}

/// What one bounded input column of the bound LMI carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum InputColumn {
    /// The target's acceleration `a0`.
    Target,
    /// The delayed-target term `δ`.
    Delta,
    /// Vehicle `i`'s residual, entering `ė_v,i`.
    Residual(usize),
    /// Channel `r`'s jitter, entering through column `r` of `B_d(φ)`.
    Jitter(usize),
}

impl InputColumn {
    /// The name of its S-procedure multiplier.
    fn multiplier_name(self) -> String {
        match self {
            InputColumn::Target => "lambda_a".to_string(),
            InputColumn::Delta => "lambda_delta".to_string(),
            InputColumn::Residual(i) => format!("lambda_residual{i}"),
            InputColumn::Jitter(r) => format!("lambda_jitter{r}"),
        }
    }
}

/// How the LMIs are posed (docs/adaptive.md#symmetry).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Form {
    /// A free `P` and the vertex LMI at every vertex of the box.
    Full,
    /// `P` block-diagonal over the sign classes of the box's symmetric sides and the vertex LMI
    /// at one vertex per orbit of their sign flips ([`BasisBox::orbit_vertices`]): the same
    /// optimum as [`Form::Full`] (every flip `φ_k → −φ_k` is a symmetry of the loop), with fewer
    /// and smaller blocks. Its point is lifted to the full form and checked there: the
    /// certificate is always the full form's.
    Symmetric,
}

fn validate(axis: &AugmentedAxis, basis: &BasisBox) -> Result<(), LkfError> {
    if !(axis.tau.is_finite() && axis.tau > 0.0) {
        return Err(LkfError::InvalidDelay(axis.tau));
    }
    if axis.c.nrows() == 0 || basis.lower.len() != axis.m || basis.upper.len() != axis.m {
        return Err(LkfError::FactorShapes {
            a: (axis.dim(), axis.dim()),
            bd: (axis.dim(), axis.c.nrows()),
            c: (axis.c.nrows(), axis.dim()),
        });
    }
    Ok(())
}
