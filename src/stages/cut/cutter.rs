//! Cutter meshes from labelled cells: every lattice face between two
//! labels, coplanar faces merged into rectangles, rectangles shared by the
//! two clusters they separate.
//!
//! Faces between the same two labels in one lattice plane are merged
//! greedily into maximal rectangles. Each rectangle is triangulated once
//! and used by both of its clusters (reversed for one), so neighbouring
//! cutters meet on identical triangles; every lattice point any rectangle
//! has as a corner is inserted into the edges of the rectangles it lies
//! on, so no rectangle has a T-junction and every cutter is watertight.

use super::crossings::crossing_triangles;
use super::joints::{Placement, PlacementChecks};
use super::labels::NONE;
use super::lattice::{fine_index, COORD_BITS};
use super::refine::RefinedLabels;
use crate::foundation::grid::GridFrame;
use crate::foundation::mesh::{split_sheets, Mesh};
use glam::{DVec3, IVec3};
use rayon::prelude::*;
use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};
use std::collections::BTreeMap;

/// An axis-aligned rectangle of the fine lattice between two labels:
/// `back` on its −axis side, `front` on its +axis side.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Rect {
    axis: usize,
    plane: i32,
    lo: [i32; 2],
    hi: [i32; 2],
    back: i32,
    front: i32,
}

/// Key of a group of coplanar faces between the same labels.
type FaceKey = (usize, i32, i32, i32);
/// A unit lattice face: its group and its (u, v) position in the plane.
type Face = (FaceKey, i32, i32);

fn axes(axis: usize) -> (usize, usize) {
    ((axis + 1) % 3, (axis + 2) % 3)
}

fn point(axis: usize, plane: i32, u: i32, v: i32) -> IVec3 {
    let (ua, va) = axes(axis);
    let mut p = [0; 3];
    p[axis] = plane;
    p[ua] = u;
    p[va] = v;
    IVec3::from_array(p)
}

/// Faces of the lattice between different labels, as (key, u, v): those
/// between two unrefined coarse cells in coarse units, the others in fine
/// units.
fn faces(labels: &RefinedLabels) -> (Vec<Face>, Vec<Face>) {
    let cells = labels.cells();
    // In chunks of cells: one pair of face lists per cell would cost more
    // in allocations than the faces themselves.
    let per_chunk: Vec<(Vec<_>, Vec<_>)> = cells
        .par_chunks(256)
        .map(|chunk| {
            let (mut coarse, mut fine) = (Vec::new(), Vec::new());
            for &c in chunk {
                cell_faces(labels, c, &mut coarse, &mut fine);
            }
            (coarse, fine)
        })
        .collect();
    let (coarse, fine): (Vec<_>, Vec<_>) = per_chunk.into_iter().unzip();
    (coarse.concat(), fine.concat())
}

/// Appends the faces cell `c` emits: toward each +axis neighbour, and
/// toward a −axis neighbour that is not a cell (which emits nothing), plus
/// the faces inside a refined cell.
fn cell_faces(labels: &RefinedLabels, c: IVec3, coarse: &mut Vec<Face>, fine: &mut Vec<Face>) {
    let r = labels.refine;
    let present = |c: IVec3| labels.coarse_label(c) != NONE || labels.is_refined(c);
    let refined = labels.is_refined(c);
    for axis in 0..3 {
        let (ua, va) = axes(axis);
        let e = IVec3::from_array(std::array::from_fn(|k| (k == axis) as i32));
        for positive in [true, false] {
            let n = if positive { c + e } else { c - e };
            if !positive && present(n) {
                continue; // n emits this face as its +axis face
            }
            if !refined && !labels.is_refined(n) {
                let (a, b) = (labels.coarse_label(c), labels.coarse_label(n));
                if a != b {
                    let (plane, back, front) = if positive { (c[axis] + 1, a, b) } else { (c[axis], b, a) };
                    coarse.push(((axis, plane, back, front), c[ua], c[va]));
                }
                continue;
            }
            // Fine labels on both sides: from the blocks where refined,
            // else the coarse cell's label.
            let (here, there) = (labels.fine_block(c), labels.fine_block(n));
            let (own, other) = (labels.coarse_label(c), labels.coarse_label(n));
            for s in 0..r {
                for t in 0..r {
                    let mut local = [0; 3];
                    local[axis] = if positive { r - 1 } else { 0 };
                    local[ua] = s;
                    local[va] = t;
                    let mut across = local;
                    across[axis] = r - 1 - local[axis];
                    let a = here.map_or(own, |b| b[fine_index(IVec3::from_array(local), r)]);
                    let b = there.map_or(other, |b| b[fine_index(IVec3::from_array(across), r)]);
                    if a != b {
                        let f = c * r + IVec3::from_array(local);
                        let (plane, back, front) = if positive { (f[axis] + 1, a, b) } else { (f[axis], b, a) };
                        fine.push(((axis, plane, back, front), f[ua], f[va]));
                    }
                }
            }
        }
        if let Some(block) = labels.fine_block(c) {
            for i in 0..r - 1 {
                for s in 0..r {
                    for t in 0..r {
                        let mut local = [0; 3];
                        local[axis] = i;
                        local[ua] = s;
                        local[va] = t;
                        let mut next = local;
                        next[axis] = i + 1;
                        let (a, b) = (
                            block[fine_index(IVec3::from_array(local), r)],
                            block[fine_index(IVec3::from_array(next), r)],
                        );
                        if a != b {
                            let f = c * r + IVec3::from_array(local);
                            fine.push(((axis, f[axis] + 1, a, b), f[ua], f[va]));
                        }
                    }
                }
            }
        }
    }
}

