//! The one certificate type: what a certification run reports, for every criterion (Theorem 1,
//! Theorem 2, the Bessel–Legendre functional, and whatever comes next).
//!
//! Sign convention (the `--json` contract): every condition reports `max_eig`, the largest
//! eigenvalue of the condition's matrix written in the form "M ≺ 0", rebuilt at the returned
//! point in f64. Negative means satisfied. A condition "P ≻ 0" is reported as "−P ≺ 0", so its
//! `max_eig` is −λ_min(P).

use nalgebra::DMatrix;
use serde::ser::SerializeMap;
use serde::{Serialize, Serializer};

/// Kinds written as one word in reports and JSON: `name()` gives the word (`from_name` reads it
/// back), and `Serialize` and `Display` write it, so they cannot disagree.
/// `named_kinds! { Kind { Variant => "word", .. } .. }` for enums of unit variants declared
/// beside it.
macro_rules! named_kinds {
    ($($kind:ident { $($variant:ident => $word:literal),+ $(,)? })*) => {
        $(
            impl $kind {
                /// The word in reports and JSON.
                pub fn name(self) -> &'static str {
                    match self {
                        $($kind::$variant => $word),+
                    }
                }

                /// The kind named `word` (the inverse of `name`).
                #[allow(dead_code)]
                pub fn from_name(word: &str) -> Option<Self> {
                    match word {
                        $($word => Some($kind::$variant),)+
                        _ => None,
                    }
                }
            }

            impl serde::Serialize for $kind {
                fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
                    serializer.serialize_str(self.name())
                }
            }

            impl std::fmt::Display for $kind {
                fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                    f.write_str(self.name())
                }
            }
        )*
    };
}
pub(crate) use named_kinds;

/// One condition of a theorem, rebuilt and checked at the returned point.
#[derive(Debug, Clone, Serialize)]
pub struct Condition {
    /// Short name as in the paper: "P > 0", "PE + E'P < 0", "C1", "C2", "C3".
    pub name: String,
    /// What the matrix is, in words (for the human report).
    pub description: String,
    /// Largest eigenvalue of the matrix in "≺ 0" form; negative means satisfied.
    pub max_eig: f64,
    /// The margin ε asked of the solver (the LMI was posed as M ⪯ −ε I).
    pub requested_margin: f64,
    /// `max_eig < 0` after the independent check (roundoff accounted for by the checker).
    pub satisfied: bool,
}

impl Condition {
    /// One LMI as the `lmi` crate's independent check proved it (`max_eig` in the "≺ 0" sign
    /// convention; `description` names the verification route).
    pub fn from_lmi(l: &lmi::LmiReport) -> Condition {
        Condition {
            name: l.name.clone(),
            description: format!("side {}, proved by {:?}", l.size, l.method),
            max_eig: l.max_eig_neg_form(),
            requested_margin: l.requested_margin,
            satisfied: l.passed,
        }
    }
}

/// The solver's side of a run: how far to trust optimality (validity is `Condition::satisfied`).
#[derive(Debug, Clone, Serialize)]
pub struct SolverInfo {
    /// Clarabel's status, e.g. "Solved", "AlmostSolved", "PrimalInfeasible".
    pub status: String,
    /// Clarabel's interior-point iterations.
    pub iterations: u32,
    /// Time spent on the solve, in seconds (Clarabel's setup and solve for the paper's theorems;
    /// for the LKF criteria the whole computation, retries and checks included).
    pub solve_time_s: f64,
}

/// One named value of a certificate.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// A number, or `None` (JSON `null`) when the solver returned none.
    Scalar(Option<f64>),
    /// A dense matrix (JSON: array of rows).
    Matrix(DMatrix<f64>),
    /// A word describing the form, e.g. `"Q = tau*r*C2m + delta*I"`.
    Text(String),
    /// A group of values, e.g. the exact reduction's numbers.
    Group(Certificate),
}

/// The matrices and scalars of a certificate (or of the best point found), by name, in the
/// order they were added; JSON: an object, matrices as arrays of rows.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Certificate {
    entries: Vec<(String, Value)>,
}

