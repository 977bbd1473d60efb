//! `motodyn._motodyn`: the Rust side of the Python package (PyO3). The Python module
//! `motodyn` (`python/motodyn/__init__.py`) wraps these functions into DataFrames, dicts and
//! exceptions. Every simulation runs with the GIL released; every error becomes a Python
//! exception carrying motodyn's own message (the key, the value, what is accepted); no panic
//! crosses into Python (PyO3 turns one into `PanicException`, and the library does not panic on
//! user input).

use motodyn::output::{self, Value as Channel};
use motodyn::scenario::{self, Scenario};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

create_exception!(
    _motodyn,
    ScenarioError,
    PyValueError,
    "A scenario, an override or a file that motodyn refuses: the message names the key, the value and what is accepted."
);
create_exception!(
    _motodyn,
    SimulationError,
    pyo3::exceptions::PyRuntimeError,
    "A run the solver could not finish (the message says where and why)."
);

/// Run `work` on rayon's pool while this thread, the interpreter's, waits for it: every
/// 50 ms it checks the interpreter's signals (Ctrl-C; Python handles them on the main thread
/// only, so a call that held this thread until the work was done could not be interrupted) and
/// calls `tick` (a sweep's progress), and once more when the work is done. A
/// `KeyboardInterrupt` or an error of `tick` sets `stop`, which `work` looks at to give up
/// soon; once it has, that error is raised. The result is taken as soon as it is ready (no
/// wait for the next poll).
fn interruptible<T: Send>(
    py: Python<'_>,
    work: impl FnOnce(&AtomicBool) -> T + Send,
    mut tick: impl FnMut() -> PyResult<()>,
) -> PyResult<T> {
    use std::sync::mpsc::{sync_channel, RecvTimeoutError};
    let stop = AtomicBool::new(false);
    let (sender, mut receiver) = sync_channel(1);
    let stop = &stop;
    // rayon's threads live on: a thread started per call cost about 3 ms more per paper run,
    // the same instructions on a cold stack and heap (docs/decisions.md)
    rayon::in_place_scope(|scope| {
        scope.spawn(move |_| {
            // the receiver is gone only if this thread gave up waiting, after an error
            let _ = sender.send(work(stop));
        });
        loop {
            // (the receiver is not `Sync`: it goes into the released section and comes back)
            let (ready, back) = py.detach(move || {
                let ready = receiver.recv_timeout(std::time::Duration::from_millis(50));
                (ready, receiver)
            });
            receiver = back;
            match ready {
                Ok(result) => return tick().map(|()| result),
                // a panic of the work: the scope raises it again once this returns
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(SimulationError::new_err("the computation panicked"))
                }
                Err(RecvTimeoutError::Timeout) => {
                    if let Err(e) = py.check_signals().and_then(|()| tick()) {
                        // the work under way ends soon after; its result is dropped (waited
                        // for here, with the interpreter released, not by the scope)
                        stop.store(true, Ordering::SeqCst);
                        let _ = py.detach(move || receiver.recv());
                        return Err(e);
                    }
                }
            }
        }
    })
}

/// The scenario of a preset or of TOML text (read from the file `toml_path`, for the
/// messages) or of a Python dict (`table`), with overrides. Its problems are reported as the
/// command line reports them: `FILE:LINE:COLUMN: …`, `preset NAME: …`, and `scenario dict: …`
/// for a dict (which has no lines: the TOML it becomes is never seen by the user).
fn load(
    preset: Option<&str>,
    toml_text: Option<&str>,
    table: Option<&Bound<'_, PyAny>>,
    toml_path: Option<&str>,
    set: &[String],
) -> PyResult<Scenario> {
    let (parsed, source) = match (preset, toml_text, table) {
        (_, Some(text), _) => (
            scenario::parse(text, set),
            toml_path.map_or("scenario".into(), motodyn::error::printable),
        ),
        (_, None, Some(dict)) => {
            let table = dict_table(dict).map_err(ScenarioError::new_err)?;
            let text = toml::to_string(&table)
                .map_err(|e| ScenarioError::new_err(format!("{DICT}: {e}")))?;
            let parsed = scenario::parse(&text, set);
            return parsed.map_err(|e| {
                ScenarioError::new_err(e.lines(|p| format!("{DICT}: {}", p.message())).join("\n"))
            });
        }
        (Some(name), None, None) => (
            scenario::from_preset(name, set),
            format!("preset {}", motodyn::error::printable(name)),
        ),
        (None, None, None) => {
            let names: Vec<&str> = scenario::PRESET_FILES.iter().map(|p| p.0).collect();
            return Err(ScenarioError::new_err(format!(
                "no scenario: give preset= (one of {}) or scenario= (a file or a dict)",
                names.join(", ")
            )));
        }
    };
    parsed.map_err(|e| ScenarioError::new_err(e.located(&source, |_| String::new())))
}

