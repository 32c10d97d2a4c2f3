//! From an element's voxels, supports and loads to the linear system:
//! which dofs are fixed, the nodal load vector, and a check that the
//! supports hold every part of the element.

use super::{Load, Region, Support};
use crate::foundation::error::{AnalysisProblem, ElementSpan, Error, Result};
use crate::foundation::grid::GridFrame;
use glam::{DVec3, IVec3};
use std::collections::HashMap;

/// Nodes of the voxel mesh in world coordinates, with a lookup.
pub(crate) struct Nodes<'a> {
    pub coords: &'a [IVec3],
    pub frame: &'a GridFrame,
    index: HashMap<IVec3, u32>,
}

impl<'a> Nodes<'a> {
    pub fn new(coords: &'a [IVec3], frame: &'a GridFrame) -> Self {
        Nodes { coords, frame, index: coords.iter().enumerate().map(|(i, &c)| (c, i as u32)).collect() }
    }

    /// World position of node `n`.
    pub fn position(&self, n: usize) -> DVec3 {
        // Nodes are voxel corners; voxel centres sit at integer indices.
        self.frame.to_world(self.coords[n].as_dvec3() - 0.5)
    }

    /// The node nearest to world point `p` within one voxel size.
    pub fn nearest(&self, p: DVec3) -> Option<usize> {
        let ijk = self.frame.to_index(p) + 0.5;
        let base = ijk.floor().as_ivec3();
        let mut best: Option<(f64, usize)> = None;
        for dx in -1..=2 {
            for dy in -1..=2 {
                for dz in -1..=2 {
                    if let Some(&n) = self.index.get(&(base + IVec3::new(dx, dy, dz))) {
                        let d = self.position(n as usize).distance(p);
                        if d <= self.frame.voxel_size && best.is_none_or(|b| d < b.0) {
                            best = Some((d, n as usize));
                        }
                    }
                }
            }
        }
        best.map(|b| b.1)
    }

    /// Extent of the nodes along world axis `axis`.
    fn extent(&self, axis: usize) -> (f64, f64) {
        (0..self.coords.len())
            .map(|n| self.position(n)[axis])
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| (lo.min(x), hi.max(x)))
    }

    /// Whether node `n` lies in `region`.
    fn selector(&self, region: &Region) -> impl Fn(usize) -> bool + '_ {
        let (axis, lo, hi) = match *region {
            Region::Lowest { axis, within } => {
                let (min, _) = self.extent(axis.index());
                (Some(axis.index()), min - 1e-9, min + within.unwrap_or(0.5 * self.frame.voxel_size))
            }
            Region::Highest { axis, within } => {
                let (_, max) = self.extent(axis.index());
                (Some(axis.index()), max - within.unwrap_or(0.5 * self.frame.voxel_size), max + 1e-9)
            }
            Region::Box { .. } => (None, 0.0, 0.0),
        };
        let region = *region;
        move |n| {
            let p = self.position(n);
            match (axis, region) {
                (Some(a), _) => p[a] >= lo && p[a] <= hi,
                (None, Region::Box { min, max }) => p.cmpge(min - 1e-9).all() && p.cmple(max + 1e-9).all(),
                _ => unreachable!(),
            }
        }
    }
}

/// Per node, bit c set when displacement component c (world axes) is fixed.
pub(crate) fn fixed_dofs(nodes: &Nodes, supports: &[Support], element: &str) -> Result<Vec<u8>> {
    if supports.is_empty() {
        return Err(Error::Analysis { element: element.into(), problem: AnalysisProblem::NoSupports });
    }
    let mut fixed = vec![0u8; nodes.coords.len()];
    for (i, s) in supports.iter().enumerate() {
        let inside = nodes.selector(&s.region);
        let mut count = 0;
        for (n, f) in fixed.iter_mut().enumerate() {
            if inside(n) {
                *f |= s.fixed.mask();
                count += 1;
            }
        }
        if count == 0 || s.fixed.mask() == 0 {
            return Err(Error::Analysis {
                element: element.into(),
                problem: AnalysisProblem::SupportHoldsNothing {
                    support: i + 1,
                    region: s.region.to_string(),
                    span: nodes.span(),
                },
            });
        }
    }
    Ok(fixed)
}

impl Nodes<'_> {
    fn span(&self) -> ElementSpan {
        let e: Vec<(f64, f64)> = (0..3).map(|a| self.extent(a)).collect();
        ElementSpan { min: DVec3::new(e[0].0, e[1].0, e[2].0), max: DVec3::new(e[0].1, e[1].1, e[2].1) }
    }
}

