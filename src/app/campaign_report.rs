//! A campaign's results read back (`uuvlmi campaign report DIR`, docs/campaigns.md#campaign-report):
//! every complete part file of the folder, whatever columns its job wrote, summarized (rows by
//! `status`; for each numeric column min / median / max and nulls), its worst rows by a column,
//! and figures: an atlas of the graphs, a heat map over two swept numeric axes and the CDF of a
//! column.
//!
//! Nothing here knows one job's columns beyond these defaults:
//! - the *metric* (the worst rows' column, the figures' colour, the CDF's column), unless
//!   asked for, is the first floating-point column, in the files' order, that is not an input
//!   of the campaign (a key of `fixed` or `axes` in `DIR/campaign.json`, or a numeric input of
//!   its job left to the job's default) and not `seconds`: for
//!   the margin job, `max_tau_exact`. The worst rows are the smallest first ([`RankOrder`]);
//! - the atlas groups rows by the text columns `adjacency` and `informed` ([`ATLAS_COLUMNS`]),
//!   labelled by `graph`; the heat map's axes are the keys of `axes` in `DIR/campaign.json` that
//!   are numeric columns with at least two distinct values (the first two, in the files' order).
//!
//! Statistics are over a column's finite values; `nulls` counts its other cells (null, NaN, ±∞).
//! A median of an even count is the mean of the two middle values. A cell of a figure holding
//! several rows shows their median.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::app::AppError;
use crate::campaign::{
    atlas_figure, figure_error, heat_map_figure, read_table, write_atomically, AtlasCell, CampaignError, ColumnValues, HeatMap,
    ResultsTable,
};
use crate::sim::figures::{curves_figure, empirical_cdf, Curve};

/// Worst rows listed unless asked otherwise.
pub const DEFAULT_WORST: usize = 10;

/// The most worst rows a report lists.
pub const MAX_WORST: usize = 10_000;

/// The most cells an atlas draws (one per graph and informed set); more is skipped.
pub const MAX_ATLAS_CELLS: usize = 1024;

/// The most distinct values a heat map's axis may have; more is skipped.
pub const MAX_HEAT_MAP_SIDE: usize = 200;

/// The text columns an atlas groups rows by: the adjacency matrix and the pinning gains, as
/// JSON; one cell per distinct pair.
pub const ATLAS_COLUMNS: (&str, &str) = ("adjacency", "informed");

/// The column that labels an atlas cell, when there is one.
pub const LABEL_COLUMN: &str = "graph";

/// The column whose values are counted as the rows' statuses.
pub const STATUS_COLUMN: &str = "status";

/// Columns never taken as the default metric (timings).
pub const NOT_METRICS: [&str; 1] = ["seconds"];

/// Which end of a column the worst rows are.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RankOrder {
    /// The smallest values first (a margin, a decay rate).
    #[default]
    Smallest,
    /// The largest values first (an error, a time).
    Largest,
}

crate::report::named_kinds! {
    RankOrder { Smallest => "smallest", Largest => "largest" }
}

/// What a report reads a column's values as.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColumnKind {
    /// Floating-point numbers (`DOUBLE`, `FLOAT`).
    Float,
    /// Integers (`INT64`, `INT32`).
    Integer,
    /// Text (UTF-8 strings; any other type, as its text).
    Text,
}

/// A figure of a report.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FigureKind {
    /// One cell per graph and informed set, coloured by the metric.
    Atlas,
    /// The metric's median over two numeric axes.
    HeatMap,
    /// The empirical CDF of a numeric column.
    Cdf,
}

crate::report::named_kinds! {
    ColumnKind { Float => "float", Integer => "integer", Text => "text" }
    FigureKind { Atlas => "atlas", HeatMap => "heat_map", Cdf => "cdf" }
}

/// The options of a report, as given (checked by [`CampaignReportRequest::new`] and against
/// the folder's columns by [`report_campaign`]).
#[derive(Debug, Clone, Default)]
pub struct ReportOptions {
    /// The folder to write the figures into (created if missing); `None`: no figures.
    pub figures: Option<PathBuf>,
    /// How many worst rows to list (default [`DEFAULT_WORST`]; 0: none).
    pub worst: Option<usize>,
    /// The column to rank the worst rows by (default: the metric).
    pub by: Option<String>,
    /// Which end is worst (default: the smallest values).
    pub order: RankOrder,
    /// The figures' colour (default: `by`, else the rule of the module's documentation).
    pub metric: Option<String>,
    /// The CDF's column (default: the metric).
    pub cdf: Option<String>,
    /// The heat map's two axes (x, y) (default: the first two swept numeric inputs).
    pub axes: Option<(String, String)>,
}

