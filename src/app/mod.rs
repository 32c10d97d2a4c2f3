//! The application: every element of a model through the stages with one
//! configuration, and the folders it writes.
//!
//! **Contents:** [`config`] (`swarmcast.toml`, one for every command),
//! [`pipeline`] (the stages on one element, the module table and report),
//! [`model`] (a whole model: [`model::run_model`]), [`commands`] (the
//! single-stage commands), [`layout`] (every file and folder name and the
//! shared writers), [`plates`] (3MF build plates), [`glb`] (`model.glb`),
//! [`html`] (`report.html`), [`ifc`] (`model.ifc`), [`shards`] (a run in shards), [`merge`]
//! (their folders into one), [`advice`] (errors worded in `swarmcast.toml`
//! terms).
//!
//! Invariant: imports foundations and stages; nothing below imports it.

pub mod advice;
pub mod commands;
pub mod config;
pub mod glb;
pub mod html;
pub mod ifc;
pub mod layout;
pub mod merge;
pub mod model;
pub mod pipeline;
pub mod plates;
pub mod shards;
