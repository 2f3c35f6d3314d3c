//! The one place that knows Clarabel's PSD-triangle vectorization.
//!
//! Clarabel 0.11.1's `PSDTriangleConeT(n)` holds a symmetric `n × n` matrix `S` as the
//! vector of its upper triangle, column by column, with every off-diagonal entry multiplied
//! by √2 (see `mat_to_svec`/`svec_to_mat` in clarabel's `src/algebra/dense/matrix_math.rs`,
//! which use `(M[r,c] + M[c,r]) / √2`, equal to `√2 · M[r,c]` for symmetric `M`). Hence
//!
//! ```text
//! svec(S) = [S₀₀, √2 S₀₁, S₁₁, √2 S₀₂, √2 S₁₂, S₂₂, …],   index(i ≤ j) = j(j+1)/2 + i,
//! ```
//!
//! and the scaling makes the map an isometry: `tr(A B) = svec(A)ᵀ svec(B)`.
//! Nothing else in this crate writes √2: it calls [`scale`], [`svec`] or [`smat`].

use nalgebra::DMatrix;
use std::f64::consts::SQRT_2;

/// Length of the vectorized upper triangle of an `n × n` matrix: `n(n+1)/2`.
pub(crate) fn len(n: usize) -> usize {
    n * (n + 1) / 2
}

/// Position of entry `(i, j)`, `i ≤ j`, in the vector.
pub(crate) fn index(i: usize, j: usize) -> usize {
    debug_assert!(i <= j);
    j * (j + 1) / 2 + i
}

/// Factor applied to entry `(i, j)`, `i ≤ j`: 1 on the diagonal, √2 off it.
pub(crate) fn scale(i: usize, j: usize) -> f64 {
    if i == j {
        1.0
    } else {
        SQRT_2
    }
}

/// Inverse of [`index`]: the `(i, j)`, `i ≤ j`, stored at position `k`.
pub(crate) fn position(k: usize) -> (usize, usize) {
    // Largest j with j(j+1)/2 <= k.
    let mut j = (((8 * k + 1) as f64).sqrt() as usize).saturating_sub(1) / 2;
    while index(0, j + 1) <= k {
        j += 1;
    }
    while index(0, j) > k {
        j -= 1;
    }
    (k - index(0, j), j)
}

/// `svec(S)` of a symmetric matrix (reads the upper triangle only).
#[cfg(test)]
pub(crate) fn svec(s: &DMatrix<f64>) -> Vec<f64> {
    assert!(s.is_square(), "svec needs a square matrix");
    let n = s.nrows();
    let mut out = Vec::with_capacity(len(n));
    for j in 0..n {
        for i in 0..=j {
            out.push(scale(i, j) * s[(i, j)]);
        }
    }
    out
}

/// The symmetric matrix whose `svec` is `v`.
///
/// # Panics
/// If `v.len()` is not a triangular number `n(n+1)/2`.
pub(crate) fn smat(v: &[f64]) -> DMatrix<f64> {
    let n = side(v.len()).unwrap_or_else(|| panic!("{} is not a triangular number", v.len()));
    let mut m = DMatrix::zeros(n, n);
    for j in 0..n {
        for i in 0..=j {
            let x = v[index(i, j)] / scale(i, j);
            m[(i, j)] = x;
            m[(j, i)] = x;
        }
    }
    m
}

/// The `n` with `len(n) == l`, if any.
pub(crate) fn side(l: usize) -> Option<usize> {
    let n = ((((8 * l + 1) as f64).sqrt() - 1.0) / 2.0).round() as usize;
    (len(n) == l).then_some(n)
}

/// Entries of `svec(S)` for a sparse symmetric `S` given by its stored entries
/// `(i, j, value)`: the entries with `i ≤ j` become `(index(i, j), scale(i, j) · value)`;
/// those below the diagonal are ignored (the caller has checked symmetry).
pub(crate) fn svec_entries(entries: impl IntoIterator<Item = (usize, usize, f64)>) -> impl Iterator<Item = (usize, f64)> {
    entries.into_iter().filter(|&(i, j, _)| i <= j).map(|(i, j, v)| (index(i, j), scale(i, j) * v))
}

/// The inverse of [`svec_entries`] for one stored value: position `k` holding `v` is the
/// matrix entry `(i, j, v / scale(i, j))`, `i ≤ j` (and its mirror `(j, i)`).
pub(crate) fn unsvec_entry(k: usize, v: f64) -> (usize, usize, f64) {
    let (i, j) = position(k);
    (i, j, v / scale(i, j))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn sym(n: usize, vals: &[f64]) -> DMatrix<f64> {
        let m = DMatrix::from_fn(n, n, |i, j| vals[(i * n + j) % vals.len()]);
        (&m + m.transpose()) * 0.5
    }

    #[test]
    fn layout_is_upper_triangle_column_major_with_sqrt2() {
        let s = DMatrix::from_row_slice(3, 3, &[1.0, 2.0, 4.0, 2.0, 3.0, 5.0, 4.0, 5.0, 6.0]);
        let r2 = 2f64.sqrt();
        assert_eq!(svec(&s), vec![1.0, 2.0 * r2, 3.0, 4.0 * r2, 5.0 * r2, 6.0]);
        for k in 0..len(7) {
            let (i, j) = position(k);
            assert!(i <= j && index(i, j) == k);
        }
        assert_eq!(side(10), Some(4));
        assert_eq!(side(11), None);
    }

    proptest! {
        #[test]
        fn round_trip_and_inner_product(n in 1usize..8, a in prop::collection::vec(-5.0f64..5.0, 64), b in prop::collection::vec(-5.0f64..5.0, 64)) {
            let (sa, sb) = (sym(n, &a), sym(n, &b));
            let va = svec(&sa);
            prop_assert_eq!(va.len(), len(n));
            prop_assert!((smat(&va) - &sa).abs().max() < 1e-14);
            let tr = (&sa * &sb).trace();
            let dot: f64 = va.iter().zip(svec(&sb)).map(|(x, y)| x * y).sum();
            prop_assert!((tr - dot).abs() <= 1e-12 * (1.0 + tr.abs()));
            // The sparse route agrees with the dense one.
            let mut sparse = vec![0.0; len(n)];
            for (k, v) in svec_entries((0..n).flat_map(|j| (0..n).map(move |i| (i, j))).map(|(i, j)| (i, j, sa[(i, j)]))) {
                sparse[k] += v;
            }
            prop_assert_eq!(sparse, va);
        }
    }
}
