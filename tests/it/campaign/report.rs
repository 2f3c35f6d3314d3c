//! `uuvlmi campaign report` (`src/app/campaign_report.rs`): the summary, the worst rows and
//! the figures against the rows read back independently (`read_rows`, the parquet crate's
//! record reader), the failure paths naming the field, the command line.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use parquet::record::Field;
use uuvlmi::app::campaign::{
    campaign, report_campaign, CampaignProgress, CampaignReport, CampaignReportRequest, CampaignRequest, CampaignSpec, ColumnKind,
    FigureKind, RankOrder, ReportCell, ReportOptions,
};
use uuvlmi::app::AppError;

use super::{read_rows, text};
use crate::common::{cli, example};

/// Every connected 4-vehicle topology with one informed vehicle, at two Kp and two Kv: two
/// swept numeric axes.
const SWEEP: &str = r#"{
  "job": "margin",
  "fixed": { "methods": ["exact"] },
  "axes": { "graph": { "topologies": { "vehicles": 4, "informed": 1 } }, "kp": [1.5, 4.0], "kv": [2.0, 3.0] }
}"#;

fn quiet(_: CampaignProgress) {}

/// The sweep run into a fresh folder, in parts of 7 rows.
fn swept_folder(tag: &str) -> PathBuf {
    let out = super::fresh_dir(tag);
    let spec = CampaignSpec::from_json_str(SWEEP, Path::new(".")).unwrap();
    let mut request = CampaignRequest::new(spec, out.clone(), Some(2)).unwrap();
    request.batch = 7;
    campaign(&request, &quiet).unwrap();
    out
}

fn report(dir: &Path, options: ReportOptions) -> Result<CampaignReport, AppError> {
    report_campaign(&CampaignReportRequest::new(dir.to_path_buf(), options)?)
}

fn field_of(e: AppError) -> (String, String) {
    match e {
        AppError::Invalid { field, message } => (field, message),
        other => panic!("expected an error naming a field, got {other}"),
    }
}

/// A numeric cell read back: doubles and integers as numbers, null as `None`.
fn numeric(field: &Field) -> Option<f64> {
    match field {
        Field::Double(x) => Some(*x),
        Field::Long(i) => Some(*i as f64),
        Field::Null => None,
        other => panic!("not numeric: {other:?}"),
    }
}

/// The elements of an SVG by name, checked to be well-formed XML on the way: every tag closed
/// in order, every attribute value quoted.
fn svg_elements(svg: &str) -> BTreeMap<String, usize> {
    let mut counts = BTreeMap::new();
    let mut open: Vec<String> = Vec::new();
    let mut rest = svg;
    while let Some(at) = rest.find('<') {
        assert!(!rest[..at].contains('>'), "a stray '>' in text");
        rest = &rest[at + 1..];
        if let Some(r) = rest.strip_prefix("!--") {
            rest = &r[r.find("-->").expect("an unclosed comment") + 3..];
            continue;
        }
        // The tag's end: the first '>' outside quotes.
        let mut quote = None;
        let end = rest
            .char_indices()
            .find(|&(_, c)| match quote {
                Some(q) if c == q => {
                    quote = None;
                    false
                }
                Some(_) => false,
                None if c == '"' || c == '\'' => {
                    quote = Some(c);
                    false
                }
                None => c == '>',
            })
            .map(|(i, _)| i)
            .expect("an unclosed tag");
        let tag = &rest[..end];
        rest = &rest[end + 1..];
        if tag.starts_with('?') {
            continue;
        }
        if let Some(name) = tag.strip_prefix('/') {
            assert_eq!(open.pop().as_deref(), Some(name.trim()), "a closing tag out of order");
            continue;
        }
        let name = tag.split(|c: char| c.is_whitespace() || c == '/').next().unwrap().to_string();
        assert!(!name.is_empty(), "an empty tag name");
        let attributes = tag[name.len()..].trim_end_matches('/');
        assert_eq!(attributes.matches('"').count() % 2, 0, "an unquoted attribute in <{tag}>");
        *counts.entry(name.clone()).or_insert(0) += 1;
        if !tag.ends_with('/') {
            open.push(name);
        }
    }
    assert!(open.is_empty(), "unclosed elements: {open:?}");
    assert_eq!(counts.get("svg"), Some(&1), "one root <svg>");
    counts
}

