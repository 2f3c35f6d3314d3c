//! The frequency sweep (module docs of `exact`): the base grid, the pair-crossing guard, the
//! brackets refined to crossings and checked on the characteristic matrix, and [`analyze`],
//! which turns the crossings into the report.

use std::f64::consts::PI;
use std::sync::atomic::{AtomicUsize, Ordering};

use faer::c64;
use rayon::prelude::*;

use super::windows::stability_windows;
use super::{
    Crossing, CrossingDirection, DelayMargin, DelayMarginReport, MuProblem, RootsAtZero, SweepStats, BASE_CELLS, CROSSING_RESIDUAL_TOL,
    GEOMETRIC_CELLS, GEOMETRIC_CELLS_PER_DECADE, LIPSCHITZ_SAFETY, MIN_CELL_RELATIVE, NOISE_FLOOR, OMEGA_MIN_RELATIVE, SLOW_ROOT_FRACTION,
    SPLIT_BUDGET_FACTOR,
};
use crate::delay::DelayError;

/// One evaluated frequency: ω, the eigenvalues μ and their moduli sorted decreasingly.
#[derive(Debug, Clone)]
struct Sample {
    omega: f64,
    mu: Vec<c64>,
    moduli: Vec<f64>,
}

fn sample(problem: &dyn MuProblem, omega: f64) -> Result<Sample, DelayError> {
    let mu = problem.mu(omega)?;
    let mut moduli: Vec<f64> = mu.iter().map(|m| m.norm()).collect();
    moduli.sort_by(|a, b| b.total_cmp(a));
    Ok(Sample { omega, mu, moduli })
}

fn sample_all(problem: &dyn MuProblem, omegas: &[f64]) -> Result<Vec<Sample>, DelayError> {
    omegas.par_iter().map(|&w| sample(problem, w)).collect()
}

/// Counts the eigenvalue problems solved through it (for [`SweepStats::evaluations`]).
struct Counted<'a, P: MuProblem + ?Sized> {
    inner: &'a P,
    count: AtomicUsize,
}

impl<P: MuProblem + ?Sized> MuProblem for Counted<'_, P> {
    fn mu(&self, omega: f64) -> Result<Vec<c64>, DelayError> {
        self.count.fetch_add(1, Ordering::Relaxed);
        self.inner.mu(omega)
    }
    fn omega_max(&self) -> f64 {
        self.inner.omega_max()
    }
    fn dim(&self) -> usize {
        self.inner.dim()
    }
    fn roots_at_zero(&self) -> Result<RootsAtZero, DelayError> {
        self.inner.roots_at_zero()
    }
    fn mu_single_route(&self, omega: f64) -> Result<Vec<c64>, DelayError> {
        self.count.fetch_add(1, Ordering::Relaxed);
        self.inner.mu_single_route(omega)
    }
    fn has_distinct_single_route(&self) -> bool {
        self.inner.has_distinct_single_route()
    }
    fn matrix_residual(&self, omega: f64, z: c64) -> Result<f64, DelayError> {
        self.inner.matrix_residual(omega, z)
    }
}

/// A problem evaluated by its single route only (re-bracketing, see the module docs).
struct SingleRoute<'a>(&'a dyn MuProblem);

impl MuProblem for SingleRoute<'_> {
    fn mu(&self, omega: f64) -> Result<Vec<c64>, DelayError> {
        self.0.mu_single_route(omega)
    }
    fn omega_max(&self) -> f64 {
        self.0.omega_max()
    }
    fn dim(&self) -> usize {
        self.0.dim()
    }
    fn roots_at_zero(&self) -> Result<RootsAtZero, DelayError> {
        self.0.roots_at_zero()
    }
    fn matrix_residual(&self, omega: f64, z: c64) -> Result<f64, DelayError> {
        self.0.matrix_residual(omega, z)
    }
}

/// The base grid on `[ω_min, ω_max]`: geometric below the first uniform point, uniform above.
fn base_grid(omega_min: f64, omega_max: f64) -> Vec<f64> {
    let h = omega_max / BASE_CELLS as f64;
    let lo = omega_min.min(h);
    let cells = ((GEOMETRIC_CELLS_PER_DECADE * (h / lo).log10()).ceil() as usize).max(GEOMETRIC_CELLS);
    let mut grid: Vec<f64> = (0..cells).map(|i| lo * (h / lo).powf(i as f64 / cells as f64)).collect();
    grid.extend((1..=BASE_CELLS).map(|i| h * i as f64));
    grid
}

