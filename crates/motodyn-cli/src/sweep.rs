//! `motodyn sweep`.

use crate::files::Staging;
use crate::run::read_file;
use crate::CliError;
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use motodyn::output::TimeSeriesWriter;
use motodyn_studies::sweep::{CaseResult, Sweep};
use rayon::prelude::*;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Most worker threads a sweep may ask for: far above any core count a sweep benefits from,
/// far below the process limits that spawning threads would run into (issue 11, item 7).
const MAX_THREADS: usize = 256;

#[derive(Args)]
pub struct SweepArgs {
    /// Sweep file (TOML) with [base] and [axes]; see docs/sweeps.md.
    file: PathBuf,
    /// Output directory for summary.csv (and timeseries/ with --timeseries).
    #[arg(long)]
    out: PathBuf,
    /// Worker threads, 1 to 256 (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Run only shard I of N (0-based): cases I, I+N, I+2N, … — for job arrays.
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,
    /// Also write every case's time series to timeseries/case-NNNNNNN.csv.
    #[arg(long)]
    timeseries: bool,
    /// Overwrite the files motodyn writes in an existing, non-empty output directory.
    #[arg(long)]
    force: bool,
    /// Largest total of time series --timeseries may write, MB (estimated before the run).
    #[arg(long, default_value_t = crate::run::DEFAULT_MAX_OUTPUT_MB)]
    max_output_mb: f64,
}

