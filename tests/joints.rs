//! Planar joints (`interface = "planar"`): one plane per joint, the exact
//! partition kept, and a joint gap that sets each module back.

use crate::common::{fixture, scratch, small_config};
use crate::meshlab::meshlab;
use glam::{DQuat, DVec3};
use swarmcast::app::pipeline::{modularize_element, Ctx, PartitionRow};
use swarmcast::foundation::mesh::io::{load_model, write_obj, write_stl, ObjGroup, Unit};
use swarmcast::foundation::mesh::{HygieneParams, Mesh};
use swarmcast::foundation::shapes::box_mesh;
use swarmcast::stages::cut::joint_measures::JointMeasures;
use swarmcast::stages::cut::report::measure;
use swarmcast::stages::cut::{cut_element, CutElement, CutParams, Interface, JointMode};
use swarmcast::stages::voxel::{voxelize_element, VoxelParams};

/// A 3 × 1 × 0.25 m wall, turned off the grid about two axes.
fn turned_wall() -> Mesh {
    let turn = DQuat::from_rotation_z(0.3) * DQuat::from_rotation_x(0.2);
    box_mesh(DVec3::ZERO, DVec3::new(3.0, 0.25, 1.0)).map_positions(|p| turn * p)
}

/// The wall cut in two along an oblique plane through its middle: every
/// voxel labelled by the side of the plane its centre lies on.
fn wall_in_two(gap: f64) -> (Mesh, CutElement, DVec3) {
    let wall = turned_wall();
    let voxels = voxelize_element(&wall, &VoxelParams { voxel_size: 0.04, ..Default::default() }).unwrap();
    let turn = DQuat::from_rotation_z(0.3) * DQuat::from_rotation_x(0.2);
    let normal = turn * DVec3::new(1.0, 0.35, 0.5).normalize();
    let middle = turn * DVec3::new(1.5, 0.125, 0.5);
    let labels: Vec<i32> = voxels
        .coords
        .iter()
        .map(|c| i32::from(normal.dot(voxels.frame.to_world(c.as_dvec3()) - middle) > 0.0))
        .collect();
    let distance = vec![0.0; labels.len()];
    let params = CutParams { interface: Interface::Planar, joint_gap_m: gap, ..Default::default() };
    let cut = cut_element(&wall, voxels, &labels, &distance, 2, &params, "wall").unwrap();
    (wall, cut, normal)
}

/// The wall cut in two along a cylinder across its thickness (radius 1 m,
/// bulging 0.13 m — over three voxels — over the wall's height): no plane
/// fits, a smooth surface does.
fn wall_in_two_curved(gap: f64) -> (Mesh, CutElement) {
    let wall = turned_wall();
    let voxels = voxelize_element(&wall, &VoxelParams { voxel_size: 0.04, ..Default::default() }).unwrap();
    let turn = DQuat::from_rotation_z(0.3) * DQuat::from_rotation_x(0.2);
    let labels: Vec<i32> = voxels
        .coords
        .iter()
        .map(|c| {
            let p = turn.inverse() * voxels.frame.to_world(c.as_dvec3());
            i32::from((p.x - 0.5).hypot(p.z - 0.5) > 1.0)
        })
        .collect();
    let distance = vec![0.0; labels.len()];
    let params = CutParams { interface: Interface::Planar, joint_gap_m: gap, ..Default::default() };
    let cut = cut_element(&wall, voxels, &labels, &distance, 2, &params, "wall").unwrap();
    (wall, cut)
}

fn meshes(cut: &CutElement) -> Vec<Mesh> {
    cut.modules.solids.iter().map(|s| s.to_mesh().unwrap()).collect()
}

