//! The rolling chassis: vehicle body (spec §3.7), tires/wheels (spec §3.8), their shared
//! ground contact, and the brakes with ABS (spec §7).

pub mod body;
pub mod brakes;
pub mod contact;
pub mod tire;
