//! Parting a module's formwork into parts that draw off the cured module.
//!
//! **Input → output:** the module in print coordinates (closed, outward),
//! the height of the formwork's opening and [`FormworkParams`] →
//! [`Parting`]: one draw direction per part and a partition of space into
//! convex cells, cell i = {x : dᵢ·x − bᵢ ≥ dⱼ·x − bⱼ for all j}.
//!
//! The module's faces the formwork touches (everything below the opening)
//! are sampled; a sample can go with a draw direction d when its face
//! looks along d by at least the draft angle (n·d ≥ sin draft) and a ray
//! from it along d leaves the module without meeting it again. A parting
//! is valid when every sample's cell can take it. The cells' boundaries
//! have normals dᵢ − dⱼ, so two parts also separate from each other along
//! their draws, and a boundary is a plane: the parts are the shell cut
//! exactly by planes ([`super::demould`]).
//!
//! Search, fewest parts first: one part along any direction that takes
//! every sample (the module lifts out); two parts over every pair of
//! directions that together take every sample, the plane placed by an
//! exact sweep, the shortest parting line winning among valid pairs; more
//! parts by adding the direction whose cell (its offset swept) removes the
//! most failing area, then sweeping every offset in turn, up to the
//! maximum. What fails at the maximum is the undercut area.
//!
//! Invariants: deterministic (fixed directions, sums in sample order,
//! ties to the lower index); every cell of a returned parting holds
//! samples.

use crate::foundation::bvh::TriangleBvh;
use crate::foundation::mesh::Mesh;
use crate::foundation::solid::Solid;
use glam::{DQuat, DVec3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// How many parts the formwork may have.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PartsMode {
    /// As few as release the module, up to `max_parts`.
    Auto,
    /// The one-piece shell (lost formwork).
    One,
}

#[derive(Serialize, Deserialize)]
#[serde(untagged)]
enum PartsValue {
    Word(String),
    Count(i64),
}

impl Serialize for PartsMode {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            PartsMode::Auto => PartsValue::Word("auto".into()),
            PartsMode::One => PartsValue::Count(1),
        }
        .serialize(s)
    }
}

impl<'de> Deserialize<'de> for PartsMode {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        match PartsValue::deserialize(d)? {
            PartsValue::Word(w) if w == "auto" => Ok(PartsMode::Auto),
            PartsValue::Count(1) => Ok(PartsMode::One),
            PartsValue::Word(w) => Err(serde::de::Error::custom(format!("parts = \"{w}\": expected \"auto\" or 1"))),
            PartsValue::Count(n) => Err(serde::de::Error::custom(format!(
                "parts = {n}: expected \"auto\" or 1 (cap the count with max_parts)"
            ))),
        }
    }
}

/// Settings of the formwork's parts: `[print.formwork]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FormworkParams {
    /// `"auto"`: split into parts that draw off the module; `1`: one shell.
    pub parts: PartsMode,
    /// Least angle between a contact face and its part's draw direction's
    /// normal plane, degrees.
    pub draft_angle_deg: f64,
    /// Most parts tried; beyond, the module keeps a one-piece shell.
    pub max_parts: usize,
    /// How far a flange reaches beyond the shell, m (0: no flanges).
    pub flange_width_m: f64,
    /// A flange's thickness on each side of the parting plane, m.
    pub flange_thickness_m: f64,
    /// Bolt hole diameter, m (0: no holes; M6 clearance: 6.6 mm).
    pub bolt_diameter_m: f64,
    /// Spacing of the bolt holes along a flange, m.
    pub bolt_spacing_m: f64,
    /// Spacing of the samples on the contact faces, m (coarser on large
    /// modules, aiming at about 6000 samples; long thin faces add some).
    pub sample_spacing_m: f64,
}

impl Default for FormworkParams {
    fn default() -> Self {
        FormworkParams {
            parts: PartsMode::Auto,
            draft_angle_deg: 1.0,
            max_parts: 6,
            flange_width_m: 0.025,
            flange_thickness_m: 0.004,
            bolt_diameter_m: 0.0066,
            bolt_spacing_m: 0.15,
            sample_spacing_m: 0.01,
        }
    }
}

/// Which candidate directions can take a sample: bit k for direction k.
type Mask = u128;

