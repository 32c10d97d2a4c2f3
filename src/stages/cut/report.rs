//! Per-module measures and the partition check of an element.

use super::joint_measures::{measure_joints, JointMeasures};
use super::CutElement;
use crate::foundation::error::Result;
use crate::foundation::mesh::Mesh;
use crate::foundation::solid::{BooleanOp, Solid};
use serde::{Deserialize, Serialize};

/// A neighbouring module and the area of the interface shared with it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Neighbour {
    /// The neighbour's id.
    pub id: usize,
    /// Shared interface area, m².
    pub interface_area_m2: f64,
}

/// Measures of one module.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModuleMeasures {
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
    /// Points where the surface touches itself so closely that single
    /// precision (STL) merges them: 0 unless a sliver could only be joined
    /// that way. The OBJ keeps them apart.
    pub self_contacts: usize,
    /// Modules it shares an interface with.
    pub neighbours: Vec<Neighbour>,
    /// Mean mapped deflection (−1 … 1) of its voxels, when a deflection
    /// field is present.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub deflection_mean: Option<f64>,
    /// Mean mapped deflection of its voxels on an interface with another
    /// module (None without a field or an interface).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub interface_deflection_mean: Option<f64>,
}

/// The partition check of an element.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PartitionCheck {
    /// Element name.
    pub name: String,
    /// Element volume, m³.
    pub volume_m3: f64,
    /// Sum of the module volumes, m³.
    pub modules_volume_sum_m3: f64,
    /// Largest intersection volume of two modules, m³.
    pub max_overlap_m3: f64,
    /// Pieces that were joined to a neighbouring module.
    pub reassigned_fragments: usize,
    /// Vertices merged because single precision cannot tell them apart.
    pub welded_vertices: usize,
    /// Volume of the joint gaps, m³: the element less the union of the
    /// modules (0 without a gap).
    pub joint_volume_m3: f64,
    /// Per joint between two modules, its shape and roughness.
    pub joints: Vec<JointMeasures>,
    /// Set when the interface asked for gave no exact partition and the
    /// element was cut with fine interfaces instead.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub interface_fallback: Option<super::InterfaceFallback>,
    /// For planar joints, the checks their exact placement needed (each
    /// keeps more vertices off their planes): `joints` (their own folds),
    /// `near_element` (also outer folds and crossings near the element),
    /// `everywhere`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub placement_checks: Option<super::CheckLevel>,
}

/// Measures every module, their interfaces (area(a) + area(b) − area(a ∪ b)
/// = twice the shared area) and overlaps, for every pair of modules whose
/// bounding boxes touch.
pub fn measure(name: &str, element: &Mesh, clustered: &CutElement) -> Result<(Vec<ModuleMeasures>, PartitionCheck)> {
    let m = &clustered.modules;
    let element_volume = element.signed_volume();
    let meshes = m.solids.iter().map(Solid::to_mesh).collect::<Result<Vec<_>>>()?;
    let (modules, mut check) = measure_meshes(
        name,
        element_volume,
        &m.solids,
        &meshes,
        &clustered.labels,
        m.reassigned_fragments,
        m.welded_vertices,
    )?;
    if clustered.joint_gap_m > 0.0 {
        let mut union = Solid::empty()?;
        for s in &m.solids {
            union = union.union(s, "the union of the modules")?;
        }
        check.joint_volume_m3 = Solid::from_mesh(element, name)?.difference(&union, "the joint gaps")?.volume();
    }
    let mode = serde_json::to_value(clustered.interface).ok().and_then(|v| v.as_str().map(String::from));
    check.interface_fallback = clustered.fallback;
    check.placement_checks = clustered.placement_checks;
    check.joints = measure_joints(
        &meshes,
        &clustered.joints,
        mode.as_deref().unwrap_or("lattice"),
        clustered.joint_gap_m,
        clustered.voxels.frame.voxel_size,
    );
    Ok((modules, check))
}

/// [`measure`] for any modules of an element: `labels` are their voxels'
/// cluster ids (empty for modules not cut from voxels).
pub fn measure_solids(
    name: &str,
    element_volume: f64,
    solids: &[Solid],
    labels: &[i32],
    reassigned_fragments: usize,
    welded_vertices: usize,
) -> Result<(Vec<ModuleMeasures>, PartitionCheck)> {
    let meshes = solids.iter().map(Solid::to_mesh).collect::<Result<Vec<_>>>()?;
    measure_meshes(name, element_volume, solids, &meshes, labels, reassigned_fragments, welded_vertices)
}

/// [`measure_solids`] with the solids' meshes already made.
fn measure_meshes(
    name: &str,
    element_volume: f64,
    solids: &[Solid],
    meshes: &[Mesh],
    labels: &[i32],
    reassigned_fragments: usize,
    welded_vertices: usize,
) -> Result<(Vec<ModuleMeasures>, PartitionCheck)> {
    let boxes: Vec<_> = meshes.iter().map(|m| m.bounds().expect("non-empty module")).collect();
    let slack = boxes.iter().map(|b| b.diagonal()).fold(0.0, f64::max) * 1e-9;
    let adjacent = crate::foundation::mesh::touching_pairs(meshes, slack);
    let mut reports = Vec::with_capacity(solids.len());
    for (id, s) in solids.iter().enumerate() {
        let b = &boxes[id];
        reports.push(ModuleMeasures {
            id,
            voxels: labels.iter().filter(|&&l| l == id as i32).count(),
            volume_m3: s.volume(),
            surface_area_m2: s.surface_area(),
            bbox_min: b.min.to_array(),
            bbox_max: b.max.to_array(),
            pieces: s.component_count()?,
            self_contacts: super::self_contacts(s)?,
            neighbours: Vec::new(),
            deflection_mean: None,
            interface_deflection_mean: None,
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
    let element = PartitionCheck {
        name: name.to_string(),
        volume_m3: element_volume,
        modules_volume_sum_m3: solids.iter().map(|s| s.volume()).sum(),
        max_overlap_m3: max_overlap,
        reassigned_fragments,
        welded_vertices,
        joint_volume_m3: 0.0,
        joints: Vec::new(),
        interface_fallback: None,
        placement_checks: None,
    };
    Ok((reports, element))
}

/// Sets every module's deflection means from the mapped `field` (one value
/// per voxel of `clustered`).
pub fn add_deflection_means(modules: &mut [ModuleMeasures], clustered: &CutElement, field: &[f32]) {
    let means = crate::stages::fem::field::cluster_means(&clustered.voxels, &clustered.labels, field, modules.len());
    for (m, (mean, interface)) in modules.iter_mut().zip(means) {
        m.deflection_mean = mean;
        m.interface_deflection_mean = interface;
    }
}
