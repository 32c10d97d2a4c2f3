//! Wavefront OBJ through tobj; each `o` or `g` is one element.

use super::RawElement;
use crate::foundation::error::{Error, Result};
use crate::foundation::mesh::Mesh;
use crate::foundation::output::write_atomically;
use glam::DVec3;
use std::collections::HashMap;
use std::path::Path;

pub(super) fn read(path: &Path, bytes: &[u8]) -> Result<Vec<RawElement>> {
    let text = text_of(bytes).map_err(|detail| Error::parse(path, detail))?;
    let checked = check(text).map_err(|detail| Error::parse(path, detail))?;
    let options =
        tobj::LoadOptions { triangulate: true, ignore_points: true, ignore_lines: true, ..Default::default() };
    let (models, _materials) =
        tobj::load_obj_buf(&mut checked.text.as_bytes(), &options, |_| Err(tobj::LoadError::OpenFileFailed)).map_err(
            |e| {
                let detail = match e {
                    // `check` allows a face to use a vertex defined later in the
                    // file; tobj resolves it only up to the end of its object.
                    tobj::LoadError::FaceVertexOutOfBounds => "OBJ: a face refers to a vertex defined only after \
                        the next 'o' or 'g' line (define vertices before the faces that use them)"
                        .to_string(),
                    e => format!("OBJ: {e}"),
                };
                Error::parse(path, detail)
            },
        )?;
    // Runs of one object (tobj starts a new one at every `o`/`g`) form one
    // element; an object without faces (a trailing `g`) is no element.
    let mut elements: Vec<RawElement> = Vec::new();
    let mut by_name: HashMap<String, usize> = HashMap::new();
    for model in models.into_iter().filter(|m| !m.mesh.indices.is_empty()) {
        let m = &model.mesh;
        let mesh = Mesh::new(
            m.positions.chunks_exact(3).map(|p| DVec3::new(p[0], p[1], p[2])).collect(),
            m.indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
        );
        match by_name.get(&model.name) {
            Some(&i) => elements[i].mesh.append(&mesh),
            None => {
                by_name.insert(model.name.clone(), elements.len());
                elements.push(RawElement::new(model.name, mesh));
            }
        }
    }
    if elements.is_empty() {
        if let Some((line, statement)) = checked.first_unknown {
            return Err(Error::parse(
                path,
                format!("not an OBJ file: it has no faces, and line {line} ('{statement}') is not an OBJ statement"),
            ));
        }
    }
    Ok(elements)
}

/// The file as text: UTF-8 (a byte-order mark is skipped) without NUL bytes;
/// otherwise where it stops being text.
fn text_of(bytes: &[u8]) -> std::result::Result<&str, String> {
    if bytes.starts_with(&[0xFF, 0xFE]) || bytes.starts_with(&[0xFE, 0xFF]) {
        return Err("not a text OBJ file: it is UTF-16 text (save it as UTF-8)".into());
    }
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let valid = match std::str::from_utf8(bytes) {
        Ok(_) => bytes.len(),
        Err(e) => e.valid_up_to(),
    };
    let nul = bytes[..valid].iter().position(|&b| b == 0);
    let at = |i: usize| {
        let before = &bytes[..i];
        let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
        let line_start = before.iter().rposition(|&b| b == b'\n').map_or(0, |p| p + 1);
        // Characters, not bytes: the text before `i` is valid UTF-8.
        let column = std::str::from_utf8(&before[line_start..]).map_or(0, |s| s.chars().count()) + 1;
        (line, column)
    };
    if let Some(i) = nul {
        let (line, column) = at(i);
        return Err(format!(
            "not a text OBJ file: byte {i} (line {line}, column {column}) is a NUL (binary data or UTF-16 text)"
        ));
    }
    if valid < bytes.len() {
        let (line, column) = at(valid);
        return Err(format!("not a text OBJ file: byte {valid} (line {line}, column {column}) is not UTF-8 text"));
    }
    Ok(std::str::from_utf8(bytes).expect("checked above"))
}

/// OBJ text reduced to what swarmcast reads, for tobj.
struct Checked {
    /// One line per line of the file: `v x y z [w]`, `f` with vertex
    /// indices only, `o`/`g` names; every other line blank.
    text: String,
    /// The first line that is not an OBJ statement, with (the start of) its text.
    first_unknown: Option<(usize, String)>,
}

/// OBJ statements swarmcast skips (textures, normals, free-form geometry,
/// materials, smoothing, rendering attributes).
const SKIPPED: &str = "vt vn vp l p s mtllib usemtl cstype deg bmat step curv curv2 surf parm trim hole scrv sp end \
                       con mg lod usemap maplib shadow_obj trace_obj ctech stech";

