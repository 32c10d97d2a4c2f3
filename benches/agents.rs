//! The agent loop: one simulation step at about 200k voxels and 24 agents
//! (the fixture's curved wall at 0.025 m, 12 modules), as a tenth of the
//! difference between a run of ten steps and a run of none (start, pairing
//! and the first evaluation), both measured here.
//! - `agents/start_238k_voxels_24_agents` and `agents/ten_steps_…`; the
//!   same ten steps with every step clustered from scratch
//!   (`…_full_reclustering`), beside them.
//! - `agents/default_run_curved_wall`: a whole default run (0.05 m voxels,
//!   K from `auto_modules`, one variant) on the largest printed fixture
//!   element, to its equilibrium; and clustered from scratch every step
//!   (`…_full_reclustering`).

#![allow(missing_docs)] // criterion_group! generates an undocumented pub fn

use criterion::{criterion_group, criterion_main, Criterion};
use swarmcast::stages::agents::{auto_modules, modularize, AgentParams};
use swarmcast::stages::voxel::{voxelize, VoxelParams};

fn agent_step(c: &mut Criterion) {
    let model = swarmcast::foundation::mesh::io::load_model(
        std::path::Path::new("fixtures/sample_model.obj"),
        swarmcast::foundation::mesh::io::Unit::M,
        &Default::default(),
    )
    .unwrap();
    let element = model.elements.iter().find(|e| e.name() == "combinatorial_wall_curved_01").unwrap();
    let mbb = swarmcast::foundation::mbb::minimum_bounding_box(&element.mesh().positions, &Default::default()).unwrap();
    let v = voxelize(element.mesh(), Some(&mbb), &VoxelParams { voxel_size: 0.025, ..Default::default() }).unwrap();
    println!("agents bench: {} voxels, 24 agents", v.coords.len());
    let mut g = c.benchmark_group("agents");
    g.sample_size(10);
    for (steps, full_reclustering, name) in [
        (0, false, "start_238k_voxels_24_agents"),
        (10, false, "ten_steps_238k_voxels_24_agents"),
        (10, true, "ten_steps_238k_voxels_24_agents_full_reclustering"),
    ] {
        let params = AgentParams { modules: 12, max_steps: steps, full_reclustering, ..Default::default() };
        g.bench_function(name, |b| b.iter(|| modularize(&v, None, &params, "wall").unwrap()));
    }
    let v = voxelize(element.mesh(), Some(&mbb), &VoxelParams { voxel_size: 0.05, ..Default::default() }).unwrap();
    let mut params = AgentParams::default();
    params.modules = auto_modules(&v, &params.limits, params.density_kg_m3);
    let run = modularize(&v, None, &params, "wall").unwrap();
    println!(
        "agents bench: default run, {} voxels, {} modules: {:?} at step {}",
        v.coords.len(),
        params.modules,
        run.stop_reason,
        run.settled_step
    );
    g.bench_function("default_run_curved_wall", |b| b.iter(|| modularize(&v, None, &params, "wall").unwrap()));
    let full = AgentParams { full_reclustering: true, ..params };
    g.bench_function("default_run_curved_wall_full_reclustering", |b| {
        b.iter(|| modularize(&v, None, &full, "wall").unwrap())
    });
    g.finish();
}

criterion_group!(benches, agent_step);
criterion_main!(benches);
