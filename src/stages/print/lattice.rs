//! The agents' steering estimate of a module's print path from its voxels
//! alone (every step of the agent loop, no meshes): the formwork model
//! before the cast, kept because the negotiation's convergence was tuned
//! on it. Steered by [`super::fast_estimate`] (the cast's own estimate),
//! two fixture elements no longer met their limits or came to rest
//! (issue #19's fragility); the report gives that estimate beside the
//! exact figures.
//!
//! Orientation: the best of the six grid directions. Walls: in every voxel
//! layer along the build direction, the section's contour is measured
//! through the midpoints of its exposed voxel edges (each edge counts 1,
//! each turn of the staircase takes 1 − √2/2 off: exact for sides along the
//! grid and at 45°); the formwork has the contour twice (inside and out),
//! printed `walls` times on every print layer of the voxel layer. Supports: a voxel's underside needs
//! support unless the layer below has material under it or beside it (the
//! 45° rule on the lattice); the support column runs down to material or
//! the plate.

use super::fast::Dense;
use super::path::PrinterParams;
use crate::foundation::grid::GridFrame;
use glam::IVec3;
use serde::Serialize;

/// The fast figures of one module.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LatticePrint {
    /// Grid axis (0, 1, 2) and side (−1 or 1) that points to the plate.
    pub down_axis: (usize, i32),
    /// Support volume, m³.
    pub support_volume_m3: f64,
    /// Wall path (both contours × walls), m.
    pub wall_path_m: f64,
    /// Wall and support path, m.
    pub print_path_m: f64,
    /// Height in that orientation, m.
    pub height_m: f64,
}

/// The estimate for the voxels `coords` (one module) of a grid `frame`.
pub fn lattice_estimate(coords: &[IVec3], frame: &GridFrame, printer: &PrinterParams) -> Option<LatticePrint> {
    if coords.is_empty() {
        return None;
    }
    let h = frame.voxel_size;
    let grid = Dense::new(coords);
    let cells: Vec<usize> = coords.iter().map(|&c| grid.index(c)).collect();
    let (edges_along, turns_across) = contour_counts(&grid);
    let mut best: Option<LatticePrint> = None;
    for axis in 0..3 {
        let (u, w) = ((axis + 1) % 3, (axis + 2) % 3);
        let (eu, ew) = (grid.offset(unit(u)), grid.offset(unit(w)));
        let sides = [eu, -eu, ew, -ew];
        let (perimeter_edges, turns) = (edges_along[u] + edges_along[w], turns_across[axis]);
        let edges = perimeter_edges as f64 - (1.0 - std::f64::consts::FRAC_1_SQRT_2) * turns as f64;
        let contour = 2.0 * edges * h * (h / printer.layer_height_m);
        let wall = contour * printer.walls as f64;
        let (lowest, highest) = coords.iter().fold((i32::MAX, i32::MIN), |(a, b), c| (a.min(c[axis]), b.max(c[axis])));
        for side in [-1, 1] {
            // Toward the plate is +side along the axis.
            let down = grid.offset(unit(axis) * side);
            let plate = if side < 0 { lowest } else { highest };
            let mut support_cells = 0usize;
            for (&c, &i) in coords.iter().zip(&cells) {
                if c[axis] == plate || grid.filled_at(i, down) {
                    continue;
                }
                let below = i.wrapping_add_signed(down);
                if sides.iter().any(|&d| grid.filled_at(below, d)) {
                    continue;
                }
                // Column down to the next material, or the plate.
                let (mut k, mut level) = (below, c[axis] + side);
                while !grid.filled[k] && (level - plate) * side <= 0 {
                    support_cells += 1;
                    k = k.wrapping_add_signed(down);
                    level += side;
                }
            }
            let support = support_cells as f64 * h.powi(3);
            let support_path = support * printer.support_density / (printer.extrusion_width_m * printer.layer_height_m);
            let height = (highest - lowest + 1) as f64 * h;
            let candidate = LatticePrint {
                down_axis: (axis, side),
                support_volume_m3: support,
                wall_path_m: wall,
                print_path_m: wall + support_path,
                height_m: height,
            };
            if best
                .is_none_or(|b| (candidate.support_volume_m3, candidate.height_m) < (b.support_volume_m3, b.height_m))
            {
                best = Some(candidate);
            }
        }
    }
    best
}

/// Over the whole padded box at once: per grid axis, the exposed voxel
/// edges along it (filled cells next to empty ones), and per build axis the
/// staircase turns in the layers across it: in every 2 × 2 block of a layer,
/// one or three filled cells make one turn, two diagonal ones make two.
fn contour_counts(grid: &Dense) -> ([usize; 3], [usize; 3]) {
    // Turns per 2 × 2 pattern (bit k: block cell k filled).
    const TURNS: [u8; 16] = [0, 1, 1, 0, 1, 0, 2, 1, 1, 2, 0, 1, 0, 1, 1, 0];
    let e = [grid.offset(unit(0)), grid.offset(unit(1)), grid.offset(unit(2))];
    let f = |i: usize, o: isize| grid.filled_at(i, o) as usize;
    let (mut edges, mut turns) = ([0usize; 3], [0usize; 3]);
    // Every cell but the last of its row along each axis: the cell and its
    // +x, +y, +z, +xy, +yz, +zx neighbours are in the box.
    let d = grid.dims;
    for x in 0..d.x - 1 {
        for y in 0..d.y - 1 {
            let row = grid.index(grid.lo + IVec3::new(x, y, 0));
            for i in row..row + (d.z - 1) as usize {
                let c = f(i, 0);
                let (cx, cy, cz) = (f(i, e[0]), f(i, e[1]), f(i, e[2]));
                edges[0] += c ^ cx;
                edges[1] += c ^ cy;
                edges[2] += c ^ cz;
                // Across axis a, the block spans its (a + 1, a + 2) plane.
                turns[0] += TURNS[c | cy << 1 | cz << 2 | f(i, e[1] + e[2]) << 3] as usize;
                turns[1] += TURNS[c | cz << 1 | cx << 2 | f(i, e[2] + e[0]) << 3] as usize;
                turns[2] += TURNS[c | cx << 1 | cy << 2 | f(i, e[0] + e[1]) << 3] as usize;
            }
        }
    }
    (edges, turns)
}

fn unit(axis: usize) -> IVec3 {
    let mut e = IVec3::ZERO;
    e[axis] = 1;
    e
}
