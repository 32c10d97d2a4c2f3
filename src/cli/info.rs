//! `swarmcast info`: what is in a mesh or IFC file, element by element.

use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;
use swarmcast::app::commands::{inspect_file, InfoReport};
use swarmcast::foundation::mesh::io::Unit;

#[derive(Args)]
pub(crate) struct InfoArgs {
    /// Mesh file (.obj, .stl or .ply; each OBJ object or group is one element) or IFC
    /// model (.ifc; each building element is one).
    mesh: PathBuf,
    /// Length unit of a mesh file (IFC files carry their own).
    #[arg(long, value_enum, default_value_t = Unit::M)]
    unit: Unit,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

pub(crate) fn run(args: &InfoArgs) -> Result<ExitCode> {
    let report = inspect_file(&args.mesh, args.unit)?;
    let json = args.json;
    if json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_table(&report);
    }
    let bad: Vec<String> = report
        .elements
        .iter()
        .filter(|e| !e.defects.is_empty())
        .map(|e| match &e.bim {
            Some(b) => format!("{}: {}", b.label(&e.name), e.defects.join("; ")),
            None => format!("{}: {}", e.name, e.defects.join("; ")),
        })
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
        let mut notes = if e.defects.is_empty() { e.repairs.join(", ") } else { e.defects.join("; ") };
        if let Some(b) = &e.bim {
            let storey = b.storey.as_deref().map(|s| format!(", {s}")).unwrap_or_default();
            notes = format!("[{} {}{storey}] {notes}", b.ifc_class, b.global_id);
        }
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
