//! Communication topology of the team: adjacency `A = [a_ij]`, pinning gains `B = diag(b_i)`,
//! Laplacian `L = D − A` and `H = L + B` (paper, Section II.A).
//!
//! Assumptions 1–2 of the paper (undirected connected graph, at least one informed vehicle) make
//! `H` positive definite; every way an input can break them is a [`GraphError`] that names the
//! offending entry. Vehicle indices in messages are 0-based, matching positions in the JSON arrays.

use std::path::Path;

use nalgebra::{DMatrix, DVector, SymmetricEigen};
use serde::Deserialize;

/// Largest edge weight and b_i accepted: the analyses square and multiply them (H², Kp² H B),
/// and far beyond this the conditioning, not the vehicles, would decide every answer.
pub(super) const MAX_WEIGHT: f64 = 1e6;

/// Why a graph was rejected. Vehicle indices are 0-based, as positions in the JSON arrays.
#[derive(Debug, thiserror::Error)]
pub enum GraphError {
    /// The file could not be read (missing, unreadable, or above the input size limit).
    #[error("cannot read graph file {path}: {source}")]
    Io {
        /// The file as given.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The text is not valid JSON for a graph (a missing or unknown field, a wrong type).
    #[error("graph JSON is malformed: {0}")]
    Json(#[from] crate::model::json::JsonError),
    /// `adjacency` has no rows.
    #[error("the graph is empty: `adjacency` has no rows")]
    Empty,
    /// A row of `adjacency` does not have `n` entries.
    #[error("adjacency is not square: row {row} has {len} entries, expected {n}")]
    NotSquare {
        /// The first such row.
        row: usize,
        /// Its number of entries.
        len: usize,
        /// The number of rows.
        n: usize,
    },
    /// An edge weight `a_ij` is not in `[0, 1e6]` (NaN included).
    #[error("adjacency[{i}][{j}] = {} is not a weight in [0, 1e6]", crate::report::number(*.value))]
    InvalidWeight {
        /// Row of the entry.
        i: usize,
        /// Column of the entry.
        j: usize,
        /// The value given.
        value: f64,
    },
    /// A nonzero diagonal entry `a_ii`.
    #[error("adjacency[{i}][{i}] = {value}: self-loops are not allowed (the diagonal must be 0)")]
    SelfLoop {
        /// The vehicle.
        i: usize,
        /// The value given.
        value: f64,
    },
    /// `a_ij ≠ a_ji`: a directed graph, which breaks Assumption 1.
    #[error(
        "adjacency is not symmetric: adjacency[{i}][{j}] = {aij} but adjacency[{j}][{i}] = {aji}; \
         a directed graph breaks Assumption 1 (undirected communication)"
    )]
    Asymmetric {
        /// Row of the first asymmetric entry (`i < j`).
        i: usize,
        /// Its column.
        j: usize,
        /// `a_ij`.
        aij: f64,
        /// `a_ji`.
        aji: f64,
    },
    /// `informed` does not have one entry per vehicle.
    #[error("`informed` has {got} entries but the graph has {n} vehicles")]
    InformedLength {
        /// The number of entries of `informed`.
        got: usize,
        /// The number of vehicles.
        n: usize,
    },
    /// A pinning gain `b_i` is not in `[0, 1e6]` (NaN included).
    #[error("informed[{i}] = {} is not a weight b_i in [0, 1e6]", crate::report::number(*.value))]
    InvalidInformed {
        /// The vehicle.
        i: usize,
        /// The value given.
        value: f64,
    },
    /// Every `b_i` is 0: Assumption 2 fails and `H = L + B` is singular.
    #[error("no vehicle is informed (all b_i = 0): this breaks Assumption 2, H = L + B is singular")]
    NoInformed,
    /// The graph has more than one connected component (breaks Assumption 1); the payload
    /// lists them, each sorted.
    #[error("the graph is disconnected (breaks Assumption 1); its components are {}", format_components(.0))]
    Disconnected(Vec<Vec<usize>>),
}

fn format_components(components: &[Vec<usize>]) -> String {
    components
        .iter()
        .map(|c| format!("{{{}}}", c.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(", ")))
        .collect::<Vec<_>>()
        .join(" and ")
}

/// The JSON form: `{"adjacency": [[0,1],[1,0]], "informed": [1,0]}`; unknown fields are errors.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct GraphFile {
    adjacency: Vec<Vec<f64>>,
    informed: Vec<f64>,
    /// Free text (where the topology comes from); ignored by the computations.
    #[serde(default)]
    #[allow(dead_code)]
    note: Option<String>,
}

/// A validated topology satisfying Assumptions 1 and 2.
#[derive(Debug, Clone, PartialEq)]
pub struct Graph {
    adjacency: DMatrix<f64>,
    informed: DVector<f64>,
}

