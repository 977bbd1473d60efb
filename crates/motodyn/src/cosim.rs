//! Co-simulation: the vehicle stepped from outside — an FMU's `doStep`, someone else's rider
//! or controller — with its inputs held over each communication step (`docs/model.md` §19).
//!
//! [`CoSimulation`] owns the state between steps: time, state vector, the discrete mode (gear,
//! lift-off) and the solver's next step size. Each [`CoSimulation::step`] rebuilds the road
//! from the inputs (a uniform road of the input grade and the scenario's surface scaled by
//! the input friction scale), gives the commanded rider the input commands, and integrates
//! with the same solver and events as `motodyn run` ([`crate::simulate::drive_from`]).
//! [`Interface`] lists the variables an importer sees: inputs, outputs (the time-series
//! channels and the energy ledger) and the scenario's numeric keys as parameters.

use crate::error::{ParamError, ParamErrors};
use crate::output::{self, Value as Channel};
use crate::rider::Rider;
use crate::road::{route::Route, RoadCondition};
use crate::scenario::Scenario;
use crate::simulate::{drive_from, sample, Sample};
use crate::solver::{SolverOptions, SolverStats, MAX_STATES};
use crate::vehicle::{Entry, Mode, Vehicle};
use toml::Value;

/// The inputs, held over a communication step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoInputs {
    /// Throttle command ∈ [0, 1] (ICEM throttle, EM PWM or torque reference).
    pub throttle: f64,
    /// Front brake command ∈ [0, 1] (fraction of `brakes.front_max_torque_n_m`).
    pub brake_front: f64,
    /// Rear brake command ∈ [0, 1].
    pub brake_rear: f64,
    /// Road grade, % (rise per 100 m run; uphill positive), within ±100 %.
    pub grade_percent: f64,
    /// Friction scale λμ on the surface's μ(κ), in [0.001, 3].
    pub friction_scale: f64,
    /// Gear selected: 0 = the gearbox's own shift schedule, k = gear k held (shifted to, with
    /// the gearbox's shift time, when it changes). Only with a gearbox; a whole number.
    pub gear: f64,
    /// How far the clutch lever is pulled ∈ [0, 1]: 0 released (the clutch engaged), 1
    /// pulled in (disengaged); a lever clutch's engagement is `1 − clutch`. Only with a
    /// lever clutch.
    pub clutch: f64,
}

/// One input of the interface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InputSpec {
    /// Name (units in the name where it has one).
    pub name: &'static str,
    /// Unit (`1`: dimensionless).
    pub unit: &'static str,
    /// Smallest value accepted.
    pub min: f64,
    /// Largest value accepted.
    pub max: f64,
    /// What it is.
    pub meaning: &'static str,
    /// Whether it changes only at communication points by whole steps (FMI `discrete`).
    pub discrete: bool,
}

/// Index of `gear_command` in [`INPUTS`].
pub const GEAR_INPUT: usize = 5;

/// Index of `clutch_command` in [`INPUTS`].
pub const CLUTCH_INPUT: usize = 6;

