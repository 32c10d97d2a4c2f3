//! The voxel finite-element analysis against beam theory, against
//! scikit-fem on the identical mesh, and its errors for bad set-ups.

use crate::common::{fixture, scratch};
use glam::DVec3;
use swarmcast::foundation::shapes::box_mesh;
use swarmcast::stages::fem::{self, Axis, Components, FemParams, Load, Material, Region, Support};
use swarmcast::stages::voxel::{voxelize, VoxelParams, Voxelization};

fn beam(length: f64, width: f64, depth: f64, voxel: f64) -> Voxelization {
    let mesh = box_mesh(DVec3::ZERO, DVec3::new(length, width, depth));
    voxelize(&mesh, None, &VoxelParams { voxel_size: voxel, ..Default::default() }).unwrap()
}

fn support(region: Region, fixed: &str) -> Support {
    Support { region, fixed: Components(fixed.into()) }
}

/// Mean world-z displacement of the nodes with `select(position)`.
fn mean_uz(p: &fem::Problem, s: &fem::Solution, select: impl Fn(DVec3) -> bool) -> f64 {
    let picked: Vec<f64> = p.nodes.iter().zip(&s.displacement).filter(|(x, _)| select(**x)).map(|(_, u)| u.z).collect();
    assert!(!picked.is_empty());
    picked.iter().sum::<f64>() / picked.len() as f64
}

const L: f64 = 2.0;
const B: f64 = 0.2;
const D: f64 = 0.2;

/// Timoshenko deflection under self-weight: (bending coefficient,
/// shear coefficient) × (qL⁴/EI, qL²/κGA).
fn timoshenko(bending: f64, shear: f64) -> f64 {
    let m = Material::default();
    let (e, nu) = (m.youngs_modulus_pa, m.poisson_ratio);
    let g = e / (2.0 * (1.0 + nu));
    let kappa = 10.0 * (1.0 + nu) / (12.0 + 11.0 * nu);
    let (a, i) = (B * D, B * D.powi(3) / 12.0);
    let q = m.density_kg_m3 * 9.81 * a;
    bending * q * L.powi(4) / (e * i) + shear * q * L * L / (kappa * g * a)
}

fn cantilever(n: usize) -> (f64, fem::Convergence) {
    let h = D / n as f64;
    let v = beam(L, B, D, h);
    let params = FemParams {
        supports: vec![support(Region::Lowest { axis: Axis::X, within: None }, "xyz")],
        ..Default::default()
    };
    let (p, s, _) = fem::analyse(&v, &params, "cantilever").unwrap();
    (-mean_uz(&p, &s, |x| (x.x - L).abs() < 1e-9), s.convergence)
}

fn simply_supported(n: usize) -> (f64, fem::Convergence) {
    let h = D / n as f64;
    let v = beam(L, B, D, h);
    let line = |x: f64| Region::Box {
        min: DVec3::new(x - 1e-6, -1.0, D / 2.0 - 1e-6),
        max: DVec3::new(x + 1e-6, 1.0, D / 2.0 + 1e-6),
    };
    let params = FemParams {
        supports: vec![
            // Ends held vertically, free to turn; the neutral axis held along
            // the beam at one end only, so the beam may lengthen.
            support(Region::Lowest { axis: Axis::X, within: None }, "z"),
            support(Region::Highest { axis: Axis::X, within: None }, "z"),
            support(line(0.0), "xy"),
            support(line(L), "y"),
        ],
        ..Default::default()
    };
    let (p, s, _) = fem::analyse(&v, &params, "simply supported").unwrap();
    (-mean_uz(&p, &s, |x| (x.x - L / 2.0).abs() < 1e-9), s.convergence)
}

#[test]
fn beams_converge_to_timoshenko() {
    for (name, solve, exact) in [
        ("cantilever", cantilever as fn(usize) -> (f64, fem::Convergence), timoshenko(1.0 / 8.0, 0.5)),
        ("simply supported", simply_supported, timoshenko(5.0 / 384.0, 1.0 / 8.0)),
    ] {
        let mut ratios = Vec::new();
        for n in [4, 8, 16] {
            let (w, conv) = solve(n);
            eprintln!("{name}, {n} voxels through the depth: {w:.6e} m = {:.4} × Timoshenko {exact:.6e} m; {} iterations, {} levels, residual {:.1e}", w / exact, conv.iterations, conv.levels, conv.relative_residual);
            ratios.push(w / exact);
        }
        // Converging from below (hexahedra are too stiff), within 3 % at 8.
        assert!(ratios[0] < ratios[1] && ratios[1] < ratios[2], "{name}: not converging: {ratios:?}");
        assert!((ratios[1] - 1.0).abs() < 0.03, "{name}: {:.4} of Timoshenko at 8 voxels through the depth", ratios[1]);
        assert!((ratios[2] - 1.0).abs() < (ratios[1] - 1.0).abs());
    }
}

