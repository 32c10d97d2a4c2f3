//! cxx bridge to Manifold 4 (`cpp/manifold_bridge.h`).
#![allow(unsafe_code, missing_docs)]

#[cxx::bridge(namespace = "swarmcast")]
pub(crate) mod ffi {
    unsafe extern "C++" {
        include!("swarmcast/cpp/manifold_bridge.h");

        type Solid;
        type SolidList;

        fn solid_from_mesh(positions: &[f64], triangles: &[u32]) -> Result<UniquePtr<Solid>>;
        fn solid_empty() -> Result<UniquePtr<Solid>>;
        fn solid_extrude(
            xy: &[f64],
            loop_lengths: &[u32],
            height: f64,
            divisions: u32,
            twist_degrees: f64,
            scale_top_x: f64,
            scale_top_y: f64,
        ) -> Result<UniquePtr<Solid>>;
        fn solid_clone(s: &Solid) -> Result<UniquePtr<Solid>>;
        fn solid_status(s: &Solid) -> Result<i32>;
        fn solid_is_empty(s: &Solid) -> Result<bool>;
        fn solid_volume(s: &Solid) -> Result<f64>;
        fn solid_surface_area(s: &Solid) -> Result<f64>;
        fn solid_genus(s: &Solid) -> Result<i32>;
        fn solid_num_triangles(s: &Solid) -> Result<usize>;
        fn solid_num_components(s: &Solid) -> Result<usize>;
        fn solid_decompose(s: &Solid) -> Result<UniquePtr<SolidList>>;
        fn solid_list_len(list: &SolidList) -> Result<usize>;
        fn solid_list_get(list: &SolidList, i: usize) -> Result<UniquePtr<Solid>>;
        fn solid_boolean(a: &Solid, b: &Solid, op: i32) -> Result<UniquePtr<Solid>>;
        fn solid_transform(s: &Solid, affine: &[f64]) -> Result<UniquePtr<Solid>>;
        fn solid_hull(s: &Solid) -> Result<UniquePtr<Solid>>;
        fn solid_hull_of_points(positions: &[f64]) -> Result<UniquePtr<Solid>>;
        fn solid_to_mesh(s: &Solid, positions: &mut Vec<f64>, triangles: &mut Vec<u32>) -> Result<()>;
        fn solid_slice(s: &Solid, z: f64, xy: &mut Vec<f64>, loop_lengths: &mut Vec<u32>) -> Result<()>;
    }
}

// SAFETY: a Manifold object owns its data (shared CSG nodes are reference
// counted with atomic counts and evaluated under Manifold's own lock), so it
// may move to another thread. It is not shared between threads (no Sync).
unsafe impl Send for ffi::Solid {}

pub(crate) use ffi::*;
