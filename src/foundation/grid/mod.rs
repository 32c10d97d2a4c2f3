//! Sparse voxel grids on OpenVDB, and `.vdb` files.
//!
//! **Data:** [`Grid<V>`] with `V` = `bool` ([`MaskGrid`], occupancy), `i32`
//! ([`ClusterGrid`], cluster ids, background −1) or `f32` ([`FieldGrid`],
//! deflection and other fields, background 0), each with a [`GridFrame`]
//! that places index space in the world (voxel size, origin, rotation, so a
//! grid can follow an element's own frame).
//!
//! Invariants: every call crosses to C++ with many voxels at once; iteration
//! is by leaf in OpenVDB's tree order, so it is deterministic; grids made here
//! hold voxels in leaves only (no active tiles).

mod file;
mod frame;
mod level_set;

pub use file::{read_vdb, vdb_version, write_vdb, GridRef, VdbContents};
pub use frame::GridFrame;
pub use level_set::{mesh_to_level_set, TopologyLevelSet};

use crate::foundation::error::{Error, Result};
use crate::foundation::ffi::vdb as ffi;
use cxx::UniquePtr;
use glam::IVec3;

fn vdb_error(context: &str) -> impl FnOnce(cxx::Exception) -> Error + '_ {
    move |e| Error::Vdb { context: context.to_string(), message: e.what().to_string() }
}

/// Active voxels of a grid, grouped by leaf (8³ block) in tree order.
#[derive(Debug, Clone, PartialEq)]
pub struct ActiveVoxels<V> {
    /// Voxel coordinates.
    pub coords: Vec<IVec3>,
    /// Their values.
    pub values: Vec<V>,
    /// Index into `coords` where each leaf starts.
    pub leaf_starts: Vec<u32>,
}

/// A value type OpenVDB stores; implemented for `bool`, `i32` and `f32`.
pub trait VoxelValue: Copy + Send + sealed::Sealed {
    #[doc(hidden)]
    type Raw: cxx::memory::UniquePtrTarget;
}

mod sealed {
    pub trait Sealed {}
    impl Sealed for bool {}
    impl Sealed for i32 {}
    impl Sealed for f32 {}
}

/// A sparse grid of `V` with its world frame.
pub struct Grid<V: VoxelValue> {
    raw: UniquePtr<V::Raw>,
}

/// Occupancy: active voxels are material.
pub type MaskGrid = Grid<bool>;
/// Cluster ids per voxel, background −1.
pub type ClusterGrid = Grid<i32>;
/// A scalar field per voxel, background 0.
pub type FieldGrid = Grid<f32>;

fn flat(coords: &[IVec3]) -> &[i32] {
    bytemuck::cast_slice(coords)
}

