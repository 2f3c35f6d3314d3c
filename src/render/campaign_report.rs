//! The campaign report (`uuvlmi campaign report`): counts by status, the column table, the
//! worst rows, the figures written and skipped. Its JSON is the outcome's `Serialize`.

use std::fmt::Write;

use super::Render;
use crate::app::campaign::{CampaignReport, ColumnKind, FigureKind, ReportCell, WorstRows};

/// Columns of the worst rows left out of the human table (the JSON has every column): the
/// key, the timing, the error (ranked rows have a value, so rarely one). Columns null in every
/// listed row are left out too.
const NOT_SHOWN: [&str; 3] = ["key", "seconds", "error"];

/// A listed cell wider than this leaves its column out of the human table (`adjacency`).
const WIDEST_SHOWN: usize = 32;

fn number(x: Option<f64>) -> String {
    x.map_or_else(|| "-".to_string(), crate::campaign::short)
}

fn cell_text(cell: &ReportCell) -> String {
    match cell {
        ReportCell::Null => "null".to_string(),
        ReportCell::Number(x) => crate::campaign::short(*x),
        ReportCell::Integer(i) => i.to_string(),
        ReportCell::Text(t) => t.clone(),
    }
}

/// Rows of text as left-aligned columns, two spaces apart, each line indented by `indent`.
fn table(rows: &[Vec<String>], indent: &str) -> String {
    let widths: Vec<usize> = (0..rows.first().map_or(0, Vec::len))
        .map(|c| rows.iter().map(|r| r.get(c).map_or(0, |t| t.chars().count())).max().unwrap_or(0))
        .collect();
    let mut s = String::new();
    for row in rows {
        let line: Vec<String> = row.iter().zip(&widths).map(|(t, w)| format!("{t:<w$}")).collect();
        let _ = writeln!(s, "{indent}{}", line.join("  ").trim_end());
    }
    s
}

fn worst_lines(w: &WorstRows) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Worst {} rows by {} ({} first; {} ranked, {} without a value not ranked):",
        w.rows.len(),
        w.by,
        w.order,
        w.ranked,
        w.unranked
    );
    let texts: Vec<Vec<String>> = w.rows.iter().map(|r| r.iter().map(cell_text).collect()).collect();
    let shown: Vec<usize> = (0..w.columns.len())
        .filter(|&c| {
            let name = w.columns[c].as_str();
            let all_null = w.rows.iter().all(|r| r[c] == ReportCell::Null);
            name == w.by || (!NOT_SHOWN.contains(&name) && !all_null && texts.iter().all(|r| r[c].chars().count() <= WIDEST_SHOWN))
        })
        .collect();
    let mut rows = vec![shown.iter().map(|&c| w.columns[c].clone()).collect::<Vec<_>>()];
    rows.extend(texts.iter().map(|r| shown.iter().map(|&c| r[c].clone()).collect()));
    s += &table(&rows, "  ");
    let hidden: Vec<&str> = (0..w.columns.len()).filter(|c| !shown.contains(c)).map(|c| w.columns[c].as_str()).collect();
    if !hidden.is_empty() {
        let _ = writeln!(s, "  (not shown: {}; --json lists every column)", hidden.join(", "));
    }
    s
}

impl Render for CampaignReport {
    fn human(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "Campaign report: {} ({} rows, {} part file{})",
            self.dir,
            self.rows,
            self.parts.len(),
            if self.parts.len() == 1 { "" } else { "s" }
        );
        if !self.statuses.is_empty() {
            let counts: Vec<String> = self.statuses.iter().map(|(k, n)| format!("{k} {n}")).collect();
            let _ = writeln!(s, "  status: {}", counts.join(", "));
        }
        let _ = writeln!(s, "  metric: {}", self.metric.as_deref().unwrap_or("none (no floating-point outcome column)"));
        let _ = writeln!(s, "Numeric columns (over finite values):");
        let mut rows = vec![["column", "kind", "values", "nulls", "min", "median", "max"].map(String::from).to_vec()];
        for c in self.columns.iter().filter(|c| c.kind != ColumnKind::Text) {
            rows.push(vec![
                c.name.clone(),
                c.kind.to_string(),
                c.values.to_string(),
                c.nulls.to_string(),
                number(c.min),
                number(c.median),
                number(c.max),
            ]);
        }
        s += &table(&rows, "  ");
        let texts: Vec<String> = self
            .columns
            .iter()
            .filter(|c| c.kind == ColumnKind::Text)
            .map(|c| format!("{} ({} distinct, {} null)", c.name, c.distinct.unwrap_or(0), c.nulls))
            .collect();
        if !texts.is_empty() {
            let _ = writeln!(s, "Text columns: {}", texts.join(", "));
        }
        if let Some(w) = &self.worst {
            s += &worst_lines(w);
        }
        let _ = writeln!(s, "Figures:");
        for f in &self.figures {
            let axes = if f.axes.is_empty() { String::new() } else { format!(" over {}", f.axes.join(" x ")) };
            let what = if f.kind == FigureKind::Cdf { "values" } else { "cells" };
            let _ = writeln!(s, "  {:<9} {} ({}{axes}, {} {what})", f.kind.to_string(), f.path, f.column, f.cells);
        }
        for k in &self.skipped {
            let _ = writeln!(s, "  {:<9} skipped: {}", k.kind.to_string(), k.reason);
        }
        for note in &self.notes {
            let _ = writeln!(s, "Note: {note}");
        }
        s
    }
}
