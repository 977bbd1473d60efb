//! Open differential — docs/model.md §7, paper eq. (16).

use crate::error::Check;
use crate::real::Real;
use serde::{Deserialize, Serialize};

/// Differential parameters as written in scenario files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DifferentialParams {
    /// Carrier-to-driveshaft ratio gD (also the final-drive ratio of the `rear`/`front` layouts).
    pub ratio: f64,
}

impl Default for DifferentialParams {
    /// gD = 4, the Simscape default (docs/model.md §7).
    fn default() -> Self {
        Self { ratio: 4.0 }
    }
}

impl DifferentialParams {
    /// Check ranges (keys under `prefix`).
    pub fn check(&self, prefix: &str) -> Check {
        let mut c = Check::new(prefix);
        c.within("ratio", self.ratio, 1e-3, 1e3);
        c
    }
}

/// A validated open differential.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Differential {
    /// gD.
    pub ratio: f64,
}

impl Differential {
    /// Build from checked parameters.
    pub fn new(p: &DifferentialParams) -> Self {
        Self { ratio: p.ratio }
    }

    /// Driveshaft speed `ωD = gD·(ωS1 + ωS2)/2` — eq. (16).
    #[inline]
    pub fn input_speed(&self, omega_s1: f64, omega_s2: f64) -> f64 {
        0.5 * self.ratio * (omega_s1 + omega_s2)
    }

    /// Torque on each side shaft for driveshaft torque `t_d`: `gD·TD/2` (ideal) — docs/model.md §7.
    #[inline]
    pub fn side_torque(&self, t_d: f64) -> f64 {
        0.5 * self.ratio * t_d
    }
}

/// Speed of the standstill regularisation of a final drive's efficiency, rad/s (driveshaft).
pub const FINAL_DRIVE_EFFICIENCY_REFERENCE_SPEED_RAD_S: f64 = 1.0;

/// The final drive of every layout (`docs/model.md` §Final drive): driveshaft speed
/// `ωD = cf·ωf + cr·ωr` and axle torques `(cf·TD, cr·TD)`. The open differential is
/// `cf = cr = gD/2` (eq. 16, built from [`Differential`] so that its laws are the ones that
/// run); a single driven wheel is `gD` on that axle and 0 on the other; a chain is `gC` on
/// the rear axle with its efficiency η on the wheel torques.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FinalDrive {
    /// Coefficient of the front axle.
    pub cf: f64,
    /// Coefficient of the rear axle.
    pub cr: f64,
    /// Efficiency η of the stage (1: ideal).
    pub efficiency: f64,
}

impl FinalDrive {
    /// Both wheels through the open differential.
    pub fn open_differential(d: &Differential) -> Self {
        let c = d.side_torque(1.0);
        Self {
            cf: c,
            cr: c,
            efficiency: 1.0,
        }
    }

    /// One driven wheel (`front = true`: the front one) through a final drive of ratio `g`.
    pub fn single(g: f64, front: bool) -> Self {
        if front {
            Self {
                cf: g,
                cr: 0.0,
                efficiency: 1.0,
            }
        } else {
            Self {
                cf: 0.0,
                cr: g,
                efficiency: 1.0,
            }
        }
    }

    /// The rear wheel through a chain.
    pub fn chain(c: &crate::powertrain::chain::Chain) -> Self {
        Self {
            cf: 0.0,
            cr: c.ratio,
            efficiency: c.efficiency,
        }
    }

    /// Driveshaft speed `ωD = cf·ωf + cr·ωr`.
    #[inline]
    pub fn input_speed<S: Real>(&self, omega_f: S, omega_r: S) -> S {
        omega_f * self.cf + omega_r * self.cr
    }

    /// Torques on the front and rear axle for driveshaft torque `t_d` (ideal stage).
    #[inline]
    pub fn axle_torques<S: Real>(&self, t_d: S) -> (S, S) {
        (t_d * self.cf, t_d * self.cr)
    }

    /// Torques on the axles for driveshaft torque `t_d` at driveshaft speed `ω_d` through a
    /// stage of efficiency η (docs/model.md §7 chain): the mesh friction takes
    /// `(1 − η)·|TD|` against the motion, regularised at standstill,
    /// `T = TD − (1 − η)·|TD|·tanh(ωD/ωη)` on the driveshaft side (ωη =
    /// [`FINAL_DRIVE_EFFICIENCY_REFERENCE_SPEED_RAD_S`]), then `(cf·T, cr·T)`. Driving
    /// (`TD, ωD > 0`) the wheels get `η·c·TD`; braking back they supply `(2 − η)·c·|TD|`; the loss
    /// `(1 − η)·|TD·ωD|·tanh(|ωD|/ωη)` is never negative and vanishes at rest, and the torque is
    /// continuous through `ωD = 0` (a switch between η and 1/η there would make a wheel stick).
    #[inline]
    pub fn wheel_torques<S: Real>(&self, t_d: S, omega_d: S) -> (S, S) {
        if self.efficiency == 1.0 {
            return self.axle_torques(t_d);
        }
        let friction = t_d.abs()
            * (1.0 - self.efficiency)
            * (omega_d / FINAL_DRIVE_EFFICIENCY_REFERENCE_SPEED_RAD_S).tanh();
        self.axle_torques(t_d - friction)
    }
}
