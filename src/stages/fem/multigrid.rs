//! The stiffness operator on a voxel hierarchy, matrix-free, and a
//! geometric multigrid V-cycle on it.
//!
//! Level 0 is the voxel mesh itself. Level l+1 has one element per 2³ block
//! of level-l elements; its element matrix is the Galerkin product
//! `Σ Pᵀ K_child P` over the children present (P: trilinear interpolation),
//! so a partly filled coarse element is exactly as stiff as the material
//! in it, and supports carry down without extra rules. Element matrices
//! are shared: each is identified by its children's matrices, so an
//! interior block at any level uses the same one.
//!
//! Fixed dofs have zero rows and columns in every element matrix and an
//! identity row in the operator. All loops are parallel over nodes or
//! elements with outputs in fixed order, so results do not depend on the
//! thread count.

use super::hex8::ElementMatrix;
use glam::IVec3;
use rayon::prelude::*;
use std::collections::HashMap;

pub(crate) const NONE: u32 = u32::MAX;

/// Packs non-negative lattice coordinates (< 2²¹) into one sortable key.
pub(crate) fn key(c: IVec3) -> u64 {
    ((c.x as u64) << 42) | ((c.y as u64) << 21) | c.z as u64
}

pub(crate) fn corner(a: usize) -> IVec3 {
    IVec3::new((a & 1) as i32, ((a >> 1) & 1) as i32, ((a >> 2) & 1) as i32)
}

/// One level of the hierarchy.
pub(crate) struct Level {
    /// Element coordinates, sorted by key.
    pub elements: Vec<IVec3>,
    /// Node coordinates (element `e` has corners `elements[e] + corner(a)`), sorted by key.
    pub nodes: Vec<IVec3>,
    /// Node of each element corner.
    pub corners: Vec<[u32; 8]>,
    /// For each node, the element whose corner `a` it is (or [`NONE`]).
    pub incident: Vec<[u32; 8]>,
    /// Element matrix of each element.
    pub matrix: Vec<u32>,
    pub matrices: Vec<ElementMatrix>,
    /// Per dof: fixed (identity row).
    pub fixed: Vec<bool>,
    /// Per dof: 1 / diagonal.
    pub inv_diag: Vec<f64>,
}

fn sorted_unique(mut keys: Vec<u64>) -> Vec<u64> {
    keys.par_sort_unstable();
    keys.dedup();
    keys
}

fn unkey(k: u64) -> IVec3 {
    let m = (1u64 << 21) - 1;
    IVec3::new((k >> 42) as i32, ((k >> 21) & m) as i32, (k & m) as i32)
}

impl Level {
    /// Nodes and connectivity of elements at `elements` (sorted by key);
    /// no matrices yet.
    pub fn with_elements(elements: Vec<IVec3>) -> Level {
        let node_keys = sorted_unique(elements.iter().flat_map(|&e| (0..8).map(move |a| key(e + corner(a)))).collect());
        let find = |k: u64| node_keys.binary_search(&k).expect("corner is a node") as u32;
        let corners: Vec<[u32; 8]> =
            elements.par_iter().map(|&e| std::array::from_fn(|a| find(key(e + corner(a))))).collect();
        let nodes = node_keys.into_par_iter().map(unkey).collect();
        Level::with_connectivity(elements, nodes, corners)
    }

    /// A level from connectivity already built (as [`Level::with_elements`] builds it).
    pub fn with_connectivity(elements: Vec<IVec3>, nodes: Vec<IVec3>, corners: Vec<[u32; 8]>) -> Level {
        let mut incident = vec![[NONE; 8]; nodes.len()];
        for (e, c) in corners.iter().enumerate() {
            for a in 0..8 {
                incident[c[a] as usize][a] = e as u32;
            }
        }
        Level {
            elements,
            nodes,
            corners,
            incident,
            matrix: Vec::new(),
            matrices: Vec::new(),
            fixed: Vec::new(),
            inv_diag: Vec::new(),
        }
    }

