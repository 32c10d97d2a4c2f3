//! Build plates: printed formwork parts arranged on the printer's bed, in
//! print orientation, fewest plates first, written as 3MF (one object per
//! part, named after it, millimetres).
//!
//! Input: each part's mesh on the plate (print coordinates, millimetres,
//! its lowest point at z = 0) and its name → plates, each a list of parts
//! with the offset that places them, and the parts too large for the bed.
//! Invariants: on a plate, the parts' footprints (their bounding
//! rectangles) lie at least the gap apart and on the bed; a
//! part larger than the bed, or taller than the build volume, is on no
//! plate and is reported; the same parts give the same plates and bytes.

use crate::app::layout::{plate_file_name, PLATES_DIR};
use crate::foundation::error::{Error, Result};
use crate::foundation::mesh::Mesh;
use crate::stages::print::{PrinterParams, PRINT_FILE_SCALE};
use rectangle_pack::{
    contains_smallest_box, pack_rects, volume_heuristic, GroupedRectsToPlace, RectToInsert, TargetBin,
};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// Space between parts on a plate, mm: room for a skirt and for the
/// nozzle to pass.
pub const PLATE_GAP_MM: f64 = 10.0;

/// The plates written for a set of modules, for the reports.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlateReport {
    /// The printer's bed and build height, mm.
    pub bed_mm: [f64; 3],
    /// Every plate, in file order.
    pub plates: Vec<PlateRow>,
    /// Parts on no plate: larger than the bed or taller than the volume.
    pub too_large: Vec<TooLarge>,
}

/// One plate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlateRow {
    /// Its 3MF file, relative to the print folder's parent.
    pub file: String,
    /// Its parts' names (their objects' names).
    pub parts: Vec<String>,
}

/// A part the bed cannot hold.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TooLarge {
    /// The part's name.
    pub part: String,
    /// Its size in print orientation, mm.
    pub size_mm: [f64; 3],
}

/// Arranges `meshes` (named parts, [`crate::app::layout::PrintFiles`]'s
/// `printed`) on the beds of
/// `printer` and writes every plate into `print_dir/plates/`;
/// `print_dir_name` is how the report names the print folder.
pub fn write_plates(
    print_dir: &Path,
    print_dir_name: &str,
    meshes: &[(String, Mesh)],
    printer: &PrinterParams,
) -> Result<PlateReport> {
    let parts: Vec<PlatePart> = meshes.iter().map(|(name, mesh)| PlatePart { name: name.clone(), mesh }).collect();
    let bed_mm = printer.build_volume_m.map(|v| v * PRINT_FILE_SCALE);
    let arranged = arrange(&parts, bed_mm, PLATE_GAP_MM);
    let mut plates = Vec::new();
    if !arranged.plates.is_empty() {
        let dir = print_dir.join(PLATES_DIR);
        std::fs::create_dir_all(&dir).map_err(|e| Error::Io { path: dir.clone(), source: e })?;
        for (n, plate) in arranged.plates.iter().enumerate() {
            write_plate(&dir.join(plate_file_name(n)), &parts, plate)?;
            plates.push(PlateRow {
                file: format!("{print_dir_name}/{PLATES_DIR}/{}", plate_file_name(n)),
                parts: plate.iter().map(|&(k, _)| parts[k].name.clone()).collect(),
            });
        }
    }
    let too_large = arranged
        .too_large
        .iter()
        .map(|&k| {
            let size = parts[k].mesh.bounds().map_or(glam::DVec3::ZERO, |b| b.size());
            TooLarge { part: parts[k].name.clone(), size_mm: size.to_array() }
        })
        .collect();
    Ok(PlateReport { bed_mm, plates, too_large })
}

/// One part to place.
pub struct PlatePart<'a> {
    /// Name of the part (its 3MF object's name).
    pub name: String,
    /// On the plate, millimetres.
    pub mesh: &'a Mesh,
}

/// Parts on one plate: (index into the parts, x and y offset in mm).
pub type Plate = Vec<(usize, [f64; 2])>;

/// The arrangement of a set of parts.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Plates {
    /// Every plate.
    pub plates: Vec<Plate>,
    /// Parts on no plate: larger than the bed (with the gap, to the
    /// millimetre), taller than the volume, or empty.
    pub too_large: Vec<usize>,
}

