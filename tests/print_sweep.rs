//! The print sweep: generated elements that no parameter was tuned on,
//! cut by `cluster` and `modularize`, their modules printed at two scales
//! (desktop and large-format) and sliced by PrusaSlicer with the same
//! settings. `examples/print_sweep.rs` (`scripts/print-sweep`) runs the
//! whole sweep and includes this file by path; the test runs a small one
//! and holds it to the same bounds.
#![allow(dead_code)]

use crate::slicer;
use std::collections::HashSet;
use std::fmt::Write as _;
use std::path::Path;
use swarmcast::app::config::{Config, DeflectionSource};
use swarmcast::app::pipeline::modularize_element;
use swarmcast::foundation::grid::GridFrame;
use swarmcast::foundation::mesh::Mesh;
use swarmcast::foundation::solid::Solid;
use swarmcast::stages::cut::{random_line_modules, BaselineParams, CutElement};
use swarmcast::stages::print::{fast_estimate, layer_paths, print_module, PrintParams, PrinterProfile, ShellParams};

/// The wall path's bound against the slicer's perimeters.
pub const WALL_BOUND: f64 = 0.03;
/// The whole path's bound against the slicer's extruding path.
pub const TOTAL_BOUND: f64 = 0.05;
/// What the whole path is held to at large format, where the support model
/// is known to run short (see the test).
pub const LARGE_FORMAT_TOTAL_BOUND: f64 = 0.15;

/// A printer and the size modules are printed at.
pub struct Scale {
    pub name: &'static str,
    /// Longest side the module is scaled to, metres.
    pub longest_m: f64,
    /// Whether smaller modules are scaled up to it too.
    pub scale_up: bool,
    pub params: PrintParams,
}

/// The print model's defaults with `profile`'s printer and formwork wall
/// (the shell's other settings as `swarmcast print`'s, not `run`'s).
pub fn profile_params(profile: PrinterProfile) -> PrintParams {
    let shell = ShellParams { wall_thickness_m: profile.wall_thickness_m(), ..Default::default() };
    PrintParams { printer: profile.printer(), shell, ..Default::default() }
}

/// Desktop (modules scaled to 120 mm) with the `desktop-fdm` profile and
/// large-format (full size up to 0.5 m) with `large-format-filament`, the
/// print model's defaults.
pub fn scales() -> Vec<Scale> {
    let desktop =
        Scale { name: "desktop", longest_m: 0.12, scale_up: true, params: profile_params(PrinterProfile::DesktopFdm) };
    // The print model's own defaults.
    let large = Scale {
        name: "large",
        longest_m: 0.5,
        scale_up: false,
        params: profile_params(PrinterProfile::LargeFormatFilament),
    };
    vec![desktop, large]
}

/// One module printed at one scale, ours against the slicer's.
pub struct Row {
    pub label: String,
    pub scale: &'static str,
    pub layers: usize,
    pub walls: f64,
    pub slicer_walls: f64,
    pub support: f64,
    pub slicer_support: f64,
    pub slicer_other: f64,
    pub total: f64,
    pub slicer_total: f64,
    pub fast_walls: Option<f64>,
    pub fast_total: Option<f64>,
}

impl Row {
    pub fn wall_error(&self) -> f64 {
        self.walls / self.slicer_walls - 1.0
    }
    pub fn total_error(&self) -> f64 {
        self.total / self.slicer_total - 1.0
    }
}

/// `mesh` cut as `swarmcast cluster` or `swarmcast modularize` (the
/// agents, one variant, no deflection field) would with the default
/// configuration (`auto` modules).
pub fn cut(mesh: &Mesh, name: &str, cutter: &str, seed: u64) -> swarmcast::Result<CutElement> {
    let mut config = Config { seed, ..Config::default() };
    if cutter == "cluster" {
        let voxels = swarmcast::stages::voxel::voxelize_element(mesh, &config.voxel)?;
        let modules = swarmcast::app::commands::module_count(&config, &voxels);
        let baseline = BaselineParams { modules, seed, voxel: config.voxel, cut: config.cut };
        return random_line_modules(mesh, name, &baseline);
    }
    config.deflection.source = DeflectionSource::None;
    config.modularize.variants = 1;
    Ok(modularize_element(mesh, &config, &Default::default(), name)?.clustered)
}

