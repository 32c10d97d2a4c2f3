//! The model back to BIM, `model.ifc` (IFC4, STEP): what a BIM coordinator
//! merges into the design model.
//!
//! Input: the run's report and each finished element's module meshes
//! (model coordinates, metres) → project, site, building, the input's
//! storeys; every element of the input (its `GlobalId` and class when the
//! input was IFC; a proxy otherwise) with a property set of its production
//! class; under each finished element (`IfcRelAggregates`) its modules as
//! `IfcBuildingElementPart`s with their exact meshes
//! (`IfcTriangulatedFaceSet`), quantities and figures; failed elements keep
//! their identity and say why. Invariants: the same report and meshes give
//! the same bytes (new GlobalIds are hashes of what they identify, the
//! header has no clock); every part's geometry is its module's mesh, to
//! the bit of the shortest decimal.

use crate::app::pipeline::{ElementFailure, ElementRow, ModelReport, ModuleRow};
use crate::foundation::mesh::{BimIdentity, Mesh};
use crate::stages::classify::{Class, ClassProbabilities};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::fmt::Write;

/// IFC4 building-element classes whose attributes are the nine every
/// `IfcBuildingElement` has, written as themselves; any other class (an
/// IFC2X3 `…StandardCase` aside) becomes an `IfcBuildingElementProxy`
/// with the class as its `ObjectType`.
const PLAIN_CLASSES: &[&str] = &[
    "IfcWall",
    "IfcSlab",
    "IfcColumn",
    "IfcBeam",
    "IfcMember",
    "IfcPlate",
    "IfcFooting",
    "IfcBuildingElementProxy",
    "IfcBuildingElementPart",
    "IfcCovering",
    "IfcRoof",
    "IfcStair",
    "IfcRamp",
    "IfcRailing",
    "IfcChimney",
    "IfcCurtainWall",
    "IfcShadingDevice",
];

/// One element as `model.ifc` holds it.
pub struct IfcElement<'a> {
    /// Its name.
    pub name: &'a str,
    /// Its identity in the input (IFC input).
    pub bim: Option<&'a BimIdentity>,
    /// Its `Swarmcast_Element` properties, as STEP entities.
    properties: Vec<String>,
    /// Its modules' rows and meshes (none for a failed or only classified
    /// element).
    modules: Vec<(&'a ModuleRow, &'a Mesh)>,
}

impl<'a> IfcElement<'a> {
    /// A finished element of a run: its class, method and modules.
    pub fn finished(row: &'a ElementRow, meshes: &'a [Mesh]) -> IfcElement<'a> {
        let mut element = IfcElement::classified(&row.name, row.bim.as_ref(), row.class, &row.probabilities);
        element.properties.extend([
            property_label("Method", row.method.name()),
            property_integer("Modules", row.modules.len()),
            property_label("Folder", &row.folder),
            property_boolean("AllModulesWithinLimits", row.modules.iter().all(|m| m.figures.within_limits)),
        ]);
        element.modules = row.modules.iter().zip(meshes).collect();
        element
    }

    /// A classified element (`classify`, or the start of a finished one).
    pub fn classified(
        name: &'a str,
        bim: Option<&'a BimIdentity>,
        class: Class,
        p: &ClassProbabilities,
    ) -> IfcElement<'a> {
        let properties = vec![
            property_label("ProductionClass", class.name()),
            property_real("ProbabilityStandard", p.standard),
            property_real("ProbabilityCombinatorial", p.combinatorial),
            property_real("ProbabilityCustom", p.custom),
        ];
        IfcElement { name, bim, properties, modules: Vec::new() }
    }

    /// An element that did not finish, and why.
    pub fn failed(f: &'a ElementFailure) -> IfcElement<'a> {
        let properties = vec![
            property_label("Status", if f.infeasible { "infeasible" } else { "failed" }),
            property_label("FailedStage", &f.stage),
            property_text("Error", &f.error),
        ];
        IfcElement { name: &f.name, bim: f.bim.as_deref(), properties, modules: Vec::new() }
    }
}

