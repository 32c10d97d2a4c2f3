//! Mesh hygiene: repair what can be repaired safely, then validate.
//!
//! Repairs, in order, each counted in [`Repairs`] so nothing is hidden:
//! 1. weld vertices closer than `weld_tolerance_rel` × the element's bounding
//!    box diagonal (STL stores every corner separately);
//! 2. drop triangles that use a vertex twice after welding (zero area);
//! 3. drop vertices no triangle uses;
//! 4. split vertices where separate sheets touch at a point;
//! 5. orient every connected surface consistently, then outward: a surface
//!    nested inside an odd number of others bounds a void and faces inward.
//!
//! Checks, all reported together as [`MeshDefect`]s: finite coordinates,
//! indices in range, size limits, closed (no boundary edges), edge-manifold,
//! orientable, at most 10 000 separate surfaces, and a non-zero enclosed
//! volume. Self-intersections are not checked here; Manifold reports them
//! when the element is first cut.

use super::topology::{triangle_components, triangle_neighbours};
use super::{Element, Mesh};
use crate::foundation::error::{ElementDefects, MeshDefect};
use crate::foundation::predicates::{z_ray_crossing, ZCrossing};
use glam::DVec3;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// Tolerances and limits of hygiene.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HygieneParams {
    /// Weld distance as a fraction of the element's bounding-box diagonal.
    pub weld_tolerance_rel: f64,
    /// Most triangles one element may have.
    pub max_triangles: usize,
    /// Largest bounding-box side an element may have, metres.
    pub max_extent_m: f64,
    /// Enclosed volume below this fraction of the bounding-box volume counts as none.
    pub min_volume_rel: f64,
}

impl Default for HygieneParams {
    fn default() -> Self {
        HygieneParams {
            weld_tolerance_rel: 1e-7,
            max_triangles: 20_000_000,
            max_extent_m: 1_000.0,
            min_volume_rel: 1e-9,
        }
    }
}

/// What hygiene changed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Repairs {
    /// Vertices merged into a coincident one.
    pub welded_vertices: usize,
    /// Triangles dropped because they had zero area after welding.
    pub dropped_degenerate_triangles: usize,
    /// Vertices dropped because no triangle used them.
    pub dropped_unused_vertices: usize,
    /// Vertices duplicated where separate sheets touched at a point.
    pub split_vertices: usize,
    /// Triangles whose winding was reversed.
    pub flipped_triangles: usize,
}

impl Repairs {
    /// One phrase per repair that did something, for people.
    pub fn describe(&self) -> Vec<String> {
        let items = [
            (self.welded_vertices, "coincident vertices welded"),
            (self.dropped_degenerate_triangles, "zero-area triangles dropped"),
            (self.dropped_unused_vertices, "unused vertices dropped"),
            (self.split_vertices, "pinched vertices split"),
            (self.flipped_triangles, "triangles re-oriented"),
        ];
        items.iter().filter(|(n, _)| *n > 0).map(|(n, what)| format!("{n} {what}")).collect()
    }
}

/// Repairs and validates one element's raw mesh.
pub fn prepare_element(name: &str, raw: Mesh, params: &HygieneParams) -> Result<Element, ElementDefects> {
    let fail = |defects: Vec<MeshDefect>| ElementDefects { element: name.to_string(), defects };
    let mut mesh = raw;
    let basic = basic_defects(&mesh, params);
    if !basic.is_empty() {
        return Err(fail(basic));
    }
    let mut repairs = Repairs::default();
    let diagonal = mesh.bounds().map_or(0.0, |b| b.diagonal());
    repairs.welded_vertices = weld(&mut mesh, diagonal * params.weld_tolerance_rel);
    repairs.dropped_degenerate_triangles = drop_degenerate(&mut mesh);
    repairs.dropped_unused_vertices = drop_unused_vertices(&mut mesh);
    if mesh.triangles.is_empty() {
        return Err(fail(vec![MeshDefect::Empty]));
    }

    let census = mesh.edge_census();
    let mut defects = Vec::new();
    if census.boundary_edges > 0 {
        defects.push(MeshDefect::Open { boundary_edges: census.boundary_edges });
    }
    if census.non_manifold_edges > 0 {
        defects.push(MeshDefect::NonManifoldEdges { edges: census.non_manifold_edges });
    }
    if !defects.is_empty() {
        return Err(fail(defects));
    }
    repairs.split_vertices = super::split_nonmanifold_vertices(&mut mesh);
    repairs.flipped_triangles = orient_outward(&mut mesh).map_err(|d| fail(vec![d]))?;

    let volume = mesh.signed_volume();
    let bounds = mesh.bounds().expect("mesh has vertices");
    let box_volume = bounds.size().x * bounds.size().y * bounds.size().z;
    if volume <= params.min_volume_rel * box_volume.max(diagonal.powi(3) * 1e-6) {
        return Err(fail(vec![MeshDefect::ZeroVolume { volume_m3: volume }]));
    }
    Ok(Element { name: name.to_string(), mesh, repairs, bim: None })
}

