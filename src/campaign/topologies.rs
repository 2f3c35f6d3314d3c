//! Every topology of a small team, up to isomorphism: the connected graphs on `n` vehicles (unit
//! weights) and, on each, every set of `k` informed vehicles up to the graph's automorphisms, so
//! that a sweep over topologies runs each distinct case once.
//!
//! Graphs on `n` vertices are grown from those on `n − 1` by adding a vertex with every possible
//! neighbourhood (every graph arises so: remove its last vertex), and kept once per isomorphism
//! class by a canonical form, the largest adjacency bit pattern over all `n!` relabellings. That
//! is exhaustive and simple, and cheap for the sizes a sweep over *all* topologies can afford
//! (`n ≤ 7`: 1044 graphs, 853 of them connected; 5040 relabellings each).

use std::collections::BTreeSet;

use crate::model::{Graph, GraphError};

/// Largest team for which every topology is enumerated (`n = 8` has 11 117 connected graphs and
/// 40 320 relabellings each: a sweep over all of them is no longer a quick question).
pub const MAX_ENUMERATED_VEHICLES: usize = 7;

/// Why the topologies could not be enumerated.
#[derive(Debug, thiserror::Error)]
pub enum TopologyError {
    /// `n` is 0 or above [`MAX_ENUMERATED_VEHICLES`].
    #[error("n = {0}: every topology is enumerated for 1..={MAX_ENUMERATED_VEHICLES} vehicles")]
    TooManyVehicles(usize),
    /// No informed set of that size exists (`k = 0`, or `k > n`).
    #[error("informed = {informed}: must be in 1..={n} for n = {n} vehicles")]
    InformedCount {
        /// The requested number of informed vehicles.
        informed: usize,
        /// The number of vehicles.
        n: usize,
    },
    /// A generated graph failed validation (a bug: every generated graph is connected).
    #[error(transparent)]
    Graph(#[from] GraphError),
}

/// A graph on at most [`MAX_ENUMERATED_VEHICLES`] vertices as the bits of its upper triangle:
/// bit `pair(i, j)` is set when `i` and `j` are linked.
type Bits = u32;

fn pair(n: usize, i: usize, j: usize) -> u32 {
    let (i, j) = if i < j { (i, j) } else { (j, i) };
    // Row-major upper triangle of an n × n matrix.
    (i * (2 * n - i - 1) / 2 + (j - i - 1)) as u32
}

fn linked(n: usize, bits: Bits, i: usize, j: usize) -> bool {
    bits & (1 << pair(n, i, j)) != 0
}

/// Every permutation of `0..n` (Heap's algorithm).
fn permutations(n: usize) -> Vec<Vec<usize>> {
    fn heap(k: usize, p: &mut Vec<usize>, out: &mut Vec<Vec<usize>>) {
        if k <= 1 {
            out.push(p.clone());
            return;
        }
        for i in 0..k {
            heap(k - 1, p, out);
            let swap = if k.is_multiple_of(2) { i } else { 0 };
            p.swap(swap, k - 1);
        }
    }
    let mut out = Vec::new();
    heap(n, &mut (0..n).collect(), &mut out);
    out
}

/// The graph relabelled by `perm` (vertex `i` becomes `perm[i]`).
fn relabel(n: usize, bits: Bits, perm: &[usize]) -> Bits {
    let mut out = 0;
    for i in 0..n {
        for j in i + 1..n {
            if linked(n, bits, i, j) {
                out |= 1 << pair(n, perm[i], perm[j]);
            }
        }
    }
    out
}

/// Each relabelling as a map of pair bits (`table[p][pair(i, j)] = pair(p[i], p[j])`), so that a
/// relabelling costs one lookup per link.
fn pair_tables(n: usize, perms: &[Vec<usize>]) -> Vec<Vec<u32>> {
    let pairs: Vec<(usize, usize)> = (0..n).flat_map(|i| (i + 1..n).map(move |j| (i, j))).collect();
    perms.iter().map(|p| pairs.iter().map(|&(i, j)| pair(n, p[i], p[j])).collect()).collect()
}

fn canonical(bits: Bits, tables: &[Vec<u32>]) -> Bits {
    let relabelled = |table: &Vec<u32>| {
        let (mut rest, mut out) = (bits, 0);
        while rest != 0 {
            let b = rest.trailing_zeros();
            out |= 1 << table[b as usize];
            rest &= rest - 1;
        }
        out
    };
    tables.iter().map(relabelled).max().unwrap_or(bits)
}

fn connected(n: usize, bits: Bits) -> bool {
    let mut seen = vec![false; n];
    let mut stack = vec![0];
    seen[0] = true;
    while let Some(v) = stack.pop() {
        let neighbours: Vec<usize> = (0..n).filter(|&w| w != v && !seen[w] && linked(n, bits, v, w)).collect();
        for w in neighbours {
            seen[w] = true;
            stack.push(w);
        }
    }
    seen.into_iter().all(|s| s)
}

/// One representative (canonical form) of every graph on `n` vertices, connected or not.
fn all_graphs(n: usize) -> BTreeSet<Bits> {
    let mut classes: BTreeSet<Bits> = [0].into_iter().collect(); // one vertex
    for m in 2..=n {
        let tables = pair_tables(m, &permutations(m));
        let mut next = BTreeSet::new();
        for &g in &classes {
            // The graph on m − 1 vertices, written on m vertices, plus every neighbourhood of m − 1.
            let mut base = 0;
            for i in 0..m - 1 {
                for j in i + 1..m - 1 {
                    if linked(m - 1, g, i, j) {
                        base |= 1 << pair(m, i, j);
                    }
                }
            }
            for nbhd in 0..(1u32 << (m - 1)) {
                let mut bits = base;
                for i in 0..m - 1 {
                    if nbhd & (1 << i) != 0 {
                        bits |= 1 << pair(m, i, m - 1);
                    }
                }
                next.insert(canonical(bits, &tables));
            }
        }
        classes = next;
    }
    classes
}

/// The number of graphs on `n` vertices up to isomorphism, connected or all.
pub fn count_graphs(n: usize, connected_only: bool) -> Result<usize, TopologyError> {
    if n == 0 || n > MAX_ENUMERATED_VEHICLES {
        return Err(TopologyError::TooManyVehicles(n));
    }
    Ok(all_graphs(n).into_iter().filter(|&g| !connected_only || connected(n, g)).count())
}

/// Every connected topology of `n` vehicles with unit link weights, each with every set of
/// `informed` informed vehicles (weight 1) up to the graph's automorphisms, in a fixed order.
pub fn connected_topologies(n: usize, informed: usize) -> Result<Vec<Graph>, TopologyError> {
    if n == 0 || n > MAX_ENUMERATED_VEHICLES {
        return Err(TopologyError::TooManyVehicles(n));
    }
    if informed == 0 || informed > n {
        return Err(TopologyError::InformedCount { informed, n });
    }
    let perms = permutations(n);
    let mut out = Vec::new();
    for g in all_graphs(n).into_iter().filter(|&g| connected(n, g)) {
        let automorphisms: Vec<&Vec<usize>> = perms.iter().filter(|p| relabel(n, g, p) == g).collect();
        let mut sets = BTreeSet::new();
        for subset in (0..(1u32 << n)).filter(|s| s.count_ones() as usize == informed) {
            let image = |p: &Vec<usize>| (0..n).filter(|&i| subset & (1 << i) != 0).fold(0u32, |acc, i| acc | (1 << p[i]));
            sets.insert(automorphisms.iter().map(|p| image(p)).max().unwrap_or(subset));
        }
        for set in sets {
            let adjacency = (0..n).map(|i| (0..n).map(|j| if i != j && linked(n, g, i, j) { 1.0 } else { 0.0 }).collect()).collect();
            let weights = (0..n).map(|i| if set & (1 << i) != 0 { 1.0 } else { 0.0 }).collect();
            out.push(Graph::new(adjacency, weights)?);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// OEIS A000088 (graphs on n nodes: 1, 2, 4, 11, 34, 156, 1044) and A001349 (connected
    /// graphs on n nodes: 1, 1, 2, 6, 21, 112, 853).
    #[test]
    fn counts_match_the_published_sequences() {
        let all = [1, 2, 4, 11, 34, 156];
        let connected = [1, 1, 2, 6, 21, 112];
        for n in 1..=6 {
            assert_eq!(count_graphs(n, false).unwrap(), all[n - 1], "graphs on {n}");
            assert_eq!(count_graphs(n, true).unwrap(), connected[n - 1], "connected graphs on {n}");
        }
        assert_eq!((count_graphs(7, false).unwrap(), count_graphs(7, true).unwrap()), (1044, 853));
        assert!(count_graphs(0, true).is_err() && count_graphs(8, true).is_err());
    }

    /// On the path of 3 the informed end and the informed middle are the two single-informed
    /// cases; the triangle has one. Every topology is a valid graph (connected, someone informed),
    /// and no two are isomorphic (checked by brute force over relabellings).
    #[test]
    fn informed_sets_are_counted_up_to_automorphism() {
        let t = connected_topologies(3, 1).unwrap();
        assert_eq!(t.len(), 3); // path-end, path-middle, triangle
        let t = connected_topologies(4, 2).unwrap();
        let perms = permutations(4);
        let key = |g: &Graph| {
            let bits = (0..4)
                .flat_map(|i| (i + 1..4).map(move |j| (i, j)))
                .filter(|&(i, j)| g.adjacency()[(i, j)] > 0.0)
                .fold(0, |a, (i, j)| a | (1 << pair(4, i, j)));
            let set = (0..4).filter(|&i| g.informed()[i] > 0.0).fold(0u32, |a, i| a | (1 << i));
            perms
                .iter()
                .map(|p| (relabel(4, bits, p), (0..4).filter(|&i| set & (1 << i) != 0).fold(0u32, |a, i| a | (1 << p[i]))))
                .max()
                .unwrap()
        };
        let keys: BTreeSet<_> = t.iter().map(key).collect();
        assert_eq!(keys.len(), t.len(), "two topologies are isomorphic");
        // Complete: every labelled connected graph with every informed pair, canonicalized by
        // brute force, gives exactly these classes.
        let mut brute = BTreeSet::new();
        for bits in (0..(1u32 << 6)).filter(|&b| connected(4, b)) {
            for set in (0..16u32).filter(|s| s.count_ones() == 2) {
                brute.insert(
                    perms
                        .iter()
                        .map(|p| (relabel(4, bits, p), (0..4).filter(|&i| set & (1 << i) != 0).fold(0u32, |a, i| a | (1 << p[i]))))
                        .max()
                        .unwrap(),
                );
            }
        }
        assert_eq!(brute, keys);
        assert!(connected_topologies(3, 0).is_err() && connected_topologies(3, 4).is_err());
    }
}
