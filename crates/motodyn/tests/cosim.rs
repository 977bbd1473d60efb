//! Co-simulation (`docs/model.md` §19): the vehicle stepped from outside matches the same
//! vehicle run in one piece, inputs held over each communication step act as the schedule's
//! phases, and the inputs, parameters and outputs an importer sees.

use motodyn::cosim::{CoInputs, CoSimulation, Interface, OutputSource, ParamValue};
use motodyn::scenario::{self, Scenario};
use motodyn::simulate::{simulate, EnergyBalance, Sample};

fn paper(overrides: &[&str]) -> Scenario {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    scenario::from_preset("paper-icem", &o).unwrap()
}

/// Step `co` to `t_end` in steps of `h`, with `inputs(t)` held over each; the samples at the
/// communication points.
fn stepped(
    co: &mut CoSimulation,
    h: f64,
    t_end: f64,
    inputs: impl Fn(f64) -> CoInputs,
) -> Vec<Sample> {
    let mut out = vec![*co.now()];
    let n = (t_end / h).round() as usize;
    for k in 0..n {
        co.set_inputs(inputs(k as f64 * h)).unwrap();
        co.step(h).unwrap();
        out.push(*co.now());
    }
    out
}

/// Largest `|a − b| / max(|b|, floor)` of the speed after `after_s`.
fn worst_speed(a: &[Sample], b: &[Sample], after_s: f64, floor: f64) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .filter(|(x, _)| x.t > after_s)
        .map(|(x, y)| {
            assert!((x.t - y.t).abs() < 1e-9, "{} vs {}", x.t, y.t);
            (x.obs.vx_m_s - y.obs.vx_m_s).abs() / y.obs.vx_m_s.abs().max(floor)
        })
        .fold(0.0, f64::max)
}

#[test]
fn stepped_full_throttle_run_is_the_run_in_one_piece() {
    let sc = paper(&["run.rtol=1e-10"]);
    let whole = simulate(&sc.vehicle().unwrap(), &sc.run).unwrap();
    let mut co = CoSimulation::new(&sc).unwrap();
    let start = co.inputs();
    assert_eq!(start.throttle, 1.0);
    let steps = stepped(&mut co, 0.01, 20.0, |_| start);
    let worst = worst_speed(&steps, &whole.samples, 0.5, 1e-3);
    assert!(worst < 1e-7, "worst relative speed difference {worst:e}");
    // the ledger closes over the stepped run as over the whole one
    let b = EnergyBalance::between(&steps[0], steps.last().unwrap());
    let w = EnergyBalance::between(&whole.samples[0], whole.samples.last().unwrap());
    assert!(b.relative_residual < 1e-8, "{b:?}");
    assert!((b.source_j - w.source_j).abs() < 1e-7 * w.source_j);
}

/// The integration method is the scenario's (`run.method`, fixed when an FMU is exported with
/// `--method`): stepped with Rodas5P, the run is Rodas5P's run in one piece, and over 1 s
/// communication steps at rtol 1e-6 it takes fewer solver steps than RODAS4 (measured 212
/// against 292; 185 against 262 in one piece, docs/performance.md).
#[test]
fn the_stepped_run_integrates_with_the_scenarios_method() {
    let sc = paper(&["run.rtol=1e-10", "run.method=\"rodas5p\""]);
    let whole = simulate(&sc.vehicle().unwrap(), &sc.run).unwrap();
    let mut co = CoSimulation::new(&sc).unwrap();
    let start = co.inputs();
    let steps = stepped(&mut co, 0.01, 20.0, |_| start);
    let worst = worst_speed(&steps, &whole.samples, 0.5, 1e-3);
    assert!(worst < 1e-7, "worst relative speed difference {worst:e}");
    let solver_steps = |method: &str| {
        let sc = paper(&[&format!("run.method=\"{method}\"")]);
        let mut co = CoSimulation::new(&sc).unwrap();
        let start = co.inputs();
        stepped(&mut co, 1.0, 20.0, |_| start);
        co.stats().steps
    };
    let (n4, n5) = (solver_steps("rodas4"), solver_steps("rodas5p"));
    eprintln!("1 s communication steps: {n4} RODAS4 steps, {n5} Rodas5P steps");
    assert!(n5 < n4, "{n5} vs {n4}");
}

