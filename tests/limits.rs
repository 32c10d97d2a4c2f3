//! The memory budget: work estimated to need more than `[limits] memory_gb`
//! is refused before it allocates, with the estimate, the limit and what to
//! change; a part given in millimetres but read as metres is caught at once.

use crate::common::*;
use std::path::Path;
use std::process::{Command, Output};
use swarmcast::foundation::mesh::io::{load_model, write_obj, write_stl, ObjGroup, Unit};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn swarmcast(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_swarmcast")).args(args).output().expect("run swarmcast")
}

/// `swarmcast print` on a 150 mm part saved in millimetres, without
/// `--unit`: refused within 10 s, exit 1, naming the size and the unit
/// option, its peak memory under 1 GB (measured by the kernel's rusage of
/// the child, through Python's `resource`).
#[test]
fn a_millimetre_part_read_as_metres_is_refused_at_once() {
    let dir = scratch("limits_mm_part");
    // The twisted column scaled to 150 mm, written in millimetres.
    let model = load_model(&fixture("sample_model.obj"), Unit::M, &Default::default()).unwrap();
    let mesh = model.element("custom_column_twisted_01").unwrap().mesh();
    let b = mesh.bounds().unwrap();
    let scale = 150.0 / b.size().max_element();
    let part = mesh.map_positions(|p| (p - b.min) * scale);
    let path = dir.path("part.stl");
    write_stl(&path, &part).unwrap();
    let out = dir.path("p");
    let script = "import resource, subprocess, sys, time\n\
                  t = time.time()\n\
                  r = subprocess.run(sys.argv[1:], capture_output=True, text=True)\n\
                  print(r.returncode, time.time() - t, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)\n\
                  sys.stderr.write(r.stderr)\n";
    let o = Command::new("python3")
        .args(["-c", script, env!("CARGO_BIN_EXE_swarmcast"), "print", s(&path), "--out", s(&out)])
        .output()
        .unwrap();
    let line = String::from_utf8_lossy(&o.stdout);
    let figures: Vec<f64> = line.split_whitespace().map(|v| v.parse().unwrap()).collect();
    let (code, seconds, peak_kb) = (figures[0], figures[1], figures[2]);
    let message = String::from_utf8_lossy(&o.stderr);
    eprintln!("exit {code}, {seconds:.2} s, peak {:.0} MB: {message}", peak_kb / 1024.0);
    assert_eq!(code, 1.0, "{message}");
    assert!(seconds < 10.0, "{seconds} s");
    assert!(peak_kb < 1024.0 * 1024.0, "peak {peak_kb} kB");
    assert!(message.contains("150 m") && message.contains("--unit"), "{message}");
    assert!(!out.exists());
    // Read in millimetres, the same part prints.
    let o = swarmcast(&["print", s(&path), "--unit", "mm", "--out", s(&out), "--set", "print.formwork_candidates=1"]);
    assert!(o.status.success(), "{}", text(&o));
}

/// Every command refuses work over a low limit before allocating, with the
/// estimate and the limit; `run` fails that element alone.
#[test]
fn every_command_refuses_work_over_the_limit_with_the_estimate() {
    let dir = scratch("limits_low");
    let element = "custom_column_twisted_01";
    let printed = model_of(&dir, "column.obj", &[element]);
    let both = model_of(&dir, "both.obj", &["standard_wall_01", element]);
    // A module to print: a box.
    let module = dir.path("module.obj");
    let cube = swarmcast::foundation::shapes::box_mesh(glam::DVec3::ZERO, glam::DVec3::splat(0.4));
    write_obj(&module, &[ObjGroup { name: "module", mesh: &cube, material: None }], None).unwrap();
    let limit = "0.002"; // 2 MB
    let cases: Vec<Vec<&str>> = vec![
        vec!["analyse", s(&printed), "--element", element],
        vec!["cluster", s(&printed), "--element", element, "--no-deflection"],
        vec!["modularize", s(&printed), "--element", element, "--no-deflection"],
        vec!["print", s(&module)],
    ];
    for case in cases {
        let out = dir.path(&format!("out_{}", case[0]));
        let mut args = case.clone();
        args.extend(["--max-memory", limit, "--out", s(&out)]);
        let o = swarmcast(&args);
        let message = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", text(&o));
        assert!(message.contains("would need about") && message.contains("over the limit of 2 MB"), "{message}");
        assert!(message.contains("hint:") && message.contains("--max-memory"), "{message}");
        assert!(!out.exists());
    }
    // `run`: the printed element fails alone, its row gives the estimate;
    // the standard element finishes.
    let out = dir.path("out_run");
    let config = dir.path("limit.toml");
    std::fs::write(&config, "[limits]\nmemory_gb = 0.002\n").unwrap();
    let o = swarmcast(&["run", s(&both), "--config", s(&config), "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(4), "{}", text(&o));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let failed = report["failed"].as_array().unwrap();
    assert_eq!(failed.len(), 1, "{failed:?}");
    assert_eq!(failed[0]["name"], element);
    let error = failed[0]["error"].as_str().unwrap();
    assert!(error.contains("would need about") && error.contains("[limits] memory_gb"), "{error}");
    assert_eq!(report["elements"].as_array().unwrap().len(), 1);
    assert_eq!(report["config"]["limits"]["memory_gb"], 0.002);
}
