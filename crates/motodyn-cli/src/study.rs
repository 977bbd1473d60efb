//! `motodyn reproduce` and `motodyn fit`.

use crate::files::Staging;
use crate::run::read_file;
use crate::CliError;
use clap::Args;
use motodyn::scenario::FORMAT_VERSION;
use motodyn_studies::fit::{fixed, problem_line, FitProblem};
use motodyn_studies::reproduce::reproduce;
use std::path::PathBuf;

#[derive(Args)]
pub struct ReproduceArgs {
    /// Output directory for reproduction.md, reproduction.json and the figures.
    #[arg(long)]
    out: PathBuf,
    /// Overwrite the files motodyn writes in an existing, non-empty output directory.
    #[arg(long)]
    force: bool,
}

pub fn reproduce_cmd(a: &ReproduceArgs) -> Result<(), CliError> {
    let staging = Staging::new(&a.out, a.force)?;
    let result = (|| -> Result<(), CliError> {
        eprintln!("running the study's four cases and the analyses ...");
        let rep = reproduce();
        let prefix = "reproduction-";
        rep.figures(&staging.dir, prefix)
            .map_err(|e| CliError::Input(e.to_string()))?;
        let command = format!(
            "motodyn reproduce --out {}{}",
            a.out.display(),
            if a.force { " --force" } else { "" }
        );
        staging.write("reproduction.md", rep.markdown(prefix, &command).as_bytes())?;
        let json = serde_json::to_string_pretty(&rep.json()).expect("JSON") + "\n";
        staging.write("reproduction.json", json.as_bytes())?;
        println!(
            "{:<10} {:<24} {:>12} {:>12} {:>9}",
            "case", "quantity", "paper", "model", "diff"
        );
        for c in &rep.comparisons {
            println!(
                "{:<10} {:<24} {:>12.4} {:>12.4} {:>8.1}%",
                c.case,
                c.quantity,
                c.paper,
                c.model,
                100.0 * c.relative_difference
            );
        }
        Ok(())
    })();
    match result {
        Ok(()) => {
            let files = staging.commit()?;
            println!(
                "wrote {} files to {} (see reproduction.md)",
                files.len(),
                a.out.display()
            );
            Ok(())
        }
        Err(e) => {
            staging.abort();
            Err(e)
        }
    }
}

#[derive(Args)]
pub struct FitArgs {
    /// Scenario file (TOML); without it, --preset is used.
    scenario: Option<PathBuf>,
    /// Built-in preset when no scenario file is given.
    #[arg(long, conflicts_with = "scenario")]
    preset: Option<String>,
    /// Override a parameter before fitting (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    #[command(flatten)]
    shorthands: crate::run::Shorthands,
    /// Parameter to fit with its bounds: KEY=LO:HI or KEY=LO:HI:START (repeatable).
    #[arg(long = "param", value_name = "KEY=LO:HI[:START]", required = true)]
    params: Vec<String>,
    /// Scalar target on a summary field: FIELD=VALUE, e.g. final_speed_km_per_h=74.77 (repeatable).
    #[arg(long = "target", value_name = "FIELD=VALUE")]
    targets: Vec<String>,
    /// Measured speed trace: CSV with the columns time_s and speed_km_per_h.
    #[arg(long)]
    trace: Option<PathBuf>,
    /// Write fit.json (values, residuals, convergence) and parameters.toml (the fitted
    /// scenario) here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Overwrite the files motodyn writes in an existing, non-empty output directory.
    #[arg(long)]
    force: bool,
}

