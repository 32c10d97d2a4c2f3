//! From the best variant to exact modules: the kernel cuts its clusters,
//! and each module's figures are taken again from its exact mesh.

use super::{run_variants, AgentParams, Limits, Run, VariantMetrics};
use crate::foundation::error::Result;
use crate::foundation::mbb::{minimum_bounding_box, MbbParams};
use crate::foundation::mesh::Mesh;
use crate::stages::cut::{cut_element, Clustered, CutParams};
use crate::stages::voxel::{voxelize, VoxelParams, Voxelization};
use serde::Serialize;

/// An element modularized by agents.
pub struct Modularized {
    /// The exact modules and the voxels they were cut from.
    pub clustered: Clustered,
    /// The best variant's run.
    pub run: Run,
    /// Every variant's figures.
    pub variants: Vec<VariantMetrics>,
    /// The best variant's index.
    pub best: usize,
}

/// A module's figures from its exact mesh.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ExactFigures {
    /// Volume × density, kg.
    pub mass_kg: f64,
    /// Longest side of its minimum bounding box, m.
    pub dimension_m: f64,
    /// Within the (real, not the steering) limits.
    pub within_limits: bool,
}

/// The element's voxels in its own minimum-bounding-box frame.
pub fn voxelize_element(element: &Mesh, params: &VoxelParams) -> Result<Voxelization> {
    let mbb = minimum_bounding_box(&element.positions, &MbbParams::default())?;
    voxelize(element, Some(&mbb), params)
}

/// Runs `variants` seeded variants on `voxels` of `element` and cuts the
/// best one's clusters exactly.
pub fn modularize_element(
    element: &Mesh,
    voxels: Voxelization,
    field: Option<&[f32]>,
    params: &AgentParams,
    variants: usize,
    cut: &CutParams,
    name: &str,
) -> Result<Modularized> {
    let (mut runs, metrics, best) = run_variants(&voxels, field, params, variants, name)?;
    let run = runs.swap_remove(best);
    let clustered = cut_run(element, voxels, &run, params.modules, cut, name)?;
    Ok(Modularized { clustered, run, variants: metrics, best })
}

/// Cuts the clusters of `run` (on `voxels` of `element`) exactly.
pub fn cut_run(
    element: &Mesh,
    voxels: Voxelization,
    run: &Run,
    modules: usize,
    cut: &CutParams,
    name: &str,
) -> Result<Clustered> {
    let c = cut_element(element, &voxels, &run.labels, &run.distance, modules, cut, name)?;
    Ok(Clustered {
        voxels,
        labels: c.labels,
        modules: c.modules,
        cutter_triangles: c.cutter_triangles,
        refined_cells: c.refined_cells,
    })
}

/// Mass, dimension and the limits check of every module of `clustered`.
pub fn exact_figures(clustered: &Clustered, density_kg_m3: f64, limits: &Limits) -> Result<Vec<ExactFigures>> {
    clustered
        .modules
        .solids
        .iter()
        .map(|s| {
            let mesh = s.to_mesh()?;
            let mass = s.volume() * density_kg_m3;
            let dimension = minimum_bounding_box(&mesh.positions, &MbbParams::default())?.extents.max_element();
            let within =
                mass <= limits.max_mass_kg && mass >= limits.min_mass_kg && dimension <= limits.max_dimension_m;
            Ok(ExactFigures { mass_kg: mass, dimension_m: dimension, within_limits: within })
        })
        .collect()
}
