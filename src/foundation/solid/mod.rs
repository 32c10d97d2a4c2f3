//! Exact solids and booleans on Manifold.
//!
//! **Input → output:** a closed manifold [`Mesh`] → [`Solid`] → booleans,
//! measures, transforms, planar slices → [`Mesh`].
//!
//! Invariants: a [`Solid`] is never in an error state (Manifold's status is
//! checked on every construction and mapped to [`Error::Manifold`]), and a
//! boolean that must not be empty returns [`Error::EmptyResult`] instead of a
//! silent empty solid. Geometry stays in `f64` (Manifold's `MeshGL64`).

use crate::foundation::error::{Error, ManifoldStatus, Result};
use crate::foundation::ffi::manifold as ffi;
use crate::foundation::mesh::Mesh;
use cxx::UniquePtr;
use glam::{DAffine3, DVec2, DVec3};

/// A closed, manifold solid.
pub struct Solid {
    inner: UniquePtr<ffi::Solid>,
}

/// A boolean operation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BooleanOp {
    /// A ∪ B.
    Union,
    /// A − B.
    Difference,
    /// A ∩ B.
    Intersection,
}

impl BooleanOp {
    fn code(self) -> i32 {
        match self {
            BooleanOp::Union => 0,
            BooleanOp::Difference => 1,
            BooleanOp::Intersection => 2,
        }
    }
}

fn engine(context: &str) -> impl FnOnce(cxx::Exception) -> Error + '_ {
    move |e| Error::Engine { context: context.to_string(), message: e.what().to_string() }
}

impl Solid {
    fn checked(inner: UniquePtr<ffi::Solid>, context: &str) -> Result<Solid> {
        let code = ffi::solid_status(&inner).map_err(engine(context))?;
        match ManifoldStatus::from_code(code) {
            ManifoldStatus::NoError => Ok(Solid { inner }),
            status => Err(Error::Manifold { context: context.to_string(), status }),
        }
    }

    /// A solid from a closed manifold mesh; `context` names it in errors.
    pub fn from_mesh(mesh: &Mesh, context: &str) -> Result<Solid> {
        let inner = ffi::solid_from_mesh(&mesh.flat_positions(), &mesh.flat_triangles())
            .map_err(engine(&format!("{context}: solid from mesh")))?;
        let solid = Solid::checked(inner, context)?;
        if solid.is_empty() && !mesh.triangles.is_empty() {
            return Err(Error::EmptyResult { context: context.to_string() });
        }
        Ok(solid)
    }

    /// The empty solid.
    pub fn empty() -> Result<Solid> {
        Solid::checked(ffi::solid_empty().map_err(engine("empty solid"))?, "empty solid")
    }

    /// Extrudes a cross-section along +z from z = 0 to `height`: `loops` are
    /// closed polygons (outer loops counter-clockwise, holes clockwise),
    /// `divisions` intermediate layers, the top turned by `twist_degrees` and
    /// scaled by `scale_top`.
    pub fn extrude(
        loops: &[Vec<DVec2>],
        height: f64,
        divisions: u32,
        twist_degrees: f64,
        scale_top: DVec2,
    ) -> Result<Solid> {
        let xy: Vec<f64> = loops.iter().flatten().flat_map(|p| [p.x, p.y]).collect();
        let lengths: Vec<u32> = loops.iter().map(|l| l.len() as u32).collect();
        let inner = ffi::solid_extrude(&xy, &lengths, height, divisions, twist_degrees, scale_top.x, scale_top.y)
            .map_err(engine("extrude"))?;
        let solid = Solid::checked(inner, "extrude")?;
        if solid.is_empty() {
            return Err(Error::EmptyResult { context: "extrude".into() });
        }
        Ok(solid)
    }

    /// A boolean with `other`; `None` when the result is empty.
    pub fn boolean(&self, other: &Solid, op: BooleanOp) -> Result<Option<Solid>> {
        self.boolean_named(other, op, &format!("{op:?}"))
    }

    /// [`boolean`](Self::boolean), its engine errors naming `context`
    /// (Manifold evaluates booleans lazily: the work, and so any exception,
    /// comes with the status check).
    fn boolean_named(&self, other: &Solid, op: BooleanOp, context: &str) -> Result<Option<Solid>> {
        let inner = ffi::solid_boolean(&self.inner, &other.inner, op.code()).map_err(engine(context))?;
        let solid = Solid::checked(inner, context)?;
        Ok((!solid.is_empty()).then_some(solid))
    }

    fn non_empty(&self, other: &Solid, op: BooleanOp, context: &str) -> Result<Solid> {
        self.boolean_named(other, op, &format!("{context}: {op:?}"))?
            .ok_or_else(|| Error::EmptyResult { context: context.to_string() })
    }

