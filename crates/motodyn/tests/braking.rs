//! Emergency stops: friction-limited distances, ABS, lock-up, stoppies, energy, safe speeds.

use motodyn::chassis::body::LiftOff;
use motodyn::presets::preset;
use motodyn::rider::Rider;
use motodyn::road::SURFACE_NAMES;
use motodyn::simulate::drive;
use motodyn::solver::SolverOptions;
use motodyn::stopping::{safe_speed_km_per_h, simulate_stop};
use motodyn::vehicle::ModelParams;
use motodyn::vehicle::{Setup, Vehicle};

const PRESETS: [&str; 3] = ["paper-icem", "paper-em", "scooter-125"];

fn no_drag(name: &str, surface: &str) -> ModelParams {
    let mut p = preset(name, surface).unwrap();
    p.body.drag_coefficient = 0.0;
    p
}

fn ideal(v_km_h: f64, mu: f64, g: f64) -> f64 {
    let v = v_km_h / 3.6;
    v * v / (2.0 * g * mu.abs())
}

#[test]
fn abs_stops_within_ten_percent_of_the_friction_limit() {
    // without drag, v²/(2·g·μpeak) is a hard lower bound: no tire can do better than its peak
    for name in PRESETS {
        for surface in ["dry", "wet"] {
            let p = no_drag(name, surface);
            let (_, mu_peak) = p.surface.coefficients.peak();
            let r = simulate_stop(&p, 100.0, true, 1e-6).unwrap();
            assert!(
                r.stopped && r.lift_off.is_empty(),
                "{name} {surface}: {r:?}"
            );
            let ratio = r.braking_distance_m / ideal(100.0, mu_peak, p.body.gravity_m_s2);
            assert!(
                (1.0..1.10).contains(&ratio),
                "{name} {surface}: ABS distance ratio {ratio}"
            );
            assert!(
                r.lock_up.is_empty(),
                "{name} {surface}: ABS let a wheel lock: {:?}",
                r.lock_up
            );
            assert!(
                r.energy_residual_relative < 1e-6,
                "{name} {surface}: {}",
                r.energy_residual_relative
            );
        }
    }
}

#[test]
fn locked_wheels_slide_at_the_locked_friction() {
    for surface in SURFACE_NAMES {
        let mut p = no_drag("paper-icem", surface);
        p.brakes.front_max_torque_n_m = 5000.0;
        p.brakes.rear_max_torque_n_m = 5000.0;
        let mu_lock = p.surface.coefficients.friction_coefficient(-1.0);
        let r = simulate_stop(&p, 100.0, false, 1e-6).unwrap();
        let ratio = r.braking_distance_m / ideal(100.0, mu_lock, p.body.gravity_m_s2);
        // the lever ramp (0.2 s) and actuation lag add a little
        assert!(
            (1.0..1.08).contains(&ratio),
            "{surface}: locked distance ratio {ratio}"
        );
        let wheels: Vec<&str> = r.lock_up.iter().map(|l| l.wheel).collect();
        assert!(
            wheels.contains(&"front") && wheels.contains(&"rear"),
            "{surface}: {wheels:?}"
        );
    }
}

#[test]
fn wet_is_longer_than_dry_and_abs_never_lengthens_the_stop() {
    for name in PRESETS {
        for v in (20..=160).step_by(20) {
            let v = v as f64;
            let mut by_surface = Vec::new();
            for surface in SURFACE_NAMES {
                let p = preset(name, surface).unwrap();
                let with = simulate_stop(&p, v, true, 1e-6).unwrap();
                let without = simulate_stop(&p, v, false, 1e-6).unwrap();
                assert!(
                    with.braking_distance_m <= without.braking_distance_m * (1.0 + 1e-9),
                    "{name} {surface} {v} km/h: ABS {} m > no ABS {} m",
                    with.braking_distance_m,
                    without.braking_distance_m
                );
                by_surface.push((with.braking_distance_m, without.braking_distance_m));
            }
            for w in by_surface.windows(2) {
                // dry < wet < snow < ice, with and without ABS
                assert!(
                    w[0].0 < w[1].0 && w[0].1 < w[1].1,
                    "{name} {v} km/h: {by_surface:?}"
                );
            }
        }
    }
}

#[test]
fn reaction_distance_is_speed_times_reaction_time() {
    let mut p = no_drag("paper-em", "dry");
    p.manoeuvre.reaction_time_s = 1.5;
    let r = simulate_stop(&p, 72.0, true, 1e-6).unwrap();
    assert!((r.reaction_distance_m - 30.0).abs() < 1e-12);
    assert!((r.total_distance_m - r.reaction_distance_m - r.braking_distance_m).abs() < 1e-12);
    // a mean deceleration of a stop from 20 m/s below the dry peak of 1 g
    assert!(
        r.mean_deceleration_m_s2 < 9.81 && r.mean_deceleration_m_s2 > 5.0,
        "{r:?}"
    );
}

