//! Decision variables and affine matrix expressions.
//!
//! An [`Expr`] is the affine map `F(x) = C₀ + Σₖ xₖ Cₖ` of the problem's scalar unknowns
//! `x`, stored as the constant `C₀` and one sparse coefficient matrix `Cₖ` per unknown that
//! occurs. Every operation (sum, product with constants, Kronecker product, transpose, block
//! placement) maps the constant and each coefficient, so nothing is ever densified.
//! Expressions may be rectangular while being built; constraints check that they are square
//! and symmetric.

use crate::error::{LmiError, Result, Shape};
use crate::sparse::{ConstantMatrix, SparseMatrix};
use std::collections::BTreeMap;

/// A scalar decision variable (one unknown).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Scalar {
    pub(crate) index: usize,
    pub(crate) owner: u64,
}

/// A symmetric `n × n` matrix variable: `n(n+1)/2` unknowns, the entries `P_ij`, `i ≤ j`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SymMatrixVar {
    pub(crate) offset: usize,
    pub(crate) n: usize,
    pub(crate) owner: u64,
}

/// A general `rows × cols` matrix variable: one unknown per entry, column-major.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MatrixVar {
    pub(crate) offset: usize,
    pub(crate) rows: usize,
    pub(crate) cols: usize,
    pub(crate) owner: u64,
}

impl Scalar {
    /// Index of this unknown in the problem's vector `x`.
    pub fn index(&self) -> usize {
        self.index
    }
    /// The 1×1 expression `x`.
    pub fn expr(&self) -> Expr {
        let mut terms = BTreeMap::new();
        terms.insert(self.index, SparseMatrix::identity(1));
        Expr { nrows: 1, ncols: 1, constant: SparseMatrix::zeros(1, 1), terms, owner: Some(self.owner) }
    }
    /// The expression `x · C`.
    pub fn times(&self, c: impl ConstantMatrix) -> Expr {
        let c = c.to_sparse();
        let (r, k) = c.shape();
        let mut terms = BTreeMap::new();
        if c.nnz() > 0 {
            terms.insert(self.index, c);
        }
        Expr { nrows: r, ncols: k, constant: SparseMatrix::zeros(r, k), terms, owner: Some(self.owner) }
    }
}

impl SymMatrixVar {
    /// Side length `n`.
    pub fn size(&self) -> usize {
        self.n
    }
    /// Index in `x` of the unknown `P_ij` (either order of `i, j`).
    pub fn index(&self, i: usize, j: usize) -> usize {
        let (i, j) = if i <= j { (i, j) } else { (j, i) };
        assert!(j < self.n, "entry ({i}, {j}) outside {0}x{0}", self.n);
        // Column-major upper triangle, like the PSD cone (an ordering, no scaling involved).
        self.offset + j * (j + 1) / 2 + i
    }
    /// The `n × n` expression `P = Σ_{i≤j} P_ij (E_ij + E_ji)`.
    pub fn expr(&self) -> Expr {
        let n = self.n;
        let mut terms = BTreeMap::new();
        for j in 0..n {
            for i in 0..=j {
                let c = if i == j {
                    SparseMatrix::from_triplets(n, n, [(i, i, 1.0)])
                } else {
                    SparseMatrix::from_triplets(n, n, [(i, j, 1.0), (j, i, 1.0)])
                };
                terms.insert(self.index(i, j), c);
            }
        }
        Expr { nrows: n, ncols: n, constant: SparseMatrix::zeros(n, n), terms, owner: Some(self.owner) }
    }
    /// The 1×1 expression of entry `P_ij`.
    pub fn entry(&self, i: usize, j: usize) -> Scalar {
        Scalar { index: self.index(i, j), owner: self.owner }
    }
}

impl MatrixVar {
    /// `(rows, cols)`.
    pub fn shape(&self) -> (usize, usize) {
        (self.rows, self.cols)
    }
    /// Index in `x` of the unknown `X_ij`.
    pub fn index(&self, i: usize, j: usize) -> usize {
        assert!(i < self.rows && j < self.cols, "entry ({i}, {j}) outside {}x{}", self.rows, self.cols);
        self.offset + j * self.rows + i
    }
    /// The `rows × cols` expression `X = Σ X_ij E_ij`.
    pub fn expr(&self) -> Expr {
        let mut terms = BTreeMap::new();
        for j in 0..self.cols {
            for i in 0..self.rows {
                terms.insert(self.index(i, j), SparseMatrix::from_triplets(self.rows, self.cols, [(i, j, 1.0)]));
            }
        }
        Expr { nrows: self.rows, ncols: self.cols, constant: SparseMatrix::zeros(self.rows, self.cols), terms, owner: Some(self.owner) }
    }
    /// Entry `X_ij` as a scalar variable.
    pub fn entry(&self, i: usize, j: usize) -> Scalar {
        Scalar { index: self.index(i, j), owner: self.owner }
    }
}