impl Graph {
    /// Validates `adjacency` (row-major rows) and `informed` (the b_i).
    pub fn new(adjacency: Vec<Vec<f64>>, informed: Vec<f64>) -> Result<Self, GraphError> {
        let n = adjacency.len();
        if n == 0 {
            return Err(GraphError::Empty);
        }
        for (row, r) in adjacency.iter().enumerate() {
            if r.len() != n {
                return Err(GraphError::NotSquare { row, len: r.len(), n });
            }
        }
        for (i, row) in adjacency.iter().enumerate() {
            for (j, &value) in row.iter().enumerate() {
                if !(0.0..=MAX_WEIGHT).contains(&value) {
                    return Err(GraphError::InvalidWeight { i, j, value });
                }
            }
        }
        for (i, row) in adjacency.iter().enumerate() {
            if row[i] != 0.0 {
                return Err(GraphError::SelfLoop { i, value: row[i] });
            }
        }
        for (i, row) in adjacency.iter().enumerate() {
            for (j, &aij) in row.iter().enumerate().skip(i + 1) {
                let aji = adjacency[j][i];
                if aij != aji {
                    return Err(GraphError::Asymmetric { i, j, aij, aji });
                }
            }
        }
        if informed.len() != n {
            return Err(GraphError::InformedLength { got: informed.len(), n });
        }
        for (i, &value) in informed.iter().enumerate() {
            if !(0.0..=MAX_WEIGHT).contains(&value) {
                return Err(GraphError::InvalidInformed { i, value });
            }
        }
        let components = connected_components(&adjacency);
        if components.len() > 1 {
            return Err(GraphError::Disconnected(components));
        }
        if informed.iter().all(|&b| b == 0.0) {
            return Err(GraphError::NoInformed);
        }
        Ok(Self { adjacency: DMatrix::from_fn(n, n, |i, j| adjacency[i][j]), informed: DVector::from_vec(informed) })
    }

    /// Parses and validates the JSON form.
    pub fn from_json_str(text: &str) -> Result<Self, GraphError> {
        let file: GraphFile = crate::model::json::from_str(text)?;
        Self::new(file.adjacency, file.informed)
    }

    /// Reads, parses and validates a graph file.
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self, GraphError> {
        let path = path.as_ref();
        let text = crate::model::json::read_bounded(path, crate::model::json::MAX_INPUT_BYTES)
            .map_err(|source| GraphError::Io { path: path.display().to_string(), source })?;
        Self::from_json_str(&text)
    }

    /// The path graph 0 – 1 – … – (n−1) with unit weights; `informed` lists the b_i = 1 vehicles.
    pub fn path(n: usize, informed: &[usize]) -> Result<Self, GraphError> {
        let adjacency = (0..n).map(|i| (0..n).map(|j| if i.abs_diff(j) == 1 { 1.0 } else { 0.0 }).collect()).collect();
        Self::new(adjacency, indicator(n, informed))
    }

    /// The complete graph on n vehicles with unit weights.
    pub fn complete(n: usize, informed: &[usize]) -> Result<Self, GraphError> {
        let adjacency = (0..n).map(|i| (0..n).map(|j| if i != j { 1.0 } else { 0.0 }).collect()).collect();
        Self::new(adjacency, indicator(n, informed))
    }

    /// Number of vehicles n.
    pub fn n(&self) -> usize {
        self.adjacency.nrows()
    }

    /// Adjacency matrix A.
    pub fn adjacency(&self) -> &DMatrix<f64> {
        &self.adjacency
    }

    /// The pinning weights b_i (diagonal of B).
    pub fn informed(&self) -> &DVector<f64> {
        &self.informed
    }

    /// Laplacian L = D − A.
    pub fn laplacian(&self) -> DMatrix<f64> {
        let degrees = self.adjacency.column_sum();
        DMatrix::from_diagonal(&degrees) - &self.adjacency
    }

    /// B = diag(b_i).
    pub fn pinning(&self) -> DMatrix<f64> {
        DMatrix::from_diagonal(&self.informed)
    }

    /// The largest |entry| of L and B: the closed loop's entries are the gains times these, so
    /// the gains a graph admits are bounded by the largest accepted entry over this.
    pub fn gain_scale(&self) -> f64 {
        let degrees = self.adjacency.column_sum();
        let largest = |v: &DVector<f64>| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let off = self.adjacency.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        largest(&degrees).max(off).max(largest(&self.informed))
    }

    /// The largest gain (Kp or Kv) whose closed loop stays within the entries the exact analysis
    /// and the certificates accept (1e6), and within the gains files' own limit 1e6.
    pub fn max_gain(&self) -> f64 {
        (1e6 / self.gain_scale()).min(1e6)
    }

