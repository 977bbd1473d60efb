//! The speed-following rider on drive cycles (docs/model.md §10.1): the trace followed inside
//! its band, the integral's anti-windup, the energy over a WMTC part.

use motodyn::chassis::tire::TireLaw;
use motodyn::cycle::CycleReport;
use motodyn::presets::preset;
use motodyn::rider::{FollowerParams, Rider, SpeedTrace};
use motodyn::simulate::{simulate, RunOptions, RunResult};
use motodyn::vehicle::{DriveLayout, ElectricDrive, ModelParams, Setup, Vehicle};

/// An electric motorcycle with the PMSM drive (the defaults' 35 kW machine), a 102 V battery.
pub fn electric_bike() -> ModelParams {
    let mut p = preset("paper-em", "dry").unwrap();
    p.electric_drive = ElectricDrive::Pmsm;
    p.layout = DriveLayout::Rear;
    p.gearbox.ratio = 1.0;
    p.differential.ratio = 4.0;
    p.body.mass_kg = 230.0;
    p.battery.nominal_voltage_v = 102.0;
    p.battery.second_point_voltage_v = 0.9583 * 102.0;
    p.battery.capacity_ah = 100.0;
    p.battery.initial_soc = 0.9;
    p.tire.rolling_resistance_coefficient = 0.015;
    p.initial_condition = motodyn::vehicle::InitialCondition::Rest;
    p
}

pub fn ride(p: &ModelParams, cycle: &str, rtol: f64) -> (Vehicle, RunResult) {
    ride_trace(p, SpeedTrace::builtin(cycle).unwrap(), None, rtol)
}

/// Ride `trace` on `route` (the parameters' uniform road without one), rows every 0.1 s.
pub fn ride_trace(
    p: &ModelParams,
    trace: SpeedTrace,
    route: Option<motodyn::road::Route>,
    rtol: f64,
) -> (Vehicle, RunResult) {
    let duration = trace.duration_s();
    let v = Vehicle::build(
        p,
        Setup {
            rider: Rider::follow(trace, FollowerParams::default()),
            route,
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
            output_interval_s: 0.1,
            ..Default::default()
        },
    )
    .unwrap();
    (v, r)
}

#[test]
fn an_electric_bike_follows_wmtc_part_1_inside_the_band_and_regenerates() {
    let p = electric_bike();
    let (v, r) = ride(&p, "wmtc-part1", 1e-6);
    let rep = CycleReport::from_run(&v, &r.samples, &r.summary).unwrap();
    eprintln!(
        "EM WMTC part 1: {} rows, {} outside, worst {:.2} km/h, rms {:.2} km/h, {:.1} Wh/km net ({:.1} drawn, {:.1} regenerated), range {:.0} km, steps {}",
        rep.rows,
        rep.rows_outside,
        rep.worst_speed_error_km_per_h,
        rep.rms_speed_error_km_per_h,
        rep.energy.net_wh_per_km,
        rep.energy.drawn_wh_per_km,
        rep.energy.regenerated_wh_per_km,
        rep.energy.range_km.unwrap(),
        r.summary.solver.steps
    );
    assert_eq!(rep.rows_outside, 0, "{:?}", rep.excursions);
    assert!((r.summary.distance_m - rep.trace_distance_m).abs() < 0.01 * rep.trace_distance_m);
    // regeneration: positive, and below the kinetic energy the decelerations removed
    // (½·m_eq·(v1² − v2²) summed over the decelerating rows)
    let e = &r.summary.energy;
    let removed: f64 = r
        .samples
        .windows(2)
        .map(|w| {
            let (a, b) = (w[0].obs.vx_m_s, w[1].obs.vx_m_s);
            if b < a {
                0.5 * v.mass_eq_kg * (a * a - b * b)
            } else {
                0.0
            }
        })
        .sum();
    eprintln!(
        "regenerated {:.0} J of {removed:.0} J removed by the decelerations",
        e.j(motodyn::vehicle::Entry::Regenerated)
    );
    assert!(
        e.j(motodyn::vehicle::Entry::Regenerated) > 0.0
            && e.j(motodyn::vehicle::Entry::Regenerated) < removed
    );
    assert!(e.relative_residual <= 1e-6, "{e:?}");
    // the SOC falls, and the range follows from the battery's energy and the net figure
    let (s0, s1) = (rep.energy.soc_start.unwrap(), rep.energy.soc_end.unwrap());
    assert!(s1 < s0);
    // the battery's energy against its closed form: with V(x) = V0·x/(a + β·x), a = 1 − β,
    // ∫₀¹ V dx = V0·(1/β + (a/β²)·ln a)
    let b = &p.battery;
    let (v0, v1, x1) = (
        b.nominal_voltage_v,
        b.second_point_voltage_v,
        b.second_point_soc,
    );
    let beta = (v1 - v0 * x1) / (v1 * (1.0 - x1));
    let a = 1.0 - beta;
    let wh = b.capacity_ah * v0 * (1.0 / beta + a / (beta * beta) * a.ln());
    let got = rep.energy.battery_energy_wh.unwrap();
    assert!((got - wh).abs() < 1e-8 * wh, "{got} vs {wh} Wh");
}

