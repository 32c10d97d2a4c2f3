//! IFC (IFC2X3, IFC4, IFC4X3 STEP files) through `ifc-lite-core` (the
//! parser) and `ifc-lite-geometry` (extrusions, face sets, B-reps, mapped
//! items, boolean clipping, openings through `IfcRelVoidsElement`).
//!
//! Every element of the `READ_CLASSES` (walls, slabs, columns, beams,
//! members, plates, footings, proxies, parts, and their subtypes) becomes
//! one element in world coordinates, metres, keeping its `GlobalId`, class
//! and storey. One whose geometry cannot be evaluated is still returned,
//! without triangles and with the reason, so callers can list it and go on.

use super::RawElement;
use crate::foundation::error::{Error, Result};
use crate::foundation::mesh::hygiene::weld;
use crate::foundation::mesh::{BimIdentity, Mesh};
use glam::DVec3;
use ifc_lite_core::{DecodedEntity, EntityDecoder, EntityScanner, IfcType};
use ifc_lite_geometry::{void_index_from_content, GeometryRouter};
use std::cell::{Cell, RefCell};
use std::collections::{BTreeMap, HashSet};
use std::path::Path;
use std::sync::Once;

thread_local! {
    /// What ifc-lite's scanner reported on this thread (records it dropped).
    static SCAN_REPORTS: RefCell<Vec<String>> = const { RefCell::new(Vec::new()) };
    /// Set while this thread reads an IFC file: a panic there is the file's
    /// or an element's failure, reported with it, not on stderr.
    static EVALUATING: Cell<bool> = const { Cell::new(false) };
}

fn collect_scan_report(message: &str) {
    SCAN_REPORTS.with(|r| r.borrow_mut().push(message.trim_start_matches("[ifc-lite] ").to_string()));
}

/// Routes ifc-lite's scan reports to [`SCAN_REPORTS`] (instead of stderr)
/// and keeps the panic hook quiet for panics inside geometry evaluation.
fn install_hooks() {
    static INSTALL: Once = Once::new();
    INSTALL.call_once(|| {
        ifc_lite_core::set_report_sink(collect_scan_report);
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !EVALUATING.with(Cell::get) {
                previous(info);
            }
        }));
    });
}

/// The element classes read (with their subtypes): what the issue of
/// concrete production names, and parts (a model already divided).
/// Doors, windows, stairs, roofs, coverings, railings … are not concrete
/// elements to cut; they are left out.
const READ_CLASSES: [IfcType; 9] = [
    IfcType::IfcWall,
    IfcType::IfcSlab,
    IfcType::IfcColumn,
    IfcType::IfcBeam,
    IfcType::IfcMember,
    IfcType::IfcPlate,
    IfcType::IfcFooting,
    IfcType::IfcBuildingElementProxy,
    IfcType::IfcBuildingElementPart,
];

pub(super) fn read(path: &Path, bytes: &[u8]) -> Result<Vec<RawElement>> {
    // STEP files are ASCII (other characters are escaped); a stray byte in
    // a string is not worth refusing the model for.
    let content = String::from_utf8_lossy(bytes);
    let content = content.trim_start_matches('\u{feff}');
    if !content.trim_start().starts_with("ISO-10303-21") {
        return Err(Error::parse(path, "IFC: not a STEP file (it does not start with ISO-10303-21)"));
    }
    install_hooks();
    SCAN_REPORTS.with(|r| r.borrow_mut().clear());
    // The parser and the scan are ifc-lite's too: a panic there is the
    // file's error, not the process's end. The flag (quiet panic hook)
    // covers the whole read, each element's evaluation included.
    EVALUATING.with(|e| e.set(true));
    let read = std::panic::catch_unwind(|| read_elements(content));
    EVALUATING.with(|e| e.set(false));
    let elements = read.map_err(|panic| {
        Error::parse(path, format!("IFC: the file cannot be read (the IFC reader failed: {})", panic_text(&panic)))
    })?;
    // A record the scanner dropped (unterminated, an id out of range) means
    // the elements may be an incomplete view of the file.
    let reports = SCAN_REPORTS.with(|r| std::mem::take(&mut *r.borrow_mut()));
    if !reports.is_empty() {
        return Err(Error::parse(path, format!("IFC: the file is malformed: {}", reports.join("; "))));
    }
    Ok(elements)
}

fn panic_text(panic: &Box<dyn std::any::Any + Send>) -> String {
    panic
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_default()
}

