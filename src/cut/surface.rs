//! Fine labels conformed to the element: a cutter's module must be one
//! piece, and a cluster's fine cells decide that only where they hold
//! material. Two faults of the fine labels cut modules in pieces, and each
//! piece costs two more intersections to hand over:
//! - an island: fine cells of a cluster inside the element whose only
//!   connection to the rest of the cluster runs outside it (relabelling by
//!   distance and the label repair leave a few);
//! - a clipped cell: a fine cell whose centre lies outside the element but
//!   whose corner holds a sliver of it, labelled unlike the cells that
//!   sliver continues into.
//!
//! **Input → output:** refined labels, the labelled cells they came from,
//! the element and its grid frame → the same labels where, per cluster,
//! every face-connected group of its cells with centres inside the element
//! (fine cells, and unrefined voxels as a whole) but the largest has gone
//! to the cluster across most of its faces, and every fine cell with its
//! centre outside has taken the label most of its face neighbours have,
//! layer by layer outward from the inside cells; then repaired.

use super::labels::{repair_manifold, LabelStore, LabelledCells, NONE};
use super::refine::{fine_index, RefinedLabels};
use crate::bvh::TriangleBvh;
use crate::error::Result;
use crate::grid::GridFrame;
use crate::mesh::union_find_root as root;
use crate::mesh::Mesh;
use glam::IVec3;
use rayon::prelude::*;
use std::collections::BTreeMap;

const FACES: [IVec3; 6] = [IVec3::X, IVec3::NEG_X, IVec3::Y, IVec3::NEG_Y, IVec3::Z, IVec3::NEG_Z];
const UP: [IVec3; 3] = [IVec3::X, IVec3::Y, IVec3::Z];
const NO_NODE: u32 = u32::MAX;

/// Joins islands and relabels clipped cells (see the module doc); returns
/// how many fine cells changed label, the repair's included.
pub(crate) fn conform_to_surface(labels: &mut RefinedLabels, cells: &LabelledCells, element: &Mesh, frame: &GridFrame) -> Result<usize> {
    if labels.refine <= 1 || labels.block_count() == 0 {
        return Ok(0);
    }
    let mut graph = Graph::new(labels, cells, element, frame);
    let before = graph.label.clone();
    graph.join_islands();
    graph.label_outside();
    let changes: Vec<(IVec3, i32)> =
        (0..graph.inside.len()).filter(|&id| graph.label[id] != before[id]).map(|id| (graph.fine_cell(id), graph.label[id])).collect();
    let r = labels.refine;
    let mut boxes: Vec<(IVec3, IVec3)> = Vec::with_capacity(changes.len());
    for (k, &c) in graph.voxels.iter().enumerate() {
        let id = graph.inside.len() + k;
        if graph.label[id] != before[id] {
            labels.set_coarse(c, graph.label[id]);
            boxes.push((c * r - IVec3::ONE, c * r + IVec3::splat(r)));
        }
    }
    let voxel_changes = boxes.len();
    if changes.is_empty() && voxel_changes == 0 {
        return Ok(0);
    }
    for &(f, l) in &changes {
        labels.set_label(f, l)?;
        boxes.push((f - IVec3::ONE, f + IVec3::ONE));
    }
    Ok(changes.len() + voxel_changes + repair_manifold(labels, |_| boxes)?)
}

/// The cells of the element on the two-level lattice: every fine cell of a
/// refined coarse cell (inside the element or not, by its centre), then
/// every unrefined material voxel as one node, always inside.
struct Graph {
    r: i32,
    /// Per block (in the labels' block order), its coarse cell.
    blocks: Vec<IVec3>,
    /// Per fine node (block-major), whether its centre is inside.
    inside: Vec<bool>,
    /// Unrefined material voxels.
    voxels: Vec<IVec3>,
    /// Per node, its label.
    label: Vec<i32>,
    /// Per cell of the labels' dense box, its first node, or [`NO_NODE`].
    node_of: Vec<u32>,
    /// The dense box: min corner and size.
    lo: IVec3,
    dims: IVec3,
    /// Per local index of a fine cell in its block: its coordinates, and
    /// per face (of [`FACES`]) the index step to the neighbour in the same
    /// block (0 on the block's boundary).
    local: Vec<IVec3>,
    within: Vec<[isize; 6]>,
}

