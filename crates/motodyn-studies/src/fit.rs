//! Calibration: fit chosen scenario parameters to targets by least squares with a
//! derivative-free Nelder–Mead search (argmin), with bounds per parameter.
//!
//! Bounds are enforced by the transform `x = lo + (hi − lo)·(1 + sin z)/2`, so the simplex
//! moves freely in `z` and every candidate is admissible.

use argmin::core::{CostFunction, Error as ArgminError, Executor, State};
use argmin::solver::neldermead::NelderMead;
use motodyn::error::{ParamError, ParamErrors};
use motodyn::scenario::{self, Scenario};
use motodyn::simulate::{simulate_streaming_until, SCALAR_FIELDS};
use motodyn::units::m_s_to_km_h;
use std::cell::Cell;
use std::sync::atomic::{AtomicBool, Ordering};

/// A parameter to fit: a numeric scenario key and its bounds.
#[derive(Debug, Clone, PartialEq)]
pub struct FitParam {
    /// Dotted scenario key, e.g. `motor.motor_constant_v_s_per_rad`.
    pub key: String,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// Starting value (midpoint if `None`).
    pub start: Option<f64>,
}

impl FitParam {
    /// Parse `KEY=LO:HI` or `KEY=LO:HI:START`.
    pub fn parse(text: &str) -> Result<Self, ParamError> {
        let bad = || {
            ParamError::new(
                "--param",
                text,
                "KEY=LO:HI or KEY=LO:HI:START with numbers, e.g. body.mass_kg=60:200",
            )
        };
        let (key, rest) = text.split_once('=').ok_or_else(bad)?;
        let nums: Vec<f64> = rest
            .split(':')
            .map(|s| s.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| bad())?;
        let (lo, hi, start) = match nums.as_slice() {
            [lo, hi] => (*lo, *hi, None),
            [lo, hi, s] => (*lo, *hi, Some(*s)),
            _ => return Err(bad()),
        };
        Ok(Self {
            key: key.trim().to_string(),
            lo,
            hi,
            start,
        })
    }

    fn value(&self, z: f64) -> f64 {
        self.lo + (self.hi - self.lo) * 0.5 * (1.0 + z.sin())
    }

    fn z_of(&self, x: f64) -> f64 {
        (2.0 * (x - self.lo) / (self.hi - self.lo) - 1.0)
            .clamp(-1.0, 1.0)
            .asin()
    }
}

/// What the fitted model must match.
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    /// A numeric field of the run summary (e.g. `final_speed_km_per_h`) and its value.
    Scalar {
        /// Summary field.
        field: String,
        /// Target value.
        value: f64,
    },
    /// A measured speed trace: times (s) and speeds (km/h).
    Trace {
        /// Times, s, increasing.
        times_s: Vec<f64>,
        /// Speeds, km/h.
        speeds_km_per_h: Vec<f64>,
    },
}

impl Target {
    /// Parse `FIELD=VALUE`.
    pub fn parse_scalar(text: &str) -> Result<Self, ParamError> {
        let bad = |why: &str| ParamError::new("--target", text, why);
        let (f, v) = text
            .split_once('=')
            .ok_or_else(|| bad("FIELD=VALUE, e.g. final_speed_km_per_h=74.77"))?;
        let value: f64 = v.trim().parse().map_err(|_| bad("a number after ="))?;
        if !value.is_finite() {
            return Err(bad("a finite number after ="));
        }
        if value == 0.0 {
            return Err(bad(
                "a non-zero value after = (residuals are relative to the target)",
            ));
        }
        let field = f.trim().to_string();
        if !scalar_fields().contains(&field) {
            return Err(ParamError::new(
                "--target",
                text,
                format!("one of the summary fields {}", scalar_fields().join(", ")),
            ));
        }
        Ok(Target::Scalar { field, value })
    }

