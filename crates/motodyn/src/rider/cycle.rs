//! A rider who follows a speed trace — `docs/model.md` §10.1 (issue 14): drive cycles (the
//! WMTC parts of UN GTR No. 2 ship with the library, `data/cycles/`) or any user trace, and
//! the controller that turns the trace into throttle and brake commands.
//!
//! The controller (`Follower::commands`): the rider reads the trace `preview_s` ahead and
//! asks for the acceleration that closes the gap to it in that time, plus an integral of the
//! speed error (with anti-windup) for what the feed-forward misses:
//!
//! ```text
//! a* = (v_trace(t + tp) − v)/tp + ki·z,   dz/dt = v_trace(t) − v
//! ```
//!
//! The force it needs is `F = m_eq·a* + Fdrag + Froll + Fgrade` (the road load as the vehicle
//! computes it). `F > 0` opens the throttle by `F / F_max` (F_max: the powertrain's largest
//! wheel force at its present speed); `F < 0` brakes: regeneration first on an electric
//! drive (the rear brake's request goes to the machine first), the rest split front/rear.

use crate::real::Real;
use crate::road::{RoadCondition, Route};
use crate::scenario::spans::{csv_cell_column, csv_row_start};
use serde::{Deserialize, Serialize};

/// The built-in drive cycles: name, description, CSV text (`data/cycles/`, attribution in its
/// README).
pub const BUILTIN_CYCLES: [(&str, &str, &str); 3] = [
    (
        "wmtc-part1",
        "WMTC part 1 (urban), UN GTR No. 2, 600 s, max 60 km/h",
        include_str!("../../data/cycles/wmtc_part1.csv"),
    ),
    (
        "wmtc-part2",
        "WMTC part 2 (rural), UN GTR No. 2, 600 s, max 94.9 km/h",
        include_str!("../../data/cycles/wmtc_part2.csv"),
    ),
    (
        "wmtc-part3",
        "WMTC part 3 (motorway), UN GTR No. 2, 600 s, max 125.3 km/h",
        include_str!("../../data/cycles/wmtc_part3.csv"),
    ),
];

/// Why a trace could not be read.
#[derive(Debug, Clone, PartialEq)]
pub struct TraceError(pub String);

impl std::fmt::Display for TraceError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// What a trace's abscissa is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    /// Time, s (a drive cycle).
    Time,
    /// Distance of the centre of gravity along the route, m (the look-ahead rider's plan).
    Distance,
}

/// A speed trace: target speed over time (a drive cycle) or over distance (a route plan),
/// linear between its points.
#[derive(Debug, Clone, PartialEq)]
pub struct SpeedTrace {
    /// Name (a built-in cycle's, or the file's).
    pub name: String,
    /// What `times_s` holds: times (s) or distances (m).
    pub axis: Axis,
    times_s: Vec<f64>,
    speeds_m_s: Vec<f64>,
    /// Road grade from each point on, % (uphill positive), if the trace has a grade column.
    grades_percent: Option<Vec<f64>>,
    /// A plan over distance as its exact curves (the look-ahead rider's): the speeds and
    /// slopes come from them, the points sample them.
    pub envelope: Option<std::sync::Arc<crate::rider::look_ahead::Envelope>>,
}

/// Most points in a trace (a day at 1 Hz).
pub const MAX_TRACE_POINTS: usize = 86_400 * 10;

impl SpeedTrace {
    /// A built-in cycle by name (`wmtc-part1`, `wmtc-part2`, `wmtc-part3`).
    pub fn builtin(name: &str) -> Option<Self> {
        BUILTIN_CYCLES
            .iter()
            .find(|c| c.0 == name)
            .map(|c| Self::from_csv(c.0, c.2).expect("the built-in cycles are valid"))
    }

    /// The built-in cycles' names, `wmtc-part1, wmtc-part2, wmtc-part3`.
    pub fn builtin_names() -> String {
        let names: Vec<&str> = BUILTIN_CYCLES.iter().map(|c| c.0).collect();
        names.join(", ")
    }

