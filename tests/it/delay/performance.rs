//! The exact decay rate and L2 gain of the nominal tracking loop (`uuvlmi::performance`)
//! against second routes: closed forms at τ = 0, the exact delay margin (α = 0 there), and a
//! time-domain integration of the delay equation (the envelope's slope; the mean-square ratio
//! of a sinusoid at the peak frequency along the worst input direction).

use nalgebra::DMatrix;
use num_complex::Complex64 as C;
use proptest::prop_assert;
use uuvlmi::{tracking_decay_rate, tracking_exact_margin, tracking_l2_gain, tracking_sensitivity, DelayMargin, Graph};

use crate::common::example;

fn graph(name: &str) -> Graph {
    Graph::from_path(example(&format!("graphs/{name}.json"))).unwrap()
}

/// Eigenvalues of H = L + B (symmetric).
fn h_eigenvalues(g: &Graph) -> Vec<f64> {
    nalgebra::SymmetricEigen::new(g.h()).eigenvalues.iter().copied().collect()
}

#[test]
fn at_zero_delay_the_decay_rate_is_the_slowest_mode_of_h() {
    for (name, g) in crate::common::shipped_topologies() {
        for (kp, kv) in [(1.5, 3.0), (0.4, 0.5), (5.0, 1.0)] {
            // Modes s² + Kv λ s + Kp λ = 0, λ ∈ spec(H).
            let slowest = h_eigenvalues(&g)
                .iter()
                .map(|&l| {
                    let disc = C::new((kv * l) * (kv * l) - 4.0 * kp * l, 0.0).sqrt();
                    -((C::new(-kv * l, 0.0) + disc) / 2.0).re
                })
                .fold(f64::INFINITY, f64::min);
            let alpha = tracking_decay_rate(&g, kp, kv, 0.0).unwrap().exact;
            // Newton on det T converges to machine precision; 1e-9 leaves room for the
            // eigenvalues of H.
            assert!((alpha - slowest).abs() <= 1e-9 * slowest.max(1.0), "{name} ({kp}, {kv}): {alpha} vs {slowest}");
        }
    }
}

#[test]
fn at_the_exact_margin_the_decay_rate_is_zero_and_beyond_it_negative() {
    for (name, g) in crate::common::shipped_topologies() {
        let (kp, kv) = (1.5, 3.0);
        let DelayMargin::Finite { tau, .. } = tracking_exact_margin(&g, kp, kv).unwrap().margin else { continue };
        let at = tracking_decay_rate(&g, kp, kv, tau).unwrap();
        // The margin's crossing is confirmed to a relative residual of 1e-8, so the root sits
        // within ~1e-8 of the axis.
        assert!(at.exact.abs() <= 1e-6, "{name}: alpha at the margin {tau} is {}", at.exact);
        assert!(tracking_decay_rate(&g, kp, kv, 1.05 * tau).unwrap().exact < 0.0, "{name}");
        assert!(tracking_decay_rate(&g, kp, kv, 0.5 * tau).unwrap().exact > 0.0, "{name}");
        let gain = tracking_l2_gain(&g, kp, kv, 1.05 * tau, 0.0, &tracking_decay_rate(&g, kp, kv, 1.05 * tau).unwrap()).unwrap();
        assert_eq!(gain.exact, None, "{name}: an unstable loop has no finite gain");
    }
}

/// The delay equation Ë = −Kp(L E + B E(t−τ)) − Kv(L Ė + B Ė(t−τ)) + w(t) by RK4 with
/// dt = τ/steps_per_delay, the delayed values at half steps by cubic Hermite interpolation of
/// the stored grid (so the scheme stays fourth order). Returns E_p, the feedback acceleration u
/// and w at the grid points.
struct Integration {
    dt: f64,
    positions: Vec<Vec<f64>>,
    efforts: Vec<Vec<f64>>,
}

/// The loop being integrated: graph and gains Kp, Kv, delay τ.
struct Loop<'a> {
    g: &'a Graph,
    kp: f64,
    kv: f64,
    tau: f64,
}

