//! `swarmcast cluster`: the random-line baseline modularization of one element.

use super::options::{set, ConfigArgs, ElementArgs, ModulesArgs};
use anyhow::Result;
use clap::Args;
use std::process::ExitCode;
use swarmcast::app::commands::cluster_element;
use swarmcast::app::config::ModuleCount;

#[derive(Args)]
pub(crate) struct ClusterArgs {
    #[command(flatten)]
    target: ElementArgs,
    /// Number of modules, or `auto` [modularize.modules].
    #[arg(long, value_parser = parse_modules)]
    modules: Option<ModuleCount>,
    /// Seed of the random lines [seed].
    #[arg(long)]
    seed: Option<u64>,
    #[command(flatten)]
    stages: ModulesArgs,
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
    set(&mut options, "modularize.modules", args.modules)?;
    set(&mut options, "seed", args.seed)?;
    args.stages.overrides(args.target.name(), &mut options)?;
    let Some(config) = args.config.load(options)? else { return Ok(ExitCode::SUCCESS) };
    let (mesh, element, out) = args.target.given();
    let report = cluster_element(mesh, args.target.unit, element, &config, out)?;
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
