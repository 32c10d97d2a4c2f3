//! Standard elements divided by planes, the way BIM tools' "divide parts"
//! does: equal bays along the element's own (minimum bounding box) axes,
//! as few as the limits allow.
//!
//! The element's longest and middle box axes are split into equal parts,
//! never its thickness: first enough parts that no bay is longer than the
//! largest dimension, then, while a piece is heavier than the crane
//! allows, one more part along the axis whose bays are longest. Each piece
//! is the element ∩ its bay (Manifold, exact); a bay holding several
//! separate pieces of material gives one module per piece.

use super::modules::ModuleFigures;
use crate::foundation::error::{Error, Result};
use crate::foundation::mbb::{minimum_bounding_box, MbbParams, OrientedBox};
use crate::foundation::mesh::Mesh;
use crate::foundation::solid::Solid;
use crate::stages::agents::Limits;
use glam::{DAffine3, DVec3};

/// The pieces of a standard element and how it was divided.
pub struct Division {
    /// Bays along the box's three axes (longest first).
    pub bays: [usize; 3],
    /// The pieces, ordered by bay (longest axis fastest).
    pub pieces: Vec<Solid>,
}

/// Most bays before the division gives up.
const MAX_PIECES: usize = 10_000;

/// Divides `element` (with its minimum bounding box `mbb`) into pieces
/// within `limits` at `density_kg_m3`. A piece lighter than the minimum
/// mass is kept (a standard element may simply be small); the report says so.
pub fn divide_standard(
    element: &Mesh,
    mbb: &OrientedBox,
    limits: &Limits,
    density_kg_m3: f64,
    name: &str,
) -> Result<Division> {
    let solid = Solid::from_mesh(element, name)?;
    let e = mbb.extents;
    let mut bays = [
        (e.x / limits.max_dimension_m).ceil().max(1.0) as usize,
        (e.y / limits.max_dimension_m).ceil().max(1.0) as usize,
        1,
    ];
    let longer_bays = |b: &[usize; 3]| if e.x / b[0] as f64 >= e.y / b[1] as f64 { 0 } else { 1 };
    // At least as many pieces as the mass needs, before cutting anything.
    let needed = (solid.volume() * density_kg_m3 / limits.max_mass_kg).ceil();
    while ((bays[0] * bays[1]) as f64) < needed && bays[0] * bays[1] < MAX_PIECES {
        let axis = longer_bays(&bays);
        bays[axis] += 1;
    }
    loop {
        let pieces = cut_bays(&solid, mbb, bays, name)?;
        let heaviest = pieces.iter().map(|p| p.volume() * density_kg_m3).fold(0.0, f64::max);
        if heaviest <= limits.max_mass_kg {
            return Ok(Division { bays, pieces });
        }
        let axis = longer_bays(&bays);
        bays[axis] += 1;
        if bays[0] * bays[1] > MAX_PIECES {
            return Err(Error::TooHeavy {
                element: name.to_string(),
                max_mass_kg: limits.max_mass_kg,
                max_pieces: MAX_PIECES,
            });
        }
    }
}

/// The element cut at equal bays along the box axes.
fn cut_bays(solid: &Solid, mbb: &OrientedBox, bays: [usize; 3], name: &str) -> Result<Vec<Solid>> {
    let half = mbb.extents / 2.0;
    // Outer bays reach well past the element, so no cut face is coplanar with its own.
    let pad = mbb.extents.max_element() + 1.0;
    let to_world = DAffine3 { matrix3: mbb.axes, translation: mbb.center };
    let edge = |axis: usize, i: usize| -> f64 {
        let n = bays[axis];
        if i == 0 {
            -half[axis] - pad
        } else if i == n {
            half[axis] + pad
        } else {
            -half[axis] + mbb.extents[axis] * i as f64 / n as f64
        }
    };
    let mut pieces = Vec::new();
    for k in 0..bays[2] {
        for j in 0..bays[1] {
            for i in 0..bays[0] {
                let min = DVec3::new(edge(0, i), edge(1, j), edge(2, k));
                let max = DVec3::new(edge(0, i + 1), edge(1, j + 1), edge(2, k + 1));
                let bay = crate::foundation::shapes::box_mesh(min, max).map_positions(|p| to_world.transform_point3(p));
                let piece = solid.intersection(&Solid::from_mesh(&bay, "bay")?, &format!("{name}: bay {i},{j},{k}"))?;
                if piece.is_empty() {
                    continue;
                }
                let mut parts = piece.components()?;
                // Largest first, so the order does not depend on Manifold's
                // (equal volumes: by the lowest corner).
                let corner =
                    |s: &Solid| s.to_mesh().ok().and_then(|m| m.bounds()).map_or([0.0; 3], |b| b.min.to_array());
                parts.sort_by(|a, b| {
                    b.volume()
                        .total_cmp(&a.volume())
                        .then_with(|| corner(a).partial_cmp(&corner(b)).unwrap_or(std::cmp::Ordering::Equal))
                });
                pieces.extend(parts);
            }
        }
    }
    Ok(pieces)
}

/// Mass, box dimensions and the limits check of a piece.
pub fn piece_figures(piece: &Solid, density_kg_m3: f64, limits: &Limits) -> Result<ModuleFigures> {
    let mesh = piece.to_mesh()?;
    let mbb = minimum_bounding_box(&mesh.positions, &MbbParams::default())?;
    Ok(ModuleFigures::new(piece.volume(), density_kg_m3, mbb.extents, limits))
}
