//! `swarmcast train`: regenerates the training set, fits the classifier,
//! cross-validates it and writes the model.

use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;
use swarmcast::app::layout::write_json;
use swarmcast::foundation::output::write_atomically;
use swarmcast::stages::classify::training::{train, Evaluation, TrainParams};
use swarmcast::stages::classify::{model_input, CLASS_NAMES};

#[derive(Args)]
pub(crate) struct TrainArgs {
    /// Where to write the fitted model (JSON).
    #[arg(long, default_value = "models/classifier.json")]
    out: PathBuf,
    /// Seed of the training set.
    #[arg(long, default_value_t = 2022)]
    seed: u64,
    /// Generated elements per class.
    #[arg(long, default_value_t = 200)]
    per_class: usize,
    /// Folds of the cross-validation.
    #[arg(long, default_value_t = 10)]
    folds: usize,
    /// Also test on a second set with this seed and the hold-out parameter ranges.
    #[arg(long, default_value_t = 7)]
    holdout_seed: u64,
    /// Write every sample's features as CSV here.
    #[arg(long)]
    dump: Option<PathBuf>,
}

fn print_evaluation(title: &str, e: &Evaluation) {
    println!("{title}: accuracy {:.1} %", e.accuracy * 100.0);
    println!("  {:<15} {:>9} {:>14} {:>7}   ← predicted", "true ↓", CLASS_NAMES[0], CLASS_NAMES[1], CLASS_NAMES[2]);
    for (i, row) in e.confusion.iter().enumerate() {
        println!("  {:<15} {:>9} {:>14} {:>7}", CLASS_NAMES[i], row[0], row[1], row[2]);
    }
}

pub(crate) fn run(args: &TrainArgs) -> Result<ExitCode> {
    anyhow::ensure!(args.folds >= 2, "--folds must be at least 2");
    anyhow::ensure!(
        args.per_class >= 2 * args.folds,
        "--per-class must be at least twice --folds, so every fold trains on every class"
    );
    let params =
        TrainParams { seed: args.seed, per_class: args.per_class, folds: args.folds, holdout_seed: args.holdout_seed };
    let t = train(&params)?;
    let samples = &t.file.samples;
    print_evaluation(
        &format!("{}-fold cross-validation on {} elements (seed {})", args.folds, samples.len(), args.seed),
        &t.cross_validation,
    );
    print_evaluation(
        &format!(
            "hold-out set of {} elements (seed {}, unseen parameter ranges)",
            t.holdout_samples.len(),
            args.holdout_seed
        ),
        &t.holdout,
    );
    if let Some(path) = &args.dump {
        write_atomically(path, |w| {
            writeln!(w, "set,class,family,volume_ratio,normal_deviation,contour_deviation,input_a,input_b,input_c")?;
            for (set, list) in [("train", samples), ("holdout", &t.holdout_samples)] {
                for s in list.iter() {
                    let (f, m) = (s.features, model_input(&s.features));
                    let row = [f.volume_ratio, f.normal_deviation, f.contour_deviation, m[0], m[1], m[2]];
                    let row: Vec<String> = row.iter().map(|v| v.to_string()).collect();
                    writeln!(w, "{set},{},{},{}", s.class.name(), s.family, row.join(","))?;
                }
            }
            Ok(())
        })?;
    }
    write_json(&args.out, &t.file)?;
    println!("wrote {}", args.out.display());
    Ok(ExitCode::SUCCESS)
}
