//! The SDPA format: parse/write round trips, typed errors naming the line, closed-form optima
//! and certificates, and export of a modelled problem re-solved as an SDPA file.

use crate::common::*;
use lmi::sdpa::{Block, Entry, SdpaOutcome, SdpaTolerances};
use lmi::*;
use nalgebra::DMatrix;
use proptest::prelude::*;

fn solve(text: &str) -> lmi::sdpa::SdpaSolution {
    SdpaProblem::parse(text).unwrap().solve(&SolverSettings::default(), &SdpaTolerances::default()).unwrap()
}

/// `min x` s.t. `[[x, 1], [1, x]] ⪰ 0` (block 1: `F₁ = I`, `F₀ = [[0, −1], [−1, 0]]`) and
/// `x ≥ 0.5` (diagonal block 2). `λ_min = x − 1`, so the optimum is 1; the dual
/// `max −2Y₁₂ + 0.5y` s.t. `tr Y + y = 1` attains 1 at `Y = [[½, −½], [−½, ½]]`, `y = 0`.
const CLOSED_FORM: &str = "\"closed form: optimum 1
* a second comment style
1 =mdim
2 =nblocks
{2, -1}
1.0
0 1 1 2 -1.0
1 1 1 1 1
1 1 2 2 1
0 2 1 1 0.5
1 2 1 1 1
";

#[test]
fn closed_form_optimum_is_verified_from_both_sides() {
    let s = solve(CLOSED_FORM);
    assert_eq!(s.outcome, SdpaOutcome::Optimal, "{s:?}");
    let o = s.optimality().unwrap();
    // Clarabel's gap tolerance is 1e-8 relative; the check's 1e-7.
    assert!((o.primal_objective - 1.0).abs() < 1e-7 && (o.dual_objective - 1.0).abs() < 1e-7, "{o:?}");
    assert!(s.upper_bound().unwrap() >= 1.0 - 1e-7 && s.lower_bound().unwrap() <= 1.0 + 1e-7);
}

#[test]
fn infeasible_and_unbounded_problems_have_checked_certificates() {
    // x ≥ 1 and −x ≥ 0: no x. (Diagonal block: F₁ = diag(1, −1), F₀ = diag(1, 0).)
    let infeasible = "1\n1\n-2\n1\n0 1 1 1 1\n1 1 1 1 1\n1 1 2 2 -1\n";
    let s = solve(infeasible);
    assert_eq!(s.outcome, SdpaOutcome::PrimalInfeasible, "{s:?}");
    let f = s.farkas.unwrap();
    assert!(f.verified && f.f0_inner > 0.0 && f.radius >= 1e4, "{f:?}");
    // min −x s.t. x ≥ 0: unbounded, so the dual (tr(F₁Y) = −1 with F₁ = 1, Y ≥ 0) is infeasible.
    let unbounded = "1\n1\n-1\n-1\n1 1 1 1 1\n";
    let s = solve(unbounded);
    assert_eq!(s.outcome, SdpaOutcome::DualInfeasible, "{s:?}");
    let r = s.ray.unwrap();
    assert!(r.verified && r.radius >= 1e4, "{r:?}");
    assert!(s.upper_bound().is_none() && s.lower_bound().is_none());
}

/// Tight tolerances the solver cannot meet: the outcome must not be called optimal, and the
/// numbers that failed are there to read. The optimal value is then enclosed rigorously
/// (perturbed problems, `lmi::sdpa::enclosure`): the closed-form optimum 1 lies inside, and the
/// width is the perturbation's loss, about `η (tr X* + tr Y*)` with `η = 1e-8 · (1 + max|data|)`.
#[test]
fn unmet_tolerances_are_reported_with_a_proved_enclosure() {
    let tight = SdpaTolerances { feasibility: 0.0, gap: 0.0, infeasibility_radius: 1e4 };
    let p = SdpaProblem::parse(CLOSED_FORM).unwrap();
    let s = p.solve(&SolverSettings::default(), &tight).unwrap();
    assert_eq!(s.outcome, SdpaOutcome::Enclosed, "{s:?}");
    let o = s.optimality().unwrap();
    assert!(!o.verified() && o.gap_tolerance == 0.0);
    let e = s.enclosure.as_ref().unwrap();
    let (lower, upper) = (e.lower.unwrap(), e.upper.unwrap());
    assert!(lower.value <= 1.0 && 1.0 <= upper.value, "{e:?}");
    assert!(e.width().unwrap() < 1e-6, "{e:?}");
    assert!(lower.min_eig >= 0.0 && upper.min_eig >= 0.0 && e.gram_min_eig.unwrap() > 0.0);
    assert_eq!((s.lower_bound(), s.upper_bound()), (Some(lower.value), Some(upper.value)));
}

