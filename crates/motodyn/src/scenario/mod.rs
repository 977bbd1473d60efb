//! Scenario files (TOML): a format version, an optional base preset, the model parameters
//! (units in the key names), the surface by name or by its own B/C/D/E, the run options, and
//! (format 2) the rider's schedule, the route and the tire law. Overrides `key.path=value`
//! are applied as if written in the file. Every problem of a file is reported at once, each
//! with its dotted key, the value, what is accepted and the line and column of the key.
//!
//! Format 2 also rejects keys that have no effect (another powertrain's section, the power
//! coefficients of a non-custom engine, the constant throttle under a rider's schedule, …);
//! format 1 files load as before, those keys ignored.

pub mod schema;
pub mod sections;
pub mod spans;

pub use sections::{Sections, TireLawSpec};

use crate::error::{ParamError, ParamErrors};
use crate::road::{Surface, SURFACE_NAMES};
use crate::simulate::RunOptions;
use crate::vehicle::{ModelParams, PowertrainKind, Setup, Vehicle};
use std::sync::OnceLock;
use toml::{Table, Value};

/// The scenario format this build writes (and the newest it reads).
pub const FORMAT_VERSION: i64 = 2;

/// The formats this build reads.
pub const FORMATS_READ: [i64; 2] = [1, 2];

/// Preset files shipped in `scenarios/` and embedded in the binary: (name, description, text).
pub const PRESET_FILES: [(&str, &str, &str); 5] = [
    (
        "paper-icem",
        "the study's ICE motorcycle: 100 kW SI engine, torque converter, gFB 2, open differential to both wheels, 165 kg",
        include_str!("../../../../scenarios/paper-icem.toml"),
    ),
    (
        "paper-em",
        "the study's electric motorcycle: 72 V 60 Ah battery, PWM, H-bridge, traction DC motor, gearbox 10, 80 kg",
        include_str!("../../../../scenarios/paper-em.toml"),
    ),
    (
        "scooter-125",
        "a realistic 125 cc automatic scooter (after the Honda PCX125): 9.2 kW, centrifugal clutch and belt CVT, rear drive, 208 kg with rider",
        include_str!("../../../../scenarios/scooter-125.toml"),
    ),
    (
        "naked-650",
        "a mid-size naked motorcycle (after the Yamaha MT-07): 54 kW twin, lever clutch, six-speed gearbox, chain, 257 kg with rider",
        include_str!("../../../../scenarios/naked-650.toml"),
    ),
    (
        "e-scooter-31kw",
        "a realistic 31 kW electric maxi-scooter (after the BMW CE 04): PMSM with field weakening and regeneration, belt to the rear wheel, 306 kg with rider",
        include_str!("../../../../scenarios/e-scooter-31kw.toml"),
    ),
];

/// Keys whose values are names from a fixed list (array elements written `[]`).
pub const ENUM_KEYS: [(&str, &[&str]); 11] = [
    ("powertrain", &["icem", "em"]),
    ("layout", &["differential", "rear", "front", "chain"]),
    ("initial_condition", &["paper", "rest"]),
    ("engine.kind", &["spark-ignition", "diesel", "custom"]),
    ("damper.placement", &["series", "ground"]),
    ("rider.phase[].drive", &["connected", "disconnected"]),
    ("tire_law.kind", &["surface", "linear-load-sensitivity"]),
    ("run.jacobian", &["exact", "finite-difference"]),
    ("run.method", &["rodas4", "rodas5p"]),
    ("coupling", &["torque-converter", "clutch"]),
    ("clutch.engagement", &["lever", "centrifugal"]),
];

/// The names a key of [`ENUM_KEYS`] accepts, for a key as written (`rider.phase[2].drive`)
/// or in its generic form; `None` for a key that is not a name from a fixed list.
pub fn enum_names(key: &str) -> Option<&'static [&'static str]> {
    let generic = generic_key(key);
    ENUM_KEYS.iter().find(|e| e.0 == generic).map(|e| e.1)
}

/// `key` with its array indices dropped: `rider.phase[2].drive` → `rider.phase[].drive`.
pub fn generic_key(key: &str) -> String {
    let mut out = String::with_capacity(key.len());
    let mut in_index = false;
    for ch in key.chars() {
        match ch {
            '[' => {
                in_index = true;
                out.push('[');
            }
            ']' => {
                in_index = false;
                out.push(']');
            }
            _ if in_index => {}
            _ => out.push(ch),
        }
    }
    out
}

/// A parsed, validated scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Model parameters.
    pub params: ModelParams,
    /// Run options.
    pub run: RunOptions,
    /// Base preset, if any.
    pub preset: Option<String>,
    /// Rider, route and tire law (format 2; the study's when absent).
    pub sections: Sections,
}

impl Scenario {
    /// The vehicle's setup: the rider (the study's full throttle without a schedule), the
    /// route (the uniform road of `surface` and `body.grade_deg` without one), ABS
    /// (`abs.enabled`) and the tire law.
    pub fn setup(&self) -> Setup {
        Setup {
            rider: self.sections.rider(self.params.throttle),
            route: self.sections.route(),
            abs: self.params.abs.enabled,
            tire_law: self.sections.tire_law.law(),
        }
    }

