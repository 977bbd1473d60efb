//! The vehicle assembly (`docs/model.md` §Assembly): one motorcycle — an ICE or electric
//! powertrain, the driveline, brakes on both wheels, the body and tires — driven by a
//! [`Rider`] on a [`Route`]. The assembly owns the state vector and writes the balance
//! equations `dy/dt = f(t, y, inputs)` in one function, [`Vehicle::evaluate`], which serves
//! the right-hand side, the event functions and the outputs; the components it calls are
//! pure constitutive laws, the same functions their unit tests check.
//!
//! Discrete state (the rider's phase, the segment under each contact point, which wheel is
//! in the air) lives in a [`Mode`], changed only at events located by the solver.

pub mod driveline;
pub mod hubs;
pub mod ledger;
mod params;
mod state;

pub use driveline::{DriveLayout, Driveline};
pub use ledger::{Entry, Ledger};
pub use params::{Coupling, ElectricDrive, InitialCondition, ModelParams, PowertrainKind};
pub use state::{Components, StateIndex};

use crate::chassis::body::{Body, LiftOff};
use crate::chassis::brakes::{Abs, AbsParams, Brakes};
use crate::chassis::contact::{contact, Contact, Ground, Motion};
use crate::chassis::cornering;
use crate::chassis::tire::{Tire, TireLaw};
use crate::error::{Check, ParamErrors};
use crate::powertrain::battery::Battery;
use crate::powertrain::chain::Chain;
use crate::powertrain::clutch::Clutch;
use crate::powertrain::cvt::Cvt;
use crate::powertrain::damper::{Damper, DamperPlacement};
use crate::powertrain::dc_motor::DcMotor;
use crate::powertrain::differential::{Differential, FinalDrive};
use crate::powertrain::engine::Engine;
use crate::powertrain::fuel::Fuel;
use crate::powertrain::gear::Gear;
use crate::powertrain::gearbox::Gearbox;
use crate::powertrain::h_bridge::HBridge;
use crate::powertrain::pmsm::Pmsm;
use crate::powertrain::pwm::Pwm;
use crate::powertrain::torque_converter::TorqueConverter;
use crate::real::{Dual, Real};
use crate::rider::cycle::{Commands, Situation};
use crate::rider::{Inputs, Rider, Trigger};
use crate::road::{Environment, Grade, RoadCondition, Route};
use crate::solver::{OdeSystem, MAX_DYN, MAX_STATES};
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
        /// Torque converter (the coupling unless `clutch` is given).
        converter: TorqueConverter,
        /// Friction clutch in place of the converter.
        clutch: Option<Clutch>,
        /// Fuel consumption (`None`: not modelled).
        fuel: Option<Fuel>,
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
    /// Battery → inverter → PMSM (→ gearbox in the driveline), with regeneration.
    Pmsm {
        /// Battery.
        battery: Battery,
        /// Machine with inverter.
        machine: Pmsm,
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
    /// Battery current ib (EM; discharge positive), A.
    pub battery_current_a: f64,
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
    /// Brake friction torque per front wheel, N·m.
    pub brake_front_n_m: f64,
    /// Brake friction torque per rear wheel, N·m.
    pub brake_rear_n_m: f64,
    /// The rider's commands.
    pub inputs: Inputs,
    /// Route segment under the front contact point, the centre of gravity, the rear contact point.
    pub segment: [usize; 3],
    /// Gear engaged (1 = first; 0 while a shift interrupts the drive; 1 without a gearbox).
    pub gear: f64,
    /// Fuel mass flow (ICEM with a fuel model), kg/s.
    pub fuel_rate_kg_s: f64,
    /// Ratio of the gear stage (the simple gear's, the engaged gearbox ratio, the CVT's).
    pub gear_ratio: f64,
    /// Lateral acceleration of the turn v²/R, m/s² (0 on a straight).
    pub lateral_accel_m_s2: f64,
    /// Lean angle of the steady turn, rad.
    pub lean_rad: f64,
    /// Share of the front tire's grip taken by its lateral force.
    pub lateral_use_front: f64,
    /// Same for the rear.
    pub lateral_use_rear: f64,
    /// Share of the front tire's grip taken by its lateral and longitudinal forces together,
    /// `√((Fx/Fp)² + (Fy/Fp)²)` (outputs only: 0 inside the right-hand side).
    pub friction_use_front: f64,
    /// Same for the rear.
    pub friction_use_rear: f64,
}

/// The discrete state between events.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mode {
    /// Which wheel is in the air.
    pub lift: LiftOff,
    /// Route segment under the front contact point, the centre of gravity, the rear contact.
    pub seg: [usize; 3],
    /// The rider's phase.
    pub phase: usize,
    /// When that phase began, s.
    pub phase_start_s: f64,
    /// Gear index of the gearbox (0 = first; 0 without a gearbox).
    pub gear: usize,
    /// End of the shift in progress, s: until then the drive is interrupted (`None`: not
    /// shifting).
    pub shift_end_s: Option<f64>,
    /// End of the rider's input ramp in progress (a brake ramp or a lever let-in), s: until
    /// then the inputs depend on time, and there they have a kink, so it is a time trigger
    /// (`None`: no ramp runs).
    pub ramp_end_s: Option<f64>,
    /// Whether the last shift (in progress or ended) went down a gear: as it engages, the
    /// schedule reads its downshift line ([`Vehicle::shift_on`]).
    pub downshift: bool,
    /// The piece of the torque converter's law the integration is on (between two of its
    /// kinks, `docs/model.md` §6.1; 0 without a converter).
    pub converter: usize,
    /// The piece of the engine's speed window the integration is on (between two of its
    /// kinks, `docs/model.md` §5.1; 0 without an engine).
    pub window: usize,
}

/// What the shift schedule reads ([`Vehicle::schedule_reads`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Reads {
    /// The engine's speed (the drive connected, the lever released).
    Engine,
    /// The clutch hub's speed (a lever clutch pulled).
    Hub,
}

/// How the vehicle is set up beyond its parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Setup {
    /// The rider.
    pub rider: Rider,
    /// The route (`None`: the uniform road of the parameters' surface and grade).
    pub route: Option<Route>,
    /// ABS on the brakes.
    pub abs: bool,
    /// The tire's force law.
    pub tire_law: TireLaw,
}

impl Setup {
    /// The rules between the setup and the parameters (keys as in scenario files): a rider who
    /// reconnects the drive needs the series damper, and the tire law's own ranges.
    /// `Vehicle::build` and the scenario parser both check them here.
    pub fn check(&self, p: &ModelParams) -> Check {
        let mut c = Check::new("");
        let clutch = p.powertrain == PowertrainKind::Icem && p.coupling == Coupling::Clutch;
        if p.damper.placement == DamperPlacement::Ground && self.rider.reconnects() && !clutch {
            c.fail(
                "damper.placement",
                "\"ground\"",
                "placement = \"series\" for a rider who reconnects the drive (a rigid shaft cannot be reconnected at unequal speeds without a clutch model)",
            );
        }
        c.absorb(self.tire_law.check("tire_law"));
        // a gear the rider selects must be one the gearbox has; a lever let in slowly needs
        // a lever clutch (elsewhere it would have no effect)
        let gears = p.transmission.ratios.len();
        let lever =
            clutch && p.clutch.engagement == crate::powertrain::clutch::ClutchEngagement::Lever;
        for (i, phase) in self.rider.phases().iter().enumerate() {
            if phase.clutch_release_s > 0.0 && !lever {
                c.fail(
                    &format!("rider.phase[{i}].clutch_release_s"),
                    phase.clutch_release_s,
                    "0 without a lever clutch (coupling = \"clutch\" with clutch.engagement = \"lever\"): it has no effect there",
                );
            }
            if let Some(g) = phase.gear {
                if gears == 0 {
                    c.fail(
                        &format!("rider.phase[{i}].gear"),
                        g.to_string(),
                        "no gear without a gearbox ([transmission] ratios)",
                    );
                } else if !(1..=gears as u32).contains(&g) {
                    c.fail(
                        &format!("rider.phase[{i}].gear"),
                        g.to_string(),
                        &format!("a gear of the gearbox, 1 to {gears}"),
                    );
                }
            }
        }
        if self.rider.follower.is_some() {
            // (its tuning is `p.follower`, checked with the parameters)
            if p.powertrain == PowertrainKind::Em && p.electric_drive == ElectricDrive::DcMotor {
                c.fail(
                    "electric_drive",
                    "\"dc-motor\"",
                    "\"pmsm\" for a speed-following rider (the study's PWM and H-bridge take the throttle as a constant; the follower's command is a state function)",
                );
            }
        }
        c
    }
}

/// Event functions, by index (see [`Vehicle::events`]).
pub mod event {
    /// Front contact point reaches the next segment (forward), or its own segment's start
    /// (backward): indices 0, 1; centre of gravity 2, 3; rear contact point 4, 5.
    pub const ROUTE: usize = 0;
    /// A wheel leaves or touches the ground.
    pub const LIFT: usize = 6;
    /// The next phase's distance trigger is reached.
    pub const DISTANCE: usize = 7;
    /// The speed falls below the rider's stop speed (ends the run).
    pub const STOP: usize = 8;
    /// The engine reaches the gearbox's upshift speed.
    pub const UPSHIFT: usize = 9;
    /// The engine falls to the gearbox's downshift speed.
    pub const DOWNSHIFT: usize = 10;
    /// A tire's lateral force reaches its grip in a turn (a slide: ends the run).
    pub const SLIDE: usize = 11;
    /// The centre of gravity reaches the rider's end distance (ends the run).
    pub const END: usize = 12;
    /// The torque converter's speed ratio falls through the lower kink of its law's piece,
    /// or rises through the upper one (`docs/model.md` §6.1): the integration restarts on the
    /// next piece.
    pub const CONVERTER_DOWN: usize = 13;
    /// See [`CONVERTER_DOWN`].
    pub const CONVERTER_UP: usize = 14;
    /// The engine speed falls through the lower kink of its speed window's piece, or rises
    /// through the upper one (`docs/model.md` §5.1): the integration restarts on the next piece.
    pub const WINDOW_DOWN: usize = 15;
    /// See [`WINDOW_DOWN`].
    pub const WINDOW_UP: usize = 16;
    /// The piece events: [`CONVERTER_DOWN`] … [`WINDOW_UP`].
    pub const PIECES: std::ops::Range<usize> = CONVERTER_DOWN..WINDOW_UP + 1;
    /// Number of event functions.
    pub const COUNT: usize = 17;
}

