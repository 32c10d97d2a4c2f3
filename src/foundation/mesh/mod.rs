//! Mesh core: the one interchange mesh type, its measures, file I/O and hygiene.
//!
//! **Input → output:** a mesh file → [`Model`] of named [`Element`]s whose
//! meshes are closed, edge- and vertex-manifold, consistently oriented
//! outward, in metres.
//!
//! # The interchange type [`Mesh`]
//! Like Manifold's `MeshGL`, [`Mesh`] is the only mesh shape that moves
//! between stages and to or from tobj, Manifold, OpenVDB and obvhs:
//! - `positions`: one `DVec3` per vertex, in metres (SI), world frame unless a
//!   stage says otherwise.
//! - `triangles`: three indices into `positions` per triangle, counter-clockwise
//!   seen from outside (right-hand normal points out of the material).
//! - `scalars`: optional per-vertex scalar properties (for example a PLY's
//!   `deflection`), each exactly `positions.len()` long.
//!
//! A [`Mesh`] on its own promises nothing; an [`Element`] can only be made by
//! [`hygiene::prepare_element`], so holding one means its mesh passed every
//! check in [`hygiene`].

pub mod hygiene;
pub mod io;
mod measure;
mod topology;
mod weld;

pub use hygiene::{prepare_element, HygieneParams, Repairs};
pub use measure::{touching_pairs, Aabb};
pub use topology::{split_nonmanifold_vertices, split_sheets, EdgeCensus};

use glam::DVec3;

/// A triangle mesh in the interchange layout described in the module docs.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions, metres.
    pub positions: Vec<DVec3>,
    /// Vertex indices, three per triangle, counter-clockwise from outside.
    pub triangles: Vec<[u32; 3]>,
    /// Extra per-vertex scalar properties.
    pub scalars: Vec<VertexScalar>,
}

/// A named per-vertex scalar property (one value per vertex).
#[derive(Debug, Clone, PartialEq)]
pub struct VertexScalar {
    /// Property name as in the source file.
    pub name: String,
    /// One value per vertex.
    pub values: Vec<f64>,
}

impl Mesh {
    /// A mesh from positions and triangles, no scalars.
    pub fn new(positions: Vec<DVec3>, triangles: Vec<[u32; 3]>) -> Self {
        Mesh { positions, triangles, scalars: Vec::new() }
    }

    /// The three corner positions of triangle `t`.
    pub fn corners(&self, t: usize) -> [DVec3; 3] {
        let [a, b, c] = self.triangles[t];
        [self.positions[a as usize], self.positions[b as usize], self.positions[c as usize]]
    }

    /// Positions flattened to `x, y, z, x, y, z, …` (Manifold's layout).
    pub fn flat_positions(&self) -> Vec<f64> {
        self.positions.iter().flat_map(|p| p.to_array()).collect()
    }

    /// Triangle indices flattened to `a, b, c, a, b, c, …`.
    pub fn flat_triangles(&self) -> Vec<u32> {
        self.triangles.iter().flatten().copied().collect()
    }

    /// Builds a mesh from flat arrays (the inverse of the two flatteners).
    pub fn from_flat(positions: &[f64], triangles: &[u32]) -> Self {
        Mesh::new(
            positions.chunks_exact(3).map(|p| DVec3::new(p[0], p[1], p[2])).collect(),
            triangles.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
        )
    }

    /// This mesh with every position mapped by `f` (scalars kept).
    pub fn map_positions(&self, f: impl Fn(DVec3) -> DVec3) -> Mesh {
        Mesh {
            positions: self.positions.iter().map(|&p| f(p)).collect(),
            triangles: self.triangles.clone(),
            scalars: self.scalars.clone(),
        }
    }

