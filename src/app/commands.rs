//! The single-stage commands, each a part of the pipeline over the same
//! [`Config`]: it runs the stage as `run` runs it and writes that stage's
//! files under the same names ([`crate::app::layout`]).
//!
//! - [`classify_file`]: the classification of every element of a model;
//! - [`analyse_element`]: one element's deflection (built in or imported);
//! - [`cluster_element`]: one element cut along random-line clusters (the
//!   baseline);
//! - [`modularize_file_element`]: one element modularized by the agents
//!   and cut, as `run` does before the print model;
//! - [`print_files`]: the print model of module meshes;
//! - [`inspect_file`]: what is in a mesh file (`info`).
//!
//! Each returns what it wrote, for the caller to show.

use crate::app::config::{Auto, Config, ModuleCount};
use crate::app::ifc::{model_ifc, IfcElement};
use crate::app::layout::{self, write_json};
use crate::app::model::load_classifier;
use crate::app::pipeline::{
    deflection_field, modularize_element, AnalysisFigures, Ctx, ElementFailure, ModularizedElement, ModuleRow,
    PartitionRow, PrintRow, RunRow, Totals,
};
use crate::app::shards::sha256_hex;
use crate::foundation::error::MeshDefect;
use crate::foundation::error::{Error, Result};
use crate::foundation::grid::{write_vdb, GridFrame, GridRef};
use crate::foundation::mesh::io::{load_model, read_raw, write_ply, Format, RawElement, Unit};
use crate::foundation::mesh::{prepare_element, HygieneParams, Repairs, VertexScalar};
use crate::foundation::output::{write_atomically, OutputDir};
use crate::stages::agents::{auto_modules, convergence_plot, snapshot_png, AgentParams, StepMetrics, VariantMetrics};
use crate::stages::classify::{classify_model, ElementClass};
use crate::stages::cut::report::{add_deflection_means, measure, ModuleMeasures, PartitionCheck};
use crate::stages::cut::{add_shear_keys, random_line_modules, BaselineParams, CutElement};
use crate::stages::fem::{field, FemParams, VoxelField};
use crate::stages::print::{print_module, PrintParams, PrintedModule};
use crate::stages::voxel::{voxelize_element, Voxelization};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// What `classify` wrote.
pub struct ClassifyOutput {
    /// Every element's class, in model order.
    pub elements: Vec<ElementClass>,
    /// `classification.json`'s text.
    pub json: String,
    /// The folder.
    pub folder: PathBuf,
    /// Elements of an IFC model whose geometry could not be read (not
    /// classified), each with its class, GlobalId and the reason.
    pub unreadable: Vec<String>,
}

/// Classifies every element of `model` (nothing is written unless every
/// readable element could be classified).
pub fn classify_file(model: &Path, unit: Unit, config: &Config, out: &Path) -> Result<ClassifyOutput> {
    config.apply_limits();
    let (classifier, classifier_name) = load_classifier(config)?;
    let model = load_model(model, unit, &HygieneParams::default())?;
    let mut classes = Vec::new();
    let mut failures = Vec::new();
    for (e, r) in model.elements.iter().zip(classify_model(&model, &classifier.model, &config.classify.features)) {
        match r {
            Ok(c) => classes.push((e, c)),
            Err(err) => failures.push(format!("{}: {err}", e.name())),
        }
    }
    if !failures.is_empty() {
        return Err(Error::Unclassified { path: model.source.clone(), elements: failures });
    }
    let dir = OutputDir::create(out)?;
    let refs: Vec<_> = classes.iter().map(|(e, c)| (*e, c)).collect();
    let json = layout::write_classification(&dir, &model.source, &classifier, &classifier_name, &refs)?;
    if Format::of(&model.source)? == Format::Ifc {
        // The classes back to the BIM model, under the input's GlobalIds.
        let failures: Vec<ElementFailure> = model
            .unreadable
            .iter()
            .map(|u| ElementFailure {
                name: u.name.clone(),
                stage: "reading".into(),
                error: format!("{}: {}", model.source.display(), u.message),
                infeasible: false,
                bim: u.bim.clone().map(Box::new),
            })
            .collect();
        let elements: Vec<IfcElement> = classes
            .iter()
            .map(|(e, c)| IfcElement::classified(e.name(), e.bim(), c.class, &c.probabilities))
            .chain(failures.iter().map(IfcElement::failed))
            .collect();
        let bytes = std::fs::read(&model.source).map_err(|e| Error::io(&model.source, e))?;
        let (file, sha256) = (model.source.display().to_string(), sha256_hex(&bytes));
        write_atomically(&dir.path(layout::MODEL_IFC), |w| model_ifc(w, &file, &sha256, &elements))?;
    }
    let folder = dir.commit()?;
    let unreadable = model.unreadable.iter().map(|u| u.message.clone()).collect();
    Ok(ClassifyOutput { elements: classes.into_iter().map(|(_, c)| c).collect(), json, folder, unreadable })
}

