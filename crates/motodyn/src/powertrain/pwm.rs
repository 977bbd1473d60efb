//! Controlled PWM voltage, averaged — docs/model.md §12, paper eq. (25).

use crate::error::Check;
use serde::{Deserialize, Serialize};

/// PWM parameters as written in scenario files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PwmParams {
    /// Reference voltage at zero duty Vmin, V.
    pub min_reference_voltage_v: f64,
    /// Reference voltage at full duty Vmax, V.
    pub max_reference_voltage_v: f64,
}

impl Default for PwmParams {
    /// Paper: Vmin 0 V, Vmax 72 V.
    fn default() -> Self {
        Self {
            min_reference_voltage_v: 0.0,
            max_reference_voltage_v: 72.0,
        }
    }
}

impl PwmParams {
    /// Check ranges (keys under `prefix`).
    pub fn check(&self, prefix: &str) -> Check {
        let mut c = Check::new(prefix);
        c.finite("min_reference_voltage_v", self.min_reference_voltage_v);
        c.finite("max_reference_voltage_v", self.max_reference_voltage_v);
        if self.max_reference_voltage_v.is_finite()
            && self.min_reference_voltage_v.is_finite()
            && self.max_reference_voltage_v <= self.min_reference_voltage_v
        {
            c.fail_pair(
                ("min_reference_voltage_v", self.min_reference_voltage_v),
                ("max_reference_voltage_v", self.max_reference_voltage_v),
                "min_reference_voltage_v < max_reference_voltage_v",
            );
        }
        c
    }
}

/// A validated averaged PWM stage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pwm {
    /// Vmin, V.
    pub v_min: f64,
    /// Vmax, V.
    pub v_max: f64,
}

impl Pwm {
    /// Build from checked parameters.
    pub fn new(p: &PwmParams) -> Self {
        Self {
            v_min: p.min_reference_voltage_v,
            v_max: p.max_reference_voltage_v,
        }
    }

    /// Reference voltage set by the rider's throttle: `Vref = Vmin + u·(Vmax − Vmin)` (docs/model.md §12).
    #[inline]
    pub fn reference_voltage(&self, throttle: f64) -> f64 {
        self.v_min + throttle * (self.v_max - self.v_min)
    }

    /// Duty `Dc = clamp((Vref − Vmin)/(Vmax − Vmin), 0, 1)` — eq. (25) as a fraction.
    #[inline]
    pub fn duty(&self, v_ref: f64) -> f64 {
        ((v_ref - self.v_min) / (self.v_max - self.v_min)).clamp(0.0, 1.0)
    }
}