/// `min x₁` s.t. `diag(x₁ − 1, x₂) ⪰ 0` (optimum 1): its dual `Y₁₁ = 1`, `Y₂₂ = 0` has no
/// strictly feasible point, so no perturbed dual exists and the lower side cannot be proved;
/// the upper side is (any `x₁ > 1`, `x₂ > 0`). Not enclosed, not optimal at tolerance 0.
#[test]
fn a_dual_without_interior_leaves_the_lower_bound_unproved() {
    let text = "2\n1\n2\n1.0 0.0\n0 1 1 1 1.0\n1 1 1 1 1.0\n2 1 2 2 1.0\n";
    let tight = SdpaTolerances { feasibility: 0.0, gap: 0.0, infeasibility_radius: 1e4 };
    let s = SdpaProblem::parse(text).unwrap().solve(&SolverSettings::default(), &tight).unwrap();
    assert_eq!(s.outcome, SdpaOutcome::Unverified, "{s:?}");
    let e = s.enclosure.as_ref().unwrap();
    assert!(e.lower.is_none(), "{e:?}");
    let upper = e.upper.expect("a proved upper bound");
    assert!(upper.value >= 1.0 && upper.value < 1.0 + 1e-5, "{e:?}");
    assert!(e.perturbed_solves > 0);
    // The optimal x* = (1, 0) has tr X(x*) = 0, inside any trace bound: the conditional bound
    // holds here, and is close.
    let conditional = e.conditional_lower.as_ref().expect("a conditional lower bound");
    assert!(conditional.value <= 1.0 && conditional.value > 1.0 - 1e-4 && conditional.min_eig < 0.0, "{conditional:?}");
}

/// A tolerance check whose dual objective lies above a proved upper bound (by more than its
/// gap tolerance) is not admitted, so the outcome cannot be `optimal` (SDPLIB's hinf4); one
/// inside the enclosure is.
#[test]
fn checks_contradicted_by_a_proved_bound_are_not_admitted() {
    let s = solve(CLOSED_FORM);
    let check = s.optimality().unwrap();
    let mut e = s.enclosure.clone().unwrap();
    assert!(e.admits(&check), "{e:?} {check:?}");
    let upper = e.upper.as_mut().unwrap();
    upper.value = check.dual_objective - 2.0 * check.gap_tolerance;
    assert!(!e.admits(&check));
    assert!(lmi::sdpa::Enclosure::default().admits(&check), "no proved bound contradicts nothing");
}

#[test]
fn parse_errors_name_the_line() {
    let cases: &[(&str, usize, &str)] = &[
        ("", 1, "ends before m"),
        ("x\n", 1, "not an integer"),
        ("1\n0\n", 2, "at least one"),
        ("1\n1\n0\n", 3, "size 0"),
        ("1\n1\n99999999999\n", 3, "largest accepted"),
        ("1\n1\n-99999999999\n", 3, "largest accepted"),
        // Size limits (docs/sdplib.md#size-limits): m, one block's side, the PSD total.
        ("3001\n", 1, "at most 3000"),
        ("1\n1\n2049\n", 3, "largest accepted"),
        ("1\n3\n2048 2048 1\n", 3, "in all"),
        ("1\n1\n2\n", 4, "ends before 1 entries of c"),
        ("1\n1\n2\nnan\n", 4, "not a finite number"),
        ("1\n1\n2\n1e999\n", 4, "not a finite number"),
        ("1\n1\n2\n1\n2 1 1 1 1\n", 5, "matrix number 2"),
        ("1\n1\n2\n1\n0 2 1 1 1\n", 5, "block number 2"),
        ("1\n1\n2\n1\n0 1 3 1 1\n", 5, "outside block 1"),
        ("1\n1\n2\n1\n0 1 2 1 1\n", 5, "below the diagonal"),
        ("1\n1\n-2\n1\n0 1 1 2 1\n", 5, "off the diagonal"),
        ("1\n1\n2\n1\n0 1 1 1\n", 5, "5 fields"),
        ("1\n1\n2\n1\n0 1 0 1 1\n", 5, "start at 1"),
        ("1\n1\n2\n1\n-1 1 1 1 1\n", 5, "negative"),
        ("1\n1\n2\n1\n0 1 1 1 1\n\n0 1 1 1 2\n", 7, "given twice"),
    ];
    for &(text, line, what) in cases {
        match SdpaProblem::parse(text) {
            Err(LmiError::SdpaParse { line: l, message }) => {
                assert_eq!(l, line, "{text:?}: {message}");
                assert!(message.contains(what), "{text:?}: '{message}' lacks '{what}'");
            }
            other => panic!("{text:?}: {other:?}"),
        }
    }
    let bad = SdpaProblem::new(vec![1.0], vec![Block::Psd(2)], vec![Entry { matrix: 0, block: 0, row: 1, col: 0, value: 1.0 }]);
    assert!(matches!(bad, Err(LmiError::SdpaInvalid { .. })), "{bad:?}");
}

