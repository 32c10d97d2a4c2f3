//! Voxel-space distance and clustering through the material.
//!
//! **Input → output:** occupied voxels ([`VoxelGraph`]) and one source set
//! per module → a cluster id per voxel: the source set nearest to it by
//! distance measured *through occupied voxels*; and shortest voxel paths
//! between two voxels (the agents' connecting graphs); clusters made
//! face-connected by absorbing their islands ([`make_face_connected`]).
//!
//! Metric: the 26-neighbour chamfer distance with integer weights 10, 14 and
//! 17 for face, edge and corner steps (≈ 1, √2, √3 × 10; it over-estimates
//! straight-line distance by at most ~13 %). Integer weights let a bucket
//! queue (Dial's algorithm) replace a heap: every voxel is settled once, in
//! order of distance, ties by insertion order, so results are deterministic.
//!
//! Invariant: every voxel's cluster is that of the neighbour it was reached
//! from, so each cluster is one 26-connected region containing its sources
//! whenever its source set is 26-connected (a voxel path is).

mod islands;

pub(crate) use islands::majority_label;
pub use islands::make_face_connected;

use crate::foundation::error::{Error, Result};
use glam::{IVec3, UVec3};

const NO_VOXEL: u32 = u32::MAX;
/// Distance of a voxel no source reaches.
pub const UNREACHED: u32 = u32::MAX;

/// Occupied voxels with a dense index for neighbour look-ups. The index box
/// is padded by one cell on every side, so a neighbour's cell is the voxel's
/// cell plus a fixed offset, with no bounds checks in the hot loop.
pub struct VoxelGraph {
    dims: UVec3,
    /// Padded dense index: voxel id per cell, `NO_VOXEL` where empty.
    index: Vec<u32>,
    /// Linear padded cell of each voxel.
    cell_of: Vec<u32>,
    coords: Vec<IVec3>,
    offsets: [i64; 26],
    weights: [u32; 26],
    /// Per step a voxel was reached by (and [`SEED`] for a source), the
    /// steps worth relaxing from it: see [`pruned_steps`].
    relax: Vec<Vec<u8>>,
    /// Unique per graph made: a thread's reusable search knows its graph.
    key: u64,
    /// How ties are broken ([`VoxelGraph::with_tie_order`]).
    tie_seed: u64,
}

/// The step index of a source voxel, reached by no step.
const SEED: u8 = 26;

/// The 26 neighbour steps with chamfer weights 10, 14, 17.
fn steps() -> Vec<(IVec3, u8)> {
    let mut s = Vec::with_capacity(26);
    for dz in -1..=1 {
        for dy in -1..=1 {
            for dx in -1..=1 {
                let d = IVec3::new(dx, dy, dz);
                let weight = match d.abs().element_sum() {
                    0 => continue,
                    1 => 10,
                    2 => 14,
                    _ => 17,
                };
                s.push((d, weight));
            }
        }
    }
    s
}

/// For a voxel v reached from p by step d, a neighbour u = v + e that is
/// also p's neighbour with w(d + e) ≤ w(d) + w(e) cannot be improved
/// through v: p, settled before v, already offered u at most that distance
/// (or p's own predecessor did, by the same argument). Skipping those
/// relaxations changes no distance, label or predecessor, and leaves 9 of
/// the 26 steps after a face step, 15 after an edge step and 19 after a
/// corner step.
fn pruned_steps(steps: &[(IVec3, u8)]) -> Vec<Vec<u8>> {
    let weight = |d: IVec3| steps.iter().find(|s| s.0 == d).map(|s| s.1);
    let mut relax: Vec<Vec<u8>> = steps
        .iter()
        .map(|&(d, wd)| {
            (0..steps.len() as u8)
                .filter(|&k| {
                    let (e, we) = steps[k as usize];
                    let via_p = d + e;
                    let redundant = via_p == IVec3::ZERO || weight(via_p).is_some_and(|w| w <= wd + we);
                    !redundant
                })
                .collect()
        })
        .collect();
    relax.push((0..steps.len() as u8).collect());
    relax
}

