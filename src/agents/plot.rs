//! The convergence plot of a run (PNG, drawn in memory): per step the
//! modules outside their limits, the total print path, the mean interface
//! deflection and the largest agent movement, each in its own panel.

use super::Run;
use crate::classify::plot::{ensure_font, write_png};
use crate::error::{Error, Result};
use plotters::prelude::*;
use std::path::Path;

/// A panel: its name, its (step, value) points, its colour.
type Series = (&'static str, Vec<(f64, f64)>, RGBColor);

fn plot_error(e: impl std::fmt::Display) -> Error {
    Error::Engine { context: "drawing the convergence plot".into(), message: e.to_string() }
}

/// Draws the per-step metrics of `run` into a PNG at `path`.
pub fn convergence_plot(path: &Path, run: &Run, title: &str) -> Result<()> {
    ensure_font();
    let (w, h) = (1200u32, 800u32);
    let mut pixels = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_error)?;
        let (head, body) = root.split_vertically(40);
        let verdict = if run.converged { format!("settled at step {}", run.settled_step) } else { format!("step limit ({} steps)", run.steps.len()) };
        head.draw(&Text::new(format!("{title}: {verdict}"), (20, 12), ("sans-serif", 18))).map_err(plot_error)?;
        let panels = body.split_evenly((2, 2));
        let series: [Series; 4] = [
            ("modules outside their limits", run.steps.iter().map(|s| (s.step as f64, s.violations as f64)).collect(), RGBColor(200, 40, 40)),
            ("total print path (fast estimate), m", run.steps.iter().map(|s| (s.step as f64, s.total_print_path_m)).collect(), RGBColor(30, 110, 220)),
            ("mean interface deflection (mapped)", run.steps.iter().filter_map(|s| s.mean_interface_deflection.map(|d| (s.step as f64, d))).collect(), RGBColor(230, 140, 20)),
            ("largest agent movement, voxels", run.steps.iter().map(|s| (s.step as f64, s.max_movement_voxels)).collect(), RGBColor(60, 60, 60)),
        ];
        let last = run.steps.len().max(1) as f64;
        for (panel, (name, points, colour)) in panels.iter().zip(series) {
            let (lo, hi) = points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.1), hi.max(p.1)));
            let (lo, hi) = if lo.is_finite() { (lo.min(0.0), hi.max(lo + 1e-9) * 1.05) } else { (0.0, 1.0) };
            let name = if points.is_empty() { format!("{name}: no field") } else { name.to_string() };
            let mut chart = ChartBuilder::on(panel).caption(name, ("sans-serif", 16)).margin(12).x_label_area_size(35).y_label_area_size(60).build_cartesian_2d(0.0..last, lo..hi).map_err(plot_error)?;
            chart.configure_mesh().x_desc("step").draw().map_err(plot_error)?;
            chart.draw_series(LineSeries::new(points, colour.stroke_width(2))).map_err(plot_error)?;
        }
        root.present().map_err(plot_error)?;
    }
    write_png(path, &pixels, w, h)
}
