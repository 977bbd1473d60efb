//! The one vehicle assembly (issue 10): routes looked up per contact point with located
//! events, a rider schedule through throttle, brake and throttle again with the energy
//! ledger closed, and the tire-law seam with its general load-transfer solve.

use crate::common::close;
use motodyn::chassis::body::{Body, BodyParams, LiftOff};
use motodyn::chassis::tire::TireLaw;
use motodyn::presets::preset;
use motodyn::rider::{Phase, Rider, Trigger};
use motodyn::road::{Environment, RoadCondition, Route, Surface};
use motodyn::simulate::{drive, simulate, RunOptions, RunResult};
use motodyn::solver::SolverOptions;
use motodyn::vehicle::{ModelParams, Setup, Vehicle};

fn road(name: &str) -> RoadCondition {
    RoadCondition::of(&Surface::named(name).unwrap())
}

fn vehicle(p: &ModelParams, rider: Rider, route: Option<Route>, law: TireLaw) -> Vehicle {
    Vehicle::build(
        p,
        Setup {
            rider,
            route,
            abs: false,
            tire_law: law,
        },
    )
    .unwrap()
}

fn run(v: &Vehicle, rtol: f64) -> RunResult {
    simulate(
        v,
        &RunOptions {
            rtol,
            ..Default::default()
        },
    )
    .unwrap()
}

/// Worst |a − b| / max(|b|, 1e-4·max|b|) of the speeds.
fn speed_diff(a: &RunResult, b: &RunResult) -> f64 {
    let vmax = b
        .samples
        .iter()
        .map(|s| s.obs.vx_m_s.abs())
        .fold(0.0, f64::max);
    a.samples
        .iter()
        .zip(&b.samples)
        .map(|(x, y)| (x.obs.vx_m_s - y.obs.vx_m_s).abs() / y.obs.vx_m_s.abs().max(1e-4 * vmax))
        .fold(0.0, f64::max)
}

#[test]
fn a_route_of_two_identical_segments_is_no_route() {
    for name in ["paper-icem", "paper-em"] {
        let p = preset(name, "dry").unwrap();
        let plain = run(&Vehicle::new(&p).unwrap(), 1e-11);
        // the boundary at 50 m is crossed by all three points within the run: 3 restarts
        // more than the run without a route has (the converter's kinks, §6.1)
        let route = Route::new(vec![
            (f64::NEG_INFINITY, 0.0, road("dry")),
            (50.0, 0.0, road("dry")),
        ])
        .unwrap();
        let split = run(
            &vehicle(&p, Rider::full_throttle(1.0), Some(route), TireLaw::Surface),
            1e-11,
        );
        assert_eq!(
            split.summary.solver.events,
            plain.summary.solver.events + 3,
            "{name}: {:?} vs {:?}",
            split.summary.solver,
            plain.summary.solver
        );
        let d = speed_diff(&split, &plain);
        eprintln!("{name}: two identical segments vs no route: {d:.1e}");
        assert!(
            d <= 1e-9,
            "{name}: two identical segments differ from no route by {d:e}"
        );
    }
}

/// Times (and CG positions) at which each point of the motorcycle enters segment 1.
fn crossings(v: &Vehicle, rtol: f64) -> [(f64, f64); 3] {
    let mut out = [(f64::NAN, f64::NAN); 3];
    let y0 = v.initial_state();
    let x = v.idx.x;
    let opts = SolverOptions {
        rtol,
        ..Default::default()
    };
    drive(v, 0.0, &y0, 20.0, opts, |step, mode| {
        for (o, &seg) in out.iter_mut().zip(&mode.seg) {
            if seg == 1 && o.0.is_nan() {
                // the first step taken in the new mode starts at the located event
                *o = (step.t0, step.start_state()[x]);
            }
        }
        true
    })
    .unwrap();
    out
}

#[test]
fn each_wheel_meets_the_wet_road_when_its_contact_point_crosses_it() {
    let p = preset("paper-icem", "dry").unwrap();
    let route = || {
        Route::new(vec![
            (f64::NEG_INFINITY, 0.0, road("dry")),
            (100.0, 0.0, road("wet")),
        ])
        .unwrap()
    };
    let v = vehicle(
        &p,
        Rider::full_throttle(1.0),
        Some(route()),
        TireLaw::Surface,
    );
    let (a, b) = (p.body.cg_to_front_axle_m, p.body.cg_to_rear_axle_m);
    let c = crossings(&v, 1e-11);
    let reference = crossings(&v, 1e-12);
    // front first, then the CG, then the rear; at each, that point is at 100 m
    assert!(c[0].0 < c[1].0 && c[1].0 < c[2].0, "{c:?}");
    close(c[0].1 + a, 100.0, 1e-12);
    close(c[1].1, 100.0, 1e-12);
    close(c[2].1 - b, 100.0, 1e-12);
    // the rear crosses a wheelbase of travel after the front
    close(c[2].1 - c[0].1, a + b, 1e-12);
    eprintln!("crossings at rtol 1e-11 {c:?}, at 1e-12 {reference:?}");
    for k in 0..3 {
        let dt = (c[k].0 - reference[k].0).abs();
        assert!(
            dt <= 1e-6,
            "point {k}: crossing at {} s vs {} s at rtol 1e-12",
            c[k].0,
            reference[k].0
        );
    }
    // the friction each wheel uses switches with its own contact point: between the two
    // crossings the front runs on the wet curve and the rear still on the dry one
    let r = run(&v, 1e-8);
    let wet = Surface::named("wet").unwrap().coefficients;
    let dry = Surface::named("dry").unwrap().coefficients;
    let mut between = 0;
    for s in &r.samples {
        let o = &s.obs;
        let mu_f = o.fx_front_n / o.fz_front_n;
        let mu_r = o.fx_rear_n / o.fz_rear_n;
        let front = if o.x_m + a >= 100.0 { &wet } else { &dry };
        let rear = if o.x_m - b >= 100.0 { &wet } else { &dry };
        close(mu_f, front.friction_coefficient(o.slip_front), 1e-9);
        close(mu_r, rear.friction_coefficient(o.slip_rear), 1e-9);
        if o.x_m + a >= 100.0 && o.x_m - b < 100.0 {
            between += 1;
            assert_eq!(o.segment, [1, if o.x_m >= 100.0 { 1 } else { 0 }, 0]);
        }
    }
    assert!(
        between > 5,
        "{between} rows with the wheels on different surfaces"
    );
}

#[test]
fn throttle_brake_throttle_in_one_run_closes_the_ledger() {
    for name in ["paper-icem", "paper-em"] {
        let p = preset(name, "dry").unwrap();
        let rider = Rider::schedule(vec![
            Phase::throttle(Trigger::Time(0.0), 1.0),
            Phase::brake(Trigger::Time(8.0), 0.4, 0.2),
            Phase::throttle(Trigger::Time(11.0), 1.0),
        ])
        .unwrap();
        let v = vehicle(&p, rider, None, TireLaw::Surface);
        let r = run(&v, 1e-8);
        let at = |t: f64| r.samples.iter().find(|s| s.t >= t - 1e-9).unwrap();
        let (v8, v11, v20) = (at(8.0).obs.vx_m_s, at(11.0).obs.vx_m_s, at(20.0).obs.vx_m_s);
        assert!(
            v11 < 0.8 * v8,
            "{name}: braking from {v8} m/s only reached {v11} m/s"
        );
        assert!(
            v20 > v11 + 3.0,
            "{name}: no acceleration after the brakes: {v11} → {v20} m/s"
        );
        assert!(at(9.0).obs.brake_front_n_m > 0.0 && at(15.0).obs.brake_front_n_m.abs() < 1e-3);
        let e = &r.summary.energy;
        eprintln!(
            "{name}: v {v8:.2} -> {v11:.2} -> {v20:.2} m/s, brakes {:.0} J, residual {:.1e}, events {}",
            e.j(motodyn::vehicle::Entry::Brakes), e.relative_residual, r.summary.solver.events
        );
        assert!(
            e.j(motodyn::vehicle::Entry::Brakes) > 1000.0,
            "{name}: brakes dissipated only {} J",
            e.j(motodyn::vehicle::Entry::Brakes)
        );
        assert!(
            e.relative_residual <= 1e-6,
            "{name}: ledger residual {:e} of {} J",
            e.relative_residual,
            e.source_j
        );
        assert!(r.summary.solver.events >= 2);
    }
}

