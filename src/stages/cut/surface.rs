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
//!
//! The repair can leave a few new islands, so there is a second pass, on
//! what the repair changed only: groups of fewer than [`SMALL_ISLAND`]
//! cells next to a repaired cell are joined (a cluster's largest group is
//! far larger; a cluster that small gets the whole search again), and the
//! outside cells the changes reach are labelled again, in the layers of the
//! first pass. Groups are found within each block in parallel, then joined
//! across blocks.

use super::labels::{repair_manifold, LabelStore, LabelledCells, NONE};
use super::lattice::fine_index;
use super::refine::RefinedLabels;
use crate::foundation::bvh::TriangleBvh;
use crate::foundation::error::Result;
use crate::foundation::grid::GridFrame;
use crate::foundation::mesh::Mesh;
use crate::foundation::union_find::UnionFind;
use crate::stages::cluster::majority_label;
use glam::IVec3;
use rayon::prelude::*;
use rustc_hash::FxHashMap;
use std::collections::BTreeMap;

const FACES: [IVec3; 6] = [IVec3::X, IVec3::NEG_X, IVec3::Y, IVec3::NEG_Y, IVec3::Z, IVec3::NEG_Z];
const UP: [IVec3; 3] = [IVec3::X, IVec3::Y, IVec3::Z];
const NO_NODE: u32 = u32::MAX;
/// Of one block: a group number per cell ([`NO_NODE`] where not in one)
/// and each group's size and label.
type BlockGroups = (Vec<u32>, Vec<(u64, i32)>);
/// Layer of an outside node no inside node reaches.
const UNREACHED: u32 = u32::MAX;
/// Fine cells below which a group next to a repaired cell is an island.
const SMALL_ISLAND: u64 = 4096;

/// Joins islands and relabels clipped cells (see the module doc), up to
/// `passes` times: the repair after a pass can leave a few new islands.
/// Returns how many fine cells changed label, the repairs' included.
pub(crate) fn conform_to_surface(
    labels: &mut RefinedLabels,
    cells: &LabelledCells,
    element: &Mesh,
    frame: &GridFrame,
    passes: usize,
) -> Result<usize> {
    if labels.refine <= 1 || labels.block_count() == 0 {
        return Ok(0);
    }
    // Fine centres are classified by vertical lines in index space.
    let index_space = Mesh {
        positions: element.positions.iter().map(|&p| frame.to_index(p)).collect(),
        triangles: element.triangles.clone(),
        ..Default::default()
    };
    let bvh = TriangleBvh::new(&index_space);
    let mut graph = Graph::new(labels, cells, &bvh, None);
    // Nodes changed since the outside cells were last labelled; `None`: all.
    let mut dirty: Option<Vec<usize>> = None;
    let mut changed = 0;
    for pass in 0..passes {
        let before = graph.label.clone();
        let joined = match &dirty {
            None => graph.join_islands(),
            Some(d) => graph.join_islands_near(d),
        };
        match dirty {
            None => graph.label_outside(),
            Some(mut d) => {
                d.extend(joined);
                graph.relabel_outside(d);
            }
        }
        let repaired = write_changes(&graph, &before, labels)?;
        changed += repaired.0 + repaired.1;
        if repaired.1 == 0 || pass + 1 == passes {
            break;
        }
        // The repair refines a coarse cell only by adding a block at the end.
        if labels.block_count() == graph.blocks.len() {
            dirty = Some(graph.reread(labels));
        } else {
            let (next, changed) = graph.rebuilt(labels, cells, &bvh);
            graph = next;
            dirty = Some(changed);
        }
    }
    Ok(changed)
}

/// Writes the graph's labels that differ from `before` into `labels` and
/// repairs them; returns the cells written and the cells repaired.
fn write_changes(graph: &Graph, before: &[i32], labels: &mut RefinedLabels) -> Result<(usize, usize)> {
    let r = labels.refine;
    let fine = graph.inside.len();
    let changes: Vec<usize> =
        (0..graph.label.len()).into_par_iter().filter(|&id| graph.label[id] != before[id]).collect();
    let mut boxes: Vec<(IVec3, IVec3)> = Vec::with_capacity(changes.len());
    // Voxels first: the repair fixes blocks in the order of their boxes.
    let split = changes.partition_point(|&id| id < fine);
    for &id in &changes[split..] {
        let c = graph.voxels[id - fine];
        labels.set_coarse(c, graph.label[id]);
        boxes.push((c * r - IVec3::ONE, c * r + IVec3::splat(r)));
    }
    for &id in &changes[..split] {
        let f = graph.fine_cell(id);
        labels.set_label(f, graph.label[id])?;
        boxes.push((f - IVec3::ONE, f + IVec3::ONE));
    }
    if changes.is_empty() {
        return Ok((0, 0));
    }
    Ok((changes.len(), repair_manifold(labels, |_| boxes)?))
}