/// Arranges `parts` on beds of `bed_mm` (x, y, z), `gap_mm` apart.
pub fn arrange(parts: &[PlatePart], bed_mm: [f64; 3], gap_mm: f64) -> Plates {
    let mut too_large = Vec::new();
    let mut rects = GroupedRectsToPlace::<usize, ()>::new();
    let mut placed = Vec::new();
    let mut lows = Vec::new();
    let mut area = 0.0;
    // To a micrometre: a bed of 1.005 m is 1005 mm, not 1004.999….
    let bed_mm = bed_mm.map(|v| (v * 1e3).round() / 1e3);
    // Whole millimetres: each slot is a footprint and a gap beyond it, the
    // bin the bed and a gap.
    let (bin_w, bin_d) = ((bed_mm[0] + gap_mm).floor() as u32, (bed_mm[1] + gap_mm).floor() as u32);
    for (k, part) in parts.iter().enumerate() {
        let Some(b) = part.mesh.bounds() else {
            too_large.push(k);
            continue;
        };
        let size = b.size();
        let w = (size.x + gap_mm).ceil() as u32;
        let d = (size.y + gap_mm).ceil() as u32;
        if w > bin_w || d > bin_d || size.z > bed_mm[2] {
            too_large.push(k);
            continue;
        }
        rects.push_rect(k, None, RectToInsert::new(w, d, 1));
        placed.push(k);
        lows.push([b.min.x, b.min.y]);
        area += f64::from(w) * f64::from(d);
    }
    let bin = TargetBin::new(bin_w, bin_d, 1);
    let lower_bound = (area / (f64::from(bin_w) * f64::from(bin_d))).ceil().max(1.0) as usize;
    let mut plates = Vec::new();
    if !placed.is_empty() {
        // The fewest bins the packer fills; one part per bin always fits.
        for count in lower_bound..=placed.len() {
            let mut bins: BTreeMap<usize, TargetBin> = (0..count).map(|i| (i, bin.clone())).collect();
            let Ok(packed) = pack_rects(&rects, &mut bins, &volume_heuristic, &contains_smallest_box) else { continue };
            let mut by_bin: Vec<Plate> = vec![Vec::new(); count];
            for (slot, &k) in placed.iter().enumerate() {
                let (bin_id, at) = &packed.packed_locations()[&k];
                // The footprint at the slot's corner: the slot is the
                // footprint and a gap beyond it, the bin the bed and a gap,
                // so footprints lie a gap apart and on the bed.
                let corner = [f64::from(at.x()), f64::from(at.y())];
                by_bin[*bin_id].push((k, [corner[0] - lows[slot][0], corner[1] - lows[slot][1]]));
            }
            by_bin.retain(|p| !p.is_empty());
            for plate in &mut by_bin {
                plate.sort_by_key(|p| p.0);
            }
            plates = by_bin;
            break;
        }
        if plates.is_empty() {
            // Not even one part per bed packed: none is placed silently.
            too_large.extend(&placed);
            too_large.sort_unstable();
        }
    }
    Plates { plates, too_large }
}

