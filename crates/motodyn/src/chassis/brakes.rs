//! Brakes with actuation dynamics and a slip-controlled ABS (docs/model.md §17, beyond the paper).

use super::tire::MagicFormula;
use crate::error::Check;
use crate::real::Real;
use serde::{Deserialize, Serialize};

/// Brake parameters as written in scenario files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BrakeParams {
    /// Largest friction torque of the front brake (per front wheel) at full lever, N·m.
    pub front_max_torque_n_m: f64,
    /// Largest friction torque of the rear brake (per rear wheel) at full pedal, N·m.
    pub rear_max_torque_n_m: f64,
    /// Time constant of the actuation (hydraulics, pad travel), s.
    pub actuation_time_constant_s: f64,
    /// Wheel speed below which the friction torque is proportional to the speed
    /// (regularised Coulomb friction that holds a stopped wheel), rad/s.
    pub hold_speed_rad_s: f64,
}

impl Default for BrakeParams {
    /// Strong enough to lock both wheels of the paper presets on dry tarmac.
    fn default() -> Self {
        Self {
            front_max_torque_n_m: 1200.0,
            rear_max_torque_n_m: 600.0,
            actuation_time_constant_s: 0.03,
            hold_speed_rad_s: 0.05,
        }
    }
}

impl BrakeParams {
    /// Check ranges (keys under `prefix`).
    pub fn check(&self, prefix: &str) -> Check {
        let mut c = Check::new(prefix);
        c.non_negative("front_max_torque_n_m", self.front_max_torque_n_m);
        c.non_negative("rear_max_torque_n_m", self.rear_max_torque_n_m);
        c.within(
            "actuation_time_constant_s",
            self.actuation_time_constant_s,
            1e-3,
            2.0,
        );
        c.within("hold_speed_rad_s", self.hold_speed_rad_s, 1e-4, 1.0);
        c
    }
}

/// ABS parameters as written in scenario files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AbsParams {
    /// Whether the motorcycle has ABS on the brakes a rider's schedule applies (`run`); the
    /// advisor's stops choose with and without ABS themselves.
    pub enabled: bool,
    /// Target braking slip as a fraction of the surface's peak-friction slip κ*.
    pub target_slip_fraction: f64,
    /// Gain of the slip controller, 1/s.
    pub gain_per_s: f64,
    /// Below this speed the controller hands back full brake (slip is meaningless), m/s.
    pub min_speed_m_s: f64,
}

impl Default for AbsParams {
    fn default() -> Self {
        Self {
            enabled: false,
            target_slip_fraction: 0.85,
            gain_per_s: 60.0,
            min_speed_m_s: 1.0,
        }
    }
}

impl AbsParams {
    /// Check ranges (keys under `prefix`).
    pub fn check(&self, prefix: &str) -> Check {
        let mut c = Check::new(prefix);
        c.within("target_slip_fraction", self.target_slip_fraction, 0.2, 1.5);
        c.within("gain_per_s", self.gain_per_s, 1.0, 1e4);
        c.within("min_speed_m_s", self.min_speed_m_s, 0.0, 10.0);
        c
    }
}

/// The rider's emergency-stop manoeuvre as written in scenario files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ManoeuvreParams {
    /// Perception–reaction time between seeing the hazard and touching the brakes, s.
    pub reaction_time_s: f64,
    /// Time the rider takes to pull the lever from 0 to `brake_level`, s.
    pub lever_ramp_s: f64,
    /// Lever level held, fraction of the full brake torque.
    pub brake_level: f64,
    /// In a curve, brake no harder than leaves the rear tire this share of its grip for the
    /// turn (0: the full `brake_level` whatever the curve, and a slide if the rear cannot hold
    /// its share; `docs/model.md` §10).
    pub curve_grip_use: f64,
}

impl Default for ManoeuvreParams {
    fn default() -> Self {
        Self {
            reaction_time_s: 1.0,
            lever_ramp_s: 0.2,
            brake_level: 1.0,
            curve_grip_use: 0.0,
        }
    }
}

