//! Merging vertices that a file format cannot tell apart, and dropping the
//! void surfaces of a solid.

use super::{split_nonmanifold_vertices, Mesh, VertexScalar};
use crate::foundation::union_find::UnionFind;
use glam::DVec3;
use std::collections::HashMap;
use std::hash::Hash;

impl Mesh {
    /// This mesh with the vertices of equal `key` merged into one, placed at
    /// `position(first vertex of the group)`; triangles that collapse are
    /// dropped. Vertices keep the order of their groups' first members;
    /// scalars are the first member's.
    pub fn merged_by<K: Hash + Eq>(&self, key: impl Fn(DVec3) -> K, position: impl Fn(DVec3) -> DVec3) -> Mesh {
        let mut group: HashMap<K, u32> = HashMap::with_capacity(self.positions.len());
        let mut first: Vec<usize> = Vec::new();
        let remap: Vec<u32> = self
            .positions
            .iter()
            .enumerate()
            .map(|(i, &p)| {
                *group.entry(key(p)).or_insert_with(|| {
                    first.push(i);
                    first.len() as u32 - 1
                })
            })
            .collect();
        Mesh {
            positions: first.iter().map(|&i| position(self.positions[i])).collect(),
            triangles: self
                .triangles
                .iter()
                .map(|t| t.map(|i| remap[i as usize]))
                .filter(|t| t[0] != t[1] && t[1] != t[2] && t[2] != t[0])
                .collect(),
            scalars: self
                .scalars
                .iter()
                .map(|s| VertexScalar { name: s.name.clone(), values: first.iter().map(|&i| s.values[i]).collect() })
                .collect(),
        }
    }

    /// Whether the mesh is a closed 2-manifold at its edges and at its
    /// vertices (no two sheets pinched at a point).
    pub fn is_closed_two_manifold(&self) -> bool {
        self.edge_census().is_closed_manifold() && split_nonmanifold_vertices(&mut self.clone()) == 0
    }

    /// For a file that stores `scale × position` in single precision (STL in
    /// millimetres: `scale` 1000): this closed mesh with the vertices that
    /// file would merge merged here (the ends of edges shorter than single
    /// precision resolves, which Boolean operations leave where a cut passes
    /// close to a vertex), so the file is as manifold as the mesh. `None`
    /// when nothing merges, or when the merged mesh would not be a closed
    /// 2-manifold (the surface really touches itself there).
    pub fn welded_to_single_precision(&self, scale: f64) -> Option<Mesh> {
        let mut merged = self.merged_by(|p| (p * scale).as_vec3().to_array().map(f32::to_bits), |p| p);
        merged.drop_fins();
        (merged.positions.len() < self.positions.len() && merged.is_closed_two_manifold()).then_some(merged)
    }

    /// This closed mesh with its vertices at exactly the same position
    /// merged and the zero-thickness fins that leaves dropped: where a
    /// Boolean union leaves two sheets of the surface lying on each other
    /// (a crack of no volume), which any file that merges vertices by
    /// position would make non-manifold. `None` when no two vertices
    /// coincide, or when the result would not be a closed 2-manifold
    /// (the surface really touches itself there).
    pub fn without_pinched_fins(&self) -> Option<Mesh> {
        let mut merged = self.merged_by(|p| p.to_array().map(f64::to_bits), |p| p);
        merged.drop_fins();
        (merged.positions.len() < self.positions.len() && merged.is_closed_two_manifold()).then_some(merged)
    }

    /// Removes every pair of triangles on the same three vertices with
    /// opposite windings: a fin of zero thickness (what a sliver between
    /// two merged vertices flattens into), which bounds no volume.
    fn drop_fins(&mut self) {
        let key = |t: &[u32; 3]| {
            let k = (0..3).min_by_key(|&k| t[k]).expect("three corners");
            [t[k], t[(k + 1) % 3], t[(k + 2) % 3]]
        };
        let mut open: HashMap<[u32; 3], Vec<usize>> = HashMap::new();
        let mut dropped = vec![false; self.triangles.len()];
        for (i, t) in self.triangles.iter().enumerate() {
            let k = key(t);
            let reverse = [k[0], k[2], k[1]];
            match open.get_mut(&reverse).and_then(|v| v.pop()) {
                Some(j) => (dropped[i], dropped[j]) = (true, true),
                None => open.entry(k).or_default().push(i),
            }
        }
        let mut i = 0;
        self.triangles.retain(|_| {
            i += 1;
            !dropped[i - 1]
        });
    }