impl Graph {
    fn new(labels: &RefinedLabels, cells: &LabelledCells, element: &Mesh, frame: &GridFrame) -> Graph {
        let r = labels.refine;
        let r3 = (r * r * r) as usize;
        let blocks = labels.block_cells();
        let voxels: Vec<IVec3> = (0..cells.coords.len()).filter(|&i| cells.source[i] == i as u32).map(|i| cells.coords[i]).filter(|&c| !labels.is_refined(c)).collect();
        let (lo, dims) = labels.dense_box();
        let mut node_of = vec![NO_NODE; (dims.x * dims.y * dims.z) as usize];
        let dense = |c: IVec3| {
            let q = c - lo;
            ((q.x * dims.y + q.y) * dims.z + q.z) as usize
        };
        let mut label = Vec::with_capacity(blocks.len() * r3 + voxels.len());
        for (b, &c) in blocks.iter().enumerate() {
            node_of[dense(c)] = (b * r3) as u32;
            label.extend_from_slice(labels.fine_block(c).expect("a block"));
        }
        for (k, &c) in voxels.iter().enumerate() {
            node_of[dense(c)] = (blocks.len() * r3 + k) as u32;
            label.push(labels.coarse_label(c));
        }
        // Fine centres by vertical lines in index space, one per fine column.
        let index_space = Mesh { positions: element.positions.iter().map(|&p| frame.to_index(p)).collect(), triangles: element.triangles.clone(), ..Default::default() };
        let bvh = TriangleBvh::new(&index_space);
        let mut order: Vec<usize> = (0..blocks.len()).collect();
        order.sort_unstable_by_key(|&b| blocks[b].to_array());
        let columns: Vec<&[usize]> = order.chunk_by(|&a, &b| blocks[a].x == blocks[b].x && blocks[a].y == blocks[b].y).collect();
        let centre = |f: i32| (f as f64 + 0.5) / r as f64 - 0.5;
        let blocks_ref = &blocks;
        let flags: Vec<(usize, Vec<bool>)> = columns
            .par_iter()
            .flat_map_iter(|column| {
                let c = blocks_ref[column[0]];
                let lines: Vec<Vec<f64>> = (0..r * r).map(|k| bvh.z_line_crossings(centre(c.x * r + k / r), centre(c.y * r + k % r))).collect();
                column.iter().map(move |&b| {
                    let z0 = blocks_ref[b].z * r;
                    let flags = (0..r3 as i32).map(|i| lines[(i / r) as usize].partition_point(|&h| h < centre(z0 + i % r)) % 2 == 1).collect();
                    (b, flags)
                })
            })
            .collect();
        let mut inside = vec![false; blocks.len() * r3];
        for (b, f) in flags {
            inside[b * r3..(b + 1) * r3].copy_from_slice(&f);
        }
        let local: Vec<IVec3> = (0..r3 as i32).map(|i| IVec3::new(i / (r * r), (i / r) % r, i % r)).collect();
        let within = local
            .iter()
            .map(|&l| {
                std::array::from_fn(|k| {
                    let n = l + FACES[k];
                    if n.cmplt(IVec3::ZERO).any() || n.cmpge(IVec3::splat(r)).any() {
                        0
                    } else {
                        ((n.x - l.x) * r * r + (n.y - l.y) * r + (n.z - l.z)) as isize
                    }
                })
            })
            .collect();
        Graph { r, blocks, inside, voxels, label, node_of, lo, dims, local, within }
    }

    fn r3(&self) -> usize {
        (self.r * self.r * self.r) as usize
    }

    fn is_inside(&self, id: usize) -> bool {
        id >= self.inside.len() || self.inside[id]
    }

    /// The fine cell of fine node `id`.
    fn fine_cell(&self, id: usize) -> IVec3 {
        let r3 = self.r3();
        self.blocks[id / r3] * self.r + self.local[id % r3]
    }

    fn first_node(&self, c: IVec3) -> u32 {
        let q = c - self.lo;
        if q.cmplt(IVec3::ZERO).any() || q.cmpge(self.dims).any() {
            return NO_NODE;
        }
        self.node_of[((q.x * self.dims.y + q.y) * self.dims.z + q.z) as usize]
    }

