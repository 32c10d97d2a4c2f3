//! Shear keys on planar joints: a trapezoidal key on the lower module and
//! the matching recess in the higher one.
//!
//! **Input → output:** a cut element with planar joints (and optionally the
//! mapped deflection on its voxels) → the same modules with keys, and per
//! joint the keys placed.
//!
//! A key is a square frustum standing on the lower module's joint face and
//! reaching `depth_m` into the higher module, its flanks inclined by
//! `flank_deg` from the joint's normal. Without a gap the recess is the key
//! itself: the lower module gains exactly the volume the higher one loses,
//! so the modules still partition the element. With a gap the key also
//! spans the gap, and the recess is the key grown by the gap on every face,
//! so the modules stay the gap apart everywhere.
//!
//! Keys go only where the joint is planar and wide enough: a key's
//! footprint (the recess's, with a gap) and a margin must lie on both
//! modules' joint faces. Their number follows the joint's area, raised by
//! up to twice where a deflection field says the joint's interface
//! deflects more than the element's least; they are spread over the joint
//! by weighted k-means over the places they fit, so more of them gather
//! where the deflection is higher. Every key is checked exactly (the key's
//! foot inside the lower module, the recess inside the higher one, both
//! modules still one piece) and one that fails is dropped and counted.

use super::{CutElement, Interface, Joint, JointMode};
use crate::foundation::error::Result;
use crate::foundation::mesh::Mesh;
use crate::foundation::solid::Solid;
use glam::{DVec2, DVec3, IVec3};
use rustc_hash::FxHashMap as HashMap;
use serde::{Deserialize, Serialize};

/// Shear key settings (`[cut.keys]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShearKeyParams {
    /// Whether planar joints get shear keys.
    pub enabled: bool,
    /// Joints smaller than this get none, m².
    pub min_joint_area_m2: f64,
    /// Joint area per key (before the deflection raises the count), m².
    pub area_per_key_m2: f64,
    /// Side of the key's square base on the joint face, m.
    pub width_m: f64,
    /// How far the key reaches into the other module, m.
    pub depth_m: f64,
    /// Inclination of the flanks from the joint's normal, degrees.
    pub flank_deg: f64,
    /// Least distance from a key's (or recess's) footprint to the joint's
    /// rim, m.
    pub edge_margin_m: f64,
}

impl Default for ShearKeyParams {
    /// A 100 mm square key 25 mm deep with 30° flanks (a 71 mm top), one
    /// per 0.25 m² of joint, 40 mm from the joint's rim: the proportions
    /// of keyed precast wall joints (indentations at least 5 mm deep,
    /// flanks within 30° of the normal, as EN 1992-1-1 §6.2.5 asks of an
    /// indented joint).
    fn default() -> Self {
        ShearKeyParams {
            enabled: false,
            min_joint_area_m2: 0.05,
            area_per_key_m2: 0.25,
            width_m: 0.10,
            depth_m: 0.025,
            flank_deg: 30.0,
            edge_margin_m: 0.04,
        }
    }
}

impl ShearKeyParams {
    /// Checks the values a configuration file can get wrong.
    pub fn validate(&self) -> std::result::Result<(), String> {
        let positive = [self.area_per_key_m2, self.width_m, self.depth_m];
        if !positive.iter().all(|v| *v > 0.0 && v.is_finite()) {
            return Err("cut.keys: area_per_key_m2, width_m and depth_m must be positive".into());
        }
        if !(self.min_joint_area_m2 >= 0.0 && self.edge_margin_m >= 0.0) {
            return Err("cut.keys: min_joint_area_m2 and edge_margin_m must be 0 or more".into());
        }
        if !(0.0..60.0).contains(&self.flank_deg) {
            return Err("cut.keys.flank_deg must be between 0 and 60 degrees".into());
        }
        if self.depth_m * self.flank_deg.to_radians().tan() >= self.width_m / 2.0 {
            return Err(
                "cut.keys: a key this deep with these flanks has no top (depth × tan(flank) ≥ width / 2)".into()
            );
        }
        Ok(())
    }
}

