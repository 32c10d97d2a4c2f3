//! Whole buildings in shards: a run split into shards that a cluster
//! scheduler runs (Slurm job arrays, Kubernetes Indexed Jobs), and the
//! shards' folders merged into the folder one run would have written.
//! swarmcast schedules nothing itself.
//!
//! - [`ShardSpec`]: shard `I/N` (0-based, as array task ids and completion
//!   indices count), from `--shard` or the scheduler's environment;
//! - [`element_cost`] and [`assign`]: a stable assignment of elements to
//!   shards, balanced by each element's estimated cost (voxels × variants
//!   for the agents, modules for the cut and the prints), not by count;
//! - [`ShardManifest`] (`shard.json` in a shard's folder): the input's
//!   SHA-256, the configuration, the version, which shard, and every one of
//!   its elements' rows or failures;
//! - [`crate::app::merge`]: every shard's folder → the run folder.
//!
//! Invariants: the assignment depends only on the model and the
//! configuration (never on threads or the machine); the merge of all N
//! shards of one input, configuration and version is byte-identical to the
//! unsharded run, and a merge of anything else is refused, naming why.

use crate::app::config::Config;
use crate::app::pipeline::{ElementFailure, ElementRow, InputFile};
use crate::stages::classify::{Class, ElementClass};
use serde::{Deserialize, Serialize};

/// Shard `index` of `count` (0-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ShardSpec {
    /// This shard, 0 … count − 1.
    pub index: usize,
    /// Shards in all.
    pub count: usize,
}

impl ShardSpec {
    /// `I/N`, 0 ≤ I < N.
    pub fn parse(text: &str) -> std::result::Result<ShardSpec, String> {
        let bad = || format!("`{text}`: expected I/N with 0 <= I < N, for example 0/4 (shards count from 0)");
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let (index, count) = (i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
        ShardSpec::new(index, count).ok_or_else(bad)
    }

    /// Shard `index` of `count`, if that is one.
    pub fn new(index: usize, count: usize) -> Option<ShardSpec> {
        (count > 0 && index < count).then_some(ShardSpec { index, count })
    }

    /// The shard a scheduler started this process as: Slurm's
    /// `SLURM_ARRAY_TASK_ID` − `SLURM_ARRAY_TASK_MIN` of
    /// `SLURM_ARRAY_TASK_COUNT`, or Kubernetes' `JOB_COMPLETION_INDEX` of
    /// `count` (an Indexed Job does not tell its completions); `None`
    /// outside an array job. An error names the variable that does not fit.
    pub fn from_env(
        var: impl Fn(&str) -> Option<String>,
        count: Option<usize>,
    ) -> std::result::Result<Option<ShardSpec>, String> {
        let number = |name: &str| -> std::result::Result<Option<usize>, String> {
            match var(name) {
                None => Ok(None),
                Some(v) => v.trim().parse().map(Some).map_err(|_| format!("{name}={v} is not a whole number")),
            }
        };
        if let Some(task) = number("SLURM_ARRAY_TASK_ID")? {
            let min = number("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let n = match count {
                Some(n) => n,
                None => number("SLURM_ARRAY_TASK_COUNT")?
                    .ok_or("SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not: give --shards N")?,
            };
            let index =
                task.checked_sub(min).ok_or(format!("SLURM_ARRAY_TASK_ID={task} is below its minimum {min}"))?;
            return ShardSpec::new(index, n).map(Some).ok_or(format!(
                "array task {index} (SLURM_ARRAY_TASK_ID − SLURM_ARRAY_TASK_MIN) is not below {n} shards"
            ));
        }
        if let Some(index) = number("JOB_COMPLETION_INDEX")? {
            let n = count.ok_or("JOB_COMPLETION_INDEX is set: give the number of shards with --shards N")?;
            return ShardSpec::new(index, n)
                .map(Some)
                .ok_or(format!("JOB_COMPLETION_INDEX={index} is not below {n} shards"));
        }
        Ok(None)
    }
}

/// Estimated cost of one element, in seconds of one core of the machine
/// the weights were measured on (2 cores, 24 GiB): the agents'
/// work grows with voxels × variants, the cut and the print model with the
/// modules; a standard element's plane division with its pieces. Modules
/// are estimated from the element's box and mass against the limits.
pub fn element_cost(volume_m3: f64, class: &ElementClass, config: &Config) -> f64 {
    let limits = &config.agents.limits;
    let by_size: f64 =
        class.oriented_box.extents.to_array().iter().map(|e| (e / limits.max_dimension_m).ceil().max(1.0)).product();
    let by_mass = (volume_m3 * config.agents.density_kg_m3 / limits.max_mass_kg).ceil();
    let modules = by_size.max(by_mass).max(1.0);
    if class.class == Class::Standard {
        return STANDARD_S + PIECE_S * modules;
    }
    let voxel = config.voxel.voxel_size;
    let voxels = volume_m3 / (voxel * voxel * voxel);
    let variants = config.modularize.variants.max(1) as f64;
    PRINTED_S + AGENT_S_PER_VOXEL_VARIANT * voxels * variants + MODULE_S * modules
}

/// See [`element_cost`]: fitted to single-thread element times of a
/// generated 200-element building at the default configuration
/// (`scripts/building-sweep`; the print model of branching and curved
/// elements costs several times these per module, so single shards can
/// still run long).
const STANDARD_S: f64 = 0.2;
const PIECE_S: f64 = 0.01;
const PRINTED_S: f64 = 1.0;
const AGENT_S_PER_VOXEL_VARIANT: f64 = 1.0e-4;
const MODULE_S: f64 = 6.0;

/// The shard of every element: longest estimated cost first, each onto the
/// shard with the least estimated cost so far (ties: the lower element,
/// then the lower shard), so the assignment is the same on every machine.
pub fn assign(costs: &[f64], count: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..costs.len()).collect();
    order.sort_by(|&a, &b| costs[b].total_cmp(&costs[a]).then(a.cmp(&b)));
    let mut load = vec![0.0f64; count.max(1)];
    let mut shard = vec![0; costs.len()];
    for e in order {
        let (least, _) =
            load.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1).then(a.0.cmp(&b.0))).expect("one shard at least");
        shard[e] = least;
        load[least] += costs[e];
    }
    shard
}

