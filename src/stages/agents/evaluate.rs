//! The action-selection layer: what every agent pair sees of its module at
//! each step, from the voxels alone.
//!
//! Mass = voxels × voxel volume × density. Dimension = the longest side of
//! the least-area box around the voxel centres that keeps the shortest
//! principal axis, plus one voxel (a fast stand-in for the
//! minimum bounding box of the cut module). Deflection:
//! the mean mapped deflection (−1 … 1) of the module's voxels and of those
//! on an interface (a face neighbour in another module). Print path: the
//! print model's steering estimate ([`lattice_estimate`]). Shape: the
//! share of the box (the same box, one voxel added to each side) its voxels
//! fill, and its voxels that are thin by the cut ([`super::shape`]).

use super::Limits;
use crate::foundation::grid::GridFrame;
use crate::foundation::mbb::{convex_hull_2d, principal_axes_box};
use crate::stages::cluster::VoxelGraph;
use crate::stages::print::{lattice_estimate, PrintParams};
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
    /// Its voxels' volume over its box's.
    pub box_fill: f64,
    /// Its voxels that are thin by the cut (in a 2-block of the element,
    /// in none of the module).
    pub thin_voxels: usize,
    /// Its smallest local thickness where the element is at least two
    /// voxels thick, voxels (capped at [`super::shape::THICKNESS_CAP`]; 0
    /// until measured, at the end of a run).
    pub min_thickness_voxels: u8,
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

/// The longest side of the least-area box around `points` (their convex
/// hull's vertices are enough) that has the
/// shortest principal axis as one of its axes: in that axis's plane the
/// least-area rectangle has a side along an edge of the convex hull
/// (rotating calipers). (The principal axes alone are arbitrary for a
/// squarish module, whose box may then lie along its diagonal.)
/// Returns the longest side and the box's sides.
fn longest_side(points: &[DVec3]) -> (f64, DVec3) {
    let Ok(b) = principal_axes_box(points) else { return (0.0, DVec3::ZERO) };
    let (u, v) = (b.axes.x_axis, b.axes.y_axis);
    let hull = convex_hull_2d(points.iter().map(|p| DVec2::new(p.dot(u), p.dot(v))).collect());
    let mut best = (f64::INFINITY, b.extents.x, b.extents.y);
    for k in 0..hull.len() {
        let Some(a) = (hull[(k + 1) % hull.len()] - hull[k]).try_normalize() else { continue };
        let c = a.perp();
        let span = |axis: DVec2| {
            let (lo, hi) = hull
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.dot(axis)), hi.max(p.dot(axis))));
            hi - lo
        };
        let (x, y) = (span(a), span(c));
        if x * y < best.0 {
            best = (x * y, x, y);
        }
    }
    (best.1.max(best.2).max(b.extents.z), DVec3::new(best.1, best.2, b.extents.z))
}

/// The voxels of `coords` that may be vertices of their convex hull: those
/// first or last in their row along every grid axis (any other lies between
/// two voxels on a grid line). A module's hull is built from a few hundred
/// of these instead of all its voxels.
fn hull_candidates(coords: &[IVec3]) -> Vec<IVec3> {
    let lo = coords.iter().fold(IVec3::MAX, |a, &c| a.min(c));
    let hi = coords.iter().fold(IVec3::MIN, |a, &c| a.max(c));
    let dims = hi - lo + 1;
    // Per axis, the lowest and highest coordinate in every row along it,
    // rows indexed by the other two coordinates.
    let rows = |axis: usize| {
        let (u, w) = ((axis + 1) % 3, (axis + 2) % 3);
        let mut span = vec![(i32::MAX, i32::MIN); (dims[u] * dims[w]) as usize];
        let key = move |r: IVec3| (r[u] * dims[w] + r[w]) as usize;
        for &c in coords {
            let r = c - lo;
            let s = &mut span[key(r)];
            *s = (s.0.min(r[axis]), s.1.max(r[axis]));
        }
        (span, key)
    };
    let spans = [rows(0), rows(1), rows(2)];
    coords
        .iter()
        .copied()
        .filter(|&c| {
            let r = c - lo;
            spans.iter().enumerate().all(|(axis, (span, key))| {
                let s = span[key(r)];
                r[axis] == s.0 || r[axis] == s.1
            })
        })
        .collect()
}

