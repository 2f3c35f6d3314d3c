//! A small compressed-sparse-column matrix of `f64`, the storage of every constant and
//! coefficient matrix in this crate.
//!
//! Why our own type: the modelling layer needs exactly a handful of operations (sum, product,
//! transpose, Kronecker product, block placement) on matrices that are usually very sparse
//! (Kronecker products of 2×2 blocks with tridiagonal graph matrices), and it must never
//! densify. Row indices are sorted within each column, without duplicates, and exact zeros
//! are dropped, so equality of patterns is structural.

use nalgebra::DMatrix;

/// Sparse matrix in compressed sparse column form.
#[derive(Clone, Debug, PartialEq)]
pub struct SparseMatrix {
    nrows: usize,
    ncols: usize,
    /// `col_ptr[j]..col_ptr[j+1]` indexes column `j` in `row_idx`/`values`.
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    values: Vec<f64>,
}

impl SparseMatrix {
    /// The all-zero `nrows × ncols` matrix.
    pub fn zeros(nrows: usize, ncols: usize) -> Self {
        Self { nrows, ncols, col_ptr: vec![0; ncols + 1], row_idx: Vec::new(), values: Vec::new() }
    }

    /// The `n × n` identity.
    pub fn identity(n: usize) -> Self {
        Self::diagonal(&vec![1.0; n])
    }

    /// A diagonal matrix with the given diagonal.
    pub fn diagonal(diag: &[f64]) -> Self {
        Self::from_triplets(diag.len(), diag.len(), diag.iter().enumerate().map(|(i, &v)| (i, i, v)))
    }

    /// Builds a matrix from `(row, col, value)` entries; duplicates are summed, zeros dropped.
    ///
    /// # Panics
    /// If an index is out of range (a programming error, not a modelling one).
    pub fn from_triplets(nrows: usize, ncols: usize, entries: impl IntoIterator<Item = (usize, usize, f64)>) -> Self {
        let entries: Vec<(usize, usize, f64)> = entries.into_iter().collect();
        let mut count = vec![0usize; ncols + 1];
        for &(r, c, _) in &entries {
            assert!(r < nrows && c < ncols, "triplet ({r}, {c}) outside {nrows}x{ncols}");
            count[c + 1] += 1;
        }
        for j in 0..ncols {
            count[j + 1] += count[j];
        }
        let mut next = count.clone();
        let mut rows = vec![0usize; entries.len()];
        let mut vals = vec![0f64; entries.len()];
        for &(r, c, v) in &entries {
            let k = next[c];
            rows[k] = r;
            vals[k] = v;
            next[c] += 1;
        }
        // Sort each column by row, sum duplicates, drop zeros.
        let mut col_ptr = Vec::with_capacity(ncols + 1);
        let mut row_idx = Vec::with_capacity(entries.len());
        let mut values = Vec::with_capacity(entries.len());
        col_ptr.push(0);
        let mut perm: Vec<usize> = Vec::new();
        for j in 0..ncols {
            let (lo, hi) = (count[j], count[j + 1]);
            perm.clear();
            perm.extend(lo..hi);
            perm.sort_unstable_by_key(|&k| rows[k]);
            let col_start = row_idx.len();
            for &k in &perm {
                if row_idx.len() > col_start && *row_idx.last().unwrap() == rows[k] {
                    *values.last_mut().unwrap() += vals[k];
                } else {
                    row_idx.push(rows[k]);
                    values.push(vals[k]);
                }
            }
            // Drop entries that are exactly zero (given as zero or cancelled).
            let mut keep = col_start;
            for t in col_start..row_idx.len() {
                if values[t] != 0.0 {
                    row_idx[keep] = row_idx[t];
                    values[keep] = values[t];
                    keep += 1;
                }
            }
            row_idx.truncate(keep);
            values.truncate(keep);
            col_ptr.push(row_idx.len());
        }
        Self { nrows, ncols, col_ptr, row_idx, values }
    }

