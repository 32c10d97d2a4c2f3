//! PrusaSlicer as the print model's reference: a shell STL (millimetres)
//! sliced with the print model's settings, and the extruding path of its
//! G-code by `;TYPE:` and by layer.
//!
//! Shared by the print tests and `examples/print_sweep.rs` (included there
//! by path), so both measure the slicer the same way.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::Path;
use swarmcast::stages::print::PrinterParams;

/// What PrusaSlicer extrudes for one layer, metres.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SlicedLayer {
    /// Top of the layer, millimetres (the G-code's `;Z:`).
    pub z_mm: f64,
    /// Perimeters (external and inner).
    pub perimeters_m: f64,
    /// Support material (and its interface, if any).
    pub support_m: f64,
    /// Everything else that extrudes (gap fill, infill, bridges…).
    pub other_m: f64,
}

/// PrusaSlicer's extruding path of one shell.
#[derive(Debug, Clone, Default)]
pub struct Sliced {
    /// Per layer, bottom up (support layers of their own among them).
    pub layers: Vec<SlicedLayer>,
}

impl Sliced {
    /// The layers gathered into bins `layer_height_m` high from the plate
    /// (bin k: tops in (k h, (k + 1) h]), `bins` of them at least.
    pub fn binned(&self, layer_height_m: f64, bins: usize) -> Vec<SlicedLayer> {
        let h = layer_height_m * 1000.0;
        let mut out: Vec<SlicedLayer> =
            (0..bins).map(|k| SlicedLayer { z_mm: (k + 1) as f64 * h, ..Default::default() }).collect();
        for l in &self.layers {
            let k = ((l.z_mm / h - 1e-6).ceil() as usize).saturating_sub(1);
            while out.len() <= k {
                out.push(SlicedLayer { z_mm: (out.len() + 1) as f64 * h, ..Default::default() });
            }
            out[k].perimeters_m += l.perimeters_m;
            out[k].support_m += l.support_m;
            out[k].other_m += l.other_m;
        }
        out
    }

    /// Σ perimeters, metres.
    pub fn perimeters_m(&self) -> f64 {
        self.layers.iter().map(|l| l.perimeters_m).sum()
    }
    /// Σ support, metres.
    pub fn support_m(&self) -> f64 {
        self.layers.iter().map(|l| l.support_m).sum()
    }
    /// Σ other extrusions, metres.
    pub fn other_m(&self) -> f64 {
        self.layers.iter().map(|l| l.other_m).sum()
    }
    /// Everything that extrudes, metres.
    pub fn total_m(&self) -> f64 {
        self.perimeters_m() + self.support_m() + self.other_m()
    }
    /// By type, as `;TYPE:` groups them: perimeters, support, other.
    pub fn by_type(&self) -> BTreeMap<String, f64> {
        [("perimeters", self.perimeters_m()), ("support", self.support_m()), ("other", self.other_m())]
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect()
    }
}

