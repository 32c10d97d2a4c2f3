//! No abort from the engines: a C++ exception in Manifold or OpenVDB work,
//! `std::bad_alloc` included (also when OpenVDB throws it on one of TBB's
//! worker threads), comes back as an error naming the element and the stage;
//! the process is never ended by `std::terminate`.
//!
//! The failures are forced with the test hook of `cpp/alloc_hook.cc`:
//! `SWARMCAST_TEST_CXX_ALLOC_LIMIT=<bytes>` makes the first C++ allocation
//! that takes the C++ heap more than that past its start-up size throw
//! `std::bad_alloc` (and say so on stderr). Each command runs as a child over
//! a sweep of limits, from one that fails the first engine call to one that is
//! never reached. Where in the work a limit bites depends on how threads
//! interleave, so a case asserts the outcome's form, not its stage.

use crate::common::*;
use glam::DVec3;
use serde_json::Value;
use std::os::unix::process::ExitStatusExt;
use std::path::Path;
use std::process::{Command, Output};
use swarmcast::foundation::mesh::io::{load_model, write_obj, ObjGroup, Unit};
use swarmcast::foundation::shapes::box_mesh;

const LIMIT_VAR: &str = "SWARMCAST_TEST_CXX_ALLOC_LIMIT";
/// What the hook writes on stderr when it throws.
const HOOK_THREW: &str = "SWARMCAST_TEST_CXX_ALLOC_LIMIT: throwing std::bad_alloc";
/// What starts its every line (it also says when a nothrow `new` first gets
/// `nullptr`; callers of those fall back by design, or report it).
const HOOK_SAYS: &str = "SWARMCAST_TEST_CXX_ALLOC_LIMIT: ";
/// Never reached by any of the commands here.
const UNREACHED: u64 = 500_000_000;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Engine {
    Manifold,
    OpenVdb,
}

/// One run under a limit: the exit code, and the error messages it reported
/// (from stderr, or the report's failed-element and failed-print rows).
struct Outcome {
    limit: u64,
    code: i32,
    hook_threw: bool,
    errors: Vec<String>,
    text: String,
}

impl Outcome {
    /// The engines whose failures the errors report.
    fn engines(&self) -> Vec<Engine> {
        self.errors.iter().map(|e| if e.contains(": OpenVDB: ") { Engine::OpenVdb } else { Engine::Manifold }).collect()
    }
}

fn under_limit(limit: u64, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_swarmcast"))
        .env(LIMIT_VAR, limit.to_string())
        .env("RAYON_NUM_THREADS", "2")
        .args(args)
        .output()
        .expect("run swarmcast")
}

