//! Agent-based modularization: each steering behaviour alone, determinism,
//! and what a default run does on the fixture elements.

use glam::{DVec3, IVec3};
use swarmcast::stages::agents::{count_lower_bound, modularize, modularize_from, AgentParams, Limits, Steering};
use swarmcast::stages::voxel::{voxelize, VoxelParams, Voxelization};

fn fixture_voxels(name: &str, voxel: f64) -> Voxelization {
    let model = swarmcast::foundation::mesh::io::load_model(
        &crate::common::fixture("sample_model.obj"),
        swarmcast::foundation::mesh::io::Unit::M,
        &Default::default(),
    )
    .unwrap();
    let element = model.elements.iter().find(|e| e.name() == name).unwrap();
    let mbb = swarmcast::foundation::mbb::minimum_bounding_box(&element.mesh().positions, &Default::default()).unwrap();
    voxelize(element.mesh(), Some(&mbb), &VoxelParams { voxel_size: voxel, ..Default::default() }).unwrap()
}

/// A 3 × 0.3 × 0.3 m bar of 60 × 6 × 6 voxels of 0.05 m.
fn bar() -> Voxelization {
    let mesh = swarmcast::foundation::shapes::box_mesh(DVec3::ZERO, DVec3::new(3.0, 0.3, 0.3));
    let v = voxelize(&mesh, None, &VoxelParams { voxel_size: 0.05, ..Default::default() }).unwrap();
    assert_eq!(v.coords.len(), 60 * 36);
    v
}

/// Every weight zero: nothing steers.
fn still() -> Steering {
    Steering {
        size_attraction: 0.0,
        undersize_separation: 0.0,
        centring: 0.0,
        separation: 0.0,
        cohesion: 0.0,
        memory: 0.0,
        ..Default::default()
    }
}

/// Pair A at x = 5 and 40, pair B at x = 50 and 55, along the bar's axis.
fn two_pairs() -> Vec<IVec3> {
    [5, 40, 50, 55].iter().map(|&x| IVec3::new(x, 3, 3)).collect()
}

#[test]
fn size_attraction_shrinks_an_oversized_module() {
    let v = bar();
    // A spans x 0 … 45 (2.25 m), over a 1.5 m limit; B is within it.
    let params = AgentParams {
        limits: Limits { max_dimension_m: 1.5, max_mass_kg: 1e6, min_mass_kg: 0.0 },
        steering: Steering { size_attraction: 0.8, ..still() },
        max_steps: 40,
        ..Default::default()
    };
    let start = modularize_from(&v, None, &two_pairs(), &AgentParams { max_steps: 0, ..params }, "bar").unwrap();
    let run = modularize_from(&v, None, &two_pairs(), &params, "bar").unwrap();
    let (before, after) = (start.modules[0].dimension_m, run.modules[0].dimension_m);
    eprintln!(
        "oversized module: {before:.2} m → {after:.2} m; its neighbour {:.2} → {:.2} m",
        start.modules[1].dimension_m, run.modules[1].dimension_m
    );
    assert!(before > 2.2 && after < before - 0.3, "{before} → {after}");
    assert!(run.modules[1].dimension_m > start.modules[1].dimension_m);
}

