//! Writers for the outputs of docs/model.md §16: the time series as CSV (units in the header) and the
//! summary as JSON and as a short text table.

use crate::chassis::body::LiftOff;
use crate::simulate::{Sample, Summary};
use crate::units::{m_s_to_km_h, rad_s_to_rpm};
use crate::vehicle::{Entry, PowertrainKind};
use std::io::Write;

/// How a channel's value is read from a sample.
#[derive(Clone, Copy)]
pub enum Value {
    /// A number.
    Number(fn(&Sample) -> f64),
    /// A word.
    Text(fn(&Sample) -> &'static str),
}

/// One output channel of the time series: its CSV column name (unit in the name), unit,
/// meaning, and which powertrain has it.
#[derive(Clone, Copy)]
pub struct Channel {
    /// Column name.
    pub name: &'static str,
    /// Unit (`1` for dimensionless).
    pub unit: &'static str,
    /// What it is.
    pub meaning: &'static str,
    /// `None`: every vehicle; otherwise only that powertrain.
    pub only: Option<PowertrainKind>,
    /// The value.
    pub value: Value,
}

const ICEM: Option<PowertrainKind> = Some(PowertrainKind::Icem);
const EM: Option<PowertrainKind> = Some(PowertrainKind::Em);

macro_rules! ch {
    ($name:literal, $unit:literal, $only:expr, $meaning:literal, |$s:ident| $e:expr) => {
        Channel {
            name: $name,
            unit: $unit,
            meaning: $meaning,
            only: $only,
            value: Value::Number(|$s: &Sample| $e),
        }
    };
}

/// The output channels, in CSV column order: the one table the CSV header, the rows and
/// `docs/outputs.md` are generated from.
pub const CHANNELS: &[Channel] = &[
    ch!("time_s", "s", None, "time", |s| s.t),
    ch!(
        "position_m",
        "m",
        None,
        "distance of the centre of gravity along the road",
        |s| s.obs.x_m
    ),
    ch!("speed_km_per_h", "km/h", None, "vehicle speed vx", |s| {
        m_s_to_km_h(s.obs.vx_m_s)
    }),
    ch!(
        "acceleration_m_per_s2",
        "m/s²",
        None,
        "longitudinal acceleration dvx/dt",
        |s| s.obs.accel_m_s2
    ),
    ch!(
        "wheel_speed_front_rad_per_s",
        "rad/s",
        None,
        "front wheel speed ωf",
        |s| s.obs.omega_front
    ),
    ch!(
        "wheel_speed_rear_rad_per_s",
        "rad/s",
        None,
        "rear wheel speed ωr",
        |s| s.obs.omega_rear
    ),
    ch!(
        "slip_front",
        "1",
        None,
        "front slip ratio κf (kinematic)",
        |s| s.obs.slip_front
    ),
    ch!(
        "slip_rear",
        "1",
        None,
        "rear slip ratio κr (kinematic)",
        |s| s.obs.slip_rear
    ),
    ch!(
        "normal_load_front_n",
        "N",
        None,
        "normal load per front wheel Fzf",
        |s| s.obs.fz_front_n
    ),
    ch!(
        "normal_load_rear_n",
        "N",
        None,
        "normal load per rear wheel Fzr",
        |s| s.obs.fz_rear_n
    ),
    ch!(
        "force_front_n",
        "N",
        None,
        "longitudinal ground force per front wheel Fxf",
        |s| s.obs.fx_front_n
    ),
    ch!(
        "force_rear_n",
        "N",
        None,
        "longitudinal ground force per rear wheel Fxr",
        |s| s.obs.fx_rear_n
    ),
    ch!("drag_n", "N", None, "aerodynamic drag Fd", |s| s.obs.drag_n),
    ch!("engine_speed_rpm", "rpm", ICEM, "engine speed ωe", |s| {
        rad_s_to_rpm(s.obs.prime_speed)
    }),
    ch!(
        "engine_torque_n_m",
        "N·m",
        ICEM,
        "engine shaft torque Te − Tf (after friction; Te without)",
        |s| s.obs.prime_torque_n_m
    ),
    ch!("throttle", "1", ICEM, "throttle u (after its lag)", |s| s
        .obs
        .throttle),
    ch!(
        "gear",
        "1",
        ICEM,
        "gear engaged (1 = first; 0 while a shift interrupts the drive; 1 without a gearbox)",
        |s| s.obs.gear
    ),
    ch!(
        "gear_ratio",
        "1",
        ICEM,
        "ratio of the gear stage: the simple gear's, the engaged gearbox ratio (primary × gear), or the CVT's variator ratio",
        |s| s.obs.gear_ratio
    ),
    ch!(
        "fuel_rate_g_per_s",
        "g/s",
        ICEM,
        "fuel mass flow (0 without a fuel model)",
        |s| s.obs.fuel_rate_kg_s * 1e3
    ),
    ch!(
        "turbine_speed_rpm",
        "rpm",
        ICEM,
        "converter turbine speed ωT",
        |s| rad_s_to_rpm(s.obs.turbine_speed)
    ),
    ch!(
        "converter_speed_ratio",
        "1",
        ICEM,
        "converter speed ratio ωT/ωI",
        |s| s.obs.converter_speed_ratio
    ),
    ch!(
        "engine_power_w",
        "W",
        ICEM,
        "engine shaft power Te·ωe",
        |s| s.obs.source_power_w
    ),
    ch!(
        "turbine_power_w",
        "W",
        ICEM,
        "turbine output power TT·ωT",
        |s| s.obs.gear_input_power_w
    ),
    ch!("motor_speed_rpm", "rpm", EM, "motor speed ωm", |s| {
        rad_s_to_rpm(s.obs.prime_speed)
    }),
    ch!(
        "motor_torque_n_m",
        "N·m",
        EM,
        "motor torque: k·i (DC motor), shaft torque (PMSM drive; negative while regenerating)",
        |s| s.obs.prime_torque_n_m
    ),
    ch!(
        "duty",
        "1",
        EM,
        "PWM duty cycle (DC motor); the throttle u (PMSM drive)",
        |s| s.obs.throttle
    ),
    ch!("soc", "1", EM, "battery state of charge", |s| s.obs.soc),
    ch!(
        "current_a",
        "A",
        EM,
        "armature current i (DC motor); q-axis current T/kt (PMSM drive)",
        |s| s.obs.current_a
    ),
    ch!(
        "battery_current_a",
        "A",
        EM,
        "battery current ib (discharge positive; negative while regenerating)",
        |s| s.obs.battery_current_a
    ),
    ch!(
        "terminal_voltage_v",
        "V",
        EM,
        "battery terminal voltage",
        |s| s.obs.terminal_voltage_v
    ),
    ch!(
        "battery_power_w",
        "W",
        EM,
        "battery chemical power V(x)·ib",
        |s| s.obs.source_power_w
    ),
    ch!("motor_shaft_power_w", "W", EM, "motor shaft power", |s| s
        .obs
        .gear_input_power_w),
    ch!(
        "final_drive_power_w",
        "W",
        None,
        "power into the final drive TD·ωD",
        |s| s.obs.final_drive_power_w
    ),
    ch!(
        "traction_power_w",
        "W",
        None,
        "traction power at the ground n·(Fxf + Fxr)·vx",
        |s| s.obs.traction_power_w
    ),
    ch!(
        "brake_torque_front_n_m",
        "N·m",
        None,
        "front brake friction torque per wheel",
        |s| s.obs.brake_front_n_m
    ),
    ch!(
        "brake_torque_rear_n_m",
        "N·m",
        None,
        "rear brake friction torque per wheel",
        |s| s.obs.brake_rear_n_m
    ),
    ch!(
        "throttle_command",
        "1",
        None,
        "the rider's throttle command",
        |s| s.obs.inputs.throttle
    ),
    ch!(
        "brake_command_front",
        "1",
        None,
        "the rider's front brake command",
        |s| s.obs.inputs.brake_front
    ),
    ch!(
        "brake_command_rear",
        "1",
        None,
        "the rider's rear brake command",
        |s| s.obs.inputs.brake_rear
    ),
    ch!(
        "drive_connected",
        "1",
        None,
        "1 when the drive is connected to the wheels, 0 when not",
        |s| {
            if s.obs.inputs.drive_connected {
                1.0
            } else {
                0.0
            }
        }
    ),
    ch!(
        "lateral_acceleration_m_per_s2",
        "m/s²",
        None,
        "lateral acceleration of the turn v²/R under the centre of gravity (0 on a straight)",
        |s| s.obs.lateral_accel_m_s2
    ),
    ch!(
        "lean_deg",
        "°",
        None,
        "lean angle of the steady turn (docs/model.md §8.6)",
        |s| s.obs.lean_rad.to_degrees()
    ),
    ch!(
        "lateral_friction_use_front",
        "1",
        None,
        "share of the front tire's grip its lateral force takes, |Fyf|/Fpf",
        |s| s.obs.lateral_use_front
    ),
    ch!(
        "lateral_friction_use_rear",
        "1",
        None,
        "share of the rear tire's grip its lateral force takes",
        |s| s.obs.lateral_use_rear
    ),
    ch!(
        "friction_use_front",
        "1",
        None,
        "share of the front tire's grip its longitudinal and lateral forces take together, √((Fx/Fp)² + (Fy/Fp)²)",
        |s| s.obs.friction_use_front
    ),
    ch!(
        "friction_use_rear",
        "1",
        None,
        "same for the rear tire",
        |s| s.obs.friction_use_rear
    ),
    Channel {
        name: "lift_off",
        unit: "—",
        meaning: "which wheel is off the ground: none, front (wheelie) or rear (stoppie)",
        only: None,
        value: Value::Text(|s: &Sample| lift_name(s.obs.lift_off)),
    },
];

/// The channels of a powertrain, in column order.
pub fn channels(kind: PowertrainKind) -> impl Iterator<Item = &'static Channel> {
    CHANNELS
        .iter()
        .filter(move |c| c.only.is_none_or(|k| k == kind))
}

