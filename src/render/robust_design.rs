use std::fmt::Write;

use super::{indent, Render};
use crate::app::robust_design::{RobustCandidate, RobustDesignOutcome};

fn candidate(c: &RobustCandidate) -> String {
    let g = &c.gains;
    let verdict = match (c.ultimate_position_m, c.failed) {
        (Some(p), _) => format!("certified, lim sup |e_p| <= {p:.4} m"),
        (None, Some(f)) => format!("NOT certified ({f})"),
        (None, None) => "NOT certified".to_string(),
    };
    format!("Kp = {:.4}, Kv = {:.4}: {verdict}", g.kp, g.kv)
}

impl Render for RobustDesignOutcome {
    fn human(&self) -> String {
        let mut out = String::new();
        let verdict = if self.certified() { "CERTIFIED" } else { "NOT CERTIFIED" };
        let c = &self.certificate;
        let _ = writeln!(out, "Design for the real vehicle (objective robust) at tau = {}: {verdict}", crate::report::number(c.tau));
        match &self.gains {
            Some(g) => {
                let _ = writeln!(out, "  designed  Kp = {:.4}, Kv = {:.4} (update law and cancellation of the scenario)", g.kp, g.kv);
            }
            None => {
                let _ = writeln!(out, "  no gains of the box certified");
            }
        }
        let _ = writeln!(out, "  reference (the scenario's gains) {}", candidate(&self.reference));
        let s = &self.search;
        let refused: Vec<String> = self.failures.iter().map(|(k, v)| format!("{v} {k}")).collect();
        let _ = writeln!(
            out,
            "  search: {} evaluations, {} of {} grid points certified, {:.1} s; refused: {}",
            s.evaluations,
            s.grid_certified,
            s.grid_points_per_axis * s.grid_points_per_axis,
            s.search_seconds,
            if refused.is_empty() { "none".to_string() } else { refused.join(", ") }
        );
        out.push_str(&indent(&c.human()));
        for n in &self.notes {
            let _ = writeln!(out, "  note: {n}");
        }
        let _ = writeln!(out, "  {:.1} s in all", self.design_seconds);
        out
    }
}
