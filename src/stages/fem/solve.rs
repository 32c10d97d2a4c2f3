//! Conjugate gradients preconditioned by one multigrid V-cycle.
//!
//! The V-cycle: damped Jacobi before and after (same sweeps, so the
//! preconditioner is symmetric), Galerkin coarse levels down to a few
//! hundred nodes, a dense Cholesky factorisation there. Dot products are
//! summed in fixed chunks, so the iterates do not depend on the thread
//! count.

use super::multigrid::{Level, Prolongation};
use rayon::prelude::*;

/// Settings of the solver.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverParams {
    /// Stop when ‖b − A·u‖ ≤ tolerance · ‖b‖.
    pub tolerance: f64,
    /// Give up after this many iterations.
    pub max_iterations: usize,
    /// Jacobi sweeps before and after each coarse correction.
    pub smoothing_sweeps: usize,
    /// Jacobi damping.
    pub jacobi_damping: f64,
    /// Coarsen until a level has at most this many nodes.
    pub coarsest_nodes: usize,
}

impl Default for SolverParams {
    fn default() -> Self {
        SolverParams {
            tolerance: 1e-8,
            max_iterations: 500,
            smoothing_sweeps: 2,
            jacobi_damping: 0.6,
            coarsest_nodes: 400,
        }
    }
}

/// What the solver did.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Convergence {
    /// Conjugate-gradient iterations.
    pub iterations: usize,
    /// ‖b − A·u‖ / ‖b‖ of the result (recomputed, not the recurrence's).
    pub relative_residual: f64,
    /// Multigrid levels, the voxels included.
    pub levels: usize,
    /// Whether the tolerance was met.
    pub converged: bool,
}

const CHUNK: usize = 4096;

fn dot(a: &[f64], b: &[f64]) -> f64 {
    let parts: Vec<f64> =
        a.par_chunks(CHUNK).zip(b.par_chunks(CHUNK)).map(|(x, y)| x.iter().zip(y).map(|(p, q)| p * q).sum()).collect();
    parts.iter().sum()
}

/// y += alpha · x.
fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    y.par_iter_mut().zip(x.par_iter()).for_each(|(y, x)| *y += alpha * x);
}

/// The levels, their interpolations and the coarsest factorisation.
pub(crate) struct Hierarchy {
    pub levels: Vec<Level>,
    prolongations: Vec<Prolongation>,
    cholesky: Vec<f64>,
}

impl Hierarchy {
    pub fn new(finest: Level, params: &SolverParams) -> Hierarchy {
        let mut levels = vec![finest];
        let mut prolongations = Vec::new();
        while levels.last().unwrap().nodes.len() > params.coarsest_nodes && levels.len() < 16 {
            let (coarse, p) = levels.last().unwrap().coarsen();
            levels.push(coarse);
            prolongations.push(p);
        }
        let coarsest = levels.last().unwrap();
        let cholesky = cholesky(coarsest.dense(), coarsest.dofs());
        Hierarchy { levels, prolongations, cholesky }
    }

    /// Whether the coarsest factorisation succeeded (the operator is
    /// positive definite there).
    pub fn is_definite(&self) -> bool {
        !self.cholesky.is_empty()
    }

    fn smooth(&self, l: usize, b: &[f64], x: &mut [f64], sweeps: usize, damping: f64, scratch: &mut Vec<[f64; 24]>) {
        let level = &self.levels[l];
        let mut ax = vec![0.0; x.len()];
        for _ in 0..sweeps {
            level.apply(x, &mut ax, scratch);
            x.par_iter_mut().enumerate().for_each(|(d, xd)| *xd += damping * level.inv_diag[d] * (b[d] - ax[d]));
        }
    }

