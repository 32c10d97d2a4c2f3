//! The whole pipeline on one element, stage after stage, as
//! `swarmcast run` drives it for every element of a model.
//!
//! **Input → output:** a classified element and a [`Config`] →
//! - standard: [`divide_standard`] by planes within the limits →
//!   [`StandardElement`];
//! - combinatorial or custom: [`modularize_element`]: voxelize (own
//!   frame) → deflection ([`deflection_field`]: imported, built in or none)
//!   → agent variants → the best cut exactly (planar joints by default) →
//!   per module its exact figures ([`ModularizedElement`], what
//!   `swarmcast modularize` writes); then [`printed_element`]: the print
//!   model of every module (orientation, supports, opened formwork, print
//!   path) → [`PrintedElement`].
//!
//! Both give a [`ModuleRow`] per module for the report ([`ElementRow`],
//! the paper's Figure 6c table), whose totals are sums of the rows.
//!
//! Invariants: modules are the kernel's (closed, one piece, an exact
//! partition); a module whose print model fails keeps its row with the
//! error and the element still finishes; nothing here depends on the
//! thread count (variants and modules run in parallel, results in order).

mod deflection;
mod modules;
mod report;
mod standard;

pub use deflection::{deflection_field, AnalysisFigures, Deflection};
pub use modules::{
    ElementRow, FormworkRow, Method, ModuleFigures, ModuleRow, PartRow, PartitionRow, PrintRow, RunRow, Totals,
};
pub use report::{ElementFailure, InputFile, ModelReport};
pub use standard::{divide_standard, piece_figures, Division};

use crate::app::config::{Auto, Config, ModuleCount};
use crate::foundation::error::Result;
use crate::foundation::mbb::OrientedBox;
use crate::foundation::mbb::{minimum_bounding_box, MbbParams};
use crate::foundation::mesh::Mesh;
use crate::foundation::solid::Solid;
use crate::stages::agents::{
    check_feasible, continue_run, run_variants, AgentParams, Limits, ModuleState, Run, VariantMetrics,
};
use crate::stages::cut::report::{add_deflection_means, measure, measure_solids, ModuleMeasures, PartitionCheck};
use crate::stages::cut::{add_shear_keys, cut_element, CutElement};
use crate::stages::print::{print_module, PrintedModule};
use crate::stages::voxel::voxelize;
use rayon::prelude::*;
use std::time::{Duration, Instant};

/// Wall time of each stage of one element (not in any report: they would
/// make outputs differ from run to run).
#[derive(Debug, Clone, Copy, Default)]
pub struct StageTimes {
    /// Plane division (standard elements).
    pub divide: Duration,
    /// Voxelization.
    pub voxelize: Duration,
    /// Deflection field.
    pub deflection: Duration,
    /// Agent variants.
    pub agents: Duration,
    /// Exact cut of the best variant.
    pub cut: Duration,
    /// Module figures and the partition check.
    pub measure: Duration,
    /// Print model of every module.
    pub print: Duration,
}

/// A standard element divided by planes.
pub struct StandardElement {
    /// The division.
    pub division: Division,
    /// Per piece its kernel measures (voxels 0).
    pub kernel: Vec<ModuleMeasures>,
    /// The partition check.
    pub partition: PartitionCheck,
    /// Per piece its figures.
    pub figures: Vec<ModuleFigures>,
    /// Stage times.
    pub times: StageTimes,
}

/// A printed-formwork element modularized by agents and cut exactly: what
/// `swarmcast modularize` writes, and `run` before the print model.
pub struct ModularizedElement {
    /// Exact modules and their voxels.
    pub clustered: CutElement,
    /// The deflection field on the voxels, if any.
    pub deflection: Option<Deflection>,
    /// The parameters the agents ran with (module count resolved).
    pub agents: AgentParams,
    /// The best variant's run.
    pub run: Run,
    /// Every variant's figures.
    pub variants: Vec<VariantMetrics>,
    /// Index of the best variant.
    pub best: usize,
    /// Per module its kernel measures (deflection means included).
    pub kernel: Vec<ModuleMeasures>,
    /// The partition check.
    pub partition: PartitionCheck,
    /// Per module its figures from the exact mesh.
    pub figures: Vec<ModuleFigures>,
    /// Stage times.
    pub times: StageTimes,
}