// One implementation, stamped out for each OpenVDB grid type: the bridge
// functions differ only in their prefix.
macro_rules! grid_impl {
    ($value:ty, $raw:ident, $to:expr, $from:expr,
     $new:ident, $clone:ident, $set:ident, $deactivate:ident, $get:ident, $count:ident,
     $leaves:ident, $active:ident, $background:ident, $affine:ident) => {
        impl VoxelValue for $value {
            type Raw = ffi::$raw;
        }

        impl Grid<$value> {
            /// An empty grid with the given background value and frame.
            pub fn new(background: $value, frame: &GridFrame) -> Result<Self> {
                let raw = ffi::$new($to(background), &frame.affine()).map_err(vdb_error("create grid"))?;
                Ok(Grid { raw })
            }
            pub(crate) fn from_raw(raw: UniquePtr<ffi::$raw>) -> Self {
                Grid { raw }
            }
            pub(crate) fn raw(&self) -> &ffi::$raw {
                &self.raw
            }
            /// A deep copy.
            pub fn try_clone(&self) -> Result<Self> {
                Ok(Grid { raw: ffi::$clone(&self.raw).map_err(vdb_error("copy grid"))? })
            }
            /// Sets and activates `coords[i]` to `values[i]`.
            pub fn set(&mut self, coords: &[IVec3], values: &[$value]) -> Result<()> {
                let raw: Vec<_> = values.iter().map(|&v| $to(v)).collect();
                ffi::$set(self.raw.pin_mut(), flat(coords), &raw).map_err(vdb_error("set voxels"))
            }
            /// Deactivates the voxels (their value returns to the background).
            pub fn deactivate(&mut self, coords: &[IVec3]) -> Result<()> {
                ffi::$deactivate(self.raw.pin_mut(), flat(coords)).map_err(vdb_error("deactivate voxels"))
            }
            /// Value and active state of each voxel.
            pub fn get(&self, coords: &[IVec3]) -> Result<(Vec<$value>, Vec<bool>)> {
                let mut values = vec![Default::default(); coords.len()];
                let mut active = vec![0u8; coords.len()];
                ffi::$get(&self.raw, flat(coords), &mut values, &mut active).map_err(vdb_error("get voxels"))?;
                Ok((values.into_iter().map($from).collect(), active.into_iter().map(|a| a != 0).collect()))
            }
            /// Number of active voxels.
            pub fn active_count(&self) -> usize {
                ffi::$count(&self.raw).unwrap_or(0)
            }
            /// Number of leaf nodes (8³ blocks) allocated.
            pub fn leaf_count(&self) -> usize {
                ffi::$leaves(&self.raw).unwrap_or(0)
            }
            /// All active voxels, by leaf, in tree order.
            pub fn active_voxels(&self) -> Result<ActiveVoxels<$value>> {
                let (mut ijk, mut values, mut leaf_starts) = (Vec::new(), Vec::new(), Vec::new());
                ffi::$active(&self.raw, &mut ijk, &mut values, &mut leaf_starts)
                    .map_err(vdb_error("iterate voxels"))?;
                Ok(ActiveVoxels {
                    coords: ijk.chunks_exact(3).map(|c| IVec3::new(c[0], c[1], c[2])).collect(),
                    values: values.into_iter().map($from).collect(),
                    leaf_starts,
                })
            }
            /// The background value.
            pub fn background(&self) -> $value {
                $from(ffi::$background(&self.raw).unwrap_or_default())
            }
            /// Where index space sits in the world.
            pub fn frame(&self) -> Result<GridFrame> {
                let mut affine = [0.0; 12];
                ffi::$affine(&self.raw, &mut affine).map_err(vdb_error("read transform"))?;
                Ok(GridFrame::from_affine(&affine))
            }
        }
    };
}

grid_impl!(
    bool,
    BoolGrid,
    u8::from,
    |v: u8| v != 0,
    BoolGrid_new,
    BoolGrid_clone,
    BoolGrid_set,
    BoolGrid_deactivate,
    BoolGrid_get,
    BoolGrid_active_count,
    BoolGrid_leaf_count,
    BoolGrid_active,
    BoolGrid_background,
    BoolGrid_affine
);
grid_impl!(
    i32,
    Int32Grid,
    |v: i32| v,
    |v: i32| v,
    Int32Grid_new,
    Int32Grid_clone,
    Int32Grid_set,
    Int32Grid_deactivate,
    Int32Grid_get,
    Int32Grid_active_count,
    Int32Grid_leaf_count,
    Int32Grid_active,
    Int32Grid_background,
    Int32Grid_affine
);
grid_impl!(
    f32,
    FloatGrid,
    |v: f32| v,
    |v: f32| v,
    FloatGrid_new,
    FloatGrid_clone,
    FloatGrid_set,
    FloatGrid_deactivate,
    FloatGrid_get,
    FloatGrid_active_count,
    FloatGrid_leaf_count,
    FloatGrid_active,
    FloatGrid_background,
    FloatGrid_affine
);

impl MaskGrid {
    /// An empty occupancy grid.
    pub fn new_mask(frame: &GridFrame) -> Result<Self> {
        Grid::<bool>::new(false, frame)
    }
    /// Marks the voxels as material.
    pub fn activate(&mut self, coords: &[IVec3]) -> Result<()> {
        self.set(coords, &vec![true; coords.len()])
    }
}

impl ClusterGrid {
    /// Background of cluster grids: no cluster.
    pub const NO_CLUSTER: i32 = -1;
    /// An empty cluster-id grid (background −1).
    pub fn new_clusters(frame: &GridFrame) -> Result<Self> {
        Grid::<i32>::new(Self::NO_CLUSTER, frame)
    }
}