fn integrate(lp: &Loop, dt: f64, duration: f64, w: &dyn Fn(f64) -> Vec<f64>, e0: &[f64]) -> Integration {
    let Loop { g, kp, kv, tau } = *lp;
    let n = g.n();
    let (l, b) = (g.laplacian(), g.informed().clone());
    let lag = (tau / dt).round() as usize;
    assert!((lag as f64 * dt - tau).abs() < 1e-12, "tau must be a multiple of dt");
    let feedback = |x: &[f64], xd: &[f64]| -> Vec<f64> {
        (0..n)
            .map(|i| {
                let (mut p, mut v) = (b[i] * xd[i], b[i] * xd[n + i]);
                for j in 0..n {
                    p += l[(i, j)] * x[j];
                    v += l[(i, j)] * x[n + j];
                }
                -kp * p - kv * v
            })
            .collect()
    };
    let rhs = |t: f64, x: &[f64], xd: &[f64]| -> Vec<f64> {
        let u = feedback(x, xd);
        let wt = w(t);
        (0..2 * n).map(|k| if k < n { x[n + k] } else { u[k - n] + wt[k - n] }).collect()
    };
    let steps = (duration / dt).round() as usize;
    // History: states and derivatives at grid points k = 0.. (index k ↔ t = (k − lag) dt).
    let mut states: Vec<Vec<f64>> = vec![e0.to_vec(); lag + 1];
    let mut slopes: Vec<Vec<f64>> = vec![vec![0.0; 2 * n]; lag + 1];
    let delayed = |states: &[Vec<f64>], slopes: &[Vec<f64>], k: usize, half: bool| -> Vec<f64> {
        if !half {
            return states[k].clone();
        }
        // Hermite at the midpoint: (y0 + y1)/2 + dt (m0 − m1)/8.
        (0..2 * n).map(|q| 0.5 * (states[k][q] + states[k + 1][q]) + dt * (slopes[k][q] - slopes[k + 1][q]) / 8.0).collect()
    };
    let mut out = Integration { dt, positions: Vec::new(), efforts: Vec::new() };
    for step in 0..steps {
        let t = step as f64 * dt;
        let k = states.len() - 1;
        let x = states[k].clone();
        let d0 = delayed(&states, &slopes, k - lag, false);
        let dh = delayed(&states, &slopes, k - lag, true);
        let d1 = delayed(&states, &slopes, k + 1 - lag, false);
        let k1 = rhs(t, &x, &d0);
        *slopes.last_mut().unwrap() = k1.clone();
        out.positions.push(x[..n].to_vec());
        out.efforts.push(feedback(&x, &d0));
        let add = |a: &[f64], s: f64, d: &[f64]| a.iter().zip(d).map(|(a, d)| a + s * d).collect::<Vec<f64>>();
        let k2 = rhs(t + dt / 2.0, &add(&x, dt / 2.0, &k1), &dh);
        let k3 = rhs(t + dt / 2.0, &add(&x, dt / 2.0, &k2), &dh);
        let k4 = rhs(t + dt, &add(&x, dt, &k3), &d1);
        let next: Vec<f64> = (0..2 * n).map(|q| x[q] + dt / 6.0 * (k1[q] + 2.0 * k2[q] + 2.0 * k3[q] + k4[q])).collect();
        states.push(next);
        slopes.push(vec![0.0; 2 * n]);
    }
    out
}

#[test]
fn the_decay_rate_is_the_slope_of_the_simulated_envelope() {
    let (kp, kv, tau) = (1.5, 3.0, 0.1);
    for name in ["path-end", "path-ends", "triangle-one"] {
        let g = graph(name);
        let decay = tracking_decay_rate(&g, kp, kv, tau).unwrap();
        let alpha = decay.exact;
        let n = g.n();
        let e0: Vec<f64> = (0..2 * n).map(|k| if k < n { 1.0 + k as f64 } else { 0.0 }).collect();
        // Envelope: the largest |E_p| over windows of one period of the rightmost root (or 1/α).
        let im = decay.rightmost_roots[0].im;
        let window = if im > 1e-6 { 2.0 * std::f64::consts::PI / im } else { 1.0 / alpha };
        let horizon = 80.0 / alpha + 2.0 * window;
        let run = integrate(&Loop { g: &g, kp, kv, tau }, tau / 20.0, horizon, &|_| vec![0.0; n], &e0);
        let envelope = |t: f64| {
            let (a, b) = ((t / run.dt) as usize, ((t + window) / run.dt) as usize);
            run.positions[a..b].iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()))
        };
        // t2 − t1 a whole number of periods: the window maxima then sit at the same phase.
        let periods = (40.0 / alpha / window).round().max(1.0);
        let (t1, t2) = (40.0 / alpha, 40.0 / alpha + periods * window);
        let slope = (envelope(t1).ln() - envelope(t2).ln()) / (t2 - t1);
        // Measured: 1e-8 (path-end) and 1e-7 (triangle-one) relative; on path-ends the next root
        // is only 4 % faster (−0.5269 vs −0.5488) and its share still tilts the slope by 0.4 %.
        assert!((slope - alpha).abs() <= 0.01 * alpha, "{name}: envelope slope {slope} vs exact decay rate {alpha}");
    }
}

