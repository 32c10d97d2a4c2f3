//! Cluster labels on the cells of a padded voxel box: extension outward
//! through a band of empty cells, and the repair of configurations whose
//! boundary would not be a 2-manifold.

use crate::error::{Error, Result};
use crate::voxel::Voxelization;
use glam::IVec3;

/// Label of a cell that belongs to no cluster.
pub const NONE: i32 = i32::MAX;
/// How many cells beyond the band the manifold repair may add to a cluster
/// (it gives empty cells to clusters, and that can cascade a little).
pub(crate) const GROWTH: i32 = 4;

/// Labelled cells of a padded index box: the material's voxels plus a band
/// of empty cells, each with a cluster id and its distance to the cluster's
/// source.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelledCells {
    /// Cell coordinates (may be negative: the band reaches outside the
    /// voxelization's index box). The material's voxels come first, in
    /// voxel order.
    pub coords: Vec<IVec3>,
    /// Cluster id per cell.
    pub labels: Vec<i32>,
    /// Distance to the cluster's source through the material, in voxels
    /// (band cells: continued outward in straight steps).
    pub distance: Vec<f32>,
    /// Per cell, the material voxel (an index into the first cells) its
    /// label came from: itself for a voxel; [`NO_SOURCE`] for a cell the
    /// label repair added.
    pub source: Vec<u32>,
}

/// The source of a cell that has none ([`LabelledCells::source`]).
pub const NO_SOURCE: u32 = u32::MAX;

/// Extends cluster labels from the material's voxels to every empty cell
/// within `band` steps (26-neighbour) of the material. Layer by layer, each
/// new cell takes the label of the material voxel nearest to it among those
/// its already labelled neighbours came from (ties: lower label, then lower
/// voxel), so the sliver of element between the voxels and the true surface
/// goes with the voxels it adjoins. `distance` is per voxel, in voxels.
pub fn extend_labels(voxels: &Voxelization, labels: &[i32], distance: &[f32], band: u32) -> LabelledCells {
    let pad = band as i32 + 1;
    let dims = voxels.dims.as_ivec3() + IVec3::splat(2 * pad);
    let cell = |c: IVec3| {
        let q = c + IVec3::splat(pad);
        (q.x as usize * dims.y as usize + q.y as usize) * dims.z as usize + q.z as usize
    };
    let inside = |q: IVec3| !(q.cmplt(IVec3::splat(-pad + 1)).any() || q.cmpge(voxels.dims.as_ivec3() + IVec3::splat(pad - 1)).any());
    // Slot in `out` of each labelled cell.
    let mut slot = vec![u32::MAX; (dims.x * dims.y * dims.z) as usize];
    let mut out = LabelledCells { coords: voxels.coords.clone(), labels: labels.to_vec(), distance: distance.to_vec(), source: (0..voxels.coords.len() as u32).collect() };
    for (i, c) in voxels.coords.iter().enumerate() {
        slot[cell(*c)] = i as u32;
    }
    let mut layer: Vec<usize> = (0..voxels.coords.len()).collect();
    for _ in 0..band {
        let mut fresh: Vec<IVec3> = Vec::new();
        for &i in &layer {
            let c = out.coords[i];
            for dz in -1..=1 {
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        let q = c + IVec3::new(dx, dy, dz);
                        if inside(q) && slot[cell(q)] == u32::MAX {
                            slot[cell(q)] = u32::MAX - 1;
                            fresh.push(q);
                        }
                    }
                }
            }
        }
        let start = out.coords.len();
        let mut picks = Vec::with_capacity(fresh.len());
        for &q in &fresh {
            let mut best: Option<(i32, i32, u32, usize)> = None;
            for dz in -1..=1 {
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        let n = q + IVec3::new(dx, dy, dz);
                        if !inside(n) {
                            continue;
                        }
                        let s = slot[cell(n)];
                        if s >= u32::MAX - 1 {
                            continue;
                        }
                        let src = out.source[s as usize];
                        let d2 = (q - voxels.coords[src as usize]).length_squared();
                        let key = (d2, out.labels[s as usize], src, s as usize);
                        if best.is_none_or(|b| (key.0, key.1, key.2) < (b.0, b.1, b.2)) {
                            best = Some(key);
                        }
                    }
                }
            }
            picks.push(best.expect("a fresh cell has a labelled neighbour"));
        }
        for (&q, (d2, l, src, _)) in fresh.iter().zip(picks) {
            slot[cell(q)] = out.coords.len() as u32;
            out.coords.push(q);
            out.labels.push(l);
            out.distance.push(out.distance[src as usize] + (d2 as f32).sqrt());
            out.source.push(src);
        }
        layer = (start..out.coords.len()).collect();
    }
    out
}

/// Read and write access to labels by cell, for [`repair_manifold`].
pub(crate) trait LabelStore {
    /// Label of a cell; [`NONE`] where no cluster.
    fn label(&self, c: IVec3) -> i32;
    /// Gives a cell a label.
    fn set_label(&mut self, c: IVec3, l: i32) -> Result<()>;
}

