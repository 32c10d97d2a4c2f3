//! Stray pieces of a module handed to a neighbour by relabelling the cells
//! under them, so the neighbour's module is cut again in one exact
//! intersection (joining solids afterwards can leave zero-width fins).

use super::labels::{repair_manifold, LabelStore, NONE};
use super::refine::RefinedLabels;
use crate::error::Result;
use crate::grid::GridFrame;
use crate::solid::Solid;
use glam::IVec3;
use std::collections::{BTreeMap, BTreeSet};

/// For every module piece beyond the largest, gives the fine cells of its
/// own cluster that the piece lies in to the cluster most of their face
/// neighbours belong to, then repairs the labels around them. Returns how
/// many cells were given away.
pub(crate) fn relabel_fragments(labels: &mut RefinedLabels, modules: &[Solid], frame: &GridFrame) -> Result<usize> {
    let r = labels.refine;
    let nudge = 1e-3 / r as f64;
    let mut changed_cells = Vec::new();
    for (i, module) in modules.iter().enumerate() {
        let own = i as i32;
        for piece in module.components()?.iter().skip(1) {
            let mesh = piece.to_mesh()?;
            // The cell under each face: its centroid moved a little inward,
            // off the cell boundary an interface face lies on.
            let mut cells = BTreeSet::new();
            for t in 0..mesh.triangles.len() {
                let [a, b, c] = mesh.corners(t);
                let n = (b - a).cross(c - a);
                if n.length() == 0.0 {
                    continue;
                }
                let inside = frame.to_index((a + b + c) / 3.0) - frame.rotation.transpose() * n.normalize() * nudge;
                let f = ((inside + 0.5) * r as f64).floor().as_ivec3();
                if labels.fine_label(f) == own {
                    cells.insert(f.to_array());
                }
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
            let Some((&target, _)) = votes.iter().max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0))) else { continue };
            for f in cells {
                let f = IVec3::from_array(f);
                labels.set_label(f, target)?;
                changed_cells.push(f);
            }
        }
    }
    if !changed_cells.is_empty() {
        let boxes: Vec<(IVec3, IVec3)> = changed_cells.iter().map(|&f| (f - IVec3::ONE, f + IVec3::ONE)).collect();
        repair_manifold(labels, |_| boxes)?;
    }
    Ok(changed_cells.len())
}
