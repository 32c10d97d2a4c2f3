//! Exact module extraction with Manifold: element ∩ cutter, then every
//! stray piece of a module joined to a neighbour.

use crate::foundation::error::Result;
use crate::foundation::mesh::Mesh;
use crate::foundation::solid::Solid;
use glam::DVec3;
use rayon::prelude::*;
use std::collections::{HashMap, HashSet};

/// The modules cut from an element, and how they were finished.
pub struct CutModules {
    /// One solid per cluster, in cluster order; each one connected piece.
    pub solids: Vec<Solid>,
    /// Pieces that were cut off their own module and joined to a neighbour.
    pub reassigned_fragments: usize,
    /// Vertices merged because single precision cannot tell them apart.
    pub welded_vertices: usize,
}

/// The modules: element ∩ each cutter, exact, then every piece a module has
/// beyond its largest joined to the neighbouring module it shares most
/// interface vertices with. A module whose cutter misses the element is an
/// error naming it.
pub fn extract_modules(element: &Mesh, cutters: &[Mesh], name: &str) -> Result<CutModules> {
    finish_modules(element, intersect_all(element, cutters, &(0..cutters.len()).collect::<Vec<_>>(), name)?)
}

/// element ∩ cutter `i` for each `i` of `which`, in parallel.
pub(crate) fn intersect_all(element: &Mesh, cutters: &[Mesh], which: &[usize], name: &str) -> Result<Vec<Solid>> {
    // The element is converted once; its copies share Manifold's mesh. The
    // cutters are converted in parallel, so Manifold numbers them in no
    // fixed order: its numbers only tell meshes apart, and `to_mesh` puts
    // every result in canonical order.
    let solid = Solid::from_mesh(element, name)?;
    let copies = which.iter().map(|_| solid.try_clone()).collect::<Result<Vec<_>>>()?;
    copies
        .into_par_iter()
        .zip(which.par_iter())
        .map(|(element, &i)| {
            element.intersection(
                &Solid::from_mesh(&cutters[i], &format!("{name}: module {i} cutter"))?,
                &format!("{name}: module {i}"),
            )
        })
        .collect()
}

/// Welding and the solid-level fragment join, after the cuts.
pub(crate) fn finish_modules(element: &Mesh, cut: Vec<Solid>) -> Result<CutModules> {
    // Not Manifold's simplification (SetTolerance): it is not deterministic
    // from run to run and moves the designer's surface.
    let (solids, welded) = weld_single_precision(element, cut)?;
    let mut modules = reassign_fragments(solids)?;
    modules.welded_vertices = welded;
    modules.solids = modules.solids.into_iter().map(close_fins).collect::<Result<_>>()?;
    Ok(modules)
}

/// A module whose surface lies on itself (a fragment joined along a crack
/// of no volume) with the crack closed ([`Mesh::without_pinched_fins`]):
/// same volume and vertices, one sheet fewer. As it was if that would not
/// be one closed piece of the same volume.
fn close_fins(solid: Solid) -> Result<Solid> {
    let mesh = solid.to_mesh()?;
    if mesh_self_contacts(&mesh) == 0 {
        return Ok(solid);
    }
    let Some(closed) = mesh.without_pinched_fins() else { return Ok(solid) };
    if closed.piece_count() != mesh.piece_count() {
        return Ok(solid);
    }
    match Solid::from_mesh(&closed, "a module with a crack closed") {
        Ok(s) if (s.volume() - solid.volume()).abs() <= 1e-12 * solid.volume().abs().max(1e-9) => Ok(s),
        _ => Ok(solid),
    }
}

