//! Routes with curves and speed limits, the look-ahead rider, cornering (issue 15).

use super::cycle::electric_bike;
use motodyn::chassis::tire::TireLaw;
use motodyn::rider::{LookAheadParams, Rider, RoutePlan};
use motodyn::road::{Part, RoadCondition, Route, Surface};
use motodyn::simulate::{simulate, RunOptions, RunResult};
use motodyn::vehicle::{ModelParams, Setup, Vehicle};

fn road(name: &str) -> RoadCondition {
    RoadCondition::of(&Surface::named(name).unwrap())
}

/// `(start m, surface, curve radius m, speed limit km/h)` per segment.
pub fn route(parts: &[(f64, &str, f64, f64)]) -> Route {
    Route::from_parts(
        parts
            .iter()
            .enumerate()
            .map(|(i, &(s, surface, r, lim))| Part {
                start_m: if i == 0 { f64::NEG_INFINITY } else { s },
                grade_rad: 0.0,
                road: road(surface),
                curve_radius_m: r,
                speed_limit_m_s: lim / 3.6,
            })
            .collect(),
    )
    .unwrap()
}

/// The look-ahead rider on `route` for `duration` s.
pub fn ride_route(
    p: &ModelParams,
    route: Route,
    la: &LookAheadParams,
    duration: f64,
    rtol: f64,
) -> (Vehicle, RoutePlan, RunResult) {
    let plan = RoutePlan::new(
        &route,
        la,
        p.body.cg_to_front_axle_m,
        p.body.cg_to_rear_axle_m,
        p.body.gravity_m_s2,
        p.follower.grip_use,
        0.0,
    );
    let v = Vehicle::build(
        p,
        Setup {
            rider: Rider::look_ahead(&plan, p.follower.clone(), la.comfort_decel_m_per_s2),
            route: Some(route),
            abs: false,
            tire_law: TireLaw::Surface,
        },
    )
    .unwrap();
    let r = simulate(
        &v,
        &RunOptions {
            rtol,
            duration_s: duration,
            output_interval_s: 0.05,
            ..Default::default()
        },
    )
    .unwrap();
    (v, plan, r)
}

#[test]
fn the_rider_slows_for_a_curve_before_it_at_a_comfortable_deceleration() {
    let p = electric_bike();
    let la = LookAheadParams {
        cruise_speed_km_per_h: 80.0,
        ..Default::default()
    };
    // 400 m straight, then a 60 m radius bend on dry road
    let rt = route(&[
        (0.0, "dry", f64::INFINITY, f64::INFINITY),
        (400.0, "dry", 60.0, f64::INFINITY),
        (500.0, "dry", f64::INFINITY, f64::INFINITY),
    ]);
    let (_, plan, r) = ride_route(&p, rt, &la, 40.0, 1e-6);
    let cap = plan.stretches[1].speed_m_s;
    eprintln!("plan {:?}", plan.stretches);
    let front = p.body.cg_to_front_axle_m;
    let mut worst_decel: f64 = 0.0;
    let mut at_curve = None;
    for s in &r.samples {
        worst_decel = worst_decel.max(-s.obs.accel_m_s2);
        if at_curve.is_none() && s.obs.x_m + front >= 400.0 {
            at_curve = Some(s.obs.vx_m_s);
        }
    }
    if std::env::var("ROUTE_DEBUG").is_ok() {
        for s in r.samples.iter().step_by(10) {
            eprintln!(
                "t {:6.2} x {:7.1} v {:6.2} target {:6.2} a {:6.2} thr {:.2} bf {:.2} br {:.2}",
                s.t,
                s.obs.x_m,
                s.obs.vx_m_s * 3.6,
                plan.target.speed_at(s.obs.x_m) * 3.6,
                s.obs.accel_m_s2,
                s.obs.inputs.throttle,
                s.obs.inputs.brake_front,
                s.obs.inputs.brake_rear
            );
        }
    }
    let at_curve = at_curve.expect("the bike reaches the curve");
    eprintln!(
        "cap {:.2} km/h, at the curve {:.2} km/h, worst decel {worst_decel:.3} m/s², slide {:?}",
        cap * 3.6,
        at_curve * 3.6,
        r.summary.slide
    );
    assert!(r.summary.slide.is_none());
    assert!(
        at_curve <= cap + 0.3 / 3.6,
        "{} > {}",
        at_curve * 3.6,
        cap * 3.6
    );
    assert!(
        worst_decel <= la.comfort_decel_m_per_s2 * 1.001,
        "{worst_decel}"
    );
}

