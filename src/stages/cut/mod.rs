//! Cutters from voxel clusters, and exact module extraction with Manifold.
//!
//! **Input → output:** an element mesh, its [`Voxelization`] and a cluster id
//! (with its distance to the cluster's source) per voxel → labelled cells
//! ([`extend_labels`], [`repair_checkerboards`]) → optionally finer labels
//! near interfaces ([`RefinedLabels`]), conformed to the element so that no
//! cluster's cells inside it fall apart → one closed cutter mesh per cluster
//! ([`cutters`], interfaces optionally smoothed) → modules = element ∩
//! cutter ([`extract_modules`]), pieces still cut off a module handed to a
//! neighbour through the labels and cut again.
//!
//! Cutters must cover the whole element, including the sliver between the
//! voxel staircase and the true surface, so labels are first extended
//! outward through a band of empty cells around the material. Cutters tile
//! that band without overlaps or gaps, and neighbouring cutters share their
//! interface triangles (smoothing moves a shared vertex in both), so the
//! modules partition the element exactly: their volumes sum to the
//! element's, their outer faces are the element's own faces.
//!
//! A cutter is a closed 2-manifold only if no cluster's cells touch
//! themselves across an edge or at a corner alone; the label repair removes
//! every such configuration, at both resolutions.

pub mod baseline;
mod crossings;
mod cutter;
mod extract;
mod fragments;
pub mod joint_measures;
pub mod joints;
pub mod keys;
mod labels;
mod lattice;
mod power;
mod refine;
pub mod report;
mod surface;

pub use baseline::{random_line_modules, BaselineParams};
pub use cutter::{cutters, Cutters, JointShape};
pub use extract::{extract_modules, self_contacts, CutModules};
use extract::{finish_modules, intersect_all, largest_overlap};
pub use labels::{extend_labels, repair_checkerboards, LabelledCells, NONE};
pub use refine::RefinedLabels;

use crate::foundation::error::{MemoryHint, Result};
use crate::foundation::grid::GridFrame;
use crate::foundation::memory;
use crate::foundation::mesh::{touching_pairs, Mesh};
use crate::stages::print::PRINT_FILE_SCALE;
use crate::stages::voxel::Voxelization;
use glam::{DVec3, IVec3};
pub use joints::{CheckLevel, JointMode};
use joints::{JointSurfaces, Placement, PlacementChecks};
pub use keys::{add_shear_keys, JointKeys, ShearKey, ShearKeyParams};
use rustc_hash::FxHashSet as HashSet;
use serde::{Deserialize, Serialize};

/// How module interfaces are shaped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Interface {
    /// One plane per joint, fitted to the two clusters' interface: the
    /// cells of one power diagram where that keeps the clustering (see
    /// [`power`]), else each joint's plane (see [`joints`]).
    #[default]
    Planar,
    /// Voxel faces at the clustering resolution.
    Voxel,
    /// Voxel faces, re-derived `refine` times finer next to interfaces.
    Fine,
    /// [`Interface::Fine`] interfaces smoothed: every vertex inside an
    /// interface between two clusters moves toward its neighbours, the same
    /// vertex in both clusters' cutters.
    Smooth,
}

/// Settings of the cutting stage.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CutParams {
    /// Empty cells around the material that cutters reach into.
    pub band: u32,
    /// Interface shape.
    pub interface: Interface,
    /// Fine cells per voxel edge for [`Interface::Fine`] and
    /// [`Interface::Smooth`].
    pub refine: u32,
    /// Laplacian smoothing steps for [`Interface::Smooth`].
    pub smoothing_steps: u32,
    /// Gap between modules at their joints, metres ([`Interface::Planar`]
    /// only): each module is set back by half of it from each joint.
    pub joint_gap_m: f64,
    /// Shear keys on planar joints ([`add_shear_keys`]).
    pub keys: ShearKeyParams,
}

impl Default for CutParams {
    fn default() -> Self {
        CutParams {
            band: 2,
            interface: Interface::Planar,
            refine: 4,
            smoothing_steps: 10,
            joint_gap_m: 0.0,
            keys: ShearKeyParams::default(),
        }
    }
}