    /// The problem of a cycle name that is neither a built-in cycle nor a file.
    pub fn not_found(name: &str) -> TraceError {
        TraceError(format!(
            "cycle `{}`: neither a built-in cycle ({}) nor a file",
            crate::error::printable(name),
            Self::builtin_names()
        ))
    }

    /// Read a trace from CSV text with the columns `time_s`, `speed_km_per_h` and, optionally,
    /// `grade_percent` (others are refused by name); times rise strictly from 0, speeds are
    /// finite and ≥ 0, grades within ±100 % (45°).
    pub fn from_csv(name: &str, text: &str) -> Result<Self, TraceError> {
        let mut rdr = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_reader(text.as_bytes());
        let headers = rdr
            .headers()
            .map_err(|e| TraceError(format!("{name}:1:1: the header row cannot be read: {e}")))?
            .clone();
        let col = |want: &str| headers.iter().position(|h| h == want);
        let (Some(it), Some(iv)) = (col("time_s"), col("speed_km_per_h")) else {
            return Err(TraceError(format!(
                "{name}:1:1: the header must name the columns time_s and speed_km_per_h (found: {})",
                headers.iter().collect::<Vec<_>>().join(", ")
            )));
        };
        if let Some((i, other)) = headers
            .iter()
            .enumerate()
            .find(|(_, h)| !["time_s", "speed_km_per_h", "grade_percent"].contains(h))
        {
            let column = csv_cell_column(text, 0, i);
            return Err(TraceError(format!(
                "{name}:1:{column}: unknown column `{}`: expected time_s, speed_km_per_h and optionally grade_percent",
                crate::error::printable(other)
            )));
        }
        let ig = col("grade_percent");
        let (mut t, mut v, mut g) = (Vec::new(), Vec::new(), Vec::new());
        for rec in rdr.records() {
            let rec = rec.map_err(|e| {
                let line = e.position().map_or(1, |p| p.line());
                TraceError(format!("{name}:{line}:1: {e}"))
            })?;
            let (line, byte) = csv_row_start(text, rec.position());
            // `FILE:LINE:COLUMN` of cell i of this row, as a scenario file's problems are placed
            let at = |i: usize| format!("{name}:{line}:{}", csv_cell_column(text, byte, i));
            let num = |i: usize, what: &str| -> Result<f64, TraceError> {
                let s = rec.get(i).unwrap_or("");
                s.parse::<f64>().map_err(|_| {
                    TraceError(format!(
                        "{}: {what} = `{}`: expected a number",
                        at(i),
                        crate::error::printable(s)
                    ))
                })
            };
            let (ti, vi) = (num(it, "time_s")?, num(iv, "speed_km_per_h")?);
            if !(ti.is_finite() && ti >= 0.0) {
                return Err(TraceError(format!(
                    "{}: time_s = {ti}: expected a finite time >= 0",
                    at(it)
                )));
            }
            if let Some(&last) = t.last() {
                if ti <= last {
                    return Err(TraceError(format!(
                        "{}: time_s = {ti}: expected a time after the previous row's {last}",
                        at(it)
                    )));
                }
            } else if ti != 0.0 {
                return Err(TraceError(format!(
                    "{}: time_s = {ti}: the trace must start at 0 s",
                    at(it)
                )));
            }
            if !(vi.is_finite() && (0.0..=500.0).contains(&vi)) {
                return Err(TraceError(format!(
                    "{}: speed_km_per_h = {vi}: expected a speed in [0, 500]",
                    at(iv)
                )));
            }
            if t.len() >= MAX_TRACE_POINTS {
                return Err(TraceError(format!(
                    "{name}: more than {MAX_TRACE_POINTS} rows"
                )));
            }
            if let Some(ig) = ig {
                let gi = num(ig, "grade_percent")?;
                if !(gi.is_finite() && gi.abs() <= 100.0) {
                    return Err(TraceError(format!(
                        "{}: grade_percent = {gi}: expected a grade in [-100, 100] % (45°)",
                        at(ig)
                    )));
                }
                g.push(gi);
            }
            t.push(ti);
            v.push(vi / 3.6);
        }
        if t.len() < 2 {
            return Err(TraceError(format!(
                "{name}: a trace needs at least two rows (found {})",
                t.len()
            )));
        }
        Ok(Self {
            name: name.to_string(),
            axis: Axis::Time,
            times_s: t,
            speeds_m_s: v,
            grades_percent: ig.map(|_| g),
            envelope: None,
        })
    }