#[test]
fn the_tractive_energy_matches_an_independent_integration_of_the_road_load() {
    // contact-patch tractive energy ∫n·(Fxf + Fxr)·v dt from the rows, against the road load
    // integrated from the realised speed alone: Σ (m·Δv/Δt + ½·ρ·Cd·A·v² + m·g·sin θ)·v̄·Δt
    // (the body's own mass: the wheels' and the drive's inertias are on the hub side of the
    // contact patch). Flat road, no wind.
    let p = electric_bike();
    let (_, r) = ride(&p, "wmtc-part1", 1e-8);
    let b = &p.body;
    let k = 0.5 * b.air_density_kg_m3 * b.drag_coefficient * b.frontal_area_m2;
    let (mut tractive, mut load) = (0.0, 0.0);
    for w in r.samples.windows(2) {
        let (s0, s1) = (&w[0], &w[1]);
        let h = s1.t - s0.t;
        tractive += 0.5 * (s0.obs.traction_power_w + s1.obs.traction_power_w) * h;
        let (v0, v1) = (s0.obs.vx_m_s, s1.obs.vx_m_s);
        let vm = 0.5 * (v0 + v1);
        let drag = 0.5 * k * (v0 * v0 + v1 * v1);
        load += (b.mass_kg * (v1 - v0) / h + drag) * vm * h;
    }
    eprintln!("tractive {tractive:.0} J, road load {load:.0} J");
    assert!(
        (tractive - load).abs() <= 5e-3 * tractive.abs(),
        "{tractive} vs {load}"
    );
}
#[test]
fn a_six_speed_bike_follows_wmtc_part_1() {
    let p = crate::common::six_speed_cycle_bike();
    let (v, r) = ride(&p, "wmtc-part1", 1e-6);
    let f = v.rider.follower.as_ref().unwrap();
    let mut outside = Vec::new();
    for s in &r.samples {
        let (lo, hi) = f.trace.band(s.t, 2.0 / 3.6, 1.0);
        let v = s.obs.vx_m_s;
        if v < lo || v > hi {
            outside.push((s.t, v * 3.6, f.trace.speed_at(s.t) * 3.6, s.obs.gear));
        }
    }
    eprintln!(
        "six-speed WMTC part 1: {} outside, first {:?}, steps {}, source {:.0} J, residual {:.1e}",
        outside.len(),
        outside.iter().take(8).collect::<Vec<_>>(),
        r.summary.solver.steps,
        r.summary.energy.source_j,
        r.summary.energy.relative_residual
    );
    assert!(outside.is_empty());
}

