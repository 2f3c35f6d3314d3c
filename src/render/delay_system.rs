use std::fmt::Write;

use super::{opt6, Render};
use crate::app::delay_system::{DelaySystemOutcome, LmiData, SystemAtTau};
use crate::delay::{windows_text, DelayMargin, DelayMarginReport};
use crate::lkf::WindowReport;
use crate::lkf::{MaxDelay, UpperBracket};

impl Render for DelaySystemOutcome {
    fn human(&self) -> String {
        let mut s = exact_report(self.source.as_deref().unwrap_or("given matrices"), &self.exact);
        if !self.levels.is_empty() {
            s.push_str(&lkf_table(&self.levels, self.exact.max_tau()));
        }
        if let Some(windows) = &self.bessel_legendre_windows {
            s.push_str(&windows_table(windows));
        }
        if let Some(at) = &self.at_tau {
            s.push_str(&at_tau_table(at));
        }
        if !self.balancing.is_not_applicable() {
            s.push_str(&balancing_line(&self.balancing));
        }
        if let Some(tv) = &self.time_varying {
            s.push_str(&time_varying_table(tv, self.exact.max_tau()));
        }
        if let Some(f) = &self.falsification {
            s.push_str(&super::falsification_lines(f));
        }
        for c in &self.contradictions {
            let _ = writeln!(s, "{c}");
        }
        s
    }
}

/// The largest certified `τ2` per order for a time-varying delay.
pub(super) fn time_varying_table(tv: &crate::app::time_varying::TimeVaryingDetails, exact: Option<f64>) -> String {
    let r = &tv.report;
    let rate = r.rate.mu().map_or("any rate (jumps included)".to_string(), |mu| format!("|h'| <= {mu}"));
    let mut s = format!("Time-varying delay h(t) in [{}, tau_max], {rate}:\n", r.tau_min);
    if let Some(note) = &r.note {
        let _ = writeln!(s, "  {note}");
    }
    for m in &r.orders {
        let value = m.certified.map_or("none".to_string(), |h| format!("{h:.6}"));
        let ratio = m.certified.zip(exact).map_or(String::new(), |(h, e)| format!("  ({:.6} of the exact constant-delay margin)", h / e));
        let _ = writeln!(s, "  order {}: tau_max = {value}{ratio}, {} solves, {:.2} s", m.order, m.tested.len(), m.seconds);
    }
    s
}

fn exact_report(source: &str, report: &DelayMarginReport) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "Delay system x' = A x + Ad x(t-h), n = {} ({source})", report.dim);
    if report.stable_at_zero {
        let _ = writeln!(s, "At h = 0: stable (A + Ad is Hurwitz; rightmost root Re = {:.6})", report.abscissa_at_zero);
    } else if report.marginal_at_zero {
        let _ = writeln!(
            s,
            "At h = 0: NOT DECIDED (A + Ad has an eigenvalue within 1e-12, relative, of the imaginary axis; rightmost Re = {}): no stability claimed",
            crate::report::number(report.abscissa_at_zero)
        );
    } else {
        let _ = writeln!(
            s,
            "At h = 0: UNSTABLE ({} root(s) of A + Ad in the right half-plane; rightmost Re = {:.6})",
            report.unstable_roots_at_zero, report.abscissa_at_zero
        );
    }
    let _ = match report.margin {
        DelayMargin::Finite { tau, omega } => {
            writeln!(s, "Exact delay margin: h* = {tau:.9} (roots +/-j{omega:.9} reach the imaginary axis)")
        }
        DelayMargin::StableForAllDelays => {
            writeln!(s, "Exact delay margin: none, stable for every delay h >= 0 (no root ever reaches the imaginary axis)")
        }
        DelayMargin::UnstableAtZero => writeln!(s, "Exact delay margin: not defined (not proved stable at h = 0)"),
    };
    let _ = writeln!(s, "Stability windows: {}", windows_text(&report.stability_windows, 6));
    if let Some(h) = report.windows_horizon {
        let _ = writeln!(s, "  (windows established up to h = {h:.6} only)");
    }
    if !report.crossings.is_empty() {
        let _ = writeln!(s, "Imaginary-axis crossings (delays tau0 + k*period, k = 0, 1, ...):");
        let _ = writeln!(s, "  {:>14}  {:>14}  {:>14}  direction", "omega", "tau0", "period");
        for c in &report.crossings {
            let _ = writeln!(s, "  {:>14.9}  {:>14.9}  {:>14.9}  {}", c.omega, c.tau0, c.period(), c.direction.as_str());
        }
    }
    let sw = &report.sweep;
    let unresolved =
        if sw.unresolved_cells > 0 { format!(", {} cells unresolved (tangential touches?)", sw.unresolved_cells) } else { String::new() };
    let _ = writeln!(
        s,
        "Sweep: omega in [{:.3e}, {:.6}], {} eigenvalue problems, {} cells split by the pair guard{unresolved}",
        sw.omega_min, sw.omega_max, sw.evaluations, sw.split_cells
    );
    if sw.rejected_brackets > 0 {
        let again = if sw.single_route_resweep { "; swept again with a single eigenvalue route" } else { "" };
        let _ = writeln!(
            s,
            "  {} bracket(s) rejected: no root of the characteristic matrix there (jump of the computed moduli){again}",
            sw.rejected_brackets
        );
    }
    s
}

