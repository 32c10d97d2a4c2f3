//! The library's one error type, named after what went wrong geometrically.
//!
//! Mesh defects are gathered per element (every defect, not only the first) so
//! a user fixes a file in one round. Manifold's status codes map to
//! [`ManifoldStatus`] in exactly one place, [`ManifoldStatus::from_code`].

use glam::{DVec3, IVec3};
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
    /// A plot or picture could not be drawn.
    #[error("{context}: {message}")]
    Drawing {
        /// What was being drawn.
        context: String,
        /// The plotting library's message.
        message: String,
    },
    /// Clusters or agents cannot be set up as asked (sources, connectivity).
    #[error("{element}: {problem}")]
    Clustering {
        /// The element (or stage) concerned.
        element: String,
        /// What is wrong.
        problem: ClusteringProblem,
    },
    /// An element no split into modules can bring within the limits
    /// (checked before the agents run).
    #[error("{element}: cannot be split within the limits: {problem}")]
    Infeasible {
        /// The element.
        element: String,
        /// What cannot fit, with the measured figure and the limit.
        problem: Infeasibility,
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
    /// A voxel size or voxel limit that no voxelization can use.
    #[error("voxel size {voxel_size_m} m and a limit of {max_voxels} voxels are not usable: the size must be a positive length and the limit at least 1")]
    VoxelSettings {
        /// The voxel size, metres.
        voxel_size_m: f64,
        /// The voxel limit.
        max_voxels: usize,
    },
    /// A structural analysis cannot run as set up (supports, loads, solver).
    #[error("{element}: {problem}")]
    Analysis {
        /// The element analysed.
        element: String,
        /// What is wrong.
        problem: AnalysisProblem,
    },
    /// An external deflection result cannot be used for an element.
    #[error("{}: {problem}", path.display())]
    FieldImport {
        /// The result file.
        path: PathBuf,
        /// What is wrong, naming the element where it concerns one.
        problem: FieldImportProblem,
    },
    /// Shard folders that do not make one run.
    #[error("cannot merge: {detail}")]
    Merge {
        /// Which folders and what differs.
        detail: String,
    },
    /// No element of a model file could be read.
    #[error("{}: no element could be read:\n  {}", path.display(), elements.join("\n  "))]
    NoReadableElements {
        /// The file.
        path: PathBuf,
        /// Why each element could not be read.
        elements: Vec<String>,
    },
    /// Elements of a model could not be classified.
    #[error("{}: {} elements could not be classified:\n  {}", path.display(), elements.len(), elements.join("\n  "))]
    Unclassified {
        /// The file.
        path: PathBuf,
        /// Each element and why.
        elements: Vec<String>,
    },
    /// A module file for `print` holds more (or less) than one module.
    #[error("{}: holds {elements} elements, one module per file is needed", path.display())]
    NotOneModule {
        /// The file.
        path: PathBuf,
        /// How many elements it holds.
        elements: usize,
    },
    /// A stage would need more memory than the budget allows.
    #[error("{stage} would need about {} of memory, over the limit of {}{}", gigabytes(*estimate_bytes), gigabytes(*limit_bytes), implausible(*extent_m))]
    MemoryLimit {
        /// The stage (for example "formwork offset").
        stage: &'static str,
        /// Its estimated peak, bytes.
        estimate_bytes: u64,
        /// The budget, bytes.
        limit_bytes: u64,
        /// The object's largest extent, metres.
        extent_m: f64,
        /// The setting that would bring it under the limit.
        hint: MemoryHint,
    },
    /// An error while working on one input file of several (`print`'s modules).
    #[error("{}: {error}", path.display())]
    InFile {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        error: Box<Error>,
    },
    /// A configuration file or option is not a valid `swarmcast.toml`.
    #[error("{origin}: {detail}")]
    Config {
        /// The file (or "the command line") the setting came from.
        origin: String,
        /// What is wrong, naming the key.
        detail: String,
    },
    /// The output location cannot be used.
    #[error("{}: {problem}", path.display())]
    Output {
        /// The output path.
        path: PathBuf,
        /// Why it cannot be used.
        problem: OutputProblem,
    },
    /// Refined interface cells would not fit the cutters' lattice coordinates.
    #[error(
        "{cells} lattice cells along an axis (at {refine} fine cells per voxel) exceed the cutters' lattice of {limit}"
    )]
    LatticeTooLarge {
        /// Fine lattice cells along the longest axis.
        cells: i64,
        /// Fine cells per voxel edge.
        refine: u32,
        /// The most the cutters' packed coordinates hold.
        limit: i64,
    },
    /// Internal: a label repair stepped outside the box it labels.
    #[error("{context}: a repair reached cell {cell}, outside the labelled box")]
    RepairOutsideBox {
        /// Which repair.
        context: String,
        /// The lattice cell it reached.
        cell: IVec3,
    },
    /// Formwork shell settings that cannot make a shell.
    #[error(
        "formwork shell: wall thickness {wall_thickness_m} m and voxel fraction {voxel_fraction} must both be positive"
    )]
    ShellSettings {
        /// The wall thickness, metres.
        wall_thickness_m: f64,
        /// The offset voxel as a fraction of the wall thickness.
        voxel_fraction: f64,
    },
    /// A standard element cannot be divided into pieces under the mass limit.
    #[error(
        "{element}: dividing the standard element: pieces stay heavier than {max_mass_kg} kg at {max_pieces} bays"
    )]
    TooHeavy {
        /// The element.
        element: String,
        /// The mass limit, kg.
        max_mass_kg: f64,
        /// The most bays tried.
        max_pieces: usize,
    },
    /// A classifier file has the wrong shape or values.
    #[error("{}: {problem}", path.display())]
    Classifier {
        /// The classifier file.
        path: PathBuf,
        /// What is wrong, naming the field.
        problem: ClassifierProblem,
    },
}