/// An affine matrix expression `C₀ + Σₖ xₖ Cₖ` (see the module docs).
#[derive(Clone, Debug)]
pub struct Expr {
    nrows: usize,
    ncols: usize,
    constant: SparseMatrix,
    terms: BTreeMap<usize, SparseMatrix>,
    /// The problem whose unknowns occur (None for constants).
    owner: Option<u64>,
}

fn join_owner(a: Option<u64>, b: Option<u64>) -> Result<Option<u64>> {
    match (a, b) {
        (Some(x), Some(y)) if x != y => Err(LmiError::ForeignVariable),
        _ => Ok(a.or(b)),
    }
}

impl Expr {
    /// A constant expression.
    pub fn constant(c: impl ConstantMatrix) -> Expr {
        let c = c.to_sparse();
        Expr { nrows: c.nrows(), ncols: c.ncols(), constant: c, terms: BTreeMap::new(), owner: None }
    }
    /// The constant zero matrix.
    pub fn zeros(nrows: usize, ncols: usize) -> Expr {
        Expr::constant(SparseMatrix::zeros(nrows, ncols))
    }
    /// The constant identity.
    pub fn identity(n: usize) -> Expr {
        Expr::constant(SparseMatrix::identity(n))
    }
    /// `C₀ + Σₖ xₖ Cₖ` straight from its parts (every `Cₖ` of `C₀`'s shape, nonzero), for
    /// readers of problem files that already hold the coefficients.
    pub(crate) fn affine(owner: u64, constant: SparseMatrix, terms: BTreeMap<usize, SparseMatrix>) -> Expr {
        debug_assert!(terms.values().all(|c| c.shape() == constant.shape()));
        Expr { nrows: constant.nrows(), ncols: constant.ncols(), constant, terms, owner: Some(owner) }
    }
    /// The constant 1×1 expression `v`.
    pub fn scalar_constant(v: f64) -> Expr {
        Expr::constant(SparseMatrix::from_triplets(1, 1, [(0, 0, v)]))
    }

    /// Number of rows.
    pub fn nrows(&self) -> usize {
        self.nrows
    }
    /// Number of columns.
    pub fn ncols(&self) -> usize {
        self.ncols
    }
    /// `(rows, cols)`.
    pub fn shape(&self) -> (usize, usize) {
        (self.nrows, self.ncols)
    }
    fn shape_t(&self) -> Shape {
        Shape(self.nrows, self.ncols)
    }
    /// The constant term `C₀`.
    pub fn constant_term(&self) -> &SparseMatrix {
        &self.constant
    }
    /// The coefficient matrices `(k, Cₖ)` of the unknowns that occur, by increasing `k`.
    pub fn coefficients(&self) -> impl Iterator<Item = (usize, &SparseMatrix)> {
        self.terms.iter().map(|(&k, c)| (k, c))
    }
    /// The coefficient of unknown `k`, if it occurs.
    pub fn coefficient(&self, k: usize) -> Option<&SparseMatrix> {
        self.terms.get(&k)
    }
    pub(crate) fn owner(&self) -> Option<u64> {
        self.owner
    }

    fn map(&self, nrows: usize, ncols: usize, f: impl Fn(&SparseMatrix) -> SparseMatrix) -> Expr {
        let terms = self.terms.iter().map(|(&k, c)| (k, f(c))).filter(|(_, c)| c.nnz() > 0).collect();
        Expr { nrows, ncols, constant: f(&self.constant), terms, owner: self.owner }
    }

    fn combine(&self, alpha: f64, other: &Expr, beta: f64, op: &'static str) -> Result<Expr> {
        if self.shape() != other.shape() {
            return Err(LmiError::ShapeMismatch { op, left: self.shape_t(), right: other.shape_t() });
        }
        let owner = join_owner(self.owner, other.owner)?;
        let mut terms: BTreeMap<usize, SparseMatrix> = BTreeMap::new();
        for (&k, c) in &self.terms {
            terms.insert(k, c.scaled(alpha));
        }
        for (&k, c) in &other.terms {
            let merged = match terms.remove(&k) {
                Some(a) => SparseMatrix::lin_comb(1.0, &a, beta, c),
                None => c.scaled(beta),
            };
            if merged.nnz() > 0 {
                terms.insert(k, merged);
            }
        }
        terms.retain(|_, c| c.nnz() > 0);
        Ok(Expr {
            nrows: self.nrows,
            ncols: self.ncols,
            constant: SparseMatrix::lin_comb(alpha, &self.constant, beta, &other.constant),
            terms,
            owner,
        })
    }

