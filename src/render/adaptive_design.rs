use std::fmt::Write;

use super::Render;
use crate::app::adaptive_design::{DesignedBound, UltimateBoundDesignOutcome};

fn line(out: &mut String, label: &str, d: &DesignedBound) {
    let g = &d.gains;
    let bound = d.ultimate_bound.as_ref().map_or("none".to_string(), |b| format!("{:.4} m, {:.4} m/s", b.position_m, b.velocity_m_s));
    let _ = writeln!(
        out,
        "  {label:<9} Kp = {:.4}, Kv = {:.4}, r = {:.4}, rho1 = {:.4}, rho2 = {:.4}: certified bound {bound}{}",
        g.kp,
        g.kv,
        g.r.unwrap_or(f64::NAN),
        g.rho1.unwrap_or(f64::NAN),
        g.rho2.unwrap_or(f64::NAN),
        if d.certified { "" } else { " (NOT certified)" }
    );
}

impl Render for UltimateBoundDesignOutcome {
    fn human(&self) -> String {
        let mut out = String::new();
        let verdict = if self.certified { "CERTIFIED" } else { "NOT CERTIFIED" };
        let _ = writeln!(
            out,
            "Design for the smallest certified ultimate bound of the adaptive loop at tau = {}: {verdict}",
            crate::report::number(self.tau)
        );
        line(&mut out, "designed", &self.designed);
        line(&mut out, "paper", &self.paper);
        if let Some(v) = &self.validation {
            let e = v.ultimate_position_bound.map_or("none (diverged)".to_string(), |e| format!("{e:.4} m"));
            let _ = writeln!(out, "  simulated ultimate error of the designed gains (default scenario): {e}");
        }
        for s in &self.search {
            let b = &s.report.best;
            let _ = writeln!(
                out,
                "  stage {:<10}: best ({:.4}, {:.4}) screened bound {}, {} evaluations, {:.1} s",
                s.over,
                b.kp,
                b.kv,
                b.value.map_or("none".to_string(), |v| format!("{:.4} m", -v)),
                s.report.evaluations,
                s.report.search_seconds
            );
        }
        let rs: Vec<String> =
            self.r_values.iter().map(|(r, v)| format!("r = {r}: {}", v.map_or("none".to_string(), |v| format!("{v:.4} m")))).collect();
        let _ = writeln!(out, "  stage r         : {}", rs.join(", "));
        let _ = writeln!(out, "  {} screen solves, {:.1} s in all", self.screen_solves, self.seconds);
        for note in &self.notes {
            let _ = writeln!(out, "  note: {note}");
        }
        out
    }
}
