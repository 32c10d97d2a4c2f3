//! An external structural result moved into the element's voxels.
//!
//! **Input → output:** a PLY with a per-vertex scalar property, or a CSV of
//! `x,y,z,value` rows (metres, a header line allowed) → one value per voxel
//! by inverse-distance weighting over the nearest [`NEIGHBOURS`] points
//! (a PLY's triangles are sampled at half a voxel first, values linear
//! across each).
//! The points must cover the element: every voxel on its surface needs a
//! point within [`coverage_distance`] (results on the element's surface,
//! as structural tools export them, cover it; interior voxels take the
//! weighted value of the surface points around them).

use super::field::{mapped, VoxelField};
use crate::foundation::error::{Error, FieldImportProblem, Result};
use crate::stages::voxel::Voxelization;
use glam::{DVec3, IVec3};
use kiddo::{KdTree, SquaredEuclidean};
use std::collections::HashSet;
use std::path::Path;

/// Points weighted per voxel.
pub const NEIGHBOURS: usize = 4;

/// Names a PLY scalar is looked for under, in order, when none is given.
const NAMES: [&str; 5] = ["deflection", "displacement", "value", "scalar", "quality"];
/// PLY vertex properties that are never the result.
const NOT_RESULTS: [&str; 10] = ["red", "green", "blue", "alpha", "nx", "ny", "nz", "s", "t", "confidence"];

/// Points with a value each, and the triangles between them when the
/// result is a surface mesh (values are linear across each triangle).
pub struct PointValues {
    /// Positions, metres.
    pub points: Vec<DVec3>,
    /// One value per point.
    pub values: Vec<f64>,
    /// Triangles over the points (empty for a point cloud).
    pub triangles: Vec<[u32; 3]>,
}

impl PointValues {
    /// The points plus samples across every triangle no further apart than
    /// `spacing`, values interpolated linearly.
    fn densified(&self, spacing: f64) -> (Vec<DVec3>, Vec<f64>) {
        let (mut points, mut values) = (self.points.clone(), self.values.clone());
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| self.points[i as usize]);
            let [va, vb, vc] = t.map(|i| self.values[i as usize]);
            let longest = a.distance(b).max(b.distance(c)).max(c.distance(a));
            let n = (longest / spacing).ceil().min(1000.0) as usize;
            for i in 0..=n {
                for j in 0..=n - i {
                    let (u, v) = (i as f64 / n.max(1) as f64, j as f64 / n.max(1) as f64);
                    let w = 1.0 - u - v;
                    points.push(a * w + b * u + c * v);
                    values.push(va * w + vb * u + vc * v);
                }
            }
        }
        (points, values)
    }
}

/// Reads `path` (.ply or .csv); `property` picks the PLY scalar.
pub fn read_points(path: &Path, property: Option<&str>) -> Result<PointValues> {
    let fail = |problem: FieldImportProblem| Error::FieldImport { path: path.into(), problem };
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    let pv = match ext.as_deref() {
        Some("ply") => {
            let mesh = crate::foundation::mesh::io::read_ply_points(path)?;
            let available: Vec<&str> =
                mesh.scalars.iter().map(|s| s.name.as_str()).filter(|n| !NOT_RESULTS.contains(n)).collect();
            let name = match property {
                Some(p) => p.to_string(),
                None => NAMES
                    .iter()
                    .find(|n| available.contains(n))
                    .map(|n| n.to_string())
                    .or_else(|| (available.len() == 1).then(|| available[0].to_string()))
                    .ok_or_else(|| {
                        fail(FieldImportProblem::AmbiguousProperty {
                            found: available.iter().map(|n| n.to_string()).collect(),
                        })
                    })?,
            };
            let s = mesh.scalars.iter().find(|s| s.name == name).ok_or_else(|| {
                fail(FieldImportProblem::NoSuchProperty {
                    name: name.clone(),
                    found: available.iter().map(|n| n.to_string()).collect(),
                })
            })?;
            let vertices = mesh.positions.len();
            let bad = mesh
                .triangles
                .iter()
                .enumerate()
                .find_map(|(face, t)| t.iter().find(|&&i| i as usize >= vertices).map(|&vertex| (face, vertex)));
            if let Some((face, vertex)) = bad {
                return Err(fail(FieldImportProblem::FaceOutOfRange { face, vertex, vertices }));
            }
            PointValues { points: mesh.positions.clone(), values: s.values.clone(), triangles: mesh.triangles.clone() }
        }
        Some("csv") => {
            let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
            let mut pv = PointValues { points: Vec::new(), values: Vec::new(), triangles: Vec::new() };
            for (line, row) in text.lines().enumerate() {
                let row = row.trim();
                if row.is_empty() || row.starts_with('#') {
                    continue;
                }
                let cols: Vec<&str> = row.split([',', ';', '\t']).map(str::trim).collect();
                let nums: Vec<Option<f64>> = cols.iter().map(|c| c.parse::<f64>().ok()).collect();
                match nums[..] {
                    [Some(x), Some(y), Some(z), Some(v)] => {
                        if ![x, y, z, v].iter().all(|a| a.is_finite()) {
                            return Err(fail(FieldImportProblem::NonFiniteRow { line: line + 1 }));
                        }
                        pv.points.push(DVec3::new(x, y, z));
                        pv.values.push(v);
                    }
                    _ if line == 0 || pv.points.is_empty() && nums.iter().all(Option::is_none) => continue, // a header
                    _ => return Err(fail(FieldImportProblem::BadRow { line: line + 1, row: row.to_string() })),
                }
            }
            pv
        }
        _ => return Err(fail(FieldImportProblem::UnknownFormat { extension: ext })),
    };
    if pv.points.is_empty() {
        return Err(fail(FieldImportProblem::NoPoints));
    }
    if let Some(i) = pv.values.iter().position(|v| !v.is_finite()) {
        return Err(fail(FieldImportProblem::NonFiniteValue { point: i }));
    }
    Ok(pv)
}

