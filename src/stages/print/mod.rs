//! Casting and printing a module's formwork: the cast orientation and
//! pour face, the shell, the support material and the print path.
//!
//! **Input → output:** a module mesh (closed, outward) and [`PrintParams`]
//! → cast candidates scored from the module alone (the pour face up: a
//! planar face of the module or a cut; support inside the cavity and
//! outside, walls, time) → [`closed_shell`] (offset by the wall thickness,
//! minus the module) placed for the best few ([`cast_in`]: floor on the
//! plate, [`opened`] over the pour face, supports of the formwork itself,
//! cavity and outside apart) → [`print_path`]: sliced contours × walls plus
//! support, time with allowances, material. [`print_module`] does it all,
//! keeps the best by the cast order among those whose formwork the build
//! volume holds, and splits its formwork into parts
//! that draw off the cast module ([`choose_parting`], [`demould`]: convex
//! cells with planar boundaries, flanges and bolt holes, each part printed
//! on its own), or says why it stays in one piece.
//!
//! Invariants: the shell is a closed 2-manifold whose inner surface is the
//! module's; estimates are sums in a fixed order, identical at any thread
//! count. [`orient`] is the support-first search of the formwork model
//! before the cast (kept as a reference). [`fast_estimate`] models the
//! cast from a module's voxels alone; [`lattice_estimate`], the former
//! voxel estimate, is what the agent loop steers by.

mod cast;
mod demould;
mod fast;
mod lattice;
mod orient;
mod parting;
mod path;
mod profile;
mod shell;
mod support;

pub use cast::{CastFigures, CastParams, PourFace, PourKind};
pub use demould::{demould, Demoulding, FormworkPart};
pub use fast::{fast_estimate, FastPrint};
pub use lattice::{lattice_estimate, LatticePrint};
pub use orient::{box_face_directions, candidate_directions, finalists, orient, Orientation};
pub use parting::{choose_parting, FormworkParams, Parting, PartsMode};
pub use path::{layer_paths, print_path, LayerPath, PrintPath, PrinterParams};
pub use profile::PrinterProfile;
pub use shell::{closed_shell, offset_solid, opened, ShellParams};
pub use support::{SupportColumn, SupportEstimate, SupportModel};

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
    /// The cast: pour face and print-time allowances.
    pub cast: CastParams,
    /// The formwork's parts: parting, draft, flanges and bolts.
    pub formwork: FormworkParams,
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
            cast: CastParams::default(),
            formwork: FormworkParams::default(),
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

/// How far beyond a formwork face a point is tested for lying in the
/// module, to tell the cavity's faces from the outside's, m.
pub const CAVITY_PROBE_M: f64 = 1e-5;

/// A module with its formwork, ready to cast and print.
pub struct PrintedModule {
    /// How the module and its formwork lie on the plate (cast orientation,
    /// pour face up).
    pub orientation: Orientation,
    /// The module in print coordinates.
    pub module: Mesh,
    /// The formwork, opened over the pour face, in print coordinates.
    pub shell: Mesh,
    /// Its volume, m³.
    pub shell_volume_m3: f64,
    /// Supports of the formwork, inside the cavity and outside together.
    pub support: SupportEstimate,
    /// The part of them inside the cavity.
    pub cavity_support: SupportEstimate,
    /// Pour face, supports, path and time of the cast orientation.
    pub figures: CastFigures,
    /// Its print path, time and material.
    pub path: PrintPath,
    /// Why this orientation won, with the runner-up's figures.
    pub orientation_reason: String,
    /// The best of the other orientations placed.
    pub runner_up: Option<CastFigures>,
    /// The formwork in parts that draw off the cast module (or why not).
    pub formwork: Option<Demoulding>,
    /// The module and the opened shell (not welded) placed by the same
    /// arithmetic, so that the shell's cavity is the module's surface
    /// exactly: what the parts are cut from.
    cavity: Mesh,
    unwelded_shell: Mesh,
    /// That arithmetic: module → print coordinates, then down by `floor`.
    map: DAffine3,
    floor: f64,
}