    /// Converts a dense matrix, keeping only its nonzero entries.
    pub fn from_dense(m: &DMatrix<f64>) -> Self {
        let mut col_ptr = Vec::with_capacity(m.ncols() + 1);
        let mut row_idx = Vec::new();
        let mut values = Vec::new();
        col_ptr.push(0);
        for j in 0..m.ncols() {
            for i in 0..m.nrows() {
                let v = m[(i, j)];
                if v != 0.0 {
                    row_idx.push(i);
                    values.push(v);
                }
            }
            col_ptr.push(row_idx.len());
        }
        Self { nrows: m.nrows(), ncols: m.ncols(), col_ptr, row_idx, values }
    }

    /// Dense copy (for small matrices, reports and tests).
    pub fn to_dense(&self) -> DMatrix<f64> {
        let mut m = DMatrix::zeros(self.nrows, self.ncols);
        for (i, j, v) in self.iter() {
            m[(i, j)] = v;
        }
        m
    }

    /// Number of rows.
    pub fn nrows(&self) -> usize {
        self.nrows
    }
    /// Number of columns.
    pub fn ncols(&self) -> usize {
        self.ncols
    }
    /// `(nrows, ncols)`.
    pub fn shape(&self) -> (usize, usize) {
        (self.nrows, self.ncols)
    }
    /// Number of stored (nonzero) entries.
    pub fn nnz(&self) -> usize {
        self.values.len()
    }
    /// Column pointers (length `ncols + 1`): column `j` is `col_ptr[j]..col_ptr[j+1]` of
    /// [`row_indices`](Self::row_indices) and [`values`](Self::values).
    pub fn col_ptr(&self) -> &[usize] {
        &self.col_ptr
    }
    /// Row index of each stored entry, sorted and without duplicates within each column.
    pub fn row_indices(&self) -> &[usize] {
        &self.row_idx
    }
    /// Value of each stored entry, aligned with [`row_indices`](Self::row_indices).
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Entries of column `j` as `(row, value)`.
    pub fn column(&self, j: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let r = self.col_ptr[j]..self.col_ptr[j + 1];
        self.row_idx[r.clone()].iter().copied().zip(self.values[r].iter().copied())
    }

