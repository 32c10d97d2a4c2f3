//! What the limits allow before any agent moves: a lower bound on the
//! module count, and the elements no split can bring within the limits.
//!
//! **Lower bound.** Every module weighs at most the mass limit, so at least
//! ⌈mass / max mass⌉ modules are needed. Every module's longest side is at
//! most the dimension limit D, s = ⌊D / h⌋ voxels; a module aligned with
//! the element's box axes (the voxel frame's) spans at most s voxels along
//! each of them, so
//! - it holds at most the material of the fullest s × s × s window of the
//!   element's voxels: at least ⌈volume / that⌉ modules are needed;
//! - no two voxels that differ by s or more along some axis are in one
//!   module: any set of such voxels needs as many modules (found greedily,
//!   scanning from each corner of the box; for a beam it counts its length
//!   in D, for a plate its tiles).
//!
//! The size bounds hold for modules aligned with the element's axes (a
//! module turned against them could reach a little further): they are the
//! element's "size along its box axes".
//!
//! **Infeasible** (an [`Error::Infeasible`], before the agents run):
//! - the element's thickness exceeds D and modules may not cut through it
//!   (`cut_through_thickness`). Thickness is the smaller of its minimum
//!   box's smallest side and the diameter of the largest ball inside its
//!   voxels (twice the deepest voxel's chamfer distance to the surface,
//!   plus a voxel on each side): a wall's or slab's is its box's smallest
//!   side, a branching node's the thickness of its members, not of the box
//!   its branches span;
//! - the whole element is lighter than the minimum module mass;
//! - the lower bound needs more modules than the element's mass makes at
//!   the minimum mass each.

use super::{AgentParams, Limits};
use crate::foundation::error::{Error, Infeasibility, Result};
use crate::stages::cluster::{geodesic_clusters, VoxelGraph, UNREACHED};
use crate::stages::voxel::Voxelization;
use serde::{Deserialize, Serialize};

/// The lower bound on the module count and where it comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct CountBound {
    /// ⌈mass / max mass⌉.
    pub by_mass: usize,
    /// The larger of ⌈volume / the fullest D-cube window's material⌉ and
    /// the voxels pairwise a module's span apart.
    pub by_size: usize,
}

/// Voxels of `voxels` pairwise at least `side` apart along some axis,
/// picked greedily in the order of a scan from each corner of the box: the
/// most found.
fn spread_apart(voxels: &Voxelization, side: i32) -> usize {
    let mut most = 0;
    for corner in 0..8 {
        let sign = glam::IVec3::new(1 - 2 * (corner & 1), 1 - 2 * ((corner >> 1) & 1), 1 - 2 * (corner >> 2));
        let mut order: Vec<glam::IVec3> = voxels.coords.iter().map(|&c| c * sign).collect();
        order.sort_unstable_by_key(|c| (c.x, c.y, c.z));
        let mut picked: Vec<glam::IVec3> = Vec::new();
        for c in order {
            if picked.iter().all(|p| (*p - c).abs().max_element() >= side) {
                picked.push(c);
            }
        }
        most = most.max(picked.len());
    }
    most
}

impl CountBound {
    /// The larger of the two.
    pub fn modules(&self) -> usize {
        self.by_mass.max(self.by_size).max(1)
    }
}

/// The most voxels of `voxels` in any `side`³ window aligned with the grid,
/// by a summed-volume table over the voxels' bounding box.
fn fullest_window(voxels: &Voxelization, side: i64) -> u64 {
    let lo = voxels.coords.iter().fold(glam::IVec3::MAX, |a, &c| a.min(c));
    let hi = voxels.coords.iter().fold(glam::IVec3::MIN, |a, &c| a.max(c));
    let d = (hi - lo + 1).as_i64vec3();
    let side = side.max(1);
    if side >= d.max_element() {
        return voxels.coords.len() as u64;
    }
    let (nx, ny, nz) = (d.x + 1, d.y + 1, d.z + 1);
    let at = |x: i64, y: i64, z: i64| ((x * ny + y) * nz + z) as usize;
    let mut sum = vec![0u32; (nx * ny * nz) as usize];
    for c in &voxels.coords {
        let r = (*c - lo).as_i64vec3() + 1;
        sum[at(r.x, r.y, r.z)] = 1;
    }
    for x in 1..nx {
        for y in 1..ny {
            for z in 1..nz {
                sum[at(x, y, z)] = sum[at(x, y, z)]
                    + sum[at(x - 1, y, z)]
                    + sum[at(x, y - 1, z)]
                    + sum[at(x, y, z - 1)]
                    + sum[at(x - 1, y - 1, z - 1)]
                    - sum[at(x - 1, y - 1, z)]
                    - sum[at(x - 1, y, z - 1)]
                    - sum[at(x, y - 1, z - 1)];
            }
        }
    }
    let (sx, sy, sz) = (side.min(d.x), side.min(d.y), side.min(d.z));
    let mut best = 0u32;
    for x in sx..nx {
        for y in sy..ny {
            for z in sz..nz {
                let (a, b, c) = (x - sx, y - sy, z - sz);
                let window = sum[at(x, y, z)] + sum[at(a, b, z)] + sum[at(a, y, c)] + sum[at(x, b, c)]
                    - sum[at(a, y, z)]
                    - sum[at(x, b, z)]
                    - sum[at(x, y, c)]
                    - sum[at(a, b, c)];
                best = best.max(window);
            }
        }
    }
    best as u64
}