impl Error {
    /// Whether the error says the element cannot be split within its
    /// limits (`run` flags it with exit code 3, not as a failure).
    pub fn is_infeasible(&self) -> bool {
        matches!(self, Error::Infeasible { .. })
    }

    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io { path: path.into(), source }
    }
    pub(crate) fn parse(path: impl Into<PathBuf>, detail: impl Into<String>) -> Self {
        Error::Parse { path: path.into(), detail: detail.into() }
    }

    /// Which setting to change, and which way, when one would help. Each
    /// caller words it in its own terms (command-line options, or the keys
    /// of `swarmcast.toml`).
    pub fn hint(&self) -> Option<Hint> {
        use AnalysisProblem as A;
        use ClusteringProblem as C;
        use FieldImportProblem as F;
        match self {
            Error::InvalidElements { elements, .. } => elements
                .iter()
                .flat_map(|e| &e.defects)
                .any(|d| matches!(d, MeshDefect::TooLarge { .. }))
                .then_some(Hint::CheckUnit),
            Error::VoxelLimit { suggested_m, .. } => Some(Hint::LargerVoxel { at_least_m: *suggested_m }),
            Error::VoxelSettings { .. } => Some(Hint::UsableVoxelSettings),
            Error::Clustering { problem, .. } => match problem {
                C::PairNotConnected { .. } | C::Unreached { .. } => Some(Hint::SmallerVoxel),
                C::TooFewVoxels { .. } | C::SourcePaths { .. } => Some(Hint::SmallerVoxelOrFewerModules),
                C::NoModules
                | C::OddStarts { .. }
                | C::StartNotMaterial { .. }
                | C::FieldLength { .. }
                | C::MissingSourceVoxel { .. }
                | C::EmptySourceSet { .. } => None,
            },
            Error::Analysis { problem, .. } => Some(match problem {
                A::NoSupports | A::NotSupported { held: false, .. } => Hint::AddSupport,
                A::SupportHoldsNothing { .. } => Hint::MoveSupport,
                A::NotSupported { held: true, .. } | A::Singular => Hint::SpreadSupports,
                A::LoadOffMaterial { .. } | A::LoadFindsNoSurface { .. } => Hint::MoveLoad,
                A::NoVoxels { .. } => Hint::SmallerVoxel,
                A::NotConverged { .. } => Hint::MoreSolverIterations,
            }),
            Error::FieldImport { problem: F::AmbiguousProperty { .. } | F::NoSuchProperty { .. }, .. } => {
                Some(Hint::NameFieldProperty)
            }
            Error::Output { problem: OutputProblem::NotAFolder | OutputProblem::ForeignFolder, .. } => {
                Some(Hint::OtherOutputFolder)
            }
            Error::LatticeTooLarge { .. } => Some(Hint::LargerVoxelOrCoarserRefine),
            Error::ShellSettings { .. } => Some(Hint::UsableShellSettings),
            Error::TooHeavy { .. } => Some(Hint::CheckMassUnit),
            Error::Infeasible { problem, .. } => Some(match problem {
                Infeasibility::ThickerThanLimit { .. } => Hint::CutThroughThickness,
                Infeasibility::LighterThanMinimum { .. } | Infeasibility::MinimumMassTooHigh { .. } => {
                    Hint::LowerMinimumMass
                }
            }),
            Error::Classifier { .. } => Some(Hint::RetrainClassifier),
            Error::MemoryLimit { extent_m, .. } if *extent_m > IMPLAUSIBLE_EXTENT_M => Some(Hint::CheckUnit),
            Error::MemoryLimit { hint, .. } => Some(Hint::LessMemory(*hint)),
            Error::InFile { error, .. } => error.hint(),
            _ => None,
        }
    }
}

