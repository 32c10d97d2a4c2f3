//! Printing a module's formwork: the shell, its orientation against
//! overhangs, the support material and the print path.
//!
//! **Input → output:** a module mesh (closed, outward) and [`PrintParams`]
//! → [`orient`]: the side that goes down, the transform that puts it on
//! the plate, its [`SupportEstimate`] (overhang area, support volume by
//! downward rays through the BVH, contact area, height) → [`closed_shell`]
//! (offset by the wall thickness, minus the module), placed so the
//! formwork's floor is on the plate (min z = 0) → [`opened`] at the top →
//! supports of the formwork itself → [`print_path`]: sliced contours ×
//! walls plus support, time and material. [`print_module`] does it all.
//!
//! Invariants: the orientation found is at least as good as the best of the
//! six faces of the minimum bounding box (they are among the finalists);
//! the shell is a closed 2-manifold whose inner surface is the module's;
//! estimates are sums in a fixed order, identical at any thread count.
//! [`fast_estimate`] gives the same figures from a module's voxels alone,
//! cheaply enough for every step of the agent loop.

mod fast;
mod orient;
mod path;
mod shell;
mod support;

pub use fast::{fast_estimate, FastPrint};
pub use orient::{box_face_directions, orient, Orientation};
pub use path::{print_path, PrintPath, PrinterParams};
pub use shell::{closed_shell, opened, ShellParams};
pub use support::{SupportEstimate, SupportModel};

use crate::error::Result;
use crate::mesh::Mesh;
use crate::solid::Solid;
use glam::{DAffine3, DVec3};

use serde::{Deserialize, Serialize};

/// Settings of the print model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PrintParams {
    /// Faces tilted further than this from vertical, facing down, need
    /// support, degrees.
    pub overhang_angle_deg: f64,
    /// The search treats faces this much less steep than the limit as
    /// overhangs too, degrees (the reported figures use the limit itself).
    pub search_margin_deg: f64,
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
    /// The formwork shell.
    pub shell: ShellParams,
    /// The printer.
    pub printer: PrinterParams,
}

impl Default for PrintParams {
    fn default() -> Self {
        PrintParams {
            overhang_angle_deg: 45.0,
            search_margin_deg: 5.0,
            support_spacing_m: 0.01,
            hull_candidates: 32,
            sphere_candidates: 200,
            refine_best: 6,
            refine_start_deg: 8.0,
            refine_end_deg: 0.5,
            shell: ShellParams::default(),
            printer: PrinterParams::default(),
        }
    }
}

impl PrintParams {
    /// Width of the support strip under a down-pointing ridge: one support
    /// line's share of the support area (extrusion width / support density).
    pub fn ridge_support_width(&self) -> f64 {
        self.printer.extrusion_width_m / self.printer.support_density.max(1e-3)
    }

    /// The support model of `mesh` with these settings' ridges and margin.
    pub fn support_model<'a>(&self, mesh: &'a Mesh) -> SupportModel<'a> {
        SupportModel::new(mesh).with_ridge_width(self.ridge_support_width()).with_margin(self.printer.support_margin_m)
    }
}

/// A module with its formwork, ready to print.
pub struct PrintedModule {
    /// How the module and its formwork lie on the plate.
    pub orientation: Orientation,
    /// The module in print coordinates.
    pub module: Mesh,
    /// The opened formwork in print coordinates.
    pub shell: Solid,
    /// Its volume, m³.
    pub shell_volume_m3: f64,
    /// Supports of the opened formwork.
    pub support: SupportEstimate,
    /// Its print path, time and material.
    pub path: PrintPath,
}

/// Shell, orientation, opening, supports and print path of `module`.
pub fn print_module(module: &Mesh, params: &PrintParams) -> Result<PrintedModule> {
    // Oriented on the module: the formwork's outside follows the module's
    // overhangs. (Oriented on the closed formwork, the cap over the module's
    // top, which the opening removes, would count as a ceiling to support.)
    let orientation = orient(module, params)?;
    let closed = closed_shell(module, &params.shell)?;
    let placed = orientation.apply(module);
    let b = placed.bounds().expect("non-empty module");
    // On the plate under the formwork's floor.
    let lift = DVec3::new(0.0, 0.0, params.shell.wall_thickness_m) - DVec3::new(0.0, 0.0, b.min.z);
    let map = DAffine3 { matrix3: orientation.rotation, translation: orientation.translation + lift };
    let mut shell = opened(&closed.transformed(&map)?, b.max.z + lift.z, &params.shell)?;
    // The offset surface is within a voxel of the wall: put its lowest point on the plate exactly.
    let floor = shell.to_mesh()?.bounds().map_or(0.0, |s| s.min.z);
    shell = shell.transformed(&DAffine3::from_translation(DVec3::new(0.0, 0.0, -floor)))?;
    let orientation = Orientation { translation: map.translation - DVec3::new(0.0, 0.0, floor), ..orientation };
    let shell_mesh = shell.to_mesh()?;
    let support = params.support_model(&shell_mesh).estimate(DVec3::NEG_Z, params.overhang_angle_deg, params.support_spacing_m);
    let path = print_path(&shell, support.support_volume_m3, &params.printer)?;
    Ok(PrintedModule { orientation, module: orientation.apply(module), shell_volume_m3: shell.volume(), shell, support, path })
}
