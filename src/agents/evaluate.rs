//! The action-selection layer: what every agent pair sees of its module at
//! each step, from the voxels alone.
//!
//! Mass = voxels × voxel volume × density. Dimension = the longest side of
//! the least-area box around the voxel centres that keeps the shortest
//! principal axis, plus one voxel (a fast stand-in for the
//! minimum bounding box of the cut module). Deflection:
//! the mean mapped deflection (−1 … 1) of the module's voxels and of those
//! on an interface (a face neighbour in another module). Print path: the
//! print model's fast voxel estimate ([`fast_estimate`]).

use super::Limits;
use crate::classify::{convex_hull_2d, principal_axes_box};
use crate::cluster::VoxelGraph;
use crate::grid::GridFrame;
use crate::print::{fast_estimate, PrinterParams};
use glam::{DVec2, DVec3, IVec3};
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

/// The longest side of the least-area box around `points` that has the
/// shortest principal axis as one of its axes: in that axis's plane the
/// least-area rectangle has a side along an edge of the convex hull
/// (rotating calipers). (The principal axes alone are arbitrary for a
/// squarish module, whose box may then lie along its diagonal.)
fn longest_side(points: &[DVec3]) -> f64 {
    let Ok(b) = principal_axes_box(points) else { return 0.0 };
    let (u, v) = (b.axes.x_axis, b.axes.y_axis);
    let hull = convex_hull_2d(points.iter().map(|p| DVec2::new(p.dot(u), p.dot(v))).collect());
    let mut best = (f64::INFINITY, b.extents.x.max(b.extents.y));
    for k in 0..hull.len() {
        let Some(a) = (hull[(k + 1) % hull.len()] - hull[k]).try_normalize() else { continue };
        let c = a.perp();
        let span = |axis: DVec2| {
            let (lo, hi) = hull.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.dot(axis)), hi.max(p.dot(axis))));
            hi - lo
        };
        let (x, y) = (span(a), span(c));
        if x * y < best.0 {
            best = (x * y, x.max(y));
        }
    }
    best.1.max(b.extents.z)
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