    /// Read a trace from the CSV text of the file at `path` (as [`Self::from_csv`]): the
    /// errors name the file as given, the trace is named by the file's stem.
    pub fn from_csv_file(path: &std::path::Path, text: &str) -> Result<Self, TraceError> {
        let shown = crate::error::printable(&path.display().to_string());
        let mut trace = Self::from_csv(&shown, text)?;
        trace.name = path.file_stem().map_or("cycle".into(), |s| {
            crate::error::printable(&s.to_string_lossy())
        });
        Ok(trace)
    }

    /// A trace over distance: `points` are `(distance m, speed m/s)` with strictly rising
    /// distances (at least two).
    pub fn along_distance(name: &str, points: &[(f64, f64)]) -> Result<Self, TraceError> {
        if points.len() < 2 {
            return Err(TraceError(format!(
                "{name}: a plan needs two points at least"
            )));
        }
        for w in points.windows(2) {
            if !(w[1].0 > w[0].0 && w[1].0.is_finite() && w[0].0.is_finite()) {
                return Err(TraceError(format!(
                    "{name}: distance {} m after {} m: expected rising finite distances",
                    w[1].0, w[0].0
                )));
            }
        }
        if let Some(p) = points.iter().find(|p| !(p.1.is_finite() && p.1 >= 0.0)) {
            return Err(TraceError(format!(
                "{name}: speed {} m/s at {} m: expected a finite speed >= 0",
                p.1, p.0
            )));
        }
        Ok(Self {
            name: name.to_string(),
            axis: Axis::Distance,
            times_s: points.iter().map(|p| p.0).collect(),
            speeds_m_s: points.iter().map(|p| p.1).collect(),
            grades_percent: None,
            envelope: None,
        })
    }

    /// Whether the trace sets the road's grade (a `grade_percent` column).
    pub fn has_grade(&self) -> bool {
        self.grades_percent.is_some()
    }

    /// The problem of riding a trace with a grade column, which is the road, on another road
    /// as well: a route given to the ride (`given`, as the interface names it: `--route r.csv`,
    /// `route=`), the scenario's own `[[route.segment]]` list, or a body grade; `None` when
    /// the trace has no grades or nothing else sets them. The CLI and Python ask it alike.
    pub fn road_conflict(
        &self,
        given: Option<&str>,
        scenario_route: bool,
        body_grade_deg: f64,
    ) -> Option<String> {
        if !self.has_grade() {
            return None;
        }
        let other = match (given, scenario_route) {
            (Some(g), _) => format!("{g} is a road"),
            (None, true) => "the scenario a [[route.segment]] list".to_string(),
            (None, false) if body_grade_deg != 0.0 => {
                return Some(format!(
                    "body.grade_deg = {}: expected 0 with a cycle that has a grade_percent column (the column sets the grade)",
                    crate::error::num(body_grade_deg)
                ))
            }
            (None, false) => return None,
        };
        Some(format!(
            "cycle `{}` has a grade_percent column and {other}: give the grades in one of them",
            self.name
        ))
    }

    /// The road the trace's grade column describes, on `road` (`docs/model.md` §10.1): each
    /// row's grade holds from the distance the trace has covered at that row to where the
    /// grade next changes (the hill is where the road is, wherever the rider is on it). Rows
    /// at standstill (no distance) and repeated grades add no segment. `None` without a grade
    /// column.
    pub fn route(&self, road: RoadCondition) -> Option<Route> {
        let g = self.grades_percent.as_ref()?;
        let rad = |pct: f64| (pct / 100.0).atan();
        let mut segments = vec![(f64::NEG_INFINITY, rad(g[0]), road)];
        let (mut d, mut last) = (0.0, g[0]);
        for k in 1..self.times_s.len() {
            d += 0.5
                * (self.speeds_m_s[k - 1] + self.speeds_m_s[k])
                * (self.times_s[k] - self.times_s[k - 1]);
            if g[k] == last {
                continue;
            }
            match segments.last_mut() {
                // no distance since the previous change (standing still): the later grade
                // replaces it
                Some(prev) if prev.0 >= d => prev.1 = rad(g[k]),
                _ => segments.push((d, rad(g[k]), road)),
            }
            last = g[k];
        }
        Some(Route::new(segments).expect("starts rise and grades are within ±45°"))
    }

