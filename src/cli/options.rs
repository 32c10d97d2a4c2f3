//! Options shared by the commands. Every option that sets a parameter is a
//! key of `swarmcast.toml` ([`Override`]): the file is read first, the
//! options override its keys, and `--print-config` prints the result.

use anyhow::Result;
use clap::{Args, ValueEnum};
use std::path::{Path, PathBuf};
use swarmcast::app::config::{Config, Override};
use swarmcast::foundation::mesh::io::Unit;
use swarmcast::stages::cut::Interface;
use swarmcast::stages::fem::{Load, Support};

/// The configuration of any command.
#[derive(Args)]
pub(crate) struct ConfigArgs {
    /// swarmcast.toml with any of the tables of `swarmcast config
    /// --print-defaults`; missing keys keep their defaults.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Sets one key of swarmcast.toml over the file, for example
    /// `--set voxel.voxel_size=0.04` (the value in TOML syntax); repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Print the complete configuration this command would run with (the
    /// file, the options), and exit.
    #[arg(long)]
    pub print_config: bool,
    /// Memory one stage of one element may use, GB (default: half of the
    /// available memory) [limits.memory_gb].
    #[arg(long, value_name = "GB")]
    pub max_memory: Option<f64>,
    /// Printer profile: its line, layers, walls, speed, material, formwork
    /// wall and module size limit, under every key given
    /// [print.printer.profile].
    #[arg(long, value_enum)]
    pub printer: Option<swarmcast::stages::print::PrinterProfile>,
}

impl ConfigArgs {
    /// The file, then `options`, then `--set`; `None` once `--print-config`
    /// has printed it (the command then stops).
    pub fn load(&self, mut options: Vec<Override>) -> Result<Option<Config>> {
        set(&mut options, "limits.memory_gb", self.max_memory)?;
        set(&mut options, "print.printer.profile", self.printer)?;
        for text in &self.set {
            options.push(Override::parse(text)?);
        }
        let config = Config::load(self.config.as_deref(), &options)?;
        if self.print_config {
            print!("{}", config.to_toml_text()?);
            return Ok(None);
        }
        Ok(Some(config))
    }
}

/// `key = value` when the option was given.
pub(crate) fn set(options: &mut Vec<Override>, key: &str, value: Option<impl serde::Serialize>) -> Result<()> {
    if let Some(v) = value {
        options.push(Override::new(key, v)?);
    }
    Ok(())
}

/// A path given on the command line, absolute (relative ones are taken
/// from the working folder, not from the config file's).
pub(crate) fn absolute(path: &Path) -> PathBuf {
    std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf())
}

/// The element a single-element command works on, and where it writes.
#[derive(Args)]
pub(crate) struct ElementArgs {
    /// Building model (.obj, .stl, .ply or .ifc).
    #[arg(required_unless_present = "print_config")]
    mesh: Option<PathBuf>,
    /// Name of the element.
    #[arg(long, required_unless_present = "print_config")]
    element: Option<String>,
    /// Length unit of the model file.
    #[arg(long, value_enum, default_value_t = Unit::M)]
    pub unit: Unit,
    /// Output folder (created; replaced only if swarmcast wrote it).
    #[arg(long, required_unless_present = "print_config")]
    out: Option<PathBuf>,
}

impl ElementArgs {
    /// The element's name, if given (always, unless `--print-config`).
    pub fn name(&self) -> Option<&str> {
        self.element.as_deref()
    }

    /// Model file, element and output folder (clap requires them unless
    /// `--print-config`).
    pub fn given(&self) -> (&Path, &str, &Path) {
        let missing = "clap requires it without --print-config";
        (
            self.mesh.as_deref().expect(missing),
            self.element.as_deref().expect(missing),
            self.out.as_deref().expect(missing),
        )
    }
}

/// Voxelization options (`[voxel]`).
#[derive(Args)]
pub(crate) struct VoxelArgs {
    /// Voxel size, metres [voxel.voxel_size].
    #[arg(long)]
    voxel: Option<f64>,
    /// Most voxels allowed [voxel.max_voxels].
    #[arg(long)]
    max_voxels: Option<usize>,
}

impl VoxelArgs {
    pub fn overrides(&self, options: &mut Vec<Override>) -> Result<()> {
        set(options, "voxel.voxel_size", self.voxel)?;
        set(options, "voxel.max_voxels", self.max_voxels)
    }
}

/// Interface shapes of the cut.
#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum InterfaceArg {
    /// One plane per joint.
    Planar,
    /// Voxel faces.
    Voxel,
    /// Voxel faces re-derived `--refine` times finer next to interfaces.
    Fine,
    /// Those smoothed.
    Smooth,
}