/// Greedy maximal rectangles over unit squares grouped by key, scaled by
/// `scale` into fine lattice units; faces between two clusters stay unit
/// squares unless `merge_interfaces`, the others unless `merge_outer`.
fn merge(mut faces: Vec<Face>, scale: i32, merge_interfaces: bool, merge_outer: bool) -> Vec<Rect> {
    faces.par_sort_unstable_by_key(|&(k, u, v)| (k, v, u));
    let groups: Vec<&[Face]> = faces.chunk_by(|a, b| a.0 == b.0).collect();
    let rects: Vec<Vec<Rect>> = groups
        .par_iter()
        .map(|group| {
            let (axis, plane, back, front) = group[0].0;
            let interface = back >= 0 && back != NONE && front >= 0 && front != NONE;
            if (interface && !merge_interfaces) || (!interface && !merge_outer) {
                let s = scale;
                return group
                    .iter()
                    .map(|&(_, u, v)| Rect {
                        axis,
                        plane: plane * s,
                        lo: [u * s, v * s],
                        hi: [(u + 1) * s, (v + 1) * s],
                        back,
                        front,
                    })
                    .collect();
            }
            let mut left: HashSet<(i32, i32)> = group.iter().map(|&(_, u, v)| (u, v)).collect();
            let mut out = Vec::new();
            for &(_, u, v) in group.iter() {
                if !left.contains(&(u, v)) {
                    continue;
                }
                let mut w = 1;
                while left.contains(&(u + w, v)) {
                    w += 1;
                }
                let mut h = 1;
                while (0..w).all(|i| left.contains(&(u + i, v + h))) {
                    h += 1;
                }
                for j in 0..h {
                    for i in 0..w {
                        left.remove(&(u + i, v + j));
                    }
                }
                let s = scale;
                out.push(Rect {
                    axis,
                    plane: plane * s,
                    lo: [u * s, v * s],
                    hi: [(u + w) * s, (v + h) * s],
                    back,
                    front,
                });
            }
            out
        })
        .collect();
    rects.concat()
}

/// Every rectangle corner on every lattice line through it, sorted by line
/// and then by the coordinate along the line, each packed into one
/// `u64` so the sort is of plain integers.
struct Lines {
    points: Vec<u64>,
}

/// Added to a lattice coordinate so its packed field ([`COORD_BITS`] wide)
/// is not negative.
const COORD_OFFSET: i64 = 1 << (COORD_BITS - 1);

/// Point `p` on the lattice line through it along axis `d`: direction,
/// the other two coordinates, then the coordinate along the line.
fn line_point(p: IVec3, d: usize) -> u64 {
    let field = |x: i32| {
        let x = x as i64 + COORD_OFFSET;
        assert!((0..1 << COORD_BITS).contains(&x), "fine lattice coordinate {x} out of range");
        x as u64
    };
    (((d as u64) << COORD_BITS | field(p[(d + 1) % 3])) << COORD_BITS | field(p[(d + 2) % 3])) << COORD_BITS
        | field(p[d])
}

