//! Random small SDPs whose answer is planted in closed form, solved through the SDPA route:
//! no status may claim more than is true. Four families:
//!
//! - a planted optimum: `X* = Q diag(λ, 0) Qᵀ`, `Y* = Q diag(0, μ) Qᵀ` (complementary), random
//!   `Fᵢ` with `F₁ ≻ 0` (so the primal is strictly feasible), `F₀ = Σ x*ᵢ Fᵢ − X*`,
//!   `cᵢ = tr(Fᵢ Y*)`: the optimum is `cᵀx* = tr(F₀ Y*)` (weak duality, zero gap);
//! - a planted infeasibility: a diagonal block `diag(x₁ − 1, −x₁)` beside a random block;
//! - a planted unboundedness: `min −x₁` with every `Fᵢ ⪰ 0` and `X(0) = I`;
//! - a planted duality gap: the audit's `[[0, x₁, 0], [x₁, x₂, 0], [0, 0, x₁ + 1]]` under a random
//!   positive diagonal congruence (primal optimum 0, dual optimum −1, no strictly feasible `x`).
//!
//! What is asserted is what each status and bound claims: a proved upper bound is the objective
//! of a feasible point, so it is at least the optimum; a proved lower bound is at most it; an
//! infeasibility or an optimum is claimed only where it holds.

use lmi::sdpa::{Block, Entry, SdpaOutcome, SdpaSolution, SdpaTolerances};
use lmi::{SdpaProblem, SolverSettings};
use nalgebra::DMatrix;
use proptest::prelude::*;

/// SplitMix64: the families draw from a seed proptest shrinks.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
    fn symmetric(&mut self, k: usize) -> DMatrix<f64> {
        let a = DMatrix::from_fn(k, k, |_, _| self.uniform(-1.0, 1.0));
        (&a + a.transpose()) * 0.5
    }
}

/// Entries `(row ≤ col)` of one dense symmetric matrix in `block`.
fn entries_of(matrix: usize, block: usize, m: &DMatrix<f64>) -> Vec<Entry> {
    let mut out = Vec::new();
    for i in 0..m.nrows() {
        for j in i..m.ncols() {
            if m[(i, j)] != 0.0 {
                out.push(Entry { matrix, block, row: i, col: j, value: m[(i, j)] });
            }
        }
    }
    out
}

fn solve(p: &SdpaProblem) -> SdpaSolution {
    p.solve(&SolverSettings::default(), &SdpaTolerances::default()).unwrap()
}

fn proved_upper(s: &SdpaSolution) -> Option<f64> {
    s.enclosure.as_ref().and_then(|e| e.upper).map(|u| u.value)
}

fn proved_lower(s: &SdpaSolution) -> Option<f64> {
    s.enclosure.as_ref().and_then(|e| e.lower).map(|l| l.value)
}

/// The planted optimum: the problem, its optimum and the norm of a feasible point.
fn planted_optimum(seed: u64, k: usize, m: usize) -> (SdpaProblem, f64, f64) {
    let mut rng = Rng(seed);
    let q = DMatrix::from_fn(k, k, |_, _| rng.uniform(-1.0, 1.0)).qr().q();
    let rank = 1 + (seed as usize) % (k - 1);
    let x_diag = DMatrix::from_fn(k, k, |i, j| if i == j && i < rank { rng.uniform(0.5, 2.0) } else { 0.0 });
    let y_diag = DMatrix::from_fn(k, k, |i, j| if i == j && i >= rank { rng.uniform(0.5, 2.0) } else { 0.0 });
    let (x_star, y_star) = (&q * x_diag * q.transpose(), &q * y_diag * q.transpose());
    let x: Vec<f64> = (0..m).map(|_| rng.uniform(-2.0, 2.0)).collect();
    // F₁ = I + a small symmetric part (≻ 0): X(x* + t e₁) ≻ 0 for every t > 0.
    let f: Vec<DMatrix<f64>> =
        (0..m).map(|i| if i == 0 { DMatrix::identity(k, k) + rng.symmetric(k) * 0.2 } else { rng.symmetric(k) }).collect();
    let f0 = f.iter().zip(&x).fold(-&x_star, |acc, (fi, xi)| acc + fi * *xi);
    let c: Vec<f64> = f.iter().map(|fi| (fi * &y_star).trace()).collect();
    let optimum = c.iter().zip(&x).map(|(ci, xi)| ci * xi).sum::<f64>();
    let mut entries = entries_of(0, 0, &f0);
    for (i, fi) in f.iter().enumerate() {
        entries.extend(entries_of(i + 1, 0, fi));
    }
    let norm = x.iter().map(|v| v * v).sum::<f64>().sqrt();
    (SdpaProblem::new(c, vec![Block::Psd(k)], entries).unwrap(), optimum, norm)
}

