//! Cutters from voxel clusters, and exact module extraction with Manifold.
//!
//! **Input → output:** an element mesh, its [`Voxelization`] and a cluster id
//! per voxel → one closed cutter mesh per cluster ([`cluster_cutters`]) →
//! modules = element ∩ cutter ([`extract_modules`]).
//!
//! Cutters must cover the whole element, including the sliver between the
//! voxel staircase and the true surface, so labels are first extended
//! outward through a band of empty cells ([`extend_labels`]) around the
//! material. Cutters then tile that band without overlaps, so the modules
//! partition the element exactly: their volumes sum to the element's, their
//! outer faces are the element's own faces.
//!
//! A cutter is the boundary of its cells: one quad per cell face that borders
//! another cluster or the outside, two triangles each, vertices on the
//! lattice. Where two cells of one cluster touch only along an edge or at a
//! corner, their sheets get separate vertices ([`split_sheets`] with the cell
//! as owner), which Manifold needs to accept the cutter. One configuration
//! cannot be separated that way: two cells of a cluster diagonal across an
//! edge, whose sheets also meet around the edge's ends (the surface passes
//! the edge twice). [`repair_checkerboards`] removes every such diagonal
//! pair first by giving one of the two other cells around the edge to the
//! cluster, so a cluster boundary never passes an edge twice.

pub mod baseline;
pub mod report;

pub use baseline::{random_line_modules, BaselineParams, Clustered};

use crate::error::Result;
use crate::grid::GridFrame;
use crate::mesh::{split_sheets, Mesh};
use crate::solid::Solid;
use crate::voxel::Voxelization;
use glam::IVec3;
use rayon::prelude::*;
use std::collections::{HashMap, HashSet, VecDeque};

/// Labelled cells of a padded index box: the material's voxels plus a band
/// of empty cells, each with a cluster id.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelledCells {
    /// Cell coordinates (may be negative: the band reaches outside the
    /// voxelization's index box).
    pub coords: Vec<IVec3>,
    /// Cluster id per cell.
    pub labels: Vec<i32>,
}

/// Extends cluster labels from the material's voxels to every empty cell
/// within `band` steps (26-neighbour) of the material, each taking the label
/// of the material voxel it was reached from (breadth first, deterministic).
pub fn extend_labels(voxels: &Voxelization, labels: &[i32], band: u32) -> LabelledCells {
    let pad = band as i32 + 1;
    let dims = voxels.dims.as_ivec3() + IVec3::splat(2 * pad);
    let cell = |c: IVec3| {
        let q = c + IVec3::splat(pad);
        (q.x as usize * dims.y as usize + q.y as usize) * dims.z as usize + q.z as usize
    };
    let mut label = vec![i32::MIN; (dims.x * dims.y * dims.z) as usize];
    let mut depth = vec![0u32; label.len()];
    let mut queue = VecDeque::new();
    for (c, &l) in voxels.coords.iter().zip(labels) {
        label[cell(*c)] = l;
        queue.push_back(*c);
    }
    let mut coords = voxels.coords.clone();
    let mut out_labels = labels.to_vec();
    while let Some(c) = queue.pop_front() {
        let (l, d) = (label[cell(c)], depth[cell(c)]);
        if d == band {
            continue;
        }
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let q = c + IVec3::new(dx, dy, dz);
                    if q.cmplt(IVec3::splat(-pad + 1)).any() || q.cmpge(voxels.dims.as_ivec3() + IVec3::splat(pad - 1)).any() {
                        continue;
                    }
                    if label[cell(q)] == i32::MIN {
                        label[cell(q)] = l;
                        depth[cell(q)] = d + 1;
                        coords.push(q);
                        out_labels.push(l);
                        queue.push_back(q);
                    }
                }
            }
        }
    }
    LabelledCells { coords, labels: out_labels }
}

