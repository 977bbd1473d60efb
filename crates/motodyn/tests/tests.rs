//! Integration tests of the motodyn library: one binary, one module per theme.

mod assembly;
mod braking;
mod common;
mod components;
mod fit;
mod fuzz;
mod golden;
mod properties;
mod robustness;
mod scenario;
mod solver;
mod sweep;
mod vehicle;