    /// `self + other`.
    pub fn add(&self, other: &Expr) -> Result<Expr> {
        self.combine(1.0, other, 1.0, "add")
    }
    /// `self − other`.
    pub fn sub(&self, other: &Expr) -> Result<Expr> {
        self.combine(1.0, other, -1.0, "sub")
    }
    /// `alpha · self`.
    pub fn scale(&self, alpha: f64) -> Expr {
        self.map(self.nrows, self.ncols, |c| c.scaled(alpha))
    }
    /// `−self`.
    pub fn neg(&self) -> Expr {
        self.scale(-1.0)
    }
    /// `self + C` for a constant `C`.
    pub fn add_constant(&self, c: impl ConstantMatrix) -> Result<Expr> {
        self.add(&Expr::constant(c))
    }
    /// Sum of several expressions of one shape.
    pub fn sum(items: &[&Expr]) -> Result<Expr> {
        let (first, rest) = items.split_first().ok_or(LmiError::BlockEmpty)?;
        rest.iter().try_fold((*first).clone(), |acc, e| acc.add(e))
    }
    /// `selfᵀ`.
    pub fn transpose(&self) -> Expr {
        self.map(self.ncols, self.nrows, |c| c.transpose())
    }
    /// `L · self` for a constant `L`.
    pub fn left_mul(&self, lhs: impl ConstantMatrix) -> Result<Expr> {
        let l = lhs.to_sparse();
        if l.ncols() != self.nrows {
            return Err(LmiError::ShapeMismatch {
                op: "left multiplication L*E",
                left: Shape(l.nrows(), l.ncols()),
                right: self.shape_t(),
            });
        }
        Ok(self.map(l.nrows(), self.ncols, |c| l.matmul(c)))
    }
    /// `self · R` for a constant `R`.
    pub fn right_mul(&self, rhs: impl ConstantMatrix) -> Result<Expr> {
        let r = rhs.to_sparse();
        if r.nrows() != self.ncols {
            return Err(LmiError::ShapeMismatch {
                op: "right multiplication E*R",
                left: self.shape_t(),
                right: Shape(r.nrows(), r.ncols()),
            });
        }
        Ok(self.map(self.nrows, r.ncols(), |c| c.matmul(&r)))
    }
    /// `L · self · R` for constants `L`, `R`.
    pub fn sandwich(&self, lhs: impl ConstantMatrix, rhs: impl ConstantMatrix) -> Result<Expr> {
        self.left_mul(lhs)?.right_mul(rhs)
    }
    /// `Tᵀ · self · T`, the congruence by a constant `T`.
    pub fn congruence(&self, t: impl ConstantMatrix) -> Result<Expr> {
        let t = t.to_sparse();
        self.sandwich(t.transpose(), &t)
    }
    /// `C ⊗ self`: Kronecker product with the constant on the left.
    pub fn kron_left(&self, c: impl ConstantMatrix) -> Expr {
        let c = c.to_sparse();
        self.map(c.nrows() * self.nrows, c.ncols() * self.ncols, |m| SparseMatrix::kron(&c, m))
    }
    /// `self ⊗ C`: Kronecker product with the constant on the right. For a 1×1 `self = s`
    /// this is `s · C`.
    pub fn kron_right(&self, c: impl ConstantMatrix) -> Expr {
        let c = c.to_sparse();
        self.map(self.nrows * c.nrows(), self.ncols * c.ncols(), |m| SparseMatrix::kron(m, &c))
    }
    /// `He(self) = self + selfᵀ` (square `self`).
    pub fn he(&self) -> Result<Expr> {
        if self.nrows != self.ncols {
            return Err(LmiError::NotSquare { op: "he", shape: self.shape_t() });
        }
        self.add(&self.transpose())
    }
    /// `tr(self)` as a 1×1 expression.
    pub fn trace(&self) -> Result<Expr> {
        if self.nrows != self.ncols {
            return Err(LmiError::NotSquare { op: "trace", shape: self.shape_t() });
        }
        Ok(self.map(1, 1, |c| SparseMatrix::from_triplets(1, 1, [(0, 0, c.trace())])))
    }
    /// Entry `(i, j)` as a 1×1 expression.
    pub fn entry(&self, i: usize, j: usize) -> Result<Expr> {
        if i >= self.nrows || j >= self.ncols {
            return Err(LmiError::EntryOutOfRange { row: i, col: j, shape: self.shape_t() });
        }
        Ok(self.map(1, 1, |c| SparseMatrix::from_triplets(1, 1, [(0, 0, c.get(i, j))])))
    }