/// The modules of `wall` fill it exactly without overlapping, each one
/// closed piece that passes MeshLab as OBJ and as STL (written under
/// `scratch_name`).
fn assert_partition(wall: &Mesh, cut: &CutElement, scratch_name: &str) {
    let (modules, check) = measure("wall", wall, cut).unwrap();
    let volume = wall.signed_volume();
    assert!((check.modules_volume_sum_m3 - volume).abs() <= 1e-6 * volume, "{check:?}");
    assert!(check.max_overlap_m3 <= 1e-9 * volume, "{check:?}");
    assert!(modules.iter().all(|m| m.pieces == 1 && m.self_contacts == 0), "{modules:?}");
    let dir = scratch(scratch_name);
    let mut files = Vec::new();
    for (i, m) in meshes(cut).iter().enumerate() {
        let obj = dir.path(&format!("module_{i}.obj"));
        let stl = dir.path(&format!("module_{i}.stl"));
        write_obj(&obj, &[ObjGroup { name: "m", mesh: m, material: None }], None).unwrap();
        write_stl(&stl, m).unwrap();
        files.extend([obj, stl]);
    }
    for v in meshlab(&files) {
        assert!(v.two_manifold && v.boundary_edges == 0 && v.components == 1, "{} fails MeshLab", v.file);
    }
}

fn assert_planar(name: &str, joints: &[JointMeasures]) {
    for j in joints {
        let rms = j.plane_rms_m.unwrap_or_else(|| panic!("{name}: joint {:?} has no plane", j.modules));
        assert!(rms <= 1e-4, "{name}: joint {:?} is {rms} m RMS off its plane", j.modules);
        assert!(j.area_ratio <= 1.01, "{name}: joint {:?} area ratio {}", j.modules, j.area_ratio);
        assert!(j.off_10_deg <= 0.01, "{name}: joint {:?}: {} of its area over 10° off", j.modules, j.off_10_deg);
        assert!(j.rim_area_m2 < j.area_m2, "{name}: joint {:?} is all rim", j.modules);
    }
}

#[test]
fn an_oblique_joint_through_a_wall_is_one_plane_and_the_modules_partition_the_wall() {
    let (wall, cut, normal) = wall_in_two(0.0);
    let (_, check) = measure("wall", &wall, &cut).unwrap();
    assert_eq!(check.joints.len(), 1, "{:?}", check.joints);
    let joint = &check.joints[0];
    assert_eq!(joint.mode, "planar");
    assert_planar("wall", &check.joints);
    // The fitted plane is the one the voxels were labelled by, to within
    // the staircase's tilt.
    let fitted = DVec3::from_array(joint.plane_normal.unwrap());
    assert!(fitted.angle_between(normal).to_degrees() < 3.0, "{fitted} against {normal}");
    // The joint crosses the whole wall section: about 0.25 × 1 m over the
    // cosine of its tilt.
    assert!((0.25..0.45).contains(&joint.area_m2), "{}", joint.area_m2);
    assert_partition(&wall, &cut, "planar_wall");
}

#[test]
fn a_curved_joint_falls_back_to_a_smooth_surface_and_still_partitions_the_wall() {
    let (wall, cut) = wall_in_two_curved(0.0);
    assert_eq!(cut.joints.len(), 1);
    assert_eq!(cut.joints[0].mode, JointMode::Smooth, "{:?}", cut.joints[0]);
    assert!(cut.joints[0].plane.is_none() && cut.joints[0].fit_deviation_m < 0.06, "{:?}", cut.joints[0]);
    let (_, check) = measure("wall", &wall, &cut).unwrap();
    let joint = &check.joints[0];
    assert_eq!(joint.mode, "smooth");
    assert!(joint.area_ratio <= 1.01 && joint.off_10_deg <= 0.01, "{joint:?}");
    assert_partition(&wall, &cut, "smooth_wall");
    let volume = wall.signed_volume();
    // With a 10 mm gap: the modules and the joint fill the wall, and the
    // joint's volume is the gap times its area.
    let gap = 0.010;
    let (_, gapped) = wall_in_two_curved(gap);
    let (_, check) = measure("wall", &wall, &gapped).unwrap();
    let sum = check.modules_volume_sum_m3 + check.joint_volume_m3;
    assert!((sum - volume).abs() <= 1e-6 * volume, "{sum} against {volume}");
    let joint = &check.joints[0];
    assert!((check.joint_volume_m3 / (gap * joint.area_m2) - 1.0).abs() < 0.03, "{check:?}");
}

