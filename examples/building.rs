//! Writes a building's worth of generated elements that no parameter was
//! tuned on (standard and printed families, holdout ranges, a seed of the
//! caller's) as one OBJ model, for `scripts/building-sweep`.
//!
//! `cargo run --release --example building -- SEED STANDARD PRINTED OUT.obj`

use swarmcast::foundation::mesh::io::{write_obj, ObjGroup};
use swarmcast::foundation::shapes::families::building_elements;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [seed, standard, printed, out] = args.as_slice() else {
        return Err("usage: building SEED STANDARD PRINTED OUT.obj".into());
    };
    let elements = building_elements(seed.parse()?, standard.parse()?, printed.parse()?)?;
    let groups: Vec<ObjGroup> = elements.iter().map(|(name, mesh)| ObjGroup { name, mesh, material: None }).collect();
    write_obj(std::path::Path::new(out), &groups, None)?;
    Ok(())
}