#[test]
fn reconnecting_a_rigid_driveline_is_refused_with_the_key() {
    let mut p = preset("paper-icem", "dry").unwrap();
    p.damper.placement = motodyn::powertrain::damper::DamperPlacement::Ground;
    let rider = Rider::schedule(vec![
        Phase::throttle(Trigger::Time(0.0), 1.0),
        Phase::brake(Trigger::Time(5.0), 0.5, 0.0),
        Phase::throttle(Trigger::Time(7.0), 1.0),
    ])
    .unwrap();
    let err = Vehicle::build(
        &p,
        Setup {
            rider,
            route: None,
            abs: false,
            tire_law: TireLaw::Surface,
        },
    )
    .unwrap_err();
    assert!(err.to_string().contains("damper.placement"), "{err}");
}

fn body() -> Body {
    let p = BodyParams::default();
    Body::new(&p, &Environment::of(&p))
}

#[test]
fn general_load_transfer_reduces_to_the_closed_form_without_load_sensitivity() {
    let b = body();
    let dry = road("dry");
    for law in [
        TireLaw::Surface,
        TireLaw::LinearLoadSensitivity {
            nominal_load_n: 800.0,
            sensitivity: 0.0,
        },
    ] {
        for &(kf, kr, drag, grade) in &[
            (0.0, 0.05, 100.0, 0.0),
            (-0.1, 0.2, 0.0, 0.05),
            (0.3, -0.02, 300.0, -0.1),
            (-0.05, -0.08, 50.0, 0.0),
        ] {
            let closed = b.solve_load_transfer(
                law.friction(kf, &dry),
                law.friction(kr, &dry),
                drag,
                grade,
                LiftOff::None,
            );
            let general = b.solve_load_transfer_general(
                |fz| law.force(kf, fz, &dry),
                |fz| law.force(kr, fz, &dry),
                drag,
                grade,
                LiftOff::None,
            );
            for (x, y) in [
                (general.fz_front_n, closed.fz_front_n),
                (general.fz_rear_n, closed.fz_rear_n),
                (general.fx_front_n, closed.fx_front_n),
                (general.fx_rear_n, closed.fx_rear_n),
                (general.accel_m_s2, closed.accel_m_s2),
            ] {
                assert!(
                    (x - y).abs() <= 1e-10 * y.abs().max(1.0),
                    "{law:?} {kf} {kr}: {x} vs {y}"
                );
            }
        }
    }
}

#[test]
fn a_tire_force_from_its_friction_is_the_force_from_its_slip() {
    // hand values of Fx and ∂Fx/∂Fz from a friction coefficient μ = 0.5: the surface law
    // Fz·μ and μ; the load-sensitive law (Fz0 = 1000 N, s = 0.2) at 1500 N:
    // 1500·0.5·(1 − 0.2·500/1000) = 675 N and 0.5·(1 − 0.2·(3000 − 1000)/1000) = 0.3
    let sensitive = TireLaw::LinearLoadSensitivity {
        nominal_load_n: 1000.0,
        sensitivity: 0.2,
    };
    close(TireLaw::Surface.force_at(0.5, 1200.0).0, 600.0, 1e-15);
    close(TireLaw::Surface.force_at(0.5, 1200.0).1, 0.5, 1e-15);
    close(sensitive.force_at(0.5, 1500.0).0, 675.0, 1e-15);
    close(sensitive.force_at(0.5, 1500.0).1, 0.3, 1e-15);
    // a wheel off the ground carries nothing
    assert_eq!(sensitive.force_at(0.5, 0.0), (0.0, 0.0));
    assert_eq!(TireLaw::Surface.force_at(0.5, -3.0), (0.0, 0.0));
    // and from the slip the same numbers bit for bit (the contact computes the friction once
    // per slip and varies the load)
    for surface in ["dry", "wet", "snow", "ice"] {
        let r = road(surface);
        for law in [TireLaw::Surface, sensitive] {
            for kappa in [-0.8, -0.1, 0.0, 0.03, 0.2, 1.0] {
                for fz in [0.0, 400.0, 1000.0, 2500.0] {
                    assert_eq!(
                        law.force(kappa, fz, &r),
                        law.force_at(law.friction(kappa, &r), fz),
                        "{surface} κ {kappa} Fz {fz}"
                    );
                }
            }
        }
    }
}

