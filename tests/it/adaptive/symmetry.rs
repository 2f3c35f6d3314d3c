//! The adaptive certificate's reduced solve (`Form::Symmetric`: one vertex per orbit of the box's
//! sign flips, `P` block-diagonal over the sign classes) against the full form, and the bound
//! search's accuracy against reference solves at the solver's tight default tolerances
//! (docs/adaptive.md#symmetry, #solver-tolerances-and-scaling).

use uuvlmi::{
    app::adaptive::{check_adaptive, AdaptiveRequest},
    bound_at_alpha, bound_at_alpha_in, check_stability_in, AugmentedAxis, BasisBox, BoundOptions, Form, Graph, InputBounds, Scenario,
    UpdateLaw,
};

fn example2_axis(graph: &str) -> (AugmentedAxis, BasisBox, InputBounds) {
    let graph = Graph::from_path(format!("examples/graphs/{graph}.json")).expect("graph");
    let (kp, kv) = (1.5, 3.0);
    let law = UpdateLaw { r: 0.1, rho1: 6.0, rho2: 2.0, p12: 1.0 / (2.0 * kp), p22: (1.0 + kp) / (2.0 * kp * kv) };
    let axis = AugmentedAxis::new(&graph, kp, kv, &law, 0.1, 2);
    (axis, BasisBox { lower: vec![-1.0; 2], upper: vec![1.0; 2] }, InputBounds::nominal(0.6, 0.155))
}

fn worst(position: &[f64]) -> f64 {
    position.iter().copied().fold(0.0, f64::max)
}

/// The premise of the reduction, on the matrices themselves: flipping the sign of one basis
/// function `φ_k` is the state change that negates the estimates `ŵ_{i,k}`, which leaves the
/// output `y = C x` alone: `M(φ') = T M(φ) T` for `A`, `T M(φ)` for `B_d`, `B_f`, `C T = C`.
#[test]
fn sign_flip_of_a_basis_function_is_a_state_change() {
    let (axis, _, _) = example2_axis("triangle-two");
    let (n, m) = (axis.n, axis.m);
    let phi = [0.37, -0.81];
    for k in 0..m {
        let mut flipped = phi;
        flipped[k] = -flipped[k];
        let t = nalgebra::DMatrix::from_fn(axis.dim(), axis.dim(), |i, j| match (i == j, i >= 2 * n && (i - 2 * n) % m == k) {
            (true, true) => -1.0,
            (true, false) => 1.0,
            _ => 0.0,
        });
        let close = |a: &nalgebra::DMatrix<f64>, b: &nalgebra::DMatrix<f64>| (a - b).amax() <= 1e-12 * (1.0 + b.amax());
        assert!(close(&axis.a.at(&flipped), &(&t * axis.a.at(&phi) * &t)), "A, flip {k}");
        assert!(close(&axis.bd.at(&flipped), &(&t * axis.bd.at(&phi))), "B_d, flip {k}");
        assert!(close(&axis.bf.at(&flipped), &(&t * axis.bf.at(&phi))), "B_f, flip {k}");
        assert!(close(&(&axis.c * &t), &axis.c), "C, flip {k}");
    }
    let basis = BasisBox { lower: vec![-1.0, 0.0, 1.0], upper: vec![1.0, 0.0, 1.0] };
    assert_eq!(basis.vertices().len(), 2);
    assert_eq!(basis.orbit_vertices(), vec![vec![1.0, 0.0, 1.0]]);
    let lopsided = BasisBox { lower: vec![-1.0, -0.5], upper: vec![1.0, 2.0] };
    assert_eq!(lopsided.orbit_vertices(), vec![vec![1.0, -0.5], vec![1.0, 2.0]]);
}

