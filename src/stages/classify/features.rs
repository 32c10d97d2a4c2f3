//! The three geometric features of an element, after the paper's Figure 2.
//!
//! With the element's minimum bounding box (MBB, [`super::mbb`]) of volume
//! `V_box` and unit axes `e_1, e_2, e_3`, and the element's triangles `f` with
//! area `A_f` and unit normal `n_f`:
//!
//! - **(a) volume ratio** `a = V / V_box` — 1 for a box, π/4 for a cylinder.
//! - **(b) normal deviation** `b = Σ_f A_f |n_f × e(f)| / Σ_f A_f`, where
//!   `e(f)` is the axis (±e_k) closest in direction to `n_f`; `|n × e|` is the
//!   sine of the angle between them. 0 for a box; grows with relief and
//!   texture. Area weighting makes it independent of tessellation density.
//! - **(c) contour deviation** For each axis `e_k`, the element is cut by
//!   [`FeatureParams::slices`] planes ⊥ `e_k` at the centres of equal
//!   intervals of its extent; each section's area centroid `c_i` is a point
//!   of the centroid curve (a polyline in slice order) of length `L_k`. With
//!   `d_line` the RMS distance of the `c_i` from their least-squares line and
//!   `d_plane` the RMS distance from their least-squares plane (fits and RMS
//!   weighted by section area, so end slivers, whose centroids depend most on
//!   the facets, count little),
//!   `c_k = (d_line + d_plane) / L_k` (curvature plus non-planarity, scale
//!   free), and `c = (c_1 + c_2 + c_3) / 3`. 0 for prisms and cylinders
//!   (sections along the axis are congruent, across it symmetric).
//!   Sections are exact (Manifold slices), so `c` does not depend on the
//!   tessellation beyond the geometry it describes.

use crate::foundation::error::Result;
use crate::foundation::mbb::symmetric_eigen;
use crate::foundation::mbb::{minimum_bounding_box, MbbParams, OrientedBox};
use crate::foundation::mesh::Mesh;
use crate::foundation::solid::Solid;
use glam::{DAffine3, DMat3, DVec2, DVec3};
use serde::{Deserialize, Serialize};

/// The feature vector of one element.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Features {
    /// (a) volume / MBB volume.
    pub volume_ratio: f64,
    /// (b) area-weighted |n × nearest MBB axis|.
    pub normal_deviation: f64,
    /// (c) curvature and non-planarity of the contour-centroid curves.
    pub contour_deviation: f64,
}

impl Features {
    /// As an array in the order (a), (b), (c).
    pub fn to_array(&self) -> [f64; 3] {
        [self.volume_ratio, self.normal_deviation, self.contour_deviation]
    }
}

/// Parameters of the feature extraction.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FeatureParams {
    /// Sections per MBB axis for (c).
    pub slices: usize,
    /// Search effort of the MBB.
    pub mbb: MbbParams,
}

impl Default for FeatureParams {
    fn default() -> Self {
        FeatureParams { slices: 24, mbb: MbbParams::default() }
    }
}

/// The features of a closed element mesh, and its MBB.
pub fn element_features(mesh: &Mesh, params: &FeatureParams, context: &str) -> Result<(Features, OrientedBox)> {
    let mbb = minimum_bounding_box(&mesh.positions, &params.mbb)?;
    let volume_ratio = mesh.signed_volume() / mbb.volume();
    let normal_deviation = normal_deviation(mesh, &mbb.axes);
    let solid = Solid::from_mesh(mesh, context)?;
    let mut sum = 0.0;
    for k in 0..3 {
        sum += axis_contour_deviation(&solid, &mbb, k, params.slices)?;
    }
    let features = Features { volume_ratio, normal_deviation, contour_deviation: sum / 3.0 };
    Ok((features, mbb))
}

fn normal_deviation(mesh: &Mesh, axes: &DMat3) -> f64 {
    let (mut weighted, mut total) = (0.0, 0.0);
    for t in 0..mesh.triangles.len() {
        let n2 = mesh.triangle_normal(t);
        let area2 = n2.length();
        if area2 == 0.0 {
            continue;
        }
        let n = n2 / area2;
        let closest = (axes.transpose() * n).abs().max_element().min(1.0);
        weighted += area2 * (1.0 - closest * closest).sqrt();
        total += area2;
    }
    if total > 0.0 {
        weighted / total
    } else {
        0.0
    }
}

/// `c_k` of the module docs for MBB axis `k`.
fn axis_contour_deviation(solid: &Solid, mbb: &OrientedBox, k: usize, slices: usize) -> Result<f64> {
    // Rotate so that axis k becomes +z (the other two, in cyclic order, x and y).
    let (ex, ey, ez) = (mbb.axes.col((k + 1) % 3), mbb.axes.col((k + 2) % 3), mbb.axes.col(k));
    let to_local = DMat3::from_cols(ex, ey, ez).transpose();
    let map = DAffine3 { matrix3: to_local, translation: -(to_local * mbb.center) };
    let local = solid.transformed(&map)?;
    let half = mbb.extents[k] * 0.5;
    let mut centroids = Vec::with_capacity(slices);
    let mut weights = Vec::with_capacity(slices);
    for i in 0..slices {
        let z = -half + mbb.extents[k] * (i as f64 + 0.5) / slices as f64;
        if let Some((c, area)) = section_centroid(&local.slice(z)?) {
            centroids.push(c.extend(z));
            weights.push(area);
        }
    }
    if centroids.len() < 3 {
        return Ok(0.0);
    }
    let length: f64 = centroids.windows(2).map(|w| w[0].distance(w[1])).sum();
    // Area-weighted fits: slivers near the ends, whose centroids depend most
    // on the facets, count little.
    let total: f64 = weights.iter().sum();
    let mean = centroids.iter().zip(&weights).map(|(c, w)| *c * *w).sum::<DVec3>() / total;
    let mut cov = DMat3::ZERO;
    for (c, w) in centroids.iter().zip(&weights) {
        let d = *c - mean;
        cov += DMat3::from_cols(d * d.x, d * d.y, d * d.z) * (*w / total);
    }
    let (_, axes) = symmetric_eigen(cov);
    let (line_dir, plane_normal) = (axes.x_axis, axes.z_axis);
    let rms = |f: &dyn Fn(DVec3) -> f64| {
        (centroids.iter().zip(&weights).map(|(&c, w)| w * f(c - mean).powi(2)).sum::<f64>() / total).sqrt()
    };
    let d_line = rms(&|d| (d - line_dir * d.dot(line_dir)).length());
    let d_plane = rms(&|d| d.dot(plane_normal));
    Ok((d_line + d_plane) / length.max(1e-300))
}

/// Area centroid and area of a section (holes wind clockwise and count negative).
pub(crate) fn section_centroid(loops: &[Vec<DVec2>]) -> Option<(DVec2, f64)> {
    let (mut area, mut moment) = (0.0, DVec2::ZERO);
    for l in loops {
        for i in 0..l.len() {
            let (p, q) = (l[i], l[(i + 1) % l.len()]);
            let cross = p.perp_dot(q);
            area += cross;
            moment += (p + q) * cross;
        }
    }
    (area.abs() > 1e-300).then(|| (moment / (3.0 * area), area.abs() / 2.0))
}
