//! Cluster labels on the cells of a padded voxel box: extension outward
//! through a band of empty cells, and the repair of configurations whose
//! boundary would not be a 2-manifold.

use crate::foundation::error::{Error, Result};
use crate::stages::voxel::Voxelization;
use glam::IVec3;
use rayon::prelude::*;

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
    let inside = |q: IVec3| {
        !(q.cmplt(IVec3::splat(-pad + 1)).any() || q.cmpge(voxels.dims.as_ivec3() + IVec3::splat(pad - 1)).any())
    };
    // Slot in `out` of each labelled cell.
    let mut slot = vec![u32::MAX; (dims.x * dims.y * dims.z) as usize];
    let mut out = LabelledCells {
        coords: voxels.coords.clone(),
        labels: labels.to_vec(),
        distance: distance.to_vec(),
        source: (0..voxels.coords.len() as u32).collect(),
    };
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
        let picks: Vec<(i32, i32, u32, usize)> = fresh
            .par_iter()
            .map(|&q| {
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
                best.expect("a fresh cell has a labelled neighbour")
            })
            .collect();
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
    /// Labels of the cells `lo..=hi`, x-major, then y, then z.
    fn labels_in(&self, lo: IVec3, hi: IVec3) -> Vec<i32> {
        let mut out = Vec::with_capacity(((hi - lo + 1).element_product()) as usize);
        for x in lo.x..=hi.x {
            for y in lo.y..=hi.y {
                out.extend((lo.z..=hi.z).map(|z| self.label(IVec3::new(x, y, z))));
            }
        }
        out
    }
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
        let mut dense = DenseLabels {
            lo,
            dims,
            label: vec![NONE; (dims.x * dims.y * dims.z) as usize],
            slot: vec![u32::MAX; (dims.x * dims.y * dims.z) as usize],
        };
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
        let at = self.dense.at(c).ok_or_else(|| Error::RepairOutsideBox { context: "label repair".into(), cell: c })?;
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
                        if step != IVec3::ZERO
                            && cells.labels[s] == cells.labels[i]
                            && before.get(s) == Some(&cells.labels[s])
                        {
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
/// only ever decrease, so the repair ends. Each pass finds the bad blocks
/// in parallel and fixes them in scan order, so it is deterministic.
/// Returns how many cells changed.
///
/// The repair moves single cells between neighbouring clusters, so a
/// cluster can lose its connectivity where it touched itself only across
/// such an edge; extraction reassigns the fragments that follow.
pub(crate) fn repair_manifold<S: LabelStore + Sync>(
    store: &mut S,
    anchors: impl FnOnce(&S) -> Vec<(IVec3, IVec3)>,
) -> Result<usize> {
    let mut changed = 0;
    let mut boxes = anchors(store);
    loop {
        // Bad blocks are found in parallel (reading only) and fixed one
        // after another in scan order. A fix can only spoil the blocks
        // around the cell it changed: they are checked in the next pass.
        let slabs: Vec<(IVec3, IVec3)> = boxes.iter().flat_map(|&(lo, hi)| slabs(lo, hi)).collect();
        let bad: Vec<IVec3> = {
            let store = &*store;
            slabs.par_iter().flat_map_iter(|&(lo, hi)| bad_blocks(store, lo, hi)).collect()
        };
        let mut fixes = 0;
        let mut touched = Vec::new();
        for base in bad {
            fixes += fix_block(store, base, &mut touched)?;
        }
        changed += fixes;
        if fixes == 0 {
            return Ok(changed);
        }
        boxes = touched;
    }
}

/// Block cells are indexed by bits x, y, z.
fn block_offset(i: usize) -> IVec3 {
    IVec3::new((i & 1) as i32, ((i >> 1) & 1) as i32, ((i >> 2) & 1) as i32)
}

/// The three squares anchored at a block's corner, as block indices in
/// cyclic order.
const SQUARES: [[usize; 4]; 3] = [[0, 2, 6, 4], [0, 4, 5, 1], [0, 1, 3, 2]];

/// Anchors per slab along x, so one large box is checked in parallel too.
const SLAB: i32 = 8;

fn slabs(lo: IVec3, hi: IVec3) -> impl Iterator<Item = (IVec3, IVec3)> {
    (lo.x..hi.x)
        .step_by(SLAB as usize)
        .map(move |x| (IVec3::new(x, lo.y, lo.z), IVec3::new((x + SLAB).min(hi.x), hi.y, hi.z)))
}

/// Whether a square of a block's labels is a checkerboard with cluster X
/// on its diagonal `p` (the other diagonal `r` holds no X).
fn checkerboard(l: &[i32; 8], square: [usize; 4], p: usize, r: usize) -> bool {
    let q = square.map(|i| l[i]);
    q[p] != NONE && q[p + 2] == q[p] && q[r] != q[p] && q[r + 2] != q[p]
}

/// Anchors in `[lo, hi)` whose 2×2×2 block needs a fix, in scan order; the
/// labels of the box's cells are read once.
fn bad_blocks<S: LabelStore>(store: &S, lo: IVec3, hi: IVec3) -> Vec<IVec3> {
    let d = hi - lo + 1;
    let at = |q: IVec3| ((q.x * d.y + q.y) * d.z + q.z) as usize;
    let labels = store.labels_in(lo, hi);
    let mut bad = Vec::new();
    for x in 0..d.x - 1 {
        for y in 0..d.y - 1 {
            for z in 0..d.z - 1 {
                let q = IVec3::new(x, y, z);
                let l: [i32; 8] = std::array::from_fn(|i| labels[at(q + block_offset(i))]);
                if l.iter().all(|&v| v == l[0]) {
                    continue;
                }
                let squares =
                    SQUARES.iter().any(|&square| checkerboard(&l, square, 0, 1) || checkerboard(&l, square, 1, 0));
                if squares || pinch_fix(&l).is_some() {
                    bad.push(lo + q);
                }
            }
        }
    }
    bad
}

/// Fixes the block anchored at `base` on the current labels; returns how
/// many cells changed, each recorded with the box of blocks around it.
fn fix_block<S: LabelStore>(store: &mut S, base: IVec3, touched: &mut Vec<(IVec3, IVec3)>) -> Result<usize> {
    let mut l: [i32; 8] = std::array::from_fn(|i| store.label(base + block_offset(i)));
    let mut fixes = 0;
    let mut set = |store: &mut S, cell: usize, to: i32| {
        let c = base + block_offset(cell);
        touched.push((c - IVec3::ONE, c + IVec3::ONE));
        fixes += 1;
        store.set_label(c, to)
    };
    for square in SQUARES {
        for (p, r) in [(0usize, 1usize), (1, 0)] {
            if !checkerboard(&l, square, p, r) {
                continue;
            }
            let q = square.map(|i| l[i]);
            let x_label = q[p];
            let (cell, to) = if q[r] > x_label {
                (square[r], x_label)
            } else if q[r + 2] > x_label {
                (square[r + 2], x_label)
            } else {
                (square[p], q[r].min(q[r + 2]))
            };
            set(store, cell, to)?;
            l[cell] = to;
        }
    }
    if let Some((cell, to)) = pinch_fix(&l) {
        set(store, cell, to)?;
    }
    Ok(fixes)
}

/// Face-connected groups of the block cells (bit i = cell i, cells indexed
/// by bits x, y, z) selected by `mask`.
fn block_components(mask: u8) -> u32 {
    BLOCK_COMPONENTS[mask as usize] as u32
}

/// [`block_components`] of every mask, by flood fill over the three face
/// neighbours of a cell (its index with one bit flipped).
const BLOCK_COMPONENTS: [u8; 256] = {
    let mut table = [0u8; 256];
    let mut mask = 0;
    while mask < 256 {
        let (mut seen, mut count, mut start) = (0u32, 0u8, 0);
        while start < 8 {
            if mask & (1 << start) != 0 && seen & (1 << start) == 0 {
                count += 1;
                seen |= 1 << start;
                let mut grew = true;
                while grew {
                    grew = false;
                    let mut c = 0;
                    while c < 8 {
                        let mut bit = 1;
                        while seen & (1 << c) != 0 && bit < 8 {
                            let n = c ^ bit;
                            if mask & (1 << n) != 0 && seen & (1 << n) == 0 {
                                seen |= 1 << n;
                                grew = true;
                            }
                            bit <<= 1;
                        }
                        c += 1;
                    }
                }
            }
            start += 1;
        }
        table[mask] = count;
        mask += 1;
    }
    table
};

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_components_counts_face_connected_groups() {
        assert_eq!(block_components(0), 0);
        assert_eq!(block_components(0xff), 1);
        // Opposite corners, and the two cells of a face diagonal, touch at
        // a point or an edge only.
        assert_eq!(block_components(0b1000_0001), 2);
        assert_eq!(block_components(0b0000_0110), 2);
        // An L of three cells, and everything but two opposite corners.
        assert_eq!(block_components(0b0000_1011), 1);
        assert_eq!(block_components(0b0111_1110), 1);
        // The four cells of a tetrahedral checkerboard.
        assert_eq!(block_components(0b1001_0110), 4);
    }
}