fn problem_strategy() -> impl Strategy<Value = SdpaProblem> {
    let blocks = prop::collection::vec(prop_oneof![(1usize..5).prop_map(Block::Psd), (1usize..5).prop_map(Block::Diagonal)], 1..4);
    (1usize..5, blocks).prop_flat_map(|(m, blocks)| {
        let nb = blocks.len();
        let entry = (0..=m, 0..nb, 0usize..5, 0usize..5, -1e3f64..1e3);
        (prop::collection::vec(-10.0f64..10.0, m), Just(blocks), prop::collection::vec(entry, 0..30)).prop_map(|(c, blocks, raw)| {
            let entries = raw
                .into_iter()
                .map(|(matrix, block, i, j, value)| {
                    let n = blocks[block].side();
                    let (row, col) =
                        if matches!(blocks[block], Block::Diagonal(_)) { (i % n, i % n) } else { ((i % n).min(j % n), (i % n).max(j % n)) };
                    Entry { matrix, block, row, col, value }
                })
                .collect::<Vec<_>>();
            let mut seen = std::collections::HashSet::new();
            let entries = entries.into_iter().filter(|e| seen.insert((e.matrix, e.block, e.row, e.col))).collect();
            SdpaProblem::new(c, blocks, entries).unwrap().with_comments(vec!["generated".into()])
        })
    })
}

proptest! {
    #![proptest_config(proptest_config())]

    /// Writing then reading gives the same problem, bit for bit.
    #[test]
    fn write_then_parse_is_the_identity(p in problem_strategy()) {
        let text = p.to_sdpa_string();
        prop_assert_eq!(SdpaProblem::parse(&text).unwrap(), p);
    }
}

