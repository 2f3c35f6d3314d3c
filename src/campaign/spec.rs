//! The campaign description, `campaign.json` (docs/campaigns.md): one job, its fixed options,
//! the axes swept, and how the axes combine. Parsed with errors that name the field, expanded to
//! its points and bounded ([`MAX_CAMPAIGN_JOBS`]) before anything runs.
//!
//! ```json
//! {
//!   "job": "margin",
//!   "fixed": { "kp": 1.5, "kv": 3.0 },
//!   "axes": { "graph": { "topologies": { "vehicles": 4, "informed": 1 } } },
//!   "combine": "product"
//! }
//! ```

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::campaign::topologies::connected_topologies;
use crate::model::json::JsonError;
use crate::model::{Graph, GraphError};

/// The most jobs one campaign may have (10⁶), checked before any graph file is read or any job
/// runs: at the exact margin's ~1 ms per 4-vehicle job that is a quarter of an hour on two
/// cores, and its Parquet rows stay well below 1 GB.
pub const MAX_CAMPAIGN_JOBS: usize = 1_000_000;

/// The job a campaign runs at every point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CampaignJob {
    /// The exact delay margin of the nominal loop (`uuvlmi margin --methods exact`).
    Margin,
}

/// How the axes make points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Combine {
    /// Every combination of the axes' values (the first axis, `graph`, varies slowest).
    #[default]
    Product,
    /// The i-th value of every axis together (the axes must have the same length).
    Zip,
}

crate::report::named_kinds! {
    CampaignJob { Margin => "margin" }
    Combine { Product => "product", Zip => "zip" }
}

/// A numeric axis: a list of values, or `steps` evenly spaced values from `from` to `to`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged, expecting = "a list of numbers or {\"from\": a, \"to\": b, \"steps\": n}")]
pub enum NumberAxis {
    /// The values, in order.
    List(Vec<f64>),
    /// `steps` values from `from` to `to`, both included (`steps = 1`: `from` only).
    Range(NumberRange),
}

/// `{"from": a, "to": b, "steps": n}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NumberRange {
    /// The first value.
    pub from: f64,
    /// The last value.
    pub to: f64,
    /// How many values (at least 1).
    pub steps: usize,
}

/// The graph axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum GraphAxis {
    /// Every connected topology of `vehicles` vehicles up to isomorphism, with every set of
    /// `informed` informed vehicles up to the graph's automorphisms (unit weights).
    Topologies(TopologyAxis),
    /// Every `*.json` graph file of a folder, in file-name order.
    Folder(PathBuf),
    /// The graph files listed, in order.
    Files(Vec<PathBuf>),
}

/// `{"vehicles": n, "informed": k}` of [`GraphAxis::Topologies`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TopologyAxis {
    /// The number of vehicles, 1 to [`crate::campaign::MAX_ENUMERATED_VEHICLES`].
    pub vehicles: usize,
    /// The number of informed vehicles, 1 to `vehicles`.
    pub informed: usize,
}

/// The job's options that do not vary.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FixedOptions {
    /// One graph file, when the graph is not an axis.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub graph: Option<PathBuf>,
    /// Kp, when it is not an axis.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kp: Option<f64>,
    /// Kv, when it is not an axis.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kv: Option<f64>,
    /// The `margin` job's methods: `["exact"]` (the default) or `["exact", "zero-exclusion"]`
    /// (also the certificate and its ratio to the exact margin).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub methods: Option<Vec<String>>,
}

/// The `methods` lists a `margin` campaign accepts, in this order.
pub(crate) const MARGIN_METHOD_LISTS: [&[&str]; 2] = [&["exact"], &["exact", "zero-exclusion"]];

/// The axes swept; each input is either here or in [`FixedOptions`].
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Axes {
    /// The graphs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub graph: Option<GraphAxis>,
    /// Kp values.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kp: Option<NumberAxis>,
    /// Kv values.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kv: Option<NumberAxis>,
}

/// A campaign description as written (`campaign.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignSpec {
    /// The job run at every point.
    pub job: CampaignJob,
    /// The job's options that do not vary.
    #[serde(default)]
    pub fixed: FixedOptions,
    /// The axes.
    #[serde(default)]
    pub axes: Axes,
    /// `product` (default) or `zip`.
    #[serde(default)]
    pub combine: Combine,
    /// Where relative graph paths start: the spec file's folder (not part of the description).
    #[serde(skip)]
    pub base: PathBuf,
}