/// `deflection.json` of `analyse`.
#[derive(Serialize)]
pub struct AnalysisSummary {
    /// The element.
    pub element: String,
    /// `built-in` or the imported file.
    pub source: String,
    /// Largest displacement magnitude (built in: at a node; imported: at a voxel centre), m.
    pub max_deflection_m: f64,
    /// Where, m.
    pub max_at: [f64; 3],
    /// Solver iterations (null for imported results).
    pub iterations: Option<usize>,
    /// Relative residual (null for imported results).
    pub relative_residual: Option<f64>,
    /// Multigrid levels (null for imported results).
    pub multigrid_levels: Option<usize>,
    /// Voxels.
    pub voxels: usize,
    /// Voxel size, m.
    pub voxel_size_m: f64,
    /// The voxels' frame.
    pub voxel_frame: GridFrame,
    /// Total applied load, N (world axes), self-weight included.
    pub total_load_n: Option<[f64; 3]>,
    /// The analysis' parameters (null for imported results).
    pub params: Option<FemParams>,
}

/// What `analyse` wrote.
pub struct AnalyseOutput {
    /// `deflection.json`.
    pub summary: AnalysisSummary,
    /// The folder.
    pub folder: PathBuf,
}

/// The deflection of one unsegmented element as `[deflection]` selects it,
/// written as grids, a coloured surface and a summary.
pub fn analyse_element(model: &Path, unit: Unit, element: &str, config: &Config, out: &Path) -> Result<AnalyseOutput> {
    config.apply_limits();
    let model = load_model(model, unit, &HygieneParams::default())?;
    let element = model.element(element)?;
    let name = element.name();
    let voxels = voxelize_element(element.mesh(), &config.voxel)?;
    let deflection = deflection_field(&voxels, &config.deflection, name)?.ok_or_else(|| Error::Config {
        origin: "the configuration".into(),
        detail: format!("[deflection] source is \"none\" and no result is imported for `{name}`: nothing to analyse"),
    })?;
    let field = &deflection.field;
    let (max_deflection_m, max_at) = match deflection.analysis {
        Some(AnalysisFigures { max_deflection_m, max_at, .. }) => (max_deflection_m, max_at),
        None => {
            let (i, &max) =
                field.deflection.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).expect("an element has voxels");
            (max as f64, voxels.frame.to_world(voxels.coords[i].as_dvec3()).to_array())
        }
    };
    let a = deflection.analysis;
    let summary = AnalysisSummary {
        element: name.into(),
        source: deflection.source.clone(),
        max_deflection_m,
        max_at,
        iterations: a.map(|a| a.iterations),
        relative_residual: a.map(|a| a.relative_residual),
        multigrid_levels: a.map(|a| a.multigrid_levels),
        voxels: voxels.coords.len(),
        voxel_size_m: config.voxel.voxel_size,
        voxel_frame: voxels.frame,
        total_load_n: a.map(|a| a.total_load_n),
        params: a.map(|_| config.deflection.analysis.clone()),
    };

    let out = OutputDir::create(out)?;
    write_field_grids(&out.path("grids.vdb"), &voxels, field)?;
    let mut surface = element.mesh().clone();
    let at_surface = field::at_surface(&voxels, &field.deflection, &surface);
    let mapped_at_surface = field::at_surface(&voxels, &field.mapped, &surface);
    let colours: Vec<[u8; 3]> = mapped_at_surface.iter().map(|&m| field::colour(m)).collect();
    surface.scalars =
        vec![VertexScalar { name: "deflection".into(), values: at_surface.iter().map(|&v| v as f64).collect() }];
    write_ply(&out.path("deflection.ply"), &surface, Some(&colours))?;
    write_json(&out.path("deflection.json"), &summary)?;
    let folder = out.commit()?;
    Ok(AnalyseOutput { summary, folder })
}

