//! `swarmcast classify`: production class of every element of a model.

use anyhow::{Context, Result};
use clap::Args;
use plotters::style::RGBColor;
use serde::Serialize;
use std::path::PathBuf;
use std::process::ExitCode;
use swarmcast::foundation::mesh::io::{load_model, write_mtl, write_obj, ObjGroup, Unit};
use swarmcast::foundation::mesh::HygieneParams;
use swarmcast::foundation::output::{write_atomically, OutputDir};
use swarmcast::stages::classify::plot::{class_colour, write_feature_plot};
use swarmcast::stages::classify::{
    classify_model, shipped_model, Class, ElementClass, FeatureParams, ModelFile, CLASS_NAMES,
};

#[derive(Args)]
pub(crate) struct ClassifyArgs {
    /// Building model (.obj, .stl or .ply); each OBJ object or group is one element.
    model: PathBuf,
    /// Output folder (created; replaced only if swarmcast wrote it).
    #[arg(long)]
    out: PathBuf,
    /// A classifier written by `swarmcast train` instead of the shipped one.
    #[arg(long = "model")]
    model_file: Option<PathBuf>,
    /// Length unit of the model file.
    #[arg(long, value_enum, default_value_t = Unit::M)]
    unit: Unit,
    /// Print the classification JSON instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct ClassificationReport<'a> {
    file: String,
    classifier: String,
    elements: &'a [ElementClass],
}

#[derive(Serialize)]
struct Failure {
    name: String,
    error: String,
}

pub(crate) fn run(args: &ClassifyArgs) -> Result<ExitCode> {
    let classifier: ModelFile = match &args.model_file {
        Some(path) => {
            let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
            serde_json::from_str(&text).with_context(|| format!("{}: not a swarmcast classifier", path.display()))?
        }
        None => shipped_model(),
    };
    let model = load_model(&args.model, args.unit, &HygieneParams::default())?;
    let results = classify_model(&model, &classifier.model, &FeatureParams::default());
    let mut elements = Vec::new();
    let mut failures = Vec::new();
    for (e, r) in model.elements.iter().zip(results) {
        match r {
            Ok(c) => elements.push(c),
            Err(err) => failures.push(Failure { name: e.name().to_string(), error: err.to_string() }),
        }
    }
    if !failures.is_empty() {
        // Nothing is written for a model that could not be classified whole.
        let list: Vec<String> = failures.iter().map(|f| format!("{}: {}", f.name, f.error)).collect();
        anyhow::bail!(
            "{}: {} elements could not be classified:\n  {}",
            args.model.display(),
            failures.len(),
            list.join("\n  ")
        );
    }
    let out = OutputDir::create(&args.out)?;
    let report = ClassificationReport {
        file: args.model.display().to_string(),
        classifier: args.model_file.as_ref().map_or("shipped".into(), |p| p.display().to_string()),
        elements: &elements,
    };
    let json = serde_json::to_string_pretty(&report)? + "\n";
    write_atomically(&out.path("classification.json"), |w| w.write_all(json.as_bytes()))?;

    let materials: Vec<(&str, [f32; 3])> = [Class::Standard, Class::Combinatorial, Class::Custom]
        .iter()
        .map(|&c| {
            let RGBColor(r, g, b) = class_colour(c);
            (c.name(), [r as f32 / 255.0, g as f32 / 255.0, b as f32 / 255.0])
        })
        .collect();
    write_mtl(&out.path("classified_model.mtl"), &materials)?;
    let groups: Vec<ObjGroup> = model
        .elements
        .iter()
        .zip(&elements)
        .map(|(e, c)| ObjGroup { name: e.name(), mesh: e.mesh(), material: Some(c.class.name()) })
        .collect();
    write_obj(&out.path("classified_model.obj"), &groups, Some("classified_model.mtl"))?;
    write_feature_plot(&out.path("feature_space.png"), &classifier.model, &classifier.samples, &elements)?;
    let target = out.commit()?;

    if args.json {
        println!("{json}");
    } else {
        println!("{}: {} elements", args.model.display(), model.elements.len());
        println!(
            "{:<34} {:<14} {:>8} {:>8} {:>8}   {:>7} {:>7} {:>9}",
            "element", "class", "P(std)", "P(comb)", "P(cust)", "(a)", "(b)", "(c)"
        );
        for c in &elements {
            let p = c.probabilities;
            let f = c.features;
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
            target.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}
