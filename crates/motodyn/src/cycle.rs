//! Drive cycles (issue 14): a vehicle ridden by the speed follower over a trace, and the report
//! of how well it followed and what it cost — `docs/model.md` §10.1 and §16.
//!
//! The report is computed from the run's samples (the rows written), so what it says is what
//! the time series shows: the band check per row, the intervals outside it with their cause,
//! and the energy per distance from the ledger.

use crate::error::ParamErrors;
use crate::powertrain::battery::Battery;
use crate::rider::{Rider, SpeedTrace};
use crate::road::RoadCondition;
use crate::scenario::Scenario;
use crate::simulate::{RunOptions, Sample, Summary};
use crate::units::m_s_to_km_h;
use crate::vehicle::{Powertrain, Vehicle};
use serde::Serialize;

/// The vehicle of scenario `sc` ridden over `trace` by the speed follower (`docs/model.md`
/// §10.1) with the scenario's `[follower]` parameters, on the road the trace's grade column
/// describes when it has one (on the scenario's surface), else on the scenario's own road.
/// `motodyn cycle`, Python's `cycle()` and a sweep's cycle cases build it alike; the caller
/// checks [`SpeedTrace::road_conflict`] first.
pub fn follower_vehicle(sc: &Scenario, trace: &SpeedTrace) -> Result<Vehicle, ParamErrors> {
    let mut setup = sc.setup();
    if trace.has_grade() {
        setup.route = trace.route(RoadCondition::of(&sc.params.surface));
    }
    setup.rider = Rider::follow(trace.clone(), sc.params.follower.clone());
    Vehicle::build(&sc.params, setup)
}

/// Interval of a ride's rows when none is asked for, s: `motodyn cycle`'s, Python's `cycle()`
/// and a sweep's cycle cases.
pub const DEFAULT_ROW_INTERVAL_S: f64 = 0.1;

/// The rows a ride over `duration_s` with a row every `interval_s` writes (the first at 0), and
/// the memory they take when kept for the report, MB.
pub fn kept_rows(duration_s: f64, interval_s: f64) -> (f64, f64) {
    let rows = (duration_s / interval_s).ceil() + 1.0;
    (rows, rows * std::mem::size_of::<Sample>() as f64 / 1e6)
}

/// The run options of a ride over `trace`: the scenario's, ending with the trace, with a row
/// every `interval_s`.
pub fn ride_options(sc: &Scenario, trace: &SpeedTrace, interval_s: f64) -> RunOptions {
    RunOptions {
        duration_s: trace.duration_s(),
        output_interval_s: interval_s,
        ..sc.run
    }
}

/// A row counts as outside the band when it misses it by more than this, m/s: a vehicle held
/// on its brakes at a stop on a climb creeps backwards at a few mm/s, the brakes' regularised
/// hold (docs/model.md §10.1; measured 2.2 mm/s for the naked-650 on 5 %), which is no
/// excursion.
pub const BAND_SLACK_M_S: f64 = 0.01;

/// A throttle at or above this fraction of the powertrain's largest wheel force is
/// power-limited (issue 14: "wheel power above 95 % of what the powertrain can give").
pub const POWER_LIMITED_THROTTLE: f64 = 0.95;

/// Why the vehicle was outside the band.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Cause {
    /// The throttle at ≥ 95 % of the powertrain's largest wheel force.
    Power,
    /// A wheel's slip beyond the peak of the surface under it, or a tire at the share of its
    /// peak force the rider uses at most (`follower.grip_use`).
    Grip,
    /// A brake at its full level.
    Brakes,
    /// None of these: the rider's own lag (the controller).
    Rider,
}

/// An interval outside the band.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Excursion {
    /// First row outside, s.
    pub start_s: f64,
    /// Last row outside, s.
    pub end_s: f64,
    /// Largest distance from the band, km/h.
    pub worst_km_per_h: f64,
    /// Above (`true`) or below the band at the worst row.
    pub above: bool,
    /// The cause at most rows of the interval.
    pub cause: Cause,
    /// Whether the test procedure tolerates it: shorter than 2 s, or below the band with the
    /// powertrain at its limit (cause `power`) — the rules of the motorcycle and car cycles'
    /// tolerance texts (docs/model.md §10.1).
    pub tolerated: bool,
}

/// Excursions shorter than this are tolerated by the cycles' tolerance rules, s.
pub const TOLERATED_EXCURSION_S: f64 = 2.0;