fn write_field_grids(path: &Path, voxels: &Voxelization, field: &VoxelField) -> Result<()> {
    let occupancy = voxels.to_mask_grid()?;
    let deflection = VoxelField::grid(voxels, &field.deflection)?;
    let mapped = VoxelField::grid(voxels, &field.mapped)?;
    let mut grids = vec![
        ("occupancy", GridRef::Mask(&occupancy)),
        ("deflection", GridRef::Field(&deflection)),
        ("deflection_mapped", GridRef::Field(&mapped)),
    ];
    let stress = if field.von_mises.is_empty() { None } else { Some(VoxelField::grid(voxels, &field.von_mises)?) };
    if let Some(s) = &stress {
        grids.push(("von_mises", GridRef::Field(s)));
    }
    write_vdb(path, &grids)
}

/// `report.json` of `cluster`.
#[derive(Serialize)]
pub struct ClusterReport {
    /// The partition check.
    pub element: PartitionCheck,
    /// The baseline's parameters.
    pub params: BaselineParams,
    /// The voxels' frame.
    pub voxel_frame: GridFrame,
    /// Voxels.
    pub voxels: usize,
    /// Triangles of all cutters.
    pub cutter_triangles: usize,
    /// Cells split into fine cells near interfaces.
    pub refined_cells: usize,
    /// Where the deflection came from, if any.
    pub deflection_source: Option<String>,
    /// Per module its kernel measures.
    pub modules: Vec<ModuleMeasures>,
}

/// The module count `config` asks for on `voxels` (`auto`: from the
/// element's size and mass and the limits).
pub fn module_count(config: &Config, voxels: &Voxelization) -> usize {
    match config.modularize.modules {
        ModuleCount::Count(k) => k,
        ModuleCount::Word(Auto::Auto) => auto_modules(voxels, &config.agents.limits, config.agents.density_kg_m3),
    }
}

/// Cuts one element along random-line clusters (the paper's baseline).
pub fn cluster_element(model: &Path, unit: Unit, element: &str, config: &Config, out: &Path) -> Result<ClusterReport> {
    config.apply_limits();
    let model = load_model(model, unit, &HygieneParams::default())?;
    let element = model.element(element)?;
    let name = element.name();
    let modules = match config.modularize.modules {
        ModuleCount::Count(k) => k,
        ModuleCount::Word(Auto::Auto) => module_count(config, &voxelize_element(element.mesh(), &config.voxel)?),
    };
    let params = BaselineParams { modules, seed: config.seed, voxel: config.voxel, cut: config.cut };
    let mut clustered = random_line_modules(element.mesh(), name, &params)?;
    let deflection = deflection_field(&clustered.voxels, &config.deflection, name)?;
    add_shear_keys(&mut clustered, deflection.as_ref().map(|d| d.field.mapped.as_slice()), &config.cut.keys)?;
    let (mut kernel, partition) = measure(name, element.mesh(), &clustered)?;
    if let Some(d) = &deflection {
        add_deflection_means(&mut kernel, &clustered, &d.field.mapped);
    }
    let out = OutputDir::create(out)?;
    layout::write_cut_element(out.staging(), &clustered, deflection.as_ref().map(|d| &d.field))?;
    let report = ClusterReport {
        element: partition,
        params,
        voxel_frame: clustered.voxels.frame,
        voxels: clustered.voxels.coords.len(),
        cutter_triangles: clustered.cutter_triangles,
        refined_cells: clustered.refined_cells,
        deflection_source: deflection.map(|d| d.source),
        modules: kernel,
    };
    write_json(&out.path(layout::ELEMENT_REPORT), &report)?;
    out.commit()?;
    Ok(report)
}

