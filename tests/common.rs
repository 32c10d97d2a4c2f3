//! Helpers shared by the test modules.
#![allow(dead_code)]

use glam::DVec3;
use std::path::{Path, PathBuf};
use swarmcast::mesh::{Mesh, HygieneParams, prepare_element, Element};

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
