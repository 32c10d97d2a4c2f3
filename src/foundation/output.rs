//! Writing outputs so that a failure, or the process being killed, leaves
//! nothing half-written.
//!
//! Files are written to a temporary file beside their destination
//! (`.<name>.XXXXXX.tmp`) and renamed into place. A command's output folder
//! `<target>` is assembled in a hidden working folder beside it,
//! `.<target>.swarmcast-staging-XXXXXX/out`, and moved into place on
//! [`OutputDir::commit`]. On Linux an earlier output is swapped with the new
//! one in a single rename (`RENAME_EXCHANGE`), so `<target>` is at every
//! moment either the earlier output or the new one; elsewhere, or on a file
//! system that cannot swap, the earlier output is first moved aside into
//! `.<target>.swarmcast-old-XXXXXX/out`. Dropping an uncommitted
//! [`OutputDir`] removes its working folder.
//!
//! Each working folder holds an `owner` file: the id and start time (field
//! 22 of `/proc/<pid>/stat`) of the process that made it, as `<pid>
//! <start>`. A process killed mid-run leaves its working folders behind;
//! the next [`OutputDir::create`] for the same target removes those whose
//! owner is gone (no such process, or one started at another time; without
//! a readable owner, those older than 24 hours), after moving an earlier
//! output that was left aside back into place if `<target>` is missing.
//!
//! [`OutputDir::create_resuming`] instead takes over the newest such
//! working folder that holds resume records ([`OutputDir::records`], kept
//! beside the output, never in it), so a killed run can be continued; the
//! records are dropped when the folder is committed.
//!
//! An existing folder is only replaced if swarmcast made it (it holds
//! [`OutputDir::MARKER`]), so nothing a user put there is lost.
//!
//! **Test hook:** with `SWARMCAST_TEST_PAUSE_AT=<point>` in the environment
//! the process prints `paused at <point>` to stderr and sleeps for a minute
//! when it reaches that point ([`test_pause`]), for a test to kill it
//! there. The points: `staging-created` (end of [`OutputDir::create`]),
//! `element-written` (`run`: an element's folder is written),
//! `before-commit` (start of [`OutputDir::commit`], the folder complete) and
//! `after-exchange` (the new output in place, the earlier one not yet
//! removed).

use crate::foundation::error::{Error, OutputProblem, Result};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Duration;

fn parent_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// Runs `write` on a temporary path beside `path`, then renames it to `path`.
pub fn replace_atomically(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let dir = parent_of(path);
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let temp = tempfile::Builder::new()
        .prefix(&format!(".{name}."))
        .suffix(".tmp")
        .permissions(readable_by_all(0o644))
        .tempfile_in(dir)
        .map_err(|e| Error::io(dir, e))?
        .into_temp_path();
    write(&temp)?;
    temp.persist(path).map_err(|e| Error::io(path, e.error))
}

/// Writes a file through a buffered writer, atomically.
pub fn write_atomically(path: &Path, write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>) -> Result<()> {
    replace_atomically(path, |temp| {
        let file = File::create(temp).map_err(|e| Error::io(path, e))?;
        let mut out = BufWriter::new(file);
        write(&mut out).and_then(|_| out.flush()).map_err(|e| Error::io(path, e))
    })
}

/// An output folder being assembled; see the module docs.
pub struct OutputDir {
    /// `.<target>.swarmcast-staging-XXXXXX`: the owner file and `out`.
    work: PathBuf,
    /// `work/out`: the folder being assembled.
    staging: PathBuf,
    target: PathBuf,
    /// The working folder is gone or no longer ours to remove.
    done: bool,
    /// Taken over from a killed run.
    resumed: bool,
}

impl OutputDir {
    /// The file that marks a folder as swarmcast's own output.
    pub const MARKER: &'static str = ".swarmcast-output";

    /// Starts assembling the folder `target`. Fails if `target` exists and is
    /// not an earlier swarmcast output folder (or an empty folder). Working
    /// folders that a killed run left beside `target` are removed first.
    pub fn create(target: &Path) -> Result<OutputDir> {
        OutputDir::start(target, false)
    }

    /// As [`OutputDir::create`], but a working folder that a killed run of
    /// the same target left is taken over with what it holds (the newest
    /// one that has resume records, [`OutputDir::records`]) instead of
    /// being removed ([`OutputDir::resumed`] tells whether one was).
    pub fn create_resuming(target: &Path) -> Result<OutputDir> {
        OutputDir::start(target, true)
    }