/// Why a campaign description is refused.
#[derive(Debug, thiserror::Error)]
pub enum CampaignError {
    /// The spec file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: String,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The spec is not valid JSON for a campaign (an unknown key, a wrong type), naming the field.
    #[error("campaign spec: {0}")]
    Json(#[from] JsonError),
    /// A field of the spec is invalid.
    #[error("campaign spec: {field}: {message}")]
    Invalid {
        /// The field, e.g. `axes.kp`.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A point of the campaign is invalid: nothing ran.
    #[error("campaign point {index} ({inputs}): {field}: {message}")]
    Point {
        /// The point's index in the campaign's order.
        index: usize,
        /// Its inputs, in words.
        inputs: String,
        /// The field at fault (`kp`, `graph`, …).
        field: String,
        /// What is wrong.
        message: String,
    },
    /// More jobs than [`MAX_CAMPAIGN_JOBS`].
    #[error("campaign spec: {jobs} jobs: at most {limit} per campaign (split it along an axis)")]
    TooManyJobs {
        /// The number of jobs the spec describes (saturated at `usize::MAX`).
        jobs: usize,
        /// [`MAX_CAMPAIGN_JOBS`].
        limit: usize,
    },
    /// The results folder could not be read or written.
    #[error(transparent)]
    Results(#[from] crate::campaign::results::ResultsError),
    /// A graph of the axis is invalid.
    #[error("campaign spec: {field}: {source}")]
    Graph {
        /// The field, e.g. `axes.graph.files[2]`.
        field: String,
        /// Why the graph is refused.
        source: GraphError,
    },
}

fn invalid(field: &str, message: impl Into<String>) -> CampaignError {
    CampaignError::Invalid { field: field.to_string(), message: message.into() }
}

/// One graph of a campaign: where it comes from, and the graph.
#[derive(Debug, Clone)]
pub struct CampaignGraph {
    /// A label: the file's path as written, or `topology N` (its index in the enumeration).
    pub label: String,
    /// The graph.
    pub graph: Graph,
}

/// One point of a campaign: its graph (an index into [`CampaignPlan::graphs`]) and gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CampaignPoint {
    /// The point's index in the campaign's order.
    pub index: usize,
    /// Index into [`CampaignPlan::graphs`].
    pub graph: usize,
    /// Position gain Kp.
    pub kp: f64,
    /// Velocity gain Kv.
    pub kv: f64,
}

/// A campaign expanded: its graphs and its points, in order.
#[derive(Debug, Clone)]
pub struct CampaignPlan {
    /// The distinct graphs the points refer to.
    pub graphs: Vec<CampaignGraph>,
    /// Every point, `index` = position.
    pub points: Vec<CampaignPoint>,
}

/// A value given either fixed or as an axis.
enum Input<'a, T> {
    Fixed(T),
    Axis(&'a NumberAxis),
}

fn input<'a>(name: &str, fixed: Option<f64>, axis: Option<&'a NumberAxis>) -> Result<Input<'a, f64>, CampaignError> {
    match (fixed, axis) {
        (Some(_), Some(_)) => Err(invalid(&format!("fixed.{name}"), format!("also an axis (axes.{name}): give one of the two"))),
        (Some(v), None) => Ok(Input::Fixed(v)),
        (None, Some(a)) => Ok(Input::Axis(a)),
        (None, None) => Err(invalid(name, format!("missing: give fixed.{name} or axes.{name}"))),
    }
}

impl NumberAxis {
    /// The number of values, checked (non-empty, finite, `steps ≥ 1`) without allocating them.
    fn len(&self, field: &str) -> Result<usize, CampaignError> {
        match self {
            NumberAxis::List(v) if v.is_empty() => Err(invalid(field, "an empty list")),
            NumberAxis::List(v) => Ok(v.len()),
            NumberAxis::Range(r) if r.steps == 0 => Err(invalid(&format!("{field}.steps"), "must be at least 1")),
            NumberAxis::Range(r) if !r.from.is_finite() => Err(invalid(&format!("{field}.from"), "must be finite")),
            NumberAxis::Range(r) if !r.to.is_finite() => Err(invalid(&format!("{field}.to"), "must be finite")),
            NumberAxis::Range(r) => Ok(r.steps),
        }
    }

    /// The `i`-th value.
    fn value(&self, i: usize) -> f64 {
        match self {
            NumberAxis::List(v) => v[i],
            NumberAxis::Range(r) if r.steps == 1 => r.from,
            // The last value is `to` exactly, not a rounded sum.
            NumberAxis::Range(r) if i + 1 == r.steps => r.to,
            NumberAxis::Range(r) => r.from + (r.to - r.from) * (i as f64) / ((r.steps - 1) as f64),
        }
    }
}

