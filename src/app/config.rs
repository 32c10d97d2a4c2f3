//! `swarmcast.toml`: every parameter of the pipeline, with its default.
//! Each stage's table is that stage's own parameter type. Every command
//! reads the same file (any table it holds is accepted; a command uses the
//! tables it needs), its options override keys of the file
//! ([`Override`]), and `--print-config` prints the complete result.

use crate::foundation::error::{Error, Result};
use crate::stages::agents::AgentParams;
use crate::stages::classify::FeatureParams;
use crate::stages::cut::{CutParams, Interface};
use crate::stages::fem::{FemParams, Support};
use crate::stages::print::{PrintParams, PrinterProfile};
use crate::stages::voxel::VoxelParams;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The whole pipeline's configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default = "Config::unprofiled")]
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
    /// Resource limits.
    pub limits: LimitsConfig,
}

/// Resource limits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LimitsConfig {
    /// Memory a stage of one element may use, GB, or `"auto"`: half of the
    /// memory available when the command starts. Work estimated to need
    /// more is refused before it allocates, with the figure.
    pub memory_gb: MemoryLimit,
}

impl Default for LimitsConfig {
    fn default() -> Self {
        LimitsConfig { memory_gb: MemoryLimit::Word(Auto::Auto) }
    }
}

/// A memory limit: gigabytes, or `"auto"`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum MemoryLimit {
    /// This many GB (10⁹ bytes).
    Gigabytes(f64),
    /// A share of the available memory.
    Word(Auto),
}

/// The printer a configuration that names none prints with: formwork of
/// 1–1.5 m precast modules is printed on large-format pellet machines.
pub const DEFAULT_PRINTER: PrinterProfile = PrinterProfile::LargeFormatPellet;

impl Default for Config {
    /// The defaults with [`DEFAULT_PRINTER`]'s keys.
    fn default() -> Self {
        Config::from_tables(toml::Table::new(), &[]).expect("the defaults are valid")
    }
}

impl Config {
    /// The defaults before a printer profile sets its keys.
    fn unprofiled() -> Self {
        let mut print = PrintParams::default();
        // Building-scale modules: an offset voxel as thick as the wall and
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
            limits: LimitsConfig::default(),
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

/// One setting given on the command line (or by a program) over the file:
/// a dotted key of `swarmcast.toml` and its value.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// The key's path, for example `["voxel", "voxel_size"]`.
    pub key: Vec<String>,
    /// Its value.
    pub value: toml::Value,
}

impl Override {
    /// `key = value` from a typed value; an error (from "the command line")
    /// when TOML cannot hold the value (an integer above 2⁶³ − 1, a path
    /// that is not UTF-8).
    pub fn new(key: &str, value: impl Serialize) -> Result<Override> {
        let toml = toml::Value::try_from(&value).map_err(|e| {
            let shown = serde_json::to_string(&value).map_or_else(|_| String::new(), |v| format!(" = {v}"));
            let range = if e.to_string().contains("too large") {
                format!("; its integers are at most {}", i64::MAX)
            } else {
                String::new()
            };
            let detail = format!("`{key}`{shown}: TOML cannot hold this value ({}){range}", e.to_string().trim_end());
            Error::Config { origin: "the command line".into(), detail }
        })?;
        Ok(Override { key: key.split('.').map(String::from).collect(), value: toml })
    }

    /// `key = value` with a key path whose parts may hold dots (an element
    /// name under `deflection.imported`).
    pub fn at(key: &[&str], value: toml::Value) -> Override {
        Override { key: key.iter().map(|k| k.to_string()).collect(), value }
    }

    /// From `key=value`, the value in TOML syntax (a bare word is a string).
    pub fn parse(text: &str) -> Result<Override> {
        let bad = |detail: String| Error::Config { origin: "the command line".into(), detail };
        let (key, value) = text.split_once('=').ok_or_else(|| bad(format!("`{text}`: expected KEY=VALUE")))?;
        let (key, value) = (key.trim(), value.trim());
        let parsed = toml::from_str::<toml::Table>(&format!("v = {value}"))
            .ok()
            .and_then(|mut t| t.remove("v"))
            .unwrap_or_else(|| toml::Value::String(value.into()));
        Ok(Override { key: key.split('.').map(String::from).collect(), value: parsed })
    }
}

/// The header of every `swarmcast.toml` swarmcast writes.
const HEADER: &str = "# swarmcast.toml: every parameter of `swarmcast run`, with its value.\n\
# Units are SI (metres, kilograms, seconds) unless a name says otherwise.\n\n";

impl Config {
    /// Reads a `swarmcast.toml`: every key it gives replaces the default's,
    /// every key it leaves out keeps the pipeline's default, at any depth
    /// (serde's own defaults would refill a partly given table from the
    /// stage's defaults instead). Unknown keys are errors.
    pub fn from_toml(text: &str) -> std::result::Result<Config, String> {
        let given: toml::Table = toml::from_str(text).map_err(|e| e.to_string())?;
        Config::from_tables(given, &[]).map_err(|(_, e)| e)
    }

