//! `swarmcast modularize`: agent-based modularization of one element, with
//! seeded variants run in parallel and the best one cut exactly — the
//! pipeline of `run` up to the print model.

use super::cluster::parse_modules;
use super::options::{set, ConfigArgs, ElementArgs, ModulesArgs};
use anyhow::Result;
use clap::Args;
use std::process::ExitCode;
use swarmcast::app::commands::modularize_file_element;
use swarmcast::app::config::ModuleCount;

#[derive(Args)]
pub(crate) struct ModularizeArgs {
    #[command(flatten)]
    target: ElementArgs,
    /// Number of modules, or `auto` (from the element's size and mass and
    /// the limits) [modularize.modules].
    #[arg(long, value_parser = parse_modules)]
    modules: Option<ModuleCount>,
    /// Seeded variants, run in parallel; the best is cut [modularize.variants].
    #[arg(long)]
    variants: Option<usize>,
    /// Seed of the first variant (variant v uses seed + v) [seed].
    #[arg(long)]
    seed: Option<u64>,
    /// Longest module side, metres (the printer's build volume) [agents.limits.max_dimension_m].
    #[arg(long)]
    max_dimension: Option<f64>,
    /// Heaviest module, kg (the crane) [agents.limits.max_mass_kg].
    #[arg(long)]
    max_mass: Option<f64>,
    /// Lightest module, kg [agents.limits.min_mass_kg].
    #[arg(long)]
    min_mass: Option<f64>,
    /// Most simulation steps [agents.max_steps].
    #[arg(long)]
    max_steps: Option<usize>,
    /// Also draw the clusters and agents every this many steps (and at the
    /// start and the end) into snapshots/step_<n>.png [agents.snapshot_every].
    #[arg(long)]
    snapshots: Option<usize>,
    #[command(flatten)]
    stages: ModulesArgs,
    #[command(flatten)]
    config: ConfigArgs,
}

pub(crate) fn run(args: &ModularizeArgs) -> Result<ExitCode> {
    let mut options = Vec::new();
    set(&mut options, "modularize.modules", args.modules)?;
    set(&mut options, "modularize.variants", args.variants)?;
    set(&mut options, "seed", args.seed)?;
    set(&mut options, "agents.limits.max_dimension_m", args.max_dimension)?;
    set(&mut options, "agents.limits.max_mass_kg", args.max_mass)?;
    set(&mut options, "agents.limits.min_mass_kg", args.min_mass)?;
    set(&mut options, "agents.max_steps", args.max_steps)?;
    set(&mut options, "agents.snapshot_every", args.snapshots)?;
    args.stages.overrides(args.target.name(), &mut options)?;
    let Some(config) = args.config.load(options)? else { return Ok(ExitCode::SUCCESS) };
    let (mesh, element, out) = args.target.given();
    let done = modularize_file_element(mesh, args.target.unit, element, &config, out)?;
    let (report, e) = (&done.report, &done.element);
    let run = &report.run;
    let verdict = if run.converged {
        format!("settled at step {}", run.settled_step)
    } else {
        format!("stopped at the step limit ({})", run.steps)
    };
    println!(
        "{}: {} voxels, {} modules, best of {} variants (seed {}) {verdict}",
        report.name,
        run.voxels,
        report.modules.len(),
        run.variants,
        run.seed
    );
    println!("{:>4} {:>9} {:>8} {:>8}", "id", "mass kg", "dim m", "limits");
    for m in &report.modules {
        let f = &m.figures;
        let verdict = if f.within_limits { "ok" } else { "OUTSIDE" };
        println!("{:>4} {:>9.0} {:>8.2} {:>8}", m.id, f.mass_kg, f.dimensions_m[0], verdict);
    }
    let p = &e.partition;
    println!(
        "element {:.6} m³, modules {:.6} m³, largest overlap {:.1e} m³; wrote {}",
        p.volume_m3,
        p.modules_volume_sum_m3,
        p.max_overlap_m3,
        done.folder.display()
    );
    // Exit 3: written, but a module is outside its limits, the partition is
    // not exact or the run did not settle.
    Ok(if report.all_good() { ExitCode::SUCCESS } else { ExitCode::from(3) })
}
