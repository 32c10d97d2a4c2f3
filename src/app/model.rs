//! `run_model`: every element of a building model through the pipeline,
//! written as one run folder ([`crate::app::layout`]).
//!
//! **Input → output:** a model file's bytes and a [`Config`] → a folder
//! with the classification, every element's modules, print files and
//! report, and the model report ([`ModelRun`]). Defective elements are
//! reported and left out; the others go on. An element that fails at any
//! stage, or panics, fails alone: its row says where and why, and its
//! folder is removed.
//!
//! Invariants: the folder is assembled beside its destination and renamed
//! into place only when complete; the outputs do not depend on the thread
//! count (elements run in parallel, results in model order) and hold no
//! times.

use crate::app::config::Config;
use crate::app::glb::{model_glb, GlbMesh};
use crate::app::html::write_report_html;
use crate::app::layout::{self, element_folder, write_json, write_text};
use crate::app::pipeline::{
    printed_element, standard_element, Ctx, ElementFailure, ElementRow, InputFile, ModelReport, StageTimes,
};
use crate::app::plates;
use crate::foundation::error::{Error, Result};
use crate::foundation::mesh::io::{read_raw_bytes, Format, Unit};
use crate::foundation::mesh::{prepare_element, Element, HygieneParams, Model};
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
    /// Each finished element's stage times (never written: outputs stay
    /// identical from run to run).
    pub times: Vec<(String, StageTimes)>,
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

/// Every element of `input` through the pipeline into the folder `out`.
pub fn run_model(input: &ModelInput, config: &Config, out: &Path, progress: &dyn Progress) -> Result<ModelRun> {
    config.apply_limits();
    let (classifier, classifier_name) = load_classifier(config)?;
    let source = &input.source;
    let raw = read_raw_bytes(source, input.bytes, input.format, input.unit)?;
    let mut failed = Vec::new();
    let mut elements = Vec::new();
    for r in raw {
        match prepare_element(&r.name, r.mesh, &HygieneParams::default()) {
            Ok(e) => elements.push(e),
            Err(d) => failed.push(ElementFailure {
                name: d.element.clone(),
                stage: "reading".into(),
                error: format!("{}: {d}", source.display()),
                infeasible: false,
            }),
        }
    }
    if elements.is_empty() {
        let elements = failed.iter().map(|f| f.error.clone()).collect();
        return Err(Error::NoReadableElements { path: source.clone(), elements });
    }
    let model = Model { source: source.clone(), elements };
    let mut classes = Vec::new();
    for (e, c) in model.elements.iter().zip(classify_model(&model, &classifier.model, &config.classify.features)) {
        match c {
            Ok(c) => classes.push((e, c)),
            Err(err) => failed.push(ElementFailure {
                name: e.name().into(),
                stage: "classifying".into(),
                error: format!("{}: {err}", source.display()),
                infeasible: false,
            }),
        }
    }
    check_imported(config, &classes, source)?;

    let dir = OutputDir::create(out)?;
    layout::write_classification(&dir, source, &classifier, &classifier_name, &classes)?;
    let folders = layout::file_names(classes.iter().map(|(e, _)| e.name()));
    progress.start(classes.len());
    let outcomes: Vec<Outcome> = classes
        .par_iter()
        .zip(&folders)
        .map(|((element, class), folder)| {
            // A panic is a bug, but it stays with its element: the others finish.
            let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                element_run(element, class, folder, &dir, config, progress, source)
            }))
            .unwrap_or_else(|panic| {
                Err(ElementFailure {
                    name: element.name().into(),
                    stage: "internal error".into(),
                    infeasible: false,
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
            } else {
                crate::foundation::output::test_pause("element-written");
            }
            let verdict = match &outcome {
                Ok((row, _, _)) => Ok(row.modules.len()),
                Err(f) => Err(f.stage.as_str()),
            };
            progress.finished(element.name(), verdict);
            outcome
        })
        .collect();

    let mut rows = Vec::new();
    let mut times = Vec::new();
    let mut meshes = Vec::new();
    for o in outcomes {
        match o {
            Ok((row, t, m)) => {
                times.push((row.name.clone(), t));
                rows.push(row);
                meshes.push(m);
            }
            Err(f) => failed.push(f),
        }
    }
    let input_file = InputFile {
        file: source.display().to_string(),
        sha256: Sha256::digest(input.bytes).iter().map(|b| format!("{b:02x}")).collect(),
        bytes: input.bytes.len(),
        unit: format!("{:?}", input.unit).to_lowercase(),
    };
    let report = ModelReport::new(input_file, classifier_name, config.clone(), rows, failed);
    let report_json = layout::to_json(&report);
    write_text(&dir.path(layout::MODEL_REPORT), &report_json)?;
    let markdown = report.markdown();
    write_text(&dir.path(layout::MODEL_REPORT_MD), &markdown)?;
    let glb: Vec<(&ElementRow, &[GlbMesh])> = report.elements.iter().zip(meshes.iter().map(Vec::as_slice)).collect();
    let glb = model_glb(&glb)?;
    write_atomically(&dir.path(layout::MODEL_GLB), |w| w.write_all(&glb))?;
    write_report_html(dir.staging(), &report, &markdown, &glb)?;
    write_text(&dir.path(layout::CONFIG_FILE), &config.to_toml_text()?)?;
    let folder = dir.commit()?;
    Ok(ModelRun { report, report_json, folder, times })
}

/// What one element's worker hands back.
type Outcome = std::result::Result<(ElementRow, StageTimes, Vec<GlbMesh>), ElementFailure>;

/// Every imported deflection names a printed-formwork element of the model
/// and a file that exists (a misspelt name would silently fall back).
fn check_imported(config: &Config, classes: &[(&Element, ElementClass)], source: &Path) -> Result<()> {
    for (name, imported) in &config.deflection.imported {
        let problem = match classes.iter().find(|(e, _)| e.name() == name) {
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
    let result = (|| -> Result<(ElementRow, StageTimes, Vec<GlbMesh>)> {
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
            let row = ElementRow::standard(name, class.class, class.probabilities, relative, &e);
            write_json(&dir.join(layout::ELEMENT_REPORT), &row)?;
            Ok((row, e.times, meshes.iter().map(GlbMesh::from).collect()))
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
            row.plates = Some(plates::write_plates(&print_dir, layout::PRINT_DIR, &parts, &config.print.printer)?);
            let detail = ElementDetail {
                row: &row,
                agents: &m.agents,
                variants: &m.variants,
                best: m.best,
                steps_of_best: &m.run.steps,
            };
            write_json(&dir.join(layout::ELEMENT_REPORT), &detail)?;
            Ok((row, m.times, meshes.iter().map(GlbMesh::from).collect()))
        }
    })();
    result.map_err(|e| ElementFailure {
        name: name.into(),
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