impl VoxelGraph {
    /// The graph of `coords`, all inside `0 <= ijk < dims`.
    pub fn new(coords: &[IVec3], dims: UVec3) -> Self {
        let padded = dims.as_i64vec3() + 2;
        let cell = |c: IVec3| ((c.x as i64 + 1) * padded.y + (c.y as i64 + 1)) * padded.z + (c.z as i64 + 1);
        let mut index = vec![NO_VOXEL; (padded.x * padded.y * padded.z) as usize];
        let cell_of: Vec<u32> = coords.iter().map(|&c| cell(c) as u32).collect();
        for (id, &k) in cell_of.iter().enumerate() {
            index[k as usize] = id as u32;
        }
        let steps = steps();
        let offsets = std::array::from_fn(|k| {
            let d = steps[k].0.as_i64vec3();
            (d.x * padded.y + d.y) * padded.z + d.z
        });
        let weights = std::array::from_fn(|k| steps[k].1 as u32);
        let relax = pruned_steps(&steps);
        static GRAPHS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let key = GRAPHS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        VoxelGraph { dims, index, cell_of, coords: coords.to_vec(), offsets, weights, relax, key, tie_seed: 0 }
    }

    /// The same graph with ties between equally short paths broken another
    /// way: where a second predecessor offers a voxel the same distance, a
    /// hash of the voxel, the two steps and `seed` picks which one it is
    /// reached from (0: the first offer, as always). Distances do not
    /// change; which of two equally short paths a search returns, and which
    /// source wins a voxel at equal distance, do. For tests of how much a
    /// result depends on it.
    pub fn with_tie_order(mut self, seed: u64) -> Self {
        self.tie_seed = seed;
        self
    }

    /// Number of voxels.
    pub fn len(&self) -> usize {
        self.coords.len()
    }
    /// True without voxels.
    pub fn is_empty(&self) -> bool {
        self.coords.is_empty()
    }
    /// Coordinates of voxel `id`.
    pub fn coord(&self, id: u32) -> IVec3 {
        self.coords[id as usize]
    }
    /// The id of the voxel at `c`, if occupied.
    pub fn id(&self, c: IVec3) -> Option<u32> {
        if c.cmplt(IVec3::ZERO).any() || c.cmpge(self.dims.as_ivec3()).any() {
            return None;
        }
        let padded = self.dims.as_i64vec3() + 2;
        let k = ((c.x as i64 + 1) * padded.y + (c.y as i64 + 1)) * padded.z + (c.z as i64 + 1);
        let id = self.index[k as usize];
        (id != NO_VOXEL).then_some(id)
    }
    /// The voxel at `id`'s coordinates plus `step` (each component −1, 0 or
    /// 1), if occupied: one look-up in the padded index, no bounds checks.
    pub fn step_from(&self, id: u32, step: IVec3) -> Option<u32> {
        debug_assert!(step.abs().max_element() <= 1);
        let padded = self.dims.as_i64vec3() + 2;
        let offset = (step.x as i64 * padded.y + step.y as i64) * padded.z + step.z as i64;
        let n = self.index[(self.cell_of[id as usize] as i64 + offset) as usize];
        (n != NO_VOXEL).then_some(n)
    }

    /// Occupied 26-neighbours of voxel `id` with their step weights.
    pub fn neighbours(&self, id: u32) -> impl Iterator<Item = (u32, u32)> + '_ {
        let base = self.cell_of[id as usize] as i64;
        self.offsets.iter().zip(&self.weights).filter_map(move |(&o, &w)| {
            let n = self.index[(base + o) as usize];
            (n != NO_VOXEL).then_some((n, w))
        })
    }
}

/// Result of [`geodesic_clusters`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Clustering {
    /// Cluster id per voxel, −1 where no source reaches.
    pub labels: Vec<i32>,
    /// Chamfer distance (10 per voxel step) to the nearest source.
    pub distance: Vec<u32>,
}

/// The state of a search, per cell of the graph's padded index box: label,
/// distance and the step it was reached by. Indexing by cell spares the
/// hot loop the look-up from cell to voxel: an empty cell has distance 0,
/// so no step ever improves it.
///
/// A search that stops early (a path) touches a small part of a large
/// graph; its state is kept per thread and only the cells it reached are
/// reset, so a short path costs what it explores, not the graph's size.
struct Search {
    /// The graph it was set up for ([`VoxelGraph::key`]).
    graph: u64,
    label: Vec<i32>,
    dist: Vec<u32>,
    /// Index of the step from the predecessor ([`SEED`] for a source).
    via: Vec<u8>,
    /// Cells reached, when kept for the reset.
    reached: Option<Vec<u32>>,
}

