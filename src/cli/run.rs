//! `swarmcast run` (and `demo`, the same on the embedded sample model) and
//! `swarmcast config`: options, a progress display, and a call of
//! [`swarmcast::app::model::run_model`].
//!
//! Exit codes: 0 everything finished, exactly partitioned, within its
//! limits; 3 written, but a module is outside its limits, a print model
//! failed, a partition is not exact, an agents' run did not come to rest
//! or an element cannot be split within the limits (its row says why);
//! 4 written, but an element failed (it is in the report with its error);
//! 1 bad input or configuration, nothing written.

use super::options::{set, ConfigArgs};
use anyhow::{Context, Result};
use clap::Args;
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Mutex;
use std::time::Instant;
use swarmcast::app::config::Config;
use swarmcast::app::model::{run_model, ModelInput, ModelRun, Progress, RunOptions, RunStatus};
use swarmcast::app::pipeline::StageTimes;
use swarmcast::app::shards::ShardSpec;
use swarmcast::foundation::mesh::io::{Format, Unit};

/// Options shared by `run` and `demo`.
#[derive(Args)]
pub(crate) struct PipelineArgs {
    #[command(flatten)]
    config: ConfigArgs,
    /// Seed of every random choice [seed].
    #[arg(long)]
    seed: Option<u64>,
    /// Worker threads (default: one per core). Outputs do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// No progress bars and no summary; errors only.
    #[arg(long, conflicts_with = "json")]
    quiet: bool,
    /// Print the model report as JSON on stdout instead of the summary.
    #[arg(long)]
    json: bool,
    /// Also print each stage's wall time per element (not written anywhere:
    /// the outputs stay identical from run to run).
    #[arg(long)]
    timings: bool,
    /// Compute every element again: ignore the elements a killed run of
    /// the same --out finished (by default they are kept and only the rest
    /// is computed).
    #[arg(long)]
    fresh: bool,
}

#[derive(Args)]
pub(crate) struct RunArgs {
    /// Building model (.obj, .stl, .ply or .ifc); each OBJ object or group, or IFC
    /// building element, is one element.
    #[arg(required_unless_present = "print_config")]
    model: Option<PathBuf>,
    /// Output folder (created; replaced only if swarmcast wrote it).
    #[arg(long, required_unless_present = "print_config")]
    out: Option<PathBuf>,
    /// Length unit of the model file.
    #[arg(long, value_enum, default_value_t = Unit::M)]
    unit: Unit,
    /// Run only shard I of N (counted from 0), writing a shard folder for
    /// `swarmcast merge`. Without it, a Slurm array task
    /// (SLURM_ARRAY_TASK_ID) or a Kubernetes Indexed Job pod
    /// (JOB_COMPLETION_INDEX, with --shards) runs its own shard.
    #[arg(long, value_name = "I/N", value_parser = ShardSpec::parse)]
    shard: Option<ShardSpec>,
    /// The number of shards where the scheduler does not tell it
    /// (Kubernetes' JOB_COMPLETION_INDEX); with Slurm it replaces
    /// SLURM_ARRAY_TASK_COUNT.
    #[arg(long, value_name = "N", conflicts_with = "shard", value_parser = clap::value_parser!(u32).range(1..))]
    shards: Option<u32>,
    #[command(flatten)]
    common: PipelineArgs,
}

#[derive(Args)]
pub(crate) struct DemoArgs {
    /// Output folder (created; replaced only if swarmcast wrote it).
    #[arg(long, default_value = "swarmcast-demo")]
    out: PathBuf,
    #[command(flatten)]
    common: PipelineArgs,
}

#[derive(Args)]
pub(crate) struct ConfigCommandArgs {
    /// Print every parameter of swarmcast.toml with its default.
    #[arg(long, required = true)]
    print_defaults: bool,
}

pub(crate) fn config(args: &ConfigCommandArgs) -> Result<ExitCode> {
    debug_assert!(args.print_defaults);
    print!("{}", Config::default().to_toml_text()?);
    Ok(ExitCode::SUCCESS)
}

