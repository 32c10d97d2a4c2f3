//! `swarmcast fixtures`: regenerates `fixtures/` from the generators in
//! `swarmcast::foundation::shapes`.

use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;
use swarmcast::foundation::mesh::io::{write_obj, ObjGroup};
use swarmcast::foundation::output::write_atomically;
use swarmcast::foundation::shapes::{bad_fixtures, sample_model};

#[derive(Args)]
pub(crate) struct FixturesArgs {
    /// Folder to write `sample_model.obj` and `bad/` into.
    #[arg(long, default_value = "fixtures")]
    out: PathBuf,
}

pub(crate) fn run(args: &FixturesArgs) -> Result<ExitCode> {
    let bad_dir = args.out.join("bad");
    std::fs::create_dir_all(&bad_dir).with_context(|| format!("creating {}", bad_dir.display()))?;
    let model = sample_model()?;
    let groups: Vec<ObjGroup> = model.iter().map(|(name, mesh)| ObjGroup { name, mesh, material: None }).collect();
    let model_path = args.out.join("sample_model.obj");
    write_obj(&model_path, &groups, None)?;
    println!("wrote {} ({} elements)", model_path.display(), model.len());
    for fixture in bad_fixtures() {
        let path = bad_dir.join(fixture.file_name);
        write_atomically(&path, |w| w.write_all(&fixture.contents))?;
        println!("wrote {}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}