    /// The road in a few words: the surface's label (`dry`, or `dry (d = 0.6)` when a built-in
    /// surface was changed), or `route dry → wet` (the segments' surfaces in order).
    pub fn road_name(&self) -> String {
        match &self.sections.route {
            None => self.params.surface.label(),
            Some(r) => {
                let names: Vec<String> = r.segment.iter().map(|s| s.surface.label()).collect();
                format!("route {}", names.join(" → "))
            }
        }
    }

    /// The vehicle this scenario describes.
    pub fn vehicle(&self) -> Result<Vehicle, ParamErrors> {
        Vehicle::build(&self.params, self.setup())
    }

    /// Everything that reproduces this scenario, as one TOML table without the keys that
    /// have no effect: the parameters, the sections and the run options (`format` and
    /// `preset` are not included).
    pub fn to_table(&self) -> Table {
        let mut t = match Value::try_from(&self.params) {
            Ok(Value::Table(t)) => t,
            _ => unreachable!("parameters serialise to a table"),
        };
        for (key, _) in ineffective(&self.params, &self.sections) {
            remove_path(&mut t, key);
        }
        for (k, v) in self.sections.to_table() {
            t.insert(k, v);
        }
        if let Ok(v) = Value::try_from(self.run) {
            t.insert("run".into(), v);
        }
        t
    }
}

/// Keys that have no effect with these parameters and sections, each with the reason (the
/// rule of format 2; `to_table` leaves them out).
pub fn ineffective(p: &ModelParams, s: &Sections) -> Vec<(&'static str, String)> {
    let mut out = Vec::new();
    let (other, kind) = match p.powertrain {
        PowertrainKind::Icem => (
            &[
                "battery",
                "pwm",
                "h_bridge",
                "motor",
                "gearbox",
                "electric_drive",
                "pmsm",
            ][..],
            "icem",
        ),
        PowertrainKind::Em => (
            &[
                "engine",
                "torque_converter",
                "gear",
                "transmission",
                "clutch",
                "cvt",
                "fuel",
            ][..],
            "em",
        ),
    };
    for sec in other {
        out.push((
            *sec,
            format!("no [{sec}] with powertrain = \"{kind}\" (it has no effect there)"),
        ));
    }
    if p.powertrain == PowertrainKind::Em {
        match p.electric_drive {
            crate::vehicle::ElectricDrive::Pmsm => {
                for sec in ["pwm", "h_bridge", "motor"] {
                    out.push((
                        sec,
                        format!("no [{sec}] with electric_drive = \"pmsm\" (the inverter and the PMSM replace the study's PWM, H-bridge and DC motor)"),
                    ));
                }
            }
            crate::vehicle::ElectricDrive::DcMotor => {
                out.push(("pmsm", "no [pmsm] unless electric_drive = \"pmsm\"".into()))
            }
        }
    }
    if p.powertrain == PowertrainKind::Icem
        && p.engine.kind != crate::powertrain::engine::EngineKind::Custom
    {
        out.push((
            "engine.power_coefficients",
            "no power_coefficients unless engine.kind = \"custom\" (the kind fixes them)".into(),
        ));
    }
    if p.powertrain == PowertrainKind::Icem {
        match p.coupling {
            crate::vehicle::Coupling::Clutch => out.push((
                "torque_converter",
                "no [torque_converter] with coupling = \"clutch\" (the clutch replaces it)".into(),
            )),
            crate::vehicle::Coupling::TorqueConverter => {
                out.push(("clutch", "no [clutch] unless coupling = \"clutch\"".into()))
            }
        }
    }
    if p.powertrain == PowertrainKind::Icem {
        use crate::powertrain::fuel::FuelModel;
        const MAP: [&str; 3] = [
            "fuel.bsfc_map_rpm",
            "fuel.bsfc_map_torque_n_m",
            "fuel.bsfc_map_g_per_kwh",
        ];
        const FUEL: [&str; 3] = [
            "fuel.lower_heating_value_mj_per_kg",
            "fuel.density_kg_per_l",
            "fuel.co2_g_per_mj",
        ];
        let unused: Vec<&'static str> = match p.fuel.model {
            FuelModel::None => ["fuel.per_revolution_mg"]
                .into_iter()
                .chain(MAP)
                .chain(FUEL)
                .collect(),
            FuelModel::PerRevolution => MAP.to_vec(),
            FuelModel::BsfcMap => vec!["fuel.per_revolution_mg"],
        };
        for k in unused {
            out.push((
                k,
                format!(
                    "no {k} with fuel.model = \"{}\" (it has no effect there)",
                    match p.fuel.model {
                        FuelModel::None => "none",
                        FuelModel::PerRevolution => "per-revolution",
                        FuelModel::BsfcMap => "bsfc-map",
                    }
                ),
            ));
        }
    }
    if p.powertrain == PowertrainKind::Icem && p.cvt.present() {
        out.push((
            "gear",
            "no [gear] with a [cvt] that has a ratio map (the variator replaces the simple gear)"
                .into(),
        ));
    } else if p.powertrain == PowertrainKind::Icem {
        out.push((
            "cvt",
            "no [cvt] keys without cvt.ratio_map (without a map there is no CVT)".into(),
        ));
    }
    if p.powertrain == PowertrainKind::Icem && p.transmission.present() {
        out.push((
            "gear",
            "no [gear] with a [transmission] that has ratios (the gearbox replaces the simple gear)".into(),
        ));
    } else if p.powertrain == PowertrainKind::Icem {
        out.push((
            "transmission",
            "no [transmission] keys without transmission.ratios (without ratios there is no gearbox)".into(),
        ));
    }
    if p.layout == crate::vehicle::DriveLayout::Chain {
        out.push((
            "differential",
            "no [differential] with layout = \"chain\" (the chain's sprockets set the final drive)"
                .into(),
        ));
    } else {
        out.push(("chain", "no [chain] unless layout = \"chain\"".into()));
    }
    if p.powertrain == PowertrainKind::Icem && p.engine.displacement_cm3 == 0.0 {
        out.push((
            "engine.friction_mep_kpa",
            "no friction_mep_kpa without engine.displacement_cm3 > 0 (without a displacement the engine has no friction)".into(),
        ));
    }
    if s.rider.is_some() {
        out.push((
            "throttle",
            "no constant throttle with a [[rider.phase]] schedule (each phase sets its own)".into(),
        ));
    }
    if s.route.is_some() {
        out.push((
            "surface",
            "no top-level surface with a [[route.segment]] list (each segment sets its own)".into(),
        ));
        out.push((
            "body.grade_deg",
            "no body.grade_deg with a [[route.segment]] list (each segment sets grade_percent)"
                .into(),
        ));
    }
    let brakes = s.rider.as_ref().is_some_and(|r| {
        r.phase
            .iter()
            .any(|ph| ph.brake_front > 0.0 || ph.brake_rear > 0.0)
    });
    if p.abs.enabled && !brakes {
        out.push((
            "abs.enabled",
            "abs.enabled = true only with a [[rider.phase]] that brakes (without one nothing is braked; the advisor's stops choose ABS themselves)".into(),
        ));
    }
    out
}

