//! Edge and vertex topology: edge census, triangle adjacency, components and
//! the splitting of vertices where separate surface sheets touch.

use super::Mesh;
use crate::foundation::union_find::UnionFind;

/// How the triangles of a mesh share edges.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EdgeCensus {
    /// Edges used by exactly one triangle.
    pub boundary_edges: usize,
    /// Edges used by more than two triangles.
    pub non_manifold_edges: usize,
    /// Edges used by two triangles that run along it in the same direction.
    pub misoriented_edges: usize,
}

impl EdgeCensus {
    /// True for a closed, edge-manifold, consistently oriented mesh.
    pub fn is_closed_manifold(&self) -> bool {
        self.boundary_edges == 0 && self.non_manifold_edges == 0 && self.misoriented_edges == 0
    }
}

/// One triangle side: undirected edge key, triangle, and whether the triangle
/// runs along it from the smaller to the larger vertex index.
#[derive(Clone, Copy)]
struct Side {
    lo: u32,
    hi: u32,
    triangle: u32,
    forward: bool,
}

/// All triangle sides sorted by edge, so that the sides of one edge are a run.
fn sorted_sides(mesh: &Mesh) -> Vec<Side> {
    let mut sides = Vec::with_capacity(mesh.triangles.len() * 3);
    for (t, tri) in mesh.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            sides.push(Side { lo: a.min(b), hi: a.max(b), triangle: t as u32, forward: a < b });
        }
    }
    sides.sort_unstable_by_key(|s| (s.lo, s.hi, s.triangle));
    sides
}

fn edge_runs(sides: &[Side]) -> impl Iterator<Item = &[Side]> {
    sides.chunk_by(|a, b| a.lo == b.lo && a.hi == b.hi)
}

impl Mesh {
    /// Counts boundary, non-manifold and misoriented edges.
    pub fn edge_census(&self) -> EdgeCensus {
        let sides = sorted_sides(self);
        let mut census = EdgeCensus { boundary_edges: 0, non_manifold_edges: 0, misoriented_edges: 0 };
        for run in edge_runs(&sides) {
            match run {
                [_] => census.boundary_edges += 1,
                [a, b] => census.misoriented_edges += usize::from(a.forward == b.forward),
                _ => census.non_manifold_edges += 1,
            }
        }
        census
    }

    /// Connected surfaces (edge-connected triangle sets) of a closed
    /// edge-manifold mesh: a solid with a void has two.
    pub fn surface_count(&self) -> usize {
        triangle_components(&triangle_neighbours(self)).1
    }
}

/// Per triangle, its neighbour across each edge and whether both run along
/// that edge in the same direction (so one of them must flip). Only valid for
/// edge-manifold closed meshes, where every edge has exactly two sides.
pub(crate) fn triangle_neighbours(mesh: &Mesh) -> Vec<Vec<(u32, bool)>> {
    let sides = sorted_sides(mesh);
    let mut neighbours = vec![Vec::with_capacity(3); mesh.triangles.len()];
    for run in edge_runs(&sides) {
        if let [a, b] = run {
            let same = a.forward == b.forward;
            neighbours[a.triangle as usize].push((b.triangle, same));
            neighbours[b.triangle as usize].push((a.triangle, same));
        }
    }
    neighbours
}

/// Connected components of triangles through shared edges: a component index
/// per triangle, numbered in order of first triangle.
pub(crate) fn triangle_components(neighbours: &[Vec<(u32, bool)>]) -> (Vec<u32>, usize) {
    let mut component = vec![u32::MAX; neighbours.len()];
    let mut count = 0;
    let mut stack = Vec::new();
    for start in 0..neighbours.len() {
        if component[start] != u32::MAX {
            continue;
        }
        component[start] = count as u32;
        stack.push(start);
        while let Some(t) = stack.pop() {
            for &(n, _) in &neighbours[t] {
                if component[n as usize] == u32::MAX {
                    component[n as usize] = count as u32;
                    stack.push(n as usize);
                }
            }
        }
        count += 1;
    }
    (component, count)
}

/// Duplicates every vertex where two or more surface sheets meet at a point
/// (a "bow-tie" or pinch vertex), one copy per fan of triangles connected
/// through edges at that vertex. Returns how many vertices were added.
///
/// Positions stay where they are, so the shape does not change; the mesh
/// becomes vertex-manifold, which Manifold and MeshLab require. The first fan
/// (by lowest triangle corner) keeps the original index, so the result is
/// deterministic. Per-vertex scalars are copied to the new vertices.
pub fn split_nonmanifold_vertices(mesh: &mut Mesh) -> usize {
    split_sheets(mesh, None)
}

/// Like [`split_nonmanifold_vertices`], and also separates sheets along
/// edges used by more than two triangles: across such an edge only triangles
/// with the same `owner` (for a voxel surface: the voxel they bound) stay
/// connected. Two voxels of one cluster that touch only along an edge or at
/// a corner thus get separate vertices there, and the surface is manifold.
pub fn split_sheets(mesh: &mut Mesh, owner: Option<&[u32]>) -> usize {
    let corner = |t: u32, v: u32, mesh: &Mesh| -> u32 {
        let k = mesh.triangles[t as usize].iter().position(|&x| x == v).expect("vertex in triangle");
        t * 3 + k as u32
    };
    let mut fans = UnionFind::new(mesh.triangles.len() * 3);
    let sides = sorted_sides(mesh);
    for run in edge_runs(&sides) {
        for (i, a) in run.iter().enumerate() {
            for b in &run[i + 1..] {
                let linked = match owner {
                    Some(owner) if run.len() > 2 => owner[a.triangle as usize] == owner[b.triangle as usize],
                    _ => i == 0,
                };
                if linked {
                    for v in [a.lo, a.hi] {
                        fans.union(corner(a.triangle, v, mesh), corner(b.triangle, v, mesh));
                    }
                }
            }
        }
    }
    // For each vertex, the fan root that keeps the original index.
    let mut keeper = vec![u32::MAX; mesh.positions.len()];
    let mut copy_of_root: std::collections::HashMap<u32, u32> = Default::default();
    let mut added = 0;
    for c in 0..mesh.triangles.len() as u32 * 3 {
        let (t, k) = ((c / 3) as usize, (c % 3) as usize);
        let v = mesh.triangles[t][k];
        let root = fans.find(c);
        if keeper[v as usize] == u32::MAX {
            keeper[v as usize] = root;
        }
        if keeper[v as usize] == root {
            continue;
        }
        let new_index = *copy_of_root.entry(root).or_insert_with(|| {
            added += 1;
            mesh.positions.push(mesh.positions[v as usize]);
            for s in &mut mesh.scalars {
                let value = s.values[v as usize];
                s.values.push(value);
            }
            mesh.positions.len() as u32 - 1
        });
        mesh.triangles[t][k] = new_index;
    }
    added
}