/// The cells of the element on the two-level lattice: every fine cell of a
/// refined coarse cell (inside the element or not, by its centre), then
/// every unrefined material voxel as one node, always inside.
#[derive(Clone)]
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
    /// Per local index and face, the local index of the neighbour in the
    /// next block (where `within` is 0).
    wrap: Vec<[u32; 6]>,
    /// Per block and face, the first node of the coarse cell across it.
    across: Vec<[u32; 6]>,
    /// Per node, its layer outward from the inside nodes (see
    /// [`Graph::label_outside`]).
    layer: Vec<u32>,
    /// Per cluster, the size of its largest group at the last whole
    /// search for islands.
    largest: BTreeMap<i32, u64>,
}

impl Graph {
    /// The graph of `labels`; the blocks `previous` had (the first ones,
    /// in the same order) keep their inside flags.
    fn new(labels: &RefinedLabels, cells: &LabelledCells, bvh: &TriangleBvh, previous: Option<&Graph>) -> Graph {
        let r = labels.refine;
        let r3 = (r * r * r) as usize;
        let blocks = labels.block_cells();
        let voxels: Vec<IVec3> = (0..cells.coords.len())
            .filter(|&i| cells.source[i] == i as u32)
            .map(|i| cells.coords[i])
            .filter(|&c| !labels.is_refined(c))
            .collect();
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
        let known = previous.map_or(0, |g| g.blocks.len());
        let mut order: Vec<usize> = (known..blocks.len()).collect();
        order.sort_unstable_by_key(|&b| blocks[b].to_array());
        let columns: Vec<&[usize]> =
            order.chunk_by(|&a, &b| blocks[a].x == blocks[b].x && blocks[a].y == blocks[b].y).collect();
        let centre = |f: i32| (f as f64 + 0.5) / r as f64 - 0.5;
        let blocks_ref = &blocks;
        let flags: Vec<(usize, Vec<bool>)> = columns
            .par_iter()
            .flat_map_iter(|column| {
                let c = blocks_ref[column[0]];
                let lines: Vec<Vec<f64>> = (0..r * r)
                    .map(|k| bvh.z_line_crossings(centre(c.x * r + k / r), centre(c.y * r + k % r)))
                    .collect();
                column.iter().map(move |&b| {
                    let z0 = blocks_ref[b].z * r;
                    let flags = (0..r3 as i32)
                        .map(|i| lines[(i / r) as usize].partition_point(|&h| h < centre(z0 + i % r)) % 2 == 1)
                        .collect();
                    (b, flags)
                })
            })
            .collect();
        let mut inside = vec![false; blocks.len() * r3];
        if let Some(g) = previous {
            inside[..g.inside.len()].copy_from_slice(&g.inside);
        }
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
        let wrap = local
            .iter()
            .map(|&l| std::array::from_fn(|k| fine_index((l + FACES[k]).rem_euclid(IVec3::splat(r)), r) as u32))
            .collect();
        let mut graph = Graph {
            r,
            blocks,
            inside,
            voxels,
            label,
            node_of,
            lo,
            dims,
            local,
            within,
            wrap,
            across: Vec::new(),
            layer: Vec::new(),
            largest: BTreeMap::new(),
        };
        graph.across = graph.blocks.iter().map(|&c| std::array::from_fn(|k| graph.first_node(c + FACES[k]))).collect();
        graph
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

    /// The node across face `k` (of [`FACES`]) of fine node `id`.
    fn step(&self, id: usize, k: usize) -> Option<usize> {
        let r3 = self.r3();
        let i = id % r3;
        match self.within[i][k] {
            0 => match self.across[id / r3][k] {
                NO_NODE => None,
                n if n as usize >= self.inside.len() => Some(n as usize),
                n => Some(n as usize + self.wrap[i][k] as usize),
            },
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
            let axis = if e.x != 0 {
                0
            } else if e.y != 0 {
                1
            } else {
                2
            };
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

    fn eligible(&self, id: usize) -> bool {
        self.is_inside(id) && self.label[id] != NONE
    }

    /// Per cluster, every face-connected group of its inside nodes but the
    /// largest goes to the cluster across most of its faces (ties: lower);
    /// returns the nodes relabelled. Groups are found within each block in
    /// parallel first, then joined across blocks.
    fn join_islands(&mut self) -> Vec<usize> {
        let r3 = self.r3();
        let fine = self.inside.len();
        let this = &*self;
        // Per block, a group number per eligible cell (in order of first
        // cell, so group order follows node order), each group's size and
        // label.
        let local: Vec<BlockGroups> = (0..this.blocks.len())
            .into_par_iter()
            .map(|b| {
                let base = b * r3;
                let first = this.label[base];
                if (base..base + r3).all(|id| this.eligible(id) && this.label[id] == first) {
                    return (vec![0; r3], vec![(r3 as u64, first)]);
                }
                let mut sets = UnionFind::new(r3);
                for i in (0..r3).filter(|&i| this.eligible(base + i)) {
                    for k in [0, 2, 4] {
                        let d = this.within[i][k];
                        let j = (i as isize + d) as usize;
                        if d != 0 && this.eligible(base + j) && this.label[base + j] == this.label[base + i] {
                            sets.union(i as u32, j as u32);
                        }
                    }
                }
                let mut group = vec![NO_NODE; r3];
                let mut sizes = Vec::new();
                for i in (0..r3).filter(|&i| this.eligible(base + i)) {
                    let a = sets.find(i as u32) as usize;
                    if a == i {
                        group[i] = sizes.len() as u32;
                        sizes.push((0, this.label[base + i]));
                    } else {
                        group[i] = group[a];
                    }
                    sizes[group[i] as usize].0 += 1;
                }
                (group, sizes)
            })
            .collect();
        let mut size: Vec<u64> = Vec::new();
        let mut group_label: Vec<i32> = Vec::new();
        let mut offsets = Vec::with_capacity(local.len());
        for (_, sizes) in &local {
            offsets.push(size.len() as u32);
            size.extend(sizes.iter().map(|s| s.0));
            group_label.extend(sizes.iter().map(|s| s.1));
        }
        let fine_groups = size.len() as u32;
        let mut voxel_group = vec![NO_NODE; this.label.len() - fine];
        let mut group_voxel = Vec::new();
        for id in (fine..this.label.len()).filter(|&id| this.eligible(id)) {
            voxel_group[id - fine] = size.len() as u32;
            group_voxel.push(id as u32);
            size.push(r3 as u64);
            group_label.push(this.label[id]);
        }
        let (local_ref, offsets_ref, voxel_ref) = (&local, &offsets, &voxel_group);
        let group_of = move |id: usize| -> u32 {
            if id >= fine {
                return voxel_ref[id - fine];
            }
            match local_ref[id / r3].0[id % r3] {
                NO_NODE => NO_NODE,
                g => offsets_ref[id / r3] + g,
            }
        };
        // Groups joined across block faces and through unrefined voxels;
        // cells along a face mostly repeat the pair before them.
        let link = move |a: usize, b: usize| {
            let (ga, gb) = (group_of(a), group_of(b));
            (gb != NO_NODE && ga != gb && this.label[a] == this.label[b]).then(|| (ga.min(gb), ga.max(gb)))
        };
        let push = |out: &mut Vec<(u32, u32)>, p: (u32, u32)| {
            if out.last() != Some(&p) {
                out.push(p);
            }
        };
        let face_cells: Vec<Vec<usize>> =
            [0, 2, 4].iter().map(|&k| (0..r3).filter(|&i| this.within[i][k] == 0).collect()).collect();
        let mut pairs: Vec<(u32, u32)> = (0..this.blocks.len())
            .into_par_iter()
            .flat_map_iter(|b| {
                let (base, own) = (b * r3, &local_ref[b].0);
                let mut out = Vec::new();
                for (f, k) in [0, 2, 4].into_iter().enumerate() {
                    let n = this.across[b][k];
                    if n == NO_NODE {
                        continue;
                    }
                    for &i in &face_cells[f] {
                        if own[i] == NO_NODE {
                            continue;
                        }
                        let j = if n as usize >= fine { n as usize } else { n as usize + this.wrap[i][k] as usize };
                        if let Some(p) = link(base + i, j) {
                            push(&mut out, p);
                        }
                    }
                }
                out.sort_unstable();
                out.dedup();
                out
            })
            .collect();
        pairs.par_extend(
            (fine..this.label.len()).into_par_iter().filter(|&id| voxel_ref[id - fine] != NO_NODE).flat_map_iter(
                |id| {
                    let mut near = Vec::new();
                    this.neighbours(id, true, &mut near);
                    let mut out = Vec::new();
                    near.into_iter().filter_map(|j| link(id, j)).for_each(|p| push(&mut out, p));
                    out
                },
            ),
        );
        let mut sets = UnionFind::new(size.len());
        for (a, b) in pairs {
            sets.union(a, b);
        }
        let roots: Vec<u32> = (0..size.len() as u32).map(|g| sets.find(g)).collect();
        let mut total = vec![0u64; size.len()];
        for (g, &a) in roots.iter().enumerate() {
            total[a as usize] += size[g];
        }
        let mut largest: BTreeMap<i32, (u64, u32)> = BTreeMap::new();
        for (a, &s) in total.iter().enumerate() {
            if s > 0 {
                let e = largest.entry(group_label[a]).or_insert((s, a as u32));
                if s > e.0 {
                    *e = (s, a as u32);
                }
            }
        }
        // The nodes of every group whose root is not its cluster's largest.
        let mut members: Vec<(u32, u32)> = Vec::new();
        for (g, &a) in roots.iter().enumerate() {
            if largest[&group_label[a as usize]].1 == a {
                continue;
            }
            let g = g as u32;
            if g >= fine_groups {
                members.push((a, group_voxel[(g - fine_groups) as usize]));
                continue;
            }
            let b = offsets.partition_point(|&o| o <= g) - 1;
            let own = g - offsets[b];
            members.extend((0..r3).filter(|&i| local[b].0[i] == own).map(|i| (a, (b * r3 + i) as u32)));
        }
        members.sort_unstable();
        self.largest = largest.into_iter().map(|(l, (s, _))| (l, s)).collect();
        self.join(&members)
    }

    /// Gives every island (runs of `(island, node)` with the same island)
    /// to the cluster across most of its faces (ties: the lower); returns
    /// the nodes relabelled.
    fn join(&mut self, members: &[(u32, u32)]) -> Vec<usize> {
        let mut joined = Vec::new();
        let mut near = Vec::new();
        for island in members.chunk_by(|a, b| a.0 == b.0) {
            let own = self.label[island[0].1 as usize];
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
            if let Some(to) = majority_label(votes) {
                island.iter().for_each(|&(_, id)| self.label[id as usize] = to);
                joined.extend(island.iter().map(|&(_, id)| id as usize));
            }
        }
        joined
    }

    /// [`Graph::join_islands`] after the nodes `dirty` changed: only groups
    /// next to them can be new islands, and a group of fewer than
    /// [`SMALL_ISLAND`] cells (unrefined voxels count `r³`) is one, since
    /// each cluster's largest group is far larger. Falls back to the whole
    /// search where a cluster is not.
    fn join_islands_near(&mut self, dirty: &[usize]) -> Vec<usize> {
        if self.largest.values().any(|&s| s < 2 * SMALL_ISLAND) {
            return self.join_islands();
        }
        let mut near = Vec::new();
        let mut seeds = Vec::new();
        for &id in dirty {
            self.neighbours(id, false, &mut near);
            seeds.push(id);
            seeds.extend_from_slice(&near);
        }
        seeds.sort_unstable();
        seeds.dedup();
        let weight = |id: usize| if id < self.inside.len() { 1u64 } else { self.r3() as u64 };
        // 0: not seen; 1: in a group too large to be an island; 2: in an island.
        let mut seen: FxHashMap<usize, u8> = FxHashMap::default();
        let mut members: Vec<(u32, u32)> = Vec::new();
        for &seed in &seeds {
            if !self.eligible(seed) || seen.contains_key(&seed) {
                continue;
            }
            let l = self.label[seed];
            let mut group = vec![seed];
            seen.insert(seed, 2);
            let (mut next, mut size, mut large) = (0, weight(seed), false);
            while next < group.len() {
                self.neighbours(group[next], false, &mut near);
                next += 1;
                for &j in &near {
                    if !self.eligible(j) || self.label[j] != l {
                        continue;
                    }
                    match seen.get(&j) {
                        Some(1) => large = true,
                        Some(_) => {}
                        None => {
                            seen.insert(j, 2);
                            group.push(j);
                            size += weight(j);
                        }
                    }
                }
                if large || size >= SMALL_ISLAND {
                    large = true;
                    break;
                }
            }
            if large {
                group.iter().for_each(|&id| {
                    seen.insert(id, 1);
                });
            } else {
                group.sort_unstable();
                members.extend(group.iter().map(|&id| (group[0] as u32, id as u32)));
            }
        }
        members.sort_unstable();
        self.join(&members)
    }

    /// The label most of the face neighbours of node `id` in lower layers
    /// have (ties: the lower), if any is labelled.
    fn vote(&self, id: usize, layer: &[u32]) -> Option<i32> {
        let mut votes = [(NONE, 0u32); 6];
        for j in (0..6).filter_map(|k| self.step(id, k)) {
            let l = self.label[j];
            if layer[j] >= layer[id] || l == NONE || l < 0 {
                continue;
            }
            if let Some(v) = votes.iter_mut().find(|v| v.0 == l || v.1 == 0) {
                *v = (l, v.1 + 1);
            }
        }
        majority_label(votes.into_iter().filter(|v| v.1 > 0))
    }

    /// Outside fine nodes, layer by layer from the inside ones: the label
    /// most of their labelled face neighbours in lower layers have. Records
    /// each node's layer (inside: 0; never reached: [`UNREACHED`]).
    fn label_outside(&mut self) {
        let fine = self.inside.len();
        let mut layer: Vec<u32> =
            (0..self.label.len()).map(|id| if self.is_inside(id) { 0 } else { UNREACHED }).collect();
        let this = &*self;
        let mut current: Vec<usize> = (0..fine)
            .into_par_iter()
            .filter(|&id| {
                !this.inside[id] && (0..6).filter_map(|k| this.step(id, k)).any(|j| j < fine && this.inside[j])
            })
            .collect();
        let mut depth = 1;
        while !current.is_empty() {
            current.iter().for_each(|&id| layer[id] = depth);
            let picks: Vec<Option<i32>> = current.par_iter().map(|&id| self.vote(id, &layer)).collect();
            for (&id, pick) in current.iter().zip(picks) {
                if let Some(l) = pick {
                    self.label[id] = l;
                }
            }
            let (this, layer_ref) = (&*self, &layer);
            let mut next: Vec<usize> = current
                .par_iter()
                .flat_map_iter(|&id| {
                    (0..6).filter_map(move |k| this.step(id, k)).filter(|&j| layer_ref[j] == UNREACHED)
                })
                .collect();
            next.par_sort_unstable();
            next.dedup();
            current = next;
            depth += 1;
        }
        self.layer = layer;
    }

    /// [`Graph::label_outside`] again after the nodes `dirty` changed: only
    /// the outside nodes those changes can reach, in the same layers.
    fn relabel_outside(&mut self, mut dirty: Vec<usize>) {
        dirty.sort_unstable();
        dirty.dedup();
        let layer = std::mem::take(&mut self.layer);
        let mut buckets: BTreeMap<u32, Vec<usize>> = BTreeMap::new();
        let mut near = Vec::new();
        let mut downstream = |g: &Graph, id: usize, buckets: &mut BTreeMap<u32, Vec<usize>>| {
            g.neighbours(id, false, &mut near);
            for &j in &near {
                if layer[j] > layer[id] && layer[j] != UNREACHED {
                    buckets.entry(layer[j]).or_default().push(j);
                }
            }
        };
        for &id in &dirty {
            if layer[id] != 0 && layer[id] != UNREACHED {
                buckets.entry(layer[id]).or_default().push(id);
            }
            downstream(self, id, &mut buckets);
        }
        while let Some((_, mut nodes)) = buckets.pop_first() {
            nodes.sort_unstable();
            nodes.dedup();
            for id in nodes {
                let pick = self.vote(id, &layer);
                let changed = pick.is_some_and(|l| l != self.label[id]);
                if let Some(l) = pick {
                    self.label[id] = l;
                }
                if changed || dirty.binary_search(&id).is_ok() {
                    downstream(self, id, &mut buckets);
                }
            }
        }
        self.layer = layer;
    }

    /// The graph of `labels` after the repair refined more coarse cells
    /// (their blocks come after this graph's), and the nodes whose label
    /// changed or that are new. Known nodes keep their layers; a new
    /// outside node lies one layer beyond its lowest neighbour.
    fn rebuilt(&self, labels: &RefinedLabels, cells: &LabelledCells, bvh: &TriangleBvh) -> (Graph, Vec<usize>) {
        let mut next = Graph::new(labels, cells, bvh, Some(self));
        next.largest = self.largest.clone();
        let known = self.inside.len();
        let fresh = known..next.inside.len();
        let mut changed: Vec<usize> =
            (0..known).into_par_iter().filter(|&id| next.label[id] != self.label[id]).collect();
        changed.extend(fresh.clone());
        let mut layer = vec![0; next.label.len()];
        layer[..known].copy_from_slice(&self.layer[..known]);
        let outside: Vec<usize> = fresh.filter(|&id| !next.inside[id]).collect();
        outside.iter().for_each(|&id| layer[id] = UNREACHED);
        loop {
            let mut settled = true;
            for &id in &outside {
                let low = (0..6).filter_map(|k| next.step(id, k)).map(|j| layer[j]).filter(|&l| l != UNREACHED).min();
                if let Some(l) = low.filter(|&l| l + 1 < layer[id]) {
                    layer[id] = l + 1;
                    settled = false;
                }
            }
            if settled {
                break;
            }
        }
        next.layer = layer;
        (next, changed)
    }

    /// Takes the fine labels of `labels` (same blocks, in the same order)
    /// and returns the fine nodes whose label differs.
    fn reread(&mut self, labels: &RefinedLabels) -> Vec<usize> {
        let r3 = self.r3();
        let blocks = &self.blocks;
        let changed: Vec<Vec<usize>> = self.label[..self.inside.len()]
            .par_chunks_mut(r3)
            .enumerate()
            .map(|(b, mine)| {
                let theirs = labels.fine_block(blocks[b]).expect("a block");
                let mut changed = Vec::new();
                for (i, (m, &t)) in mine.iter_mut().zip(theirs).enumerate() {
                    if *m != t {
                        *m = t;
                        changed.push(b * r3 + i);
                    }
                }
                changed
            })
            .collect();
        changed.concat()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::foundation::shapes::box_mesh;
    use crate::stages::cut::{extend_labels, repair_checkerboards};
    use crate::stages::voxel::{voxelize, VoxelParams};
    use glam::DVec3;

    /// A 1 m cube at 0.1 m voxels, split at x = 0.5 into clusters 0 and 1,
    /// refined 4 times next to the interface.
    fn split_cube() -> (Mesh, crate::stages::voxel::Voxelization, LabelledCells, RefinedLabels) {
        let element = box_mesh(DVec3::ZERO, DVec3::ONE);
        let voxels = voxelize(&element, None, &VoxelParams { voxel_size: 0.1, ..Default::default() }).unwrap();
        let labels: Vec<i32> = voxels.coords.iter().map(|c| i32::from(c.x >= 5)).collect();
        let distance: Vec<f32> =
            voxels.coords.iter().map(|c| (c.x - if c.x >= 5 { 7 } else { 2 }).abs() as f32).collect();
        let mut cells = extend_labels(&voxels, &labels, &distance, 2);
        repair_checkerboards(&mut cells).unwrap();
        let refined = RefinedLabels::refined(&cells, 4).unwrap();
        (element, voxels, cells, refined)
    }

    fn graph_of(
        element: &Mesh,
        voxels: &crate::stages::voxel::Voxelization,
        cells: &LabelledCells,
        refined: &RefinedLabels,
    ) -> Graph {
        let index_space = Mesh {
            positions: element.positions.iter().map(|&p| voxels.frame.to_index(p)).collect(),
            triangles: element.triangles.clone(),
            ..Default::default()
        };
        Graph::new(refined, cells, &TriangleBvh::new(&index_space), None)
    }

    #[test]
    fn relabelling_the_outside_cells_a_change_reaches_matches_relabelling_all() {
        let (element, voxels, cells, refined) = split_cube();
        let mut graph = graph_of(&element, &voxels, &cells, &refined);
        graph.label_outside();
        let before = graph.label.clone();
        // The bottom layer of inside fine cells of cluster 0 goes to 1.
        let dirty: Vec<usize> = (0..graph.inside.len())
            .filter(|&id| graph.inside[id] && graph.fine_cell(id).z == 0 && graph.label[id] == 0)
            .collect();
        assert!(!dirty.is_empty());
        dirty.iter().for_each(|&id| graph.label[id] = 1);
        let mut all = graph.clone();
        all.label_outside();
        graph.relabel_outside(dirty.clone());
        assert_eq!(graph.label, all.label);
        let moved = (0..graph.inside.len()).filter(|&id| !graph.inside[id] && graph.label[id] != before[id]).count();
        assert!(moved > 0, "outside cells below the change follow it");
    }

    #[test]
    fn a_repaired_cell_cut_off_from_its_cluster_is_joined_and_one_at_an_interface_is_not() {
        let (element, voxels, cells, refined) = split_cube();
        let mut graph = graph_of(&element, &voxels, &cells, &refined);
        assert!(graph.join_islands().is_empty());
        let inner = |g: &Graph, id: usize| {
            g.inside[id] && (0..6).all(|k| g.step(id, k).is_some_and(|j| g.is_inside(j) && g.label[j] == g.label[id]))
        };
        let deep = (0..graph.inside.len())
            .find(|&id| graph.label[id] == 0 && inner(&graph, id))
            .expect("a fine cell inside cluster 0");
        graph.label[deep] = 1;
        assert_eq!(graph.join_islands_near(&[deep]), vec![deep]);
        assert_eq!(graph.label[deep], 0);
        let edge = (0..graph.inside.len())
            .find(|&id| {
                graph.inside[id]
                    && graph.label[id] == 0
                    && (0..6).any(|k| graph.step(id, k).is_some_and(|j| graph.is_inside(j) && graph.label[j] == 1))
            })
            .expect("a fine cell of cluster 0 at the interface");
        graph.label[edge] = 1;
        assert!(graph.join_islands_near(&[edge]).is_empty());
        assert_eq!(graph.label[edge], 1);
    }

    #[test]
    fn labels_of_a_box_read_in_runs_match_cell_by_cell() {
        let (_, _, _, refined) = split_cube();
        // Across refined and whole cells, and beyond the labelled box.
        let (lo, hi) = (IVec3::new(13, -9, 18), IVec3::new(27, 6, 23));
        let mut one_by_one = Vec::new();
        for x in lo.x..=hi.x {
            for y in lo.y..=hi.y {
                one_by_one.extend((lo.z..=hi.z).map(|z| refined.fine_label(IVec3::new(x, y, z))));
            }
        }
        assert_eq!(refined.labels_in(lo, hi), one_by_one);
        assert!([0, 1, NONE].iter().all(|l| one_by_one.contains(l)));
    }

    #[test]
    fn an_island_inside_the_element_joins_the_cluster_around_it() {
        let (element, voxels, cells, mut refined) = split_cube();
        // A fine cell of cluster 1 in the middle of a refined voxel of
        // cluster 0's side, away from the interface: an island.
        let voxel = IVec3::new(4, 5, 5);
        assert!(refined.is_refined(voxel), "the voxel next to the interface is refined");
        let island = voxel * 4 + IVec3::new(0, 1, 1);
        assert_eq!(refined.fine_label(island), 0);
        refined.set_label(island, 1).unwrap();
        let changed = conform_to_surface(&mut refined, &cells, &element, &voxels.frame, 2).unwrap();
        assert!(changed >= 1);
        assert_eq!(refined.fine_label(island), 0, "the island went back to the cluster around it");
        // The interface itself stays: fine cells either side keep their cluster.
        assert_eq!(refined.fine_label(IVec3::new(5, 5, 5) * 4 + IVec3::new(1, 1, 1)), 1);
        assert_eq!(refined.fine_label(IVec3::new(4, 5, 5) * 4 + IVec3::new(2, 1, 1)), 0);
    }
}
