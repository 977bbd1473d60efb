//! Numerical robustness: odd but valid situations run to the end without NaN.

use motodyn::chassis::body::LiftOff;
use motodyn::presets::preset;
use motodyn::simulate::{simulate, RunOptions};
use motodyn::vehicle::{DriveLayout, InitialCondition, ModelParams, Vehicle};

fn finite(p: &ModelParams, r: &motodyn::simulate::RunResult) {
    for s in &r.samples {
        let v = motodyn::output::row_values(p.powertrain, s);
        assert!(v.iter().all(|x| x.is_finite()), "non-finite at t = {}", s.t);
    }
}

fn run(p: &ModelParams, opts: RunOptions) -> motodyn::simulate::RunResult {
    let r = simulate(&Vehicle::new(p).unwrap(), &opts).unwrap_or_else(|f| panic!("{}", f.error));
    finite(p, &r);
    r
}

#[test]
fn standstill_with_zero_throttle_stays_at_rest() {
    // the EM with the throttle closed, and the ICEM with the engine stopped and throttle closed
    let mut em = preset("paper-em", "dry").unwrap();
    em.throttle = 0.0;
    let mut icem = preset("paper-icem", "dry").unwrap();
    icem.throttle = 0.0;
    icem.initial_condition = InitialCondition::Rest;
    icem.engine.initial_speed_rpm = 0.0;
    for p in [em, icem] {
        let r = run(&p, RunOptions::default());
        assert_eq!(r.summary.distance_m, 0.0);
        assert_eq!(r.summary.max_speed_km_per_h, 0.0);
    }
    // an idling ICEM with the throttle closed creeps on the converter's drag only briefly
    let mut idle = preset("paper-icem", "dry").unwrap();
    idle.throttle = 0.0;
    idle.initial_condition = InitialCondition::Rest;
    let r = run(&idle, RunOptions::default());
    // ... powered only by the flywheel energy of the idling engine: ½·m·v² ≤ ½·J·ω0²
    let j = idle.engine.inertia_kg_m2 + idle.torque_converter.impeller_inertia_kg_m2;
    let w0 = motodyn::units::rpm_to_rad_s(idle.engine.initial_speed_rpm);
    let v_bound = (j * w0 * w0 / idle.body.mass_kg).sqrt() * 3.6;
    assert!(
        r.summary.max_speed_km_per_h < v_bound,
        "{} vs {v_bound}",
        r.summary.max_speed_km_per_h
    );
    assert!(r.summary.max_speed_km_per_h > 0.0);
}

#[test]
fn too_steep_a_grade_rolls_back() {
    let mut p = preset("paper-em", "dry").unwrap();
    p.body.grade_deg = 35.0;
    p.throttle = 0.3;
    p.layout = DriveLayout::Rear;
    let r = run(&p, RunOptions::default());
    assert!(
        r.summary.final_speed_km_per_h < -1.0,
        "{}",
        r.summary.final_speed_km_per_h
    );
    assert!(r.summary.energy.relative_residual < 1e-5);
}

#[test]
fn a_headwind_stronger_than_the_top_speed_pushes_back() {
    let mut p = preset("paper-em", "wet").unwrap();
    p.body.headwind_km_per_h = 250.0;
    let r = run(&p, RunOptions::default());
    assert!(
        r.summary.final_speed_km_per_h < 0.0,
        "{}",
        r.summary.final_speed_km_per_h
    );
}

#[test]
fn a_wheelie_is_reported_and_survived() {
    // a high CG over a short wheelbase with all the torque on the rear wheel
    let mut p = preset("paper-icem", "dry").unwrap();
    p.layout = DriveLayout::Rear;
    p.body.cg_height_m = 1.6;
    p.body.cg_to_rear_axle_m = 0.5;
    p.body.cg_to_front_axle_m = 1.0;
    let r = run(
        &p,
        RunOptions {
            duration_s: 5.0,
            ..Default::default()
        },
    );
    assert!(
        r.summary.lift_off.iter().any(|e| e.wheel == LiftOff::Front),
        "{:?}",
        r.summary.lift_off
    );
}

#[test]
fn one_hour_run_and_full_throttle_on_ice() {
    let p = preset("paper-icem", "ice").unwrap();
    let r = run(
        &p,
        RunOptions {
            duration_s: 3600.0,
            output_interval_s: 1.0,
            ..Default::default()
        },
    );
    assert_eq!(r.samples.len(), 3601);
    assert!(r.summary.energy.relative_residual < 1e-5);
}

#[test]
fn extreme_tolerances_inside_the_range_work_and_outside_are_rejected() {
    let p = preset("paper-em", "dry").unwrap();
    let loose = run(
        &p,
        RunOptions {
            rtol: 1e-2,
            ..Default::default()
        },
    );
    let tight = run(
        &p,
        RunOptions {
            rtol: 1e-11,
            duration_s: 5.0,
            ..Default::default()
        },
    );
    assert!(loose.summary.final_speed_km_per_h > 60.0);
    assert!(tight.summary.solver.steps > loose.summary.solver.steps);
    for rtol in [1e-13, 0.1, f64::NAN, 0.0, -1e-6] {
        let o = RunOptions {
            rtol,
            ..Default::default()
        };
        let e = o.check("run").finish().unwrap_err();
        assert_eq!(e.0[0].key, "run.rtol");
    }
}

