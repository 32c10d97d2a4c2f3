//! Killed mid-run, `swarmcast run` leaves nothing half-written: after a
//! SIGKILL at each of the output's test pause points
//! (`SWARMCAST_TEST_PAUSE_AT`, src/foundation/output.rs) and at seeded
//! random times, the output folder is absent or byte for byte the complete
//! output of the earlier run; what is left beside it is named
//! `.<out>.swarmcast-*`, and the next run removes it.

use crate::common::*;
use rand::{Rng, SeedableRng};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use swarmcast::foundation::output::OutputDir;

/// A standard element and a small printed one of the sample model.
const ELEMENTS: [&str; 2] = ["standard_column_rect_01", "custom_column_twisted_01"];

const PAUSE: &str = "SWARMCAST_TEST_PAUSE_AT";

/// Every file under a folder (hidden ones too) and its SHA-256.
type Snapshot = BTreeMap<PathBuf, Vec<u8>>;

fn snapshot(dir: &Path) -> Snapshot {
    files_under(dir)
        .into_iter()
        .map(|f| (f.clone(), Sha256::digest(std::fs::read(dir.join(f)).unwrap()).to_vec()))
        .collect()
}

/// What differs between two snapshots, for a failure message.
fn differences(got: &Snapshot, want: &Snapshot) -> String {
    let missing = want.keys().filter(|k| !got.contains_key(*k)).map(|k| format!("missing {}", k.display()));
    let extra = got.keys().filter(|k| !want.contains_key(*k)).map(|k| format!("extra {}", k.display()));
    let changed = got
        .iter()
        .filter(|(k, h)| want.get(*k).is_some_and(|w| w != *h))
        .map(|(k, _)| format!("changed {}", k.display()));
    missing.chain(extra).chain(changed).collect::<Vec<_>>().join(", ")
}

/// A model, a configuration and `runs/out`, alone in `runs/` so that
/// anything else there was left by a run.
struct Setup {
    _dir: Scratch,
    model: PathBuf,
    config: PathBuf,
    runs: PathBuf,
    out: PathBuf,
}

fn setup(name: &str) -> Setup {
    use swarmcast::foundation::mesh::io::{load_model, write_obj, ObjGroup, Unit};
    let dir = scratch(name);
    let sample = load_model(&fixture("sample_model.obj"), Unit::M, &Default::default()).unwrap();
    let groups: Vec<ObjGroup> = ELEMENTS
        .iter()
        .map(|n| {
            let e = sample.element(n).unwrap();
            ObjGroup { name: e.name(), mesh: e.mesh(), material: None }
        })
        .collect();
    let model = dir.path("model.obj");
    write_obj(&model, &groups, None).unwrap();
    let config = dir.path("small.toml");
    std::fs::write(&config, small_config(3, 1)).unwrap();
    let runs = dir.path("runs");
    std::fs::create_dir(&runs).unwrap();
    let out = runs.join("out");
    Setup { _dir: dir, model, config, runs, out }
}

impl Setup {
    fn command(&self) -> Command {
        let mut c = Command::new(env!("CARGO_BIN_EXE_swarmcast"));
        c.env("RAYON_NUM_THREADS", "2").env_remove(PAUSE).arg("run").arg(&self.model);
        c.arg("--config").arg(&self.config).arg("--out").arg(&self.out).arg("--quiet");
        c.stdin(Stdio::null()).stdout(Stdio::null());
        c
    }

    /// A run to the end: the output's snapshot and how long it took.
    fn run(&self) -> (Snapshot, f64) {
        let started = Instant::now();
        let o = self.command().stderr(Stdio::piped()).output().unwrap();
        let seconds = started.elapsed().as_secs_f64();
        assert!(matches!(o.status.code(), Some(0 | 3)), "{}: {}", o.status, String::from_utf8_lossy(&o.stderr));
        let files = snapshot(&self.out);
        assert!(files.contains_key(Path::new(OutputDir::MARKER)), "the output has its marker");
        assert_eq!(self.leftovers(), Vec::<String>::new(), "a finished run leaves nothing beside its output");
        (files, seconds)
    }

    /// Starts a run paused at `point`, waits until it says so, and kills it.
    fn kill_at(&self, point: &str) {
        let mut child = self.command().env(PAUSE, point).stderr(Stdio::piped()).spawn().unwrap();
        let mut stderr = child.stderr.take().unwrap();
        let (send, receive) = mpsc::channel();
        std::thread::spawn(move || {
            let mut buf = [0u8; 4096];
            while let Ok(n @ 1..) = stderr.read(&mut buf) {
                if send.send(buf[..n].to_vec()).is_err() {
                    break;
                }
            }
        });
        let (wanted, deadline) = (format!("paused at {point}"), Instant::now() + Duration::from_secs(60));
        let mut said = Vec::new();
        while !String::from_utf8_lossy(&said).contains(&wanted) {
            match receive.recv_timeout(deadline.saturating_duration_since(Instant::now())) {
                Ok(chunk) => said.extend(chunk),
                Err(e) => {
                    let _ = child.kill();
                    let _ = child.wait();
                    panic!("never {wanted} ({e}); stderr: {}", String::from_utf8_lossy(&said));
                }
            }
        }
        child.kill().unwrap();
        child.wait().unwrap();
    }

    /// Starts a run and kills it after `seconds` (or reaps it if it ended).
    fn kill_after(&self, seconds: f64) {
        let mut child = self.command().stderr(Stdio::null()).spawn().unwrap();
        std::thread::sleep(Duration::from_secs_f64(seconds));
        let _ = child.kill();
        child.wait().unwrap();
    }

