//! Tests of the real `motodyn` binary, each in its own temporary directory.

use std::path::Path;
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

#[test]
fn run_writes_timeseries_and_summary() {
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
    let csv = std::fs::read_to_string(dir.path().join("out/timeseries.csv")).unwrap();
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
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("out/summary.json")).unwrap(),
    )
    .unwrap();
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
    // the summary's final speed is the last row's speed
    let speed_col = header.iter().position(|c| *c == "speed_km_per_h").unwrap();
    let v_last: f64 = last[speed_col].parse().unwrap();
    assert!((json["final_speed_km_per_h"].as_f64().unwrap() - v_last).abs() < 1e-9);
    assert!(
        json["time_to_100_km_per_h_s"].is_null(),
        "never reached in 3 s"
    );
    assert!(json["solver"]["steps"].as_u64().unwrap() > 10);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("speed at end"), "{out}");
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
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    let csv = std::fs::read_to_string(dir.path().join("o/timeseries.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    for col in ["motor_speed_rpm", "current_a", "soc", "terminal_voltage_v"] {
        assert!(header.contains(col), "missing {col}");
    }
}

#[test]
fn bad_input_exits_2_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    for (args, needle) in [
        (vec!["run", "--preset", "nope", "--out", "o"], "paper-icem"),
        (
            vec!["run", "--surface", "mud", "--out", "o"],
            "dry, wet, snow, ice",
        ),
        (vec!["run", "--duration", "-1", "--out", "o"], "--duration"),
        (vec!["run", "--rtol", "NaN", "--out", "o"], "--rtol"),
    ] {
        let o = motodyn(&args, dir.path());
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(text(&o).contains(needle), "{args:?}: {}", text(&o));
        assert!(!dir.path().join("o").exists(), "{args:?} created output");
    }
}

#[test]
fn existing_output_is_not_clobbered_without_force() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("o")).unwrap();
    std::fs::write(dir.path().join("o/keep.txt"), "mine").unwrap();
    let o = motodyn(&["run", "--out", "o", "--duration", "0.5"], dir.path());
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--force"));
    assert!(!dir.path().join("o/timeseries.csv").exists());
    let o = motodyn(
        &["run", "--out", "o", "--duration", "0.5", "--force"],
        dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(dir.path().join("o/timeseries.csv").exists());
}

#[test]
fn presets_lists_both() {
    let dir = tempfile::tempdir().unwrap();
    let o = motodyn(&["presets"], dir.path());
    assert!(o.status.success());
    let t = text(&o);
    assert!(t.contains("paper-icem") && t.contains("paper-em"), "{t}");
}
