use std::fmt::Write;

use super::Render;
use crate::app::sdp::SdpOutcome;
use lmi::sdpa::SdpaOutcome;

fn bound(x: Option<f64>) -> String {
    x.map_or("none proved".into(), |v| format!("{v:.10e}"))
}

/// The block sizes as runs (`[3, -2 x 4]`), at most [`SHOWN_RUNS`] of them: a file with 200,000
/// blocks made this one line 600 KB long.
fn block_summary(blocks: &[i64]) -> String {
    let mut runs: Vec<(i64, usize)> = Vec::new();
    for &b in blocks {
        match runs.last_mut() {
            Some((size, count)) if *size == b => *count += 1,
            _ => runs.push((b, 1)),
        }
    }
    let mut shown: Vec<String> =
        runs.iter().take(SHOWN_RUNS).map(|&(b, k)| if k == 1 { b.to_string() } else { format!("{b} x {k}") }).collect();
    if runs.len() > SHOWN_RUNS {
        shown.push(format!("... {} blocks in all", blocks.len()));
    }
    format!("[{}]", shown.join(", "))
}

/// Runs of equal block sizes the human report lists.
const SHOWN_RUNS: usize = 12;

fn value(x: Option<f64>) -> String {
    x.map_or("none".into(), |v| format!("{v:.10e}"))
}

impl Render for SdpOutcome {
    fn human(&self) -> String {
        let mut s = String::new();
        let source = self.source.as_deref().unwrap_or("given text");
        let _ = writeln!(s, "SDP {source}: m = {}, blocks {}", self.m, block_summary(&self.blocks));
        let radius = self.certificate.as_ref().and_then(|c| c.radius).map_or("infinity".into(), |r| format!("{r:.3e}"));
        let _ = match (self.status, self.objective) {
            (SdpaOutcome::Optimal, Some(v)) => writeln!(s, "OPTIMAL (verified, upper bound proved): c'x = {v:.10e}"),
            (SdpaOutcome::PrimalInfeasible, _) => {
                writeln!(s, "PRIMAL INFEASIBLE (proved without tolerances): no x makes sum x_i F_i - F_0 >= 0")
            }
            (SdpaOutcome::DualInfeasible, _) => writeln!(s, "DUAL INFEASIBLE (proved without tolerances): no Y >= 0 has tr(F_i Y) = c_i"),
            (SdpaOutcome::Enclosed, _) => writeln!(s, "ENCLOSED (not verified to the tolerances): the optimum lies in the proved enclosure below"),
            (SdpaOutcome::NoPrimalPointWithin, _) => writeln!(
                s,
                "NO FEASIBLE x OF NORM < {radius} (checked Farkas certificate); infeasibility NOT proved: a feasible x may lie farther out"
            ),
            (SdpaOutcome::NoDualPointWithin, _) => writeln!(
                s,
                "NO DUAL-FEASIBLE Y OF TRACE < {radius} (checked ray); dual infeasibility NOT proved: a feasible Y may lie farther out"
            ),
            (SdpaOutcome::EpsilonFeasible, _) => writeln!(
                s,
                "EPSILON-FEASIBLE, NOT PROVED: points pass the tolerance check (c'x = {}, tr(F0 Y) = {}), but no feasible x is proved at that value",
                value(self.epsilon_upper_bound),
                value(self.epsilon_lower_bound)
            ),
            (SdpaOutcome::Unverified | SdpaOutcome::Optimal, _) => {
                writeln!(s, "NOT VERIFIED (solver status {}): only the bounds below are proved", self.solver_status)
            }
        };
        let _ = writeln!(s, "  epsilon-feasible x: c'x = {}   (feasible to the tolerance; not a proof)", value(self.epsilon_upper_bound));
        let _ =
            writeln!(s, "  epsilon-feasible Y: tr(F0 Y) = {}   (feasible to the tolerance; not a proof)", value(self.epsilon_lower_bound));
        let e = &self.proved_enclosure;
        let _ = writeln!(s, "  proved without tolerances: optimum in [{}, {}]", bound(e.lower), bound(e.upper));
        if let Some(c) = e.conditional_lower {
            let _ = writeln!(s, "  conditional (assumes a bound on an optimal Y's trace, not proved): optimum >= {c:.10e}");
        }
        for c in &self.checks {
            let _ = writeln!(
                s,
                "  {} model, Clarabel {} in {} iterations{}:",
                c.formulation.name(),
                c.solver_status,
                c.iterations,
                if c.verified { ", verified" } else { "" }
            );
            let _ = writeln!(
                s,
                "    c'x = {:.10e}, tr(F0 Y) = {:.10e}, gap {:.2e} (tol {:.2e})",
                c.primal_objective, c.dual_objective, c.gap, c.gap_tolerance
            );
            let _ = writeln!(
                s,
                "    min eig X(x) {:.2e} (tol -{:.2e}), min eig Y {:.2e} (tol -{:.2e})",
                c.primal_min_eig, c.primal_tolerance, c.dual_min_eig, c.dual_tolerance
            );
            let _ = writeln!(s, "    max |tr(F_i Y) - c_i| {:.2e} (tol {:.2e})", c.dual_residual, c.dual_residual_tolerance);
        }
        if let Some(c) = &self.certificate {
            let _ = writeln!(
                s,
                "  {} certificate: radius {radius} (required {:.1e}), {}",
                c.kind,
                c.required_radius,
                match (c.proved, c.verified) {
                    (true, _) => "proved without tolerances (every point excluded)",
                    (false, true) => "checked (points within the radius excluded)",
                    (false, false) => "NOT verified",
                }
            );
        }
        let _ = writeln!(
            s,
            "  tolerances: feasibility {:.1e} relative, gap {:.1e} relative; {:.3} s",
            self.tolerances.feasibility, self.tolerances.gap, self.seconds
        );
        s
    }
}
