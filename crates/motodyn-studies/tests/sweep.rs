//! Sweeps: product enumeration, shards, validation, and rows equal to single runs.

use motodyn::presets::preset;
use motodyn::simulate::simulate;
use motodyn::vehicle::Vehicle;
use motodyn_studies::sweep::{summary_columns, Sweep};

const FILE: &str = r#"
format = 1
[base]
preset = "paper-em"
set = ["run.duration_s=5"]
[axes]
surface = ["dry", "wet", "ice"]
"body.mass_kg" = { from = 60.0, to = 100.0, step = 20.0 }
"gearbox.ratio" = { from = 8.0, to = 12.0, count = 2 }
"#;

fn no_files(_: &str) -> Result<String, String> {
    Err("no files here".into())
}

#[test]
fn product_order_and_shards() {
    let s = Sweep::parse(FILE, no_files).unwrap();
    assert_eq!(s.len(), 3 * 3 * 2);
    assert_eq!(s.case(0).values, ["dry", "60.0", "8.0"]);
    assert_eq!(s.case(1).values, ["dry", "60.0", "12.0"]);
    assert_eq!(s.case(2).values, ["dry", "80.0", "8.0"]);
    assert_eq!(s.case(17).values, ["ice", "100.0", "12.0"]);
    // shards partition the product
    let mut all: Vec<usize> = (0..4).flat_map(|i| s.shard(i, 4)).collect();
    all.sort();
    assert_eq!(all, (0..18).collect::<Vec<_>>());
    assert_eq!(s.shard(1, 4), [1, 5, 9, 13, 17]);
}

#[test]
fn rows_equal_single_runs_and_heavier_is_slower() {
    let s = Sweep::parse(FILE, no_files).unwrap();
    let idx: Vec<usize> = (0..s.len()).collect();
    let res = s.run(&idx, |_| {});
    assert_eq!(res.len(), 18);
    assert_eq!(s.header().len(), 1 + 3 + summary_columns().len() + 1);
    // case 2: dry, 80 kg, gearbox 8 — the same as a single run with those values
    let mut p = preset("paper-em", "dry").unwrap();
    p.body.mass_kg = 80.0;
    p.gearbox.ratio = 8.0;
    let opts = motodyn::simulate::RunOptions {
        duration_s: 5.0,
        ..Default::default()
    };
    let single = simulate(&Vehicle::new(&p).unwrap(), &opts).unwrap().summary;
    assert_eq!(res[2].outcome.as_ref().unwrap(), &single);
    // every case: the sweep summarises without the rows (Sweep::summarize_case), and that is
    // the summary of the case run with its 501 rows
    for r in &res {
        let mut rows = 0;
        let (with_rows, _) = s.run_case(&r.case, |_| rows += 1).unwrap();
        assert_eq!(rows, 501, "{:?}", r.case.values);
        assert_eq!(
            r.outcome.as_ref().unwrap(),
            &with_rows,
            "{:?}",
            r.case.values
        );
    }
    // heavier → slower at 5 s on dry and wet (power-limited there; on ice more weight is more
    // grip, docs/decisions.md). The mass axis has stride 2 (the gearbox axis varies fastest).
    let mut compared = 0;
    for i in 0..res.len() - 2 {
        let (x, y) = (&res[i], &res[i + 2]);
        if x.case.values[0] == y.case.values[0]
            && x.case.values[0] != "ice"
            && x.case.values[2] == y.case.values[2]
        {
            let (a, b) = (x.outcome.as_ref().unwrap(), y.outcome.as_ref().unwrap());
            assert!(
                b.final_speed_km_per_h < a.final_speed_km_per_h,
                "{:?} → {:?}: {} vs {} km/h",
                x.case.values,
                y.case.values,
                a.final_speed_km_per_h,
                b.final_speed_km_per_h
            );
            compared += 1;
        }
    }
    // 2 surfaces × 2 ratios × 2 mass steps
    assert_eq!(compared, 8);
}