/// A modularized element with the print model of every module.
pub struct PrintedElement {
    /// The modules.
    pub modules: ModularizedElement,
    /// Per module its print model, or why it failed.
    pub printed: Vec<std::result::Result<PrintedModule, String>>,
}

/// Called with an element's name and each stage as it starts.
pub type StageObserver<'a> = &'a (dyn Fn(&str, &str) + Sync);

/// What the caller sees of an element while it runs.
#[derive(Clone, Copy, Default)]
pub struct Ctx<'a> {
    /// Told of every stage.
    pub on_stage: Option<StageObserver<'a>>,
}

impl Ctx<'_> {
    fn stage(&self, element: &str, stage: &str) {
        if let Some(f) = self.on_stage {
            f(element, stage);
        }
    }
}

fn timed<T>(slot: &mut Duration, f: impl FnOnce() -> T) -> T {
    let start = Instant::now();
    let out = f();
    *slot = start.elapsed();
    out
}

/// Divides a standard element (`mbb` from its classification).
pub fn standard_element(
    mesh: &Mesh,
    mbb: &OrientedBox,
    config: &Config,
    ctx: &Ctx,
    name: &str,
) -> Result<StandardElement> {
    let mut times = StageTimes::default();
    ctx.stage(name, "dividing by planes");
    let (limits, density) = (&config.agents.limits, config.agents.density_kg_m3);
    let division = timed(&mut times.divide, || divide_standard(mesh, mbb, limits, density, name))?;
    let (kernel, partition, figures) = timed(&mut times.measure, || -> Result<_> {
        let (kernel, partition) = measure_solids(name, mesh.signed_volume(), &division.pieces, &[], 0, 0)?;
        let figures = division.pieces.iter().map(|p| piece_figures(p, density, limits)).collect::<Result<Vec<_>>>()?;
        Ok((kernel, partition, figures))
    })?;
    Ok(StandardElement { division, kernel, partition, figures, times })
}

/// Voxelizes (own frame), finds the deflection, runs the agent variants,
/// cuts the best one exactly and measures the modules.
pub fn modularize_element(mesh: &Mesh, config: &Config, ctx: &Ctx, name: &str) -> Result<ModularizedElement> {
    let mut times = StageTimes::default();
    ctx.stage(name, "voxelizing");
    let (voxels, thickness_m) = timed(&mut times.voxelize, || -> Result<_> {
        let mbb = minimum_bounding_box(&mesh.positions, &MbbParams::default())?;
        Ok((voxelize(mesh, Some(&mbb), &config.voxel)?, mbb.extents.min_element()))
    })?;
    let mut agents = AgentParams { seed: config.seed, print: config.print, ..config.agents };
    // What no split can meet is refused before the slow stages.
    let bound = check_feasible(&voxels, thickness_m, &agents, name)?;
    ctx.stage(name, "deflection");
    let deflection = timed(&mut times.deflection, || deflection_field(&voxels, &config.deflection, name))?;
    (agents.modules, agents.adapt) = match config.modularize.modules {
        ModuleCount::Count(k) => (k, false),
        // From the lower bound, splitting and merging as the limits need.
        ModuleCount::Word(Auto::Auto) => (bound.modules(), true),
    };
    let mapped = deflection.as_ref().map(|d| d.field.mapped.as_slice());
    ctx.stage(name, "agents");
    let (mut runs, variants, best) =
        timed(&mut times.agents, || run_variants(&voxels, mapped, &agents, config.modularize.variants, name))?;
    let mut run = runs.swap_remove(best);
    // The agents judge modules by their voxels, the limits by the exact
    // modules: where an exact module is outside them, an adaptive count
    // continues the run with the margin widened by the excess, and cuts again.
    let mut retries = 0;
    loop {
        agents.modules = run.modules.len();
        ctx.stage(name, "cutting");
        let clustered = timed(&mut times.cut, || {
            let mut cut =
                cut_element(mesh, voxels.clone(), &run.labels, &run.distance, agents.modules, &config.cut, name)?;
            add_shear_keys(&mut cut, mapped, &config.cut.keys)?;
            Ok::<_, crate::Error>(cut)
        })?;
        let (kernel, partition, figures) = timed(&mut times.measure, || -> Result<_> {
            let (mut kernel, partition) = measure(name, mesh, &clustered)?;
            if let Some(d) = &deflection {
                add_deflection_means(&mut kernel, &clustered, &d.field.mapped);
            }
            let figures = clustered
                .modules
                .solids
                .iter()
                .map(|s| piece_figures(s, agents.density_kg_m3, &agents.limits))
                .collect::<Result<Vec<_>>>()?;
            Ok((kernel, partition, figures))
        })?;
        let needed = margin_needed(&figures, &run.modules, &agents.limits);
        if !agents.adapt || needed.is_none() || retries == MAX_EXACT_RETRIES {
            run.negotiation.exact_retries = retries;
            return Ok(ModularizedElement {
                clustered,
                deflection,
                agents,
                run,
                variants,
                best,
                kernel,
                partition,
                figures,
                times,
            });
        }
        retries += 1;
        let needed = needed.unwrap_or(0.0);
        agents.limit_margin = (agents.limit_margin + 0.01).max(needed + 0.01).min(0.5);
        ctx.stage(name, "agents");
        run = timed(&mut times.agents, || continue_run(&voxels, mapped, &run, &agents, name))?;
    }
}

