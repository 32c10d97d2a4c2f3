//! `run_model`: every element of a building model through the pipeline,
//! written as one run folder ([`crate::app::layout`]).
//!
//! **Input → output:** a model file's bytes, a [`Config`] and
//! [`RunOptions`] → a folder with the classification, every element's
//! modules, print files and report, and the model report ([`ModelRun`]).
//! Defective elements are reported and left out; the others go on. An
//! element that fails at any stage, or panics, fails alone: its row says
//! where and why, and its folder is removed. With a shard, only that
//! shard's elements run and the folder gets `shard.json`
//! ([`crate::app::shards`]; their merge: [`crate::app::merge`]).
//!
//! **Resume:** each finished element leaves an [`ElementRecord`] in the
//! working folder; a run of the same target after a kill takes that folder
//! over and keeps the elements whose records match ([`element_key`]).
//! [`finish_run`] writes the model's files from the rows and the element
//! folders, for a run, a resumed run and a merge alike.
//!
//! Invariants: the folder is assembled beside its destination and renamed
//! into place only when complete; the outputs do not depend on the thread
//! count, on resuming or on sharding (elements run in parallel, results in
//! model order) and hold no times.

use crate::app::config::Config;
use crate::app::glb::{model_glb, GlbMesh};
use crate::app::html::write_report_html;
use crate::app::layout::{self, element_folder, write_json, write_text};
use crate::app::pipeline::{
    printed_element, standard_element, Ctx, ElementFailure, ElementRow, InputFile, ModelReport, StageTimes,
};
use crate::app::plates;
use crate::app::shards::{assign, element_cost, sha256_hex, ElementRecord, PlannedElement, ShardManifest, ShardSpec};
use crate::foundation::error::{Error, Result};
use crate::foundation::mesh::io::{read_raw_bytes, read_written_obj, unreadable_message, Format, Unit};
use crate::foundation::mesh::{prepare_element, BimIdentity, Element, HygieneParams, Mesh, Model};
use crate::foundation::output::{write_atomically, OutputDir};
use crate::stages::agents::{convergence_plot, AgentParams, StepMetrics, VariantMetrics};
use crate::stages::classify::{classify_model, shipped_model, Class, ElementClass, ModelFile};
use rayon::prelude::*;
use serde::Serialize;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// A model file as read: its name (as the report shows it), bytes, format
/// and length unit.
pub struct ModelInput<'a> {
    /// The file, as given (or a name such as `embedded:sample_model.obj`).
    pub source: PathBuf,
    /// Its bytes.
    pub bytes: &'a [u8],
    /// Its format.
    pub format: Format,
    /// Its length unit.
    pub unit: Unit,
}

/// What a caller sees while a model runs (a progress bar, a log).
pub trait Progress: Sync {
    /// The elements to run (once, before the first).
    fn start(&self, _elements: usize) {}
    /// Element `element` starts `stage`.
    fn stage(&self, _element: &str, _stage: &str) {}
    /// Element `element` finished: `Ok(modules)` or the stage it failed at.
    fn finished(&self, _element: &str, _outcome: std::result::Result<usize, &str>) {}
    /// `elements` of those to run were finished by a killed run and are
    /// kept (before the first is reported finished).
    fn resumed(&self, _elements: usize) {}
}

/// No progress shown.
pub struct NoProgress;
impl Progress for NoProgress {}

/// How a run ended, as the exit code tells it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunStatus {
    /// Every element finished, exactly partitioned, every module within
    /// its limits, every print model done, every agents' run at rest.
    Complete,
    /// Written, but something is flagged (a module outside its limits, a
    /// print model failed, a formwork part on no build plate, a partition
    /// not exact, a run not at rest, an element that cannot be split
    /// within the limits).
    Flagged,
    /// Written, but an element failed.
    ElementFailed,
}

/// A finished run.
pub struct ModelRun {
    /// The model report (also `report.json`).
    pub report: ModelReport,
    /// `report.json`'s text.
    pub report_json: String,
    /// The folder written.
    pub folder: PathBuf,
    /// Each element computed by this run: its stage times (never written:
    /// outputs stay identical from run to run).
    pub times: Vec<(String, StageTimes)>,
    /// Elements a killed run had finished, kept rather than computed.
    pub resumed: usize,
    /// Elements this run computed (failed ones included).
    pub computed: usize,
}

