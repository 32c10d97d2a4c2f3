//! The output folders, defined in one place: the names of every file and
//! folder swarmcast writes, and the writers every command shares, so a
//! stage's files look the same whichever command wrote them.
//!
//! A run folder (`swarmcast run`):
//! - `report.json`, `report.md`, `swarmcast.toml` ([`MODEL_REPORT`] …),
//!   `model.glb` ([`MODEL_GLB`], [`crate::app::glb`]), `model.ifc`
//!   ([`MODEL_IFC`], [`crate::app::ifc`]) and `report.html`
//!   with `viewer.js` and `model.js` ([`REPORT_HTML`], [`crate::app::html`]);
//! - the classification ([`write_classification`]): `classification.json`,
//!   `classified_model.obj` + `.mtl`, `classified_model.png`,
//!   `feature_space.png` (and from `classify` on an IFC model, the classes
//!   back as `model.ifc`);
//! - per element `elements/<name>/` ([`element_folder`]): its modules
//!   ([`write_modules`]: `modules/module_<id>.obj` and `.stl`,
//!   `modules.ply`, `modules.png`), `grids.vdb` ([`write_grids`]),
//!   `convergence.png`, `report.json`, and `print/` ([`write_print_files`]:
//!   `module_<id>_oriented_mm.stl`, `module_<id>_shell_mm.stl`,
//!   `module_<id>_part_<k>_mm.stl`, and the build plates
//!   `plates/plate_<n>.3mf`, [`crate::app::plates`]).
//!
//! The single-stage commands write the same files for their stage into
//! their own folder (`classify`: the classification; `cluster` and
//! `modularize`: an element folder; `print`: `print/`).

use crate::foundation::error::{Error, Result};
use crate::foundation::grid::{write_vdb, ClusterGrid, GridRef};
use crate::foundation::mesh::io::{write_mtl, write_obj, write_ply, write_stl, ObjGroup};
use crate::foundation::mesh::Mesh;
use crate::foundation::output::{write_atomically, OutputDir};
use crate::foundation::render::{exploded, render_png, Drawable, View};
use crate::stages::agents::module_colour;
use crate::stages::classify::plot::{class_colour, write_feature_plot};
use crate::stages::classify::{Class, ElementClass, ModelFile};
use crate::stages::cut::CutElement;
use crate::stages::fem::VoxelField;
use crate::stages::print::{PrintedModule, PRINT_FILE_SCALE};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// A shard's manifest in its folder ([`crate::app::shards`]).
pub const SHARD_MANIFEST: &str = "shard.json";
/// An element folder's module meshes.
pub const MODULES_DIR: &str = "modules";
/// The classification's files in a run folder ([`write_classification`]).
pub const CLASSIFICATION_FILES: [&str; 5] =
    [CLASSIFICATION, "classified_model.obj", "classified_model.mtl", "classified_model.png", "feature_space.png"];

/// The model's report, JSON.
pub const MODEL_REPORT: &str = "report.json";
/// The model's report for people.
pub const MODEL_REPORT_MD: &str = "report.md";
/// The configuration the run used.
pub const CONFIG_FILE: &str = "swarmcast.toml";
/// The classification, JSON.
pub const CLASSIFICATION: &str = "classification.json";
/// An element's (or a single-stage command's) report, JSON.
pub const ELEMENT_REPORT: &str = "report.json";
/// The print files' folder.
pub const PRINT_DIR: &str = "print";
/// The build plates' folder, in a print folder.
pub const PLATES_DIR: &str = "plates";
/// The whole model as glTF, in a run folder.
pub const MODEL_GLB: &str = "model.glb";
/// The whole model back as IFC4, in a run folder.
pub const MODEL_IFC: &str = "model.ifc";
/// The report to explore in a browser.
pub const REPORT_HTML: &str = "report.html";
/// three.js and the viewer beside it, one classic script.
pub const VIEWER_JS: &str = "viewer.js";
/// `model.glb` as base64, one classic script.
pub const MODEL_JS: &str = "model.js";

/// A module's OBJ in [`MODULES_DIR`].
pub fn module_obj_name(id: usize) -> String {
    format!("module_{id}.obj")
}

/// The file of build plate `n`.
pub fn plate_file_name(n: usize) -> String {
    format!("plate_{n}.3mf")
}