/// Candidate draw directions at most (one bit each).
const MAX_DIRECTIONS: usize = 128;

fn bit(k: usize) -> Mask {
    1 << k
}

/// Samples on the contact faces above this count are spread wider.
const MAX_SAMPLES: f64 = 6000.0;

/// Faces smaller than this (a square millimetre) and thinner than a
/// thousandth of their length are slivers of the exact cut: their normal
/// is rounding, not a draft, and they are not sampled, m².
pub const SLIVER_AREA_M2: f64 = 1e-6;

/// The draw directions and cells of a module's formwork parts.
#[derive(Debug, Clone, PartialEq)]
pub struct Parting {
    /// Draw direction of each part (unit, print coordinates): the part
    /// moves this way off the module.
    pub directions: Vec<DVec3>,
    /// Offsets bᵢ of the cells.
    pub offsets: Vec<f64>,
    /// Contact area no part can release, m².
    pub undercut_area_m2: f64,
    /// The part of it that no candidate direction releases at all (a
    /// pocket or a face every way out of which meets the module), m².
    pub unreleasable_area_m2: f64,
    /// Contact area of the module and its formwork, m².
    pub contact_area_m2: f64,
    /// Length of the parting line on the module, m.
    pub parting_line_m: f64,
}

impl Parting {
    /// The cell of `p` (ties: the lower index).
    pub fn cell(&self, p: DVec3) -> usize {
        cell_of(p, &self.directions, &self.offsets)
    }

    /// The plane between cells `i` and `j`: unit normal into `i` and
    /// offset c (x is on `i`'s side when n·x ≥ c).
    pub fn boundary(&self, i: usize, j: usize) -> (DVec3, f64) {
        let n = self.directions[i] - self.directions[j];
        let len = n.length();
        (n / len, (self.offsets[i] - self.offsets[j]) / len)
    }

    /// True when every contact face is released.
    pub fn releases(&self) -> bool {
        self.undercut_area_m2 <= 1e-9 * self.contact_area_m2.max(1e-12)
    }
}

fn cell_of(p: DVec3, directions: &[DVec3], offsets: &[f64]) -> usize {
    let mut best = 0;
    for i in 1..directions.len() {
        if directions[i].dot(p) - offsets[i] > directions[best].dot(p) - offsets[best] {
            best = i;
        }
    }
    best
}

/// Points on the contact faces, each with its area and the candidate
/// directions that can take it (bit k: direction k).
struct Samples {
    points: Vec<DVec3>,
    weights: Vec<f64>,
    masks: Vec<Mask>,
}

impl Samples {
    fn total(&self) -> f64 {
        self.weights.iter().sum()
    }
}

/// The candidate draw directions: the 26 of the unit cube's faces, edges
/// and corners in the print frame and again turned about z to the
/// module's principal horizontal axis, four along the diagonals of its
/// footprint in that frame (tilted down by its narrower side), the normals
/// of its convex hull's 16 largest faces and of its own 16 largest groups
/// of like faces (a face drawn along its normal has the most draft), the
/// rest spread over the sphere; [`MAX_DIRECTIONS`] in all, duplicates
/// dropped.
fn candidate_directions(module: &Mesh) -> Vec<DVec3> {
    let yaw = principal_yaw(module);
    let turn = DQuat::from_rotation_z(yaw);
    let mut dirs: Vec<DVec3> = Vec::new();
    let push = |d: DVec3, dirs: &mut Vec<DVec3>| {
        let d = d.normalize();
        if d.is_finite() && dirs.len() < MAX_DIRECTIONS && dirs.iter().all(|e| e.dot(d) < 1.0 - 1e-9) {
            dirs.push(d);
        }
    };
    let lattice: Vec<DVec3> = (-1..=1)
        .flat_map(|x| (-1..=1).flat_map(move |y| (-1..=1).map(move |z| DVec3::new(x as f64, y as f64, z as f64))))
        .filter(|v| *v != DVec3::ZERO)
        .collect();
    for &v in &lattice {
        push(v, &mut dirs);
    }
    for &v in &lattice {
        push(turn * v, &mut dirs);
    }
    // The footprint's half sides along the turned axes.
    let inverse = turn.inverse();
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for p in &module.positions {
        let q = inverse * *p;
        lo = lo.min(q);
        hi = hi.max(q);
    }
    let half = 0.5 * (hi - lo);
    if half.x > 0.0 && half.y > 0.0 {
        for (sx, sy) in [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)] {
            push(turn * DVec3::new(sx * half.y, sy * half.x, -half.x.min(half.y)), &mut dirs);
        }
    }
    if let Some(hull) = Solid::hull_of_points(&module.positions).ok().and_then(|h| h.to_mesh().ok()) {
        for n in largest_normal_groups(&hull, 16) {
            push(n, &mut dirs);
        }
    }
    for n in largest_normal_groups(module, 16) {
        push(n, &mut dirs);
    }
    for d in super::orient::fibonacci_sphere(MAX_DIRECTIONS) {
        push(d, &mut dirs);
    }
    dirs
}

