//! The print model against PrusaSlicer on modules nobody tuned on
//! (`scripts/print-sweep`): generated printed elements (the holdout ranges
//! of the printed families, the caller's seed), each cut by the random-line
//! baseline (`cluster`) and by the agents (`modularize`), the first modules
//! of each printed at two scales and sliced by PrusaSlicer with the same
//! settings (see `tests/print_sweep.rs`).
//!
//! `cargo run --release --example print_sweep -- SEED COUNT OUT_DIR`
//!
//! Prints one tab-separated row per module and scale and a summary per
//! scale (median and worst error of the wall path against the slicer's
//! perimeters, of the whole path against its extruding path, and the fast
//! estimate's error against the exact model). Writes, per module, the
//! shell STL, the G-code and `layers.tsv` (ours and the slicer's path per
//! layer) into OUT_DIR. `SWEEP_SCALES=desktop,large` picks the scales,
//! `SWEEP_MODULES=3` the modules per element and cutter, `SWEEP_ONLY=name`
//! the elements whose name contains it.

#[path = "../tests/print_sweep.rs"]
mod print_sweep;
#[path = "../tests/slicer.rs"]
mod slicer;

use print_sweep::{scales, sweep, Row, Scale, TOTAL_BOUND, WALL_BOUND};
use std::path::Path;
use swarmcast::foundation::shapes::families::holdout_elements;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [seed, count, out] = args.as_slice() else {
        return Err("usage: print_sweep SEED COUNT OUT_DIR".into());
    };
    let (seed, count, out) = (seed.parse::<u64>()?, count.parse::<usize>()?, Path::new(out));
    std::fs::create_dir_all(out)?;
    let per_cutter: usize = std::env::var("SWEEP_MODULES").map_or(Ok(3), |v| v.parse())?;
    let wanted = std::env::var("SWEEP_SCALES").unwrap_or_else(|_| "desktop,large".into());
    let scales: Vec<Scale> = scales().into_iter().filter(|s| wanted.split(',').any(|w| w == s.name)).collect();
    let only = std::env::var("SWEEP_ONLY").ok();
    let elements: Vec<_> = holdout_elements(seed, count)?
        .into_iter()
        .filter(|(name, _)| only.as_ref().is_none_or(|o| name.contains(o.as_str())))
        .collect();
    println!("element\tcutter\tmodule\tscale\tlayers\twalls_m\tslicer_perimeters_m\twall_err_%\tsupport_m\tslicer_support_m\tslicer_other_m\ttotal_m\tslicer_total_m\ttotal_err_%\tfast_wall_err_%\tfast_total_err_%");
    let mut rows = Vec::new();
    sweep(
        &elements,
        seed,
        per_cutter,
        &scales,
        out,
        |row| {
            print_row(&row);
            rows.push(row);
        },
        |failure| eprintln!("{failure}"),
    );
    summary(&rows, &scales);
    Ok(())
}

fn print_row(r: &Row) {
    let pct = |x: Option<f64>| x.map_or("-".into(), |x| format!("{:+.1}", 100.0 * x));
    println!(
        "{}\t{}\t{}\t{:.3}\t{:.3}\t{:+.2}\t{:.3}\t{:.3}\t{:.3}\t{:.3}\t{:.3}\t{:+.2}\t{}\t{}",
        r.label,
        r.scale,
        r.layers,
        r.walls,
        r.slicer_walls,
        100.0 * r.wall_error(),
        r.support,
        r.slicer_support,
        r.slicer_other,
        r.total,
        r.slicer_total,
        100.0 * r.total_error(),
        pct(r.fast_walls),
        pct(r.fast_total),
    );
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn summary(rows: &[Row], scales: &[Scale]) {
    println!();
    println!("scale\tmodules\twall |err| median %\twall worst %\twithin 3 %\ttotal |err| median %\ttotal worst %\twithin 5 %\tsupport share of slicer %\tfast wall mean |err| %\tfast total mean |err| %");
    for scale in scales {
        let of: Vec<&Row> = rows.iter().filter(|r| r.scale == scale.name).collect();
        if of.is_empty() {
            continue;
        }
        let worst = |f: &dyn Fn(&Row) -> f64| {
            of.iter().map(|r| f(r)).fold(0.0f64, |a, b| if b.abs() > a.abs() { b } else { a })
        };
        let mean_abs = |f: &dyn Fn(&Row) -> Option<f64>| {
            let v: Vec<f64> = of.iter().filter_map(|r| f(r)).map(f64::abs).collect();
            100.0 * v.iter().sum::<f64>() / v.len().max(1) as f64
        };
        let support_share =
            of.iter().map(|r| r.slicer_support).sum::<f64>() / of.iter().map(|r| r.slicer_total).sum::<f64>();
        println!(
            "{}\t{}\t{:.2}\t{:+.2}\t{}\t{:.2}\t{:+.2}\t{}\t{:.1}\t{:.1}\t{:.1}",
            scale.name,
            of.len(),
            100.0 * median(of.iter().map(|r| r.wall_error().abs()).collect()),
            100.0 * worst(&|r| r.wall_error()),
            of.iter().filter(|r| r.wall_error().abs() <= WALL_BOUND).count(),
            100.0 * median(of.iter().map(|r| r.total_error().abs()).collect()),
            100.0 * worst(&|r| r.total_error()),
            of.iter().filter(|r| r.total_error().abs() <= TOTAL_BOUND).count(),
            100.0 * support_share,
            mean_abs(&|r| r.fast_walls),
            mean_abs(&|r| r.fast_total),
        );
    }
}
