//! PLY, ASCII and binary little-endian. Vertex properties other than x, y, z
//! are kept as [`VertexScalar`]s; polygons are fan-triangulated.

use crate::foundation::error::{Error, Result};
use crate::foundation::mesh::{Mesh, VertexScalar};
use crate::foundation::output::write_atomically;
use glam::DVec3;
use std::path::Path;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Option<Scalar> {
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }
    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }
    fn decode(self, b: &[u8]) -> f64 {
        match self {
            Scalar::I8 => b[0] as i8 as f64,
            Scalar::U8 => b[0] as f64,
            Scalar::I16 => i16::from_le_bytes([b[0], b[1]]) as f64,
            Scalar::U16 => u16::from_le_bytes([b[0], b[1]]) as f64,
            Scalar::I32 => i32::from_le_bytes(b[..4].try_into().unwrap()) as f64,
            Scalar::U32 => u32::from_le_bytes(b[..4].try_into().unwrap()) as f64,
            Scalar::F32 => f32::from_le_bytes(b[..4].try_into().unwrap()) as f64,
            Scalar::F64 => f64::from_le_bytes(b[..8].try_into().unwrap()),
        }
    }
}

#[derive(Debug, Clone)]
enum Property {
    Scalar { name: String, ty: Scalar },
    List { name: String, count: Scalar, item: Scalar },
}

#[derive(Debug, Clone)]
struct ElementDecl {
    name: String,
    count: usize,
    properties: Vec<Property>,
}

/// Reads values one at a time from an ASCII or binary body.
enum Body<'a> {
    Ascii { words: std::str::SplitAsciiWhitespace<'a> },
    Binary { bytes: &'a [u8], at: usize },
}

impl Body<'_> {
    fn next(&mut self, ty: Scalar) -> std::result::Result<f64, String> {
        match self {
            Body::Ascii { words } => {
                let w = words.next().ok_or("file ends early (its header declares more)")?;
                w.parse::<f64>().map_err(|_| format!("'{w}' is not a number"))
            }
            Body::Binary { bytes, at } => {
                let end = *at + ty.size();
                let slice = bytes
                    .get(*at..end)
                    .ok_or_else(|| format!("file ends early at byte {at} (its header declares more)"))?;
                *at = end;
                Ok(ty.decode(slice))
            }
        }
    }
}

/// Parses the header: whether the body is binary, the elements, and the
/// byte where the body starts. Errors name the header line.
fn parse_header(bytes: &[u8]) -> std::result::Result<(bool, Vec<ElementDecl>, usize), String> {
    let mut lines = bytes.split_inclusive(|&b| b == b'\n');
    let mut consumed = 0;
    let mut number = 0;
    let mut next_line = || -> Option<std::result::Result<(usize, &str), String>> {
        let raw = lines.next()?;
        let start = consumed;
        consumed += raw.len();
        number += 1;
        Some(match std::str::from_utf8(raw) {
            Ok(l) => Ok((number, l.trim_end_matches(['\n', '\r']).trim())),
            Err(_) => Err(format!(
                "PLY header line {number} (from byte {start}) is not text: is its 'end_header' line missing?"
            )),
        })
    };
    if !matches!(next_line(), Some(Ok((_, "ply")))) {
        return Err("not a PLY file: it does not start with the line 'ply'".into());
    }
    let mut binary = None;
    let mut elements: Vec<ElementDecl> = Vec::new();
    loop {
        let (n, line) = next_line().ok_or("PLY header has no 'end_header' line")??;
        let bad = |detail: String| format!("PLY header line {n}: {detail}");
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            ["end_header"] => break,
            ["format", "ascii", _] => binary = Some(false),
            ["format", "binary_little_endian", _] => binary = Some(true),
            ["format", other, _] => {
                return Err(bad(format!("PLY format '{other}' is not supported (use ascii or binary_little_endian)")))
            }
            ["comment", ..] | ["obj_info", ..] | [] => {}
            ["element", name, count] => elements.push(ElementDecl {
                name: name.to_string(),
                count: count.parse().map_err(|_| bad(format!("element count '{count}' is not a whole number")))?,
                properties: Vec::new(),
            }),
            ["property", "list", count, item, name] => {
                let e = elements.last_mut().ok_or_else(|| bad("property before any element".into()))?;
                let count = Scalar::parse(count).ok_or_else(|| bad(format!("unknown type '{count}'")))?;
                let item = Scalar::parse(item).ok_or_else(|| bad(format!("unknown type '{item}'")))?;
                e.properties.push(Property::List { name: name.to_string(), count, item });
            }
            ["property", ty, name] => {
                let e = elements.last_mut().ok_or_else(|| bad("property before any element".into()))?;
                let ty = Scalar::parse(ty).ok_or_else(|| bad(format!("unknown type '{ty}'")))?;
                e.properties.push(Property::Scalar { name: name.to_string(), ty });
            }
            _ => {
                let shown: String = line.chars().take(60).collect();
                return Err(bad(format!("'{}' is not a PLY header statement", shown.escape_debug())));
            }
        }
    }
    Ok((binary.ok_or("PLY header has no 'format' line")?, elements, consumed))
}