/// `G(jω) = [T⁻¹; β(s²T⁻¹ − I)]`, assembled here from the sensitivity.
fn response(g: &Graph, kp: f64, kv: f64, tau: f64, beta: f64, omega: f64) -> DMatrix<C> {
    let t_inv = tracking_sensitivity(g, kp, kv, tau, omega).unwrap();
    let n = g.n();
    let s2 = C::new(-omega * omega, 0.0);
    let mut m = DMatrix::<C>::zeros(2 * n, n);
    m.view_mut((0, 0), (n, n)).copy_from(&t_inv);
    m.view_mut((n, 0), (n, n)).copy_from(&((&t_inv * s2 - DMatrix::<C>::identity(n, n)) * C::new(beta, 0.0)));
    m
}

#[test]
fn the_l2_gain_is_the_largest_value_of_a_dense_frequency_grid() {
    let (kp, kv, tau) = (1.5, 3.0, 0.1);
    for (name, g) in crate::common::shipped_topologies() {
        for beta in [0.0, 1.0] {
            let decay = tracking_decay_rate(&g, kp, kv, tau).unwrap();
            let gain = tracking_l2_gain(&g, kp, kv, tau, beta, &decay).unwrap();
            let (value, top) = (gain.exact.unwrap(), gain.omega_bound.unwrap());
            let brute = (0..=20_000)
                .map(|k| response(&g, kp, kv, tau, beta, top * k as f64 / 20_000.0).singular_values().max())
                .fold(0.0f64, f64::max);
            // The sweep's refined peak is at least every grid value, and a 20,000-point grid
            // lands within (top/20,000)² · curvature of the peak.
            assert!(value >= brute * (1.0 - 1e-12), "{name} beta {beta}: sweep {value} below the grid's {brute}");
            assert!(value <= brute * (1.0 + 1e-4), "{name} beta {beta}: sweep {value} vs grid {brute}");
        }
    }
}

#[test]
fn a_sinusoid_at_the_peak_along_the_worst_direction_is_amplified_by_the_gain() {
    let (kp, kv, tau) = (1.5, 3.0, 0.1);
    for (name, beta) in [("path-end", 0.0), ("triangle-two", 1.0)] {
        let g = graph(name);
        let n = g.n();
        let decay = tracking_decay_rate(&g, kp, kv, tau).unwrap();
        let gain = tracking_l2_gain(&g, kp, kv, tau, beta, &decay).unwrap();
        let (value, omega) = (gain.exact.unwrap(), gain.peak_omega.unwrap());
        // The worst input direction: the top right singular vector of G(jω*).
        let svd = response(&g, kp, kv, tau, beta, omega).svd(false, true);
        let top = (0..n).max_by(|&a, &b| svd.singular_values[a].total_cmp(&svd.singular_values[b])).unwrap();
        let v: Vec<C> = (0..n).map(|j| svd.v_t.as_ref().unwrap()[(top, j)].conj()).collect();
        let w = |t: f64| v.iter().map(|vj| (*vj * C::from_polar(1.0, omega * t)).re).collect::<Vec<f64>>();
        let period = 2.0 * std::f64::consts::PI / omega.max(1e-3);
        // Settle for 40/α, then average over 5 periods; dt a divisor of τ.
        let settle = 40.0 / decay.exact;
        let dt = tau / 20.0;
        let run = integrate(&Loop { g: &g, kp, kv, tau }, dt, settle + 5.0 * period, &w, &vec![0.0; 2 * n]);
        let from = (settle / dt) as usize;
        let to = from + (5.0 * period / dt) as usize;
        let (mut out, mut inp) = (0.0, 0.0);
        for k in from..to {
            let t = k as f64 * dt;
            out += run.positions[k].iter().map(|e| e * e).sum::<f64>() + beta * beta * run.efforts[k].iter().map(|u| u * u).sum::<f64>();
            inp += w(t).iter().map(|x| x * x).sum::<f64>();
        }
        let measured = (out / inp).sqrt();
        // RK4 at τ/20 with Hermite delayed values, the transient after 40/α and five periods of
        // averaging leave ~5e-6 (measured); 1e-4 keeps a margin.
        assert!((measured - value).abs() <= 1e-4 * value, "{name}: simulated {measured} vs exact gain {value} at omega {omega}");
    }
}

