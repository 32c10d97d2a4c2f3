//! The cast: which side of a module is poured, and what its formwork costs
//! to print that way.
//!
//! A precast plant casts a module with its pour face up: a horizontal free
//! concrete surface at the top of the cavity, open to the sky; the formwork
//! covers every other face. The formwork is printed as it is cast (opening
//! up), so a face of the module that looks up anywhere but at the pour face
//! lies under a ceiling of the formwork, which would have to be printed on
//! support inside the cavity.
//!
//! Candidates (up directions, module coordinates): the largest faces of the
//! module's convex hull (a planar joint or a flat outer face is one, since
//! such a face bounds the module), the six faces of its minimum bounding box
//! and a Fibonacci sampling of the sphere. For each, the pour face is the
//! module's planar region on top where it is at least `min_pour_face_m2`
//! (the direction is then set to its normal: no tilt), otherwise a
//! horizontal cut the shell's opening depth below the top, whose cap the
//! formwork does not form. Each candidate is scored from the module's own
//! triangles, without a formwork: support inside the cavity (the module's
//! upward faces, columns down through the module), support outside (its
//! downward faces, columns to the plate or the module), the wall path (a
//! surface of area A whose normal has vertical component n_z crosses
//! A·√(1 − n_z²) / layer height of contour over all layers; the formwork
//! has two such surfaces) and the print time. Order: least cavity support,
//! a module face before a cut, least print time, least material, least
//! height, each compared with a small tolerance.

use super::support::SupportModel;
use super::{orient, PrintParams};
use crate::foundation::error::Result;
use crate::foundation::mesh::Mesh;
use crate::foundation::solid::Solid;
use glam::DVec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Settings of the cast: the pour face and the print-time allowances.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CastParams {
    /// A planar face of the module may be the pour face when its normal is
    /// within this angle of up, degrees.
    pub max_pour_tilt_deg: f64,
    /// Smallest planar face that is poured through, m² (smaller: a cut).
    pub min_pour_face_m2: f64,
    /// Time the printer takes to change layers, seconds.
    pub layer_change_s: f64,
    /// Travel to the start of each contour printed, seconds.
    pub travel_per_contour_s: f64,
}

impl Default for CastParams {
    fn default() -> Self {
        CastParams { max_pour_tilt_deg: 5.0, min_pour_face_m2: 0.0025, layer_change_s: 2.0, travel_per_contour_s: 0.5 }
    }
}

/// How the module is poured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PourKind {
    /// Through a planar face of the module (a joint or a flat outer face).
    ModuleFace,
    /// Through a horizontal cut below the module's top: the cap above it is
    /// not formed.
    Cut,
}

/// The pour face of a module in its cast orientation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PourFace {
    /// A module face or a cut.
    pub kind: PourKind,
    /// Area of the opening (the module's section at the pour plane), m².
    pub area_m2: f64,
    /// Angle between the face and the horizontal, degrees.
    pub tilt_deg: f64,
    /// Height of the pour plane above the plate, m.
    pub height_m: f64,
    /// The module above the pour plane, which the formwork does not form, m³.
    pub cap_volume_m3: f64,
}

/// One cast orientation with its figures: the exact print model's for the
/// orientations placed, as reported.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CastFigures {
    /// Up in the module's own coordinates.
    pub up: [f64; 3],
    /// The pour face.
    pub pour_face: PourFace,
    /// Support printed inside the cavity, m³.
    pub cavity_support_m3: f64,
    /// Support printed outside the formwork, m³.
    pub outside_support_m3: f64,
    /// Walls' extrusion path, m.
    pub wall_path_m: f64,
    /// Support's extrusion path (cavity and outside), m.
    pub support_path_m: f64,
    /// Print time with the travel and layer-change allowances, h.
    pub print_time_h: f64,
    /// Material, kg.
    pub material_kg: f64,
    /// Formwork height, m.
    pub height_m: f64,
}

