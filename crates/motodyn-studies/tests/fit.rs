//! Calibration: recovery of known parameters and clean failures.

use motodyn::scenario::{from_preset, FORMAT_VERSION};
use motodyn::simulate::simulate;
use motodyn::units::m_s_to_km_h;
use motodyn::vehicle::Vehicle;
use motodyn_studies::fit::{FitParam, FitProblem, Target};

fn em_dry() -> String {
    format!("format = {FORMAT_VERSION}\npreset = \"paper-em\"\n")
}

#[test]
fn recovers_a_known_motor_constant_from_a_synthetic_trace() {
    // the "measurement": the model itself with k = 0.025 V·s/rad, sampled every 0.1 s
    let truth = 0.025;
    let sc = from_preset(
        "paper-em",
        &[format!("motor.motor_constant_v_s_per_rad={truth}")],
    )
    .unwrap();
    let run = simulate(&Vehicle::new(&sc.params).unwrap(), &sc.run).unwrap();
    let mut csv = String::from("time_s,speed_km_per_h\n");
    for s in run.samples.iter().step_by(10) {
        csv.push_str(&format!("{},{}\n", s.t, m_s_to_km_h(s.obs.vx_m_s)));
    }
    let problem = FitProblem {
        scenario: em_dry(),
        overrides: vec![],
        params: vec![FitParam::parse("motor.motor_constant_v_s_per_rad=0.01:0.05:0.02").unwrap()],
        targets: vec![Target::parse_trace(&csv, "trace.csv").unwrap()],
    };
    let r = problem.solve().unwrap();
    let k = r.values[0].1;
    assert!(
        (k / truth - 1.0).abs() < 1e-3,
        "fitted k = {k}, truth {truth}"
    );
    assert!(
        r.simulations > 5 && r.simulations < 500,
        "{} simulations",
        r.simulations
    );
}

#[test]
fn fits_a_scalar_target_and_two_parameters() {
    // two parameters, two targets: mass and motor constant from speed at 20 s and distance
    let sc = from_preset(
        "paper-em",
        &[
            "body.mass_kg=100".into(),
            "motor.motor_constant_v_s_per_rad=0.022".into(),
        ],
    )
    .unwrap();
    let s = simulate(&Vehicle::new(&sc.params).unwrap(), &sc.run)
        .unwrap()
        .summary;
    let problem = FitProblem {
        scenario: em_dry(),
        overrides: vec![],
        params: vec![
            FitParam::parse("body.mass_kg=60:150").unwrap(),
            FitParam::parse("motor.motor_constant_v_s_per_rad=0.015:0.03").unwrap(),
        ],
        targets: vec![
            Target::parse_scalar(&format!("final_speed_km_per_h={}", s.final_speed_km_per_h))
                .unwrap(),
            Target::parse_scalar(&format!(
                "time_to_50_km_per_h_s={}",
                s.time_to_50_km_per_h_s.unwrap()
            ))
            .unwrap(),
        ],
    };
    let r = problem.solve().unwrap();
    for res in &r.residuals {
        assert!(res.relative.abs() < 1e-4, "{res:?}");
    }
    assert!((r.values[0].1 / 100.0 - 1.0).abs() < 1e-2, "{:?}", r.values);
    assert!((r.values[1].1 / 0.022 - 1.0).abs() < 1e-2, "{:?}", r.values);
}

#[test]
fn bad_parameters_and_targets_fail_cleanly() {
    assert_eq!(
        FitParam::parse("body.mass_kg=1").unwrap_err().key,
        "--param"
    );
    assert_eq!(FitParam::parse("body.mass_kg").unwrap_err().key, "--param");
    assert!(Target::parse_scalar("top_speed=3")
        .unwrap_err()
        .expected
        .contains("final_speed_km_per_h"));
    assert!(Target::parse_scalar("final_speed_km_per_h=NaN").is_err());
    assert!(Target::parse_trace("t,v\n1,2\n", "m.csv")
        .unwrap_err()
        .expected
        .contains("time_s"));
    assert!(Target::parse_trace("time_s,speed_km_per_h\n1,2\n0.5,3\n", "m.csv").is_err());
    let target = vec![Target::parse_scalar("final_speed_km_per_h=70").unwrap()];
    for (param, needle) in [
        ("body.mass_kg=200:100", "LO < HI"),
        ("body.mass_kg=-50:100", "a value the model accepts"),
        ("layout=1:2", "numeric scalar key"),
        ("body.mass=1:2", "numeric scalar key"),
        ("body.mass_kg=60:100:500", "start value"),
    ] {
        let p = FitProblem {
            scenario: em_dry(),
            overrides: vec![],
            params: vec![FitParam::parse(param).unwrap()],
            targets: target.clone(),
        };
        let e = p.solve().unwrap_err().to_string();
        assert!(e.contains(needle), "{param}: {e}");
    }
}

