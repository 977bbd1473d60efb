//! `motodyn run` and `motodyn validate`.

use crate::csv_thread::CsvThread;
use crate::files::Staging;
use crate::CliError;
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use motodyn::error::ParamErrors;
use motodyn::output::{summary_table, TimeSeriesWriter};
use motodyn::scenario::{self, Scenario};
use motodyn::simulate::simulate_streaming_until;
use std::fs;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

#[derive(Args)]
pub struct RunArgs {
    #[command(flatten)]
    vehicle: VehicleArgs,
    #[command(flatten)]
    output: OutputArgs,
    /// Largest time series the run may write, MB (estimated before the run; default 1000).
    #[arg(long, default_value_t = DEFAULT_MAX_OUTPUT_MB)]
    max_output_mb: f64,
    /// Print where the run's wall time went, phase by phase, to stderr.
    #[arg(long)]
    timings: bool,
    /// The road: a route file, CSV (distance_m, surface, grade_percent or elevation_m,
    /// curve_radius_m, speed_limit_km_per_h, friction_scale) or TOML ([[route.segment]]);
    /// replaces the scenario's surface, grade and route.
    #[arg(long, value_name = "FILE")]
    route: Option<PathBuf>,
    /// The look-ahead rider rides the route (--route FILE, or the scenario's own
    /// [[route.segment]] road): cruising, slowing for curves, speed limits and the sight
    /// distance at a comfortable deceleration ([look_ahead] keys).
    #[arg(long)]
    look_ahead: bool,
    /// With --look-ahead: end the ride when the centre of gravity reaches this distance, m
    /// (default: 100 m past the last segment's start).
    #[arg(long, requires = "look_ahead", allow_negative_numbers = true)]
    to: Option<f64>,
}

/// Read a route file (`--route`) into the scenario: CSV by its extension, TOML otherwise.
/// Refused with a surface or a grade given on the command line (the route sets them).
pub fn apply_route(sc: &mut Scenario, path: &Path, overrides: &[String]) -> Result<(), CliError> {
    if let Some(key) = scenario::sections::route_conflict(overrides) {
        return Err(CliError::Input(format!(
            "--route {} with {key}: the route sets the surface and the grade of every segment; give them in the route file",
            path.display(),
        )));
    }
    let text = read_text(path, "route files are UTF-8 CSV or TOML")?;
    let name = path.display().to_string();
    let spec = scenario::sections::read_route(&text, is_csv(path), &sc.params.surface)
        .map_err(|e| CliError::Input(describe(&e, &[], &name)))?;
    sc.sections.route = Some(spec);
    Ok(())
}

/// The vehicle of a run: a scenario file or a preset, overrides and shorthands (shared by
/// `run` and `cycle`).
#[derive(Args)]
pub struct VehicleArgs {
    /// Scenario file (TOML); without it, --preset is used.
    pub scenario: Option<PathBuf>,
    /// Built-in preset (see `motodyn presets`) when no scenario file is given.
    #[arg(long, conflicts_with = "scenario")]
    pub preset: Option<String>,
    /// Override any parameter with the key names of the scenario files, e.g.
    /// --set body.mass_kg=200, or one item of a list by its index from 0, e.g.
    /// --set rider.phase[1].brake_front=0.5 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    #[command(flatten)]
    pub shorthands: Shorthands,
}

/// Where a run writes (shared by `run` and `cycle`).
#[derive(Args)]
pub struct OutputArgs {
    /// Output directory (created; must be empty or absent unless --force).
    #[arg(long)]
    pub out: PathBuf,
    /// Overwrite the files motodyn writes in an existing, non-empty output directory.
    #[arg(long)]
    pub force: bool,
    /// Do not draw the figures.
    #[arg(long)]
    pub no_plots: bool,
}

