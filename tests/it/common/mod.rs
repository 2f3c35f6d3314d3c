//! Shared fixtures of the integration tests.

use std::ops::{Range, RangeInclusive};
use std::path::PathBuf;
use std::process::{Command, Output};

use nalgebra::{DMatrix, SymmetricEigen};
use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::{FileFailurePersistence, RngAlgorithm, TestRng, TestRunner};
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

/// The path of a shipped input, `rel` relative to `examples/` (e.g. `graphs/path-end.json`).
pub fn example(rel: &str) -> String {
    format!("{}/examples/{rel}", env!("CARGO_MANIFEST_DIR"))
}

/// The `uuvlmi` binary, ready for arguments.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_uuvlmi"))
}

/// Runs the `uuvlmi` binary with `args` to completion.
pub fn uuvlmi(args: &[&str]) -> Output {
    bin().args(args).output().expect("the binary runs")
}

/// Runs the `uuvlmi` binary: (exit code, stdout, stderr).
pub fn cli(args: &[&str]) -> (i32, String, String) {
    let o = uuvlmi(args);
    (o.status.code().expect("exit code"), String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
}

/// Writes `contents` to the file `name` in a folder of this test binary's temporary directory
/// named by `tag` and the process id, and returns its path. Every module runs in the same
/// process, so each passes its own `tag` (its name) to keep its files apart.
pub fn temp_file(tag: &str, name: &str, contents: &str) -> String {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, contents).unwrap();
    path.display().to_string()
}

/// Largest eigenvalue of a symmetric matrix (nalgebra).
pub fn lambda_max(m: &DMatrix<f64>) -> f64 {
    SymmetricEigen::new(m.clone()).eigenvalues.max()
}

/// Smallest eigenvalue of a symmetric matrix (nalgebra).
pub fn lambda_min(m: &DMatrix<f64>) -> f64 {
    SymmetricEigen::new(m.clone()).eigenvalues.min()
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

/// Reproducible draws from proptest strategies outside `proptest!`, for tests that run a few
/// fixed pseudo-random cases: the same seed gives the same values.
pub struct Draws(TestRunner);

impl Draws {
    pub fn new(seed: u64) -> Self {
        let mut bytes = [0u8; 32];
        bytes[..8].copy_from_slice(&seed.to_le_bytes());
        Draws(TestRunner::new_with_rng(ProptestConfig::default(), TestRng::from_seed(RngAlgorithm::ChaCha, &bytes)))
    }

    pub fn draw<S: Strategy>(&mut self, strategy: S) -> S::Value {
        strategy.new_tree(&mut self.0).expect("a strategy without filters").current()
    }
}

/// The law of [`connected_graph`]: how many vehicles, the edge weights, how many extra edges,
/// who is informed and with which pinning weight `b_i`.
#[derive(Clone, Debug)]
pub struct GraphLaw {
    /// The number of vehicles `n`, uniform in this range.
    pub vehicles: RangeInclusive<usize>,
    /// Every edge weight `a_ij`, independent and uniform in this range.
    pub weights: Range<f64>,
    /// The probability that a pair of vehicles not joined by the spanning tree is joined too.
    pub extra_edge: f64,
    /// The probability that a vehicle is informed, independently of the others.
    pub informed: f64,
    /// The pinning weight `b_i` of a vehicle drawn informed.
    pub pinning: Pinning,
    /// How at least one vehicle is made informed.
    pub ensure_informed: EnsureInformed,
}

/// The pinning weight `b_i` of an informed vehicle.
#[derive(Clone, Debug)]
pub enum Pinning {
    /// `b_i = 1`.
    Unit,
    /// `b_i` uniform in the range.
    Uniform(Range<f64>),
}

/// How [`connected_graph`] makes sure some vehicle is informed (`H = L + B ≻ 0`).
#[derive(Clone, Copy, Debug)]
pub enum EnsureInformed {
    /// If no vehicle was drawn informed, vehicle 0 gets `b_0 = 1`.
    FirstIfNone,
    /// If no vehicle was drawn informed, a uniformly drawn vehicle gets `b_i = 1`.
    RandomIfNone,
    /// A uniformly drawn vehicle always gets `b_i = 1` (replacing its own draw).
    RandomAlways,
}

/// Random connected weighted graphs for the property tests (and, through [`Draws`], for fixed
/// pseudo-random cases): `n` vehicles, a random spanning tree (vehicle `i ≥ 1` joined to a
/// parent uniform in `0..i`), each other pair joined with probability `law.extra_edge`, weights
/// uniform in `law.weights`; each vehicle informed with probability `law.informed` and pinning
/// weight per `law.pinning`, and one more made informed per `law.ensure_informed`. Connected with
/// an informed vehicle by construction, so `H = L + B ≻ 0`.
///
/// The tree parent is drawn as `U{0..999} mod i` (each parent has probability 1/i to within
/// 0.001), and the draws come in a fixed order (parents, n² weights, n² extra-edge coins, the
/// informed draws, the fallback vehicle): that order is what the seeds persisted in the
/// `*.proptest-regressions` files replay, so it must not change.
pub fn connected_graph(law: GraphLaw) -> impl Strategy<Value = Graph> {
    law.vehicles.clone().prop_flat_map(move |n| {
        let pinning = match &law.pinning {
            Pinning::Unit => prop::option::weighted(law.informed, Just(1.0)).boxed(),
            Pinning::Uniform(range) => prop::option::weighted(law.informed, range.clone()).boxed(),
        };
        let ensure = law.ensure_informed;
        let fallback = match ensure {
            EnsureInformed::FirstIfNone => Just(0).boxed(),
            EnsureInformed::RandomIfNone | EnsureInformed::RandomAlways => (0..n).boxed(),
        };
        (
            prop::collection::vec(0usize..1000, n),
            prop::collection::vec(law.weights.clone(), n * n),
            prop::collection::vec(prop::bool::weighted(law.extra_edge), n * n),
            prop::collection::vec(pinning, n),
            fallback,
        )
            .prop_map(move |(parents, weights, extra, informed, fallback)| {
                // The weight of the pair {i, j}, i > j, is weights[i n + j], tree edge or not.
                let mut a = vec![vec![0.0; n]; n];
                for i in 1..n {
                    let j = parents[i] % i;
                    a[i][j] = weights[i * n + j];
                    a[j][i] = a[i][j];
                }
                for i in 0..n {
                    for j in (i + 1)..n {
                        if extra[i * n + j] && a[i][j] == 0.0 {
                            a[i][j] = weights[j * n + i];
                            a[j][i] = a[i][j];
                        }
                    }
                }
                let mut b: Vec<f64> = informed.iter().map(|x| x.unwrap_or(0.0)).collect();
                if matches!(ensure, EnsureInformed::RandomAlways) || b.iter().all(|&x| x == 0.0) {
                    b[fallback] = 1.0;
                }
                Graph::new(a, b).expect("connected by construction")
            })
    })
}
