//! The problem: variables, constraints, objective.

use crate::error::{LmiError, Result, Shape};
use crate::expr::{Expr, MatrixVar, Scalar, SymMatrixVar};
use std::sync::atomic::{AtomicU64, Ordering};

static NEXT_PROBLEM_ID: AtomicU64 = AtomicU64::new(1);

/// Which side of zero an LMI asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Definiteness {
    /// `F(x) ⪰ ε I`.
    Positive,
    /// `F(x) ⪯ −ε I`.
    Negative,
}

impl Definiteness {
    /// `σ` with `σ F(x) ⪰ ε I`: +1 for [`Positive`](Self::Positive), −1 for `Negative`.
    pub fn sign(self) -> f64 {
        match self {
            Definiteness::Positive => 1.0,
            Definiteness::Negative => -1.0,
        }
    }
}

/// The margin of an LMI: a fixed `ε`, or the problem's common margin `t` (objective
/// [`Objective::MaximizeMargin`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Margin {
    /// A fixed `ε ≥ 0`.
    Fixed(f64),
    /// The common margin `t`, maximized by [`Objective::MaximizeMargin`].
    Common,
}

/// Relation of a scalar bound `a·x + c ⋈ rhs`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Relation {
    /// `≤`.
    Le,
    /// `≥`.
    Ge,
    /// `=`.
    Eq,
}

/// An LMI `σ F(x) ⪰ margin · I`.
#[derive(Clone, Debug)]
pub struct LmiConstraint {
    /// Name, used in reports and errors.
    pub name: String,
    /// The matrix `F(x)` (square and symmetric, checked when added).
    pub expr: Expr,
    /// The sign `σ`: `F ⪰ …` or `F ⪯ −…`.
    pub definiteness: Definiteness,
    /// The required margin: fixed `ε` or the common `t`.
    pub margin: Margin,
}

/// A linear scalar bound `expr ⋈ rhs` (`expr` is 1×1).
#[derive(Clone, Debug)]
pub struct ScalarBound {
    /// Name, used in reports and errors.
    pub name: String,
    /// The 1×1 affine expression `a·x + c`.
    pub expr: Expr,
    /// `≤`, `≥` or `=`.
    pub relation: Relation,
    /// The right-hand side (finite).
    pub rhs: f64,
}

/// What to optimize.
#[derive(Clone, Debug)]
pub enum Objective {
    /// Any feasible point (Clarabel returns a well-centred one).
    Feasibility,
    /// Minimize a 1×1 affine expression.
    Minimize(Expr),
    /// Maximize a 1×1 affine expression (Clarabel minimizes its negative).
    Maximize(Expr),
    /// Maximize the common margin `t` of every LMI with [`Margin::Common`], subject to
    /// `t ≤ cap` (without a cap a strictly feasible homogeneous LMI has `t → ∞`). The point
    /// certifies only if every such LMI is proved with margin at least `min_margin`.
    MaximizeMargin {
        /// Upper bound on `t` (finite, `> 0`).
        cap: f64,
        /// Margin every common-margin LMI must be proved with to certify (`0 ≤ min_margin ≤ cap`).
        min_margin: f64,
    },
}

/// A named block of unknowns, for reports.
#[derive(Clone, Debug)]
pub struct VariableBlock {
    /// The name given when the variable was created.
    pub name: String,
    /// Index in `x` of its first unknown.
    pub offset: usize,
    /// Number of unknowns (`1`, `n(n+1)/2` or `r·c`).
    pub len: usize,
}

/// An LMI problem. Build variables, then constraints from expressions, then solve.
#[derive(Clone, Debug)]
pub struct Problem {
    pub(crate) id: u64,
    pub(crate) num_unknowns: usize,
    pub(crate) blocks: Vec<VariableBlock>,
    pub(crate) lmis: Vec<LmiConstraint>,
    pub(crate) bounds: Vec<ScalarBound>,
    pub(crate) objective: Objective,
}

impl Default for Problem {
    fn default() -> Self {
        Self::new()
    }
}

impl Problem {
    /// An empty problem: no unknowns, no constraints, objective [`Objective::Feasibility`].
    pub fn new() -> Self {
        Problem {
            id: NEXT_PROBLEM_ID.fetch_add(1, Ordering::Relaxed),
            num_unknowns: 0,
            blocks: Vec::new(),
            lmis: Vec::new(),
            bounds: Vec::new(),
            objective: Objective::Feasibility,
        }
    }

    fn reserve(&mut self, name: &str, len: usize) -> usize {
        let offset = self.num_unknowns;
        self.blocks.push(VariableBlock { name: name.to_string(), offset, len });
        self.num_unknowns += len;
        offset
    }

    /// A new scalar unknown.
    pub fn scalar(&mut self, name: &str) -> Scalar {
        Scalar { index: self.reserve(name, 1), owner: self.id }
    }
    /// A new symmetric `n × n` matrix variable (`n(n+1)/2` unknowns).
    pub fn symmetric(&mut self, name: &str, n: usize) -> SymMatrixVar {
        SymMatrixVar { offset: self.reserve(name, n * (n + 1) / 2), n, owner: self.id }
    }
    /// A new general `rows × cols` matrix variable.
    pub fn matrix(&mut self, name: &str, rows: usize, cols: usize) -> MatrixVar {
        MatrixVar { offset: self.reserve(name, rows * cols), rows, cols, owner: self.id }
    }