#[test]
fn dry_wet_and_snow_differ_by_what_the_ledger_explains_entry_by_entry() {
    // the electric example with its tires' displacement width: the wet road's water film and
    // the snow's loose layer cost energy (docs/model.md §8.5), the snow's low grip makes the
    // rider hold back (traction limit, grip-capped regeneration and brakes)
    use motodyn::vehicle::Entry;
    let mut runs = Vec::new();
    for surface in ["dry", "wet", "snow"] {
        let mut p = crate::common::scenario_params("electric-35kw");
        p.surface = motodyn::road::Surface::named(surface).unwrap();
        let (v, r) = ride(&p, "wmtc-part1", 1e-8);
        let rep = CycleReport::from_run(&v, &r.samples, &r.summary).unwrap();
        // the rider never drives or brakes a wheel past the peak of its tire
        let (_, peak) = v.traction_slip[0];
        for s in r.samples.iter().filter(|s| s.obs.vx_m_s > 1.0) {
            assert!(
                s.obs.slip_rear.abs() < peak && s.obs.slip_front.abs() < peak,
                "{surface} t {}: slips {} {} against the peak {peak}",
                s.t,
                s.obs.slip_front,
                s.obs.slip_rear
            );
        }
        runs.push((surface, r, rep));
    }
    let (_, base, brep) = &runs[0];
    let end = |r: &RunResult, e: Entry| r.samples.last().unwrap().energy(e);
    for (surface, r, rep) in &runs[1..] {
        // the difference of the net source energy is the sum of the entries' differences and of
        // the stored energy's: nothing unexplained beyond the two runs' residuals
        let d_source = r.summary.energy.source_j - base.summary.energy.source_j;
        let mut explained = r.summary.energy.stored_change_j - base.summary.energy.stored_change_j;
        let mut parts = Vec::new();
        for &e in Entry::ALL.iter().filter(|e| e.is_loss()) {
            let d = end(r, e) - end(base, e);
            explained += d;
            if d != 0.0 {
                parts.push((e.name(), d.round()));
            }
        }
        let tol = 1e-6 * (r.summary.energy.source_j + base.summary.energy.source_j);
        eprintln!(
            "{surface} − dry: source {d_source:+.0} J, explained {explained:+.0} J, by entry {parts:?}, {:.2} vs {:.2} Wh/km, outside {:?}",
            rep.energy.net_wh_per_km,
            brep.energy.net_wh_per_km,
            rep.excursions.iter().map(|e| (e.start_s, e.cause)).collect::<Vec<_>>()
        );
        assert!(
            (d_source - explained).abs() <= tol,
            "{d_source} vs {explained}"
        );
        // a contaminated road costs more than the dry one, by more than its displacement
        // work alone would explain on snow (slip, friction brakes), and every excursion of the
        // snow run is the grip's
        assert_eq!(end(base, Entry::Contaminant), 0.0);
        assert!(end(r, Entry::Contaminant) > 0.0);
        assert!(rep.energy.net_wh_per_km > brep.energy.net_wh_per_km);
        assert!(rep
            .excursions
            .iter()
            .all(|e| e.cause == motodyn::cycle::Cause::Grip));
    }
    // the snow run's grip-limited intervals: the tolerance rules forgive those shorter than
    // 2 s (10 % of them at a 0.1 s row interval stand for their rows) and no other
    let snow_report = &runs[2].2;
    assert!(!snow_report.excursions.is_empty());
    for e in &snow_report.excursions {
        let long = e.end_s - e.start_s + 0.1 >= 2.0;
        assert_eq!(e.tolerated, !long, "{e:?}");
    }
    assert_eq!(
        snow_report.excursions_not_tolerated,
        snow_report
            .excursions
            .iter()
            .filter(|e| !e.tolerated)
            .count()
    );
    let (wet, snow) = (&runs[1].1, &runs[2].1);
    assert!(end(snow, Entry::Contaminant) > end(wet, Entry::Contaminant));
    assert!(end(snow, Entry::TireSlip) > end(base, Entry::TireSlip));
}

#[test]
fn a_flat_bsfc_map_gives_its_efficiency_and_per_revolution_fuel_its_integral() {
    use motodyn::powertrain::fuel::FuelModel;
    // full throttle, the engine's work always positive: with BSFC 250 g/kWh everywhere the fuel
    // energy is 0.25 kg/kWh × 43.2 MJ/kg = 3.0 times the work, efficiency 1/3
    let mut p = preset("paper-icem", "dry").unwrap();
    p.fuel.model = FuelModel::BsfcMap;
    p.fuel.bsfc_map_rpm = vec![500.0, 8000.0];
    p.fuel.bsfc_map_torque_n_m = vec![0.0, 400.0];
    p.fuel.bsfc_map_g_per_kwh = vec![250.0; 4];
    let r = simulate(&Vehicle::new(&p).unwrap(), &RunOptions::default()).unwrap();
    let e = &r.summary.energy;
    let eff = e.source_j / e.j(motodyn::vehicle::Entry::Fuel);
    eprintln!(
        "flat BSFC: efficiency {eff:.9}, residual {:.1e}",
        e.relative_residual
    );
    assert!((eff - 1.0 / 3.0).abs() < 1e-9, "{eff}");
    assert!(e.relative_residual <= 1e-6);
    // 5 mg per revolution: the fuel is 5 mg × ∫ωe dt/(2π), the engine speed integrated
    // independently from the rows (trapezoids on the 0.01 s grid)
    p.fuel.model = FuelModel::PerRevolution;
    p.fuel.per_revolution_mg = 5.0;
    p.fuel.bsfc_map_rpm.clear();
    p.fuel.bsfc_map_torque_n_m.clear();
    p.fuel.bsfc_map_g_per_kwh.clear();
    let r = simulate(
        &Vehicle::new(&p).unwrap(),
        &RunOptions {
            rtol: 1e-9,
            ..Default::default()
        },
    )
    .unwrap();
    let turns: f64 = r
        .samples
        .windows(2)
        .map(|w| 0.5 * (w[0].obs.prime_speed + w[1].obs.prime_speed) * (w[1].t - w[0].t))
        .sum::<f64>()
        / std::f64::consts::TAU;
    let kg = r.summary.energy.j(motodyn::vehicle::Entry::Fuel) / 43.2e6;
    eprintln!("per revolution: {kg:.6} kg against {:.6} kg", turns * 5e-6);
    assert!((kg - turns * 5e-6).abs() < 1e-4 * kg);
}

