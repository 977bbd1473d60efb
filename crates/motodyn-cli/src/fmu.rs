//! `motodyn export-fmu`: pack a scenario's vehicle as an FMI 2.0 co-simulation FMU
//! (`docs/fmu.md`): `modelDescription.xml`, the binary of this platform
//! (`binaries/<platform>/motodyn.<so|dylib|dll>`, the `motodyn-fmu` crate's library) and the
//! scenario (`resources/scenario.toml`, every parameter written out).

use crate::run::{describe, load_scenario, VehicleArgs};
use crate::CliError;
use clap::Args;
use motodyn_fmu::description::{self, MODEL_IDENTIFIER, SCENARIO_RESOURCE};
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// Arguments of `export-fmu`.
#[derive(Args)]
pub struct ExportFmuArgs {
    #[command(flatten)]
    pub vehicle: VehicleArgs,
    /// The FMU to write (a file name ending in .fmu).
    #[arg(long)]
    pub out: PathBuf,
    /// Replace an existing FMU file.
    #[arg(long)]
    pub force: bool,
    /// The FMU binary to pack (default: the motodyn-fmu library next to this executable,
    /// built by `cargo build --release -p motodyn-fmu`; or $MOTODYN_FMU_LIB).
    #[arg(long, value_name = "PATH")]
    pub lib: Option<PathBuf>,
}

/// The FMI platform folder of this build.
fn platform() -> Result<&'static str, CliError> {
    match (std::env::consts::OS, cfg!(target_pointer_width = "64")) {
        ("linux", true) => Ok("linux64"),
        ("linux", false) => Ok("linux32"),
        ("macos", true) => Ok("darwin64"),
        ("windows", true) => Ok("win64"),
        ("windows", false) => Ok("win32"),
        (os, _) => Err(CliError::Input(format!(
            "export-fmu: FMI 2.0 names no binaries folder for {os}"
        ))),
    }
}

/// The FMU binary: --lib, $MOTODYN_FMU_LIB, or the library next to this executable.
fn find_library(given: Option<&Path>) -> Result<PathBuf, CliError> {
    let file = format!(
        "{}motodyn_fmu{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    );
    let (path, from) = match (given, std::env::var_os("MOTODYN_FMU_LIB")) {
        (Some(p), _) => (p.to_path_buf(), "--lib"),
        (None, Some(p)) => (PathBuf::from(p), "MOTODYN_FMU_LIB"),
        (None, None) => {
            let exe = std::env::current_exe().map_err(|e| {
                CliError::Input(format!("export-fmu: where is this executable? {e}"))
            })?;
            let dir = exe.parent().unwrap_or(Path::new("."));
            (dir.join(&file), "next to the motodyn executable")
        }
    };
    if path.is_file() {
        Ok(path)
    } else {
        Err(CliError::Input(format!(
            "export-fmu: the FMU binary {} ({from}) does not exist: build it with `cargo build --release -p motodyn-fmu` (it is written next to target/release/motodyn), or give --lib PATH to a {file}",
            path.display()
        )))
    }
}

/// `motodyn export-fmu`.
pub fn export_fmu(a: &ExportFmuArgs) -> Result<(), CliError> {
    let out = &a.out;
    if out.extension().and_then(|e| e.to_str()) != Some("fmu") {
        return Err(CliError::Input(format!(
            "--out {}: expected a file name ending in .fmu",
            out.display()
        )));
    }
    if out.is_dir() {
        return Err(CliError::Input(format!(
            "--out {}: is a directory; expected an .fmu file",
            out.display()
        )));
    }
    if out.exists() && !a.force {
        return Err(CliError::Input(format!(
            "--out {}: exists (give --force to replace it)",
            out.display()
        )));
    }
    let v = &a.vehicle;
    let (mut overrides, flags) = v.shorthands.overrides();
    overrides.extend(v.set.iter().cloned());
    let (sc, source) = load_scenario(
        v.scenario.as_deref(),
        v.preset.as_deref(),
        &overrides,
        &flags,
    )?;
    let text = description::scenario_text(&sc).map_err(CliError::Input)?;
    let name = match (&v.preset, &v.scenario) {
        (_, Some(p)) => p
            .file_stem()
            .map_or("motodyn".into(), |s| s.to_string_lossy().into_owned()),
        (Some(p), None) => p.clone(),
        (None, None) => "motodyn".into(),
    };
    let xml = description::model_description(&text, &sc, &format!("motodyn {name}"))
        .map_err(|e| CliError::Input(describe(&e, &flags, &source)))?;
    let vars = description::Variables::of(&sc).map_err(|e| CliError::Input(e.to_string()))?;
    let lib = find_library(a.lib.as_deref())?;
    let binary = std::fs::read(&lib)
        .map_err(|e| CliError::Input(format!("{}: cannot read: {e}", lib.display())))?;
    let platform = platform()?;
    let bin_name = format!(
        "binaries/{platform}/{MODEL_IDENTIFIER}{}",
        std::env::consts::DLL_SUFFIX
    );
    let zipped = pack(&[
        ("modelDescription.xml", xml.as_bytes()),
        (&bin_name, &binary),
        (&format!("resources/{SCENARIO_RESOURCE}"), text.as_bytes()),
    ])
    .map_err(|e| CliError::Input(format!("{}: cannot pack the FMU: {e}", out.display())))?;
    write_atomically(out, &zipped)?;
    let it = &vars.interface;
    println!(
        "wrote {} (FMI {} co-simulation, {bin_name}): {} inputs, {} outputs, {} parameters; `docs/fmu.md` shows how to use it",
        out.display(),
        description::FMI_VERSION,
        it.inputs.len(),
        it.outputs.len(),
        it.parameters.len()
    );
    Ok(())
}

/// A zip archive of `files` (deflated), in memory.
fn pack(files: &[(&str, &[u8])]) -> zip::result::ZipResult<Vec<u8>> {
    let mut w = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    for (name, bytes) in files {
        let opts = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            .unix_permissions(if name.starts_with("binaries/") {
                0o755
            } else {
                0o644
            });
        w.start_file(*name, opts)?;
        w.write_all(bytes)?;
    }
    Ok(w.finish()?.into_inner())
}

/// Write `bytes` to `path` through a hidden file beside it, renamed into place when complete.
fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), CliError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if !dir.is_dir() {
        return Err(CliError::Input(format!(
            "--out {}: the directory {} does not exist",
            path.display(),
            dir.display()
        )));
    }
    let file = path
        .file_name()
        .map_or("motodyn.fmu".into(), |f| f.to_string_lossy().into_owned());
    let tmp = dir.join(format!(".{file}.partial-{}", std::process::id()));
    let res = std::fs::write(&tmp, bytes).and_then(|()| std::fs::rename(&tmp, path));
    if let Err(e) = res {
        let _ = std::fs::remove_file(&tmp);
        return Err(CliError::Input(format!(
            "{}: cannot write: {e}",
            path.display()
        )));
    }
    Ok(())
}
