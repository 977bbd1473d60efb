//! The suitable-speed advisor (docs/model.md §17): per surface, the paper's metric (speed at the end of
//! a full-throttle run, settled slips), acceleration times, stopping distances with and
//! without ABS, and the largest speed from which the motorcycle stops within each sight
//! distance. Surfaces are computed in parallel.

use crate::plot::{self, LineChart, PlotError, Series, PALETTE};
use motodyn::error::SimError;
use motodyn::road::{Surface, SURFACE_NAMES};
use motodyn::simulate::{summarize, RunOptions};
use motodyn::stopping::{
    simulate_stop_of, stop_distance_from, stop_vehicle, Accuracy, StopResult, StopsSeenAt,
    MAX_BRAKING_DISTANCE_M, MAX_SEARCH_KM_H,
};

/// A safe speed as shown: `≥300` at the search limit (not a real value), else the number.
fn speed(v: f64) -> String {
    if v >= MAX_SEARCH_KM_H as f64 {
        format!("\u{2265}{MAX_SEARCH_KM_H}")
    } else {
        format!("{v:.0}")
    }
}
use motodyn::vehicle::{ModelParams, Vehicle};
use rayon::prelude::*;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// Speeds of the stopping-distance table, km/h.
pub const TABLE_SPEEDS_KM_H: [f64; 3] = [50.0, 80.0, 100.0];

/// Stopping from one speed, with and without ABS.
#[derive(Debug, Clone, Serialize)]
pub struct StopPair {
    /// Initial speed, km/h.
    pub from_km_per_h: f64,
    /// With ABS.
    pub with_abs: StopResult,
    /// Without ABS.
    pub without_abs: StopResult,
}

/// Largest safe speed for one sight distance.
#[derive(Debug, Clone, Serialize)]
pub struct SafeSpeed {
    /// Sight distance, m.
    pub sight_distance_m: f64,
    /// With ABS, km/h.
    pub with_abs_km_per_h: u32,
    /// Without ABS, km/h.
    pub without_abs_km_per_h: u32,
    /// Suitable speed: the lower of the safe speed with ABS and the paper metric, km/h.
    pub suitable_with_abs_km_per_h: f64,
    /// The same without ABS, km/h.
    pub suitable_without_abs_km_per_h: f64,
}

/// Everything for one surface.
#[derive(Debug, Clone, Serialize)]
pub struct SurfaceAdvice {
    /// Surface name.
    pub surface: String,
    /// Peak friction of the tire law.
    pub peak_friction: f64,
    /// Slip of the peak.
    pub peak_slip: f64,
    /// Paper metric: speed at the end of the full-throttle run, km/h.
    pub speed_at_end_km_per_h: f64,
    /// Settled front slip of that run.
    pub settled_slip_front: f64,
    /// Settled rear slip.
    pub settled_slip_rear: f64,
    /// Time to 50 km/h, s.
    pub time_to_50_km_per_h_s: Option<f64>,
    /// Time to 100 km/h, s.
    pub time_to_100_km_per_h_s: Option<f64>,
    /// Stops from the table speeds.
    pub stops: Vec<StopPair>,
    /// Safe speeds per sight distance.
    pub safe: Vec<SafeSpeed>,
    /// Total stopping distance vs speed: (km/h, with ABS m, without ABS m).
    pub curve: Vec<(f64, f64, f64)>,
}

/// The advice for a motorcycle.
#[derive(Debug, Clone, Serialize)]
pub struct Advice {
    /// Reaction time, s.
    pub reaction_time_s: f64,
    /// Highest speed the safe-speed search tries, km/h: a safe speed equal to it means "at
    /// least this" (every speed searched stops in time), not a measured value.
    pub search_limit_km_per_h: u32,
    /// Longest braking distance simulated, m: a stop with `stopped: false` did not end within it
    /// (its distances are `null`).
    pub max_braking_distance_m: f64,
    /// Duration of the full-throttle run, s.
    pub run_duration_s: f64,
    /// Per surface.
    pub surfaces: Vec<SurfaceAdvice>,
}

/// The surfaces to advise on: the four built-in ones, plus the scenario's own if it is not
/// one of them — a custom surface, or a built-in one with changed coefficients (shown by its
/// [`Surface::label`], e.g. `dry (d = 0.6)`).
pub fn surfaces_for(p: &ModelParams) -> Vec<Surface> {
    let mut v: Vec<Surface> = SURFACE_NAMES
        .iter()
        .filter_map(|n| Surface::named(n))
        .collect();
    if !v.contains(&p.surface) {
        v.push(p.surface.clone());
    }
    v
}

