//! The assemblies of spec §4: the ICE motorcycle (ICEM) and the electric motorcycle (EM).
//! The assembly owns the state vector and writes the balance equations; the components it
//! calls are pure constitutive laws.

pub mod braking;
pub mod driveline;
mod params;
mod state;

pub use driveline::{DriveLayout, Driveline};
pub use params::{InitialCondition, ModelParams, PowertrainKind};
pub use state::StateIndex;

use crate::chassis::body::{Body, LiftOff};
use crate::chassis::contact::{contact, Motion};
use crate::chassis::tire::{MagicFormula, Tire};
use crate::error::ParamErrors;
use crate::powertrain::battery::Battery;
use crate::powertrain::damper::{Damper, DamperPlacement};
use crate::powertrain::dc_motor::DcMotor;
use crate::powertrain::engine::Engine;
use crate::powertrain::gear::Gear;
use crate::powertrain::h_bridge::HBridge;
use crate::powertrain::pwm::Pwm;
use crate::powertrain::torque_converter::TorqueConverter;
use crate::solver::OdeSystem;
use crate::units::rpm_to_rad_s;

/// The prime mover and what feeds it.
// The ICEM variant carries the converter tables inline so that the whole vehicle is `Copy`
// and the right-hand side never touches the heap; the size difference is intended.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Powertrain {
    /// Generic engine → torque converter (→ simple gear in the driveline).
    Icem {
        /// Engine.
        engine: Engine,
        /// Torque converter.
        converter: TorqueConverter,
        /// Initial engine speed, rad/s.
        initial_speed: f64,
        /// Initial throttle.
        initial_throttle: f64,
    },
    /// Battery → PWM → H-bridge → DC motor (→ gearbox in the driveline).
    Em {
        /// Battery.
        battery: Battery,
        /// PWM.
        pwm: Pwm,
        /// H-bridge.
        bridge: HBridge,
        /// Motor.
        motor: DcMotor,
        /// Initial state of charge.
        initial_soc: f64,
    },
}

/// Everything observable at one instant (all SI), computed by the same code as the
/// right-hand side.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Observables {
    /// Position, m.
    pub x_m: f64,
    /// Speed, m/s.
    pub vx_m_s: f64,
    /// Acceleration, m/s².
    pub accel_m_s2: f64,
    /// Front wheel speed, rad/s.
    pub omega_front: f64,
    /// Rear wheel speed, rad/s.
    pub omega_rear: f64,
    /// Front slip ratio (kinematic).
    pub slip_front: f64,
    /// Rear slip ratio (kinematic).
    pub slip_rear: f64,
    /// Normal load per front wheel, N.
    pub fz_front_n: f64,
    /// Normal load per rear wheel, N.
    pub fz_rear_n: f64,
    /// Ground force per front wheel, N.
    pub fx_front_n: f64,
    /// Ground force per rear wheel, N.
    pub fx_rear_n: f64,
    /// Drag, N.
    pub drag_n: f64,
    /// Engine or motor speed, rad/s.
    pub prime_speed: f64,
    /// Engine or motor torque, N·m.
    pub prime_torque_n_m: f64,
    /// Throttle (ICEM) or duty (EM).
    pub throttle: f64,
    /// Turbine speed (ICEM), rad/s.
    pub turbine_speed: f64,
    /// Torque-converter speed ratio ωT/ωI (ICEM).
    pub converter_speed_ratio: f64,
    /// Battery state of charge (EM).
    pub soc: f64,
    /// Motor current (EM), A.
    pub current_a: f64,
    /// Battery terminal voltage (EM), V.
    pub terminal_voltage_v: f64,
    /// Source power: engine shaft power or battery chemical power `V(x)·ib`, W.
    pub source_power_w: f64,
    /// Power into the gear stage (turbine output or motor shaft), W.
    pub gear_input_power_w: f64,
    /// Power into the final drive, W.
    pub final_drive_power_w: f64,
    /// Traction power at the ground `n·(Fxf + Fxr)·vx`, W.
    pub traction_power_w: f64,
    /// Lift-off state.
    pub lift_off: LiftOff,
    /// Kinetic energy of the body and every rotating inertia (+ ½La·i² for the EM), J.
    pub stored_energy_j: f64,
}

/// Energy accumulators (quadrature states), in this order after the position.
pub const ENERGY_NAMES: [&str; 9] = [
    "source",
    "drag",
    "grade",
    "tire_slip",
    "converter",
    "damper",
    "gear",
    "rolling_resistance",
    "electrical_and_friction",
];

/// A validated, ready-to-integrate motorcycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vehicle {
    /// Prime mover.
    pub powertrain: Powertrain,
    /// Driveline.
    pub driveline: Driveline,
    /// Body.
    pub body: Body,
    /// Tire (both wheels).
    pub tire: Tire,
    /// Road surface.
    pub surface: MagicFormula,
    /// Layout.
    pub layout: DriveLayout,
    /// Initial condition.
    pub initial_condition: InitialCondition,
    /// Throttle command (constant).
    pub throttle_command: f64,
    /// State indices.
    pub idx: StateIndex,
}

