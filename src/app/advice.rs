//! What to change, in the terms of `swarmcast.toml`: the advice for a
//! [`Hint`] of an [`Error`](crate::Error) under `swarmcast run`, whose
//! settings are the configuration's tables and keys (the command line words
//! the same hints in its own options).

use crate::foundation::error::{Hint, MemoryHint};

/// The advice for `hint`, naming the `swarmcast.toml` key to change (or the
/// option of `swarmcast run` where the setting is one).
pub fn advice(hint: Hint) -> String {
    match hint {
        Hint::LargerVoxel { at_least_m } => {
            format!("set [voxel] voxel_size to {at_least_m:.4} or more, or raise [voxel] max_voxels")
        }
        Hint::UsableVoxelSettings => {
            "set [voxel] voxel_size to a positive length in metres and [voxel] max_voxels to at least 1".into()
        }
        Hint::SmallerVoxel => "lower [voxel] voxel_size".into(),
        Hint::SmallerVoxelOrFewerModules => "lower [voxel] voxel_size or [modularize] modules".into(),
        Hint::AddSupport => "add a [[deflection.analysis.supports]] entry that reaches every part of the element \
                             (for example region = { lowest = { axis = \"z\" } }, fixed = \"xyz\" for an element \
                             standing on the ground)"
            .into(),
        Hint::MoveSupport => {
            "place each region of [deflection.analysis] supports on the element, with at least one direction fixed"
                .into()
        }
        Hint::SpreadSupports => {
            "add [deflection.analysis] supports that are not all on one line, or fix more directions".into()
        }
        Hint::MoveLoad => "place each of [deflection.analysis] loads on the element".into(),
        Hint::MoreSolverIterations => {
            "raise [deflection.analysis.solver] max_iterations or loosen [deflection.analysis.solver] tolerance".into()
        }
        Hint::NameFieldProperty => "name the vertex property in [deflection.imported.<element>] property".into(),
        Hint::OtherOutputFolder => "choose another output folder (--out)".into(),
        Hint::CheckUnit => "check the model's length unit (--unit)".into(),
        Hint::LargerVoxelOrCoarserRefine => "raise [voxel] voxel_size or lower [cut] refine".into(),
        Hint::CheckMassUnit => "check [agents.limits] max_mass_kg (kilograms)".into(),
        Hint::CutThroughThickness => {
            "set [agents] cut_through_thickness = true, or raise [agents.limits] max_dimension_m".into()
        }
        Hint::LowerMinimumMass => "lower [agents.limits] min_mass_kg".into(),
        Hint::UsableShellSettings => {
            "set [print.shell] wall_thickness_m and [print.shell] voxel_fraction to positive values".into()
        }
        Hint::LessMemory(m) => {
            let change = match m {
                MemoryHint::LargerVoxel { at_least_m } => format!("set [voxel] voxel_size to {at_least_m:.4} or more"),
                MemoryHint::CoarserOffset { voxel_fraction_at_least } => format!(
                    "set [print.shell] voxel_fraction to {voxel_fraction_at_least:.2} or more (or a thicker wall_thickness_m)"
                ),
                MemoryHint::CoarserRefine => "lower [cut] refine or raise [voxel] voxel_size".into(),
            };
            format!("{change}, or raise [limits] memory_gb (--max-memory)")
        }
        Hint::RetrainClassifier => {
            "write a classifier with `swarmcast train`, or leave out [classify] classifier to use the shipped one"
                .into()
        }
    }
}

/// The error's message followed by its advice in `swarmcast.toml` terms,
/// where it has one (the text of a failed element's row).
pub fn with_advice(error: &crate::Error) -> String {
    match error.hint() {
        Some(hint) => format!("{error} ({})", advice(hint)),
        None => error.to_string(),
    }
}
