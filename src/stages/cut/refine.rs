//! High-resolution interfaces: labels re-derived at a finer voxel size only
//! in the cells next to an interface.
//!
//! **Input → output:** labelled coarse cells with their distances to the
//! sources → [`RefinedLabels`]: every coarse cell that has a 26-neighbour
//! of another cluster is split into `r³` fine cells, each labelled by the
//! cluster whose source is nearest: the coarse distance of a neighbouring
//! cell of that cluster plus the straight distance from that cell's centre
//! (one step of a fast-marching update); a band cell outside the material
//! instead continues the fine labels of the voxel its label came from.
//! Coarse cells away from interfaces stay whole, so memory grows with
//! interface area, not element volume. So do band cells with no material
//! voxel among their 26 neighbours: an element thicker than a voxel does
//! not reach them, so their labels only have to tile space (refining them
//! cost a sixth of all fine cells). Where a thinner feature does reach one,
//! the piece it cuts off is handed on like any other (see `fragments`).
//!
//! The fine labels are then repaired like the coarse ones, so every
//! cluster's boundary on the mixed lattice is a 2-manifold.

use super::labels::{repair_manifold, DenseLabels, LabelStore, LabelledCells, NONE, NO_SOURCE};
use super::lattice::{fine_index, COORD_BITS};
use crate::foundation::error::{Error, MemoryHint, Result};
use crate::foundation::memory;
use crate::stages::cluster::majority_label;
use glam::IVec3;
use rayon::prelude::*;

const NO_BLOCK: u32 = u32::MAX;

/// Labels on a two-level lattice: coarse cells, some split into `r³` fine
/// cells. Fine cell `f` lies in coarse cell `f.div_euclid(r)`.
pub struct RefinedLabels {
    /// Fine cells per coarse cell edge (1: nothing refined).
    pub refine: i32,
    coarse: DenseLabels,
    block_of: Vec<u32>,
    blocks: Vec<(IVec3, Vec<i32>)>,
}

impl RefinedLabels {
    /// The coarse labels alone.
    pub fn uniform(cells: &LabelledCells) -> Self {
        let coarse = DenseLabels::new(cells, super::labels::GROWTH + 1);
        let block_of = vec![NO_BLOCK; coarse.label.len()];
        RefinedLabels { refine: 1, coarse, block_of, blocks: Vec::new() }
    }

    /// Peak bytes of refining `split` of `dense` coarse cells `refine`
    /// times: the dense box's labels, slots and distances (about 25 B a
    /// cell), and per split cell its fine labels, the surface graph's
    /// per-cell arrays and its cutter faces.
    pub fn memory_estimate(dense: usize, split: usize, refine: u32) -> f64 {
        let r = refine as f64;
        25.0 * dense as f64 + (18.0 * r.powi(3) + 32.0 * r * r + 150.0) * split as f64
    }