impl Vehicle {
    /// Validate `p` and build the vehicle; all problems are reported at once.
    pub fn new(p: &ModelParams) -> Result<Self, ParamErrors> {
        p.check().finish()?;
        let tire = Tire::new(&p.tire);
        let body = Body::new(&p.body);
        let damper = Damper::new(&p.damper);
        let gd = p.differential.ratio;
        let (cf, cr) = match p.layout {
            DriveLayout::Differential => (0.5 * gd, 0.5 * gd),
            DriveLayout::Rear => (0.0, gd),
            DriveLayout::Front => (gd, 0.0),
        };
        let (powertrain, gear, prime_inertia) = match p.powertrain {
            PowertrainKind::Icem => {
                let converter = TorqueConverter::new(&p.torque_converter);
                (
                    Powertrain::Icem {
                        engine: Engine::new(&p.engine),
                        converter,
                        initial_speed: rpm_to_rad_s(p.engine.initial_speed_rpm),
                        initial_throttle: p.engine.initial_throttle,
                    },
                    Gear::new(&p.gear),
                    converter.turbine_inertia_kg_m2,
                )
            }
            PowertrainKind::Em => {
                let motor = DcMotor::new(&p.motor);
                (
                    Powertrain::Em {
                        battery: Battery::new(&p.battery),
                        pwm: Pwm::new(&p.pwm),
                        bridge: HBridge::new(&p.h_bridge),
                        motor,
                        initial_soc: p.battery.initial_soc,
                    },
                    Gear::new(&p.gearbox),
                    motor.inertia_kg_m2,
                )
            }
        };
        let driveline = Driveline {
            gear,
            damper,
            cf,
            cr,
            prime_inertia_kg_m2: prime_inertia,
            wheel_inertia_kg_m2: tire.inertia_kg_m2,
            n: body.n,
        };
        let has_throttle_state =
            matches!(powertrain, Powertrain::Icem { engine, .. } if engine.tau_s > 0.0);
        let idx = StateIndex::new(
            p.powertrain,
            has_throttle_state,
            damper.placement == DamperPlacement::Series,
            tire.relaxation_m.is_some(),
        );
        Ok(Self {
            powertrain,
            driveline,
            body,
            tire,
            surface: p.surface.coefficients,
            layout: p.layout,
            initial_condition: p.initial_condition,
            throttle_command: p.throttle,
            idx,
        })
    }

    /// Initial state vector (spec §4 initial conditions); energies start at zero.
    pub fn initial_state(&self) -> Vec<f64> {
        let ix = &self.idx;
        let mut y = vec![0.0; ix.dim];
        match self.powertrain {
            Powertrain::Icem {
                initial_speed,
                initial_throttle,
                ..
            } => {
                if let Some(i) = ix.throttle {
                    y[i] = initial_throttle;
                }
                y[ix.engine.unwrap()] = initial_speed;
                if self.initial_condition == InitialCondition::Paper {
                    // turbine at the engine speed, the driven wheels at the speed the ratios give
                    let wd = initial_speed / self.driveline.gear.ratio;
                    let gd = self.driveline.cf + self.driveline.cr;
                    if self.driveline.cf > 0.0 {
                        y[ix.omega_front] = wd / gd;
                    }
                    if self.driveline.cr > 0.0 {
                        y[ix.omega_rear] = wd / gd;
                    }
                    if let Some(i) = ix.prime {
                        y[i] = initial_speed;
                    }
                }
            }
            Powertrain::Em {
                battery,
                initial_soc,
                ..
            } => {
                y[ix.charge.unwrap()] = initial_soc * battery.capacity_c;
            }
        }
        y
    }