/// The folder of element `folder` in a run folder, relative.
pub fn element_folder(folder: &str) -> PathBuf {
    Path::new("elements").join(folder)
}

/// The print files of a module named `stem` (`module_<id>` in a run).
pub fn print_file_names(stem: &str) -> (String, String) {
    (format!("{stem}_oriented_mm.stl"), format!("{stem}_shell_mm.stl"))
}

/// The STL of part `k` of a module's formwork.
pub fn part_file_name(stem: &str, k: usize) -> String {
    format!("{stem}_part_{k}_mm.stl")
}

/// File or folder names from element or file names: safe characters only,
/// and unique even on file systems that ignore case (a repeated name gets
/// `_2`, `_3`, …).
pub fn file_names<'a>(names: impl Iterator<Item = &'a str>) -> Vec<String> {
    let mut taken = std::collections::BTreeSet::<String>::new();
    names
        .map(|n| {
            let safe: String =
                n.chars().map(|c| if c.is_ascii_alphanumeric() || "-_.".contains(c) { c } else { '_' }).collect();
            let safe = if safe.is_empty() || safe.starts_with('.') { format!("element{safe}") } else { safe };
            let mut name = safe.clone();
            let mut k = 1;
            while !taken.insert(name.to_lowercase()) {
                k += 1;
                name = format!("{safe}_{k}");
            }
            name
        })
        .collect()
}

/// Pretty JSON with a final newline, atomically.
pub fn write_json(path: &Path, value: &impl Serialize) -> Result<()> {
    let json = to_json(value);
    write_atomically(path, |w| w.write_all(json.as_bytes()))
}

/// Pretty JSON with a final newline.
pub fn to_json(value: &impl Serialize) -> String {
    // Reports have string keys and finite numbers only.
    serde_json::to_string_pretty(value).expect("a report serializes to JSON") + "\n"
}

/// A text file, atomically.
pub fn write_text(path: &Path, text: &str) -> Result<()> {
    write_atomically(path, |w| w.write_all(text.as_bytes()))
}

fn create_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::Io { path: dir.into(), source: e })
}

/// Module meshes in place into `dir`: `modules/module_<id>.obj` and `.stl`
/// and `modules.ply` (a colour per module).
pub fn write_modules(dir: &Path, meshes: &[Mesh]) -> Result<()> {
    let modules = dir.join(MODULES_DIR);
    create_dir(&modules)?;
    let mut combined = Mesh::default();
    let mut colours = Vec::new();
    for (id, mesh) in meshes.iter().enumerate() {
        let name = format!("module_{id}");
        write_obj(&modules.join(module_obj_name(id)), &[ObjGroup { name: &name, mesh, material: None }], None)?;
        write_stl(&modules.join(format!("{name}.stl")), mesh)?;
        combined.append(mesh);
        colours.extend(std::iter::repeat_n(module_colour(id), mesh.positions.len()));
    }
    write_ply(&dir.join("modules.ply"), &combined, Some(&colours))
}

/// `modules.png`: the modules exploded, a colour each.
pub fn render_modules(path: &Path, meshes: &[Mesh], title: &str) -> Result<()> {
    let refs: Vec<&Mesh> = meshes.iter().collect();
    let offsets = exploded(&refs, 0.25);
    let items: Vec<Drawable> = meshes
        .iter()
        .zip(offsets)
        .enumerate()
        .map(|(id, (mesh, offset))| Drawable { mesh, colour: module_colour(id), offset })
        .collect();
    render_png(path, &items, &View::default(), &format!("{title}: {} modules, exploded", meshes.len()), &[])
}

/// `grids.vdb` into `dir`: occupancy, cluster ids and, with a field, the
/// deflection grids.
pub fn write_grids(dir: &Path, clustered: &CutElement, deflection: Option<&VoxelField>) -> Result<()> {
    let occupancy = clustered.voxels.to_mask_grid()?;
    let mut ids = ClusterGrid::new_clusters(&clustered.voxels.frame)?;
    ids.set(&clustered.voxels.coords, &clustered.labels)?;
    let fields = match deflection {
        Some(f) => {
            Some((VoxelField::grid(&clustered.voxels, &f.deflection)?, VoxelField::grid(&clustered.voxels, &f.mapped)?))
        }
        None => None,
    };
    let mut grids = vec![("occupancy", GridRef::Mask(&occupancy)), ("cluster_id", GridRef::Cluster(&ids))];
    if let Some((d, m)) = &fields {
        grids.push(("deflection", GridRef::Field(d)));
        grids.push(("deflection_mapped", GridRef::Field(m)));
    }
    write_vdb(&dir.join("grids.vdb"), &grids)
}

