//! Planar and smooth joints: one surface per pair of neighbouring
//! clusters, the cells next to each joint handed across to the side of its
//! surface they lie on, and the cutter vertices of each joint moved onto
//! its surface.
//!
//! **Input → output:** labelled coarse cells → [`JointSurfaces`] (per pair
//! of clusters sharing faces inside the material, a plane fitted to those
//! faces, or where no plane comes within [`PLANAR_DEVIATION`] of them a
//! smooth height field over it, a quadric; where neither fits, the joint
//! stays on the lattice; the planes of joints that meet at a junction then
//! moved onto a power diagram's, so that they share its lines and points)
//! → the same cells, those on the wrong side of
//! their joint's surface relabelled, so that each joint's lattice faces
//! form a staircase every face of which looks to the same side of the
//! surface → in `cutter`, every vertex of a joint's faces moved along the
//! joint's normal onto its surface ([`Placement`]), a vertex on several
//! joints onto the least-squares point of their surfaces.
//!
//! Moving along one direction keeps every staircase triangle's orientation
//! seen from that direction, so the moved triangles do not fold; a vertex
//! whose move would still fold a triangle of some cutter (where the label
//! repair or a fragment pass broke the staircase, or next to a junction)
//! falls back, and the joint reports how many did. A moved vertex moves in
//! every cutter that has it, so without a joint gap neighbouring cutters
//! still meet on identical triangles and the modules partition the element
//! exactly. The element's surface is never moved: cutters only decide to
//! which side of a joint the material goes.

use super::labels::{DenseLabels, LabelledCells, NONE};
use crate::foundation::union_find::UnionFind;
use glam::{DMat3, DMat4, DVec3, DVec4, IVec3};
use rayon::prelude::*;
use rustc_hash::FxHashSet as HashSet;
use std::collections::{BTreeMap, VecDeque};

/// Tangent-plane steps toward the nearest point of a curved surface (its
/// curvature over a voxel is small: each step gains orders of magnitude).
const NEAREST_ITERATIONS: usize = 4;

/// Steps (face neighbours) from a joint within which cells change sides.
pub const REACH: u32 = 4;

/// Largest distance of a joint's voxel faces from its fitted plane, in
/// voxels, for the joint to be planar.
pub const PLANAR_DEVIATION: f64 = 1.5;

/// Largest distance of a joint's voxel faces from its fitted height field,
/// in voxels, for the joint to be smooth (within [`REACH`], so the
/// relabelling can straighten the staircase); beyond, it stays on the
/// lattice.
pub const SMOOTH_DEVIATION: f64 = 3.0;

/// The shape a joint was given.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointMode {
    /// One plane.
    Planar,
    /// A smooth height field over a plane (no plane came close enough).
    Smooth,
    /// Voxel faces (no surface came close enough).
    Lattice,
}

impl JointMode {
    /// The mode's name in reports.
    pub fn name(self) -> &'static str {
        match self {
            JointMode::Planar => "planar",
            JointMode::Smooth => "smooth",
            JointMode::Lattice => "lattice",
        }
    }
}

/// A joint's surface in index space: the height `w = h(u, v)` over the
/// plane through `origin` normal to `normal`; the lower cluster's side is
/// below it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointSurface {
    /// The mean of the faces it was fitted to (projected onto the plane
    /// where the planes were made to meet).
    pub origin: DVec3,
    /// Unit normal, from the lower cluster id toward the higher.
    pub normal: DVec3,
    /// In-plane axes (`u × v = normal`).
    pub u: DVec3,
    /// See `u`.
    pub v: DVec3,
    /// `h(u, v) = c₀u² + c₁uv + c₂v² + c₃u + c₄v + c₅` (all zero when planar).
    pub height: [f64; 6],
    /// Material faces it was fitted to.
    pub faces: usize,
    /// Planar or smooth.
    pub mode: JointMode,
    /// Largest distance of those faces from it, voxels.
    pub deviation: f64,
}

impl JointSurface {
    /// The plane `normal · x = offset`.
    pub fn plane(normal: DVec3, offset: f64, faces: usize) -> Self {
        let (u, v) = normal.any_orthonormal_pair();
        JointSurface {
            origin: normal * offset,
            normal,
            u,
            v,
            height: [0.0; 6],
            faces,
            mode: JointMode::Planar,
            deviation: 0.0,
        }
    }

    fn local(&self, x: DVec3) -> DVec3 {
        let d = x - self.origin;
        DVec3::new(d.dot(self.u), d.dot(self.v), d.dot(self.normal))
    }

    fn h(&self, u: f64, v: f64) -> f64 {
        let c = &self.height;
        c[0] * u * u + c[1] * u * v + c[2] * v * v + c[3] * u + c[4] * v + c[5]
    }

    /// Unit normal of the surface above `(u, v)`.
    fn normal_at(&self, u: f64, v: f64) -> DVec3 {
        let c = &self.height;
        let (hu, hv) = (2.0 * c[0] * u + c[1] * v + c[3], c[1] * u + 2.0 * c[2] * v + c[4]);
        (self.normal - hu * self.u - hv * self.v).normalize()
    }

    /// Height of index-space point `x` above the surface, along the normal
    /// (positive: the higher cluster's side).
    pub fn distance(&self, x: DVec3) -> f64 {
        let l = self.local(x);
        l.z - self.h(l.x, l.y)
    }

