//! Manifold wrapper: booleans, measures, errors, and the full round trip
//! mesh → Solid → boolean → mesh → file → reader.

use crate::common::*;
use glam::{DAffine3, DVec2, DVec3};
use std::f64::consts::TAU;
use swarmcast::foundation::error::{Error, ManifoldStatus};
use swarmcast::foundation::mesh::io::{load_model, write_obj, write_ply, write_stl, ObjGroup, Unit};
use swarmcast::foundation::mesh::{HygieneParams, Mesh};
use swarmcast::foundation::shapes::{box_mesh, cylinder};
use swarmcast::foundation::solid::{BooleanOp, Solid};

const SEGMENTS: usize = 48;

/// A 2 m cube centred on the origin minus a vertical 48-gon prism of radius 0.5.
fn box_minus_cylinder() -> (Solid, f64) {
    let cube = Solid::from_mesh(&box_mesh(DVec3::splat(-1.0), DVec3::splat(1.0)), "cube").unwrap();
    let drill = Solid::from_mesh(&cylinder(DVec3::new(0.0, 0.0, -2.0), 0.5, 4.0, SEGMENTS), "drill").unwrap();
    let n = SEGMENTS as f64;
    let polygon_area = n / 2.0 * 0.25 * (TAU / n).sin();
    (cube.difference(&drill, "cube − drill").unwrap(), 8.0 - polygon_area * 2.0)
}

#[test]
fn boolean_volume_matches_analytic() {
    let (result, expected) = box_minus_cylinder();
    assert_close(result.volume(), expected, 1e-12, "volume");
    assert_eq!(result.genus(), 1, "a drilled cube is a torus");
    assert_eq!(result.component_count().unwrap(), 1);
    let n = SEGMENTS as f64;
    let side = 2.0 * 0.5 * (TAU / n / 2.0).sin();
    let expected_area = 6.0 * 4.0 - 2.0 * (n / 2.0 * 0.25 * (TAU / n).sin()) + n * side * 2.0;
    assert_close(result.surface_area(), expected_area, 1e-12, "area");
}

#[test]
fn round_trip_through_every_file_format_stays_closed_and_exact() {
    let dir = scratch("round_trip");
    let (result, expected) = box_minus_cylinder();
    let mesh = result.to_mesh().unwrap();
    assert!(mesh.edge_census().is_closed_manifold());
    let obj = dir.path("drilled.obj");
    let stl = dir.path("drilled.stl");
    let ply = dir.path("drilled.ply");
    write_obj(&obj, &[ObjGroup { name: "drilled", mesh: &mesh, material: None }], None).unwrap();
    write_stl(&stl, &mesh).unwrap();
    write_ply(&ply, &mesh, None).unwrap();
    for (path, tolerance) in [(&obj, 1e-12), (&ply, 1e-12), (&stl, 1e-6)] {
        let model = load_model(path, Unit::M, &HygieneParams::default()).unwrap();
        let back = model.elements[0].mesh();
        assert!(back.edge_census().is_closed_manifold(), "{}", path.display());
        assert_close(back.signed_volume(), expected, tolerance, &path.display().to_string());
        let again = Solid::from_mesh(back, "re-read").unwrap();
        assert_eq!(again.genus(), 1);
        assert_close(again.volume(), expected, tolerance, "re-read solid");
    }
}

#[test]
fn intersection_union_and_transform() {
    let a = Solid::from_mesh(&box_mesh(DVec3::ZERO, DVec3::splat(2.0)), "a").unwrap();
    let b = a.transformed(&DAffine3::from_translation(DVec3::splat(1.0))).unwrap();
    assert_close(a.intersection(&b, "a ∩ b").unwrap().volume(), 1.0, 1e-12, "intersection");
    assert_close(a.union(&b, "a ∪ b").unwrap().volume(), 15.0, 1e-12, "union");
    let turned = a.transformed(&DAffine3::from_rotation_z(0.3)).unwrap();
    assert_close(turned.volume(), 8.0, 1e-12, "rotation keeps volume");
    assert_close(a.hull().unwrap().volume(), 8.0, 1e-12, "hull of a box");
}

