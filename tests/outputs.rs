//! The files people open, each checked by the tool its users open it with:
//! 3MF build plates (PrusaSlicer slices every one; the parts' footprints
//! lie apart and on the bed), `model.glb` (the Khronos glTF validator; a
//! node per element and per module) and `report.html` (headless Chromium
//! with every network request refused: the 3D view is drawn, a click on a
//! module in it selects the module's row, a click on a row lights up its
//! module, a header click sorts).
//!
//! The checks of a run folder are shared with the pipeline's demo test;
//! the plates of `swarmcast print` are checked here on modules of
//! generated elements no parameter was tuned on.

use crate::common::*;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A script of `web/` (the npm references scripts/setup installs) on `args`;
/// its JSON output.
fn node(script: &str, args: &[&Path]) -> Value {
    let out = Command::new("node")
        .arg(root().join("web").join(script))
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("node (scripts/setup --test installs Node.js and web/'s packages): {e}"));
    assert!(out.status.success(), "{script}: {}", text(&out));
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{script}: {e}: {}", text(&out)))
}

/// Every plate of a plates report (`plates` of a print folder's or an
/// element's report, files relative to `folder`): its objects are the
/// parts it lists, by name; their footprints, placed by the build items,
/// do not overlap and lie on the bed, and no part is taller than the
/// volume. Returns the plate files.
pub fn check_plates(folder: &Path, plates: &Value) -> Vec<PathBuf> {
    let bed: Vec<f64> = plates["bed_mm"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    let mut files = Vec::new();
    for plate in plates["plates"].as_array().unwrap() {
        let file = folder.join(plate["file"].as_str().unwrap());
        let models =
            threemf::read(std::fs::File::open(&file).unwrap()).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        assert_eq!(models.len(), 1, "{}: one model", file.display());
        let model = &models[0];
        let names: Vec<&str> = model.resources.object.iter().map(|o| o.name.as_deref().unwrap_or("")).collect();
        let listed: Vec<&str> = plate["parts"].as_array().unwrap().iter().map(|p| p.as_str().unwrap()).collect();
        assert_eq!(names, listed, "{}: its objects are the parts listed", file.display());
        let mut footprints = Vec::new();
        for item in &model.build.item {
            let object = model.resources.object.iter().find(|o| o.id == item.objectid).unwrap();
            let t = item.transform.unwrap_or([1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
            assert_eq!(&t[..9], &[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0], "placed by translation only");
            let mesh = object.mesh.as_ref().unwrap();
            let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
            for v in &mesh.vertices.vertex {
                for (a, x) in [v.x + t[9], v.y + t[10], v.z + t[11]].into_iter().enumerate() {
                    lo[a] = lo[a].min(x);
                    hi[a] = hi[a].max(x);
                }
            }
            let name = object.name.as_deref().unwrap_or("");
            assert!(lo[0] >= -1e-6 && lo[1] >= -1e-6, "{}: {name} off the bed at {lo:?}", file.display());
            assert!(
                hi[0] <= bed[0] + 1e-6 && hi[1] <= bed[1] + 1e-6,
                "{}: {name} off the bed at {hi:?}",
                file.display()
            );
            assert!(
                lo[2].abs() < 1e-3 && hi[2] <= bed[2] + 1e-6,
                "{}: {name} from z {} to {}",
                file.display(),
                lo[2],
                hi[2]
            );
            footprints.push((name.to_string(), lo, hi));
        }
        for (i, (a, alo, ahi)) in footprints.iter().enumerate() {
            for (b, blo, bhi) in &footprints[i + 1..] {
                let apart = ahi[0] <= blo[0] || bhi[0] <= alo[0] || ahi[1] <= blo[1] || bhi[1] <= alo[1];
                assert!(apart, "{}: {a} and {b} overlap", file.display());
            }
        }
        files.push(file);
    }
    files
}

/// `model.glb` of a run folder passes the Khronos validator with no
/// errors and holds a node per element and per module.
pub fn check_glb(run: &Path, elements: usize, modules: usize) {
    let v = node("validate_glb.mjs", &[&run.join("model.glb")]);
    eprintln!("glTF validator: {v}");
    assert_eq!(v["errors"], 0, "model.glb: {}", v["messages"]);
    assert_eq!(v["nodes"].as_u64().unwrap() as usize, elements + modules, "nodes: elements + modules");
}

/// `report.html` of a run folder in headless Chromium without a network:
/// the view drawn (its pixels vary), every module's row there, a click on
/// a module in the view selecting its row, a click on a row selecting its
/// module, a header click sorting, and no request leaving the folder.
pub fn check_report_html(run: &Path, modules: usize, shots: &Path) {
    let r = node("check_report.mjs", &[run, shots]);
    eprintln!("report.html in Chromium: {}", serde_json::to_string(&r["picked"]).unwrap());
    assert_eq!(r["ready"], "yes", "the 3D view loaded the model: {r}");
    assert_eq!(r["requests"].as_array().unwrap().len(), 0, "requests outside the folder: {}", r["requests"]);
    assert_eq!(r["errors"].as_array().unwrap().len(), 0, "page errors: {}", r["errors"]);
    assert_eq!(r["rows"].as_u64().unwrap() as usize, modules, "a table row per module");
    let picked = &r["picked"];
    assert!(picked.is_object(), "no module could be clicked in the view: {r}");
    assert_eq!(picked["picked"], picked["aimed"], "the click hit the module aimed at");
    assert_eq!(picked["selectedRows"], serde_json::json!([picked["picked"]]), "its row, and only it, selected");
    let row = &r["rowClick"];
    assert_eq!(row["selected"], row["row"], "a row click selects its module in the view");
    assert_eq!(row["selectedRows"], serde_json::json!([row["row"]]));
    let sorted: Vec<f64> = r["sorted"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert!(sorted.len() > 1 && sorted.windows(2).all(|w| w[0] <= w[1]), "sorted by mass: {sorted:?}");
    // The view is not blank: its pixels vary and hold many colours.
    let canvas = image::open(r["canvas"].as_str().unwrap()).unwrap().to_rgb8();
    let luma: Vec<f64> =
        canvas.pixels().map(|p| 0.299 * p[0] as f64 + 0.587 * p[1] as f64 + 0.114 * p[2] as f64).collect();
    let mean = luma.iter().sum::<f64>() / luma.len() as f64;
    let variance = luma.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / luma.len() as f64;
    let colours: std::collections::HashSet<[u8; 3]> =
        canvas.pixels().map(|p| [p[0] >> 3, p[1] >> 3, p[2] >> 3]).collect();
    eprintln!(
        "3D view: {}×{} px, luminance variance {variance:.0}, {} colours",
        canvas.width(),
        canvas.height(),
        colours.len()
    );
    assert!(
        variance > 100.0 && colours.len() > 50,
        "the 3D view looks blank: variance {variance}, {} colours",
        colours.len()
    );
}

/// `swarmcast print --printer desktop-fdm` on modules of generated
/// elements (scaled to desktop size): the formwork parts land on plates of
/// the desktop bed, apart and on it, and PrusaSlicer slices every plate.
#[test]
fn build_plates_hold_every_part_apart_on_the_bed_and_slice_in_prusaslicer() {
    use swarmcast::foundation::shapes::families::holdout_elements;
    let dir = scratch("plates");
    let mut files = Vec::new();
    for (name, mesh) in holdout_elements(2718, 2).unwrap() {
        let cut = crate::print_sweep::cut(&mesh, &name, "cluster", 5).unwrap();
        for (i, solid) in cut.modules.solids.iter().enumerate().take(4) {
            let m = solid.to_mesh().unwrap();
            let b = m.bounds().unwrap();
            let scale = 0.09 / b.size().max_element();
            let stl = dir.path(&format!("{name}_{i}.stl"));
            swarmcast::foundation::mesh::io::write_stl(&stl, &m.map_positions(|p| (p - b.min) * scale)).unwrap();
            files.push(stl);
        }
    }
    let out = dir.path("print");
    let r = Command::new(env!("CARGO_BIN_EXE_swarmcast"))
        .args(["print", "--printer", "desktop-fdm", "--out"])
        .arg(&out)
        .args(&files)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", text(&r));
    let report: Value = serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let plates = &report["plates"];
    assert_eq!(plates["bed_mm"], serde_json::json!([250.0, 210.0, 210.0]), "the desktop printer's volume");
    assert_eq!(plates["too_large"].as_array().unwrap().len(), 0, "90 mm modules fit a desktop printer");
    // Every printed part of every module on exactly one plate.
    let mut parts: Vec<String> = plates["plates"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|p| p["parts"].as_array().unwrap().clone())
        .map(|p| p.as_str().unwrap().to_string())
        .collect();
    let expected: usize = report["modules"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["formwork"]["parts"].as_array().map_or(1, |p| p.len().max(1)))
        .sum();
    parts.sort();
    parts.dedup();
    assert_eq!(parts.len(), expected, "each part on one plate: {parts:?}");
    let plate_files = check_plates(&out, plates);
    assert!(plate_files.len() >= 2, "{} parts of 90 mm need more than one 250 × 210 mm plate", parts.len());
    let printer: swarmcast::stages::print::PrinterParams =
        serde_json::from_value(report["params"]["printer"].clone()).unwrap();
    let overhang = report["params"]["overhang_angle_deg"].as_f64().unwrap();
    for file in &plate_files {
        let sliced = crate::slicer::slice_plate(file, &printer, overhang).unwrap_or_else(|e| panic!("{e}"));
        eprintln!(
            "{}: PrusaSlicer extrudes {:.1} m in {} layers",
            file.display(),
            sliced.total_m(),
            sliced.layers.len()
        );
        assert!(sliced.perimeters_m() > 0.0, "{}: nothing sliced", file.display());
    }
}