fn parse_shard(s: &str) -> Result<(usize, usize), CliError> {
    let bad = || {
        CliError::Input(format!(
            "--shard {s}: expected I/N with 0 <= I < N, e.g. 0/8"
        ))
    };
    let (i, n) = s.split_once('/').ok_or_else(bad)?;
    let (i, n): (usize, usize) = (
        i.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if n == 0 || i >= n {
        return Err(bad());
    }
    Ok((i, n))
}

pub fn sweep_cmd(a: &SweepArgs) -> Result<(), CliError> {
    let text = read_file(&a.file)?;
    let dir = a.file.parent().map(Path::to_path_buf).unwrap_or_default();
    let sweep = Sweep::parse(&text, |p| {
        let path = dir.join(p);
        std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))
    })
    .map_err(|e| CliError::Input(e.located(&a.file.display().to_string(), |_| String::new())))?;
    let (shard_i, shard_n) = match &a.shard {
        Some(s) => parse_shard(s)?,
        None => (0, 1),
    };
    if a.threads == Some(0) {
        return Err(CliError::Input(
            "--threads 0: expected a number of threads >= 1".into(),
        ));
    }
    if let Some(t) = a.threads.filter(|&t| t > MAX_THREADS) {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        return Err(CliError::Input(format!(
            "--threads {t}: expected at most {MAX_THREADS} threads (this machine has {cores} cores; \
             more threads than cores only add overhead)"
        )));
    }
    let indices = sweep.shard(shard_i, shard_n);
    if a.timeseries {
        if !(a.max_output_mb.is_finite() && a.max_output_mb > 0.0) {
            return Err(CliError::Input(format!(
                "--max-output-mb {}: expected a size in MB > 0",
                a.max_output_mb
            )));
        }
        let mut total = 0.0;
        for &i in &indices {
            // a case that does not parse is reported by the run; it writes nothing
            if let Ok(sc) = sweep.scenario_of(&sweep.case(i)) {
                // a cycle case writes the cycle's rows
                let (duration, interval) = match &sweep.cycle {
                    Some(t) => (t.duration_s(), motodyn::cycle::DEFAULT_ROW_INTERVAL_S),
                    None => (sc.run.duration_s, sc.run.output_interval_s),
                };
                total += crate::run::estimated_output_mb(
                    duration,
                    interval,
                    motodyn::output::columns(sc.params.powertrain).len(),
                );
            }
        }
        if total > a.max_output_mb {
            return Err(CliError::Input(format!(
                "--timeseries would write about {total:.0} MB for {} cases, above the limit of {} MB: \
                 drop --timeseries, raise run.output_interval_s, or allow it with --max-output-mb {:.0}",
                indices.len(),
                a.max_output_mb,
                total.ceil() + 1.0
            )));
        }
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads.unwrap_or(0))
        .build()
        .map_err(|e| CliError::Input(format!("--threads: {e}")))?;
    let staging = Staging::new(&a.out, a.force)?;
    let ts_dir = staging.path("timeseries");
    if a.timeseries {
        std::fs::create_dir(&ts_dir).map_err(|e| CliError::Input(format!("--out: {e}")))?;
    }
    let bar =
        ProgressBar::with_draw_target(Some(indices.len() as u64), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} cases, {per_sec}, ETA {eta}")
            .expect("template")
            .progress_chars("=> "),
    );
    let start = Instant::now();
    eprintln!(
        "{} cases{} on {} thread{}",
        indices.len(),
        if shard_n > 1 {
            format!(" (shard {shard_i}/{shard_n} of {})", sweep.len())
        } else {
            String::new()
        },
        pool.current_num_threads(),
        if pool.current_num_threads() == 1 {
            ""
        } else {
            "s"
        }
    );
    let results: Vec<Result<CaseResult, String>> = pool.install(|| {
        // one job per case: rayon's adaptive split leaves ranges of 500–1000 cases that a
        // thread runs alone, so the last of them ran on one core for up to 1.5 s
        // (docs/performance.md)
        indices
            .par_iter()
            .with_max_len(1)
            .map(|&i| {
                let case = sweep.case(i);
                let outcome = if a.timeseries {
                    let path = ts_dir.join(format!("case-{i:07}.csv"));
                    let file = std::fs::File::create(&path)
                        .map_err(|e| format!("{}: {e}", path.display()))?;
                    match sweep.scenario_of(&case).map(|s| s.params.powertrain) {
                        Ok(kind) => {
                            let mut w = TimeSeriesWriter::new(kind, BufWriter::new(file))
                                .map_err(|e| e.to_string())?;
                            let mut werr = None;
                            let out = sweep.run_case(&case, |s| {
                                if werr.is_none() {
                                    werr = w.write(s).err();
                                }
                            });
                            if let Some(e) = werr {
                                return Err(format!("{}: {e}", path.display()));
                            }
                            w.finish().map_err(|e| e.to_string())?;
                            out
                        }
                        Err(e) => Err(e),
                    }
                } else {
                    sweep.summarize_case(&case)
                };
                bar.inc(1);
                Ok(CaseResult::new(case, outcome))
            })
            .collect()
    });
    bar.finish_and_clear();
    let elapsed = start.elapsed().as_secs_f64();
    let mut rows = Vec::with_capacity(results.len());
    for r in results {
        match r {
            Ok(r) => rows.push(r),
            Err(e) => {
                staging.abort();
                return Err(CliError::Input(format!("--out: {e}")));
            }
        }
    }
    rows.sort_by_key(|r| r.case.index);
    let failed = rows.iter().filter(|r| r.outcome.is_err()).count();
    let name = if shard_n > 1 {
        format!("summary-shard-{shard_i}-of-{shard_n}.csv")
    } else {
        "summary.csv".to_string()
    };
    let mut w = csv::Writer::from_writer(Vec::new());
    let io = |e: csv::Error| CliError::Input(e.to_string());
    w.write_record(sweep.header()).map_err(io)?;
    for r in &rows {
        w.write_record(sweep.row(r)).map_err(io)?;
    }
    let bytes = w.into_inner().map_err(|e| CliError::Input(e.to_string()))?;
    staging.write(&name, &bytes)?;
    staging.commit()?;
    println!(
        "{} cases in {:.2} s ({:.0} cases/s); {} failed; wrote {}",
        rows.len(),
        elapsed,
        rows.len() as f64 / elapsed.max(1e-9),
        failed,
        a.out.join(&name).display()
    );
    if failed > 0 {
        return Err(CliError::Simulation(format!(
            "{failed} case(s) failed; their rows say why in the status column"
        )));
    }
    Ok(())
}
