//! DC motor — docs/model.md §12, paper eqs. (27)–(31).

use crate::error::Check;
use crate::real::Real;
use serde::{Deserialize, Serialize};

/// DC-motor parameters as written in scenario files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DcMotorParams {
    /// Motor constant k = kv = kt, V·s/rad (= N·m/A), eq. (31).
    pub motor_constant_v_s_per_rad: f64,
    /// Armature resistance Ra, Ω.
    pub armature_resistance_ohm: f64,
    /// Armature inductance La, H.
    pub armature_inductance_h: f64,
    /// Rotor inertia Jm, kg·m².
    pub rotor_inertia_kg_m2: f64,
    /// Viscous friction Bm, N·m·s/rad.
    pub viscous_friction_n_m_s_per_rad: f64,
}

impl Default for DcMotorParams {
    /// The traction-sized motor of docs/model.md §12.
    fn default() -> Self {
        Self {
            motor_constant_v_s_per_rad: 0.02,
            armature_resistance_ohm: 0.05,
            armature_inductance_h: 1e-4,
            rotor_inertia_kg_m2: 0.01,
            viscous_friction_n_m_s_per_rad: 0.0,
        }
    }
}

impl DcMotorParams {
    /// Check ranges (keys under `prefix`).
    pub fn check(&self, prefix: &str) -> Check {
        let mut c = Check::new(prefix);
        c.positive(
            "motor_constant_v_s_per_rad",
            self.motor_constant_v_s_per_rad,
        );
        c.non_negative("armature_resistance_ohm", self.armature_resistance_ohm);
        c.positive("armature_inductance_h", self.armature_inductance_h);
        c.positive("rotor_inertia_kg_m2", self.rotor_inertia_kg_m2);
        c.non_negative(
            "viscous_friction_n_m_s_per_rad",
            self.viscous_friction_n_m_s_per_rad,
        );
        c
    }
}

/// A validated DC motor (SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DcMotor {
    /// k, V·s/rad.
    pub k: f64,
    /// Ra, Ω.
    pub ra_ohm: f64,
    /// La, H.
    pub la_h: f64,
    /// Jm, kg·m².
    pub inertia_kg_m2: f64,
    /// Bm, N·m·s/rad.
    pub bm: f64,
}

impl DcMotor {
    /// Build from checked parameters.
    pub fn new(p: &DcMotorParams) -> Self {
        Self {
            k: p.motor_constant_v_s_per_rad,
            ra_ohm: p.armature_resistance_ohm,
            la_h: p.armature_inductance_h,
            inertia_kg_m2: p.rotor_inertia_kg_m2,
            bm: p.viscous_friction_n_m_s_per_rad,
        }
    }

    /// Back-EMF `vb = k·ω` — eq. (27).
    #[inline]
    pub fn back_emf<S: Real>(&self, omega: S) -> S {
        omega * self.k
    }

    /// Electromagnetic torque `TE = k·i` — eqs. (28), (31).
    #[inline]
    pub fn torque<S: Real>(&self, current_a: S) -> S {
        current_a * self.k
    }

    /// Armature current rate `di/dt = (V − Ra·i − k·ω)/La`.
    #[inline]
    pub fn current_rate<S: Real>(&self, voltage: S, current_a: S, omega: S) -> S {
        (voltage - current_a * self.ra_ohm - self.back_emf(omega)) / self.la_h
    }

    /// Shaft torque available to the load after viscous friction: `TE − Bm·ω`.
    #[inline]
    pub fn shaft_torque<S: Real>(&self, current_a: S, omega: S) -> S {
        self.torque(current_a) - omega * self.bm
    }
}