    /// Block matrix `[[E₀₀, E₀₁, …], [E₁₀, …], …]`; `None` is a zero block whose size is
    /// inferred from its block row and block column. Every block row and column needs at
    /// least one `Some` block, and all blocks must fit.
    pub fn block(rows: &[&[Option<&Expr>]]) -> Result<Expr> {
        let nbr = rows.len();
        if nbr == 0 || rows[0].is_empty() {
            return Err(LmiError::BlockEmpty);
        }
        let nbc = rows[0].len();
        for (r, row) in rows.iter().enumerate() {
            if row.len() != nbc {
                return Err(LmiError::BlockRagged { row: r, found: row.len(), expected: nbc });
            }
        }
        let mut heights = vec![None; nbr];
        let mut widths = vec![None; nbc];
        for (r, row) in rows.iter().enumerate() {
            for (c, b) in row.iter().enumerate() {
                if let Some(e) = b {
                    heights[r].get_or_insert(e.nrows);
                    widths[c].get_or_insert(e.ncols);
                }
            }
        }
        let heights: Vec<usize> = heights
            .iter()
            .enumerate()
            .map(|(i, h)| h.ok_or(LmiError::BlockUndetermined { what: "block row", index: i }))
            .collect::<Result<_>>()?;
        let widths: Vec<usize> = widths
            .iter()
            .enumerate()
            .map(|(i, w)| w.ok_or(LmiError::BlockUndetermined { what: "block column", index: i }))
            .collect::<Result<_>>()?;
        let mut owner = None;
        for (r, row) in rows.iter().enumerate() {
            for (c, b) in row.iter().enumerate() {
                if let Some(e) = b {
                    if e.shape() != (heights[r], widths[c]) {
                        return Err(LmiError::BlockMismatch {
                            block_row: r,
                            block_col: c,
                            found: e.shape_t(),
                            height: heights[r],
                            width: widths[c],
                        });
                    }
                    owner = join_owner(owner, e.owner)?;
                }
            }
        }
        let row_off: Vec<usize> = heights
            .iter()
            .scan(0, |s, &h| {
                let o = *s;
                *s += h;
                Some(o)
            })
            .collect();
        let col_off: Vec<usize> = widths
            .iter()
            .scan(0, |s, &w| {
                let o = *s;
                *s += w;
                Some(o)
            })
            .collect();
        let (nr, nc) = (heights.iter().sum(), widths.iter().sum());
        let mut constant = Vec::new();
        let mut terms: BTreeMap<usize, Vec<(usize, usize, f64)>> = BTreeMap::new();
        for (r, row) in rows.iter().enumerate() {
            for (c, b) in row.iter().enumerate() {
                if let Some(e) = b {
                    constant.extend(e.constant.shifted(row_off[r], col_off[c]));
                    for (&k, m) in &e.terms {
                        terms.entry(k).or_default().extend(m.shifted(row_off[r], col_off[c]));
                    }
                }
            }
        }
        Ok(Expr {
            nrows: nr,
            ncols: nc,
            constant: SparseMatrix::from_triplets(nr, nc, constant),
            terms: terms.into_iter().map(|(k, t)| (k, SparseMatrix::from_triplets(nr, nc, t))).collect(),
            owner,
        })
    }

    /// Block diagonal `diag(E₀, E₁, …)`.
    pub fn block_diag(blocks: &[&Expr]) -> Result<Expr> {
        let n = blocks.len();
        let grid: Vec<Vec<Option<&Expr>>> = (0..n).map(|r| (0..n).map(|c| (r == c).then_some(blocks[r])).collect()).collect();
        let rows: Vec<&[Option<&Expr>]> = grid.iter().map(|r| r.as_slice()).collect();
        Expr::block(&rows)
    }

