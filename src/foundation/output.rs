//! Writing outputs so that a failure leaves nothing half-written.
//!
//! Files are written to a temporary file in the destination folder and
//! renamed into place. A command's output folder is assembled in a hidden
//! staging folder beside it and renamed into place on [`OutputDir::commit`];
//! dropping an uncommitted [`OutputDir`] removes the staging folder.
//! An existing folder is only replaced if swarmcast made it (it holds
//! [`OutputDir::MARKER`]), so nothing a user put there is lost.

use crate::foundation::error::{Error, OutputProblem, Result};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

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
    staging: tempfile::TempDir,
    target: PathBuf,
}

impl OutputDir {
    /// The file that marks a folder as swarmcast's own output.
    pub const MARKER: &'static str = ".swarmcast-output";

    /// Starts assembling the folder `target`. Fails if `target` exists and is
    /// not an earlier swarmcast output folder (or an empty folder).
    pub fn create(target: &Path) -> Result<OutputDir> {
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
        let parent = parent_of(target);
        std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
        let staging = tempfile::Builder::new()
            .prefix(".swarmcast-staging-")
            .permissions(readable_by_all(0o755))
            .tempdir_in(parent)
            .map_err(|e| Error::io(parent, e))?;
        Ok(OutputDir { staging, target: target.to_path_buf() })
    }

    /// Where a file of the folder goes while it is assembled.
    pub fn path(&self, relative: impl AsRef<Path>) -> PathBuf {
        self.staging.path().join(relative)
    }

    /// The staging folder itself.
    pub fn staging(&self) -> &Path {
        self.staging.path()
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
    pub fn commit(self) -> Result<PathBuf> {
        let marker = self.path(Self::MARKER);
        std::fs::write(&marker, b"written by swarmcast; this folder is replaced by the next run\n")
            .map_err(|e| Error::io(&marker, e))?;
        let target = self.target.clone();
        if target.exists() {
            let old = tempfile::Builder::new()
                .prefix(".swarmcast-old-")
                .tempdir_in(parent_of(&target))
                .map_err(|e| Error::io(&target, e))?;
            let previous = old.path().join("out");
            std::fs::rename(&target, &previous).map_err(|e| Error::io(&target, e))?;
            if let Err(e) = std::fs::rename(self.staging.path(), &target) {
                // Put the earlier output back rather than leave nothing.
                let _ = std::fs::rename(&previous, &target);
                return Err(Error::io(&target, e));
            }
            let _ = self.staging.keep();
            // `old` (holding the earlier output) is removed on drop; a failure
            // there leaves a hidden folder but the new output is in place.
            drop(old);
        } else {
            std::fs::rename(self.staging.path(), &target).map_err(|e| Error::io(&target, e))?;
            let _ = self.staging.keep();
        }
        Ok(target)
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