#[test]
fn the_performance_command_reports_json_exits_by_stability_and_names_bad_flags() {
    let (g, gains) = (example("graphs/path-end.json"), example("gains/paper-example2.json"));
    let run = |tau: &str, beta: &str| {
        crate::common::uuvlmi(&["performance", "--graph", &g, "--gains", &gains, "--tau", tau, "--effort-weight", beta, "--json"])
    };
    let o = run("0.1", "1");
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let lib = tracking_decay_rate(&graph("path-end"), 1.5, 3.0, 0.1).unwrap();
    assert_eq!(v["decay_rate"]["exact"].as_f64(), Some(lib.exact));
    for key in ["exact", "certified", "order", "rightmost_roots"] {
        assert!(v["decay_rate"].get(key).is_some(), "decay_rate.{key}");
    }
    for key in ["exact", "certified", "order", "peak_omega", "effort_weight"] {
        assert!(v["l2_gain"].get(key).is_some(), "l2_gain.{key}");
    }
    assert_eq!(v["l2_gain"]["effort_weight"].as_f64(), Some(1.0));
    // Beyond the exact margin (1.342 s): exit 1, infinite gain.
    let o = run("2", "0");
    assert_eq!(o.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["l2_gain"]["exact"].is_null() && v["decay_rate"]["exact"].as_f64().unwrap() < 0.0);
    for (tau, beta, flag) in [("-1", "0", "--tau"), ("0.1", "-1", "--effort-weight"), ("nan", "0", "--tau")] {
        let o = run(tau, beta);
        assert_eq!(o.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&o.stderr).contains(flag), "{}", String::from_utf8_lossy(&o.stderr));
    }
    // A delay the discretization cannot resolve is refused, not answered.
    let o = run("1000", "0");
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("too long"), "{}", String::from_utf8_lossy(&o.stderr));
}

/// The certified decay rate (Bessel–Legendre on the α-shifted system) against the exact one: at
/// least 0.97 of it at order ≤ 1 on every shipped topology (paper gains, τ = 0.1), and never a
/// certificate above the exact rate (a solve at 1.01 × exact must fail: the second route that
/// makes "certified ≤ exact" more than the bisection's bracket).
#[test]
fn the_certified_decay_rate_reaches_the_exact_one_and_never_exceeds_it() {
    use uuvlmi::BesselLegendre;
    let settings = uuvlmi::LkfSettings::default();
    let (kp, kv, tau) = (1.5, 3.0, 0.1);
    for (name, g) in crate::common::shipped_topologies() {
        let exact = tracking_decay_rate(&g, kp, kv, tau).unwrap().exact;
        let reached = (0..=1).find_map(|order| {
            BesselLegendre::tracking(&g, kp, kv, order, &settings)
                .and_then(|bl| bl.certified_decay_rate(tau, exact))
                .unwrap()
                .certified
                .filter(|c| *c >= 0.97 * exact)
        });
        assert!(reached.is_some(), "{name}: orders 0-1 certify less than 0.97 of {exact}");
        for order in 0..=2 {
            let above =
                BesselLegendre::tracking(&g, kp, kv, order, &settings).and_then(|bl| bl.check_decay_rate(tau, 1.01 * exact)).unwrap();
            assert!(!above.certified, "{name}: order {order} certified {} > exact {exact}", 1.01 * exact);
        }
    }
}

/// A random connected weighted graph on 2 to 5 vehicles (as in margin_invariant.rs, smaller).
fn random_graph() -> impl proptest::strategy::Strategy<Value = Graph> {
    crate::common::connected_graph(crate::common::GraphLaw {
        vehicles: 2..=5,
        weights: 0.5..1.5,
        extra_edge: 0.3,
        informed: 0.4,
        pinning: crate::common::Pinning::Uniform(0.5..1.5),
        ensure_informed: crate::common::EnsureInformed::RandomAlways,
    })
}

/// The delay of the property tests: `fraction` of the exact margin (or `fraction` itself when
/// the loop is stable for every delay).
fn delay_inside_margin(g: &Graph, kp: f64, kv: f64, fraction: f64) -> f64 {
    match tracking_exact_margin(g, kp, kv).unwrap().margin {
        DelayMargin::Finite { tau, .. } => fraction * tau,
        _ => fraction,
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 16, ..crate::common::proptest_config() })]

    /// On random connected graphs and gains at a delay inside the stability region: the LMI at
    /// the certified decay rate verifies, and no order certifies 1.01 × the exact rate.
    #[test]
    fn no_certificate_above_the_exact_decay_rate(
        g in random_graph(),
        kp in 0.2f64..5.0,
        kv in 0.2f64..6.0,
        fraction in 0.1f64..0.8,
    ) {
        use uuvlmi::BesselLegendre;
        let settings = uuvlmi::LkfSettings::default();
        let tau = delay_inside_margin(&g, kp, kv, fraction);
        let Ok(decay) = tracking_decay_rate(&g, kp, kv, tau) else { return Ok(()) };
        proptest::prop_assume!(decay.exact > 0.0);
        let certified = BesselLegendre::tracking(&g, kp, kv, 1, &settings).and_then(|bl| bl.certified_decay_rate(tau, decay.exact)).unwrap();
        if let Some(alpha) = certified.certified {
            prop_assert!(alpha <= decay.exact);
            prop_assert!(BesselLegendre::tracking(&g, kp, kv, 1, &settings).and_then(|bl| bl.check_decay_rate(tau, alpha)).unwrap().certified);
        }
        prop_assert!(!BesselLegendre::tracking(&g, kp, kv, 1, &settings).and_then(|bl| bl.check_decay_rate(tau, 1.01 * decay.exact)).unwrap().certified);
    }
}

