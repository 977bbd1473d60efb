//! The advisor stopped from another thread (Python's Ctrl-C sets the flag), and the route
//! advice's stop speed checked speed by speed.

use motodyn::simulate::RunOptions;
use motodyn_studies::advise::{advise_route_until, advise_until, RouteQuestion};
use std::sync::atomic::{AtomicBool, Ordering};

/// The text of `scenarios/route-bends.csv`.
fn bends_csv() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/route-bends.csv"
    ))
    .unwrap()
}

/// The preset `preset` with the `--set` overrides `sets`, and the route file `csv` under it.
fn on_route(
    preset: &str,
    sets: &[&str],
    csv: &str,
) -> (motodyn::vehicle::ModelParams, motodyn::road::Route) {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let mut sc =
        motodyn::scenario::parse(&format!("format = 2\npreset = \"{preset}\""), &sets).unwrap();
    let p = sc.params.clone();
    sc.sections.route =
        Some(motodyn::scenario::sections::read_route(csv, true, &p.surface).unwrap());
    (p, sc.setup().route.unwrap())
}

/// `scenarios/route-bends.csv` under the naked-650.
fn bends_route() -> motodyn::road::Route {
    on_route("naked-650", &[], &bends_csv()).1
}

/// The route advice of `p` along `route` for `sight` every 10 m to `to_m`, without ABS.
fn advise_every_10_m(
    p: &motodyn::vehicle::ModelParams,
    route: &motodyn::road::Route,
    sight: &[f64],
    to_m: f64,
) -> motodyn_studies::advise::RouteAdvice {
    let question = RouteQuestion {
        sight_m: sight,
        step_m: 10.0,
        to_m,
        abs: false,
    };
    motodyn_studies::advise::advise_route(p, route, &question, &RunOptions::default()).unwrap()
}

#[test]
fn the_advice_stopped_from_another_thread_gives_up_with_none() {
    let p = motodyn::presets::preset("naked-650", "dry").unwrap();
    // stopped before it starts: every surface gives up at its first look
    let stopped = AtomicBool::new(true);
    let advice = advise_until(&p, &RunOptions::default(), &[50.0], &stopped).unwrap();
    assert!(advice.is_none());
    // stopped 0.1 s into the advice along a route (81 points, about 3 s in release and
    // several times that in a debug build, whole): the points not begun are skipped
    let route = bends_route();
    let stop = AtomicBool::new(false);
    let along = std::thread::scope(|s| {
        s.spawn(|| {
            std::thread::sleep(std::time::Duration::from_millis(100));
            stop.store(true, Ordering::SeqCst);
        });
        let question = RouteQuestion {
            sight_m: &[50.0, 100.0, 150.0],
            step_m: 25.0,
            to_m: 2000.0,
            abs: false,
        };
        advise_route_until(&p, &route, &question, &RunOptions::default(), &stop)
    });
    assert!(along.unwrap().is_none());
}

/// Each advised stop speed at the points of `advice` at `at_m` checked against the stops
/// themselves, simulated from every whole speed: each from 1 km/h to the advised one ends
/// within the sight distance, and the next one does not. Returns how many were checked.
fn check_lower_boundary(
    p: &motodyn::vehicle::ModelParams,
    route: &motodyn::road::Route,
    advice: &motodyn_studies::advise::RouteAdvice,
    sight: &[f64],
    at_m: &[f64],
) -> usize {
    let run = RunOptions::default();
    let veh = motodyn::stopping::stop_vehicle_on(p, false, Some(route.clone())).unwrap();
    let reaction = p.manoeuvre.reaction_time_s;
    let fits = |x: f64, d: f64, v: u32| {
        let room = d - v as f64 / 3.6 * reaction;
        room > 0.0 && {
            let r = motodyn::stopping::simulate_stop_from(
                &veh,
                v as f64,
                reaction,
                &run,
                room + 1.0,
                x,
            )
            .unwrap();
            r.stopped && r.total_distance_m <= d
        }
    };
    let mut checked = 0;
    for point in advice
        .points
        .iter()
        .filter(|q| at_m.contains(&q.distance_m))
    {
        for (&d, &v) in sight.iter().zip(&point.stop_km_per_h) {
            let v = v as u32;
            assert!(v >= 1, "{} m, sight {d} m", point.distance_m);
            if let Some(bad) = (1..=v).find(|&u| !fits(point.distance_m, d, u)) {
                panic!(
                    "{} m, sight {d} m: advised {v} km/h, but the stop from {bad} km/h does not fit",
                    point.distance_m
                );
            }
            assert!(
                !fits(point.distance_m, d, v + 1),
                "{} m, sight {d} m",
                point.distance_m
            );
            checked += 1;
        }
    }
    checked
}

