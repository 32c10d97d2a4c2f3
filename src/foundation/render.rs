//! Pictures without a GPU or a window: triangles drawn by a small z-buffer
//! rasterizer in an orthographic view from above one corner, shaded by one
//! light, with a title and a colour legend; written as PNG.
//!
//! The picture depends only on the meshes, colours and view: the same
//! inputs give the same bytes.

use crate::foundation::error::{Error, Result};
use crate::foundation::mesh::Mesh;
use crate::foundation::output::write_atomically;
use glam::{DMat3, DVec3};
use plotters::prelude::*;
use std::path::Path;

/// One mesh to draw, moved by `offset` (for exploded views).
pub struct Drawable<'a> {
    /// The mesh, world coordinates.
    pub mesh: &'a Mesh,
    /// Its colour.
    pub colour: [u8; 3],
    /// Added to every vertex.
    pub offset: DVec3,
}

/// The camera and the picture size.
#[derive(Debug, Clone, Copy)]
pub struct View {
    /// Picture width, pixels.
    pub width: u32,
    /// Picture height, pixels.
    pub height: u32,
    /// Camera direction about world z, degrees (0: looking along +y).
    pub azimuth_deg: f64,
    /// Camera height above the horizon, degrees.
    pub elevation_deg: f64,
}

impl Default for View {
    fn default() -> Self {
        View { width: 1200, height: 900, azimuth_deg: 35.0, elevation_deg: 30.0 }
    }
}

fn draw_error(e: impl std::fmt::Display) -> Error {
    Error::Drawing { context: "drawing a render".into(), message: e.to_string() }
}

/// Offsets that move each mesh away from the centre of them all by
/// `factor` × its centre's distance from it: an exploded view.
pub fn exploded(meshes: &[&Mesh], factor: f64) -> Vec<DVec3> {
    let centres: Vec<DVec3> = meshes.iter().map(|m| m.bounds().map_or(DVec3::ZERO, |b| b.center())).collect();
    let all = crate::foundation::mesh::Aabb::around(meshes.iter().flat_map(|m| m.positions.iter().copied()));
    let middle = all.map_or(DVec3::ZERO, |b| b.center());
    centres.iter().map(|c| (*c - middle) * factor).collect()
}

/// Draws `items` into a PNG at `path` with `title` and a `legend` of
/// (label, colour).
pub fn render_png(
    path: &Path,
    items: &[Drawable],
    view: &View,
    title: &str,
    legend: &[(String, [u8; 3])],
) -> Result<()> {
    let pixels = rasterize(items, view);
    draw_png(path, (view.width, view.height), Some(pixels), "drawing a render", |root| {
        root.draw(&Text::new(title.to_string(), (16, 12), ("sans-serif", 20))).map_err(draw_error)?;
        for (i, (label, [r, g, b])) in legend.iter().enumerate() {
            let y = 44 + 22 * i as i32;
            root.draw(&Rectangle::new([(16, y), (32, y + 16)], RGBColor(*r, *g, *b).filled())).map_err(draw_error)?;
            root.draw(&Text::new(label.clone(), (40, y), ("sans-serif", 16))).map_err(draw_error)?;
        }
        Ok(())
    })
}

/// The shaded picture, RGB rows top first, on a white ground.
fn rasterize(items: &[Drawable], view: &View) -> Vec<u8> {
    let (w, h) = (view.width as usize, view.height as usize);
    let mut rgb = vec![255u8; w * h * 3];
    let mut depth = vec![f64::INFINITY; w * h];
    // Camera axes: right, up, and the viewing direction (into the picture).
    let (a, e) = (view.azimuth_deg.to_radians(), view.elevation_deg.to_radians());
    let forward = DVec3::new(a.sin() * e.cos(), a.cos() * e.cos(), -e.sin());
    let right = forward.cross(DVec3::Z).normalize();
    let up = right.cross(forward);
    let camera = DMat3::from_cols(right, up, forward).transpose();
    let light = (-forward + up * 0.6 + right * 0.3).normalize();
    let projected: Vec<Vec<DVec3>> =
        items.iter().map(|d| d.mesh.positions.iter().map(|&p| camera * (p + d.offset)).collect()).collect();
    let Some(bounds) = crate::foundation::mesh::Aabb::around(projected.iter().flatten().copied()) else { return rgb };
    // Fit the picture with a margin; leave the top band for the title.
    let size = bounds.size();
    let scale = ((w as f64 * 0.9) / size.x.max(1e-12)).min((h as f64 * 0.8) / size.y.max(1e-12));
    let centre = bounds.center();
    let to_pixel = |p: DVec3| {
        DVec3::new(w as f64 / 2.0 + (p.x - centre.x) * scale, h as f64 * 0.55 - (p.y - centre.y) * scale, p.z)
    };
    for (d, points) in items.iter().zip(&projected) {
        for (t, tri) in d.mesh.triangles.iter().enumerate() {
            // Lit from both sides: open meshes (formwork shells) show their inside.
            let shade = 0.35 + 0.65 * d.mesh.triangle_normal(t).normalize_or_zero().dot(light).abs();
            let colour = d.colour.map(|c| (c as f64 * shade).round().clamp(0.0, 255.0) as u8);
            let [p0, p1, p2] = tri.map(|i| to_pixel(points[i as usize]));
            fill_triangle(&mut rgb, &mut depth, w, h, [p0, p1, p2], colour);
        }
    }
    rgb
}