/// What follows an event.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Transition {
    /// Go on in this mode (the state may have been adjusted in place).
    Continue(Mode),
    /// The run ends here.
    Terminate,
}

/// A validated, ready-to-integrate motorcycle with its rider and route.
#[derive(Debug, Clone, PartialEq)]
pub struct Vehicle {
    /// Prime mover.
    pub powertrain: Powertrain,
    /// Driveline.
    pub driveline: Driveline,
    /// Body.
    pub body: Body,
    /// Gravity, air and wind.
    pub env: Environment,
    /// Tire and wheel (both wheels).
    pub tire: Tire,
    /// The tire's force law.
    pub tire_law: TireLaw,
    /// Brakes.
    pub brakes: Brakes,
    /// ABS tuning (`None`: without ABS); the target slip comes from each segment's surface.
    pub abs: Option<AbsParams>,
    /// The road.
    pub route: Route,
    /// The rider.
    pub rider: Rider,
    /// Layout.
    pub layout: DriveLayout,
    /// Initial condition.
    pub initial_condition: InitialCondition,
    /// State indices.
    pub idx: StateIndex,
    /// Sequential gearbox (`None`: the single gear of the driveline).
    pub gearbox: Option<Gearbox>,
    /// Belt CVT (`None`: a fixed gear stage).
    pub cvt: Option<Cvt>,
    /// Equivalent mass at the wheels (body, wheels, and the prime mover in the initial gear),
    /// kg: the speed follower's feed-forward (`docs/model.md` §10.1).
    pub mass_eq_kg: f64,
    /// Per route segment, the slip at which the speed follower's traction limit starts (its
    /// `grip_use` share of the peak force) and the peak slip, where it has closed the
    /// throttle (`docs/model.md` §10.1); empty without a follower.
    pub traction_slip: Vec<(f64, f64)>,
    /// The components at the wheel hubs (`vehicle/hubs.rs`).
    pub hubs: hubs::Hubs,
}

impl Vehicle {
    /// Validate `p` and build the study's vehicle: the rider holds `p.throttle` from t = 0
    /// on the uniform road of `p.surface` and `p.body.grade_deg`; all problems are
    /// reported at once.
    pub fn new(p: &ModelParams) -> Result<Self, ParamErrors> {
        Self::build(
            p,
            Setup {
                rider: Rider::full_throttle(p.throttle),
                route: None,
                abs: false,
                tire_law: TireLaw::Surface,
            },
        )
    }

