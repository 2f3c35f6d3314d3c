//! `uuvlmi campaign report DIR [--out FIG_DIR] [--json] [--worst K] [--by COLUMN] ...`: a
//! campaign's results folder read back, summarized, its worst rows and its figures
//! ([`uuvlmi::app::campaign::report_campaign`] documents the defaults; docs/campaigns.md).
//!
//! Exit 0 when the report was made, 2 on errors (no part file, a part that does not read, a
//! column that does not exist or is not numeric where a number is needed).

use std::path::PathBuf;

use uuvlmi::app::campaign::{report_campaign, CampaignReportRequest, RankOrder, ReportOptions, DEFAULT_WORST};
use uuvlmi::app::AppError;

use super::Outcome;

const LONG_ABOUT: &str = "\
Reads every complete part file (DIR/part-*.parquet, never a temporary file) of a campaign's
results folder, whatever columns its job wrote, and reports: rows by `status`; for each numeric
column min / median / max and nulls (over its finite values); the worst rows by a column; and,
with --out, figures as SVG (docs/campaigns.md#campaign-report).

The metric (the worst rows' column, the figures' colour, the CDF's column) is --metric, else
--by, else the first floating-point column that is not an input of the campaign (a key of
`fixed` or `axes` in DIR/campaign.json) and not `seconds`: for the margin job, max_tau_exact.
The worst rows are the smallest values first (--largest: the largest); rows without a finite
value are not ranked.

Figures (each drawn under a temporary name, then renamed; the report names them, and says why
one was skipped):
  atlas-METRIC.svg          one cell per graph and informed set (the `adjacency` and `informed`
                            columns), the graph drawn, coloured by the metric's median
  heat-map-X-Y-METRIC.svg   the metric's median over two numeric axes: --axes X,Y, else the
                            first two swept inputs (keys of `axes`) with two values or more
  cdf-COLUMN.svg            the empirical CDF of --cdf (default: the metric)";

const EXIT: &str = "\
Exit codes:
  0  the report was made
  2  no part file in DIR, a part that does not read, a column asked for that does not exist
     (the error lists those that do) or that is not numeric, a figure that cannot be written";

#[derive(Debug, clap::Args)]
#[command(about = "Summary, worst rows and figures (atlas, heat map, CDF) of a campaign's results folder", long_about = LONG_ABOUT, after_help = EXIT)]
pub(crate) struct Args {
    /// The results folder (`uuvlmi campaign --out DIR`).
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
    /// Write the figures into FIG_DIR (created if missing); without it, no figures.
    #[arg(long, value_name = "FIG_DIR")]
    pub out: Option<PathBuf>,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// List the K worst rows (0: none).
    #[arg(long, value_name = "K", default_value_t = DEFAULT_WORST)]
    pub worst: usize,
    /// Rank the worst rows by COLUMN (default: the metric).
    #[arg(long, value_name = "COLUMN")]
    pub by: Option<String>,
    /// The worst rows are the largest values (errors, times), not the smallest (margins).
    #[arg(long)]
    pub largest: bool,
    /// Colour the atlas and the heat map by COLUMN (default: --by, else the rule above).
    #[arg(long, value_name = "COLUMN")]
    pub metric: Option<String>,
    /// The CDF's column (default: the metric).
    #[arg(long, value_name = "COLUMN")]
    pub cdf: Option<String>,
    /// The heat map's two axes, x then y (default: the first two swept numeric inputs).
    #[arg(long, value_name = "X,Y", value_delimiter = ',')]
    pub axes: Option<Vec<String>>,
}

/// A request error as the command line spells it: the results folder is DIR, the figures'
/// folder --out, the rest their flags.
fn report_error(e: AppError) -> anyhow::Error {
    match e {
        AppError::Invalid { field, message } if field == "dir" => anyhow::anyhow!("DIR: {message}"),
        AppError::Invalid { field, message } if field == "figures" => anyhow::anyhow!("--out: {message}"),
        other => super::flag_error(other),
    }
}

pub(crate) fn run(args: &Args) -> anyhow::Result<Outcome> {
    let axes = match args.axes.as_deref() {
        Some([x, y]) => Some((x.clone(), y.clone())),
        Some(other) => anyhow::bail!("--axes: two column names X,Y, got {}", other.len()),
        None => None,
    };
    let options = ReportOptions {
        figures: args.out.clone(),
        worst: Some(args.worst),
        by: args.by.clone(),
        order: if args.largest { RankOrder::Largest } else { RankOrder::Smallest },
        metric: args.metric.clone(),
        cdf: args.cdf.clone(),
        axes,
    };
    let request = CampaignReportRequest::new(args.dir.clone(), options).map_err(report_error)?;
    let report = report_campaign(&request).map_err(report_error)?;
    super::emit(&report, args.json)?;
    Ok(Outcome::Ok)
}
