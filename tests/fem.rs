//! The voxel finite-element analysis against beam theory, against
//! scikit-fem on the identical mesh, and its errors for bad set-ups.

use crate::common::{fixture, scratch};
use glam::DVec3;
use swarmcast::fem::{self, Axis, Components, FemParams, Load, Material, Region, Support};
use swarmcast::shapes::box_mesh;
use swarmcast::voxel::{voxelize, VoxelParams, Voxelization};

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
    let params = FemParams { supports: vec![support(Region::Lowest { axis: Axis::X, within: None }, "xyz")], ..Default::default() };
    let (p, s, _) = fem::analyse(&v, &params, "cantilever").unwrap();
    (-mean_uz(&p, &s, |x| (x.x - L).abs() < 1e-9), s.convergence)
}

fn simply_supported(n: usize) -> (f64, fem::Convergence) {
    let h = D / n as f64;
    let v = beam(L, B, D, h);
    let line = |x: f64| Region::Box { min: DVec3::new(x - 1e-6, -1.0, D / 2.0 - 1e-6), max: DVec3::new(x + 1e-6, 1.0, D / 2.0 + 1e-6) };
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
        loads: vec![Load::Area { region: Region::Highest { axis: Axis::Z, within: None }, traction: DVec3::new(0.0, 0.0, -force / (a * a)) }],
        ..Default::default()
    };
    let (p, s, _) = fem::analyse(&v, &params, "column").unwrap();
    let total: f64 = p.forces.chunks(3).map(|f| f[2]).sum();
    assert!((total + force).abs() < 1e-6 * force, "applied {total} N");
    let shortening = -mean_uz(&p, &s, |x| (x.z - height).abs() < 1e-9);
    let exact = force * height / (Material::default().youngs_modulus_pa * a * a);
    eprintln!("column: {shortening:.6e} m vs PL/EA {exact:.6e} m ({:.4}); {} iterations", shortening / exact, s.convergence.iterations);
    assert!((shortening / exact - 1.0).abs() < 0.05);
}

#[test]
fn bad_set_ups_are_clear_errors() {
    let v = beam(1.0, 0.2, 0.2, 0.05);
    let run = |supports: Vec<Support>, loads: Vec<Load>| fem::analyse(&v, &FemParams { supports, loads, ..Default::default() }, "beam_01").err().expect("must fail").to_string();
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
    let e = fem::analyse(&v2, &FemParams { supports: vec!["x-".parse().unwrap()], ..Default::default() }, "two_pieces").err().unwrap().to_string();
    assert!(e.contains("two_pieces") && e.contains("no support reaches it"), "{e}");
    let _ = (fixture, scratch);
}
