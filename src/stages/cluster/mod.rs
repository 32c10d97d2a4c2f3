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
//! order of distance.
//!
//! Ties: where two source sets are equally near, the lower cluster id wins
//! (or the lower of a seeded rank, [`VoxelGraph::with_tie_order`]), and a
//! voxel several sets hold as a source is the lowest's. The clustering is
//! then a function of the graph and the sources alone, not of the order the
//! search visits voxels in — which is what lets [`Clusters::update`] redo
//! only what moved sources can change and still give the full result.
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

/// A queue entry's flag: relax every step from the cell, not only the
/// steps its predecessor left ([`pruned_steps`]) — for the cells an update
/// settles again, whose predecessor it did not settle.
const RESEED: u32 = 1 << 31;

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
        let cells = (padded.x * padded.y * padded.z) as usize;
        // Queue entries keep one bit of a cell index as a flag (`RESEED`).
        assert!(cells < RESEED as usize, "a voxel box of {cells} cells");
        let mut index = vec![NO_VOXEL; cells];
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
#[derive(Clone)]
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
        let mut search = Search {
            graph: graph.key,
            label: vec![-1; cells],
            dist: vec![0; cells],
            via: vec![SEED; cells],
            reached: keep_reached.then(Vec::new),
        };
        search.restart(graph);
        search
    }
    /// Back to unreached, every cell (the memory kept).
    fn restart(&mut self, graph: &VoxelGraph) {
        for (d, &id) in self.dist.iter_mut().zip(&graph.index) {
            *d = if id == NO_VOXEL { 0 } else { UNREACHED };
        }
        self.label.fill(-1);
        self.via.fill(SEED);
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

/// The rank of cluster `label` in a tie between clusters: the lower wins
/// (the label itself in the natural order).
fn label_rank(tie_seed: u64, label: i32) -> u64 {
    if tie_seed == 0 {
        label as u64
    } else {
        tie_rank(tie_seed, label as usize, SEED)
    }
}

/// Dial's algorithm into `search`: from the source voxels `seeds` (label
/// per voxel; where a voxel comes twice, the lower label holds it), and
/// from the cells `reseed` (sorted by distance, already at it), each
/// settled again with every step relaxed when the search reaches its
/// distance. Only improvements are taken — a shorter distance, or at the
/// same distance a cluster of lower rank — so on a search that already
/// holds distances it settles what those improve, and on an unreached one
/// everything. Stops when the voxel `stop_at` is settled.
fn multi_source(
    graph: &VoxelGraph,
    search: &mut Search,
    seeds: impl Iterator<Item = (u32, i32)>,
    reseed: &[(u32, u32)],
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
        let c = graph.cell_of[v as usize] as usize;
        if dist[c] != 0 || l < label[c] {
            if let (Some(r), UNREACHED) = (reached.as_mut(), dist[c]) {
                r.push(c as u32);
            }
            (dist[c], label[c], via[c]) = (0, l, SEED);
            buckets[0].push(c as u32);
            pending += 1;
        }
    }
    let mut reseed = reseed.iter().peekable();
    let mut current = 0u32;
    loop {
        if pending == 0 {
            // Nothing queued: on to the next cell to settle again, if any.
            match reseed.peek() {
                Some(&&(d, _)) => current = current.max(d),
                None => break,
            }
        }
        let slot = current as usize % RING;
        while let Some(&(_, c)) = reseed.next_if(|&&(d, _)| d == current) {
            buckets[slot].push(c | RESEED);
            pending += 1;
        }
        let mut settling = std::mem::take(&mut buckets[slot]);
        pending -= settling.len();
        for &entry in &settling {
            let c = entry & !RESEED;
            // A cell is queued once per improvement; only its entries at
            // its final distance are settled (more than one only where a
            // lower-ranked cluster took it at the same distance, which
            // offers nothing new). Settled cells need no mark: no step can
            // improve on their distance.
            if dist[c as usize] != current {
                continue;
            }
            if Some(c) == stop_at {
                return;
            }
            let l = label[c as usize];
            let rank = label_rank(tie_seed, l);
            let relax = if entry & RESEED != 0 { SEED } else { via[c as usize] };
            for &k in &graph.relax[relax as usize] {
                let u = (c as i64 + offsets[k as usize]) as usize;
                let d = current + weights[k as usize];
                if d < dist[u] {
                    if let (Some(r), UNREACHED) = (reached.as_mut(), dist[u]) {
                        r.push(u as u32);
                    }
                    (dist[u], label[u], via[u]) = (d, l, k);
                    buckets[d as usize % RING].push(u as u32);
                    pending += 1;
                } else if d == dist[u] {
                    // Not settled yet (it settles at d > current).
                    if label[u] != l {
                        if rank < label_rank(tie_seed, label[u]) {
                            // Queued again: in an update it may not be queued
                            // at all, and what it offers changes with it.
                            (label[u], via[u]) = (l, k);
                            buckets[d as usize % RING].push(u as u32);
                            pending += 1;
                        }
                    } else if tie_seed != 0 && tie_rank(tie_seed, u, k) < tie_rank(tie_seed, u, via[u]) {
                        // Only the predecessor changes.
                        via[u] = k;
                    }
                }
            }
        }
        settling.clear();
        buckets[slot] = settling;
        current += 1;
    }
}

