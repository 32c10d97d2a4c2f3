//! Voxel kernel benchmarks (targets from the voxel-kernel issue).
//!
//! - `voxel/voxelize_twisted_column`: solid voxelization of the fixture's
//!   twisted column at 0.01 m (the OpenVDB `meshToLevelSet` +
//!   `sdfInteriorMask` reference is not bridged yet).
//! - `cluster/200k_voxels_20_sources`: one full re-clustering (target 25 ms).
#![allow(missing_docs)] // criterion_group! generates an undocumented pub fn

use criterion::{criterion_group, criterion_main, Criterion};
use rand::{Rng, SeedableRng};
use std::path::Path;
use swarmcast::classify::{minimum_bounding_box, MbbParams};
use swarmcast::cluster::{geodesic_clusters, shortest_path, VoxelGraph};
use swarmcast::mesh::io::{load_model, Unit};
use swarmcast::mesh::HygieneParams;
use swarmcast::voxel::{voxelize, VoxelParams};

fn benches(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let model = load_model(&root.join("fixtures/sample_model.obj"), Unit::M, &HygieneParams::default()).unwrap();
    let column = model.elements.iter().find(|e| e.name() == "custom_column_twisted_01").unwrap();
    let mbb = minimum_bounding_box(&column.mesh().positions, &MbbParams::default()).unwrap();
    let fine = VoxelParams { voxel_size: 0.01, ..Default::default() };
    c.bench_function("voxel/voxelize_twisted_column", |b| b.iter(|| voxelize(column.mesh(), Some(&mbb), &fine).unwrap()));

    // About 200k voxels: the twisted column at 0.0133 m.
    let v = voxelize(column.mesh(), Some(&mbb), &VoxelParams { voxel_size: 0.0133, ..Default::default() }).unwrap();
    println!("cluster bench: {} voxels", v.coords.len());
    let graph = VoxelGraph::new(&v.coords, v.dims);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let sources: Vec<Vec<u32>> = (0..20)
        .map(|_| shortest_path(&graph, rng.random_range(0..graph.len() as u32), rng.random_range(0..graph.len() as u32)).unwrap())
        .collect();
    c.bench_function("cluster/200k_voxels_20_sources", |b| b.iter(|| geodesic_clusters(&graph, &sources).unwrap()));
}

criterion_group!(voxel, benches);
criterion_main!(voxel);
