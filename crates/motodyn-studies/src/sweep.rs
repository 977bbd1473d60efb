//! Parameter sweeps: a base scenario and axes over any scenario key (surfaces included);
//! the Cartesian product runs in parallel (rayon), one summary row per case.
//!
//! Sweep file (TOML):
//!
//! ```toml
//! format = 1
//! [base]
//! preset = "paper-em"              # or scenario = "my-bike.toml" (relative to this file)
//! set = ["layout=rear"]            # overrides applied to every case
//! [axes]
//! surface = ["dry", "wet"]
//! "body.mass_kg" = { from = 60.0, to = 120.0, step = 20.0 }
//! "motor.motor_constant_v_s_per_rad" = { from = 0.015, to = 0.025, count = 5 }
//! ```
//!
//! With `cycle = "wmtc-part1"` (or a cycle CSV file) in `[base]`, every case rides that drive
//! cycle as `motodyn cycle` does, and its row adds the cycle report's columns
//! ([`CYCLE_COLUMNS`]: energy per distance, range, fuel, how well the trace was followed).

use motodyn::cycle::{kept_rows, CycleReport, DEFAULT_ROW_INTERVAL_S};
use motodyn::error::{ParamError, ParamErrors};
use motodyn::rider::SpeedTrace;
use motodyn::scenario::{self, FORMAT_VERSION};

/// The format of sweep files (independent of the scenario format of their base).
pub const SWEEP_FORMAT: i64 = 1;
use motodyn::simulate::{simulate_streaming, Sample, Summary, SCALAR_FIELDS};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use toml::{Table, Value};

/// Largest number of cases a sweep may have.
pub const MAX_CASES: usize = 10_000_000;

/// A parsed sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// Scenario text of the base.
    pub base: String,
    /// Overrides applied to every case.
    pub base_overrides: Vec<String>,
    /// Axes: key and the values (as override text).
    pub axes: Vec<(String, Vec<String>)>,
    /// The drive cycle every case rides (`[base] cycle`), if any.
    pub cycle: Option<SpeedTrace>,
}

/// Most memory the rows a running cycle case keeps for its report may take, MB (each thread
/// runs one case at a time).
pub const MAX_CYCLE_CASE_MB: f64 = 500.0;

/// One case of the product.
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    /// Index in the full product (first axis varies slowest).
    pub index: usize,
    /// The axis values of this case, as text.
    pub values: Vec<String>,
}

/// Result row of one case.
#[derive(Debug, Clone)]
pub struct CaseResult {
    /// The case.
    pub case: Case,
    /// Summary, or the reason there is none.
    pub outcome: Result<Summary, String>,
    /// The cycle report of a sweep that rides a cycle (`None` otherwise, or when the case
    /// failed).
    pub cycle: Option<CycleReport>,
}

fn err(key: &str, value: impl std::fmt::Display, expected: impl Into<String>) -> ParamError {
    ParamError::new(key, value, expected)
}

/// The problems placed at their keys in the sweep file (`axes."body.mass_kg"[1]` at that
/// value's line and column), in the file's order.
fn located(mut errors: Vec<ParamError>, text: &str) -> ParamErrors {
    let loc = scenario::spans::Locations::of(text);
    for e in errors
        .iter_mut()
        .filter(|e| e.at.is_none() && e.key != "(file)")
    {
        // the file's tree names a quoted key without its quotes
        e.at = loc.find(&e.key.replace('"', ""));
    }
    errors.sort_by_key(|e| e.at.unwrap_or((usize::MAX, 0)));
    ParamErrors(errors)
}