/// Whether the speed follower holding `v` m/s on a flat curve of radius `radius` slides
/// within 10 s (started cruising at `v`).
fn slides_at(p: &ModelParams, radius: f64, v: f64) -> bool {
    use motodyn::rider::SpeedTrace;
    use motodyn::simulate::drive;
    use motodyn::solver::SolverOptions;
    use motodyn::vehicle::event;
    let trace = SpeedTrace::from_csv(
        "hold",
        &format!("time_s,speed_km_per_h\n0,{0}\n10,{0}\n", v * 3.6),
    )
    .unwrap();
    let veh = Vehicle::build(
        p,
        Setup {
            rider: Rider::follow(trace, p.follower.clone()),
            route: Some(route(&[(0.0, "dry", radius, f64::INFINITY)])),
            abs: false,
            tire_law: TireLaw::Surface,
        },
    )
    .unwrap();
    let y0 = veh.cruise_state(v);
    let opts = SolverOptions {
        rtol: 1e-8,
        ..SolverOptions::default()
    };
    let end = drive(&veh, 0.0, &y0, 10.0, opts, |_, _| true).unwrap();
    end.ending_event == Some(event::SLIDE)
}

#[test]
fn the_highest_speed_held_on_a_flat_curve_without_a_slide_is_the_friction_limit() {
    // drag, rolling resistance and the water film off: the turn asks nothing of the tires but
    // the lateral force, which reaches the grip at v²/R = μ·g (zero-width tire)
    let mut p = electric_bike();
    p.body.drag_coefficient = 0.0;
    p.tire.rolling_resistance_coefficient = 0.0;
    let radius = 50.0;
    let mu = Surface::named("dry").unwrap().coefficients.peak().1;
    let oracle = (mu * p.body.gravity_m_s2 * radius).sqrt();
    // bisection over simulated runs from 5 to 40 m/s
    let (mut lo, mut hi) = (5.0, 40.0);
    assert!(!slides_at(&p, radius, lo) && slides_at(&p, radius, hi));
    for _ in 0..14 {
        let mid = 0.5 * (lo + hi);
        if slides_at(&p, radius, mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let err = (lo / oracle - 1.0).abs();
    eprintln!(
        "R = {radius} m, μ = {mu:.4}: highest speed held {:.3} km/h, √(μgR) = {:.3} km/h, {:.3} %",
        lo * 3.6,
        oracle * 3.6,
        100.0 * err
    );
    assert!(err < 0.005, "{err}");
}

#[test]
fn a_stop_that_runs_from_dry_onto_wet_is_between_the_dry_and_the_wet_stop() {
    use motodyn::stopping::{simulate_stop_from, stop_vehicle_on};
    let p = motodyn::presets::preset("paper-icem", "dry").unwrap();
    let stop = |rt: Route| {
        let veh = stop_vehicle_on(&p, false, Some(rt)).unwrap();
        simulate_stop_from(&veh, 80.0, 1.0, 1e-8, 2000.0, 0.0).unwrap()
    };
    let dry = stop(route(&[(0.0, "dry", f64::INFINITY, f64::INFINITY)]));
    let wet = stop(route(&[(0.0, "wet", f64::INFINITY, f64::INFINITY)]));
    // the wet stretch begins halfway through the dry stop's braking
    let change = dry.reaction_distance_m + 0.5 * dry.braking_distance_m;
    let mixed = stop(route(&[
        (0.0, "dry", f64::INFINITY, f64::INFINITY),
        (change, "wet", f64::INFINITY, f64::INFINITY),
    ]));
    eprintln!(
        "80 km/h: dry {:.2} m, dry then wet from {change:.1} m {:.2} m, wet {:.2} m",
        dry.total_distance_m, mixed.total_distance_m, wet.total_distance_m
    );
    assert!(dry.stopped && wet.stopped && mixed.stopped);
    assert!(dry.total_distance_m < mixed.total_distance_m);
    assert!(mixed.total_distance_m < wet.total_distance_m);
}

#[test]
fn a_stop_asked_for_its_distance_only_is_the_full_stop() {
    // the route advice's stops (no lock-up samples) against the full stop, on a bend where
    // middling speeds slide and on the straight, with and without ABS, seen before the bend
    // and in it: the same end and the same distance, bit for bit
    use motodyn::stopping::{simulate_stop_from, stop_distance_from, stop_vehicle_on};
    let mut p = motodyn::presets::preset("naked-650", "wet").unwrap();
    p.manoeuvre.curve_grip_use = 0.9;
    let bend = || {
        route(&[
            (0.0, "wet", f64::INFINITY, f64::INFINITY),
            (60.0, "wet", 80.0, f64::INFINITY),
        ])
    };
    let mut slid = 0;
    for abs in [false, true] {
        let veh = stop_vehicle_on(&p, abs, Some(bend())).unwrap();
        for seen_at in [0.0, 70.0] {
            for v in [20.0, 45.0, 60.0, 75.0, 110.0] {
                let full = simulate_stop_from(&veh, v, 1.0, 1e-6, 300.0, seen_at).unwrap();
                let distance = stop_distance_from(&veh, v, 1.0, 1e-6, 300.0, seen_at).unwrap();
                assert_eq!(
                    distance,
                    (full.stopped, full.total_distance_m),
                    "ABS {abs}, seen at {seen_at} m, {v} km/h"
                );
                slid += usize::from(!full.stopped);
            }
        }
    }
    // both outcomes among the cases
    assert!(slid > 0 && slid < 20, "{slid} of 20 did not stop");
}

#[test]
fn an_emergency_stop_in_a_curve_with_a_grip_margin_keeps_the_rear_within_it() {
    use motodyn::chassis::cornering::curve_brake_deceleration;
    use motodyn::stopping::{simulate_stop_from, stop_vehicle_on};
    let mut p = motodyn::presets::preset("naked-650", "dry").unwrap();
    let bend = || route(&[(0.0, "dry", 80.0, f64::INFINITY)]);
    let straight = || route(&[(0.0, "dry", f64::INFINITY, f64::INFINITY)]);
    let stop = |p: &ModelParams, rt: Route| {
        let veh = stop_vehicle_on(p, false, Some(rt)).unwrap();
        simulate_stop_from(&veh, 60.0, 0.0, 1e-8, 2000.0, 0.0).unwrap()
    };
    // full braking in the 80 m bend at 60 km/h: the load braking takes from the rear leaves
    // it less grip than its share of the turn's lateral force, and it slides
    assert!(!stop(&p, bend()).stopped);
    p.manoeuvre.curve_grip_use = 0.9;
    let eased = stop(&p, bend());
    let full_straight = stop(&p, straight());
    eprintln!(
        "60 km/h, 80 m bend, grip use 0.9: braking {:.2} m, peak {:.2} m/s² (straight: {:.2} m, {:.2} m/s²)",
        eased.braking_distance_m,
        eased.peak_deceleration_m_s2,
        full_straight.braking_distance_m,
        full_straight.peak_deceleration_m_s2
    );
    assert!(eased.stopped);
    // it brakes less hard than on a straight, so it stops later
    assert!(eased.braking_distance_m > full_straight.braking_distance_m);
    // on a straight the margin changes nothing
    p.manoeuvre.curve_grip_use = 0.0;
    assert_eq!(stop(&p, straight()), full_straight);
    // along the eased stop, at every step above 1 m/s: the rear's lateral force within 0.9 of
    // its grip and the deceleration within the law's limit (a bound with room for the brakes'
    // 0.03 s lag; measured: a use of at most 0.70 and a deceleration at least 0.78 m/s²
    // below the limit, as the wheels' inertia and the rear's longitudinal share, cut by the
    // friction ellipse, keep it from the force asked)
    p.manoeuvre.curve_grip_use = 0.9;
    let veh = stop_vehicle_on(&p, false, Some(bend())).unwrap();
    let mu = road("dry").mf.peak().1;
    let (mut worst_use, mut worst_excess) = (0.0f64, f64::NEG_INFINITY);
    let (mut eased_steps, mut worst_gap) = (0, 0.0f64);
    motodyn::simulate::drive(
        &veh,
        0.0,
        &veh.cruise_state(60.0 / 3.6),
        30.0,
        motodyn::solver::SolverOptions {
            rtol: 1e-8,
            ..Default::default()
        },
        |step, mode| {
            let o = veh.evaluate(step.t1(), step.end_state(), mode, None);
            let limit = curve_brake_deceleration(
                o.lateral_accel_m_s2,
                mu,
                0.9,
                p.body.gravity_m_s2,
                p.body.cg_to_front_axle_m,
                p.body.cg_height_m,
            );
            if o.vx_m_s > 1.0 {
                worst_use = worst_use.max(o.lateral_use_rear);
                worst_excess = worst_excess.max(-o.accel_m_s2 - limit);
            }
            // the law itself: the brake force the eased levels ask is at most the tires'
            // bound m·ax_max less the rolling resistance (which the tires carry; the drag and
            // the grade they do not), and equal to it wherever the levels are eased
            let w = p.body.wheels_per_axle as f64;
            let asked = w
                * (o.inputs.brake_front * p.brakes.front_max_torque_n_m
                    + o.inputs.brake_rear * p.brakes.rear_max_torque_n_m)
                / p.tire.rolling_radius_m;
            let bound = limit * p.body.mass_kg
                - p.tire.rolling_resistance_coefficient * p.body.mass_kg * p.body.gravity_m_s2;
            if o.vx_m_s > 1.0 {
                assert!(
                    asked <= bound * (1.0 + 1e-9),
                    "{asked} > {bound} N at {}",
                    step.t1()
                );
                // past the lever's ramp a level below the manoeuvre's is an eased one
                let ramped = step.t1() > p.manoeuvre.lever_ramp_s;
                if ramped && o.inputs.brake_front < p.manoeuvre.brake_level * (1.0 - 1e-9) {
                    eased_steps += 1;
                    worst_gap = worst_gap.max((asked / bound - 1.0).abs());
                }
            }
            true
        },
    )
    .unwrap();
    eprintln!("rear lateral use at most {worst_use:.4}, deceleration beyond the limit at most {worst_excess:.4} m/s²");
    eprintln!("{eased_steps} eased steps, the force asked within {worst_gap:.2e} of the bound");
    assert!(eased_steps > 10, "{eased_steps}");
    assert!(worst_gap < 1e-9, "{worst_gap}");
    assert!(worst_use <= 0.91, "{worst_use}");
    assert!(worst_excess <= 0.1, "{worst_excess}");
}

#[test]
fn the_emergency_stop_and_the_surprised_rider_brake_as_the_manoeuvre_says() {
    // both stops take the manoeuvre whole: its level, its lever ramp and its grip margin in
    // curves (the look-ahead plan's stops are the first; the surprise stop it rides, the
    // second)
    let m = motodyn::chassis::brakes::ManoeuvreParams {
        brake_level: 0.8,
        lever_ramp_s: 0.3,
        curve_grip_use: 0.9,
        ..Default::default()
    };
    let stop = Rider::emergency_stop(&m, 0.05);
    let surprise = motodyn::rider::Surprise {
        obstacle_m: 300.0,
        seen_at_m: 200.0,
        reaction_s: 1.0,
    };
    let surprised = Rider::full_throttle(1.0).surprised(surprise, &m, 0.05);
    for r in [&stop, &surprised] {
        let brake = r.phases().last().unwrap();
        assert_eq!(
            (brake.brake_front, brake.brake_rear, brake.brake_ramp_s),
            (0.8, 0.8, 0.3)
        );
        assert_eq!((r.curve_grip_use, r.stop_below_m_s), (0.9, Some(0.05)));
    }
}

#[test]
fn a_stop_that_enters_a_curve_past_the_rears_grip_is_a_slide() {
    use motodyn::stopping::{simulate_stop_from, stop_vehicle_on};
    // the first bend of scenarios/route-bends.csv: an 80 m curve from 300 to 420 m
    let bend_ahead = route(&[
        (0.0, "dry", f64::INFINITY, f64::INFINITY),
        (300.0, "dry", 80.0, f64::INFINITY),
        (420.0, "dry", f64::INFINITY, f64::INFINITY),
    ]);
    let p = motodyn::presets::preset("naked-650", "dry").unwrap();
    let veh = stop_vehicle_on(&p, false, Some(bend_ahead)).unwrap();
    // seen at 200 m from 130 km/h, the full stop enters the bend slowly enough for the rear
    // to hold (38 km/h, a lateral use of 0.79 there, measured) and stops
    let slow = simulate_stop_from(&veh, 130.0, 1.0, 1e-6, 2000.0, 200.0).unwrap();
    assert!(slow.stopped, "{slow:?}");
    // from 155 km/h it enters the bend at about 27 m/s braking fully: the turn asks
    // 27²/80 = 9.1 m/s² of lateral acceleration, and the rear, unloaded by the braking, has
    // far less grip than its share (its lateral use is 1.9 there). Its slide event was
    // already past zero where the curve began and never crossed it: the stop counted as
    // stopping 148.8 m on, in the bend
    let fast = simulate_stop_from(&veh, 155.0, 1.0, 1e-6, 2000.0, 200.0).unwrap();
    assert!(!fast.stopped, "{fast:?}");
}

#[test]
fn a_hill_from_50_m_slows_the_full_throttle_run_by_its_potential_energy() {
    use motodyn::vehicle::Entry;
    let p = motodyn::presets::preset("paper-icem", "dry").unwrap();
    let run = |rt: Option<Route>| {
        let v = Vehicle::build(
            &p,
            Setup {
                rider: Rider::full_throttle(p.throttle),
                route: rt,
                abs: false,
                tire_law: TireLaw::Surface,
            },
        )
        .unwrap();
        simulate(
            &v,
            &RunOptions {
                rtol: 1e-10,
                ..Default::default()
            },
        )
        .unwrap()
    };
    let flat = run(None);
    let beta = 0.08f64.atan();
    let hill = run(Some(
        Route::new(vec![
            (f64::NEG_INFINITY, 0.0, road("dry")),
            (50.0, beta, road("dry")),
        ])
        .unwrap(),
    ));
    let last = hill.samples.last().unwrap();
    // the grade acts on the centre of gravity from 50 m: m·g·Δh with Δh = (x − 50)·sin β
    let dh = (last.obs.x_m - 50.0) * beta.sin();
    let oracle = p.body.mass_kg * p.body.gravity_m_s2 * dh;
    let booked = hill.summary.energy.j(Entry::Grade);
    eprintln!(
        "+8 % from 50 m: {:.2} km/h at 20 s (flat {:.2}), grade {booked:.1} J vs m·g·Δh {oracle:.1} J",
        hill.summary.final_speed_km_per_h, flat.summary.final_speed_km_per_h
    );
    assert!(hill.summary.final_speed_km_per_h < flat.summary.final_speed_km_per_h - 0.5);
    assert!((booked / oracle - 1.0).abs() < 1e-6, "{booked} vs {oracle}");
}

#[test]
fn a_csv_route_is_the_toml_route_and_its_problems_name_the_cell() {
    use motodyn::scenario::sections::read_route;
    let dry = Surface::named("dry").unwrap();
    let csv = "distance_m,surface,elevation_m,curve_radius_m,speed_limit_km_per_h\n\
               0,dry,100,,\n200,wet,104,60,\n300,dry,104,,50\n";
    let toml = "[[route.segment]]\nstart_m = 0.0\nsurface = \"dry\"\ngrade_percent = 2.0\n\
                [[route.segment]]\nstart_m = 200.0\nsurface = \"wet\"\ncurve_radius_m = 60.0\n\
                [[route.segment]]\nstart_m = 300.0\nsurface = \"dry\"\nspeed_limit_km_per_h = 50.0\n";
    let a = read_route(csv, true, &dry).unwrap();
    let b = read_route(toml, false, &dry).unwrap();
    assert_eq!(a, b);
    // the elevation 100 → 104 m over 200 m is a 2 % grade, then level
    assert_eq!(a.segment[0].grade_percent, 2.0);
    assert_eq!(a.segment[1].grade_percent, 0.0);
    // each problem as the command line prints it: FILE:LINE:COLUMN, the column's name, the
    // cell, what is accepted (the column counted by hand in each text)
    let bad = |text: &str, csv: bool| {
        read_route(text, csv, &dry)
            .unwrap_err()
            .located("r", |_| String::new())
    };
    for (text, message) in [
        (
            "distance_m,surface,radius\n0,dry,5\n",
            "r:1:20: radius = an unknown column: expected columns among distance_m, surface, \
             grade_percent, elevation_m, friction_scale, curve_radius_m, speed_limit_km_per_h",
        ),
        (
            "distance_m,surface,curve_radius_m\n0,dry,5\n10, dry, 0.5\n",
            "r:3:9: curve_radius_m = 0.5: expected a number in [1, 1e6]",
        ),
        (
            "distance_m,surface\n0,dry\n10,gravel\n",
            "r:3:4: surface = \"gravel\": expected one of dry, wet, snow, ice",
        ),
        (
            "distance_m,surface\n0,dry\n\n10,wte\n",
            "r:4:4: surface = \"wte\": expected one of dry, wet, snow, ice",
        ),
        (
            "distance_m,surface,grade_percent\n0,dry,x\n",
            "r:2:7: grade_percent = x: expected a number",
        ),
        (
            "distance_m,surface\n0,dry\n0,wet\n",
            "r:3:1: distance_m = 0: expected a finite distance > 0 m (the previous row's)",
        ),
        (
            "distance_m,surface\n0,dry\n50,wet,3\n",
            "r:3:1: row = 3 cells: expected 2 cells, one per column of the header",
        ),
        (
            "distance_m,surface,elevation_m\n0,dry,0\n100,dry,\n",
            "r:3:9: elevation_m = empty: expected a value in every row",
        ),
        (
            "distance_m,surface,elevation_m\n0,dry,0\n100,dry,150\n",
            "r:2:7: grade_percent (to the next row, from elevation_m) = 150: expected a number \
             in [-100, 100]",
        ),
        (
            "distance_m,surfac\n0,dry\n",
            "r:1:12: surfac = an unknown column: expected columns among distance_m, surface, \
             grade_percent, elevation_m, friction_scale, curve_radius_m, speed_limit_km_per_h",
        ),
        (
            "\"distance_m\",friction_scale\n0,1\n",
            "r:1:1: columns = distance_m, friction_scale: expected the columns distance_m and \
             surface (and optionally grade_percent or elevation_m, friction_scale, \
             curve_radius_m, speed_limit_km_per_h)",
        ),
        // a TOML route's problems at their keys' lines
        (
            "[[route.segment]]\nstart_m = 0.0\nsurface = \"dry\"\n\
             [[route.segment]]\nstart_m = 10.0\nsurface = \"lava\"\n",
            "r:6:1: route.segment[1].surface = \"lava\": expected one of dry, wet, snow, ice, or \
             a table with name, b, c, d, e",
        ),
        (
            "[[route.segment]]\nstart_m = 0.0\nsurface = \"dry\"\n[body]\nmass_kg = 3.0\n",
            "r:4:2: body = present: expected a route file to hold only [[route.segment]] tables",
        ),
    ] {
        let csv = !text.starts_with('[');
        assert_eq!(bad(text, csv), message, "{text}");
    }
}

#[test]
fn the_rider_who_keeps_to_his_sight_distance_stops_before_an_obstacle() {
    use motodyn::rider::look_ahead::rider_for;
    let mut p = crate::common::scenario_params("electric-35kw");
    // dry to 300 m, wet after: the obstacle at 500 m is on the wet road
    let rt = route(&[
        (0.0, "dry", f64::INFINITY, f64::INFINITY),
        (300.0, "wet", f64::INFINITY, f64::INFINITY),
    ]);
    for sight in [40.0, 80.0] {
        p.look_ahead.sight_distance_m = sight;
        p.look_ahead.obstacle_at_m = 500.0;
        let (plan, rider) = rider_for(&rt, &p, None, 1e-6);
        let v = Vehicle::build(
            &p,
            Setup {
                rider,
                route: Some(rt.clone()),
                abs: false,
                tire_law: TireLaw::Surface,
            },
        )
        .unwrap();
        let r = simulate(
            &v,
            &RunOptions {
                rtol: 1e-7,
                duration_s: 200.0,
                output_interval_s: 0.01,
                ..Default::default()
            },
        )
        .unwrap();
        let seen = 500.0 - sight;
        let at_seen = r.samples.iter().find(|s| s.obs.x_m >= seen).unwrap();
        let onset = r
            .samples
            .iter()
            .find(|s| s.obs.inputs.brake_front > 0.0 && s.obs.x_m > seen)
            .unwrap();
        let stop_x = r.summary.distance_m;
        eprintln!(
            "sight {sight} m: planned {:.1} km/h on the wet, {:.1} km/h when seen, braking from {:.1} m ({:.2} s later), stopped at {stop_x:.2} m",
            plan.stretches[1].speed_m_s * 3.6,
            at_seen.obs.vx_m_s * 3.6,
            onset.obs.x_m,
            onset.t - at_seen.t
        );
        // the run ended at the stop, before the obstacle, after the reaction time
        assert!(r.summary.simulated_s < 200.0 && r.summary.final_speed_km_per_h < 0.2);
        assert!(stop_x < 500.0, "stopped at {stop_x} m");
        assert!((onset.t - at_seen.t - p.look_ahead.reaction_time_s).abs() < 0.02);
        // he saw it riding at the planned speed
        assert!((at_seen.obs.vx_m_s / plan.stretches[1].speed_m_s - 1.0).abs() < 0.01);
    }
}

/// The look-ahead rider's sight-distance speeds come from simulated stops integrated at the
/// run's accuracy (`run.rtol`, `run.method`). Oracle: convergence — each stretch's speed is a
/// whole km/h read off stops that RODAS4 and Rodas5P, sharing no stage, compute to about 1e-6,
/// so both methods give the same plan, at rtol 1e-6 and 1e-8.
#[test]
fn the_look_ahead_plan_is_the_same_with_either_method_at_the_runs_accuracy() {
    use motodyn::rider::look_ahead::rider_for;
    use motodyn::simulate::RunOptions;
    use motodyn::solver::Method;
    let p = crate::common::scenario_params("electric-35kw");
    let rt = route(&[
        (0.0, "dry", f64::INFINITY, f64::INFINITY),
        (300.0, "wet", f64::INFINITY, f64::INFINITY),
        (600.0, "snow", f64::INFINITY, f64::INFINITY),
    ]);
    let speeds = |rtol: f64, method: Method| -> Vec<f64> {
        let run = RunOptions {
            rtol,
            method,
            ..Default::default()
        };
        let (plan, _) = rider_for(&rt, &p, None, &run);
        plan.stretches.iter().map(|s| s.speed_m_s * 3.6).collect()
    };
    let reference = speeds(1e-6, Method::Rodas4);
    eprintln!("planned speeds {reference:?} km/h");
    assert_eq!(reference.len(), 3);
    // the wetter the road, the slower the plan: the sight distance binds there
    assert!(
        reference[0] > reference[1] && reference[1] > reference[2],
        "{reference:?}"
    );
    for (rtol, method) in [
        (1e-6, Method::Rodas5p),
        (1e-8, Method::Rodas4),
        (1e-8, Method::Rodas5p),
    ] {
        assert_eq!(speeds(rtol, method), reference, "rtol {rtol:e}, {method:?}");
    }
}

#[test]
fn the_rider_slows_before_an_icy_stretch_at_a_comfortable_deceleration() {
    use motodyn::rider::look_ahead::{rider_for, Limit};
    // dry to 300 m, ice from there: the sight distance (100 m by default) sets a lower speed
    // on the ice, which he reaches before it begins, braking no harder than comfortable
    let p = crate::common::scenario_params("electric-35kw");
    let rt = route(&[
        (0.0, "dry", f64::INFINITY, f64::INFINITY),
        (300.0, "ice", f64::INFINITY, f64::INFINITY),
    ]);
    let (plan, rider) = rider_for(&rt, &p, Some(450.0), 1e-6);
    // far from the ice he cruises; on it the sight distance sets his speed
    // (from rest he reaches his cruise at 2 m/s² after 156 m)
    assert_eq!(plan.target.speed_at(170.0), 90.0 / 3.6);
    assert_eq!(plan.stretches[1].limit, Limit::Sight);
    let ice = plan.stretches[1].speed_m_s;
    let v = Vehicle::build(
        &p,
        Setup {
            rider,
            route: Some(rt),
            abs: false,
            tire_law: TireLaw::Surface,
        },
    )
    .unwrap();
    let r = simulate(
        &v,
        &RunOptions {
            rtol: 1e-6,
            duration_s: 120.0,
            output_interval_s: 0.02,
            ..Default::default()
        },
    )
    .unwrap();
    let front = p.body.cg_to_front_axle_m;
    let at_ice = r
        .samples
        .iter()
        .find(|s| s.obs.x_m + front >= 300.0)
        .unwrap();
    let worst = r
        .samples
        .iter()
        .map(|s| -s.obs.accel_m_s2)
        .fold(0.0, f64::max);
    eprintln!(
        "ice speed {:.1} km/h, at the ice {:.2} km/h, worst decel {worst:.3} m/s², ended at {:.1} m",
        ice * 3.6,
        at_ice.obs.vx_m_s * 3.6,
        r.summary.distance_m
    );
    assert!(at_ice.obs.vx_m_s <= ice + 0.3 / 3.6);
    assert!(worst <= p.look_ahead.comfort_decel_m_per_s2 * 1.001);
    assert!(
        (r.summary.distance_m - 450.0).abs() < 1e-6,
        "the ride ends at --to"
    );
}

#[test]
fn a_route_conflicts_with_a_surface_or_a_grade_among_the_overrides() {
    use motodyn::scenario::sections::route_conflict;
    let o = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    assert_eq!(
        route_conflict(&o(&["body.mass_kg=200", "surface=\"wet\""])),
        Some("surface")
    );
    assert_eq!(
        route_conflict(&o(&["body.grade_deg=2"])),
        Some("body.grade_deg")
    );
    // a key that only begins like one is none of them
    assert_eq!(
        route_conflict(&o(&["surfaces=1", "body.grade_degree=1", "run.rtol=1e-6"])),
        None
    );
}

#[test]
fn the_first_curve_from_a_point_is_the_point_itself_in_a_bend_or_the_next_bends_start() {
    // straight to 100 m, a bend 100–150 m, straight, a bend from 300 m to the end
    let inf = f64::INFINITY;
    let r = route(&[
        (0.0, "dry", inf, inf),
        (100.0, "dry", 40.0, inf),
        (150.0, "wet", inf, inf),
        (300.0, "dry", 80.0, inf),
    ]);
    assert_eq!(r.first_curve_from(-20.0), Some(100.0));
    assert_eq!(r.first_curve_from(99.9), Some(100.0));
    assert_eq!(r.first_curve_from(100.0), Some(100.0));
    assert_eq!(r.first_curve_from(120.0), Some(120.0));
    assert_eq!(r.first_curve_from(150.0), Some(300.0));
    assert_eq!(r.first_curve_from(1e6), Some(1e6));
    let straight = route(&[(0.0, "dry", inf, inf), (50.0, "wet", inf, inf)]);
    assert_eq!(straight.first_curve_from(0.0), None);
    assert_eq!(straight.first_curve_from(60.0), None);
}

/// The look-ahead rider reads his sight-distance speeds in runs on several threads, each run's
/// search starting from 1 km/h; the plan is the one read in a single run along the route, each
/// search starting at the previous reading's answer (oracle: that sequential reading, done
/// here with the same stops). Route: route-bends' first bend, then wet.
#[test]
fn the_look_ahead_plan_read_on_threads_is_the_plan_read_in_one_run() {
    use motodyn::rider::look_ahead::rider_for;
    use motodyn::rider::RoutePlan;
    let p = crate::common::scenario_params("electric-35kw");
    let inf = f64::INFINITY;
    let rt = route(&[
        (0.0, "dry", inf, inf),
        (300.0, "dry", 80.0, inf),
        (420.0, "dry", inf, inf),
        (600.0, "wet", inf, inf),
    ]);
    let (plan, _) = rider_for(&rt, &p, None, 1e-6);
    let veh = motodyn::stopping::stop_vehicle_on(&p, false, Some(rt.clone())).unwrap();
    let la = &p.look_ahead;
    let one_run = |xs: &[f64], speeds: &mut [f64]| {
        let mut guess = Some(1);
        for (&x, v) in xs.iter().zip(speeds) {
            let k = motodyn::stopping::safe_speed_near(
                &veh,
                x,
                la.sight_distance_m,
                la.reaction_time_s,
                1e-6,
                guess,
            )
            .unwrap();
            guess = Some(k);
            *v = k as f64 / 3.6;
        }
    };
    let sequential = RoutePlan::with_sight_speeds(
        &rt,
        la,
        (p.body.cg_to_front_axle_m, p.body.cg_to_rear_axle_m),
        p.body.gravity_m_s2,
        0.0,
        &one_run,
    );
    assert_eq!(plan, sequential);
    // (more than one run where the machine has more than one thread; the bend is slower)
    assert!(plan.stretches[1].speed_m_s < plan.stretches[0].speed_m_s);
}
