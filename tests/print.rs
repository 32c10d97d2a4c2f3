//! The print model: supports with known answers, orientations with an
//! obvious best, and the search against the box faces on fixture modules.

use crate::common::fixture;
use glam::{DVec2, DVec3};
use swarmcast::mesh::Mesh;
use swarmcast::print::{box_face_directions, orient, PrintParams, SupportModel};
use swarmcast::shapes::{box_mesh, cylinder};
use swarmcast::solid::Solid;

fn union(parts: &[Mesh]) -> Mesh {
    let mut s = Solid::from_mesh(&parts[0], "part").unwrap();
    for p in &parts[1..] {
        s = s.union(&Solid::from_mesh(p, "part").unwrap(), "union").unwrap();
    }
    s.to_mesh().unwrap()
}

fn prism(profile: &[DVec2], depth: f64) -> Mesh {
    Solid::extrude(&[profile.to_vec()], depth, 0, 0.0, DVec2::ONE).unwrap().to_mesh().unwrap()
}

const DOWN: DVec3 = DVec3::NEG_Z;

#[test]
fn a_cube_on_a_face_needs_no_support() {
    let cube = box_mesh(DVec3::ZERO, DVec3::splat(0.5));
    let s = SupportModel::new(&cube).estimate(DOWN, 45.0, 0.01);
    assert_eq!((s.support_volume_m3, s.overhang_area_m2), (0.0, 0.0));
    let o = orient(&cube, &PrintParams::default()).unwrap();
    assert_eq!(o.support.support_volume_m3, 0.0);
    let placed = o.apply(&cube).bounds().unwrap();
    assert!(placed.min.z.abs() < 1e-12 && (placed.size().z - 0.5).abs() < 1e-9, "{placed:?}");
}

#[test]
fn t_and_mushroom_supports_match_the_analytic_volume() {
    // A T: a 0.2 × 0.2 stem 0.6 high under a 0.8 × 0.2 × 0.1 flange.
    let t = union(&[box_mesh(DVec3::new(-0.1, -0.1, 0.0), DVec3::new(0.1, 0.1, 0.6)), box_mesh(DVec3::new(-0.4, -0.1, 0.6), DVec3::new(0.4, 0.1, 0.7))]);
    let s = SupportModel::new(&t).estimate(DOWN, 45.0, 0.01);
    let exact = (0.8 * 0.2 - 0.2 * 0.2) * 0.6;
    eprintln!("T: support {:.6} m³ vs {exact:.6} m³, overhang {:.4} m², contact {:.4} m²", s.support_volume_m3, s.overhang_area_m2, s.support_contact_area_m2);
    assert!((s.support_volume_m3 / exact - 1.0).abs() < 0.02);
    assert!((s.overhang_area_m2 - 0.12).abs() < 1e-9);

    // A mushroom: a cap of radius 0.3, 0.1 thick, on a stem of radius 0.1, 0.5 high.
    let n = 64;
    let mushroom = union(&[cylinder(DVec3::ZERO, 0.1, 0.5, n), cylinder(DVec3::new(0.0, 0.0, 0.5), 0.3, 0.1, n)]);
    let polygon = |r: f64| 0.5 * n as f64 * r * r * (2.0 * std::f64::consts::PI / n as f64).sin();
    let exact = (polygon(0.3) - polygon(0.1)) * 0.5;
    let s = SupportModel::new(&mushroom).estimate(DOWN, 45.0, 0.01);
    eprintln!("mushroom: support {:.6} m³ vs {exact:.6} m³", s.support_volume_m3);
    assert!((s.support_volume_m3 / exact - 1.0).abs() < 0.02);
    // Upside down it stands on its cap and needs none; the search finds that.
    let o = orient(&mushroom, &PrintParams::default()).unwrap();
    assert!(o.support.support_volume_m3 < 1e-9, "{:?}", o.support);
    assert!(o.down.dot(DVec3::Z) > 0.999, "down {:?}", o.down);
}

#[test]
fn support_estimate_converges_with_sampling() {
    // The mushroom tilted 30°: columns land partly on the stem.
    let mushroom = union(&[cylinder(DVec3::ZERO, 0.1, 0.5, 48), cylinder(DVec3::new(0.0, 0.0, 0.5), 0.3, 0.1, 48)]);
    let model = SupportModel::new(&mushroom);
    let down = glam::DQuat::from_rotation_y(30f64.to_radians()) * DOWN;
    let v: Vec<f64> = [0.08, 0.04, 0.02, 0.01, 0.005].iter().map(|&s| model.estimate(down, 45.0, s).support_volume_m3).collect();
    eprintln!("tilted mushroom support at 0.08 … 0.005 m spacing: {v:?}");
    let changes: Vec<f64> = v.windows(2).map(|w| (w[1] - w[0]).abs() / w[1]).collect();
    assert!(changes[3] < 0.005 && changes[3] < changes[0], "{changes:?}");
    assert!(model.estimate(down, 45.0, 0.01).support_contact_area_m2 > model.estimate(down, 45.0, 0.01).overhang_area_m2 * 0.5);
}