/// The modules of `clustered` and their grids into `dir` (see
/// [`write_modules`], [`write_grids`]); returns the module meshes.
pub fn write_cut_element(dir: &Path, clustered: &CutElement, deflection: Option<&VoxelField>) -> Result<Vec<Mesh>> {
    let meshes: Vec<Mesh> = clustered.modules.solids.iter().map(|s| s.to_mesh()).collect::<Result<_>>()?;
    write_modules(dir, &meshes)?;
    write_grids(dir, clustered, deflection)?;
    Ok(meshes)
}

/// A module's print files, as written.
pub struct PrintFiles {
    /// The module on the plate.
    pub module_name: String,
    /// Its opened formwork shell.
    pub shell_name: String,
    /// What is printed of it, for the build plates: the formwork's parts
    /// where it comes off in parts (`<stem>_part_<k>`), else its shell
    /// (`<stem>`); print orientation, millimetres.
    pub printed: Vec<(String, Mesh)>,
}

/// A module's print files into `print_dir` (millimetres, as slicers
/// expect).
pub fn write_print_files(print_dir: &Path, stem: &str, printed: &PrintedModule) -> Result<PrintFiles> {
    create_dir(print_dir)?;
    let mm = |m: &Mesh| m.map_positions(|x| x * PRINT_FILE_SCALE);
    let (module_name, shell_name) = print_file_names(stem);
    write_stl(&print_dir.join(&module_name), &mm(&printed.module))?;
    let shell = mm(&printed.shell);
    write_stl(&print_dir.join(&shell_name), &shell)?;
    let mut parts = Vec::new();
    for (k, part) in printed.formwork.iter().flat_map(|f| f.parts.iter()).enumerate() {
        let part = mm(&part.mesh);
        write_stl(&print_dir.join(part_file_name(stem, k)), &part)?;
        parts.push((format!("{stem}_part_{k}"), part));
    }
    if parts.is_empty() {
        parts.push((stem.to_string(), shell));
    }
    Ok(PrintFiles { module_name, shell_name, printed: parts })
}

/// What `classification.json` holds.
#[derive(Serialize)]
struct ClassificationFile<'a> {
    /// The model file.
    file: String,
    /// `shipped` or the classifier's file.
    classifier: &'a str,
    /// Every classified element.
    elements: Vec<&'a ElementClass>,
}

/// The classification into `out`: `classification.json`, the classified
/// model (OBJ with a material per class) and its render, and the
/// feature-space plot; returns `classification.json`'s text.
pub fn write_classification(
    out: &OutputDir,
    source: &Path,
    classifier: &ModelFile,
    classifier_name: &str,
    classes: &[(&crate::foundation::mesh::Element, &ElementClass)],
) -> Result<String> {
    let elements: Vec<&ElementClass> = classes.iter().map(|(_, c)| *c).collect();
    let file = ClassificationFile { file: source.display().to_string(), classifier: classifier_name, elements };
    let json = to_json(&file);
    write_text(&out.path(CLASSIFICATION), &json)?;
    let colour = |c: Class| {
        let plotters::style::RGBColor(r, g, b) = class_colour(c);
        [r, g, b]
    };
    let all = [Class::Standard, Class::Combinatorial, Class::Custom];
    let materials: Vec<(&str, [f32; 3])> =
        all.iter().map(|&c| (c.name(), colour(c).map(|v| v as f32 / 255.0))).collect();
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
    let legend: Vec<(String, [u8; 3])> = all
        .iter()
        .map(|&c| (format!("{} ({})", c.name(), classes.iter().filter(|(_, k)| k.class == c).count()), colour(c)))
        .collect();
    let title = format!("{}: classified", source.display());
    render_png(&out.path("classified_model.png"), &items, &View::default(), &title, &legend)?;
    let owned: Vec<ElementClass> = classes.iter().map(|(_, c)| (*c).clone()).collect();
    write_feature_plot(&out.path("feature_space.png"), &classifier.model, &classifier.samples, &owned)?;
    Ok(json)
}
