//! Generic battery with state of charge — docs/model.md §12, paper eq. (24).

use crate::error::Check;
use crate::real::Real;
use crate::units::C_PER_AH;
use serde::{Deserialize, Serialize};

/// Battery parameters as written in scenario files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BatteryParams {
    /// Nominal (full-charge open-circuit) voltage V0, V.
    pub nominal_voltage_v: f64,
    /// Capacity, A·h.
    pub capacity_ah: f64,
    /// Initial state of charge x(0) ∈ [0, 1].
    pub initial_soc: f64,
    /// State of charge x1 of the second point of the voltage curve, in (0, 1).
    pub second_point_soc: f64,
    /// Open-circuit voltage V1 at x1, V (must satisfy V0·x1 < V1 < V0).
    pub second_point_voltage_v: f64,
    /// Internal resistance Rb, Ω.
    pub internal_resistance_ohm: f64,
}

impl Default for BatteryParams {
    /// The paper's values (docs/model.md §12): V1 = 0.9583·V0 at x1 = 0.5, giving β = 0.9565.
    fn default() -> Self {
        Self {
            nominal_voltage_v: 72.0,
            capacity_ah: 60.0,
            initial_soc: 1.0,
            second_point_soc: 0.5,
            second_point_voltage_v: 68.9976, // 0.9583·V0
            internal_resistance_ohm: 0.05,
        }
    }
}

impl BatteryParams {
    /// Check ranges (keys under `prefix`).
    pub fn check(&self, prefix: &str) -> Check {
        let mut c = Check::new(prefix);
        c.positive("nominal_voltage_v", self.nominal_voltage_v);
        c.positive("capacity_ah", self.capacity_ah);
        c.within("initial_soc", self.initial_soc, 0.0, 1.0);
        if !(self.second_point_soc.is_finite()
            && self.second_point_soc > 0.0
            && self.second_point_soc < 1.0)
        {
            c.fail(
                "second_point_soc",
                crate::error::num(self.second_point_soc),
                "a number in (0, 1)",
            );
        } else if self.nominal_voltage_v.is_finite() && self.nominal_voltage_v > 0.0 {
            let lo = self.nominal_voltage_v * self.second_point_soc;
            let v1 = self.second_point_voltage_v;
            if !(v1.is_finite() && v1 > lo && v1 < self.nominal_voltage_v) {
                // the bound comes from nominal_voltage_v: both keys are named, so the message
                // shows the one the user changed
                c.fail_pair(
                    ("second_point_voltage_v", v1),
                    ("nominal_voltage_v", self.nominal_voltage_v),
                    &format!(
                        "second_point_voltage_v in (V0*x1, V0) = ({}, {}) with second_point_soc x1 = {} (so that 0 < beta < 1)",
                        crate::error::num(lo),
                        crate::error::num(self.nominal_voltage_v),
                        crate::error::num(self.second_point_soc)
                    ),
                );
            }
        }
        c.non_negative("internal_resistance_ohm", self.internal_resistance_ohm);
        c
    }
}

/// A validated battery (SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Battery {
    /// V0, V.
    pub v0: f64,
    /// β of eq. (24).
    pub beta: f64,
    /// Capacity, C (A·s).
    pub capacity_c: f64,
    /// Rb, Ω.
    pub resistance_ohm: f64,
}

impl Battery {
    /// Build from checked parameters; `β = (V1 − V0·x1)/(V1·(1 − x1))` (docs/model.md §12).
    pub fn new(p: &BatteryParams) -> Self {
        let (v0, v1, x1) = (
            p.nominal_voltage_v,
            p.second_point_voltage_v,
            p.second_point_soc,
        );
        Self {
            v0,
            beta: (v1 - v0 * x1) / (v1 * (1.0 - x1)),
            capacity_c: p.capacity_ah * C_PER_AH,
            resistance_ohm: p.internal_resistance_ohm,
        }
    }

    /// State of charge x = q/capacity, clamped to [0, 1].
    #[inline]
    pub fn soc<S: Real>(&self, charge_c: S) -> S {
        (charge_c / self.capacity_c).clamp(0.0, 1.0)
    }

    /// Open-circuit voltage `V(x) = V0·x/(1 − β·(1 − x))` — eq. (24) with α = 1 − β.
    #[inline]
    pub fn open_circuit_voltage<S: Real>(&self, soc: S) -> S {
        soc * self.v0 / (-(-soc + 1.0) * self.beta + 1.0)
    }

    /// Terminal voltage `V(x) − Rb·ib` for battery current `ib` (discharge positive).
    #[inline]
    pub fn terminal_voltage<S: Real>(&self, soc: S, current_a: S) -> S {
        self.open_circuit_voltage(soc) - current_a * self.resistance_ohm
    }
}
