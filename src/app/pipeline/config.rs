//! `swarmcast.toml`: every parameter of the pipeline, with its default.
//! Each stage's table is that stage's own parameter type, so a table means
//! the same in `swarmcast run` as in the stage's own command.

use crate::stages::agents::AgentParams;
use crate::stages::classify::FeatureParams;
use crate::stages::cut::CutParams;
use crate::stages::fem::{FemParams, Support};
use crate::stages::print::PrintParams;
use crate::stages::voxel::VoxelParams;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// The whole pipeline's configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Seed of every random choice (agent starts; variant v uses seed + v).
    pub seed: u64,
    /// Classification.
    pub classify: ClassifyConfig,
    /// Voxelization of printed-formwork elements.
    pub voxel: VoxelParams,
    /// The deflection field the agents and the report use.
    pub deflection: DeflectionConfig,
    /// How many modules, variants, and the standard elements' division.
    pub modularize: ModularizeConfig,
    /// The agents (limits, steering, rest test). Its `seed` is replaced by
    /// the top-level `seed`.
    pub agents: AgentParams,
    /// Cutting clusters into exact modules.
    pub cut: CutParams,
    /// The print model of every module's formwork.
    pub print: PrintParams,
}

impl Default for Config {
    fn default() -> Self {
        let mut print = PrintParams::default();
        // Building-scale modules: a 3 mm offset voxel (the wall itself) and
        // merged flat polygons keep the formwork at a few hundred thousand
        // triangles for a 1.5 m module, against millions at the finer
        // default of `swarmcast print` (figures in the README).
        print.shell.voxel_fraction = 1.0;
        print.shell.adaptivity = 0.2;
        Config {
            seed: 1,
            classify: ClassifyConfig::default(),
            voxel: VoxelParams::default(),
            deflection: DeflectionConfig::default(),
            modularize: ModularizeConfig::default(),
            agents: AgentParams::default(),
            cut: CutParams::default(),
            print,
        }
    }
}

/// Classification settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ClassifyConfig {
    /// A classifier written by `swarmcast train`; absent: the shipped one.
    pub classifier: Option<PathBuf>,
    /// Feature extraction.
    pub features: FeatureParams,
}

/// Where deflection values come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum DeflectionSource {
    /// The built-in voxel finite-element analysis with `[deflection.analysis]`.
    #[default]
    Builtin,
    /// No deflection: the agents steer by print path alone.
    None,
}

/// An external analysis result for one element.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImportedField {
    /// PLY with a per-vertex scalar, or CSV of x,y,z,value (metres);
    /// relative paths are taken from the config file's folder.
    pub file: PathBuf,
    /// The PLY vertex property that holds the result.
    pub property: Option<String>,
}

/// The deflection stage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DeflectionConfig {
    /// `builtin` or `none` for elements without an imported result.
    pub source: DeflectionSource,
    /// The built-in analysis (as `swarmcast analyse`'s `[analysis]`).
    pub analysis: FemParams,
    /// Imported results by element name; they win over `source`.
    pub imported: BTreeMap<String, ImportedField>,
}

impl Default for DeflectionConfig {
    fn default() -> Self {
        // An element in the model stands on its lowest points.
        let analysis =
            FemParams { supports: vec!["z-".parse::<Support>().expect("a valid side")], ..FemParams::default() };
        DeflectionConfig { source: DeflectionSource::Builtin, analysis, imported: BTreeMap::new() }
    }
}

/// A module count: a number, or `"auto"` (from the element's size and
/// mass and the limits).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ModuleCount {
    /// Exactly this many.
    Count(usize),
    /// Chosen per element.
    Word(Auto),
}

/// The word `auto`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Auto {
    /// `auto`.
    Auto,
}

/// Module counts and variants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModularizeConfig {
    /// Modules per printed element.
    pub modules: ModuleCount,
    /// Seeded agent variants per printed element, run in parallel; the best is cut.
    pub variants: usize,
}

impl Default for ModularizeConfig {
    fn default() -> Self {
        ModularizeConfig { modules: ModuleCount::Word(Auto::Auto), variants: 4 }
    }
}

impl Config {
    /// Reads a `swarmcast.toml`: every key it gives replaces the default's,
    /// every key it leaves out keeps the pipeline's default, at any depth
    /// (serde's own defaults would refill a partly given table from the
    /// stage's defaults instead). Unknown keys are errors.
    pub fn from_toml(text: &str) -> std::result::Result<Config, String> {
        let given: toml::Table = toml::from_str(text).map_err(|e| e.to_string())?;
        let mut merged = toml::Table::try_from(Config::default()).map_err(|e| e.to_string())?;
        merge(&mut merged, given);
        toml::Value::Table(merged).try_into().map_err(|e: toml::de::Error| e.to_string())
    }

    /// Checks the values a TOML file can get wrong but serde cannot see.
    pub fn validate(&self) -> std::result::Result<(), String> {
        let l = &self.agents.limits;
        if !(l.max_dimension_m > 0.0 && l.max_mass_kg > 0.0 && l.min_mass_kg >= 0.0 && l.min_mass_kg < l.max_mass_kg) {
            return Err("agents.limits: max_dimension_m and max_mass_kg must be positive, min_mass_kg between 0 and max_mass_kg".into());
        }
        if !(self.voxel.voxel_size > 0.0 && self.voxel.voxel_size.is_finite()) {
            return Err("voxel.voxel_size must be a positive length in metres".into());
        }
        if self.modularize.variants == 0 {
            return Err("modularize.variants must be at least 1".into());
        }
        if self.modularize.modules == ModuleCount::Count(0) {
            return Err("modularize.modules must be at least 1 or \"auto\"".into());
        }
        if !(1..=16).contains(&self.cut.refine) {
            return Err("cut.refine must be between 1 and 16".into());
        }
        if self.agents.density_kg_m3.is_nan() || self.agents.density_kg_m3 <= 0.0 {
            return Err("agents.density_kg_m3 must be positive".into());
        }
        Ok(())
    }
}

/// `over`'s keys into `base`, tables merged key by key.
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (key, value) in over {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}
