//! The module table (the paper's Figure 6c): one row per module, totals
//! per element and per model, always sums of the rows they stand for.

use super::{ModularizedElement, PrintedElement, StandardElement};
use crate::foundation::mesh::BimIdentity;
use crate::stages::agents::{Limits, Negotiation, StopReason};
use crate::stages::classify::{Class, ClassProbabilities};
use crate::stages::cut::joint_measures::JointMeasures;
use crate::stages::cut::report::{ModuleMeasures, PartitionCheck};
use crate::stages::cut::{CheckLevel, InterfaceFallback};
use crate::stages::print::{fast_estimate, CastFigures, PourFace, PrintedModule};
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// A module's figures from its exact mesh.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ModuleFigures {
    /// Volume, m³.
    pub volume_m3: f64,
    /// Volume × density, kg.
    pub mass_kg: f64,
    /// Sides of its minimum bounding box, longest first, m.
    pub dimensions_m: [f64; 3],
    /// Mass and longest side within the limits.
    pub within_limits: bool,
}

impl ModuleFigures {
    /// From a volume and the box sides.
    pub fn new(volume_m3: f64, density_kg_m3: f64, extents: DVec3, limits: &Limits) -> ModuleFigures {
        let mut sides = extents.to_array();
        sides.sort_by(|a, b| b.total_cmp(a));
        let mass_kg = volume_m3 * density_kg_m3;
        let within_limits = limits.admit(mass_kg, sides[0]);
        ModuleFigures { volume_m3, mass_kg, dimensions_m: sides, within_limits }
    }
}

/// The print model's figures of one module's formwork.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PrintRow {
    /// Rotations about x, then y, then z that put the module in print orientation, degrees.
    pub euler_xyz_deg: [f64; 3],
    /// Module → print coordinates, rows.
    pub rotation: [[f64; 3]; 3],
    /// Applied after the rotation: puts the formwork on the plate, m.
    pub translation: [f64; 3],
    /// Formwork faces steeper than the overhang limit, m².
    pub overhang_area_m2: f64,
    /// Support under them, m³.
    pub support_volume_m3: f64,
    /// Formwork height on the plate, m.
    pub print_height_m: f64,
    /// Formwork shell volume, m³.
    pub shell_volume_m3: f64,
    /// Layers.
    pub layers: usize,
    /// Contours over all layers (each one travel).
    pub contours: usize,
    /// Walls' extrusion path, m.
    pub wall_path_m: f64,
    /// Support's extrusion path, m.
    pub support_path_m: f64,
    /// Whole extrusion path, m.
    pub print_path_m: f64,
    /// Print time at the printer's speed, h.
    pub print_time_h: f64,
    /// Printed material, kg.
    pub material_kg: f64,
    /// Where the module is poured (cast orientation: up).
    pub pour_face: PourFace,
    /// Support printed inside the cavity (included in `support_volume_m3`), m³.
    pub cavity_support_m3: f64,
    /// Why this orientation was chosen, with the runner-up's figures.
    pub orientation_reason: String,
    /// The runner-up orientation's figures.
    pub runner_up: Option<CastFigures>,
    /// The agents' fast estimate of the print path for the same module
    /// (its voxels), m.
    pub fast_print_path_m: f64,
    /// The formwork in parts that draw off the cast module.
    pub formwork: Option<FormworkRow>,
}

/// A module's formwork in parts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FormworkRow {
    /// The parts release the module (none: the one-piece shell is lost formwork).
    pub demouldable: bool,
    /// Contact area no part can release, m².
    pub undercut_area_m2: f64,
    /// The part of it no draw direction tried releases at all, m².
    pub unreleasable_area_m2: f64,
    /// Contact area of module and formwork, m².
    pub contact_area_m2: f64,
    /// Length of the parting line on the module, m.
    pub parting_line_m: f64,
    /// The flanges beyond the shell, m³.
    pub flange_volume_m3: f64,
    /// Bolt holes through the flanges.
    pub bolt_holes: usize,
    /// Σ of the parts' print paths, m.
    pub print_path_m: f64,
    /// Σ of the parts' print times, h.
    pub print_time_h: f64,
    /// Every part.
    pub parts: Vec<PartRow>,
}