/// `report.json` of `modularize`: the element's report of `run` without
/// the print model (the same module rows, judged by the same limits).
#[derive(Serialize)]
pub struct ModularizeReport {
    /// The element.
    pub name: String,
    /// `agents`.
    pub method: &'static str,
    /// How the agents ran.
    pub run: RunRow,
    /// The partition check.
    pub partition: PartitionRow,
    /// The modules.
    pub modules: Vec<ModuleRow>,
    /// Their sums.
    pub totals: Totals,
    /// The parameters the agents ran with.
    pub agents: AgentParams,
    /// The voxels' frame.
    pub voxel_frame: GridFrame,
}

impl ModularizeReport {
    /// Every module within its limits, an exact partition and a run at rest.
    pub fn all_good(&self) -> bool {
        self.partition.exact() && self.totals.outside_limits == 0 && self.run.converged
    }
}

/// `variants.json` of `modularize`.
#[derive(Serialize)]
struct VariantsFile<'a> {
    best: usize,
    variants: &'a [VariantMetrics],
    pareto_front: Vec<u64>,
    steps_of_best: &'a [StepMetrics],
}

/// What `modularize` wrote.
pub struct ModularizeOutput {
    /// `report.json`.
    pub report: ModularizeReport,
    /// The element as modularized.
    pub element: ModularizedElement,
    /// The folder.
    pub folder: PathBuf,
}

/// One element modularized by agent variants and the best cut exactly, as
/// `run` does it; with `[agents] snapshot_every`, pictures of the clusters.
pub fn modularize_file_element(
    model: &Path,
    unit: Unit,
    element: &str,
    config: &Config,
    out: &Path,
) -> Result<ModularizeOutput> {
    config.apply_limits();
    let model = load_model(model, unit, &HygieneParams::default())?;
    let element = model.element(element)?;
    let name = element.name();
    let e = modularize_element(element.mesh(), config, &Ctx::default(), name)?;
    let modules = ModuleRow::of_modularized(&e, None);
    let report = ModularizeReport {
        name: name.into(),
        method: "agents",
        run: RunRow::of(&e),
        partition: (&e.partition).into(),
        totals: Totals::of(&modules),
        modules,
        agents: e.agents,
        voxel_frame: e.clustered.voxels.frame,
    };

    let out = OutputDir::create(out)?;
    let meshes = layout::write_cut_element(out.staging(), &e.clustered, e.deflection.as_ref().map(|d| &d.field))?;
    layout::render_modules(&out.path("modules.png"), &meshes, name)?;
    convergence_plot(&out.path("convergence.png"), &e.run, name)?;
    write_snapshots(&out, &e.clustered, &e, name)?;
    write_json(&out.path(layout::ELEMENT_REPORT), &report)?;
    let variants = VariantsFile {
        best: e.best,
        variants: &e.variants,
        pareto_front: e.variants.iter().filter(|v| v.pareto).map(|v| v.seed).collect(),
        steps_of_best: &e.run.steps,
    };
    write_json(&out.path("variants.json"), &variants)?;
    let folder = out.commit()?;
    Ok(ModularizeOutput { report, element: e, folder })
}

