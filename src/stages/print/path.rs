//! Print path length, time and material of a formwork shell.
//!
//! Model: the shell in print orientation is sliced at the middle of every
//! layer (Manifold); every contour of a slice (outer boundaries and holes
//! alike) is printed `walls` times, so the wall path is Σ contour length ×
//! walls; no infill (the shell is as thick as its walls). Support material
//! is printed as `support_density` of its volume in lines one extrusion
//! wide and one layer high. Time is path / speed plus the cast settings'
//! allowances: a layer change per layer and a travel per contour
//! (acceleration left out); material is path × width × layer height ×
//! density.

use super::cast::CastParams;
use crate::foundation::error::Result;
use crate::foundation::solid::Solid;
use serde::{Deserialize, Serialize};

/// The printer, in one section (defaults: a large-format filament printer
/// with a 1.2 mm nozzle).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PrinterParams {
    /// Extrusion (line) width, metres.
    pub extrusion_width_m: f64,
    /// Layer height, metres.
    pub layer_height_m: f64,
    /// Perimeters printed along every contour.
    pub walls: u32,
    /// Fraction of the support volume that is printed.
    pub support_density: f64,
    /// How far support reaches beyond the outline of an overhang, metres
    /// (PrusaSlicer: a fixed 1.5 mm).
    pub support_margin_m: f64,
    /// Print speed, m/s.
    pub speed_m_s: f64,
    /// Density of the printed material, kg/m³ (PLA: 1240).
    pub material_density_kg_m3: f64,
}

impl Default for PrinterParams {
    fn default() -> Self {
        PrinterParams {
            extrusion_width_m: 0.0015,
            layer_height_m: 0.0006,
            walls: 1,
            support_density: 0.15,
            support_margin_m: 0.0015,
            speed_m_s: 0.05,
            material_density_kg_m3: 1240.0,
        }
    }
}

/// What printing a shell takes.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct PrintPath {
    /// Layers sliced.
    pub layers: usize,
    /// Σ over layers of the contour lengths, metres.
    pub contour_length_m: f64,
    /// Contours over all layers.
    pub contours: usize,
    /// Wall path: contour length × walls, metres.
    pub wall_path_m: f64,
    /// Support path, metres.
    pub support_path_m: f64,
    /// Wall and support path, metres.
    pub print_path_m: f64,
    /// Print time with the allowances, hours.
    pub print_time_h: f64,
    /// Material, kg.
    pub material_kg: f64,
}

/// Slices `shell` (print coordinates, on the plate at z = 0) and adds the
/// support material for `support_volume_m3`.
pub fn print_path(
    shell: &Solid,
    support_volume_m3: f64,
    params: &PrinterParams,
    allowances: &CastParams,
) -> Result<PrintPath> {
    let mesh = shell.to_mesh()?;
    let Some(b) = mesh.bounds() else { return Ok(PrintPath::default()) };
    let lh = params.layer_height_m;
    let layers = ((b.max.z - b.min.z) / lh).ceil().max(0.0) as usize;
    let (mut contour, mut contours) = (0.0, 0);
    for i in 0..layers {
        let z = b.min.z + (i as f64 + 0.5) * lh;
        for ring in shell.slice(z)? {
            contour += (0..ring.len()).map(|k| ring[k].distance(ring[(k + 1) % ring.len()])).sum::<f64>();
            contours += 1;
        }
    }
    let wall = contour * params.walls as f64;
    let support = support_volume_m3 * params.support_density / (params.extrusion_width_m * lh);
    let total = wall + support;
    Ok(PrintPath {
        layers,
        contour_length_m: contour,
        contours,
        wall_path_m: wall,
        support_path_m: support,
        print_path_m: total,
        print_time_h: (total / params.speed_m_s
            + layers as f64 * allowances.layer_change_s
            + contours as f64 * allowances.travel_per_contour_s)
            / 3600.0,
        material_kg: total * params.extrusion_width_m * lh * params.material_density_kg_m3,
    })
}
