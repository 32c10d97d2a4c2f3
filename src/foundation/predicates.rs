//! Exact crossing of a vertical ray with a triangle.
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
