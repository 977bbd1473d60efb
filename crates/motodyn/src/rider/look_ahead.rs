//! The look-ahead rider (`docs/model.md` §10.2, issue 15): reads the route ahead and plans a
//! speed for every stretch — no faster than the speed limit, than the curve allows with a
//! margin on the tire's grip, than the sight distance lets him stop in, or than he likes to
//! cruise — and brakes for each lower speed at a comfortable deceleration, to reach it a
//! moment before the stretch begins. The plan is a speed over distance, which the speed
//! follower (§10.1) tracks.

use crate::road::Route;
use serde::{Deserialize, Serialize};

/// The look-ahead rider's habits, as written in scenario files (`[look_ahead]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LookAheadParams {
    /// The speed he rides at where nothing asks for less, km/h.
    pub cruise_speed_km_per_h: f64,
    /// Deceleration he brakes at for a lower speed ahead, m/s² (never more).
    pub comfort_decel_m_per_s2: f64,
    /// Acceleration he plans to a higher speed with, m/s² (the powertrain and the grip may
    /// give less).
    pub comfort_accel_m_per_s2: f64,
    /// Share of the tire's peak friction a curve's lateral force may take, `v²/R ≤ share·μ·g`.
    pub curve_friction_use: f64,
    /// Distance he sees ahead, m: he rides no faster than he could stop in it (reacting
    /// first, then braking; on lower grip that is slower). 0: not limited.
    pub sight_distance_m: f64,
    /// Reaction time to something that appears at the sight distance, s.
    pub reaction_time_s: f64,
    /// How long before a stretch begins (its start under the front wheel) he has reached the
    /// stretch's speed, s of riding at that speed.
    pub lead_s: f64,
    /// An obstacle on the road at this distance, m, that he sees at the sight distance and
    /// stops for (reaction, then the emergency stop of `[manoeuvre]`); 0: none.
    pub obstacle_at_m: f64,
}

impl Default for LookAheadParams {
    fn default() -> Self {
        Self {
            cruise_speed_km_per_h: 90.0,
            comfort_decel_m_per_s2: 3.0,
            comfort_accel_m_per_s2: 2.0,
            curve_friction_use: 0.5,
            sight_distance_m: 100.0,
            reaction_time_s: 1.0,
            lead_s: 1.0,
            obstacle_at_m: 0.0,
        }
    }
}

impl LookAheadParams {
    /// Check ranges (keys under `prefix`).
    pub fn check(&self, prefix: &str) -> crate::error::Check {
        let mut c = crate::error::Check::new(prefix);
        c.within(
            "cruise_speed_km_per_h",
            self.cruise_speed_km_per_h,
            1.0,
            400.0,
        );
        c.within(
            "comfort_decel_m_per_s2",
            self.comfort_decel_m_per_s2,
            0.1,
            15.0,
        );
        c.within(
            "comfort_accel_m_per_s2",
            self.comfort_accel_m_per_s2,
            0.1,
            15.0,
        );
        c.within("curve_friction_use", self.curve_friction_use, 0.05, 1.0);
        c.within("sight_distance_m", self.sight_distance_m, 0.0, 10_000.0);
        c.within("reaction_time_s", self.reaction_time_s, 0.0, 5.0);
        c.within("lead_s", self.lead_s, 0.0, 10.0);
        c.within("obstacle_at_m", self.obstacle_at_m, 0.0, 1e6);
        if self.obstacle_at_m > 0.0 && self.sight_distance_m <= 0.0 {
            c.fail(
                "obstacle_at_m",
                crate::error::num(self.obstacle_at_m),
                "an obstacle only with a sight distance: look_ahead.sight_distance_m > 0",
            );
        }
        c
    }
}

/// Share of the comfortable deceleration the plan's braking curves use (the rest is for
/// catching up: the rider never brakes harder than the comfortable deceleration).
pub const PLAN_SHARE: f64 = 0.85;

/// Spacing of the sight-distance readings along a segment, m.
pub const SIGHT_STEP_M: f64 = 25.0;
/// How far into a segment the sight-distance speed is read, m (the last reading holds beyond).
pub const SIGHT_SPAN_M: f64 = 2000.0;