    /// The trace's end time, s.
    pub fn duration_s(&self) -> f64 {
        *self.times_s.last().expect("two points at least")
    }

    /// The times and speeds (m/s) of the points.
    pub fn points(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.times_s
            .iter()
            .copied()
            .zip(self.speeds_m_s.iter().copied())
    }

    /// Index `k` with `t_k ≤ t < t_{k+1}` (clamped to the ends).
    #[inline]
    fn interval(&self, t: f64) -> usize {
        let ts = &self.times_s;
        let n = ts.len();
        // a first guess from the mean spacing is the interval of an evenly spaced trace (a
        // drive cycle at 1 Hz) or its neighbour; the binary search finds any other
        let g = (t - ts[0]) * (n - 1) as f64 / (ts[n - 1] - ts[0]);
        if g >= 0.0 && g < (n - 1) as f64 {
            let k = g as usize;
            for k in [k, k.wrapping_sub(1), k + 1] {
                if k <= n - 2 && ts[k] <= t && (k == n - 2 || t < ts[k + 1]) {
                    return k;
                }
            }
        }
        self.interval_by_search(t)
    }

    /// [`SpeedTrace::interval`] by binary search.
    fn interval_by_search(&self, t: f64) -> usize {
        let n = self.times_s.len();
        match self.times_s.binary_search_by(|x| x.total_cmp(&t)) {
            Ok(k) => k.min(n - 2),
            Err(0) => 0,
            Err(k) => (k - 1).min(n - 2),
        }
    }

    /// The first point of the trace strictly after `t` (`None` past the last one).
    #[inline]
    pub fn next_point_after(&self, t: f64) -> Option<f64> {
        let k = self.times_s.partition_point(|&x| x <= t);
        self.times_s.get(k).copied()
    }

    /// Target speed at `t`, m/s: linear between the points, the end values beyond them.
    #[inline]
    pub fn speed_at(&self, t: f64) -> f64 {
        if let Some(e) = &self.envelope {
            return e.speed(t);
        }
        let (ts, vs) = (&self.times_s, &self.speeds_m_s);
        if t <= ts[0] {
            return vs[0];
        }
        let n = ts.len();
        if t >= ts[n - 1] {
            return vs[n - 1];
        }
        let k = self.interval(t);
        let f = (t - ts[k]) / (ts[k + 1] - ts[k]);
        vs[k] + f * (vs[k + 1] - vs[k])
    }

    /// [`SpeedTrace::speed_at`] in the number type of the evaluation (the look-ahead rider
    /// reads its plan at a distance that depends on the state).
    #[inline]
    pub fn speed_at_real<S: Real>(&self, t: S) -> S {
        if let Some(e) = &self.envelope {
            return e.speed(t);
        }
        let (ts, vs) = (&self.times_s, &self.speeds_m_s);
        let n = ts.len();
        if t.re() <= ts[0] {
            return S::cst(vs[0]);
        }
        if t.re() >= ts[n - 1] {
            return S::cst(vs[n - 1]);
        }
        let k = self.interval(t.re());
        let slope = (vs[k + 1] - vs[k]) / (ts[k + 1] - ts[k]);
        (t - ts[k]) * slope + vs[k]
    }

    /// Slope of the trace at `t` (m/s per unit of the abscissa; 0 beyond its ends).
    #[inline]
    pub fn slope_at(&self, t: f64) -> f64 {
        if let Some(e) = &self.envelope {
            return e.slope(t);
        }
        let (ts, vs) = (&self.times_s, &self.speeds_m_s);
        let n = ts.len();
        if t < ts[0] || t >= ts[n - 1] {
            return 0.0;
        }
        let k = self.interval(t);
        (vs[k + 1] - vs[k]) / (ts[k + 1] - ts[k])
    }

