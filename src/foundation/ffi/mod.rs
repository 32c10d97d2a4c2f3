//! The only place with `unsafe`: cxx bridges to the C++ engines.
//!
//! One bridge file per wrapped library, paired with one header in `cpp/`.
//! The bridges translate and do not think; the safe types built on them live
//! in [`crate::foundation::solid`] (Manifold) and [`crate::foundation::grid`] (OpenVDB).

pub(crate) mod manifold;
pub(crate) mod vdb;