    /// A ∩ B; an empty result is an error (see [`boolean`](Self::boolean)).
    pub fn intersection(&self, other: &Solid, context: &str) -> Result<Solid> {
        self.non_empty(other, BooleanOp::Intersection, context)
    }
    /// A − B; an empty result is an error.
    pub fn difference(&self, other: &Solid, context: &str) -> Result<Solid> {
        self.non_empty(other, BooleanOp::Difference, context)
    }
    /// A ∪ B.
    pub fn union(&self, other: &Solid, context: &str) -> Result<Solid> {
        self.non_empty(other, BooleanOp::Union, context)
    }

    /// This solid moved by an affine map.
    pub fn transformed(&self, map: &DAffine3) -> Result<Solid> {
        let m = map.matrix3;
        let t = map.translation;
        let affine = [
            m.x_axis.x, m.y_axis.x, m.z_axis.x, t.x, m.x_axis.y, m.y_axis.y, m.z_axis.y, t.y, m.x_axis.z, m.y_axis.z,
            m.z_axis.z, t.z,
        ];
        let inner = ffi::solid_transform(&self.inner, &affine).map_err(engine("transform"))?;
        Solid::checked(inner, "transform")
    }

    /// Convex hull.
    pub fn hull(&self) -> Result<Solid> {
        Solid::checked(ffi::solid_hull(&self.inner).map_err(engine("hull"))?, "hull")
    }

    /// Convex hull of a point set (empty for fewer than four non-coplanar points).
    pub fn hull_of_points(points: &[DVec3]) -> Result<Solid> {
        let flat: Vec<f64> = points.iter().flat_map(|p| p.to_array()).collect();
        Solid::checked(ffi::solid_hull_of_points(&flat).map_err(engine("hull of points"))?, "hull of points")
    }

    /// A deep copy.
    pub fn try_clone(&self) -> Result<Solid> {
        Solid::checked(ffi::solid_clone(&self.inner).map_err(engine("clone"))?, "clone")
    }

    /// True for the empty solid.
    pub fn is_empty(&self) -> bool {
        ffi::solid_is_empty(&self.inner).unwrap_or(true)
    }
    /// Enclosed volume, m³.
    pub fn volume(&self) -> f64 {
        ffi::solid_volume(&self.inner).unwrap_or(f64::NAN)
    }
    /// Surface area, m².
    pub fn surface_area(&self) -> f64 {
        ffi::solid_surface_area(&self.inner).unwrap_or(f64::NAN)
    }
    /// Topological genus (0 for a ball, 1 for a torus).
    pub fn genus(&self) -> i32 {
        ffi::solid_genus(&self.inner).unwrap_or(i32::MIN)
    }
    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        ffi::solid_num_triangles(&self.inner).unwrap_or(0)
    }
    /// Number of pieces of material (voids inside a piece belong to it).
    pub fn component_count(&self) -> Result<usize> {
        ffi::solid_num_components(&self.inner).map_err(engine("decompose"))
    }

    /// The pieces of material, each with the voids inside it (Manifold's
    /// decomposition keeps them together), largest volume first (ties keep
    /// Manifold's order).
    pub fn components(&self) -> Result<Vec<Solid>> {
        let list = ffi::solid_decompose(&self.inner).map_err(engine("decompose"))?;
        let n = ffi::solid_list_len(&list).map_err(engine("decompose"))?;
        let mut parts = (0..n)
            .map(|i| Solid::checked(ffi::solid_list_get(&list, i).map_err(engine("decompose"))?, "component"))
            .collect::<Result<Vec<_>>>()?;
        parts.sort_by(|a, b| b.volume().total_cmp(&a.volume()));
        Ok(parts)
    }

    /// The solid as a mesh (closed, manifold, outward), in canonical order
    /// ([`Mesh::canonical`]): Manifold orders its output by internal mesh ids
    /// that depend on how threads interleaved, the canonical order does not.
    pub fn to_mesh(&self) -> Result<Mesh> {
        let mut positions = Vec::new();
        let mut triangles = Vec::new();
        ffi::solid_to_mesh(&self.inner, &mut positions, &mut triangles).map_err(engine("to mesh"))?;
        Ok(Mesh::from_flat(&positions, &triangles).canonical())
    }

    /// The section at height `z`: closed loops of points, counter-clockwise
    /// around material, clockwise around holes.
    pub fn slice(&self, z: f64) -> Result<Vec<Vec<DVec2>>> {
        let mut xy = Vec::new();
        let mut lengths = Vec::new();
        ffi::solid_slice(&self.inner, z, &mut xy, &mut lengths).map_err(engine("slice"))?;
        let mut points = xy.chunks_exact(2).map(|p| DVec2::new(p[0], p[1]));
        Ok(lengths.iter().map(|&n| points.by_ref().take(n as usize).collect()).collect())
    }
}
