//! The emergency-stop assembly (spec §7): the rolling chassis with both brakes, the
//! actuation lag, and the optional ABS, the driveline disengaged (the rider declutches, the
//! EM controller freewheels), so the stop is decided by brakes, tires, load transfer and drag.

use super::ModelParams;
use crate::chassis::body::{Body, LiftOff};
use crate::chassis::brakes::{Abs, Brakes};
use crate::chassis::contact::{contact, Motion};
use crate::chassis::tire::{MagicFormula, Tire};
use crate::solver::{OdeSystem, MAX_STATES};

/// Energy accumulators of the stop, in this order after the position.
pub const STOP_ENERGY_NAMES: [&str; 5] =
    ["drag", "grade", "tire_slip", "rolling_resistance", "brakes"];

/// A motorcycle braking from speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrakingVehicle {
    /// Body.
    pub body: Body,
    /// Tire.
    pub tire: Tire,
    /// Surface.
    pub surface: MagicFormula,
    /// Brakes.
    pub brakes: Brakes,
    /// ABS (None: without).
    pub abs: Option<Abs>,
    /// Lever ramp time, s.
    pub lever_ramp_s: f64,
    /// Lever level.
    pub brake_level: f64,
    /// Number of dynamic states.
    pub dyn_dim: usize,
    /// Total states.
    pub dim: usize,
    abs_at: usize,
    lag_at: Option<usize>,
    x_at: usize,
}

/// State indices of the braking assembly.
pub mod idx {
    /// Front wheel speed.
    pub const OMEGA_FRONT: usize = 0;
    /// Rear wheel speed.
    pub const OMEGA_REAR: usize = 1;
    /// Vehicle speed.
    pub const VX: usize = 2;
    /// Brake actuation level.
    pub const ACTUATION: usize = 3;
}

/// What is observable during a stop.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StopObservables {
    /// Speed, m/s.
    pub vx_m_s: f64,
    /// Acceleration, m/s² (negative when braking).
    pub accel_m_s2: f64,
    /// Position, m.
    pub x_m: f64,
    /// Front slip.
    pub slip_front: f64,
    /// Rear slip.
    pub slip_rear: f64,
    /// Front load, N.
    pub fz_front_n: f64,
    /// Rear load, N.
    pub fz_rear_n: f64,
    /// Lift-off.
    pub lift_off: LiftOff,
    /// Brake torque front, N·m.
    pub brake_front_n_m: f64,
    /// Brake torque rear, N·m.
    pub brake_rear_n_m: f64,
    /// Kinetic energy of body and wheels, J.
    pub kinetic_j: f64,
}

impl BrakingVehicle {
    /// Build from a full parameter set (which must have passed `ModelParams::check`).
    pub fn new(p: &ModelParams, with_abs: bool) -> Self {
        let surface = p.surface.coefficients;
        let tire = Tire::new(&p.tire);
        let abs = with_abs.then(|| Abs::new(&p.abs, &surface));
        let mut n = 4;
        let abs_at = n;
        if abs.is_some() {
            n += 2;
        }
        let lag_at = tire.relaxation_m.map(|_| {
            n += 2;
            n - 2
        });
        let dyn_dim = n;
        Self {
            body: Body::new(&p.body),
            tire,
            surface,
            brakes: Brakes::new(&p.brakes),
            abs,
            lever_ramp_s: p.manoeuvre.lever_ramp_s,
            brake_level: p.manoeuvre.brake_level,
            dyn_dim,
            dim: dyn_dim + 1 + STOP_ENERGY_NAMES.len(),
            abs_at,
            lag_at,
            x_at: dyn_dim,
        }
    }

    /// State at brake onset: cruising at `v` m/s with free-rolling wheels, brakes released.
    pub fn initial_state(&self, v: f64) -> Vec<f64> {
        let mut y = vec![0.0; self.dim];
        y[idx::OMEGA_FRONT] = v / self.tire.radius_m;
        y[idx::OMEGA_REAR] = v / self.tire.radius_m;
        y[idx::VX] = v;
        if self.abs.is_some() {
            y[self.abs_at] = 1.0;
            y[self.abs_at + 1] = 1.0;
        }
        y
    }

