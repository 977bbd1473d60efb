//! The summary comes from the solution (issue 11 item 9): the same whatever the output
//! interval, crossings located on the dense output, settle times and peaks matching a
//! reference computed from a very fine, tight run by the definitions.

use motodyn::presets::preset;
use motodyn::rider::{Phase, Rider, Trigger};
use motodyn::simulate::{simulate_streaming, summarize, RunOptions, Summary};
use motodyn::vehicle::{Setup, Vehicle};

fn summary(v: &Vehicle, interval: f64, rtol: f64) -> Summary {
    simulate_streaming(
        v,
        &RunOptions {
            output_interval_s: interval,
            rtol,
            ..Default::default()
        },
        |_| {},
    )
    .unwrap()
}

fn vehicles() -> Vec<(String, Vehicle)> {
    let mut out = Vec::new();
    for name in ["paper-icem", "paper-em", "scooter-125"] {
        for surface in ["dry", "wet", "snow"] {
            let p = preset(name, surface).unwrap();
            out.push((format!("{name} {surface}"), Vehicle::new(&p).unwrap()));
        }
    }
    let p = preset("paper-icem", "dry").unwrap();
    let rider = Rider::schedule(vec![
        Phase::throttle(Trigger::Time(0.0), 1.0),
        Phase::brake(Trigger::Time(8.0), 0.4, 0.2),
        Phase::throttle(Trigger::Time(11.0), 1.0),
    ])
    .unwrap();
    let setup = Setup {
        rider,
        route: None,
        abs: false,
        tire_law: motodyn::chassis::tire::TireLaw::Surface,
    };
    out.push((
        "paper-icem throttle-brake-throttle".into(),
        Vehicle::build(&p, setup).unwrap(),
    ));
    out
}

#[test]
fn the_summary_does_not_depend_on_the_output_interval() {
    for (name, v) in vehicles() {
        let a = summary(&v, 0.01, 1e-6);
        for interval in [0.3, 5.0, 20.0] {
            let b = summary(&v, interval, 1e-6);
            assert_eq!(
                a, b,
                "{name}: output interval {interval} s changes the summary"
            );
        }
    }
}

#[test]
fn a_summary_without_the_rows_is_the_summary_with_them() {
    // the vehicles above, a six-speed launch (shifts, clutch locks) and a scenario with a
    // rider schedule and a route (surface and grade change along the way)
    let mut cases = vehicles();
    let naked = preset("naked-650", "dry").unwrap();
    cases.push(("naked-650 dry".into(), Vehicle::new(&naked).unwrap()));
    for file in ["route-dry-then-wet", "throttle-brake-throttle"] {
        let path = format!("{}/../../scenarios/{file}.toml", env!("CARGO_MANIFEST_DIR"));
        let text = std::fs::read_to_string(&path).unwrap();
        let sc = motodyn::scenario::parse(&text, &[]).unwrap();
        cases.push((file.into(), sc.vehicle().unwrap()));
    }
    for (name, v) in cases {
        let opts = RunOptions::default();
        let mut rows = 0;
        let with = simulate_streaming(&v, &opts, |_| rows += 1).unwrap();
        assert_eq!(rows, 2001, "{name}");
        assert_eq!(summarize(&v, &opts).unwrap(), with, "{name}");
    }
    // a run that fails: the same failure and the same partial summary
    let p = preset("paper-icem", "dry").unwrap();
    let v = Vehicle::new(&p).unwrap();
    let opts = RunOptions {
        max_steps: 40,
        ..Default::default()
    };
    let with = simulate_streaming(&v, &opts, |_| {}).unwrap_err();
    let without = summarize(&v, &opts).unwrap_err();
    assert_eq!(without.0.to_string(), with.0.to_string());
    assert!(!with.1.complete);
    assert_eq!(without.1, with.1);
}