    /// Names in `runs/` other than `out`.
    fn leftovers(&self) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(&self.runs)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n != "out")
            .collect();
        names.sort();
        names
    }

    /// After a kill: the output is absent or exactly `earlier`, and
    /// anything beside it is clearly named.
    fn check_killed(&self, earlier: Option<&Snapshot>, what: &str) {
        if self.out.exists() {
            let earlier = earlier.unwrap_or_else(|| panic!("{what}: a first run killed left {}", self.out.display()));
            let now = snapshot(&self.out);
            assert!(now == *earlier, "{what}: the output is not the earlier one: {}", differences(&now, earlier));
        }
        for name in self.leftovers() {
            assert!(
                name.starts_with(".out.swarmcast-staging-") || name.starts_with(".out.swarmcast-old-"),
                "{what}: left {name} beside the output"
            );
        }
    }
}

/// Kills at every pause point and at random times with an earlier output in
/// place; then a run cleans up and writes the same output again.
#[test]
fn a_killed_run_leaves_the_earlier_output_whole() {
    let started = Instant::now();
    let s = setup("kill_earlier");
    let (first, seconds) = s.run();
    eprintln!("first run: {} files, {seconds:.1} s", first.len());
    for point in ["staging-created", "element-written", "before-commit", "after-exchange"] {
        s.kill_at(point);
        s.check_killed(Some(&first), point);
    }
    assert!(!s.leftovers().is_empty(), "the kills left working folders for the next run to remove");
    // Random-ish times over a whole run (at most 3 s), the same each time.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    for _ in 0..5 {
        let at = rng.random_range(0.0..(1.3 * seconds).min(3.0));
        s.kill_after(at);
        s.check_killed(Some(&first), &format!("killed after {at:.2} s"));
    }
    let (again, _) = s.run();
    assert!(again == first, "the output after the kills: {}", differences(&again, &first));
    eprintln!("kill test with an earlier output: {:.1} s", started.elapsed().as_secs_f64());
}

/// Kills a first run (nothing at `out` yet): `out` stays absent.
#[test]
fn a_killed_first_run_leaves_no_output() {
    let s = setup("kill_first");
    // `after-exchange` is never reached: with nothing to replace, the
    // output is renamed into place.
    for point in ["staging-created", "element-written", "before-commit"] {
        s.kill_at(point);
        s.check_killed(None, point);
        assert!(!s.out.exists(), "{point}: a killed first run left an output");
    }
    s.kill_after(0.2);
    s.check_killed(None, "killed after 0.2 s");
    let (files, _) = s.run();
    assert!(files.len() > 20, "{files:?}");
}

/// A run killed between moving the earlier output aside and moving the new
/// one in (where folders cannot be swapped in one rename): the next run
/// puts the earlier output back before anything else. Working folders of a
/// live process, and young ones without an owner, stay.
#[test]
fn an_earlier_output_left_aside_is_put_back() {
    let dir = scratch("kill_put_back");
    let target = dir.path("out");
    // No process has this id: pids are below 2^22.
    let dead_owner = "4194304 1\n";
    let old = dir.path(".out.swarmcast-old-abc123");
    std::fs::create_dir_all(old.join("out/elements")).unwrap();
    std::fs::write(old.join("owner"), dead_owner).unwrap();
    std::fs::write(old.join("out").join(OutputDir::MARKER), "marker").unwrap();
    std::fs::write(old.join("out/elements/report.json"), "{}").unwrap();
    let dead_staging = dir.path(".out.swarmcast-staging-def456");
    std::fs::create_dir_all(dead_staging.join("out")).unwrap();
    std::fs::write(dead_staging.join("owner"), dead_owner).unwrap();
    std::fs::write(dead_staging.join("out/half"), "").unwrap();
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap();
    let start = stat.rsplit_once(')').unwrap().1.split_whitespace().nth(19).unwrap().to_string();
    let live = dir.path(".out.swarmcast-staging-ghi789");
    std::fs::create_dir_all(live.join("out")).unwrap();
    std::fs::write(live.join("owner"), format!("{} {start}\n", std::process::id())).unwrap();
    let unowned = dir.path(".out.swarmcast-old-jkl012");
    std::fs::create_dir_all(unowned.join("out")).unwrap();
    // Someone else's, not a working folder of `out`.
    let other = dir.path(".outer.swarmcast-staging-mno345");
    std::fs::create_dir_all(&other).unwrap();

    let staging = OutputDir::create(&target).unwrap();
    assert!(target.join("elements/report.json").is_file(), "the earlier output is back");
    assert!(!old.exists() && !dead_staging.exists(), "dead runs' folders are removed");
    assert!(live.exists() && unowned.exists() && other.exists(), "the others stay");
    let name = staging.staging().parent().unwrap().file_name().unwrap().to_string_lossy().into_owned();
    assert!(name.starts_with(".out.swarmcast-staging-"), "{name}");
    assert!(staging.staging().parent().unwrap().join("owner").is_file());
    drop(staging);
    let mut names: Vec<String> =
        std::fs::read_dir(&dir.dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    assert_eq!(
        names,
        [".out.swarmcast-old-jkl012", ".out.swarmcast-staging-ghi789", ".outer.swarmcast-staging-mno345", "out"],
        "an uncommitted folder is removed on drop"
    );
}