impl Search {
    fn new(graph: &VoxelGraph, keep_reached: bool) -> Search {
        let cells = graph.index.len();
        let dist = graph.index.iter().map(|&id| if id == NO_VOXEL { 0 } else { UNREACHED }).collect();
        Search {
            graph: graph.key,
            label: vec![-1; cells],
            dist,
            via: vec![SEED; cells],
            reached: keep_reached.then(Vec::new),
        }
    }
    /// Back to unreached, the cells this search reached only.
    fn reset(&mut self) {
        for c in self.reached.as_mut().expect("a reusable search").drain(..) {
            (self.label[c as usize], self.dist[c as usize], self.via[c as usize]) = (-1, UNREACHED, SEED);
        }
    }
    /// Per voxel of `graph`, the value of `per_cell`.
    fn gather<T: Copy>(graph: &VoxelGraph, per_cell: &[T]) -> Vec<T> {
        graph.cell_of.iter().map(|&c| per_cell[c as usize]).collect()
    }
}

thread_local! {
    /// Each thread's reusable search for early-stopping queries.
    static SCRATCH: std::cell::RefCell<Option<Search>> = const { std::cell::RefCell::new(None) };
}

/// Runs `query` with this thread's reusable search state for `graph`
/// (reset afterwards, cheaply).
fn with_scratch<T>(graph: &VoxelGraph, query: impl FnOnce(&mut Search) -> T) -> T {
    SCRATCH.with_borrow_mut(|slot| {
        if slot.as_ref().is_none_or(|s| s.graph != graph.key) {
            *slot = Some(Search::new(graph, true));
        }
        let search = slot.as_mut().expect("just set");
        let out = query(search);
        search.reset();
        out
    })
}