/// `model.ifc` for a run's `report` onto `out`, with `meshes[e][m]` the
/// mesh of module `m` of `report.elements[e]`.
pub fn run_ifc(out: &mut dyn std::io::Write, report: &ModelReport, meshes: &[Vec<Mesh>]) -> std::io::Result<()> {
    let elements: Vec<IfcElement> = report
        .elements
        .iter()
        .zip(meshes)
        .map(|(row, m)| IfcElement::finished(row, m))
        .chain(report.failed.iter().map(IfcElement::failed))
        .collect();
    model_ifc(out, &report.input.file, &report.input.sha256, &elements)
}

/// `model.ifc` onto `out`: `elements` of the input `file` (whose SHA-256
/// seeds the new GlobalIds). Written as it is made: a building's meshes
/// are never held twice.
pub fn model_ifc(
    out: &mut dyn std::io::Write,
    file: &str,
    sha256: &str,
    elements: &[IfcElement],
) -> std::io::Result<()> {
    let guid = |parts: &[&str]| global_id(sha256, parts);
    let project_name =
        std::path::Path::new(file).file_name().map_or_else(|| file.to_string(), |n| n.to_string_lossy().into_owned());
    let mut step = Step::new(out, &project_name);

    let world = step.world;
    let context = step.add(format!("IFCGEOMETRICREPRESENTATIONCONTEXT($,'Model',3,1.E-05,#{world},$)"));
    let body =
        step.add(format!("IFCGEOMETRICREPRESENTATIONSUBCONTEXT('Body','Model',*,*,*,*,#{context},$,.MODEL_VIEW.,$)"));
    let units = [
        "IFCSIUNIT(*,.LENGTHUNIT.,$,.METRE.)",
        "IFCSIUNIT(*,.AREAUNIT.,$,.SQUARE_METRE.)",
        "IFCSIUNIT(*,.VOLUMEUNIT.,$,.CUBIC_METRE.)",
        "IFCSIUNIT(*,.MASSUNIT.,.KILO.,.GRAM.)",
        "IFCSIUNIT(*,.TIMEUNIT.,$,.SECOND.)",
        "IFCSIUNIT(*,.PLANEANGLEUNIT.,$,.RADIAN.)",
    ]
    .map(|u| step.add(u.into()));
    let units = step.add(format!("IFCUNITASSIGNMENT({})", refs(&units)));
    let project = step.add(format!(
        "IFCPROJECT('{}',$,{},'swarmcast production model',$,$,$,(#{context}),#{units})",
        guid(&["project"]),
        text(&project_name)
    ));
    let site_place = step.add(format!("IFCLOCALPLACEMENT($,#{world})"));
    let site = step.add(format!("IFCSITE('{}',$,'Site',$,$,#{site_place},$,$,.ELEMENT.,$,$,$,$,$)", guid(&["site"])));
    let building_place = step.add(format!("IFCLOCALPLACEMENT(#{site_place},#{world})"));
    let building = step
        .add(format!("IFCBUILDING('{}',$,'Building',$,$,#{building_place},$,$,.ELEMENT.,$,$,$)", guid(&["building"])));
    step.aggregate(&guid(&["aggregates", "project"]), project, &[site]);
    step.aggregate(&guid(&["aggregates", "site"]), site, &[building]);

    // Storeys in the order elements first name them, by the input's storey
    // GlobalId (two buildings may both have a "Level 1"), else by name;
    // elements without one (mesh input) go on a storey named after the file.
    // An input GlobalId that is malformed or repeats (invalid IFC, but seen)
    // is replaced, so every GlobalId written is valid and unique.
    let mut used = std::collections::BTreeSet::new();
    let fresh = |used: &mut std::collections::BTreeSet<String>, given: Option<&str>, parts: &[&str]| {
        let gid = match given {
            Some(g) if is_global_id(g) && !used.contains(g) => g.to_string(),
            _ => (0..)
                .map(|k: u32| guid(&[parts, &[k.to_string().as_str()]].concat()))
                .find(|g| !used.contains(g))
                .expect("an unused GlobalId"),
        };
        used.insert(gid.clone());
        gid
    };
    let storey_key = |e: &IfcElement| {
        e.bim
            .and_then(|b| b.storey_global_id.clone().or_else(|| b.storey.clone()))
            .unwrap_or_else(|| project_name.clone())
    };
    let mut storey_keys: Vec<String> = Vec::new();
    let mut storeys: BTreeMap<String, (u32, u32, Vec<u32>)> = BTreeMap::new();
    let mut storey_ids = Vec::new();
    for e in elements {
        let key = storey_key(e);
        if storeys.contains_key(&key) {
            continue;
        }
        let name = e.bim.and_then(|b| b.storey.clone()).unwrap_or_else(|| project_name.clone());
        let gid = fresh(&mut used, e.bim.and_then(|b| b.storey_global_id.as_deref()), &["storey", &key]);
        let place = step.add(format!("IFCLOCALPLACEMENT(#{building_place},#{world})"));
        let id = step.add(format!("IFCBUILDINGSTOREY('{gid}',$,{},$,$,#{place},$,$,.ELEMENT.,$)", text(&name)));
        storey_ids.push(id);
        storey_keys.push(key.clone());
        storeys.insert(key, (id, place, Vec::new()));
    }
    step.aggregate(&guid(&["aggregates", "building"]), building, &storey_ids);

    for e in elements {
        let (_, storey_place, members) = storeys.get_mut(&storey_key(e)).expect("every storey was made");
        let gid = fresh(&mut used, e.bim.map(|b| b.global_id.as_str()), &["element", e.name]);
        let (class, object_type) = ifc4_class(e.bim.map(|b| b.ifc_class.as_str()));
        let place = step.add(format!("IFCLOCALPLACEMENT(#{storey_place},#{world})"));
        let predefined = if class == "IfcFooting" { ".NOTDEFINED." } else { "$" };
        let id = step.add(format!(
            "{}('{gid}',$,{},$,{},#{place},$,$,{predefined})",
            class.to_ascii_uppercase(),
            text(e.name),
            object_type.map_or("$".into(), |t| text(&t))
        ));
        members.push(id);
        step.property_set(
            &guid(&["pset", &gid]),
            &guid(&["pset rel", &gid]),
            "Swarmcast_Element",
            &e.properties,
            &[id],
        );
        let parts: Vec<u32> = e
            .modules
            .iter()
            .map(|(m, mesh)| module_part(&mut step, &guid, &gid, e.name, m, mesh, place, body))
            .collect();
        if !parts.is_empty() {
            step.aggregate(&guid(&["aggregates", &gid]), id, &parts);
        }
    }
    for key in &storey_keys {
        let (id, _, members) = &storeys[key];
        if !members.is_empty() {
            let rel = guid(&["contained", key]);
            step.add(format!("IFCRELCONTAINEDINSPATIALSTRUCTURE('{rel}',$,$,$,{},#{id})", refs(members)));
        }
    }
    step.finish()
}