impl CampaignSpec {
    /// Parses a spec (`base`: where relative graph paths start).
    pub fn from_json_str(text: &str, base: &Path) -> Result<Self, CampaignError> {
        let mut spec: CampaignSpec = crate::model::json::from_str(text)?;
        spec.base = base.to_path_buf();
        Ok(spec)
    }

    /// Reads and parses a spec file; relative graph paths start at its folder.
    pub fn from_path(path: &Path) -> Result<Self, CampaignError> {
        let text = crate::model::json::read_bounded(path, crate::model::json::MAX_INPUT_BYTES)
            .map_err(|source| CampaignError::Io { path: path.display().to_string(), source })?;
        Self::from_json_str(&text, path.parent().unwrap_or(Path::new("")))
    }

    /// The graph files of a folder axis, sorted by name.
    fn folder_files(&self, folder: &Path) -> Result<Vec<PathBuf>, CampaignError> {
        let dir = self.base.join(folder);
        let io = |source| CampaignError::Io { path: dir.display().to_string(), source };
        let mut files = Vec::new();
        for entry in std::fs::read_dir(&dir).map_err(io)? {
            let path = entry.map_err(io)?.path();
            if path.is_file() && path.extension().is_some_and(|e| e == "json") {
                files.push(path);
            }
        }
        files.sort();
        if files.is_empty() {
            return Err(invalid("axes.graph.folder", format!("{}: no *.json graph file", dir.display())));
        }
        Ok(files)
    }

    /// The graphs: of the axis, or the one fixed file.
    fn graphs(&self) -> Result<Vec<CampaignGraph>, CampaignError> {
        let read = |field: String, path: &Path, label: String| {
            let graph = Graph::from_path(self.base.join(path)).map_err(|source| CampaignError::Graph { field, source })?;
            Ok(CampaignGraph { label, graph })
        };
        match (&self.fixed.graph, &self.axes.graph) {
            (Some(_), Some(_)) => Err(invalid("fixed.graph", "also an axis (axes.graph): give one of the two")),
            (None, None) => Err(invalid("graph", "missing: give fixed.graph or axes.graph")),
            (Some(path), None) => Ok(vec![read("fixed.graph".into(), path, path.display().to_string())?]),
            (None, Some(GraphAxis::Topologies(t))) => {
                let graphs = connected_topologies(t.vehicles, t.informed).map_err(|e| invalid("axes.graph.topologies", e.to_string()))?;
                Ok(graphs.into_iter().enumerate().map(|(i, graph)| CampaignGraph { label: format!("topology {i}"), graph }).collect())
            }
            (None, Some(GraphAxis::Files(files))) if files.is_empty() => Err(invalid("axes.graph.files", "an empty list")),
            (None, Some(GraphAxis::Files(files))) => {
                files.iter().enumerate().map(|(i, p)| read(format!("axes.graph.files[{i}]"), p, p.display().to_string())).collect()
            }
            (None, Some(GraphAxis::Folder(folder))) => self
                .folder_files(folder)?
                .iter()
                .map(|p| {
                    let label = p.strip_prefix(&self.base).unwrap_or(p).display().to_string();
                    read(format!("axes.graph.folder ({label})"), p, label.clone())
                })
                .collect(),
        }
    }

    /// The number of graphs of the axis, without reading a graph file.
    fn graph_count(&self) -> Result<usize, CampaignError> {
        match (&self.fixed.graph, &self.axes.graph) {
            (None, Some(GraphAxis::Topologies(t))) => {
                connected_topologies(t.vehicles, t.informed).map(|g| g.len()).map_err(|e| invalid("axes.graph.topologies", e.to_string()))
            }
            (None, Some(GraphAxis::Files(files))) => Ok(files.len()),
            (None, Some(GraphAxis::Folder(folder))) => Ok(self.folder_files(folder)?.len()),
            _ => Ok(1),
        }
    }

    /// Checks the job's fixed options.
    fn check_job(&self) -> Result<(), CampaignError> {
        match self.job {
            CampaignJob::Margin => match &self.fixed.methods {
                Some(m) if !MARGIN_METHOD_LISTS.iter().any(|ok| m.iter().map(|s| s.trim()).eq(ok.iter().copied())) => Err(invalid(
                    "fixed.methods",
                    format!(
                        "{m:?}: a margin campaign runs [\"exact\"] or [\"exact\", \"zero-exclusion\"] so far (the exact margin, and the \
                         zero-exclusion certificate with its ratio to it)"
                    ),
                )),
                _ => Ok(()),
            },
        }
    }

