//! The negotiation's promise: with `modules = "auto"`, every module within
//! its limits on the exact cut, or an infeasibility error up front — on
//! generated elements no parameter was tuned on (element seed 57; the
//! sweep in `scripts/negotiation-sweep` tuned on seed 41), under perturbed
//! tie-breaking, at any thread count.

use rand::rngs::StdRng;
use rand::SeedableRng;
use std::process::Command;
use swarmcast::app::config::{Config, DeflectionSource};
use swarmcast::app::pipeline::modularize_element;
use swarmcast::foundation::mesh::Mesh;
use swarmcast::foundation::shapes::families::{generate, ParamRange, ShapeClass};
use swarmcast::stages::agents::{modularize, AgentParams, Limits};
use swarmcast::stages::voxel::{voxelize_element, VoxelParams};

/// Generated printed elements of `families`, from the holdout ranges.
fn unseen(seed: u64, families: &[(ShapeClass, &'static str)]) -> Vec<(String, Mesh)> {
    let mut rng = StdRng::seed_from_u64(seed);
    families
        .iter()
        .enumerate()
        .map(|(i, &(class, family))| {
            (format!("{family}_{seed}_{i:02}"), generate(class, family, &mut rng, ParamRange::Holdout).unwrap().mesh)
        })
        .collect()
}

fn config(max_dimension_m: f64, max_mass_kg: f64, seed: u64) -> Config {
    let mut config = Config { seed, ..Config::default() };
    config.deflection.source = DeflectionSource::None;
    config.modularize.variants = 1;
    config.agents.limits = Limits { max_dimension_m, max_mass_kg, ..Limits::default() };
    config
}

/// The smaller printer of the report (1.2 m, 900 kg), on a wall, a
/// beam with a freeform soffit, a tapered and a twisted column: every
/// exact module within its limits, the count near its lower bound, the
/// partition exact.
#[test]
fn an_adaptive_count_brings_every_exact_module_within_a_smaller_printers_limits() {
    let elements = unseen(
        57,
        &[
            (ShapeClass::Combinatorial, "sculpted_sides"),
            (ShapeClass::Combinatorial, "curved_soffit"),
            (ShapeClass::Combinatorial, "tapered"),
            (ShapeClass::Custom, "twisted"),
        ],
    );
    let mut ratios = Vec::new();
    for (name, mesh) in &elements {
        let e = match modularize_element(mesh, &config(1.2, 900.0, 1), &Default::default(), name) {
            Ok(e) => e,
            // Refused up front, naming the element and the figure.
            Err(err) if err.is_infeasible() => {
                eprintln!("{err}");
                assert!(err.to_string().contains(name.as_str()), "{err}");
                continue;
            }
            Err(err) => panic!("{name}: {err}"),
        };
        let n = &e.run.negotiation;
        eprintln!(
            "{name}: {} modules, lower bound {} ({:?}), {} splits, {} merges, {} exact retries, {} steps, thinnest {} voxels",
            e.figures.len(),
            n.lower_bound,
            n.bound,
            n.splits,
            n.merges,
            n.exact_retries,
            e.run.steps.len(),
            n.min_thickness_voxels
        );
        for (id, f) in e.figures.iter().enumerate() {
            assert!(f.within_limits, "{name} module {id}: {:.0} kg, {:.3} m", f.mass_kg, f.dimensions_m[0]);
        }
        let partition = swarmcast::app::pipeline::PartitionRow::from(&e.partition);
        assert!(partition.exact(), "{name}: not an exact partition ({:.1e})", partition.relative_difference);
        assert!(n.adaptive && n.modules == e.figures.len());
        assert!(e.figures.len() >= n.lower_bound, "{name}: fewer modules than the lower bound");
        ratios.push(e.figures.len() as f64 / n.lower_bound as f64);
    }
    assert!(ratios.len() >= 3, "{} of 4 elements were modularized", ratios.len());
    let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
    eprintln!("modules / lower bound: {ratios:?}, mean {mean:.3}");
    assert!(mean <= 1.4, "modules reached are {mean:.2}× the lower bound on average");
}

/// Ties between equally short voxel paths broken three other ways: the run
/// still ends with every exact module within the limits.
#[test]
fn perturbed_tie_breaking_still_settles_within_the_limits() {
    let elements = unseen(57, &[(ShapeClass::Custom, "twisted"), (ShapeClass::Combinatorial, "tapered")]);
    for (name, mesh) in &elements {
        let mut counts = Vec::new();
        let mut labels = Vec::new();
        for tie_order in [0, 11, 12, 13] {
            let mut config = config(1.2, 900.0, 1);
            config.agents.tie_order = tie_order;
            let e = modularize_element(mesh, &config, &Default::default(), name).unwrap();
            let outside: Vec<usize> = (0..e.figures.len()).filter(|&i| !e.figures[i].within_limits).collect();
            for &i in &outside {
                let (f, m) = (&e.figures[i], &e.run.modules[i]);
                eprintln!(
                    "{name} tie {tie_order} module {i}: exact {:.0} kg {:.3} m, voxels {:.0} kg {:.3} m; {:?} {:?}",
                    f.mass_kg, f.dimensions_m[0], m.mass_kg, m.dimension_m, e.run.stop_reason, e.run.negotiation
                );
            }
            assert!(outside.is_empty(), "{name}, tie order {tie_order}: modules {outside:?} outside the limits");
            counts.push(e.figures.len());
            labels.push(e.run.labels.clone());
        }
        assert!(labels.windows(2).any(|w| w[0] != w[1]), "{name}: the tie orders changed nothing");
        eprintln!("{name}: modules per tie order {counts:?}");
    }
}

/// Splits and merges are made in a fixed order: the same run at 1 and 2
/// threads.
#[test]
fn an_adaptive_run_is_the_same_at_any_thread_count() {
    let (name, mesh) = &unseen(57, &[(ShapeClass::Combinatorial, "curved_soffit")])[0];
    let voxels = voxelize_element(mesh, &VoxelParams::default()).unwrap();
    let params = AgentParams {
        modules: 3,
        adapt: true,
        limits: Limits { max_dimension_m: 1.0, max_mass_kg: 600.0, ..Limits::default() },
        ..AgentParams::default()
    };
    let at = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let run = pool.install(|| modularize(&voxels, None, &params, name).unwrap());
        (run.labels.clone(), serde_json::to_string(&run).unwrap())
    };
    let (one, two) = (at(1), at(2));
    assert!(one.1.contains("\"splits\":") && !one.1.contains("\"splits\":0"), "no split happened: {}", one.1);
    assert!(one == two, "adaptive runs differ between 1 and 2 threads");
}

/// The agents' clusters are updated each step from what the moved agents
/// change (paths of pairs that moved, the clusters those paths held,
/// modules that gained or lost voxels): the whole run — every step's
/// figures, the trajectory, splits and merges, the final modules — is the
/// one clustering from scratch at every step gives, also with ties broken
/// another way and with a deflection field.
#[test]
fn updating_the_clusters_each_step_gives_the_run_clustering_from_scratch_gives() {
    let (name, mesh) = &unseen(91, &[(ShapeClass::Custom, "shell")])[0];
    let voxels = voxelize_element(mesh, &VoxelParams::default()).unwrap();
    let field: Vec<f32> = voxels.coords.iter().map(|c| ((c.x as f32) * 0.3 + (c.y as f32) * 0.2).sin()).collect();
    for (tie_order, with_field) in [(0, false), (3, true)] {
        let params = AgentParams {
            modules: 4,
            adapt: true,
            tie_order,
            limits: Limits { max_dimension_m: 1.2, max_mass_kg: 900.0, ..Limits::default() },
            ..AgentParams::default()
        };
        let field = with_field.then_some(field.as_slice());
        let run = |full_reclustering: bool| {
            let params = AgentParams { full_reclustering, snapshot_every: 5, ..params };
            modularize(&voxels, field, &params, name).unwrap()
        };
        let (updated, full) = (run(false), run(true));
        // Run's equality covers labels, distances, every step's figures,
        // the trajectory and the snapshots.
        assert!(updated == full, "{name}, tie order {tie_order}: the runs differ");
        let steps = updated.steps.len();
        eprintln!("{name}, tie order {tie_order}: {steps} steps, {:?}, identical", updated.negotiation);
        assert!(steps > 20, "{name}: only {steps} steps");
    }
}

/// An element thicker than the dimension limit is refused before the
/// agents run, in its row of the report, with exit code 3; the other
/// elements finish.
#[test]
fn run_flags_an_element_that_cannot_fit_and_finishes_the_others() {
    // The twisted column (0.57 m thick) and a standard slab, as one model.
    let dir = crate::common::scratch("infeasible");
    let input = crate::common::model_of(&dir, "two.obj", &["custom_column_twisted_01", "standard_slab_01"]);
    let out = dir.path("out");
    let o = Command::new(env!("CARGO_BIN_EXE_swarmcast"))
        .args(["run", input.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"])
        .args(["--set", "agents.limits.max_dimension_m=0.35", "--set", "deflection.source=\"none\""])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{stderr}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let failed = report["failed"].as_array().unwrap();
    assert_eq!(failed.len(), 1, "{failed:?}");
    let error = failed[0]["error"].as_str().unwrap();
    assert_eq!(failed[0]["name"], "custom_column_twisted_01");
    assert_eq!(failed[0]["infeasible"], true);
    assert!(
        error.contains("its thickness is 0.") && error.contains("over the 0.35 m module dimension limit"),
        "{error}"
    );
    assert!(error.contains("cut_through_thickness"), "the advice is missing: {error}");
    let elements = report["elements"].as_array().unwrap();
    assert_eq!(elements.len(), 1);
    assert_eq!(elements[0]["name"], "standard_slab_01");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("cannot fit the limits"), "{md}");
}
