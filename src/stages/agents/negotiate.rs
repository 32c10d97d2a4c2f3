//! The negotiation loop: steps of the agents, and — when the module count
//! adapts — rounds between which modules are split or merged, each round
//! continuing from the state the last one left.
//!
//! A round ends
//! - at an **equilibrium** (every module within its limits, every agent at
//!   rest for the rest steps). When the count adapts and is above the lower
//!   bound, the neighbouring two modules whose union fits most easily
//!   (within `merge_headroom` of the steering limits) merge: one pair takes
//!   the union, the other leaves; where no union fits, the lightest module
//!   is dissolved (its pair leaves, its neighbours share its voxels) if
//!   the mass left per module fits. The equilibrium is kept; if the count
//!   one lower cannot settle, the run returns to it and stops there.
//! - at a **stall** (modules outside their limits, and their total excess
//!   not 1 % lower than its best for `stall_steps` steps, or the round's
//!   `max_steps` spent). When the count adapts, the module furthest over
//!   its size limits is split: its pair takes one half of it along its
//!   longest axis, a new pair the other (one at a time, so the count grows
//!   only as far as the negotiation cannot do without; never past the
//!   count the element's mass makes at the minimum mass, where the run
//!   stops). Without modules
//!   over the limits, the lightest module under its minimum mass merges
//!   with the neighbour it fits best with.
//!
//! A fixed count has one round of `max_steps`. Pairs are always agents
//! (2p, 2p + 1) and module p. After the last round, voxels thin by the cut
//! go to a neighbouring module ([`absorb_thin`]) and clusters are made
//! face-connected; every module's shape is measured.

use super::evaluate::ModuleState;
use super::feasibility::{count_lower_bound, CountBound};
use super::shape::{absorb_thin, local_thickness, ThinTest, THICKNESS_CAP};
use super::steer::Agents;
use super::{evaluate, AgentParams, Run, StepMetrics, StopReason};
use crate::foundation::error::{ClusteringProblem, Error, Result};
use crate::foundation::mbb::principal_axes_box;
use crate::stages::cluster::{make_face_connected, shortest_path, Clusters, VoxelGraph};
use crate::stages::voxel::Voxelization;
use glam::DVec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// How the module count came about.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Negotiation {
    /// Whether the count adapted (`modules = "auto"`).
    pub adaptive: bool,
    /// The lower bound on the module count ([`count_lower_bound`]).
    pub lower_bound: usize,
    /// Its two parts.
    pub bound: CountBound,
    /// Modules at the start.
    pub start_modules: usize,
    /// Modules at the end.
    pub modules: usize,
    /// Modules split, merges kept and merges undone.
    pub splits: usize,
    /// See `splits`.
    pub merges: usize,
    /// See `splits`.
    pub merges_undone: usize,
    /// Rounds (count changes + 1).
    pub rounds: usize,
    /// Times the run was continued with a wider limit margin because an
    /// exact module was outside its limits (set by the pipeline).
    pub exact_retries: usize,
    /// Voxels thin by the cut moved to a neighbour at the end.
    pub thin_voxels_moved: usize,
    /// Voxels still thin by the cut at the end.
    pub thin_voxels_left: usize,
    /// The smallest module thickness where the element is at least two
    /// voxels thick, voxels (capped at [`THICKNESS_CAP`]).
    pub min_thickness_voxels: u8,
}

/// Everything one step computes from the agents' positions.
#[derive(Clone)]
struct Snapshot {
    /// Each pair's shortest path, from its first agent's voxel to its
    /// second's.
    paths: Vec<Vec<u32>>,
    /// The clusters of the paths, kept to be updated.
    clusters: Clusters,
    labels: Vec<i32>,
    states: Vec<ModuleState>,
}

/// The element a run works on, and what is fixed for the run.
struct Element<'a> {
    graph: &'a VoxelGraph,
    voxels: &'a Voxelization,
    field: Option<&'a [f32]>,
    params: &'a AgentParams,
    name: &'a str,
    /// Which voxels a clustering leaves thin, per step.
    thin_test: ThinTest,
}

