//! The whole model as one glTF binary, `model.glb`: what designers open in
//! Blender, Rhino, web viewers and Speckle, and what `report.html` shows.
//!
//! Input: every finished element's row and its module meshes (model
//! coordinates, metres, z up) → one scene: a node per element (named after
//! it, its class and folder in `extras`, turned so that glTF's y is up),
//! under it a node per module (`<element>/module_<id>`, coloured as the
//! module pictures colour it, standard elements grey, the module's figures
//! in `extras`). Invariants: nodes = elements + modules; the same rows and
//! meshes give the same bytes; no times.

use crate::app::layout::MODEL_GLB;
use crate::app::pipeline::{ElementRow, ModuleRow};
use crate::foundation::error::{Error, Result};
use crate::foundation::mesh::Mesh;
use crate::stages::agents::module_colour;
use crate::stages::classify::Class;
use gltf::json;
use json::validation::{Checked::Valid, USize64};
use serde::Serialize;

/// A module's mesh as glTF stores it: single-precision positions and
/// 32-bit indices.
#[derive(Debug, Clone, Default)]
pub struct GlbMesh {
    /// Vertex positions, metres.
    pub positions: Vec<[f32; 3]>,
    /// Triangles, three vertex indices each.
    pub indices: Vec<u32>,
}

impl From<&Mesh> for GlbMesh {
    fn from(m: &Mesh) -> GlbMesh {
        GlbMesh {
            positions: m.positions.iter().map(|p| p.as_vec3().to_array()).collect(),
            indices: m.triangles.iter().flatten().copied().collect(),
        }
    }
}

/// An element's node's `extras`.
#[derive(Serialize)]
struct ElementExtras<'a> {
    element: &'a str,
    class: &'static str,
    folder: &'a str,
    modules: usize,
}

/// A module's node's `extras`: what its row of the report says.
#[derive(Serialize)]
struct ModuleExtras<'a> {
    element: &'a str,
    module: usize,
    volume_m3: f64,
    mass_kg: f64,
    dimensions_m: [f64; 3],
    within_limits: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    print_time_h: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    print_path_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    support_volume_m3: Option<f64>,
}

impl<'a> ModuleExtras<'a> {
    fn new(element: &'a str, m: &ModuleRow) -> Self {
        let f = &m.figures;
        ModuleExtras {
            element,
            module: m.id,
            volume_m3: f.volume_m3,
            mass_kg: f.mass_kg,
            dimensions_m: f.dimensions_m,
            within_limits: f.within_limits,
            print_time_h: m.print.as_ref().map(|p| p.print_time_h),
            print_path_m: m.print.as_ref().map(|p| p.print_path_m),
            support_volume_m3: m.print.as_ref().map(|p| p.support_volume_m3),
        }
    }
}

/// The name of a module's node (what `report.html` matches rows by).
pub fn module_node_name(element: &str, id: usize) -> String {
    format!("{element}/module_{id}")
}

fn extras(value: &impl Serialize) -> json::Extras {
    let text = serde_json::to_string(value).expect("extras serialize");
    Some(serde_json::value::RawValue::from_string(text).expect("valid JSON"))
}

fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Standard elements' modules: a concrete grey (linear).
const STANDARD_GREY: [f32; 3] = [0.34, 0.34, 0.32];