/// The limit margin under which the agents' figures of the exact modules
/// outside their limits would have kept them within, as far as each exact
/// module differs from its voxels (None: every module within).
fn margin_needed(figures: &[ModuleFigures], voxels: &[ModuleState], limits: &Limits) -> Option<f64> {
    // Steering keeps a voxel figure within (1 − m) of a limit; the exact
    // module is that figure × (exact / voxel).
    let needed = |f: &ModuleFigures, v: &ModuleState| {
        let mut m: f64 = 0.0;
        if f.dimensions_m[0] > limits.max_dimension_m {
            m = m.max(1.0 - v.dimension_m / f.dimensions_m[0]);
        }
        if f.mass_kg > limits.max_mass_kg {
            m = m.max(1.0 - v.mass_kg / f.mass_kg);
        }
        if f.mass_kg < limits.min_mass_kg {
            m = m.max(v.mass_kg / f.mass_kg.max(1e-9) - 1.0);
        }
        m
    };
    figures.iter().zip(voxels).filter(|(f, _)| !f.within_limits).map(|(f, v)| needed(f, v)).reduce(f64::max)
}

/// Most times an adaptive run is continued for exact modules outside their
/// limits.
const MAX_EXACT_RETRIES: usize = 3;

/// Modularizes, cuts and prints a combinatorial or custom element.
pub fn printed_element(mesh: &Mesh, config: &Config, ctx: &Ctx, name: &str) -> Result<PrintedElement> {
    let mut modules = modularize_element(mesh, config, ctx, name)?;
    ctx.stage(name, "printing formwork");
    let printed = timed(&mut modules.times.print, || print_all(&modules.clustered.modules.solids, config, name))?;
    Ok(PrintedElement { modules, printed })
}

/// The print model of every module, in parallel; a failure stays with its module.
fn print_all(solids: &[Solid], config: &Config, name: &str) -> Result<Vec<std::result::Result<PrintedModule, String>>> {
    // As meshes: a Manifold solid stays on the thread that made it.
    let meshes = solids.iter().map(Solid::to_mesh).collect::<Result<Vec<Mesh>>>()?;
    Ok(meshes
        .par_iter()
        .enumerate()
        .map(|(id, m)| {
            // A panic (a bug) stays with its module's row too.
            match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| print_module(m, &config.print))) {
                Ok(Ok(p)) => Ok(p),
                Ok(Err(e)) => Err(format!("{name} module {id}: print model: {e}")),
                Err(_) => Err(format!("{name} module {id}: print model: internal error (please report)")),
            }
        })
        .collect())
}
