//! One step of facial reduction, when the data give it exactly.
//!
//! If a constraint reads `tr(F_k Y) = 0` with `F_k = a u uᵀ` on one PSD block (`a > 0`), then
//! every dual-feasible `Y` has `Y_b u = 0`: the dual feasible set lies in a proper face of the
//! cone, no dual point is strictly feasible, and an interior-point method stalls near it
//! (SDPLIB's gpp problems: `tr(𝟙𝟙ᵀ Y) = 0`). On that face `Y_b = V Z Vᵀ` with the
//! `n × (n − 1)` matrix `V = [e_j − u_j e_p]_{j ≠ p}` (`p` the first index with `u_p ≠ 0`,
//! scaled so `u_p = 1`), and the SDP becomes (Borwein and Wolkowicz, "Facial reduction for a
//! cone-convex programming problem", J. Austral. Math. Soc. 30(3), 1981)
//!
//! ```text
//! (P')  minimize Σ_{i≠k} cᵢ xᵢ  subject to  Σ_{i≠k} xᵢ VᵀFᵢV − VᵀF₀V ⪰ 0,
//! (D')  maximize tr(VᵀF₀V Z)  subject to  tr(VᵀFᵢV Z) = cᵢ (i ≠ k),  Z ⪰ 0,
//! ```
//!
//! on the block `b`, the other blocks unchanged. Here only `u` with entries in `{0, ±1}` is
//! accepted, so `V` is exact, and the reduced data `VᵀFᵢV` (sums of at most four data entries)
//! are accepted only when every sum is exact (checked by an error-free transformation). Then:
//!
//! * every `Z` feasible for (D') gives `Y = V Z Vᵀ`, feasible for (D) *exactly*
//!   (`VᵀF_kV = a (Vᵀu)(uᵀV) = 0`), with the same objective: a lower bound proved on (D')
//!   without tolerance is one on the original;
//! * a point `x'` of (P') is lifted with `x_k = t`, whose cost `c_k` is 0: `X(x) = X'-part + t a u uᵀ`
//!   approaches `X'(x')` on `u`'s complement as `t` grows, so `t` is doubled until `X(x)` stops
//!   improving.
//!
//! Nothing is trusted from the reduction: the lifted points are checked on the original data
//! by the same tolerance check and proofs as every other point ([`super::solve`]).

use super::solve::{BlockValue, RouteCheck, SdpaOutcome, SdpaSolution, SdpaTolerances};
use super::{Block, Entry, SdpaProblem};
use crate::error::Result;
use crate::solve::SolverSettings;
use nalgebra::DMatrix;
use std::collections::BTreeMap;

/// Largest side of a block reduced (the lift forms `V Z Vᵀ` densely).
pub const MAX_REDUCED_SIDE: usize = 2000;
/// Most products `V[r, j] A[r, c] V[c, l]` the reduction may form (an entry on the pivot's row
/// spreads over the support of `u`, one on its diagonal over its square); above, the problem is
/// solved unreduced.
pub const MAX_REDUCED_TERMS: usize = 20_000_000;
/// Doublings of the lifted `x_k` (from 1) before giving up.
const LIFT_DOUBLINGS: usize = 64;

/// A face of the PSD cone given exactly by constraint `constraint` (1-based, as in the file):
/// `tr(F_k Y) = 0` with `F_k = a u uᵀ` on block `block` (0-based), `u ∈ {0, ±1}ⁿ`, `u_pivot = 1`.
#[derive(Clone, Debug, PartialEq)]
pub struct DataFace {
    /// The constraint `k` (1-based; its cost `c_k` is 0).
    pub constraint: usize,
    /// The PSD block that holds `F_k` (0-based).
    pub block: usize,
    /// The index `p`: the first with `u_p ≠ 0` (0-based, within the block).
    pub pivot: usize,
    /// The vector `u`, entries in `{0, ±1}`, `u[pivot] = 1`.
    pub u: Vec<f64>,
}

/// `a + b` if it is exact in floating point (Knuth's TwoSum error is zero), else `None`.
fn exact_add(a: f64, b: f64) -> Option<f64> {
    let s = a + b;
    let bb = s - a;
    let err = (a - (s - bb)) + (b - bb);
    (s.is_finite() && err == 0.0).then_some(s)
}

impl DataFace {
    /// Index of row `j ≠ pivot` in the reduced block.
    fn reduced_index(&self, j: usize) -> usize {
        if j < self.pivot {
            j
        } else {
            j - 1
        }
    }