    /// The point of the surface nearest `x` (for a plane, along the
    /// normal; for a curved surface found from there by projecting onto
    /// the tangent plane and back), then `shift` along the surface's
    /// normal there (a joint gap's set-back).
    pub fn project(&self, x: DVec3, shift: f64) -> DVec3 {
        let vertical = |x: DVec3| {
            let l = self.local(x);
            x + (self.h(l.x, l.y) - l.z) * self.normal
        };
        let mut on = vertical(x);
        if self.mode != JointMode::Planar {
            for _ in 0..NEAREST_ITERATIONS {
                let m = self.normal_near(on);
                on = vertical(x - m.dot(x - on) * m);
            }
        }
        if shift == 0.0 {
            on
        } else {
            on + shift * self.normal_near(on)
        }
    }

    /// Unit normal of the surface above or below `x`.
    pub fn normal_near(&self, x: DVec3) -> DVec3 {
        let l = self.local(x);
        self.normal_at(l.x, l.y)
    }

    /// The tangent plane `(m, m · q)` at `x`'s projection `q`.
    fn tangent(&self, x: DVec3, shift: f64) -> (DVec3, f64) {
        let q = self.project(x, shift);
        let m = self.normal_near(q);
        (m, m.dot(q))
    }
}

/// The surfaces of an element's joints, by pair of cluster ids (lower
/// first), and the joints that have none.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct JointSurfaces {
    /// One surface per planar or smooth joint.
    pub surfaces: BTreeMap<(i32, i32), JointSurface>,
    /// Joints left on the lattice, with how far their faces lie from the
    /// best height field (voxels; infinite where none could be fitted).
    pub lattice: BTreeMap<(i32, i32), f64>,
}

const AXES: [IVec3; 3] = [IVec3::X, IVec3::Y, IVec3::Z];

fn is_cluster(l: i32) -> bool {
    l >= 0 && l != NONE
}

/// Peak bytes of a planar cut of `cells`: the dense box of labels (about
/// 25 B a cell) and per labelled cell its share of the joints' searches,
/// the cutter faces and the vertex placements (about 400 B).
pub fn memory_estimate(cells: &LabelledCells) -> f64 {
    let lo = cells.coords.iter().fold(IVec3::MAX, |a, &c| a.min(c));
    let hi = cells.coords.iter().fold(IVec3::MIN, |a, &c| a.max(c));
    let dense = if cells.coords.is_empty() { 0.0 } else { (hi - lo + 3).as_dvec3().element_product() };
    25.0 * dense + 400.0 * cells.coords.len() as f64
}

/// Per pair of clusters (lower id first) sharing faces between two
/// material voxels, those faces' centres and their summed oriented normals
/// (from the lower id toward the higher), index space. `material`: the
/// first cells that are voxels.
pub(super) fn joint_faces(cells: &LabelledCells, material: usize) -> BTreeMap<(i32, i32), (Vec<DVec3>, DVec3)> {
    let dense = DenseLabels::new(cells, 1);
    let mut faces: BTreeMap<(i32, i32), (Vec<DVec3>, DVec3)> = BTreeMap::new();
    for (c, &l) in cells.coords[..material].iter().zip(&cells.labels) {
        if !is_cluster(l) {
            continue;
        }
        for e in AXES {
            let Some(j) = dense.slot(*c + e).filter(|&j| j < material) else { continue };
            let m = cells.labels[j];
            if m == l || !is_cluster(m) {
                continue;
            }
            let normal = if l < m { e.as_dvec3() } else { -e.as_dvec3() };
            let f = faces.entry((l.min(m), l.max(m))).or_default();
            f.0.push(c.as_dvec3() + e.as_dvec3() * 0.5);
            f.1 += normal;
        }
    }
    faces
}

/// The surface of every joint: the plane through the mean of its faces
/// between two material voxels, normal to their summed oriented normals
/// (the joint's area vector, which for a staircase is the area-weighted
/// normal of the surface it steps along); where some face lies more than
/// [`PLANAR_DEVIATION`] from it, the least-squares quadric height field
/// over it, if that comes within [`SMOOTH_DEVIATION`] of every face;
/// then the planes of joints that meet made to meet consistently
/// ([`make_planes_meet`]). `material`: the first cells that are voxels.
pub fn fit_surfaces(cells: &LabelledCells, material: usize) -> JointSurfaces {
    let faces = joint_faces(cells, material);
    let fitted: Vec<((i32, i32), Result<JointSurface, f64>)> =
        faces.par_iter().map(|(&pair, (centres, area))| (pair, fit(centres, *area))).collect();
    let mut out = JointSurfaces::default();
    for (pair, fit) in fitted {
        match fit {
            Ok(surface) => {
                out.surfaces.insert(pair, surface);
            }
            Err(deviation) => {
                out.lattice.insert(pair, deviation);
            }
        }
    }
    let centres: BTreeMap<(i32, i32), &[DVec3]> = faces.iter().map(|(&p, (c, _))| (p, c.as_slice())).collect();
    make_planes_meet(&mut out, &centres);
    out
}

/// Weight of a change of a planar joint's normal against its faces'
/// displacements in [`make_planes_meet`] (per face, voxels²): it fixes the
/// scale of each cluster's affine function.
const NORMAL_PRIOR: f64 = 1.0;

