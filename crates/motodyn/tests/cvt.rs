//! The belt CVT in the vehicle (docs/model.md §7 CVT): equivalence with a fixed gear, the
//! first-order ratio law against an independent integration, the belt loss in the ledger.

use motodyn::presets::preset;
use motodyn::simulate::{simulate, RunOptions, RunResult};
use motodyn::vehicle::{ModelParams, Vehicle};

fn run(p: &ModelParams, rtol: f64, duration_s: f64) -> RunResult {
    simulate(
        &Vehicle::new(p).unwrap(),
        &RunOptions {
            rtol,
            duration_s,
            ..Default::default()
        },
    )
    .unwrap()
}

#[test]
fn a_cvt_with_a_flat_map_is_the_fixed_gear() {
    // the study's ICEM with its series damper: a variator held at 2 (both map points 2, the
    // ratio state starts there and never moves) is the gear of ratio 2
    let p = preset("paper-icem", "dry").unwrap();
    let mut c = p.clone();
    c.cvt.ratio_map_rpm = vec![1000.0, 5000.0];
    c.cvt.ratio_map = vec![2.0, 2.0];
    let (a, b) = (run(&p, 1e-11, 20.0), run(&c, 1e-11, 20.0));
    let vmax = a.summary.max_speed_km_per_h / 3.6;
    let worst = a
        .samples
        .iter()
        .zip(&b.samples)
        .map(|(x, y)| (x.obs.vx_m_s - y.obs.vx_m_s).abs() / x.obs.vx_m_s.abs().max(1e-4 * vmax))
        .fold(0.0, f64::max);
    eprintln!("flat CVT against the gear: {worst:.1e}");
    assert!(worst <= 1e-8, "{worst}");
}

/// The study's ICEM with a CVT between the converter and the damper: 3.0 below 2500 rpm of
/// the engine to 1.0 above 4500 rpm.
fn cvt_bike(efficiency: f64) -> ModelParams {
    let mut p = preset("paper-icem", "dry").unwrap();
    p.cvt.ratio_map_rpm = vec![2500.0, 4500.0];
    p.cvt.ratio_map = vec![3.0, 1.0];
    p.cvt.time_constant_s = 0.3;
    p.cvt.efficiency = efficiency;
    p
}

#[test]
fn the_variator_ratio_follows_its_map_with_the_first_order_lag() {
    // integrate dr/dt = (r*(ωe) − r)/τ independently from the sampled engine speed (Heun on the
    // 0.01 s grid) and compare with the ratio the run reports
    let p = cvt_bike(1.0);
    let r = run(&p, 1e-9, 10.0);
    let target = |rpm: f64| (3.0 - 2.0 * (rpm - 2500.0) / 2000.0).clamp(1.0, 3.0);
    let mut ratio = 3.0;
    let mut worst: f64 = 0.0;
    for w in r.samples.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        let h = b.t - a.t;
        let rate = |rr: f64, s: &motodyn::simulate::Sample| {
            (target(s.obs.prime_speed * 60.0 / std::f64::consts::TAU) - rr) / 0.3
        };
        let k1 = rate(ratio, a);
        let k2 = rate(ratio + h * k1, b);
        ratio += 0.5 * h * (k1 + k2);
        worst = worst.max((ratio - b.obs.gear_ratio).abs());
    }
    let last = r.samples.last().unwrap().obs.gear_ratio;
    eprintln!(
        "variator ratio: worst {worst:.1e} against the independent integration, final {last:.4}"
    );
    assert!(worst < 2e-3, "{worst}");
    // it has shifted up through its range
    assert!(last < 1.3, "{last}");
}

#[test]
fn the_belt_loss_is_the_gear_entry_and_the_ledger_closes() {
    let r = run(&cvt_bike(0.9), 1e-8, 10.0);
    let e = &r.summary.energy;
    eprintln!(
        "CVT belt: gear {:.0} J of {:.0} J, residual {:.1e}",
        e.j(motodyn::vehicle::Entry::Gear),
        e.source_j,
        e.relative_residual
    );
    assert!(
        e.j(motodyn::vehicle::Entry::Gear) > 0.02 * e.source_j,
        "{e:?}"
    );
    assert!(e.relative_residual <= 1e-6, "{e:?}");
}