fn remove_path(t: &mut Table, key: &str) {
    match key.split_once('.') {
        None => {
            t.remove(key);
        }
        Some((head, rest)) => {
            if let Some(Value::Table(sub)) = t.get_mut(head) {
                remove_path(sub, rest);
            }
        }
    }
}

/// Dotted leaf keys of `t` (tables descended, arrays kept whole).
fn written_keys(t: &Table, prefix: &str, out: &mut Vec<(String, Value)>) {
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            Value::Table(sub) if key != "surface" => written_keys(sub, &key, out),
            // the value itself: it is shown only in the rare message about it
            _ => out.push((key, v.clone())),
        }
    }
}

pub(crate) fn err(
    key: &str,
    value: impl std::fmt::Display,
    expected: impl Into<String>,
) -> ParamError {
    ParamError::new(key, value, expected)
}

pub(crate) fn show(v: &Value) -> String {
    match v {
        Value::String(s) => format!("\"{s}\""),
        Value::Table(_) => "a table".to_string(),
        other => other.to_string(),
    }
}

fn type_name(v: &Value) -> &'static str {
    match v {
        Value::String(_) => "a string",
        Value::Integer(_) => "an integer",
        Value::Float(_) => "a number",
        Value::Boolean(_) => "a boolean",
        Value::Datetime(_) => "a date",
        Value::Array(_) => "an array",
        Value::Table(_) => "a table",
    }
}

/// Every dotted key of a reference table (leaves only; the keys of an array of tables'
/// elements as `rider.phase[].throttle`).
fn leaf_keys(t: &Table, prefix: &str, out: &mut Vec<String>) {
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            Value::Table(sub) => leaf_keys(sub, &key, out),
            Value::Array(items) => match items.first() {
                Some(Value::Table(sub)) => leaf_keys(sub, &format!("{key}[]"), out),
                _ => out.push(key),
            },
            _ => out.push(key),
        }
    }
}

/// Where an unknown key's suggestion looks besides its siblings.
#[derive(Clone, Copy)]
pub(crate) enum Keys {
    /// Every accepted key ([`all_keys`], listed on the first unknown key rather than on every
    /// parse: 0.26 M instructions of a one-shot run's scenario, docs/performance.md).
    All,
    /// The siblings only (a table with its own reference, a tire law's).
    SiblingsOnly,
}

