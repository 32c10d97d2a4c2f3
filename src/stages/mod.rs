//! The paper's stages, each a set of free functions over the foundations.
//!
//! **Order:** [`classify`] (standard, combinatorial or custom) →
//! [`voxel`] (sparse voxels in the element's frame) and [`fem`] (its
//! deflection) → [`cluster`] (voxels to sources through the material) →
//! [`agents`] (agent pairs negotiate the modules) → [`cut`] (exact modules
//! from the designer's mesh) → [`print`] (orientation, supports, formwork
//! shell, print path).
//!
//! Invariant: a stage imports foundations and earlier stages only, never
//! the application.

pub mod agents;
pub mod classify;
pub mod cluster;
pub mod cut;
pub mod fem;
pub mod print;
pub mod voxel;