/// The inputs, in value-reference order.
pub const INPUTS: [InputSpec; 7] = [
    InputSpec {
        name: "throttle_command",
        unit: "1",
        min: 0.0,
        max: 1.0,
        meaning: "throttle command (ICEM throttle, EM PWM or torque reference)",
        discrete: false,
    },
    InputSpec {
        name: "brake_command_front",
        unit: "1",
        min: 0.0,
        max: 1.0,
        meaning: "front brake command, a fraction of brakes.front_max_torque_n_m (through the actuator lag)",
        discrete: false,
    },
    InputSpec {
        name: "brake_command_rear",
        unit: "1",
        min: 0.0,
        max: 1.0,
        meaning: "rear brake command, a fraction of brakes.rear_max_torque_n_m (through the actuator lag)",
        discrete: false,
    },
    InputSpec {
        name: "grade_percent",
        unit: "%",
        min: -100.0,
        max: 100.0,
        meaning: "road grade under the whole vehicle, rise per 100 m run (uphill positive)",
        discrete: false,
    },
    InputSpec {
        name: "friction_scale",
        unit: "1",
        min: 0.001,
        max: 3.0,
        meaning: "friction scale on the surface's mu(kappa) (1: the scenario's surface)",
        discrete: false,
    },
    InputSpec {
        name: "gear_command",
        unit: "1",
        min: 0.0,
        max: crate::powertrain::gearbox::MAX_GEARS as f64,
        meaning: "gear selected: 0 = the gearbox's shift schedule, k = gear k held (a change shifts with the shift time); only with a gearbox",
        discrete: true,
    },
    InputSpec {
        name: "clutch_command",
        unit: "1",
        min: 0.0,
        max: 1.0,
        meaning: "clutch lever: 0 = released (engaged), 1 = pulled in (disengaged), engagement 1 - clutch_command; while it is not 0 the shift schedule reads the clutch hub's speed; only with a lever clutch",
        discrete: false,
    },
];

impl CoInputs {
    /// As an array in [`INPUTS`] order.
    pub fn to_array(self) -> [f64; 7] {
        [
            self.throttle,
            self.brake_front,
            self.brake_rear,
            self.grade_percent,
            self.friction_scale,
            self.gear,
            self.clutch,
        ]
    }

    /// Input `i` of [`INPUTS`] set to `v`, checked against its range.
    pub fn set(&mut self, i: usize, v: f64) -> Result<(), String> {
        let spec = INPUTS
            .get(i)
            .ok_or_else(|| format!("input {i}: there are {} inputs", INPUTS.len()))?;
        if !(v.is_finite() && v >= spec.min && v <= spec.max) {
            return Err(format!(
                "{} = {v}: expected a number in [{}, {}]",
                spec.name, spec.min, spec.max
            ));
        }
        if spec.discrete && v.fract() != 0.0 {
            return Err(format!(
                "{} = {v}: expected a whole number (0 = the shift schedule, or a gear)",
                spec.name
            ));
        }
        match i {
            0 => self.throttle = v,
            1 => self.brake_front = v,
            2 => self.brake_rear = v,
            3 => self.grade_percent = v,
            4 => self.friction_scale = v,
            GEAR_INPUT => self.gear = v,
            _ => self.clutch = v,
        }
        Ok(())
    }
}

/// A scalar numeric parameter: a scenario key and its value.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    /// A real number.
    Real(f64),
    /// An integer.
    Integer(i64),
}

/// One output: a time-series channel or a ledger entry.
#[derive(Debug, Clone)]
pub struct OutputSpec {
    /// Name: the time-series column (`speed_km_per_h`), or `energy.<entry>_j`.
    pub name: String,
    /// Unit (`1`: dimensionless).
    pub unit: &'static str,
    /// What it is.
    pub meaning: String,
    /// Where its value comes from.
    pub source: OutputSource,
}

/// Where an output's value comes from.
#[derive(Debug, Clone, Copy)]
pub enum OutputSource {
    /// A number channel of [`output::CHANNELS`].
    Channel(fn(&Sample) -> f64),
    /// A ledger entry.
    Energy(Entry),
}

impl OutputSource {
    /// The value in `s`.
    pub fn value(&self, s: &Sample) -> f64 {
        match self {
            OutputSource::Channel(f) => f(s),
            OutputSource::Energy(e) => s.energy(*e),
        }
    }
}

/// Keys that are not parameters of a co-simulation: what its inputs and its importer set
/// (the throttle and the grade are inputs, the time grid is the importer's) and the sections
/// of riders it does not have.
const NOT_PARAMETERS: [&str; 9] = [
    "throttle",
    "tire.crown_radius_m",
    "body.grade_deg",
    "run.duration_s",
    "run.output_interval_s",
    "manoeuvre.",
    "follower.",
    "look_ahead.",
    "format",
];