fn read_elements(content: &str) -> Vec<RawElement> {
    let mut decoder = EntityDecoder::new(content);
    // Positions relative to each element's centre (f64), so building-scale
    // coordinates keep their precision through the reader's f32 meshes.
    let scale = decoder.length_unit_scale();
    let mut router = GeometryRouter::with_scale_and_local_frame(scale, true);
    let voids = void_index_from_content(content, &mut decoder);

    let mut products = Vec::new();
    let mut containment = Vec::new();
    let mut aggregation = Vec::new();
    let mut scanner = EntityScanner::new(content);
    while let Some((_, type_name, start, end)) = scanner.next_entity() {
        let kind = IfcType::from_str(type_name);
        if READ_CLASSES.iter().any(|c| kind.is_subtype_of(c.clone())) {
            products.push((start, end));
        } else if kind == IfcType::IfcRelContainedInSpatialStructure {
            containment.push((start, end));
        } else if kind == IfcType::IfcRelAggregates {
            aggregation.push((start, end));
        }
    }
    let structure = Structure::of(&mut decoder, &containment, &aggregation);

    // Names in the file first, so that a made-up ` (2)` never takes one.
    let mut decoded = Vec::new();
    for (start, end) in products {
        match decoder.decode_at(start, end) {
            Ok(entity) => decoded.push(Ok(entity)),
            Err(e) => decoded.push(Err((start, e.to_string()))),
        }
    }
    let mut taken: HashSet<String> = decoded.iter().filter_map(|d| d.as_ref().ok()).filter_map(own_name).collect();
    let mut seen = HashSet::new();

    let mut elements = Vec::new();
    for entity in decoded {
        let entity = match entity {
            Ok(e) => e,
            Err((offset, why)) => {
                let name = format!("record at byte {offset}");
                let reason = format!("the record cannot be decoded: {why}");
                elements.push(RawElement { name, mesh: Mesh::default(), bim: None, unreadable: Some(reason) });
                continue;
            }
        };
        let has_parts = structure.hosts.contains(&entity.id);
        if entity.get_ref(6).is_none() && has_parts {
            continue; // an aggregate whose parts carry the geometry
        }
        let global_id = text(&entity, 0).unwrap_or_default();
        let ifc_class = entity.ifc_type.name().to_string();
        let base = own_name(&entity).unwrap_or_else(|| format!("{ifc_class} {global_id}"));
        let name = unique_name(&base, &mut seen, &mut taken);
        let (storey, storey_global_id) = structure.storey_of(entity.id);
        let bim = Some(BimIdentity { global_id, ifc_class, storey, storey_global_id });
        if entity.get_ref(6).is_none() {
            let reason = "it has no representation (and no parts that carry one)".to_string();
            elements.push(RawElement { name, mesh: Mesh::default(), bim, unreadable: Some(reason) });
            continue;
        }
        let evaluated = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            router.process_element_with_voids(&entity, &mut decoder, &voids)
        }));
        let (mesh, unreadable) = match evaluated {
            Ok(Ok(m)) if !m.indices.is_empty() => (to_mesh(&m), None),
            Ok(Ok(_)) => (Mesh::default(), Some(no_solid_reason(&entity, &mut decoder))),
            Ok(Err(e)) => (Mesh::default(), Some(format!("its geometry cannot be evaluated: {e}"))),
            Err(panic) => {
                // Its caches may be half-written: the next element starts afresh.
                decoder = EntityDecoder::new(content);
                router = GeometryRouter::with_scale_and_local_frame(scale, true);
                let why = panic_text(&panic);
                (
                    Mesh::default(),
                    Some(format!("its geometry cannot be evaluated (the IFC geometry reader failed: {why})")),
                )
            }
        };
        elements.push(RawElement { name, mesh, bim, unreadable });
    }
    elements
}

fn own_name(entity: &DecodedEntity) -> Option<String> {
    text(entity, 2).filter(|n| !n.trim().is_empty())
}

/// `base`, or `base (2)`, `base (3)`, … : the first that no element of
/// the file is called and no earlier element was given.
fn unique_name(base: &str, seen: &mut HashSet<String>, taken: &mut HashSet<String>) -> String {
    if seen.insert(base.to_string()) {
        return base.to_string();
    }
    let name = (2..).map(|k| format!("{base} ({k})")).find(|n| !taken.contains(n) && !seen.contains(n));
    let name = name.expect("an unused name");
    seen.insert(name.clone());
    taken.insert(name.clone());
    name
}

fn text(entity: &DecodedEntity, index: usize) -> Option<String> {
    entity.get(index).and_then(|a| a.as_string()).map(str::to_string)
}

