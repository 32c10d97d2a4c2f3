//! Parametric building elements: the generators behind the sample model
//! (`fixtures/sample_model.obj`) and, later, the classifier's training set.
//!
//! **Input → output:** shape parameters in metres → closed, outward-oriented
//! [`Mesh`]es (checked by [`prepare_element`](crate::foundation::mesh::prepare_element)
//! in the tests). Prisms go through Manifold's extrusion (which triangulates
//! caps with holes); freeform elements are lofts of cross-section rings or
//! thickened surface patches, built here directly.

mod build;
pub mod families;
mod sample;

pub use build::{box_mesh, circle, cylinder, loft, prism, star_body, thickened_patch};
pub use sample::{bad_fixtures, sample_model, BadFixture, SAMPLE_ELEMENTS};
