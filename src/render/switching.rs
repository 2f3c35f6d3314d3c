use std::fmt::Write;

use super::Render;
use crate::app::switching::SwitchingOutcome;

impl Render for SwitchingOutcome {
    fn human(&self) -> String {
        let mut s = format!("Switching among {} graphs, n = {}, Kp = {}, Kv = {}\n", self.graphs.len(), self.n, self.kp, self.kv);
        for (name, exact) in self.graphs.iter().zip(&self.max_tau.exact) {
            let _ = writeln!(s, "  {name:<20} exact margin {}", exact.map_or("inf".to_string(), |e| format!("{e:.6}")));
        }
        let sw = &self.max_tau.switching.certified;
        let rate = sw.mu.map_or("any rate".to_string(), |mu| format!("|tau'| <= {mu}"));
        let _ = writeln!(s, "One functional for every graph, delay in [{}, tau_max], {rate}:", sw.tau_min);
        if let Some(note) = &self.details.note {
            let _ = writeln!(s, "  {note}");
        }
        for (i, m) in self.details.orders.iter().enumerate() {
            let solves = self.details.solves.get(i).copied().unwrap_or(m.tested.len());
            let ratio = m
                .certified
                .zip(self.max_tau.exact_min)
                .map_or(String::new(), |(h, e)| format!(" ({:.6} of the smallest exact margin)", h / e));
            let value = m.certified.map_or("none".to_string(), |h| format!("{h:.6}"));
            let tests = m.tested.len();
            let _ =
                writeln!(s, "  order {}: tau_max = {value}{ratio}, {tests} decisive tests, {solves} solves, {:.2} s", m.order, m.seconds);
        }
        let _ = writeln!(s, "  conditions kept: {} (of every member's derivative conditions)", self.details.conditions_kept);
        let _ = writeln!(s, "  covers: {}", self.details.covers);
        if let Some(f) = &self.max_tau.switching.falsification {
            s.push_str(&falsification_lines(f));
        }
        if let Some(d) = &self.dwell_time {
            s.push_str(&dwell_lines(d));
        }
        s
    }
}

fn falsification_lines(f: &crate::app::switching::FalsificationReport) -> String {
    let mut s = String::new();
    if let Some(note) = &f.note {
        let _ = writeln!(s, "Falsification: {note}");
    }
    if let Some(g) = &f.gap {
        let a = &g.at_certified;
        let _ = writeln!(s, "Falsification ({}): {}; largest growth {:.3e} 1/s at tau = {:.6}", f.signals, g.verdict, a.max_growth, a.tau);
        let _ = match (g.smallest_counterexample, &g.counterexample) {
            (Some(t), Some(c)) => writeln!(
                s,
                "  smallest delay with a growing signal: {t:.6} (certified {:.6}; growth {:.3e} 1/s, {} switches, members {:?})",
                g.certified, c.max_growth, c.worst.switches, c.worst.members
            ),
            _ => writeln!(s, "  no growing signal found up to tau = {:.6} ({} delays tried)", g.ceiling, g.steps),
        };
    }
    s
}

fn dwell_lines(d: &crate::app::switching::DwellReport) -> String {
    let mut s = String::new();
    if let Some(note) = &d.note {
        let _ = writeln!(s, "Average dwell time: {note}");
    }
    if let Some(search) = &d.search {
        let best = search.best.as_ref().and_then(|b| b.dwell_time.map(|t| (t, b.alpha, b.mu.unwrap_or(f64::NAN))));
        let _ = match best {
            Some((t, alpha, mu)) => writeln!(
                s,
                "Average dwell time at tau = {}: certified for every tau_a > {t:.6} s (order {}, alpha = {alpha:.4}, mu = {mu:.4}; smallest exact decay rate {:.4})",
                crate::report::number(search.tau), search.order, search.alpha_max
            ),
            None => writeln!(s, "Average dwell time at tau = {}: nothing certified up to mu = 1e4 (order {})", crate::report::number(search.tau), search.order),
        };
        let _ = writeln!(s, "  covers: {}", d.covers);
    }
    s
}

impl Render for crate::app::switching_design::SwitchingDesignOutcome {
    fn human(&self) -> String {
        let source = self.graph_set.as_deref().unwrap_or("the set");
        let mut s = format!(
            "Design for {source} ({} graphs, n = {}), one functional for every graph ({}), required tau = {}\n",
            self.graphs.len(),
            self.n,
            self.criterion,
            crate::report::number(self.tau)
        );
        s.push_str(&super::design::search_line(
            &self.search,
            "screened by the smallest exact margin, then a compass search on the switching delay",
        ));
        if let Some(g) = &self.gains {
            let _ = writeln!(s, "  designed: Kp = {:.6}, Kv = {:.6} (switching tau* = {})", g.kp, g.kv, super::opt6(self.tau_star));
        }
        if let Some(m) = &self.max_tau {
            for (name, exact) in self.graphs.iter().zip(&m.exact) {
                let _ = writeln!(s, "  {name:<20} exact margin {}", exact.map_or("inf".to_string(), |e| format!("{e:.6}")));
            }
            let orders: Vec<String> =
                m.switching.certified.by_order.iter().enumerate().map(|(k, v)| format!("order {k}: {}", super::opt6(*v))).collect();
            let _ = writeln!(s, "  switching delay certified at the designed gains: {}", orders.join(", "));
        }
        if let Some(a) = &self.at_tau {
            let _ = writeln!(
                s,
                "  at tau = {}: {} (verdict {}, margin {})",
                crate::report::number(a.tau),
                if a.certified { "CERTIFIED" } else { "not certified" },
                a.verdict,
                a.margin
            );
        }
        for n in &self.notes {
            let _ = writeln!(s, "  {n}");
        }
        s
    }
}
