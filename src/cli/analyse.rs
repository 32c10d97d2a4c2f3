//! `swarmcast analyse`: the deflection of one unsegmented element, built in
//! or imported, written as grids, a coloured surface and a summary.

use anyhow::{Context, Result};
use clap::Args;
use glam::DVec3;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use swarmcast::foundation::grid::{write_vdb, GridRef};
use swarmcast::foundation::mbb::{minimum_bounding_box, MbbParams};
use swarmcast::foundation::mesh::io::{load_model, write_ply, Unit};
use swarmcast::foundation::mesh::{HygieneParams, VertexScalar};
use swarmcast::foundation::output::{write_atomically, OutputDir};
use swarmcast::stages::fem::{self, field, import, FemParams, Load, Support, VoxelField};
use swarmcast::stages::voxel::{voxelize, VoxelParams};

#[derive(Args)]
pub(crate) struct AnalyseArgs {
    /// Building model (.obj, .stl or .ply).
    #[arg(required_unless_present = "print_config")]
    mesh: Option<PathBuf>,
    /// Name of the element to analyse.
    #[arg(long, required_unless_present = "print_config")]
    element: Option<String>,
    /// Clamp the lowest (−) or highest (+) node layer along a world axis:
    /// x-, x+, y-, y+, z-, z+. Repeatable; adds to the config's supports.
    #[arg(long = "fix")]
    fix: Vec<Support>,
    /// A load besides self-weight: point:X,Y,Z:FX,FY,FZ (N),
    /// line:X1,Y1,Z1:X2,Y2,Z2:FX,FY,FZ (N/m) or area:z+:TX,TY,TZ (N/m² on
    /// the faces facing out at that side). Repeatable.
    #[arg(long = "load")]
    load: Vec<Load>,
    /// Leave out the element's own weight.
    #[arg(long)]
    no_self_weight: bool,
    /// TOML file with an [analysis] table (material, supports, loads,
    /// solver); `swarmcast analyse --print-config` shows the defaults.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Take the deflection from an external result instead: a PLY with a
    /// per-vertex scalar or a CSV of x,y,z,value (metres).
    #[arg(long)]
    deflection: Option<PathBuf>,
    /// The PLY vertex property that holds the result.
    #[arg(long)]
    deflection_property: Option<String>,
    /// Voxel size, metres.
    #[arg(long, default_value_t = 0.05)]
    voxel: f64,
    /// Most voxels allowed.
    #[arg(long, default_value_t = 8_000_000)]
    max_voxels: usize,
    /// Length unit of the model file.
    #[arg(long, value_enum, default_value_t = Unit::M)]
    unit: Unit,
    /// Output folder (created; replaced only if swarmcast wrote it).
    #[arg(long, required_unless_present = "print_config")]
    out: Option<PathBuf>,
    /// Print the default [analysis] configuration and exit.
    #[arg(long)]
    print_config: bool,
}

/// The configuration file's shape (the [analysis] table of swarmcast.toml).
#[derive(Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct ConfigFile {
    #[serde(default)]
    analysis: FemParams,
}

#[derive(Serialize)]
struct Summary<'a> {
    element: &'a str,
    /// "built-in" or the imported file.
    source: String,
    /// Largest displacement magnitude (built in: at a node; imported: at a voxel centre), metres.
    max_deflection_m: f64,
    max_at: [f64; 3],
    /// Null for imported results.
    iterations: Option<usize>,
    relative_residual: Option<f64>,
    multigrid_levels: Option<usize>,
    voxels: usize,
    voxel_size_m: f64,
    voxel_frame: swarmcast::foundation::grid::GridFrame,
    /// Total applied load, N (world axes), self-weight included.
    total_load_n: Option<[f64; 3]>,
    params: Option<&'a FemParams>,
}

fn read_config(path: &Path) -> Result<FemParams> {
    let text = std::fs::read_to_string(path).with_context(|| format!("{}: cannot read", path.display()))?;
    let file: ConfigFile = toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    Ok(file.analysis)
}