    /// The nonzero entries `(j, value)` of row `r` of `V` (reduced column `j`).
    fn v_row(&self, r: usize) -> Vec<(usize, f64)> {
        if r != self.pivot {
            return vec![(self.reduced_index(r), 1.0)];
        }
        (0..self.u.len()).filter(|&j| j != self.pivot && self.u[j] != 0.0).map(|j| (self.reduced_index(j), -self.u[j])).collect()
    }

    /// `V` densely (`n × (n − 1)`).
    fn v(&self) -> DMatrix<f64> {
        let n = self.u.len();
        let mut v = DMatrix::zeros(n, n - 1);
        for r in 0..n {
            for (j, value) in self.v_row(r) {
                v[(r, j)] = value;
            }
        }
        v
    }
}

impl SdpaProblem {
    /// The first constraint that exposes a face exactly ([`DataFace`]), if any.
    pub fn data_face(&self) -> Option<DataFace> {
        (1..=self.m()).filter(|&k| self.c[k - 1] == 0.0).find_map(|k| self.face_of(k))
    }

    /// Whether `F_k` is `a u uᵀ` on one PSD block with `u ∈ {0, ±1}ⁿ`. Entries written as 0 are
    /// ignored, so every position of `u`'s support must be given, with its value.
    fn face_of(&self, k: usize) -> Option<DataFace> {
        // Entries are sorted by matrix: F_k's are one slice.
        let (start, end) = (self.entries.partition_point(|e| e.matrix < k), self.entries.partition_point(|e| e.matrix <= k));
        let entries: Vec<&Entry> = self.entries[start..end].iter().filter(|e| e.value != 0.0).collect();
        let block = entries.first()?.block;
        let Block::Psd(n) = self.blocks[block] else { return None };
        if !(2..=MAX_REDUCED_SIDE).contains(&n) || entries.iter().any(|e| e.block != block) {
            return None;
        }
        let pivot = entries.iter().filter(|e| e.row == e.col).map(|e| e.row).min()?;
        let a = entries.iter().find(|e| e.row == pivot && e.col == pivot)?.value;
        if a <= 0.0 {
            return None;
        }
        let mut u = vec![0.0; n];
        u[pivot] = 1.0;
        for e in entries.iter().filter(|e| e.row == pivot && e.col != pivot) {
            u[e.col] = if e.value == a {
                1.0
            } else if e.value == -a {
                -1.0
            } else {
                return None;
            };
        }
        let support = u.iter().filter(|v| **v != 0.0).count();
        let matches = entries.iter().all(|e| e.value == a * u[e.row] * u[e.col]);
        (matches && entries.len() == support * (support + 1) / 2).then_some(DataFace { constraint: k, block, pivot, u })
    }

    /// The reduced problem of the module docs (constraint `k` dropped, block `b` of side
    /// `n − 1`), or `None` when a reduced entry is not an exact sum of the data or the reduction
    /// would form more than [`MAX_REDUCED_TERMS`] products.
    pub fn reduced(&self, face: &DataFace) -> Result<Option<SdpaProblem>> {
        let (k, b) = (face.constraint, face.block);
        let support = face.u.iter().filter(|v| **v != 0.0).count();
        let spread = |r: usize| if r == face.pivot { support } else { 1 };
        let products: usize = self
            .entries
            .iter()
            .filter(|e| e.matrix != k && e.block == b)
            .map(|e| spread(e.row) * spread(e.col) * if e.row == e.col { 1 } else { 2 })
            .sum();
        if products > MAX_REDUCED_TERMS {
            return Ok(None);
        }
        let mut terms: BTreeMap<(usize, usize, usize), f64> = BTreeMap::new();
        let mut entries = Vec::with_capacity(self.entries.len());
        for e in self.entries.iter().filter(|e| e.matrix != k) {
            let matrix = if e.matrix > k { e.matrix - 1 } else { e.matrix };
            if e.block != b {
                entries.push(Entry { matrix, ..*e });
                continue;
            }
            // A[r, c] and A[c, r] both contribute to (VᵀAV)[j, l] = Σ V[r, j] A[r, c] V[c, l].
            let pairs: &[(usize, usize)] = if e.row == e.col { &[(e.row, e.col)] } else { &[(e.row, e.col), (e.col, e.row)] };
            for &(r, c) in pairs {
                for (j, vj) in face.v_row(r) {
                    for (l, vl) in face.v_row(c) {
                        if j <= l {
                            let slot = terms.entry((matrix, j, l)).or_insert(0.0);
                            match exact_add(*slot, vj * e.value * vl) {
                                Some(s) => *slot = s,
                                None => return Ok(None),
                            }
                        }
                    }
                }
            }
        }
        entries.extend(terms.into_iter().filter(|(_, v)| *v != 0.0).map(|((matrix, row, col), value)| Entry {
            matrix,
            block: b,
            row,
            col,
            value,
        }));
        let mut c = self.c.clone();
        c.remove(k - 1);
        let mut blocks = self.blocks.clone();
        blocks[b] = Block::Psd(face.u.len() - 1);
        SdpaProblem::new(c, blocks, entries).map(Some)
    }