    /// Signed volume of each vertex-connected surface of this closed mesh,
    /// and the surface of every triangle.
    fn surface_volumes(&self) -> (Vec<f64>, Vec<u32>) {
        let mut surfaces = UnionFind::new(self.positions.len());
        for t in &self.triangles {
            surfaces.union(t[0], t[1]);
            surfaces.union(t[0], t[2]);
        }
        let mut surface_of_root: HashMap<u32, u32> = HashMap::new();
        let mut volumes = Vec::new();
        let mut surface = Vec::with_capacity(self.triangles.len());
        for (t, tri) in self.triangles.iter().enumerate() {
            let r = surfaces.find(tri[0]);
            let s = *surface_of_root.entry(r).or_insert_with(|| {
                volumes.push(0.0);
                volumes.len() as u32 - 1
            });
            // The divergence theorem, about the origin.
            let [a, b, c] = self.corners(t);
            volumes[s as usize] += a.dot(b.cross(c)) / 6.0;
            surface.push(s);
        }
        (volumes, surface)
    }

    /// Pieces of material of this closed mesh: its surfaces that enclose
    /// positive volume (as [`crate::foundation::solid::Solid::component_count`] counts
    /// them, without building a solid).
    pub fn piece_count(&self) -> usize {
        self.surface_volumes().0.iter().filter(|&&v| v > 0.0).count()
    }

    /// This closed mesh without its void surfaces: the vertex-connected
    /// surfaces enclosing negative volume (a solid's inner cavities).
    pub fn without_voids(&self) -> Mesh {
        let n = self.positions.len();
        let (volumes, surface) = self.surface_volumes();
        let keep: Vec<[u32; 3]> =
            self.triangles.iter().zip(&surface).filter(|(_, &s)| volumes[s as usize] >= 0.0).map(|(t, _)| *t).collect();
        if keep.len() == self.triangles.len() {
            return self.clone();
        }
        // Drop the vertices no kept triangle uses.
        let mut used = vec![false; n];
        keep.iter().flatten().for_each(|&v| used[v as usize] = true);
        let mut index = vec![u32::MAX; n];
        let mut positions = Vec::new();
        for v in (0..n).filter(|&v| used[v]) {
            index[v] = positions.len() as u32;
            positions.push(self.positions[v]);
        }
        let scalars = self
            .scalars
            .iter()
            .map(|s| VertexScalar {
                name: s.name.clone(),
                values: (0..n).filter(|&v| used[v]).map(|v| s.values[v]).collect(),
            })
            .collect();
        Mesh { positions, triangles: keep.iter().map(|t| t.map(|v| index[v as usize])).collect(), scalars }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_hollow_box_loses_its_cavity_and_a_near_duplicate_vertex_merges() {
        let outer = crate::foundation::shapes::box_mesh(DVec3::ZERO, DVec3::splat(1.0));
        let inner = crate::foundation::shapes::box_mesh(DVec3::splat(0.4), DVec3::splat(0.6));
        let mut hollow = outer.clone();
        hollow.append(&Mesh {
            positions: inner.positions.clone(),
            triangles: inner.triangles.iter().map(|t| [t[0], t[2], t[1]]).collect(),
            scalars: Vec::new(),
        });
        let solid = hollow.without_voids();
        assert_eq!(solid.triangles.len(), outer.triangles.len());
        assert!((solid.signed_volume() - 1.0).abs() < 1e-12);
        // A corner split into two vertices 1e-9 m apart (a sliver triangle
        // between them): merged at STL millimetres, a closed box again.
        // (Near the origin single precision resolves far below that: the
        // corner at (1, 1, 1).)
        let mut split = outer.clone();
        let corner = split.positions.iter().position(|&p| p == DVec3::ONE).unwrap() as u32;
        split.positions.push(DVec3::ONE + DVec3::splat(1e-9));
        let last = split.positions.len() as u32 - 1;
        let t = split.triangles.iter().position(|t| t.contains(&corner)).unwrap();
        split.triangles[t] = split.triangles[t].map(|v| if v == corner { last } else { v });
        assert!(!split.is_closed_two_manifold());
        let welded = split.welded_to_single_precision(1e3).expect("the two corner copies merge");
        assert!(welded.is_closed_two_manifold());
        assert_eq!(welded.positions.len(), outer.positions.len());
        assert!(outer.welded_to_single_precision(1e3).is_none(), "nothing to merge");
    }

    #[test]
    fn a_triangle_joining_two_surfaces_makes_them_one() {
        // The last triangle's first corner is in neither earlier surface, and
        // both have smaller roots: both must join it (a single parent link
        // per corner would keep only the second).
        let positions = (0..9).map(|i| DVec3::new(i as f64, (i * i) as f64, 0.0)).collect();
        let mesh = Mesh::new(positions, vec![[0, 1, 2], [3, 4, 5], [6, 0, 3]]);
        assert_eq!(mesh.surface_volumes().1, [0, 0, 0]);
    }
}
