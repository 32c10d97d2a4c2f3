//! Writes generated elements that no parameter was tuned on (the holdout
//! ranges of the printed families, a seed of the caller's) as one OBJ
//! model, for sweeps such as `scripts/joint-sweep`.
//!
//! `cargo run --release --example generated -- SEED COUNT OUT.obj`

use swarmcast::foundation::mesh::io::{write_obj, ObjGroup};
use swarmcast::foundation::shapes::families::holdout_elements;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [seed, count, out] = args.as_slice() else {
        return Err("usage: generated SEED COUNT OUT.obj".into());
    };
    let elements = holdout_elements(seed.parse()?, count.parse()?)?;
    let groups: Vec<ObjGroup> = elements.iter().map(|(name, mesh)| ObjGroup { name, mesh, material: None }).collect();
    write_obj(std::path::Path::new(out), &groups, None)?;
    Ok(())
}
