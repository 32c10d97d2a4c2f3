//! The deflection field per voxel, as the grids and the agents take it.

use super::{hex8, Material, Problem, Solution};
use crate::foundation::grid::{FieldGrid, GridFrame};
use crate::foundation::mesh::Mesh;
use crate::stages::voxel::Voxelization;
use glam::{DVec3, IVec3};
use std::collections::HashMap;

/// Per voxel (in the voxelization's order) values of a structural result.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct VoxelField {
    /// Displacement magnitude at the voxel centre, metres.
    pub deflection: Vec<f32>,
    /// `deflection` mapped linearly to −1 (least) … 1 (largest).
    pub mapped: Vec<f32>,
    /// Von Mises stress at the voxel centre, Pa (empty for imported results).
    pub von_mises: Vec<f32>,
}

/// −1 … 1 over the range of `values` (all 0 when they are all equal).
pub fn mapped(values: &[f32]) -> Vec<f32> {
    let (lo, hi) = values.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
        return vec![0.0; values.len()];
    }
    values.iter().map(|&v| 2.0 * (v - lo) / (hi - lo) - 1.0).collect()
}

/// The field of a solved problem.
pub fn voxel_field(voxels: &Voxelization, problem: &Problem, solution: &Solution, material: &Material) -> VoxelField {
    let h = voxels.frame.voxel_size;
    let rt = voxels.frame.rotation.transpose();
    let (deflection, von_mises): (Vec<f32>, Vec<f32>) = problem
        .elements
        .iter()
        .map(|c| {
            let u: Vec<DVec3> = c.iter().map(|&n| solution.displacement[n as usize]).collect();
            let centre = u.iter().sum::<DVec3>() / 8.0;
            // Stress from displacements in the voxel's own axes.
            let local: [f64; 24] = std::array::from_fn(|d| (rt * u[d / 3])[d % 3]);
            (centre.length() as f32, hex8::von_mises(material, h, &local) as f32)
        })
        .unzip();
    VoxelField { mapped: mapped(&deflection), deflection, von_mises }
}

impl VoxelField {
    /// `values` (one per voxel) as an OpenVDB float grid.
    pub fn grid(voxels: &Voxelization, values: &[f32]) -> crate::Result<FieldGrid> {
        let mut g = FieldGrid::new(0.0, &voxels.frame)?;
        g.set(&voxels.coords, values)?;
        Ok(g)
    }
}

/// Per vertex of `surface`, the value of the nearest voxel (searched in the
/// 5³ voxels around it).
pub fn at_surface(voxels: &Voxelization, values: &[f32], surface: &Mesh) -> Vec<f32> {
    let index: HashMap<IVec3, usize> = voxels.coords.iter().enumerate().map(|(i, &c)| (c, i)).collect();
    let frame: &GridFrame = &voxels.frame;
    surface
        .positions
        .iter()
        .map(|&p| {
            let x = frame.to_index(p);
            let base = x.round().as_ivec3();
            let mut best = (f64::INFINITY, 0.0);
            for dx in -2..=2 {
                for dy in -2..=2 {
                    for dz in -2..=2 {
                        let c = base + IVec3::new(dx, dy, dz);
                        if let Some(&i) = index.get(&c) {
                            let d = c.as_dvec3().distance_squared(x);
                            if d < best.0 {
                                best = (d, values[i]);
                            }
                        }
                    }
                }
            }
            best.1
        })
        .collect()
}

/// A blue (−1) – white – red (1) ramp.
pub fn colour(mapped: f32) -> [u8; 3] {
    let t = mapped.clamp(-1.0, 1.0);
    let (r, g, b) = if t < 0.0 { (1.0 + t, 1.0 + t, 1.0) } else { (1.0, 1.0 - t, 1.0 - t) };
    [r, g, b].map(|c| (40.0 + 215.0 * c) as u8)
}

/// Per cluster `0..clusters`: the mean of `values` over its voxels, and over
/// those of its voxels with a face neighbour in another cluster (None
/// where there are none).
pub fn cluster_means(
    voxels: &Voxelization,
    labels: &[i32],
    values: &[f32],
    clusters: usize,
) -> Vec<(Option<f64>, Option<f64>)> {
    let index: HashMap<IVec3, usize> = voxels.coords.iter().enumerate().map(|(i, &c)| (c, i)).collect();
    let mut sums = vec![[0.0f64; 4]; clusters];
    for (i, &c) in voxels.coords.iter().enumerate() {
        let Ok(l) = usize::try_from(labels[i]) else { continue };
        if l >= clusters {
            continue;
        }
        let v = values[i] as f64;
        sums[l][0] += v;
        sums[l][1] += 1.0;
        let on_interface = [IVec3::X, IVec3::NEG_X, IVec3::Y, IVec3::NEG_Y, IVec3::Z, IVec3::NEG_Z]
            .iter()
            .any(|&d| index.get(&(c + d)).is_some_and(|&j| labels[j] != labels[i] && labels[j] >= 0));
        if on_interface {
            sums[l][2] += v;
            sums[l][3] += 1.0;
        }
    }
    sums.iter().map(|s| ((s[1] > 0.0).then(|| s[0] / s[1]), (s[3] > 0.0).then(|| s[2] / s[3]))).collect()
}
