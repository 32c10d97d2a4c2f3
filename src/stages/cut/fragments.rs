//! Stray pieces of a module handed to a neighbour by relabelling the cells
//! under them, so the neighbour's module is cut again in one exact
//! intersection (joining solids afterwards can leave zero-width fins).

use super::labels::{repair_manifold, LabelStore, NONE};
use super::refine::RefinedLabels;
use crate::foundation::bvh::{Containment, TriangleBvh};
use crate::foundation::error::Result;
use crate::foundation::grid::GridFrame;
use crate::foundation::solid::Solid;
use crate::stages::cluster::majority_label;
use glam::{DVec3, IVec3};

/// Largest box of fine cells searched for cells inside a piece.
const MAX_FILL: i64 = 1 << 18;
use std::collections::{BTreeMap, BTreeSet};

/// For every module piece beyond the largest, gives the fine cells of its
/// own cluster that the piece lies in to the cluster most of their face
/// neighbours belong to, then repairs the labels around them. Returns how
/// many cells were given away.
pub(crate) fn relabel_fragments(labels: &mut RefinedLabels, modules: &[Solid], frame: &GridFrame) -> Result<usize> {
    let r = labels.refine;
    let nudge = 1e-3 / r as f64;
    // The fine cells of cluster `own` under each face of `piece` (the face
    // centroid moved a little inward, off the cell boundary an interface
    // face lies on), plus every cell of `own` whose centre lies inside the piece.
    let cells_under = |piece: &Solid, own: i32| -> Result<BTreeSet<[i32; 3]>> {
        let mesh = piece.to_mesh()?;
        let fine_cell = |x: DVec3| ((x + 0.5) * r as f64).floor().as_ivec3();
        let mut cells = BTreeSet::new();
        let (mut lo, mut hi) = (IVec3::MAX, IVec3::MIN);
        for t in 0..mesh.triangles.len() {
            let [a, b, c] = mesh.corners(t);
            for p in [a, b, c] {
                let f = fine_cell(frame.to_index(p));
                lo = lo.min(f);
                hi = hi.max(f);
            }
            let n = (b - a).cross(c - a);
            if n.length() == 0.0 {
                continue;
            }
            let f = fine_cell(frame.to_index((a + b + c) / 3.0) - frame.rotation.transpose() * n.normalize() * nudge);
            if labels.fine_label(f) == own {
                cells.insert(f.to_array());
            }
        }
        let span = (hi - lo + 1).as_i64vec3();
        if span.x * span.y * span.z <= MAX_FILL {
            let bvh = TriangleBvh::new(&mesh);
            for x in lo.x..=hi.x {
                for y in lo.y..=hi.y {
                    for z in lo.z..=hi.z {
                        let f = IVec3::new(x, y, z);
                        if labels.fine_label(f) != own {
                            continue;
                        }
                        let centre = frame.to_world((f.as_dvec3() + 0.5) / r as f64 - 0.5);
                        if bvh.contains(centre) == Containment::Inside {
                            cells.insert(f.to_array());
                        }
                    }
                }
            }
        }
        Ok(cells)
    };
    let mut moves: Vec<(BTreeSet<[i32; 3]>, i32, i32)> = Vec::new();
    for (i, module) in modules.iter().enumerate() {
        let own = i as i32;
        let pieces = module.components()?;
        if pieces.len() < 2 {
            continue;
        }
        // Cells the main piece also passes through stay: moving them would
        // cut the main piece instead.
        let main = cells_under(&pieces[0], own)?;
        for piece in &pieces[1..] {
            let cells: BTreeSet<[i32; 3]> = cells_under(piece, own)?.difference(&main).copied().collect();
            if cells.is_empty() {
                continue;
            }
            let mut votes: BTreeMap<i32, usize> = BTreeMap::new();
            for f in &cells {
                let f = IVec3::from_array(*f);
                for d in [IVec3::X, IVec3::NEG_X, IVec3::Y, IVec3::NEG_Y, IVec3::Z, IVec3::NEG_Z] {
                    let l = labels.fine_label(f + d);
                    if l != own && l != NONE && l >= 0 && !cells.contains(&(f + d).to_array()) {
                        *votes.entry(l).or_default() += 1;
                    }
                }
            }
            let Some(target) = majority_label(votes) else { continue };
            moves.push((cells, own, target));
        }
    }
    let mut changed_cells = Vec::new();
    for (cells, _, target) in moves {
        for f in cells {
            let f = IVec3::from_array(f);
            labels.set_label(f, target)?;
            changed_cells.push(f);
        }
    }
    if !changed_cells.is_empty() {
        let boxes: Vec<(IVec3, IVec3)> = changed_cells.iter().map(|&f| (f - IVec3::ONE, f + IVec3::ONE)).collect();
        repair_manifold(labels, |_| boxes)?;
    }
    Ok(changed_cells.len())
}