/// One shear key as placed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShearKey {
    /// Centre of its base on the lower module's joint face, world.
    pub centre: [f64; 3],
    /// Volume the lower module gained (the key beyond its joint face), m³.
    pub key_volume_m3: f64,
    /// Volume the higher module lost (the recess), m³.
    pub recess_volume_m3: f64,
    /// Radius of the circle around the key's foot, m.
    pub footprint_radius_m: f64,
    /// Height of the key above the lower module's joint face, m.
    pub height_m: f64,
}

/// The keys of one joint.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct JointKeys {
    /// Keys placed.
    pub keys: Vec<ShearKey>,
    /// Keys the joint's area asked for that found no place (the joint too
    /// narrow for a key and its margins) or failed the exact check.
    pub dropped: usize,
    /// Of those, the ones that failed the exact check.
    pub failed_check: usize,
}

/// Puts shear keys on every planar joint of `cut` (voxel-ordered mapped
/// `deflection` optional), changing its modules, and records them on the
/// joints.
pub fn add_shear_keys(cut: &mut CutElement, deflection: Option<&[f32]>, params: &ShearKeyParams) -> Result<()> {
    if !params.enabled || cut.interface != Interface::Planar {
        return Ok(());
    }
    let gap = cut.joint_gap_m;
    let sampler = deflection.map(|field| DeflectionSampler::new(cut, field));
    let mut meshes: Vec<Option<Mesh>> = (0..cut.modules.solids.len()).map(|_| None).collect();
    for j in 0..cut.joints.len() {
        let joint = &cut.joints[j];
        let (Some((point, normal)), JointMode::Planar) = (joint.plane, joint.mode) else { continue };
        let (a, b) = joint.modules;
        for m in [a, b] {
            if meshes[m].is_none() {
                meshes[m] = Some(cut.modules.solids[m].to_mesh()?);
            }
        }
        let frame = KeyFrame::new(point - normal * (gap / 2.0), normal);
        let coverage = Coverage::of(meshes[a].as_ref().unwrap(), meshes[b].as_ref().unwrap(), &frame, gap, params);
        let Some(coverage) = coverage else { continue };
        let weight = |uv: DVec2| sampler.as_ref().map_or(0.0, |s| s.weight(frame.world(uv, 0.0)));
        let joint_weight = coverage.mean(&weight);
        let wanted = ((coverage.area() / params.area_per_key_m2) * (1.0 + joint_weight)).round().max(1.0) as usize;
        let shape = KeyShape::new(params, gap);
        let fits = coverage.places(shape.recess_half_diagonal() + params.edge_margin_m);
        let centres = spread(&fits, wanted, &|uv| 1.0 + weight(uv));
        let axes = coverage.principal_axes();
        let mut placed = JointKeys { keys: Vec::new(), dropped: wanted - centres.len(), failed_check: 0 };
        for centre in centres {
            match place_key(cut, (a, b), &frame, centre, axes, &shape)? {
                Some(key) => placed.keys.push(key),
                None => {
                    placed.dropped += 1;
                    placed.failed_check += 1;
                }
            }
        }
        if !placed.keys.is_empty() {
            meshes[a] = None;
            meshes[b] = None;
        }
        cut.joints[j].keys = placed;
    }
    Ok(())
}

