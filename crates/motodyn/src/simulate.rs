//! Running a vehicle: integrate, sample the dense output on the fixed output grid, and
//! build the time series and the summary of docs/model.md §16.

use crate::chassis::body::LiftOff;
use crate::error::{Check, SimError};
use crate::solver::rosenbrock::Failure;
use crate::solver::{
    End, JacobianKind, Method, OdeSystem, Rosenbrock, SolverOptions, SolverStats, Step, MAX_STATES,
};
use crate::units::m_s_to_km_h;
use crate::vehicle::{Entry, Mode, Observables, Running, Transition, Vehicle};
use serde::Serialize;

/// Smallest and largest admissible relative tolerance.
pub const RTOL_RANGE: (f64, f64) = (1e-12, 1e-2);

/// How to run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunOptions {
    /// Simulated time, s.
    pub duration_s: f64,
    /// Output interval, s.
    pub output_interval_s: f64,
    /// Relative tolerance of the integrator.
    pub rtol: f64,
    /// Step budget of the integrator (accepted + rejected); the run fails when it is spent.
    pub max_steps: u64,
    /// How the solver forms the Jacobian: exact (automatic differentiation of the model,
    /// the default) or by finite differences.
    pub jacobian: JacobianKind,
    /// Which Rosenbrock method steps: RODAS4 (the default) or Rodas5P.
    pub method: Method,
}

impl Default for RunOptions {
    /// 20 s, 0.01 s output, rtol 1e-6.
    fn default() -> Self {
        Self {
            duration_s: 20.0,
            output_interval_s: 0.01,
            rtol: 1e-6,
            max_steps: 5_000_000,
            jacobian: JacobianKind::Exact,
            method: Method::Rodas4,
        }
    }
}

impl RunOptions {
    /// The integrator's options of a run: its tolerance, step budget, Jacobian and method
    /// (the rest as [`SolverOptions::default`]).
    pub fn solver_options(&self) -> SolverOptions {
        SolverOptions {
            rtol: self.rtol,
            max_steps: self.max_steps as usize,
            jacobian: self.jacobian,
            method: self.method,
            ..SolverOptions::default()
        }
    }

    /// Check ranges (keys under `prefix`).
    pub fn check(&self, prefix: &str) -> Check {
        let mut c = Check::new(prefix);
        c.within("duration_s", self.duration_s, 1e-6, 1e6);
        c.within("output_interval_s", self.output_interval_s, 1e-6, 1e6);
        if self.duration_s.is_finite()
            && self.output_interval_s.is_finite()
            && self.output_interval_s > 0.0
            && self.duration_s / self.output_interval_s > 1e8
        {
            c.fail_pair(
                ("duration_s", self.duration_s),
                ("output_interval_s", self.output_interval_s),
                "at most 1e8 output rows (duration_s / output_interval_s)",
            );
        }
        c.within("rtol", self.rtol, RTOL_RANGE.0, RTOL_RANGE.1);
        if !(1..=1_000_000_000).contains(&self.max_steps) {
            c.fail("max_steps", self.max_steps, "an integer in [1, 1e9]");
        }
        c
    }
}

/// One output row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time, s.
    pub t: f64,
    /// Everything observable.
    pub obs: Observables,
    /// Energy ledger, J, by [`Entry::slot`] (0 for an entry the vehicle does not have).
    pub energy: [f64; Entry::ALL.len()],
}

impl Sample {
    /// The ledger entry `e`, J.
    #[inline]
    pub fn energy(&self, e: Entry) -> f64 {
        self.energy[e.slot()]
    }
}

/// A lift-off episode.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LiftOffEvent {
    /// `front` (wheelie) or `rear` (stoppie).
    pub wheel: LiftOff,
    /// First output time with the wheel off the ground, s.
    pub start_s: f64,
    /// First output time with the wheel back on the ground, s (`None`: still up at the end).
    pub end_s: Option<f64>,
}

/// A slide: the lateral force a turn asks of a tire reached its grip (docs/model.md §8.6).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SlideEvent {
    /// `front` or `rear`: the tire that reached its grip.
    pub wheel: &'static str,
    /// When, s.
    pub time_s: f64,
    /// Where (the centre of gravity along the route), m.
    pub position_m: f64,
    /// Speed, km/h.
    pub speed_km_per_h: f64,
    /// Lateral acceleration v²/R, m/s².
    pub lateral_accel_m_per_s2: f64,
}

/// Energy accounting over the run (docs/model.md §16; the balance the tests check): the
/// source, the change of stored energy, every ledger entry by name (generated from
/// [`Entry::ALL`], so a new entry needs nothing here), and the residual. In JSON each entry is
/// `<name>_j` (0 for an entry the vehicle does not have; the flows `wheel_hub` and `traction`
/// are left out: they are not terms of the balance).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EnergyBalance {
    /// Energy delivered by the source (engine shaft work or battery chemical energy), J.
    pub source_j: f64,
    /// Change of kinetic (and magnetic) energy of the body and every inertia, J.
    pub stored_change_j: f64,
    /// Each entry's energy over the interval, J, by [`Entry::slot`].
    entries: [f64; Entry::ALL.len()],
    /// source − (stored change + all losses), J.
    pub residual_j: f64,
    /// |residual| / source.
    pub relative_residual: f64,
}

impl EnergyBalance {
    /// The energy of entry `e` over the interval, J (0 if the vehicle does not have it).
    #[inline]
    pub fn j(&self, e: Entry) -> f64 {
        self.entries[e.slot()]
    }

    /// The entries written in JSON and tables: every entry but the source (its own field) and
    /// the two flows that are not terms of the balance.
    pub fn reported() -> impl Iterator<Item = Entry> {
        Entry::ALL
            .into_iter()
            .filter(|e| !matches!(e, Entry::Source | Entry::WheelHub | Entry::Traction))
    }

    /// The balance from sample `first` to sample `last`: every ledger entry by name, the
    /// change of stored energy, and the residual `source − Δstored − Σ losses`.
    pub fn between(first: &Sample, last: &Sample) -> Self {
        let e = |x: Entry| last.energy(x) - first.energy(x);
        let stored = last.obs.stored_energy_j - first.obs.stored_energy_j;
        let losses: f64 = Entry::ALL
            .iter()
            .filter(|x| x.is_loss())
            .map(|&x| e(x))
            .sum();
        let source = e(Entry::Source);
        let residual = source - stored - losses;
        let mut entries = [0.0; Entry::ALL.len()];
        for x in Entry::ALL {
            entries[x.slot()] = e(x);
        }
        Self {
            source_j: source,
            stored_change_j: stored,
            entries,
            residual_j: residual,
            relative_residual: if source != 0.0 {
                (residual / source).abs()
            } else {
                residual.abs()
            },
        }
    }
}