/// The area-weighted mean normals of the `count` largest groups of faces
/// of `mesh` whose normals lie within about 5° of each other (grouped by
/// their nearest of 400 directions spread over the sphere), largest first.
fn largest_normal_groups(mesh: &Mesh, count: usize) -> Vec<DVec3> {
    const BINS: usize = 400;
    let bins = super::orient::fibonacci_sphere(BINS);
    let mut sums = vec![(0.0, DVec3::ZERO); BINS];
    for t in 0..mesh.triangles.len() {
        let n = mesh.triangle_normal(t);
        let a = 0.5 * n.length();
        if a <= 0.0 {
            continue;
        }
        let u = n / (2.0 * a);
        let k = (0..BINS).max_by(|&i, &j| bins[i].dot(u).total_cmp(&bins[j].dot(u))).expect("bins");
        sums[k].0 += a;
        sums[k].1 += u * a;
    }
    let mut order: Vec<usize> = (0..BINS).filter(|&k| sums[k].0 > 0.0).collect();
    order.sort_by(|&i, &j| sums[j].0.total_cmp(&sums[i].0).then(i.cmp(&j)));
    order.into_iter().take(count).map(|k| sums[k].1.normalize()).collect()
}

/// The angle of the principal horizontal axis of the module's vertices
/// (their covariance in x, y), radians in (−π/2, π/2].
fn principal_yaw(module: &Mesh) -> f64 {
    let n = module.positions.len().max(1) as f64;
    let c = module.positions.iter().fold(DVec3::ZERO, |a, p| a + *p) / n;
    let (mut xx, mut yy, mut xy) = (0.0, 0.0, 0.0);
    for p in &module.positions {
        let d = *p - c;
        xx += d.x * d.x;
        yy += d.y * d.y;
        xy += d.x * d.y;
    }
    0.5 * (2.0 * xy).atan2(xx - yy)
}

/// Samples of the faces of `module` below `top_z`: each triangle split
/// into m² equal sub-triangles, sampled at their centroids.
fn sample_contact(module: &Mesh, top_z: f64, directions: &[DVec3], params: &FormworkParams) -> Samples {
    let area: f64 = (0..module.triangles.len()).map(|t| 0.5 * module.triangle_normal(t).length()).sum();
    let spacing = params.sample_spacing_m.max((area / MAX_SAMPLES).sqrt()).max(1e-6);
    let scale = module.bounds().map_or(1.0, |b| b.diagonal().max(1e-9));
    let mut points = Vec::new();
    let mut weights = Vec::new();
    let mut normals = Vec::new();
    for t in 0..module.triangles.len() {
        let n = module.triangle_normal(t);
        let a = 0.5 * n.length();
        if a <= 0.0 {
            continue;
        }
        let [p, q, r] = module.corners(t);
        let longest = p.distance(q).max(q.distance(r)).max(r.distance(p));
        if a < SLIVER_AREA_M2 && a < 1e-3 * longest * longest {
            continue;
        }
        // Long thin faces need fewer samples across than along.
        let m = (((2.0 * a).sqrt().max(0.25 * longest) / spacing).ceil() as usize).clamp(1, 200);
        let w = a / (m * m) as f64;
        let at = |u: f64, v: f64| p + (q - p) * (u / m as f64) + (r - p) * (v / m as f64);
        let mut add = |x: DVec3| {
            if x.z < top_z {
                points.push(x);
                weights.push(w);
                normals.push(n / (2.0 * a));
            }
        };
        for i in 0..m {
            for j in 0..m - i {
                add(at(i as f64 + 1.0 / 3.0, j as f64 + 1.0 / 3.0));
                if i + j + 1 < m {
                    add(at(i as f64 + 2.0 / 3.0, j as f64 + 2.0 / 3.0));
                }
            }
        }
    }
    let bvh = TriangleBvh::new(module);
    let min_dot = params.draft_angle_deg.to_radians().sin();
    let lift = 1e-7 * scale;
    let reach = 4.0 * scale;
    let masks = (0..points.len())
        .into_par_iter()
        .map(|s| {
            let (p, n) = (points[s], normals[s]);
            let mut mask: Mask = 0;
            for (k, d) in directions.iter().enumerate() {
                if n.dot(*d) >= min_dot && !bvh.hits_within(p + n * lift, *d, reach) {
                    mask |= bit(k);
                }
            }
            mask
        })
        .collect();
    Samples { points, weights, masks }
}