/// One surface's advice; `None` if `stop` was set before it was done (checked between its
/// stops and searches).
fn advise_surface(
    base: &ModelParams,
    surface: &Surface,
    run: &RunOptions,
    sight: &[f64],
    accuracy: Accuracy,
    stop: &AtomicBool,
) -> Result<Option<SurfaceAdvice>, SimError> {
    let stopped = || stop.load(Ordering::Relaxed);
    let mut p = base.clone();
    p.surface = surface.clone();
    let vehicle = Vehicle::new(&p).map_err(|_| SimError::NonFinite { time_s: 0.0 })?;
    // the summary only, without computing the rows (simulate::summarize)
    let summary = match summarize(&vehicle, run) {
        Ok(s) => s,
        Err(f) => return Err(f.0),
    };
    let (peak_slip, peak_friction) = surface.coefficients.peak();
    // one stopping vehicle each with and without ABS for the table, the safe speeds and the
    // figure's curves
    let (with_abs, without_abs) = (stop_vehicle(&p, true)?, stop_vehicle(&p, false)?);
    let reaction = p.manoeuvre.reaction_time_s;
    let mut stops = Vec::new();
    for v in TABLE_SPEEDS_KM_H {
        if stopped() {
            return Ok(None);
        }
        stops.push(StopPair {
            from_km_per_h: v,
            with_abs: simulate_stop_of(&with_abs, v, reaction, accuracy)?,
            without_abs: simulate_stop_of(&without_abs, v, reaction, accuracy)?,
        });
    }
    // the sight distances share their simulated stops (each to the longest), as along a route
    let longest = sight.iter().copied().fold(0.0, f64::max);
    let mut seen_with = StopsSeenAt::new(&with_abs, 0.0, reaction, accuracy, longest);
    let mut seen_without = StopsSeenAt::new(&without_abs, 0.0, reaction, accuracy, longest);
    let mut safe = Vec::new();
    for &s in sight {
        if stopped() {
            return Ok(None);
        }
        let with = seen_with.safe_speed(s, None)?;
        let without = seen_without.safe_speed(s, None)?;
        safe.push(SafeSpeed {
            sight_distance_m: s,
            with_abs_km_per_h: with,
            without_abs_km_per_h: without,
            suitable_with_abs_km_per_h: (with as f64).min(summary.final_speed_km_per_h),
            suitable_without_abs_km_per_h: (without as f64).min(summary.final_speed_km_per_h),
        });
    }
    // the figure's curves: distances only (no lock-up samples)
    let distance = |veh: &motodyn::vehicle::Vehicle, v: f64| {
        stop_distance_from(veh, v, reaction, accuracy, MAX_BRAKING_DISTANCE_M, 0.0).map(|r| r.1)
    };
    let mut curve = Vec::new();
    for v in (10..=150).step_by(10) {
        if stopped() {
            return Ok(None);
        }
        let v = v as f64;
        curve.push((v, distance(&with_abs, v)?, distance(&without_abs, v)?));
    }
    Ok(Some(SurfaceAdvice {
        surface: surface.label(),
        peak_friction,
        peak_slip,
        speed_at_end_km_per_h: summary.final_speed_km_per_h,
        settled_slip_front: summary.final_slip_front,
        settled_slip_rear: summary.final_slip_rear,
        time_to_50_km_per_h_s: summary.time_to_50_km_per_h_s,
        time_to_100_km_per_h_s: summary.time_to_100_km_per_h_s,
        stops,
        safe,
        curve,
    }))
}

/// Advise on `base` (its `manoeuvre.reaction_time_s` is the reaction time) for the sight
/// distances given, on every surface of [`surfaces_for`], in parallel.
pub fn advise(base: &ModelParams, run: &RunOptions, sight: &[f64]) -> Result<Advice, SimError> {
    let never = AtomicBool::new(false);
    advise_until(base, run, sight, &never).map(|a| a.expect("not stopped"))
}

