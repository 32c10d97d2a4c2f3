//! `swarmcast run` (and `demo`, the same on the embedded sample model):
//! the whole pipeline on every element of a model, written as one folder.
//!
//! Exit codes: 0 everything finished, exactly partitioned, within its
//! limits; 3 written, but a module is outside its limits, a print model
//! failed, a partition is not exact or an agents' run did not come to rest; 4 written, but an element failed (it is in the
//! report with its error); 1 bad input or configuration, nothing written.

use super::cluster::{write_kernel_outputs, write_modules};
use anyhow::{Context, Result};
use clap::Args;
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Mutex;
use std::time::Instant;
use swarmcast::app::pipeline::{
    printed_element, standard_element, Config, Ctx, ElementFailure, ElementRow, InputFile, ModelReport, StageTimes,
};
use swarmcast::foundation::mesh::io::{read_raw_bytes, write_mtl, write_obj, write_stl, Format, ObjGroup, Unit};
use swarmcast::foundation::mesh::{prepare_element, Element, HygieneParams, Mesh, Model};
use swarmcast::foundation::output::{write_atomically, OutputDir};
use swarmcast::foundation::render::{exploded, render_png, Drawable, View};
use swarmcast::stages::agents::{convergence_plot, module_colour};
use swarmcast::stages::classify::plot::class_colour;
use swarmcast::stages::classify::{classify_model, shipped_model, Class, ElementClass, ModelFile};

/// Options shared by `run` and `demo`.
#[derive(Args)]
pub(crate) struct PipelineArgs {
    /// swarmcast.toml with any of the tables of `swarmcast config
    /// --print-defaults`; missing keys keep their defaults.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Seed of every random choice (overrides the config's).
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
}

#[derive(Args)]
pub(crate) struct RunArgs {
    /// Building model (.obj, .stl or .ply); each OBJ object or group is one element.
    model: PathBuf,
    /// Output folder (created; replaced only if swarmcast wrote it).
    #[arg(long)]
    out: PathBuf,
    /// Length unit of the model file.
    #[arg(long, value_enum, default_value_t = Unit::M)]
    unit: Unit,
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
pub(crate) struct ConfigArgs {
    /// Print every parameter of swarmcast.toml with its default.
    #[arg(long, required = true)]
    print_defaults: bool,
}

pub(crate) fn config(args: &ConfigArgs) -> Result<ExitCode> {
    debug_assert!(args.print_defaults);
    print!("{}", config_text(&Config::default())?);
    Ok(ExitCode::SUCCESS)
}

fn config_text(config: &Config) -> Result<String> {
    Ok(format!("# swarmcast.toml: every parameter of `swarmcast run`, with its value.\n# Units are SI (metres, kilograms, seconds) unless a name says otherwise.\n\n{}", toml::to_string_pretty(config)?))
}

pub(crate) fn run(args: &RunArgs) -> Result<ExitCode> {
    let bytes = std::fs::read(&args.model).with_context(|| format!("{}: cannot read", args.model.display()))?;
    let format = Format::of(&args.model)?;
    pipeline(&args.model, &bytes, format, args.unit, &args.out, &args.common)
}

pub(crate) fn demo(args: &DemoArgs) -> Result<ExitCode> {
    pipeline(Path::new("embedded:sample_model.obj"), super::SAMPLE_MODEL, Format::Obj, Unit::M, &args.out, &args.common)
}

fn load_config(args: &PipelineArgs) -> Result<(Config, PathBuf)> {
    let (mut config, dir) = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path).with_context(|| format!("{}: cannot read", path.display()))?;
            let config = Config::from_toml(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
            (config, path.parent().map(Path::to_path_buf).unwrap_or_default())
        }
        None => (Config::default(), PathBuf::from(".")),
    };
    config.seed = args.seed.unwrap_or(config.seed);
    // One seed: the agents' own is the run's.
    config.agents.seed = config.seed;
    // Files named in the config, absolute: the written swarmcast.toml then
    // repeats the run from anywhere.
    if let Some(c) = &mut config.classify.classifier {
        *c = absolute(&dir.join(&*c));
    }
    for imported in config.deflection.imported.values_mut() {
        imported.file = absolute(&dir.join(&imported.file));
    }
    let origin = args.config.as_ref().map_or("the default configuration".into(), |p| p.display().to_string());
    config.validate().map_err(|e| anyhow::anyhow!("{origin}: {e}"))?;
    Ok((config, dir))
}