/// Cuts one key at `centre` (plane coordinates) into the modules `a`
/// (key) and `b` (recess), if it passes the exact check.
fn place_key(
    cut: &mut CutElement,
    (a, b): (usize, usize),
    frame: &KeyFrame,
    centre: DVec2,
    axes: [DVec2; 2],
    shape: &KeyShape,
) -> Result<Option<ShearKey>> {
    let at = |half: f64, w: f64| -> [DVec3; 4] {
        [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
            .map(|(s, t)| frame.world(centre + (axes[0] * s + axes[1] * t) * half, w))
    };
    let frustum = |(w0, h0): (f64, f64), (w1, h1): (f64, f64)| -> Result<Solid> {
        let points: Vec<DVec3> = at(h0, w0).into_iter().chain(at(h1, w1)).collect();
        Solid::hull_of_points(&points)
    };
    let key = frustum(shape.key_bottom(), shape.key_top())?;
    let recess = if shape.gap > 0.0 { frustum(shape.recess_bottom(), shape.recess_top())? } else { key.try_clone()? };
    let (low, high) = (&cut.modules.solids[a], &cut.modules.solids[b]);
    let keyed = low.union(&key, "a shear key")?;
    let recessed = high.difference(&recess, "a shear key's recess")?;
    let gained = keyed.volume() - low.volume();
    let lost = high.volume() - recessed.volume();
    // Exact: the key's foot lies inside the lower module (it adds only what
    // stands beyond the joint face), the recess inside the higher one, and
    // both stay one piece.
    let tolerance = 1e-7 * shape.key_volume();
    let whole = keyed.component_count()? == 1 && recessed.component_count()? == 1;
    if (gained - shape.key_volume()).abs() > tolerance || (lost - shape.recess_volume()).abs() > tolerance || !whole {
        return Ok(None);
    }
    let base = frame.world(centre, 0.0).to_array();
    cut.modules.solids[a] = keyed;
    cut.modules.solids[b] = recessed;
    Ok(Some(ShearKey {
        centre: base,
        key_volume_m3: gained,
        recess_volume_m3: lost,
        footprint_radius_m: shape.half * std::f64::consts::SQRT_2,
        height_m: shape.key_top().0,
    }))
}

/// The key's and the recess's dimensions along the joint's normal `w`
/// (0 at the lower module's joint face, the higher module's at `gap`).
struct KeyShape {
    half: f64,
    depth: f64,
    slope: f64,
    grow: f64,
    gap: f64,
    /// How far the key's foot reaches into the lower module (and the
    /// recess's mouth into the gap, or the lower module without one), so no
    /// boolean meets a coplanar face.
    foot: f64,
}

impl KeyShape {
    fn new(params: &ShearKeyParams, gap: f64) -> Self {
        let flank = params.flank_deg.to_radians();
        KeyShape {
            half: params.width_m / 2.0,
            depth: params.depth_m,
            slope: flank.tan(),
            grow: gap / flank.cos(),
            gap,
            foot: (params.depth_m / 4.0).min(if gap > 0.0 { gap / 2.0 } else { f64::INFINITY }),
        }
    }

    /// Half side of the key at `w`.
    fn key_half(&self, w: f64) -> f64 {
        self.half - w * self.slope
    }

    fn key_bottom(&self) -> (f64, f64) {
        (-self.foot, self.key_half(-self.foot))
    }

    fn key_top(&self) -> (f64, f64) {
        let w = self.gap + self.depth;
        (w, self.key_half(w))
    }

    fn recess_bottom(&self) -> (f64, f64) {
        let w = self.gap - self.foot;
        (w, self.key_half(w) + self.grow)
    }

    fn recess_top(&self) -> (f64, f64) {
        let w = 2.0 * self.gap + self.depth;
        (w, self.key_half(w) + self.grow)
    }

    fn recess_half_diagonal(&self) -> f64 {
        (self.key_half(self.gap) + self.grow) * std::f64::consts::SQRT_2
    }

    /// Volume of a square frustum between `w0` and `w1` with half sides
    /// `h0`, `h1`.
    fn frustum((w0, h0): (f64, f64), (w1, h1): (f64, f64)) -> f64 {
        let (s0, s1) = (4.0 * h0 * h0, 4.0 * h1 * h1);
        (w1 - w0) / 3.0 * (s0 + s1 + (s0 * s1).sqrt())
    }

    /// The key beyond the lower module's joint face.
    fn key_volume(&self) -> f64 {
        Self::frustum((0.0, self.half), self.key_top())
    }

    /// The recess beyond the higher module's joint face.
    fn recess_volume(&self) -> f64 {
        if self.gap > 0.0 {
            Self::frustum((self.gap, self.key_half(self.gap) + self.grow), self.recess_top())
        } else {
            self.key_volume()
        }
    }
}

/// Coordinates of a joint: `u`, `v` in its plane, `w` along its normal.
struct KeyFrame {
    origin: DVec3,
    u: DVec3,
    v: DVec3,
    w: DVec3,
}

impl KeyFrame {
    fn new(origin: DVec3, normal: DVec3) -> Self {
        let w = normal.normalize();
        let u = w.any_orthonormal_vector();
        KeyFrame { origin, u, v: w.cross(u), w }
    }

    fn plane(&self, p: DVec3) -> (DVec2, f64) {
        let d = p - self.origin;
        (DVec2::new(d.dot(self.u), d.dot(self.v)), d.dot(self.w))
    }

    fn world(&self, uv: DVec2, w: f64) -> DVec3 {
        self.origin + self.u * uv.x + self.v * uv.y + self.w * w
    }
}

/// Where both modules' joint faces cover the joint plane, on a square grid
/// of `cell` metres, with each covered cell's distance to the nearest
/// uncovered one.
struct Coverage {
    cell: f64,
    min: DVec2,
    size: (usize, usize),
    covered: Vec<bool>,
    inside: Vec<f64>,
}

/// Largest coverage grid side, cells (a joint far larger is sampled
/// coarser).
const MAX_COVERAGE_SIDE: f64 = 1000.0;

/// Distance from a joint face within which a vertex lies on it, m.
const ON_FACE: f64 = 1e-6;

impl Coverage {
    /// The joint's coverage, or `None` when it is below the least area.
    fn of(low: &Mesh, high: &Mesh, frame: &KeyFrame, gap: f64, params: &ShearKeyParams) -> Option<Coverage> {
        let on_face = |mesh: &Mesh, w: f64, facing: f64| -> Vec<[DVec2; 3]> {
            (0..mesh.triangles.len())
                .filter(|&t| mesh.triangle_normal(t).normalize_or_zero().dot(frame.w) * facing > 0.999)
                .filter_map(|t| {
                    let c = mesh.corners(t).map(|p| frame.plane(p));
                    c.iter().all(|(_, d)| (d - w).abs() <= ON_FACE).then(|| c.map(|(uv, _)| uv))
                })
                .collect()
        };
        let (lows, highs) = (on_face(low, 0.0, 1.0), on_face(high, gap, -1.0));
        let area: f64 = lows.iter().map(|t| 0.5 * (t[1] - t[0]).perp_dot(t[2] - t[0]).abs()).sum();
        if area < params.min_joint_area_m2.max(f64::MIN_POSITIVE) || highs.is_empty() {
            return None;
        }
        let points = lows.iter().flatten();
        let min = points.clone().fold(DVec2::splat(f64::INFINITY), |m, p| m.min(*p));
        let max = points.fold(DVec2::splat(f64::NEG_INFINITY), |m, p| m.max(*p));
        let extent = max - min;
        let cell = (params.width_m / 10.0).max(extent.max_element() / MAX_COVERAGE_SIDE);
        let size = ((extent.x / cell).ceil() as usize + 1, (extent.y / cell).ceil() as usize + 1);
        let mut coverage =
            Coverage { cell, min, size, covered: vec![false; size.0 * size.1], inside: vec![0.0; size.0 * size.1] };
        let low_cover = coverage.rasterize(&lows);
        let high_cover = coverage.rasterize(&highs);
        coverage.covered = low_cover.iter().zip(&high_cover).map(|(a, b)| *a && *b).collect();
        coverage.distances();
        Some(coverage)
    }

    fn centre(&self, i: usize, j: usize) -> DVec2 {
        self.min + DVec2::new(i as f64 + 0.5, j as f64 + 0.5) * self.cell
    }

    /// Cells whose centre lies inside one of `triangles`.
    fn rasterize(&self, triangles: &[[DVec2; 3]]) -> Vec<bool> {
        let mut out = vec![false; self.covered.len()];
        for t in triangles {
            let lo = t.iter().fold(DVec2::splat(f64::INFINITY), |m, p| m.min(*p));
            let hi = t.iter().fold(DVec2::splat(f64::NEG_INFINITY), |m, p| m.max(*p));
            // Cells whose centre (i + ½ cells from `min`) lies in [a, b].
            let range = |a: f64, b: f64, n: usize| {
                let first = (a / self.cell - 0.5).ceil().max(0.0) as usize;
                let last = ((b / self.cell - 0.5).floor() as i64 + 1).clamp(0, n as i64) as usize;
                (first.min(last), last)
            };
            let (i0, i1) = range(lo.x - self.min.x, hi.x - self.min.x, self.size.0);
            let (j0, j1) = range(lo.y - self.min.y, hi.y - self.min.y, self.size.1);
            let twice = (t[1] - t[0]).perp_dot(t[2] - t[0]);
            if twice == 0.0 {
                continue;
            }
            for j in j0..j1 {
                for i in i0..i1 {
                    let p = self.centre(i, j);
                    let side = |a: DVec2, b: DVec2| (b - a).perp_dot(p - a) * twice.signum();
                    if side(t[0], t[1]) >= 0.0 && side(t[1], t[2]) >= 0.0 && side(t[2], t[0]) >= 0.0 {
                        out[j * self.size.0 + i] = true;
                    }
                }
            }
        }
        out
    }

    /// Each covered cell's distance to the nearest uncovered cell centre
    /// (or the grid's edge), by a two-pass chamfer (within 8 % of
    /// Euclidean, never above it by more than that: margins keep it safe).
    fn distances(&mut self) {
        let (nx, ny) = self.size;
        let big = f64::INFINITY;
        let mut d: Vec<f64> = self.covered.iter().map(|&c| if c { big } else { 0.0 }).collect();
        let (a, b) = (self.cell, self.cell * std::f64::consts::SQRT_2);
        let at = |i: i64, j: i64, d: &[f64]| {
            if i < 0 || j < 0 || i >= nx as i64 || j >= ny as i64 {
                0.0
            } else {
                d[j as usize * nx + i as usize]
            }
        };
        for j in 0..ny as i64 {
            for i in 0..nx as i64 {
                let k = j as usize * nx + i as usize;
                let m = d[k]
                    .min(at(i - 1, j, &d) + a)
                    .min(at(i, j - 1, &d) + a)
                    .min(at(i - 1, j - 1, &d) + b)
                    .min(at(i + 1, j - 1, &d) + b);
                d[k] = m;
            }
        }
        for j in (0..ny as i64).rev() {
            for i in (0..nx as i64).rev() {
                let k = j as usize * nx + i as usize;
                let m = d[k]
                    .min(at(i + 1, j, &d) + a)
                    .min(at(i, j + 1, &d) + a)
                    .min(at(i + 1, j + 1, &d) + b)
                    .min(at(i - 1, j + 1, &d) + b);
                d[k] = m;
            }
        }
        // From an uncovered cell's centre to its edge is half a cell; the
        // chamfer overestimates by up to 8 %: both taken off.
        self.inside = d.into_iter().map(|x| (x / 1.08 - self.cell / 2.0).max(0.0)).collect();
    }

    fn covered_cells(&self) -> impl Iterator<Item = (usize, DVec2)> + '_ {
        (0..self.covered.len()).filter(|&k| self.covered[k]).map(|k| (k, self.centre(k % self.size.0, k / self.size.0)))
    }

    fn area(&self) -> f64 {
        self.covered.iter().filter(|&&c| c).count() as f64 * self.cell * self.cell
    }

    /// Mean of `f` over the covered cells.
    fn mean(&self, f: &dyn Fn(DVec2) -> f64) -> f64 {
        let (sum, n) = self.covered_cells().fold((0.0, 0usize), |(s, n), (_, p)| (s + f(p), n + 1));
        if n > 0 {
            sum / n as f64
        } else {
            0.0
        }
    }

    /// Cell centres at least `clearance` inside the coverage.
    fn places(&self, clearance: f64) -> Vec<DVec2> {
        self.covered_cells().filter(|&(k, _)| self.inside[k] >= clearance).map(|(_, p)| p).collect()
    }

    /// The coverage's principal axes (unit, right-handed, a fixed sign):
    /// keys line up with a joint's long side.
    fn principal_axes(&self) -> [DVec2; 2] {
        let cells: Vec<DVec2> = self.covered_cells().map(|(_, p)| p).collect();
        let mean = cells.iter().sum::<DVec2>() / cells.len().max(1) as f64;
        let (mut xx, mut xy, mut yy) = (0.0, 0.0, 0.0);
        for p in &cells {
            let d = *p - mean;
            xx += d.x * d.x;
            xy += d.x * d.y;
            yy += d.y * d.y;
        }
        let angle = 0.5 * (2.0 * xy).atan2(xx - yy);
        let first = DVec2::new(angle.cos(), angle.sin());
        [first, first.perp()]
    }
}