/// Whether cell `i` (between samples i and i+1) might hide a pair of crossings of some `r_k`.
fn cell_is_suspicious(samples: &[Sample], i: usize) -> bool {
    let (a, b) = (&samples[i], &samples[i + 1]);
    let width = b.omega - a.omega;
    let slope = |j: usize, k: usize| -> f64 {
        let (p, q) = (&samples[j], &samples[j + 1]);
        (q.moduli[k] - p.moduli[k]).abs() / (q.omega - p.omega)
    };
    (0..a.moduli.len()).any(|k| {
        let (sa, sb) = (a.moduli[k] - 1.0, b.moduli[k] - 1.0);
        if sa * sb <= 0.0 || (sa.abs() < NOISE_FLOOR && sb.abs() < NOISE_FLOOR) {
            return false;
        }
        let mut l = slope(i, k);
        if i > 0 {
            l = l.max(slope(i - 1, k));
        }
        if i + 2 < samples.len() {
            l = l.max(slope(i + 1, k));
        }
        sa.abs() + sb.abs() <= LIPSCHITZ_SAFETY * l * width
    })
}

/// Illinois (modified regula falsi) on `r_k(ω) − 1` from a bracket; returns the last sample,
/// the one with the smallest `|r_k − 1|` seen.
fn refine(problem: &dyn MuProblem, k: usize, lo: &Sample, hi: &Sample) -> Result<Sample, DelayError> {
    let f = |s: &Sample| s.moduli[k] - 1.0;
    let (mut a, mut fa) = (lo.omega, f(lo));
    let (mut b, mut fb) = (hi.omega, f(hi));
    let mut best = if fa.abs() <= fb.abs() { lo.clone() } else { hi.clone() };
    let mut side = 0i8;
    for _ in 0..100 {
        if (b - a).abs() <= 2e-15 * b.abs().max(a.abs()) || best.moduli[k] == 1.0 {
            break;
        }
        let mut c = (fa * b - fb * a) / (fa - fb);
        if !(c > a.min(b) && c < a.max(b)) {
            c = 0.5 * (a + b);
        }
        let s = sample(problem, c)?;
        let fc = f(&s);
        if fc.abs() <= f(&best).abs() {
            best = s;
        }
        if fc * fb > 0.0 {
            b = c;
            fb = fc;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        } else if fa * fc > 0.0 {
            a = c;
            fa = fc;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        } else {
            break;
        }
        if fc.abs() < 1e-15 {
            break;
        }
    }
    Ok(best)
}

/// Refines the bracket of `r_k − 1` between `lo` and `hi` and returns the crossing when the
/// refined point passes the residual test (module docs), `None` when it does not, and also when
/// `lo`, `hi` no longer bracket a sign change of `r_k − 1` (a re-bracket by another route).
fn refined_crossing(problem: &dyn MuProblem, k: usize, lo: &Sample, hi: &Sample) -> Result<Option<Crossing>, DelayError> {
    let (sa, sb) = (lo.moduli[k] - 1.0, hi.moduli[k] - 1.0);
    if !brackets_sign_change(sa, sb) {
        return Ok(None);
    }
    let direction = if lo.moduli[k] > hi.moduli[k] { CrossingDirection::Destabilizing } else { CrossingDirection::Stabilizing };
    let s = refine(problem, k, lo, hi)?;
    let mu = *s
        .mu
        .iter()
        .min_by(|p, q| (p.norm() - 1.0).abs().total_cmp(&(q.norm() - 1.0).abs()))
        .expect("a sample has at least one eigenvalue");
    let phase = mu.arg().rem_euclid(2.0 * PI);
    let z = c64::from_polar(1.0, -phase);
    let matrix_residual = problem.matrix_residual(s.omega, z)?;
    if matrix_residual.is_nan() || matrix_residual > CROSSING_RESIDUAL_TOL {
        return Ok(None);
    }
    Ok(Some(Crossing { omega: s.omega, tau0: phase / s.omega, z, direction, residual: (mu.norm() - 1.0).abs(), matrix_residual }))
}

/// Whether `r_k − 1` changes sign between two samples with values `sa`, `sb` (and not only within
/// the noise floor).
fn brackets_sign_change(sa: f64, sb: f64) -> bool {
    let resolved = sa.abs().max(sb.abs()) > NOISE_FLOOR;
    resolved && ((sa > 0.0 && sb <= 0.0) || (sa < 0.0 && sb >= 0.0) || (sa == 0.0 && sb != 0.0))
}

