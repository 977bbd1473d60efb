//! `motodyn` — command-line front end of the motodyn library.
//!
//! Exit codes: 0 success, 1 simulation failure (rows computed so far are kept and flagged
//! incomplete), 2 usage or input error (nothing written).

mod run;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Longitudinal dynamics of ICE and electric motorcycles on dry, wet, snowy and icy roads.
#[derive(Parser)]
#[command(
    name = "motodyn",
    version,
    about,
    after_help = "Exit codes: 0 success, 1 simulation failure (partial results flagged incomplete), 2 usage or input error (nothing written)."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate one case and write timeseries.csv and summary.json.
    Run(run::RunArgs),
    /// List the built-in presets and surfaces.
    Presets,
}

/// Error of a command, mapped to the documented exit codes.
pub enum CliError {
    /// Bad input: exit 2.
    Input(String),
    /// The simulation failed: exit 1.
    Simulation(String),
}

fn main() -> ExitCode {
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
        Command::Presets => {
            for (name, desc) in motodyn::presets::PRESETS {
                println!("{name:<12} {desc}");
            }
            println!("surfaces: {}", motodyn::road::SURFACE_NAMES.join(", "));
            Ok(())
        }
    };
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
    }
}