/// Channels that are not outputs of a co-simulation: its road is straight (no lateral
/// acceleration, lean or lateral grip use; `tire.crown_radius_m` is not a parameter either)
/// and its drive always connected.
const NOT_OUTPUTS: [&str; 5] = [
    "lateral_acceleration_m_per_s2",
    "lean_deg",
    "lateral_friction_use_front",
    "lateral_friction_use_rear",
    "drive_connected",
];

/// What a co-simulation carries from one step to the next beyond its scenario: the state to
/// save and to restore ([`CoSimulation::save`], [`CoSimulation::restore`]; an FMU's
/// `fmi2GetFMUstate` and its serialised state). A co-simulation built from the same scenario
/// and restored to it continues bit for bit as the one it was saved from.
#[derive(Debug, Clone, PartialEq)]
pub struct CoState {
    /// Fingerprint of the vehicle's state layout (which state sits where), so that a state
    /// is put back only onto a vehicle of the same states.
    pub layout: u64,
    /// Time reached, s.
    pub t: f64,
    /// State vector (the vehicle's `dim` states).
    pub y: Vec<f64>,
    /// Discrete mode.
    pub mode: Mode,
    /// The solver's next step size, s.
    pub next_step_s: f64,
    /// Relative tolerance in use.
    pub rtol: f64,
    /// Solver work so far.
    pub stats: SolverStats,
    /// The inputs held over the next step.
    pub inputs: CoInputs,
    /// The rider's commands of the last step (throttle, front and rear brake, gear selected
    /// or 0, clutch lever pulled): the outputs at `t` were computed with them, and the gear
    /// and the lever decide whether the schedule shifts.
    pub commands: [f64; 5],
    /// Grade (%) and friction scale of the road of the last step (`None`: no step yet).
    pub road_inputs: Option<(f64, f64)>,
}

/// `rtol` if it is a relative tolerance the solver takes ([`crate::simulate::RTOL_RANGE`]);
/// else the message that says what is accepted.
pub fn checked_rtol(rtol: f64) -> Result<f64, String> {
    let (lo, hi) = crate::simulate::RTOL_RANGE;
    if rtol.is_finite() && (lo..=hi).contains(&rtol) {
        Ok(rtol)
    } else {
        Err(format!(
            "tolerance {rtol}: expected a relative tolerance in [{lo:e}, {hi:e}]"
        ))
    }
}

