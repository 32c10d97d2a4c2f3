//! Ray queries and inside/outside tests over a triangle mesh, on obvhs.
//!
//! **Input → output:** a [`Mesh`] → a [`TriangleBvh`] answering closest hit,
//! all hits along a ray, and exact point containment.
//!
//! obvhs traverses in `f32`; every triangle's box is padded so the traversal
//! is conservative, and every hit is then computed in `f64` (ray queries) or
//! with exact predicates ([`crate::foundation::predicates`], containment), so the answer does not
//! depend on `f32` rounding.

use crate::foundation::mesh::Mesh;
use crate::foundation::predicates::{z_at, z_ray_crossing, ZCrossing};
use glam::{DVec3, Vec3A};
use obvhs::{
    aabb::Aabb as BoxF32,
    cwbvh::{builder::build_cwbvh, CwBvh},
    ray::{Ray, RayHit},
    Boundable, BvhBuildParams,
};
use rayon::prelude::*;

/// A hit of a ray with the mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Distance along the (unit) ray direction.
    pub t: f64,
    /// Index of the triangle hit.
    pub triangle: u32,
    /// The hit point.
    pub point: DVec3,
}

/// Whether a point is inside the solid a closed mesh bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Containment {
    /// Strictly inside.
    Inside,
    /// Strictly outside.
    Outside,
    /// Exactly on the surface.
    OnSurface,
}

struct PaddedTriangle(BoxF32);

impl Boundable for PaddedTriangle {
    fn aabb(&self) -> BoxF32 {
        self.0
    }
}

/// A bounding volume hierarchy over the triangles of one mesh.
pub struct TriangleBvh {
    corners: Vec<[DVec3; 3]>,
    bvh: CwBvh,
    bottom_z: f64,
    same_point: f64,
}

impl TriangleBvh {
    /// Builds the hierarchy (triangles are copied; the mesh is not borrowed).
    pub fn new(mesh: &Mesh) -> Self {
        let corners: Vec<[DVec3; 3]> = (0..mesh.triangles.len()).map(|t| mesh.corners(t)).collect();
        let scale = mesh.bounds().map_or(1.0, |b| b.min.abs().max(b.max.abs()).max_element().max(1e-3));
        // f32 rounding of coordinates is ~6e-8 relative; pad by far more.
        let pad = Vec3A::splat((scale * 1e-5) as f32);
        let boxes: Vec<PaddedTriangle> = corners
            .iter()
            .map(|tri| {
                let lo = tri[0].min(tri[1]).min(tri[2]).as_vec3a();
                let hi = tri[0].max(tri[1]).max(tri[2]).as_vec3a();
                PaddedTriangle(BoxF32::new(lo - pad, hi + pad))
            })
            .collect();
        let bvh = build_cwbvh(&boxes, BvhBuildParams::medium_build(), &mut Default::default());
        let bottom_z = mesh.bounds().map_or(0.0, |b| b.min.z - 1.0 - b.size().z);
        let same_point = mesh.bounds().map_or(0.0, |b| b.diagonal() * 1e-9);
        TriangleBvh { corners, bvh, bottom_z, same_point }
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.corners.len()
    }

    /// True when the mesh had no triangles.
    pub fn is_empty(&self) -> bool {
        self.corners.is_empty()
    }

    fn f32_ray(origin: DVec3, direction: DVec3, t_max: f64) -> Ray {
        // The origin is moved back a little so that f32 rounding cannot skip
        // boxes the f64 ray enters at t = 0.
        Ray::new(origin.as_vec3a(), direction.as_vec3a(), -1e-3, (t_max as f32) * 1.0001 + 1e-3)
    }

    /// The nearest hit with `0 <= t <= t_max` along `direction` (need not be unit).
    pub fn closest_hit(&self, origin: DVec3, direction: DVec3, t_max: f64) -> Option<Hit> {
        let dir = direction.normalize();
        let mut best: Option<Hit> = None;
        let mut hit = RayHit::none();
        self.bvh.ray_traverse(Self::f32_ray(origin, dir, t_max), &mut hit, |_, id| {
            let triangle = self.bvh.primitive_indices[id];
            match intersect(self.corners[triangle as usize], origin, dir) {
                Some(t) if (0.0..=t_max).contains(&t) && best.is_none_or(|b| t < b.t) => {
                    best = Some(Hit { t, triangle, point: origin + dir * t });
                    // Tell the traversal only to cull boxes safely beyond this hit.
                    (t as f32) * 1.0001 + 1e-3
                }
                _ => f32::INFINITY,
            }
        });
        best
    }