impl PrintedModule {
    /// A point of the module in print coordinates, as the shell was placed.
    fn place(&self, p: DVec3) -> DVec3 {
        self.map.transform_point3(p) - DVec3::new(0.0, 0.0, self.floor)
    }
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

/// Cast orientation, shell, opening, supports and print path of `module`.
///
/// The candidates are scored from the module alone ([`cast`]); the best few
/// (those the printer is tall enough for first) are then placed with the
/// formwork itself (offset, opened over the pour face, its supports inside
/// and outside, sliced), and the best of those by the same order, among
/// those whose formwork the build volume holds if any does, is printed.
/// The report keeps the runner-up.
pub fn print_module(module: &Mesh, params: &PrintParams) -> Result<PrintedModule> {
    let shell = &params.shell;
    let estimate = memory_estimate(module, params);
    let extent = module.bounds().map_or(0.0, |b| b.size().max_element());
    let voxel_fraction_at_least = shell.voxel_fraction * memory::excess(estimate).sqrt() * 1.01;
    memory::check("the formwork offset", estimate, extent, MemoryHint::CoarserOffset { voxel_fraction_at_least })?;
    // As a mesh: each thread builds its own Manifold solid from it.
    let closed = closed_shell(module, &params.shell)?.to_mesh()?;
    let mut candidates = cast::candidates(module, params)?;
    // Orientations whose formwork the printer is tall enough for first
    // (the order kept within each; the module's height and a wall above
    // and below it, a little more than the opened shell's): a module within
    // the size limit can still stand taller than the build volume on a
    // diagonal.
    let volume = params.printer.build_volume_m;
    let build_height = volume[2];
    candidates.sort_by_key(|c| {
        let (lo, hi) = module.positions.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            let h = p.dot(c.up);
            (lo.min(h), hi.max(h))
        });
        hi - lo + 2.0 * shell.wall_thickness_m > build_height
    });
    candidates.truncate(params.formwork_candidates.max(1));
    let placed: Vec<Result<PrintedModule>> =
        candidates.into_par_iter().map(|c| cast_in(module, &closed, c.up, params)).collect();
    let mut placed = placed.into_iter().collect::<Result<Vec<_>>>()?;
    // The best by the tolerant order among those whose formwork the build
    // volume holds (if any does), first found among equals.
    let fits = |p: &PrintedModule| p.shell.bounds().is_some_and(|b| (0..3).all(|a| b.size()[a] <= volume[a]));
    let mut best = 0;
    for i in 1..placed.len() {
        let better = placed[i].figures.beats(&placed[best].figures, 1e-3).is_some();
        if (fits(&placed[i]), better) > (fits(&placed[best]), false) {
            best = i;
        }
    }
    let mut chosen = placed.swap_remove(best);
    // The runner-up: the best of the rest.
    let runner_up = placed.iter().map(|p| p.figures).reduce(|a, b| if b.beats(&a, 1e-3).is_some() { b } else { a });
    chosen.orientation_reason = match runner_up {
        None => "the only candidate".into(),
        Some(r) => {
            let fit_won = fits(&chosen) && !placed.iter().all(fits);
            let why = chosen.figures.beats(&r, 1e-3).unwrap_or(if fit_won {
                "a formwork the printer holds"
            } else {
                "a tie, the first candidate"
            });
            format!(
                "{why}: {:.2} h, {:.0} m of walls, {:.0} m of support ({:.4} m³ in the cavity), {:.3} m high, against the runner-up's {:.2} h, {:.0} m, {:.0} m ({:.4} m³), {:.3} m",
                chosen.figures.print_time_h,
                chosen.figures.wall_path_m,
                chosen.figures.support_path_m,
                chosen.figures.cavity_support_m3,
                chosen.figures.height_m,
                r.print_time_h,
                r.wall_path_m,
                r.support_path_m,
                r.cavity_support_m3,
                r.height_m
            )
        }
    };
    chosen.runner_up = runner_up;
    chosen.formwork = Some(parts_of(module, &chosen, params)?);
    Ok(chosen)
}

/// The parts of `chosen`'s formwork ([`demould`]); the flanges' rim is the
/// module's offset, placed as the shell was.
fn parts_of(module: &Mesh, chosen: &PrintedModule, params: &PrintParams) -> Result<Demoulding> {
    let offset = |distance: f64| -> Result<Solid> {
        let s = &params.shell;
        // The rim needs no finer voxel than a quarter of the flange.
        let voxel = (s.wall_thickness_m * s.voxel_fraction).max(0.25 * params.formwork.flange_width_m);
        let rim = offset_solid(module, distance, voxel, s.adaptivity)?.to_mesh()?;
        Solid::from_mesh(&rim.map_positions(|p| chosen.place(p)), "flange rim")
    };
    demould(&chosen.cavity, &Solid::from_mesh(&chosen.unwelded_shell, "formwork shell")?, offset, params)
}

/// `shell` without the slivers its opening cut can leave beside it (pieces
/// under [`demould::SLIVER_M3`]: seen as two tetrahedra of 0.3 and 0.1 mm³
/// beside a shell module's formwork), so the printed shell is one piece.
fn without_slivers(shell: Solid) -> Result<Solid> {
    if shell.component_count()? <= 1 {
        return Ok(shell);
    }
    let mut kept: Option<Solid> = None;
    for piece in shell.components()?.into_iter().filter(|c| c.volume() >= demould::SLIVER_M3) {
        kept = Some(match kept {
            Some(k) => k.union(&piece, "formwork shell without slivers")?,
            None => piece,
        });
    }
    Ok(kept.unwrap_or(shell))
}