/// Flags that are shorthands for scenario keys, shared by `run`, `advise` and `fit`.
#[derive(Args, Default)]
pub struct Shorthands {
    /// Road surface: dry, wet, snow or ice (same as --set surface=NAME).
    #[arg(long)]
    surface: Option<String>,
    /// Simulated time, s (same as --set run.duration_s=...).
    #[arg(long, allow_negative_numbers = true)]
    duration: Option<f64>,
    /// Relative tolerance of the integrator (same as --set run.rtol=...).
    #[arg(long, allow_negative_numbers = true)]
    rtol: Option<f64>,
    /// Integration method: rodas4 (the default) or rodas5p (same as --set run.method=...).
    #[arg(long)]
    method: Option<String>,
    /// Drive layout: differential, rear or front (same as --set layout=...).
    #[arg(long)]
    layout: Option<String>,
    /// Initial condition: paper or rest (same as --set initial_condition=...).
    #[arg(long)]
    initial_condition: Option<String>,
}

impl Shorthands {
    /// The overrides the flags stand for, and the flags used (for messages).
    pub fn overrides(&self) -> (Vec<String>, Vec<&'static str>) {
        let mut overrides = Vec::new();
        let mut flags = Vec::new();
        let quoted = |s: &Option<String>| s.as_ref().map(|s| format!("{s:?}"));
        let number = |d: Option<f64>| d.map(|d| format!("{d:?}"));
        for (flag, key, v) in [
            ("--surface", "surface", quoted(&self.surface)),
            ("--duration", "run.duration_s", number(self.duration)),
            ("--rtol", "run.rtol", number(self.rtol)),
            ("--method", "run.method", quoted(&self.method)),
            ("--layout", "layout", quoted(&self.layout)),
            (
                "--initial-condition",
                "initial_condition",
                quoted(&self.initial_condition),
            ),
        ] {
            if let Some(v) = v {
                overrides.push(format!("{key}={v}"));
                flags.push(flag);
            }
        }
        (overrides, flags)
    }
}

/// A scenario file or a preset, with the overrides: the scenario and where it came from
/// (`FILE` or `preset NAME`, for messages). Neither is an error that lists the presets.
pub fn load_scenario(
    file: Option<&Path>,
    preset: Option<&str>,
    overrides: &[String],
    flags: &[&str],
) -> Result<(Scenario, String), CliError> {
    let (res, source) = match (file, preset) {
        (Some(path), _) => {
            let text = read_file(path)?;
            let res = scenario::parse(&text, overrides);
            if res.is_err() {
                if let Some(e) = misplaced(path, &text) {
                    return Err(e);
                }
            }
            (res, path.display().to_string())
        }
        (None, Some(name)) => (
            scenario::from_preset(name, overrides),
            format!("preset {name}"),
        ),
        (None, None) => {
            let names: Vec<&str> = scenario::PRESET_FILES.iter().map(|p| p.0).collect();
            return Err(CliError::Input(format!(
                "no scenario: give a scenario file (FILE.toml) or --preset NAME, one of {} (`motodyn presets` describes them)",
                names.join(", ")
            )));
        }
    };
    match res {
        Ok(s) => Ok((s, source)),
        Err(e) => Err(CliError::Input(describe(&e, flags, &source))),
    }
}

/// A sweep, a route or a drive cycle given where a scenario goes (`text`, the file at `path`,
/// which does not parse as a scenario): the error that says what it is and which command
/// takes it, instead of its keys listed as unknown.
pub fn misplaced(path: &Path, text: &str) -> Option<CliError> {
    let shown = path.display();
    let hint = match FileKind::of(path, text) {
        FileKind::Sweep => format!(
            "{shown} is a sweep file (it has [axes] or [base]): run it with `motodyn sweep {shown} --out DIR`"
        ),
        FileKind::Route => format!(
            "{shown} is a route file: give it with --route {shown} (and a scenario or --preset for the vehicle)"
        ),
        FileKind::Cycle => format!(
            "{shown} is a drive cycle: ride it with `motodyn cycle {shown} --preset NAME` (or a scenario file)"
        ),
        FileKind::Scenario => return None,
    };
    Some(CliError::Input(hint))
}

/// Default limit of `--max-output-mb`: a 20 s run writes under 1 MB; 1000 MB is a 10 000 s run
/// at the default 0.01 s interval (issue 11, item 8).
pub const DEFAULT_MAX_OUTPUT_MB: f64 = 1000.0;