    /// [`SpeedTrace::slope_at`] in the number type of the evaluation.
    #[inline]
    pub fn slope_at_real<S: Real>(&self, t: S) -> S {
        match &self.envelope {
            Some(e) => e.slope(t),
            None => S::cst(self.slope_at(t.re())),
        }
    }

    /// The tolerance band at `t` (m/s): from the lowest trace speed within `±dt` less `dv`
    /// to the highest within `±dt` plus `dv` (the lower limit not below 0).
    pub fn band(&self, t: f64, dv: f64, dt: f64) -> (f64, f64) {
        let (mut lo, mut hi) = (self.speed_at(t - dt), self.speed_at(t - dt));
        for v in [self.speed_at(t), self.speed_at(t + dt)] {
            lo = lo.min(v);
            hi = hi.max(v);
        }
        let first = self.times_s.partition_point(|&x| x <= t - dt);
        for k in first..self.times_s.len() {
            if self.times_s[k] >= t + dt {
                break;
            }
            lo = lo.min(self.speeds_m_s[k]);
            hi = hi.max(self.speeds_m_s[k]);
        }
        ((lo - dv).max(0.0), hi + dv)
    }

    /// The distance the trace covers, m (its speed integrated exactly, trapezoids).
    pub fn distance_m(&self) -> f64 {
        self.times_s
            .windows(2)
            .zip(self.speeds_m_s.windows(2))
            .map(|(t, v)| 0.5 * (v[0] + v[1]) * (t[1] - t[0]))
            .sum()
    }
}

/// Speed below which a rider stopped at a stop of the trace holds the machine on the brakes
/// against a climb, m/s (in full from 0 down, fading out linearly to this speed).
pub const HOLD_FADE_M_S: f64 = 0.5;

/// How many times the climb's pull a stopped rider's brakes are squeezed to hold.
pub const HOLD_MARGIN: f64 = 4.0;

/// The follower's tuning, as written in scenario files (`[follower]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FollowerParams {
    /// How far ahead the rider reads the trace tp, s (the P gain is 1/tp).
    pub preview_s: f64,
    /// Integral gain ki on the speed error, 1/s².
    pub integral_gain_per_s2: f64,
    /// Share of the friction braking on the front wheel.
    pub front_brake_share: f64,
    /// Speed tolerance of the band, km/h.
    pub band_speed_km_per_h: f64,
    /// Time tolerance of the band, s.
    pub band_time_s: f64,
    /// Share of each tire's peak force the rider asks for at most, driving or braking.
    pub grip_use: f64,
}

impl Default for FollowerParams {
    fn default() -> Self {
        Self {
            preview_s: 1.0,
            integral_gain_per_s2: 0.2,
            front_brake_share: 0.7,
            band_speed_km_per_h: 3.2,
            band_time_s: 1.0,
            grip_use: 0.8,
        }
    }
}

impl FollowerParams {
    /// Check ranges (keys under `prefix`).
    pub fn check(&self, prefix: &str) -> crate::error::Check {
        let mut c = crate::error::Check::new(prefix);
        c.within("preview_s", self.preview_s, 0.05, 10.0);
        c.within("integral_gain_per_s2", self.integral_gain_per_s2, 0.0, 10.0);
        c.within("front_brake_share", self.front_brake_share, 0.0, 1.0);
        c.within("band_speed_km_per_h", self.band_speed_km_per_h, 0.0, 50.0);
        c.within("band_time_s", self.band_time_s, 0.0, 10.0);
        c.within("grip_use", self.grip_use, 0.05, 1.0);
        c
    }
}

/// The rider's commands at one instant, in the number type of the evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Commands<S> {
    /// Throttle ∈ [0, 1].
    pub throttle: S,
    /// Front brake level ∈ [0, 1].
    pub brake_front: S,
    /// Rear brake level ∈ [0, 1].
    pub brake_rear: S,
    /// Rate of the integral state dz/dt, m/s.
    pub integral_rate: S,
}