impl ModelRun {
    /// How the run ended.
    pub fn status(&self) -> RunStatus {
        if self.report.failed.iter().any(|f| !f.infeasible) {
            RunStatus::ElementFailed
        } else if self.report.failed.is_empty() && self.report.elements.iter().all(ElementRow::all_good) {
            RunStatus::Complete
        } else {
            RunStatus::Flagged
        }
    }
}

/// The classifier `config` names (or the shipped one) and its name for
/// the reports.
pub fn load_classifier(config: &Config) -> Result<(ModelFile, String)> {
    match &config.classify.classifier {
        Some(path) => {
            let text = std::fs::read_to_string(path).map_err(|e| Error::Io { path: path.clone(), source: e })?;
            Ok((ModelFile::from_json(path, &text)?, path.display().to_string()))
        }
        None => Ok((shipped_model(), "shipped".into())),
    }
}

/// How a run is split and continued.
#[derive(Debug, Clone, Copy, Default)]
pub struct RunOptions {
    /// Only this shard's elements ([`crate::app::shards`]); the folder
    /// also gets `shard.json` for the merge.
    pub shard: Option<ShardSpec>,
    /// Computes every element again, ignoring the finished elements a
    /// killed run of the same folder left.
    pub fresh: bool,
}

/// A model read and classified: what every shard of a run shares.
pub struct ClassifiedModel {
    /// The elements that could be read.
    pub model: Model,
    /// Each classified element: its index in `model` and class.
    pub classes: Vec<(usize, ElementClass)>,
    /// Each classified element's folder under `elements/`.
    pub folders: Vec<String>,
    /// Elements that could not be read or classified, in that order.
    pub failed: Vec<ElementFailure>,
    /// The input file's name, hash, size and unit.
    pub input: InputFile,
    /// The classifier.
    pub classifier: ModelFile,
    /// Its name for the report.
    pub classifier_name: String,
}

impl ClassifiedModel {
    /// The classified elements with their classes, in model order.
    pub fn elements(&self) -> impl Iterator<Item = (&Element, &ElementClass)> {
        self.classes.iter().map(|(i, c)| (&self.model.elements[*i], c))
    }

    /// Every classified element with its folder, estimated cost and shard
    /// of `count`.
    pub fn plan(&self, config: &Config, count: usize) -> Vec<PlannedElement> {
        let costs: Vec<f64> = self.elements().map(|(e, c)| element_cost(e.mesh().signed_volume(), c, config)).collect();
        let shards = assign(&costs, count);
        self.elements()
            .zip(&self.folders)
            .zip(costs.iter().zip(shards))
            .map(|(((e, _), folder), (&cost_s, shard))| PlannedElement {
                name: e.name().into(),
                folder: folder.clone(),
                cost_s,
                shard,
            })
            .collect()
    }
}

/// Reads and classifies every element of `input` (an element that cannot
/// be read or classified is a failure; a model with none readable is an
/// error).
pub fn classify_input(input: &ModelInput, config: &Config) -> Result<ClassifiedModel> {
    let (classifier, classifier_name) = load_classifier(config)?;
    let source = &input.source;
    let raw = read_raw_bytes(source, input.bytes, input.format, input.unit)?;
    let mut failed = Vec::new();
    let mut elements = Vec::new();
    for r in raw {
        let failure = |error: String, bim: Option<BimIdentity>| ElementFailure {
            name: r.name.clone(),
            stage: "reading".into(),
            error: format!("{}: {error}", source.display()),
            infeasible: false,
            bim: bim.map(Box::new),
        };
        if let Some(reason) = &r.unreadable {
            failed.push(failure(unreadable_message(&r, reason), r.bim.clone()));
            continue;
        }
        match prepare_element(&r.name, r.mesh, &HygieneParams::default()) {
            Ok(e) => elements.push(e.with_bim(r.bim)),
            Err(d) => {
                let message = match &r.bim {
                    Some(b) => format!("{}: {}", b.label(&r.name), d.defects_text()),
                    None => d.to_string(),
                };
                failed.push(failure(message, r.bim))
            }
        }
    }
    if elements.is_empty() {
        let elements = failed.iter().map(|f| f.error.clone()).collect();
        return Err(Error::NoReadableElements { path: source.clone(), elements });
    }
    let model = Model { source: source.clone(), elements, unreadable: Vec::new() };
    let mut classes = Vec::new();
    for (i, (e, c)) in
        model.elements.iter().zip(classify_model(&model, &classifier.model, &config.classify.features)).enumerate()
    {
        match c {
            Ok(c) => classes.push((i, c)),
            Err(err) => failed.push(ElementFailure {
                name: e.name().into(),
                stage: "classifying".into(),
                error: format!("{}: {err}", source.display()),
                infeasible: false,
                bim: e.bim().cloned().map(Box::new),
            }),
        }
    }
    let folders = layout::file_names(classes.iter().map(|(i, _)| model.elements[*i].name()));
    let input = InputFile {
        file: source.display().to_string(),
        sha256: sha256_hex(input.bytes),
        bytes: input.bytes.len(),
        unit: format!("{:?}", input.unit).to_lowercase(),
    };
    Ok(ClassifiedModel { model, classes, folders, failed, input, classifier, classifier_name })
}

