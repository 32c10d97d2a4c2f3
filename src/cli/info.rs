//! `swarmcast info`: what is in a mesh file, element by element.

use anyhow::Result;
use clap::Args;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use swarmcast::foundation::error::MeshDefect;
use swarmcast::foundation::mesh::io::{read_raw, RawElement, Unit};
use swarmcast::foundation::mesh::{prepare_element, HygieneParams, Repairs};

#[derive(Args)]
pub(crate) struct InfoArgs {
    /// Mesh file (.obj, .stl or .ply); each OBJ object or group is one element.
    mesh: PathBuf,
    /// Length unit of the file.
    #[arg(long, value_enum, default_value_t = Unit::M)]
    unit: Unit,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct InfoReport {
    file: String,
    elements: Vec<ElementInfo>,
}

#[derive(Serialize)]
struct ElementInfo {
    name: String,
    triangles: usize,
    volume_m3: Option<f64>,
    surface_area_m2: Option<f64>,
    bbox_min: Option<[f64; 3]>,
    bbox_max: Option<[f64; 3]>,
    closed: bool,
    repairs: Vec<String>,
    repair_counts: Option<Repairs>,
    defects: Vec<String>,
}

fn describe(raw: RawElement, hygiene: &HygieneParams) -> ElementInfo {
    let bounds = raw.mesh.positions.iter().all(|p| p.is_finite()).then(|| raw.mesh.bounds()).flatten();
    let n = raw.mesh.positions.len();
    let indices_valid = raw.mesh.triangles.iter().flatten().all(|&i| (i as usize) < n);
    let (bbox_min, bbox_max) = (bounds.map(|b| b.min.to_array()), bounds.map(|b| b.max.to_array()));
    match prepare_element(&raw.name, raw.mesh.clone(), hygiene) {
        Ok(element) => ElementInfo {
            name: raw.name,
            triangles: element.mesh().triangles.len(),
            volume_m3: Some(element.mesh().signed_volume()),
            surface_area_m2: Some(element.mesh().surface_area()),
            bbox_min,
            bbox_max,
            closed: true,
            repairs: element.repairs().describe(),
            repair_counts: Some(*element.repairs()),
            defects: Vec::new(),
        },
        Err(failure) => ElementInfo {
            name: raw.name,
            triangles: raw.mesh.triangles.len(),
            volume_m3: None,
            surface_area_m2: (bounds.is_some() && indices_valid).then(|| raw.mesh.surface_area()),
            bbox_min,
            bbox_max,
            // A closed 2-manifold whose only defect is enclosing no volume is
            // still closed; the size checks stop before topology is known.
            closed: failure.defects.iter().all(|d| matches!(d, MeshDefect::ZeroVolume { .. })),
            repairs: Vec::new(),
            repair_counts: None,
            defects: failure.defects.iter().map(|d| d.to_string()).collect(),
        },
    }
}

fn report(path: &Path, raw: Vec<RawElement>, json: bool) -> Result<ExitCode> {
    let hygiene = HygieneParams::default();
    let elements: Vec<ElementInfo> = raw.into_iter().map(|r| describe(r, &hygiene)).collect();
    let report = InfoReport { file: path.display().to_string(), elements };
    if json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_table(&report);
    }
    let bad: Vec<String> = report
        .elements
        .iter()
        .filter(|e| !e.defects.is_empty())
        .map(|e| format!("{}: {}", e.name, e.defects.join("; ")))
        .collect();
    if bad.is_empty() {
        return Ok(ExitCode::SUCCESS);
    }
    anyhow::bail!(
        "{}: {} of {} elements are defective:\n  {}",
        report.file,
        bad.len(),
        report.elements.len(),
        bad.join("\n  ")
    )
}

fn print_table(report: &InfoReport) {
    println!("{}: {} elements", report.file, report.elements.len());
    println!(
        "{:<34} {:>9} {:>11} {:>10}  {:<40} {:<6} repairs",
        "element", "triangles", "volume m³", "area m²", "bounding box min → max (m)", "closed"
    );
    let fmt3 = |p: Option<[f64; 3]>| p.map_or("-".into(), |p| format!("({:.3}, {:.3}, {:.3})", p[0], p[1], p[2]));
    for e in &report.elements {
        let notes = if e.defects.is_empty() { e.repairs.join(", ") } else { e.defects.join("; ") };
        println!(
            "{:<34} {:>9} {:>11} {:>10}  {:<40} {:<6} {}",
            e.name,
            e.triangles,
            e.volume_m3.map_or("-".into(), |v| format!("{v:.4}")),
            e.surface_area_m2.map_or("-".into(), |v| format!("{v:.3}")),
            format!("{} → {}", fmt3(e.bbox_min), fmt3(e.bbox_max)),
            if e.closed { "yes" } else { "NO" },
            notes
        );
    }
}

pub(crate) fn run(args: &InfoArgs) -> Result<ExitCode> {
    report(&args.mesh, read_raw(&args.mesh, args.unit)?, args.json)
}
