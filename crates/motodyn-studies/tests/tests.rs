//! Integration tests of the studies built on the motodyn library: one binary, one module per
//! theme.

mod advise;
mod fit;
mod fuzz;
mod golden_stops;
mod sweep;
