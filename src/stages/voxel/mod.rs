//! Solid voxelization of a closed element mesh.
//!
//! **Input → output:** a closed, outward mesh (an [`Element`](crate::foundation::mesh::Element)'s)
//! and optionally its minimum bounding box → [`Voxelization`]: the voxels
//! whose centres lie inside the solid, in a [`GridFrame`] that follows the
//! box (so planar faces of a rotated element stay planar in voxel space), or
//! the world axes without a box.
//!
//! Method: one exact vertical scanline per voxel column through the
//! [`TriangleBvh`] ([`TriangleBvh::z_line_crossings`]); the crossings pair up
//! into inside intervals, and every voxel centre in an interval is material.
//! No per-voxel inside test is made. Columns run in parallel; the output
//! order (i, then j, then k) does not depend on the thread count.
//!
//! Invariants: a voxel is occupied exactly when its centre is inside (exact
//! predicates, no tolerance); the count never exceeds
//! [`VoxelParams::max_voxels`] — over it, [`Error::VoxelLimit`] names a voxel
//! size that fits.

use crate::foundation::bvh::TriangleBvh;
use crate::foundation::error::{Error, MemoryHint, Result};
use crate::foundation::grid::{GridFrame, MaskGrid};
use crate::foundation::mbb::{minimum_bounding_box, MbbParams, OrientedBox};
use crate::foundation::memory;
use crate::foundation::mesh::Mesh;
use glam::{DMat3, DVec3, IVec3, UVec3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Resolution and limits of a voxelization.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VoxelParams {
    /// Voxel edge length, metres.
    pub voxel_size: f64,
    /// Most voxels allowed.
    pub max_voxels: usize,
}

impl Default for VoxelParams {
    fn default() -> Self {
        VoxelParams { voxel_size: 0.05, max_voxels: 8_000_000 }
    }
}

/// The occupied voxels of an element.
#[derive(Debug, Clone, PartialEq)]
pub struct Voxelization {
    /// Index → world map; voxel (i, j, k) is centred at `frame.to_world(ijk)`.
    pub frame: GridFrame,
    /// Size of the index box: every voxel has `0 <= ijk < dims`.
    pub dims: UVec3,
    /// Occupied voxels, sorted by (i, j, k).
    pub coords: Vec<IVec3>,
}

impl Voxelization {
    /// Volume of the occupied voxels, m³.
    pub fn volume(&self) -> f64 {
        self.coords.len() as f64 * self.frame.voxel_size.powi(3)
    }
    /// The voxels as an OpenVDB occupancy grid.
    pub fn to_mask_grid(&self) -> Result<MaskGrid> {
        let mut grid = MaskGrid::new_mask(&self.frame)?;
        grid.activate(&self.coords)?;
        Ok(grid)
    }
}

/// Peak bytes of voxelizing `voxels` solid voxels in `columns` columns of
/// a mesh of `triangles`: the coordinates per column and flattened (12 B
/// each, with growth slack), the column vectors, the BVH and the local copy
/// of the mesh.
pub fn memory_estimate(voxels: f64, columns: usize, triangles: usize) -> f64 {
    48.0 * voxels + 24.0 * columns as f64 + 250.0 * triangles as f64
}

/// The element's voxels in its own frame: the axes of its minimum bounding
/// box (so the same element gives the same voxels wherever it stands).
pub fn voxelize_element(element: &Mesh, params: &VoxelParams) -> Result<Voxelization> {
    let mbb = minimum_bounding_box(&element.positions, &MbbParams::default())?;
    voxelize(element, Some(&mbb), params)
}

/// Voxelizes the solid bounded by `mesh` (closed, outward), in the frame of
/// `frame_box` when given, else world-aligned around the mesh's bounds.
pub fn voxelize(mesh: &Mesh, frame_box: Option<&OrientedBox>, params: &VoxelParams) -> Result<Voxelization> {
    let h = params.voxel_size;
    let bounds =
        mesh.bounds().ok_or_else(|| Error::EmptyResult { context: "voxelize: mesh has no vertices".into() })?;
    let (rotation, center, extents) = match frame_box {
        Some(b) => (b.axes, b.center, b.extents),
        None => (DMat3::IDENTITY, bounds.center(), bounds.size()),
    };
    // The solid's own frame, shifted so the box spans [0, extents].
    let local = mesh.map_positions(|p| rotation.transpose() * (p - center) + extents * 0.5);
    let local_bounds = local.bounds().expect("non-empty");
    let span = local_bounds.max.max(extents);
    // An extent of 1.0000000000002 voxels is one voxel: rounding must not add a layer.
    let dims = (span / h - DVec3::splat(1e-9)).ceil().max(DVec3::ONE).as_uvec3();
    if params.max_voxels == 0 || !(h > 0.0 && h.is_finite()) {
        return Err(Error::VoxelSettings { voxel_size_m: h, max_voxels: params.max_voxels });
    }
    // Three budgets, each with the voxel size that fits it: solid voxels
    // (∝ 1/h³), columns (∝ 1/h²), and the dense index box later stages
    // allocate (∝ 1/h³, at most 16 × the voxel limit).
    let cells = |d: UVec3| d.x as f64 * d.y as f64 * d.z as f64;
    let budgets = [
        (mesh.signed_volume().abs() / h.powi(3), params.max_voxels as f64, 3.0),
        (dims.x as f64 * dims.y as f64, params.max_voxels as f64, 2.0),
        (cells(dims), 16.0 * params.max_voxels as f64, 3.0),
    ];
    if let Some(&(needed, limit, power)) = budgets.iter().find(|(needed, limit, _)| needed > limit) {
        return Err(Error::VoxelLimit {
            voxel_size_m: h,
            needed: needed.ceil() as usize,
            limit: limit as usize,
            suggested_m: h * (needed / limit).powf(1.0 / power) * 1.01,
        });
    }
    let columns = dims.x as usize * dims.y as usize;
    let solid = mesh.signed_volume().abs() / h.powi(3);
    let estimate = memory_estimate(solid, columns, mesh.triangles.len());
    let extent = bounds.size().max_element();
    let at_least_m = h * memory::excess(estimate).cbrt() * 1.01;
    memory::check("the voxelization", estimate, extent, MemoryHint::LargerVoxel { at_least_m })?;
    // Centre the voxel lattice on the box.
    let offset = (dims.as_dvec3() * h - span) * 0.5;
    let centre = |i: u32, axis: usize| (i as f64 + 0.5) * h - offset[axis];
    let bvh = TriangleBvh::new(&local);
    let per_column: Vec<Vec<IVec3>> = (0..columns)
        .into_par_iter()
        .map(|c| {
            let (i, j) = ((c / dims.y as usize) as u32, (c % dims.y as usize) as u32);
            let z = bvh.z_line_crossings(centre(i, 0), centre(j, 1));
            let mut voxels = Vec::new();
            for pair in z.chunks_exact(2) {
                // Voxels whose centres lie strictly between the two crossings.
                let first = (((pair[0] + offset.z) / h - 0.5).floor() + 1.0).max(0.0) as i64;
                let last = (((pair[1] + offset.z) / h - 0.5).ceil() - 1.0).min(dims.z as f64 - 1.0) as i64;
                voxels.extend((first..=last).map(|k| IVec3::new(i as i32, j as i32, k as i32)));
            }
            voxels
        })
        .collect();
    let coords: Vec<IVec3> = per_column.into_iter().flatten().collect();
    if coords.len() > params.max_voxels {
        return Err(Error::VoxelLimit {
            voxel_size_m: h,
            needed: coords.len(),
            limit: params.max_voxels,
            suggested_m: h * (coords.len() as f64 / params.max_voxels as f64).cbrt() * 1.01,
        });
    }
    let origin_local = DVec3::new(centre(0, 0), centre(0, 1), centre(0, 2)) - extents * 0.5;
    let frame = GridFrame { voxel_size: h, origin: center + rotation * origin_local, rotation };
    Ok(Voxelization { frame, dims, coords })
}