/// PrusaSlicer's settings that match `printer`: its line width, layer
/// height and perimeters, automatic supports at the same angle and the
/// same density, and no infill, no solid layers, no skirt, no gap fill, no
/// thin walls (the print model prints contours only).
pub fn slicer_args(printer: &PrinterParams, overhang_angle_deg: f64) -> Vec<String> {
    let mm = |m: f64| format!("{}", m * 1000.0);
    let w = printer.extrusion_width_m;
    // A nozzle a little narrower than the line, as slicers expect.
    let nozzle = (w / 1.125).max(printer.layer_height_m / 0.75);
    let mut args: Vec<String> = vec![
        "--nozzle-diameter".into(),
        mm(nozzle),
        "--filament-diameter".into(),
        "1.75".into(),
        "--layer-height".into(),
        mm(printer.layer_height_m),
        "--first-layer-height".into(),
        mm(printer.layer_height_m),
        "--extrusion-width".into(),
        mm(w),
        "--first-layer-extrusion-width".into(),
        mm(w),
        "--perimeters".into(),
        printer.walls.to_string(),
    ];
    for a in [
        "--top-solid-layers",
        "0",
        "--bottom-solid-layers",
        "0",
        "--fill-density",
        "0%",
        "--skirts",
        "0",
        "--perimeter-generator",
        "classic",
        "--gap-fill-enabled=0",
        "--thin-walls=0",
        "--support-material",
        "--support-material-auto",
        // The same support model: lines at the support density, no
        // interface layers, no sheath, snug towers.
        "--support-material-interface-layers",
        "0",
        "--support-material-with-sheath=0",
        "--support-material-style",
        "snug",
        // The model supports every overhang; PrusaSlicer by default leaves
        // out what it would bridge.
        "--dont-support-bridges=0",
    ] {
        args.push(a.into());
    }
    // Its lines lie their spacing plus one flow spacing (the width less the
    // rounded edges, w − h(1 − π/4)) apart.
    let flow_spacing = w - printer.layer_height_m * (1.0 - std::f64::consts::FRAC_PI_4);
    args.push("--support-material-spacing".into());
    args.push(mm(w / printer.support_density - flow_spacing));
    // PrusaSlicer measures slopes from the horizontal, and supports those up
    // to one degree steeper than its threshold.
    args.push("--support-material-threshold".into());
    args.push(format!("{}", 89.0 - overhang_angle_deg));
    // The model prints support in the part's layers, right up to what it
    // holds (PrusaSlicer would leave a 0.2 mm gap and print support in
    // layers of its own, up to 75 % of the nozzle thick), and its first
    // layer like the others (PrusaSlicer: 90 % dense, grown by 3 mm, for
    // adhesion).
    args.push("--max-layer-height".into());
    args.push(mm(printer.layer_height_m));
    args.push("--support-material-contact-distance".into());
    args.push("0".into());
    args.push("--support-material-synchronize-layers".into());
    args.push("--raft-first-layer-density".into());
    args.push(format!("{}%", 100.0 * printer.support_density));
    args.push("--raft-first-layer-expansion".into());
    args.push("0".into());
    args
}

/// Slices `stl` (millimetres, on the plate) with `printer`'s settings on a
/// bed that fits it; the G-code is written beside the STL.
pub fn prusa_slicer(stl: &Path, printer: &PrinterParams, overhang_angle_deg: f64) -> Result<Sliced, String> {
    let mesh = swarmcast::foundation::mesh::io::load_model(
        stl,
        swarmcast::foundation::mesh::io::Unit::Mm,
        &Default::default(),
    )
    .map_err(|e| e.to_string())?;
    let b = mesh.elements[0].mesh().bounds().ok_or("empty STL")?;
    // The part where it lies (PrusaSlicer's arrangement refuses some large
    // parts on any bed), on a bed 20 mm larger all round.
    let (lo, hi) =
        ((b.min * 1000.0).floor() - glam::DVec3::splat(20.0), (b.max * 1000.0).ceil() + glam::DVec3::splat(20.0));
    let gcode = stl.with_extension("gcode");
    let out = std::process::Command::new("prusa-slicer")
        .args(["--loglevel", "1", "--export-gcode", "--dont-arrange", "--output"])
        .arg(&gcode)
        .arg("--bed-shape")
        .arg(format!("{}x{},{}x{},{}x{},{}x{}", lo.x, lo.y, hi.x, lo.y, hi.x, hi.y, lo.x, hi.y))
        .arg("--max-print-height")
        .arg(format!("{}", hi.z))
        .args(slicer_args(printer, overhang_angle_deg))
        .arg(stl)
        .output()
        .map_err(|e| format!("prusa-slicer (scripts/setup --test installs it): {e}"))?;
    let log = String::from_utf8_lossy(&out.stderr).into_owned() + &String::from_utf8_lossy(&out.stdout);
    if !out.status.success() || log.to_lowercase().contains("error") {
        return Err(format!("prusa-slicer on {}:\n{log}", stl.display()));
    }
    let text = std::fs::read_to_string(&gcode).map_err(|e| e.to_string())?;
    Ok(parse_gcode(&text))
}