    /// Number of scalar unknowns (excluding the common margin).
    pub fn num_unknowns(&self) -> usize {
        self.num_unknowns
    }
    /// The LMIs, in the order added (the index [`Problem::lmi`] returned).
    pub fn lmis(&self) -> &[LmiConstraint] {
        &self.lmis
    }
    /// The scalar bounds, in the order added (the index [`Problem::bound`] returned).
    pub fn bounds(&self) -> &[ScalarBound] {
        &self.bounds
    }
    /// The current objective.
    pub fn objective(&self) -> &Objective {
        &self.objective
    }

    fn check_owner(&self, name: &str, e: &Expr) -> Result<()> {
        match e.owner() {
            Some(o) if o != self.id => Err(LmiError::VariableOfAnotherProblem { name: name.to_string() }),
            _ => Ok(()),
        }
    }

    /// Adds the LMI `σ F ⪰ margin · I` (see [`Definiteness`], [`Margin`]); returns its index.
    /// `F` must be square and symmetric: the constant and every coefficient are checked, with
    /// tolerance `1e-12 · max|entry|` (exact symmetry is what `he`, congruences and
    /// Kronecker products of symmetric factors produce).
    pub fn lmi(&mut self, name: &str, f: Expr, definiteness: Definiteness, margin: Margin) -> Result<usize> {
        self.check_owner(name, &f)?;
        if f.nrows() != f.ncols() {
            return Err(LmiError::ConstraintNotSquare { name: name.into(), shape: Shape(f.nrows(), f.ncols()) });
        }
        if !f.all_finite() {
            return Err(LmiError::NonFinite { name: name.into() });
        }
        let (asym, which) = f.asymmetry();
        if asym > 1e-12 * f.scale_estimate() {
            return Err(LmiError::NotSymmetric { name: name.into(), asymmetry: asym, which });
        }
        if let Margin::Fixed(eps) = margin {
            if !(eps.is_finite() && eps >= 0.0) {
                return Err(LmiError::BadMargin { name: name.into(), margin: eps });
            }
        }
        self.lmis.push(LmiConstraint { name: name.into(), expr: f, definiteness, margin });
        Ok(self.lmis.len() - 1)
    }

    /// `F ⪰ ε I`.
    pub fn positive_definite(&mut self, name: &str, f: Expr, eps: f64) -> Result<usize> {
        self.lmi(name, f, Definiteness::Positive, Margin::Fixed(eps))
    }
    /// `F ⪯ −ε I`.
    pub fn negative_definite(&mut self, name: &str, f: Expr, eps: f64) -> Result<usize> {
        self.lmi(name, f, Definiteness::Negative, Margin::Fixed(eps))
    }

    /// Adds the scalar bound `expr ⋈ rhs` (`expr` 1×1); returns its index.
    pub fn bound(&mut self, name: &str, expr: Expr, relation: Relation, rhs: f64) -> Result<usize> {
        self.check_owner(name, &expr)?;
        if !expr.all_finite() {
            return Err(LmiError::NonFinite { name: name.into() });
        }
        if expr.shape() != (1, 1) {
            return Err(LmiError::NotScalar { name: name.into(), shape: Shape(expr.nrows(), expr.ncols()) });
        }
        if !rhs.is_finite() {
            return Err(LmiError::BadRhs { name: name.into(), rhs });
        }
        self.bounds.push(ScalarBound { name: name.into(), expr, relation, rhs });
        Ok(self.bounds.len() - 1)
    }

    /// Objective: minimize the 1×1 expression `e`.
    pub fn minimize(&mut self, e: Expr) -> Result<()> {
        self.check_owner("objective", &e)?;
        if !e.all_finite() {
            return Err(LmiError::NonFinite { name: "objective".into() });
        }
        if e.shape() != (1, 1) {
            return Err(LmiError::NotScalar { name: "objective".into(), shape: Shape(e.nrows(), e.ncols()) });
        }
        self.objective = Objective::Minimize(e);
        Ok(())
    }
    /// Objective: maximize `e` (minimizes `−e`; the reported objective is `e`'s value).
    pub fn maximize(&mut self, e: Expr) -> Result<()> {
        self.minimize(e)?;
        if let Objective::Minimize(m) = std::mem::replace(&mut self.objective, Objective::Feasibility) {
            self.objective = Objective::Maximize(m);
        }
        Ok(())
    }
    /// Objective: maximize the common margin, `t ≤ cap`; certification needs `t ≥ min_margin`
    /// on every common-margin LMI.
    pub fn maximize_margin(&mut self, cap: f64, min_margin: f64) -> Result<()> {
        if !(cap.is_finite() && cap > 0.0 && min_margin.is_finite() && min_margin >= 0.0 && min_margin <= cap) {
            return Err(LmiError::BadMarginObjective { cap, min_margin });
        }
        self.objective = Objective::MaximizeMargin { cap, min_margin };
        Ok(())
    }
    /// Objective: any feasible point.
    pub fn feasibility(&mut self) {
        self.objective = Objective::Feasibility;
    }
}
