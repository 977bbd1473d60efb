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

use motodyn::error::{ParamError, ParamErrors};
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
}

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
    /// Parse a sweep file; `read_scenario` loads a base scenario named by path.
    pub fn parse(
        text: &str,
        read_scenario: impl Fn(&str) -> Result<String, String>,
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
                        ("scenario", Value::String(p)) => match read_scenario(p) {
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
                        _ => errors.push(err(
                            &format!("base.{k}"),
                            value_text(v),
                            "preset = NAME, scenario = PATH or set = [\"key=value\", ...]",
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
                        if let Err(e) = scenario::parse(&base, &o) {
                            for e in e.0 {
                                let expected = if e.key == *k {
                                    e.expected
                                } else {
                                    format!("{} (as it makes {} = {})", e.expected, e.key, e.value)
                                };
                                let value = if e.key == *k { &e.value } else { val };
                                errors.push(err(&key, value, expected));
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

    /// Run one case, streaming its rows to `sink`.
    pub fn run_case<F: FnMut(&Sample)>(&self, case: &Case, sink: F) -> Result<Summary, String> {
        let sc = self.scenario_of(case)?;
        let v = sc
            .vehicle()
            .map_err(|e| e.to_string().replace('\n', "; "))?;
        simulate_streaming(&v, &sc.run, sink).map_err(|b| format!("solver failed: {}", b.0))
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
                let outcome = self.run_case(&case, |_| {});
                progress(done.fetch_add(1, Ordering::Relaxed) + 1);
                Some(CaseResult { case, outcome })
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
        h.push("status".into());
        h
    }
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

/// The CSV fields of a row.
pub fn row(r: &CaseResult) -> Vec<String> {
    let mut v = vec![r.case.index.to_string()];
    v.extend(r.case.values.iter().cloned());
    match &r.outcome {
        Ok(s) => {
            v.extend(
                SCALAR_FIELDS
                    .iter()
                    .map(|f| s.scalar(f).map_or(String::new(), |x| format!("{x}"))),
            );
            v.extend([
                format!("{:e}", s.energy.relative_residual),
                s.lift_off.len().to_string(),
                s.solver.steps.to_string(),
                s.solver.rhs_evaluations.to_string(),
            ]);
            v.push("ok".into());
        }
        Err(e) => {
            v.extend(std::iter::repeat_n(
                String::new(),
                SCALAR_FIELDS.len() + EXTRA_COLUMNS.len(),
            ));
            v.push(e.clone());
        }
    }
    v
}