/// Merges the vertices of every module that single precision cannot tell
/// apart (the ends of edges far below a micrometre, which intersections
/// leave where a cutter passes close to an element vertex), so modules
/// survive STL files and slicers. Each merged group moves to one position
/// shared by all modules (an element vertex where the group has one), so
/// interfaces still coincide; vertices of different modules only rounding
/// apart ([`same_point`]) stay where they are. A module whose merge would
/// not be a closed 2-manifold (its surface really touches itself there)
/// stays as it was.
/// Returns the modules and how many vertices were merged away.
fn weld_single_precision(element: &Mesh, solids: Vec<Solid>) -> Result<(Vec<Solid>, usize)> {
    let key = |p: &DVec3| p.as_vec3().to_array().map(f32::to_bits);
    let originals: HashSet<[u64; 3]> = element.positions.iter().map(|p| p.to_array().map(f64::to_bits)).collect();
    let (solids, meshes): (Vec<Solid>, Vec<Result<Mesh>>) = solids
        .into_par_iter()
        .map(|s| {
            let m = s.to_mesh();
            (s, m)
        })
        .unzip();
    let meshes = meshes.into_iter().collect::<Result<Vec<_>>>()?;
    // Every vertex by its single-precision key, in order of modules and
    // vertices (canonical order) within a key.
    let mut entries: Vec<([u32; 3], u32, u32)> = meshes
        .iter()
        .enumerate()
        .flat_map(|(m, mesh)| mesh.positions.iter().enumerate().map(move |(v, p)| (key(p), m as u32, v as u32)))
        .collect();
    entries.par_sort_unstable();
    let position = |&(_, m, v): &([u32; 3], u32, u32)| meshes[m as usize].positions[v as usize];
    // Keys whose vertices do not all coincide, or that one module has twice,
    // with their representative: the last element vertex among them if
    // any, else the first.
    let mut representative: HashMap<[u32; 3], DVec3> = HashMap::new();
    let mut moved = vec![false; meshes.len()];
    for group in entries.chunk_by(|a, b| a.0 == b.0) {
        let first = position(&group[0]);
        // Two vertices of one module merge (entries are sorted by module).
        let twice: Vec<u32> = group.windows(2).filter(|w| w[0].1 == w[1].1).map(|w| w[0].1).collect();
        if twice.is_empty() && group.iter().all(|e| same_point(position(e), first)) {
            continue;
        }
        let original = group.iter().rev().map(position).find(|p| originals.contains(&p.to_array().map(f64::to_bits)));
        let r = original.unwrap_or(first);
        representative.insert(group[0].0, r);
        // A module moves where its vertex is not the representative, or
        // where two of its vertices merge.
        twice.iter().for_each(|&m| moved[m as usize] = true);
        group.iter().filter(|e| !same_point(position(e), r)).for_each(|e| moved[e.1 as usize] = true);
    }
    let mut welded = 0;
    let mut out = Vec::with_capacity(solids.len());
    for ((solid, mesh), moved) in solids.into_iter().zip(meshes.iter()).zip(moved) {
        if !moved {
            out.push(solid);
            continue;
        }
        let merged = mesh.merged_by(|p| key(&p), |p| representative.get(&key(&p)).copied().unwrap_or(p));
        // Counted on the meshes: as solids, a module in pieces would be
        // decomposed twice.
        let keeps_shape = merged.is_closed_two_manifold() && merged.piece_count() == mesh.piece_count();
        match keeps_shape.then(|| Solid::from_mesh(&merged, "welded module")) {
            Some(Ok(w)) => {
                welded += mesh.positions.len() - merged.positions.len();
                out.push(w);
            }
            _ => out.push(solid),
        }
    }
    Ok((out, welded))
}

/// The largest volume two modules share, over every pair whose surfaces
/// touch (in parallel, each pair on its own copies).
pub(crate) fn largest_overlap(solids: &[Solid]) -> Result<f64> {
    let meshes = solids.iter().map(Solid::to_mesh).collect::<Result<Vec<_>>>()?;
    let slack = meshes.iter().filter_map(|m| m.bounds()).map(|b| b.diagonal()).fold(0.0, f64::max) * 1e-9;
    let pairs = crate::foundation::mesh::touching_pairs(&meshes, slack);
    let copies =
        pairs.iter().map(|&(i, j)| Ok((solids[i].try_clone()?, solids[j].try_clone()?))).collect::<Result<Vec<_>>>()?;
    let overlaps = copies
        .into_par_iter()
        .map(|(a, b)| Ok(a.intersection(&b, "two modules' overlap").map_or(0.0, |s| s.volume())))
        .collect::<Result<Vec<f64>>>()?;
    Ok(overlaps.into_iter().fold(0.0, f64::max))
}

/// Whether two vertices of different modules are one point computed twice:
/// two intersections that find where the same cutter edge crosses the same
/// element face round it a few units in the last place apart (1e-15 m at
/// 5 m). Left so: no file, figure or later boolean can tell them apart,
/// and moving them would rebuild most modules.
fn same_point(a: DVec3, b: DVec3) -> bool {
    (a - b).abs().max_element() <= ROUNDING * a.abs().max_element().max(1.0)
}

/// Relative distance [`same_point`] accepts: 45 units in the last place.
const ROUNDING: f64 = 1e-14;

/// Places where a solid's surface touches itself: distinct vertices at the
/// same position once rounded to single precision, as a single-precision
/// file (STL) would merge them into a non-manifold vertex or edge.
pub fn self_contacts(solid: &Solid) -> Result<usize> {
    Ok(mesh_self_contacts(&solid.to_mesh()?))
}

/// [`self_contacts`] of a solid's mesh.
fn mesh_self_contacts(mesh: &Mesh) -> usize {
    let mut seen = HashSet::with_capacity(mesh.positions.len());
    mesh.positions.iter().filter(|p| !seen.insert(p.as_vec3().to_array().map(f32::to_bits))).count()
}