/// The setting an [`Error`] points at and which way to change it, for the
/// caller to word in its own terms (`--voxel` on the command line,
/// `[voxel] voxel_size` in `swarmcast.toml`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Hint {
    /// A larger voxel size (at least this, metres), or a higher voxel limit.
    LargerVoxel {
        /// The smallest voxel size that fits the limit, metres.
        at_least_m: f64,
    },
    /// A positive voxel size and a voxel limit of at least 1.
    UsableVoxelSettings,
    /// A smaller voxel size (the element falls apart or vanishes at this one).
    SmallerVoxel,
    /// A smaller voxel size or fewer modules.
    SmallerVoxelOrFewerModules,
    /// A (first) support, or one that reaches every part.
    AddSupport,
    /// Supports placed where the element is.
    MoveSupport,
    /// Supports not all on one line, or more fixed directions.
    SpreadSupports,
    /// Loads placed on the element.
    MoveLoad,
    /// More solver iterations or a looser tolerance.
    MoreSolverIterations,
    /// Name the vertex property that holds the imported result.
    NameFieldProperty,
    /// Another output folder.
    OtherOutputFolder,
    /// Check the model file's length unit.
    CheckUnit,
    /// A larger voxel size or fewer fine cells per voxel near interfaces.
    LargerVoxelOrCoarserRefine,
    /// Check the module mass limit (kilograms).
    CheckMassUnit,
    /// Let modules cut through the element's thickness, or a larger
    /// dimension limit.
    CutThroughThickness,
    /// A lower minimum module mass.
    LowerMinimumMass,
    /// A positive formwork wall thickness and offset voxel fraction.
    UsableShellSettings,
    /// A classifier written by `swarmcast train`, or the shipped one.
    RetrainClassifier,
    /// The setting that brings a stage under the memory limit, or a higher limit.
    LessMemory(MemoryHint),
}