/// Dense labels over the bounding box of some cells (plus a margin), with
/// the slot of every cell in the [`LabelledCells`] it mirrors.
pub(crate) struct DenseLabels {
    pub lo: IVec3,
    pub dims: IVec3,
    pub label: Vec<i32>,
    slot: Vec<u32>,
}

impl DenseLabels {
    pub fn new(cells: &LabelledCells, margin: i32) -> Self {
        let lo = cells.coords.iter().fold(IVec3::splat(i32::MAX), |a, c| a.min(*c)) - IVec3::splat(margin);
        let hi = cells.coords.iter().fold(IVec3::splat(i32::MIN), |a, c| a.max(*c)) + IVec3::splat(margin + 1);
        let dims = hi - lo;
        let mut dense = DenseLabels { lo, dims, label: vec![NONE; (dims.x * dims.y * dims.z) as usize], slot: vec![u32::MAX; (dims.x * dims.y * dims.z) as usize] };
        for (i, (c, &l)) in cells.coords.iter().zip(&cells.labels).enumerate() {
            let at = dense.at(*c).expect("inside its own box");
            // Cells of no cluster (negative labels) count as empty.
            dense.label[at] = if l < 0 { NONE } else { l };
            dense.slot[at] = i as u32;
        }
        dense
    }
    pub fn at(&self, c: IVec3) -> Option<usize> {
        let q = c - self.lo;
        if q.cmplt(IVec3::ZERO).any() || q.cmpge(self.dims).any() {
            return None;
        }
        Some((q.x as usize * self.dims.y as usize + q.y as usize) * self.dims.z as usize + q.z as usize)
    }
    pub fn slot(&self, c: IVec3) -> Option<usize> {
        self.at(c).map(|i| self.slot[i]).filter(|&s| s != u32::MAX).map(|s| s as usize)
    }
}

/// [`DenseLabels`] that writes every change through to its cells.
struct CoarseStore<'a> {
    dense: DenseLabels,
    cells: &'a mut LabelledCells,
}

impl LabelStore for CoarseStore<'_> {
    fn label(&self, c: IVec3) -> i32 {
        self.dense.at(c).map_or(NONE, |i| self.dense.label[i])
    }
    fn set_label(&mut self, c: IVec3, l: i32) -> Result<()> {
        let at = self.dense.at(c).ok_or_else(|| Error::Clustering { element: "label repair".into(), reason: format!("a repair reached cell {c}, outside the labelled box") })?;
        self.dense.label[at] = l;
        match self.dense.slot(c) {
            Some(s) => self.cells.labels[s] = l,
            None => {
                self.dense.slot[at] = self.cells.coords.len() as u32;
                self.cells.coords.push(c);
                self.cells.labels.push(l);
                // A cell that gets a label from the repair is one step from
                // a cell of that label; its distance follows in `settle`.
                self.cells.distance.push(f32::INFINITY);
                self.cells.source.push(NO_SOURCE);
            }
        }
        Ok(())
    }
}

/// Makes every cluster's boundary a 2-manifold ([`repair_manifold`]) on
/// labelled cells, then gives each changed cell a distance consistent with
/// its new label. Returns how many cells changed.
pub fn repair_checkerboards(cells: &mut LabelledCells) -> Result<usize> {
    let before = cells.labels.clone();
    let dense = DenseLabels::new(cells, GROWTH);
    let (lo, hi) = (dense.lo, dense.lo + dense.dims);
    let mut store = CoarseStore { dense, cells };
    let changed = repair_manifold(&mut store, |_| vec![(lo, hi - IVec3::ONE)])?;
    let CoarseStore { dense, cells } = store;
    let moved: Vec<usize> = (0..cells.labels.len()).filter(|&i| before.get(i) != Some(&cells.labels[i])).collect();
    for i in moved {
        let c = cells.coords[i];
        let mut best = f32::INFINITY;
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let step = IVec3::new(dx, dy, dz);
                    if let Some(s) = dense.slot(c + step) {
                        if step != IVec3::ZERO && cells.labels[s] == cells.labels[i] && before.get(s) == Some(&cells.labels[s]) {
                            best = best.min(cells.distance[s] + (step.length_squared() as f32).sqrt());
                        }
                    }
                }
            }
        }
        if best.is_finite() {
            cells.distance[i] = best;
        } else if !cells.distance[i].is_finite() {
            cells.distance[i] = 0.0;
        }
    }
    Ok(changed)
}

