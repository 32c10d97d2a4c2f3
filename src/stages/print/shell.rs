//! The printed formwork around a module: an outward offset of its surface
//! by the wall thickness, minus the module, opened at the top for pouring.
//!
//! The offset is OpenVDB's: the module's narrow-band signed distance
//! (`meshToLevelSet`) meshed at +thickness (`volumeToMesh`); the cavity is
//! the module itself, subtracted exactly with Manifold, so the formwork's
//! inner surface is the module's surface. The offset keeps no sealed
//! bubbles, and the placed formwork is welded for its STL file in
//! millimetres (see [`crate::stages::print::print_module`]).

use crate::foundation::error::{Error, Result};
use crate::foundation::grid::{mesh_to_level_set, FieldGrid, GridFrame};
use crate::foundation::mesh::Mesh;
use crate::foundation::solid::{BooleanOp, Solid};
use glam::{DVec3, IVec3};
use serde::{Deserialize, Serialize};

/// Settings of the formwork shell.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShellParams {
    /// Wall thickness, metres.
    pub wall_thickness_m: f64,
    /// Voxel of the offset level set, as a fraction of the wall thickness.
    pub voxel_fraction: f64,
    /// A module without a planar face to pour through is cut open this far
    /// below its top (in cast orientation), metres; `None`: one wall
    /// thickness. (Cut at the top itself, a module whose top is a point or
    /// an edge would stay closed.)
    pub opening_depth_m: Option<f64>,
    /// OpenVDB's mesher adaptivity for the outer surface, 0…1: 0 keeps
    /// every voxel's polygon; more merges polygons where the surface is
    /// flat (far fewer triangles to cut, support and slice; the inner
    /// surface is the module's own either way).
    pub adaptivity: f64,
}

impl Default for ShellParams {
    fn default() -> Self {
        ShellParams { wall_thickness_m: 0.003, voxel_fraction: 0.5, opening_depth_m: None, adaptivity: 0.0 }
    }
}

/// The closed formwork (offset − module): orientation independent.
pub fn closed_shell(module: &Mesh, params: &ShellParams) -> Result<Solid> {
    let t = params.wall_thickness_m;
    if !(t > 0.0 && params.voxel_fraction > 0.0) {
        return Err(Error::ShellSettings { wall_thickness_m: t, voxel_fraction: params.voxel_fraction });
    }
    let inner = Solid::from_mesh(module, "module")?;
    let outer = offset_solid(module, t, t * params.voxel_fraction, params.adaptivity)?;
    outer.difference(&inner, "formwork minus module")
}

/// The module grown outward by `distance` (a level set of voxel `voxel`,
/// meshed with `adaptivity`), without sealed bubbles, and holding the
/// module whole.
///
/// OpenVDB's merged polygons (adaptivity > 0) are flat across up to a leaf
/// of voxels: across a sharp edge of the module such a polygon can cut the
/// rounded offset short by more than the distance, and the module then
/// pokes through the formwork (on 34 of the 39 printed modules of the demo
/// at the building-scale defaults, before this was checked). Where it
/// does, the voxels around each protrusion are meshed again without
/// merging, up to [`REPAIR_ROUNDS`] times; after that, the whole surface is.
pub fn offset_solid(module: &Mesh, distance: f64, voxel: f64, adaptivity: f64) -> Result<Solid> {
    let b = module
        .bounds()
        .ok_or_else(|| Error::EmptyResult { context: "formwork shell: module has no vertices".into() })?;
    let frame = GridFrame::axis_aligned(voxel, b.min - DVec3::splat(2.0 * distance));
    // The band must reach past the offset surface.
    let band = (distance / voxel).ceil() as f32 + 3.0;
    let level_set = mesh_to_level_set(module, &frame, band)?;
    let adaptivity = adaptivity.clamp(0.0, 1.0);
    // In a crease of the module a pocket a little farther than the wall
    // from every side becomes a sealed bubble in the wall, a second surface
    // a slicer fills anyway: the wall is solid there.
    let mesh = |weights: Option<&FieldGrid>, adaptivity: f64| -> Result<Solid> {
        let outer = level_set.to_mesh_weighted(distance, adaptivity, weights)?;
        Solid::from_mesh(&outer.without_voids(), "formwork offset surface")
    };
    let mut outer = mesh(None, adaptivity)?;
    if adaptivity == 0.0 {
        return Ok(outer);
    }
    let inner = Solid::from_mesh(module, "module")?;
    let mut weights = FieldGrid::new(1.0, &frame)?;
    for _ in 0..REPAIR_ROUNDS {
        let Some(outside) = inner.boolean(&outer, BooleanOp::Difference)? else { return Ok(outer) };
        let mut rigid = Vec::new();
        for piece in outside.components()? {
            let Some(p) = piece.to_mesh()?.bounds() else { continue };
            // A merged polygon spans at most a leaf (8 voxels) of the grid.
            let lo = (frame.to_index(p.min) - 8.0).floor().as_ivec3();
            let hi = (frame.to_index(p.max) + 8.0).ceil().as_ivec3();
            let count = (hi - lo + 1).as_dvec3().element_product();
            if count + rigid.len() as f64 > MAX_RIGID_VOXELS {
                return mesh(None, 0.0);
            }
            for k in lo.z..=hi.z {
                for j in lo.y..=hi.y {
                    rigid.extend((lo.x..=hi.x).map(|i| IVec3::new(i, j, k)));
                }
            }
        }
        weights.set(&rigid, &vec![0.0; rigid.len()])?;
        outer = mesh(Some(&weights), adaptivity)?;
    }
    match inner.boolean(&outer, BooleanOp::Difference)? {
        None => Ok(outer),
        Some(_) => mesh(None, 0.0),
    }
}

