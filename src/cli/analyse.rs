//! `swarmcast analyse`: the deflection of one unsegmented element, built in
//! or imported, written as grids, a coloured surface and a summary.

use super::options::{ConfigArgs, DeflectionArgs, VoxelArgs};
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;
use swarmcast::app::commands::analyse_element;
use swarmcast::foundation::mesh::io::Unit;

#[derive(Args)]
pub(crate) struct AnalyseArgs {
    /// Building model (.obj, .stl or .ply).
    #[arg(required_unless_present = "print_config")]
    mesh: Option<PathBuf>,
    /// Name of the element to analyse.
    #[arg(long, required_unless_present = "print_config")]
    element: Option<String>,
    #[command(flatten)]
    deflection: DeflectionArgs,
    #[command(flatten)]
    voxel: VoxelArgs,
    /// Length unit of the model file.
    #[arg(long, value_enum, default_value_t = Unit::M)]
    unit: Unit,
    /// Output folder (created; replaced only if swarmcast wrote it).
    #[arg(long, required_unless_present = "print_config")]
    out: Option<PathBuf>,
    #[command(flatten)]
    config: ConfigArgs,
}

pub(crate) fn run(args: &AnalyseArgs) -> Result<ExitCode> {
    let mut options = Vec::new();
    args.voxel.overrides(&mut options);
    args.deflection.overrides(args.element.as_deref(), &mut options);
    let config = args.config.load(options)?;
    if args.config.print_if_asked(&config) {
        return Ok(ExitCode::SUCCESS);
    }
    let (mesh, element, out) = (
        args.mesh.as_ref().expect("clap requires it"),
        args.element.as_ref().expect("clap requires it"),
        args.out.as_ref().expect("clap requires it"),
    );
    let start = std::time::Instant::now();
    let done = analyse_element(mesh, args.unit, element, &config, out)?;
    let s = &done.summary;
    let at = s.max_at;
    print!("{}: max deflection {:.3} mm at ({:.3}, {:.3}, {:.3}) m", s.element, 1e3 * s.max_deflection_m, at[0], at[1], at[2]);
    match (s.iterations, s.relative_residual, s.multigrid_levels) {
        (Some(i), Some(r), Some(l)) => println!("; {i} iterations, relative residual {r:.1e}, {l} multigrid levels"),
        _ => println!("; imported from {}", s.source),
    }
    println!(
        "{} voxels of {} m, {:.2} s; wrote {}",
        s.voxels,
        s.voxel_size_m,
        start.elapsed().as_secs_f64(),
        done.folder.display()
    );
    Ok(ExitCode::SUCCESS)
}