/// `count` places among `fits`, spread by weighted k-means (weights
/// `weight`), each snapped to the nearest fit; fewer when fewer fit apart.
fn spread(fits: &[DVec2], count: usize, weight: &dyn Fn(DVec2) -> f64) -> Vec<DVec2> {
    if fits.is_empty() || count == 0 {
        return Vec::new();
    }
    let weights: Vec<f64> = fits.iter().map(|&p| weight(p)).collect();
    // Farthest-point start from the fit nearest the weighted centroid.
    let total: f64 = weights.iter().sum();
    let centroid = fits.iter().zip(&weights).map(|(p, w)| *p * *w).sum::<DVec2>() / total;
    let nearest = |c: DVec2| {
        (0..fits.len()).min_by(|&i, &j| fits[i].distance_squared(c).total_cmp(&fits[j].distance_squared(c))).unwrap()
    };
    let mut centres = vec![fits[nearest(centroid)]];
    while centres.len() < count.min(fits.len()) {
        let far = (0..fits.len())
            .max_by(|&i, &j| {
                let d = |k: usize| centres.iter().map(|c| c.distance_squared(fits[k])).fold(f64::INFINITY, f64::min);
                (d(i) * weights[i]).total_cmp(&(d(j) * weights[j])).then(j.cmp(&i))
            })
            .unwrap();
        if centres.contains(&fits[far]) {
            break;
        }
        centres.push(fits[far]);
    }
    for _ in 0..SPREAD_ROUNDS {
        let mut sums = vec![(DVec2::ZERO, 0.0); centres.len()];
        for (p, w) in fits.iter().zip(&weights) {
            let k = (0..centres.len())
                .min_by(|&a, &b| centres[a].distance_squared(*p).total_cmp(&centres[b].distance_squared(*p)))
                .unwrap();
            sums[k].0 += *p * *w;
            sums[k].1 += w;
        }
        centres =
            sums.iter().zip(&centres).map(|((s, w), c)| if *w > 0.0 { fits[nearest(*s / *w)] } else { *c }).collect();
    }
    centres.dedup();
    centres
}

