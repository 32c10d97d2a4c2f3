//! obvhs BVH: closest hit, all hits, exact containment near edges and vertices.

use crate::common::*;
use glam::DVec3;
use swarmcast::foundation::bvh::{Containment, TriangleBvh};
use swarmcast::foundation::mesh::Mesh;
use swarmcast::foundation::shapes::cylinder;
use swarmcast::foundation::solid::Solid;

/// An L-shaped block made of two subdivided boxes (many coplanar,
/// axis-aligned triangles, vertices on a 0.25 lattice).
fn l_block() -> Mesh {
    // Each face of a subdivided box has its own vertices: weld them first.
    let a = element("a", subdivided_box(DVec3::ZERO, DVec3::new(2.0, 1.0, 1.0), 4));
    let b = element("b", subdivided_box(DVec3::ZERO, DVec3::new(1.0, 2.0, 1.0), 4));
    let a = Solid::from_mesh(a.mesh(), "a").unwrap();
    let b = Solid::from_mesh(b.mesh(), "b").unwrap();
    a.union(&b, "L").unwrap().to_mesh().unwrap()
}

fn inside_l(p: DVec3) -> Option<bool> {
    let strictly = |v: f64, lo: f64, hi: f64| v > lo && v < hi;
    let within = |v: f64, lo: f64, hi: f64| v >= lo && v <= hi;
    let inside = (strictly(p.x, 0.0, 2.0) && strictly(p.y, 0.0, 1.0) && strictly(p.z, 0.0, 1.0))
        || (strictly(p.x, 0.0, 1.0) && strictly(p.y, 0.0, 2.0) && strictly(p.z, 0.0, 1.0));
    let closure = (within(p.x, 0.0, 2.0) && within(p.y, 0.0, 1.0) && within(p.z, 0.0, 1.0))
        || (within(p.x, 0.0, 1.0) && within(p.y, 0.0, 2.0) && within(p.z, 0.0, 1.0));
    if inside {
        Some(true)
    } else if !closure {
        Some(false)
    } else {
        None // on the surface
    }
}

#[test]
fn containment_is_exact_on_a_lattice_through_edges_and_vertices() {
    let mesh = l_block();
    let bvh = TriangleBvh::new(&mesh);
    let mut points = Vec::new();
    // x and y on the vertex lattice (rays through edges and vertices), z both
    // on and off the lattice.
    for i in -2..=10 {
        for j in -2..=10 {
            for k in -2..=10 {
                points.push(DVec3::new(i as f64 * 0.25, j as f64 * 0.25, k as f64 * 0.125));
            }
        }
    }
    let answers = bvh.contains_all(&points);
    let mut checked = [0usize; 3];
    for (p, got) in points.iter().zip(answers) {
        let expected = match inside_l(*p) {
            Some(true) => Containment::Inside,
            Some(false) => Containment::Outside,
            None => Containment::OnSurface,
        };
        assert_eq!(got, expected, "at {p}");
        checked[expected as usize] += 1;
    }
    assert!(checked.iter().all(|&n| n > 100), "{checked:?}");
}

#[test]
fn column_crossings_pair_up() {
    let mesh = l_block();
    let bvh = TriangleBvh::new(&mesh);
    for (x, y) in [(0.25, 0.25), (0.5, 1.0), (1.0, 0.5), (0.0, 0.0), (1.75, 0.75)] {
        let z = bvh.z_line_crossings(x, y);
        assert_eq!(z.len(), 2, "at ({x}, {y}): {z:?}");
        assert!((z[0] - 0.0).abs() < 1e-12 && (z[1] - 1.0).abs() < 1e-12, "{z:?}");
    }
    assert!(bvh.z_line_crossings(1.5, 1.5).is_empty());
    // The inner corner of the L: the line is perturbed towards +x, +y, outside.
    assert!(bvh.z_line_crossings(1.0, 1.0).is_empty());
}

#[test]
fn closest_and_all_hits() {
    let mesh = l_block();
    let bvh = TriangleBvh::new(&mesh);
    let hit = bvh.closest_hit(DVec3::new(-1.0, 0.5, 0.5), DVec3::X, 100.0).expect("hits the L");
    assert!((hit.t - 1.0).abs() < 1e-12 && hit.point.distance(DVec3::new(0.0, 0.5, 0.5)) < 1e-12);
    let nx = mesh.triangle_normal(hit.triangle as usize).normalize();
    assert!(nx.distance(-DVec3::X) < 1e-12, "hit the x = 0 face");
    // Through the L along y at x = 0.5: enters at y = 0, leaves at y = 2.
    let hits = bvh.all_hits(DVec3::new(0.55, -1.0, 0.45), DVec3::Y, 100.0);
    let ts: Vec<f64> = hits.iter().map(|h| h.t).collect();
    assert_eq!(ts.len(), 2, "{hits:?}");
    assert!((ts[0] - 1.0).abs() < 1e-12 && (ts[1] - 3.0).abs() < 1e-12, "{ts:?}");
    // Along y at x = 1.5: in and out of the foot only.
    let hits = bvh.all_hits(DVec3::new(1.55, -1.0, 0.45), DVec3::Y, 100.0);
    assert_eq!(hits.len(), 2);
    assert!((hits[1].t - 2.0).abs() < 1e-12);
    assert!(bvh.closest_hit(DVec3::new(-1.0, 0.5, 0.5), -DVec3::X, 100.0).is_none());
    assert!(bvh.closest_hit(DVec3::new(-1.0, 0.5, 0.5), DVec3::X, 0.5).is_none(), "t_max is respected");
}

#[test]
fn containment_of_a_rotated_cylinder_far_from_the_origin() {
    // Large coordinates (a building far from the model origin), off-axis geometry.
    let offset = DVec3::new(2500.0, -1800.0, 40.0);
    let mesh = cylinder(DVec3::ZERO, 0.3, 3.0, 64).map_positions(|p| {
        let q = glam::DQuat::from_rotation_y(0.7) * p;
        q + offset
    });
    let bvh = TriangleBvh::new(&mesh);
    let axis = glam::DQuat::from_rotation_y(0.7) * DVec3::Z;
    for s in [0.1, 1.5, 2.9] {
        let on_axis = offset + axis * s;
        assert_eq!(bvh.contains(on_axis), Containment::Inside);
        let side = axis.cross(DVec3::Y).normalize();
        assert_eq!(bvh.contains(on_axis + side * 0.25), Containment::Inside);
        assert_eq!(bvh.contains(on_axis + side * 0.35), Containment::Outside);
    }
    assert_eq!(bvh.contains(offset - axis * 0.01), Containment::Outside);
}
