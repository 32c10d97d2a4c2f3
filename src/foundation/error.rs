//! The library's one error type, named after what went wrong geometrically.
//!
//! Mesh defects are gathered per element (every defect, not only the first) so
//! a user fixes a file in one round. Manifold's status codes map to
//! [`ManifoldStatus`] in exactly one place, [`ManifoldStatus::from_code`].

use std::fmt;
use std::path::PathBuf;

/// Result with the library's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong in swarmcast.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// A mesh file is malformed.
    #[error("{}: {detail}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// What is wrong, with the line or byte offset where known.
        detail: String,
    },
    /// A model file holds no element with any geometry.
    #[error("{}: no elements (no triangles found)", path.display())]
    NoElements {
        /// The file.
        path: PathBuf,
    },
    /// One or more elements of a model have mesh defects.
    #[error("{}: {}", path.display(), ElementList(elements))]
    InvalidElements {
        /// The file.
        path: PathBuf,
        /// Every element that failed, with all its defects.
        elements: Vec<ElementDefects>,
    },
    /// The named element does not exist in the model.
    #[error("{}: no element named '{name}' (elements: {})", path.display(), available.join(", "))]
    UnknownElement {
        /// The file.
        path: PathBuf,
        /// The requested name.
        name: String,
        /// The names that do exist.
        available: Vec<String>,
    },
    /// Manifold refused a mesh or a boolean.
    #[error("{context}: Manifold reports {status}")]
    Manifold {
        /// What was being built.
        context: String,
        /// Manifold's status.
        status: ManifoldStatus,
    },
    /// A boolean whose result must not be empty came out empty.
    #[error("{context}: the result is empty")]
    EmptyResult {
        /// What was being computed.
        context: String,
    },
    /// OpenVDB threw an exception.
    #[error("{context}: OpenVDB: {message}")]
    Vdb {
        /// What was being done.
        context: String,
        /// OpenVDB's message.
        message: String,
    },
    /// A C++ engine threw where no geometric failure was expected.
    #[error("{context}: {message}")]
    Engine {
        /// What was being done.
        context: String,
        /// The exception's message.
        message: String,
    },
    /// Clusters cannot be formed as asked (sources, connectivity).
    #[error("{element}: {reason}")]
    Clustering {
        /// The element (or stage) concerned.
        element: String,
        /// What is wrong and what to change.
        reason: String,
    },
    /// A voxelization would need more voxels than allowed.
    #[error("voxel size {voxel_size_m} m needs about {needed} voxels, over the limit of {limit}; a voxel size of {suggested_m:.4} m or larger fits")]
    VoxelLimit {
        /// The requested voxel size, metres.
        voxel_size_m: f64,
        /// About how many voxels it needs.
        needed: usize,
        /// The limit.
        limit: usize,
        /// The smallest voxel size that fits, metres.
        suggested_m: f64,
    },
    /// A structural analysis cannot run as set up (supports, loads).
    #[error("{element}: {reason}")]
    Analysis {
        /// The element analysed.
        element: String,
        /// What is wrong and what to change.
        reason: String,
    },
    /// An external deflection result cannot be used for an element.
    #[error("{}: {reason}", path.display())]
    FieldImport {
        /// The result file.
        path: PathBuf,
        /// What is wrong, naming the element where it concerns one.
        reason: String,
    },
    /// The output location cannot be used.
    #[error("{}: {reason}", path.display())]
    Output {
        /// The output path.
        path: PathBuf,
        /// Why it cannot be used.
        reason: String,
    },
}

impl Error {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io { path: path.into(), source }
    }
    pub(crate) fn parse(path: impl Into<PathBuf>, detail: impl Into<String>) -> Self {
        Error::Parse { path: path.into(), detail: detail.into() }
    }
}

/// All defects found in one element.
#[derive(Debug, Clone, PartialEq)]
pub struct ElementDefects {
    /// The element's name.
    pub element: String,
    /// What is wrong with it; never empty.
    pub defects: Vec<MeshDefect>,
}

impl fmt::Display for ElementDefects {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let list: Vec<String> = self.defects.iter().map(|d| d.to_string()).collect();
        write!(f, "{}: {}", self.element, list.join("; "))
    }
}

struct ElementList<'a>(&'a [ElementDefects]);

