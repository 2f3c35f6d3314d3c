use std::fmt::Write;

use super::Render;
use crate::report::CheckReport;

impl Render for CheckReport {
    fn human(&self) -> String {
        let mut out = String::new();
        let verdict = if self.certified { "CERTIFIED" } else { "NOT CERTIFIED" };
        let _ = writeln!(out, "{} at tau = {}: {verdict}", self.title, crate::report::number(self.tau));
        let _ = writeln!(out, "  condition        max eigenvalue   requested margin  status");
        for c in &self.conditions {
            let status = if c.satisfied { "ok" } else { "VIOLATED" };
            let _ = writeln!(out, "  {:<16} {:>14.6e}   {:>14.3e}  {status}   ({})", c.name, c.max_eig, c.requested_margin, c.description);
        }
        if let Some(s) = &self.solver {
            let _ = writeln!(out, "  solver: Clarabel {} in {} iterations, {:.3} s", s.status, s.iterations, s.solve_time_s);
        }
        if let Some(covers) = &self.covers {
            let _ = writeln!(out, "  covers: {covers}");
        }
        for note in &self.notes {
            let _ = writeln!(out, "  note: {note}");
        }
        out
    }
}