/// Why an element cannot be split within its limits.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum Infeasibility {
    /// Its thickness (the smallest side of its minimum box, which modules
    /// do not cut through unless allowed) exceeds the dimension limit.
    #[error("its thickness is {thickness_m:.3} m, over the {max_dimension_m} m module dimension limit, and modules do not cut through an element's thickness")]
    ThickerThanLimit {
        /// The smallest side of its minimum box, m.
        thickness_m: f64,
        /// The limit, m.
        max_dimension_m: f64,
    },
    /// The whole element is lighter than the lightest module allowed.
    #[error("the whole element weighs {mass_kg:.0} kg, under the {min_mass_kg} kg minimum module mass")]
    LighterThanMinimum {
        /// Its mass, kg.
        mass_kg: f64,
        /// The minimum module mass, kg.
        min_mass_kg: f64,
    },
    /// It needs more modules than its mass allows at the minimum mass.
    #[error("it needs at least {least_modules} modules within {max_dimension_m} m and {max_mass_kg} kg, but {mass_kg:.0} kg makes at most {most_modules} of at least {min_mass_kg} kg")]
    MinimumMassTooHigh {
        /// The lower bound on the module count.
        least_modules: usize,
        /// The most modules of at least the minimum mass.
        most_modules: usize,
        /// Its mass, kg.
        mass_kg: f64,
        /// The limits.
        max_dimension_m: f64,
        /// See `max_dimension_m`.
        max_mass_kg: f64,
        /// See `max_dimension_m`.
        min_mass_kg: f64,
    },
}

/// Over this extent an object is implausible for swarmcast's stages (a
/// precast module or element); a memory refusal then asks for the unit.
pub const IMPLAUSIBLE_EXTENT_M: f64 = 20.0;

fn gigabytes(bytes: u64) -> String {
    let gb = bytes as f64 / 1e9;
    if gb >= 1e3 {
        format!("{:.1} TB", gb / 1e3)
    } else if gb >= 0.1 {
        format!("{gb:.1} GB")
    } else {
        format!("{:.0} MB", gb * 1e3)
    }
}

fn implausible(extent_m: f64) -> String {
    if extent_m > IMPLAUSIBLE_EXTENT_M {
        format!(" (the object is {extent_m:.0} m across: is the length unit right?)")
    } else {
        String::new()
    }
}

/// The setting that brings a stage under the memory budget.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MemoryHint {
    /// A voxel size of at least this, metres.
    LargerVoxel {
        /// The voxel size that fits, metres.
        at_least_m: f64,
    },
    /// A coarser formwork offset: a voxel fraction of at least this (or a
    /// thicker wall).
    CoarserOffset {
        /// The voxel fraction that fits.
        voxel_fraction_at_least: f64,
    },
    /// A larger voxel size or fewer fine cells per voxel near interfaces.
    CoarserRefine,
}

/// Why clusters or agents cannot be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ClusteringProblem {
    /// The two agents of a pair have no path through the material.
    #[error("two agents of a pair are not connected through the material (the element has separate parts at {voxel_size_m} m)")]
    PairNotConnected {
        /// The voxel size, metres.
        voxel_size_m: f64,
    },
    /// Voxels no source reaches through the material.
    #[error("{voxels} voxels are not connected to any source through the material (the element has separate parts at {voxel_size_m} m)")]
    Unreached {
        /// How many voxels.
        voxels: usize,
        /// The voxel size, metres.
        voxel_size_m: f64,
    },
    /// Fewer voxels than the modules need.
    #[error("too few voxels: {voxels} for {modules} modules at {voxel_size_m} m (at least {needed} are needed)")]
    TooFewVoxels {
        /// The element's voxels.
        voxels: usize,
        /// The modules asked for.
        modules: usize,
        /// The voxel size, metres.
        voxel_size_m: f64,
        /// The fewest voxels that would do.
        needed: usize,
    },
    /// No modules asked for.
    #[error("at least one module is needed")]
    NoModules,
    /// Start positions that do not pair up.
    #[error("{starts} start positions: two per module are needed")]
    OddStarts {
        /// How many were given.
        starts: usize,
    },
    /// A start position off the material.
    #[error("start voxel {voxel} is not material")]
    StartNotMaterial {
        /// The voxel index coordinates.
        voxel: IVec3,
    },
    /// A deflection field of the wrong length.
    #[error("the deflection field has {values} values for {voxels} voxels")]
    FieldLength {
        /// Values in the field.
        values: usize,
        /// Voxels of the element.
        voxels: usize,
    },
    /// Random source paths kept landing on voxels already taken.
    #[error("could not place {modules} distinct source paths in {attempts} attempts")]
    SourcePaths {
        /// The modules asked for.
        modules: usize,
        /// Attempts made.
        attempts: usize,
    },
    /// A source voxel index past the graph.
    #[error("source voxel {voxel} does not exist (there are {voxels} voxels)")]
    MissingSourceVoxel {
        /// The index.
        voxel: u32,
        /// Voxels in the graph.
        voxels: usize,
    },
    /// A source set with no voxel.
    #[error("source set {set} is empty")]
    EmptySourceSet {
        /// Its index.
        set: usize,
    },
}