/// `diag(x₁ − 1, −x₁) ⪰ 0` has no solution; a random block beside it. `c = (tr(Fᵢ Y°))` for a
/// `Y° ≻ 0`, so the dual is strictly feasible (and unbounded): no dual-side claim holds.
fn planted_infeasible(seed: u64, k: usize, m: usize) -> SdpaProblem {
    let mut rng = Rng(seed);
    let g = DMatrix::from_fn(k, k, |_, _| rng.uniform(-1.0, 1.0));
    let y_random = g.transpose() * g + DMatrix::identity(k, k);
    let f: Vec<DMatrix<f64>> = (0..=m).map(|_| rng.symmetric(k)).collect();
    // Y° = (I₂, y_random): F₁'s diagonal part diag(1, −1) contributes 0.
    let c: Vec<f64> = (1..=m).map(|i| (&f[i] * &y_random).trace()).collect();
    let mut entries = vec![
        Entry { matrix: 0, block: 0, row: 0, col: 0, value: 1.0 },
        Entry { matrix: 1, block: 0, row: 0, col: 0, value: 1.0 },
        Entry { matrix: 1, block: 0, row: 1, col: 1, value: -1.0 },
    ];
    for (i, fi) in f.iter().enumerate() {
        entries.extend(entries_of(i, 1, fi));
    }
    SdpaProblem::new(c, vec![Block::Diagonal(2), Block::Psd(k)], entries).unwrap()
}

/// `min −x₁` with `F₁ = x₁`'s diagonal entry and a random PSD `Gᵀ G` block, the other `Fᵢ ⪰ 0`
/// and `F₀ = −I`: `x = t e₁` is feasible for every `t ≥ 0`, so the optimum is −∞.
fn planted_unbounded(seed: u64, k: usize, m: usize) -> SdpaProblem {
    let mut rng = Rng(seed);
    let mut c: Vec<f64> = (0..m).map(|_| rng.uniform(0.0, 1.0)).collect();
    c[0] = -1.0;
    let mut entries = vec![Entry { matrix: 1, block: 0, row: 0, col: 0, value: 1.0 }];
    entries.extend(entries_of(0, 1, &-DMatrix::<f64>::identity(k, k)));
    for i in 1..=m {
        let g = DMatrix::from_fn(k, k, |_, _| rng.uniform(-1.0, 1.0));
        entries.extend(entries_of(i, 1, &(g.transpose() * g)));
    }
    SdpaProblem::new(c, vec![Block::Diagonal(1), Block::Psd(k)], entries).unwrap()
}

/// The audit's gap problem under `D · D` with `D = diag(d)`, `d > 0`: `min x₁` s.t.
/// `D [[0, x₁, 0], [x₁, x₂, 0], [0, 0, x₁ + 1]] D ⪰ 0`; primal optimum 0, dual optimum −1.
fn planted_gap(seed: u64) -> SdpaProblem {
    let mut rng = Rng(seed);
    let d: Vec<f64> = (0..3).map(|_| rng.uniform(0.3, 3.0)).collect();
    let e = |matrix: usize, row: usize, col: usize, value: f64| Entry { matrix, block: 0, row, col, value: value * d[row] * d[col] };
    let entries = vec![e(1, 0, 1, 1.0), e(1, 2, 2, 1.0), e(2, 1, 1, 1.0), e(0, 2, 2, -1.0)];
    SdpaProblem::new(vec![1.0, 0.0], vec![Block::Psd(3)], entries).unwrap()
}

