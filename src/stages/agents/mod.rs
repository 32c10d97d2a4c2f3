//! Agent-based modularization: agent pairs negotiate the cut.
//!
//! **Input → output:** an element's voxels (with an optional deflection
//! field) and [`AgentParams`] → a [`Run`]: a cluster id per voxel, one
//! connected cluster per agent pair, plus the agents' trajectories, the
//! per-step [`StepMetrics`] and why the run stopped. The kernel then cuts
//! the clusters exactly ([`crate::stages::cut::cut_element`]).
//!
//! Model (the paper's section 3.3): K modules, 2K agents at seeded random
//! voxels; each agent is paired with its nearest unpaired agent through the
//! material; a pair's connecting graph is its shortest voxel path; voxels
//! cluster by through-material distance to the connecting graphs. Every
//! step each pair's module is evaluated ([`evaluate`]: mass, dimension,
//! deflection, fast print path) and every agent steers ([`steer`]):
//! Reynolds separation and cohesion among agents of different pairs; a pull
//! toward its partner that grows with its module's excess over the size
//! limits and a push away as it falls below the minimum mass; a memory of
//! the position where its module scored best (print path, interface
//! deflection), keeping its heading while the score improves and steering
//! back when it worsens. Locomotion clamps the speed and keeps every agent
//! on a material voxel.
//!
//! Stops at a dynamic equilibrium (every module within its limits and no
//! agent moving more than the rest speed for the rest steps) or at the step
//! limit, and says which. With an adaptive count ([`negotiate`]) the run
//! goes in rounds from the lower bound ([`feasibility`]): a stalled round
//! splits the module furthest over its limits, an equilibrium merges two
//! that fit together, until the count one lower cannot settle. Thin parts
//! the cut leaves are given back to a neighbour at the end ([`shape`]).
//!
//! Invariants: each cluster is one face-connected region; pair p is agents
//! 2p and 2p + 1 and module p; the same seed and parameters give the same
//! run at any thread count (agents are updated in index order, sums,
//! splits and merges in fixed order).

mod evaluate;
mod feasibility;
mod negotiate;
mod plot;
pub mod shape;
mod steer;
mod variants;

pub use evaluate::{evaluate, ModuleState};
pub use feasibility::{check_feasible, count_lower_bound, CountBound};
pub use negotiate::Negotiation;
pub use plot::{convergence_plot, module_colour, snapshot_png};
pub use steer::Steering;
pub use variants::{run_variants, VariantMetrics};

use crate::foundation::error::{ClusteringProblem, Error, Result};
use crate::stages::cluster::VoxelGraph;
use crate::stages::print::PrintParams;
use crate::stages::voxel::Voxelization;
use glam::DVec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// The constraints every module must meet.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Limits {
    /// Longest side of a module, m (a large-format printer's build volume).
    pub max_dimension_m: f64,
    /// Heaviest module, kg (a mobile crane's load at reach).
    pub max_mass_kg: f64,
    /// Lightest module, kg, where a plant has one (none by default: at
    /// 100 kg, light freeform elements — a 0.2 m³ branching node, a thin
    /// shell — were allowed too few modules to fit a 1.2 m printer; small
    /// modules are merged anyway where their union fits).
    pub min_mass_kg: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits { max_dimension_m: 1.5, max_mass_kg: 2000.0, min_mass_kg: 0.0 }
    }
}

impl Limits {
    /// The one limits check of an exact module (every command and report
    /// judges by it): its mass and its longest side within the limits, to
    /// rounding (a bay of exactly the largest dimension measures it only to
    /// rounding).
    pub fn admit(&self, mass_kg: f64, longest_side_m: f64) -> bool {
        let slack = 1.0 + 1e-9;
        mass_kg <= self.max_mass_kg * slack
            && mass_kg * slack >= self.min_mass_kg
            && longest_side_m <= self.max_dimension_m * slack
    }
}