/// A validated report request: the results folder and the options.
#[derive(Debug, Clone)]
pub struct CampaignReportRequest {
    /// The results folder (`uuvlmi campaign --out DIR`).
    pub dir: PathBuf,
    /// The figures' folder; `None`: no figures.
    pub figures: Option<PathBuf>,
    /// Worst rows listed.
    pub worst: usize,
    /// The column ranked (`None`: the metric).
    pub by: Option<String>,
    /// Which end is worst.
    pub order: RankOrder,
    /// The figures' colour (`None`: `by`, else the default rule).
    pub metric: Option<String>,
    /// The CDF's column (`None`: the metric).
    pub cdf: Option<String>,
    /// The heat map's axes (`None`: the swept numeric inputs).
    pub axes: Option<(String, String)>,
}

impl CampaignReportRequest {
    /// Checks what does not need the folder's rows: `dir` is a folder, `worst` at most
    /// [`MAX_WORST`], no column name empty, two different axes, `figures` not a file. A column
    /// that the folder does not have is refused by [`report_campaign`].
    pub fn new(dir: PathBuf, options: ReportOptions) -> Result<Self, AppError> {
        if !dir.is_dir() {
            return Err(AppError::invalid(
                "dir",
                format!("{}: not a folder (a campaign's results folder, `campaign --out DIR`)", dir.display()),
            ));
        }
        let worst = options.worst.unwrap_or(DEFAULT_WORST);
        if worst > MAX_WORST {
            return Err(AppError::invalid("worst", format!("{worst}: at most {MAX_WORST}")));
        }
        let names = [("by", &options.by), ("metric", &options.metric), ("cdf", &options.cdf)];
        for (field, name) in names {
            if name.as_deref().is_some_and(|n| n.trim().is_empty()) {
                return Err(AppError::invalid(field, "an empty column name"));
            }
        }
        if let Some((x, y)) = &options.axes {
            if x.trim().is_empty() || y.trim().is_empty() || x == y {
                return Err(AppError::invalid("axes", format!("`{x}`, `{y}`: two different column names")));
            }
        }
        if let Some(f) = options.figures.as_ref().filter(|f| f.exists() && !f.is_dir()) {
            return Err(AppError::invalid("figures", format!("{}: a file, not a folder", f.display())));
        }
        let ReportOptions { figures, by, order, metric, cdf, axes, .. } = options;
        Ok(CampaignReportRequest { dir, figures, worst, by, order, metric, cdf, axes })
    }
}

/// One column's summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ColumnSummary {
    /// The column's name.
    pub name: String,
    /// How its values are read.
    pub kind: ColumnKind,
    /// Cells with a value (numeric columns: finite ones).
    pub values: usize,
    /// The other cells: null (numeric columns: also NaN and ±∞).
    pub nulls: usize,
    /// The smallest value (numeric columns with a value).
    pub min: Option<f64>,
    /// The median (numeric columns with a value).
    pub median: Option<f64>,
    /// The largest value (numeric columns with a value).
    pub max: Option<f64>,
    /// Distinct values (text columns).
    pub distinct: Option<usize>,
}

/// A cell of a listed row.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum ReportCell {
    /// Null.
    Null,
    /// A floating-point number.
    Number(f64),
    /// An integer.
    Integer(i64),
    /// Text.
    Text(String),
}

/// The worst rows by a column.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WorstRows {
    /// The column ranked.
    pub by: String,
    /// Which end is worst.
    pub order: RankOrder,
    /// Rows with a finite value in it (the others are not ranked).
    pub ranked: usize,
    /// Rows without one (null, NaN, ±∞): not ranked.
    pub unranked: usize,
    /// The rows' columns (every column of the folder, in order).
    pub columns: Vec<String>,
    /// The worst rows, worst first (ties in the folder's order), one cell per column.
    pub rows: Vec<Vec<ReportCell>>,
    /// Each listed row's position among the folder's rows (parts in order).
    pub positions: Vec<usize>,
}

