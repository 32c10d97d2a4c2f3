//! Print-model benchmarks (from the print-model issue).
//!
//! - `print/orient_50k_triangles`: the whole orientation search (about 240
//!   candidates scored with one sample per overhanging face, 6 refined,
//!   finalists scored at 0.01 m) of a lumpy 0.8 m body of 50k triangles
//!   with overhangs on every side.
//! - `print/support_50k_triangles`: one fine support estimate (0.01 m
//!   sampling) of it, the step the search repeats per finalist.
//! - `print/print_module_0.2m`: the whole print model (cast candidates,
//!   3 mm formwork by OpenVDB offset and Manifold for the best four, each
//!   opened, supported and sliced at 0.6 mm) of the body scaled to 0.2 m.
//! - `print/fast_estimate_<n>_voxels`: the cast's voxel-only estimate, on
//!   the body voxelized at 0.01 m; `print/lattice_estimate_<n>_voxels`: the
//!   one the agent loop calls per module per step, on the same voxels.
#![allow(missing_docs)] // criterion_group! generates an undocumented pub fn

use criterion::{criterion_group, criterion_main, Criterion};
use glam::DVec3;
use swarmcast::foundation::shapes::star_body;
use swarmcast::stages::print::{fast_estimate, lattice_estimate, orient, print_module, PrintParams, SupportModel};
use swarmcast::stages::voxel::{voxelize, VoxelParams};

fn benches(c: &mut Criterion) {
    let body = star_body(125, 201, |theta, phi| {
        DVec3::splat(0.4 * (1.0 + 0.25 * (3.0 * phi).sin() * (2.0 * theta).sin() + 0.15 * (5.0 * theta).cos()))
    });
    println!("print bench: {} triangles", body.triangles.len());
    let params = PrintParams::default();
    let o = orient(&body, &params).unwrap();
    println!("print bench: chosen down {:?}: {:?}", o.down, o.support);
    let mut g = c.benchmark_group("print");
    g.sample_size(10);
    g.bench_function("orient_50k_triangles", |b| b.iter(|| orient(&body, &params).unwrap()));
    let model = SupportModel::new(&body);
    g.bench_function("support_50k_triangles", |b| b.iter(|| model.estimate(o.down, 45.0, 0.01)));
    let small = body.map_positions(|p| p * 0.25);
    let printed = print_module(&small, &params).unwrap();
    println!(
        "print bench: 0.2 m body: shell {:.1} cm³, {} layers, path {:.1} m, support {:.1} cm³",
        printed.shell_volume_m3 * 1e6,
        printed.path.layers,
        printed.path.print_path_m,
        printed.support.support_volume_m3 * 1e6
    );
    g.bench_function("print_module_0.2m", |b| b.iter(|| print_module(&small, &params).unwrap()));
    let v = voxelize(&body, None, &VoxelParams { voxel_size: 0.01, ..Default::default() }).unwrap();
    println!(
        "print bench: fast estimate on {} voxels: {:?}",
        v.coords.len(),
        fast_estimate(&v.coords, &v.frame, &params, &|_| false)
    );
    g.bench_function(format!("fast_estimate_{}_voxels", v.coords.len()), |b| {
        b.iter(|| fast_estimate(&v.coords, &v.frame, &params, &|_| false))
    });
    g.bench_function(format!("lattice_estimate_{}_voxels", v.coords.len()), |b| {
        b.iter(|| lattice_estimate(&v.coords, &v.frame, &params.printer))
    });
    g.finish();
}

criterion_group!(print_benches, benches);
criterion_main!(print_benches);
