//! Exact crossing of a vertical ray with a triangle, and of two triangles.
//!
//! The ray starts at `p` and goes up (+z). To make edges and vertices
//! unambiguous, `p` is perturbed symbolically by (ε, ε²) in x and y
//! (simulation of simplicity): a ray through a shared edge or vertex then
//! crosses exactly one of the triangles around it, so the crossing parity is
//! right for every point, including points straight below edges and vertices
//! and among many coplanar, axis-aligned faces. Signs come from Shewchuk's
//! exact predicates (`robust`), so no tolerance is involved.

use glam::{DVec2, DVec3};
use robust::{orient2d, orient3d, Coord, Coord3D};

/// Where a vertical ray from a point meets a triangle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ZCrossing {
    /// The (perturbed) ray misses the triangle, or runs along a vertical
    /// triangle without touching the point.
    Miss,
    /// The ray crosses the triangle above the point.
    Above,
    /// The triangle is below the point.
    Below,
    /// The point lies on the triangle.
    OnSurface,
}

fn c2(p: DVec3) -> Coord<f64> {
    Coord { x: p.x, y: p.y }
}
fn c3(p: DVec3) -> Coord3D<f64> {
    Coord3D { x: p.x, y: p.y, z: p.z }
}

/// Sign of orient2d(u, v, p + (ε, ε²)): never zero unless u and v coincide in xy.
fn perturbed_side(u: DVec3, v: DVec3, p: DVec3) -> f64 {
    let exact = orient2d(c2(u), c2(v), c2(p));
    if exact != 0.0 {
        return exact.signum();
    }
    // d/dpx of orient2d(u, v, p) is u.y - v.y; d/dpy is v.x - u.x.
    if u.y != v.y {
        return (u.y - v.y).signum();
    }
    (v.x - u.x).signum() * f64::from(u8::from(v.x != u.x))
}

/// Classifies the vertical ray from `p` against the triangle `[a, b, c]`.
pub(crate) fn z_ray_crossing([a, b, c]: [DVec3; 3], p: DVec3) -> ZCrossing {
    let area = orient2d(c2(a), c2(b), c2(c));
    if area == 0.0 {
        return if on_vertical_triangle([a, b, c], p) { ZCrossing::OnSurface } else { ZCrossing::Miss };
    }
    let s = area.signum();
    if perturbed_side(a, b, p) != s || perturbed_side(b, c, p) != s || perturbed_side(c, a, p) != s {
        return ZCrossing::Miss;
    }
    // robust::orient3d > 0 when p lies below the plane of a, b, c seen
    // counter-clockwise from above, that is when area > 0.
    match orient3d(c3(a), c3(b), c3(c), c3(p)) * s {
        v if v > 0.0 => ZCrossing::Above,
        v if v < 0.0 => ZCrossing::Below,
        _ => ZCrossing::OnSurface,
    }
}

/// Exactly whether `p` lies on a triangle whose projection onto xy is a
/// segment (or a point): tested in the xz or yz projection, boundary included.
fn on_vertical_triangle([a, b, c]: [DVec3; 3], p: DVec3) -> bool {
    if orient3d(c3(a), c3(b), c3(c), c3(p)) != 0.0 {
        return false;
    }
    let drop_y = |q: DVec3| Coord { x: q.x, y: q.z };
    let drop_x = |q: DVec3| Coord { x: q.y, y: q.z };
    for project in [drop_y, drop_x] {
        let area = orient2d(project(a), project(b), project(c));
        if area != 0.0 {
            let s = area.signum();
            return [(a, b), (b, c), (c, a)]
                .iter()
                .all(|&(u, v)| orient2d(project(u), project(v), project(p)) * s >= 0.0);
        }
    }
    false // a degenerate (zero-area) triangle
}

/// Height at which the vertical line through `p` meets the plane of the
/// triangle (call only for a triangle that the ray crosses).
pub(crate) fn z_at(corners: [DVec3; 3], p: DVec3) -> f64 {
    let [a, b, c] = corners;
    let n = (b - a).cross(c - a);
    let q = DVec2::new(p.x - a.x, p.y - a.y);
    a.z - (n.x * q.x + n.y * q.y) / n.z
}

/// The exact orientation of `c` against the line `a` → `b` in the plane:
/// positive to the left (counter-clockwise), zero on it, negative to the right.
pub(crate) fn orient_2d(a: DVec2, b: DVec2, c: DVec2) -> f64 {
    let c2 = |p: DVec2| Coord { x: p.x, y: p.y };
    orient2d(c2(a), c2(b), c2(c))
}

/// Whether two triangles cross properly: an edge of one passes through the
/// inside of the other, both strictly (exact signs). Touching at a shared
/// vertex or edge, or lying in one plane, is not crossing: a fold over a
/// shared edge is the orientation's business.
pub(crate) fn triangles_cross(a: [DVec3; 3], b: [DVec3; 3]) -> bool {
    edge_through(a, b) || edge_through(b, a)
}

/// Whether an edge of `a` passes strictly through the inside of `b`.
fn edge_through(a: [DVec3; 3], b: [DVec3; 3]) -> bool {
    let [p, q, r] = b.map(c3);
    let sides = a.map(|x| orient3d(p, q, r, c3(x)));
    (0..3).any(|k| {
        let (s, e) = (a[k], a[(k + 1) % 3]);
        if sides[k] * sides[(k + 1) % 3] >= 0.0 {
            return false;
        }
        let (s3, e3) = (c3(s), c3(e));
        let turns = [orient3d(s3, e3, p, q), orient3d(s3, e3, q, r), orient3d(s3, e3, r, p)];
        turns.iter().all(|&t| t > 0.0) || turns.iter().all(|&t| t < 0.0)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossing_triangles_are_told_from_touching_ones() {
        let flat = [DVec3::ZERO, DVec3::X * 2.0, DVec3::Y * 2.0];
        let through = [DVec3::new(0.5, 0.5, -1.0), DVec3::new(0.5, 0.5, 1.0), DVec3::new(3.0, 3.0, 0.5)];
        assert!(triangles_cross(flat, through));
        // Sharing a vertex, or an edge, folded or not: no crossing.
        let fan = [DVec3::ZERO, DVec3::new(-1.0, 0.0, 1.0), DVec3::new(0.0, -1.0, 1.0)];
        assert!(!triangles_cross(flat, fan));
        let hinge = [DVec3::X * 2.0, DVec3::Y * 2.0, DVec3::new(0.0, 0.0, 1.0)];
        assert!(!triangles_cross(flat, hinge));
        let above = flat.map(|p| p + DVec3::Z);
        assert!(!triangles_cross(flat, above));
    }
}