/// A figure written.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReportFigure {
    /// Which figure.
    pub kind: FigureKind,
    /// Its file.
    pub path: String,
    /// The column drawn (the colour; the CDF's values).
    pub column: String,
    /// The heat map's axes (x, y); empty for the others.
    pub axes: Vec<String>,
    /// Cells drawn (atlas, heat map) or values (CDF).
    pub cells: usize,
    /// Rows with a finite value of `column`.
    pub rows: usize,
    /// The CDF's steps `(x_i, (i + 1) / n)`, `x` ascending (empty for the others; not in the
    /// JSON: the rows hold them).
    #[serde(skip)]
    pub points: Vec<(f64, f64)>,
}

/// A figure not drawn, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SkippedFigure {
    /// Which figure.
    pub kind: FigureKind,
    /// Why not (e.g. no second numeric axis).
    pub reason: String,
}

/// What a report found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CampaignReport {
    /// The results folder.
    pub dir: String,
    /// The part files read, in order (complete `part-*.parquet` only).
    pub parts: Vec<String>,
    /// Rows read.
    pub rows: usize,
    /// Rows by the value of `status` (empty without that column).
    pub statuses: BTreeMap<String, usize>,
    /// Every column, in the files' order.
    pub columns: Vec<ColumnSummary>,
    /// The metric (figures' colour, default ranking); `None` when no column qualifies.
    pub metric: Option<String>,
    /// The inputs of the campaign (keys of `fixed` and `axes` in `DIR/campaign.json`, and every
    /// numeric input of its job, defaulted ones included).
    pub inputs: Vec<String>,
    /// The swept inputs (keys of `axes`).
    pub swept: Vec<String>,
    /// The worst rows (`None` with `worst` = 0 or without a column to rank by).
    pub worst: Option<WorstRows>,
    /// The figures written.
    pub figures: Vec<ReportFigure>,
    /// The figures not drawn, and why.
    pub skipped: Vec<SkippedFigure>,
    /// Anything else the reader should know (e.g. no `campaign.json`).
    pub notes: Vec<String>,
}

/// The keys of `fixed` and `axes` in `DIR/campaign.json` and its job's name (the values are
/// not read).
#[derive(serde::Deserialize)]
struct Record {
    spec: RecordSpec,
}

#[derive(serde::Deserialize)]
struct RecordSpec {
    /// The job's name: its numeric inputs are inputs too, whether the spec gave them or they
    /// took the job's defaults.
    #[serde(default)]
    job: Option<String>,
    #[serde(default)]
    fixed: BTreeMap<String, serde::de::IgnoredAny>,
    #[serde(default)]
    axes: BTreeMap<String, serde::de::IgnoredAny>,
}

/// The inputs and swept axes named by the folder's record, or a note why there are none.
fn record_inputs(dir: &Path) -> Result<(BTreeSet<String>, BTreeSet<String>), String> {
    let path = dir.join(super::campaign::RECORD_FILE);
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}: the campaign's inputs are not known", path.display()))?;
    let record: Record =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}: the campaign's inputs are not known", path.display()))?;
    let axes: BTreeSet<String> = record.spec.axes.into_keys().collect();
    let defaulted = record
        .spec
        .job
        .as_deref()
        .and_then(crate::campaign::CampaignJob::from_name)
        .map_or(vec![], |job| job.inputs().iter().map(|input| input.name.to_string()).collect::<Vec<String>>());
    let inputs = record.spec.fixed.into_keys().chain(axes.iter().cloned()).chain(defaulted).collect();
    Ok((inputs, axes))
}

/// A numeric column's finite values, one per row (`None`: none there); `None` for text.
fn numbers(values: &ColumnValues) -> Option<Vec<Option<f64>>> {
    match values {
        ColumnValues::Float(v) => Some(v.iter().map(|x| x.filter(|x| x.is_finite())).collect()),
        ColumnValues::Int(v) => Some(v.iter().map(|x| x.map(|x| x as f64)).collect()),
        ColumnValues::Bool(_) | ColumnValues::Text(_) => None,
    }
}

fn kind(values: &ColumnValues) -> ColumnKind {
    match values {
        ColumnValues::Float(_) => ColumnKind::Float,
        ColumnValues::Int(_) => ColumnKind::Integer,
        ColumnValues::Bool(_) | ColumnValues::Text(_) => ColumnKind::Text,
    }
}

fn text(values: &ColumnValues) -> Option<&[Option<String>]> {
    match values {
        ColumnValues::Text(v) => Some(v),
        _ => None,
    }
}

