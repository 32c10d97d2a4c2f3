//! The application: every element of a model through the stages with one
//! configuration, and the run folder it writes.
//!
//! Invariant: imports foundations and stages; nothing below imports it.

pub mod pipeline;
