//! Mesh builders: boxes, prisms, cylinders, lofts and thickened patches.

use crate::foundation::error::Result;
use crate::foundation::mesh::Mesh;
use crate::foundation::solid::Solid;
use glam::{DVec2, DVec3};
use std::f64::consts::TAU;

/// An axis-aligned box from `min` to `max` (12 triangles).
pub fn box_mesh(min: DVec3, max: DVec3) -> Mesh {
    let ring = |z: f64| {
        vec![
            DVec3::new(min.x, min.y, z),
            DVec3::new(max.x, min.y, z),
            DVec3::new(max.x, max.y, z),
            DVec3::new(min.x, max.y, z),
        ]
    };
    loft_with_caps(&[ring(min.z), ring(max.z)], false)
}

/// A prism from polygon `loops` (outer counter-clockwise, holes clockwise)
/// extruded from `z0` by `height`, with `divisions` layers, twist and top scale.
pub fn prism(
    loops: &[Vec<DVec2>],
    z0: f64,
    height: f64,
    divisions: u32,
    twist_degrees: f64,
    scale_top: f64,
) -> Result<Mesh> {
    let solid = Solid::extrude(loops, height, divisions, twist_degrees, DVec2::splat(scale_top))?;
    Ok(solid.to_mesh()?.map_positions(|p| p + DVec3::Z * z0))
}

/// A regular polygon approximating a circle, counter-clockwise.
pub fn circle(center: DVec2, radius: f64, segments: usize) -> Vec<DVec2> {
    (0..segments).map(|i| center + radius * DVec2::from_angle(TAU * i as f64 / segments as f64)).collect()
}

/// A round column of `radius` along +z from `base`.
pub fn cylinder(base: DVec3, radius: f64, height: f64, segments: usize) -> Mesh {
    let ring = |z: f64| circle(base.truncate(), radius, segments).iter().map(|p| p.extend(z)).collect::<Vec<_>>();
    loft_with_caps(&[ring(base.z), ring(base.z + height)], false)
}

/// A closed loft through `rings` (each the same number of points, in the same
/// rotational order), capped at both ends by fans from the ring centroids.
/// Caps must be star-shaped about their centroid (true for the sections used
/// here). The result is oriented outward.
pub fn loft(rings: &[Vec<DVec3>]) -> Mesh {
    loft_with_caps(rings, true)
}

fn loft_with_caps(rings: &[Vec<DVec3>], centroid_caps: bool) -> Mesh {
    let n = rings[0].len();
    assert!(rings.iter().all(|r| r.len() == n) && n >= 3 && rings.len() >= 2);
    let mut mesh = Mesh::default();
    for ring in rings {
        mesh.positions.extend_from_slice(ring);
    }
    let at = |r: usize, i: usize| (r * n + i % n) as u32;
    for r in 0..rings.len() - 1 {
        for i in 0..n {
            let (a, b, c, d) = (at(r, i), at(r, i + 1), at(r + 1, i + 1), at(r + 1, i));
            mesh.triangles.push([a, b, c]);
            mesh.triangles.push([a, c, d]);
        }
    }
    let last = rings.len() - 1;
    for (r, flip) in [(0, true), (last, false)] {
        if centroid_caps {
            let centroid = rings[r].iter().sum::<DVec3>() / n as f64;
            mesh.positions.push(centroid);
            let c = mesh.positions.len() as u32 - 1;
            for i in 0..n {
                let (a, b) = (at(r, i), at(r, i + 1));
                mesh.triangles.push(if flip { [c, b, a] } else { [c, a, b] });
            }
        } else {
            // A convex ring: fan from its first point.
            for i in 1..n - 1 {
                let (a, b, c) = (at(r, 0), at(r, i), at(r, i + 1));
                mesh.triangles.push(if flip { [a, c, b] } else { [a, b, c] });
            }
        }
    }
    orient_outward(mesh)
}

fn orient_outward(mut mesh: Mesh) -> Mesh {
    if mesh.signed_volume() < 0.0 {
        mesh.triangles.iter_mut().for_each(|t| t.swap(1, 2));
    }
    mesh
}

/// A closed body star-shaped about the origin: on a `lat × lon` grid of
/// directions (θ from the +z pole, φ around z), the point is the direction
/// scaled per axis by `scale(θ, φ)`. The poles are capped by flat fans.
pub fn star_body(lat: usize, lon: usize, scale: impl Fn(f64, f64) -> DVec3) -> Mesh {
    let rings: Vec<Vec<DVec3>> = (1..lat)
        .map(|i| {
            let theta = std::f64::consts::PI * i as f64 / lat as f64;
            (0..lon)
                .map(|j| {
                    let phi = TAU * j as f64 / lon as f64;
                    DVec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos()) * scale(theta, phi)
                })
                .collect()
        })
        .collect();
    loft(&rings)
}

/// A plate of `thickness` around the surface `point(u, v)`, `u, v ∈ [0, 1]`,
/// sampled on a `nu × nv` grid of quads; the surface is the mid-plane.
pub fn thickened_patch(point: impl Fn(f64, f64) -> DVec3, nu: usize, nv: usize, thickness: f64) -> Mesh {
    let h = 1e-5;
    let normal = |u: f64, v: f64| {
        let du = point(u + h, v) - point(u - h, v);
        let dv = point(u, v + h) - point(u, v - h);
        du.cross(dv).normalize()
    };
    let grid = |side: f64| {
        let mut pts = Vec::with_capacity((nu + 1) * (nv + 1));
        for j in 0..=nv {
            for i in 0..=nu {
                let (u, v) = (i as f64 / nu as f64, j as f64 / nv as f64);
                pts.push(point(u, v) + normal(u, v) * (side * thickness / 2.0));
            }
        }
        pts
    };
    let mut mesh = Mesh::default();
    mesh.positions.extend(grid(1.0));
    mesh.positions.extend(grid(-1.0));
    let stride = nu + 1;
    let layer = (stride * (nv + 1)) as u32;
    let at = |i: usize, j: usize| (j * stride + i) as u32;
    for j in 0..nv {
        for i in 0..nu {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            mesh.triangles.extend([[a, b, c], [a, c, d]]);
            mesh.triangles.extend([[a + layer, c + layer, b + layer], [a + layer, d + layer, c + layer]]);
        }
    }
    // The rim, walking the boundary of the (u, v) square counter-clockwise.
    let mut rim = Vec::new();
    rim.extend((0..nu).map(|i| at(i, 0)));
    rim.extend((0..nv).map(|j| at(nu, j)));
    rim.extend((0..nu).map(|i| at(nu - i, nv)));
    rim.extend((0..nv).map(|j| at(0, nv - j)));
    for k in 0..rim.len() {
        let (a, b) = (rim[k], rim[(k + 1) % rim.len()]);
        mesh.triangles.extend([[a, a + layer, b + layer], [a, b + layer, b]]);
    }
    orient_outward(mesh)
}
