//! Road surfaces: the Magic-Formula coefficient sets of the study (`docs/model.md` §Surfaces).

use crate::chassis::tire::MagicFormula;
use crate::error::Check;
use serde::{Deserialize, Serialize};

/// Names of the built-in surfaces, in the order of docs/model.md §3.
pub const SURFACE_NAMES: [&str; 4] = ["dry", "wet", "snow", "ice"];

/// A road surface: a name, its longitudinal Magic Formula coefficients and the loose layer
/// on it (water, snow) that a rolling tire has to push aside (docs/model.md §8.5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Surface {
    /// Display name (`dry`, `wet`, `snow`, `ice` or the user's own).
    pub name: String,
    /// Coefficients B, C, D, E of `μ(κ)`.
    #[serde(flatten)]
    pub coefficients: MagicFormula,
    /// Depth of the displaced layer (water film above the texture, loose snow) d, mm.
    #[serde(default)]
    pub contaminant_depth_mm: f64,
    /// Density of that layer ρc, kg/m³ (water 1000, slush 850, wet snow 500, dry snow 200).
    #[serde(default = "water_density")]
    pub contaminant_density_kg_per_m3: f64,
}

fn water_density() -> f64 {
    WATER_DENSITY_KG_PER_M3
}

/// Density of water, kg/m³.
pub const WATER_DENSITY_KG_PER_M3: f64 = 1000.0;

impl Surface {
    /// Built-in surface by name (docs/model.md §3 table), or `None` if unknown.
    pub fn named(name: &str) -> Option<Surface> {
        // the layer a tire displaces (docs/model.md §8.5; estimates, see docs/decisions.md):
        // a wet road in steady rain carries a water film of about 0.5 mm above its texture, a
        // snowy road 10 mm of loose dry snow (density 200 kg/m³) over the packed layer whose
        // friction the Magic-Formula set describes; it acts only with tire.contaminant_width_m
        // > 0 (0 in the study, whose surfaces differ only in their curves)
        let (b, c, d, e, depth_mm, density) = match name {
            "dry" => (10.0, 1.9, 1.0, 0.97, 0.0, WATER_DENSITY_KG_PER_M3),
            "wet" => (12.0, 2.3, 0.82, 1.0, 0.5, WATER_DENSITY_KG_PER_M3),
            "snow" => (5.0, 2.0, 0.3, 1.0, 10.0, 200.0),
            "ice" => (4.0, 2.0, 0.1, 1.0, 0.0, WATER_DENSITY_KG_PER_M3),
            _ => return None,
        };
        Some(Surface {
            name: name.to_string(),
            coefficients: MagicFormula { b, c, d, e },
            contaminant_depth_mm: depth_mm,
            contaminant_density_kg_per_m3: density,
        })
    }

    /// The name as shown in summaries, tables and figure titles: the name, and for a built-in
    /// name whose coefficients were changed, what was changed — `dry (d = 0.6)` — so that a
    /// modified surface is never labelled as the built-in one.
    pub fn label(&self) -> String {
        let Some(built_in) = Surface::named(&self.name) else {
            return self.name.clone();
        };
        let (a, b) = (self.coefficients, built_in.coefficients);
        let changed: Vec<String> = [
            ("b", a.b, b.b),
            ("c", a.c, b.c),
            ("d", a.d, b.d),
            ("e", a.e, b.e),
            (
                "contaminant_depth_mm",
                self.contaminant_depth_mm,
                built_in.contaminant_depth_mm,
            ),
            (
                "contaminant_density_kg_per_m3",
                self.contaminant_density_kg_per_m3,
                built_in.contaminant_density_kg_per_m3,
            ),
        ]
        .into_iter()
        .filter(|(_, x, y)| x != y)
        .map(|(k, x, _)| format!("{k} = {}", crate::error::num(x)))
        .collect();
        if changed.is_empty() {
            self.name.clone()
        } else {
            format!("{} ({})", self.name, changed.join(", "))
        }
    }

    /// Mass of the displaced layer per unit road area ρc·d, kg/m².
    pub fn contaminant_kg_per_m2(&self) -> f64 {
        self.contaminant_density_kg_per_m3 * self.contaminant_depth_mm * 1e-3
    }

    /// Check the coefficients (keys under `prefix`).
    pub fn check(&self, prefix: &str) -> Check {
        let mut c = Check::new(prefix);
        // B·C·D is the slip stiffness per unit load; tires measure 5–40. D is the peak
        // friction; road tires reach ~1.2, racing slicks ~1.8. The bounds leave room for
        // studies and keep out values that only make the model stiff beyond integration.
        c.within("b", self.coefficients.b, 0.01, 100.0);
        c.within("c", self.coefficients.c, 0.1, 3.0);
        c.within("d", self.coefficients.d, 0.001, 3.0);
        c.within("e", self.coefficients.e, -10.0, 1.0);
        // a layer deeper than a few centimetres is no longer a road a motorcycle rides on;
        // densities from dry snow (~100) to water
        c.within("contaminant_depth_mm", self.contaminant_depth_mm, 0.0, 50.0);
        c.within(
            "contaminant_density_kg_per_m3",
            self.contaminant_density_kg_per_m3,
            50.0,
            1100.0,
        );
        if self.name.trim().is_empty() {
            c.fail("name", "\"\"", "a non-empty surface name");
        } else if self.name.chars().any(char::is_control) || self.name.chars().count() > 80 {
            // the name is printed in tables, summaries and figure titles
            c.fail(
                "name",
                format!("\"{}\"", self.name),
                "a name of at most 80 printable characters (no control characters)",
            );
        }
        c
    }
}