#[test]
fn inputs_held_over_steps_act_as_the_schedules_phases() {
    // throttle off and both brakes full at 10 s, drive connected: a schedule of two phases
    let text = "format = 2\npreset = \"paper-icem\"\n[run]\nrtol = 1e-10\n\
                [[rider.phase]]\nthrottle = 1.0\n\
                [[rider.phase]]\nstart_s = 10.0\nthrottle = 0.0\nbrake_front = 1.0\nbrake_rear = 1.0\n";
    let sched = scenario::parse(text, &[]).unwrap();
    let whole = simulate(&sched.vehicle().unwrap(), &sched.run).unwrap();
    let sc = paper(&["run.rtol=1e-10"]);
    let mut co = CoSimulation::new(&sc).unwrap();
    let start = co.inputs();
    let steps = stepped(&mut co, 0.01, 20.0, |t| {
        if t < 10.0 - 1e-9 {
            start
        } else {
            CoInputs {
                throttle: 0.0,
                brake_front: 1.0,
                brake_rear: 1.0,
                ..start
            }
        }
    });
    // relative to the speed, or to 1 km/h once the bike has stopped (it then creeps at a few
    // mm/h against the brakes, where a relative difference means nothing)
    let worst = worst_speed(&steps, &whole.samples, 0.5, 1.0 / 3.6);
    assert!(worst < 1e-7, "worst relative speed difference {worst:e}");
    let stop = steps
        .iter()
        .find(|s| s.t > 10.0 && s.obs.vx_m_s < 0.1)
        .unwrap();
    assert!(stop.t < 15.0, "stopped at {} s", stop.t);
}

#[test]
fn grade_and_friction_inputs_are_the_roads_grade_and_friction() {
    // a 5 % grade from the start is the scenario's grade_deg = atan(0.05)
    let deg = 0.05f64.atan().to_degrees();
    let graded = paper(&["run.rtol=1e-9", &format!("body.grade_deg={deg:?}")]);
    let whole = simulate(&graded.vehicle().unwrap(), &graded.run).unwrap();
    let mut co = CoSimulation::new(&paper(&["run.rtol=1e-9"])).unwrap();
    let start = CoInputs {
        grade_percent: 5.0,
        ..co.inputs()
    };
    let steps = stepped(&mut co, 0.05, 20.0, |_| start);
    let every_fifth: Vec<Sample> = whole.samples.iter().step_by(5).copied().collect();
    assert!(worst_speed(&steps, &every_fifth, 0.5, 1e-3) < 1e-6);
    // a friction scale λμ is the scenario's surface with d scaled by it (μ = D·sin(…))
    let scaled = paper(&["run.rtol=1e-9", "surface.d=0.6"]);
    let whole = simulate(&scaled.vehicle().unwrap(), &scaled.run).unwrap();
    let mut co = CoSimulation::new(&paper(&["run.rtol=1e-9"])).unwrap();
    let start = CoInputs {
        friction_scale: 0.6,
        ..co.inputs()
    };
    let steps = stepped(&mut co, 0.05, 20.0, |_| start);
    let every_fifth: Vec<Sample> = whole.samples.iter().step_by(5).copied().collect();
    assert!(worst_speed(&steps, &every_fifth, 0.5, 1e-3) < 1e-6);
}

#[test]
fn inputs_out_of_range_and_scenarios_with_their_own_rider_are_refused() {
    let mut co = CoSimulation::new(&paper(&[])).unwrap();
    let e = co
        .set_inputs(CoInputs {
            throttle: 1.5,
            ..co.inputs()
        })
        .unwrap_err();
    assert_eq!(e, "throttle_command = 1.5: expected a number in [0, 1]");
    let e = co
        .set_inputs(CoInputs {
            friction_scale: f64::NAN,
            ..co.inputs()
        })
        .unwrap_err();
    assert!(e.starts_with("friction_scale = NaN: expected"), "{e}");
    assert!(co.step(0.0).is_err() && co.step(f64::NAN).is_err());
    let text = "format = 2\npreset = \"paper-icem\"\n[[rider.phase]]\nthrottle = 0.5\n";
    let e = CoSimulation::new(&scenario::parse(text, &[]).unwrap()).unwrap_err();
    assert!(e.to_string().contains("rider"), "{e}");
}