fn absolute(path: &Path) -> PathBuf {
    std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf())
}

/// What one element's worker hands back.
type Outcome = std::result::Result<(ElementRow, StageTimes), ElementFailure>;

fn pipeline(
    source: &Path,
    bytes: &[u8],
    format: Format,
    unit: Unit,
    out_dir: &Path,
    args: &PipelineArgs,
) -> Result<ExitCode> {
    let (config, config_dir) = load_config(args)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()
        .context("starting the worker threads")?;
    pool.install(|| pipeline_in_pool(source, bytes, format, unit, out_dir, args, &config, &config_dir))
}

#[allow(clippy::too_many_arguments)]
fn pipeline_in_pool(
    source: &Path,
    bytes: &[u8],
    format: Format,
    unit: Unit,
    out_dir: &Path,
    args: &PipelineArgs,
    config: &Config,
    config_dir: &Path,
) -> Result<ExitCode> {
    let start = Instant::now();
    let (classifier, classifier_name): (ModelFile, String) = match &config.classify.classifier {
        Some(path) => {
            let path = config_dir.join(path);
            let text = std::fs::read_to_string(&path)
                .with_context(|| format!("{}: cannot read the classifier", path.display()))?;
            (
                serde_json::from_str(&text)
                    .with_context(|| format!("{}: not a swarmcast classifier", path.display()))?,
                path.display().to_string(),
            )
        }
        None => (shipped_model(), "shipped".into()),
    };
    // Defective elements are reported and left out; the others go on.
    let raw = read_raw_bytes(source, bytes, format, unit)?;
    let mut failed = Vec::new();
    let mut elements = Vec::new();
    for r in raw {
        match prepare_element(&r.name, r.mesh, &HygieneParams::default()) {
            Ok(e) => elements.push(e),
            Err(d) => failed.push(ElementFailure {
                name: d.element.clone(),
                stage: "reading".into(),
                error: format!("{}: {d}", source.display()),
            }),
        }
    }
    anyhow::ensure!(
        !elements.is_empty(),
        "{}: no element could be read:\n  {}",
        source.display(),
        failed.iter().map(|f| f.error.as_str()).collect::<Vec<_>>().join("\n  ")
    );
    let model = Model { source: source.into(), elements };
    let mut classes = Vec::new();
    for (e, c) in model.elements.iter().zip(classify_model(&model, &classifier.model, &config.classify.features)) {
        match c {
            Ok(c) => classes.push((e, c)),
            Err(err) => failed.push(ElementFailure {
                name: e.name().into(),
                stage: "classifying".into(),
                error: format!("{}: {err}", source.display()),
            }),
        }
    }

    check_imported(config, &classes, args, source)?;
    let out = OutputDir::create(out_dir)?;
    write_classification(&out, source, &classifier, &classes)?;
    let folders = super::file_names(classes.iter().map(|(e, _)| e.name()));

    let progress = Progress::new(classes.len(), args.quiet || args.json);
    let on_stage = |element: &str, stage: &str| progress.stage(element, stage);
    let ctx = Ctx { on_stage: Some(&on_stage) };
    let outcomes: Vec<Outcome> = classes
        .par_iter()
        .zip(&folders)
        .map(|((element, class), folder)| {
            // A panic is a bug, but it stays with its element: the others finish.
            let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                element_run(element, class, folder, &out, config, config_dir, &ctx, source)
            }))
            .unwrap_or_else(|panic| {
                Err(ElementFailure {
                    name: element.name().into(),
                    stage: "internal error".into(),
                    error: format!(
                        "{}: {}: internal error (please report): {}",
                        source.display(),
                        element.name(),
                        panic_message(&panic)
                    ),
                })
            });
            if outcome.is_err() {
                // No half-written folder: the report says what failed.
                let _ = std::fs::remove_dir_all(out.staging().join("elements").join(folder));
            }
            progress.finished(element.name(), &outcome);
            outcome
        })
        .collect();
    progress.clear();

    let mut rows = Vec::new();
    let mut times = Vec::new();
    for o in outcomes {
        match o {
            Ok((row, t)) => {
                times.push((row.name.clone(), t));
                rows.push(row);
            }
            Err(f) => failed.push(f),
        }
    }
    let input = InputFile {
        file: source.display().to_string(),
        sha256: hex(&Sha256::digest(bytes)),
        bytes: bytes.len(),
        unit: format!("{unit:?}").to_lowercase(),
    };
    let report = ModelReport::new(input, classifier_name, config.clone(), rows, failed);
    let json = serde_json::to_string_pretty(&report)? + "\n";
    write_atomically(&out.path("report.json"), |w| w.write_all(json.as_bytes()))?;
    let markdown = report.markdown();
    write_atomically(&out.path("report.md"), |w| w.write_all(markdown.as_bytes()))?;
    let toml_text = config_text(config)?;
    write_atomically(&out.path("swarmcast.toml"), |w| w.write_all(toml_text.as_bytes()))?;
    let target = out.commit()?;

    if args.json {
        print!("{json}");
    } else if !args.quiet {
        summary(&report, &target, start.elapsed().as_secs_f64());
    }
    if args.timings {
        print_timings(&times);
    }
    Ok(if !report.failed.is_empty() {
        ExitCode::from(4)
    } else if report.elements.iter().all(ElementRow::all_good) {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(3)
    })
}

