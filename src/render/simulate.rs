use std::fmt::Write;

use super::Render;
use crate::app::simulate::SimulationOutcome;
use crate::sim::Law;

impl Render for SimulationOutcome {
    fn human(&self) -> String {
        let s = &self.summary;
        let mut out = String::new();
        let law = match s.law {
            Law::Theorem1 => "Theorem 1",
            Law::Theorem2 => "Theorem 2",
        };
        let _ = writeln!(
            out,
            "{law} law, estimator {:?}, tau = {} s, {} s at dt = {} s ({} steps, {} vehicles)",
            s.estimator,
            crate::report::number(s.tau),
            s.duration,
            s.dt,
            s.steps,
            s.vehicles.len()
        );
        if let Some(d) = &s.delay {
            let r = &d.realized;
            let _ = writeln!(
                out,
                "delay profile {}: realized in [{}, {}] s, max rate {:.4}, {} jumps (largest {} s)",
                d.profile.kind(),
                r.min,
                r.max,
                r.max_rate,
                r.jumps,
                r.largest_jump
            );
            if let Some(p) = &r.packets {
                let _ = writeln!(out, "packets: {} sent, {} lost, at most {} lost in a row", p.sent, p.lost, p.longest_loss_run);
            }
        }
        if let Some(t) = &s.topology {
            let sequence = if t.sequence.len() <= 20 { format!(", sequence {:?}", t.sequence) } else { String::new() };
            let _ = writeln!(out, "topology: {} graphs, {} switches{sequence}", t.graphs, t.switch_times.len());
        }
        let _ = writeln!(
            out,
            "{:>5}  {:>12} {:>12} {:>12}  {:>12} {:>12} {:>12}",
            "UUV", "peak |e_p|", "final |e_p|", "ult. |e_p|", "peak |e_v|", "final |e_v|", "ult. |e_v|"
        );
        let opt = |x: Option<f64>| x.map_or("-".to_string(), |x| format!("{x:.4e}"));
        for v in &s.vehicles {
            let _ = writeln!(
                out,
                "{:>5}  {:>12.4e} {:>12.4e} {:>12}  {:>12.4e} {:>12.4e} {:>12}",
                v.index + 1,
                v.peak_position_error,
                v.final_position_error,
                opt(v.ultimate_position_bound),
                v.peak_velocity_error,
                v.final_velocity_error,
                opt(v.ultimate_velocity_bound)
            );
        }
        let _ = writeln!(out, "verdict: {} — {}", s.verdict.as_str(), s.reason);
        if let Some(c) = &self.certified_bound {
            let verdict = if c.certified { "certified" } else { "NOT certified" };
            let _ = writeln!(out, "adaptive loop (order-{} robust functional): {verdict}", c.order);
            match &c.position_m {
                Some(bounds) => {
                    for (i, (b, m)) in bounds.iter().zip(&c.measured_m).enumerate() {
                        let m = m.map_or("-".to_string(), |m| format!("{m:.4}"));
                        let _ = writeln!(out, "  UUV{}: certified ultimate |e_p| <= {b:.4} m, measured {m} m", i + 1);
                    }
                }
                None => {
                    let _ = writeln!(out, "  no certified ultimate bound");
                }
            }
            if !c.covers_run {
                let _ = writeln!(out, "  the certificate does not cover this run's loop (see notes)");
            }
            for note in &c.notes {
                let _ = writeln!(out, "  note: {note}");
            }
        }
        for f in &self.written {
            let _ = writeln!(out, "wrote {}", f.display());
        }
        out
    }
}