pub fn fit_cmd(a: &FitArgs) -> Result<(), CliError> {
    let scenario = match (&a.scenario, &a.preset) {
        (Some(p), _) => {
            let text = read_file(p)?;
            if motodyn::scenario::parse(&text, &[]).is_err() {
                if let Some(e) = crate::run::misplaced(p, &text) {
                    return Err(e);
                }
            }
            text
        }
        (None, Some(name)) => format!(
            "format = {FORMAT_VERSION}\npreset = {}\n",
            toml::Value::String(name.clone())
        ),
        (None, None) => {
            // the same message as `run`
            crate::run::load_scenario(None, None, &[], &[])?;
            unreachable!("load_scenario refuses a missing scenario")
        }
    };
    let trace = match &a.trace {
        Some(path) => Some((
            crate::run::read_text(
                path,
                "trace files are UTF-8 CSV with the columns time_s and speed_km_per_h",
            )?,
            path.display().to_string(),
        )),
        None => None,
    };
    let overrides = {
        let (mut o, _) = a.shorthands.overrides();
        o.extend(a.set.iter().cloned());
        o
    };
    let problem = FitProblem::read(
        scenario,
        overrides,
        &a.params,
        &a.targets,
        trace
            .as_ref()
            .map(|(text, name)| (text.as_str(), name.as_str())),
    )
    .map_err(|errors| {
        let lines: Vec<String> = errors.iter().map(problem_line).collect();
        CliError::Input(lines.join("\n"))
    })?;
    // the output directory is checked before the (long) fit
    let staging = match &a.out {
        Some(dir) => Some(Staging::new(dir, a.force)?),
        None => None,
    };
    let r = match problem.solve() {
        Ok(r) => r,
        Err(e) => {
            if let Some(s) = staging {
                s.abort();
            }
            return Err(CliError::Input(e.to_string()));
        }
    };
    println!(
        "fitted in {} simulations ({} Nelder–Mead iterations):",
        r.simulations, r.iterations
    );
    for (k, v) in &r.values {
        println!("  {k} = {}", fixed(*v, 6));
    }
    println!("residuals:");
    for res in &r.residuals {
        println!(
            "  {:<36} model {:>12}  target {:>12}  relative {:+.2e}",
            res.name,
            fixed(res.model, 5),
            fixed(res.target, 5),
            res.relative
        );
    }
    let failure = r.failure();
    if let Some(staging) = staging {
        let result = (|| -> Result<(), CliError> {
            staging.write(
                "fit.json",
                (serde_json::to_string_pretty(&r.report()).expect("JSON") + "\n").as_bytes(),
            )?;
            let x: Vec<f64> = r.values.iter().map(|v| v.1).collect();
            if let Ok(sc) = problem.scenario_at(&x) {
                staging.write(
                    "parameters.toml",
                    crate::run::parameters_toml(&sc)?.as_bytes(),
                )?;
            }
            Ok(())
        })();
        match result {
            Ok(()) => {
                staging.commit()?;
                if let Some(dir) = &a.out {
                    println!("wrote {}: fit.json, parameters.toml", dir.display());
                }
            }
            Err(e) => {
                staging.abort();
                return Err(e);
            }
        }
    }
    match failure {
        None => Ok(()),
        Some(msg) => Err(CliError::Unmet(msg)),
    }
}

#[derive(Args)]
pub struct AdviseArgs {
    /// Scenario file (TOML); without it, --preset is used.
    scenario: Option<PathBuf>,
    /// Built-in preset when no scenario file is given.
    #[arg(long, conflicts_with = "scenario")]
    preset: Option<String>,
    /// Override a parameter (repeatable), e.g. --set surface.d=0.6 adds a custom surface.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    #[command(flatten)]
    shorthands: crate::run::Shorthands,
    /// Sight distances, m, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "50,100,150",
        allow_negative_numbers = true
    )]
    sight_distance: Vec<f64>,
    /// Rider reaction time, s (same as --set manoeuvre.reaction_time_s=...).
    #[arg(long, allow_negative_numbers = true)]
    reaction_time: Option<f64>,
    /// Write advice.json and the stopping-distance plot here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Advise along a route instead (CSV or TOML, as `run --route`): the suitable speed as a
    /// profile over the distance (route_advice.json, route_advice.png). A scenario with
    /// [[route.segment]] tables is advised along its own route without it.
    #[arg(long, value_name = "FILE")]
    route: Option<PathBuf>,
    /// Along a route: distance between the points of the profile, m (default 25).
    #[arg(long, allow_negative_numbers = true)]
    step: Option<f64>,
    /// Along a route: the last point, m (default: 100 m past the last segment's start).
    #[arg(long, allow_negative_numbers = true)]
    to: Option<f64>,
    /// Along a route: brake with ABS.
    #[arg(long)]
    abs: bool,
    /// Overwrite the files motodyn writes in an existing, non-empty output directory.
    #[arg(long)]
    force: bool,
}

