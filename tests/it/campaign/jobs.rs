//! The `performance` and `design` jobs and the random geometric graph axis: each row against a
//! direct call of the same job's library request, keys that differ between jobs, refusals
//! naming the field, and the generator's links against the distances they come from.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use parquet::record::Field;
use uuvlmi::app::campaign::{campaign, random_geometric_graphs, CampaignProgress, CampaignRequest, CampaignSpec, RandomGeometricAxis};
use uuvlmi::app::design::{design, DesignOptions, DesignRequest};
use uuvlmi::app::performance::{performance, PerformanceRequest};
use uuvlmi::app::AppError;
use uuvlmi::{connected_topologies, CampaignError, Gains, Graph};

use super::{number, read_rows, text};

fn examples() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/examples"))
}

fn request(text: &str, out: PathBuf, jobs: usize) -> Result<CampaignRequest, AppError> {
    CampaignRequest::new(CampaignSpec::from_json_str(text, &examples())?, out, Some(jobs))
}

fn quiet(_: CampaignProgress) {}

fn graph_of(row: &std::collections::BTreeMap<String, Field>) -> Graph {
    let adjacency: Vec<Vec<f64>> = serde_json::from_str(&text(row, "adjacency")).unwrap();
    let informed: Vec<f64> = serde_json::from_str(&text(row, "informed")).unwrap();
    Graph::new(adjacency, informed).unwrap()
}

fn long(row: &std::collections::BTreeMap<String, Field>, name: &str) -> Option<i64> {
    match &row[name] {
        Field::Long(x) => Some(*x),
        Field::Null => None,
        other => panic!("{name}: not an integer: {other:?}"),
    }
}

fn boolean(row: &std::collections::BTreeMap<String, Field>, name: &str) -> Option<bool> {
    match &row[name] {
        Field::Bool(x) => Some(*x),
        Field::Null => None,
        other => panic!("{name}: not a boolean: {other:?}"),
    }
}

/// Every 3-vehicle topology with 1 or 2 informed, at two delays.
const PERFORMANCE: &str = r#"{
  "job": "performance",
  "fixed": { "kp": 1.5, "kv": 3.0, "order": 1 },
  "axes": { "graph": { "topologies": { "vehicles": 3, "informed": [1, 2] } }, "tau": [0.05, 0.2] }
}"#;

#[test]
fn performance_rows_are_the_performance_job_called_directly() {
    let out = super::fresh_dir("jobs-performance");
    let request = request(PERFORMANCE, out.clone(), 2).unwrap();
    let cases = connected_topologies(3, 1).unwrap().len() + connected_topologies(3, 2).unwrap().len();
    assert_eq!(request.len(), cases * 2, "both informed counts' cases, at each delay");
    let outcome = campaign(&request, &quiet).unwrap();
    assert_eq!((outcome.ran, outcome.failed), (request.len(), 0));
    let rows = read_rows(&out);
    assert_eq!(rows.len(), request.len());
    for row in &rows {
        let (kp, kv, tau) = (number(row, "kp").unwrap(), number(row, "kv").unwrap(), number(row, "tau").unwrap());
        assert_eq!((number(row, "effort_weight"), long(row, "order")), (Some(0.0), Some(1)), "defaults filled in, fixed as given");
        let direct = performance(&PerformanceRequest::new(graph_of(row), Gains::pd(kp, kv), tau, 0.0, Some(1)).unwrap()).unwrap();
        assert_eq!(text(row, "status"), "ok");
        assert_eq!(boolean(row, "stable"), Some(direct.stable));
        assert_eq!(number(row, "decay_rate_exact"), Some(direct.decay_rate.exact));
        assert_eq!(number(row, "decay_rate_certified"), direct.decay_rate.certified);
        assert_eq!(long(row, "decay_rate_order"), direct.decay_rate.order.map(|o| o as i64));
        assert_eq!(number(row, "l2_gain_exact"), direct.l2_gain.exact);
        assert_eq!(number(row, "l2_gain_certified"), direct.l2_gain.certified);
        assert_eq!(number(row, "peak_omega"), direct.l2_gain.peak_omega);
    }
}