#[test]
fn the_interface_lists_inputs_outputs_and_numeric_keys() {
    let sc = paper(&[]);
    let i = Interface::of(&sc).unwrap();
    let names: Vec<&str> = i.outputs.iter().map(|o| o.name.as_str()).collect();
    for n in [
        "speed_km_per_h",
        "wheel_speed_front_rad_per_s",
        "slip_rear",
        "normal_load_front_n",
        "force_rear_n",
        "engine_speed_rpm",
        "engine_torque_n_m",
        "energy.source_j",
        "energy.brakes_j",
    ] {
        assert!(names.contains(&n), "{n} missing from {names:?}");
    }
    assert!(!names.contains(&"time_s") && !names.contains(&"lift_off"));
    // the commands are inputs, not outputs; the engine's lagged throttle is an output
    assert!(names.contains(&"throttle") && !names.contains(&"throttle_command"));
    let mass = i
        .parameters
        .iter()
        .find(|(k, _)| k == "body.mass_kg")
        .unwrap();
    assert_eq!(mass.1, ParamValue::Real(165.0));
    assert!(i
        .parameters
        .iter()
        .any(|(k, v)| k == "run.max_steps" && matches!(v, ParamValue::Integer(_))));
    for gone in [
        "throttle",
        "body.grade_deg",
        "run.duration_s",
        "follower.preview_s",
    ] {
        assert!(i.parameters.iter().all(|(k, _)| k != gone), "{gone}");
    }
    // every parameter can be set back to its value as an override
    let overrides: Vec<String> = i
        .parameters
        .iter()
        .map(|(k, v)| motodyn::cosim::override_text(k, v))
        .collect();
    let again = scenario::from_preset("paper-icem", &overrides).unwrap();
    assert_eq!(again.params, sc.params);
    // the output's value is the sample's
    let co = CoSimulation::new(&sc).unwrap();
    let speed = i
        .outputs
        .iter()
        .find(|o| o.name == "speed_km_per_h")
        .unwrap();
    assert!(matches!(speed.source, OutputSource::Channel(_)));
    assert_eq!(speed.source.value(co.now()), 0.0);
}

/// The bits of everything observable now: the state saved and the speed and engine outputs.
fn observed(co: &CoSimulation) -> (motodyn::cosim::CoState, [u64; 3]) {
    let s = co.now();
    (
        co.save(),
        [
            s.obs.vx_m_s.to_bits(),
            s.obs.slip_rear.to_bits(),
            s.t.to_bits(),
        ],
    )
}

#[test]
fn a_state_restored_in_a_fresh_co_simulation_continues_bit_for_bit() {
    // the six-speed bike: the mode carries its gear (and a shift under way) across the save
    let sc = scenario::from_preset("naked-650", &[]).unwrap();
    let mut a = CoSimulation::new(&sc).unwrap();
    let full = a.inputs();
    stepped(&mut a, 0.05, 4.0, |_| full);
    let saved = a.save();
    assert!(saved.mode.gear >= 1, "in gear {}", saved.mode.gear + 1);
    // the same from here: a new grade and grip, then the brakes
    let after = |t: f64| CoInputs {
        grade_percent: 4.0,
        friction_scale: 0.7,
        throttle: if t < 1.0 { 1.0 } else { 0.0 },
        brake_front: if t < 1.0 { 0.0 } else { 0.6 },
        ..full
    };
    let go_on = |co: &mut CoSimulation| {
        let mut seen = Vec::new();
        for k in 0..40 {
            co.set_inputs(after(k as f64 * 0.05)).unwrap();
            co.step(0.05).unwrap();
            seen.push(observed(co));
        }
        seen
    };
    let first = go_on(&mut a);
    // the original rolled back, and a co-simulation built afresh from the scenario
    a.restore(&saved).unwrap();
    assert_eq!(a.save(), saved);
    let again = go_on(&mut a);
    let mut b = CoSimulation::new(&sc).unwrap();
    b.restore(&saved).unwrap();
    let fresh = go_on(&mut b);
    assert_eq!(first, again);
    assert_eq!(first, fresh);
    // the ride did change in those 2 s: braked on a wet hill
    let (end, _) = first.last().unwrap();
    assert!(end.y != saved.y && end.t > saved.t + 1.99);
}

