//! Printing a module's formwork: orientation against overhangs and the
//! support material it then needs.
//!
//! **Input → output:** a module mesh (closed, outward) and [`PrintParams`]
//! → [`Orientation`]: the side that goes down, the transform that puts the
//! module on the plate (min z = 0), and its [`SupportEstimate`] (overhang
//! area, support volume by downward rays through the BVH, support contact
//! area, height).
//!
//! Invariants: the orientation found is at least as good as the best of the
//! six faces of the module's minimum bounding box (they are among the
//! finalists); estimates are sums in a fixed order, identical at any thread
//! count. *(Planned: the formwork shell, its print path and time.)*

mod orient;
mod support;

pub use orient::{box_face_directions, orient, Orientation};
pub use support::{SupportEstimate, SupportModel};

use serde::{Deserialize, Serialize};

/// Settings of the print model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PrintParams {
    /// Faces tilted further than this from vertical, facing down, need
    /// support, degrees.
    pub overhang_angle_deg: f64,
    /// Sample spacing on overhanging faces for the final support estimate, metres.
    pub support_spacing_m: f64,
    /// Largest convex-hull faces tried as the bottom.
    pub hull_candidates: usize,
    /// Evenly spread directions tried as the bottom.
    pub sphere_candidates: usize,
    /// Best candidates refined locally.
    pub refine_best: usize,
    /// First and last tilt of the local refinement, degrees.
    pub refine_start_deg: f64,
    /// See `refine_start_deg`.
    pub refine_end_deg: f64,
}

impl Default for PrintParams {
    fn default() -> Self {
        PrintParams {
            overhang_angle_deg: 45.0,
            support_spacing_m: 0.01,
            hull_candidates: 32,
            sphere_candidates: 200,
            refine_best: 6,
            refine_start_deg: 8.0,
            refine_end_deg: 0.5,
        }
    }
}