/// Vertex positions in single precision, where neighbouring modules'
/// shared vertices coincide (see [`same_point`]).
fn vertex_keys(solid: &Solid) -> Result<HashSet<[u32; 3]>> {
    Ok(solid.to_mesh()?.positions.iter().map(|p| p.as_vec3().to_array().map(f32::to_bits)).collect())
}

/// Joins every piece of a module beyond its largest to a neighbour: the
/// other modules are ranked by how many of the piece's vertices they share,
/// and the first whose union with the piece is one connected solid (so they
/// touch across a face, not only along an edge) without [`self_contacts`]
/// takes it; failing that, the one whose union touches itself least. A piece no
/// neighbour can take stays with its module, which then reports two pieces.
fn reassign_fragments(modules: Vec<Solid>) -> Result<CutModules> {
    let mut keep = Vec::with_capacity(modules.len());
    let mut fragments = Vec::new();
    for (i, m) in modules.iter().enumerate() {
        let mut parts = m.components()?.into_iter();
        keep.push(parts.next().expect("a non-empty solid has a component"));
        fragments.extend(parts.map(|p| (i, p)));
    }
    if fragments.is_empty() {
        return Ok(CutModules { solids: keep, reassigned_fragments: 0, welded_vertices: 0 });
    }
    let mut keys = keep.iter().map(vertex_keys).collect::<Result<Vec<_>>>()?;
    let mut reassigned = 0;
    // A piece may only touch another piece that finds its home later: retry
    // until a pass places nothing.
    loop {
        let mut left = Vec::new();
        let before = fragments.len();
        for (owner, fragment) in fragments {
            let own = vertex_keys(&fragment)?;
            let mut ranked: Vec<(usize, usize)> =
                (0..keep.len()).filter(|&j| j != owner).map(|j| (own.intersection(&keys[j]).count(), j)).collect();
            ranked.retain(|&(shared, _)| shared > 0);
            ranked.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
            let mut placed = false;
            let mut fallback = None;
            for (_, j) in ranked {
                let joined = keep[j].union(&fragment, "joining a fragment")?;
                if joined.component_count()? != 1 {
                    continue;
                }
                let contacts = self_contacts(&joined)?;
                if fallback.as_ref().is_none_or(|f: &(usize, usize, Solid)| contacts < f.0) {
                    fallback = Some((contacts, j, joined));
                }
                if contacts == 0 {
                    break;
                }
            }
            // Joined where the surface does not touch itself if possible,
            // else where it touches itself least: one piece either way.
            if let Some((_, j, joined)) = fallback {
                keep[j] = joined;
                keys[j] = vertex_keys(&keep[j])?;
                reassigned += 1;
                placed = true;
            }
            if !placed {
                left.push((owner, fragment));
            }
        }
        let stuck = left.len() == before;
        fragments = left;
        if stuck || fragments.is_empty() {
            break;
        }
    }
    for (owner, fragment) in fragments {
        keep[owner] = keep[owner].union(&fragment, "keeping a fragment")?;
    }
    Ok(CutModules { solids: keep, reassigned_fragments: reassigned, welded_vertices: 0 })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::foundation::shapes::box_mesh;

    #[test]
    fn a_vertex_single_precision_cannot_tell_from_its_neighbours_moves_onto_it() {
        let a = box_mesh(DVec3::ZERO, DVec3::ONE);
        // The neighbour's corner at (1, 1, 1) is 1e-9 m off: the same point
        // in single precision.
        let mut b = box_mesh(DVec3::new(1.0, 0.0, 0.0), DVec3::new(2.0, 1.0, 1.0));
        let corner = b.positions.iter().position(|&p| p == DVec3::ONE).unwrap();
        b.positions[corner] = DVec3::new(1.0 + 1e-9, 1.0, 1.0);
        let element = box_mesh(DVec3::ZERO, DVec3::new(2.0, 1.0, 1.0));
        let solids = vec![Solid::from_mesh(&a, "a").unwrap(), Solid::from_mesh(&b, "b").unwrap()];
        let (out, welded) = weld_single_precision(&element, solids).unwrap();
        assert_eq!(welded, 0, "no vertex of one module merges with another of the same");
        let (ma, mb) = (out[0].to_mesh().unwrap(), out[1].to_mesh().unwrap());
        let sorted = |m: &Mesh| {
            let mut p: Vec<[u64; 3]> = m.positions.iter().map(|p| p.to_array().map(f64::to_bits)).collect();
            p.sort_unstable();
            p
        };
        assert_eq!(sorted(&ma), sorted(&a), "the first module keeps its vertices");
        assert!(
            mb.positions.contains(&DVec3::ONE) && !mb.positions.iter().any(|p| p.x > 1.0 && p.x < 1.0 + 1e-6),
            "{:?}",
            mb.positions
        );
    }
}