/// The certified L2 gain (Bessel–Legendre with the disturbance) against the exact one: never
/// below it (a certificate below the exact gain would be a bug), and within 3 % of it at some
/// order ≤ 3 on every shipped topology (paper gains, τ = 0.1, β = 0 and 1). Measured: order 0
/// 1.010–1.048 × exact, order 1 ≤ 1.00006, orders 2–3 ≤ 1.0000009.
#[test]
fn the_certified_l2_gain_bounds_the_exact_one_closely() {
    use uuvlmi::BesselLegendre;
    let settings = uuvlmi::LkfSettings::default();
    let (kp, kv, tau) = (1.5, 3.0, 0.1);
    for (name, g) in crate::common::shipped_topologies() {
        for beta in [0.0, 1.0] {
            let decay = tracking_decay_rate(&g, kp, kv, tau).unwrap();
            let exact = tracking_l2_gain(&g, kp, kv, tau, beta, &decay).unwrap().exact.unwrap();
            let mut best = f64::INFINITY;
            for order in 0..=3 {
                let c = BesselLegendre::tracking(&g, kp, kv, order, &settings)
                    .and_then(|bl| bl.with_effort_weight(beta).certified_l2_gain(tau))
                    .map(|g| g.expect("the tracking loop has an L2 channel"))
                    .unwrap();
                if let Some(v) = c.certified {
                    assert!(v >= exact * (1.0 - 1e-9), "{name} beta {beta} order {order}: certified {v} below exact {exact}");
                    best = best.min(v);
                }
            }
            assert!(best <= 1.03 * exact, "{name} beta {beta}: best certified {best} vs exact {exact}");
        }
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 12, ..crate::common::proptest_config() })]

    /// On random connected graphs and gains, at a delay inside the stability region: the
    /// certified L2 gain (order 1) is never below the exact one.
    #[test]
    fn no_certified_l2_gain_below_the_exact_one(
        g in random_graph(),
        kp in 0.2f64..5.0,
        kv in 0.2f64..6.0,
        fraction in 0.1f64..0.8,
        beta in 0.0f64..2.0,
    ) {
        let tau = delay_inside_margin(&g, kp, kv, fraction);
        let Ok(decay) = tracking_decay_rate(&g, kp, kv, tau) else { return Ok(()) };
        proptest::prop_assume!(decay.exact > 0.0);
        let exact = tracking_l2_gain(&g, kp, kv, tau, beta, &decay).unwrap().exact.unwrap();
        let settings = uuvlmi::LkfSettings::default();
        if let Some(v) = uuvlmi::BesselLegendre::tracking(&g, kp, kv, 1, &settings).and_then(|bl| bl.with_effort_weight(beta).certified_l2_gain(tau)).map(|g| g.expect("the tracking loop has an L2 channel")).unwrap().certified {
            prop_assert!(v >= exact * (1.0 - 1e-9), "certified {} below exact {}", v, exact);
        }
    }
}