pub fn advise_cmd(a: &AdviseArgs) -> Result<(), CliError> {
    let (mut overrides, flags) = a.shorthands.overrides();
    overrides.extend(a.set.iter().cloned());
    if let Some(t) = a.reaction_time {
        overrides.push(format!("manoeuvre.reaction_time_s={t:?}"));
    }
    let (sc, _) = crate::run::load_scenario(
        a.scenario.as_deref(),
        a.preset.as_deref(),
        &overrides,
        &flags,
    )?;
    let bad: Vec<String> = a
        .sight_distance
        .iter()
        .filter(|s| !(s.is_finite() && **s > 0.0 && **s <= 10_000.0))
        .map(|s| {
            format!(
                "--sight-distance {}: expected distances in (0, 10000] m",
                motodyn::error::num(*s)
            )
        })
        .collect();
    if !bad.is_empty() {
        return Err(CliError::Input(bad.join("\n")));
    }
    if a.route.is_some() || sc.sections.route.is_some() {
        return advise_route_cmd(a, sc, &overrides);
    }
    // the options of a route advice, without a route
    if let Some(problem) = motodyn_studies::advise::route_options_problem(
        &[
            (a.step.is_some(), "--step"),
            (a.to.is_some(), "--to"),
            (a.abs, "--abs"),
        ],
        "--route FILE",
    ) {
        return Err(CliError::Input(problem));
    }
    let staging = match &a.out {
        Some(dir) => Some(Staging::new(dir, a.force)?),
        None => None,
    };
    eprintln!(
        "advising on {} surfaces (20 s run, stops, safe-speed searches) ...",
        motodyn_studies::advise::surfaces_for(&sc.params).len()
    );
    let advice = match motodyn_studies::advise::advise(&sc.params, &sc.run, &a.sight_distance) {
        Ok(x) => x,
        Err(e) => {
            if let Some(s) = staging {
                s.abort();
            }
            return Err(CliError::Simulation(e.to_string()));
        }
    };
    print!("{}", advice.table());
    match staging {
        Some(st) => write_advice(st, "advice", &advice, &advice.table(), |dir| {
            advice.plot(dir)
        }),
        None => Ok(()),
    }
}

/// Write an advice as `NAME.json`, `NAME.txt` (its table) and its figures, all or nothing
/// (`run::finish_staged`).
fn write_advice<E: std::fmt::Display>(
    st: Staging,
    name: &str,
    advice: &impl serde::Serialize,
    table: &str,
    plot: impl FnOnce(&std::path::Path) -> Result<Vec<std::path::PathBuf>, E>,
) -> Result<(), CliError> {
    let res = (|| -> Result<Option<String>, CliError> {
        let json = serde_json::to_string_pretty(advice).expect("the advice serialises") + "\n";
        st.write(&format!("{name}.json"), json.as_bytes())?;
        st.write(&format!("{name}.txt"), table.as_bytes())?;
        plot(&st.dir).map_err(|e| CliError::Input(e.to_string()))?;
        Ok(None)
    })();
    let dest = st.dest.clone();
    crate::run::finish_staged(st, res, &dest)
}

/// `advise` along `--route FILE`, or else along the scenario's own `[[route.segment]]` road.
fn advise_route_cmd(
    a: &AdviseArgs,
    mut sc: motodyn::scenario::Scenario,
    overrides: &[String],
) -> Result<(), CliError> {
    let along = match (&a.route, &a.scenario) {
        (Some(path), _) => {
            crate::run::apply_route(&mut sc, path, overrides)?;
            path.display().to_string()
        }
        (None, Some(path)) => format!("the route of {}", path.display()),
        (None, None) => "the route".to_string(),
    };
    let route = sc.setup().route.expect("a route was set");
    let to = a.to.unwrap_or_else(|| route.default_end_m());
    let step = a.step.unwrap_or(motodyn_studies::advise::DEFAULT_STEP_M);
    if let Some(problem) = motodyn_studies::advise::route_span_problem(step, to, "--step", "--to") {
        return Err(CliError::Input(problem));
    }
    let staging = match &a.out {
        Some(dir) => Some(Staging::new(dir, a.force)?),
        None => None,
    };
    eprintln!(
        "advising along {along} to {to:.0} m every {step:.0} m (simulated stops per point and sight distance) ..."
    );
    let question = motodyn_studies::advise::RouteQuestion {
        sight_m: &a.sight_distance,
        step_m: step,
        to_m: to,
        abs: a.abs,
    };
    let advice = match motodyn_studies::advise::advise_route(&sc.params, &route, &question, &sc.run)
    {
        Ok(x) => x,
        Err(e) => {
            if let Some(s) = staging {
                s.abort();
            }
            return Err(CliError::Simulation(e.to_string()));
        }
    };
    print!("{}", advice.table());
    match staging {
        Some(st) => write_advice(st, "route_advice", &advice, &advice.table(), |dir| {
            advice.plot(dir)
        }),
        None => Ok(()),
    }
}
