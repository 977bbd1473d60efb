//! The exact Jacobian (issue 12): dual numbers give the closed-form derivative of every
//! elementary function, and the vehicle's dual-number Jacobian equals central differences of
//! its right-hand side, along real trajectories of every kind of vehicle and mode (brakes,
//! ABS, relaxation, load-sensitive tire, disconnected drive, lifted wheels), with its value
//! part the right-hand side bit for bit. Runs with the exact and the finite-difference
//! Jacobian agree within the tolerance.

use motodyn::chassis::body::LiftOff;
use motodyn::chassis::tire::TireLaw;
use motodyn::presets::preset;
use motodyn::real::{Dual, Real};
use motodyn::rider::{Phase, Rider, Trigger};
use motodyn::simulate::{drive, simulate, RunOptions};
use motodyn::solver::{JacobianKind, OdeSystem, SolverOptions, MAX_DYN, MAX_STATES};
use motodyn::vehicle::{DriveLayout, Mode, ModelParams, Running, Setup, Vehicle};

/// `(value, derivative)` of `f` at `x` in dual numbers.
fn d1(f: impl Fn(Dual<1>) -> Dual<1>, x: f64) -> (f64, f64) {
    let r = f(Dual::var(x, 0));
    (r.re, r.du[0])
}

#[test]
fn dual_numbers_follow_the_closed_form_derivatives() {
    for x in [-2.3, -0.4, 0.3, 1.7] {
        // (name, dual (value, derivative), closed form (value, derivative))
        type Case = (&'static str, (f64, f64), (f64, f64));
        let cases: [Case; 6] = [
            ("sin", d1(|v| v.sin(), x), (x.sin(), x.cos())),
            ("atan", d1(|v| v.atan(), x), (x.atan(), 1.0 / (1.0 + x * x))),
            (
                "tanh",
                d1(|v| v.tanh(), x),
                (x.tanh(), 1.0 / x.cosh().powi(2)),
            ),
            ("abs", d1(|v| v.abs(), x), (x.abs(), x.signum())),
            (
                "x³/(1 + x²)",
                d1(|v| v * v * v / (v * v + 1.0), x),
                (
                    x.powi(3) / (1.0 + x * x),
                    (3.0 * x * x * (1.0 + x * x) - 2.0 * x.powi(4)) / (1.0 + x * x).powi(2),
                ),
            ),
            (
                "c − 3x (sub_from, · and / by constants)",
                d1(|v| (v * 6.0 / 2.0).sub_from(0.5), x),
                (0.5 - 3.0 * x, -3.0),
            ),
        ];
        for (name, (v, d), (v0, d0)) in cases {
            assert!(
                (v - v0).abs() <= 1e-15 * v0.abs().max(1.0),
                "{name}({x}) = {v}, expected {v0}"
            );
            assert!(
                (d - d0).abs() <= 1e-14 * d0.abs().max(1.0),
                "{name}'({x}) = {d}, expected {d0}"
            );
        }
        // with_value keeps the derivatives, replaces the value
        let (v, d) = d1(|v| (v * 3.0).with_value(7.0), x);
        assert_eq!((v, d), (7.0, 3.0));
    }
    // two variables: ∂(x·y)/∂x = y, ∂(x/y)/∂y = −x/y²
    let (x, y) = (Dual::<2>::var(1.5, 0), Dual::<2>::var(-0.7, 1));
    let p = x * y;
    assert_eq!((p.du[0], p.du[1]), (-0.7, 1.5));
    let q = x / y;
    assert!((q.du[0] + 1.0 / 0.7).abs() < 1e-15 && (q.du[1] + 1.5 / 0.49).abs() < 1e-14);
    // a clamp holds its ends with zero slope, passes the inside through
    assert_eq!(Dual::<1>::var(2.0, 0).clamp(0.0, 1.0).du[0], 0.0);
    assert_eq!(Dual::<1>::var(0.5, 0).clamp(0.0, 1.0).du[0], 1.0);
}

/// Worst disagreement of the exact Jacobian with finite differences at `(t, y)`, and whether
/// the exact Jacobian's value part is the right-hand side bit for bit.
///
/// Each entry is compared with the central, forward and backward differences and the closest
/// counts: at a kink of a law (the end of the engine's speed window, the ABS switching at zero
/// slip error, a converter at speed ratio 1), where a trajectory can dwell, the exact
/// Jacobian is the derivative of the branch taken, one of the one-sided differences. The
/// error of entry `(i, j)` is measured against the largest effect `|J_ik|·s_k` in row `i`
/// (s = the state scales), with a floor of 1e-3 (SI units of the row per state scale) below
/// which an effect is negligible; a difference within the noise of the finite differences
/// (estimated by halving the step) counts as agreement.
fn compare(sys: &Running, t: f64, y: &[f64]) -> (f64, bool) {
    let (n, nd) = (sys.dim(), sys.dyn_dim());
    let mut f = [0.0; MAX_STATES];
    let mut jac = [[0.0; MAX_STATES]; MAX_DYN];
    assert!(sys.jacobian(t, y, &mut f[..n], &mut jac));
    let mut f64_rhs = [0.0; MAX_STATES];
    sys.rhs(t, y, &mut f64_rhs[..n]);
    let mut same = f[..n] == f64_rhs[..n];
    // with the events, as the solver asks at a step's end: the same f and Jacobian, and the
    // events and observables of the real evaluation, to the bit
    let ne = sys.event_count();
    let (mut fe, mut jace, mut ge) = ([0.0; MAX_STATES], [[0.0; MAX_STATES]; MAX_DYN], [0.0; 32]);
    let obs = sys.vehicle.jacobian_events(
        t,
        y,
        &sys.mode,
        &mut fe[..n],
        &mut jace,
        Some(&mut ge[..ne]),
    );
    let (mut fr, mut gr) = ([0.0; MAX_STATES], [0.0; 32]);
    let obs_real =
        sys.vehicle
            .evaluate_with_events(t, y, &sys.mode, Some(&mut fr[..n]), Some(&mut gr[..ne]));
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    same &= bits(&fe[..n]) == bits(&f[..n])
        && bits(&fr[..n]) == bits(&f[..n])
        && (0..nd).all(|j| bits(&jace[j][..n]) == bits(&jac[j][..n]))
        && bits(&ge[..ne]) == bits(&gr[..ne])
        && obs == obs_real;
    // [central, forward, backward] differences of column j, each Richardson-extrapolated
    // from steps h and h/2 (errors O(h⁴) and O(h²))
    let diffs = |j: usize, h: f64| {
        let (mut yp, mut ym) = (y.to_vec(), y.to_vec());
        yp[j] += h;
        ym[j] -= h;
        let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
        sys.rhs(t, &yp, &mut fp);
        sys.rhs(t, &ym, &mut fm);
        let (hp, hm) = (yp[j] - y[j], y[j] - ym[j]);
        (0..n)
            .map(|i| {
                [
                    (fp[i] - fm[i]) / (hp + hm),
                    (fp[i] - f[i]) / hp,
                    (f[i] - fm[i]) / hm,
                ]
            })
            .collect::<Vec<_>>()
    };
    // and the noise of the central difference, from halving its step: rounding in `f`
    // divided by h (a loss computed as the difference of two large powers, for instance)
    let mut fd = vec![[[0.0; 3]; MAX_STATES]; nd];
    let mut noise = vec![[0.0; MAX_STATES]; nd];
    for j in 0..nd {
        let h = 1e-6 * y[j].abs().max(sys.scale(j));
        let (big, small) = (diffs(j, h), diffs(j, 0.5 * h));
        for i in 0..n {
            fd[j][i] = [
                (4.0 * small[i][0] - big[i][0]) / 3.0,
                2.0 * small[i][1] - big[i][1],
                2.0 * small[i][2] - big[i][2],
            ];
            noise[j][i] = 3.0 * (small[i][0] - big[i][0]).abs();
        }
    }
    let mut worst: f64 = 0.0;
    for i in 0..n {
        let row = (0..nd)
            .map(|k| fd[k][i][0].abs().max(jac[k][i].abs()) * sys.scale(k))
            .fold(1e-3, f64::max);
        for j in 0..nd {
            // entries within the noise (and 1e-6 SI) of each other are equal
            let e = fd[j][i]
                .iter()
                .map(|d| ((jac[j][i] - d).abs() - noise[j][i] - 1e-6).max(0.0))
                .fold(f64::INFINITY, f64::min)
                * sys.scale(j)
                / row;
            if e > 2e-6 && std::env::var_os("JAC_DEBUG").is_some() {
                eprintln!(
                    "  t {t} row {i} col {j}: exact {} differences {:?} f {} row {:?} y {:?}",
                    jac[j][i],
                    fd[j][i],
                    f[i],
                    (0..nd).map(|k| jac[k][i]).collect::<Vec<_>>(),
                    &y[..nd]
                );
            }
            worst = worst.max(e);
        }
    }
    (worst, same)
}

/// Check the Jacobian at every 7th accepted step of a run of `v` over `t_end` s, in the
/// step's own mode and, with `lift`, in both lift-off modes too.
fn check_along(label: &str, v: &Vehicle, t_end: f64, lift: bool) -> usize {
    let y0 = v.initial_state();
    let mut worst = (0.0, 0.0);
    let mut points = 0;
    let mut k = 0;
    let options = SolverOptions {
        rtol: 1e-7,
        ..SolverOptions::default()
    };
    drive(v, 0.0, &y0, t_end, options, |step, mode| {
        k += 1;
        if k % 7 != 0 {
            return true;
        }
        let y = step.end_state();
        let t = step.t1();
        let mut modes = vec![*mode];
        if lift {
            for l in [LiftOff::Front, LiftOff::Rear] {
                modes.push(Mode { lift: l, ..*mode });
            }
        }
        for m in modes {
            let sys = Running {
                vehicle: v,
                mode: m,
            };
            let (w, same) = compare(&sys, t, y);
            assert!(
                same,
                "{label}: the Jacobian's value part is not f at t = {t} (or, with the events, \
                 not the real evaluation's f, events and observables)"
            );
            if w > worst.0 {
                worst = (w, t);
            }
            points += 1;
        }
        true
    })
    .unwrap();
    eprintln!(
        "{label}: {points} points, worst {:.1e} (t = {:.3} s), {} dynamic states",
        worst.0, worst.1, v.idx.dyn_dim
    );
    assert!(points >= 10, "{label}: only {points} points");
    assert!(
        worst.0 <= 1e-7,
        "{label}: exact Jacobian off central differences by {:.1e} at t = {} s",
        worst.0,
        worst.1
    );
    points
}

fn build(p: &ModelParams, rider: Rider, abs: bool, law: TireLaw) -> Vehicle {
    Vehicle::build(
        p,
        Setup {
            rider,
            route: None,
            abs,
            tire_law: law,
        },
    )
    .unwrap()
}

#[test]
fn the_study_presets_jacobians_are_exact() {
    for (name, surface) in [
        ("paper-icem", "dry"),
        ("paper-icem", "snow"),
        ("paper-em", "wet"),
        ("paper-em", "ice"),
        ("scooter-125", "dry"),
    ] {
        let v = Vehicle::new(&preset(name, surface).unwrap()).unwrap();
        check_along(&format!("{name} {surface}"), &v, 20.0, true);
    }
    // a lossy CVT in place of the gear, behind a centrifugal clutch
    let mut p = preset("paper-icem", "wet").unwrap();
    p.cvt.ratio_map_rpm = vec![2500.0, 3500.0, 4500.0];
    p.cvt.ratio_map = vec![3.0, 1.8, 1.0];
    p.cvt.efficiency = 0.9;
    p.coupling = motodyn::vehicle::Coupling::Clutch;
    p.clutch.engagement = motodyn::powertrain::clutch::ClutchEngagement::Centrifugal;
    p.clutch.engage_start_rpm = 1000.0;
    p.clutch.engage_full_rpm = 2000.0;
    let v = Vehicle::new(&p).unwrap();
    check_along("paper-icem with a CVT", &v, 20.0, true);
}

#[test]
fn jacobians_are_exact_with_brakes_abs_relaxation_and_a_load_sensitive_tire() {
    let schedule = || {
        Rider::schedule(vec![
            Phase::throttle(Trigger::Time(0.0), 1.0),
            Phase::brake(Trigger::Time(6.0), 0.9, 0.3),
            Phase {
                drive_connected: false,
                ..Phase::throttle(Trigger::Time(9.0), 0.3)
            },
            Phase::throttle(Trigger::Time(11.0), 1.0),
        ])
        .unwrap()
    };
    let sensitive = TireLaw::LinearLoadSensitivity {
        nominal_load_n: 800.0,
        sensitivity: 0.2,
    };
    for name in ["paper-icem", "paper-em"] {
        for (layout, law, abs) in [
            (DriveLayout::Differential, TireLaw::Surface, true),
            (DriveLayout::Rear, sensitive, true),
            (DriveLayout::Front, sensitive, false),
            (DriveLayout::Chain, TireLaw::Surface, false),
        ] {
            let mut p = preset(name, "wet").unwrap();
            p.layout = layout;
            p.tire.relaxation_length_m = 0.2;
            p.tire.rolling_resistance_coefficient = 0.015;
            // the wet road's water film displaced by the tires
            p.tire.contaminant_width_m = 0.15;
            // engine friction and the idle governor (ICEM)
            p.engine.displacement_cm3 = 650.0;
            p.engine.idle_speed_rpm = 1200.0;
            // a lossy chain (with layout = "chain") and a four-speed gearbox (ICEM)
            p.chain.efficiency = 0.97;
            // wheel bearings (a hub component) whose friction fades through the stops
            p.hub.wheel_bearing.friction_coefficient = 0.0015;
            p.hub.wheel_bearing.seal_torque_n_m = 0.3;
            p.transmission.ratios = vec![2.5, 1.7, 1.25, 1.0];
            p.transmission.upshift_rpm = 6500.0;
            p.transmission.efficiency = 0.97;
            // the chain case with a lever clutch in place of the converter
            if layout == DriveLayout::Chain {
                p.coupling = motodyn::vehicle::Coupling::Clutch;
            }
            // the PMSM drive with coast and brake regeneration (EM) on both wheels and by chain
            if matches!(layout, DriveLayout::Differential | DriveLayout::Chain) {
                p.electric_drive = motodyn::vehicle::ElectricDrive::Pmsm;
                p.battery.initial_soc = 0.9;
                p.pmsm.coast_regen_fraction = 0.3;
            }
            let v = build(&p, schedule(), abs, law);
            check_along(
                &format!("{name} {layout:?} abs {abs} {law:?}"),
                &v,
                14.0,
                true,
            );
        }
    }
}

#[test]
fn jacobians_are_exact_with_the_speed_follower() {
    // the follower's throttle and brake commands are functions of the speed and its integral
    // state: an electric bike with regeneration and the six-speed bike with its clutch
    use motodyn::rider::{FollowerParams, SpeedTrace};
    let em = crate::common::scenario_params("electric-35kw");
    let icem = crate::common::six_speed_cycle_bike();
    for (label, p) in [("electric follower", em), ("six-speed follower", icem)] {
        let trace = SpeedTrace::builtin("wmtc-part1").unwrap();
        let v = build(
            &p,
            Rider::follow(trace, FollowerParams::default()),
            false,
            TireLaw::Surface,
        );
        check_along(label, &v, 160.0, false);
    }
}

#[test]
fn exact_and_finite_difference_jacobians_give_the_same_run() {
    for name in ["paper-icem", "paper-em", "scooter-125"] {
        let v = Vehicle::new(&preset(name, "wet").unwrap()).unwrap();
        let at = |jacobian| {
            simulate(
                &v,
                &RunOptions {
                    rtol: 1e-9,
                    jacobian,
                    ..Default::default()
                },
            )
            .unwrap()
        };
        let (exact, fd) = (at(JacobianKind::Exact), at(JacobianKind::FiniteDifference));
        let vmax = fd.summary.max_speed_km_per_h / 3.6;
        let worst = exact
            .samples
            .iter()
            .zip(&fd.samples)
            .map(|(a, b)| (a.obs.vx_m_s - b.obs.vx_m_s).abs() / b.obs.vx_m_s.abs().max(0.01 * vmax))
            .fold(0.0, f64::max);
        let (se, sf) = (exact.summary.solver, fd.summary.solver);
        eprintln!(
            "{name}: speeds agree to {worst:.1e}; steps {} vs {}, rhs {} vs {}",
            se.steps, sf.steps, se.rhs_evaluations, sf.rhs_evaluations
        );
        assert!(
            worst <= 1e-7,
            "{name}: exact vs FD Jacobian runs differ by {worst:e}"
        );
        // the exact Jacobian saves the dyn_dim right-hand sides of every Jacobian
        assert!(se.rhs_evaluations < sf.rhs_evaluations);
    }
}

#[test]
fn jacobians_are_exact_in_curves_and_with_the_look_ahead_rider() {
    // in a curve the load transfer is the Newton solve with the friction ellipse; the
    // look-ahead rider's commands depend on the position (a dynamic state then)
    use motodyn::rider::{LookAheadParams, RoutePlan};
    let route = crate::route::route(&[
        (0.0, "dry", f64::INFINITY, f64::INFINITY),
        (150.0, "dry", 60.0, f64::INFINITY),
        (260.0, "wet", 45.0, f64::INFINITY),
        (330.0, "wet", f64::INFINITY, 50.0),
    ]);
    let la = LookAheadParams::default();
    for (label, p) in [
        (
            "electric look-ahead",
            crate::common::scenario_params("electric-35kw"),
        ),
        (
            "six-speed look-ahead",
            crate::common::six_speed_cycle_bike(),
        ),
    ] {
        let plan = RoutePlan::new(
            &route,
            &la,
            p.body.cg_to_front_axle_m,
            p.body.cg_to_rear_axle_m,
            p.body.gravity_m_s2,
            p.follower.grip_use,
            0.0,
        );
        let v = Vehicle::build(
            &p,
            Setup {
                rider: Rider::look_ahead(&plan, p.follower.clone(), la.comfort_decel_m_per_s2),
                route: Some(route.clone()),
                abs: false,
                tire_law: TireLaw::Surface,
            },
        )
        .unwrap();
        assert_eq!(
            v.idx.dyn_dim,
            v.idx.x + 1,
            "{label}: the position is dynamic"
        );
        let n = check_along(label, &v, 40.0, false);
        assert!(n > 20, "{label}: {n} points");
    }
    // and a load-sensitive tire in a curve under the study's full-throttle rider
    let p = preset("paper-icem", "dry").unwrap();
    let v = Vehicle::build(
        &p,
        Setup {
            rider: Rider::full_throttle(1.0),
            route: Some(crate::route::route(&[(0.0, "dry", 120.0, f64::INFINITY)])),
            abs: false,
            tire_law: TireLaw::LinearLoadSensitivity {
                nominal_load_n: 1500.0,
                sensitivity: 0.1,
            },
        },
    )
    .unwrap();
    check_along(
        "paper-icem in a 120 m curve, load-sensitive tire",
        &v,
        8.0,
        false,
    );
}
