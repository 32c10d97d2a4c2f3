//! Reading and writing mesh files: OBJ (tobj), STL (binary and ASCII) and PLY
//! (ASCII and binary little-endian, with extra per-vertex scalars).
//!
//! Reading gives raw named meshes in metres ([`read_raw`]); [`load_model`]
//! adds hygiene. Every writer writes atomically (temporary file + rename).

mod obj;
mod ply;
mod stl;

pub use obj::{read_written_obj, write_mtl, write_obj, ObjGroup};
pub use ply::write_ply;
pub use stl::write_stl;

use super::{prepare_element, HygieneParams, Mesh, Model};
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
}

impl Format {
    /// The format a file name's extension says.
    pub fn of(path: &Path) -> Result<Format> {
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("obj") => Ok(Format::Obj),
            Some("stl") => Ok(Format::Stl),
            Some("ply") => Ok(Format::Ply),
            _ => Err(Error::parse(path, "unknown mesh format (expected .obj, .stl or .ply)")),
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
        Format::Ply => vec![RawElement { name: stem, mesh: ply::read(path, bytes)? }],
    };
    let scale = unit.to_metres();
    if scale != 1.0 {
        for e in &mut elements {
            e.mesh.positions.iter_mut().for_each(|p| *p *= scale);
        }
    }
    if elements.iter().all(|e| e.mesh.triangles.is_empty()) {
        return Err(Error::NoElements { path: path.into() });
    }
    Ok(elements)
}

/// Reads a model and runs hygiene on every element; fails, naming every
/// defective element and all its defects, if any element is defective.
pub fn load_model(path: &Path, unit: Unit, hygiene: &HygieneParams) -> Result<Model> {
    model_from_raw(path, read_raw(path, unit)?, hygiene)
}

/// Runs hygiene on raw elements read from `path`.
pub fn model_from_raw(path: &Path, raw: Vec<RawElement>, hygiene: &HygieneParams) -> Result<Model> {
    let results: Vec<_> = raw.into_iter().map(|r| prepare_element(&r.name, r.mesh, hygiene)).collect();
    let mut elements = Vec::new();
    let mut failures = Vec::new();
    for r in results {
        match r {
            Ok(e) => elements.push(e),
            Err(d) => failures.push(d),
        }
    }
    if !failures.is_empty() {
        return Err(Error::InvalidElements { path: path.into(), elements: failures });
    }
    Ok(Model { source: path.into(), elements })
}