#[test]
fn separation_grows_an_undersized_module() {
    let v = bar();
    // B spans x 45 … 60 (15 × 36 voxels, 162 kg), under a 300 kg minimum.
    let params = AgentParams {
        limits: Limits { max_dimension_m: 10.0, max_mass_kg: 1e6, min_mass_kg: 300.0 },
        steering: Steering { undersize_separation: 0.8, ..still() },
        max_steps: 40,
        ..Default::default()
    };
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

pub const PRINTED: [&str; 6] = [
    "combinatorial_wall_curved_01",
    "combinatorial_beam_soffit_01",
    "combinatorial_column_sculpted_01",
    "custom_column_twisted_01",
    "custom_shell_01",
    "custom_node_branching_01",
];

/// A default run on every printed fixture element ends at rest with every
/// module within its limits, each one face-connected cluster.
#[test]
fn default_runs_on_the_fixture_elements() {
    // As the pipeline runs them (`modules = "auto"`): from the lower bound,
    // the count adapting. (A fixed count, even auto_modules', may leave the
    // shell trading voxels at its limits to the step limit: issue #19.)
    for name in PRINTED {
        let v = fixture_voxels(name, 0.05);
        let mut params = AgentParams { adapt: true, ..Default::default() };
        params.modules = count_lower_bound(&v, &params.limits, params.density_kg_m3).modules();
        let run = modularize(&v, None, &params, name).unwrap();
        params.modules = run.modules.len();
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
        let limits = params.steering_limits();
        for (i, m) in run.modules.iter().enumerate().filter(|(_, m)| !m.within(&limits)) {
            eprintln!("   module {i}: {:.0} kg, {:.2} m", m.mass_kg, m.dimension_m);
        }
        assert!(last.violations == 0, "{name}: {:?} with {} violations", run.stop_reason, last.violations);
        assert!(run.converged, "{name}: not at rest at the step limit");
        assert!(run.settled_step + params.rest_steps == run.steps.len());
        let graph = swarmcast::stages::cluster::VoxelGraph::new(&v.coords, v.dims);
        let mut labels = run.labels.clone();
        assert_eq!(
            swarmcast::stages::cluster::make_face_connected(&graph, &mut labels),
            0,
            "{name}: a cluster is not face-connected"
        );
        assert!(labels.iter().all(|&l| l >= 0 && (l as usize) < params.modules));
    }
}

/// Exact modules from the agents on every printed fixture element, against
/// the random-line baseline with the same K: the agents' modules partition
/// the element exactly, pass MeshLab and meet every limit on their exact
/// meshes; the baseline's are compared on the same figures.
#[test]
fn agent_modules_are_exact_partitions_within_limits_and_beat_the_baseline() {
    use swarmcast::app::config::{Config, DeflectionSource};
    use swarmcast::app::pipeline::{modularize_element, piece_figures, Ctx};
    use swarmcast::stages::agents::evaluate;
    use swarmcast::stages::cut::{random_line_modules, report::measure, BaselineParams, CutElement, CutParams};
    let model = swarmcast::foundation::mesh::io::load_model(
        &crate::common::fixture("sample_model.obj"),
        swarmcast::foundation::mesh::io::Unit::M,
        &Default::default(),
    )
    .unwrap();
    let dir = crate::common::scratch("agent_modules");
    let mut files = Vec::new();
    let (mut agent_violations, mut baseline_violations, mut agent_path, mut baseline_path) = (0, 0, 0.0, 0.0);
    let (mut worst_mass, mut worst_dimension) = (0.0f64, 0.0f64);
    let voxel = VoxelParams { voxel_size: 0.05, ..Default::default() };
    for name in PRINTED {
        let element = model.elements.iter().find(|e| e.name() == name).unwrap();
        let mut config = Config { voxel, ..Config::default() };
        config.deflection.source = DeflectionSource::None;
        config.modularize.variants = 1;
        let done = modularize_element(element.mesh(), &config, &Ctx::default(), name).unwrap();
        let params = done.agents;
        let baseline = random_line_modules(
            element.mesh(),
            name,
            &BaselineParams { modules: params.modules, seed: 1, voxel, cut: CutParams::default() },
        )
        .unwrap();
        let figures = |c: &CutElement| {
            let exact: Vec<_> = c
                .modules
                .solids
                .iter()
                .map(|s| piece_figures(s, params.density_kg_m3, &params.limits).unwrap())
                .collect();
            let graph = swarmcast::stages::cluster::VoxelGraph::new(&c.voxels.coords, c.voxels.dims);
            let path: f64 = evaluate(
                &graph,
                &c.voxels.frame,
                &c.labels,
                params.modules,
                None,
                params.density_kg_m3,
                &params.print,
                None,
                None,
            )
            .iter()
            .map(|m| m.print_path_m)
            .sum();
            (exact.iter().filter(|e| !e.within_limits).count(), path, exact)
        };
        let (av, ap, exact) = figures(&done.clustered);
        let (bv, bp, _) = figures(&baseline);
        eprintln!("{name}: K {}, agents settled at step {}: {av} modules outside limits, print path {ap:.0} m; random lines: {bv} outside, {bp:.0} m ({:+.1} %)", params.modules, done.run.settled_step, 100.0 * (ap / bp - 1.0));
        let (_, e) = measure(name, element.mesh(), &done.clustered).unwrap();
        assert!(
            (e.modules_volume_sum_m3 / e.volume_m3 - 1.0).abs() < 1e-6,
            "{name}: volumes {} vs {}",
            e.modules_volume_sum_m3,
            e.volume_m3
        );
        assert!(e.max_overlap_m3 < 1e-9 * e.volume_m3, "{name}: overlap {}", e.max_overlap_m3);
        assert_eq!(av, 0, "{name}: exact figures outside the limits: {exact:?}");
        assert!(av <= bv && ap < bp, "{name}: agents {av} outside, {ap} m; random lines {bv} outside, {bp} m");
        // The agents' voxel figures against the exact meshes'.
        for (m, e) in done.run.modules.iter().zip(&exact) {
            let (dm, dd) = (m.mass_kg / e.mass_kg - 1.0, m.dimension_m / e.dimensions_m[0] - 1.0);
            worst_mass = worst_mass.max(dm.abs());
            worst_dimension = worst_dimension.max(dd.abs());
        }
        assert!(done.run.converged);
        for (i, s) in done.clustered.modules.solids.iter().enumerate() {
            let path = dir.path(&format!("{name}_{i}.obj"));
            let mesh = s.to_mesh().unwrap();
            swarmcast::foundation::mesh::io::write_obj(
                &path,
                &[swarmcast::foundation::mesh::io::ObjGroup { name: "module", mesh: &mesh, material: None }],
                None,
            )
            .unwrap();
            files.push(path);
        }
        (agent_violations, baseline_violations, agent_path, baseline_path) =
            (agent_violations + av, baseline_violations + bv, agent_path + ap, baseline_path + bp);
    }
    eprintln!("all six: agents {agent_violations} outside limits, {agent_path:.0} m; random lines {baseline_violations} outside, {baseline_path:.0} m ({:+.1} %)", 100.0 * (agent_path / baseline_path - 1.0));
    eprintln!(
        "voxel figures against the exact modules: mass within {:.1} %, dimension within {:.1} %",
        100.0 * worst_mass,
        100.0 * worst_dimension
    );
    assert!(worst_mass < 0.05 && worst_dimension < 0.10);
    for v in crate::meshlab::meshlab(&files) {
        assert!(
            v.two_manifold && v.boundary_edges == 0,
            "{}: MeshLab: two-manifold {}, {} boundary edges",
            v.file,
            v.two_manifold,
            v.boundary_edges
        );
    }
    assert!(
        agent_violations < baseline_violations,
        "agents {agent_violations} vs baseline {baseline_violations} modules outside their limits"
    );
    assert!(agent_path < baseline_path, "agents {agent_path} m vs baseline {baseline_path} m");
}

/// `swarmcast modularize` writes the kernel's outputs, the agents' keys, the
/// variants with their Pareto front and a convergence plot; the same
/// command gives byte-identical files with 1 and 2 threads; bad input
/// leaves nothing behind.
#[test]
fn modularize_command_writes_the_run_and_its_variants() {
    use std::process::Command;
    let dir = crate::common::scratch("modularize_cli");
    let model = crate::common::fixture("sample_model.obj");
    let run = |threads: &str, out: &std::path::Path, extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_swarmcast"))
            .env("RAYON_NUM_THREADS", threads)
            .arg("modularize")
            .arg(&model)
            .args(["--element", "custom_column_twisted_01", "--variants", "3", "--fix", "z-"])
            .args(extra)
            .arg("--out")
            .arg(out)
            .output()
            .unwrap()
    };
    let (a, b) = (dir.path("one"), dir.path("two"));
    let r = run("1", &a, &[]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(run("2", &b, &[]).status.success());
    for f in [
        "report.json",
        "variants.json",
        "modules.ply",
        "grids.vdb",
        "convergence.png",
        "modules/module_0.obj",
        "modules/module_2.stl",
    ] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f} differs between 1 and 2 threads"
        );
    }
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(a.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["run"]["converged"], true);
    assert_eq!(report["run"]["stop_reason"], "equilibrium");
    assert!(report["run"]["steps"].as_u64().unwrap() > report["run"]["settled_step"].as_u64().unwrap());
    let modules = report["modules"].as_array().unwrap();
    assert_eq!(modules.len(), 3);
    for m in modules {
        for key in [
            "id",
            "volume_m3",
            "mass_kg",
            "dimensions_m",
            "deflection_mean",
            "interface_deflection_mean",
            "neighbours",
            "within_limits",
        ] {
            assert!(!m[key].is_null(), "module lacks {key}: {m}");
        }
        assert!((m["mass_kg"].as_f64().unwrap() / (m["volume_m3"].as_f64().unwrap() * 2400.0) - 1.0).abs() < 1e-9);
    }
    let variants: serde_json::Value = serde_json::from_slice(&std::fs::read(a.join("variants.json")).unwrap()).unwrap();
    assert_eq!(variants["variants"].as_array().unwrap().len(), 3);
    assert!(!variants["pareto_front"].as_array().unwrap().is_empty());
    let best = variants["best"].as_u64().unwrap() as usize;
    assert_eq!(variants["variants"][best]["rank"], 0);
    // Snapshots: the start, every 10 steps and the end.
    let snaps = dir.path("snaps");
    assert!(run("2", &snaps, &["--snapshots", "10"]).status.success());
    let steps = report["run"]["steps"].as_u64().unwrap() as usize;
    let mut names: Vec<String> = std::fs::read_dir(snaps.join("snapshots"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    let mut expected: Vec<String> =
        (0..=steps).step_by(10).chain([steps]).map(|k| format!("step_{k:04}.png")).collect();
    expected.dedup();
    assert_eq!(names, expected);
    // Limits no module can meet: written, exit 3, and the report says so.
    let tight = dir.path("tight");
    let r = run("2", &tight, &["--modules", "2", "--max-dimension", "0.5", "--max-steps", "20"]);
    assert_eq!(r.status.code(), Some(3), "{}", String::from_utf8_lossy(&r.stderr));
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(tight.join("report.json")).unwrap()).unwrap();
    assert!(report["totals"]["outside_limits"].as_u64().unwrap() > 0);
    assert_eq!(report["run"]["stop_reason"], "step_limit");
    // A config file sets the limits; a key it does not know is refused, naming the file.
    let config = dir.path("swarmcast.toml");
    std::fs::write(&config, "[agents.limits]\nmax_dimension_m = 0.9\n").unwrap();
    let r = run("2", &dir.path("config"), &["--config", config.to_str().unwrap()]);
    assert!(r.status.code() == Some(0) || r.status.code() == Some(3), "{}", String::from_utf8_lossy(&r.stderr));
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path("config").join("report.json")).unwrap()).unwrap();
    assert_eq!(report["agents"]["limits"]["max_dimension_m"], 0.9);
    assert!(report["modules"].as_array().unwrap().len() > 3, "auto K follows the tighter limit");
    std::fs::write(&config, "[agents]\nspeed = 2\n").unwrap();
    let r = run("2", &dir.path("config2"), &["--config", config.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&r.stderr).contains("swarmcast.toml"), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(!dir.path("config2").exists());
    // An unknown element: exit 1, the name and the choices in the message, nothing written.
    let bad = dir.path("bad");
    let r = Command::new(env!("CARGO_BIN_EXE_swarmcast"))
        .arg("modularize")
        .arg(&model)
        .args(["--element", "nope", "--out"])
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&r.stderr).contains("nope"));
    assert!(!bad.exists());
}
