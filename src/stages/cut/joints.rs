//! Planar joints: one plane per pair of neighbouring clusters, the cells
//! next to each joint handed across to the side of its plane they lie on,
//! and the cutter vertices of each joint moved onto its plane.
//!
//! **Input → output:** labelled coarse cells → [`JointPlanes`] (per pair of
//! clusters sharing faces inside the material, the plane fitted to those
//! faces) → the same cells, those within [`REACH`] steps of a joint and on
//! the other side of its plane relabelled, so that each joint's lattice
//! faces form a digital plane (a staircase every face of which looks to the
//! same side of the plane) → in `cutter`, every vertex of a joint's faces
//! projected onto its plane ([`Placement`]), a vertex on several joints
//! onto the least-squares point of their planes.
//!
//! Projection onto a plane is affine, so a triangle of a digital plane's
//! staircase keeps its orientation; a vertex whose move would still fold a
//! triangle of some cutter (where the label repair or a fragment pass broke
//! the staircase, or next to a junction) stays on the lattice, and the
//! joint reports how many did. A moved vertex moves in every cutter that
//! has it, so without a joint gap neighbouring cutters still meet on
//! identical triangles and the modules partition the element exactly. The
//! element's surface is never moved: cutters only decide to which side of a
//! joint the material goes.

use super::labels::{DenseLabels, LabelledCells, NONE};
use glam::{DMat3, DVec3, IVec3};
use rayon::prelude::*;
use std::collections::{BTreeMap, VecDeque};

/// Steps (face neighbours) from a joint within which cells change sides.
pub const REACH: u32 = 4;

/// A joint's plane in index space: the lower cluster's side is
/// `normal · x < offset`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointPlane {
    /// Unit normal, from the lower cluster id toward the higher.
    pub normal: DVec3,
    /// `normal · x` on the plane.
    pub offset: f64,
    /// Material faces the plane was fitted to.
    pub faces: usize,
}

impl JointPlane {
    /// Signed distance of index-space point `x` (positive: higher cluster).
    pub fn distance(&self, x: DVec3) -> f64 {
        self.normal.dot(x) - self.offset
    }
}

/// The planes of an element's joints, by pair of cluster ids (lower first).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct JointPlanes {
    /// One plane per pair.
    pub planes: BTreeMap<(i32, i32), JointPlane>,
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

/// The plane of every joint: through the mean of its faces between two
/// material voxels, normal to their summed oriented normals (the joint's
/// area vector, which for a staircase is the area-weighted normal of the
/// surface it steps along). `material`: the first cells that are voxels.
pub fn fit_planes(cells: &LabelledCells, material: usize) -> JointPlanes {
    let dense = DenseLabels::new(cells, 1);
    let mut sums: BTreeMap<(i32, i32), (usize, DVec3, DVec3)> = BTreeMap::new();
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
            let s = sums.entry((l.min(m), l.max(m))).or_insert((0, DVec3::ZERO, DVec3::ZERO));
            s.0 += 1;
            s.1 += c.as_dvec3() + e.as_dvec3() * 0.5;
            s.2 += normal;
        }
    }
    let planes = sums
        .into_iter()
        .filter(|(_, (_, _, area))| area.length() > 0.0)
        .map(|(pair, (faces, centres, area))| {
            let normal = area.normalize();
            let offset = normal.dot(centres / faces as f64);
            (pair, JointPlane { normal, offset, faces })
        })
        .collect();
    JointPlanes { planes }
}

