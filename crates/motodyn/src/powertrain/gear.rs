//! Gear stages: the ICEM simple gear — docs/model.md §7, paper eq. (14) — and the EM gearbox —
//! docs/model.md §7, paper eqs. (32)–(35). Both are the same law: a fixed ratio (input speed /
//! output speed) with an optional constant efficiency.

use crate::error::Check;
use crate::real::Real;
use serde::{Deserialize, Serialize};

/// Gear-stage parameters as written in scenario files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GearParams {
    /// Ratio = input (base) speed / output (follower) speed, e.g. gFB = NF/NB.
    pub ratio: f64,
    /// Constant efficiency η ∈ (0, 1] applied on the driving side (1 = ideal).
    #[serde(default = "one")]
    pub efficiency: f64,
}

fn one() -> f64 {
    1.0
}

impl GearParams {
    /// Ideal gear of the given ratio.
    pub fn ideal(ratio: f64) -> Self {
        Self {
            ratio,
            efficiency: 1.0,
        }
    }

    /// Check ranges (keys under `prefix`).
    pub fn check(&self, prefix: &str) -> Check {
        let mut c = Check::new(prefix);
        c.within("ratio", self.ratio, 1e-3, 1e3);
        c.efficiency("efficiency", self.efficiency);
        c
    }
}

/// A validated gear stage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gear {
    /// Ratio input speed / output speed.
    pub ratio: f64,
    /// Efficiency η.
    pub efficiency: f64,
}

impl Gear {
    /// Build from checked parameters.
    pub fn new(p: &GearParams) -> Self {
        Self {
            ratio: p.ratio,
            efficiency: p.efficiency,
        }
    }

    /// Output (follower) speed from input speed — eqs. (14), (32).
    #[inline]
    pub fn output_speed<S: Real>(&self, input_speed: S) -> S {
        input_speed / self.ratio
    }

    /// Torque the input shaft must supply for an output load torque `t_out` turning at
    /// `output_speed` — eqs. (14), (33) (`T_out = N·T_in`), with η on the driving side:
    /// `T_in = T_out/(η·N)` when power flows input → output, `η·T_out/N` when it flows back.
    #[inline]
    pub fn input_torque<S: Real>(&self, t_out: S, output_speed: S) -> S {
        if self.efficiency == 1.0 || t_out.re() * output_speed.re() >= 0.0 {
            t_out / (self.efficiency * self.ratio)
        } else {
            t_out * self.efficiency / self.ratio
        }
    }
}
