//! Writes generated elements that no parameter was tuned on (the holdout
//! ranges of the printed families, a seed of the caller's) as one OBJ
//! model, for sweeps such as `scripts/joint-sweep`.
//!
//! `cargo run --release --example generated -- SEED COUNT OUT.obj`

use rand::rngs::StdRng;
use rand::SeedableRng;
use swarmcast::foundation::mesh::io::{write_obj, ObjGroup};
use swarmcast::foundation::shapes::families::{generate, ParamRange, ShapeClass, FAMILIES};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [seed, count, out] = args.as_slice() else {
        return Err("usage: generated SEED COUNT OUT.obj".into());
    };
    let mut rng = StdRng::seed_from_u64(seed.parse()?);
    let printed: Vec<(ShapeClass, &'static str)> = FAMILIES
        .iter()
        .filter(|(class, _)| *class != ShapeClass::Standard)
        .flat_map(|(class, names)| names.iter().map(move |n| (*class, *n)))
        .collect();
    let mut elements = Vec::new();
    for i in 0..count.parse::<usize>()? {
        let (class, family) = printed[i % printed.len()];
        let g = generate(class, family, &mut rng, ParamRange::Holdout)?;
        elements.push((format!("{family}_{seed}_{i:02}"), g.mesh));
    }
    let groups: Vec<ObjGroup> = elements.iter().map(|(name, mesh)| ObjGroup { name, mesh, material: None }).collect();
    write_obj(std::path::Path::new(out), &groups, None)?;
    Ok(())
}
