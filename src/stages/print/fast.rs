//! A fast estimate of a module's cast and print figures from its voxels
//! alone, for the agent loop (every step, no meshes).
//!
//! It models the formwork the exact model prints ([`super::cast`]): cast
//! with a pour face up, walls on every other face, support outside the
//! formwork and, where no orientation avoids it, inside the cavity.
//!
//! **Surface.** Every boundary voxel carries the vector area of its exposed
//! faces (their outward normals × h²). Averaged over the boundary voxels of
//! its 3 × 3 × 3 neighbourhood that face the same way, it is a smooth area
//! element: its direction is the surface normal, and over a plane the
//! lengths sum to the plane's area (a staircase has the vector area of the
//! plane it steps along).
//!
//! **Candidates.** The six grid directions and the mean normals of the
//! largest groups of like normals (a planar joint or a flat face is one).
//! For each, the pour face is the boundary on top facing up (within the
//! staircase's spread); below `min_pour_face_m2` it is a cut. Walls: a
//! surface element of area A with normal n crosses A·√(1 − (n·up)²) of
//! contour over all layers of one layer height, twice (inside and out).
//! Support: the projected area of elements facing down more than the limit
//! allows, each with its column down through empty voxels to the module or
//! the plate (outside); of elements facing up as steeply (a ceiling of the
//! cavity), with the column down through the module (inside). The best
//! candidate is the one of least print time.

use super::cast::{CastFigures, PourFace, PourKind};
use super::PrintParams;
use crate::foundation::grid::GridFrame;
use glam::{DVec3, IVec3};
use serde::Serialize;

/// The fast figures of one module.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FastPrint {
    /// The chosen cast orientation's figures (up in grid coordinates; the
    /// pour face's height and cap are not estimated).
    pub figures: CastFigures,
    /// Support volume, inside and outside, m³.
    pub support_volume_m3: f64,
    /// Wall path (both surfaces × walls), m.
    pub wall_path_m: f64,
    /// Wall and support path, m.
    pub print_path_m: f64,
    /// Height in that orientation, m.
    pub height_m: f64,
}

/// Occupancy of a box of voxels, dense, with one empty voxel of padding on
/// every side: a voxel's face, edge and corner neighbours are always in the
/// box, so they can be looked up by a fixed index offset without bounds
/// checks (the lattice estimate does).
pub(super) struct Dense {
    pub(super) lo: IVec3,
    pub(super) dims: IVec3,
    pub(super) filled: Vec<bool>,
}

impl Dense {
    pub(super) fn new(coords: &[IVec3]) -> Dense {
        let lo = coords.iter().fold(IVec3::MAX, |a, &c| a.min(c)) - 1;
        let hi = coords.iter().fold(IVec3::MIN, |a, &c| a.max(c)) + 1;
        let dims = hi - lo + 1;
        let mut d = Dense { lo, dims, filled: vec![false; (dims.x * dims.y * dims.z) as usize] };
        for &c in coords {
            let i = d.index(c);
            d.filled[i] = true;
        }
        d
    }
    pub(super) fn index(&self, c: IVec3) -> usize {
        let r = c - self.lo;
        ((r.x * self.dims.y + r.y) * self.dims.z + r.z) as usize
    }
    /// The index step of `d`.
    pub(super) fn offset(&self, d: IVec3) -> isize {
        ((d.x * self.dims.y + d.y) * self.dims.z + d.z) as isize
    }
    /// Whether the cell `offset` away from cell `i` is filled (a neighbour
    /// of a filled cell: in the box).
    pub(super) fn filled_at(&self, i: usize, offset: isize) -> bool {
        self.filled[i.wrapping_add_signed(offset)]
    }
    /// Whether `c` is filled (outside the box: empty).
    pub(super) fn at(&self, c: IVec3) -> bool {
        let r = c - self.lo;
        r.cmpge(IVec3::ZERO).all() && r.cmplt(self.dims).all() && self.filled[self.index(c)]
    }
}

