//! Whole buildings in shards: `run --shard I/N` as separate processes and
//! as a Slurm job array, merged by `swarmcast merge` into a folder
//! byte-identical to the unsharded run (`diff -r`); merges of shards that
//! are not one run's refused; a run killed after some elements finished
//! computes only the others when started again and ends identical.
//!
//! The model: 40 elements generated with a seed no parameter was tuned on
//! (`building_elements(4040, 36, 4)`: standard and printed families from
//! their holdout ranges) and one open element, which cannot be read, so a
//! failure is merged too. The configuration is the tests' small one with
//! one formwork candidate, one-piece formwork and no deflection field, to
//! keep the printed elements quick.

use crate::common::*;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::OnceLock;
use swarmcast::foundation::mesh::io::{write_obj, ObjGroup};
use swarmcast::foundation::mesh::Mesh;
use swarmcast::foundation::shapes::families::building_elements;

/// The model, its configuration and the unsharded run, made once for
/// every test here.
struct Building {
    dir: Scratch,
    model: PathBuf,
    config: PathBuf,
    single: PathBuf,
    /// Elements the single run ran (classified), finished or failed.
    elements: usize,
}

fn config_text() -> String {
    // No deflection field: with it, the same run of one of these elements
    // was seen to end differently from process to process on a loaded
    // machine (a defect of its own, not of the shards; see the README).
    small_config(7, 1).replace("formwork_candidates = 2", "formwork_candidates = 1")
        + "[print.formwork]\nparts = 1\n[deflection]\nsource = \"none\"\n"
}

fn swarmcast() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_swarmcast"));
    c.env_remove("SWARMCAST_TEST_PAUSE_AT")
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("JOB_COMPLETION_INDEX")
        .stdin(Stdio::null());
    c
}

/// A run's exit: written (0, 3 flagged, 4 with failed elements).
fn assert_written(o: &Output, what: &str) {
    assert!(matches!(o.status.code(), Some(0 | 3 | 4)), "{what}: {}\n{}", o.status, text(o));
}

static BUILDING: OnceLock<Building> = OnceLock::new();

fn building() -> &'static Building {
    BUILDING.get_or_init(|| {
        let dir = scratch("shards_building");
        let mut elements = building_elements(4040, 36, 4).unwrap();
        // An open element (one triangle short): a defect when read, in
        // every shard's model failures.
        let mut open = elements[16].1.clone();
        open.triangles.pop();
        elements.insert(17, ("open_element".into(), open));
        let groups: Vec<ObjGroup> =
            elements.iter().map(|(name, mesh): &(String, Mesh)| ObjGroup { name, mesh, material: None }).collect();
        let model = dir.path("building.obj");
        write_obj(&model, &groups, None).unwrap();
        let config = dir.path("swarmcast.toml");
        std::fs::write(&config, config_text()).unwrap();
        let single = dir.path("single");
        let o = swarmcast()
            .args(["run", "--quiet", "--config"])
            .arg(&config)
            .arg("--out")
            .arg(&single)
            .arg(&model)
            .output()
            .unwrap();
        assert_written(&o, "the unsharded run");
        let report: serde_json::Value = serde_json::from_str(&text_of(&single.join("report.json"))).unwrap();
        let (finished, failed) = (report["elements"].as_array().unwrap().len(), report["failed"].as_array().unwrap());
        assert!(finished >= 30 && !failed.is_empty(), "{finished} finished, {failed:?}");
        assert!(failed.iter().any(|f| f["name"] == "open_element" && f["stage"] == "reading"), "{failed:?}");
        assert!(report["printed_totals"]["modules"].as_u64().unwrap() >= 2, "printed modules were cut and printed");
        Building { dir, model, config, single, elements: finished + failed.len() - 1 }
    })
}

/// Each test holds one; the last of the three to end (passed or not)
/// removes the building's folder, which the shared `OnceLock` never drops.
struct Finished;

impl Drop for Finished {
    fn drop(&mut self) {
        static DONE: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        if DONE.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1 == 3
            && std::env::var_os("SWARMCAST_DUMP").is_none()
        {
            if let Some(b) = BUILDING.get() {
                let _ = std::fs::remove_dir_all(&b.dir.dir);
            }
        }
    }
}