#[test]
fn bad_sweeps_name_the_key() {
    for (text, needle) in [
        ("[axes]\nsurface = [\"dry\"]\n", "format"),
        ("format = 1\n", "axes"),
        (
            "format = 1\n[axes]\n\"body.mass_kg\" = [60.0, -5.0]\n",
            "line 3, column 25: axes.\"body.mass_kg\"[1] = -5: expected a finite number > 0",
        ),
        (
            "format = 1\n[axes]\n\"body.mass_kgg\" = [60.0]\n",
            "did you mean",
        ),
        (
            "format = 1\n[axes]\n\"body.mass_kg\" = { from = 1.0, to = 2.0 }\n",
            "step",
        ),
        (
            "format = 1\n[axes]\n\"body.mass_kg\" = { from = 1.0, to = 2.0, step = -1.0 }\n",
            "> 0",
        ),
        (
            "format = 1\n[base]\nscenario = \"x.toml\"\n[axes]\nsurface = [\"dry\"]\n",
            "readable scenario",
        ),
        ("format = 1\n[axes]\nsurface = []\n", "non-empty"),
        ("format = 1\n[axes]\n\"body.mass_kg\" = { from = 60.0, to = 90.0, count = 3000 }\n\"tire.rolling_radius_m\" = { from = 0.2, to = 0.4, count = 3000 }\n\"gear.ratio\" = { from = 1.0, to = 3.0, count = 3000 }\n", "at most 1e7 cases"),
        // found by the fuzzer: a range so long that counting its values overflowed
        ("format = 1\n[axes]\n\"body.mass_kg\" = { from = 60.0, to = 9e21, step = 10.0 }\n", "9e20 cases: expected at most 1e7 cases"),
    ] {
        let e = Sweep::parse(text, no_files).unwrap_err().to_string();
        assert!(e.contains(needle), "{text}: {e}");
    }
}

#[test]
fn a_base_that_is_not_a_scenario_is_described_never_echoed_nor_blamed_on_an_axis() {
    let files = |p: &str| -> Result<String, String> {
        match p {
            "secrets.toml" => Ok("api_token = \"SECRET123\"\nname = \"x\"\n".into()),
            "binary.dat" => Ok("\u{1}\u{2}SECRET123 = =".into()),
            "broken.toml" => Ok("format = 2\n[body]\nmass_kg = -5\n".into()),
            _ => Err("no such file".into()),
        }
    };
    for (file, needle) in [
        ("secrets.toml", "has no `format` key"),
        ("binary.dat", "not valid TOML"),
        (
            "broken.toml",
            "1 problem (`motodyn validate broken.toml` lists them)",
        ),
    ] {
        let text = format!(
            "format = 1\n[base]\nscenario = \"{file}\"\n[axes]\nsurface = [\"dry\", \"wet\"]\n"
        );
        let e = Sweep::parse(&text, files).unwrap_err();
        let msg = e.to_string();
        assert_eq!(e.0.len(), 1, "{msg}");
        assert_eq!(e.0[0].key, "base.scenario", "{msg}");
        assert!(msg.contains(needle), "{msg}");
        assert!(!msg.contains("SECRET") && !msg.contains("axes"), "{msg}");
    }
    // a bad base override is the base's, not an axis's
    let e = Sweep::parse(
        "format = 1\n[base]\nset = [\"body.mass_kg=-1\"]\n[axes]\nsurface = [\"dry\"]\n",
        files,
    )
    .unwrap_err();
    assert_eq!(
        e.located("s.toml", |_| String::new()),
        "s.toml:3:1: body.mass_kg = -1: expected a finite number > 0 (set by base.set)"
    );
}