#[test]
fn column_under_axial_load_matches_pl_over_ea() {
    let (a, height, force) = (0.3, 3.0, 1.0e6);
    let mesh = box_mesh(DVec3::ZERO, DVec3::new(a, a, height));
    let v = voxelize(&mesh, None, &VoxelParams { voxel_size: a / 8.0, ..Default::default() }).unwrap();
    let params = FemParams {
        self_weight: false,
        supports: vec!["z-".parse().unwrap()],
        loads: vec![Load::Area {
            region: Region::Highest { axis: Axis::Z, within: None },
            traction: DVec3::new(0.0, 0.0, -force / (a * a)),
        }],
        ..Default::default()
    };
    let (p, s, _) = fem::analyse(&v, &params, "column").unwrap();
    let total: f64 = p.forces.chunks(3).map(|f| f[2]).sum();
    assert!((total + force).abs() < 1e-6 * force, "applied {total} N");
    let shortening = -mean_uz(&p, &s, |x| (x.z - height).abs() < 1e-9);
    let exact = force * height / (Material::default().youngs_modulus_pa * a * a);
    eprintln!(
        "column: {shortening:.6e} m vs PL/EA {exact:.6e} m ({:.4}); {} iterations",
        shortening / exact,
        s.convergence.iterations
    );
    assert!((shortening / exact - 1.0).abs() < 0.05);
}

#[test]
fn bad_set_ups_are_clear_errors() {
    let v = beam(1.0, 0.2, 0.2, 0.05);
    let run = |supports: Vec<Support>, loads: Vec<Load>| {
        fem::analyse(&v, &FemParams { supports, loads, ..Default::default() }, "beam_01")
            .expect_err("must fail")
            .to_string()
    };
    let e = run(vec![], vec![]);
    assert!(e.contains("beam_01") && e.contains("no supports"), "{e}");
    // A support region beside the element.
    let far = Region::Box { min: DVec3::splat(5.0), max: DVec3::splat(6.0) };
    let e = run(vec![support(far, "xyz")], vec![]);
    assert!(e.contains("support 1") && e.contains("holds no node"), "{e}");
    // Held on one line only: free to turn about it.
    let line = Region::Box { min: DVec3::new(-1e-6, -1.0, -1e-6), max: DVec3::new(1e-6, 1.0, 1e-6) };
    let e = run(vec![support(line, "xyz")], vec![]);
    assert!(e.contains("not supported") && e.contains("turn"), "{e}");
    // A load beside the element.
    let e = run(vec!["x-".parse().unwrap()], vec!["point:3,0,0:0,0,-1000".parse().unwrap()]);
    assert!(e.contains("load 1") && e.contains("from the material"), "{e}");
    // Two pieces, only one supported.
    let mut two = box_mesh(DVec3::ZERO, DVec3::new(0.5, 0.2, 0.2));
    two.append(&box_mesh(DVec3::new(1.0, 0.0, 0.0), DVec3::new(1.5, 0.2, 0.2)));
    let v2 = voxelize(&two, None, &VoxelParams { voxel_size: 0.05, ..Default::default() }).unwrap();
    let e = fem::analyse(&v2, &FemParams { supports: vec!["x-".parse().unwrap()], ..Default::default() }, "two_pieces")
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("two_pieces") && e.contains("no support reaches it"), "{e}");
}