#[test]
fn the_summary_and_the_worst_rows_are_the_rows_recomputed() {
    let dir = swept_folder("report-summary");
    let rows = read_rows(&dir);
    let out = report(&dir, ReportOptions { worst: Some(5), ..ReportOptions::default() }).unwrap();
    assert_eq!(out.rows, rows.len());
    assert_eq!(out.parts.len(), rows.len().div_ceil(7), "every part read");
    // Counts by status.
    let mut statuses = BTreeMap::new();
    for r in &rows {
        *statuses.entry(text(r, "status")).or_insert(0) += 1;
    }
    assert_eq!(out.statuses, statuses);
    // Every column, in the files' order; numeric ones recomputed from the rows.
    let names: Vec<&String> = rows[0].keys().collect();
    assert_eq!(out.columns.iter().map(|c| &c.name).collect::<BTreeSet<_>>(), names.into_iter().collect::<BTreeSet<_>>());
    for c in &out.columns {
        if c.kind == ColumnKind::Text {
            let distinct: BTreeSet<String> = rows.iter().filter(|r| r[&c.name] != Field::Null).map(|r| text(r, &c.name)).collect();
            assert_eq!(c.distinct, Some(distinct.len()), "{}", c.name);
            continue;
        }
        let mut values: Vec<f64> = rows.iter().filter_map(|r| numeric(&r[&c.name])).collect();
        values.sort_by(f64::total_cmp);
        let n = values.len();
        let median = (n > 0).then(|| if n % 2 == 1 { values[n / 2] } else { (values[n / 2 - 1] + values[n / 2]) / 2.0 });
        assert_eq!((c.values, c.nulls), (n, rows.len() - n), "{}", c.name);
        assert_eq!((c.min, c.median, c.max), (values.first().copied(), median, values.last().copied()), "{}", c.name);
    }
    // The default metric: the first floating-point column that is not an input nor `seconds`.
    assert_eq!(out.metric.as_deref(), Some("max_tau_exact"));
    assert_eq!(out.swept, ["graph", "kp", "kv"]);
    // The worst rows: the 5 smallest margins, each row as read back.
    let worst = out.worst.as_ref().unwrap();
    assert_eq!((worst.by.as_str(), worst.order, worst.rows.len()), ("max_tau_exact", RankOrder::Smallest, 5));
    let mut margins: Vec<f64> = rows.iter().filter_map(|r| numeric(&r["max_tau_exact"])).collect();
    margins.sort_by(f64::total_cmp);
    assert_eq!((worst.ranked, worst.unranked), (margins.len(), rows.len() - margins.len()));
    let at = worst.columns.iter().position(|c| c == "max_tau_exact").unwrap();
    let listed: Vec<f64> = worst.rows.iter().map(|r| if let ReportCell::Number(x) = r[at] { x } else { panic!() }).collect();
    assert_eq!(listed, margins[..5]);
    for (row, &position) in worst.rows.iter().zip(&worst.positions) {
        for (name, cell) in worst.columns.iter().zip(row) {
            let expected = &rows[position][name];
            let same = match (cell, expected) {
                (ReportCell::Null, Field::Null) => true,
                (ReportCell::Number(x), Field::Double(y)) => x == y,
                (ReportCell::Integer(x), Field::Long(y)) => x == y,
                (ReportCell::Text(x), Field::Str(y)) => x == y,
                _ => false,
            };
            assert!(same, "row {position}, {name}: {cell:?} against {expected:?}");
        }
    }
    // The other end, by another column.
    let largest =
        report(&dir, ReportOptions { worst: Some(3), by: Some("crossing_omega".into()), order: RankOrder::Largest, ..Default::default() })
            .unwrap();
    let mut omegas: Vec<f64> = rows.iter().filter_map(|r| numeric(&r["crossing_omega"])).collect();
    omegas.sort_by(|a, b| b.total_cmp(a));
    let w = largest.worst.unwrap();
    let at = w.columns.iter().position(|c| c == "crossing_omega").unwrap();
    let listed: Vec<f64> = w.rows.iter().map(|r| if let ReportCell::Number(x) = r[at] { x } else { panic!() }).collect();
    assert_eq!(listed, omegas[..3]);
    assert_eq!(largest.metric.as_deref(), Some("crossing_omega"), "--by colours the figures too");
}