/// Replaces the planar joints' planes by the nearest ones that meet
/// consistently: the planes where two of per-cluster affine functions
/// `f_c(x) = a_c · x + b_c` are equal (a power diagram's), so that the
/// joints of three clusters share a line and of four a point, and a
/// junction vertex can lie on all its planes.
///
/// Only joints that meet need to: those of three clusters that are each
/// other's neighbours (a junction), joined into groups through the
/// junctions they share, each group with its own functions. A joint on no
/// junction keeps its own plane, and a ring of clusters around a hole is
/// not bent into one. Per group, least squares over its joints of how far
/// the new plane lies from the joint's own at its faces, and of its
/// normal's change ([`NORMAL_PRIOR`]); a joint whose faces then lie more
/// than [`PLANAR_DEVIATION`] from its plane keeps its own, and the rest
/// are solved again without it.
fn make_planes_meet(surfaces: &mut JointSurfaces, centres: &BTreeMap<(i32, i32), &[DVec3]>) {
    let planar: Vec<(i32, i32)> =
        surfaces.surfaces.iter().filter(|(_, s)| s.mode == JointMode::Planar).map(|(&p, _)| p).collect();
    let index: BTreeMap<(i32, i32), u32> = planar.iter().enumerate().map(|(k, &p)| (p, k as u32)).collect();
    let mut neighbours: BTreeMap<i32, Vec<i32>> = BTreeMap::new();
    for &(a, b) in &planar {
        neighbours.entry(a).or_default().push(b);
        neighbours.entry(b).or_default().push(a);
    }
    // Joints of one junction in one group; junctions are triangles of the
    // planar joints' graph.
    let mut groups = UnionFind::new(planar.len());
    let mut on_junction = vec![false; planar.len()];
    for &(a, b) in &planar {
        for &c in neighbours[&b].iter().filter(|&&c| c > b) {
            if let (Some(&ac), Some(&bc)) = (index.get(&(a, c)), index.get(&(b, c))) {
                let ab = index[&(a, b)];
                groups.union(ab, ac);
                groups.union(ab, bc);
                for k in [ab, ac, bc] {
                    on_junction[k as usize] = true;
                }
            }
        }
    }
    let mut members: BTreeMap<u32, Vec<(i32, i32)>> = BTreeMap::new();
    for (k, &p) in planar.iter().enumerate().filter(|(k, _)| on_junction[*k]) {
        members.entry(groups.find(k as u32)).or_default().push(p);
    }
    for mut joints in members.into_values() {
        // Each pass drops the joints the planes took too far from their
        // faces, which only removes cycles.
        while !joints.is_empty() {
            let planes = meeting_planes(surfaces, centres, &joints);
            let before = joints.len();
            joints.retain(|p| planes[p].deviation <= PLANAR_DEVIATION);
            if joints.len() == before {
                for (p, plane) in planes {
                    *surfaces.surfaces.get_mut(&p).unwrap() = plane;
                }
                break;
            }
        }
    }
}

/// The planes of `joints` (planar, pairs of `surfaces`) where per-cluster
/// affine functions fitted to them by least squares are equal (see
/// [`make_planes_meet`]), each with the deviation of its faces; a joint
/// the solve leaves without a normal toward its higher cluster keeps its
/// own plane.
fn meeting_planes(
    surfaces: &JointSurfaces,
    centres: &BTreeMap<(i32, i32), &[DVec3]>,
    joints: &[(i32, i32)],
) -> BTreeMap<(i32, i32), JointSurface> {
    let functions = fit_affine(&surfaces.surfaces, centres, joints);
    joints
        .iter()
        .map(|p| {
            let own = &surfaces.surfaces[p];
            (*p, functions.plane(*p, own, centres[p]).unwrap_or(*own))
        })
        .collect()
}

/// Per-cluster affine functions `f_c(x) = a_c · (x − centre) + b_c`
/// (index space), the planes where two are equal being a power diagram's.
#[derive(Debug, Clone)]
pub(super) struct AffineFunctions {
    /// Position of each cluster's coefficients.
    pub index: BTreeMap<i32, usize>,
    /// `(a_c, b_c)` per cluster, in `index` order.
    pub coefficients: Vec<DVec4>,
    /// The point the functions are taken about.
    pub centre: DVec3,
}

impl AffineFunctions {
    /// `f_c(x)` (`c` must be one of the clusters).
    pub fn value(&self, c: i32, x: DVec3) -> f64 {
        let k = self.coefficients[self.index[&c]];
        k.truncate().dot(x - self.centre) + k.w
    }

    /// `(a, b)_high − (a, b)_low`: the joint of `pair` is where it is zero.
    pub fn difference(&self, (lo, hi): (i32, i32)) -> DVec4 {
        self.coefficients[self.index[&hi]] - self.coefficients[self.index[&lo]]
    }

    /// A point of the plane of `pair` and its unit normal (toward the
    /// higher cluster); `None` where the two functions have one slope.
    pub fn plane_of(&self, pair: (i32, i32)) -> Option<(DVec3, DVec3)> {
        // g · (x − centre) + h = 0.
        let z = self.difference(pair);
        let g = z.truncate();
        (g.length() > 1e-9).then(|| (self.centre - g * (z.w / g.length_squared()), g.normalize()))
    }

    /// The plane of `pair`, its origin the nearest point to `own`'s, with
    /// the deviation of `faces` from it; `None` when the functions leave
    /// it without a normal toward the higher cluster of `own`.
    pub fn plane(&self, pair: (i32, i32), own: &JointSurface, faces: &[DVec3]) -> Option<JointSurface> {
        let (point, normal) = self.plane_of(pair).filter(|(_, n)| n.dot(own.normal) > 0.0)?;
        let offset = normal.dot(point);
        let mut plane = JointSurface::plane(normal, offset, own.faces);
        plane.origin = own.origin - normal * (normal.dot(own.origin) - offset);
        plane.deviation = faces.iter().fold(0.0f64, |m, &c| m.max(plane.distance(c).abs()));
        Some(plane)
    }
}

