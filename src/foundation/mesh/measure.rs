//! Volume, area and bounds of a [`Mesh`].

use super::Mesh;
use glam::DVec3;
use serde::Serialize;

/// An axis-aligned box.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Aabb {
    /// Smallest corner.
    pub min: DVec3,
    /// Largest corner.
    pub max: DVec3,
}

impl Aabb {
    /// The box around `points`; `None` when there are none.
    pub fn around(points: impl IntoIterator<Item = DVec3>) -> Option<Aabb> {
        let mut iter = points.into_iter();
        let first = iter.next()?;
        Some(iter.fold(Aabb { min: first, max: first }, |b, p| Aabb { min: b.min.min(p), max: b.max.max(p) }))
    }
    /// Side lengths.
    pub fn size(&self) -> DVec3 {
        self.max - self.min
    }
    /// Centre point.
    pub fn center(&self) -> DVec3 {
        (self.min + self.max) * 0.5
    }
    /// Length of the diagonal.
    pub fn diagonal(&self) -> f64 {
        self.size().length()
    }
}

impl Mesh {
    /// Bounding box of the vertices (`None` for a mesh with no vertices).
    pub fn bounds(&self) -> Option<Aabb> {
        Aabb::around(self.positions.iter().copied())
    }

    /// Signed enclosed volume (positive for an outward-oriented closed mesh).
    ///
    /// Tetrahedra are taken from the bounding-box centre rather than the
    /// origin, so an element far from the origin keeps its precision.
    pub fn signed_volume(&self) -> f64 {
        let Some(bounds) = self.bounds() else { return 0.0 };
        let o = bounds.center();
        let six_v: f64 = (0..self.triangles.len())
            .map(|t| {
                let [a, b, c] = self.corners(t);
                (a - o).dot((b - o).cross(c - o))
            })
            .sum();
        six_v / 6.0
    }

    /// Total triangle area.
    pub fn surface_area(&self) -> f64 {
        (0..self.triangles.len()).map(|t| self.triangle_area(t)).sum()
    }

    /// Area of triangle `t`.
    pub fn triangle_area(&self, t: usize) -> f64 {
        let [a, b, c] = self.corners(t);
        0.5 * (b - a).cross(c - a).length()
    }

    /// Unnormalised normal of triangle `t` (length = twice its area).
    pub fn triangle_normal(&self, t: usize) -> DVec3 {
        let [a, b, c] = self.corners(t);
        (b - a).cross(c - a)
    }
}

/// Pairs of the `meshes` (lower index first, sorted) whose bounding boxes
/// come within `slack` of each other.
pub fn touching_pairs(meshes: &[Mesh], slack: f64) -> Vec<(usize, usize)> {
    let boxes: Vec<_> = meshes.iter().map(|m| m.bounds()).collect();
    let mut pairs = Vec::new();
    for i in 0..boxes.len() {
        for j in i + 1..boxes.len() {
            if let (Some(a), Some(b)) = (&boxes[i], &boxes[j]) {
                if (a.min - slack).cmple(b.max).all() && (b.min - slack).cmple(a.max).all() {
                    pairs.push((i, j));
                }
            }
        }
    }
    pairs
}
