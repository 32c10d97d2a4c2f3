//! `swarmcast cluster`: the random-line baseline modularization of one element.

use super::options::{set, ConfigArgs, CutArgs, DeflectionArgs, VoxelArgs};
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;
use swarmcast::app::commands::cluster_element;
use swarmcast::app::config::ModuleCount;
use swarmcast::foundation::mesh::io::Unit;

#[derive(Args)]
pub(crate) struct ClusterArgs {
    /// Building model (.obj, .stl or .ply).
    #[arg(required_unless_present = "print_config")]
    mesh: Option<PathBuf>,
    /// Name of the element to cut.
    #[arg(long, required_unless_present = "print_config")]
    element: Option<String>,
    /// Number of modules, or `auto` [modularize.modules].
    #[arg(long, value_parser = parse_modules)]
    modules: Option<ModuleCount>,
    /// Seed of the random lines [seed].
    #[arg(long)]
    seed: Option<u64>,
    #[command(flatten)]
    voxel: VoxelArgs,
    #[command(flatten)]
    cut: CutArgs,
    #[command(flatten)]
    deflection: DeflectionArgs,
    /// Length unit of the model file.
    #[arg(long, value_enum, default_value_t = Unit::M)]
    unit: Unit,
    /// Output folder (created; replaced only if swarmcast wrote it).
    #[arg(long, required_unless_present = "print_config")]
    out: Option<PathBuf>,
    #[command(flatten)]
    config: ConfigArgs,
}

/// A module count: a positive number or `auto`.
pub(crate) fn parse_modules(text: &str) -> std::result::Result<ModuleCount, String> {
    match text {
        "auto" => Ok(ModuleCount::Word(swarmcast::app::config::Auto::Auto)),
        k => k
            .parse()
            .ok()
            .filter(|&k: &usize| k >= 1)
            .map(ModuleCount::Count)
            .ok_or_else(|| format!("a positive number or `auto`, not `{k}`")),
    }
}

pub(crate) fn run(args: &ClusterArgs) -> Result<ExitCode> {
    let mut options = Vec::new();
    set(&mut options, "modularize.modules", args.modules);
    set(&mut options, "seed", args.seed);
    args.voxel.overrides(&mut options);
    args.cut.overrides(&mut options);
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
    let report = cluster_element(mesh, args.unit, element, &config, out)?;
    let modules = &report.modules;
    println!("{element}: {} voxels of {} m, {} modules", report.voxels, config.voxel.voxel_size, modules.len());
    println!("{:>4} {:>8} {:>11} {:>10} {:>6} neighbours", "id", "voxels", "volume m³", "area m²", "pieces");
    for m in modules {
        let n: Vec<String> = m.neighbours.iter().map(|n| format!("{} ({:.3} m²)", n.id, n.interface_area_m2)).collect();
        println!(
            "{:>4} {:>8} {:>11.5} {:>10.4} {:>6} {}",
            m.id,
            m.voxels,
            m.volume_m3,
            m.surface_area_m2,
            m.pieces,
            n.join(", ")
        );
    }
    let contacts: Vec<String> =
        modules.iter().filter(|m| m.self_contacts > 0).map(|m| format!("{} ({})", m.id, m.self_contacts)).collect();
    if !contacts.is_empty() {
        println!(
            "note: modules whose surface touches itself where single precision merges points (STL may show \
             non-manifold vertices there; the OBJ is exact): {}",
            contacts.join(", ")
        );
    }
    let e = &report.element;
    println!(
        "element {:.6} m³, modules {:.6} m³ (relative difference {:.1e}), largest overlap {:.1e} m³; wrote {}",
        e.volume_m3,
        e.modules_volume_sum_m3,
        (e.modules_volume_sum_m3 - e.volume_m3).abs() / e.volume_m3,
        e.max_overlap_m3,
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}