/// Removes every "checkerboard" edge — two cells of cluster X diagonal
/// across an edge, the two other cells not in X. Each fix lowers one cell's
/// label: an other cell with a higher label (or none) joins X; otherwise
/// one of X's two cells joins the lower of the other labels. Labels only
/// ever decrease, so the repair ends; cells are scanned in a fixed order, so
/// it is deterministic. Cells that get a label without having one (only
/// within one cell of the band) are added. Returns how many cells changed.
///
/// The repair moves single cells between neighbouring clusters, so a
/// cluster can lose its 26-connectivity where it touched itself only across
/// such an edge.
pub fn repair_checkerboards(cells: &mut LabelledCells) -> Result<usize> {
    const NONE: i32 = i32::MAX;
    let lo = cells.coords.iter().fold(IVec3::splat(i32::MAX), |a, c| a.min(*c)) - IVec3::ONE;
    let hi = cells.coords.iter().fold(IVec3::splat(i32::MIN), |a, c| a.max(*c)) + IVec3::splat(2);
    let dims = hi - lo;
    let at = |c: IVec3| {
        let q = c - lo;
        (q.x as usize * dims.y as usize + q.y as usize) * dims.z as usize + q.z as usize
    };
    let mut label = vec![NONE; (dims.x * dims.y * dims.z) as usize];
    let mut slot = vec![u32::MAX; label.len()];
    for (i, (c, &l)) in cells.coords.iter().zip(&cells.labels).enumerate() {
        // Cells of no cluster (negative labels) count as empty.
        label[at(*c)] = if l < 0 { NONE } else { l };
        slot[at(*c)] = i as u32;
    }
    let mut set = |cells: &mut LabelledCells, label: &mut Vec<i32>, q: IVec3, l: i32| {
        label[at(q)] = l;
        if slot[at(q)] == u32::MAX {
            slot[at(q)] = cells.coords.len() as u32;
            cells.coords.push(q);
            cells.labels.push(l);
        } else {
            cells.labels[slot[at(q)] as usize] = l;
        }
    };
    let axes = [(IVec3::Y, IVec3::Z), (IVec3::Z, IVec3::X), (IVec3::X, IVec3::Y)];
    let mut changed = 0;
    loop {
        let mut fixes = 0;
        for x in lo.x..hi.x - 1 {
            for y in lo.y..hi.y - 1 {
                for z in lo.z..hi.z - 1 {
                    let c = IVec3::new(x, y, z);
                    for (u, v) in axes {
                        let square = [c, c + u, c + u + v, c + v];
                        for (p, r) in [(0usize, 1usize), (1, 0)] {
                            let l = square.map(|q| label[at(q)]);
                            let x_label = l[p];
                            if x_label == NONE || l[p + 2] != x_label || l[r] == x_label || l[r + 2] == x_label {
                                continue;
                            }
                            if l[r] > x_label {
                                set(cells, &mut label, square[r], x_label);
                            } else if l[r + 2] > x_label {
                                set(cells, &mut label, square[r + 2], x_label);
                            } else {
                                set(cells, &mut label, square[p], l[r].min(l[r + 2]));
                            }
                            fixes += 1;
                        }
                    }
                }
            }
        }
        // Corners: within each 2×2×2 block, a cluster's cells (and the other
        // cells) must be face-connected, or the boundary pinches at the centre.
        for x in lo.x..hi.x - 1 {
            for y in lo.y..hi.y - 1 {
                for z in lo.z..hi.z - 1 {
                    let base = IVec3::new(x, y, z);
                    let block: [IVec3; 8] = std::array::from_fn(|i| base + IVec3::new((i & 1) as i32, ((i >> 1) & 1) as i32, ((i >> 2) & 1) as i32));
                    let l = block.map(|q| label[at(q)]);
                    if let Some((cell, new_label)) = pinch_fix(&l) {
                        set(cells, &mut label, block[cell], new_label);
                        fixes += 1;
                    }
                }
            }
        }
        changed += fixes;
        if fixes == 0 {
            return Ok(changed);
        }
    }
}

/// Face-connected groups of the block cells (bit i = cell i, cells indexed
/// by bits x, y, z) selected by `mask`.
fn block_components(mask: u8) -> u32 {
    let mut seen = 0u8;
    let mut count = 0;
    for start in 0..8 {
        if mask & (1 << start) == 0 || seen & (1 << start) != 0 {
            continue;
        }
        count += 1;
        let mut stack = vec![start];
        seen |= 1 << start;
        while let Some(c) = stack.pop() {
            for bit in [1, 2, 4] {
                let n = c ^ bit;
                if mask & (1 << n) != 0 && seen & (1 << n) == 0 {
                    seen |= 1 << n;
                    stack.push(n);
                }
            }
        }
    }
    count
}

