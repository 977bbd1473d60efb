//! `motodyn run`.

use crate::CliError;
use clap::Args;
use motodyn::output::{summary_table, TimeSeriesWriter};
use motodyn::presets::preset;
use motodyn::simulate::{simulate, RunOptions};
use motodyn::vehicle::{DriveLayout, InitialCondition, Vehicle};
use std::fs;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct RunArgs {
    /// Built-in preset (see `motodyn presets`).
    #[arg(long, default_value = "paper-icem")]
    preset: String,
    /// Road surface: dry, wet, snow or ice.
    #[arg(long, default_value = "dry")]
    surface: String,
    /// Output directory (created; must be empty or absent unless --force).
    #[arg(long)]
    out: PathBuf,
    /// Simulated time, s.
    #[arg(long, allow_negative_numbers = true)]
    duration: Option<f64>,
    /// Relative tolerance of the integrator.
    #[arg(long, allow_negative_numbers = true)]
    rtol: Option<f64>,
    /// Drive layout: differential, rear or front.
    #[arg(long, value_parser = ["differential", "rear", "front"])]
    layout: Option<String>,
    /// Initial condition: paper or rest.
    #[arg(long, value_parser = ["paper", "rest"])]
    initial_condition: Option<String>,
    /// Overwrite files in an existing output directory.
    #[arg(long)]
    force: bool,
}

/// Write `bytes` to `path` atomically (temporary name in the same directory, then rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), CliError> {
    let tmp = path.with_extension("tmp~");
    let res = (|| -> std::io::Result<()> {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        fs::rename(&tmp, path)
    })();
    res.map_err(|e| {
        let _ = fs::remove_file(&tmp);
        CliError::Input(format!("cannot write {}: {e}", path.display()))
    })
}

fn prepare_out_dir(dir: &Path, force: bool) -> Result<(), CliError> {
    if dir.exists() {
        if !dir.is_dir() {
            return Err(CliError::Input(format!(
                "--out {}: exists and is not a directory",
                dir.display()
            )));
        }
        let non_empty = fs::read_dir(dir)
            .map_err(|e| CliError::Input(format!("--out {}: {e}", dir.display())))?
            .next()
            .is_some();
        if non_empty && !force {
            return Err(CliError::Input(format!(
                "--out {}: directory is not empty; pass --force to overwrite",
                dir.display()
            )));
        }
    }
    Ok(())
}

pub fn run(a: &RunArgs) -> Result<(), CliError> {
    let mut params = preset(&a.preset, &a.surface).map_err(CliError::Input)?;
    if let Some(l) = &a.layout {
        params.layout = match l.as_str() {
            "rear" => DriveLayout::Rear,
            "front" => DriveLayout::Front,
            _ => DriveLayout::Differential,
        };
    }
    if let Some(ic) = &a.initial_condition {
        params.initial_condition = if ic == "rest" {
            InitialCondition::Rest
        } else {
            InitialCondition::Paper
        };
    }
    let mut opts = RunOptions::default();
    if let Some(d) = a.duration {
        opts.duration_s = d;
    }
    if let Some(r) = a.rtol {
        opts.rtol = r;
    }
    let mut errors = Vec::new();
    if let Err(e) = opts.check("run").finish() {
        errors.extend(e.0.into_iter().map(|e| {
            let flag = match e.key.as_str() {
                "run.duration_s" => "--duration",
                "run.rtol" => "--rtol",
                _ => "run",
            };
            format!("{flag} {}: expected {}", e.value, e.expected)
        }));
    }
    let vehicle = match Vehicle::new(&params) {
        Ok(v) => Some(v),
        Err(e) => {
            errors.extend(e.0.iter().map(|e| e.to_string()));
            None
        }
    };
    if !errors.is_empty() {
        return Err(CliError::Input(errors.join("\n")));
    }
    let vehicle = vehicle.expect("checked above");
    prepare_out_dir(&a.out, a.force)?;
    let (samples, summary, failure) = match simulate(&vehicle, &opts) {
        Ok(r) => (r.samples, r.summary, None),
        Err(f) => (f.samples, f.summary, Some(f.error)),
    };
    fs::create_dir_all(&a.out)
        .map_err(|e| CliError::Input(format!("--out {}: {e}", a.out.display())))?;
    let mut w = TimeSeriesWriter::new(params.powertrain, BufWriter::new(Vec::new()))
        .map_err(|e| CliError::Input(e.to_string()))?;
    for s in &samples {
        w.write(s).map_err(|e| CliError::Input(e.to_string()))?;
    }
    let csv = w
        .finish()
        .map_err(|e| CliError::Input(e.to_string()))?
        .into_inner()
        .map_err(|e| CliError::Input(e.to_string()))?;
    let json = serde_json::to_string_pretty(&serde_json::json!({
        "preset": a.preset,
        "surface": params.surface.name,
        "layout": params.layout.name(),
        "initial_condition": params.initial_condition.name(),
        "rtol": opts.rtol,
        "output_interval_s": opts.output_interval_s,
        "summary": summary,
    }))
    .map_err(|e| CliError::Input(e.to_string()))?;
    // summary fields at top level for scripts, with the run metadata beside them
    let mut value: serde_json::Value = serde_json::from_str(&json).expect("own JSON");
    if let Some(obj) = value.as_object_mut() {
        if let Some(serde_json::Value::Object(s)) = obj.remove("summary") {
            obj.extend(s);
        }
    }
    let json = serde_json::to_string_pretty(&value).expect("own JSON") + "\n";
    write_atomic(&a.out.join("timeseries.csv"), &csv)?;
    write_atomic(&a.out.join("summary.json"), json.as_bytes())?;
    println!(
        "{} on {} ({} layout, {} start), {} s:",
        a.preset,
        params.surface.name,
        params.layout.name(),
        params.initial_condition.name(),
        opts.duration_s
    );
    print!("{}", summary_table(&summary));
    println!("wrote {}/timeseries.csv and summary.json", a.out.display());
    match failure {
        None => Ok(()),
        Some(e) => Err(CliError::Simulation(format!(
            "{e}; {} rows up to t = {} s kept, summary.json has \"complete\": false",
            samples.len(),
            summary.simulated_s
        ))),
    }
}
