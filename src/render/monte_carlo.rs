use std::fmt::Write;

use super::Render;
use crate::app::monte_carlo::MonteCarloOutcome;

impl Render for MonteCarloOutcome {
    fn human(&self) -> String {
        let mut out = String::new();
        let box_words = if self.uncertainty.values().all(|b| *b <= 0.0) {
            "the model exact".to_string()
        } else {
            self.uncertainty
                .iter()
                .filter(|(_, b)| **b > 0.0)
                .map(|(k, v)| format!("{k} ±{:.0}%", v * 100.0))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let _ = write!(
            out,
            "Monte-Carlo over {} runs of {} (seed {}; {box_words}; {}; {} corner runs, {} at the largest current): {} diverged",
            self.runs,
            self.scenario,
            self.seed,
            crate::app::envelope::current_words(self.current_max, self.current_rate_max),
            self.corner_runs,
            self.direction_runs,
            self.diverged
        );
        if let Some(words) = match self.initial_states {
            crate::app::monte_carlo::InitialStates::Scenario => None,
            crate::app::monte_carlo::InitialStates::Boundary => Some("on the boundary of the certified set"),
            crate::app::monte_carlo::InitialStates::Region => Some("at the stated initial_errors"),
        } {
            let largest = |f: fn(&crate::app::monte_carlo::InitialDraw) -> f64| {
                self.rows.iter().filter_map(|r| r.initial.as_ref()).map(f).fold(0.0, f64::max)
            };
            let _ = write!(
                out,
                ", each from initial errors {words} (up to {:.3} m, {:.3} m/s)",
                largest(|d| d.position_error_m),
                largest(|d| d.velocity_error_m_s)
            );
        }
        match &self.ultimate_position_error {
            Some(d) => {
                let _ = write!(
                    out,
                    "; the ultimate position error of the other {} is {:.4} m at worst, {:.4} m at the 95th percentile, {:.4} m at the median",
                    d.count, d.worst_m, d.p95_m, d.median_m
                );
            }
            None => out.push_str("; no run reached the last 20 % of the horizon"),
        }
        let t = self.peak_thrust;
        let _ = write!(out, "; the peak thrust {} N surge, {} N sway, {} N m yaw", thrust(t[0]), thrust(t[1]), thrust(t[2]));
        let e = &self.envelope;
        match (e.ultimate_bound_m, e.runs_exceeding) {
            (Some(b), Some(x)) => {
                let _ = write!(out, ". The envelope certificate bounds it by {b:.4} m: {x} runs exceed it");
                if let (Some(k), Some(p), Some(v)) = (e.runs_outside_envelope, e.position_error_max_m, e.velocity_error_max_m_s) {
                    let _ = write!(
                        out,
                        "; {k} runs leave its envelope (position error {p:.3} m, velocity error {v:.3} m/s, the certified thrust per axis)"
                    );
                }
            }
            _ => {
                let _ = write!(out, ". The envelope certificate does not apply ({})", e.reason.as_deref().unwrap_or("not certified"));
            }
        }
        let _ = writeln!(out, " ({:.2} s).", self.seconds);
        out
    }
}

/// A thrust to two decimals, or in scientific notation when a diverged run makes it huge.
fn thrust(x: f64) -> String {
    if x.abs() < 1e6 {
        format!("{x:.2}")
    } else {
        format!("{x:.3e}")
    }
}