    /// Lever position at time `t` after brake onset.
    #[inline]
    pub fn lever(&self, t: f64) -> f64 {
        if self.lever_ramp_s <= 0.0 {
            self.brake_level
        } else {
            self.brake_level * (t / self.lever_ramp_s).clamp(0.0, 1.0)
        }
    }

    /// Evaluate at `(t, y)`: fill `dy` if given, return the observables.
    #[inline]
    pub fn evaluate(&self, t: f64, y: &[f64], dy: Option<&mut [f64]>) -> StopObservables {
        let (wf, wr, vx, p) = (
            y[idx::OMEGA_FRONT],
            y[idx::OMEGA_REAR],
            y[idx::VX],
            y[idx::ACTUATION],
        );
        let lag = self.lag_at.map(|i| (y[i], y[i + 1]));
        let c = contact(
            &self.body,
            &self.tire,
            &self.surface,
            Motion {
                vx,
                omega_front: wf,
                omega_rear: wr,
                lagged: lag,
            },
            LiftOff::Rear,
        );
        let (mf, mr) = match self.abs {
            Some(_) => (y[self.abs_at], y[self.abs_at + 1]),
            None => (1.0, 1.0),
        };
        let tbf = self
            .brakes
            .friction_torque(p * mf * self.brakes.front_max_n_m, wf);
        let tbr = self
            .brakes
            .friction_torque(p * mr * self.brakes.rear_max_n_m, wr);
        let n = self.body.n;
        let jw = self.tire.inertia_kg_m2;
        let obs = StopObservables {
            vx_m_s: vx,
            accel_m_s2: c.lt.accel_m_s2,
            x_m: y[self.x_at],
            slip_front: c.slip_front,
            slip_rear: c.slip_rear,
            fz_front_n: c.lt.fz_front_n,
            fz_rear_n: c.lt.fz_rear_n,
            lift_off: c.lt.lift_off,
            brake_front_n_m: tbf,
            brake_rear_n_m: tbr,
            kinetic_j: 0.5 * self.body.mass_kg * vx * vx + 0.5 * n * jw * (wf * wf + wr * wr),
        };
        if let Some(dy) = dy {
            let mut d = [0.0; MAX_STATES];
            d[idx::OMEGA_FRONT] = (-c.load_front(&self.tire) - tbf) / jw;
            d[idx::OMEGA_REAR] = (-c.load_rear(&self.tire) - tbr) / jw;
            d[idx::VX] = c.lt.accel_m_s2;
            d[idx::ACTUATION] = self.brakes.actuation_rate(p, self.lever(t));
            if let Some(abs) = &self.abs {
                d[self.abs_at] = abs.modulation_rate(mf, c.slip_front, vx);
                d[self.abs_at + 1] = abs.modulation_rate(mr, c.slip_rear, vx);
            }
            if let Some(i) = self.lag_at {
                d[i] = self.tire.lagged_slip_rate(y[i], wf, vx);
                d[i + 1] = self.tire.lagged_slip_rate(y[i + 1], wr, vx);
            }
            let e = self.x_at + 1;
            d[self.x_at] = vx;
            d[e] = c.drag_n * vx;
            d[e + 1] = self.body.grade_force() * vx;
            d[e + 2] = c.slip_power(&self.body, &self.tire, wf, wr, vx);
            d[e + 3] = c.rolling_power(&self.body, wf, wr);
            d[e + 4] = n * (tbf * wf + tbr * wr);
            dy.copy_from_slice(&d[..self.dim]);
        }
        obs
    }

    /// Energy accumulators in `y`.
    pub fn energies<'a>(&self, y: &'a [f64]) -> &'a [f64] {
        &y[self.x_at + 1..self.x_at + 1 + STOP_ENERGY_NAMES.len()]
    }
}

impl OdeSystem for BrakingVehicle {
    fn dyn_dim(&self) -> usize {
        self.dyn_dim
    }
    fn dim(&self) -> usize {
        self.dim
    }
    #[inline]
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        self.evaluate(t, y, Some(dy));
    }
    fn autonomous(&self) -> bool {
        false
    }
    fn scale(&self, i: usize) -> f64 {
        if i < 3 || i == self.x_at {
            1.0
        } else if i < self.dyn_dim {
            0.1
        } else {
            10.0
        }
    }
}
