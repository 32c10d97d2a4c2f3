//! Readers and writers: OBJ, STL (binary, ASCII), PLY (ASCII, binary).

use crate::common::*;
use glam::DVec3;
use swarmcast::foundation::mesh::io::{read_raw, write_obj, write_ply, write_stl, ObjGroup, Unit};
use swarmcast::foundation::mesh::{Mesh, VertexScalar};
use swarmcast::foundation::shapes::{box_mesh, cylinder};

#[test]
fn obj_keeps_element_names_and_full_precision() {
    let dir = scratch("obj_names");
    let a = box_mesh(DVec3::new(0.1, 0.2, 0.3), DVec3::new(1.0 / 3.0, 2.0, 3.0));
    let b = cylinder(DVec3::new(5.0, 0.0, 0.0), 0.25, 2.0, 32);
    let path = dir.path("two.obj");
    write_obj(
        &path,
        &[
            ObjGroup { name: "wall 03", mesh: &a, material: None },
            ObjGroup { name: "col", mesh: &b, material: Some("custom") },
        ],
        None,
    )
    .unwrap();
    let raw = read_raw(&path, Unit::M).unwrap();
    assert_eq!(raw.len(), 2);
    assert_eq!(raw[0].name, "wall 03");
    // tobj renumbers vertices by first use; the triangles' corners are exact.
    let corners = |m: &Mesh| (0..m.triangles.len()).map(|t| m.corners(t)).collect::<Vec<_>>();
    assert_eq!(corners(&raw[0].mesh), corners(&a), "OBJ round trip is exact");
    assert_eq!(raw[1].name, "col");
    assert_eq!(raw[1].mesh.triangles.len(), b.triangles.len());
}

#[test]
fn obj_object_split_by_materials_is_one_element() {
    let dir = scratch("obj_usemtl");
    let path = dir.path("m.obj");
    let text = "o slab\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n\
usemtl a\nf 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nusemtl b\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8\n";
    std::fs::write(&path, text).unwrap();
    let raw = read_raw(&path, Unit::M).unwrap();
    assert_eq!(raw.len(), 1);
    assert_eq!(raw[0].mesh.triangles.len(), 12);
    let e = element("slab", raw[0].mesh.clone());
    assert_close(e.mesh().signed_volume(), 1.0, 1e-12, "volume");
}

#[test]
fn binary_stl_round_trip() {
    let dir = scratch("stl");
    let mesh = cylinder(DVec3::new(0.5, 0.5, 0.0), 0.4, 1.0, 24);
    let path = dir.path("c.stl");
    write_stl(&path, &mesh).unwrap();
    assert_eq!(std::fs::metadata(&path).unwrap().len(), 84 + 50 * mesh.triangles.len() as u64);
    let raw = read_raw(&path, Unit::M).unwrap();
    assert_eq!(raw[0].name, "c");
    let e = element("c", raw[0].mesh.clone());
    assert_eq!(e.mesh().triangles.len(), mesh.triangles.len());
    assert_close(e.mesh().signed_volume(), mesh.signed_volume(), 1e-6, "f32 STL volume");
}

#[test]
fn ascii_stl_with_several_solids() {
    let dir = scratch("ascii_stl");
    let mut text = String::new();
    for (name, offset) in [("first one", 0.0), ("second", 3.0)] {
        let m = box_mesh(DVec3::splat(offset), DVec3::splat(offset + 1.0));
        text += &format!("solid {name}\n");
        for t in 0..m.triangles.len() {
            text += "facet normal 0 0 0\n outer loop\n";
            for p in m.corners(t) {
                text += &format!("  vertex {:e} {:e} {:e}\n", p.x, p.y, p.z);
            }
            text += " endloop\nendfacet\n";
        }
        text += &format!("endsolid {name}\n");
    }
    let path = dir.path("two.stl");
    std::fs::write(&path, &text).unwrap();
    let raw = read_raw(&path, Unit::M).unwrap();
    assert_eq!(raw.iter().map(|r| r.name.as_str()).collect::<Vec<_>>(), ["first one", "second"]);
    assert_close(element("a", raw[1].mesh.clone()).mesh().signed_volume(), 1.0, 1e-12, "volume");
    // A broken line is named.
    let broken = text.replacen("vertex 0e0 0e0 0e0", "vertex 0e0 zero 0e0", 1);
    std::fs::write(&path, broken).unwrap();
    let message = read_raw(&path, Unit::M).unwrap_err().to_string();
    assert!(message.contains("ASCII STL line 4: 'zero' is not a number"), "{message}");
}

#[test]
fn ply_binary_round_trip_keeps_scalars_and_colours() {
    let dir = scratch("ply");
    let mut mesh = box_mesh(DVec3::ZERO, DVec3::new(2.0, 1.0, 0.5));
    mesh.scalars.push(VertexScalar { name: "deflection".into(), values: (0..8).map(|i| i as f64 * 0.25).collect() });
    let colours: Vec<[u8; 3]> = (0..8).map(|i| [i as u8 * 30, 7, 200]).collect();
    let path = dir.path("box.ply");
    write_ply(&path, &mesh, Some(&colours)).unwrap();
    let raw = read_raw(&path, Unit::M).unwrap();
    let back = &raw[0].mesh;
    assert_eq!(back.positions, mesh.positions);
    assert_eq!(back.triangles, mesh.triangles);
    let names: Vec<&str> = back.scalars.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["red", "green", "blue", "deflection"]);
    assert_eq!(back.scalars[3].values, mesh.scalars[0].values);
    assert_eq!(back.scalars[0].values[3], 90.0);
    // Scalars survive hygiene.
    let e = element("box", back.clone());
    assert_eq!(e.mesh().scalars[3].values.len(), 8);
}