/// The source voxels that hold their cluster: `(voxel, cluster)` sorted by
/// voxel, one per voxel (the lowest cluster of those that list it).
fn effective_sources(sources: &[Vec<u32>]) -> Vec<(u32, i32)> {
    let mut held: Vec<(u32, i32)> =
        sources.iter().enumerate().flat_map(|(l, s)| s.iter().map(move |&v| (v, l as i32))).collect();
    held.sort_unstable();
    held.dedup_by_key(|h| h.0);
    held
}

/// Checks that every source voxel is a voxel of `graph` and no source set
/// is empty.
fn check_sources(graph: &VoxelGraph, sources: &[Vec<u32>]) -> Result<()> {
    use crate::foundation::error::ClusteringProblem;
    let problem = if let Some(&bad) = sources.iter().flatten().find(|&&v| v as usize >= graph.len()) {
        ClusteringProblem::MissingSourceVoxel { voxel: bad, voxels: graph.len() }
    } else if let Some(empty) = sources.iter().position(|s| s.is_empty()) {
        ClusteringProblem::EmptySourceSet { set: empty }
    } else {
        return Ok(());
    };
    Err(Error::Clustering { element: "clustering".into(), problem })
}

/// A clustering that can follow its sources: [`Clusters::update`] to new
/// source sets gives exactly what [`Clusters::new`] of them would, at the
/// cost of what changed.
#[derive(Clone)]
pub struct Clusters {
    /// The graph it was made on ([`VoxelGraph::key`]).
    graph: u64,
    search: Search,
    /// [`effective_sources`] of the sources it holds.
    sources: Vec<(u32, i32)>,
}

impl Clusters {
    /// The clustering of `sources` (see [`geodesic_clusters`]).
    pub fn new(graph: &VoxelGraph, sources: &[Vec<u32>]) -> Result<Clusters> {
        check_sources(graph, sources)?;
        let held = effective_sources(sources);
        let mut search = Search::new(graph, false);
        multi_source(graph, &mut search, held.iter().copied(), &[], None);
        Ok(Clusters { graph: graph.key, search, sources: held })
    }

    /// Now the clustering of `sources` (as many sets or not). Only voxels
    /// whose nearest source was a voxel that no longer holds its cluster are
    /// searched again — that voxel's subtree of the search — from the
    /// voxels around them, with the sources that are new; every voxel a new
    /// source comes nearer to follows from them. The result equals
    /// [`Clusters::new`]`(graph, sources)`: distances are shortest
    /// distances, and ties go by the rule of [`multi_source`], whatever the
    /// order voxels were reached in.
    pub fn update(&mut self, graph: &VoxelGraph, sources: &[Vec<u32>]) -> Result<()> {
        assert_eq!(self.graph, graph.key, "clusters updated on another graph");
        check_sources(graph, sources)?;
        let held = effective_sources(sources);
        // Both lists are sorted by voxel: what only the old one holds has
        // gone, what only the new one holds has come.
        let (mut gone, mut came) = (Vec::new(), Vec::new());
        let (mut old, mut new) = (self.sources.iter().peekable(), held.iter().peekable());
        loop {
            match (old.peek(), new.peek()) {
                (Some(a), Some(b)) if a == b => {
                    old.next();
                    new.next();
                }
                (Some(a), b) if b.is_none_or(|b| a.0 <= b.0) => gone.extend(old.next().map(|a| a.0)),
                (_, Some(_)) => came.extend(new.next().copied()),
                _ => break, // both at their ends
            }
        }
        self.sources = held;
        if gone.is_empty() && came.is_empty() {
            return Ok(());
        }
        let Search { label, dist, via, .. } = &mut self.search;
        // The subtrees of the sources gone: a voxel reached from one of them
        // (by its step `via`) goes with it. Where that is a third of the
        // graph or more, searching it all again from the sources costs less
        // (a voxel searched again costs about what two cost from scratch);
        // a quarter of the sources gone is about that.
        if 4 * gone.len() > self.sources.len() {
            self.search_all(graph);
            return Ok(());
        }
        let mut lost: Vec<u32> = gone.iter().map(|&v| graph.cell_of[v as usize]).collect();
        for &c in &lost {
            (dist[c as usize], label[c as usize], via[c as usize]) = (UNREACHED, -1, SEED);
        }
        let mut k = 0;
        while k < lost.len() {
            if 3 * lost.len() > graph.len() {
                self.search_all(graph);
                return Ok(());
            }
            let c = lost[k] as i64;
            k += 1;
            for (step, &o) in graph.offsets.iter().enumerate() {
                let u = (c + o) as usize;
                if label[u] >= 0 && via[u] == step as u8 {
                    (dist[u], label[u], via[u]) = (UNREACHED, -1, SEED);
                    lost.push(u as u32);
                }
            }
        }
        // The voxels around them are settled again, with every step.
        let mut around: Vec<(u32, u32)> = lost
            .iter()
            .flat_map(|&c| graph.offsets.iter().map(move |&o| (c as i64 + o) as usize))
            .filter(|&u| label[u] >= 0)
            .map(|u| (dist[u], u as u32))
            .collect();
        around.sort_unstable();
        around.dedup();
        multi_source(graph, &mut self.search, came.into_iter(), &around, None);
        Ok(())
    }