/// Column names of the time-series CSV for a powertrain, units in the names.
pub fn columns(kind: PowertrainKind) -> Vec<&'static str> {
    channels(kind).map(|c| c.name).collect()
}

fn lift_name(l: LiftOff) -> &'static str {
    match l {
        LiftOff::None => "none",
        LiftOff::Front => "front",
        LiftOff::Rear => "rear",
    }
}

/// Numeric values of one row, in the order of [`columns`] (text columns excluded).
pub fn row_values(kind: PowertrainKind, s: &Sample) -> Vec<f64> {
    channels(kind)
        .filter_map(|c| match c.value {
            Value::Number(f) => Some(f(s)),
            Value::Text(_) => None,
        })
        .collect()
}

/// `docs/outputs.md`: every output channel and every energy-ledger entry, generated from
/// [`CHANNELS`] and [`Entry::ALL`] (a test keeps the file current).
pub fn outputs_markdown() -> String {
    let mut o = String::from(
        "# Outputs\n\nGenerated from `crates/motodyn/src/output.rs` (`CHANNELS`) and \
         `crates/motodyn/src/vehicle/ledger.rs` (`Entry`) — do not edit by hand; \
         `MOTODYN_BLESS=1 cargo test -p motodyn --test tests docs_outputs` rewrites it.\n\n\
         ## Time series (`timeseries.csv`)\n\nOne row per output step; the unit is in every column name.\n\n\
         | column | unit | powertrain | meaning |\n|---|---|---|---|\n",
    );
    for c in CHANNELS {
        let only = match c.only {
            None => "all",
            Some(PowertrainKind::Icem) => "icem",
            Some(PowertrainKind::Em) => "em",
        };
        o.push_str(&format!(
            "| `{}` | {} | {} | {} |\n",
            c.name, c.unit, only, c.meaning
        ));
    }
    o.push_str(
        "\n## Energy ledger (`summary.json` → `energy`)\n\nEach entry is integrated with the states \
         (J); a vehicle has the entries of its components. The balance \
         `source = stored_change + Σ losses + residual` is checked by the tests.\n\n\
         | key | meaning |\n|---|---|\n",
    );
    for e in Entry::ALL {
        o.push_str(&format!("| `{}_j` | {} |\n", e.name(), e.meaning()));
    }
    o
}