    /// x ≈ A⁻¹ b by one V-cycle from level `l`.
    fn v_cycle(&self, l: usize, b: &[f64], params: &SolverParams, scratch: &mut Vec<[f64; 24]>) -> Vec<f64> {
        let level = &self.levels[l];
        if l + 1 == self.levels.len() {
            return cholesky_solve(&self.cholesky, b);
        }
        let w = params.jacobi_damping;
        let mut x: Vec<f64> = b.par_iter().zip(level.inv_diag.par_iter()).map(|(b, d)| w * d * b).collect();
        self.smooth(l, b, &mut x, params.smoothing_sweeps.saturating_sub(1), w, scratch);
        let mut r = vec![0.0; b.len()];
        level.apply(&x, &mut r, scratch);
        r.par_iter_mut().zip(b.par_iter()).for_each(|(r, b)| *r = b - *r);
        let coarse = &self.levels[l + 1];
        let mut rc = vec![0.0; coarse.dofs()];
        self.prolongations[l].restrict(&r, &level.fixed, &mut rc, &coarse.fixed);
        let xc = self.v_cycle(l + 1, &rc, params, scratch);
        self.prolongations[l].add_to_fine(&xc, &mut x, &level.fixed);
        self.smooth(l, b, &mut x, params.smoothing_sweeps, w, scratch);
        x
    }

    /// Solves A u = b on the finest level (b zero at fixed dofs).
    pub fn solve(&self, b: &[f64], params: &SolverParams) -> (Vec<f64>, Convergence) {
        let level = &self.levels[0];
        let mut scratch = Vec::new();
        let norm_b = dot(b, b).sqrt();
        let mut x = vec![0.0; b.len()];
        let mut conv =
            Convergence { iterations: 0, relative_residual: 0.0, levels: self.levels.len(), converged: true };
        if norm_b == 0.0 {
            return (x, conv);
        }
        let mut r = b.to_vec();
        let mut z = self.v_cycle(0, &r, params, &mut scratch);
        let mut p = z.clone();
        let mut rz = dot(&r, &z);
        let mut q = vec![0.0; b.len()];
        conv.converged = false;
        while conv.iterations < params.max_iterations {
            level.apply(&p, &mut q, &mut scratch);
            let alpha = rz / dot(&p, &q);
            axpy(alpha, &p, &mut x);
            axpy(-alpha, &q, &mut r);
            conv.iterations += 1;
            conv.relative_residual = dot(&r, &r).sqrt() / norm_b;
            if conv.relative_residual <= params.tolerance {
                conv.converged = true;
                break;
            }
            z = self.v_cycle(0, &r, params, &mut scratch);
            let rz_next = dot(&r, &z);
            let beta = rz_next / rz;
            rz = rz_next;
            p.par_iter_mut().zip(z.par_iter()).for_each(|(p, z)| *p = z + beta * *p);
        }
        // The true residual, not the recurrence's.
        level.apply(&x, &mut q, &mut scratch);
        let true_r: Vec<f64> = b.iter().zip(&q).map(|(b, q)| b - q).collect();
        conv.relative_residual = dot(&true_r, &true_r).sqrt() / norm_b;
        (x, conv)
    }
}

/// Lower Cholesky factor of the dense n × n `a` (row-major), or empty if
/// `a` is not positive definite.
fn cholesky(mut a: Vec<f64>, n: usize) -> Vec<f64> {
    let scale = (0..n).map(|i| a[i * n + i].abs()).fold(0.0, f64::max);
    for j in 0..n {
        let d = a[j * n + j] - (0..j).map(|k| a[j * n + k] * a[j * n + k]).sum::<f64>();
        if d <= 1e-12 * scale {
            return Vec::new();
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let s = a[i * n + j] - (0..j).map(|k| a[i * n + k] * a[j * n + k]).sum::<f64>();
            a[i * n + j] = s / d;
        }
    }
    a
}

fn cholesky_solve(l: &[f64], b: &[f64]) -> Vec<f64> {
    let n = b.len();
    let mut y = b.to_vec();
    for i in 0..n {
        let s: f64 = (0..i).map(|k| l[i * n + k] * y[k]).sum();
        y[i] = (y[i] - s) / l[i * n + i];
    }
    for i in (0..n).rev() {
        let s: f64 = (i + 1..n).map(|k| l[k * n + i] * y[k]).sum();
        y[i] = (y[i] - s) / l[i * n + i];
    }
    y
}