/// Per-cluster affine functions fitted to the planes of `joints` (pairs of
/// `planes`, whose faces are `centres`): least squares of how far each
/// joint's new plane lies from its own at its faces, and of its normal's
/// change ([`NORMAL_PRIOR`]), at unit scale.
pub(super) fn fit_affine(
    planes: &BTreeMap<(i32, i32), JointSurface>,
    centres: &BTreeMap<(i32, i32), &[DVec3]>,
    joints: &[(i32, i32)],
) -> AffineFunctions {
    let mut index: BTreeMap<i32, usize> = BTreeMap::new();
    for &(a, b) in joints {
        for c in [a, b] {
            let next = index.len();
            index.entry(c).or_insert(next);
        }
    }
    // Coordinates about the faces' mean keep the normal equations well
    // conditioned.
    let count = joints.iter().map(|p| centres[p].len()).sum::<usize>() as f64;
    let centre = joints.iter().flat_map(|p| centres[p].iter()).sum::<DVec3>() / count;
    // Per joint, over z = (a, b)_high − (a, b)_low and its own plane z₀ =
    // (n, −n · (origin − centre)): (z − z₀)ᵀ Q (z − z₀) with
    // Q = α F P + Σ [y;1][y;1]ᵀ (F faces at y = x − centre, P the first
    // three coordinates).
    let edges: Vec<(usize, usize, DMat4, DVec4)> = joints
        .iter()
        .map(|p| {
            let s = &planes[p];
            let mut q = DMat4::ZERO;
            for x in centres[p] {
                let y = (*x - centre).extend(1.0);
                q += DMat4::from_cols(y * y.x, y * y.y, y * y.z, y * y.w);
            }
            let prior = NORMAL_PRIOR * centres[p].len() as f64;
            q += DMat4::from_diagonal(DVec4::new(prior, prior, prior, 0.0));
            (index[&p.0], index[&p.1], q, s.normal.extend(-s.normal.dot(s.origin - centre)))
        })
        .collect();
    // A x = Σ Dᵀ Q D x (+ a small ridge that fixes each cluster's common
    // constant), b = Σ Dᵀ Q z₀.
    let unknowns = 4 * index.len();
    let at = |x: &[f64], k: usize| DVec4::from_slice(&x[4 * k..4 * k + 4]);
    let apply = |x: &[f64], out: &mut [f64]| {
        out.iter_mut().zip(x).for_each(|(o, v)| *o = RIDGE * v);
        for (lo, hi, q, _) in &edges {
            let qz = *q * (at(x, *hi) - at(x, *lo));
            for k in 0..4 {
                out[4 * hi + k] += qz[k];
                out[4 * lo + k] -= qz[k];
            }
        }
    };
    // Unit scales: the planes of a junction meet where three unit-scale
    // differences allow (a T-junction, whose power diagram degenerates,
    // gets a compromise, or keeps its own planes if that moves one too far).
    let mut rhs = vec![0.0; unknowns];
    for (lo, hi, q, own) in &edges {
        let c = *q * *own;
        for k in 0..4 {
            rhs[4 * hi + k] += c[k];
            rhs[4 * lo + k] -= c[k];
        }
    }
    let x = conjugate_gradients(&apply, &rhs, MIN_CG_ITERATIONS.max(4 * unknowns));
    let coefficients = (0..index.len()).map(|k| at(&x, k)).collect();
    AffineFunctions { index, coefficients, centre }
}

/// Ridge of [`make_planes_meet`]'s normal equations: far below any joint's
/// weight, it only fixes what the joints leave free.
const RIDGE: f64 = 1e-9;

/// Iteration cap of its conjugate gradients for small systems (larger
/// ones get four per unknown).
const MIN_CG_ITERATIONS: usize = 200;

/// `A x = b` for a symmetric positive definite `A` given as a product,
/// from 0, until the residual is 1e-12 of `b` or after `iterations`.
fn conjugate_gradients(apply: &dyn Fn(&[f64], &mut [f64]), b: &[f64], iterations: usize) -> Vec<f64> {
    let dot = |u: &[f64], v: &[f64]| u.iter().zip(v).map(|(a, b)| a * b).sum::<f64>();
    let mut x = vec![0.0; b.len()];
    let mut r = b.to_vec();
    let mut p = r.clone();
    let mut ap = vec![0.0; b.len()];
    let (mut rr, stop) = (dot(&r, &r), dot(b, b) * 1e-24);
    for _ in 0..iterations {
        if rr <= stop {
            break;
        }
        apply(&p, &mut ap);
        let alpha = rr / dot(&p, &ap);
        x.iter_mut().zip(&p).for_each(|(x, p)| *x += alpha * p);
        r.iter_mut().zip(&ap).for_each(|(r, ap)| *r -= alpha * ap);
        let next = dot(&r, &r);
        p.iter_mut().zip(&r).for_each(|(p, r)| *p = r + next / rr * *p);
        rr = next;
    }
    x
}

/// A plane, else a quadric height field, through face centres with the
/// area vector `area`; the deviation of the best when neither fits.
pub(super) fn fit(centres: &[DVec3], area: DVec3) -> Result<JointSurface, f64> {
    if area.length() == 0.0 {
        return Err(f64::INFINITY);
    }
    let normal = area.normalize();
    let mean = centres.iter().sum::<DVec3>() / centres.len() as f64;
    let mut plane = JointSurface::plane(normal, normal.dot(mean), centres.len());
    plane.origin = mean;
    let local: Vec<DVec3> = centres.iter().map(|&c| plane.local(c)).collect();
    plane.deviation = local.iter().fold(0.0f64, |m, l| m.max(l.z.abs()));
    if plane.deviation <= PLANAR_DEVIATION {
        return Ok(plane);
    }
    let Some(height) = fit_quadric(&local) else { return Err(f64::INFINITY) };
    let mut smooth = JointSurface { height, mode: JointMode::Smooth, ..plane };
    smooth.deviation = local.iter().fold(0.0f64, |m, l| m.max((l.z - smooth.h(l.x, l.y)).abs()));
    if smooth.deviation <= SMOOTH_DEVIATION {
        Ok(smooth)
    } else {
        Err(smooth.deviation)
    }
}

