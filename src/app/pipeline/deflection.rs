//! Where an element's deflection comes from: an imported result for this
//! element, else the built-in analysis, else none. The one selection every
//! command uses (`run`, `analyse`, `cluster`, `modularize`).

use crate::app::config::{DeflectionConfig, DeflectionSource};
use crate::foundation::error::Result;
use crate::stages::fem::{self, import, VoxelField};
use crate::stages::voxel::Voxelization;
use glam::DVec3;
use serde::Serialize;

/// An element's deflection on its voxels, and where it came from.
pub struct Deflection {
    /// The field on the voxels.
    pub field: VoxelField,
    /// `built-in` or the imported file.
    pub source: String,
    /// The built-in analysis' figures (absent for imported results).
    pub analysis: Option<AnalysisFigures>,
}

/// What the built-in analysis reports besides the field.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AnalysisFigures {
    /// Largest displacement magnitude at a node, m.
    pub max_deflection_m: f64,
    /// Where, world coordinates, m.
    pub max_at: [f64; 3],
    /// Conjugate-gradient iterations.
    pub iterations: usize,
    /// Relative residual of the result.
    pub relative_residual: f64,
    /// Multigrid levels.
    pub multigrid_levels: usize,
    /// Total applied load, N (world axes), self-weight included.
    pub total_load_n: [f64; 3],
}

/// The deflection of `element` on `voxels` as `config` selects it.
pub fn deflection_field(voxels: &Voxelization, config: &DeflectionConfig, element: &str) -> Result<Option<Deflection>> {
    if let Some(imported) = config.imported.get(element) {
        let points = import::read_points(&imported.file, imported.property.as_deref())?;
        let field = import::voxel_values(voxels, &points, &imported.file, element)?;
        return Ok(Some(Deflection { field, source: imported.file.display().to_string(), analysis: None }));
    }
    Ok(match config.source {
        DeflectionSource::Builtin => {
            let (problem, solution, field) = fem::analyse(voxels, &config.analysis, element)?;
            let (node, u) = solution
                .displacement
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.length().total_cmp(&b.1.length()))
                .expect("an analysed element has nodes");
            let total = problem.forces.chunks(3).fold(DVec3::ZERO, |s, f| s + DVec3::new(f[0], f[1], f[2]));
            let c = solution.convergence;
            let analysis = AnalysisFigures {
                max_deflection_m: u.length(),
                max_at: problem.nodes[node].to_array(),
                iterations: c.iterations,
                relative_residual: c.relative_residual,
                multigrid_levels: c.levels,
                total_load_n: total.to_array(),
            };
            Some(Deflection { field, source: "built-in".into(), analysis: Some(analysis) })
        }
        DeflectionSource::None => None,
    })
}
