//! Planar joints (`interface = "planar"`): one plane per joint, the exact
//! partition kept, and a joint gap that sets each module back.

use crate::common::{fixture, point_triangle_distance, scratch, small_config};
use crate::meshlab::meshlab;
use glam::{DQuat, DVec3};
use swarmcast::app::pipeline::{modularize_element, Ctx, PartitionRow};
use swarmcast::foundation::mesh::io::{load_model, write_obj, write_stl, ObjGroup, Unit};
use swarmcast::foundation::mesh::{HygieneParams, Mesh};
use swarmcast::foundation::shapes::box_mesh;
use swarmcast::stages::cut::joint_measures::JointMeasures;
use swarmcast::stages::cut::report::measure;
use swarmcast::stages::cut::{
    add_shear_keys, cut_element, CheckLevel, CutElement, CutParams, Interface, JointMode, ShearKeyParams,
};
use swarmcast::stages::voxel::{voxelize_element, VoxelParams};

/// A 3 × 1 × 0.25 m wall, turned off the grid about two axes.
fn turned_wall() -> Mesh {
    let turn = DQuat::from_rotation_z(0.3) * DQuat::from_rotation_x(0.2);
    box_mesh(DVec3::ZERO, DVec3::new(3.0, 0.25, 1.0)).map_positions(|p| turn * p)
}

/// The wall cut in two along an oblique plane through its middle: every
/// voxel labelled by the side of the plane its centre lies on.
fn wall_in_two(gap: f64) -> (Mesh, CutElement, DVec3) {
    wall_in_two_with(&CutParams { interface: Interface::Planar, joint_gap_m: gap, ..Default::default() })
}

/// [`wall_in_two`] with any cut settings.
fn wall_in_two_with(params: &CutParams) -> (Mesh, CutElement, DVec3) {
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
    let cut = cut_element(&wall, voxels, &labels, &distance, 2, params, "wall").unwrap();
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
    assert_pass_meshlab(&meshes(cut), scratch_name, true);
}