fn suggestion(key: &str, name: &str, siblings: &Table, all: Keys) -> String {
    let all: &[String] = match all {
        Keys::All => all_keys(),
        Keys::SiblingsOnly => &[],
    };
    let mut best: Option<(f64, String)> = None;
    for k in siblings.keys() {
        let mut s = strsim::jaro_winkler(name, k);
        if name.len() >= 3 && k.contains(name) {
            s = s.max(0.9);
        }
        if s > 0.8 && best.as_ref().is_none_or(|b| s > b.0) {
            let full = match key.rfind('.') {
                Some(i) => format!("{}.{k}", &key[..i]),
                None => k.clone(),
            };
            best = Some((s, full));
        }
    }
    if best.is_none() {
        // the same name in another section
        if let Some(full) = all.iter().find(|f| f.rsplit('.').next() == Some(name)) {
            best = Some((1.0, full.clone()));
        }
    }
    best.map_or(String::new(), |b| format!(" (did you mean `{}`?)", b.1))
}

/// The reference tree of every accepted key: the full parameter set plus the run options.
/// Built once and shared (every parse of a fit or sweep case uses it).
pub fn reference_table() -> &'static Table {
    static REFERENCE: OnceLock<Table> = OnceLock::new();
    REFERENCE.get_or_init(|| {
        let mut t = match Value::try_from(ModelParams::paper_icem()).expect("params serialise") {
            Value::Table(t) => t,
            _ => unreachable!("a struct serialises to a table"),
        };
        t.insert("format".into(), Value::Integer(FORMAT_VERSION));
        t.insert("preset".into(), Value::String("paper-icem".into()));
        t.insert(
            "run".into(),
            Value::try_from(RunOptions::default()).expect("options serialise"),
        );
        sections::reference_entries(&mut t);
        t
    })
}

/// Every accepted dotted key (what `docs/scenario-format.md` documents), sorted.
pub fn all_keys() -> &'static [String] {
    static KEYS: OnceLock<Vec<String>> = OnceLock::new();
    KEYS.get_or_init(|| {
        let mut v = Vec::new();
        leaf_keys(reference_table(), "", &mut v);
        v.sort();
        v
    })
}

/// Check the user's table against the reference: unknown keys, wrong types, enum names.
/// Integers are turned into floats where a number is expected. Offending entries are removed
/// (after being reported) so that the rest of the file can still be checked for ranges.
pub(crate) fn check_tree(
    user: &mut Table,
    reference: &Table,
    prefix: &str,
    all: Keys,
    errors: &mut Vec<ParamError>,
) {
    let mut bad = Vec::new();
    for (k, v) in user.iter_mut() {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        let before = errors.len();
        let Some(r) = reference.get(k) else {
            errors.push(err(
                &key,
                show(v),
                format!(
                    "a known key{}; every key is listed in docs/scenario-format.md",
                    suggestion(&key, k, reference, all)
                ),
            ));
            bad.push(k.clone());
            continue;
        };
        match (r, &mut *v) {
            (Value::Table(rt), Value::Table(ut)) => check_tree(ut, rt, &key, all, errors),
            (Value::Table(_), other) => errors.push(err(&key, show(other), "a table of keys")),
            (Value::Float(_), Value::Integer(i)) => *v = Value::Float(*i as f64),
            (Value::Float(_), Value::Float(_)) => {}
            (Value::Boolean(_), Value::Boolean(_)) => {}
            (Value::Integer(_), Value::Integer(i)) if *i >= 0 && *i <= u32::MAX as i64 => {}
            // an integral number written as a float (`1e3`, `5000.0`) is that integer
            (Value::Integer(_), Value::Float(f))
                if f.is_finite() && f.fract() == 0.0 && *f >= 0.0 && *f <= u32::MAX as f64 =>
            {
                *v = Value::Integer(*f as i64)
            }
            (Value::Integer(_), other) => {
                errors.push(err(&key, show(other), "a non-negative integer"))
            }
            (Value::String(_), Value::String(s)) => {
                if let Some(allowed) = enum_names(&key) {
                    if !allowed.contains(&s.as_str()) {
                        errors.push(err(&key, show(v), format!("one of {}", allowed.join(", "))));
                    }
                }
            }
            (Value::Array(ra), Value::Array(ua)) => {
                let numeric = ra.first().is_none_or(|x| matches!(x, Value::Float(_)));
                for (i, x) in ua.iter_mut().enumerate() {
                    match x {
                        Value::Integer(n) if numeric => *x = Value::Float(*n as f64),
                        Value::Float(_) if numeric => {}
                        other => errors.push(err(&format!("{key}[{i}]"), show(other), "a number")),
                    }
                }
                if matches!(k.as_str(), "coefficients" | "power_coefficients")
                    && ua.len() != ra.len()
                {
                    errors.push(err(
                        &key,
                        format!("{} values", ua.len()),
                        format!("exactly {} numbers", ra.len()),
                    ));
                }
            }
            (Value::Array(_), other) => errors.push(err(&key, show(other), "an array of numbers")),
            (Value::String(_), other) => {
                // a name from a fixed list says which names
                let expected = match enum_names(&key) {
                    Some(allowed) => format!("one of {}", allowed.join(", ")),
                    None => "a string".to_string(),
                };
                errors.push(err(&key, show(other), expected))
            }
            (r, other) => errors.push(err(&key, show(other), type_name(r).to_string())),
        }
        if errors.len() > before && !matches!(v, Value::Table(_)) {
            bad.push(k.clone());
        }
    }
    // one pass (removing keys one by one from the ordered map is quadratic)
    if !bad.is_empty() {
        let bad: std::collections::HashSet<String> = bad.into_iter().collect();
        user.retain(|k, _| !bad.contains(k));
    }
}

