//! Built-in presets (spec §6).

use crate::road::{Surface, SURFACE_NAMES};
use crate::vehicle::ModelParams;

/// Names and one-line descriptions of the built-in presets.
pub const PRESETS: [(&str, &str); 2] = [
    (
        "paper-icem",
        "the study's ICE motorcycle: 100 kW SI engine, torque converter, gFB 2, open differential to both wheels, 165 kg",
    ),
    (
        "paper-em",
        "the study's electric motorcycle: 72 V 60 Ah battery, PWM, H-bridge, traction DC motor, gearbox 10, 80 kg",
    ),
];

/// A preset on a built-in surface. Errors name what is accepted.
pub fn preset(name: &str, surface: &str) -> Result<ModelParams, String> {
    let mut p = match name {
        "paper-icem" => ModelParams::paper_icem(),
        "paper-em" => ModelParams::paper_em(),
        _ => {
            let names: Vec<&str> = PRESETS.iter().map(|p| p.0).collect();
            return Err(format!(
                "unknown preset \"{name}\": expected one of {}",
                names.join(", ")
            ));
        }
    };
    p.surface = Surface::named(surface).ok_or_else(|| {
        format!(
            "unknown surface \"{surface}\": expected one of {}",
            SURFACE_NAMES.join(", ")
        )
    })?;
    Ok(p)
}
