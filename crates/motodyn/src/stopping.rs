//! Emergency stops (`docs/model.md` §Emergency stop): reaction, braking with or without ABS,
//! stopping distance, and the largest speed from which the motorcycle stops within a sight
//! distance. A stop is a rider manoeuvre of the one vehicle assembly: cruise through the
//! reaction time (at constant speed, covered in closed form), then disconnect the drive and
//! brake; the run ends at the stop-speed event.

use crate::chassis::body::LiftOff;
use crate::chassis::tire::TireLaw;
use crate::error::SimError;
use crate::rider::Rider;
use crate::simulate::{drive, sample, EnergyBalance, LiftOffEvent, RunOptions};
use crate::solver::{Method, SolverOptions, SolverStats, MAX_STATES};
use crate::units::km_h_to_m_s;
use crate::vehicle::{ModelParams, Observables, Setup, Vehicle};
use serde::Serialize;

/// Speed below which the motorcycle counts as stopped, m/s (the distance still to go from
/// there is below a millimetre).
pub const STOP_SPEED_M_S: f64 = 0.05;
/// Slip at or below which a braked wheel counts as locked.
pub const LOCK_SLIP: f64 = -0.9;
/// Longest braking distance simulated, m: a motorcycle that has not stopped by then (no
/// brakes, a downhill grade) is reported as not stopping (`stopped = false`).
pub const MAX_BRAKING_DISTANCE_M: f64 = 2000.0;
/// Longest braking time simulated, s (a coast to rest from drag alone takes hours).
pub const MAX_BRAKING_TIME_S: f64 = 600.0;
/// Output grid for events and peak deceleration, s.
const SAMPLE_S: f64 = 0.002;

/// How accurately a stop is integrated: the relative tolerance and the method. A bare `f64`
/// is a tolerance with RODAS4; a scenario's run options give its `run.rtol` and `run.method`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Accuracy {
    /// Relative tolerance of the integrator.
    pub rtol: f64,
    /// Rosenbrock method.
    pub method: Method,
}

impl From<f64> for Accuracy {
    fn from(rtol: f64) -> Self {
        Self {
            rtol,
            method: Method::Rodas4,
        }
    }
}

