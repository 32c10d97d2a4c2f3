//! Cutters from voxel clusters, and exact module extraction with Manifold.
//!
//! **Input → output:** an element mesh, its [`Voxelization`] and a cluster id
//! (with its distance to the cluster's source) per voxel → labelled cells
//! ([`extend_labels`], [`repair_checkerboards`]) → optionally finer labels
//! near interfaces ([`RefinedLabels`]), conformed to the element so that no
//! cluster's cells inside it fall apart → one closed cutter mesh per cluster
//! ([`cutters`], interfaces optionally smoothed) → modules = element ∩
//! cutter ([`extract_modules`]), pieces still cut off a module handed to a
//! neighbour through the labels and cut again.
//!
//! Cutters must cover the whole element, including the sliver between the
//! voxel staircase and the true surface, so labels are first extended
//! outward through a band of empty cells around the material. Cutters tile
//! that band without overlaps or gaps, and neighbouring cutters share their
//! interface triangles (smoothing moves a shared vertex in both), so the
//! modules partition the element exactly: their volumes sum to the
//! element's, their outer faces are the element's own faces.
//!
//! A cutter is a closed 2-manifold only if no cluster's cells touch
//! themselves across an edge or at a corner alone; the label repair removes
//! every such configuration, at both resolutions.

pub mod baseline;
mod cutter;
mod extract;
mod fragments;
mod labels;
mod lattice;
mod refine;
pub mod report;
mod surface;

pub use baseline::{random_line_modules, BaselineParams};
pub use cutter::cutters;
pub use extract::{extract_modules, self_contacts, CutModules};
use extract::{finish_modules, intersect_all};
pub use labels::{extend_labels, repair_checkerboards, LabelledCells, NONE};
pub use refine::RefinedLabels;

use crate::foundation::error::Result;
use crate::foundation::mesh::Mesh;
use crate::stages::voxel::Voxelization;
use serde::{Deserialize, Serialize};

/// How module interfaces are shaped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Interface {
    /// Voxel faces at the clustering resolution.
    Voxel,
    /// Voxel faces, re-derived `refine` times finer next to interfaces.
    #[default]
    Fine,
    /// [`Interface::Fine`] interfaces smoothed: every vertex inside an
    /// interface between two clusters moves toward its neighbours, the same
    /// vertex in both clusters' cutters.
    Smooth,
}

/// Settings of the cutting stage.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CutParams {
    /// Empty cells around the material that cutters reach into.
    pub band: u32,
    /// Interface shape.
    pub interface: Interface,
    /// Fine cells per voxel edge for [`Interface::Fine`] and
    /// [`Interface::Smooth`].
    pub refine: u32,
    /// Laplacian smoothing steps for [`Interface::Smooth`].
    pub smoothing_steps: u32,
}

impl Default for CutParams {
    fn default() -> Self {
        CutParams { band: 2, interface: Interface::Fine, refine: 4, smoothing_steps: 10 }
    }
}

/// An element cut into modules: the cut stage's result.
pub struct CutElement {
    /// The voxels, in the element's own frame.
    pub voxels: Voxelization,
    /// Cluster id per material voxel, after the label repair.
    pub labels: Vec<i32>,
    /// The modules, one per cluster.
    pub modules: CutModules,
    /// Triangles of all cutters together.
    pub cutter_triangles: usize,
    /// Voxels (or band cells) split into fine cells.
    pub refined_cells: usize,
}

/// Cuts `element` into `clusters` modules along the voxel clusters
/// `labels` (one per voxel of `voxels`, with `distance` to the cluster's
/// source in voxels).
pub fn cut_element(
    element: &Mesh,
    voxels: Voxelization,
    labels: &[i32],
    distance: &[f32],
    clusters: usize,
    params: &CutParams,
    name: &str,
) -> Result<CutElement> {
    let frame = &voxels.frame;
    let smoothing = smoothing_steps(params);
    let mut refined = cut_labels(element, &voxels, labels, distance, params)?;
    let mut meshes = cutters(&refined, clusters, frame, smoothing);
    let mut solids = intersect_all(element, &meshes, &(0..clusters).collect::<Vec<_>>(), name)?;
    // Pieces cut off their module go to a neighbour through the labels, and
    // the modules whose cutters changed are cut again.
    for _pass in 0..FRAGMENT_PASSES {
        if fragments::relabel_fragments(&mut refined, &solids, frame)? == 0 {
            break;
        }
        let next = cutters(&refined, clusters, frame, smoothing);
        let redo: Vec<usize> = (0..clusters).filter(|&i| next[i] != meshes[i]).collect();
        for (i, s) in redo.iter().zip(intersect_all(element, &next, &redo, name)?) {
            solids[*i] = s;
        }
        meshes = next;
    }
    let modules = finish_modules(element, solids)?;
    let labels = voxels.coords.iter().map(|&c| refined.cell_label(c)).collect();
    Ok(CutElement {
        voxels,
        labels,
        modules,
        cutter_triangles: meshes.iter().map(|m| m.triangles.len()).sum(),
        refined_cells: refined.refined_cells(),
    })
}

/// Passes that conform the fine labels to the element (see `surface`):
/// the repair after the first can leave a few new islands.
const CONFORM_PASSES: usize = 2;

/// The cutters [`cut_element`] intersects the element with first, before
/// any fragment pass (the benchmark's reference intersects these).
pub fn first_cutters(
    element: &Mesh,
    voxels: &Voxelization,
    labels: &[i32],
    distance: &[f32],
    clusters: usize,
    params: &CutParams,
) -> Result<Vec<Mesh>> {
    Ok(cutters(
        &cut_labels(element, voxels, labels, distance, params)?,
        clusters,
        &voxels.frame,
        smoothing_steps(params),
    ))
}

/// Labelled cells, refined near interfaces and conformed to the element.
fn cut_labels(
    element: &Mesh,
    voxels: &Voxelization,
    labels: &[i32],
    distance: &[f32],
    params: &CutParams,
) -> Result<RefinedLabels> {
    let mut cells = extend_labels(voxels, labels, distance, params.band);
    repair_checkerboards(&mut cells)?;
    let refine = if params.interface == Interface::Voxel { 1 } else { params.refine };
    let mut refined = RefinedLabels::refined(&cells, refine)?;
    surface::conform_to_surface(&mut refined, &cells, element, &voxels.frame, CONFORM_PASSES)?;
    Ok(refined)
}

fn smoothing_steps(params: &CutParams) -> u32 {
    if params.interface == Interface::Smooth {
        params.smoothing_steps
    } else {
        0
    }
}

/// Label passes that hand module pieces to neighbours; pieces left after
/// them are joined as solids.
const FRAGMENT_PASSES: usize = 4;
