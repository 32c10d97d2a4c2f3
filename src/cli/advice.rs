//! What to change, in command-line terms: the advice for a [`Hint`] of a
//! [`swarmcast::Error`] under the stage commands (`analyse`, `cluster`,
//! `modularize`, …), whose settings are options (`swarmcast run` words the
//! same hints in `swarmcast.toml` keys, [`swarmcast::app::advice`]).

use swarmcast::foundation::error::{Hint, MemoryHint};

/// The advice for `hint`, naming the option to change.
pub(crate) fn advice(hint: Hint) -> String {
    match hint {
        Hint::LargerVoxel { at_least_m } => format!("use --voxel {at_least_m:.4} or larger, or raise --max-voxels"),
        Hint::UsableVoxelSettings => {
            "give --voxel a positive length in metres and --max-voxels a value of at least 1".into()
        }
        Hint::SmallerVoxel => "use a smaller --voxel".into(),
        Hint::SmallerVoxelOrFewerModules => "use a smaller --voxel or fewer --modules".into(),
        Hint::AddSupport => {
            "add a support that reaches every part with --fix (for example --fix z- for an element standing on the \
             ground)"
                .into()
        }
        Hint::MoveSupport => {
            "place each support (--fix, or [deflection.analysis] supports of --config) on the element".into()
        }
        Hint::SpreadSupports => "add supports (--fix) that are not all on one line, or fix more directions".into(),
        Hint::MoveLoad => "place each --load on the element".into(),
        Hint::MoreSolverIterations => {
            "raise --set deflection.analysis.solver.max_iterations=N, or loosen its tolerance".into()
        }
        Hint::NameFieldProperty => "name the vertex property with --deflection-property".into(),
        Hint::OtherOutputFolder => "choose another --out".into(),
        Hint::CheckUnit => "check --unit (the length unit of the file: --unit mm for millimetres)".into(),
        Hint::LargerVoxelOrCoarserRefine => "use a larger --voxel or a smaller --refine".into(),
        Hint::CheckMassUnit => "check the mass limit (--max-mass, in kilograms)".into(),
        Hint::CutThroughThickness => {
            "let modules cut through the thickness ([agents] cut_through_thickness = true), or raise --max-dimension"
                .into()
        }
        Hint::LowerMinimumMass => "lower the minimum module mass ([agents.limits] min_mass_kg)".into(),
        Hint::UsableShellSettings => "give --wall a positive thickness in millimetres".into(),
        Hint::LessMemory(m) => {
            let change = match m {
                MemoryHint::LargerVoxel { at_least_m } => format!("use --voxel {at_least_m:.4} or larger"),
                MemoryHint::CoarserOffset { voxel_fraction_at_least } => format!(
                    "use --set print.shell.voxel_fraction={voxel_fraction_at_least:.2} or more (or a thicker --wall)"
                ),
                MemoryHint::CoarserRefine => "use a smaller --refine or a larger --voxel".into(),
            };
            format!("{change}, or raise --max-memory (GB)")
        }
        Hint::RetrainClassifier => {
            "write a classifier with `swarmcast train`, or leave out --model to use the shipped one".into()
        }
    }
}
