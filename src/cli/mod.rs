//! Subcommands. User errors are printed as one readable message, never a
//! backtrace; the exit code is 0 on success, 1 on any error, 2 on bad usage.

mod analyse;
mod classify;
mod cluster;
mod fixtures;
mod info;
mod modularize;
mod print;
mod run;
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
    /// `run` on the embedded sample model (the README's first command).
    Demo(run::DemoArgs),
    /// The configuration file of `run`: `--print-defaults` writes every parameter.
    Config(run::ConfigArgs),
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
    let result = match cli.command {
        Command::Info(args) => info::run(&args),
        Command::Run(args) => run::run(&args),
        Command::Demo(args) => run::demo(&args),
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
            ExitCode::from(1)
        }
    }
}

/// File or folder names from element or file names: safe characters only,
/// and unique even on file systems that ignore case (a repeated name gets
/// `_2`, `_3`, …).
pub(crate) fn file_names<'a>(names: impl Iterator<Item = &'a str>) -> Vec<String> {
    let mut taken = std::collections::BTreeSet::<String>::new();
    names
        .map(|n| {
            let safe: String =
                n.chars().map(|c| if c.is_ascii_alphanumeric() || "-_.".contains(c) { c } else { '_' }).collect();
            let safe = if safe.is_empty() || safe.starts_with('.') { format!("element{safe}") } else { safe };
            let mut name = safe.clone();
            let mut k = 1;
            while !taken.insert(name.to_lowercase()) {
                k += 1;
                name = format!("{safe}_{k}");
            }
            name
        })
        .collect()
}
