//! Planar joints as one power diagram: every module is the element ∩ a
//! convex cell, so every joint is exactly one plane and the joints of three
//! modules meet along a line, of four at a point.
//!
//! **Input → output:** labelled cells → per-cluster affine functions
//! `f_c` fitted to every joint's own plane at once ([`fit_affine`]); the
//! cell of cluster `c` is where `f_c` is largest (each joint lies where the
//! functions of its two clusters are equal) → [`Diagram`], kept only if it
//! keeps the clustering: every joint planar on its own, its voxel faces
//! within [`DIAGRAM_DEVIATION`] of its plane in the diagram, every voxel
//! centre in its own cluster's cell or a neighbouring cluster's (so no
//! plane cuts a third module), no cluster left without one (two that were
//! not neighbours may come to touch at a junction of four)
//! → per cluster the cell clipped from a box around the cells, set back
//! by half the joint gap from every plane ([`cell_points`]), as Manifold's
//! hull → modules = element ∩ cell.
//!
//! The cells tile space, so the modules partition the element exactly
//! (their shared faces lie on the same plane, to rounding) and the
//! element's surface is never moved; no cutter vertex is placed, so none
//! is kept off its plane. A layout no single diagram fits (clusters that
//! are not convex, T-junctions whose planes cannot all meet) is left to
//! the vertex placement of [`super::joints`].

use super::joints::{fit, fit_affine, joint_faces, AffineFunctions, JointMode, JointSurface, SMOOTH_DEVIATION};
use super::labels::LabelledCells;
use crate::foundation::error::Result;
use crate::foundation::grid::GridFrame;
use crate::foundation::mesh::Mesh;
use crate::foundation::solid::Solid;
use crate::foundation::union_find::UnionFind;
use glam::DVec3;
use rayon::prelude::*;
use std::collections::BTreeMap;

/// Largest distance of a joint's voxel faces from its plane in the
/// diagram, voxels. Its own plane lies within [`super::joints::PLANAR_DEVIATION`]
/// of them; making the planes meet may take it as far as a smooth joint
/// may lie ([`SMOOTH_DEVIATION`]), and the voxel checks keep every plane
/// within its two clusters.
const DIAGRAM_DEVIATION: f64 = SMOOTH_DEVIATION;

/// A power diagram that keeps an element's clustering.
pub(super) struct Diagram {
    /// The clusters' affine functions (index space).
    pub functions: AffineFunctions,
    /// Each joint's plane in the diagram, with its voxel faces' deviation.
    pub joints: BTreeMap<(i32, i32), JointSurface>,
    /// Per material voxel, the cluster whose cell holds its centre.
    pub labels: Vec<i32>,
}

/// The power diagram of `cells` (`material`: the first cells that are
/// voxels; `clusters`: ids `0..clusters`), or `None` where it would not
/// keep the clustering.
pub(super) fn fit_diagram(cells: &LabelledCells, material: usize, clusters: usize) -> Option<Diagram> {
    let faces = joint_faces(cells, material);
    // Each joint's own plane (through its faces' mean, normal to their
    // area vector), which must be planar: a curved joint is no cell's face.
    let mut own = BTreeMap::new();
    for (&pair, (centres, area)) in &faces {
        let plane = fit(centres, *area).ok().filter(|s| s.mode == JointMode::Planar)?;
        own.insert(pair, plane);
    }
    let pairs: Vec<(i32, i32)> = own.keys().copied().collect();
    let centres: BTreeMap<(i32, i32), &[DVec3]> = faces.iter().map(|(&p, (c, _))| (p, c.as_slice())).collect();
    if pairs.is_empty() || !connects(&pairs, clusters) {
        return None;
    }
    let functions = fit_affine(&own, &centres, &pairs);
    let mut joints = BTreeMap::new();
    for p in &pairs {
        let plane = functions.plane(*p, &own[p], centres[p]).filter(|s| s.deviation <= DIAGRAM_DEVIATION)?;
        joints.insert(*p, plane);
    }
    // Each voxel in the cell of its own cluster or of a neighbour (no
    // plane cuts into a third module), and no cluster without a voxel.
    // Two clusters that were not neighbours may come to touch where the
    // diagram resolves a junction of four.
    let ids: Vec<i32> = (0..clusters as i32).collect();
    let labels: Vec<i32> = cells.coords[..material]
        .par_iter()
        .map(|c| {
            let x = c.as_dvec3();
            let value = |k: &i32| functions.value(*k, x);
            *ids.iter().max_by(|a, b| value(a).total_cmp(&value(b)).then(b.cmp(a))).unwrap()
        })
        .collect();
    let mut present = vec![false; clusters];
    for (&l, &was) in labels.iter().zip(&cells.labels) {
        present[l as usize] = true;
        if l != was && !joints.contains_key(&(l.min(was), l.max(was))) {
            return None;
        }
    }
    present.iter().all(|&p| p).then_some(Diagram { functions, joints, labels })
}

/// Whether the joints `pairs` connect all `clusters` (otherwise the
/// functions of separate groups would not be comparable).
fn connects(pairs: &[(i32, i32)], clusters: usize) -> bool {
    let mut groups = UnionFind::new(clusters);
    for &(a, b) in pairs {
        if a as usize >= clusters || b as usize >= clusters {
            return false;
        }
        groups.union(a as u32, b as u32);
    }
    (1..clusters as u32).all(|c| groups.find(c) == groups.find(0))
}

