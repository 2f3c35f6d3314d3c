use std::fmt::Write;

use super::Render;
use crate::app::margin::{Bounds, MarginOutcome, Method};

/// The table of delay bounds: one row per method (max τ, ratio to the exact margin, status),
/// then the notes (also part of `design`'s report).
pub(crate) fn bounds_table(bounds: &Bounds) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "  {:<16} {:>14} {:>10}  status", "method", "max tau [s]", "/ exact");
    for r in &bounds.rows {
        let tau = match r.max_tau {
            Some(t) => format!("{t:.6}"),
            None if r.stable_for_all_delays => "inf".into(),
            None => "none".into(),
        };
        let ratio = match (r.method, r.ratio) {
            (m, _) if m == Method::Exact.name() => if r.max_tau.is_some() { "1" } else { "-" }.to_string(),
            (_, Some(q)) => format!("{q:.6}"),
            (_, None) => "-".into(),
        };
        let _ = writeln!(s, "  {:<16} {:>14} {:>10}  {}", r.method, tau, ratio, r.status);
    }
    for r in &bounds.rows {
        for note in &r.notes {
            let _ = writeln!(s, "  {}: {note}", r.method);
        }
    }
    for k in &bounds.skipped {
        let _ = writeln!(s, "  {}: skipped (default methods): {}", k.method, k.reason);
    }
    for c in &bounds.contradictions {
        let _ = writeln!(s, "  {c}");
    }
    s
}

impl Render for MarginOutcome {
    fn human(&self) -> String {
        let ki = self.ki.map_or(String::new(), |ki| format!(", Ki = {ki} (integral action)"));
        let mut s =
            format!("Largest tolerable delay, n = {}, Kp = {}, Kv = {}{ki}\n{}", self.n, self.kp, self.kv, bounds_table(&self.bounds));
        if let Some(f) = &self.bounds.details.falsification {
            s.push_str(&super::falsification_lines(f));
        }
        s
    }
}