impl Element<'_> {
    /// The clusters of the pairs' paths (`at`: agent voxels) and the modules.
    fn snapshot(&self, at: &[u32]) -> Result<Snapshot> {
        let paths = self.paths(at, None)?;
        let clusters = Clusters::new(self.graph, &self.sources(&paths))?;
        let labels = self.reached(&clusters)?;
        let states = self.evaluate(&labels, paths.len(), None);
        Ok(Snapshot { paths, clusters, labels, states })
    }

    /// `snap` moved on to the agent voxels `at` (as many pairs): only the
    /// paths of pairs whose agents changed voxel are searched again, the
    /// clusters are updated, and only modules that gained or lost a voxel
    /// are evaluated again — the same snapshot as [`Element::snapshot`]
    /// makes (unless `full_reclustering`).
    fn advance(&self, snap: &mut Snapshot, at: &[u32]) -> Result<()> {
        if self.params.full_reclustering || at.len() != 2 * snap.paths.len() {
            *snap = self.snapshot(at)?;
            return Ok(());
        }
        snap.paths = self.paths(at, Some(&snap.paths))?;
        snap.clusters.update(self.graph, &self.sources(&snap.paths))?;
        let labels = self.reached(&snap.clusters)?;
        let mut changed = vec![false; snap.states.len()];
        for (&new, &old) in labels.iter().zip(&snap.labels) {
            if new != old {
                (changed[new as usize], changed[old as usize]) = (true, true);
            }
        }
        let fresh = self.evaluate(&labels, snap.states.len(), Some(&changed));
        for ((state, fresh), _) in snap.states.iter_mut().zip(fresh).zip(&changed).filter(|(_, &c)| c) {
            *state = fresh;
        }
        snap.labels = labels;
        Ok(())
    }

    /// Each pair's shortest path between its agents' voxels `at`, kept from
    /// `previous` where they are its ends.
    fn paths(&self, at: &[u32], previous: Option<&[Vec<u32>]>) -> Result<Vec<Vec<u32>>> {
        let graph = self.graph;
        let kept = |p: usize| {
            previous
                .and_then(|paths| paths.get(p))
                .filter(|path| path.first() == Some(&at[2 * p]) && path.last() == Some(&at[2 * p + 1]))
        };
        let paths: Vec<Option<Vec<u32>>> = at
            .par_chunks(2)
            .enumerate()
            .map(|(p, pair)| kept(p).cloned().or_else(|| shortest_path(graph, pair[0], pair[1])))
            .collect();
        paths
            .into_iter()
            .map(|path| {
                path.ok_or_else(|| Error::Clustering {
                    element: self.name.into(),
                    problem: ClusteringProblem::PairNotConnected { voxel_size_m: self.voxels.frame.voxel_size },
                })
            })
            .collect()
    }

    /// The source set of each pair's cluster.
    fn sources(&self, paths: &[Vec<u32>]) -> Vec<Vec<u32>> {
        let mut used = vec![false; self.graph.len()];
        paths
            .iter()
            .map(|path| {
                // A voxel claimed by an earlier pair's path stays that pair's. A
                // pair whose whole path is claimed keeps its first voxel as a
                // nominal source (the clustering wants one), but the earlier pair
                // wins it: the cluster is empty this step, which counts as
                // undersized and pushes the pair's agents apart.
                let mut fresh: Vec<u32> = path.iter().copied().filter(|&v| !used[v as usize]).collect();
                if fresh.is_empty() {
                    fresh.push(path[0]);
                }
                fresh.iter().for_each(|&v| used[v as usize] = true);
                fresh
            })
            .collect()
    }

    /// The labels of `clusters`, every voxel reached.
    fn reached(&self, clusters: &Clusters) -> Result<Vec<i32>> {
        let labels = clusters.labels(self.graph);
        if labels.iter().any(|&l| l < 0) {
            return Err(Error::Clustering {
                element: self.name.into(),
                problem: ClusteringProblem::Unreached {
                    voxels: labels.iter().filter(|&&l| l < 0).count(),
                    voxel_size_m: self.voxels.frame.voxel_size,
                },
            });
        }
        Ok(labels)
    }

    /// The modules' states under `labels` (only those `which` marks).
    fn evaluate(&self, labels: &[i32], modules: usize, which: Option<&[bool]>) -> Vec<ModuleState> {
        let p = self.params;
        let thin = (p.steering.thinness_weight > 0.0).then(|| self.thin_test.thin_in(labels, which));
        evaluate(
            self.graph,
            &self.voxels.frame,
            labels,
            modules,
            self.field,
            p.density_kg_m3,
            &p.print,
            thin.as_deref(),
            which,
        )
    }

    /// Voxels of module `m` (or of modules `m` and `other`), by id.
    fn members(&self, labels: &[i32], m: usize, other: Option<usize>) -> Vec<u32> {
        let wanted = |l: i32| l == m as i32 || other.is_some_and(|o| l == o as i32);
        (0..labels.len() as u32).filter(|&v| wanted(labels[v as usize])).collect()
    }

    /// Voxels at the quantiles `qs` of `members` along their longest
    /// principal axis: of the voxels around each quantile (±5 %), the one
    /// nearest their mean.
    fn along_axis(&self, members: &[u32], qs: &[f64]) -> Vec<u32> {
        let points: Vec<DVec3> = members.iter().map(|&v| self.graph.coord(v).as_dvec3()).collect();
        let axis = principal_axes_box(&points).map_or(DVec3::X, |b| b.axes.x_axis);
        let mut order: Vec<(f64, u32)> = members.iter().zip(&points).map(|(&v, p)| (p.dot(axis), v)).collect();
        order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let n = order.len();
        qs.iter()
            .map(|q| {
                let centre = ((q * n as f64) as usize).min(n - 1);
                let half = (n / 20).max(1);
                let slab = &order[centre.saturating_sub(half)..(centre + half).min(n)];
                let mean = slab.iter().map(|&(_, v)| self.graph.coord(v).as_dvec3()).sum::<DVec3>() / slab.len() as f64;
                slab.iter()
                    .min_by(|a, b| {
                        let d = |v: u32| self.graph.coord(v).as_dvec3().distance_squared(mean);
                        d(a.1).total_cmp(&d(b.1)).then(a.1.cmp(&b.1))
                    })
                    .expect("a non-empty slab")
                    .1
            })
            .collect()
    }
}