/// `module` cast with `up` up, its formwork `closed` placed with its floor
/// on the plate and opened over the pour face, with its supports and path.
pub fn cast_in(module: &Mesh, closed: &Mesh, up: DVec3, params: &PrintParams) -> Result<PrintedModule> {
    let (_, face) = cast::pour_triangles(module, up, params);
    let orientation = Orientation::new(module, -up, SupportEstimate::default());
    let placed = orientation.apply(module);
    let b = placed.bounds().expect("non-empty module");
    // On the plate under the formwork's floor.
    let lift = DVec3::new(0.0, 0.0, params.shell.wall_thickness_m) - DVec3::new(0.0, 0.0, b.min.z);
    let map = DAffine3 { matrix3: orientation.rotation, translation: orientation.translation + lift };
    let top = b.max.z + lift.z;
    // A face is opened just under its plane (the cap left is a film); a
    // cut at the opening depth.
    let (cut, slack) = match face {
        Some(_) => (top - 2.0 * cast::ON_PLANE, cast::ON_PLANE),
        None => (top - params.shell.opening_depth(), 0.05 * params.shell.opening_depth()),
    };
    let shell = without_slivers(opened(
        &Solid::from_mesh(&closed.map_positions(|p| map.transform_point3(p)), "formwork shell")?,
        cut,
        slack,
    )?)?
    .to_mesh()?;
    // The offset surface is within a voxel of the wall: put its lowest point on the plate exactly.
    let floor = shell.bounds().map_or(0.0, |s| s.min.z);
    let unwelded_shell = shell.map_positions(|p| p - DVec3::new(0.0, 0.0, floor));
    // In canonical order: the parts then do not depend on how the module's
    // vertices happened to be listed (read back from a file, say).
    let cavity_mesh = module.map_positions(|p| map.transform_point3(p) - DVec3::new(0.0, 0.0, floor)).canonical();
    // Written as STL in millimetres: vertices that file cannot tell apart
    // are merged here, so the file is as closed and manifold as the mesh.
    let shell = unwelded_shell.welded_to_single_precision(PRINT_FILE_SCALE).unwrap_or_else(|| unwelded_shell.clone());
    let orientation = Orientation { translation: map.translation - DVec3::new(0.0, 0.0, floor), ..orientation };
    let module_placed = orientation.apply(module);
    // The shell's faces on the cavity: just inside them (along their outward normal) is the module.
    let inside = crate::foundation::bvh::TriangleBvh::new(&module_placed);
    // The cavity's faces are the module's own (the difference keeps them), so a probe 10 µm off is enough.
    let probe = CAVITY_PROBE_M;
    let probes: Vec<DVec3> = (0..shell.triangles.len())
        .map(|t| {
            let [a, b, c] = shell.corners(t);
            (a + b + c) / 3.0 + shell.triangle_normal(t).normalize_or_zero() * probe
        })
        .collect();
    let cavity_face: Vec<bool> =
        inside.contains_all(&probes).into_iter().map(|c| c == crate::foundation::bvh::Containment::Inside).collect();
    let model = params.support_model(&shell);
    let (angle, spacing) = (params.overhang_angle_deg, params.support_spacing_m);
    let (outside, mut columns) = model.columns_where(DVec3::NEG_Z, angle, spacing, |t| !cavity_face[t]);
    let (cavity, cavity_columns) = model.columns_where(DVec3::NEG_Z, angle, spacing, |t| cavity_face[t]);
    columns.extend(cavity_columns);
    let support = SupportEstimate {
        overhang_area_m2: outside.overhang_area_m2 + cavity.overhang_area_m2,
        support_volume_m3: outside.support_volume_m3 + cavity.support_volume_m3,
        support_contact_area_m2: outside.support_contact_area_m2 + cavity.support_contact_area_m2,
        height_m: outside.height_m,
        ridge_length_m: outside.ridge_length_m + cavity.ridge_length_m,
    };
    let solid = Solid::from_mesh(&shell, "formwork shell")?;
    let path = print_path(&solid, &columns, &params.printer, &params.cast)?;
    let pour_z = shell.bounds().map_or(0.0, |s| s.max.z);
    let (area, cap) = cast::section_and_cap(&Solid::from_mesh(&module_placed, "module")?, pour_z)?;
    let tilt = face.map_or(0.0, |(_, n)| n.dot(up).clamp(-1.0, 1.0).acos().to_degrees());
    let figures = CastFigures {
        up: up.to_array(),
        pour_face: PourFace {
            kind: if face.is_some() { PourKind::ModuleFace } else { PourKind::Cut },
            area_m2: area,
            tilt_deg: tilt,
            height_m: pour_z,
            cap_volume_m3: cap,
        },
        cavity_support_m3: cavity.support_volume_m3,
        outside_support_m3: outside.support_volume_m3,
        wall_path_m: path.wall_path_m,
        support_path_m: path.support_path_m,
        print_time_h: path.print_time_h,
        material_kg: path.material_kg,
        height_m: support.height_m,
    };
    Ok(PrintedModule {
        orientation: Orientation { support, ..orientation },
        module: module_placed,
        shell_volume_m3: solid.volume(),
        shell,
        support,
        cavity_support: cavity,
        figures,
        path,
        orientation_reason: String::new(),
        runner_up: None,
        formwork: None,
        cavity: cavity_mesh,
        unwelded_shell,
        map,
        floor,
    })
}