    /// `Y` of the original from `Z` of the reduced problem: `V Z Vᵀ` on the face's block.
    pub(super) fn lift_dual(face: &DataFace, z: &[BlockValue]) -> Vec<BlockValue> {
        let v = face.v();
        z.iter()
            .enumerate()
            .map(|(b, zb)| match zb {
                BlockValue::Dense(m) if b == face.block => BlockValue::Dense(&v * m * v.transpose()),
                other => other.clone(),
            })
            .collect()
    }

    /// `x` of the original from `x'` of the reduced problem: `x_k = t` doubled from 1 while the
    /// proved `λ_min(X(x))` still improves (and until it is proved ≥ 0).
    pub(super) fn lift_primal(&self, face: &DataFace, x_reduced: &[f64]) -> Vec<f64> {
        let mut x = x_reduced.to_vec();
        x.insert(face.constraint - 1, 1.0);
        let mut best = (self.slack_min_eig(&x), 1.0);
        let mut t = 1.0;
        for _ in 0..LIFT_DOUBLINGS {
            if best.0 >= 0.0 {
                break;
            }
            t *= 2.0;
            x[face.constraint - 1] = t;
            let eig = self.slack_min_eig(&x);
            if eig.is_nan() || eig <= best.0 {
                break;
            }
            best = (eig, t);
        }
        x[face.constraint - 1] = best.1;
        x
    }