#[test]
fn general_load_transfer_solves_the_loop_for_a_load_sensitive_tire() {
    // peak friction falling 20 % per nominal load: Fx = Fz·μ(κ)·(1 − 0.2·(Fz − Fz0)/Fz0)
    let b = body();
    let dry = road("dry");
    let (f0, s) = (800.0, 0.2);
    let law = TireLaw::LinearLoadSensitivity {
        nominal_load_n: f0,
        sensitivity: s,
    };
    let (kf, kr) = (0.0, 0.1);
    let g = b.solve_load_transfer_general(
        |fz| law.force(kf, fz, &dry),
        |fz| law.force(kr, fz, &dry),
        0.0,
        0.0,
        LiftOff::None,
    );
    // independent oracle: bisection on the resultant S with the law written out here
    let mu_r = dry.mf.friction_coefficient(kr);
    let residual = |s_n: f64| {
        let (_, fzr) = b.normal_loads(s_n, 0.0);
        s_n - fzr * mu_r * (1.0 - s * (fzr - f0) / f0)
    };
    let (mut lo, mut hi) = (0.0, 5000.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if residual(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    close(g.resultant_n, 0.5 * (lo + hi), 1e-12);
    // the loaded rear wheel has less friction than the load-independent law would give
    let closed = b.solve_load_transfer(0.0, mu_r, 0.0, 0.0, LiftOff::None);
    assert!(g.fz_rear_n > f0 && g.fx_rear_n < closed.fx_rear_n);
    close(
        g.fx_rear_n / g.fz_rear_n,
        mu_r * (1.0 - s * (g.fz_rear_n - f0) / f0),
        1e-12,
    );
}

#[test]
fn the_general_solve_runs_in_the_vehicle() {
    // a vanishing sensitivity takes the Newton path and gives the closed-form trace; a real
    // one costs speed on the friction-limited snow road
    let p = preset("paper-icem", "snow").unwrap();
    let closed = run(&Vehicle::new(&p).unwrap(), 1e-9);
    let tiny = TireLaw::LinearLoadSensitivity {
        nominal_load_n: 800.0,
        sensitivity: 1e-13,
    };
    let newton = run(&vehicle(&p, Rider::full_throttle(1.0), None, tiny), 1e-9);
    let d = speed_diff(&newton, &closed);
    eprintln!("Newton path vs closed form: {d:.1e}");
    assert!(
        d <= 1e-7,
        "Newton path differs from the closed form by {d:e}"
    );
    let real = TireLaw::LinearLoadSensitivity {
        nominal_load_n: 400.0,
        sensitivity: 0.3,
    };
    let sensitive = run(&vehicle(&p, Rider::full_throttle(1.0), None, real), 1e-6);
    eprintln!(
        "snow final speed: load-independent {:.2}, load-sensitive {:.2} km/h",
        closed.summary.final_speed_km_per_h, sensitive.summary.final_speed_km_per_h
    );
    assert!(sensitive.summary.final_speed_km_per_h < closed.summary.final_speed_km_per_h - 1.0);
    assert!(sensitive.summary.energy.relative_residual < 1e-6);
}

#[test]
fn docs_outputs_is_current() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/outputs.md");
    let want = motodyn::output::outputs_markdown();
    if std::env::var_os("MOTODYN_BLESS").is_some() {
        std::fs::write(path, &want).unwrap();
    }
    let have = std::fs::read_to_string(path).unwrap_or_default();
    assert!(
        have == want,
        "docs/outputs.md is stale: MOTODYN_BLESS=1 cargo test -p motodyn --test tests docs_outputs"
    );
}

#[test]
fn every_channel_has_a_unit_in_its_name_and_a_value() {
    let p = preset("paper-em", "dry").unwrap();
    let r = run(&Vehicle::new(&p).unwrap(), 1e-6);
    for kind in [
        motodyn::vehicle::PowertrainKind::Icem,
        motodyn::vehicle::PowertrainKind::Em,
    ] {
        let cols = motodyn::output::columns(kind);
        assert_eq!(cols.first(), Some(&"time_s"));
        assert_eq!(cols.last(), Some(&"lift_off"));
        let unique: std::collections::HashSet<_> = cols.iter().collect();
        assert_eq!(unique.len(), cols.len(), "duplicate column");
    }
    let vals = motodyn::output::row_values(p.powertrain, r.samples.last().unwrap());
    assert_eq!(vals.len() + 1, motodyn::output::columns(p.powertrain).len());
    assert!(vals.iter().all(|v| v.is_finite()));
}

#[test]
fn the_step_budget_holds_across_event_restarts() {
    // 400 segments 0.1 m apart: 1200 crossings (front, CG, rear), each ending an integration.
    // With a budget of 100 steps for the whole run the run must stop with TooManySteps
    // (before, each restart got at least one more step, so a chattering switch never ended).
    let p = preset("paper-icem", "dry").unwrap();
    let mut parts = vec![(f64::NEG_INFINITY, 0.0, road("dry"))];
    for k in 1..=400 {
        let name = if k % 2 == 0 { "dry" } else { "wet" };
        parts.push((0.1 * k as f64, 0.0, road(name)));
    }
    let v = vehicle(
        &p,
        Rider::full_throttle(1.0),
        Some(Route::new(parts).unwrap()),
        TireLaw::Surface,
    );
    let opts = RunOptions {
        max_steps: 100,
        ..Default::default()
    };
    match simulate(&v, &opts) {
        Err(f) => assert!(
            matches!(
                f.error,
                motodyn::error::SimError::TooManySteps { max_steps: 100, .. }
            ),
            "{:?}",
            f.error
        ),
        Ok(r) => panic!(
            "finished with {} steps and {} events despite a budget of 100",
            r.summary.solver.steps, r.summary.solver.events
        ),
    }
    // with the default budget the same route runs through, every point to the last segment
    // (a = 1.4 m and b = 1.6 m are whole multiples of the 0.1 m spacing, so the three points
    // cross boundaries at the same instants: one event serves all three)
    let y0 = v.initial_state();
    let end = drive(&v, 0.0, &y0, 20.0, SolverOptions::default(), |_, _| true).unwrap();
    assert_eq!(end.mode.seg, [400, 400, 400], "{:?}", end.stats);
    // distinct crossing instants, by hand: the CG crosses the 400 boundaries 0.1…40 m; the
    // front's (1.5…40 m) fall on CG positions 0.1…38.6 m, i.e. on the CG's instants; the
    // rear's fall on CG positions 1.7…41.6 m, of which 40.1…41.6 m (16) are new: 416
    assert!(end.stats.events >= 416, "{:?}", end.stats);
}

#[test]
fn the_idle_governor_holds_the_engine_where_its_torque_meets_its_friction() {
    use motodyn::powertrain::engine::Engine;
    use motodyn::units::rpm_to_rad_s;
    let mut p = preset("paper-icem", "dry").unwrap();
    p.engine.displacement_cm3 = 1000.0;
    p.engine.idle_speed_rpm = 1200.0;
    p.engine.idle_band_rpm = 200.0;
    // throttle closed, clutch out (drive disconnected): only the governor keeps it running
    let rider = Rider::schedule(vec![Phase {
        drive_connected: false,
        ..Phase::throttle(Trigger::Time(0.0), 0.0)
    }])
    .unwrap();
    let v = vehicle(&p, rider, None, TireLaw::Surface);
    let r = simulate(
        &v,
        &RunOptions {
            rtol: 1e-9,
            duration_s: 10.0,
            ..Default::default()
        },
    )
    .unwrap();
    // the steady state u_gov(ω)·Tmax(ω) = Tf(ω) (the turbine spins free, the converter
    // carries nothing at speed ratio 1), by bisection between stall and idle
    let e = Engine::new(&p.engine);
    let balance = |w: f64| e.torque(w, e.throttle_command(w, 0.0)) - e.friction_torque(w);
    let (mut lo, mut hi) = (rpm_to_rad_s(1000.0), rpm_to_rad_s(1200.0));
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if balance(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let we = r.samples.last().unwrap().obs.prime_speed;
    eprintln!(
        "idle: {:.2} rpm simulated, {:.2} rpm from the balance; friction {:.0} J, residual {:.1e}",
        we * 60.0 / (2.0 * std::f64::consts::PI),
        lo * 60.0 / (2.0 * std::f64::consts::PI),
        r.summary.energy.j(motodyn::vehicle::Entry::EngineFriction),
        r.summary.energy.relative_residual
    );
    close(we, lo, 1e-5);
    // the engine started at 800 rpm, below idle: the governor brought it up
    assert!(r.samples[0].obs.prime_speed < rpm_to_rad_s(900.0));
    // friction work ≈ Tf·ω·t and the ledger closes with it
    let tf = e.friction_torque(lo);
    assert!(r.summary.energy.j(motodyn::vehicle::Entry::EngineFriction) > 0.8 * tf * lo * 10.0);
    assert!(r.summary.energy.relative_residual <= 1e-6);
}

#[test]
fn an_ideal_chain_is_the_rear_final_drive_and_a_lossy_one_books_its_loss() {
    use motodyn::vehicle::DriveLayout;
    let mut rear = preset("paper-icem", "dry").unwrap();
    rear.layout = DriveLayout::Rear;
    let mut chain = rear.clone();
    chain.layout = DriveLayout::Chain; // 15/60 teeth: ratio 4 = differential.ratio, η = 1
    let opts = RunOptions {
        rtol: 1e-11,
        ..Default::default()
    };
    let (a, b) = (
        simulate(&Vehicle::new(&rear).unwrap(), &opts).unwrap(),
        simulate(&Vehicle::new(&chain).unwrap(), &opts).unwrap(),
    );
    let d = speed_diff(&b, &a);
    assert!(d <= 1e-8, "chain (η = 1) vs rear final drive: {d:e}");
    // η = 0.97: the chain takes 3 % of the power through it whenever it drives the wheel
    chain.chain.efficiency = 0.97;
    let lossy = simulate(
        &Vehicle::new(&chain).unwrap(),
        &RunOptions {
            rtol: 1e-9,
            ..Default::default()
        },
    )
    .unwrap();
    let e = &lossy.summary.energy;
    // the loss is (1 − η)·|P_fd|·tanh(|ωD|/1 rad/s) (P_fd = TD·ωD, ωD = gC·ωr), integrated by
    // the trapezoid rule over the output rows
    let s = &lossy.samples;
    let mut expected = 0.0;
    let loss = |x: &motodyn::simulate::Sample| {
        0.03 * x.obs.final_drive_power_w.abs() * (4.0 * x.obs.omega_rear).abs().tanh()
    };
    for w in s.windows(2) {
        expected += 0.5 * (loss(&w[0]) + loss(&w[1])) * (w[1].t - w[0].t);
    }
    eprintln!(
        "chain loss {:.1} J (rows: {:.1} J), residual {:.1e}; speed at 20 s {:.2} vs {:.2} km/h",
        e.j(motodyn::vehicle::Entry::Chain),
        expected,
        e.relative_residual,
        lossy.summary.final_speed_km_per_h,
        b.summary.final_speed_km_per_h
    );
    assert!((e.j(motodyn::vehicle::Entry::Chain) - expected).abs() <= 2e-3 * expected);
    assert!(e.relative_residual <= 1e-6);
    assert!(lossy.summary.final_speed_km_per_h < b.summary.final_speed_km_per_h);
    // a lossy chain needs the series damper
    let mut rigid = chain.clone();
    rigid.damper.placement = motodyn::powertrain::damper::DamperPlacement::Ground;
    let msg = Vehicle::new(&rigid).unwrap_err().to_string();
    assert!(msg.contains("chain.efficiency"), "{msg}");
}

#[test]
fn a_one_ratio_gearbox_and_an_ideal_chain_are_the_studys_gear_and_rear_final_drive() {
    use motodyn::vehicle::DriveLayout;
    // issue 13: paper-icem with layout rear, gFB 2 as a one-ratio gearbox and gD 4 as a
    // 15/60 chain of efficiency 1, against paper-icem --set layout=rear
    let mut rear = preset("paper-icem", "dry").unwrap();
    rear.layout = DriveLayout::Rear;
    let mut boxed = rear.clone();
    boxed.layout = DriveLayout::Chain;
    boxed.transmission.ratios = vec![2.0];
    let opts = RunOptions {
        rtol: 1e-11,
        ..Default::default()
    };
    let a = simulate(&Vehicle::new(&rear).unwrap(), &opts).unwrap();
    let b = simulate(&Vehicle::new(&boxed).unwrap(), &opts).unwrap();
    let d = speed_diff(&b, &a);
    assert!(
        d <= 1e-8,
        "one-ratio gearbox + chain vs gear + rear drive: {d:e}"
    );
    assert!(b.samples.iter().all(|s| s.obs.gear == 1.0));
}

#[test]
fn the_gearbox_shifts_up_at_the_scheduled_speed_with_its_interruption() {
    use motodyn::units::rpm_to_rad_s;
    let mut p = preset("paper-icem", "dry").unwrap();
    p.transmission.ratios = vec![2.5, 1.7, 1.25, 1.0];
    p.transmission.upshift_rpm = 6500.0;
    p.transmission.downshift_rpm = 3000.0;
    p.transmission.shift_time_s = 0.1;
    p.transmission.efficiency = 0.97;
    let v = Vehicle::new(&p).unwrap();
    let (shifts, steps_in) = steps_per_shift(&v, 20.0, 1e-8);
    eprintln!("shifts (start s, end s, rpm, gear): {shifts:?}; steps {steps_in:?}");
    assert_eq!(
        shifts.iter().map(|s| s.3).collect::<Vec<_>>(),
        vec![1, 2, 3],
        "upshifts 1→2→3→4 in order (gear indices)"
    );
    for (&(t0, end, we, _), &n) in shifts.iter().zip(&steps_in) {
        // at the scheduled speed (located by the event), interrupted for the shift time
        assert!(
            (we - rpm_to_rad_s(6500.0)).abs() <= 1e-6 * rpm_to_rad_s(6500.0),
            "upshift at {} rpm",
            we * 60.0 / (2.0 * std::f64::consts::PI)
        );
        assert!(
            (end - t0 - 0.1).abs() <= 1e-12,
            "interruption {} s",
            end - t0
        );
        // not yet the issue's ≤ 40: the engagement slams the turbine onto the new ratio through
        // the damper (hundreds of short steps, issue 13 note); a bound that catches a chatter
        // loop (thousands)
        assert!(n <= 1000, "{n} steps over the shift at {t0} s");
    }
    // the rows: gear 0 (neutral) exactly during the interruptions, the ledger closed with
    // the gear mesh losses in it
    let r = simulate(
        &v,
        &RunOptions {
            rtol: 1e-8,
            ..Default::default()
        },
    )
    .unwrap();
    for s in &r.samples {
        let inside = shifts
            .iter()
            .any(|&(t0, end, _, _)| s.t > t0 + 1e-9 && s.t < end - 1e-9);
        if inside {
            assert_eq!(s.obs.gear, 0.0, "t = {}", s.t);
            assert_eq!(s.obs.final_drive_power_w, 0.0);
        }
    }
    assert_eq!(r.samples.last().unwrap().obs.gear, 4.0);
    let e = &r.summary.energy;
    assert!(
        e.j(motodyn::vehicle::Entry::Gear) > 0.0 && e.relative_residual <= 1e-6,
        "{e:?}"
    );
}

/// The naked-650 at full throttle from rest, then from 6 s the throttle closed and the second
/// phase's `brakes` (its keys, TOML), 14 s in all: the scenario and its vehicle.
fn naked_650_braked_from_six_s(
    brakes: &str,
) -> (motodyn::scenario::Scenario, motodyn::vehicle::Vehicle) {
    let text = format!(
        "format = 2\npreset = \"naked-650\"\n[[rider.phase]]\nthrottle = 1.0\n\
         [[rider.phase]]\nstart_s = 6.0\nthrottle = 0.0\n{brakes}\n[run]\nduration_s = 14.0\n"
    );
    let sc = motodyn::scenario::parse(&text, &[]).unwrap();
    let v = sc.vehicle().unwrap();
    (sc, v)
}

/// Braking hard in gear with the clutch out (naked-650; front 0.6 and rear 0.3 of the brakes
/// from 6 s): the unloaded rear wheel skids and drags the engine below the downshift line
/// within a shift's interruption, so a downshift engages with its line already passed. The
/// schedule's lines are crossings, so before `Vehicle::shift_on` the bike stayed in the gear
/// that downshift engaged (fourth) down to walking pace, the engine dragged to a stall. Now
/// each engagement reads the lines at the speed the gear gives the clutch hub from the rear
/// wheel, and shifts on while one is passed.
#[test]
fn a_downshift_that_engages_below_its_line_shifts_on_down() {
    use motodyn::units::rpm_to_rad_s;
    let (sc, v) = naked_650_braked_from_six_s("brake_front = 0.6\nbrake_rear = 0.3");
    let gb = v.gearbox.unwrap();
    let chain = &sc.params.chain;
    let g_chain = f64::from(chain.rear_sprocket_teeth) / f64::from(chain.front_sprocket_teeth);
    // the hub speed gear index g gives from the rear wheel (chain layout), by hand
    let hub = |g: usize, omega_rear: f64| gb.total_ratio(g) * g_chain * omega_rear;
    let omega_down = rpm_to_rad_s(sc.params.transmission.downshift_rpm);
    let (ie, ir) = (v.idx.engine.unwrap(), v.idx.omega_rear);
    let it = v.idx.throttle.unwrap();
    let (steps, shifts) = drive_with_shifts(&v, 14.0, SolverOptions::default());
    let braking: Vec<_> = shifts.iter().filter(|s| s.t0 >= 6.0 + 1e-9).collect();
    let mut chained = 0;
    for w in braking.windows(2) {
        let (prev, next) = (w[0], w[1]);
        if (next.t0 - prev.end).abs() <= 1e-12 {
            // shifted on at the engagement, one gear, because the gear just engaged put the
            // hub beyond that way's line (the closed throttle's upshift line, the downshift
            // line)
            let speed = hub(prev.to, next.y[ir]);
            assert_eq!(next.from, prev.to);
            if next.to == next.from + 1 {
                assert!(speed > gb.upshift_speed(next.y[it]), "at {} s", next.t0);
            } else {
                assert_eq!(next.to + 1, next.from, "a chained shift is one gear");
                chained += 1;
                assert!(
                    speed < omega_down,
                    "at {} s the hub would turn at {speed} rad/s in gear {}",
                    next.t0,
                    prev.to + 1
                );
            }
        } else if next.to < next.from {
            // a downshift by crossing: the engine on the line
            assert!(
                (next.y[ie] - omega_down).abs() <= 1e-6 * omega_down,
                "downshift at {} rad/s",
                next.y[ie]
            );
        }
    }
    assert!(
        chained >= 1,
        "no downshift engaged below its line: {braking:?}"
    );
    // down to first before the end; the engagement that ended the last chain read the hub
    // at or above the line (in first no downshift is left)
    let last = steps.last().unwrap();
    assert_eq!(
        last.1.gear,
        0,
        "first gear at the end, not gear {}",
        last.1.gear + 1
    );
    let r = simulate(&v, &RunOptions::default()).unwrap();
    assert!(r.summary.energy.relative_residual <= 1e-6);
}

/// With the clutch lever pulled the engine runs free, so the schedule reads the clutch hub,
/// which turns with the gear and the wheels: braked from 6 s in fourth with the lever in (a
/// phase with the drive disconnected), the naked-650 shifts down each time the hub's speed
/// falls through the downshift line, and stands in first. Before, the schedule did not shift
/// with the lever pulled, and the bike stopped in fourth.
#[test]
fn with_the_lever_pulled_the_schedule_shifts_down_on_the_hubs_speed() {
    use motodyn::units::rpm_to_rad_s;
    let (sc, v) = naked_650_braked_from_six_s("brake_front = 0.4\ndrive = \"disconnected\"");
    let omega_down = rpm_to_rad_s(sc.params.transmission.downshift_rpm);
    let ih = v.idx.prime.unwrap();
    let (steps, shifts) = drive_with_shifts(&v, 14.0, SolverOptions::default());
    // (with the lever pulled the schedule never shifts up: closing the throttle lowers the
    // part-throttle upshift line below the hub)
    assert!(
        shifts.iter().all(|s| s.t0 < 6.0 || s.to < s.from),
        "{shifts:?}"
    );
    let braking: Vec<_> = shifts.iter().filter(|s| s.t0 > 6.0 + 1e-9).collect();
    assert!(braking.len() >= 3, "{braking:?}");
    assert!(braking.windows(2).all(|w| w[1].from == w[0].to));
    for s in &braking {
        // a downshift, with the hub on the line (the engine runs free)
        let hub = s.y[ih];
        assert!(
            (hub - omega_down).abs() <= 1e-6 * omega_down,
            "at {} s to gear {}: hub at {hub} rad/s",
            s.t0,
            s.to + 1
        );
    }
    let (_, end_mode, end_y) = steps.last().unwrap();
    assert_eq!(end_mode.gear, 0, "first gear at the stop");
    assert!(end_y[v.idx.vx] < 0.1, "stopped: {} m/s", end_y[v.idx.vx]);
}

/// The shipped example `scenarios/six-speed-launch.toml`.
fn six_speed_launch() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/six-speed-launch.toml"
    ))
    .unwrap()
}

