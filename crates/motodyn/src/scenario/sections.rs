//! The sections of format 2 that set up a vehicle beyond its parameters: the rider's
//! schedule (`[[rider.phase]]`), the route (`[[route.segment]]`) and the tire's force law
//! (`[tire_law]`, tagged by `kind`). Each is checked key by key against its reference (every
//! problem reported, with its `section.array[i].key`), then read into typed structs that
//! serialise back to the same text (`parameters.toml` of a run).

use super::{check_tree, err, resolve_surface, show, Keys};
use crate::chassis::tire::TireLaw;
use crate::error::{num, Check, ParamError};
use crate::rider::{Phase, Rider, Trigger};
use crate::road::{Part, RoadCondition, Route, Surface};
use crate::units::km_h_to_m_s;
use serde::{Deserialize, Serialize};
use toml::{Table, Value};

/// Sections that need `format = 2`.
pub const SECTIONS: [&str; 3] = ["rider", "route", "tire_law"];

/// Whether the drive is connected during a phase.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Drive {
    /// Clutch out: the powertrain drives the wheels.
    #[default]
    Connected,
    /// Clutch in: the wheels roll free of the powertrain.
    Disconnected,
}

/// One `[[rider.phase]]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhaseSpec {
    /// Start time, s (the first phase starts at 0 and may omit it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_s: Option<f64>,
    /// Start distance of the centre of gravity, m (instead of `start_s`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_m: Option<f64>,
    /// Throttle ∈ [0, 1].
    #[serde(default)]
    pub throttle: f64,
    /// Front brake level ∈ [0, 1] (fraction of `brakes.front_max_torque_n_m`).
    #[serde(default)]
    pub brake_front: f64,
    /// Rear brake level ∈ [0, 1].
    #[serde(default)]
    pub brake_rear: f64,
    /// Time for the brake levels to rise from 0, s.
    #[serde(default)]
    pub brake_ramp_s: f64,
    /// `connected` or `disconnected`.
    #[serde(default)]
    pub drive: Drive,
    /// Time to let a lever clutch in as the phase begins, s (0: at once).
    #[serde(default)]
    pub clutch_release_s: f64,
    /// The gear selected as the phase begins (1 = first), with a `[transmission]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gear: Option<u32>,
}

/// `[rider]`: a schedule of phases.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RiderSpec {
    /// The phases, in order.
    pub phase: Vec<PhaseSpec>,
    /// End the run when the speed falls below this, km/h (a stop).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stop_below_km_per_h: Option<f64>,
}

/// One `[[route.segment]]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentSpec {
    /// Start distance, m (the first segment also covers the road before it).
    pub start_m: f64,
    /// Grade, % (rise per 100 m run; uphill positive).
    #[serde(default)]
    pub grade_percent: f64,
    /// Surface by name or coefficients.
    pub surface: Surface,
    /// Friction scale λμ on the surface's μ(κ).
    #[serde(default = "one")]
    pub friction_scale: f64,
    /// Curve radius, m (absent: a straight).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub curve_radius_m: Option<f64>,
    /// Speed limit, km/h (absent: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_limit_km_per_h: Option<f64>,
}

fn one() -> f64 {
    1.0
}

/// `[route]`: consecutive segments.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RouteSpec {
    /// The segments, in increasing `start_m`.
    pub segment: Vec<SegmentSpec>,
}

/// `[tire_law]`, tagged by `kind`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum TireLawSpec {
    /// The study's law: the surface's Magic Formula, load-independent.
    #[default]
    Surface,
    /// Peak friction falling linearly with load (docs/model.md §Tire force law).
    LinearLoadSensitivity {
        /// Nominal load Fz0, N.
        nominal_load_n: f64,
        /// Sensitivity s ∈ [0, 1).
        sensitivity: f64,
    },
}