    /// H = L + B, positive definite under Assumptions 1–2.
    pub fn h(&self) -> DMatrix<f64> {
        self.laplacian() + self.pinning()
    }

    /// (λ_min(H), λ_max(H)), the two eigenvalues Theorem 1's exact reduction needs.
    pub fn h_eigen_range(&self) -> (f64, f64) {
        let eig = SymmetricEigen::new(self.h()).eigenvalues;
        (eig.min(), eig.max())
    }
}

/// The JSON form `{"adjacency": rows, "informed": b}` (for reports and generated files).
impl serde::Serialize for Graph {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        #[derive(serde::Serialize)]
        struct Form<'a> {
            adjacency: Vec<Vec<f64>>,
            informed: &'a [f64],
        }
        Form { adjacency: crate::report::matrix_rows(&self.adjacency), informed: self.informed.as_slice() }.serialize(s)
    }
}

fn indicator(n: usize, informed: &[usize]) -> Vec<f64> {
    (0..n).map(|i| if informed.contains(&i) { 1.0 } else { 0.0 }).collect()
}

/// Components of the undirected graph with an edge wherever a_ij > 0, each sorted.
fn connected_components(adjacency: &[Vec<f64>]) -> Vec<Vec<usize>> {
    let n = adjacency.len();
    let mut seen = vec![false; n];
    let mut components = Vec::new();
    for start in 0..n {
        if seen[start] {
            continue;
        }
        let mut stack = vec![start];
        let mut component = Vec::new();
        seen[start] = true;
        while let Some(v) = stack.pop() {
            component.push(v);
            for w in 0..n {
                if !seen[w] && adjacency[v][w] > 0.0 {
                    seen[w] = true;
                    stack.push(w);
                }
            }
        }
        component.sort_unstable();
        components.push(component);
    }
    components
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> String {
        Graph::from_json_str(text).unwrap_err().to_string()
    }

    #[test]
    fn laplacian_rows_sum_to_zero_and_h_is_positive_definite() {
        let g = Graph::path(5, &[2]).unwrap();
        let l = g.laplacian();
        for i in 0..5 {
            assert!(l.row(i).sum().abs() < 1e-15);
        }
        let (lo, hi) = g.h_eigen_range();
        assert!(lo > 0.0 && hi >= lo);
        assert_eq!(g.h()[(2, 2)], l[(2, 2)] + 1.0);
    }

    #[test]
    fn every_malformed_graph_is_rejected_with_the_problem_named() {
        assert!(err(r#"{"adjacency": [], "informed": []}"#).contains("empty"));
        assert!(err(r#"{"adjacency": [[0,1],[1]], "informed": [1,0]}"#).contains("row 1 has 1 entries"));
        assert!(err(r#"{"adjacency": [[0,1],[0,0]], "informed": [1,0]}"#).contains("adjacency[0][1] = 1 but adjacency[1][0] = 0"));
        assert!(err(r#"{"adjacency": [[0,-1],[-1,0]], "informed": [1,0]}"#).contains("not a weight in [0, 1e6]"));
        assert!(err(r#"{"adjacency": [[1,1],[1,0]], "informed": [1,0]}"#).contains("self-loops"));
        assert!(err(r#"{"adjacency": [[0,1,0],[1,0,0],[0,0,0]], "informed": [1,0,1]}"#).contains("{0, 1} and {2}"));
        assert!(err(r#"{"adjacency": [[0,1],[1,0]], "informed": [0,0]}"#).contains("Assumption 2"));
        assert!(err(r#"{"adjacency": [[0,1],[1,0]], "informed": [1]}"#).contains("2 vehicles"));
        assert!(err(r#"{"adjacency": [[0,1],[1,0]], "informed": [1,0], "informd": 1}"#).contains("unknown field"));
        assert!(err(r#"{"adjacency": [[0,1],[1,0]]}"#).contains("missing field"));
        let nan = Graph::new(vec![vec![0.0, f64::NAN], vec![f64::NAN, 0.0]], vec![1.0, 0.0]).unwrap_err();
        assert!(matches!(nan, GraphError::InvalidWeight { .. }));
        let inf = Graph::new(vec![vec![0.0, 1.0], vec![1.0, 0.0]], vec![f64::INFINITY, 0.0]).unwrap_err();
        assert!(matches!(inf, GraphError::InvalidInformed { i: 0, .. }));
    }

    #[test]
    fn json_round_trip() {
        let g = Graph::complete(3, &[0, 2]).unwrap();
        let back = Graph::from_json_str(&serde_json::to_string(&g).unwrap()).unwrap();
        assert_eq!(g, back);
    }
}
