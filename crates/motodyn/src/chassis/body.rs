//! Vehicle body: longitudinal motion, aerodynamic drag and quasi-static load transfer —
//! spec §3.7, paper eqs. (17)–(22).

use crate::error::Check;
use crate::units::km_h_to_m_s;
use serde::{Deserialize, Serialize};

/// Body parameters as written in scenario files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BodyParams {
    /// Vehicle mass m (rider included), kg.
    pub mass_kg: f64,
    /// Height h of the centre of gravity above the ground, m.
    pub cg_height_m: f64,
    /// Horizontal distance a from the CG to the front axle, m.
    pub cg_to_front_axle_m: f64,
    /// Horizontal distance b from the CG to the rear axle, m.
    pub cg_to_rear_axle_m: f64,
    /// Number n of wheels on each axle (1 for a motorcycle).
    pub wheels_per_axle: u32,
    /// Frontal area A, m².
    pub frontal_area_m2: f64,
    /// Drag coefficient Cd.
    pub drag_coefficient: f64,
    /// Air density ρ, kg/m³.
    pub air_density_kg_m3: f64,
    /// Gravitational acceleration g, m/s².
    pub gravity_m_s2: f64,
    /// Road grade β, degrees (uphill positive).
    pub grade_deg: f64,
    /// Headwind speed vw, km/h (positive blows against the vehicle).
    pub headwind_km_per_h: f64,
}

impl Default for BodyParams {
    /// The paper's values (spec §3.7) with the ICEM mass.
    fn default() -> Self {
        Self {
            mass_kg: 165.0,
            cg_height_m: 0.5,
            cg_to_front_axle_m: 1.4,
            cg_to_rear_axle_m: 1.6,
            wheels_per_axle: 1,
            frontal_area_m2: 3.0,
            drag_coefficient: 0.4,
            air_density_kg_m3: 1.18,
            gravity_m_s2: 9.81,
            grade_deg: 0.0,
            headwind_km_per_h: 0.0,
        }
    }
}

impl BodyParams {
    /// Check ranges (keys under `prefix`).
    pub fn check(&self, prefix: &str) -> Check {
        let mut c = Check::new(prefix);
        c.positive("mass_kg", self.mass_kg);
        c.non_negative("cg_height_m", self.cg_height_m);
        c.finite("cg_to_front_axle_m", self.cg_to_front_axle_m);
        c.finite("cg_to_rear_axle_m", self.cg_to_rear_axle_m);
        if self.cg_to_front_axle_m.is_finite() && self.cg_to_rear_axle_m.is_finite() {
            if self.cg_to_front_axle_m < 0.0 {
                c.fail(
                    "cg_to_front_axle_m",
                    self.cg_to_front_axle_m,
                    "a number >= 0 (CG behind the front axle)",
                );
            }
            if self.cg_to_rear_axle_m < 0.0 {
                c.fail(
                    "cg_to_rear_axle_m",
                    self.cg_to_rear_axle_m,
                    "a number >= 0 (CG ahead of the rear axle)",
                );
            }
            if self.cg_to_front_axle_m + self.cg_to_rear_axle_m <= 0.0 {
                c.fail(
                    "cg_to_rear_axle_m",
                    self.cg_to_rear_axle_m,
                    "a wheelbase cg_to_front_axle_m + cg_to_rear_axle_m > 0",
                );
            }
        }
        if !(1..=4).contains(&self.wheels_per_axle) {
            c.fail(
                "wheels_per_axle",
                self.wheels_per_axle,
                "an integer in [1, 4]",
            );
        }
        c.non_negative("frontal_area_m2", self.frontal_area_m2);
        c.non_negative("drag_coefficient", self.drag_coefficient);
        c.non_negative("air_density_kg_m3", self.air_density_kg_m3);
        c.positive("gravity_m_s2", self.gravity_m_s2);
        c.within("grade_deg", self.grade_deg, -45.0, 45.0);
        c.within("headwind_km_per_h", self.headwind_km_per_h, -400.0, 400.0);
        c
    }
}

/// Which axle, if any, has left the ground (spec §3.7).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LiftOff {
    /// Both wheels on the ground.
    #[default]
    None,
    /// Front wheel off the ground (wheelie).
    Front,
    /// Rear wheel off the ground (stoppie).
    Rear,
}

/// Solution of the load-transfer loop Fz ↔ Fx ↔ dvx/dt (spec §3.7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadTransfer {
    /// Normal load per front wheel, N.
    pub fz_front_n: f64,
    /// Normal load per rear wheel, N.
    pub fz_rear_n: f64,
    /// Ground force per front wheel, N.
    pub fx_front_n: f64,
    /// Ground force per rear wheel, N.
    pub fx_rear_n: f64,
    /// Longitudinal acceleration dvx/dt, m/s².
    pub accel_m_s2: f64,
    /// Lift-off state.
    pub lift_off: LiftOff,
}