impl Serialize for EnergyBalance {
    fn serialize<Ser: serde::Serializer>(&self, ser: Ser) -> Result<Ser::Ok, Ser::Error> {
        use serde::ser::SerializeMap;
        let mut m = ser.serialize_map(None)?;
        m.serialize_entry("source_j", &self.source_j)?;
        m.serialize_entry("stored_change_j", &self.stored_change_j)?;
        for e in Self::reported() {
            m.serialize_entry(&format!("{}_j", e.name()), &self.j(e))?;
        }
        m.serialize_entry("residual_j", &self.residual_j)?;
        m.serialize_entry("relative_residual", &self.relative_residual)?;
        m.end()
    }
}

/// The summary of a run (docs/model.md §16). Names are stable: scripts read them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Speed at the end of the run, km/h.
    pub final_speed_km_per_h: f64,
    /// Largest speed, km/h.
    pub max_speed_km_per_h: f64,
    /// First time the speed reaches 50 km/h, s.
    pub time_to_50_km_per_h_s: Option<f64>,
    /// First time the speed reaches 100 km/h, s.
    pub time_to_100_km_per_h_s: Option<f64>,
    /// Distance travelled, m.
    pub distance_m: f64,
    /// Front slip at the end.
    pub final_slip_front: f64,
    /// Rear slip at the end.
    pub final_slip_rear: f64,
    /// Front slip of largest magnitude.
    pub peak_slip_front: f64,
    /// Rear slip of largest magnitude.
    pub peak_slip_rear: f64,
    /// When the front peak occurs, s.
    pub peak_slip_front_time_s: f64,
    /// When the rear peak occurs, s.
    pub peak_slip_rear_time_s: f64,
    /// Time after which the front slip stays within 2 % of its final value, s; `None` (null
    /// in JSON) when it did not settle: the run is incomplete, or the slip was in its band
    /// only for the last 10 % of the run (too short to call it settled).
    pub slip_settle_time_front_s: Option<f64>,
    /// Same for the rear, s.
    pub slip_settle_time_rear_s: Option<f64>,
    /// Energy drawn from the source, J.
    pub energy_drawn_j: f64,
    /// Energy balance.
    pub energy: EnergyBalance,
    /// Lift-off episodes.
    pub lift_off: Vec<LiftOffEvent>,
    /// Where a tire's lateral force reached its grip in a turn and the run ended (`None`:
    /// no slide).
    pub slide: Option<SlideEvent>,
    /// Requested duration, s.
    pub duration_s: f64,
    /// Time actually simulated, s.
    pub simulated_s: f64,
    /// `false` if the solver gave up before the end.
    pub complete: bool,
    /// Solver work.
    pub solver: SolverStats,
}

/// The numeric summary fields, by their stable names (fit targets, sweep columns).
pub const SCALAR_FIELDS: [&str; 10] = [
    "final_speed_km_per_h",
    "max_speed_km_per_h",
    "time_to_50_km_per_h_s",
    "time_to_100_km_per_h_s",
    "distance_m",
    "final_slip_front",
    "final_slip_rear",
    "peak_slip_front",
    "peak_slip_rear",
    "energy_drawn_j",
];

impl Summary {
    /// A numeric field of [`SCALAR_FIELDS`] by name; `None` for an unknown name or a time
    /// never reached.
    pub fn scalar(&self, name: &str) -> Option<f64> {
        Some(match name {
            "final_speed_km_per_h" => self.final_speed_km_per_h,
            "max_speed_km_per_h" => self.max_speed_km_per_h,
            "time_to_50_km_per_h_s" => return self.time_to_50_km_per_h_s,
            "time_to_100_km_per_h_s" => return self.time_to_100_km_per_h_s,
            "distance_m" => self.distance_m,
            "final_slip_front" => self.final_slip_front,
            "final_slip_rear" => self.final_slip_rear,
            "peak_slip_front" => self.peak_slip_front,
            "peak_slip_rear" => self.peak_slip_rear,
            "energy_drawn_j" => self.energy_drawn_j,
            _ => return None,
        })
    }
}

/// The slip history the settle times need, in bounded memory: blocks of `stride` rows with
/// the range of each slip, the time after the block and its row count. While a run has at most
/// [`SettleHistory::CAP`] rows every block is one row and the settle time is exact; beyond,
/// neighbouring blocks merge pairwise (the stride doubles) and the settle time is the end of
/// the last block that leaves the band — late by less than a block, never early.
#[derive(Debug, Clone, Default)]
struct SettleHistory {
    /// Settle times located on the dense output (see [`SettleHistory::last_entry`]).
    located: [Option<f64>; 2],
    blocks: Vec<SlipBlock>,
    cur: Option<SlipBlock>,
    stride: usize,
    first_t: Option<f64>,
    last: [f64; 2],
    last_t: f64,
}

#[derive(Debug, Clone, Copy)]
struct SlipBlock {
    lo: [f64; 2],
    hi: [f64; 2],
    rows: usize,
    /// Time of the block's first row.
    t: f64,
    /// Time of the row after the block.
    t_next: f64,
}

impl SettleHistory {
    /// Most blocks kept (48 bytes each: 1.6 MB).
    const CAP: usize = 1 << 15;