/// Streaming CSV writer of the time series: each row is built in a byte buffer (numbers need
/// no quoting; a text field is quoted by the CSV rules when it needs it) and handed to the
/// inner writer in blocks of about 64 KiB.
pub struct TimeSeriesWriter<W: Write> {
    rows: RowText,
    out: W,
    buf: Vec<u8>,
}

/// The text of time-series rows: each row's numbers (and text fields) in column order, as
/// [`TimeSeriesWriter`] writes them. A copy ([`TimeSeriesWriter::row_text`]) formats rows on
/// another thread, byte for byte the same.
#[derive(Clone)]
pub struct RowText {
    /// The powertrain's channels, in column order (selected once, not per row).
    channels: Vec<&'static Channel>,
    numbers: NumberText,
}

impl RowText {
    /// Append the row of `s`, its line break included, to `out`.
    #[inline]
    pub fn push(&mut self, out: &mut Vec<u8>, s: &Sample) {
        for (i, c) in self.channels.iter().enumerate() {
            if i > 0 {
                out.push(b',');
            }
            match c.value {
                Value::Number(f) => self.numbers.push(out, f(s)),
                Value::Text(f) => push_field(out, f(s)),
            }
        }
        out.push(b'\n');
    }
}

/// The text of numbers in motodyn's CSV files: the shortest representation that round-trips
/// (Żmij: the same digits as `{}` and Ryū, faster than both — the CSV was most of a whole
/// `motodyn run`, docs/performance.md), `NaN` and `inf` spelled as Rust does, integral values
/// without ".0" (`3`, not `3.0`).
#[derive(Default)]
pub struct NumberText(zmij::Buffer);