/// A small design campaign: two graph files, τ = 0.1, a coarse search.
const DESIGN: &str = r#"{
  "job": "design",
  "fixed": { "tau": 0.1, "grid": 4, "starts": 1 },
  "axes": { "graph": { "files": ["graphs/path-ends.json", "graphs/triangle-one.json"] } }
}"#;

#[test]
fn design_rows_are_the_design_job_called_directly_and_do_not_depend_on_the_threads() {
    let (one, two) = (super::fresh_dir("jobs-design-1"), super::fresh_dir("jobs-design-2"));
    campaign(&request(DESIGN, one.clone(), 1).unwrap(), &quiet).unwrap();
    campaign(&request(DESIGN, two.clone(), 2).unwrap(), &quiet).unwrap();
    let (mut a, mut b) = (read_rows(&one), read_rows(&two));
    for r in a.iter_mut().chain(b.iter_mut()) {
        assert!(matches!(r.remove("seconds"), Some(Field::Double(s)) if s >= 0.0));
    }
    assert_eq!(a, b, "the same rows on 1 and 2 threads");
    assert_eq!(a.len(), 2);
    let options = DesignOptions { grid: 4, starts: 1, ..DesignOptions::default() };
    for row in &a {
        let direct = design(&DesignRequest::new(graph_of(row), 0.1, &options).unwrap(), &|_| {}).unwrap();
        let gains = direct.gains.as_ref().unwrap();
        let perf = direct.performance.as_ref().unwrap();
        assert_eq!(text(row, "status"), "ok");
        assert_eq!((number(row, "tau"), long(row, "grid"), long(row, "starts")), (Some(0.1), Some(4), Some(1)));
        assert_eq!(text(row, "objective"), direct.objective.name());
        assert_eq!(text(row, "criterion"), direct.criterion);
        assert_eq!(boolean(row, "certified"), Some(direct.certified));
        assert_eq!((number(row, "design_kp"), number(row, "design_kv")), (Some(gains.kp), Some(gains.kv)));
        assert_eq!(number(row, "tau_star"), direct.tau_star);
        // The designed gains' exact margin and L2 gain at τ: the atlas's two numbers.
        assert_eq!(number(row, "max_tau_exact"), direct.bounds.max_tau.exact.value());
        assert!(number(row, "max_tau_exact").unwrap() >= 0.2, "the l2 objective keeps the margin >= 2 tau");
        assert_eq!(number(row, "l2_gain_exact"), perf.l2_gain.exact);
        assert_eq!(long(row, "evaluations"), Some(direct.search.evaluations as i64));
    }
}

#[test]
fn keys_differ_between_jobs_and_hash_their_options() {
    let margin = r#"{"job": "margin", "fixed": {"kp": 1.5, "kv": 3.0}, "axes": {"graph": {"topologies": {"vehicles": 3, "informed": 1}}}}"#;
    let perf = r#"{"job": "performance", "fixed": {"kp": 1.5, "kv": 3.0, "tau": 0.1}, "axes": {"graph": {"topologies": {"vehicles": 3, "informed": 1}}}}"#;
    let unused = super::fresh_dir("jobs-keys");
    let keys = |t: &str| request(t, unused.clone(), 1).unwrap().keys.into_iter().collect::<BTreeSet<_>>();
    let (m, p) = (keys(margin), keys(perf));
    assert_eq!(m.len(), p.len());
    assert!(m.is_disjoint(&p), "a margin and a performance job never share a key");
    // An option that the job takes changes the key; a default given explicitly does not.
    assert!(p.is_disjoint(&keys(&perf.replace("\"tau\": 0.1", "\"tau\": 0.1, \"order\": 1"))));
    assert_eq!(p, keys(&perf.replace("\"tau\": 0.1", "\"tau\": 0.1, \"effort_weight\": 0")));
}