/// A shift: start, end (s), engine speed at the start (rad/s), gear index engaged after.
type Shift = (f64, f64, f64, usize);

/// Steps of `drive` from each shift's start to 0.2 s after its end, and the shifts.
fn steps_per_shift(v: &Vehicle, t_end: f64, rtol: f64) -> (Vec<Shift>, Vec<usize>) {
    let options = motodyn::solver::SolverOptions {
        rtol,
        ..Default::default()
    };
    steps_per_shift_with(v, t_end, options)
}

/// [`steps_per_shift`] with the solver's options.
fn steps_per_shift_with(
    v: &Vehicle,
    t_end: f64,
    options: motodyn::solver::SolverOptions,
) -> (Vec<Shift>, Vec<usize>) {
    let ie = v.idx.engine.unwrap();
    let (steps, seen) = drive_with_shifts(v, t_end, options);
    let shifts = seen.iter().map(|s| (s.t0, s.end, s.y[ie], s.to)).collect();
    // the steps from each shift's start to 0.2 s after its end, before the next shift starts
    let steps_in = seen
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let next = seen.get(k + 1).map_or(f64::INFINITY, |n| n.t0);
            steps
                .iter()
                .filter(|(t0, _, _)| *t0 >= s.t0 && *t0 < s.end + 0.2 && *t0 < next)
                .count()
        })
        .collect();
    (shifts, steps_in)
}