impl Clone for NumberText {
    /// A fresh scratch buffer (it holds no state between numbers).
    fn clone(&self) -> Self {
        Self::default()
    }
}

impl NumberText {
    /// Append the text of `x` to `out`.
    #[inline]
    pub fn push(&mut self, out: &mut Vec<u8>, x: f64) {
        let text = self.0.format(x);
        let text = text.strip_suffix(".0").unwrap_or(text);
        out.extend_from_slice(text.as_bytes());
    }
}

/// Append `field` to a CSV row, quoted if it holds a comma, a quote or a line break.
fn push_field(buf: &mut Vec<u8>, field: &str) {
    if field
        .bytes()
        .any(|b| matches!(b, b',' | b'"' | b'\n' | b'\r'))
    {
        buf.push(b'"');
        for b in field.bytes() {
            if b == b'"' {
                buf.push(b'"');
            }
            buf.push(b);
        }
        buf.push(b'"');
    } else {
        buf.extend_from_slice(field.as_bytes());
    }
}

impl<W: Write> TimeSeriesWriter<W> {
    /// Start a CSV on `w` and write its header.
    pub fn new(kind: PowertrainKind, w: W) -> std::io::Result<Self> {
        let channels: Vec<&'static Channel> = channels(kind).collect();
        let mut buf = Vec::with_capacity(1 << 17);
        for (i, c) in channels.iter().enumerate() {
            if i > 0 {
                buf.push(b',');
            }
            push_field(&mut buf, c.name);
        }
        buf.push(b'\n');
        Ok(Self {
            rows: RowText {
                channels,
                numbers: NumberText::default(),
            },
            out: w,
            buf,
        })
    }

