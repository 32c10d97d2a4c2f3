//! Smooth interfaces: per cluster a level set around its cells, smoothed by
//! OpenVDB; the interfaces are where two clusters' smoothed distances are
//! equal, meshed at a finer voxel.
//!
//! Cutter i is the region where cluster i is nearer (by smoothed signed
//! distance) than every later cluster: ψᵢ = dᵢ − min_{j>i} dⱼ ≤ 0. Cut one
//! after another ([`extract_modules_sequentially`](super::extract::extract_modules_sequentially)),
//! module i is where cluster i is the nearest of all, so the modules are the
//! smoothed clusters' Voronoi regions: no gaps (every point has a nearest
//! cluster), no overlaps (each point goes to the first), and the interface
//! between two modules is one surface, meshed once.

use super::labels::LabelledCells;
use crate::error::Result;
use crate::grid::{FieldGrid, GridFrame, MaskGrid, TopologyLevelSet};
use crate::mesh::Mesh;
use glam::{DVec3, IVec3};
use rayon::prelude::*;

/// `volumeToMesh` adaptivity: flat stretches get fewer, larger triangles.
const ADAPTIVITY: f64 = 0.2;

/// One smoothed cutter mesh per cluster `0..clusters - 1` (the last module
/// is what is left): the zero set of ψᵢ, with the clusters' level sets
/// smoothed by `smoothing_steps` of mean-curvature flow and resampled
/// `refine` times finer before meshing.
pub fn smooth_cutters(cells: &LabelledCells, clusters: usize, frame: &GridFrame, refine: u32, smoothing_steps: u32) -> Result<Vec<Mesh>> {
    let mut members: Vec<Vec<IVec3>> = vec![Vec::new(); clusters];
    for (c, &l) in cells.coords.iter().zip(&cells.labels) {
        if l >= 0 && (l as usize) < clusters {
            members[l as usize].push(*c);
        }
    }
    let params = TopologyLevelSet { half_width: 3, closing_steps: 1, dilation: 0, smoothing_steps: smoothing_steps as i32 };
    let level_sets: Vec<FieldGrid> = members
        .par_iter()
        .map(|cells| {
            let mut mask = MaskGrid::new_mask(frame)?;
            mask.activate(cells)?;
            mask.to_level_set(&params)
        })
        .collect::<Result<_>>()?;
    // Every voxel in some cluster's narrow band, and each distance there.
    let mut domain: Vec<IVec3> = Vec::new();
    for ls in &level_sets {
        domain.extend(ls.active_voxels()?.coords);
    }
    domain.sort_unstable_by_key(|c| c.to_array());
    domain.dedup();
    let values: Vec<Vec<f32>> = level_sets.iter().map(|ls| Ok(ls.get(&domain)?.0)).collect::<Result<_>>()?;
    let r = refine.max(1) as f64;
    let fine = GridFrame { voxel_size: frame.voxel_size / r, origin: frame.to_world(DVec3::splat(-0.5 + 0.5 / r)), rotation: frame.rotation };
    // ψᵢ over the domain; elsewhere cluster i's own distance (deep inside
    // it no other cluster competes, far outside it no cutter reaches).
    let mut later = vec![f32::INFINITY; domain.len()];
    let mut psi: Vec<Vec<f32>> = vec![Vec::new(); clusters];
    for i in (0..clusters.saturating_sub(1)).rev() {
        for (m, v) in later.iter_mut().zip(&values[i + 1]) {
            *m = m.min(*v);
        }
        psi[i] = values[i].iter().zip(&later).map(|(d, m)| d - m).collect();
    }
    let mut level_sets = level_sets;
    level_sets.truncate(clusters.saturating_sub(1));
    level_sets
        .into_par_iter()
        .zip(psi)
        .map(|(mut grid, psi)| {
            grid.set(&domain, &psi)?;
            let grid = if refine > 1 { grid.resampled(&fine, 3.0)? } else { grid };
            grid.to_mesh(0.0, ADAPTIVITY)
        })
        .collect()
}