fn write_snapshots(out: &OutputDir, clustered: &CutElement, e: &ModularizedElement, name: &str) -> Result<()> {
    if e.run.snapshots.is_empty() {
        return Ok(());
    }
    let dir = out.subdir("snapshots")?;
    for (step, labels) in &e.run.snapshots {
        let title = format!("{name}: step {step}");
        let path = dir.join(format!("step_{step:04}.png"));
        // The agents of that step (an adaptive count changes them): pair p
        // is agents 2p and 2p + 1.
        let positions = &e.run.trajectory[*step];
        let pairs: Vec<[usize; 2]> = (0..positions.len() / 2).map(|p| [2 * p, 2 * p + 1]).collect();
        snapshot_png(&path, &clustered.voxels, labels, positions, &pairs, &title)?;
    }
    Ok(())
}

/// One module of `print`'s report.
#[derive(Serialize)]
pub struct PrintEntry {
    /// The module's file.
    pub file: String,
    /// The print model's figures (as a module row of `run` has them).
    #[serde(flatten)]
    pub print: PrintRow,
    /// Area of the formwork the support touches, m².
    pub support_contact_area_m2: f64,
    /// The module on the plate, millimetres, relative to the folder.
    pub oriented_mesh: String,
    /// The opened formwork in print orientation, millimetres.
    pub shell_mesh: String,
}

/// `report.json` of `print`.
#[derive(Serialize)]
pub struct PrintReport {
    /// The print model's parameters.
    pub params: PrintParams,
    /// Every module, in the order given.
    pub modules: Vec<PrintEntry>,
    /// Their formwork arranged on the printer's build plates.
    pub plates: crate::app::plates::PlateReport,
}

/// The print model of each module mesh (one closed module per file),
/// written under `print/` with the names `run` gives them. Every file is
/// read and checked before anything is written.
pub fn print_files(files: &[PathBuf], unit: Unit, config: &Config, out: &Path) -> Result<(PrintReport, PathBuf)> {
    config.apply_limits();
    let mut meshes = Vec::new();
    for path in files {
        let raw = read_raw(path, unit)?;
        if raw.len() != 1 {
            return Err(Error::NotOneModule { path: path.clone(), elements: raw.len() });
        }
        let raw = raw.into_iter().next().expect("one element");
        let element = prepare_element(&raw.name, raw.mesh, &HygieneParams::default())
            .map_err(|defects| Error::InvalidElements { path: path.clone(), elements: vec![defects] })?;
        meshes.push((path, element));
    }
    let out = OutputDir::create(out)?;
    let print_dir = out.subdir(layout::PRINT_DIR)?;
    // Two modules from different folders may share a file name.
    let stems =
        layout::file_names(meshes.iter().map(|(p, _)| p.file_stem().and_then(|s| s.to_str()).unwrap_or("module")));
    let mut modules = Vec::new();
    // What is printed of each module, for the plates (the rest is dropped).
    let mut parts = Vec::new();
    for ((path, element), stem) in meshes.iter().zip(stems) {
        let p: PrintedModule = print_module(element.mesh(), &config.print)
            .map_err(|e| Error::InFile { path: path.to_path_buf(), error: Box::new(e) })?;
        let layout::PrintFiles { module_name, shell_name, printed } = layout::write_print_files(&print_dir, &stem, &p)?;
        parts.extend(printed);
        modules.push(PrintEntry {
            file: path.display().to_string(),
            print: PrintRow::new(&p, &stem),
            support_contact_area_m2: p.support.support_contact_area_m2,
            oriented_mesh: format!("{}/{module_name}", layout::PRINT_DIR),
            shell_mesh: format!("{}/{shell_name}", layout::PRINT_DIR),
        });
    }
    let plates = crate::app::plates::write_plates(&print_dir, layout::PRINT_DIR, &parts, &config.print.printer)?;
    let report = PrintReport { params: config.print, modules, plates };
    write_json(&out.path(layout::ELEMENT_REPORT), &report)?;
    Ok((report, out.commit()?))
}

