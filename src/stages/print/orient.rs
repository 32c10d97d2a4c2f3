//! The print orientation: which side of a module goes down.
//!
//! Candidates (directions toward the plate, module coordinates): the six
//! faces of the minimum bounding box, the largest faces of the convex hull,
//! and a Fibonacci sampling of the sphere. All are scored with one support
//! sample per face; the best few are refined locally (a shrinking ring of
//! tilts around each) and then scored again with fine sampling together
//! with the six box faces, so the result never loses to the best box face.
//! Order: least support volume, then overhang area, then height (each
//! compared with a small tolerance, so near-ties fall to the next). The
//! search itself uses an overhang angle a margin below the limit, so that
//! it does not settle on large faces exactly at the limit.

use super::support::SupportEstimate;
use super::PrintParams;
use crate::foundation::error::Result;
use crate::foundation::mbb::{minimum_bounding_box, MbbParams};
use crate::foundation::mesh::Mesh;
use crate::foundation::solid::Solid;
use glam::{DMat3, DQuat, DVec3};
use rayon::prelude::*;
use serde::Serialize;

/// A module placed for printing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Orientation {
    /// Direction in the module's own coordinates that points to the plate.
    pub down: DVec3,
    /// Rotation of the module into print coordinates (z up).
    pub rotation: DMat3,
    /// Translation after the rotation that puts the module on the plate
    /// (min z = 0) with its footprint's lowest corner at x = y = 0.
    pub translation: DVec3,
    /// The support figures in this orientation (fine sampling).
    pub support: SupportEstimate,
}

impl Orientation {
    /// [`rotation`](Self::rotation) as rows.
    pub fn rotation_rows(&self) -> [[f64; 3]; 3] {
        let t = self.rotation.transpose();
        [t.x_axis.to_array(), t.y_axis.to_array(), t.z_axis.to_array()]
    }
    /// The module in print coordinates.
    pub fn apply(&self, mesh: &Mesh) -> Mesh {
        mesh.map_positions(|p| self.rotation * p + self.translation)
    }
    /// Z-Y-X Euler angles (degrees) of [`rotation`](Self::rotation): rotate
    /// about x, then y, then z.
    pub fn euler_zyx_deg(&self) -> [f64; 3] {
        let (z, y, x) = DQuat::from_mat3(&self.rotation).to_euler(glam::EulerRot::ZYX);
        [x.to_degrees(), y.to_degrees(), z.to_degrees()]
    }
}

/// Whether `a` is a better orientation than `b`.
pub(super) fn better(a: &SupportEstimate, b: &SupportEstimate, tol: f64) -> bool {
    let cmp = |x: f64, y: f64, scale: f64| {
        let t = tol * x.abs().max(y.abs()) + 1e-12 * scale;
        if x < y - t {
            Some(true)
        } else if x > y + t {
            Some(false)
        } else {
            None
        }
    };
    cmp(a.support_volume_m3, b.support_volume_m3, 1.0)
        .or_else(|| cmp(a.overhang_area_m2, b.overhang_area_m2, 1.0))
        .or_else(|| cmp(a.height_m, b.height_m, 1.0))
        .unwrap_or(false)
}

/// `n` directions spread evenly over the sphere (a Fibonacci lattice).
pub(super) fn fibonacci_sphere(n: usize) -> Vec<DVec3> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let phi = golden * i as f64;
            DVec3::new(r * phi.cos(), r * phi.sin(), z)
        })
        .collect()
}

/// Unit vectors perpendicular to `d`.
fn perpendiculars(d: DVec3) -> (DVec3, DVec3) {
    let a = d.any_orthonormal_vector();
    (a, d.cross(a))
}

/// The six box-face directions of `mesh`'s minimum bounding box.
pub fn box_face_directions(mesh: &Mesh) -> Result<Vec<DVec3>> {
    let mbb = minimum_bounding_box(&mesh.positions, &MbbParams::default())?;
    Ok((0..3).flat_map(|i| [mbb.axes.col(i), -mbb.axes.col(i)]).collect())
}

