//! Smooth interfaces: per cluster, a level set around its cells smoothed by
//! OpenVDB, resampled to a finer voxel and meshed. Smoothed cutters overlap
//! and leave gaps, so modules are then cut one after another
//! ([`extract_modules_sequentially`](super::extract::extract_modules_sequentially)).

use super::labels::LabelledCells;
use crate::error::Result;
use crate::grid::{GridFrame, MaskGrid, TopologyLevelSet};
use crate::mesh::Mesh;
use glam::{DVec3, IVec3};
use rayon::prelude::*;

/// Offset of the meshed iso-surface, in coarse voxels.
const OVERLAP: f64 = 0.15;
/// `volumeToMesh` adaptivity: flat stretches get fewer, larger triangles.
const ADAPTIVITY: f64 = 0.2;

/// One smoothed cutter mesh per cluster `0..clusters`: the level set of its
/// cells (`smoothing_steps` of mean-curvature flow) meshed at a voxel
/// `refine` times finer.
pub fn smooth_cutters(cells: &LabelledCells, clusters: usize, frame: &GridFrame, refine: u32, smoothing_steps: u32) -> Result<Vec<Mesh>> {
    let mut members: Vec<Vec<IVec3>> = vec![Vec::new(); clusters];
    for (c, &l) in cells.coords.iter().zip(&cells.labels) {
        if l >= 0 && (l as usize) < clusters {
            members[l as usize].push(*c);
        }
    }
    let r = refine.max(1) as f64;
    let fine = GridFrame {
        voxel_size: frame.voxel_size / r,
        origin: frame.to_world(DVec3::splat(-0.5 + 0.5 / r)),
        rotation: frame.rotation,
    };
    let params = TopologyLevelSet { half_width: 3, closing_steps: 1, dilation: 0, smoothing_steps: smoothing_steps as i32 };
    members
        .par_iter()
        .map(|cells| {
            let mut mask = MaskGrid::new_mask(frame)?;
            mask.activate(cells)?;
            let level_set = mask.to_level_set(&params)?;
            let level_set = if refine > 1 { level_set.resampled(&fine, 3.0)? } else { level_set };
            // A little outward, so neighbouring cutters overlap instead of
            // leaving slivers where smoothing rounded a junction off; the
            // sequential cut gives every overlap to one module.
            level_set.to_mesh(OVERLAP * frame.voxel_size, ADAPTIVITY)
        })
        .collect()
}