/// Module `i` of `cut` printed at `scale`; its shell sliced by PrusaSlicer.
pub fn measure(
    module: &Mesh,
    cut: &CutElement,
    i: usize,
    material: &HashSet<glam::IVec3>,
    scale: &Scale,
    stem: &Path,
) -> Result<Row, Box<dyn std::error::Error>> {
    let b = module.bounds().ok_or("empty module")?;
    let factor = scale.longest_m / b.size().max_element();
    let factor = if scale.scale_up { factor } else { factor.min(1.0) };
    let placed = module.map_positions(|p| (p - b.min) * factor);
    let params = &scale.params;
    let printed = print_module(&placed, params)?;
    let stl = stem.with_extension("stl");
    swarmcast::foundation::mesh::io::write_stl(&stl, &printed.shell.map_positions(|p| p * 1000.0))?;
    let sliced = slicer::prusa_slicer(&stl, &params.printer, params.overhang_angle_deg)?;
    // Ours and the slicer's per layer, for finding where they part.
    let (_, columns) = params.support_model(&printed.shell).columns_where(
        glam::DVec3::NEG_Z,
        params.overhang_angle_deg,
        params.support_spacing_m,
        |_| true,
    );
    let ours = layer_paths(&Solid::from_mesh(&printed.shell, "shell")?, &columns, &params.printer)?;
    let mut table =
        String::from("layer\tz_mm\tours_walls_m\tslicer_perimeters_m\tours_support_m\tslicer_support_m\tcontours\n");
    let bins = sliced.binned(params.printer.layer_height_m, ours.len());
    for (k, s) in bins.iter().enumerate() {
        let l = ours.get(k).copied().unwrap_or_default();
        writeln!(
            table,
            "{k}\t{:.3}\t{:.5}\t{:.5}\t{:.5}\t{:.5}\t{}",
            l.z_m * 1000.0,
            l.contour_length_m * params.printer.walls as f64,
            s.perimeters_m,
            l.support_m,
            s.support_m,
            l.contours,
        )?;
    }
    std::fs::write(stem.with_extension("layers.tsv"), table)?;
    let voxels: Vec<glam::IVec3> =
        cut.voxels.coords.iter().zip(&cut.labels).filter(|(_, &l)| l == i as i32).map(|(v, _)| *v).collect();
    let frame = GridFrame { voxel_size: cut.voxels.frame.voxel_size * factor, ..cut.voxels.frame };
    let fast = fast_estimate(&voxels, &frame, params, &|v| material.contains(&v));
    Ok(Row {
        label: String::new(),
        scale: scale.name,
        layers: printed.path.layers,
        walls: printed.path.wall_path_m,
        slicer_walls: sliced.perimeters_m(),
        support: printed.path.support_path_m,
        slicer_support: sliced.support_m(),
        slicer_other: sliced.other_m(),
        total: printed.path.print_path_m,
        slicer_total: sliced.total_m(),
        fast_walls: fast.map(|f| f.wall_path_m / printed.path.wall_path_m - 1.0),
        fast_total: fast.map(|f| f.print_path_m / printed.path.print_path_m - 1.0),
    })
}

/// Every module of `elements` (the first `per_cutter` of each cut) at
/// every scale: `row` is told of each as it is measured, `failed` of what
/// could not be.
pub fn sweep(
    elements: &[(String, Mesh)],
    seed: u64,
    per_cutter: usize,
    scales: &[Scale],
    out: &Path,
    mut row: impl FnMut(Row),
    mut failed: impl FnMut(String),
) {
    for (name, mesh) in elements {
        for cutter in ["cluster", "modularize"] {
            let cut = match cut(mesh, name, cutter, seed) {
                Ok(c) => c,
                Err(e) => {
                    failed(format!("{name} {cutter}: not cut: {e}"));
                    continue;
                }
            };
            let material: HashSet<glam::IVec3> = cut.voxels.coords.iter().copied().collect();
            for (i, solid) in cut.modules.solids.iter().enumerate().take(per_cutter) {
                let module = match solid.to_mesh() {
                    Ok(m) => m,
                    Err(e) => {
                        failed(format!("{name} {cutter} {i}: {e}"));
                        continue;
                    }
                };
                for scale in scales {
                    let label = format!("{name}\t{cutter}\t{i}");
                    let stem = format!("{name}_{cutter}_{i}_{}", scale.name);
                    match measure(&module, &cut, i, &material, scale, &out.join(&stem)) {
                        Ok(r) => row(Row { label, ..r }),
                        Err(e) => failed(format!("{label} {}: {e}", scale.name)),
                    }
                }
            }
        }
    }
}