    /// Read a measured trace from CSV text with the columns `time_s` and `speed_km_per_h`
    /// (others, such as the rest of a `motodyn run` CSV, are ignored): times rising and
    /// non-negative, numbers finite, two rows at least. A problem is placed
    /// `SOURCE:LINE:COLUMN` as a drive cycle's ([`motodyn::rider::SpeedTrace::from_csv`]),
    /// e.g. `m.csv:3:5: speed_km_per_h = `abc`: expected a finite number`.
    pub fn parse_trace(csv_text: &str, source: &str) -> Result<Self, ParamError> {
        use motodyn::error::printable;
        use motodyn::scenario::spans::{csv_cell_column, csv_row_start};
        let source = printable(source);
        // a problem of the file as a whole or of a row: the place is the "key"
        let at = |line: usize, column: usize, why: String| ParamError {
            key: format!("{source}:{line}:{column}"),
            value: String::new(),
            expected: why,
            at: None,
        };
        let mut r = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_reader(csv_text.as_bytes());
        let headers = r
            .headers()
            .map_err(|e| at(1, 1, format!("a CSV header row ({e})")))?
            .clone();
        let col = |name: &str| {
            headers.iter().position(|h| h == name).ok_or_else(|| {
                at(
                    1,
                    1,
                    format!(
                        "a header with the columns time_s and speed_km_per_h (found: {})",
                        printable(&headers.iter().collect::<Vec<_>>().join(", "))
                    ),
                )
            })
        };
        let (it, iv) = (col("time_s")?, col("speed_km_per_h")?);
        let (mut times_s, mut speeds_km_per_h) = (Vec::new(), Vec::new());
        for rec in r.records() {
            let rec = rec.map_err(|e| {
                let line = e.position().map_or(1, |p| p.line() as usize);
                at(line, 1, format!("valid CSV ({e})"))
            })?;
            let (line, byte) = csv_row_start(csv_text, rec.position());
            // cell i of this row: `SOURCE:LINE:COLUMN: NAME = VALUE: expected …`
            let bad = |i: usize, name: &str, value: &str, why: &str| {
                let column = csv_cell_column(csv_text, byte, i);
                ParamError {
                    key: format!("{source}:{line}:{column}: {name}"),
                    ..ParamError::new("", value, why)
                }
            };
            let num = |i: usize, name: &str| -> Result<f64, ParamError> {
                let s = rec.get(i).unwrap_or("");
                s.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| bad(i, name, &format!("`{s}`"), "a finite number"))
            };
            let t = num(it, "time_s")?;
            if t < 0.0 {
                return Err(bad(it, "time_s", &t.to_string(), "a time >= 0"));
            }
            if let Some(&last) = times_s.last() {
                if t <= last {
                    return Err(bad(
                        it,
                        "time_s",
                        &t.to_string(),
                        &format!("a time after the previous row's {last}"),
                    ));
                }
            }
            times_s.push(t);
            speeds_km_per_h.push(num(iv, "speed_km_per_h")?);
        }
        if times_s.len() < 2 {
            return Err(ParamError {
                key: source.clone(),
                value: String::new(),
                expected: format!("at least 2 data rows (found {})", times_s.len()),
                at: None,
            });
        }
        Ok(Target::Trace {
            times_s,
            speeds_km_per_h,
        })
    }
}

/// Summary fields that can be targets.
pub fn scalar_fields() -> Vec<String> {
    SCALAR_FIELDS.iter().map(|s| s.to_string()).collect()
}

/// One residual of the fitted model.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Residual {
    /// What is compared.
    pub name: String,
    /// Model value.
    pub model: f64,
    /// Target value.
    pub target: f64,
    /// (model − target)/|target| (trace: RMS difference over the RMS of the data).
    pub relative: f64,
}

/// Outcome of a fit.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FitResult {
    /// Fitted parameter values, in the order given.
    pub values: Vec<(String, f64)>,
    /// Residuals at the fitted values.
    pub residuals: Vec<Residual>,
    /// Final cost (sum of squared relative residuals).
    pub cost: f64,
    /// Simulations run.
    pub simulations: usize,
    /// Nelder–Mead iterations.
    pub iterations: u64,
    /// Whether every residual is within [`FIT_TOLERANCE`] (relative).
    pub converged: bool,
    /// Parameters that change no target between their bounds (the fit cannot use them).
    pub no_effect: Vec<String>,
}