/// The median of `sorted` (ascending, not empty): the middle value, or the mean of the two.
fn median(sorted: &[f64]) -> f64 {
    let n = sorted.len();
    if n % 2 == 1 {
        sorted[n / 2]
    } else {
        (sorted[n / 2 - 1] + sorted[n / 2]) / 2.0
    }
}

fn median_of(values: impl Iterator<Item = f64>) -> Option<f64> {
    let mut v: Vec<f64> = values.collect();
    v.sort_by(f64::total_cmp);
    (!v.is_empty()).then(|| median(&v))
}

fn summarize(table: &ResultsTable) -> Vec<ColumnSummary> {
    let summary = |name: &str, values: &ColumnValues| {
        let mut s = ColumnSummary {
            name: name.to_string(),
            kind: kind(values),
            values: 0,
            nulls: 0,
            min: None,
            median: None,
            max: None,
            distinct: None,
        };
        match (numbers(values), text(values)) {
            (Some(v), _) => {
                let mut finite: Vec<f64> = v.into_iter().flatten().collect();
                finite.sort_by(f64::total_cmp);
                s.values = finite.len();
                s.nulls = table.rows - finite.len();
                s.min = finite.first().copied();
                s.max = finite.last().copied();
                s.median = (!finite.is_empty()).then(|| median(&finite));
            }
            (None, Some(t)) => {
                s.values = t.iter().flatten().count();
                s.nulls = table.rows - s.values;
                s.distinct = Some(t.iter().flatten().collect::<BTreeSet<_>>().len());
            }
            (None, None) => {}
        }
        s
    };
    table.columns.iter().map(|c| summary(&c.name, &c.values)).collect()
}

/// A numeric column asked for as `field`, its finite values; errors name the field and list
/// the columns that would do.
fn numeric_column(table: &ResultsTable, field: &str, name: &str) -> Result<Vec<Option<f64>>, AppError> {
    let numeric: Vec<&str> = table.columns.iter().filter(|c| numbers(&c.values).is_some()).map(|c| c.name.as_str()).collect();
    let Some(column) = table.column(name) else {
        return Err(AppError::invalid(field, format!("`{name}`: no such column; the columns are: {}", table.names().join(", "))));
    };
    numbers(&column.values)
        .ok_or_else(|| AppError::invalid(field, format!("`{name}` is a text column; a numeric one is needed: {}", numeric.join(", "))))
}

fn cells_of(table: &ResultsTable, position: usize) -> Vec<ReportCell> {
    table
        .columns
        .iter()
        .map(|c| match &c.values {
            ColumnValues::Float(v) => v[position].map_or(ReportCell::Null, ReportCell::Number),
            ColumnValues::Int(v) => v[position].map_or(ReportCell::Null, ReportCell::Integer),
            ColumnValues::Bool(v) => v[position].map_or(ReportCell::Null, |b| ReportCell::Text(b.to_string())),
            ColumnValues::Text(v) => v[position].clone().map_or(ReportCell::Null, ReportCell::Text),
        })
        .collect()
}

fn worst_rows(table: &ResultsTable, by: &str, values: &[Option<f64>], order: RankOrder, k: usize) -> WorstRows {
    let mut ranked: Vec<(usize, f64)> = values.iter().enumerate().filter_map(|(i, v)| v.map(|v| (i, v))).collect();
    // A stable sort: ties stay in the folder's order.
    match order {
        RankOrder::Smallest => ranked.sort_by(|a, b| a.1.total_cmp(&b.1)),
        RankOrder::Largest => ranked.sort_by(|a, b| b.1.total_cmp(&a.1)),
    }
    let positions: Vec<usize> = ranked.iter().take(k).map(|&(i, _)| i).collect();
    WorstRows {
        by: by.to_string(),
        order,
        ranked: ranked.len(),
        unranked: table.rows - ranked.len(),
        columns: table.names().into_iter().map(String::from).collect(),
        rows: positions.iter().map(|&i| cells_of(table, i)).collect(),
        positions,
    }
}

/// A file name's part from a column name: letters, digits, `-` and `_` kept, the rest `_`.
fn file_part(name: &str) -> String {
    name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect()
}

fn draw_error(e: crate::campaign::ResultsError) -> AppError {
    AppError::Campaign(CampaignError::Results(e))
}

