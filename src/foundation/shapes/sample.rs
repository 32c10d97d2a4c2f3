//! The sample building-model section of `fixtures/`, and one bad file per
//! class of mesh defect. Regenerate both with `swarmcast fixtures --out fixtures`.

use super::build::{box_mesh, circle, cylinder, loft, prism, thickened_patch};
use crate::foundation::error::Result;
use crate::foundation::mesh::Mesh;
use crate::foundation::solid::Solid;
use glam::{DAffine3, DMat3, DQuat, DVec2, DVec3};
use std::f64::consts::PI;

/// Names of the sample model's elements, in file order. The prefix is the
/// production class the element is meant to have.
pub const SAMPLE_ELEMENTS: [&str; 13] = [
    "standard_slab_01",
    "standard_wall_01",
    "standard_column_rect_01",
    "standard_column_round_01",
    "standard_beam_01",
    "standard_beam_02",
    "standard_hollowcore_01",
    "combinatorial_wall_curved_01",
    "combinatorial_beam_soffit_01",
    "combinatorial_column_sculpted_01",
    "custom_column_twisted_01",
    "custom_shell_01",
    "custom_node_branching_01",
];

fn placed(mesh: Mesh, turn_degrees: f64, offset: DVec3) -> Mesh {
    let rotation = DMat3::from_rotation_z(turn_degrees.to_radians());
    mesh.map_positions(|p| rotation * p + offset)
}

/// The sample model: every element of [`SAMPLE_ELEMENTS`], in metres.
pub fn sample_model() -> Result<Vec<(String, Mesh)>> {
    let meshes = vec![
        box_mesh(DVec3::new(0.0, 0.0, 3.0), DVec3::new(8.0, 6.0, 3.25)),
        box_mesh(DVec3::new(0.0, 0.0, 0.0), DVec3::new(0.25, 6.0, 3.0)),
        box_mesh(DVec3::new(3.8, 2.8, 0.0), DVec3::new(4.2, 3.2, 3.0)),
        cylinder(DVec3::new(6.0, 1.5, 0.0), 0.2, 3.0, 64),
        box_mesh(DVec3::new(1.0, 5.6, 2.5), DVec3::new(7.0, 5.9, 3.0)),
        placed(box_mesh(DVec3::new(-2.5, -0.15, 0.0), DVec3::new(2.5, 0.15, 0.45)), 30.0, DVec3::new(4.0, 3.0, 3.3)),
        hollowcore_slab(6.0, 1.2, 0.2)?.map_positions(|p| p + DVec3::new(1.0, 7.0, 3.0)),
        curved_wall(4.0, 3.0, 0.25, 0.15).map_positions(|p| p + DVec3::new(8.5, 0.0, 0.0)),
        soffit_beam(6.0, 0.3, 0.3, 0.7).map_positions(|p| p + DVec3::new(1.0, 0.6, 3.0)),
        placed(sculpted_column(0.45, 3.0, 0.05), 20.0, DVec3::new(2.0, 2.0, 0.0)),
        prism(&[rectangle(0.6, 0.4)], 0.0, 3.0, 60, 90.0, 0.6)?.map_positions(|p| p + DVec3::new(6.0, 4.0, 0.0)),
        dome_shell(4.0, 3.0, 0.6, 0.15).map_positions(|p| p + DVec3::new(9.0, 5.0, 3.0)),
        branching_node()?.map_positions(|p| p + DVec3::new(11.5, 2.0, 0.0)),
    ];
    Ok(SAMPLE_ELEMENTS.iter().map(|s| s.to_string()).zip(meshes).collect())
}

fn rectangle(w: f64, d: f64) -> Vec<DVec2> {
    let (x, y) = (w / 2.0, d / 2.0);
    vec![DVec2::new(-x, -y), DVec2::new(x, -y), DVec2::new(x, y), DVec2::new(-x, y)]
}

/// A hollow-core plank along +x: `width` × `depth` section with round voids.
fn hollowcore_slab(length: f64, width: f64, depth: f64) -> Result<Mesh> {
    let mut loops = vec![rectangle(width, depth)];
    let voids = 6;
    for k in 0..voids {
        let y = -width / 2.0 + width * (k as f64 + 0.5) / voids as f64;
        let mut hole = circle(DVec2::new(y, 0.0), depth * 0.32, 24);
        hole.reverse();
        loops.push(hole);
    }
    // Extruded along +z in the (y, z) section plane, then laid along +x.
    let along_z = prism(&loops, 0.0, length, 0, 0.0, 1.0)?;
    Ok(along_z.map_positions(|p| DVec3::new(p.z, p.x + width / 2.0, p.y + depth / 2.0)))
}