/// Adds the nodal forces of `loads` (not self-weight) to `f` (3 per node).
pub(crate) fn apply_loads(nodes: &Nodes, voxels: &[IVec3], loads: &[Load], f: &mut [f64], element: &str) -> Result<()> {
    let h = nodes.frame.voxel_size;
    let outside = |i: usize, p: DVec3| Error::Analysis {
        element: element.into(),
        problem: AnalysisProblem::LoadOffMaterial { load: i + 1, at: p, voxel_size_m: h, span: nodes.span() },
    };
    let mut add = |n: usize, force: DVec3| {
        for c in 0..3 {
            f[3 * n + c] += force[c];
        }
    };
    for (i, load) in loads.iter().enumerate() {
        match *load {
            Load::Point { at, force } => add(nodes.nearest(at).ok_or_else(|| outside(i, at))?, force),
            Load::Line { from, to, force_per_m } => {
                let samples = ((to - from).length() / (0.25 * h)).ceil().max(1.0) as usize;
                let ds = (to - from).length() / samples as f64;
                for s in 0..samples {
                    let p = from.lerp(to, (s as f64 + 0.5) / samples as f64);
                    add(nodes.nearest(p).ok_or_else(|| outside(i, p))?, force_per_m * ds);
                }
            }
            Load::Area { region, traction } => {
                // Exposed voxel faces in the region that the traction presses
                // on: a quarter of each face's force to each of its corners.
                let inside = nodes.selector(&region);
                let occupied: std::collections::HashSet<IVec3> = voxels.iter().copied().collect();
                let mut faces = 0;
                for &v in voxels {
                    for axis in 0..3 {
                        for side in [-1, 1] {
                            let mut d = IVec3::ZERO;
                            d[axis] = side;
                            if occupied.contains(&(v + d)) {
                                continue;
                            }
                            let normal = nodes.frame.rotation.col(axis) * side as f64;
                            if !region_side_matches(&region, normal, traction) {
                                continue;
                            }
                            let corners: Vec<usize> = face_corners(v, axis, side)
                                .iter()
                                .filter_map(|c| nodes.index.get(c).map(|&n| n as usize))
                                .collect();
                            if corners.len() != 4 || !corners.iter().all(|&n| inside(n)) {
                                continue;
                            }
                            faces += 1;
                            for n in corners {
                                add(n, traction * (0.25 * h * h));
                            }
                        }
                    }
                }
                if faces == 0 {
                    return Err(Error::Analysis {
                        element: element.into(),
                        problem: AnalysisProblem::LoadFindsNoSurface {
                            load: i + 1,
                            region: region.to_string(),
                            span: nodes.span(),
                        },
                    });
                }
            }
        }
    }
    Ok(())
}

/// Faces an area load acts on: for a lowest/highest region those facing
/// out along that side; in a box those the traction presses on.
fn region_side_matches(region: &Region, normal: DVec3, traction: DVec3) -> bool {
    match *region {
        Region::Lowest { axis, .. } => normal[axis.index()] < -0.5,
        Region::Highest { axis, .. } => normal[axis.index()] > 0.5,
        Region::Box { .. } => normal.dot(traction) < 0.0,
    }
}

fn face_corners(v: IVec3, axis: usize, side: i32) -> [IVec3; 4] {
    let (u, w) = ((axis + 1) % 3, (axis + 2) % 3);
    let mut base = v;
    if side > 0 {
        base[axis] += 1;
    }
    std::array::from_fn(|k| {
        let mut c = base;
        c[u] += (k & 1) as i32;
        c[w] += (k >> 1) as i32;
        c
    })
}

/// Checks that every connected part of the element has supports that stop
/// all six rigid motions (three translations, three rotations).
pub(crate) fn check_supported(nodes: &Nodes, elements: &[[u32; 8]], fixed: &[u8], element: &str) -> Result<()> {
    // Parts: elements joined through shared nodes (union-find on nodes).
    let mut sets = crate::foundation::union_find::UnionFind::new(nodes.coords.len());
    for c in elements {
        for a in 1..8 {
            sets.union(c[0], c[a]);
        }
    }
    let mut parts: HashMap<u32, Vec<usize>> = HashMap::new();
    for n in 0..nodes.coords.len() {
        let r = sets.find(n as u32);
        parts.entry(r).or_default().push(n);
    }
    let mut parts: Vec<Vec<usize>> = parts.into_values().collect();
    parts.sort_by_key(|p| p[0]);
    for part in &parts {
        let centre = part.iter().map(|&n| nodes.position(n)).sum::<DVec3>() / part.len() as f64;
        let size =
            part.iter().map(|&n| nodes.position(n).distance(centre)).fold(0.0, f64::max).max(nodes.frame.voxel_size);
        // Each fixed component e at p forbids e·(a + ω × p) ≠ 0: the row
        // [e, p × e]; the part is held when these rows have rank 6.
        let mut normal = [[0.0f64; 6]; 6];
        for &n in part {
            let p = (nodes.position(n) - centre) / size;
            for c in 0..3 {
                if fixed[n] >> c & 1 == 1 {
                    let e = DVec3::AXES[c];
                    let m = p.cross(e);
                    let row = [e.x, e.y, e.z, m.x, m.y, m.z];
                    for i in 0..6 {
                        for j in 0..6 {
                            normal[i][j] += row[i] * row[j];
                        }
                    }
                }
            }
        }
        if !positive_definite(normal) {
            return Err(Error::Analysis {
                element: element.into(),
                problem: AnalysisProblem::NotSupported {
                    nodes: part.len(),
                    centre,
                    held: part.iter().any(|&n| fixed[n] != 0),
                },
            });
        }
    }
    Ok(())
}

fn positive_definite(mut a: [[f64; 6]; 6]) -> bool {
    let scale = (0..6).map(|i| a[i][i]).fold(0.0, f64::max);
    if scale == 0.0 {
        return false;
    }
    for j in 0..6 {
        let d = a[j][j] - (0..j).map(|k| a[j][k] * a[j][k]).sum::<f64>();
        if d <= 1e-9 * scale {
            return false;
        }
        let d = d.sqrt();
        a[j][j] = d;
        for i in j + 1..6 {
            a[i][j] = (a[i][j] - (0..j).map(|k| a[i][k] * a[j][k]).sum::<f64>()) / d;
        }
    }
    true
}