#[test]
fn ply_ascii_with_quads_and_extra_elements() {
    let dir = scratch("ply_ascii");
    let text = "ply\nformat ascii 1.0\ncomment a cube of quads\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\nproperty double temperature\n\
element face 6\nproperty list uchar int vertex_indices\nproperty uchar flags\nelement edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n\
0 0 0 1\n1 0 0 2\n1 1 0 3\n0 1 0 4\n0 0 1 5\n1 0 1 6\n1 1 1 7\n0 1 1 8\n\
4 0 3 2 1 0\n4 4 5 6 7 0\n4 0 1 5 4 0\n4 1 2 6 5 0\n4 2 3 7 6 0\n4 3 0 4 7 0\n0 1\n";
    let path = dir.path("quads.ply");
    std::fs::write(&path, text).unwrap();
    let raw = read_raw(&path, Unit::Mm).unwrap();
    assert_eq!(raw[0].mesh.triangles.len(), 12);
    assert_eq!(raw[0].mesh.scalars[0].name, "temperature");
    assert_eq!(raw[0].mesh.scalars[0].values[7], 8.0);
    assert_close(element("q", raw[0].mesh.clone()).mesh().signed_volume(), 1e-9, 1e-9, "mm³ → m³");
}

#[test]
fn unsupported_inputs_say_why() {
    let dir = scratch("unsupported");
    let header = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n";
    let huge_count = format!("{header}1e30 0 1 2\n");
    let fractional = format!("{header}3 0 1.5 2\n");
    let twice = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nproperty float x\nend_header\n0 0 0 0\n";
    let cases: [(&str, &[u8], &str); 7] = [
        ("count.ply", huge_count.as_bytes(), "corner count 1000000000000000000000000000000 is not a whole number"),
        ("frac.ply", fractional.as_bytes(), "vertex index 1.5 is not a valid index"),
        ("twice.ply", twice.as_bytes(), "element 'vertex' has property 'x' twice"),
        ("a.ply", b"ply\nformat binary_big_endian 1.0\nend_header\n", "PLY format 'binary_big_endian' is not supported"),
        ("a.3ds", b"whatever", "unknown model format (expected .obj, .stl, .ply or .ifc)"),
        ("short.stl", b"abc", "at 3 bytes it is too short for a binary STL"),
        ("v.ply", b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 1\n", "PLY: vertex 1 of 2: file ends early"),
    ];
    for (name, bytes, expected) in cases {
        let path = dir.path(name);
        std::fs::write(&path, bytes).unwrap();
        let message = read_raw(&path, Unit::M).unwrap_err().to_string();
        assert!(message.contains(expected), "{name}: {message}");
        assert!(message.contains(name), "{name}: {message}");
    }
    let missing = read_raw(&dir.path("missing.obj"), Unit::M).unwrap_err().to_string();
    assert!(missing.contains("missing.obj") && missing.contains("No such file"), "{missing}");
}

#[test]
fn writers_leave_no_temporary_files() {
    let dir = scratch("atomic");
    let mesh: Mesh = box_mesh(DVec3::ZERO, DVec3::ONE);
    write_stl(&dir.path("a.stl"), &mesh).unwrap();
    write_ply(&dir.path("a.ply"), &mesh, None).unwrap();
    write_obj(&dir.path("a.obj"), &[ObjGroup { name: "a", mesh: &mesh, material: None }], None).unwrap();
    let mut names: Vec<String> =
        std::fs::read_dir(&dir.dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    assert_eq!(names, ["a.obj", "a.ply", "a.stl"]);
    // A write into a folder that does not exist fails and creates nothing.
    assert!(write_stl(&dir.path("nope/a.stl"), &mesh).is_err());
    assert!(!dir.path("nope").exists());
}

#[test]
fn upper_case_ascii_stl_reads() {
    let dir = scratch("upper_stl");
    let m = box_mesh(DVec3::ZERO, DVec3::ONE);
    let mut text = String::from("SOLID BOX\n");
    for t in 0..m.triangles.len() {
        text += "FACET NORMAL 0 0 0\nOUTER LOOP\n";
        for p in m.corners(t) {
            text += &format!("VERTEX {} {} {}\n", p.x, p.y, p.z);
        }
        text += "ENDLOOP\nENDFACET\n";
    }
    text += "ENDSOLID BOX\n";
    let path = dir.path("upper.stl");
    std::fs::write(&path, text).unwrap();
    let raw = read_raw(&path, Unit::M).unwrap();
    assert_eq!(raw[0].name, "BOX");
    assert_close(element("b", raw[0].mesh.clone()).mesh().signed_volume(), 1.0, 1e-12, "volume");
}
