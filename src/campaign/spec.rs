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

use crate::campaign::random_geometric::{random_geometric_graphs, RandomGeometricAxis};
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
    /// The exact decay rate and L2 gain of the nominal loop at τ, with their certificates
    /// (`uuvlmi performance`).
    Performance,
    /// Gains designed for the graph and τ (`uuvlmi design`), with the designed gains' exact
    /// delay margin and, for the `l2` and `decay` objectives, their performance at τ.
    Design,
    /// Given gains certified at τ by one criterion (`uuvlmi check --criterion C`).
    Check,
    /// A generic delay system's exact analysis and Bessel–Legendre verdicts at τ
    /// (`uuvlmi delay-system --system F --order N --tau T`).
    #[serde(rename = "delay-system")]
    DelaySystem,
    /// A closed-loop simulation of a scenario, its plant drawn as a Monte-Carlo run draws it
    /// (`uuvlmi simulate --scenario S --monte-carlo`), with Kp, Kv, τ overridden.
    Simulate,
}

/// What a job's points are about: a graph (`fixed.graph` or `axes.graph`), or one file of
/// another kind fixed for the whole campaign.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum JobSubject {
    /// A graph per point.
    Graph,
    /// The delay system of `fixed.system`.
    System,
    /// The scenario of `fixed.scenario` (and its graph).
    Scenario,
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
    CampaignJob { Margin => "margin", Performance => "performance", Design => "design", Check => "check", DelaySystem => "delay-system", Simulate => "simulate" }
    Combine { Product => "product", Zip => "zip" }
}

/// A numeric input of a job: its name (the request's field, the key in `fixed` and `axes`), and
/// whether the job needs it (else the job's request has a default).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct NumberInput {
    pub(crate) name: &'static str,
    pub(crate) required: bool,
    /// An integer field (`order`, `grid`, `starts`): every value must be a whole number ≥ 0.
    pub(crate) integer: bool,
}

const fn required(name: &'static str) -> NumberInput {
    NumberInput { name, required: true, integer: false }
}
const fn optional(name: &'static str) -> NumberInput {
    NumberInput { name, required: false, integer: false }
}
const fn whole(name: &'static str) -> NumberInput {
    NumberInput { name, required: false, integer: true }
}

const MARGIN_INPUTS: [NumberInput; 2] = [required("kp"), required("kv")];
const PERFORMANCE_INPUTS: [NumberInput; 5] = [required("kp"), required("kv"), required("tau"), optional("effort_weight"), whole("order")];
const CHECK_INPUTS: [NumberInput; 3] = [required("kp"), required("kv"), optional("tau")];
const DELAY_SYSTEM_INPUTS: [NumberInput; 2] = [required("tau"), whole("order")];
const SIMULATE_INPUTS: [NumberInput; 5] = [optional("kp"), optional("kv"), optional("tau"), whole("seed"), whole("draw")];
const DESIGN_INPUTS: [NumberInput; 8] = [
    required("tau"),
    optional("effort_weight"),
    optional("delay_factor"),
    whole("grid"),
    whole("starts"),
    optional("phi_sq_max"),
    optional("rho1_safety"),
    optional("rho2"),
];