/// For a 2×2×2 block of labels, a relabelling that removes a pinch of some
/// cluster (its cells, or the cells around it, in more than one
/// face-connected group), lowering one label: a cell with a higher label
/// joins the cluster, else one of the cluster's cells takes the lowest
/// other label in the block.
fn pinch_fix(l: &[i32; 8]) -> Option<(usize, i32)> {
    const NONE: i32 = i32::MAX;
    let mut clusters: Vec<i32> = l.iter().copied().filter(|&x| x != NONE).collect();
    clusters.sort_unstable();
    clusters.dedup();
    for x in clusters {
        let mask = (0..8).filter(|&i| l[i] == x).fold(0u8, |m, i| m | (1 << i));
        if block_components(mask) <= 1 && block_components(!mask) <= 1 {
            continue;
        }
        if let Some(i) = (0..8).find(|&i| l[i] > x) {
            return Some((i, x));
        }
        let lowest = l.iter().copied().filter(|&y| y != x).min()?;
        let i = (0..8).find(|&i| l[i] == x)?;
        return Some((i, lowest));
    }
    None
}

const FACES: [(IVec3, [IVec3; 4]); 6] = [
    // Outward direction and the face's four lattice corners (offsets from the
    // cell's min corner), counter-clockwise seen from outside.
    (IVec3::new(-1, 0, 0), [IVec3::new(0, 0, 0), IVec3::new(0, 0, 1), IVec3::new(0, 1, 1), IVec3::new(0, 1, 0)]),
    (IVec3::new(1, 0, 0), [IVec3::new(1, 0, 0), IVec3::new(1, 1, 0), IVec3::new(1, 1, 1), IVec3::new(1, 0, 1)]),
    (IVec3::new(0, -1, 0), [IVec3::new(0, 0, 0), IVec3::new(1, 0, 0), IVec3::new(1, 0, 1), IVec3::new(0, 0, 1)]),
    (IVec3::new(0, 1, 0), [IVec3::new(0, 1, 0), IVec3::new(0, 1, 1), IVec3::new(1, 1, 1), IVec3::new(1, 1, 0)]),
    (IVec3::new(0, 0, -1), [IVec3::new(0, 0, 0), IVec3::new(0, 1, 0), IVec3::new(1, 1, 0), IVec3::new(1, 0, 0)]),
    (IVec3::new(0, 0, 1), [IVec3::new(0, 0, 1), IVec3::new(1, 0, 1), IVec3::new(1, 1, 1), IVec3::new(0, 1, 1)]),
];

/// The closed boundary mesh (world coordinates) of the cells `members`.
pub fn cells_mesh(members: &[IVec3], frame: &GridFrame) -> Mesh {
    let set: std::collections::HashSet<IVec3> = members.iter().copied().collect();
    let mut vertex: HashMap<IVec3, u32> = HashMap::new();
    let mut mesh = Mesh::default();
    let mut owner = Vec::new();
    for (id, &c) in members.iter().enumerate() {
        for (dir, corners) in FACES {
            if set.contains(&(c + dir)) {
                continue;
            }
            let idx = corners.map(|o| {
                let lattice = c + o;
                *vertex.entry(lattice).or_insert_with(|| {
                    // Cell c spans [c - ½, c + ½] in index space.
                    mesh.positions.push(frame.to_world(lattice.as_dvec3() - 0.5));
                    mesh.positions.len() as u32 - 1
                })
            });
            // Split the quad along the diagonal through its smallest lattice
            // corner: the neighbouring cluster's cutter then splits the shared
            // face the same way, so the two faces coincide exactly even where
            // rounding leaves the four corners not quite coplanar.
            let lattice = corners.map(|o| (c + o).to_array());
            let first = (0..4).min_by_key(|&k| lattice[k]).unwrap();
            if first % 2 == 0 {
                mesh.triangles.push([idx[0], idx[1], idx[2]]);
                mesh.triangles.push([idx[0], idx[2], idx[3]]);
            } else {
                mesh.triangles.push([idx[0], idx[1], idx[3]]);
                mesh.triangles.push([idx[1], idx[2], idx[3]]);
            }
            owner.extend([id as u32, id as u32]);
        }
    }
    split_sheets(&mut mesh, Some(&owner));
    mesh
}