/// [`advise`] that gives up once `stop` is set (from another thread: Python's Ctrl-C): `None`
/// then, soon after (each surface looks at it between its stops and searches).
pub fn advise_until(
    base: &ModelParams,
    run: &RunOptions,
    sight: &[f64],
    stop: &AtomicBool,
) -> Result<Option<Advice>, SimError> {
    let surfaces = surfaces_for(base);
    // the stops are integrated with the run's tolerance and method
    let accuracy = Accuracy::from(run);
    let results: Result<Option<Vec<SurfaceAdvice>>, SimError> = surfaces
        .par_iter()
        .map(|s| advise_surface(base, s, run, sight, accuracy, stop))
        .collect::<Result<Vec<_>, _>>()
        .map(|v| v.into_iter().collect());
    Ok(results?.map(|surfaces| Advice {
        search_limit_km_per_h: MAX_SEARCH_KM_H,
        max_braking_distance_m: MAX_BRAKING_DISTANCE_M,
        reaction_time_s: base.manoeuvre.reaction_time_s,
        run_duration_s: run.duration_s,
        surfaces,
    }))
}

fn opt(t: Option<f64>) -> String {
    t.map_or("never".into(), |t| format!("{t:.1} s"))
}

impl Advice {
    /// The advice as a text table.
    pub fn table(&self) -> String {
        let mut o = String::new();
        o.push_str(&format!(
            "Paper metric ({:.0} s full throttle) and acceleration\n  {:<14} {:>7} {:>14} {:>14} {:>10} {:>10}\n",
            self.run_duration_s, "surface", "μ peak", "speed at end", "slip f / r", "to 50", "to 100"
        ));
        for s in &self.surfaces {
            o.push_str(&format!(
                "  {:<14} {:>7.2} {:>9.1} km/h {:>6.3} / {:<6.3} {:>10} {:>10}\n",
                s.surface,
                s.peak_friction,
                s.speed_at_end_km_per_h,
                s.settled_slip_front,
                s.settled_slip_rear,
                opt(s.time_to_50_km_per_h_s),
                opt(s.time_to_100_km_per_h_s)
            ));
        }
        o.push_str(&format!(
            "\nStopping distance, reaction time {:.1} s (total = reaction + braking; ABS / no ABS)\n  {:<14}",
            self.reaction_time_s, "surface"
        ));
        for v in TABLE_SPEEDS_KM_H {
            o.push_str(&format!(" {:>22}", format!("from {v:.0} km/h")));
        }
        o.push('\n');
        for s in &self.surfaces {
            o.push_str(&format!("  {:<14}", s.surface));
            for p in &s.stops {
                let flag = |r: &StopResult| {
                    let mut f = String::new();
                    if !r.lock_up.is_empty() {
                        f.push('L');
                    }
                    if !r.lift_off.is_empty() {
                        f.push('S');
                    }
                    f
                };
                // a stop that did not end within the simulated distance is said so, never
                // shown as a number
                let dist = |r: &StopResult| {
                    if r.stopped {
                        format!("{:.1}{}", r.total_distance_m, flag(r))
                    } else {
                        "none".to_string()
                    }
                };
                o.push_str(&format!(
                    " {:>22}",
                    format!("{} / {} m", dist(&p.with_abs), dist(&p.without_abs))
                ));
            }
            o.push('\n');
        }
        o.push_str(&format!(
            "  (L: a wheel locked, S: stoppie; none: no stop within {MAX_BRAKING_DISTANCE_M:.0} m of braking)\n"
        ));
        if let Some(first) = self.surfaces.first() {
            o.push_str("\nHighest speed that stops within the sight distance: ABS / no ABS (suitable speed with ABS)\n");
            o.push_str(&format!("  {:<14}", "surface"));
            for s in &first.safe {
                o.push_str(&format!(
                    " {:>26}",
                    format!("sight {:.0} m", s.sight_distance_m)
                ));
            }
            o.push('\n');
            for s in &self.surfaces {
                o.push_str(&format!("  {:<14}", s.surface));
                for x in &s.safe {
                    o.push_str(&format!(
                        " {:>26}",
                        format!(
                            "{} / {} km/h ({})",
                            speed(x.with_abs_km_per_h as f64),
                            speed(x.without_abs_km_per_h as f64),
                            speed(x.suitable_with_abs_km_per_h)
                        )
                    ));
                }
                o.push('\n');
            }
            o.push_str(&format!(
                "  (suitable speed = the lower of the safe speed with ABS and the paper metric; \u{2265}{MAX_SEARCH_KM_H}: every speed searched stops in time)\n"
            ));
        }
        o
    }

