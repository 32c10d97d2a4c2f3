//! Overhangs and support material of a mesh printed with a given side down.
//!
//! The build direction is expressed in the mesh's own coordinates (`down`:
//! the direction that points to the plate), so one BVH serves every
//! orientation. A face overhangs when its outward normal points down more
//! than the overhang angle from vertical allows (`n · down > sin α`), unless
//! it lies on the plate. Each overhanging face is sampled; every sample
//! carries its share of the face's projected area and a support column
//! down to whatever is below it: the mesh itself (a downward ray through the
//! BVH) or the plate.
//!
//! A down-pointing ridge (a sharp convex edge between two faces that both
//! face down, neither steeply enough to overhang) that runs flatter than the
//! limit overhangs too: a slicer, comparing each layer with the one below,
//! supports it. With a ridge width set, such ridges get a support strip of
//! that width under them, sampled and cast like faces.
//!
//! Slicers also extend support a little beyond the overhang's outline
//! (PrusaSlicer: a fixed 1.5 mm margin), which at a small part's scale is
//! a large share of its support. With a margin set, every convex edge
//! between an overhanging face and one that does not overhang gets a strip
//! that wide beside it, away from the overhang; where the strip would lie
//! inside the part (its downward ray leaves the solid through a bottom
//! face) it is trimmed, as the slicer trims support by the object.

use crate::foundation::bvh::TriangleBvh;
use crate::foundation::mesh::Mesh;
use glam::DVec3;
use rayon::prelude::*;

/// Edges whose faces' normals are closer than this (cosine, about 26°)
/// are not ridges.
const SHARP: f64 = 0.9;

/// Overhang and support figures of one orientation.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct SupportEstimate {
    /// Area of the overhanging faces, m².
    pub overhang_area_m2: f64,
    /// Σ projected area × column height, m³.
    pub support_volume_m3: f64,
    /// Where supports touch the part: under the overhangs, plus where
    /// columns land on the part rather than the plate, m².
    pub support_contact_area_m2: f64,
    /// Extent along the build direction, m.
    pub height_m: f64,
    /// Length of the overhanging ridges, m.
    pub ridge_length_m: f64,
}

/// One column of support under a sample of an overhang (or of a ridge's or
/// an outline's strip): its share of the projected area and its extent, as
/// heights above the plate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SupportColumn {
    /// Projected area, m².
    pub area_m2: f64,
    /// Where it stands: 0 on the plate, else on the part, m.
    pub bottom_m: f64,
    /// Where it ends, under the sample, m.
    pub top_m: f64,
}

/// A mesh prepared for support estimates in any orientation.
pub struct SupportModel<'a> {
    mesh: &'a Mesh,
    bvh: TriangleBvh,
    normals: Vec<DVec3>,
    areas: Vec<f64>,
    scale: f64,
    /// Convex edges: their two vertices and two triangles.
    ridges: Vec<[u32; 4]>,
    ridge_width: f64,
    margin: f64,
}

