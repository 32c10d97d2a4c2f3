//! Printer profiles: the printer settings, the formwork wall they can print
//! and the module size their build volume holds, by name.
//!
//! A profile is a set of defaults between the pipeline's own and the
//! user's: `[print.printer] profile = "large-format-pellet"` (or
//! `--printer`) sets the keys below, and every key the file or the command
//! line gives still wins ([`crate::app::config::Config::load`]).
//!
//! The formwork wall is the print model's 3 mm default, or two contours'
//! perimeters where those are thicker (the path model prints every contour
//! of a slice `walls` times and leaves the wall between them empty), and
//! the module limit is the build volume's
//! smallest side less two walls, so a module's formwork fits the printer
//! whichever way the orientation search turns it.

use super::path::PrinterParams;
use serde::{Deserialize, Serialize};

/// A printer, by kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum PrinterProfile {
    /// A desktop FDM printer of the Original Prusa i3 MK3S+ class: 0.4 mm
    /// nozzle, PrusaSlicer's 0.20 mm profile's 0.45 mm lines, 2
    /// perimeters, its 45 mm/s perimeter speed, PLA, 250 × 210 × 210 mm.
    /// For scale models and for checking the print model in a slicer.
    DesktopFdm,
    /// A large-format filament printer of the BigRep ONE class (1005 mm
    /// cube build volume): a 1.2 mm nozzle laying 1.5 mm lines in 0.6 mm
    /// layers at 50 mm/s, PLA. The print model's own defaults.
    LargeFormatFilament,
    /// A large-format pellet extruder on a gantry (the class precast
    /// plants use for formwork): 6 mm beads in 3 mm layers at 120 mm/s
    /// (the 4–8 mm, 2–4 mm and 100+ mm/s such machines run), PETG
    /// (1270 kg/m³), a 2.0 × 2.0 × 1.5 m build volume.
    LargeFormatPellet,
}

impl PrinterProfile {
    /// Every profile, in a fixed order.
    pub const ALL: [PrinterProfile; 3] =
        [PrinterProfile::DesktopFdm, PrinterProfile::LargeFormatFilament, PrinterProfile::LargeFormatPellet];

    /// Its name in `swarmcast.toml` and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            PrinterProfile::DesktopFdm => "desktop-fdm",
            PrinterProfile::LargeFormatFilament => "large-format-filament",
            PrinterProfile::LargeFormatPellet => "large-format-pellet",
        }
    }

    /// The printer settings (support density and margin as the defaults').
    pub fn printer(self) -> PrinterParams {
        let (extrusion_width_m, layer_height_m, walls, speed_m_s, material_density_kg_m3) = match self {
            PrinterProfile::DesktopFdm => (0.00045, 0.0002, 2, 0.045, 1240.0),
            PrinterProfile::LargeFormatFilament => (0.0015, 0.0006, 1, 0.05, 1240.0),
            PrinterProfile::LargeFormatPellet => (0.006, 0.003, 1, 0.12, 1270.0),
        };
        PrinterParams {
            extrusion_width_m,
            layer_height_m,
            walls,
            speed_m_s,
            material_density_kg_m3,
            build_volume_m: self.build_volume_m(),
            profile: Some(self),
            ..PrinterParams::default()
        }
    }

    /// Build volume (x, y, z), metres.
    pub fn build_volume_m(self) -> [f64; 3] {
        match self {
            PrinterProfile::DesktopFdm => [0.25, 0.21, 0.21],
            PrinterProfile::LargeFormatFilament => [1.005, 1.005, 1.005],
            PrinterProfile::LargeFormatPellet => [2.0, 2.0, 1.5],
        }
    }

    /// The formwork wall it prints: the default's 3 mm, or two contours'
    /// perimeters where those are thicker, metres.
    pub fn wall_thickness_m(self) -> f64 {
        let p = self.printer();
        (2.0 * p.walls as f64 * p.extrusion_width_m).max(super::ShellParams::default().wall_thickness_m)
    }

    /// The longest module side whose formwork fits the build volume in any
    /// orientation: the smallest side less two walls, to 0.1 mm, metres.
    pub fn max_module_dimension_m(self) -> f64 {
        let smallest = self.build_volume_m().into_iter().fold(f64::INFINITY, f64::min);
        ((smallest - 2.0 * self.wall_thickness_m()) * 1e4).round() / 1e4
    }

    /// The keys it sets, as a `swarmcast.toml` table.
    pub fn table(self) -> toml::Table {
        let p = self.printer();
        let mut printer = toml::Table::new();
        printer.insert("profile".into(), self.name().into());
        printer.insert("extrusion_width_m".into(), p.extrusion_width_m.into());
        printer.insert("layer_height_m".into(), p.layer_height_m.into());
        printer.insert("walls".into(), i64::from(p.walls).into());
        printer.insert("speed_m_s".into(), p.speed_m_s.into());
        printer.insert("material_density_kg_m3".into(), p.material_density_kg_m3.into());
        let volume: toml::value::Array = p.build_volume_m.iter().map(|&v| toml::Value::from(v)).collect();
        printer.insert("build_volume_m".into(), volume.into());
        let mut shell = toml::Table::new();
        shell.insert("wall_thickness_m".into(), self.wall_thickness_m().into());
        let mut print = toml::Table::new();
        print.insert("printer".into(), printer.into());
        print.insert("shell".into(), shell.into());
        let mut limits = toml::Table::new();
        limits.insert("max_dimension_m".into(), self.max_module_dimension_m().into());
        let mut agents = toml::Table::new();
        agents.insert("limits".into(), limits.into());
        let mut table = toml::Table::new();
        table.insert("print".into(), print.into());
        table.insert("agents".into(), agents.into());
        table
    }
}

impl std::str::FromStr for PrinterProfile {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        PrinterProfile::ALL.into_iter().find(|p| p.name() == s).ok_or_else(|| {
            let names: Vec<&str> = PrinterProfile::ALL.iter().map(|p| p.name()).collect();
            format!("unknown printer profile `{s}`; the profiles are {}", names.join(", "))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_walls_fit_the_beads() {
        for p in PrinterProfile::ALL {
            assert_eq!(p.name().parse::<PrinterProfile>(), Ok(p));
            let printer = p.printer();
            assert!(printer.layer_height_m < printer.extrusion_width_m, "{}: layers thinner than the line", p.name());
            assert!(p.max_module_dimension_m() > 0.0 && p.max_module_dimension_m() < p.build_volume_m()[2] + 1e-12);
        }
        assert!("pellet".parse::<PrinterProfile>().unwrap_err().contains("large-format-pellet"));
        assert_eq!(PrinterProfile::LargeFormatPellet.wall_thickness_m(), 0.012);
        assert_eq!(PrinterProfile::DesktopFdm.wall_thickness_m(), 0.003);
        // The print model's defaults are the large-format filament printer's.
        assert_eq!(
            PrinterProfile::LargeFormatFilament.printer(),
            PrinterParams { profile: Some(PrinterProfile::LargeFormatFilament), ..PrinterParams::default() }
        );
    }
}