/// The extruding G1 moves of `gcode`, by layer (`;Z:`) and `;TYPE:`.
pub fn parse_gcode(gcode: &str) -> Sliced {
    let (mut pos, mut e) = ([0.0f64; 3], 0.0f64);
    let mut layers: Vec<SlicedLayer> = Vec::new();
    let mut kind = 2;
    let mut relative_e = false;
    for line in gcode.lines() {
        if let Some(t) = line.strip_prefix(";TYPE:") {
            kind = if t.contains("erimeter") {
                0
            } else if t.contains("upport") {
                1
            } else {
                2
            };
        }
        if let Some(z) = line.strip_prefix(";Z:").and_then(|z| z.trim().parse::<f64>().ok()) {
            layers.push(SlicedLayer { z_mm: z, ..Default::default() });
        }
        let line = line.split(';').next().unwrap_or("").trim();
        if line.starts_with("M83") {
            relative_e = true;
        } else if line.starts_with("M82") {
            relative_e = false;
        }
        if !(line.starts_with("G1 ") || line.starts_with("G0 ")) {
            continue;
        }
        let mut next = pos;
        let mut new_e = None;
        for word in line.split_whitespace().skip(1) {
            let (k, v) = word.split_at(1);
            let Ok(v) = v.parse::<f64>() else { continue };
            match k {
                "X" => next[0] = v,
                "Y" => next[1] = v,
                "Z" => next[2] = v,
                "E" => new_e = Some(v),
                _ => {}
            }
        }
        let extruding = match new_e {
            Some(v) if relative_e => v > 0.0,
            Some(v) => v > e,
            None => false,
        };
        if let (Some(v), false) = (new_e, relative_e) {
            e = v;
        }
        if extruding {
            let length =
                ((next[0] - pos[0]).powi(2) + (next[1] - pos[1]).powi(2) + (next[2] - pos[2]).powi(2)).sqrt() / 1000.0;
            if layers.is_empty() {
                layers.push(SlicedLayer::default());
            }
            let layer = layers.last_mut().expect("a layer");
            match kind {
                0 => layer.perimeters_m += length,
                1 => layer.support_m += length,
                _ => layer.other_m += length,
            }
        }
        pos = next;
    }
    Sliced { layers }
}

/// Slices a build plate (3MF, millimetres) where its parts lie, on
/// `printer`'s bed (PrusaSlicer takes at most 1200 mm of height) with its
/// settings; an error when the slicer reports one, or a part off the bed.
pub fn slice_plate(plate: &Path, printer: &PrinterParams, overhang_angle_deg: f64) -> Result<Sliced, String> {
    let [x, y, z] = printer.build_volume_m.map(|v| v * 1000.0);
    let gcode = plate.with_extension("gcode");
    let out = std::process::Command::new("prusa-slicer")
        .args(["--loglevel", "1", "--export-gcode", "--dont-arrange", "--output"])
        .arg(&gcode)
        .arg("--bed-shape")
        .arg(format!("0x0,{x}x0,{x}x{y},0x{y}"))
        .arg("--max-print-height")
        .arg(format!("{}", z.min(1200.0)))
        .args(slicer_args(printer, overhang_angle_deg))
        .arg(plate)
        .output()
        .map_err(|e| format!("prusa-slicer (scripts/setup --test installs it): {e}"))?;
    let log = String::from_utf8_lossy(&out.stderr).into_owned() + &String::from_utf8_lossy(&out.stdout);
    if !out.status.success() || log.to_lowercase().contains("error") || log.contains("outside") {
        return Err(format!("prusa-slicer on {}:\n{log}", plate.display()));
    }
    let text = std::fs::read_to_string(&gcode).map_err(|e| e.to_string())?;
    Ok(parse_gcode(&text))
}