    fn push(&mut self, t: f64, k: [f64; 2]) {
        if self.stride == 0 {
            self.stride = 1;
            self.first_t = Some(t);
        }
        self.last = k;
        self.last_t = t;
        match &mut self.cur {
            Some(b) if b.rows < self.stride => {
                for w in 0..2 {
                    b.lo[w] = b.lo[w].min(k[w]);
                    b.hi[w] = b.hi[w].max(k[w]);
                }
                b.rows += 1;
                return;
            }
            Some(b) => {
                b.t_next = t;
                self.blocks.push(*b);
                if self.blocks.len() >= Self::CAP {
                    // merge neighbours pairwise, in place (no second buffer)
                    let n = self.blocks.len();
                    for i in 0..n.div_ceil(2) {
                        let mut m = self.blocks[2 * i];
                        if let Some(o) = self.blocks.get(2 * i + 1).copied() {
                            for w in 0..2 {
                                m.lo[w] = m.lo[w].min(o.lo[w]);
                                m.hi[w] = m.hi[w].max(o.hi[w]);
                            }
                            m.rows += o.rows;
                            m.t_next = o.t_next;
                        }
                        self.blocks[i] = m;
                    }
                    self.blocks.truncate(n.div_ceil(2));
                    self.stride *= 2;
                }
            }
            None => {}
        }
        self.cur = Some(SlipBlock {
            lo: k,
            hi: k,
            rows: 1,
            t,
            t_next: f64::NAN,
        });
    }

    /// The final value and band of wheel `w`, and the interval `(t_out, t_in)` between the
    /// last point outside the band and the next point, inside it — where the slip enters the
    /// band for the last time — when it is known to one point (no block merged yet).
    fn last_entry(&self, w: usize) -> Option<(f64, f64, f64, f64)> {
        let fin = self.last[w];
        let band = (0.02 * fin.abs()).max(1e-9);
        let outside = |b: &SlipBlock| b.lo[w] < fin - band || b.hi[w] > fin + band;
        if self.stride != 1 || self.cur.as_ref().is_some_and(outside) {
            return None;
        }
        let b = self.blocks.iter().rev().find(|b| outside(b))?;
        Some((fin, band, b.t, b.t_next))
    }

    /// [`SettleHistory::settle_time`] when the run is complete and the slip then stays in its
    /// band for at least the last 10 % of the run; otherwise not settled.
    fn settled(&self, w: usize, complete: bool) -> Option<f64> {
        let first = self.first_t?;
        let t = self.located[w].unwrap_or_else(|| self.settle_time(w));
        (complete && t <= first + 0.9 * (self.last_t - first)).then_some(t)
    }

    /// The time the slip of wheel `w` (0 front, 1 rear) settles: after the last row outside
    /// 2 % of its final value (the first row's time if it never leaves the band).
    fn settle_time(&self, w: usize) -> f64 {
        let Some(first) = self.first_t else {
            return 0.0;
        };
        let fin = self.last[w];
        let band = (0.02 * fin.abs()).max(1e-9);
        let outside = |b: &SlipBlock| b.lo[w] < fin - band || b.hi[w] > fin + band;
        if self.cur.as_ref().is_some_and(outside) {
            // the last row itself is inside the band: the block's end is the last row's time
            return self.last_t;
        }
        self.blocks
            .iter()
            .rev()
            .find(|b| outside(b))
            .map_or(first, |b| b.t_next)
    }
}

/// Builds a [`Summary`] from the solution, never from the output rows: the points are the
/// solver's step ends (and the start), speed crossings are located on each step's dense
/// output, and a maximum of the speed or of a slip inside a step is found on the dense output
/// too. The summary is therefore the same whatever the output interval (docs/model.md §16).
#[derive(Debug, Default)]
struct SummaryBuilder {
    first: Option<Sample>,
    last: Option<Sample>,
    max_speed: f64,
    t50: Option<f64>,
    t100: Option<f64>,
    peak_f: (f64, f64),
    peak_r: (f64, f64),
    slips: SettleHistory,
    lift: Vec<LiftOffEvent>,
    lift_state: Option<LiftOff>,
}

/// Speed levels of the summary's crossing times, m/s.
const CROSSINGS: [f64; 2] = [50.0 / 3.6, 100.0 / 3.6];

/// Most steps kept for locating the settle times (1304 bytes each: 5.3 MB); a
/// longer run reports them to the resolution of its points.
const KEPT_STEPS: usize = 4096;
/// The room for kept steps at a run's start (333 kB).
const KEPT_AT_FIRST: usize = 256;

/// Golden-section iterations for a maximum inside a step (the interval shrinks by 0.618 per
/// iteration: 40 reach 4e-9 of the step).
const GOLDEN_ITERATIONS: usize = 40;

/// The three quantities whose maxima the summary reports: speed, |front slip|, |rear slip|.
#[inline]
fn tracked(o: &Observables) -> [f64; 3] {
    [o.vx_m_s, o.slip_front, o.slip_rear]
}

impl SummaryBuilder {
    /// A point of the solution, in time order.
    fn push(&mut self, s: &Sample) {
        let v = s.obs.vx_m_s;
        if self.first.is_none() {
            self.first = Some(*s);
            self.max_speed = v;
            self.peak_f = (s.obs.slip_front, s.t);
            self.peak_r = (s.obs.slip_rear, s.t);
        }
        self.max_speed = self.max_speed.max(v);
        if s.obs.slip_front.abs() > self.peak_f.0.abs() {
            self.peak_f = (s.obs.slip_front, s.t);
        }
        if s.obs.slip_rear.abs() > self.peak_r.0.abs() {
            self.peak_r = (s.obs.slip_rear, s.t);
        }
        self.slips.push(s.t, [s.obs.slip_front, s.obs.slip_rear]);
        self.last = Some(*s);
    }

    /// The lift-off state from `t` on (a mode change happens at a step's start: the step
    /// before it was cut at the event).
    fn lift_from(&mut self, t: f64, lift: LiftOff) {
        if self.lift_state != Some(lift) {
            if let Some(ev) = self.lift.last_mut() {
                if ev.end_s.is_none() {
                    ev.end_s = Some(t);
                }
            }
            if lift != LiftOff::None {
                self.lift.push(LiftOffEvent {
                    wheel: lift,
                    start_s: t,
                    end_s: None,
                });
            }
            self.lift_state = Some(lift);
        }
    }