/// `model.glb` of `elements`, each with its modules' meshes (in the order
/// of its rows).
pub fn model_glb(elements: &[(&ElementRow, &[GlbMesh])]) -> Result<Vec<u8>> {
    let mut root = json::Root {
        asset: json::Asset { generator: Some("swarmcast".into()), ..Default::default() },
        ..Default::default()
    };
    let mut bin: Vec<u8> = Vec::new();
    let buffer = json::Index::new(0);
    let mut scene_nodes = Vec::new();
    // z up → glTF's y up: −90° about x.
    let half = std::f32::consts::FRAC_1_SQRT_2;
    for (row, meshes) in elements {
        let mut children = Vec::new();
        for (m, mesh) in row.modules.iter().zip(meshes.iter()) {
            let colour = match row.class {
                Class::Standard => STANDARD_GREY,
                // glTF's colour factors are linear; the pictures' are sRGB.
                _ => module_colour(m.id).map(|c| srgb_to_linear(f32::from(c) / 255.0)),
            };
            // A module without triangles keeps its node, without a mesh.
            let gltf_mesh = (!mesh.indices.is_empty()).then(|| {
                let material = root.push(json::Material {
                    name: Some(module_node_name(&row.name, m.id)),
                    pbr_metallic_roughness: json::material::PbrMetallicRoughness {
                        base_color_factor: json::material::PbrBaseColorFactor([colour[0], colour[1], colour[2], 1.0]),
                        metallic_factor: json::material::StrengthFactor(0.0),
                        roughness_factor: json::material::StrengthFactor(0.9),
                        ..Default::default()
                    },
                    ..Default::default()
                });
                let primitive = primitive(&mut root, &mut bin, buffer, mesh, material);
                root.push(json::Mesh {
                    extensions: None,
                    extras: None,
                    name: Some(module_node_name(&row.name, m.id)),
                    primitives: vec![primitive],
                    weights: None,
                })
            });
            children.push(root.push(json::Node {
                mesh: gltf_mesh,
                name: Some(module_node_name(&row.name, m.id)),
                extras: extras(&ModuleExtras::new(&row.name, m)),
                ..Default::default()
            }));
        }
        let element_extras = ElementExtras {
            element: &row.name,
            class: row.class.name(),
            folder: &row.folder,
            modules: row.modules.len(),
        };
        scene_nodes.push(root.push(json::Node {
            name: Some(row.name.clone()),
            rotation: Some(json::scene::UnitQuaternion([-half, 0.0, 0.0, half])),
            children: (!children.is_empty()).then_some(children),
            extras: extras(&element_extras),
            ..Default::default()
        }));
    }
    if !bin.is_empty() {
        root.push(json::Buffer {
            byte_length: USize64::from(bin.len()),
            extensions: None,
            extras: None,
            name: None,
            uri: None,
        });
    }
    let scene =
        root.push(json::Scene { extensions: None, extras: None, name: Some("model".into()), nodes: scene_nodes });
    root.scene = Some(scene);
    let failed = |e: String| Error::Io { path: MODEL_GLB.into(), source: std::io::Error::other(e) };
    // A binary glTF's lengths are 32-bit.
    if bin.len() as u64 + (1 << 26) > u64::from(u32::MAX) {
        return Err(failed(format!("{} bytes of geometry exceed what one binary glTF holds (4 GiB)", bin.len())));
    }
    let text = json::serialize::to_vec(&root).map_err(|e| failed(e.to_string()))?;
    let glb = gltf::binary::Glb {
        header: gltf::binary::Header { magic: *b"glTF", version: 2, length: 0 },
        json: std::borrow::Cow::Owned(text),
        bin: (!bin.is_empty()).then_some(std::borrow::Cow::Owned(bin)),
    };
    glb.to_vec().map_err(|e| failed(e.to_string()))
}

/// A triangle primitive of `mesh`: its positions and indices appended to
/// `bin`, each through its own view and accessor.
fn primitive(
    root: &mut json::Root,
    bin: &mut Vec<u8>,
    buffer: json::Index<json::Buffer>,
    mesh: &GlbMesh,
    material: json::Index<json::Material>,
) -> json::mesh::Primitive {
    let (mut min, mut max) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for p in &mesh.positions {
        for a in 0..3 {
            min[a] = min[a].min(p[a]);
            max[a] = max[a].max(p[a]);
        }
    }
    let mut view = |root: &mut json::Root, bytes: &[u8], target| {
        let offset = bin.len();
        bin.extend_from_slice(bytes);
        root.push(json::buffer::View {
            buffer,
            byte_length: USize64::from(bytes.len()),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: None,
            extensions: None,
            extras: None,
            name: None,
            target: Some(Valid(target)),
        })
    };
    let positions = view(root, bytemuck::cast_slice(&mesh.positions), json::buffer::Target::ArrayBuffer);
    let indices = view(root, bytemuck::cast_slice(&mesh.indices), json::buffer::Target::ElementArrayBuffer);
    let accessor = |view, count: usize, component, type_, bounds: Option<([f32; 3], [f32; 3])>| json::Accessor {
        buffer_view: Some(view),
        byte_offset: Some(USize64(0)),
        count: USize64::from(count),
        component_type: Valid(json::accessor::GenericComponentType(component)),
        extensions: None,
        extras: None,
        type_: Valid(type_),
        min: bounds.map(|b| json::Value::from(b.0.to_vec())),
        max: bounds.map(|b| json::Value::from(b.1.to_vec())),
        name: None,
        normalized: false,
        sparse: None,
    };
    let positions = root.push(accessor(
        positions,
        mesh.positions.len(),
        json::accessor::ComponentType::F32,
        json::accessor::Type::Vec3,
        Some((min, max)),
    ));
    let indices = root.push(accessor(
        indices,
        mesh.indices.len(),
        json::accessor::ComponentType::U32,
        json::accessor::Type::Scalar,
        None,
    ));
    json::mesh::Primitive {
        attributes: [(Valid(json::mesh::Semantic::Positions), positions)].into_iter().collect(),
        extensions: None,
        extras: None,
        indices: Some(indices),
        material: Some(material),
        mode: Valid(json::mesh::Mode::Triangles),
        targets: None,
    }
}