/// The atlas's cells: one per distinct (adjacency, informed), in the order of their first row.
fn atlas_cells(table: &ResultsTable, metric: &[Option<f64>]) -> Result<Vec<(AtlasCell, usize)>, String> {
    let (a, b) = ATLAS_COLUMNS;
    let columns = (table.column(a).and_then(|c| text(&c.values)), table.column(b).and_then(|c| text(&c.values)));
    let (Some(adjacency), Some(informed)) = columns else {
        return Err(format!("no text columns `{a}` and `{b}`: not a campaign over graphs"));
    };
    let labels = table.column(LABEL_COLUMN).and_then(|c| text(&c.values));
    let mut index: HashMap<(&str, &str), usize> = HashMap::new();
    let mut groups: Vec<(usize, Vec<f64>, usize)> = Vec::new();
    for row in 0..table.rows {
        let (Some(adj), Some(inf)) = (adjacency[row].as_deref(), informed[row].as_deref()) else { continue };
        let at = *index.entry((adj, inf)).or_insert_with(|| {
            groups.push((row, Vec::new(), 0));
            groups.len() - 1
        });
        groups[at].2 += 1;
        if let Some(v) = metric[row] {
            groups[at].1.push(v);
        }
    }
    if groups.is_empty() {
        return Err(format!("no row with both `{a}` and `{b}`"));
    }
    if groups.len() > MAX_ATLAS_CELLS {
        return Err(format!("{} graphs and informed sets, more than {MAX_ATLAS_CELLS} cells", groups.len()));
    }
    let cells = groups.into_iter().map(|(first, values, rows)| {
        let label = labels.and_then(|l| l[first].clone()).unwrap_or_else(|| format!("row {first}"));
        let adjacency = adjacency[first].as_deref().and_then(|t| serde_json::from_str::<Vec<Vec<f64>>>(t).ok());
        let informed = informed[first].as_deref().and_then(|t| serde_json::from_str::<Vec<f64>>(t).ok()).unwrap_or_default();
        (AtlasCell { label, adjacency, informed, value: median_of(values.into_iter()) }, rows)
    });
    Ok(cells.collect())
}

/// The heat map's data over `x` and `y`.
fn heat_map(axes: (&str, &str), x: &[Option<f64>], y: &[Option<f64>], metric: &[Option<f64>]) -> Result<HeatMap, String> {
    let distinct = |v: &[Option<f64>]| {
        let mut d: Vec<f64> = v.iter().flatten().copied().collect();
        d.sort_by(f64::total_cmp);
        d.dedup();
        d
    };
    let (xs, ys) = (distinct(x), distinct(y));
    for (name, values) in [(axes.0, &xs), (axes.1, &ys)] {
        if values.len() > MAX_HEAT_MAP_SIDE {
            return Err(format!("`{name}` has {} distinct values, more than {MAX_HEAT_MAP_SIDE}", values.len()));
        }
    }
    let position = |values: &[f64], v: f64| values.binary_search_by(|p| p.total_cmp(&v)).ok();
    let mut cells: BTreeMap<(usize, usize), Vec<f64>> = BTreeMap::new();
    for row in 0..x.len() {
        let (Some(xv), Some(yv)) = (x[row], y[row]) else { continue };
        let (Some(i), Some(j)) = (position(&xs, xv), position(&ys, yv)) else { continue };
        let cell = cells.entry((i, j)).or_default();
        cell.extend(metric[row]);
    }
    if cells.is_empty() {
        return Err(format!("no row with both `{}` and `{}`", axes.0, axes.1));
    }
    let cells = cells.into_iter().map(|((i, j), v)| (i, j, median_of(v.into_iter()))).collect();
    Ok(HeatMap { axes: (axes.0.to_string(), axes.1.to_string()), xs, ys, cells })
}

/// The report's figures, or why each was not drawn.
struct Figures<'a> {
    table: &'a ResultsTable,
    dir: Option<&'a Path>,
    written: Vec<ReportFigure>,
    skipped: Vec<SkippedFigure>,
}