    /// Coarse labels with the cells next to interfaces refined `refine`
    /// times and relabelled by distance, then repaired.
    pub fn refined(cells: &LabelledCells, refine: u32) -> Result<Self> {
        let mut out = Self::uniform(cells);
        // Cutters pack lattice coordinates into fixed-width fields.
        let extent =
            (out.coarse.lo.abs().max(out.coarse.lo + out.coarse.dims).max_element() as i64 + 1) * refine.max(1) as i64;
        if extent >= 1 << (COORD_BITS - 1) {
            return Err(Error::LatticeTooLarge { cells: extent, refine, limit: (1 << (COORD_BITS - 1)) - 1 });
        }
        if refine <= 1 {
            return Ok(out);
        }
        let r = refine as i32;
        out.refine = r;
        let coarse = &out.coarse;
        let mut distance = vec![f32::INFINITY; coarse.label.len()];
        for (c, &d) in cells.coords.iter().zip(&cells.distance) {
            distance[coarse.at(*c).expect("cell inside its box")] = d;
        }
        let label = |c: IVec3| coarse.at(c).map_or(NONE, |i| coarse.label[i]);
        let neighbourhood = |c: IVec3| {
            (-1..=1).flat_map(move |dx| (-1..=1).flat_map(move |dy| (-1..=1).map(move |dz| c + IVec3::new(dx, dy, dz))))
        };
        // A band cell with no material voxel among its 26 neighbours stays
        // whole (see the module doc).
        let is_voxel = |q: IVec3| coarse.slot(q).is_some_and(|i| cells.source[i] == i as u32);
        let added = |q: IVec3| coarse.slot(q).is_some_and(|i| cells.source[i] == NO_SOURCE);
        let near_material = |c: IVec3| added(c) || neighbourhood(c).any(is_voxel);
        let mut candidates: Vec<IVec3> =
            cells.coords.iter().copied().filter(|&c| label(c) != NONE && near_material(c)).collect();
        candidates.sort_unstable_by_key(|c| c.to_array());
        let mut split: Vec<IVec3> = candidates
            .into_par_iter()
            .filter(|&c| neighbourhood(c).any(|q| label(q) != NONE && label(q) != label(c)))
            .collect();
        // A band cell continues the fine labels of the voxel its label came
        // from (see below), so it is split whenever that voxel is.
        let source_of = |c: IVec3| -> Option<IVec3> {
            let i = coarse.slot(c)?;
            let s = cells.source[i];
            (s != NO_SOURCE && s as usize != i).then(|| cells.coords[s as usize])
        };
        let mut is_split = vec![false; coarse.label.len()];
        split.iter().for_each(|&c| is_split[coarse.at(c).expect("cell inside its box")] = true);
        let split_source =
            |c: IVec3| source_of(c).is_some_and(|s| is_split[coarse.at(s).expect("cell inside its box")]);
        let extra: Vec<IVec3> = cells
            .coords
            .iter()
            .copied()
            .filter(|&c| {
                label(c) != NONE
                    && !is_split[coarse.at(c).expect("cell inside its box")]
                    && split_source(c)
                    && near_material(c)
            })
            .collect();
        split.extend(extra);
        split.sort_unstable_by_key(|c| c.to_array());
        let estimate = Self::memory_estimate(coarse.label.len(), split.len(), refine);
        memory::check("the fine interface labels", estimate, 0.0, MemoryHint::CoarserRefine)?;
        // Per neighbour offset (of `neighbourhood`) and fine cell, the
        // distance from the fine cell's centre to the neighbour's.
        let r3 = (r * r * r) as usize;
        let local = |i: usize| IVec3::new(i as i32 / (r * r), i as i32 / r % r, i as i32 % r);
        let centre_distance: Vec<f32> = neighbourhood(IVec3::ZERO)
            .flat_map(|o| (0..r3).map(move |i| ((local(i).as_vec3() + 0.5) / r as f32 - 0.5).distance(o.as_vec3())))
            .collect();
        let by_distance = |c: IVec3| -> Vec<i32> {
            let mut near: Vec<(i32, usize, f32)> = neighbourhood(c)
                .enumerate()
                .filter_map(|(o, q)| {
                    let l = label(q);
                    let d = distance[coarse.at(q)?];
                    (l != NONE && d.is_finite()).then_some((l, o * r3, d))
                })
                .collect();
            // Nearest sources first: a cell whose own distance exceeds the
            // best sum so far cannot win or tie.
            near.sort_unstable_by(|a, b| a.2.total_cmp(&b.2));
            let mut fine = Vec::with_capacity(r3);
            for i in 0..r3 {
                let mut best: Option<(f32, i32)> = None;
                for &(l, o, d) in &near {
                    if best.is_some_and(|b| d > b.0) {
                        break;
                    }
                    let sum = (d + centre_distance[o + i], l);
                    if best.is_none_or(|b| sum.0.total_cmp(&b.0).then(sum.1.cmp(&b.1)).is_lt()) {
                        best = Some(sum);
                    }
                }
                fine.push(best.map_or(label(c), |(_, l)| l));
            }
            fine
        };
        // Material cells (and cells the coarse repair added) by distance; band
        // cells copy the nearest fine cell of their source voxel: outside the
        // material, interfaces run straight out from the voxels, as the
        // coarse band labels do. (Labelled by distance there too, interfaces
        // bend across the sliver of element between the voxels and its
        // surface and cut sub-millimetre pieces off their modules.)
        let (band, own): (Vec<IVec3>, Vec<IVec3>) = split.iter().partition(|&&c| source_of(c).is_some());
        let mut blocks: Vec<(IVec3, Vec<i32>)> = own.par_iter().map(|&c| (c, by_distance(c))).collect();
        if !band.is_empty() {
            // `own` is sorted, so are its blocks.
            let block_at = |s: IVec3| blocks.binary_search_by_key(&s.to_array(), |(c, _)| c.to_array()).ok();
            let copied: Vec<(IVec3, Vec<i32>)> = band
                .par_iter()
                .map(|&c| {
                    let s = source_of(c).expect("a band cell");
                    let Some(b) = block_at(s) else { return (c, vec![label(c); (r * r * r) as usize]) };
                    let from = &blocks[b].1;
                    let mut fine = Vec::with_capacity((r * r * r) as usize);
                    for i in 0..r {
                        for j in 0..r {
                            for k in 0..r {
                                // The fine cell of the source nearest to this one.
                                let f = (c * r + IVec3::new(i, j, k)).clamp(s * r, s * r + (r - 1)) - s * r;
                                fine.push(from[fine_index(f, r)]);
                            }
                        }
                    }
                    (c, fine)
                })
                .collect();
            blocks.extend(copied);
            blocks.sort_unstable_by_key(|(c, _)| c.to_array());
        }
        for (c, fine) in blocks {
            let at = out.coarse.at(c).expect("cell inside its box");
            out.block_of[at] = out.blocks.len() as u32;
            out.blocks.push((c, fine));
        }
        // One box per run of blocks along z (they are sorted).
        repair_manifold(&mut out, |s: &RefinedLabels| {
            let runs = s.blocks.chunk_by(|(a, _), (b, _)| a.x == b.x && a.y == b.y && a.z + 1 == b.z);
            runs.map(|run| (run[0].0 * r - IVec3::ONE, run[run.len() - 1].0 * r + IVec3::splat(r))).collect()
        })?;
        Ok(out)
    }