/// How the messages name a scenario given as a dict.
const DICT: &str = "scenario dict";

/// What a value of a scenario dict may be.
const DICT_VALUES: &str =
    "a dict, a list, a number, a string or a boolean (the values of a scenario file)";

/// A scenario dict as a TOML table: its keys strings, its values dicts (any mapping), lists
/// (any iterable but a string or a set, NumPy arrays too), booleans, integers (and other
/// scalars with `__index__`, as NumPy's), numbers (and other scalars with `__float__`; NaN and
/// the infinities pass, for the scenario's checks to name) and strings. Anything else is refused with its dotted key, as the scenario's own messages name
/// keys (`rider.phase[1].brake_front`).
fn dict_table(dict: &Bound<'_, PyAny>) -> Result<toml::Value, String> {
    if dict.cast::<pyo3::types::PyMapping>().is_err() {
        return Err(format!(
            "{DICT}: {}: expected a dict of the keys of a scenario file",
            type_name(dict)
        ));
    }
    dict_value(dict, "", DICT)
}

fn type_name(value: &Bound<'_, PyAny>) -> String {
    value
        .get_type()
        .name()
        .map_or_else(|_| "an object".into(), |n| format!("a {n}"))
}

/// `value` (at the dotted `key`) as a TOML value, by the rules of [`dict_table`]; a refused
/// one is named `{source}: {key} = …`.
fn dict_value(value: &Bound<'_, PyAny>, key: &str, source: &str) -> Result<toml::Value, String> {
    use pyo3::types::{PyBool, PyBytes, PyFloat, PyFrozenSet, PyInt, PyMapping, PySet, PyString};
    let refuse = |what: String| {
        let shown = value
            .repr()
            .map_or_else(|_| type_name(value), |r| r.to_string());
        format!("{source}: {key} = {}: {what}", motodyn::error::clip(shown))
    };
    if let Ok(b) = value.cast::<PyBool>() {
        return Ok(toml::Value::Boolean(b.is_true()));
    }
    if let Ok(s) = value.cast::<PyString>() {
        return s
            .to_str()
            .map(|s| toml::Value::String(s.to_string()))
            .map_err(|_| refuse("expected UTF-8 text".into()));
    }
    if value.cast::<PyBytes>().is_ok() || value.is_none() {
        return Err(refuse(format!("expected {DICT_VALUES}")));
    }
    if let Ok(map) = value.cast::<PyMapping>() {
        let mut table = toml::map::Map::new();
        let items = map
            .items()
            .map_err(|e| refuse(format!("cannot read its items: {e}")))?;
        for item in items.iter() {
            let (k, v): (Bound<'_, PyAny>, Bound<'_, PyAny>) = item
                .extract()
                .map_err(|e| refuse(format!("cannot read its items: {e}")))?;
            let name = k.cast::<PyString>().ok().and_then(|s| s.to_str().ok());
            let Some(name) = name.map(str::to_string) else {
                let shown = k.repr().map_or_else(|_| type_name(&k), |r| r.to_string());
                let at = if key.is_empty() {
                    String::new()
                } else {
                    format!(" under {key}")
                };
                return Err(format!(
                    "{source}: key {}{at}: expected a string (the key names of a scenario file)",
                    motodyn::error::clip(shown)
                ));
            };
            let path = if key.is_empty() {
                name.clone()
            } else {
                format!("{key}.{name}")
            };
            table.insert(name, dict_value(&v, &path, source)?);
        }
        return Ok(toml::Value::Table(table));
    }
    let int = |v: &Bound<'_, PyAny>| {
        v.extract::<i64>()
            .map(toml::Value::Integer)
            .map_err(|_| refuse("expected an integer of at most 64 bits".into()))
    };
    if value.cast::<PyInt>().is_ok() {
        return int(value);
    }
    if let Ok(x) = value.cast::<PyFloat>() {
        return Ok(toml::Value::Float(x.value()));
    }
    if value.cast::<PySet>().is_ok() || value.cast::<PyFrozenSet>().is_ok() {
        return Err(refuse("expected a list (a set has no order)".into()));
    }
    if let Ok(items) = value.try_iter() {
        let mut array = Vec::new();
        for (i, item) in items.enumerate() {
            let item = item.map_err(|e| refuse(format!("cannot iterate over it: {e}")))?;
            array.push(dict_value(&item, &format!("{key}[{i}]"), source)?);
        }
        return Ok(toml::Value::Array(array));
    }
    // scalars of other types (NumPy's): an integer by `__index__`, a number by `__float__`
    if let Ok(i) = value.extract::<i64>() {
        return Ok(toml::Value::Integer(i));
    }
    if let Ok(x) = value.extract::<f64>() {
        return Ok(toml::Value::Float(x));
    }
    if value.hasattr("__index__").unwrap_or(false) {
        return int(value);
    }
    Err(refuse(format!("expected {DICT_VALUES}")))
}

