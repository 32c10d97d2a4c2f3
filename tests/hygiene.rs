//! Mesh hygiene: every defect class with its message, and every repair.

use crate::common::*;
use glam::DVec3;
use swarmcast::foundation::error::{Error, MeshDefect};
use swarmcast::foundation::mesh::io::{load_model, read_raw, Unit};
use swarmcast::foundation::mesh::{prepare_element, HygieneParams, Mesh};
use swarmcast::foundation::shapes::{bad_fixtures, box_mesh};

#[test]
fn every_bad_fixture_fails_with_its_message() {
    let fixtures = bad_fixtures();
    assert!(fixtures.len() >= 10);
    for f in fixtures {
        let path = fixture(&format!("bad/{}", f.file_name));
        let on_disk = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_eq!(on_disk, f.contents, "{} differs from its generator: run `swarmcast fixtures`", f.file_name);
        let err = load_model(&path, Unit::M, &HygieneParams::default()).expect_err(f.file_name);
        let message = err.to_string();
        assert!(message.starts_with(&path.display().to_string()), "message must name the file: {message}");
        assert!(
            message.contains(f.expected_message),
            "{}: expected '{}' in '{message}'",
            f.file_name,
            f.expected_message
        );
    }
}

#[test]
fn all_defects_of_an_element_are_reported_together() {
    let mut mesh = box_mesh(DVec3::ZERO, DVec3::ONE);
    mesh.positions[0].x = f64::INFINITY;
    mesh.triangles.push([0, 1, 42]);
    let params = HygieneParams { max_triangles: 5, ..Default::default() };
    let err = prepare_element("slab_9", mesh, &params).unwrap_err();
    assert_eq!(err.element, "slab_9");
    assert!(matches!(err.defects[0], MeshDefect::NonFiniteVertex { count: 1, first: 0 }), "{err}");
    assert!(
        matches!(err.defects[1], MeshDefect::IndexOutOfRange { count: 1, triangle: 12, index: 42, vertices: 8 }),
        "{err}"
    );
    assert!(matches!(err.defects[2], MeshDefect::TooManyTriangles { triangles: 13, limit: 5 }), "{err}");
    assert_eq!(
        err.to_string(),
        "slab_9: 1 vertices are not finite (first: vertex 0); 1 triangle corners refer to missing vertices \
         (first: triangle 12 uses vertex 42, but there are 8); 13 triangles exceed the limit of 5"
    );
}

#[test]
fn empty_element_is_a_defect() {
    let err = prepare_element("nothing", Mesh::default(), &HygieneParams::default()).unwrap_err();
    assert_eq!(err.to_string(), "nothing: no triangles");
}

#[test]
fn several_defective_elements_are_all_named() {
    let err = load_model(&fixture("bad/open_mesh.obj"), Unit::M, &HygieneParams::default()).unwrap_err();
    let Error::InvalidElements { elements, .. } = err else { panic!("{err}") };
    assert_eq!(elements.len(), 1);
    // Two broken elements in one file.
    let dir = scratch("two_broken");
    let text = "o a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\no b\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    let path = dir.path("two.obj");
    std::fs::write(&path, text).unwrap();
    let message = load_model(&path, Unit::M, &HygieneParams::default()).unwrap_err().to_string();
    assert!(message.contains("2 elements are defective"), "{message}");
    assert!(message.contains("\n  a: 3 boundary edges (mesh is open)"), "{message}");
    assert!(message.contains("\n  b: 3 boundary edges (mesh is open)"), "{message}");
}

#[test]
fn stl_corners_are_welded_and_reported() {
    let dir = scratch("weld");
    let path = dir.path("cube.stl");
    swarmcast::foundation::mesh::io::write_stl(&path, &box_mesh(DVec3::ZERO, DVec3::splat(2.0))).unwrap();
    let model = load_model(&path, Unit::M, &HygieneParams::default()).unwrap();
    let e = &model.elements[0];
    assert_eq!(e.mesh().positions.len(), 8);
    assert_eq!(e.repairs().welded_vertices, 36 - 8);
    assert_eq!(e.repairs().describe(), vec!["28 coincident vertices welded".to_string()]);
    assert_close(e.mesh().signed_volume(), 8.0, 1e-12, "volume");
}

#[test]
fn inside_out_mesh_is_flipped_and_reported() {
    let mut mesh = box_mesh(DVec3::ZERO, DVec3::ONE);
    mesh.triangles.iter_mut().for_each(|t| t.swap(1, 2));
    mesh.triangles[3].swap(0, 1); // and one inconsistent triangle
    let e = element("inverted", mesh);
    assert_eq!(e.repairs().flipped_triangles, 11);
    assert!(e.mesh().edge_census().is_closed_manifold());
    assert_close(e.mesh().signed_volume(), 1.0, 1e-12, "volume");
}