    /// The finest level of `connectivity` (one element per voxel), all
    /// elements with stiffness `k`, bit c of `fixed_mask[n]` fixing
    /// component c of node n.
    pub fn finest(connectivity: Level, k: &ElementMatrix, fixed_mask: &[u8]) -> Level {
        let mut level = connectivity;
        assert_eq!(fixed_mask.len(), level.nodes.len());
        // One matrix per pattern of fixed dofs among an element's 24.
        let pattern =
            |c: &[u32; 8]| -> u32 { (0..8).fold(0u32, |m, a| m | (fixed_mask[c[a] as usize] as u32 & 7) << (3 * a)) };
        let mut ids: HashMap<u32, u32> = HashMap::new();
        let mut matrices = Vec::new();
        level.matrix = level
            .corners
            .iter()
            .map(|c| {
                let p = pattern(c);
                *ids.entry(p).or_insert_with(|| {
                    let mut m = *k;
                    for d in (0..24).filter(|d| p >> d & 1 == 1) {
                        for j in 0..24 {
                            m[24 * d + j] = 0.0;
                            m[24 * j + d] = 0.0;
                        }
                    }
                    matrices.push(m);
                    matrices.len() as u32 - 1
                })
            })
            .collect();
        level.matrices = matrices;
        level.fixed = fixed_mask.iter().flat_map(|&m| (0..3).map(move |c| m >> c & 1 == 1)).collect();
        level.finish_diagonal();
        level
    }

    /// The next coarser level and the interpolation from it to this one.
    pub fn coarsen(&self) -> (Level, Prolongation) {
        let parents = sorted_unique(self.elements.par_iter().map(|&e| key(e.div_euclid(IVec3::splat(2)))).collect());
        let elements: Vec<IVec3> = parents.into_par_iter().map(unkey).collect();
        let mut coarse = Level::with_elements(elements);
        let fine_keys: Vec<u64> = self.elements.iter().map(|&e| key(e)).collect();
        let children: Vec<[u32; 8]> = coarse
            .elements
            .par_iter()
            .map(|&c| {
                std::array::from_fn(|o| {
                    fine_keys.binary_search(&key(2 * c + corner(o))).map_or(NONE, |i| self.matrix[i])
                })
            })
            .collect();
        let mut ids: HashMap<[u32; 8], u32> = HashMap::new();
        let mut unique: Vec<[u32; 8]> = Vec::new();
        coarse.matrix = children
            .iter()
            .map(|ch| {
                *ids.entry(*ch).or_insert_with(|| {
                    unique.push(*ch);
                    unique.len() as u32 - 1
                })
            })
            .collect();
        coarse.matrices = unique.par_iter().map(|ch| galerkin(ch, &self.matrices)).collect();
        coarse.fixed = vec![false; 3 * coarse.nodes.len()];
        coarse.finish_diagonal();
        // A coarse dof that only moves fixed fine dofs has a zero row: fix it.
        for d in 0..coarse.inv_diag.len() {
            if !coarse.inv_diag[d].is_finite() {
                coarse.fixed[d] = true;
                coarse.inv_diag[d] = 1.0;
            }
        }
        let p = Prolongation::new(self, &coarse);
        (coarse, p)
    }

    fn finish_diagonal(&mut self) {
        let (incident, matrices, matrix) = (&self.incident, &self.matrices, &self.matrix);
        self.inv_diag = (0..self.nodes.len())
            .into_par_iter()
            .flat_map_iter(|n| {
                let inc = incident[n];
                (0..3).map(move |c| -> f64 {
                    (0..8)
                        .filter(|&a| inc[a] != NONE)
                        .map(|a| matrices[matrix[inc[a] as usize] as usize][25 * (3 * a + c)])
                        .sum()
                })
            })
            .collect::<Vec<f64>>()
            .into_iter()
            .zip(&self.fixed)
            .map(|(d, &fixed)| if fixed { 1.0 } else { 1.0 / d })
            .collect();
    }

