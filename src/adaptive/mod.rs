//! A certificate of the paper's adaptive closed loop (53) itself — law (29) with the update law
//! (37) — robust in the basis φ(t), with a certified bound on the tracking error
//! (docs/adaptive.md).
//!
//! Per axis the loop is a delay system affine in φ ([`system`]); a parameter-independent
//! Bessel–Legendre functional, required at the vertices of a box containing φ's range, proves
//! exponential stability of the unforced loop for every variation of φ(t) in the box, and with
//! exponential weights and the S-procedure an invariant set that bounds the errors under the
//! leakage input `ρ1 w` and the delayed-target term `δ` ([`certificate`]).

pub(crate) mod certificate;
pub(crate) mod system;

pub use certificate::{
    best_bound, bound_at_alpha, bound_at_alpha_in, check_stability, check_stability_in, transfer_bound, AxisBound, BoundOptions, Form,
    InputBounds, StabilityCheck, Verification,
};
pub(crate) use certificate::{bound_at_alpha_like, Start, TransientBound};
pub use system::{Affine, AugmentedAxis, BasisBox, UpdateLaw};
