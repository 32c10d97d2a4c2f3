//! Foundations: the types and engines every stage builds on.
//!
//! **Contents:** [`mesh`] (the one interchange mesh type, its readers and
//! hygiene), `predicates` (exact orientation tests), [`bvh`] (ray and
//! containment queries), [`solid`] (Manifold), [`grid`] (OpenVDB),
//! [`mbb`] (the minimum bounding box), [`shapes`] (parametric meshes),
//! [`render`] (pictures and plot set-up), [`output`] (atomic writing),
//! [`memory`] (the memory budget), `union_find` (the one disjoint-set forest), [`error`] (the one error
//! type); `ffi` holds the cxx bridges.
//!
//! Invariant: nothing here imports a stage or the application.

pub mod bvh;
pub mod error;
pub(crate) mod ffi;
pub mod grid;
pub mod mbb;
pub mod memory;
pub mod mesh;
pub mod output;
pub(crate) mod predicates;
pub mod render;
pub mod shapes;
pub mod solid;
pub(crate) mod union_find;