#[test]
fn the_hub_energy_is_the_tractive_energy_plus_slip_rolling_brakes_and_the_wheels_spin() {
    // per wheel: (Taxle − Tb − Tr − Tc − r·Fx)·ω = d(½Jw·ω²)/dt and r·Fx·ω = Fx·v + Fx·(r·ω − v),
    // so ∫ hub = traction + slip + rolling + displacement + brakes + Δ(½·n·Jw·Σω²) over the
    // cycle — the hub and the contact-patch work integrated as their own quadratures; the
    // six-speed bike on the wet road (its tires displace the water film)
    use motodyn::vehicle::Entry;
    let mut icem = crate::common::six_speed_cycle_bike();
    icem.surface = motodyn::road::Surface::named("wet").unwrap();
    for (label, p) in [("electric", electric_bike()), ("six-speed wet", icem)] {
        let (v, r) = ride(&p, "wmtc-part1", 1e-9);
        let (a, b) = (r.samples.first().unwrap(), r.samples.last().unwrap());
        let d = |e: Entry| b.energy(e) - a.energy(e);
        let spin = |s: &motodyn::simulate::Sample| {
            0.5 * v.body.n
                * v.tire.inertia_kg_m2
                * (s.obs.omega_front.powi(2) + s.obs.omega_rear.powi(2))
        };
        let rhs = d(Entry::Traction)
            + d(Entry::TireSlip)
            + d(Entry::RollingResistance)
            + d(Entry::Contaminant)
            + d(Entry::Brakes)
            + spin(b)
            - spin(a);
        let hub = d(Entry::WheelHub);
        eprintln!(
            "{label}: hub {hub:.1} J, traction {:.1} + slip {:.1} + rolling {:.1} + displacement {:.1} + brakes {:.1} J, relative gap {:.1e}",
            d(Entry::Traction),
            d(Entry::TireSlip),
            d(Entry::RollingResistance),
            d(Entry::Contaminant),
            d(Entry::Brakes),
            (hub - rhs).abs() / hub.abs()
        );
        assert!(
            (hub - rhs).abs() <= 1e-6 * hub.abs(),
            "{label}: {hub} vs {rhs}"
        );
    }
}

#[test]
fn a_trace_with_a_grade_column_rides_its_hills_where_the_road_has_them() {
    // 0 → 36 km/h in 10 s, then 36 km/h to 120 s; 4 % up from t = 20 s (150 m), 2 % down from
    // t = 60 s (550 m), level from t = 80 s (750 m). The work against the grade over the whole
    // run is m·g·Σ sin β·L over the two hills, whatever the rider's small lags: the ledger's
    // grade entry against that closed form
    let mut csv = String::from("time_s,speed_km_per_h,grade_percent\n");
    for t in 0..=120 {
        let v = if t < 10 { 3.6 * t as f64 } else { 36.0 };
        let g = match t {
            20..=59 => 4.0,
            60..=79 => -2.0,
            _ => 0.0,
        };
        csv.push_str(&format!("{t},{v},{g}\n"));
    }
    let trace = SpeedTrace::from_csv("hills", &csv).unwrap();
    let p = crate::common::scenario_params("electric-35kw");
    let route = trace
        .route(motodyn::road::RoadCondition::of(&p.surface))
        .unwrap();
    let starts: Vec<f64> = route.segments().iter().map(|s| s.start_m).collect();
    assert_eq!(starts.len(), 4);
    for (got, want) in starts[1..].iter().zip([150.0, 550.0, 750.0]) {
        assert!((got - want).abs() < 1e-9, "{starts:?}");
    }
    let (v, r) = ride_trace(&p, trace, Some(route), 1e-9);
    let m = p.body.mass_kg;
    let g = p.body.gravity_m_s2;
    let sin = |pct: f64| (pct / 100.0f64).atan().sin();
    let exact = m * g * (sin(4.0) * 400.0 + sin(-2.0) * 200.0);
    let got = r.summary.energy.j(motodyn::vehicle::Entry::Grade);
    let end = r.samples.last().unwrap().obs.x_m;
    eprintln!("grade work {got:.3} J against {exact:.3} J, at {end:.1} m");
    assert!(end > 800.0, "the bike must pass the last hill ({end} m)");
    assert!((got - exact).abs() <= 1e-6 * exact, "{got} vs {exact}");
    // and it follows the trace up and down the hills
    let rep = CycleReport::from_run(&v, &r.samples, &r.summary).unwrap();
    assert_eq!(rep.rows_outside, 0, "{:?}", rep.excursions);
}

