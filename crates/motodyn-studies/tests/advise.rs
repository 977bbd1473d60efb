//! The advisor stopped from another thread (Python's Ctrl-C sets the flag).

use motodyn::simulate::RunOptions;
use motodyn_studies::advise::{advise_route_until, advise_until};
use std::sync::atomic::{AtomicBool, Ordering};

#[test]
fn the_advice_stopped_from_another_thread_gives_up_with_none() {
    let p = motodyn::presets::preset("naked-650", "dry").unwrap();
    // stopped before it starts: every surface gives up at its first look
    let stopped = AtomicBool::new(true);
    let advice = advise_until(&p, &RunOptions::default(), &[50.0], &stopped).unwrap();
    assert!(advice.is_none());
    // stopped 0.1 s into the advice along a route (81 points, about 3 s in release and
    // several times that in a debug build, whole): the points not begun are skipped
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/route-bends.csv"
    ))
    .unwrap();
    let mut sc = motodyn::scenario::parse("format = 2\npreset = \"naked-650\"", &[]).unwrap();
    sc.sections.route =
        Some(motodyn::scenario::sections::read_route(&text, true, &p.surface).unwrap());
    let route = sc.setup().route.unwrap();
    let stop = AtomicBool::new(false);
    let along = std::thread::scope(|s| {
        s.spawn(|| {
            std::thread::sleep(std::time::Duration::from_millis(100));
            stop.store(true, Ordering::SeqCst);
        });
        advise_route_until(
            &p,
            &route,
            &[50.0, 100.0, 150.0],
            25.0,
            2000.0,
            false,
            &RunOptions::default(),
            &stop,
        )
    });
    assert!(along.unwrap().is_none());
}