/// A wall along +y whose +x face bulges out by up to `bulge`; the other
/// faces stay planar.
fn curved_wall(length: f64, height: f64, thickness: f64, bulge: f64) -> Mesh {
    let samples = 40;
    let rings: Vec<Vec<DVec3>> = (0..=24)
        .map(|k| {
            let z = height * k as f64 / 24.0;
            let amplitude = bulge * (PI * z / height).sin();
            let mut ring: Vec<DVec3> = (0..=samples)
                .map(|i| {
                    let y = length * i as f64 / samples as f64;
                    DVec3::new(thickness + amplitude * (PI * y / length).sin(), y, z)
                })
                .collect();
            ring.push(DVec3::new(0.0, length, z));
            ring.push(DVec3::new(0.0, 0.0, z));
            ring
        })
        .collect();
    loft(&rings)
}

/// A beam along +x with a flat top at z = 0 and a fish-belly soffit: depth
/// `end_depth` at the supports, `mid_depth` at mid-span.
fn soffit_beam(length: f64, width: f64, end_depth: f64, mid_depth: f64) -> Mesh {
    let rings: Vec<Vec<DVec3>> = (0..=48)
        .map(|k| {
            let x = length * k as f64 / 48.0;
            let s = 2.0 * x / length - 1.0;
            let bottom = -(end_depth + (mid_depth - end_depth) * (1.0 - s * s));
            vec![
                DVec3::new(x, 0.0, bottom),
                DVec3::new(x, width, bottom),
                DVec3::new(x, width, 0.0),
                DVec3::new(x, 0.0, 0.0),
            ]
        })
        .collect();
    loft(&rings)
}

/// A square column with a relief on its +y face.
fn sculpted_column(side: f64, height: f64, relief: f64) -> Mesh {
    let h = side / 2.0;
    let samples = 30;
    let rings: Vec<Vec<DVec3>> = (0..=36)
        .map(|k| {
            let z = height * k as f64 / 36.0;
            let wave = 0.5 + 0.5 * (4.0 * PI * z / height).sin();
            let mut ring = vec![DVec3::new(-h, -h, z), DVec3::new(h, -h, z)];
            ring.extend((0..=samples).map(|i| {
                let s = i as f64 / samples as f64;
                DVec3::new(h - side * s, h + relief * wave * (PI * s).sin() * (3.0 * PI * s).cos().abs(), z)
            }));
            ring
        })
        .collect();
    loft(&rings)
}

/// A synclastic (dome-like) shell segment of `thickness` over a
/// `span_x` × `span_y` plan, rising `rise` at its centre.
fn dome_shell(span_x: f64, span_y: f64, rise: f64, thickness: f64) -> Mesh {
    thickened_patch(
        |u, v| {
            let (a, b) = (2.0 * u - 1.0, 2.0 * v - 1.0);
            DVec3::new(span_x * u, span_y * v, rise * (1.0 - 0.5 * (a * a + b * b)))
        },
        40,
        30,
        thickness,
    )
}

/// A tree-like node: a trunk that splits into three inclined branches.
fn branching_node() -> Result<Mesh> {
    let trunk = Solid::from_mesh(&cylinder(DVec3::ZERO, 0.2, 1.6, 48), "trunk")?;
    let mut node = trunk;
    for (k, tilt) in [(0, 35.0f64), (1, 40.0), (2, 30.0)] {
        let heading = (k as f64 * 120.0 + 15.0).to_radians();
        let axis = DVec3::new(heading.cos(), heading.sin(), 0.0).cross(DVec3::Z).normalize();
        let rotation = DQuat::from_axis_angle(axis, -tilt.to_radians());
        let branch = cylinder(DVec3::ZERO, 0.13, 1.8, 40);
        let map = DAffine3::from_rotation_translation(rotation, DVec3::new(0.0, 0.0, 1.35));
        let branch = Solid::from_mesh(&branch.map_positions(|p| map.transform_point3(p)), "branch")?;
        node = node.union(&branch, "branching node")?;
    }
    node.to_mesh()
}

/// A file that exhibits one class of mesh defect, and what swarmcast must say.
pub struct BadFixture {
    /// File name inside `fixtures/bad/`.
    pub file_name: &'static str,
    /// Its bytes.
    pub contents: Vec<u8>,
    /// A phrase the error message must contain.
    pub expected_message: &'static str,
}