    /// Label of a coarse cell as a whole ([`NONE`] outside every cluster);
    /// meaningless for refined cells, whose fine cells carry the labels.
    pub fn coarse_label(&self, c: IVec3) -> i32 {
        self.coarse.at(c).map_or(NONE, |i| self.coarse.label[i])
    }

    /// Whether coarse cell `c` is split into fine cells.
    pub fn is_refined(&self, c: IVec3) -> bool {
        self.coarse.at(c).is_some_and(|i| self.block_of[i] != NO_BLOCK)
    }

    /// The `r³` fine labels of coarse cell `c` (x-major, then y, then z)
    /// if it is refined.
    pub(crate) fn fine_block(&self, c: IVec3) -> Option<&[i32]> {
        let at = self.coarse.at(c)?;
        (self.block_of[at] != NO_BLOCK).then(|| self.blocks[self.block_of[at] as usize].1.as_slice())
    }

    /// Number of refined coarse cells (blocks).
    pub(crate) fn block_count(&self) -> usize {
        self.blocks.len()
    }

    /// The coarse cell of every block, in block order.
    pub(crate) fn block_cells(&self) -> Vec<IVec3> {
        self.blocks.iter().map(|(c, _)| *c).collect()
    }

    /// Min corner and size of the dense box of coarse cells.
    pub(crate) fn dense_box(&self) -> (IVec3, IVec3) {
        (self.coarse.lo, self.coarse.dims)
    }

    /// Gives unrefined coarse cell `c` a label.
    pub(crate) fn set_coarse(&mut self, c: IVec3, l: i32) {
        let at = self.coarse.at(c).expect("a labelled cell");
        debug_assert_eq!(self.block_of[at], NO_BLOCK);
        self.coarse.label[at] = l;
    }

    /// Label of fine cell `f`.
    pub fn fine_label(&self, f: IVec3) -> i32 {
        let r = self.refine;
        let c = f.div_euclid(IVec3::splat(r));
        let Some(at) = self.coarse.at(c) else { return NONE };
        match self.block_of[at] {
            NO_BLOCK => self.coarse.label[at],
            b => {
                let l = f - c * r;
                self.blocks[b as usize].1[fine_index(l, r)]
            }
        }
    }

