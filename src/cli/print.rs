//! `swarmcast print`: per module mesh, the printed formwork shell, its
//! orientation, supports, print path, time and material.

use super::options::{set, ConfigArgs};
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;
use swarmcast::app::commands::print_files;
use swarmcast::foundation::mesh::io::Unit;

#[derive(Args)]
pub(crate) struct PrintArgs {
    /// Module meshes (.obj, .stl or .ply), one closed module each.
    #[arg(required_unless_present = "print_config")]
    modules: Vec<PathBuf>,
    /// Faces tilted further than this from vertical, facing down, need
    /// support, degrees [print.overhang_angle_deg].
    #[arg(long)]
    overhang_angle: Option<f64>,
    /// Formwork wall thickness, millimetres [print.shell.wall_thickness_m].
    #[arg(long)]
    wall: Option<f64>,
    /// Extrusion width, millimetres [print.printer.extrusion_width_m].
    #[arg(long)]
    extrusion_width: Option<f64>,
    /// Layer height, millimetres [print.printer.layer_height_m].
    #[arg(long)]
    layer_height: Option<f64>,
    /// Perimeters along every contour [print.printer.walls].
    #[arg(long)]
    walls: Option<u32>,
    /// Length unit of the mesh files.
    #[arg(long, value_enum, default_value_t = Unit::M)]
    unit: Unit,
    /// Output folder (created; replaced only if swarmcast wrote it).
    #[arg(long, required_unless_present = "print_config")]
    out: Option<PathBuf>,
    #[command(flatten)]
    config: ConfigArgs,
}

pub(crate) fn run(args: &PrintArgs) -> Result<ExitCode> {
    let mm = |v: Option<f64>| v.map(|v| v / 1e3);
    let mut options = Vec::new();
    set(&mut options, "print.overhang_angle_deg", args.overhang_angle)?;
    set(&mut options, "print.shell.wall_thickness_m", mm(args.wall))?;
    set(&mut options, "print.printer.extrusion_width_m", mm(args.extrusion_width))?;
    set(&mut options, "print.printer.layer_height_m", mm(args.layer_height))?;
    set(&mut options, "print.printer.walls", args.walls)?;
    let Some(config) = args.config.load(options)? else { return Ok(ExitCode::SUCCESS) };
    let out = args.out.as_ref().expect("clap requires it");
    let (report, folder) = print_files(&args.modules, args.unit, &config, out)?;
    for m in &report.modules {
        let p = &m.print;
        let e = p.euler_xyz_deg;
        println!(
            "{}: shell {:.4} m³, overhang {:.4} m², support {:.5} m³, print path {:.1} m ({:.1} h, {:.2} kg), \
             height {:.3} m, rotated x {:.1}° y {:.1}° z {:.1}°",
            m.file,
            p.shell_volume_m3,
            p.overhang_area_m2,
            p.support_volume_m3,
            p.print_path_m,
            p.print_time_h,
            p.material_kg,
            p.print_height_m,
            e[0],
            e[1],
            e[2]
        );
    }
    let plates = &report.plates;
    println!(
        "{} build plates of {:.0} × {:.0} mm under print/plates/",
        plates.plates.len(),
        plates.bed_mm[0],
        plates.bed_mm[1]
    );
    for t in &plates.too_large {
        let z = t.size_mm;
        println!("{} does not fit the printer ({:.0} × {:.0} × {:.0} mm): on no plate", t.part, z[0], z[1], z[2]);
    }
    println!("wrote {}", folder.display());
    Ok(ExitCode::SUCCESS)
}