impl Lines {
    fn new(rects: &[Rect]) -> Lines {
        let mut points: Vec<u64> = rects
            .par_iter()
            .flat_map_iter(|rect| corners(rect).into_iter().flat_map(|p| (0..3).map(move |d| line_point(p, d))))
            .collect();
        points.par_sort_unstable();
        points.dedup();
        Lines { points }
    }

    /// Coordinates strictly between `lo` and `hi` of the points on the
    /// line through `p` along axis `d`, ascending.
    fn between(&self, p: IVec3, d: usize, lo: i32, hi: i32) -> impl Iterator<Item = i32> + '_ {
        let mut a = p;
        a[d] = lo;
        let mut b = p;
        b[d] = hi;
        let start = self.points.partition_point(|&x| x <= line_point(a, d));
        let end = self.points.partition_point(|&x| x < line_point(b, d));
        let mask = (1u64 << COORD_BITS) - 1;
        self.points[start..end].iter().map(move |&x| ((x & mask) as i64 - COORD_OFFSET) as i32)
    }
}

fn corners(r: &Rect) -> [IVec3; 4] {
    [
        point(r.axis, r.plane, r.lo[0], r.lo[1]),
        point(r.axis, r.plane, r.hi[0], r.lo[1]),
        point(r.axis, r.plane, r.hi[0], r.hi[1]),
        point(r.axis, r.plane, r.lo[0], r.hi[1]),
    ]
}

/// Triangles of a rectangle (doubled lattice coordinates, so centres are
/// lattice points too), counter-clockwise seen from +axis: a fan from a
/// corner whose two edges have no inserted points, else from the centre.
fn triangulate(rect: &Rect, lines: &Lines) -> Vec<[IVec3; 3]> {
    let c = corners(rect);
    let (ua, va) = axes(rect.axis);
    // Points strictly inside the edge from corner a to corner b along d.
    let inside = |a: IVec3, b: IVec3, d: usize| -> Vec<IVec3> {
        let (lo, hi) = (a[d].min(b[d]), a[d].max(b[d]));
        let mut pts: Vec<IVec3> = lines
            .between(a, d, lo, hi)
            .map(|x| {
                let mut p = a;
                p[d] = x;
                p
            })
            .collect();
        if a[d] > b[d] {
            pts.reverse();
        }
        pts
    };
    let edges = [inside(c[0], c[1], ua), inside(c[1], c[2], va), inside(c[2], c[3], ua), inside(c[3], c[0], va)];
    let mut ring = Vec::new();
    for k in 0..4 {
        ring.push(c[k] * 2);
        ring.extend(edges[k].iter().map(|p| *p * 2));
    }
    let starts = [
        0,
        1 + edges[0].len(),
        2 + edges[0].len() + edges[1].len(),
        3 + edges[0].len() + edges[1].len() + edges[2].len(),
    ];
    let free = |k: usize| edges[k].is_empty() && edges[(k + 3) % 4].is_empty();
    let n = ring.len();
    match (0..4).find(|&k| free(k)) {
        Some(k) => {
            let s = starts[k];
            (1..n - 1).map(|i| [ring[s], ring[(s + i) % n], ring[(s + i + 1) % n]]).collect()
        }
        None => {
            let centre = c[0] + c[2];
            (0..n).map(|i| [centre, ring[i], ring[(i + 1) % n]]).collect()
        }
    }
}

