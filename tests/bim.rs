//! BIM in and out: IFC models written by IfcOpenShell's own API
//! (`tests/bim/make_model.py`: millimetres, nested placements, extrusions,
//! a clipping by a half-space, an opening, a hollow profile, a round column,
//! a triangulated freeform element, a mapped item) are read with every
//! element's identity and
//! IfcOpenShell's own volumes; `run` writes `model.ifc`, which IfcOpenShell
//! validates and reads back (`tests/bim/reference.py`): every module an
//! `IfcBuildingElementPart` under its element, with the report's volume and
//! figures; the same run gives the same bytes; an element that cannot be
//! read is listed by GlobalId and the rest runs.

use crate::common::*;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

/// `tests/bim/make_model.py OUT [args]`.
fn make_model(out: &Path, args: &[&str]) {
    let o = Command::new("python3")
        .arg(root().join("tests/bim/make_model.py"))
        .arg(out)
        .args(args)
        .output()
        .expect("python3");
    assert!(o.status.success(), "make_model.py (needs ifcopenshell: scripts/setup --test): {}", text(&o));
}

/// IfcOpenShell's reading of `file` (`tests/bim/reference.py`).
fn reference(file: &Path) -> Value {
    let o = Command::new("python3").arg(root().join("tests/bim/reference.py")).arg(file).output().expect("python3");
    assert!(o.status.success(), "reference.py {}: {}", file.display(), text(&o));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn swarmcast(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_swarmcast")).args(args).output().unwrap()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

#[test]
fn ifc_elements_are_read_with_their_identity_and_ifcopenshells_volumes() {
    let dir = scratch("bim_read");
    // The test model, and models of seeds nobody tuned on (other sizes,
    // turned buildings, metres or feet; 105 once gave a clipped wall a few
    // f32 steps open).
    for (schema, seed) in [
        ("IFC4", None),
        ("IFC2X3", None),
        ("IFC4", Some("1")),
        ("IFC4", Some("5")),
        ("IFC2X3", Some("9")),
        ("IFC2X3", Some("105")),
    ] {
        let file = dir.path(&format!("model_{schema}_{}.ifc", seed.unwrap_or("test")));
        let mut args = vec!["--schema", schema];
        args.extend(seed.map(|s| ["--seed", s]).iter().flatten());
        make_model(&file, &args);
        let expected = reference(&file);
        assert_eq!(expected["errors"].as_array().unwrap().len(), 0, "{schema}: the test model itself: {expected}");
        let o = swarmcast(&["info", file.to_str().unwrap(), "--json"]);
        assert!(o.status.success(), "{schema}: {}", text(&o));
        let info: Value = serde_json::from_slice(&o.stdout).unwrap();
        let elements = info["elements"].as_array().unwrap();
        let products = expected["products"].as_object().unwrap();
        assert_eq!(elements.len(), products.len(), "{schema}: elements {info}");
        assert_eq!(products.len(), 9, "{schema}");
        for e in elements {
            let bim = &e["bim"];
            let gid = bim["global_id"].as_str().unwrap();
            let want = &products[gid];
            assert_eq!(bim["ifc_class"], want["class"], "{schema} {gid}");
            assert_eq!(e["name"], want["name"], "{schema} {gid}");
            assert_eq!(bim["storey"], want["storey"], "{schema} {gid}");
            let (ours, theirs) = (e["volume_m3"].as_f64().unwrap(), want["volume_m3"].as_f64().unwrap());
            // The reader's meshes are f32 about the element's centre: each
            // coordinate is within half an ulp at the element's radius, so
            // the volume within that times the surface area (√3 for the
            // direction). On the test model itself: 1e-6.
            let radius = (0..3)
                .map(|k| (e["bbox_max"][k].as_f64().unwrap() - e["bbox_min"][k].as_f64().unwrap()).abs())
                .fold(0.0, f64::max);
            let area = e["surface_area_m2"].as_f64().unwrap();
            let f32_bound = area * radius * 2f64.powi(-24) * 3f64.sqrt();
            let bound = if seed.is_none() { 1e-6 * theirs } else { (1e-6 * theirs).max(f32_bound) };
            assert!(
                (ours - theirs).abs() <= bound,
                "{schema} seed {seed:?} {}: volume {ours} against IfcOpenShell's {theirs} (relative {:.2e}, bound {bound:.2e} m³)",
                e["name"],
                rel(ours, theirs)
            );
        }
        if seed.is_none() {
            // The slab's opening is subtracted: 5 × 2 + 2.5 × 1.6 m² less 1.2 × 0.8 m², 0.25 m thick.
            let slab = elements.iter().find(|e| e["name"] == "Floor slab").unwrap();
            assert!(rel(slab["volume_m3"].as_f64().unwrap(), (14.0 - 0.96) * 0.25) < 1e-6, "{slab}");
        }
    }
}

/// A run of `file` into `out` at the test's small configuration.
fn run(dir: &Scratch, file: &Path, out: &Path, threads: &str) -> std::process::Output {
    let config = dir.path("swarmcast.toml");
    std::fs::write(&config, small_config(11, 1)).unwrap();
    let out = out.to_str().unwrap();
    swarmcast(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        out,
        "--config",
        config.to_str().unwrap(),
        "--threads",
        threads,
        "--quiet",
    ])
}

#[test]
fn run_writes_an_ifc_that_ifcopenshell_validates_with_every_module_under_its_element() {
    let dir = scratch("bim_run");
    let file = dir.path("model.ifc");
    make_model(&file, &[]);
    let input = reference(&file);
    let (first, second) = (dir.path("run_1"), dir.path("run_2"));
    let o = run(&dir, &file, &first, "2");
    assert!(o.status.success(), "{}", text(&o));
    let o = run(&dir, &file, &second, "1");
    assert!(o.status.success(), "{}", text(&o));
    let ifc = std::fs::read(first.join("model.ifc")).unwrap();
    assert!(ifc == std::fs::read(second.join("model.ifc")).unwrap(), "model.ifc differs between two runs");

    let printed = check_model_ifc(&first, &input, 9);
    assert!(printed > 0, "no printed module in the test model's run");
}

/// `out/model.ifc` against `out/report.json` and the `input`'s reference:
/// no validation error, every finished element with its input GlobalId,
/// class, storey and production properties, every module a part under it
/// with the report's volume (its geometry within 1e-6), quantities and
/// figures. Returns the number of printed modules.
fn check_model_ifc(first: &Path, input: &Value, finished: usize) -> usize {
    let report: Value = serde_json::from_slice(&std::fs::read(first.join("report.json")).unwrap()).unwrap();
    let written = reference(&first.join("model.ifc"));
    assert_eq!(written["errors"].as_array().unwrap().len(), 0, "ifcopenshell.validate: {}", written["errors"]);
    assert_eq!(written["schema"], "IFC4");
    let products = written["products"].as_object().unwrap();
    let rows = report["elements"].as_array().unwrap();
    assert_eq!(rows.len(), finished);
    let mut parts = 0;
    let mut printed = 0;
    for row in rows {
        let gid = row["bim"]["global_id"].as_str().unwrap();
        let element = &products[gid];
        assert_eq!(element["class"], input["products"][gid]["class"], "{gid}");
        assert_eq!(element["storey"], input["products"][gid]["storey"], "{gid}");
        let pset = &element["psets"]["Swarmcast_Element"];
        assert_eq!(pset["ProductionClass"], row["class"], "{gid}: {pset}");
        assert_eq!(pset["Method"], row["method"], "{gid}: {pset}");
        assert_eq!(element["name"], row["name"], "{gid}: a name (non-ASCII too) as the report has it");
        assert_eq!(pset["Modules"].as_u64().unwrap() as usize, row["modules"].as_array().unwrap().len());
        assert_eq!(pset["ProbabilityCustom"].as_f64(), row["probabilities"]["custom"].as_f64());
        let name = row["name"].as_str().unwrap();
        for m in row["modules"].as_array().unwrap() {
            let id = m["id"].as_u64().unwrap();
            let (_, part) = products
                .iter()
                .find(|(_, p)| p["name"] == format!("{name}/module_{id}").as_str())
                .unwrap_or_else(|| panic!("{name} module {id} is not in model.ifc"));
            parts += 1;
            assert_eq!(part["class"], "IfcBuildingElementPart");
            assert_eq!(part["decomposes"], gid, "{name} module {id}");
            let volume = m["volume_m3"].as_f64().unwrap();
            let geometry = part["volume_m3"].as_f64().unwrap();
            assert!(rel(geometry, volume) < 1e-6, "{name} module {id}: geometry {geometry} m³, report {volume}");
            let q = &part["quantities"]["BaseQuantities"];
            assert_eq!(q["NetVolume"].as_f64(), Some(volume));
            assert_eq!(q["GrossWeight"].as_f64(), m["mass_kg"].as_f64());
            for (k, axis) in ["Length", "Width", "Height"].iter().enumerate() {
                assert_eq!(q[*axis].as_f64(), m["dimensions_m"][k].as_f64(), "{name} module {id} {axis}");
            }
            let p = &part["psets"]["Swarmcast_Module"];
            assert_eq!(p["ModuleId"].as_u64(), Some(id));
            assert_eq!(p["WithinLimits"], m["within_limits"]);
            if let Some(d) = m["deflection_mean"].as_f64() {
                assert_eq!(p["DeflectionMean"].as_f64(), Some(d));
            }
            if let Some(print) = m["print"].as_object() {
                printed += 1;
                assert_eq!(p["PrintPath"].as_f64(), print["print_path_m"].as_f64());
                let hours = print["print_time_h"].as_f64().unwrap();
                assert!(rel(p["PrintTime"].as_f64().unwrap(), hours * 3600.0) < 1e-12, "{p}");
                assert_eq!(p["SupportVolume"].as_f64(), print["support_volume_m3"].as_f64());
            }
        }
    }
    let modules: usize = rows.iter().map(|r| r["modules"].as_array().unwrap().len()).sum();
    assert_eq!(parts, modules);
    assert_eq!(products.iter().filter(|(_, p)| p["class"] == "IfcBuildingElementPart").count(), modules);
    printed
}

#[test]
fn an_ifc_element_that_cannot_be_read_is_named_by_globalid_and_the_rest_runs() {
    let dir = scratch("bim_unreadable");
    let file = dir.path("model.ifc");
    // A seed nobody tuned on: other sizes, a turned building, another unit.
    make_model(&file, &["--unreadable", "--seed", "6"]);
    let input = reference(&file);
    let (gid, _) = input["products"]
        .as_object()
        .unwrap()
        .iter()
        .find(|(_, p)| p["name"] == "Wall of text")
        .map(|(g, p)| (g.clone(), p.clone()))
        .unwrap();
    let out: PathBuf = dir.path("run");
    let o = run(&dir, &file, &out, "2");
    assert_eq!(o.status.code(), Some(4), "{}", text(&o));
    let report: Value = serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["elements"].as_array().unwrap().len(), 9, "the other elements finish");
    let failed = report["failed"].as_array().unwrap();
    assert_eq!(failed.len(), 1, "{report}");
    assert_eq!(failed[0]["bim"]["global_id"], gid.as_str());
    let error = failed[0]["error"].as_str().unwrap();
    assert!(error.contains(&gid) && error.contains("IfcTextLiteral") && error.contains("model.ifc"), "{error}");
    check_model_ifc(&out, &input, 9);
    let written = reference(&out.join("model.ifc"));
    let wall = &written["products"][gid.as_str()];
    assert_eq!(wall["psets"]["Swarmcast_Element"]["Status"], "failed", "{wall}");
    // `info` names it; `classify` names it, classifies the rest and writes
    // their classes back as IFC.
    let o = swarmcast(&["info", file.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).contains(&gid), "{}", text(&o));
    let classified = dir.path("classified");
    let o = swarmcast(&["classify", file.to_str().unwrap(), "--out", classified.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(4), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains(&gid), "{}", text(&o));
    let classes: Value =
        serde_json::from_slice(&std::fs::read(classified.join("classification.json")).unwrap()).unwrap();
    let written = reference(&classified.join("model.ifc"));
    assert_eq!(written["errors"].as_array().unwrap().len(), 0, "{}", written["errors"]);
    for c in classes["elements"].as_array().unwrap() {
        let (_, e) = written["products"].as_object().unwrap().iter().find(|(_, p)| p["name"] == c["name"]).unwrap();
        assert_eq!(e["psets"]["Swarmcast_Element"]["ProductionClass"], c["class"], "{e}");
    }
    assert_eq!(written["products"][gid.as_str()]["psets"]["Swarmcast_Element"]["Status"], "failed");
}

#[test]
fn the_committed_ifc_fixture_is_what_its_generator_writes() {
    let dir = scratch("bim_fixture");
    let file = dir.path("sample.ifc");
    make_model(&file, &[]);
    let committed = std::fs::read(fixture("ifc/sample.ifc")).unwrap();
    assert!(
        std::fs::read(&file).unwrap() == committed,
        "fixtures/ifc/sample.ifc differs from `python3 tests/bim/make_model.py fixtures/ifc/sample.ifc`"
    );
}