#[test]
fn the_route_stop_speed_is_the_lower_boundary_of_the_speeds_that_stop() {
    // in and before the 80 m bend of route-bends.csv (300–420 m) the naked-650's stops from
    // middling speeds slide while faster ones brake past the bend: the advised stop speed is
    // the speed up to which every whole km/h stops within the sight distance (checked here one
    // by one), and the next one does not
    let p = motodyn::presets::preset("naked-650", "dry").unwrap();
    let route = bends_route();
    let sight = [50.0, 100.0, 150.0];
    let advice = advise_every_10_m(&p, &route, &sight, 450.0);
    let at = [280.0, 370.0, 380.0, 390.0, 400.0, 410.0];
    assert_eq!(check_lower_boundary(&p, &route, &advice, &sight, &at), 18);
    // bisection answered 79, 124 and 162 km/h at 400 m, above a band of speeds that slide
    let at_400 = advice
        .points
        .iter()
        .find(|q| q.distance_m == 400.0)
        .unwrap();
    assert!(
        at_400.stop_km_per_h.iter().all(|&v| v < 71.0),
        "{:?}",
        at_400.stop_km_per_h
    );
}

#[test]
fn a_band_of_speeds_that_slide_below_the_neighbours_answer_is_found() {
    // short bends; the e-scooter-31kw braking with a grip margin for the turn. Searched only
    // upwards from the neighbouring point's answer, the advice missed bands of speeds whose
    // stops slide: at 200 m (a 60 m bend from there) it advised 131 km/h for a 150 m sight
    // while every stop from 88 to 107 km/h slides, and at 380 m (a 50 m bend at 400 m) 71
    // km/h for 80 and 150 m while 59–67 km/h slide
    let text = "distance_m,surface,grade_percent,curve_radius_m\n\
                0,dry,0,\n100,dry,0,30\n125,dry,0,\n200,dry,0,60\n230,dry,0,\n\
                300,wet,0,25\n315,wet,0,\n400,dry,-6,50\n440,dry,0,\n";
    let (p, route) = on_route("e-scooter-31kw", &["manoeuvre.curve_grip_use=0.9"], text);
    let sight = [30.0, 80.0, 150.0];
    let advice = advise_every_10_m(&p, &route, &sight, 390.0);
    let at = [190.0, 200.0, 370.0, 380.0];
    assert_eq!(check_lower_boundary(&p, &route, &advice, &sight, &at), 12);
    // and on route-bends.csv, the naked-650 with the same margin: at 280 m, 20 m before the
    // bend, every stop from 52 to 64 km/h slides in it; the search alone advised 70, 90 and
    // 97 km/h there
    let (p, route) = on_route("naked-650", &["manoeuvre.curve_grip_use=0.9"], &bends_csv());
    let sight = [50.0, 100.0, 150.0];
    let advice = advise_every_10_m(&p, &route, &sight, 300.0);
    assert_eq!(
        check_lower_boundary(&p, &route, &advice, &sight, &[280.0]),
        3
    );
}