impl Certificate {
    /// An empty certificate.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds (or replaces) one entry; chainable.
    pub fn with(mut self, name: &str, value: Value) -> Self {
        self.set(name, value);
        self
    }

    /// Adds one entry, or replaces the value of the entry of that name in its place.
    pub fn set(&mut self, name: &str, value: Value) {
        match self.entries.iter_mut().find(|(k, _)| k == name) {
            Some(slot) => slot.1 = value,
            None => self.entries.push((name.to_string(), value)),
        }
    }

    /// Adds (or replaces) a scalar entry; `None` is written as JSON `null`. Chainable.
    pub fn scalar_entry(self, name: &str, x: impl Into<Option<f64>>) -> Self {
        self.with(name, Value::Scalar(x.into()))
    }

    /// Adds (or replaces) a matrix entry (copied). Chainable.
    pub fn matrix_entry(self, name: &str, m: &DMatrix<f64>) -> Self {
        self.with(name, Value::Matrix(m.clone()))
    }

    /// Adds (or replaces) a text entry. Chainable.
    pub fn text_entry(self, name: &str, s: &str) -> Self {
        self.with(name, Value::Text(s.to_string()))
    }

    /// The entry of that name, if any.
    pub fn get(&self, name: &str) -> Option<&Value> {
        self.entries.iter().find(|(k, _)| k == name).map(|(_, v)| v)
    }

    /// A scalar entry's value (`None` when absent, null or not a scalar).
    pub fn scalar(&self, name: &str) -> Option<f64> {
        match self.get(name) {
            Some(Value::Scalar(x)) => *x,
            _ => None,
        }
    }

    /// A matrix entry.
    pub fn matrix(&self, name: &str) -> Option<&DMatrix<f64>> {
        match self.get(name) {
            Some(Value::Matrix(m)) => Some(m),
            _ => None,
        }
    }

    /// Whether there are no entries.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The entries' names, in the order they were added.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.entries.iter().map(|(k, _)| k.as_str())
    }
}

/// Rows of a matrix, the JSON form of matrices everywhere in this crate.
pub(crate) fn matrix_rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows()).map(|i| m.row(i).iter().copied().collect()).collect()
}

impl Serialize for Value {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Value::Scalar(x) => x.serialize(s),
            Value::Matrix(m) => matrix_rows(m).serialize(s),
            Value::Text(t) => t.serialize(s),
            Value::Group(g) => g.serialize(s),
        }
    }
}

impl Serialize for Certificate {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut map = s.serialize_map(Some(self.entries.len()))?;
        for (k, v) in &self.entries {
            map.serialize_entry(k, v)?;
        }
        map.end()
    }
}

/// The answer of a certification run, for any criterion.
#[derive(Debug, Clone, Serialize)]
pub struct CheckReport {
    /// The criterion's name: `theorem1`, `theorem2`, `bessel-legendre:N`.
    pub criterion: String,
    /// The heading of the human report, e.g. "Theorem 2" or "Bessel-Legendre LKF (order 2) of
    /// the nominal loop" (set where the report is made: nothing matches on `criterion`).
    #[serde(skip)]
    pub title: String,
    /// 1 or 2 for the paper's theorems (absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub theorem: Option<u8>,
    /// True only when every condition passed the independent eigenvalue check.
    pub certified: bool,
    /// The delay the conditions were evaluated at (0 for Theorem 1).
    pub tau: f64,
    /// Every condition, as checked at the returned point.
    pub conditions: Vec<Condition>,
    /// The certificate's matrices and scalars (of the best point found when not certified).
    pub certificate: Certificate,
    /// None when no solver was needed (e.g. Theorem 1 with every gain given).
    pub solver: Option<SolverInfo>,
    /// What a positive answer proves, about which loop.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub covers: Option<String>,
    /// Plain-language remarks: which parameters were searched, what the result covers,
    /// why a check failed.
    pub notes: Vec<String>,
}

/// A number as a person writes it in a message: `0.1`, `-1`, `1e308`, `1e-17`.
pub(crate) fn number(x: f64) -> String {
    if x != 0.0 && x.is_finite() && (x.abs() >= 1e6 || x.abs() < 1e-4) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}