impl fmt::Display for ElementList<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            [one] => write!(f, "{one}"),
            many => {
                write!(f, "{} elements are defective", many.len())?;
                many.iter().try_for_each(|e| write!(f, "\n  {e}"))
            }
        }
    }
}

/// A defect of one element's triangle mesh that hygiene cannot repair.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshDefect {
    /// The element has no triangles.
    #[error("no triangles")]
    Empty,
    /// Vertex coordinates that are NaN or infinite.
    #[error("{count} vertices are not finite (first: vertex {first})")]
    NonFiniteVertex {
        /// How many vertices.
        count: usize,
        /// Index of the first one.
        first: usize,
    },
    /// A triangle refers to a vertex that does not exist.
    #[error("{count} triangle corners refer to missing vertices (first: triangle {triangle} uses vertex {index}, but there are {vertices})")]
    IndexOutOfRange {
        /// How many corners.
        count: usize,
        /// First offending triangle.
        triangle: usize,
        /// The index it uses.
        index: u64,
        /// How many vertices there are.
        vertices: usize,
    },
    /// More triangles than the configured limit.
    #[error("{triangles} triangles exceed the limit of {limit}")]
    TooManyTriangles {
        /// Triangle count.
        triangles: usize,
        /// The limit.
        limit: usize,
    },
    /// The element is implausibly large for a building element.
    #[error("spans {extent_m:.4e} m, over the {limit_m} m limit (is --unit right?)")]
    TooLarge {
        /// Largest bounding-box side, metres.
        extent_m: f64,
        /// The limit, metres.
        limit_m: f64,
    },
    /// Edges used by one triangle only.
    #[error("{boundary_edges} boundary edges (mesh is open)")]
    Open {
        /// How many.
        boundary_edges: usize,
    },
    /// Edges shared by more than two triangles.
    #[error("{edges} edges shared by more than two triangles (not edge-manifold)")]
    NonManifoldEdges {
        /// How many.
        edges: usize,
    },
    /// Triangles whose orientation cannot be made consistent.
    #[error("cannot be oriented consistently (non-orientable surface around triangle {triangle})")]
    NonOrientable {
        /// A triangle where the conflict shows.
        triangle: usize,
    },
    /// A closed surface that encloses (almost) nothing.
    #[error("encloses no volume ({volume_m3:.3e} m³)")]
    ZeroVolume {
        /// The enclosed volume.
        volume_m3: f64,
    },
}

/// Manifold's `Error` status, one variant per code.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ManifoldStatus {
    /// No error.
    NoError,
    /// A vertex is NaN or infinite.
    NonFiniteVertex,
    /// The mesh is not a closed 2-manifold.
    NotManifold,
    /// A triangle index is out of range.
    VertexOutOfBounds,
    /// Vertex properties have the wrong length.
    PropertiesWrongLength,
    /// Fewer than three properties per vertex.
    MissingPositionProperties,
    /// Merge vectors of different lengths.
    MergeVectorsDifferentLengths,
    /// A merge index is out of range.
    MergeIndexOutOfBounds,
    /// A transform of the wrong length.
    TransformWrongLength,
    /// Run indices of the wrong length.
    RunIndexWrongLength,
    /// Face ids of the wrong length.
    FaceIdWrongLength,
    /// An invalid construction.
    InvalidConstruction,
    /// A code this version does not know.
    Unknown(i32),
}

impl ManifoldStatus {
    /// The one mapping from Manifold's `Manifold::Error` codes.
    pub(crate) fn from_code(code: i32) -> Self {
        use ManifoldStatus::*;
        match code {
            0 => NoError,
            1 => NonFiniteVertex,
            2 => NotManifold,
            3 => VertexOutOfBounds,
            4 => PropertiesWrongLength,
            5 => MissingPositionProperties,
            6 => MergeVectorsDifferentLengths,
            7 => MergeIndexOutOfBounds,
            8 => TransformWrongLength,
            9 => RunIndexWrongLength,
            10 => FaceIdWrongLength,
            11 => InvalidConstruction,
            other => Unknown(other),
        }
    }
}

impl fmt::Display for ManifoldStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ManifoldStatus::Unknown(code) => write!(f, "unknown status {code}"),
            known => write!(f, "{known:?}"),
        }
    }
}