/// Least-squares `w = c₀u² + c₁uv + c₂v² + c₃u + c₄v + c₅` through the
/// points `(u, v, w)`; `None` when they do not determine it.
fn fit_quadric(points: &[DVec3]) -> Option<[f64; 6]> {
    // In units of the points' spread, so the normal equations are well
    // conditioned whatever the joint's size.
    let s = points.iter().fold(1.0f64, |m, p| m.max(p.x.abs()).max(p.y.abs()));
    let basis = |p: &DVec3| {
        let (u, v) = (p.x / s, p.y / s);
        [u * u, u * v, v * v, u, v, 1.0]
    };
    let mut a = [[0.0; 7]; 6];
    for p in points {
        let b = basis(p);
        for i in 0..6 {
            for j in 0..6 {
                a[i][j] += b[i] * b[j];
            }
            a[i][6] += b[i] * p.z;
        }
    }
    // Gaussian elimination with partial pivoting.
    let scale = (0..6).map(|i| a[i][i]).fold(0.0f64, f64::max);
    for col in 0..6 {
        let pivot = (col..6).max_by(|&x, &y| a[x][col].abs().total_cmp(&a[y][col].abs()))?;
        if a[pivot][col].abs() <= 1e-9 * scale {
            return None;
        }
        a.swap(col, pivot);
        let pivot_row = a[col];
        for (row, r) in a.iter_mut().enumerate() {
            if row != col {
                let f = r[col] / pivot_row[col];
                for (x, p) in r.iter_mut().zip(pivot_row).skip(col) {
                    *x -= f * p;
                }
            }
        }
    }
    let c: [f64; 6] = std::array::from_fn(|i| a[i][6] / a[i][i]);
    // Back to index units.
    Some([c[0] / (s * s), c[1] / (s * s), c[2] / (s * s), c[3] / s, c[4] / s, c[5]])
}

/// Hands every cell within [`REACH`] face steps of a joint (through cells
/// of its two clusters) to the cluster on whose side of the joint's
/// surface its centre lies. Once the moves settle (within a few rounds, a cell that
/// several joints would move going to the one it lies farthest across,
/// ties to the lower id), every part of a cluster's material cut off from
/// its largest part goes back to the labels it had. `material`: the first
/// cells that are voxels. Returns how many cells changed.
pub fn relabel_by_surfaces(cells: &mut LabelledCells, surfaces: &JointSurfaces, material: usize) -> usize {
    let before = cells.labels.clone();
    for _round in 0..RELABEL_ROUNDS {
        if relabel_round(cells, surfaces) == 0 {
            break;
        }
    }
    restore_stranded(cells, &before, material);
    cells.labels.iter().zip(&before).filter(|(a, b)| a != b).count()
}

/// Rounds of [`relabel_round`]: a move can make a new interface between
/// two other clusters that a later round straightens.
const RELABEL_ROUNDS: usize = 3;

fn relabel_round(cells: &mut LabelledCells, surfaces: &JointSurfaces) -> usize {
    let dense = DenseLabels::new(cells, 1);
    let label = |c: IVec3| dense.at(c).map_or(NONE, |i| dense.label[i]);
    // Per joint, its cells that touch the other cluster (one scan).
    let mut seeds: BTreeMap<(i32, i32), Vec<usize>> = BTreeMap::new();
    for (s, (&c, &l)) in cells.coords.iter().zip(&cells.labels).enumerate() {
        if !is_cluster(l) {
            continue;
        }
        let mut pairs: Vec<(i32, i32)> = Vec::new();
        for e in AXES {
            for n in [c + e, c - e] {
                let m = label(n);
                let pair = (l.min(m), l.max(m));
                if is_cluster(m) && m != l && surfaces.surfaces.contains_key(&pair) && !pairs.contains(&pair) {
                    pairs.push(pair);
                }
            }
        }
        for pair in pairs {
            seeds.entry(pair).or_default().push(s);
        }
    }
    let moves: Vec<Vec<(usize, i32, f64)>> = seeds
        .par_iter()
        .map(|(&(a, b), seeds)| {
            let surface = &surfaces.surfaces[&(a, b)];
            // How far across its joint's surface a cell of `a` or `b` lies
            // (positive: on the other's side).
            let across = |s: usize| {
                let side = surface.distance(cells.coords[s].as_dvec3());
                match cells.labels[s] {
                    l if l == a => side,
                    l if l == b => -side,
                    _ => f64::NEG_INFINITY,
                }
            };
            let wrong = |s: usize| {
                let d = across(s);
                d > 0.0 || (d == 0.0 && cells.labels[s] == b)
            };
            let ours = |t: usize| cells.labels[t] == a || cells.labels[t] == b;
            let mut depth: BTreeMap<usize, u32> = seeds.iter().map(|&s| (s, 0)).collect();
            let mut queue: VecDeque<usize> = seeds.iter().copied().collect();
            while let Some(s) = queue.pop_front() {
                let d = depth[&s];
                if d == REACH {
                    continue;
                }
                for e in AXES {
                    for n in [cells.coords[s] + e, cells.coords[s] - e] {
                        let Some(t) = dense.slot(n) else { continue };
                        if ours(t) && !depth.contains_key(&t) {
                            depth.insert(t, d + 1);
                            queue.push_back(t);
                        }
                    }
                }
            }
            depth.retain(|&s, _| wrong(s));
            depth.keys().map(|&s| (s, if cells.labels[s] == a { b } else { a }, across(s))).collect()
        })
        .collect();
    let mut best: BTreeMap<usize, (f64, i32)> = BTreeMap::new();
    for (s, target, margin) in moves.into_iter().flatten() {
        let e = best.entry(s).or_insert((margin, target));
        if margin > e.0 || (margin == e.0 && target < e.1) {
            *e = (margin, target);
        }
    }
    for (&s, &(_, target)) in &best {
        cells.labels[s] = target;
    }
    best.len()
}

