//! The whole pipeline end to end: `swarmcast demo` with a smaller
//! configuration (coarser voxels, thicker formwork walls and layers, a
//! shorter orientation search), every module in MeshLab, every partition,
//! the report's totals against its rows, byte-identical outputs at 1 and 2
//! threads; `run` with a defective element; the configuration file.

use crate::common::*;
use serde_json::Value;
use sha2::{Digest, Sha256};
use std::path::PathBuf;
use std::process::{Command, Output};

fn swarmcast(args: &[&str], threads: &str) -> Output {
    Command::new(env!("CARGO_BIN_EXE_swarmcast"))
        .env("RAYON_NUM_THREADS", threads)
        .args(args)
        .output()
        .expect("run swarmcast")
}

fn all_modules(elements: &[Value]) -> usize {
    elements.iter().map(|e| e["modules"].as_array().unwrap().len()).sum()
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()).max(1e-12)
}

fn sum(rows: &[Value], f: impl Fn(&Value) -> Option<f64>) -> f64 {
    rows.iter().filter_map(f).sum()
}

/// Every total of `totals` is the sum of `rows`' figures.
fn assert_totals(totals: &Value, rows: &[Value], what: &str) {
    assert_eq!(totals["modules"].as_u64().unwrap() as usize, rows.len(), "{what}: module count");
    let outside = rows.iter().filter(|m| !m["within_limits"].as_bool().unwrap()).count();
    assert_eq!(totals["outside_limits"].as_u64().unwrap() as usize, outside, "{what}: outside limits");
    for (key, row_key) in [
        ("volume_m3", None),
        ("mass_kg", None),
        ("overhang_area_m2", Some("overhang_area_m2")),
        ("support_volume_m3", Some("support_volume_m3")),
        ("print_path_m", Some("print_path_m")),
        ("print_time_h", Some("print_time_h")),
        ("material_kg", Some("material_kg")),
    ] {
        let expected = match row_key {
            None => sum(rows, |m| m[key].as_f64()),
            Some(k) => sum(rows, |m| m["print"][k].as_f64()),
        };
        assert!(
            close(totals[key].as_f64().unwrap(), expected, 1e-9),
            "{what}: total {key} {} vs Σ rows {expected}",
            totals[key]
        );
    }
}