fn text_of(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// `diff -r` of two folders: no difference.
fn assert_same_folder(got: &Path, want: &Path, what: &str) {
    let o = Command::new("diff").arg("-r").arg(want).arg(got).output().unwrap();
    assert!(o.status.success(), "{what}: diff -r {} {}:\n{}", want.display(), got.display(), text(&o));
}

/// `run --shard` of `model` with `config`, one thread.
fn run_shard(model: &Path, config: &Path, shard: &str, out: &Path) -> Command {
    let mut c = swarmcast();
    c.env("RAYON_NUM_THREADS", "1").args(["run", "--quiet", "--shard", shard, "--config"]);
    c.arg(config).arg("--out").arg(out).arg(model);
    c
}

fn merge(shards: &[&Path], out: &Path) -> Output {
    swarmcast().args(["merge", "--quiet", "--out"]).arg(out).args(shards).output().unwrap()
}

#[test]
fn four_shard_processes_merge_into_the_unsharded_run_and_other_shards_are_refused() {
    let _finished = Finished;
    let b = building();
    let shards: Vec<PathBuf> = (0..4).map(|i| b.dir.path(&format!("shard_{i}"))).collect();
    // Four processes at once, each one thread, as four array tasks would run.
    let children: Vec<_> = shards
        .iter()
        .enumerate()
        .map(|(i, s)| run_shard(&b.model, &b.config, &format!("{i}/4"), s).spawn().unwrap())
        .collect();
    for (i, child) in children.into_iter().enumerate() {
        assert_written(&child.wait_with_output().unwrap(), &format!("shard {i}/4"));
    }
    // The plan balances by cost, not by count: the printed elements' shards
    // hold few elements.
    let counts: Vec<usize> = shards
        .iter()
        .map(|s| {
            let m: serde_json::Value = serde_json::from_str(&text_of(&s.join("shard.json"))).unwrap();
            m["outcomes"].as_array().unwrap().len()
        })
        .collect();
    assert_eq!(counts.iter().sum::<usize>(), b.elements, "{counts:?}");
    assert!(counts.iter().max().unwrap() > &(2 * counts.iter().min().unwrap()), "{counts:?}");

    let merged = b.dir.path("merged");
    let refs: Vec<&Path> = shards.iter().rev().map(PathBuf::as_path).collect();
    let o = merge(&refs, &merged);
    assert_written(&o, "merge");
    assert_same_folder(&merged, &b.single, "4 shards merged");

    // Refused, naming the problem, writing nothing.
    let refused = |shards: &[&Path], wanted: &str| {
        let out = b.dir.path("refused");
        let o = merge(shards, &out);
        assert_eq!(o.status.code(), Some(1), "{}", text(&o));
        assert!(text(&o).contains(wanted), "expected `{wanted}` in: {}", text(&o));
        assert!(!out.exists(), "a refused merge wrote {}", out.display());
    };
    let [s0, s1, s2, s3] = [0, 1, 2, 3].map(|i| shards[i].as_path());
    refused(&[s0, s1, s3], "shard 2/4 missing");
    refused(&[s0, s1, s2, s2, s3], "shard 2/4 is given twice");
    refused(&[s0, &b.single], "is not a shard folder");
    // Shard 2 again with another seed: another configuration.
    let other_config = b.dir.path("other.toml");
    std::fs::write(&other_config, config_text().replace("seed = 7", "seed = 8")).unwrap();
    let other = b.dir.path("shard_2_seed_8");
    assert_written(&run_shard(&b.model, &other_config, "2/4", &other).output().unwrap(), "shard 2 with seed 8");
    refused(&[s0, s1, &other, s3], "different configurations");
    // Shard 2 of another model (the same elements but one).
    let other_model = b.dir.path("other.obj");
    let text = text_of(&b.model);
    let cut = text.rfind("\no ").unwrap();
    std::fs::write(&other_model, &text[..cut + 1]).unwrap();
    let other = b.dir.path("shard_2_other_model");
    assert_written(&run_shard(&other_model, &b.config, "2/4", &other).output().unwrap(), "shard 2 of another model");
    refused(&[s0, s1, &other, s3], "different inputs");
}

#[test]
fn a_killed_run_resumes_with_only_the_unfinished_elements_and_ends_identical() {
    let _finished = Finished;
    let b = building();
    let out = b.dir.path("killed");
    // Killed once at least one element is written (every worker pauses
    // after its first element).
    let mut child = swarmcast()
        .env("RAYON_NUM_THREADS", "2")
        .env("SWARMCAST_TEST_PAUSE_AT", "element-written")
        .args(["run", "--quiet", "--config"])
        .arg(&b.config)
        .arg("--out")
        .arg(&out)
        .arg(&b.model)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = child.stderr.take().unwrap();
    let mut said = Vec::new();
    let mut buf = [0u8; 256];
    while !String::from_utf8_lossy(&said).contains("paused at element-written") {
        use std::io::Read;
        let n = stderr.read(&mut buf).unwrap();
        assert!(n > 0, "the run ended without pausing: {}", String::from_utf8_lossy(&said));
        said.extend_from_slice(&buf[..n]);
    }
    // Let the other worker reach its pause too, then SIGKILL.
    std::thread::sleep(std::time::Duration::from_secs(2));
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!out.exists());
    let work: Vec<PathBuf> = std::fs::read_dir(&b.dir.dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with(".killed.swarmcast-staging-"))
        .collect();
    assert_eq!(work.len(), 1, "{work:?}");
    let finished = std::fs::read_dir(work[0].join("resume")).unwrap().count();
    assert!(finished >= 1 && finished < b.elements, "{finished} records");

    let o = swarmcast()
        .env("RAYON_NUM_THREADS", "2")
        .args(["run", "--config"])
        .arg(&b.config)
        .arg("--out")
        .arg(&out)
        .arg(&b.model)
        .output()
        .unwrap();
    assert_written(&o, "the resumed run");
    let wanted =
        format!("resumed: {finished} elements kept from an interrupted run, {} computed", b.elements - finished);
    assert!(text(&o).contains(&wanted), "expected `{wanted}` in: {}", text(&o));
    assert_same_folder(&out, &b.single, "killed and resumed");
    assert!(!work[0].exists(), "the taken-over working folder is gone");

    // --fresh computes everything again, and nothing a killed run left is
    // taken over.
    let mut child = swarmcast()
        .env("SWARMCAST_TEST_PAUSE_AT", "element-written")
        .args(["run", "--quiet", "--config"])
        .arg(&b.config)
        .arg("--out")
        .arg(&out)
        .arg(&b.model)
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_secs(1));
    let _ = child.kill();
    child.wait().unwrap();
    let o = swarmcast()
        .args(["run", "--fresh", "--config"])
        .arg(&b.config)
        .arg("--out")
        .arg(&out)
        .arg(&b.model)
        .output()
        .unwrap();
    assert_written(&o, "the fresh run");
    assert!(!text(&o).contains("resuming:") && !text(&o).contains("resumed:"), "{}", text(&o));
    assert_same_folder(&out, &b.single, "fresh");
}