#[test]
fn a_sweeps_problems_are_placed_at_their_keys_and_values() {
    // each line as `motodyn sweep` prints it, the columns counted by hand (a list's value at
    // its first character, a range's end at its key)
    let text = "format = 1\n[base]\npreset = \"naked-650\"\n[axes]\n\
                surface = [\"dry\", \"lava\"]\n\
                \"body.mass_kg\" = { from = -10.0, to = 100.0, step = 10.0 }\n\
                layout = [\"rear\", \"front\"]\n\
                colour = 3\n";
    let e = Sweep::parse(text, no_files).unwrap_err();
    let lines = e.located("s.toml", |_| String::new());
    assert_eq!(
        lines.lines().collect::<Vec<_>>(),
        [
            "s.toml:5:19: axes.\"surface\"[1] = \"lava\": expected one of dry, wet, snow, ice, or a table with name, b, c, d, e",
            "s.toml:6:20: axes.\"body.mass_kg\".from = -10: expected a finite number > 0",
            "s.toml:8:1: axes.\"colour\" = 3: expected a list of values or a range table",
        ],
        "{lines}"
    );
    // a value that is refused for what it does with another key says so: 2600 rpm makes the
    // naked-650's downshift line (2500 rpm) too close for a shift out of first (×0.7467)
    let e = Sweep::parse(
        "format = 1\n[base]\npreset = \"naked-650\"\n[axes]\n\
         \"transmission.part_throttle_upshift_rpm\" = [4000, 2600]\n",
        no_files,
    )
    .unwrap_err();
    assert_eq!(
        e.located("s.toml", |_| String::new()),
        "s.toml:5:51: axes.\"transmission.part_throttle_upshift_rpm\"[1] = 2600: expected \
         downshift_rpm < part_throttle_upshift_rpm × 0.7467 (the smallest step ratio), so that an \
         upshift does not fall below the downshift speed (as it makes \
         transmission.downshift_rpm = 2500 and transmission.part_throttle_upshift_rpm = 2600)"
    );
}

#[test]
fn ranges_are_written_without_float_noise_and_huge_products_are_refused_before_allocating() {
    let s = Sweep::parse(
        "format = 1\n[axes]\nthrottle = { from = 0.1, to = 0.5, step = 0.1 }\n\"body.mass_kg\" = { from = 100, to = 101, count = 4 }\n",
        |_| Err("none".into()),
    )
    .unwrap();
    let values: Vec<Vec<String>> = s.axes.iter().map(|a| a.1.clone()).collect();
    assert_eq!(values[0], ["0.1", "0.2", "0.3", "0.4", "0.5"]);
    assert_eq!(
        values[1],
        ["100.0", "100.3333333333", "100.6666666667", "101.0"]
    );
    // a range over an integer key gives integral values the key accepts
    let s = Sweep::parse(
        "format = 1\n[axes]\n\"run.max_steps\" = { from = 100000, to = 300000, step = 100000 }\n",
        |_| Err("none".into()),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.axes[0].1, ["100000.0", "200000.0", "300000.0"]);
    for i in 0..s.len() {
        s.scenario_of(&s.case(i)).unwrap();
    }
    // 1e21 cases: refused with the real count (each axis alone is allowed), counted before
    // any value is made
    let e = Sweep::parse(
        "format = 1\n[axes]\n\"body.mass_kg\" = { from = 100, to = 200, count = 10000000 }\n\"tire.rolling_radius_m\" = { from = 0.2, to = 0.4, count = 10000000 }\nthrottle = { from = 0, to = 1, count = 10000000 }\n",
        |_| Err("none".into()),
    )
    .unwrap_err();
    assert!(e.to_string().contains("axes = 1e21 cases"), "{e}");
}

