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
pub use orient::{box_face_directions, finalists, orient, Orientation};
pub use path::{print_path, PrintPath, PrinterParams};
pub use shell::{closed_shell, opened, ShellParams};
pub use support::{SupportEstimate, SupportModel};

use crate::foundation::error::{MemoryHint, Result};
use crate::foundation::memory;
use crate::foundation::mesh::Mesh;
use crate::foundation::solid::Solid;
use glam::{DAffine3, DVec3};
use rayon::prelude::*;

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
    /// Best orientations of the module whose opened formwork is scored; the
    /// formwork's best is printed.
    pub formwork_candidates: usize,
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
            formwork_candidates: 4,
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

/// The print files (oriented module, formwork) store millimetres, in
/// single precision (STL), as slicers expect.
pub const PRINT_FILE_SCALE: f64 = 1e3;

/// A module with its formwork, ready to print.
pub struct PrintedModule {
    /// How the module and its formwork lie on the plate.
    pub orientation: Orientation,
    /// The module in print coordinates.
    pub module: Mesh,
    /// The opened formwork in print coordinates.
    pub shell: Mesh,
    /// Its volume, m³.
    pub shell_volume_m3: f64,
    /// Supports of the opened formwork.
    pub support: SupportEstimate,
    /// Its print path, time and material.
    pub path: PrintPath,
}

/// Peak bytes of the print model of `module`: the formwork offset's
/// narrow-band level set and its meshing (about 16 B × band width + 470 B
/// per surface voxel at the offset voxel), the Manifold difference with the
/// module, and each formwork placement tried (at once, about 1 kB per
/// shell triangle: solid, opening, supports' BVH). Merged flat polygons
/// (adaptivity > 0) leave about a seventh of the shell's triangles.
pub fn memory_estimate(module: &Mesh, params: &PrintParams) -> f64 {
    let s = &params.shell;
    let h = s.wall_thickness_m * s.voxel_fraction;
    if !(h > 0.0 && h.is_finite()) {
        return 0.0; // the shell refuses such settings itself, naming them
    }
    let band = (s.wall_thickness_m / h).ceil() + 3.0;
    let surface_voxels = module.surface_area() / (h * h);
    let shell_triangles = 2.0 * surface_voxels * if s.adaptivity > 0.0 { 0.15 } else { 1.0 };
    // As many as are asked for, whatever the threads: the verdict must not
    // depend on the thread count.
    let parallel = params.formwork_candidates.max(1) as f64;
    (16.0 * band + 470.0) * surface_voxels
        + 550.0 * (shell_triangles + module.triangles.len() as f64)
        + 1000.0 * parallel * shell_triangles
}

/// Shell, orientation, opening, supports and print path of `module`.
///
/// The orientation is searched on the module (the formwork's outside
/// follows the module's overhangs; searched on the closed formwork, the cap
/// over the module's top, which the opening removes, would count as a
/// ceiling to support); the best few of the search's finalists are then
/// scored on the opened formwork itself, cavity ceilings included, and the
/// best of those is printed.
pub fn print_module(module: &Mesh, params: &PrintParams) -> Result<PrintedModule> {
    let shell = &params.shell;
    let estimate = memory_estimate(module, params);
    let extent = module.bounds().map_or(0.0, |b| b.size().max_element());
    let voxel_fraction_at_least = shell.voxel_fraction * memory::excess(estimate).sqrt() * 1.01;
    memory::check("the formwork offset", estimate, extent, MemoryHint::CoarserOffset { voxel_fraction_at_least })?;
    // As a mesh: each thread builds its own Manifold solid from it.
    let closed = closed_shell(module, &params.shell)?.to_mesh()?;
    let mut finalists = orient::finalists(module, params)?;
    // Sorted, a direction found twice (refined onto a box face) is adjacent to itself.
    finalists.sort_by(|(_, a), (_, b)| {
        a.support_volume_m3
            .total_cmp(&b.support_volume_m3)
            .then(a.overhang_area_m2.total_cmp(&b.overhang_area_m2))
            .then(a.height_m.total_cmp(&b.height_m))
    });
    finalists.dedup_by(|a, b| a.0.distance(b.0) < 1e-9);
    finalists.truncate(params.formwork_candidates.max(1));
    let placed: Vec<Result<(Orientation, Mesh, SupportEstimate)>> = finalists
        .into_par_iter()
        .map(|(down, support)| place_formwork(module, &closed, Orientation::new(module, down, support), params))
        .collect();
    let mut best: Option<(Orientation, Mesh, SupportEstimate)> = None;
    for p in placed {
        let p = p?;
        if best.as_ref().is_none_or(|b| orient::better(&p.2, &b.2, 1e-3)) {
            best = Some(p);
        }
    }
    let (orientation, shell, support) = best.expect("the search has finalists");
    let solid = Solid::from_mesh(&shell, "formwork shell")?;
    let path = print_path(&solid, support.support_volume_m3, &params.printer)?;
    Ok(PrintedModule {
        orientation,
        module: orientation.apply(module),
        shell_volume_m3: solid.volume(),
        shell,
        support,
        path,
    })
}

/// The formwork `closed` of `module` placed in `orientation` with its floor
/// on the plate, opened, and its supports.
fn place_formwork(
    module: &Mesh,
    closed: &Mesh,
    orientation: Orientation,
    params: &PrintParams,
) -> Result<(Orientation, Mesh, SupportEstimate)> {
    let placed = orientation.apply(module);
    let b = placed.bounds().expect("non-empty module");
    // On the plate under the formwork's floor.
    let lift = DVec3::new(0.0, 0.0, params.shell.wall_thickness_m) - DVec3::new(0.0, 0.0, b.min.z);
    let map = DAffine3 { matrix3: orientation.rotation, translation: orientation.translation + lift };
    let shell = opened(
        &Solid::from_mesh(&closed.map_positions(|p| map.transform_point3(p)), "formwork shell")?,
        b.max.z + lift.z,
        &params.shell,
    )?
    .to_mesh()?;
    // The offset surface is within a voxel of the wall: put its lowest point on the plate exactly.
    let floor = shell.bounds().map_or(0.0, |s| s.min.z);
    let shell = shell.map_positions(|p| p - DVec3::new(0.0, 0.0, floor));
    // Written as STL in millimetres: vertices that file cannot tell apart
    // are merged here, so the file is as closed and manifold as the mesh.
    let shell = shell.welded_to_single_precision(PRINT_FILE_SCALE).unwrap_or(shell);
    let orientation = Orientation { translation: map.translation - DVec3::new(0.0, 0.0, floor), ..orientation };
    let support =
        params.support_model(&shell).estimate(DVec3::NEG_Z, params.overhang_angle_deg, params.support_spacing_m);
    Ok((orientation, shell, support))
}
