//! # swarmcast
//!
//! Cuts freeform concrete building elements into precast modules whose
//! formwork is 3D printed, after *Additive Formwork in Precast Construction*
//! (CAADRIA 2022). The pipeline, stage by stage:
//!
//! 1. **mesh** ([`mesh`]): read a building model (OBJ/STL/PLY), one triangle
//!    mesh per element, repair and validate it → closed manifold elements.
//! 2. **classify** ([`classify`]): standard, combinatorial or custom, from
//!    three geometric features and a Gaussian Naive Bayes classifier.
//! 3. **voxel** ([`voxel`], [`grid`], [`bvh`]): voxelize printed-formwork
//!    elements in their own frame into sparse OpenVDB grids of occupancy,
//!    deflection and cluster ids.
//!    **fem** ([`fem`]): the deflection of the unsegmented element by a
//!    voxel finite-element analysis (or imported), stored per voxel.
//! 4. **cluster** ([`cluster`]): voxels to their nearest source through the
//!    material; shortest voxel paths. **agents** ([`agents`]): agent pairs
//!    steer the sources until every module meets its limits of mass and
//!    size at a low print cost and interface deflection, and come to rest.
//! 5. **cut** ([`cut`], [`solid`]): each cluster becomes a cutter (voxel,
//!    fine or smoothed interfaces) that Manifold intersects exactly with the
//!    designer's mesh → watertight modules that fill the element exactly.
//! 6. **print** ([`print`]): orientation against overhangs, supports by
//!    ray casting ([`bvh`]), the formwork shell (OpenVDB offset, Manifold)
//!    and its print path; a fast voxel estimate for the agents.
//! 7. **pipeline** ([`pipeline`]): every element of a model through the
//!    stages above (standard ones divided by planes), with one
//!    configuration, the module table and pictures; `swarmcast run`.
//!
//! Shared foundations: [`Mesh`](mesh::Mesh) is the one interchange mesh type;
//! [`Error`](error::Error) the one error type; [`output`] writes atomically;
//! [`shapes`] builds the parametric elements of the sample model.
//!
//! Engines sit behind small safe types: Manifold ([`solid::Solid`]),
//! OpenVDB ([`grid::Grid`]) and obvhs ([`bvh::TriangleBvh`]); the only
//! `unsafe` code is in the cxx bridges (`src/ffi`).

pub mod agents;
pub mod bvh;
pub mod classify;
pub mod error;
pub mod fem;
pub(crate) mod ffi;
pub mod grid;
pub mod mesh;
pub mod output;
pub mod pipeline;
pub mod print;
pub mod shapes;
pub mod solid;
pub mod voxel;
pub mod cluster;
pub mod cut;

pub use error::{Error, Result};

// Links the Manifold static library that manifold-rs builds; our own bridge
// (src/ffi/manifold.rs) calls into it.
use manifold_rs as _;