fn refused_field(text: &str) -> String {
    match request(text, super::fresh_dir("jobs-refused"), 1).unwrap_err() {
        AppError::Campaign(CampaignError::Invalid { field, .. }) => field,
        AppError::Campaign(CampaignError::Point { index, field, inputs, .. }) => format!("point {index} ({inputs}): {field}"),
        other => panic!("{text}: expected a refusal naming a field, got {other}"),
    }
}

#[test]
fn the_jobs_fields_are_refused_up_front_naming_them() {
    let graph = r#""graph": "graphs/path-end.json""#;
    // Fields the job does not take.
    assert_eq!(refused_field(&format!(r#"{{"job": "margin", "fixed": {{{graph}, "kp": 1, "kv": 1, "order": 2}}}}"#)), "fixed.order");
    assert_eq!(
        refused_field(&format!(r#"{{"job": "margin", "fixed": {{{graph}, "kp": 1, "kv": 1}}, "axes": {{"tau": [0.1]}}}}"#)),
        "axes.tau"
    );
    assert_eq!(
        refused_field(&format!(r#"{{"job": "performance", "fixed": {{{graph}, "kp": 1, "kv": 1, "tau": 0.1, "grid": 3}}}}"#)),
        "fixed.grid"
    );
    assert_eq!(refused_field(&format!(r#"{{"job": "performance", "fixed": {{{graph}, "kp": 1, "kv": 1}}}}"#)), "tau");
    assert_eq!(refused_field(&format!(r#"{{"job": "design", "fixed": {{{graph}, "tau": 0.1, "kp": 1}}}}"#)), "fixed.kp");
    assert_eq!(
        refused_field(&format!(r#"{{"job": "design", "fixed": {{{graph}, "tau": 0.1, "methods": ["theorem2"]}}}}"#)),
        "fixed.methods"
    );
    // Points whose values the job's request refuses: the point and the field.
    let tau = refused_field(&format!(r#"{{"job": "performance", "fixed": {{{graph}, "kp": 1, "kv": 1}}, "axes": {{"tau": [0.1, -1]}}}}"#));
    assert!(tau.starts_with("point 1 (") && tau.ends_with("): tau") && tau.contains("tau = -1"), "{tau}");
    let order = refused_field(&format!(
        r#"{{"job": "performance", "fixed": {{{graph}, "kp": 1, "kv": 1, "tau": 0.1}}, "axes": {{"order": [1, 1.5]}}}}"#
    ));
    assert!(order.starts_with("point 1 (") && order.ends_with("): order"), "{order}");
    let objective = refused_field(&format!(r#"{{"job": "design", "fixed": {{{graph}, "tau": 0.1, "objective": "robust"}}}}"#));
    assert!(objective.ends_with("): fixed.objective"), "{objective}");
    let grid = refused_field(&format!(r#"{{"job": "design", "fixed": {{{graph}, "tau": 0.1}}, "axes": {{"grid": [4, 1]}}}}"#));
    assert!(grid.starts_with("point 1 (") && grid.ends_with("): grid"), "{grid}");
}

fn geometric(seed: u64, draws: usize) -> RandomGeometricAxis {
    RandomGeometricAxis { vehicles: 6, side: 1000.0, range: 450.0, seed, draws, informed: 2 }
}

/// Connected, by a search from vehicle 0 over the links (not the library's components).
fn connected(adjacency: &[Vec<f64>]) -> bool {
    let mut seen = vec![false; adjacency.len()];
    let mut stack = vec![0];
    seen[0] = true;
    while let Some(v) = stack.pop() {
        for (w, &a) in adjacency[v].iter().enumerate() {
            if a != 0.0 && !seen[w] {
                seen[w] = true;
                stack.push(w);
            }
        }
    }
    seen.iter().all(|&s| s)
}

#[test]
fn random_geometric_links_are_the_distances_within_range_and_only_connected_draws_are_kept() {
    let axis = geometric(11, 60);
    let kept = random_geometric_graphs(&axis).unwrap();
    let mut connected_draws = Vec::new();
    for i in 0..axis.draws {
        let d = axis.draw(i);
        assert_eq!(d, axis.draw(i), "a draw is a function of the seed and its index");
        assert!(d.positions.iter().flatten().all(|&x| (0.0..axis.side).contains(&x)));
        // The links, recomputed from the positions.
        for (a, pa) in d.positions.iter().enumerate() {
            for (b, pb) in d.positions.iter().enumerate() {
                let distance = ((pa[0] - pb[0]).powi(2) + (pa[1] - pb[1]).powi(2)).sqrt();
                let linked = a != b && distance <= axis.range;
                assert_eq!(d.adjacency[a][b], if linked { 1.0 } else { 0.0 }, "draw {i}, vehicles {a}, {b} at {distance}");
            }
        }
        // The informed vehicles: the 2 nearest the centre.
        let to_centre = |p: &[f64; 2]| ((p[0] - 500.0).powi(2) + (p[1] - 500.0).powi(2)).sqrt();
        let mut by_distance: Vec<usize> = (0..axis.vehicles).collect();
        by_distance.sort_by(|&a, &b| to_centre(&d.positions[a]).partial_cmp(&to_centre(&d.positions[b])).unwrap());
        let informed: BTreeSet<usize> = (0..axis.vehicles).filter(|&v| d.informed[v] == 1.0).collect();
        assert_eq!(informed, by_distance[..2].iter().copied().collect());
        if connected(&d.adjacency) {
            connected_draws.push(i);
        }
    }
    let kept_draws: Vec<usize> = kept.iter().map(|g| g.draw).collect();
    assert_eq!(kept_draws, connected_draws, "the connected draws, in order");
    assert!(!kept.is_empty() && kept.len() < axis.draws, "this range keeps some draws and drops others");
    // Deterministic by seed: the same axis again, and another seed gives other draws.
    assert_eq!(random_geometric_graphs(&axis).unwrap(), kept);
    assert_ne!(geometric(12, 1).draw(0).positions, axis.draw(0).positions);
    // A campaign over the axis has one point per kept draw, labelled by its draw.
    let spec = r#"{"job": "margin", "fixed": {"kp": 1.5, "kv": 3}, "axes": {"graph": {"random_geometric":
        {"vehicles": 6, "side": 1000, "range": 450, "seed": 11, "draws": 60, "informed": 2}}}}"#;
    let plan = CampaignSpec::from_json_str(spec, Path::new(".")).unwrap().plan().unwrap();
    assert_eq!(plan.points.len(), kept.len());
    assert!(plan.graphs.iter().zip(&kept).all(|(g, k)| g.graph == k.graph && g.label.ends_with(&format!("draw {}", k.draw))));
    // No connected draw: refused, naming the axis.
    let sparse = RandomGeometricAxis { range: 1.0, draws: 3, ..axis };
    assert!(
        matches!(random_geometric_graphs(&sparse), Err(CampaignError::Invalid { field, .. }) if field == "axes.graph.random_geometric")
    );
}

/// A check campaign: order-1 Bessel–Legendre on two graphs, two Kp, one delay inside every
/// margin and one beyond some.
const CHECK: &str = r#"{
  "job": "check",
  "fixed": { "criterion": "bessel-legendre:1", "kv": 3.0 },
  "axes": { "graph": { "files": ["graphs/path-end.json", "graphs/triangle-one.json"] }, "kp": [1.5, 4.0], "tau": [0.1, 1.2] }
}"#;

#[test]
fn check_rows_are_the_check_job_called_directly_below_the_exact_margin_and_do_not_depend_on_the_threads() {
    use uuvlmi::app::check::{check, CheckRequest};
    use uuvlmi::app::margin::{margin, MarginRequest};
    let (one, two) = (super::fresh_dir("jobs-check-1"), super::fresh_dir("jobs-check-2"));
    campaign(&request(CHECK, one.clone(), 1).unwrap(), &quiet).unwrap();
    campaign(&request(CHECK, two.clone(), 2).unwrap(), &quiet).unwrap();
    let (mut a, mut b) = (read_rows(&one), read_rows(&two));
    for r in a.iter_mut().chain(b.iter_mut()) {
        assert!(matches!(r.remove("seconds"), Some(Field::Double(s)) if s >= 0.0));
    }
    assert_eq!(a, b, "the same rows on 1 and 2 threads");
    assert_eq!(a.len(), 8);
    let (mut certified, mut refused) = (0, 0);
    for row in &a {
        let (kp, kv, tau) = (number(row, "kp").unwrap(), number(row, "kv").unwrap(), number(row, "tau").unwrap());
        let direct = check(&CheckRequest::new(graph_of(row), Gains::pd(kp, kv), "bessel-legendre:1", Some(tau)).unwrap()).unwrap();
        assert_eq!(text(row, "status"), "ok");
        assert_eq!(text(row, "criterion"), "bessel-legendre:1");
        assert_eq!(boolean(row, "certified"), Some(direct.certified));
        // The largest eigenvalue over the conditions (none when no point was returned).
        let worst = direct.conditions.iter().map(|c| c.max_eig).reduce(f64::max);
        assert_eq!(number(row, "max_condition_eig"), worst);
        assert_eq!(long(row, "conditions"), Some(direct.conditions.len() as i64));
        let failed = direct.conditions.iter().filter(|c| !c.satisfied).count() as i64;
        assert_eq!(long(row, "conditions_failed"), Some(failed));
        let scalars: serde_json::Value = serde_json::from_str(&text(row, "certificate_scalars")).unwrap();
        assert_eq!(scalars["order"], serde_json::json!(1.0));
        // The second route: a certificate at tau needs tau below the exact delay margin.
        let exact = margin(&MarginRequest::new(graph_of(row), Gains::pd(kp, kv), Some(&["exact"]), None).unwrap()).unwrap();
        let limit = exact.bounds.max_tau.exact.value().unwrap();
        if boolean(row, "certified").unwrap() {
            assert!(tau < limit, "certified at {tau} above the exact margin {limit}");
            assert_eq!((failed, worst.is_some_and(|w| w < 0.0)), (0, true));
            certified += 1;
        } else {
            refused += 1;
        }
        if tau > limit {
            assert_eq!(boolean(row, "certified"), Some(false), "beyond the exact margin {limit}");
        }
    }
    assert!(certified > 0 && refused > 0, "{certified} certified, {refused} not");
}

#[test]
fn the_check_jobs_criterion_and_delay_are_refused_up_front_naming_them() {
    let graph = r#""graph": "graphs/path-end.json""#;
    let missing = refused_field(&format!(r#"{{"job": "check", "fixed": {{{graph}, "kp": 1, "kv": 1}}}}"#));
    assert_eq!(missing, "fixed.criterion");
    let unknown = refused_field(&format!(r#"{{"job": "check", "fixed": {{{graph}, "kp": 1, "kv": 1, "criterion": "theorem9"}}}}"#));
    assert!(unknown.starts_with("point 0 (") && unknown.ends_with("): fixed.criterion"), "{unknown}");
    let adaptive = refused_field(&format!(r#"{{"job": "check", "fixed": {{{graph}, "kp": 1, "kv": 1, "criterion": "adaptive"}}}}"#));
    assert!(adaptive.ends_with("): fixed.criterion"), "{adaptive}");
    // Theorem 1 is the delay-free theorem: tau = 0 (the default) passes, tau = 0.1 is refused.
    let tau = refused_field(&format!(
        r#"{{"job": "check", "fixed": {{{graph}, "kp": 1, "kv": 1, "criterion": "theorem1"}}, "axes": {{"tau": [0, 0.1]}}}}"#
    ));
    assert!(tau.starts_with("point 1 (") && tau.ends_with("): tau"), "{tau}");
    // The delay criteria need tau > 0: the default 0 is refused, naming tau.
    let zero = refused_field(&format!(r#"{{"job": "check", "fixed": {{{graph}, "kp": 1, "kv": 1, "criterion": "theorem2"}}}}"#));
    assert!(zero.ends_with("): tau"), "{zero}");
    let order =
        refused_field(&format!(r#"{{"job": "check", "fixed": {{{graph}, "kp": 1, "kv": 1, "criterion": "theorem1", "order": 2}}}}"#));
    assert_eq!(order, "fixed.order");
    let kv =
        refused_field(&format!(r#"{{"job": "check", "fixed": {{{graph}, "kp": 1, "criterion": "theorem1"}}, "axes": {{"kv": [1, -1]}}}}"#));
    assert!(kv.starts_with("point 1 (") && kv.ends_with("): kv"), "{kv}");
}

/// A delay-system campaign: the textbook system (exact margin 6.17258, Gu, Kharitonov & Chen,
/// Stability of Time-Delay Systems, 2003) at delays inside and beyond its margin, orders 0 and 1.
const DELAY_SYSTEM: &str = r#"{
  "job": "delay-system",
  "fixed": { "system": "systems/textbook.json" },
  "axes": { "order": [0, 1], "tau": [1.0, 4.0, 7.0] }
}"#;

#[test]
fn delay_system_rows_are_the_delay_system_job_called_directly_and_match_the_published_margin() {
    use uuvlmi::app::delay_system::{delay_system, DelaySystemRequest};
    use uuvlmi::DelaySystem;
    let (one, two) = (super::fresh_dir("jobs-delay-system-1"), super::fresh_dir("jobs-delay-system-2"));
    campaign(&request(DELAY_SYSTEM, one.clone(), 1).unwrap(), &quiet).unwrap();
    campaign(&request(DELAY_SYSTEM, two.clone(), 2).unwrap(), &quiet).unwrap();
    let (mut a, mut b) = (read_rows(&one), read_rows(&two));
    for r in a.iter_mut().chain(b.iter_mut()) {
        assert!(matches!(r.remove("seconds"), Some(Field::Double(s)) if s >= 0.0));
    }
    assert_eq!(a, b, "the same rows on 1 and 2 threads");
    assert_eq!(a.len(), 6);
    let system = DelaySystem::from_path(examples().join("systems/textbook.json")).unwrap();
    let mut certified = 0;
    for row in &a {
        assert!(!row.contains_key("adjacency"), "no graph columns for a delay system");
        assert_eq!((text(row, "system"), long(row, "n")), ("systems/textbook.json".to_string(), Some(2)));
        let (tau, order) = (number(row, "tau").unwrap(), long(row, "order").unwrap() as usize);
        let direct =
            delay_system(&DelaySystemRequest::new(system.clone(), Some(order), None, None).unwrap().with_tau(Some(tau)).unwrap()).unwrap();
        let at = direct.at_tau.as_ref().unwrap();
        assert_eq!(text(row, "status"), "ok");
        assert_eq!(number(row, "max_tau_exact"), direct.max_tau.exact);
        // The second route: the published margin.
        assert!((number(row, "max_tau_exact").unwrap() - 6.17258).abs() < 1e-5, "{:?}", number(row, "max_tau_exact"));
        assert_eq!(boolean(row, "exact_stable"), Some(tau < 6.17258));
        assert_eq!(boolean(row, "certified"), Some(at.bessel_legendre.last().unwrap().certified));
        assert_eq!(number(row, "worst_margin"), at.bessel_legendre.last().unwrap().worst_margin);
        if boolean(row, "certified").unwrap() {
            assert!(tau < 6.17258);
            assert!(long(row, "certified_order").unwrap() <= order as i64);
            certified += 1;
        }
        assert_eq!(row["contradictions"], Field::Null);
    }
    assert!(certified >= 2, "the small delays are certified");
}

#[test]
fn the_delay_system_jobs_fields_are_refused_up_front_naming_them() {
    let system = r#""system": "systems/textbook.json""#;
    assert_eq!(refused_field(r#"{"job": "delay-system", "fixed": {"tau": 1}}"#), "fixed.system");
    assert_eq!(refused_field(&format!(r#"{{"job": "delay-system", "fixed": {{{system}}}}}"#)), "tau");
    assert_eq!(
        refused_field(&format!(r#"{{"job": "delay-system", "fixed": {{{system}, "tau": 1, "graph": "graphs/path-end.json"}}}}"#)),
        "fixed.graph"
    );
    assert_eq!(refused_field(&format!(r#"{{"job": "delay-system", "fixed": {{{system}, "tau": 1, "kp": 1}}}}"#)), "fixed.kp");
    assert_eq!(
        refused_field(
            r#"{"job": "margin", "fixed": {"graph": "graphs/path-end.json", "kp": 1, "kv": 1, "system": "systems/textbook.json"}}"#
        ),
        "fixed.system"
    );
    assert_eq!(refused_field(r#"{"job": "delay-system", "fixed": {"system": "systems/nope.json", "tau": 1}}"#), "fixed.system");
    let order = refused_field(&format!(r#"{{"job": "delay-system", "fixed": {{{system}, "tau": 1}}, "axes": {{"order": [1, 4]}}}}"#));
    assert!(order.starts_with("point 1 (system = systems/textbook.json") && order.ends_with("): order"), "{order}");
    let tau = refused_field(&format!(r#"{{"job": "delay-system", "fixed": {{{system}}}, "axes": {{"tau": [1, -1]}}}}"#));
    assert!(tau.starts_with("point 1 (") && tau.ends_with("): tau"), "{tau}");
}

/// A simulate campaign: near-formation BlueROV2s (damping known to 10 %), draws 0..5 of seed 7
/// at the scenario's Kp and at a larger one.
const SIMULATE: &str = r#"{
  "job": "simulate",
  "fixed": { "scenario": "scenarios/real-vehicle/near-formation.json", "seed": 7 },
  "axes": { "kp": [1.0, 1.5], "draw": { "from": 0, "to": 5, "steps": 6 } }
}"#;

#[test]
fn simulate_rows_are_the_monte_carlo_runs_of_the_same_stream_and_do_not_depend_on_the_threads() {
    use uuvlmi::app::monte_carlo::{monte_carlo, MonteCarloRequest};
    let (one, two) = (super::fresh_dir("jobs-simulate-1"), super::fresh_dir("jobs-simulate-2"));
    campaign(&request(SIMULATE, one.clone(), 1).unwrap(), &quiet).unwrap();
    campaign(&request(SIMULATE, two.clone(), 2).unwrap(), &quiet).unwrap();
    let (mut a, mut b) = (read_rows(&one), read_rows(&two));
    for r in a.iter_mut().chain(b.iter_mut()) {
        assert!(matches!(r.remove("seconds"), Some(Field::Double(s)) if s >= 0.0));
    }
    assert_eq!(a, b, "the same rows on 1 and 2 threads");
    assert_eq!(a.len(), 12);
    // The second route: `simulate --monte-carlo 6 --seed 7` (4 uncertain coefficients: 16
    // corners > 6 / 2, and no current, so every run is drawn at random, as the campaign's are).
    let path = examples().join("scenarios/real-vehicle/near-formation.json");
    let mc = monte_carlo(&MonteCarloRequest::from_path(&path, 6, 7).unwrap().with_envelope(false), &|_| {}).unwrap();
    assert_eq!((mc.corner_runs, mc.direction_runs), (0, 0));
    let nominal: Vec<_> = a.iter().filter(|r| number(r, "kp") == Some(1.0)).collect();
    assert_eq!(nominal.len(), 6);
    for (row, run) in nominal.iter().zip(&mc.rows) {
        assert_eq!(text(row, "graph"), "scenarios/real-vehicle/near-formation.json");
        assert_eq!((number(row, "kv"), number(row, "tau")), (Some(2.0), Some(0.3)), "the scenario's own");
        assert_eq!((long(row, "seed"), long(row, "draw")), (Some(7), Some(run.index as i64)));
        assert_eq!(text(row, "status"), "ok");
        assert_eq!(text(row, "verdict"), run.verdict.as_str());
        assert_eq!(number(row, "ultimate_position_error_m"), run.ultimate_position_error_m);
        assert_eq!(number(row, "peak_position_error_m"), Some(run.peak_position_error_m));
        assert_eq!(number(row, "peak_thrust_sway"), Some(run.peak_thrust[1]));
        let mismatch: std::collections::BTreeMap<String, f64> = serde_json::from_str(&text(row, "mismatch")).unwrap();
        assert_eq!(mismatch, run.mismatch);
        assert_eq!(text(row, "channel_seed"), run.seed.to_string());
    }
    // Kp = 1.5 draws the same plants (the draw does not depend on the gains) and changes the run.
    for (fast, slow) in a.iter().filter(|r| number(r, "kp") == Some(1.5)).zip(&nominal) {
        assert_eq!(text(fast, "mismatch"), text(slow, "mismatch"));
        assert_ne!(number(fast, "peak_thrust_surge"), number(slow, "peak_thrust_surge"));
        assert_ne!(text(fast, "verdict"), "diverged");
    }
}

#[test]
fn the_simulate_jobs_fields_are_refused_up_front_naming_them() {
    let scenario = r#""scenario": "scenarios/real-vehicle/near-formation.json""#;
    assert_eq!(refused_field(r#"{"job": "simulate", "fixed": {"kp": 1}}"#), "fixed.scenario");
    assert_eq!(refused_field(r#"{"job": "simulate", "fixed": {"scenario": "nope.json"}}"#), "fixed.scenario");
    assert_eq!(
        refused_field(&format!(
            r#"{{"job": "simulate", "fixed": {{{scenario}}}, "axes": {{"graph": {{"files": ["graphs/path-end.json"]}}}}}}"#
        )),
        "axes.graph"
    );
    assert_eq!(refused_field(&format!(r#"{{"job": "simulate", "fixed": {{{scenario}, "order": 1}}}}"#)), "fixed.order");
    let kv = refused_field(&format!(r#"{{"job": "simulate", "fixed": {{{scenario}}}, "axes": {{"kv": [2, 0]}}}}"#));
    assert!(kv.starts_with("point 1 (scenario = scenarios/") && kv.ends_with("): kv"), "{kv}");
    // Below the scenario's dt = 0.01 s: the scenario's own rule, naming tau.
    let tau = refused_field(&format!(r#"{{"job": "simulate", "fixed": {{{scenario}}}, "axes": {{"tau": [0.3, 0.001]}}}}"#));
    assert!(tau.starts_with("point 1 (") && tau.ends_with("): tau"), "{tau}");
    let draw = refused_field(&format!(r#"{{"job": "simulate", "fixed": {{{scenario}}}, "axes": {{"draw": [0, 1.5]}}}}"#));
    assert!(draw.ends_with("): draw"), "{draw}");
    let twice = refused_field(&format!(r#"{{"job": "simulate", "fixed": {{{scenario}}}, "axes": {{"seed": [3, 3]}}}}"#));
    assert!(twice.ends_with("): axes"), "{twice}");
}