#[test]
fn the_figures_have_one_cell_per_case_and_the_cdf_is_the_sorted_column() {
    let dir = swept_folder("report-figures");
    let figures = dir.join("figures");
    let rows = read_rows(&dir);
    let out = report(&dir, ReportOptions { figures: Some(figures.clone()), ..ReportOptions::default() }).unwrap();
    assert!(out.skipped.is_empty(), "{:?}", out.skipped);
    let figure = |kind| out.figures.iter().find(|f| f.kind == kind).unwrap();
    // The atlas: one cell per distinct (adjacency, informed), one circle per vehicle of each.
    let cases: BTreeSet<(String, String)> = rows.iter().map(|r| (text(r, "adjacency"), text(r, "informed"))).collect();
    let vehicles: usize = cases.iter().map(|(_, informed)| serde_json::from_str::<Vec<f64>>(informed).unwrap().len()).sum();
    let atlas = figure(FigureKind::Atlas);
    assert_eq!(atlas.cells, cases.len());
    let svg = svg_elements(&std::fs::read_to_string(&atlas.path).unwrap());
    assert_eq!((svg.get("polygon"), svg.get("circle")), (Some(&cases.len()), Some(&vehicles)), "{svg:?}");
    // The heat map over the two swept gains: one cell per distinct (kp, kv).
    let gains: BTreeSet<(u64, u64)> =
        rows.iter().map(|r| (numeric(&r["kp"]).unwrap().to_bits(), numeric(&r["kv"]).unwrap().to_bits())).collect();
    let heat = figure(FigureKind::HeatMap);
    assert_eq!((heat.axes.as_slice(), heat.cells), (&["kp".to_string(), "kv".to_string()][..], gains.len()));
    let svg = svg_elements(&std::fs::read_to_string(&heat.path).unwrap());
    assert_eq!(svg.get("polygon"), Some(&gains.len()));
    // The CDF: the sorted finite margins, each step up by 1/n.
    let mut margins: Vec<f64> = rows.iter().filter_map(|r| numeric(&r["max_tau_exact"])).collect();
    margins.sort_by(f64::total_cmp);
    let cdf = figure(FigureKind::Cdf);
    let n = margins.len();
    let expected: Vec<(f64, f64)> = margins.iter().enumerate().map(|(i, &x)| (x, (i + 1) as f64 / n as f64)).collect();
    assert_eq!(cdf.points, expected);
    svg_elements(&std::fs::read_to_string(&cdf.path).unwrap());
    // Every figure under its name, no temporary file left.
    let names: BTreeSet<String> =
        std::fs::read_dir(&figures).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    let written: BTreeSet<String> =
        out.figures.iter().map(|f| Path::new(&f.path).file_name().unwrap().to_string_lossy().into_owned()).collect();
    assert_eq!(names, written);
}