    /// What the step `[t0, t1]` between the points `prev` and `end` holds inside: a speed
    /// maximum (the acceleration changes sign from + to −), a slip maximum above the peak so
    /// far (seen at the midpoint), and, when the slips move by more than a quarter of their
    /// settle band, the midpoint for the settle history. Each maximum is found by golden
    /// section on the dense output.
    fn inside(
        &mut self,
        prev: &Sample,
        end: &Sample,
        t0: f64,
        t1: f64,
        q: &mut impl FnMut(f64) -> [f64; 3],
    ) {
        if prev.obs.accel_m_s2 > 0.0 && end.obs.accel_m_s2 < 0.0 {
            let (_, v) = golden_max(t0, t1, |t| {
                let v = q(t)[0];
                (v, v)
            });
            self.max_speed = self.max_speed.max(v);
        }
        let (ka, kb) = (tracked(&prev.obs), tracked(&end.obs));
        let peaks = [self.peak_f.0.abs(), self.peak_r.0.abs()];
        let near_peak = (1..3).any(|j| ka[j].abs().max(kb[j].abs()) >= 0.5 * peaks[j - 1]);
        let dk = (kb[1] - ka[1]).abs().max((kb[2] - ka[2]).abs());
        let band = (0.02 * kb[1].abs().min(kb[2].abs())).max(1e-9);
        if !near_peak && dk <= 0.25 * band {
            return;
        }
        let tm = 0.5 * (t0 + t1);
        let mid = q(tm);
        self.slips.push(tm, [mid[1], mid[2]]);
        for j in 1..3 {
            let m = mid[j].abs();
            if m > peaks[j - 1] && m > ka[j].abs().max(kb[j].abs()) {
                let (t, k) = golden_max(t0, t1, |t| {
                    let k = q(t)[j];
                    (k.abs(), k)
                });
                let peak = if j == 1 {
                    &mut self.peak_f
                } else {
                    &mut self.peak_r
                };
                if k.abs() > peak.0.abs() {
                    *peak = (k, t);
                }
            }
        }
    }

    /// One accepted step, ending in `end`: its crossings located on the dense output `y(t)`
    /// (`vx` is the speed's state index), a maximum inside it found by golden section on
    /// `q(t)` (the tracked quantities at `t`), then its end point pushed.
    fn step(
        &mut self,
        step: &Step,
        vx: usize,
        end: &Sample,
        mut q: impl FnMut(f64) -> [f64; 3],
        mut y: impl FnMut(f64) -> f64,
    ) {
        // the end is the step's, or an earlier row where the sink stopped the run
        let (t0, t1) = (step.t0, end.t);
        let (v0, v1) = (step.start_state()[vx], end.obs.vx_m_s);
        for (slot, level) in [&mut self.t50, &mut self.t100].into_iter().zip(CROSSINGS) {
            if slot.is_none() && v0 < level && v1 >= level {
                // bisection on the cubic dense output: the first time it reaches the level
                let (mut a, mut b) = (t0, t1);
                for _ in 0..60 {
                    let m = 0.5 * (a + b);
                    if m <= a || m >= b {
                        break;
                    }
                    if y(m) >= level {
                        b = m;
                    } else {
                        a = m;
                    }
                }
                *slot = Some(b);
            }
        }
        if let Some(prev) = self.last {
            if t1 > t0 {
                self.inside(&prev, end, t0, t1, &mut q);
            }
        }
        self.push(end);
    }

    fn finish(self, duration_s: f64, complete: bool, solver: SolverStats) -> Summary {
        let first = self.first.unwrap_or(Sample {
            t: 0.0,
            obs: Observables::default(),
            energy: [0.0; Entry::ALL.len()],
        });
        let last = self.last.unwrap_or(first);
        let energy = EnergyBalance::between(&first, &last);
        let e0 = last.energy(Entry::Source);
        Summary {
            final_speed_km_per_h: m_s_to_km_h(last.obs.vx_m_s),
            max_speed_km_per_h: m_s_to_km_h(self.max_speed),
            time_to_50_km_per_h_s: self.t50,
            time_to_100_km_per_h_s: self.t100,
            distance_m: last.obs.x_m - first.obs.x_m,
            final_slip_front: last.obs.slip_front,
            final_slip_rear: last.obs.slip_rear,
            peak_slip_front: self.peak_f.0,
            peak_slip_rear: self.peak_r.0,
            peak_slip_front_time_s: self.peak_f.1,
            peak_slip_rear_time_s: self.peak_r.1,
            slip_settle_time_front_s: self.slips.settled(0, complete),
            slip_settle_time_rear_s: self.slips.settled(1, complete),
            energy_drawn_j: e0,
            energy,
            lift_off: self.lift,
            slide: None,
            duration_s,
            simulated_s: last.t,
            complete,
            solver,
        }
    }
}

/// The maximum of `f` on `[a, b]` by golden section (f unimodal there): the time and the
/// value `f` reports with it (`f` returns the quantity maximised and the value to keep).
fn golden_max(mut a: f64, mut b: f64, mut f: impl FnMut(f64) -> (f64, f64)) -> (f64, f64) {
    const R: f64 = 0.618_033_988_749_894_9;
    let mut c = b - R * (b - a);
    let mut d = a + R * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..GOLDEN_ITERATIONS {
        if fc.0 >= fd.0 {
            b = d;
            d = c;
            fd = fc;
            c = b - R * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + R * (b - a);
            fd = f(d);
        }
    }
    if fc.0 >= fd.0 {
        (c, fc.1)
    } else {
        (d, fd.1)
    }
}

/// A finished run held in memory.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// One row per output step.
    pub samples: Vec<Sample>,
    /// Summary.
    pub summary: Summary,
}

/// A run the solver could not finish: the error, and what was computed until then.
#[derive(Debug, Clone)]
pub struct RunFailure {
    /// Why it stopped.
    pub error: SimError,
    /// Rows computed so far.
    pub samples: Vec<Sample>,
    /// Summary of the rows so far (`complete = false`).
    pub summary: Summary,
}

/// The row of `vehicle` at `(t, y)` in `mode`.
pub fn sample(vehicle: &Vehicle, t: f64, y: &[f64], mode: &Mode) -> Sample {
    Sample {
        t,
        obs: vehicle.evaluate(t, y, mode, None),
        energy: energies(vehicle, y),
    }
}

/// The row at `(t, y)` whose observables `obs` were computed there. (Not the body of
/// [`sample`]: routed through it, every row's observables were copied twice by `memcpy`,
/// +3.9 % on a run with its rows, docs/performance.md.)
fn sample_of(vehicle: &Vehicle, t: f64, y: &[f64], obs: &Observables) -> Sample {
    Sample {
        t,
        obs: *obs,
        energy: energies(vehicle, y),
    }
}

/// The energy ledger's entries in state `y`, by slot.
#[inline]
fn energies(vehicle: &Vehicle, y: &[f64]) -> [f64; Entry::ALL.len()] {
    vehicle.ledger().energies(y)
}