    /// Plot total stopping distance vs speed per surface (lines: ABS, crosses: no ABS).
    pub fn plot(&self, dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
        let mut series = Vec::new();
        for (i, s) in self.surfaces.iter().enumerate() {
            let c = PALETTE[i % PALETTE.len()];
            series.push(Series::line(
                format!("{} ABS", s.surface),
                s.curve.iter().map(|p| (p.0, p.1)).collect(),
                c,
            ));
            series.push(Series::markers(
                format!("{} no ABS", s.surface),
                s.curve.iter().map(|p| (p.0, p.2)).collect(),
                c,
            ));
        }
        let title = format!(
            "Total stopping distance (reaction {:.1} s + braking; axis ends at 400 m)",
            self.reaction_time_s
        );
        plot::render(
            &dir.join("stopping_distance"),
            plot::SIZE,
            &LineChart {
                title: &title,
                x_label: "initial speed (km/h)",
                y_label: "stopping distance (m)",
                series: &series,
                y_range: Some((0.0, 400.0)),
                x_range: Some((0.0, 155.0)),
                legend: Some(plotters::prelude::SeriesLabelPosition::UpperLeft),
            },
        )
    }
}

/// The suitable speed at one point of a route (docs/model.md §17.1).
#[derive(Debug, Clone, Serialize)]
pub struct RoutePoint {
    /// Distance of the centre of gravity along the route, m.
    pub distance_m: f64,
    /// Highest speed of the curve there with the rider's margin, `√(use·μ·g·R)`, km/h
    /// (`None`: a straight).
    pub curve_km_per_h: Option<f64>,
    /// The curve's grip limit itself, `√(μ·g·R)`, km/h (`None`: a straight).
    pub curve_grip_limit_km_per_h: Option<f64>,
    /// Speed limit, km/h (`None`: none).
    pub speed_limit_km_per_h: Option<f64>,
    /// Per sight distance: the highest whole km/h from which the motorcycle, seeing an
    /// obstacle from here, reacts and stops within it (the stop simulated on the road ahead).
    pub stop_km_per_h: Vec<f64>,
    /// Per sight distance: the lowest of the curve speed, the stop speed and the limit.
    pub suitable_km_per_h: Vec<f64>,
    /// Per sight distance: which of them sets it (`curve`, `sight distance`, `speed limit`).
    pub set_by: Vec<&'static str>,
}

/// The suitable speed along a route.
#[derive(Debug, Clone, Serialize)]
pub struct RouteAdvice {
    /// The sight distances, m.
    pub sight_distances_m: Vec<f64>,
    /// Share of the peak friction a curve may take (`look_ahead.curve_friction_use`).
    pub curve_friction_use: f64,
    /// With ABS.
    pub abs: bool,
    /// The points, in increasing distance.
    pub points: Vec<RoutePoint>,
}

/// Why `step_m` and `to_m` cannot make a route profile for [`advise_route`] (`None` when they
/// can): the last point within (0, 10⁶] m, a step of at least 1 m and at most 20 000 points.
/// `step` and `to` are how the caller names them (`--step`, `step_m`).
pub fn route_span_problem(step_m: f64, to_m: f64, step: &str, to: &str) -> Option<String> {
    let num = motodyn::error::num;
    if !(to_m.is_finite() && to_m > 0.0 && to_m <= 1e6) {
        return Some(format!(
            "{to} {}: expected a distance in (0, 1000000] m",
            num(to_m)
        ));
    }
    if !(step_m.is_finite() && step_m >= 1.0 && to_m / step_m <= 20_000.0) {
        return Some(format!(
            "{step} {}: expected a step of at least 1 m and at most 20 000 points up to {to} {} m",
            num(step_m),
            num(to_m)
        ));
    }
    None
}

/// Spacing of a route advice's points when none is given (`--step`, `step_m`), m.
pub const DEFAULT_STEP_M: f64 = 25.0;

/// The first of a route advice's `options` (whether given, and its name: `--abs`, `abs`)
/// given without a route to advise along, as a problem naming it and how a route is given
/// (`give`: `--route FILE`, `route=`). The CLI and Python ask it alike.
pub fn route_options_problem(options: &[(bool, &str)], give: &str) -> Option<String> {
    let (_, name) = options.iter().find(|(given, _)| *given)?;
    Some(format!(
        "{name}: expected a route to advise along: give {give}, or a scenario with [[route.segment]] tables"
    ))
}

/// What a route advice asks ([`advise_route`]): the sight distances, where along the route
/// and with which brakes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RouteQuestion<'a> {
    /// Sight distances, m: one suitable speed per point and distance.
    pub sight_m: &'a [f64],
    /// Spacing of the points from 0, m (at least 1; [`route_span_problem`] checks it).
    pub step_m: f64,
    /// The last point, m.
    pub to_m: f64,
    /// Whether the emergency stops brake with ABS.
    pub abs: bool,
}