impl From<&RunOptions> for Accuracy {
    fn from(run: &RunOptions) -> Self {
        Self {
            rtol: run.rtol,
            method: run.method,
        }
    }
}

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
    fn push(&mut self, t: f64, o: &Observables) {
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

/// The stopping vehicle of `p`: the emergency-stop rider of `p.manoeuvre`, ABS on or off.
pub fn stop_vehicle(p: &ModelParams, abs: bool) -> Result<Vehicle, SimError> {
    stop_vehicle_on(p, abs, None)
}

/// [`stop_vehicle`] on `route` (`None`: the uniform road of the parameters).
pub fn stop_vehicle_on(
    p: &ModelParams,
    abs: bool,
    route: Option<crate::road::Route>,
) -> Result<Vehicle, SimError> {
    Vehicle::build(
        p,
        Setup {
            rider: Rider::emergency_stop(&p.manoeuvre, STOP_SPEED_M_S),
            route,
            abs,
            tire_law: TireLaw::Surface,
        },
    )
    .map_err(|_| SimError::NonFinite { time_s: 0.0 })
}

/// Simulate an emergency stop from `speed_km_per_h` (reaction time from `p.manoeuvre`).
pub fn simulate_stop(
    p: &ModelParams,
    speed_km_per_h: f64,
    abs: bool,
    accuracy: impl Into<Accuracy>,
) -> Result<StopResult, SimError> {
    let veh = stop_vehicle(p, abs)?;
    simulate_stop_of(&veh, speed_km_per_h, p.manoeuvre.reaction_time_s, accuracy)
}

/// Simulate the stop of a stopping vehicle (see [`stop_vehicle`]) from `speed_km_per_h`
/// after a reaction time `reaction_s` at constant speed.
pub fn simulate_stop_of(
    veh: &Vehicle,
    speed_km_per_h: f64,
    reaction_s: f64,
    accuracy: impl Into<Accuracy>,
) -> Result<StopResult, SimError> {
    simulate_stop_within(
        veh,
        speed_km_per_h,
        reaction_s,
        accuracy,
        MAX_BRAKING_DISTANCE_M,
    )
}

/// [`simulate_stop_of`], giving up (`stopped = false`, braking distance `∞`) once the braking
/// distance exceeds `max_braking_m` or the braking time [`MAX_BRAKING_TIME_S`].
pub fn simulate_stop_within(
    veh: &Vehicle,
    speed_km_per_h: f64,
    reaction_s: f64,
    accuracy: impl Into<Accuracy>,
    max_braking_m: f64,
) -> Result<StopResult, SimError> {
    simulate_stop_from(
        veh,
        speed_km_per_h,
        reaction_s,
        accuracy,
        max_braking_m,
        0.0,
    )
}

/// [`simulate_stop_within`] for a rider who sees the obstacle with his centre of gravity at
/// `seen_at_m` along the vehicle's route: he rides the reaction distance at constant speed
/// and brakes from there, on whatever the road is under each wheel on the way (a stop that
/// starts on dry and runs onto wet is longer than on dry alone). The distances are
/// measured from where he saw it.
pub fn simulate_stop_from(
    veh: &Vehicle,
    speed_km_per_h: f64,
    reaction_s: f64,
    accuracy: impl Into<Accuracy>,
    max_braking_m: f64,
    seen_at_m: f64,
) -> Result<StopResult, SimError> {
    let stop = (veh, speed_km_per_h, reaction_s, accuracy.into());
    stop_from(stop, max_braking_m, seen_at_m, true)
}

/// Whether the stop of [`simulate_stop_from`] ends (`stopped`) and its total distance, m
/// (reaction + braking, `∞` when not stopped): the same integration, without the 2-ms samples
/// that record its lock-ups, lift-offs and peak deceleration (each a full evaluation of the
/// vehicle, as many as the solver's right-hand sides; the route advice and the look-ahead
/// rider ask only this).
pub fn stop_distance_from(
    veh: &Vehicle,
    speed_km_per_h: f64,
    reaction_s: f64,
    accuracy: impl Into<Accuracy>,
    max_braking_m: f64,
    seen_at_m: f64,
) -> Result<(bool, f64), SimError> {
    let stop = (veh, speed_km_per_h, reaction_s, accuracy.into());
    let r = stop_from(stop, max_braking_m, seen_at_m, false)?;
    Ok((r.stopped, r.total_distance_m))
}

/// [`simulate_stop_from`] of the stop (vehicle, speed km/h, reaction time s, accuracy);
/// `track`: record the lock-ups, lift-offs and peak deceleration at every [`SAMPLE_S`]
/// (without it they stay empty and 0).
fn stop_from(
    (veh, speed_km_per_h, reaction_s, accuracy): (&Vehicle, f64, f64, Accuracy),
    max_braking_m: f64,
    seen_at_m: f64,
    track: bool,
) -> Result<StopResult, SimError> {
    let v0 = km_h_to_m_s(speed_km_per_h);
    let onset = seen_at_m + v0 * reaction_s;
    let mut y0 = veh.cruise_state(v0);
    y0[veh.idx.x] = onset;
    let mode0 = veh.initial_mode(0.0, &y0);
    let s0 = sample(veh, 0.0, &y0, &mode0);
    let t_max = MAX_BRAKING_TIME_S;
    let x_index = veh.idx.x;
    let options = SolverOptions {
        rtol: accuracy.rtol,
        method: accuracy.method,
        max_step_s: 0.05,
        ..SolverOptions::default()
    };
    let n = veh.idx.dim;
    let mut tr = Tracker {
        lock: [None, None],
        locks: Vec::new(),
        lift: Vec::new(),
        lift_state: LiftOff::None,
        peak_decel: 0.0,
    };
    tr.push(0.0, &s0.obs);
    let mut next_sample = if track { SAMPLE_S } else { f64::INFINITY };
    let mut buf = [0.0; MAX_STATES];
    let (stats, stopped, t_stop, y_stop, mode_stop) = if v0 <= STOP_SPEED_M_S {
        let mut b = [0.0; MAX_STATES];
        b[..n].copy_from_slice(&y0);
        (SolverStats::default(), true, 0.0, b, mode0)
    } else {
        let end = drive(veh, 0.0, &y0, t_max, options, |step, mode| {
            while next_sample <= step.t1() {
                step.interpolate(next_sample, &mut buf[..n]);
                let o = veh.evaluate(next_sample, &buf[..n], mode, None);
                tr.push(next_sample, &o);
                next_sample += SAMPLE_S;
            }
            step.end_state()[x_index] - onset <= max_braking_m
        })
        .map_err(|f| f.error)?;
        // stopped by the stop-speed event (a slide in a curve ends the run too, unstopped)
        let stopped = end.ending_event == Some(crate::vehicle::event::STOP);
        (end.stats, stopped, end.t, end.y, end.mode)
    };
    let last = sample(veh, t_stop, &y_stop[..n], &mode_stop);
    let balance = EnergyBalance::between(&s0, &last);
    let residual = balance.residual_j.abs() / s0.obs.stored_energy_j.max(1e-12);
    let reaction_distance_m = v0 * reaction_s;
    let braking_distance_m = if stopped {
        last.obs.x_m - onset
    } else {
        f64::INFINITY
    };
    let t_stop = if stopped { t_stop } else { t_max };
    Ok(StopResult {
        speed_km_per_h,
        abs: veh.abs.is_some(),
        reaction_time_s: reaction_s,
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
    accuracy: impl Into<Accuracy>,
) -> Result<u32, SimError> {
    let veh = stop_vehicle(p, abs)?;
    safe_speed_from(&veh, 0.0, sight_m, p.manoeuvre.reaction_time_s, accuracy)
}

/// [`safe_speed_km_per_h`] of the stop vehicle `veh` for a rider who sees the obstacle with
/// his centre of gravity at `seen_at_m` along its route (the stop simulated on the road
/// ahead of that point), km/h (whole, rounded down).
pub fn safe_speed_from(
    veh: &Vehicle,
    seen_at_m: f64,
    sight_m: f64,
    reaction: f64,
    accuracy: impl Into<Accuracy>,
) -> Result<u32, SimError> {
    safe_speed_near(veh, seen_at_m, sight_m, reaction, accuracy, None)
}

/// [`safe_speed_from`], the search started at `guess` km/h when one is given (a neighbouring
/// point's answer along a route): [`StopsSeenAt::safe_speed`] for one sight distance.
pub fn safe_speed_near(
    veh: &Vehicle,
    seen_at_m: f64,
    sight_m: f64,
    reaction: f64,
    accuracy: impl Into<Accuracy>,
    guess: Option<u32>,
) -> Result<u32, SimError> {
    StopsSeenAt::new(veh, seen_at_m, reaction, accuracy, sight_m).safe_speed(sight_m, guess)
}

/// The emergency stops of `veh` seen at one point of its route, from whole speeds: each
/// speed's stop is simulated at most once, on the road ahead up to the longest sight distance
/// asked, so that the searches for several sight distances at the point share their stops (a
/// stop that ends within a shorter sight is the same trajectory).
pub struct StopsSeenAt<'a> {
    veh: &'a Vehicle,
    seen_at_m: f64,
    reaction: f64,
    accuracy: Accuracy,
    longest_sight_m: f64,
    /// By speed, km/h: whether the stop ended within the longest sight, and its distance, m.
    done: Vec<Option<(bool, f64)>>,
}

impl<'a> StopsSeenAt<'a> {
    /// The stops seen at `seen_at_m` (the centre of gravity's distance along the route) by a
    /// rider reacting in `reaction` s, for sight distances up to `longest_sight_m`.
    pub fn new(
        veh: &'a Vehicle,
        seen_at_m: f64,
        reaction: f64,
        accuracy: impl Into<Accuracy>,
        longest_sight_m: f64,
    ) -> Self {
        Self {
            veh,
            seen_at_m,
            reaction,
            accuracy: accuracy.into(),
            longest_sight_m,
            done: vec![None; MAX_SEARCH_KM_H as usize + 1],
        }
    }

    /// Whether the stop from `v` km/h ends within `within_m` (at most the longest sight): a
    /// stop that has not ended at the longest sight is abandoned there.
    fn fits(&mut self, v: u32, within_m: f64) -> Result<bool, SimError> {
        let reaction_m = km_h_to_m_s(v as f64) * self.reaction;
        if within_m - reaction_m <= 0.0 {
            return Ok(false);
        }
        let (stopped, distance_m) = match self.done[v as usize] {
            Some(d) => d,
            None => {
                let r = stop_distance_from(
                    self.veh,
                    v as f64,
                    self.reaction,
                    self.accuracy,
                    self.longest_sight_m - reaction_m + 1.0,
                    self.seen_at_m,
                )?;
                self.done[v as usize] = Some(r);
                r
            }
        };
        Ok(stopped && distance_m <= within_m)
    }

    /// The largest whole speed, km/h, up to which every stop ends within `sight_m` (at most
    /// the longest sight): the speed below the lowest whose stop does not (0 when the stop
    /// from 1 km/h does not).
    ///
    /// The search starts at `guess` when one is given (a neighbouring point's answer): from
    /// the guess if its stop fits, from the speed below it if that one's does, and else from
    /// 1 km/h, the bracket is widened upwards by 1, 1, 2, 4 … km/h until a stop that fits and
    /// one that does not enclose the answer, then bisected (without a guess: bisection over
    /// 1…300 km/h). The right guess costs 2 simulated stops, one 1 km/h off 2 or 3, instead of
    /// bisection's 10. That answer is exact wherever a stop that fits from a speed fits from
    /// every lower one (test `a_guessed_search_finds_what_bisection_finds`): on straight road.
    ///
    /// Where a stop can reach a bend it is not: stops from middling speeds slide in the bend
    /// while faster ones brake past it, and a band of speeds that slide can lie below a speed
    /// that stops — narrower than the search's steps, or below the guess it started from
    /// (measured: the e-scooter-31kw braking with a grip margin, a 20 km/h band below the
    /// neighbour's answer, docs/decisions.md). There every speed below the answer is
    /// simulated, from the lowest whose stop could reach the bend: the speeds whose stops end
    /// before it are on straight road and found by bisection.
    pub fn safe_speed(&mut self, sight_m: f64, guess: Option<u32>) -> Result<u32, SimError> {
        let sight_m = sight_m.min(self.longest_sight_m);
        let answer = search_largest(|v| self.fits(v, sight_m), guess)?;
        let x = self.seen_at_m;
        let Some(bend_m) = self
            .veh
            .route
            .first_curve_from(x)
            .filter(|&c| c < x + sight_m)
        else {
            return Ok(answer);
        };
        let before_bend_m = bend_m - x;
        let straight = if before_bend_m > 0.0 {
            search_largest(|v| Ok(v <= answer && self.fits(v, before_bend_m)?), None)?
        } else {
            0
        };
        for v in straight + 1..=answer {
            if !self.fits(v, sight_m)? {
                return Ok(v - 1);
            }
        }
        Ok(answer)
    }
}

/// The largest whole speed in 1…[`MAX_SEARCH_KM_H`] for which `fits` holds (0 when it holds
/// for none), for a `fits` that holds up to a speed and not above it: by bisection, or upwards
/// from `guess` (or from 1 when neither it nor the speed below it fits), widening the bracket
/// by 1, 1, 2, 4 … before bisecting it.
fn search_largest(
    mut fits: impl FnMut(u32) -> Result<bool, SimError>,
    guess: Option<u32>,
) -> Result<u32, SimError> {
    // fits(lo) and !fits(hi)
    let (mut lo, mut hi) = match guess {
        None => {
            if !fits(1)? {
                return Ok(0);
            }
            if fits(MAX_SEARCH_KM_H)? {
                return Ok(MAX_SEARCH_KM_H);
            }
            (1u32, MAX_SEARCH_KM_H)
        }
        Some(g) => {
            let g = g.clamp(1, MAX_SEARCH_KM_H);
            // upwards from a speed that fits: the guess, the speed below it, or else 1 km/h
            // (not downwards from the guess: on a route a band of speeds that slide can lie
            // below one that fits, and a downward search would stop at the top of that island)
            let mut lo = if fits(g)? {
                g
            } else if g == 1 {
                return Ok(0);
            } else if fits(g - 1)? {
                return Ok(g - 1);
            } else if g - 1 > 1 && fits(1)? {
                1
            } else {
                return Ok(0);
            };
            // steps of 1, 1, 2, 4 …: a guess one below the answer is bracketed at once
            let (mut step, mut next) = (1, 1);
            loop {
                if lo == MAX_SEARCH_KM_H {
                    return Ok(lo);
                }
                let c = (lo + step).min(MAX_SEARCH_KM_H);
                if !fits(c)? {
                    break (lo, c);
                }
                lo = c;
                (step, next) = (next, next * 2);
            }
        }
    };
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

#[cfg(test)]
mod tests {
    use super::{search_largest, MAX_SEARCH_KM_H};

    #[test]
    fn a_guessed_search_finds_what_bisection_finds() {
        // every answer from 0 (not even 1 km/h fits) to the top of the search, from no guess
        // and from guesses at, next to, far from and beyond it: the same answer, and the
        // stops it costs counted
        for answer in 0..=MAX_SEARCH_KM_H {
            for guess in [
                None,
                Some(0),
                Some(1),
                Some(answer.saturating_sub(1)),
                Some(answer),
                Some(answer + 1),
                Some(answer + 7),
                Some(answer.saturating_sub(40)),
                Some(MAX_SEARCH_KM_H),
                Some(10 * MAX_SEARCH_KM_H),
            ] {
                let mut calls = 0;
                let found = search_largest(
                    |v| {
                        assert!((1..=MAX_SEARCH_KM_H).contains(&v), "searched {v} km/h");
                        calls += 1;
                        Ok(v <= answer)
                    },
                    guess,
                )
                .unwrap();
                assert_eq!(found, answer, "guess {guess:?}");
                let most = match guess {
                    // bisection on 1…300: the two ends and ⌈log2 299⌉ = 9 more
                    None => 11,
                    // the answer itself (when it has a neighbour above to refute): 2; one off
                    // (and inside the search): 3
                    Some(g) if g == answer && (1..MAX_SEARCH_KM_H).contains(&g) => 2,
                    Some(g) if g.abs_diff(answer) <= 1 && (1..MAX_SEARCH_KM_H).contains(&g) => 3,
                    // far off: the guess and the speed below it, the widening from 1 (10
                    // steps of 1, 1, 2 … 128, then 300), then the bisection of its last bracket
                    // (7 halvings of 128 at most)
                    Some(_) => 20,
                };
                assert!(
                    calls <= most,
                    "guess {guess:?}, answer {answer}: {calls} stops"
                );
            }
        }
    }

    #[test]
    fn a_search_from_below_stops_under_a_band_that_slides() {
        // a route's stop in a bend: up to 35 km/h it stops, from 36 to 78 it slides, from 79 to
        // 120 its braking begins past the bend and it stops again. From 1 km/h, from a guess
        // above the island and from one just above 35 the answer is the lower boundary
        let fits = |v: u32| Ok(v <= 35 || (79..=120).contains(&v));
        for guess in [Some(1), Some(36), Some(60), Some(130), Some(300)] {
            assert_eq!(search_largest(fits, guess).unwrap(), 35, "guess {guess:?}");
        }
    }
}