/// Fills one triangle (pixel x, y and depth) where it is nearer than what is there.
fn fill_triangle(rgb: &mut [u8], depth: &mut [f64], w: usize, h: usize, p: [DVec3; 3], colour: [u8; 3]) {
    let area = (p[1].x - p[0].x) * (p[2].y - p[0].y) - (p[2].x - p[0].x) * (p[1].y - p[0].y);
    if area.abs() < 1e-12 {
        return;
    }
    let x0 = p.iter().map(|q| q.x).fold(f64::INFINITY, f64::min).floor().max(0.0) as usize;
    let x1 = (p.iter().map(|q| q.x).fold(f64::NEG_INFINITY, f64::max).ceil() as usize).min(w.saturating_sub(1));
    let y0 = p.iter().map(|q| q.y).fold(f64::INFINITY, f64::min).floor().max(0.0) as usize;
    let y1 = (p.iter().map(|q| q.y).fold(f64::NEG_INFINITY, f64::max).ceil() as usize).min(h.saturating_sub(1));
    for y in y0..=y1 {
        for x in x0..=x1 {
            let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
            let b0 = ((p[1].x - px) * (p[2].y - py) - (p[2].x - px) * (p[1].y - py)) / area;
            let b1 = ((p[2].x - px) * (p[0].y - py) - (p[0].x - px) * (p[2].y - py)) / area;
            let b2 = 1.0 - b0 - b1;
            if b0 < 0.0 || b1 < 0.0 || b2 < 0.0 {
                continue;
            }
            let z = b0 * p[0].z + b1 * p[1].z + b2 * p[2].z;
            let i = y * w + x;
            if z < depth[i] {
                depth[i] = z;
                rgb[3 * i..3 * i + 3].copy_from_slice(&colour);
            }
        }
    }
}

/// Registers the embedded DejaVu Sans once, so text needs no system fonts.
pub(crate) fn ensure_font() {
    static FONT: std::sync::Once = std::sync::Once::new();
    FONT.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular());
    });
}

/// The drawing area of a picture being drawn.
pub(crate) type Canvas<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

/// The one plot set-up: a `w` × `h` picture (on `pixels`, else white) with
/// the embedded font, drawn by `draw` and written as PNG; `context` names
/// the picture in errors.
pub(crate) fn draw_png(
    path: &Path,
    (w, h): (u32, u32),
    pixels: Option<Vec<u8>>,
    context: &str,
    draw: impl FnOnce(&Canvas) -> Result<()>,
) -> Result<()> {
    ensure_font();
    let fail = |e: &dyn std::fmt::Display| Error::Drawing { context: context.into(), message: e.to_string() };
    let white = pixels.is_none();
    let mut pixels = pixels.unwrap_or_else(|| vec![255u8; (w * h * 3) as usize]);
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
        if white {
            root.fill(&WHITE).map_err(|e| fail(&e))?;
        }
        draw(&root)?;
        root.present().map_err(|e| fail(&e))?;
    }
    write_png(path, &pixels, w, h)
}

/// Writes RGB pixels as a PNG, atomically.
pub fn write_png(path: &Path, rgb: &[u8], w: u32, h: u32) -> Result<()> {
    use image::ImageEncoder;
    write_atomically(path, |out| {
        image::codecs::png::PngEncoder::new(out)
            .write_image(rgb, w, h, image::ColorType::Rgb8)
            .map_err(std::io::Error::other)
    })
}