/// A modelled problem (Clarabel's documented SDP: min tr X s.t. X ⪰ 0, ⟨C, X⟩ = 1, optimum
/// 1/λ_max(C), known_optima.rs) exported through `SdpaExport` and re-solved from the file: the
/// same optimum by the second route (the SDPA reader and check), its lower bound proved.
#[test]
fn exported_problem_resolves_to_the_same_optimum() {
    let c = DMatrix::from_row_slice(3, 3, &[1.0, 2.0, 4.0, 2.0, 3.0, 5.0, 4.0, 5.0, 6.0]);
    let mut pb = Problem::new();
    let x = pb.symmetric("X", 3);
    pb.positive_definite("X >= 0", x.expr(), 0.0).unwrap();
    pb.bound("<C,X> = 1", x.expr().left_mul(&c).unwrap().trace().unwrap(), Relation::Eq, 1.0).unwrap();
    pb.bound("X00 <= 5", x.expr().entry(0, 0).unwrap(), Relation::Le, 5.0).unwrap();
    pb.minimize(x.expr().trace().unwrap()).unwrap();
    let dir = std::env::temp_dir().join(format!("lmi-sdpa-export-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let sink = std::sync::Arc::new(SdpaExport::new(&dir, "doc example").unwrap());
    let settings = SolverSettings { export: Some(sink.clone()), ..SolverSettings::default() };
    let direct = pb.solve(&settings).unwrap();
    assert_eq!(sink.count(), 1);
    let file = dir.join("0001-doc_example.dat-s");
    let names: Vec<String> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert_eq!(names, ["0001-doc_example.dat-s"], "written under a temporary name and renamed: nothing partial is left");
    let text = std::fs::read_to_string(&file).unwrap();
    assert!(text.contains("equality cone"), "{text}");
    let again = solve(&text);
    // SDPA has no equality: `<C,X> = 1` is written as a pair of opposite inequalities, so no x
    // is strictly feasible and no upper bound can be proved without tolerances. The checked
    // pair is ε-feasible at the optimum and the lower bound is proved: not called optimal.
    assert_eq!(again.outcome, SdpaOutcome::EpsilonFeasible, "{again:?}");
    let expected = 1.0 / lambda_max(&c);
    let lower = again.enclosure.as_ref().and_then(|e| e.lower).expect("a proved lower bound").value;
    assert!(lower <= expected && lower > expected - 1e-7, "{lower} vs {expected}");
    let o = again.optimality().unwrap();
    assert!((o.primal_objective - expected).abs() < 1e-7, "{o:?} vs {expected}");
    assert!((direct.objective.unwrap() - o.primal_objective).abs() < 1e-7);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A graph-partitioning SDP on three nodes (SDPLIB's gpp form): `max tr(W Y)` s.t. `Yᵢᵢ = 1`,
/// `tr(𝟙𝟙ᵀ Y) = 0`, `Y ⪰ 0`. Its only feasible `Y` is `(3/2) I − (1/2) 𝟙𝟙ᵀ`, so the optimum is
/// `(3/2) tr W − (1/2) 𝟙ᵀW𝟙 = 3 − 2 = 1` for this `W`. The dual has no interior (`Y𝟙 = 0`), which
/// the data state exactly, so it is solved on that face (`lmi::sdpa::facial`) and the lifted
/// points pass the check on the original data.
const GPP3: &str = "\"gpp on 3 nodes: optimum 1
4 =mdim
1 =nblocks
{3}
0 1 1 1
0 1 1 1 1
0 1 1 2 0.5
0 1 1 3 -0.25
0 1 2 2 2
0 1 2 3 0.75
0 1 3 3 -1
1 1 1 1 1
1 1 1 2 1
1 1 1 3 1
1 1 2 2 1
1 1 2 3 1
1 1 3 3 1
2 1 1 1 1
3 1 2 2 1
4 1 3 3 1
";

#[test]
fn a_face_exposed_by_the_data_is_reduced_and_the_lifted_optimum_verified() {
    let s = solve(GPP3);
    // Both sides are proved (the lower bound on the face, exactly), but the proved upper bound
    // (1 + 4.5e-7) lies more than the gap tolerance (3e-7) above the checked value: enclosed,
    // not optimal (the rule of `SdpaOutcome::Optimal`). The unreduced problem's ε-feasible
    // pair, by contrast, passes the check at 1 + 4.9e-4 (its dual has no interior), which is
    // why the face's points are kept.
    assert_eq!(s.outcome, SdpaOutcome::Enclosed, "{s:?}");
    let face = s.face.as_ref().expect("solved on the face");
    assert_eq!((face.constraint, face.block, &face.u), (1, 0, &vec![1.0; 3]));
    let route = s.route().unwrap();
    assert!(route.reduced && route.check.verified());
    // Gap and feasibility tolerances 1e-7 (relative to the data's scale, about 3): within 1e-6.
    let o = route.check;
    assert!((o.primal_objective - 1.0).abs() < 1e-6 && (o.dual_objective - 1.0).abs() < 1e-6, "{o:?}");
    // The lifted x, moved along Σ dᵢFᵢ = I, is proved feasible on the original data: a proved
    // upper bound at or above the optimum, within the check's tolerance of it.
    let e = s.enclosure.as_ref().unwrap();
    let upper = e.upper.expect("a proved upper bound");
    assert!(upper.value >= 1.0 && upper.value < 1.0 + 1e-5, "{e:?}");
    let lower = e.lower.expect("the face's proved lower bound");
    assert!(lower.value <= 1.0 && lower.value > 1.0 - 1e-9, "{e:?}");
}

/// The audit's false "OPTIMAL (verified)": `X(x) = [[0, x₁, 0], [x₁, x₂, 0], [0, 0, x₁ + 1]]`
/// forces `x₁ = 0`, so the primal optimum of `min x₁` is 0, while the dual's is −1 (a duality gap
/// of 1, no strictly feasible `x`). The solver's pair passes the tolerance check at −1 with
/// `x₂ ≈ 1.7e7`; no `x` with `X(x)` proved `⪰ 0` is near −1, so the outcome is ε-feasible.
#[test]
fn a_duality_gap_is_epsilon_feasible_not_optimal() {
    let s = solve("2\n1\n3\n1.0 0.0\n1 1 1 2 1.0\n1 1 3 3 1.0\n2 1 2 2 1.0\n0 1 3 3 -1.0\n");
    assert_eq!(s.outcome, SdpaOutcome::EpsilonFeasible, "{s:?}");
    assert!(!s.outcome.proved());
    // What is proved stays true: any proved upper bound is at least the primal optimum 0, any
    // proved lower bound at most the dual optimum −1.
    let e = s.enclosure.as_ref().unwrap();
    assert!(e.upper.is_none_or(|u| u.value >= 0.0) && e.lower.is_none_or(|l| l.value <= -1.0 + 1e-12), "{e:?}");
    assert!(s.epsilon_upper().is_some_and(|v| (v + 1.0).abs() < 1e-6), "the ε-feasible x sits at the dual's −1");
}

/// The audit's false "DUAL INFEASIBLE (verified ray)": `F₁ = diag(1e10, 0)`, `F₂ = diag(0,
/// 1e-10)`, `c = (1, 1)`; `Y = [[1e-10, −1], [−1, 1e10]]` is dual feasible (`tr(F₁Y) = tr(F₂Y) = 1`,
/// `Y ⪰ 0`, trace 1e10). The ray excludes only the `Y` of smaller trace: its own status.
#[test]
fn a_ray_that_excludes_only_small_y_is_not_dual_infeasibility() {
    let s = solve("2\n1\n2\n1.0 1.0\n1 1 1 1 1e10\n2 1 2 2 1e-10\n0 1 1 2 -1.0\n");
    assert_ne!(s.outcome, SdpaOutcome::DualInfeasible, "{s:?}");
    if let Some(r) = s.ray {
        assert!(!r.proved && r.radius <= 1e10 * (1.0 + 1e-9), "a feasible Y of trace 1e10 exists: {r:?}");
        assert_eq!(s.outcome, if r.verified { SdpaOutcome::NoDualPointWithin } else { SdpaOutcome::Unverified });
    }
}

/// The audit's false "PRIMAL INFEASIBLE (verified certificate)": `X(x) = [[1e-12 x, 1], [1,
/// 1e-12 x]]` is `⪰ 0` for every `x ≥ 1e12`. The Farkas certificate excludes only `|x| < R`.
#[test]
fn a_farkas_certificate_with_a_radius_is_not_infeasibility() {
    let s = solve("1\n1\n2\n1.0\n1 1 1 1 1e-12\n1 1 2 2 1e-12\n0 1 1 2 -1.0\n");
    assert_ne!(s.outcome, SdpaOutcome::PrimalInfeasible, "{s:?}");
    if let Some(f) = s.farkas {
        assert!(!f.proved && f.radius <= 1e12 * (1.0 + 1e-9), "x = 1e12 is feasible: {f:?}");
        assert_eq!(s.outcome, if f.verified { SdpaOutcome::NoPrimalPointWithin } else { SdpaOutcome::Unverified });
    }
}

/// The same families at 1e12 and 1e14 (the audit's variants) claim no infeasibility either.
#[test]
fn scaled_variants_claim_no_infeasibility() {
    for k in [12, 14] {
        let ray = format!("2\n1\n2\n1.0 1.0\n1 1 1 1 1e{k}\n2 1 2 2 1e-{k}\n0 1 1 2 -1.0\n");
        let s = solve(&ray);
        assert!(!matches!(s.outcome, SdpaOutcome::DualInfeasible | SdpaOutcome::PrimalInfeasible), "1e{k}: {s:?}");
    }
}
