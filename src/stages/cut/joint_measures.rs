//! How smooth and how flat each joint came out: measured on the cut
//! modules themselves, so any interface mode can be compared.
//!
//! A joint's faces are the triangles of its lower module that lie on a face
//! of the higher one looking the other way. They are cut into pieces of at
//! most a quarter voxel, so that the measures are of area, not of how the
//! faces happen to be triangulated. Roughness compares each piece's normal
//! with the area-weighted mean normal of the joint within
//! [`NEIGHBOURHOOD`] voxels (summed by cells of half a voxel): a smooth
//! joint has `area / Σ area · cos(angle) ≈ 1` and no area far off. Pieces
//! within one voxel of the joint's rim (a junction line with a third
//! module, or the element's surface) are left out of the roughness and
//! counted.

use super::Joint;
use crate::foundation::bvh::TriangleBvh;
use crate::foundation::mesh::{touching_pairs, Mesh};
use glam::{DVec3, IVec3};
use rayon::prelude::*;
use rustc_hash::FxHashMap as HashMap;
use serde::{Deserialize, Serialize};

/// Radius of the mean normal a face is compared with, voxels.
pub const NEIGHBOURHOOD: f64 = 2.5;

/// The measures of one joint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointMeasures {
    /// The two modules, lower id first.
    pub modules: [usize; 2],
    /// Shape of the joint: "planar" (one plane), "smooth" (a smooth
    /// surface: no plane came close enough to the clusters' interface),
    /// "lattice" (neither came close enough), or without a planar cut the
    /// interface mode it was cut with.
    pub mode: String,
    /// How far the clusters' voxel interface lay from the fitted surface
    /// (planar cut), m.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fit_deviation_m: Option<f64>,
    /// Area, m².
    pub area_m2: f64,
    /// For a planar joint: a point of the plane, world.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plane_point: Option<[f64; 3]>,
    /// For a planar joint: the unit normal, from the first module to the
    /// second.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plane_normal: Option<[f64; 3]>,
    /// RMS distance of the joint's faces (rim left out) from the plane, m
    /// (planar).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plane_rms_m: Option<f64>,
    /// The same with the rim, m.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plane_rms_with_rim_m: Option<f64>,
    /// Largest distance of a joint vertex (rim left out) from the plane, m
    /// (planar).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plane_max_m: Option<f64>,
    /// Cutter vertices that fell back from the plane, part of the way or
    /// onto the voxel lattice (planar).
    pub lattice_vertices: usize,
    /// Joint gap, m: the plane is then the lower module's set-back face.
    pub gap_m: f64,
    /// Joint area over Σ area · cos(angle to the local mean normal).
    pub area_ratio: f64,
    /// Share of the joint area more than 10° off the local mean normal.
    pub off_10_deg: f64,
    /// Share of the joint area more than 20° off the local mean normal.
    pub off_20_deg: f64,
    /// Area elements (faces cut to a quarter voxel) left out of the
    /// roughness because they lie within one voxel of the rim.
    pub rim_pieces: usize,
    /// Area of those faces, m².
    pub rim_area_m2: f64,
    /// Shear keys on the joint (their faces are not part of its area).
    pub shear_keys: usize,
    /// Keys the joint's area asked for that found no place or failed the
    /// exact check.
    pub keys_dropped: usize,
    /// Volume the keys moved from the higher module to the lower, m³.
    pub key_volume_m3: f64,
}

fn key(p: DVec3) -> [u32; 3] {
    p.as_vec3().to_array().map(f32::to_bits)
}

