//! Demouldable formwork: the opened shell cut into parts that draw off the
//! cured module, with flanges and bolt holes along the parting planes, each
//! part oriented, supported and sliced for printing on its own.
//!
//! **Input → output:** a [`super::PrintedModule`]'s module and unwelded
//! opened shell (print coordinates) and [`PrintParams`] → [`Demoulding`]:
//! the [`Parting`] ([`choose_parting`]) and, when it releases the module,
//! its parts. Each part is the shell plus the flanges, intersected with
//! one convex cell (a box cut by the cell's boundary planes; a neighbour's
//! cell uses the complement of the same half-space, so the parts partition
//! the shell exactly); a cell's material in several pieces gives one part
//! per piece, with the cell's draw direction. A flange between cells i and
//! j is the module's offset by the wall and the flange width, within the
//! flange thickness of their plane, where i and j lead the other cells and
//! a millimetre below the opening, minus the module; bolt holes cross it along the
//! plane's normal, spaced along the middle of its rim.
//!
//! Each part prints on whichever of its cast pose or one of its parting
//! faces down needs the least support (first found among equals), on the
//! plate at the origin. Where no parting releases the module within the
//! maximum parts, there are no parts: the one-piece shell is lost formwork
//! and the undercut area is reported.

use super::parting::{choose_parting, FormworkParams, Parting, PartsMode};
use super::{print_path, PrintParams, PrintPath, SupportEstimate, PRINT_FILE_SCALE};
use crate::foundation::error::Result;
use crate::foundation::mesh::Mesh;
use crate::foundation::solid::Solid;
use glam::{DMat3, DQuat, DVec2, DVec3};

/// One part of a module's formwork.
pub struct FormworkPart {
    /// The cell it came from.
    pub cell: usize,
    /// Direction it is drawn off the module in, in the module's print
    /// (cast) frame.
    pub draw_direction: DVec3,
    /// The part in the cast frame, metres.
    pub cast: Mesh,
    /// The part on the plate in its own print orientation, metres.
    pub mesh: Mesh,
    /// Cast frame → its print orientation: rotation, then translation.
    pub rotation: DMat3,
    /// See `rotation`.
    pub translation: DVec3,
    /// Its volume, m³.
    pub volume_m3: f64,
    /// Its supports in print orientation.
    pub support: SupportEstimate,
    /// Its print path, time and material.
    pub path: PrintPath,
}

/// A module's formwork in parts, or why it stays in one piece.
pub struct Demoulding {
    /// The draw directions and cells chosen.
    pub parting: Parting,
    /// The parts; empty when the shell stays in one piece.
    pub parts: Vec<FormworkPart>,
    /// True when the parts release the module.
    pub demouldable: bool,
    /// The opened shell's volume, m³.
    pub shell_volume_m3: f64,
    /// The flanges' volume beyond the shell (bolt holes taken out), m³.
    pub flange_volume_m3: f64,
    /// Bolt holes through the flanges.
    pub bolt_holes: usize,
}

impl Demoulding {
    /// Σ of the parts' print paths, m.
    pub fn print_path_m(&self) -> f64 {
        self.parts.iter().map(|p| p.path.print_path_m).sum()
    }
}

/// How far under the opening the flanges end, m.
const FLANGE_BELOW_OPENING_M: f64 = 0.001;

/// Pieces lighter than this are slivers of the cuts, m³ (a cubic millimetre).
pub(crate) const SLIVER_M3: f64 = 1e-9;