    /// The whole search again, from the sources it holds.
    fn search_all(&mut self, graph: &VoxelGraph) {
        self.search.restart(graph);
        multi_source(graph, &mut self.search, self.sources.iter().copied(), &[], None);
    }

    /// Cluster id per voxel, −1 where no source reaches.
    pub fn labels(&self, graph: &VoxelGraph) -> Vec<i32> {
        Search::gather(graph, &self.search.label)
    }

    /// The clustering, per voxel.
    pub fn clustering(&self, graph: &VoxelGraph) -> Clustering {
        Clustering { labels: self.labels(graph), distance: Search::gather(graph, &self.search.dist) }
    }
}

/// Assigns every voxel to its nearest source set (cluster id = index of the
/// set) by chamfer distance through occupied voxels.
pub fn geodesic_clusters(graph: &VoxelGraph, sources: &[Vec<u32>]) -> Result<Clustering> {
    Ok(Clusters::new(graph, sources)?.clustering(graph))
}

/// Chamfer distance (10 per voxel step) from voxel `from` to every voxel
/// through the material ([`UNREACHED`] where not connected).
pub fn distances_from(graph: &VoxelGraph, from: u32) -> Vec<u32> {
    let mut search = Search::new(graph, false);
    multi_source(graph, &mut search, std::iter::once((from, 0)), &[], None);
    Search::gather(graph, &search.dist)
}

/// The shortest voxel path from `from` to `to` through occupied voxels
/// (both ends included), or `None` when they are not connected.
pub fn shortest_path(graph: &VoxelGraph, from: u32, to: u32) -> Option<Vec<u32>> {
    with_scratch(graph, |search| {
        multi_source(graph, search, std::iter::once((from, 0)), &[], Some(to));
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

    /// A lumpy blob with a hole and a thin bridge, so equal distances and
    /// detours abound.
    fn blob() -> (Vec<IVec3>, UVec3) {
        let coords: Vec<IVec3> = (0..24)
            .flat_map(|x| (0..18).flat_map(move |y| (0..10).map(move |z| IVec3::new(x, y, z))))
            .filter(|c| {
                let p = c.as_dvec3() - glam::DVec3::new(11.5, 8.5, 4.5);
                let hole = p.x.abs() < 3.0 && p.y.abs() < 3.0;
                let lump =
                    (p.x / 12.0).powi(2) + (p.y / 9.0).powi(2) + (p.z / 5.0).powi(2) + 0.15 * (p.x + 0.7 * p.y).sin();
                lump < 1.0 && !hole
            })
            .collect();
        (coords, UVec3::new(24, 18, 10))
    }

    #[test]
    fn an_update_gives_what_clustering_from_scratch_gives() {
        let (coords, dims) = blob();
        let mut rng = 0x2545_F491_4F6C_DD1Du64;
        let mut next = move |n: usize| {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng % n as u64) as usize
        };
        for tie in [0, 7] {
            let graph = VoxelGraph::new(&coords, dims).with_tie_order(tie);
            let n = graph.len();
            // Sources as agents make them: paths between voxel pairs, some
            // overlapping (a voxel two sets hold), moved a little each step.
            let mut ends: Vec<u32> = (0..10).map(|_| next(n) as u32).collect();
            let sources_of = |ends: &[u32]| -> Vec<Vec<u32>> {
                ends.chunks(2).map(|p| shortest_path(&graph, p[0], p[1]).expect("connected")).collect()
            };
            let mut clusters = Clusters::new(&graph, &sources_of(&ends)).unwrap();
            let mut changed_steps = 0;
            for step in 0..60 {
                // Move one to three ends to a neighbour, or (now and then) far.
                for _ in 0..1 + next(3) {
                    let a = next(ends.len());
                    ends[a] = if step % 17 == 16 {
                        next(n) as u32
                    } else {
                        let near: Vec<u32> = graph.neighbours(ends[a]).map(|(u, _)| u).collect();
                        near[next(near.len())]
                    };
                }
                let sources = sources_of(&ends);
                let before = clusters.labels(&graph);
                clusters.update(&graph, &sources).unwrap();
                let full = geodesic_clusters(&graph, &sources).unwrap();
                let updated = clusters.clustering(&graph);
                assert_eq!(updated.distance, full.distance, "tie order {tie}, step {step}: distances");
                assert_eq!(updated.labels, full.labels, "tie order {tie}, step {step}: labels");
                assert!(full.labels.iter().all(|&l| l >= 0));
                changed_steps += usize::from(before != full.labels);
            }
            assert!(changed_steps > 30, "only {changed_steps} of 60 steps changed a label");
        }
    }
}