/// The per-order table of the Bessel–Legendre certificates.
fn lkf_table(levels: &[MaxDelay], exact: Option<f64>) -> String {
    let mut s = String::new();
    let eps = levels.first().map_or(f64::NAN, |m| m.margin);
    let tol = levels.first().map_or(f64::NAN, |m| m.rel_tol);
    let _ = writeln!(s, "Bessel-Legendre LKF certificates (LMI margin eps = {eps:e}, bisection rel. tol. {tol:e}):");
    let _ = writeln!(s, "  {:>5}  {:>14}  {:>10}  {:>6}  {:>9}", "order", "certified h", "/ exact", "solves", "seconds");
    for m in levels {
        let r = m.ratio_to_exact().map_or("-".to_string(), |r| format!("{r:.6}"));
        let _ = writeln!(s, "  {:>5}  {:>14}  {:>10}  {:>6}  {:>9.3}", m.order, opt6(m.certified), r, m.tested.len(), m.seconds);
    }
    if let Some(e) = exact {
        let _ = writeln!(s, "  exact  {e:>14.6}  {:>10}", "1");
    }
    if let Some(UpperBracket::Cap(cap)) = levels.first().and_then(|m| m.upper) {
        let _ = writeln!(s, "  (stable for every delay: bisection capped at h = {cap}; the certificates hold up to the values shown)");
    }
    if let Some(note) = levels.iter().find_map(|m| m.note.as_ref()) {
        let _ = writeln!(s, "  {note}");
    }
    s
}

/// The certified sub-interval of every stability window, per order.
fn windows_table(windows: &[Vec<WindowReport>]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "Bessel-Legendre LKF certificates in each stability window (both ends verified; the delays between them by the");
    let _ = writeln!(s, "bisection's assumption that the certified set is an interval; [0, b] means every h in (0, b]):");
    if windows.first().is_none_or(Vec::is_empty) {
        let _ = writeln!(s, "  no stability window: nothing to certify");
        return s;
    }
    let _ = writeln!(s, "  {:>5}  {:<32}  {:<28}  {:>6}  {:>9}", "order", "window", "certified", "solves", "seconds");
    let mut notes: Vec<(Vec<usize>, &str)> = Vec::new();
    for w in windows.iter().flatten() {
        let cap = if w.capped { " (cap)" } else { "" };
        let window = format!("({:.6}, {:.6}{cap})", w.window[0], w.window[1]);
        let certified = w.certified.map_or("none".to_string(), |[a, b]| format!("[{a:.6}, {b:.6}]"));
        let _ = writeln!(s, "  {:>5}  {window:<32}  {certified:<28}  {:>6}  {:>9.3}", w.order, w.solves, w.seconds);
        if let Some(n) = w.note.as_deref() {
            match notes.iter_mut().find(|(_, m)| *m == n) {
                Some((orders, _)) if !orders.contains(&w.order) => orders.push(w.order),
                Some(_) => {}
                None => notes.push((vec![w.order], n)),
            }
        }
    }
    for (orders, n) in notes {
        let list: Vec<String> = orders.iter().map(usize::to_string).collect();
        let _ = writeln!(s, "  order {}: {n}", list.join(", "));
    }
    s
}

/// The verdicts at one delay.
fn at_tau_table(at: &SystemAtTau) -> String {
    let mut s = String::new();
    let exact = match (at.exact_stable, at.window) {
        (Some(true), Some(w)) => format!("STABLE (stability window {})", windows_text(&[w], 6)),
        (Some(true), None) => "STABLE".to_string(),
        (Some(false), _) => "UNSTABLE (outside every stability window)".to_string(),
        (None, _) => "undecided (beyond the windows' horizon, or A + Ad marginal)".to_string(),
    };
    let _ = writeln!(s, "At h = {}: exact analysis {exact}", at.tau);
    let _ = writeln!(s, "  {:>5}  {:<18}  {:>12}  {:>9}", "order", "LKF LMI at h", "worst margin", "seconds");
    for v in &at.bessel_legendre {
        let verdict = if v.certified { "CERTIFIED".to_string() } else { format!("not ({})", v.verdict) };
        let worst = v.worst_margin.map_or("-".to_string(), |m| format!("{m:.3e}"));
        let _ = writeln!(s, "  {:>5}  {verdict:<18}  {worst:>12}  {:>9.3}", v.order, v.seconds);
    }
    let eps = at.bessel_legendre.first().map_or(f64::NAN, |v| v.margin);
    let _ = writeln!(s, "  (certified: every LMI held with margin eps = {eps:e} on the given data, checked independently of the solver)");
    // (`at.note`'s lines are the outcome's contradictions, printed once at the end.)
    s
}

/// How the LMIs were solved: on balanced data (`D`, time unit) or as given.
fn balancing_line(data: &LmiData) -> String {
    match data {
        LmiData::Balanced(b) => {
            let d: Vec<String> = b.state_scaling.iter().map(|v| format!("{v}")).collect();
            format!(
                "  LMIs solved on balanced data (x = D z, D = diag({}); time unit: {:?}), certificates mapped back and re-verified on the given data\n",
                d.join(", "),
                b.time_scale
            )
        }
        LmiData::AsGiven | LmiData::NotApplicable => "  LMIs solved on the data as given (--no-balance)\n".to_string(),
    }
}