/// Runs tests/fem_reference.py (scikit-fem) on `p` and returns its
/// displacement per node.
fn scikit_fem(p: &fem::Problem, name: &str) -> Vec<DVec3> {
    let dir = scratch(&format!("skfem_{name}"));
    let (inp, out) = (dir.path("problem.json"), dir.path("solution.json"));
    std::fs::write(&inp, p.reference_json(&Material::default())).unwrap();
    let script = crate::common::root().join("tests/fem_reference.py");
    let run = std::process::Command::new("python3").arg(script).arg(&inp).arg(&out).output().expect("python3");
    assert!(
        run.status.success(),
        "scikit-fem reference failed (scripts/setup --test installs scikit-fem):\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    eprintln!("scikit-fem on {name}: {} dofs, {}, {} s", r["dofs"], r["solver"], r["seconds"]);
    r["displacement"]
        .as_array()
        .unwrap()
        .iter()
        .map(|u| DVec3::new(u[0].as_f64().unwrap(), u[1].as_f64().unwrap(), u[2].as_f64().unwrap()))
        .collect()
}

/// Largest node displacement difference relative to the largest displacement.
fn compare(name: &str, ours: &[DVec3], theirs: &[DVec3]) {
    let max = |u: &[DVec3]| u.iter().map(|d| d.length()).fold(0.0, f64::max);
    let diff = ours.iter().zip(theirs).map(|(a, b)| (*a - *b).length()).fold(0.0, f64::max);
    let (a, b) = (max(ours), max(theirs));
    eprintln!(
        "{name}: max deflection {a:.9e} m (ours) vs {b:.9e} m (scikit-fem), largest node difference {:.2e} of it",
        diff / b
    );
    assert!((a - b).abs() < 0.01 * b, "max deflection differs by more than 1 %");
    // Same mesh, same discretisation: equal to solver tolerance.
    assert!(diff < 1e-5 * b, "{name}: displacements differ by {:.2e} of the largest", diff / b);
}

#[test]
fn agrees_with_scikit_fem_on_a_beam_and_a_fixture_element() {
    // A cantilever, 4 voxels through the depth.
    let v = beam(L, B, D, D / 4.0);
    let params = FemParams { supports: vec!["x-".parse().unwrap()], ..Default::default() };
    let (p, s, _) = fem::analyse(&v, &params, "cantilever").unwrap();
    compare("cantilever", &s.displacement, &scikit_fem(&p, "cantilever"));

    // A fixture column standing on the ground, voxels in its own (rotated)
    // frame, with a point load on top besides its weight.
    let model = swarmcast::foundation::mesh::io::load_model(
        &fixture("sample_model.obj"),
        swarmcast::foundation::mesh::io::Unit::M,
        &Default::default(),
    )
    .unwrap();
    let element = model.elements.iter().find(|e| e.name() == "custom_column_twisted_01").unwrap();
    let mbb = swarmcast::foundation::mbb::minimum_bounding_box(&element.mesh().positions, &Default::default()).unwrap();
    let v = voxelize(element.mesh(), Some(&mbb), &VoxelParams { voxel_size: 0.05, ..Default::default() }).unwrap();
    let top = element.mesh().bounds().unwrap();
    let centre = top.center();
    let load: Load = format!("point:{},{},{}:20000,0,-50000", centre.x, centre.y, top.max.z - 0.05).parse().unwrap();
    let params = FemParams { supports: vec!["z-".parse().unwrap()], loads: vec![load], ..Default::default() };
    let (p, s, _) = fem::analyse(&v, &params, element.name()).unwrap();
    assert!(v.frame.rotation != glam::DMat3::IDENTITY, "the test means to cover a rotated frame");
    compare(element.name(), &s.displacement, &scikit_fem(&p, "column"));
}

fn analyse_cli(args: &[&str], threads: &str) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_swarmcast"))
        .env("RAYON_NUM_THREADS", threads)
        .arg("analyse")
        .arg(fixture("sample_model.obj"))
        .args(["--element", "custom_column_twisted_01", "--voxel", "0.05"])
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn analyse_command_writes_grids_surface_and_summary_byte_identically() {
    let dir = scratch("analyse_cli");
    let (a, b) = (dir.path("a"), dir.path("b"));
    let load = "point:5.9,4.0,2.9:10000,0,0";
    let out = analyse_cli(&["--fix", "z-", "--load", load, "--out", a.to_str().unwrap()], "2");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("max deflection") && stdout.contains("iterations"), "{stdout}");
    assert!(analyse_cli(&["--fix", "z-", "--load", load, "--out", b.to_str().unwrap()], "1").status.success());
    for f in ["grids.vdb", "deflection.ply", "deflection.json"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f} differs between 1 and 2 threads"
        );
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("deflection.json")).unwrap()).unwrap();
    for key in ["max_deflection_m", "max_at", "iterations", "relative_residual", "voxels", "voxel_size_m"] {
        assert!(summary.get(key).is_some(), "deflection.json lacks {key}");
    }
    let max = summary["max_deflection_m"].as_f64().unwrap();
    assert!(max > 0.0 && summary["relative_residual"].as_f64().unwrap() < 1e-7);
    // The grids, as OpenVDB's own tool lists them.
    let listing = std::process::Command::new("vdb_print")
        .arg("-l")
        .arg(a.join("grids.vdb"))
        .output()
        .expect("vdb_print (scripts/setup installs it)");
    let listing = String::from_utf8_lossy(&listing.stdout);
    for grid in ["occupancy", "deflection", "deflection_mapped", "von_mises"] {
        assert!(listing.contains(&format!("Name: {grid}")), "no {grid} grid in:\n{listing}");
    }
    // The coloured surface carries the deflection per vertex; importing it
    // back gives a field of the same size.
    let ply = swarmcast::foundation::mesh::io::read_ply_points(&a.join("deflection.ply")).unwrap();
    let names: Vec<&str> = ply.scalars.iter().map(|s| s.name.as_str()).collect();
    assert!(names.contains(&"deflection") && names.contains(&"red"), "{names:?}");
    let surface_max =
        ply.scalars.iter().find(|s| s.name == "deflection").unwrap().values.iter().copied().fold(0.0, f64::max);
    assert!(surface_max > 0.5 * max && surface_max <= max * 1.0001, "surface {surface_max} vs {max}");
    let c = dir.path("c");
    let out =
        analyse_cli(&["--deflection", a.join("deflection.ply").to_str().unwrap(), "--out", c.to_str().unwrap()], "2");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let imported: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(c.join("deflection.json")).unwrap()).unwrap();
    let imported_max = imported["max_deflection_m"].as_f64().unwrap();
    assert!(
        (imported_max - surface_max).abs() < 0.05 * surface_max,
        "imported max {imported_max} vs surface max {surface_max}"
    );
    assert!(imported["iterations"].is_null());

    // An unsupported element: a clear error, no output folder.
    let d = dir.path("d");
    let out = analyse_cli(&["--set", "deflection.analysis.supports=[]", "--out", d.to_str().unwrap()], "2");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr.contains("custom_column_twisted_01") && stderr.contains("no supports") && !stderr.contains("panicked"),
        "{stderr}"
    );
    assert!(!d.exists());
}