#[test]
fn the_scooter_follows_the_three_wmtc_parts_except_where_its_power_ends() {
    // the realistic scooter-125 (sources in its file) inside the default band on parts 1 and 2;
    // on part 3 (to 111 km/h) it falls behind only where it is at full throttle: every interval
    // listed is below the band, power-limited and tolerated, and consistent with the envelope —
    // its speed there never exceeds the top speed of a full-throttle run and reaches it
    use motodyn::cycle::Cause;
    let p = preset("scooter-125", "dry").unwrap();
    let top = {
        let v = Vehicle::new(&p).unwrap();
        let r = simulate(
            &v,
            &RunOptions {
                duration_s: 120.0,
                ..Default::default()
            },
        )
        .unwrap();
        r.summary.max_speed_km_per_h
    };
    for part in ["wmtc-part1", "wmtc-part2", "wmtc-part3"] {
        let (v, r) = ride(&p, part, 1e-6);
        let rep = CycleReport::from_run(&v, &r.samples, &r.summary).unwrap();
        eprintln!(
            "scooter {part}: {} rows outside, {} intervals, {:.1} Wh/km, top speed {top:.2} km/h",
            rep.rows_outside,
            rep.excursions.len(),
            rep.energy.net_wh_per_km
        );
        if part != "wmtc-part3" {
            assert_eq!(rep.rows_outside, 0, "{part}: {:?}", rep.excursions);
            continue;
        }
        assert!(!rep.excursions.is_empty());
        let mut fastest: f64 = 0.0;
        for e in &rep.excursions {
            assert!(
                !e.above && e.cause == Cause::Power && e.tolerated,
                "{part}: {e:?}"
            );
            for s in r
                .samples
                .iter()
                .filter(|s| s.t >= e.start_s && s.t <= e.end_s)
            {
                let kmh = s.obs.vx_m_s * 3.6;
                assert!(kmh <= top + 0.5, "{part} t {}: {kmh} km/h above {top}", s.t);
                fastest = fastest.max(kmh);
            }
        }
        assert!(fastest >= 0.98 * top, "{fastest} vs the top speed {top}");
    }
}

#[test]
fn the_followers_kinks_are_the_trace_points_now_and_a_preview_ahead() {
    // a trace over time is linear between its points, so the commands, which read it at t and
    // at t + tp, have kinks at t_k and t_k − tp (hand values)
    use motodyn::rider::Follower;
    let csv = "time_s,speed_km_per_h\n0,0\n1,10\n2,20\n4,20\n";
    let follower = |tp: f64| Follower {
        trace: SpeedTrace::from_csv("kinks", csv).unwrap(),
        params: FollowerParams {
            preview_s: tp,
            ..FollowerParams::default()
        },
        max_decel_m_s2: None,
    };
    let f = follower(1.0);
    let cases = [
        (-0.5, Some(0.0)),
        (0.0, Some(1.0)),
        (0.25, Some(1.0)),
        (1.0, Some(2.0)),
        (2.0, Some(3.0)),
        (2.5, Some(3.0)),
        (3.0, Some(4.0)),
        (3.5, Some(4.0)),
        (4.0, None),
    ];
    for (t, want) in cases {
        assert_eq!(f.next_kink_after(t), want, "tp 1 s, after {t} s");
    }
    let f = follower(0.5);
    for (t, want) in [
        (0.0, Some(0.5)),
        (0.5, Some(1.0)),
        (1.0, Some(1.5)),
        (3.6, Some(4.0)),
    ] {
        assert_eq!(f.next_kink_after(t), want, "tp 0.5 s, after {t} s");
    }
    // a plan over distance has its kinks in position, not in time
    let mut g = follower(1.0);
    g.trace = SpeedTrace::along_distance("plan", &[(0.0, 5.0), (100.0, 10.0)]).unwrap();
    assert_eq!(g.next_kink_after(0.0), None);
}