/// The vehicle in one mode as the solver sees it ([`Running`]), keeping the observables of
/// its last evaluation with events: the solver evaluates the end of every accepted step that
/// way (the next step's `f0` and the events, and with them the next step's Jacobian in dual
/// numbers when the integration goes on: `jacobian_events`, whose observables are the real
/// evaluation's to the bit, `tests/jacobian.rs`), so a caller that needs the step's end row
/// reads it there instead of evaluating the same point again (docs/performance.md, "The
/// step's end evaluated once"). Kept in place (no copy of the 368-byte observables per step).
struct Observed<'a> {
    running: Running<'a>,
    last: std::cell::RefCell<LastEvaluation>,
}

/// Where the last evaluation with events was, and what it observed.
struct LastEvaluation {
    t: f64,
    y: [f64; MAX_STATES],
    obs: Observables,
}

impl Observed<'_> {
    fn new(running: Running<'_>) -> Observed<'_> {
        Observed {
            running,
            last: std::cell::RefCell::new(LastEvaluation {
                t: f64::NAN,
                y: [0.0; MAX_STATES],
                obs: Observables::default(),
            }),
        }
    }

    /// Keep `obs`, evaluated at `(t, y)`, as the last evaluation with events.
    #[inline]
    fn remember(&self, t: f64, y: &[f64], obs: Observables) {
        let mut last = self.last.borrow_mut();
        last.obs = obs;
        last.t = t;
        last.y[..y.len()].copy_from_slice(y);
    }

    /// The observables at the end of `step` if the last evaluation with events was there
    /// (same time and state to the bit: not for a step cut at an event, whose end is the
    /// dense output's). Without what only the outputs show (the lean, the friction use:
    /// [`Vehicle::complete_outputs`]), which an evaluation for the solver leaves 0.
    fn at_end<'l>(last: &'l LastEvaluation, step: &Step) -> Option<&'l Observables> {
        let end = step.end_state();
        (last.t == step.t1() && last.y[..end.len()] == *end).then_some(&last.obs)
    }
}

impl OdeSystem for Observed<'_> {
    fn dyn_dim(&self) -> usize {
        self.running.dyn_dim()
    }

    fn dim(&self) -> usize {
        self.running.dim()
    }

    #[inline]
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        self.running.rhs(t, y, dy);
    }

    fn jacobian(
        &self,
        t: f64,
        y: &[f64],
        f: &mut [f64],
        jac: &mut [[f64; MAX_STATES]; crate::solver::MAX_DYN],
    ) -> bool {
        self.running.jacobian(t, y, f, jac)
    }

    fn jacobian_events(
        &self,
        t: f64,
        y: &[f64],
        f: &mut [f64],
        jac: &mut [[f64; MAX_STATES]; crate::solver::MAX_DYN],
        g: &mut [f64],
    ) -> bool {
        let r = &self.running;
        self.remember(
            t,
            y,
            r.vehicle.jacobian_events(t, y, &r.mode, f, jac, Some(g)),
        );
        true
    }

    fn autonomous(&self) -> bool {
        self.running.autonomous()
    }

    fn scale(&self, i: usize) -> f64 {
        self.running.scale(i)
    }

    fn event_count(&self) -> usize {
        self.running.event_count()
    }

    fn events(&self, t: f64, y: &[f64], g: &mut [f64]) {
        self.running.events(t, y, g);
    }

    fn event(&self, index: usize, t: f64, y: &[f64]) -> f64 {
        self.running.event(index, t, y)
    }

    #[inline]
    fn rhs_events(&self, t: f64, y: &[f64], dy: &mut [f64], g: &mut [f64]) {
        let r = &self.running;
        self.remember(
            t,
            y,
            r.vehicle
                .evaluate_with_events(t, y, &r.mode, Some(dy), Some(g)),
        );
    }
}

/// Where a drive ended.
#[derive(Debug, Clone, Copy)]
pub struct DriveEnd {
    /// Work done over every phase.
    pub stats: SolverStats,
    /// Time reached, s.
    pub t: f64,
    /// State there.
    pub y: [f64; MAX_STATES],
    /// Mode there.
    pub mode: Mode,
    /// Whether a terminal event (the rider's stop speed, a slide) ended it before `t_end`.
    pub terminated: bool,
    /// The event that ended it (an index of [`crate::vehicle::event`]), if one did.
    pub ending_event: Option<usize>,
    /// The step size the solver would take next, s (the initial step of a continuation).
    pub next_step_s: f64,
}

/// Integrate `vehicle` from `(t0, y0)` to `t_end` through every rider phase and every
/// event: the solver stops at each event (located on its dense output), the vehicle's
/// mode changes, and the integration restarts there — no step crosses a discontinuity.
/// `on_step` sees each accepted (possibly cut) step with the mode it was taken in; return
/// `false` to stop.
pub fn drive(
    vehicle: &Vehicle,
    t0: f64,
    y0: &[f64],
    t_end: f64,
    options: SolverOptions,
    on_step: impl FnMut(&Step, &Mode) -> bool,
) -> Result<DriveEnd, Box<Failure>> {
    let mode = vehicle.initial_mode(t0, y0);
    drive_from(vehicle, t0, y0, mode, t_end, options, on_step)
}

/// [`drive`] from a mode already reached (a co-simulation's next communication step, which
/// goes on in the gear, the phase and the lift-off of the previous one).
pub fn drive_from(
    vehicle: &Vehicle,
    t0: f64,
    y0: &[f64],
    mode0: Mode,
    t_end: f64,
    options: SolverOptions,
    mut on_step: impl FnMut(&Step, &Mode) -> bool,
) -> Result<DriveEnd, Box<Failure>> {
    drive_observed(vehicle, t0, y0, mode0, t_end, options, |s, m, _| {
        on_step(s, m)
    })
}