/// `shard.json`: what a shard ran and how each of its elements ended.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ShardManifest {
    /// swarmcast's version.
    pub swarmcast_version: String,
    /// The input (its SHA-256 identifies it).
    pub input: InputFile,
    /// The classifier (`shipped` or its file).
    pub classifier: String,
    /// SHA-256 of the configuration's `swarmcast.toml`.
    pub config_sha256: String,
    /// The configuration.
    pub config: Config,
    /// Which shard.
    pub shard: ShardSpec,
    /// Every element of the model, in model order: its folder and shard.
    pub elements: Vec<PlannedElement>,
    /// Elements that failed before the shards part (reading, classifying):
    /// every shard has them all.
    pub model_failures: Vec<ElementFailure>,
    /// This shard's elements, in model order: index into `elements` and
    /// the row or failure.
    pub outcomes: Vec<(usize, ElementRecord)>,
}

/// An element's outcome as a run keeps it for resuming and a shard for
/// the merge.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ElementRecord {
    /// [`crate::app::model::element_key`] of the element it is the outcome of.
    pub key: String,
    /// Its row, or why it failed.
    pub outcome: std::result::Result<ElementRow, ElementFailure>,
}

/// One element of the model as the shards share it out.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannedElement {
    /// Element name.
    pub name: String,
    /// Its folder under `elements/`.
    pub folder: String,
    /// Estimated cost, s ([`element_cost`]).
    pub cost_s: f64,
    /// Its shard.
    pub shard: usize,
}

/// SHA-256 of bytes, hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::{Digest, Sha256};
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_specs_parse_and_come_from_either_scheduler() {
        assert_eq!(ShardSpec::parse("2/4"), Ok(ShardSpec { index: 2, count: 4 }));
        assert!(ShardSpec::parse("4/4").is_err() && ShardSpec::parse("1").is_err() && ShardSpec::parse("0/0").is_err());
        let env = |pairs: &'static [(&'static str, &'static str)]| {
            move |k: &str| pairs.iter().find(|(n, _)| *n == k).map(|(_, v)| v.to_string())
        };
        let slurm =
            env(&[("SLURM_ARRAY_TASK_ID", "5"), ("SLURM_ARRAY_TASK_MIN", "4"), ("SLURM_ARRAY_TASK_COUNT", "3")]);
        assert_eq!(ShardSpec::from_env(slurm, None), Ok(Some(ShardSpec { index: 1, count: 3 })));
        assert_eq!(
            ShardSpec::from_env(env(&[("JOB_COMPLETION_INDEX", "3")]), Some(4)),
            Ok(Some(ShardSpec { index: 3, count: 4 }))
        );
        assert!(ShardSpec::from_env(env(&[("JOB_COMPLETION_INDEX", "3")]), None).is_err());
        assert!(ShardSpec::from_env(env(&[("JOB_COMPLETION_INDEX", "4")]), Some(4)).is_err());
        assert_eq!(ShardSpec::from_env(env(&[]), Some(4)), Ok(None));
    }

    #[test]
    fn assignment_balances_by_cost_and_is_stable() {
        let costs = [10.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 9.0];
        let shards = assign(&costs, 2);
        let load = |s| costs.iter().zip(&shards).filter(|(_, &k)| k == s).map(|(c, _)| c).sum::<f64>();
        assert_eq!((load(0), load(1)), (15.0, 14.0));
        assert_eq!(shards, assign(&costs, 2));
        // By count the first shard would hold both heavy elements' halves' worth.
        assert_ne!(shards[0], shards[11]);
    }
}
