//! STL, binary and ASCII. Corners are stored per triangle; hygiene welds them.

use super::RawElement;
use crate::foundation::error::{Error, Result};
use crate::foundation::mesh::Mesh;
use crate::foundation::output::write_atomically;
use glam::DVec3;
use std::path::Path;

const HEADER: usize = 80;
const RECORD: usize = 50;

pub(super) fn read(path: &Path, bytes: &[u8], stem: &str) -> Result<Vec<RawElement>> {
    let len = bytes.len() as u64;
    let declared = (bytes.len() >= HEADER + 4)
        .then(|| u32::from_le_bytes([bytes[HEADER], bytes[HEADER + 1], bytes[HEADER + 2], bytes[HEADER + 3]]));
    // u32 × 50 + 84 always fits a u64.
    let binary_size = declared.map(|n| (HEADER + 4) as u64 + u64::from(n) * RECORD as u64);
    if binary_size == Some(len) {
        return Ok(vec![RawElement::new(stem, read_binary(bytes))]);
    }
    let text = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let starts_solid = text.trim_ascii_start().get(..5).is_some_and(|w| w.eq_ignore_ascii_case(b"solid"));
    let utf8 = std::str::from_utf8(text);
    if let (true, Ok(text)) = (starts_solid, &utf8) {
        return read_ascii(path, text, stem);
    }
    let (Some(n), Some(size)) = (declared, binary_size) else {
        return Err(Error::parse(
            path,
            format!(
                "not an STL file swarmcast can read: it does not start with 'solid' (ASCII STL), and at {len} bytes \
                 it is too short for a binary STL (at least 84 bytes)"
            ),
        ));
    };
    if looks_binary(bytes, size, len) {
        let detail = if size > len {
            let whole = (len - (HEADER + 4) as u64) / RECORD as u64;
            let partial = (len - (HEADER + 4) as u64) % RECORD as u64;
            let at = match (whole, partial) {
                (0, 0) => "after the header".to_string(),
                (k, 0) => format!("after triangle {k} of {n}"),
                (k, _) => format!("in triangle {} of {n}", k + 1),
            };
            format!("binary STL declares {n} triangles ({size} bytes) but the file has {len} bytes (truncated?): it ends {at}")
        } else {
            format!(
                "binary STL declares {n} triangles ({size} bytes) but the file has {len} bytes ({} bytes too many)",
                len - size
            )
        };
        return Err(Error::parse(path, detail));
    }
    let binary = format!("as binary STL bytes 80–83 declare {n} triangles ({size} bytes) but the file has {len} bytes");
    let detail = match (starts_solid, utf8) {
        (true, Err(e)) => {
            let at = e.valid_up_to();
            let line = text[..at].iter().filter(|&&b| b == b'\n').count() + 1;
            let at = at + (bytes.len() - text.len());
            format!(
                "not an STL file swarmcast can read: it starts with 'solid' like an ASCII STL, but byte {at} \
                 (line {line}) is not UTF-8 text, and {binary}"
            )
        }
        _ => format!("not an STL file swarmcast can read: it does not start with 'solid' (ASCII STL), and {binary}"),
    };
    Err(Error::parse(path, detail))
}

/// Whether a binary STL of the wrong length (`size` declared, `len` found)
/// is a damaged binary STL rather than something else: at least a
/// thousandth of what it declares is there, and its first records hold
/// finite coordinates of plausible size.
fn looks_binary(bytes: &[u8], size: u64, len: u64) -> bool {
    let records = bytes[HEADER + 4..].chunks_exact(RECORD).take(4);
    size <= 1024 * len
        && records.into_iter().all(|r| {
            r[..48].chunks_exact(4).all(|c| {
                let v = f32::from_le_bytes([c[0], c[1], c[2], c[3]]).abs();
                v == 0.0 || (1e-30..1e9).contains(&v)
            })
        })
}

