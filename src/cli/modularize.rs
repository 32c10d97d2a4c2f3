//! `swarmcast modularize`: agent-based modularization of one element, with
//! seeded variants run in parallel and the best one cut exactly.

use super::cluster::{write_kernel_outputs, CutArgs, DeflectionArgs};
use anyhow::{Context, Result};
use clap::Args;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::process::ExitCode;
use swarmcast::foundation::mesh::io::{load_model, Unit};
use swarmcast::foundation::mesh::HygieneParams;
use swarmcast::foundation::output::{write_atomically, OutputDir};
use swarmcast::stages::agents::{
    auto_modules, convergence_plot, evaluate, exact_figures, modularize_element, snapshot_png, voxelize_element,
    AgentParams, ExactFigures, StepMetrics, StopReason, VariantMetrics,
};
use swarmcast::stages::cluster::VoxelGraph;
use swarmcast::stages::cut::report::{measure, ElementReport, ModuleReport};
use swarmcast::stages::voxel::VoxelParams;

#[derive(Args)]
pub(crate) struct ModularizeArgs {
    /// Building model (.obj, .stl or .ply).
    #[arg(required_unless_present = "print_config")]
    mesh: Option<PathBuf>,
    /// Name of the element to cut.
    #[arg(long, required_unless_present = "print_config")]
    element: Option<String>,
    /// Number of modules, or `auto` (from the element's size and mass and the limits).
    #[arg(long, default_value = "auto")]
    modules: String,
    /// Seeded variants, run in parallel; the best is cut.
    #[arg(long, default_value_t = 4)]
    variants: usize,
    /// Seed of the first variant (variant v uses seed + v) [config: 1].
    #[arg(long)]
    seed: Option<u64>,
    /// Voxel size, metres.
    #[arg(long, default_value_t = 0.05)]
    voxel: f64,
    /// Most voxels allowed.
    #[arg(long, default_value_t = 8_000_000)]
    max_voxels: usize,
    /// Longest module side, metres (the printer's build volume) [config: 1.5].
    #[arg(long)]
    max_dimension: Option<f64>,
    /// Heaviest module, kg (the crane) [config: 2000].
    #[arg(long)]
    max_mass: Option<f64>,
    /// Lightest module, kg [config: 100].
    #[arg(long)]
    min_mass: Option<f64>,
    /// Most simulation steps [config: 300].
    #[arg(long)]
    max_steps: Option<usize>,
    /// TOML file with an [agents] table (limits, steering weights, rest
    /// test, printer of the fast estimate); `--print-config` shows the
    /// defaults. Options given on the command line win.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Also draw the clusters and agents every this many steps (and at the
    /// start and the end) into snapshots/step_<n>.png.
    #[arg(long, default_value_t = 0)]
    snapshots: usize,
    /// Print the default [agents] configuration and exit.
    #[arg(long)]
    print_config: bool,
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
}

/// The configuration file's shape (the [agents] table of swarmcast.toml).
#[derive(Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct ConfigFile {
    #[serde(default)]
    agents: AgentParams,
}

/// A module in the report: the kernel's measures plus the agents' figures.
#[derive(Serialize)]
struct Module<'a> {
    #[serde(flatten)]
    kernel: &'a ModuleReport,
    #[serde(flatten)]
    exact: ExactFigures,
    /// Fast voxel estimate of the formwork's print path, m.
    print_path_m: f64,
}

#[derive(Serialize)]
struct RunReport {
    converged: bool,
    steps: usize,
    settled_step: usize,
    stop_reason: StopReason,
    seed: u64,
}

#[derive(Serialize)]
struct Report<'a> {
    element: &'a ElementReport,
    params: AgentParams,
    voxel_frame: swarmcast::foundation::grid::GridFrame,
    voxels: usize,
    run: RunReport,
    all_within_limits: bool,
    modules: Vec<Module<'a>>,
}

#[derive(Serialize)]
struct Variants<'a> {
    best: usize,
    variants: &'a [VariantMetrics],
    pareto_front: Vec<u64>,
    steps_of_best: &'a [StepMetrics],
}

