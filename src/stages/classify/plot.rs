//! Feature-space scatter plot with decision regions (the paper's Figure 2),
//! drawn in memory and written as PNG without a GPU or a window.
//!
//! Three panels show the feature pairs (a, b), (a, log c) and (b, log c).
//! The background of each panel is the decision of the Naive Bayes model on
//! those two features alone: with independent features, leaving one out of
//! the likelihood is exactly its marginal model.

use super::training::Sample;
use super::{model_input, Class, ElementClass, GaussianNb};
use crate::foundation::error::{Error, Result};
use crate::foundation::render::draw_png;
use plotters::prelude::*;
use std::path::Path;

/// Colour of a class: standard grey, combinatorial orange, custom blue.
pub fn class_colour(c: Class) -> RGBColor {
    match c {
        Class::Standard => RGBColor(120, 120, 120),
        Class::Combinatorial => RGBColor(230, 140, 20),
        Class::Custom => RGBColor(30, 110, 220),
    }
}

const AXIS_NAMES: [&str; 3] = ["(a) volume / MBB volume", "(b) normal deviation", "(c) log10(contour dev. + 1e-4)"];

fn plot_error(e: impl std::fmt::Display) -> Error {
    Error::Drawing { context: "drawing the feature plot".into(), message: e.to_string() }
}

/// Draws the plot of `training` samples, the classified `elements` and the
/// model's regions into a PNG at `path`.
pub fn write_feature_plot(
    path: &Path,
    model: &GaussianNb,
    training: &[Sample],
    elements: &[ElementClass],
) -> Result<()> {
    let (w, h) = (1800u32, 640u32);
    draw_png(path, (w, h), None, "drawing the feature plot", |root| {
        let (title, body) = root.split_vertically(40);
        title
            .draw(&Text::new("Element classes in feature space (grey standard, orange combinatorial, blue custom; rings: this model)", (20, 12), ("sans-serif", 18)))
            .map_err(plot_error)?;
        let panels = body.split_evenly((1, 3));
        let train_x: Vec<([f64; 3], Class)> = training.iter().map(|s| (model_input(&s.features), s.class)).collect();
        let element_x: Vec<([f64; 3], Class, &str)> =
            elements.iter().map(|e| (model_input(&e.features), e.class, e.name.as_str())).collect();
        for (panel, (ix, iy)) in panels.iter().zip([(0usize, 1usize), (0, 2), (1, 2)]) {
            let range = |k: usize| {
                let values = train_x.iter().map(|t| t.0[k]).chain(element_x.iter().map(|e| e.0[k]));
                let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
                let pad = (hi - lo).max(1e-3) * 0.05;
                (lo - pad)..(hi + pad)
            };
            let (xr, yr) = (range(ix), range(iy));
            let mut chart = ChartBuilder::on(panel)
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(55)
                .build_cartesian_2d(xr.clone(), yr.clone())
                .map_err(plot_error)?;
            let cells = 90;
            let (dx, dy) = ((xr.end - xr.start) / cells as f64, (yr.end - yr.start) / cells as f64);
            let mut regions = Vec::with_capacity(cells * cells);
            for i in 0..cells {
                for j in 0..cells {
                    let (x, y) = (xr.start + dx * i as f64, yr.start + dy * j as f64);
                    let mut input = [0.0; 3];
                    input[ix] = x + dx / 2.0;
                    input[iy] = y + dy / 2.0;
                    let jll = model.joint_log_likelihood(&input, &[ix, iy]);
                    let c = Class::from_index(super::bayes::argmax(&jll));
                    regions.push(Rectangle::new([(x, y), (x + dx, y + dy)], class_colour(c).mix(0.18).filled()));
                }
            }
            chart.draw_series(regions).map_err(plot_error)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc(AXIS_NAMES[ix])
                .y_desc(AXIS_NAMES[iy])
                .label_style(("sans-serif", 13))
                .axis_desc_style(("sans-serif", 15))
                .draw()
                .map_err(plot_error)?;
            chart
                .draw_series(train_x.iter().map(|(x, c)| Circle::new((x[ix], x[iy]), 2, class_colour(*c).filled())))
                .map_err(plot_error)?;
            chart
                .draw_series(
                    element_x.iter().map(|(x, c, _)| Circle::new((x[ix], x[iy]), 7, class_colour(*c).stroke_width(3))),
                )
                .map_err(plot_error)?;
        }
        Ok(())
    })
}