    fn start(target: &Path, resume: bool) -> Result<OutputDir> {
        let adopted = if resume { adopt_leftover(target) } else { None };
        clean_leftovers(target);
        if target.exists() {
            let problem = if !target.is_dir() {
                Some(OutputProblem::NotAFolder)
            } else if !target.join(Self::MARKER).exists() && !is_empty_dir(target)? {
                Some(OutputProblem::ForeignFolder)
            } else {
                None
            };
            if let Some(problem) = problem {
                return Err(Error::Output { path: target.into(), problem });
            }
        }
        if let Some(work) = adopted {
            return Ok(OutputDir {
                staging: work.join(CONTENT),
                work,
                target: target.to_path_buf(),
                done: false,
                resumed: true,
            });
        }
        let parent = parent_of(target);
        std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
        let work = make_work_dir(target, STAGING)?;
        let dir =
            OutputDir { staging: work.join(CONTENT), work, target: target.to_path_buf(), done: false, resumed: false };
        make_output_dir(&dir.staging).map_err(|e| Error::io(&dir.staging, e))?;
        test_pause("staging-created");
        Ok(dir)
    }

    /// Whether this folder was taken over from a killed run (its files are
    /// that run's until replaced).
    pub fn resumed(&self) -> bool {
        self.resumed
    }

    /// Where a run keeps records of finished work for a later run to
    /// resume from: in the working folder, beside the output, so they are
    /// never part of it, and gone with the working folder on commit.
    pub fn records(&self) -> Result<PathBuf> {
        let dir = self.work.join(RECORDS);
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        Ok(dir)
    }

    /// Where a file of the folder goes while it is assembled.
    pub fn path(&self, relative: impl AsRef<Path>) -> PathBuf {
        self.staging.join(relative)
    }

    /// The staging folder itself.
    pub fn staging(&self) -> &Path {
        &self.staging
    }

    /// Creates a subfolder inside the staging folder.
    pub fn subdir(&self, relative: impl AsRef<Path>) -> Result<PathBuf> {
        let dir = self.path(relative);
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        Ok(dir)
    }

    /// The final location.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Moves the assembled folder into place, replacing an earlier output.
    pub fn commit(mut self) -> Result<PathBuf> {
        // From here the working folder may come to hold the earlier output
        // (the exchange): without records, no later run takes it over.
        let records = self.work.join(RECORDS);
        if records.exists() {
            std::fs::remove_dir_all(&records).map_err(|e| Error::io(&records, e))?;
        }
        let marker = self.path(Self::MARKER);
        std::fs::write(&marker, b"written by swarmcast; this folder is replaced by the next run\n")
            .map_err(|e| Error::io(&marker, e))?;
        test_pause("before-commit");
        let target = self.target.clone();
        if target.exists() {
            if exchange(&self.staging, &target).map_err(|e| Error::io(&target, e))? {
                // The earlier output is now in our working folder.
                test_pause("after-exchange");
            } else {
                self.replace_by_moving_aside()?;
            }
        } else {
            std::fs::rename(&self.staging, &target).map_err(|e| Error::io(&target, e))?;
        }
        // A failure here leaves a hidden, clearly named folder that the next
        // run removes; the new output is in place.
        self.done = true;
        let _ = remove_work_dir(&self.work);
        Ok(target)
    }

    /// Where the file system cannot swap two folders: moves the earlier
    /// output aside, the new one into place, then removes the earlier one.
    fn replace_by_moving_aside(&mut self) -> Result<()> {
        let target = &self.target;
        let old = make_work_dir(target, OLD)?;
        let previous = old.join(CONTENT);
        if let Err(e) = std::fs::rename(target, &previous) {
            let _ = remove_work_dir(&old);
            return Err(Error::io(target, e));
        }
        if let Err(e) = std::fs::rename(&self.staging, target) {
            // Put the earlier output back rather than leave nothing; if even
            // that fails, the next run puts it back.
            if std::fs::rename(&previous, target).is_ok() {
                let _ = remove_work_dir(&old);
            }
            return Err(Error::io(target, e));
        }
        test_pause("after-exchange");
        let _ = remove_work_dir(&old);
        Ok(())
    }
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        if !self.done {
            let _ = remove_work_dir(&self.work);
        }
    }
}