/// A fingerprint of `v`'s state layout: which state sits where (not their scales), FNV-1a
/// over its description.
fn layout_of(v: &Vehicle) -> u64 {
    let mut idx = v.idx;
    idx.scale = [0.0; MAX_STATES];
    format!("{idx:?}")
        .bytes()
        .fold(0xcbf2_9ce4_8422_2325, |h, b| {
            (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
        })
}

/// The variables an importer sees, for one scenario.
#[derive(Debug, Clone)]
pub struct Interface {
    /// The inputs this vehicle has, as indices of [`INPUTS`] (`gear_command` only with a
    /// gearbox, `clutch_command` only with a lever clutch).
    pub inputs: Vec<usize>,
    /// Start values of the inputs (the scenario's throttle and grade, no brake, λμ = 1, the
    /// shift schedule).
    pub input_start: CoInputs,
    /// The outputs.
    pub outputs: Vec<OutputSpec>,
    /// The scenario's scalar numeric keys, dotted (`body.mass_kg`), with their values.
    pub parameters: Vec<(String, ParamValue)>,
}

impl Interface {
    /// The interface of `sc` (checked as [`CoSimulation::new`] checks it).
    pub fn of(sc: &Scenario) -> Result<Self, ParamErrors> {
        let sim = CoSimulation::new(sc)?;
        let kind = sc.params.powertrain;
        let mut outputs: Vec<OutputSpec> = output::channels(kind)
            // time is the importer's; the command channels are the inputs themselves
            .filter(|c| {
                c.name != "time_s"
                    && INPUTS.iter().all(|i| i.name != c.name)
                    && !NOT_OUTPUTS.contains(&c.name)
            })
            .filter_map(|c| match c.value {
                Channel::Number(f) => Some(OutputSpec {
                    name: c.name.to_string(),
                    unit: c.unit,
                    meaning: c.meaning.to_string(),
                    source: OutputSource::Channel(f),
                }),
                Channel::Text(_) => None,
            })
            .collect();
        for &e in sim.vehicle.ledger().entries() {
            outputs.push(OutputSpec {
                name: format!("energy.{}_j", e.name()),
                unit: "J",
                meaning: e.meaning().to_string(),
                source: OutputSource::Energy(e),
            });
        }
        let mut parameters = Vec::new();
        flatten("", &Value::Table(sc.to_table()), &mut parameters);
        let abs = sc.params.abs.enabled;
        parameters.retain(|(k, _)| {
            !NOT_PARAMETERS
                .iter()
                .any(|p| k == p || (p.ends_with('.') && k.starts_with(p)))
                // the ABS tuning only matters with the ABS (abs.enabled is structure)
                && (abs || !k.starts_with("abs."))
        });
        let inputs = (0..INPUTS.len())
            .filter(|&i| match i {
                GEAR_INPUT => sim.vehicle.gearbox.is_some(),
                CLUTCH_INPUT => sim.vehicle.has_lever_clutch(),
                _ => true,
            })
            .collect();
        Ok(Self {
            inputs,
            input_start: sim.inputs,
            outputs,
            parameters,
        })
    }
}

/// The scalar numbers under `v`, by dotted key (arrays are structure: not listed).
fn flatten(prefix: &str, v: &Value, out: &mut Vec<(String, ParamValue)>) {
    match v {
        Value::Table(t) => {
            for (k, v) in t {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&key, v, out);
            }
        }
        Value::Float(x) => out.push((prefix.to_string(), ParamValue::Real(*x))),
        Value::Integer(i) => out.push((prefix.to_string(), ParamValue::Integer(*i))),
        _ => {}
    }
}

/// The override text `key=value` that sets `key` to `v` (for [`crate::scenario::parse`]).
pub fn override_text(key: &str, v: &ParamValue) -> String {
    match v {
        ParamValue::Integer(i) => format!("{key}={i}"),
        ParamValue::Real(x) if x.is_nan() => format!("{key}=nan"),
        ParamValue::Real(x) if x.is_infinite() => {
            format!("{key}={}inf", if *x < 0.0 { "-" } else { "" })
        }
        ParamValue::Real(x) => format!("{key}={x:?}"),
    }
}

/// The vehicle of a scenario stepped from outside.
#[derive(Debug, Clone)]
pub struct CoSimulation {
    vehicle: Vehicle,
    road: RoadCondition,
    /// The scenario's road, before any step's inputs replaced it.
    start_route: Route,
    /// The grade and friction scale the route was last built from (`None`: not yet).
    road_inputs: Option<(f64, f64)>,
    inputs: CoInputs,
    t: f64,
    y: [f64; MAX_STATES],
    mode: Mode,
    next_step_s: f64,
    options: SolverOptions,
    stats: SolverStats,
    now: Sample,
}