pub(crate) fn run(args: &RunArgs) -> Result<ExitCode> {
    let Some(config) = load(&args.common)? else { return Ok(ExitCode::SUCCESS) };
    let (model, out) = (args.model.as_ref().expect("clap requires it"), args.out.as_ref().expect("clap requires it"));
    let bytes = std::fs::read(model).with_context(|| format!("{}: cannot read", model.display()))?;
    let input = ModelInput { source: model.clone(), bytes: &bytes, format: Format::of(model)?, unit: args.unit };
    let shard = match args.shard {
        Some(s) => Some(s),
        None => ShardSpec::from_env(|k| std::env::var(k).ok(), args.shards.map(|n| n as usize))
            .map_err(|e| anyhow::anyhow!("the shard of this array task: {e}"))?,
    };
    if shard.is_none() && args.shards.is_some() {
        anyhow::bail!("--shards N needs JOB_COMPLETION_INDEX or SLURM_ARRAY_TASK_ID in the environment; give --shard I/N to run one shard by hand");
    }
    pipeline(&input, &config, out, &args.common, shard)
}

pub(crate) fn demo(args: &DemoArgs) -> Result<ExitCode> {
    let Some(config) = load(&args.common)? else { return Ok(ExitCode::SUCCESS) };
    let input = ModelInput {
        source: "embedded:sample_model.obj".into(),
        bytes: super::SAMPLE_MODEL,
        format: Format::Obj,
        unit: Unit::M,
    };
    pipeline(&input, &config, &args.out, &args.common, None)
}

/// The configuration, or `None` after `--print-config` printed it.
fn load(args: &PipelineArgs) -> Result<Option<Config>> {
    let mut options = Vec::new();
    set(&mut options, "seed", args.seed)?;
    args.config.load(options)
}

fn pipeline(
    input: &ModelInput,
    config: &Config,
    out: &Path,
    args: &PipelineArgs,
    shard: Option<ShardSpec>,
) -> Result<ExitCode> {
    let start = Instant::now();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()
        .context("starting the worker threads")?;
    let progress = Bars::new(args.quiet || args.json);
    let options = RunOptions { shard, fresh: args.fresh };
    let done = pool.install(|| run_model(input, config, out, &progress, &options))?;
    progress.clear();
    if args.json {
        print!("{}", done.report_json);
    } else if !args.quiet {
        if let Some(s) = shard {
            println!(
                "shard {}/{} ({} elements of the model's)",
                s.index,
                s.count,
                done.report.elements.len() + done.report.failed.len()
            );
        }
        summary(&done, start.elapsed().as_secs_f64());
        if done.resumed > 0 {
            println!("resumed: {} elements kept from an interrupted run, {} computed", done.resumed, done.computed);
        }
    }
    if args.timings {
        print_timings(&done.times);
    }
    Ok(exit_code(&done))
}

/// The exit code of a written run (see the module docs).
pub(crate) fn exit_code(done: &ModelRun) -> ExitCode {
    match done.status() {
        RunStatus::Complete => ExitCode::SUCCESS,
        RunStatus::Flagged => ExitCode::from(3),
        RunStatus::ElementFailed => ExitCode::from(4),
    }
}