/// The suitable speed as a profile along `route` for the motorcycle `p` (docs/model.md §17.1):
/// at every `q.step_m` from 0 to `q.to_m`, and just after each segment start, the lowest of
/// the curve's speed with the margin `p.look_ahead.curve_friction_use`, the speed from which
/// an emergency stop (reaction `p.manoeuvre.reaction_time_s`, then the brakes, with or without
/// ABS) ends within each sight distance, simulated on the road ahead of the point (a stop that
/// starts on dry and runs onto wet is longer), and the speed limit. Points in parallel.
pub fn advise_route(
    p: &ModelParams,
    route: &motodyn::road::Route,
    q: &RouteQuestion,
    accuracy: impl Into<Accuracy>,
) -> Result<RouteAdvice, SimError> {
    let never = AtomicBool::new(false);
    advise_route_until(p, route, q, accuracy, &never).map(|a| a.expect("not stopped"))
}

/// [`advise_route`] that gives up once `stop` is set (from another thread: Python's Ctrl-C):
/// `None` then, soon after (each point looks at it before its searches).
pub fn advise_route_until(
    p: &ModelParams,
    route: &motodyn::road::Route,
    q: &RouteQuestion,
    accuracy: impl Into<Accuracy>,
    stop: &AtomicBool,
) -> Result<Option<RouteAdvice>, SimError> {
    let RouteQuestion {
        sight_m,
        step_m,
        to_m,
        abs,
    } = *q;
    let accuracy: Accuracy = accuracy.into();
    use motodyn::rider::look_ahead::curve_speed;
    use motodyn::units::m_s_to_km_h;
    let veh = motodyn::stopping::stop_vehicle_on(p, abs, Some(route.clone()))?;
    let mut xs: Vec<f64> = (0..)
        .map(|k| k as f64 * step_m)
        .take_while(|x| *x <= to_m)
        .collect();
    xs.extend(
        route
            .segments()
            .iter()
            .map(|s| s.start_m + 1e-3)
            .filter(|x| x.is_finite() && *x > 0.0 && *x <= to_m),
    );
    xs.sort_by(f64::total_cmp);
    xs.dedup_by(|a, b| (*a - *b).abs() < 0.01);
    let use_ = p.look_ahead.curve_friction_use;
    let g = p.body.gravity_m_s2;
    let reaction = p.manoeuvre.reaction_time_s;
    // a point's sight distances share the stops they simulate, each to the longest
    let longest = sight_m.iter().copied().fold(0.0, f64::max);
    let route_point = |x: f64,
                       guesses: &mut [Option<u32>]|
     -> Result<Option<RoutePoint>, SimError> {
        if stop.load(Ordering::Relaxed) {
            return Ok(None);
        }
        let seg = route.segment(route.index_at(x));
        let mu = seg.peak_friction;
        let curved = seg.curvature_per_m != 0.0;
        let curve = curved.then(|| m_s_to_km_h(curve_speed(seg.curvature_per_m, use_, mu, g)));
        let grip = curved.then(|| m_s_to_km_h(curve_speed(seg.curvature_per_m, 1.0, mu, g)));
        let limit = seg
            .speed_limit_m_s
            .is_finite()
            .then(|| m_s_to_km_h(seg.speed_limit_m_s));
        let mut stop = Vec::new();
        let mut suitable = Vec::new();
        let mut set_by = Vec::new();
        let mut stops = motodyn::stopping::StopsSeenAt::new(&veh, x, reaction, accuracy, longest);
        for (&d, guess) in sight_m.iter().zip(guesses.iter_mut()) {
            let v = stops.safe_speed(d, *guess)?;
            *guess = Some(v);
            let v = v as f64;
            let mut best = (v, "sight distance");
            for (c, why) in [(curve, "curve"), (limit, "speed limit")] {
                if let Some(c) = c {
                    if c < best.0 {
                        best = (c, why);
                    }
                }
            }
            stop.push(v);
            suitable.push(best.0);
            set_by.push(best.1);
        }
        Ok(Some(RoutePoint {
            distance_m: x,
            curve_km_per_h: curve,
            curve_grip_limit_km_per_h: grip,
            speed_limit_km_per_h: limit,
            stop_km_per_h: stop,
            suitable_km_per_h: suitable,
            set_by,
        }))
    };
    // The points in runs of neighbours, each run in order. A run's first search starts from
    // 1 km/h upwards, and each next one at its predecessor's answer (`safe_speed_near`; 2–3
    // simulated stops where the road ahead does not change, against bisection's 10). On a
    // route the stop that fits is not always monotone in the speed: in and before a bend,
    // stops from middling speeds slide while those from speeds whose reaction distance carries
    // the braking past the bend do not, and bisection over 1…300 km/h could land on that upper
    // region (at 400 m of scenarios/route-bends.csv: 79 km/h, every speed from 36 to about 70
    // sliding). Searched from below, the answer is the lower boundary (docs/model.md §17.1).
    let run_len = xs
        .len()
        .div_ceil(4 * rayon::current_num_threads())
        .clamp(1, 32);
    let points = xs
        .par_chunks(run_len)
        .with_max_len(1)
        .map(|run| -> Result<Vec<Option<RoutePoint>>, SimError> {
            let mut guesses: Vec<Option<u32>> = vec![Some(1); sight_m.len()];
            run.iter().map(|&x| route_point(x, &mut guesses)).collect()
        })
        .collect::<Result<Vec<_>, _>>()?;
    let Some(points) = points.into_iter().flatten().collect::<Option<Vec<_>>>() else {
        return Ok(None);
    };
    Ok(Some(RouteAdvice {
        sight_distances_m: sight_m.to_vec(),
        curve_friction_use: use_,
        abs,
        points,
    }))
}