impl CoSimulation {
    /// The vehicle of `sc` at t = 0 in its initial state, ridden by a commanded rider; the
    /// road is uniform (the scenario's surface; grade and friction scale are inputs), so a
    /// scenario with a `[rider]` schedule or a `[[route.segment]]` list is refused.
    pub fn new(sc: &Scenario) -> Result<Self, ParamErrors> {
        let refuse = |key: &str, what: &str| {
            ParamErrors(vec![ParamError::new(
                key,
                "(a section)",
                format!("no [{key}] section in a co-simulation: {what}"),
            )])
        };
        if sc.sections.rider.is_some() {
            return Err(refuse(
                "rider",
                "the rider is the inputs throttle_command, brake_command_front and brake_command_rear",
            ));
        }
        if sc.sections.route.is_some() {
            return Err(refuse(
                "route",
                "the road is the scenario's surface, with the inputs grade_percent and friction_scale",
            ));
        }
        let p = &sc.params;
        let inputs = CoInputs {
            throttle: p.throttle,
            brake_front: 0.0,
            brake_rear: 0.0,
            grade_percent: 100.0 * p.body.grade_deg.to_radians().tan(),
            friction_scale: 1.0,
            gear: 0.0,
            clutch: 0.0,
        };
        let mut setup = sc.setup();
        setup.rider = Rider::commanded(inputs.throttle, 0.0, 0.0)
            .map_err(|e| ParamErrors(vec![ParamError::new("throttle", p.throttle, e.0)]))?;
        let vehicle = Vehicle::build(p, setup)?;
        let road = vehicle.route.segment(0).road;
        let y0 = vehicle.initial_state();
        let mode = vehicle.initial_mode(0.0, &y0);
        let mut y = [0.0; MAX_STATES];
        y[..y0.len()].copy_from_slice(&y0);
        let options = sc.run.solver_options();
        let now = sample(&vehicle, 0.0, &y0, &mode);
        Ok(Self {
            next_step_s: options.initial_step_s,
            start_route: vehicle.route.clone(),
            vehicle,
            road,
            road_inputs: None,
            inputs,
            t: 0.0,
            y,
            mode,
            options,
            stats: SolverStats::default(),
            now,
        })
    }

    /// Start at time `t0` instead of 0 (before the first step).
    pub fn set_start_time(&mut self, t0: f64) -> Result<(), String> {
        if !t0.is_finite() {
            return Err(format!("start time {t0} s: expected a finite time"));
        }
        if self.stats.steps > 0 {
            return Err("the start time is set before the first step".into());
        }
        let n = self.vehicle.idx.dim;
        self.t = t0;
        self.mode = self.vehicle.initial_mode(t0, &self.y[..n]);
        self.now = sample(&self.vehicle, t0, &self.y[..n], &self.mode);
        Ok(())
    }

    /// The relative tolerance of the integrator (in [`crate::simulate::RTOL_RANGE`]).
    pub fn set_rtol(&mut self, rtol: f64) -> Result<(), String> {
        self.options.rtol = checked_rtol(rtol)?;
        Ok(())
    }

    /// The inputs held from now on.
    pub fn inputs(&self) -> CoInputs {
        self.inputs
    }

    /// Hold `inputs` from the next step on (each checked against its range in [`INPUTS`]).
    pub fn set_inputs(&mut self, inputs: CoInputs) -> Result<(), String> {
        self.inputs = self.checked(inputs)?;
        Ok(())
    }

    /// `inputs`, each checked against its range in [`INPUTS`], the gear against this
    /// vehicle's gearbox and the clutch lever against its clutch (nothing is set).
    pub fn checked(&self, inputs: CoInputs) -> Result<CoInputs, String> {
        let mut checked = self.inputs;
        for (i, v) in inputs.to_array().into_iter().enumerate() {
            checked.set(i, v)?;
        }
        let gears = self.vehicle.gearbox.as_ref().map_or(0, |g| g.gears);
        if checked.gear > gears as f64 {
            return Err(if gears == 0 {
                format!(
                    "gear_command = {}: expected 0 (this vehicle has no gearbox)",
                    checked.gear
                )
            } else {
                format!(
                    "gear_command = {}: expected 0 (the shift schedule) or a gear from 1 to {gears}",
                    checked.gear
                )
            });
        }
        if checked.clutch != 0.0 && !self.vehicle.has_lever_clutch() {
            return Err(format!(
                "clutch_command = {}: expected 0 (this vehicle has no lever clutch; only \
                 coupling = \"clutch\" with clutch.engagement = \"lever\" has one)",
                checked.clutch
            ));
        }
        Ok(checked)
    }

