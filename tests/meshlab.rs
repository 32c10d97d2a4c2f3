//! Written meshes, validated by MeshLab itself (pymeshlab).

use crate::common::*;
use glam::DVec3;
use std::path::PathBuf;
use std::process::Command;
use swarmcast::foundation::mesh::io::{load_model, write_obj, write_ply, write_stl, ObjGroup, Unit};
use swarmcast::foundation::mesh::HygieneParams;
use swarmcast::foundation::shapes::{box_mesh, cylinder};
use swarmcast::foundation::solid::Solid;

pub struct Verdict {
    pub file: String,
    pub two_manifold: bool,
    pub boundary_edges: i64,
    pub components: i64,
    pub volume: Option<f64>,
}

impl Verdict {
    /// One closed two-manifold piece.
    pub fn is_closed_piece(&self) -> bool {
        self.two_manifold && self.boundary_edges == 0 && self.components == 1
    }
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(
            f,
            "{}: MeshLab: two-manifold {}, {} boundary edges, {} components",
            self.file, self.two_manifold, self.boundary_edges, self.components
        )
    }
}

pub fn meshlab(files: &[PathBuf]) -> Vec<Verdict> {
    let out = Command::new("python3")
        .arg(root().join("tests/meshlab_check.py"))
        .args(files)
        .output()
        .expect("python3 not found");
    assert!(
        out.status.success(),
        "pymeshlab check failed (run scripts/setup to install pymeshlab):\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    json.as_array()
        .unwrap()
        .iter()
        .map(|v| Verdict {
            file: v["file"].as_str().unwrap().to_string(),
            two_manifold: v["two_manifold"].as_bool().unwrap(),
            boundary_edges: v["boundary_edges"].as_i64().unwrap(),
            components: v["components"].as_i64().unwrap(),
            volume: v["volume"].as_f64(),
        })
        .collect()
}

#[test]
fn boolean_results_pass_meshlab_in_every_format() {
    let dir = scratch("meshlab_boolean");
    let cube = Solid::from_mesh(&box_mesh(DVec3::splat(-1.0), DVec3::splat(1.0)), "cube").unwrap();
    let drill = Solid::from_mesh(&cylinder(DVec3::new(0.0, 0.0, -2.0), 0.5, 4.0, 48), "drill").unwrap();
    let drilled = cube.difference(&drill, "drilled").unwrap();
    let mesh = drilled.to_mesh().unwrap();
    let files = [dir.path("drilled.obj"), dir.path("drilled.stl"), dir.path("drilled.ply")];
    write_obj(&files[0], &[ObjGroup { name: "drilled", mesh: &mesh, material: None }], None).unwrap();
    write_stl(&files[1], &mesh).unwrap();
    write_ply(&files[2], &mesh, None).unwrap();
    for v in meshlab(&files) {
        assert!(v.two_manifold, "{}", v.file);
        assert_eq!(v.boundary_edges, 0, "{}", v.file);
        assert_eq!(v.components, 1, "{}", v.file);
        let volume = v.volume.unwrap_or_else(|| panic!("{}: MeshLab finds no volume (open mesh)", v.file));
        assert_close(volume, drilled.volume(), 1e-6, &v.file);
    }
}

#[test]
fn every_sample_element_passes_meshlab() {
    let dir = scratch("meshlab_sample");
    let model = load_model(&fixture("sample_model.obj"), Unit::M, &HygieneParams::default()).unwrap();
    let mut files = Vec::new();
    for e in &model.elements {
        let obj = dir.path(&format!("{}.obj", e.name()));
        write_obj(&obj, &[ObjGroup { name: e.name(), mesh: e.mesh(), material: None }], None).unwrap();
        let stl = dir.path(&format!("{}.stl", e.name()));
        write_stl(&stl, e.mesh()).unwrap();
        files.extend([obj, stl]);
    }
    let verdicts = meshlab(&files);
    assert_eq!(verdicts.len(), 2 * model.elements.len());
    for (v, e) in verdicts.iter().zip(model.elements.iter().flat_map(|e| [e, e])) {
        assert!(v.is_closed_piece(), "{v}");
        assert_close(v.volume.unwrap(), e.mesh().signed_volume(), 1e-5, &v.file);
    }
}