/// The parts of `shell` (opened, print coordinates, not welded) around
/// `module` (print coordinates); `module_offset` grows the module by a
/// distance in its own coordinates, placed in print coordinates (the
/// flanges' outer rim).
pub fn demould(
    module: &Mesh,
    shell: &Solid,
    module_offset: impl FnOnce(f64) -> Result<Solid>,
    params: &PrintParams,
) -> Result<Demoulding> {
    let fw = &params.formwork;
    let shell_mesh = shell.to_mesh()?;
    let bounds = shell_mesh.bounds().expect("a non-empty shell");
    let top_z = bounds.max.z;
    let limits = FormworkParams { max_parts: if fw.parts == PartsMode::One { 1 } else { fw.max_parts }, ..*fw };
    let parting = choose_parting(module, top_z, &limits);
    let shell_volume_m3 = shell.volume();
    let mut out = Demoulding {
        demouldable: parting.releases(),
        parting,
        parts: Vec::new(),
        shell_volume_m3,
        flange_volume_m3: 0.0,
        bolt_holes: 0,
    };
    if !out.demouldable || fw.parts == PartsMode::One {
        return Ok(out);
    }
    let k = out.parting.directions.len();
    let centre = 0.5 * (bounds.min + bounds.max);
    let reach = 2.0 * bounds.diagonal() + 1.0;
    let mut mould = shell.try_clone()?;
    if k > 1 && fw.flange_width_m > 0.0 && fw.flange_thickness_m > 0.0 {
        let rim = module_offset(params.shell.wall_thickness_m + fw.flange_width_m)?;
        let module_solid = Solid::from_mesh(module, "module")?;
        // A millimetre under the opening: level with it, the flange would
        // meet the shell's rim and the pour face's edge in lines.
        let below = slab(DVec3::Z, bounds.min.z - reach, top_z - FLANGE_BELOW_OPENING_M, centre, reach)?;
        let mut flanges: Option<Solid> = None;
        for i in 0..k {
            for j in i + 1..k {
                let Some(flange) = flange(&out.parting, i, j, &rim, &below, &module_solid, centre, reach, params)?
                else {
                    continue;
                };
                out.bolt_holes += flange.1;
                flanges = Some(match flanges {
                    None => flange.0,
                    Some(f) => f.union(&flange.0, "flanges")?,
                });
            }
        }
        if let Some(f) = flanges {
            let beyond = f.boolean(shell, crate::foundation::solid::BooleanOp::Difference)?;
            out.flange_volume_m3 = beyond.map_or(0.0, |b| b.volume());
            mould = mould.union(&f, "formwork with flanges")?;
        }
    }
    // (cell, piece) in cell order, each cell's pieces largest first.
    let mut pieces: Vec<(usize, Solid)> = Vec::new();
    for i in 0..k {
        let piece = if k == 1 {
            Some(mould.try_clone()?)
        } else {
            match cell(&out.parting, i, centre, reach)? {
                Some(c) => mould.boolean(&c, crate::foundation::solid::BooleanOp::Intersection)?,
                None => None,
            }
        };
        let Some(piece) = piece else { continue };
        pieces.extend(piece.components()?.into_iter().filter(|c| c.volume() >= SLIVER_M3).map(|c| (i, c)));
    }
    for (i, piece) in join_crumbs(pieces, CRUMB_FRACTION * mould.volume())? {
        out.parts.push(printed_part(&out.parting, i, piece, params)?);
    }
    Ok(out)
}

/// Pieces under this fraction of the mould's volume are crumbs that a cell
/// corner cuts off its part (seen: 8 mm³ beside a 90 mm module's parts,
/// which PrusaSlicer refuses to print: nothing of it in the first layer).
const CRUMB_FRACTION: f64 = 1e-3;

/// Each piece under `crumb` m³ joined to the first larger piece it makes one
/// piece with (they share a face across the parting plane); a crumb no
/// piece takes stays a part of its own. The order of the rest is kept.
fn join_crumbs(pieces: Vec<(usize, Solid)>, crumb: f64) -> Result<Vec<(usize, Solid)>> {
    let (crumbs, mut kept): (Vec<_>, Vec<_>) = pieces.into_iter().partition(|(_, p)| p.volume() < crumb);
    for (i, c) in crumbs {
        let mut host = None;
        for (h, (_, p)) in kept.iter().enumerate() {
            let joined = p.union(&c, "a formwork part and a crumb beside it")?;
            if joined.component_count()? == 1 {
                host = Some((h, joined));
                break;
            }
        }
        match host {
            Some((h, joined)) => kept[h].1 = joined,
            None => kept.push((i, c)),
        }
    }
    Ok(kept)
}

/// A right-handed frame with `n` as its third axis.
fn frame(n: DVec3) -> (DVec3, DVec3) {
    let (u, v) = n.any_orthonormal_pair();
    if u.cross(v).dot(n) > 0.0 {
        (u, v)
    } else {
        (v, u)
    }
}

/// The box {lo ≤ n·x ≤ hi} within `reach` of `centre` across.
fn slab(n: DVec3, lo: f64, hi: f64, centre: DVec3, reach: f64) -> Result<Solid> {
    let (u, v) = frame(n);
    let base = centre - n * n.dot(centre);
    let local = crate::foundation::shapes::box_mesh(DVec3::new(-reach, -reach, lo), DVec3::new(reach, reach, hi));
    Solid::from_mesh(&local.map_positions(|p| base + u * p.x + v * p.y + n * p.z), "parting half-space")
}