#[test]
fn void_inside_a_solid_faces_inward() {
    let mut mesh = box_mesh(DVec3::ZERO, DVec3::splat(3.0));
    // An inner box, wrongly oriented outward: it must become a void.
    mesh.append(&box_mesh(DVec3::ONE, DVec3::splat(2.0)));
    let e = element("hollow", mesh);
    assert_eq!(e.repairs().flipped_triangles, 12);
    assert_close(e.mesh().signed_volume(), 27.0 - 1.0, 1e-12, "volume with void");
    // Two separate boxes stay both outward.
    let mut two = box_mesh(DVec3::ZERO, DVec3::ONE);
    two.append(&box_mesh(DVec3::splat(5.0), DVec3::splat(6.0)));
    let e = element("two", two);
    assert_eq!(e.repairs().flipped_triangles, 0);
    assert_close(e.mesh().signed_volume(), 2.0, 1e-12, "two boxes");
}

#[test]
fn pinched_vertex_is_split() {
    // Two cubes touching at one corner: vertex-manifold only after a split.
    let mut mesh = box_mesh(DVec3::ZERO, DVec3::ONE);
    let other = box_mesh(DVec3::ONE, DVec3::splat(2.0));
    mesh.append(&other);
    let e = element("pinched", mesh);
    assert_eq!(e.repairs().welded_vertices, 1);
    assert_eq!(e.repairs().split_vertices, 1);
    assert_eq!(e.mesh().positions.len(), 16);
}

#[test]
fn degenerate_triangles_and_unused_vertices_are_dropped() {
    let mut mesh = box_mesh(DVec3::ZERO, DVec3::ONE);
    mesh.positions.push(DVec3::new(1.0, 1.0, 1.0 + 1e-12)); // welds onto a corner
    mesh.positions.push(DVec3::splat(9.0)); // used by nothing
    mesh.triangles.push([6, 8, 2]); // zero area once 8 is welded to 6
    let e = element("dirty", mesh);
    let r = e.repairs();
    assert_eq!((r.welded_vertices, r.dropped_degenerate_triangles, r.dropped_unused_vertices), (1, 1, 1));
    assert_eq!(e.mesh().triangles.len(), 12);
}

#[test]
fn every_sample_element_is_closed_with_its_kind_in_its_name() {
    let model = load_model(&fixture("sample_model.obj"), Unit::M, &HygieneParams::default()).unwrap();
    let names: Vec<&str> = model.elements.iter().map(|e| e.name()).collect();
    assert_eq!(names, swarmcast::foundation::shapes::SAMPLE_ELEMENTS);
    for kind in ["standard_", "combinatorial_", "custom_"] {
        assert!(names.iter().filter(|n| n.starts_with(kind)).count() >= 3, "{kind}");
    }
    for e in &model.elements {
        assert!(e.mesh().edge_census().is_closed_manifold(), "{}", e.name());
        assert_eq!(*e.repairs(), Default::default(), "{} needed repairs", e.name());
    }
    let volume = |name: &str| model.elements.iter().find(|e| e.name() == name).unwrap().mesh().signed_volume();
    assert_close(volume("standard_slab_01"), 8.0 * 6.0 * 0.25, 1e-12, "slab");
    let n = 64.0;
    assert_close(
        volume("standard_column_round_01"),
        n / 2.0 * 0.04 * (std::f64::consts::TAU / n).sin() * 3.0,
        1e-9,
        "column",
    );
}

#[test]
fn units_scale_to_metres() {
    let dir = scratch("units");
    let path = dir.path("cube_mm.obj");
    std::fs::write(&path, String::from_utf8(std::fs::read(fixture("bad/open_mesh.obj")).unwrap()).unwrap()).unwrap();
    let raw = read_raw(&path, Unit::Mm).unwrap();
    let b = raw[0].mesh.bounds().unwrap();
    assert_close(b.max.x, 1e-3, 1e-12, "mm");
    let raw = read_raw(&path, Unit::Cm).unwrap();
    assert_close(raw[0].mesh.bounds().unwrap().max.x, 1e-2, 1e-12, "cm");
}

#[test]
fn a_mesh_collapsed_to_one_point_is_a_defect_not_a_panic() {
    let p = DVec3::splat(5.0);
    let mesh = Mesh::new(vec![p, p, p, p], vec![[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]]);
    let err = prepare_element("dot", mesh, &HygieneParams::default()).unwrap_err();
    assert_eq!(err.to_string(), "dot: no triangles");
}
