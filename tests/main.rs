//! All integration tests, one binary. Set `SWARMCAST_DUMP=DIR` to keep the
//! meshes the tests write, for a human to open in MeshLab.

mod common;

mod agents;
mod bim;
mod bvh;
mod classify;
mod cli;
mod config;
mod demould;
mod engines;
mod fem;
mod grid;
mod hygiene;
mod joints;
mod kill;
mod layers;
mod limits;
mod mesh_io;
mod meshlab;
mod negotiation;
mod outputs;
mod pipeline;
mod print;
mod print_sweep;
mod readers_fuzz;
mod shards;
mod slicer;
mod solid;
mod voxel;