impl RouteAdvice {
    /// A table: distance, the limits, the suitable speed per sight distance.
    pub fn table(&self) -> String {
        let opt = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{v:.0}"));
        let mut s = format!(
            "suitable speed along the route ({} ABS; curves at {:.0} % of the peak friction), km/h\n{:>10} {:>7} {:>7}",
            if self.abs { "with" } else { "without" },
            100.0 * self.curve_friction_use,
            "distance m",
            "curve",
            "limit"
        );
        for d in &self.sight_distances_m {
            s += &format!(" {:>14}", format!("stop in {d:.0} m"));
            s += &format!(" {:>9}", "suitable");
        }
        s.push('\n');
        for p in &self.points {
            s += &format!(
                "{:>10.1} {:>7} {:>7}",
                p.distance_m,
                opt(p.curve_km_per_h),
                opt(p.speed_limit_km_per_h)
            );
            for (v, u) in p.stop_km_per_h.iter().zip(&p.suitable_km_per_h) {
                s += &format!(" {:>14} {:>9.0}", speed(*v), u);
            }
            s.push('\n');
        }
        s
    }

    /// `route_advice.png`: the suitable speed per sight distance against the distance, with
    /// each limit.
    pub fn plot(&self, dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
        let x: Vec<f64> = self.points.iter().map(|p| p.distance_m).collect();
        let line = |f: &dyn Fn(&RoutePoint) -> Option<f64>| -> Vec<(f64, f64)> {
            self.points
                .iter()
                .zip(&x)
                .map(|(p, &x)| (x, f(p).unwrap_or(f64::NAN)))
                .collect()
        };
        let mut series = Vec::new();
        for (i, d) in self.sight_distances_m.iter().enumerate() {
            series.push(Series::line(
                format!("suitable, sight {d:.0} m"),
                line(&|p| Some(p.suitable_km_per_h[i])),
                PALETTE[i % PALETTE.len()],
            ));
            series.push(Series::dashed(
                format!("stops within {d:.0} m"),
                line(&|p| Some(p.stop_km_per_h[i]).filter(|v| *v < MAX_SEARCH_KM_H as f64)),
                PALETTE[i % PALETTE.len()],
            ));
        }
        series.push(Series::dashed(
            format!("curve at {:.0} % of grip", 100.0 * self.curve_friction_use),
            line(&|p| p.curve_km_per_h),
            PALETTE[4],
        ));
        series.push(Series::dashed(
            "curve's grip limit √(μgR)",
            line(&|p| p.curve_grip_limit_km_per_h),
            PALETTE[5],
        ));
        series.push(Series::dashed(
            "speed limit",
            line(&|p| p.speed_limit_km_per_h),
            PALETTE[3],
        ));
        let top = series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.1))
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max);
        plot::render(
            &dir.join("route_advice"),
            plot::SIZE,
            &LineChart {
                title: "Suitable speed along the route",
                x_label: "distance (m)",
                y_label: "speed (km/h)",
                series: &series,
                y_range: Some((0.0, 1.1 * top.max(1.0))),
                x_range: None,
                legend: None,
            },
        )
    }
}