/// The directions a search starts from: the six faces of the minimum
/// bounding box, the outward normals of the largest faces of the convex
/// hull (a part often prints best on one of them, or is cast through one),
/// and a Fibonacci sampling of the sphere, in that order.
pub fn candidate_directions(mesh: &Mesh, params: &PrintParams) -> Result<Vec<DVec3>> {
    let mut candidates = box_face_directions(mesh)?;
    let hull = Solid::from_mesh(mesh, "module")?.hull()?.to_mesh()?;
    let mut faces: Vec<(f64, DVec3)> = (0..hull.triangles.len())
        .map(|t| (hull.triangle_area(t), hull.triangle_normal(t).normalize_or_zero()))
        .collect();
    faces.sort_by(|a, b| b.0.total_cmp(&a.0));
    candidates.extend(faces.iter().filter(|f| f.1 != DVec3::ZERO).take(params.hull_candidates).map(|f| f.1));
    candidates.extend(fibonacci_sphere(params.sphere_candidates));
    Ok(candidates)
}

/// Chooses the print orientation of `mesh` (closed, outward).
pub fn orient(mesh: &Mesh, params: &PrintParams) -> Result<Orientation> {
    let tol = 1e-3;
    let (down, support) = finalists(mesh, params)?
        .into_iter()
        .reduce(|x, y| if better(&y.1, &x.1, tol) { y } else { x })
        .expect("candidates");
    Ok(Orientation::new(mesh, down, support))
}

impl Orientation {
    /// `mesh` with `down` toward the plate, on the plate.
    pub fn new(mesh: &Mesh, down: DVec3, support: SupportEstimate) -> Self {
        let rotation = DMat3::from_quat(DQuat::from_rotation_arc(down, DVec3::NEG_Z));
        let rotated = mesh.map_positions(|p| rotation * p);
        let b = rotated.bounds().expect("non-empty mesh");
        Orientation { down, rotation, translation: -b.min, support }
    }
}

/// The orientations the search ends with (the refined best and the six box
/// faces), each with its fine support figures, in search order.
pub fn finalists(mesh: &Mesh, params: &PrintParams) -> Result<Vec<(DVec3, SupportEstimate)>> {
    let model = params.support_model(mesh);
    let angle = params.overhang_angle_deg;
    // The search counts faces within the margin of the limit as overhangs:
    // otherwise it settles with large faces exactly at the limit, which a
    // slicer's layer-by-layer test then supports.
    let coarse = |d: DVec3| model.estimate(d, (angle - params.search_margin_deg).max(0.0), 0.0);
    let boxes = box_face_directions(mesh)?;
    let candidates = candidate_directions(mesh, params)?;
    let scored: Vec<(DVec3, SupportEstimate)> = candidates.par_iter().map(|&d| (d, coarse(d))).collect();
    let tol = 1e-3;
    // The best few, each refined by tilting toward a ring of neighbours.
    let mut order: Vec<usize> = (0..scored.len()).collect();
    // A total order for ranking (the tolerant comparison is not transitive).
    order.sort_by(|&i, &j| {
        let (a, b) = (&scored[i].1, &scored[j].1);
        a.support_volume_m3
            .total_cmp(&b.support_volume_m3)
            .then(a.overhang_area_m2.total_cmp(&b.overhang_area_m2))
            .then(a.height_m.total_cmp(&b.height_m))
            .then(i.cmp(&j))
    });
    let refined: Vec<DVec3> = order
        .iter()
        .take(params.refine_best)
        .map(|&i| {
            let (mut d, mut s) = scored[i];
            let mut step = params.refine_start_deg.to_radians();
            while step >= params.refine_end_deg.to_radians() {
                let (a, b) = perpendiculars(d);
                let ring: Vec<DVec3> = (0..8)
                    .map(|k| {
                        let phi = k as f64 * std::f64::consts::FRAC_PI_4;
                        (d * step.cos() + (a * phi.cos() + b * phi.sin()) * step.sin()).normalize()
                    })
                    .collect();
                let tried: Vec<(DVec3, SupportEstimate)> = ring.par_iter().map(|&r| (r, coarse(r))).collect();
                match tried.into_iter().filter(|t| better(&t.1, &s, tol)).reduce(|x, y| {
                    if better(&y.1, &x.1, tol) {
                        y
                    } else {
                        x
                    }
                }) {
                    Some(t) => (d, s) = t,
                    None => step *= 0.5,
                }
            }
            d
        })
        .collect();
    // Fine scores decide, the box faces among them.
    let finalists: Vec<DVec3> = refined.into_iter().chain(boxes).collect();
    Ok(finalists.iter().map(|&d| (d, model.estimate(d, angle, params.support_spacing_m))).collect())
}
