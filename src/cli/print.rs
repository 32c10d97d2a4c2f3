//! `swarmcast print`: print orientation and support material per module
//! mesh. (The formwork shell and its print path are not built yet; their
//! keys are null in the report.)

use anyhow::{Context, Result};
use clap::Args;
use serde::Serialize;
use std::path::PathBuf;
use std::process::ExitCode;
use swarmcast::mesh::io::{read_raw, write_stl, Unit};
use swarmcast::mesh::{prepare_element, HygieneParams};
use swarmcast::output::{write_atomically, OutputDir};
use swarmcast::print::{orient, PrintParams};

#[derive(Args)]
pub(crate) struct PrintArgs {
    /// Module meshes (.obj, .stl or .ply), one closed module each.
    #[arg(required = true)]
    modules: Vec<PathBuf>,
    /// Faces tilted further than this from vertical, facing down, need support, degrees.
    #[arg(long, default_value_t = 45.0)]
    overhang_angle: f64,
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
    oriented_mesh: String,
    /// Not built yet.
    shell_volume_m3: Option<f64>,
    print_path_m: Option<f64>,
    print_time_h: Option<f64>,
    shell_mesh: Option<String>,
}

#[derive(Serialize)]
struct Report {
    params: PrintParams,
    modules: Vec<ModuleReport>,
}

pub(crate) fn run(args: &PrintArgs) -> Result<ExitCode> {
    anyhow::ensure!((0.0..90.0).contains(&args.overhang_angle), "--overhang-angle must be between 0 and 90 degrees");
    let params = PrintParams { overhang_angle_deg: args.overhang_angle, ..Default::default() };
    // Read and check every file before writing anything.
    let mut meshes = Vec::new();
    for path in &args.modules {
        let raw = read_raw(path, args.unit)?;
        anyhow::ensure!(raw.len() == 1, "{}: holds {} elements; give one module per file", path.display(), raw.len());
        let element = prepare_element(&raw[0].name, raw[0].mesh.clone(), &HygieneParams::default()).map_err(|defects| swarmcast::Error::InvalidElements { path: path.clone(), elements: vec![defects] })?;
        meshes.push((path, element));
    }
    let out = OutputDir::create(&args.out)?;
    let dir = out.subdir("oriented")?;
    let mut modules = Vec::new();
    for (path, element) in &meshes {
        let o = orient(element.mesh(), &params).with_context(|| format!("{}: orientation", path.display()))?;
        let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "module".into());
        let name = format!("{stem}_oriented.stl");
        write_stl(&dir.join(&name), &o.apply(element.mesh()))?;
        let s = o.support;
        println!(
            "{}: overhang {:.4} m², support {:.5} m³ (contact {:.4} m²), height {:.3} m, rotated x {:.1}° y {:.1}° z {:.1}°",
            path.display(),
            s.overhang_area_m2,
            s.support_volume_m3,
            s.support_contact_area_m2,
            s.height_m,
            o.euler_zyx_deg()[0],
            o.euler_zyx_deg()[1],
            o.euler_zyx_deg()[2]
        );
        modules.push(ModuleReport {
            file: path.display().to_string(),
            rotation: o.rotation_rows(),
            translation: o.translation.to_array(),
            euler_xyz_deg: o.euler_zyx_deg(),
            overhang_area_m2: s.overhang_area_m2,
            support_volume_m3: s.support_volume_m3,
            support_contact_area_m2: s.support_contact_area_m2,
            print_height_m: s.height_m,
            oriented_mesh: format!("oriented/{name}"),
            shell_volume_m3: None,
            print_path_m: None,
            print_time_h: None,
            shell_mesh: None,
        });
    }
    let json = serde_json::to_string_pretty(&Report { params, modules })? + "\n";
    write_atomically(&out.path("report.json"), |w| w.write_all(json.as_bytes()))?;
    let target = out.commit()?;
    println!("wrote {} (formwork shells and print paths are not built yet)", target.display());
    Ok(ExitCode::SUCCESS)
}