#[test]
fn the_search_finds_the_obvious_orientation() {
    let params = PrintParams::default();
    // A wedge (legs 0.6 and 0.3, 0.4 deep): lying on its slope, legs up
    // like a roof, it needs no support and is lowest (its altitude).
    let wedge = prism(&[DVec2::ZERO, DVec2::new(0.6, 0.0), DVec2::new(0.0, 0.3)], 0.4);
    // An L (legs 0.6, 0.15 thick, 0.3 deep): lying on its profile.
    let l = prism(&[DVec2::ZERO, DVec2::new(0.6, 0.0), DVec2::new(0.6, 0.15), DVec2::new(0.15, 0.15), DVec2::new(0.15, 0.6), DVec2::new(0.0, 0.6)], 0.3);
    // A bracket as mounted: a wall plate with a shelf sticking out at the
    // top, which would need support; 0.35 deep.
    let bracket = union(&[box_mesh(DVec3::ZERO, DVec3::new(0.05, 0.35, 0.6)), box_mesh(DVec3::new(0.05, 0.0, 0.55), DVec3::new(0.45, 0.35, 0.6))]);
    assert!(SupportModel::new(&bracket).estimate(DOWN, 45.0, 0.01).support_volume_m3 > 0.01);
    for (name, mesh, height) in [("wedge", &wedge, 0.6 * 0.3 / 0.45f64.sqrt()), ("L", &l, 0.3), ("bracket", &bracket, 0.35)] {
        let o = orient(mesh, &params).unwrap();
        eprintln!("{name}: down {:?}, {:?}", o.down, o.support);
        assert!(o.support.support_volume_m3 < 1e-9, "{name} needs support: {:?}", o.support);
        assert!((o.support.height_m - height).abs() < 1e-6, "{name}: height {} (expected {height})", o.support.height_m);
    }
}

#[test]
fn the_search_ties_or_beats_the_box_faces_on_fixture_modules() {
    use swarmcast::cut::{random_line_modules, BaselineParams, CutParams, Interface};
    let model = swarmcast::mesh::io::load_model(&fixture("sample_model.obj"), swarmcast::mesh::io::Unit::M, &Default::default()).unwrap();
    let params = PrintParams::default();
    let mut count = 0;
    for element in model.elements.iter().filter(|e| !e.name().starts_with("standard")) {
        let baseline = BaselineParams { modules: 4, seed: 1, voxel: swarmcast::voxel::VoxelParams { voxel_size: 0.05, ..Default::default() }, cut: CutParams { interface: Interface::Voxel, ..Default::default() } };
        let clustered = random_line_modules(element.mesh(), element.name(), &baseline).unwrap();
        for (i, solid) in clustered.modules.solids.iter().enumerate() {
            let mesh = solid.to_mesh().unwrap();
            let found = orient(&mesh, &params).unwrap().support;
            let model = SupportModel::new(&mesh);
            let best_box = box_face_directions(&mesh).unwrap().iter().map(|&d| model.estimate(d, 45.0, params.support_spacing_m).support_volume_m3).fold(f64::INFINITY, f64::min);
            eprintln!("{} module {i}: search {:.5} m³, best box face {best_box:.5} m³", element.name(), found.support_volume_m3);
            assert!(found.support_volume_m3 <= best_box * (1.0 + 1e-3) + 1e-12, "{} module {i}", element.name());
            count += 1;
        }
    }
    assert_eq!(count, 24);
}

#[test]
fn print_command_orients_modules_and_reports_them() {
    let dir = crate::common::scratch("print_cli");
    let bracket = union(&[box_mesh(DVec3::ZERO, DVec3::new(0.05, 0.35, 0.6)), box_mesh(DVec3::new(0.05, 0.0, 0.55), DVec3::new(0.45, 0.35, 0.6))]);
    let input = dir.path("bracket.stl");
    swarmcast::mesh::io::write_stl(&input, &bracket).unwrap();
    let run = |files: &[&std::path::Path], out: &std::path::Path| {
        std::process::Command::new(env!("CARGO_BIN_EXE_swarmcast")).arg("print").args(files).arg("--out").arg(out).output().unwrap()
    };
    let out = dir.path("out");
    let r = run(&[&input], &out);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let m = &report["modules"][0];
    for key in ["file", "rotation", "overhang_area_m2", "support_volume_m3", "shell_volume_m3", "print_path_m", "print_time_h", "oriented_mesh", "shell_mesh"] {
        assert!(m.get(key).is_some(), "{key}");
    }
    assert_eq!(m["support_volume_m3"].as_f64().unwrap(), 0.0);
    // The oriented file is the input moved by the reported rotation and
    // translation, standing on the plate.
    let rows: Vec<Vec<f64>> = m["rotation"].as_array().unwrap().iter().map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()).collect();
    let t: Vec<f64> = m["translation"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let oriented = swarmcast::mesh::io::read_raw(&out.join(m["oriented_mesh"].as_str().unwrap()), swarmcast::mesh::io::Unit::M).unwrap();
    let placed = oriented[0].mesh.bounds().unwrap();
    assert!(placed.min.z.abs() < 1e-6 && (placed.size().z - 0.35).abs() < 1e-6, "{placed:?}");
    let p = bracket.positions[0];
    let moved = DVec3::from_array(std::array::from_fn(|i| rows[i][0] * p.x + rows[i][1] * p.y + rows[i][2] * p.z + t[i]));
    assert!(oriented[0].mesh.positions.iter().any(|q| q.distance(moved) < 1e-6));
    // An open mesh is refused, naming the file, and nothing is written.
    let mut open = bracket.clone();
    open.triangles.pop();
    let bad = dir.path("open.stl");
    swarmcast::mesh::io::write_stl(&bad, &open).unwrap();
    let r = run(&[&input, &bad], &dir.path("out2"));
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1));
    assert!(stderr.contains("open.stl") && stderr.contains("boundary edges"), "{stderr}");
    assert!(!dir.path("out2").exists());
}