/// The half-space of cell `i` against cell `j` (the lower index's side is
/// built, the other is its complement in the same box).
fn side(parting: &Parting, i: usize, j: usize, centre: DVec3, reach: f64) -> Result<Solid> {
    let (a, b) = (i.min(j), i.max(j));
    let (n, c) = parting.boundary(a, b);
    let lead = slab(n, c, n.dot(centre) + reach, centre, reach)?;
    if i == a {
        return Ok(lead);
    }
    let all = slab(n, n.dot(centre) - reach, n.dot(centre) + reach, centre, reach)?;
    all.difference(&lead, "parting half-space")
}

/// Cell `i` within the box; `None` when it is empty there.
fn cell(parting: &Parting, i: usize, centre: DVec3, reach: f64) -> Result<Option<Solid>> {
    let mut cell: Option<Solid> = None;
    for j in (0..parting.directions.len()).filter(|&j| j != i) {
        let s = side(parting, i, j, centre, reach)?;
        cell = match cell {
            None => Some(s),
            Some(c) => match c.boolean(&s, crate::foundation::solid::BooleanOp::Intersection)? {
                Some(c) => Some(c),
                None => return Ok(None),
            },
        };
    }
    Ok(cell)
}

/// The flange between cells `i` and `j` with its bolt holes, and the
/// holes' count; `None` when the cells do not meet on the formwork.
#[allow(clippy::too_many_arguments)]
fn flange(
    parting: &Parting,
    i: usize,
    j: usize,
    rim: &Solid,
    below: &Solid,
    module: &Solid,
    centre: DVec3,
    reach: f64,
    params: &PrintParams,
) -> Result<Option<(Solid, usize)>> {
    use crate::foundation::solid::BooleanOp::{Difference, Intersection};
    let fw = &params.formwork;
    let (n, c) = parting.boundary(i, j);
    let t = fw.flange_thickness_m;
    let mut region = slab(n, c - t, c + t, centre, reach)?.intersection(below, "flange")?;
    // Where i and j lead the other cells, grown by the flange thickness:
    // flanges that meet at a corner overlap there instead of touching along
    // an edge (the cells cut them apart again).
    for m in (0..parting.directions.len()).filter(|&m| m != i && m != j) {
        for lead in [i, j] {
            let (n, c) = parting.boundary(lead, m);
            let grown = slab(n, c - t, n.dot(centre) + reach, centre, reach)?;
            match region.boolean(&grown, Intersection)? {
                Some(r) => region = r,
                None => return Ok(None),
            }
        }
    }
    let Some(f) = rim.boolean(&region, Intersection)? else { return Ok(None) };
    let Some(mut f) = f.boolean(module, Difference)? else { return Ok(None) };
    let mut holes = 0;
    if fw.bolt_diameter_m > 0.0 {
        let centres = bolt_centres(&f, module, n, c, params)?;
        let (u, v) = frame(n);
        for p in &centres {
            let disc = crate::foundation::shapes::circle(DVec2::ZERO, 0.5 * fw.bolt_diameter_m, 16);
            let height = 2.0 * t + 0.002;
            let bolt = Solid::extrude(&[disc], height, 0, 0.0, DVec2::ONE)?.to_mesh()?;
            let base = *p - n * (0.5 * height);
            let bolt = bolt.map_positions(|q| base + u * q.x + v * q.y + n * q.z);
            if let Some(rest) = f.boolean(&Solid::from_mesh(&bolt, "bolt hole")?, Difference)? {
                f = rest;
                holes += 1;
            }
        }
    }
    Ok(Some((f, holes)))
}