impl FitResult {
    /// Why the fit is no calibration, in words (`None` when it converged): parameters that
    /// change no target between their bounds, or the worst target missed beyond
    /// [`FIT_TOLERANCE`]. `motodyn fit` prints it and exits 3; `fit.json` holds it as `failure`.
    pub fn failure(&self) -> Option<String> {
        let one = self.no_effect.len() == 1;
        if !self.no_effect.is_empty() {
            return Some(format!(
                "{} {} no effect on the targets between {} bounds: the fit cannot use {}",
                self.no_effect.join(", "),
                if one { "has" } else { "have" },
                if one { "its" } else { "their" },
                if one { "it" } else { "them" },
            ));
        }
        if self.converged {
            return None;
        }
        let worst = self
            .residuals
            .iter()
            .max_by(|a, b| a.relative.abs().total_cmp(&b.relative.abs()))?;
        Some(format!(
            "the fit did not reach its targets: {} is {} against {} ({:+.1} %), beyond the tolerance of {} (relative); the values found are the closest",
            worst.name,
            fixed(worst.model, 5),
            fixed(worst.target, 5),
            100.0 * worst.relative,
            FIT_TOLERANCE
        ))
    }

    /// The fit as `fit.json` holds it (and Python's `motodyn.fit` returns it).
    pub fn report(&self) -> serde_json::Value {
        serde_json::json!({
            "converged": self.converged,
            "tolerance_relative": FIT_TOLERANCE,
            "values": self.values.iter().map(|(k, v)| (k.clone(), serde_json::json!(v))).collect::<serde_json::Map<_, _>>(),
            "residuals": self.residuals.iter().map(|x| serde_json::json!({
                "name": x.name, "model": x.model, "target": x.target, "relative": x.relative
            })).collect::<Vec<_>>(),
            "no_effect": self.no_effect,
            "simulations": self.simulations,
            "iterations": self.iterations,
            "failure": self.failure(),
        })
    }
}

/// A problem of [`FitProblem::read`] as one line: `KEY = VALUE: expected …`, or `NAME:
/// expected …` for a trace's (which have no value to echo).
pub fn problem_line(e: &ParamError) -> String {
    if e.value.is_empty() {
        format!("{}: expected {}", e.key, e.expected)
    } else {
        e.to_string()
    }
}

/// `v` with `decimals` decimals, or in exponent form when that would print more than a dozen
/// digits before the point (`1e300` is not written out in full).
pub fn fixed(v: f64, decimals: usize) -> String {
    if v.is_finite() && v.abs() >= 1e12 {
        format!("{v:.decimals$e}")
    } else {
        format!("{v:.decimals$}")
    }
}

/// A fit has converged when every target is met to this relative residual.
pub const FIT_TOLERANCE: f64 = 1e-3;

/// A calibration problem on a scenario (TOML text plus overrides).
#[derive(Debug, Clone)]
pub struct FitProblem {
    /// Scenario text.
    pub scenario: String,
    /// Overrides applied before the fitted parameters.
    pub overrides: Vec<String>,
    /// Parameters.
    pub params: Vec<FitParam>,
    /// Targets.
    pub targets: Vec<Target>,
}

fn overrides_with(base: &[String], params: &[FitParam], x: &[f64]) -> Vec<String> {
    let mut o = base.to_vec();
    o.extend(
        params
            .iter()
            .zip(x)
            .map(|(p, v)| format!("{}={v:?}", p.key)),
    );
    o
}