    /// Every coarse cell that is labelled or refined, sorted.
    pub fn cells(&self) -> Vec<IVec3> {
        let mut out = Vec::new();
        let (lo, d) = (self.coarse.lo, self.coarse.dims);
        for x in 0..d.x {
            for y in 0..d.y {
                for z in 0..d.z {
                    let i = ((x * d.y + y) * d.z + z) as usize;
                    if self.coarse.label[i] != NONE || self.block_of[i] != NO_BLOCK {
                        out.push(lo + IVec3::new(x, y, z));
                    }
                }
            }
        }
        out
    }

    /// Number of refined coarse cells.
    pub fn refined_cells(&self) -> usize {
        self.blocks.len()
    }

    /// The label a coarse cell carries as a whole: its own, or for a
    /// refined cell the one most of its fine cells have (ties: the lower).
    pub fn cell_label(&self, c: IVec3) -> i32 {
        let Some(at) = self.coarse.at(c) else { return NONE };
        match self.block_of[at] {
            NO_BLOCK => self.coarse.label[at],
            b => {
                let mut fine = self.blocks[b as usize].1.clone();
                fine.sort_unstable();
                let runs = fine.chunk_by(|a, b| a == b);
                majority_label(runs.map(|run| (run[0], run.len()))).unwrap_or(NONE)
            }
        }
    }

    /// Volume of cluster `l` in coarse cells (fine cells count `1/r³`).
    pub fn cluster_volume(&self, l: i32) -> f64 {
        let r3 = (self.refine as f64).powi(3);
        let mut v = 0.0;
        for (i, &label) in self.coarse.label.iter().enumerate() {
            match self.block_of[i] {
                NO_BLOCK => v += f64::from(label == l),
                b => v += self.blocks[b as usize].1.iter().filter(|&&x| x == l).count() as f64 / r3,
            }
        }
        v
    }
}

impl LabelStore for RefinedLabels {
    fn label(&self, f: IVec3) -> i32 {
        self.fine_label(f)
    }
    fn labels_in(&self, lo: IVec3, hi: IVec3) -> Vec<i32> {
        // Along z, one lookup per coarse cell rather than per fine cell.
        let r = self.refine;
        let mut out = Vec::with_capacity(((hi - lo + 1).element_product()) as usize);
        for x in lo.x..=hi.x {
            for y in lo.y..=hi.y {
                let mut z = lo.z;
                while z <= hi.z {
                    let f = IVec3::new(x, y, z);
                    let c = f.div_euclid(IVec3::splat(r));
                    let end = (c.z * r + r - 1).min(hi.z);
                    match self.coarse.at(c) {
                        None => out.extend(std::iter::repeat_n(NONE, (end - z + 1) as usize)),
                        Some(at) => match self.block_of[at] {
                            NO_BLOCK => out.extend(std::iter::repeat_n(self.coarse.label[at], (end - z + 1) as usize)),
                            b => {
                                let start = fine_index(f - c * r, r);
                                out.extend_from_slice(&self.blocks[b as usize].1[start..=start + (end - z) as usize]);
                            }
                        },
                    }
                    z = end + 1;
                }
            }
        }
        out
    }
    fn set_label(&mut self, f: IVec3, l: i32) -> Result<()> {
        let r = self.refine;
        let c = f.div_euclid(IVec3::splat(r));
        let at = self
            .coarse
            .at(c)
            .ok_or_else(|| Error::RepairOutsideBox { context: "fine label repair".into(), cell: c })?;
        if r == 1 {
            self.coarse.label[at] = l;
            return Ok(());
        }
        if self.block_of[at] == NO_BLOCK {
            self.block_of[at] = self.blocks.len() as u32;
            self.blocks.push((c, vec![self.coarse.label[at]; (r * r * r) as usize]));
        }
        let q = f - c * r;
        self.blocks[self.block_of[at] as usize].1[fine_index(q, r)] = l;
        Ok(())
    }
}
