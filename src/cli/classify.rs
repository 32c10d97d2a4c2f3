//! `swarmcast classify`: production class of every element of a model.

use super::options::{absolute, set, ConfigArgs};
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;
use swarmcast::app::commands::classify_file;
use swarmcast::foundation::mesh::io::Unit;
use swarmcast::stages::classify::{Class, CLASS_NAMES};

#[derive(Args)]
pub(crate) struct ClassifyArgs {
    /// Building model (.obj, .stl, .ply or .ifc); each OBJ object or group, or IFC
    /// building element, is one element.
    #[arg(required_unless_present = "print_config")]
    model: Option<PathBuf>,
    /// Output folder (created; replaced only if swarmcast wrote it).
    #[arg(long, required_unless_present = "print_config")]
    out: Option<PathBuf>,
    /// A classifier written by `swarmcast train` instead of the shipped one
    /// [classify.classifier].
    #[arg(long = "model")]
    model_file: Option<PathBuf>,
    /// Length unit of the model file.
    #[arg(long, value_enum, default_value_t = Unit::M)]
    unit: Unit,
    /// Print the classification JSON instead of a table.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    config: ConfigArgs,
}

pub(crate) fn run(args: &ClassifyArgs) -> Result<ExitCode> {
    let mut options = Vec::new();
    set(&mut options, "classify.classifier", args.model_file.as_deref().map(absolute))?;
    let Some(config) = args.config.load(options)? else { return Ok(ExitCode::SUCCESS) };
    let (model, out) = (args.model.as_ref().expect("clap requires it"), args.out.as_ref().expect("clap requires it"));
    let done = classify_file(model, args.unit, &config, out)?;
    // Elements an IFC model holds but whose geometry could not be read:
    // named, and the exit code says some elements failed (as `run`'s 4).
    for u in &done.unreadable {
        eprintln!("not read: {u}");
    }
    let exit = if done.unreadable.is_empty() { ExitCode::SUCCESS } else { ExitCode::from(4) };
    if args.json {
        println!("{}", done.json);
        return Ok(exit);
    }
    let elements = &done.elements;
    println!("{}: {} elements", model.display(), elements.len());
    println!(
        "{:<34} {:<14} {:>8} {:>8} {:>8}   {:>7} {:>7} {:>9}",
        "element", "class", "P(std)", "P(comb)", "P(cust)", "(a)", "(b)", "(c)"
    );
    for c in elements {
        let (p, f) = (c.probabilities, c.features);
        println!(
            "{:<34} {:<14} {:>8.3} {:>8.3} {:>8.3}   {:>7.3} {:>7.3} {:>9.5}",
            c.name,
            c.class.name(),
            p.standard,
            p.combinatorial,
            p.custom,
            f.volume_ratio,
            f.normal_deviation,
            f.contour_deviation
        );
    }
    let count = |k: Class| elements.iter().filter(|c| c.class == k).count();
    println!(
        "{} {}, {} {}, {} {}; wrote {}",
        count(Class::Standard),
        CLASS_NAMES[0],
        count(Class::Combinatorial),
        CLASS_NAMES[1],
        count(Class::Custom),
        CLASS_NAMES[2],
        done.folder.display()
    );
    Ok(exit)
}
