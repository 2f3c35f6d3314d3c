//! The one renderer: every outcome of [`crate::app`] as the human report or as JSON. The CLI
//! prints what these return; nothing else formats an outcome.

mod adaptive;
mod adaptive_design;
mod campaign;
mod campaign_report;
mod check;
mod delay_system;
mod design;
mod envelope;
mod margin;
mod monte_carlo;
mod performance;
mod robust_design;
mod sdp;
mod simulate;
mod switching;

use std::fmt::Write;

use serde::Serialize;

/// An outcome with a human report (its JSON form is its `Serialize`).
pub trait Render: Serialize {
    /// The human-readable report, lines ending in `\n`.
    fn human(&self) -> String;
}

/// The `--json` form: one pretty-printed object and a newline, its first key `version` (the
/// software's, `VERSION`) before the outcome's own keys. Python's dictionaries are this text.
pub fn json<T: Serialize + ?Sized>(outcome: &T) -> Result<String, serde_json::Error> {
    Ok(serde_json::to_string_pretty(&Versioned { version: VERSION, outcome })? + "\n")
}

/// The version of uuvlmi that wrote a JSON outcome (its `version` key): the crate's.
pub(crate) const VERSION: &str = env!("CARGO_PKG_VERSION");

/// An outcome with the `version` key in front (every outcome is a JSON object, so its keys
/// flatten beside it).
#[derive(Serialize)]
struct Versioned<'a, T: Serialize + ?Sized> {
    version: &'static str,
    #[serde(flatten)]
    outcome: &'a T,
}

/// The human report or the JSON form.
pub fn render<T: Render + ?Sized>(outcome: &T, as_json: bool) -> Result<String, serde_json::Error> {
    if as_json {
        json(outcome)
    } else {
        Ok(outcome.human())
    }
}

/// Indents every line of `text` by two spaces (a report nested in another).
fn indent(text: &str) -> String {
    text.lines().map(|l| format!("  {l}\n")).collect()
}

/// `x` to 6 decimals when that shows it (0, or `10⁻³ ≤ |x| < 10⁷`), else in scientific
/// notation with 6 significant digits: a decay rate of 3.3e-7 is not `0.000000`.
pub(crate) fn readable(x: f64) -> String {
    if x == 0.0 || (1e-3..1e7).contains(&x.abs()) || !x.is_finite() {
        format!("{x:.6}")
    } else {
        format!("{x:.6e}")
    }
}

/// `x` to 6 decimals, or `none`.
fn opt6(x: Option<f64>) -> String {
    x.map_or("none".into(), |x| format!("{x:.6}"))
}

pub(crate) use margin::bounds_table;

/// The counterexample search beside the certificate.
pub(crate) fn falsification_lines(f: &crate::falsify::CertificateGap) -> String {
    let below = &f.at_certified;
    let mut s = format!(
        "Falsification ({} simulations of {} s each, growth threshold {:e} 1/s):\n  at tau_max = {:.6}: {} (largest fitted growth rate {:.3e} 1/s)\n",
        below.simulations,
        below.duration,
        below.growth_threshold,
        below.range.tau_max,
        if below.diverged { "DIVERGENCE FOUND, the certificate is contradicted" } else { "no divergence found" },
        below.max_growth
    );
    match (&f.smallest_counterexample, &f.counterexample) {
        (Some(t), Some(c)) => {
            let _ = writeln!(s, "  smallest tau_max with a growing profile: {t:.6} (growth {:.3e} 1/s, {:?})", c.max_growth, c.worst);
        }
        _ => {
            let _ = writeln!(s, "  no growing profile found up to tau_max = {:.6}", f.ceiling);
        }
    }
    s
}