#[test]
fn a_figure_that_cannot_be_drawn_is_skipped_with_its_reason() {
    // The quick example sweeps only the graph: no heat map; the atlas and the CDF are drawn.
    let dir = super::fresh_dir("report-quick");
    let spec = CampaignSpec::from_path(Path::new(&example("campaigns/quick.json"))).unwrap();
    campaign(&CampaignRequest::new(spec, dir.clone(), Some(1)).unwrap(), &quiet).unwrap();
    let figures = dir.join("figures");
    let out = report(&dir, ReportOptions { figures: Some(figures), ..Default::default() }).unwrap();
    let kinds: Vec<FigureKind> = out.figures.iter().map(|f| f.kind).collect();
    assert_eq!(kinds, [FigureKind::Atlas, FigureKind::Cdf]);
    assert_eq!(out.skipped.len(), 1);
    assert_eq!(out.skipped[0].kind, FigureKind::HeatMap);
    assert!(out.skipped[0].reason.contains("numeric axis"), "{}", out.skipped[0].reason);
    // Without a figure folder nothing is written, and the report says so for each figure.
    let bare = report(&dir, ReportOptions::default()).unwrap();
    assert!(bare.figures.is_empty());
    assert_eq!(bare.skipped.len(), 3);
    // A metric whose every value is null has no CDF.
    let zero =
        report(&dir, ReportOptions { figures: Some(dir.join("f2")), metric: Some("max_tau_zero_exclusion".into()), ..Default::default() })
            .unwrap();
    assert!(zero.skipped.iter().any(|s| s.kind == FigureKind::Cdf && s.reason.contains("no finite value")), "{:?}", zero.skipped);
    // Its atlas is still drawn, every cell grey ("no value").
    let atlas = zero.figures.iter().find(|f| f.kind == FigureKind::Atlas).unwrap();
    assert_eq!((atlas.cells, atlas.rows), (out.rows, 0));
    let svg = svg_elements(&std::fs::read_to_string(&atlas.path).unwrap());
    assert_eq!(svg.get("polygon"), Some(&out.rows));
}

#[test]
fn report_errors_name_the_field_and_damaged_parts_name_the_file() {
    // A folder without parts.
    let empty = super::fresh_dir("report-empty");
    let (field, message) = field_of(report(&empty, ReportOptions::default()).unwrap_err());
    assert_eq!(field, "dir");
    assert!(message.contains("part-*.parquet"), "{message}");
    assert_eq!(field_of(report(&empty.join("absent"), ReportOptions::default()).unwrap_err()).0, "dir");
    // Columns that do not exist, or are not numeric, each named with the columns that do.
    let dir = swept_folder("report-errors");
    for field in ["by", "metric", "cdf"] {
        let mut options = ReportOptions::default();
        let wrong = Some("no_such_column".to_string());
        match field {
            "by" => options.by = wrong,
            "metric" => options.metric = wrong,
            _ => options.cdf = wrong,
        }
        let (named, message) = field_of(report(&dir, options).unwrap_err());
        assert_eq!(named, field);
        assert!(message.contains("no_such_column") && message.contains("max_tau_exact") && message.contains("kp"), "{message}");
    }
    let (field, message) = field_of(report(&dir, ReportOptions { metric: Some("graph".into()), ..Default::default() }).unwrap_err());
    assert_eq!(field, "metric");
    assert!(message.contains("text column") && message.contains("max_tau_exact"), "{message}");
    let axes = Some(("kp".to_string(), "status".to_string()));
    assert_eq!(field_of(report(&dir, ReportOptions { axes, ..Default::default() }).unwrap_err()).0, "axes");
    // A temporary file is never read; a damaged part is an error naming it, not a panic.
    std::fs::write(dir.join(".part-000099.parquet.tmp"), b"PAR1 cut short").unwrap();
    assert!(report(&dir, ReportOptions::default()).is_ok());
    for (name, bytes) in [
        ("part-000100.parquet", b"not parquet at all".to_vec()),
        ("part-000101.parquet", {
            let mut b = std::fs::read(dir.join("part-000000.parquet")).unwrap();
            b.truncate(b.len() / 2);
            b
        }),
    ] {
        let damaged = super::fresh_dir(&format!("report-damaged-{name}"));
        std::fs::copy(dir.join("part-000000.parquet"), damaged.join("part-000000.parquet")).unwrap();
        std::fs::write(damaged.join(name), bytes).unwrap();
        let error = report(&damaged, ReportOptions::default()).unwrap_err().to_string();
        assert!(error.contains(name), "{error}");
    }
}