#[test]
fn no_step_straddles_a_kink_of_the_followed_trace_and_the_speed_converges() {
    // the integration restarts at every point of the trace (now and a preview ahead), as at
    // the end of an input ramp: no step of the solver crosses one, and the speed at rtol 1e-6
    // is within 1e-5 of an rtol-1e-10 run (docs/performance.md's measure; it was 1.2e-5 to
    // 1.6e-5 for the three realistic presets when the steps crossed the kinks)
    for name in ["e-scooter-31kw", "scooter-125"] {
        let p = preset(name, "dry").unwrap();
        let (v, coarse) = ride(&p, "wmtc-part1", 1e-6);
        let (_, fine) = ride(&p, "wmtc-part1", 1e-10);
        let f = v.rider.follower.as_ref().unwrap();
        let kinks: Vec<f64> = f
            .trace
            .points()
            .flat_map(|(t, _)| [t, t - f.params.preview_s])
            .collect();
        let opts = RunOptions {
            duration_s: f.trace.duration_s(),
            ..Default::default()
        };
        let mut steps = 0;
        motodyn::simulate::drive(
            &v,
            0.0,
            &v.initial_state(),
            opts.duration_s,
            opts.solver_options(),
            |s, _| {
                steps += 1;
                let inside = kinks
                    .iter()
                    .find(|&&k| k > s.t0 + 1e-12 && k < s.t1() - 1e-12);
                assert!(
                    inside.is_none(),
                    "{name}: the step {} + {} s crosses the kink at {inside:?} s",
                    s.t0,
                    s.h
                );
                true
            },
        )
        .unwrap();
        assert!(steps > 600, "{name}: {steps} steps");
        let speeds = |r: &RunResult| r.samples.iter().map(|s| s.obs.vx_m_s).collect::<Vec<_>>();
        let err = motodyn::simulate::worst_speed_error(&speeds(&coarse), &speeds(&fine));
        eprintln!("{name}: {steps} steps, speed error {err:.2e}");
        assert!(err < 1e-5, "{name}: speed error {err:e}");
    }
}

#[test]
fn the_naked_650_shifts_up_on_its_throttle_line_along_wmtc_part_1() {
    // the preset's upshift line: 3500 rpm at closed throttle to 9500 rpm at full throttle
    // (docs/model.md §7); a rider following the urban part shifts up at part throttle, where
    // the one full-throttle speed kept him in first gear for the whole part (7200 rpm at
    // 57 km/h)
    let p = preset("naked-650", "dry").unwrap();
    let (v, r) = ride(&p, "wmtc-part1", 1e-6);
    let gb = v.gearbox.unwrap();
    let upshifts = upshifts_on_the_line(&v, r.summary.duration_s);
    let top = upshifts.iter().map(|s| s.3 + 1).max().unwrap_or(1);
    eprintln!(
        "{} upshifts, top gear {top}, first {:?}",
        upshifts.len(),
        &upshifts[..upshifts.len().min(4)]
    );
    assert!(top >= 3 && upshifts.len() >= 6, "{upshifts:?}");
    // still inside the band, and the engine far from its full-throttle upshift speed
    let rep = CycleReport::from_run(&v, &r.samples, &r.summary).unwrap();
    assert_eq!(rep.rows_outside, 0);
    let w_max = r
        .samples
        .iter()
        .map(|s| s.obs.prime_speed)
        .fold(0.0, f64::max);
    assert!(
        w_max < 0.7 * gb.omega_up,
        "{} rpm",
        motodyn::units::rad_s_to_rpm(w_max)
    );
    // at lower engine speeds and higher loads the engine burns less per km than in first gear
    let mut first = p.clone();
    first.transmission.part_throttle_upshift_rpm = 0.0;
    let (vf, rf) = ride(&first, "wmtc-part1", 1e-6);
    let repf = CycleReport::from_run(&vf, &rf.samples, &rf.summary).unwrap();
    let (l, lf) = (
        rep.energy.fuel_l_per_100km.unwrap(),
        repf.energy.fuel_l_per_100km.unwrap(),
    );
    eprintln!("{l:.3} L/100 km shifting, {lf:.3} in first gear");
    assert!(rf.samples.iter().all(|s| s.obs.gear <= 1.0));
    assert!(l < 0.95 * lf, "{l} vs {lf} L/100 km");
}