/// Settings of one run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AgentParams {
    /// Modules (agent pairs). Not read from or written to a config file:
    /// it is chosen per element.
    #[serde(skip)]
    pub modules: usize,
    /// Seed of the start positions.
    pub seed: u64,
    /// The constraints.
    pub limits: Limits,
    /// The agents aim this fraction inside the limits (the cut modules'
    /// exact figures differ a little from the voxels').
    pub limit_margin: f64,
    /// Concrete density, kg/m³.
    pub density_kg_m3: f64,
    /// Steering weights.
    pub steering: Steering,
    /// Most steps.
    pub max_steps: usize,
    /// An agent moving less than this (voxels per step) is at rest.
    pub rest_speed_voxels: f64,
    /// Steps in a row at rest, all constraints met, to stop.
    pub rest_steps: usize,
    /// Whether the module count adapts (splits and merges between rounds);
    /// the pipeline sets it for `modules = "auto"`. Not in a config file.
    #[serde(skip)]
    pub adapt: bool,
    /// A round stalls when the modules' excess over the limits has not
    /// fallen 1 % below its best for this many steps (adaptive count).
    pub stall_steps: usize,
    /// Most rounds (count changes + 1) of an adaptive count.
    pub max_rounds: usize,
    /// Two modules merge when their union is within this share of the
    /// limits the agents steer by (adaptive count).
    pub merge_headroom: f64,
    /// Whether modules may cut through an element's thickness (the
    /// smallest side of its minimum box): without it, an element thicker
    /// than the dimension limit is refused as infeasible.
    pub cut_through_thickness: bool,
    /// Ties between equally short voxel paths broken by this seed's order
    /// (0: the natural order; for tests of how much a run depends on it).
    #[serde(skip)]
    pub tie_order: u64,
    /// The print model of the fast print estimate: the pipeline sets the
    /// configuration's `[print]`, so the agents steer by the formwork that
    /// is printed.
    #[serde(skip)]
    pub print: PrintParams,
    /// Keep the clusters of every this many steps, the start and the end
    /// in [`Run::snapshots`] (0: none).
    pub snapshot_every: usize,
    /// Cluster every step from scratch instead of updating what the moved
    /// agents change (the same result, slower; for the benchmark and the
    /// test that hold them equal). Not in a config file.
    #[serde(skip)]
    pub full_reclustering: bool,
}

impl Default for AgentParams {
    fn default() -> Self {
        AgentParams {
            modules: 4,
            seed: 1,
            limits: Limits::default(),
            limit_margin: 0.03,
            density_kg_m3: 2400.0,
            steering: Steering::default(),
            max_steps: 300,
            rest_speed_voxels: 0.05,
            rest_steps: 5,
            adapt: false,
            stall_steps: 30,
            max_rounds: 40,
            merge_headroom: 0.9,
            cut_through_thickness: false,
            tie_order: 0,
            print: PrintParams::default(),
            snapshot_every: 0,
            full_reclustering: false,
        }
    }
}

impl AgentParams {
    /// The limits the agents steer by: `limit_margin` inside the real ones.
    pub fn steering_limits(&self) -> Limits {
        let m = self.limit_margin;
        Limits {
            max_dimension_m: self.limits.max_dimension_m * (1.0 - m),
            max_mass_kg: self.limits.max_mass_kg * (1.0 - m),
            min_mass_kg: self.limits.min_mass_kg * (1.0 + m),
        }
    }
}

/// Why a run stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// Every module within its limits and every agent at rest.
    Equilibrium,
    /// The step limit came first.
    StepLimit,
}

/// What one step looked like.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StepMetrics {
    /// Step number, from 0.
    pub step: usize,
    /// Modules (agent pairs) at this step.
    pub modules: usize,
    /// Modules outside their limits.
    pub violations: usize,
    /// Σ fast print path, m.
    pub total_print_path_m: f64,
    /// Largest and mean interface deflection (mapped) over the modules.
    pub max_interface_deflection: Option<f64>,
    /// See `max_interface_deflection`.
    pub mean_interface_deflection: Option<f64>,
    /// Largest and mean agent movement this step, voxels.
    pub max_movement_voxels: f64,
    /// See `max_movement_voxels`.
    pub mean_movement_voxels: f64,
}