/// A seeded hash of reaching cell `u` by step `k`: the lower wins a tie.
fn tie_rank(seed: u64, u: usize, k: u8) -> u64 {
    let mut z = seed ^ (u as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (k as u64).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Dial's algorithm from every source voxel at once, into `search`
/// (unreached on entry). Stops when the voxel `stop_at` is settled.
fn multi_source(
    graph: &VoxelGraph,
    search: &mut Search,
    seeds: impl Iterator<Item = (u32, i32)>,
    stop_at: Option<u32>,
) {
    let Search { label, dist, via, reached, .. } = search;
    const RING: usize = 18; // > the largest step weight
                            // Every step costs at least 10, so nothing joins the bucket being
                            // settled: it is taken out whole and put back empty (keeping its memory).
    let mut buckets: Vec<Vec<u32>> = vec![Vec::new(); RING];
    let (weights, offsets, tie_seed) = (graph.weights, graph.offsets, graph.tie_seed);
    let stop_at = stop_at.map(|v| graph.cell_of[v as usize]);
    let mut pending = 0usize;
    for (v, l) in seeds {
        let c = graph.cell_of[v as usize];
        if dist[c as usize] != 0 {
            if let Some(r) = reached.as_mut() {
                r.push(c);
            }
            (dist[c as usize], label[c as usize], via[c as usize]) = (0, l, SEED);
            buckets[0].push(c);
            pending += 1;
        }
    }
    let mut current = 0u32;
    while pending > 0 {
        let slot = current as usize % RING;
        let mut settling = std::mem::take(&mut buckets[slot]);
        pending -= settling.len();
        for &c in &settling {
            // A cell is queued once per improvement; only its last entry,
            // at its final distance, is settled. Settled cells need no
            // mark: no step can improve on their distance.
            if dist[c as usize] != current {
                continue;
            }
            if Some(c) == stop_at {
                return;
            }
            let l = label[c as usize];
            for &k in &graph.relax[via[c as usize] as usize] {
                let u = (c as i64 + offsets[k as usize]) as usize;
                let d = current + weights[k as usize];
                if d < dist[u] {
                    if let (Some(r), UNREACHED) = (reached.as_mut(), dist[u]) {
                        r.push(u as u32);
                    }
                    (dist[u], label[u], via[u]) = (d, l, k);
                    buckets[d as usize % RING].push(u as u32);
                    pending += 1;
                } else if tie_seed != 0 && d == dist[u] && tie_rank(tie_seed, u, k) < tie_rank(tie_seed, u, via[u]) {
                    // Not settled yet (it settles at d > current): only the
                    // predecessor and the label change.
                    (label[u], via[u]) = (l, k);
                }
            }
        }
        settling.clear();
        buckets[slot] = settling;
        current += 1;
    }
}

/// Assigns every voxel to its nearest source set (cluster id = index of the
/// set) by chamfer distance through occupied voxels.
pub fn geodesic_clusters(graph: &VoxelGraph, sources: &[Vec<u32>]) -> Result<Clustering> {
    if let Some(&bad) = sources.iter().flatten().find(|&&v| v as usize >= graph.len()) {
        return Err(Error::Clustering {
            element: "clustering".into(),
            problem: crate::foundation::error::ClusteringProblem::MissingSourceVoxel {
                voxel: bad,
                voxels: graph.len(),
            },
        });
    }
    if let Some(empty) = sources.iter().position(|s| s.is_empty()) {
        return Err(Error::Clustering {
            element: "clustering".into(),
            problem: crate::foundation::error::ClusteringProblem::EmptySourceSet { set: empty },
        });
    }
    let seeds = sources.iter().enumerate().flat_map(|(l, s)| s.iter().map(move |&v| (v, l as i32)));
    let mut search = Search::new(graph, false);
    multi_source(graph, &mut search, seeds, None);
    Ok(Clustering { labels: Search::gather(graph, &search.label), distance: Search::gather(graph, &search.dist) })
}

/// Chamfer distance (10 per voxel step) from voxel `from` to every voxel
/// through the material ([`UNREACHED`] where not connected).
pub fn distances_from(graph: &VoxelGraph, from: u32) -> Vec<u32> {
    let mut search = Search::new(graph, false);
    multi_source(graph, &mut search, std::iter::once((from, 0)), None);
    Search::gather(graph, &search.dist)
}

/// The shortest voxel path from `from` to `to` through occupied voxels
/// (both ends included), or `None` when they are not connected.
pub fn shortest_path(graph: &VoxelGraph, from: u32, to: u32) -> Option<Vec<u32>> {
    with_scratch(graph, |search| {
        multi_source(graph, search, std::iter::once((from, 0)), Some(to));
        let mut cell = graph.cell_of[to as usize] as usize;
        if search.dist[cell] == UNREACHED {
            return None;
        }
        let mut path = vec![to];
        while search.via[cell] != SEED {
            cell = (cell as i64 - graph.offsets[search.via[cell] as usize]) as usize;
            path.push(graph.index[cell]);
        }
        path.reverse();
        Some(path)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn another_tie_order_gives_another_path_of_the_same_length() {
        // A 12 × 6 plate: from one corner to a point 11 along and 4 across
        // there are many paths of 4 diagonal and 7 straight steps.
        let coords: Vec<IVec3> = (0..12).flat_map(|x| (0..6).map(move |y| IVec3::new(x, y, 0))).collect();
        let length = |graph: &VoxelGraph, path: &[u32]| -> i32 {
            path.windows(2)
                .map(|w| if (graph.coord(w[0]) - graph.coord(w[1])).abs().element_sum() == 1 { 10 } else { 14 })
                .sum()
        };
        let paths: Vec<Vec<IVec3>> = (0..6)
            .map(|tie| {
                let graph = VoxelGraph::new(&coords, UVec3::new(12, 6, 1)).with_tie_order(tie);
                let (from, to) = (graph.id(IVec3::ZERO).unwrap(), graph.id(IVec3::new(11, 4, 0)).unwrap());
                let path = shortest_path(&graph, from, to).unwrap();
                assert_eq!(length(&graph, &path), 7 * 10 + 4 * 14, "tie order {tie}");
                path.iter().map(|&v| graph.coord(v)).collect()
            })
            .collect();
        assert!(paths.iter().any(|p| *p != paths[0]), "every tie order gave the same path");
    }
}