/// One cutter mesh per cluster id `0..clusters`, from labelled cells.
pub fn cluster_cutters(cells: &LabelledCells, clusters: usize, frame: &GridFrame) -> Vec<Mesh> {
    let mut members = vec![Vec::new(); clusters];
    for (c, &l) in cells.coords.iter().zip(&cells.labels) {
        if l >= 0 && (l as usize) < clusters {
            members[l as usize].push(*c);
        }
    }
    members.par_iter().map(|m| cells_mesh(m, frame)).collect()
}

/// Modules cut from an element.
pub struct Modules {
    /// One solid per cluster, in cluster order; each one connected piece.
    pub solids: Vec<Solid>,
    /// Pieces that were cut off their own module and joined to a neighbour.
    pub reassigned_fragments: usize,
}

/// The modules: element ∩ each cutter, exact, then every piece a module has
/// beyond its largest joined to the neighbouring module it shares most
/// interface vertices with. A module whose cutter misses the element is an
/// error naming it.
pub fn extract_modules(element: &Mesh, cutters: &[Mesh], name: &str) -> Result<Modules> {
    let cut: Vec<Result<Solid>> = cutters
        .par_iter()
        .enumerate()
        .map(|(i, cutter)| {
            let context = format!("{name}: module {i}");
            let element = Solid::from_mesh(element, name)?;
            let cutter = Solid::from_mesh(cutter, &format!("{context} cutter"))?;
            element.intersection(&cutter, &context)
        })
        .collect();
    // Intersections leave some edges far below a millimetre; collapsed, the
    // modules survive single-precision files (STL) and slicers unchanged.
    let tolerance = element.bounds().map_or(0.0, |b| b.diagonal() * 1e-6).max(1e-6);
    let solids = cut
        .into_iter()
        .enumerate()
        .map(|(i, s)| {
            let simplified = s?.simplified(tolerance)?;
            if simplified.is_empty() {
                return Err(crate::error::Error::EmptyResult { context: format!("{name}: module {i} (thinner than {tolerance:.1e} m)") });
            }
            Ok(simplified)
        })
        .collect::<Result<Vec<_>>>()?;
    reassign_fragments(solids)
}

fn vertex_keys(solid: &Solid) -> Result<HashSet<[u64; 3]>> {
    Ok(solid.to_mesh()?.positions.iter().map(|p| p.to_array().map(f64::to_bits)).collect())
}

/// Joins every piece of a module beyond its largest to a neighbour: the
/// other modules are ranked by how many of the piece's vertices they share,
/// and the first whose union with the piece is one connected solid (so they
/// touch across a face, not only along an edge) takes it. A piece no
/// neighbour can take stays with its module, which then reports two pieces.
fn reassign_fragments(modules: Vec<Solid>) -> Result<Modules> {
    let mut keep = Vec::with_capacity(modules.len());
    let mut fragments = Vec::new();
    for (i, m) in modules.iter().enumerate() {
        let mut parts = m.components()?.into_iter();
        keep.push(parts.next().expect("a non-empty solid has a component"));
        fragments.extend(parts.map(|p| (i, p)));
    }
    let mut keys = keep.iter().map(vertex_keys).collect::<Result<Vec<_>>>()?;
    let mut reassigned = 0;
    // A piece may only touch another piece that finds its home later: retry
    // until a pass places nothing.
    loop {
        let mut left = Vec::new();
        let before = fragments.len();
        for (owner, fragment) in fragments {
            let own = vertex_keys(&fragment)?;
            let mut ranked: Vec<(usize, usize)> = (0..keep.len())
                .filter(|&j| j != owner)
                .map(|j| (own.intersection(&keys[j]).count(), j))
                .collect();
            ranked.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
            let mut placed = false;
            for (_, j) in ranked {
                let joined = keep[j].union(&fragment, "joining a fragment")?;
                if joined.component_count()? == 1 {
                    keep[j] = joined;
                    keys[j] = vertex_keys(&keep[j])?;
                    reassigned += 1;
                    placed = true;
                    break;
                }
            }
            if !placed {
                left.push((owner, fragment));
            }
        }
        let stuck = left.len() == before;
        fragments = left;
        if stuck || fragments.is_empty() {
            break;
        }
    }
    for (owner, fragment) in fragments {
        keep[owner] = keep[owner].union(&fragment, "keeping a fragment")?;
    }
    Ok(Modules { solids: keep, reassigned_fragments: reassigned })
}