    pub fn dofs(&self) -> usize {
        3 * self.nodes.len()
    }

    /// y = A x.
    pub fn apply(&self, x: &[f64], y: &mut [f64], scratch: &mut Vec<[f64; 24]>) {
        scratch.resize(self.elements.len(), [0.0; 24]);
        scratch.par_iter_mut().enumerate().for_each(|(e, out)| {
            let c = &self.corners[e];
            let mut xe = [0.0; 24];
            for a in 0..8 {
                let n = 3 * c[a] as usize;
                xe[3 * a..3 * a + 3].copy_from_slice(&x[n..n + 3]);
            }
            let k = &self.matrices[self.matrix[e] as usize];
            for (i, o) in out.iter_mut().enumerate() {
                let row = &k[24 * i..24 * i + 24];
                *o = row.iter().zip(&xe).map(|(a, b)| a * b).sum();
            }
        });
        y.par_chunks_mut(3).enumerate().for_each(|(n, yn)| {
            let inc = &self.incident[n];
            let mut s = [0.0; 3];
            for a in 0..8 {
                if inc[a] != NONE {
                    let out = &scratch[inc[a] as usize];
                    for c in 0..3 {
                        s[c] += out[3 * a + c];
                    }
                }
            }
            for c in 0..3 {
                yn[c] = if self.fixed[3 * n + c] { x[3 * n + c] } else { s[c] };
            }
        });
    }

    /// The operator as a dense matrix (for the coarsest level).
    pub fn dense(&self) -> Vec<f64> {
        let n = self.dofs();
        let mut a = vec![0.0; n * n];
        for (e, c) in self.corners.iter().enumerate() {
            let k = &self.matrices[self.matrix[e] as usize];
            for i in 0..24 {
                let gi = 3 * c[i / 3] as usize + i % 3;
                for j in 0..24 {
                    let gj = 3 * c[j / 3] as usize + j % 3;
                    a[gi * n + gj] += k[24 * i + j];
                }
            }
        }
        for d in 0..n {
            if self.fixed[d] {
                a[d * n + d] = 1.0;
            }
        }
        a
    }
}

/// Interpolation weight of coarse corner `b` at fine offset `t` (0, 1 or 2
/// fine cells from the coarse cell's low corner) along one axis.
fn weight(t: i32, b: i32) -> f64 {
    (1.0 - (t as f64 / 2.0 - b as f64).abs()).max(0.0)
}

/// Σ over children `o` of Pₒᵀ K P, with P the trilinear interpolation
/// from the coarse cube's 8 corners to child `o`'s 8 corners.
fn galerkin(children: &[u32; 8], fine: &[ElementMatrix]) -> ElementMatrix {
    let mut out = [0.0; 576];
    for (o, &child) in children.iter().enumerate() {
        if child == NONE {
            continue;
        }
        let k = &fine[child as usize];
        // s[a][b]: weight of coarse corner b at the child's corner a.
        let s: [[f64; 8]; 8] = std::array::from_fn(|a| {
            let t = corner(o) + corner(a);
            std::array::from_fn(|b| {
                let cb = corner(b);
                weight(t.x, cb.x) * weight(t.y, cb.y) * weight(t.z, cb.z)
            })
        });
        // K·P first (24 × 24), then Pᵀ·(K·P).
        let mut kp = [0.0; 576];
        for i in 0..24 {
            for b in 0..8 {
                for c in 0..3 {
                    kp[24 * i + 3 * b + c] =
                        (0..8).filter(|&a| s[a][b] != 0.0).map(|a| k[24 * i + 3 * a + c] * s[a][b]).sum();
                }
            }
        }
        for b in 0..8 {
            for c in 0..3 {
                for j in 0..24 {
                    out[24 * (3 * b + c) + j] +=
                        (0..8).filter(|&a| s[a][b] != 0.0).map(|a| s[a][b] * kp[24 * (3 * a + c) + j]).sum::<f64>();
                }
            }
        }
    }
    out
}