/// Bytes per value of a CSV row, measured on the paper runs (417 bytes for 30 columns).
const BYTES_PER_VALUE: f64 = 14.0;

/// The time series a run would write, MB: rows × columns × bytes per value.
pub fn estimated_output_mb(duration_s: f64, interval_s: f64, columns: usize) -> f64 {
    let rows = (duration_s / interval_s).floor() + 2.0;
    rows * columns as f64 * BYTES_PER_VALUE / 1e6
}

/// Flags that are shorthands for keys, for error messages.
const FLAG_KEYS: [(&str, &str); 6] = [
    ("--surface", "surface"),
    ("--duration", "run.duration_s"),
    ("--rtol", "run.rtol"),
    ("--method", "run.method"),
    ("--layout", "layout"),
    ("--initial-condition", "initial_condition"),
];

/// The problems located in `source`, each naming the flag it came from, if any.
pub fn describe(errors: &ParamErrors, flags_used: &[&str], source: &str) -> String {
    errors.located(source, |e| {
        FLAG_KEYS
            .iter()
            .find(|(f, k)| *k == e.key && flags_used.contains(f))
            .map(|(f, _)| format!(" (from {f})"))
            .unwrap_or_default()
    })
}

/// Every parameter of a run and its run options, as a scenario file that reproduces it
/// exactly (`motodyn run parameters.toml` gives the same rows).
pub fn parameters_toml(sc: &Scenario) -> Result<String, CliError> {
    let body = toml::to_string(&sc.to_table()).map_err(|e| CliError::Input(e.to_string()))?;
    Ok(format!(
        "# every parameter of this run, with its run options: `motodyn run` on this file\n\
         # reproduces it exactly\nformat = {}\n{body}",
        scenario::FORMAT_VERSION
    ))
}

/// A scenario (or sweep) file as text.
pub fn read_file(path: &Path) -> Result<String, CliError> {
    read_text(path, "scenario and sweep files are UTF-8 TOML")
}

/// A text file; `kind` says what such files are when this one is not UTF-8.
pub fn read_text(path: &Path, kind: &str) -> Result<String, CliError> {
    let bytes = fs::read(path)
        .map_err(|e| CliError::Input(format!("{}: cannot read: {e}", path.display())))?;
    String::from_utf8(bytes).map_err(|e| {
        CliError::Input(format!(
            "{}: not UTF-8 text (invalid byte at offset {}); {kind}",
            path.display(),
            e.utf8_error().valid_up_to()
        ))
    })
}

fn load(a: &RunArgs) -> Result<(Scenario, String), CliError> {
    let (mut overrides, flags) = a.vehicle.shorthands.overrides();
    overrides.extend(a.vehicle.set.iter().cloned());
    let (sc, _) = load_scenario(
        a.vehicle.scenario.as_deref(),
        a.vehicle.preset.as_deref(),
        &overrides,
        &flags,
    )?;
    let label = match (&a.vehicle.scenario, &a.vehicle.preset) {
        (Some(path), _) => path.file_stem().map_or("scenario".into(), |s| {
            motodyn::error::printable(&s.to_string_lossy())
        }),
        (None, Some(name)) => motodyn::error::printable(name),
        (None, None) => unreachable!("load_scenario refuses it"),
    };
    Ok((sc, label))
}

/// Whether `path` names a CSV file (by its extension, in any case).
fn is_csv(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"))
}

/// What `motodyn validate` checks a file as (`--kind`; `None`: told from its content by
/// [`FileKind::of`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum FileKind {
    /// A scenario (TOML).
    Scenario,
    /// A sweep file (TOML with [axes]).
    Sweep,
    /// A route (CSV, or TOML with [[route.segment]] tables).
    Route,
    /// A drive cycle (CSV with time_s and speed_km_per_h).
    Cycle,
}