/// `design --objective l2|decay` against a 30×30 log grid of the same box and constraint: the
/// search reaches at least 97 % of the grid's best value, the designed gains keep the exact
/// margin ≥ 2τ, and the gains file it writes gives the same numbers through `performance`
/// (and is certified by `check`).
#[test]
fn performance_designs_reach_the_best_of_a_fine_grid_and_round_trip() {
    use uuvlmi::tracking_l2_gain_of_stable_loop;
    let (name, tau) = ("path-ends", 0.1);
    let g = graph(name);
    let keeps_margin = |kp: f64, kv: f64| match tracking_exact_margin(&g, kp, kv).unwrap().margin {
        DelayMargin::Finite { tau: m, .. } => m >= 2.0 * tau,
        DelayMargin::StableForAllDelays => true,
        DelayMargin::UnstableAtZero => false,
    };
    let grid: Vec<f64> = (0..30).map(|k| 0.05 * (20.0f64 / 0.05).powf(k as f64 / 29.0)).collect();
    for objective in ["l2", "decay"] {
        let value = |kp: f64, kv: f64| -> Option<f64> {
            if !keeps_margin(kp, kv) {
                return None;
            }
            match objective {
                "l2" => tracking_l2_gain_of_stable_loop(&g, kp, kv, tau, 1.0).ok()?.exact.map(|x| -x),
                _ => tracking_decay_rate(&g, kp, kv, tau).ok().map(|d| d.exact),
            }
        };
        let best_grid = grid
            .iter()
            .flat_map(|&kp| grid.iter().map(move |&kv| (kp, kv)))
            .filter_map(|(kp, kv)| value(kp, kv))
            .fold(f64::NEG_INFINITY, f64::max);
        let out = crate::common::temp_file("performance-design", &format!("{objective}.json"), "");
        let o = crate::common::uuvlmi(&[
            "design",
            "--graph",
            &example(&format!("graphs/{name}.json")),
            "--tau",
            "0.1",
            "--objective",
            objective,
            "--out",
            &out,
            "--json",
        ]);
        assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["objective"], objective);
        let (kp, kv) = (v["gains"]["kp"].as_f64().unwrap(), v["gains"]["kv"].as_f64().unwrap());
        assert!(keeps_margin(kp, kv), "{objective}: designed gains break the delay constraint");
        let found = value(kp, kv).unwrap();
        // Both are maximized: a decay rate, or minus a gain (97 % of the gain's best means
        // γ ≤ γ_best / 0.97).
        let reached = if objective == "l2" { best_grid / found } else { found / best_grid };
        assert!(reached >= 0.97, "{objective}: design {found} vs grid best {best_grid}");
        let p = &v["performance"];
        let key = if objective == "l2" { "l2_gain" } else { "decay_rate" };
        assert!(p[key]["certified"].as_f64().is_some(), "{objective}: no certificate: {p}");
        for k in ["exact", "theorem2", "bessel_legendre"] {
            assert!(v["max_tau"].get(k).is_some(), "max_tau.{k}");
        }
        // The written file, through `performance` and `check`.
        let o = crate::common::uuvlmi(&[
            "performance",
            "--graph",
            &example(&format!("graphs/{name}.json")),
            "--gains",
            &out,
            "--tau",
            "0.1",
            "--effort-weight",
            "1",
            "--json",
        ]);
        let again: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(again[key]["exact"], p[key]["exact"], "{objective}: performance of the written gains");
        let o = crate::common::uuvlmi(&[
            "check",
            "--graph",
            &example(&format!("graphs/{name}.json")),
            "--gains",
            &out,
            "--criterion",
            "bessel-legendre:2",
            "--tau",
            "0.1",
        ]);
        assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stdout));
    }
}

/// `performance --export-sdpa DIR` writes the certificates' SDPs; re-solved by `uuvlmi sdp`, the
/// γ² minimization gives the solver's γ² that the certificate started from (a second route
/// through the SDPA file and the verified SDPA pipeline).
#[test]
fn the_performance_sdps_are_exported_and_re_solve_to_the_same_optimum() {
    let dir = crate::common::temp_file("performance-export", ".keep", "");
    let dir = dir.trim_end_matches("/.keep").to_string();
    let (g, gains) = (example("graphs/path-end.json"), example("gains/paper-example2.json"));
    let o = crate::common::uuvlmi(&["performance", "--graph", &g, "--gains", &gains, "--tau", "0.1", "--export-sdpa", &dir, "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let gamma2 = v["l2_gain"]["certificate"]["solver_gamma_squared"].as_f64().unwrap();
    let files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "dat-s"))
        .collect();
    assert!(files.len() >= 3, "one decay-rate solve and two L2 solves at least: {files:?}");
    let objectives: Vec<f64> = files
        .iter()
        .filter_map(|f| {
            let o = crate::common::uuvlmi(&["sdp", "--file", f.to_str().unwrap(), "--json"]);
            assert!(matches!(o.status.code(), Some(0 | 1)), "{f:?}: {}", String::from_utf8_lossy(&o.stderr));
            serde_json::from_slice::<serde_json::Value>(&o.stdout).ok()?["objective"].as_f64()
        })
        .collect();
    // Both solves stop at Clarabel's 1e-8 gap: 1e-6 relative.
    assert!(objectives.iter().any(|x| (x - gamma2).abs() <= 1e-6 * gamma2), "gamma^2 {gamma2} not among {objectives:?}");
}