/// The extent of an element, metres, for messages about where things are.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElementSpan {
    /// Lowest corner.
    pub min: DVec3,
    /// Highest corner.
    pub max: DVec3,
}

impl fmt::Display for ElementSpan {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (a, b) = (self.min, self.max);
        write!(f, "the element spans x {:.3}…{:.3}, y {:.3}…{:.3}, z {:.3}…{:.3} m", a.x, b.x, a.y, b.y, a.z, b.z)
    }
}

/// Why a structural analysis cannot run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnalysisProblem {
    /// No supports at all.
    #[error("no supports: the element would float free")]
    NoSupports,
    /// A support whose region holds no node (or that fixes no direction).
    #[error("support {support} ({region}) holds no node of the element: {span}")]
    SupportHoldsNothing {
        /// Its number, from 1.
        support: usize,
        /// Its region, as written.
        region: String,
        /// Where the element is.
        span: ElementSpan,
    },
    /// A point or line load away from the material.
    #[error("load {load} acts at ({:.3}, {:.3}, {:.3}), more than one voxel ({voxel_size_m} m) from the material; {span}", at.x, at.y, at.z)]
    LoadOffMaterial {
        /// Its number, from 1.
        load: usize,
        /// Where it acts, metres.
        at: DVec3,
        /// The voxel size, metres.
        voxel_size_m: f64,
        /// Where the element is.
        span: ElementSpan,
    },
    /// An area load whose region has no surface facing it.
    #[error("load {load} ({region}) finds no surface of the element to act on: {span}")]
    LoadFindsNoSurface {
        /// Its number, from 1.
        load: usize,
        /// Its region, as written.
        region: String,
        /// Where the element is.
        span: ElementSpan,
    },
    /// A connected part free to move as a rigid body.
    #[error(
        "a part of {nodes} nodes around ({:.3}, {:.3}, {:.3}) is not supported: {}",
        centre.x,
        centre.y,
        centre.z,
        if *held { "its supports leave it free to slide or turn" } else { "no support reaches it" }
    )]
    NotSupported {
        /// Nodes in the part.
        nodes: usize,
        /// Its centre, metres.
        centre: DVec3,
        /// Whether any support holds some of its nodes.
        held: bool,
    },
    /// The element has no voxels.
    #[error("no voxels: the element is thinner than the voxel size ({voxel_size_m} m)")]
    NoVoxels {
        /// The voxel size, metres.
        voxel_size_m: f64,
    },
    /// The stiffness matrix has no inverse.
    #[error("the stiffness matrix is singular: the supports do not hold the element")]
    Singular,
    /// The iterative solver stopped short.
    #[error("the solver did not converge in {iterations} iterations (relative residual {relative_residual:.1e}, asked {tolerance:.1e})")]
    NotConverged {
        /// Iterations run.
        iterations: usize,
        /// ‖b − A·u‖ / ‖b‖ reached.
        relative_residual: f64,
        /// The tolerance asked for.
        tolerance: f64,
    },
}