    /// Validate `p` and build a vehicle with its rider, route, ABS and tire law.
    pub fn build(p: &ModelParams, setup: Setup) -> Result<Self, ParamErrors> {
        p.check().finish()?;
        let env = Environment::of(&p.body);
        let tire = Tire::new(&p.tire);
        let body = Body::new(&p.body, &env);
        let damper = Damper::new(&p.damper);
        let gd = p.differential.ratio;
        let final_drive = match p.layout {
            DriveLayout::Differential => {
                FinalDrive::open_differential(&Differential::new(&p.differential))
            }
            DriveLayout::Rear => FinalDrive::single(gd, false),
            DriveLayout::Front => FinalDrive::single(gd, true),
            DriveLayout::Chain => FinalDrive::chain(&Chain::new(&p.chain)),
        };
        let (powertrain, gear, prime_inertia) = match p.powertrain {
            PowertrainKind::Icem => {
                let converter = TorqueConverter::new(&p.torque_converter);
                let clutch = (p.coupling == Coupling::Clutch).then(|| Clutch::new(&p.clutch));
                (
                    Powertrain::Icem {
                        engine: Engine::new(&p.engine),
                        converter,
                        clutch,
                        fuel: Fuel::new(&p.fuel),
                        initial_speed: rpm_to_rad_s(p.engine.initial_speed_rpm),
                        initial_throttle: p.engine.initial_throttle,
                    },
                    Gear::new(&p.gear),
                    clutch.map_or(converter.turbine_inertia_kg_m2, |c| c.hub_inertia_kg_m2),
                )
            }
            PowertrainKind::Em if p.electric_drive == ElectricDrive::Pmsm => {
                let machine = Pmsm::new(&p.pmsm);
                (
                    Powertrain::Pmsm {
                        battery: Battery::new(&p.battery),
                        machine,
                        initial_soc: p.battery.initial_soc,
                    },
                    Gear::new(&p.gearbox),
                    machine.inertia_kg_m2,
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
        // a sequential gearbox replaces the simple gear (ICEM); its first stage is the initial gear
        let gearbox = match p.powertrain {
            PowertrainKind::Icem => Gearbox::new(&p.transmission),
            PowertrainKind::Em => None,
        };
        let gear = gearbox.map_or(gear, |gb| Gear {
            ratio: gb.total_ratio(gb.initial),
            efficiency: gb.efficiency,
        });
        // a CVT replaces the simple gear (ICEM); the driveline's gear is its low ratio (initial
        // conditions, and the stage while the ratio is not a state)
        let cvt = match p.powertrain {
            PowertrainKind::Icem => Cvt::new(&p.cvt),
            PowertrainKind::Em => None,
        };
        let gear = cvt.map_or(gear, |c| Gear {
            ratio: c.low_ratio(),
            efficiency: c.efficiency,
        });
        let driveline = Driveline {
            gear,
            damper,
            final_drive,
            prime_inertia_kg_m2: prime_inertia,
            wheel_inertia_kg_m2: tire.inertia_kg_m2,
            n: body.n,
        };
        let series = damper.placement == DamperPlacement::Series;
        setup.check(p).finish()?;
        let has_throttle_state =
            matches!(powertrain, Powertrain::Icem { engine, .. } if engine.tau_s > 0.0);
        let engine_friction =
            matches!(powertrain, Powertrain::Icem { engine, .. } if engine.has_friction());
        let brakes_used = setup.rider.uses_brakes();
        let hubs = hubs::Hubs::new(&p.hub);
        let idx = StateIndex::new(Components {
            hubs: hubs.present(),
            kind: p.powertrain,
            throttle_state: has_throttle_state,
            prime_state: series || setup.rider.disconnects(),
            relaxation: tire.relaxation_m.is_some(),
            brakes: brakes_used,
            abs: setup.abs,
            engine_friction,
            chain_loss: final_drive.efficiency < 1.0,
            clutch: p.powertrain == PowertrainKind::Icem && p.coupling == Coupling::Clutch,
            pmsm: matches!(powertrain, Powertrain::Pmsm { .. }),
            fuel: matches!(powertrain, Powertrain::Icem { fuel: Some(_), .. }),
            cvt: cvt.is_some(),
            follower: setup.rider.follower.is_some(),
            contaminant: tire.contaminant_factor_m > 0.0,
            position_feedback: setup
                .rider
                .follower
                .as_ref()
                .is_some_and(|f| f.trace.axis == crate::rider::Axis::Distance),
        });
        // the speed follower works a lever clutch as a rider does: slipping it by engine speed
        // from 500 to 2500 rpm above idle (1500 to 3500 rpm without an idle speed)
        let powertrain = match powertrain {
            Powertrain::Icem {
                engine,
                converter,
                clutch: Some(mut c),
                fuel,
                initial_speed,
                initial_throttle,
            } if setup.rider.follower.is_some() && c.centrifugal.is_none() => {
                let idle = if engine.omega_idle > 0.0 {
                    engine.omega_idle
                } else {
                    rpm_to_rad_s(1000.0)
                };
                let (on, full) = (idle + rpm_to_rad_s(500.0), idle + rpm_to_rad_s(2500.0));
                c.centrifugal = Some((on * on, full * full));
                Powertrain::Icem {
                    engine,
                    converter,
                    clutch: Some(c),
                    fuel,
                    initial_speed,
                    initial_throttle,
                }
            }
            other => other,
        };
        let g_wheel = driveline.gear.ratio * (final_drive.cf + final_drive.cr);
        let r2 = tire.radius_m * tire.radius_m;
        let engine_inertia = match powertrain {
            Powertrain::Icem { engine, .. } => engine.inertia_kg_m2,
            _ => 0.0,
        };
        let mass_eq_kg = body.mass_kg
            + 2.0 * body.n * tire.inertia_kg_m2 / r2
            + (prime_inertia + engine_inertia) * g_wheel * g_wheel / r2;
        let route = match setup.route {
            Some(r) => r,
            None => Route::uniform(p.body.grade_deg.to_radians(), RoadCondition::of(&p.surface)),
        };
        let traction_slip = match &setup.rider.follower {
            Some(_) => route
                .segments()
                .iter()
                .map(|seg| {
                    (
                        seg.road.mf.slip_at_share(p.follower.grip_use),
                        seg.peak_slip,
                    )
                })
                .collect(),
            None => Vec::new(),
        };
        Ok(Self {
            traction_slip,
            hubs,
            powertrain,
            driveline,
            body,
            env,
            tire,
            tire_law: setup.tire_law,
            brakes: Brakes::new(&p.brakes),
            abs: setup.abs.then(|| p.abs.clone()),
            route,
            rider: setup.rider,
            layout: p.layout,
            initial_condition: p.initial_condition,
            idx,
            gearbox,
            cvt,
            mass_eq_kg,
        })
    }

    /// The energy ledger.
    pub fn ledger(&self) -> &Ledger {
        &self.idx.ledger
    }

    fn series(&self) -> bool {
        self.driveline.damper.placement == DamperPlacement::Series
    }

    /// Initial state vector (`docs/model.md` §Initial conditions); energies start at zero.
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
                    let FinalDrive { cf, cr, .. } = self.driveline.final_drive;
                    let gd = cf + cr;
                    if cf > 0.0 {
                        y[ix.omega_front] = wd / gd;
                    }
                    if cr > 0.0 {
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
            }
            | Powertrain::Pmsm {
                battery,
                initial_soc,
                ..
            } => {
                y[ix.charge.unwrap()] = initial_soc * battery.capacity_c;
            }
        }
        self.init_auxiliary(&mut y);
        y
    }

    /// State at brake onset of a stop: cruising at `v` m/s, wheels free-rolling, the
    /// prime mover turning with the wheels, brakes released, energies zero.
    pub fn cruise_state(&self, v: f64) -> Vec<f64> {
        let ix = &self.idx;
        let mut y = vec![0.0; ix.dim];
        let w = v / self.tire.radius_m;
        y[ix.omega_front] = w;
        y[ix.omega_rear] = w;
        y[ix.vx] = v;
        let rigid = self.driveline.rigid_prime_speed(w, w);
        if let Some(i) = ix.prime {
            y[i] = rigid;
        }
        match self.powertrain {
            Powertrain::Icem { .. } => y[ix.engine.unwrap()] = rigid,
            Powertrain::Em {
                battery,
                initial_soc,
                ..
            }
            | Powertrain::Pmsm {
                battery,
                initial_soc,
                ..
            } => y[ix.charge.unwrap()] = initial_soc * battery.capacity_c,
        }
        self.init_auxiliary(&mut y);
        y
    }

    fn init_auxiliary(&self, y: &mut [f64]) {
        let ix = &self.idx;
        if let (Some(i), Some(c)) = (ix.cvt, &self.cvt) {
            y[i] = c.low_ratio();
        }
        if let Some((f, r)) = ix.abs {
            y[f] = 1.0;
            y[r] = 1.0;
        }
        if !self.series() {
            if let Some(i) = ix.prime {
                y[i] = self
                    .driveline
                    .rigid_prime_speed(y[ix.omega_front], y[ix.omega_rear]);
            }
        }
    }

    /// The mode at the start of a run at `(t, y)`: first phase, the segments under each
    /// point, the lift-off the loads give.
    pub fn initial_mode(&self, t: f64, y: &[f64]) -> Mode {
        let mode = Mode {
            lift: LiftOff::None,
            seg: [0; 3],
            phase: 0,
            phase_start_s: t,
            gear: match (self.gearbox, self.rider.phases()[0].gear) {
                (Some(_), Some(g)) => g as usize - 1,
                (Some(gb), None) => gb.initial,
                (None, _) => 0,
            },
            shift_end_s: None,
            ramp_end_s: self.next_ramp_end(0, t, t),
            downshift: false,
            converter: 0,
            window: 0,
        };
        self.settle(mode, t, y)
    }

    /// Positions along the route of the front contact, the CG and the rear contact for the
    /// CG at `x` (`docs/model.md` §4).
    #[inline]
    fn points(&self, x: f64) -> [f64; 3] {
        [x + self.body.a_m, x, x - self.body.b_m]
    }

    /// Make the mode consistent with the state at `(t, y)` after a start or any transition:
    /// each point on the segment under it, and the lift-off mode the loads give (at most a
    /// switch each way). Every event function is then ≤ 0, so none that already crossed
    /// (two crossings coinciding to rounding) is lost at the restart.
    pub fn settle(&self, mut mode: Mode, t: f64, y: &[f64]) -> Mode {
        for (k, p) in self.points(y[self.idx.x]).into_iter().enumerate() {
            mode.seg[k] = self.route.index_at(p);
        }
        for _ in 0..3 {
            let (c, _) = self.contact_at(t, y, &mode);
            let g = self.body.lift_event(mode.lift, &c.lt, self.grade(&mode));
            if g <= 0.0 {
                break;
            }
            mode.lift = match mode.lift {
                LiftOff::None => lifting_wheel(&c.lt),
                _ => LiftOff::None,
            };
        }
        self.hold_pieces(&mut mode, t, y);
        mode
    }

    /// The pieces of the converter's law and of the engine's speed window in `mode`, each
    /// kept while it holds at `(t, y)` (kinks included: a state an event stopped on lies on
    /// the piece the event gave, to the bit, `docs/model.md` §13), else the one the speeds are
    /// on.
    fn hold_pieces(&self, mode: &mut Mode, t: f64, y: &[f64]) {
        if let (
            Powertrain::Icem {
                engine,
                converter,
                clutch,
                ..
            },
            Some(ie),
        ) = (&self.powertrain, self.idx.engine)
        {
            let we = y[ie];
            if !engine.window_holds(mode.window, we) {
                mode.window = engine.window_piece_at(we);
            }
            if clutch.is_none() {
                let inputs = self.rider.inputs(mode.phase, mode.phase_start_s, t);
                let omega_t = self.prime_speed_at(y, mode, &inputs);
                if !converter.holds(mode.converter, we, omega_t) {
                    mode.converter = converter.piece_at(we, omega_t);
                }
            }
        }
    }

    #[inline]
    fn grade(&self, mode: &Mode) -> Grade {
        self.route.segment(mode.seg[1]).grade
    }

    #[inline(always)]
    fn contact_at<S: Real>(&self, t: f64, y: &[S], mode: &Mode) -> (Contact<S>, Inputs) {
        let ix = &self.idx;
        let lag = match (ix.lag_front, ix.lag_rear) {
            (Some(a), Some(b)) => Some((y[a], y[b])),
            _ => None,
        };
        let c = contact(
            &self.body,
            &self.tire,
            &self.tire_law,
            Ground {
                front: &self.route.segment(mode.seg[0]).road,
                rear: &self.route.segment(mode.seg[2]).road,
                grade: self.grade(mode),
                lift: mode.lift,
                curvature_per_m: self.route.segment(mode.seg[1]).curvature_per_m,
                peak_friction: (
                    self.route.segment(mode.seg[0]).peak_friction,
                    self.route.segment(mode.seg[2]).peak_friction,
                ),
            },
            Motion {
                vx: y[ix.vx],
                omega_front: y[ix.omega_front],
                omega_rear: y[ix.omega_rear],
                lagged: lag,
            },
        );
        (c, self.rider.inputs(mode.phase, mode.phase_start_s, t))
    }

    /// Evaluate the model at `(t, y)` in `mode`: fill `dy` (if given) and return every
    /// observable.
    #[inline(always)]
    pub fn evaluate(&self, t: f64, y: &[f64], mode: &Mode, dy: Option<&mut [f64]>) -> Observables {
        self.evaluate_with_events(t, y, mode, dy, None)
    }

    /// The front and rear slip ratios in state `y`: the contact's own
    /// ([`Tire::slip_ratio`] of each wheel's speed and the vehicle's), as
    /// [`Vehicle::evaluate`] reports them, without the rest of the evaluation (the summary
    /// reads them inside its steps, docs/model.md §16).
    #[inline]
    pub fn slips(&self, y: &[f64]) -> (f64, f64) {
        let ix = &self.idx;
        let vx = y[ix.vx];
        (
            self.tire.slip_ratio(y[ix.omega_front], vx),
            self.tire.slip_ratio(y[ix.omega_rear], vx),
        )
    }

    /// What only the outputs show, from the other observables of the same instant (the
    /// road segments under the tires among them): the lean and each tire's whole friction
    /// use. [`Vehicle::evaluate`] fills them when it computes no derivatives; an evaluation
    /// for the solver (derivatives or events) leaves them 0, and a row built from one
    /// completes them here.
    pub fn complete_outputs(&self, obs: &mut Observables) {
        obs.lean_rad = cornering::lean_angle(
            obs.lateral_accel_m_s2,
            self.env.gravity_m_s2,
            self.body.h_m,
            self.tire.crown_radius_m,
        );
        let seg = obs.segment;
        let total = |fx: f64, fz: f64, u: f64, k: usize| {
            let fp = self.peak_force(seg[k], fz);
            if fp > 0.0 {
                ((fx / fp).powi(2) + u * u).sqrt()
            } else if fx == 0.0 && u == 0.0 {
                0.0
            } else {
                2.0
            }
        };
        obs.friction_use_front = total(obs.fx_front_n, obs.fz_front_n, obs.lateral_use_front, 0);
        obs.friction_use_rear = total(obs.fx_rear_n, obs.fz_rear_n, obs.lateral_use_rear, 2);
    }

    /// [`Vehicle::evaluate`], also filling the event functions `g` (if given). Inlined into
    /// its callers so that the right-hand side does not build the observables it drops.
    ///
    /// Written in the number type `S` ([`Real`]): `f64` for every evaluation, a [`Dual`]
    /// for the exact Jacobian ([`Vehicle::jacobian`]), so that the Jacobian is the
    /// derivative of this very function. The observables are the values.
    #[inline(always)]
    pub fn evaluate_with_events<S: Real>(
        &self,
        t: f64,
        y: &[S],
        mode: &Mode,
        dy: Option<&mut [S]>,
        g: Option<&mut [f64]>,
    ) -> Observables {
        let ix = &self.idx;
        let dl = &self.driveline_in(mode);
        let n = self.body.n;
        let vx = y[ix.vx];
        let wf = y[ix.omega_front];
        let wr = y[ix.omega_rear];
        let tire = &self.tire;
        let (c, inputs) = self.contact_at(t, y, mode);
        let lt = c.lt;
        let drag = c.drag_n;
        let (kf, kr) = (c.slip_front, c.slip_rear);
        // a shift interrupts the drive (gearbox in neutral) and cuts the ignition
        let shifting = mode.shift_end_s.is_some();
        let connected = self.connected(&inputs, mode);
        let omega_p = self.prime_speed(dl, y, connected);

        // the rider's commands: the schedule's, or the speed follower's (state functions)
        let cmd = match (&self.rider.follower, ix.follower) {
            (Some(f), Some(iz)) if mode.phase < self.rider.follow_phases => {
                let FinalDrive { cf, cr, .. } = dl.final_drive;
                // the traction limit watches the driven wheel that slips most, as a share of
                // the way from its limit's start to its peak slip
                let fade = |k: usize, slip: S| {
                    let (start, peak) = self.traction_slip[mode.seg[k]];
                    (slip - start) / (peak - start)
                };
                let (ff, fr) = (fade(0, c.slip_front), fade(2, c.slip_rear));
                let traction_fade = match (cf > 0.0, cr > 0.0) {
                    (true, true) => {
                        if ff.re() > fr.re() {
                            ff
                        } else {
                            fr
                        }
                    }
                    (true, false) => ff,
                    _ => fr,
                };
                let grade_n = self.body.grade_force(self.grade(mode));
                f.commands(&Situation {
                    t,
                    x: y[ix.x],
                    v: vx,
                    z: y[iz],
                    road_load_n: drag
                        + grade_n
                        + self.rolling_load_n()
                        + c.contaminant_force(&self.body, tire),
                    grade_n,
                    drive_n: self.drive_range(y, dl, omega_p, connected),
                    // only read near a standstill (the hill start): not computed elsewhere
                    coupling_n: if vx.re() < crate::rider::cycle::HOLD_FADE_M_S {
                        self.coupling_force(y, dl, omega_p, connected, inputs.clutch_lever)
                    } else {
                        None
                    },
                    regen_rear_n: self.regen_rear_force(dl, omega_p, connected),
                    max_brake_n: (
                        n * self.brakes.front_max_n_m / tire.radius_m,
                        n * self.brakes.rear_max_n_m / tire.radius_m,
                    ),
                    grip_n: self.grip(&c, mode),
                    traction_fade,
                    mass_eq_kg: self.mass_eq_kg,
                })
            }
            _ => {
                let (front, rear) = match self.curve_brake_share(&c, &inputs, mode) {
                    Some(share) => (share * inputs.brake_front, share * inputs.brake_rear),
                    None => (S::cst(inputs.brake_front), S::cst(inputs.brake_rear)),
                };
                Commands {
                    throttle: S::cst(inputs.throttle),
                    brake_front: front,
                    brake_rear: rear,
                    integral_rate: S::cst(0.0),
                }
            }
        };
        let inputs = Inputs {
            throttle: cmd.throttle.re(),
            brake_front: cmd.brake_front.re(),
            brake_rear: cmd.brake_rear.re(),
            ..inputs
        };

        // brakes: actuation level × ABS modulation × capacity, regularised Coulomb friction
        let (mut tbf, mut tbr) = (S::cst(0.0), S::cst(0.0));
        let mut dbrake = [S::cst(0.0); 4];
        if let Some((bf, br)) = ix.brake {
            let (pf, pr) = (y[bf], y[br]);
            let (mf, mr) = ix
                .abs
                .map_or((S::cst(1.0), S::cst(1.0)), |(a, b)| (y[a], y[b]));
            // the torque the rider asks of each wheel's brake
            tbf = pf * mf * self.brakes.front_max_n_m;
            tbr = pr * mr * self.brakes.rear_max_n_m;
            dbrake[0] = self.brakes.actuation_rate(pf, cmd.brake_front);
            dbrake[1] = self.brakes.actuation_rate(pr, cmd.brake_rear);
            if let (Some(abs), Some(_)) = (&self.abs, ix.abs) {
                let af = Abs::from_peak(abs, self.route.segment(mode.seg[0]).peak_slip);
                let ar = Abs::from_peak(abs, self.route.segment(mode.seg[2]).peak_slip);
                dbrake[2] = af.modulation_rate(mf, kf, vx);
                dbrake[3] = ar.modulation_rate(mr, kr, vx);
            }
        }
        // the PMSM drive regenerates first; the friction brakes give the rest of the request
        let electric = match &self.powertrain {
            Powertrain::Pmsm {
                battery, machine, ..
            } => {
                let soc = battery.soc(y[ix.charge.unwrap()]);
                let limits = machine.dc_limits(battery, soc);
                // wheel torque per unit motor torque on each driven wheel (efficiency aside)
                let FinalDrive { cf, cr, .. } = dl.final_drive;
                let (kf, kr) = (dl.gear.ratio * cf / n, dl.gear.ratio * cr / n);
                // the largest motor torque that no driven wheel's request is below (a brake
                // asking less than 1 µN·m asks nothing: released brakes decay towards zero,
                // where the two requests of a differential tie and the minimum has a kink)
                let mut request = S::cst(0.0);
                let (askf, askr) = (tbf.re() > 1e-6, tbr.re() > 1e-6);
                if connected && ix.brake.is_some() {
                    request = match (kf > 0.0, kr > 0.0) {
                        (true, true) if !(askf && askr) => S::cst(0.0),
                        (true, true) if (tbf / kf).re() < (tbr / kr).re() => tbf / kf,
                        (true, true) => tbr / kr,
                        (true, false) if askf => tbf / kf,
                        (false, true) if askr => tbr / kr,
                        _ => S::cst(0.0),
                    };
                }
                let op = machine.operate(omega_p, cmd.throttle, request, &limits);
                if ix.brake.is_some() {
                    tbf -= op.brake_regen_n_m * kf;
                    tbr -= op.brake_regen_n_m * kr;
                }
                Some((op, soc))
            }
            _ => None,
        };
        if ix.brake.is_some() {
            tbf = self.brakes.friction_torque(tbf, wf);
            tbr = self.brakes.friction_torque(tbr, wr);
        }
        // the hub components' torques (bearing friction, …) act with the ground's
        let hub = self.hubs.torques((wf, wr), (lt.fz_front_n, lt.fz_rear_n));
        let (mut hub_f, mut hub_r) = (S::cst(0.0), S::cst(0.0));
        for &(tf, tr) in &hub {
            hub_f += tf;
            hub_r += tr;
        }
        let load_f = c.load_front(tire) + tbf + hub_f;
        let load_r = c.load_rear(tire) + tbr + hub_r;

        let mut obs = Observables {
            x_m: y[ix.x].re(),
            vx_m_s: vx.re(),
            accel_m_s2: lt.accel_m_s2.re(),
            omega_front: wf.re(),
            omega_rear: wr.re(),
            slip_front: kf.re(),
            slip_rear: kr.re(),
            fz_front_n: lt.fz_front_n.re(),
            fz_rear_n: lt.fz_rear_n.re(),
            fx_front_n: lt.fx_front_n.re(),
            fx_rear_n: lt.fx_rear_n.re(),
            drag_n: drag.re(),
            lift_off: lt.lift_off,
            brake_front_n_m: tbf.re(),
            brake_rear_n_m: tbr.re(),
            inputs,
            segment: mode.seg,
            lateral_accel_m_s2: c.lateral_accel.re(),
            lateral_use_front: c.lateral_use_front.re(),
            lateral_use_rear: c.lateral_use_rear.re(),
            ..Default::default()
        };
        if dy.is_none() && g.is_none() {
            self.complete_outputs(&mut obs);
        }
        // derivatives go straight into `dy` when it is asked for
        let has_dy = dy.is_some();
        let mut scratch;
        let d: &mut [S] = match dy {
            Some(dy) => {
                dy.fill(S::cst(0.0));
                dy
            }
            None => {
                scratch = [S::cst(0.0); MAX_STATES];
                &mut scratch[..ix.dim]
            }
        };
        // the CVT's variator ratio, a state
        let cvt = match (&self.cvt, ix.cvt) {
            (Some(c), Some(i)) => Some((c, y[i])),
            _ => None,
        };
        #[inline(always)]
        fn respond<S: Real>(
            dl: &Driveline,
            cvt: Option<(&Cvt, S)>,
            connected: bool,
            t_prime: S,
            omega_p: S,
            (wf, wr, load_f, load_r): (S, S, S, S),
        ) -> driveline::DrivelineResponse<S> {
            match cvt {
                _ if !connected => dl.respond_open(t_prime, wf, wr, load_f, load_r),
                Some((c, r)) => dl.respond_cvt(c, r, t_prime, omega_p, wf, wr, load_f, load_r),
                None => dl.respond(t_prime, omega_p, wf, wr, load_f, load_r),
            }
        }
        let wheels = (wf, wr, load_f, load_r);
        obs.gear_ratio = dl.gear.ratio;
        let mut ke = vx * (0.5 * self.body.mass_kg) * vx
            + (wf * wf + wr * wr) * (0.5 * n * tire.inertia_kg_m2)
            + omega_p * (0.5 * dl.prime_inertia_kg_m2) * omega_p;
        // battery, inverter, motor losses and the regenerated power of the PMSM drive
        let mut electrical = [S::cst(0.0); 4];
        // the fuel's chemical power (ICEM with a fuel model)
        let mut p_fuel = S::cst(0.0);
        let (resp, p_source, p_conv_loss, p_friction) = match &self.powertrain {
            Powertrain::Icem {
                engine,
                converter,
                clutch,
                fuel,
                ..
            } => {
                let we = y[ix.engine.unwrap()];
                let command = engine.throttle_command(we, cmd.throttle);
                let u = ix.throttle.map_or(command, |i| y[i]);
                let te = if shifting {
                    S::cst(0.0)
                } else {
                    engine.torque_on(we, u, mode.window)
                };
                let tf = engine.friction_torque(we);
                let ct = match clutch {
                    Some(c) => {
                        let e = c.engagement(we, inputs.clutch_lever);
                        let t = c.torque(e, we, omega_p);
                        crate::powertrain::torque_converter::ConverterTorques {
                            impeller_n_m: t,
                            turbine_n_m: t,
                            speed_ratio: if we.re() != 0.0 {
                                omega_p / we
                            } else {
                                S::cst(0.0)
                            },
                        }
                    }
                    None => converter.torques_on(we, omega_p, mode.converter),
                };
                let resp = respond(dl, cvt, connected, ct.turbine_n_m, omega_p, wheels);
                if let (Some((c, r)), Some(i)) = (cvt, ix.cvt) {
                    d[i] = c.ratio_rate(r, we);
                    obs.gear_ratio = r.re();
                }
                if let Some(i) = ix.throttle {
                    d[i] = engine.throttle_rate(u, command);
                }
                let j_engine = engine.inertia_kg_m2
                    + if clutch.is_some() {
                        0.0
                    } else {
                        converter.impeller_inertia_kg_m2
                    };
                d[ix.engine.unwrap()] = (te - tf - ct.impeller_n_m) / j_engine;
                ke += we * (0.5 * j_engine) * we;
                if let Some(f) = fuel {
                    let rate = f.mass_rate(we, te - tf);
                    obs.fuel_rate_kg_s = rate.re();
                    p_fuel = rate * f.lhv_j_per_kg;
                }
                obs.prime_speed = we.re();
                obs.prime_torque_n_m = (te - tf).re();
                obs.throttle = u.re();
                obs.turbine_speed = omega_p.re();
                obs.converter_speed_ratio = ct.speed_ratio.re();
                obs.gear_input_power_w = (ct.turbine_n_m * omega_p).re();
                (
                    resp,
                    te * we,
                    ct.impeller_n_m * we - ct.turbine_n_m * omega_p,
                    tf * we,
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
                let duty = pwm.duty(pwm.reference_voltage(inputs.throttle));
                let ib = bridge.input_current(duty, i);
                let v_oc = battery.open_circuit_voltage(soc);
                let v_term = battery.terminal_voltage(soc, ib);
                let v_out = bridge.output_voltage(duty, v_term, i);
                let t_shaft = motor.shaft_torque(i, omega_p);
                let resp = respond(dl, None, connected, t_shaft, omega_p, wheels);
                d[ix.current.unwrap()] = motor.current_rate(v_out, i, omega_p);
                d[ix.charge.unwrap()] = -ib;
                ke += i * (0.5 * motor.la_h) * i;
                obs.prime_speed = omega_p.re();
                obs.prime_torque_n_m = motor.torque(i).re();
                obs.throttle = duty;
                obs.soc = soc.re();
                obs.current_a = i.re();
                obs.terminal_voltage_v = v_term.re();
                obs.battery_current_a = ib.re();
                obs.gear_input_power_w = (t_shaft * omega_p).re();
                let p_elec = ib * battery.resistance_ohm * ib
                    + i * bridge.on_resistance_ohm * i
                    + i * motor.ra_ohm * i
                    + omega_p * motor.bm * omega_p;
                (resp, v_oc * ib, S::cst(0.0), p_elec)
            }
            Powertrain::Pmsm { battery, .. } => {
                let (op, soc) = electric.expect("the PMSM drive was evaluated above");
                let resp = respond(dl, None, connected, op.torque_n_m, omega_p, wheels);
                let v_oc = battery.open_circuit_voltage(soc);
                let ib = Pmsm::battery_current(op.dc_power_w, v_oc, battery.resistance_ohm);
                d[ix.charge.unwrap()] = -ib;
                let p_chem = v_oc * ib;
                obs.prime_speed = omega_p.re();
                obs.prime_torque_n_m = op.torque_n_m.re();
                obs.throttle = inputs.throttle;
                obs.soc = soc.re();
                obs.current_a = op.q_current_a.re();
                obs.terminal_voltage_v = (v_oc - ib * battery.resistance_ohm).re();
                obs.battery_current_a = ib.re();
                obs.gear_input_power_w = (op.torque_n_m * omega_p).re();
                electrical = [
                    ib * battery.resistance_ohm * ib,
                    op.losses.inverter_w,
                    op.losses.copper_w + op.losses.iron_w,
                    if p_chem.re() < 0.0 {
                        -p_chem
                    } else {
                        S::cst(0.0)
                    },
                ];
                (resp, p_chem, S::cst(0.0), S::cst(0.0))
            }
        };
        obs.stored_energy_j = ke.re();
        obs.final_drive_power_w = (resp.final_drive_torque_n_m * resp.final_drive_speed).re();
        obs.traction_power_w = ((lt.fx_front_n + lt.fx_rear_n) * n * vx).re();
        obs.source_power_w = p_source.re();
        if has_dy {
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
            if let Some((bf, br)) = ix.brake {
                d[bf] = dbrake[0];
                d[br] = dbrake[1];
            }
            if let Some((af, ar)) = ix.abs {
                d[af] = dbrake[2];
                d[ar] = dbrake[3];
            }
            d[ix.x] = vx;
            if let Some(iz) = ix.follower {
                d[iz] = cmd.integral_rate;
            }
            // every entry's power by slot (cheap), then the present ones into their states
            // each present entry's power into its quadrature state (an absent one is not
            // computed)
            #[inline(always)]
            fn put<S: Real>(d: &mut [S], l: &Ledger, e: Entry, p: impl FnOnce() -> S) {
                if let Some(i) = l.state(e) {
                    d[i] = p();
                }
            }
            let l = &ix.ledger;
            put(d, l, Entry::Source, || p_source);
            put(d, l, Entry::Drag, || drag * vx);
            put(d, l, Entry::Grade, || {
                vx * self.body.grade_force(self.grade(mode))
            });
            put(d, l, Entry::TireSlip, || {
                c.slip_power(&self.body, tire, wf, wr, vx)
            });
            // the coupling's loss: the clutch's, or the converter's
            let coupling = if self.clutch_coupled() {
                Entry::Clutch
            } else {
                Entry::Converter
            };
            put(d, l, coupling, || p_conv_loss);
            put(d, l, Entry::Damper, || resp.damper_loss_w);
            put(d, l, Entry::Gear, || resp.gear_loss_w);
            put(d, l, Entry::Chain, || resp.final_drive_loss_w);
            put(d, l, Entry::RollingResistance, || {
                c.rolling_power(&self.body, wf, wr)
            });
            put(d, l, Entry::Contaminant, || {
                c.contaminant_power(&self.body, wf, wr)
            });
            match self.powertrain {
                Powertrain::Icem { .. } => {
                    put(d, l, Entry::EngineFriction, || p_friction);
                    put(d, l, Entry::Fuel, || p_fuel);
                }
                Powertrain::Em { .. } => put(d, l, Entry::ElectricalAndFriction, || p_friction),
                Powertrain::Pmsm { .. } => {
                    for (e, p) in [
                        Entry::Battery,
                        Entry::Inverter,
                        Entry::Motor,
                        Entry::Regenerated,
                    ]
                    .into_iter()
                    .zip(electrical)
                    {
                        put(d, l, e, || p);
                    }
                }
            }
            put(d, l, Entry::Brakes, || (tbf * wf + tbr * wr) * n);
            for (k, &(tf, tr)) in hub.iter().enumerate() {
                put(d, l, Entry::Hub(k as u8), || (tf * wf + tr * wr) * n);
            }
            put(d, l, Entry::WheelHub, || {
                let (taf, tar) = resp.axle_torques_n_m;
                taf * wf + tar * wr
            });
            put(d, l, Entry::Traction, || {
                (lt.fx_front_n + lt.fx_rear_n) * n * vx
            });
        }
        obs.gear = match (self.gearbox, shifting) {
            (Some(_), true) => 0.0,
            (Some(_), false) => (mode.gear + 1) as f64,
            (None, _) => 1.0,
        };
        if let Some(g) = g {
            let line = self.line_speed(
                mode,
                ix.engine.map_or(0.0, |i| y[i].re()),
                ix.prime.map_or(0.0, |i| y[i].re()),
            );
            let uses = (c.lateral_use_front.re(), c.lateral_use_rear.re());
            let engine = (line, obs.throttle);
            let pieces =
                self.piece_events(mode, ix.engine.map_or(0.0, |i| y[i].re()), omega_p.re());
            self.fill_events((y[ix.x].re(), vx.re()), engine, mode, &lt.values(), uses, g);
            g[event::PIECES].copy_from_slice(&pieces);
        }
        obs
    }

    /// The drive force the powertrain gives at the wheels now at closed and at full throttle
    /// (the speed follower's throttle scale, `docs/model.md` §10.1), N. Closed: the PMSM's
    /// coast regeneration through the gear stage and the final drive (≤ 0; 0 with the drive
    /// open, and 0 for an engine, whose braking depends on its clutch). Full: full-throttle engine torque less friction, or
    /// the PMSM's envelope; at least 5 % of the weight above the closed-throttle force (an
    /// engine below its speed window still gets a throttle).
    #[inline(always)]
    fn drive_range<S: Real>(&self, y: &[S], dl: &Driveline, omega_p: S, connected: bool) -> (S, S) {
        let per_torque = self.wheel_force_per_torque(y, dl);
        let (closed, full) = match &self.powertrain {
            // the engine's closed-throttle braking reaches the wheels only through an engaged
            // clutch (a follower's lever clutch slips open towards idle): not counted, the
            // integral takes it
            Powertrain::Icem { engine, .. } => {
                let we = y[self.idx.engine.unwrap()];
                (
                    S::cst(0.0),
                    engine.torque(we, S::cst(1.0)) - engine.friction_torque(we),
                )
            }
            Powertrain::Pmsm { machine, .. } => (
                -(machine.regen_capacity(omega_p) * machine.coast_fraction),
                machine.drive_envelope(omega_p),
            ),
            Powertrain::Em { .. } => (S::cst(0.0), S::cst(0.0)),
        };
        let closed = if connected {
            closed * per_torque
        } else {
            S::cst(0.0)
        };
        let f = full * per_torque;
        let floor = closed + 0.05 * self.body.mass_kg * self.env.gravity_m_s2;
        (closed, if f.re() > floor.re() { f } else { floor })
    }

    /// Force at the wheels per newton-metre after the coupling, 1/m: the gear's (or the CVT's
    /// present) ratio times the final drives' over the tire radius.
    #[inline(always)]
    fn wheel_force_per_torque<S: Real>(&self, y: &[S], dl: &Driveline) -> S {
        let FinalDrive { cf, cr, .. } = dl.final_drive;
        let ratio = match (&self.cvt, self.idx.cvt) {
            (Some(_), Some(i)) => y[i],
            _ => S::cst(dl.gear.ratio),
        };
        ratio * ((cf + cr) / self.tire.radius_m)
    }

    /// The drive force an engine's coupling passes to the wheels now, N: the clutch's
    /// friction torque (§5) or the converter's turbine torque (§3) at the present shaft
    /// speeds, through the gear and the final drive — what pulls the machine whatever the
    /// throttle asks (the speed follower's hill start, §10.1). 0 with the drive open; `None`
    /// for an electric drive, whose torque follows the command at once.
    #[inline(always)]
    fn coupling_force<S: Real>(
        &self,
        y: &[S],
        dl: &Driveline,
        omega_p: S,
        connected: bool,
        lever: f64,
    ) -> Option<S> {
        let Powertrain::Icem {
            converter, clutch, ..
        } = &self.powertrain
        else {
            return None;
        };
        if !connected {
            return Some(S::cst(0.0));
        }
        let we = y[self.idx.engine.unwrap()];
        let torque = match clutch {
            Some(c) => c.torque(c.engagement(we, lever), we, omega_p),
            None => converter.torques(we, omega_p).turbine_n_m,
        };
        Some(torque * self.wheel_force_per_torque(y, dl))
    }

    /// Peak longitudinal force of the front and the rear tires now (all `n` wheels of each),
    /// N: the tire law at the peak slip of the road under each wheel, at the present loads.
    #[inline(always)]
    fn grip<S: Real>(&self, c: &Contact<S>, mode: &Mode) -> (S, S) {
        (
            self.peak_force(mode.seg[0], c.lt.fz_front_n) * self.body.n,
            self.peak_force(mode.seg[2], c.lt.fz_rear_n) * self.body.n,
        )
    }

    /// The rolling resistance a rider reckons with, `Crr·m·g`, N: not the contact's torques
    /// (§8), whose sign regularisation (over 1 mm/s) would make the commands jump at
    /// standstill. The follower's road load and the brake limit in a curve.
    #[inline(always)]
    fn rolling_load_n(&self) -> f64 {
        self.tire.crr * self.body.mass_kg * self.env.gravity_m_s2
    }

    /// The share of the schedule's brake levels a rider with a grip margin in curves keeps
    /// (`docs/model.md` §10, `rider.curve_grip_use` g_c): on a curved segment, the brake force
    /// of the deceleration at which the rear tire keeps g_c of its grip for its share of the
    /// turn ([`cornering::curve_brake_deceleration`], with the peak friction of the road under
    /// the rear wheel) — a bound on the tires' resultant, which sets the load transfer (§8.6) —
    /// less the rolling resistance, which the tires carry too, over the force the levels ask
    /// (the drag and the grade do not pass through the tires: not subtracted). `None` (the levels as they are) without a margin, without braking,
    /// on a straight, or when the levels ask no more than that.
    #[inline(always)]
    fn curve_brake_share<S: Real>(
        &self,
        c: &Contact<S>,
        inputs: &Inputs,
        mode: &Mode,
    ) -> Option<S> {
        let grip_use = self.rider.curve_grip_use;
        if grip_use == 0.0 || self.route.segment(mode.seg[1]).curvature_per_m == 0.0 {
            return None;
        }
        let asked = self.body.n
            * (inputs.brake_front * self.brakes.front_max_n_m
                + inputs.brake_rear * self.brakes.rear_max_n_m)
            / self.tire.radius_m;
        if asked == 0.0 {
            return None;
        }
        let body = &self.body;
        let ax = cornering::curve_brake_deceleration(
            c.lateral_accel,
            self.route.segment(mode.seg[2]).peak_friction,
            grip_use,
            body.g_m_s2 * self.grade(mode).cos,
            body.a_m,
            body.h_m,
        );
        let allowed = ax * body.mass_kg - self.rolling_load_n();
        (allowed.re() < asked).then(|| (allowed / asked).clamp(0.0, 1.0))
    }

    /// Peak longitudinal force of one tire at normal load `fz` on route segment `segment`, N:
    /// the tire law at the peak slip of that segment's road (the follower's grip limit and the
    /// cycle report's grip cause both read it).
    #[inline(always)]
    pub fn peak_force<S: Real>(&self, segment: usize, fz: S) -> S {
        let seg = self.route.segment(segment);
        // the law's friction at the peak slip is the segment's, found with it
        self.tire_law.force_at(S::cst(seg.peak_friction), fz).0
    }

    /// The regenerative braking force the brakes can ask of the PMSM at the rear wheel now,
    /// beyond its coast share, N (0 without a PMSM, with the drive open, or without a driven
    /// rear wheel).
    #[inline(always)]
    fn regen_rear_force<S: Real>(&self, dl: &Driveline, omega_p: S, connected: bool) -> S {
        match &self.powertrain {
            Powertrain::Pmsm { machine, .. } if connected && dl.final_drive.cr > 0.0 => {
                machine.regen_capacity(omega_p)
                    * (1.0 - machine.coast_fraction)
                    * (dl.gear.ratio * dl.final_drive.cr / self.tire.radius_m)
            }
            _ => S::cst(0.0),
        }
    }

    /// The exact Jacobian at `(t, y)` in `mode`: [`Vehicle::evaluate_with_events`] run once
    /// in dual numbers seeded on the dynamic states (forward-mode automatic
    /// differentiation, `docs/model.md` §15). Fills `f = f(t, y)` and
    /// `jac[j][i] = ∂f_i/∂y_j` for every row (quadratures included) and dynamic column `j`.
    pub fn jacobian(
        &self,
        t: f64,
        y: &[f64],
        mode: &Mode,
        f: &mut [f64],
        jac: &mut [[f64; MAX_STATES]; MAX_DYN],
    ) {
        self.jacobian_events(t, y, mode, f, jac, None);
    }

    /// [`Vehicle::jacobian`], also filling the event functions `g` (if given) from the same
    /// evaluation in dual numbers (whose value part is the real evaluation's, operation for
    /// operation): what the solver needs at the end of a step that the next one starts from.
    /// Returns the observables there, as [`Vehicle::evaluate_with_events`] gives them.
    pub fn jacobian_events(
        &self,
        t: f64,
        y: &[f64],
        mode: &Mode,
        f: &mut [f64],
        jac: &mut [[f64; MAX_STATES]; MAX_DYN],
        g: Option<&mut [f64]>,
    ) -> Observables {
        // the narrowest dual that holds the dynamic states (its width is the work per operation)
        match self.idx.dyn_dim {
            0..=4 => self.jacobian_n::<4>(t, y, mode, f, jac, g),
            5..=6 => self.jacobian_n::<6>(t, y, mode, f, jac, g),
            7..=8 => self.jacobian_n::<8>(t, y, mode, f, jac, g),
            9..=10 => self.jacobian_n::<10>(t, y, mode, f, jac, g),
            11..=12 => self.jacobian_n::<12>(t, y, mode, f, jac, g),
            _ => self.jacobian_n::<{ MAX_DYN }>(t, y, mode, f, jac, g),
        }
    }

    fn jacobian_n<const N: usize>(
        &self,
        t: f64,
        y: &[f64],
        mode: &Mode,
        f: &mut [f64],
        jac: &mut [[f64; MAX_STATES]; MAX_DYN],
        g: Option<&mut [f64]>,
    ) -> Observables {
        let (n, nd) = (self.idx.dim, self.idx.dyn_dim);
        debug_assert!(nd <= N);
        let mut yd = [Dual::<N>::default(); MAX_STATES];
        for i in 0..n {
            yd[i] = if i < nd {
                Dual::var(y[i], i)
            } else {
                Dual::cst(y[i])
            };
        }
        let mut dd = [Dual::<N>::default(); MAX_STATES];
        let obs = self.evaluate_with_events(t, &yd[..n], mode, Some(&mut dd[..n]), g);
        // all N columns (a loop of known length): those past the dynamic states hold the
        // unseeded lanes (zeros, or NaN where a value is infinite), which nothing reads — the
        // solver uses the first nd only
        for i in 0..n {
            f[i] = dd[i].re;
            for (col, du) in jac.iter_mut().zip(&dd[i].du) {
                col[i] = *du;
            }
        }
        obs
    }

    /// Whether the drive reaches the wheels: a lever clutch opens at the clutch (the gearbox
    /// stays with the wheels), the study's disconnect opens the driveline after the
    /// converter, and a shift interrupts it (gearbox in neutral).
    #[inline(always)]
    fn connected(&self, inputs: &Inputs, mode: &Mode) -> bool {
        (inputs.drive_connected || self.clutch_coupled()) && mode.shift_end_s.is_none()
    }

    /// Whether the engine drives through a friction clutch (lever or centrifugal) in place of
    /// the study's converter.
    #[inline(always)]
    fn clutch_coupled(&self) -> bool {
        matches!(
            self.powertrain,
            Powertrain::Icem {
                clutch: Some(_),
                ..
            }
        )
    }

    /// The prime mover's shaft speed (turbine or motor): its state, or the wheels' speed
    /// through the driveline where the shaft is rigidly tied to them.
    #[inline(always)]
    fn prime_speed<S: Real>(&self, dl: &Driveline, y: &[S], connected: bool) -> S {
        let ix = &self.idx;
        let rigid = || dl.rigid_prime_speed(y[ix.omega_front], y[ix.omega_rear]);
        match ix.prime {
            Some(i) if connected => {
                if self.series() {
                    y[i]
                } else {
                    rigid()
                }
            }
            Some(i) => y[i],
            None => rigid(),
        }
    }

    /// The prime mover's shaft speed at `y` in `mode`, the rider's `inputs` saying whether
    /// the drive is connected.
    fn prime_speed_at(&self, y: &[f64], mode: &Mode, inputs: &Inputs) -> f64 {
        self.prime_speed(&self.driveline_in(mode), y, self.connected(inputs, mode))
    }

    /// The piece events ([`event::PIECES`]) at `y` with the rider's `inputs`.
    fn piece_events_at(&self, y: &[f64], mode: &Mode, inputs: &Inputs) -> [f64; 4] {
        match self.idx.engine {
            Some(i) => self.piece_events(mode, y[i], self.prime_speed_at(y, mode, inputs)),
            None => [-1.0; 4],
        }
    }

    /// Event function `index` alone at `(t, y)` in `mode`: what [`Vehicle::events`] gives
    /// for it, the piece events computed from the shaft speeds only (the solver bisects an
    /// event on it).
    pub fn event(&self, index: usize, t: f64, y: &[f64], mode: &Mode) -> f64 {
        if event::PIECES.contains(&index) {
            let inputs = self.rider.inputs(mode.phase, mode.phase_start_s, t);
            return self.piece_events_at(y, mode, &inputs)[index - event::PIECES.start];
        }
        let mut g = [0.0; crate::solver::MAX_EVENTS];
        self.events(t, y, mode, &mut g);
        g[index]
    }

    /// The piece events ([`event::PIECES`]: the converter's down and up, the engine's speed
    /// window's down and up) at engine speed ωe and turbine speed ωT; −1 where there is no
    /// converter or no engine.
    #[inline(always)]
    fn piece_events(&self, mode: &Mode, omega_e: f64, omega_t: f64) -> [f64; 4] {
        match &self.powertrain {
            Powertrain::Icem {
                engine,
                converter,
                clutch,
                ..
            } => {
                let (cd, cu) = match clutch {
                    None => converter.piece_events(mode.converter, omega_e, omega_t),
                    Some(_) => (-1.0, -1.0),
                };
                let (wd, wu) = engine.window_events(mode.window, omega_e);
                [cd, cu, wd, wu]
            }
            _ => [-1.0; 4],
        }
    }

    /// The event functions from what they depend on: position and speed, the speed the shift
    /// schedule reads (`None`: it does not shift; [`Vehicle::line_speed`]) and the throttle
    /// position, the load transfer and the tires' lateral use (the piece events are the
    /// callers', [`Vehicle::piece_events`]).
    fn fill_events(
        &self,
        (x, vx): (f64, f64),
        (line, throttle): (Option<(f64, bool)>, f64),
        mode: &Mode,
        lt: &crate::chassis::body::LoadTransfer,
        lateral_use: (f64, f64),
        g: &mut [f64],
    ) {
        let b = &self.body;
        for (k, p) in self.points(x).into_iter().enumerate() {
            let i = mode.seg[k];
            let next = self.route.next_start(i);
            g[event::ROUTE + 2 * k] = if next.is_finite() { p - next } else { -1.0 };
            g[event::ROUTE + 2 * k + 1] = if i > 0 {
                self.route.segment(i).start_m - p
            } else {
                -1.0
            };
        }
        g[event::LIFT] = b.lift_event(mode.lift, lt, self.grade(mode));
        g[event::DISTANCE] = match self.rider.next(mode.phase).map(|p| p.start) {
            Some(Trigger::Distance(d)) => x - d,
            _ => -1.0,
        };
        g[event::STOP] = match self.rider.stop_below_m_s {
            Some(v) => v - vx,
            None => -1.0,
        };
        // the schedule shifts on the engine's speed, or down on the hub's with the lever
        // pulled, and not at all when the rider selects the gears
        let (up, down) = match (self.gearbox, mode.shift_end_s, line) {
            (Some(gb), None, Some((omega, up))) => (
                if up {
                    gb.upshift_event(omega, throttle, mode.gear)
                } else {
                    -1.0
                },
                gb.downshift_event(omega, mode.gear),
            ),
            _ => (-1.0, -1.0),
        };
        g[event::UPSHIFT] = up;
        g[event::DOWNSHIFT] = down;
        g[event::END] = match self.rider.end_at_m {
            Some(d) => x - d,
            None => -1.0,
        };
        g[event::SLIDE] = if self.route.segment(mode.seg[1]).curvature_per_m != 0.0 {
            lateral_use.0.max(lateral_use.1) - 1.0
        } else {
            -1.0
        };
    }

    /// Event functions at `(t, y)` in `mode` (all rise through zero when they occur).
    pub fn events(&self, t: f64, y: &[f64], mode: &Mode, g: &mut [f64]) {
        let throttle = match self.idx.throttle {
            Some(i) => y[i],
            // a part-throttle upshift line reads the throttle, here a command of the rider:
            // the whole evaluation gives it (and these same event functions)
            None if self.gearbox.is_some_and(|gb| gb.omega_up_closed > 0.0) => {
                self.evaluate_with_events(t, y, mode, None, Some(g));
                return;
            }
            // (read by no event function)
            None => 0.0,
        };
        let (c, inputs) = self.contact_at(t, y, mode);
        let line = self.line_speed(
            mode,
            self.idx.engine.map_or(0.0, |i| y[i]),
            self.idx.prime.map_or(0.0, |i| y[i]),
        );
        let uses = (c.lateral_use_front, c.lateral_use_rear);
        let engine = (line, throttle);
        let pieces = self.piece_events_at(y, mode, &inputs);
        self.fill_events(
            (y[self.idx.x], y[self.idx.vx]),
            engine,
            mode,
            &c.lt,
            uses,
            g,
        );
        g[event::PIECES].copy_from_slice(&pieces);
    }

    /// The first time after `t` at which the rider's commands have a kink that changes no
    /// mode: a point of the trace the follower reads, now or its preview ahead
    /// (`Follower::next_kink_after`; `docs/model.md` §10.1). `None` without a follower in
    /// command, on a plan over distance, or past the trace's end.
    pub fn next_command_kink(&self, mode: &Mode, t: f64) -> Option<f64> {
        match &self.rider.follower {
            Some(f) if mode.phase < self.rider.follow_phases => f.next_kink_after(t),
            _ => None,
        }
    }

    /// Time of the next time trigger: the end of a shift in progress, the end of an input
    /// ramp, or the next phase's start if it starts at a time.
    pub fn next_time_trigger(&self, mode: &Mode) -> Option<f64> {
        let phase = match self.rider.next(mode.phase).map(|p| p.start) {
            Some(Trigger::Time(t)) => Some(t),
            Some(Trigger::After(d)) => Some(mode.phase_start_s + d),
            _ => None,
        };
        [mode.shift_end_s, mode.ramp_end_s, phase]
            .into_iter()
            .flatten()
            .reduce(f64::min)
    }

    /// The first end after `t` of an input ramp of phase `phase` begun at `start` (`None`:
    /// its inputs no longer depend on time).
    fn next_ramp_end(&self, phase: usize, start: f64, t: f64) -> Option<f64> {
        self.rider.phases()[phase]
            .ramp_ends_s()
            .into_iter()
            .filter(|&d| d > 0.0)
            .map(|d| start + d)
            .filter(|&end| end > t)
            .reduce(f64::min)
    }

    /// What happens at the time trigger reached at `t`: a shift in progress ends (the new
    /// gear engages) and an input ramp ends (the integration restarts at its kink), else
    /// the next phase begins.
    pub fn at_time_trigger(&self, mut mode: Mode, t: f64, y: &mut [f64]) -> Mode {
        let mut ended = false;
        if mode.ramp_end_s.is_some_and(|end| end <= t) {
            mode.ramp_end_s = self.next_ramp_end(mode.phase, mode.phase_start_s, t);
            ended = true;
        }
        if mode.shift_end_s.is_some_and(|end| end <= t) {
            mode.shift_end_s = None;
            mode = self.shift_on(mode, t, y, true);
            ended = true;
        }
        if ended {
            return self.settle(mode, t, y);
        }
        self.enter_next_phase(mode, t, y)
    }

    /// The driveline in `mode`: with a gearbox, its gear stage is the engaged gear's total
    /// ratio with the mesh efficiency.
    #[inline(always)]
    fn driveline_in(&self, mode: &Mode) -> Driveline {
        let mut dl = self.driveline;
        if let Some(gb) = &self.gearbox {
            dl.gear = Gear {
                ratio: gb.total_ratio(mode.gear),
                efficiency: gb.efficiency,
            };
        }
        dl
    }

    /// Start a shift by `step` gears (+1 up, −1 down) at `t` (`docs/model.md` §7 gearbox):
    /// the gear index changes now and engages after the shift time; meanwhile the drive is
    /// interrupted.
    fn shift(&self, mode: Mode, step: isize, t: f64) -> Mode {
        let Some(gb) = self.gearbox else { return mode };
        let g = (mode.gear as isize + step).clamp(0, gb.gears as isize - 1) as usize;
        self.select_gear(mode, g, t)
    }

    /// Whether the vehicle has a lever clutch (a friction clutch without centrifugal shoes):
    /// the clutch a rider pulls.
    pub fn has_lever_clutch(&self) -> bool {
        matches!(
            self.powertrain,
            Powertrain::Icem {
                clutch: Some(Clutch {
                    centrifugal: None,
                    ..
                }),
                ..
            }
        )
    }

    /// The shift schedule outside its crossings (`docs/model.md` §7). Its lines are
    /// crossings, so a line the engine is already beyond never fires. That happens in two
    /// places, and here the lines are read at `(t, y)` instead:
    ///
    /// * **as a downshift engages** (`engaging`), the downshift line: braking can slow the
    ///   driven wheel by more than a ratio step within a shift's interruption (a rear wheel
    ///   locking as hard front braking unloads it), so the gear just engaged may leave the
    ///   engine below the line; the bike then stayed in that gear down to a standstill.
    ///   While the line is passed the gearbox shifts down on, one gear per shift. After an
    ///   upshift nothing is read: the hub can then be beyond the upshift line only with the
    ///   wheel spinning (the road cannot gain a ratio step in a shift time), and beyond the
    ///   downshift line only because the road is slower than the spinning wheel was; either
    ///   shift would chase the wheelspin (measured: 1→2→1→2 on the wet launch).
    /// * **as the schedule takes over** (a rider phase begins, a co-simulation's importer
    ///   hands back the gears or lets the clutch lever out), both lines, once; each shift's
    ///   engagement then reads the downshift line as above.
    ///
    /// The speed read: with a friction clutch, the speed the engaged gear gives the clutch
    /// hub from the wheels (`Driveline::rigid_prime_speed`), which the clutch and the cush
    /// drive pull the engine to (in neutral the engine ran free). A torque converter sets
    /// the engine's speed only through its own slip, so there the lines are read at the
    /// engine's speed, and not as a gear engages (the engine is still at the speed it ran up
    /// to in neutral). Nothing happens while a shift runs, or when the schedule does not
    /// shift ([`Vehicle::schedule_reads`]).
    pub fn shift_on(&self, mut mode: Mode, t: f64, y: &[f64], engaging: bool) -> Mode {
        let Some(gb) = self.gearbox else { return mode };
        let clutch = matches!(
            self.powertrain,
            Powertrain::Icem {
                clutch: Some(_),
                ..
            }
        );
        let Some(reads) = self.schedule_reads(&mode) else {
            return mode;
        };
        if engaging && !(clutch && mode.downshift) {
            return mode;
        }
        // up only on the engine's speed (with the lever pulled the schedule reads the hub and
        // shifts down only, as its events do)
        let mut up = !engaging && reads == Reads::Engine;
        for _ in 0..gb.gears {
            if mode.shift_end_s.is_some() {
                break;
            }
            let omega = match self.idx.engine {
                Some(i) if !clutch => y[i],
                _ => self
                    .driveline_in(&mode)
                    .rigid_prime_speed(y[self.idx.omega_front], y[self.idx.omega_rear]),
            };
            let step = if up
                && gb.upshift_event(omega, self.evaluate(t, y, &mode, None).throttle, mode.gear)
                    > 0.0
            {
                1
            } else if gb.downshift_event(omega, mode.gear) > 0.0 {
                -1
            } else {
                break;
            };
            mode = self.shift(mode, step, t);
            // an instant shift engages now: its downshift line is read next
            up = false;
            if !clutch {
                // the converter's engine speed follows the new gear only over time
                break;
            }
        }
        mode
    }

    /// What the gearbox's own schedule reads in `mode` (`docs/model.md` §7; `None`: it does
    /// not shift — no gearbox, the rider selects the gears, or a converter's or a centrifugal
    /// clutch's drive is disconnected). With the drive connected and the lever released, the
    /// engine's speed, both lines; with a lever clutch pulled (a phase's drive disconnected, or
    /// the co-simulation's lever), the clutch hub's, the downshift line only: the engine then
    /// runs free, the hub turns with the gear and the wheels, and a rider with the clutch in
    /// shifts down by the road's speed as the bike slows, never up (closing the throttle would
    /// otherwise lower the part-throttle upshift line below the hub).
    #[inline]
    fn schedule_reads(&self, mode: &Mode) -> Option<Reads> {
        if self.gearbox.is_none() || self.rider.selects_gears() {
            None
        } else if self.rider.phases()[mode.phase].drive_connected
            && self.rider.clutch_pulled() == 0.0
        {
            Some(Reads::Engine)
        } else if self.has_lever_clutch() {
            Some(Reads::Hub)
        } else {
            None
        }
    }

    /// The speed the shift lines are read at in `mode`, from the engine's speed `omega_e` and
    /// the prime-mover shaft's `omega_hub`, and whether the upshift line is read too
    /// ([`Vehicle::schedule_reads`]; `None`: the schedule does not shift).
    #[inline]
    fn line_speed(&self, mode: &Mode, omega_e: f64, omega_hub: f64) -> Option<(f64, bool)> {
        self.schedule_reads(mode).map(|r| match r {
            Reads::Engine => (omega_e, true),
            Reads::Hub => (omega_hub, false),
        })
    }

    /// The rider selects gear index `target` (0 = first) at `t`: if it is not the gear
    /// engaged, a shift to it starts now (the drive is interrupted for the shift time, then
    /// the gear engages), as a phase's `gear` does (`docs/model.md` §7, §10).
    pub fn select_gear(&self, mut mode: Mode, target: usize, t: f64) -> Mode {
        if let Some(gb) = self.gearbox {
            if target != mode.gear && target < gb.gears {
                mode.downshift = target < mode.gear;
                mode.gear = target;
                if gb.shift_time_s > 0.0 {
                    mode.shift_end_s = Some(t + gb.shift_time_s);
                }
            }
        }
        mode
    }

    /// Enter the next rider phase at `(t, y)`.
    pub fn enter_next_phase(&self, mut mode: Mode, t: f64, y: &mut [f64]) -> Mode {
        let was = self
            .rider
            .inputs(mode.phase, mode.phase_start_s, t)
            .drive_connected;
        mode.phase += 1;
        mode.phase_start_s = t;
        mode.ramp_end_s = self.next_ramp_end(mode.phase, t, t);
        // the rider's gear: a shift to it (interruption, then engagement) if it differs
        if let Some(g) = self.rider.phases()[mode.phase].gear {
            mode = self.select_gear(mode, g as usize - 1, t);
        }
        let now = self.rider.inputs(mode.phase, t, t).drive_connected;
        if was && !now && !self.series() {
            // the shaft leaves the wheels at the speed it had with them (removes drift)
            if let Some(i) = self.idx.prime {
                y[i] = self
                    .driveline
                    .rigid_prime_speed(y[self.idx.omega_front], y[self.idx.omega_rear]);
            }
        }
        // the schedule reads its lines as the phase begins (a lever let out, a throttle
        // closed below a part-throttle line: the engine may be beyond one already)
        let mode = self.shift_on(mode, t, y, false);
        self.settle(mode, t, y)
    }

    /// A lifted wheel touches down (`docs/model.md` §Lift-off): the ground spins it up to
    /// the rolling speed at once (an impulsive slip phase), with the impulse `P` conserving
    /// momentum between the wheel and the body: `n·Jw·(ω' − ω) = r·P`, `m·(v' − v) = −P`,
    /// `r·ω' = v'`. The kinetic energy it dissipates is booked to the tire-slip entry, so
    /// the ledger stays closed. (A wheel in the air keeps its speed; without this a wheel
    /// lifted at launch would land locked and the quasi-static loop would flip to a stoppie.)
    fn touch_down(&self, wheel: LiftOff, t: f64, y: &mut [f64], mode: &Mode) {
        let ix = &self.idx;
        let (w_i, lag_i) = match wheel {
            LiftOff::Front => (ix.omega_front, ix.lag_front),
            LiftOff::Rear => (ix.omega_rear, ix.lag_rear),
            LiftOff::None => return,
        };
        let before = self.evaluate(t, y, mode, None).stored_energy_j;
        let r = self.tire.radius_m;
        let nj = self.body.n * self.tire.inertia_kg_m2;
        let m = self.body.mass_kg;
        let v = y[ix.vx];
        let v1 = (r * m * v + nj * y[w_i]) / (r * m + nj / r);
        y[ix.vx] = v1;
        y[w_i] = v1 / r;
        if let Some(i) = lag_i {
            y[i] = 0.0;
        }
        let after = self.evaluate(t, y, mode, None).stored_energy_j;
        if let Some(i) = ix.ledger.state(Entry::TireSlip) {
            y[i] += before - after;
        }
    }

    /// Apply event `index` that occurred at `(t, y)` in `mode`.
    pub fn transition(&self, mode: Mode, index: usize, t: f64, y: &mut [f64]) -> Transition {
        let mut m = mode;
        match index {
            // a point onto the next or the previous segment: the state is the one the event
            // was located on, past the boundary to the bit, so the re-indexing of every point
            // (`settle`) gives it its new segment
            i if i < event::LIFT => return Transition::Continue(self.settle(m, t, y)),
            event::LIFT => {
                let (c, _) = self.contact_at(t, y, &mode);
                m.lift = match mode.lift {
                    LiftOff::None => lifting_wheel(&c.lt),
                    up => {
                        self.touch_down(up, t, y, &mode);
                        LiftOff::None
                    }
                };
            }
            event::DISTANCE => return Transition::Continue(self.enter_next_phase(mode, t, y)),
            // an instant shift (no shift time) engages at once: the schedule reads its lines
            event::UPSHIFT => m = self.shift_on(self.shift(mode, 1, t), t, y, true),
            event::DOWNSHIFT => m = self.shift_on(self.shift(mode, -1, t), t, y, true),
            // the next piece of the converter's law or of the engine's window; no other mode
            // changes. The state is the one the event was located on, past the kink to the bit
            // (its event function > 0), so the old piece no longer holds and the speeds' own
            // piece is taken: the neighbour across the kink (or further, if the speed ratio
            // jumped past it: the engine back from standstill).
            event::CONVERTER_DOWN..=event::WINDOW_UP => {
                self.hold_pieces(&mut m, t, y);
                return Transition::Continue(m);
            }
            _ => return Transition::Terminate,
        }
        Transition::Continue(self.settle(m, t, y))
    }
}

/// Which wheel lifts when both were down: the one whose load the both-wheels solution makes
/// negative, else the one the sign of the resultant unloads (`docs/model.md` §11).
fn lifting_wheel(lt: &crate::chassis::body::LoadTransfer) -> LiftOff {
    match Body::lift_from_loads(lt) {
        LiftOff::None if lt.resultant_n >= 0.0 => LiftOff::Front,
        LiftOff::None => LiftOff::Rear,
        l => l,
    }
}

/// The vehicle in one mode, as the solver sees it.
#[derive(Debug, Clone, Copy)]
pub struct Running<'a> {
    /// The vehicle.
    pub vehicle: &'a Vehicle,
    /// Its mode until the next event.
    pub mode: Mode,
}

impl OdeSystem for Running<'_> {
    fn dyn_dim(&self) -> usize {
        self.vehicle.idx.dyn_dim
    }