/// A variant of a tagged section: its name (the tag's value) and its keys besides the tag.
pub type Variant = (&'static str, &'static [&'static str]);

/// A tagged section: its name, its tag key and its variants.
pub type Tagged = (&'static str, &'static str, &'static [Variant]);

/// The tagged sections.
pub const VARIANTS: [Tagged; 1] = [(
    "tire_law",
    "kind",
    &[
        ("surface", &[]),
        (
            "linear-load-sensitivity",
            &["nominal_load_n", "sensitivity"],
        ),
    ],
)];

impl TireLawSpec {
    /// The law.
    pub fn law(&self) -> TireLaw {
        match *self {
            TireLawSpec::Surface => TireLaw::Surface,
            TireLawSpec::LinearLoadSensitivity {
                nominal_load_n,
                sensitivity,
            } => TireLaw::LinearLoadSensitivity {
                nominal_load_n,
                sensitivity,
            },
        }
    }
}

/// The example entries the key checks compare a user's sections with (their keys, types and
/// enumerations); the documentation lists them as `rider.phase[].throttle`.
pub fn reference_entries(t: &mut Table) {
    let phase: Table = toml::from_str(
        "start_s = 0.0\nstart_m = 0.0\nthrottle = 1.0\nbrake_front = 0.0\nbrake_rear = 0.0\n\
         brake_ramp_s = 0.0\ndrive = \"connected\"\nclutch_release_s = 0.0\ngear = 1\n",
    )
    .expect("reference phase");
    let mut rider = Table::new();
    rider.insert("phase".into(), Value::Array(vec![Value::Table(phase)]));
    rider.insert("stop_below_km_per_h".into(), Value::Float(1.0));
    t.insert("rider".into(), Value::Table(rider));
    let segment: Table = toml::from_str(
        "start_m = 0.0\ngrade_percent = 0.0\nsurface = \"dry\"\nfriction_scale = 1.0\n\
         curve_radius_m = 100.0\nspeed_limit_km_per_h = 50.0\n",
    )
    .expect("reference segment");
    let mut route = Table::new();
    route.insert("segment".into(), Value::Array(vec![Value::Table(segment)]));
    t.insert("route".into(), Value::Table(route));
    let law: Table =
        toml::from_str("kind = \"surface\"\nnominal_load_n = 1000.0\nsensitivity = 0.0\n")
            .expect("reference law");
    t.insert("tire_law".into(), Value::Table(law));
}

/// What the sections of a file set up.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Sections {
    /// `[[rider.phase]]`, if given.
    pub rider: Option<RiderSpec>,
    /// `[[route.segment]]`, if given.
    pub route: Option<RouteSpec>,
    /// `[tire_law]` (the study's law if absent).
    pub tire_law: TireLawSpec,
}

impl Sections {
    /// Take the sections out of `user`, check them against `reference` and read them.
    /// Problems go to `errors`; a section with problems is left out.
    pub(super) fn take(
        user: &mut Table,
        reference: &Table,
        all: Keys,
        base_surface: &Surface,
        errors: &mut Vec<ParamError>,
    ) -> Self {
        let mut out = Sections::default();
        if let Some(v) = user.remove("rider") {
            out.rider = rider(v, &reference["rider"], all, errors);
        }
        if let Some(v) = user.remove("route") {
            out.route = route(v, &reference["route"], all, base_surface, errors);
        }
        if let Some(v) = user.remove("tire_law") {
            out.tire_law = tire_law(v, &reference["tire_law"], errors).unwrap_or_default();
        }
        out
    }

    /// The rider (the study's full throttle `throttle` from t = 0 without a schedule).
    pub fn rider(&self, throttle: f64) -> Rider {
        match &self.rider {
            None => Rider::full_throttle(throttle),
            Some(spec) => {
                let phases = spec
                    .phase
                    .iter()
                    .map(|p| Phase {
                        start: match (p.start_s, p.start_m) {
                            (_, Some(m)) => Trigger::Distance(m),
                            (s, None) => Trigger::Time(s.unwrap_or(0.0)),
                        },
                        throttle: p.throttle,
                        brake_front: p.brake_front,
                        brake_rear: p.brake_rear,
                        brake_ramp_s: p.brake_ramp_s,
                        drive_connected: p.drive == Drive::Connected,
                        clutch_release_s: p.clutch_release_s,
                        gear: p.gear,
                    })
                    .collect();
                let mut r = Rider::schedule(phases).expect("the schedule was checked");
                r.stop_below_m_s = spec.stop_below_km_per_h.map(km_h_to_m_s);
                r
            }
        }
    }

    /// The route, if one is given.
    pub fn route(&self) -> Option<Route> {
        self.route.as_ref().map(|spec| {
            let parts = spec
                .segment
                .iter()
                .enumerate()
                .map(|(i, s)| {
                    let mut road = RoadCondition::of(&s.surface);
                    road.friction_scale = s.friction_scale;
                    let start = if i == 0 { f64::NEG_INFINITY } else { s.start_m };
                    Part {
                        start_m: start,
                        grade_rad: (s.grade_percent / 100.0).atan(),
                        road,
                        curve_radius_m: s.curve_radius_m.unwrap_or(f64::INFINITY),
                        speed_limit_m_s: s.speed_limit_km_per_h.map_or(f64::INFINITY, km_h_to_m_s),
                    }
                })
                .collect();
            Route::from_parts(parts).expect("the route was checked")
        })
    }

    /// The sections as TOML (for a file that reproduces the run).
    pub fn to_table(&self) -> Table {
        let mut t = Table::new();
        let mut put = |name: &str, v: Result<Value, toml::ser::Error>| {
            if let Ok(v) = v {
                t.insert(name.into(), v);
            }
        };
        if let Some(r) = &self.rider {
            put("rider", Value::try_from(r));
        }
        if let Some(r) = &self.route {
            put("route", Value::try_from(r));
        }
        if self.tire_law != TireLawSpec::Surface {
            put("tire_law", Value::try_from(self.tire_law));
        }
        t
    }
}

/// The elements of `key` (an array of tables), each checked against the reference element.
fn elements(
    key: &str,
    v: Value,
    reference: &Value,
    all: Keys,
    errors: &mut Vec<ParamError>,
) -> Option<Vec<Table>> {
    let Value::Array(items) = v else {
        errors.push(err(
            key,
            show(&v),
            format!("an array of tables, written [[{key}]]"),
        ));
        return None;
    };
    let Some(Value::Table(rt)) = reference.as_array().and_then(|a| a.first()) else {
        unreachable!("reference arrays of tables have an example element")
    };
    if items.is_empty() {
        errors.push(err(key, "[]", format!("at least one [[{key}]]")));
        return None;
    }
    // keys with problems are reported and taken out, so that the rest is still checked
    let mut out = Vec::with_capacity(items.len());
    for (i, item) in items.into_iter().enumerate() {
        match item {
            Value::Table(mut t) => {
                check_tree(&mut t, rt, &format!("{key}[{i}]"), all, errors);
                out.push(t);
            }
            other => {
                errors.push(err(&format!("{key}[{i}]"), show(&other), "a table"));
                out.push(Table::new());
            }
        }
    }
    Some(out)
}

/// Split a section table into its array of tables and its other keys, checked.
fn section(
    name: &str,
    array: &str,
    v: Value,
    reference: &Value,
    all: Keys,
    errors: &mut Vec<ParamError>,
) -> Option<(Vec<Table>, Table)> {
    let Value::Table(mut t) = v else {
        errors.push(err(name, show(&v), "a table of keys"));
        return None;
    };
    let Value::Table(rt) = reference else {
        unreachable!("reference sections are tables")
    };
    let key = format!("{name}.{array}");
    let items = match t.remove(array) {
        Some(v) => elements(&key, v, &rt[array], all, errors),
        None => {
            errors.push(err(
                &key,
                "missing",
                format!("at least one [[{key}]] table"),
            ));
            None
        }
    };
    let mut rest_reference = rt.clone();
    rest_reference.remove(array);
    check_tree(&mut t, &rest_reference, name, all, errors);
    Some((items?, t))
}

fn rider(
    v: Value,
    reference: &Value,
    all: Keys,
    errors: &mut Vec<ParamError>,
) -> Option<RiderSpec> {
    let before = errors.len();
    let (items, mut rest) = section("rider", "phase", v, reference, all, errors)?;
    let mut c = Check::new("rider");
    let mut phases = Vec::with_capacity(items.len());
    for (i, t) in items.into_iter().enumerate() {
        match Value::Table(t).try_into::<PhaseSpec>() {
            Ok(p) => phases.push(p),
            Err(e) => c.fail(&format!("phase[{i}]"), "a table", &format!("a phase: {e}")),
        }
    }
    let stop = rest
        .remove("stop_below_km_per_h")
        .and_then(|v| v.as_float());
    if let Some(s) = stop {
        c.within("stop_below_km_per_h", s, 0.01, 100.0);
    }
    let (mut last_t, mut last_x) = (0.0, f64::NEG_INFINITY);
    for (i, p) in phases.iter().enumerate() {
        let mut pc = Check::new(&format!("rider.phase[{i}]"));
        pc.within("throttle", p.throttle, 0.0, 1.0);
        pc.within("brake_front", p.brake_front, 0.0, 1.0);
        pc.within("brake_rear", p.brake_rear, 0.0, 1.0);
        pc.within("brake_ramp_s", p.brake_ramp_s, 0.0, 60.0);
        pc.within("clutch_release_s", p.clutch_release_s, 0.0, 10.0);
        if p.clutch_release_s > 0.0 && p.drive == Drive::Disconnected {
            pc.fail(
                "clutch_release_s",
                num(p.clutch_release_s),
                "0 with drive = \"disconnected\" (the lever is pulled: there is nothing to let in)",
            );
        }
        match (i, p.start_s, p.start_m) {
            (0, None | Some(0.0), None) => {}
            (0, _, _) => pc.fail(
                if p.start_m.is_some() {
                    "start_m"
                } else {
                    "start_s"
                },
                num(p.start_s.or(p.start_m).unwrap_or(0.0)),
                "no start for the first phase (it begins with the run), or start_s = 0",
            ),
            (_, Some(t), None) => {
                if !(t.is_finite() && t > last_t) {
                    pc.fail(
                        "start_s",
                        num(t),
                        &format!(
                            "a finite time > {} s (the previous timed phase's start)",
                            num(last_t)
                        ),
                    );
                } else {
                    last_t = t;
                }
            }
            (_, None, Some(x)) => {
                if !(x.is_finite() && x > last_x) {
                    let after = if last_x.is_finite() {
                        format!(
                            " > {} m (the previous distance-triggered phase's start)",
                            num(last_x)
                        )
                    } else {
                        String::new()
                    };
                    pc.fail("start_m", num(x), &format!("a finite distance{after}"));
                } else {
                    last_x = x;
                }
            }
            (_, None, None) => pc.fail(
                "start_s",
                "missing",
                "start_s (a time) or start_m (a distance) for every phase after the first",
            ),
            (_, Some(t), Some(x)) => pc.fail_pair(
                ("start_s", t),
                ("start_m", x),
                "one of start_s and start_m, not both",
            ),
        }
        c.absorb(pc);
    }
    errors.extend(c.errors);
    (errors.len() == before).then_some(RiderSpec {
        phase: phases,
        stop_below_km_per_h: stop,
    })
}

fn route(
    v: Value,
    reference: &Value,
    all: Keys,
    base_surface: &Surface,
    errors: &mut Vec<ParamError>,
) -> Option<RouteSpec> {
    let before = errors.len();
    // each segment's surface is a name or a table: resolved before the key check
    let mut surfaces = Vec::new();
    let v = match v {
        Value::Table(mut t) => {
            if let Some(Value::Array(items)) = t.get_mut("segment") {
                for (i, item) in items.iter_mut().enumerate() {
                    let key = format!("route.segment[{i}].surface");
                    let s = match item.as_table_mut().and_then(|t| t.remove("surface")) {
                        Some(s) => resolve_surface(&key, &s, base_surface, errors),
                        None => {
                            errors.push(err(
                                &key,
                                "missing",
                                "a surface name (dry, wet, snow, ice) or a table with name, b, c, d, e",
                            ));
                            None
                        }
                    };
                    surfaces.push(s);
                }
            }
            Value::Table(t)
        }
        other => other,
    };
    let (items, _) = section("route", "segment", v, reference, all, errors)?;
    let mut c = Check::new("route");
    let mut segments = Vec::with_capacity(items.len());
    let mut last: Option<f64> = None;
    for (i, mut t) in items.into_iter().enumerate() {
        // a segment whose surface has a problem is checked with a placeholder surface
        let surface = surfaces.get(i).cloned().flatten();
        let surface_ok = surface.is_some();
        let surface = surface.unwrap_or_else(|| base_surface.clone());
        t.insert(
            "surface".into(),
            Value::try_from(&surface).expect("a surface serialises"),
        );
        let s: SegmentSpec = match Value::Table(t).try_into() {
            Ok(s) => s,
            Err(e) => {
                c.fail(
                    &format!("segment[{i}]"),
                    "a table",
                    &format!("a segment: {e}"),
                );
                continue;
            }
        };
        let mut sc = Check::new(&format!("route.segment[{i}]"));
        if surface_ok {
            sc.absorb(s.surface.check(&format!("route.segment[{i}].surface")));
        }
        match last {
            Some(prev) if !(s.start_m.is_finite() && s.start_m > prev) => sc.fail(
                "start_m",
                num(s.start_m),
                &format!(
                    "a finite distance > {} m (the previous segment's start)",
                    num(prev)
                ),
            ),
            _ => sc.finite("start_m", s.start_m),
        }
        last = Some(s.start_m);
        sc.within("grade_percent", s.grade_percent, -100.0, 100.0);
        sc.within("friction_scale", s.friction_scale, 0.001, 3.0);
        if let Some(r) = s.curve_radius_m {
            sc.within("curve_radius_m", r, 1.0, 1e6);
        }
        if let Some(v) = s.speed_limit_km_per_h {
            sc.within("speed_limit_km_per_h", v, 1.0, 500.0);
        }
        c.absorb(sc);
        segments.push(s);
    }
    errors.extend(c.errors);
    (errors.len() == before).then_some(RouteSpec { segment: segments })
}

fn tire_law(v: Value, reference: &Value, errors: &mut Vec<ParamError>) -> Option<TireLawSpec> {
    let Value::Table(t) = v else {
        errors.push(err("tire_law", show(&v), "a table with kind = \"…\""));
        return None;
    };
    let (_, tag, variants) = VARIANTS[0];
    let names: Vec<&str> = variants.iter().map(|v| v.0).collect();
    let kind = match t.get(tag) {
        None => "surface".to_string(),
        Some(Value::String(s)) if names.contains(&s.as_str()) => s.clone(),
        Some(other) => {
            errors.push(err(
                "tire_law.kind",
                show(other),
                format!("one of {}", names.join(", ")),
            ));
            return None;
        }
    };
    let own = variants.iter().find(|v| v.0 == kind).expect("known kind").1;
    let before = errors.len();
    let Value::Table(rt) = reference else {
        unreachable!("reference sections are tables")
    };
    let mut own_reference = Table::new();
    for (k, rv) in rt {
        if k == tag || own.contains(&k.as_str()) {
            own_reference.insert(k.clone(), rv.clone());
        }
    }
    let mut user = t;
    for k in user.keys() {
        if k != tag && !own.contains(&k.as_str()) && rt.contains_key(k) {
            errors.push(err(
                &format!("tire_law.{k}"),
                show(&user[k]),
                format!("no key {k} with kind = \"{kind}\" (it has no effect there)"),
            ));
        }
    }
    user.retain(|k, _| k == tag || own.contains(&k) || !rt.contains_key(k));
    check_tree(
        &mut user,
        &own_reference,
        "tire_law",
        Keys::SiblingsOnly,
        errors,
    );
    for k in own {
        if !user.contains_key(*k) {
            errors.push(err(
                &format!("tire_law.{k}"),
                "missing",
                format!("a number: kind = \"{kind}\" needs {}", own.join(", ")),
            ));
        }
    }
    if errors.len() > before {
        return None;
    }
    user.insert(tag.into(), Value::String(kind));
    let spec: TireLawSpec = match Value::Table(user).try_into() {
        Ok(s) => s,
        Err(e) => {
            errors.push(err("tire_law", "a table", format!("a tire law: {e}")));
            return None;
        }
    };
    let c = spec.law().check("tire_law");
    let ok = c.errors.is_empty();
    errors.extend(c.errors);
    ok.then_some(spec)
}

/// The key among `overrides` (`KEY=VALUE` texts) that a route file would contradict: the
/// route sets the surface and the grade of every segment, so `surface` and `body.grade_deg`
/// cannot be given with it (`--route`, Python's `route=`).
pub fn route_conflict(overrides: &[String]) -> Option<&str> {
    overrides.iter().find_map(|o| {
        let key = o.split('=').next().unwrap_or_default();
        ["surface", "body.grade_deg"].contains(&key).then_some(key)
    })
}

/// Read a route file (`docs/scenario-format.md` §Route files): TOML with `[[route.segment]]`
/// tables as in a scenario, or CSV (`csv = true`) with one row per segment and the columns
/// `distance_m` (where the segment starts), `surface` (a name), and optionally
/// `grade_percent` or `elevation_m` (the grade from each row to the next; the last row's
/// segment is level), `friction_scale`, `curve_radius_m` and `speed_limit_km_per_h` (empty
/// cells: a straight, no limit). Either is checked as `[[route.segment]]` is. The problems
/// carry their place in the file (`ParamError::at`; the caller names the file): a TOML
/// problem is at its key (`route.segment[1].surface`), a CSV problem names its column and is
/// at the row's line and the cell's column (`surface = "lava"` at 3:5).
pub fn read_route(
    text: &str,
    csv: bool,
    base_surface: &Surface,
) -> Result<RouteSpec, crate::error::ParamErrors> {
    let one = |e| crate::error::ParamErrors(vec![e]);
    let (value, places) = if csv {
        let (value, places) = route_csv(text).map_err(one)?;
        (value, Some(places))
    } else {
        (route_toml(text).map_err(one)?, None)
    };
    let reference = &super::reference_table()["route"];
    let mut errors = Vec::new();
    if let Some(spec) = route(value, reference, Keys::All, base_surface, &mut errors) {
        if errors.is_empty() {
            return Ok(spec);
        }
    }
    match places {
        Some(places) => errors.iter_mut().for_each(|e| places.place(e, text)),
        None => {
            let loc = super::spans::Locations::of(text);
            for e in &mut errors {
                e.at = loc.find(&e.key);
            }
        }
    }
    errors.sort_by_key(|e| e.at.unwrap_or((usize::MAX, 0)));
    Err(crate::error::ParamErrors(errors))
}

/// The `[route]` table of a TOML route file, which holds nothing else.
fn route_toml(text: &str) -> Result<Value, ParamError> {
    let mut t = text.parse::<Table>().map_err(|e| {
        let mut problem = err(
            "route",
            "not TOML",
            format!("a TOML file ({})", e.message()),
        );
        problem.at = e.span().map(|s| super::spans::line_col(text, s.start));
        problem
    })?;
    match t.remove("route") {
        Some(v) if t.is_empty() => Ok(v),
        Some(_) => {
            let other = t.keys().next().cloned().unwrap_or_default();
            let mut problem = err(
                &crate::error::printable(&other),
                "present",
                "a route file to hold only [[route.segment]] tables",
            );
            problem.at = super::spans::Locations::of(text).find(&other);
            Err(problem)
        }
        None => Err(err(
            "route.segment",
            "missing",
            "at least one [[route.segment]] table",
        )),
    }
}

/// The columns a CSV route may have.
const ROUTE_COLUMNS: [&str; 7] = [
    "distance_m",
    "surface",
    "grade_percent",
    "elevation_m",
    "friction_scale",
    "curve_radius_m",
    "speed_limit_km_per_h",
];

/// Where the rows of a CSV route are, to place the problems the segments' checks find.
struct CsvPlaces {
    header: Vec<String>,
    /// Per row (segment): its line (from 1) and the byte offset where it starts.
    rows: Vec<(usize, usize)>,
    elevation: bool,
}

impl CsvPlaces {
    /// `e`, a problem of `route.segment[K]` or of one of its keys, named by its column and
    /// placed at row K's cell; a problem of no row is left as it is.
    fn place(&self, e: &mut ParamError, text: &str) {
        let Some((k, field)) = e
            .key
            .strip_prefix("route.segment[")
            .and_then(|rest| rest.split_once(']'))
        else {
            return;
        };
        let Some(&(line, byte)) = k.parse::<usize>().ok().and_then(|k| self.rows.get(k)) else {
            return;
        };
        let field = field
            .trim_start_matches('.')
            .split(['.', '['])
            .next()
            .unwrap_or_default()
            .to_string();
        let column = match field.as_str() {
            "start_m" => "distance_m",
            "grade_percent" if self.elevation => "elevation_m",
            f => f,
        };
        let col = self
            .header
            .iter()
            .position(|h| h == column)
            .map_or(1, |i| super::spans::csv_cell_column(text, byte, i));
        e.at = Some((line, col));
        e.key = match (field.as_str(), column) {
            ("", _) => "row".into(),
            ("grade_percent", "elevation_m") => {
                "grade_percent (to the next row, from elevation_m)".into()
            }
            (_, c) => c.into(),
        };
        e.expected = e
            .expected
            .replace("the previous segment's start", "the previous row's")
            .replace(", or a table with name, b, c, d, e", "");
    }
}

/// The CSV form of a route as the `[route]` table it stands for, and where its rows are.
fn route_csv(text: &str) -> Result<(Value, CsvPlaces), ParamError> {
    let at = |mut e: ParamError, line: usize, col: usize| {
        e.at = Some((line, col));
        e
    };
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let headers = rdr
        .headers()
        .map_err(|e| {
            let problem = err("header", "unreadable", format!("a CSV header row ({e})"));
            at(problem, 1, 1)
        })?
        .clone();
    let header_cols = super::spans::csv_cell_columns(text);
    let header_col = |i: usize| header_cols.get(i).copied().unwrap_or(1);
    if let Some((i, h)) = headers
        .iter()
        .enumerate()
        .find(|(_, h)| !ROUTE_COLUMNS.contains(h))
    {
        let problem = err(
            &crate::error::printable(h),
            "an unknown column",
            format!("columns among {}", ROUTE_COLUMNS.join(", ")),
        );
        return Err(at(problem, 1, header_col(i)));
    }
    let col = |c: &str| headers.iter().position(|h| h == c);
    let (Some(id), Some(is)) = (col("distance_m"), col("surface")) else {
        let problem = err(
            "columns",
            headers.iter().collect::<Vec<_>>().join(", "),
            "the columns distance_m and surface (and optionally grade_percent or elevation_m, friction_scale, curve_radius_m, speed_limit_km_per_h)",
        );
        return Err(at(problem, 1, 1));
    };
    let elevation_col = col("elevation_m");
    if let (Some(_), Some(ie)) = (col("grade_percent"), elevation_col) {
        let problem = err(
            "elevation_m",
            "a column beside grade_percent",
            "one of grade_percent and elevation_m",
        );
        return Err(at(problem, 1, header_col(ie)));
    }
    let mut rows: Vec<(Table, Option<f64>)> = Vec::new();
    let mut places = CsvPlaces {
        header: headers.iter().map(str::to_string).collect(),
        rows: Vec::new(),
        elevation: elevation_col.is_some(),
    };
    for rec in rdr.records() {
        let rec = rec.map_err(|e| {
            let line = e.position().map_or(1, |p| p.line() as usize);
            let problem = match e.kind() {
                csv::ErrorKind::UnequalLengths {
                    expected_len, len, ..
                } => err(
                    "row",
                    format!("{len} cells"),
                    format!("{expected_len} cells, one per column of the header"),
                ),
                _ => err("row", "unreadable", format!("a CSV row ({e})")),
            };
            at(problem, line, 1)
        })?;
        let (line, byte) = super::spans::csv_row_start(text, rec.position());
        let cell_col = |i: usize| super::spans::csv_cell_column(text, byte, i);
        let mut t = Table::new();
        let mut elevation = None;
        for (i, h) in headers.iter().enumerate() {
            let cell = rec.get(i).unwrap_or("");
            if cell.is_empty() {
                if i == id || i == is || Some(i) == elevation_col {
                    let problem = err(h, "empty", "a value in every row");
                    return Err(at(problem, line, cell_col(i)));
                }
                continue;
            }
            if i == is {
                t.insert("surface".into(), Value::String(cell.into()));
                continue;
            }
            let x: f64 = cell.parse().map_err(|_| {
                let problem = err(h, crate::error::printable(cell), "a number");
                at(problem, line, cell_col(i))
            })?;
            match h {
                "distance_m" => {
                    t.insert("start_m".into(), Value::Float(x));
                }
                "elevation_m" => elevation = Some(x),
                other => {
                    t.insert(other.into(), Value::Float(x));
                }
            }
        }
        rows.push((t, elevation));
        places.rows.push((line, byte));
        if rows.len() > 1_000_000 {
            return Err(err("rows", "more than 1 000 000", "at most 1 000 000 rows"));
        }
    }
    if elevation_col.is_some() {
        // the grade from each row to the next, rise per 100 m run (the last is level; every
        // row has its elevation, checked above)
        for k in 0..rows.len() {
            let next = rows
                .get(k + 1)
                .map(|(t, e)| (t.get("start_m").and_then(Value::as_float), *e));
            let here = (
                rows[k].0.get("start_m").and_then(Value::as_float),
                rows[k].1,
            );
            let g = match (here, next) {
                ((Some(x0), Some(e0)), Some((Some(x1), Some(e1)))) if x1 > x0 => {
                    100.0 * (e1 - e0) / (x1 - x0)
                }
                _ => 0.0,
            };
            rows[k].0.insert("grade_percent".into(), Value::Float(g));
        }
    }
    let mut route = Table::new();
    route.insert(
        "segment".into(),
        Value::Array(rows.into_iter().map(|(t, _)| Value::Table(t)).collect()),
    );
    Ok((Value::Table(route), places))
}
