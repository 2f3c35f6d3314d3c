//! The campaign description: refused up front with the field named, and its job count.

use std::path::Path;

use uuvlmi::app::campaign::{CampaignRequest, CampaignSpec};
use uuvlmi::app::AppError;
use uuvlmi::{connected_topologies, count_graphs, CampaignError, MAX_CAMPAIGN_JOBS, MAX_ENUMERATED_VEHICLES};

fn spec(text: &str) -> Result<CampaignSpec, CampaignError> {
    CampaignSpec::from_json_str(text, Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/examples")))
}

fn request(text: &str) -> Result<CampaignRequest, AppError> {
    CampaignRequest::new(spec(text)?, super::fresh_dir("spec-unused"), Some(1))
}

fn invalid_field(e: AppError) -> String {
    match e {
        AppError::Campaign(CampaignError::Invalid { field, .. }) => field,
        other => panic!("expected an invalid field, got {other}"),
    }
}

/// The JSON error's field path starts with `field` (serde names the unknown key itself, e.g.
/// `fixed.kw`), and its message names `word`.
fn json_field(text: &str, field: &str, word: &str) {
    match spec(text).unwrap_err() {
        CampaignError::Json(j) => {
            assert!(j.path.starts_with(field), "{text}: path `{}`, expected `{field}`", j.path);
            let message = CampaignError::Json(j).to_string();
            assert!(message.contains(word), "{text}: {message}");
        }
        other => panic!("{text}: expected a JSON error, got {other}"),
    }
}

#[test]
fn unknown_keys_and_wrong_types_name_the_field() {
    json_field(r#"{"job": "margin", "fixd": {"kp": 1}}"#, "fixd", "fixd");
    json_field(r#"{"job": "margin", "fixed": {"kp": 1, "kw": 2}}"#, "fixed", "kw");
    json_field(r#"{"job": "margin", "axes": {"kp": {"from": 1, "to": 2, "stepz": 3}}}"#, "axes.kp", "axes.kp");
    json_field(
        r#"{"job": "margin", "axes": {"graph": {"topologies": {"vehicles": "four", "informed": 1}}}}"#,
        "axes.graph.topologies.vehicles",
        "four",
    );
    json_field(r#"{"job": "margin", "axes": {"graph": {"random": 3}}}"#, "axes.graph", "random");
    json_field(r#"{"job": "falsify"}"#, "job", "falsify");
    json_field(r#"{"job": "margin", "combine": "cross"}"#, "combine", "cross");
}

/// The topology generator against the published counts of connected graphs up to isomorphism
/// (OEIS A001349: 1, 1, 2, 6, 21, 112, 853), and the informed sets up to symmetry on small
/// cases counted by hand.
#[test]
fn the_topology_axis_has_the_published_counts() {
    let connected = [1, 1, 2, 6, 21, 112, 853];
    for (n, &count) in (1..=MAX_ENUMERATED_VEHICLES).zip(&connected) {
        assert_eq!(count_graphs(n, true).unwrap(), count, "connected graphs on {n} vehicles");
        // With every vehicle informed, each graph is one case.
        assert_eq!(connected_topologies(n, n).unwrap().len(), count, "n = {n}, all informed");
    }
    // One informed vehicle: the vertex orbits of each graph. n = 3: the path's end and middle,
    // the triangle's one; n = 4: path 2, star 2, cycle 1, paw 3, diamond 2, complete 1.
    assert_eq!(connected_topologies(3, 1).unwrap().len(), 3);
    assert_eq!(connected_topologies(4, 1).unwrap().len(), 11);
    // The topology axis of a spec counts the same cases.
    let axis = r#"{"job": "margin", "fixed": {"kp": 1, "kv": 1}, "axes": {"graph": {"topologies": {"vehicles": 5, "informed": 2}}}}"#;
    assert_eq!(spec(axis).unwrap().job_count().unwrap(), connected_topologies(5, 2).unwrap().len());
    assert!(count_graphs(MAX_ENUMERATED_VEHICLES + 1, true).is_err());
}

#[test]
fn inconsistent_fields_are_named() {
    let topo = r#"{"topologies": {"vehicles": 3, "informed": 1}}"#;
    let both = format!(r#"{{"job": "margin", "fixed": {{"kp": 1, "kv": 2}}, "axes": {{"graph": {topo}, "kp": [1, 2]}}}}"#);
    assert_eq!(invalid_field(request(&both).unwrap_err()), "fixed.kp");
    let missing = format!(r#"{{"job": "margin", "fixed": {{"kp": 1}}, "axes": {{"graph": {topo}}}}}"#);
    assert_eq!(invalid_field(request(&missing).unwrap_err()), "kv");
    let zip = format!(r#"{{"job": "margin", "axes": {{"graph": {topo}, "kp": [1, 2], "kv": [1, 2, 3]}}, "combine": "zip"}}"#);
    assert!(invalid_field(request(&zip).unwrap_err()).starts_with("axes."));
    let steps =
        format!(r#"{{"job": "margin", "fixed": {{"kv": 1}}, "axes": {{"graph": {topo}, "kp": {{"from": 1, "to": 2, "steps": 0}}}}}}"#);
    assert_eq!(invalid_field(request(&steps).unwrap_err()), "axes.kp.steps");
    let methods = format!(r#"{{"job": "margin", "fixed": {{"kp": 1, "kv": 1, "methods": ["theorem2"]}}, "axes": {{"graph": {topo}}}}}"#);
    assert_eq!(invalid_field(request(&methods).unwrap_err()), "fixed.methods");
    let big = r#"{"job": "margin", "fixed": {"kp": 1, "kv": 1}, "axes": {"graph": {"topologies": {"vehicles": 9, "informed": 1}}}}"#;
    assert_eq!(invalid_field(request(big).unwrap_err()), "axes.graph.topologies");
    let bad_file = r#"{"job": "margin", "fixed": {"kp": 1, "kv": 1}, "axes": {"graph": {"files": ["graphs/path-end.json", "nope.json"]}}}"#;
    assert!(
        matches!(request(bad_file).unwrap_err(), AppError::Campaign(CampaignError::Graph { field, .. }) if field == "axes.graph.files[1]")
    );
}

#[test]
fn an_invalid_point_is_refused_before_anything_runs_naming_the_point_and_the_field() {
    let kv = [3.0, 2.0, -1.0, 4.0];
    let text = format!(
        r#"{{"job": "margin", "fixed": {{"kp": 1.5}}, "axes": {{"graph": {{"files": ["graphs/path-end.json", "graphs/path-all.json"]}}, "kv": {kv:?}}}}}"#
    );
    let out = super::fresh_dir("spec-invalid-point");
    let e = CampaignRequest::new(spec(&text).unwrap(), out.clone(), Some(1)).unwrap_err();
    // Product order: graph slowest, kv fastest; the first bad point is the first graph's -1.
    let bad = kv.iter().position(|&v| v <= 0.0).unwrap();
    match e {
        AppError::Campaign(CampaignError::Point { index, field, inputs, .. }) => {
            assert_eq!((index, field.as_str()), (bad, "kv"));
            assert!(inputs.contains("path-end.json"), "{inputs}");
        }
        other => panic!("expected a point error, got {other}"),
    }
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 0, "nothing is written for a refused campaign");
    let twice = r#"{"job": "margin", "fixed": {"kv": 2}, "axes": {"graph": {"files": ["graphs/path-end.json"]}, "kp": [1, 2, 1]}}"#;
    assert!(matches!(request(twice).unwrap_err(), AppError::Campaign(CampaignError::Point { index: 2, field, .. }) if field == "axes"));
}

#[test]
fn the_job_count_is_the_product_or_the_zip_and_is_bounded_before_any_file_is_read() {
    let topologies = connected_topologies(5, 2).unwrap().len();
    let product = spec(
        r#"{"job": "margin", "axes": {"graph": {"topologies": {"vehicles": 5, "informed": 2}}, "kp": [1, 2, 3], "kv": {"from": 1, "to": 4, "steps": 7}}}"#,
    )
    .unwrap();
    assert_eq!(product.job_count().unwrap(), topologies * 3 * 7);
    let plan = product.plan().unwrap();
    assert_eq!(plan.points.len(), topologies * 3 * 7);
    assert!(plan.points.iter().enumerate().all(|(i, p)| p.index == i));
    // The range's ends are its values, both included.
    let kvs: Vec<f64> = plan.points.iter().take(7).map(|p| p.value("kv").unwrap()).collect();
    assert_eq!((kvs[0], kvs[6]), (1.0, 4.0));
    assert!(kvs.windows(2).all(|w| (w[1] - w[0] - 0.5).abs() < 1e-12), "{kvs:?}");
    let zip = spec(
        r#"{"job": "margin", "fixed": {"graph": "graphs/path-end.json"}, "axes": {"kp": [1, 2, 3], "kv": [4, 5, 6]}, "combine": "zip"}"#,
    )
    .unwrap();
    assert_eq!(zip.job_count().unwrap(), 3);
    let pairs: Vec<(f64, f64)> = zip.plan().unwrap().points.iter().map(|p| (p.value("kp").unwrap(), p.value("kv").unwrap())).collect();
    assert_eq!(pairs, vec![(1.0, 4.0), (2.0, 5.0), (3.0, 6.0)]);
    // Over the bound: refused by the count alone, before the (missing) graph file is opened.
    let steps = (MAX_CAMPAIGN_JOBS as f64).sqrt() as usize + 1;
    let huge = format!(
        r#"{{"job": "margin", "fixed": {{"graph": "missing.json"}}, "axes": {{"kp": {{"from": 1, "to": 2, "steps": {steps}}}, "kv": {{"from": 1, "to": 2, "steps": {steps}}}}}}}"#
    );
    match request(&huge).unwrap_err() {
        AppError::Campaign(CampaignError::TooManyJobs { jobs, limit }) => assert_eq!((jobs, limit), (steps * steps, MAX_CAMPAIGN_JOBS)),
        other => panic!("expected the bound, got {other}"),
    }
}

/// The points of `text` as (graph label, inputs) tuples.
fn point_set(text: &str) -> Vec<(String, Vec<(&'static str, f64)>)> {
    let plan = spec(text).unwrap().plan().unwrap();
    plan.points.iter().map(|p| (plan.graphs[p.graph].label.clone(), p.inputs.clone())).collect()
}

#[test]
fn a_sample_draws_distinct_points_of_the_product_uniformly_and_deterministically() {
    let axes =
        r#""axes": {"graph": {"topologies": {"vehicles": 4, "informed": 1}}, "kp": [1, 2, 3], "kv": {"from": 1, "to": 4, "steps": 7}}"#;
    let full = point_set(&format!(r#"{{"job": "margin", {axes}}}"#));
    assert_eq!(full.len(), 11 * 3 * 7);
    let sampled = |n: usize, seed: u64| point_set(&format!(r#"{{"job": "margin", {axes}, "sample": {n}, "sample_seed": {seed}}}"#));
    let a = sampled(50, 3);
    assert_eq!(a.len(), 50);
    assert_eq!(a, sampled(50, 3), "the same spec draws the same points");
    assert_ne!(a, sampled(50, 4));
    // Distinct points of the product, in its order.
    let at: Vec<usize> = a.iter().map(|p| full.iter().position(|q| q == p).expect("a point of the product")).collect();
    assert!(at.windows(2).all(|w| w[0] < w[1]), "{at:?}");
    // The whole product: every point, in order; the default seed is 0.
    assert_eq!(sampled(full.len(), 0), full);
    assert_eq!(point_set(&format!(r#"{{"job": "margin", {axes}, "sample": 50}}"#)), sampled(50, 0));
    let plan = spec(&format!(r#"{{"job": "margin", {axes}, "sample": 50}}"#)).unwrap().plan().unwrap();
    assert!(plan.points.iter().enumerate().all(|(i, p)| p.index == i));
    // Uniform: over 3000 seeds, each of 6 zipped points is among 3 drawn about half the time
    // (1500 expected, a standard deviation of 27).
    let zip =
        r#""fixed": {"graph": "graphs/path-end.json"}, "axes": {"kp": [1, 2, 3, 4, 5, 6], "kv": [1, 2, 3, 4, 5, 6]}, "combine": "zip""#;
    let mut hits = [0usize; 6];
    for seed in 0..3000 {
        let plan = spec(&format!(r#"{{"job": "margin", {zip}, "sample": 3, "sample_seed": {seed}}}"#)).unwrap().plan().unwrap();
        for p in &plan.points {
            hits[p.value("kp").unwrap() as usize - 1] += 1;
        }
    }
    assert!(hits.iter().all(|&h| (1350..=1650).contains(&h)), "{hits:?}");
}

#[test]
fn a_sample_is_refused_naming_it_when_out_of_range() {
    let axes = r#""fixed": {"graph": "graphs/path-end.json"}, "axes": {"kp": [1, 2, 3], "kv": [1, 2]}"#;
    let field = |extra: &str| invalid_field(request(&format!(r#"{{"job": "margin", {axes}, {extra}}}"#)).unwrap_err());
    assert_eq!(field(r#""sample": 0"#), "sample");
    assert_eq!(field(r#""sample": 7"#), "sample");
    assert_eq!(field(r#""sample_seed": 1"#), "sample_seed");
    assert_eq!(spec(&format!(r#"{{"job": "margin", {axes}, "sample": 6}}"#)).unwrap().job_count().unwrap(), 6);
    // A product above the bound may be sampled below it; a sample above the bound is refused.
    let steps = (MAX_CAMPAIGN_JOBS as f64).sqrt() as usize + 1;
    let huge = format!(
        r#""fixed": {{"graph": "graphs/path-end.json"}}, "axes": {{"kp": {{"from": 1, "to": 2, "steps": {steps}}}, "kv": {{"from": 1, "to": 2, "steps": {steps}}}}}"#
    );
    assert_eq!(spec(&format!(r#"{{"job": "margin", {huge}, "sample": 10}}"#)).unwrap().job_count().unwrap(), 10);
    let over = spec(&format!(r#"{{"job": "margin", {huge}, "sample": {}}}"#, MAX_CAMPAIGN_JOBS + 1)).unwrap().job_count().unwrap_err();
    assert!(matches!(over, CampaignError::TooManyJobs { jobs, .. } if jobs == MAX_CAMPAIGN_JOBS + 1), "{over}");
}