/// A joint between two modules, as cut.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// The two modules, lower id first.
    pub modules: (usize, usize),
    /// Planar, smooth, or on the lattice (no surface came close enough).
    pub mode: JointMode,
    /// For a planar joint, a point of its plane and its unit normal (from
    /// the first module toward the second), world.
    pub plane: Option<(DVec3, DVec3)>,
    /// Largest distance of the clusters' voxel interface from the fitted
    /// surface (from the best height field for a lattice joint), m.
    pub fit_deviation_m: f64,
    /// Cutter vertices of the joint moved onto its surface.
    pub vertices_on_plane: usize,
    /// Cutter vertices that fell back from the surface (part of the way,
    /// or on the lattice) because moving them would fold a cutter triangle.
    pub vertices_kept: usize,
    /// Shear keys on it ([`add_shear_keys`]).
    pub keys: JointKeys,
}

/// An element cut into modules: the cut stage's result.
pub struct CutElement {
    /// The voxels, in the element's own frame.
    pub voxels: Voxelization,
    /// Cluster id per material voxel, after the label repair.
    pub labels: Vec<i32>,
    /// The modules, one per cluster.
    pub modules: CutModules,
    /// Triangles of all cutters together.
    pub cutter_triangles: usize,
    /// Voxels (or band cells) split into fine cells.
    pub refined_cells: usize,
    /// The joints between clusters, by pair of modules
    /// ([`Interface::Planar`]; none otherwise).
    pub joints: Vec<Joint>,
    /// The interface mode it was cut with.
    pub interface: Interface,
    /// The joint gap it was cut with, m.
    pub joint_gap_m: f64,
    /// Set when the interface asked for gave no exact partition and the
    /// element was cut with fine interfaces instead.
    pub fallback: Option<InterfaceFallback>,
    /// For planar joints, the checks the exact placement needed.
    pub placement_checks: Option<CheckLevel>,
}

/// Cuts `element` into `clusters` modules along the voxel clusters
/// `labels` (one per voxel of `voxels`, with `distance` to the cluster's
/// source in voxels).
///
/// A planar cut whose modules do not sum to the element, overlap or fall
/// apart (a moved vertex the fold check missed made a cutter cross itself
/// or a neighbour) is placed again more strictly (outer faces' folds and
/// crossings checked too, first near the element, then everywhere); if
/// that does not do either, the element is cut with [`Interface::Fine`],
/// and [`CutElement::fallback`] says so: the partition stays exact
/// whatever the input.
pub fn cut_element(
    element: &Mesh,
    voxels: Voxelization,
    labels: &[i32],
    distance: &[f32],
    clusters: usize,
    params: &CutParams,
    name: &str,
) -> Result<CutElement> {
    let once = |voxels: Voxelization, params: &CutParams, level: CheckLevel| {
        cut_once(element, voxels, labels, distance, clusters, params, level, name)
    };
    if params.interface != Interface::Planar {
        return once(voxels, params, CheckLevel::Joints);
    }
    // Exact cuts sum to within 1e-12 of the element and overlap by less
    // (checked within 1e-9); a gap only takes volume away. A module left
    // in pieces, or one that a single-precision file (STL) would make
    // non-manifold, fails too.
    let volume = element.signed_volume();
    let tolerance = EXACT * volume.abs();
    let check = |cut: &CutElement| -> Result<(f64, bool)> {
        let sum = cut.modules.solids.iter().map(|s| s.volume()).sum::<f64>() - volume;
        let off = if params.joint_gap_m > 0.0 { sum.max(0.0) } else { sum.abs() };
        let off = off.max(largest_overlap(&cut.modules.solids)?);
        let mut defect = false;
        for s in &cut.modules.solids {
            defect = defect || s.component_count()? > 1 || !survives_single_precision(&s.to_mesh()?);
        }
        Ok((off, defect))
    };
    // One power diagram where it keeps the clustering; otherwise vertices
    // placed, each level keeping more of them off their planes than the
    // one before. A retry takes the voxels back from the cut it replaces.
    let voxels = match cut_by_diagram(element, voxels, labels, distance, clusters, params, name)? {
        Ok(cut) if matches!(check(&cut)?, (off, false) if off <= tolerance) => return Ok(cut),
        Ok(cut) => cut.voxels,
        Err(voxels) => voxels,
    };
    let mut cut = once(voxels, params, CheckLevel::Joints)?;
    let mut checked = check(&cut)?;
    for level in [CheckLevel::NearElement, CheckLevel::Everywhere] {
        if checked.0 <= tolerance && !checked.1 {
            return Ok(cut);
        }
        cut = once(cut.voxels, params, level)?;
        checked = check(&cut)?;
    }
    if checked.0 <= tolerance && !checked.1 {
        return Ok(cut);
    }
    // Fine interfaces have no gap and no keys: the fallback says so.
    let fine = CutParams { interface: Interface::Fine, joint_gap_m: 0.0, ..*params };
    let mut cut = once(cut.voxels, &fine, CheckLevel::Joints)?;
    let (volume_error_m3, module_defect) = checked;
    cut.fallback = Some(InterfaceFallback { from: Interface::Planar, volume_error_m3, module_defect });
    Ok(cut)
}

