//! Seeded variants of one modularization, run in parallel and ranked.
//!
//! Variant v runs with seed `seed + v`. Ranking: fewest modules outside
//! their limits first, then fewest modules (an adaptive count differs from
//! variant to variant), then least total print path, then least mean
//! interface deflection, then seed. The Pareto front is taken over
//! (violations, modules, total print path, mean interface deflection).

use super::{modularize, AgentParams, Run, StopReason};
use crate::foundation::error::Result;
use crate::stages::voxel::Voxelization;
use rayon::prelude::*;
use serde::Serialize;

/// The figures of one variant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct VariantMetrics {
    /// Its seed.
    pub seed: u64,
    /// Whether it reached an equilibrium.
    pub converged: bool,
    /// Why it stopped.
    pub stop_reason: StopReason,
    /// The step it settled at.
    pub settled_step: usize,
    /// Modules outside their limits at the end.
    pub violations: usize,
    /// Modules at the end.
    pub modules: usize,
    /// Σ fast print path at the end, m.
    pub total_print_path_m: f64,
    /// Mean interface deflection (mapped) at the end, when a field is present.
    pub interface_deflection_mean: Option<f64>,
    /// Rank, 0 = best.
    pub rank: usize,
    /// On the Pareto front.
    pub pareto: bool,
}

/// Every variant's run and figures (in seed order) and the best one's index.
pub fn run_variants(
    voxels: &Voxelization,
    field: Option<&[f32]>,
    params: &AgentParams,
    variants: usize,
    element: &str,
) -> Result<(Vec<Run>, Vec<VariantMetrics>, usize)> {
    let runs: Vec<Run> = (0..variants.max(1) as u64)
        .into_par_iter()
        .map(|v| modularize(voxels, field, &AgentParams { seed: params.seed + v, ..*params }, element))
        .collect::<Result<_>>()?;
    let mut metrics: Vec<VariantMetrics> = runs
        .iter()
        .enumerate()
        .map(|(v, r)| {
            let last = r.steps.last();
            VariantMetrics {
                seed: params.seed + v as u64,
                converged: r.converged,
                stop_reason: r.stop_reason,
                settled_step: r.settled_step,
                violations: last.map_or(0, |s| s.violations),
                modules: r.modules.len(),
                total_print_path_m: last.map_or(0.0, |s| s.total_print_path_m),
                interface_deflection_mean: last.and_then(|s| s.mean_interface_deflection),
                rank: 0,
                pareto: false,
            }
        })
        .collect();
    let key = |m: &VariantMetrics| {
        (m.violations, m.modules, m.total_print_path_m, m.interface_deflection_mean.unwrap_or(0.0), m.seed)
    };
    let mut order: Vec<usize> = (0..metrics.len()).collect();
    order.sort_by(|&a, &b| {
        let (x, y) = (key(&metrics[a]), key(&metrics[b]));
        x.0.cmp(&y.0).then(x.1.cmp(&y.1)).then(x.2.total_cmp(&y.2)).then(x.3.total_cmp(&y.3)).then(x.4.cmp(&y.4))
    });
    for (rank, &i) in order.iter().enumerate() {
        metrics[i].rank = rank;
    }
    let dominates = |a: &VariantMetrics, b: &VariantMetrics| {
        let (a, b) = (key(a), key(b));
        let le = a.0 <= b.0 && a.1 <= b.1 && a.2 <= b.2 && a.3 <= b.3;
        le && (a.0 < b.0 || a.1 < b.1 || a.2 < b.2 || a.3 < b.3)
    };
    for i in 0..metrics.len() {
        metrics[i].pareto = !metrics.iter().any(|o| dominates(o, &metrics[i]));
    }
    Ok((runs, metrics, order[0]))
}
