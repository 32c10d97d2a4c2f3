//! `swarmcast print`: per module mesh, the printed formwork shell, its
//! orientation, supports, print path, time and material.

use anyhow::{Context, Result};
use clap::Args;
use serde::Serialize;
use std::path::PathBuf;
use std::process::ExitCode;
use swarmcast::foundation::mesh::io::{read_raw, write_stl, Unit};
use swarmcast::foundation::mesh::{prepare_element, HygieneParams};
use swarmcast::foundation::output::{write_atomically, OutputDir};
use swarmcast::stages::print::{print_module, PrintParams, PrinterParams, ShellParams};

#[derive(Args)]
pub(crate) struct PrintArgs {
    /// Module meshes (.obj, .stl or .ply), one closed module each.
    #[arg(required = true)]
    modules: Vec<PathBuf>,
    /// Faces tilted further than this from vertical, facing down, need support, degrees.
    #[arg(long, default_value_t = 45.0)]
    overhang_angle: f64,
    /// Formwork wall thickness, millimetres.
    #[arg(long, default_value_t = 3.0)]
    wall: f64,
    /// Extrusion width, millimetres.
    #[arg(long, default_value_t = 1.5)]
    extrusion_width: f64,
    /// Layer height, millimetres.
    #[arg(long, default_value_t = 0.6)]
    layer_height: f64,
    /// Perimeters along every contour.
    #[arg(long, default_value_t = 1)]
    walls: u32,
    /// Length unit of the mesh files.
    #[arg(long, value_enum, default_value_t = Unit::M)]
    unit: Unit,
    /// Output folder (created; replaced only if swarmcast wrote it).
    #[arg(long)]
    out: PathBuf,
}

#[derive(Serialize)]
struct ModuleReport {
    file: String,
    /// Module → print coordinates, rows.
    rotation: [[f64; 3]; 3],
    /// Applied after the rotation: puts the module on the plate.
    translation: [f64; 3],
    /// Rotations about x, then y, then z, degrees.
    euler_xyz_deg: [f64; 3],
    overhang_area_m2: f64,
    support_volume_m3: f64,
    support_contact_area_m2: f64,
    print_height_m: f64,
    /// The module on the plate, millimetres (for a slicer).
    oriented_mesh: String,
    shell_volume_m3: f64,
    layers: usize,
    wall_path_m: f64,
    support_path_m: f64,
    print_path_m: f64,
    print_time_h: f64,
    material_kg: f64,
    /// The opened formwork in print orientation, millimetres.
    shell_mesh: String,
}

#[derive(Serialize)]
struct Report {
    params: PrintParams,
    modules: Vec<ModuleReport>,
}

pub(crate) fn run(args: &PrintArgs) -> Result<ExitCode> {
    anyhow::ensure!((0.0..90.0).contains(&args.overhang_angle), "--overhang-angle must be between 0 and 90 degrees");
    for (v, what) in
        [(args.wall, "--wall"), (args.extrusion_width, "--extrusion-width"), (args.layer_height, "--layer-height")]
    {
        anyhow::ensure!(v > 0.0 && v.is_finite(), "{what} must be a positive length in millimetres");
    }
    anyhow::ensure!(args.walls >= 1, "--walls must be at least 1");
    let printer = PrinterParams {
        extrusion_width_m: args.extrusion_width / 1e3,
        layer_height_m: args.layer_height / 1e3,
        walls: args.walls,
        ..Default::default()
    };
    let shell = ShellParams { wall_thickness_m: args.wall / 1e3, ..Default::default() };
    let params = PrintParams { overhang_angle_deg: args.overhang_angle, shell, printer, ..Default::default() };
    // Read and check every file before writing anything.
    let mut meshes = Vec::new();
    for path in &args.modules {
        let raw = read_raw(path, args.unit)?;
        anyhow::ensure!(raw.len() == 1, "{}: holds {} elements; give one module per file", path.display(), raw.len());
        let element = prepare_element(&raw[0].name, raw[0].mesh.clone(), &HygieneParams::default())
            .map_err(|defects| swarmcast::Error::InvalidElements { path: path.clone(), elements: vec![defects] })?;
        meshes.push((path, element));
    }
    let out = OutputDir::create(&args.out)?;
    let dir = out.subdir("oriented")?;
    let mut modules = Vec::new();
    // Two modules from different folders may share a file name.
    let stems =
        super::file_names(meshes.iter().map(|(path, _)| path.file_stem().and_then(|s| s.to_str()).unwrap_or("module")));
    for ((path, element), stem) in meshes.iter().zip(stems) {
        let p = print_module(element.mesh(), &params).with_context(|| format!("{}: formwork", path.display()))?;
        let o = &p.orientation;
        let (module_name, shell_name) = (format!("{stem}_oriented_mm.stl"), format!("{stem}_shell_mm.stl"));
        write_stl(
            &dir.join(&module_name),
            &p.module.map_positions(|x| x * swarmcast::stages::print::PRINT_FILE_SCALE),
        )?;
        write_stl(&dir.join(&shell_name), &p.shell.map_positions(|x| x * swarmcast::stages::print::PRINT_FILE_SCALE))?;
        let (s, path_) = (p.support, p.path);
        let euler = o.euler_zyx_deg();
        println!(
            "{}: shell {:.4} m³, overhang {:.4} m², support {:.5} m³, print path {:.1} m ({:.1} h, {:.2} kg), height {:.3} m, rotated x {:.1}° y {:.1}° z {:.1}°",
            path.display(),
            p.shell_volume_m3,
            s.overhang_area_m2,
            s.support_volume_m3,
            path_.print_path_m,
            path_.print_time_h,
            path_.material_kg,
            s.height_m,
            euler[0],
            euler[1],
            euler[2]
        );
        modules.push(ModuleReport {
            file: path.display().to_string(),
            rotation: o.rotation_rows(),
            translation: o.translation.to_array(),
            euler_xyz_deg: euler,
            overhang_area_m2: s.overhang_area_m2,
            support_volume_m3: s.support_volume_m3,
            support_contact_area_m2: s.support_contact_area_m2,
            print_height_m: s.height_m,
            oriented_mesh: format!("oriented/{module_name}"),
            shell_volume_m3: p.shell_volume_m3,
            layers: path_.layers,
            wall_path_m: path_.wall_path_m,
            support_path_m: path_.support_path_m,
            print_path_m: path_.print_path_m,
            print_time_h: path_.print_time_h,
            material_kg: path_.material_kg,
            shell_mesh: format!("oriented/{shell_name}"),
        });
    }
    let json = serde_json::to_string_pretty(&Report { params, modules })? + "\n";
    write_atomically(&out.path("report.json"), |w| w.write_all(json.as_bytes()))?;
    let target = out.commit()?;
    println!("wrote {}", target.display());
    Ok(ExitCode::SUCCESS)
}