    /// Time reached, s.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Everything observable at the time reached (outputs read from here).
    pub fn now(&self) -> &Sample {
        &self.now
    }

    /// The vehicle (its rider and road as of the last step).
    pub fn vehicle(&self) -> &Vehicle {
        &self.vehicle
    }

    /// Solver work so far.
    pub fn stats(&self) -> SolverStats {
        self.stats
    }

    /// Integrate over `[time(), time() + h]` with the inputs held. On failure the state stays
    /// where the solver stopped (the time says where).
    pub fn step(&mut self, h: f64) -> Result<(), crate::error::SimError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(crate::error::SimError::StepSizeTooSmall {
                time_s: self.t,
                step_s: h,
            });
        }
        let i = self.inputs;
        self.vehicle
            .rider
            .set_commands(i.throttle, i.brake_front, i.brake_rear)
            .expect("a commanded rider, inputs checked by set_inputs");
        let n = self.vehicle.idx.dim;
        // the gear selected: held (the schedule stops), shifted to now if it is another; the
        // clutch lever: while it is pulled the schedule shifts down on the hub's speed
        let gear = (i.gear > 0.0).then_some(i.gear as u32);
        let rider = &self.vehicle.rider;
        let handed_back =
            rider.phases()[0].gear.is_some() || (rider.clutch_pulled() > 0.0 && i.clutch == 0.0);
        self.vehicle
            .rider
            .set_gear(gear)
            .and_then(|()| self.vehicle.rider.set_clutch(i.clutch))
            .expect("a commanded rider, the gear and the lever checked by set_inputs");
        let before = self.mode;
        match gear {
            Some(g) => self.mode = self.vehicle.select_gear(self.mode, g as usize - 1, self.t),
            // the schedule takes the gears back: its lines are crossings, so one the engine
            // is already beyond is read now (and again at the end of each shift it starts)
            None if handed_back => {
                self.mode = self
                    .vehicle
                    .shift_on(self.mode, self.t, &self.y[..n], false)
            }
            None => {}
        }
        let road = (i.grade_percent, i.friction_scale);
        let new_road = self.road_inputs != Some(road);
        if new_road {
            self.set_road(road);
        }
        if new_road || self.mode != before {
            // a new grade or grip, or a shift begun (the drive interrupted), may lift a wheel
            // or set one down: the mode follows the state
            self.mode = self.vehicle.settle(self.mode, self.t, &self.y[..n]);
        }
        let t_end = self.t + h;
        let options = SolverOptions {
            initial_step_s: self.next_step_s.min(h),
            max_steps: self
                .options
                .max_steps
                .saturating_sub(self.stats.steps + self.stats.rejected_steps)
                .max(1),
            ..self.options
        };
        let res = drive_from(
            &self.vehicle,
            self.t,
            &self.y[..n],
            self.mode,
            t_end,
            options,
            |_, _| true,
        );
        match res {
            Ok(end) => {
                self.stats += end.stats;
                self.y[..n].copy_from_slice(&end.y[..n]);
                self.t = if end.terminated { end.t } else { t_end };
                self.mode = end.mode;
                self.next_step_s = end.next_step_s.max(1e-9);
                self.now = sample(&self.vehicle, self.t, &self.y[..n], &self.mode);
                Ok(())
            }
            Err(f) => {
                self.stats += f.stats;
                Err(f.error)
            }
        }
    }

    /// The uniform road of grade `road.0` % and friction scale `road.1` on the scenario's
    /// surface.
    fn set_road(&mut self, road: (f64, f64)) {
        self.vehicle.route = Route::uniform(
            (road.0 / 100.0).atan(),
            RoadCondition {
                friction_scale: road.1,
                ..self.road
            },
        );
        self.road_inputs = Some(road);
    }

    /// The state to carry on from later ([`CoSimulation::restore`]).
    pub fn save(&self) -> CoState {
        let p = &self.vehicle.rider.phases()[0];
        CoState {
            layout: layout_of(&self.vehicle),
            t: self.t,
            y: self.y[..self.vehicle.idx.dim].to_vec(),
            mode: self.mode,
            next_step_s: self.next_step_s,
            rtol: self.options.rtol,
            stats: self.stats,
            inputs: self.inputs,
            commands: [
                p.throttle,
                p.brake_front,
                p.brake_rear,
                p.gear.map_or(0.0, f64::from),
                self.vehicle.rider.clutch_pulled(),
            ],
            road_inputs: self.road_inputs,
        }
    }

    /// Carry on from `s`, saved from a co-simulation of the same scenario: every value is
    /// checked (the length of the state, finite numbers, the mode's gear and route segments,
    /// the inputs' ranges), so a state from elsewhere is refused with the reason.
    pub fn restore(&mut self, s: &CoState) -> Result<(), String> {
        let n = self.vehicle.idx.dim;
        if s.y.len() != n || s.layout != layout_of(&self.vehicle) {
            return Err(format!(
                "the state has {} values in layout {:016x}, this vehicle {n} in {:016x}: it was saved from a vehicle of other states",
                s.y.len(),
                s.layout,
                layout_of(&self.vehicle)
            ));
        }
        if let Some(k) = s.y.iter().position(|v| !v.is_finite()) {
            return Err(format!("state value {k} is {}: expected finite", s.y[k]));
        }
        if !(s.t.is_finite() && s.next_step_s.is_finite() && s.next_step_s > 0.0) {
            return Err(format!(
                "time {} s, next step {} s: expected finite, the step > 0",
                s.t, s.next_step_s
            ));
        }
        let gears = self.vehicle.gearbox.as_ref().map_or(1, |g| g.gears);
        if s.mode.gear >= gears || s.mode.seg.iter().any(|&g| g != 0) || s.mode.phase != 0 {
            return Err(format!(
                "mode gear {} (this vehicle has {}), route segments {:?} and rider phase {}: expected a gear it has, segment 0 and phase 0 (the uniform road and the commanded rider)",
                s.mode.gear + 1,
                gears,
                s.mode.seg,
                s.mode.phase
            ));
        }
        let inputs = self.checked(s.inputs)?;
        let [throttle, front, rear, gear, clutch] = s.commands;
        let mut rider = self.vehicle.rider.clone();
        rider
            .set_commands(throttle, front, rear)
            .map_err(|e| format!("the last step's commands: {}", e.0))?;
        self.checked(CoInputs { gear, ..inputs })
            .map_err(|e| format!("the last step's gear: {e}"))?;
        rider
            .set_gear((gear > 0.0).then_some(gear as u32))
            .map_err(|e| format!("the last step's gear: {}", e.0))?;
        self.checked(CoInputs { clutch, ..inputs })
            .map_err(|e| format!("the last step's clutch lever: {e}"))?;
        rider
            .set_clutch(clutch)
            .map_err(|e| format!("the last step's clutch lever: {}", e.0))?;
        if let Some((grade_percent, friction_scale)) = s.road_inputs {
            self.checked(CoInputs {
                grade_percent,
                friction_scale,
                ..inputs
            })
            .map_err(|e| format!("the last step's road: {e}"))?;
        }
        let rtol = checked_rtol(s.rtol)?;
        // checked: now take it
        self.vehicle.rider = rider;
        match s.road_inputs {
            Some(road) => self.set_road(road),
            None => {
                self.vehicle.route = self.start_route.clone();
                self.road_inputs = None;
            }
        }
        self.t = s.t;
        self.y[..n].copy_from_slice(&s.y);
        self.mode = s.mode;
        self.next_step_s = s.next_step_s;
        self.options.rtol = rtol;
        self.stats = s.stats;
        self.inputs = inputs;
        self.now = sample(&self.vehicle, self.t, &self.y[..n], &self.mode);
        Ok(())
    }
}
