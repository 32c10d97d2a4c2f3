//! Steering and locomotion (Reynolds' layers above action selection).
//!
//! Every force is in voxels per step. Per agent, with its partner at
//! distance d along unit u:
//! - size: `size_attraction × strength(oversize) × max_speed` toward the
//!   partner (a larger module pulls harder, its path shortens, it shrinks);
//!   `undersize_separation × strength(undersize) × max_speed` away from it;
//!   strength is ⅓ at any violation, growing to 1 at 20 %;
//! - centring: toward its module's centroid, `centring × offset /
//!   cohesion_radius × max_speed`: a relaxation like
//!   Lloyd's that spreads the modules evenly and comes to rest;
//! - separation: from every agent of another pair closer than
//!   `separation_radius`, `separation × (1 − r / radius) × max_speed`;
//! - cohesion: toward the mean of the other pairs' agents within
//!   `cohesion_radius`, `cohesion × offset / radius × max_speed`;
//! - memory: each agent remembers the position where its module's score
//!   (fast print path per kg of concrete, relative to its value at the
//!   start, + `deflection_weight` × interface deflection: per kg, so that
//!   no module gains by merely shrinking) was best; while the score
//!   improves it keeps its heading (velocity damped by `improving_damping` only); when it is worse
//!   than a step ago it steers back, `memory × min(worse than the best /
//!   10 %, 1) × max_speed`. The score also counts the module's shape:
//!   `box_fill_weight × (1 − box fill) + thinness_weight × share of its
//!   voxels thin by the cut`, so a position that makes an L-shape or a
//!   sliver scores worse.
//!
//! Locomotion: v = damping × v + Σ forces, clamped to `max_speed`, zero
//! below `static_friction`; the agent moves to its new position if that is
//! on material, else to the nearest material voxel next to it (sliding
//! along a thin element), else stays.