/// Sight readings per run of neighbours read on one thread ([`rider_for`]): within a run each
/// search starts at the previous reading's answer (2–3 stops on straight road).
const SIGHT_RUN: usize = 8;

/// How an interface names the look-ahead ride's options, for [`ride_span`]'s messages: the
/// option that asks for the ride (`--look-ahead`, `look_ahead=True`), the end's (`--to`,
/// `to_m`) and how a route is given (`--route FILE`, `route=`).
#[derive(Debug, Clone, Copy)]
pub struct RideOptionNames<'a> {
    /// The option that asks for the look-ahead ride.
    pub ride: &'a str,
    /// The option of the ride's end.
    pub to: &'a str,
    /// How a route is given.
    pub route: &'a str,
}

/// The route a look-ahead ride rides (the run's, `None` without one) and where it ends: `to_m`,
/// or 100 m past the last segment's start — or the problem, naming the interface's options
/// (the CLI and Python ask it alike).
pub fn ride_span(
    route: Option<&Route>,
    to_m: Option<f64>,
    names: RideOptionNames,
) -> Result<(Route, f64), String> {
    let Some(route) = route else {
        return Err(format!(
            "{}: expected a route for the look-ahead rider to ride: give {}, or a scenario with [[route.segment]] tables",
            names.ride, names.route
        ));
    };
    let to = to_m.unwrap_or_else(|| route.default_end_m());
    if !(to.is_finite() && to > 0.0) {
        return Err(format!("{} {to}: expected a distance > 0 m", names.to));
    }
    Ok((route.clone(), to))
}

/// The look-ahead rider of `p` on `route` (`docs/model.md` §10.2): the plan, and the rider
/// who follows it with the follower tuning of `p`, ending at `end_at_m`; with an obstacle
/// (`look_ahead.obstacle_at_m` > 0) he sees it at the sight distance, reacts and makes the
/// emergency stop of `p.manoeuvre`, the run ending at the stop. The stops behind the
/// sight-distance speeds are integrated at `accuracy` (the run's `run.rtol` and
/// `run.method`, as `advise` does).
pub fn rider_for(
    route: &Route,
    p: &crate::vehicle::ModelParams,
    end_at_m: Option<f64>,
    accuracy: impl Into<crate::stopping::Accuracy>,
) -> (RoutePlan, crate::rider::Rider) {
    let accuracy = accuracy.into();
    let la = &p.look_ahead;
    // the sight-distance speed every SIGHT_STEP_M: the highest whole km/h from which a
    // simulated emergency stop seen there ends within the sight distance, on the road ahead
    // (the lever ramp, the brakes' lag, a wheel that locks, a stop that runs onto a wetter
    // segment or into a curve all count)
    // (each search starts at the previous reading's answer, the first of a run from 1 km/h
    // upwards, as the route advice's, so that in a bend the speed is the one below which every
    // stop fits, docs/model.md §17.1). The readings are read in runs of SIGHT_RUN neighbours,
    // taken in turn by every thread the machine has as it becomes free: those in sight of a
    // bend cost tens of stops each, those on straight road two or three, so long runs would
    // leave one thread with the bends. The answer does not depend on where a search starts
    // (bisection's where the stop is monotone in the speed, every speed simulated where a
    // bend is in sight), so the plan is the one read in a single run. Written with the
    // standard library's scoped threads: this crate has no thread pool.
    let stop_veh = crate::stopping::stop_vehicle_on(p, false, Some(route.clone())).ok();
    let read_run = |xs: &[f64], speeds: &mut [f64]| {
        let Some(veh) = &stop_veh else {
            speeds.fill(0.0);
            return;
        };
        let mut guess = Some(1);
        for (&x, v) in xs.iter().zip(speeds) {
            let found = crate::stopping::safe_speed_near(
                veh,
                x,
                la.sight_distance_m,
                la.reaction_time_s,
                accuracy,
                guess,
            );
            if let Ok(k) = found {
                guess = Some(k);
            }
            *v = found.map_or(0.0, |k| k as f64 / 3.6);
        }
    };
    let sights = |xs: &[f64], speeds: &mut [f64]| {
        let runs = std::sync::Mutex::new(xs.chunks(SIGHT_RUN).zip(speeds.chunks_mut(SIGHT_RUN)));
        let threads = std::thread::available_parallelism()
            .map_or(1, |n| n.get())
            .min(xs.len().div_ceil(SIGHT_RUN));
        std::thread::scope(|s| {
            for _ in 0..threads {
                s.spawn(|| loop {
                    // the lock is held only to take the next run
                    let next = runs.lock().unwrap_or_else(|e| e.into_inner()).next();
                    let Some((run, out)) = next else { break };
                    read_run(run, out);
                });
            }
        });
    };
    let plan = RoutePlan::with_sight_speeds(
        route,
        la,
        (p.body.cg_to_front_axle_m, p.body.cg_to_rear_axle_m),
        p.body.gravity_m_s2,
        0.0,
        &sights,
    );
    let mut rider =
        crate::rider::Rider::look_ahead(&plan, p.follower.clone(), la.comfort_decel_m_per_s2);
    rider.end_at_m = end_at_m;
    if la.obstacle_at_m > 0.0 {
        rider = rider.surprised(
            crate::rider::Surprise {
                obstacle_m: la.obstacle_at_m,
                seen_at_m: la.obstacle_at_m - la.sight_distance_m,
                reaction_s: la.reaction_time_s,
            },
            &p.manoeuvre,
            crate::stopping::STOP_SPEED_M_S,
        );
    }
    (plan, rider)
}