/// Every imported deflection names a printed-formwork element of the model
/// and a file that exists (a misspelt name would silently fall back).
fn check_imported(
    config: &Config,
    classes: &[(&Element, ElementClass)],
    args: &PipelineArgs,
    source: &Path,
) -> Result<()> {
    let origin = args.config.as_ref().map_or("the configuration".into(), |p| p.display().to_string());
    for (name, imported) in &config.deflection.imported {
        match classes.iter().find(|(e, _)| e.name() == name) {
            None => anyhow::bail!("{origin}: [deflection.imported.{name}]: {} has no element called `{name}`", source.display()),
            Some((_, c)) if c.class == Class::Standard => anyhow::bail!("{origin}: [deflection.imported.{name}]: `{name}` is a standard element (divided by planes, no deflection)"),
            Some(_) if !imported.file.is_file() => anyhow::bail!("{origin}: [deflection.imported.{name}]: {} does not exist", imported.file.display()),
            Some(_) => {}
        }
    }
    Ok(())
}

/// Runs one element and writes its folder; any error becomes its failure.
#[allow(clippy::too_many_arguments)]
fn element_run(
    element: &Element,
    class: &ElementClass,
    folder: &str,
    out: &OutputDir,
    config: &Config,
    config_dir: &Path,
    ctx: &Ctx,
    source: &Path,
) -> Outcome {
    let name = element.name();
    // The stage an error happened in: the last one the element reported.
    let stage = Mutex::new(String::from("starting"));
    let record = |element: &str, now: &str| {
        *stage.lock().expect("not poisoned") = now.to_string();
        if let Some(f) = ctx.on_stage {
            f(element, now);
        }
    };
    let ctx = Ctx { on_stage: Some(&record) };
    let ctx = &ctx;
    let result = (|| -> Result<(ElementRow, StageTimes)> {
        let dir = out.staging().join("elements").join(folder);
        std::fs::create_dir_all(&dir).with_context(|| format!("{}: cannot create", dir.display()))?;
        let relative = format!("elements/{folder}");
        let title = format!("{name} ({})", class.class.name());
        if class.class == Class::Standard {
            let e = standard_element(element.mesh(), &class.oriented_box, config, ctx, name)?;
            record(name, "writing");
            let meshes = e.division.pieces.iter().map(|p| p.to_mesh()).collect::<swarmcast::Result<Vec<Mesh>>>()?;
            write_modules(&dir, &meshes)?;
            render_modules(&dir.join("modules.png"), &meshes, &title)?;
            let row = ElementRow::standard(name, class.class, class.probabilities, relative, &e);
            write_json(&dir.join("report.json"), &row)?;
            Ok((row, e.times))
        } else {
            let e = printed_element(element.mesh(), config, config_dir, ctx, name)?;
            record(name, "writing");
            write_kernel_outputs(&dir, &e.clustered, e.deflection.as_ref().map(|(f, _)| f))?;
            let meshes =
                e.clustered.modules.solids.iter().map(|s| s.to_mesh()).collect::<swarmcast::Result<Vec<Mesh>>>()?;
            render_modules(&dir.join("modules.png"), &meshes, &title)?;
            convergence_plot(&dir.join("convergence.png"), &e.run, name)?;
            let print_dir = dir.join("print");
            std::fs::create_dir_all(&print_dir).with_context(|| format!("{}: cannot create", print_dir.display()))?;
            for (id, p) in e.printed.iter().enumerate() {
                if let Ok(p) = p {
                    // Millimetres, as slicers expect.
                    write_stl(
                        &print_dir.join(format!("module_{id}_oriented_mm.stl")),
                        &p.module.map_positions(|x| x * swarmcast::stages::print::PRINT_FILE_SCALE),
                    )?;
                    write_stl(
                        &print_dir.join(format!("module_{id}_shell_mm.stl")),
                        &p.shell.map_positions(|x| x * swarmcast::stages::print::PRINT_FILE_SCALE),
                    )?;
                }
            }
            let row = ElementRow::printed(name, class.class, class.probabilities, relative, &e);
            write_json(
                &dir.join("report.json"),
                &ElementDetail {
                    row: &row,
                    agents: &e.agents,
                    variants: &e.variants,
                    best: e.best,
                    steps_of_best: &e.run.steps,
                },
            )?;
            Ok((row, e.times))
        }
    })();
    result.map_err(|e| ElementFailure {
        name: name.into(),
        stage: stage.lock().expect("not poisoned").clone(),
        error: format!("{}: {name}: {e:#}", source.display()),
    })
}