/// Trilinear interpolation from a coarse level's nodes to a fine level's.
pub(crate) struct Prolongation {
    /// Per fine node: up to 8 (coarse node, weight), [`NONE`]-padded.
    from: Vec<[(u32, f64); 8]>,
    /// Per coarse node: the fine nodes it reaches, with weights (CSR).
    to_start: Vec<u32>,
    to: Vec<(u32, f64)>,
}

impl Prolongation {
    fn new(fine: &Level, coarse: &Level) -> Prolongation {
        let coarse_keys: Vec<u64> = coarse.elements.iter().map(|&e| key(e)).collect();
        let from: Vec<[(u32, f64); 8]> = (0..fine.nodes.len())
            .into_par_iter()
            .map(|n| {
                let a = (0..8).find(|&a| fine.incident[n][a] != NONE).expect("a node has an element");
                let element = fine.elements[fine.incident[n][a] as usize];
                let parent = element.div_euclid(IVec3::splat(2));
                let ce = coarse_keys.binary_search(&key(parent)).expect("parent exists");
                let t = fine.nodes[n] - 2 * parent;
                let mut out = [(NONE, 0.0); 8];
                let mut k = 0;
                for b in 0..8 {
                    let cb = corner(b);
                    let w = weight(t.x, cb.x) * weight(t.y, cb.y) * weight(t.z, cb.z);
                    if w > 0.0 {
                        out[k] = (coarse.corners[ce][b], w);
                        k += 1;
                    }
                }
                out
            })
            .collect();
        let mut pairs: Vec<(u32, u32, f64)> = from
            .iter()
            .enumerate()
            .flat_map(|(f, ws)| ws.iter().filter(|w| w.0 != NONE).map(move |&(c, w)| (c, f as u32, w)))
            .collect();
        pairs.par_sort_unstable_by_key(|p| (p.0, p.1));
        let mut to_start = vec![0u32; coarse.nodes.len() + 1];
        for p in &pairs {
            to_start[p.0 as usize + 1] += 1;
        }
        for i in 0..coarse.nodes.len() {
            to_start[i + 1] += to_start[i];
        }
        Prolongation { from, to_start, to: pairs.into_iter().map(|p| (p.1, p.2)).collect() }
    }

    /// fine += P · coarse, fixed fine dofs untouched.
    pub fn add_to_fine(&self, coarse: &[f64], fine: &mut [f64], fine_fixed: &[bool]) {
        fine.par_chunks_mut(3).enumerate().for_each(|(n, f)| {
            for &(c, w) in &self.from[n] {
                if c == NONE {
                    break;
                }
                for k in 0..3 {
                    if !fine_fixed[3 * n + k] {
                        f[k] += w * coarse[3 * c as usize + k];
                    }
                }
            }
        });
    }

    /// coarse = Pᵀ · fine (fixed fine dofs count as zero), fixed coarse dofs zero.
    pub fn restrict(&self, fine: &[f64], fine_fixed: &[bool], coarse: &mut [f64], coarse_fixed: &[bool]) {
        coarse.par_chunks_mut(3).enumerate().for_each(|(c, out)| {
            let mut s = [0.0; 3];
            for &(f, w) in &self.to[self.to_start[c] as usize..self.to_start[c + 1] as usize] {
                for k in 0..3 {
                    let d = 3 * f as usize + k;
                    if !fine_fixed[d] {
                        s[k] += w * fine[d];
                    }
                }
            }
            for k in 0..3 {
                out[k] = if coarse_fixed[3 * c + k] { 0.0 } else { s[k] };
            }
        });
    }
}