/// One part of a module's formwork.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartRow {
    /// Its STL (millimetres, on the plate in its print orientation),
    /// relative to the print folder.
    pub file: String,
    /// Direction it is drawn off the module in, in the module's print
    /// (cast) frame.
    pub draw_direction: [f64; 3],
    /// Cast frame → its print orientation, rows.
    pub rotation: [[f64; 3]; 3],
    /// Applied after the rotation, m.
    pub translation: [f64; 3],
    /// Volume, m³.
    pub volume_m3: f64,
    /// Support under it in its print orientation, m³.
    pub support_volume_m3: f64,
    /// Its print path, m.
    pub print_path_m: f64,
    /// Its print time, h.
    pub print_time_h: f64,
}

impl FormworkRow {
    fn new(d: &crate::stages::print::Demoulding, stem: &str) -> FormworkRow {
        let parts: Vec<PartRow> = d
            .parts
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let t = p.rotation.transpose();
                PartRow {
                    file: crate::app::layout::part_file_name(stem, k),
                    draw_direction: p.draw_direction.to_array(),
                    rotation: [t.x_axis.to_array(), t.y_axis.to_array(), t.z_axis.to_array()],
                    translation: p.translation.to_array(),
                    volume_m3: p.volume_m3,
                    support_volume_m3: p.support.support_volume_m3,
                    print_path_m: p.path.print_path_m,
                    print_time_h: p.path.print_time_h,
                }
            })
            .collect();
        FormworkRow {
            demouldable: d.demouldable,
            undercut_area_m2: d.parting.undercut_area_m2,
            unreleasable_area_m2: d.parting.unreleasable_area_m2,
            contact_area_m2: d.parting.contact_area_m2,
            parting_line_m: d.parting.parting_line_m,
            flange_volume_m3: d.flange_volume_m3,
            bolt_holes: d.bolt_holes,
            print_path_m: d.print_path_m(),
            print_time_h: parts.iter().map(|p| p.print_time_h).sum(),
            parts,
        }
    }
}

impl PrintRow {
    /// The row of `p`, whose files are named after `stem`.
    pub fn new(p: &PrintedModule, stem: &str) -> PrintRow {
        let (o, s, path) = (&p.orientation, &p.support, &p.path);
        PrintRow {
            euler_xyz_deg: o.euler_zyx_deg(),
            rotation: o.rotation_rows(),
            translation: o.translation.to_array(),
            overhang_area_m2: s.overhang_area_m2,
            support_volume_m3: s.support_volume_m3,
            print_height_m: s.height_m,
            shell_volume_m3: p.shell_volume_m3,
            layers: path.layers,
            contours: path.contours,
            wall_path_m: path.wall_path_m,
            support_path_m: path.support_path_m,
            print_path_m: path.print_path_m,
            print_time_h: path.print_time_h,
            material_kg: path.material_kg,
            pour_face: p.figures.pour_face,
            cavity_support_m3: p.cavity_support.support_volume_m3,
            orientation_reason: p.orientation_reason.clone(),
            runner_up: p.runner_up,
            fast_print_path_m: 0.0,
            formwork: p.formwork.as_ref().map(|d| FormworkRow::new(d, stem)),
        }
    }
}