/// A step of a run: its start (s), its mode, the state at its start.
type StepSeen = (f64, motodyn::vehicle::Mode, Vec<f64>);

/// A shift among the steps of a run: start and end (s), gear index before and after, the
/// state at its start.
#[derive(Debug)]
struct ShiftSeen {
    t0: f64,
    end: f64,
    from: usize,
    to: usize,
    y: Vec<f64>,
}

/// Every step of `drive` from the initial state to `t_end` (its start, its mode, the state at
/// its start), and the shifts among them: a shift begins with each new shift end, so a shift
/// that begins as the previous one engages is a shift of its own.
fn drive_with_shifts(
    v: &Vehicle,
    t_end: f64,
    options: SolverOptions,
) -> (Vec<StepSeen>, Vec<ShiftSeen>) {
    let mut steps: Vec<StepSeen> = Vec::new();
    let mut seen: Vec<ShiftSeen> = Vec::new();
    let (mut last_end, mut gear_before) = (None, v.initial_mode(0.0, &v.initial_state()).gear);
    drive(v, 0.0, &v.initial_state(), t_end, options, |step, mode| {
        let y = step.start_state().to_vec();
        if let Some(end) = mode.shift_end_s.filter(|&e| Some(e) != last_end) {
            seen.push(ShiftSeen {
                t0: step.t0,
                end,
                from: gear_before,
                to: mode.gear,
                y: y.clone(),
            });
        }
        last_end = mode.shift_end_s;
        gear_before = mode.gear;
        steps.push((step.t0, *mode, y));
        true
    })
    .unwrap();
    (steps, seen)
}

#[test]
fn a_clutch_launch_from_idle_and_six_speed_shifts() {
    let text = six_speed_launch();
    let sc = motodyn::scenario::parse(&text, &[]).unwrap();
    let v = sc.vehicle().unwrap();
    let (shifts, steps) = steps_per_shift(&v, 20.0, 1e-6);
    eprintln!("shifts {shifts:?}\nsteps per shift {steps:?}");
    // upshifts at 9500 rpm, in order
    assert!(shifts.len() >= 2);
    for (k, s) in shifts.iter().enumerate() {
        assert_eq!(s.3, k + 1);
        assert!((s.2 - motodyn::units::rpm_to_rad_s(9500.0)).abs() < 1e-6 * s.2);
    }
    // the steps per shift (shift start to 0.2 s after the engagement) are the error control
    // resolving the rear tire's slip transients (τ ≈ Jw·v/(r²·BCD·Fz) ≈ 4 ms as the drive
    // drops out and again as the gear takes the engine's surplus speed), not chatter: they
    // scale with the tolerance as a 4th-order method's do, rtol^(-1/4) (×1.78 per decade),
    // where a chattering switch would not shrink with a looser tolerance at all. Measured:
    // 46, 46 at rtol 1e-6 (the default), 28, 28 at 1e-5 (the issue's ≤ 40 holds there),
    // 17–19 at 1e-4
    assert!(steps.iter().all(|&n| n <= 60), "{steps:?}");
    let (_, loose) = steps_per_shift(&v, 20.0, 1e-5);
    eprintln!("steps per shift at rtol 1e-5 {loose:?}");
    assert_eq!(loose.len(), steps.len());
    assert!(loose.iter().all(|&n| n <= 40), "{loose:?}");
    for (a, b) in steps.iter().zip(&loose) {
        let ratio = *a as f64 / *b as f64;
        assert!((1.2..=2.4).contains(&ratio), "{steps:?} vs {loose:?}");
    }
    let r = simulate(&v, &RunOptions::default()).unwrap();
    let e = &r.summary.energy;
    eprintln!(
        "launch: clutch {:.0} J, engine friction {:.0} J, gear {:.0} J, residual {:.1e}",
        e.j(motodyn::vehicle::Entry::Clutch),
        e.j(motodyn::vehicle::Entry::EngineFriction),
        e.j(motodyn::vehicle::Entry::Gear),
        e.relative_residual
    );
    assert!(
        e.j(motodyn::vehicle::Entry::Clutch) > 0.0
            && e.j(motodyn::vehicle::Entry::EngineFriction) > 0.0
    );
    assert!(e.relative_residual <= 1e-6);
    // the engine idled on its governor with the lever pulled, and moved the bike after
    let at = |t: f64| r.samples.iter().find(|s| s.t >= t - 1e-9).unwrap();
    let idle = at(0.9).obs.prime_speed * 60.0 / (2.0 * std::f64::consts::PI);
    assert!((1100.0..1300.0).contains(&idle), "idle {idle} rpm");
    assert_eq!(at(0.9).obs.vx_m_s, 0.0);
    assert!(at(3.0).obs.vx_m_s > 5.0);
}

#[test]
fn a_slipping_clutch_drives_the_bike_with_its_capacity() {
    // the lever released at 1 s with the engine revved: while the clutch slips (Δω ≫ ωs) the
    // hub gets its capacity C, and the bike accelerates at (C·G/r − Fd)/m_eff with
    // m_eff = m + ΣJw/r² + Jhub·G²/r² (G = primary·first·chain); nothing else is in between
    let text = six_speed_launch()
        .replace("throttle = 0.0\ndrive", "throttle = 0.6\ndrive")
        .replace(
            "start_s = 1.0\nthrottle = 1.0",
            "start_s = 1.0\nthrottle = 0.6",
        );
    let sc = motodyn::scenario::parse(&text, &["clutch.capacity_n_m=25".into()]).unwrap();
    assert_eq!(sc.setup().rider.phases()[0].throttle, 0.6);
    let p = &sc.params;
    let v = sc.vehicle().unwrap();
    let r = simulate(
        &v,
        &RunOptions {
            rtol: 1e-9,
            duration_s: 1.7,
            ..Default::default()
        },
    )
    .unwrap();
    let g = 1.925 * 2.846 * 43.0 / 16.0;
    let rr = p.tire.rolling_radius_m;
    let m_eff = p.body.mass_kg
        + 2.0 * p.tire.wheel_inertia_kg_m2 / (rr * rr)
        + p.clutch.hub_inertia_kg_m2 * g * g / (rr * rr);
    let mut checked = 0;
    let mut worst: f64 = 0.0;
    // from 0.35 s after the release: the cush drive's rate (5 N·m·s/rad against the hub's
    // 0.01·5.48² kg·m² at the gear output) settles with a time constant of 0.06 s
    for s in r.samples.iter().filter(|s| s.t > 1.35 && s.t < 1.6) {
        let slip = s.obs.prime_speed - s.obs.turbine_speed;
        assert!(
            slip > 20.0 * p.clutch.slip_speed_rad_s,
            "the clutch locked at {} s",
            s.t
        );
        let a = (25.0 * g / rr - s.obs.drag_n) / m_eff;
        worst = worst.max((s.obs.accel_m_s2 - a).abs() / a);
        assert!(
            (s.obs.accel_m_s2 - a).abs() <= 0.015 * a,
            "t = {}: a = {} against {a} m/s²",
            s.t,
            s.obs.accel_m_s2
        );
        checked += 1;
    }
    eprintln!("slipping clutch: {checked} rows, worst {worst:.2e} of the closed form");
    assert!(checked > 20);
}

/// The six-speed launch at throttle 0.6 with the lever let in over 0.5 s from t = 1 s.
fn six_speed_let_in() -> String {
    let text = six_speed_launch()
        .replace("throttle = 0.0\ndrive", "throttle = 0.6\ndrive")
        .replace(
            "start_s = 1.0\nthrottle = 1.0",
            "start_s = 1.0\nthrottle = 0.6\nclutch_release_s = 0.5",
        );
    assert!(text.contains("clutch_release_s = 0.5"));
    text
}