/// Energy per distance.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EnergyPerDistance {
    /// Distance ridden, km.
    pub distance_km: f64,
    /// Energy drawn from the source (engine shaft work or battery chemical energy), Wh/km.
    pub drawn_wh_per_km: f64,
    /// Energy returned to the battery, Wh/km (0 without regeneration).
    pub regenerated_wh_per_km: f64,
    /// Net: drawn less regenerated, Wh/km.
    pub net_wh_per_km: f64,
    /// State of charge at the start and the end (EM).
    pub soc_start: Option<f64>,
    /// State of charge at the end (EM).
    pub soc_end: Option<f64>,
    /// The battery's chemical energy from full to empty, Wh (EM): `Q·∫V(x)dx`.
    pub battery_energy_wh: Option<f64>,
    /// Range at this net consumption from a full battery to empty, km (EM).
    pub range_km: Option<f64>,
    /// Fuel burnt, kg (ICEM with a fuel model).
    pub fuel_kg: Option<f64>,
    /// Fuel per distance, l/100 km.
    pub fuel_l_per_100km: Option<f64>,
    /// CO₂ per distance, g/km (from the fuel's CO₂ per energy).
    pub co2_g_per_km: Option<f64>,
    /// Brake work of the engine (the source less the engine's friction) over the fuel energy.
    pub engine_efficiency: Option<f64>,
    /// Every ledger entry over the cycle, Wh/km, by name.
    pub ledger_wh_per_km: Vec<(String, f64)>,
}

/// How well the trace was followed and what it cost.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CycleReport {
    /// The trace's name.
    pub cycle: String,
    /// The trace's duration, s, and distance, m.
    pub trace_duration_s: f64,
    /// The trace's distance, m.
    pub trace_distance_m: f64,
    /// The band: ± speed, km/h.
    pub band_speed_km_per_h: f64,
    /// The band: ± time, s.
    pub band_time_s: f64,
    /// Rows checked.
    pub rows: usize,
    /// Rows outside the band.
    pub rows_outside: usize,
    /// Largest |v − v_trace|, km/h.
    pub worst_speed_error_km_per_h: f64,
    /// Root-mean-square speed error, km/h.
    pub rms_speed_error_km_per_h: f64,
    /// Every interval outside the band, with its cause.
    pub excursions: Vec<Excursion>,
    /// How many of them the tolerance rules do not tolerate.
    pub excursions_not_tolerated: usize,
    /// Energy per distance.
    pub energy: EnergyPerDistance,
}

/// The battery's chemical energy from full to empty, J: `Q·∫₀¹ V(x) dx` (Simpson, 2000
/// intervals: the curve bends sharply near empty, where 200 intervals were 2.5e-7 off its
/// closed form, a test found).
pub fn battery_energy_j(b: &Battery) -> f64 {
    let n = 2000;
    let h = 1.0 / n as f64;
    let mut s = b.open_circuit_voltage(0.0) + b.open_circuit_voltage(1.0);
    for k in 1..n {
        let w = if k % 2 == 1 { 4.0 } else { 2.0 };
        s += w * b.open_circuit_voltage(k as f64 * h);
    }
    b.capacity_c * s * h / 3.0
}

impl CycleReport {
    /// The report of a cycle run of `vehicle` (whose rider follows a trace) from its rows.
    pub fn from_run(vehicle: &Vehicle, samples: &[Sample], summary: &Summary) -> Option<Self> {
        let f = vehicle.rider.follower.as_ref()?;
        let trace = &f.trace;
        let (dv, dt) = (f.params.band_speed_km_per_h / 3.6, f.params.band_time_s);
        let mut outside = 0;
        let mut worst: f64 = 0.0;
        let mut sq = 0.0;
        let mut excursions: Vec<Excursion> = Vec::new();
        let mut causes = [0usize; 4];
        let mut open: Option<Excursion> = None;
        let row_interval = match samples {
            [a, b, ..] => b.t - a.t,
            _ => 0.0,
        };
        let close =
            |open: &mut Option<Excursion>, causes: &mut [usize; 4], out: &mut Vec<Excursion>| {
                if let Some(mut e) = open.take() {
                    let all = [Cause::Power, Cause::Grip, Cause::Brakes, Cause::Rider];
                    let k = (0..4).max_by_key(|&k| (causes[k], 3 - k)).unwrap_or(3);
                    e.cause = all[k];
                    // (its rows stand for one row interval each)
                    e.tolerated = e.end_s - e.start_s + row_interval < TOLERATED_EXCURSION_S
                        || (!e.above && e.cause == Cause::Power);
                    out.push(e);
                }
                *causes = [0; 4];
            };
        for s in samples {
            let v = s.obs.vx_m_s;
            let target = trace.speed_at(s.t);
            worst = worst.max((v - target).abs());
            sq += (v - target) * (v - target);
            let (lo, hi) = trace.band(s.t, dv, dt);
            let miss = (lo - v).max(v - hi);
            if miss > BAND_SLACK_M_S {
                outside += 1;
                let cause = cause_of(vehicle, s);
                causes[cause as usize] += 1;
                let km = m_s_to_km_h(miss);
                match &mut open {
                    Some(e) => {
                        e.end_s = s.t;
                        if km > e.worst_km_per_h {
                            e.worst_km_per_h = km;
                            e.above = v > hi;
                        }
                    }
                    None => {
                        open = Some(Excursion {
                            start_s: s.t,
                            end_s: s.t,
                            worst_km_per_h: km,
                            above: v > hi,
                            cause,
                            tolerated: false,
                        })
                    }
                }
            } else {
                close(&mut open, &mut causes, &mut excursions);
            }
        }
        close(&mut open, &mut causes, &mut excursions);
        let rows = samples.len();
        Some(Self {
            cycle: trace.name.clone(),
            trace_duration_s: trace.duration_s(),
            trace_distance_m: trace.distance_m(),
            band_speed_km_per_h: f.params.band_speed_km_per_h,
            band_time_s: f.params.band_time_s,
            rows,
            rows_outside: outside,
            worst_speed_error_km_per_h: m_s_to_km_h(worst),
            rms_speed_error_km_per_h: m_s_to_km_h((sq / rows.max(1) as f64).sqrt()),
            excursions_not_tolerated: excursions.iter().filter(|e| !e.tolerated).count(),
            excursions,
            energy: energy_per_distance(vehicle, samples, summary),
        })
    }
}