/// The states of `clusters` modules of `labels` (one per voxel of `graph`);
/// `thin` marks the voxels thin by the cut, when measured. With `which`,
/// only the modules it marks (the others' states are defaults): a module's
/// state depends on its own voxels alone, so the modules a step left as
/// they were keep theirs.
#[allow(clippy::too_many_arguments)]
pub fn evaluate(
    graph: &VoxelGraph,
    frame: &GridFrame,
    labels: &[i32],
    clusters: usize,
    field: Option<&[f32]>,
    density: f64,
    print: &PrintParams,
    thin: Option<&[bool]>,
    which: Option<&[bool]>,
) -> Vec<ModuleState> {
    let mut members: Vec<Vec<IVec3>> = vec![Vec::new(); clusters];
    let mut sums = vec![[0.0f64; 4]; clusters];
    let mut thin_voxels = vec![0usize; clusters];
    for (v, &l) in labels.iter().enumerate() {
        let Ok(l) = usize::try_from(l) else { continue };
        if which.is_some_and(|w| !w[l]) {
            continue;
        }
        members[l].push(graph.coord(v as u32));
        thin_voxels[l] += usize::from(thin.is_some_and(|t| t[v]));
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
        .zip(&thin_voxels)
        .map(|((voxels, s), &thin_voxels)| {
            if voxels.is_empty() {
                return ModuleState::default();
            }
            let points: Vec<DVec3> = hull_candidates(voxels).iter().map(|c| c.as_dvec3() * h).collect();
            let (longest, sides) = longest_side(&points);
            let dimension = longest + h;
            let box_volume = (sides + h).x * (sides + h).y * (sides + h).z;
            let volume = voxels.len() as f64 * h * h * h;
            let mean = |sum: f64, n: f64| (n > 0.0).then(|| sum / n);
            ModuleState {
                voxels: voxels.len(),
                mass_kg: volume * density,
                dimension_m: dimension,
                deflection_mean: field.and_then(|_| mean(s[0], s[1])),
                interface_deflection_mean: field.and_then(|_| mean(s[2], s[3])),
                print_path_m: lattice_estimate(voxels, frame, &print.printer).map_or(0.0, |f| f.print_path_m),
                box_fill: (volume / box_volume).min(1.0),
                thin_voxels,
                min_thickness_voxels: 0,
                centroid: voxels.iter().map(|c| c.as_dvec3()).sum::<DVec3>() / voxels.len() as f64,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hull_candidates_keep_the_hull_of_all_voxels() {
        // A lumpy, skewed blob: the box from the candidates is the box from all.
        let coords: Vec<IVec3> = (0..30)
            .flat_map(|x| (0..20).flat_map(move |y| (0..12).map(move |z| IVec3::new(x, y, z))))
            .filter(|c| {
                let p = c.as_dvec3() - DVec3::new(14.0 + 0.3 * c.z as f64, 9.0, 6.0);
                (p.x / 14.0).powi(2) + (p.y / 9.0).powi(2) + (p.z / 6.0).powi(2) + 0.2 * (p.x * 0.7 + p.y).sin() < 1.0
            })
            .collect();
        let candidates = hull_candidates(&coords);
        assert!(candidates.len() * 4 < coords.len(), "{} of {}", candidates.len(), coords.len());
        let points = |c: &[IVec3]| c.iter().map(|c| c.as_dvec3() * 0.05).collect::<Vec<_>>();
        let hull = |c: &[IVec3]| {
            crate::foundation::solid::Solid::hull_of_points(&points(c)).unwrap().to_mesh().unwrap().signed_volume()
        };
        let (all, few) = (hull(&coords), hull(&candidates));
        assert!((all - few).abs() < 1e-12 * all, "hull volume {all} against {few}");
        // The hull's vertex list may keep a coplanar point more or less, and
        // the principal axes follow the vertices a little.
        let (all, few) = (longest_side(&points(&coords)).0, longest_side(&points(&candidates)).0);
        assert!((all - few).abs() < 1e-3 * all, "{all} against {few}");
    }
}