/// The plan as curves: the lowest over its holds `(from, to, v)` of `v` within the hold,
/// `√(v² + 2·decel·(from − x))` before it and `√(v² + 2·accel·(x − to))` after it.
#[derive(Debug, Clone, PartialEq)]
pub struct Envelope {
    holds: Vec<(f64, f64, f64)>,
    decel: f64,
    accel: f64,
}

impl Envelope {
    /// The hold whose curve is lowest at `x`, and which part of it (−1 before, 0 within, +1
    /// after).
    #[inline]
    fn active(&self, x: f64) -> (usize, i8) {
        let mut best = (f64::INFINITY, 0usize, 0i8);
        for (i, &(lo, hi, v)) in self.holds.iter().enumerate() {
            let (v2, part) = if x > hi {
                (v * v + 2.0 * self.accel * (x - hi), 1)
            } else if x >= lo {
                (v * v, 0)
            } else {
                (v * v + 2.0 * self.decel * (lo - x), -1)
            };
            if v2 < best.0 {
                best = (v2, i, part);
            }
        }
        (best.1, best.2)
    }

    /// The planned speed at `x`, m/s, in the number type of the evaluation.
    #[inline]
    pub fn speed<S: crate::real::Real>(&self, x: S) -> S {
        let (i, part) = self.active(x.re());
        let (lo, hi, v) = self.holds[i];
        match part {
            0 => S::cst(v),
            1 => ((x - hi) * (2.0 * self.accel) + v * v).sqrt(),
            _ => (x.sub_from(lo) * (2.0 * self.decel) + v * v).sqrt(),
        }
    }

    /// `dv/dx` of the plan at `x`, 1/s, in the number type of the evaluation (its
    /// derivative by the position enters the exact Jacobian).
    #[inline]
    pub fn slope<S: crate::real::Real>(&self, x: S) -> S {
        let (_, part) = self.active(x.re());
        let v = self.speed(x);
        if part == 0 || v.re() <= 1e-9 {
            return S::cst(0.0);
        }
        let k = if part == 1 { self.accel } else { -self.decel };
        let one = S::cst(k);
        one / v
    }
}

/// What sets a stretch's planned speed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Limit {
    /// The rider's cruising speed.
    Cruise,
    /// The road's speed limit.
    SpeedLimit,
    /// The curve: `√(share·μ·g·R)`.
    Curve,
    /// Stopping within the sight distance.
    Sight,
}