/// Checks every vertex and face line swarmcast uses, naming the line, and
/// keeps of each only what tobj needs: a face corner `v/vt/vn` becomes `v`
/// (swarmcast reads positions only, and tobj does not check texture and
/// normal indices), colours after a vertex are dropped.
fn check(text: &str) -> std::result::Result<Checked, String> {
    use std::fmt::Write;
    let total = text.lines().filter(|l| l.split_whitespace().next() == Some("v")).count() as i64;
    let mut out = String::with_capacity(text.len());
    let mut vertices = 0i64;
    let mut first_unknown = None;
    for (n, line) in text.lines().enumerate() {
        let n = n + 1;
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => {
                let values: Vec<&str> = words.collect();
                let number = |w: &str| {
                    w.parse::<f64>()
                        .map_err(|_| format!("OBJ line {n}: vertex coordinate '{}' is not a number", snippet(w)))
                };
                if values.len() < 3 {
                    return Err(format!("OBJ line {n}: a vertex needs 3 coordinates (x y z), found {}", values.len()));
                }
                for w in &values[..3] {
                    number(w)?;
                }
                out.push_str("v ");
                out.push_str(&values[..3].join(" "));
                if values.len() == 4 {
                    // x y z w: tobj divides by the weight.
                    if number(values[3])? == 0.0 {
                        return Err(format!("OBJ line {n}: vertex weight w is 0"));
                    }
                    out.push(' ');
                    out.push_str(values[3]);
                }
                vertices += 1;
            }
            Some("f") => {
                out.push('f');
                let mut corners = 0;
                for word in words {
                    let first = word.split('/').next().unwrap_or("");
                    let index: i64 = first
                        .parse()
                        .map_err(|_| format!("OBJ line {n}: face corner '{}' is not a vertex index", snippet(word)))?;
                    let resolved = if index < 0 { vertices.saturating_add(index).saturating_add(1) } else { index };
                    if resolved < 1 || resolved > total {
                        let defined = if total == vertices {
                            format!("only {vertices} vertices are defined before it")
                        } else {
                            format!("the file defines only {total} vertices")
                        };
                        return Err(format!("OBJ line {n}: face refers to vertex {index}, but {defined}"));
                    }
                    write!(out, " {resolved}").expect("writing to a String");
                    corners += 1;
                }
                if corners == 0 {
                    return Err(format!("OBJ line {n}: a face needs corners, found none"));
                }
            }
            Some(word @ ("o" | "g")) => {
                // tobj names the object after the rest of the line.
                let name = line.trim_start()[word.len()..].trim();
                out.push_str(word);
                out.push(' ');
                out.push_str(name);
            }
            None => {}
            Some(word) if word.starts_with('#') || SKIPPED.split_whitespace().any(|w| w == word) => {}
            Some(_) if first_unknown.is_none() => first_unknown = Some((n, snippet(line.trim()))),
            Some(_) => {}
        }
        out.push('\n');
    }
    Ok(Checked { text: out, first_unknown })
}

/// The start of `text`, at most 40 characters, control characters escaped.
fn snippet(text: &str) -> String {
    let mut s: String = text.chars().take(40).collect::<String>().escape_debug().to_string();
    if text.chars().nth(40).is_some() {
        s.push('…');
    }
    s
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

/// Reads back an OBJ of one group that [`write_obj`] wrote: its positions
/// to the bit (they were written in Rust's shortest round-trip form) and
/// its triangles in order, nothing welded or repaired. For files of
/// swarmcast's own output only (a run's modules, merged or resumed); any
/// other line than a comment, `o`, `usemtl`, `mtllib`, `v` and `f` with
/// three indices is an error naming the line.
pub fn read_written_obj(path: &Path) -> Result<Mesh> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut mesh = Mesh::default();
    for (n, line) in text.lines().enumerate() {
        let bad = || Error::Io {
            path: path.into(),
            source: std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!("line {}: `{line}` is not a line swarmcast writes", n + 1),
            ),
        };
        let mut words = line.split_ascii_whitespace();
        match words.next() {
            Some("v") => {
                let xyz: Vec<f64> = words.map(str::parse).collect::<std::result::Result<_, _>>().map_err(|_| bad())?;
                let [x, y, z] = xyz[..] else { return Err(bad()) };
                mesh.positions.push(DVec3::new(x, y, z));
            }
            Some("f") => {
                let abc: Vec<u32> = words.map(str::parse).collect::<std::result::Result<_, _>>().map_err(|_| bad())?;
                let [a, b, c] = abc[..] else { return Err(bad()) };
                let n = mesh.positions.len() as u32;
                if [a, b, c].iter().any(|&i| i == 0 || i > n) {
                    return Err(bad());
                }
                mesh.triangles.push([a - 1, b - 1, c - 1]);
            }
            None | Some("o" | "usemtl" | "mtllib") => {}
            Some(w) if w.starts_with('#') => {}
            Some(_) => return Err(bad()),
        }
    }
    Ok(mesh)
}