/// Defects that make every later step meaningless: non-finite or missing
/// vertices, no triangles, over the limits.
fn basic_defects(mesh: &Mesh, params: &HygieneParams) -> Vec<MeshDefect> {
    let mut defects = Vec::new();
    if mesh.triangles.is_empty() {
        defects.push(MeshDefect::Empty);
    }
    let non_finite: Vec<usize> = (0..mesh.positions.len()).filter(|&i| !mesh.positions[i].is_finite()).collect();
    if let Some(&first) = non_finite.first() {
        defects.push(MeshDefect::NonFiniteVertex { count: non_finite.len(), first });
    }
    let n = mesh.positions.len();
    let bad: Vec<(usize, u32)> = mesh
        .triangles
        .iter()
        .enumerate()
        .flat_map(|(t, tri)| tri.iter().filter(|&&i| i as usize >= n).map(move |&i| (t, i)))
        .collect();
    if let Some(&(triangle, index)) = bad.first() {
        defects.push(MeshDefect::IndexOutOfRange { count: bad.len(), triangle, index: index as u64, vertices: n });
    }
    if mesh.triangles.len() > params.max_triangles {
        defects.push(MeshDefect::TooManyTriangles { triangles: mesh.triangles.len(), limit: params.max_triangles });
    }
    if non_finite.is_empty() {
        if let Some(b) = mesh.bounds() {
            let extent = b.size().max_element();
            if extent > params.max_extent_m {
                defects.push(MeshDefect::TooLarge { extent_m: extent, limit_m: params.max_extent_m });
            }
        }
    }
    defects
}

/// Merges vertices within `tolerance` of an earlier vertex; returns how many.
pub(crate) fn weld(mesh: &mut Mesh, tolerance: f64) -> usize {
    // A degenerate element (all vertices in one point) has no size to be
    // relative to: weld exact duplicates only, on a unit grid.
    let tolerance = if tolerance > 0.0 { tolerance } else { 0.0 };
    let cell = if tolerance > 0.0 { tolerance } else { 1.0 };
    // Keys from the lowest corner: coordinates far from the origin (1e14)
    // would saturate i64 and fall into one cell.
    let min = mesh.bounds().map_or(DVec3::ZERO, |b| b.min);
    let key = |p: DVec3| ((p - min) / cell).floor().as_i64vec3().to_array();
    let mut cells: HashMap<[i64; 3], Vec<u32>> = HashMap::with_capacity(mesh.positions.len());
    let mut remap = Vec::with_capacity(mesh.positions.len());
    let mut kept: Vec<u32> = Vec::new();
    for (i, &p) in mesh.positions.iter().enumerate() {
        let k = key(p);
        let mut found = None;
        'search: for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let probe = [k[0].saturating_add(dx), k[1].saturating_add(dy), k[2].saturating_add(dz)];
                    for &j in cells.get(&probe).into_iter().flatten() {
                        if mesh.positions[kept[j as usize] as usize].distance(p) <= tolerance {
                            found = Some(j);
                            break 'search;
                        }
                    }
                }
            }
        }
        let index = found.unwrap_or_else(|| {
            kept.push(i as u32);
            let j = kept.len() as u32 - 1;
            cells.entry(k).or_default().push(j);
            j
        });
        remap.push(index);
    }
    let welded = mesh.positions.len() - kept.len();
    if welded > 0 {
        reindex(mesh, &kept, &remap);
    }
    welded
}

/// Keeps vertices `kept` (old indices, in new order) and maps triangle corners
/// through `remap` (old index → new index).
fn reindex(mesh: &mut Mesh, kept: &[u32], remap: &[u32]) {
    mesh.positions = kept.iter().map(|&i| mesh.positions[i as usize]).collect();
    for s in &mut mesh.scalars {
        s.values = kept.iter().map(|&i| s.values[i as usize]).collect();
    }
    for tri in &mut mesh.triangles {
        *tri = tri.map(|i| remap[i as usize]);
    }
}

fn drop_degenerate(mesh: &mut Mesh) -> usize {
    let before = mesh.triangles.len();
    mesh.triangles.retain(|[a, b, c]| a != b && b != c && a != c);
    before - mesh.triangles.len()
}

fn drop_unused_vertices(mesh: &mut Mesh) -> usize {
    let mut used = vec![false; mesh.positions.len()];
    mesh.triangles.iter().flatten().for_each(|&i| used[i as usize] = true);
    let kept: Vec<u32> = (0..mesh.positions.len() as u32).filter(|&i| used[i as usize]).collect();
    let dropped = mesh.positions.len() - kept.len();
    if dropped > 0 {
        let mut remap = vec![u32::MAX; mesh.positions.len()];
        kept.iter().enumerate().for_each(|(new, &old)| remap[old as usize] = new as u32);
        reindex(mesh, &kept, &remap);
    }
    dropped
}