/// Runs one case and checks what holds at every limit: no signal; a thrown
/// `std::bad_alloc` always surfaces as an error (exit code 1, or a failed row
/// in the report with exit code 4 or 3); every error names the allocation
/// failure; a limit never reached changes nothing.
fn check(limit: u64, args: &[&str], report: Option<&Path>) -> Outcome {
    let out = under_limit(limit, args);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    let text = format!("{}{stderr}", String::from_utf8_lossy(&out.stdout));
    let what = format!("{} under {LIMIT_VAR}={limit}", args[0]);
    assert_eq!(out.status.signal(), None, "{what}: killed by a signal (std::terminate aborts):\n{text}");
    let code = out.status.code().expect("an exit code");
    let hook_threw = stderr.contains(HOOK_THREW);
    let reached = stderr.contains(HOOK_SAYS);
    let mut errors: Vec<String> = stderr
        .lines()
        .filter(|l| (l.contains("bad_alloc") || l.contains("allocation")) && !l.contains(HOOK_SAYS))
        .map(str::to_string)
        .collect();
    if let Some(report) = report.filter(|r| r.is_file()) {
        let report: Value = serde_json::from_str(&std::fs::read_to_string(report).unwrap()).unwrap();
        for row in report["failed"].as_array().unwrap() {
            let (name, stage, error) =
                (row["name"].as_str().unwrap(), row["stage"].as_str().unwrap(), row["error"].as_str().unwrap());
            assert!(!name.is_empty() && !stage.is_empty(), "{what}: a failed row without element or stage: {row}");
            errors.push(format!("{name} at {stage}: {error}"));
        }
        for e in report["elements"].as_array().unwrap() {
            for m in e["modules"].as_array().unwrap() {
                if let Some(error) = m["print_error"].as_str() {
                    assert!(
                        error.contains(e["name"].as_str().unwrap()),
                        "{what}: a print error not naming its element: {error}"
                    );
                    errors.push(error.to_string());
                }
            }
        }
    }
    if hook_threw {
        assert!(
            matches!(code, 1 | 3 | 4) && !errors.is_empty(),
            "{what}: the allocation failure was lost (exit {code}):\n{text}"
        );
    } else if !reached {
        assert!(code == 0 && errors.is_empty(), "{what}: exit {code} though no allocation failed:\n{text}");
    }
    for e in &errors {
        assert!(e.contains("bad_alloc") || e.contains("allocation"), "{what}: not the engine failure: {e}");
    }
    if limit == UNREACHED {
        assert!(code == 0 && !hook_threw && errors.is_empty(), "{what}: the limit changed the run:\n{text}");
    }
    Outcome { limit, code, hook_threw, errors, text }
}

/// Every error line names `what` it was doing before the failure: something
/// between the element (or file) and the exception's message.
fn assert_names_stage(o: &Outcome, element_names: &[&str]) {
    for e in &o.errors {
        let named = element_names.iter().find(|n| e.contains(&format!("{n}: ")) || e.contains(&format!("{n} ")));
        let before = e.split("std::bad_alloc").next().unwrap_or_default();
        let stage = named.map_or(before, |n| before.rsplit(*n).next().unwrap_or_default());
        assert!(
            stage.trim_matches(|c: char| c == ':' || c.is_whitespace()).len() >= 3,
            "limit {}: the error names no stage: {e}\n{}",
            o.limit,
            o.text
        );
    }
}

fn summary(outcomes: &[Outcome]) -> String {
    outcomes.iter().map(|o| format!("{}: exit {}, {:?}\n", o.limit, o.code, o.errors)).collect()
}

/// `classify` runs Manifold only (hulls, sections): every limit that bites
/// fails an element, named with the stage, and the command exits 1.
#[test]
fn classify_turns_manifold_allocation_failures_into_errors() {
    let dir = scratch("engines_classify");
    let model = fixture("sample_model.obj");
    let names: Vec<String> = load_model(&model, Unit::M, &Default::default())
        .unwrap()
        .elements
        .iter()
        .map(|e| e.name().to_string())
        .collect();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    let mut outcomes = Vec::new();
    for (i, limit) in [1_000, 20_000, 100_000, 300_000, 600_000, UNREACHED].into_iter().enumerate() {
        let out = dir.path(&format!("out{i}"));
        let o = check(limit, &["classify", model.to_str().unwrap(), "--out", out.to_str().unwrap()], None);
        if o.hook_threw {
            assert_eq!(o.code, 1, "{}", o.text);
            for e in &o.errors {
                assert!(names.iter().any(|n| e.trim_start().starts_with(&format!("{n}: "))), "no element named: {e}");
            }
            assert_names_stage(&o, &names);
        }
        outcomes.push(o);
    }
    eprintln!("{}", summary(&outcomes)); // shown with --nocapture
    assert!(outcomes[0].hook_threw, "the smallest limit must bite: {}", outcomes[0].text);
    assert!(outcomes.iter().flat_map(Outcome::engines).any(|e| e == Engine::Manifold), "{}", summary(&outcomes));
}

