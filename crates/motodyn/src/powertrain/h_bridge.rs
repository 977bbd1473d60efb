//! H-bridge motor driver, averaged — docs/model.md §12, paper eq. (26).

use crate::error::Check;
use crate::real::Real;
use serde::{Deserialize, Serialize};

/// H-bridge parameters as written in scenario files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HBridgeParams {
    /// On-resistance Ron, Ω.
    pub on_resistance_ohm: f64,
}

impl Default for HBridgeParams {
    /// Ron = 0.01 Ω (not in the paper; docs/model.md §12).
    fn default() -> Self {
        Self {
            on_resistance_ohm: 0.01,
        }
    }
}

impl HBridgeParams {
    /// Check ranges (keys under `prefix`).
    pub fn check(&self, prefix: &str) -> Check {
        let mut c = Check::new(prefix);
        c.non_negative("on_resistance_ohm", self.on_resistance_ohm);
        c
    }
}

/// A validated averaged H-bridge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HBridge {
    /// Ron, Ω.
    pub on_resistance_ohm: f64,
}

impl HBridge {
    /// Build from checked parameters.
    pub fn new(p: &HBridgeParams) -> Self {
        Self {
            on_resistance_ohm: p.on_resistance_ohm,
        }
    }

    /// Output voltage `Vout = Dc·Vterm − Iout·Ron` — eq. (26), averaged.
    #[inline]
    pub fn output_voltage<S: Real>(&self, duty: f64, v_terminal: S, i_out: S) -> S {
        v_terminal * duty - i_out * self.on_resistance_ohm
    }

    /// Battery-side current `ib = Dc·Iout` (power balance of the ideal switches).
    #[inline]
    pub fn input_current<S: Real>(&self, duty: f64, i_out: S) -> S {
        i_out * duty
    }
}