/// Voxels below the top that may still be on a planar pour face.
const POUR_BAND: f64 = 2.5;
/// How far a joint's voxel normals may scatter from up, degrees.
const POUR_SPREAD_DEG: f64 = 30.0;
/// How far a flat outer face's voxel normals may scatter from up, degrees
/// (a gently curved surface lies within a voxel of a plane over a wide
/// area; its normals tell it apart).
const FLAT_SPREAD_DEG: f64 = 3.0;
/// A pour face's band is mostly flat.
const FLAT_SHARE: f64 = 0.5;
/// A cavity ceiling is this much flatter than the overhang limit, degrees.
const CEILING_MARGIN_DEG: f64 = 10.0;
/// A boundary voxel: its centre (voxel units), smoothed vector area (m²),
/// and whether its exposed faces are mostly on a joint (another module's
/// voxel beyond them) rather than on the element's surface.
struct Element {
    centre: DVec3,
    area: DVec3,
    joint: bool,
}

const AXES: [IVec3; 6] = [IVec3::X, IVec3::NEG_X, IVec3::Y, IVec3::NEG_Y, IVec3::Z, IVec3::NEG_Z];

/// The boundary of the voxels, smoothed, in the order of `coords`.
fn boundary(coords: &[IVec3], grid: &Dense, h: f64, material: &(dyn Fn(IVec3) -> bool + Sync)) -> Vec<Element> {
    let mut raw = vec![DVec3::ZERO; grid.filled.len()];
    let mut on_boundary = Vec::new();
    for &c in coords {
        let a: DVec3 = AXES.iter().filter(|&&d| !grid.at(c + d)).map(|d| d.as_dvec3()).sum();
        if a != DVec3::ZERO {
            raw[grid.index(c)] = a * h * h;
            on_boundary.push(c);
        }
    }
    on_boundary
        .into_iter()
        .map(|c| {
            let a = raw[grid.index(c)];
            let mut sum = DVec3::ZERO;
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        // In the padded box: a boundary voxel's neighbours are.
                        let b = raw[grid.index(c + IVec3::new(dx, dy, dz))];
                        if b.dot(a) > 0.0 {
                            sum += b;
                        }
                    }
                }
            }
            // The direction is the neighbourhood's; the area is the voxel's
            // faces projected on it, which sums to a plane's area exactly.
            let normal = sum.normalize_or_zero();
            let exposed = || AXES.iter().filter(|&&d| !grid.at(c + d));
            let faces = exposed().map(|d| normal.dot(d.as_dvec3()).max(0.0)).sum::<f64>();
            let joint = 2 * exposed().filter(|&&d| material(c + d)).count() > exposed().count();
            Element { centre: c.as_dvec3(), area: normal * faces * h * h, joint }
        })
        .collect()
}

/// Up directions worth trying: the six grid directions, then the mean
/// normals of the largest groups of like normals (binned on the cube at
/// about 6°), largest first.
fn directions(elements: &[Element], groups: usize) -> Vec<DVec3> {
    let mut bins: std::collections::BTreeMap<(usize, i32, i32), (f64, DVec3)> = std::collections::BTreeMap::new();
    for e in elements {
        let n = e.area.normalize_or_zero();
        if n == DVec3::ZERO {
            continue;
        }
        let axis = n.abs().max_position();
        let face = 2 * axis + usize::from(n[axis] < 0.0);
        let (u, w) = (n[(axis + 1) % 3] / n[axis].abs(), n[(axis + 2) % 3] / n[axis].abs());
        let key = (face, (u * 10.0).round() as i32, (w * 10.0).round() as i32);
        let bin = bins.entry(key).or_insert((0.0, DVec3::ZERO));
        bin.0 += e.area.length();
        bin.1 += e.area;
    }
    let mut ranked: Vec<(f64, DVec3)> = bins.into_values().collect();
    ranked.sort_by(|a, b| b.0.total_cmp(&a.0));
    AXES.iter().map(|a| a.as_dvec3()).chain(ranked.iter().take(groups).filter_map(|b| b.1.try_normalize())).collect()
}

