//! `swarmcast cluster`: the random-line baseline modularization of one element.

use anyhow::{Context, Result};
use clap::Args;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use swarmcast::foundation::grid::{write_vdb, ClusterGrid, GridRef};
use swarmcast::foundation::mesh::io::{load_model, write_obj, write_ply, write_stl, ObjGroup, Unit};
use swarmcast::foundation::mesh::{HygieneParams, Mesh};
use swarmcast::foundation::output::{write_atomically, OutputDir};
use swarmcast::stages::cut::report::{measure, ElementReport, ModuleReport};
use swarmcast::stages::cut::{random_line_modules, BaselineParams, CutParams, Interface};
use swarmcast::stages::fem::{self, import, FemParams, Load, Support, VoxelField};
use swarmcast::stages::voxel::VoxelParams;

#[derive(Args)]
pub(crate) struct ClusterArgs {
    /// Building model (.obj, .stl or .ply).
    mesh: PathBuf,
    /// Name of the element to cut.
    #[arg(long)]
    element: String,
    /// Number of modules.
    #[arg(long, default_value_t = 8)]
    modules: usize,
    /// Seed of the random lines.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Voxel size, metres.
    #[arg(long, default_value_t = 0.05)]
    voxel: f64,
    /// Most voxels allowed.
    #[arg(long, default_value_t = 8_000_000)]
    max_voxels: usize,
    #[command(flatten)]
    cut: CutArgs,
    #[command(flatten)]
    deflection: DeflectionArgs,
    /// Length unit of the model file.
    #[arg(long, value_enum, default_value_t = Unit::M)]
    unit: Unit,
    /// Output folder (created; replaced only if swarmcast wrote it).
    #[arg(long)]
    out: PathBuf,
}

/// How the clusters are cut.
#[derive(Args)]
pub(crate) struct CutArgs {
    /// Interface shape: voxel faces; voxel faces re-derived --refine times
    /// finer next to interfaces; or those smoothed.
    #[arg(long, value_enum, default_value_t = InterfaceArg::Fine)]
    interface: InterfaceArg,
    /// Fine cells per voxel edge near interfaces (fine and smooth).
    #[arg(long, default_value_t = 4)]
    refine: u32,
    /// Smoothing steps (smooth).
    #[arg(long, default_value_t = 10)]
    smoothing: u32,
}

impl CutArgs {
    pub(crate) fn params(&self) -> Result<CutParams> {
        anyhow::ensure!((1..=16).contains(&self.refine), "--refine must be between 1 and 16");
        Ok(CutParams {
            interface: match self.interface {
                InterfaceArg::Voxel => Interface::Voxel,
                InterfaceArg::Fine => Interface::Fine,
                InterfaceArg::Smooth => Interface::Smooth,
            },
            refine: self.refine,
            smoothing_steps: self.smoothing,
            ..CutParams::default()
        })
    }
}

/// Where a deflection field comes from.
#[derive(Args)]
pub(crate) struct DeflectionArgs {
    /// Also analyse the element's deflection, clamped at this side (as
    /// `swarmcast analyse --fix`); repeatable. Adds the deflection grids
    /// and per-module deflection means.
    #[arg(long = "fix")]
    fix: Vec<Support>,
    /// A load for that analysis besides self-weight (as `swarmcast analyse --load`).
    #[arg(long = "load", requires = "fix")]
    load: Vec<Load>,
    /// Or take the deflection from an external result (PLY with a
    /// per-vertex scalar, or CSV of x,y,z,value).
    #[arg(long, conflicts_with = "fix")]
    deflection: Option<PathBuf>,
    /// The PLY vertex property that holds the result.
    #[arg(long, requires = "deflection")]
    deflection_property: Option<String>,
}

impl DeflectionArgs {
    /// The field on `voxels`, if asked for.
    pub(crate) fn field(
        &self,
        voxels: &swarmcast::stages::voxel::Voxelization,
        element: &str,
    ) -> Result<Option<VoxelField>> {
        Ok(if let Some(path) = &self.deflection {
            let points = import::read_points(path, self.deflection_property.as_deref())?;
            Some(import::voxel_values(voxels, &points, path, element)?)
        } else if !self.fix.is_empty() {
            let fem_params = FemParams { supports: self.fix.clone(), loads: self.load.clone(), ..Default::default() };
            Some(fem::analyse(voxels, &fem_params, element)?.2)
        } else {
            None
        })
    }
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum InterfaceArg {
    Voxel,
    Fine,
    Smooth,
}

#[derive(Serialize)]
struct Report<'a> {
    element: &'a ElementReport,
    params: BaselineParams,
    voxel_frame: swarmcast::foundation::grid::GridFrame,
    voxels: usize,
    cutter_triangles: usize,
    refined_cells: usize,
    modules: &'a [ModuleReport],
}