use super::evaluate::ModuleState;
use super::Limits;
use crate::stages::cluster::VoxelGraph;
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Steering weights (forces in units of `max_speed_voxels`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Steering {
    /// Fastest an agent moves, voxels per step.
    pub max_speed_voxels: f64,
    /// Velocity kept from the last step.
    pub damping: f64,
    /// An agent whose new velocity is below this stays put, voxels per step.
    pub static_friction_voxels: f64,
    /// Velocity kept while the module's score improves.
    pub improving_damping: f64,
    /// Pull toward the partner per unit of oversize.
    pub size_attraction: f64,
    /// Push from the partner per unit of undersize.
    pub undersize_separation: f64,
    /// Pull toward the own module's centroid.
    pub centring: f64,
    /// Push from agents of other pairs.
    pub separation: f64,
    /// Radius of separation, voxels.
    pub separation_radius_voxels: f64,
    /// Pull toward agents of other pairs.
    pub cohesion: f64,
    /// Radius of cohesion, voxels.
    pub cohesion_radius_voxels: f64,
    /// Pull back toward the best position remembered.
    pub memory: f64,
    /// Weight of interface deflection in the score (print path counts 1).
    pub deflection_weight: f64,
    /// Weight of the part of its box a module leaves empty (1 − box fill).
    pub box_fill_weight: f64,
    /// Weight of the share of a module's voxels that are thin by the cut.
    pub thinness_weight: f64,
}

impl Default for Steering {
    fn default() -> Self {
        Steering {
            max_speed_voxels: 1.0,
            damping: 0.5,
            static_friction_voxels: 0.1,
            improving_damping: 0.8,
            size_attraction: 0.8,
            undersize_separation: 0.8,
            centring: 0.5,
            separation: 0.5,
            separation_radius_voxels: 3.0,
            cohesion: 0.02,
            cohesion_radius_voxels: 12.0,
            memory: 0.3,
            deflection_weight: 0.5,
            box_fill_weight: 0.3,
            thinness_weight: 4.0,
        }
    }
}

/// The agents' velocities and memories.
#[derive(Clone)]
pub(super) struct Agents {
    velocity: Vec<DVec3>,
    best_position: Vec<DVec3>,
    best_score: Vec<f64>,
    last_score: Vec<f64>,
    /// Print path per kg of each module when its pair started (NaN until
    /// its first step): the score's scale.
    scale: Vec<f64>,
}

/// How hard a violation pushes (0 … 1): a third at once, growing to 1 at
/// 20 % over (or under) the limit.
fn strength(violation: f64) -> f64 {
    if violation > 0.0 {
        (1.0 / 3.0 + violation / 0.2 * (2.0 / 3.0)).min(1.0)
    } else {
        0.0
    }
}

/// A module's score: lower is better.
fn score(state: &ModuleState, scale: f64, weights: &Steering) -> f64 {
    let thin_share = state.thin_voxels as f64 / state.voxels.max(1) as f64;
    state.print_path_m / state.mass_kg.max(1e-9) / scale.max(1e-12)
        + weights.deflection_weight * state.interface_deflection_mean.unwrap_or(0.0)
        + weights.box_fill_weight * (1.0 - state.box_fill)
        + weights.thinness_weight * thin_share
}

impl Agents {
    pub(super) fn new(n: usize) -> Self {
        Agents {
            velocity: vec![DVec3::ZERO; n],
            best_position: vec![DVec3::ZERO; n],
            best_score: vec![f64::INFINITY; n],
            last_score: vec![f64::INFINITY; n],
            scale: vec![f64::NAN; n / 2],
        }
    }

    /// Pair `p` (agents 2p and 2p + 1) starts afresh: at rest, no memory,
    /// its scale taken at its next step.
    pub(super) fn restart_pair(&mut self, p: usize) {
        for i in [2 * p, 2 * p + 1] {
            (self.velocity[i], self.best_score[i], self.last_score[i]) = (DVec3::ZERO, f64::INFINITY, f64::INFINITY);
        }
        self.scale[p] = f64::NAN;
    }

    /// A new pair after the others (agents 2p, 2p + 1), started afresh.
    pub(super) fn push_pair(&mut self) {
        self.velocity.extend([DVec3::ZERO; 2]);
        self.best_position.extend([DVec3::ZERO; 2]);
        self.best_score.extend([f64::INFINITY; 2]);
        self.last_score.extend([f64::INFINITY; 2]);
        self.scale.push(f64::NAN);
    }

    /// Pair `p` leaves; the later pairs move down by one.
    pub(super) fn remove_pair(&mut self, p: usize) {
        for v in [&mut self.best_score, &mut self.last_score] {
            v.drain(2 * p..2 * p + 2);
        }
        for v in [&mut self.velocity, &mut self.best_position] {
            v.drain(2 * p..2 * p + 2);
        }
        self.scale.remove(p);
    }

    /// One step: every agent steers on the current `states` and moves;
    /// returns how far each moved, voxels. Agents are visited in index
    /// order and see the others' positions from before the step.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn step(
        &mut self,
        graph: &VoxelGraph,
        positions: &mut [DVec3],
        at: &mut [u32],
        pairs: &[[usize; 2]],
        states: &[ModuleState],
        limits: &Limits,
        w: &Steering,
    ) -> Vec<f64> {
        let n = positions.len();
        let mut pair_of = vec![0usize; n];
        let mut partner = vec![0usize; n];
        for (p, &[a, b]) in pairs.iter().enumerate() {
            (pair_of[a], pair_of[b], partner[a], partner[b]) = (p, p, b, a);
        }
        for (scale, s) in self.scale.iter_mut().zip(states) {
            if scale.is_nan() {
                *scale = s.print_path_m / s.mass_kg.max(1e-9);
            }
        }
        let before = positions.to_vec();
        let speed = w.max_speed_voxels;
        let mut moved = vec![0.0; n];
        for i in 0..n {
            let state = &states[pair_of[i]];
            let s = score(state, self.scale[pair_of[i]], w);
            let last = self.last_score[i];
            let improving = s < last;
            if s < self.best_score[i] {
                self.best_score[i] = s;
                self.best_position[i] = before[i];
            }
            self.last_score[i] = s;
            let mut force = DVec3::ZERO;
            let to_partner = before[partner[i]] - before[i];
            let u = to_partner.normalize_or_zero();
            force += u * (w.size_attraction * strength(state.oversize(limits)) * speed);
            force -= u
                * (w.undersize_separation
                    * if state.voxels == 0 { 1.0 } else { strength(state.undersize(limits)) }
                    * speed);
            if state.voxels > 0 {
                force += (state.centroid - before[i]) * (w.centring / w.cohesion_radius_voxels * speed);
            }
            let (mut centre, mut near) = (DVec3::ZERO, 0usize);
            for j in 0..n {
                if pair_of[j] == pair_of[i] {
                    continue;
                }
                let d = before[i] - before[j];
                let r = d.length();
                if r < w.separation_radius_voxels {
                    force += d.normalize_or(DVec3::X) * (w.separation * (1.0 - r / w.separation_radius_voxels) * speed);
                }
                if r < w.cohesion_radius_voxels {
                    centre += before[j];
                    near += 1;
                }
            }
            if near > 0 {
                force += (centre / near as f64 - before[i]) * (w.cohesion / w.cohesion_radius_voxels * speed);
            }
            // Worse than a step ago: back toward the best position.
            let worsening = if s > last { s / self.best_score[i] - 1.0 } else { 0.0 };
            if worsening > 0.0 && self.best_score[i].is_finite() {
                force += (self.best_position[i] - before[i]).normalize_or_zero()
                    * (w.memory * (worsening / 0.1).min(1.0) * speed);
            }
            let keep = if improving { w.improving_damping } else { w.damping };
            let mut v = self.velocity[i] * keep + force;
            if v.length() > speed {
                v = v.normalize() * speed;
            }
            // Static friction: a small net push does not move an agent, so a
            // balanced system comes to rest.
            if v.length() < w.static_friction_voxels {
                v = DVec3::ZERO;
            }
            self.velocity[i] = v;
            if v == DVec3::ZERO {
                continue;
            }
            // To the material voxel nearest the new position: the voxel there,
            // or the nearest of its 26 neighbours (sliding along a thin
            // element's surface), or nowhere (stay).
            let target = before[i] + v;
            let cell = target.round().as_ivec3();
            let landed = graph.id(cell).map(|id| (id, target)).or_else(|| {
                let mut best: Option<(f64, u32)> = None;
                for dz in -1..=1 {
                    for dy in -1..=1 {
                        for dx in -1..=1 {
                            let c = cell + glam::IVec3::new(dx, dy, dz);
                            if let Some(id) = graph.id(c) {
                                let d = c.as_dvec3().distance_squared(target);
                                if best.is_none_or(|(bd, _)| d < bd) {
                                    best = Some((d, id));
                                }
                            }
                        }
                    }
                }
                best.map(|(_, id)| (id, graph.coord(id).as_dvec3()))
            });
            match landed {
                Some((id, p)) if p.distance(before[i]) <= 2.0 * speed => {
                    moved[i] = p.distance(before[i]);
                    positions[i] = p;
                    at[i] = id;
                }
                _ => self.velocity[i] = DVec3::ZERO,
            }
        }
        moved
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn memory_returns_an_agent_to_its_better_position_when_the_print_path_worsens() {
        let coords: Vec<glam::IVec3> =
            (0..20).flat_map(|x| (0..3).flat_map(move |y| (0..3).map(move |z| glam::IVec3::new(x, y, z)))).collect();
        let graph = VoxelGraph::new(&coords, glam::UVec3::new(20, 3, 3));
        let w = Steering {
            size_attraction: 0.0,
            undersize_separation: 0.0,
            centring: 0.0,
            separation: 0.0,
            cohesion: 0.0,
            memory: 0.5,
            ..Default::default()
        };
        let limits = Limits { max_dimension_m: 100.0, max_mass_kg: 1e9, min_mass_kg: 0.0 };
        let mut positions = vec![DVec3::new(5.0, 1.0, 1.0), DVec3::new(15.0, 1.0, 1.0)];
        let mut at: Vec<u32> = positions.iter().map(|p| graph.id(p.as_ivec3()).unwrap()).collect();
        let state = |path: f64| ModuleState {
            voxels: 180,
            mass_kg: 100.0,
            dimension_m: 1.0,
            print_path_m: path,
            centroid: DVec3::new(10.0, 1.0, 1.0),
            ..Default::default()
        };
        let mut agents = Agents::new(2);
        // The start is remembered as the best; nothing pushes, nothing moves.
        let moved = agents.step(&graph, &mut positions, &mut at, &[[0, 1]], &[state(10.0)], &limits, &w);
        assert_eq!(moved, vec![0.0, 0.0]);
        // Displaced, the agent finds its module's print path worse (here it
        // grows with the distance from x = 5): it heads back, and keeps its
        // heading while the path improves.
        positions[0] = DVec3::new(8.0, 1.0, 1.0);
        at[0] = graph.id(glam::IVec3::new(8, 1, 1)).unwrap();
        let mut xs = Vec::new();
        for _ in 0..12 {
            let path = 10.0 + 2.0 / 3.0 * (positions[0].x - 5.0).abs();
            agents.step(&graph, &mut positions, &mut at, &[[0, 1]], &[state(path)], &limits, &w);
            xs.push(positions[0].x);
        }
        assert!(xs.windows(2).all(|p| p[1] <= p[0]), "the agent turned away again: {xs:?}");
        assert!(xs[11] < 6.5 && xs[11] > 4.5, "the agent is at {} (remembered 5, displaced to 8): {xs:?}", xs[11]);
        // The other agent, displaced nowhere, also only moves toward its own best (its start).
        assert!(positions[1].distance(DVec3::new(15.0, 1.0, 1.0)) < 1e-9);
    }
}