#[test]
fn empty_results_are_errors_unless_asked_for() {
    let a = Solid::from_mesh(&box_mesh(DVec3::ZERO, DVec3::ONE), "a").unwrap();
    let far = Solid::from_mesh(&box_mesh(DVec3::splat(5.0), DVec3::splat(6.0)), "far").unwrap();
    let err = a.intersection(&far, "module 3").err().expect("empty intersection must be an error");
    assert!(matches!(err, Error::EmptyResult { .. }));
    assert_eq!(err.to_string(), "module 3: the result is empty");
    assert!(a.boolean(&far, BooleanOp::Intersection).unwrap().is_none());
}

#[test]
fn manifold_rejects_open_and_non_manifold_meshes() {
    let mut open = box_mesh(DVec3::ZERO, DVec3::ONE);
    open.triangles.pop();
    let err = Solid::from_mesh(&open, "wall_03").err().unwrap();
    assert!(matches!(err, Error::Manifold { status: ManifoldStatus::NotManifold, .. }), "{err}");
    assert_eq!(err.to_string(), "wall_03: Manifold reports NotManifold");
    let mut bad_index: Mesh = box_mesh(DVec3::ZERO, DVec3::ONE);
    bad_index.triangles[0][0] = 99;
    let err = Solid::from_mesh(&bad_index, "x").err().unwrap();
    assert!(matches!(err, Error::Manifold { status: ManifoldStatus::VertexOutOfBounds, .. }), "{err}");
    let mut nan = box_mesh(DVec3::ZERO, DVec3::ONE);
    nan.positions[0].x = f64::NAN;
    let err = Solid::from_mesh(&nan, "x").err().unwrap();
    assert!(matches!(err, Error::Manifold { status: ManifoldStatus::NonFiniteVertex, .. }), "{err}");
}

#[test]
fn slices_and_extrusions() {
    let square = vec![DVec2::new(0.0, 0.0), DVec2::new(1.0, 0.0), DVec2::new(1.0, 1.0), DVec2::new(0.0, 1.0)];
    let hole = vec![DVec2::new(0.25, 0.25), DVec2::new(0.25, 0.75), DVec2::new(0.75, 0.75), DVec2::new(0.75, 0.25)];
    let solid = Solid::extrude(&[square, hole], 2.0, 0, 0.0, DVec2::ONE).unwrap();
    assert_close(solid.volume(), 2.0 * 0.75, 1e-12, "extruded volume");
    let loops = solid.slice(1.0).unwrap();
    assert_eq!(loops.len(), 2);
    let area: f64 =
        loops.iter().map(|l| 0.5 * (0..l.len()).map(|i| l[i].perp_dot(l[(i + 1) % l.len()])).sum::<f64>()).sum();
    assert_close(area, 0.75, 1e-12, "section area");
}

#[test]
fn union_of_face_touching_boxes_is_one_piece() {
    let a = Solid::from_mesh(&box_mesh(DVec3::ZERO, DVec3::ONE), "a").unwrap();
    let b = Solid::from_mesh(&box_mesh(DVec3::new(1.0, 0.0, 0.0), DVec3::new(2.0, 1.0, 1.0)), "b").unwrap();
    let u = a.union(&b, "u").unwrap();
    assert_eq!(u.component_count().unwrap(), 1);
    assert_close(u.volume(), 2.0, 1e-12, "volume");
}

#[test]
fn a_void_belongs_to_the_piece_around_it() {
    use swarmcast::foundation::shapes::box_mesh;
    let outer = Solid::from_mesh(&box_mesh(DVec3::ZERO, DVec3::splat(1.0)), "outer").unwrap();
    let hole = Solid::from_mesh(&box_mesh(DVec3::splat(0.4), DVec3::splat(0.6)), "hole").unwrap();
    let far = Solid::from_mesh(&box_mesh(DVec3::splat(2.0), DVec3::splat(2.5)), "far").unwrap();
    let hollow = outer.difference(&hole, "hollow").unwrap();
    assert_eq!(hollow.component_count().unwrap(), 1);
    let two = hollow.union(&far, "two").unwrap();
    assert_eq!(two.component_count().unwrap(), 2);
    let parts = two.components().unwrap();
    assert_eq!(parts.len(), 2);
    assert!((parts[0].volume() - (1.0 - 0.008)).abs() < 1e-12, "the hollow box keeps its void: {}", parts[0].volume());
    assert!((parts[1].volume() - 0.125).abs() < 1e-12);
}