impl Figures<'_> {
    fn skip(&mut self, kind: FigureKind, reason: impl Into<String>) {
        self.skipped.push(SkippedFigure { kind, reason: reason.into() });
    }

    /// Draws `name` with `draw` when there is a folder, else records it skipped.
    fn write(
        &mut self,
        figure: ReportFigure,
        name: &str,
        draw: impl FnOnce(&Path) -> Result<(), crate::campaign::ResultsError>,
    ) -> Result<(), AppError> {
        let Some(dir) = self.dir else {
            self.skip(figure.kind, "no figure folder given");
            return Ok(());
        };
        let path = write_atomically(dir, name, draw).map_err(draw_error)?;
        self.written.push(ReportFigure { path: path.display().to_string(), ..figure });
        Ok(())
    }

    fn atlas(&mut self, metric: Option<(&str, &[Option<f64>])>) -> Result<(), AppError> {
        let Some((name, values)) = metric else {
            self.skip(FigureKind::Atlas, "no numeric metric to colour by");
            return Ok(());
        };
        let cells = match atlas_cells(self.table, values) {
            Ok(cells) => cells,
            Err(reason) => {
                self.skip(FigureKind::Atlas, reason);
                return Ok(());
            }
        };
        let rows: usize = cells.iter().map(|c| c.1).sum();
        let cells: Vec<AtlasCell> = cells.into_iter().map(|c| c.0).collect();
        let title = format!("{name} per graph and informed set ({} cells, {rows} rows; median per cell)", cells.len());
        let figure = ReportFigure {
            kind: FigureKind::Atlas,
            path: String::new(),
            column: name.to_string(),
            axes: Vec::new(),
            cells: cells.len(),
            rows: values.iter().flatten().count(),
            points: Vec::new(),
        };
        let file = format!("atlas-{}.svg", file_part(name));
        self.write(figure, &file, |path| atlas_figure(path, &title, name, &cells))
    }

    fn heat_map(&mut self, metric: Option<(&str, &[Option<f64>])>, axes: Result<(&str, &str), String>) -> Result<(), AppError> {
        let Some((name, values)) = metric else {
            self.skip(FigureKind::HeatMap, "no numeric metric to colour by");
            return Ok(());
        };
        let (x, y) = match axes {
            Ok(axes) => axes,
            Err(reason) => {
                self.skip(FigureKind::HeatMap, reason);
                return Ok(());
            }
        };
        let column = |n: &str| self.table.column(n).and_then(|c| numbers(&c.values)).unwrap_or_default();
        let map = match heat_map((x, y), &column(x), &column(y), values) {
            Ok(map) => map,
            Err(reason) => {
                self.skip(FigureKind::HeatMap, reason);
                return Ok(());
            }
        };
        let title = format!("median {name} over {x} and {y} ({} cells)", map.cells.len());
        let figure = ReportFigure {
            kind: FigureKind::HeatMap,
            path: String::new(),
            column: name.to_string(),
            axes: vec![x.to_string(), y.to_string()],
            cells: map.cells.len(),
            rows: values.iter().flatten().count(),
            points: Vec::new(),
        };
        let file = format!("heat-map-{}-{}-{}.svg", file_part(x), file_part(y), file_part(name));
        self.write(figure, &file, |path| heat_map_figure(path, &title, name, &map))
    }

    fn cdf(&mut self, column: Option<(&str, &[Option<f64>])>) -> Result<(), AppError> {
        let Some((name, values)) = column else {
            self.skip(FigureKind::Cdf, "no numeric column to draw");
            return Ok(());
        };
        let mut sorted: Vec<f64> = values.iter().flatten().copied().collect();
        if sorted.is_empty() {
            self.skip(FigureKind::Cdf, format!("`{name}` has no finite value"));
            return Ok(());
        }
        sorted.sort_by(f64::total_cmp);
        let n = sorted.len();
        let points: Vec<(f64, f64)> = sorted.iter().enumerate().map(|(i, &x)| (x, (i + 1) as f64 / n as f64)).collect();
        let nulls = self.table.rows - n;
        let label = format!("{n} rows with a value ({nulls} without, not shown)");
        let curve = Curve { label, points: empirical_cdf(&sorted), markers_only: false };
        let title = format!("empirical CDF of {name}");
        let figure = ReportFigure {
            kind: FigureKind::Cdf,
            path: String::new(),
            column: name.to_string(),
            axes: Vec::new(),
            cells: n,
            rows: n,
            points,
        };
        let file = format!("cdf-{}.svg", file_part(name));
        self.write(figure, &file, |path| {
            curves_figure(path, &title, (name, "fraction of rows"), &[curve]).map(|_| ()).map_err(|e| figure_error(path, e))
        })
    }
}