#[test]
fn a_solver_that_gives_up_keeps_the_rows_so_far() {
    let p = preset("paper-icem", "wet").unwrap();
    let f = simulate(
        &Vehicle::new(&p).unwrap(),
        &RunOptions {
            max_steps: 50,
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(f.error.time_s() > 0.0 && f.error.time_s() < 20.0);
    assert!(!f.summary.complete);
    assert!(!f.samples.is_empty());
    assert!((f.summary.simulated_s - f.samples.last().unwrap().t).abs() < 1e-12);
    assert!(f.samples.last().unwrap().t <= f.error.time_s());
}

#[test]
fn every_csv_number_reads_back_as_the_exact_value_written() {
    use motodyn::output::{row_values, TimeSeriesWriter};
    for name in ["paper-icem", "paper-em"] {
        let p = motodyn::presets::preset(name, "wet").unwrap();
        let v = motodyn::vehicle::Vehicle::new(&p).unwrap();
        let r = motodyn::simulate::simulate(&v, &Default::default()).unwrap();
        let mut w = TimeSeriesWriter::new(p.powertrain, Vec::new()).unwrap();
        for s in &r.samples {
            w.write(s).unwrap();
        }
        let text = String::from_utf8(w.finish().unwrap()).unwrap();
        let mut rows = text.lines().skip(1);
        let mut numbers = 0;
        for s in &r.samples {
            let fields: Vec<&str> = rows.next().unwrap().split(',').collect();
            let want = row_values(p.powertrain, s);
            let got: Vec<f64> = fields
                .iter()
                .filter_map(|f| f.parse::<f64>().ok())
                .collect();
            assert_eq!(got.len(), want.len(), "{name}: numeric columns");
            for (g, w) in got.iter().zip(&want) {
                assert!(
                    g.to_bits() == w.to_bits() || (*g == 0.0 && *w == 0.0),
                    "{name}: {g} vs {w}"
                );
                numbers += 1;
            }
        }
        assert!(numbers > 50_000, "{numbers}");
    }
}

/// Significant digits of a decimal number's text (`-1.25e-7` has 3, `120` has 2).
fn significant_digits(text: &str) -> usize {
    let mantissa = text.split(['e', 'E']).next().unwrap();
    let digits: String = mantissa.chars().filter(char::is_ascii_digit).collect();
    let digits = digits.trim_start_matches('0');
    let digits = if mantissa.contains('.') {
        digits
    } else {
        // an integer's trailing zeros are its exponent, not digits
        digits.trim_end_matches('0')
    };
    digits.len().max(1)
}

#[test]
fn number_text_is_the_shortest_decimal_that_reads_back() {
    // An oracle apart from the formatter: every text reads back to the value's bits, and no
    // decimal with one significant digit fewer does (the correctly rounded one, by the
    // standard library's `{:.*e}`, and its two neighbours in the last digit).
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    let mut values = vec![
        0.1,
        1.0 / 3.0,
        2.0f64.powi(53),
        1e23,
        5e-324,
        f64::MIN_POSITIVE,
        f64::MAX,
        -0.0,
        120.0,
        -3.0,
        89.11659044806164,
        1.3784268828970996e-8,
    ];
    for _ in 0..20_000 {
        // xorshift64*: bit patterns over every exponent
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        let x = f64::from_bits(state.wrapping_mul(0x2545_f491_4f6c_dd1d));
        if x.is_finite() {
            values.push(x);
        }
    }
    let mut numbers = motodyn::output::NumberText::default();
    for &x in &values {
        let mut out = Vec::new();
        numbers.push(&mut out, x);
        let text = std::str::from_utf8(&out).unwrap();
        assert_eq!(
            text.parse::<f64>().unwrap().to_bits(),
            x.to_bits(),
            "{text}"
        );
        assert!(!text.ends_with(".0"), "{text}: integral values without .0");
        let d = significant_digits(text);
        if d > 1 {
            let fewer = format!("{:.*e}", d - 2, x.abs());
            let (mantissa, exponent) = fewer.split_once('e').unwrap();
            let m: i64 = mantissa.replace('.', "").parse().unwrap();
            for candidate in [m - 1, m, m + 1] {
                let c = format!("{}{candidate}e{}", if x < 0.0 { "-" } else { "" }, {
                    exponent.parse::<i32>().unwrap() - (d as i32 - 2)
                });
                let back: f64 = c.parse().unwrap();
                assert_ne!(back.to_bits(), x.to_bits(), "{text}: {c} is shorter");
            }
        }
    }
    for (x, want) in [(f64::NAN, "NaN"), (f64::INFINITY, "inf"), (-7.0, "-7")] {
        let mut out = Vec::new();
        numbers.push(&mut out, x);
        assert_eq!(std::str::from_utf8(&out).unwrap(), want);
    }
}
