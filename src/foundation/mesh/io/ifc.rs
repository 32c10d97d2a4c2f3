//! IFC (IFC2X3, IFC4, IFC4X3 STEP files) through `ifc-lite-core` (the
//! parser) and `ifc-lite-geometry` (extrusions, face sets, B-reps, mapped
//! items, boolean clipping, openings through `IfcRelVoidsElement`).
//!
//! Every building element (a subtype of `IfcBuildingElement`, in IFC4X3
//! `IfcBuiltElement`) with a representation becomes one element in world
//! coordinates, metres, keeping its `GlobalId`, class and storey. One whose
//! geometry cannot be evaluated is still returned, without triangles and
//! with the reason, so callers can list it and go on.

use super::RawElement;
use crate::foundation::error::{Error, Result};
use crate::foundation::mesh::hygiene::weld;
use crate::foundation::mesh::{BimIdentity, Mesh};
use glam::DVec3;
use ifc_lite_core::{DecodedEntity, EntityDecoder, EntityScanner, IfcType};
use ifc_lite_geometry::{void_index_from_content, GeometryRouter};
use std::cell::{Cell, RefCell};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;
use std::sync::Once;

thread_local! {
    /// What ifc-lite's scanner reported on this thread (records it dropped).
    static SCAN_REPORTS: RefCell<Vec<String>> = const { RefCell::new(Vec::new()) };
    /// Set while this thread evaluates an element's geometry: a panic there
    /// is that element's failure, reported with it, not on stderr.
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

pub(super) fn read(path: &Path, bytes: &[u8]) -> Result<Vec<RawElement>> {
    let content = std::str::from_utf8(bytes).map_err(|e| {
        Error::parse(path, format!("IFC: not a text STEP file (byte {} is not UTF-8)", e.valid_up_to()))
    })?;
    if !content.trim_start().starts_with("ISO-10303-21") {
        return Err(Error::parse(path, "IFC: not a STEP file (it does not start with ISO-10303-21)"));
    }
    install_hooks();
    SCAN_REPORTS.with(|r| r.borrow_mut().clear());
    let mut decoder = EntityDecoder::new(content);
    // Positions relative to each element's centre (f64), so building-scale
    // coordinates keep their precision through the reader's f32 meshes.
    let router = GeometryRouter::with_scale_and_local_frame(decoder.length_unit_scale(), true);
    let voids = void_index_from_content(content, &mut decoder);

    let mut products = Vec::new();
    let mut containment = Vec::new();
    let mut scanner = EntityScanner::new(content);
    while let Some((_, type_name, start, end)) = scanner.next_entity() {
        let kind = IfcType::from_str(type_name);
        if kind.is_subtype_of(IfcType::IfcBuildingElement) || kind.is_subtype_of(IfcType::IfcBuiltElement) {
            products.push((start, end));
        } else if kind == IfcType::IfcRelContainedInSpatialStructure {
            containment.push((start, end));
        }
    }
    let storeys = storeys_of(&mut decoder, &containment);

    let mut elements = Vec::new();
    let mut names: HashMap<String, usize> = HashMap::new();
    for (start, end) in products {
        let Ok(entity) = decoder.decode_at(start, end) else { continue };
        if entity.get_ref(6).is_none() {
            continue; // no representation: an aggregate whose parts carry the geometry
        }
        let global_id = text(&entity, 0).unwrap_or_default();
        let ifc_class = entity.ifc_type.name().to_string();
        let name = unique_name(&mut names, text(&entity, 2).filter(|n| !n.trim().is_empty()), &ifc_class, &global_id);
        EVALUATING.with(|e| e.set(true));
        let evaluated = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            router.process_element_with_voids(&entity, &mut decoder, &voids)
        }));
        EVALUATING.with(|e| e.set(false));
        let (mesh, unreadable) = match evaluated {
            Ok(Ok(m)) if !m.indices.is_empty() => (to_mesh(&m), None),
            Ok(Ok(_)) => (Mesh::default(), Some(no_solid_reason(&entity, &mut decoder))),
            Ok(Err(e)) => (Mesh::default(), Some(format!("its geometry cannot be evaluated: {e}"))),
            Err(_) => {
                (Mesh::default(), Some("its geometry cannot be evaluated (the IFC geometry reader failed)".into()))
            }
        };
        let storey = storeys.get(&entity.id).cloned();
        elements.push(RawElement { name, mesh, bim: Some(BimIdentity { global_id, ifc_class, storey }), unreadable });
    }
    // A record the scanner dropped (unterminated, an id out of range) means
    // the elements above may be an incomplete view of the file.
    let reports = SCAN_REPORTS.with(|r| std::mem::take(&mut *r.borrow_mut()));
    if !reports.is_empty() {
        return Err(Error::parse(path, format!("IFC: the file is malformed: {}", reports.join("; "))));
    }
    Ok(elements)
}

/// The element's own name, or its class and GlobalId; a repeated name gets
/// ` (2)`, ` (3)`, … in file order.
fn unique_name(seen: &mut HashMap<String, usize>, name: Option<String>, class: &str, global_id: &str) -> String {
    let base = name.unwrap_or_else(|| format!("{class} {global_id}"));
    let count = seen.entry(base.clone()).or_insert(0);
    *count += 1;
    if *count == 1 {
        base
    } else {
        format!("{base} ({count})")
    }
}

fn text(entity: &DecodedEntity, index: usize) -> Option<String> {
    entity.get(index).and_then(|a| a.as_string()).map(str::to_string)
}

/// Element id → the name of the storey (or other spatial structure) that
/// contains it.
fn storeys_of(decoder: &mut EntityDecoder, relations: &[(usize, usize)]) -> BTreeMap<u32, String> {
    let mut storeys = BTreeMap::new();
    for &(start, end) in relations {
        let Ok(rel) = decoder.decode_at(start, end) else { continue };
        let Some(structure) = rel.get_ref(5).and_then(|id| decoder.decode_by_id(id).ok()) else { continue };
        let name = text(&structure, 2).unwrap_or_else(|| text(&structure, 0).unwrap_or_default());
        for id in rel.get_refs(4).unwrap_or_default() {
            storeys.insert(id, name.clone());
        }
    }
    storeys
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