/// Writes one plate as 3MF: every part an object named after it, placed
/// by a translation, millimetres.
pub fn write_plate(path: &Path, parts: &[PlatePart], plate: &Plate) -> Result<()> {
    use threemf::model::{Build, Item, Mesh as TmfMesh, Object, Resources, Triangle, Triangles, Vertex, Vertices};
    let mut objects = Vec::new();
    let mut items = Vec::new();
    for (id, &(k, [dx, dy])) in plate.iter().enumerate() {
        let m = parts[k].mesh;
        let vertex = m.positions.iter().map(|p| Vertex { x: p.x, y: p.y, z: p.z }).collect();
        let triangle =
            m.triangles.iter().map(|t| Triangle { v1: t[0] as usize, v2: t[1] as usize, v3: t[2] as usize }).collect();
        objects.push(Object {
            id: id + 1,
            name: Some(parts[k].name.clone()),
            mesh: Some(TmfMesh { vertices: Vertices { vertex }, triangles: Triangles { triangle } }),
            ..Default::default()
        });
        items.push(Item {
            objectid: id + 1,
            transform: Some([1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, dx, dy, 0.0]),
            partnumber: None,
        });
    }
    let model = threemf::model::Model {
        resources: Resources { object: objects, basematerials: None },
        build: Build { item: items },
        ..Default::default()
    };
    let file = std::fs::File::create(path).map_err(|e| Error::Io { path: path.into(), source: e })?;
    threemf::write(std::io::BufWriter::new(file), model)
        .map_err(|e| Error::Io { path: path.into(), source: std::io::Error::other(e.to_string()) })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::foundation::shapes::box_mesh;
    use glam::DVec3;

    fn overlap(a: [f64; 4], b: [f64; 4]) -> bool {
        a[0] < b[2] && b[0] < a[2] && a[1] < b[3] && b[1] < a[3]
    }

    #[test]
    fn parts_fill_the_fewest_plates_without_overlap_and_big_ones_are_reported() {
        // Eight 400 × 300 mm parts and a 1.2 m one on a 1 m bed, 10 mm
        // apart: six fit a plate (two by three), so two plates hold the
        // eight; the big one is on none.
        let small = box_mesh(DVec3::ZERO, DVec3::new(400.0, 300.0, 200.0));
        let big = box_mesh(DVec3::new(5.0, 5.0, 0.0), DVec3::new(1205.0, 105.0, 50.0));
        let mut parts: Vec<PlatePart> = (0..8).map(|i| PlatePart { name: format!("part_{i}"), mesh: &small }).collect();
        parts.push(PlatePart { name: "big".into(), mesh: &big });
        let bed = [1000.0, 1000.0, 1000.0];
        let plates = arrange(&parts, bed, 10.0);
        assert_eq!(plates.too_large, vec![8]);
        assert_eq!(plates.plates.len(), 2, "{plates:?}");
        assert_eq!(plates.plates.iter().map(Vec::len).collect::<Vec<_>>(), [6, 2]);
        for plate in &plates.plates {
            let rects: Vec<[f64; 4]> = plate
                .iter()
                .map(|&(k, [dx, dy])| {
                    let b = parts[k].mesh.bounds().unwrap();
                    [b.min.x + dx, b.min.y + dy, b.max.x + dx, b.max.y + dy]
                })
                .collect();
            for (i, r) in rects.iter().enumerate() {
                assert!(r[0] >= 0.0 && r[1] >= 0.0 && r[2] <= bed[0] && r[3] <= bed[1], "off the bed: {r:?}");
                for s in &rects[i + 1..] {
                    assert!(!overlap(*r, *s), "{r:?} overlaps {s:?}");
                }
            }
        }
        assert_eq!(arrange(&parts, bed, 10.0), plates, "the same parts, the same plates");
        // Written and read back: one object per part, by name; the same bytes twice.
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.3mf"), dir.path().join("b.3mf"));
        write_plate(&a, &parts, &plates.plates[0]).unwrap();
        write_plate(&b, &parts, &plates.plates[0]).unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
        let models = threemf::read(std::fs::File::open(&a).unwrap()).unwrap();
        let names: Vec<String> =
            models[0].resources.object.iter().map(|o| o.name.clone().unwrap_or_default()).collect();
        assert_eq!(names, (0..6).map(|i| format!("part_{i}")).collect::<Vec<_>>());
        // The filament printer's 1.005 m bed, as metres × 1000 give it: a
        // part just under it fits alone, one just over it is reported.
        let bed = [1.005 * 1e3; 3];
        let near = box_mesh(DVec3::ZERO, DVec3::new(1004.5, 200.0, 100.0));
        let over = box_mesh(DVec3::ZERO, DVec3::new(1005.5, 200.0, 100.0));
        let edge = [PlatePart { name: "near".into(), mesh: &near }, PlatePart { name: "over".into(), mesh: &over }];
        let plates = arrange(&edge, bed, 10.0);
        assert_eq!((plates.plates, plates.too_large), (vec![vec![(0, [0.0, 0.0])]], vec![1]));
        if let Some(keep) = std::env::var_os("SWARMCAST_DUMP") {
            std::fs::copy(&a, std::path::Path::new(&keep).join("plate.3mf")).unwrap();
        }
    }
}