    /// The node holding fine lattice cell `f`.
    fn node_at(&self, f: IVec3) -> Option<usize> {
        let r = self.r;
        let c = f.div_euclid(IVec3::splat(r));
        let first = self.first_node(c);
        if first == NO_NODE {
            return None;
        }
        let first = first as usize;
        if first >= self.inside.len() {
            return Some(first);
        }
        let l = f - c * r;
        Some(first + fine_index(l, r))
    }

    /// The node across face `k` (of [`FACES`]) of fine node `id`.
    fn step(&self, id: usize, k: usize) -> Option<usize> {
        let r3 = self.r3();
        let i = id % r3;
        match self.within[i][k] {
            0 => self.node_at(self.blocks[id / r3] * self.r + self.local[i] + FACES[k]),
            d => Some((id as isize + d) as usize),
        }
    }

    /// Face neighbours of node `id` (a voxel's: one per neighbouring voxel,
    /// one per fine cell across its faces); `up` only toward +axis.
    fn neighbours(&self, id: usize, up: bool, out: &mut Vec<usize>) {
        out.clear();
        let r = self.r;
        let faces: &[IVec3] = if up { &UP } else { &FACES };
        if id < self.inside.len() {
            let ks: &[usize] = if up { &[0, 2, 4] } else { &[0, 1, 2, 3, 4, 5] };
            out.extend(ks.iter().filter_map(|&k| self.step(id, k)));
            return;
        }
        let c = self.voxels[id - self.inside.len()];
        for &e in faces {
            let first = self.first_node(c + e);
            if first == NO_NODE {
                continue;
            }
            if first as usize >= self.inside.len() {
                out.push(first as usize);
                continue;
            }
            let axis = if e.x != 0 { 0 } else if e.y != 0 { 1 } else { 2 };
            let (ua, va) = ((axis + 1) % 3, (axis + 2) % 3);
            for s in 0..r {
                for t in 0..r {
                    let mut q = [0; 3];
                    q[axis] = if e[axis] > 0 { 0 } else { r - 1 };
                    q[ua] = s;
                    q[va] = t;
                    out.push(first as usize + fine_index(IVec3::from_array(q), r));
                }
            }
        }
    }

    /// Per cluster, every face-connected group of its inside nodes but the
    /// largest goes to the cluster across most of its faces (ties: lower).
    fn join_islands(&mut self) {
        let count = self.label.len();
        let mut parent: Vec<u32> = (0..count as u32).collect();
        let mut near = Vec::new();
        for id in 0..count {
            if !self.is_inside(id) || self.label[id] == NONE {
                continue;
            }
            self.neighbours(id, true, &mut near);
            for &j in &near {
                if self.is_inside(j) && self.label[j] == self.label[id] {
                    let (a, b) = (root(&mut parent, id as u32), root(&mut parent, j as u32));
                    parent[a.max(b) as usize] = a.min(b);
                }
            }
        }
        let weight = |id: usize| if id < self.inside.len() { 1u64 } else { self.r3() as u64 };
        let mut size = vec![0u64; count];
        let mut members: Vec<(u32, u32)> = Vec::new();
        for id in 0..count {
            if self.is_inside(id) && self.label[id] != NONE {
                let a = root(&mut parent, id as u32);
                size[a as usize] += weight(id);
                members.push((a, id as u32));
            }
        }
        let mut largest: BTreeMap<i32, (u64, u32)> = BTreeMap::new();
        for (a, &s) in size.iter().enumerate() {
            if s > 0 {
                let e = largest.entry(self.label[a]).or_insert((s, a as u32));
                if s > e.0 {
                    *e = (s, a as u32);
                }
            }
        }
        members.retain(|&(a, _)| largest[&self.label[a as usize]].1 != a);
        members.sort_unstable();
        for island in members.chunk_by(|a, b| a.0 == b.0) {
            let own = self.label[island[0].0 as usize];
            let mut votes: BTreeMap<i32, u64> = BTreeMap::new();
            for &(_, id) in island {
                self.neighbours(id as usize, false, &mut near);
                for &j in &near {
                    let l = self.label[j];
                    if self.is_inside(j) && l != own && l != NONE && l >= 0 {
                        *votes.entry(l).or_default() += 1;
                    }
                }
            }
            if let Some((&to, _)) = votes.iter().max_by(|x, y| x.1.cmp(y.1).then(y.0.cmp(x.0))) {
                island.iter().for_each(|&(_, id)| self.label[id as usize] = to);
            }
        }
    }