/// What the follower needs to know of the vehicle at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Situation<S> {
    /// Time, s.
    pub t: f64,
    /// Position of the centre of gravity along the route, m.
    pub x: S,
    /// Speed, m/s.
    pub v: S,
    /// The integral of the speed error z, m.
    pub z: S,
    /// Road load: drag + rolling resistance + grade force, N.
    pub road_load_n: S,
    /// The grade's pull backwards, `m·g·sin β`, N (part of `road_load_n`; < 0 downhill).
    pub grade_n: f64,
    /// Drive force at the wheels at closed and at full throttle now, N (closed ≤ 0: engine
    /// friction or coast regeneration; full > closed).
    pub drive_n: (S, S),
    /// Drive force an engine's clutch or converter passes to the wheels now, whatever the
    /// throttle, N: `None` for an electric drive (its torque follows the command at once) and
    /// at speeds from `HOLD_FADE_M_S` up, where it is not read.
    pub coupling_n: Option<S>,
    /// Regenerative braking force the brakes can ask for at the rear wheel beyond the coast
    /// share, N (0 without).
    pub regen_rear_n: S,
    /// Largest friction brake force of the front and the rear brakes, N.
    pub max_brake_n: (f64, f64),
    /// Peak longitudinal force the front and the rear tires can carry now (the tire law at
    /// its peak slip, on the road under each wheel, at the present normal loads), N.
    pub grip_n: (S, S),
    /// Where the driven wheel's slip stands between the start of the traction limit (0: the
    /// slip at which the tire gives `grip_use` of its peak force) and the peak slip (1).
    pub traction_fade: S,
    /// Equivalent mass (body and rotating inertias reduced to the wheel), kg.
    pub mass_eq_kg: f64,
}

/// A validated follower: the trace and the tuning.
#[derive(Debug, Clone, PartialEq)]
pub struct Follower {
    /// The trace (over time, or over distance for the look-ahead rider).
    pub trace: SpeedTrace,
    /// Tuning.
    pub params: FollowerParams,
    /// Largest deceleration the rider asks for, m/s² (`None`: as the trace needs).
    pub max_decel_m_s2: Option<f64>,
}

impl Follower {
    /// The target speed now and `tp` ahead: at `t` and `t + tp` on a trace over time, at the
    /// position `x` and where the rider will be in `tp`, `x + v·tp`, on a plan over distance.
    #[inline]
    fn targets<S: Real>(&self, t: f64, x: S, v: S) -> (S, S) {
        let tp = self.params.preview_s;
        match self.trace.axis {
            Axis::Time => (
                S::cst(self.trace.speed_at(t)),
                S::cst(self.trace.speed_at(t + tp)),
            ),
            Axis::Distance => (
                self.trace.speed_at_real(x),
                self.trace.speed_at_real(x + v * tp),
            ),
        }
    }

    /// The acceleration asked for. On a trace over time, `(v_trace(t + tp) − v)/tp + ki·z`.
    /// On a plan over distance, the plan's own acceleration where the rider is, `v·dv_plan/dx`,
    /// plus the gap closed in `tp`, `(v_plan(x) − v)/tp + ki·z` (reading the plan ahead
    /// instead would ease off before each braking curve ends and arrive late). Not below
    /// `−max_decel`.
    #[inline]
    pub fn demand<S: Real>(&self, t: f64, x: S, v: S, z: S) -> S {
        let tp = self.params.preview_s;
        let (now, ahead) = self.targets(t, x, v);
        let z_term = z * self.params.integral_gain_per_s2;
        let a = match self.trace.axis {
            Axis::Time => (ahead - v) / tp + z_term,
            Axis::Distance => v * self.trace.slope_at_real(x) + (now - v) / tp + z_term,
        };
        match self.max_decel_m_s2 {
            Some(d) if a.re() < -d => S::cst(-d),
            _ => a,
        }
    }

    /// The first time after `t` at which the commands have a kink of the trace: a point of
    /// a trace over time, read now or `tp` ahead (`None` on a plan over distance, whose kinks
    /// are in position, or past the trace's end).
    pub fn next_kink_after(&self, t: f64) -> Option<f64> {
        if self.trace.axis != Axis::Time {
            return None;
        }
        let tp = self.params.preview_s;
        let now = self.trace.next_point_after(t);
        let ahead = self.trace.next_point_after(t + tp).map(|tk| tk - tp);
        [now, ahead].into_iter().flatten().reduce(f64::min)
    }