    /// True when the ray meets the surface with `0 <= t <= t_max`: the same
    /// answer as [`closest_hit`](Self::closest_hit)`.is_some()`, the
    /// traversal ending at the first hit.
    pub fn hits_within(&self, origin: DVec3, direction: DVec3, t_max: f64) -> bool {
        let dir = direction.normalize();
        !self.bvh.ray_traverse_miss(Self::f32_ray(origin, dir, t_max), |_, id| {
            let triangle = self.bvh.primitive_indices[id];
            match intersect(self.corners[triangle as usize], origin, dir) {
                Some(t) if (0.0..=t_max).contains(&t) => 0.0,
                _ => f32::INFINITY,
            }
        })
    }

    /// Every surface crossing with `0 <= t <= t_max`, nearest first. A ray
    /// through an edge or vertex meets several triangles at the same point;
    /// such hits (within 1e-9 of the mesh size) count once, with the lowest
    /// triangle index.
    pub fn all_hits(&self, origin: DVec3, direction: DVec3, t_max: f64) -> Vec<Hit> {
        let dir = direction.normalize();
        let mut hits = Vec::new();
        self.bvh.ray_traverse_anyhit(Self::f32_ray(origin, dir, t_max), |_, id| {
            let triangle = self.bvh.primitive_indices[id];
            if let Some(t) = intersect(self.corners[triangle as usize], origin, dir) {
                if (0.0..=t_max).contains(&t) {
                    hits.push(Hit { t, triangle, point: origin + dir * t });
                }
            }
        });
        hits.sort_by(|a, b| a.t.total_cmp(&b.t).then(a.triangle.cmp(&b.triangle)));
        hits.dedup_by(|later, kept| later.t - kept.t <= self.same_point);
        hits
    }

    /// Exact containment of `p` in the solid bounded by this closed mesh.
    pub fn contains(&self, p: DVec3) -> Containment {
        let mut above = 0usize;
        let mut on_surface = false;
        self.bvh.ray_traverse_anyhit(Self::f32_ray(p, DVec3::Z, f64::from(f32::MAX) * 0.5), |_, id| {
            let triangle = self.bvh.primitive_indices[id] as usize;
            match z_ray_crossing(self.corners[triangle], p) {
                ZCrossing::Above => above += 1,
                ZCrossing::OnSurface => on_surface = true,
                ZCrossing::Miss | ZCrossing::Below => {}
            }
        });
        if on_surface {
            Containment::OnSurface
        } else if above % 2 == 1 {
            Containment::Inside
        } else {
            Containment::Outside
        }
    }

    /// Heights, sorted, where the vertical line through `(x, y)` crosses the
    /// surface; the line is perturbed like the containment test, so a closed
    /// mesh always gives an even count and the intervals between pairs are
    /// inside. This is the scanline primitive of voxelization.
    pub fn z_line_crossings(&self, x: f64, y: f64) -> Vec<f64> {
        let p = DVec3::new(x, y, self.bottom_z);
        let mut heights = Vec::new();
        self.bvh.ray_traverse_anyhit(Self::f32_ray(p, DVec3::Z, f64::from(f32::MAX) * 0.5), |_, id| {
            let corners = self.corners[self.bvh.primitive_indices[id] as usize];
            if z_ray_crossing(corners, p) == ZCrossing::Above {
                heights.push(z_at(corners, p));
            }
        });
        heights.sort_by(f64::total_cmp);
        heights
    }

    /// [`contains`](Self::contains) for many points, in parallel.
    pub fn contains_all(&self, points: &[DVec3]) -> Vec<Containment> {
        points.par_iter().map(|&p| self.contains(p)).collect()
    }
}

/// Möller–Trumbore in f64, both sides: the distance along `dir`, if any.
fn intersect([a, b, c]: [DVec3; 3], origin: DVec3, dir: DVec3) -> Option<f64> {
    let e1 = b - a;
    let e2 = c - a;
    let p = dir.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-300 {
        return None;
    }
    let inv = 1.0 / det;
    let s = origin - a;
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = dir.dot(q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    Some(e2.dot(q) * inv)
}