/// Why an external deflection result cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FieldImportProblem {
    /// No property has a known result name and more or fewer than one is left.
    #[error("cannot tell which vertex property holds the result (found: {})", names(found))]
    AmbiguousProperty {
        /// The candidate properties.
        found: Vec<String>,
    },
    /// The named property is not in the file.
    #[error("no vertex property '{name}' (found: {})", names(found))]
    NoSuchProperty {
        /// The name asked for.
        name: String,
        /// The candidate properties.
        found: Vec<String>,
    },
    /// A face index past the vertices.
    #[error("face {face} refers to vertex {vertex}, but there are {vertices} vertices")]
    FaceOutOfRange {
        /// The face, from 0.
        face: usize,
        /// The index it uses.
        vertex: u32,
        /// Vertices in the file.
        vertices: usize,
    },
    /// A CSV row with a NaN or infinite number.
    #[error("line {line}: values must be finite numbers")]
    NonFiniteRow {
        /// The line, from 1.
        line: usize,
    },
    /// A CSV row that is not four numbers.
    #[error("line {line}: expected x,y,z,value, found '{row}'")]
    BadRow {
        /// The line, from 1.
        line: usize,
        /// Its text.
        row: String,
    },
    /// Neither PLY nor CSV.
    #[error("expected a .ply (per-vertex scalar) or a .csv (x,y,z,value), found {}", match extension { Some(e) => format!("'.{e}'"), None => "no extension".into() })]
    UnknownFormat {
        /// The file's extension, if any.
        extension: Option<String>,
    },
    /// No points in the file.
    #[error("no points")]
    NoPoints,
    /// A point whose value is NaN or infinite.
    #[error("point {point} has a value that is not a finite number")]
    NonFiniteValue {
        /// The point, from 0.
        point: usize,
    },
    /// Surface voxels too far from every point.
    #[error("the points do not cover element {element}: {uncovered} of its surface voxels are more than {limit_m:.3} m from every point, the first at ({:.3}, {:.3}, {:.3})", first.x, first.y, first.z)]
    NotCovered {
        /// The element.
        element: String,
        /// Surface voxels not covered.
        uncovered: usize,
        /// The coverage distance, metres.
        limit_m: f64,
        /// The first uncovered voxel's centre, metres.
        first: DVec3,
    },
}

fn names(found: &[String]) -> String {
    if found.is_empty() {
        "none".into()
    } else {
        found.join(", ")
    }
}

/// Why an output location cannot be used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum OutputProblem {
    /// Something other than a folder is there.
    #[error("exists and is not a folder")]
    NotAFolder,
    /// A folder with other files is there.
    #[error("exists, is not empty and was not written by swarmcast")]
    ForeignFolder,
    /// The path cannot be handed to OpenVDB.
    #[error("path is not valid UTF-8")]
    NotUtf8,
}

/// What is wrong with a classifier file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ClassifierProblem {
    /// Not JSON of a classifier's shape; serde's message names the field
    /// and the line.
    #[error("not a swarmcast classifier: {detail}")]
    Shape {
        /// serde's message.
        detail: String,
    },
    /// A field with the wrong size or value.
    #[error("{field}: {found}, expected {expected}")]
    Field {
        /// The field's path, e.g. `model.mean[1]`.
        field: String,
        /// What it holds.
        found: String,
        /// What it must hold.
        expected: String,
    },
}

/// All defects found in one element.
#[derive(Debug, Clone, PartialEq)]
pub struct ElementDefects {
    /// The element's name.
    pub element: String,
    /// What is wrong with it; never empty.
    pub defects: Vec<MeshDefect>,
}

impl ElementDefects {
    /// Its defects, `; `-separated.
    pub fn defects_text(&self) -> String {
        self.defects.iter().map(|d| d.to_string()).collect::<Vec<_>>().join("; ")
    }
}

impl fmt::Display for ElementDefects {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.element, self.defects_text())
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
    #[error("spans {extent_m:.4e} m, over the {limit_m} m limit (wrong length unit?)")]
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
    /// More separate closed surfaces than one element may have.
    #[error("{shells} separate closed surfaces, more than the {limit} one element may have (is the file many elements in one object?)")]
    TooManyShells {
        /// How many surfaces (connected sets of triangles).
        shells: usize,
        /// The limit.
        limit: usize,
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
    /// The result would exceed the engine's index range.
    ResultTooLarge,
    /// Smoothing tangents of the wrong length.
    InvalidTangents,
    /// The operation was cancelled.
    Cancelled,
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
            12 => ResultTooLarge,
            13 => InvalidTangents,
            14 => Cancelled,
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
