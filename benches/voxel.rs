//! Voxel-kernel benchmarks, each next to the reference doing the same work
//! (targets from the voxel-kernel issue). `scripts/bench` prints the ratios.
//!
//! - `voxelize/ours` vs `voxelize/openvdb`: solid voxelization of the
//!   fixture's twisted column at 0.01 m, against OpenVDB's `meshToLevelSet`
//!   and `sdfInteriorMask` on the same mesh, frame and voxel size, in
//!   process CPU time (both use every core); target: ours no slower.
//! - `cluster/200k_voxels_20_sources`: one full re-clustering (wall time;
//!   target under 25 ms).
//! - `extract/<mode>_12_modules` vs `extract/<mode>_12_intersections`: the
//!   whole cut of 12 modules from clustered voxels (labels, cutters,
//!   intersections, fragment passes, welding) against the 12 Manifold
//!   intersections of the same element with the same (first-pass) cutters
//!   alone, each cutter converted for Manifold in the same parallel task,
//!   wall time; target: within 1.5×.
//! - With `SWARMCAST_BENCH_CUTTERS=DIR`, the element and each mode's
//!   first-pass cutters are written to `DIR/<mode>/` as OBJ, and
//!   `benches/manifold_reference.py DIR` times the same 12 intersections
//!   through the `manifold3d` Python package of the Manifold version we
//!   build (`scripts/bench` prints the ratio; target: within 1.1×).
#![allow(missing_docs)] // criterion_group! generates an undocumented pub fn

use cpu_time::ProcessTime;
use criterion::{criterion_group, criterion_main, Criterion};
use rand::{Rng, SeedableRng};
use rayon::prelude::*;
use std::path::Path;
use std::time::Duration;
use swarmcast::foundation::grid::mesh_to_level_set;
use swarmcast::foundation::mbb::{minimum_bounding_box, MbbParams};
use swarmcast::foundation::mesh::io::{load_model, write_obj, ObjGroup, Unit};
use swarmcast::foundation::mesh::HygieneParams;
use swarmcast::foundation::solid::Solid;
use swarmcast::stages::cluster::{geodesic_clusters, make_face_connected, shortest_path, VoxelGraph};
use swarmcast::stages::cut::{cut_element, first_cutters, CutParams, Interface};
use swarmcast::stages::voxel::{voxelize, VoxelParams};

/// Runs `f` `iters` times and returns the process CPU time it took.
fn cpu<T>(iters: u64, mut f: impl FnMut() -> T) -> Duration {
    let start = ProcessTime::now();
    for _ in 0..iters {
        std::hint::black_box(f());
    }
    start.elapsed()
}