/// A printed element's own report: its row plus how the agents ran.
#[derive(serde::Serialize)]
struct ElementDetail<'a> {
    #[serde(flatten)]
    row: &'a ElementRow,
    agents: &'a swarmcast::stages::agents::AgentParams,
    variants: &'a [swarmcast::stages::agents::VariantMetrics],
    best: usize,
    steps_of_best: &'a [swarmcast::stages::agents::StepMetrics],
}

fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<()> {
    let json = serde_json::to_string_pretty(value)? + "\n";
    write_atomically(path, |w| w.write_all(json.as_bytes()))?;
    Ok(())
}

fn render_modules(path: &Path, meshes: &[Mesh], title: &str) -> Result<()> {
    let refs: Vec<&Mesh> = meshes.iter().collect();
    let offsets = exploded(&refs, 0.25);
    let items: Vec<Drawable> = meshes
        .iter()
        .zip(offsets)
        .enumerate()
        .map(|(id, (mesh, offset))| Drawable { mesh, colour: module_colour(id), offset })
        .collect();
    render_png(path, &items, &View::default(), &format!("{title}: {} modules, exploded", meshes.len()), &[])?;
    Ok(())
}

/// classification.json, the classified model (OBJ with a material per
/// class), its render and the feature-space plot.
fn write_classification(
    out: &OutputDir,
    source: &Path,
    classifier: &ModelFile,
    classes: &[(&Element, ElementClass)],
) -> Result<()> {
    let elements: Vec<&ElementClass> = classes.iter().map(|(_, c)| c).collect();
    write_json(
        &out.path("classification.json"),
        &serde_json::json!({ "file": source.display().to_string(), "elements": elements }),
    )?;
    let colour = |c: Class| {
        let plotters::style::RGBColor(r, g, b) = class_colour(c);
        [r, g, b]
    };
    let materials: Vec<(&str, [f32; 3])> = [Class::Standard, Class::Combinatorial, Class::Custom]
        .iter()
        .map(|&c| (c.name(), colour(c).map(|v| v as f32 / 255.0)))
        .collect();
    write_mtl(&out.path("classified_model.mtl"), &materials)?;
    let groups: Vec<ObjGroup> = classes
        .iter()
        .map(|(e, c)| ObjGroup { name: e.name(), mesh: e.mesh(), material: Some(c.class.name()) })
        .collect();
    write_obj(&out.path("classified_model.obj"), &groups, Some("classified_model.mtl"))?;
    let items: Vec<Drawable> = classes
        .iter()
        .map(|(e, c)| Drawable { mesh: e.mesh(), colour: colour(c.class), offset: glam::DVec3::ZERO })
        .collect();
    let legend: Vec<(String, [u8; 3])> = [Class::Standard, Class::Combinatorial, Class::Custom]
        .iter()
        .map(|&c| (format!("{} ({})", c.name(), classes.iter().filter(|(_, k)| k.class == c).count()), colour(c)))
        .collect();
    render_png(
        &out.path("classified_model.png"),
        &items,
        &View::default(),
        &format!("{}: classified", source.display()),
        &legend,
    )?;
    let owned: Vec<ElementClass> = elements.into_iter().cloned().collect();
    swarmcast::stages::classify::plot::write_feature_plot(
        &out.path("feature_space.png"),
        &classifier.model,
        &classifier.samples,
        &owned,
    )?;
    Ok(())
}

