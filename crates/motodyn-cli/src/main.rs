//! `motodyn` — command-line front end of the motodyn library.
//!
//! Exit codes: 0 success, 1 simulation failure (rows computed so far are kept and flagged
//! incomplete), 2 usage or input error (nothing written).

mod csv_thread;
mod cycle;
mod files;
mod fmu;
mod run;
mod study;
mod sweep;
mod timings;

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// Longitudinal dynamics of ICE and electric motorcycles on dry, wet, snowy and icy roads.
#[derive(Parser)]
#[command(
    name = "motodyn",
    version,
    about,
    after_help = "Exit codes:\n  0  success\n  1  simulation failure (rows computed so far are kept, summary says \"complete\": false)\n  2  usage or input error (nothing is written)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate one case: timeseries.csv, summary.json and figures in --out.
    Run(run::RunArgs),
    /// Check a scenario, sweep, route or drive-cycle file and report every problem at once
    /// (exit 2 if any).
    Validate {
        /// The file: a scenario or a sweep (TOML), a route (CSV or TOML), a drive cycle (CSV).
        file: PathBuf,
        /// Override a parameter, as in `run` (repeatable; scenario files only).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// What the file is (default: told from its content: a CSV with a time_s column is a
        /// drive cycle, another CSV a route; TOML with [axes] or [base] a sweep, with only
        /// [[route.segment]] a route; anything else a scenario).
        #[arg(long, value_enum)]
        kind: Option<run::FileKind>,
    },
    /// List the built-in presets and surfaces.
    Presets,
    /// Print the JSON Schema of scenario files (for editors: `motodyn schema > motodyn.schema.json`).
    Schema,
    /// Run the study's four cases and write the reproduction report with Figures 2–5.
    Reproduce(study::ReproduceArgs),
    /// Suitable speeds per surface: paper metric, stopping distances with and without ABS,
    /// and the highest speed that stops within each sight distance.
    Advise(study::AdviseArgs),
    /// Ride a drive cycle (WMTC parts or a CSV trace) with the speed-following rider: how
    /// well it followed, the energy per km, figures.
    Cycle(cycle::CycleArgs),
    /// Run a parameter sweep in parallel: one summary row per case.
    Sweep(sweep::SweepArgs),
    /// Calibrate scenario parameters to targets (summary values or a measured speed trace).
    Fit(study::FitArgs),
    /// Pack the vehicle as an FMI 2.0 co-simulation FMU (inputs throttle, brakes, grade,
    /// friction scale, and the gear with a gearbox; numeric keys as parameters): see docs/fmu.md.
    ExportFmu(fmu::ExportFmuArgs),
}

/// Error of a command, mapped to the documented exit codes.
pub enum CliError {
    /// Bad input: exit 2.
    Input(String),
    /// The simulation failed: exit 1.
    Simulation(String),
    /// The command ran but did not achieve what it was asked (a fit that missed its
    /// targets): exit 1, its results written.
    Unmet(String),
}

fn main() -> ExitCode {
    timings::start();
    // behave like other command-line tools when the reader of stdout goes away (`| head`)
    #[cfg(unix)]
    // SAFETY: resetting a signal disposition at start-up, before any thread exists
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    files::install_interrupt_cleanup();
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let res = match cli.command {
        Command::Run(a) => run::run(&a),
        Command::Validate { file, set, kind } => run::validate(&file, &set, kind),
        Command::Reproduce(a) => study::reproduce_cmd(&a),
        Command::Fit(a) => study::fit_cmd(&a),
        Command::Advise(a) => study::advise_cmd(&a),
        Command::Sweep(a) => sweep::sweep_cmd(&a),
        Command::Cycle(a) => cycle::cycle_cmd(&a),
        Command::ExportFmu(a) => fmu::export_fmu(&a),
        Command::Schema => {
            let schema = motodyn::scenario::schema::json_schema();
            match serde_json::to_string_pretty(&schema) {
                Ok(text) => {
                    println!("{text}");
                    Ok(())
                }
                Err(e) => Err(CliError::Input(format!(
                    "the schema does not serialise: {e}"
                ))),
            }
        }
        Command::Presets => {
            for (name, desc) in motodyn::presets::list() {
                println!("{name:<14} {desc}");
                for line in motodyn::presets::sources(name).unwrap_or_default() {
                    println!("{:<14}   {line}", "");
                }
                println!(
                    "{:<14}   (every value and its source: scenarios/{name}.toml)",
                    ""
                );
            }
            println!("surfaces: {}", motodyn::road::SURFACE_NAMES.join(", "));
            Ok(())
        }
    };
    if let Some(t) = timings::report() {
        eprint!("{t}");
    }
    match res {
        Ok(()) => ExitCode::SUCCESS,
        Err(CliError::Input(msg)) => {
            eprintln!("error: {msg}");
            ExitCode::from(2)
        }
        Err(CliError::Simulation(msg)) => {
            eprintln!("simulation failed: {msg}");
            ExitCode::from(1)
        }
        Err(CliError::Unmet(msg)) => {
            eprintln!("failed: {msg}");
            ExitCode::from(1)
        }
    }
}
