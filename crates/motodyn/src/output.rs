//! Writers for the outputs of spec §5: the time series as CSV (units in the header) and the
//! summary as JSON and as a short text table.

use crate::chassis::body::LiftOff;
use crate::simulate::{Sample, Summary};
use crate::units::{m_s_to_km_h, rad_s_to_rpm};
use crate::vehicle::PowertrainKind;
use std::io::Write;

/// Column names of the time-series CSV for a powertrain, units in the names.
pub fn columns(kind: PowertrainKind) -> Vec<&'static str> {
    let mut c = vec![
        "time_s",
        "position_m",
        "speed_km_per_h",
        "acceleration_m_per_s2",
        "wheel_speed_front_rad_per_s",
        "wheel_speed_rear_rad_per_s",
        "slip_front",
        "slip_rear",
        "normal_load_front_n",
        "normal_load_rear_n",
        "force_front_n",
        "force_rear_n",
        "drag_n",
    ];
    match kind {
        PowertrainKind::Icem => c.extend([
            "engine_speed_rpm",
            "engine_torque_n_m",
            "throttle",
            "turbine_speed_rpm",
            "converter_speed_ratio",
            "engine_power_w",
            "turbine_power_w",
        ]),
        PowertrainKind::Em => c.extend([
            "motor_speed_rpm",
            "motor_torque_n_m",
            "duty",
            "soc",
            "current_a",
            "terminal_voltage_v",
            "battery_power_w",
            "motor_shaft_power_w",
        ]),
    }
    c.extend(["final_drive_power_w", "traction_power_w", "lift_off"]);
    c
}

fn lift_name(l: LiftOff) -> &'static str {
    match l {
        LiftOff::None => "none",
        LiftOff::Front => "front",
        LiftOff::Rear => "rear",
    }
}

/// Values of one row, in the order of [`columns`] (the last column, lift-off, excluded).
pub fn row_values(kind: PowertrainKind, s: &Sample) -> Vec<f64> {
    let o = &s.obs;
    let mut v = vec![
        s.t,
        o.x_m,
        m_s_to_km_h(o.vx_m_s),
        o.accel_m_s2,
        o.omega_front,
        o.omega_rear,
        o.slip_front,
        o.slip_rear,
        o.fz_front_n,
        o.fz_rear_n,
        o.fx_front_n,
        o.fx_rear_n,
        o.drag_n,
    ];
    match kind {
        PowertrainKind::Icem => v.extend([
            rad_s_to_rpm(o.prime_speed),
            o.prime_torque_n_m,
            o.throttle,
            rad_s_to_rpm(o.turbine_speed),
            o.converter_speed_ratio,
            o.source_power_w,
            o.gear_input_power_w,
        ]),
        PowertrainKind::Em => v.extend([
            rad_s_to_rpm(o.prime_speed),
            o.prime_torque_n_m,
            o.throttle,
            o.soc,
            o.current_a,
            o.terminal_voltage_v,
            o.source_power_w,
            o.gear_input_power_w,
        ]),
    }
    v.extend([o.final_drive_power_w, o.traction_power_w]);
    v
}

/// Streaming CSV writer of the time series.
pub struct TimeSeriesWriter<W: Write> {
    kind: PowertrainKind,
    csv: csv::Writer<W>,
    buf: String,
}

impl<W: Write> TimeSeriesWriter<W> {
    /// Start a CSV on `w` and write its header.
    pub fn new(kind: PowertrainKind, w: W) -> std::io::Result<Self> {
        let mut csv = csv::Writer::from_writer(w);
        csv.write_record(columns(kind))
            .map_err(std::io::Error::other)?;
        Ok(Self {
            kind,
            csv,
            buf: String::new(),
        })
    }

    /// Append one row.
    pub fn write(&mut self, s: &Sample) -> std::io::Result<()> {
        use std::fmt::Write as _;
        for v in row_values(self.kind, s) {
            self.buf.clear();
            // shortest representation that round-trips
            let _ = write!(self.buf, "{v}");
            self.csv
                .write_field(self.buf.as_bytes())
                .map_err(std::io::Error::other)?;
        }
        self.csv
            .write_field(lift_name(s.obs.lift_off))
            .map_err(std::io::Error::other)?;
        self.csv
            .write_record(None::<&[u8]>)
            .map_err(std::io::Error::other)
    }

    /// Flush and return the inner writer.
    pub fn finish(self) -> std::io::Result<W> {
        self.csv
            .into_inner()
            .map_err(|e| std::io::Error::other(e.to_string()))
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
    line(
        "slip settles front / rear",
        format!(
            "{:.2} s / {:.2} s",
            s.slip_settle_time_front_s, s.slip_settle_time_rear_s
        ),
    );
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
