//! The constraint-generation search on a set ([`uuvlmi::max_set_range_end`]) against the plain route that
//! solves every member's conditions in every test, and against direct solves of every condition at
//! the ends of its bracket.

use std::path::Path;

use uuvlmi::{
    app::switching::{read_graph_set, set_loops, set_settings, switching, SwitchingRequest, SET_REL_TOL},
    check_common, check_set, max_common_range_end_warm, max_set_range_end, ActiveSet, DelayRange, RateBound, SetOutcome, TvdSettings,
};

fn set(name: &str) -> Vec<(String, uuvlmi::Graph)> {
    read_graph_set(Path::new(&crate::common::example(&format!("graph-sets/{name}.json")))).unwrap()
}

fn paper_gains() -> uuvlmi::Gains {
    uuvlmi::Gains::from_path(crate::common::example("gains/paper-example2.json")).unwrap()
}

/// Both ends of a search's bracket re-solved with every condition of every member (the plain
/// solve, not the active set): the certified `τ2` passes, the failure above it does not, and
/// they are within the search's tolerance.
fn bracket_holds_with_every_condition(systems: &[uuvlmi::LkfSystem], order: usize, certified: f64, failed: f64) {
    let settings = set_settings();
    let at = |t: f64| check_common(systems, order, &DelayRange::new(0.0, t, RateBound::Bounded(0.0)).unwrap(), &settings).unwrap();
    assert!(at(certified).certified, "order {order}: {certified} not certified by the plain solve");
    assert!(!at(failed).certified, "order {order}: {failed} certified by the plain solve, above the search's value");
    assert!(failed - certified <= SET_REL_TOL * failed * (1.0 + 1e-12), "order {order}: bracket [{certified}, {failed}]");
}

/// On the three-path set, orders 0 and 1, one test at a time and two at once: the same largest
/// delay as the plain search (each is within its tolerance of the same boundary), and the
/// bracket confirmed by the plain solve.
#[test]
fn active_set_search_matches_the_plain_search_on_path_three() {
    let gains = paper_gains();
    let settings = set_settings();
    let loops = set_loops(&set("path-three"), gains.kp, gains.kv, 0.0, settings.h_cap).unwrap();
    let upper = loops.upper.unwrap();
    for parallel_probes in [false, true] {
        let search = TvdSettings { parallel_probes, ..set_settings() };
        let mut active = ActiveSet::new();
        let (mut plain_known, mut set_known) = (None, None);
        for order in 0..=1 {
            let plain =
                max_common_range_end_warm(&loops.systems, order, 0.0, RateBound::Bounded(0.0), upper, plain_known, &settings).unwrap();
            let fast =
                max_set_range_end(&loops.systems, order, 0.0, RateBound::Bounded(0.0), upper, set_known, &mut active, &search).unwrap();
            let (p, f) = (plain.certified.unwrap(), fast.certified.unwrap());
            assert!((p - f).abs() <= SET_REL_TOL * p.max(f), "order {order}, pairs {parallel_probes}: plain {p} vs active set {f}");
            bracket_holds_with_every_condition(&loops.systems, order, f, fast.failed_above.unwrap());
            (plain_known, set_known) = (Some(p), Some(f));
        }
        assert!(active.len() <= 2 * loops.systems.len());
    }
}

/// On the shipped set of all eight 3-vehicle graphs, as `margin --graphs` runs it (orders 0 and
/// 1, two tests at once): each order's bracket confirmed by the plain solve of all 16 conditions at both ends, and
/// order 0 equal to the plain search.
#[test]
fn active_set_search_on_all_3_vehicle_graphs_is_confirmed_by_the_plain_solve() {
    let graphs = set("all-3-vehicle");
    let gains = paper_gains();
    let out = switching(&SwitchingRequest::new(graphs.clone(), gains.clone(), 1, None).unwrap()).unwrap();
    let settings = set_settings();
    let loops = set_loops(&graphs, gains.kp, gains.kv, 0.0, settings.h_cap).unwrap();
    for m in &out.details.orders {
        bracket_holds_with_every_condition(&loops.systems, m.order, m.certified.unwrap(), m.failed_above.unwrap());
    }
    let plain = max_common_range_end_warm(&loops.systems, 0, 0.0, RateBound::Bounded(0.0), loops.upper.unwrap(), None, &settings).unwrap();
    let (p, f) = (plain.certified.unwrap(), out.details.orders[0].certified.unwrap());
    assert!((p - f).abs() <= SET_REL_TOL * p.max(f), "order 0: plain {p} vs active set {f}");
    assert!(out.details.conditions_kept <= 16 && out.details.solves.len() == 2);
}

/// A test's verdict is the plain solve's: a delay the plain solve certifies passes, one it does
/// not fails, starting from an empty active set (which then grows only as far as needed).
#[test]
fn set_check_agrees_with_the_plain_solve_from_an_empty_active_set() {
    let gains = paper_gains();
    let settings = set_settings();
    let loops = set_loops(&set("path-three"), gains.kp, gains.kv, 0.0, settings.h_cap).unwrap();
    let upper = loops.upper.unwrap();
    for fraction in [0.3, 0.95] {
        let range = DelayRange::new(0.0, fraction * upper, RateBound::Bounded(0.0)).unwrap();
        let plain = check_common(&loops.systems, 1, &range, &settings).unwrap().certified;
        let mut active = ActiveSet::new();
        let outcome = check_set(&loops.systems, 1, &range, &mut active, &settings).unwrap();
        assert_eq!(outcome == SetOutcome::Certified, plain, "tau2 = {} upper", fraction);
        assert!(active.len() <= 2 * loops.systems.len());
    }
}