impl CastFigures {
    /// The criteria in order of precedence: cavity support, a cut, print
    /// time, material, height.
    fn criteria(&self) -> [f64; 5] {
        [
            // A cubic centimetre is noise of the sampling, not a ceiling.
            (self.cavity_support_m3 / 1e-6).floor(),
            (self.pour_face.kind == PourKind::Cut) as u8 as f64,
            self.print_time_h,
            self.material_kg,
            self.height_m,
        ]
    }

    /// The first criterion by which `self` beats `other` (tolerance
    /// relative to the larger figure), if any.
    pub fn beats(&self, other: &CastFigures, tol: f64) -> Option<&'static str> {
        const WHY: [&str; 5] =
            ["less support inside the cavity", "a module face, not a cut", "less print time", "less material", "lower"];
        for (k, (a, b)) in self.criteria().into_iter().zip(other.criteria()).enumerate() {
            let t = tol * a.abs().max(b.abs()) + 1e-12;
            if a < b - t {
                return Some(WHY[k]);
            }
            if a > b + t {
                return None;
            }
        }
        None
    }
}

/// Triangles within this distance of the top plane lie on it, m.
pub(super) const ON_PLANE: f64 = 1e-5;

/// A candidate up direction with its pour face, scored from the module
/// alone (the figures' pour-face height and cap are left at 0 for a face).
#[derive(Debug, Clone, Copy)]
pub(super) struct Candidate {
    pub up: DVec3,
    pub figures: CastFigures,
}

/// Every candidate of `module` (closed, outward), scored, best first,
/// distinct directions only.
pub(super) fn candidates(module: &Mesh, params: &PrintParams) -> Result<Vec<Candidate>> {
    let flipped = Mesh::new(module.positions.clone(), module.triangles.iter().map(|&[a, b, c]| [a, c, b]).collect());
    let outside = params.support_model(module);
    let cavity = params.support_model(&flipped);
    let directions = orient::candidate_directions(module, params)?;
    let mut scored: Vec<Candidate> =
        directions.par_iter().map(|&up| score(module, up, &outside, &cavity, params)).collect();
    // A total order (the tolerant comparison is not transitive), then one of each direction.
    scored.sort_by(|a, b| {
        a.figures
            .criteria()
            .iter()
            .zip(b.figures.criteria())
            .map(|(x, y)| x.total_cmp(&y))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
            .then_with(|| a.up.to_array().partial_cmp(&b.up.to_array()).unwrap_or(std::cmp::Ordering::Equal))
    });
    let mut distinct: Vec<Candidate> = Vec::new();
    for c in scored {
        if distinct.iter().all(|d| d.up.distance(c.up) > 1e-9) {
            distinct.push(c);
        }
    }
    Ok(distinct)
}

/// The triangles of `module` that the formwork does not cover with `up`
/// up: the pour face's (on the top plane, facing up within the tilt
/// limit), or the cap's above a cut. Returns them, the face's area and its
/// area-weighted normal (a face), or `None` for a cut.
pub(super) fn pour_triangles(module: &Mesh, up: DVec3, params: &PrintParams) -> (Vec<bool>, Option<(f64, DVec3)>) {
    let heights: Vec<f64> = module.positions.iter().map(|p| p.dot(up)).collect();
    let top = heights.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let cos_tilt = params.cast.max_pour_tilt_deg.to_radians().cos();
    let mut on_top = vec![false; module.triangles.len()];
    let (mut area, mut normal) = (0.0, DVec3::ZERO);
    for (t, tri) in module.triangles.iter().enumerate() {
        let n = module.triangle_normal(t);
        let a = 0.5 * n.length();
        if a > 0.0 && tri.iter().all(|&v| heights[v as usize] >= top - ON_PLANE) && n.dot(up) >= cos_tilt * 2.0 * a {
            on_top[t] = true;
            area += a;
            normal += 0.5 * n;
        }
    }
    if area >= params.cast.min_pour_face_m2 && area > 0.0 {
        return (on_top, Some((area, normal.normalize())));
    }
    let cut = top - params.shell.opening_depth();
    let cap =
        module.triangles.iter().map(|tri| tri.iter().map(|&v| heights[v as usize]).sum::<f64>() / 3.0 > cut).collect();
    (cap, None)
}

