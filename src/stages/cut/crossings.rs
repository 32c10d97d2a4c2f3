//! Where a moved cutter crosses itself: the triangles of one closed mesh
//! that pass through one another after some of their vertices moved.
//!
//! **Input → output:** one cutter's triangles (index space, about one
//! lattice unit each) and which of them moved → the triangles in a proper
//! crossing ([`triangles_cross`]), found through a hash of unit cells.
//! Only pairs with a moved triangle are tested: the lattice cutter the
//! moves started from crosses itself nowhere.

use crate::foundation::predicates::triangles_cross;
use glam::{DVec3, IVec3};
use rustc_hash::FxHashMap as HashMap;

/// Indices of the triangles that cross another of `triangles` (at least
/// one of the two `moved`, and one `counted`), sorted.
pub(crate) fn crossing_triangles(triangles: &[[DVec3; 3]], moved: &[bool], counted: &[bool]) -> Vec<usize> {
    let cells = |t: &[DVec3; 3]| {
        let lo = t.iter().fold(DVec3::INFINITY, |m, p| m.min(*p)).floor().as_ivec3();
        let hi = t.iter().fold(DVec3::NEG_INFINITY, |m, p| m.max(*p)).floor().as_ivec3();
        (lo.x..=hi.x)
            .flat_map(move |x| (lo.y..=hi.y).flat_map(move |y| (lo.z..=hi.z).map(move |z| IVec3::new(x, y, z))))
    };
    // Only the cells the tested triangles reach are hashed.
    let mut grid: HashMap<IVec3, Vec<u32>> = HashMap::default();
    for (_, t) in triangles.iter().enumerate().filter(|(i, _)| moved[*i]) {
        for c in cells(t) {
            grid.entry(c).or_default();
        }
    }
    for (i, t) in triangles.iter().enumerate() {
        for c in cells(t) {
            if let Some(list) = grid.get_mut(&c) {
                list.push(i as u32);
            }
        }
    }
    let mut out = Vec::new();
    for (i, t) in triangles.iter().enumerate().filter(|(i, _)| moved[*i]) {
        let mut near: Vec<u32> = cells(t).filter_map(|c| grid.get(&c)).flatten().copied().collect();
        near.sort_unstable();
        near.dedup();
        for j in near
            .into_iter()
            .map(|j| j as usize)
            .filter(|&j| j != i && (j > i || !moved[j]) && (counted[i] || counted[j]))
        {
            if triangles_cross(*t, triangles[j]) {
                out.extend([i, j]);
            }
        }
    }
    out.sort_unstable();
    out.dedup();
    out
}
