//! `swarmcast plan` (how a model's elements are shared out among shards)
//! and `swarmcast merge` (shard folders into the folder one run writes).
//! Exit codes of `merge` are those of `run`; a merge of folders that are
//! not one run's shards is refused with exit code 1, nothing written.

use super::options::ConfigArgs;
use super::run::{exit_code, summary};
use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;
use swarmcast::app::merge::merge_shards;
use swarmcast::app::model::{classify_input, ModelInput};
use swarmcast::foundation::mesh::io::{Format, Unit};

#[derive(Args)]
pub(crate) struct PlanArgs {
    /// Building model (.obj, .stl, .ply or .ifc), as given to `run`.
    model: PathBuf,
    /// Shards to share the elements among.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    shards: u32,
    /// Length unit of the model file.
    #[arg(long, value_enum, default_value_t = Unit::M)]
    unit: Unit,
    /// Print the plan as JSON.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    config: ConfigArgs,
}

#[derive(Args)]
pub(crate) struct MergeArgs {
    /// The shard folders (`run --shard I/N --out …`), every shard once.
    #[arg(required = true)]
    shards: Vec<PathBuf>,
    /// Output folder (created; replaced only if swarmcast wrote it).
    #[arg(long)]
    out: PathBuf,
    /// No summary; errors only.
    #[arg(long)]
    quiet: bool,
}

pub(crate) fn plan(args: &PlanArgs) -> Result<ExitCode> {
    let Some(config) = args.config.load(Vec::new())? else { return Ok(ExitCode::SUCCESS) };
    let bytes = std::fs::read(&args.model).with_context(|| format!("{}: cannot read", args.model.display()))?;
    let input =
        ModelInput { source: args.model.clone(), bytes: &bytes, format: Format::of(&args.model)?, unit: args.unit };
    config.apply_limits();
    let classified = classify_input(&input, &config)?;
    let count = args.shards as usize;
    let plan = classified.plan(&config, count);
    if args.json {
        println!("{}", serde_json::to_string_pretty(&plan)?);
        return Ok(ExitCode::SUCCESS);
    }
    let total: f64 = plan.iter().map(|p| p.cost_s).sum();
    println!(
        "{}: {} elements in {count} shards, estimated {:.0} s in all ({:.0} s a shard on average)",
        args.model.display(),
        plan.len(),
        total,
        total / count as f64
    );
    for s in 0..count {
        let mine: Vec<&str> = plan.iter().filter(|p| p.shard == s).map(|p| p.name.as_str()).collect();
        let cost: f64 = plan.iter().filter(|p| p.shard == s).map(|p| p.cost_s).sum();
        println!("shard {s}/{count}: {:>4} elements, estimated {cost:>8.1} s: {}", mine.len(), mine.join(" "));
    }
    for f in &classified.failed {
        println!("not in any shard ({}): {}", f.stage, f.error);
    }
    Ok(ExitCode::SUCCESS)
}

pub(crate) fn merge(args: &MergeArgs) -> Result<ExitCode> {
    let start = Instant::now();
    let done = merge_shards(&args.shards, &args.out)?;
    if !args.quiet {
        println!("merged {} shards", args.shards.len());
        summary(&done, start.elapsed().as_secs_f64());
    }
    Ok(exit_code(&done))
}