/// A single-node Slurm cluster (scripts/slurm-local: munge, slurmctld and
/// slurmd started for the test and stopped after it) runs the four shards
/// as one job array, the shard of each task from its environment.
#[test]
fn a_slurm_array_runs_the_shards_and_they_merge_into_the_unsharded_run() {
    let _finished = Finished;
    let b = building();
    let state = b.dir.path("slurm");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/slurm-local");
    let o = Command::new(&script).arg("start").arg(&state).output().unwrap();
    assert!(o.status.success(), "slurm-local start (needs root and scripts/setup --test):\n{}", text(&o));
    struct Stop<'a>(&'a Path, &'a Path);
    impl Drop for Stop<'_> {
        fn drop(&mut self) {
            let _ = Command::new(self.0).arg("stop").arg(self.1).output();
        }
    }
    let _stop = Stop(&script, &state);
    let shards = b.dir.path("slurm_shards");
    std::fs::create_dir_all(&shards).unwrap();
    let wrap = format!(
        "RAYON_NUM_THREADS=1 '{}' run --quiet --config '{}' --out '{}'/shard_$SLURM_ARRAY_TASK_ID '{}'",
        env!("CARGO_BIN_EXE_swarmcast"),
        b.config.display(),
        shards.display(),
        b.model.display()
    );
    let o = Command::new("sbatch")
        .env("SLURM_CONF", state.join("slurm.conf"))
        .args(["--array=0-3", "--wait", "--cpus-per-task=1", "--wrap", &wrap])
        .arg(format!("--output={}/task_%a.log", shards.display()))
        .arg(format!("--chdir={}", shards.display()))
        .output()
        .unwrap();
    // sbatch --wait exits with the tasks' highest code: 4 (elements failed).
    assert!(matches!(o.status.code(), Some(0 | 3 | 4)), "sbatch: {}\n{}", o.status, text(&o));
    let dirs: Vec<PathBuf> = (0..4).map(|i| shards.join(format!("shard_{i}"))).collect();
    for (i, d) in dirs.iter().enumerate() {
        let m: serde_json::Value = serde_json::from_str(&text_of(&d.join("shard.json"))).unwrap();
        assert_eq!((m["shard"]["index"].as_u64(), m["shard"]["count"].as_u64()), (Some(i as u64), Some(4)));
    }
    let merged = b.dir.path("slurm_merged");
    let refs: Vec<&Path> = dirs.iter().map(PathBuf::as_path).collect();
    assert_written(&merge(&refs, &merged), "merge of the array's shards");
    assert_same_folder(&merged, &b.single, "a Slurm array's 4 shards merged");
}
