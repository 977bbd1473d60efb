//! Emergency stops (spec §7): reaction, braking with or without ABS, stopping distance, and
//! the largest speed from which the motorcycle stops within a sight distance.

use crate::chassis::body::LiftOff;
use crate::error::SimError;
use crate::simulate::LiftOffEvent;
use crate::solver::{OdeSystem, Rodas4, SolverOptions, SolverStats, MAX_STATES};
use crate::units::km_h_to_m_s;
use crate::vehicle::braking::BrakingVehicle;
use crate::vehicle::ModelParams;
use serde::Serialize;

/// Speed below which the motorcycle counts as stopped, m/s (the distance still to go from
/// there is below a millimetre).
pub const STOP_SPEED_M_S: f64 = 0.05;
/// Slip at or below which a braked wheel counts as locked.
pub const LOCK_SLIP: f64 = -0.9;
/// Output grid for events and peak deceleration, s.
const SAMPLE_S: f64 = 0.002;

/// A wheel locking up.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LockEvent {
    /// `front` or `rear`.
    pub wheel: &'static str,
    /// First sample locked, s after brake onset.
    pub start_s: f64,
    /// First sample released, s (`None`: locked until the stop).
    pub end_s: Option<f64>,
}

/// Result of one emergency stop.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StopResult {
    /// Initial speed, km/h.
    pub speed_km_per_h: f64,
    /// With ABS.
    pub abs: bool,
    /// Reaction time, s.
    pub reaction_time_s: f64,
    /// Distance covered during the reaction time at constant speed, m.
    pub reaction_distance_m: f64,
    /// Distance from brake onset to standstill, m.
    pub braking_distance_m: f64,
    /// Reaction + braking, m.
    pub total_distance_m: f64,
    /// Time from brake onset to standstill, s.
    pub braking_time_s: f64,
    /// Initial speed over braking time, m/s².
    pub mean_deceleration_m_s2: f64,
    /// Largest deceleration, m/s².
    pub peak_deceleration_m_s2: f64,
    /// Wheel lock-ups.
    pub lock_up: Vec<LockEvent>,
    /// Lift-off episodes (a stoppie lifts the rear).
    pub lift_off: Vec<LiftOffEvent>,
    /// Whether the motorcycle came to rest within the simulated time.
    pub stopped: bool,
    /// |kinetic energy at onset − at stop − losses| / kinetic energy at onset.
    pub energy_residual_relative: f64,
    /// Solver work.
    pub solver: SolverStats,
}

struct Tracker {
    lock: [Option<usize>; 2],
    locks: Vec<LockEvent>,
    lift: Vec<LiftOffEvent>,
    lift_state: LiftOff,
    peak_decel: f64,
}

impl Tracker {
    fn push(&mut self, t: f64, o: &crate::vehicle::braking::StopObservables) {
        self.peak_decel = self.peak_decel.max(-o.accel_m_s2);
        for (w, (name, k)) in [("front", o.slip_front), ("rear", o.slip_rear)]
            .into_iter()
            .enumerate()
        {
            let locked = k <= LOCK_SLIP && o.vx_m_s > 1.0;
            match (locked, self.lock[w]) {
                (true, None) => {
                    self.locks.push(LockEvent {
                        wheel: name,
                        start_s: t,
                        end_s: None,
                    });
                    self.lock[w] = Some(self.locks.len() - 1);
                }
                (false, Some(i)) => {
                    if o.vx_m_s > 1.0 {
                        self.locks[i].end_s = Some(t);
                    }
                    self.lock[w] = None;
                }
                _ => {}
            }
        }
        if o.lift_off != self.lift_state {
            if let Some(ev) = self.lift.last_mut() {
                if ev.end_s.is_none() {
                    ev.end_s = Some(t);
                }
            }
            if o.lift_off != LiftOff::None {
                self.lift.push(LiftOffEvent {
                    wheel: o.lift_off,
                    start_s: t,
                    end_s: None,
                });
            }
            self.lift_state = o.lift_off;
        }
    }
}