/// Each of `modules` is one closed piece that passes MeshLab as STL (and
/// as OBJ with `obj`), written under `scratch_name`.
fn assert_pass_meshlab(modules: &[Mesh], scratch_name: &str, obj: bool) {
    let dir = scratch(scratch_name);
    let mut files = Vec::new();
    for (i, m) in modules.iter().enumerate() {
        let stl = dir.path(&format!("module_{i}.stl"));
        write_stl(&stl, m).unwrap();
        files.push(stl);
        if obj {
            let path = dir.path(&format!("module_{i}.obj"));
            write_obj(&path, &[ObjGroup { name: "m", mesh: m, material: None }], None).unwrap();
            files.push(path);
        }
    }
    for v in meshlab(&files) {
        assert!(v.is_closed_piece(), "{scratch_name}: {v}");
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
    // The 1.5 m limit these clusterings were checked at (the default
    // printer's 1.476 m gives the twisted column a joint between modules 0
    // and 2 that no plane separates: it falls back to smooth).
    let text = format!("{}[cut]\ninterface = \"planar\"\n[agents.limits]\nmax_dimension_m = 1.5\n", small_config(1, 1));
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

/// Keys of `keys`' size on the oblique wall joint, optionally a gap and a
/// deflection field (per voxel) given.
fn keyed_wall(keys: ShearKeyParams, gap: f64, deflection: Option<&dyn Fn(DVec3) -> f32>) -> (Mesh, CutElement) {
    let params = CutParams { interface: Interface::Planar, joint_gap_m: gap, keys, ..Default::default() };
    let (wall, mut cut, _) = wall_in_two_with(&params);
    let field: Option<Vec<f32>> =
        deflection.map(|f| cut.voxels.coords.iter().map(|c| f(cut.voxels.frame.to_world(c.as_dvec3()))).collect());
    add_shear_keys(&mut cut, field.as_deref(), &keys).unwrap();
    (wall, cut)
}

/// A square frustum's volume: base side `a`, top side `b`, height `h`.
fn frustum(a: f64, b: f64, h: f64) -> f64 {
    h / 3.0 * (a * a + b * b + a * b)
}

#[test]
fn shear_keys_move_their_volume_exactly_from_one_module_to_the_other() {
    let keys = ShearKeyParams { enabled: true, area_per_key_m2: 0.1, ..Default::default() };
    let (wall, plain, _) = wall_in_two(0.0);
    let (_, check) = measure("wall", &wall, &plain).unwrap();
    let area = check.joints[0].area_m2;
    let wanted = area / keys.area_per_key_m2;
    assert!((wanted - wanted.round()).abs() < 0.3, "{area} m²: the expected count is a tie");
    let (_, keyed) = keyed_wall(keys, 0.0, None);
    let joint = &keyed.joints[0];
    assert_eq!(joint.keys.keys.len(), wanted.round() as usize, "{:?}", joint.keys);
    assert_eq!(joint.keys.dropped, 0);
    // Each key: a 100 mm square frustum 25 mm high with 30° flanks.
    let top = keys.width_m - 2.0 * keys.depth_m * keys.flank_deg.to_radians().tan();
    let key = frustum(keys.width_m, top, keys.depth_m);
    let n = joint.keys.keys.len() as f64;
    let volumes = |cut: &CutElement| cut.modules.solids.iter().map(|s| s.volume()).collect::<Vec<_>>();
    let (before, after) = (volumes(&plain), volumes(&keyed));
    assert!((after[0] - before[0] - n * key).abs() < 1e-9, "gained {} for {n} keys of {key}", after[0] - before[0]);
    assert!((before[1] - after[1] - n * key).abs() < 1e-9, "lost {} for {n} keys of {key}", before[1] - after[1]);
    assert_partition(&wall, &keyed, "keyed_wall");
    // The joint's plane is measured without the keys' faces.
    let (_, check) = measure("wall", &wall, &keyed).unwrap();
    assert_eq!(check.joints[0].shear_keys, joint.keys.keys.len());
    assert!(check.joints[0].plane_rms_m.unwrap() <= 1e-4, "{:?}", check.joints[0]);
}

#[test]
fn keyed_modules_a_gap_apart_stay_the_gap_apart() {
    let gap = 0.010;
    let keys = ShearKeyParams { enabled: true, area_per_key_m2: 0.1, ..Default::default() };
    let (wall, cut) = keyed_wall(keys, gap, None);
    assert!(!cut.joints[0].keys.keys.is_empty());
    let (modules, check) = measure("wall", &wall, &cut).unwrap();
    assert!(modules.iter().all(|m| m.pieces == 1), "{modules:?}");
    let volume = wall.signed_volume();
    let sum = check.modules_volume_sum_m3 + check.joint_volume_m3;
    assert!((sum - volume).abs() <= 1e-6 * volume, "{sum} against {volume}");
    // Closest approach of the two modules around the keys: vertex to
    // face, both ways (parallel flanks and faces meet there).
    let m = meshes(&cut);
    let centres: Vec<DVec3> = cut.joints[0].keys.keys.iter().map(|k| DVec3::from_array(k.centre)).collect();
    let near = |p: DVec3| centres.iter().any(|c| c.distance(p) < 0.15);
    let closest = |from: &Mesh, to: &Mesh| {
        from.positions
            .iter()
            .filter(|&&p| near(p))
            .flat_map(|&p| (0..to.triangles.len()).map(move |t| point_triangle_distance(p, to.corners(t))))
            .fold(f64::INFINITY, f64::min)
    };
    let apart = closest(&m[0], &m[1]).min(closest(&m[1], &m[0]));
    assert!((apart - gap).abs() <= 1e-4, "keyed modules {apart:.5} m apart");
    assert_pass_meshlab(&m, "keyed_gap_wall", false);
}

#[test]
fn more_keys_gather_where_the_joint_deflects_more() {
    let keys = ShearKeyParams { enabled: true, area_per_key_m2: 0.1, ..Default::default() };
    let (_, plain) = keyed_wall(keys, 0.0, None);
    // The upper half of the wall deflects most, the lower least.
    let turn = DQuat::from_rotation_z(0.3) * DQuat::from_rotation_x(0.2);
    let upper = |p: DVec3| (turn.inverse() * p).z > 0.5;
    let (_, weighted) = keyed_wall(keys, 0.0, Some(&|p| if upper(p) { 1.0 } else { -1.0 }));
    let (few, many) = (&plain.joints[0].keys.keys, &weighted.joints[0].keys.keys);
    assert!(many.len() > few.len(), "{} keys with the deflection, {} without", many.len(), few.len());
    let high = many.iter().filter(|k| upper(DVec3::from_array(k.centre))).count();
    assert!(high > many.len() - high, "{high} of {} keys in the half that deflects more", many.len());
}

#[test]
fn shear_keys_need_planar_joints_and_a_key_with_a_top() {
    use swarmcast::app::config::Config;
    let check = |text: &str| Config::from_toml(text).unwrap().validate();
    let fine = check("[cut]\ninterface = \"fine\"\n[cut.keys]\nenabled = true\n").unwrap_err();
    assert!(fine.contains("cut.keys needs cut.interface = \"planar\""), "{fine}");
    let pointed = check("[cut]\ninterface = \"planar\"\n[cut.keys]\nenabled = true\ndepth_m = 0.1\n").unwrap_err();
    assert!(pointed.contains("has no top"), "{pointed}");
    assert!(check("[cut]\ninterface = \"planar\"\n[cut.keys]\nenabled = true\n").is_ok());
}

/// The holdout shell of seed 4255 (from the family the test below uses), whose first
/// planar placement is not exact: its cut is placed again.
fn retried_planar_shell() -> (Mesh, swarmcast::app::config::Config) {
    use rand::SeedableRng;
    use swarmcast::foundation::shapes::families::{generate, ParamRange, ShapeClass};
    // (Seed 4255: the first, from 4250 on, whose planar placement is
    // inexact since ties between clusters go to the lower id; 4250 was
    // before, with Manifold 4; 4264 with Manifold 3.0's hulls in canonical
    // order, 4252 before that.)
    let mut rng = rand::rngs::StdRng::seed_from_u64(4255);
    // With the default printer: the agents steer by `[print.printer]`, and
    // this clustering is the one whose first placement is inexact.
    let small = small_config(1, 1).replace("extrusion_width_m = 0.006\nlayer_height_m = 0.004\n", "");
    let text = format!("{small}[cut]\ninterface = \"planar\"\n[deflection]\nsource = \"none\"\n");
    let mesh = generate(ShapeClass::Custom, "shell", &mut rng, ParamRange::Holdout).unwrap().mesh;
    (mesh, swarmcast::app::config::Config::from_toml(&text).unwrap())
}

#[test]
fn a_planar_cut_placed_again_is_identical_at_any_thread_count() {
    let (mesh, config) = retried_planar_shell();
    let cut_with = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| modularize_element(&mesh, &config, &Ctx::default(), "shell").unwrap())
    };
    let (one, two) = (cut_with(1), cut_with(2));
    // The retry is what this test is about: the first placement must have
    // been inexact (if it no longer is, pick another element).
    let level = one.partition.placement_checks;
    assert!(matches!(level, Some(CheckLevel::NearElement | CheckLevel::Everywhere)), "{level:?}");
    assert_eq!(level, two.partition.placement_checks);
    let bits = |m: &Mesh| {
        (m.positions.iter().map(|p| p.to_array().map(f64::to_bits)).collect::<Vec<_>>(), m.triangles.clone())
    };
    let (a, b) = (meshes(&one.clustered), meshes(&two.clustered));
    assert_eq!(a.len(), b.len());
    assert!(a.iter().zip(&b).all(|(a, b)| bits(a) == bits(b)), "a module differs between 1 and 2 threads");
}