/// `info`: what is in a mesh file, element by element.
#[derive(Serialize)]
pub struct InfoReport {
    /// The file.
    pub file: String,
    /// Every element, in file order.
    pub elements: Vec<ElementInfo>,
}

/// One element of [`InfoReport`].
#[derive(Serialize)]
pub struct ElementInfo {
    /// Element name.
    pub name: String,
    /// Triangles (after the repairs, where it could be prepared).
    pub triangles: usize,
    /// Volume, m³ (a valid element only).
    pub volume_m3: Option<f64>,
    /// Surface area, m².
    pub surface_area_m2: Option<f64>,
    /// Bounding box, m.
    pub bbox_min: Option<[f64; 3]>,
    /// See `bbox_min`.
    pub bbox_max: Option<[f64; 3]>,
    /// A closed 2-manifold.
    pub closed: bool,
    /// The repairs made, in words.
    pub repairs: Vec<String>,
    /// The repairs made, counted.
    pub repair_counts: Option<Repairs>,
    /// Every defect, in words.
    pub defects: Vec<String>,
    /// Where it came from in a BIM model (IFC input).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bim: Option<crate::foundation::mesh::BimIdentity>,
}

fn describe(raw: RawElement, hygiene: &HygieneParams) -> ElementInfo {
    if let Some(reason) = &raw.unreadable {
        return ElementInfo {
            name: raw.name,
            triangles: 0,
            volume_m3: None,
            surface_area_m2: None,
            bbox_min: None,
            bbox_max: None,
            closed: false,
            repairs: Vec::new(),
            repair_counts: None,
            defects: vec![reason.clone()],
            bim: raw.bim,
        };
    }
    let bounds = raw.mesh.positions.iter().all(|p| p.is_finite()).then(|| raw.mesh.bounds()).flatten();
    let n = raw.mesh.positions.len();
    let indices_valid = raw.mesh.triangles.iter().flatten().all(|&i| (i as usize) < n);
    let (bbox_min, bbox_max) = (bounds.map(|b| b.min.to_array()), bounds.map(|b| b.max.to_array()));
    match prepare_element(&raw.name, raw.mesh.clone(), hygiene) {
        Ok(element) => ElementInfo {
            name: raw.name,
            triangles: element.mesh().triangles.len(),
            volume_m3: Some(element.mesh().signed_volume()),
            surface_area_m2: Some(element.mesh().surface_area()),
            bbox_min,
            bbox_max,
            closed: true,
            repairs: element.repairs().describe(),
            repair_counts: Some(*element.repairs()),
            defects: Vec::new(),
            bim: raw.bim,
        },
        Err(failure) => ElementInfo {
            name: raw.name,
            triangles: raw.mesh.triangles.len(),
            volume_m3: None,
            surface_area_m2: (bounds.is_some() && indices_valid).then(|| raw.mesh.surface_area()),
            bbox_min,
            bbox_max,
            // A closed 2-manifold whose only defect is enclosing no volume is
            // still closed; the size checks stop before topology is known.
            closed: failure.defects.iter().all(|d| matches!(d, MeshDefect::ZeroVolume { .. })),
            repairs: Vec::new(),
            repair_counts: None,
            defects: failure.defects.iter().map(|d| d.to_string()).collect(),
            bim: raw.bim,
        },
    }
}

/// What is in the mesh file `path`: per element its size, measures,
/// repairs and defects (nothing is written).
pub fn inspect_file(path: &Path, unit: Unit) -> Result<InfoReport> {
    let hygiene = HygieneParams::default();
    let elements = read_raw(path, unit)?.into_iter().map(|r| describe(r, &hygiene)).collect();
    Ok(InfoReport { file: path.display().to_string(), elements })
}
