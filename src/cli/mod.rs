//! Subcommands. User errors are printed as one readable message, never a
//! backtrace; the exit code is 0 on success, 1 on any error, 2 on bad usage.

mod advice;
mod analyse;
mod classify;
mod cluster;
mod fixtures;
mod info;
mod modularize;
mod options;
mod print;
mod run;
mod shards;
mod train;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// The sample building-model section, embedded so `demo` needs no files.
pub(crate) const SAMPLE_MODEL: &[u8] = include_bytes!("../../fixtures/sample_model.obj");

#[derive(Parser)]
#[command(
    name = "swarmcast",
    version,
    about = "Cuts freeform concrete building elements into precast modules with 3D-printed formwork"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Per element: triangles, volume, area, bounds, closedness and repairs.
    Info(info::InfoArgs),
    /// The whole pipeline on every element of a model: classified model,
    /// modules, formwork shells, report.
    Run(run::RunArgs),
    /// How `run --shard I/N` shares a model's elements among N shards, by estimated cost.
    Plan(shards::PlanArgs),
    /// Shard folders of one run into the folder the unsharded run writes.
    Merge(shards::MergeArgs),
    /// `run` on the embedded sample model (the README's first command).
    Demo(run::DemoArgs),
    /// The configuration file of `run`: `--print-defaults` writes every parameter.
    Config(run::ConfigCommandArgs),
    /// Regenerates the sample model and the bad-input files of fixtures/.
    Fixtures(fixtures::FixturesArgs),
    /// Classifies every element as standard, combinatorial or custom.
    Classify(classify::ClassifyArgs),
    /// Deflection of one unsegmented element: voxel finite elements, or an imported result.
    Analyse(analyse::AnalyseArgs),
    /// Cuts one element into modules along random-line voxel clusters (the baseline).
    Cluster(cluster::ClusterArgs),
    /// Cuts one element into modules negotiated by agent pairs (seeded variants, the best is cut).
    Modularize(modularize::ModularizeArgs),
    /// Print orientation and support material of module meshes.
    Print(print::PrintArgs),
    /// Regenerates the training set, fits and cross-validates the classifier.
    Train(train::TrainArgs),
}

pub(crate) fn main() -> ExitCode {
    let cli = Cli::parse();
    // `run` and `demo` take their settings from swarmcast.toml, the other
    // commands from options: each is advised in its own terms.
    let advise = match cli.command {
        Command::Run(_) | Command::Demo(_) | Command::Plan(_) | Command::Merge(_) => swarmcast::app::advice::advice,
        _ => advice::advice,
    };
    let result = match cli.command {
        Command::Info(args) => info::run(&args),
        Command::Run(args) => run::run(&args),
        Command::Demo(args) => run::demo(&args),
        Command::Plan(args) => shards::plan(&args),
        Command::Merge(args) => shards::merge(&args),
        Command::Config(args) => run::config(&args),
        Command::Fixtures(args) => fixtures::run(&args),
        Command::Train(args) => train::run(&args),
        Command::Classify(args) => classify::run(&args),
        Command::Cluster(args) => cluster::run(&args),
        Command::Analyse(args) => analyse::run(&args),
        Command::Print(args) => print::run(&args),
        Command::Modularize(args) => modularize::run(&args),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            if let Some(hint) = e.chain().find_map(|c| c.downcast_ref::<swarmcast::Error>()).and_then(|e| e.hint()) {
                eprintln!("  hint: {}", advise(hint));
            }
            ExitCode::from(1)
        }
    }
}