/// [`drive_from`] whose `on_step` also receives the observables at the step's end when the
/// solver computed them there (every step not cut at an event): the values
/// [`Vehicle::evaluate`] gives at that point, to the bit, but for what only the outputs show
/// ([`Vehicle::complete_outputs`] adds it).
fn drive_observed(
    vehicle: &Vehicle,
    t0: f64,
    y0: &[f64],
    mode0: Mode,
    t_end: f64,
    options: SolverOptions,
    mut on_step: impl FnMut(&Step, &Mode, Option<&Observables>) -> bool,
) -> Result<DriveEnd, Box<Failure>> {
    let n = vehicle.idx.dim;
    let mut y = [0.0; MAX_STATES];
    y[..n].copy_from_slice(y0);
    let mut mode = mode0;
    let mut t = t0;
    let mut stats = SolverStats::default();
    let mut h = options.initial_step_s;
    let mut stalled = 0usize;
    // a start, or a new mode (the centre of gravity entering a curve), already past the grip
    // of a turn is a slide at once: its event function would never cross zero
    let slides_now = |t: f64, y: &[f64], mode: &Mode| {
        let mut g = [0.0; crate::solver::MAX_EVENTS];
        vehicle.events(t, y, mode, &mut g);
        g[crate::vehicle::event::SLIDE] > 0.0
    };
    if slides_now(t0, &y[..n], &mode) {
        return Ok(DriveEnd {
            stats,
            t: t0,
            y,
            mode,
            terminated: true,
            ending_event: Some(crate::vehicle::event::SLIDE),
            next_step_s: h,
        });
    }
    loop {
        let trigger = vehicle
            .next_time_trigger(&mode)
            .map_or(t_end, |tp| tp.min(t_end));
        // a kink of the commands that changes no mode (a point of the followed trace): the
        // integration stops there and goes on in the same mode, so no step straddles it
        let kink = vehicle.next_command_kink(&mode, t).filter(|&k| k < trigger);
        let t_stop = kink.unwrap_or(trigger);
        let spent = stats.steps + stats.rejected_steps;
        let solver = Rosenbrock::new(SolverOptions {
            initial_step_s: h.max(1e-9).min(options.max_step_s),
            max_steps: options.max_steps.saturating_sub(spent).max(1),
            ..options
        });
        let sys = Observed::new(Running { vehicle, mode });
        let out = match solver.integrate(&sys, t, &y[..n], t_stop, |s| {
            let last = sys.last.borrow();
            on_step(s, &mode, Observed::at_end(&last, s))
        }) {
            Ok(o) => o,
            Err(mut f) => {
                f.stats += stats;
                if let crate::error::SimError::TooManySteps { max_steps, .. } = &mut f.error {
                    *max_steps = options.max_steps;
                }
                return Err(Box::new(f));
            }
        };
        stats += out.stats;
        // the step budget is for the whole drive: a run that ends every integration at an
        // event (a chattering switch) must not restart for ever with one step each
        if out.t < t_end && stats.steps + stats.rejected_steps >= options.max_steps {
            return Err(Box::new(Failure {
                error: crate::error::SimError::TooManySteps {
                    time_s: out.t,
                    max_steps: options.max_steps,
                },
                stats,
            }));
        }
        stalled = if out.t > t { 0 } else { stalled + 1 };
        t = out.t;
        y[..n].copy_from_slice(out.y());
        h = out.last_step_s;
        if stalled > 100 {
            return Err(Box::new(Failure {
                error: crate::error::SimError::EventLoop {
                    time_s: t,
                    count: stalled,
                },
                stats,
            }));
        }
        let end = |stats, y, mode, ending_event: Option<usize>| DriveEnd {
            stats,
            t,
            y,
            mode,
            terminated: ending_event.is_some(),
            ending_event,
            next_step_s: h,
        };
        match out.end {
            End::Stopped => return Ok(end(stats, y, mode, None)),
            End::Reached => {
                if t_stop >= t_end {
                    return Ok(end(stats, y, mode, None));
                }
                if kink.is_some() {
                    continue;
                }
                stats.events += 1;
                mode = vehicle.at_time_trigger(mode, t, &mut y[..n]);
            }
            End::Event { index } => {
                stats.events += 1;
                match vehicle.transition(mode, index, t, &mut y[..n]) {
                    Transition::Continue(m) => mode = m,
                    Transition::Terminate => return Ok(end(stats, y, mode, Some(index))),
                }
            }
        }
        if slides_now(t, &y[..n], &mode) {
            return Ok(end(stats, y, mode, Some(crate::vehicle::event::SLIDE)));
        }
    }
}

/// The accuracy measure of docs/performance.md (issue 12): the largest speed error of `speeds`
/// against `reference` at the same output times, relative to the reference speed with a
/// floor of 1 % of the reference's top speed (a run from rest would otherwise divide by a
/// speed near zero). Both are speeds in m/s at paired times, of equal length.
pub fn worst_speed_error(speeds: &[f64], reference: &[f64]) -> f64 {
    assert_eq!(
        speeds.len(),
        reference.len(),
        "speeds at paired output times"
    );
    let top = reference.iter().fold(0.0, |m: f64, v| m.max(v.abs()));
    speeds
        .iter()
        .zip(reference)
        .map(|(a, b)| (a - b).abs() / b.abs().max(0.01 * top))
        .fold(0.0, f64::max)
}

/// Output time `k·dt`, snapped to the nanosecond grid when it is within rounding of it, so
/// that 3 × 0.3 s is written as 0.9 s and not 0.8999999999999999 s.
#[inline]
fn grid_time(k: u64, dt: f64) -> f64 {
    let t = k as f64 * dt;
    let snapped = (t * 1e9).round() / 1e9;
    if (snapped - t).abs() <= 4.0 * f64::EPSILON * t {
        snapped
    } else {
        t
    }
}

/// Run `vehicle` and stream every output row to `sink`; returns the summary.
/// On failure the rows already streamed stay valid and the summary says `complete = false`.
pub fn simulate_streaming<F: FnMut(&Sample)>(
    vehicle: &Vehicle,
    opts: &RunOptions,
    mut sink: F,
) -> Result<Summary, Box<(SimError, Summary)>> {
    simulate_streaming_until(vehicle, opts, |s| {
        sink(s);
        true
    })
}

/// The summary of a run without its output rows: the summary comes from the solver's steps,
/// not from the rows (docs/model.md §16), so it is [`simulate_streaming`]'s to the bit, and the
/// rows between the first and the last are not computed (in a 20 s run at 0.01 s, 2001 rows of
/// every observable were a third of the time; docs/performance.md). What a sweep without
/// per-case time series needs.
pub fn summarize(
    vehicle: &Vehicle,
    opts: &RunOptions,
) -> Result<Summary, Box<(SimError, Summary)>> {
    let only_the_ends = RunOptions {
        output_interval_s: opts.duration_s,
        ..*opts
    };
    simulate_streaming(vehicle, &only_the_ends, |_| {})
}