/// Deep-merge `user` onto `base`.
fn merge(base: &mut Table, user: &Table) {
    for (k, v) in user {
        match (base.get_mut(k), v) {
            (Some(Value::Table(b)), Value::Table(u)) => merge(b, u),
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
}

/// The keys of a surface table.
const SURFACE_KEYS: [&str; 7] = [
    "name",
    "b",
    "c",
    "d",
    "e",
    "contaminant_depth_mm",
    "contaminant_density_kg_per_m3",
];

pub(crate) fn resolve_surface(
    key: &str,
    v: &Value,
    current: &Surface,
    errors: &mut Vec<ParamError>,
) -> Option<Surface> {
    match v {
        Value::String(name) => match Surface::named(name) {
            Some(s) => Some(s),
            None => {
                let close = SURFACE_NAMES
                    .iter()
                    .find(|n| strsim::jaro_winkler(n, name) > 0.8)
                    .map_or(String::new(), |n| format!(" (did you mean \"{n}\"?)"));
                errors.push(err(
                    key,
                    show(v),
                    format!(
                        "one of {}{close}, or a table with name, b, c, d, e",
                        SURFACE_NAMES.join(", ")
                    ),
                ));
                None
            }
        },
        Value::Table(t) => {
            let mut s = current.clone();
            for k in t.keys() {
                if !SURFACE_KEYS.contains(&k.as_str()) {
                    errors.push(err(
                        &format!("{key}.{k}"),
                        show(&t[k]),
                        format!("one of the keys {}", SURFACE_KEYS.join(", ")),
                    ));
                }
            }
            if let Some(n) = t.get("name") {
                match n {
                    Value::String(name) => match Surface::named(name) {
                        Some(named) => s = named,
                        None => {
                            s.name = name.clone();
                            // a surface of one's own carries no loose layer unless it says so
                            s.contaminant_depth_mm = 0.0;
                            s.contaminant_density_kg_per_m3 =
                                crate::road::surface::WATER_DENSITY_KG_PER_M3;
                            for c in ["b", "c", "d", "e"] {
                                if !t.contains_key(c) {
                                    errors.push(err(
                                        &format!("{key}.{c}"),
                                        "missing",
                                        format!("a number: a custom surface (\"{name}\") needs all of b, c, d, e"),
                                    ));
                                }
                            }
                        }
                    },
                    other => errors.push(err(&format!("{key}.name"), show(other), "a string")),
                }
            }
            let mut num = |c: &str, slot: &mut f64| {
                if let Some(x) = t.get(c) {
                    match x {
                        Value::Float(f) => *slot = *f,
                        Value::Integer(i) => *slot = *i as f64,
                        other => errors.push(err(&format!("{key}.{c}"), show(other), "a number")),
                    }
                }
            };
            let mut coef = s.coefficients;
            num("b", &mut coef.b);
            num("c", &mut coef.c);
            num("d", &mut coef.d);
            num("e", &mut coef.e);
            s.coefficients = coef;
            num("contaminant_depth_mm", &mut s.contaminant_depth_mm);
            num(
                "contaminant_density_kg_per_m3",
                &mut s.contaminant_density_kg_per_m3,
            );
            Some(s)
        }
        other => {
            errors.push(err(
                key,
                show(other),
                "a surface name or a table with name, b, c, d, e",
            ));
            None
        }
    }
}

/// One step of an override's key: a key of a table, or an item of a list by its index from 0
/// (`phase[1]` in `rider.phase[1].throttle`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum KeyStep<'a> {
    Key(&'a str),
    Item(&'a str, usize),
}

/// The steps of a dotted key (`None` if it is not one: a part that is empty, holds other
/// characters than letters, digits and `_`, or an index that is not a whole number).
fn key_steps(key: &str) -> Option<Vec<KeyStep<'_>>> {
    key.split('.')
        .map(|part| {
            let (name, index) = match part.split_once('[') {
                Some((name, rest)) => {
                    let digits = rest.strip_suffix(']')?;
                    if digits.is_empty() || !digits.chars().all(|c| c.is_ascii_digit()) {
                        return None;
                    }
                    (name, Some(digits.parse::<usize>().ok()?))
                }
                None => (part, None),
            };
            if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                return None;
            }
            Some(match index {
                Some(i) => KeyStep::Item(name, i),
                None => KeyStep::Key(name),
            })
        })
        .collect()
}

/// The value at a dotted key of `value` (with items of lists by index, as in overrides:
/// `rider.phase[1].brake_front`), if there is one.
pub fn value_at<'v>(value: &'v Value, key: &str) -> Option<&'v Value> {
    key_steps(key)?
        .into_iter()
        .try_fold(value, |cur, step| match step {
            KeyStep::Key(k) => cur.get(k),
            KeyStep::Item(k, i) => cur.get(k)?.get(i),
        })
}