/// Whether a module's files stay closed 2-manifolds: its STL in metres,
/// written as it is (the cut has already merged what single precision
/// merges, where that kept the mesh closed), and the print stage's STL in
/// millimetres, which merges vertices and drops the fins that leaves.
fn survives_single_precision(mesh: &Mesh) -> bool {
    let merges = |scale: f64| {
        let merged = mesh.merged_by(|p| (p * scale).as_vec3().to_array().map(f32::to_bits), |p| p);
        (merged.positions.len() < mesh.positions.len()).then_some(merged)
    };
    merges(1.0).is_none_or(|m| m.is_closed_two_manifold())
        && (merges(PRINT_FILE_SCALE).is_none() || mesh.welded_to_single_precision(PRINT_FILE_SCALE).is_some())
}

/// Relative volume error within which a cut counts as exact.
const EXACT: f64 = 1e-9;

/// Why an element was cut with other interfaces than asked.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct InterfaceFallback {
    /// The interface asked for.
    pub from: Interface,
    /// How far its modules' volumes summed from the element's, or the
    /// largest volume two of them shared, whichever is larger, m³.
    pub volume_error_m3: f64,
    /// Whether one of its modules was in more than one piece, or not a
    /// closed 2-manifold once its vertices were merged to single precision.
    pub module_defect: bool,
}

/// A planar cut along one power diagram's cells ([`power`]), or the voxels
/// back where no diagram keeps the clustering or a cell's module is not
/// one piece.
#[allow(clippy::too_many_arguments)]
fn cut_by_diagram(
    element: &Mesh,
    voxels: Voxelization,
    labels: &[i32],
    distance: &[f32],
    clusters: usize,
    params: &CutParams,
    name: &str,
) -> Result<std::result::Result<CutElement, Voxelization>> {
    let Some((diagram, cells)) = diagram_cells(&voxels, labels, distance, clusters, params)? else {
        return Ok(Err(voxels));
    };
    let frame = voxels.frame;
    let solids = intersect_all(element, &cells, &(0..clusters).collect::<Vec<_>>(), name)?;
    for s in &solids {
        if s.is_empty() || s.component_count()? != 1 {
            return Ok(Err(voxels));
        }
    }
    let modules = finish_modules(element, solids)?;
    let joints = diagram_joints(&diagram, &modules, &frame, params.joint_gap_m)?;
    Ok(Ok(CutElement {
        voxels,
        labels: diagram.labels,
        modules,
        cutter_triangles: cells.iter().map(|m| m.triangles.len()).sum(),
        refined_cells: 0,
        joints,
        interface: Interface::Planar,
        joint_gap_m: params.joint_gap_m,
        fallback: None,
        placement_checks: Some(CheckLevel::Diagram),
    }))
}

/// The joints of a diagram's modules: every pair of them with faces on
/// their plane (set back by half the `gap`), the clusters' joints and any
/// the diagram made at a junction of four.
fn diagram_joints(diagram: &power::Diagram, modules: &CutModules, frame: &GridFrame, gap: f64) -> Result<Vec<Joint>> {
    let meshes = modules.solids.iter().map(|s| s.to_mesh()).collect::<Result<Vec<_>>>()?;
    let h = frame.voxel_size;
    let mut joints = Vec::new();
    for (a, b) in touching_pairs(&meshes, gap + h * 1e-6) {
        let pair = (a as i32, b as i32);
        let Some((point, normal)) = diagram.functions.plane_of(pair) else { continue };
        let own = diagram.joints.get(&pair);
        let (point, normal) = (frame.to_world(own.map_or(point, |s| s.origin)), frame.rotation * normal);
        // Module a's faces on its set-back plane (rounding far below 1e-8 m).
        let back = point - normal * (gap / 2.0);
        let on = |p: DVec3| (p - back).dot(normal).abs() <= 1e-8;
        let faces = (0..meshes[a].triangles.len()).any(|t| {
            let c = meshes[a].corners(t);
            c.iter().all(|&p| on(p)) && meshes[a].triangle_normal(t).length() > 0.0
        });
        if !faces {
            continue;
        }
        joints.push(Joint {
            modules: (a, b),
            mode: JointMode::Planar,
            plane: Some((point, normal)),
            fit_deviation_m: own.map_or(0.0, |s| s.deviation) * h,
            vertices_on_plane: 0,
            vertices_kept: 0,
            keys: JointKeys::default(),
        });
    }
    Ok(joints)
}