/// The default objective for τ > 0 is l2 with β = 1 (the same design as asking for it), delay at
/// τ = 0; `--validate` simulates the designed nominal loop: the measured decay rate (envelope
/// slope) and gain (the worst sinusoid at the peak) against the exact and certified values, a
/// route independent of both the root finder and the LMI; the stiff Theorem 2 update law is said
/// so, and the written gains file runs in `simulate` at its default step.
#[test]
fn the_default_design_minimizes_the_l2_gain_and_its_validation_measures_it() {
    let g = example("graphs/path-ends.json");
    let run = |extra: &[&str]| -> serde_json::Value {
        let mut args = vec!["design", "--graph", &g, "--tau", "0.1", "--grid", "8", "--starts", "2", "--json"];
        args.extend(extra);
        let o = crate::common::uuvlmi(&args);
        assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let out = crate::common::temp_file("performance-design", "default.json", "");
    let v = run(&["--validate", "--out", &out]);
    assert_eq!(v["objective"], "l2");
    assert_eq!(v["performance"]["l2_gain"]["effort_weight"], 1.0);
    let explicit = run(&["--objective", "l2", "--effort-weight", "1"]);
    assert_eq!(explicit["gains"], v["gains"], "the default is --objective l2 --effort-weight 1");
    let m = &v["validation"]["performance"];
    let tol = m["relative_tolerance"].as_f64().unwrap();
    let (decay, gain) = (&m["decay_rate"], &m["l2_gain"]);
    let f = |x: &serde_json::Value, k: &str| x[k].as_f64().unwrap_or_else(|| panic!("{k}: {x}"));
    // Envelope slope vs the rightmost root: 1e-3 (a neighbouring root is within a few %).
    assert!((f(decay, "measured") - f(decay, "exact")).abs() <= 1e-3 * f(decay, "exact"), "{decay}");
    assert!(f(decay, "measured") >= (1.0 - tol) * f(decay, "certified") && decay["consistent_with_certificate"] == true);
    // Mean-square amplification vs the sweep's peak: 1e-4 (5e-6 measured on the paper's gains).
    assert!((f(gain, "measured") - f(gain, "exact")).abs() <= 1e-4 * f(gain, "exact"), "{gain}");
    assert!(f(gain, "measured") <= (1.0 + tol) * f(gain, "certified") && gain["consistent_with_certificate"] == true);
    let notes = v["notes"].as_array().unwrap().iter().filter_map(|n| n.as_str()).collect::<Vec<_>>().join("\n");
    let rho1 = v["gains"]["rho1"].as_f64().unwrap();
    assert_eq!(notes.contains("makes the update law stiff"), rho1 * 1e-3 > 2.785, "{notes}");
    // The written file in the paper's Example 2 scenario (adaptive estimator, dt = 1 ms).
    let mut scenario: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(example("paper-example2.json")).unwrap()).unwrap();
    for (key, file) in [("graph", "graphs/path-ends.json"), ("vehicle", "vehicles/bluerov2.json")] {
        scenario[key] = example(file).into();
    }
    scenario["gains"] = out.clone().into();
    scenario["duration"] = 60.0.into();
    let path = crate::common::temp_file("performance-design", "scenario.json", &scenario.to_string());
    let dir = crate::common::temp_file("performance-design-sim", ".keep", "");
    let o = crate::common::uuvlmi(&["simulate", "--scenario", &path, "--out", dir.trim_end_matches("/.keep"), "--no-figures", "--json"]);
    let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap_or_else(|_| panic!("{}", String::from_utf8_lossy(&o.stderr)));
    assert_ne!(s["verdict"], "diverged", "{s}");
    // At τ = 0 there is no performance at a delay: the default is the delay objective.
    let o = crate::common::uuvlmi(&["design", "--graph", &g, "--tau", "0", "--grid", "4", "--starts", "1", "--json"]);
    let z: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(z["objective"], "delay");
}

/// The measurement's DC branch (a peak below α/10 is measured with a constant input): the
/// simulated steady amplification of the worst constant mismatch is σ_max G(0), from the
/// frequency response (an independent route: time domain vs the closed form T(0)⁻¹).
#[test]
fn a_constant_mismatch_is_amplified_by_the_dc_gain() {
    use uuvlmi::app::measured::measure;
    use uuvlmi::app::performance::{performance, PerformanceRequest};
    let g = graph("path-ends");
    let gains = uuvlmi::Gains::from_path(example("gains/paper-example2.json")).unwrap();
    let mut outcome = performance(&PerformanceRequest::new(g.clone(), gains.clone(), 0.1, 1.0, Some(0)).unwrap()).unwrap();
    let dc = uuvlmi::tracking_response(&g, gains.kp, gains.kv, 0.1, 1.0, 0.0).unwrap().singular_values().max();
    outcome.l2_gain.peak_omega = Some(0.0);
    outcome.l2_gain.exact = Some(dc);
    let m = measure(&g, &outcome).unwrap();
    let gain = m.l2_gain.unwrap();
    // After 40/α the transient is e^{-40} of the input; RK4's error on a constant input is ~0.
    assert!((gain.measured - dc).abs() <= 1e-6 * dc, "simulated {} vs sigma_max G(0) = {dc}", gain.measured);
}

