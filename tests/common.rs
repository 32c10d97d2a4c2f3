//! Helpers shared by the test modules.
#![allow(dead_code)]

use glam::DVec3;
use std::path::{Path, PathBuf};
use swarmcast::foundation::mesh::{prepare_element, Element, HygieneParams, Mesh};

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn fixture(relative: &str) -> PathBuf {
    root().join("fixtures").join(relative)
}

/// A folder for a test's files: kept under `SWARMCAST_DUMP` when set,
/// otherwise a temporary folder removed with the returned guard.
pub struct Scratch {
    _temp: Option<tempfile::TempDir>,
    pub dir: PathBuf,
}

pub fn scratch(name: &str) -> Scratch {
    match std::env::var_os("SWARMCAST_DUMP") {
        Some(d) => {
            let dir = PathBuf::from(d).join(name);
            std::fs::create_dir_all(&dir).unwrap();
            Scratch { _temp: None, dir }
        }
        None => {
            let t = tempfile::tempdir().unwrap();
            let dir = t.path().to_path_buf();
            Scratch { _temp: Some(t), dir }
        }
    }
}

impl Scratch {
    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }
}

pub fn element(name: &str, mesh: Mesh) -> Element {
    prepare_element(name, mesh, &HygieneParams::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// A unit-ish cube subdivided into `n × n` quads per face (many coplanar
/// triangles and axis-aligned edges).
pub fn subdivided_box(min: DVec3, max: DVec3, n: usize) -> Mesh {
    let mut mesh = Mesh::default();
    let size = max - min;
    // Six faces: (normal axis, sign).
    for axis in 0..3 {
        for sign in [-1.0f64, 1.0] {
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            let base = mesh.positions.len() as u32;
            for j in 0..=n {
                for i in 0..=n {
                    let mut p = DVec3::ZERO;
                    p[axis] = if sign > 0.0 { max[axis] } else { min[axis] };
                    p[u] = min[u] + size[u] * i as f64 / n as f64;
                    p[v] = min[v] + size[v] * j as f64 / n as f64;
                    mesh.positions.push(p);
                }
            }
            let at = |i: usize, j: usize| base + (j * (n + 1) + i) as u32;
            for j in 0..n {
                for i in 0..n {
                    let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
                    if sign > 0.0 {
                        mesh.triangles.extend([[a, b, c], [a, c, d]]);
                    } else {
                        mesh.triangles.extend([[a, c, b], [a, d, c]]);
                    }
                }
            }
        }
    }
    mesh
}

pub fn assert_close(actual: f64, expected: f64, rel: f64, what: &str) {
    let err = (actual - expected).abs() / expected.abs().max(1e-300);
    assert!(err <= rel, "{what}: {actual} vs {expected} (relative error {err:.3e} > {rel:.1e})");
}

pub fn exists(p: &Path) -> bool {
    p.exists()
}

/// Triangles of several meshes bucketed in a uniform grid, for "is this
/// point on that surface" queries.
pub struct SurfaceIndex {
    cell: f64,
    buckets: std::collections::HashMap<[i64; 3], Vec<(usize, [DVec3; 3])>>,
}

impl SurfaceIndex {
    /// Triangles of `meshes` (tagged by index); `cell` must exceed the
    /// largest query tolerance (below 1e-5).
    pub fn new(meshes: &[&Mesh], cell: f64) -> Self {
        let mut buckets: std::collections::HashMap<[i64; 3], Vec<(usize, [DVec3; 3])>> = Default::default();
        for (tag, m) in meshes.iter().enumerate() {
            for t in 0..m.triangles.len() {
                let c = m.corners(t);
                let lo = c[0].min(c[1]).min(c[2]) - 1e-5;
                let hi = c[0].max(c[1]).max(c[2]) + 1e-5;
                let (a, b) = ((lo / cell).floor().as_i64vec3(), (hi / cell).floor().as_i64vec3());
                for x in a.x..=b.x {
                    for y in a.y..=b.y {
                        for z in a.z..=b.z {
                            buckets.entry([x, y, z]).or_default().push((tag, c));
                        }
                    }
                }
            }
        }
        SurfaceIndex { cell, buckets }
    }

    /// Whether `p` is within `tol` of a triangle of a mesh other than `skip`.
    pub fn near(&self, p: DVec3, tol: f64, skip: Option<usize>) -> bool {
        let k = (p / self.cell).floor().as_i64vec3();
        self.buckets
            .get(&[k.x, k.y, k.z])
            .is_some_and(|ts| ts.iter().any(|(tag, t)| Some(*tag) != skip && point_triangle_distance(p, *t) < tol))
    }
}

/// Distance from `p` to triangle `[a, b, c]` (Ericson, Real-Time Collision Detection 5.1.5).
pub fn point_triangle_distance(p: DVec3, [a, b, c]: [DVec3; 3]) -> f64 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return p.distance(a);
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return p.distance(b);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return p.distance(a + ab * (d1 / (d1 - d3)));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return p.distance(c);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return p.distance(a + ac * (d2 / (d2 - d6)));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return p.distance(b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6))));
    }
    let denom = 1.0 / (va + vb + vc);
    p.distance(a + ab * (vb * denom) + ac * (vc * denom))
}

/// The pipeline at a size a test affords: coarse voxels, thick formwork
/// walls and layers, a short orientation search, `variants` agent variants.
pub fn small_config(seed: u64, variants: usize) -> String {
    format!(
        "seed = {seed}\n[voxel]\nvoxel_size = 0.08\n[modularize]\nvariants = {variants}\n[print]\nhull_candidates = 8\n\
         sphere_candidates = 40\nrefine_best = 2\nformwork_candidates = 2\n[print.shell]\nwall_thickness_m = 0.012\n\
         [print.printer]\nextrusion_width_m = 0.006\nlayer_height_m = 0.004\n"
    )
}

/// A model file in `dir` holding the named elements of the sample model.
pub fn model_of(dir: &Scratch, file: &str, names: &[&str]) -> PathBuf {
    use swarmcast::foundation::mesh::io::{load_model, write_obj, ObjGroup, Unit};
    let model = load_model(&fixture("sample_model.obj"), Unit::M, &Default::default()).unwrap();
    let groups: Vec<ObjGroup> = names
        .iter()
        .map(|n| {
            let e = model.element(n).unwrap();
            ObjGroup { name: e.name(), mesh: e.mesh(), material: None }
        })
        .collect();
    let path = dir.path(file);
    write_obj(&path, &groups, None).unwrap();
    path
}

/// A command's stdout and stderr, for assertion messages.
pub fn text(o: &std::process::Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// Every file under `dir` (hidden ones too), relative, sorted.
pub fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p.strip_prefix(dir).unwrap().to_path_buf());
            }
        }
    }
    out.sort();
    out
}