pub(super) fn read(path: &Path, bytes: &[u8]) -> Result<Mesh> {
    let err = |detail: String| Error::parse(path, format!("PLY: {detail}"));
    let (binary, decls, body_start) = parse_header(bytes).map_err(|detail| Error::parse(path, detail))?;
    let mut body = if binary {
        Body::Binary { bytes, at: body_start }
    } else {
        let body = &bytes[body_start..];
        let text = std::str::from_utf8(body).map_err(|e| {
            let at = body_start + e.valid_up_to();
            let line = bytes[..at].iter().filter(|&&b| b == b'\n').count() + 1;
            err(format!("the ASCII body is not text: byte {at} (line {line}) is not UTF-8"))
        })?;
        Body::Ascii { words: text.split_ascii_whitespace() }
    };
    let mut seen = std::collections::HashSet::new();
    for decl in &decls {
        if !seen.insert(decl.name.as_str()) {
            return Err(err(format!("element '{}' is declared twice", decl.name)));
        }
        let mut names = std::collections::HashSet::new();
        for p in &decl.properties {
            let (Property::Scalar { name, .. } | Property::List { name, .. }) = p;
            if !names.insert(name.as_str()) {
                return Err(err(format!("element '{}' has property '{name}' twice", decl.name)));
            }
        }
    }
    let mut mesh = Mesh::default();
    for decl in &decls {
        match decl.name.as_str() {
            "vertex" => read_vertices(decl, &mut body, &mut mesh).map_err(err)?,
            "face" => read_faces(decl, &mut body, &mut mesh).map_err(err)?,
            _ => skip(decl, &mut body).map_err(err)?,
        }
    }
    Ok(mesh)
}

fn read_vertices(decl: &ElementDecl, body: &mut Body, mesh: &mut Mesh) -> std::result::Result<(), String> {
    let mut xyz = [None; 3];
    for (i, p) in decl.properties.iter().enumerate() {
        match p {
            Property::Scalar { name, .. } => match name.as_str() {
                "x" => xyz[0] = Some(i),
                "y" => xyz[1] = Some(i),
                "z" => xyz[2] = Some(i),
                _ => mesh.scalars.push(VertexScalar { name: name.clone(), values: Vec::new() }),
            },
            Property::List { name, .. } => return Err(format!("list property '{name}' on vertices is not supported")),
        }
    }
    let [Some(ix), Some(iy), Some(iz)] = xyz else { return Err("vertices need x, y and z".into()) };
    let mut row = vec![0.0; decl.properties.len()];
    for v in 0..decl.count {
        for (slot, p) in row.iter_mut().zip(&decl.properties) {
            let Property::Scalar { ty, .. } = p else { unreachable!() };
            *slot = body.next(*ty).map_err(|e| format!("vertex {v} of {}: {e}", decl.count))?;
        }
        mesh.positions.push(DVec3::new(row[ix], row[iy], row[iz]));
        let extras = row.iter().enumerate().filter(|(i, _)| ![ix, iy, iz].contains(i));
        for (s, (_, &value)) in mesh.scalars.iter_mut().zip(extras) {
            s.values.push(value);
        }
    }
    Ok(())
}

