//! The negotiation sweep (`scripts/negotiation-sweep`): generated printed
//! elements that no parameter was tuned on (the holdout ranges of the
//! printed families, the caller's element seed) × agent seeds × limit sets,
//! each modularized and cut exactly as `swarmcast modularize` does (one
//! variant, no deflection field), judged on the exact modules.
//!
//! `cargo run --release --example negotiation_sweep -- ELEMENT_SEED COUNT SEEDS [VOXEL_M]`
//!
//! Prints one tab-separated row per run and a summary per limit set.
//! `SWEEP_ONLY=name` runs the elements whose name contains it;
//! `SWEEP_VERBOSE=1` adds every module's exact and voxel figures (stderr).

use swarmcast::app::config::{Config, DeflectionSource};
use swarmcast::app::pipeline::modularize_element;
use swarmcast::foundation::shapes::families::holdout_elements;
use swarmcast::stages::agents::Limits;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (seed, count, seeds) = match args.as_slice() {
        [a, b, c] | [a, b, c, _] => (a.parse::<u64>()?, b.parse::<usize>()?, c.parse::<u64>()?),
        _ => return Err("usage: negotiation_sweep ELEMENT_SEED COUNT SEEDS [VOXEL_M]".into()),
    };
    let voxel: f64 = args.get(3).map_or(Ok(0.05), |v| v.parse())?;
    let elements = holdout_elements(seed, count)?;
    let limit_sets = [(1.5, 2000.0), (1.2, 900.0), (1.0, 600.0)];
    println!(
        "limits\telement\tseed\toutcome\tsteps\tmodules\tlower_bound\tworst_side_m\tworst_mass_kg\tmin_thickness_vox"
    );
    for (dimension, mass) in limit_sets {
        let (mut runs, mut fine, mut infeasible, mut ratio_sum, mut counted) = (0, 0, 0, 0.0, 0);
        let only = std::env::var("SWEEP_ONLY").ok();
        for (name, mesh) in &elements {
            if only.as_ref().is_some_and(|o| !name.contains(o.as_str())) {
                continue;
            }
            for s in 1..=seeds {
                let mut config = Config { seed: s, ..Config::default() };
                config.voxel.voxel_size = voxel;
                config.deflection.source = DeflectionSource::None;
                config.modularize.variants = 1;
                config.agents.limits = Limits { max_dimension_m: dimension, max_mass_kg: mass, ..Limits::default() };
                runs += 1;
                let label = format!("{dimension}m/{mass}kg");
                match modularize_element(mesh, &config, &Default::default(), name) {
                    Ok(e) => {
                        let within = e.figures.iter().all(|f| f.within_limits);
                        fine += usize::from(within);
                        let worst_side = e.figures.iter().map(|f| f.dimensions_m[0]).fold(0.0, f64::max);
                        let worst_mass = e.figures.iter().map(|f| f.mass_kg).fold(0.0, f64::max);
                        let bound = e.run.negotiation.lower_bound;
                        ratio_sum += e.figures.len() as f64 / bound as f64;
                        counted += 1;
                        println!(
                            "{label}\t{name}\t{s}\t{}\t{}\t{}\t{bound}\t{worst_side:.3}\t{worst_mass:.0}\t{}",
                            if within { "within" } else { "OUTSIDE" },
                            e.run.steps.len(),
                            e.figures.len(),
                            e.run.negotiation.min_thickness_voxels,
                        );
                        if std::env::var("SWEEP_VERBOSE").is_ok() {
                            eprintln!(
                                "dims {} voxels {} {:?}",
                                e.clustered.voxels.dims,
                                e.clustered.voxels.coords.len(),
                                e.run.negotiation
                            );
                            for (f, m) in e.figures.iter().zip(&e.run.modules) {
                                eprintln!(
                                    "  exact {:.0} kg {:.3} m | voxels {:.0} kg {:.3} m fill {:.2} thick {}",
                                    f.mass_kg,
                                    f.dimensions_m[0],
                                    m.mass_kg,
                                    m.dimension_m,
                                    m.box_fill,
                                    m.min_thickness_voxels
                                );
                            }
                        }
                    }
                    Err(err) if err.is_infeasible() => {
                        infeasible += 1;
                        println!("{label}\t{name}\t{s}\tinfeasible\t0\t0\t0\t0\t0\t0\t{err}");
                    }
                    Err(err) => println!("{label}\t{name}\t{s}\tFAILED\t0\t0\t0\t0\t0\t0\t{err}"),
                }
            }
        }
        println!(
            "# {dimension} m / {mass} kg: {runs} runs, {fine} within limits, {infeasible} infeasible, {} failed; modules / lower bound {:.3} on average",
            runs - fine - infeasible,
            ratio_sum / counted.max(1) as f64
        );
    }
    Ok(())
}
