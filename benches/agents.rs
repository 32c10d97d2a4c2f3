//! The agent loop: one simulation step at about 200k voxels and 24 agents
//! (the fixture's curved wall at 0.025 m, 12 modules), as the difference
//! between a run of one step and a run of none (start, pairing and the
//! first evaluation), both measured here.
//! - `agents/start_238k_voxels_24_agents` and `agents/one_step_…`.

#![allow(missing_docs)] // criterion_group! generates an undocumented pub fn

use criterion::{criterion_group, criterion_main, Criterion};
use swarmcast::agents::{modularize, AgentParams};
use swarmcast::voxel::{voxelize, VoxelParams};

fn agent_step(c: &mut Criterion) {
    let model = swarmcast::mesh::io::load_model(std::path::Path::new("fixtures/sample_model.obj"), swarmcast::mesh::io::Unit::M, &Default::default()).unwrap();
    let element = model.elements.iter().find(|e| e.name() == "combinatorial_wall_curved_01").unwrap();
    let mbb = swarmcast::classify::minimum_bounding_box(&element.mesh().positions, &Default::default()).unwrap();
    let v = voxelize(element.mesh(), Some(&mbb), &VoxelParams { voxel_size: 0.025, ..Default::default() }).unwrap();
    println!("agents bench: {} voxels, 24 agents", v.coords.len());
    let mut g = c.benchmark_group("agents");
    g.sample_size(10);
    for steps in [0, 1] {
        let params = AgentParams { modules: 12, max_steps: steps, ..Default::default() };
        let name = if steps == 0 { "start_238k_voxels_24_agents" } else { "one_step_238k_voxels_24_agents" };
        g.bench_function(name, |b| b.iter(|| modularize(&v, None, &params, "wall").unwrap()));
    }
    g.finish();
}

criterion_group!(benches, agent_step);
criterion_main!(benches);