/// One frequency sweep: base grid, pair-crossing guard, brackets, refinement and the residual
/// test. Adds its work to `stats` (not `evaluations`, counted by the caller).
fn sweep(problem: &dyn MuProblem, stats: &mut SweepStats) -> Result<Vec<Crossing>, DelayError> {
    let omega_max = stats.omega_max;
    let grid = base_grid(stats.omega_min, omega_max);
    let mut samples = sample_all(problem, &grid)?;

    // Pair-crossing guard: split suspicious cells until none is left (or too narrow / budget).
    let min_width = omega_max * MIN_CELL_RELATIVE;
    let budget = SPLIT_BUDGET_FACTOR * grid.len();
    loop {
        let mut mids = Vec::new();
        let mut unresolved = 0;
        for i in 0..samples.len() - 1 {
            if cell_is_suspicious(&samples, i) {
                // Below ω_max·MIN_CELL_RELATIVE (a slow mode's decades) a cell still splits
                // down to the same relative width of its own frequency.
                let width = samples[i + 1].omega - samples[i].omega;
                if width > min_width.min(MIN_CELL_RELATIVE * samples[i + 1].omega * 1e4) && stats.split_cells < budget {
                    mids.push(0.5 * (samples[i].omega + samples[i + 1].omega));
                } else {
                    unresolved += 1;
                }
            }
        }
        stats.unresolved_cells = unresolved;
        if mids.is_empty() {
            break;
        }
        stats.split_cells += mids.len();
        samples.extend(sample_all(problem, &mids)?);
        samples.sort_by(|a, b| a.omega.total_cmp(&b.omega));
    }

    // Brackets: every (cell, k) with a sign change of r_k − 1.
    let mut brackets = Vec::new();
    for i in 0..samples.len() - 1 {
        for k in 0..samples[i].moduli.len() {
            if brackets_sign_change(samples[i].moduli[k] - 1.0, samples[i + 1].moduli[k] - 1.0) {
                brackets.push((i, k));
            }
        }
    }
    let outcomes: Vec<Option<(Crossing, bool)>> = brackets
        .par_iter()
        .map(|&(i, k)| {
            let (lo, hi) = (&samples[i], &samples[i + 1]);
            if let Some(c) = refined_crossing(problem, k, lo, hi)? {
                return Ok(Some((c, false)));
            }
            // The refined point is not a root: the sign change of r_k − 1 was (or went, during the
            // refinement) across a jump of the computed moduli, typically where the default route
            // switches eigenvalue method and one of them is off. Bracket again with one route at
            // every point, so a sign change there is one of a continuous function.
            let single = SingleRoute(problem);
            let (lo, hi) = (sample(&single, lo.omega)?, sample(&single, hi.omega)?);
            Ok(refined_crossing(&single, k, &lo, &hi)?.map(|c| (c, true)))
        })
        .collect::<Result<_, DelayError>>()?;
    let mut crossings = Vec::with_capacity(outcomes.len());
    for outcome in outcomes {
        match outcome {
            Some((c, rebracketed)) => {
                stats.rebracketed += usize::from(rebracketed);
                crossings.push(c);
            }
            None => {
                stats.rebracketed += 1;
                stats.rejected_brackets += 1;
            }
        }
    }
    Ok(crossings)
}