#[test]
fn a_state_from_another_vehicle_or_out_of_range_is_refused_with_the_reason() {
    let mut icem = CoSimulation::new(&paper(&[])).unwrap();
    let em = CoSimulation::new(&scenario::from_preset("paper-em", &[]).unwrap()).unwrap();
    let e = icem.restore(&em.save()).unwrap_err();
    assert!(e.contains("saved from a vehicle of other states"), "{e}");
    let good = icem.save();
    let before = observed(&icem);
    type Spoil = fn(&mut motodyn::cosim::CoState);
    let cases: [(Spoil, &str); 5] = [
        (|s| s.y[0] = f64::NAN, "state value 0 is NaN"),
        (|s| s.mode.gear = 3, "mode gear 4 (this vehicle has 1)"),
        (|s| s.next_step_s = 0.0, "the step > 0"),
        (|s| s.inputs.throttle = 2.0, "throttle_command = 2"),
        (|s| s.rtol = 1.0, "tolerance 1"),
    ];
    for (spoil, why) in cases {
        let mut bad = good.clone();
        spoil(&mut bad);
        let e = icem.restore(&bad).unwrap_err();
        assert!(e.contains(why), "{e}");
        // nothing of a refused state is taken
        assert_eq!(observed(&icem), before);
    }
}

/// The six-speed bike (naked-650) at rtol 1e-10: the one-piece run of the rider schedule whose
/// `[[rider.phase]]` tables are `phases` (12 s), and a co-simulation of the preset, which has
/// input `input` of the interface ([`six_speed`]).
fn six_speed_against(phases: &str, input: usize) -> (motodyn::simulate::RunResult, CoSimulation) {
    let text = format!(
        "format = 2\npreset = \"naked-650\"\n[run]\nrtol = 1e-10\nduration_s = 12.0\n{phases}"
    );
    let schedule = scenario::parse(&text, &[]).unwrap();
    let whole = simulate(&schedule.vehicle().unwrap(), &schedule.run).unwrap();
    (whole, six_speed(input))
}

/// A co-simulation of the six-speed bike (naked-650) at rtol 1e-10, which has input `input`.
fn six_speed(input: usize) -> CoSimulation {
    let sc = scenario::from_preset("naked-650", &["run.rtol=1e-10".into()]).unwrap();
    assert!(Interface::of(&sc).unwrap().inputs.contains(&input));
    CoSimulation::new(&sc).unwrap()
}

/// How many rows of `a` are in another gear than the same rows of `b`.
fn rows_in_another_gear(a: &[Sample], b: &[Sample]) -> usize {
    a.iter()
        .zip(b)
        .filter(|(x, y)| x.obs.gear != y.obs.gear)
        .count()
}

#[test]
fn a_gear_command_shifts_as_a_riders_phase_gear_and_zero_gives_the_schedule_back() {
    // the six-speed bike: first to 3 s, second to 6 s, third to 9 s, then back to second at
    // part throttle; the rider's schedule with those gears is the one-piece reference
    let (whole, mut co) = six_speed_against(
        "[[rider.phase]]\nthrottle = 1.0\ngear = 1\n\
         [[rider.phase]]\nstart_s = 3.0\nthrottle = 1.0\ngear = 2\n\
         [[rider.phase]]\nstart_s = 6.0\nthrottle = 1.0\ngear = 3\n\
         [[rider.phase]]\nstart_s = 9.0\nthrottle = 0.3\ngear = 2\n",
        motodyn::cosim::GEAR_INPUT,
    );
    let start = co.inputs();
    let steps = stepped(&mut co, 0.01, 12.0, |t| {
        let (gear, throttle) = match t {
            t if t < 3.0 - 1e-9 => (1.0, 1.0),
            t if t < 6.0 - 1e-9 => (2.0, 1.0),
            t if t < 9.0 - 1e-9 => (3.0, 1.0),
            _ => (2.0, 0.3),
        };
        CoInputs {
            gear,
            throttle,
            ..start
        }
    });
    let worst = worst_speed(&steps, &whole.samples, 0.5, 1.0 / 3.6);
    // measured 4.5e-11
    assert!(worst < 1e-9, "worst relative speed difference {worst:e}");
    // the gear engaged (0 during a shift) is the schedule's at every row but perhaps a few
    // whose time falls on a shift's start, which the two place 1e-15 s apart (measured: none)
    let differ = rows_in_another_gear(&steps, &whole.samples);
    assert!(differ <= 4, "{differ} rows in another gear");
    let gears: Vec<f64> = [2.9, 4.0, 7.0, 11.0]
        .iter()
        .map(|&t| steps[(t / 0.01) as usize].obs.gear)
        .collect();
    assert_eq!(gears, [1.0, 2.0, 3.0, 2.0]);
    // back to 0: the schedule shifts again (up, at full throttle, from second gear)
    let mut co = six_speed(motodyn::cosim::GEAR_INPUT);
    let held = stepped(&mut co, 0.05, 6.0, |_| CoInputs { gear: 2.0, ..start });
    assert!(held
        .iter()
        .all(|s| s.t < 0.2 || s.obs.gear == 2.0 || s.obs.gear == 0.0));
    let free = stepped(&mut co, 0.05, 4.0, |_| start);
    assert!(
        free.last().unwrap().obs.gear > 2.0,
        "the schedule took over"
    );
}

