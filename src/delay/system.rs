//! The linear time-delay system `ẋ(t) = A x(t) + A_d x(t − h)` with a single constant delay `h`.
//!
//! Kept deliberately small: it is the common input of the exact delay margin
//! ([`super::exact_delay_margin`]), the spectral cross-check ([`super::rightmost_roots`]) and the
//! Lyapunov–Krasovskii certificates built on top of it.

use std::path::Path;

use nalgebra::DMatrix;
use serde::Deserialize;

use super::DelayError;

/// `ẋ = A x + A_d x(t − h)`: `a` and `ad` are square, of the same size, with finite entries;
/// optionally with a disturbance input and a performance output ([`Io`]).
#[derive(Debug, Clone, PartialEq)]
pub struct DelaySystem {
    /// `A`, the undelayed state matrix (n×n).
    pub a: DMatrix<f64>,
    /// `A_d`, the matrix of the delayed state `x(t − h)` (n×n).
    pub ad: DMatrix<f64>,
    /// `ẋ = A x + A_d x(t − h) + B_w w`, `z = C x + D w`: the input and output of the L2 gain
    /// (`None`: the file has no `b_w`, and there is no L2 gain).
    pub io: Option<Io>,
}

/// The disturbance input `B_w` (n×m) and the performance output `C` (p×n), `D` (p×m) of a
/// delay system: `z = C x + D w`.
#[derive(Debug, Clone, PartialEq)]
pub struct Io {
    /// `B_w` (n×m), the disturbance input.
    pub b_w: DMatrix<f64>,
    /// `C` (p×n), the state-to-output matrix.
    pub c: DMatrix<f64>,
    /// `D` (p×m), the feedthrough; zero when the file omits it.
    pub d: DMatrix<f64>,
}

/// The JSON form `{"a": [[...]], "ad": [[...]]}` (rows); unknown fields are errors.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DelaySystemFile {
    a: Vec<Vec<f64>>,
    ad: Vec<Vec<f64>>,
    /// Disturbance input `B_w` (n×m); with it `c` is required.
    #[serde(default)]
    b_w: Option<Vec<Vec<f64>>>,
    /// Performance output `C` (p×n).
    #[serde(default)]
    c: Option<Vec<Vec<f64>>>,
    /// Feedthrough `D` (p×m), default 0.
    #[serde(default)]
    d: Option<Vec<Vec<f64>>>,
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
            check_entries(name, m)?;
        }
        Ok(Self { a, ad, io: None })
    }

    /// Adds the disturbance input and performance output `z = C x + D w` (`d = None`: zero),
    /// checking that `b_w` has n rows, `c` n columns, `d` is p×m, and every entry is finite.
    pub fn with_io(mut self, b_w: DMatrix<f64>, c: DMatrix<f64>, d: Option<DMatrix<f64>>) -> Result<Self, DelayError> {
        let n = self.dim();
        let d = d.unwrap_or_else(|| DMatrix::zeros(c.nrows(), b_w.ncols()));
        let expect = |name: &'static str, m: &DMatrix<f64>, rows: usize, cols: usize| {
            if m.nrows() == rows && m.ncols() == cols && rows > 0 && cols > 0 {
                Ok(())
            } else {
                Err(DelayError::IoShape { name, rows: m.nrows(), cols: m.ncols(), expected: format!("{rows}x{cols}, nonempty") })
            }
        };
        expect("b_w", &b_w, n, b_w.ncols().max(1))?;
        expect("c", &c, c.nrows().max(1), n)?;
        expect("d", &d, c.nrows(), b_w.ncols())?;
        for (name, m) in [("b_w", &b_w), ("c", &c), ("d", &d)] {
            check_entries(name, m)?;
        }
        self.io = Some(Io { b_w, c, d });
        Ok(self)
    }

    /// Builds from row-major rows, checking that every row has the same length.
    pub fn from_rows(a: &[Vec<f64>], ad: &[Vec<f64>]) -> Result<Self, DelayError> {
        Self::new(rows_to_matrix("a", a)?, rows_to_matrix("ad", ad)?)
    }

    /// Parses and validates the JSON form.
    pub fn from_json_str(text: &str) -> Result<Self, DelayError> {
        let file: DelaySystemFile = crate::model::json::from_str(text)?;
        Self::from_parts(&file.a, &file.ad, file.b_w.as_deref(), file.c.as_deref(), file.d.as_deref())
    }

    /// From row-major rows with the optional disturbance input and performance output (`b_w`
    /// and `c` together, `d` only with them), validated as [`DelaySystem::with_io`].
    pub fn from_parts(
        a: &[Vec<f64>],
        ad: &[Vec<f64>],
        b_w: Option<&[Vec<f64>]>,
        c: Option<&[Vec<f64>]>,
        d: Option<&[Vec<f64>]>,
    ) -> Result<Self, DelayError> {
        let system = Self::from_rows(a, ad)?;
        match (b_w, c, d) {
            (None, None, None) => Ok(system),
            (Some(b_w), Some(c), d) => {
                let d = d.map(|d| rows_to_matrix("d", d)).transpose()?;
                system.with_io(rows_to_matrix("b_w", b_w)?, rows_to_matrix("c", c)?, d)
            }
            (None, _, _) => Err(DelayError::IoMissing { missing: "b_w", given: "c or d" }),
            (Some(_), None, _) => Err(DelayError::IoMissing { missing: "c", given: "b_w" }),
        }
    }

    /// Reads, parses and validates a system file.
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self, DelayError> {
        let path = path.as_ref();
        let text = crate::model::json::read_bounded(path, crate::model::json::MAX_INPUT_BYTES)
            .map_err(|source| DelayError::Io { path: path.display().to_string(), source })?;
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
pub(super) const MAX_ENTRY: f64 = 1e6;

/// The JSON form `{"a": rows, "ad": rows}`, so that `from_json_str` round-trips.
impl serde::Serialize for DelaySystem {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use crate::report::matrix_rows;
        #[derive(serde::Serialize)]
        struct Rows {
            a: Vec<Vec<f64>>,
            ad: Vec<Vec<f64>>,
            #[serde(skip_serializing_if = "Option::is_none")]
            b_w: Option<Vec<Vec<f64>>>,
            #[serde(skip_serializing_if = "Option::is_none")]
            c: Option<Vec<Vec<f64>>>,
            #[serde(skip_serializing_if = "Option::is_none")]
            d: Option<Vec<Vec<f64>>>,
        }
        let io = self.io.as_ref();
        Rows {
            a: matrix_rows(&self.a),
            ad: matrix_rows(&self.ad),
            b_w: io.map(|io| matrix_rows(&io.b_w)),
            c: io.map(|io| matrix_rows(&io.c)),
            d: io.map(|io| matrix_rows(&io.d)),
        }
        .serialize(s)
    }
}

fn check_entries(name: &'static str, m: &DMatrix<f64>) -> Result<(), DelayError> {
    for i in 0..m.nrows() {
        for j in 0..m.ncols() {
            if !(-MAX_ENTRY..=MAX_ENTRY).contains(&m[(i, j)]) {
                return Err(DelayError::NonFinite { name, i, j, value: m[(i, j)] });
            }
        }
    }
    Ok(())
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