    /// Throttle and brake commands (§10.1) and the integral's rate with anti-windup: the
    /// integral stops while a command is saturated in the direction the error pushes.
    #[inline]
    pub fn commands<S: Real>(&self, s: &Situation<S>) -> Commands<S> {
        // at a stop of the trace (now and over the preview) the rider brakes to a halt and
        // lets go of what the integral holds (it decays with the preview time): no throttle
        // against the brakes from an error stored before the stop
        let tp = self.params.preview_s;
        let (now, ahead) = self.targets(s.t, s.x, s.v);
        let stop = now.re() == 0.0 && ahead.re() == 0.0;
        let a = if stop {
            -s.v / tp
        } else {
            self.demand(s.t, s.x, s.v, s.z)
        };
        let force = a * s.mass_eq_kg + s.road_load_n;
        let error = now - s.v;
        let zero = S::cst(0.0);
        let (mut throttle, mut bf, mut br) = (zero, zero, zero);
        let mut saturated = 0.0;
        let at_most = |x: S, cap: S| if x.re() >= cap.re() { cap } else { x };
        let grip = self.params.grip_use;
        let (closed, full) = s.drive_n;
        // stopped at a stop of the trace, the rider holds the machine on the brakes against
        // what the closed throttle leaves of the road load (a climb's pull backwards), squeezed
        // HOLD_MARGIN times as hard (the brakes' regularised friction, §9, holds with a creep
        // that shrinks as their torque exceeds the load; proportional, so the braking is
        // continuous where the load and the closed throttle balance); the brakes resist turning
        // either way, so the force is asked for as braking, in full from 0 m/s down (rolling
        // back) and fading out linearly to HOLD_FADE_M_S (braking to the halt, where the climb
        // alone decelerates). Before, he coasted and rolled back down the climb.
        let fade_out = || {
            if s.v.re() <= 0.0 {
                S::cst(1.0)
            } else {
                (s.v * (1.0 / HOLD_FADE_M_S)).sub_from(1.0)
            }
        };
        let hold = if stop && force.re() > closed.re() && s.v.re() < HOLD_FADE_M_S {
            Some((force - closed) * (fade_out() * HOLD_MARGIN))
        } else {
            None
        };
        // away from a stop on a climb (a hill start), he keeps the rear brake on while the
        // clutch or the converter passes less than the climb's pull, squeezed as at the stop
        // and fading out with the speed the same way: released as the drive takes the machine
        // (continuous where the two balance). Before, he let go of the brakes as the trace
        // left the stop, and the machine rolled back until the clutch bit.
        let launch_hold = match s.coupling_n {
            Some(passed) if !stop && s.v.re() < HOLD_FADE_M_S && s.grade_n > passed.re() => {
                Some(passed.sub_from(s.grade_n) * (fade_out() * HOLD_MARGIN))
            }
            _ => None,
        };
        if force.re() > closed.re() && hold.is_none() {
            // the throttle sets the drive force between its closed- and its full-throttle
            // values; within the driven tire's grip: past the slip of `grip_use` of its peak
            // force the rider eases the throttle off, closed at the peak slip (he does not
            // spin the wheel)
            let u = (force - closed) / (full - closed);
            if u.re() >= 1.0 {
                throttle = S::cst(1.0);
                saturated = 1.0;
            } else {
                throttle = u;
            }
            let fade = s.traction_fade;
            if fade.re() >= 1.0 {
                throttle = zero;
                saturated = 1.0;
            } else if fade.re() > 0.0 {
                throttle *= fade.sub_from(1.0);
                saturated = 1.0;
            }
            if let Some(h) = launch_hold {
                // the rear brake (the right foot; the right hand works the throttle), within
                // the rear tire's grip
                let grip_r = s.grip_n.1 * grip;
                br = at_most(at_most(h, grip_r) / s.max_brake_n.1.max(1e-9), S::cst(1.0));
            }
        } else {
            // what the closed throttle does not brake already (engine braking, coast
            // regeneration); the machine's regeneration takes the rear brake's request first,
            // each wheel's braking within its tire's grip (the rider does not lock a wheel)
            let need = hold.unwrap_or(closed - force);
            let (fmax, rmax) = s.max_brake_n;
            // (the closed-throttle braking takes its share of the rear tire's grip first)
            let (grip_f, grip_r) = (s.grip_n.0 * grip, s.grip_n.1 * grip + closed);
            let grip_r = if grip_r.re() < 0.0 {
                S::cst(0.0)
            } else {
                grip_r
            };
            let regen = at_most(at_most(need, s.regen_rear_n), grip_r);
            let rest = need - regen;
            let share = self.params.front_brake_share;
            let front = rest * share;
            let rear = rest * (1.0 - share);
            if front.re() > grip_f.re() || (rear + regen).re() > grip_r.re() {
                saturated = -1.0;
            }
            let front = at_most(front, grip_f);
            let rear = at_most(rear, grip_r - regen);
            let mut f = front / fmax.max(1e-9);
            let mut r = (regen + rear) / rmax.max(1e-9);
            if f.re() >= 1.0 {
                f = S::cst(1.0);
                saturated = -1.0;
            }
            if r.re() >= 1.0 {
                r = S::cst(1.0);
                saturated = -1.0;
            }
            bf = f;
            br = r;
        }
        let windup = (saturated > 0.0 && error.re() > 0.0) || (saturated < 0.0 && error.re() < 0.0);
        let integral_rate = if stop {
            -s.z / tp
        } else if windup {
            zero
        } else {
            error
        };
        Commands {
            throttle: if stop { zero } else { throttle },
            brake_front: bf,
            brake_rear: br,
            integral_rate,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_trace_with_grades_takes_no_other_road() {
        let graded = SpeedTrace::from_csv(
            "hill",
            "time_s,speed_km_per_h,grade_percent\n0,0,2\n10,30,2\n",
        )
        .unwrap();
        let flat = SpeedTrace::from_csv("flat", "time_s,speed_km_per_h\n0,0\n10,30\n").unwrap();
        let given = "cycle `hill` has a grade_percent column and --route r.csv is a road: give the grades in one of them";
        assert_eq!(
            graded
                .road_conflict(Some("--route r.csv"), true, 3.0)
                .as_deref(),
            Some(given)
        );
        assert_eq!(
            graded.road_conflict(None, true, 3.0).as_deref(),
            Some("cycle `hill` has a grade_percent column and the scenario a [[route.segment]] list: give the grades in one of them")
        );
        assert_eq!(
            graded.road_conflict(None, false, 3.0).as_deref(),
            Some("body.grade_deg = 3: expected 0 with a cycle that has a grade_percent column (the column sets the grade)")
        );
        assert_eq!(graded.road_conflict(None, false, 0.0), None);
        // without grades anything goes
        assert_eq!(flat.road_conflict(Some("route="), true, 3.0), None);
    }

    #[test]
    fn the_guessed_interval_is_the_binary_searchs() {
        // an evenly spaced trace (the guess is right or one off by rounding), an uneven one
        // (the guess is often wrong), times before, on, between and past the points
        let even = SpeedTrace::builtin("wmtc-part1").unwrap();
        let uneven = SpeedTrace::from_csv(
            "uneven",
            "time_s,speed_km_per_h\n0,0\n0.1,5\n3,20\n3.1,21\n40,30\n41,0\n",
        )
        .unwrap();
        for trace in [&even, &uneven] {
            let (t0, t1) = (trace.times_s[0], trace.duration_s());
            let mut times: Vec<f64> = trace.times_s.clone();
            times.extend(trace.times_s.iter().map(|t| t.next_up()));
            times.extend(trace.times_s.iter().map(|t| t.next_down()));
            times.extend((0..=20_000).map(|i| t0 - 1.0 + (t1 - t0 + 2.0) * i as f64 / 20_000.0));
            for t in times {
                assert_eq!(
                    trace.interval(t),
                    trace.interval_by_search(t),
                    "{}: t = {t}",
                    trace.name
                );
            }
        }
    }
}