/// Hands every cell within [`REACH`] face steps of a joint (through cells
/// of its two clusters) to the cluster on whose side of the joint's plane
/// its centre lies; a cell that several joints would move goes to the one
/// it lies farthest across (ties: the lower id). Returns how many cells
/// changed.
pub fn relabel_by_planes(cells: &mut LabelledCells, planes: &JointPlanes) -> usize {
    let dense = DenseLabels::new(cells, 1);
    let label = |c: IVec3| dense.at(c).map_or(NONE, |i| dense.label[i]);
    let moves: Vec<Vec<(usize, i32, f64)>> = planes
        .planes
        .par_iter()
        .map(|(&(a, b), plane)| {
            let ours = |l: i32| l == a || l == b;
            let other = |l: i32| if l == a { b } else { a };
            let mut depth: BTreeMap<usize, u32> = BTreeMap::new();
            let mut queue = VecDeque::new();
            for (s, (&c, &l)) in cells.coords.iter().zip(&cells.labels).enumerate() {
                let l = if is_cluster(l) { l } else { NONE };
                if ours(l) && AXES.iter().any(|&e| label(c + e) == other(l) || label(c - e) == other(l)) {
                    depth.insert(s, 0);
                    queue.push_back(s);
                }
            }
            while let Some(s) = queue.pop_front() {
                let d = depth[&s];
                if d == REACH {
                    continue;
                }
                for e in AXES {
                    for n in [cells.coords[s] + e, cells.coords[s] - e] {
                        let Some(t) = dense.slot(n) else { continue };
                        if ours(label(n)) && !depth.contains_key(&t) {
                            depth.insert(t, d + 1);
                            queue.push_back(t);
                        }
                    }
                }
            }
            depth
                .keys()
                .filter_map(|&s| {
                    let side = plane.distance(cells.coords[s].as_dvec3());
                    match cells.labels[s] {
                        l if l == a && side > 0.0 => Some((s, b, side)),
                        l if l == b && side <= 0.0 => Some((s, a, -side)),
                        _ => None,
                    }
                })
                .collect()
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

/// Where the cutter vertices of planar joints go.
pub struct Placement<'a> {
    /// The joints' planes.
    pub planes: &'a JointPlanes,
    /// Joint gap in index units: each cluster's cutter is set back by half
    /// of it from each of its joints' planes.
    pub gap: f64,
}

/// Pull of a junction vertex toward its lattice position (index units⁻²):
/// small, so it only decides where planes that meet in a line leave the
/// point free.
const ANCHOR: f64 = 0.05;

impl Placement<'_> {
    /// Position of the lattice vertex at index-space `at`, which lies on
    /// the joints `pairs` (sorted), in the cutter of cluster `owner`
    /// (`None`: the position every cutter shares, without a gap). `None`
    /// when the vertex stays where it is.
    pub fn place(&self, at: DVec3, pairs: &[(i32, i32)], owner: Option<i32>) -> Option<DVec3> {
        let planes: Vec<(DVec3, f64)> = pairs
            .iter()
            .filter(|pair| owner.is_none_or(|l| pair.0 == l || pair.1 == l))
            .filter_map(|pair| {
                let p = self.planes.planes.get(pair)?;
                // The owner's side is toward the lower id for the lower id.
                let shift = match owner {
                    Some(l) if l == pair.0 => -self.gap / 2.0,
                    Some(_) => self.gap / 2.0,
                    None => 0.0,
                };
                Some((p.normal, p.offset + shift))
            })
            .collect();
        match planes.as_slice() {
            [] => None,
            [(n, d)] => Some(at - (n.dot(at) - d) * *n),
            _ => {
                // Least squares over the planes, anchored to `at`.
                let mut m = DMat3::from_diagonal(DVec3::splat(ANCHOR));
                let mut rhs = at * ANCHOR;
                for (n, d) in &planes {
                    m += DMat3::from_cols(*n * n.x, *n * n.y, *n * n.z);
                    rhs += *n * *d;
                }
                let x = m.inverse() * rhs;
                // Nearly parallel planes meet far away: stay on the lattice.
                (x.is_finite() && x.distance(at) <= MAX_JUNCTION_MOVE).then_some(x)
            }
        }
    }
}

/// Farthest a junction vertex moves, in voxels.
const MAX_JUNCTION_MOVE: f64 = 1.5;

#[cfg(test)]
mod tests {
    use super::*;

    fn placement(planes: &[((i32, i32), DVec3, f64)], gap: f64) -> JointPlanes {
        let _ = gap;
        JointPlanes {
            planes: planes
                .iter()
                .map(|&(pair, n, d)| (pair, JointPlane { normal: n.normalize(), offset: d, faces: 1 }))
                .collect(),
        }
    }

    #[test]
    fn a_joint_vertex_lands_on_its_plane_and_a_gap_sets_each_side_back() {
        let planes = placement(&[((0, 1), DVec3::new(1.0, 1.0, 0.0), 0.3)], 0.0);
        let p = Placement { planes: &planes, gap: 0.2 };
        let at = DVec3::new(0.5, -0.5, 2.5);
        let shared = p.place(at, &[(0, 1)], None).unwrap();
        assert!(planes.planes[&(0, 1)].distance(shared).abs() < 1e-12);
        let low = p.place(at, &[(0, 1)], Some(0)).unwrap();
        let high = p.place(at, &[(0, 1)], Some(1)).unwrap();
        assert!((planes.planes[&(0, 1)].distance(low) + 0.1).abs() < 1e-12);
        assert!((planes.planes[&(0, 1)].distance(high) - 0.1).abs() < 1e-12);
    }

    #[test]
    fn a_junction_vertex_lands_where_its_planes_meet() {
        let planes = placement(&[((0, 1), DVec3::X, 0.2), ((0, 2), DVec3::Y, -0.1), ((1, 2), DVec3::Z, 0.3)], 0.0);
        let p = Placement { planes: &planes, gap: 0.0 };
        let x = p.place(DVec3::new(0.5, 0.5, 0.5), &[(0, 1), (0, 2), (1, 2)], None).unwrap();
        // Within the anchor's pull (5 %) of where they meet.
        assert!(x.distance(DVec3::new(0.2, -0.1, 0.3)) < 0.05 * 0.7, "{x}");
        // Two planes leave a line: the point on it nearest the vertex.
        let y = p.place(DVec3::new(0.5, 0.5, 0.5), &[(0, 1), (0, 2)], None).unwrap();
        assert!(y.distance(DVec3::new(0.2, -0.1, 0.5)) < 0.05 * 0.7 && (y.z - 0.5).abs() < 1e-12, "{y}");
    }
}