    fn dim(&self) -> usize {
        self.vehicle.idx.dim
    }

    #[inline]
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        self.vehicle.evaluate(t, y, &self.mode, Some(dy));
    }

    fn jacobian(
        &self,
        t: f64,
        y: &[f64],
        f: &mut [f64],
        jac: &mut [[f64; MAX_STATES]; MAX_DYN],
    ) -> bool {
        self.vehicle.jacobian(t, y, &self.mode, f, jac);
        true
    }

    fn jacobian_events(
        &self,
        t: f64,
        y: &[f64],
        f: &mut [f64],
        jac: &mut [[f64; MAX_STATES]; MAX_DYN],
        g: &mut [f64],
    ) -> bool {
        self.vehicle
            .jacobian_events(t, y, &self.mode, f, jac, Some(g));
        true
    }

    fn autonomous(&self) -> bool {
        // time enters only through a speed trace or an input ramp in progress (a brake ramp,
        // a lever let-in)
        self.vehicle.rider.follower.is_none() && self.mode.ramp_end_s.is_none()
    }

    fn scale(&self, i: usize) -> f64 {
        self.vehicle.idx.scale[i]
    }

    fn event_count(&self) -> usize {
        event::COUNT
    }

    fn events(&self, t: f64, y: &[f64], g: &mut [f64]) {
        self.vehicle.events(t, y, &self.mode, g);
    }

    fn event(&self, index: usize, t: f64, y: &[f64]) -> f64 {
        self.vehicle.event(index, t, y, &self.mode)
    }

    #[inline]
    fn rhs_events(&self, t: f64, y: &[f64], dy: &mut [f64], g: &mut [f64]) {
        self.vehicle
            .evaluate_with_events(t, y, &self.mode, Some(dy), Some(g));
    }
}