#[test]
fn a_gear_command_is_a_gear_of_the_gearbox_or_zero() {
    assert!(!Interface::of(&paper(&[]))
        .unwrap()
        .inputs
        .contains(&motodyn::cosim::GEAR_INPUT));
    let six = scenario::from_preset("naked-650", &[]).unwrap();
    for (sc, gear, why) in [
        (
            &six,
            7.0,
            "gear_command = 7: expected 0 (the shift schedule) or a gear from 1 to 6",
        ),
        (&six, 1.5, "gear_command = 1.5: expected a whole number"),
        (&six, 9.0, "gear_command = 9: expected a number in [0, 8]"),
        (
            &paper(&[]),
            1.0,
            "gear_command = 1: expected 0 (this vehicle has no gearbox)",
        ),
    ] {
        let mut co = CoSimulation::new(sc).unwrap();
        let e = co
            .set_inputs(CoInputs {
                gear,
                ..co.inputs()
            })
            .unwrap_err();
        assert!(e.starts_with(why), "{e}");
        assert_eq!(co.inputs().gear, 0.0, "the input held stays");
    }
}

/// The clutch lever (`clutch_command`): pulled in fully it is a rider phase with the drive
/// disconnected, let out again it is a phase with the drive connected. The six-speed bike at
/// full throttle to 4 s; throttle closed, the lever pulled and the brakes on to 8 s; the lever
/// let out at part throttle to 12 s. The one-piece reference is the rider schedule of those
/// three phases.
#[test]
fn a_pulled_clutch_lever_is_a_phase_with_the_drive_disconnected() {
    let (whole, mut co) = six_speed_against(
        "[[rider.phase]]\nthrottle = 1.0\n\
         [[rider.phase]]\nstart_s = 4.0\nthrottle = 0.0\nbrake_front = 0.4\nbrake_rear = 0.2\n\
         drive = \"disconnected\"\n\
         [[rider.phase]]\nstart_s = 8.0\nthrottle = 0.3\n",
        motodyn::cosim::CLUTCH_INPUT,
    );
    let start = co.inputs();
    assert_eq!(start.clutch, 0.0, "the lever starts released");
    let steps = stepped(&mut co, 0.01, 12.0, |t| match t {
        t if t < 4.0 - 1e-9 => start,
        t if t < 8.0 - 1e-9 => CoInputs {
            throttle: 0.0,
            brake_front: 0.4,
            brake_rear: 0.2,
            clutch: 1.0,
            ..start
        },
        _ => CoInputs {
            throttle: 0.3,
            ..start
        },
    });
    // measured 6.3e-10 (and 3.4e-10 for the engine speed), at rtol 1e-10 with 0.01 s steps
    let worst = worst_speed(&steps, &whole.samples, 0.5, 1.0 / 3.6);
    assert!(worst < 1e-8, "worst relative speed difference {worst:e}");
    // the engine, free of the drive, runs down on its own friction while the bike slows, as
    // in the schedule; the gear is the schedule's at every row
    let engine = |s: &[motodyn::simulate::Sample]| {
        s.iter()
            .map(|x| motodyn::units::rad_s_to_rpm(x.obs.prime_speed))
            .collect::<Vec<_>>()
    };
    let (a, b) = (engine(&steps), engine(&whole.samples));
    let worst_rpm = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs() / y.abs().max(100.0))
        .fold(0.0, f64::max);
    assert!(worst_rpm < 1e-8, "engine speed {worst_rpm:e}");
    let (engine_79, speed_79) = (a[790], steps[790].obs.vx_m_s * 3.6);
    assert!(
        engine_79 > 1300.0 && speed_79 < 6.0,
        "{engine_79} rpm at {speed_79} km/h"
    );
    // shifted down while the lever was in, to first at walking pace: in second, total ratio
    // 1.925 · 2.125 · 43/16 = 11.0 and a 0.31 m wheel, the hub turns at 2500 rpm at 26 km/h
    // and under 600 rpm below 6 km/h, so the 2 → 1 line is far behind
    assert!(steps[399].obs.gear > 1.0, "{}", steps[399].obs.gear);
    assert_eq!(steps[790].obs.gear, 1.0);
    let differ = rows_in_another_gear(&steps, &whole.samples);
    assert!(differ <= 4, "{differ} rows in another gear");
    // the ledger closes over the lever's slip
    let b = EnergyBalance::between(&steps[0], steps.last().unwrap());
    assert!(b.relative_residual < 1e-8, "{b:?}");
}