/// What a run's outcome of an element is kept under: SHA-256 of
/// swarmcast's version, the configuration (`swarmcast.toml`'s text), and
/// the element's name, folder, class, BIM identity and mesh (to the bit). Another
/// version, configuration or element gives another key, so nothing stale
/// is resumed.
pub fn element_key(config_text: &str, element: &Element, class: &ElementClass, folder: &str) -> String {
    let mut h = Sha256::new();
    let bim = layout::to_json(&element.bim());
    for part in [env!("CARGO_PKG_VERSION"), config_text, element.name(), folder, &layout::to_json(class), &bim] {
        h.update((part.len() as u64).to_le_bytes());
        h.update(part.as_bytes());
    }
    let mesh = element.mesh();
    h.update((mesh.positions.len() as u64).to_le_bytes());
    for p in &mesh.positions {
        for v in p.to_array() {
            h.update(v.to_bits().to_le_bytes());
        }
    }
    for t in &mesh.triangles {
        for i in t {
            h.update(i.to_le_bytes());
        }
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// Every element of `input` (or of `options.shard`) through the pipeline
/// into the folder `out`. Unless `options.fresh`, the finished elements of
/// a killed run of the same folder, input element, configuration and
/// version are kept and only the others are computed.
pub fn run_model(
    input: &ModelInput,
    config: &Config,
    out: &Path,
    progress: &dyn Progress,
    options: &RunOptions,
) -> Result<ModelRun> {
    config.apply_limits();
    let c = classify_input(input, config)?;
    let source = &input.source;
    check_imported(config, &c, source)?;
    let config_text = config.to_toml_text()?;
    let count = options.shard.map_or(1, |s| s.count);
    let plan = c.plan(config, count);
    let mine: Vec<usize> =
        (0..plan.len()).filter(|&i| options.shard.is_none_or(|s| plan[i].shard == s.index)).collect();
    let keys: Vec<String> = mine
        .iter()
        .map(|&i| {
            let (e, class) = (&c.model.elements[c.classes[i].0], &c.classes[i].1);
            element_key(&config_text, e, class, &plan[i].folder)
        })
        .collect();

    let dir = if options.fresh { OutputDir::create(out)? } else { OutputDir::create_resuming(out)? };
    let records = dir.records()?;
    let kept = if dir.resumed() { keep_finished(&dir, &records, &mine, &plan, &keys)? } else { vec![None; mine.len()] };
    layout::write_classification(&dir, source, &c.classifier, &c.classifier_name, &c.elements().collect::<Vec<_>>())?;
    progress.start(mine.len());
    let resumed = kept.iter().filter(|k| k.is_some()).count();
    if resumed > 0 {
        progress.resumed(resumed);
    }
    let outcomes: Vec<(ElementRecord, Option<StageTimes>)> = mine
        .par_iter()
        .zip(keys)
        .zip(kept)
        .map(|((&i, key), kept)| {
            let (element, class) = (&c.model.elements[c.classes[i].0], &c.classes[i].1);
            if let Some(outcome) = kept {
                progress
                    .finished(element.name(), outcome.as_ref().map(|r| r.modules.len()).map_err(|f| f.stage.as_str()));
                return (ElementRecord { key, outcome }, None);
            }
            let folder = &plan[i].folder;
            // A panic is a bug, but it stays with its element: the others finish.
            let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                element_run(element, class, folder, &dir, config, progress, source)
            }))
            .unwrap_or_else(|panic| {
                Err(ElementFailure {
                    name: element.name().into(),
                    stage: "internal error".into(),
                    infeasible: false,
                    bim: element.bim().cloned().map(Box::new),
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
                let _ = std::fs::remove_dir_all(dir.staging().join(element_folder(folder)));
            }
            let (outcome, times) = match outcome {
                Ok((row, times)) => (Ok(row), Some(times)),
                Err(f) => (Err(f), None),
            };
            let record = ElementRecord { key, outcome };
            // Kept for a run that resumes this one; best effort.
            let _ = write_json(&records.join(format!("{folder}.json")), &record);
            if record.outcome.is_ok() {
                crate::foundation::output::test_pause("element-written");
            }
            let verdict = record.outcome.as_ref().map(|r| r.modules.len()).map_err(|f| f.stage.as_str());
            progress.finished(element.name(), verdict);
            (record, times)
        })
        .collect();

    let mut rows = Vec::new();
    let mut failed = c.failed.clone();
    let mut times = Vec::new();
    for (record, t) in &outcomes {
        match &record.outcome {
            Ok(row) => {
                if let Some(t) = t {
                    times.push((row.name.clone(), *t));
                }
                rows.push(row.clone());
            }
            Err(f) => failed.push(f.clone()),
        }
    }
    let manifest = options.shard.map(|shard| ShardManifest {
        swarmcast_version: env!("CARGO_PKG_VERSION").into(),
        input: c.input.clone(),
        classifier: c.classifier_name.clone(),
        config_sha256: sha256_hex(config_text.as_bytes()),
        config: config.clone(),
        shard,
        elements: plan.clone(),
        model_failures: c.failed.clone(),
        outcomes: mine.iter().copied().zip(outcomes.into_iter().map(|(r, _)| r)).collect(),
    });
    let mut run = finish_run(dir, c.input, c.classifier_name, config, rows, failed, manifest.as_ref(), times)?;
    (run.resumed, run.computed) = (resumed, mine.len() - resumed);
    Ok(run)
}

/// Of the elements `mine` (keys `keys`), those a killed run of the taken
/// over folder finished: their outcome where its record has the same key
/// (and, for a finished element, its folder is there). Everything else the
/// folder holds is removed, so that it ends as a fresh run would write it.
fn keep_finished(
    dir: &OutputDir,
    records: &Path,
    mine: &[usize],
    plan: &[PlannedElement],
    keys: &[String],
) -> Result<Vec<Option<std::result::Result<ElementRow, ElementFailure>>>> {
    let staging = dir.staging();
    let kept: Vec<Option<std::result::Result<ElementRow, ElementFailure>>> = mine
        .iter()
        .zip(keys)
        .map(|(&i, key)| {
            let folder = &plan[i].folder;
            let text = std::fs::read_to_string(records.join(format!("{folder}.json"))).ok()?;
            let record: ElementRecord = serde_json::from_str(&text).ok()?;
            let folder_there = staging.join(element_folder(folder)).is_dir();
            (record.key == *key && (record.outcome.is_err() || folder_there)).then_some(record.outcome)
        })
        .collect();
    let keep: std::collections::BTreeSet<&str> = mine
        .iter()
        .zip(&kept)
        .filter(|(_, k)| k.as_ref().is_some_and(|o| o.is_ok()))
        .map(|(&i, _)| plan[i].folder.as_str())
        .collect();
    let io = |path: &Path, e| Error::io(path, e);
    for entry in std::fs::read_dir(staging).map_err(|e| io(staging, e))? {
        let entry = entry.map_err(|e| io(staging, e))?;
        let path = entry.path();
        if entry.file_name() == "elements" && path.is_dir() {
            for e in std::fs::read_dir(&path).map_err(|e| io(&path, e))? {
                let e = e.map_err(|e| io(&path, e))?;
                if !e.file_name().to_str().is_some_and(|n| keep.contains(n)) {
                    remove_any(&e.path())?;
                }
            }
        } else {
            remove_any(&path)?;
        }
    }
    for entry in std::fs::read_dir(records).map_err(|e| io(records, e))? {
        let path = entry.map_err(|e| io(records, e))?.path();
        let folder = path.file_stem().and_then(|s| s.to_str()).unwrap_or("");
        let ours = mine.iter().zip(&kept).any(|(&i, k)| k.is_some() && plan[i].folder == folder);
        if !ours {
            remove_any(&path)?;
        }
    }
    Ok(kept)
}

fn remove_any(path: &Path) -> Result<()> {
    let removed = if path.is_dir() { std::fs::remove_dir_all(path) } else { std::fs::remove_file(path) };
    removed.map_err(|e| Error::io(path, e))
}

/// The model's files of a run folder whose element folders are in place:
/// `report.json`, `report.md`, `model.glb` (from the modules' OBJ files,
/// which hold every position to the bit), `report.html`, `swarmcast.toml`
/// and, for a shard, `shard.json`; then the folder is committed. `run`,
/// a resumed run and the merge of shards all end here, so they write the
/// same bytes.
#[allow(clippy::too_many_arguments)]
pub fn finish_run(
    dir: OutputDir,
    input: InputFile,
    classifier_name: String,
    config: &Config,
    rows: Vec<ElementRow>,
    failed: Vec<ElementFailure>,
    manifest: Option<&ShardManifest>,
    times: Vec<(String, StageTimes)>,
) -> Result<ModelRun> {
    let report = ModelReport::new(input, classifier_name, config.clone(), rows, failed);
    let report_json = layout::to_json(&report);
    write_text(&dir.path(layout::MODEL_REPORT), &report_json)?;
    let markdown = report.markdown();
    write_text(&dir.path(layout::MODEL_REPORT_MD), &markdown)?;
    let meshes: Vec<Vec<Mesh>> = report
        .elements
        .iter()
        .map(|row| {
            // `folder` is relative to the run folder (`elements/<name>`).
            let modules = dir.path(&row.folder).join(layout::MODULES_DIR);
            (0..row.modules.len()).map(|id| read_written_obj(&modules.join(layout::module_obj_name(id)))).collect()
        })
        .collect::<Result<_>>()?;
    write_atomically(&dir.path(layout::MODEL_IFC), |w| crate::app::ifc::run_ifc(w, &report, &meshes))?;
    let glb_meshes: Vec<Vec<GlbMesh>> = meshes.iter().map(|e| e.iter().map(GlbMesh::from).collect()).collect();
    drop(meshes);
    let glb: Vec<(&ElementRow, &[GlbMesh])> =
        report.elements.iter().zip(glb_meshes.iter().map(Vec::as_slice)).collect();
    let glb = model_glb(&glb)?;
    drop(glb_meshes);
    write_atomically(&dir.path(layout::MODEL_GLB), |w| w.write_all(&glb))?;
    write_report_html(dir.staging(), &report, &markdown, &glb)?;
    write_text(&dir.path(layout::CONFIG_FILE), &config.to_toml_text()?)?;
    if let Some(m) = manifest {
        write_json(&dir.path(layout::SHARD_MANIFEST), m)?;
    }
    let folder = dir.commit()?;
    Ok(ModelRun { report, report_json, folder, times, resumed: 0, computed: 0 })
}

/// What one element's worker hands back.
type Outcome = std::result::Result<(ElementRow, StageTimes), ElementFailure>;

/// Every imported deflection names a printed-formwork element of the model
/// and a file that exists (a misspelt name would silently fall back).
fn check_imported(config: &Config, classified: &ClassifiedModel, source: &Path) -> Result<()> {
    for (name, imported) in &config.deflection.imported {
        let problem = match classified.elements().find(|(e, _)| e.name() == name) {
            None => format!("{} has no element called `{name}`", source.display()),
            Some((_, c)) if c.class == Class::Standard => {
                format!("`{name}` is a standard element (divided by planes, no deflection)")
            }
            Some(_) if !imported.file.is_file() => format!("{} does not exist", imported.file.display()),
            Some(_) => continue,
        };
        return Err(Error::Config {
            origin: "the configuration".into(),
            detail: format!("[deflection.imported.{name}]: {problem}"),
        });
    }
    Ok(())
}

/// A printed element's own report: its row plus how the agents ran.
#[derive(Serialize)]
pub struct ElementDetail<'a> {
    /// The element's row of the model report.
    #[serde(flatten)]
    pub row: &'a ElementRow,
    /// The parameters the agents ran with.
    pub agents: &'a AgentParams,
    /// Every variant's figures.
    pub variants: &'a [VariantMetrics],
    /// The best variant.
    pub best: usize,
    /// The best variant's per-step metrics.
    pub steps_of_best: &'a [StepMetrics],
}

/// Runs one element and writes its folder; any error becomes its failure.
fn element_run(
    element: &Element,
    class: &ElementClass,
    folder: &str,
    out: &OutputDir,
    config: &Config,
    progress: &dyn Progress,
    source: &Path,
) -> Outcome {
    let name = element.name();
    // The stage an error happened in: the last one the element reported.
    let stage = Mutex::new(String::from("starting"));
    let record = |element: &str, now: &str| {
        *stage.lock().expect("not poisoned") = now.to_string();
        progress.stage(element, now);
    };
    let ctx = Ctx { on_stage: Some(&record) };
    let result = (|| -> Result<(ElementRow, StageTimes)> {
        let relative = element_folder(folder);
        let dir = out.staging().join(&relative);
        std::fs::create_dir_all(&dir).map_err(|e| Error::Io { path: dir.clone(), source: e })?;
        let relative = relative.to_string_lossy().into_owned();
        let title = format!("{name} ({})", class.class.name());
        if class.class == Class::Standard {
            let e = standard_element(element.mesh(), &class.oriented_box, config, &ctx, name)?;
            record(name, "writing");
            let meshes = e.division.pieces.iter().map(|p| p.to_mesh()).collect::<Result<Vec<_>>>()?;
            layout::write_modules(&dir, &meshes)?;
            layout::render_modules(&dir.join("modules.png"), &meshes, &title)?;
            let mut row = ElementRow::standard(name, class.class, class.probabilities, relative, &e);
            row.bim = element.bim().cloned();
            write_json(&dir.join(layout::ELEMENT_REPORT), &row)?;
            Ok((row, e.times))
        } else {
            let e = printed_element(element.mesh(), config, &ctx, name)?;
            record(name, "writing");
            let m = &e.modules;
            let meshes = layout::write_cut_element(&dir, &m.clustered, m.deflection.as_ref().map(|d| &d.field))?;
            layout::render_modules(&dir.join("modules.png"), &meshes, &title)?;
            convergence_plot(&dir.join("convergence.png"), &m.run, name)?;
            let print_dir = dir.join(layout::PRINT_DIR);
            std::fs::create_dir_all(&print_dir).map_err(|e| Error::Io { path: print_dir.clone(), source: e })?;
            let mut parts = Vec::new();
            for (id, p) in e.printed.iter().enumerate() {
                if let Ok(p) = p {
                    let stem = format!("module_{id}");
                    parts.extend(layout::write_print_files(&print_dir, &stem, p)?.printed);
                }
            }
            let mut row = ElementRow::printed(name, class.class, class.probabilities, relative, &e);
            row.bim = element.bim().cloned();
            row.plates = Some(plates::write_plates(&print_dir, layout::PRINT_DIR, &parts, &config.print.printer)?);
            let detail = ElementDetail {
                row: &row,
                agents: &m.agents,
                variants: &m.variants,
                best: m.best,
                steps_of_best: &m.run.steps,
            };
            write_json(&dir.join(layout::ELEMENT_REPORT), &detail)?;
            Ok((row, m.times))
        }
    })();
    result.map_err(|e| ElementFailure {
        name: name.into(),
        bim: element.bim().cloned().map(Box::new),
        infeasible: e.is_infeasible(),
        stage: stage.lock().expect("not poisoned").clone(),
        error: format!("{}: {name}: {}", source.display(), crate::app::advice::with_advice(&e)),
    })
}

fn panic_message(panic: &Box<dyn std::any::Any + Send>) -> String {
    panic
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_else(|| "a panic".into())
}