#[test]
fn the_command_line_reports_a_folder_and_exits_2_naming_the_flag() {
    let dir = super::fresh_dir("report-cli");
    let out = dir.join("results");
    let (code, _, stderr) = cli(&["campaign", "--spec", &example("campaigns/quick.json"), "--out", &out.display().to_string()]);
    assert_eq!(code, 0, "{stderr}");
    let figures = dir.join("figures");
    let (out_arg, fig_arg) = (out.display().to_string(), figures.display().to_string());
    let (code, stdout, stderr) = cli(&["campaign", "report", &out_arg, "--out", &fig_arg, "--json", "--worst", "3"]);
    assert_eq!(code, 0, "{stderr}");
    let json: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    // The library's outcome through the one renderer.
    let library = report(&out, ReportOptions { figures: Some(figures.clone()), worst: Some(3), ..Default::default() }).unwrap();
    let library: serde_json::Value = serde_json::from_str(&uuvlmi::json(&library).unwrap()).unwrap();
    assert_eq!(json, library);
    assert_eq!(json["rows"], read_rows(&out).len());
    assert_eq!(json["worst"]["rows"].as_array().unwrap().len(), 3);
    for f in json["figures"].as_array().unwrap() {
        assert!(Path::new(f["path"].as_str().unwrap()).is_file(), "{f}");
    }
    // The human report names the figures and the skipped one.
    let (code, stdout, _) = cli(&["campaign", "report", &out_arg, "--out", &fig_arg]);
    assert_eq!(code, 0);
    assert!(stdout.contains("atlas-max_tau_exact.svg") && stdout.contains("skipped"), "{stdout}");
    // Errors: exit 2, naming the flag or DIR.
    let (code, _, stderr) = cli(&["campaign", "report", &out_arg, "--by", "nope"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("--by") && stderr.contains("max_tau_exact"), "{stderr}");
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let (code, _, stderr) = cli(&["campaign", "report", &empty.display().to_string()]);
    assert_eq!(code, 2);
    assert!(stderr.contains("DIR") && stderr.contains("part-*.parquet"), "{stderr}");
    // Both forms are documented; running a campaign still needs its flags.
    let (_, help, _) = cli(&["campaign", "--help"]);
    assert!(help.contains("campaign report DIR") && help.contains("--spec"), "{help}");
    let (_, help, _) = cli(&["campaign", "report", "--help"]);
    assert!(help.contains("Exit codes") && help.contains("--worst") && help.contains("atlas"), "{help}");
    let (code, _, stderr) = cli(&["campaign", "--out", &out_arg]);
    assert_eq!(code, 2);
    assert!(stderr.contains("--spec"), "{stderr}");
}

/// A job with boolean columns (`performance`'s `stable`): the report reads them as text
/// `true` / `false`, and its default metric is the job's first floating-point outcome, equal
/// to the rows read back.
#[test]
fn a_performance_campaign_reports_its_booleans_as_text_and_its_first_outcome_as_the_metric() {
    let spec = r#"{
      "job": "performance",
      "fixed": { "kp": 1.5, "kv": 3.0, "order": 1 },
      "axes": { "graph": { "topologies": { "vehicles": 3, "informed": 1 } }, "tau": [0.05, 0.2] }
    }"#;
    let out = super::fresh_dir("report-performance");
    let request = CampaignRequest::new(CampaignSpec::from_json_str(spec, Path::new(".")).unwrap(), out.clone(), Some(2)).unwrap();
    campaign(&request, &quiet).unwrap();
    let r = report(&out, ReportOptions::default()).unwrap();
    let stable = r.columns.iter().find(|c| c.name == "stable").expect("the stable column");
    assert_eq!(stable.kind, ColumnKind::Text);
    let rows = read_rows(&out);
    let metric = r.metric.clone().expect("a default metric");
    assert!(rows.iter().all(|row| row.contains_key(&metric)), "{metric} is a column of every row");
    // Never an input, not even one the spec left to the job's default (effort_weight here):
    // the performance job's inputs as docs/campaigns.md lists them.
    assert!(!["kp", "kv", "tau", "effort_weight", "order"].contains(&metric.as_str()), "{metric} is an input");
    assert!(r.inputs.iter().any(|i| i == "effort_weight"), "{:?}", r.inputs);
    let values: Vec<f64> = rows.iter().filter_map(|row| numeric(&row[&metric])).collect();
    assert!(!values.is_empty() && rows.iter().all(|row| row["stable"] == Field::Bool(true)), "{rows:?}");
    let summary = r.columns.iter().find(|c| c.name == metric).unwrap();
    let (lo, hi) = values.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    assert_eq!((summary.min, summary.max), (Some(lo), Some(hi)), "{metric}");
}