/// The estimate for the voxels `coords` (one module) of a grid `frame`,
/// with the print model's settings; `material` tells the element's voxels
/// (of any module), so that the module's joints are known (a joint is cut
/// planar, an outer face is as flat as the element).
pub fn fast_estimate(
    coords: &[IVec3],
    frame: &GridFrame,
    params: &PrintParams,
    material: &(dyn Fn(IVec3) -> bool + Sync),
) -> Option<FastPrint> {
    if coords.is_empty() {
        return None;
    }
    let h = frame.voxel_size;
    let grid = Dense::new(coords);
    let elements = boundary(coords, &grid, h, material);
    // The least print time, cavity support and all: the least of smooth
    // figures moves smoothly as the agents move voxels, where the exact
    // order's precedence (no cavity support first, a face before a cut)
    // would jump between candidates on the staircase's noise.
    let mut best: Option<CastFigures> = None;
    for up in directions(&elements, 8) {
        let candidate = score(&elements, &grid, up, h, params);
        if best.as_ref().is_none_or(|b| candidate.print_time_h < b.print_time_h) {
            best = Some(candidate);
        }
    }
    let mut figures = best?;
    figures.up = (frame.rotation * DVec3::from_array(figures.up)).to_array();
    Some(FastPrint {
        figures,
        support_volume_m3: figures.cavity_support_m3 + figures.outside_support_m3,
        wall_path_m: figures.wall_path_m,
        print_path_m: figures.wall_path_m + figures.support_path_m,
        height_m: figures.height_m,
    })
}

/// Voxels from `start` (voxel units) along `step` while `filled(voxel)`
/// says so, at most `limit`.
fn run_length(grid: &Dense, start: DVec3, step: DVec3, filled: bool, limit: usize) -> usize {
    (1..=limit).take_while(|&k| grid.at((start + step * k as f64).round().as_ivec3()) == filled).count()
}