/// The lower bound on the module count of `voxels` under `limits`.
pub fn count_lower_bound(voxels: &Voxelization, limits: &Limits, density_kg_m3: f64) -> CountBound {
    let h = voxels.frame.voxel_size;
    let mass = voxels.volume() * density_kg_m3;
    let by_mass = (mass / limits.max_mass_kg - 1e-9).ceil().max(1.0) as usize;
    // A module's longest side is its voxels' extent: at most D / h voxels.
    let side = (limits.max_dimension_m / h + 1e-9).floor() as i64;
    let window = fullest_window(voxels, side).max(1);
    let by_window = voxels.coords.len().div_ceil(window as usize).max(1);
    let by_span = spread_apart(voxels, side.max(1) as i32);
    CountBound { by_mass, by_size: by_window.max(by_span) }
}

/// The diameter of the largest ball inside `voxels`, m (to a voxel).
pub fn material_thickness(voxels: &Voxelization) -> f64 {
    let graph = VoxelGraph::new(&voxels.coords, voxels.dims);
    let surface: Vec<u32> =
        (0..graph.len() as u32).filter(|&v| graph.neighbours(v).filter(|&(_, w)| w == 10).count() < 6).collect();
    let deepest = match geodesic_clusters(&graph, &[surface]) {
        Ok(c) => c.distance.iter().copied().filter(|&d| d != UNREACHED).max().unwrap_or(0),
        Err(_) => 0,
    };
    (2.0 * deepest as f64 / 10.0 + 2.0) * voxels.frame.voxel_size
}

/// The lower bound, or why no split of the element can meet `params`'
/// limits (`box_thickness_m`: the smallest side of its minimum box).
pub fn check_feasible(
    voxels: &Voxelization,
    box_thickness_m: f64,
    params: &AgentParams,
    element: &str,
) -> Result<CountBound> {
    let limits = &params.limits;
    let thickness_m = if box_thickness_m > limits.max_dimension_m {
        box_thickness_m.min(material_thickness(voxels))
    } else {
        box_thickness_m
    };
    let infeasible = |problem| Err(Error::Infeasible { element: element.into(), problem });
    if thickness_m > limits.max_dimension_m && !params.cut_through_thickness {
        return infeasible(Infeasibility::ThickerThanLimit { thickness_m, max_dimension_m: limits.max_dimension_m });
    }
    let mass = voxels.volume() * params.density_kg_m3;
    if mass < limits.min_mass_kg {
        return infeasible(Infeasibility::LighterThanMinimum { mass_kg: mass, min_mass_kg: limits.min_mass_kg });
    }
    let bound = count_lower_bound(voxels, limits, params.density_kg_m3);
    let most = if limits.min_mass_kg > 0.0 { (mass / limits.min_mass_kg).floor() as usize } else { usize::MAX };
    if bound.modules() > most {
        return infeasible(Infeasibility::MinimumMassTooHigh {
            least_modules: bound.modules(),
            most_modules: most,
            mass_kg: mass,
            max_dimension_m: limits.max_dimension_m,
            max_mass_kg: limits.max_mass_kg,
            min_mass_kg: limits.min_mass_kg,
        });
    }
    Ok(bound)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::foundation::grid::GridFrame;
    use glam::{IVec3, UVec3};

    fn slab(x: i32, y: i32, z: i32, h: f64) -> Voxelization {
        let coords: Vec<IVec3> =
            (0..x).flat_map(|i| (0..y).flat_map(move |j| (0..z).map(move |k| IVec3::new(i, j, k)))).collect();
        Voxelization {
            frame: GridFrame::axis_aligned(h, glam::DVec3::ZERO),
            dims: UVec3::new(x as u32, y as u32, z as u32),
            coords,
        }
    }

    #[test]
    fn a_wall_needs_its_tiles_and_its_mass_in_modules() {
        // 3 × 3 × 0.2 m at 0.1 m: 1.2 m windows hold 12 × 12 × 2 voxels,
        // 1 800 voxels / 288 → 7, but voxels 12 apart at x, y = 0, 12, 24
        // need 9 modules (its 1.2 m tiles); 1.8 m³ × 2400 / 900 kg → 5 by mass.
        let wall = slab(30, 30, 2, 0.1);
        let limits = Limits { max_dimension_m: 1.2, max_mass_kg: 900.0, min_mass_kg: 100.0 };
        let bound = count_lower_bound(&wall, &limits, 2400.0);
        assert_eq!(bound, CountBound { by_mass: 5, by_size: 9 });
        let params = AgentParams { limits, ..AgentParams::default() };
        assert_eq!(check_feasible(&wall, 0.2, &params, "wall").unwrap().modules(), 9);
        // A block thicker than the limit: refused unless modules may cut
        // through it. The wall's box could be as thick, but its material is
        // 0.2 m thick (a branching node's box is thick, its members are not).
        let block = slab(13, 13, 13, 0.1);
        let err = check_feasible(&block, 1.3, &params, "block").unwrap_err();
        assert!(err.is_infeasible() && err.to_string().contains("1.300 m"), "{err}");
        let through = AgentParams { cut_through_thickness: true, ..params };
        assert!(check_feasible(&block, 1.3, &through, "block").is_ok());
        assert!((material_thickness(&wall) - 0.2).abs() < 1e-9);
        assert!(check_feasible(&wall, 1.3, &params, "wall").is_ok());
        // A minimum mass no split of 4 320 kg into at least 9 modules meets.
        let heavy_minimum = AgentParams { limits: Limits { min_mass_kg: 700.0, ..limits }, ..params };
        let err = check_feasible(&wall, 0.2, &heavy_minimum, "wall").unwrap_err();
        assert!(err.to_string().contains("at least 9 modules"), "{err}");
    }
}