/// The kernel's outputs into `dir`: the modules (see [`write_modules`])
/// and `grids.vdb` (occupancy, cluster ids and, with a field, the
/// deflection grids).
pub(crate) fn write_kernel_outputs(
    dir: &Path,
    clustered: &swarmcast::stages::cut::Clustered,
    deflection: Option<&VoxelField>,
) -> Result<()> {
    let meshes: Vec<Mesh> = clustered.modules.solids.iter().map(|s| s.to_mesh()).collect::<swarmcast::Result<_>>()?;
    write_modules(dir, &meshes)?;
    let occupancy = clustered.voxels.to_mask_grid()?;
    let mut ids = ClusterGrid::new_clusters(&clustered.voxels.frame)?;
    ids.set(&clustered.voxels.coords, &clustered.labels)?;
    let fields = match deflection {
        Some(f) => {
            Some((VoxelField::grid(&clustered.voxels, &f.deflection)?, VoxelField::grid(&clustered.voxels, &f.mapped)?))
        }
        None => None,
    };
    let mut grids = vec![("occupancy", GridRef::Mask(&occupancy)), ("cluster_id", GridRef::Cluster(&ids))];
    if let Some((d, m)) = &fields {
        grids.push(("deflection", GridRef::Field(d)));
        grids.push(("deflection_mapped", GridRef::Field(m)));
    }
    write_vdb(&dir.join("grids.vdb"), &grids)?;
    Ok(())
}

/// Module meshes in place into `dir`: `modules/module_<id>.obj` and `.stl`
/// and `modules.ply` (a colour per module).
pub(crate) fn write_modules(dir: &Path, meshes: &[Mesh]) -> Result<()> {
    let modules = dir.join("modules");
    std::fs::create_dir_all(&modules).with_context(|| format!("{}: cannot create", modules.display()))?;
    let mut combined = Mesh::default();
    let mut colours = Vec::new();
    for (id, mesh) in meshes.iter().enumerate() {
        let name = format!("module_{id}");
        write_obj(&modules.join(format!("{name}.obj")), &[ObjGroup { name: &name, mesh, material: None }], None)?;
        write_stl(&modules.join(format!("{name}.stl")), mesh)?;
        combined.append(mesh);
        colours.extend(std::iter::repeat_n(swarmcast::stages::agents::module_colour(id), mesh.positions.len()));
    }
    write_ply(&dir.join("modules.ply"), &combined, Some(&colours))?;
    Ok(())
}

pub(crate) fn run(args: &ClusterArgs) -> Result<ExitCode> {
    anyhow::ensure!(args.modules >= 1, "--modules must be at least 1");
    anyhow::ensure!(args.voxel > 0.0 && args.voxel.is_finite(), "--voxel must be a positive length in metres");
    let model = load_model(&args.mesh, args.unit, &HygieneParams::default())?;
    let element = model.element(&args.element)?;
    let params = BaselineParams {
        modules: args.modules,
        seed: args.seed,
        voxel: VoxelParams { voxel_size: args.voxel, max_voxels: args.max_voxels },
        cut: args.cut.params()?,
    };
    let clustered = random_line_modules(element.mesh(), element.name(), &params)
        .with_context(|| format!("{}: element {}", args.mesh.display(), element.name()))?;
    let (mut modules, element_report) = measure(element.name(), element.mesh().signed_volume(), &clustered)?;
    let deflection = args.deflection.field(&clustered.voxels, element.name())?;
    if let Some(f) = &deflection {
        swarmcast::stages::cut::report::add_deflection_means(&mut modules, &clustered, &f.mapped);
    }

    let out = OutputDir::create(&args.out)?;
    write_kernel_outputs(out.staging(), &clustered, deflection.as_ref())?;
    let report = Report {
        element: &element_report,
        params,
        voxel_frame: clustered.voxels.frame,
        voxels: clustered.voxels.coords.len(),
        cutter_triangles: clustered.cutter_triangles,
        refined_cells: clustered.refined_cells,
        modules: &modules,
    };
    let json = serde_json::to_string_pretty(&report)? + "\n";
    write_atomically(&out.path("report.json"), |w| w.write_all(json.as_bytes()))?;
    let target = out.commit()?;

    println!("{}: {} voxels of {} m, {} modules", element.name(), report.voxels, args.voxel, modules.len());
    println!("{:>4} {:>8} {:>11} {:>10} {:>6} neighbours", "id", "voxels", "volume m³", "area m²", "pieces");
    let contacts: Vec<String> =
        modules.iter().filter(|m| m.self_contacts > 0).map(|m| format!("{} ({})", m.id, m.self_contacts)).collect();
    for m in &modules {
        let n: Vec<String> = m.neighbours.iter().map(|n| format!("{} ({:.3} m²)", n.id, n.interface_area_m2)).collect();
        println!(
            "{:>4} {:>8} {:>11.5} {:>10.4} {:>6} {}",
            m.id,
            m.voxels,
            m.volume_m3,
            m.surface_area_m2,
            m.pieces,
            n.join(", ")
        );
    }
    if !contacts.is_empty() {
        println!("note: modules whose surface touches itself where single precision merges points (STL may show non-manifold vertices there; the OBJ is exact): {}", contacts.join(", "));
    }
    let e = &element_report;
    println!(
        "element {:.6} m³, modules {:.6} m³ (relative difference {:.1e}), largest overlap {:.1e} m³; wrote {}",
        e.volume_m3,
        e.modules_volume_sum_m3,
        (e.modules_volume_sum_m3 - e.volume_m3).abs() / e.volume_m3,
        e.max_overlap_m3,
        target.display()
    );
    Ok(ExitCode::SUCCESS)
}