#[test]
fn an_axis_over_an_item_of_a_list_is_the_run_with_that_item_set() {
    // the naked-650's fourth gear, taken from its preset's list: each row is the single run
    // with that one ratio set and the others kept
    let file = r#"
format = 1
[base]
preset = "naked-650"
set = ["run.duration_s=8"]
[axes]
"transmission.ratios[3]" = [1.25, 1.35]
"#;
    let s = Sweep::parse(file, no_files).unwrap();
    let res = s.run(&[0, 1], |_| {});
    for (r, ratio) in res.iter().zip(["1.25", "1.35"]) {
        let sc = motodyn::scenario::from_preset(
            "naked-650",
            &[
                "run.duration_s=8".into(),
                format!("transmission.ratios[3]={ratio}"),
            ],
        )
        .unwrap();
        assert_eq!(
            sc.params.transmission.ratios[3],
            ratio.parse::<f64>().unwrap()
        );
        assert_eq!(
            sc.params.transmission.ratios[2], 1.632,
            "the preset's third gear"
        );
        let single = simulate(&sc.vehicle().unwrap(), &sc.run).unwrap().summary;
        assert_eq!(r.outcome.as_ref().unwrap(), &single);
    }
    // the two rows differ: the ratio took effect (fourth gear is reached within 8 s)
    assert_ne!(res[0].outcome, res[1].outcome);
    // an index beyond the list is the axis's error, with the list's length
    let e = Sweep::parse(&file.replace("ratios[3]", "ratios[9]"), no_files)
        .unwrap_err()
        .to_string();
    assert!(e.contains("an index from 0 to 5"), "{e}");
}

#[test]
fn a_sweep_stopped_from_its_progress_skips_the_cases_not_started() {
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    let s = Sweep::parse(FILE, no_files).unwrap();
    let idx: Vec<usize> = (0..s.len()).collect();
    // never stopped: the rows of `run`
    let never = AtomicBool::new(false);
    let whole = s.run_until(&idx, |_| {}, &never).unwrap();
    let plain = s.run(&idx, |_| {});
    assert_eq!(whole.len(), plain.len());
    for (a, b) in whole.iter().zip(&plain) {
        assert_eq!((&a.case.values, &a.outcome), (&b.case.values, &b.outcome));
    }
    // stopped after 3 cases: no result, and fewer cases run than the 18 (each worker finishes
    // the case it has, at most one per thread of the pool)
    let stop = AtomicBool::new(false);
    let ran = AtomicUsize::new(0);
    let out = s.run_until(
        &idx,
        |n| {
            ran.fetch_max(n, Ordering::SeqCst);
            if n >= 3 {
                stop.store(true, Ordering::SeqCst);
            }
        },
        &stop,
    );
    assert!(out.is_none());
    let threads = rayon::current_num_threads();
    assert!(
        ran.load(Ordering::SeqCst) < 3 + threads,
        "{ran:?} cases with {threads} threads"
    );
}