#[test]
fn crossings_peaks_and_settle_times_match_a_fine_tight_reference() {
    for (name, v) in vehicles().into_iter().take(9) {
        let s = summary(&v, 5.0, 1e-6);
        // the reference: rtol 1e-10, rows every 1e-4 s, the definitions applied to the rows
        let dt = 1e-4;
        let mut rows: Vec<(f64, f64, f64, f64)> = Vec::with_capacity(200_002);
        simulate_streaming(
            &v,
            &RunOptions {
                output_interval_s: dt,
                rtol: 1e-10,
                ..Default::default()
            },
            |r| rows.push((r.t, r.obs.vx_m_s, r.obs.slip_front, r.obs.slip_rear)),
        )
        .unwrap();
        let cross = |level: f64| {
            rows.windows(2)
                .find(|w| w[0].1 < level && w[1].1 >= level)
                .map(|w| w[0].0 + (w[1].0 - w[0].0) * (level - w[0].1) / (w[1].1 - w[0].1))
        };
        for (got, level) in [
            (s.time_to_50_km_per_h_s, 50.0),
            (s.time_to_100_km_per_h_s, 100.0),
        ] {
            let want = cross(level / 3.6);
            match (got, want) {
                (Some(g), Some(w)) => assert!((g - w).abs() < 2e-4, "{name}: t{level} {g} vs {w}"),
                (None, None) => {}
                other => panic!("{name}: t{level} {other:?}"),
            }
        }
        let vmax = rows.iter().map(|r| r.1).fold(f64::MIN, f64::max);
        assert!(
            (s.max_speed_km_per_h / 3.6 - vmax).abs() <= 1e-5 * vmax,
            "{name}: max speed {} vs {}",
            s.max_speed_km_per_h / 3.6,
            vmax
        );
        for (w, got_peak, got_settle) in [
            (0, s.peak_slip_front, s.slip_settle_time_front_s),
            (1, s.peak_slip_rear, s.slip_settle_time_rear_s),
        ] {
            let k = |r: &(f64, f64, f64, f64)| if w == 0 { r.2 } else { r.3 };
            let peak = rows
                .iter()
                .map(k)
                .fold(0.0f64, |a, b| if b.abs() > a.abs() { b } else { a });
            assert!(
                (got_peak - peak).abs() <= 1e-3 * peak.abs(),
                "{name} wheel {w}: peak slip {got_peak} vs {peak}"
            );
            let fin = k(rows.last().unwrap());
            let band = (0.02 * fin.abs()).max(1e-9);
            let last_out = rows.iter().rposition(|r| (k(r) - fin).abs() > band);
            let settle = last_out.map_or(0.0, |i| rows[(i + 1).min(rows.len() - 1)].0);
            let end = rows.last().unwrap().0;
            match got_settle {
                Some(t) => assert!(
                    (t - settle).abs() < 0.01,
                    "{name} wheel {w}: settles at {t} s, reference {settle} s"
                ),
                None => assert!(
                    settle > 0.9 * end,
                    "{name} wheel {w}: not settled, reference {settle} s"
                ),
            }
        }
        eprintln!(
            "{name}: t50 {:?} s, settle {:?}/{:?} s, peaks {:.4}/{:.4}",
            s.time_to_50_km_per_h_s,
            s.slip_settle_time_front_s,
            s.slip_settle_time_rear_s,
            s.peak_slip_front,
            s.peak_slip_rear
        );
    }
}

/// The accuracy measure of docs/performance.md, by hand: reference top speed 20 m/s, so the
/// floor is 0.2 m/s. At 10.1 m/s an error of 0.1 counts relative to the speed, 0.1/10.1; at
/// 0.001 m/s (a start from rest) an error of 0.002 counts relative to the floor, 0.002/0.2
/// = 0.01 (relative to the speed it would be 2).
#[test]
fn the_speed_error_measure_is_relative_with_a_one_percent_floor() {
    use motodyn::simulate::worst_speed_error;
    let e = worst_speed_error(&[0.0, 10.0, 20.0], &[0.0, 10.1, 20.0]);
    assert!((e - 0.1 / 10.1).abs() < 1e-15, "{e}");
    let e = worst_speed_error(&[0.003, 10.0, 20.0], &[0.001, 10.0, 20.0]);
    assert!((e - 0.01).abs() < 1e-15, "{e}");
    assert_eq!(worst_speed_error(&[5.0, 20.0], &[5.0, 20.0]), 0.0);
}
