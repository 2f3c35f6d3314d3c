//! Every graph and gains file shipped in `examples/` parses and validates, so a user copying one
//! starts from a valid file.

use std::path::Path;

use uuvlmi::{Gains, Graph};

fn json_files(dir: &str) -> Vec<std::path::PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|entry| entry.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    files.sort();
    files
}

#[test]
fn shipped_graphs_validate_and_cover_every_connected_three_vehicle_topology() {
    let files = json_files("examples/graphs");
    let mut three_vehicle = Vec::new();
    for file in &files {
        let graph = Graph::from_path(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        if graph.n() == 3 {
            three_vehicle.push(graph);
        }
    }
    // Up to relabelling, a connected unit-weight graph on 3 vertices is the path or the
    // triangle; the informed sets up to the graph's symmetry are 5 on the path
    // ({end}, {middle}, {end, middle}, {both ends}, {all}) and 3 on the triangle (1, 2, 3 informed).
    let count = |edges: usize, informed: usize| {
        three_vehicle.iter().filter(|g| (g.adjacency().sum() / 2.0) as usize == edges && g.informed().sum() as usize == informed).count()
    };
    assert_eq!([count(2, 1), count(2, 2), count(2, 3)], [2, 2, 1], "path topologies");
    assert_eq!([count(3, 1), count(3, 2), count(3, 3)], [1, 1, 1], "triangle topologies");
    // The path graphs with the same number of informed vehicles differ by where they sit:
    // their H = L + B have different spectra, so no file repeats another up to relabelling.
    for informed in [1.0, 2.0] {
        let spectra: Vec<_> = three_vehicle
            .iter()
            .filter(|g| g.adjacency().sum() == 4.0 && g.informed().sum() == informed)
            .map(|g| g.h_eigen_range())
            .collect();
        assert_eq!(spectra.len(), 2);
        assert!((spectra[0].0 - spectra[1].0).abs() > 1e-3, "{spectra:?}");
    }
}

#[test]
fn shipped_gains_validate() {
    let files = json_files("examples/gains");
    assert!(!files.is_empty());
    for file in files {
        Gains::from_path(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    }
}

#[test]
fn the_shipped_fleet_graphs_validate_and_their_exact_margin_is_confirmed_by_the_dense_route() {
    // examples/graphs/fleets/: seeded random geometric graphs of 50 and 200 vehicles (docs/scale.md),
    // every tenth informed with unequal weights. Second route: the crossings confirmed by a dense
    // SVD of the n×n characteristic matrix give the same margin as the witness route.
    use uuvlmi::{tracking_exact_margin_checked, CrossingCheck};
    for (name, n) in [("fleet-50", 50), ("fleet-200", 200)] {
        let g = Graph::from_path(Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("examples/graphs/fleets/{name}.json"))).unwrap();
        assert_eq!(g.n(), n);
        let weights: Vec<f64> = g.informed().iter().copied().filter(|b| *b > 0.0).collect();
        assert_eq!(weights.len(), n / 10, "{name}");
        assert!(weights.iter().any(|w| (w - weights[0]).abs() > 1e-3), "{name}: unequal weights");
        let witness = tracking_exact_margin_checked(&g, 1.5, 3.0, CrossingCheck::Witness).unwrap().max_tau().unwrap();
        let dense = tracking_exact_margin_checked(&g, 1.5, 3.0, CrossingCheck::Svd).unwrap().max_tau().unwrap();
        assert!((witness - dense).abs() <= 1e-9 * dense, "{name}: {witness} vs {dense}");
        assert!(witness > 0.5 && witness < 10.0, "{name}: {witness}");
    }
}