impl ManoeuvreParams {
    /// Check ranges (keys under `prefix`).
    pub fn check(&self, prefix: &str) -> Check {
        let mut c = Check::new(prefix);
        c.within("reaction_time_s", self.reaction_time_s, 0.0, 10.0);
        c.within("lever_ramp_s", self.lever_ramp_s, 0.0, 5.0);
        c.within("brake_level", self.brake_level, 0.0, 1.0);
        c.within("curve_grip_use", self.curve_grip_use, 0.0, 1.0);
        c
    }
}

/// Validated brakes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Brakes {
    /// Front capacity, N·m.
    pub front_max_n_m: f64,
    /// Rear capacity, N·m.
    pub rear_max_n_m: f64,
    /// Actuation time constant, s.
    pub tau_s: f64,
    /// Hold speed, rad/s.
    pub hold_speed: f64,
}

impl Brakes {
    /// Build from checked parameters.
    pub fn new(p: &BrakeParams) -> Self {
        Self {
            front_max_n_m: p.front_max_torque_n_m,
            rear_max_n_m: p.rear_max_torque_n_m,
            tau_s: p.actuation_time_constant_s,
            hold_speed: p.hold_speed_rad_s,
        }
    }

    /// Friction torque opposing a wheel turning at `omega` for a capacity `cap` (N·m):
    /// `cap·tanh(ω/ω_hold)`. Continuous, so a stopped wheel is held (it creeps at most at
    /// `ω_hold·atanh(T/cap)` under a torque T < cap) instead of chattering.
    #[inline]
    pub fn friction_torque<S: Real>(&self, cap: S, omega: S) -> S {
        cap * (omega / self.hold_speed).tanh()
    }

    /// Actuation lag `dp/dt = (lever − p)/τ`.
    #[inline]
    pub fn actuation_rate<S: Real>(&self, p: S, lever: S) -> S {
        (lever - p) / self.tau_s
    }
}

/// Validated ABS for one surface: the target slip comes from the tire law's own peak.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Abs {
    /// Target (negative) braking slip.
    pub target_slip: f64,
    /// Magnitude of the peak-friction slip κ*.
    pub peak_slip: f64,
    /// Gain, 1/s.
    pub gain: f64,
    /// Minimum speed, m/s.
    pub min_speed: f64,
}

impl Abs {
    /// ABS tuned to `surface` (peak found from the Magic Formula, not per surface by hand).
    /// The Magic Formula is odd in κ, so the braking peak is at −κ*.
    pub fn new(p: &AbsParams, surface: &MagicFormula) -> Self {
        Self::from_peak(p, surface.peak().0)
    }

    /// ABS for a surface whose peak-friction slip is `k_peak` (found once per route segment).
    #[inline]
    pub fn from_peak(p: &AbsParams, k_peak: f64) -> Self {
        Self {
            target_slip: -p.target_slip_fraction * k_peak,
            peak_slip: k_peak,
            gain: p.gain_per_s,
            min_speed: p.min_speed_m_s,
        }
    }

    /// Rate of the brake modulation `m ∈ [0, 1]` of one wheel: integral action on the slip
    /// error `e = (κ − κ_target)/κ*`, `dm/dt = G·e·(1 − m)` when the wheel has slip to spare
    /// (e > 0) and `G·e·m` when it slips too much (e < 0), so m stays in [0, 1] without
    /// clamping. Below `min_speed` the modulation returns to full brake.
    #[inline]
    pub fn modulation_rate<S: Real>(&self, m: S, slip: S, vx: S) -> S {
        if vx.re().abs() < self.min_speed {
            return m.sub_from(1.0) * self.gain;
        }
        let e = (slip - self.target_slip) / self.peak_slip;
        if e.re() > 0.0 {
            e * self.gain * m.sub_from(1.0)
        } else {
            e * self.gain * m
        }
    }
}
