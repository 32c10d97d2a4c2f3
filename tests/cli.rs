//! The `swarmcast` binary as a user runs it.

use crate::common::*;
use std::process::{Command, Output};

fn swarmcast(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_swarmcast")).args(args).output().expect("run swarmcast")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}
fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn info_json_lists_every_sample_element() {
    let path = fixture("sample_model.obj");
    let out = swarmcast(&["info", path.to_str().unwrap(), "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let json: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
    let elements = json["elements"].as_array().unwrap();
    assert_eq!(elements.len(), swarmcast::foundation::shapes::SAMPLE_ELEMENTS.len());
    for e in elements {
        for key in ["name", "triangles", "volume_m3", "surface_area_m2", "bbox_min", "bbox_max", "closed", "repairs"] {
            assert!(e.get(key).is_some(), "missing {key}");
        }
        assert_eq!(e["closed"], true);
        assert!(e["volume_m3"].as_f64().unwrap() > 0.0);
    }
    assert_eq!(elements[0]["name"], "standard_slab_01");
    assert!((elements[0]["volume_m3"].as_f64().unwrap() - 12.0).abs() < 1e-12);
    assert_eq!(elements[0]["bbox_max"], serde_json::json!([8.0, 6.0, 3.25]));
}

#[test]
fn info_reports_repairs_and_units() {
    let dir = scratch("cli_units");
    let stl = dir.path("cube_mm.stl");
    swarmcast::foundation::mesh::io::write_stl(
        &stl,
        &swarmcast::foundation::shapes::box_mesh(glam::DVec3::ZERO, glam::DVec3::splat(1000.0)),
    )
    .unwrap();
    let out = swarmcast(&["info", stl.to_str().unwrap(), "--unit", "mm", "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let json: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
    let e = &json["elements"][0];
    assert!((e["volume_m3"].as_f64().unwrap() - 1.0).abs() < 1e-9);
    assert_eq!(e["repairs"], serde_json::json!(["28 coincident vertices welded"]));
    let table = stdout(&swarmcast(&["info", stl.to_str().unwrap(), "--unit", "mm"]));
    assert!(table.contains("28 coincident vertices welded") && table.contains("1.0000"), "{table}");
}

#[test]
fn bad_input_exits_non_zero_with_a_clear_message() {
    let path = fixture("bad/open_mesh.obj");
    let out = swarmcast(&["info", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = stderr(&out);
    assert!(err.contains("open_mesh.obj") && err.contains("wall_03: 4 boundary edges (mesh is open)"), "{err}");
    assert!(!err.contains("panicked") && !err.contains("backtrace"), "{err}");
    // The table still shows what was read.
    assert!(stdout(&out).contains("NO"), "{}", stdout(&out));
    // Parse errors too, and a missing file.
    let out = swarmcast(&["info", fixture("bad/truncated.stl").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).starts_with("error: "), "{}", stderr(&out));
    let out = swarmcast(&["info", "/nonexistent/model.obj"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("/nonexistent/model.obj"));
    // Every bad fixture fails cleanly, none panics.
    for f in swarmcast::foundation::shapes::bad_fixtures() {
        let out = swarmcast(&["info", fixture(&format!("bad/{}", f.file_name)).to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(1), "{}", f.file_name);
        assert!(stderr(&out).contains(f.expected_message), "{}: {}", f.file_name, stderr(&out));
    }
    // Commands that read the model advise in their own terms.
    let out = swarmcast(&["classify", fixture("bad/too_large.stl").to_str().unwrap(), "--out", "/nonexistent/o"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).ends_with(
            "over the 1000 m limit (wrong length unit?)\n  hint: check --unit (the length unit of the file: --unit mm for millimetres)\n"
        ),
        "{}",
        stderr(&out)
    );
}

#[test]
fn every_subcommand_has_help() {
    for sub in [
        vec!["--help"],
        vec!["info", "--help"],
        vec!["demo", "--help"],
        vec!["run", "--help"],
        vec!["config", "--help"],
        vec!["fixtures", "--help"],
        vec!["train", "--help"],
        vec!["classify", "--help"],
    ] {
        let out = swarmcast(&sub);
        assert!(out.status.success(), "{sub:?}");
        assert!(stdout(&out).contains("Usage: swarmcast"), "{sub:?}: {}", stdout(&out));
    }
    let out = swarmcast(&["info"]);
    assert_eq!(out.status.code(), Some(2), "missing argument is a usage error");
}

#[test]
fn fixtures_regenerate_byte_identically() {
    let dir = scratch("fixtures_regen");
    let out = swarmcast(&["fixtures", "--out", dir.dir.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    let fresh = std::fs::read(dir.path("sample_model.obj")).unwrap();
    let committed = std::fs::read(fixture("sample_model.obj")).unwrap();
    assert!(fresh == committed, "fixtures/sample_model.obj differs from its generator: run `swarmcast fixtures`");
    for f in swarmcast::foundation::shapes::bad_fixtures() {
        assert_eq!(
            std::fs::read(dir.path(&format!("bad/{}", f.file_name))).unwrap(),
            std::fs::read(fixture(&format!("bad/{}", f.file_name))).unwrap()
        );
    }
}