fn benches(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let model = load_model(&root.join("fixtures/sample_model.obj"), Unit::M, &HygieneParams::default()).unwrap();
    let column = model.elements.iter().find(|e| e.name() == "custom_column_twisted_01").unwrap();
    let mbb = minimum_bounding_box(&column.mesh().positions, &MbbParams::default()).unwrap();
    let fine = VoxelParams { voxel_size: 0.01, ..Default::default() };
    let frame = voxelize(column.mesh(), Some(&mbb), &fine).unwrap().frame;
    let mut g = c.benchmark_group("voxelize");
    g.sample_size(20);
    g.bench_function("ours", |b| b.iter_custom(|n| cpu(n, || voxelize(column.mesh(), Some(&mbb), &fine).unwrap())));
    g.bench_function("openvdb", |b| {
        b.iter_custom(|n| cpu(n, || mesh_to_level_set(column.mesh(), &frame, 3.0).unwrap().interior_mask(0.0).unwrap()))
    });
    g.finish();

    // About 200k voxels: the twisted column at 0.0133 m.
    let v = voxelize(column.mesh(), Some(&mbb), &VoxelParams { voxel_size: 0.0133, ..Default::default() }).unwrap();
    println!("cluster bench: {} voxels", v.coords.len());
    let graph = VoxelGraph::new(&v.coords, v.dims);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let sources: Vec<Vec<u32>> = (0..20)
        .map(|_| {
            shortest_path(&graph, rng.random_range(0..graph.len() as u32), rng.random_range(0..graph.len() as u32))
                .unwrap()
        })
        .collect();
    c.bench_function("cluster/200k_voxels_20_sources", |b| b.iter(|| geodesic_clusters(&graph, &sources).unwrap()));

    // 12 modules of the column at 0.02 m (the FACTS reference setting).
    let v = voxelize(column.mesh(), Some(&mbb), &VoxelParams { voxel_size: 0.02, ..Default::default() }).unwrap();
    let graph = VoxelGraph::new(&v.coords, v.dims);
    let sources: Vec<Vec<u32>> = (0..12)
        .map(|_| {
            shortest_path(&graph, rng.random_range(0..graph.len() as u32), rng.random_range(0..graph.len() as u32))
                .unwrap()
        })
        .collect();
    let clustering = geodesic_clusters(&graph, &sources).unwrap();
    let mut labels = clustering.labels.clone();
    make_face_connected(&graph, &mut labels);
    let distance: Vec<f32> = clustering.distance.iter().map(|&d| d as f32 / 10.0).collect();
    let mut g = c.benchmark_group("extract");
    g.sample_size(10);
    for (mode, interface) in [("voxel", Interface::Voxel), ("fine", Interface::Fine), ("planar", Interface::Planar)] {
        let params = CutParams { interface, ..Default::default() };
        let meshes = first_cutters(column.mesh(), &v, &labels, &distance, 12, &params).unwrap();
        println!(
            "extract bench ({mode}): {} cutter triangles",
            meshes.iter().map(|m| m.triangles.len()).sum::<usize>()
        );
        if let Some(dir) = std::env::var_os("SWARMCAST_BENCH_CUTTERS") {
            write_cutters(&Path::new(&dir).join(mode), column.mesh(), &meshes);
        }
        g.bench_function(format!("{mode}_12_modules"), |b| {
            // The voxels move into the result; their copy is not timed.
            b.iter_batched(
                || v.clone(),
                |v| cut_element(column.mesh(), v, &labels, &distance, 12, &params, "column").unwrap(),
                criterion::BatchSize::LargeInput,
            )
        });
        g.bench_function(format!("{mode}_12_intersections"), |b| {
            b.iter(|| {
                meshes
                    .par_iter()
                    .map(|m| {
                        Solid::from_mesh(column.mesh(), "column")
                            .unwrap()
                            .intersection(&Solid::from_mesh(m, "cutter").unwrap(), "module")
                            .unwrap()
                    })
                    .collect::<Vec<_>>()
            })
        });
    }
    // The demo's curved wall, cut planar along the clusters the agents
    // negotiate for it at the default configuration.
    let wall = model.elements.iter().find(|e| e.name() == "combinatorial_wall_curved_01").unwrap();
    let config = swarmcast::app::config::Config::default();
    let e = swarmcast::app::pipeline::modularize_element(wall.mesh(), &config, &Default::default(), "wall").unwrap();
    let (v, labels, distance, modules) = (e.clustered.voxels, e.run.labels, e.run.distance, e.agents.modules);
    let params = CutParams { interface: Interface::Planar, ..Default::default() };
    let meshes = first_cutters(wall.mesh(), &v, &labels, &distance, modules, &params).unwrap();
    let cut = cut_element(wall.mesh(), v.clone(), &labels, &distance, modules, &params, "wall").unwrap();
    println!(
        "extract bench (planar, curved wall, the agents' {} modules): {} cutter triangles, placement {:?}",
        modules,
        meshes.iter().map(|m| m.triangles.len()).sum::<usize>(),
        cut.placement_checks
    );
    g.bench_function("planar_wall_agents_modules", |b| {
        b.iter_batched(
            || v.clone(),
            |v| cut_element(wall.mesh(), v, &labels, &distance, modules, &params, "wall").unwrap(),
            criterion::BatchSize::LargeInput,
        )
    });
    g.bench_function("planar_wall_agents_intersections", |b| {
        b.iter(|| {
            meshes
                .par_iter()
                .map(|m| {
                    Solid::from_mesh(wall.mesh(), "wall")
                        .unwrap()
                        .intersection(&Solid::from_mesh(m, "cutter").unwrap(), "module")
                        .unwrap()
                })
                .collect::<Vec<_>>()
        })
    });
    g.finish();
}

/// The element and its cutters as OBJ files (full precision) for the
/// reference script.
fn write_cutters(
    dir: &Path,
    element: &swarmcast::foundation::mesh::Mesh,
    cutters: &[swarmcast::foundation::mesh::Mesh],
) {
    std::fs::create_dir_all(dir).unwrap();
    write_obj(&dir.join("element.obj"), &[ObjGroup { name: "element", mesh: element, material: None }], None).unwrap();
    for (i, m) in cutters.iter().enumerate() {
        let name = format!("cutter_{i:02}");
        write_obj(&dir.join(format!("{name}.obj")), &[ObjGroup { name: &name, mesh: m, material: None }], None)
            .unwrap();
    }
}

criterion_group!(voxel, benches);
criterion_main!(voxel);