#[test]
fn reproduction_report_values_are_fresh_runs() {
    let rep = motodyn_studies::reproduce::reproduce();
    assert_eq!(rep.cases.len(), 4);
    for c in &rep.cases {
        let p = motodyn::presets::preset(c.preset, c.surface).unwrap();
        let fresh = simulate(&Vehicle::new(&p).unwrap(), &Default::default())
            .unwrap()
            .summary;
        assert_eq!(c.summary, fresh, "{}", c.name);
        let speed = rep
            .comparisons
            .iter()
            .find(|x| x.case == c.name && x.quantity.starts_with("speed"))
            .unwrap();
        assert_eq!(speed.model, fresh.final_speed_km_per_h);
        let rear = rep
            .comparisons
            .iter()
            .find(|x| x.case == c.name && x.quantity == "final slip rear");
        if let Some(r) = rear {
            assert_eq!(r.model, fresh.final_slip_rear);
        }
    }
    // every published number is in the table
    assert_eq!(rep.comparisons.len(), 19);
    assert_eq!(rep.surfaces.len(), 8);
    // the committed report is what the command writes
    let committed = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/reproduction.md"
    ))
    .unwrap();
    assert_eq!(
        committed,
        rep.markdown("reproduction-", "motodyn reproduce --out docs --force"),
        "docs/reproduction.md is stale: run `motodyn reproduce --out docs --force`"
    );
}

#[test]
fn scalar_fields_are_the_summary_json_fields() {
    let p = motodyn::presets::preset("paper-icem", "dry").unwrap();
    let s = simulate(&Vehicle::new(&p).unwrap(), &Default::default())
        .unwrap()
        .summary;
    let js = serde_json::to_value(&s).unwrap();
    for f in motodyn::simulate::SCALAR_FIELDS {
        assert_eq!(s.scalar(f), js[f].as_f64(), "{f}");
    }
    assert_eq!(s.scalar("nope"), None);
}

#[test]
fn recovers_an_item_of_a_list_the_riders_throttle_in_a_phase() {
    // the scenario's own schedule: a part-throttle phase from the start, closed at 15 s
    let text = format!(
        "format = {FORMAT_VERSION}\npreset = \"paper-em\"\n\
         [[rider.phase]]\nthrottle = 0.6\n\
         [[rider.phase]]\nstart_s = 15.0\nthrottle = 0.0\n"
    );
    let truth = motodyn::scenario::parse(&text, &[]).unwrap();
    let s = simulate(&truth.vehicle().unwrap(), &truth.run)
        .unwrap()
        .summary;
    let problem = |key: &str| FitProblem {
        scenario: text.clone(),
        overrides: vec![],
        params: vec![FitParam::parse(&format!("{key}=0.3:1.0")).unwrap()],
        targets: vec![Target::parse_scalar(&format!("distance_m={}", s.distance_m)).unwrap()],
    };
    let r = problem("rider.phase[0].throttle").solve().unwrap();
    assert_eq!(r.values[0].0, "rider.phase[0].throttle");
    let u = r.values[0].1;
    assert!((u / 0.6 - 1.0).abs() < 1e-3, "fitted throttle {u}");
    // an item that is not a number, and a list the scenario does not have, are refused
    for (key, why) in [
        ("rider.phase[0].drive", "a numeric scalar key"),
        ("rider.phase[2].throttle", "a numeric scalar key"),
    ] {
        let e = problem(key).solve().unwrap_err().to_string();
        assert!(e.contains(why) && e.contains(key), "{key}: {e}");
    }
}

#[test]
fn a_traces_problems_are_placed_by_line_and_column_as_a_cycles() {
    use motodyn_studies::fit::problem_line;
    let problem = |csv: &str| problem_line(&Target::parse_trace(csv, "m.csv").unwrap_err());
    for (csv, message) in [
        // the cell's column counts the characters before it, from 1
        (
            "time_s,speed_km_per_h\n0,0\n0.5,abc\n",
            "m.csv:3:5: speed_km_per_h = `abc`: expected a finite number",
        ),
        // blank lines count as lines; the other columns of a run's CSV are ignored
        (
            "time_s,gear,speed_km_per_h\n0,1,0\n\n1,1,inf\n",
            "m.csv:4:5: speed_km_per_h = `inf`: expected a finite number",
        ),
        (
            "time_s,speed_km_per_h\n0,0\n1,2\n0.5,3\n",
            "m.csv:4:1: time_s = 0.5: expected a time after the previous row's 1",
        ),
        (
            "time_s,speed_km_per_h\n-1,0\n1,2\n",
            "m.csv:2:1: time_s = -1: expected a time >= 0",
        ),
        (
            "t,v\n0,0\n",
            "m.csv:1:1: expected a header with the columns time_s and speed_km_per_h (found: t, v)",
        ),
        (
            "time_s,speed_km_per_h\n0,0\n",
            "m.csv: expected at least 2 data rows (found 1)",
        ),
    ] {
        assert_eq!(problem(csv), message, "{csv:?}");
    }
    // a row of the wrong length is the CSV reader's own message, placed on its line
    assert!(problem("time_s,speed_km_per_h\n0,0\n1,2,3\n")
        .starts_with("m.csv:3:1: expected valid CSV ("));
    // a trace that starts later than 0 s is a measurement, and accepted
    let Target::Trace { times_s, .. } =
        Target::parse_trace("speed_km_per_h,time_s\n 10 , 0.5 \n12,1.0\n", "m.csv").unwrap()
    else {
        panic!("a trace")
    };
    assert_eq!(times_s, [0.5, 1.0]);
}
