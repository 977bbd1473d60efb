//! `motodyn cycle`: a vehicle ridden over a drive cycle by the speed follower.

use crate::csv_thread::CsvThread;
use crate::files::Staging;
use crate::run::{
    describe, finish_staged, load_scenario, parameters_toml, read_text, OutputArgs, VehicleArgs,
};
use crate::CliError;
use clap::Args;
use motodyn::cycle::CycleReport;
use motodyn::output::TimeSeriesWriter;
use motodyn::rider::SpeedTrace;
use motodyn::simulate::{simulate_streaming_until, Sample};
use motodyn::units::m_s_to_km_h;
use std::fs;
use std::io::{BufWriter, Write};
use std::path::PathBuf;

/// Most memory the rows a cycle run keeps for its report may take, MB.
const MAX_CYCLE_ROWS_MB: f64 = 2000.0;

#[derive(Args)]
pub struct CycleArgs {
    /// The cycle: a built-in name (wmtc-part1, wmtc-part2, wmtc-part3) or a CSV file with the
    /// columns time_s and speed_km_per_h (and optionally grade_percent).
    cycle: String,
    #[command(flatten)]
    vehicle: VehicleArgs,
    /// The road the cycle is ridden on: a route file as `run --route` takes, CSV or TOML
    /// (by distance: surface, grade, curves, speed limits); replaces the scenario's surface,
    /// grade and route. Not with a cycle that has a grade_percent column.
    #[arg(long, value_name = "FILE")]
    route: Option<PathBuf>,
    #[command(flatten)]
    output: OutputArgs,
    /// Interval of the written rows, s (default 0.1).
    #[arg(long, default_value_t = motodyn::cycle::DEFAULT_ROW_INTERVAL_S)]
    interval: f64,
}

fn trace(name: &str) -> Result<SpeedTrace, CliError> {
    if let Some(t) = SpeedTrace::builtin(name) {
        return Ok(t);
    }
    let path = PathBuf::from(name);
    if !path.exists() {
        return Err(CliError::Input(SpeedTrace::not_found(name).to_string()));
    }
    let text = read_text(&path, "cycle files are UTF-8 CSV")?;
    SpeedTrace::from_csv_file(&path, &text).map_err(|e| CliError::Input(e.to_string()))
}

