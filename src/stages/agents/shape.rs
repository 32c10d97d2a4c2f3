//! Module shapes a precast plant dislikes, measured on the voxels: thin
//! parts (slivers and tails a joint leaves) and modules that fill little of
//! their box (long L- or U-shapes).
//!
//! Thickness is measured by cubes of voxels: a voxel's *local thickness* in
//! a set is the side k (capped) of the largest k × k × k block of the set's
//! voxels that contains it. A k-block is the union of the eight
//! (k − 1)-blocks at offsets {0, 1}³ from its corner, so each level costs
//! eight look-ups per voxel to find the blocks (an erosion) and eight per
//! level to spread them over their voxels (a dilation). A module voxel is
//! *thin by the cut* when the element's own voxels there make a 2-block
//! but the module's do not: the joint, not the element, made it thin.

use crate::stages::cluster::VoxelGraph;
use glam::IVec3;
use rayon::prelude::*;

/// The largest local thickness measured, voxels: beyond it a module is
/// thick enough for the report's purpose (spotting slivers).
pub const THICKNESS_CAP: u8 = 4;

/// Per voxel of `graph`, its local thickness (1 … `cap`) in the set of
/// voxels that share its label (`labels`), or in the whole element
/// (`None`).
pub fn local_thickness(graph: &VoxelGraph, labels: Option<&[i32]>, cap: u8) -> Vec<u8> {
    let n = graph.len();
    let same = |v: u32, u: u32| labels.is_none_or(|l| l[v as usize] == l[u as usize]);
    // The other seven voxels of the 2-block at `v` (sign 1: `v` its lowest
    // corner; −1: its highest).
    let corner =
        |v: u32, sign: i32| (1..8).map(move |k| graph.step_from(v, IVec3::new(k & 1, (k >> 1) & 1, k >> 2) * sign));
    let mut thickness = vec![1u8; n];
    // Blocks of side k with their corner (lowest coordinates) at each voxel.
    let mut block = vec![true; n];
    for k in 2..=cap {
        block = (0..n as u32)
            .into_par_iter()
            .map(|v| block[v as usize] && corner(v, 1).all(|u| u.is_some_and(|u| same(v, u) && block[u as usize])))
            .collect();
        // Spread each block over its voxels: k − 1 dilations by a 2-block.
        let mut covered = block.clone();
        for _ in 1..k {
            covered = (0..n as u32)
                .into_par_iter()
                .map(|v| {
                    covered[v as usize] || corner(v, -1).any(|u| u.is_some_and(|u| same(v, u) && covered[u as usize]))
                })
                .collect();
        }
        if !covered.iter().any(|&c| c) {
            break;
        }
        thickness.iter_mut().zip(&covered).filter(|(_, &c)| c).for_each(|(t, _)| *t = k);
    }
    thickness
}

/// Per voxel whether it is thin by the cut: in a 2-block of the element
/// (`element_thickness` ≥ 2) but in none of its own module.
pub fn thin_by_cut(graph: &VoxelGraph, labels: &[i32], element_thickness: &[u8]) -> Vec<bool> {
    let module = local_thickness(graph, Some(labels), 2);
    element_thickness.iter().zip(&module).map(|(&e, &m)| e >= 2 && m < 2).collect()
}

/// The element's 2-blocks, kept for a test per step of which voxels a
/// clustering leaves thin ([`ThinTest::thin`], the same as [`thin_by_cut`]
/// at a fraction of its look-ups: each voxel's block neighbours are found
/// once).
pub struct ThinTest {
    /// Per voxel, the other seven voxels of the element's 2-block whose
    /// lowest corner it is, if the block is whole.
    up: Vec<Option<[u32; 7]>>,
    /// Per voxel, the voxels whose block (as its lowest corner) holds it
    /// (`u32::MAX` where there is no such voxel).
    down: Vec<[u32; 7]>,
    /// Per voxel, whether it is in a 2-block of the element.
    thick: Vec<bool>,
}

impl ThinTest {
    /// The test for the element of `graph`.
    pub fn new(graph: &VoxelGraph) -> ThinTest {
        let offset = |k: i32| IVec3::new(k & 1, (k >> 1) & 1, k >> 2);
        let up: Vec<Option<[u32; 7]>> = (0..graph.len() as u32)
            .into_par_iter()
            .map(|v| {
                let mut block = [0u32; 7];
                for k in 1..8 {
                    block[k as usize - 1] = graph.step_from(v, offset(k))?;
                }
                Some(block)
            })
            .collect();
        let down: Vec<[u32; 7]> = (0..graph.len() as u32)
            .into_par_iter()
            .map(|v| std::array::from_fn(|k| graph.step_from(v, -offset(k as i32 + 1)).unwrap_or(u32::MAX)))
            .collect();
        let thick = (0..graph.len())
            .map(|v| up[v].is_some() || down[v].iter().any(|&u| u != u32::MAX && up[u as usize].is_some()))
            .collect();
        ThinTest { up, down, thick }
    }

    /// Per voxel whether it is thin by the cut under `labels`.
    pub fn thin(&self, labels: &[i32]) -> Vec<bool> {
        self.thin_in(labels, None)
    }