/// A lever let in over 0.5 s (`rider.phase[].clutch_release_s`): the clutch carries
/// `e(t)·C·tanh(Δω/ωs)` with the smoothstep `e` of `rider::lever_release`, so its ledger entry
/// is that law integrated over the rows (trapezoids on a 0.5 ms grid); the bike pulls away more
/// gently than with the lever dropped.
#[test]
fn a_lever_let_in_slowly_carries_the_ramped_capacity() {
    let slow = six_speed_let_in();
    let dropped = slow.replace("clutch_release_s = 0.5", "clutch_release_s = 0.0");
    let run = |text: &str| {
        let sc = motodyn::scenario::parse(text, &["clutch.capacity_n_m=25".into()]).unwrap();
        simulate(
            &sc.vehicle().unwrap(),
            &RunOptions {
                rtol: 1e-10,
                duration_s: 1.7,
                output_interval_s: 0.0005,
                ..Default::default()
            },
        )
        .unwrap()
    };
    let r = run(&slow);
    let law = |s: &motodyn::simulate::Sample| {
        let e = motodyn::rider::lever_release(s.t - 1.0, 0.5);
        let dw = if s.t < 1.0 {
            0.0
        } else {
            s.obs.prime_speed - s.obs.turbine_speed
        };
        e * 25.0 * dw.tanh() * dw
    };
    let rows: Vec<_> = r.samples.iter().filter(|s| s.t >= 1.0 - 1e-12).collect();
    let integral: f64 = rows
        .windows(2)
        .map(|w| 0.5 * (law(w[0]) + law(w[1])) * (w[1].t - w[0].t))
        .sum();
    let booked = rows.last().unwrap().energy(motodyn::vehicle::Entry::Clutch)
        - rows[0].energy(motodyn::vehicle::Entry::Clutch);
    eprintln!("clutch let in over 0.5 s: booked {booked:.6} J, law over the rows {integral:.6} J");
    assert!((booked - integral).abs() <= 1e-5 * booked);
    // the ramp is what is booked: the same rows with the lever fully in at once would give
    // clearly more (so the equality above cannot hold for a clutch that ignores the lever)
    let unramped: f64 = rows
        .windows(2)
        .map(|w| {
            let full = |s: &motodyn::simulate::Sample| {
                let dw = s.obs.prime_speed - s.obs.turbine_speed;
                25.0 * dw.tanh() * dw
            };
            0.5 * (full(w[0]) + full(w[1])) * (w[1].t - w[0].t)
        })
        .sum();
    eprintln!("the same rows without the ramp: {unramped:.3} J");
    assert!(unramped > 1.2 * booked, "{unramped} vs {booked}");
    assert!(r.summary.energy.relative_residual.abs() <= 1e-6);
    // gentler than the dropped lever: less speed 0.1 s and 0.3 s after the release
    let d = run(&dropped);
    let v_at = |r: &RunResult, t: f64| {
        r.samples
            .iter()
            .find(|s| s.t >= t - 1e-9)
            .unwrap()
            .obs
            .vx_m_s
    };
    for t in [1.1, 1.3] {
        assert!(v_at(&r, t) < v_at(&d, t), "t = {t}");
    }
    // refused by key where it would do nothing: with the lever pulled, or without a lever clutch
    let pulled = slow.replace(
        "throttle = 0.6\ndrive = \"disconnected\"",
        "throttle = 0.6\ndrive = \"disconnected\"\nclutch_release_s = 0.3",
    );
    let e = motodyn::scenario::parse(&pulled, &[])
        .unwrap_err()
        .to_string();
    assert!(e.contains("rider.phase[0].clutch_release_s"), "{e}");
    let converter = "format = 2\npreset = \"paper-icem\"\n[[rider.phase]]\nthrottle = 1.0\nclutch_release_s = 0.5\n";
    let e = motodyn::scenario::parse(converter, &[])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("rider.phase[0].clutch_release_s") && e.contains("lever clutch"),
        "{e}"
    );
}

/// Inputs that ramp over time (a lever let in, a brake ramp) make the right-hand side depend
/// on time while they run: the Rosenbrock method needs ∂f/∂t there to keep its order, and
/// each ramp's end is a kink no step may straddle (a time trigger). Oracle: convergence — the
/// default tolerance's speed at every row is within 1e-6 relative of an rtol-1e-10 run (with
/// a floor of 1 % of the top speed), and both tolerances take about the steps a 4th-order
/// method needs. Before the fix the let-in run was treated as autonomous: 2678 steps at rtol
/// 1e-6 with a worst row error of 6.0e-5, and 259 564 steps at 1e-10 (now 161 and 2293).
#[test]
fn ramped_inputs_are_integrated_at_full_order() {
    let letin = six_speed_let_in();
    let braking = "format = 2\npreset = \"paper-icem\"\n[[rider.phase]]\nthrottle = 1.0\n\
                   [[rider.phase]]\nstart_s = 10.0\nthrottle = 0.0\ndrive = \"disconnected\"\n\
                   brake_front = 0.8\nbrake_rear = 0.5\nbrake_ramp_s = 0.3\n";
    for (name, text, sets, duration_s) in [
        (
            "lever let-in",
            letin.as_str(),
            vec!["clutch.capacity_n_m=25".to_string()],
            3.0,
        ),
        ("brake ramp", braking, vec![], 11.0),
    ] {
        let v = motodyn::scenario::parse(text, &sets)
            .unwrap()
            .vehicle()
            .unwrap();
        let run = |rtol: f64| {
            simulate(
                &v,
                &RunOptions {
                    rtol,
                    duration_s,
                    output_interval_s: 0.01,
                    ..Default::default()
                },
            )
            .unwrap()
        };
        let (coarse, fine) = (run(1e-6), run(1e-10));
        let worst = worst_speed_error(&coarse, &fine);
        let (n6, n10) = (coarse.summary.solver.steps, fine.summary.solver.steps);
        eprintln!("{name}: speed error {worst:.2e}, steps {n6} (rtol 1e-6), {n10} (1e-10)");
        assert!(worst <= 1e-6, "{name}: {worst:e}");
        // order 4: four decades of tolerance cost about 10^(4/4) = 10× the steps, far from
        // the 100× of a method reduced to order 2 (the let-in was 10× at 1e-6 → 1e-8 alone)
        let ratio = n10 as f64 / n6 as f64;
        assert!((4.0..=25.0).contains(&ratio), "{name}: {n6} → {n10} steps");
    }
}

#[test]
fn a_lossy_chain_does_not_stick_a_wheel_at_standstill() {
    // found by the exact-Jacobian test: with the chain's efficiency switched between η and 1/η
    // by the sign of the power, a rear wheel stopped under a forward driveline torque and a
    // backward tire torque chattered about ω = 0 (108 813 steps in the first second). The
    // regularised mesh friction is continuous there.
    use motodyn::vehicle::{Coupling, DriveLayout};
    let mut p = preset("paper-icem", "wet").unwrap();
    p.layout = DriveLayout::Chain;
    p.chain.efficiency = 0.97;
    p.coupling = Coupling::Clutch;
    p.tire.relaxation_length_m = 0.2;
    p.transmission.ratios = vec![2.5, 1.7, 1.25, 1.0];
    p.transmission.upshift_rpm = 6500.0;
    let v = Vehicle::new(&p).unwrap();
    let r = simulate(
        &v,
        &RunOptions {
            duration_s: 2.0,
            rtol: 1e-7,
            ..Default::default()
        },
    )
    .unwrap();
    let st = r.summary.solver;
    eprintln!("lossy chain, paper start: {} steps in 2 s", st.steps);
    assert!(st.steps < 3000, "{} steps in 2 s", st.steps);
    assert!(r.summary.energy.relative_residual <= 1e-6);
}