impl FileKind {
    fn name(self) -> &'static str {
        match self {
            FileKind::Scenario => "scenario",
            FileKind::Sweep => "sweep",
            FileKind::Route => "route",
            FileKind::Cycle => "drive cycle",
        }
    }

    /// The kind of `text` (the file at `path`): a CSV with a `time_s` column is a drive cycle,
    /// another CSV a route; TOML with `axes` or `base` at the top is a sweep, TOML holding only
    /// `route` a route, anything else (TOML that does not parse too) a scenario.
    fn of(path: &Path, text: &str) -> FileKind {
        if is_csv(path) {
            let header = text.lines().find(|l| !l.trim().is_empty()).unwrap_or("");
            let trace = header
                .split(',')
                .any(|c| c.trim().trim_matches('"') == "time_s");
            return if trace {
                FileKind::Cycle
            } else {
                FileKind::Route
            };
        }
        match text.parse::<toml::Table>() {
            Ok(t) if t.contains_key("axes") || t.contains_key("base") => FileKind::Sweep,
            Ok(t) if t.len() == 1 && t.contains_key("route") => FileKind::Route,
            _ => FileKind::Scenario,
        }
    }
}

/// The problems of a file as `validate` reports them: their count, then a line each.
fn problems(n: usize, lines: String) -> CliError {
    CliError::Input(format!(
        "{n} problem{} found\n{lines}",
        if n == 1 { "" } else { "s" }
    ))
}

/// Check the file at `path` as a file of `kind` (`None`: told from its content).
pub fn validate(path: &Path, set: &[String], kind: Option<FileKind>) -> Result<(), CliError> {
    let text = read_file(path)?;
    let shown = path.display().to_string();
    let kind = kind.unwrap_or_else(|| FileKind::of(path, &text));
    if !set.is_empty() && kind != FileKind::Scenario {
        return Err(CliError::Input(format!(
            "--set {}: expected a scenario file to override ({shown} is a {} file)",
            set[0],
            kind.name()
        )));
    }
    match kind {
        FileKind::Sweep => {
            let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
            let sweep = motodyn_studies::sweep::Sweep::parse(&text, |p| {
                let file = dir.join(p);
                std::fs::read_to_string(&file).map_err(|e| format!("{}: {e}", file.display()))
            })
            .map_err(|e| problems(e.0.len(), e.located(&shown, |_| String::new())))?;
            let axes: Vec<&str> = sweep.axes.iter().map(|a| a.0.as_str()).collect();
            println!(
                "{shown}: ok (a sweep of {} cases over {})",
                sweep.len(),
                axes.join(" × ")
            );
        }
        FileKind::Route => {
            let dry = motodyn::road::Surface::named("dry").expect("dry is a surface");
            let route = scenario::sections::read_route(&text, is_csv(path), &dry)
                .map_err(|e| problems(e.0.len(), describe(&e, &[], &shown)))?;
            let last = route.segment.last().map_or(0.0, |s| s.start_m);
            let curves = route
                .segment
                .iter()
                .filter(|s| s.curve_radius_m.is_some())
                .count();
            println!(
                "{shown}: ok (a route of {} segments from 0 to {} m, {curves} of them curves)",
                route.segment.len(),
                motodyn::error::num(last)
            );
        }
        FileKind::Cycle => {
            let trace = motodyn::rider::SpeedTrace::from_csv_file(path, &text)
                .map_err(|e| problems(1, e.to_string()))?;
            let top = trace.points().map(|p| p.1).fold(0.0, f64::max) * 3.6;
            println!(
                "{shown}: ok (a drive cycle of {} points over {} s, up to {} km/h{})",
                trace.points().count(),
                motodyn::error::num(trace.duration_s()),
                motodyn::error::num((top * 10.0).round() / 10.0),
                if trace.has_grade() {
                    ", with grades"
                } else {
                    ""
                }
            );
        }
        FileKind::Scenario => match scenario::parse(&text, set) {
            Ok(s) => {
                let road = s.road_name();
                let rider = match &s.sections.rider {
                    Some(r) => format!(", a rider schedule of {} phases", r.phase.len()),
                    None => String::new(),
                };
                println!(
                    "{shown}: ok ({} on {road}, {} layout{rider}, {} s)",
                    match s.params.powertrain {
                        motodyn::vehicle::PowertrainKind::Icem => "ICEM",
                        motodyn::vehicle::PowertrainKind::Em => "EM",
                    },
                    s.params.layout.name(),
                    s.run.duration_s
                );
            }
            Err(e) => return Err(problems(e.0.len(), describe(&e, &[], &shown))),
        },
    }
    Ok(())
}