/// Gives every face-connected part of a cluster's material (the first
/// `material` cells) other than its largest the labels its cells had in
/// `before`, where they differ.
fn restore_stranded(cells: &mut LabelledCells, before: &[i32], material: usize) {
    let dense = DenseLabels::new(cells, 1);
    let mut parts = UnionFind::new(material);
    for (s, (&c, &l)) in cells.coords[..material].iter().zip(&cells.labels).enumerate() {
        if !is_cluster(l) {
            continue;
        }
        for e in AXES {
            if let Some(t) = dense.slot(c + e).filter(|&t| t < material && cells.labels[t] == l) {
                parts.union(s as u32, t as u32);
            }
        }
    }
    let mut size: BTreeMap<u32, usize> = BTreeMap::new();
    for s in 0..material {
        *size.entry(parts.find(s as u32)).or_default() += 1;
    }
    // The largest part of each cluster (ties: the lower root).
    let mut largest: BTreeMap<i32, (usize, u32)> = BTreeMap::new();
    for (s, &l) in cells.labels[..material].iter().enumerate() {
        let root = parts.find(s as u32);
        let e = largest.entry(l).or_insert((size[&root], root));
        if size[&root] > e.0 || (size[&root] == e.0 && root < e.1) {
            *e = (size[&root], root);
        }
    }
    for (s, &was) in before[..material].iter().enumerate() {
        let l = cells.labels[s];
        if is_cluster(l) && parts.find(s as u32) != largest[&l].1 {
            cells.labels[s] = was;
        }
    }
}

/// Where the cutter vertices of planar and smooth joints go.
pub struct Placement<'a> {
    /// The joints' surfaces.
    pub surfaces: &'a JointSurfaces,
    /// Joint gap in index units: each cluster's cutter is set back by half
    /// of it from each of its joints' surfaces.
    pub gap: f64,
    /// Which moves, beyond those folding a joint face, fall back.
    pub checks: PlacementChecks<'a>,
}

/// How strictly a planar cut is placed ([`PlacementChecks`] without its
/// cells).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CheckLevel {
    /// No vertex placed: the modules are the element's intersections with
    /// the cells of one power diagram (see `power`).
    Diagram,
    /// [`PlacementChecks::Joints`].
    Joints,
    /// [`PlacementChecks::NearElement`], near the element's voxels.
    NearElement,
    /// [`PlacementChecks::Everywhere`].
    Everywhere,
}

/// What the planar placement checks besides the joint faces' folds: each
/// level is slower and keeps more vertices off their planes, for elements
/// where the one before left the cut inexact.
#[derive(Clone, Copy)]
pub enum PlacementChecks<'a> {
    /// Only the joint faces' folds.
    Joints,
    /// Also folds of outer faces and crossings between cutter triangles,
    /// where a triangle reaches a cell of the set (index space: the cells
    /// within one of a material voxel, which hold all of the element):
    /// a cutter that crosses itself only outside the element still cuts it
    /// as if it did not.
    NearElement(&'a HashSet<IVec3>),
    /// Folds of outer faces and crossings everywhere.
    Everywhere,
}

impl PlacementChecks<'_> {
    /// Whether a triangle (index space) is checked beyond its joint fold.
    pub fn reaches(&self, t: &[DVec3; 3]) -> bool {
        match self {
            PlacementChecks::Joints => false,
            PlacementChecks::Everywhere => true,
            PlacementChecks::NearElement(near) => {
                // Cell c spans c ± ½.
                let lo = t.iter().fold(DVec3::INFINITY, |m, p| m.min(*p)) + 0.5;
                let hi = t.iter().fold(DVec3::NEG_INFINITY, |m, p| m.max(*p)) + 0.5;
                let (lo, hi) = (lo.floor().as_ivec3(), hi.floor().as_ivec3());
                (lo.x..=hi.x).any(|x| (lo.y..=hi.y).any(|y| (lo.z..=hi.z).any(|z| near.contains(&IVec3::new(x, y, z)))))
            }
        }
    }

    /// Whether anything beyond the joint faces' folds is checked.
    pub fn beyond_joint_folds(&self) -> bool {
        !matches!(self, PlacementChecks::Joints)
    }
}

/// Pull of a junction vertex toward its lattice position (index units⁻²):
/// small, so it only decides where surfaces that meet in a line leave the
/// point free.
const ANCHOR: f64 = 0.05;

/// Linearisations of curved surfaces at a junction vertex.
const JUNCTION_ITERATIONS: usize = 3;