fn score(elements: &[Element], grid: &Dense, up: DVec3, h: f64, params: &PrintParams) -> CastFigures {
    let heights: Vec<f64> = elements.iter().map(|e| e.centre.dot(up)).collect();
    let top = heights.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let bottom = heights.iter().copied().fold(f64::INFINITY, f64::min);
    // A plane's staircase spans one voxel step along up.
    let reach = up.abs().max_element() + 1e-9;
    // The voxels of a planar joint lie within a few voxels of its plane
    // (the labels are the agents', not a plane's), their normals scattered
    // by the staircase.
    let band = |e: &Element| if e.joint { POUR_BAND } else { 2.0 * reach };
    let on_top: Vec<bool> = elements
        .iter()
        .zip(&heights)
        .map(|(e, &z)| {
            let facing = e.area.normalize_or_zero().dot(up);
            // The element's own surface must be flat to a voxel's staircase.
            let spread = if e.joint { POUR_SPREAD_DEG } else { FLAT_SPREAD_DEG };
            z >= top - band(e) && facing >= spread.to_radians().cos()
        })
        .collect();
    // Its area: the band's projection on the plane, edges and all; it is
    // a face when most of that is flat (the crest of a gentle curve is not).
    let (mut face_area, mut flat_area) = (0.0, 0.0);
    for ((e, &z), &t) in elements.iter().zip(&heights).zip(&on_top) {
        if z >= top - band(e) {
            face_area += e.area.dot(up).max(0.0);
        }
        if t {
            flat_area += e.area.dot(up).max(0.0);
        }
    }
    let face = face_area >= params.cast.min_pour_face_m2 && flat_area >= FLAT_SHARE * face_area;
    // A cut takes off the top layer of voxels.
    let poured: Vec<bool> = if face { on_top } else { heights.iter().map(|&z| z > top - 0.5).collect() };
    let sin_limit = params.overhang_angle_deg.to_radians().sin();
    // A smoothed normal at an edge points between its faces: a ceiling
    // only where clearly flatter than the limit.
    let sin_ceiling = (params.overhang_angle_deg + CEILING_MARGIN_DEG).min(90.0).to_radians().sin();
    let limit = ((top - bottom) as usize).saturating_add(2);
    let (mut crossing, mut outside, mut cavity) = (0.0, 0.0, 0.0);
    for ((e, &z), &p) in elements.iter().zip(&heights).zip(&poured) {
        if p {
            continue;
        }
        let (a, n) = (e.area.length(), e.area.normalize_or_zero());
        let nz = n.dot(up);
        crossing += a * (1.0 - nz * nz).max(0.0).sqrt();
        if -nz > sin_limit {
            // Down to the module below or the plate, from the surface half a voxel out.
            let to_plate = z - bottom;
            let empty = run_length(grid, e.centre, -up, false, limit) as f64;
            outside += a * -nz * empty.min(to_plate) * h;
        } else if nz > sin_ceiling && !(face && z >= top - band(e)) {
            // (Facing up in the pour face's band: its rim, open.)
            // Through the module to its floor.
            cavity += a * nz * (run_length(grid, e.centre, -up, true, limit) as f64 + 1.0) * h;
        }
    }
    let printer = &params.printer;
    let wall = 2.0 * crossing / printer.layer_height_m * printer.walls as f64;
    let cut = if face { 0.0 } else { params.shell.opening_depth() };
    let height = (top - bottom + 1.0) * h - cut + params.shell.wall_thickness_m;
    let support_path =
        (cavity + outside) * printer.support_density / (printer.extrusion_width_m * printer.layer_height_m);
    let layers = (height / printer.layer_height_m).ceil();
    let seconds = (wall + support_path) / printer.speed_m_s
        + layers * (params.cast.layer_change_s + 2.0 * params.cast.travel_per_contour_s);
    let path = wall + support_path;
    CastFigures {
        up: up.to_array(),
        pour_face: PourFace {
            kind: if face { PourKind::ModuleFace } else { PourKind::Cut },
            area_m2: if face { face_area } else { 0.0 },
            tilt_deg: 0.0,
            height_m: 0.0,
            cap_volume_m3: 0.0,
        },
        cavity_support_m3: cavity,
        outside_support_m3: outside,
        wall_path_m: wall,
        support_path_m: support_path,
        print_time_h: seconds / 3600.0,
        material_kg: path * printer.extrusion_width_m * printer.layer_height_m * printer.material_density_kg_m3,
        height_m: height,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn block(n: IVec3) -> Vec<IVec3> {
        (0..n.x).flat_map(|x| (0..n.y).flat_map(move |y| (0..n.z).map(move |z| IVec3::new(x, y, z)))).collect()
    }

    #[test]
    fn a_block_is_poured_through_a_face_with_walls_on_its_sides() {
        let params = PrintParams::default();
        let frame = GridFrame::axis_aligned(0.05, DVec3::ZERO);
        // 1.0 × 0.8 × 0.4 m: poured through its largest face, it is lowest
        // and its sides give the least wall.
        let f = fast_estimate(&block(IVec3::new(20, 16, 8)), &frame, &params, &|_| false).unwrap();
        eprintln!("{f:?}");
        let sides = 2.0 * (1.0 + 0.8) * 0.4;
        let expected = 2.0 * sides / params.printer.layer_height_m;
        assert_eq!(f.figures.pour_face.kind, PourKind::ModuleFace);
        assert!((f.figures.up[2].abs() - 1.0).abs() < 1e-9, "{:?}", f.figures.up);
        assert!((f.figures.pour_face.area_m2 - 0.8).abs() < 0.05, "{:?}", f.figures.pour_face);
        assert!((f.wall_path_m / expected - 1.0).abs() < 0.05, "walls {} against {expected}", f.wall_path_m);
        assert!(f.support_volume_m3 < 1e-12, "{f:?}");
    }
}