fn obj_text(name: &str, positions: &[[f64; 3]], faces: &[[i64; 3]]) -> Vec<u8> {
    let mut s = format!("o {name}\n");
    positions.iter().for_each(|p| s += &format!("v {} {} {}\n", p[0], p[1], p[2]));
    faces.iter().for_each(|f| s += &format!("f {} {} {}\n", f[0], f[1], f[2]));
    s.into_bytes()
}

const CUBE_V: [[f64; 3]; 8] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [1.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [1.0, 0.0, 1.0],
    [1.0, 1.0, 1.0],
    [0.0, 1.0, 1.0],
];
const CUBE_F: [[i64; 3]; 12] = [
    [1, 3, 2],
    [1, 4, 3],
    [5, 6, 7],
    [5, 7, 8],
    [1, 2, 6],
    [1, 6, 5],
    [2, 3, 7],
    [2, 7, 6],
    [3, 4, 8],
    [3, 8, 7],
    [4, 1, 5],
    [4, 5, 8],
];

/// One file per defect class hygiene or the readers detect.
pub fn bad_fixtures() -> Vec<BadFixture> {
    let mut nan = CUBE_V;
    nan[6][1] = f64::NAN;
    let huge: Vec<[f64; 3]> = CUBE_V.iter().map(|p| [p[0] * 5000.0, p[1], p[2]]).collect();
    // The real projective plane as a 6-vertex, 10-triangle closed surface.
    let rp2_faces: [[i64; 3]; 10] =
        [[1, 2, 3], [1, 3, 4], [1, 4, 5], [1, 5, 6], [1, 6, 2], [2, 3, 5], [3, 4, 6], [4, 5, 2], [5, 6, 3], [6, 2, 4]];
    let rp2_v: Vec<[f64; 3]> = (0..6)
        .map(|i| {
            let a = i as f64;
            [a.cos(), a.sin(), (2.0 * a).cos() * 0.5 + i as f64 * 0.1]
        })
        .collect();
    let mut truncated = Vec::new();
    truncated.extend_from_slice(&[0u8; 80]);
    truncated.extend_from_slice(&12u32.to_le_bytes());
    truncated.extend(std::iter::repeat_n(0u8, 5 * 50));
    let ply_out_of_range = b"ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
element face 4\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 99\n3 1 2 3\n".to_vec();
    let mut huge_stl = String::from("solid bridge_deck\n");
    for f in CUBE_F {
        huge_stl += "  facet normal 0 0 0\n    outer loop\n";
        for i in f {
            let p = huge[(i - 1) as usize];
            huge_stl += &format!("      vertex {} {} {}\n", p[0], p[1], p[2]);
        }
        huge_stl += "    endloop\n  endfacet\n";
    }
    huge_stl += "endsolid bridge_deck\n";
    // A PNG picture saved as .obj: binary from its first byte.
    let png = b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR\0\0\0\x10\0\0\0\x10\x08\x02\0\0\0\x90\x91h6".to_vec();
    // An OBJ saved as UTF-16 (little-endian, with a byte-order mark).
    let cube = String::from_utf8(obj_text("wall_05", &CUBE_V, &CUBE_F)).expect("ASCII");
    let utf16: Vec<u8> = [0xFF, 0xFE].into_iter().chain(cube.encode_utf16().flat_map(u16::to_le_bytes)).collect();
    // An OBJ cut short and padded with NUL bytes (a crash while saving).
    let mut nul_padded = obj_text("slab_04", &CUBE_V, &CUBE_F[..4]);
    nul_padded.extend([0u8; 64]);
    // Deterministic noise (xorshift64) saved as .stl.
    let mut x = 0x2545_F491_4F6C_DD1Du64;
    let noise: Vec<u8> = (0..300)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 32) as u8
        })
        .collect();
    // A PLY whose header declares 2⁶⁴ − 1 vertices and that holds three.
    let huge_count =
        b"ply\nformat ascii 1.0\nelement vertex 18446744073709551615\nproperty float x\nproperty float y\n\
property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n"
            .to_vec();
    // A face element without properties, 2⁶⁴ − 1 times (a reader looping
    // over nothing hangs).
    let faceless = b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
