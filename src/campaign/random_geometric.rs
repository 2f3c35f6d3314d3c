//! Random geometric graphs, the campaign's graph axis `random_geometric` (docs/campaigns.md):
//! `vehicles` vehicles placed uniformly at random in a square of side `side`, two linked (unit
//! weight) when their distance is at most the acoustic `range`.
//!
//! Draw `i` (`0..draws`) is a function of `seed` and `i` only, from its own [`SplitMix64`]
//! stream (the seeding of `simulate --monte-carlo`'s runs): the stream's state is
//! `SplitMix64(seed ^ ((i + 1) · 0xD1B54A32D192ED03)).next_u64()`, and vehicle `v`'s position is
//! its `(2v)`-th and `(2v + 1)`-th uniform in `[0, side)`. So a draw does not depend on the
//! others, on the thread count or on the machine.
//!
//! Only connected draws are kept: a draw whose adjacency has more than one connected
//! component (the graph's own validation, `Graph::new`) is dropped, and the axis holds the
//! connected ones in draw order. The `informed` vehicles (weight 1) are the ones nearest the
//! square's centre `(side/2, side/2)`, ties to the lower index: the target surfaces at the
//! centre of the area and the vehicles closest to it hear it.

use serde::{Deserialize, Serialize};

use crate::campaign::spec::{invalid, CampaignError};
use crate::model::{Graph, GraphError};
use crate::sim::rng::SplitMix64;

/// Most vehicles of a random geometric draw (far above the exact analyses' own size limits,
/// which every point is checked against).
pub const MAX_GEOMETRIC_VEHICLES: usize = 64;

/// Most draws of one axis.
pub const MAX_GEOMETRIC_DRAWS: usize = 100_000;

/// `{"vehicles": n, "side": L, "range": R, "seed": s, "draws": k, "informed": m}` of the graph
/// axis `random_geometric`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomGeometricAxis {
    /// Vehicles per draw, 1 to [`MAX_GEOMETRIC_VEHICLES`].
    pub vehicles: usize,
    /// The square's side L \[m\], > 0.
    pub side: f64,
    /// The acoustic range R \[m\], > 0: vehicles at most R apart are linked.
    pub range: f64,
    /// The seed of the draws.
    pub seed: u64,
    /// How many draws, 1 to [`MAX_GEOMETRIC_DRAWS`]; the disconnected ones are dropped.
    pub draws: usize,
    /// Informed vehicles, 1 to `vehicles`: the ones nearest the square's centre.
    pub informed: usize,
}

/// One draw: its index, the vehicles' positions, and the graph when it is connected.
#[derive(Debug, Clone, PartialEq)]
pub struct GeometricDraw {
    /// The draw's index, `0..draws`.
    pub draw: usize,
    /// Each vehicle's position `[x, y]` in the square \[m\].
    pub positions: Vec<[f64; 2]>,
    /// The adjacency: 1 where two vehicles are at most `range` apart, else 0.
    pub adjacency: Vec<Vec<f64>>,
    /// The pinning gains: 1 for the `informed` vehicles nearest the centre, else 0.
    pub informed: Vec<f64>,
}

/// A connected draw of the axis, as a campaign uses it.
#[derive(Debug, Clone, PartialEq)]
pub struct GeometricGraph {
    /// The draw's index, `0..draws`.
    pub draw: usize,
    /// The graph.
    pub graph: Graph,
}

impl RandomGeometricAxis {
    fn validate(&self) -> Result<(), CampaignError> {
        let field = |f: &str| format!("axes.graph.random_geometric.{f}");
        if !(1..=MAX_GEOMETRIC_VEHICLES).contains(&self.vehicles) {
            return Err(invalid(&field("vehicles"), format!("{}: must be in 1..={MAX_GEOMETRIC_VEHICLES}", self.vehicles)));
        }
        for (name, value) in [("side", self.side), ("range", self.range)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(invalid(&field(name), format!("{value}: must be finite and > 0")));
            }
        }
        if !(1..=MAX_GEOMETRIC_DRAWS).contains(&self.draws) {
            return Err(invalid(&field("draws"), format!("{}: must be in 1..={MAX_GEOMETRIC_DRAWS}", self.draws)));
        }
        if !(1..=self.vehicles).contains(&self.informed) {
            return Err(invalid(&field("informed"), format!("{}: must be in 1..={}", self.informed, self.vehicles)));
        }
        Ok(())
    }

    /// Draw `i`: a function of the seed and `i` only (module docs), connected or not.
    pub fn draw(&self, i: usize) -> GeometricDraw {
        let stream = self.seed ^ (i as u64).wrapping_add(1).wrapping_mul(0xD1B5_4A32_D192_ED03);
        let mut rng = SplitMix64::new(SplitMix64::new(stream).next_u64());
        let positions: Vec<[f64; 2]> = (0..self.vehicles).map(|_| [rng.uniform(0.0, self.side), rng.uniform(0.0, self.side)]).collect();
        let linked = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]) <= self.range;
        let adjacency = (0..self.vehicles)
            .map(|r| (0..self.vehicles).map(|c| if r != c && linked(positions[r], positions[c]) { 1.0 } else { 0.0 }).collect())
            .collect();
        let centre = [self.side / 2.0, self.side / 2.0];
        let distance = |p: [f64; 2]| (p[0] - centre[0]).hypot(p[1] - centre[1]);
        let mut order: Vec<usize> = (0..self.vehicles).collect();
        // A stable sort: ties keep the lower index first.
        order.sort_by(|&a, &b| distance(positions[a]).total_cmp(&distance(positions[b])));
        let mut informed = vec![0.0; self.vehicles];
        for &v in order.iter().take(self.informed) {
            informed[v] = 1.0;
        }
        GeometricDraw { draw: i, positions, adjacency, informed }
    }
}

/// The connected draws of `axis`, in draw order (module docs); none connected is an error
/// naming the axis.
pub fn random_geometric_graphs(axis: &RandomGeometricAxis) -> Result<Vec<GeometricGraph>, CampaignError> {
    axis.validate()?;
    let mut out = Vec::new();
    for i in 0..axis.draws {
        let d = axis.draw(i);
        match Graph::new(d.adjacency, d.informed) {
            Ok(graph) => out.push(GeometricGraph { draw: i, graph }),
            Err(GraphError::Disconnected(_)) => {}
            Err(source) => return Err(CampaignError::Graph { field: format!("axes.graph.random_geometric (draw {i})"), source }),
        }
    }
    if out.is_empty() {
        return Err(invalid(
            "axes.graph.random_geometric",
            format!(
                "none of the {} draws is connected (range {} in a square of side {}): a longer range, a smaller square or more draws",
                axis.draws, axis.range, axis.side
            ),
        ));
    }
    Ok(out)
}