#[test]
fn generated_elements_no_parameter_was_tuned_on_are_cut_exactly_with_planar_joints() {
    use rand::SeedableRng;
    use swarmcast::foundation::shapes::families::{generate, ParamRange, ShapeClass};
    // A seed no parameter was tuned on; the sweep in scripts/joint-sweep
    // runs more seeds and families.
    // (Seed 4252: the first, from 4242 on, whose planar placement is inexact
    // since the module count adapts.)
    let mut rng = rand::rngs::StdRng::seed_from_u64(4252);
    let text = format!("{}[cut]\ninterface = \"planar\"\n[deflection]\nsource = \"none\"\n", small_config(1, 1));
    let config = swarmcast::app::config::Config::from_toml(&text).unwrap();
    for (class, family) in
        [(ShapeClass::Custom, "shell"), (ShapeClass::Custom, "blob"), (ShapeClass::Combinatorial, "curved_soffit")]
    {
        let mesh = generate(class, family, &mut rng, ParamRange::Holdout).unwrap().mesh;
        let e = modularize_element(&mesh, &config, &Ctx::default(), family).unwrap();
        let row = PartitionRow::from(&e.partition);
        assert!(row.exact(), "{family}: {row:?}");
        assert!(e.kernel.iter().all(|m| m.pieces == 1), "{family}: a module in pieces");
        // Planar (or smooth) joints, or every joint fine where the planar
        // cut was not exact.
        let fell_back = e.partition.interface_fallback.is_some();
        assert!(
            e.partition.joints.iter().all(|j| (j.mode == "fine") == fell_back),
            "{family}: {:?}",
            e.partition.joints.iter().map(|j| &j.mode).collect::<Vec<_>>()
        );
        assert_pass_meshlab(&meshes(&e.clustered), &format!("generated_{family}"), false);
    }
}