    /// The configuration of a command: the defaults, then `file` (if any),
    /// then `overrides`, then checked. Relative paths in the file are taken
    /// from its folder and made absolute, so the written `swarmcast.toml`
    /// repeats the run from anywhere. Errors name the file (or the command
    /// line) and the key.
    pub fn load(file: Option<&Path>, overrides: &[Override]) -> Result<Config> {
        let origin = file.map_or_else(|| "the default configuration".to_string(), |p| p.display().to_string());
        let given = match file {
            Some(path) => {
                let text = std::fs::read_to_string(path).map_err(|e| Error::Io { path: path.into(), source: e })?;
                toml::from_str::<toml::Table>(&text)
                    .map_err(|e| Error::Config { origin: origin.clone(), detail: e.to_string().trim_end().into() })?
            }
            None => toml::Table::new(),
        };
        let mut config = Config::from_tables(given, overrides).map_err(|(from_cli, detail)| Error::Config {
            origin: if from_cli { "the command line".into() } else { origin.clone() },
            detail: detail.trim_end().into(),
        })?;
        config.agents.seed = config.seed;
        config.agents.print = config.print;
        let dir = file.and_then(Path::parent).unwrap_or(Path::new(""));
        if let Some(c) = &mut config.classify.classifier {
            *c = absolute(&dir.join(&*c));
        }
        for imported in config.deflection.imported.values_mut() {
            imported.file = absolute(&dir.join(&imported.file));
        }
        config.validate().map_err(|detail| Error::Config { origin, detail })?;
        Ok(config)
    }

    /// Defaults ← `given` ← `overrides`; an error says whether an override
    /// caused it.
    fn from_tables(given: toml::Table, overrides: &[Override]) -> std::result::Result<Config, (bool, String)> {
        let mut merged = toml::Table::try_from(Config::unprofiled()).expect("the defaults serialize");
        // A printer profile (the one named, else the default printer's)
        // sets its keys between the defaults and the file's: every key the
        // file or the command line gives still wins.
        let profile = overrides
            .iter()
            .rev()
            .find(|o| o.key == ["print", "printer", "profile"])
            .map(|o| (true, &o.value))
            .or_else(|| given.get("print")?.get("printer")?.get("profile").map(|v| (false, v)));
        let profile = match profile {
            Some((from_cli, value)) => {
                let name =
                    value.as_str().ok_or((from_cli, format!("print.printer.profile: expected a name, got {value}")))?;
                name.parse().map_err(|e| (from_cli, format!("print.printer.profile: {e}")))?
            }
            None => DEFAULT_PRINTER,
        };
        merge(&mut merged, profile.table());
        merge(&mut merged, given);
        let from_file: Config =
            toml::Value::Table(merged.clone()).try_into().map_err(|e: toml::de::Error| (false, e.to_string()))?;
        if overrides.is_empty() {
            return Ok(from_file);
        }
        for o in overrides {
            let Some((last, path)) = o.key.split_last() else { continue };
            let mut table = &mut merged;
            for part in path {
                let entry = table.entry(part).or_insert_with(|| toml::Value::Table(toml::Table::new()));
                table = match entry {
                    toml::Value::Table(t) => t,
                    _ => return Err((true, format!("`{}`: `{part}` is not a table", o.key.join(".")))),
                };
            }
            table.insert(last.clone(), o.value.clone());
        }
        toml::Value::Table(merged).try_into().map_err(|e: toml::de::Error| (true, e.to_string()))
    }

    /// Makes `[limits]` the process's: the memory budget every stage checks
    /// its estimate against.
    pub fn apply_limits(&self) {
        crate::foundation::memory::set_limit(match self.limits.memory_gb {
            MemoryLimit::Gigabytes(gb) => Some((gb * 1e9) as u64),
            MemoryLimit::Word(Auto::Auto) => None,
        });
    }