/// One module of the table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModuleRow {
    /// Id within its element (file `module_<id>`).
    pub id: usize,
    /// Exact figures.
    #[serde(flatten)]
    pub figures: ModuleFigures,
    /// Surface area, m².
    pub surface_area_m2: f64,
    /// Bounding box in the model, m.
    pub bbox_min: [f64; 3],
    /// See `bbox_min`.
    pub bbox_max: [f64; 3],
    /// Neighbouring modules and the interface area shared with each.
    pub neighbours: Vec<crate::stages::cut::report::Neighbour>,
    /// Mean mapped deflection (−1 least … 1 largest of the element) of its voxels.
    pub deflection_mean: Option<f64>,
    /// The same over its voxels on an interface.
    pub interface_deflection_mean: Option<f64>,
    /// Its smallest thickness where the element is at least two voxels
    /// thick, from its voxels (a local thickness by cubes of voxels, capped
    /// at four voxels), m (agents' modules).
    pub min_thickness_m: Option<f64>,
    /// Its voxels' volume over its box's (agents' modules).
    pub box_fill: Option<f64>,
    /// Its formwork's print model (printed-formwork elements).
    pub print: Option<PrintRow>,
    /// Why the print model failed, if it did.
    pub print_error: Option<String>,
}

impl ModuleRow {
    fn new(kernel: &ModuleMeasures, figures: ModuleFigures) -> ModuleRow {
        ModuleRow {
            id: kernel.id,
            figures,
            surface_area_m2: kernel.surface_area_m2,
            bbox_min: kernel.bbox_min,
            bbox_max: kernel.bbox_max,
            neighbours: kernel.neighbours.clone(),
            deflection_mean: kernel.deflection_mean,
            interface_deflection_mean: kernel.interface_deflection_mean,
            min_thickness_m: None,
            box_fill: None,
            print: None,
            print_error: None,
        }
    }
}

impl ModuleRow {
    /// The rows of a modularized element, with each module's print model
    /// (or its failure) where the element was printed.
    pub fn of_modularized(
        e: &ModularizedElement,
        printed: Option<&[std::result::Result<PrintedModule, String>]>,
    ) -> Vec<ModuleRow> {
        let c = &e.clustered;
        let mut voxels: Vec<Vec<glam::IVec3>> = vec![Vec::new(); e.kernel.len()];
        let graph = printed.map(|_| crate::stages::cluster::VoxelGraph::new(&c.voxels.coords, c.voxels.dims));
        if printed.is_some() {
            for (&v, &l) in c.voxels.coords.iter().zip(&c.labels) {
                if let Some(module) = usize::try_from(l).ok().and_then(|l| voxels.get_mut(l)) {
                    module.push(v);
                }
            }
        }
        e.kernel
            .iter()
            .zip(&e.figures)
            .enumerate()
            .map(|(id, (k, &f))| {
                let mut row = ModuleRow::new(k, f);
                if let Some(state) = e.run.modules.get(id) {
                    row.min_thickness_m = Some(state.min_thickness_voxels as f64 * c.voxels.frame.voxel_size);
                    row.box_fill = Some(state.box_fill);
                }
                match printed.map(|p| &p[id]) {
                    Some(Ok(p)) => {
                        let mut print = PrintRow::new(p, &format!("module_{id}"));
                        let fast = fast_estimate(&voxels[id], &c.voxels.frame, &e.agents.print, &|v| {
                            graph.as_ref().is_some_and(|g| g.id(v).is_some())
                        });

                        print.fast_print_path_m = fast.map_or(0.0, |f| f.print_path_m);
                        row.print = Some(print);
                    }
                    Some(Err(error)) => row.print_error = Some(error.clone()),
                    None => {}
                }
                row
            })
            .collect()
    }
}

/// Sums over modules.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Totals {
    /// Modules.
    pub modules: usize,
    /// Modules outside their limits.
    pub outside_limits: usize,
    /// Modules whose print model failed.
    pub print_failures: usize,
    /// Σ volume, m³.
    pub volume_m3: f64,
    /// Σ mass, kg.
    pub mass_kg: f64,
    /// Σ overhang area of the formwork, m².
    pub overhang_area_m2: f64,
    /// Σ support volume, m³.
    pub support_volume_m3: f64,
    /// Σ support path, m.
    pub support_path_m: f64,
    /// Σ support inside the cavities, m³.
    pub cavity_support_m3: f64,
    /// Σ print path, m.
    pub print_path_m: f64,
    /// Σ print time, h.
    pub print_time_h: f64,
    /// Σ printed material, kg.
    pub material_kg: f64,
}