/// The agents' state between steps.
#[derive(Clone)]
struct Agentry {
    /// Voxel of each agent.
    at: Vec<u32>,
    positions: Vec<DVec3>,
    agents: Agents,
    snap: Snapshot,
}

impl Agentry {
    fn place(&mut self, graph: &VoxelGraph, agent: usize, voxel: u32) {
        self.at[agent] = voxel;
        self.positions[agent] = graph.coord(voxel).as_dvec3();
    }
}

/// The steering limits' relative excess of every module (0 within).
fn excess(states: &[ModuleState], params: &AgentParams) -> f64 {
    let limits = params.steering_limits();
    states.iter().map(|s| s.oversize(&limits) + s.undersize(&limits) + f64::from(u8::from(s.voxels == 0))).sum()
}

/// The neighbouring modules (i < j) sharing a voxel face.
fn neighbouring(graph: &VoxelGraph, labels: &[i32], modules: usize) -> Vec<(usize, usize)> {
    let mut touch = vec![false; modules * modules];
    for v in 0..labels.len() as u32 {
        let l = labels[v as usize] as usize;
        for (u, w) in graph.neighbours(v) {
            let m = labels[u as usize] as usize;
            if w == 10 && m != l {
                touch[l.min(m) * modules + l.max(m)] = true;
            }
        }
    }
    (0..modules).flat_map(|i| (i + 1..modules).map(move |j| (i, j))).filter(|&(i, j)| touch[i * modules + j]).collect()
}

/// The merge of two neighbouring modules that fits the steering limits
/// with the most room (`merge_headroom` of them at most), among `pairs`.
fn best_merge(e: &Element, snap: &Snapshot, pairs: &[(usize, usize)]) -> Option<(usize, usize)> {
    let limits = e.params.steering_limits();
    let headroom = e.params.merge_headroom;
    let fits: Vec<Option<f64>> = pairs
        .par_iter()
        .map(|&(i, j)| {
            let (a, b) = (&snap.states[i], &snap.states[j]);
            let mass = a.mass_kg + b.mass_kg;
            if mass > headroom * limits.max_mass_kg {
                return None;
            }
            let union = e.members(&snap.labels, i, Some(j));
            let mut labels = vec![-1; snap.labels.len()];
            union.iter().for_each(|&v| labels[v as usize] = 0);
            let state = evaluate(
                e.graph,
                &e.voxels.frame,
                &labels,
                1,
                None,
                e.params.density_kg_m3,
                &e.params.print,
                None,
                None,
            );
            let ratio = (mass / limits.max_mass_kg).max(state[0].dimension_m / limits.max_dimension_m);
            (ratio <= headroom).then_some(ratio)
        })
        .collect();
    pairs.iter().zip(fits).filter_map(|(&p, r)| r.map(|r| (r, p))).min_by(|a, b| a.0.total_cmp(&b.0)).map(|(_, p)| p)
}

