//! Shared fixtures of the integration tests.

use proptest::prelude::ProptestConfig;
use proptest::test_runner::FileFailurePersistence;
use uuvlmi::Graph;

/// Every shipped topology in `examples/graphs/` (name without `.json`, graph), sorted by name:
/// the connected unit-weight 3-vehicle graphs (`docs/topologies.md`).
pub fn shipped_topologies() -> Vec<(String, Graph)> {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/graphs");
    let mut out: Vec<(String, Graph)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .map(|p| (p.file_stem().unwrap().to_string_lossy().into_owned(), Graph::from_path(&p).unwrap()))
        .collect();
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

/// proptest's default configuration, with failing cases persisted beside the test's module as
/// `<module>.proptest-regressions` (e.g. `tests/it/delay_tracking.proptest-regressions`) and
/// replayed from there. proptest's own default, `SourceParallel`, would use
/// `tests/proptest-regressions/<module>.txt` here, since the modules sit beside a `main.rs`.
pub fn proptest_config() -> ProptestConfig {
    ProptestConfig {
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource("proptest-regressions"))),
        ..ProptestConfig::default()
    }
}
