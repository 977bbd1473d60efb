//! The golden traces of `tests/golden/` (written by `crates/motodyn-studies/examples/golden.rs` from main before the
//! vehicle-assembly refactor, commit 75ed067) bind every later change (issue 10):
//! - rtol 1e-11 runs: speed within 1e-8 relative at every output step;
//! - default-tolerance runs: within the documented accuracy, 1e-6 relative to the rtol-1e-11
//!   golden (floor: 1 % of the top speed, as in `docs/performance.md`);
//!
//! The scooter-125 advisor's stops (within 0.1 %) are checked where the advisor lives:
//! `crates/motodyn-studies/tests/golden_stops.rs`.

use motodyn::presets::preset;
use motodyn::simulate::{simulate, RunOptions};
use motodyn::vehicle::Vehicle;

const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/golden");

fn read(name: &str) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(format!("{DIR}/{name}"))
        .unwrap_or_else(|e| panic!("golden {name}: {e}"));
    text.lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

fn speeds(name: &str) -> Vec<(f64, f64)> {
    read(name)
        .iter()
        .map(|r| (r[0].parse().unwrap(), r[1].parse().unwrap()))
        .collect()
}

/// Worst |v − v_golden| / max(|v_golden|, floor·v_max) over the output steps.
fn worst(run: &[(f64, f64)], golden: &[(f64, f64)], floor: f64) -> f64 {
    assert_eq!(run.len(), golden.len(), "row count");
    let vmax = golden.iter().map(|g| g.1.abs()).fold(0.0, f64::max);
    let mut w: f64 = 0.0;
    for (a, b) in run.iter().zip(golden) {
        assert!(
            (a.0 - b.0).abs() <= 1e-12 * b.0.max(1.0),
            "time {} vs {}",
            a.0,
            b.0
        );
        w = w.max((a.1 - b.1).abs() / b.1.abs().max(floor * vmax).max(1e-300));
    }
    w
}

fn trace(name: &str, surface: &str, rtol: f64) -> Vec<(f64, f64)> {
    let v = Vehicle::new(&preset(name, surface).unwrap()).unwrap();
    let r = simulate(
        &v,
        &RunOptions {
            rtol,
            ..Default::default()
        },
    )
    .unwrap();
    r.samples.iter().map(|s| (s.t, s.obs.vx_m_s)).collect()
}

#[test]
fn paper_runs_match_their_goldens() {
    let mut report = Vec::new();
    for name in ["paper-icem", "paper-em"] {
        for surface in ["dry", "wet", "snow", "ice"] {
            let tight = speeds(&format!("{name}-{surface}-rtol1e-11.csv"));
            // every step, relative to the speed with a floor of 1e-4 of the top speed (a few
            // mm/s): below it the difference is under the solver's absolute tolerance
            // (rtol·1 m/s) and a relative error measures rounding (docs/decisions.md)
            let w11 = worst(&trace(name, surface, 1e-11), &tight, 1e-4);
            let default = speeds(&format!("{name}-{surface}-default.csv"));
            let run6 = trace(name, surface, 1e-6);
            // the default-tolerance run may move only within the documented accuracy: its
            // error against the tight golden (1 % floor, docs/performance.md) is at most
            // 1e-6, or what main had before the refactor where main already missed 1e-6
            // (ICEM wet 1.5e-6, EM ice 2.5e-6: docs/decisions.md), with 10 % for a different
            // step sequence
            let before = 1.1 * worst(&default, &tight, 0.01);
            let acc = worst(&run6, &tight, 0.01);
            let moved = worst(&run6, &default, 0.01);
            report.push(format!(
                "{name} {surface}: rtol 1e-11 vs golden {w11:.1e}; default vs tight {acc:.1e} (main before: {before:.1e}), moved {moved:.1e}"
            ));
            assert!(
                w11 <= 1e-8,
                "{name} {surface}: rtol 1e-11 off its golden by {w11:e}"
            );
            assert!(
                acc <= before.max(1e-6),
                "{name} {surface}: default tolerance error {acc:e} > {:e}",
                before.max(1e-6)
            );
        }
    }
    eprintln!("{}", report.join("\n"));
}