#[test]
fn safe_speed_is_the_last_whole_km_per_h_that_stops_in_time() {
    for name in ["paper-icem", "scooter-125"] {
        for surface in ["dry", "wet"] {
            let p = preset(name, surface).unwrap();
            for sight in [50.0, 100.0] {
                for abs in [true, false] {
                    let v = safe_speed_km_per_h(&p, sight, abs, 1e-6).unwrap();
                    assert!(v > 10 && v < 200, "{name} {surface} {sight} m: {v}");
                    let at = simulate_stop(&p, v as f64, abs, 1e-6)
                        .unwrap()
                        .total_distance_m;
                    let above = simulate_stop(&p, v as f64 + 1.0, abs, 1e-6)
                        .unwrap()
                        .total_distance_m;
                    assert!(
                        at <= sight && above > sight,
                        "{name} {surface} {sight} m abs={abs}: {v} km/h → {at} m, +1 → {above} m"
                    );
                }
            }
        }
    }
}

#[test]
fn a_stoppie_is_reported_when_the_deceleration_asks_for_it() {
    // CG high above a short wheelbase: decelerating at μ·g > g·a/h lifts the rear
    let mut p = no_drag("scooter-125", "dry");
    p.body.cg_height_m = 1.0;
    p.brakes.rear_max_torque_n_m = 0.0;
    let r = simulate_stop(&p, 60.0, false, 1e-6).unwrap();
    assert!(r.lift_off.iter().any(|l| l.wheel == LiftOff::Rear), "{r:?}");
    // with the rear in the air the front carries everything: decel = μ·g at most
    assert!(r.peak_deceleration_m_s2 <= 9.81 * 1.0 + 1e-6);
    // the normal CG height does not lift
    let q = no_drag("scooter-125", "dry");
    assert!(simulate_stop(&q, 60.0, true, 1e-6)
        .unwrap()
        .lift_off
        .is_empty());
}

#[test]
fn brakes_hold_a_stopped_motorcycle_on_a_slope_without_chattering() {
    let mut p = preset("scooter-125", "dry").unwrap();
    p.body.grade_deg = -10.0;
    let veh = Vehicle::build(
        &p,
        Setup {
            rider: Rider::emergency_stop(
                &motodyn::chassis::brakes::ManoeuvreParams {
                    brake_level: 1.0,
                    lever_ramp_s: 0.0,
                    ..Default::default()
                },
                -1.0,
            ),
            route: None,
            abs: false,
            tire_law: motodyn::chassis::tire::TireLaw::Surface,
        },
    )
    .unwrap();
    let mut y0 = veh.cruise_state(0.0);
    let (bf, br) = veh.idx.brake.unwrap();
    y0[bf] = 1.0;
    y0[br] = 1.0;
    let vx = veh.idx.vx;
    let mut worst: f64 = 0.0;
    let stats = drive(&veh, 0.0, &y0, 5.0, SolverOptions::default(), |s, _| {
        worst = worst.max(s.end_state()[vx].abs());
        true
    })
    .unwrap()
    .stats;
    // it creeps at most a few mm/s (regularised friction) and the solver is not fighting a
    // sign switch: few steps, no rejections
    assert!(worst < 5e-3, "speed {worst} m/s");
    assert!(stats.steps < 100 && stats.rejected_steps < 10, "{stats:?}");
}

/// A stop integrated with the run's method: `Accuracy { method: Rodas5p }` steps with Rodas5P
/// (its own step count), and both methods give the same stopping distance — at rtol 1e-10 to
/// 1e-8 relative (convergence), at 1e-6 to 1e-5 — with and without ABS.
#[test]
fn a_stop_follows_the_runs_method_and_both_methods_agree() {
    use motodyn::solver::Method;
    use motodyn::stopping::Accuracy;
    let p = preset("paper-icem", "wet").unwrap();
    for abs in [true, false] {
        let stop = |rtol: f64, method: Method| {
            simulate_stop(&p, 80.0, abs, Accuracy { rtol, method }).unwrap()
        };
        let (a4, a5) = (stop(1e-10, Method::Rodas4), stop(1e-10, Method::Rodas5p));
        let (b4, b5) = (stop(1e-6, Method::Rodas4), stop(1e-6, Method::Rodas5p));
        eprintln!(
            "abs {abs}: {:.9} / {:.9} m at 1e-10, {:.9} / {:.9} m at 1e-6, steps {} / {}",
            a4.total_distance_m,
            a5.total_distance_m,
            b4.total_distance_m,
            b5.total_distance_m,
            b4.solver.steps,
            b5.solver.steps
        );
        let rel = |x: f64, y: f64| (x - y).abs() / y;
        assert!(rel(a5.total_distance_m, a4.total_distance_m) <= 1e-8);
        assert!(rel(b5.total_distance_m, a4.total_distance_m) <= 1e-5);
        assert!(rel(b4.total_distance_m, a4.total_distance_m) <= 1e-5);
        assert_ne!(b4.solver, b5.solver, "the method is the one asked for");
        // a bare tolerance is RODAS4
        assert_eq!(
            simulate_stop(&p, 80.0, abs, 1e-6).unwrap().solver,
            b4.solver
        );
    }
}
