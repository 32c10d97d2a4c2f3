//! Level sets with OpenVDB's tools: a mesh's narrow-band signed distance,
//! its interior, a smoothed level set of voxel topology, resampling to
//! another frame, and meshing an iso-surface.
//!
//! Level sets are [`FieldGrid`]s of signed distance in world units,
//! negative inside, active only in a narrow band around the surface.

use super::{vdb_error, FieldGrid, GridFrame, MaskGrid};
use crate::foundation::error::Result;
use crate::foundation::ffi::vdb as ffi;
use crate::foundation::mesh::Mesh;
use glam::DVec3;

/// How voxel topology becomes a smooth level set
/// (`openvdb::tools::topologyToLevelSet`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct TopologyLevelSet {
    /// Narrow-band half width, voxels.
    pub half_width: i32,
    /// Morphological closing steps (fills one-voxel gaps and notches).
    pub closing_steps: i32,
    /// Dilation of the surface, voxels.
    pub dilation: i32,
    /// Mean-curvature smoothing iterations.
    pub smoothing_steps: i32,
}

/// The narrow-band signed distance of a closed mesh in `frame`
/// (`openvdb::tools::meshToLevelSet`, single precision).
pub fn mesh_to_level_set(mesh: &Mesh, frame: &GridFrame, half_width: f32) -> Result<FieldGrid> {
    let raw = ffi::mesh_to_level_set(&frame.affine(), &mesh.flat_positions(), &mesh.flat_triangles(), half_width)
        .map_err(vdb_error("mesh to level set"))?;
    Ok(FieldGrid::from_raw(raw))
}

impl FieldGrid {
    /// Voxels of a level set at or below `isovalue`
    /// (`openvdb::tools::sdfInteriorMask`).
    pub fn interior_mask(&self, isovalue: f64) -> Result<MaskGrid> {
        let raw = ffi::sdf_interior_mask(self.raw(), isovalue).map_err(vdb_error("level set interior"))?;
        Ok(MaskGrid::from_raw(raw))
    }

    /// This level set resampled into `frame` (for example a finer voxel),
    /// with a narrow band `half_width` voxels of `frame` wide.
    pub fn resampled(&self, frame: &GridFrame, half_width: f32) -> Result<FieldGrid> {
        let raw = ffi::resample_level_set(self.raw(), &frame.affine(), half_width)
            .map_err(vdb_error("resample level set"))?;
        Ok(FieldGrid::from_raw(raw))
    }

    /// The iso-surface at `isovalue` as a triangle mesh, facing outward
    /// (toward larger values); `adaptivity` 0 keeps every voxel's polygon
    /// (`openvdb::tools::volumeToMesh`). Quads are split along a fixed
    /// diagonal, so the result is deterministic.
    pub fn to_mesh(&self, isovalue: f64, adaptivity: f64) -> Result<Mesh> {
        self.to_mesh_weighted(isovalue, adaptivity, None)
    }

    /// [`to_mesh`](Self::to_mesh) with the adaptivity multiplied voxel by
    /// voxel by `weights` (a grid in the same frame; 0 keeps a voxel's
    /// polygon, its background applies elsewhere).
    pub fn to_mesh_weighted(&self, isovalue: f64, adaptivity: f64, weights: Option<&FieldGrid>) -> Result<Mesh> {
        let (mut points, mut triangles, mut quads) = (Vec::new(), Vec::new(), Vec::new());
        match weights {
            None => ffi::volume_to_mesh(self.raw(), isovalue, adaptivity, &mut points, &mut triangles, &mut quads),
            Some(w) => ffi::volume_to_mesh_weighted(
                self.raw(),
                w.raw(),
                isovalue,
                adaptivity,
                &mut points,
                &mut triangles,
                &mut quads,
            ),
        }
        .map_err(vdb_error("level set to mesh"))?;
        let positions: Vec<DVec3> = points.chunks_exact(3).map(|p| DVec3::new(p[0], p[1], p[2])).collect();
        let mut tris: Vec<[u32; 3]> = triangles.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
        for q in quads.chunks_exact(4) {
            tris.push([q[0], q[1], q[2]]);
            tris.push([q[0], q[2], q[3]]);
        }
        let mut mesh = Mesh::new(positions, tris);
        // OpenVDB winds level-set surfaces clockwise seen from outside.
        if mesh.signed_volume() < 0.0 {
            mesh.triangles.iter_mut().for_each(|t| t.swap(1, 2));
        }
        Ok(mesh)
    }
}

impl MaskGrid {
    /// A smooth level set around the active voxels
    /// (`openvdb::tools::topologyToLevelSet`), in this grid's frame.
    pub fn to_level_set(&self, params: &TopologyLevelSet) -> Result<FieldGrid> {
        let raw = ffi::topology_to_level_set(
            self.raw(),
            params.half_width,
            params.closing_steps,
            params.dilation,
            params.smoothing_steps,
        )
        .map_err(vdb_error("topology to level set"))?;
        Ok(FieldGrid::from_raw(raw))
    }
}