/// The route of `text` (CSV when `csv`; the file at `path`, for the messages) in the scenario;
/// refused with a surface or a grade among the overrides (the route sets them), as `--route`.
fn with_route(
    sc: &mut Scenario,
    text: &str,
    path: Option<&str>,
    csv: bool,
    set: &[String],
) -> PyResult<()> {
    if let Some(key) = scenario::sections::route_conflict(set) {
        return Err(ScenarioError::new_err(format!(
            "route with {key}: the route sets the surface and the grade of every segment; give them in the route"
        )));
    }
    let source = motodyn::error::printable(path.unwrap_or("route"));
    let spec = scenario::sections::read_route(text, csv, &sc.params.surface)
        .map_err(|e| ScenarioError::new_err(e.located(&source, |_| String::new())))?;
    sc.sections.route = Some(spec);
    Ok(())
}

/// One column of the time series: numbers, or words (`lift_off`).
#[derive(IntoPyObject)]
enum Column {
    Numbers(Vec<f64>),
    Words(Vec<&'static str>),
}

/// What a run returns to Python: columns, their data, the summary (JSON), the parameters
/// (TOML), the solver's error if it could not finish, and a report (JSON: a drive cycle's
/// `following` report, a look-ahead ride's plan) or `None`.
type RunOutput = (
    Vec<&'static str>,
    Vec<Column>,
    String,
    String,
    Option<String>,
    Option<String>,
);

/// Simulate `vehicle` with the GIL released and gather the columns.
fn simulate(
    py: Python<'_>,
    sc: &Scenario,
    vehicle: &motodyn::vehicle::Vehicle,
    opts: &motodyn::simulate::RunOptions,
    report: impl FnOnce(&[motodyn::simulate::Sample], &motodyn::simulate::Summary) -> Option<String>,
) -> PyResult<RunOutput> {
    let kind = sc.params.powertrain;
    // the run looks at the stop flag at every row (Ctrl-C: `interruptible`)
    let outcome = interruptible(
        py,
        |stop| motodyn::simulate::simulate_until(vehicle, opts, || !stop.load(Ordering::Relaxed)),
        || Ok(()),
    )?;
    let (samples, summary, error) = match outcome {
        Ok(r) => (r.samples, r.summary, None),
        Err(f) => {
            let f = *f;
            (f.samples, f.summary, Some(f.error.to_string()))
        }
    };
    let channels: Vec<&output::Channel> = output::channels(kind).collect();
    let columns = channels.iter().map(|c| c.name).collect();
    let data = channels
        .iter()
        .map(|c| match c.value {
            Channel::Number(f) => Column::Numbers(samples.iter().map(f).collect()),
            Channel::Text(f) => Column::Words(samples.iter().map(f).collect()),
        })
        .collect();
    let extra = report(&samples, &summary);
    let summary = serde_json::to_string(&summary).expect("the summary serialises");
    let parameters = toml::to_string(&sc.to_table())
        .map_err(|e| ScenarioError::new_err(format!("parameters: {e}")))?;
    Ok((columns, data, summary, parameters, error, extra))
}

/// Run a scenario, optionally on a route (`route_text`, CSV when `route_csv`) ridden by the
/// look-ahead rider (`look_ahead`, to `to_m`).
#[pyfunction]
#[pyo3(signature = (preset=None, toml_text=None, table=None, toml_path=None, set=Vec::new(), route_text=None, route_path=None, route_csv=false, look_ahead=false, to_m=None))]
#[allow(clippy::too_many_arguments)]
fn run(
    py: Python<'_>,
    preset: Option<&str>,
    toml_text: Option<&str>,
    table: Option<Bound<'_, PyAny>>,
    toml_path: Option<&str>,
    set: Vec<String>,
    route_text: Option<&str>,
    route_path: Option<&str>,
    route_csv: bool,
    look_ahead: bool,
    to_m: Option<f64>,
) -> PyResult<RunOutput> {
    let mut sc = load(preset, toml_text, table.as_ref(), toml_path, &set)?;
    if let Some(text) = route_text {
        with_route(&mut sc, text, route_path, route_csv, &set)?;
    }
    let mut setup = sc.setup();
    let mut plan = None;
    if look_ahead {
        // the route given, or the scenario's own [[route.segment]] road
        let names = motodyn::rider::look_ahead::RideOptionNames {
            ride: "look_ahead=True",
            to: "to_m =",
            route: "route=",
        };
        let (route, to) = motodyn::rider::look_ahead::ride_span(setup.route.as_ref(), to_m, names)
            .map_err(ScenarioError::new_err)?;
        let (p, rider) = py.detach(|| {
            motodyn::rider::look_ahead::rider_for(&route, &sc.params, Some(to), &sc.run)
        });
        setup.rider = rider;
        plan = Some(p);
    }
    let vehicle = motodyn::vehicle::Vehicle::build(&sc.params, setup)
        .map_err(|e| ScenarioError::new_err(e.to_string()))?;
    simulate(py, &sc, &vehicle, &sc.run, |_, _| {
        plan.map(|p| serde_json::to_string(&p.stretches).expect("the plan serialises"))
    })
}

/// Ride a drive cycle (a built-in name, or the CSV text of the file at path `cycle`) as
/// `motodyn cycle` does: the run and the cycle report (JSON); on a route (`route_text`, CSV
/// when `route_csv`) as `cycle --route` rides it.
#[pyfunction]
#[pyo3(signature = (cycle, cycle_csv=None, preset=None, toml_text=None, table=None, toml_path=None, set=Vec::new(), interval_s=motodyn::cycle::DEFAULT_ROW_INTERVAL_S, route_text=None, route_path=None, route_csv=false))]
#[allow(clippy::too_many_arguments)]
fn cycle(
    py: Python<'_>,
    cycle: &str,
    cycle_csv: Option<&str>,
    preset: Option<&str>,
    toml_text: Option<&str>,
    table: Option<Bound<'_, PyAny>>,
    toml_path: Option<&str>,
    set: Vec<String>,
    interval_s: f64,
    route_text: Option<&str>,
    route_path: Option<&str>,
    route_csv: bool,
) -> PyResult<RunOutput> {
    use motodyn::rider::SpeedTrace;
    let trace = match cycle_csv {
        Some(text) => SpeedTrace::from_csv_file(std::path::Path::new(cycle), text),
        None => SpeedTrace::builtin(cycle).ok_or_else(|| SpeedTrace::not_found(cycle)),
    }
    .map_err(|e| ScenarioError::new_err(e.to_string()))?;
    if !(interval_s.is_finite() && interval_s > 0.0 && interval_s <= 10.0) {
        return Err(ScenarioError::new_err(format!(
            "interval_s = {interval_s}: expected an interval in (0, 10] s"
        )));
    }
    let mut sc = load(preset, toml_text, table.as_ref(), toml_path, &set)?;
    // the trace's grade column is the road: it cannot also have another
    if let Some(problem) = trace.road_conflict(
        route_text.map(|_| "route="),
        sc.sections.route.is_some(),
        sc.params.body.grade_deg,
    ) {
        return Err(ScenarioError::new_err(problem));
    }
    if let Some(text) = route_text {
        with_route(&mut sc, text, route_path, route_csv, &set)?;
    }
    let vehicle = motodyn::cycle::follower_vehicle(&sc, &trace)
        .map_err(|e| ScenarioError::new_err(e.to_string()))?;
    let opts = motodyn::cycle::ride_options(&sc, &trace, interval_s);
    let v = &vehicle;
    simulate(py, &sc, v, &opts, |samples, summary| {
        motodyn::cycle::CycleReport::from_run(v, samples, summary)
            .map(|r| serde_json::to_string(&r).expect("the report serialises"))
    })
}

/// The suitable-speed advice of `motodyn advise` as JSON; with a route (`route_text`, CSV when
/// `route_csv`), the advice along it as `advise --route` gives it (`route_advice.json`): a point
/// every `step_m` up to `to_m` (default: 100 m past the last segment's start), braking with ABS
/// when `abs`.
#[pyfunction]
#[pyo3(signature = (preset=None, toml_text=None, table=None, toml_path=None, set=Vec::new(), sight_distances_m=vec![50.0, 100.0, 150.0], route_text=None, route_path=None, route_csv=false, step_m=None, to_m=None, abs=false))]
#[allow(clippy::too_many_arguments)]
fn advise(
    py: Python<'_>,
    preset: Option<&str>,
    toml_text: Option<&str>,
    table: Option<Bound<'_, PyAny>>,
    toml_path: Option<&str>,
    set: Vec<String>,
    sight_distances_m: Vec<f64>,
    route_text: Option<&str>,
    route_path: Option<&str>,
    route_csv: bool,
    step_m: Option<f64>,
    to_m: Option<f64>,
    abs: bool,
) -> PyResult<String> {
    let mut sc = load(preset, toml_text, table.as_ref(), toml_path, &set)?;
    if let Some(d) = sight_distances_m
        .iter()
        .find(|d| !(d.is_finite() && **d > 0.0 && **d <= 10_000.0))
    {
        return Err(ScenarioError::new_err(format!(
            "sight_distances_m: {d}: expected distances in (0, 10000] m"
        )));
    }
    // without a route argument, a scenario with [[route.segment]] is advised along its route
    if route_text.is_none() && sc.sections.route.is_none() {
        // the options of a route advice, without a route
        if let Some(problem) = motodyn_studies::advise::route_options_problem(
            &[
                (step_m.is_some(), "step_m"),
                (to_m.is_some(), "to_m"),
                (abs, "abs"),
            ],
            "route=",
        ) {
            return Err(ScenarioError::new_err(problem));
        }
        let advice = interruptible(
            py,
            |stop| {
                motodyn_studies::advise::advise_until(&sc.params, &sc.run, &sight_distances_m, stop)
            },
            || Ok(()),
        )?
        .map_err(|e| SimulationError::new_err(e.to_string()))?
        .expect("only an interrupt stops the advice, and it raised");
        return Ok(serde_json::to_string(&advice).expect("advice serialises"));
    }
    if let Some(text) = route_text {
        with_route(&mut sc, text, route_path, route_csv, &set)?;
    }
    let route = sc.setup().route.expect("a route was set");
    let to = to_m.unwrap_or_else(|| route.default_end_m());
    let step_m = step_m.unwrap_or(motodyn_studies::advise::DEFAULT_STEP_M);
    if let Some(problem) =
        motodyn_studies::advise::route_span_problem(step_m, to, "step_m =", "to_m =")
    {
        return Err(ScenarioError::new_err(problem));
    }
    let advice = interruptible(
        py,
        |stop| {
            let question = motodyn_studies::advise::RouteQuestion {
                sight_m: &sight_distances_m,
                step_m,
                to_m: to,
                abs,
            };
            motodyn_studies::advise::advise_route_until(
                &sc.params, &route, &question, &sc.run, stop,
            )
        },
        || Ok(()),
    )?
    .map_err(|e| SimulationError::new_err(e.to_string()))?
    .expect("only an interrupt stops the advice, and it raised");
    Ok(serde_json::to_string(&advice).expect("the route advice serialises"))
}

/// Calibrate parameters as `motodyn fit` does: `params` as `--param` (`KEY=LO:HI[:START]`),
/// `targets` as `--target` (`FIELD=VALUE`), a measured trace (`trace_csv`, the CSV text of the
/// file named `trace_name`); returns `fit.json` as JSON text. Ctrl-C stops it.
#[pyfunction]
#[pyo3(signature = (params, targets=Vec::new(), trace_csv=None, trace_name=None, preset=None, toml_text=None, table=None, toml_path=None, set=Vec::new()))]
#[allow(clippy::too_many_arguments)]
fn fit(
    py: Python<'_>,
    params: Vec<String>,
    targets: Vec<String>,
    trace_csv: Option<&str>,
    trace_name: Option<&str>,
    preset: Option<&str>,
    toml_text: Option<&str>,
    table: Option<Bound<'_, PyAny>>,
    toml_path: Option<&str>,
    set: Vec<String>,
) -> PyResult<String> {
    use motodyn_studies::fit::{problem_line, FitProblem};
    // the scenario's own problems as `run` reports them, before the fit's
    load(preset, toml_text, table.as_ref(), toml_path, &set)?;
    let scenario = match (toml_text, &table, preset) {
        (Some(text), _, _) => text.to_string(),
        (None, Some(dict), _) => {
            let t = dict_table(dict).map_err(ScenarioError::new_err)?;
            toml::to_string(&t).map_err(|e| ScenarioError::new_err(format!("{DICT}: {e}")))?
        }
        (None, None, name) => format!(
            "format = {}\npreset = {}\n",
            scenario::FORMAT_VERSION,
            toml::Value::String(name.unwrap_or_default().to_string())
        ),
    };
    // the problems named after the Python arguments, not the command line's flags
    let named = |mut e: motodyn::error::ParamError| {
        for (flag, name) in [
            ("--param", "params"),
            ("--target", "targets"),
            ("--trace", "trace"),
        ] {
            if let Some(rest) = e.key.strip_prefix(flag) {
                e.key = format!("{name}{rest}");
            }
        }
        e.expected = e.expected.replace(
            "--target FIELD=VALUE or a --trace FILE",
            "targets= or a trace=",
        );
        problem_line(&e)
    };
    let trace_name = motodyn::error::printable(trace_name.unwrap_or("trace"));
    let problem = FitProblem::read(
        scenario,
        set,
        &params,
        &targets,
        trace_csv.map(|text| (text, trace_name.as_str())),
    )
    .map_err(|errors| {
        let lines: Vec<String> = errors.into_iter().map(named).collect();
        ScenarioError::new_err(lines.join("\n"))
    })?;
    let result = interruptible(py, |stop| problem.solve_until(stop), || Ok(()))?
        .map_err(|e| {
            let lines: Vec<String> = e.0.into_iter().map(named).collect();
            ScenarioError::new_err(lines.join("\n"))
        })?
        .expect("only an interrupt stops the fit, and it raised");
    Ok(serde_json::to_string(&result.report()).expect("the fit serialises"))
}

/// The built-in presets: `(name, description, sources)`, the sources being the citation
/// lines of each preset file's header (`motodyn presets`).
#[pyfunction]
fn presets() -> Vec<(&'static str, &'static str, Vec<String>)> {
    scenario::PRESET_FILES
        .iter()
        .map(|p| (p.0, p.1, motodyn::presets::sources(p.0).unwrap_or_default()))
        .collect()
}

/// Every parameter of a scenario and its run options, as the TOML text of `parameters.toml`
/// (what `run` would simulate), without running it.
#[pyfunction]
#[pyo3(signature = (preset=None, toml_text=None, table=None, toml_path=None, set=Vec::new()))]
fn parameters(
    preset: Option<&str>,
    toml_text: Option<&str>,
    table: Option<Bound<'_, PyAny>>,
    toml_path: Option<&str>,
    set: Vec<String>,
) -> PyResult<String> {
    let sc = load(preset, toml_text, table.as_ref(), toml_path, &set)?;
    toml::to_string(&sc.to_table()).map_err(|e| ScenarioError::new_err(format!("parameters: {e}")))
}

/// The JSON Schema of scenario files (`motodyn schema`), as JSON text.
#[pyfunction]
fn schema() -> String {
    serde_json::to_string(&scenario::schema::json_schema()).expect("the schema serialises")
}

/// Shard `shard` of `shards` of a sweep file's cases (`motodyn sweep --shard I/N`): the CSV
/// header and the rows (strings, exactly as `sweep.csv` writes them). Base scenarios named
/// by path are read relative to `base_dir`. Problems are placed `SPEC_PATH:LINE:COLUMN:` (the
/// file's path, or `sweep` for text), as `motodyn sweep` places them; with `placed = false`
/// (TOML made from a dict, whose lines the user never saw) they are `SPEC_PATH: …`. While it
/// runs, Ctrl-C stops it (`KeyboardInterrupt`) and `progress(done, total)` is called, on this
/// thread, every 50 ms that the count rose; an exception of `progress` stops it and is raised.
#[pyfunction]
#[pyo3(signature = (spec_text, base_dir=".".to_string(), shard=0, shards=1, spec_path=None, placed=true, progress=None))]
#[allow(clippy::too_many_arguments)]
fn sweep_rows(
    py: Python<'_>,
    spec_text: &str,
    base_dir: String,
    shard: usize,
    shards: usize,
    spec_path: Option<&str>,
    placed: bool,
    progress: Option<Py<PyAny>>,
) -> PyResult<(Vec<String>, Vec<Vec<String>>)> {
    if shards == 0 || shard >= shards {
        return Err(ScenarioError::new_err(format!(
            "shard {shard} of {shards}: expected 0 <= shard < shards"
        )));
    }
    let base = std::path::PathBuf::from(base_dir);
    let sweep = motodyn_studies::sweep::Sweep::parse(spec_text, |name| {
        std::fs::read_to_string(base.join(name)).map_err(|e| format!("{name}: cannot read: {e}"))
    })
    .map_err(|e| {
        let source = motodyn::error::printable(spec_path.unwrap_or("sweep"));
        ScenarioError::new_err(if placed {
            e.located(&source, |_| String::new())
        } else {
            e.lines(|p| format!("{source}: {}", p.message())).join("\n")
        })
    })?;
    let indices = sweep.shard(shard, shards);
    let total = indices.len();
    // the cases run on rayon's pool while this thread, the interpreter's, checks its signals
    // and reports the rising count (`interruptible`)
    let done = AtomicUsize::new(0);
    let mut reported = 0;
    let results = interruptible(
        py,
        |stop| {
            sweep.run_until(
                &indices,
                |n| {
                    done.fetch_max(n, Ordering::SeqCst);
                },
                stop,
            )
        },
        || {
            let n = done.load(Ordering::SeqCst);
            let called = match &progress {
                Some(f) if n > reported => f.call1(py, (n, total)).map(drop),
                _ => Ok(()),
            };
            reported = reported.max(n);
            called
        },
    )?;
    let results = results.expect("only an exception stops the sweep");
    let rows = results.iter().map(|r| sweep.row(r)).collect();
    Ok((sweep.header(), rows))
}

/// The value of an override `set={key: value}` as the TOML text of `--set key=value`, by the
/// rules of a scenario dict's values ([`dict_table`]: NumPy's scalars and arrays, NaN as `nan`).
#[pyfunction]
fn toml_value(value: &Bound<'_, PyAny>, key: &str) -> PyResult<String> {
    dict_value(value, key, "set")
        .map(|v| v.to_string())
        .map_err(ScenarioError::new_err)
}

/// A dict (a sweep's, as a scenario dict is read: [`dict_table`]) as TOML text.
#[pyfunction]
fn dict_toml(dict: &Bound<'_, PyAny>) -> PyResult<String> {
    let table =
        dict_table(dict).map_err(|e| ScenarioError::new_err(e.replacen(DICT, "sweep dict", 1)))?;
    toml::to_string(&table).map_err(|e| ScenarioError::new_err(format!("sweep dict: {e}")))
}

/// The Rust side of the `motodyn` Python package.
#[pymodule]
fn _motodyn(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(cycle, m)?)?;
    m.add_function(wrap_pyfunction!(advise, m)?)?;
    m.add_function(wrap_pyfunction!(fit, m)?)?;
    m.add_function(wrap_pyfunction!(presets, m)?)?;
    m.add_function(wrap_pyfunction!(schema, m)?)?;
    m.add_function(wrap_pyfunction!(parameters, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_rows, m)?)?;
    m.add_function(wrap_pyfunction!(dict_toml, m)?)?;
    m.add_function(wrap_pyfunction!(toml_value, m)?)?;
    m.add("ScenarioError", m.py().get_type::<ScenarioError>())?;
    m.add("SimulationError", m.py().get_type::<SimulationError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