pub(crate) fn run(args: &ModularizeArgs) -> Result<ExitCode> {
    if args.print_config {
        print!("{}", toml::to_string_pretty(&ConfigFile::default())?);
        return Ok(ExitCode::SUCCESS);
    }
    anyhow::ensure!(args.voxel > 0.0 && args.voxel.is_finite(), "--voxel must be a positive length in metres");
    anyhow::ensure!(args.variants >= 1, "--variants must be at least 1");
    let mut params = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path).with_context(|| format!("{}: cannot read", path.display()))?;
            toml::from_str::<ConfigFile>(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?.agents
        }
        None => AgentParams::default(),
    };
    let limits = &mut params.limits;
    limits.max_dimension_m = args.max_dimension.unwrap_or(limits.max_dimension_m);
    limits.max_mass_kg = args.max_mass.unwrap_or(limits.max_mass_kg);
    limits.min_mass_kg = args.min_mass.unwrap_or(limits.min_mass_kg);
    params.seed = args.seed.unwrap_or(params.seed);
    params.max_steps = args.max_steps.unwrap_or(params.max_steps);
    if args.snapshots > 0 {
        params.snapshot_every = args.snapshots;
    }
    let limits = params.limits;
    anyhow::ensure!(
        limits.max_dimension_m > 0.0
            && limits.max_mass_kg > 0.0
            && limits.min_mass_kg >= 0.0
            && limits.min_mass_kg < limits.max_mass_kg,
        "limits: the largest dimension and mass must be positive and the smallest mass between 0 and the largest"
    );
    let (mesh, wanted, out_dir) = (
        args.mesh.as_ref().expect("clap requires it"),
        args.element.as_ref().expect("clap requires it"),
        args.out.as_ref().expect("clap requires it"),
    );
    let model = load_model(mesh, args.unit, &HygieneParams::default())?;
    let element = model.element(wanted)?;
    let voxels =
        voxelize_element(element.mesh(), &VoxelParams { voxel_size: args.voxel, max_voxels: args.max_voxels })?;
    params.modules = match args.modules.as_str() {
        "auto" => auto_modules(&voxels, &limits, params.density_kg_m3),
        k => k
            .parse()
            .ok()
            .filter(|&k: &usize| k >= 1)
            .ok_or_else(|| anyhow::anyhow!("--modules must be a positive number or `auto`, not `{k}`"))?,
    };
    let cut = args.cut.params()?;
    let deflection = args.deflection.field(&voxels, element.name())?;
    let done = modularize_element(
        element.mesh(),
        voxels,
        deflection.as_ref().map(|f| f.mapped.as_slice()),
        &params,
        args.variants,
        &cut,
        element.name(),
    )?;
    let clustered = &done.clustered;
    let (mut kernel, element_report) = measure(element.name(), element.mesh().signed_volume(), clustered)?;
    if let Some(f) = &deflection {
        swarmcast::stages::cut::report::add_deflection_means(&mut kernel, clustered, &f.mapped);
    }
    let exact = exact_figures(clustered, params.density_kg_m3, &limits)?;
    let graph = VoxelGraph::new(&clustered.voxels.coords, clustered.voxels.dims);
    let fast = evaluate(
        &graph,
        &clustered.voxels.frame,
        &clustered.labels,
        params.modules,
        None,
        params.density_kg_m3,
        &params.printer,
    );
    let modules: Vec<Module> = kernel
        .iter()
        .zip(&exact)
        .zip(&fast)
        .map(|((k, &e), f)| Module { kernel: k, exact: e, print_path_m: f.print_path_m })
        .collect();
    let all_within = exact.iter().all(|e| e.within_limits);

    let out = OutputDir::create(out_dir)?;
    write_kernel_outputs(out.staging(), clustered, deflection.as_ref())?;
    convergence_plot(&out.path("convergence.png"), &done.run, element.name())?;
    if !done.run.snapshots.is_empty() {
        let dir = out.subdir("snapshots")?;
        for (step, labels) in &done.run.snapshots {
            let title = format!("{}: step {step}", element.name());
            snapshot_png(
                &dir.join(format!("step_{step:04}.png")),
                &clustered.voxels,
                labels,
                &done.run.trajectory[*step],
                &done.run.pairs,
                &title,
            )?;
        }
    }
    let run = &done.run;
    let report = Report {
        element: &element_report,
        params,
        voxel_frame: clustered.voxels.frame,
        voxels: clustered.voxels.coords.len(),
        run: RunReport {
            converged: run.converged,
            steps: run.steps.len(),
            settled_step: run.settled_step,
            stop_reason: run.stop_reason,
            seed: done.variants[done.best].seed,
        },
        all_within_limits: all_within,
        modules,
    };
    let json = serde_json::to_string_pretty(&report)? + "\n";
    write_atomically(&out.path("report.json"), |w| w.write_all(json.as_bytes()))?;
    let variants = Variants {
        best: done.best,
        variants: &done.variants,
        pareto_front: done.variants.iter().filter(|v| v.pareto).map(|v| v.seed).collect(),
        steps_of_best: &run.steps,
    };
    let json = serde_json::to_string_pretty(&variants)? + "\n";
    write_atomically(&out.path("variants.json"), |w| w.write_all(json.as_bytes()))?;
    let target = out.commit()?;

    let verdict = if run.converged {
        format!("settled at step {}", run.settled_step)
    } else {
        format!("stopped at the step limit ({})", run.steps.len())
    };
    println!(
        "{}: {} voxels, {} modules, best of {} variants (seed {}) {verdict}",
        element.name(),
        report.voxels,
        report.modules.len(),
        done.variants.len(),
        report.run.seed
    );
    println!("{:>4} {:>9} {:>8} {:>11} {:>8}", "id", "mass kg", "dim m", "path m", "limits");
    for m in &report.modules {
        println!(
            "{:>4} {:>9.0} {:>8.2} {:>11.0} {:>8}",
            m.kernel.id,
            m.exact.mass_kg,
            m.exact.dimension_m,
            m.print_path_m,
            if m.exact.within_limits { "ok" } else { "OUTSIDE" }
        );
    }
    let e = &element_report;
    println!(
        "element {:.6} m³, modules {:.6} m³, largest overlap {:.1e} m³; wrote {}",
        e.volume_m3,
        e.modules_volume_sum_m3,
        e.max_overlap_m3,
        target.display()
    );
    // Exit 3: written, but a module is outside its limits or the run did not settle.
    Ok(if all_within && run.converged { ExitCode::SUCCESS } else { ExitCode::from(3) })
}
