//! Wavefront OBJ through tobj; each `o` or `g` is one element.

use super::RawElement;
use crate::foundation::error::{Error, Result};
use crate::foundation::mesh::Mesh;
use crate::foundation::output::write_atomically;
use glam::DVec3;
use std::path::Path;

pub(super) fn read(path: &Path, bytes: &[u8]) -> Result<Vec<RawElement>> {
    let options =
        tobj::LoadOptions { triangulate: true, ignore_points: true, ignore_lines: true, ..Default::default() };
    let (models, _materials) = tobj::load_obj_buf(&mut &bytes[..], &options, |_| Err(tobj::LoadError::OpenFileFailed))
        .map_err(|e| Error::parse(path, diagnose(bytes).unwrap_or_else(|| format!("OBJ: {e}"))))?;
    // Consecutive runs of one object (tobj splits them at `usemtl`) form one element.
    let mut elements: Vec<RawElement> = Vec::new();
    for model in models {
        let m = &model.mesh;
        let mesh = Mesh::new(
            m.positions.chunks_exact(3).map(|p| DVec3::new(p[0], p[1], p[2])).collect(),
            m.indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
        );
        match elements.iter_mut().find(|e| e.name == model.name) {
            Some(e) => e.mesh.append(&mesh),
            None => elements.push(RawElement { name: model.name, mesh }),
        }
    }
    Ok(elements)
}

/// tobj's errors name no line; find the first face line that refers to a
/// vertex not defined before it, or that does not parse.
fn diagnose(bytes: &[u8]) -> Option<String> {
    let text = String::from_utf8_lossy(bytes);
    let mut vertices = 0i64;
    for (n, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => vertices += 1,
            Some("f") => {
                for word in words {
                    let index: i64 = match word.split('/').next().and_then(|i| i.parse().ok()) {
                        Some(i) => i,
                        None => return Some(format!("line {}: face corner '{word}' is not a vertex index", n + 1)),
                    };
                    let resolved = if index < 0 { vertices + index + 1 } else { index };
                    if resolved < 1 || resolved > vertices {
                        return Some(format!(
                            "line {}: face refers to vertex {index}, but only {vertices} vertices are defined before it",
                            n + 1
                        ));
                    }
                }
            }
            _ => {}
        }
    }
    None
}

/// One named group of an OBJ file, optionally with a material.
pub struct ObjGroup<'a> {
    /// Object name (`o` line).
    pub name: &'a str,
    /// Its mesh.
    pub mesh: &'a Mesh,
    /// Material name (`usemtl` line), defined in the file named by `mtllib`.
    pub material: Option<&'a str>,
}

/// Writes groups as one OBJ file, positions in metres with full precision.
pub fn write_obj(path: &Path, groups: &[ObjGroup<'_>], mtllib: Option<&str>) -> crate::foundation::error::Result<()> {
    write_atomically(path, |w| {
        writeln!(w, "# written by swarmcast {}; units: metres", env!("CARGO_PKG_VERSION"))?;
        if let Some(lib) = mtllib {
            writeln!(w, "mtllib {lib}")?;
        }
        let mut offset = 1u64;
        for g in groups {
            writeln!(w, "o {}", g.name)?;
            if let Some(m) = g.material {
                writeln!(w, "usemtl {m}")?;
            }
            for p in &g.mesh.positions {
                writeln!(w, "v {} {} {}", p.x, p.y, p.z)?;
            }
            for t in &g.mesh.triangles {
                let [a, b, c] = t.map(|i| i as u64 + offset);
                writeln!(w, "f {a} {b} {c}")?;
            }
            offset += g.mesh.positions.len() as u64;
        }
        Ok(())
    })
}

/// Writes an MTL file with one diffuse colour (0–1 RGB) per material.
pub fn write_mtl(path: &Path, materials: &[(&str, [f32; 3])]) -> crate::foundation::error::Result<()> {
    write_atomically(path, |w| {
        for (name, [r, g, b]) in materials {
            writeln!(w, "newmtl {name}\nKd {r} {g} {b}\nKa 0 0 0\nd 1\n")?;
        }
        Ok(())
    })
}