/// Parse an override `key.path=value`; the key may name an item of a list by its index from 0
/// (`rider.phase[1].brake_front=0.5`, `transmission.ratios[0]=3.0`). The value is read as a
/// TOML value, or as a string if it is not one (so `--set layout=rear` works without quotes).
pub fn parse_override(text: &str) -> Result<(String, Value), ParamError> {
    let Some((key, raw)) = text.split_once('=') else {
        return Err(err("--set", text, "key.path=value, e.g. body.mass_kg=200"));
    };
    let key = key.trim();
    if key_steps(key).is_none() {
        return Err(err(
            "--set",
            text,
            "a dotted key of letters, digits and _, a list's item by its index from 0, e.g. body.mass_kg=200 or rider.phase[1].brake_front=0.5",
        ));
    }
    let raw = raw.trim();
    let value = match toml::from_str::<Table>(&format!("v = {raw}")) {
        Ok(mut t) => t.remove("v").expect("parsed key"),
        Err(_) => Value::String(raw.to_string()),
    };
    Ok((key.to_string(), value))
}

/// Set `key` (checked by [`parse_override`]) to `value` in the scenario's table `t`. A list
/// the scenario does not write is taken from `base` (its preset's parameters) before one of
/// its items is set, so that `--preset paper-icem --set torque_converter.speed_ratio[3]=…`
/// changes that item of the preset's table and keeps the others.
fn set_path(
    t: &mut Table,
    key: &str,
    value: Value,
    base: Option<&Table>,
) -> Result<(), ParamError> {
    let steps = key_steps(key).expect("a key checked by parse_override");
    set_steps(t, base, &steps, &mut String::new(), key, value)
}