/// The sweep, the crossings, the windows: shared by the generic system and the tracking loop.
pub(crate) fn analyze(problem: &(impl MuProblem + ?Sized)) -> Result<DelayMarginReport, DelayError> {
    let counted = Counted { inner: problem, count: AtomicUsize::new(0) };
    let problem: &dyn MuProblem = &counted;
    let roots0 = problem.roots_at_zero()?;
    let omega_max = problem.omega_max() * (1.0 + 1e-6) + 1e-300;
    // Down to a fraction of the slowest root at τ = 0 (a slow mode crosses near its frequency),
    // but never below the smallest normal double's square root times ω_max (the moduli lose
    // every digit there).
    let omega_min = (omega_max * OMEGA_MIN_RELATIVE).min(SLOW_ROOT_FRACTION * roots0.slowest).max(omega_max * 1e-150);
    let mut stats = SweepStats {
        omega_min,
        omega_max,
        evaluations: 0,
        split_cells: 0,
        unresolved_cells: 0,
        rebracketed: 0,
        rejected_brackets: 0,
        single_route_resweep: false,
    };
    let mut crossings = sweep(problem, &mut stats)?;
    if stats.rejected_brackets > 0 && problem.has_distinct_single_route() {
        // A rejected bracket means the default route's moduli jump somewhere. A jump can also
        // hide a crossing (r_k − 1 jumping back over zero next to a true root leaves no sign
        // change to bracket), so re-bracketing the rejected cells alone is not enough: sweep
        // again with one route throughout, and report that sweep.
        stats.single_route_resweep = true;
        stats.split_cells = 0;
        crossings = sweep(&SingleRoute(problem), &mut stats)?;
    }
    stats.evaluations = counted.count.load(Ordering::Relaxed);
    crossings.sort_by(|a, b| a.omega.total_cmp(&b.omega));

    let first_crossing = crossings.iter().copied().min_by(|a, b| a.tau0.total_cmp(&b.tau0));
    let (stability_windows, windows_horizon) =
        if roots0.marginal { (Vec::new(), None) } else { stability_windows(roots0.unstable, &crossings)? };
    let stable_at_zero = roots0.unstable == 0 && !roots0.marginal;
    let margin = if !stable_at_zero {
        DelayMargin::UnstableAtZero
    } else {
        match stability_windows.first().and_then(|w| w.end) {
            None => DelayMargin::StableForAllDelays,
            Some(tau) => {
                let omega = first_crossing.map_or(f64::NAN, |c| c.omega);
                DelayMargin::Finite { tau, omega }
            }
        }
    };
    Ok(DelayMarginReport {
        dim: problem.dim(),
        stable_at_zero,
        unstable_roots_at_zero: roots0.unstable,
        marginal_at_zero: roots0.marginal,
        abscissa_at_zero: roots0.abscissa,
        crossings,
        first_crossing,
        margin,
        stability_windows,
        windows_horizon,
        sweep: stats,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scalar `ẋ = a x + b x(t − τ)`, `μ(ω) = b/(jω − a)`, with a silently failing default
    /// route: `scale·μ` for ω in `band`. The single route is exact unless `single_faulty`.
    struct FaultyScalar {
        a: f64,
        b: f64,
        band: (f64, f64),
        scale: f64,
        single_faulty: bool,
    }

    impl FaultyScalar {
        fn exact(&self, omega: f64) -> c64 {
            c64::new(self.b, 0.0) / c64::new(-self.a, omega)
        }
    }

    impl MuProblem for FaultyScalar {
        fn mu(&self, omega: f64) -> Result<Vec<c64>, DelayError> {
            let wrong = omega > self.band.0 && omega < self.band.1;
            Ok(vec![self.exact(omega) * if wrong { self.scale } else { 1.0 }])
        }
        fn mu_single_route(&self, omega: f64) -> Result<Vec<c64>, DelayError> {
            if self.single_faulty {
                self.mu(omega)
            } else {
                Ok(vec![self.exact(omega)])
            }
        }
        fn has_distinct_single_route(&self) -> bool {
            true
        }
        fn omega_max(&self) -> f64 {
            self.a.abs() + self.b.abs()
        }
        fn dim(&self) -> usize {
            1
        }
        fn roots_at_zero(&self) -> Result<RootsAtZero, DelayError> {
            Ok(RootsAtZero::from_eigenvalues(&[c64::new(self.a + self.b, 0.0)], (self.a + self.b).abs()))
        }
        fn matrix_residual(&self, omega: f64, z: c64) -> Result<f64, DelayError> {
            Ok((c64::new(-self.a, omega) - z * self.b).norm() / (omega + self.omega_max()))
        }
    }

    /// A jump of the moduli across 1 where there is no crossing (|b| < −a: stable for every
    /// delay, Hayes) is a bracket, refined to the jump; the residual test rejects it, whether or
    /// not the single route is sound.
    #[test]
    fn bracket_across_a_jump_is_rejected() {
        for single_faulty in [false, true] {
            let p = FaultyScalar { a: -2.0, b: -1.0, band: (0.0, 0.5), scale: 10.0, single_faulty };
            let r = analyze(&p).unwrap();
            assert!(r.crossings.is_empty(), "{:?}", r.crossings);
            assert_eq!(r.margin, DelayMargin::StableForAllDelays);
            assert!(r.sweep.rejected_brackets >= 1 && r.sweep.single_route_resweep, "{:?}", r.sweep);
        }
    }

    /// A failing band next to a true crossing hides it from the default route (r − 1 jumps back
    /// over zero: no sign change at the root). The rejected bracket at the band's edge makes the
    /// whole sweep run again on the single route, which finds the crossing of the closed form
    /// `ω = √(b² − a²)`, `τ = arccos(−a/b)/ω`.
    #[test]
    fn crossing_hidden_by_a_failing_band_is_found_by_the_single_route_sweep() {
        let (a, b) = (-0.9f64, -1.0f64);
        let p = FaultyScalar { a, b, band: (0.40, 0.45), scale: 0.1, single_faulty: false };
        let r = analyze(&p).unwrap();
        let omega = (b * b - a * a).sqrt();
        let tau = (-a / b).acos() / omega;
        assert!(r.sweep.single_route_resweep && r.sweep.rejected_brackets >= 1, "{:?}", r.sweep);
        assert_eq!(r.crossings.len(), 1, "{:?}", r.crossings);
        assert!((r.crossings[0].omega - omega).abs() < 1e-11 && (r.max_tau().unwrap() - tau).abs() < 1e-10, "{:?}", r.crossings);
        assert!(r.crossings[0].matrix_residual <= 1e-14);
    }
}
