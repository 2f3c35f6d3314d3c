//! # lmi — linear matrix inequalities on Clarabel, with independently verified certificates
//!
//! A generic modelling layer: it knows nothing about vehicles.
//!
//! ## Model
//! * [`Problem`] owns the unknowns: [`Problem::scalar`] (one), [`Problem::symmetric`]
//!   (`n(n+1)/2`: the entries `P_ij`, `i ≤ j`), [`Problem::matrix`] (`r·c`).
//! * [`Expr`] is an affine matrix expression `F(x) = C₀ + Σₖ xₖ Cₖ` stored as sparse
//!   coefficient matrices ([`SparseMatrix`]), so Kronecker products with large sparse graph
//!   matrices stay cheap. Constants are `nalgebra::DMatrix<f64>` or [`SparseMatrix`]
//!   (anything [`ConstantMatrix`]). Operations: [`Expr::add`], [`Expr::sub`], [`Expr::scale`],
//!   [`Expr::transpose`], [`Expr::left_mul`] / [`Expr::right_mul`] / [`Expr::sandwich`] /
//!   [`Expr::congruence`] by constants, [`Expr::kron_left`] (`C ⊗ E`) and
//!   [`Expr::kron_right`] (`E ⊗ C`; for a 1×1 `E = s` this is `s·C`), [`Expr::he`]
//!   (`E + Eᵀ`), [`Expr::block`] (with `None` zero blocks, sizes inferred),
//!   [`Expr::block_diag`], [`Expr::trace`], [`Expr::entry`]. Shape mismatches are
//!   [`LmiError`]s naming the shapes.
//! * Constraints: [`Problem::negative_definite`] (`F ⪯ −ε I`),
//!   [`Problem::positive_definite`] (`F ⪰ ε I`), or [`Problem::lmi`] with
//!   [`Margin::Common`]; `F` must be square and symmetric (checked). Scalar bounds
//!   [`Problem::bound`] on 1×1 expressions with [`Relation`] `≤`, `≥`, `=`.
//! * Objectives: feasibility (default), [`Problem::minimize`] / [`Problem::maximize`] of a
//!   1×1 expression, or [`Problem::maximize_margin`]`(cap, min_margin)`: every LMI with
//!   [`Margin::Common`] becomes `σF ⪰ t I` and `t` is maximized subject to `t ≤ cap` (the cap
//!   keeps homogeneous problems bounded); such LMIs certify if `t ≥ min_margin` is proved.
//!
//! ## Canonicalization
//! [`Problem::canonicalize`] produces Clarabel's standard form ([`CanonicalForm`]: `P = 0`,
//! `q`, `A`, `b`, cones) with the row layout and the maps back documented in `canon.rs`.
//! Only `svec.rs` knows the PSD-triangle vectorization (upper triangle, column by column,
//! √2 on off-diagonals).
//!
//! ## Solve and certify
//! [`Problem::solve`] runs Clarabel ([`SolverSettings`]: tolerances, iterations, time
//! limit, verbosity, chordal decomposition) and then checks the point independently of the
//! solver (`verify.rs`): every `F(x*)` is rebuilt from the user's expression and its
//! definiteness with the requested margin is proved by dense eigenvalues (faer) or, above
//! [`VerifySettings::dense_threshold`], by shifted sparse Cholesky with an explicit roundoff
//! bound. The [`Solution`] carries the mapped [`Status`] (how far to trust optimality), the
//! [`Verdict`] (validity: `Certified`, `Rejected`, `Infeasible`, `Unbounded`, `Stopped`),
//! per-constraint [`LmiReport`]s with achieved margins, [`BoundReport`]s, and for primal
//! infeasibility a checked Farkas [`InfeasibilityCertificate`].
//!
//! ```no_run
//! use lmi::{Problem, SolverSettings, Expr};
//! use nalgebra::DMatrix;
//! let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -2.0, -3.0]);
//! let mut pb = Problem::new();
//! let p = pb.symmetric("P", 2);
//! // AᵀP + PA ⪯ −εI, P ⪰ εI
//! pb.negative_definite("lyapunov", p.expr().right_mul(&a).unwrap().he().unwrap(), 1e-6).unwrap();
//! pb.positive_definite("P>0", p.expr(), 1e-6).unwrap();
//! let sol = pb.solve(&SolverSettings::default()).unwrap();
//! assert!(sol.certified());
//! println!("{}", sol.summary());
//! let pm: DMatrix<f64> = sol.symmetric(&p);
//! # let _ = (pm, Expr::identity(1));
//! ```

#![warn(missing_docs, unreachable_pub, unnameable_types)]

// Clarabel's PSD cone needs BLAS/LAPACK symbols; name the pure-Rust provider here so every
// binary and test that links this crate links it too (GNU ld and lld alike).
use lapack_faer as _;

mod canon;
mod error;
mod expr;
mod problem;
pub mod sdpa;
mod solve;
mod sparse;
mod svec;
mod verify;

pub use canon::{CanonicalForm, Cone};
pub use error::{LmiError, Result, Shape};
pub use expr::{Expr, MatrixVar, Scalar, SymMatrixVar};
pub use problem::{Definiteness, LmiConstraint, Margin, Objective, Problem, Relation, ScalarBound, VariableBlock};
pub use sdpa::{SdpaExport, SdpaProblem};
pub use solve::{solves_started, Solution, SolverSettings, Status, Timings, Verdict};
pub use sparse::{ConstantMatrix, SparseMatrix};
pub use verify::{verify_point, BoundReport, CheckMethod, InfeasibilityCertificate, LmiReport, VerifySettings};