/// Splits module `m`: its pair takes the first half along its longest
/// axis, a new pair (appended) the second.
fn split(e: &Element, s: &mut Agentry, m: usize) {
    let members = e.members(&s.snap.labels, m, None);
    if members.len() < 8 {
        return;
    }
    let q = e.along_axis(&members, &[0.125, 0.375, 0.625, 0.875]);
    s.place(e.graph, 2 * m, q[0]);
    s.place(e.graph, 2 * m + 1, q[1]);
    s.agents.restart_pair(m);
    s.at.extend([q[2], q[3]]);
    s.positions.extend([e.graph.coord(q[2]).as_dvec3(), e.graph.coord(q[3]).as_dvec3()]);
    s.agents.push_pair();
}

/// Merges module `j` into module `i` (i < j): pair i spans the union, pair
/// j leaves.
fn merge(e: &Element, s: &mut Agentry, i: usize, j: usize) {
    let union = e.members(&s.snap.labels, i, Some(j));
    let q = e.along_axis(&union, &[0.25, 0.75]);
    s.place(e.graph, 2 * i, q[0]);
    s.place(e.graph, 2 * i + 1, q[1]);
    s.agents.restart_pair(i);
    s.at.drain(2 * j..2 * j + 2);
    s.positions.drain(2 * j..2 * j + 2);
    s.agents.remove_pair(j);
}

/// Dissolves module `m`: its pair leaves, its neighbours share its voxels.
fn dissolve(s: &mut Agentry, m: usize) {
    s.at.drain(2 * m..2 * m + 2);
    s.positions.drain(2 * m..2 * m + 2);
    s.agents.remove_pair(m);
}