impl CampaignJob {
    /// The job's numeric inputs, in the order a product of axes runs them (after the graph,
    /// the last fastest); each may be fixed or an axis.
    pub(crate) fn inputs(self) -> &'static [NumberInput] {
        match self {
            CampaignJob::Margin => &MARGIN_INPUTS,
            CampaignJob::Performance => &PERFORMANCE_INPUTS,
            CampaignJob::Design => &DESIGN_INPUTS,
            CampaignJob::Check => &CHECK_INPUTS,
            CampaignJob::DelaySystem => &DELAY_SYSTEM_INPUTS,
            CampaignJob::Simulate => &SIMULATE_INPUTS,
        }
    }

    /// The job's other options (fixed only).
    pub(crate) fn options(self) -> &'static [&'static str] {
        match self {
            CampaignJob::Margin => &["methods"],
            CampaignJob::Performance => &[],
            CampaignJob::Design => &["criterion", "kp_range", "kv_range", "search", "objective", "methods"],
            CampaignJob::Check => &["criterion"],
            CampaignJob::DelaySystem => &["system"],
            CampaignJob::Simulate => &["scenario"],
        }
    }

    /// What the job's points are about.
    pub(crate) fn subject(self) -> JobSubject {
        match self {
            CampaignJob::DelaySystem => JobSubject::System,
            CampaignJob::Simulate => JobSubject::Scenario,
            _ => JobSubject::Graph,
        }
    }

    /// Every field the job takes, in words (for an error).
    fn fields_in_words(self) -> String {
        let mut names: Vec<&str> = self.inputs().iter().map(|i| i.name).collect();
        names.extend(self.options());
        names.join(", ")
    }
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
    /// Random geometric graphs: vehicles uniform in a square, linked within acoustic range,
    /// the connected draws of a seeded sequence ([`crate::campaign::random_geometric_graphs`]).
    RandomGeometric(RandomGeometricAxis),
    /// Every `*.json` graph file of a folder, in file-name order.
    Folder(PathBuf),
    /// The graph files listed, in order.
    Files(Vec<PathBuf>),
}

/// How many vehicles are informed: one count, or several (each count's sets in turn).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(untagged, expecting = "a number of informed vehicles or a list of them")]
pub enum InformedCounts {
    /// One count.
    One(usize),
    /// Several counts, in order.
    Many(Vec<usize>),
}

impl InformedCounts {
    /// The counts, in order.
    pub fn counts(&self) -> Vec<usize> {
        match self {
            InformedCounts::One(k) => vec![*k],
            InformedCounts::Many(ks) => ks.clone(),
        }
    }
}

/// `{"vehicles": n, "informed": k}` (or `"informed": [k1, k2, …]`) of [`GraphAxis::Topologies`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TopologyAxis {
    /// The number of vehicles, 1 to [`crate::campaign::MAX_ENUMERATED_VEHICLES`].
    pub vehicles: usize,
    /// The number of informed vehicles, 1 to `vehicles`; a list runs every set of each size in
    /// turn (all the sets of the first size, then the next).
    pub informed: InformedCounts,
}

/// The job's inputs and options that do not vary. A numeric input (`kp`, `tau`, `grid`, …) is
/// here or in [`Axes`]; which ones a job takes is its request's: `margin` takes `kp`, `kv`
/// and `methods`; `performance` takes `kp`, `kv`, `tau`, `effort_weight`, `order`; `design`
/// takes `tau` and the fields of [`crate::app::design::DesignOptions`] but `validate` and
/// `export_sdpa`; `check` takes `kp`, `kv`, `tau` and `criterion`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FixedOptions {
    /// One graph file, when the graph is not an axis.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub graph: Option<PathBuf>,
    /// Kp (margin, performance).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kp: Option<f64>,
    /// Kv (margin, performance).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kv: Option<f64>,
    /// The delay τ \[s\] (performance, design).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tau: Option<f64>,
    /// β of the output `[E_p; β u]` (performance: default 0; design: default 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub effort_weight: Option<f64>,
    /// The certificates' Bessel–Legendre order (performance, 0..=3, default 2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub order: Option<f64>,
    /// The design's delay factor k (stable and certified on \[0, k τ\]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delay_factor: Option<f64>,
    /// The design's grid points per axis.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grid: Option<f64>,
    /// The design's Nelder–Mead starts.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub starts: Option<f64>,
    /// The design's sup‖φ‖² of the target basis.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phi_sq_max: Option<f64>,
    /// The design's ρ1 safety factor.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rho1_safety: Option<f64>,
    /// The design's ρ2.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rho2: Option<f64>,
    /// The methods: `margin`: `["exact"]` (the default) or `["exact", "zero-exclusion"]`; `design`:
    /// the bounds reported for the designed gains (they must list `exact`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub methods: Option<Vec<String>>,
    /// The criterion: the design's (`bessel-legendre:2`, …), or the one a `check` campaign
    /// certifies with (required there: `theorem1`, `theorem2`, `bessel-legendre[:N]`,
    /// `zero-exclusion`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub criterion: Option<String>,
    /// The design's Kp search range `[lo, hi]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kp_range: Option<(f64, f64)>,
    /// The design's Kv search range `[lo, hi]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kv_range: Option<(f64, f64)>,
    /// The design's search mode (`full`, `screened`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub search: Option<String>,
    /// The design's objective (`l2`, `decay`, `delay`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub objective: Option<String>,
    /// The `delay-system` job's system file (`{"a": …, "ad": …}`, as `--system`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub system: Option<PathBuf>,
    /// The `simulate` job's scenario file (as `simulate --scenario`); its graph is the job's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scenario: Option<PathBuf>,
    /// The `simulate` job's Monte-Carlo seed K (as `--seed`, default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<f64>,
    /// The `simulate` job's draw i: run i of the Monte-Carlo stream of seed K (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub draw: Option<f64>,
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
    /// τ values.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tau: Option<NumberAxis>,
    /// β values.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub effort_weight: Option<NumberAxis>,
    /// Bessel–Legendre orders.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub order: Option<NumberAxis>,
    /// Delay factors.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delay_factor: Option<NumberAxis>,
    /// Grid sizes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grid: Option<NumberAxis>,
    /// Nelder–Mead starts.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub starts: Option<NumberAxis>,
    /// sup‖φ‖² values.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phi_sq_max: Option<NumberAxis>,
    /// ρ1 safety factors.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rho1_safety: Option<NumberAxis>,
    /// ρ2 values.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rho2: Option<NumberAxis>,
    /// Monte-Carlo seeds K (`simulate`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<NumberAxis>,
    /// Monte-Carlo draws i (`simulate`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub draw: Option<NumberAxis>,
}