pub fn cycle_cmd(a: &CycleArgs) -> Result<(), CliError> {
    let trace = trace(&a.cycle)?;
    let (mut overrides, flags) = a.vehicle.shorthands.overrides();
    overrides.extend(a.vehicle.set.iter().cloned());
    let (mut sc, source) = load_scenario(
        a.vehicle.scenario.as_deref(),
        a.vehicle.preset.as_deref(),
        &overrides,
        &flags,
    )?;
    // the trace's grade column is the road: it cannot also have another
    let given = a.route.as_ref().map(|p| format!("--route {}", p.display()));
    if let Some(problem) = trace.road_conflict(
        given.as_deref(),
        sc.sections.route.is_some(),
        sc.params.body.grade_deg,
    ) {
        return Err(CliError::Input(problem));
    }
    if let Some(path) = &a.route {
        crate::run::apply_route(&mut sc, path, &overrides)?;
    }
    if !(a.interval.is_finite() && a.interval > 0.0 && a.interval <= 10.0) {
        return Err(CliError::Input(format!(
            "--interval {}: expected an interval in (0, 10] s",
            a.interval
        )));
    }
    // the report and the figures keep every written row: refuse before running what would
    // not fit (a day-long trace at a millisecond)
    let (rows, mb) = motodyn::cycle::kept_rows(trace.duration_s(), a.interval);
    if mb > MAX_CYCLE_ROWS_MB {
        return Err(CliError::Input(format!(
            "--interval {}: {} s of trace would keep {rows:.0} rows ({mb:.0} MB) in memory for the report; expected an interval of at least {} s",
            a.interval,
            trace.duration_s(),
            motodyn::error::num(
                (trace.duration_s() * std::mem::size_of::<Sample>() as f64 / (MAX_CYCLE_ROWS_MB * 1e6))
                    .max(a.interval),
            )
        )));
    }
    let vehicle = motodyn::cycle::follower_vehicle(&sc, &trace)
        .map_err(|e| CliError::Input(describe(&e, &flags, &source)))?;
    let opts = motodyn::cycle::ride_options(&sc, &trace, a.interval);
    let staging = Staging::new(&a.output.out, a.output.force)?;
    let result = (|| -> Result<Option<String>, CliError> {
        let io =
            |e: std::io::Error| CliError::Input(format!("--out {}: {e}", a.output.out.display()));
        let file = fs::File::create(staging.path("timeseries.csv")).map_err(io)?;
        let header = TimeSeriesWriter::new(sc.params.powertrain, BufWriter::new(file))
            .map_err(|e| CliError::Input(e.to_string()))?;
        let mut writer = CsvThread::spawn(header).map_err(|e| CliError::Input(e.to_string()))?;
        let mut rows: Vec<Sample> = Vec::new();
        let outcome = simulate_streaming_until(&vehicle, &opts, |s| {
            if writer.write(s).is_err() {
                return false;
            }
            rows.push(*s);
            true
        });
        writer.finish().map_err(io)?;
        let (summary, failure) = match outcome {
            Ok(s) => (s, None),
            Err(b) => {
                let (e, s) = *b;
                (s, Some(e))
            }
        };
        let report =
            CycleReport::from_run(&vehicle, &rows, &summary).expect("the rider follows the trace");
        // the trace and its band at the rows' times
        let f = vehicle.rider.follower.as_ref().expect("a follower");
        let (dv, dt) = (f.params.band_speed_km_per_h / 3.6, f.params.band_time_s);
        let mut t = Vec::new();
        writeln!(
            t,
            "time_s,speed_km_per_h,target_speed_km_per_h,band_low_km_per_h,band_high_km_per_h"
        )
        .map_err(io)?;
        // the numbers as the time series writes them (shortest round-trip text)
        let mut numbers = motodyn::output::NumberText::default();
        for s in &rows {
            let (lo, hi) = trace.band(s.t, dv, dt);
            let values = [
                s.t,
                m_s_to_km_h(s.obs.vx_m_s),
                m_s_to_km_h(trace.speed_at(s.t)),
                m_s_to_km_h(lo),
                m_s_to_km_h(hi),
            ];
            for (i, x) in values.into_iter().enumerate() {
                if i > 0 {
                    t.push(b',');
                }
                numbers.push(&mut t, x);
            }
            t.push(b'\n');
        }
        staging.write("trace.csv", &t)?;
        let mut value = serde_json::json!({
            "scenario": source,
            "cycle": trace.name,
            "powertrain": sc.params.powertrain,
            "surface": sc.road_name(),
            "rtol": opts.rtol,
            "method": opts.method,
            "output_interval_s": opts.output_interval_s,
            "following": &report,
        });
        if let (Some(obj), serde_json::Value::Object(s)) = (
            value.as_object_mut(),
            serde_json::to_value(&summary).expect("summary serialises"),
        ) {
            obj.insert("run".into(), serde_json::Value::Object(s));
            if let Some(e) = &failure {
                obj.insert(
                    "failure".into(),
                    serde_json::json!({ "error": e.to_string(), "time_s": e.time_s() }),
                );
            }
        }
        let json = serde_json::to_string_pretty(&value).expect("JSON") + "\n";
        staging.write("summary.json", json.as_bytes())?;
        staging.write("parameters.toml", parameters_toml(&sc)?.as_bytes())?;
        if !a.output.no_plots && !rows.is_empty() {
            motodyn_studies::plot::cycle_figures(&staging.dir, &rows, &trace, dv, dt, &report)
                .map_err(|e| CliError::Input(e.to_string()))?;
        }
        let e = &report.energy;
        println!(
            "{} on {} by {source}: {:.2} km in {} s",
            trace.name,
            sc.road_name(),
            e.distance_km,
            report.trace_duration_s
        );
        println!(
            "  followed: {} of {} rows outside the band (±{} km/h, ±{} s); worst error {:.2} km/h, rms {:.2} km/h",
            report.rows_outside,
            report.rows,
            report.band_speed_km_per_h,
            report.band_time_s,
            report.worst_speed_error_km_per_h,
            report.rms_speed_error_km_per_h
        );
        for x in report.excursions.iter().take(10) {
            println!(
                "    {:.1}–{:.1} s: {} the band by up to {:.2} km/h ({:?}{})",
                x.start_s,
                x.end_s,
                if x.above { "above" } else { "below" },
                x.worst_km_per_h,
                x.cause,
                if x.tolerated { ", tolerated" } else { "" }
            );
        }
        if !report.excursions.is_empty() {
            println!(
                "    {} of {} intervals not tolerated (tolerated: shorter than 2 s, or below the band at full power)",
                report.excursions_not_tolerated,
                report.excursions.len()
            );
        }
        if report.excursions.len() > 10 {
            println!(
                "    … {} more in summary.json",
                report.excursions.len() - 10
            );
        }
        println!(
            "  energy: {:.1} Wh/km net ({:.1} drawn, {:.1} regenerated)",
            e.net_wh_per_km, e.drawn_wh_per_km, e.regenerated_wh_per_km
        );
        if let (Some(l), Some(co2), Some(eff)) =
            (e.fuel_l_per_100km, e.co2_g_per_km, e.engine_efficiency)
        {
            println!(
                "  fuel: {l:.2} l/100 km, CO2 {co2:.0} g/km; net brake work over fuel energy {:.1} %",
                100.0 * eff
            );
        }
        if let (Some(s0), Some(s1), Some(r)) = (e.soc_start, e.soc_end, e.range_km) {
            println!("  SOC {s0:.3} → {s1:.3}; range from full at this consumption {r:.0} km");
        }
        println!(
            "  energy balance residual {:.2e} (relative)",
            summary.energy.relative_residual
        );
        Ok(failure.map(|e| format!("{e}; rows up to t = {} s kept", summary.simulated_s)))
    })();
    finish_staged(staging, result, &a.output.out)
}