/// The reduced solve certifies what the full one does, its point passes the full form's check at
/// every vertex (the reports list all four), and its bound is the full form's optimum solved
/// directly at the solver's default tolerances, to 0.5 %, at three decay rates on three graphs
/// (one, two and three informed vehicles).
#[test]
fn symmetric_form_matches_the_full_form() {
    let solver = lmi::SolverSettings::default();
    let reference = BoundOptions { form: Form::Full, search_tolerances: false };
    for graph in ["path-end", "triangle-two", "path-all"] {
        let (axis, basis, inputs) = example2_axis(graph);
        for order in [0, 1] {
            let full = check_stability_in(&axis, &basis, order, Form::Full, &solver).expect("full");
            let reduced = check_stability_in(&axis, &basis, order, Form::Symmetric, &solver).expect("reduced");
            assert!(full.certified && reduced.certified, "{graph} order {order}");
            assert_eq!(reduced.conditions.len(), full.conditions.len(), "{graph}: the full form's conditions");
            assert!(reduced.conditions.iter().all(|c| c.satisfied), "{graph}");
        }
        let sigma = uuvlmi::tracking_decay_rate(&axis_graph(graph), 1.5, 3.0, 0.1).expect("decay").exact;
        for k in [0.6, 1.0, 1.2] {
            let alpha = k * sigma;
            let direct = bound_at_alpha_in(&axis, &basis, inputs, 1, alpha, reference, &solver).expect("solve").expect("full bound");
            let reduced = bound_at_alpha(&axis, &basis, inputs, 1, alpha, &solver).expect("solve").expect("reduced bound");
            let (d, r) = (worst(&direct.position), worst(&reduced.position));
            assert!((r - d).abs() <= 5e-3 * d, "{graph} alpha {alpha}: reduced {r} m, full {d} m");
        }
    }
}

fn axis_graph(graph: &str) -> Graph {
    Graph::from_path(format!("examples/graphs/{graph}.json")).expect("graph")
}

/// The loop is linear, so the bound for inputs `s d` is `s` times the bound for `d`: the solves
/// are posed for inputs rescaled from a first guess (and repeated when the optimum lands outside
/// `T_WINDOW`), and the certified bound follows the inputs over eight decades to 0.5 %.
#[test]
fn bound_scales_with_the_inputs() {
    let solver = lmi::SolverSettings::default();
    let (axis, basis, inputs) = example2_axis("path-all");
    let base = worst(&bound_at_alpha(&axis, &basis, inputs, 1, 0.5, &solver).expect("solve").expect("bound").position);
    for s in [1e-4, 1e-2, 10.0, 1e4] {
        let scaled = InputBounds::nominal(s * inputs.a_max, s * inputs.delta_max);
        let b = worst(&bound_at_alpha(&axis, &basis, scaled, 1, 0.5, &solver).expect("solve").expect("bound").position);
        assert!((b - s * base).abs() <= 5e-3 * s * base, "inputs x {s}: {b} m, expected {} m", s * base);
    }
}

/// The whole certificate on the all-informed graph, where the search's optimum is far below 1 at
/// the former fixed input scaling: its bound is within 0.5 % of the best over a grid of decay
/// rates solved in full at the solver's default tolerances, combined over the two axes.
#[test]
fn bound_search_reaches_the_tight_optimum_on_path_all() {
    let mut s = Scenario::from_path("examples/paper-example2.json").expect("scenario");
    s.graph = axis_graph("path-all");
    let request = AdaptiveRequest::new(s.graph.clone(), &s.gains, 0.1, Some(1), Some((&s, "Example 2".into())), None).expect("request");
    let report = check_adaptive(&request).expect("certificate");
    let found = report.ultimate_bound.expect("bound").position_m;
    let solver = lmi::SolverSettings::default();
    let reference = BoundOptions { form: Form::Full, search_tolerances: false };
    let mut best = f64::INFINITY;
    for alpha in [0.45, 0.5, 0.55, 0.6] {
        let mut squares = vec![0.0; s.graph.n()];
        for a in &report.axes {
            let axis =
                AugmentedAxis::new(&request.graph, request.kp, request.kv, &request.law, request.tau, a.target.basis_box.lower.len());
            let b = bound_at_alpha_in(&axis, &a.target.basis_box, a.target.inputs, 1, alpha, reference, &solver)
                .expect("solve")
                .expect("bound");
            squares.iter_mut().zip(&b.position).for_each(|(q, p)| *q += p * p);
        }
        best = best.min(squares.iter().copied().fold(0.0, f64::max).sqrt());
    }
    assert!(found <= 1.005 * best, "search {found} m, grid of full tight solves {best} m");
    assert!(found >= 0.995 * best, "search {found} m below the grid's {best} m by more than the tolerance");
}