/// Manifold 3.0 grouped coplanar faces with a read of uninitialised memory
/// whenever a triangle's first edge ran from a higher to a lower vertex
/// index, so the same boolean could merge other faces (and output other
/// triangles) depending on what the heap held before; `Solid::from_mesh`
/// used to rotate every triangle to start at its smallest vertex. Manifold
/// 4 does not need that: here every triangle starts at its largest vertex,
/// the heap is filled with garbage between two runs of the same
/// intersections of the twisted column with voxel-staircase cutters (many
/// coplanar faces), and the modules come out bit-identical.
#[test]
fn booleans_are_identical_whatever_the_heap_held_and_however_triangles_start() {
    use rand::{Rng, SeedableRng};
    use swarmcast::stages::cluster::{geodesic_clusters, make_face_connected, shortest_path, VoxelGraph};
    use swarmcast::stages::cut::{first_cutters, CutParams, Interface};
    use swarmcast::stages::voxel::{voxelize, VoxelParams};

    let model = load_model(&fixture("sample_model.obj"), Unit::M, &HygieneParams::default()).unwrap();
    let column = model.element("custom_column_twisted_01").unwrap().mesh();
    let v = voxelize(column, None, &VoxelParams { voxel_size: 0.04, ..Default::default() }).unwrap();
    let graph = VoxelGraph::new(&v.coords, v.dims);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let n = graph.len() as u32;
    let sources: Vec<Vec<u32>> =
        (0..6).map(|_| shortest_path(&graph, rng.random_range(0..n), rng.random_range(0..n)).unwrap()).collect();
    let clustering = geodesic_clusters(&graph, &sources).unwrap();
    let mut labels = clustering.labels.clone();
    make_face_connected(&graph, &mut labels);
    let distance: Vec<f32> = clustering.distance.iter().map(|&d| d as f32 / 10.0).collect();
    let params = CutParams { interface: Interface::Voxel, ..Default::default() };
    let cutters = first_cutters(column, &v, &labels, &distance, 6, &params).unwrap();

    let largest_first = |m: &Mesh| {
        let triangles = m
            .triangles
            .iter()
            .map(|t| {
                let k = (0..3).max_by_key(|&k| t[k]).unwrap();
                [t[k], t[(k + 1) % 3], t[(k + 2) % 3]]
            })
            .collect();
        Mesh::new(m.positions.clone(), triangles)
    };
    let element = Solid::from_mesh(&largest_first(column), "column").unwrap();
    let modules = || -> Vec<Mesh> {
        cutters
            .iter()
            .map(|c| {
                let cutter = Solid::from_mesh(&largest_first(c), "cutter").unwrap();
                element.intersection(&cutter, "module").unwrap().to_mesh().unwrap()
            })
            .collect()
    };
    let first = modules();
    // Freed blocks of many sizes, full of non-zero bytes and NaNs, for the
    // next run's allocations to land on.
    for size in (4..22).map(|b| 1usize << b) {
        let garbage: Vec<Vec<u64>> =
            (0..8).map(|i| vec![0x7ff8_dead_beef_0000 ^ (size as u64 * 31 + i); size / 8]).collect();
        std::hint::black_box(&garbage);
    }
    let second = modules();
    assert_eq!(first.len(), 6);
    for (i, (a, b)) in first.iter().zip(&second).enumerate() {
        assert!(a.triangles.len() > 12, "module {i} is cut by its staircase");
        assert_eq!(a.triangles, b.triangles, "module {i}: triangles differ between runs");
        let bits = |m: &Mesh| m.positions.iter().flat_map(|p| p.to_array().map(f64::to_bits)).collect::<Vec<_>>();
        assert_eq!(bits(a), bits(b), "module {i}: positions differ between runs");
    }
}