impl FitProblem {
    /// The problem as the command line gives it: `params` as `--param` texts
    /// (`KEY=LO:HI[:START]`), `targets` as `--target` texts (`FIELD=VALUE`) and a measured
    /// trace (its CSV text and the name its problems give). Every unreadable one is a problem
    /// (keyed by its flag: `--param`, `--target`, the trace's name); all are returned at once.
    pub fn read(
        scenario: String,
        overrides: Vec<String>,
        params: &[String],
        targets: &[String],
        trace: Option<(&str, &str)>,
    ) -> Result<Self, Vec<ParamError>> {
        let mut errors = Vec::new();
        let params = params
            .iter()
            .filter_map(|p| FitParam::parse(p).map_err(|e| errors.push(e)).ok())
            .collect();
        let mut targets: Vec<Target> = targets
            .iter()
            .filter_map(|t| Target::parse_scalar(t).map_err(|e| errors.push(e)).ok())
            .collect();
        if let Some((text, name)) = trace {
            match Target::parse_trace(text, name) {
                Ok(t) => targets.push(t),
                Err(e) => errors.push(e),
            }
        }
        if !errors.is_empty() {
            return Err(errors);
        }
        Ok(Self {
            scenario,
            overrides,
            params,
            targets,
        })
    }

    /// Check parameters (numeric keys, bounds inside their admissible range) and targets.
    pub fn check(&self) -> Result<(), ParamErrors> {
        let mut errors = Vec::new();
        if self.params.is_empty() {
            errors.push(ParamError::new("--param", "none", "at least one KEY=LO:HI"));
        }
        if self.targets.is_empty() {
            errors.push(ParamError::new(
                "--target",
                "none",
                "at least one --target FIELD=VALUE or a --trace FILE",
            ));
        }
        let reference = toml::Value::Table(scenario::reference_table().clone());
        for (i, p) in self.params.iter().enumerate() {
            if self.params[..i].iter().any(|q| q.key == p.key) {
                errors.push(ParamError::new(
                    "--param",
                    &p.key,
                    "each key once (it is given twice)",
                ));
                continue;
            }
            // a key of the format, or an item of one of the scenario's lists
            let numeric = if p.key.contains('[') {
                scenario::parse(&self.scenario, &self.overrides)
                    .ok()
                    .map(|sc| toml::Value::Table(sc.to_table()))
                    .is_some_and(|t| {
                        matches!(scenario::value_at(&t, &p.key), Some(toml::Value::Float(_)))
                    })
            } else {
                matches!(
                    scenario::value_at(&reference, &p.key),
                    Some(toml::Value::Float(_))
                )
            };
            if !numeric {
                errors.push(ParamError::new(
                    "--param",
                    &p.key,
                    "a numeric scalar key of the scenario format (docs/scenario-format.md), or a number in one of the scenario's lists (transmission.ratios[5])",
                ));
                continue;
            }
            if !(p.lo.is_finite() && p.hi.is_finite() && p.lo < p.hi) {
                errors.push(ParamError::new(
                    format!("--param {}", p.key),
                    format!("{}:{}", p.lo, p.hi),
                    "finite bounds with LO < HI",
                ));
                continue;
            }
            if let Some(s) = p.start {
                if !(s >= p.lo && s <= p.hi) {
                    errors.push(ParamError::new(
                        format!("--param {}", p.key),
                        s,
                        format!("a start value in [{}, {}]", p.lo, p.hi),
                    ));
                }
            }
            for b in [p.lo, p.hi] {
                if let Err(e) = scenario::parse(
                    &self.scenario,
                    &overrides_with(&self.overrides, std::slice::from_ref(p), &[b]),
                ) {
                    for e in e.0 {
                        errors.push(ParamError::new(
                            format!("--param {} bound", p.key),
                            b,
                            format!("a value the model accepts ({})", e.expected),
                        ));
                    }
                }
            }
        }
        if errors.is_empty() {
            Ok(())
        } else {
            Err(ParamErrors(errors))
        }
    }

    /// Build the scenario at parameter values `x`.
    pub fn scenario_at(&self, x: &[f64]) -> Result<Scenario, ParamErrors> {
        scenario::parse(
            &self.scenario,
            &overrides_with(&self.overrides, &self.params, x),
        )
    }

    /// Residuals of the model at `x` (`None` if the run fails).
    pub fn residuals(&self, x: &[f64]) -> Option<Vec<Residual>> {
        self.residuals_until(x, &AtomicBool::new(false))
    }