/// Index-space positions of the interface vertices after `steps` rounds of
/// Laplacian smoothing (each vertex halfway to the mean of its neighbours).
/// Only vertices inside an interface between two clusters move; vertices on
/// lines where three or more cells meet and on the band's outer boundary
/// stay, so every cutter still meets its neighbours on identical triangles.
fn smoothed(rects: &[Rect], triangles: &[Vec<[IVec3; 3]>], r: i32, steps: u32) -> HashMap<IVec3, DVec3> {
    let scale = 1.0 / (2 * r) as f64;
    let mut index: HashMap<IVec3, u32> = HashMap::default();
    let mut keys: Vec<IVec3> = Vec::new();
    let mut sheet: Vec<Option<(i32, i32)>> = Vec::new();
    let mut fixed: Vec<bool> = Vec::new();
    let mut edges: Vec<(u32, u32)> = Vec::new();
    for (rect, tris) in rects.iter().zip(triangles) {
        let pair = (rect.back.min(rect.front), rect.back.max(rect.front));
        let outer = pair.0 < 0 || pair.1 == NONE;
        for t in tris {
            let ids = t.map(|p| {
                *index.entry(p).or_insert_with(|| {
                    keys.push(p);
                    sheet.push(Some(pair));
                    fixed.push(false);
                    keys.len() as u32 - 1
                })
            });
            for &v in &ids {
                let v = v as usize;
                if outer || sheet[v] != Some(pair) {
                    fixed[v] = true;
                }
            }
            for k in 0..3 {
                let (a, b) = (ids[k], ids[(k + 1) % 3]);
                edges.push((a.min(b), a.max(b)));
            }
        }
    }
    edges.sort_unstable();
    edges.dedup();
    let mut neighbours: Vec<Vec<u32>> = vec![Vec::new(); keys.len()];
    for &(a, b) in &edges {
        neighbours[a as usize].push(b);
        neighbours[b as usize].push(a);
    }
    let mut p: Vec<DVec3> = keys.iter().map(|k| k.as_dvec3() * scale - 0.5).collect();
    for _ in 0..steps {
        let next: Vec<DVec3> = (0..p.len())
            .into_par_iter()
            .map(|v| {
                if fixed[v] || neighbours[v].is_empty() {
                    return p[v];
                }
                let mean = neighbours[v].iter().map(|&n| p[n as usize]).sum::<DVec3>() / neighbours[v].len() as f64;
                p[v] + 0.5 * (mean - p[v])
            })
            .collect();
        p = next;
    }
    keys.into_iter().zip(p).enumerate().filter(|(v, _)| !fixed[*v]).map(|(_, kp)| kp).collect()
}

/// How [`cutters`] shape the faces between two clusters.
pub enum JointShape<'a> {
    /// On the lattice.
    Lattice,
    /// Laplacian smoothing, this many steps.
    Smoothed(u32),
    /// Onto the joints' planes.
    Planar(Placement<'a>),
}

/// The cutters of an element, one per cluster.
pub struct Cutters {
    /// One closed mesh per cluster id, world coordinates.
    pub meshes: Vec<Mesh>,
    /// Per joint with a plane (pair of cluster ids): its vertices moved
    /// onto the plane, and those that fell back (part of the way, or the
    /// lattice) because the full move would fold a triangle.
    pub joint_vertices: JointVertices,
}

/// Per joint (pair of cluster ids): vertices moved onto its plane, and
/// vertices that fell back.
pub type JointVertices = BTreeMap<(i32, i32), (usize, usize)>;

/// One closed cutter mesh per cluster id `0..clusters` (world
/// coordinates), interfaces shaped by `shape`.
pub fn cutters(labels: &RefinedLabels, clusters: usize, frame: &GridFrame, shape: &JointShape) -> Cutters {
    let r = labels.refine;
    let (coarse, fine) = faces(labels);
    // Smoothing moves interface vertices: unit faces keep the triangles
    // small and regular, so none folds over. Planar joints move along
    // their faces affinely, but the outer faces next to them do not.
    // Planar joints stay unit squares too: a junction vertex, which
    // cannot lie on all of its planes, then tilts only the faces within a
    // voxel of it.
    let merge_interfaces = matches!(shape, JointShape::Lattice);
    let merge_outer = !matches!(shape, JointShape::Planar(_));
    let mut rects = merge(coarse, r, merge_interfaces, merge_outer);
    rects.extend(merge(fine, 1, merge_interfaces, merge_outer));
    let lines = Lines::new(&rects);
    let triangles: Vec<Vec<[IVec3; 3]>> = rects.par_iter().map(|rect| triangulate(rect, &lines)).collect();
    let mut sides: Vec<Vec<(usize, bool)>> = vec![Vec::new(); clusters];
    for (i, rect) in rects.iter().enumerate() {
        for (l, reversed) in [(rect.back, false), (rect.front, true)] {
            if l >= 0 && (l as usize) < clusters {
                sides[l as usize].push((i, reversed));
            }
        }
    }
    let scale = 1.0 / (2 * r) as f64;
    let lattice = |p: IVec3| p.as_dvec3() * scale - 0.5;
    let mut joint_vertices = BTreeMap::new();
    let placed: Placed = match shape {
        JointShape::Lattice => Placed::Shared(HashMap::default()),
        JointShape::Smoothed(steps) => Placed::Shared(smoothed(&rects, &triangles, r, *steps)),
        JointShape::Planar(placement) => {
            let (placed, counts) = planar(&rects, &triangles, &sides, placement, &lattice);
            joint_vertices = counts;
            placed
        }
    };
    let meshes = sides
        .par_iter()
        .enumerate()
        .map(|(l, side)| {
            let mut mesh = Mesh::default();
            let mut vertex: HashMap<IVec3, u32> = HashMap::default();
            for &(i, reversed) in side {
                for t in &triangles[i] {
                    let idx = t.map(|p| {
                        *vertex.entry(p).or_insert_with(|| {
                            mesh.positions.push(frame.to_world(placed.get(p, l).unwrap_or_else(|| lattice(p))));
                            mesh.positions.len() as u32 - 1
                        })
                    });
                    mesh.triangles.push(if reversed { [idx[0], idx[2], idx[1]] } else { idx });
                }
            }
            split_sheets(&mut mesh, None);
            mesh
        })
        .collect();
    Cutters { meshes, joint_vertices }
}