/// Runs the negotiation from the agent voxels `at` (pairs already made:
/// agents 2p and 2p + 1).
pub(super) fn negotiate(
    graph: &VoxelGraph,
    voxels: &Voxelization,
    field: Option<&[f32]>,
    at: Vec<u32>,
    params: &AgentParams,
    name: &str,
) -> Result<Run> {
    let e = Element { graph, voxels, field, params, name, thin_test: ThinTest::new(graph) };
    let bound = count_lower_bound(voxels, &params.limits, params.density_kg_m3);
    let mut negotiation = Negotiation {
        adaptive: params.adapt,
        lower_bound: bound.modules(),
        bound,
        start_modules: at.len() / 2,
        rounds: 1,
        ..Negotiation::default()
    };
    let positions: Vec<DVec3> = at.iter().map(|&v| graph.coord(v).as_dvec3()).collect();
    let snap = e.snapshot(&at)?;
    let mut s = Agentry { agents: Agents::new(at.len()), at, positions, snap };
    let limits = params.steering_limits();
    let mut trajectory = vec![s.positions.clone()];
    let mut snapshots = Vec::new();
    if params.snapshot_every > 0 {
        snapshots.push((0, s.snap.labels.clone()));
    }
    let mut steps: Vec<StepMetrics> = Vec::new();
    // The last equilibrium before a merge, and the history's length then.
    let mut kept: Option<(Agentry, usize)> = None;
    let (mut at_rest, mut round_steps, mut best_excess, mut since_better) = (0, 0, f64::INFINITY, 0);
    let mut merging = params.adapt;
    let stop = loop {
        let spent = round_steps >= params.max_steps;
        if !spent {
            let before = s.at.clone();
            let pairs = pairs_of(s.at.len());
            let moved =
                s.agents.step(graph, &mut s.positions, &mut s.at, &pairs, &s.snap.states, &limits, &params.steering);
            // The clusters and their figures depend on the agents' voxels
            // alone: when no agent changed voxel (sub-voxel moves near
            // rest), they stand.
            if s.at != before {
                e.advance(&mut s.snap, &s.at)?;
            }
            trajectory.push(s.positions.clone());
            let step = steps.len();
            if params.snapshot_every > 0 && (step + 1) % params.snapshot_every == 0 {
                snapshots.push((step + 1, s.snap.labels.clone()));
            }
            let violations = s.snap.states.iter().filter(|m| !m.within(&limits)).count();
            steps.push(step_metrics(step, &s.snap.states, violations, &moved));
            round_steps += 1;
            let max_move = moved.iter().copied().fold(0.0, f64::max);
            at_rest = if violations == 0 && max_move <= params.rest_speed_voxels { at_rest + 1 } else { 0 };
            let total = excess(&s.snap.states, params);
            if violations == 0 || total < best_excess * 0.99 - 1e-12 {
                (best_excess, since_better) = (total, 0);
            } else {
                since_better += 1;
            }
        }
        let violations = s.snap.states.iter().filter(|m| !m.within(&limits)).count();
        let settled = at_rest >= params.rest_steps;
        let stalled = violations > 0 && (spent || (params.adapt && since_better >= params.stall_steps));
        if !settled && !stalled {
            if spent {
                break StopReason::StepLimit;
            }
            continue;
        }
        if !params.adapt {
            break if settled { StopReason::Equilibrium } else { StopReason::StepLimit };
        }
        let modules = s.snap.states.len();
        if settled {
            if !merging || negotiation.rounds >= params.max_rounds || modules <= negotiation.lower_bound {
                break StopReason::Equilibrium;
            }
            let candidate = best_merge(&e, &s.snap, &neighbouring(graph, &s.snap.labels, modules));
            let mass: f64 = s.snap.states.iter().map(|m| m.mass_kg).sum();
            let lightest = (0..modules).min_by(|&a, &b| s.snap.states[a].mass_kg.total_cmp(&s.snap.states[b].mass_kg));
            let dissolvable = mass / (modules - 1) as f64 <= params.merge_headroom * limits.max_mass_kg;
            kept = Some((s.clone(), steps.len()));
            match (candidate, lightest) {
                (Some((i, j)), _) => merge(&e, &mut s, i, j),
                (None, Some(m)) if dissolvable => dissolve(&mut s, m),
                _ => break StopReason::Equilibrium,
            }
            negotiation.merges += 1;
        } else {
            if let Some((equilibrium, len)) = kept.take() {
                // The merged count does not settle: back to the equilibrium
                // before the merge, and no more merges.
                s = equilibrium;
                steps.truncate(len);
                trajectory.truncate(len + 1);
                snapshots.retain(|(k, _)| *k <= len);
                (negotiation.merges, negotiation.merges_undone) =
                    (negotiation.merges - 1, negotiation.merges_undone + 1);
                break StopReason::Equilibrium;
            }
            if negotiation.rounds >= params.max_rounds {
                break StopReason::StepLimit;
            }
            // Never past the count the element's mass makes at the minimum
            // mass (the halves of a light module grow from their neighbours).
            let mass: f64 = s.snap.states.iter().map(|m| m.mass_kg).sum();
            let most = if limits.min_mass_kg > 0.0 { (mass / limits.min_mass_kg) as usize } else { usize::MAX };
            let worst = (0..modules)
                .map(|m| (s.snap.states[m].oversize(&limits), m))
                .filter(|&(over, _)| over > 0.0)
                .filter(|_| modules < most)
                .max_by(|a, b| a.0.total_cmp(&b.0).then(b.1.cmp(&a.1)));
            if let Some((_, m)) = worst {
                split(&e, &mut s, m);
                negotiation.splits += 1;
            } else {
                // Only modules under the minimum mass: merge the lightest with
                // the neighbour it fits best with.
                let light = (0..modules)
                    .filter(|&m| !s.snap.states[m].within(&limits))
                    .min_by(|&a, &b| s.snap.states[a].mass_kg.total_cmp(&s.snap.states[b].mass_kg));
                let touching: Vec<(usize, usize)> = neighbouring(graph, &s.snap.labels, modules)
                    .into_iter()
                    .filter(|&(i, j)| Some(i) == light || Some(j) == light)
                    .collect();
                let Some((i, j)) = best_merge(&e, &s.snap, &touching) else { break StopReason::StepLimit };
                merge(&e, &mut s, i, j);
                negotiation.merges += 1;
                merging = false;
            }
        }
        negotiation.rounds += 1;
        s.snap = e.snapshot(&s.at)?;
        (at_rest, round_steps, best_excess, since_better) = (0, 0, f64::INFINITY, 0);
    };
    finish(&e, s, trajectory, snapshots, steps, stop, negotiation)
}

