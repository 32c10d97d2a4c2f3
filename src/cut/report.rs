//! Per-module measures and the partition check of an element.

use super::Clustered;
use crate::error::Result;
use crate::solid::{BooleanOp, Solid};
use serde::Serialize;
use std::collections::BTreeSet;

/// A neighbouring module and the area of the interface shared with it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Neighbour {
    /// The neighbour's id.
    pub id: usize,
    /// Shared interface area, m².
    pub interface_area_m2: f64,
}

/// Measures of one module.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModuleReport {
    /// Module id (= cluster id).
    pub id: usize,
    /// Material voxels of its cluster.
    pub voxels: usize,
    /// Volume, m³.
    pub volume_m3: f64,
    /// Surface area, m².
    pub surface_area_m2: f64,
    /// Bounding box, world.
    pub bbox_min: [f64; 3],
    /// Bounding box, world.
    pub bbox_max: [f64; 3],
    /// Connected pieces (1 unless a sliver could not be joined).
    pub pieces: usize,
    /// Modules it shares an interface with.
    pub neighbours: Vec<Neighbour>,
}

/// The partition check of an element.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ElementReport {
    /// Element name.
    pub name: String,
    /// Element volume, m³.
    pub volume_m3: f64,
    /// Sum of the module volumes, m³.
    pub modules_volume_sum_m3: f64,
    /// Largest intersection volume of two neighbouring modules, m³.
    pub max_overlap_m3: f64,
    /// Pieces that were joined to a neighbouring module.
    pub reassigned_fragments: usize,
}

/// Measures every module, their interfaces (area(a) + area(b) − area(a ∪ b)
/// = twice the shared area) and overlaps, for voxel-adjacent clusters.
pub fn measure(name: &str, element_volume: f64, clustered: &Clustered) -> Result<(Vec<ModuleReport>, ElementReport)> {
    let solids: &[Solid] = &clustered.modules.solids;
    let graph = crate::cluster::VoxelGraph::new(&clustered.voxels.coords, clustered.voxels.dims);
    let mut adjacent = BTreeSet::new();
    for v in 0..graph.len() as u32 {
        let a = clustered.labels[v as usize];
        for (u, _) in graph.neighbours(v) {
            let b = clustered.labels[u as usize];
            if a >= 0 && b >= 0 && a != b {
                adjacent.insert((a.min(b) as usize, a.max(b) as usize));
            }
        }
    }
    let mut reports = Vec::with_capacity(solids.len());
    for (id, s) in solids.iter().enumerate() {
        let mesh = s.to_mesh()?;
        let b = mesh.bounds().expect("non-empty module");
        reports.push(ModuleReport {
            id,
            voxels: clustered.labels.iter().filter(|&&l| l == id as i32).count(),
            volume_m3: s.volume(),
            surface_area_m2: s.surface_area(),
            bbox_min: b.min.to_array(),
            bbox_max: b.max.to_array(),
            pieces: s.component_count()?,
            neighbours: Vec::new(),
        });
    }
    let mut max_overlap: f64 = 0.0;
    for &(i, j) in &adjacent {
        let overlap = solids[i].boolean(&solids[j], BooleanOp::Intersection)?.map_or(0.0, |s| s.volume());
        max_overlap = max_overlap.max(overlap);
        let union_area = solids[i].boolean(&solids[j], BooleanOp::Union)?.map_or(0.0, |s| s.surface_area());
        let shared = ((solids[i].surface_area() + solids[j].surface_area() - union_area) / 2.0).max(0.0);
        if shared > 0.0 {
            reports[i].neighbours.push(Neighbour { id: j, interface_area_m2: shared });
            reports[j].neighbours.push(Neighbour { id: i, interface_area_m2: shared });
        }
    }
    reports.iter_mut().for_each(|r| r.neighbours.sort_by_key(|n| n.id));
    let element = ElementReport {
        name: name.to_string(),
        volume_m3: element_volume,
        modules_volume_sum_m3: solids.iter().map(|s| s.volume()).sum(),
        max_overlap_m3: max_overlap,
        reassigned_fragments: clustered.modules.reassigned_fragments,
    };
    Ok((reports, element))
}