pub(crate) fn run(args: &AnalyseArgs) -> Result<ExitCode> {
    if args.print_config {
        print!("{}", toml::to_string_pretty(&ConfigFile::default())?);
        return Ok(ExitCode::SUCCESS);
    }
    anyhow::ensure!(args.voxel > 0.0 && args.voxel.is_finite(), "--voxel must be a positive length in metres");
    let mut params = match &args.config {
        Some(p) => read_config(p)?,
        None => FemParams::default(),
    };
    params.supports.extend(args.fix.iter().cloned());
    params.loads.extend(args.load.iter().copied());
    if args.no_self_weight {
        params.self_weight = false;
    }
    let (mesh, wanted) =
        (args.mesh.as_ref().expect("clap requires it"), args.element.as_ref().expect("clap requires it"));
    let model = load_model(mesh, args.unit, &HygieneParams::default())?;
    let element = model.element(wanted)?;
    let name = element.name();
    let mbb = minimum_bounding_box(&element.mesh().positions, &MbbParams::default())?;
    let voxels =
        voxelize(element.mesh(), Some(&mbb), &VoxelParams { voxel_size: args.voxel, max_voxels: args.max_voxels })?;
    let start = std::time::Instant::now();
    let (field, summary) = match &args.deflection {
        Some(path) => {
            let points = import::read_points(path, args.deflection_property.as_deref())?;
            let field = import::voxel_values(&voxels, &points, path, name)?;
            let (i, &max) = field.deflection.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).expect("voxels");
            let at = voxels.frame.to_world(voxels.coords[i].as_dvec3());
            let summary = Summary {
                element: name,
                source: path.display().to_string(),
                max_deflection_m: max as f64,
                max_at: at.to_array(),
                iterations: None,
                relative_residual: None,
                multigrid_levels: None,
                voxels: voxels.coords.len(),
                voxel_size_m: args.voxel,
                voxel_frame: voxels.frame,
                total_load_n: None,
                params: None,
            };
            (field, summary)
        }
        None => {
            let (problem, solution, field) = fem::analyse(&voxels, &params, name)?;
            let (n, u) = solution
                .displacement
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.length().total_cmp(&b.1.length()))
                .expect("nodes");
            let total = problem.forces.chunks(3).fold(DVec3::ZERO, |s, f| s + DVec3::new(f[0], f[1], f[2]));
            let c = solution.convergence;
            let summary = Summary {
                element: name,
                source: "built-in".into(),
                max_deflection_m: u.length(),
                max_at: problem.nodes[n].to_array(),
                iterations: Some(c.iterations),
                relative_residual: Some(c.relative_residual),
                multigrid_levels: Some(c.levels),
                voxels: voxels.coords.len(),
                voxel_size_m: args.voxel,
                voxel_frame: voxels.frame,
                total_load_n: Some(total.to_array()),
                params: Some(&params),
            };
            (field, summary)
        }
    };
    let seconds = start.elapsed().as_secs_f64();

    let out = OutputDir::create(args.out.as_ref().expect("clap requires --out"))?;
    write_grids(&out.path("grids.vdb"), &voxels, &field)?;
    let mut surface = element.mesh().clone();
    let at_surface = field::at_surface(&voxels, &field.deflection, &surface);
    let mapped_at_surface = field::at_surface(&voxels, &field.mapped, &surface);
    let colours: Vec<[u8; 3]> = mapped_at_surface.iter().map(|&m| field::colour(m)).collect();
    surface.scalars =
        vec![VertexScalar { name: "deflection".into(), values: at_surface.iter().map(|&v| v as f64).collect() }];
    write_ply(&out.path("deflection.ply"), &surface, Some(&colours))?;
    let json = serde_json::to_string_pretty(&summary)? + "\n";
    write_atomically(&out.path("deflection.json"), |w| w.write_all(json.as_bytes()))?;
    let target = out.commit()?;

    let at = summary.max_at;
    print!(
        "{name}: max deflection {:.3} mm at ({:.3}, {:.3}, {:.3}) m",
        1e3 * summary.max_deflection_m,
        at[0],
        at[1],
        at[2]
    );
    match (summary.iterations, summary.relative_residual, summary.multigrid_levels) {
        (Some(i), Some(r), Some(l)) => println!("; {i} iterations, relative residual {r:.1e}, {l} multigrid levels"),
        _ => println!("; imported from {}", summary.source),
    }
    println!("{} voxels of {} m, {:.2} s; wrote {}", summary.voxels, args.voxel, seconds, target.display());
    Ok(ExitCode::SUCCESS)
}

fn write_grids(path: &Path, voxels: &swarmcast::stages::voxel::Voxelization, field: &VoxelField) -> Result<()> {
    let occupancy = voxels.to_mask_grid()?;
    let deflection = VoxelField::grid(voxels, &field.deflection)?;
    let mapped = VoxelField::grid(voxels, &field.mapped)?;
    let mut grids = vec![
        ("occupancy", GridRef::Mask(&occupancy)),
        ("deflection", GridRef::Field(&deflection)),
        ("deflection_mapped", GridRef::Field(&mapped)),
    ];
    let stress = if field.von_mises.is_empty() { None } else { Some(VoxelField::grid(voxels, &field.von_mises)?) };
    if let Some(s) = &stress {
        grids.push(("von_mises", GridRef::Field(s)));
    }
    write_vdb(path, &grids)?;
    Ok(())
}