    /// All stored entries as `(row, col, value)`, column by column.
    pub fn iter(&self) -> impl Iterator<Item = (usize, usize, f64)> + '_ {
        (0..self.ncols).flat_map(move |j| self.column(j).map(move |(i, v)| (i, j, v)))
    }

    /// Entry `(i, j)` (zero if not stored).
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let r = self.col_ptr[j]..self.col_ptr[j + 1];
        match self.row_idx[r.clone()].binary_search(&i) {
            Ok(k) => self.values[r.start + k],
            Err(_) => 0.0,
        }
    }

    /// Largest absolute entry (0 for an empty matrix).
    pub fn max_abs(&self) -> f64 {
        self.values.iter().fold(0.0, |m, v| m.max(v.abs()))
    }

    /// Sum of the diagonal.
    pub fn trace(&self) -> f64 {
        (0..self.nrows.min(self.ncols)).map(|i| self.get(i, i)).sum()
    }

    /// `alpha · self`.
    pub fn scaled(&self, alpha: f64) -> Self {
        if alpha == 0.0 {
            return Self::zeros(self.nrows, self.ncols);
        }
        let mut out = self.clone();
        out.values.iter_mut().for_each(|v| *v *= alpha);
        out
    }

    /// Transpose.
    pub fn transpose(&self) -> Self {
        let mut count = vec![0usize; self.nrows + 1];
        for &r in &self.row_idx {
            count[r + 1] += 1;
        }
        for i in 0..self.nrows {
            count[i + 1] += count[i];
        }
        let mut next = count.clone();
        let mut row_idx = vec![0usize; self.nnz()];
        let mut values = vec![0f64; self.nnz()];
        // Columns are visited in order, so rows of the transpose come out sorted.
        for (i, j, v) in self.iter() {
            let k = next[i];
            row_idx[k] = j;
            values[k] = v;
            next[i] += 1;
        }
        Self { nrows: self.ncols, ncols: self.nrows, col_ptr: count, row_idx, values }
    }

    /// `alpha · self + beta · other`; shapes must agree (checked by the caller).
    pub fn lin_comb(alpha: f64, a: &Self, beta: f64, b: &Self) -> Self {
        assert_eq!(a.shape(), b.shape(), "lin_comb shape mismatch");
        let mut col_ptr = Vec::with_capacity(a.ncols + 1);
        let mut row_idx = Vec::with_capacity(a.nnz() + b.nnz());
        let mut values = Vec::with_capacity(a.nnz() + b.nnz());
        col_ptr.push(0);
        for j in 0..a.ncols {
            let (mut p, pe) = (a.col_ptr[j], a.col_ptr[j + 1]);
            let (mut q, qe) = (b.col_ptr[j], b.col_ptr[j + 1]);
            while p < pe || q < qe {
                let (r, v) = if q >= qe || (p < pe && a.row_idx[p] < b.row_idx[q]) {
                    p += 1;
                    (a.row_idx[p - 1], alpha * a.values[p - 1])
                } else if p >= pe || b.row_idx[q] < a.row_idx[p] {
                    q += 1;
                    (b.row_idx[q - 1], beta * b.values[q - 1])
                } else {
                    p += 1;
                    q += 1;
                    (a.row_idx[p - 1], alpha * a.values[p - 1] + beta * b.values[q - 1])
                };
                if v != 0.0 {
                    row_idx.push(r);
                    values.push(v);
                }
            }
            col_ptr.push(row_idx.len());
        }
        Self { nrows: a.nrows, ncols: a.ncols, col_ptr, row_idx, values }
    }

    /// Matrix product `self · other` (Gustavson's column-by-column algorithm; inner
    /// dimensions are checked by the caller).
    pub fn matmul(&self, other: &Self) -> Self {
        assert_eq!(self.ncols, other.nrows, "matmul inner dimension mismatch");
        let m = self.nrows;
        let mut acc = vec![0f64; m];
        let mut mark = vec![usize::MAX; m];
        let mut pattern: Vec<usize> = Vec::new();
        let mut col_ptr = Vec::with_capacity(other.ncols + 1);
        let mut row_idx = Vec::new();
        let mut values = Vec::new();
        col_ptr.push(0);
        for j in 0..other.ncols {
            pattern.clear();
            for (k, bkj) in other.column(j) {
                for (i, aik) in self.column(k) {
                    if mark[i] != j {
                        mark[i] = j;
                        acc[i] = 0.0;
                        pattern.push(i);
                    }
                    acc[i] += aik * bkj;
                }
            }
            pattern.sort_unstable();
            for &i in &pattern {
                if acc[i] != 0.0 {
                    row_idx.push(i);
                    values.push(acc[i]);
                }
            }
            col_ptr.push(row_idx.len());
        }
        Self { nrows: m, ncols: other.ncols, col_ptr, row_idx, values }
    }

    /// Kronecker product `a ⊗ b`.
    pub fn kron(a: &Self, b: &Self) -> Self {
        let (nr, nc) = (a.nrows * b.nrows, a.ncols * b.ncols);
        let mut col_ptr = Vec::with_capacity(nc + 1);
        let mut row_idx = Vec::with_capacity(a.nnz() * b.nnz());
        let mut values = Vec::with_capacity(a.nnz() * b.nnz());
        col_ptr.push(0);
        for ja in 0..a.ncols {
            for jb in 0..b.ncols {
                for (ia, va) in a.column(ja) {
                    for (ib, vb) in b.column(jb) {
                        let v = va * vb;
                        if v != 0.0 {
                            row_idx.push(ia * b.nrows + ib);
                            values.push(v);
                        }
                    }
                }
                col_ptr.push(row_idx.len());
            }
        }
        Self { nrows: nr, ncols: nc, col_ptr, row_idx, values }
    }

    /// `max |a_ij − a_ji|` over all entries (square matrices only).
    pub fn asymmetry(&self) -> f64 {
        assert_eq!(self.nrows, self.ncols);
        let mut worst = 0f64;
        for (i, j, v) in self.iter() {
            worst = worst.max((v - self.get(j, i)).abs());
        }
        worst
    }

    /// `(self + selfᵀ)/2`.
    pub fn symmetric_part(&self) -> Self {
        Self::lin_comb(0.5, self, 0.5, &self.transpose())
    }

    /// Places `self` at offset `(r0, c0)`, yielding shifted triplets.
    pub(crate) fn shifted(&self, r0: usize, c0: usize) -> impl Iterator<Item = (usize, usize, f64)> + '_ {
        self.iter().map(move |(i, j, v)| (i + r0, j + c0, v))
    }
}