/// The audit's missed root: with `Kp ≪ Kv` every mode has a slow root near `−Kp/Kv`, where
/// `c(s) = Kp + Kv s` nearly vanishes, so the n×n matrix `s²I + c(L + Be^{−sτ})` is tiny near it
/// and cannot confirm it; it used to be skipped and the next root (2.09) reported as "exact".
/// The cluster is now confirmed on the 2n-state form. Second route: at τ = 0 the closed form
/// `α = min_λ 2Kp / (Kv + √(Kv² − 4Kp/λ))` (the slow root of `s² + Kv λ s + Kp λ`, written
/// without cancellation), and at τ = 0.1 the same to 10⁻⁶ (the delay moves a root this slow by
/// a relative `|s| τ` ≈ 3e-8).
#[test]
fn a_tiny_kp_keeps_its_slow_roots_in_the_exact_decay_rate() {
    let g = graph("path-ends");
    for kp in [1e-6, 1e-9] {
        let kv = 3.0;
        let closed = h_eigenvalues(&g).iter().map(|&l| 2.0 * kp / (kv + (kv * kv - 4.0 * kp / l).sqrt())).fold(f64::INFINITY, f64::min);
        for tau in [0.0, 0.1] {
            let d = tracking_decay_rate(&g, kp, kv, tau).unwrap();
            // Eigenvalues are accurate to about ε‖A‖ absolutely (‖A‖ ≈ Kv ρ ≈ 10): 1e-14 beside
            // the relative 1e-6.
            assert!((d.exact - closed).abs() <= 1e-6 * closed + 1e-14, "kp {kp}, tau {tau}: {} vs {closed}", d.exact);
            let slowest = d.rightmost_roots[0];
            assert!(slowest.residual <= uuvlmi::ROOT_RESIDUAL, "{slowest:?}");
        }
    }
}

/// Kp far below Kv leaves a slow mode near `−Kp/Kv`. Down to Kp = 1e-8 the computed rate follows
/// the series `Kp/Kv (1 + Kp/(Kv² λ) + …)` (second route) and is `resolved`. Below the
/// resolution it was noise of either sign: Kp = 1e-300 printed "UNSTABLE" with −1.9e-15. Now
/// the rate is not resolved, no L2 gain is claimed, and stability comes from the exact margin's
/// windows (the loop is stable at 0.1 s, far below its margin).
#[test]
fn a_decay_rate_below_its_resolution_claims_no_sign() {
    let g = graph("path-ends");
    let kv = 1.0;
    for kp in [1e-4, 1e-6, 1e-8] {
        let d = tracking_decay_rate(&g, kp, kv, 0.1).unwrap();
        assert!(d.resolved(), "kp = {kp:e}: {} within {}", d.exact, d.resolution);
        assert!((d.exact - kp / kv).abs() <= 1e-3 * kp / kv, "kp = {kp:e}: {} against {}", d.exact, kp / kv);
    }
    let tiny = tracking_decay_rate(&g, 1e-300, 0.05, 0.1).unwrap();
    assert!(!tiny.resolved(), "{} with resolution {}", tiny.exact, tiny.resolution);
    assert!(tiny.resolution < 1e-12);
    let margin = tracking_exact_margin(&g, 1e-300, 0.05).unwrap();
    assert_eq!(margin.is_stable_at(0.1), Some(true));
    let gains = uuvlmi::Gains::pd(1e-300, 0.05);
    let request = uuvlmi::app::performance::PerformanceRequest::new(g, gains, 0.1, 1.0, None).unwrap();
    let out = uuvlmi::app::performance::performance(&request).unwrap();
    assert!(out.stable && !out.decay_rate.resolved);
    assert!(out.l2_gain.exact.is_none() && out.decay_rate.certified.is_none());
    assert!(out.notes.iter().any(|n| n.contains("not resolved") && n.contains("windows find the loop stable")), "{:?}", out.notes);
    let human = uuvlmi::Render::human(&out);
    assert!(!human.contains("UNSTABLE") && human.contains("not resolved"), "{human}");
}
