//! Reading and writing mesh files: OBJ (tobj), STL (binary and ASCII) and PLY
//! (ASCII and binary little-endian, with extra per-vertex scalars); reading
//! IFC building models (ifc-lite).
//!
//! Reading gives raw named meshes in metres ([`read_raw`]); [`load_model`]
//! adds hygiene. Every writer writes atomically (temporary file + rename).

mod ifc;
mod obj;
mod ply;
mod stl;

pub use obj::{read_written_obj, write_mtl, write_obj, ObjGroup};
pub use ply::write_ply;
pub use stl::write_stl;

use super::{prepare_element, BimIdentity, HygieneParams, Mesh, Model, UnreadableElement};
use crate::foundation::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Length unit of a mesh file; everything inside swarmcast is metres.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Unit {
    /// Millimetres.
    Mm,
    /// Centimetres.
    Cm,
    /// Metres.
    #[default]
    M,
}

impl Unit {
    /// Metres per file unit.
    pub fn to_metres(self) -> f64 {
        match self {
            Unit::Mm => 1e-3,
            Unit::Cm => 1e-2,
            Unit::M => 1.0,
        }
    }
}

/// File formats swarmcast reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Wavefront OBJ; each `o` or `g` is one element.
    Obj,
    /// STL, binary or ASCII; each ASCII `solid` is one element.
    Stl,
    /// PLY; one element.
    Ply,
    /// IFC (STEP); each building element with a representation is one
    /// element. Its units are the file's own.
    Ifc,
}

impl Format {
    /// The format a file name's extension says.
    pub fn of(path: &Path) -> Result<Format> {
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("obj") => Ok(Format::Obj),
            Some("stl") => Ok(Format::Stl),
            Some("ply") => Ok(Format::Ply),
            Some("ifc") => Ok(Format::Ifc),
            _ => Err(Error::parse(path, "unknown model format (expected .obj, .stl, .ply or .ifc)")),
        }
    }
}

/// A named mesh as read from a file, before hygiene.
#[derive(Debug, Clone, PartialEq)]
pub struct RawElement {
    /// Element name.
    pub name: String,
    /// Its mesh, in metres.
    pub mesh: Mesh,
    /// Where it came from in a BIM model (IFC input).
    pub bim: Option<BimIdentity>,
    /// Why its geometry could not be read (its mesh is then empty).
    pub unreadable: Option<String>,
}

impl RawElement {
    /// A mesh-file element: a name and its mesh.
    pub fn new(name: impl Into<String>, mesh: Mesh) -> RawElement {
        RawElement { name: name.into(), mesh, bim: None, unreadable: None }
    }
}

/// Reads a PLY file's vertices and their scalar properties (faces, if any,
/// too); a point cloud without faces is fine.
pub fn read_ply_points(path: &Path) -> Result<Mesh> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    ply::read(path, &bytes)
}

/// Reads a mesh file into named raw meshes, scaled to metres.
pub fn read_raw(path: &Path, unit: Unit) -> Result<Vec<RawElement>> {
    let format = Format::of(path)?;
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    read_raw_bytes(path, &bytes, format, unit)
}

/// Like [`read_raw`] for bytes already in memory; `path` names them in errors
/// and gives single-element formats their element name (the file stem).
pub fn read_raw_bytes(path: &Path, bytes: &[u8], format: Format, unit: Unit) -> Result<Vec<RawElement>> {
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "element".into());
    let mut elements = match format {
        Format::Obj => obj::read(path, bytes)?,
        Format::Stl => stl::read(path, bytes, &stem)?,
        Format::Ply => vec![RawElement::new(stem, ply::read(path, bytes)?)],
        Format::Ifc => ifc::read(path, bytes)?,
    };
    // IFC carries its own units; `unit` is for mesh files.
    let scale = if format == Format::Ifc { 1.0 } else { unit.to_metres() };
    if scale != 1.0 {
        for e in &mut elements {
            e.mesh.positions.iter_mut().for_each(|p| *p *= scale);
        }
    }
    if elements.iter().all(|e| e.mesh.triangles.is_empty() && e.unreadable.is_none()) {
        return Err(Error::NoElements { path: path.into() });
    }
    Ok(elements)
}

/// Reads a model and runs hygiene on every element; fails, naming every
/// defective element and all its defects, if any element is defective.
/// Elements of an IFC model whose geometry cannot be read are not
/// elements of the model; they are listed in [`Model::unreadable`].
pub fn load_model(path: &Path, unit: Unit, hygiene: &HygieneParams) -> Result<Model> {
    model_from_raw(path, read_raw(path, unit)?, hygiene)
}

/// Runs hygiene on raw elements read from `path`.
pub fn model_from_raw(path: &Path, raw: Vec<RawElement>, hygiene: &HygieneParams) -> Result<Model> {
    let mut elements = Vec::new();
    let mut failures = Vec::new();
    let mut unreadable = Vec::new();
    for r in raw {
        if let Some(reason) = &r.unreadable {
            unreadable.push(UnreadableElement {
                name: r.name.clone(),
                bim: r.bim.clone(),
                message: unreadable_message(&r, reason),
            });
            continue;
        }
        match prepare_element(&r.name, r.mesh, hygiene) {
            Ok(e) => elements.push(e.with_bim(r.bim)),
            Err(mut d) => {
                if let Some(bim) = &r.bim {
                    d.element = bim.label(&d.element);
                }
                failures.push(d)
            }
        }
    }
    if !failures.is_empty() {
        return Err(Error::InvalidElements { path: path.into(), elements: failures });
    }
    if elements.is_empty() {
        return Err(Error::NoReadableElements {
            path: path.into(),
            elements: unreadable.into_iter().map(|u| u.message).collect(),
        });
    }
    Ok(Model { source: path.into(), elements, unreadable })
}

/// `<name> (<IFC class> <GlobalId>): <reason>`.
pub fn unreadable_message(raw: &RawElement, reason: &str) -> String {
    match &raw.bim {
        Some(bim) => format!("{}: {reason}", bim.label(&raw.name)),
        None => format!("{}: {reason}", raw.name),
    }
}
