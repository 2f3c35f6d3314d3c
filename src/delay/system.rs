//! The linear time-delay system `ẋ(t) = A x(t) + A_d x(t − h)` with a single constant delay `h`.
//!
//! Kept deliberately small: it is the common input of the exact delay margin
//! ([`super::exact_delay_margin`]), the spectral cross-check ([`super::rightmost_roots`]) and the
//! Lyapunov–Krasovskii certificates built on top of it.

use std::path::Path;

use nalgebra::DMatrix;
use serde::Deserialize;

use super::DelayError;

/// `ẋ = A x + A_d x(t − h)`: `a` and `ad` are square, of the same size, with finite entries.
#[derive(Debug, Clone, PartialEq)]
pub struct DelaySystem {
    pub a: DMatrix<f64>,
    pub ad: DMatrix<f64>,
}

/// The JSON form `{"a": [[...]], "ad": [[...]]}` (rows); unknown fields are errors.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DelaySystemFile {
    a: Vec<Vec<f64>>,
    ad: Vec<Vec<f64>>,
    /// Free text (where the system comes from); ignored by the computations.
    #[serde(default)]
    #[allow(dead_code)]
    note: Option<String>,
}

impl DelaySystem {
    /// Validates the pair: both square, same size, nonempty, every entry finite.
    pub fn new(a: DMatrix<f64>, ad: DMatrix<f64>) -> Result<Self, DelayError> {
        if a.nrows() == 0 {
            return Err(DelayError::EmptySystem);
        }
        for (name, m) in [("a", &a), ("ad", &ad)] {
            if m.nrows() != m.ncols() {
                return Err(DelayError::NotSquare { name, rows: m.nrows(), cols: m.ncols() });
            }
        }
        if a.nrows() != ad.nrows() {
            return Err(DelayError::SizeMismatch { a: a.nrows(), ad: ad.nrows() });
        }
        for (name, m) in [("a", &a), ("ad", &ad)] {
            for i in 0..m.nrows() {
                for j in 0..m.ncols() {
                    if !(-MAX_ENTRY..=MAX_ENTRY).contains(&m[(i, j)]) {
                        return Err(DelayError::NonFinite { name, i, j, value: m[(i, j)] });
                    }
                }
            }
        }
        Ok(Self { a, ad })
    }

    /// Builds from row-major rows, checking that every row has the same length.
    pub fn from_rows(a: &[Vec<f64>], ad: &[Vec<f64>]) -> Result<Self, DelayError> {
        Self::new(rows_to_matrix("a", a)?, rows_to_matrix("ad", ad)?)
    }

    /// Parses and validates the JSON form.
    pub fn from_json_str(text: &str) -> Result<Self, DelayError> {
        let file: DelaySystemFile = crate::json::from_str(text)?;
        Self::from_rows(&file.a, &file.ad)
    }

    /// Reads, parses and validates a system file.
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self, DelayError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| DelayError::Io { path: path.display().to_string(), source })?;
        Self::from_json_str(&text)
    }

    /// The state dimension n.
    pub fn dim(&self) -> usize {
        self.a.nrows()
    }

    /// `A + A_d`: the system matrix at `h = 0`.
    pub fn undelayed(&self) -> DMatrix<f64> {
        &self.a + &self.ad
    }
}

/// Largest |entry| of A and A_d accepted: the frequency sweep squares the data, and beyond this
/// its eigenvalue problems lose every digit (documented in the README).
pub const MAX_ENTRY: f64 = 1e6;

/// The JSON form `{"a": rows, "ad": rows}`, so that `from_json_str` round-trips.
impl serde::Serialize for DelaySystem {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        #[derive(serde::Serialize)]
        struct Rows {
            a: Vec<Vec<f64>>,
            ad: Vec<Vec<f64>>,
        }
        Rows { a: crate::report::matrix_rows(&self.a), ad: crate::report::matrix_rows(&self.ad) }.serialize(s)
    }
}

fn rows_to_matrix(name: &'static str, rows: &[Vec<f64>]) -> Result<DMatrix<f64>, DelayError> {
    let n = rows.len();
    let cols = rows.first().map_or(0, Vec::len);
    for (row, r) in rows.iter().enumerate() {
        if r.len() != cols {
            return Err(DelayError::RaggedRows { name, row, len: r.len(), expected: cols });
        }
    }
    Ok(DMatrix::from_fn(n, cols, |i, j| rows[i][j]))
}