    /// `F(x) = C₀ + Σₖ xₖ Cₖ` at the point `x`, assembled in f64.
    pub fn evaluate(&self, x: &[f64]) -> SparseMatrix {
        let mut entries: Vec<(usize, usize, f64)> = self.constant.iter().collect();
        for (&k, c) in &self.terms {
            let xk = x[k];
            if xk != 0.0 {
                entries.extend(c.iter().map(|(i, j, v)| (i, j, xk * v)));
            }
        }
        SparseMatrix::from_triplets(self.nrows, self.ncols, entries)
    }

    /// Largest `|C_ij − C_ji|` over the constant and all coefficients, and where it is.
    pub(crate) fn asymmetry(&self) -> (f64, String) {
        let mut worst = (self.constant.asymmetry(), "constant term".to_string());
        for (&k, c) in &self.terms {
            let a = c.asymmetry();
            if a > worst.0 {
                worst = (a, format!("coefficient of unknown {k}"));
            }
        }
        worst
    }

    /// Whether every constant and coefficient is finite (no NaN, no infinity).
    pub(crate) fn all_finite(&self) -> bool {
        std::iter::once(&self.constant).chain(self.terms.values()).all(|m| m.values().iter().all(|v| v.is_finite()))
    }

    /// Largest absolute entry over the constant and the coefficients (a scale for tolerances).
    pub(crate) fn scale_estimate(&self) -> f64 {
        self.terms.values().fold(self.constant.max_abs(), |m, c| m.max(c.max_abs()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    fn var(n: usize) -> SymMatrixVar {
        SymMatrixVar { offset: 0, n, owner: 7 }
    }

    #[test]
    fn lyapunov_expression_matches_dense_evaluation() {
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -2.0, -3.0]);
        let p = var(2);
        let f = p.expr().right_mul(&a).unwrap().he().unwrap();
        let x = [2.0, 0.5, 1.0]; // P00, P01, P11
        let pm = DMatrix::from_row_slice(2, 2, &[2.0, 0.5, 0.5, 1.0]);
        let expected = a.transpose() * &pm + &pm * &a;
        assert!((f.evaluate(&x).to_dense() - expected).abs().max() < 1e-14);
    }

    #[test]
    fn kron_block_and_trace() {
        let p = var(2);
        let c = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 3.0, 4.0]);
        let x = [1.0, -1.0, 3.0];
        let pm = DMatrix::from_row_slice(2, 2, &[1.0, -1.0, -1.0, 3.0]);
        let kl = p.expr().kron_left(&c).evaluate(&x).to_dense();
        assert!((kl - c.kronecker(&pm)).abs().max() < 1e-14);
        let kr = p.expr().kron_right(&c).evaluate(&x).to_dense();
        assert!((kr - pm.kronecker(&c)).abs().max() < 1e-14);
        let off = Expr::constant(DMatrix::from_element(2, 3, 1.0));
        let b = Expr::block(&[&[Some(&p.expr()), Some(&off)], &[None, Some(&Expr::identity(3))]]).unwrap();
        let bd = b.evaluate(&x).to_dense();
        assert_eq!(bd.shape(), (5, 5));
        assert_eq!(bd[(0, 1)], -1.0);
        assert_eq!(bd[(1, 4)], 1.0);
        assert_eq!(bd[(4, 0)], 0.0);
        assert_eq!(bd[(4, 4)], 1.0);
        assert_eq!(p.expr().trace().unwrap().evaluate(&x).get(0, 0), 4.0);
    }

    #[test]
    fn dimension_errors_name_the_shapes() {
        let p = var(2);
        let e = p.expr().add(&Expr::identity(3)).unwrap_err();
        assert_eq!(e, LmiError::ShapeMismatch { op: "add", left: Shape(2, 2), right: Shape(3, 3) });
        assert!(e.to_string().contains("2x2") && e.to_string().contains("3x3"));
        assert!(matches!(p.expr().left_mul(DMatrix::<f64>::zeros(2, 3)), Err(LmiError::ShapeMismatch { .. })));
        assert!(matches!(Expr::zeros(2, 3).he(), Err(LmiError::NotSquare { .. })));
        let bad = Expr::block(&[&[Some(&p.expr()), Some(&Expr::identity(3))]]).unwrap_err();
        assert!(matches!(bad, LmiError::BlockMismatch { block_row: 0, block_col: 1, .. }), "{bad}");
        let und = Expr::block(&[&[Some(&p.expr()), None], &[None, None]]).unwrap_err();
        assert!(matches!(und, LmiError::BlockUndetermined { .. }));
        let other = SymMatrixVar { offset: 0, n: 2, owner: 8 };
        assert_eq!(p.expr().add(&other.expr()).unwrap_err(), LmiError::ForeignVariable);
    }
}
