//! The whole pipeline on the fixture model: `swarmcast demo` with the
//! default configuration, its wall time, and the time of each stage per
//! element and summed over elements (elements run in parallel, so the sums
//! are element-seconds, not wall time).
//!
//! A full run takes over a minute; under `cargo test` (no `--bench`) it
//! says so and does nothing.

#![allow(missing_docs)]

use std::process::Command;
use std::time::Instant;

fn main() {
    if !std::env::args().any(|a| a == "--bench") {
        println!("pipeline bench: run with `cargo bench --bench pipeline` (a full demo run, over a minute)");
        return;
    }
    let out = tempfile::tempdir().unwrap();
    let start = Instant::now();
    let run = Command::new(env!("CARGO_BIN_EXE_swarmcast"))
        .args(["demo", "--quiet", "--timings", "--out"])
        .arg(out.path().join("demo"))
        .output()
        .unwrap();
    let wall = start.elapsed().as_secs_f64();
    // The stage table goes to stderr (stdout may carry --json).
    let text = String::from_utf8_lossy(&run.stderr);
    assert!(
        run.status.code().is_some_and(|c| c == 0 || c == 3),
        "demo failed: {}{text}",
        String::from_utf8_lossy(&run.stdout)
    );
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split_whitespace().collect();
    let stages = &header[1..header.len() - 1];
    let mut sums = vec![0.0; stages.len()];
    println!("{}", text.trim_end());
    for line in lines {
        let cells: Vec<&str> = line.split_whitespace().collect();
        for (s, c) in sums.iter_mut().zip(&cells[1..]) {
            *s += c.parse::<f64>().unwrap();
        }
    }
    let named: Vec<String> = stages.iter().zip(&sums).map(|(n, s)| format!("{n} {s:.1} s")).collect();
    println!(
        "pipeline bench: demo wall time {wall:.1} s (target 120 s); stage sums over elements: {}",
        named.join(", ")
    );
}
