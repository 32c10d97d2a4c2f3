//! cxx bridge to OpenVDB 10 (`cpp/vdb_bridge.h`).
//!
//! Affine transforms cross as 12 `f64`: row-major `[A | t]`, world = A·ijk + t.
#![allow(unsafe_code, missing_docs)]

#[cxx::bridge(namespace = "swarmcast")]
pub(crate) mod ffi {
    unsafe extern "C++" {
        include!("swarmcast/cpp/vdb_bridge.h");

        type BoolGrid;
        type Int32Grid;
        type FloatGrid;
        type VdbFile;

        fn BoolGrid_new(background: u8, affine: &[f64]) -> Result<UniquePtr<BoolGrid>>;
        fn BoolGrid_clone(g: &BoolGrid) -> Result<UniquePtr<BoolGrid>>;
        fn BoolGrid_set(g: Pin<&mut BoolGrid>, ijk: &[i32], values: &[u8]) -> Result<()>;
        fn BoolGrid_deactivate(g: Pin<&mut BoolGrid>, ijk: &[i32]) -> Result<()>;
        fn BoolGrid_get(g: &BoolGrid, ijk: &[i32], values: &mut [u8], active: &mut [u8]) -> Result<()>;
        fn BoolGrid_active_count(g: &BoolGrid) -> Result<usize>;
        fn BoolGrid_leaf_count(g: &BoolGrid) -> Result<usize>;
        fn BoolGrid_active(
            g: &BoolGrid,
            ijk: &mut Vec<i32>,
            values: &mut Vec<u8>,
            leaf_starts: &mut Vec<u32>,
        ) -> Result<()>;
        fn BoolGrid_background(g: &BoolGrid) -> Result<u8>;
        fn BoolGrid_affine(g: &BoolGrid, affine: &mut [f64]) -> Result<()>;
        fn BoolGrid_add_to(g: &BoolGrid, file: Pin<&mut VdbFile>, name: &str) -> Result<()>;
        fn BoolGrid_from_file(file: &VdbFile, name: &str) -> Result<UniquePtr<BoolGrid>>;

        fn Int32Grid_new(background: i32, affine: &[f64]) -> Result<UniquePtr<Int32Grid>>;
        fn Int32Grid_clone(g: &Int32Grid) -> Result<UniquePtr<Int32Grid>>;
        fn Int32Grid_set(g: Pin<&mut Int32Grid>, ijk: &[i32], values: &[i32]) -> Result<()>;
        fn Int32Grid_deactivate(g: Pin<&mut Int32Grid>, ijk: &[i32]) -> Result<()>;
        fn Int32Grid_get(g: &Int32Grid, ijk: &[i32], values: &mut [i32], active: &mut [u8]) -> Result<()>;
        fn Int32Grid_active_count(g: &Int32Grid) -> Result<usize>;
        fn Int32Grid_leaf_count(g: &Int32Grid) -> Result<usize>;
        fn Int32Grid_active(
            g: &Int32Grid,
            ijk: &mut Vec<i32>,
            values: &mut Vec<i32>,
            leaf_starts: &mut Vec<u32>,
        ) -> Result<()>;
        fn Int32Grid_background(g: &Int32Grid) -> Result<i32>;
        fn Int32Grid_affine(g: &Int32Grid, affine: &mut [f64]) -> Result<()>;
        fn Int32Grid_add_to(g: &Int32Grid, file: Pin<&mut VdbFile>, name: &str) -> Result<()>;
        fn Int32Grid_from_file(file: &VdbFile, name: &str) -> Result<UniquePtr<Int32Grid>>;

        fn FloatGrid_new(background: f32, affine: &[f64]) -> Result<UniquePtr<FloatGrid>>;
        fn FloatGrid_clone(g: &FloatGrid) -> Result<UniquePtr<FloatGrid>>;
        fn FloatGrid_set(g: Pin<&mut FloatGrid>, ijk: &[i32], values: &[f32]) -> Result<()>;
        fn FloatGrid_deactivate(g: Pin<&mut FloatGrid>, ijk: &[i32]) -> Result<()>;
        fn FloatGrid_get(g: &FloatGrid, ijk: &[i32], values: &mut [f32], active: &mut [u8]) -> Result<()>;
        fn FloatGrid_active_count(g: &FloatGrid) -> Result<usize>;
        fn FloatGrid_leaf_count(g: &FloatGrid) -> Result<usize>;
        fn FloatGrid_active(
            g: &FloatGrid,
            ijk: &mut Vec<i32>,
            values: &mut Vec<f32>,
            leaf_starts: &mut Vec<u32>,
        ) -> Result<()>;
        fn FloatGrid_background(g: &FloatGrid) -> Result<f32>;
        fn FloatGrid_affine(g: &FloatGrid, affine: &mut [f64]) -> Result<()>;
        fn FloatGrid_add_to(g: &FloatGrid, file: Pin<&mut VdbFile>, name: &str) -> Result<()>;
        fn FloatGrid_from_file(file: &VdbFile, name: &str) -> Result<UniquePtr<FloatGrid>>;

        fn vdb_file_new() -> Result<UniquePtr<VdbFile>>;
        fn vdb_file_write(file: &VdbFile, path: &str) -> Result<()>;
        fn vdb_file_read(path: &str) -> Result<UniquePtr<VdbFile>>;
        fn vdb_file_grid_names(file: &VdbFile) -> Result<Vec<String>>;
        fn vdb_file_grid_type(file: &VdbFile, name: &str) -> Result<String>;
        fn vdb_library_version() -> Result<String>;

        fn mesh_to_level_set(
            affine: &[f64],
            points: &[f64],
            triangles: &[u32],
            half_width: f32,
        ) -> Result<UniquePtr<FloatGrid>>;
        fn sdf_interior_mask(level_set: &FloatGrid, isovalue: f64) -> Result<UniquePtr<BoolGrid>>;
        fn topology_to_level_set(
            mask: &BoolGrid,
            half_width: i32,
            closing_steps: i32,
            dilation: i32,
            smoothing_steps: i32,
        ) -> Result<UniquePtr<FloatGrid>>;
        fn resample_level_set(level_set: &FloatGrid, affine: &[f64], half_width: f32) -> Result<UniquePtr<FloatGrid>>;
        fn volume_to_mesh(
            grid: &FloatGrid,
            isovalue: f64,
            adaptivity: f64,
            points: &mut Vec<f64>,
            triangles: &mut Vec<u32>,
            quads: &mut Vec<u32>,
        ) -> Result<()>;
        fn volume_to_mesh_weighted(
            grid: &FloatGrid,
            weights: &FloatGrid,
            isovalue: f64,
            adaptivity: f64,
            points: &mut Vec<f64>,
            triangles: &mut Vec<u32>,
            quads: &mut Vec<u32>,
        ) -> Result<()>;
    }
}

// SAFETY: each wrapper owns its grid's shared pointer exclusively; OpenVDB
// grids may be used from any thread as long as one thread uses them at a time.
unsafe impl Send for ffi::BoolGrid {}
unsafe impl Send for ffi::Int32Grid {}
unsafe impl Send for ffi::FloatGrid {}
unsafe impl Send for ffi::VdbFile {}

pub(crate) use ffi::*;