/// Moved vertex positions (index space): one for all cutters, or one per
/// cutter where a joint gap sets each side back.
enum Placed {
    Shared(HashMap<IVec3, DVec3>),
    PerCutter(Vec<HashMap<IVec3, DVec3>>),
}

impl Placed {
    fn get(&self, p: IVec3, cutter: usize) -> Option<DVec3> {
        match self {
            Placed::Shared(m) => m.get(&p).copied(),
            Placed::PerCutter(m) => m[cutter].get(&p).copied(),
        }
    }
}

/// The joints a lattice vertex lies on (sorted pairs of cluster ids, each
/// with a plane), and whether it is also on a cutter's outer face.
type VertexJoints = HashMap<IVec3, (Vec<(i32, i32)>, bool)>;

/// Positions of planar joints' vertices (see `joints`): each projected
/// onto its joints' planes; then, round after round, every vertex of a
/// joint triangle the moves would fold (a junction's or an outer face's
/// first, a joint's inner ones where the triangle has no other) falls back
/// to its next position (see `position` below), until no joint triangle
/// folds. Returns the positions and per joint its vertices that made their
/// first move and those that fell back.
fn planar(
    rects: &[Rect],
    triangles: &[Vec<[IVec3; 3]>],
    sides: &[Vec<(usize, bool)>],
    placement: &Placement,
    lattice: &(dyn Fn(IVec3) -> DVec3 + Sync),
) -> (Placed, JointVertices) {
    let is_joint: Vec<bool> = rects
        .iter()
        .map(|r| placement.surfaces.surfaces.contains_key(&(r.back.min(r.front), r.back.max(r.front))))
        .collect();
    let mut on: VertexJoints = HashMap::default();
    for ((rect, tris), &joint) in rects.iter().zip(triangles).zip(&is_joint) {
        let pair = (rect.back.min(rect.front), rect.back.max(rect.front));
        for p in tris.iter().flatten() {
            let entry = on.entry(*p).or_default();
            if joint {
                if !entry.0.contains(&pair) {
                    entry.0.push(pair);
                }
            } else {
                entry.1 = true;
            }
        }
    }
    on.retain(|_, (pairs, _)| !pairs.is_empty());
    on.values_mut().for_each(|(pairs, _)| pairs.sort_unstable());
    let gap = placement.gap > 0.0;
    // A vertex's position after `tries` folds: a junction's least-squares
    // point, then its projection onto each of its planes alone; another
    // vertex's projection, then half and a quarter of the way; then the
    // lattice (`None`).
    let position = |p: IVec3, tries: u32, owner: Option<i32>| -> Option<DVec3> {
        let (pairs, _) = on.get(&p)?;
        let x = lattice(p);
        let k = tries as usize;
        if pairs.len() > 1 {
            match k {
                0 => placement.place(x, pairs, owner),
                _ if k <= pairs.len() => placement.place(x, &pairs[k - 1..k], owner),
                _ => None,
            }
        } else {
            let f = share(tries);
            placement.place(x, pairs, owner).filter(|_| f > 0.0).map(|y| x.lerp(y, f))
        }
    };
    // The joint triangles of every cutter (with checks beyond the joint
    // folds: also its outer triangles with a corner that moves, those the
    // checks reach at their lattice position), as (cutter, rectangle,
    // triangle), and per moving vertex those it is a corner of. A cutter's
    // outer faces lie outside the element (beyond the band's first layer),
    // so one folding there is taken to change no module; next to a thin
    // part it can, and the partition check then asks for more checks. (The
    // crossing test below asks the checks at the moved positions.)
    let (moving, is_joint, checked) = (&on, &is_joint, &placement.checks);
    let checks: Vec<(u32, u32, u32)> = sides
        .iter()
        .enumerate()
        .flat_map(|(l, side)| {
            side.iter().filter(|(i, _)| checked.beyond_joint_folds() || is_joint[*i]).flat_map(move |&(i, _)| {
                (0..triangles[i].len())
                    .filter(move |&t| {
                        let corners = triangles[i][t];
                        corners.iter().any(|p| moving.contains_key(p))
                            && (is_joint[i] || checked.reaches(&corners.map(lattice)))
                    })
                    .map(move |t| (l as u32, i as u32, t as u32))
            })
        })
        .collect();
    // The direction each joint face is seen from: its joint's normal there,
    // to the side the lattice face looks (vertices move along it, which
    // keeps the orientation of every face that looks to that side); the
    // face's own axis where it lies along the normal.
    let view: Vec<DVec3> = rects
        .iter()
        .map(|r| {
            let e = AXES[r.axis];
            let c = corners(r);
            let Some(s) = placement.surfaces.surfaces.get(&(r.back.min(r.front), r.back.max(r.front))) else {
                return e;
            };
            let m = s.normal_near(lattice(c[0] + c[2]));
            if m.dot(e).abs() > 1e-9 {
                m * m.dot(e).signum()
            } else {
                e
            }
        })
        .collect();
    let mut corner_of: HashMap<IVec3, Vec<u32>> = HashMap::default();
    for (k, &(_, i, t)) in checks.iter().enumerate() {
        for p in triangles[i as usize][t as usize] {
            if on.contains_key(&p) {
                corner_of.entry(p).or_default().push(k as u32);
            }
        }
    }
    // Per vertex, how many of its positions folded a triangle. Each round
    // checks the triangles whose corners changed in the last (all, first).
    let mut tries: HashMap<IVec3, u32> = HashMap::default();
    let mut pending: Vec<u32> = (0..checks.len() as u32).collect();
    let mut dirty: Option<HashSet<IVec3>> = None;
    // Folds first, then crossings: a vertex of a triangle that passes
    // through another of its cutter falls back as for a fold, and the
    // triangles around it are checked for folds again.
    loop {
        while !pending.is_empty() {
            let mut folds: Vec<[i32; 3]> = pending
                .par_iter()
                .flat_map_iter(|&k| {
                    let (l, i, t) = checks[k as usize];
                    let owner = gap.then_some(l as i32);
                    let at = |p: IVec3| -> (DVec3, bool) {
                        match position(p, tries.get(&p).copied().unwrap_or(0), owner) {
                            Some(x) => (x, true),
                            None => (lattice(p), false),
                        }
                    };
                    let t = triangles[i as usize][t as usize];
                    let moved = t.map(at);
                    let normal = view[i as usize];
                    let n = (moved[1].0 - moved[0].0).cross(moved[2].0 - moved[0].0);
                    let folded =
                        moved.iter().any(|m| m.1) && !(n.dot(normal) > FOLD * n.length() && n.length() > 1e-12);
                    let mut keep: Vec<[i32; 3]> = Vec::new();
                    if folded {
                        let movable: Vec<IVec3> = (0..3).filter(|&k| moved[k].1).map(|k| t[k]).collect();
                        let edge: Vec<IVec3> =
                            movable.iter().copied().filter(|p| on[p].0.len() > 1 || on[p].1).collect();
                        keep = if edge.is_empty() { movable } else { edge }.iter().map(|p| p.to_array()).collect();
                    }
                    keep
                })
                .collect();
            folds.sort_unstable();
            folds.dedup();
            for p in &folds {
                *tries.entry(IVec3::from_array(*p)).or_default() += 1;
                if let Some(d) = dirty.as_mut() {
                    d.insert(IVec3::from_array(*p));
                }
            }
            pending = folds.iter().flat_map(|p| corner_of[&IVec3::from_array(*p)].iter().copied()).collect();
            pending.sort_unstable();
            pending.dedup();
        }
        if !placement.checks.beyond_joint_folds() {
            break;
        }
        let at = |p: IVec3, owner: Option<i32>| position(p, tries.get(&p).copied().unwrap_or(0), owner);
        let crossed = crossing_vertices(sides, triangles, &at, lattice, dirty.as_ref(), gap, &placement.checks);
        if crossed.is_empty() {
            break;
        }
        // Later rounds test only triangles with a corner that moved since.
        let mut changed = HashSet::default();
        for p in &crossed {
            *tries.entry(*p).or_default() += 1;
            changed.insert(*p);
        }
        dirty = Some(changed);
        pending = crossed.iter().filter_map(|p| corner_of.get(p)).flatten().copied().collect();
        pending.sort_unstable();
        pending.dedup();
    }
    let mut counts = JointVertices::new();
    for (p, (pairs, _)) in &on {
        let stays = tries.contains_key(p);
        for pair in pairs {
            let c = counts.entry(*pair).or_default();
            if stays {
                c.1 += 1;
            } else {
                c.0 += 1;
            }
        }
    }
    let moves = |owner: Option<i32>| -> HashMap<IVec3, DVec3> {
        on.keys().filter_map(|&p| position(p, tries.get(&p).copied().unwrap_or(0), owner).map(|x| (p, x))).collect()
    };
    let placed = if gap {
        Placed::PerCutter((0..sides.len()).into_par_iter().map(|l| moves(Some(l as i32))).collect())
    } else {
        Placed::Shared(moves(None))
    };
    (placed, counts)
}