    /// The number of jobs the spec describes, checked against [`MAX_CAMPAIGN_JOBS`] (no graph
    /// file is read).
    pub fn job_count(&self) -> Result<usize, CampaignError> {
        self.check_job()?;
        let kp = input("kp", self.fixed.kp, self.axes.kp.as_ref())?;
        let kv = input("kv", self.fixed.kv, self.axes.kv.as_ref())?;
        let mut lengths: Vec<(&str, usize)> = Vec::new();
        if self.axes.graph.is_some() {
            lengths.push(("graph", self.graph_count()?));
        } else {
            self.graph_count()?;
        }
        for (name, value) in [("kp", &kp), ("kv", &kv)] {
            if let Input::Axis(a) = value {
                lengths.push((name, a.len(&format!("axes.{name}"))?));
            }
        }
        let jobs = match self.combine {
            Combine::Product => lengths.iter().fold(1usize, |acc, (_, l)| acc.saturating_mul(*l)),
            Combine::Zip => {
                let first = lengths.first().map_or(1, |(_, l)| *l);
                if let Some((name, l)) = lengths.iter().find(|(_, l)| *l != first) {
                    let all: Vec<String> = lengths.iter().map(|(n, l)| format!("{n}: {l}")).collect();
                    return Err(invalid(
                        &format!("axes.{name}"),
                        format!("{l} values: zip needs every axis of the same length ({})", all.join(", ")),
                    ));
                }
                first
            }
        };
        if jobs > MAX_CAMPAIGN_JOBS {
            return Err(CampaignError::TooManyJobs { jobs, limit: MAX_CAMPAIGN_JOBS });
        }
        Ok(jobs)
    }

    /// The campaign's graphs and points, after [`CampaignSpec::job_count`]'s checks; the points'
    /// values are not validated here (the job's request does that).
    pub fn plan(&self) -> Result<CampaignPlan, CampaignError> {
        let jobs = self.job_count()?;
        let graphs = self.graphs()?;
        let kp = input("kp", self.fixed.kp, self.axes.kp.as_ref())?;
        let kv = input("kv", self.fixed.kv, self.axes.kv.as_ref())?;
        // Axis lengths in order (graph, kp, kv); fixed inputs have none.
        let graph_len = self.axes.graph.as_ref().map(|_| graphs.len());
        let len = |i: &Input<f64>, name: &str| match i {
            Input::Axis(a) => a.len(&format!("axes.{name}")).map(Some),
            Input::Fixed(_) => Ok(None),
        };
        let lengths = [graph_len, len(&kp, "kp")?, len(&kv, "kv")?];
        let value = |i: &Input<f64>, k: usize| match i {
            Input::Axis(a) => a.value(k),
            Input::Fixed(v) => *v,
        };
        let points = (0..jobs)
            .map(|index| {
                let mut idx = [0usize; 3];
                match self.combine {
                    Combine::Zip => idx = [index; 3],
                    Combine::Product => {
                        // Mixed radix, the last axis fastest.
                        let mut rest = index;
                        for (slot, l) in idx.iter_mut().zip(lengths).rev() {
                            if let Some(l) = l {
                                *slot = rest % l;
                                rest /= l;
                            }
                        }
                    }
                }
                let graph = if graph_len.is_some() { idx[0] } else { 0 };
                CampaignPoint { index, graph, kp: value(&kp, idx[1]), kv: value(&kv, idx[2]) }
            })
            .collect();
        Ok(CampaignPlan { graphs, points })
    }
}

impl CampaignError {
    /// Whether the caller's input is at fault (every variant but an I/O error).
    pub fn is_input_error(&self) -> bool {
        !matches!(self, CampaignError::Io { .. } | CampaignError::Results(_))
    }
}

/// The FNV-1a hash (128 bits) of `bytes` as 32 hex digits: a job's key, stable across runs,
/// machines and versions (the algorithm is fixed here, not a library's default hasher).
pub(crate) fn fnv1a_128(bytes: &[u8]) -> String {
    const OFFSET: u128 = 0x6c62272e07bb014262b821756295c58d;
    const PRIME: u128 = 0x0000000001000000000000000000013B;
    let mut h = OFFSET;
    for &b in bytes {
        h ^= u128::from(b);
        h = h.wrapping_mul(PRIME);
    }
    format!("{h:032x}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_128_matches_the_reference_vectors() {
        // The FNV reference values of the empty string and "a".
        assert_eq!(fnv1a_128(b""), "6c62272e07bb014262b821756295c58d");
        assert_eq!(fnv1a_128(b"a"), "d228cb696f1a8caf78912b704e4a8964");
    }
}