/// The draw directions and cells of `module`'s formwork (print
/// coordinates, opened above `top_z`).
pub fn choose_parting(module: &Mesh, top_z: f64, params: &FormworkParams) -> Parting {
    let candidates = candidate_directions(module);
    let samples = sample_contact(module, top_z, &candidates, params);
    let total = samples.total();
    let tiny = 1e-9 * total.max(1e-12);
    let finish = |dirs: &[usize], offsets: &[f64], failing: f64| {
        let (directions, offsets) = occupied(&samples, dirs, &candidates, offsets);
        let parting_line_m = parting_line(module, top_z, &directions, &offsets);
        let unreleasable_area_m2 =
            samples.masks.iter().zip(&samples.weights).filter(|(m, _)| **m == 0).map(|(_, w)| w).sum();
        Parting {
            directions,
            offsets,
            undercut_area_m2: failing.max(0.0),
            unreleasable_area_m2,
            contact_area_m2: total,
            parting_line_m,
        }
    };
    // One part: the most downward direction that takes everything.
    let all = samples.masks.iter().fold(Mask::MAX, |a, m| a & m);
    if let Some(k) = (0..candidates.len())
        .filter(|&k| all & bit(k) != 0)
        .min_by(|&a, &b| candidates[a].z.total_cmp(&candidates[b].z).then(a.cmp(&b)))
    {
        return finish(&[k], &[0.0], 0.0);
    }
    if params.max_parts < 2 {
        let k = (0..candidates.len())
            .max_by(|&a, &b| covered(&samples, bit(a)).total_cmp(&covered(&samples, bit(b))).then(b.cmp(&a)))
            .unwrap_or(0);
        return finish(&[k], &[0.0], total - covered(&samples, bit(k)));
    }
    // Two parts: every pair that together takes everything, else the pairs covering most.
    let distinct = distinct_masks(&samples);
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for i in 0..candidates.len() {
        for j in i + 1..candidates.len() {
            let both = bit(i) | bit(j);
            let cover: f64 = distinct.iter().filter(|(m, _)| m & both != 0).map(|(_, w)| w).sum();
            pairs.push((total - cover, i, j));
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let covering = pairs.iter().take_while(|p| p.0 <= tiny).count();
    let tried = &pairs[..covering.max(16.min(pairs.len()))];
    // A pair's two-part parting.
    let two_parts = |&(_, i, j): &(f64, usize, usize)| {
        let dirs = vec![i, j];
        let (b, failing) = sweep(&samples, &dirs, &candidates, &[0.0, f64::INFINITY], 1);
        let offsets = vec![0.0, b];
        let line = if failing <= tiny {
            let (d, o) = occupied(&samples, &dirs, &candidates, &offsets);
            parting_line(module, top_z, &d, &o)
        } else {
            f64::INFINITY
        };
        (failing, line, dirs, offsets)
    };
    // Failing area to the tolerance, then the parting line; the sort is stable.
    let rank = |two: &mut Vec<TwoParts>| {
        two.sort_by(|a, b| {
            let fa = (a.0 / tiny).floor();
            let fb = (b.0 / tiny).floor();
            fa.total_cmp(&fb).then(a.1.total_cmp(&b.1))
        })
    };
    // Pairs that release sort before every pair that does not (finite
    // parting line, failing area under the tolerance), so when one does,
    // those whose bound rules release out need no sweep: the first of the
    // rest, in the same order, is the first of all.
    let may_release: Vec<bool> =
        tried.par_iter().map(|&(_, i, j)| pair_bound(&samples, &candidates, i, j) <= tiny).collect();
    let mut swept: Vec<Option<TwoParts>> =
        tried.par_iter().zip(&may_release).map(|(pair, &may)| may.then(|| two_parts(pair))).collect();
    let mut two: Vec<TwoParts> = swept.iter().flatten().cloned().collect();
    rank(&mut two);
    if two.first().is_some_and(|t| t.0 <= tiny) {
        let (failing, _, dirs, offsets) = &two[0];
        return finish(dirs, offsets, *failing);
    }
    // None releases: the other pairs swept too, all in their order, best first.
    swept.par_iter_mut().zip(tried).filter(|(t, _)| t.is_none()).for_each(|(t, pair)| *t = Some(two_parts(pair)));
    let mut two: Vec<TwoParts> = swept.into_iter().flatten().collect();
    rank(&mut two);
    // More parts, from each of the best few pairs: keep the one that
    // releases with the fewest parts, else the least failing area.
    let mut best: Option<(f64, Vec<usize>, Vec<f64>)> = None;
    for (failing, _, dirs, offsets) in two.into_iter().take(GREEDY_STARTS) {
        let grown = grow(&samples, &candidates, dirs, offsets, failing, params.max_parts, tiny);
        let better = best.as_ref().is_none_or(|(f, d, _)| {
            let (released, best_released) = (grown.0 <= tiny, *f <= tiny);
            match (released, best_released) {
                (true, false) => true,
                (false, true) => false,
                (true, true) => grown.1.len() < d.len(),
                (false, false) => grown.0 < f - tiny,
            }
        });
        if better {
            best = Some(grown);
        }
    }
    let (failing, dirs, offsets) = best.expect("one start at least");
    finish(&dirs, &offsets, failing)
}

/// A lower bound on the failing area [`sweep`] finds for the two cells of
/// directions `i` (offset 0) and `j`, in linear time: what neither takes,
/// and where the samples only `j` takes do not all lie beyond those only
/// `i` takes along dⱼ − dᵢ, the lighter of the two extreme ones (a plane
/// that keeps one on its side loses the other).
fn pair_bound(samples: &Samples, candidates: &[DVec3], i: usize, j: usize) -> f64 {
    let along = candidates[j] - candidates[i];
    let mut neither = 0.0;
    // The lowest sample only j takes and the highest only i takes: (β, weight).
    let mut low_j = (f64::INFINITY, 0.0);
    let mut high_i = (f64::NEG_INFINITY, 0.0);
    for ((p, w), mask) in samples.points.iter().zip(&samples.weights).zip(&samples.masks) {
        match (mask & bit(i) != 0, mask & bit(j) != 0) {
            (false, false) => neither += w,
            (false, true) => {
                let beta = along.dot(*p);
                if beta < low_j.0 {
                    low_j = (beta, *w);
                }
            }
            (true, false) => {
                let beta = along.dot(*p);
                if beta > high_i.0 {
                    high_i = (beta, *w);
                }
            }
            (true, true) => {}
        }
    }
    if low_j.0 <= high_i.0 {
        neither + low_j.1.min(high_i.1)
    } else {
        neither
    }
}

/// A two-part parting tried: failing area, parting line, directions and
/// offsets.
type TwoParts = (f64, f64, Vec<usize>, Vec<f64>);

/// Pairs the search for more parts starts from.
const GREEDY_STARTS: usize = 4;

/// Parts added to `dirs` one at a time (the candidate whose cell, its
/// offset swept, leaves the least failing area), every offset swept again
/// after each, until nothing fails, nothing helps or `max_parts`.
fn grow(
    samples: &Samples,
    candidates: &[DVec3],
    mut dirs: Vec<usize>,
    mut offsets: Vec<f64>,
    mut failing: f64,
    max_parts: usize,
    tiny: f64,
) -> (f64, Vec<usize>, Vec<f64>) {
    let total = samples.total();
    while failing > tiny && dirs.len() < max_parts {
        let bounds = new_cell_bounds(samples, &dirs, candidates, &offsets);
        // Candidates in index order, the first that beats the best so far
        // by more than `tiny` taking its place; one whose bound cannot beat
        // the best when its chunk starts is not swept (the best only falls).
        let margin = 1e-10 * total;
        let order: Vec<usize> = (0..candidates.len()).filter(|k| !dirs.contains(k)).collect();
        let mut add: Option<(f64, usize, f64)> = None;
        for chunk in order.chunks(GROW_CHUNK) {
            let beat = add.map(|(best, _, _)| best - tiny);
            let tries: Vec<(f64, usize, f64)> = chunk
                .par_iter()
                .filter(|&&k| beat.is_none_or(|b| bounds[k] - margin < b))
                .map(|&k| {
                    let mut d = dirs.clone();
                    d.push(k);
                    let mut o = offsets.clone();
                    o.push(f64::INFINITY);
                    let (b, f) = sweep(samples, &d, candidates, &o, d.len() - 1);
                    (f, k, b)
                })
                .collect();
            for t in tries {
                if add.is_none_or(|(best, _, _)| t.0 < best - tiny) {
                    add = Some(t);
                }
            }
        }
        let Some((f, k, b)) = add else { break };
        if f >= failing - tiny {
            break;
        }
        dirs.push(k);
        offsets.push(b);
        failing = f;
        for _ in 0..3 {
            for idx in 0..dirs.len() {
                let (b, f) = sweep(samples, &dirs, candidates, &offsets, idx);
                if f < failing - tiny {
                    offsets[idx] = b;
                    failing = f;
                }
            }
        }
    }
    (failing, dirs, offsets)
}

/// Candidates swept together in [`grow`]: between chunks the best so far
/// prunes the rest.
const GROW_CHUNK: usize = 8;

/// For each candidate k, a lower bound on the failing area once a new cell
/// of k joins `dirs` (their offsets fixed), whatever its offset: what fails
/// in the other cells, less what k could take of it.
fn new_cell_bounds(samples: &Samples, dirs: &[usize], candidates: &[DVec3], offsets: &[f64]) -> Vec<f64> {
    let directions: Vec<DVec3> = dirs.iter().map(|&k| candidates[k]).collect();
    let mut failing = 0.0;
    let mut gain = vec![0.0; candidates.len()];
    for ((p, w), mask) in samples.points.iter().zip(&samples.weights).zip(&samples.masks) {
        if mask & bit(dirs[cell_of(*p, &directions, offsets)]) != 0 {
            continue;
        }
        failing += w;
        for (k, g) in gain.iter_mut().enumerate() {
            if mask & bit(k) != 0 {
                *g += w;
            }
        }
    }
    gain.into_iter().map(|g| failing - g).collect()
}

fn covered(samples: &Samples, bits: Mask) -> f64 {
    samples.masks.iter().zip(&samples.weights).filter(|(m, _)| *m & bits != 0).map(|(_, w)| w).sum()
}

/// The samples' masks with their summed weights, in first-seen order.
fn distinct_masks(samples: &Samples) -> Vec<(Mask, f64)> {
    let mut index = std::collections::HashMap::new();
    let mut out: Vec<(Mask, f64)> = Vec::new();
    for (m, w) in samples.masks.iter().zip(&samples.weights) {
        let i = *index.entry(*m).or_insert_with(|| {
            out.push((*m, 0.0));
            out.len() - 1
        });
        out[i].1 += w;
    }
    out
}

/// The cells that hold samples, as directions and offsets.
fn occupied(samples: &Samples, dirs: &[usize], candidates: &[DVec3], offsets: &[f64]) -> (Vec<DVec3>, Vec<f64>) {
    let directions: Vec<DVec3> = dirs.iter().map(|&k| candidates[k]).collect();
    let mut held = vec![false; dirs.len()];
    for p in &samples.points {
        held[cell_of(*p, &directions, offsets)] = true;
    }
    let keep: Vec<usize> = (0..dirs.len()).filter(|&i| held[i]).collect();
    (keep.iter().map(|&i| directions[i]).collect(), keep.iter().map(|&i| offsets[i]).collect())
}

/// The offset of cell `idx` that leaves the least failing area, the other
/// cells fixed, and that area. A sample is in `idx`'s cell while the
/// offset is at most β = d·p − max over the others; the failing area is
/// piecewise constant between the samples' β, swept from an empty cell
/// (offset +∞) down. The widest interval of the least area wins; its
/// middle is returned (+∞ when the cell is best empty).
fn sweep(samples: &Samples, dirs: &[usize], candidates: &[DVec3], offsets: &[f64], idx: usize) -> (f64, f64) {
    let own = candidates[dirs[idx]];
    let mut base = 0.0;
    // (β, weight change), in sample order.
    let mut events: Vec<(f64, f64)> = Vec::with_capacity(samples.points.len());
    for ((p, w), mask) in samples.points.iter().zip(&samples.weights).zip(&samples.masks) {
        let mut other = None;
        let mut top = f64::NEG_INFINITY;
        for (m, &k) in dirs.iter().enumerate() {
            if m != idx {
                let f = candidates[k].dot(*p) - offsets[m];
                if other.is_none() || f > top {
                    top = f;
                    other = Some(k);
                }
            }
        }
        let fails_other = other.is_none_or(|k| mask & bit(k) == 0);
        let fails_own = mask & bit(dirs[idx]) == 0;
        if fails_other {
            base += w;
        }
        if fails_own != fails_other {
            events.push((own.dot(*p) - top, if fails_own { *w } else { -*w }));
        }
    }
    // β descending, equal β in sample order, so the sums below run alike
    // whatever sort is used; sorted as integer keys (comparing floats was
    // most of the parting's time).
    let mut order: Vec<(u64, u32)> = events.iter().enumerate().map(|(i, e)| (descending_key(e.0), i as u32)).collect();
    order.sort_unstable();
    let events: Vec<(f64, f64)> = order.iter().map(|&(_, i)| events[i as usize]).collect();
    let mut area = base;
    // (area, interval below, interval above)
    let mut best = (base, events.first().map_or(f64::NEG_INFINITY, |e| e.0), f64::INFINITY);
    let tiny = 1e-12 * base.abs().max(samples.total()).max(1e-18);
    let mut i = 0;
    while i < events.len() {
        let at = events[i].0;
        while i < events.len() && events[i].0 == at {
            area += events[i].1;
            i += 1;
        }
        let below = events.get(i).map_or(f64::NEG_INFINITY, |e| e.0);
        let wider = (at - below) > (best.2 - best.1);
        if area < best.0 - tiny || (area <= best.0 + tiny && wider) {
            best = (area, below, at);
        }
    }
    let (area, lo, hi) = best;
    let b = match (lo.is_finite(), hi.is_finite()) {
        (_, false) => f64::INFINITY,
        (false, true) => hi - 1.0 - hi.abs(),
        (true, true) => 0.5 * (lo + hi),
    };
    (b, area.max(0.0))
}

/// An integer that orders as `x` does under `f64::total_cmp`, reversed.
fn descending_key(x: f64) -> u64 {
    let bits = x.to_bits();
    let ascending = if bits >> 63 == 1 { !bits } else { bits | 1 << 63 };
    !ascending
}

/// Length of the cells' boundaries on `module`'s faces below `top_z`.
fn parting_line(module: &Mesh, top_z: f64, directions: &[DVec3], offsets: &[f64]) -> f64 {
    let k = directions.len();
    let f = |i: usize, p: DVec3| directions[i].dot(p) - offsets[i];
    let mut length = 0.0;
    for t in 0..module.triangles.len() {
        let c = module.corners(t);
        for i in 0..k {
            for j in i + 1..k {
                let s = c.map(|p| f(i, p) - f(j, p));
                let mut ends = Vec::with_capacity(2);
                for e in 0..3 {
                    let (a, b) = (e, (e + 1) % 3);
                    if (s[a] > 0.0) != (s[b] > 0.0) {
                        let u = s[a] / (s[a] - s[b]);
                        ends.push(c[a] + (c[b] - c[a]) * u);
                    }
                }
                if ends.len() != 2 {
                    continue;
                }
                // The part of the segment where i and j lead the others and that is below the top.
                let (p, q) = (ends[0], ends[1]);
                let (mut lo, mut hi) = (0.0f64, 1.0f64);
                let mut clip = |gp: f64, gq: f64| {
                    // Keep g(u) = gp + (gq − gp) u ≥ 0.
                    if gp < 0.0 && gq < 0.0 {
                        hi = -1.0;
                    } else if gp < 0.0 {
                        lo = lo.max(gp / (gp - gq));
                    } else if gq < 0.0 {
                        hi = hi.min(gp / (gp - gq));
                    }
                };
                for m in (0..k).filter(|&m| m != i && m != j) {
                    clip(f(i, p) - f(m, p), f(i, q) - f(m, q));
                }
                clip(top_z - p.z, top_z - q.z);
                if hi > lo {
                    length += (hi - lo) * p.distance(q);
                }
            }
        }
    }
    length
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parts_mode_reads_auto_or_one_and_refuses_other_counts() {
        #[derive(Deserialize)]
        struct T {
            parts: PartsMode,
        }
        assert_eq!(toml::from_str::<T>("parts = \"auto\"").unwrap().parts, PartsMode::Auto);
        assert_eq!(toml::from_str::<T>("parts = 1").unwrap().parts, PartsMode::One);
        let e = toml::from_str::<T>("parts = 3").err().unwrap().to_string();
        assert!(e.contains("max_parts"), "{e}");
    }

    #[test]
    fn descending_keys_order_as_total_cmp_reversed() {
        let xs = [f64::NEG_INFINITY, -3.5, -1e-300, -0.0, 0.0, 1e-300, 2.0, 7.25e10, f64::INFINITY];
        for a in xs {
            for b in xs {
                assert_eq!(descending_key(a).cmp(&descending_key(b)), b.total_cmp(&a), "{a} {b}");
            }
        }
    }

    #[test]
    fn the_pair_bound_never_exceeds_what_the_sweep_finds() {
        // Random samples, masks and weights (a fixed LCG): the bound that
        // spares a pair its sweep must be a bound, and tight where a plane
        // separates the two cells' samples.
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let candidates: Vec<DVec3> = super::super::orient::fibonacci_sphere(6);
        let mut tight = 0;
        for round in 0..200 {
            let n = 5 + round % 40;
            let mut samples = Samples { points: Vec::new(), weights: Vec::new(), masks: Vec::new() };
            for _ in 0..n {
                let p = DVec3::new(next(), next(), next()) - 0.5;
                samples.points.push(p);
                samples.weights.push(0.1 + next());
                // Separable when direction 0 takes the samples on one side of a plane and 1 the rest.
                let mask: Mask = if round % 2 == 0 {
                    if (candidates[1] - candidates[0]).dot(p) > 0.05 {
                        bit(1)
                    } else {
                        bit(0)
                    }
                } else {
                    (next() * 4.0) as Mask
                };
                samples.masks.push(mask);
            }
            let bound = pair_bound(&samples, &candidates, 0, 1);
            let (_, failing) = sweep(&samples, &[0, 1], &candidates, &[0.0, f64::INFINITY], 1);
            assert!(bound <= failing + 1e-12, "round {round}: bound {bound} > sweep {failing}");
            if round % 2 == 0 {
                assert!(failing <= 1e-12, "round {round}: a separable pair fails {failing}");
                tight += 1;
            }
        }
        assert_eq!(tight, 100);
    }

    #[test]
    fn a_sphere_parts_in_two_halves_at_a_great_circle() {
        // Equator 1 m up: two parts drawing apart, split by a plane through
        // the centre (a widest section, whichever way it runs).
        let sphere = crate::foundation::shapes::star_body(24, 48, |_, _| DVec3::ONE).map_positions(|p| p + DVec3::Z);
        let parting = choose_parting(&sphere, 10.0, &FormworkParams::default());
        assert_eq!(parting.directions.len(), 2, "{parting:?}");
        assert!(parting.releases(), "{parting:?}");
        assert!(parting.directions[0].dot(parting.directions[1]) < -0.999, "{parting:?}");
        let (n, c) = parting.boundary(0, 1);
        assert!((n.dot(DVec3::Z) - c).abs() < 0.05, "{n} {c}");
        assert!((parting.parting_line_m - std::f64::consts::TAU).abs() < 0.1, "{}", parting.parting_line_m);
    }
}
