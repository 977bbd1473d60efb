//! Tests of the real `motodyn` binary, each in its own temporary directory.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn motodyn(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_motodyn"))
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("binary runs")
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn scenarios_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios")
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// Width and height from a PNG's IHDR chunk, after checking the signature.
fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap();
    assert_eq!(
        &b[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is not a PNG",
        path.display()
    );
    assert_eq!(&b[12..16], b"IHDR");
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    (be(16), be(20))
}

#[test]
fn run_writes_timeseries_summary_and_figures() {
    let dir = tempfile::tempdir().unwrap();
    let o = motodyn(
        &[
            "run",
            "--preset",
            "paper-icem",
            "--surface",
            "wet",
            "--out",
            "out",
            "--duration",
            "3",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    let out = dir.path().join("out");
    let csv = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for col in [
        "time_s",
        "speed_km_per_h",
        "slip_front",
        "slip_rear",
        "normal_load_front_n",
        "normal_load_rear_n",
        "force_front_n",
        "force_rear_n",
        "engine_speed_rpm",
    ] {
        assert!(header.contains(&col), "missing column {col}");
    }
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 301, "0 to 3 s every 0.01 s");
    let last: Vec<&str> = rows[300].split(',').collect();
    assert_eq!(last[0], "3");
    let json = summary(&out);
    for key in [
        "final_speed_km_per_h",
        "max_speed_km_per_h",
        "final_slip_front",
        "final_slip_rear",
        "peak_slip_front",
        "peak_slip_rear",
        "time_to_50_km_per_h_s",
        "distance_m",
        "lift_off",
        "solver",
    ] {
        assert!(json.get(key).is_some(), "summary.json lacks {key}");
    }
    assert_eq!(json["surface"], "wet");
    let speed_col = header.iter().position(|c| *c == "speed_km_per_h").unwrap();
    let v_last: f64 = last[speed_col].parse().unwrap();
    assert!((json["final_speed_km_per_h"].as_f64().unwrap() - v_last).abs() < 1e-9);
    assert!(
        json["time_to_100_km_per_h_s"].is_null(),
        "never reached in 3 s"
    );
    assert!(json["solver"]["steps"].as_u64().unwrap() > 10);
    assert!(String::from_utf8_lossy(&o.stdout).contains("speed at end"));
    // figures: PNG of the stated size and SVG beside each
    assert_eq!(png_size(&out.join("speed.png")), (1200, 800));
    assert_eq!(png_size(&out.join("slip.png")), (1200, 1100));
    assert_eq!(png_size(&out.join("slip_speed_time_3d.png")), (1200, 800));
    for (f, title) in [
        ("speed.svg", "Vehicle speed"),
        ("slip.svg", "Wheel slip ratio"),
        ("slip_speed_time_3d.svg", "Slip ratio vs speed"),
    ] {
        let svg = std::fs::read_to_string(out.join(f)).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains(title), "{f}");
    }
    // the parameters of the run, as a scenario that reproduces it
    let params = out.join("parameters.toml");
    let o2 = motodyn(&["validate", params.to_str().unwrap()], dir.path());
    assert!(o2.status.success(), "{}", text(&o2));
    // no staging or lock left behind; the manifest records what was written
    let hidden: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert_eq!(hidden, [".motodyn-manifest"]);
    let manifest = std::fs::read_to_string(out.join(".motodyn-manifest")).unwrap();
    for f in [
        "timeseries.csv",
        "summary.json",
        "parameters.toml",
        "speed.png",
    ] {
        assert!(manifest.lines().any(|l| l == f), "{f} not in the manifest");
    }
}

#[test]
fn em_preset_reports_motor_columns() {
    let dir = tempfile::tempdir().unwrap();
    let o = motodyn(
        &[
            "run",
            "--preset",
            "paper-em",
            "--out",
            "o",
            "--duration",
            "1",
            "--no-plots",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    let csv = std::fs::read_to_string(dir.path().join("o/timeseries.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    for col in ["motor_speed_rpm", "current_a", "soc", "terminal_voltage_v"] {
        assert!(header.contains(col), "missing {col}");
    }
    assert!(!dir.path().join("o/speed.png").exists(), "--no-plots");
}

#[test]
fn every_shipped_scenario_runs() {
    let dir = tempfile::tempdir().unwrap();
    let mut n = 0;
    for e in std::fs::read_dir(scenarios_dir()).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_none_or(|x| x != "toml") {
            continue;
        }
        let name = p.file_stem().unwrap().to_string_lossy().into_owned();
        let o = motodyn(
            &["run", p.to_str().unwrap(), "--out", &name, "--no-plots"],
            dir.path(),
        );
        assert!(o.status.success(), "{name}: {}", text(&o));
        let s = summary(&dir.path().join(&name));
        assert_eq!(s["complete"], true, "{name}");
        assert!(s["final_speed_km_per_h"].as_f64().unwrap() > 10.0, "{name}");
        let v = motodyn(&["validate", p.to_str().unwrap()], dir.path());
        assert!(v.status.success(), "{name}: {}", text(&v));
        n += 1;
    }
    assert!(n >= 4, "{n} scenarios");
}

#[test]
fn set_changes_the_result_in_the_expected_direction() {
    let dir = tempfile::tempdir().unwrap();
    let speed = |out: &str, extra: &[&str]| {
        let mut args = vec![
            "run",
            "--preset",
            "paper-em",
            "--out",
            out,
            "--duration",
            "10",
            "--no-plots",
        ];
        args.extend_from_slice(extra);
        let o = motodyn(&args, dir.path());
        assert!(o.status.success(), "{}", text(&o));
        summary(&dir.path().join(out))["distance_m"]
            .as_f64()
            .unwrap()
    };
    let base = speed("base", &[]);
    let heavy = speed("heavy", &["--set", "body.mass_kg=160"]);
    let uphill = speed(
        "uphill",
        &["--set", "body.grade_deg=3", "--set", "layout=rear"],
    );
    assert!(heavy < base, "heavier is slower: {heavy} vs {base}");
    assert!(uphill < base, "uphill is slower: {uphill} vs {base}");
}

/// `--method rodas5p` runs Rodas5P: `summary.json` names the method, the solver statistics
/// are its own (fewer steps than RODAS4 on paper-em, docs/performance.md), and the run agrees
/// with the default one within the tolerances' error (5e-6 relative in the final speed).
#[test]
fn the_method_flag_selects_rodas5p_and_the_summary_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let run = |out: &str, extra: &[&str]| {
        let mut args = vec!["run", "--preset", "paper-em", "--out", out, "--no-plots"];
        args.extend_from_slice(extra);
        let o = motodyn(&args, dir.path());
        assert!(o.status.success(), "{}", text(&o));
        summary(&dir.path().join(out))
    };
    let (four, five) = (run("four", &[]), run("five", &["--method", "rodas5p"]));
    assert_eq!(four["method"], "rodas4");
    assert_eq!(five["method"], "rodas5p");
    let steps = |s: &serde_json::Value| s["solver"]["steps"].as_u64().unwrap();
    assert!(
        steps(&five) < steps(&four),
        "{} vs {}",
        steps(&five),
        steps(&four)
    );
    let v = |s: &serde_json::Value| s["final_speed_km_per_h"].as_f64().unwrap();
    assert!(
        (v(&five) - v(&four)).abs() <= 5e-6 * v(&four),
        "{} vs {}",
        v(&five),
        v(&four)
    );
}

#[test]
fn bad_input_exits_2_names_the_key_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("bad.toml"),
        "format = 1\n[body]\nmass_kg = -3\nmass_kgg = 1\n",
    )
    .unwrap();
    std::fs::write(dir.path().join("binary.toml"), [0xff, 0xfe, 0x00, 0x41]).unwrap();
    std::fs::create_dir(dir.path().join("empty")).unwrap();
    for (args, needle) in [
        (
            vec!["run", "--preset", "nope", "--out", "o"],
            "error: preset nope: preset = \"nope\": expected one of paper-icem, paper-em",
        ),
        (
            vec!["run", "--preset", "paper-icm", "--out", "o"],
            "e-scooter-31kw (did you mean \"paper-icem\"?)",
        ),
        (
            vec![
                "run",
                "--preset",
                "paper-icem",
                "--surface",
                "mud",
                "--out",
                "o",
            ],
            "dry, wet, snow, ice",
        ),
        (
            vec![
                "run",
                "--preset",
                "paper-icem",
                "--duration",
                "-1",
                "--out",
                "o",
            ],
            "--duration",
        ),
        (
            vec![
                "run",
                "--preset",
                "paper-icem",
                "--rtol",
                "NaN",
                "--out",
                "o",
            ],
            "run.rtol",
        ),
        (
            vec![
                "run",
                "--preset",
                "paper-icem",
                "--set",
                "body.mass_kg=-1",
                "--out",
                "o",
            ],
            "body.mass_kg",
        ),
        (
            vec![
                "run",
                "--preset",
                "paper-icem",
                "--set",
                "body.mass_kg=-1",
                "--out",
                "empty",
            ],
            "body.mass_kg",
        ),
        (
            vec![
                "run",
                "--preset",
                "paper-icem",
                "--set",
                "tire.radius=0.3",
                "--out",
                "o",
            ],
            "tire.rolling_radius_m",
        ),
        (
            vec![
                "run",
                "--preset",
                "paper-icem",
                "--set",
                "layout=sideways",
                "--out",
                "o",
            ],
            "differential, rear, front",
        ),
        (
            vec![
                "run",
                "--preset",
                "paper-icem",
                "--method",
                "rodas5",
                "--out",
                "o",
            ],
            "run.method = \"rodas5\": expected one of rodas4, rodas5p (from --method)",
        ),
        (
            vec![
                "run",
                "--preset",
                "paper-icem",
                "--set",
                "run.method=5",
                "--out",
                "o",
            ],
            "run.method = 5: expected one of rodas4, rodas5p",
        ),
        (vec!["run", "bad.toml", "--out", "o"], "body.mass_kgg"),
        (vec!["run", "missing.toml", "--out", "o"], "missing.toml"),
        (vec!["run", "binary.toml", "--out", "o"], "not UTF-8"),
        (vec!["validate", "bad.toml"], "2 problems"),
    ] {
        let o = motodyn(&args, dir.path());
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(text(&o).contains(needle), "{args:?}: {}", text(&o));
        assert!(!dir.path().join("o").exists(), "{args:?} created output");
        assert_eq!(
            std::fs::read_dir(dir.path().join("empty")).unwrap().count(),
            0,
            "{args:?}"
        );
    }
}