/// [`simulate_streaming`] whose sink may stop the run by returning `false` (e.g. at the first
/// write error): the integration ends at that row and the summary says `complete = false`.
pub fn simulate_streaming_until<F: FnMut(&Sample) -> bool>(
    vehicle: &Vehicle,
    opts: &RunOptions,
    mut sink: F,
) -> Result<Summary, Box<(SimError, Summary)>> {
    let y0 = vehicle.initial_state();
    // rows at k·interval, and one at the end if the duration is not a whole number of
    // intervals (1 s at 0.3 s: 0, 0.3, 0.6, 0.9, 1.0)
    let n_out = (opts.duration_s / opts.output_interval_s - 1e-9)
        .ceil()
        .max(1.0) as u64;
    let dt = opts.output_interval_s;
    let mut builder = SummaryBuilder::default();
    let mode0 = vehicle.initial_mode(0.0, &y0);
    let first = sample(vehicle, 0.0, &y0, &mode0);
    builder.push(&first);
    let mut go_on = sink(&first);
    let mut k: u64 = 1;
    let mut buf = [0.0; MAX_STATES];
    let n = vehicle.idx.dim;
    let options = opts.solver_options();
    builder.lift_from(0.0, first.obs.lift_off);
    let mut last_row_t = Some(0.0);
    // the steps, for locating the settle times afterwards (bounded); room for a paper run's
    // 242 from the start (grown from empty, its nine moves were 1.5 % of the run's
    // instructions, docs/performance.md)
    let mut kept: Vec<Step> = Vec::with_capacity(KEPT_AT_FIRST);
    let vx = vehicle.idx.vx;
    let res = drive_observed(
        vehicle,
        0.0,
        &y0,
        mode0,
        opts.duration_s,
        options,
        |step, mode, at_end| {
            let t1 = step.t1();
            builder.lift_from(step.t0, mode.lift);
            let mut last_row = None;
            while go_on && k <= n_out {
                let tk = if k == n_out {
                    opts.duration_s
                } else {
                    grid_time(k, dt)
                };
                if tk > t1 + 1e-12 * t1.max(1.0) {
                    break;
                }
                if k == n_out || (tk - t1).abs() <= 1e-12 * t1.max(1.0) {
                    buf[..n].copy_from_slice(step.end_state());
                } else {
                    step.interpolate(tk, &mut buf[..n]);
                }
                let s = sample(vehicle, tk, &buf[..n], mode);
                go_on = sink(&s);
                last_row = Some(s);
                last_row_t = Some(tk);
                k += 1;
            }
            // the summary's point: the step's end (read from the solver's evaluation there, when
            // it made one: the summary reads no output-only observable, and a failure completes
            // them before writing this point as the last row), or the last row when the sink
            // stopped the run inside this step (the summary then covers exactly the rows written)
            let end = match last_row {
                Some(r) if !go_on => r,
                _ => match at_end {
                    Some(obs) => sample_of(vehicle, t1, step.end_state(), obs),
                    None => sample(vehicle, t1, step.end_state(), mode),
                },
            };
            let mut q_buf = [0.0; MAX_STATES];
            let mut y_buf = [0.0; MAX_STATES];
            builder.step(
                step,
                vx,
                &end,
                |t| {
                    // speed and slips are state functions: no evaluation of the vehicle
                    step.interpolate(t, &mut q_buf[..n]);
                    let (kf, kr) = vehicle.slips(&q_buf[..n]);
                    [q_buf[vx], kf, kr]
                },
                |t| {
                    step.interpolate(t, &mut y_buf[..n]);
                    y_buf[vx]
                },
            );
            if kept.len() < KEPT_STEPS {
                kept.push(*step);
            }
            go_on
        },
    );
    // each settle time located on the dense output of the step where the slip last enters
    // its band (bisection on |κ(t) − κ_final| − band)
    for w in 0..2 {
        let Some((fin, band, ta, tb)) = builder.slips.last_entry(w) else {
            continue;
        };
        let Some(step) = kept
            .iter()
            .find(|s| s.t0 <= ta && tb <= s.t1() + 1e-12 * tb.abs().max(1.0))
        else {
            continue;
        };
        let mut outside = |t: f64| {
            step.interpolate(t, &mut buf[..n]);
            let (kf, kr) = vehicle.slips(&buf[..n]);
            let k = if w == 0 { kf } else { kr };
            (k - fin).abs() > band
        };
        let (mut a, mut b) = (ta, tb);
        for _ in 0..60 {
            let m = 0.5 * (a + b);
            if m <= a || m >= b {
                break;
            }
            if outside(m) {
                a = m;
            } else {
                b = m;
            }
        }
        builder.slips.located[w] = Some(b);
    }
    let t_last = builder.last.map_or(0.0, |s| s.t);
    match res {
        Ok(end) => {
            let mut summary = builder.finish(opts.duration_s, go_on, end.stats);
            if end.ending_event == Some(crate::vehicle::event::SLIDE) {
                let o = vehicle.evaluate(end.t, &end.y[..n], &end.mode, None);
                summary.slide = Some(SlideEvent {
                    wheel: if o.lateral_use_front >= o.lateral_use_rear {
                        "front"
                    } else {
                        "rear"
                    },
                    time_s: end.t,
                    position_m: o.x_m,
                    speed_km_per_h: m_s_to_km_h(o.vx_m_s),
                    lateral_accel_m_per_s2: o.lateral_accel_m_s2,
                });
            }
            let e = &summary.energy;
            let bad = [
                ("source", e.source_j),
                ("stored-energy change", e.stored_change_j),
                ("balance residual", e.residual_j),
            ]
            .into_iter()
            .find(|(_, v)| !v.is_finite());
            match bad {
                None => Ok(summary),
                Some((what, v)) => {
                    let mut s = summary;
                    s.complete = false;
                    Err(Box::new((
                        SimError::LedgerNotFinite {
                            time_s: t_last,
                            what: format!("{what} = {v}"),
                        },
                        s,
                    )))
                }
            }
        }
        Err(f) => {
            // the last state the solver reached closes the rows, so that they end where the
            // summary does (`simulated_s`)
            if let Some(mut end) = builder.last {
                if go_on && last_row_t.is_some_and(|t| end.t > t) {
                    vehicle.complete_outputs(&mut end.obs);
                    sink(&end);
                }
            }
            Err(Box::new((
                f.error,
                builder.finish(opts.duration_s, false, f.stats),
            )))
        }
    }
}