impl Limit {
    /// The name in reports.
    pub fn name(self) -> &'static str {
        match self {
            Limit::Cruise => "cruise",
            Limit::SpeedLimit => "speed limit",
            Limit::Curve => "curve",
            Limit::Sight => "sight distance",
        }
    }
}

/// The speed from which a rider who reacts for `t_r` and then brakes at `a` stops within
/// `d`: `v·t_r + v²/(2a) = d`, so `v = a·(√(t_r² + 2d/a) − t_r)`, m/s.
pub fn stop_within(d_m: f64, reaction_s: f64, decel_m_s2: f64) -> f64 {
    decel_m_s2 * ((reaction_s * reaction_s + 2.0 * d_m / decel_m_s2).sqrt() - reaction_s)
}

/// The highest speed of a steady turn of curvature `κ` (1/R) whose lateral acceleration
/// takes `share` of the peak friction `μ`: `√(share·μ·g/κ)`, m/s (`+∞` on a straight).
pub fn curve_speed(curvature_per_m: f64, share: f64, mu_peak: f64, gravity_m_s2: f64) -> f64 {
    if curvature_per_m == 0.0 {
        f64::INFINITY
    } else {
        (share * mu_peak * gravity_m_s2 / curvature_per_m.abs()).sqrt()
    }
}

/// One stretch of the plan: the speed planned on a route segment and why.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stretch {
    /// The segment's start, m (−∞ for the first).
    pub start_m: f64,
    /// The next segment's start, m (+∞ for the last).
    pub end_m: f64,
    /// The planned speed, m/s.
    pub speed_m_s: f64,
    /// What sets it.
    pub limit: Limit,
}

/// The look-ahead rider's plan for a route: a speed per segment and, over the distance of
/// the centre of gravity, the target speed the follower tracks.
#[derive(Debug, Clone, PartialEq)]
pub struct RoutePlan {
    /// Per segment.
    pub stretches: Vec<Stretch>,
    /// Target speed over the distance of the centre of gravity.
    pub target: crate::rider::SpeedTrace,
}

impl RoutePlan {
    /// Plan `route` for a motorcycle whose front contact is `front_m` ahead of the centre of
    /// gravity and the rear one `rear_m` behind it, with gravity `g`, braking at most at
    /// `grip_use` of the peak friction (the follower's), starting at `start_speed_m_s` (at
    /// least 1 m/s) from the centre of gravity at 0.
    ///
    /// Each segment's speed holds while any wheel is on it, from where the front contact is
    /// `lead_s` of riding short of its start to where the rear contact leaves it; before
    /// that the target falls to it at the comfortable deceleration, `v(x)² = v_i² + 2·a_c·
    /// (x_i − x)`, after it rises at the comfortable acceleration, `v(x)² = v_i² + 2·a_a·
    /// (x − x_i')`, as it does from the start speed at 0. The target is the lowest of these
    /// over all segments, sampled finely enough that the chords of the curves stay within
    /// 0.1 % of them.
    pub fn new(
        route: &Route,
        p: &LookAheadParams,
        front_m: f64,
        rear_m: f64,
        gravity_m_s2: f64,
        grip_use: f64,
        start_speed_m_s: f64,
    ) -> Self {
        Self::with_sight_speeds(
            route,
            p,
            (front_m, rear_m),
            gravity_m_s2,
            start_speed_m_s,
            &|xs: &[f64], speeds: &mut [f64]| {
                for (&x, v) in xs.iter().zip(speeds) {
                    let seg = route.segment(route.index_at(x));
                    *v = stop_within(
                        p.sight_distance_m,
                        p.reaction_time_s,
                        grip_use * seg.peak_friction * gravity_m_s2,
                    );
                }
            },
        )
    }