/// Makes windings consistent within each connected surface, then points each
/// surface outward (inward for the boundary of a void). Returns the number of
/// triangles flipped.
fn orient_outward(mesh: &mut Mesh) -> Result<usize, MeshDefect> {
    let neighbours = triangle_neighbours(mesh);
    let (component, count) = triangle_components(&neighbours);
    if count > MAX_SHELLS {
        return Err(MeshDefect::TooManyShells { shells: count, limit: MAX_SHELLS });
    }
    let mut flip = vec![false; mesh.triangles.len()];
    let mut seen = vec![false; mesh.triangles.len()];
    let mut stack = Vec::new();
    for start in 0..mesh.triangles.len() {
        if seen[start] {
            continue;
        }
        seen[start] = true;
        stack.push(start);
        while let Some(t) = stack.pop() {
            for &(n, same_direction) in &neighbours[t] {
                // Neighbours must run along their shared edge in opposite directions.
                let n_flip = flip[t] ^ same_direction;
                if !seen[n as usize] {
                    seen[n as usize] = true;
                    flip[n as usize] = n_flip;
                    stack.push(n as usize);
                } else if flip[n as usize] != n_flip {
                    return Err(MeshDefect::NonOrientable { triangle: n as usize });
                }
            }
        }
    }
    for (tri, &f) in mesh.triangles.iter_mut().zip(&flip) {
        if f {
            tri.swap(1, 2);
        }
    }
    // Now orient each component by its sign of volume and its nesting depth.
    let mut volume = vec![0.0; count];
    let origin = mesh.bounds().expect("non-empty").center();
    for t in 0..mesh.triangles.len() {
        let [a, b, c] = mesh.corners(t);
        volume[component[t] as usize] += (a - origin).dot((b - origin).cross(c - origin));
    }
    let depth = nesting_depths(mesh, &component, count);
    let mut flipped = flip.iter().filter(|&&f| f).count();
    for t in 0..mesh.triangles.len() {
        let c = component[t] as usize;
        let want_positive = depth[c] % 2 == 0;
        if (volume[c] > 0.0) != want_positive {
            mesh.triangles[t].swap(1, 2);
            flipped = if flip[t] { flipped - 1 } else { flipped + 1 };
        }
    }
    Ok(flipped)
}

/// Most separate closed surfaces (shells) one element may have: finding
/// which shells nest in which takes time growing with the square of their
/// number.
const MAX_SHELLS: usize = 10_000;

/// For each component, how many other components enclose it (exact parity of
/// a vertical ray from a point on its largest triangle). Memory grows with
/// the triangles, not with the square of the components: only components
/// whose bounding box holds a probe point are tested against it.
fn nesting_depths(mesh: &Mesh, component: &[u32], count: usize) -> Vec<usize> {
    if count == 1 {
        return vec![0];
    }
    let mut probe = vec![(f64::NEG_INFINITY, DVec3::ZERO); count];
    let mut boxes = vec![(DVec3::INFINITY, DVec3::NEG_INFINITY); count];
    // Triangles of each component, contiguous (a counting sort).
    let mut start = vec![0usize; count + 1];
    for (t, &c) in component.iter().enumerate() {
        let (area, c) = (mesh.triangle_area(t), c as usize);
        let [a, b, cc] = mesh.corners(t);
        if area > probe[c].0 {
            probe[c] = (area, (a + b + cc) / 3.0);
        }
        boxes[c].0 = boxes[c].0.min(a).min(b).min(cc);
        boxes[c].1 = boxes[c].1.max(a).max(b).max(cc);
        start[c + 1] += 1;
    }
    for c in 0..count {
        start[c + 1] += start[c];
    }
    let mut next = start.clone();
    let mut triangles = vec![0u32; component.len()];
    for (t, &c) in component.iter().enumerate() {
        triangles[next[c as usize]] = t as u32;
        next[c as usize] += 1;
    }
    let mut by_min_x: Vec<usize> = (0..count).collect();
    by_min_x.sort_by(|&a, &b| boxes[a].0.x.total_cmp(&boxes[b].0.x));
    (0..count)
        .map(|c| {
            let p = probe[c].1;
            // A triangle the upward ray crosses holds p in its xy extent and reaches above it.
            let candidates = by_min_x.partition_point(|&o| boxes[o].0.x <= p.x);
            by_min_x[..candidates]
                .iter()
                .filter(|&&o| {
                    let (lo, hi) = boxes[o];
                    o != c && p.x <= hi.x && (lo.y..=hi.y).contains(&p.y) && p.z <= hi.z
                })
                .filter(|&&o| {
                    let crossings = triangles[start[o]..start[o + 1]]
                        .iter()
                        .filter(|&&t| z_ray_crossing(mesh.corners(t as usize), p) == ZCrossing::Above)
                        .count();
                    crossings % 2 == 1
                })
                .count()
        })
        .collect()
}