/// The working folders' kinds: `.<target>.<kind>XXXXXX`.
const STAGING: &str = "swarmcast-staging-";
const OLD: &str = "swarmcast-old-";
/// A working folder's files: who made it, the output, an output being removed.
const OWNER: &str = "owner";
const CONTENT: &str = "out";
const DISCARD: &str = "removing";
const RECORDS: &str = "resume";
/// How old a working folder without a readable owner must be to be removed.
const UNOWNED_AGE: Duration = Duration::from_secs(24 * 3600);

fn work_prefix(target: &Path, kind: &str) -> String {
    let name = target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "output".into());
    format!(".{name}.{kind}")
}

/// Makes the working folder `.<target>.<kind>XXXXXX` beside `target`, with
/// its owner file.
fn make_work_dir(target: &Path, kind: &str) -> Result<PathBuf> {
    let parent = parent_of(target);
    let dir = tempfile::Builder::new()
        .prefix(&work_prefix(target, kind))
        .tempdir_in(parent)
        .map_err(|e| Error::io(parent, e))?
        .keep();
    let owner = dir.join(OWNER);
    if let Err(e) = std::fs::write(&owner, owner_line()) {
        let _ = std::fs::remove_dir_all(&dir);
        return Err(Error::io(&owner, e));
    }
    Ok(dir)
}

/// Removes a working folder. Its output is renamed first, so that a removal
/// cut short never leaves a partial folder that looks like a whole output.
fn remove_work_dir(dir: &Path) -> std::io::Result<()> {
    let content = dir.join(CONTENT);
    let discard = dir.join(DISCARD);
    if content.symlink_metadata().is_ok() {
        std::fs::rename(&content, &discard)?;
    }
    if discard.symlink_metadata().is_ok() {
        std::fs::remove_dir_all(&discard)?;
    }
    std::fs::remove_dir_all(dir)
}

/// Removes the working folders a killed run left beside `target`. If
/// `target` is missing and a dead run had moved the earlier output aside,
/// that output is moved back first. Best effort: a folder that cannot be
/// removed stays (clearly named) and the run goes on.
fn clean_leftovers(target: &Path) {
    let Ok(entries) = std::fs::read_dir(parent_of(target)) else { return };
    let (staging, old) = (work_prefix(target, STAGING), work_prefix(target, OLD));
    let random_part = |name: &str, prefix: &str| {
        name.strip_prefix(prefix)
            .is_some_and(|rest| !rest.is_empty() && rest.chars().all(|c| c.is_ascii_alphanumeric()))
    };
    let mut dead = Vec::new();
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(name) = name.to_str() else { continue };
        let is_old = random_part(name, &old);
        if !(is_old || random_part(name, &staging)) || !entry.file_type().is_ok_and(|t| t.is_dir()) {
            continue;
        }
        let dir = entry.path();
        if owner_gone(&dir) {
            dead.push((is_old, dir));
        }
    }
    if target.symlink_metadata().is_err() {
        // The newest earlier output left aside, if any.
        let modified = |d: &Path| d.metadata().and_then(|m| m.modified()).ok();
        let aside = dead
            .iter()
            .enumerate()
            .filter(|(_, (is_old, dir))| *is_old && dir.join(CONTENT).join(OutputDir::MARKER).is_file())
            .max_by_key(|(_, (_, dir))| modified(&dir.join(CONTENT)))
            .map(|(i, _)| i);
        if let Some(i) = aside {
            let (_, dir) = dead.remove(i);
            if std::fs::rename(dir.join(CONTENT), target).is_ok() {
                dead.push((true, dir));
            }
        }
    }
    for (_, dir) in dead {
        let _ = remove_work_dir(&dir);
    }
}

/// This process as an owner file says it: `<pid> <start>` (`-` where the
/// start time cannot be read).
fn owner_line() -> String {
    let pid = std::process::id();
    let start = process_start(pid).ok().flatten().map_or_else(|| "-".to_string(), |s| s.to_string());
    format!("{pid} {start}\n")
}