fn progress(duration_s: f64) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(
        Some((duration_s * 1000.0) as u64),
        ProgressDrawTarget::hidden(),
    );
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {msg} simulated, ETA {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar
}

pub fn run(a: &RunArgs) -> Result<(), CliError> {
    if a.timings {
        crate::timings::enable();
    }
    let (mut sc, label) = load(a)?;
    crate::timings::mark("scenario read and checked");
    if let Some(path) = &a.route {
        let mut overrides = a.vehicle.shorthands.overrides().0;
        overrides.extend(a.vehicle.set.iter().cloned());
        apply_route(&mut sc, path, &overrides)?;
    }
    let mut setup = sc.setup();
    let mut plan = None;
    if a.look_ahead {
        let names = motodyn::rider::look_ahead::RideOptionNames {
            ride: "--look-ahead",
            to: "--to",
            route: "--route FILE",
        };
        let (route, to) = motodyn::rider::look_ahead::ride_span(setup.route.as_ref(), a.to, names)
            .map_err(CliError::Input)?;
        let (rp, rider) =
            motodyn::rider::look_ahead::rider_for(&route, &sc.params, Some(to), &sc.run);
        setup.rider = rider;
        plan = Some(rp);
    }
    let vehicle = motodyn::vehicle::Vehicle::build(&sc.params, setup)
        .map_err(|e| CliError::Input(describe(&e, &[], "scenario")))?;
    if !(a.max_output_mb.is_finite() && a.max_output_mb > 0.0) {
        return Err(CliError::Input(format!(
            "--max-output-mb {}: expected a size in MB > 0",
            a.max_output_mb
        )));
    }
    let estimate = estimated_output_mb(
        sc.run.duration_s,
        sc.run.output_interval_s,
        motodyn::output::columns(sc.params.powertrain).len(),
    );
    if estimate > a.max_output_mb {
        return Err(CliError::Input(format!(
            "the time series would be about {estimate:.0} MB (run.duration_s = {} s at run.output_interval_s = {} s), \
             above the limit of {} MB: raise run.output_interval_s, or allow it with --max-output-mb {:.0}",
            sc.run.duration_s,
            sc.run.output_interval_s,
            a.max_output_mb,
            estimate.ceil() + 1.0
        )));
    }
    crate::timings::mark("vehicle built");
    let staging = Staging::new(&a.output.out, a.output.force)?;
    crate::timings::mark("output directory locked and staged");
    let result = (|| -> Result<Option<String>, CliError> {
        let io =
            |e: std::io::Error| CliError::Input(format!("--out {}: {e}", a.output.out.display()));
        let file = fs::File::create(staging.path("timeseries.csv")).map_err(io)?;
        let header = TimeSeriesWriter::new(sc.params.powertrain, BufWriter::new(file))
            .map_err(|e| CliError::Input(e.to_string()))?;
        // the rows are formatted on a second core while the solver computes the next ones
        let mut writer = CsvThread::spawn(header).map_err(|e| CliError::Input(e.to_string()))?;
        let total_rows = (sc.run.duration_s / sc.run.output_interval_s).ceil() as usize + 1;
        let stride = total_rows.div_ceil(20_000).max(1);
        // the rows the figures keep, allocated once (grown by doubling, the 2001 rows of a
        // 20 s run were three moves of up to 1.1 MB by `mremap`)
        let mut rows = Vec::with_capacity(if a.output.no_plots {
            0
        } else {
            total_rows.div_ceil(stride) + 1
        });
        let mut n_rows = 0usize;
        let mut last_row = None;
        let bar = progress(sc.run.duration_s);
        let start = Instant::now();
        let mut shown = false;
        crate::timings::mark("CSV started on its thread");
        let outcome = simulate_streaming_until(&vehicle, &sc.run, |s| {
            // a write error (a full disk) stops the run within the rows in flight; the
            // error itself comes from `finish`
            if writer.write(s).is_err() {
                return false;
            }
            // figures need at most ~20 000 points: keep every `stride`-th row so that a long
            // run streams to disk without holding its rows in memory
            last_row = Some(*s);
            if !a.output.no_plots && (n_rows.is_multiple_of(stride) || s.t >= sc.run.duration_s) {
                rows.push(*s);
            }
            n_rows += 1;
            // the bar appears after a second of work; until then the rows cost one clock
            // read per 256 of them, not a formatted message each (docs/performance.md)
            if !shown && n_rows.is_multiple_of(256) && start.elapsed() > Duration::from_secs(1) {
                bar.set_draw_target(ProgressDrawTarget::stderr());
                shown = true;
            }
            if shown && n_rows.is_multiple_of(16) {
                bar.set_position((s.t * 1000.0) as u64);
                bar.set_message(format!("{:.1} s", s.t));
            }
            true
        });
        crate::timings::mark("solve, rows and CSV (2 threads)");
        bar.finish_and_clear();
        writer.finish().map_err(io)?;
        crate::timings::mark("the CSV's last rows written");
        let (summary, failure) = match outcome {
            Ok(s) => (s, None),
            Err(b) => {
                let (e, s) = *b;
                (s, Some(e))
            }
        };
        let last = last_row.map(|s: motodyn::simulate::Sample| {
            let o = s.obs;
            serde_json::json!({
                "time_s": s.t,
                "speed_km_per_h": motodyn::units::m_s_to_km_h(o.vx_m_s),
                "wheel_speed_front_rad_per_s": o.omega_front,
                "wheel_speed_rear_rad_per_s": o.omega_rear,
                "prime_mover_speed_rpm": motodyn::units::rad_s_to_rpm(o.prime_speed),
                "slip_front": o.slip_front,
                "slip_rear": o.slip_rear,
            })
        });
        let mut value = serde_json::json!({
            "scenario": label,
            "powertrain": sc.params.powertrain,
            "surface": sc.road_name(),
            "layout": sc.params.layout.name(),
            "initial_condition": sc.params.initial_condition.name(),
            "rtol": sc.run.rtol,
            "method": sc.run.method,
            "output_interval_s": sc.run.output_interval_s,
        });
        if let (Some(obj), serde_json::Value::Object(s)) = (
            value.as_object_mut(),
            serde_json::to_value(&summary).expect("summary serialises"),
        ) {
            obj.extend(s);
            if let Some(rp) = &plan {
                let stretches: Vec<serde_json::Value> = rp
                    .stretches
                    .iter()
                    .map(|st| {
                        serde_json::json!({
                            "start_m": st.start_m.max(f64::MIN).is_finite().then_some(st.start_m),
                            "planned_speed_km_per_h": motodyn::units::m_s_to_km_h(st.speed_m_s),
                            "set_by": st.limit.name(),
                        })
                    })
                    .collect();
                obj.insert("route_plan".into(), serde_json::Value::Array(stretches));
            }
            if let Some(sp) = vehicle.rider.surprise {
                // where the centre of gravity came to rest (the run starts at 0), against the
                // obstacle
                let stopped_at = Some(summary.distance_m);
                obj.insert(
                    "obstacle".into(),
                    serde_json::json!({
                        "position_m": sp.obstacle_m,
                        "seen_at_m": sp.seen_at_m,
                        "reaction_time_s": sp.reaction_s,
                        "stopped": summary.final_speed_km_per_h < 0.5 && summary.slide.is_none(),
                        "stopped_at_m": stopped_at,
                        "clearance_m": stopped_at.map(|x| sp.obstacle_m - x),
                    }),
                );
            }
            if let Some(e) = &failure {
                obj.insert(
                    "failure".into(),
                    serde_json::json!({ "error": e.to_string(), "time_s": e.time_s(), "last_row": last }),
                );
            }
        }
        let json = serde_json::to_string_pretty(&value).expect("JSON") + "\n";
        staging.write("summary.json", json.as_bytes())?;
        staging.write("parameters.toml", parameters_toml(&sc)?.as_bytes())?;
        crate::timings::mark("summary.json and parameters.toml");
        if !a.output.no_plots && !rows.is_empty() {
            motodyn_studies::plot::run_figures(&staging.dir, &[(String::new(), &rows)])
                .map_err(|e| CliError::Input(e.to_string()))?;
            if a.route.is_some() {
                let mut limits = Vec::new();
                if let Some(rp) = &plan {
                    // the plan over the distance ridden
                    let (x0, x1) = (
                        rows.first().map_or(0.0, |r| r.obs.x_m),
                        rows.last().map_or(0.0, |r| r.obs.x_m),
                    );
                    let pts = rp
                        .target
                        .points()
                        .filter(|p| p.0 >= x0 && p.0 <= x1)
                        .map(|(x, v)| (x, motodyn::units::m_s_to_km_h(v)))
                        .collect();
                    limits.push(("planned speed".to_string(), pts));
                }
                let x_end = rows.last().map_or(0.0, |r| r.obs.x_m);
                limits.extend(route_limits(&vehicle.route, &sc.params, x_end));
                motodyn_studies::plot::route_figures(&staging.dir, &rows, &limits)
                    .map_err(|e| CliError::Input(e.to_string()))?;
            }
            crate::timings::mark("figures");
        }
        println!(
            "{label} on {} ({} layout, {} start), {} s:",
            sc.road_name(),
            sc.params.layout.name(),
            sc.params.initial_condition.name(),
            sc.run.duration_s
        );
        print!("{}", summary_table(&summary));
        Ok(failure.map(|e| {
            format!(
                "{e}; rows up to t = {} s kept in timeseries.csv, summary.json has \"complete\": false",
                summary.simulated_s
            )
        }))
    })();
    finish_staged(staging, result, &a.output.out)
}
/// The speed limits and the grip-limited curve speeds `√(μ·g·R)` of a route as step lines
/// over distance, km/h (for the route figure; none where there is none).
pub fn route_limits(
    route: &motodyn::road::Route,
    p: &motodyn::vehicle::ModelParams,
    x_end: f64,
) -> Vec<(String, Vec<(f64, f64)>)> {
    let mut limit = Vec::new();
    let mut curve = Vec::new();
    for (i, s) in route.segments().iter().enumerate() {
        let (x0, x1) = (s.start_m.max(0.0), route.next_start(i).min(x_end));
        if x1 <= x0 {
            continue;
        }
        let mu = s.peak_friction;
        let vc = motodyn::rider::look_ahead::curve_speed(
            s.curvature_per_m,
            1.0,
            mu,
            p.body.gravity_m_s2,
        );
        for (v, out) in [(s.speed_limit_m_s, &mut limit), (vc, &mut curve)] {
            if v.is_finite() {
                let v = motodyn::units::m_s_to_km_h(v);
                out.extend([(x0, v), (x1, v), (x1, f64::NAN)]);
            }
        }
    }
    let mut out = Vec::new();
    if !limit.is_empty() {
        out.push(("speed limit".to_string(), limit));
    }
    if !curve.is_empty() {
        out.push(("curve's grip limit √(μgR)".to_string(), curve));
    }
    out
}

/// Commit the staged files of a run that went through (printing what was written; a
/// simulation failure after the rows were written is exit 1 with its message), or remove
/// them after an error.
pub fn finish_staged(
    staging: Staging,
    result: Result<Option<String>, CliError>,
    out: &Path,
) -> Result<(), CliError> {
    match result {
        Ok(failure) => {
            let files = staging.commit()?;
            crate::timings::mark("files moved into place");
            let names: Vec<String> = files
                .iter()
                .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
                .collect();
            println!("wrote {}: {}", out.display(), names.join(", "));
            match failure {
                None => Ok(()),
                Some(msg) => Err(CliError::Simulation(msg)),
            }
        }
        Err(e) => {
            staging.abort();
            Err(e)
        }
    }
}