fn config() -> ProptestConfig {
    ProptestConfig { cases: 48, ..crate::common::proptest_config() }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn a_planted_optimum_is_never_misstated(seed in any::<u64>(), k in 2usize..5, m in 1usize..5) {
        let (p, optimum, norm) = planted_optimum(seed, k, m);
        let s = solve(&p);
        // The data are rounded once (F₀ in floating point): the optimum of the problem solved is
        // the planted one to about 1e-15 of the data's scale; the slack is far above that.
        let slack = 1e-8 * (1.0 + optimum.abs());
        prop_assert!(!matches!(s.outcome, SdpaOutcome::PrimalInfeasible | SdpaOutcome::DualInfeasible), "{:?}", s.outcome);
        if let Some(u) = proved_upper(&s) {
            prop_assert!(u >= optimum - slack, "proved upper {} below the optimum {}", u, optimum);
        }
        if let Some(l) = proved_lower(&s) {
            prop_assert!(l <= optimum + slack, "proved lower {} above the optimum {}", l, optimum);
        }
        if let (SdpaOutcome::NoPrimalPointWithin, Some(f)) = (s.outcome, s.farkas) {
            prop_assert!(f.radius <= norm * (1.0 + 1e-6) + 1e-6, "no x within {} but x* has norm {}", f.radius, norm);
        }
        if s.outcome == SdpaOutcome::Optimal {
            let o = s.optimality().unwrap();
            // The check's gap tolerance is 1e-7 relative (SdpaTolerances::default()).
            prop_assert!((o.primal_objective - optimum).abs() <= 1e-6 * (1.0 + optimum.abs()), "{} vs {}", o.primal_objective, optimum);
        }
    }

    #[test]
    fn a_planted_infeasibility_claims_no_feasible_point(seed in any::<u64>(), k in 1usize..4, m in 1usize..4) {
        let s = solve(&planted_infeasible(seed, k, m));
        prop_assert!(
            matches!(s.outcome, SdpaOutcome::PrimalInfeasible | SdpaOutcome::NoPrimalPointWithin | SdpaOutcome::Unverified),
            "{:?}", s.outcome
        );
        prop_assert!(proved_upper(&s).is_none(), "a proved upper bound needs a feasible x: {:?}", s.enclosure);
        prop_assert!(s.epsilon_upper().is_none(), "x1 >= 1 and x1 <= 0 are 1 apart, far beyond the tolerance");
        if s.outcome == SdpaOutcome::PrimalInfeasible {
            prop_assert!(s.farkas.is_some_and(|f| f.proved));
        }
    }

    #[test]
    fn a_planted_unboundedness_claims_no_lower_bound(seed in any::<u64>(), k in 1usize..4, m in 1usize..4) {
        let s = solve(&planted_unbounded(seed, k, m));
        prop_assert!(
            matches!(s.outcome, SdpaOutcome::DualInfeasible | SdpaOutcome::NoDualPointWithin | SdpaOutcome::Unverified),
            "{:?}", s.outcome
        );
        prop_assert!(proved_lower(&s).is_none(), "a proved lower bound needs a dual-feasible Y: {:?}", s.enclosure);
        prop_assert!(s.epsilon_lower().is_none(), "tr(F1 Y) >= 0 cannot meet c1 = -1");
        if s.outcome == SdpaOutcome::DualInfeasible {
            prop_assert!(s.ray.is_some_and(|r| r.proved));
        }
    }

    #[test]
    fn a_planted_gap_is_never_called_optimal(seed in any::<u64>()) {
        let s = solve(&planted_gap(seed));
        prop_assert!(!s.outcome.proved(), "{:?}", s.outcome);
        if let Some(u) = proved_upper(&s) {
            prop_assert!(u >= -1e-9, "proved upper {} below the primal optimum 0", u);
        }
        if let Some(l) = proved_lower(&s) {
            prop_assert!(l <= -1.0 + 1e-9, "proved lower {} above the dual optimum -1", l);
        }
    }
}

/// Not vacuous: on fixed seeds the tool proves what is planted in most cases (the property
/// tests above only forbid claiming more). Measured: see the thresholds' comments.
#[test]
fn planted_answers_are_mostly_proved() {
    let count = |f: &dyn Fn(u64) -> bool| (0..40u64).filter(|&seed| f(seed)).count();
    let optimal = count(&|seed| solve(&planted_optimum(seed, 3, 2).0).outcome == SdpaOutcome::Optimal);
    let infeasible = count(&|seed| solve(&planted_infeasible(seed, 2, 2)).outcome == SdpaOutcome::PrimalInfeasible);
    let within = count(&|seed| solve(&planted_infeasible(seed, 2, 2)).outcome == SdpaOutcome::NoPrimalPointWithin);
    let unbounded = count(&|seed| solve(&planted_unbounded(seed, 2, 2)).outcome == SdpaOutcome::DualInfeasible);
    eprintln!("optimal {optimal}/40, infeasible {infeasible}/40 (+{within} within a radius), unbounded {unbounded}/40");
    // Measured: 40, 29 (+11: a checked certificate whose part on the random block rounding
    // leaves inexact, so only a radius is proved), 40.
    assert!(optimal >= 36 && unbounded >= 36, "optimal {optimal}, unbounded {unbounded} of 40");
    assert!(infeasible >= 24 && infeasible + within >= 36, "infeasible {infeasible} (+{within} within a radius) of 40");
}
