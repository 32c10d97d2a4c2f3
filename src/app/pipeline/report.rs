//! The model's report: what ran (version, config, seed, input hash), every
//! element's row and module table, the failures, and the model's totals;
//! as JSON and as Markdown for people.

use super::{ElementRow, Totals};
use crate::app::config::Config;
use crate::foundation::mesh::BimIdentity;
use crate::stages::classify::Class;
use crate::stages::cut::joint_measures::JointMeasures;
use crate::stages::cut::CheckLevel;
use crate::stages::print::PourKind;
use serde::{Deserialize, Serialize};
use std::fmt::Write;

/// The input file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InputFile {
    /// As given.
    pub file: String,
    /// SHA-256 of its bytes, hex.
    pub sha256: String,
    /// Its size, bytes.
    pub bytes: usize,
    /// Its length unit.
    pub unit: String,
}

/// An element that did not finish, and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ElementFailure {
    /// Element name.
    pub name: String,
    /// The stage it failed at.
    pub stage: String,
    /// The error, naming the file, the element and the defect.
    pub error: String,
    /// Whether the element cannot be split within the limits (checked
    /// before the agents run): the run is flagged (exit 3), not failed.
    pub infeasible: bool,
    /// Where it came from in a BIM model (IFC input); boxed, as failures
    /// travel in every element's `Result`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bim: Option<Box<BimIdentity>>,
}

/// The whole model's report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelReport {
    /// swarmcast's version.
    pub swarmcast_version: String,
    /// The input.
    pub input: InputFile,
    /// The classifier (`shipped` or its file).
    pub classifier: String,
    /// The configuration the run used (file and options merged).
    pub config: Config,
    /// Every finished element, in model order.
    pub elements: Vec<ElementRow>,
    /// Elements that failed.
    pub failed: Vec<ElementFailure>,
    /// Sums over every module of every finished element.
    pub totals: Totals,
    /// Sums over the modules of printed-formwork elements.
    pub printed_totals: Totals,
}

impl ModelReport {
    /// Assembles the report; the totals are the rows' sums.
    pub fn new(
        input: InputFile,
        classifier: String,
        config: Config,
        elements: Vec<ElementRow>,
        failed: Vec<ElementFailure>,
    ) -> ModelReport {
        let totals = Totals::of(elements.iter().flat_map(|e| &e.modules));
        let printed_totals =
            Totals::of(elements.iter().filter(|e| e.class != Class::Standard).flat_map(|e| &e.modules));
        ModelReport {
            swarmcast_version: env!("CARGO_PKG_VERSION").into(),
            input,
            classifier,
            config,
            elements,
            failed,
            totals,
            printed_totals,
        }
    }