fn value_text(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

fn num(v: &Value) -> Option<f64> {
    match v {
        Value::Float(f) => Some(*f),
        Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// Whether the base scenario (from `file`, or a preset) with the base overrides is valid;
/// if not, its problems are pushed: a file's as one problem of `base.scenario`, described
/// without its values; an override's as the scenario's own, placed at `base.set` in `sweep_text`.
fn base_is_valid(
    sweep_text: &str,
    base: &str,
    file: Option<&str>,
    overrides: &[String],
    errors: &mut Vec<ParamError>,
) -> bool {
    if let Some(path) = file {
        let what =
            "a scenario file (TOML with `format = 2` and the keys of docs/scenario-format.md)";
        let problem = match toml::from_str::<Table>(base) {
            Err(e) => {
                let line = e
                    .span()
                    .map(|s| scenario::spans::line_col(base, s.start).0);
                Some(format!(
                    "{what}; this file is not valid TOML{}",
                    line.map_or(String::new(), |l| format!(" (line {l})"))
                ))
            }
            Ok(t) if !t.contains_key("format") => {
                Some(format!("{what}; this file has no `format` key, so it is not one"))
            }
            Ok(_) => match scenario::parse(base, &[]) {
                Err(e) => Some(format!(
                    "a valid scenario file; it has {} problem{} (`motodyn validate {path}` lists them)",
                    e.0.len(),
                    if e.0.len() == 1 { "" } else { "s" }
                )),
                Ok(_) => None,
            },
        };
        if let Some(expected) = problem {
            errors.push(err("base.scenario", format!("\"{path}\""), expected));
            return false;
        }
    }
    match scenario::parse(base, overrides) {
        Ok(_) => true,
        Err(e) => {
            let key = if overrides.is_empty() {
                "base.preset"
            } else {
                "base.set"
            };
            // the scenario's own key and value, placed at the base's line in the sweep file
            let at = scenario::spans::Locations::of(sweep_text).find(key);
            for p in e.0 {
                let mut problem = err(&p.key, &p.value, format!("{} (set by {key})", p.expected));
                problem.at = at;
                errors.push(problem);
            }
            false
        }
    }
}

/// Why `sc` cannot ride `cycle` (a grade column, and the scenario's own grade or route).
fn cycle_conflict(cycle: &Option<SpeedTrace>, sc: &scenario::Scenario) -> Option<String> {
    cycle
        .as_ref()?
        .road_conflict(None, sc.sections.route.is_some(), sc.params.body.grade_deg)
}

/// The cycle a sweep's `[base] cycle` names: a built-in cycle, or a cycle CSV file that `read`
/// loads; the problem as what is expected.
fn read_cycle(
    name: &str,
    read: &impl Fn(&str) -> Result<String, String>,
) -> Result<SpeedTrace, String> {
    if let Some(trace) = SpeedTrace::builtin(name) {
        return Ok(trace);
    }
    let text = read(name).map_err(|e| {
        format!(
            "a built-in cycle ({}) or a readable cycle CSV file ({e})",
            SpeedTrace::builtin_names()
        )
    })?;
    let trace = SpeedTrace::from_csv_file(std::path::Path::new(name), &text).map_err(|e| {
        format!("a cycle CSV file with the columns time_s, speed_km_per_h and optionally grade_percent ({e})")
    })?;
    // the report needs the case's rows: a day-long trace would hold gigabytes per thread
    let (_, mb) = kept_rows(trace.duration_s(), DEFAULT_ROW_INTERVAL_S);
    if mb > MAX_CYCLE_CASE_MB {
        // the longest trace whose rows fit: (rows − 1) intervals
        let per_row_mb = std::mem::size_of::<Sample>() as f64 / 1e6;
        let longest = ((MAX_CYCLE_CASE_MB / per_row_mb).floor() - 1.0) * DEFAULT_ROW_INTERVAL_S;
        return Err(format!(
            "a cycle of at most {} s in a sweep (this one lasts {} s: its rows every {DEFAULT_ROW_INTERVAL_S} s would take {mb:.0} MB per case while it runs; ride it with `motodyn cycle`)",
            motodyn::error::num(longest.floor()),
            motodyn::error::num(trace.duration_s()),
        ));
    }
    Ok(trace)
}

/// A range value without the noise of its arithmetic: rounded to 13 significant digits
/// (`0.1 + 2·0.1` is written `0.3`, not `0.30000000000000004`), then in its shortest form.
fn clean(v: f64) -> String {
    let r: f64 = format!("{v:.12e}").parse().unwrap_or(v);
    format!("{r:?}")
}

/// How many values an axis has, before any is made (`NaN` when the axis is malformed; its
/// values report why).
fn axis_len(v: &Value) -> f64 {
    match v {
        Value::Array(a) => a.len() as f64,
        Value::Table(t) => {
            let get = |n: &str| t.get(n).and_then(num);
            match (get("from"), get("to"), get("step"), get("count")) {
                (Some(from), Some(to), Some(step), None) if step > 0.0 => {
                    ((to - from).abs() / step + 1e-9).floor() + 1.0
                }
                (Some(_), Some(_), None, Some(count)) => count,
                _ => f64::NAN,
            }
        }
        _ => f64::NAN,
    }
}

/// Expand an axis given as a list or a range table.
fn axis_values(key: &str, v: &Value, errors: &mut Vec<ParamError>) -> Vec<String> {
    let k = format!("axes.\"{key}\"");
    match v {
        Value::Array(a) if !a.is_empty() => a.iter().map(value_text).collect(),
        Value::Array(_) => {
            errors.push(err(&k, "[]", "a non-empty list of values"));
            vec![]
        }
        Value::Table(t) => {
            let get = |n: &str| t.get(n).and_then(num);
            for name in t.keys() {
                if !["from", "to", "step", "count"].contains(&name.as_str()) {
                    errors.push(err(
                        &format!("{k}.{name}"),
                        value_text(&t[name]),
                        "one of from, to, step, count",
                    ));
                }
            }
            let (Some(from), Some(to)) = (get("from"), get("to")) else {
                errors.push(err(
                    &k,
                    "a table",
                    "{ from = X, to = Y, step = S } or { from = X, to = Y, count = N }",
                ));
                return vec![];
            };
            if !(from.is_finite() && to.is_finite()) {
                errors.push(err(&k, format!("from {from} to {to}"), "finite bounds"));
                return vec![];
            }
            match (get("step"), get("count")) {
                (Some(step), None) => {
                    if !(step.is_finite() && step > 0.0) {
                        errors.push(err(&format!("{k}.step"), step, "a number > 0"));
                        return vec![];
                    }
                    // count in floating point first: a huge range must not overflow the cast
                    let n_f = ((to - from).abs() / step + 1e-9).floor() + 1.0;
                    if n_f.is_nan() || n_f > MAX_CASES as f64 {
                        errors.push(err(
                            &format!("{k}.step"),
                            step,
                            "a step giving at most 1e7 values",
                        ));
                        return vec![];
                    }
                    let n = n_f as usize;
                    let dir = if to >= from { 1.0 } else { -1.0 };
                    (0..n)
                        .map(|i| clean(from + dir * step * i as f64))
                        .collect()
                }
                (None, Some(count)) => {
                    if !(count >= 1.0 && count.fract() == 0.0 && count <= MAX_CASES as f64) {
                        errors.push(err(&format!("{k}.count"), count, "a whole number >= 1"));
                        return vec![];
                    }
                    let n = count as usize;
                    if n == 1 {
                        return vec![format!("{from:?}")];
                    }
                    (0..n)
                        .map(|i| clean(from + (to - from) * i as f64 / (n - 1) as f64))
                        .collect()
                }
                _ => {
                    errors.push(err(&k, "a table", "exactly one of step or count"));
                    vec![]
                }
            }
        }
        other => {
            errors.push(err(
                &k,
                value_text(other),
                "a list of values or a range table",
            ));
            vec![]
        }
    }
}

impl Sweep {
    /// Parse a sweep file; `read_file` loads a file it names by path (a base scenario, a
    /// cycle), relative to the sweep file.
    pub fn parse(
        text: &str,
        read_file: impl Fn(&str) -> Result<String, String>,
    ) -> Result<Self, ParamErrors> {
        let mut t: Table = toml::from_str(text).map_err(|e| {
            let mut problem = err("(file)", "", format!("valid TOML: {}", e.message()));
            problem.at = e.span().map(|s| scenario::spans::line_col(text, s.start));
            ParamErrors(vec![problem])
        })?;
        let mut errors = Vec::new();
        match t.remove("format") {
            Some(Value::Integer(SWEEP_FORMAT)) => {}
            other => errors.push(err(
                "format",
                other.map_or("missing".into(), |v| value_text(&v)),
                format!("{SWEEP_FORMAT} (the sweep-file format)"),
            )),
        }
        let mut base = format!("format = {FORMAT_VERSION}\npreset = \"paper-icem\"\n");
        let mut base_overrides = Vec::new();
        let mut base_file: Option<String> = None;
        let mut cycle: Option<SpeedTrace> = None;
        let mut cycle_written: Option<String> = None;
        match t.remove("base") {
            Some(Value::Table(b)) => {
                for (k, v) in &b {
                    match (k.as_str(), v) {
                        ("preset", Value::String(p)) => {
                            base = format!(
                                "format = {FORMAT_VERSION}\npreset = {}\n",
                                Value::String(p.clone())
                            )
                        }
                        ("scenario", Value::String(p)) => match read_file(p) {
                            Ok(s) => {
                                base = s;
                                base_file = Some(p.clone());
                            }
                            Err(e) => errors.push(err(
                                "base.scenario",
                                format!("\"{p}\""),
                                format!("a readable scenario file ({e})"),
                            )),
                        },
                        ("set", Value::Array(a)) => base_overrides.extend(a.iter().map(value_text)),
                        ("cycle", Value::String(c)) => match read_cycle(c, &read_file) {
                            Ok(trace) => {
                                cycle = Some(trace);
                                cycle_written = Some(c.clone());
                            }
                            Err(expected) => {
                                errors.push(err("base.cycle", format!("\"{c}\""), expected))
                            }
                        },
                        _ => errors.push(err(
                            &format!("base.{k}"),
                            value_text(v),
                            "preset = NAME, scenario = PATH, set = [\"key=value\", ...] or cycle = NAME",
                        )),
                    }
                }
                if b.contains_key("preset") && b.contains_key("scenario") {
                    errors.push(err("base", "preset and scenario", "one of them"));
                }
            }
            Some(other) => errors.push(err("base", value_text(&other), "a table")),
            None => {}
        }
        // the base must be whole before any axis is probed against it, so that its problems are
        // never blamed on an axis; a file that is not a valid scenario is described, never
        // echoed (its values may be anything, e.g. a token)
        let base_ok = errors.is_empty()
            && base_is_valid(
                text,
                &base,
                base_file.as_deref(),
                &base_overrides,
                &mut errors,
            );
        // a cycle with a grade column is the road's grade: the base must not have one of its own
        // (then the axes are not probed against it, each would repeat the problem)
        let base_ok = base_ok && {
            let problem = cycle.as_ref().and_then(|_| {
                let sc = scenario::parse(&base, &base_overrides).ok()?;
                cycle_conflict(&cycle, &sc)
            });
            if let (Some(problem), Some(written)) = (&problem, &cycle_written) {
                errors.push(err(
                    "base.cycle",
                    format!("\"{written}\""),
                    format!("a cycle the base can ride ({problem})"),
                ));
            }
            problem.is_none()
        };
        let mut axes = Vec::new();
        // the product is counted before any value is made (1e21 cases must not allocate)
        let axes_value = t.remove("axes");
        let product: f64 = match &axes_value {
            Some(Value::Table(a)) => a.values().map(axis_len).filter(|n| n.is_finite()).product(),
            _ => 0.0,
        };
        let too_many = product > MAX_CASES as f64;
        if too_many {
            errors.push(err(
                "axes",
                format!("{} cases", motodyn::error::num(product)),
                "at most 1e7 cases in the product",
            ));
        }
        match axes_value {
            Some(Value::Table(_)) if too_many => {}
            Some(Value::Table(a)) => {
                for (k, v) in &a {
                    let vals = axis_values(k, v, &mut errors);
                    // each value alone must make a valid scenario, named by its place in the
                    // file (`[i]` in a list, `.from`/`.to` of a range); a range is checked at
                    // its ends (every admissible set of a numeric key is an interval)
                    let probe: Vec<(String, &String)> = match (v.is_table(), vals.first()) {
                        (true, Some(first)) => {
                            let mut ends = vec![(format!("axes.\"{k}\".from"), first)];
                            if vals.len() > 1 {
                                ends.push((format!("axes.\"{k}\".to"), &vals[vals.len() - 1]));
                            }
                            ends
                        }
                        _ => vals
                            .iter()
                            .enumerate()
                            .map(|(i, x)| (format!("axes.\"{k}\"[{i}]"), x))
                            .collect(),
                    };
                    for (key, val) in probe.into_iter().filter(|_| base_ok) {
                        let mut o = base_overrides.clone();
                        o.push(format!("{k}={val}"));
                        match scenario::parse(&base, &o) {
                            Err(e) => {
                                for e in e.0 {
                                    let expected = if e.key == *k {
                                        e.expected
                                    } else {
                                        format!(
                                            "{} (as it makes {} = {})",
                                            e.expected, e.key, e.value
                                        )
                                    };
                                    let value = if e.key == *k { &e.value } else { val };
                                    errors.push(err(&key, value, expected));
                                }
                            }
                            // a value that gives the road a grade the cycle's column also sets
                            Ok(sc) => {
                                if let Some(problem) = cycle_conflict(&cycle, &sc) {
                                    errors.push(err(
                                        &key,
                                        val,
                                        format!("a value the cycle can be ridden with ({problem})"),
                                    ));
                                }
                            }
                        }
                    }
                    axes.push((k.clone(), vals));
                }
            }
            Some(other) => errors.push(err("axes", value_text(&other), "a table of key = values")),
            None => errors.push(err(
                "axes",
                "missing",
                "an [axes] table with at least one key",
            )),
        }
        for k in t.keys() {
            errors.push(err(k, value_text(&t[k]), "one of format, base, axes"));
        }
        if errors.is_empty() {
            if let Err(e) = scenario::parse(&base, &base_overrides) {
                errors.extend(e.0);
            }
        }
        let sweep = Sweep {
            base,
            base_overrides,
            axes,
            cycle,
        };
        if errors.is_empty() && sweep.len() > MAX_CASES {
            errors.push(err("axes", sweep.len(), "at most 1e7 cases in the product"));
        }
        if errors.is_empty() {
            Ok(sweep)
        } else {
            Err(located(errors, text))
        }
    }

    /// Number of cases in the product.
    pub fn len(&self) -> usize {
        // saturating: a product beyond usize is rejected as too large, not wrapped
        self.axes
            .iter()
            .fold(1usize, |n, a| n.saturating_mul(a.1.len()))
    }

    /// Whether the product is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Case `index` of the product (first axis varies slowest).
    pub fn case(&self, index: usize) -> Case {
        let mut rest = index;
        let mut values = vec![String::new(); self.axes.len()];
        for (i, (_, vals)) in self.axes.iter().enumerate().rev() {
            values[i] = vals[rest % vals.len()].clone();
            rest /= vals.len();
        }
        Case { index, values }
    }

    /// Indices of shard `i` of `n`: i, i + n, i + 2n, …
    pub fn shard(&self, i: usize, n: usize) -> Vec<usize> {
        (i..self.len()).step_by(n.max(1)).collect()
    }

    /// The scenario of one case (the base with the case's axis values set).
    pub fn scenario_of(&self, case: &Case) -> Result<scenario::Scenario, String> {
        let mut o = self.base_overrides.clone();
        o.extend(
            self.axes
                .iter()
                .zip(&case.values)
                .map(|((k, _), v)| format!("{k}={v}")),
        );
        scenario::parse(&self.base, &o)
            .map_err(|e| format!("invalid combination: {}", e.to_string().replace('\n', "; ")))
    }

    /// Run one case, streaming its rows to `sink`: its summary, and the cycle report of a
    /// sweep that rides a cycle (the case's scenario ridden over the cycle by the speed
    /// follower as `motodyn cycle` rides it, rows every [`DEFAULT_ROW_INTERVAL_S`], the report
    /// computed from those rows).
    pub fn run_case<F: FnMut(&Sample)>(
        &self,
        case: &Case,
        sink: F,
    ) -> Result<(Summary, Option<CycleReport>), String> {
        self.case_with(case, Some(sink))
    }

    /// [`Sweep::run_case`] when the rows go nowhere: a case that rides no cycle is summarised
    /// without computing its output rows ([`motodyn::simulate::summarize`], the same summary
    /// to the bit); a cycle's report needs its rows.
    pub fn summarize_case(&self, case: &Case) -> Result<(Summary, Option<CycleReport>), String> {
        self.case_with(case, None::<fn(&Sample)>)
    }

    fn case_with<F: FnMut(&Sample)>(
        &self,
        case: &Case,
        mut sink: Option<F>,
    ) -> Result<(Summary, Option<CycleReport>), String> {
        let sc = self.scenario_of(case)?;
        let one_line = |e: &dyn std::fmt::Display| e.to_string().replace('\n', "; ");
        let failed =
            |b: Box<(motodyn::error::SimError, Summary)>| format!("solver failed: {}", b.0);
        let Some(trace) = &self.cycle else {
            let v = sc.vehicle().map_err(|e| one_line(&e))?;
            let summary = match sink {
                Some(sink) => simulate_streaming(&v, &sc.run, sink),
                None => motodyn::simulate::summarize(&v, &sc.run),
            };
            return summary.map(|s| (s, None)).map_err(failed);
        };
        // axes that give the road a grade or a route together (each alone was checked)
        if let Some(problem) = cycle_conflict(&self.cycle, &sc) {
            return Err(format!("invalid combination: {problem}"));
        }
        let v = motodyn::cycle::follower_vehicle(&sc, trace).map_err(|e| one_line(&e))?;
        let opts = motodyn::cycle::ride_options(&sc, trace, DEFAULT_ROW_INTERVAL_S);
        let mut rows = Vec::new();
        let summary = simulate_streaming(&v, &opts, |s| {
            if let Some(sink) = sink.as_mut() {
                sink(s);
            }
            rows.push(*s);
        })
        .map_err(failed)?;
        let report = CycleReport::from_run(&v, &rows, &summary);
        Ok((summary, report))
    }

    /// Run the given cases in parallel on the current rayon pool; `progress` is called with the
    /// number finished after each case.
    pub fn run(&self, indices: &[usize], progress: impl Fn(usize) + Sync) -> Vec<CaseResult> {
        let never = AtomicBool::new(false);
        self.run_until(indices, progress, &never)
            .expect("a sweep that is never stopped finishes")
    }

    /// [`Sweep::run`] that `stop` can end early (set it from `progress`, or from another
    /// thread): the cases not yet started are skipped, and the result is `None`.
    pub fn run_until(
        &self,
        indices: &[usize],
        progress: impl Fn(usize) + Sync,
        stop: &AtomicBool,
    ) -> Option<Vec<CaseResult>> {
        let done = AtomicUsize::new(0);
        // one job per case (rayon's adaptive split otherwise leaves ranges of hundreds of
        // cases that one thread runs alone at the end; docs/performance.md)
        let results: Vec<Option<CaseResult>> = indices
            .par_iter()
            .with_max_len(1)
            .map(|&i| {
                if stop.load(Ordering::Relaxed) {
                    return None;
                }
                let case = self.case(i);
                let outcome = self.summarize_case(&case);
                progress(done.fetch_add(1, Ordering::Relaxed) + 1);
                Some(CaseResult::new(case, outcome))
            })
            .collect();
        if stop.load(Ordering::Relaxed) {
            return None;
        }
        results.into_iter().collect()
    }

    /// CSV header of the summary rows.
    pub fn header(&self) -> Vec<String> {
        let mut h = vec!["case".to_string()];
        h.extend(self.axes.iter().map(|a| a.0.clone()));
        h.extend(summary_columns().iter().map(|s| s.to_string()));
        if self.cycle.is_some() {
            h.extend(CYCLE_COLUMNS.iter().map(|s| s.to_string()));
        }
        h.push("status".into());
        h
    }
}

impl CaseResult {
    /// The result of `case` from what [`Sweep::run_case`] gave.
    pub fn new(case: Case, outcome: Result<(Summary, Option<CycleReport>), String>) -> Self {
        match outcome {
            Ok((summary, cycle)) => Self {
                case,
                outcome: Ok(summary),
                cycle,
            },
            Err(e) => Self {
                case,
                outcome: Err(e),
                cycle: None,
            },
        }
    }
}

/// Columns a sweep that rides a cycle adds after [`summary_columns`], from the cycle report
/// (`summary.json`'s `following` of `motodyn cycle`, under the same names); empty where the
/// vehicle has no such quantity (a range without a battery, fuel without a fuel model).
pub const CYCLE_COLUMNS: [&str; 10] = [
    "net_wh_per_km",
    "drawn_wh_per_km",
    "regenerated_wh_per_km",
    "range_km",
    "fuel_l_per_100km",
    "co2_g_per_km",
    "rows_outside",
    "worst_speed_error_km_per_h",
    "rms_speed_error_km_per_h",
    "excursions_not_tolerated",
];

/// The text of a number in a sweep's rows: the time series' (the shortest that round-trips, in
/// exponent form when very small or large: `1.4918167161129305e-54`, not 57 digits of decimals).
fn number(x: f64) -> String {
    let mut text = Vec::new();
    motodyn::output::NumberText::default().push(&mut text, x);
    String::from_utf8(text).expect("numbers are ASCII")
}

/// The cycle columns' values of a report.
fn cycle_fields(r: &CycleReport) -> [String; 10] {
    let e = &r.energy;
    let opt = |x: Option<f64>| x.map_or(String::new(), number);
    [
        number(e.net_wh_per_km),
        number(e.drawn_wh_per_km),
        number(e.regenerated_wh_per_km),
        opt(e.range_km),
        opt(e.fuel_l_per_100km),
        opt(e.co2_g_per_km),
        r.rows_outside.to_string(),
        number(r.worst_speed_error_km_per_h),
        number(r.rms_speed_error_km_per_h),
        r.excursions_not_tolerated.to_string(),
    ]
}

/// Columns of a sweep row after the axes: the summary's scalar fields, then these.
pub const EXTRA_COLUMNS: [&str; 4] = [
    "energy_relative_residual",
    "lift_off_events",
    "solver_steps",
    "solver_rhs_evaluations",
];

/// Every summary column of a sweep row.
pub fn summary_columns() -> Vec<&'static str> {
    SCALAR_FIELDS
        .iter()
        .chain(EXTRA_COLUMNS.iter())
        .copied()
        .collect()
}

impl Sweep {
    /// The CSV fields of a result's row (as many as [`Sweep::header`] names).
    pub fn row(&self, r: &CaseResult) -> Vec<String> {
        let cycle_columns = if self.cycle.is_some() {
            CYCLE_COLUMNS.len()
        } else {
            0
        };
        let mut v = vec![r.case.index.to_string()];
        v.extend(r.case.values.iter().cloned());
        match &r.outcome {
            Ok(s) => {
                v.extend(
                    SCALAR_FIELDS
                        .iter()
                        .map(|f| s.scalar(f).map_or(String::new(), number)),
                );
                v.extend([
                    format!("{:e}", s.energy.relative_residual),
                    s.lift_off.len().to_string(),
                    s.solver.steps.to_string(),
                    s.solver.rhs_evaluations.to_string(),
                ]);
                match (&r.cycle, cycle_columns) {
                    (_, 0) => {}
                    (Some(c), _) => v.extend(cycle_fields(c)),
                    (None, n) => v.extend(std::iter::repeat_n(String::new(), n)),
                }
                v.push("ok".into());
            }
            Err(e) => {
                v.extend(std::iter::repeat_n(
                    String::new(),
                    SCALAR_FIELDS.len() + EXTRA_COLUMNS.len() + cycle_columns,
                ));
                v.push(e.clone());
            }
        }
        v
    }
}