#[test]
fn without_a_throttle_lag_the_upshift_line_reads_the_riders_command() {
    // the test bike's engine with no throttle lag: the throttle is the follower's command, a
    // function of the state, and the event functions of the bisection come from the whole
    // evaluation (Vehicle::events)
    let mut p = crate::common::six_speed_cycle_bike();
    p.engine.throttle_time_constant_s = 0.0;
    p.transmission.part_throttle_upshift_rpm = 3000.0;
    let (v, r) = ride(&p, "wmtc-part1", 1e-6);
    assert!(v.idx.throttle.is_none());
    let upshifts = upshifts_on_the_line(&v, r.summary.duration_s);
    eprintln!(
        "{} upshifts: {:?}",
        upshifts.len(),
        &upshifts[..upshifts.len().min(4)]
    );
    assert!(upshifts.len() >= 6, "{upshifts:?}");
}

/// Every upshift of a ride of `v` (time, engine speed, throttle, new gear index), each checked
/// to lie on the gearbox's upshift line at the throttle the engine saw (to 1e-6), below its
/// full-throttle end (a cycle never asks for full throttle at an upshift).
fn upshifts_on_the_line(v: &Vehicle, duration_s: f64) -> Vec<(f64, f64, f64, usize)> {
    let gb = v.gearbox.unwrap();
    let ie = v.idx.engine.unwrap();
    let mut upshifts = Vec::new();
    let (mut gear, mut was_shifting) = (0, false);
    motodyn::simulate::drive(
        v,
        0.0,
        &v.initial_state(),
        duration_s,
        RunOptions::default().solver_options(),
        |step, mode| {
            let shifting = mode.shift_end_s.is_some();
            if shifting && !was_shifting && mode.gear > gear {
                // the throttle at the event, in the gear being left
                let y = step.start_state();
                let before = motodyn::vehicle::Mode {
                    gear,
                    shift_end_s: None,
                    ..*mode
                };
                let u = motodyn::simulate::sample(v, step.t0, y, &before)
                    .obs
                    .throttle;
                upshifts.push((step.t0, y[ie], u, mode.gear));
            }
            if !shifting {
                gear = mode.gear;
            }
            was_shifting = shifting;
            true
        },
    )
    .unwrap();
    for &(t, w, u, g) in &upshifts {
        let line = gb.upshift_speed(u);
        assert!(
            (w - line).abs() < 1e-6 * line,
            "upshift to gear {} at {t} s: {w} rad/s at throttle {u}, the line {line}",
            g + 1
        );
        assert!(line < 0.999 * gb.omega_up, "throttle {u} at {t} s");
    }
    upshifts
}

#[test]
fn a_trace_files_problems_are_placed_at_their_line_and_cell() {
    let problem = |text: &str| SpeedTrace::from_csv("t.csv", text).unwrap_err().0;
    // the columns counted by hand in each text; a blank line counts (it was skipped in the
    // count before, so the lines after it were named one too early)
    for (text, message) in [
        (
            "time_s,speed_km_per_h\n0,0\n1,abc\n",
            "t.csv:3:3: speed_km_per_h = `abc`: expected a number",
        ),
        (
            "time_s,speed_km_per_h\n0,0\n\n1,10\n1,20\n",
            "t.csv:5:1: time_s = 1: expected a time after the previous row's 1",
        ),
        (
            "time_s,speed_km_per_h,grade_percent\n0,0,0\n10, 20,  130\n",
            "t.csv:3:8: grade_percent = 130: expected a grade in [-100, 100] % (45°)",
        ),
        (
            "time_s,speed_km_per_h\n1,0\n2,5\n",
            "t.csv:2:1: time_s = 1: the trace must start at 0 s",
        ),
        (
            "time_s,speed_km_per_h,slope\n0,0,1\n",
            "t.csv:1:23: unknown column `slope`: expected time_s, speed_km_per_h and optionally grade_percent",
        ),
        (
            "\"time_s\",speed_km_per_h\n0,0\n1,\"600\"\n",
            "t.csv:3:3: speed_km_per_h = 600: expected a speed in [0, 500]",
        ),
    ] {
        assert_eq!(problem(text), message, "{text}");
    }
}

