//! Agent-based modularization: each steering behaviour alone, determinism,
//! and what a default run does on the fixture elements.

use glam::{DVec3, IVec3};
use swarmcast::agents::{auto_modules, modularize, modularize_from, AgentParams, Limits, Steering};
use swarmcast::voxel::{voxelize, VoxelParams, Voxelization};

fn fixture_voxels(name: &str, voxel: f64) -> Voxelization {
    let model = swarmcast::mesh::io::load_model(&crate::common::fixture("sample_model.obj"), swarmcast::mesh::io::Unit::M, &Default::default()).unwrap();
    let element = model.elements.iter().find(|e| e.name() == name).unwrap();
    let mbb = swarmcast::classify::minimum_bounding_box(&element.mesh().positions, &Default::default()).unwrap();
    voxelize(element.mesh(), Some(&mbb), &VoxelParams { voxel_size: voxel, ..Default::default() }).unwrap()
}

/// A 3 × 0.3 × 0.3 m bar of 60 × 6 × 6 voxels of 0.05 m.
fn bar() -> Voxelization {
    let mesh = swarmcast::shapes::box_mesh(DVec3::ZERO, DVec3::new(3.0, 0.3, 0.3));
    let v = voxelize(&mesh, None, &VoxelParams { voxel_size: 0.05, ..Default::default() }).unwrap();
    assert_eq!(v.coords.len(), 60 * 36);
    v
}

/// Every weight zero: nothing steers.
fn still() -> Steering {
    Steering { size_attraction: 0.0, undersize_separation: 0.0, centring: 0.0, separation: 0.0, cohesion: 0.0, memory: 0.0, ..Default::default() }
}

/// Pair A at x = 5 and 40, pair B at x = 50 and 55, along the bar's axis.
fn two_pairs() -> Vec<IVec3> {
    [5, 40, 50, 55].iter().map(|&x| IVec3::new(x, 3, 3)).collect()
}

#[test]
fn size_attraction_shrinks_an_oversized_module() {
    let v = bar();
    // A spans x 0 … 45 (2.25 m), over a 1.5 m limit; B is within it.
    let params = AgentParams { limits: Limits { max_dimension_m: 1.5, max_mass_kg: 1e6, min_mass_kg: 0.0 }, steering: Steering { size_attraction: 0.8, ..still() }, max_steps: 40, ..Default::default() };
    let start = modularize_from(&v, None, &two_pairs(), &AgentParams { max_steps: 0, ..params }, "bar").unwrap();
    let run = modularize_from(&v, None, &two_pairs(), &params, "bar").unwrap();
    let (before, after) = (start.modules[0].dimension_m, run.modules[0].dimension_m);
    eprintln!("oversized module: {before:.2} m → {after:.2} m; its neighbour {:.2} → {:.2} m", start.modules[1].dimension_m, run.modules[1].dimension_m);
    assert!(before > 2.2 && after < before - 0.3, "{before} → {after}");
    assert!(run.modules[1].dimension_m > start.modules[1].dimension_m);
}

#[test]
fn separation_grows_an_undersized_module() {
    let v = bar();
    // B spans x 45 … 60 (15 × 36 voxels, 162 kg), under a 300 kg minimum.
    let params = AgentParams { limits: Limits { max_dimension_m: 10.0, max_mass_kg: 1e6, min_mass_kg: 300.0 }, steering: Steering { undersize_separation: 0.8, ..still() }, max_steps: 40, ..Default::default() };
    let start = modularize_from(&v, None, &two_pairs(), &AgentParams { max_steps: 0, ..params }, "bar").unwrap();
    let run = modularize_from(&v, None, &two_pairs(), &params, "bar").unwrap();
    let (before, after) = (start.modules[1].mass_kg, run.modules[1].mass_kg);
    eprintln!("undersized module: {before:.0} kg → {after:.0} kg");
    assert!(before < 300.0 && after > before + 50.0, "{before} → {after}");
}

#[test]
fn same_seed_same_run_at_any_thread_count() {
    let v = fixture_voxels("custom_column_twisted_01", 0.05);
    let params = AgentParams { modules: 3, max_steps: 40, ..Default::default() };
    let at = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let run = pool.install(|| modularize(&v, None, &params, "twisted").unwrap());
        (run.labels.clone(), serde_json::to_string(&run).unwrap(), run.trajectory.clone())
    };
    let (one, two) = (at(1), at(2));
    assert!(one == two, "runs differ between 1 and 2 threads");
    let other_seed = pool_free_run(&v, AgentParams { seed: 2, ..params });
    assert_ne!(other_seed, one.0, "another seed gives the same clusters");
}

fn pool_free_run(v: &Voxelization, params: AgentParams) -> Vec<i32> {
    modularize(v, None, &params, "element").unwrap().labels
}

pub const PRINTED: [&str; 6] = ["combinatorial_wall_curved_01", "combinatorial_beam_soffit_01", "combinatorial_column_sculpted_01", "custom_column_twisted_01", "custom_shell_01", "custom_node_branching_01"];

/// What a default run does on every printed fixture element: every module
/// one face-connected cluster, nothing empty; prints whether it settled.
#[test]
fn default_runs_on_the_fixture_elements() {
    for name in PRINTED {
        let v = fixture_voxels(name, 0.05);
        let mut params = AgentParams::default();
        params.modules = auto_modules(&v, &params.limits, params.density_kg_m3);
        let run = modularize(&v, None, &params, name).unwrap();
        let last = run.steps.last().unwrap();
        eprintln!(
            "{name}: {} voxels, K {}, {:?} at step {}, violations {} (at step 0: {}), fast print path {:.0} m (at step 0: {:.0} m)",
            v.coords.len(),
            params.modules,
            run.stop_reason,
            run.settled_step,
            last.violations,
            run.steps[0].violations,
            last.total_print_path_m,
            run.steps[0].total_print_path_m
        );
        let graph = swarmcast::cluster::VoxelGraph::new(&v.coords, v.dims);
        let mut labels = run.labels.clone();
        assert_eq!(swarmcast::cluster::make_face_connected(&graph, &mut labels), 0, "{name}: a cluster is not face-connected");
        assert!(labels.iter().all(|&l| l >= 0 && (l as usize) < params.modules));
    }
}