    /// The report for people: classification, one module table per
    /// element (the paper's Figure 6c), totals, failures.
    pub fn markdown(&self) -> String {
        let mut s = String::new();
        let i = &self.input;
        let _ = writeln!(s, "# swarmcast report: {}\n", i.file);
        let _ = writeln!(
            s,
            "swarmcast {} · seed {} · input SHA-256 `{}` ({} bytes, unit {}) · classifier {}\n",
            self.swarmcast_version, self.config.seed, i.sha256, i.bytes, i.unit, self.classifier
        );
        let t = &self.totals;
        let _ = writeln!(
            s,
            "**{} elements** finished ({} failed), **{} modules**, {:.3} m³, {:.0} kg; {} modules outside their limits. Printed formwork: {} modules, print path {:.0} m, {:.1} h, {:.1} kg of printed material.\n",
            self.elements.len(),
            self.failed.len(),
            t.modules,
            t.volume_m3,
            t.mass_kg,
            t.outside_limits,
            self.printed_totals.modules,
            self.printed_totals.print_path_m,
            self.printed_totals.print_time_h,
            self.printed_totals.material_kg
        );
        let _ = writeln!(s, "![classified model](classified_model.png)\n");
        let _ = writeln!(s, "## Classification\n\n| element | class | P(standard) | P(combinatorial) | P(custom) | method | modules |\n|---|---|---:|---:|---:|---|---:|");
        for e in &self.elements {
            let p = e.probabilities;
            let _ = writeln!(
                s,
                "| {} | {} | {:.3} | {:.3} | {:.3} | {} | {} |",
                e.name,
                e.class.name(),
                p.standard,
                p.combinatorial,
                p.custom,
                e.method.name(),
                e.modules.len()
            );
        }
        for f in &self.failed {
            let what = if f.infeasible { "cannot fit the limits" } else { "failed" };
            let _ = writeln!(s, "| {} | {what} at {} | | | | | |", f.name, f.stage);
        }
        for e in &self.elements {
            element_section(&mut s, e);
        }
        let _ = writeln!(s, "## Totals\n\n| | modules | outside limits | volume m³ | mass kg | overhang m² | support m³ | print path m | print time h | printed material kg |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
        for (name, t) in [("printed formwork", &self.printed_totals), ("whole model", &self.totals)] {
            let _ = writeln!(
                s,
                "| {name} | {} | {} | {:.4} | {:.0} | {:.3} | {:.4} | {:.0} | {:.1} | {:.2} |",
                t.modules,
                t.outside_limits,
                t.volume_m3,
                t.mass_kg,
                t.overhang_area_m2,
                t.support_volume_m3,
                t.print_path_m,
                t.print_time_h,
                t.material_kg
            );
        }
        if !self.failed.is_empty() {
            let _ = writeln!(s, "\n## Failed elements\n");
            for f in &self.failed {
                let _ = writeln!(s, "- **{}** (at {}): {}", f.name, f.stage, f.error);
            }
        }
        s
    }
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("–".into(), |v| format!("{v:.digits$}"))
}

fn element_section(s: &mut String, e: &ElementRow) {
    let _ = writeln!(s, "\n## {} ({})\n", e.name, e.class.name());
    let p = &e.partition;
    let how = match (&e.run, e.bays) {
        (Some(r), _) => {
            let rest = if r.converged {
                format!("came to rest at step {}", r.settled_step)
            } else {
                format!("stopped at the step limit ({} steps)", r.steps)
            };
            let field = r.deflection_source.as_deref().unwrap_or("none");
            let n = &r.negotiation;
            let count = if n.adaptive {
                format!(
                    "{} modules against a lower bound of {} (by mass {}, by size {}): from {}, {} split, {} merged",
                    r.modules,
                    r.modules_lower_bound,
                    n.bound.by_mass,
                    n.bound.by_size,
                    n.start_modules,
                    n.splits,
                    n.merges
                )
            } else {
                format!("{} modules as asked (lower bound {})", r.modules, r.modules_lower_bound)
            };
            format!(
                "Agents: {} voxels, best of {} variants (seed {}), {rest}; {count}; deflection: {field}.",
                r.voxels, r.variants, r.seed
            )
        }
        (None, Some(b)) => format!("Divided by planes into {} × {} × {} bays along its box axes.", b[0], b[1], b[2]),
        (None, None) => String::new(),
    };
    let _ = writeln!(s, "{how} Modules' volumes sum to {:.6} m³ of {:.6} m³ (relative difference {:.1e}); largest overlap {:.1e} m³. Files: `{}/`.\n", p.modules_volume_sum_m3, p.volume_m3, p.relative_difference, p.max_overlap_m3, e.folder);
    if let Some(f) = &p.interface_fallback {
        let why = if f.module_defect { ", or a module fell apart or would not be manifold in an STL file" } else { "" };
        let _ = writeln!(s, "Planar joints gave no exact partition here (the modules' volumes summed or overlapped {:.1e} m³ off the element's{why}): the element was cut with fine interfaces instead, without a joint gap or shear keys.\n", f.volume_error_m3);
    }
    if p.placement_checks == Some(CheckLevel::Diagram) {
        let _ = writeln!(s, "Planar joints: one power diagram kept the clustering, so every module is the element's intersection with one convex cell and every joint one plane.\n");
    }
    if let Some(level @ (CheckLevel::NearElement | CheckLevel::Everywhere)) = p.placement_checks {
        let kept: usize = p.joints.iter().map(|j| j.lattice_vertices).sum();
        let _ = writeln!(s, "Planar joints: the first placement was not exact, so moves that folded or crossed a cutter triangle {} fell back too ({kept} joint vertices kept off their planes in all).\n", if level == CheckLevel::NearElement { "near the element" } else { "anywhere" });
    }
    let _ = writeln!(s, "![modules]({}/modules.png)\n", e.folder);
    let _ = writeln!(s, "| id | volume m³ | mass kg | dimensions m | thinnest m / box fill | deflection (mapped −1…1) | orientation x/y/z ° | pour face | overhang m² | support m³ | support share | print path m | print time h | formwork parts | limits |\n|---:|---:|---:|---|---|---:|---|---|---:|---:|---:|---:|---:|---|---|");
    for m in &e.modules {
        let f = &m.figures;
        let d = f.dimensions_m;
        let (orientation, pour, overhang, support, share, path, time) = match &m.print {
            Some(p) => {
                let a = p.euler_xyz_deg;
                let f = &p.pour_face;
                (
                    format!("{:.0} / {:.0} / {:.0}", a[0], a[1], a[2]),
                    match f.kind {
                        PourKind::ModuleFace => format!("face {:.3} m², {:.1}°", f.area_m2, f.tilt_deg),
                        PourKind::Cut => format!("cut {:.3} m², cap {:.5} m³", f.area_m2, f.cap_volume_m3),
                    },
                    format!("{:.3}", p.overhang_area_m2),
                    format!("{:.4}", p.support_volume_m3),
                    format!("{:.0} %", 100.0 * p.support_path_m / p.print_path_m.max(1e-12)),
                    format!("{:.0}", p.print_path_m),
                    format!("{:.1}", p.print_time_h),
                )
            }
            None => {
                let what = if m.print_error.is_some() { "failed" } else { "–" };
                (what.into(), "–".into(), "–".into(), "–".into(), "–".into(), "–".into(), "–".into())
            }
        };
        let parts = match m.print.as_ref().and_then(|p| p.formwork.as_ref()) {
            Some(f) if !f.parts.is_empty() => {
                format!("{}, {:.0} m, {:.1} h", f.parts.len(), f.print_path_m, f.print_time_h)
            }
            Some(f) if f.demouldable => "one piece, drawn off".into(),
            Some(f) => format!("one piece, undercut {:.4} m²", f.undercut_area_m2),
            None => "–".into(),
        };
        let _ = writeln!(
            s,
            "| {} | {:.4} | {:.0} | {:.2} × {:.2} × {:.2} | {} | {} | {orientation} | {pour} | {overhang} | {support} | {share} | {path} | {time} | {parts} | {} |",
            m.id,
            f.volume_m3,
            f.mass_kg,
            d[0],
            d[1],
            d[2],
            match (m.min_thickness_m, m.box_fill) {
                (Some(t), Some(f)) => format!("{t:.2} / {f:.2}"),
                _ => "–".into(),
            },
            opt(m.deflection_mean, 2),
            if f.within_limits { "ok" } else { "**outside**" }
        );
    }
    let t = &e.totals;
    let printed = e.run.is_some();
    let dash = |v: String| if printed { v } else { "–".into() };
    let _ = writeln!(
        s,
        "| **total** | {:.4} | {:.0} | | | | | | {} | {} | {} | {} | {} | | {} outside |",
        t.volume_m3,
        t.mass_kg,
        dash(format!("{:.3}", t.overhang_area_m2)),
        dash(format!("{:.4}", t.support_volume_m3)),
        dash(format!("{:.0} %", 100.0 * t.support_path_m / t.print_path_m.max(1e-12))),
        dash(format!("{:.0}", t.print_path_m)),
        dash(format!("{:.1}", t.print_time_h)),
        t.outside_limits
    );
    let formwork: Vec<(&super::ModuleRow, &super::modules::FormworkRow)> =
        e.modules.iter().filter_map(|m| Some((m, m.print.as_ref()?.formwork.as_ref()?))).collect();
    if !formwork.is_empty() {
        let parted: Vec<_> = formwork.iter().filter(|(_, f)| !f.parts.is_empty()).collect();
        let one: f64 = parted.iter().map(|(m, _)| m.print.as_ref().map_or(0.0, |p| p.print_path_m)).sum();
        let split: f64 = parted.iter().map(|(_, f)| f.print_path_m).sum();
        let others = formwork.len() - parted.len();
        let rest = match others {
            0 => String::new(),
            1 => " The other keeps a one-piece shell (lost formwork): no parting within the maximum parts releases it.".into(),
            n => format!(" The other {n} keep a one-piece shell (lost formwork): no parting within the maximum parts releases them."),
        };
        if parted.is_empty() {
            let _ = writeln!(s, "\nFormwork in parts: none of the {} modules comes off in parts; each keeps a one-piece shell (lost formwork), its undercut in the table.", formwork.len());
        } else {
            let _ = writeln!(
                s,
                "\nFormwork in parts: {} of {} modules come off in parts that draw off the cast module ({} parts); their print path is {:.0} m against {:.0} m for the same modules' one-piece shells ({:.2}×).{rest}",
                parted.len(),
                formwork.len(),
                parted.iter().map(|(_, f)| f.parts.len()).sum::<usize>(),
                split,
                one,
                split / one.max(1e-12)
            );
        }
    }
    for m in &e.modules {
        if let Some(p) = m.print.as_ref().filter(|p| p.cavity_support_m3 > 0.0) {
            let _ = writeln!(
                s,
                "\nModule {}: {:.5} m³ of support inside the cavity: the orientation chosen leaves a ceiling over it. Chosen for {}.",
                m.id, p.cavity_support_m3, p.orientation_reason
            );
        }
    }
    for m in e.modules.iter().filter(|m| m.print_error.is_some()) {
        let _ = writeln!(s, "\nModule {}: {}", m.id, m.print_error.as_deref().unwrap_or_default());
    }
    if let Some(p) = &e.plates {
        plates_paragraph(s, p, &e.folder);
    }
    joint_table(s, &p.joints);
}

/// The build plates of an element's formwork, and the parts no bed holds.
fn plates_paragraph(s: &mut String, p: &crate::app::plates::PlateReport, folder: &str) {
    let b = p.bed_mm;
    let parts: usize = p.plates.iter().map(|p| p.parts.len()).sum();
    let _ = writeln!(s, "\nBuild plates ({:.0} × {:.0} mm bed, {:.0} mm high): {parts} formwork parts on {} plates, in print orientation, as 3MF.\n", b[0], b[1], b[2], p.plates.len());
    if !p.plates.is_empty() {
        let _ = writeln!(s, "| plate | parts |\n|---|---|");
        for plate in &p.plates {
            let _ = writeln!(s, "| `{folder}/{}` | {} |", plate.file, plate.parts.join(", "));
        }
    }
    if !p.too_large.is_empty() {
        let list: Vec<String> = p
            .too_large
            .iter()
            .map(|t| format!("{} ({:.0} × {:.0} × {:.0} mm)", t.part, t.size_mm[0], t.size_mm[1], t.size_mm[2]))
            .collect();
        let _ = writeln!(
            s,
            "\n**{} parts do not fit the printer** and are on no plate (sizes in print orientation): {}.",
            list.len(),
            list.join(", ")
        );
    }
}

/// A joint's keys: how many, and how many found no place.
fn keys_cell(j: &JointMeasures) -> String {
    match (j.shear_keys, j.keys_dropped) {
        (0, 0) => "–".into(),
        (k, 0) => k.to_string(),
        (k, d) => format!("{k} ({d} dropped)"),
    }
}

/// The joints of an element: shape, plane, flatness and roughness.
fn joint_table(s: &mut String, joints: &[JointMeasures]) {
    if joints.is_empty() {
        return;
    }
    let _ = writeln!(s, "\n| joint | mode | area m² | plane normal | RMS off plane mm | area ratio | > 10° off | rim share | lattice vertices | gap mm | keys |\n|---|---|---:|---|---:|---:|---:|---:|---:|---:|---:|");
    for j in joints {
        let normal = j.plane_normal.map_or("–".into(), |n| format!("{:.3}, {:.3}, {:.3}", n[0], n[1], n[2]));
        let rim = if j.area_m2 > 0.0 { j.rim_area_m2 / j.area_m2 } else { 0.0 };
        let _ = writeln!(
            s,
            "| {}–{} | {} | {:.3} | {normal} | {} | {:.4} | {:.1} % | {:.0} % | {} | {:.1} | {} |",
            j.modules[0],
            j.modules[1],
            j.mode,
            j.area_m2,
            opt(j.plane_rms_m.map(|m| m * 1e3), 3),
            j.area_ratio,
            100.0 * j.off_10_deg,
            100.0 * rim,
            j.lattice_vertices,
            j.gap_m * 1e3,
            keys_cell(j)
        );
    }
}