    /// [`FitProblem::residuals`], `None` too once `stop` is set (the run ends at its next row).
    fn residuals_until(&self, x: &[f64], stop: &AtomicBool) -> Option<Vec<Residual>> {
        let sc = self.scenario_at(x).ok()?;
        let mut run = sc.run;
        if let Some(t_end) = self.targets.iter().find_map(|t| match t {
            Target::Trace { times_s, .. } => times_s.last().copied(),
            _ => None,
        }) {
            run.duration_s = run.duration_s.max(t_end);
        }
        let v = sc.vehicle().ok()?;
        // the speeds at the trace's times are taken from the rows as they stream by, so
        // memory does not grow with the duration
        let mut traces: Vec<TraceSampler> = self
            .targets
            .iter()
            .filter_map(|t| match t {
                Target::Trace { times_s, .. } => Some(TraceSampler::new(times_s)),
                _ => None,
            })
            .collect();
        let summary = simulate_streaming_until(&v, &run, |s| {
            for tr in &mut traces {
                tr.push(s);
            }
            !stop.load(Ordering::Relaxed)
        })
        .ok()?;
        if !summary.complete {
            return None;
        }
        let mut traces = traces.into_iter();
        let mut out = Vec::new();
        for t in &self.targets {
            match t {
                Target::Scalar { field, value } => {
                    // a field that is null (e.g. never reached 100 km/h) counts as far off
                    let m = summary.scalar(field).unwrap_or(f64::INFINITY);
                    out.push(Residual {
                        name: field.clone(),
                        model: m,
                        target: *value,
                        relative: (m - value) / value.abs().max(1e-12),
                    });
                }
                Target::Trace {
                    times_s,
                    speeds_km_per_h,
                } => {
                    let model = traces.next()?.finish();
                    let (mut ss, mut sd) = (0.0, 0.0);
                    for (&m, d) in model.iter().zip(speeds_km_per_h) {
                        ss += (m - d) * (m - d);
                        sd += d * d;
                    }
                    let n = times_s.len() as f64;
                    let rms = (ss / n).sqrt();
                    out.push(Residual {
                        name: format!("speed trace ({} points), RMS km/h", times_s.len()),
                        model: rms,
                        target: 0.0,
                        relative: rms / (sd / n).sqrt().max(1e-12),
                    });
                }
            }
        }
        Some(out)
    }

    /// The parameters that change no residual between their bounds (the others at their
    /// start values): the fit cannot move the targets with them.
    fn without_effect(&self, sims: &Cell<usize>, stop: &AtomicBool) -> Vec<String> {
        let start: Vec<f64> = self
            .params
            .iter()
            .map(|p| p.start.unwrap_or(0.5 * (p.lo + p.hi)))
            .collect();
        let mut out = Vec::new();
        for (i, p) in self.params.iter().enumerate() {
            let at = |v: f64| {
                let mut x = start.clone();
                x[i] = v;
                sims.set(sims.get() + 1);
                self.residuals_until(&x, stop)
            };
            if let (Some(a), Some(b)) = (at(p.lo), at(p.hi)) {
                let same = a
                    .iter()
                    .zip(&b)
                    .all(|(a, b)| (a.model - b.model).abs() <= 1e-12 * a.model.abs().max(1e-300));
                if same {
                    out.push(p.key.clone());
                }
            }
        }
        out
    }

    /// Run the fit.
    pub fn solve(&self) -> Result<FitResult, ParamErrors> {
        let never = AtomicBool::new(false);
        self.solve_until(&never).map(|r| r.expect("not stopped"))
    }