impl Placement<'_> {
    /// Position of the lattice vertex at index-space `at`, which lies on
    /// the joints `pairs` (sorted), in the cutter of cluster `owner`
    /// (`None`: the position every cutter shares, without a gap). `None`
    /// when the vertex stays where it is.
    pub fn place(&self, at: DVec3, pairs: &[(i32, i32)], owner: Option<i32>) -> Option<DVec3> {
        let surfaces: Vec<(&JointSurface, f64)> = pairs
            .iter()
            .filter(|pair| owner.is_none_or(|l| pair.0 == l || pair.1 == l))
            .filter_map(|pair| {
                let s = self.surfaces.surfaces.get(pair)?;
                // The owner's side is toward the lower id for the lower id.
                let shift = match owner {
                    Some(l) if l == pair.0 => -self.gap / 2.0,
                    Some(_) => self.gap / 2.0,
                    None => 0.0,
                };
                Some((s, shift))
            })
            .collect();
        match surfaces.as_slice() {
            [] => None,
            [(s, shift)] => Some(s.project(at, *shift)),
            _ => {
                // Least squares over the tangent planes, anchored to `at`,
                // the curved ones linearised again where it lands: first
                // with a pull too small to move it off surfaces that meet
                // (the nearest point of their line, or their point), then,
                // where they meet too far away (nearly parallel, or three
                // that nearly share a line), with one that holds it near.
                let iterations =
                    if surfaces.iter().all(|(s, _)| s.mode == JointMode::Planar) { 1 } else { JUNCTION_ITERATIONS };
                [MEET_ANCHOR, ANCHOR].into_iter().find_map(|anchor| {
                    let mut x = at;
                    for _ in 0..iterations {
                        let mut m = DMat3::from_diagonal(DVec3::splat(anchor));
                        let mut rhs = at * anchor;
                        for (s, shift) in &surfaces {
                            let (n, d) = s.tangent(x, *shift);
                            m += DMat3::from_cols(n * n.x, n * n.y, n * n.z);
                            rhs += n * d;
                        }
                        x = m.inverse() * rhs;
                    }
                    // Nearly parallel surfaces meet far away: stay on the lattice.
                    (x.is_finite() && x.distance(at) <= MAX_JUNCTION_MOVE).then_some(x)
                })
            }
        }
    }
}

/// Pull of a junction vertex toward its lattice position where its
/// surfaces meet within reach: small enough to leave it on surfaces that
/// meet at a wide angle to within about 1e-6 of its move (nearly parallel
/// ones leave it farther off, or meet beyond reach).
const MEET_ANCHOR: f64 = 1e-6;

/// Farthest a junction vertex moves, in voxels.
const MAX_JUNCTION_MOVE: f64 = 1.5;

#[cfg(test)]
mod tests {
    use super::*;

    fn placement(planes: &[((i32, i32), DVec3, f64)]) -> JointSurfaces {
        JointSurfaces {
            surfaces: planes.iter().map(|&(pair, n, d)| (pair, JointSurface::plane(n.normalize(), d, 1))).collect(),
            lattice: BTreeMap::new(),
        }
    }

    #[test]
    fn a_joint_vertex_lands_on_its_plane_and_a_gap_sets_each_side_back() {
        let planes = placement(&[((0, 1), DVec3::new(1.0, 1.0, 0.0), 0.3)]);
        let p = Placement { surfaces: &planes, gap: 0.2, checks: PlacementChecks::Joints };
        let at = DVec3::new(0.5, -0.5, 2.5);
        let shared = p.place(at, &[(0, 1)], None).unwrap();
        assert!(planes.surfaces[&(0, 1)].distance(shared).abs() < 1e-12);
        let low = p.place(at, &[(0, 1)], Some(0)).unwrap();
        let high = p.place(at, &[(0, 1)], Some(1)).unwrap();
        assert!((planes.surfaces[&(0, 1)].distance(low) + 0.1).abs() < 1e-12);
        assert!((planes.surfaces[&(0, 1)].distance(high) - 0.1).abs() < 1e-12);
    }

    #[test]
    fn a_junction_vertex_lands_where_its_planes_meet() {
        let planes = placement(&[((0, 1), DVec3::X, 0.2), ((0, 2), DVec3::Y, -0.1), ((1, 2), DVec3::Z, 0.3)]);
        let p = Placement { surfaces: &planes, gap: 0.0, checks: PlacementChecks::Joints };
        let x = p.place(DVec3::new(0.5, 0.5, 0.5), &[(0, 1), (0, 2), (1, 2)], None).unwrap();
        // On all three, to within the small pull's share of the move.
        assert!(x.distance(DVec3::new(0.2, -0.1, 0.3)) < 1e-5, "{x}");
        // Two planes leave a line: the point on it nearest the vertex.
        let y = p.place(DVec3::new(0.5, 0.5, 0.5), &[(0, 1), (0, 2)], None).unwrap();
        assert!(y.distance(DVec3::new(0.2, -0.1, 0.5)) < 1e-5 && (y.z - 0.5).abs() < 1e-12, "{y}");
        // Three planes that nearly share a line meet far away: held near.
        let pencil =
            placement(&[((0, 1), DVec3::X, 0.2), ((0, 2), DVec3::Y, -0.1), ((1, 2), DVec3::new(1.0, 1.0, 0.01), 0.3)]);
        let p = Placement { surfaces: &pencil, gap: 0.0, checks: PlacementChecks::Joints };
        let z = p.place(DVec3::new(0.5, 0.5, 0.5), &[(0, 1), (0, 2), (1, 2)], None).unwrap();
        assert!(z.distance(DVec3::new(0.5, 0.5, 0.5)) <= MAX_JUNCTION_MOVE, "{z}");
    }

    /// Planes of `placement`'s kind with face centres on a 7 × 7 patch of
    /// each around `at`.
    fn meeting(planes: &[((i32, i32), DVec3, f64, DVec3)]) -> (JointSurfaces, BTreeMap<(i32, i32), Vec<DVec3>>) {
        let mut surfaces = placement(&planes.iter().map(|&(p, n, d, _)| (p, n, d)).collect::<Vec<_>>());
        let mut centres = BTreeMap::new();
        for &(pair, _, _, at) in planes {
            let s = surfaces.surfaces.get_mut(&pair).unwrap();
            s.origin = at - s.normal * s.distance(at);
            let patch = (-3..=3).flat_map(|a| (-3..=3).map(move |b| (a as f64, b as f64)));
            centres.insert(pair, patch.map(|(a, b)| s.origin + s.u * a + s.v * b).collect());
            s.faces = 49;
        }
        (surfaces, centres)
    }