    /// Outside fine nodes, layer by layer from the inside ones: the label
    /// most of their labelled face neighbours have (ties: the lower).
    fn label_outside(&mut self) {
        let mut done: Vec<bool> = (0..self.label.len()).map(|id| self.is_inside(id)).collect();
        let mut queued = done.clone();
        let mut near = Vec::new();
        let mut layer: Vec<usize> = Vec::new();
        for id in (0..self.inside.len()).filter(|&id| self.inside[id]) {
            self.neighbours(id, false, &mut near);
            for &j in &near {
                if !queued[j] {
                    queued[j] = true;
                    layer.push(j);
                }
            }
        }
        while !layer.is_empty() {
            let picks: Vec<Option<i32>> = layer
                .par_iter()
                .map(|&id| {
                    let mut votes = [(NONE, 0u32); 6];
                    for j in (0..6).filter_map(|k| self.step(id, k)) {
                        let l = self.label[j];
                        if !done[j] || l == NONE || l < 0 {
                            continue;
                        }
                        if let Some(v) = votes.iter_mut().find(|v| v.0 == l || v.1 == 0) {
                            *v = (l, v.1 + 1);
                        }
                    }
                    votes.into_iter().filter(|v| v.1 > 0).max_by(|a, b| a.1.cmp(&b.1).then(b.0.cmp(&a.0))).map(|v| v.0)
                })
                .collect();
            let mut next = Vec::new();
            for (&id, pick) in layer.iter().zip(picks) {
                if let Some(l) = pick {
                    self.label[id] = l;
                }
                done[id] = true;
                for j in (0..6).filter_map(|k| self.step(id, k)) {
                    if !queued[j] {
                        queued[j] = true;
                        next.push(j);
                    }
                }
            }
            layer = next;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cut::{extend_labels, repair_checkerboards};
    use crate::shapes::box_mesh;
    use crate::voxel::{voxelize, VoxelParams};
    use glam::DVec3;

    #[test]
    fn an_island_inside_the_element_joins_the_cluster_around_it() {
        // A 1 m cube at 0.1 m voxels, split at x = 0.5 into clusters 0 and 1.
        let element = box_mesh(DVec3::ZERO, DVec3::ONE);
        let voxels = voxelize(&element, None, &VoxelParams { voxel_size: 0.1, ..Default::default() }).unwrap();
        let labels: Vec<i32> = voxels.coords.iter().map(|c| i32::from(c.x >= 5)).collect();
        let distance: Vec<f32> = voxels.coords.iter().map(|c| (c.x - if c.x >= 5 { 7 } else { 2 }).abs() as f32).collect();
        let mut cells = extend_labels(&voxels, &labels, &distance, 2);
        repair_checkerboards(&mut cells).unwrap();
        let mut refined = RefinedLabels::refined(&cells, 4).unwrap();
        // A fine cell of cluster 1 in the middle of a refined voxel of
        // cluster 0's side, away from the interface: an island.
        let voxel = IVec3::new(4, 5, 5);
        assert!(refined.is_refined(voxel), "the voxel next to the interface is refined");
        let island = voxel * 4 + IVec3::new(0, 1, 1);
        assert_eq!(refined.fine_label(island), 0);
        refined.set_label(island, 1).unwrap();
        let changed = conform_to_surface(&mut refined, &cells, &element, &voxels.frame).unwrap();
        assert!(changed >= 1);
        assert_eq!(refined.fine_label(island), 0, "the island went back to the cluster around it");
        // The interface itself stays: fine cells either side keep their cluster.
        assert_eq!(refined.fine_label(IVec3::new(5, 5, 5) * 4 + IVec3::new(1, 1, 1)), 1);
        assert_eq!(refined.fine_label(IVec3::new(4, 5, 5) * 4 + IVec3::new(2, 1, 1)), 0);
    }
}
