//! Typed errors of the modelling layer. Every message names the offending shapes or names.

use thiserror::Error;

/// `(rows, cols)` of a matrix, printed as `rows x cols`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shape(pub usize, pub usize);

impl std::fmt::Display for Shape {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}x{}", self.0, self.1)
    }
}

/// Every error of the modelling layer, the SDPA reader and export, and the solver call.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum LmiError {
    /// Operands whose shapes do not fit together: of an expression operation, or a point of the
    /// wrong length given to [`Problem::check_point`](crate::Problem::check_point).
    #[error("{op}: shapes {left} and {right} do not agree")]
    ShapeMismatch {
        /// The operation, e.g. `"add"`, `"left multiplication L*E"` or `"check_point"`.
        op: &'static str,
        /// Shape of the left operand.
        left: Shape,
        /// Shape of the right operand.
        right: Shape,
    },
    /// An operation that needs a square expression (`he`, `trace`) got a rectangular one.
    #[error("{op} needs a square matrix, got {shape}")]
    NotSquare {
        /// The operation.
        op: &'static str,
        /// Shape of the operand.
        shape: Shape,
    },
    /// [`Expr::entry`](crate::Expr::entry) asked for an entry outside the matrix.
    #[error("entry ({row}, {col}) is outside a {shape} matrix")]
    EntryOutOfRange {
        /// Row index asked for (0-based).
        row: usize,
        /// Column index asked for (0-based).
        col: usize,
        /// Shape of the expression.
        shape: Shape,
    },
    /// [`Expr::block`](crate::Expr::block): a block does not fit the height of its block row
    /// or the width of its block column (both taken from the first non-empty block).
    #[error("block matrix: block ({block_row}, {block_col}) is {found}, but its block row has height {height} and its block column width {width}")]
    BlockMismatch {
        /// Block row of the offending block (0-based).
        block_row: usize,
        /// Block column of the offending block (0-based).
        block_col: usize,
        /// Shape of the offending block.
        found: Shape,
        /// Height of its block row.
        height: usize,
        /// Width of its block column.
        width: usize,
    },
    /// [`Expr::block`](crate::Expr::block): a block row or column holds only `None` blocks,
    /// so its size cannot be inferred.
    #[error("block matrix: {what} {index} has only empty blocks, so its size is unknown")]
    BlockUndetermined {
        /// `"block row"` or `"block column"`.
        what: &'static str,
        /// Its index (0-based).
        index: usize,
    },
    /// [`Expr::block`](crate::Expr::block): the block rows have different numbers of blocks.
    #[error("block matrix: block row {row} has {found} blocks, block row 0 has {expected}")]
    BlockRagged {
        /// The first block row whose length differs from block row 0 (0-based).
        row: usize,
        /// Its number of blocks.
        found: usize,
        /// Number of blocks of block row 0.
        expected: usize,
    },
    /// [`Expr::block`](crate::Expr::block) with no block rows, or an empty first block row.
    #[error("block matrix with no blocks")]
    BlockEmpty,
    /// An LMI's matrix is not square.
    #[error("constraint '{name}': the matrix is {shape}, not square")]
    ConstraintNotSquare {
        /// Name of the constraint.
        name: String,
        /// Shape of its matrix.
        shape: Shape,
    },
    /// A constraint, bound or objective has a NaN or infinite constant or coefficient.
    #[error("'{name}': a constant or coefficient is not finite (NaN or infinity)")]
    NonFinite {
        /// Name of the constraint or bound, or `"objective"`.
        name: String,
    },
    /// An LMI's matrix is not symmetric: its constant or a coefficient has
    /// `max |F_ij − F_ji|` above `1e-12 · max|entry|`.
    #[error("constraint '{name}': the matrix is not symmetric (largest |F_ij - F_ji| = {asymmetry:e} in the {which})")]
    NotSymmetric {
        /// Name of the constraint.
        name: String,
        /// The largest `|F_ij − F_ji|` found.
        asymmetry: f64,
        /// Where it was found: `"constant term"` or `"coefficient of unknown k"`.
        which: String,
    },
    /// A scalar bound or objective is not 1×1.
    #[error("'{name}': a scalar bound or objective needs a 1x1 expression, got {shape}")]
    NotScalar {
        /// Name of the bound, or `"objective"`.
        name: String,
        /// Shape of the expression.
        shape: Shape,
    },
    /// A fixed LMI margin `ε` is negative, NaN or infinite.
    #[error("constraint '{name}': margin {margin} must be finite and >= 0")]
    BadMargin {
        /// Name of the constraint.
        name: String,
        /// The margin given.
        margin: f64,
    },
    /// A scalar bound's right-hand side is NaN or infinite.
    #[error("bound '{name}': right-hand side {rhs} is not finite")]
    BadRhs {
        /// Name of the bound.
        name: String,
        /// The right-hand side given.
        rhs: f64,
    },
    /// An LMI uses [`Margin::Common`](crate::Margin::Common) but the objective is not
    /// [`Objective::MaximizeMargin`](crate::Objective::MaximizeMargin).
    #[error("constraint '{name}' uses the common margin, but the objective is not MaximizeMargin")]
    CommonMarginWithoutObjective {
        /// Name of the first such constraint.
        name: String,
    },
    /// The objective is [`Objective::MaximizeMargin`](crate::Objective::MaximizeMargin) but no
    /// LMI uses [`Margin::Common`](crate::Margin::Common).
    #[error("the objective maximizes the common margin, but no constraint uses it")]
    MarginObjectiveWithoutConstraint,
    /// [`Problem::maximize_margin`](crate::Problem::maximize_margin) needs a finite `cap > 0`
    /// and a finite `0 ≤ min_margin ≤ cap`.
    #[error("margin objective: cap {cap} must be finite and > 0, and min_margin {min_margin} finite, >= 0 and <= cap")]
    BadMarginObjective {
        /// The cap given.
        cap: f64,
        /// The minimum margin given.
        min_margin: f64,
    },
    /// An expression operation combined variables of two different [`Problem`](crate::Problem)s.
    #[error("expression mixes variables of two different problems")]
    ForeignVariable,
    /// A constraint, bound or objective uses variables of another [`Problem`](crate::Problem).
    #[error("'{name}' uses variables of another problem")]
    VariableOfAnotherProblem {
        /// Name of the constraint or bound, or `"objective"`.
        name: String,
    },
    /// The problem has neither LMIs nor scalar bounds.
    #[error("the problem has no constraints")]
    NoConstraints,
    /// A `.dat-s` file could not be read.
    #[error("SDPA file, line {line}: {message}")]
    SdpaParse {
        /// Line of the file (1-based).
        line: usize,
        /// What is wrong there.
        message: String,
    },
    /// An SDPA problem built from its parts ([`SdpaProblem::new`](crate::SdpaProblem::new)) fails
    /// the parser's checks (indices, sizes, duplicates, finiteness).
    #[error("SDPA problem: {message}")]
    SdpaInvalid {
        /// What is wrong.
        message: String,
    },
    /// Writing an SDPA export failed.
    #[error("could not export the SDP to {path}: {message}")]
    Export {
        /// The directory or file that could not be created or written.
        path: String,
        /// The I/O error.
        message: String,
    },
    /// Clarabel refused the problem data; the payload is its error message.
    #[error("Clarabel rejected the problem: {0}")]
    Solver(String),
}

/// `std::result::Result` with [`LmiError`] as the default error.
pub type Result<T, E = LmiError> = std::result::Result<T, E>;