    #[test]
    fn the_planes_of_a_junction_are_made_to_share_a_line_and_a_ring_keeps_its_own() {
        // Three sectors of about 120° around the z axis, the joints' planes
        // tilted and shifted a little, so that they meet in a point, not
        // along the junction's line.
        let ray = |deg: f64| DVec3::new(deg.to_radians().cos(), deg.to_radians().sin(), 0.0);
        let (mut surfaces, centres) = meeting(&[
            ((0, 1), ray(0.0) + DVec3::Z * 0.05, 0.1, ray(90.0) * 4.0),
            ((0, 2), ray(-60.0), -0.05, ray(210.0) * 4.0),
            ((1, 2), ray(235.0) - DVec3::Z * 0.04, 0.08, ray(-30.0) * 4.0),
        ]);
        let own = surfaces.clone();
        let borrowed = centres.iter().map(|(&p, c)| (p, c.as_slice())).collect();
        make_planes_meet(&mut surfaces, &borrowed);
        let n = |p: (i32, i32)| surfaces.surfaces[&p].normal;
        // Moved, but little, and their normals now lie in one plane.
        for (p, s) in &surfaces.surfaces {
            assert!(s.normal.dot(own.surfaces[p].normal) > 0.99 && s.deviation < 0.5, "{p:?}: {s:?}");
        }
        let before = own.surfaces[&(0, 1)].normal.cross(own.surfaces[&(0, 2)].normal).dot(own.surfaces[&(1, 2)].normal);
        let after = n((0, 1)).cross(n((0, 2))).dot(n((1, 2)));
        assert!(before.abs() > 0.005 && after.abs() < 1e-9, "{before} {after}");
        // A vertex on all three lands on all three, anywhere along their line.
        let p = Placement { surfaces: &surfaces, gap: 0.0, checks: PlacementChecks::Joints };
        let on = [(0, 1), (0, 2), (1, 2)];
        let (a, b) = (DVec3::new(0.5, 0.0, 0.3), DVec3::new(0.0, -0.5, -0.4));
        let (x, y) = (p.place(a, &on, None).unwrap(), p.place(b, &on, None).unwrap());
        for pair in on {
            let s = &surfaces.surfaces[&pair];
            assert!(s.distance(x).abs() < 1e-5 && s.distance(y).abs() < 1e-5, "{pair:?}");
        }
        assert!(x.distance(y) > 0.3);
        // Four clusters in a ring meet at no junction: nothing moves.
        let (mut ring, centres) = meeting(&[
            ((0, 1), DVec3::X, 1.0, DVec3::new(1.0, 0.0, 0.0)),
            ((1, 2), DVec3::Y, 1.0, DVec3::new(0.0, 1.0, 0.0)),
            ((2, 3), -DVec3::X, 1.0, DVec3::new(-1.0, 0.0, 0.0)),
            ((0, 3), DVec3::new(0.1, -1.0, 0.0).normalize(), 1.0, DVec3::new(0.0, -1.0, 0.0)),
        ]);
        let before = ring.clone();
        make_planes_meet(&mut ring, &centres.iter().map(|(&p, c)| (p, c.as_slice())).collect());
        assert_eq!(ring.surfaces, before.surfaces);
    }

    #[test]
    fn a_curved_interface_gets_a_smooth_surface_and_its_vertices_land_on_it() {
        // The faces of a voxel staircase under w = 0.02 (u² + v²) over a
        // 30 × 30 patch: some 4.5 voxels from any plane.
        let h = |u: f64, v: f64| 0.02 * (u * u + v * v);
        let mut centres = Vec::new();
        let mut area = DVec3::ZERO;
        for u in -15..15 {
            for v in -15..15 {
                let (x, y) = (u as f64 + 0.5, v as f64 + 0.5);
                centres.push(DVec3::new(x, y, h(x, y).round()));
                area += DVec3::Z;
            }
        }
        let surface = fit(&centres, area).expect("a quadric fits");
        assert_eq!(surface.mode, JointMode::Smooth);
        assert!(surface.deviation <= 0.75, "{}", surface.deviation);
        // A vertex two voxels off the surface, as far as joint vertices lie.
        let at = DVec3::new(3.0, -4.0, 2.5);
        let on = surface.project(at, 0.0);
        // The nearest point: on the surface, straight below along its normal.
        let m = surface.normal_near(on);
        assert!(surface.distance(on).abs() < 1e-9, "{}", surface.distance(on));
        assert!((at - on).cross(m).length() < 1e-4 * (at - on).length(), "{on} {m}");
        // The set-back is along the surface's own normal, so its distance
        // from the surface is the shift.
        let back = surface.project(at, -0.25);
        let foot = surface.project(back, 0.0);
        let closest = (0..2000)
            .map(|k| {
                let d = DVec3::new((k % 40) as f64 / 40.0 - 0.5, (k / 40) as f64 / 40.0 - 0.5, 0.0);
                surface.project(foot + d, 0.0).distance(back)
            })
            .fold(f64::INFINITY, f64::min);
        assert!((closest - 0.25).abs() < 2e-3, "{closest}");
        // Far from any quadric: left on the lattice.
        let zigzag: Vec<DVec3> = (0..40).map(|u| DVec3::new(u as f64, 0.0, 10.0 * (u % 2) as f64)).collect();
        assert!(fit(&zigzag, DVec3::Z * 40.0).is_err());
    }
}
