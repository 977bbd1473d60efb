//! The rolling chassis: vehicle body (spec §3.7) and tires/wheels (spec §3.8).

pub mod body;
pub mod tire;