impl Totals {
    /// The sums over `rows`, in order.
    pub fn of<'a>(rows: impl IntoIterator<Item = &'a ModuleRow>) -> Totals {
        let mut t = Totals::default();
        for r in rows {
            t.modules += 1;
            t.outside_limits += usize::from(!r.figures.within_limits);
            t.print_failures += usize::from(r.print_error.is_some());
            t.volume_m3 += r.figures.volume_m3;
            t.mass_kg += r.figures.mass_kg;
            if let Some(p) = &r.print {
                t.overhang_area_m2 += p.overhang_area_m2;
                t.support_volume_m3 += p.support_volume_m3;
                t.support_path_m += p.support_path_m;
                t.cavity_support_m3 += p.cavity_support_m3;
                t.print_path_m += p.print_path_m;
                t.print_time_h += p.print_time_h;
                t.material_kg += p.material_kg;
            }
        }
        t
    }
}

/// The partition check of an element.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartitionRow {
    /// Element volume, m³.
    pub volume_m3: f64,
    /// Σ module volumes, m³.
    pub modules_volume_sum_m3: f64,
    /// |Σ − volume| / volume.
    pub relative_difference: f64,
    /// Largest intersection of two modules, m³.
    pub max_overlap_m3: f64,
    /// Volume of the joint gaps between the modules, m³ (0 without a gap):
    /// the element less the union of its modules.
    pub joint_volume_m3: f64,
    /// Per joint its shape and roughness.
    pub joints: Vec<JointMeasures>,
    /// Set when planar joints gave no exact partition and the element was
    /// cut with fine interfaces instead.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub interface_fallback: Option<InterfaceFallback>,
    /// For planar joints, the checks their exact placement needed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub placement_checks: Option<CheckLevel>,
}

impl PartitionRow {
    /// The modules and the joint gaps fill the element (volume sum within
    /// 1e-6 relative) and the modules do not overlap (largest overlap
    /// within 1e-9 of its volume).
    pub fn exact(&self) -> bool {
        self.relative_difference <= 1e-6 && self.max_overlap_m3 <= 1e-9 * self.volume_m3.abs()
    }
}

impl From<&PartitionCheck> for PartitionRow {
    fn from(e: &PartitionCheck) -> PartitionRow {
        PartitionRow {
            volume_m3: e.volume_m3,
            modules_volume_sum_m3: e.modules_volume_sum_m3,
            relative_difference: (e.modules_volume_sum_m3 + e.joint_volume_m3 - e.volume_m3).abs()
                / e.volume_m3.abs().max(f64::MIN_POSITIVE),
            max_overlap_m3: e.max_overlap_m3,
            joint_volume_m3: e.joint_volume_m3,
            joints: e.joints.clone(),
            interface_fallback: e.interface_fallback,
            placement_checks: e.placement_checks,
        }
    }
}

/// How the agents ran.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRow {
    /// Voxels of the element.
    pub voxels: usize,
    /// Where the deflection came from (`built-in`, a file, or absent).
    pub deflection_source: Option<String>,
    /// Variants run.
    pub variants: usize,
    /// Seed of the best one.
    pub seed: u64,
    /// It reached an equilibrium.
    pub converged: bool,
    /// Why it stopped.
    pub stop_reason: StopReason,
    /// Steps run.
    pub steps: usize,
    /// The step from which it was at rest.
    pub settled_step: usize,
    /// The lower bound on the module count (from the element's mass and
    /// its size along its box axes).
    pub modules_lower_bound: usize,
    /// Modules reached.
    pub modules: usize,
    /// How the count came about (splits, merges, the bound's parts, thin
    /// voxels moved).
    pub negotiation: Negotiation,
}