fn panic_message(panic: &Box<dyn std::any::Any + Send>) -> String {
    panic
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_else(|| "a panic".into())
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn summary(report: &ModelReport, target: &Path, seconds: f64) {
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
    println!("wrote {} (module table: {})", target.display(), target.join("report.md").display());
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
struct Progress {
    multi: MultiProgress,
    overall: ProgressBar,
    lines: Mutex<BTreeMap<String, ProgressBar>>,
}

impl Progress {
    fn new(elements: usize, hidden: bool) -> Progress {
        let multi = MultiProgress::with_draw_target(if hidden {
            ProgressDrawTarget::hidden()
        } else {
            ProgressDrawTarget::stderr()
        });
        let overall = multi.add(ProgressBar::new(elements as u64));
        overall.set_style(
            ProgressStyle::with_template("{elapsed:>4} [{bar:30}] {pos}/{len} elements  {msg}")
                .expect("a valid template")
                .progress_chars("=> "),
        );
        Progress { multi, overall, lines: Mutex::new(BTreeMap::new()) }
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

    fn finished(&self, element: &str, outcome: &Outcome) {
        if let Some(line) = self.lines.lock().expect("not poisoned").remove(element) {
            line.finish_and_clear();
            self.multi.remove(&line);
        }
        let verdict = match outcome {
            Ok((row, _)) => format!("{element}: {} modules", row.modules.len()),
            Err(f) => format!("{element}: FAILED at {}", f.stage),
        };
        self.overall.inc(1);
        self.overall.set_message(verdict);
    }

    fn clear(&self) {
        self.overall.finish_and_clear();
    }
}
