//! Deflection-solver benchmarks (targets from the deflection issue).
//!
//! - `fem/solve_<n>k_voxels`: the whole analysis (system set-up, multigrid
//!   hierarchy, conjugate gradients) of the fixture shell standing on its
//!   lowest layer under self-weight, at about 50k, 200k and 800k voxels;
//!   target: 200k under 10 s on 2 cores, iterations nearly flat. Each size
//!   first prints its voxels, iterations and levels.
//! - `fem/column_15k_dofs`: the fixture column's analysis; its system is
//!   written to `$SWARMCAST_BENCH_FEM_PROBLEM` (when set) so `scripts/bench`
//!   can time scikit-fem's solve of the identical system beside it.
#![allow(missing_docs)] // criterion_group! generates an undocumented pub fn

use criterion::{criterion_group, criterion_main, Criterion};
use std::path::Path;
use std::time::Duration;
use swarmcast::foundation::mbb::{minimum_bounding_box, MbbParams};
use swarmcast::foundation::mesh::io::{load_model, Unit};
use swarmcast::foundation::mesh::HygieneParams;
use swarmcast::stages::fem::{self, FemParams, Material};
use swarmcast::stages::voxel::{voxelize, VoxelParams};

fn benches(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let model = load_model(&root.join("fixtures/sample_model.obj"), Unit::M, &HygieneParams::default()).unwrap();
    let params = FemParams { supports: vec!["z-".parse().unwrap()], ..Default::default() };
    let mut g = c.benchmark_group("fem");
    g.sample_size(10).measurement_time(Duration::from_secs(20));

    let column = model.elements.iter().find(|e| e.name() == "custom_column_twisted_01").unwrap();
    let mbb = minimum_bounding_box(&column.mesh().positions, &MbbParams::default()).unwrap();
    let v = voxelize(column.mesh(), Some(&mbb), &VoxelParams { voxel_size: 0.05, ..Default::default() }).unwrap();
    let (p, s, _) = fem::analyse(&v, &params, column.name()).unwrap();
    println!(
        "fem bench column: {} voxels, {} dofs, {} iterations",
        v.coords.len(),
        3 * p.nodes.len(),
        s.convergence.iterations
    );
    if let Ok(path) = std::env::var("SWARMCAST_BENCH_FEM_PROBLEM") {
        std::fs::write(path, p.reference_json(&Material::default())).unwrap();
    }
    g.bench_function("column_15k_dofs", |b| b.iter(|| fem::analyse(&v, &params, column.name()).unwrap()));

    let shell = model.elements.iter().find(|e| e.name() == "custom_shell_01").unwrap();
    let mbb = minimum_bounding_box(&shell.mesh().positions, &MbbParams::default()).unwrap();
    for (name, h) in [("50k", 0.033), ("200k", 0.021), ("800k", 0.0132)] {
        let v = voxelize(shell.mesh(), Some(&mbb), &VoxelParams { voxel_size: h, ..Default::default() }).unwrap();
        let start = std::time::Instant::now();
        let (_, s, _) = fem::analyse(&v, &params, shell.name()).unwrap();
        let c = s.convergence;
        println!(
            "fem bench {name}: {} voxels at {h} m, {} iterations, {} levels, residual {:.1e}, {:.2} s",
            v.coords.len(),
            c.iterations,
            c.levels,
            c.relative_residual,
            start.elapsed().as_secs_f64()
        );
        g.bench_function(format!("solve_{name}_voxels"), |b| {
            b.iter(|| fem::analyse(&v, &params, shell.name()).unwrap())
        });
    }
    g.finish();
}

criterion_group!(fem_benches, benches);
criterion_main!(fem_benches);