impl RunRow {
    /// How the agents ran on `e`.
    pub fn of(e: &ModularizedElement) -> RunRow {
        RunRow {
            voxels: e.clustered.voxels.coords.len(),
            deflection_source: e.deflection.as_ref().map(|d| d.source.clone()),
            variants: e.variants.len(),
            seed: e.variants[e.best].seed,
            converged: e.run.converged,
            stop_reason: e.run.stop_reason,
            steps: e.run.steps.len(),
            settled_step: e.run.settled_step,
            modules_lower_bound: e.run.negotiation.lower_bound,
            modules: e.run.modules.len(),
            negotiation: e.run.negotiation,
        }
    }
}

/// How an element was split.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Method {
    /// A standard element, by planes.
    #[serde(rename = "plane division")]
    PlaneDivision,
    /// Printed formwork, by agent pairs.
    #[serde(rename = "agents")]
    Agents,
}

impl Method {
    /// As the report writes it.
    pub fn name(self) -> &'static str {
        match self {
            Method::PlaneDivision => "plane division",
            Method::Agents => "agents",
        }
    }
}

/// One element of the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ElementRow {
    /// Element name.
    pub name: String,
    /// Production class.
    pub class: Class,
    /// Class probabilities.
    pub probabilities: ClassProbabilities,
    /// `plane division` (standard) or `agents` (printed formwork).
    pub method: Method,
    /// Its folder under `elements/`.
    pub folder: String,
    /// Bays along its box axes (plane division).
    pub bays: Option<[usize; 3]>,
    /// The agents' run (printed formwork).
    pub run: Option<RunRow>,
    /// The partition check.
    pub partition: PartitionRow,
    /// The modules.
    pub modules: Vec<ModuleRow>,
    /// Their sums.
    pub totals: Totals,
    /// The build plates of its printed formwork (printed elements).
    pub plates: Option<crate::app::plates::PlateReport>,
    /// Where it came from in a BIM model (IFC input).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bim: Option<BimIdentity>,
}

impl ElementRow {
    /// The row of a divided standard element.
    pub fn standard(
        name: &str,
        class: Class,
        probabilities: ClassProbabilities,
        folder: String,
        e: &StandardElement,
    ) -> ElementRow {
        let modules: Vec<ModuleRow> = e.kernel.iter().zip(&e.figures).map(|(k, &f)| ModuleRow::new(k, f)).collect();
        let totals = Totals::of(&modules);
        ElementRow {
            name: name.into(),
            class,
            probabilities,
            method: Method::PlaneDivision,
            folder,
            bays: Some(e.division.bays),
            run: None,
            partition: (&e.partition).into(),
            modules,
            totals,
            plates: None,
            bim: None,
        }
    }

    /// The row of a modularized, printed element.
    pub fn printed(
        name: &str,
        class: Class,
        probabilities: ClassProbabilities,
        folder: String,
        e: &PrintedElement,
    ) -> ElementRow {
        let modules = ModuleRow::of_modularized(&e.modules, Some(&e.printed));
        let totals = Totals::of(&modules);
        ElementRow {
            name: name.into(),
            class,
            probabilities,
            method: Method::Agents,
            folder,
            bays: None,
            run: Some(RunRow::of(&e.modules)),
            partition: (&e.modules.partition).into(),
            modules,
            totals,
            plates: None,
            bim: None,
        }
    }

    /// An exact partition, every module within its limits, every print
    /// model done, every printed part on a build plate and, for agents, a
    /// run that came to rest.
    pub fn all_good(&self) -> bool {
        self.partition.exact()
            && self.totals.outside_limits == 0
            && self.totals.print_failures == 0
            && self.run.as_ref().is_none_or(|r| r.converged)
            && self.plates.as_ref().is_none_or(|p| p.too_large.is_empty())
    }
}