/// Reads every complete part of `request.dir` and reports: counts by status, each column's
/// summary, the worst rows, the figures (module documentation). A folder without a part, a
/// part that does not read, a column asked for that the folder does not have or that is not
/// numeric where a number is needed are errors naming the field.
pub fn report_campaign(request: &CampaignReportRequest) -> Result<CampaignReport, AppError> {
    let table = read_table(&request.dir).map_err(draw_error)?;
    if table.parts.is_empty() {
        return Err(AppError::invalid(
            "dir",
            format!("{}: no complete part-*.parquet file (not a results folder, or no batch finished yet)", request.dir.display()),
        ));
    }
    let mut notes = Vec::new();
    let (inputs, swept) = record_inputs(&request.dir).unwrap_or_else(|note| {
        notes.push(note);
        Default::default()
    });
    // The columns asked for, each checked (an error names its field).
    let by = request.by.as_deref().map(|n| numeric_column(&table, "by", n)).transpose()?;
    let metric_asked = request.metric.as_deref().map(|n| numeric_column(&table, "metric", n)).transpose()?;
    let cdf_asked = request.cdf.as_deref().map(|n| numeric_column(&table, "cdf", n)).transpose()?;
    if let Some((x, y)) = &request.axes {
        numeric_column(&table, "axes", x)?;
        numeric_column(&table, "axes", y)?;
    }
    let default_metric = table
        .columns
        .iter()
        .find(|c| matches!(c.values, ColumnValues::Float(_)) && !inputs.contains(&c.name) && !NOT_METRICS.contains(&c.name.as_str()))
        .map(|c| c.name.clone());
    let metric_name = request.metric.clone().or_else(|| request.by.clone()).or(default_metric);
    let metric_values = match (&metric_asked, &by, &metric_name) {
        (Some(v), _, _) => Some(v.clone()),
        (None, Some(v), _) => Some(v.clone()),
        (None, None, Some(name)) => Some(numeric_column(&table, "metric", name)?),
        _ => None,
    };
    let metric = metric_name.as_deref().zip(metric_values.as_deref());
    let statuses = match table.column(STATUS_COLUMN).and_then(|c| text(&c.values)) {
        Some(values) => values.iter().flatten().fold(BTreeMap::new(), |mut m, s| {
            *m.entry(s.clone()).or_insert(0) += 1;
            m
        }),
        None => {
            notes.push(format!("no text column `{STATUS_COLUMN}`: rows not counted by status"));
            BTreeMap::new()
        }
    };
    let by_name = request.by.as_deref().or(metric_name.as_deref());
    let worst = match (by_name, by.as_deref().or(metric_values.as_deref())) {
        (Some(name), Some(values)) if request.worst > 0 => Some(worst_rows(&table, name, values, request.order, request.worst)),
        _ => None,
    };
    // The heat map's axes: asked for, or the swept numeric inputs with two values or more.
    let axes = match &request.axes {
        Some((x, y)) => Ok((x.as_str(), y.as_str())),
        None => {
            let varied: Vec<&str> = table
                .columns
                .iter()
                .filter(|c| swept.contains(&c.name))
                .filter(|c| numbers(&c.values).is_some_and(|v| v.iter().flatten().map(|x| x.to_bits()).collect::<BTreeSet<_>>().len() > 1))
                .map(|c| c.name.as_str())
                .collect();
            match varied.as_slice() {
                [x, y, ..] => Ok((*x, *y)),
                [x] => Err(format!("no second swept numeric axis (only `{x}` varies)")),
                [] if swept.is_empty() => Err("no swept axis known (campaign.json names them)".to_string()),
                [] => Err("no swept numeric axis with two values or more".to_string()),
            }
        }
    };
    let mut figures = Figures { table: &table, dir: request.figures.as_deref(), written: Vec::new(), skipped: Vec::new() };
    figures.atlas(metric)?;
    figures.heat_map(metric, axes)?;
    let cdf_column = match (&request.cdf, &cdf_asked) {
        (Some(name), Some(values)) => Some((name.as_str(), values.as_slice())),
        _ => metric,
    };
    figures.cdf(cdf_column)?;
    let Figures { written, skipped, .. } = figures;
    Ok(CampaignReport {
        dir: request.dir.display().to_string(),
        parts: table.parts.iter().map(|p| p.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned())).collect(),
        rows: table.rows,
        statuses,
        columns: summarize(&table),
        metric: metric_name,
        inputs: inputs.into_iter().collect(),
        swept: swept.into_iter().collect(),
        worst,
        figures: written,
        skipped,
        notes,
    })
}
