//! The random-line baseline (the paper's Figure 4): K seeded random paths
//! inside the element as cluster sources, then voxel clustering, cutters and
//! exact extraction.

use super::{cut_element, CutElement, CutParams};
use crate::foundation::error::{Error, Result};
use crate::foundation::mesh::Mesh;
use crate::stages::cluster::{geodesic_clusters, make_face_connected, shortest_path, VoxelGraph};
use crate::stages::voxel::{voxelize_element, VoxelParams};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Settings of a baseline clustering.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BaselineParams {
    /// Number of modules.
    pub modules: usize,
    /// RNG seed for the random lines.
    pub seed: u64,
    /// Voxelization.
    pub voxel: VoxelParams,
    /// Cutting.
    pub cut: CutParams,
}

/// Cuts `element` along clusters grown from `modules` random paths: each
/// path is the shortest voxel path between two seeded random voxels of the
/// element, so it stays inside the material.
pub fn random_line_modules(element: &Mesh, name: &str, params: &BaselineParams) -> Result<CutElement> {
    let voxels = voxelize_element(element, &params.voxel)?;
    if voxels.coords.len() < params.modules.max(1) * 2 {
        return Err(Error::Clustering {
            element: name.to_string(),
            problem: crate::foundation::error::ClusteringProblem::TooFewVoxels {
                voxels: voxels.coords.len(),
                modules: params.modules,
                voxel_size_m: params.voxel.voxel_size,
                needed: params.modules.max(1) * 2,
            },
        });
    }
    let graph = VoxelGraph::new(&voxels.coords, voxels.dims);
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    let mut sources: Vec<Vec<u32>> = Vec::with_capacity(params.modules);
    let mut used = vec![false; graph.len()];
    let mut attempts = 0;
    while sources.len() < params.modules {
        attempts += 1;
        if attempts > 1000 * params.modules {
            return Err(Error::Clustering {
                element: name.to_string(),
                problem: crate::foundation::error::ClusteringProblem::SourcePaths {
                    modules: params.modules,
                    attempts: attempts - 1,
                },
            });
        }
        let (a, b) = (rng.random_range(0..graph.len() as u32), rng.random_range(0..graph.len() as u32));
        // Pieces of an element that are not connected through voxels cannot
        // share a path; a path must bring at least one new voxel, or its
        // cluster would be empty.
        if let Some(path) = shortest_path(&graph, a, b) {
            let fresh: Vec<u32> = path.into_iter().filter(|&v| !used[v as usize]).collect();
            if !fresh.is_empty() {
                fresh.iter().for_each(|&v| used[v as usize] = true);
                sources.push(fresh);
            }
        }
    }
    let clustering = geodesic_clusters(&graph, &sources)?;
    let mut labels = clustering.labels;
    let unreached = labels.iter().filter(|&&l| l < 0).count();
    if unreached > 0 {
        return Err(Error::Clustering {
            element: name.to_string(),
            problem: crate::foundation::error::ClusteringProblem::Unreached {
                voxels: unreached,
                voxel_size_m: params.voxel.voxel_size,
            },
        });
    }
    make_face_connected(&graph, &mut labels);
    let distance: Vec<f32> = clustering.distance.iter().map(|&d| d as f32 / 10.0).collect();
    cut_element(element, voxels, &labels, &distance, params.modules, &params.cut, name)
}