/// The faces of the joint between `low` and `high`: `low`'s triangles
/// (indices) whose centre lies on `high`'s surface (`gap` beyond it), found
/// by a ray along the face's normal from just inside `low`.
fn joint_faces(low: &Mesh, high: &Mesh, voxel: f64, gap: f64) -> Vec<usize> {
    let bvh = TriangleBvh::new(high);
    // Far beyond rounding and far below any feature (the hierarchy's f32
    // traversal misses rays much shorter).
    let reach = voxel * 1e-2;
    (0..low.triangles.len())
        .filter(|&t| {
            let n = low.triangle_normal(t).normalize_or_zero();
            let centre = low.corners(t).iter().sum::<DVec3>() / 3.0;
            n != DVec3::ZERO
                && bvh.closest_hit(centre - n * reach, n, 2.0 * reach + 2.0 * gap).is_some_and(|h| {
                    // On `high`'s face, which looks the other way (a gap
                    // apart: within 1 % of it, the set-back of a curved
                    // joint being along its normal at another point).
                    let m = high.triangle_normal(h.triangle as usize).normalize_or_zero();
                    (h.t - reach - gap).abs() <= reach * 1e-3 + gap * 1e-2 && m.dot(n) < -0.99
                })
        })
        .collect()
}

/// With a joint gap the modules share no vertices: a planar joint's faces
/// are then `low`'s triangles on its set-back plane.
fn faces_on_plane(low: &Mesh, point: DVec3, normal: DVec3) -> Vec<usize> {
    (0..low.triangles.len())
        .filter(|&t| low.corners(t).iter().all(|&p| normal.dot(p - point).abs() <= ON_PLANE))
        .collect()
}

/// Distance from a set-back plane within which a vertex lies on it, m.
const ON_PLANE: f64 = 1e-6;

/// Measures every joint between the `modules` (meshes, in module order)
/// that share faces; `joints` gives the planes where the cut made planar
/// joints, `mode` names the interface otherwise, `gap` is the joint gap
/// and `voxel` the voxel size (m).
pub fn measure_joints(modules: &[Mesh], joints: &[Joint], mode: &str, gap: f64, voxel: f64) -> Vec<JointMeasures> {
    // Modules a gap apart are neighbours too.
    let pairs = touching_pairs(modules, gap + voxel * 1e-6);
    pairs
        .par_iter()
        .filter_map(|&(i, j)| {
            let joint = joints.iter().find(|g| g.modules == (i, j));
            let (faces, plane) = match joint.and_then(|g| g.plane) {
                Some((point, n)) if gap > 0.0 => {
                    let back = point - n * (gap / 2.0);
                    (faces_on_plane(&modules[i], back, n), Some((back, n)))
                }
                plane => {
                    let mut faces = joint_faces(&modules[i], &modules[j], voxel, gap);
                    if let (Some(g), Some((point, n))) = (joint, plane) {
                        faces.retain(|&t| !on_a_key(&modules[i], t, g, point, n));
                    }
                    (faces, plane)
                }
            };
            if faces.is_empty() {
                return None;
            }
            let mode = joint.map_or(mode, |g| g.mode.name());
            let mut m = measure_joint(&modules[i], &faces, [i, j], plane, mode, voxel);
            m.fit_deviation_m = joint.map(|g| g.fit_deviation_m);
            m.lattice_vertices = joint.map_or(0, |j| j.vertices_kept);
            m.gap_m = gap;
            if let Some(g) = joint {
                m.shear_keys = g.keys.keys.len();
                m.keys_dropped = g.keys.dropped;
                m.key_volume_m3 = g.keys.keys.iter().map(|k| k.key_volume_m3).sum();
            }
            Some(m)
        })
        .collect()
}