/// One module as an `IfcBuildingElementPart`: its mesh, quantities and
/// figures.
#[allow(clippy::too_many_arguments)]
fn module_part(
    step: &mut Step,
    guid: &dyn Fn(&[&str]) -> String,
    element_gid: &str,
    element_name: &str,
    m: &ModuleRow,
    mesh: &Mesh,
    element_place: u32,
    body: u32,
) -> u32 {
    let id_text = m.id.to_string();
    let gid = guid(&["module", element_gid, &id_text]);
    let mut points = String::with_capacity(mesh.positions.len() * 48);
    for (i, p) in mesh.positions.iter().enumerate() {
        let sep = if i == 0 { "" } else { "," };
        let _ = write!(points, "{sep}({},{},{})", real(p.x), real(p.y), real(p.z));
    }
    let coordinates = step.add(format!("IFCCARTESIANPOINTLIST3D(({points}))"));
    let mut faces = String::with_capacity(mesh.triangles.len() * 24);
    for (i, t) in mesh.triangles.iter().enumerate() {
        let sep = if i == 0 { "" } else { "," };
        let _ = write!(faces, "{sep}({},{},{})", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    let face_set = step.add(format!("IFCTRIANGULATEDFACESET(#{coordinates},$,.T.,({faces}),$)"));
    let representation = step.add(format!("IFCSHAPEREPRESENTATION(#{body},'Body','Tessellation',(#{face_set}))"));
    let shape = step.add(format!("IFCPRODUCTDEFINITIONSHAPE($,$,(#{representation}))"));
    let place = step.add(format!("IFCLOCALPLACEMENT(#{element_place},#{})", step.world));
    let name = crate::app::glb::module_node_name(element_name, m.id);
    let part = step.add(format!(
        "IFCBUILDINGELEMENTPART('{gid}',$,{},$,'precast module',#{place},#{shape},{},.USERDEFINED.)",
        text(&name),
        text(&id_text)
    ));
    let f = &m.figures;
    let quantities = [
        format!("IFCQUANTITYVOLUME('NetVolume',$,$,{},$)", real(f.volume_m3)),
        format!("IFCQUANTITYWEIGHT('GrossWeight',$,$,{},$)", real(f.mass_kg)),
        format!("IFCQUANTITYLENGTH('Length',$,$,{},$)", real(f.dimensions_m[0])),
        format!("IFCQUANTITYLENGTH('Width',$,$,{},$)", real(f.dimensions_m[1])),
        format!("IFCQUANTITYLENGTH('Height',$,$,{},$)", real(f.dimensions_m[2])),
    ]
    .map(|q| step.add(q));
    let qto = step.add(format!(
        "IFCELEMENTQUANTITY('{}',$,'BaseQuantities',$,$,{})",
        guid(&["qto", &gid]),
        refs(&quantities)
    ));
    step.add(format!("IFCRELDEFINESBYPROPERTIES('{}',$,$,$,(#{part}),#{qto})", guid(&["qto rel", &gid])));

    let mut props = vec![property_integer("ModuleId", m.id), property_boolean("WithinLimits", f.within_limits)];
    if let Some(d) = m.deflection_mean {
        props.push(property_real("DeflectionMean", d));
    }
    if let Some(p) = &m.print {
        props.push(format!("IFCPROPERTYSINGLEVALUE('PrintPath',$,IFCLENGTHMEASURE({}),$)", real(p.print_path_m)));
        props
            .push(format!("IFCPROPERTYSINGLEVALUE('PrintTime',$,IFCTIMEMEASURE({}),$)", real(p.print_time_h * 3600.0)));
        props.push(format!("IFCPROPERTYSINGLEVALUE('SupportPath',$,IFCLENGTHMEASURE({}),$)", real(p.support_path_m)));
        props.push(format!(
            "IFCPROPERTYSINGLEVALUE('SupportVolume',$,IFCVOLUMEMEASURE({}),$)",
            real(p.support_volume_m3)
        ));
        props.push(format!("IFCPROPERTYSINGLEVALUE('FormworkMaterial',$,IFCMASSMEASURE({}),$)", real(p.material_kg)));
    }
    if let Some(e) = &m.print_error {
        props.push(property_text("PrintError", e));
    }
    step.property_set(&guid(&["pset", &gid]), &guid(&["pset rel", &gid]), "Swarmcast_Module", &props, &[part]);
    part
}

/// The IFC4 class an element is written as, and the `ObjectType` that
/// keeps a class written as a proxy.
fn ifc4_class(class: Option<&str>) -> (String, Option<String>) {
    let Some(class) = class else { return ("IfcBuildingElementProxy".into(), None) };
    let base = class.strip_suffix("StandardCase").or_else(|| class.strip_suffix("ElementedCase")).unwrap_or(class);
    match PLAIN_CLASSES.iter().find(|c| c.eq_ignore_ascii_case(base)) {
        Some(c) => (c.to_string(), None),
        None => ("IfcBuildingElementProxy".into(), Some(class.to_string())),
    }
}

/// STEP entities written in order as they are made, numbered from 1; the
/// first write error is kept and returned at the end.
struct Step<'w> {
    out: &'w mut dyn std::io::Write,
    count: u32,
    error: Option<std::io::Error>,
    /// The world axis placement (made first), which every placement uses.
    world: u32,
}

impl<'w> Step<'w> {
    /// Starts the file: its header, the data section and the world
    /// placement.
    fn new(out: &'w mut dyn std::io::Write, name: &str) -> Step<'w> {
        let version = env!("CARGO_PKG_VERSION");
        // No clock in the header: the same run gives the same bytes.
        let header = format!(
            "ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION(('ViewDefinition [ReferenceView]'),'2;1');\n\
             FILE_NAME({},'1970-01-01T00:00:00',(''),(''),'swarmcast {version}','swarmcast {version}','');\n\
             FILE_SCHEMA(('IFC4'));\nENDSEC;\nDATA;\n",
            text(&format!("{name} (swarmcast production model)"))
        );
        let error = out.write_all(header.as_bytes()).err();
        let mut step = Step { out, count: 0, error, world: 0 };
        let origin = step.add("IFCCARTESIANPOINT((0.,0.,0.))".into());
        step.world = step.add(format!("IFCAXIS2PLACEMENT3D(#{origin},$,$)"));
        step
    }

    fn add(&mut self, entity: String) -> u32 {
        self.count += 1;
        if self.error.is_none() {
            self.error = writeln!(self.out, "#{}={entity};", self.count).err();
        }
        self.count
    }

    fn aggregate(&mut self, gid: &str, whole: u32, parts: &[u32]) {
        self.add(format!("IFCRELAGGREGATES('{gid}',$,$,$,#{whole},{})", refs(parts)));
    }

    fn property_set(&mut self, gid: &str, rel_gid: &str, name: &str, properties: &[String], objects: &[u32]) {
        let ids: Vec<u32> = properties.iter().map(|p| self.add(p.clone())).collect();
        let set = self.add(format!("IFCPROPERTYSET('{gid}',$,{},$,{})", text(name), refs(&ids)));
        self.add(format!("IFCRELDEFINESBYPROPERTIES('{rel_gid}',$,$,$,{},#{set})", refs(objects)));
    }

    /// Ends the data section and the file.
    fn finish(self) -> std::io::Result<()> {
        match self.error {
            Some(e) => Err(e),
            None => self.out.write_all(b"ENDSEC;\nEND-ISO-10303-21;\n"),
        }
    }
}

fn refs(ids: &[u32]) -> String {
    let list: Vec<String> = ids.iter().map(|i| format!("#{i}")).collect();
    format!("({})", list.join(","))
}

fn property_label(name: &str, value: &str) -> String {
    format!("IFCPROPERTYSINGLEVALUE({},$,IFCLABEL({}),$)", text(name), text(value))
}

fn property_text(name: &str, value: &str) -> String {
    format!("IFCPROPERTYSINGLEVALUE({},$,IFCTEXT({}),$)", text(name), text(value))
}

fn property_real(name: &str, value: f64) -> String {
    format!("IFCPROPERTYSINGLEVALUE({},$,IFCREAL({}),$)", text(name), real(value))
}

fn property_integer(name: &str, value: usize) -> String {
    format!("IFCPROPERTYSINGLEVALUE({},$,IFCINTEGER({value}),$)", text(name))
}

fn property_boolean(name: &str, value: bool) -> String {
    format!("IFCPROPERTYSINGLEVALUE({},$,IFCBOOLEAN({}),$)", text(name), if value { ".T." } else { ".F." })
}

/// A STEP real: the shortest decimal that reads back as `x`, with the
/// point and the upper-case exponent STEP requires (non-finite: 0).
pub fn real(x: f64) -> String {
    if !x.is_finite() {
        return "0.".into();
    }
    let s = format!("{x:?}");
    match s.split_once('e') {
        Some((mantissa, exponent)) => {
            let point = if mantissa.contains('.') { "" } else { "." };
            format!("{mantissa}{point}E{exponent}")
        }
        None if s.contains('.') => s,
        None => format!("{s}."),
    }
}

/// A STEP string: quoted, `'` doubled, `\` doubled, anything outside
/// printable ASCII as `\X2\…\X0\` (4 hexadecimal digits a character),
/// beyond U+FFFF as `\X4\…\X0\` (8).
pub fn text(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('\'');
    let mut wide = String::new();
    let flush = |out: &mut String, wide: &mut String| {
        if !wide.is_empty() {
            out.push_str("\\X2\\");
            out.push_str(wide);
            out.push_str("\\X0\\");
            wide.clear();
        }
    };
    for c in s.chars() {
        if (' '..='~').contains(&c) {
            flush(&mut out, &mut wide);
            match c {
                '\'' => out.push_str("''"),
                '\\' => out.push_str("\\\\"),
                c => out.push(c),
            }
        } else if (c as u32) <= 0xFFFF {
            let _ = write!(wide, "{:04X}", c as u32);
        } else {
            // Beyond the basic plane: ISO 10303-21's \X4\ (8 hex digits).
            flush(&mut out, &mut wide);
            let _ = write!(out, "\\X4\\{:08X}\\X0\\", c as u32);
        }
    }
    flush(&mut out, &mut wide);
    out.push('\'');
    out
}

/// A GlobalId (IFC's 22-character base-64 form of 128 bits) that is the
/// hash of the input file's SHA-256 and `parts`.
pub fn global_id(seed: &str, parts: &[&str]) -> String {
    let mut h = Sha256::new();
    for part in std::iter::once(seed).chain(parts.iter().copied()) {
        h.update((part.len() as u64).to_le_bytes());
        h.update(part.as_bytes());
    }
    let digest = h.finalize();
    let n = u128::from_be_bytes(digest[..16].try_into().expect("16 bytes"));
    compress_guid(n)
}

/// 22 characters of IFC's GUID alphabet, the first one of `0`–`3`.
fn is_global_id(g: &str) -> bool {
    g.len() == 22
        && g.bytes().all(|c| c.is_ascii_alphanumeric() || c == b'_' || c == b'$')
        && matches!(g.as_bytes()[0], b'0'..=b'3')
}

/// IFC's compressed GUID: 2 bits, then 21 digits of 6 bits, in the
/// alphabet `0-9A-Za-z_$`.
pub fn compress_guid(n: u128) -> String {
    const ALPHABET: &[u8; 64] = b"0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz_$";
    let mut out = String::with_capacity(22);
    out.push(ALPHABET[(n >> 126) as usize] as char);
    for i in (0..21).rev() {
        out.push(ALPHABET[((n >> (6 * i)) & 63) as usize] as char);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reals_strings_and_guids_are_valid_step() {
        assert_eq!(real(1.0), "1.0");
        assert_eq!(real(1e-5), "1.E-5");
        assert_eq!(real(-2.5e20), "-2.5E20");
        assert_eq!(real(0.1).parse::<f64>().unwrap(), 0.1);
        assert_eq!(text("it's a\\b"), "'it''s a\\\\b'");
        assert_eq!(text("Säule ∅"), "'S\\X2\\00E4\\X0\\ule \\X2\\2205\\X0\\'");
        assert_eq!(text("a😀"), "'a\\X4\\0001F600\\X0\\'");
        assert_eq!(compress_guid(0), "0000000000000000000000");
        assert_eq!(compress_guid(u128::MAX), "3$$$$$$$$$$$$$$$$$$$$$");
        let a = global_id("x", &["module", "a", "1"]);
        assert_eq!(a.len(), 22);
        assert_ne!(a, global_id("x", &["module", "a1", ""]));
        assert!(is_global_id(&a) && is_global_id("3$$$$$$$$$$$$$$$$$$$$$"));
        assert!(!is_global_id("4000000000000000000000") && !is_global_id("short") && !is_global_id(""));
    }

    #[test]
    fn a_repeated_or_malformed_input_globalid_is_replaced() {
        let bim = |g: &str| BimIdentity {
            global_id: g.into(),
            ifc_class: "IfcWallStandardCase".into(),
            storey: None,
            storey_global_id: None,
        };
        let (a, b, c) = (bim("2DI0Kcs6L2xRwwrSbmhRHf"), bim("2DI0Kcs6L2xRwwrSbmhRHf"), bim("not a guid"));
        let p = ClassProbabilities { standard: 1.0, combinatorial: 0.0, custom: 0.0 };
        let elements: Vec<IfcElement> = [("one", &a), ("two", &b), ("three", &c)]
            .into_iter()
            .map(|(name, bim)| IfcElement::classified(name, Some(bim), Class::Standard, &p))
            .collect();
        let mut out = Vec::new();
        model_ifc(&mut out, "m.ifc", "seed", &elements).unwrap();
        let text = String::from_utf8(out).unwrap();
        assert_eq!(text.matches("'2DI0Kcs6L2xRwwrSbmhRHf'").count(), 1, "{text}");
        assert!(!text.contains("not a guid"));
        // IFC2X3's standard case is written as the IFC4 class.
        assert_eq!(text.matches("=IFCWALL('").count(), 3, "{text}");
        let ids: Vec<&str> = text.lines().filter_map(|l| l.split('\'').nth(1)).filter(|g| is_global_id(g)).collect();
        let unique: std::collections::BTreeSet<&&str> = ids.iter().collect();
        assert_eq!(unique.len(), ids.len(), "every GlobalId once");
    }
}