    /// [`ThinTest::thin`] for the voxels of the modules `which` marks
    /// (all with `None`); false elsewhere. A voxel's answer depends on its
    /// own module's voxels alone.
    pub fn thin_in(&self, labels: &[i32], which: Option<&[bool]>) -> Vec<bool> {
        let wanted = |v: usize| which.is_none_or(|w| usize::try_from(labels[v]).is_ok_and(|l| w[l]));
        let pure: Vec<bool> = self
            .up
            .par_iter()
            .enumerate()
            .map(|(v, b)| wanted(v) && b.is_some_and(|b| b.iter().all(|&u| labels[u as usize] == labels[v])))
            .collect();
        (0..labels.len())
            .into_par_iter()
            .map(|v| {
                if !wanted(v) {
                    return false;
                }
                let covered = pure[v]
                    || self.down[v]
                        .iter()
                        .any(|&u| u != u32::MAX && pure[u as usize] && labels[u as usize] == labels[v]);
                self.thick[v] && !covered
            })
            .collect()
    }
}

/// Gives each voxel that is thin by the cut a block: of the element's
/// 2-blocks that contain it, the one whose voxels agree most on a module
/// goes whole to that module (ties to its own, then the lower label), a few
/// rounds, until none is left or none changes; a voxel a block took stays.
/// Returns how many voxels changed module.
/// (Moving the voxel alone may leave it thin in its new module too, where
/// every block of the element around it straddles the joint.) Clusters may
/// fall apart at an edge by it: the caller makes them face-connected.
pub fn absorb_thin(graph: &VoxelGraph, labels: &mut [i32], thin_test: &ThinTest) -> usize {
    let mut moved = 0;
    // A voxel a block took is not moved again: two blocks pulling one
    // voxel each way would never end.
    let mut locked = vec![false; graph.len()];
    for _ in 0..16 {
        let thin = thin_test.thin(labels);
        let mut changed = 0;
        for v in (0..graph.len()).filter(|&v| thin[v]) {
            let c = graph.coord(v as u32);
            let blocks: Vec<[u32; 8]> = (0..8)
                .filter_map(|corner| {
                    let lo = c - IVec3::new(corner & 1, (corner >> 1) & 1, corner >> 2);
                    let mut block = [0u32; 8];
                    let whole = (0..8).all(|k| {
                        let id = graph.id(lo + IVec3::new(k & 1, (k >> 1) & 1, k >> 2));
                        id.inspect(|&id| block[k as usize] = id).is_some()
                    });
                    whole.then_some(block)
                })
                .collect();
            // An earlier move this round may have given it a block already.
            if blocks.iter().any(|b| b.iter().all(|&u| labels[u as usize] == labels[v])) {
                continue;
            }
            let mut best: Option<(usize, i32, [u32; 8])> = None;
            for block in blocks {
                let takes_locked =
                    |label: i32| block.iter().any(|&u| locked[u as usize] && labels[u as usize] != label);
                let mut votes: Vec<(i32, usize)> = Vec::new();
                for &u in &block {
                    let l = labels[u as usize];
                    match votes.iter_mut().find(|(m, _)| *m == l) {
                        Some(vote) => vote.1 += 1,
                        None => votes.push((l, 1)),
                    }
                }
                let Some(label) = crate::stages::cluster::majority_label(votes.iter().copied()) else { continue };
                if takes_locked(label) {
                    continue;
                }
                let agree = votes.iter().find(|(l, _)| *l == label).map_or(0, |v| v.1);
                // Ties go to the voxel's own module (a block pulled to it
                // stays; pulling it away and back would not end), then to
                // the lower label.
                let own = labels[v];
                let rank = (agree, label == own, std::cmp::Reverse(label));
                if best.is_none_or(|(a, l, _)| rank > (a, l == own, std::cmp::Reverse(l))) {
                    best = Some((agree, label, block));
                }
            }
            if let Some((_, label, block)) = best {
                for u in block {
                    locked[u as usize] = true;
                    if labels[u as usize] != label {
                        labels[u as usize] = label;
                        changed += 1;
                    }
                }
            }
        }
        moved += changed;
        if changed == 0 {
            break;
        }
    }
    moved
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn local_thickness_finds_a_one_voxel_tail_on_a_thick_block() {
        // A 6 × 6 × 6 block with a 1 × 1 × 4 tail on top.
        let mut coords: Vec<IVec3> =
            (0..6).flat_map(|x| (0..6).flat_map(move |y| (0..6).map(move |z| IVec3::new(x, y, z)))).collect();
        coords.extend((6..10).map(|z| IVec3::new(2, 2, z)));
        let graph = VoxelGraph::new(&coords, glam::UVec3::new(6, 6, 10));
        let t = local_thickness(&graph, None, THICKNESS_CAP);
        for (c, &t) in coords.iter().zip(&t) {
            assert_eq!(t, if c.z >= 6 { 1 } else { THICKNESS_CAP }, "at {c}");
        }
        // Two modules: the block's top layer cut off as its own module is a
        // one-voxel sliver where the element is thick.
        let labels: Vec<i32> = coords.iter().map(|c| i32::from(c.z == 5)).collect();
        let thin = thin_by_cut(&graph, &labels, &t);
        assert_eq!(ThinTest::new(&graph).thin(&labels), thin);
        let slivers = coords.iter().zip(&thin).filter(|(_, &t)| t).count();
        assert_eq!(slivers, 36, "the top layer's voxels are thin by the cut");
        // The per-step test agrees with the direct one on ragged labels.
        let ragged: Vec<i32> = coords.iter().map(|c| (c.x * 7 + c.y * 3 + c.z * 5) / 9 % 3).collect();
        assert_eq!(ThinTest::new(&graph).thin(&ragged), thin_by_cut(&graph, &ragged, &t));
        let mut labels = labels;
        assert!(absorb_thin(&graph, &mut labels, &ThinTest::new(&graph)) >= 36);
        assert!(thin_by_cut(&graph, &labels, &t).iter().all(|&t| !t));
    }
}