/// Takes over the newest working folder beside `target` whose owner is
/// gone and that holds resume records and an output being assembled: it
/// gets this process as its owner. `None` if there is none (or it cannot
/// be taken: the run then starts afresh).
fn adopt_leftover(target: &Path) -> Option<PathBuf> {
    let prefix = work_prefix(target, STAGING);
    let modified = |d: &Path| d.metadata().and_then(|m| m.modified()).ok();
    let newest = std::fs::read_dir(parent_of(target))
        .ok()?
        .flatten()
        .filter(|e| e.file_name().to_str().is_some_and(|n| n.len() > prefix.len() && n.starts_with(&prefix)))
        .map(|e| e.path())
        .filter(|d| d.join(RECORDS).is_dir() && d.join(CONTENT).is_dir() && owner_gone(d))
        .max_by_key(|d| modified(&d.join(RECORDS)))?;
    let owner = newest.join(OWNER);
    let temp = newest.join(".owner.tmp");
    std::fs::write(&temp, owner_line()).ok()?;
    std::fs::rename(&temp, &owner).ok()?;
    Some(newest)
}

/// Whether the process that made a working folder is gone.
fn owner_gone(dir: &Path) -> bool {
    let owner = std::fs::read_to_string(dir.join(OWNER)).ok();
    let mut fields = owner.as_deref().unwrap_or("").split_whitespace();
    let pid = fields.next().and_then(|p| p.parse::<u32>().ok());
    let start = fields.next().and_then(|s| s.parse::<u64>().ok());
    if let (Some(pid), Some(start)) = (pid, start) {
        match process_start(pid) {
            Ok(None) => return true,
            Ok(Some(now)) => return now != start,
            Err(_) => {}
        }
    }
    // No readable owner (a folder being made, or /proc not there): by age.
    let modified = dir.metadata().and_then(|m| m.modified());
    modified.is_ok_and(|m| m.elapsed().is_ok_and(|age| age > UNOWNED_AGE))
}

/// A process's start time (field 22 of `/proc/<pid>/stat`, clock ticks
/// since boot): `None` if there is no such process, an error if that cannot
/// be told (no `/proc`).
fn process_start(pid: u32) -> std::io::Result<Option<u64>> {
    let unknown = || std::io::Error::other("no process start time");
    if !cfg!(target_os = "linux") || !Path::new("/proc/self/stat").exists() {
        return Err(unknown());
    }
    let stat = match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Ok(s) => s,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(e),
    };
    // `pid (comm) state ...`: comm may hold spaces and parentheses.
    let after_comm = stat.rsplit_once(')').map(|(_, rest)| rest).ok_or_else(unknown)?;
    let start = after_comm.split_whitespace().nth(22 - 3).and_then(|s| s.parse().ok()).ok_or_else(unknown)?;
    Ok(Some(start))
}

/// Swaps two paths in one rename; `false` where that is not possible.
#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> std::io::Result<bool> {
    use rustix::fs::{renameat_with, RenameFlags, CWD};
    use rustix::io::Errno;
    match renameat_with(CWD, a, CWD, b, RenameFlags::EXCHANGE) {
        Ok(()) => Ok(true),
        Err(Errno::INVAL | Errno::NOSYS | Errno::OPNOTSUPP) => Ok(false),
        Err(e) => Err(e.into()),
    }
}

/// Swaps two paths in one rename; `false` where that is not possible.
#[cfg(not(target_os = "linux"))]
fn exchange(_: &Path, _: &Path) -> std::io::Result<bool> {
    Ok(false)
}

/// A folder of the output, with the permissions of one.
fn make_output_dir(dir: &Path) -> std::io::Result<()> {
    let mut builder = std::fs::DirBuilder::new();
    #[cfg(unix)]
    {
        use std::os::unix::fs::DirBuilderExt;
        builder.mode(0o755);
    }
    builder.create(dir)
}

/// The test hook of the module docs: at `point`, if
/// `SWARMCAST_TEST_PAUSE_AT` names it, prints `paused at <point>` to stderr
/// and sleeps for a minute.
pub fn test_pause(point: &str) {
    static AT: OnceLock<Option<String>> = OnceLock::new();
    if AT.get_or_init(|| std::env::var("SWARMCAST_TEST_PAUSE_AT").ok()).as_deref() == Some(point) {
        eprintln!("paused at {point}");
        std::thread::sleep(Duration::from_secs(60));
    }
}

/// Outputs are for people and other programs to open: not owner-only like
/// a temporary file's default.
fn readable_by_all(mode: u32) -> std::fs::Permissions {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::Permissions::from_mode(mode)
    }
    #[cfg(not(unix))]
    {
        let _ = mode;
        std::fs::metadata(".").map(|m| m.permissions()).expect("current folder is readable")
    }
}

fn is_empty_dir(dir: &Path) -> Result<bool> {
    Ok(std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?.next().is_none())
}