/// Every other option of any job, in the order of [`FixedOptions`].
const OPTION_NAMES: [&str; 8] = ["methods", "criterion", "kp_range", "kv_range", "search", "objective", "system", "scenario"];

/// Every numeric input name of any job, in the order of [`FixedOptions`] and [`Axes`].
const NUMBER_NAMES: [&str; 13] =
    ["kp", "kv", "tau", "effort_weight", "order", "delay_factor", "grid", "starts", "phi_sq_max", "rho1_safety", "rho2", "seed", "draw"];

impl FixedOptions {
    /// The fixed value of the numeric input `name`.
    fn number(&self, name: &str) -> Option<f64> {
        match name {
            "kp" => self.kp,
            "kv" => self.kv,
            "tau" => self.tau,
            "effort_weight" => self.effort_weight,
            "order" => self.order,
            "delay_factor" => self.delay_factor,
            "grid" => self.grid,
            "starts" => self.starts,
            "phi_sq_max" => self.phi_sq_max,
            "rho1_safety" => self.rho1_safety,
            "rho2" => self.rho2,
            "seed" => self.seed,
            "draw" => self.draw,
            _ => None,
        }
    }

    /// Whether the non-numeric option `name` is given.
    fn has_option(&self, name: &str) -> bool {
        match name {
            "methods" => self.methods.is_some(),
            "criterion" => self.criterion.is_some(),
            "kp_range" => self.kp_range.is_some(),
            "kv_range" => self.kv_range.is_some(),
            "search" => self.search.is_some(),
            "objective" => self.objective.is_some(),
            "system" => self.system.is_some(),
            "scenario" => self.scenario.is_some(),
            _ => false,
        }
    }
}