/// Agent pairs (2p, 2p + 1) of `agents` agents.
pub(super) fn pairs_of(agents: usize) -> Vec<[usize; 2]> {
    (0..agents / 2).map(|p| [2 * p, 2 * p + 1]).collect()
}

fn step_metrics(step: usize, states: &[ModuleState], violations: usize, moved: &[f64]) -> StepMetrics {
    let interface: Vec<f64> = states.iter().filter_map(|s| s.interface_deflection_mean).collect();
    StepMetrics {
        step,
        modules: states.len(),
        violations,
        total_print_path_m: states.iter().map(|s| s.print_path_m).sum(),
        max_interface_deflection: interface.iter().copied().reduce(f64::max),
        mean_interface_deflection: (!interface.is_empty())
            .then(|| interface.iter().sum::<f64>() / interface.len() as f64),
        max_movement_voxels: moved.iter().copied().fold(0.0, f64::max),
        mean_movement_voxels: moved.iter().sum::<f64>() / moved.len().max(1) as f64,
    }
}

/// The end of a run: thin voxels absorbed, clusters made face-connected,
/// shapes measured.
fn finish(
    e: &Element,
    s: Agentry,
    trajectory: Vec<Vec<DVec3>>,
    mut snapshots: Vec<(usize, Vec<i32>)>,
    steps: Vec<StepMetrics>,
    stop: StopReason,
    mut negotiation: Negotiation,
) -> Result<Run> {
    let graph = e.graph;
    let params = e.params;
    let settled_step = match stop {
        StopReason::Equilibrium => steps.len().saturating_sub(params.rest_steps),
        StopReason::StepLimit => steps.len(),
    };
    let mut labels = s.snap.labels;
    let modules = s.snap.states.len();
    // Clusters grown along 26-neighbour steps are connected, but a module
    // cut from one joined only at an edge or corner falls apart: the final
    // clusters are made face-connected (the steps skip this; it moves a few
    // voxels at most), after the slivers the cut left have gone to a
    // neighbour.
    for _ in 0..8 {
        let moved = absorb_thin(graph, &mut labels, &e.thin_test);
        negotiation.thin_voxels_moved += moved;
        if make_face_connected(graph, &mut labels) == 0 || moved == 0 {
            break;
        }
    }
    let mut states = e.evaluate(&labels, modules, None);
    let element_thickness = local_thickness(graph, None, THICKNESS_CAP);
    let module_thickness = local_thickness(graph, Some(&labels), THICKNESS_CAP);
    let mut least = vec![u8::MAX; modules];
    for ((&l, &t), &m) in labels.iter().zip(&element_thickness).zip(&module_thickness) {
        if t >= 2 {
            least[l as usize] = least[l as usize].min(m);
        }
    }
    for (state, &t) in states.iter_mut().zip(&least) {
        state.min_thickness_voxels = if t == u8::MAX { 1 } else { t };
    }
    negotiation.thin_voxels_left = e.thin_test.thin(&labels).iter().filter(|&&t| t).count();
    negotiation.min_thickness_voxels = states.iter().map(|m| m.min_thickness_voxels).min().unwrap_or(0);
    negotiation.modules = modules;
    if params.snapshot_every > 0 && snapshots.last().is_none_or(|k| k.0 != steps.len()) {
        snapshots.push((steps.len(), labels.clone()));
    }
    let distance = s.snap.clusters.clustering(graph).distance.iter().map(|&d| d as f32 / 10.0).collect();
    Ok(Run {
        labels,
        distance,
        modules: states,
        pairs: pairs_of(s.at.len()),
        trajectory,
        snapshots,
        steps,
        converged: stop == StopReason::Equilibrium,
        settled_step,
        stop_reason: stop,
        negotiation,
    })
}