/// Where bolts cross the flange `f` on the plane n·x = c: along its
/// section's outline every spacing, moved half the flange width inward,
/// kept where the hole clears the flange's edges and the module by a
/// margin and lies a spacing from the holes already placed.
fn bolt_centres(f: &Solid, module: &Solid, n: DVec3, c: f64, params: &PrintParams) -> Result<Vec<DVec3>> {
    let fw = &params.formwork;
    let (u, v) = frame(n);
    // Into the plane's frame: x → (u, v, n) coordinates, so the plane is z = c.
    let to_local = DMat3::from_cols(u, v, n).transpose();
    let map = glam::DAffine3 { matrix3: to_local, translation: DVec3::ZERO };
    let loops = f.transformed(&map)?.slice(c)?;
    let module_loops = module.transformed(&map)?.slice(c)?;
    let r = 0.5 * fw.bolt_diameter_m;
    let margin = 0.0015;
    let mut kept: Vec<DVec2> = Vec::new();
    for ring in &loops {
        let m = ring.len();
        if m < 3 {
            continue;
        }
        let mut walked = 0.0;
        let mut next = 0.5 * fw.bolt_spacing_m;
        for e in 0..m {
            let (a, b) = (ring[e], ring[(e + 1) % m]);
            let len = a.distance(b);
            while next <= walked + len && len > 0.0 {
                let along = (b - a) / len;
                let p = a + along * (next - walked) + along.perp() * (0.5 * fw.flange_width_m);
                next += fw.bolt_spacing_m;
                let clear_edges = distance_to_loops(p, &loops) >= r + margin && inside(p, &loops);
                let clear_module = distance_to_loops(p, &module_loops) >= params.shell.wall_thickness_m + r + margin;
                if clear_edges && clear_module && kept.iter().all(|q| q.distance(p) >= 0.8 * fw.bolt_spacing_m) {
                    kept.push(p);
                }
            }
            walked += len;
        }
    }
    Ok(kept.into_iter().map(|p| u * p.x + v * p.y + n * c).collect())
}

fn distance_to_loops(p: DVec2, loops: &[Vec<DVec2>]) -> f64 {
    let mut best = f64::INFINITY;
    for ring in loops {
        for e in 0..ring.len() {
            let (a, b) = (ring[e], ring[(e + 1) % ring.len()]);
            let ab = b - a;
            let s = ((p - a).dot(ab) / ab.length_squared().max(1e-300)).clamp(0.0, 1.0);
            best = best.min(p.distance(a + ab * s));
        }
    }
    best
}

/// Even-odd containment in the loops.
fn inside(p: DVec2, loops: &[Vec<DVec2>]) -> bool {
    let mut odd = false;
    for ring in loops {
        for e in 0..ring.len() {
            let (a, b) = (ring[e], ring[(e + 1) % ring.len()]);
            if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x) {
                odd = !odd;
            }
        }
    }
    odd
}

/// Part `component` of cell `i`: its print orientation (of the cast pose
/// and its parting faces down, one the build volume holds, then the least
/// support), supports and path.
fn printed_part(parting: &Parting, i: usize, component: Solid, params: &PrintParams) -> Result<FormworkPart> {
    let cast = component.to_mesh()?;
    let volume_m3 = component.volume();
    // Parting face on plane (i, j) faces −n: turn n up to put it down.
    let mut poses = vec![DMat3::IDENTITY];
    for j in (0..parting.directions.len()).filter(|&j| j != i) {
        let (n, _) = parting.boundary(i, j);
        poses.push(DMat3::from_quat(DQuat::from_rotation_arc(n, DVec3::Z)));
    }
    // Poses the build volume holds come first.
    let volume = params.printer.build_volume_m;
    let fits = |m: &Mesh| m.bounds().is_some_and(|b| (0..3).all(|a| b.size()[a] <= volume[a]));
    let mut best: Option<(DMat3, Mesh, SupportEstimate, bool)> = None;
    for rotation in poses {
        let turned = cast.map_positions(|p| rotation * p);
        let support =
            params.support_model(&turned).estimate(DVec3::NEG_Z, params.overhang_angle_deg, params.support_spacing_m);
        let fit = fits(&turned);
        let better = best.as_ref().is_none_or(|(_, _, b, b_fit)| {
            let less = support.support_volume_m3 < b.support_volume_m3 - 1e-3 * b.support_volume_m3 - 1e-12;
            (fit, less) > (*b_fit, false)
        });
        if better {
            best = Some((rotation, turned, support, fit));
        }
    }
    let (rotation, turned, support, _) = best.expect("the cast pose at least");
    let low = turned.bounds().expect("a non-empty part").min;
    let translation = -low;
    let placed = turned.map_positions(|p| p + translation);
    let mesh = placed.welded_to_single_precision(PRINT_FILE_SCALE).unwrap_or(placed);
    let solid = Solid::from_mesh(&mesh, "formwork part")?;
    let (_, columns) = params.support_model(&mesh).columns_where(
        DVec3::NEG_Z,
        params.overhang_angle_deg,
        params.support_spacing_m,
        |_| true,
    );
    let path = print_path(&solid, &columns, &params.printer, &params.cast)?;
    Ok(FormworkPart {
        cell: i,
        draw_direction: parting.directions[i],
        cast,
        mesh,
        rotation,
        translation,
        volume_m3,
        support,
        path,
    })
}
