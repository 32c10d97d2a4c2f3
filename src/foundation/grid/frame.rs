//! Placement of a grid's index space in the world.

use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

/// Index → world map of a grid: `world = origin + rotation · (h · ijk)`.
///
/// Voxel `ijk` is the cube of side `h` centred at [`to_world`](Self::to_world)`(ijk)`
/// (OpenVDB's cell-centred convention). `rotation` is orthonormal and
/// right-handed, so an element's own frame (its minimum bounding box axes)
/// can be used and its planar faces stay planar in voxel space.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GridFrame {
    /// Edge length of a voxel, metres.
    pub voxel_size: f64,
    /// World position of the centre of voxel (0, 0, 0).
    pub origin: DVec3,
    /// Columns are the grid's i, j, k axes in the world.
    pub rotation: DMat3,
}

impl GridFrame {
    /// A world-aligned frame.
    pub fn axis_aligned(voxel_size: f64, origin: DVec3) -> Self {
        GridFrame { voxel_size, origin, rotation: DMat3::IDENTITY }
    }

    /// World position of index-space point `ijk` (fractional allowed).
    pub fn to_world(&self, ijk: DVec3) -> DVec3 {
        self.origin + self.rotation * (ijk * self.voxel_size)
    }

    /// Index-space position of world point `p`.
    pub fn to_index(&self, p: DVec3) -> DVec3 {
        self.rotation.transpose() * (p - self.origin) / self.voxel_size
    }

    /// The 3×4 row-major `[A | t]` the OpenVDB bridge takes.
    pub(crate) fn affine(&self) -> [f64; 12] {
        let a = self.rotation * self.voxel_size;
        let t = self.origin;
        [
            a.x_axis.x, a.y_axis.x, a.z_axis.x, t.x, a.x_axis.y, a.y_axis.y, a.z_axis.y, t.y, a.x_axis.z, a.y_axis.z,
            a.z_axis.z, t.z,
        ]
    }

    /// Inverse of [`affine`](Self::affine) for a uniform-scale rotation.
    pub(crate) fn from_affine(m: &[f64; 12]) -> Self {
        let a =
            DMat3::from_cols(DVec3::new(m[0], m[4], m[8]), DVec3::new(m[1], m[5], m[9]), DVec3::new(m[2], m[6], m[10]));
        let voxel_size = a.x_axis.length();
        GridFrame { voxel_size, origin: DVec3::new(m[3], m[7], m[11]), rotation: a / voxel_size }
    }
}