/// Closest approach of two modules: vertex to face, both ways (their joint
/// faces are parallel, so the closest points include a vertex).
fn closest_approach(a: &Mesh, b: &Mesh) -> f64 {
    let one_way = |from: &Mesh, to: &Mesh| {
        from.positions
            .iter()
            .flat_map(|&p| (0..to.triangles.len()).map(move |t| point_triangle_distance(p, to.corners(t))))
            .fold(f64::INFINITY, f64::min)
    };
    one_way(a, b).min(one_way(b, a))
}

#[test]
fn generated_elements_cut_by_one_power_diagram_have_exactly_planar_joints_and_the_gap() {
    use rand::SeedableRng;
    use swarmcast::foundation::shapes::families::{generate, ParamRange, ShapeClass};
    // A seed no parameter was tuned on, chosen before this test first ran.
    let mut rng = rand::rngs::StdRng::seed_from_u64(5151);
    let config_with = |gap: f64| {
        let text = format!(
            // The sculpted block is 1.56 m thick: cut through, as the joints
            // are what is tested here.
            "{}[cut]\ninterface = \"planar\"\njoint_gap_m = {gap}\n[deflection]\nsource = \"none\"\n[agents]\ncut_through_thickness = true\n",
            small_config(1, 1)
        );
        swarmcast::app::config::Config::from_toml(&text).unwrap()
    };
    let mut by_diagram = 0;
    for (class, family) in [
        (ShapeClass::Combinatorial, "sculpted_sides"),
        (ShapeClass::Combinatorial, "curved_soffit"),
        (ShapeClass::Custom, "tapered"),
        (ShapeClass::Custom, "twisted"),
    ] {
        let mesh = generate(class, family, &mut rng, ParamRange::Holdout).unwrap().mesh;
        let e = modularize_element(&mesh, &config_with(0.0), &Ctx::default(), family).unwrap();
        let row = PartitionRow::from(&e.partition);
        assert!(row.exact(), "{family}: {row:?}");
        if e.partition.placement_checks != Some(CheckLevel::Diagram) {
            continue;
        }
        by_diagram += 1;
        // Every joint one plane to rounding, rim and all (at 0.08 m voxels
        // most of a small element's joint area lies within a voxel of a
        // junction or the surface), and smooth by the figures.
        for j in &e.partition.joints {
            let off = j.plane_rms_with_rim_m.unwrap_or_else(|| panic!("{family}: joint {:?} has no plane", j.modules));
            assert!(off <= 1e-7, "{family}: joint {:?} {off} m RMS off its plane", j.modules);
            assert!(j.area_ratio <= 1.01 && j.off_10_deg <= 0.01, "{family}: {j:?}");
        }
        assert_pass_meshlab(&meshes(&e.clustered), &format!("diagram_{family}"), true);
        // With a 10 mm gap: the same diagram, every pair of neighbouring
        // modules 10 mm apart, and the element = modules + joints.
        let gap = 0.010;
        let g = modularize_element(&mesh, &config_with(gap), &Ctx::default(), family).unwrap();
        assert_eq!(g.partition.placement_checks, Some(CheckLevel::Diagram), "{family}");
        let sum = g.partition.modules_volume_sum_m3 + g.partition.joint_volume_m3;
        let volume = g.partition.volume_m3;
        assert!((sum - volume).abs() <= 1e-6 * volume, "{family}: {sum} against {volume}");
        let m = meshes(&g.clustered);
        for j in &e.partition.joints {
            let apart = closest_approach(&m[j.modules[0]], &m[j.modules[1]]);
            assert!((apart - gap).abs() <= 1e-4, "{family}: modules {:?} {apart:.5} m apart", j.modules);
        }
        assert_pass_meshlab(&m, &format!("diagram_gap_{family}"), false);
    }
    assert!(by_diagram >= 2, "only {by_diagram} of 4 elements cut by one diagram");
}
