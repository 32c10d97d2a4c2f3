//! `swarmcast analyse`: the deflection of one unsegmented element, built in
//! or imported, written as grids, a coloured surface and a summary.

use super::options::{ConfigArgs, DeflectionArgs, ElementArgs, VoxelArgs};
use anyhow::Result;
use clap::Args;
use std::process::ExitCode;
use swarmcast::app::commands::analyse_element;

#[derive(Args)]
pub(crate) struct AnalyseArgs {
    #[command(flatten)]
    target: ElementArgs,
    #[command(flatten)]
    deflection: DeflectionArgs,
    #[command(flatten)]
    voxel: VoxelArgs,
    #[command(flatten)]
    config: ConfigArgs,
}

pub(crate) fn run(args: &AnalyseArgs) -> Result<ExitCode> {
    let mut options = Vec::new();
    args.voxel.overrides(&mut options)?;
    args.deflection.overrides(args.target.name(), &mut options)?;
    let Some(config) = args.config.load(options)? else { return Ok(ExitCode::SUCCESS) };
    let (mesh, element, out) = args.target.given();
    let start = std::time::Instant::now();
    let done = analyse_element(mesh, args.target.unit, element, &config, out)?;
    let s = &done.summary;
    let at = s.max_at;
    print!(
        "{}: max deflection {:.3} mm at ({:.3}, {:.3}, {:.3}) m",
        s.element,
        1e3 * s.max_deflection_m,
        at[0],
        at[1],
        at[2]
    );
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