/// 30 km/h up a 5 % climb, a stop of 15 s on it (30 to 45 s), and away again, ridden by the
/// naked-650 (lever clutch), the scooter-125 (centrifugal clutch, CVT) and the e-scooter-31kw.
fn hill_rides() -> Vec<(&'static str, Vehicle, RunResult)> {
    let trace = SpeedTrace::from_csv(
        "hill",
        "time_s,speed_km_per_h,grade_percent\n0,0,5\n10,30,5\n20,30,5\n30,0,5\n45,0,5\n55,30,5\n60,30,5\n",
    )
    .unwrap();
    ["naked-650", "e-scooter-31kw", "scooter-125"]
        .into_iter()
        .map(|name| {
            let p = preset(name, "dry").unwrap();
            let road = trace.route(motodyn::road::RoadCondition::of(&p.surface));
            let (v, r) = ride_trace(&p, trace.clone(), road, 1e-6);
            (name, v, r)
        })
        .collect()
}

/// The rows of `r` in `[t0, t1)`, how far the machine rolled back over them from the first
/// (m) and its slowest speed there (m/s).
fn roll_back(r: &RunResult, t0: f64, t1: f64) -> (Vec<&motodyn::simulate::Sample>, f64, f64) {
    let rows: Vec<_> = r
        .samples
        .iter()
        .filter(|s| (t0..t1).contains(&s.t))
        .collect();
    let back = rows[0].obs.x_m - rows.iter().map(|s| s.obs.x_m).fold(f64::MAX, f64::min);
    let slowest = rows.iter().map(|s| s.obs.vx_m_s).fold(f64::MAX, f64::min);
    (rows, back, slowest)
}

#[test]
fn a_rider_stopped_on_a_climb_holds_the_machine_on_the_brakes() {
    // stopped, the rider holds the brakes (before, he coasted and the naked-650 rolled back
    // 28 m at up to 14 km/h); the brakes' regularised friction (hold speed 0.05 rad/s) lets it
    // creep by millimetres
    for (name, v, r) in hill_rides() {
        let at = |t: f64| r.samples.iter().find(|s| s.t >= t - 1e-9).unwrap();
        let (stopped, back, slowest) = roll_back(&r, 31.0, 44.0);
        eprintln!(
            "{name}: rolled back {back:.4} m, at {:.4} km/h at most",
            -slowest * 3.6
        );
        assert!(back < 0.05, "{name}: rolled back {back} m while stopped");
        assert!(slowest > -0.01, "{name}: {slowest} m/s while stopped");
        // held by the brakes, not by the throttle
        assert!(
            stopped.iter().all(|s| s.obs.inputs.throttle == 0.0),
            "{name}"
        );
        assert!(at(40.0).obs.inputs.brake_front > 0.0, "{name}");
        // and every excursion of the ride is tolerated
        let rep = CycleReport::from_run(&v, &r.samples, &r.summary).unwrap();
        assert_eq!(
            rep.excursions_not_tolerated, 0,
            "{name}: {:?}",
            rep.excursions
        );
    }
}

#[test]
fn a_hill_start_keeps_the_rear_brake_until_the_drive_pulls() {
    // away from the stop (45 s on): the rider keeps the rear brake on until the clutch or the
    // converter pulls the machine up the climb, as a rider does; before, he let go when the
    // trace left the stop and the naked-650 rolled back
    for (name, _, r) in hill_rides() {
        let (launch, back, slowest) = roll_back(&r, 44.0, 50.0);
        let braked = launch
            .iter()
            .filter(|s| s.t > 45.0 && s.obs.inputs.brake_rear > 0.0 && s.obs.inputs.throttle > 0.0)
            .count();
        eprintln!(
            "{name}: rolled back {back:.4} m, at {:.4} km/h at most, {braked} rows braked with throttle",
            -slowest * 3.6
        );
        // the brakes' regularised hold creeps at ≈ 4 mm/s (the stop test's bound): a few
        // millimetres over the second or two the clutch takes to bite; before, 0.24 m at
        // 1.1 km/h (naked-650)
        assert!(
            back < 0.02,
            "{name}: rolled back {back} m on the hill start"
        );
        assert!(slowest > -0.01, "{name}: {slowest} m/s on the hill start");
        if name == "naked-650" {
            // held by the rear brake while the throttle revs the engine to the clutch's bite
            assert!(
                braked > 0,
                "{name}: no rear brake with the throttle on the hill start"
            );
        }
    }
}