fn measure_joint(
    mesh: &Mesh,
    faces: &[usize],
    modules: [usize; 2],
    plane: Option<(DVec3, DVec3)>,
    mode: &str,
    voxel: f64,
) -> JointMeasures {
    // The rim: edges of the joint's faces that only one of them has.
    // Per edge (by its ends' single-precision keys): faces, and its ends.
    type Edges = HashMap<([u32; 3], [u32; 3]), (usize, DVec3, DVec3)>;
    let mut edges = Edges::default();
    for &t in faces {
        let c = mesh.corners(t);
        for k in 0..3 {
            let (a, b) = (c[k], c[(k + 1) % 3]);
            let (ka, kb) = (key(a), key(b));
            let e = if ka < kb { (ka, kb) } else { (kb, ka) };
            edges.entry(e).or_insert((0, a, b)).0 += 1;
        }
    }
    let rim = Points::along(edges.values().filter(|e| e.0 == 1).map(|e| (e.1, e.2)), voxel);
    // Area elements: the faces cut into pieces of at most a quarter voxel,
    // so that "near the rim" and "nearby" are questions of area, not of
    // how the faces happen to be triangulated.
    let pieces: Vec<Piece> = faces.iter().flat_map(|&t| Piece::split(mesh.corners(t), voxel / 4.0)).collect();
    let total: f64 = pieces.iter().map(|p| p.area).sum();
    let on_rim: Vec<bool> = pieces.iter().map(|p| rim.within(p.centre, voxel)).collect();
    // Mean normals by cells of half a voxel: each cell's sum of area ×
    // normal, then per cell the sums of the cells whose centres lie within
    // the neighbourhood (a piece is compared with its cell's mean).
    let cell_size = voxel / 2.0;
    let cell = |p: DVec3| (p / cell_size).floor().as_ivec3();
    let mut sums: HashMap<IVec3, DVec3> = HashMap::default();
    for p in &pieces {
        *sums.entry(cell(p.centre)).or_default() += p.normal * p.area;
    }
    let span = (NEIGHBOURHOOD * voxel / cell_size).ceil() as i32;
    let offsets: Vec<IVec3> = (-span..=span)
        .flat_map(|x| (-span..=span).flat_map(move |y| (-span..=span).map(move |z| IVec3::new(x, y, z))))
        .filter(|o| o.as_dvec3().length() * cell_size <= NEIGHBOURHOOD * voxel)
        .collect();
    let mean: HashMap<IVec3, DVec3> = sums
        .keys()
        .map(|&c| (c, offsets.iter().filter_map(|o| sums.get(&(c + *o))).sum::<DVec3>().normalize_or_zero()))
        .collect();
    let (mut kept, mut weighted, mut off10, mut off20, mut rim_area) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let mut rim_pieces = 0;
    let (mut square, mut square_all, mut max) = (0.0, 0.0, 0.0f64);
    for (f, piece) in pieces.iter().enumerate() {
        let s = plane.map_or(0.0, |(point, n)| piece.square_distance(point, n));
        square_all += s;
        if on_rim[f] {
            rim_pieces += 1;
            rim_area += piece.area;
            continue;
        }
        if let Some((point, n)) = plane {
            square += s;
            max = piece.corners.iter().fold(max, |m, &c| m.max(n.dot(c - point).abs()));
        }
        let cos = piece.normal.dot(mean[&cell(piece.centre)]).clamp(-1.0, 1.0);
        kept += piece.area;
        weighted += piece.area * cos;
        if cos < 10f64.to_radians().cos() {
            off10 += piece.area;
        }
        if cos < 20f64.to_radians().cos() {
            off20 += piece.area;
        }
    }
    let share = |x: f64| if kept > 0.0 { x / kept } else { 0.0 };
    let rms = |sum: f64, area: f64| if area > 0.0 { (sum / area).max(0.0).sqrt() } else { 0.0 };
    JointMeasures {
        modules,
        mode: mode.into(),
        fit_deviation_m: None,
        area_m2: total,
        plane_point: plane.map(|p| p.0.to_array()),
        plane_normal: plane.map(|p| p.1.to_array()),
        plane_rms_m: plane.map(|_| rms(square, kept)),
        plane_rms_with_rim_m: plane.map(|_| rms(square_all, total)),
        plane_max_m: plane.map(|_| max),
        lattice_vertices: 0,
        gap_m: 0.0,
        area_ratio: if weighted > 0.0 { kept / weighted } else { 1.0 },
        off_10_deg: share(off10),
        off_20_deg: share(off20),
        rim_pieces,
        rim_area_m2: rim_area,
        shear_keys: 0,
        keys_dropped: 0,
        key_volume_m3: 0.0,
    }
}

