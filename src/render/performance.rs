use std::fmt::Write;

use super::{readable, Render};
use crate::app::performance::PerformanceOutcome;
use crate::app::system_performance::SystemPerformanceOutcome;

impl Render for PerformanceOutcome {
    fn human(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "Tracking performance of the nominal loop, n = {}, Kp = {}, Kv = {}, tau = {} s",
            self.n,
            self.kp,
            self.kv,
            crate::report::number(self.tau)
        );
        let d = &self.decay_rate;
        let _ = writeln!(s, "  decay rate       {}", rate_line(d.exact, d.resolution, d.resolved, self.stable, " 1/s"));
        match (d.certified, d.order) {
            (Some(c), Some(o)) => {
                let _ = writeln!(s, "  certified decay  {:>14} 1/s   (order {o}, {:.4} of exact)", readable(c), c / d.exact);
            }
            _ => {
                let _ = writeln!(s, "  certified decay            none");
            }
        }
        let g = &self.l2_gain;
        match (g.exact, g.peak_omega) {
            (Some(v), Some(w)) => {
                let _ = writeln!(s, "  L2 gain w -> [E_p; {} u] {:>10.6}   at omega = {:.6} rad/s", g.effort_weight, v, w);
            }
            _ if !d.resolved => {
                let _ = writeln!(s, "  L2 gain w -> [E_p; {} u]    not resolved (the decay rate is not)", g.effort_weight);
            }
            _ => {
                let _ = writeln!(s, "  L2 gain w -> [E_p; {} u]        inf   (unstable)", g.effort_weight);
            }
        }
        certified_gain_line(&mut s, (g.certified, g.order, g.exact), "       ");
        roots_and_notes(&mut s, &d.rightmost_roots, &self.notes);
        for c in &self.contradictions {
            let _ = writeln!(s, "  {c}");
        }
        s
    }
}

impl Render for SystemPerformanceOutcome {
    fn human(&self) -> String {
        let mut s = String::new();
        let source = self.source.as_deref().map_or(String::new(), |p| format!(" {p}"));
        let _ = writeln!(s, "Performance of the delay system{source}, n = {}, h = {}", self.n, self.tau);
        let d = &self.decay_rate;
        let _ = writeln!(s, "  decay rate       {}", rate_line(d.exact, d.resolution, d.resolved, self.stable, ""));
        match (d.certified, d.order) {
            (Some(c), Some(o)) => {
                let _ = writeln!(s, "  certified decay  {c:>14.6}   (order {o}, {:.4} of exact)", c / d.exact);
            }
            _ => {
                let _ = writeln!(s, "  certified decay            none");
            }
        }
        if let Some(g) = &self.l2_gain {
            let at = g.peak_omega.map_or("omega -> infinity (|D|)".to_string(), |w| format!("omega = {w:.6}"));
            match g.exact {
                Some(v) => {
                    let _ = writeln!(s, "  L2 gain w -> z   {v:>14.6}   at {at}");
                }
                None if d.resolved => {
                    let _ = writeln!(s, "  L2 gain w -> z              inf   (unstable)");
                }
                None => {
                    let _ = writeln!(s, "  L2 gain w -> z     not resolved (the decay rate is not)");
                }
            }
            certified_gain_line(&mut s, (g.certified, g.order, g.exact), "   ");
        }
        roots_and_notes(&mut s, &d.rightmost_roots, &self.notes);
        for c in &self.contradictions {
            let _ = writeln!(s, "  {c}");
        }
        s
    }
}

/// `certified L2 gain …` against the exact gain, or `none`; `gap` aligns it with its report.
fn certified_gain_line(s: &mut String, (certified, order, exact): (Option<f64>, Option<usize>, Option<f64>), gap: &str) {
    let _ = match (certified, order, exact) {
        (Some(c), Some(o), Some(e)) => writeln!(s, "  certified L2 gain {c:>13.6}{gap}(order {o}, {:.6} x exact)", c / e),
        _ => writeln!(s, "  certified L2 gain          none"),
    };
}

/// The rightmost roots with their residuals, then the notes.
fn roots_and_notes(s: &mut String, roots: &[crate::delay::CharacteristicRoot], notes: &[String]) {
    let _ = writeln!(s, "  rightmost roots:");
    for r in roots {
        let im = if r.im >= 0.0 { format!("+{}", readable(r.im)) } else { readable(r.im) };
        let on = if r.confirmed_on == "characteristic" { String::new() } else { format!(", on the {} form", r.confirmed_on) };
        let _ = writeln!(s, "    {:>14} {im:>14} j   (residual {:.1e}{on})", readable(r.re), r.residual);
    }
    for note in notes {
        let _ = writeln!(s, "  note: {note}");
    }
}

/// The decay rate and the verdict it supports; within its resolution of 0 it supports none, and
/// the verdict is the exact margin's (the notes say so).
fn rate_line(exact: f64, resolution: f64, resolved: bool, stable: bool, unit: &str) -> String {
    match resolved {
        true => format!("{:>14}{unit}   ({})", readable(exact), if stable { "stable" } else { "UNSTABLE" }),
        false => format!(
            "|rate| <= {}{unit}   (not resolved; {} by the exact margin's windows)",
            crate::report::number(resolution),
            if stable { "stable" } else { "not proved stable" }
        ),
    }
}