/// A validated body (SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body {
    /// Mass, kg.
    pub mass_kg: f64,
    /// CG height, m.
    pub h_m: f64,
    /// CG to front axle, m.
    pub a_m: f64,
    /// CG to rear axle, m.
    pub b_m: f64,
    /// Wheels per axle.
    pub n: f64,
    /// ½·Cd·ρ·A, kg/m.
    pub drag_factor_kg_m: f64,
    /// g, m/s².
    pub g_m_s2: f64,
    /// Grade, rad.
    pub grade_rad: f64,
    /// Headwind, m/s.
    pub headwind_m_s: f64,
}

impl Body {
    /// Build from checked parameters.
    pub fn new(p: &BodyParams) -> Self {
        Self {
            mass_kg: p.mass_kg,
            h_m: p.cg_height_m,
            a_m: p.cg_to_front_axle_m,
            b_m: p.cg_to_rear_axle_m,
            n: p.wheels_per_axle as f64,
            drag_factor_kg_m: 0.5 * p.drag_coefficient * p.air_density_kg_m3 * p.frontal_area_m2,
            g_m_s2: p.gravity_m_s2,
            grade_rad: p.grade_deg.to_radians(),
            headwind_m_s: km_h_to_m_s(p.headwind_km_per_h),
        }
    }

    /// Aerodynamic drag `Fd = ½·Cd·ρ·A·(vx + vw)²·sgn(vx + vw)` — eq. (19) as corrected in spec §3.7.
    #[inline]
    pub fn drag_force(&self, vx: f64) -> f64 {
        let va = vx + self.headwind_m_s;
        self.drag_factor_kg_m * va * va.abs()
    }

    /// Grade resistance `m·g·sin β`, N.
    #[inline]
    pub fn grade_force(&self) -> f64 {
        self.mass_kg * self.g_m_s2 * self.grade_rad.sin()
    }

    /// Weight component normal to the road `W = m·g·cos β`, N.
    #[inline]
    pub fn normal_weight(&self) -> f64 {
        self.mass_kg * self.g_m_s2 * self.grade_rad.cos()
    }

    /// Normal loads per wheel from `S = Fd + m·g·sin β + m·dvx/dt` — eqs. (20)–(21) as
    /// corrected in spec §3.7 (`a` in the rear numerator), before any lift-off check.
    #[inline]
    pub fn normal_loads(&self, s: f64) -> (f64, f64) {
        let w = self.normal_weight();
        let den = self.n * (self.a_m + self.b_m);
        (
            (-self.h_m * s + self.b_m * w) / den,
            (self.h_m * s + self.a_m * w) / den,
        )
    }

    /// Solve the load-transfer loop exactly for load-independent friction coefficients
    /// `μf = Fxf/Fzf`, `μr = Fxr/Fzr` (spec §3.7 closed form
    /// `S = W·(μf·b + μr·a)/(a + b + h·(μf − μr))`), with wheel lift-off, and return the
    /// loads, forces and the acceleration from eq. (17)–(18). `lift` (`Front` when driving,
    /// `Rear` when braking) is the wheel that lifts when both cannot stay on the ground.
    #[inline]
    pub fn solve_load_transfer(
        &self,
        mu_front: f64,
        mu_rear: f64,
        drag_n: f64,
        prefer: LiftOff,
    ) -> LoadTransfer {
        let w = self.normal_weight();
        let (a, b, h) = (self.a_m, self.b_m, self.h_m);
        let den = a + b + h * (mu_front - mu_rear);
        let mut lift = LiftOff::None;
        let (mut fzf, mut fzr) = (0.0, 0.0);
        let on_ground = den > 0.0 && {
            let s = w * (mu_front * b + mu_rear * a) / den;
            (fzf, fzr) = self.normal_loads(s);
            fzf >= 0.0 && fzr >= 0.0
        };
        if !on_ground {
            // one wheel carries W. Which one is the assembly's `lift`: a driving motorcycle (no
            // brakes) can only lift its front, a braking one (no drive) only its rear. Choosing
            // from the slips instead is ill-posed: a wheel in the air keeps a kinematic slip, so
            // both one-wheel states can be consistent at once and the choice would flip back
            // and forth (no pitch dynamics in the quasi-static model of spec §3.7 to settle it).
            lift = prefer;
        }
        match lift {
            LiftOff::Front => {
                fzf = 0.0;
                fzr = w / self.n;
            }
            LiftOff::Rear => {
                fzf = w / self.n;
                fzr = 0.0;
            }
            LiftOff::None => {}
        }
        let fxf = if fzf > 0.0 { fzf * mu_front } else { 0.0 };
        let fxr = if fzr > 0.0 { fzr * mu_rear } else { 0.0 };
        let accel = (self.n * (fxf + fxr) - drag_n - self.grade_force()) / self.mass_kg;
        LoadTransfer {
            fz_front_n: fzf,
            fz_rear_n: fzr,
            fx_front_n: fxf,
            fx_rear_n: fxr,
            accel_m_s2: accel,
            lift_off: lift,
        }
    }
}
