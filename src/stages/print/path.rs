//! Print path length, time and material of a formwork shell.
//!
//! Model: the shell in print orientation is sliced at the middle of every
//! layer (Manifold); every contour of a slice (outer boundaries and holes
//! alike) is printed `walls` times, so the wall path is Σ contour length ×
//! walls; no infill (the shell is as thick as its walls). Support is
//! printed in the same layers: in each, `support_density` of the area of
//! the support columns standing there, in lines one extrusion wide (over
//! all layers, the support volume × density / (width × layer)). Time is
//! path / speed plus the cast settings' allowances: a layer change per
//! layer and a travel per contour (acceleration left out); material is
//! path × width × layer height × density.

use super::cast::CastParams;
use super::support::SupportColumn;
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
    /// Build volume (bed x, bed y, height), metres: the build plates'
    /// size (a large-format filament printer's 1005 mm cube).
    pub build_volume_m: [f64; 3],
    /// The printer profile these settings started from, if any: it sets
    /// the keys above that the configuration leaves out, the formwork
    /// wall and the module size limit ([`super::PrinterProfile`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub profile: Option<super::PrinterProfile>,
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
            build_volume_m: [1.005; 3],
            profile: None,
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

/// One layer of a shell's print.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct LayerPath {
    /// Height of the slice (the layer's middle), metres.
    pub z_m: f64,
    /// Σ of the contour lengths, metres.
    pub contour_length_m: f64,
    /// Contours.
    pub contours: usize,
    /// Support path, metres.
    pub support_m: f64,
}

/// `shell` (print coordinates, on the plate at z = 0) sliced at the middle
/// of every layer, bottom up, with the support of `columns` (heights above
/// the plate) in each: the columns whose span holds the layer's middle.
pub fn layer_paths(shell: &Solid, columns: &[SupportColumn], params: &PrinterParams) -> Result<Vec<LayerPath>> {
    let mesh = shell.to_mesh()?;
    let Some(b) = mesh.bounds() else { return Ok(Vec::new()) };
    let lh = params.layer_height_m;
    let layers = ((b.max.z - b.min.z) / lh).ceil().max(0.0) as usize;
    // Each column's area enters at its first layer and leaves after its
    // last: a running sum gives every layer's.
    let mut change = vec![0.0; layers + 1];
    for c in columns {
        let from = (c.bottom_m / lh - 0.5).ceil().max(0.0) as usize;
        let to = ((c.top_m / lh + 0.5).floor().max(0.0) as usize).min(layers);
        if from < to {
            change[from] += c.area_m2;
            change[to] -= c.area_m2;
        }
    }
    let per_area = params.support_density / params.extrusion_width_m;
    let support: Vec<f64> = change[..layers]
        .iter()
        .scan(0.0, |area, d| {
            *area += d;
            Some(area.max(0.0) * per_area)
        })
        .collect();
    support
        .into_iter()
        .enumerate()
        .map(|(i, support_m)| {
            let z_m = b.min.z + (i as f64 + 0.5) * lh;
            let rings = shell.slice(z_m)?;
            let contour_length_m = rings
                .iter()
                .map(|ring| (0..ring.len()).map(|k| ring[k].distance(ring[(k + 1) % ring.len()])).sum::<f64>())
                .sum();
            Ok(LayerPath { z_m, contour_length_m, contours: rings.len(), support_m })
        })
        .collect()
}

/// Slices `shell` (print coordinates, on the plate at z = 0) and adds the
/// support of `columns` ([`layer_paths`]).
pub fn print_path(
    shell: &Solid,
    columns: &[SupportColumn],
    params: &PrinterParams,
    allowances: &CastParams,
) -> Result<PrintPath> {
    let slices = layer_paths(shell, columns, params)?;
    let layers = slices.len();
    let contour: f64 = slices.iter().map(|l| l.contour_length_m).sum();
    let contours: usize = slices.iter().map(|l| l.contours).sum();
    let wall = contour * params.walls as f64;
    let support: f64 = slices.iter().map(|l| l.support_m).sum();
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
        material_kg: total * params.extrusion_width_m * params.layer_height_m * params.material_density_kg_m3,
    })
}
