use std::fmt::Write;

use super::Render;
use crate::app::envelope::EnvelopeOutcome;

impl Render for EnvelopeOutcome {
    fn human(&self) -> String {
        let mut out = String::new();
        let c = &self.certificate;
        let verdict = if c.certified { "CERTIFIED" } else { "NOT CERTIFIED" };
        let a = &self.assumptions;
        let ki = self.ki.map_or(String::new(), |k| format!(", Ki = {k}"));
        let d = &a.delay;
        let at = match d.deviation > 0.0 {
            false => format!("tau = {}", self.tau),
            true => format!("tau(t) in [{}, {}] ({})", crate::report::number(d.tau_min), crate::report::number(d.tau_max), d.kind),
        };
        let _ = writeln!(out, "Operating envelope ({}) at {at}: {verdict}  (Kp = {}, Kv = {}{ki})", self.criterion, self.kp, self.kv);
        if d.deviation > 0.0 {
            let _ = writeln!(
                out,
                "  delay: the functional's h = {} s, |tau(t) - h| <= {} s, the difference a bounded input (the update law's tau = {} s)",
                crate::report::number(d.reference),
                crate::report::number(d.deviation),
                crate::report::number(d.law_tau)
            );
        }
        let box_words = if a.uncertainty.is_empty() {
            "the model exact".to_string()
        } else {
            a.uncertainty.iter().map(|(k, v)| format!("{k} ±{:.0}%", v * 100.0)).collect::<Vec<_>>().join(", ")
        };
        let _ = writeln!(
            out,
            "  assumes: {box_words}; {}; target speed up to {:.3} m/s; thrust limits from {}",
            crate::app::envelope::current_words(a.current_max, a.current_rate_max),
            a.target_speed_m_s,
            a.thrust_source
        );
        if let (Some(f), Some(r)) = (&c.failed, &c.reason) {
            let _ = writeln!(out, "  fails: {} — {r}", f.name());
        }
        if let Some(r) = &c.residual {
            let _ = writeln!(
                out,
                "  residual inside the envelope: |accel| <= {:.4} m/s^2, |yaw accel| <= {:.4} rad/s^2",
                r.translational, r.yaw
            );
        }
        if let Some(e) = &c.envelope {
            let _ = writeln!(
                out,
                "  envelope from initial errors {:.3} m, {:.3} m/s: speed <= {:.3} m/s, yaw rate <= {:.4} rad/s, commanded accel <= {:.3} m/s^2, position error <= {:.3} m",
                e.initial_position_error_m, e.initial_velocity_error_m_s, e.velocity_max_m_s, e.yaw_rate_max_rad_s, e.accel_max_m_s2, e.position_error_max_m
            );
            let t = &e.thrust_max;
            let limit =
                a.thrust_limit.map_or("no limit stated".to_string(), |l| format!("limits {} N, {} N, {} N m", l.surge, l.sway, l.yaw));
            let _ = writeln!(out, "  commanded thrust <= {:.2} N surge, {:.2} N sway, {:.3} N m yaw ({limit})", t.surge, t.sway, t.yaw);
            if let Some(j) = e.jitter_max {
                let _ = writeln!(out, "  delayed channels' jitter |y(t - tau(t)) - y(t - h)| <= {j:.4}");
            }
        }
        if let Some(b) = &c.initial_ball {
            let _ = writeln!(
                out,
                "  also from any initial errors with |E_p| <= {:.4} m (at the target's velocity) or |E_v| <= {:.4} m/s (at its position), stacked over vehicles and axes",
                b.position_m, b.velocity_m_s
            );
        }
        if let Some(u) = &c.ultimate {
            let e = &u.envelope;
            let _ = writeln!(
                out,
                "  converges into: speed <= {:.3} m/s, yaw rate <= {:.4} rad/s, commanded accel <= {:.3} m/s^2, where the residual is <= {:.4} m/s^2 ({} iteration(s))",
                e.speed, e.yaw_rate, e.accel, u.residual.translational, u.iterations
            );
        }
        if let Some(u) = &c.ultimate_bound {
            let _ = writeln!(out, "  ultimate bound: lim sup |e_p| <= {:.4} m, lim sup |e_v| <= {:.4} m/s", u.position_m, u.velocity_m_s);
        }
        if let Some(sr) = &c.sector {
            let b = &sr.bound;
            let _ = writeln!(
                out,
                "  sector certificate: velocity slope of the residual in [{:.3} ± {:.3}] /s, residual at the target's velocity <= {:.4} m/s^2, V(0) = {:.3}, alpha = {:.4}, margin {:.0e}",
                b.centre, b.radius, sr.bounded_residual.translational, sr.initial_level, sr.set.alpha, sr.set.margin
            );
        }
        if let Some(why) = &c.sector_refusal {
            let _ = writeln!(out, "  sector certificate tried, refused: {why}");
        }
        let _ = writeln!(out, "  covers: {}", self.covers);
        let _ = writeln!(out, "  does not cover: {}", self.not_covered);
        let _ = writeln!(out, "  {} fixed-point iteration(s), {:.2} s", c.iterations, self.seconds);
        out
    }
}