#[test]
fn a_joint_gap_sets_each_module_back_by_half_of_it() {
    let gap = 0.010;
    let (wall, cut, _) = wall_in_two(gap);
    let (modules, check) = measure("wall", &wall, &cut).unwrap();
    assert!(modules.iter().all(|m| m.pieces == 1), "{modules:?}");
    let volume = wall.signed_volume();
    assert!(check.joint_volume_m3 > 0.0);
    let sum = check.modules_volume_sum_m3 + check.joint_volume_m3;
    assert!((sum - volume).abs() <= 1e-6 * volume, "{sum} against {volume}");
    // The joint volume is the gap times the joint's area.
    let joint = &cut.joints[0];
    let (point, n) = joint.plane.unwrap();
    let area = check.joints[0].area_m2;
    assert!((check.joint_volume_m3 / (gap * area) - 1.0).abs() < 0.02, "{} for {area} m²", check.joint_volume_m3);
    // Module 0 ends 5 mm before the plane, module 1 starts 5 mm after it:
    // between them, 10 mm.
    let m = meshes(&cut);
    let reach = |mesh: &Mesh| -> Vec<f64> { mesh.positions.iter().map(|&p| n.dot(p - point)).collect() };
    let end = reach(&m[0]).into_iter().fold(f64::MIN, f64::max);
    let start = reach(&m[1]).into_iter().fold(f64::MAX, f64::min);
    assert!((start - end - gap).abs() <= 1e-4, "modules {:.5} m apart", start - end);
    assert!((end + gap / 2.0).abs() <= 1e-4 && (start - gap / 2.0).abs() <= 1e-4, "{end} {start}");
}

#[test]
fn fixture_elements_get_planar_joints() {
    let model = load_model(&fixture("sample_model.obj"), Unit::M, &HygieneParams::default()).unwrap();
    let text = format!("{}[cut]\ninterface = \"planar\"\n", small_config(1, 1));
    let config = swarmcast::app::config::Config::from_toml(&text).unwrap();
    assert_eq!(config.cut.interface, Interface::Planar);
    for name in ["custom_column_twisted_01", "combinatorial_beam_soffit_01", "combinatorial_column_sculpted_01"] {
        let element = model.element(name).unwrap();
        let e = modularize_element(element.mesh(), &config, &Ctx::default(), name).unwrap();
        let row = PartitionRow::from(&e.partition);
        assert!(row.exact(), "{name}: {row:?}");
        assert!(!e.partition.joints.is_empty(), "{name}: no joints");
        assert_planar(name, &e.partition.joints);
    }
}

#[test]
fn planar_cuts_are_identical_at_any_thread_count() {
    let cut_with = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let (_, cut, _) = wall_in_two(0.0);
            let (_, gapped, _) = wall_in_two(0.01);
            [meshes(&cut), meshes(&gapped)]
        })
    };
    let bits = |m: &Mesh| {
        (m.positions.iter().map(|p| p.to_array().map(f64::to_bits)).collect::<Vec<_>>(), m.triangles.clone())
    };
    let (one, two) = (cut_with(1), cut_with(2));
    for (a, b) in one.iter().flatten().zip(two.iter().flatten()) {
        assert!(bits(a) == bits(b), "a module differs between 1 and 2 threads");
    }
}

#[test]
fn a_joint_gap_without_planar_joints_is_refused() {
    use swarmcast::app::config::Config;
    let check = |text: &str| Config::from_toml(text).unwrap().validate();
    let fine = check("[cut]\ninterface = \"fine\"\njoint_gap_m = 0.01\n").unwrap_err();
    assert!(fine.contains("cut.joint_gap_m needs cut.interface = \"planar\""), "{fine}");
    let negative = check("[cut]\ninterface = \"planar\"\njoint_gap_m = -0.01\n").unwrap_err();
    assert!(negative.contains("cut.joint_gap_m must be"), "{negative}");
    assert!(check("[cut]\ninterface = \"planar\"\njoint_gap_m = 0.01\n").is_ok());
}
