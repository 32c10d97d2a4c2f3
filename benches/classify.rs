//! Classification benchmarks.
//!
//! - `classify/fixture_model`: features + classification of all 13 elements
//!   of `fixtures/sample_model.obj` (the work `swarmcast classify` does).
//! - `mbb/blob_200k`: minimum bounding box of a 200k-triangle freeform
//!   mesh (target: under 1 s on 2 cores). `scripts/bench` times trimesh's
//!   `bounds.oriented_bounds` on the same mesh in the same run for a ratio.

#![allow(missing_docs)] // criterion_group! generates an undocumented pub fn

use criterion::{criterion_group, criterion_main, Criterion};
use glam::DVec3;
use std::path::Path;
use swarmcast::foundation::mbb::{minimum_bounding_box, MbbParams};
use swarmcast::foundation::mesh::io::{load_model, write_stl, Unit};
use swarmcast::foundation::mesh::{HygieneParams, Mesh};
use swarmcast::foundation::shapes::star_body;
use swarmcast::stages::classify::{classify_model, shipped_model, FeatureParams};

/// A lumpy closed body with about `2 · lat · lon` triangles.
fn blob(lat: usize, lon: usize) -> Mesh {
    star_body(lat, lon, |theta, phi| {
        let r = 1.0 + 0.2 * (3.0 * theta).sin() * (2.0 * phi).cos() + 0.1 * (5.0 * phi + theta).sin();
        DVec3::new(1.6, 1.0, 0.8) * r
    })
}

fn benches(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let model = load_model(&root.join("fixtures/sample_model.obj"), Unit::M, &HygieneParams::default()).unwrap();
    let nb = shipped_model().model;
    c.bench_function("classify/fixture_model", |b| b.iter(|| classify_model(&model, &nb, &FeatureParams::default())));

    let mesh = blob(300, 336);
    assert!(mesh.triangles.len() >= 200_000, "{}", mesh.triangles.len());
    if let Some(path) = std::env::var_os("SWARMCAST_BENCH_MESH") {
        write_stl(Path::new(&path), &mesh).unwrap();
    }
    // CPU time of one MBB (criterion reports wall time; this machine is noisy).
    let cpu: Vec<f64> = (0..3)
        .map(|_| {
            let start = cpu_seconds();
            let b = minimum_bounding_box(&mesh.positions, &MbbParams::default()).unwrap();
            std::hint::black_box(b);
            cpu_seconds() - start
        })
        .collect();
    let b = minimum_bounding_box(&mesh.positions, &MbbParams::default()).unwrap();
    println!(
        "mbb/blob_200k: {} triangles, CPU {:.2} s (min of 3, all threads), box volume {:.6}",
        mesh.triangles.len(),
        cpu.iter().cloned().fold(f64::INFINITY, f64::min),
        b.volume()
    );
    let mut group = c.benchmark_group("mbb");
    group.sample_size(10);
    group.bench_function("blob_200k", |b| {
        b.iter(|| minimum_bounding_box(&mesh.positions, &MbbParams::default()).unwrap())
    });
    group.finish();
}

/// User + system CPU seconds of this process (Linux /proc, 10 ms ticks).
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let fields: Vec<&str> = stat.rsplit(')').next().unwrap_or("").split_whitespace().collect();
    let ticks = |i: usize| fields.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (ticks(11) + ticks(12)) / 100.0
}

criterion_group!(classify, benches);
criterion_main!(classify);
