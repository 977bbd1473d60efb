//! Nonlinear rotational damper — docs/model.md §7, paper eq. (15).

use crate::error::Check;
use crate::real::Real;
use serde::{Deserialize, Serialize};

/// Where the damper sits in the driveline (docs/model.md §7).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DamperPlacement {
    /// A slipping coupling between the gear output and the differential input, transmitting
    /// `TD` of their speed difference (paper).
    Series,
    /// A loss torque `TD(ω)` to ground on the differential input shaft, which is then rigidly
    /// coupled to the gear output.
    Ground,
}

/// Damper parameters as written in scenario files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DamperParams {
    /// Placement.
    pub placement: DamperPlacement,
    /// b1…b5, in N·m/(rad/s)^k for k = 1…5.
    pub coefficients: [f64; 5],
}

impl Default for DamperParams {
    /// The paper's values (docs/model.md §7).
    fn default() -> Self {
        Self {
            placement: DamperPlacement::Series,
            coefficients: [1e-4, 0.0, 1e-5, 0.0, 1e-6],
        }
    }
}

impl DamperParams {
    /// Check ranges (keys under `prefix`).
    pub fn check(&self, prefix: &str) -> Check {
        let mut c = Check::new(prefix);
        for (i, &b) in self.coefficients.iter().enumerate() {
            c.non_negative(&format!("coefficients[{i}]"), b);
        }
        if self.placement == DamperPlacement::Series && self.coefficients.iter().all(|&b| b == 0.0)
        {
            c.fail(
                "coefficients",
                "[0, 0, 0, 0, 0]",
                "at least one coefficient > 0 for placement = \"series\" (a zero coupling transmits nothing)",
            );
        }
        c
    }
}

/// A validated damper.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Damper {
    /// Placement.
    pub placement: DamperPlacement,
    /// b1…b5.
    pub b: [f64; 5],
}

impl Damper {
    /// Build from checked parameters.
    pub fn new(p: &DamperParams) -> Self {
        Self {
            placement: p.placement,
            b: p.coefficients,
        }
    }

    /// `TD(Δω) = b1·Δω + sign(Δω)·b2·Δω² + b3·Δω³ + sign(Δω)·b4·Δω⁴ + b5·Δω⁵` — eq. (15), N·m.
    #[inline]
    pub fn torque<S: Real>(&self, dw: S) -> S {
        let a = dw.abs();
        let [b1, b2, b3, b4, b5] = self.b;
        // Horner in |Δω|, then the sign: every term is odd in Δω
        dw * (a * (a * (a * (a * b5 + b4) + b3) + b2) + b1)
    }
}