pub(crate) fn summary(done: &ModelRun, seconds: f64) {
    let report = &done.report;
    println!("{}: {} elements", report.input.file, report.elements.len() + report.failed.len());
    for e in &report.elements {
        let t = &e.totals;
        let how = match &e.run {
            Some(r) if r.converged => format!("agents, at rest at step {}", r.settled_step),
            Some(r) => format!("agents, stopped at the step limit ({})", r.steps),
            None => "plane division".into(),
        };
        let print = if e.run.is_some() {
            format!(", print path {:.0} m, {:.1} h", t.print_path_m, t.print_time_h)
        } else {
            String::new()
        };
        let limits = if t.outside_limits == 0 {
            "all within limits".to_string()
        } else {
            format!("{} OUTSIDE limits", t.outside_limits)
        };
        let failures =
            if t.print_failures > 0 { format!(", {} print models FAILED", t.print_failures) } else { String::new() };
        println!(
            "  {:<34} {:<13} {:>3} modules, {:>8.0} kg ({how}){print}; {limits}{failures}",
            e.name,
            e.class.name(),
            t.modules,
            t.mass_kg
        );
    }
    for f in &report.failed {
        println!("  {:<34} FAILED at {}: {}", f.name, f.stage, f.error);
    }
    let (t, p) = (&report.totals, &report.printed_totals);
    println!(
        "{} modules, {:.2} m³, {:.0} kg; printed formwork: {} modules, {:.0} m print path, {:.0} h; {:.0} s",
        t.modules, t.volume_m3, t.mass_kg, p.modules, p.print_path_m, p.print_time_h, seconds
    );
    println!(
        "wrote {} (open {} in a browser; module tables as text: {}; for BIM: {})",
        done.folder.display(),
        done.folder.join("report.html").display(),
        done.folder.join("report.md").display(),
        done.folder.join("model.ifc").display()
    );
}

fn print_timings(times: &[(String, StageTimes)]) {
    eprintln!(
        "{:<34} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7}  (seconds)",
        "element", "divide", "voxel", "deflect", "agents", "cut", "measure", "print"
    );
    for (name, t) in times {
        let s = [t.divide, t.voxelize, t.deflection, t.agents, t.cut, t.measure, t.print].map(|d| d.as_secs_f64());
        eprintln!(
            "{name:<34} {:>7.2} {:>7.2} {:>7.2} {:>7.2} {:>7.2} {:>7.2} {:>7.2}",
            s[0], s[1], s[2], s[3], s[4], s[5], s[6]
        );
    }
}

/// Progress on stderr: a bar over the elements and a line per running
/// element with its stage. Hidden with --quiet/--json and off a terminal.
struct Bars {
    multi: MultiProgress,
    overall: ProgressBar,
    lines: Mutex<BTreeMap<String, ProgressBar>>,
    quiet: bool,
}

impl Bars {
    fn new(hidden: bool) -> Bars {
        let target = if hidden { ProgressDrawTarget::hidden() } else { ProgressDrawTarget::stderr() };
        let multi = MultiProgress::with_draw_target(target);
        let overall = multi.add(ProgressBar::new(0));
        overall.set_style(
            ProgressStyle::with_template("{elapsed:>4} [{bar:30}] {pos}/{len} elements  {msg}")
                .expect("a valid template")
                .progress_chars("=> "),
        );
        Bars { multi, overall, lines: Mutex::new(BTreeMap::new()), quiet: hidden }
    }

    fn clear(&self) {
        self.overall.finish_and_clear();
    }
}

impl Progress for Bars {
    fn start(&self, elements: usize) {
        self.overall.set_length(elements as u64);
    }

    fn stage(&self, element: &str, stage: &str) {
        let mut lines = self.lines.lock().expect("not poisoned");
        let line = lines.entry(element.to_string()).or_insert_with(|| {
            let bar = self.multi.add(ProgressBar::new_spinner());
            bar.set_style(ProgressStyle::with_template("  {spinner} {msg}").expect("a valid template"));
            bar.enable_steady_tick(std::time::Duration::from_millis(200));
            bar
        });
        line.set_message(format!("{element}: {stage}"));
    }

    fn resumed(&self, elements: usize) {
        if !self.quiet {
            self.multi.suspend(|| {
                eprintln!(
                    "resuming: {elements} elements an interrupted run finished are kept (--fresh computes them again)"
                )
            });
        }
    }

    fn finished(&self, element: &str, outcome: std::result::Result<usize, &str>) {
        if let Some(line) = self.lines.lock().expect("not poisoned").remove(element) {
            line.finish_and_clear();
            self.multi.remove(&line);
        }
        let verdict = match outcome {
            Ok(modules) => format!("{element}: {modules} modules"),
            Err(stage) => format!("{element}: FAILED at {stage}"),
        };
        self.overall.inc(1);
        self.overall.set_message(verdict);
    }
}