#[test]
fn a_cycle_sweep_adds_the_cycle_columns_and_every_row_has_the_header_s_length() {
    // the cycle columns come after the summary's and before the status, only when the sweep
    // rides a cycle; a row is as long as the header whether its case ran, failed, or ran
    // without a report
    use motodyn_studies::sweep::{CaseResult, CYCLE_COLUMNS};
    let plain = Sweep::parse(FILE, no_files).unwrap();
    let riding = Sweep::parse(
        "format = 1\n[base]\npreset = \"e-scooter-31kw\"\ncycle = \"wmtc-part1\"\n[axes]\nsurface = [\"dry\", \"wet\"]\n",
        no_files,
    )
    .unwrap();
    assert!(plain.cycle.is_none());
    assert_eq!(riding.cycle.as_ref().unwrap().name, "wmtc-part1");
    let h = riding.header();
    assert_eq!(
        h.len(),
        1 + 1 + summary_columns().len() + CYCLE_COLUMNS.len() + 1
    );
    assert_eq!(
        &h[h.len() - 1 - CYCLE_COLUMNS.len()..h.len() - 1],
        &CYCLE_COLUMNS.map(String::from)[..]
    );
    assert!(!plain.header().iter().any(|c| c == "net_wh_per_km"));
    let summary = {
        let v = Vehicle::new(&preset("paper-em", "dry").unwrap()).unwrap();
        let opts = motodyn::simulate::RunOptions {
            duration_s: 1.0,
            ..Default::default()
        };
        simulate(&v, &opts).unwrap().summary
    };
    for s in [&plain, &riding] {
        for outcome in [
            Ok(summary.clone()),
            Err("invalid combination: x".to_string()),
        ] {
            let r = CaseResult {
                case: s.case(0),
                outcome,
                cycle: None,
            };
            assert_eq!(s.row(&r).len(), s.header().len());
        }
    }
    // a case that rode: its report in its row, under the report's names; summarised as the
    // sweep does, it still rides its rows (the report is computed from them)
    let r = CaseResult::new(riding.case(1), riding.run_case(&riding.case(1), |_| {}));
    let summarised = riding.summarize_case(&riding.case(1)).unwrap();
    assert_eq!(r.outcome.as_ref().unwrap(), &summarised.0);
    assert!(summarised.1.is_some());
    let report = r.cycle.as_ref().expect("a cycle case has its report");
    let row = riding.row(&r);
    let at = |name: &str| &row[h.iter().position(|c| c == name).unwrap()];
    assert_eq!(at("surface"), "wet");
    assert_eq!(at("status"), "ok");
    assert_eq!(
        at("net_wh_per_km").parse::<f64>().unwrap(),
        report.energy.net_wh_per_km
    );
    assert_eq!(
        at("range_km").parse::<f64>().unwrap(),
        report.energy.range_km.unwrap()
    );
    assert_eq!(at("fuel_l_per_100km"), "");
    assert_eq!(at("rows_outside"), &report.rows_outside.to_string());
    // every number as the time series writes it (the shortest text that round-trips: the
    // speed at the cycle's end, ~1e-54 km/h, in exponent form, not as 57 decimals)
    let mut numbers = motodyn::output::NumberText::default();
    for (name, field) in h.iter().zip(&row) {
        if let Ok(x) = field.parse::<f64>() {
            if name == "energy_relative_residual" {
                continue; // written `{:e}` on purpose
            }
            let mut shortest = Vec::new();
            numbers.push(&mut shortest, x);
            assert_eq!(field, &String::from_utf8(shortest).unwrap(), "{name}");
        }
    }
    // the ride is the trace's length, whatever run.duration_s says
    assert_eq!(
        at("distance_m").parse::<f64>().unwrap(),
        r.outcome.as_ref().unwrap().distance_m
    );
    assert!((r.outcome.as_ref().unwrap().simulated_s - 600.0).abs() < 1e-9);
}

#[test]
fn a_cycle_too_long_for_a_sweep_s_memory_is_refused_at_base_cycle() {
    // a case keeps its rows for the report (0.1 s apart): 1e6 s of trace would be gigabytes
    // per thread and is refused; a day fits; the bound the message states is the boundary
    // (a trace that long is taken, one second longer refused)
    let spec = "format = 1\n[base]\ncycle = \"t.csv\"\n[axes]\nsurface = [\"dry\"]\n";
    let trace = |end_s: f64| move |_: &str| Ok(format!("time_s,speed_km_per_h\n0,0\n{end_s},0\n"));
    assert!(
        Sweep::parse(spec, trace(86_400.0)).is_ok(),
        "a day of trace fits"
    );
    let e = Sweep::parse(spec, trace(1e6)).unwrap_err().to_string();
    let stated = "base.cycle = \"t.csv\": expected a cycle of at most ";
    let at = e.find(stated).unwrap_or_else(|| panic!("{e}")) + stated.len();
    let longest: f64 = e[at..].split(' ').next().unwrap().parse().unwrap();
    assert!(e.contains("s in a sweep (this one lasts 1e6 s"), "{e}");
    assert!(
        Sweep::parse(spec, trace(longest)).is_ok(),
        "{longest} s is within the bound"
    );
    assert!(
        Sweep::parse(spec, trace(longest + 1.0)).is_err(),
        "{longest} + 1 s is not"
    );
}