/// Weighted k-means rounds that spread the keys.
const SPREAD_ROUNDS: usize = 20;

/// The mapped deflection (−1 least … 1 largest of the element) at a point,
/// from its nearest material voxel, as a weight 0 … 1.
struct DeflectionSampler<'a> {
    frame: crate::foundation::grid::GridFrame,
    index: HashMap<IVec3, usize>,
    field: &'a [f32],
}

impl<'a> DeflectionSampler<'a> {
    fn new(cut: &CutElement, field: &'a [f32]) -> Self {
        let index = cut.voxels.coords.iter().enumerate().map(|(i, &c)| (c, i)).collect();
        DeflectionSampler { frame: cut.voxels.frame, index, field }
    }

    fn weight(&self, p: DVec3) -> f64 {
        let c = self.frame.to_index(p).round().as_ivec3();
        // The voxel itself, else the first neighbour in a fixed order.
        let near = std::iter::once(c)
            .chain((0..27).map(|k| c + IVec3::new(k % 3 - 1, k / 3 % 3 - 1, k / 9 - 1)))
            .find_map(|q| self.index.get(&q));
        near.and_then(|&i| self.field.get(i)).map_or(0.0, |&d| ((f64::from(d) + 1.0) / 2.0).clamp(0.0, 1.0))
    }
}

impl Joint {
    /// Keys placed on this joint.
    pub fn key_count(&self) -> usize {
        self.keys.keys.len()
    }
}
