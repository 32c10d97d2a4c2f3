//! Print-model benchmarks (from the print-model issue).
//!
//! - `print/orient_50k_triangles`: the whole orientation search (about 240
//!   candidates scored with one sample per overhanging face, 6 refined,
//!   finalists scored at 0.01 m) of a lumpy 0.8 m body of 50k triangles
//!   with overhangs on every side.
//! - `print/support_50k_triangles`: one fine support estimate (0.01 m
//!   sampling) of it, the step the search repeats per finalist.
#![allow(missing_docs)] // criterion_group! generates an undocumented pub fn

use criterion::{criterion_group, criterion_main, Criterion};
use glam::DVec3;
use swarmcast::print::{orient, PrintParams, SupportModel};
use swarmcast::shapes::star_body;

fn benches(c: &mut Criterion) {
    let body = star_body(125, 201, |theta, phi| DVec3::splat(0.4 * (1.0 + 0.25 * (3.0 * phi).sin() * (2.0 * theta).sin() + 0.15 * (5.0 * theta).cos())));
    println!("print bench: {} triangles", body.triangles.len());
    let params = PrintParams::default();
    let o = orient(&body, &params).unwrap();
    println!("print bench: chosen down {:?}: {:?}", o.down, o.support);
    let mut g = c.benchmark_group("print");
    g.sample_size(10);
    g.bench_function("orient_50k_triangles", |b| b.iter(|| orient(&body, &params).unwrap()));
    let model = SupportModel::new(&body);
    g.bench_function("support_50k_triangles", |b| b.iter(|| model.estimate(o.down, 45.0, 0.01)));
    g.finish();
}

criterion_group!(print_benches, benches);
criterion_main!(print_benches);