/// The power diagram of the clustering and its cells as meshes (world),
/// set back by half the joint gap; `None` where no diagram keeps the
/// clustering.
fn diagram_cells(
    voxels: &Voxelization,
    labels: &[i32],
    distance: &[f32],
    clusters: usize,
    params: &CutParams,
) -> Result<Option<(power::Diagram, Vec<Mesh>)>> {
    // The cells with their band, as the placement would label them: its
    // memory is checked before any planar work.
    let mut cells = extend_labels(voxels, labels, distance, params.band);
    repair_checkerboards(&mut cells)?;
    check_planar_memory(&cells, voxels)?;
    let Some(diagram) = power::fit_diagram(&cells, voxels.coords.len(), clusters) else { return Ok(None) };
    // The element lies within the band's cells.
    let lo = cells.coords.iter().fold(IVec3::MAX, |a, &c| a.min(c)).as_dvec3() - 1.0;
    let hi = cells.coords.iter().fold(IVec3::MIN, |a, &c| a.max(c)).as_dvec3() + 1.0;
    let gap = params.joint_gap_m / voxels.frame.voxel_size;
    let meshes = power::cells_as_meshes(&diagram, clusters, (lo, hi), gap, &voxels.frame)?;
    Ok(meshes.map(|m| (diagram, m)))
}

/// One cut, planar joints placed with the checks of `level`.
#[allow(clippy::too_many_arguments)]
fn cut_once(
    element: &Mesh,
    voxels: Voxelization,
    labels: &[i32],
    distance: &[f32],
    clusters: usize,
    params: &CutParams,
    level: CheckLevel,
    name: &str,
) -> Result<CutElement> {
    let frame = &voxels.frame;
    let (mut refined, surfaces) = cut_labels(element, &voxels, labels, distance, params)?;
    let near = match level {
        CheckLevel::NearElement => near_material(&voxels),
        _ => HashSet::default(),
    };
    let checks = match level {
        CheckLevel::Diagram | CheckLevel::Joints => PlacementChecks::Joints,
        CheckLevel::NearElement => PlacementChecks::NearElement(&near),
        CheckLevel::Everywhere => PlacementChecks::Everywhere,
    };
    let shape = joint_shape(params, &surfaces, frame, checks);
    let mut set = cutters(&refined, clusters, frame, &shape);
    let mut solids = intersect_all(element, &set.meshes, &(0..clusters).collect::<Vec<_>>(), name)?;
    // Pieces cut off their module go to a neighbour through the labels, and
    // the modules whose cutters changed are cut again.
    for _pass in 0..FRAGMENT_PASSES {
        if fragments::relabel_fragments(&mut refined, &solids, frame)? == 0 {
            break;
        }
        let next = cutters(&refined, clusters, frame, &shape);
        let redo: Vec<usize> = (0..clusters).filter(|&i| next.meshes[i] != set.meshes[i]).collect();
        for (i, s) in redo.iter().zip(intersect_all(element, &next.meshes, &redo, name)?) {
            solids[*i] = s;
        }
        set = next;
    }
    let modules = finish_modules(element, solids)?;
    let labels = voxels.coords.iter().map(|&c| refined.cell_label(c)).collect();
    let h = frame.voxel_size;
    let mut joints: Vec<Joint> = surfaces
        .surfaces
        .iter()
        .map(|(&(a, b), surface)| {
            let (moved, kept) = set.joint_vertices.get(&(a, b)).copied().unwrap_or_default();
            let planar = surface.mode == JointMode::Planar;
            Joint {
                modules: (a as usize, b as usize),
                mode: surface.mode,
                plane: planar.then(|| (frame.to_world(surface.origin), frame.rotation * surface.normal)),
                fit_deviation_m: surface.deviation * h,
                vertices_on_plane: moved,
                vertices_kept: kept,
                keys: JointKeys::default(),
            }
        })
        .collect();
    joints.extend(surfaces.lattice.iter().map(|(&(a, b), &deviation)| Joint {
        modules: (a as usize, b as usize),
        mode: JointMode::Lattice,
        plane: None,
        fit_deviation_m: deviation * h,
        vertices_on_plane: 0,
        vertices_kept: 0,
        keys: JointKeys::default(),
    }));
    joints.sort_by_key(|j| j.modules);
    Ok(CutElement {
        voxels,
        labels,
        modules,
        cutter_triangles: set.meshes.iter().map(|m| m.triangles.len()).sum(),
        refined_cells: refined.refined_cells(),
        joints,
        interface: params.interface,
        joint_gap_m: if params.interface == Interface::Planar { params.joint_gap_m } else { 0.0 },
        fallback: None,
        placement_checks: (params.interface == Interface::Planar).then_some(level),
    })
}

