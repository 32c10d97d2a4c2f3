//! Voxel-space distance and clustering through the material.
//!
//! **Input → output:** occupied voxels ([`VoxelGraph`]) and one source set
//! per module → a cluster id per voxel: the source set nearest to it by
//! distance measured *through occupied voxels*; and shortest voxel paths
//! between two voxels (the agents' connecting graphs).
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

use crate::error::{Error, Result};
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
}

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
        VoxelGraph { dims, index, cell_of, coords: coords.to_vec(), offsets, weights }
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

/// Dial's algorithm from every source voxel at once.
fn multi_source(graph: &VoxelGraph, seeds: impl Iterator<Item = (u32, i32)>, stop_at: Option<u32>) -> (Vec<i32>, Vec<u32>, Vec<u32>) {
    let n = graph.len();
    let (mut label, mut dist, mut from) = (vec![-1; n], vec![UNREACHED; n], vec![NO_VOXEL; n]);
    const RING: usize = 18; // > the largest step weight
    // Every step costs at least 10, so nothing joins the bucket being
    // settled: it is taken out whole and put back empty (keeping its memory).
    let mut buckets: Vec<Vec<u32>> = vec![Vec::new(); RING];
    let (weights, offsets) = (graph.weights, graph.offsets);
    let mut pending = 0usize;
    for (v, l) in seeds {
        if dist[v as usize] != 0 {
            dist[v as usize] = 0;
            label[v as usize] = l;
            buckets[0].push(v);
            pending += 1;
        }
    }
    let mut current = 0u32;
    while pending > 0 {
        let slot = current as usize % RING;
        let mut settling = std::mem::take(&mut buckets[slot]);
        pending -= settling.len();
        for &v in &settling {
            // A voxel is queued once per improvement; only its last entry,
            // at its final distance, is settled. Settled voxels need no
            // mark: no step can improve on their distance.
            if dist[v as usize] != current {
                continue;
            }
            if Some(v) == stop_at {
                return (label, dist, from);
            }
            let (base, l) = (graph.cell_of[v as usize] as i64, label[v as usize]);
            for (&o, &w) in offsets.iter().zip(&weights) {
                let u = graph.index[(base + o) as usize];
                if u == NO_VOXEL {
                    continue;
                }
                let d = current + w;
                if d < dist[u as usize] {
                    dist[u as usize] = d;
                    label[u as usize] = l;
                    from[u as usize] = v;
                    buckets[d as usize % RING].push(u);
                    pending += 1;
                }
            }
        }
        settling.clear();
        buckets[slot] = settling;
        current += 1;
    }
    (label, dist, from)
}

/// Assigns every voxel to its nearest source set (cluster id = index of the
/// set) by chamfer distance through occupied voxels.
pub fn geodesic_clusters(graph: &VoxelGraph, sources: &[Vec<u32>]) -> Result<Clustering> {
    if let Some(&bad) = sources.iter().flatten().find(|&&v| v as usize >= graph.len()) {
        return Err(Error::Clustering { element: "clustering".into(), reason: format!("source voxel {bad} does not exist") });
    }
    if let Some(empty) = sources.iter().position(|s| s.is_empty()) {
        return Err(Error::Clustering { element: "clustering".into(), reason: format!("source set {empty} is empty") });
    }
    let seeds = sources.iter().enumerate().flat_map(|(l, s)| s.iter().map(move |&v| (v, l as i32)));
    let (labels, distance, _) = multi_source(graph, seeds, None);
    Ok(Clustering { labels, distance })
}

/// Chamfer distance (10 per voxel step) from voxel `from` to every voxel
/// through the material ([`UNREACHED`] where not connected).
pub fn distances_from(graph: &VoxelGraph, from: u32) -> Vec<u32> {
    multi_source(graph, std::iter::once((from, 0)), None).1
}

/// The shortest voxel path from `from` to `to` through occupied voxels
/// (both ends included), or `None` when they are not connected.
pub fn shortest_path(graph: &VoxelGraph, from: u32, to: u32) -> Option<Vec<u32>> {
    let (_, dist, pred) = multi_source(graph, std::iter::once((from, 0)), Some(to));
    if dist[to as usize] == UNREACHED {
        return None;
    }
    let mut path = vec![to];
    while *path.last().unwrap() != from {
        path.push(pred[*path.last().unwrap() as usize]);
    }
    path.reverse();
    Some(path)
}

/// Makes every cluster face-connected (6-connected): a module cut from a
/// cluster whose voxels touch only along edges or at corners falls apart
/// into pieces. Each cluster keeps its largest face-connected part; every
/// other part joins the cluster it shares the most voxel faces with (26
/// neighbours if it shares none). Repeats until nothing changes (at most 32
/// passes). Returns how many voxels changed cluster; deterministic.
pub fn make_face_connected(graph: &VoxelGraph, labels: &mut [i32]) -> usize {
    let face = |v: u32| graph.neighbours(v).filter(|&(_, w)| w == 10).map(|(u, _)| u);
    let mut changed = 0;
    for _pass in 0..32 {
        let mut component = vec![u32::MAX; graph.len()];
        let mut parts: Vec<(i32, Vec<u32>)> = Vec::new();
        for start in 0..graph.len() as u32 {
            if component[start as usize] != u32::MAX || labels[start as usize] < 0 {
                continue;
            }
            let l = labels[start as usize];
            let id = parts.len() as u32;
            let mut members = vec![start];
            component[start as usize] = id;
            let mut at = 0;
            while at < members.len() {
                let v = members[at];
                at += 1;
                for u in face(v) {
                    if component[u as usize] == u32::MAX && labels[u as usize] == l {
                        component[u as usize] = id;
                        members.push(u);
                    }
                }
            }
            parts.push((l, members));
        }
        // The largest part of each cluster stays (ties: the one found first).
        let mut main: std::collections::HashMap<i32, usize> = Default::default();
        for (i, (l, m)) in parts.iter().enumerate() {
            let e = main.entry(*l).or_insert(i);
            if m.len() > parts[*e].1.len() {
                *e = i;
            }
        }
        let mut moved = 0;
        for (i, (l, members)) in parts.iter().enumerate() {
            if main[l] == i {
                continue;
            }
            let mut votes: std::collections::BTreeMap<i32, (usize, usize)> = Default::default();
            for &v in members {
                for (u, w) in graph.neighbours(v) {
                    let other = labels[u as usize];
                    if other >= 0 && other != *l {
                        let e = votes.entry(other).or_default();
                        if w == 10 { e.0 += 1 } else { e.1 += 1 }
                    }
                }
            }
            if let Some((&target, _)) = votes.iter().max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0))) {
                for &v in members {
                    labels[v as usize] = target;
                }
                moved += members.len();
            }
        }
        changed += moved;
        if moved == 0 {
            break;
        }
    }
    changed
}