/// Run `vehicle` and keep every row in memory.
pub fn simulate(vehicle: &Vehicle, opts: &RunOptions) -> Result<RunResult, Box<RunFailure>> {
    simulate_until(vehicle, opts, || true)
}

/// [`simulate`] that `go_on` may stop (asked at every row; `false` ends the run there, as
/// Python's Ctrl-C does): the rows so far are kept and the summary says `complete = false`.
pub fn simulate_until(
    vehicle: &Vehicle,
    opts: &RunOptions,
    mut go_on: impl FnMut() -> bool,
) -> Result<RunResult, Box<RunFailure>> {
    // grown as rows come (a capacity from the duration alone could ask for more memory than
    // the machine has before the first step)
    let rows = (opts.duration_s / opts.output_interval_s) as usize + 2;
    let mut samples = Vec::with_capacity(rows.min(1 << 16));
    match simulate_streaming_until(vehicle, opts, |s| {
        samples.push(*s);
        go_on()
    }) {
        Ok(summary) => Ok(RunResult { samples, summary }),
        Err(b) => {
            let (error, summary) = *b;
            Err(Box::new(RunFailure {
                error,
                samples,
                summary,
            }))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::SettleHistory;

    /// The step's end read from the solver's own evaluation is `Vehicle::evaluate` there, to
    /// the bit, once the output-only observables are completed; a step cut at an event (its
    /// end the dense output's) gets none; `Vehicle::slips` are the evaluation's slips.
    /// Paper-ICEM (converter pieces, window events) and naked-650 (shifts, clutch) on dry and
    /// wet, and paper-ICEM with relaxation (the force's slip a state of its own). Most of
    /// the solver's evaluations there are the next step's Jacobian in dual numbers.
    #[test]
    fn the_steps_end_read_from_the_solver_is_the_evaluation_there() {
        for (name, surface, relaxation_m) in [
            ("paper-icem", "dry", 0.0),
            ("paper-icem", "wet", 0.0),
            ("naked-650", "dry", 0.0),
            ("naked-650", "wet", 0.0),
            ("paper-icem", "dry", 0.2),
        ] {
            let mut p = crate::presets::preset(name, surface).unwrap();
            p.tire.relaxation_length_m = relaxation_m;
            let v = crate::vehicle::Vehicle::new(&p).unwrap();
            let y0 = v.initial_state();
            let mode0 = v.initial_mode(0.0, &y0);
            let (mut read, mut none) = (0, 0);
            let end = super::drive_observed(
                &v,
                0.0,
                &y0,
                mode0,
                20.0,
                crate::solver::SolverOptions::default(),
                |step, mode, at_end| {
                    let here = v.evaluate(step.t1(), step.end_state(), mode, None);
                    // the slips the summary reads inside a step, without an evaluation
                    let (kf, kr) = v.slips(step.end_state());
                    assert_eq!(
                        (kf, kr),
                        (here.slip_front, here.slip_rear),
                        "{name} {surface}"
                    );
                    match at_end {
                        Some(obs) => {
                            // the solver's evaluation leaves the output-only values 0 (the
                            // friction use is not 0 on a driven tire); completed, it is all
                            let mut obs = *obs;
                            assert_eq!(obs.friction_use_rear, 0.0, "{name} {surface}");
                            assert!(here.friction_use_rear > 0.0, "{name} {surface}");
                            v.complete_outputs(&mut obs);
                            assert_eq!(obs, here, "{name} {surface} at {} s", step.t1());
                            read += 1;
                        }
                        None => none += 1,
                    }
                    true
                },
            )
            .unwrap();
            // only a step cut at an event (an integration's last) is evaluated again
            let events = end.stats.events;
            assert!(events > 0, "{name} {surface}: no event to cut a step");
            assert!(
                none <= events,
                "{name} {surface}: {none} steps without, {events} events"
            );
            assert_eq!(read + none, end.stats.steps, "{name} {surface}");
        }
    }

    /// The definition: the time after the last row (but the final one) outside 2 % of the
    /// final value; the first row's time if none is.
    fn naive(rows: &[(f64, f64)]) -> f64 {
        let fin = rows.last().unwrap().1;
        let band = (0.02 * fin.abs()).max(1e-9);
        let mut settle = rows[0].0;
        for w in rows.windows(2) {
            if (w[0].1 - fin).abs() > band {
                settle = w[1].0;
            }
        }
        settle
    }

    fn slip(t: f64) -> f64 {
        // decays through the band and wiggles inside it afterwards
        0.05 + 2.0 * (-t).exp() * (3.0 * t).cos() + 1e-4 * (50.0 * t).sin()
    }

    #[test]
    fn settle_time_is_exact_for_short_runs_and_bounded_for_long_ones() {
        // short: every row is its own block, the answer is the definition's
        let rows: Vec<(f64, f64)> = (0..2001)
            .map(|i| (i as f64 * 0.01, slip(i as f64 * 0.01)))
            .collect();
        let mut h = SettleHistory::default();
        for &(t, k) in &rows {
            h.push(t, [k, -k]);
        }
        assert_eq!(h.settle_time(0), naive(&rows));
        let neg: Vec<(f64, f64)> = rows.iter().map(|&(t, k)| (t, -k)).collect();
        assert_eq!(h.settle_time(1), naive(&neg));
        // long: 10 × CAP rows; memory stays within CAP blocks and the answer is late by less
        // than one block (10 × CAP rows → blocks of at most 16 rows), never early
        let n = 10 * SettleHistory::CAP;
        let dt = 20.0 / n as f64;
        let rows: Vec<(f64, f64)> = (0..n)
            .map(|i| (i as f64 * dt, slip(i as f64 * dt)))
            .collect();
        let mut h = SettleHistory::default();
        for &(t, k) in &rows {
            h.push(t, [k, k]);
        }
        assert!(
            h.blocks.len() <= SettleHistory::CAP,
            "{} blocks",
            h.blocks.len()
        );
        let exact = naive(&rows);
        let got = h.settle_time(0);
        assert!(got >= exact && got - exact <= 16.0 * dt, "{got} vs {exact}");
    }
}