/// Why row `s` is outside the band (see [`Cause`]).
fn cause_of(vehicle: &Vehicle, s: &Sample) -> Cause {
    let o = &s.obs;
    // a wheel beyond its peak slip is grip-limited, whatever the throttle
    let peak = |k: usize| vehicle.route.segment(o.segment[k]).peak_slip.abs();
    if o.slip_front.abs() > peak(0) || o.slip_rear.abs() > peak(2) {
        return Cause::Grip;
    }
    // a tire at the rider's grip limit (within 5 % of it: the wheel's own inertia takes a
    // little of the drive force the rider sets at that limit)
    if let Some(f) = &vehicle.rider.follower {
        let used = |k: usize, fx: f64, fz: f64| {
            let top = vehicle.peak_force(o.segment[k], fz);
            top > 0.0 && fx.abs() >= 0.95 * f.params.grip_use * top
        };
        if used(0, o.fx_front_n, o.fz_front_n) || used(2, o.fx_rear_n, o.fz_rear_n) {
            return Cause::Grip;
        }
    }
    if o.inputs.throttle >= POWER_LIMITED_THROTTLE {
        return Cause::Power;
    }
    if o.inputs.brake_front >= 0.999 || o.inputs.brake_rear >= 0.999 {
        return Cause::Brakes;
    }
    Cause::Rider
}

fn energy_per_distance(
    vehicle: &Vehicle,
    samples: &[Sample],
    summary: &Summary,
) -> EnergyPerDistance {
    let km = (summary.distance_m / 1000.0).max(1e-9);
    let wh = |j: f64| j / 3600.0 / km;
    let e = &summary.energy;
    let (first, last) = (samples.first(), samples.last());
    let battery = match vehicle.powertrain {
        Powertrain::Em { battery, .. } | Powertrain::Pmsm { battery, .. } => Some(battery),
        Powertrain::Icem { .. } => None,
    };
    let fuel = match vehicle.powertrain {
        Powertrain::Icem { fuel: Some(f), .. } => Some(f),
        _ => None,
    };
    let fuel_kg = fuel.map(|f| e.j(crate::vehicle::Entry::Fuel) / f.lhv_j_per_kg);
    let net = wh(e.source_j);
    let battery_wh = battery.map(|b| battery_energy_j(&b) / 3600.0);
    let mut ledger = Vec::new();
    if let (Some(a), Some(b)) = (first, last) {
        for &entry in vehicle.ledger().entries() {
            ledger.push((
                entry.name().to_string(),
                wh(b.energy(entry) - a.energy(entry)),
            ));
        }
    }
    EnergyPerDistance {
        distance_km: summary.distance_m / 1000.0,
        drawn_wh_per_km: net + wh(e.j(crate::vehicle::Entry::Regenerated)),
        regenerated_wh_per_km: wh(e.j(crate::vehicle::Entry::Regenerated)),
        net_wh_per_km: net,
        soc_start: battery.and(first.map(|s| s.obs.soc)),
        soc_end: battery.and(last.map(|s| s.obs.soc)),
        battery_energy_wh: battery_wh,
        range_km: battery_wh.and_then(|w| (net > 0.0).then(|| w / net)),
        fuel_kg,
        fuel_l_per_100km: fuel
            .zip(fuel_kg)
            .map(|(f, m)| m / f.density_kg_m3 * 1e3 / km * 100.0),
        co2_g_per_km: fuel.map(|f| e.j(crate::vehicle::Entry::Fuel) * f.co2_kg_per_j * 1e3 / km),
        engine_efficiency: fuel.and_then(|_| {
            (e.j(crate::vehicle::Entry::Fuel) > 0.0).then(|| {
                (e.source_j - e.j(crate::vehicle::Entry::EngineFriction))
                    / e.j(crate::vehicle::Entry::Fuel)
            })
        }),
        ledger_wh_per_km: ledger,
    }
}