/// The moving vertices of every cutter triangle that crosses another
/// triangle, at the positions `at` gives (`None`: the lattice), sorted;
/// with `dirty`, only triangles with a corner in it are tested, and only
/// pairs one of which `checks` reaches.
/// Without a gap the cutters share their positions, and a triangle of one
/// may cross another's (two outer faces where a joint meets the band's
/// rim), so all faces are checked together, each once; with one, each
/// cutter on its own.
fn crossing_vertices(
    sides: &[Vec<(usize, bool)>],
    triangles: &[Vec<[IVec3; 3]>],
    at: &(dyn Fn(IVec3, Option<i32>) -> Option<DVec3> + Sync),
    lattice: &(dyn Fn(IVec3) -> DVec3 + Sync),
    dirty: Option<&HashSet<IVec3>>,
    gap: bool,
    checks: &PlacementChecks,
) -> Vec<IVec3> {
    let crossing = |corners: Vec<[IVec3; 3]>, owner: Option<i32>| -> Vec<IVec3> {
        // Each vertex placed once, not once per triangle corner.
        let mut placed_at: HashMap<IVec3, Option<DVec3>> = HashMap::default();
        let moved: Vec<[Option<DVec3>; 3]> =
            corners.iter().map(|t| t.map(|p| *placed_at.entry(p).or_insert_with(|| at(p, owner)))).collect();
        let placed: Vec<[DVec3; 3]> =
            corners.iter().zip(&moved).map(|(t, m)| [0, 1, 2].map(|k| m[k].unwrap_or_else(|| lattice(t[k])))).collect();
        // Tested: triangles that moved (since the last test, if `dirty`).
        let any: Vec<bool> = moved
            .iter()
            .zip(&corners)
            .map(|(m, t)| m.iter().any(Option::is_some) && dirty.is_none_or(|d| t.iter().any(|p| d.contains(p))))
            .collect();
        let reaches: Vec<bool> = placed.iter().map(|t| checks.reaches(t)).collect();
        crossing_triangles(&placed, &any, &reaches)
            .into_iter()
            .flat_map(|t| (0..3).filter(|&k| moved[t][k].is_some()).map(|k| corners[t][k]).collect::<Vec<_>>())
            .collect()
    };
    let mut out: Vec<IVec3> = if gap {
        sides
            .par_iter()
            .enumerate()
            .flat_map_iter(|(l, side)| {
                let corners = side.iter().flat_map(|&(i, _)| triangles[i].iter().copied()).collect();
                crossing(corners, Some(l as i32))
            })
            .collect()
    } else {
        crossing(triangles.iter().flatten().copied().collect(), None)
    };
    out.sort_unstable_by_key(|p| p.to_array());
    out.dedup();
    out
}

/// The share of its move a vertex makes after `halvings` folds: 1, ½, ¼,
/// then none.
fn share(halvings: u32) -> f64 {
    if halvings >= 3 {
        0.0
    } else {
        0.5f64.powi(halvings as i32)
    }
}

/// Cosine below which a moved triangle counts as folded against the
/// lattice face it came from.
const FOLD: f64 = 1e-6;

const AXES: [DVec3; 3] = [DVec3::X, DVec3::Y, DVec3::Z];