fn score(
    module: &Mesh,
    direction: DVec3,
    outside: &SupportModel,
    cavity: &SupportModel,
    params: &PrintParams,
) -> Candidate {
    // A planar face on top: the cast stands on it exactly.
    let (up, (pour, face)) = match pour_triangles(module, direction, params) {
        (_, Some((_, normal))) => (normal, pour_triangles(module, normal, params)),
        cut => (direction, cut),
    };
    let angle = (params.overhang_angle_deg - params.search_margin_deg).max(0.0);
    let cavity_support = cavity.estimate_where(-up, angle, 0.0, |t| !pour[t]).support_volume_m3;
    let outside_support = outside.estimate(-up, angle, 0.0).support_volume_m3;
    let printer = &params.printer;
    let mut crossing = 0.0;
    for t in (0..module.triangles.len()).filter(|&t| !pour[t]) {
        let n = module.triangle_normal(t);
        let a = 0.5 * n.length();
        if a > 0.0 {
            let nz = (n.dot(up) / (2.0 * a)).clamp(-1.0, 1.0);
            crossing += a * (1.0 - nz * nz).sqrt();
        }
    }
    let wall = 2.0 * crossing / printer.layer_height_m * printer.walls as f64;
    let (lo, hi) = module.positions.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
        let h = p.dot(up);
        (lo.min(h), hi.max(h))
    });
    let top = if face.is_some() { hi } else { hi - params.shell.opening_depth() };
    let height = top - lo + params.shell.wall_thickness_m;
    let support_path = (cavity_support + outside_support) * printer.support_density
        / (printer.extrusion_width_m * printer.layer_height_m);
    let layers = (height / printer.layer_height_m).ceil();
    // Two contours a layer (inside and out) for the travel allowance.
    let seconds = (wall + support_path) / printer.speed_m_s
        + layers * (params.cast.layer_change_s + 2.0 * params.cast.travel_per_contour_s);
    let path = wall + support_path;
    let (area, tilt) = face.map_or((0.0, 0.0), |(a, n)| (a, n.dot(up).clamp(-1.0, 1.0).acos().to_degrees()));
    Candidate {
        up,
        figures: CastFigures {
            up: up.to_array(),
            pour_face: PourFace {
                kind: if face.is_some() { PourKind::ModuleFace } else { PourKind::Cut },
                area_m2: area,
                tilt_deg: tilt,
                height_m: 0.0,
                cap_volume_m3: 0.0,
            },
            cavity_support_m3: cavity_support,
            outside_support_m3: outside_support,
            wall_path_m: wall,
            support_path_m: support_path,
            print_time_h: seconds / 3600.0,
            material_kg: path * printer.extrusion_width_m * printer.layer_height_m * printer.material_density_kg_m3,
            height_m: height,
        },
    }
}

/// The module's section at height `z` (print coordinates) and the volume
/// above it.
pub(super) fn section_and_cap(module: &Solid, z: f64) -> Result<(f64, f64)> {
    let area: f64 = module
        .slice(z)?
        .iter()
        .map(|ring| {
            0.5 * (0..ring.len())
                .map(|k| {
                    let (a, b) = (ring[k], ring[(k + 1) % ring.len()]);
                    a.x * b.y - b.x * a.y
                })
                .sum::<f64>()
        })
        .sum();
    let mesh = module.to_mesh()?;
    let Some(b) = mesh.bounds() else { return Ok((0.0, 0.0)) };
    if z >= b.max.z {
        return Ok((area.max(0.0), 0.0));
    }
    let pad = DVec3::splat(1.0 + b.diagonal());
    let above = crate::foundation::shapes::box_mesh(
        DVec3::new(b.min.x, b.min.y, z) - pad * DVec3::new(1.0, 1.0, 0.0),
        b.max + pad,
    );
    let cap = module.intersection(&Solid::from_mesh(&above, "module above the pour plane")?, "the module's cap")?;
    Ok((area.max(0.0), cap.volume()))
}