    /// The same mesh with vertices sorted by position and triangles sorted
    /// (each rotated to start at its smallest index, winding kept): a
    /// canonical order, so equal geometry is written byte-identically
    /// whatever order an engine produced it in. Scalars follow their vertices.
    pub fn canonical(&self) -> Mesh {
        let mut order: Vec<u32> = (0..self.positions.len() as u32).collect();
        order.sort_by(|&a, &b| {
            let (p, q) = (self.positions[a as usize], self.positions[b as usize]);
            p.x.total_cmp(&q.x).then(p.y.total_cmp(&q.y)).then(p.z.total_cmp(&q.z)).then(a.cmp(&b))
        });
        let mut remap = vec![0u32; order.len()];
        for (new, &old) in order.iter().enumerate() {
            remap[old as usize] = new as u32;
        }
        let mut triangles: Vec<[u32; 3]> = self
            .triangles
            .iter()
            .map(|t| {
                let t = t.map(|i| remap[i as usize]);
                let k = (0..3).min_by_key(|&k| t[k]).unwrap();
                [t[k], t[(k + 1) % 3], t[(k + 2) % 3]]
            })
            .collect();
        triangles.sort_unstable();
        Mesh {
            positions: order.iter().map(|&i| self.positions[i as usize]).collect(),
            triangles,
            scalars: self
                .scalars
                .iter()
                .map(|s| VertexScalar {
                    name: s.name.clone(),
                    values: order.iter().map(|&i| s.values[i as usize]).collect(),
                })
                .collect(),
        }
    }

    /// Appends `other`, re-indexing its triangles. Scalars are dropped unless
    /// both meshes carry the same names.
    pub fn append(&mut self, other: &Mesh) {
        let offset = self.positions.len() as u32;
        let same_scalars = self.scalars.len() == other.scalars.len()
            && self.scalars.iter().zip(&other.scalars).all(|(a, b)| a.name == b.name);
        if same_scalars {
            for (a, b) in self.scalars.iter_mut().zip(&other.scalars) {
                a.values.extend_from_slice(&b.values);
            }
        } else {
            self.scalars.clear();
        }
        self.positions.extend_from_slice(&other.positions);
        self.triangles.extend(other.triangles.iter().map(|t| t.map(|i| i + offset)));
    }
}

/// Where an element came from in a BIM model: what an IFC file says of it.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct BimIdentity {
    /// Its `GlobalId` (22 characters).
    pub global_id: String,
    /// Its IFC class, as the file's schema names it (`IfcWall`).
    pub ifc_class: String,
    /// The storey (or other spatial structure) that contains it, directly
    /// or through the element it is a part of.
    pub storey: Option<String>,
    /// That storey's `GlobalId`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub storey_global_id: Option<String>,
}

impl BimIdentity {
    /// `<name> (<class> <GlobalId>)`: how messages name an element of a
    /// BIM model.
    pub fn label(&self, name: &str) -> String {
        format!("{name} ({} {})", self.ifc_class, self.global_id)
    }
}

/// One building element: a name and a mesh that passed hygiene.
#[derive(Debug, Clone)]
pub struct Element {
    name: String,
    mesh: Mesh,
    repairs: Repairs,
    bim: Option<BimIdentity>,
}

impl Element {
    /// The element's name (OBJ object or group, STL solid name, or file stem).
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Its closed, manifold, outward-oriented mesh in metres.
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }
    /// What hygiene changed to get there.
    pub fn repairs(&self) -> &Repairs {
        &self.repairs
    }
    /// Its identity in the BIM model it was read from (IFC input).
    pub fn bim(&self) -> Option<&BimIdentity> {
        self.bim.as_ref()
    }
    /// The element with its BIM identity.
    pub fn with_bim(mut self, bim: Option<BimIdentity>) -> Element {
        self.bim = bim;
        self
    }
}

/// A building model: the elements of one file, in file order.
#[derive(Debug, Clone)]
pub struct Model {
    /// The file it came from.
    pub source: std::path::PathBuf,
    /// Its elements.
    pub elements: Vec<Element>,
    /// Elements of an IFC model whose geometry could not be read; they are
    /// not in `elements`.
    pub unreadable: Vec<UnreadableElement>,
}

/// An element of a model whose geometry could not be read.
#[derive(Debug, Clone, PartialEq)]
pub struct UnreadableElement {
    /// Its name.
    pub name: String,
    /// Its identity in the BIM model.
    pub bim: Option<BimIdentity>,
    /// `<name> (<class> <GlobalId>): <reason>`.
    pub message: String,
}

impl Model {
    /// The element called `name`, or an error naming the file and the
    /// elements it has.
    pub fn element(&self, name: &str) -> crate::Result<&Element> {
        if let Some(u) = self.unreadable.iter().find(|u| u.name == name) {
            return Err(crate::Error::NoReadableElements {
                path: self.source.clone(),
                elements: vec![u.message.clone()],
            });
        }
        self.elements.iter().find(|e| e.name() == name).ok_or_else(|| crate::Error::UnknownElement {
            path: self.source.clone(),
            name: name.to_string(),
            available: self.elements.iter().map(|e| e.name().to_string()).collect(),
        })
    }
}
