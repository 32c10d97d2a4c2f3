//! The convergence plot of a run (PNG, drawn in memory): per step the
//! modules outside their limits, the total print path, the mean interface
//! deflection and the largest agent movement, each in its own panel.

use super::Run;
use crate::foundation::error::{Error, Result};
use crate::foundation::render::draw_png;
use plotters::prelude::*;
use std::path::Path;

/// A panel: its name, its (step, value) points, its colour.
type Series = (&'static str, Vec<(f64, f64)>, RGBColor);

fn plot_error(e: impl std::fmt::Display) -> Error {
    Error::Drawing { context: "drawing the convergence plot".into(), message: e.to_string() }
}

/// Draws the per-step metrics of `run` into a PNG at `path`.
pub fn convergence_plot(path: &Path, run: &Run, title: &str) -> Result<()> {
    let (w, h) = (1200u32, 800u32);
    draw_png(path, (w, h), None, "drawing the convergence plot", |root| {
        let (head, body) = root.split_vertically(40);
        let verdict = if run.converged {
            format!("settled at step {}", run.settled_step)
        } else {
            format!("step limit ({} steps)", run.steps.len())
        };
        head.draw(&Text::new(format!("{title}: {verdict}"), (20, 12), ("sans-serif", 18))).map_err(plot_error)?;
        let panels = body.split_evenly((2, 2));
        let series: [Series; 4] = [
            (
                "modules outside their limits",
                run.steps.iter().map(|s| (s.step as f64, s.violations as f64)).collect(),
                RGBColor(200, 40, 40),
            ),
            (
                "total print path (fast estimate), m",
                run.steps.iter().map(|s| (s.step as f64, s.total_print_path_m)).collect(),
                RGBColor(30, 110, 220),
            ),
            (
                "mean interface deflection (mapped)",
                run.steps.iter().filter_map(|s| s.mean_interface_deflection.map(|d| (s.step as f64, d))).collect(),
                RGBColor(230, 140, 20),
            ),
            (
                "largest agent movement, voxels",
                run.steps.iter().map(|s| (s.step as f64, s.max_movement_voxels)).collect(),
                RGBColor(60, 60, 60),
            ),
        ];
        let last = run.steps.len().max(1) as f64;
        for (panel, (name, points, colour)) in panels.iter().zip(series) {
            let (lo, hi) =
                points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.1), hi.max(p.1)));
            let (lo, hi) = if lo.is_finite() { (lo.min(0.0), hi.max(lo + 1e-9) * 1.05) } else { (0.0, 1.0) };
            let name = if points.is_empty() { format!("{name}: no field") } else { name.to_string() };
            let mut chart = ChartBuilder::on(panel)
                .caption(name, ("sans-serif", 16))
                .margin(12)
                .x_label_area_size(35)
                .y_label_area_size(60)
                .build_cartesian_2d(0.0..last, lo..hi)
                .map_err(plot_error)?;
            chart.configure_mesh().x_desc("step").draw().map_err(plot_error)?;
            chart.draw_series(LineSeries::new(points, colour.stroke_width(2))).map_err(plot_error)?;
        }
        Ok(())
    })
}

/// A distinct colour per module (golden-angle hues), the same in every
/// picture and in the coloured PLY.
pub fn module_colour(id: usize) -> [u8; 3] {
    let h = (id as f64 * 137.508).rem_euclid(360.0) / 60.0;
    let x = 1.0 - (h % 2.0 - 1.0).abs();
    let (r, g, b) = match h as u32 {
        0 => (1.0, x, 0.0),
        1 => (x, 1.0, 0.0),
        2 => (0.0, 1.0, x),
        3 => (0.0, x, 1.0),
        4 => (x, 0.0, 1.0),
        _ => (1.0, 0.0, x),
    };
    [r, g, b].map(|c: f64| (40.0 + 200.0 * c) as u8)
}

/// One snapshot (the paper's Figure 5): the element seen along its
/// thinnest box axis (the voxel frame's third axis), every column coloured
/// by the cluster of its frontmost voxel, cluster boundaries dark, each
/// agent a dot and each pair joined by a line. `positions` are voxel index
/// coordinates.
pub fn snapshot_png(
    path: &Path,
    voxels: &crate::stages::voxel::Voxelization,
    labels: &[i32],
    positions: &[glam::DVec3],
    pairs: &[[usize; 2]],
    title: &str,
) -> Result<()> {
    let dims = voxels.dims;
    let scale = (900.0 / dims.x.max(dims.y).max(1) as f64).clamp(1.0, 24.0);
    let (w, h) = ((dims.x as f64 * scale).ceil() as u32 + 40, (dims.y as f64 * scale).ceil() as u32 + 80);
    let mut front: Vec<(i32, i32)> = vec![(i32::MIN, -1); (dims.x * dims.y) as usize];
    for (c, &l) in voxels.coords.iter().zip(labels) {
        let cell = &mut front[(c.x as u32 * dims.y + c.y as u32) as usize];
        if c.z > cell.0 {
            *cell = (c.z, l);
        }
    }
    let label_at = |i: i64, j: i64| {
        if i < 0 || j < 0 || i >= dims.x as i64 || j >= dims.y as i64 {
            -1
        } else {
            front[(i as u32 * dims.y + j as u32) as usize].1
        }
    };
    draw_png(path, (w, h), None, "drawing a snapshot", |root| {
        root.draw(&Text::new(title.to_string(), (20, 12), ("sans-serif", 18))).map_err(plot_error)?;
        // Image y grows downward; voxel j grows upward.
        let at = |x: f64, y: f64| ((20.0 + x * scale) as i32, (h as f64 - 20.0 - y * scale) as i32);
        for i in 0..dims.x as i64 {
            for j in 0..dims.y as i64 {
                let l = label_at(i, j);
                if l < 0 {
                    continue;
                }
                let edge = [(1, 0), (-1, 0), (0, 1), (0, -1)]
                    .iter()
                    .any(|&(di, dj)| label_at(i + di, j + dj) != l && label_at(i + di, j + dj) >= 0);
                let [r, g, b] = module_colour(l as usize);
                let colour = if edge { RGBColor(r / 3, g / 3, b / 3) } else { RGBColor(r, g, b) };
                let (x0, y0) = at(i as f64, j as f64 + 1.0);
                let (x1, y1) = at(i as f64 + 1.0, j as f64);
                root.draw(&Rectangle::new([(x0, y0), (x1, y1)], colour.filled())).map_err(plot_error)?;
            }
        }
        for &[a, b] in pairs {
            let (pa, pb) =
                (at(positions[a].x + 0.5, positions[a].y + 0.5), at(positions[b].x + 0.5, positions[b].y + 0.5));
            root.draw(&PathElement::new(vec![pa, pb], BLACK.stroke_width(2))).map_err(plot_error)?;
            for p in [pa, pb] {
                root.draw(&Circle::new(p, 4, BLACK.filled())).map_err(plot_error)?;
            }
        }
        Ok(())
    })
}