/// A lever held pulled to 0.8 leaves a fifth of the clutch's capacity (engagement 1 − 0.8):
/// at a launch from rest at full throttle the clutch slips, so it carries
/// e·C·tanh(Δω/ωs) = C/5 (tanh(50) = 1 to 1e-43, the slip speed ωs being 1 rad/s), and the
/// ledger closes over the slip.
#[test]
fn a_lever_pulled_to_four_fifths_carries_a_fifth_of_the_clutch_capacity() {
    let sc = scenario::from_preset(
        "naked-650",
        &["initial_condition=\"rest\"".into(), "run.rtol=1e-9".into()],
    )
    .unwrap();
    let capacity = sc.params.clutch.capacity_n_m;
    let mut co = CoSimulation::new(&sc).unwrap();
    let start = co.inputs();
    let steps = stepped(&mut co, 0.01, 1.0, |_| CoInputs {
        throttle: 1.0,
        clutch: 0.8,
        ..start
    });
    // slipping after the first 0.1 s: the engine well above the hub
    for s in steps.iter().filter(|s| s.t > 0.1) {
        let slip = s.obs.prime_speed - s.obs.turbine_speed;
        assert!(slip > 50.0, "at {} s the clutch slips by {slip} rad/s", s.t);
        // the torque on the hub (the power into the gear stage over the hub's speed) is the
        // clutch's: a fifth of the capacity
        let torque = s.obs.gear_input_power_w / s.obs.turbine_speed;
        assert!(
            (torque - 0.2 * capacity).abs() < 1e-9 * capacity,
            "at {} s the clutch carries {torque} N·m of {capacity}",
            s.t
        );
    }
    let b = EnergyBalance::between(&steps[0], steps.last().unwrap());
    assert!(b.relative_residual < 1e-8, "{b:?}");
}

#[test]
fn a_clutch_command_needs_a_lever_clutch() {
    let scooter = scenario::from_preset("scooter-125", &[]).unwrap();
    for sc in [&paper(&[]), &scooter] {
        assert!(!Interface::of(sc)
            .unwrap()
            .inputs
            .contains(&motodyn::cosim::CLUTCH_INPUT));
        let mut co = CoSimulation::new(sc).unwrap();
        let before = co.inputs();
        let e = co
            .set_inputs(CoInputs {
                clutch: 0.5,
                ..before
            })
            .unwrap_err();
        assert!(
            e.starts_with("clutch_command = 0.5: expected 0 (this vehicle has no lever clutch"),
            "{e}"
        );
        assert_eq!(co.inputs(), before, "a refused input changes nothing");
    }
    let six = scenario::from_preset("naked-650", &[]).unwrap();
    let mut co = CoSimulation::new(&six).unwrap();
    for bad in [-0.1, 1.5, f64::NAN] {
        let e = co
            .set_inputs(CoInputs {
                clutch: bad,
                ..co.inputs()
            })
            .unwrap_err();
        assert!(e.contains("clutch_command") && e.contains("[0, 1]"), "{e}");
    }
}
