//! Built-in presets (docs/model.md §18). Each is a readable scenario file in `scenarios/`, embedded in
//! the binary; see [`crate::scenario::PRESET_FILES`].

use crate::road::{Surface, SURFACE_NAMES};
use crate::scenario::{preset_params, PRESET_FILES};
use crate::vehicle::ModelParams;

/// Names and one-line descriptions of the built-in presets.
pub fn list() -> Vec<(&'static str, &'static str)> {
    PRESET_FILES.iter().map(|p| (p.0, p.1)).collect()
}

/// A preset on a built-in surface. Errors name what is accepted.
pub fn preset(name: &str, surface: &str) -> Result<ModelParams, String> {
    let mut p = preset_params(name).map_err(|e| e.to_string())?;
    p.surface = Surface::named(surface).ok_or_else(|| {
        format!(
            "surface = \"{surface}\": expected one of {}",
            SURFACE_NAMES.join(", ")
        )
    })?;
    Ok(p)
}