/// `print` of one module: the formwork shell's level set (OpenVDB, on TBB's
/// threads) and the booleans and hulls (Manifold).
#[test]
fn print_turns_openvdb_allocation_failures_into_errors() {
    let dir = scratch("engines_print");
    let module = dir.path("module.obj");
    let mesh = box_mesh(DVec3::ZERO, DVec3::new(0.09, 0.07, 0.12));
    write_obj(&module, &[ObjGroup { name: "module", mesh: &mesh, material: None }], None).unwrap();
    let mut outcomes = Vec::new();
    // Not between 3 and 5 kB: there the limit bites inside openvdb::initialize,
    // whose std::ostringstream swallows the exception (OpenVDB carries on with
    // a grid type name it could not build; nothing reaches the bridge).
    for (i, limit) in [1_000, 10_000, 30_000, 100_000, 300_000, 1_000_000, 2_000_000, UNREACHED].into_iter().enumerate()
    {
        let out = dir.path(&format!("out{i}"));
        let o = check(
            limit,
            &[
                "print",
                module.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "--set",
                "print.hull_candidates=8",
                "--set",
                "print.sphere_candidates=40",
                "--set",
                "print.formwork_candidates=2",
            ],
            None,
        );
        if o.hook_threw {
            assert_eq!(o.code, 1, "{}", o.text);
            assert_names_stage(&o, &["module.obj"]);
        }
        outcomes.push(o);
    }
    eprintln!("{}", summary(&outcomes)); // shown with --nocapture
    assert!(outcomes[0].hook_threw, "the smallest limit must bite: {}", outcomes[0].text);
    assert!(outcomes.iter().flat_map(Outcome::engines).any(|e| e == Engine::OpenVdb), "{}", summary(&outcomes));
}

/// `run` on a standard and a printed element: a failure stays with its
/// element (a failed-element row and exit 4, or a failed print row and
/// exit 3), the other element finishes, and the process exits normally.
#[test]
fn run_reports_engine_allocation_failures_as_failed_rows() {
    let dir = scratch("engines_run");
    let sample = load_model(&fixture("sample_model.obj"), Unit::M, &Default::default()).unwrap();
    let column = sample.element("custom_column_twisted_01").unwrap();
    let beam = box_mesh(DVec3::new(3.0, 0.0, 0.0), DVec3::new(5.0, 0.3, 0.4));
    let model = dir.path("model.obj");
    write_obj(
        &model,
        &[
            ObjGroup { name: column.name(), mesh: column.mesh(), material: None },
            ObjGroup { name: "standard_beam", mesh: &beam, material: None },
        ],
        None,
    )
    .unwrap();
    let config = dir.path("swarmcast.toml");
    std::fs::write(&config, small_config(3, 2)).unwrap();
    let names = ["custom_column_twisted_01", "standard_beam"];
    let mut outcomes = Vec::new();
    for (i, limit) in
        [1_000, 20_000, 100_000, 300_000, 1_000_000, 2_000_000, 5_000_000, UNREACHED].into_iter().enumerate()
    {
        let out = dir.path(&format!("out{i}"));
        let args =
            ["run", model.to_str().unwrap(), "--config", config.to_str().unwrap(), "--out", out.to_str().unwrap()];
        let o = check(limit, &args, Some(&out.join("report.json")));
        if o.hook_threw {
            assert!(matches!(o.code, 3 | 4), "a failure stays with its element: exit {}\n{}", o.code, o.text);
            for e in &o.errors {
                assert!(names.iter().any(|n| e.contains(n)), "no element named: {e}");
            }
            assert_names_stage(&o, &names);
        }
        outcomes.push(o);
    }
    eprintln!("{}", summary(&outcomes)); // shown with --nocapture
    assert!(outcomes[0].hook_threw, "the smallest limit must bite: {}", outcomes[0].text);
    let engines: Vec<Engine> = outcomes.iter().flat_map(Outcome::engines).collect();
    assert!(
        engines.contains(&Engine::Manifold) && engines.contains(&Engine::OpenVdb),
        "both engines fail somewhere in the sweep:\n{}",
        summary(&outcomes)
    );
}