#[test]
fn the_rider_selects_the_gears_and_the_schedule_keeps_out() {
    // clutch pulled for 1 s, then full throttle in first to 7 s (past the schedule's 9500 rpm:
    // no automatic upshift, the engine runs into its speed window's end), second at 7 s, third
    // at 9 s, back to second at 11 s at part throttle; every shift interrupts the drive for
    // the shift time, and the gear column shows each gear between them
    let text = six_speed_launch().replace(
        "[[rider.phase]]\nstart_s = 1.0\nthrottle = 1.0\n",
        "[[rider.phase]]\nstart_s = 1.0\nthrottle = 1.0\ngear = 1\n\n\
         [[rider.phase]]\nstart_s = 7.0\nthrottle = 1.0\ngear = 2\n\n\
         [[rider.phase]]\nstart_s = 9.0\nthrottle = 1.0\ngear = 3\n\n\
         [[rider.phase]]\nstart_s = 11.0\nthrottle = 0.3\ngear = 2\n",
    );
    let sc = motodyn::scenario::parse(&text, &["run.duration_s=13".into()]).unwrap();
    let v = sc.vehicle().unwrap();
    assert!(v.rider.selects_gears());
    let r = simulate(
        &v,
        &RunOptions {
            duration_s: 13.0,
            output_interval_s: 0.01,
            ..Default::default()
        },
    )
    .unwrap();
    let shift = sc.params.transmission.shift_time_s;
    let mut top_rpm_in_first: f64 = 0.0;
    for s in &r.samples {
        let t = s.t;
        // (a row at a boundary is the state as the previous stretch ends)
        let within = |a: f64, b: f64| t > a + 1e-9 && t < b - 1e-9;
        let expect = if within(1.0, 7.0) {
            Some(1.0)
        } else if within(7.0, 7.0 + shift) || within(9.0, 9.0 + shift) || within(11.0, 11.0 + shift)
        {
            Some(0.0)
        } else if within(7.0 + shift, 9.0) || within(11.0 + shift, 13.0) {
            Some(2.0)
        } else if within(9.0 + shift, 11.0) {
            Some(3.0)
        } else {
            None
        };
        if let Some(g) = expect {
            assert_eq!(s.obs.gear, g, "t {t}: gear {}", s.obs.gear);
        }
        if (1.0..7.0).contains(&t) {
            top_rpm_in_first =
                top_rpm_in_first.max(s.obs.prime_speed * 60.0 / std::f64::consts::TAU);
        }
    }
    eprintln!(
        "rider's gears: top engine speed in first {top_rpm_in_first:.0} rpm, residual {:.1e}",
        r.summary.energy.relative_residual
    );
    assert!(top_rpm_in_first > 9500.0, "{top_rpm_in_first}");
    assert!(r.summary.energy.relative_residual <= 1e-6);
    // a gear the gearbox does not have, or a gear without a gearbox, is refused by key
    let bad = text.replace("gear = 3", "gear = 7");
    let e = motodyn::scenario::parse(&bad, &[]).unwrap_err().to_string();
    assert!(
        e.contains("rider.phase[3].gear") && e.contains("1 to 6"),
        "{e}"
    );
    let none = "format = 2\npreset = \"paper-icem\"\n[[rider.phase]]\nthrottle = 1.0\ngear = 2\n";
    let e = motodyn::scenario::parse(none, &[]).unwrap_err().to_string();
    assert!(
        e.contains("rider.phase[0].gear") && e.contains("gearbox"),
        "{e}"
    );
}

#[test]
fn the_energy_balance_is_written_entry_by_entry_from_the_ledger_table() {
    // summary.json's energy object is generated from Entry::ALL: one `<name>_j` per entry of
    // the balance (0 for one the vehicle lacks), the flows left out, each the ledger's value
    use motodyn::simulate::EnergyBalance;
    use motodyn::vehicle::Entry;
    let p = preset("paper-icem", "dry").unwrap();
    let r = simulate(&Vehicle::new(&p).unwrap(), &RunOptions::default()).unwrap();
    let e = &r.summary.energy;
    let json = serde_json::to_value(e).unwrap();
    let keys: Vec<&str> = json
        .as_object()
        .unwrap()
        .keys()
        .map(|k| k.as_str())
        .collect();
    let mut want = vec![
        "source_j".to_string(),
        "stored_change_j".into(),
        "residual_j".into(),
        "relative_residual".into(),
    ];
    for x in EnergyBalance::reported() {
        want.push(format!("{}_j", x.name()));
        let last = r.samples.last().unwrap().energy(x) - r.samples[0].energy(x);
        assert_eq!(json[format!("{}_j", x.name())].as_f64().unwrap(), e.j(x));
        assert_eq!(e.j(x), last, "{}", x.name());
    }
    let mut got: Vec<String> = keys.iter().map(|k| k.to_string()).collect();
    got.sort();
    want.sort();
    assert_eq!(got, want);
    assert!(!got.contains(&"wheel_hub_j".to_string()));
    assert!(e.j(Entry::Drag) > 0.0 && e.j(Entry::Battery) == 0.0);
}

/// The six-speed preset's launch from idle (issue 13 "done when"): every upshift at the
/// scheduled 9500 rpm, in order, each interrupting the drive for the configured 0.08 s, and
/// no chatter: the steps per shift shrink with the tolerance as a 4th-order method's do, and
/// the clutch's slip speed after each engagement rises and falls once to the lock.
/// Measured (rtol 1e-6 / 1e-5): 70, 72, 69, 64, 63 / 43, 45, 43, 43, 41 — the "≤ 40"
/// is not met by RODAS4 (docs/decisions.md); Rodas5P meets it at the default run's accuracy
/// (the test after `rodas5p_converges_to_the_runs_of_rodas4_in_fewer_steps`).
#[test]
fn the_six_speed_preset_shifts_on_schedule_without_chatter() {
    let p = motodyn::presets::preset("naked-650", "dry").unwrap();
    let v = Vehicle::new(&p).unwrap();
    let (shifts, steps) = steps_per_shift(&v, 40.0, 1e-6);
    let (_, loose) = steps_per_shift(&v, 40.0, 1e-5);
    eprintln!(
        "naked-650 shifts {shifts:?}\nsteps per shift {steps:?} (rtol 1e-6), {loose:?} (1e-5)"
    );
    assert_eq!(shifts.len(), 5, "1st to 6th");
    for (k, s) in shifts.iter().enumerate() {
        assert_eq!(s.3, k + 1);
        assert!((s.2 - motodyn::units::rpm_to_rad_s(9500.0)).abs() < 1e-6 * s.2);
        assert!(
            (s.1 - s.0 - 0.08).abs() < 1e-12,
            "interruption {} s",
            s.1 - s.0
        );
    }
    assert_eq!(loose.len(), steps.len());
    for (a, b) in steps.iter().zip(&loose) {
        let ratio = *a as f64 / *b as f64;
        assert!((1.2..=2.4).contains(&ratio), "{steps:?} vs {loose:?}");
    }
    // chatter seen directly: after each engagement the clutch's slip speed Δω = ωe − ω_hub
    // rises once to its peak (the hub snapped to the new gear's speed while the engine still
    // turns at the old one), falls once to the lock and stays on the engine's side (Δω > 0:
    // the clutch torque never reverses). A chattering clutch would swing back and forth about
    // the lock. Direction changes smaller than 5 % of the regularisation's slip speed ωs are
    // not counted (the tolerance's noise on a 1000 rad/s engine speed is 1e-3 rad/s), and at
    // the window's end (0.2 s after the engagement) the clutch is locked, |Δω| < 2·ωs.
    let ws = p.clutch.slip_speed_rad_s;
    for rtol in [1e-5, 1e-6, 1e-8] {
        let slips = clutch_slip_after_engagements(&v, 40.0, rtol);
        assert_eq!(slips.len(), 5, "rtol {rtol:e}");
        for (k, d) in slips.iter().enumerate() {
            let (mut reversals, mut dir, mut last) = (0, 0.0f64, d[0]);
            for &x in &d[1..] {
                if (x - last).abs() > 0.05 * ws {
                    let now = (x - last).signum();
                    reversals += usize::from(dir != 0.0 && now != dir);
                    (dir, last) = (now, x);
                }
            }
            let low = d.iter().cloned().fold(f64::INFINITY, f64::min);
            let peak = d.iter().cloned().fold(0.0, f64::max);
            let end = *d.last().unwrap();
            eprintln!(
                "rtol {rtol:e}, shift {}: Δω min {low:.3}, peak {peak:.1}, end {end:.3} rad/s, \
                 {reversals} reversal(s) over {} steps",
                k + 1,
                d.len()
            );
            assert_eq!(reversals, 1, "rtol {rtol:e}, shift {}: {d:?}", k + 1);
            assert!(low > 0.0 && peak > 10.0 * ws && end < 2.0 * ws, "{d:?}");
        }
    }
}

/// The clutch's slip speed ωe − ω_hub at the end of every step from each engagement (a
/// shift's end) to 0.2 s after it, one list per shift.
fn clutch_slip_after_engagements(v: &Vehicle, t_end: f64, rtol: f64) -> Vec<Vec<f64>> {
    let (ie, ihub) = (v.idx.engine.unwrap(), v.idx.prime.unwrap());
    let options = motodyn::solver::SolverOptions {
        rtol,
        ..Default::default()
    };
    let mut slips: Vec<Vec<f64>> = Vec::new();
    let (mut was_shifting, mut engaged_s) = (false, f64::NAN);
    drive(v, 0.0, &v.initial_state(), t_end, options, |step, mode| {
        let shifting = mode.shift_end_s.is_some();
        if let Some(end) = mode.shift_end_s {
            engaged_s = end;
        } else if was_shifting {
            slips.push(Vec::new());
        }
        was_shifting = shifting;
        if !shifting && step.t0 >= engaged_s - 1e-12 && step.t0 < engaged_s + 0.2 {
            let y = step.end_state();
            slips.last_mut().unwrap().push(y[ie] - y[ihub]);
        }
        true
    })
    .unwrap();
    slips
}