/// Rounds of meshing protrusions of the module again without merging
/// before the whole offset surface is ([`offset_solid`]).
pub const REPAIR_ROUNDS: usize = 3;

/// Most voxels kept unmerged before the whole surface is meshed so.
const MAX_RIGID_VOXELS: f64 = 2.0e6;

impl ShellParams {
    /// How far below a module's top a cut pour face lies, m.
    pub fn opening_depth(&self) -> f64 {
        self.opening_depth_m.unwrap_or(self.wall_thickness_m)
    }
}

/// `shell` (already in print coordinates) with everything above `cut_z`
/// removed.
///
/// A plane passing nanometres from a vertex leaves edges that short; a
/// file in single precision then merges their ends. The cut moves down by
/// at most `slack` to the height farthest from every vertex.
pub fn opened(shell: &Solid, cut_z: f64, slack: f64) -> Result<Solid> {
    let mesh = shell.to_mesh()?;
    let cut = clear_height(mesh.positions.iter().map(|p| p.z), cut_z, slack);
    let b = mesh.bounds().ok_or_else(|| Error::EmptyResult { context: "formwork shell is empty".into() })?;
    if cut >= b.max.z {
        return shell.try_clone();
    }
    let pad = DVec3::splat(1.0 + b.diagonal());
    let lid = crate::foundation::shapes::box_mesh(
        DVec3::new(b.min.x, b.min.y, cut) - pad * DVec3::new(1.0, 1.0, 0.0),
        b.max + pad,
    );
    shell.difference(&Solid::from_mesh(&lid, "formwork opening")?, "opening the formwork")
}

/// The height in `[z − slack, z]` farthest from every one of `heights`
/// (ties: the highest); `z` when none is near.
fn clear_height(heights: impl Iterator<Item = f64>, z: f64, slack: f64) -> f64 {
    let mut near: Vec<f64> = heights.filter(|&h| h >= z - 2.0 * slack && h <= z + slack).collect();
    if near.is_empty() {
        return z;
    }
    near.sort_by(f64::total_cmp);
    // The nearest height to `c` is one of the two around it in sorted order.
    let clearance = |c: f64| {
        let i = near.partition_point(|&h| h < c);
        let above = near.get(i).map_or(f64::INFINITY, |&h| h - c);
        let below = i.checked_sub(1).map_or(f64::INFINITY, |j| c - near[j]);
        above.min(below)
    };
    let mut candidates = vec![z, z - slack];
    candidates.extend(near.windows(2).map(|w| 0.5 * (w[0] + w[1])).filter(|&c| c >= z - slack && c <= z));
    candidates
        .into_iter()
        .max_by(|&a, &b| clearance(a).total_cmp(&clearance(b)).then(a.total_cmp(&b)))
        .expect("two candidates")
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_opening_keeps_clear_of_vertex_heights() {
        // Vertices 1 nm under the nominal cut: it moves to the middle of the
        // widest gap within its slack.
        let heights = [0.999_999_999, 0.999_96, 0.999_86, 0.5];
        let z = super::clear_height(heights.into_iter(), 1.0, 0.000_15);
        assert!((z - 0.999_91).abs() < 1e-12, "{z}");
        assert_eq!(super::clear_height([0.5].into_iter(), 1.0, 0.000_15), 1.0);
    }
}
