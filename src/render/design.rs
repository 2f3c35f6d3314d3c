use std::fmt::Write;

use super::{bounds_table, indent, Render};
use crate::app::design::{DesignOutcome, SearchMode};
use crate::app::design_job::DesignJobOutcome;

impl Render for DesignOutcome {
    fn human(&self) -> String {
        let mut s = String::new();
        let source = self.graph.as_deref().unwrap_or("the graph");
        let _ = writeln!(
            s,
            "Design for {source} (n = {}), objective {}, criterion {}, requested tau = {}",
            self.n,
            self.objective.name(),
            self.criterion,
            crate::report::number(self.tau)
        );
        let r = &self.search;
        let how = match r.method {
            SearchMode::Screened => "screened by the exact margin (Nelder-Mead on it), then a compass search on the LKF delay",
            _ => "then Nelder-Mead",
        };
        s.push_str(&search_line(r, how));
        if let Some(c) = &r.constraints {
            let _ = writeln!(
                s,
                "  constraints: exact margin >= {} s ({} points kept it) and {} certifying every delay up to {} s: checked at {} ({} of {} certified)",
                c.exact_margin_at_least, c.keeps_margin, c.certified_by, c.certified_at, c.criterion_checked_at.name(), c.certified, c.criterion_checks
            );
            if let Some(b) = &c.uncertified_best {
                let _ = writeln!(
                    s,
                    "  (the best gains under the margin alone, Kp = {:.6}, Kv = {:.6}, are not certified: the search ran again with the certificate)",
                    b.kp, b.kv
                );
            }
        }
        if let Some(g) = &self.gains {
            let opt = |x: Option<f64>| x.map_or("-".to_string(), |x| format!("{x:.6}"));
            let _ = write!(s, "  designed: Kp = {:.6}, Kv = {:.6}", g.kp, g.kv);
            if g.k1.is_some() {
                let _ = write!(s, ", k1 = {}, k2 = {}, k3 = {}", opt(g.k1), opt(g.k2), opt(g.k3));
            }
            if g.r.is_some() {
                let _ = write!(s, ", r = {}, rho1 = {}, rho2 = {}", opt(g.r), opt(g.rho1), opt(g.rho2));
            }
            let _ = writeln!(s, " ({} = {})", self.value_name, opt(self.value));
        }
        if let Some(b) = &self.criterion_best {
            let _ = write!(s, "  designed: none (no gains in the box meet the search's constraints); {} reaches at best ", self.criterion);
            let _ = match (b.tau_star, b.kp, b.kv) {
                (Some(t), Some(kp), Some(kv)) => writeln!(s, "tau* = {t:.6} at Kp = {kp:.6}, Kv = {kv:.6} in the box"),
                _ if b.untried_grid_points > 0 => writeln!(
                    s,
                    "no certified delay at the grid points tried (largest exact margin first; {} more not tried)",
                    b.untried_grid_points
                ),
                _ => writeln!(s, "no certified delay in the box"),
            };
        }
        if let Some(c) = &self.certificate {
            s.push_str(&indent(&c.human()));
        }
        if self.gains.is_some() {
            let _ = writeln!(s, "  Delay bounds for the designed gains:");
            s.push_str(&bounds_table(&self.bounds));
        }
        if let Some(p) = &self.performance {
            let _ = writeln!(
                s,
                "  Performance of the designed gains at tau = {} (objective {}):",
                crate::report::number(self.tau),
                self.objective.name()
            );
            s.push_str(&indent(&p.human()));
        }
        if let Some(v) = &self.validation {
            let _ = writeln!(
                s,
                "  simulation (default scenario, tau = {}): {} - {}",
                crate::report::number(self.tau),
                v.scenario.verdict.as_str(),
                v.scenario.reason
            );
            if let Some(m) = &v.performance {
                s.push_str(&measured_lines(m));
            }
        }
        for n in &self.notes {
            let _ = writeln!(s, "  {n}");
        }
        s
    }
}

/// The search's line of a design report; `how` says what ran after the grid.
pub(super) fn search_line(r: &crate::app::design::SearchReport, how: &str) -> String {
    format!(
        "  search: {} evaluations in {:.2} s, {n}x{n} log grid over Kp in [{}, {}], Kv in [{}, {}], {how}\n",
        r.evaluations,
        r.search_seconds,
        crate::report::number(r.bounds.kp.0),
        crate::report::number(r.bounds.kp.1),
        crate::report::number(r.bounds.kv.0),
        crate::report::number(r.bounds.kv.1),
        n = r.grid_points_per_axis,
    )
}

/// The measured decay rate and gain beside the exact and certified ones.
fn measured_lines(m: &crate::app::measured::MeasuredPerformance) -> String {
    let opt = |x: Option<f64>| x.map_or("-".to_string(), |x| format!("{x:.6}"));
    let verdict = |ok: Option<bool>, what: &str| match ok {
        Some(true) => format!("consistent: {what} within {}", m.relative_tolerance),
        Some(false) => format!("INCONSISTENT: {what} fails by more than {}", m.relative_tolerance),
        None => "no certificate to compare".to_string(),
    };
    let d = &m.decay_rate;
    let mut s = format!(
        "  simulated nominal loop: decay rate {:.6} 1/s (exact {}, certified {}; {})\n",
        d.measured,
        opt(d.exact),
        opt(d.certified),
        verdict(d.consistent_with_certificate, "measured >= certified")
    );
    if let Some(g) = &m.l2_gain {
        s.push_str(&format!(
            "  simulated nominal loop: L2 gain {:.6} at the peak frequency (exact {}, certified {}; {})\n",
            g.measured,
            opt(g.exact),
            opt(g.certified),
            verdict(g.consistent_with_certificate, "measured <= certified")
        ));
    }
    s
}

/// The report of the search the job ran.
impl Render for DesignJobOutcome {
    fn human(&self) -> String {
        match self {
            DesignJobOutcome::Gains(o) => o.human(),
            DesignJobOutcome::UltimateBound(o) => o.human(),
            DesignJobOutcome::Robust(o) => o.human(),
        }
    }
}