/// How far a surface voxel may be from the nearest point: two voxels, or
/// twice the points' typical spacing when they are sparser.
pub fn coverage_distance(tree: &KdTree<f64, 3>, points: &[DVec3], voxel_size: f64) -> f64 {
    let mut spacing: Vec<f64> = points
        .iter()
        .step_by((points.len() / 2000).max(1))
        .map(|p| tree.nearest_n::<SquaredEuclidean>(&p.to_array(), 2).get(1).map_or(0.0, |n| n.distance.sqrt()))
        .collect();
    spacing.sort_by(f64::total_cmp);
    let median = spacing.get(spacing.len() / 2).copied().unwrap_or(0.0);
    (2.0 * voxel_size).max(2.0 * median)
}

/// The imported values per voxel of `voxels` (element `element`).
pub fn voxel_values(voxels: &Voxelization, pv: &PointValues, path: &Path, element: &str) -> Result<VoxelField> {
    let (points, point_values) = pv.densified(0.5 * voxels.frame.voxel_size);
    let entries: Vec<[f64; 3]> = points.iter().map(|p| p.to_array()).collect();
    let tree: KdTree<f64, 3> = (&entries).into();
    let limit = coverage_distance(&tree, &points, voxels.frame.voxel_size);
    let occupied: HashSet<IVec3> = voxels.coords.iter().copied().collect();
    let mut uncovered = Vec::new();
    let values: Vec<f32> = voxels
        .coords
        .iter()
        .map(|&c| {
            let p = voxels.frame.to_world(c.as_dvec3());
            let near = tree.nearest_n::<SquaredEuclidean>(&p.to_array(), NEIGHBOURS);
            let on_surface = [IVec3::X, IVec3::NEG_X, IVec3::Y, IVec3::NEG_Y, IVec3::Z, IVec3::NEG_Z]
                .iter()
                .any(|&d| !occupied.contains(&(c + d)));
            if on_surface && near[0].distance.sqrt() > limit {
                uncovered.push(p);
            }
            if near[0].distance == 0.0 {
                return point_values[near[0].item as usize] as f32;
            }
            let (sum, weight) = near
                .iter()
                .fold((0.0, 0.0), |(s, w), n| (s + point_values[n.item as usize] / n.distance, w + 1.0 / n.distance));
            (sum / weight) as f32
        })
        .collect();
    if let Some(p) = uncovered.first() {
        return Err(Error::FieldImport {
            path: path.into(),
            problem: FieldImportProblem::NotCovered {
                element: element.into(),
                uncovered: uncovered.len(),
                limit_m: limit,
                first: *p,
            },
        });
    }
    Ok(VoxelField { mapped: mapped(&values), deflection: values, von_mises: Vec::new() })
}
