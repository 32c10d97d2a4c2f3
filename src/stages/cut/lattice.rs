//! The fine lattice's shared layout: where a fine cell sits in its coarse
//! cell's block of labels, and how wide a packed lattice coordinate is.
//! Refined labels, cutters and the surface conforming all agree on these.

use glam::IVec3;

/// Bits per packed coordinate (two for the direction, three coordinates:
/// 62 bits): lattice coordinates lie within ±2^19, which
/// [`super::RefinedLabels::refined`] checks.
pub(crate) const COORD_BITS: u32 = 20;

/// Index of fine cell `q` (local coordinates, each in `0..r`) in its
/// coarse cell's block of `r³` labels: x-major, then y, then z.
pub(crate) fn fine_index(q: IVec3, r: i32) -> usize {
    ((q.x * r + q.y) * r + q.z) as usize
}