/// Whether triangle `t` of the lower module is a face of one of the
/// joint's shear keys: off the plane and within a key's reach.
fn on_a_key(mesh: &Mesh, t: usize, joint: &Joint, point: DVec3, n: DVec3) -> bool {
    let centre = mesh.corners(t).iter().sum::<DVec3>() / 3.0;
    let w = n.dot(centre - point);
    w.abs() > ON_PLANE
        && joint.keys.keys.iter().any(|k| {
            let along = centre - DVec3::from_array(k.centre);
            let w = n.dot(along);
            (-ON_PLANE..=k.height_m + ON_PLANE).contains(&w) && (along - n * w).length() <= k.footprint_radius_m
        })
}

/// A piece of a joint face.
struct Piece {
    corners: [DVec3; 3],
    centre: DVec3,
    normal: DVec3,
    area: f64,
}

impl Piece {
    /// Triangle `c` cut into `n²` similar pieces, `n` the least that makes
    /// every edge at most `size`.
    fn split(c: [DVec3; 3], size: f64) -> Vec<Piece> {
        let longest = c[0].distance(c[1]).max(c[1].distance(c[2])).max(c[2].distance(c[0]));
        let n = ((longest / size).ceil() as usize).clamp(1, MAX_SPLIT);
        let normal = (c[1] - c[0]).cross(c[2] - c[0]).normalize_or_zero();
        let at =
            |i: usize, j: usize| c[0] + (c[1] - c[0]) * (i as f64 / n as f64) + (c[2] - c[0]) * (j as f64 / n as f64);
        let mut out = Vec::with_capacity(n * n);
        let piece = |corners: [DVec3; 3]| {
            let area = 0.5 * (corners[1] - corners[0]).cross(corners[2] - corners[0]).length();
            Piece { corners, centre: corners.iter().sum::<DVec3>() / 3.0, normal, area }
        };
        for i in 0..n {
            for j in 0..n - i {
                out.push(piece([at(i, j), at(i + 1, j), at(i, j + 1)]));
                if i + j + 1 < n {
                    out.push(piece([at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)]));
                }
            }
        }
        out
    }

    /// ∫ d² over the piece, d its distance from the plane (linear in it).
    fn square_distance(&self, point: DVec3, n: DVec3) -> f64 {
        let d = self.corners.map(|p| n.dot(p - point));
        self.area / 6.0 * (d[0] * d[0] + d[1] * d[1] + d[2] * d[2] + d[0] * d[1] + d[1] * d[2] + d[2] * d[0])
    }
}

/// Most pieces along a face's edge (a face far larger than the joint's
/// voxels is measured a little coarser).
const MAX_SPLIT: usize = 400;

/// Points sampled along segments at a quarter of `spacing`, hashed for
/// "within `spacing` of any segment" queries.
struct Points {
    spacing: f64,
    grid: HashMap<IVec3, Vec<DVec3>>,
}

impl Points {
    fn along(segments: impl Iterator<Item = (DVec3, DVec3)>, spacing: f64) -> Points {
        let mut grid: HashMap<IVec3, Vec<DVec3>> = HashMap::default();
        for (a, b) in segments {
            let n = ((a.distance(b) / (spacing / 4.0)).ceil() as usize).max(1);
            for i in 0..=n {
                let p = a.lerp(b, i as f64 / n as f64);
                grid.entry((p / spacing).floor().as_ivec3()).or_default().push(p);
            }
        }
        Points { spacing, grid }
    }

    /// Whether a sampled point lies within `d` (at most the spacing) of `p`;
    /// the sampling makes this within a sixteenth of the spacing of exact.
    fn within(&self, p: DVec3, d: f64) -> bool {
        let c = (p / self.spacing).floor().as_ivec3();
        (-1..=1).any(|dx| {
            (-1..=1).any(|dy| {
                (-1..=1).any(|dz| {
                    self.grid.get(&(c + IVec3::new(dx, dy, dz))).is_some_and(|v| v.iter().any(|q| q.distance(p) <= d))
                })
            })
        })
    }
}