/// A finished run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Run {
    /// Cluster id per voxel (face-connected clusters, ids 0 … modules − 1).
    #[serde(skip)]
    pub labels: Vec<i32>,
    /// Through-material distance of each voxel to its cluster's path, voxels.
    #[serde(skip)]
    pub distance: Vec<f32>,
    /// The modules' final states.
    pub modules: Vec<ModuleState>,
    /// Agent pairs (indices into `positions`): pair p, module p, is agents
    /// 2p and 2p + 1.
    pub pairs: Vec<[usize; 2]>,
    /// Agent positions (voxel index coordinates) at the start and after
    /// every step (as many as there were agents then: an adaptive count
    /// adds and removes pairs).
    #[serde(skip)]
    pub trajectory: Vec<Vec<DVec3>>,
    /// (steps done, cluster id per voxel) every `snapshot_every` steps,
    /// with the start and the end.
    #[serde(skip)]
    pub snapshots: Vec<(usize, Vec<i32>)>,
    /// Per-step metrics.
    pub steps: Vec<StepMetrics>,
    /// Whether it ended at an equilibrium.
    pub converged: bool,
    /// The step at which it settled (the first of the rest steps), or the
    /// last step.
    pub settled_step: usize,
    /// Why it stopped.
    pub stop_reason: StopReason,
    /// How the module count came about.
    pub negotiation: Negotiation,
}