fn read_faces(decl: &ElementDecl, body: &mut Body, mesh: &mut Mesh) -> std::result::Result<(), String> {
    let rows = decl.count;
    let has_indices = decl
        .properties
        .iter()
        .any(|p| matches!(p, Property::List { name, .. } if name == "vertex_indices" || name == "vertex_index"));
    if rows > 0 && !has_indices {
        return Err(format!("element 'face' declares {rows} faces but has no 'vertex_indices' list property"));
    }
    for f in 0..rows {
        for p in &decl.properties {
            match p {
                Property::List { name, count, item } if name == "vertex_indices" || name == "vertex_index" => {
                    let n = body.next(*count).map_err(|e| format!("face {f} of {rows}: {e}"))?;
                    if !(0.0..=1024.0).contains(&n) || n.fract() != 0.0 {
                        return Err(format!(
                            "face {f} of {rows}: corner count {n} is not a whole number from 3 to 1024"
                        ));
                    }
                    let n = n as usize;
                    let mut corners = Vec::new();
                    for _ in 0..n {
                        let i = body.next(*item).map_err(|e| format!("face {f} of {rows}: {e}"))?;
                        if !(0.0..u32::MAX as f64).contains(&i) || i.fract() != 0.0 {
                            return Err(format!("face {f} of {rows}: vertex index {i} is not a valid index"));
                        }
                        corners.push(i as u32);
                    }
                    if n < 3 {
                        return Err(format!("face {f} of {rows} has {n} corners, at least 3 are needed"));
                    }
                    for k in 1..n - 1 {
                        mesh.triangles.push([corners[0], corners[k], corners[k + 1]]);
                    }
                }
                other => skip_property(other, body).map_err(|e| format!("face {f} of {rows}: {e}"))?,
            }
        }
    }
    Ok(())
}

fn skip_property(p: &Property, body: &mut Body) -> std::result::Result<(), String> {
    match p {
        Property::Scalar { ty, .. } => body.next(*ty).map(|_| ()),
        Property::List { count, item, .. } => {
            let n = body.next(*count)? as usize;
            (0..n).try_for_each(|_| body.next(*item).map(|_| ()))
        }
    }
}

fn skip(decl: &ElementDecl, body: &mut Body) -> std::result::Result<(), String> {
    if decl.properties.is_empty() {
        return Ok(());
    }
    for row in 0..decl.count {
        decl.properties
            .iter()
            .try_for_each(|p| skip_property(p, body))
            .map_err(|e| format!("{} {row} of {}: {e}", decl.name, decl.count))?;
    }
    Ok(())
}

/// Writes a binary little-endian PLY: positions (double), optional per-vertex
/// colours (uchar red, green, blue) and every scalar of the mesh (float).
pub fn write_ply(path: &Path, mesh: &Mesh, colors: Option<&[[u8; 3]]>) -> Result<()> {
    if let Some(c) = colors {
        assert_eq!(c.len(), mesh.positions.len(), "one colour per vertex");
    }
    write_atomically(path, |w| {
        let mut header = format!(
            "ply\nformat binary_little_endian 1.0\ncomment written by swarmcast {}; units: metres\nelement vertex {}\nproperty double x\nproperty double y\nproperty double z\n",
            env!("CARGO_PKG_VERSION"),
            mesh.positions.len()
        );
        if colors.is_some() {
            header += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
        }
        for s in &mesh.scalars {
            header += &format!("property float {}\n", s.name);
        }
        header +=
            &format!("element face {}\nproperty list uchar uint vertex_indices\nend_header\n", mesh.triangles.len());
        w.write_all(header.as_bytes())?;
        for (v, p) in mesh.positions.iter().enumerate() {
            for c in p.to_array() {
                w.write_all(&c.to_le_bytes())?;
            }
            if let Some(colors) = colors {
                w.write_all(&colors[v])?;
            }
            for s in &mesh.scalars {
                w.write_all(&(s.values[v] as f32).to_le_bytes())?;
            }
        }
        for t in &mesh.triangles {
            w.write_all(&[3])?;
            for i in t {
                w.write_all(&i.to_le_bytes())?;
            }
        }
        Ok(())
    })
}