    /// The complete `swarmcast.toml` of this configuration, with its header;
    /// an error when TOML cannot hold a value of it (a path that is not
    /// UTF-8, a seed above 2⁶³ − 1).
    pub fn to_toml_text(&self) -> Result<String> {
        let text = toml::to_string_pretty(self).map_err(|e| Error::Config {
            origin: "the configuration".into(),
            detail: format!("cannot be written as TOML: {}", e.to_string().trim_end()),
        })?;
        Ok(format!("{HEADER}{text}"))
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
        if !(self.cut.joint_gap_m >= 0.0 && self.cut.joint_gap_m.is_finite()) {
            return Err("cut.joint_gap_m must be a length in metres, 0 or more".into());
        }
        if self.cut.joint_gap_m > 0.0 && self.cut.interface != Interface::Planar {
            return Err(
                "cut.joint_gap_m needs cut.interface = \"planar\" (a gap is set back from each joint's plane)".into()
            );
        }
        self.cut.keys.validate()?;
        if self.cut.keys.enabled && self.cut.interface != Interface::Planar {
            return Err("cut.keys needs cut.interface = \"planar\" (keys stand on a joint's plane)".into());
        }
        if self.agents.density_kg_m3.is_nan() || self.agents.density_kg_m3 <= 0.0 {
            return Err("agents.density_kg_m3 must be positive".into());
        }
        let a = &self.agents;
        if a.stall_steps == 0 || a.max_rounds == 0 {
            return Err("agents.stall_steps and agents.max_rounds must be at least 1".into());
        }
        if !(a.merge_headroom > 0.0 && a.merge_headroom <= 1.0) {
            return Err("agents.merge_headroom must be above 0 and at most 1".into());
        }
        let p = &self.print;
        if !(0.0..90.0).contains(&p.overhang_angle_deg) {
            return Err("print.overhang_angle_deg must be between 0 and 90 degrees".into());
        }
        for (v, key) in [
            (p.shell.wall_thickness_m, "print.shell.wall_thickness_m"),
            (p.printer.extrusion_width_m, "print.printer.extrusion_width_m"),
            (p.printer.layer_height_m, "print.printer.layer_height_m"),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(format!("{key} must be a positive length in metres"));
            }
        }
        if p.printer.walls == 0 {
            return Err("print.printer.walls must be at least 1".into());
        }
        if !p.printer.build_volume_m.iter().all(|v| *v > 0.0 && v.is_finite()) {
            return Err(
                "print.printer.build_volume_m must be three positive lengths in metres (bed x, bed y, height)".into()
            );
        }
        let f = &p.formwork;
        if !(0.0..90.0).contains(&f.draft_angle_deg) {
            return Err("print.formwork.draft_angle_deg must be between 0 and 90 degrees".into());
        }
        if f.max_parts == 0 || f.max_parts > 64 {
            return Err("print.formwork.max_parts must be between 1 and 64".into());
        }
        for (v, key) in [
            (f.bolt_spacing_m, "print.formwork.bolt_spacing_m"),
            (f.sample_spacing_m, "print.formwork.sample_spacing_m"),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(format!("{key} must be a positive length in metres"));
            }
        }
        for (v, key) in [
            (f.flange_width_m, "print.formwork.flange_width_m"),
            (f.flange_thickness_m, "print.formwork.flange_thickness_m"),
            (f.bolt_diameter_m, "print.formwork.bolt_diameter_m"),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(format!("{key} must be zero (none) or a positive length in metres"));
            }
        }
        if !(0.0..45.0).contains(&p.cast.max_pour_tilt_deg) {
            return Err("print.cast.max_pour_tilt_deg must be between 0 and 45 degrees".into());
        }
        for (v, key) in [
            (p.cast.min_pour_face_m2, "print.cast.min_pour_face_m2"),
            (p.cast.layer_change_s, "print.cast.layer_change_s"),
            (p.cast.travel_per_contour_s, "print.cast.travel_per_contour_s"),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(format!("{key} must be zero or positive"));
            }
        }
        if let MemoryLimit::Gigabytes(gb) = self.limits.memory_gb {
            if !(gb > 0.0 && gb.is_finite()) {
                return Err("limits.memory_gb must be a positive number of gigabytes or \"auto\"".into());
            }
        }
        Ok(())
    }
}

fn absolute(path: &Path) -> PathBuf {
    std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf())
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