#[test]
fn existing_output_is_not_clobbered_without_force() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("o")).unwrap();
    std::fs::write(dir.path().join("o/keep.txt"), "mine").unwrap();
    let o = motodyn(
        &[
            "run",
            "--preset",
            "paper-icem",
            "--out",
            "o",
            "--duration",
            "0.5",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--force"));
    assert!(!dir.path().join("o/timeseries.csv").exists());
    let o = motodyn(
        &[
            "run",
            "--preset",
            "paper-icem",
            "--out",
            "o",
            "--duration",
            "0.5",
            "--force",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(dir.path().join("o/timeseries.csv").exists());
    assert!(
        dir.path().join("o/keep.txt").exists(),
        "--force replaces only motodyn's files"
    );
}

#[test]
fn presets_lists_both_and_help_documents_exit_codes() {
    let dir = tempfile::tempdir().unwrap();
    let o = motodyn(&["presets"], dir.path());
    assert!(o.status.success());
    let t = text(&o);
    assert!(t.contains("paper-icem") && t.contains("paper-em"), "{t}");
    let h = motodyn(&["--help"], dir.path());
    assert!(text(&h).contains("Exit codes"), "{}", text(&h));
    assert_eq!(motodyn(&["frobnicate"], dir.path()).status.code(), Some(2));
}

#[test]
fn reproduce_writes_report_and_figures() {
    let dir = tempfile::tempdir().unwrap();
    let o = motodyn(&["reproduce", "--out", "r"], dir.path());
    assert!(o.status.success(), "{}", text(&o));
    let r = dir.path().join("r");
    let md = std::fs::read_to_string(r.join("reproduction.md")).unwrap();
    assert!(
        md.contains("| ICEM dry | speed at 20 s (km/h) | 91.32 |"),
        "{md}"
    );
    // it names the command that made it, not the one that made docs/
    assert!(
        md.contains("Generated by `motodyn reproduce --out r` —"),
        "{md}"
    );
    for f in ["fig2-slip", "fig3-speed", "fig4-icem-3d", "fig5-em-3d"] {
        assert!(md.contains(&format!("(reproduction-{f}.png)")));
        png_size(&r.join(format!("reproduction-{f}.png")));
        assert!(r.join(format!("reproduction-{f}.svg")).exists());
    }
    let js: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(r.join("reproduction.json")).unwrap())
            .unwrap();
    assert_eq!(js["comparisons"].as_array().unwrap().len(), 19);
}

#[test]
fn fit_reports_values_and_fails_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let o = motodyn(
        &[
            "fit",
            "--preset",
            "paper-em",
            "--param",
            "motor.motor_constant_v_s_per_rad=0.005:0.06:0.02",
            "--target",
            "final_speed_km_per_h=74.77",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    assert!(t.contains("simulations"), "{t}");
    // the oracle is the target itself: a run with the printed k reaches 74.77 km/h at 20 s
    let k = t
        .lines()
        .find_map(|l| l.trim().strip_prefix("motor.motor_constant_v_s_per_rad = "))
        .expect("fitted value printed");
    let o = motodyn(
        &[
            "run",
            "--preset",
            "paper-em",
            "--set",
            &format!("motor.motor_constant_v_s_per_rad={k}"),
            "--out",
            "check",
            "--no-plots",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    let v = summary(&dir.path().join("check"))["final_speed_km_per_h"]
        .as_f64()
        .unwrap();
    assert!((v - 74.77).abs() < 0.01, "fitted k = {k} gives {v} km/h");
    std::fs::write(dir.path().join("bad.csv"), "time,speed\n0,1\n").unwrap();
    for (args, needle) in [
        (
            vec![
                "fit",
                "--param",
                "body.mass_kg=200:100",
                "--target",
                "final_speed_km_per_h=70",
            ],
            "LO < HI",
        ),
        (
            vec![
                "fit",
                "--param",
                "body.mass_kg=50:100",
                "--target",
                "top=70",
            ],
            "summary fields",
        ),
        (
            vec![
                "fit",
                "--param",
                "body.mass_kg=50:100",
                "--trace",
                "bad.csv",
            ],
            "time_s",
        ),
        (vec!["fit", "--param", "body.mass_kg=50:100"], "--target"),
    ] {
        let mut args = args;
        if !args.contains(&"--preset") {
            args.splice(1..1, ["--preset", "paper-icem"]);
        }
        let o = motodyn(&args, dir.path());
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(text(&o).contains(needle), "{args:?}: {}", text(&o));
    }
}

#[test]
fn advise_prints_table_and_writes_json_and_plot() {
    let dir = tempfile::tempdir().unwrap();
    let o = motodyn(
        &[
            "advise",
            "--preset",
            "scooter-125",
            "--sight-distance",
            "60,120",
            "--reaction-time",
            "0.8",
            "--out",
            "a",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    for needle in [
        "Paper metric",
        "Stopping distance",
        "sight 60 m",
        "sight 120 m",
        "from 100 km/h",
        "ice",
    ] {
        assert!(t.contains(needle), "{needle}: {t}");
    }
    let js: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("a/advice.json")).unwrap())
            .unwrap();
    let surfaces = js["surfaces"].as_array().unwrap();
    assert_eq!(surfaces.len(), 4);
    assert_eq!(js["reaction_time_s"], 0.8);
    for s in surfaces {
        assert_eq!(s["safe"].as_array().unwrap().len(), 2);
        let stop = &s["stops"][2];
        assert_eq!(stop["from_km_per_h"], 100.0);
        assert!(
            stop["with_abs"]["total_distance_m"].as_f64().unwrap()
                <= stop["without_abs"]["total_distance_m"].as_f64().unwrap()
        );
    }
    assert_eq!(
        png_size(&dir.path().join("a/stopping_distance.png")),
        (1200, 800)
    );
    // a custom surface is added to the four
    let o = motodyn(
        &[
            "advise",
            "--preset",
            "paper-em",
            "--set",
            "surface.name=gravel",
            "--set",
            "surface.b=6",
            "--set",
            "surface.c=1.8",
            "--set",
            "surface.d=0.55",
            "--set",
            "surface.e=0.9",
            "--sight-distance",
            "80",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("gravel"));
    let o = motodyn(
        &["advise", "--preset", "paper-icem", "--sight-distance", "-5"],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
}

#[test]
fn sweep_shards_concatenate_to_the_full_sweep() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("s.toml"),
        "format = 1\n[base]\npreset = \"paper-icem\"\nset = [\"run.duration_s=3\"]\n[axes]\nsurface = [\"dry\", \"wet\", \"snow\"]\n\"body.mass_kg\" = [150.0, 180.0]\n",
    )
    .unwrap();
    let o = motodyn(
        &["sweep", "s.toml", "--out", "full", "--threads", "2"],
        dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    let full = std::fs::read_to_string(dir.path().join("full/summary.csv")).unwrap();
    assert_eq!(full.lines().count(), 1 + 6);
    let mut rows: Vec<String> = Vec::new();
    for i in 0..2 {
        let shard = format!("{i}/2");
        let o = motodyn(
            &[
                "sweep",
                "s.toml",
                "--out",
                "shards",
                "--shard",
                &shard,
                "--threads",
                "1",
                "--force",
            ],
            dir.path(),
        );
        assert!(o.status.success(), "{}", text(&o));
        let t = std::fs::read_to_string(
            dir.path()
                .join(format!("shards/summary-shard-{i}-of-2.csv")),
        )
        .unwrap();
        rows.extend(t.lines().skip(1).map(str::to_string));
    }
    rows.sort_by_key(|r| r.split(',').next().unwrap().parse::<usize>().unwrap());
    let full_rows: Vec<String> = full.lines().skip(1).map(str::to_string).collect();
    assert_eq!(rows, full_rows, "shards differ from the full sweep");
    // the merge recipe of docs/sweeps.md, as written there, gives the whole sweep's file
    let doc =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/sweeps.md"))
            .unwrap();
    let recipe = doc
        .lines()
        .map(str::trim)
        .find(|l| l.starts_with("(head -n 1 summary-shard-0-of-64.csv"))
        .expect("the merge recipe in docs/sweeps.md")
        .replace("-of-64", "-of-2");
    let o = Command::new("sh")
        .args(["-c", &recipe])
        .current_dir(dir.path().join("shards"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{recipe}: {}", text(&o));
    let merged = std::fs::read_to_string(dir.path().join("shards/summary.csv")).unwrap();
    assert_eq!(
        merged, full,
        "the documented merge differs from the whole sweep"
    );
    let o = motodyn(
        &["sweep", "s.toml", "--out", "ts", "--timeseries"],
        dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        std::fs::read_dir(dir.path().join("ts/timeseries"))
            .unwrap()
            .count(),
        6
    );
    for (args, needle) in [
        (
            vec!["sweep", "s.toml", "--out", "x", "--shard", "2/2"],
            "0 <= I < N",
        ),
        (
            vec!["sweep", "s.toml", "--out", "x", "--threads", "0"],
            "--threads",
        ),
        (
            vec!["sweep", "s.toml", "--out", "x", "--threads", "100000"],
            "expected at most 256 threads",
        ),
        (
            vec![
                "sweep",
                "s.toml",
                "--out",
                "x",
                "--timeseries",
                "--max-output-mb",
                "0.001",
            ],
            "allow it with --max-output-mb",
        ),
        (vec!["sweep", "missing.toml", "--out", "x"], "missing.toml"),
    ] {
        let o = motodyn(&args, dir.path());
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(text(&o).contains(needle), "{}", text(&o));
        assert!(!dir.path().join("x").exists());
    }
}

#[test]
fn every_documented_error() {
    let doc =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/errors.md"))
            .unwrap();
    let mut n = 0;
    for line in doc
        .lines()
        .filter(|l| l.starts_with("| ") && l.contains("`"))
    {
        let cells: Vec<&str> = line.split(" | ").collect();
        let (id, input, excerpt) = (
            cells[0].trim_start_matches("| "),
            cells[2],
            cells[3].trim_end_matches(" |"),
        );
        let input = input.trim_matches('`');
        let excerpt = &excerpt[1..excerpt.len() - 1]; // strip the outer backticks
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("afile"), "x").unwrap();
        std::fs::create_dir(dir.path().join("nonempty")).unwrap();
        std::fs::write(dir.path().join("nonempty/keep"), "x").unwrap();
        std::fs::write(
            dir.path().join("sweep.toml"),
            "format = 1\n[axes]\nsurface = [\"dry\"]\n",
        )
        .unwrap();
        let o = if let Some(content) = input.strip_prefix("file: ") {
            std::fs::write(dir.path().join("case.toml"), content.replace("\\n", "\n")).unwrap();
            motodyn(&["run", "case.toml", "--out", "o"], dir.path())
        } else if let Some(args) = input.strip_prefix("args: ") {
            motodyn(&args.split(' ').collect::<Vec<_>>(), dir.path())
        } else if input.starts_with("with ") {
            // one or more `with FILE: CONTENT; ` before the arguments
            let (files, args) = input
                .split_once("; args: ")
                .unwrap_or_else(|| panic!("row {id}: `with FILE: CONTENT; args: …`"));
            for file in files.split("; with ") {
                let (name, content) = file
                    .trim_start_matches("with ")
                    .split_once(": ")
                    .unwrap_or_else(|| panic!("row {id}: `with FILE: CONTENT`"));
                std::fs::write(dir.path().join(name), content.replace("\\n", "\n")).unwrap();
            }
            motodyn(&args.split(' ').collect::<Vec<_>>(), dir.path())
        } else if input == "special: directory" {
            std::fs::create_dir(dir.path().join("case.toml")).unwrap();
            motodyn(&["run", "case.toml", "--out", "o"], dir.path())
        } else if input == "special: binary" {
            std::fs::write(dir.path().join("case.toml"), [0xff, 0xfe, 0x00, 0x41]).unwrap();
            motodyn(&["run", "case.toml", "--out", "o"], dir.path())
        } else {
            panic!("row {id}: unknown input kind {input}");
        };
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "row {id}: {t}");
        assert!(
            t.contains(excerpt),
            "row {id}: expected {excerpt:?} in\n{t}"
        );
        assert!(!dir.path().join("o").exists(), "row {id}: output created");
        assert_eq!(
            std::fs::read_dir(dir.path().join("nonempty"))
                .unwrap()
                .count(),
            1,
            "row {id}"
        );
        n += 1;
    }
    assert_eq!(n, 69, "rows of docs/errors.md");
}

#[test]
fn the_output_estimate_brackets_the_real_file_and_the_limit_refuses_before_running() {
    let dir = tempfile::tempdir().unwrap();
    // the paper-EM 20 s run writes 2002 rows of 36 columns, about 0.9 MB (estimated 1.01 MB)
    let base = ["run", "--preset", "paper-em", "--no-plots", "--out"];
    let refused = motodyn(
        &[&base[..], &["small", "--max-output-mb", "0.5"]].concat(),
        dir.path(),
    );
    assert_eq!(refused.status.code(), Some(2), "{}", text(&refused));
    assert!(
        text(&refused).contains("--max-output-mb"),
        "{}",
        text(&refused)
    );
    assert!(!dir.path().join("small").exists(), "refused before writing");
    let ok = motodyn(
        &[&base[..], &["fits", "--max-output-mb", "1.2"]].concat(),
        dir.path(),
    );
    assert!(ok.status.success(), "{}", text(&ok));
    let bytes = std::fs::metadata(dir.path().join("fits/timeseries.csv"))
        .unwrap()
        .len() as f64;
    assert!(
        bytes > 0.5e6 && bytes <= 1.2e6,
        "the real file ({bytes} bytes) lies between the refused and the allowed limit"
    );
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn force_replaces_only_what_motodyn_wrote() {
    let dir = tempfile::tempdir().unwrap();
    let quick = ["--preset", "paper-em", "--duration", "0.5", "--no-plots"];
    // a user's directory named like an output file is never deleted
    std::fs::create_dir_all(dir.path().join("u/summary.json")).unwrap();
    std::fs::write(dir.path().join("u/summary.json/mine.txt"), "keep me").unwrap();
    let o = motodyn(
        &[&["run"][..], &quick, &["--out", "u", "--force"]].concat(),
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("summary.json/ is in the way"),
        "{}",
        text(&o)
    );
    assert_eq!(
        std::fs::read_to_string(dir.path().join("u/summary.json/mine.txt")).unwrap(),
        "keep me"
    );
    assert_eq!(
        names(&dir.path().join("u")),
        ["summary.json"],
        "nothing else written"
    );
    // motodyn's own files are replaced with --force, twice in a row
    for _ in 0..2 {
        let o = motodyn(
            &[&["run"][..], &quick, &["--out", "o", "--force"]].concat(),
            dir.path(),
        );
        assert!(o.status.success(), "{}", text(&o));
    }
    // a user's file inside a directory motodyn wrote (a sweep's timeseries/) is kept
    std::fs::write(
        dir.path().join("s.toml"),
        "format = 1\n[base]\npreset = \"paper-em\"\nset = [\"run.duration_s=0.3\"]\n[axes]\nsurface = [\"dry\", \"wet\"]\n",
    )
    .unwrap();
    let sweep = ["sweep", "s.toml", "--out", "p", "--timeseries", "--force"];
    let o = motodyn(&sweep, dir.path());
    assert!(o.status.success(), "{}", text(&o));
    let before = names(&dir.path().join("p/timeseries"));
    std::fs::write(dir.path().join("p/timeseries/measured.csv"), "t,v\n").unwrap();
    let o = motodyn(&sweep, dir.path());
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("timeseries/measured.csv"), "{}", text(&o));
    assert!(dir.path().join("p/timeseries/measured.csv").exists());
    let mut with_mine = before.clone();
    with_mine.push("measured.csv".into());
    with_mine.sort();
    assert_eq!(
        names(&dir.path().join("p/timeseries")),
        with_mine,
        "old results intact"
    );
    assert!(!names(&dir.path().join("p"))
        .iter()
        .any(|n| n.starts_with(".motodyn-staging") || n == ".motodyn-lock"));
}

#[test]
fn a_second_writer_is_refused_and_stale_locks_and_staging_are_cleared() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    std::fs::create_dir_all(&out).unwrap();
    let quick = [
        "run",
        "--preset",
        "paper-em",
        "--duration",
        "0.5",
        "--no-plots",
        "--out",
        "o",
    ];
    // a live holder: this test process holds the operating system's lock on the file and
    // writes its PID through the locked handle, as motodyn does
    let held = std::fs::File::create(out.join(".motodyn-lock")).unwrap();
    held.lock().unwrap();
    std::io::Write::write_all(&mut &held, std::process::id().to_string().as_bytes()).unwrap();
    let o = motodyn(&quick, dir.path());
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("another motodyn"), "{}", text(&o));
    // the PID is read from the file; Windows locks are mandatory, so there others cannot read
    // it and the message goes without
    #[cfg(unix)]
    {
        let pid = format!("another motodyn (PID {})", std::process::id());
        assert!(text(&o).contains(&pid), "{}", text(&o));
    }
    assert!(
        out.join(".motodyn-lock").exists(),
        "someone else's lock is kept"
    );
    assert!(!out.join("summary.json").exists(), "nothing written");
    // released, the same file (naming a live process) no longer stops anyone: the lock is
    // the operating system's, not a PID to be judged stale
    drop(held);
    let o = motodyn(&quick, dir.path());
    assert!(o.status.success(), "{}", text(&o));
    assert!(!out.join(".motodyn-lock").exists());
    // a killed run's leftover lock file and its staging with a partial CSV
    std::fs::write(out.join(".motodyn-lock"), "2147483647").unwrap();
    std::fs::create_dir_all(out.join(".motodyn-staging-2147483646")).unwrap();
    std::fs::write(
        out.join(".motodyn-staging-2147483646/timeseries.csv"),
        "partial",
    )
    .unwrap();
    let o = motodyn(&[&quick[..], &["--force"]].concat(), dir.path());
    assert!(o.status.success(), "{}", text(&o));
    let left = names(&out);
    assert!(left.contains(&"summary.json".to_string()), "{left:?}");
    assert!(
        !left
            .iter()
            .any(|n| n.starts_with(".motodyn-staging") || n == ".motodyn-lock"),
        "{left:?}"
    );
}

#[cfg(unix)]
#[test]
fn an_interrupt_leaves_nothing_behind() {
    for sig in [libc::SIGINT, libc::SIGTERM] {
        let dir = tempfile::tempdir().unwrap();
        let mut child = Command::new(env!("CARGO_BIN_EXE_motodyn"))
            .args([
                "run",
                "--preset",
                "paper-icem",
                "--duration",
                "5000",
                "--no-plots",
                "--out",
                "o",
            ])
            .current_dir(dir.path())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // wait until the run is writing its staged CSV
        let start = std::time::Instant::now();
        while !std::fs::read_dir(dir.path().join("o"))
            .map(|mut d| {
                d.any(|e| {
                    e.unwrap()
                        .file_name()
                        .to_string_lossy()
                        .starts_with(".motodyn-staging")
                })
            })
            .unwrap_or(false)
        {
            assert!(start.elapsed().as_secs() < 20, "the run never started");
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        std::thread::sleep(std::time::Duration::from_millis(200));
        // SAFETY: sending a signal to the child we spawned
        unsafe {
            libc::kill(child.id() as i32, sig);
        }
        let status = child.wait().unwrap();
        assert_eq!(status.code(), Some(128 + sig), "{status:?}");
        assert!(
            !dir.path().join("o").exists(),
            "the directory this run created is gone"
        );
    }
}

#[test]
fn many_problems_are_counted_and_long_values_clipped() {
    let dir = tempfile::tempdir().unwrap();
    let mut many = String::from("format = 1\npreset = \"paper-icem\"\n[body]\n");
    for i in 0..5000 {
        many.push_str(&format!("k{i} = 1.0\n"));
    }
    std::fs::write(dir.path().join("many.toml"), many).unwrap();
    let o = motodyn(&["validate", "many.toml"], dir.path());
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("5000 problems found"), "{err}");
    assert!(
        err.contains("and 4900 more problems (the first 100 are listed)"),
        "{err}"
    );
    assert!(err.lines().count() <= 102, "{} lines", err.lines().count());
    let long = format!(
        "format = 1\npreset = \"paper-icem\"\nsurface = \"{}\"\n",
        "x".repeat(1_000_000)
    );
    std::fs::write(dir.path().join("long.toml"), long).unwrap();
    let o = motodyn(&["validate", "long.toml"], dir.path());
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("… (1000002 characters)"),
        "{}",
        &err[..err.len().min(300)]
    );
    assert!(err.len() < 1000, "{} bytes echoed", err.len());
}

#[test]
fn concurrent_writers_leave_one_whole_result() {
    // six runs of different masses into one --out at once: each either wins the lock or is
    // refused; the directory ends whole — its parameters, summary and time series are one run's
    let dir = tempfile::tempdir().unwrap();
    let masses = [60.0, 70.0, 80.0, 90.0, 100.0, 110.0];
    let args = |m: f64, out: &str| -> Vec<String> {
        [
            "run",
            "--preset",
            "paper-em",
            "--duration",
            "2",
            "--no-plots",
            "--force",
            "--out",
            out,
            "--set",
        ]
        .iter()
        .map(|s| s.to_string())
        .chain([format!("body.mass_kg={m}")])
        .collect()
    };
    let handles: Vec<_> = masses
        .iter()
        .map(|&m| {
            let a = args(m, "o");
            let cwd = dir.path().to_path_buf();
            std::thread::spawn(move || {
                Command::new(env!("CARGO_BIN_EXE_motodyn"))
                    .args(a)
                    .current_dir(cwd)
                    .output()
                    .unwrap()
            })
        })
        .collect();
    let outs: Vec<Output> = handles.into_iter().map(|h| h.join().unwrap()).collect();
    let won = outs.iter().filter(|o| o.status.success()).count();
    assert!(won >= 1, "no writer succeeded");
    for o in &outs {
        assert!(
            o.status.success()
                || text(o).contains("another motodyn")
                || text(o).contains("in the way"),
            "{}",
            text(o)
        );
    }
    let out = dir.path().join("o");
    let params = std::fs::read_to_string(out.join("parameters.toml")).unwrap();
    let mass: f64 = params
        .lines()
        .skip_while(|l| l.trim() != "[body]")
        .find_map(|l| {
            l.strip_prefix("mass_kg = ")
                .map(|v| v.trim().parse().unwrap())
        })
        .expect("mass in parameters.toml");
    let in_dir = summary(&out);
    // the same mass alone gives the same final speed as the summary in the directory
    let alone = motodyn(
        &args(mass, "alone")
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
        dir.path(),
    );
    assert!(alone.status.success(), "{}", text(&alone));
    let solo = summary(&dir.path().join("alone"));
    assert_eq!(
        in_dir["final_speed_km_per_h"], solo["final_speed_km_per_h"],
        "mass {mass}"
    );
    let csv = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let solo_csv = std::fs::read_to_string(dir.path().join("alone/timeseries.csv")).unwrap();
    assert_eq!(csv, solo_csv, "the time series is the same run's");
    assert!(!names(&out)
        .iter()
        .any(|n| n.starts_with(".motodyn-staging") || n == ".motodyn-lock"));
}

#[test]
fn parameters_toml_reproduces_the_run_exactly() {
    // a non-default duration, interval and tolerance must survive the round trip
    let dir = tempfile::tempdir().unwrap();
    let o = motodyn(
        &[
            "run",
            "--preset",
            "scooter-125",
            "--surface",
            "wet",
            "--duration",
            "7",
            "--rtol",
            "1e-8",
            "--set",
            "run.output_interval_s=0.05",
            "--no-plots",
            "--out",
            "first",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    let o = motodyn(
        &[
            "run",
            "first/parameters.toml",
            "--no-plots",
            "--out",
            "again",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    let a = std::fs::read_to_string(dir.path().join("first/timeseries.csv")).unwrap();
    let b = std::fs::read_to_string(dir.path().join("again/timeseries.csv")).unwrap();
    assert_eq!(a.lines().count(), 1 + 141, "a header and 7 s at 0.05 s");
    assert_eq!(a, b, "the re-run differs");
}

#[test]
fn rows_fall_on_the_stated_interval() {
    // 1 s at 0.3 s: rows at 0, 0.3, 0.6, 0.9 and the end — not every 1/3 s (issue 11 item 10)
    let dir = tempfile::tempdir().unwrap();
    let o = motodyn(
        &[
            "run",
            "--preset",
            "paper-em",
            "--duration",
            "1",
            "--set",
            "run.output_interval_s=0.3",
            "--no-plots",
            "--out",
            "o",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    let csv = std::fs::read_to_string(dir.path().join("o/timeseries.csv")).unwrap();
    let times: Vec<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(times, ["0", "0.3", "0.6", "0.9", "1"]);
    let json = summary(&dir.path().join("o"));
    assert_eq!(json["output_interval_s"].as_f64(), Some(0.3));
}

#[test]
fn a_run_whose_ledger_overflows_is_not_a_success() {
    // ½·J·ω² with J = 1e308 overflows: the run is a failure (exit 1, "complete": false)
    let dir = tempfile::tempdir().unwrap();
    for key in [
        "engine.inertia_kg_m2=1e308",
        "tire.wheel_inertia_kg_m2=1e308",
    ] {
        let out = key.split('.').next().unwrap();
        let o = motodyn(
            &[
                "run",
                "--preset",
                "paper-icem",
                "--duration",
                "1",
                "--no-plots",
                "--set",
                key,
                "--out",
                out,
            ],
            dir.path(),
        );
        assert_eq!(o.status.code(), Some(1), "{key}: {}", text(&o));
        assert!(
            text(&o).contains("energy ledger is not finite"),
            "{}",
            text(&o)
        );
        let json = summary(&dir.path().join(out));
        assert_eq!(json["complete"], false, "{key}");
    }
}

#[test]
fn a_slip_that_did_not_settle_is_reported_as_not_settled() {
    let dir = tempfile::tempdir().unwrap();
    let run = |args: &[&str], out: &str| -> serde_json::Value {
        let o = motodyn(&[args, &["--no-plots", "--out", out]].concat(), dir.path());
        assert!(o.status.code().is_some_and(|c| c <= 1), "{}", text(&o));
        summary(&dir.path().join(out))
    };
    // dry: both slips settle within the run
    let dry = run(
        &["run", "--preset", "paper-icem", "--surface", "dry"],
        "dry",
    );
    assert!(
        dry["slip_settle_time_front_s"]
            .as_f64()
            .is_some_and(|t| t < 10.0),
        "{dry}"
    );
    // ice: the wheels spin to the end (the slip is still moving in the last 10 % of the run)
    let ice = run(&["run", "--preset", "paper-em", "--surface", "ice"], "ice");
    assert!(ice["slip_settle_time_front_s"].is_null(), "{ice}");
    // an aborted run has settled nothing
    let cut = run(
        &["run", "--preset", "paper-icem", "--set", "run.max_steps=20"],
        "cut",
    );
    assert_eq!(cut["complete"], false);
    assert!(cut["slip_settle_time_front_s"].is_null(), "{cut}");
    assert!(cut["slip_settle_time_rear_s"].is_null(), "{cut}");
}

#[test]
fn an_integral_float_is_accepted_for_an_integer_key() {
    // the documented range of run.max_steps is [1, 1e9]: `1e3` is 1000 (issue 11 item 22)
    let dir = tempfile::tempdir().unwrap();
    let o = motodyn(
        &[
            "run",
            "--preset",
            "paper-em",
            "--duration",
            "0.5",
            "--no-plots",
            "--set",
            "run.max_steps=1e3",
            "--out",
            "o",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    let params = std::fs::read_to_string(dir.path().join("o/parameters.toml")).unwrap();
    assert!(params.contains("max_steps = 1000\n"), "{params}");
}

#[test]
fn schema_prints_the_json_schema_and_validate_locates_every_problem() {
    let dir = tempfile::tempdir().unwrap();
    let o = motodyn(&["schema"], dir.path());
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let printed: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON on stdout");
    assert_eq!(printed, motodyn::scenario::schema::json_schema());
    assert_eq!(
        printed["properties"]["run"]["properties"]["rtol"]["maximum"],
        0.01
    );
    // validate: one `FILE:LINE:COLUMN:` line per problem, all of them
    std::fs::write(
        dir.path().join("bad.toml"),
        "format = 2\n[body]\nmass_kg = -1\n[battery]\ncapacity_ah = 5\n[[rider.phase]]\nthrottle = 3\n",
    )
    .unwrap();
    let o = motodyn(&["validate", "bad.toml"], dir.path());
    assert_eq!(o.status.code(), Some(2));
    let t = text(&o);
    for line in [
        "bad.toml:3:1: body.mass_kg = -1",
        "bad.toml:5:1: battery.capacity_ah = 5",
        "bad.toml:7:1: rider.phase[0].throttle = 3",
    ] {
        assert!(t.contains(line), "{line} missing in\n{t}");
    }
    assert!(t.contains("3 problems found"), "{t}");
}

#[test]
fn a_run_writes_a_parameters_file_of_format_2_that_reruns_the_same() {
    let dir = tempfile::tempdir().unwrap();
    let src = scenarios_dir().join("throttle-brake-throttle.toml");
    let o = motodyn(
        &["run", src.to_str().unwrap(), "--no-plots", "--out", "a"],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let params = std::fs::read_to_string(dir.path().join("a/parameters.toml")).unwrap();
    assert!(
        params.contains("format = 2") && params.contains("[[rider.phase]]"),
        "{params}"
    );
    assert!(
        !params.contains("[battery]"),
        "keys without effect are left out:\n{params}"
    );
    let o = motodyn(
        &["run", "a/parameters.toml", "--no-plots", "--out", "b"],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let a = std::fs::read(dir.path().join("a/timeseries.csv")).unwrap();
    let b = std::fs::read(dir.path().join("b/timeseries.csv")).unwrap();
    assert!(a == b, "the re-run differs");
}

#[test]
fn a_changed_built_in_surface_is_labelled_and_advised_on() {
    let dir = tempfile::tempdir().unwrap();
    let o = motodyn(
        &[
            "run",
            "--preset",
            "paper-icem",
            "--set",
            "surface.d=0.6",
            "--no-plots",
            "--out",
            "r",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(text(&o).contains("on dry (d = 0.6)"), "{}", text(&o));
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("r/summary.json")).unwrap()).unwrap();
    assert_eq!(summary["surface"], "dry (d = 0.6)");
    let o = motodyn(
        &[
            "advise",
            "--preset",
            "paper-icem",
            "--set",
            "surface.d=0.6",
            "--sight-distance",
            "100",
            "--out",
            "a",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let advice: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("a/advice.json")).unwrap()).unwrap();
    let names: Vec<&str> = advice["surfaces"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["surface"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["dry", "wet", "snow", "ice", "dry (d = 0.6)"]);
    // the changed surface is advised on with its own friction: between wet (0.82) and snow
    let speed = |i: usize| {
        advice["surfaces"][i]["safe"][0]["with_abs_km_per_h"]
            .as_f64()
            .unwrap()
    };
    assert!(speed(4) < speed(1) && speed(4) > speed(2), "{advice}");
}

#[test]
fn advice_without_brakes_is_consistent_and_flags_what_is_not_a_value() {
    let dir = tempfile::tempdir().unwrap();
    let o = motodyn(
        &[
            "advise",
            "--preset",
            "scooter-125",
            "--set",
            "brakes.front_max_torque_n_m=0",
            "--set",
            "brakes.rear_max_torque_n_m=0",
            "--sight-distance",
            "50,100,150",
            "--out",
            "a",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let advice: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("a/advice.json")).unwrap()).unwrap();
    assert_eq!(advice["search_limit_km_per_h"], 300);
    for s in advice["surfaces"].as_array().unwrap() {
        // coasting: the safe speed grows with the sight distance and is far below the limit
        let safe: Vec<f64> = s["safe"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x["with_abs_km_per_h"].as_f64().unwrap())
            .collect();
        assert!(
            safe.windows(2).all(|w| w[1] > w[0]),
            "{}: {safe:?}",
            s["surface"]
        );
        assert!(safe.iter().all(|&v| v > 0.0 && v < 100.0), "{safe:?}");
        // every point of the stopping curve is a stop (or flagged as none), and it grows
        let curve: Vec<f64> = s["curve"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|p| p[1].as_f64())
            .collect();
        assert!(curve.windows(2).all(|w| w[1] > w[0]), "{curve:?}");
        for p in s["stops"].as_array().unwrap() {
            let r = &p["with_abs"];
            assert_eq!(
                r["stopped"].as_bool().unwrap(),
                r["total_distance_m"].is_number(),
                "{r}"
            );
        }
    }
    // the search limit is shown as a bound, not a value
    let o = motodyn(
        &[
            "advise",
            "--preset",
            "paper-icem",
            "--sight-distance",
            "10000",
            "--out",
            "b",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(text(&o).contains("\u{2265}300"), "{}", text(&o));
}

#[test]
fn every_command_needs_a_scenario_and_takes_the_same_shorthands() {
    let dir = tempfile::tempdir().unwrap();
    for args in [
        vec!["run", "--out", "o"],
        vec!["advise", "--out", "o"],
        vec![
            "fit",
            "--param",
            "body.mass_kg=100:200",
            "--target",
            "final_speed_km_per_h=80",
        ],
    ] {
        let o = motodyn(&args, dir.path());
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(
            text(&o).contains(
                "no scenario: give a scenario file (FILE.toml) or --preset NAME, one of paper-icem"
            ),
            "{args:?}: {}",
            text(&o)
        );
        assert!(!dir.path().join("o").exists());
    }
    // advise takes --duration (and the other shorthands of run) as the same keys
    let o = motodyn(
        &[
            "advise",
            "--preset",
            "paper-icem",
            "--duration",
            "5",
            "--layout",
            "rear",
            "--sight-distance",
            "50",
            "--out",
            "a",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let advice: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("a/advice.json")).unwrap()).unwrap();
    assert_eq!(advice["run_duration_s"], 5.0);
    let o = motodyn(
        &["advise", "--preset", "paper-icem", "--surface", "mud"],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("(from --surface)"), "{}", text(&o));
}

#[test]
fn a_fit_says_when_it_fails_and_writes_its_result_when_asked() {
    let dir = tempfile::tempdir().unwrap();
    // an unreachable target: the closest values are written, the exit code is 1
    let o = motodyn(
        &[
            "fit",
            "--preset",
            "paper-em",
            "--param",
            "body.mass_kg=50:200",
            "--target",
            "final_speed_km_per_h=300",
            "--out",
            "miss",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(
        text(&o).contains("the fit did not reach its targets"),
        "{}",
        text(&o)
    );
    let fit: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("miss/fit.json")).unwrap()).unwrap();
    assert_eq!(fit["converged"], false);
    assert!(fit["residuals"][0]["relative"].as_f64().unwrap() < -0.5);
    // the written scenario is the fitted one: running it gives the reported model value
    let o = motodyn(
        &[
            "run",
            "miss/parameters.toml",
            "--no-plots",
            "--out",
            "rerun",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("rerun/summary.json")).unwrap())
            .unwrap();
    let model = fit["residuals"][0]["model"].as_f64().unwrap();
    assert!((s["final_speed_km_per_h"].as_f64().unwrap() - model).abs() < 1e-9 * model);
    // a parameter without effect: exit 1, named
    let o = motodyn(
        &[
            "fit",
            "--preset",
            "paper-em",
            "--param",
            "brakes.front_max_torque_n_m=100:2000",
            "--target",
            "final_speed_km_per_h=70",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(
        text(&o).contains("brakes.front_max_torque_n_m has no effect on the targets"),
        "{}",
        text(&o)
    );
    // the same key twice, and a target of 0: refused before any run
    for (args, needle) in [
        (
            vec![
                "fit",
                "--preset",
                "paper-em",
                "--param",
                "body.mass_kg=50:200",
                "--param",
                "body.mass_kg=60:100",
                "--target",
                "final_speed_km_per_h=70",
            ],
            "expected each key once",
        ),
        (
            vec![
                "fit",
                "--preset",
                "paper-em",
                "--param",
                "body.mass_kg=50:200",
                "--target",
                "final_speed_km_per_h=0",
            ],
            "a non-zero value",
        ),
    ] {
        let o = motodyn(&args, dir.path());
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(text(&o).contains(needle), "{}", text(&o));
    }
}

#[test]
fn links_newlines_escapes_and_encodings_get_plain_messages() {
    let dir = tempfile::tempdir().unwrap();
    // a dangling symbolic link as --out
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink("/nonexistent-motodyn/target", dir.path().join("dangling"))
            .unwrap();
        let o = motodyn(
            &[
                "run",
                "--preset",
                "paper-icem",
                "--no-plots",
                "--out",
                "dangling",
            ],
            dir.path(),
        );
        assert_eq!(o.status.code(), Some(2));
        assert!(
            text(&o)
                .contains("a symbolic link to /nonexistent-motodyn/target, which does not exist"),
            "{}",
            text(&o)
        );
        assert!(!text(&o).contains("File exists"), "{}", text(&o));
    }
    // a newline and an escape sequence in a --set value are shown, escaped, not obeyed
    let o = motodyn(
        &[
            "run",
            "--preset",
            "paper-icem",
            "--set",
            "body.mass_kg=200\nrm -rf",
            "--set",
            "layout=\u{1b}[31mred",
            "--out",
            "o",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    let t = text(&o);
    assert!(
        t.contains(r#"body.mass_kg = "200\nrm -rf": expected a number"#),
        "{t}"
    );
    assert!(t.contains(r#"layout = "\u{1b}[31mred""#), "{t}");
    assert!(
        !t.contains('\u{1b}'),
        "a raw escape reached the terminal: {t:?}"
    );
    // a surface name with an OSC sequence (valid TOML) is refused, escaped
    std::fs::write(
        dir.path().join("esc.toml"),
        "format = 2\n[surface]\nname = \"\\u001b]0;pwned\\u0007x\"\nb = 10\nc = 1.9\nd = 1\ne = 0.97\n",
    )
    .unwrap();
    let o = motodyn(&["run", "esc.toml", "--no-plots", "--out", "o"], dir.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(
        !text(&o).contains('\u{1b}') && !text(&o).contains('\u{7}'),
        "{:?}",
        text(&o)
    );
    assert!(
        text(&o).contains("esc.toml:3:1: surface.name"),
        "{}",
        text(&o)
    );
    // a trace that is not UTF-8 is called a trace, not a scenario
    std::fs::write(
        dir.path().join("bad.csv"),
        b"time_s,speed_km_per_h\n0,\xff\n",
    )
    .unwrap();
    let o = motodyn(
        &[
            "fit",
            "--preset",
            "paper-em",
            "--param",
            "body.mass_kg=50:200",
            "--trace",
            "bad.csv",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("trace files are UTF-8 CSV"),
        "{}",
        text(&o)
    );
    assert!(!dir.path().join("o").exists());
}

#[test]
fn huge_numbers_are_printed_short_everywhere() {
    let dir = tempfile::tempdir().unwrap();
    let o = motodyn(
        &[
            "advise",
            "--preset",
            "paper-icem",
            "--sight-distance",
            "1e300",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("--sight-distance 1e300: expected"),
        "{}",
        text(&o)
    );
    let o = motodyn(
        &[
            "fit",
            "--preset",
            "paper-em",
            "--param",
            "body.mass_kg=1e299:1e300",
            "--target",
            "final_speed_km_per_h=1e300",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("target  1.00000e300"), "{}", text(&o));
    assert!(text(&o).lines().all(|l| l.len() < 260), "{}", text(&o));
}

#[test]
fn cycle_rides_wmtc_part_1_and_reports_the_band_and_the_energy() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = scenarios_dir().join("electric-35kw.toml");
    let o = motodyn(
        &[
            "cycle",
            "wmtc-part1",
            scenario.to_str().unwrap(),
            "--out",
            "c",
            "--no-plots",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    let out = text(&o);
    assert!(out.contains("0 of 6001 rows outside the band"), "{out}");
    let s = summary(&dir.path().join("c"));
    assert_eq!(s["cycle"], "wmtc-part1");
    assert_eq!(s["following"]["rows_outside"], 0);
    let net = s["following"]["energy"]["net_wh_per_km"].as_f64().unwrap();
    assert!(net > 5.0 && net < 200.0, "{net}");
    assert!(s["run"]["energy"]["relative_residual"].as_f64().unwrap() < 1e-6);
    let trace = std::fs::read_to_string(dir.path().join("c/trace.csv")).unwrap();
    assert!(trace.starts_with(
        "time_s,speed_km_per_h,target_speed_km_per_h,band_low_km_per_h,band_high_km_per_h\n"
    ));
    assert_eq!(trace.lines().count(), 6002);
    // every number in the shortest text that round-trips (the time series' own), and the
    // target column the trace's own speed to the last bit
    let cycle = motodyn::rider::SpeedTrace::builtin("wmtc-part1").unwrap();
    let mut numbers = motodyn::output::NumberText::default();
    for line in trace.lines().skip(1) {
        let fields: Vec<&str> = line.split(',').collect();
        let values: Vec<f64> = fields.iter().map(|f| f.parse().unwrap()).collect();
        for (f, &x) in fields.iter().zip(&values) {
            let mut shortest = Vec::new();
            numbers.push(&mut shortest, x);
            assert_eq!(f.as_bytes(), &shortest[..], "{line}");
        }
        let want = motodyn::units::m_s_to_km_h(cycle.speed_at(values[0]));
        assert_eq!(values[2].to_bits(), want.to_bits(), "{line}");
    }
}

#[test]
fn cycle_refuses_an_unknown_cycle_and_a_bad_trace_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let o = motodyn(
        &[
            "cycle",
            "wmtc-part9",
            "--preset",
            "paper-icem",
            "--out",
            "x",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    let t = text(&o);
    assert!(t.contains("wmtc-part1, wmtc-part2, wmtc-part3"), "{t}");
    std::fs::write(
        dir.path().join("bad.csv"),
        "time_s,speed_km_per_h\n0,0\n1,abc\n",
    )
    .unwrap();
    let o = motodyn(
        &["cycle", "bad.csv", "--preset", "paper-icem", "--out", "x"],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    let t = text(&o);
    // the message names the file as given (the trace itself is named by its stem)
    assert!(
        t.contains("bad.csv:3:3: speed_km_per_h = `abc`: expected a number"),
        "{t}"
    );
    assert!(!dir.path().join("x").exists(), "nothing is written");
    // the study's DC-motor drive cannot take the follower's command: the key that fixes it
    let o = motodyn(
        &["cycle", "wmtc-part1", "--preset", "paper-em", "--out", "x"],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("electric_drive"), "{}", text(&o));
    // a grade column sets the road's grade: not together with the scenario's own grade
    std::fs::write(
        dir.path().join("hill.csv"),
        "time_s,speed_km_per_h,grade_percent\n0,0,0\n10,20,3\n20,20,3\n",
    )
    .unwrap();
    let electric = scenarios_dir().join("electric-35kw.toml");
    let electric = electric.to_str().unwrap();
    let o = motodyn(
        &[
            "cycle",
            "hill.csv",
            electric,
            "--set",
            "body.grade_deg=2",
            "--out",
            "x",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("body.grade_deg = 2: expected 0"),
        "{}",
        text(&o)
    );
    std::fs::write(
        dir.path().join("steep.csv"),
        "time_s,speed_km_per_h,grade_percent\n0,0,0\n10,20,130\n",
    )
    .unwrap();
    // a day-long trace at a millisecond would not fit in memory: refused before running
    let mut day = String::from("time_s,speed_km_per_h\n");
    for t in (0..=86_400).step_by(600) {
        day.push_str(&format!("{t},30\n"));
    }
    std::fs::write(dir.path().join("day.csv"), day).unwrap();
    let o = motodyn(
        &[
            "cycle",
            "day.csv",
            electric,
            "--interval",
            "0.001",
            "--out",
            "x",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("--interval 0.001")
            && text(&o).contains("expected an interval of at least"),
        "{}",
        text(&o)
    );
    let o = motodyn(&["cycle", "steep.csv", electric, "--out", "x"], dir.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("steep.csv:3:7: grade_percent = 130: expected a grade in [-100, 100]"),
        "{}",
        text(&o)
    );
    assert!(!dir.path().join("x").exists());
    // and with the grade alone it rides the hill: the work against the grade in the summary
    let o = motodyn(
        &["cycle", "hill.csv", electric, "--out", "x", "--no-plots"],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("x/summary.json")).unwrap())
            .unwrap();
    assert!(summary["run"]["energy"]["grade_j"].as_f64().unwrap() > 1000.0);
}

#[test]
fn the_written_files_give_the_tractive_energy_by_an_independent_integration() {
    // Done-when of the drive-cycle issue: plain numerical integration, from the files the
    // command writes (parameters.toml, timeseries.csv) and the trace's own grade column, of
    // (m·a + ½·ρ·Cd·A·v² + m·g·sin θ)·v over the realised speed, against the contact-patch
    // tractive energy of summary.json. m is the body's mass alone: in motodyn the wheels'
    // spin inertia, the rolling resistance and the water film's displacement act on the wheels
    // (hub side of the contact patch), so they are not part of the tractive force.
    let dir = tempfile::tempdir().unwrap();
    let mut csv_text = String::from("time_s,speed_km_per_h,grade_percent\n");
    let mut trace = Vec::new();
    for t in 0..=300 {
        let v = match t {
            0..=19 => 3.0 * t as f64,
            20..=199 => 60.0,
            200..=239 => 60.0 - 1.5 * (t - 200) as f64,
            _ => 0.0,
        };
        let g = match t {
            40..=99 => 3.0,
            100..=149 => -4.0,
            _ => 0.0,
        };
        csv_text.push_str(&format!("{t},{v},{g}\n"));
        trace.push((t as f64, v / 3.6, g));
    }
    std::fs::write(dir.path().join("hilly.csv"), csv_text).unwrap();
    let scenario = scenarios_dir().join("electric-35kw.toml");
    let o = motodyn(
        &[
            "cycle",
            "hilly.csv",
            scenario.to_str().unwrap(),
            "--set",
            "surface=wet",
            "--out",
            "c",
            "--no-plots",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    let out = dir.path().join("c");
    // the parameters as written
    let p: toml::Table = std::fs::read_to_string(out.join("parameters.toml"))
        .unwrap()
        .parse()
        .unwrap();
    let body = p["body"].as_table().unwrap();
    let num = |k: &str| body[k].as_float().unwrap();
    let (m, g) = (num("mass_kg"), num("gravity_m_s2"));
    let k = 0.5 * num("air_density_kg_m3") * num("drag_coefficient") * num("frontal_area_m2");
    assert_eq!(num("headwind_km_per_h"), 0.0);
    // the road's grade by distance from the trace: row k's grade from the distance covered there
    let mut by_distance = vec![(f64::NEG_INFINITY, 0.0)];
    let mut d = 0.0;
    for w in trace.windows(2) {
        d += 0.5 * (w[0].1 + w[1].1) * (w[1].0 - w[0].0);
        by_distance.push((d, w[1].2));
    }
    let sin_at = |x: f64| {
        let pct = by_distance.iter().rev().find(|s| s.0 <= x).unwrap().1;
        (pct / 100.0f64).atan().sin()
    };
    // the realised speed and position, as written
    let mut rdr = csv::Reader::from_path(out.join("timeseries.csv")).unwrap();
    let h = rdr.headers().unwrap().clone();
    let col = |name: &str| h.iter().position(|c| c == name).unwrap();
    let (it, ix, iv) = (col("time_s"), col("position_m"), col("speed_km_per_h"));
    let rows: Vec<(f64, f64, f64)> = rdr
        .records()
        .map(|r| {
            let r = r.unwrap();
            let f = |i: usize| r[i].parse::<f64>().unwrap();
            (f(it), f(ix), f(iv) / 3.6)
        })
        .collect();
    let mut load = 0.0;
    for w in rows.windows(2) {
        let ((t0, x0, v0), (t1, x1, v1)) = (w[0], w[1]);
        let (dt, vm) = (t1 - t0, 0.5 * (v0 + v1));
        let drag = 0.5 * k * (v0 * v0 + v1 * v1);
        let grade = m * g * sin_at(0.5 * (x0 + x1));
        load += (m * (v1 - v0) / dt + drag + grade) * vm * dt;
    }
    let s = summary(&out);
    let f = &s["following"]["energy"];
    let per_km = f["ledger_wh_per_km"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e[0] == "traction")
        .unwrap()[1]
        .as_f64()
        .unwrap();
    let tractive = per_km * f["distance_km"].as_f64().unwrap() * 3600.0;
    eprintln!("tractive {tractive:.0} J, independent road load {load:.0} J");
    assert!(s["run"]["energy"]["grade_j"].as_f64().unwrap().abs() > 1000.0);
    assert!(
        (tractive - load).abs() <= 5e-3 * tractive.abs(),
        "{tractive} vs {load}"
    );
}

#[test]
fn a_look_ahead_ride_and_the_route_advice_write_what_the_readme_shows() {
    let dir = tempfile::tempdir().unwrap();
    let route = scenarios_dir().join("route-bends.csv");
    let bike = scenarios_dir().join("electric-35kw.toml");
    let route = route.to_str().unwrap();
    let ride = motodyn(
        &[
            "run",
            bike.to_str().unwrap(),
            "--route",
            route,
            "--look-ahead",
            "--duration",
            "150",
            "--out",
            "ride",
        ],
        dir.path(),
    );
    assert!(ride.status.success(), "{}", text(&ride));
    let out = dir.path().join("ride");
    for f in ["route_speed.png", "route_friction.png", "route_lean.png"] {
        assert!(out.join(f).exists(), "{f}");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    // the ride ends 100 m past the last segment's start, without a slide, and the plan's
    // stretches say what set each speed
    assert!((summary["distance_m"].as_f64().unwrap() - 1600.0).abs() < 1e-6);
    assert!(summary["slide"].is_null());
    let plan = summary["route_plan"].as_array().unwrap();
    assert_eq!(plan[4]["set_by"], "curve");
    // (braking hard in the dry bend would slide the rear: the 100 m sight distance sets it)
    assert_eq!(plan[1]["set_by"], "sight distance");
    assert_eq!(plan[6]["set_by"], "speed limit");
    // the timeseries' speed where the 50 km/h limit holds (from 1200 m plus the rear offset
    // to 1500 m) stays within 1 km/h of it
    let csv = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let mut rows = csv.lines();
    let head: Vec<&str> = rows.next().unwrap().split(',').collect();
    let ix = head.iter().position(|h| *h == "position_m").unwrap();
    let iv = head.iter().position(|h| *h == "speed_km_per_h").unwrap();
    for r in rows {
        let c: Vec<f64> = r
            .split(',')
            .map(|x| x.parse().unwrap_or(f64::NAN))
            .collect();
        if (1210.0..1490.0).contains(&c[ix]) {
            assert!((c[iv] - 50.0).abs() < 1.0, "{} km/h at {} m", c[iv], c[ix]);
        }
    }
    let adv = motodyn(
        &[
            "advise",
            bike.to_str().unwrap(),
            "--route",
            route,
            "--sight-distance",
            "60",
            "--step",
            "50",
            "--out",
            "adv",
        ],
        dir.path(),
    );
    assert!(adv.status.success(), "{}", text(&adv));
    let a: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("adv/route_advice.json")).unwrap(),
    )
    .unwrap();
    assert!(dir.path().join("adv/route_advice.png").exists());
    for p in a["points"].as_array().unwrap() {
        let s = p["suitable_km_per_h"][0].as_f64().unwrap();
        for k in ["curve_km_per_h", "speed_limit_km_per_h"] {
            if let Some(v) = p[k].as_f64() {
                assert!(s <= v, "{p}");
            }
        }
        assert!(s <= p["stop_km_per_h"][0].as_f64().unwrap());
    }
    // a surface with a route is refused, naming both
    let both = motodyn(
        &[
            "run",
            "--preset",
            "paper-icem",
            "--route",
            route,
            "--surface",
            "wet",
            "--out",
            "x",
        ],
        dir.path(),
    );
    assert_eq!(both.status.code(), Some(2), "{}", text(&both));
    assert!(text(&both).contains("--route") && text(&both).contains("surface"));
    assert!(!dir.path().join("x").exists());
    // a route file's problem is placed as a scenario file's: FILE:LINE:COLUMN, then the
    // column (CSV) or the key (TOML)
    std::fs::write(
        dir.path().join("bad.csv"),
        "distance_m,surface\n0,dry\n50,lava\n",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("bad.toml"),
        "[[route.segment]]\nstart_m = 0.0\nsurface = \"dry\"\ngrade_percent = 300.0\n",
    )
    .unwrap();
    for (file, message) in [
        (
            "bad.csv",
            "error: bad.csv:3:4: surface = \"lava\": expected one of dry, wet, snow, ice\n",
        ),
        (
            "bad.toml",
            "error: bad.toml:4:1: route.segment[0].grade_percent = 300: expected a number in [-100, 100]\n",
        ),
    ] {
        let o = motodyn(
            &["run", "--preset", "paper-icem", "--route", file, "--out", "x"],
            dir.path(),
        );
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert_eq!(String::from_utf8_lossy(&o.stderr), message);
        assert!(!dir.path().join("x").exists());
    }
}

#[test]
fn export_fmu_packs_description_binary_and_scenario_and_refuses_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // the binary packed is the file given (a stand-in here; the Python tests pack the real one)
    std::fs::write(d.join("libstand-in.so"), b"\x7fELF stand-in").unwrap();
    let o = motodyn(
        &[
            "export-fmu",
            "--preset",
            "paper-icem",
            "--set",
            "body.mass_kg=200",
            "--method",
            "rodas5p",
            "--lib",
            "libstand-in.so",
            "--out",
            "bike.fmu",
        ],
        d,
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("5 inputs"), "{}", text(&o));
    // a gearbox adds its gear selector
    let six = motodyn(
        &[
            "export-fmu",
            "--preset",
            "naked-650",
            "--lib",
            "libstand-in.so",
            "--out",
            "six.fmu",
        ],
        d,
    );
    assert!(six.status.success(), "{}", text(&six));
    // with a gearbox and a lever clutch: gear_command and clutch_command too
    assert!(text(&six).contains("7 inputs"), "{}", text(&six));
    let mut zip = zip::ZipArchive::new(std::fs::File::open(d.join("bike.fmu")).unwrap()).unwrap();
    let mut names: Vec<String> = zip.file_names().map(String::from).collect();
    names.sort();
    let platform = if cfg!(target_os = "linux") {
        "linux64"
    } else {
        ""
    };
    if !platform.is_empty() {
        assert_eq!(
            names,
            [
                format!("binaries/{platform}/motodyn.so"),
                "modelDescription.xml".into(),
                "resources/scenario.toml".into()
            ]
        );
    }
    let mut read = |name: &str| {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut zip.by_name(name).unwrap(), &mut s).unwrap();
        s
    };
    let xml = read("modelDescription.xml");
    assert!(xml.contains("fmiVersion=\"2.0\"") && xml.contains("modelIdentifier=\"motodyn\""));
    // the --set is the parameter's start value and the scenario's value
    assert!(xml.contains("name=\"body.mass_kg\""));
    assert!(xml.contains("<Real unit=\"kg\" start=\"200.0\"/>"), "{xml}");
    let sc = read("resources/scenario.toml");
    assert!(sc.contains("mass_kg = 200.0"), "{sc}");
    // the method is fixed at export: the FMU integrates with the scenario it carries
    assert!(sc.contains("method = \"rodas5p\""), "{sc}");
    // exists without --force, no .fmu, a scenario with its own rider, a bad key, no binary:
    // exit 2, one message, nothing written
    let rider = d.join("rider.toml");
    std::fs::write(
        &rider,
        "format = 2\npreset = \"paper-icem\"\n[[rider.phase]]\nthrottle = 0.5\n",
    )
    .unwrap();
    for (args, expect) in [
        (
            vec![
                "--preset",
                "paper-icem",
                "--lib",
                "libstand-in.so",
                "--out",
                "bike.fmu",
            ],
            "exists (give --force",
        ),
        (
            vec![
                "--preset",
                "paper-icem",
                "--lib",
                "libstand-in.so",
                "--out",
                "bike.zip",
            ],
            "expected a file name ending in .fmu",
        ),
        (
            vec![
                rider.to_str().unwrap(),
                "--lib",
                "libstand-in.so",
                "--out",
                "r.fmu",
            ],
            "no [rider] section in a co-simulation",
        ),
        (
            vec![
                "--preset",
                "paper-icem",
                "--set",
                "body.mass=3",
                "--lib",
                "libstand-in.so",
                "--out",
                "k.fmu",
            ],
            "body.mass",
        ),
        (
            vec![
                "--preset",
                "paper-icem",
                "--lib",
                "nowhere.so",
                "--out",
                "n.fmu",
            ],
            "cargo build --release -p motodyn-fmu",
        ),
    ] {
        let mut all = vec!["export-fmu"];
        all.extend(args);
        let o = motodyn(&all, d);
        assert_eq!(o.status.code(), Some(2), "{all:?}: {}", text(&o));
        assert!(text(&o).contains(expect), "{all:?}: {}", text(&o));
    }
    let mut left: Vec<String> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(
        left,
        ["bike.fmu", "libstand-in.so", "rider.toml", "six.fmu"]
    );
}

#[test]
fn validate_tells_a_sweep_a_route_and_a_drive_cycle_from_a_scenario_and_checks_each() {
    let dir = tempfile::tempdir().unwrap();
    let root = scenarios_dir();
    let files = [
        (
            "sweep.toml",
            "format = 1\n[base]\npreset = \"naked-650\"\n[axes]\nsurface = [\"dry\", \"wet\"]\n\
             \"body.mass_kg\" = { from = 200, to = 300, step = 50 }\n",
        ),
        (
            "bad-sweep.toml",
            "format = 1\n[axes]\nsurface = [\"dry\", \"lava\"]\n",
        ),
        (
            "route.toml",
            "[[route.segment]]\nstart_m = 0.0\nsurface = \"dry\"\n\
             [[route.segment]]\nstart_m = 100.0\nsurface = \"wet\"\ncurve_radius_m = 50.0\n",
        ),
        ("bad-route.csv", "distance_m,surface\n0,dry\n50,lava\n"),
        ("trace.csv", "time_s,speed_km_per_h\n0,0\n10,36\n20,0\n"),
        ("bad-trace.csv", "time_s,speed_km_per_h\n0,0\n10,abc\n"),
    ];
    for (name, content) in files {
        std::fs::write(dir.path().join(name), content).unwrap();
    }
    let bends = root.join("route-bends.csv");
    let naked = root.join("naked-650.toml");
    for (file, code, out) in [
        ("sweep.toml", 0, "sweep.toml: ok (a sweep of 6 cases over surface × body.mass_kg)\n"),
        (
            "bad-sweep.toml",
            2,
            "error: 1 problem found\nbad-sweep.toml:3:19: axes.\"surface\"[1] = \"lava\": \
             expected one of dry, wet, snow, ice, or a table with name, b, c, d, e\n",
        ),
        (
            "route.toml",
            0,
            "route.toml: ok (a route of 2 segments from 0 to 100 m, 1 of them curves)\n",
        ),
        (
            bends.to_str().unwrap(),
            0,
            &format!(
                "{}: ok (a route of 8 segments from 0 to 1500 m, 2 of them curves)\n",
                bends.display()
            ),
        ),
        (
            "bad-route.csv",
            2,
            "error: 1 problem found\nbad-route.csv:3:4: surface = \"lava\": expected one of dry, \
             wet, snow, ice\n",
        ),
        (
            "trace.csv",
            0,
            "trace.csv: ok (a drive cycle of 3 points over 20 s, up to 36 km/h)\n",
        ),
        (
            "bad-trace.csv",
            2,
            "error: 1 problem found\nbad-trace.csv:3:4: speed_km_per_h = `abc`: expected a number\n",
        ),
        (
            naked.to_str().unwrap(),
            0,
            &format!("{}: ok (ICEM on dry, chain layout, 20 s)\n", naked.display()),
        ),
    ] {
        let o = motodyn(&["validate", file], dir.path());
        assert_eq!(o.status.code(), Some(code), "{file}: {}", text(&o));
        assert_eq!(text(&o), out, "{file}");
    }
    // --set overrides a scenario only; --kind says what a file is
    let o = motodyn(
        &["validate", "sweep.toml", "--set", "body.mass_kg=3"],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(
        text(&o),
        "error: --set body.mass_kg=3: expected a scenario file to override (sweep.toml is a sweep file)\n"
    );
    let o = motodyn(
        &["validate", "sweep.toml", "--kind", "scenario"],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("sweep.toml:2:2: base = a table"),
        "{}",
        text(&o)
    );
}

#[test]
fn a_scenario_with_a_route_is_advised_and_ridden_along_it() {
    // route-dry-then-wet.toml (paper-em, dry, then wet and 5 % uphill from 100 m) advised
    // without --route: its own road, the advice of the same segments given as a route file
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("road.toml"),
        "[[route.segment]]\nstart_m = 0.0\nsurface = \"dry\"\n\n[[route.segment]]\nstart_m = 100.0\nsurface = \"wet\"\ngrade_percent = 5.0\n",
    )
    .unwrap();
    let scenario = scenarios_dir().join("route-dry-then-wet.toml");
    let own = motodyn(
        &[
            "advise",
            scenario.to_str().unwrap(),
            "--step",
            "50",
            "--out",
            "own",
        ],
        dir.path(),
    );
    assert!(own.status.success(), "{}", text(&own));
    assert!(
        text(&own).contains("advising along the route of"),
        "{}",
        text(&own)
    );
    let given = motodyn(
        &[
            "advise",
            "--preset",
            "paper-em",
            "--route",
            "road.toml",
            "--step",
            "50",
            "--out",
            "given",
        ],
        dir.path(),
    );
    assert!(given.status.success(), "{}", text(&given));
    let read =
        |d: &str| std::fs::read_to_string(dir.path().join(d).join("route_advice.json")).unwrap();
    assert_eq!(read("own"), read("given"));
    // 0, 50, …, 200 m (the point just after the wet segment's start is the one at 100 m);
    // lower on the wet
    let a: serde_json::Value = serde_json::from_str(&read("own")).unwrap();
    let points = a["points"].as_array().unwrap();
    assert_eq!(points.len(), 5);
    let stop = |i: usize| points[i]["stop_km_per_h"][0].as_f64().unwrap();
    assert!(stop(4) < stop(0), "{} against {}", stop(4), stop(0));
    // and the look-ahead rider rides a scenario's road without --route (the naked-650's: the
    // paper EM's DC motor takes no speed-following rider), to 100 m past the last segment start
    std::fs::write(
        dir.path().join("ride.toml"),
        "format = 2\npreset = \"naked-650\"\n\n[[route.segment]]\nstart_m = 0.0\nsurface = \"dry\"\n\n[[route.segment]]\nstart_m = 100.0\nsurface = \"wet\"\ngrade_percent = 5.0\n\n[run]\nduration_s = 60.0\n",
    )
    .unwrap();
    let ride = motodyn(
        &[
            "run",
            "ride.toml",
            "--look-ahead",
            "--no-plots",
            "--out",
            "ride",
        ],
        dir.path(),
    );
    assert!(ride.status.success(), "{}", text(&ride));
    let s = summary(&dir.path().join("ride"));
    assert_eq!(s["route_plan"].as_array().unwrap().len(), 2, "{s}");
    assert!(
        (s["distance_m"].as_f64().unwrap() - 200.0).abs() < 1e-6,
        "{s}"
    );
}

#[test]
fn a_cycle_is_ridden_on_a_route_file_as_on_a_scenarios_own_road() {
    // a short trace (to 40 km/h and back to a stop in 60 s, 0.5 km) on the naked-650: over
    // `--route road.csv` (dry, then wet and 5 % uphill from 100 m) it is the ride of a
    // scenario with the same [[route.segment]]s, row for row; its ledger's grade work is the
    // climb's m·g·sin β over the distance past 100 m, its wet stretch pushes water aside, and
    // it costs more than the flat dry ride
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("trace.csv"),
        "time_s,speed_km_per_h\n0,0\n15,40\n45,40\n60,0\n",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("road.csv"),
        "distance_m,surface,grade_percent\n0,dry,0\n100,wet,5\n",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("own.toml"),
        "format = 2\npreset = \"naked-650\"\n\n[[route.segment]]\nstart_m = 0.0\nsurface = \"dry\"\n\n[[route.segment]]\nstart_m = 100.0\nsurface = \"wet\"\ngrade_percent = 5.0\n",
    )
    .unwrap();
    let ride = |args: &[&str], out: &str| {
        let mut all = vec!["cycle", "trace.csv"];
        all.extend_from_slice(args);
        all.extend_from_slice(&["--no-plots", "--out", out]);
        let o = motodyn(&all, dir.path());
        assert!(o.status.success(), "{}", text(&o));
        o
    };
    let given = ride(&["--preset", "naked-650", "--route", "road.csv"], "given");
    assert!(
        text(&given).contains("on route dry → wet"),
        "{}",
        text(&given)
    );
    ride(&["own.toml"], "own");
    ride(&["--preset", "naked-650"], "flat");
    let read = |d: &str, f: &str| std::fs::read_to_string(dir.path().join(d).join(f)).unwrap();
    assert_eq!(
        read("given", "timeseries.csv"),
        read("own", "timeseries.csv")
    );
    let energy = |d: &str| summary(&dir.path().join(d))["following"]["energy"].clone();
    let ledger = |d: &str, entry: &str| {
        let e = energy(d);
        let per_km = e["ledger_wh_per_km"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p[0] == entry)
            .unwrap()[1]
            .as_f64()
            .unwrap();
        per_km * e["distance_km"].as_f64().unwrap() * 3600.0 // J
    };
    let p = motodyn::presets::preset("naked-650", "dry").unwrap();
    let distance_m = energy("given")["distance_km"].as_f64().unwrap() * 1000.0;
    let sin = 0.05 / (1.0f64 + 0.05 * 0.05).sqrt();
    let climb = p.body.mass_kg * p.body.gravity_m_s2 * sin * (distance_m - 100.0);
    let grade = ledger("given", "grade");
    assert!(
        (grade / climb - 1.0).abs() < 1e-9,
        "{grade} J against {climb} J"
    );
    assert!(ledger("given", "contaminant") > 0.0);
    assert_eq!(ledger("flat", "grade"), 0.0);
    let net = |d: &str| energy(d)["net_wh_per_km"].as_f64().unwrap();
    assert!(
        net("given") > net("flat"),
        "{} against {}",
        net("given"),
        net("flat")
    );
    // a trace with its own grades takes no route: one message, nothing written
    std::fs::write(
        dir.path().join("graded.csv"),
        "time_s,speed_km_per_h,grade_percent\n0,0,2\n10,30,2\n",
    )
    .unwrap();
    let o = motodyn(
        &[
            "cycle",
            "graded.csv",
            "--preset",
            "naked-650",
            "--route",
            "road.csv",
            "--out",
            "x",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert_eq!(
        String::from_utf8_lossy(&o.stderr).trim(),
        "error: cycle `graded` has a grade_percent column and --route road.csv is a road: give the grades in one of them"
    );
    assert!(!dir.path().join("x").exists());
}

#[test]
fn a_sweep_rides_its_base_cycle_in_every_case_as_the_cycle_command_does() {
    // a sweep whose base rides a short trace (to 40 km/h and back to a stop in 60 s), named
    // relative to the sweep file, over two masses and two surfaces: each row's cycle columns
    // are `motodyn cycle`'s report of the same case to the last bit; the columns line up (the
    // net energy per km times the distance is the summary's energy drawn); heavier and wet
    // cost more; an ICE's fuel columns likewise; a grade axis with a graded trace is refused
    // before anything runs, placed at its value, and nothing is written
    let dir = tempfile::tempdir().unwrap();
    let sw = dir.path().join("sw");
    std::fs::create_dir(&sw).unwrap();
    std::fs::write(
        sw.join("trace.csv"),
        "time_s,speed_km_per_h\n0,0\n15,40\n45,40\n60,0\n",
    )
    .unwrap();
    std::fs::write(
        sw.join("graded.csv"),
        "time_s,speed_km_per_h,grade_percent\n0,0,0\n15,40,3\n45,40,3\n60,0,3\n",
    )
    .unwrap();
    let read = |path: &Path| -> Vec<std::collections::HashMap<String, String>> {
        let mut r = csv::Reader::from_path(path).unwrap();
        let header = r.headers().unwrap().clone();
        r.records()
            .map(|rec| {
                let rec = rec.unwrap();
                header
                    .iter()
                    .zip(rec.iter())
                    .map(|(h, v)| (h.to_string(), v.to_string()))
                    .collect()
            })
            .collect()
    };
    let cases = |preset: &str, out: &str| {
        std::fs::write(
            sw.join(format!("{out}.toml")),
            format!(
                "format = 1\n[base]\npreset = \"{preset}\"\ncycle = \"trace.csv\"\n[axes]\nsurface = [\"dry\", \"wet\"]\n\"body.mass_kg\" = [150.0, 250.0]\n"
            ),
        )
        .unwrap();
        let toml = format!("sw/{out}.toml");
        let o = motodyn(&["sweep", &toml, "--out", out], dir.path());
        assert!(o.status.success(), "{}", text(&o));
        read(&dir.path().join(out).join("summary.csv"))
    };
    let f = |row: &std::collections::HashMap<String, String>, k: &str| -> f64 {
        row[k]
            .parse()
            .unwrap_or_else(|_| panic!("{k} = {:?}", row[k]))
    };
    for (preset, extra) in [
        ("e-scooter-31kw", "range_km"),
        ("naked-650", "fuel_l_per_100km"),
    ] {
        let rows = cases(preset, preset);
        assert_eq!(rows.len(), 4);
        // with --timeseries each case writes the ride's rows: 60 s every 0.1 s, 601 and a header
        let toml = format!("sw/{preset}.toml");
        let o = motodyn(
            &[
                "sweep",
                &toml,
                "--out",
                "with-rows",
                "--timeseries",
                "--force",
            ],
            dir.path(),
        );
        assert!(o.status.success(), "{}", text(&o));
        for i in 0..4 {
            let ts = std::fs::read_to_string(
                dir.path()
                    .join(format!("with-rows/timeseries/case-{i:07}.csv")),
            )
            .unwrap();
            assert_eq!(ts.lines().count(), 602, "case {i}");
        }
        for (i, row) in rows.iter().enumerate() {
            assert_eq!(row["status"], "ok");
            let (surface, mass) = (&row["surface"], &row["body.mass_kg"]);
            let out = format!("{preset}-{i}");
            let o = motodyn(
                &[
                    "cycle",
                    "sw/trace.csv",
                    "--preset",
                    preset,
                    "--set",
                    &format!("surface={surface}"),
                    "--set",
                    &format!("body.mass_kg={mass}"),
                    "--no-plots",
                    "--out",
                    &out,
                ],
                dir.path(),
            );
            assert!(o.status.success(), "{}", text(&o));
            let s = summary(&dir.path().join(&out));
            let following = &s["following"];
            let energy = &following["energy"];
            // the same number: the CSV's text parses to its exact bits, serde_json's default
            // parser may land one unit in the last place off
            let same = |a: f64, b: f64, k: &str| {
                assert!(
                    (a.to_bits() as i64 - b.to_bits() as i64).abs() <= 1,
                    "{k}: sweep {a}, cycle {b}"
                )
            };
            for k in [
                "net_wh_per_km",
                "drawn_wh_per_km",
                "regenerated_wh_per_km",
                extra,
            ] {
                same(f(row, k), energy[k].as_f64().unwrap(), k);
            }
            for k in ["worst_speed_error_km_per_h", "rms_speed_error_km_per_h"] {
                same(f(row, k), following[k].as_f64().unwrap(), k);
            }
            for k in ["rows_outside", "excursions_not_tolerated"] {
                assert_eq!(f(row, k), following[k].as_f64().unwrap(), "{k}");
            }
            // J = Wh/km · km · 3600 s/h
            let drawn = f(row, "net_wh_per_km") * f(row, "distance_m") / 1000.0 * 3600.0;
            assert!(
                (drawn / f(row, "energy_drawn_j") - 1.0).abs() < 1e-12,
                "{drawn} J against {}",
                row["energy_drawn_j"]
            );
        }
        // cases: dry 150, dry 250, wet 150, wet 250. The cost is the battery's net energy, or
        // the fuel: an ICE's net is the engine's indicated work, its friction included, which
        // depends on the gear it cruises in (the naked-650 holds 2nd on this dry ride and 3rd
        // on the wet one: 25 % less friction work), while the fuel counts every part of it
        let cost_key = if extra == "range_km" {
            "net_wh_per_km"
        } else {
            "fuel_l_per_100km"
        };
        let cost: Vec<f64> = rows.iter().map(|r| f(r, cost_key)).collect();
        assert!(
            cost[1] > cost[0] && cost[3] > cost[2],
            "heavier costs more: {cost:?}"
        );
        assert!(
            cost[2] > cost[0] && cost[3] > cost[1],
            "wet costs more: {cost:?}"
        );
        // the other powertrain's columns are empty
        let other = if extra == "range_km" {
            "fuel_l_per_100km"
        } else {
            "range_km"
        };
        assert!(rows.iter().all(|r| r[other].is_empty()), "{other}");
    }
    std::fs::write(
        sw.join("g.toml"),
        "format = 1\n[base]\npreset = \"naked-650\"\ncycle = \"graded.csv\"\n[axes]\n\"body.grade_deg\" = [0.0, 2.0]\n",
    )
    .unwrap();
    let o = motodyn(&["sweep", "sw/g.toml", "--out", "g"], dir.path());
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains(
            "sw/g.toml:6:26: axes.\"body.grade_deg\"[1] = 2.0: expected a value the cycle can be ridden with (body.grade_deg = 2: expected 0 with a cycle that has a grade_percent column"
        ),
        "{}",
        text(&o)
    );
    assert!(!dir.path().join("g").exists());
}

/// `run --timings` adds the phases of the run's wall time on stderr, each a share of the whole
/// they add up to, and changes nothing else: the same stdout and the same files as without.
#[test]
fn timings_show_where_a_run_went_and_change_nothing_else() {
    let dir = tempfile::tempdir().unwrap();
    let args = |out: &'static str| {
        vec![
            "run",
            "--preset",
            "paper-em",
            "--duration",
            "2",
            "--no-plots",
            "--out",
            out,
        ]
    };
    let plain = motodyn(&args("a"), dir.path());
    let timed = motodyn(&[&args("b")[..], &["--timings"]].concat(), dir.path());
    assert!(
        plain.status.success() && timed.status.success(),
        "{}",
        text(&timed)
    );
    let (out_a, out_b) = (
        String::from_utf8_lossy(&plain.stdout).replace("wrote a:", "wrote b:"),
        String::from_utf8_lossy(&timed.stdout).into_owned(),
    );
    assert_eq!(out_a, out_b);
    assert!(plain.stderr.is_empty(), "{}", text(&plain));
    for f in ["summary.json", "timeseries.csv", "parameters.toml"] {
        assert_eq!(
            std::fs::read(dir.path().join("a").join(f)).unwrap(),
            std::fs::read(dir.path().join("b").join(f)).unwrap(),
            "{f}"
        );
    }
    let err = String::from_utf8_lossy(&timed.stderr);
    let ms = |line: &str| -> Vec<f64> {
        line.split(" ms")
            .next()
            .and_then(|l| l.split_whitespace().last())
            .and_then(|v| v.parse().ok())
            .into_iter()
            .collect()
    };
    let phases: Vec<f64> = err
        .lines()
        .filter(|l| l.contains(" ms ") && !l.contains("in all"))
        .flat_map(ms)
        .collect();
    let all: Vec<f64> = err
        .lines()
        .filter(|l| l.contains("in all"))
        .flat_map(ms)
        .collect();
    for phase in [
        "scenario read and checked",
        "solve, rows and CSV",
        "files moved into place",
    ] {
        assert!(err.contains(phase), "{phase}: {err}");
    }
    assert_eq!(all.len(), 1, "{err}");
    assert!(
        phases.len() >= 8 && phases.iter().all(|&p| p >= 0.0),
        "{err}"
    );
    let sum: f64 = phases.iter().sum();
    assert!(
        (sum - all[0]).abs() < 0.001 * phases.len() as f64,
        "{sum} {err}"
    );
}