impl<'a> SupportModel<'a> {
    /// Builds the BVH of `mesh` (closed, outward).
    pub fn new(mesh: &'a Mesh) -> Self {
        let normals = (0..mesh.triangles.len()).map(|t| mesh.triangle_normal(t).normalize_or_zero()).collect();
        let areas = (0..mesh.triangles.len()).map(|t| mesh.triangle_area(t)).collect();
        let scale = mesh.bounds().map_or(1.0, |b| b.diagonal());
        let normals: Vec<DVec3> = normals;
        let mut first: std::collections::HashMap<(u32, u32), u32> = std::collections::HashMap::new();
        let mut ridges = Vec::new();
        for (t, tri) in mesh.triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                match first.remove(&(b, a)) {
                    Some(other) => {
                        // Convex when the other triangle's far corner lies below this one's plane.
                        let far = mesh.triangles[other as usize]
                            .iter()
                            .copied()
                            .find(|&v| v != a && v != b)
                            .expect("a triangle has a third corner");
                        let p = mesh.positions[far as usize] - mesh.positions[a as usize];
                        if p.dot(normals[t]) < 0.0 {
                            ridges.push([a.min(b), a.max(b), (t as u32).min(other), (t as u32).max(other)]);
                        }
                    }
                    None => {
                        first.insert((a, b), t as u32);
                    }
                }
            }
        }
        ridges.sort_unstable();
        SupportModel { mesh, bvh: TriangleBvh::new(mesh), normals, areas, scale, ridges, ridge_width: 0.0, margin: 0.0 }
    }

    /// Down-pointing ridges get a support strip this wide (0: ridges ignored).
    pub fn with_ridge_width(mut self, width_m: f64) -> Self {
        self.ridge_width = width_m.max(0.0);
        self
    }

    /// Support reaches this far beyond the outline of overhangs (0: not at all).
    pub fn with_margin(mut self, margin_m: f64) -> Self {
        self.margin = margin_m.max(0.0);
        self
    }

    /// The figures with `down` (unit, mesh coordinates) toward the plate,
    /// overhang angle `overhang_deg` from vertical, and overhanging faces
    /// sampled at `spacing` metres (0: one sample per face, at its centroid).
    pub fn estimate(&self, down: DVec3, overhang_deg: f64, spacing: f64) -> SupportEstimate {
        self.estimate_where(down, overhang_deg, spacing, |_| true)
    }

    /// [`estimate`](Self::estimate) for the faces `counts(t)` admits only
    /// (and the ridges and outlines between two of them); every face still
    /// stops the columns. The formwork's outside and its cavity are told
    /// apart this way.
    pub fn estimate_where(
        &self,
        down: DVec3,
        overhang_deg: f64,
        spacing: f64,
        counts: impl Fn(usize) -> bool + Sync,
    ) -> SupportEstimate {
        self.sample(down, overhang_deg, spacing, counts, false).0
    }

    /// [`estimate_where`](Self::estimate_where) with its support columns,
    /// in a fixed order (faces, then ridges and outlines, each in mesh
    /// order).
    pub fn columns_where(
        &self,
        down: DVec3,
        overhang_deg: f64,
        spacing: f64,
        counts: impl Fn(usize) -> bool + Sync,
    ) -> (SupportEstimate, Vec<SupportColumn>) {
        self.sample(down, overhang_deg, spacing, counts, true)
    }

    fn sample(
        &self,
        down: DVec3,
        overhang_deg: f64,
        spacing: f64,
        counts: impl Fn(usize) -> bool + Sync,
        collect: bool,
    ) -> (SupportEstimate, Vec<SupportColumn>) {
        let down = down.normalize();
        let depth = |p: DVec3| p.dot(down);
        let (lo, hi) = self
            .mesh
            .positions
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &p| (lo.min(-depth(p)), hi.max(-depth(p))));
        // Height of p above the plate.
        let height = |p: DVec3| -depth(p) - lo;
        let on_plate = 1e-9 * self.scale;
        let threshold = overhang_deg.to_radians().sin();
        let offset = 1e-7 * self.scale;
        let column = |area_m2: f64, top_m: f64, bottom_m: f64| SupportColumn { area_m2, bottom_m, top_m };
        let per_face: Vec<([f64; 3], Vec<SupportColumn>)> = (0..self.mesh.triangles.len())
            .into_par_iter()
            .filter_map(|t| {
                let n = self.normals[t];
                let tilt = n.dot(down);
                if tilt <= threshold || !counts(t) {
                    return None;
                }
                let [a, b, c] = self.mesh.corners(t);
                if [a, b, c].iter().all(|&p| height(p) <= on_plate) {
                    return None;
                }
                let longest = a.distance(b).max(b.distance(c)).max(c.distance(a));
                let k = if spacing > 0.0 { (longest / spacing).ceil().clamp(1.0, 256.0) as usize } else { 1 };
                let share = self.areas[t] * tilt / (k * k) as f64;
                let (mut volume, mut landing) = (0.0, 0.0);
                let mut columns = Vec::new();
                // The k² sub-triangles of a regular split, by their centroids.
                for i in 0..k {
                    for j in 0..k - i {
                        for upper in [false, true] {
                            if upper && i + j + 1 >= k {
                                continue;
                            }
                            let (u, v) = if upper {
                                ((i as f64 + 2.0 / 3.0), (j as f64 + 2.0 / 3.0))
                            } else {
                                (i as f64 + 1.0 / 3.0, j as f64 + 1.0 / 3.0)
                            };
                            let (u, v) = (u / k as f64, v / k as f64);
                            let p = a + (b - a) * u + (c - a) * v;
                            let start = p + down * offset;
                            let plate = height(p);
                            let depth = match self.bvh.closest_hit(start, down, plate) {
                                Some(hit) => {
                                    landing += share;
                                    hit.t + offset
                                }
                                None => plate,
                            };
                            volume += share * depth;
                            if collect {
                                columns.push(column(share, plate, plate - depth));
                            }
                        }
                    }
                }
                Some(([self.areas[t], volume, self.areas[t] * tilt + landing], columns))
            })
            .collect();
        let flatter_than = overhang_deg.to_radians().cos();
        let per_ridge: Vec<([f64; 3], Vec<SupportColumn>)> = if self.ridge_width > 0.0 || self.margin > 0.0 {
            self.ridges
                .par_iter()
                .filter_map(|&[a, b, t1, t2]| {
                    if !counts(t1 as usize) || !counts(t2 as usize) {
                        return None;
                    }
                    let (n1, n2) = (self.normals[t1 as usize], self.normals[t2 as usize]);
                    let (d1, d2) = (n1.dot(down), n2.dot(down));
                    let (pa, pb) = (self.mesh.positions[a as usize], self.mesh.positions[b as usize]);
                    let len = pa.distance(pb);
                    if len == 0.0 || height(pa) <= on_plate && height(pb) <= on_plate {
                        return None;
                    }
                    let slope = ((pb - pa).dot(down) / len).abs();
                    // A ridge: sharp, both faces down, neither overhanging, and
                    // the edge flatter than the limit. (Between the facets of a
                    // smooth surface the outline advances no faster than the
                    // facets do.) Its strip is centred under it.
                    let ridge = d1 > 0.0
                        && d2 > 0.0
                        && d1 <= threshold
                        && d2 <= threshold
                        && n1.dot(n2) <= SHARP
                        && slope < flatter_than;
                    // An outline: one face overhangs, the other does not; the
                    // strip lies beside the edge, away from the overhanging face.
                    let outline = (d1 > threshold) != (d2 > threshold);
                    let (width, shift) = if ridge && self.ridge_width > 0.0 {
                        (self.ridge_width, DVec3::ZERO)
                    } else if outline && self.margin > 0.0 {
                        let overhanging = if d1 > threshold { t1 } else { t2 };
                        let along = (pb - pa) - down * (pb - pa).dot(down);
                        let across = down.cross(along).try_normalize()?;
                        let far = self.mesh.triangles[overhanging as usize]
                            .iter()
                            .map(|&v| self.mesh.positions[v as usize])
                            .find(|&p| p != pa && p != pb)?;
                        let away = if (far - pa).dot(across) > 0.0 { -across } else { across };
                        (self.margin, away * (0.5 * self.margin))
                    } else {
                        return None;
                    };
                    let k = if spacing > 0.0 { (len / spacing).ceil().clamp(1.0, 4096.0) as usize } else { 1 };
                    let share = width * len * (1.0 - slope * slope).sqrt() / k as f64;
                    let (mut volume, mut landing, mut area) = (0.0, 0.0, 0.0);
                    let mut columns = Vec::new();
                    for i in 0..k {
                        let p = pa.lerp(pb, (i as f64 + 0.5) / k as f64) + shift;
                        let plate = height(p);
                        if plate <= 0.0 {
                            continue;
                        }
                        let depth = match self.bvh.closest_hit(p + down * offset, down, plate) {
                            // Leaving the solid: the strip is inside the part here.
                            Some(hit) if self.normals[hit.triangle as usize].dot(down) > 0.0 => continue,
                            Some(hit) => {
                                landing += share;
                                hit.t + offset
                            }
                            None => plate,
                        };
                        volume += share * depth;
                        area += share;
                        if collect {
                            columns.push(column(share, plate, plate - depth));
                        }
                    }
                    Some(([if ridge { len } else { 0.0 }, volume, area + landing], columns))
                })
                .collect()
        } else {
            Vec::new()
        };
        // + 0.0: an empty sum is −0.0.
        let sum = |v: &[([f64; 3], Vec<SupportColumn>)], i: usize| v.iter().map(|f| f.0[i]).sum::<f64>() + 0.0;
        let columns = per_face.iter().chain(&per_ridge).flat_map(|f| f.1.iter().copied()).collect();
        let estimate = SupportEstimate {
            overhang_area_m2: sum(&per_face, 0),
            support_volume_m3: sum(&per_face, 1) + sum(&per_ridge, 1),
            support_contact_area_m2: sum(&per_face, 2) + sum(&per_ridge, 2),
            height_m: hi - lo,
            ridge_length_m: sum(&per_ridge, 0),
        };
        (estimate, columns)
    }
}