    /// [`FitProblem::solve`] that gives up once `stop` is set (from another thread: Python's
    /// Ctrl-C): `Ok(None)` then, at the next simulation.
    pub fn solve_until(&self, stop: &AtomicBool) -> Result<Option<FitResult>, ParamErrors> {
        self.check()?;
        let sims = Cell::new(0usize);
        let no_effect = self.without_effect(&sims, stop);
        if stop.load(Ordering::Relaxed) {
            return Ok(None);
        }
        let cost = Cost {
            problem: self,
            sims: &sims,
            stop,
        };
        let z0: Vec<f64> = self
            .params
            .iter()
            .map(|p| p.z_of(p.start.unwrap_or(0.5 * (p.lo + p.hi))))
            .collect();
        let mut simplex = vec![z0.clone()];
        for i in 0..z0.len() {
            let mut v = z0.clone();
            v[i] += if v[i] > 1.0 { -0.4 } else { 0.4 };
            simplex.push(v);
        }
        let solver = NelderMead::new(simplex)
            .with_sd_tolerance(1e-13)
            .map_err(|e| ParamErrors(vec![ParamError::new("fit", "", e.to_string())]))?;
        let res = Executor::new(cost, solver)
            .configure(|s| s.max_iters(400))
            .run();
        if stop.load(Ordering::Relaxed) {
            return Ok(None);
        }
        let res = res.map_err(|e| {
            ParamErrors(vec![ParamError::new(
                "fit",
                "",
                format!("a converging search: {e}"),
            )])
        })?;
        let state = res.state();
        let zb = state.get_best_param().cloned().ok_or_else(|| {
            ParamErrors(vec![ParamError::new(
                "fit",
                "",
                "at least one successful simulation",
            )])
        })?;
        let x: Vec<f64> = self
            .params
            .iter()
            .zip(&zb)
            .map(|(p, z)| p.value(*z))
            .collect();
        let residuals = self.residuals(&x).ok_or_else(|| {
            ParamErrors(vec![ParamError::new(
                "fit",
                format!("{x:?}"),
                "parameters at which the model runs",
            )])
        })?;
        Ok(Some(FitResult {
            values: self.params.iter().map(|p| p.key.clone()).zip(x).collect(),
            cost: residuals.iter().map(|r| r.relative * r.relative).sum(),
            converged: residuals.iter().all(|r| r.relative.abs() <= FIT_TOLERANCE),
            residuals,
            simulations: sims.get() + 1,
            iterations: state.get_iter(),
            no_effect,
        }))
    }
}

/// The model's speed at given times, km/h, interpolated linearly between the rows as they
/// stream by (held at the first and last row outside them), as [`speed_at`] does on a stored
/// run.
struct TraceSampler {
    /// Trace indices in increasing time.
    order: Vec<usize>,
    times: Vec<f64>,
    next: usize,
    prev: Option<motodyn::simulate::Sample>,
    speeds: Vec<f64>,
}

impl TraceSampler {
    fn new(times_s: &[f64]) -> Self {
        let mut order: Vec<usize> = (0..times_s.len()).collect();
        order.sort_by(|&a, &b| times_s[a].total_cmp(&times_s[b]));
        Self {
            order,
            times: times_s.to_vec(),
            next: 0,
            prev: None,
            speeds: vec![f64::NAN; times_s.len()],
        }
    }

    fn push(&mut self, s: &motodyn::simulate::Sample) {
        while let Some(&i) = self.order.get(self.next) {
            let t = self.times[i];
            if t > s.t {
                break;
            }
            // times up to the previous row were taken when it came; before (or at) the first
            // row, the first row's speed
            self.speeds[i] = match &self.prev {
                None => m_s_to_km_h(s.obs.vx_m_s),
                Some(a) => between(a, s, t),
            };
            self.next += 1;
        }
        self.prev = Some(*s);
    }

    /// The speeds in the trace's order; times after the last row get its speed.
    fn finish(mut self) -> Vec<f64> {
        if let Some(last) = self.prev {
            for &i in &self.order[self.next..] {
                self.speeds[i] = m_s_to_km_h(last.obs.vx_m_s);
            }
        }
        self.speeds
    }
}

/// Speed (km/h) at time `t` by linear interpolation of the rows.
pub fn speed_at(samples: &[motodyn::simulate::Sample], t: f64) -> f64 {
    let i = samples.partition_point(|s| s.t < t);
    if i == 0 {
        return m_s_to_km_h(samples[0].obs.vx_m_s);
    }
    if i >= samples.len() {
        return m_s_to_km_h(samples[samples.len() - 1].obs.vx_m_s);
    }
    between(&samples[i - 1], &samples[i], t)
}

