//! # motodyn-studies
//!
//! What is built *on* the motodyn physics, kept out of the physics crate so that it needs
//! neither plotting nor parallelism: [`reproduce`] (the paper's study, re-run and explained),
//! [`advise`] (suitable speeds per road condition from simulated stops), [`fit`] (parameter
//! estimation against published numbers or a measured trace), [`sweep`] (parameter grids run
//! in parallel) and [`plot`] (the figures of all of them).

// Numerical kernels index several arrays in lockstep; coefficient tables keep the digits
// of their sources.
#![allow(clippy::needless_range_loop, clippy::excessive_precision)]

pub mod advise;
pub mod fit;
pub mod plot;
pub mod reproduce;
pub mod sweep;