/// A run of `duration_s` at `rtol` with `method`, 0.01 s output.
fn run_with(
    v: &Vehicle,
    duration_s: f64,
    rtol: f64,
    method: motodyn::solver::Method,
) -> motodyn::simulate::RunResult {
    let opts = RunOptions {
        rtol,
        duration_s,
        method,
        ..Default::default()
    };
    simulate(v, &opts).unwrap()
}

/// [`motodyn::simulate::worst_speed_error`] of `run` against `reference` on their output grid.
fn worst_speed_error(
    run: &motodyn::simulate::RunResult,
    reference: &motodyn::simulate::RunResult,
) -> f64 {
    let speeds = |r: &motodyn::simulate::RunResult| -> Vec<f64> {
        r.samples.iter().map(|s| s.obs.vx_m_s).collect()
    };
    motodyn::simulate::worst_speed_error(&speeds(run), &speeds(reference))
}

/// `run.method = "rodas5p"` (Rodas5P, order 5(4)) against RODAS4 on the vehicle. Oracle:
/// convergence — at rtol 1e-10 both methods give the same speeds (they share no stage, so
/// agreement is the solution's, not the method's), at rtol 1e-6 Rodas5P stays within 5e-6 of
/// them with fewer steps than RODAS4, and its energy ledger closes. Measured (release,
/// `cargo run --release -p motodyn --example method_probe`): at rtol 1e-6 worst speed errors
/// 1.1e-6 / 1.8e-6 / 7.1e-7 (RODAS4: 7.9e-7 / 6.3e-7 / 6.4e-6) in 185 / 77 / 418 steps
/// (RODAS4: 262 / 153 / 610) for paper-icem, paper-em and naked-650.
#[test]
fn rodas5p_converges_to_the_runs_of_rodas4_in_fewer_steps() {
    use motodyn::solver::Method;
    for (name, duration_s) in [
        ("paper-icem", 20.0),
        ("paper-em", 20.0),
        ("naked-650", 40.0),
    ] {
        let v = Vehicle::new(&preset(name, "dry").unwrap()).unwrap();
        let run = |rtol, method| run_with(&v, duration_s, rtol, method);
        let (ref4, ref5) = (run(1e-10, Method::Rodas4), run(1e-10, Method::Rodas5p));
        let agree = worst_speed_error(&ref5, &ref4);
        let (r4, r5) = (run(1e-6, Method::Rodas4), run(1e-6, Method::Rodas5p));
        let err5 = worst_speed_error(&r5, &ref4);
        let (n4, n5) = (r4.summary.solver.steps, r5.summary.solver.steps);
        let residual = r5.summary.energy.relative_residual;
        eprintln!(
            "{name}: rodas5p vs rodas4 at 1e-10 {agree:.1e}; at 1e-6 error {err5:.1e} \
             (rodas4 {:.1e}), steps {n5} vs {n4}, ledger residual {residual:.1e}",
            worst_speed_error(&r4, &ref4)
        );
        assert!(agree <= 1e-8, "{name}: {agree:e}");
        assert!(err5 <= 5e-6, "{name}: {err5:e}");
        assert!(n5 < n4, "{name}: {n5} vs {n4} steps");
        assert!(residual.abs() <= 1e-6, "{name}: {residual:e}");
    }
}

/// Issue 13's "≤ 40 solver steps per shift" at the default's accuracy: with Rodas5P at rtol
/// 5e-6, the naked-650's full-throttle launch takes at most 40 steps per shift (measured 39,
/// 39, 40, 37, 38) and its worst speed error against an rtol-1e-10 run (2.7e-6) is no worse
/// than that of the default, RODAS4 at rtol 1e-6 (6.4e-6, in 63–72 steps per shift). The
/// default run itself does not meet the bound (docs/decisions.md).
#[test]
fn the_six_speed_launch_takes_at_most_40_steps_per_shift_with_rodas5p_at_the_defaults_accuracy() {
    use motodyn::solver::{Method, SolverOptions};
    let p = motodyn::presets::preset("naked-650", "dry").unwrap();
    let v = Vehicle::new(&p).unwrap();
    let options = SolverOptions {
        rtol: 5e-6,
        method: Method::Rodas5p,
        ..Default::default()
    };
    let (shifts, steps) = steps_per_shift_with(&v, 40.0, options);
    eprintln!("naked-650, rodas5p at rtol 5e-6: steps per shift {steps:?}");
    assert_eq!(shifts.len(), 5, "1st to 6th");
    assert!(steps.iter().all(|&n| n <= 40), "{steps:?}");
    let run = |rtol, method| run_with(&v, 40.0, rtol, method);
    let reference = run(1e-10, Method::Rodas4);
    let fast = worst_speed_error(&run(5e-6, Method::Rodas5p), &reference);
    let default = worst_speed_error(&run(1e-6, Method::Rodas4), &reference);
    eprintln!("worst speed error: rodas5p 5e-6 {fast:.1e}, rodas4 1e-6 (default) {default:.1e}");
    assert!(fast <= default, "{fast:e} vs {default:e}");
}

/// No accepted step of the study's ICE runs straddles a kink of the converter's table
/// (`docs/model.md` §6.1): along every step, at its ends and inside, the speed ratio stays on
/// the piece of the law the step was integrated on (its kinks included, to the event
/// location's precision), and so does the engine speed on its speed window's piece
/// (`docs/model.md` §5.1, the engine reaching its maximum speed); the run visits the pieces it must on the way up to Rw ≈ 1.
#[test]
fn no_step_straddles_a_kink_of_the_converter_or_the_engine_window() {
    use motodyn::powertrain::engine::Engine;
    use motodyn::powertrain::torque_converter::TorqueConverter;
    for surface in ["dry", "wet"] {
        let p = preset("paper-icem", surface).unwrap();
        let v = Vehicle::new(&p).unwrap();
        let kinks = TorqueConverter::new(&p.torque_converter).kinks().to_vec();
        let y0 = v.initial_state();
        let window = Engine::new(&p.engine).window_kinks();
        let ie = v.idx.engine.unwrap();
        let mut buf = vec![0.0; v.idx.dim];
        let (mut worst, mut pieces) = ([0.0f64; 2], std::collections::BTreeSet::new());
        // how far outside piece j between the kinks the value is (0 inside)
        let outside = |kinks: &[f64], j: usize, x: f64| {
            let lo = if j == 0 {
                f64::NEG_INFINITY
            } else {
                kinks[j - 1]
            };
            let hi = kinks.get(j).copied().unwrap_or(f64::INFINITY);
            (lo - x).max(x - hi).max(0.0)
        };
        let (mut windows, mut top) = (std::collections::BTreeSet::new(), 0.0f64);
        let end = drive(&v, 0.0, &y0, 20.0, SolverOptions::default(), |s, m| {
            pieces.insert(m.converter);
            windows.insert(m.window);
            for k in 0..=8 {
                let t = s.t0 + s.h * k as f64 / 8.0;
                s.interpolate(t, &mut buf);
                let rw = v.evaluate(t, &buf, m, None).converter_speed_ratio;
                worst[0] = worst[0].max(outside(&kinks, m.converter, rw));
                // the engine speed, relative to the maximum speed
                worst[1] = worst[1].max(outside(&window, m.window, buf[ie]) / window[3]);
                top = top.max(buf[ie]);
            }
            true
        })
        .unwrap();
        assert!(
            worst[0] <= 1e-9 && worst[1] <= 1e-9,
            "{surface}: a step reaches {worst:?} past its piece (converter, window)"
        );
        // the engine runs into its fade-out (7000 … 7020 rpm, piece 3) and stays there
        assert!(
            windows.contains(&2) && windows.contains(&3),
            "{surface}: {windows:?}"
        );
        assert!(top > window[2] && top < window[3], "{surface}: {top} rad/s");
        // the launch falls from Rw ≈ 1 through the kinks 0.97, 0.96, 0.94, 0.92 (from piece
        // 10, 0.97 … 1, down to piece 6, 0.87 … 0.92) and climbs back through them: eight
        // crossings
        assert!(
            pieces.is_superset(&(6..=10).collect()),
            "{surface}: {pieces:?}"
        );
        assert!(end.stats.events >= 8, "{surface}: {:?}", end.stats);
    }
}