element face 18446744073709551615\nend_header\n0 0 0\n1 0 0\n0 1 0\n"
        .to_vec();
    vec![
        BadFixture { file_name: "open_mesh.obj", contents: obj_text("wall_03", &CUBE_V, &CUBE_F[..10]), expected_message: "wall_03: 4 boundary edges (mesh is open)" },
        BadFixture { file_name: "non_manifold_edge.obj", contents: shared_edge_obj(), expected_message: "wall_03: 1 edges shared by more than two triangles (not edge-manifold)" },
        BadFixture { file_name: "nan_vertex.obj", contents: obj_text("column_07", &nan, &CUBE_F), expected_message: "column_07: 1 vertices are not finite (first: vertex 6)" },
        BadFixture { file_name: "index_out_of_range.obj", contents: obj_text("slab_02", &CUBE_V, &[[1, 2, 3], [1, 3, 9]]), expected_message: "line 11: face refers to vertex 9, but only 8 vertices are defined before it" },
        BadFixture { file_name: "index_out_of_range.ply", contents: ply_out_of_range, expected_message: "index_out_of_range: 1 triangle corners refer to missing vertices (first: triangle 2 uses vertex 99, but there are 4)" },
        BadFixture { file_name: "zero_volume.obj", contents: obj_text("sheet_01", &CUBE_V[..3], &[[1, 2, 3], [1, 3, 2]]), expected_message: "sheet_01: encloses no volume" },
        BadFixture { file_name: "non_orientable.obj", contents: obj_text("knot_01", &rp2_v, &rp2_faces), expected_message: "knot_01: cannot be oriented consistently" },
        BadFixture { file_name: "too_large.stl", contents: huge_stl.into_bytes(), expected_message: "bridge_deck: spans 5.0000e3 m, over the 1000 m limit (wrong length unit?)" },
        BadFixture { file_name: "truncated.stl", contents: truncated, expected_message: "binary STL declares 12 triangles (684 bytes) but the file has 334 bytes (truncated?): it ends after triangle 5 of 12" },
        BadFixture { file_name: "not_a_mesh.ply", contents: b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nthis is not a header\nend_header\n".to_vec(), expected_message: "PLY header line 5: 'this is not a header' is not a PLY header statement" },
        BadFixture { file_name: "no_faces.obj", contents: obj_text("beam_09", &CUBE_V, &[]), expected_message: "no elements (no triangles found)" },
        BadFixture { file_name: "picture.obj", contents: png, expected_message: "not a text OBJ file: byte 0 (line 1, column 1) is not UTF-8 text" },
        BadFixture { file_name: "utf16.obj", contents: utf16, expected_message: "not a text OBJ file: it is UTF-16 text (save it as UTF-8)" },
        BadFixture { file_name: "nul_padded.obj", contents: nul_padded, expected_message: "not a text OBJ file: byte 106 (line 14, column 1) is a NUL (binary data or UTF-16 text)" },
        BadFixture { file_name: "notes.obj", contents: b"Bridge deck, revision C\nsee drawing 12-044\n".to_vec(), expected_message: "not an OBJ file: it has no faces, and line 1 ('Bridge deck, revision C') is not an OBJ statement" },
        BadFixture { file_name: "noise.stl", contents: noise, expected_message: "not an STL file swarmcast can read: it does not start with 'solid' (ASCII STL), and as binary STL bytes 80–83 declare 2576985660 triangles (128849283084 bytes) but the file has 300 bytes" },
        BadFixture { file_name: "obj_as.ply", contents: obj_text("wall_03", &CUBE_V, &CUBE_F), expected_message: "not a PLY file: it does not start with the line 'ply'" },
        BadFixture { file_name: "huge_count.ply", contents: huge_count, expected_message: "PLY: vertex 3 of 18446744073709551615: file ends early (its header declares more)" },
        BadFixture { file_name: "faceless.ply", contents: faceless, expected_message: "PLY: element 'face' declares 18446744073709551615 faces but has no 'vertex_indices' list property" },
    ]
}

/// Two unit cubes that share exactly one edge (the first cube's edge from
/// (1,1,0) to (1,1,1)): four triangles meet along it.
fn shared_edge_obj() -> Vec<u8> {
    let mut v = CUBE_V.to_vec();
    v.extend(CUBE_V.iter().map(|p| [p[0] + 1.0, p[1] + 1.0, p[2]]));
    let mut f = CUBE_F.to_vec();
    // Second cube's corner (0,0,z) lands on the first cube's (1,1,z): reuse those vertices.
    f.extend(CUBE_F.iter().map(|t| {
        t.map(|i| match i {
            1 => 3,
            5 => 7,
            i => i + 8,
        })
    }));
    obj_text("wall_03", &v, &f)
}