/// Removes every configuration at which a cluster's boundary is not a
/// 2-manifold, on the 2×2 squares and 2×2×2 blocks anchored (min corner) at
/// the cells of the boxes `[lo, hi)` that `anchors` returns, then again
/// around every cell a fix changed until no fix is needed:
/// - "checkerboard" edges — two cells of cluster X diagonal across an edge,
///   the two other cells not in X;
/// - pinched corners — within a 2×2×2 block, X's cells (or the others) in
///   more than one face-connected group.
///
/// Each fix lowers one cell's label: a cell with a higher label (or none)
/// joins X; otherwise one of X's cells joins the lowest other label. Labels
/// only ever decrease, so the repair ends; cells are scanned in a fixed
/// order, so it is deterministic. Returns how many cells changed.
///
/// The repair moves single cells between neighbouring clusters, so a
/// cluster can lose its connectivity where it touched itself only across
/// such an edge; extraction reassigns the fragments that follow.
pub(crate) fn repair_manifold<S: LabelStore>(store: &mut S, anchors: impl FnOnce(&S) -> Vec<(IVec3, IVec3)>) -> Result<usize> {
    // Block cells are indexed by bits x, y, z; the three squares anchored at
    // the block's corner, as block indices in cyclic order.
    const SQUARES: [[usize; 4]; 3] = [[0, 2, 6, 4], [0, 4, 5, 1], [0, 1, 3, 2]];
    let offset = |i: usize| IVec3::new((i & 1) as i32, ((i >> 1) & 1) as i32, ((i >> 2) & 1) as i32);
    let mut changed = 0;
    let mut boxes = anchors(store);
    loop {
        let mut fixes = 0;
        // After the first pass only blocks holding a changed cell can have
        // become bad.
        let mut touched = Vec::new();
        let mut set = |store: &mut S, c: IVec3, l: i32| {
            touched.push((c - IVec3::ONE, c + IVec3::ONE));
            store.set_label(c, l)
        };
        for &(lo, hi) in &boxes {
            for x in lo.x..hi.x {
                for y in lo.y..hi.y {
                    for z in lo.z..hi.z {
                        let base = IVec3::new(x, y, z);
                        let mut l: [i32; 8] = std::array::from_fn(|i| store.label(base + offset(i)));
                        if l.iter().all(|&v| v == l[0]) {
                            continue;
                        }
                        for square in SQUARES {
                            for (p, r) in [(0usize, 1usize), (1, 0)] {
                                let q = square.map(|i| l[i]);
                                let x_label = q[p];
                                if x_label == NONE || q[p + 2] != x_label || q[r] == x_label || q[r + 2] == x_label {
                                    continue;
                                }
                                let (cell, to) = if q[r] > x_label {
                                    (square[r], x_label)
                                } else if q[r + 2] > x_label {
                                    (square[r + 2], x_label)
                                } else {
                                    (square[p], q[r].min(q[r + 2]))
                                };
                                set(store, base + offset(cell), to)?;
                                l[cell] = to;
                                fixes += 1;
                            }
                        }
                        if let Some((cell, to)) = pinch_fix(&l) {
                            set(store, base + offset(cell), to)?;
                            fixes += 1;
                        }
                    }
                }
            }
        }
        changed += fixes;
        if fixes == 0 {
            return Ok(changed);
        }
        boxes = touched;
    }
}

/// Face-connected groups of the block cells (bit i = cell i, cells indexed
/// by bits x, y, z) selected by `mask`.
fn block_components(mask: u8) -> u32 {
    let mut seen = 0u8;
    let mut count = 0;
    for start in 0..8 {
        if mask & (1 << start) == 0 || seen & (1 << start) != 0 {
            continue;
        }
        count += 1;
        let mut stack = vec![start];
        seen |= 1 << start;
        while let Some(c) = stack.pop() {
            for bit in [1, 2, 4] {
                let n = c ^ bit;
                if mask & (1 << n) != 0 && seen & (1 << n) == 0 {
                    seen |= 1 << n;
                    stack.push(n);
                }
            }
        }
    }
    count
}

/// For a 2×2×2 block of labels, a relabelling that removes a pinch of some
/// cluster (its cells, or the cells around it, in more than one
/// face-connected group), lowering one label: a cell with a higher label
/// joins the cluster, else one of the cluster's cells takes the lowest
/// other label in the block.
fn pinch_fix(l: &[i32; 8]) -> Option<(usize, i32)> {
    if l.iter().all(|&x| x == l[0]) {
        return None;
    }
    let mut clusters: Vec<i32> = l.iter().copied().filter(|&x| x != NONE).collect();
    clusters.sort_unstable();
    clusters.dedup();
    for x in clusters {
        let mask = (0..8).filter(|&i| l[i] == x).fold(0u8, |m, i| m | (1 << i));
        if block_components(mask) <= 1 && block_components(!mask) <= 1 {
            continue;
        }
        if let Some(i) = (0..8).find(|&i| l[i] > x) {
            return Some((i, x));
        }
        let lowest = l.iter().copied().filter(|&y| y != x).min()?;
        let i = (0..8).find(|&i| l[i] == x)?;
        return Some((i, lowest));
    }
    None
}