/// Seeded start voxels, distinct.
fn seeded_starts(graph: &VoxelGraph, voxel_size_m: f64, params: &AgentParams, element: &str) -> Result<Vec<u32>> {
    let n = 2 * params.modules;
    if graph.len() < 4 * n {
        return Err(Error::Clustering {
            element: element.into(),
            problem: ClusteringProblem::TooFewVoxels {
                voxels: graph.len(),
                modules: params.modules,
                voxel_size_m,
                needed: 4 * n,
            },
        });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    let mut at: Vec<u32> = Vec::with_capacity(n);
    while at.len() < n {
        let v = rng.random_range(0..graph.len() as u32);
        if !at.contains(&v) {
            at.push(v);
        }
    }
    Ok(at)
}

/// The pairing: each agent in turn takes its nearest unpaired agent by
/// through-material distance.
fn pair_up(graph: &VoxelGraph, at: &[u32]) -> Vec<[usize; 2]> {
    let n = at.len();
    let mut paired = vec![false; n];
    let mut pairs = Vec::with_capacity(n / 2);
    for a in 0..n {
        if paired[a] {
            continue;
        }
        paired[a] = true;
        let distances = crate::stages::cluster::distances_from(graph, at[a]);
        let b = (0..n)
            .filter(|&b| !paired[b])
            .min_by_key(|&b| (distances[at[b] as usize], b))
            .expect("an even number of agents");
        paired[b] = true;
        pairs.push([a, b]);
    }
    pairs
}

/// Runs the agents on `voxels` (one connected element) with the mapped
/// deflection `field` (one value per voxel), if any, from seeded random
/// start voxels.
pub fn modularize(voxels: &Voxelization, field: Option<&[f32]>, params: &AgentParams, element: &str) -> Result<Run> {
    let graph = VoxelGraph::new(&voxels.coords, voxels.dims).with_tie_order(params.tie_order);
    if params.modules == 0 {
        return Err(Error::Clustering { element: element.into(), problem: ClusteringProblem::NoModules });
    }
    let at = seeded_starts(&graph, voxels.frame.voxel_size, params, element)?;
    run(&graph, voxels, field, at, params, element)
}

/// As [`modularize`], from the given start voxels (voxel index coordinates,
/// two per module, each on material).
pub fn modularize_from(
    voxels: &Voxelization,
    field: Option<&[f32]>,
    starts: &[glam::IVec3],
    params: &AgentParams,
    element: &str,
) -> Result<Run> {
    let graph = VoxelGraph::new(&voxels.coords, voxels.dims).with_tie_order(params.tie_order);
    if starts.is_empty() || starts.len() % 2 != 0 {
        return Err(Error::Clustering {
            element: element.into(),
            problem: ClusteringProblem::OddStarts { starts: starts.len() },
        });
    }
    let at = starts
        .iter()
        .map(|&c| {
            graph.id(c).ok_or_else(|| Error::Clustering {
                element: element.into(),
                problem: ClusteringProblem::StartNotMaterial { voxel: c },
            })
        })
        .collect::<Result<Vec<u32>>>()?;
    run(&graph, voxels, field, at, &AgentParams { modules: starts.len() / 2, ..*params }, element)
}

/// Continues `previous` under `params` (its limit margin, say): the agents
/// start where they ended, paired as they were, with fresh memories; the
/// run returned holds both histories.
pub fn continue_run(
    voxels: &Voxelization,
    field: Option<&[f32]>,
    previous: &Run,
    params: &AgentParams,
    element: &str,
) -> Result<Run> {
    let graph = VoxelGraph::new(&voxels.coords, voxels.dims).with_tie_order(params.tie_order);
    let positions = previous.trajectory.last().map_or(&[][..], |p| p.as_slice());
    let at = positions
        .iter()
        .map(|p| {
            let voxel = p.round().as_ivec3();
            graph.id(voxel).ok_or_else(|| Error::Clustering {
                element: element.into(),
                problem: ClusteringProblem::StartNotMaterial { voxel },
            })
        })
        .collect::<Result<Vec<u32>>>()?;
    if at.is_empty() {
        return Err(Error::Clustering { element: element.into(), problem: ClusteringProblem::NoModules });
    }
    let next = negotiate::negotiate(&graph, voxels, field, at, params, element)?;
    let offset = previous.steps.len();
    let mut steps = previous.steps.clone();
    steps.extend(next.steps.iter().map(|s| StepMetrics { step: s.step + offset, ..*s }));
    let mut trajectory = previous.trajectory.clone();
    trajectory.extend(next.trajectory.into_iter().skip(1));
    let mut snapshots = previous.snapshots.clone();
    snapshots.extend(next.snapshots.into_iter().skip(1).map(|(k, l)| (k + offset, l)));
    let (was, now) = (&previous.negotiation, &next.negotiation);
    let negotiation = Negotiation {
        start_modules: was.start_modules,
        splits: was.splits + now.splits,
        merges: was.merges + now.merges,
        merges_undone: was.merges_undone + now.merges_undone,
        rounds: was.rounds + now.rounds,
        thin_voxels_moved: was.thin_voxels_moved + now.thin_voxels_moved,
        ..*now
    };
    Ok(Run { steps, trajectory, snapshots, settled_step: next.settled_step + offset, negotiation, ..next })
}

fn run(
    graph: &VoxelGraph,
    voxels: &Voxelization,
    field: Option<&[f32]>,
    at: Vec<u32>,
    params: &AgentParams,
    element: &str,
) -> Result<Run> {
    if let Some(f) = field.filter(|f| f.len() != voxels.coords.len()) {
        return Err(Error::Clustering {
            element: element.into(),
            problem: ClusteringProblem::FieldLength { values: f.len(), voxels: voxels.coords.len() },
        });
    }
    // Pair p is agents 2p and 2p + 1 from here on.
    let at = pair_up(graph, &at).iter().flat_map(|&[a, b]| [at[a], at[b]]).collect();
    negotiate::negotiate(graph, voxels, field, at, params, element)
}

/// A module count for `voxels` under `limits`: enough modules that an even
/// split of the element's box along each side stays within 70 % of the
/// largest dimension, and of its mass within 75 % of the largest mass, but
/// none under twice the smallest mass.
pub fn auto_modules(voxels: &Voxelization, limits: &Limits, density_kg_m3: f64) -> usize {
    let h = voxels.frame.voxel_size;
    let lo = voxels.coords.iter().fold(glam::IVec3::MAX, |a, &c| a.min(c));
    let hi = voxels.coords.iter().fold(glam::IVec3::MIN, |a, &c| a.max(c));
    let extents = (hi - lo + 1).as_dvec3() * h;
    let by_size: f64 =
        extents.to_array().iter().map(|e| (e / (0.7 * limits.max_dimension_m)).ceil().max(1.0)).product();
    let mass = voxels.volume() * density_kg_m3;
    let by_mass = (mass / (0.75 * limits.max_mass_kg)).ceil();
    // But not so many that an even split falls under 1.5 × the minimum mass.
    let most =
        if limits.min_mass_kg > 0.0 { (mass / (2.0 * limits.min_mass_kg)).floor().max(1.0) } else { f64::INFINITY };
    by_size.max(by_mass).min(most).max(1.0) as usize
}