/// Simulate an emergency stop from `speed_km_per_h` (reaction time from `p.manoeuvre`).
pub fn simulate_stop(
    p: &ModelParams,
    speed_km_per_h: f64,
    abs: bool,
    rtol: f64,
) -> Result<StopResult, SimError> {
    let v0 = km_h_to_m_s(speed_km_per_h);
    let veh = BrakingVehicle::new(p, abs);
    let y0 = veh.initial_state(v0);
    let o0 = veh.evaluate(0.0, &y0, None);
    let g = p.body.gravity_m_s2;
    let t_max = 5.0 + v0 / (0.02 * g);
    let solver = Rodas4::new(SolverOptions {
        rtol,
        max_step_s: 0.05,
        ..SolverOptions::default()
    });
    let n = veh.dim();
    let mut tr = Tracker {
        lock: [None, None],
        locks: Vec::new(),
        lift: Vec::new(),
        lift_state: LiftOff::None,
        peak_decel: 0.0,
    };
    tr.push(0.0, &o0);
    let mut next_sample = SAMPLE_S;
    let mut stop: Option<(f64, [f64; MAX_STATES])> = None;
    let mut buf = [0.0; MAX_STATES];
    let stats = if v0 <= STOP_SPEED_M_S {
        stop = Some((0.0, {
            let mut b = [0.0; MAX_STATES];
            b[..n].copy_from_slice(&y0);
            b
        }));
        SolverStats::default()
    } else {
        solver
            .integrate(&veh, 0.0, &y0, t_max, |step| {
                while next_sample <= step.t1() {
                    step.interpolate(next_sample, &mut buf[..n]);
                    let o = veh.evaluate(next_sample, &buf[..n], None);
                    tr.push(next_sample, &o);
                    next_sample += SAMPLE_S;
                }
                let v_end = step.end_state()[crate::vehicle::braking::idx::VX];
                if v_end > STOP_SPEED_M_S {
                    return true;
                }
                // bisect the crossing of the stop speed on the dense output
                let (mut lo, mut hi) = (step.t0, step.t1());
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    step.interpolate(mid, &mut buf[..n]);
                    if buf[crate::vehicle::braking::idx::VX] > STOP_SPEED_M_S {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                step.interpolate(hi, &mut buf[..n]);
                stop = Some((hi, buf));
                false
            })
            .map_err(|f| f.error)?
    };
    let reaction_distance_m = v0 * p.manoeuvre.reaction_time_s;
    let (stopped, t_stop, y_stop) = match stop {
        Some((t, y)) => (true, t, y),
        None => {
            let mut y = [0.0; MAX_STATES];
            y[..n].copy_from_slice(&y0);
            (false, t_max, y)
        }
    };
    let o = veh.evaluate(t_stop, &y_stop[..n], None);
    let losses: f64 = veh.energies(&y_stop[..n]).iter().sum();
    let residual = (o0.kinetic_j - o.kinetic_j - losses).abs() / o0.kinetic_j.max(1e-12);
    for l in tr.locks.iter_mut().filter(|l| l.end_s.is_none()) {
        l.end_s = None;
    }
    let braking_distance_m = if stopped { o.x_m } else { f64::INFINITY };
    Ok(StopResult {
        speed_km_per_h,
        abs,
        reaction_time_s: p.manoeuvre.reaction_time_s,
        reaction_distance_m,
        braking_distance_m,
        total_distance_m: reaction_distance_m + braking_distance_m,
        braking_time_s: t_stop,
        mean_deceleration_m_s2: if t_stop > 0.0 { v0 / t_stop } else { 0.0 },
        peak_deceleration_m_s2: tr.peak_decel,
        lock_up: tr.locks,
        lift_off: tr.lift,
        stopped,
        energy_residual_relative: if stopped { residual } else { f64::NAN },
        solver: stats,
    })
}

/// Largest speed searched, km/h.
pub const MAX_SEARCH_KM_H: u32 = 300;

/// The largest whole speed in km/h from which the motorcycle stops within `sight_m`
/// (reaction + braking ≤ sight), found by bisection on whole km/h (stopping distance grows
/// with speed). Returns 0 if not even 1 km/h is safe, [`MAX_SEARCH_KM_H`] if all are.
pub fn safe_speed_km_per_h(
    p: &ModelParams,
    sight_m: f64,
    abs: bool,
    rtol: f64,
) -> Result<u32, SimError> {
    let fits = |v: u32| -> Result<bool, SimError> {
        Ok(simulate_stop(p, v as f64, abs, rtol)?.total_distance_m <= sight_m)
    };
    if !fits(1)? {
        return Ok(0);
    }
    if fits(MAX_SEARCH_KM_H)? {
        return Ok(MAX_SEARCH_KM_H);
    }
    let (mut lo, mut hi) = (1u32, MAX_SEARCH_KM_H); // fits(lo), !fits(hi)
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if fits(mid)? {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(lo)
}