/// The spatial structure: which structure contains an element (directly,
/// or through the element it is a part of), and which elements have parts.
struct Structure {
    /// Element id → (structure name, structure GlobalId).
    contained: BTreeMap<u32, (String, String)>,
    /// Part id → the id of what it is a part of.
    part_of: BTreeMap<u32, u32>,
    /// Ids of elements with parts.
    hosts: HashSet<u32>,
}

impl Structure {
    fn of(decoder: &mut EntityDecoder, containment: &[(usize, usize)], aggregation: &[(usize, usize)]) -> Structure {
        let mut contained = BTreeMap::new();
        for &(start, end) in containment {
            let Ok(rel) = decoder.decode_at(start, end) else { continue };
            let Some(structure) = rel.get_ref(5).and_then(|id| decoder.decode_by_id(id).ok()) else { continue };
            let global_id = text(&structure, 0).unwrap_or_default();
            let name = text(&structure, 2).unwrap_or_else(|| global_id.clone());
            for id in rel.get_refs(4).unwrap_or_default() {
                contained.insert(id, (name.clone(), global_id.clone()));
            }
        }
        let mut part_of = BTreeMap::new();
        let mut hosts = HashSet::new();
        for &(start, end) in aggregation {
            let Ok(rel) = decoder.decode_at(start, end) else { continue };
            let Some(host) = rel.get_ref(4) else { continue };
            for id in rel.get_refs(5).unwrap_or_default() {
                part_of.insert(id, host);
                hosts.insert(host);
            }
        }
        Structure { contained, part_of, hosts }
    }

    /// The storey (name, GlobalId) of element `id`, up its aggregation (at
    /// most 32 levels: a cycle in a broken file ends there).
    fn storey_of(&self, id: u32) -> (Option<String>, Option<String>) {
        let mut at = id;
        for _ in 0..32 {
            if let Some((name, gid)) = self.contained.get(&at) {
                return (Some(name.clone()), Some(gid.clone()));
            }
            match self.part_of.get(&at) {
                Some(&host) => at = host,
                None => break,
            }
        }
        (None, None)
    }
}

/// Why an element's representation gave no triangles: the item types of
/// its representations.
fn no_solid_reason(element: &DecodedEntity, decoder: &mut EntityDecoder) -> String {
    let mut items = Vec::new();
    if let Some(shape) = element.get_ref(6).and_then(|id| decoder.decode_by_id(id).ok()) {
        for rep in shape.get_refs(2).unwrap_or_default() {
            let Ok(rep) = decoder.decode_by_id(rep) else { continue };
            let label = text(&rep, 1).unwrap_or_else(|| "?".into());
            for item in rep.get_refs(3).unwrap_or_default() {
                if let Ok(item) = decoder.decode_by_id(item) {
                    items.push(format!("{} in '{label}'", item.ifc_type.name()));
                }
            }
        }
    }
    if items.is_empty() {
        "its representation holds no geometry".into()
    } else {
        format!("its representation gives no solid ({})", items.join(", "))
    }
}

/// The reader's mesh (f32 positions about an f64 origin, metres) as ours.
/// A vertex the reader computed once per face (a clipped wall's corner,
/// in a turned frame) can come out a few f32 steps apart on each: copies
/// within 2⁻²⁰ of the element's radius about its origin (8 steps) are
/// welded here, before hygiene's much finer weld.
fn to_mesh(m: &ifc_lite_geometry::Mesh) -> Mesh {
    let origin = DVec3::from_array(m.origin);
    let local: Vec<DVec3> =
        m.positions.chunks_exact(3).map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)).collect();
    let radius = local.iter().map(|p| p.abs().max_element()).fold(0.0, f64::max);
    let mut mesh = Mesh::new(
        local.into_iter().map(|p| origin + p).collect(),
        m.indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
    );
    if radius.is_finite() && radius > 0.0 {
        weld(&mut mesh, radius * 2f64.powi(-20));
    }
    mesh
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_repeated_name_takes_no_name_the_file_has() {
        let mut taken: HashSet<String> = ["Wall", "Wall (2)"].map(String::from).into();
        let mut seen = HashSet::new();
        let names: Vec<String> =
            ["Wall", "Wall", "Wall (2)", "Wall"].iter().map(|n| unique_name(n, &mut seen, &mut taken)).collect();
        assert_eq!(names, ["Wall", "Wall (3)", "Wall (2)", "Wall (4)"]);
    }
}