/// Passes that conform the fine labels to the element (see `surface`):
/// the repair after the first can leave a few new islands.
const CONFORM_PASSES: usize = 2;

/// The cutters [`cut_element`] intersects the element with first, before
/// any fragment pass (the benchmark's reference intersects these): for a
/// planar cut, a power diagram's cells where one keeps the clustering.
pub fn first_cutters(
    element: &Mesh,
    voxels: &Voxelization,
    labels: &[i32],
    distance: &[f32],
    clusters: usize,
    params: &CutParams,
) -> Result<Vec<Mesh>> {
    if params.interface == Interface::Planar {
        if let Some((_, cells)) = diagram_cells(voxels, labels, distance, clusters, params)? {
            return Ok(cells);
        }
    }
    let (refined, surfaces) = cut_labels(element, voxels, labels, distance, params)?;
    let shape = joint_shape(params, &surfaces, &voxels.frame, PlacementChecks::Joints);
    Ok(cutters(&refined, clusters, &voxels.frame, &shape).meshes)
}

/// Labelled cells, refined near interfaces and conformed to the element;
/// for planar joints, relabelled by the joints' surfaces (and not refined:
/// the surfaces, not the lattice, shape the joints), with those surfaces.
fn cut_labels(
    element: &Mesh,
    voxels: &Voxelization,
    labels: &[i32],
    distance: &[f32],
    params: &CutParams,
) -> Result<(RefinedLabels, JointSurfaces)> {
    let mut cells = extend_labels(voxels, labels, distance, params.band);
    repair_checkerboards(&mut cells)?;
    let mut surfaces = JointSurfaces::default();
    if params.interface == Interface::Planar {
        check_planar_memory(&cells, voxels)?;
        surfaces = joints::fit_surfaces(&cells, voxels.coords.len());
        joints::relabel_by_surfaces(&mut cells, &surfaces, voxels.coords.len());
        repair_checkerboards(&mut cells)?;
    }
    let refine = match params.interface {
        Interface::Voxel | Interface::Planar => 1,
        Interface::Fine | Interface::Smooth => params.refine,
    };
    let mut refined = RefinedLabels::refined(&cells, refine)?;
    surface::conform_to_surface(&mut refined, &cells, element, &voxels.frame, CONFORM_PASSES)?;
    Ok((refined, surfaces))
}

/// Refuses a planar cut of `cells` that would not fit in memory, with a
/// voxel size that would.
fn check_planar_memory(cells: &LabelledCells, voxels: &Voxelization) -> Result<()> {
    let estimate = joints::memory_estimate(cells);
    let at_least_m = voxels.frame.voxel_size * memory::excess(estimate).cbrt() * 1.01;
    memory::check("the planar joints", estimate, 0.0, MemoryHint::LargerVoxel { at_least_m })
}

/// The cells within one of a material voxel: the element lies in them.
fn near_material(voxels: &Voxelization) -> HashSet<IVec3> {
    let mut near = HashSet::default();
    for c in &voxels.coords {
        for d in 0..27 {
            near.insert(*c + IVec3::new(d % 3 - 1, d / 3 % 3 - 1, d / 9 - 1));
        }
    }
    near
}

fn joint_shape<'a>(
    params: &CutParams,
    surfaces: &'a JointSurfaces,
    frame: &GridFrame,
    checks: PlacementChecks<'a>,
) -> JointShape<'a> {
    match params.interface {
        Interface::Planar => {
            JointShape::Planar(Placement { surfaces, gap: params.joint_gap_m / frame.voxel_size, checks })
        }
        Interface::Smooth => JointShape::Smoothed(params.smoothing_steps),
        Interface::Voxel | Interface::Fine => JointShape::Lattice,
    }
}

/// Label passes that hand module pieces to neighbours; pieces left after
/// them are joined as solids.
const FRAGMENT_PASSES: usize = 4;
