//! # swarmcast
//!
//! Cuts freeform concrete building elements into precast modules whose
//! formwork is 3D printed, after *Additive Formwork in Precast Construction*
//! (CAADRIA 2022).
//!
//! The crate has three layers; each imports only from the layers below it
//! (a test reads every `crate::` path of `src/` and fails on an upward
//! import or a cycle), and the command line (`src/cli`, in the binary) sits
//! on top:
//!
//! - [`foundation`]: the mesh type and its readers, exact predicates, the
//!   Manifold solid, OpenVDB grids, the triangle BVH, the minimum bounding
//!   box, union-find, rendering, atomic output, the error type.
//! - [`stages`]: the paper's stages, each a free function over the
//!   foundations: classify → voxel (+ fem) → cluster → agents → cut → print.
//! - [`app`]: the whole pipeline on a model with one configuration, and the
//!   run folder it writes.
//!
//! Engines sit behind small safe types: Manifold
//! ([`Solid`](foundation::solid::Solid)), OpenVDB
//! ([`Grid`](foundation::grid::Grid)) and obvhs
//! ([`TriangleBvh`](foundation::bvh::TriangleBvh)); the only `unsafe` code
//! is in the cxx bridges (`src/foundation/ffi`).

pub mod app;
pub mod foundation;
pub mod stages;

pub use foundation::error::{Error, Result};
