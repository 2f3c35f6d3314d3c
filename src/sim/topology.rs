//! Switching communication topologies: the graph in force changes during a run, by a given
//! schedule or at random (seeded) with a minimum dwell time. Every graph satisfies the paper's
//! Assumptions 1–2 on its own (a [`Graph`]), and all have the same vehicles.
//!
//! A switch takes effect at the first grid point at or after its time, so each RK4 step runs on
//! one graph (the right-hand side is then smooth within the step).

use serde::Serialize;

use super::rng::SplitMix64;
use super::SimError;
use crate::Graph;

/// Most switches one run may make (a random topology with a tiny dwell is refused before it is drawn).
pub(crate) const MAX_SWITCHES: usize = 1_000_000;

/// Most distinct graphs in a topology (each costs a step-size check and an update-law flow).
pub(crate) const MAX_TOPOLOGY_GRAPHS: usize = 64;

/// When the graph changes.
#[derive(Debug, Clone, PartialEq)]
pub enum Switching {
    /// Entry k's graph is in force from `times[k]` (`times[0]` = 0, increasing).
    Schedule(Vec<f64>),
    /// Starts on graph 0; after a dwell drawn uniformly in [min_dwell, 2 min_dwell] switches to
    /// a graph drawn uniformly among the others.
    Random {
        /// The shortest dwell on a graph \[s\].
        min_dwell: f64,
    },
}

/// A topology that changes during a run (`"topology"` in a scenario).
#[derive(Debug, Clone, PartialEq)]
pub struct Topology {
    /// The schedule's entries in order, or the random topology's candidates.
    pub graphs: Vec<Graph>,
    /// When the graph changes.
    pub switching: Switching,
    /// How the file names each graph's field (`topology.schedule[1].graph`), for errors.
    pub fields: Vec<String>,
}

fn bad(message: impl Into<String>) -> SimError {
    SimError::Input(message.into())
}

impl Topology {
    /// The rules, naming the field: at least one graph, all with the same number of vehicles,
    /// a schedule starting at 0 with times at least `dt` apart, a dwell of at least `dt`, a bounded
    /// number of switches and of distinct graphs.
    pub fn validate(&self, dt: f64, duration: f64) -> Result<(), SimError> {
        let field = |k: usize| self.fields.get(k).cloned().unwrap_or_else(|| format!("topology graph {k}"));
        let first = self.graphs.first().ok_or_else(|| bad("`topology` needs at least one graph"))?;
        for (k, g) in self.graphs.iter().enumerate().skip(1) {
            if g.n() != first.n() {
                return Err(bad(format!(
                    "`{}` has {} vehicles but `{}` has {}: every graph must have the same vehicles",
                    field(k),
                    g.n(),
                    field(0),
                    first.n()
                )));
            }
        }
        if self.classes().is_none() {
            return Err(bad(format!("`topology`: more than {MAX_TOPOLOGY_GRAPHS} distinct graphs")));
        }
        match &self.switching {
            Switching::Schedule(times) => {
                if times.len() != self.graphs.len() {
                    return Err(bad("`topology.schedule`: one time per graph"));
                }
                if times[0] != 0.0 {
                    return Err(bad(format!("`topology.schedule[0].t` = {} must be 0 (the graph in force from the start)", times[0])));
                }
                for (k, pair) in times.windows(2).enumerate() {
                    if !(pair[1].is_finite() && pair[1] - pair[0] >= dt * (1.0 - 1e-9)) {
                        return Err(bad(format!(
                            "`topology.schedule[{}].t` = {} must be finite and at least `dt` = {dt} after the previous entry's {}",
                            k + 1,
                            pair[1],
                            pair[0]
                        )));
                    }
                }
            }
            Switching::Random { min_dwell } => {
                if !(min_dwell.is_finite() && *min_dwell >= dt * (1.0 - 1e-9)) {
                    return Err(bad(format!("`topology.random.min_dwell` = {min_dwell} must be finite and >= `dt` = {dt}")));
                }
                if duration / min_dwell > MAX_SWITCHES as f64 {
                    return Err(bad(format!(
                        "`topology.random.min_dwell` = {min_dwell}: up to {:e} switches over `duration`, at most {MAX_SWITCHES:e}",
                        duration / min_dwell
                    )));
                }
            }
        }
        Ok(())
    }

    /// The distinct graphs: for each graph its class (0, 1, … in order of first appearance),
    /// and the first graph of each class. `None` beyond `MAX_TOPOLOGY_GRAPHS` classes (so a
    /// long schedule of different graphs costs at most that many comparisons per entry).
    pub fn classes(&self) -> Option<(Vec<usize>, Vec<usize>)> {
        let (mut class, mut firsts) = (Vec::with_capacity(self.graphs.len()), Vec::<usize>::new());
        for (k, g) in self.graphs.iter().enumerate() {
            match firsts.iter().position(|&f| &self.graphs[f] == g) {
                Some(c) => class.push(c),
                None if firsts.len() == MAX_TOPOLOGY_GRAPHS => return None,
                None => {
                    class.push(firsts.len());
                    firsts.push(k);
                }
            }
        }
        Some((class, firsts))
    }

    /// The switches of one run at step `dt` over `duration`: (grid step, graph index), the first
    /// at step 0. Random choices from `seed`.
    pub fn realize(&self, seed: u64, dt: f64, duration: f64) -> Vec<(usize, usize)> {
        let steps = (duration / dt).round() as usize;
        let to_step = |t: f64| (t / dt - 1e-9).ceil().max(0.0) as usize;
        let mut switches = vec![(0, 0)];
        match &self.switching {
            Switching::Schedule(times) => {
                for (k, &t) in times.iter().enumerate().skip(1) {
                    let step = to_step(t);
                    if step > steps {
                        break;
                    }
                    switches.push((step, k));
                }
            }
            Switching::Random { min_dwell } => {
                let mut rng = SplitMix64::new(seed);
                let (mut t, mut graph) = (0.0, 0);
                let count = self.graphs.len();
                loop {
                    t += rng.uniform(*min_dwell, 2.0 * min_dwell);
                    let step = to_step(t);
                    if step > steps || count < 2 {
                        break;
                    }
                    // Uniform among the other graphs.
                    let pick = ((rng.next_unit() * (count - 1) as f64) as usize).min(count - 2);
                    graph = if pick >= graph { pick + 1 } else { pick };
                    switches.push((step, graph));
                }
            }
        }
        switches
    }
}

/// The switches one run made (`summary.json`, `topology`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TopologyReport {
    /// How many graphs the topology lists (the `graph` column indexes them).
    pub graphs: usize,
    /// The scenario's `seed` (random switching).
    pub seed: u64,
    /// The grid times at which the graph changed \[s\].
    pub switch_times: Vec<f64>,
    /// The graph in force from t = 0, then after each switch.
    pub sequence: Vec<usize>,
}