    /// Append one row.
    pub fn write(&mut self, s: &Sample) -> std::io::Result<()> {
        self.rows.push(&mut self.buf, s);
        self.spill()
    }

    /// Append rows formatted elsewhere by a copy of [`row_text`](Self::row_text).
    pub fn write_text(&mut self, rows: &[u8]) -> std::io::Result<()> {
        self.buf.extend_from_slice(rows);
        self.spill()
    }

    /// A formatter of this writer's rows, for another thread.
    pub fn row_text(&self) -> RowText {
        self.rows.clone()
    }

    /// Hand the buffer to the inner writer once it holds 64 KiB.
    fn spill(&mut self) -> std::io::Result<()> {
        if self.buf.len() >= 1 << 16 {
            self.out.write_all(&self.buf)?;
            self.buf.clear();
        }
        Ok(())
    }

    /// Write what is buffered, flush and return the inner writer.
    pub fn finish(mut self) -> std::io::Result<W> {
        self.out.write_all(&self.buf)?;
        self.buf.clear();
        self.out.flush()?;
        Ok(self.out)
    }
}

fn opt(v: Option<f64>) -> String {
    v.map_or("never".to_string(), |t| format!("{t:.2} s"))
}

/// A short human-readable table of the summary.
pub fn summary_table(s: &Summary) -> String {
    let mut out = String::new();
    let mut line = |k: &str, v: String| out.push_str(&format!("  {k:<28} {v}\n"));
    line(
        "speed at end",
        format!("{:.2} km/h", s.final_speed_km_per_h),
    );
    line("max speed", format!("{:.2} km/h", s.max_speed_km_per_h));
    line("time to 50 km/h", opt(s.time_to_50_km_per_h_s));
    line("time to 100 km/h", opt(s.time_to_100_km_per_h_s));
    line("distance", format!("{:.1} m", s.distance_m));
    line(
        "final slip front / rear",
        format!("{:.4} / {:.4}", s.final_slip_front, s.final_slip_rear),
    );
    line(
        "peak slip front / rear",
        format!(
            "{:.3} (t = {:.2} s) / {:.3} (t = {:.2} s)",
            s.peak_slip_front, s.peak_slip_front_time_s, s.peak_slip_rear, s.peak_slip_rear_time_s
        ),
    );
    line("slip settles front / rear", {
        let show = |t: Option<f64>| t.map_or("not settled".to_string(), |t| format!("{t:.2} s"));
        format!(
            "{} / {}",
            show(s.slip_settle_time_front_s),
            show(s.slip_settle_time_rear_s)
        )
    });
    line("energy drawn", format!("{:.1} kJ", s.energy_drawn_j / 1e3));
    line(
        "energy balance residual",
        format!("{:.2e} (relative)", s.energy.relative_residual),
    );
    let lifts = if s.lift_off.is_empty() {
        "none".to_string()
    } else {
        s.lift_off
            .iter()
            .map(|e| {
                format!(
                    "{} wheel {:.2}–{} s",
                    lift_name(e.wheel),
                    e.start_s,
                    e.end_s.map_or("end".into(), |t| format!("{t:.2}"))
                )
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    line("lift-off", lifts);
    line(
        "solver",
        format!(
            "{} steps, {} rejected, {} rhs, {} jacobians, {} LU",
            s.solver.steps,
            s.solver.rejected_steps,
            s.solver.rhs_evaluations,
            s.solver.jacobians,
            s.solver.factorisations
        ),
    );
    if !s.complete {
        line(
            "INCOMPLETE",
            format!("stopped at t = {:.4} s", s.simulated_s),
        );
    }
    out
}