    /// [`RoutePlan::new`] with the sight-distance speeds, m/s, for an obstacle seen with the
    /// centre of gravity at each of the distances `xs` (in order along the route), which
    /// `sights(xs, speeds)` writes into `speeds` (one per distance, 0 before the call; used
    /// only with `p.sight_distance_m` > 0). The distances are every [`SIGHT_STEP_M`] along each
    /// segment (up to [`SIGHT_SPAN_M`] into it); each reading holds to the next. [`rider_for`]
    /// gives the speeds from which simulated emergency stops end within the sight distance.
    pub fn with_sight_speeds(
        route: &Route,
        p: &LookAheadParams,
        (front_m, rear_m): (f64, f64),
        gravity_m_s2: f64,
        start_speed_m_s: f64,
        sights: &dyn Fn(&[f64], &mut [f64]),
    ) -> Self {
        let cruise = p.cruise_speed_km_per_h / 3.6;
        // where each segment is read: (x, next x)
        let places: Vec<Vec<(f64, f64)>> = (0..route.len())
            .map(|i| {
                if p.sight_distance_m <= 0.0 {
                    return Vec::new();
                }
                let start = route.segment(i).start_m.max(0.0);
                let end = route.next_start(i);
                if end <= start {
                    return Vec::new();
                }
                let last = end.min(start + SIGHT_SPAN_M);
                let mut xs = vec![start];
                while xs[xs.len() - 1] + SIGHT_STEP_M < last {
                    let next = xs[xs.len() - 1] + SIGHT_STEP_M;
                    xs.push(next);
                }
                (0..xs.len())
                    .map(|k| (xs[k], xs.get(k + 1).copied().unwrap_or(end)))
                    .collect()
            })
            .collect();
        // all read at once, in order, then handed back to their segments: (x, next x, speed)
        let xs: Vec<f64> = places.iter().flatten().map(|&(x, _)| x).collect();
        let mut speeds = vec![0.0; xs.len()];
        sights(&xs, &mut speeds);
        let mut speeds = speeds.into_iter();
        let readings: Vec<Vec<(f64, f64, f64)>> = places
            .iter()
            .map(|seg| {
                seg.iter()
                    .zip(&mut speeds)
                    .map(|(&(x, next), v)| (x, next, v))
                    .collect()
            })
            .collect();
        let stretches: Vec<Stretch> = (0..route.len())
            .map(|i| {
                let seg = route.segment(i);
                let mu = seg.peak_friction;
                let mut best = (cruise, Limit::Cruise);
                let mut lower = |v: f64, why: Limit| {
                    if v < best.0 {
                        best = (v, why);
                    }
                };
                lower(seg.speed_limit_m_s, Limit::SpeedLimit);
                lower(
                    curve_speed(seg.curvature_per_m, p.curve_friction_use, mu, gravity_m_s2),
                    Limit::Curve,
                );
                for r in &readings[i] {
                    lower(r.2, Limit::Sight);
                }
                Stretch {
                    start_m: seg.start_m,
                    end_m: route.next_start(i),
                    speed_m_s: best.0,
                    limit: best.1,
                }
            })
            .collect();
        // the plan brakes at PLAN_SHARE of the comfortable deceleration: the rest is the
        // rider's room to catch up (his brakes act with a lag) without braking harder
        let (a, aa) = (
            PLAN_SHARE * p.comfort_decel_m_per_s2,
            p.comfort_accel_m_per_s2,
        );
        // where each stretch's speed begins and ends to hold, for the centre of gravity (and
        // the start, a stretch that ends at 0)
        // (a segment's own speed without its sight readings, which hold by themselves)
        let mut holds: Vec<(f64, f64, f64)> = stretches
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let own = if s.limit == Limit::Sight {
                    let seg = route.segment(i);
                    let mu = seg.peak_friction;
                    cruise.min(seg.speed_limit_m_s).min(curve_speed(
                        seg.curvature_per_m,
                        p.curve_friction_use,
                        mu,
                        gravity_m_s2,
                    ))
                } else {
                    s.speed_m_s
                };
                (s.start_m - front_m - p.lead_s * own, s.end_m + rear_m, own)
            })
            .collect();
        for r in readings.iter().flatten() {
            holds.push((r.0 - front_m - p.lead_s * r.2, r.1 + rear_m, r.2));
        }
        // (at least 1 m/s: a rider at rest means to set off, and a plan of 0 at his position
        // would hold him there)
        holds.push((f64::NEG_INFINITY, 0.0, start_speed_m_s.max(1.0)));
        let top = stretches.iter().map(|s| s.speed_m_s).fold(0.0, f64::max);
        let at = |x: f64| {
            holds
                .iter()
                .map(|&(lo, hi, v)| {
                    if x > hi {
                        (v * v + 2.0 * aa * (x - hi)).sqrt()
                    } else if x >= lo {
                        v
                    } else {
                        (v * v + 2.0 * a * (lo - x)).sqrt()
                    }
                })
                .fold(f64::INFINITY, f64::min)
        };
        let mut xs: Vec<f64> = Vec::new();
        for &(lo, hi, v) in &holds {
            // the curves to and from v, up to the top speed, sampled at speeds v_k < v_{k+1}
            // with v_{k+1}/v_k ≤ 1.02 (from 0.5 m/s): the chord of √ stays within 0.1 % of it
            let mut u = top.max(v);
            let floor = v.max(0.5);
            while u > floor {
                let dv2 = u * u - v * v;
                if lo.is_finite() {
                    xs.push(lo - dv2 / (2.0 * a));
                }
                if hi.is_finite() {
                    xs.push(hi + dv2 / (2.0 * aa));
                }
                u /= 1.02;
            }
            xs.extend([lo, hi]);
            if v < 0.5 && hi.is_finite() {
                // from (near) standstill: √ is steep at the start, sampled by distance
                let mut d = 1e-3;
                while d < 0.125 / aa {
                    xs.push(hi + d);
                    d *= 2.0;
                }
            }
        }
        xs.retain(|x| x.is_finite());
        let first = xs.iter().copied().fold(0.0, f64::min) - 10.0;
        let last = xs.iter().copied().fold(0.0, f64::max) + 10.0;
        xs.extend([first, last]);
        xs.sort_by(f64::total_cmp);
        xs.dedup_by(|a, b| (*a - *b).abs() < 1e-6);
        let points: Vec<(f64, f64)> = xs.into_iter().map(|x| (x, at(x))).collect();
        let mut target = crate::rider::SpeedTrace::along_distance("route plan", &points)
            .expect("the plan's distances rise and its speeds are finite");
        // the follower reads the curves themselves (their chords' slopes jump at every point,
        // which the solver pays for in rejected steps); the points are for figures and files
        target.envelope = Some(std::sync::Arc::new(Envelope {
            holds,
            decel: a,
            accel: aa,
        }));
        Self { stretches, target }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::road::{surface::Surface, RoadCondition};

    #[test]
    fn a_ride_span_is_the_routes_and_ends_past_its_last_start_unless_told() {
        let names = RideOptionNames {
            ride: "--look-ahead",
            to: "--to",
            route: "--route FILE",
        };
        let dry = RoadCondition::of(&Surface::named("dry").unwrap());
        let route = Route::new(vec![(0.0, 0.0, dry), (250.0, 0.05, dry)]).unwrap();
        // 100 m past the last segment's start, or where told
        assert_eq!(
            ride_span(Some(&route), None, names).unwrap(),
            (route.clone(), 350.0)
        );
        assert_eq!(ride_span(Some(&route), Some(90.0), names).unwrap().1, 90.0);
        // a uniform road (one segment from −∞) ends 100 m past 0
        let uniform = Route::uniform(0.0, dry);
        assert_eq!(ride_span(Some(&uniform), None, names).unwrap().1, 100.0);
        assert_eq!(
            ride_span(None, None, names).unwrap_err(),
            "--look-ahead: expected a route for the look-ahead rider to ride: give --route FILE, or a scenario with [[route.segment]] tables"
        );
        for bad in [0.0, -5.0, f64::NAN, f64::INFINITY] {
            assert_eq!(
                ride_span(Some(&route), Some(bad), names).unwrap_err(),
                format!("--to {bad}: expected a distance > 0 m")
            );
        }
    }
}
