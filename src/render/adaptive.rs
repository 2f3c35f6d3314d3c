use std::fmt::Write;

use super::Render;
use crate::app::adaptive::AdaptiveReport;

impl Render for AdaptiveReport {
    fn human(&self) -> String {
        let mut out = String::new();
        let verdict = if self.certified { "CERTIFIED" } else { "NOT CERTIFIED" };
        let law = &self.update_law;
        let _ = writeln!(
            out,
            "Adaptive loop (53), order-{} robust functional, at tau = {}: {verdict}\n  Kp = {}, Kv = {}, r = {}, rho1 = {}, rho2 = {}, p12 = {:.6}, p22 = {:.6}",
            self.order, self.tau, self.kp, self.kv, law.r, law.rho1, law.rho2, law.p12, law.p22
        );
        let _ = writeln!(out, "  axis  phi box vertices  sup|a0| [m/s^2]  sup|v0| [m/s]  sup|delta|  stable  worst margin  bound alpha");
        for a in &self.axes {
            let t = &a.target;
            let alpha = match &a.bound {
                Some(b) => format!("{:.4}", b.alpha),
                None if a.stability.certified && t.inputs.is_zero() => "- (no input: bound 0)".to_string(),
                None => "none".to_string(),
            };
            let _ = writeln!(
                out,
                "  {:<4}  {:>16}  {:>15.6}  {:>13.6}  {:>10.6}  {:<6}  {:>12.4e}  {alpha}",
                t.axis,
                a.stability.vertices,
                t.inputs.a_max,
                t.v_max,
                t.inputs.delta_max,
                if a.stability.certified { "yes" } else { "NO" },
                a.stability.worst_margin
            );
        }
        match &self.ultimate_bound {
            Some(b) => {
                let _ = writeln!(
                    out,
                    "  certified ultimate bound: lim sup |e_p,i| <= {:.4} m, lim sup |e_v,i| <= {:.4} m/s",
                    b.position_m, b.velocity_m_s
                );
                for (i, (p, v)) in b.per_vehicle_position_m.iter().zip(&b.per_vehicle_velocity_m_s).enumerate() {
                    let _ = writeln!(out, "    vehicle {}: {:.4} m, {:.4} m/s", i + 1, p, v);
                }
            }
            None => {
                let _ = writeln!(out, "  certified ultimate bound: none");
            }
        }
        let failing: Vec<_> = self.conditions.iter().filter(|c| !c.satisfied).collect();
        for c in failing {
            let _ = writeln!(out, "  VIOLATED {}: max eigenvalue {:.6e} (requested margin {:.1e})", c.name, c.max_eig, c.requested_margin);
        }
        let _ = writeln!(out, "  target: {}", self.target_source);
        let _ = writeln!(out, "  covers: {}", self.covers);
        for note in &self.notes {
            let _ = writeln!(out, "  note: {note}");
        }
        out
    }
}