/// Speed (km/h) at `t` between rows `a` and `b` (`a.t < t ≤ b.t`), linearly.
fn between(a: &motodyn::simulate::Sample, b: &motodyn::simulate::Sample, t: f64) -> f64 {
    let w = (t - a.t) / (b.t - a.t);
    m_s_to_km_h(a.obs.vx_m_s + w * (b.obs.vx_m_s - a.obs.vx_m_s))
}

struct Cost<'a> {
    problem: &'a FitProblem,
    sims: &'a Cell<usize>,
    /// Set from another thread: every further evaluation fails, which ends the search.
    stop: &'a AtomicBool,
}

impl CostFunction for Cost<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, z: &Self::Param) -> Result<f64, ArgminError> {
        if self.stop.load(Ordering::Relaxed) {
            return Err(ArgminError::msg("stopped"));
        }
        self.sims.set(self.sims.get() + 1);
        let x: Vec<f64> = self
            .problem
            .params
            .iter()
            .zip(z)
            .map(|(p, z)| p.value(*z))
            .collect();
        Ok(match self.problem.residuals_until(&x, self.stop) {
            Some(r) => r
                .iter()
                .map(|r| r.relative * r.relative)
                .sum::<f64>()
                .min(1e12),
            None => 1e12,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fits_failure_says_why_in_words() {
        let residual = |relative: f64| Residual {
            name: "final_speed_km_per_h".into(),
            model: 80.0 * (1.0 + relative),
            target: 80.0,
            relative,
        };
        let mut r = FitResult {
            values: vec![("body.mass_kg".into(), 100.0)],
            residuals: vec![residual(1e-4)],
            cost: 1e-8,
            simulations: 10,
            iterations: 4,
            converged: true,
            no_effect: vec![],
        };
        assert_eq!(r.failure(), None);
        assert_eq!(r.report()["failure"], serde_json::Value::Null);
        // missed by 2.5 %: 82 against 80
        r.residuals = vec![residual(1e-4), residual(0.025)];
        r.converged = false;
        assert_eq!(
            r.failure().unwrap(),
            "the fit did not reach its targets: final_speed_km_per_h is 82.00000 against 80.00000 (+2.5 %), beyond the tolerance of 0.001 (relative); the values found are the closest"
        );
        r.no_effect = vec!["tire.b".into()];
        assert_eq!(
            r.failure().unwrap(),
            "tire.b has no effect on the targets between its bounds: the fit cannot use it"
        );
        r.no_effect.push("tire.c".into());
        assert_eq!(
            r.failure().unwrap(),
            "tire.b, tire.c have no effect on the targets between their bounds: the fit cannot use them"
        );
        assert_eq!(r.report()["values"]["body.mass_kg"], 100.0);
    }

    #[test]
    fn the_streamed_trace_equals_interpolating_the_stored_run() {
        let p = motodyn::presets::preset("paper-icem", "dry").expect("preset");
        let v = motodyn::vehicle::Vehicle::new(&p).expect("valid");
        let opts = motodyn::simulate::RunOptions {
            duration_s: 3.0,
            ..Default::default()
        };
        let stored = motodyn::simulate::simulate(&v, &opts).expect("runs");
        // unsorted, repeated, on rows, between rows, before the start and after the end
        let times = [2.5, 0.0, 1.234_567, -1.0, 0.01, 2.5, 7.0, 0.005];
        let mut tr = TraceSampler::new(&times);
        motodyn::simulate::simulate_streaming(&v, &opts, |s| tr.push(s)).expect("runs");
        let got = tr.finish();
        for (t, g) in times.iter().zip(&got) {
            let want = speed_at(&stored.samples, *t);
            assert!(
                (g - want).abs() <= 1e-12 * want.abs().max(1.0),
                "t = {t}: {g} vs {want}"
            );
        }
    }
}