fn set_steps(
    cur: &mut Table,
    base: Option<&Table>,
    steps: &[KeyStep<'_>],
    path: &mut String,
    key: &str,
    value: Value,
) -> Result<(), ParamError> {
    let (step, rest) = steps.split_first().expect("a key has a step");
    let name = match *step {
        KeyStep::Key(n) | KeyStep::Item(n, _) => n,
    };
    if !path.is_empty() {
        path.push('.');
    }
    path.push_str(name);
    let below = base.and_then(|b| b.get(name));
    match *step {
        KeyStep::Key(_) if rest.is_empty() => {
            cur.insert(name.to_string(), value);
            Ok(())
        }
        KeyStep::Key(_) => {
            let entry = cur
                .entry(name.to_string())
                .or_insert_with(|| Value::Table(Table::new()));
            // `surface = "wet"` then `--set surface.d=0.5`: start from the named surface
            if let (Value::String(n), "surface") = (&*entry, path.as_str()) {
                let mut sub = Table::new();
                sub.insert("name".into(), Value::String(n.clone()));
                *entry = Value::Table(sub);
            }
            match entry {
                Value::Table(sub) => {
                    set_steps(sub, below.and_then(Value::as_table), rest, path, key, value)
                }
                other => Err(err(path, show(other), "a table (it has sub-keys)")),
            }
        }
        KeyStep::Item(_, i) => {
            if !cur.contains_key(name) {
                match below {
                    Some(list @ Value::Array(_)) => {
                        cur.insert(name.to_string(), list.clone());
                    }
                    _ => {
                        return Err(err(
                            key,
                            show(&value),
                            format!(
                                "an item of a list: {path} is no list of the scenario or of its preset (write the list in the file first)"
                            ),
                        ))
                    }
                }
            }
            let list = match cur.get_mut(name) {
                Some(Value::Array(list)) => list,
                Some(other) => {
                    return Err(err(
                        path,
                        show(other),
                        format!("a list, to take its item [{i}]"),
                    ))
                }
                None => unreachable!("inserted above"),
            };
            let n = list.len();
            let Some(item) = list.get_mut(i) else {
                return Err(err(
                    key,
                    show(&value),
                    if n == 0 {
                        format!("an index of an item: {path} is empty")
                    } else {
                        format!("an index from 0 to {} ({path} has {n} items)", n - 1)
                    },
                ));
            };
            path.push_str(&format!("[{i}]"));
            if rest.is_empty() {
                *item = value;
                return Ok(());
            }
            match item {
                // the preset's own items are not below a list the file wrote
                Value::Table(sub) => set_steps(sub, None, rest, path, key, value),
                other => Err(err(path, show(other), "a table (it has sub-keys)")),
            }
        }
    }
}

/// Parse a scenario from TOML text, then apply the overrides (`key.path=value`). Every
/// problem is reported, each key written in the text with its line and column.
pub fn parse(text: &str, overrides: &[String]) -> Result<Scenario, ParamErrors> {
    let mut errors = Vec::new();
    let mut user: Table = match toml::from_str(text) {
        Ok(t) => t,
        Err(e) => {
            let msg = e.message().trim().to_string();
            let at = e
                .span()
                .map(|s| {
                    let (line, col) = spans::line_col(text, s.start);
                    format!("line {line}, column {col}")
                })
                .unwrap_or_default();
            return Err(ParamErrors(vec![err(
                "(file)",
                at,
                format!("valid TOML: {msg}"),
            )]));
        }
    };
    let mut overridden = Vec::new();
    // the plain keys first, then the items of lists, which may take a list from the preset
    // named (or the powertrain set) by then
    let mut items = Vec::new();
    for o in overrides {
        match parse_override(o) {
            Ok((k, v)) if k.contains('[') => items.push((k, v)),
            Ok((k, v)) => {
                overridden.push(k.clone());
                if let Err(e) = set_path(&mut user, &k, v, None) {
                    errors.push(e);
                }
            }
            Err(e) => errors.push(e),
        }
    }
    if !items.is_empty() {
        let base = match user.get("preset") {
            Some(Value::String(name)) => preset_params(name).ok(),
            _ => match user.get("powertrain") {
                Some(Value::String(s)) if s == "em" => Some(ModelParams::paper_em()),
                _ => Some(ModelParams::paper_icem()),
            },
        };
        let base = base.and_then(|p| match Value::try_from(&p) {
            Ok(Value::Table(t)) => Some(t),
            _ => None,
        });
        for (k, v) in items {
            overridden.push(k.clone());
            // on a copy: a refused item leaves no table behind that would raise other errors
            let mut trial = user.clone();
            match set_path(&mut trial, &k, v, base.as_ref()) {
                Ok(()) => user = trial,
                Err(e) => errors.push(e),
            }
        }
    }
    let format = match user.remove("format") {
        Some(Value::Integer(f)) if FORMATS_READ.contains(&f) => f,
        Some(other) => {
            errors.push(err(
                "format",
                show(&other),
                format!(
                    "{FORMAT_VERSION} (or 1, the previous format; see docs/scenario-format.md \"Format 1\")"
                ),
            ));
            FORMAT_VERSION
        }
        None => {
            errors.push(err(
                "format",
                "missing",
                format!("format = {FORMAT_VERSION} at the top of the file"),
            ));
            FORMAT_VERSION
        }
    };
    let preset = match user.remove("preset") {
        None => None,
        Some(Value::String(s)) => Some(s),
        Some(other) => {
            errors.push(err("preset", show(&other), "a preset name"));
            None
        }
    };
    // the base and where its table is kept (`base_table`): a preset's slot, or the defaults'
    let (base, slot) = match &preset {
        Some(name) => match preset_slot_params(name) {
            Ok((slot, p)) => (p, slot),
            Err(e) => {
                errors.push(e);
                (ModelParams::paper_icem(), DEFAULT_ICEM_SLOT)
            }
        },
        None => match user.get("powertrain") {
            Some(Value::String(s)) if s == "em" => (ModelParams::paper_em(), DEFAULT_EM_SLOT),
            _ => (ModelParams::paper_icem(), DEFAULT_ICEM_SLOT),
        },
    };
    // the keys as written (before checks take bad ones out), for the format-2 rule
    let mut written = Vec::new();
    written_keys(&user, "", &mut written);
    let sections = if format >= 2 {
        Sections::take(
            &mut user,
            reference_table(),
            Keys::All,
            &base.surface,
            &mut errors,
        )
    } else {
        for sec in sections::SECTIONS {
            if let Some(v) = user.remove(sec) {
                errors.push(err(
                    sec,
                    show(&v),
                    format!("format = 2 for a [{sec}] section (format 1 has none)"),
                ));
            }
        }
        Sections::default()
    };
    let surface_value = user.remove("surface");
    check_tree(&mut user, reference_table(), "", Keys::All, &mut errors);
    let surface = match &surface_value {
        Some(v) => resolve_surface("surface", v, &base.surface, &mut errors),
        None => Some(base.surface.clone()),
    };
    let run_user = match user.remove("run") {
        Some(Value::Table(t)) => t,
        _ => Table::new(),
    };
    let mut params: ModelParams = if user.is_empty() {
        // no parameter written (a preset as it is, `run --preset NAME`): the base itself, which
        // is what its table's round trip gives back (test `every_base_is_its_own_round_trip`),
        // without serialising and parsing it (a third of a one-shot run's scenario phase)
        base
    } else {
        let mut base_table = base_table(slot, &base);
        merge(&mut base_table, &user);
        match Value::Table(base_table).try_into() {
            Ok(p) => p,
            Err(e) => {
                errors.push(err("(scenario)", "", format!("consistent parameters: {e}")));
                return Err(located(errors, text, &overridden));
            }
        }
    };
    if let Some(s) = surface {
        params.surface = s;
    }
    let mut run_table = match Value::try_from(RunOptions::default()).expect("serialise") {
        Value::Table(t) => t,
        _ => unreachable!(),
    };
    merge(&mut run_table, &run_user);
    let run: RunOptions = match Value::Table(run_table).try_into() {
        Ok(r) => r,
        Err(e) => {
            errors.push(err("run", "", format!("valid run options: {e}")));
            return Err(located(errors, text, &overridden));
        }
    };
    if format >= 2 {
        let rules = ineffective(&params, &sections);
        for (key, value) in &written {
            if let Some((_, why)) = rules.iter().find(|(r, _)| key == r || is_under(key, r)) {
                errors.push(err(key, show(value), why.clone()));
            }
        }
    }
    let mut c = params.check();
    c.absorb(run.check("run"));
    errors.extend(c.errors);
    let sc = Scenario {
        params,
        run,
        preset,
        sections,
    };
    if errors.is_empty() {
        // the rules between the setup and the parameters, as `Vehicle::build` checks them
        errors.extend(sc.setup().check(&sc.params).errors);
    }
    if errors.is_empty() {
        Ok(sc)
    } else {
        Err(located(errors, text, &overridden))
    }
}

/// Whether `key` is a key inside the table `table` (`engine.inertia_kg_m2` in `engine`), without
/// allocating (the check runs for every key written against every rule).
fn is_under(key: &str, table: &str) -> bool {
    key.strip_prefix(table)
        .is_some_and(|rest| rest.starts_with('.'))
}

/// The errors, each key written in `text` (and not set by an override) with its location.
fn located(mut errors: Vec<ParamError>, text: &str, overridden: &[String]) -> ParamErrors {
    let loc = spans::Locations::of(text);
    for e in &mut errors {
        let from_override = overridden.iter().any(|o| {
            e.key == *o
                || e.key.starts_with(&format!("{o}."))
                || e.key.starts_with(&format!("{o}["))
        });
        if e.at.is_none() && !from_override && e.key != "(file)" {
            e.at = loc.find(&e.key);
        }
    }
    // in the order of the file; problems without a place (a preset's value, an override)
    // after them in the order found
    errors.sort_by_key(|e| e.at.unwrap_or((usize::MAX, 0)));
    ParamErrors(errors)
}

/// [`base_table`]'s slot of [`ModelParams::paper_icem`], a scenario's base without a preset.
const DEFAULT_ICEM_SLOT: usize = PRESET_FILES.len();
/// [`base_table`]'s slot of [`ModelParams::paper_em`] (`powertrain = "em"` without a preset).
const DEFAULT_EM_SLOT: usize = PRESET_FILES.len() + 1;

/// `base` as a TOML table: the same base always has the same slot (a preset's index in
/// [`PRESET_FILES`], or a default's), and its table is serialised on first use and then
/// copied — serialising the parameters was 0.16 M instructions of every sweep case's 6.6 M
/// (`docs/performance.md`).
fn base_table(slot: usize, base: &ModelParams) -> Table {
    static TABLES: [OnceLock<Table>; PRESET_FILES.len() + 2] =
        [const { OnceLock::new() }; PRESET_FILES.len() + 2];
    TABLES[slot]
        .get_or_init(|| match Value::try_from(base).expect("params serialise") {
            Value::Table(t) => t,
            _ => unreachable!("parameters serialise to a table"),
        })
        .clone()
}

/// Parameters of a shipped preset (parsed from its embedded file on first use, then
/// shared; only the preset asked for is parsed).
pub fn preset_params(name: &str) -> Result<ModelParams, ParamError> {
    preset_slot_params(name).map(|(_, p)| p)
}

/// [`preset_params`] with the preset's index in [`PRESET_FILES`] (its [`base_table`] slot).
fn preset_slot_params(name: &str) -> Result<(usize, ModelParams), ParamError> {
    static PARSED: [OnceLock<Result<ModelParams, String>>; PRESET_FILES.len()] =
        [const { OnceLock::new() }; PRESET_FILES.len()];
    match PRESET_FILES.iter().position(|p| p.0 == name) {
        Some(i) => PARSED[i]
            .get_or_init(|| {
                parse(PRESET_FILES[i].2, &[])
                    .map(|s| s.params)
                    .map_err(|e| e.to_string())
            })
            .clone()
            .map(|p| (i, p))
            .map_err(|e| {
                err(
                    "preset",
                    format!("\"{name}\""),
                    format!("a valid preset file: {e}"),
                )
            }),
        None => {
            let names: Vec<&str> = PRESET_FILES.iter().map(|p| p.0).collect();
            let close = names
                .iter()
                .map(|n| (strsim::jaro_winkler(n, name), n))
                .filter(|(s, _)| *s > 0.8)
                .max_by(|a, b| a.0.total_cmp(&b.0))
                .map_or(String::new(), |(_, n)| format!(" (did you mean \"{n}\"?)"));
            Err(err(
                "preset",
                format!("\"{name}\""),
                format!("one of {}{close}", names.join(", ")),
            ))
        }
    }
}

/// A preset as a scenario with overrides (the `--preset NAME --set …` path of the CLI).
pub fn from_preset(name: &str, overrides: &[String]) -> Result<Scenario, ParamErrors> {
    let text = format!(
        "format = {FORMAT_VERSION}\npreset = {}\n",
        Value::String(name.to_string())
    );
    // the text is this function's, not the user's: a line and column in it would point nowhere
    parse(&text, overrides).map_err(|mut e| {
        for p in &mut e.0 {
            p.at = None;
        }
        e
    })
}
