//! The action-selection layer: what every agent pair sees of its module at
//! each step, from the voxels alone.
//!
//! Mass = voxels × voxel volume × density. Dimension = the longest side of
//! the least-area box around the voxel centres among the principal-axes
//! box turned about its shortest axis, plus one voxel (a fast stand-in for the
//! minimum bounding box of the cut module). Deflection:
//! the mean mapped deflection (−1 … 1) of the module's voxels and of those
//! on an interface (a face neighbour in another module). Print path: the
//! print model's fast voxel estimate ([`fast_estimate`]).

use super::Limits;
use crate::classify::principal_axes_box;
use crate::cluster::VoxelGraph;
use crate::grid::GridFrame;
use crate::print::{fast_estimate, PrinterParams};
use glam::{DVec3, IVec3};
use rayon::prelude::*;
use serde::Serialize;

/// One module as its agents see it.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct ModuleState {
    /// Material voxels.
    pub voxels: usize,
    /// Mass, kg.
    pub mass_kg: f64,
    /// Longest side of its box, m.
    pub dimension_m: f64,
    /// Mean mapped deflection of its voxels (None without a field).
    pub deflection_mean: Option<f64>,
    /// Mean mapped deflection of its interface voxels.
    pub interface_deflection_mean: Option<f64>,
    /// Fast estimate of its formwork's print path, m.
    pub print_path_m: f64,
    /// Mean of its voxels (voxel index coordinates).
    #[serde(skip)]
    pub centroid: DVec3,
}

impl ModuleState {
    /// How far the module is over its size limits (0 when within): the
    /// larger relative excess of mass and dimension.
    pub fn oversize(&self, limits: &Limits) -> f64 {
        (self.mass_kg / limits.max_mass_kg - 1.0).max(self.dimension_m / limits.max_dimension_m - 1.0).max(0.0)
    }
    /// How far it is under its minimum mass, relative (0 when above).
    pub fn undersize(&self, limits: &Limits) -> f64 {
        if limits.min_mass_kg > 0.0 {
            (1.0 - self.mass_kg / limits.min_mass_kg).max(0.0)
        } else {
            0.0
        }
    }
    /// Whether every constraint holds.
    pub fn within(&self, limits: &Limits) -> bool {
        self.voxels > 0 && self.oversize(limits) == 0.0 && self.undersize(limits) == 0.0
    }
}

/// The longest side of the least-area box around `points` among the
/// principal-axes box turned about its shortest axis in 5° steps (the
/// principal axes alone are arbitrary for a squarish module, whose box may
/// then lie along its diagonal).
fn longest_side(points: &[DVec3]) -> f64 {
    let Ok(b) = principal_axes_box(points) else { return 0.0 };
    let (u, v) = (b.axes.x_axis, b.axes.y_axis);
    let extent = |axis: DVec3| {
        let (lo, hi) = points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.dot(axis)), hi.max(p.dot(axis))));
        hi - lo
    };
    let (_, sides) = (0..18)
        .map(|k| {
            let (sin, cos) = (k as f64 * 5f64.to_radians()).sin_cos();
            let (a, c) = (extent(u * cos + v * sin), extent(v * cos - u * sin));
            (a * c, a.max(c))
        })
        .fold((f64::INFINITY, 0.0), |best, x| if x.0 < best.0 { x } else { best });
    sides.max(b.extents.z)
}

/// The states of `clusters` modules of `labels` (one per voxel of `graph`).
pub fn evaluate(graph: &VoxelGraph, frame: &GridFrame, labels: &[i32], clusters: usize, field: Option<&[f32]>, density: f64, printer: &PrinterParams) -> Vec<ModuleState> {
    let mut members: Vec<Vec<IVec3>> = vec![Vec::new(); clusters];
    let mut sums = vec![[0.0f64; 4]; clusters];
    for (v, &l) in labels.iter().enumerate() {
        let Ok(l) = usize::try_from(l) else { continue };
        members[l].push(graph.coord(v as u32));
        if let Some(f) = field {
            let value = f[v] as f64;
            sums[l][0] += value;
            sums[l][1] += 1.0;
            if graph.neighbours(v as u32).any(|(u, w)| w == 10 && labels[u as usize] != labels[v]) {
                sums[l][2] += value;
                sums[l][3] += 1.0;
            }
        }
    }
    let h = frame.voxel_size;
    members
        .par_iter()
        .zip(&sums)
        .map(|(voxels, s)| {
            if voxels.is_empty() {
                return ModuleState::default();
            }
            let points: Vec<DVec3> = voxels.iter().map(|c| c.as_dvec3() * h).collect();
            let dimension = longest_side(&points) + h;
            let mean = |sum: f64, n: f64| (n > 0.0).then(|| sum / n);
            ModuleState {
                voxels: voxels.len(),
                mass_kg: voxels.len() as f64 * h * h * h * density,
                dimension_m: dimension,
                deflection_mean: field.and_then(|_| mean(s[0], s[1])),
                interface_deflection_mean: field.and_then(|_| mean(s[2], s[3])),
                print_path_m: fast_estimate(voxels, frame, printer).map_or(0.0, |f| f.print_path_m),
                centroid: voxels.iter().map(|c| c.as_dvec3()).sum::<DVec3>() / voxels.len() as f64,
            }
        })
        .collect()
}