#[test]
fn imported_points_move_into_voxels() {
    let dir = scratch("import");
    let v = beam(1.0, 0.2, 0.2, 0.05);
    let value = |p: DVec3| p.x + 2.0 * p.y - p.z;
    // Points at the voxel centres: taken exactly.
    let centres: Vec<DVec3> = v.coords.iter().map(|c| v.frame.to_world(c.as_dvec3())).collect();
    let csv = dir.path("field.csv");
    let text: String = std::iter::once("x,y,z,value\n".to_string())
        .chain(centres.iter().map(|p| format!("{},{},{},{}\n", p.x, p.y, p.z, value(*p))))
        .collect();
    std::fs::write(&csv, text).unwrap();
    let points = fem::import::read_points(&csv, None).unwrap();
    let field = fem::import::voxel_values(&v, &points, &csv, "beam").unwrap();
    for (p, f) in centres.iter().zip(&field.deflection) {
        assert!((*f as f64 - value(*p)).abs() < 1e-5);
    }
    assert!(field.mapped.iter().all(|m| (-1.0..=1.0).contains(m)));
    assert!(field.mapped.contains(&-1.0) && field.mapped.contains(&1.0));
    // Points on one half only: the other half is not covered.
    let half = dir.path("half.csv");
    let text: String =
        centres.iter().filter(|p| p.x < 0.5).map(|p| format!("{},{},{},{}\n", p.x, p.y, p.z, value(*p))).collect();
    std::fs::write(&half, text).unwrap();
    let points = fem::import::read_points(&half, None).unwrap();
    let e = fem::import::voxel_values(&v, &points, &half, "beam").err().unwrap().to_string();
    assert!(e.contains("half.csv") && e.contains("do not cover element beam"), "{e}");
    // A malformed row names its line.
    std::fs::write(&half, "1,2,3,4\n1,2,x,4\n").unwrap();
    let e = fem::import::read_points(&half, None).err().unwrap().to_string();
    assert!(e.contains("line 2"), "{e}");
}

#[test]
fn cluster_command_stores_the_deflection_with_the_clusters() {
    let dir = scratch("cluster_deflection");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_swarmcast"))
        .arg("cluster")
        .arg(fixture("sample_model.obj"))
        .args([
            "--element",
            "custom_column_twisted_01",
            "--modules",
            "4",
            "--voxel",
            "0.05",
            "--interface",
            "voxel",
            "--fix",
            "z-",
            "--out",
        ])
        .arg(dir.path("out"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let listing = std::process::Command::new("vdb_print").arg("-l").arg(dir.path("out/grids.vdb")).output().unwrap();
    let listing = String::from_utf8_lossy(&listing.stdout);
    for grid in ["occupancy", "cluster_id", "deflection", "deflection_mapped"] {
        assert!(listing.contains(&format!("Name: {grid}")), "no {grid} grid");
    }
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path("out/report.json")).unwrap()).unwrap();
    let means: Vec<f64> =
        report["modules"].as_array().unwrap().iter().map(|m| m["deflection_mean"].as_f64().unwrap()).collect();
    assert!(means.iter().all(|m| (-1.0..=1.0).contains(m)), "{means:?}");
    // A column standing on the ground deflects most at the top: the modules differ.
    let spread =
        means.iter().copied().fold(f64::NEG_INFINITY, f64::max) - means.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(spread > 0.2, "{means:?}");
    assert!(report["modules"][0]["interface_deflection_mean"].is_f64());
}