#[test]
fn demo_runs_the_whole_pipeline_and_writes_a_checkable_folder() {
    let dir = scratch("pipeline_demo");
    let config = dir.path("small.toml");
    std::fs::write(&config, small_config(3, 2)).unwrap();
    let (one, two) = (dir.path("one"), dir.path("two"));
    let started = std::time::Instant::now();
    let a = swarmcast(&["demo", "--config", config.to_str().unwrap(), "--out", one.to_str().unwrap(), "--json"], "2");
    eprintln!("demo, small config, 2 threads: {:.1} s", started.elapsed().as_secs_f64());
    let report: Value = serde_json::from_slice(&a.stdout).unwrap_or_else(|e| panic!("{e}: {}", text(&a)));
    let elements = report["elements"].as_array().unwrap();
    assert_eq!(elements.len(), 13, "{}", text(&a));
    assert!(report["failed"].as_array().unwrap().is_empty(), "{}", report["failed"]);
    let all_good = elements.iter().all(|e| {
        e["totals"]["outside_limits"] == 0
            && e["totals"]["print_failures"] == 0
            && e["run"].get("converged").is_none_or(|c| c.as_bool().unwrap())
    });
    assert_eq!(a.status.code(), Some(if all_good { 0 } else { 3 }), "exit code against the report: {}", text(&a));

    // What ran, recorded.
    assert_eq!(report["swarmcast_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(report["config"]["seed"], 3);
    assert_eq!(report["config"]["voxel"]["voxel_size"], 0.08);
    let hash: String = Sha256::digest(std::fs::read(fixture("sample_model.obj")).unwrap())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    assert_eq!(report["input"]["sha256"], hash.as_str());

    // The folder.
    for f in [
        "classification.json",
        "classified_model.obj",
        "classified_model.mtl",
        "classified_model.png",
        "feature_space.png",
        "report.json",
        "report.md",
        "report.html",
        "viewer.js",
        "model.js",
        "model.glb",
        "model.ifc",
        "swarmcast.toml",
    ] {
        assert!(one.join(f).is_file(), "{f} missing");
    }
    let markdown = std::fs::read_to_string(one.join("report.md")).unwrap();
    let mut modules = Vec::new();
    let mut shells = Vec::new();
    for e in elements {
        let (name, folder) = (e["name"].as_str().unwrap(), one.join(e["folder"].as_str().unwrap()));
        assert!(markdown.contains(&format!("## {name} (")), "report.md has no section for {name}");
        for f in ["modules.ply", "modules.png", "report.json"] {
            assert!(folder.join(f).is_file(), "{name}: {f} missing");
        }
        let printed = e["class"] != "standard";
        assert_eq!(e["method"], if printed { "agents" } else { "plane division" });
        if printed {
            for f in ["grids.vdb", "convergence.png"] {
                assert!(folder.join(f).is_file(), "{name}: {f} missing");
            }
        }
        // The partition: exact, no overlaps.
        let p = &e["partition"];
        let (v, s) = (p["volume_m3"].as_f64().unwrap(), p["modules_volume_sum_m3"].as_f64().unwrap());
        assert!(close(v, s, 1e-6), "{name}: modules {s} m³ vs element {v} m³");
        assert!(p["max_overlap_m3"].as_f64().unwrap() < 1e-9 * v, "{name}: overlap {}", p["max_overlap_m3"]);
        let rows = e["modules"].as_array().unwrap();
        assert_totals(&e["totals"], rows, name);
        for m in rows {
            let id = m["id"].as_u64().unwrap();
            let mesh = folder.join(format!("modules/module_{id}.obj"));
            assert!(folder.join(format!("modules/module_{id}.stl")).is_file());
            modules.push((mesh, m["volume_m3"].as_f64().unwrap()));
            let d = m["dimensions_m"].as_array().unwrap();
            let longest = d[0].as_f64().unwrap();
            assert!(d.windows(2).all(|w| w[0].as_f64() >= w[1].as_f64()), "{name} {id}: dimensions longest first");
            let mass = m["mass_kg"].as_f64().unwrap();
            let limits = &report["config"]["agents"]["limits"];
            let within = mass <= limits["max_mass_kg"].as_f64().unwrap()
                && mass >= limits["min_mass_kg"].as_f64().unwrap()
                && longest <= limits["max_dimension_m"].as_f64().unwrap();
            assert_eq!(m["within_limits"].as_bool().unwrap(), within, "{name} {id}: limits flag");
            if printed {
                assert!(m["print_error"].is_null(), "{name} {id}: {}", m["print_error"]);
                assert!(m["print"]["print_path_m"].as_f64().unwrap() > 0.0);
                for f in [format!("print/module_{id}_oriented_mm.stl"), format!("print/module_{id}_shell_mm.stl")] {
                    assert!(folder.join(&f).is_file(), "{name}: {f} missing");
                }
                shells.push(folder.join(format!("print/module_{id}_shell_mm.stl")));
            } else {
                assert!(m["print"].is_null());
            }
        }
    }
    let all: Vec<Value> = elements.iter().flat_map(|e| e["modules"].as_array().unwrap().clone()).collect();
    assert_totals(&report["totals"], &all, "model");
    let printed: Vec<Value> = elements
        .iter()
        .filter(|e| e["class"] != "standard")
        .flat_map(|e| e["modules"].as_array().unwrap().clone())
        .collect();
    assert_totals(&report["printed_totals"], &printed, "printed formwork");

    // Every module in MeshLab: closed two-manifold, one piece, the reported volume.
    let paths: Vec<PathBuf> = modules.iter().map(|(p, _)| p.clone()).collect();
    let verdicts = crate::meshlab::meshlab(&paths);
    assert_eq!(verdicts.len(), paths.len(), "MeshLab checked every module");
    for (v, (_, volume)) in verdicts.iter().zip(&modules) {
        assert!(v.is_closed_piece(), "{v}");
        assert!(
            close(v.volume.unwrap(), *volume, 1e-5),
            "{}: MeshLab volume {:?} vs report {volume}",
            v.file,
            v.volume
        );
    }
    // Every formwork shell: a closed two-manifold cup, one piece.
    let verdicts = crate::meshlab::meshlab(&shells);
    assert_eq!(verdicts.len(), shells.len(), "MeshLab checked every shell");
    for v in verdicts {
        assert!(
            v.two_manifold && v.components == 1 && v.boundary_edges == 0,
            "{}: shell two-manifold {}, {} components, {} boundary edges",
            v.file,
            v.two_manifold,
            v.components,
            v.boundary_edges
        );
    }
    eprintln!("{} modules ({} printed) and {} shells pass MeshLab", modules.len(), printed.len(), shells.len());

    // The files people open: the build plates of every printed element,
    // model.glb in the glTF validator, report.html in Chromium.
    let mut plates = 0;
    for e in elements.iter().filter(|e| e["class"] != "standard") {
        let folder = one.join(e["folder"].as_str().unwrap());
        assert!(e["plates"]["too_large"].as_array().unwrap().is_empty(), "{}: {}", e["name"], e["plates"]["too_large"]);
        plates += crate::outputs::check_plates(&folder, &e["plates"]).len();
    }
    assert!(plates > 0, "no build plates");
    crate::outputs::check_glb(&one, elements.len(), all_modules(elements));
    crate::outputs::check_report_html(&one, all_modules(elements), &dir.dir);

    // The same command at one thread: byte-identical files.
    let b = swarmcast(&["demo", "--config", config.to_str().unwrap(), "--out", two.to_str().unwrap(), "--quiet"], "1");
    assert_eq!(b.status.code(), a.status.code(), "{}", text(&b));
    let (fa, fb) = (files_under(&one), files_under(&two));
    assert_eq!(fa, fb, "different file lists");
    for f in &fa {
        assert!(
            std::fs::read(one.join(f)).unwrap() == std::fs::read(two.join(f)).unwrap(),
            "{} differs between 2 threads and 1",
            f.display()
        );
    }
}

/// A model with a defective element: it is reported with the file, the
/// element and the defect; the others finish; exit code 4.
#[test]
fn run_reports_a_defective_element_and_finishes_the_others() {
    use glam::DVec3;
    use swarmcast::foundation::mesh::io::{write_obj, ObjGroup};
    use swarmcast::foundation::shapes::box_mesh;
    let dir = scratch("pipeline_bad_element");
    let beam = box_mesh(DVec3::ZERO, DVec3::new(4.0, 0.3, 0.5));
    let column = box_mesh(DVec3::new(5.0, 0.0, 0.0), DVec3::new(5.4, 0.4, 3.0));
    let mut open = box_mesh(DVec3::new(7.0, 0.0, 0.0), DVec3::new(8.0, 1.0, 1.0));
    open.triangles.truncate(open.triangles.len() - 2);
    let model = dir.path("model.obj");
    let groups = [
        ObjGroup { name: "beam", mesh: &beam, material: None },
        ObjGroup { name: "open_box", mesh: &open, material: None },
        ObjGroup { name: "column", mesh: &column, material: None },
    ];
    write_obj(&model, &groups, None).unwrap();
    let out = dir.path("out");
    let r = swarmcast(&["run", model.to_str().unwrap(), "--out", out.to_str().unwrap()], "2");
    assert_eq!(r.status.code(), Some(4), "{}", text(&r));
    let report: Value = serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let failed = report["failed"].as_array().unwrap();
    assert_eq!(failed.len(), 1);
    let error = failed[0]["error"].as_str().unwrap();
    assert!(
        failed[0]["name"] == "open_box"
            && error.contains("model.obj")
            && error.contains("open_box")
            && error.contains("boundary"),
        "{error}"
    );
    assert!(text(&r).contains("open_box"), "the summary names the failed element: {}", text(&r));
    let names: Vec<&str> = report["elements"].as_array().unwrap().iter().map(|e| e["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["beam", "column"]);
    // Bays of at most the default printer's 1.476 m: the 4 m beam in
    // three, the 3 m column in three (two of 1.5 m would not fit it).
    let counts: Vec<usize> =
        report["elements"].as_array().unwrap().iter().map(|e| e["modules"].as_array().unwrap().len()).collect();
    assert_eq!(counts, [3, 3]);
    // Every bay within the limit.
    for e in report["elements"].as_array().unwrap() {
        assert!(
            e["modules"].as_array().unwrap().iter().all(|m| m["within_limits"] == true),
            "{}: {}",
            e["name"],
            e["modules"]
        );
    }
    assert!(out.join("elements/beam/modules/module_2.obj").is_file());
}

/// `config --print-defaults` is a complete configuration that reads back
/// as the defaults; a wrong key names the file and writes nothing.
#[test]
fn the_configuration_file_round_trips_and_rejects_unknown_keys() {
    let dir = scratch("pipeline_config");
    let r = swarmcast(&["config", "--print-defaults"], "2");
    assert!(r.status.success(), "{}", text(&r));
    let printed = String::from_utf8(r.stdout).unwrap();
    let parsed: swarmcast::app::config::Config = toml::from_str(&printed).unwrap();
    assert_eq!(parsed, swarmcast::app::config::Config::default());
    // A partial table keeps the pipeline's defaults for the keys it leaves out.
    let partial = swarmcast::app::config::Config::from_toml(
        "[print.shell]\nwall_thickness_m = 0.004\n[deflection.analysis]\nself_weight = true\n",
    )
    .unwrap();
    let defaults = swarmcast::app::config::Config::default();
    assert_eq!(partial.print.shell.wall_thickness_m, 0.004);
    assert_eq!(
        (partial.print.shell.voxel_fraction, partial.print.shell.adaptivity),
        (defaults.print.shell.voxel_fraction, defaults.print.shell.adaptivity)
    );
    assert_eq!(partial.deflection.analysis.supports, defaults.deflection.analysis.supports);
    for table in [
        "[voxel]",
        "[deflection.analysis]",
        "[modularize]",
        "[agents.limits]",
        "[agents.steering]",
        "[cut]",
        "[print.shell]",
        "[print.printer]",
    ] {
        assert!(printed.contains(table), "{table} missing from the defaults");
    }
    let bad = dir.path("bad.toml");
    std::fs::write(&bad, "[agents.limits]\nmax_mass = 3\n").unwrap();
    let out = dir.path("out");
    let r = swarmcast(&["demo", "--config", bad.to_str().unwrap(), "--out", out.to_str().unwrap()], "2");
    assert_eq!(r.status.code(), Some(1));
    assert!(text(&r).contains("bad.toml") && text(&r).contains("max_mass"), "{}", text(&r));
    assert!(!out.exists(), "nothing is written for a bad configuration");
    // An imported result for an element the model does not have.
    std::fs::write(&bad, "[deflection.imported.no_such_element]\nfile = \"x.csv\"\n").unwrap();
    let r = swarmcast(&["demo", "--config", bad.to_str().unwrap(), "--out", out.to_str().unwrap()], "2");
    assert_eq!(r.status.code(), Some(1));
    assert!(text(&r).contains("no_such_element"), "{}", text(&r));
    assert!(!out.exists());
}

/// `[deflection.imported]` gives an element an external result: the report
/// names the file, and the modules carry its means.
#[test]
fn run_takes_an_imported_deflection_for_a_named_element() {
    use swarmcast::foundation::mesh::io::{load_model, write_obj, ObjGroup, Unit};
    let dir = scratch("pipeline_imported");
    let model = load_model(&fixture("sample_model.obj"), Unit::M, &Default::default()).unwrap();
    let column = model.element("custom_column_twisted_01").unwrap();
    let path = dir.path("column.obj");
    write_obj(&path, &[ObjGroup { name: column.name(), mesh: column.mesh(), material: None }], None).unwrap();
    // A result on a 4 cm lattice over the column's box, largest at the foot
    // (the built-in analysis of a column clamped there is largest at the top).
    let b = column.mesh().bounds().unwrap();
    let mut csv = String::from("x,y,z,deflection\n");
    let n = ((b.max - b.min) / 0.04).ceil().as_ivec3() + 1;
    for i in 0..n.x {
        for j in 0..n.y {
            for k in 0..n.z {
                let p = b.min + glam::DVec3::new(i as f64, j as f64, k as f64) * 0.04;
                csv.push_str(&format!("{},{},{},{}\n", p.x, p.y, p.z, b.max.z - p.z));
            }
        }
    }
    std::fs::write(dir.path("field.csv"), csv).unwrap();
    let config = dir.path("swarmcast.toml");
    std::fs::write(
        &config,
        format!("{}\n[deflection.imported.custom_column_twisted_01]\nfile = \"field.csv\"\n", small_config(3, 2)),
    )
    .unwrap();
    let out = dir.path("out");
    let r = swarmcast(
        &[
            "run",
            path.to_str().unwrap(),
            "--config",
            config.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--json",
        ],
        "2",
    );
    let report: Value = serde_json::from_slice(&r.stdout).unwrap_or_else(|e| panic!("{e}: {}", text(&r)));
    let e = &report["elements"][0];
    assert!(e["run"]["deflection_source"].as_str().unwrap().ends_with("field.csv"), "{}", e["run"]);
    assert!(matches!(r.status.code(), Some(0 | 3)), "{}", text(&r));
    assert_eq!(e["class"], "custom");
    let modules = e["modules"].as_array().unwrap();
    let means: Vec<f64> = modules.iter().map(|m| m["deflection_mean"].as_f64().unwrap()).collect();
    assert!(means.len() >= 2 && means.iter().all(|m| (-1.0..=1.0).contains(m)), "{means:?}");
    // The module whose centre is highest has the lowest mean, the lowest the highest.
    let height = |m: &Value| m["bbox_min"][2].as_f64().unwrap() + m["bbox_max"][2].as_f64().unwrap();
    let by_height = |pick: fn(f64, f64) -> bool| {
        (0..modules.len()).reduce(|a, b| if pick(height(&modules[b]), height(&modules[a])) { b } else { a }).unwrap()
    };
    let (top, foot) = (by_height(|x, y| x > y), by_height(|x, y| x < y));
    assert!(means[top] < means[foot], "{means:?}: top module {top}, foot module {foot}");
}