fn read_binary(bytes: &[u8]) -> Mesh {
    let mut mesh = Mesh::default();
    for record in bytes[HEADER + 4..].chunks_exact(RECORD) {
        let f = |i: usize| f32::from_le_bytes(record[i..i + 4].try_into().unwrap()) as f64;
        let base = mesh.positions.len() as u32;
        for corner in 0..3 {
            let o = 12 + corner * 12;
            mesh.positions.push(DVec3::new(f(o), f(o + 4), f(o + 8)));
        }
        mesh.triangles.push([base, base + 1, base + 2]);
    }
    mesh
}

fn read_ascii(path: &Path, text: &str, stem: &str) -> Result<Vec<RawElement>> {
    let mut elements: Vec<RawElement> = Vec::new();
    let mut current: Option<RawElement> = None;
    let mut corners: Vec<DVec3> = Vec::new();
    let err = |line: usize, what: String| Error::parse(path, format!("ASCII STL line {line}: {what}"));
    for (n, line) in text.lines().enumerate() {
        let n = n + 1;
        let mut words = line.split_whitespace();
        // Keywords are matched case-insensitively (some exporters write SOLID, FACET, VERTEX).
        let keyword = words.next().map(str::to_ascii_lowercase);
        match keyword.as_deref() {
            Some("solid") => {
                if current.is_some() {
                    return Err(err(n, "'solid' inside a solid (missing 'endsolid')".into()));
                }
                let name: Vec<&str> = words.collect();
                let name = if name.is_empty() { stem.to_string() } else { name.join(" ") };
                current = Some(RawElement::new(name, Mesh::default()));
            }
            Some("vertex") => {
                let values: Vec<f64> = words
                    .map(|w| w.parse::<f64>().map_err(|_| err(n, format!("'{w}' is not a number"))))
                    .collect::<Result<_>>()?;
                if values.len() != 3 {
                    return Err(err(n, format!("vertex needs 3 coordinates, found {}", values.len())));
                }
                corners.push(DVec3::new(values[0], values[1], values[2]));
            }
            Some("endloop") => {
                if corners.len() != 3 {
                    return Err(err(n, format!("a facet needs 3 vertices, found {}", corners.len())));
                }
                let e = current.as_mut().ok_or_else(|| err(n, "facet outside 'solid'".into()))?;
                let base = e.mesh.positions.len() as u32;
                e.mesh.positions.append(&mut corners);
                e.mesh.triangles.push([base, base + 1, base + 2]);
            }
            Some("endsolid") => {
                elements.push(current.take().ok_or_else(|| err(n, "'endsolid' without 'solid'".into()))?);
            }
            Some("facet") => {
                if !corners.is_empty() {
                    return Err(err(n, format!("'facet' after {} stray vertices", corners.len())));
                }
            }
            Some("outer" | "endfacet") | None => {}
            Some(other) => return Err(err(n, format!("unexpected '{other}'"))),
        }
    }
    if let Some(open) = current {
        return Err(Error::parse(path, format!("ASCII STL ends inside solid '{}' (missing 'endsolid')", open.name)));
    }
    Ok(elements)
}

/// Writes a binary STL (f32 coordinates, facet normals computed).
pub fn write_stl(path: &Path, mesh: &Mesh) -> Result<()> {
    write_atomically(path, |w| {
        let mut header = [0u8; HEADER];
        let text = b"binary STL written by swarmcast";
        header[..text.len()].copy_from_slice(text);
        w.write_all(&header)?;
        w.write_all(&(mesh.triangles.len() as u32).to_le_bytes())?;
        for t in 0..mesh.triangles.len() {
            let n = mesh.triangle_normal(t).normalize_or_zero();
            for v in std::iter::once(n).chain(mesh.corners(t)) {
                for c in v.to_array() {
                    w.write_all(&(c as f32).to_le_bytes())?;
                }
            }
            w.write_all(&[0, 0])?;
        }
        Ok(())
    })
}