/// Anything usable as a constant matrix in an expression: dense `nalgebra` matrices and
/// [`SparseMatrix`]. Conversion is cheap for sparse input and drops zeros of dense input.
pub trait ConstantMatrix {
    /// The matrix in this crate's sparse form.
    fn to_sparse(&self) -> SparseMatrix;
}

impl ConstantMatrix for SparseMatrix {
    fn to_sparse(&self) -> SparseMatrix {
        self.clone()
    }
}

impl ConstantMatrix for DMatrix<f64> {
    fn to_sparse(&self) -> SparseMatrix {
        SparseMatrix::from_dense(self)
    }
}

impl<T: ConstantMatrix + ?Sized> ConstantMatrix for &T {
    fn to_sparse(&self) -> SparseMatrix {
        (**self).to_sparse()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(r: usize, c: usize, seed: u64) -> DMatrix<f64> {
        // Deterministic, sparse-ish pseudo-random matrix.
        let mut s = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        DMatrix::from_fn(r, c, |_, _| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let u = (s >> 33) as f64 / (1u64 << 31) as f64;
            if u < 0.4 {
                0.0
            } else {
                (u - 0.7) * 3.0
            }
        })
    }

    #[test]
    fn dense_round_trip_and_triplet_duplicates() {
        let d = sample(4, 3, 1);
        assert_eq!(SparseMatrix::from_dense(&d).to_dense(), d);
        let s = SparseMatrix::from_triplets(2, 2, [(1, 0, 1.0), (1, 0, 2.0), (0, 1, 1.0), (0, 1, -1.0)]);
        assert_eq!(s.nnz(), 1, "duplicates summed and the cancelled entry dropped");
        assert_eq!(s.get(1, 0), 3.0);
    }

    #[test]
    fn operations_match_dense() {
        let a = sample(4, 3, 2);
        let b = sample(3, 5, 3);
        let c = sample(4, 3, 4);
        let (sa, sb, sc) = (SparseMatrix::from_dense(&a), SparseMatrix::from_dense(&b), SparseMatrix::from_dense(&c));
        assert!((sa.matmul(&sb).to_dense() - &a * &b).abs().max() < 1e-14);
        assert_eq!(sa.transpose().to_dense(), a.transpose());
        assert!((SparseMatrix::lin_comb(2.0, &sa, -3.0, &sc).to_dense() - (&a * 2.0 - &c * 3.0)).abs().max() < 1e-14);
        assert!((SparseMatrix::kron(&sa, &sb).to_dense() - a.kronecker(&b)).abs().max() < 1e-14);
        let sq = sample(4, 4, 5);
        let ssq = SparseMatrix::from_dense(&sq);
        assert!((ssq.asymmetry() - (&sq - sq.transpose()).abs().max()).abs() < 1e-15);
        assert!((ssq.trace() - sq.trace()).abs() < 1e-15);
    }
}