impl Axes {
    /// The axis of the numeric input `name`.
    fn number(&self, name: &str) -> Option<&NumberAxis> {
        match name {
            "kp" => self.kp.as_ref(),
            "kv" => self.kv.as_ref(),
            "tau" => self.tau.as_ref(),
            "effort_weight" => self.effort_weight.as_ref(),
            "order" => self.order.as_ref(),
            "delay_factor" => self.delay_factor.as_ref(),
            "grid" => self.grid.as_ref(),
            "starts" => self.starts.as_ref(),
            "phi_sq_max" => self.phi_sq_max.as_ref(),
            "rho1_safety" => self.rho1_safety.as_ref(),
            "rho2" => self.rho2.as_ref(),
            "seed" => self.seed.as_ref(),
            "draw" => self.draw.as_ref(),
            _ => None,
        }
    }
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
    /// Run only this many points, drawn uniformly without replacement from those the axes make
    /// (`combine`'s), in their order: `1 ≤ sample ≤` that count and [`MAX_CAMPAIGN_JOBS`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample: Option<usize>,
    /// The seed of `sample`'s draw (default 0): the same spec draws the same points.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample_seed: Option<u64>,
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

pub(crate) fn invalid(field: &str, message: impl Into<String>) -> CampaignError {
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

/// One point of a campaign: its graph (an index into [`CampaignPlan::graphs`]) and the numeric
/// inputs given (fixed or by an axis), in the job's order; an optional input not given takes
/// the job's default.
#[derive(Debug, Clone, PartialEq)]
pub struct CampaignPoint {
    /// The point's index in the campaign's order.
    pub index: usize,
    /// Index into [`CampaignPlan::graphs`].
    pub graph: usize,
    /// The numeric inputs given, `(name, value)`, in the job's order (`kp`, `kv`, `tau`, …).
    pub inputs: Vec<(&'static str, f64)>,
}

impl CampaignPoint {
    /// The value of the numeric input `name`, when given.
    pub fn value(&self, name: &str) -> Option<f64> {
        self.inputs.iter().find(|(n, _)| *n == name).map(|(_, v)| *v)
    }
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
enum Input<'a> {
    Fixed(f64),
    Axis(&'a NumberAxis),
}

/// The job's numeric inputs as given: each fixed or an axis, never both; a required one
/// missing, or a field the job does not take, is refused naming it.
fn inputs(spec: &CampaignSpec) -> Result<Vec<(&'static str, Input<'_>)>, CampaignError> {
    let job = spec.job;
    let takes = |name: &str| job.inputs().iter().any(|i| i.name == name);
    let not_taken = |place: &str, name: &str| {
        invalid(&format!("{place}.{name}"), format!("not an input of the {} job (it takes: {})", job.name(), job.fields_in_words()))
    };
    for name in NUMBER_NAMES.iter().filter(|n| !takes(n)) {
        if spec.fixed.number(name).is_some() {
            return Err(not_taken("fixed", name));
        }
        if spec.axes.number(name).is_some() {
            return Err(not_taken("axes", name));
        }
    }
    for name in OPTION_NAMES {
        if spec.fixed.has_option(name) && !job.options().contains(&name) {
            return Err(not_taken("fixed", name));
        }
    }
    let mut out = Vec::new();
    for i in job.inputs() {
        let name = i.name;
        match (spec.fixed.number(name), spec.axes.number(name)) {
            (Some(_), Some(_)) => {
                return Err(invalid(&format!("fixed.{name}"), format!("also an axis (axes.{name}): give one of the two")))
            }
            (Some(v), None) => out.push((name, Input::Fixed(v))),
            (None, Some(a)) => out.push((name, Input::Axis(a))),
            (None, None) if i.required => return Err(invalid(name, format!("missing: give fixed.{name} or axes.{name}"))),
            (None, None) => {}
        }
    }
    Ok(out)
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
        if self.job.subject() != JobSubject::Graph {
            return self.no_graph().map(|()| Vec::new());
        }
        match (&self.fixed.graph, &self.axes.graph) {
            (Some(_), Some(_)) => Err(invalid("fixed.graph", "also an axis (axes.graph): give one of the two")),
            (None, None) => Err(invalid("graph", "missing: give fixed.graph or axes.graph")),
            (Some(path), None) => Ok(vec![read("fixed.graph".into(), path, path.display().to_string())?]),
            (None, Some(GraphAxis::Topologies(t))) => {
                let graphs = topology_graphs(t)?;
                Ok(graphs.into_iter().enumerate().map(|(i, graph)| CampaignGraph { label: format!("topology {i}"), graph }).collect())
            }
            (None, Some(GraphAxis::RandomGeometric(r))) => Ok(random_geometric_graphs(r)?
                .into_iter()
                .map(|d| CampaignGraph { label: format!("random geometric seed {} draw {}", r.seed, d.draw), graph: d.graph })
                .collect()),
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

    /// A job whose points are not about a graph takes none: `fixed.graph` and `axes.graph` are
    /// refused naming them, and the job's own file is required.
    fn no_graph(&self) -> Result<(), CampaignError> {
        let why = format!("not an input of the {} job (it takes: {})", self.job.name(), self.job.fields_in_words());
        if self.fixed.graph.is_some() {
            return Err(invalid("fixed.graph", why));
        }
        if self.axes.graph.is_some() {
            return Err(invalid("axes.graph", why));
        }
        match self.job.subject() {
            JobSubject::System if self.fixed.system.is_none() => Err(invalid(
                "fixed.system",
                "missing: the delay system's file ({\"a\": [[...]], \"ad\": [[...]]}, as delay-system --system)",
            )),
            JobSubject::Scenario if self.fixed.scenario.is_none() => {
                Err(invalid("fixed.scenario", "missing: the scenario file (as simulate --scenario); its graph is the job's"))
            }
            _ => Ok(()),
        }
    }

    /// The number of graphs of the axis, without reading a graph file.
    fn graph_count(&self) -> Result<usize, CampaignError> {
        if self.job.subject() != JobSubject::Graph {
            return self.no_graph().map(|()| 1);
        }
        match (&self.fixed.graph, &self.axes.graph) {
            (None, Some(GraphAxis::Topologies(t))) => topology_graphs(t).map(|g| g.len()),
            (None, Some(GraphAxis::RandomGeometric(r))) => random_geometric_graphs(r).map(|g| g.len()),
            (None, Some(GraphAxis::Files(files))) => Ok(files.len()),
            (None, Some(GraphAxis::Folder(folder))) => Ok(self.folder_files(folder)?.len()),
            _ => Ok(1),
        }
    }

    /// Checks the job's fixed options that the spec alone can check.
    fn check_job(&self) -> Result<(), CampaignError> {
        match (self.job, &self.fixed.methods) {
            (CampaignJob::Margin, Some(m)) if !MARGIN_METHOD_LISTS.iter().any(|ok| m.iter().map(|s| s.trim()).eq(ok.iter().copied())) => {
                Err(invalid(
                    "fixed.methods",
                    format!(
                        "{m:?}: a margin campaign runs [\"exact\"] or [\"exact\", \"zero-exclusion\"] so far (the exact margin, and the \
                         zero-exclusion certificate with its ratio to it)"
                    ),
                ))
            }
            (CampaignJob::Design, Some(m)) if !m.iter().any(|s| s.trim() == "exact") => Err(invalid(
                "fixed.methods",
                format!("{m:?}: a design campaign's methods must list \"exact\" (the row's exact delay margin of the designed gains)"),
            )),
            (CampaignJob::Check, _) if self.fixed.criterion.is_none() => Err(invalid(
                "fixed.criterion",
                "missing: a check campaign certifies with one criterion (theorem1, theorem2, bessel-legendre[:N], zero-exclusion)",
            )),
            _ => Ok(()),
        }
    }

    /// The number of jobs the spec describes (its `sample`, or every point the axes make),
    /// checked against [`MAX_CAMPAIGN_JOBS`] (no graph file is read).
    pub fn job_count(&self) -> Result<usize, CampaignError> {
        self.counts().map(|(_, jobs)| jobs)
    }

    /// The points the axes make and the jobs run: `sample` of them, or all.
    fn counts(&self) -> Result<(usize, usize), CampaignError> {
        let points = self.point_count()?;
        match (self.sample, self.sample_seed) {
            (None, Some(_)) => Err(invalid("sample_seed", "needs `sample` (the number of points to draw)")),
            (None, None) if points > MAX_CAMPAIGN_JOBS => Err(CampaignError::TooManyJobs { jobs: points, limit: MAX_CAMPAIGN_JOBS }),
            (None, None) => Ok((points, points)),
            (Some(0), _) => Err(invalid("sample", "0: must be at least 1")),
            (Some(n), _) if points == usize::MAX => Err(invalid("sample", format!("{n}: the axes make more points than can be counted"))),
            (Some(n), _) if n > points => Err(invalid("sample", format!("{n}: the axes make only {points} points"))),
            (Some(n), _) if n > MAX_CAMPAIGN_JOBS => Err(CampaignError::TooManyJobs { jobs: n, limit: MAX_CAMPAIGN_JOBS }),
            (Some(n), _) => Ok((points, n)),
        }
    }

    /// The number of points the axes make (`combine`'s; saturated at `usize::MAX`).
    fn point_count(&self) -> Result<usize, CampaignError> {
        self.check_job()?;
        let inputs = inputs(self)?;
        let mut lengths: Vec<(&str, usize)> = Vec::new();
        if self.axes.graph.is_some() {
            lengths.push(("graph", self.graph_count()?));
        } else {
            self.graph_count()?;
        }
        for (name, value) in &inputs {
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
        Ok(jobs)
    }

    /// The campaign's graphs and points, after [`CampaignSpec::job_count`]'s checks; the points'
    /// values are not validated here (the job's request does that).
    pub fn plan(&self) -> Result<CampaignPlan, CampaignError> {
        let (count, jobs) = self.counts()?;
        let positions = match self.sample {
            Some(_) => sample_positions(count, jobs, self.sample_seed.unwrap_or(0)),
            None => (0..jobs).collect(),
        };
        let graphs = self.graphs()?;
        let inputs = inputs(self)?;
        // Axis lengths in order (graph, then the job's inputs); fixed inputs have none.
        let mut lengths = vec![self.axes.graph.as_ref().map(|_| graphs.len())];
        for (name, value) in &inputs {
            lengths.push(match value {
                Input::Axis(a) => Some(a.len(&format!("axes.{name}"))?),
                Input::Fixed(_) => None,
            });
        }
        let points = positions
            .into_iter()
            .enumerate()
            .map(|(index, position)| {
                let mut idx = vec![0usize; lengths.len()];
                match self.combine {
                    Combine::Zip => idx.iter_mut().for_each(|i| *i = position),
                    Combine::Product => {
                        // Mixed radix, the last axis fastest.
                        let mut rest = position;
                        for (slot, l) in idx.iter_mut().zip(&lengths).rev() {
                            if let Some(l) = l {
                                *slot = rest % l;
                                rest /= l;
                            }
                        }
                    }
                }
                let graph = if lengths[0].is_some() { idx[0] } else { 0 };
                let values = inputs
                    .iter()
                    .zip(&idx[1..])
                    .map(|((name, value), &k)| {
                        (
                            *name,
                            match value {
                                Input::Axis(a) => a.value(k),
                                Input::Fixed(v) => *v,
                            },
                        )
                    })
                    .collect();
                CampaignPoint { index, graph, inputs: values }
            })
            .collect();
        Ok(CampaignPlan { graphs, points })
    }
}

/// `n` of the positions `0..count`, uniformly without replacement (Floyd's algorithm on a
/// SplitMix64 stream of `seed`, each integer drawn by rejection so it is exactly uniform), in
/// increasing order.
fn sample_positions(count: usize, n: usize, seed: u64) -> Vec<usize> {
    let mut rng = crate::sim::rng::SplitMix64::new(seed);
    let mut below = |m: u64| {
        let zone = u64::MAX - u64::MAX % m;
        loop {
            let x = rng.next_u64();
            if x < zone {
                return x % m;
            }
        }
    };
    let mut chosen = std::collections::BTreeSet::new();
    for j in (count - n)..count {
        let t = below(j as u64 + 1) as usize;
        if !chosen.insert(t) {
            chosen.insert(j);
        }
    }
    chosen.into_iter().collect()
}

/// The graphs of a topology axis: for each count of informed vehicles in turn, every connected
/// topology with every informed set of that size up to symmetry.
fn topology_graphs(t: &TopologyAxis) -> Result<Vec<Graph>, CampaignError> {
    let counts = t.informed.counts();
    if counts.is_empty() {
        return Err(invalid("axes.graph.topologies.informed", "an empty list"));
    }
    let mut out = Vec::new();
    for (i, k) in counts.iter().enumerate() {
        if counts[..i].contains(k) {
            return Err(invalid("axes.graph.topologies.informed", format!("{k} is listed twice")));
        }
        out.extend(connected_topologies(t.vehicles, *k).map_err(|e| invalid("axes.graph.topologies", e.to_string()))?);
    }
    Ok(out)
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