    /// Solves the reduced problem (as given: one reduction step, so the work is bounded by one
    /// more solve) and checks its lifted points on this problem. `None` when there is no exact face or the
    /// lifted points are not verified optimal here: then the problem is solved as it is.
    pub(super) fn solve_on_face(&self, settings: &SolverSettings, tolerances: &SdpaTolerances) -> Result<Option<SdpaSolution>> {
        let Some(face) = self.data_face() else { return Ok(None) };
        let Some(reduced) = self.reduced(&face)? else { return Ok(None) };
        let sub = reduced.solve_as_given(settings, tolerances, std::time::Instant::now())?;
        if sub.outcome != SdpaOutcome::Optimal {
            return Ok(None);
        }
        let routes: Vec<RouteCheck> = sub
            .routes
            .iter()
            .map(|r| {
                let x = self.lift_primal(&face, &r.x);
                let y = Self::lift_dual(&face, &r.y);
                RouteCheck { check: self.check_optimality(&x, &y, tolerances), x, y, reduced: true, unreduced_x: None, ..r.clone() }
            })
            .collect();
        let points: Vec<(Vec<f64>, Vec<BlockValue>)> = routes.iter().map(|r| (r.x.clone(), r.y.clone())).collect();
        let gram = self.gram();
        let mut enclosure = super::Enclosure { gram_min_eig: gram.as_ref().map(|g| g.min_eig), ..Default::default() };
        self.enclose_upper(&mut enclosure, &points, gram.as_ref(), false, settings)?;
        if let Some(lower) = sub.enclosure.as_ref().and_then(|e| e.lower) {
            enclosure.lower = Some(super::ProvedLower { source: super::BoundSource::Reduced { constraint: face.constraint }, ..lower });
        }
        // The face's lifted points are kept whenever one passes the check (the unreduced problem's
        // ε-feasible dual points overstate the optimum: the dual has no interior); what they
        // prove is decided by the one rule, which may say less than optimal.
        if !routes.iter().any(|r| r.check.verified() && enclosure.admits(&r.check)) {
            return Ok(None);
        }
        Ok(Some(SdpaSolution {
            outcome: super::solve::outcome_of(&routes, &enclosure),
            status: sub.status,
            iterations: sub.iterations,
            seconds: 0.0,
            tolerances: *tolerances,
            routes,
            farkas: None,
            ray: None,
            enclosure: Some(enclosure),
            face: Some(face),
            face_search: None,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `F₁ = 𝟙𝟙ᵀ` (c₁ = 0), `Fᵢ₊₁ = eᵢeᵢᵀ` (cᵢ₊₁ = 1), and `F₀ = w` on one `n × n` block.
    fn gpp_like(w: &DMatrix<f64>) -> SdpaProblem {
        let n = w.nrows();
        let mut entries = Vec::new();
        for col in 0..n {
            for row in 0..=col {
                entries.push(Entry { matrix: 1, block: 0, row, col, value: 1.0 });
                if w[(row, col)] != 0.0 {
                    entries.push(Entry { matrix: 0, block: 0, row, col, value: w[(row, col)] });
                }
            }
            entries.push(Entry { matrix: col + 2, block: 0, row: col, col, value: 1.0 });
        }
        let c = std::iter::once(0.0).chain(std::iter::repeat_n(1.0, n)).collect();
        SdpaProblem::new(c, vec![Block::Psd(n)], entries).unwrap()
    }

    /// Quarter-integer entries: every reduced sum is exact.
    fn quarters(n: usize, seed: u64) -> DMatrix<f64> {
        let mut state = seed;
        let mut next = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((state >> 33) % 17) as f64 / 4.0 - 2.0
        };
        let mut w = DMatrix::zeros(n, n);
        for col in 0..n {
            for row in 0..=col {
                let v = next();
                w[(row, col)] = v;
                w[(col, row)] = v;
            }
        }
        w
    }

    /// The reduced data are `VᵀFᵢV` (constraint k dropped): for `Z = B Bᵀ`,
    /// `tr(F'ᵢ Z) = tr(Fᵢ V Z Vᵀ)` for every `i`, and `tr(F_k V Z Vᵀ) = 0`.
    #[test]
    fn the_reduced_problem_is_the_original_on_the_face() {
        for (n, seed) in [(2, 1), (3, 2), (5, 3), (8, 4)] {
            let p = gpp_like(&quarters(n, seed));
            let face = p.data_face().expect("𝟙𝟙ᵀ with c = 0 exposes a face");
            assert_eq!((face.constraint, face.block, face.pivot), (1, 0, 0));
            let r = p.reduced(&face).unwrap().expect("quarter-integer data reduce exactly");
            assert_eq!((r.m(), r.blocks()[0]), (n, Block::Psd(n - 1)));
            let b = quarters(n - 1, seed + 10) + DMatrix::identity(n - 1, n - 1);
            let z = vec![BlockValue::Dense(&b * b.transpose())];
            let lifted = SdpaProblem::lift_dual(&face, &z);
            let (on_face, reduced) = (p.inner_products(&lifted), r.inner_products(&z));
            assert!(on_face[1].abs() < 1e-12, "tr(F_k Y) = {}", on_face[1]);
            let original: Vec<f64> = std::iter::once(on_face[0]).chain(on_face[2..].iter().copied()).collect();
            for (a, b) in original.iter().zip(&reduced) {
                assert!((a - b).abs() <= 1e-12 * (1.0 + a.abs()), "{original:?} vs {reduced:?}");
            }
        }
    }

    /// A reduced entry that is not an exact sum (0.1 + 0.2) refuses the reduction; data that
    /// are not `a u uᵀ` with `u ∈ {0, ±1}ⁿ` (also when padded by explicit zeros), or whose cost
    /// is not 0, expose no face.
    #[test]
    fn inexact_or_other_data_are_not_reduced() {
        let mut w = DMatrix::zeros(3, 3);
        w[(0, 0)] = 0.1;
        w[(1, 2)] = 0.2;
        w[(2, 1)] = 0.2;
        let p = gpp_like(&w);
        assert_eq!(p.reduced(&p.data_face().unwrap()).unwrap(), None);
        let mut halves = p.entries.clone();
        halves.iter_mut().filter(|e| e.matrix == 1 && e.row == 0 && e.col == 1).for_each(|e| e.value = 0.5);
        assert_eq!(SdpaProblem::new(p.c.clone(), p.blocks.clone(), halves).unwrap().data_face(), None);
        // [[1, 1], [1, 0]] padded by an explicit 0 at (3, 3): indefinite, so not a face, though
        // its entry count is that of u = (1, 1, 0)'s support.
        let indefinite = vec![
            Entry { matrix: 1, block: 0, row: 0, col: 0, value: 1.0 },
            Entry { matrix: 1, block: 0, row: 0, col: 1, value: 1.0 },
            Entry { matrix: 1, block: 0, row: 2, col: 2, value: 0.0 },
            Entry { matrix: 2, block: 0, row: 1, col: 1, value: 1.0 },
        ];
        assert_eq!(SdpaProblem::new(vec![0.0, 1.0], vec![Block::Psd(3)], indefinite).unwrap().data_face(), None);
        let mut cost = p.c.clone();
        cost[0] = 1.0;
        assert_eq!(SdpaProblem::new(cost, p.blocks.clone(), p.entries.clone()).unwrap().data_face(), None);
    }
}
