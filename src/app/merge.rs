//! `swarmcast merge`: the folders of every shard of one run into the
//! folder the unsharded run writes ([`crate::app::shards`] for how a run
//! is split).
//!
//! **Input → output:** shard folders (each with `shard.json`) → the run
//! folder: the classification from one shard, each element's folder from
//! its own shard, and the model's files by [`finish_run`], the code `run`
//! writes them with.
//!
//! Invariant: merged all N shards of one input, configuration and version
//! give the unsharded run's bytes; anything else is refused before
//! anything is written, naming the folder and what differs.

use crate::app::layout;
use crate::app::model::{finish_run, ModelRun};
use crate::app::shards::{sha256_hex, ElementRecord, ShardManifest};
use crate::foundation::error::{Error, Result};
use crate::foundation::output::OutputDir;
use std::path::{Path, PathBuf};

fn refused(detail: String) -> Error {
    Error::Merge { detail }
}

/// Reads `shard.json` of a shard folder.
pub fn read_manifest(dir: &Path) -> Result<ShardManifest> {
    let path = dir.join(layout::SHARD_MANIFEST);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(refused(format!(
                "{} is not a shard folder (no {}): run it with `swarmcast run --shard I/N`",
                dir.display(),
                layout::SHARD_MANIFEST
            )))
        }
        Err(e) => return Err(Error::io(&path, e)),
    };
    serde_json::from_str(&text).map_err(|e| refused(format!("{}: not a shard manifest: {e}", path.display())))
}

/// Every shard's folder (`shards`, one per shard, any order) into the run
/// folder `out`, as the unsharded run writes it. Refused, naming the
/// folder and what differs, unless every shard ran the same input, the
/// same configuration and the same version, and each of the N shards is
/// there exactly once.
pub fn merge_shards(shards: &[PathBuf], out: &Path) -> Result<ModelRun> {
    let manifests: Vec<ShardManifest> = shards.iter().map(|d| read_manifest(d)).collect::<Result<_>>()?;
    let (Some(first), Some(first_dir)) = (manifests.first(), shards.first()) else {
        return Err(refused("no shard folders given".into()));
    };
    let count = first.shard.count;
    let mut by_index: Vec<Option<usize>> = vec![None; count];
    for (m, dir) in manifests.iter().zip(shards) {
        let differs = |what: &str, a: &str, b: &str| {
            refused(format!(
                "{} and {} ran {what}: {a} against {b}; merge shards of one run only",
                first_dir.display(),
                dir.display()
            ))
        };
        if m.input.sha256 != first.input.sha256 {
            return Err(differs("different inputs (SHA-256)", &first.input.sha256, &m.input.sha256));
        }
        if m.config_sha256 != first.config_sha256 {
            return Err(differs(
                "different configurations (SHA-256 of swarmcast.toml)",
                &first.config_sha256,
                &m.config_sha256,
            ));
        }
        if m.swarmcast_version != first.swarmcast_version {
            return Err(differs("different swarmcast versions", &first.swarmcast_version, &m.swarmcast_version));
        }
        if m.shard.count != count {
            return Err(differs("different shard counts", &count.to_string(), &m.shard.count.to_string()));
        }
        if m.shard.index >= count {
            return Err(refused(format!(
                "{}: shard {}/{count} is not a shard of {count}",
                dir.display(),
                m.shard.index
            )));
        }
        if m.elements != first.elements || m.model_failures != first.model_failures || m.input != first.input {
            return Err(differs("different element lists", "one", "another"));
        }
        if by_index[m.shard.index].replace(m.shard.index).is_some() {
            return Err(refused(format!(
                "shard {}/{count} is given twice (again in {})",
                m.shard.index,
                dir.display()
            )));
        }
    }
    let missing: Vec<String> =
        by_index.iter().enumerate().filter(|(_, s)| s.is_none()).map(|(i, _)| format!("{i}/{count}")).collect();
    if !missing.is_empty() {
        return Err(refused(format!(
            "shard{} {} missing (given: {}); every shard 0 … {} of {count} is needed",
            if missing.len() > 1 { "s" } else { "" },
            missing.join(", "),
            manifests.iter().map(|m| m.shard.index.to_string()).collect::<Vec<_>>().join(", "),
            count - 1
        )));
    }
    // Each element once, from its own shard.
    let mut outcomes: Vec<Option<(&ElementRecord, &Path)>> = vec![None; first.elements.len()];
    for (m, dir) in manifests.iter().zip(shards) {
        for (i, record) in &m.outcomes {
            let planned = first.elements.get(*i).filter(|p| p.shard == m.shard.index);
            if planned.is_none() || outcomes[*i].is_some() {
                return Err(refused(format!("{}: element {i} is not this shard's to report", dir.display())));
            }
            outcomes[*i] = Some((record, dir));
        }
    }
    if let Some(i) = outcomes.iter().position(Option::is_none) {
        let p = &first.elements[i];
        return Err(refused(format!(
            "shard {}/{count} has no outcome for element `{}`: it did not finish",
            p.shard, p.name
        )));
    }

    let config_text = first.config.to_toml_text()?;
    if sha256_hex(config_text.as_bytes()) != first.config_sha256 {
        return Err(refused(format!(
            "{}: its configuration does not read back as written (version {})",
            first_dir.display(),
            first.swarmcast_version
        )));
    }
    let dir = OutputDir::create(out)?;
    for name in layout::CLASSIFICATION_FILES {
        copy_file(&first_dir.join(name), &dir.path(name))?;
    }
    let mut rows = Vec::new();
    let mut failed = first.model_failures.clone();
    for (record, shard_dir) in outcomes.into_iter().flatten() {
        match &record.outcome {
            Ok(row) => {
                // Relative to the run folder: `elements/<name>`.
                copy_tree(&shard_dir.join(&row.folder), &dir.path(&row.folder))?;
                rows.push(row.clone());
            }
            Err(f) => failed.push(f.clone()),
        }
    }
    finish_run(dir, first.input.clone(), first.classifier.clone(), &first.config, rows, failed, None, Vec::new())
}

fn copy_file(from: &Path, to: &Path) -> Result<()> {
    std::fs::copy(from, to).map(|_| ()).map_err(|e| Error::io(from, e))
}

/// Copies a folder tree (files and folders only).
fn copy_tree(from: &Path, to: &Path) -> Result<()> {
    std::fs::create_dir_all(to).map_err(|e| Error::io(to, e))?;
    let mut entries: Vec<_> = std::fs::read_dir(from)
        .map_err(|e| Error::io(from, e))?
        .collect::<std::io::Result<_>>()
        .map_err(|e| Error::io(from, e))?;
    entries.sort_by_key(|e| e.file_name());
    for entry in entries {
        let (source, target) = (entry.path(), to.join(entry.file_name()));
        if entry.file_type().map_err(|e| Error::io(&source, e))?.is_dir() {
            copy_tree(&source, &target)?;
        } else {
            copy_file(&source, &target)?;
        }
    }
    Ok(())
}