    /// Evaluate the model at state `y`: fill `dy` (if given) and return every observable.
    #[inline]
    pub fn evaluate(&self, y: &[f64], dy: Option<&mut [f64]>) -> Observables {
        let ix = &self.idx;
        let dl = &self.driveline;
        let vx = y[ix.vx];
        let wf = y[ix.omega_front];
        let wr = y[ix.omega_rear];
        let tire = &self.tire;
        let lag = match (ix.lag_front, ix.lag_rear) {
            (Some(a), Some(b)) => Some((y[a], y[b])),
            _ => None,
        };
        let c = contact(
            &self.body,
            tire,
            &self.surface,
            Motion {
                vx,
                omega_front: wf,
                omega_rear: wr,
                lagged: lag,
            },
            LiftOff::Front,
        );
        let (lt, drag) = (c.lt, c.drag_n);
        let (kf, kr) = (c.slip_front, c.slip_rear);
        let load_f = c.load_front(tire);
        let load_r = c.load_rear(tire);

        let mut obs = Observables {
            x_m: y[ix.x],
            vx_m_s: vx,
            accel_m_s2: lt.accel_m_s2,
            omega_front: wf,
            omega_rear: wr,
            slip_front: kf,
            slip_rear: kr,
            fz_front_n: lt.fz_front_n,
            fz_rear_n: lt.fz_rear_n,
            fx_front_n: lt.fx_front_n,
            fx_rear_n: lt.fx_rear_n,
            drag_n: drag,
            lift_off: lt.lift_off,
            ..Default::default()
        };
        let n = self.body.n;
        let mut d = [0.0; crate::solver::MAX_STATES];
        let omega_p_rigid = dl.rigid_prime_speed(wf, wr);
        let omega_p = ix.prime.map_or(omega_p_rigid, |i| y[i]);
        let mut ke = 0.5 * self.body.mass_kg * vx * vx
            + 0.5 * n * tire.inertia_kg_m2 * (wf * wf + wr * wr)
            + 0.5 * dl.prime_inertia_kg_m2 * omega_p * omega_p;
        let (resp, p_source, p_conv_loss, p_elec) = match self.powertrain {
            Powertrain::Icem {
                engine, converter, ..
            } => {
                let u = ix.throttle.map_or(self.throttle_command, |i| y[i]);
                let we = y[ix.engine.unwrap()];
                let te = engine.torque(we, u);
                let ct = converter.torques(we, omega_p);
                let resp = dl.respond(ct.turbine_n_m, omega_p, wf, wr, load_f, load_r);
                if let Some(i) = ix.throttle {
                    d[i] = engine.throttle_rate(u, self.throttle_command);
                }
                let j_engine = engine.inertia_kg_m2 + converter.impeller_inertia_kg_m2;
                d[ix.engine.unwrap()] = (te - ct.impeller_n_m) / j_engine;
                ke += 0.5 * j_engine * we * we;
                obs.prime_speed = we;
                obs.prime_torque_n_m = te;
                obs.throttle = u;
                obs.turbine_speed = omega_p;
                obs.converter_speed_ratio = ct.speed_ratio;
                obs.gear_input_power_w = ct.turbine_n_m * omega_p;
                (
                    resp,
                    te * we,
                    ct.impeller_n_m * we - ct.turbine_n_m * omega_p,
                    0.0,
                )
            }
            Powertrain::Em {
                battery,
                pwm,
                bridge,
                motor,
                ..
            } => {
                let i = y[ix.current.unwrap()];
                let soc = battery.soc(y[ix.charge.unwrap()]);
                let duty = pwm.duty(pwm.reference_voltage(self.throttle_command));
                let ib = bridge.input_current(duty, i);
                let v_oc = battery.open_circuit_voltage(soc);
                let v_term = battery.terminal_voltage(soc, ib);
                let v_out = bridge.output_voltage(duty, v_term, i);
                let t_shaft = motor.shaft_torque(i, omega_p);
                let resp = dl.respond(t_shaft, omega_p, wf, wr, load_f, load_r);
                d[ix.current.unwrap()] = motor.current_rate(v_out, i, omega_p);
                d[ix.charge.unwrap()] = -ib;
                ke += 0.5 * motor.la_h * i * i;
                obs.prime_speed = omega_p;
                obs.prime_torque_n_m = motor.torque(i);
                obs.throttle = duty;
                obs.soc = soc;
                obs.current_a = i;
                obs.terminal_voltage_v = v_term;
                obs.gear_input_power_w = t_shaft * omega_p;
                let p_elec = battery.resistance_ohm * ib * ib
                    + bridge.on_resistance_ohm * i * i
                    + motor.ra_ohm * i * i
                    + motor.bm * omega_p * omega_p;
                (resp, v_oc * ib, 0.0, p_elec)
            }
        };
        obs.stored_energy_j = ke;
        obs.final_drive_power_w = resp.final_drive_torque_n_m * resp.final_drive_speed;
        obs.traction_power_w = n * (lt.fx_front_n + lt.fx_rear_n) * vx;
        if let Some(dy) = dy {
            if let Some(i) = ix.prime {
                d[i] = resp.prime_accel;
            }
            d[ix.omega_front] = resp.front_accel;
            d[ix.omega_rear] = resp.rear_accel;
            d[ix.vx] = lt.accel_m_s2;
            if let (Some(a), Some(b)) = (ix.lag_front, ix.lag_rear) {
                d[a] = tire.lagged_slip_rate(y[a], wf, vx);
                d[b] = tire.lagged_slip_rate(y[b], wr, vx);
            }
            d[ix.x] = vx;
            let e = ix.energy;
            d[e] = p_source;
            d[e + 1] = drag * vx;
            d[e + 2] = self.body.grade_force() * vx;
            d[e + 3] = c.slip_power(&self.body, tire, wf, wr, vx);
            d[e + 4] = p_conv_loss;
            d[e + 5] = resp.damper_loss_w;
            d[e + 6] = resp.gear_loss_w;
            d[e + 7] = c.rolling_power(&self.body, wf, wr);
            d[e + 8] = p_elec;
            dy.copy_from_slice(&d[..ix.dim]);
        }
        obs.source_power_w = p_source;
        obs
    }
}

impl OdeSystem for Vehicle {
    fn dyn_dim(&self) -> usize {
        self.idx.dyn_dim
    }

    fn dim(&self) -> usize {
        self.idx.dim
    }

    #[inline]
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        self.evaluate(y, Some(dy));
    }

    fn scale(&self, i: usize) -> f64 {
        self.idx.scale[i]
    }
}