/// The cell of every cluster as a closed convex mesh in world coordinates:
/// the box `lo..hi` (index space) where the cluster's function is the
/// largest by at least half of `gap` (index units) times the difference's
/// slope, i.e. set back by half the gap from every plane; `None` if a cell
/// has no volume.
pub(super) fn cells_as_meshes(
    diagram: &Diagram,
    clusters: usize,
    (lo, hi): (DVec3, DVec3),
    gap: f64,
    frame: &GridFrame,
) -> Result<Option<Vec<Mesh>>> {
    let points: Vec<Vec<DVec3>> =
        (0..clusters as i32).into_par_iter().map(|c| cell_points(diagram, c, clusters, (lo, hi), gap)).collect();
    let mut meshes = Vec::with_capacity(clusters);
    for p in points {
        if p.len() < 4 {
            return Ok(None);
        }
        let world: Vec<DVec3> = p.iter().map(|&x| frame.to_world(x)).collect();
        // A cell the gap left flat has no hull: the placement takes over.
        match Solid::hull_of_points(&world) {
            Ok(hull) if !hull.is_empty() => meshes.push(hull.to_mesh()?),
            _ => return Ok(None),
        }
    }
    Ok(Some(meshes))
}

/// The vertices of cluster `c`'s cell (index space), clipped from the box
/// by its neighbours' planes first (they shrink it most), then by every
/// other cluster's.
fn cell_points(diagram: &Diagram, c: i32, clusters: usize, (lo, hi): (DVec3, DVec3), gap: f64) -> Vec<DVec3> {
    let mut faces = box_faces(lo, hi);
    let scale = (hi - lo).length();
    let is_neighbour = |d: i32| diagram.joints.contains_key(&(c.min(d), c.max(d)));
    let mut others: Vec<i32> = (0..clusters as i32).filter(|&d| d != c).collect();
    others.sort_by_key(|&d| (!is_neighbour(d), d));
    for d in others {
        // Keep the side of the plane toward c, set back by half the gap:
        // n · (x − point) ≥ gap / 2.
        let Some((point, n)) = diagram.functions.plane_of((d, c)) else { continue };
        faces = clip(faces, -n, -n.dot(point) - gap / 2.0, 1e-12 * scale);
        if faces.is_empty() {
            return Vec::new();
        }
    }
    let mut points: Vec<DVec3> = faces.into_iter().flatten().collect();
    points.sort_by(|a, b| a.to_array().partial_cmp(&b.to_array()).unwrap());
    points.dedup();
    points
}

/// The six faces of a box, each counter-clockwise seen from outside.
fn box_faces(lo: DVec3, hi: DVec3) -> Vec<Vec<DVec3>> {
    let p = |i: usize| DVec3::new([lo.x, hi.x][i & 1], [lo.y, hi.y][i >> 1 & 1], [lo.z, hi.z][i >> 2]);
    [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]]
        .iter()
        .map(|f| f.iter().map(|&i| p(i)).collect())
        .collect()
}

/// A convex polytope (its faces) clipped to `n · x ≤ offset`; the cap's
/// winding does not matter (only the vertices are kept in the end).
fn clip(faces: Vec<Vec<DVec3>>, n: DVec3, offset: f64, tolerance: f64) -> Vec<Vec<DVec3>> {
    let side = |p: DVec3| n.dot(p) - offset;
    if faces.iter().flatten().all(|&p| side(p) <= tolerance) {
        return faces;
    }
    let mut out = Vec::with_capacity(faces.len() + 1);
    let mut cap: Vec<DVec3> = Vec::new();
    for face in faces {
        let mut kept = Vec::with_capacity(face.len() + 1);
        for (i, &p) in face.iter().enumerate() {
            let q = face[(i + 1) % face.len()];
            let (sp, sq) = (side(p), side(q));
            if sp <= tolerance {
                kept.push(p);
                if sp >= -tolerance {
                    cap.push(p);
                }
            }
            if (sp < -tolerance && sq > tolerance) || (sp > tolerance && sq < -tolerance) {
                // The same edge gives the same point from either face.
                let (a, b, sa, sb) = if p.to_array() < q.to_array() { (p, q, sp, sq) } else { (q, p, sq, sp) };
                let x = a + (b - a) * (sa / (sa - sb));
                kept.push(x);
                cap.push(x);
            }
        }
        if kept.len() >= 3 {
            out.push(kept);
        }
    }
    cap.sort_by(|a, b| a.to_array().partial_cmp(&b.to_array()).unwrap());
    cap.dedup();
    if cap.len() >= 3 {
        // Ordered around their mean, so that later clips see a polygon.
        let mean = cap.iter().sum::<DVec3>() / cap.len() as f64;
        let (u, v) = n.any_orthonormal_pair();
        cap.sort_by(|a, b| {
            let angle = |p: &DVec3| (*p - mean).dot(v).atan2((*p - mean).dot(u));
            angle(a).total_cmp(&angle(b))
        });
        out.push(cap);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_box_clipped_by_a_diagonal_plane_keeps_its_half() {
        let faces = box_faces(DVec3::ZERO, DVec3::ONE);
        let n = DVec3::new(1.0, 1.0, 0.0).normalize();
        let half = clip(faces, n, n.dot(DVec3::splat(0.5)), 1e-12);
        let mut points: Vec<DVec3> = half.into_iter().flatten().collect();
        points.sort_by(|a, b| a.to_array().partial_cmp(&b.to_array()).unwrap());
        points.dedup();
        // A triangular prism: three corners of each end square.
        assert_eq!(points.len(), 6, "{points:?}");
        assert!(points.iter().all(|p| p.x + p.y <= 1.0 + 1e-12));
    }
}