/// How the clusters are cut (`[cut]`).
#[derive(Args)]
pub(crate) struct CutArgs {
    /// Interface shape [cut.interface].
    #[arg(long, value_enum)]
    interface: Option<InterfaceArg>,
    /// Fine cells per voxel edge near interfaces (fine and smooth) [cut.refine].
    #[arg(long)]
    refine: Option<u32>,
    /// Smoothing steps (smooth) [cut.smoothing_steps].
    #[arg(long)]
    smoothing: Option<u32>,
    /// Gap between modules at each joint, metres (planar) [cut.joint_gap_m].
    #[arg(long, value_name = "METRES")]
    joint_gap: Option<f64>,
    /// Shear keys on every planar joint above [cut.keys] min_joint_area_m2
    /// [cut.keys.enabled].
    #[arg(long)]
    shear_keys: bool,
}

impl CutArgs {
    pub fn overrides(&self, options: &mut Vec<Override>) -> Result<()> {
        let interface = self.interface.map(|i| match i {
            InterfaceArg::Planar => Interface::Planar,
            InterfaceArg::Voxel => Interface::Voxel,
            InterfaceArg::Fine => Interface::Fine,
            InterfaceArg::Smooth => Interface::Smooth,
        });
        set(options, "cut.interface", interface)?;
        set(options, "cut.refine", self.refine)?;
        set(options, "cut.smoothing_steps", self.smoothing)?;
        set(options, "cut.joint_gap_m", self.joint_gap)?;
        set(options, "cut.keys.enabled", self.shear_keys.then_some(true))
    }
}

/// Where the deflection comes from (`[deflection]`).
#[derive(Args)]
pub(crate) struct DeflectionArgs {
    /// Analyse the element clamped at this side: x-, x+, y-, y+, z-, z+
    /// (repeatable; replaces [deflection.analysis] supports).
    #[arg(long = "fix")]
    fix: Vec<Support>,
    /// A load besides self-weight: point:X,Y,Z:FX,FY,FZ (N),
    /// line:X1,Y1,Z1:X2,Y2,Z2:FX,FY,FZ (N/m) or area:z+:TX,TY,TZ (N/m² on
    /// the faces facing out at that side); repeatable (replaces
    /// [deflection.analysis] loads).
    #[arg(long = "load")]
    load: Vec<Load>,
    /// Leave out the element's own weight [deflection.analysis.self_weight].
    #[arg(long)]
    no_self_weight: bool,
    /// Take the deflection from an external result: a PLY with a
    /// per-vertex scalar or a CSV of x,y,z,value, metres
    /// [deflection.imported.<element>].
    #[arg(long, conflicts_with = "fix")]
    deflection: Option<PathBuf>,
    /// The PLY vertex property that holds that result.
    #[arg(long, requires = "deflection")]
    deflection_property: Option<String>,
    /// No deflection [deflection.source = "none"].
    #[arg(long, conflicts_with_all = ["fix", "deflection"])]
    no_deflection: bool,
}

impl DeflectionArgs {
    pub fn overrides(&self, element: Option<&str>, options: &mut Vec<Override>) -> Result<()> {
        if !self.fix.is_empty() {
            options.push(Override::new("deflection.source", "builtin")?);
            options.push(Override::new("deflection.analysis.supports", &self.fix)?);
        }
        if !self.load.is_empty() {
            options.push(Override::new("deflection.analysis.loads", &self.load)?);
        }
        if self.no_self_weight {
            options.push(Override::new("deflection.analysis.self_weight", false)?);
        }
        if self.no_deflection {
            options.push(Override::new("deflection.source", "none")?);
        }
        if let (Some(file), Some(element)) = (&self.deflection, element) {
            let mut table = toml::Table::new();
            table.insert("file".into(), toml::Value::String(absolute(file).display().to_string()));
            if let Some(p) = &self.deflection_property {
                table.insert("property".into(), toml::Value::String(p.clone()));
            }
            options.push(Override::at(&["deflection", "imported", element], toml::Value::Table(table)));
        }
        Ok(())
    }
}

/// What a command that cuts modules sets: voxels, the cut and the deflection.
#[derive(Args)]
pub(crate) struct ModulesArgs {
    #[command(flatten)]
    voxel: VoxelArgs,
    #[command(flatten)]
    cut: CutArgs,
    #[command(flatten)]
    deflection: DeflectionArgs,
}

impl ModulesArgs {
    pub fn overrides(&self, element: Option<&str>, options: &mut Vec<Override>) -> Result<()> {
        self.voxel.overrides(options)?;
        self.cut.overrides(options)?;
        self.deflection.overrides(element, options)
    }
}
