//! Each component law against hand-computed values (docs/model.md §5–12), edge cases included.

use crate::common::{close, near};
use motodyn::chassis::body::{Body, BodyParams, LiftOff};
use motodyn::chassis::tire::{longitudinal_force, Tire, TireParams};
use motodyn::powertrain::battery::{Battery, BatteryParams};
use motodyn::powertrain::damper::{Damper, DamperParams, DamperPlacement};
use motodyn::powertrain::dc_motor::{DcMotor, DcMotorParams};
use motodyn::powertrain::differential::{Differential, DifferentialParams};
use motodyn::powertrain::engine::{Engine, EngineKind, EngineParams};
use motodyn::powertrain::gear::{Gear, GearParams};
use motodyn::powertrain::h_bridge::{HBridge, HBridgeParams};
use motodyn::powertrain::pwm::{Pwm, PwmParams};
use motodyn::powertrain::torque_converter::{TorqueConverter, TorqueConverterParams};
use motodyn::road::Environment;
use motodyn::road::Surface;
use motodyn::units::rpm_to_rad_s;

fn engine() -> Engine {
    Engine::new(&EngineParams::default())
}

#[test]
fn engine_full_throttle_torque_matches_eqs_2_3() {
    let e = engine();
    // Tpp = 100 kW / (5500 rpm) = 1e5 / 575.9587 rad/s
    let tpp = 173.623_574_282_067_66;
    close(e.full_throttle_torque(rpm_to_rad_s(5500.0)), tpp, 1e-12);
    // w = 0.5: p1 + p2/2 − p3/4 = 1.25
    close(
        e.full_throttle_torque(rpm_to_rad_s(2750.0)),
        1.25 * tpp,
        1e-12,
    );
    // power at Ω0 is Pmax (eq. 4) and is stationary there (eq. 5)
    let w0 = rpm_to_rad_s(5500.0);
    close(e.full_throttle_torque(w0) * w0, 1e5, 1e-12);
    let dp = |w: f64| e.full_throttle_torque(w) * w;
    let h = 1e-3;
    near((dp(w0 + h) - dp(w0 - h)) / (2.0 * h), 0.0, 1e-6);
}

#[test]
fn engine_fades_at_stall_and_above_max_speed() {
    let e = engine();
    // stall 200 rpm, threshold 20 rpm: full torque at 200, half at 190, none at/below 180
    let t = |rpm: f64| e.torque(rpm_to_rad_s(rpm), 1.0);
    close(t(200.0), e.full_throttle_torque(rpm_to_rad_s(200.0)), 1e-12);
    close(
        t(190.0),
        0.5 * e.full_throttle_torque(rpm_to_rad_s(190.0)),
        1e-9,
    );
    near(t(180.0), 0.0, 1e-9);
    assert_eq!(t(0.0), 0.0);
    assert_eq!(t(-100.0), 0.0);
    // max 7000 rpm: full at 7000, half at 7010, none from 7020 on
    close(
        t(7000.0),
        e.full_throttle_torque(rpm_to_rad_s(7000.0)),
        1e-12,
    );
    close(
        t(7010.0),
        0.5 * e.full_throttle_torque(rpm_to_rad_s(7010.0)),
        1e-9,
    );
    near(t(7020.0), 0.0, 1e-9);
    assert_eq!(t(9000.0), 0.0);
    // throttle scales linearly; lag rate (1 − 0)/0.2 s
    close(e.torque(300.0, 0.3), 0.3 * e.torque(300.0, 1.0), 1e-12);
    close(e.throttle_rate(0.0, 1.0), 5.0, 1e-12);
}

#[test]
fn engine_friction_follows_the_fmep_correlation_and_the_governor_opens_below_idle() {
    let e = Engine::new(&EngineParams {
        displacement_cm3: 650.0,
        friction_mep_kpa: [97.0, 15.0, 5.0],
        idle_speed_rpm: 1200.0,
        idle_band_rpm: 200.0,
        ..EngineParams::default()
    });
    // 3000 rpm: fmep = 97 + 15·3 + 5·9 = 187 kPa; Tf = 650e-6 m³ · 187e3 Pa / (4π) = 9.6727 N·m
    // (tanh(314 rad/s / 1 rad/s) = 1)
    close(
        e.friction_torque(rpm_to_rad_s(3000.0)),
        650e-6 * 187e3 / (4.0 * std::f64::consts::PI),
        1e-12,
    );
    // it opposes rotation and vanishes at rest
    assert_eq!(e.friction_torque(0.0), 0.0);
    close(
        e.friction_torque(-rpm_to_rad_s(3000.0)),
        -e.friction_torque(rpm_to_rad_s(3000.0)),
        1e-15,
    );
    // at 0.5 rad/s (N = 0.5·60/(2π·1000) krpm): fmep ≈ 97 kPa, times tanh(0.5)
    let n = 0.5 * 60.0 / (2e3 * std::f64::consts::PI);
    close(
        e.friction_torque(0.5),
        650e-6 * (97e3 + 15e3 * n + 5e3 * n * n) / (4.0 * std::f64::consts::PI) * 0.5f64.tanh(),
        1e-12,
    );
    // governor: half throttle 100 rpm below idle, full from 200 rpm below, the rider above
    close(e.throttle_command(rpm_to_rad_s(1100.0), 0.0), 0.5, 1e-12);
    assert_eq!(e.throttle_command(rpm_to_rad_s(900.0), 0.0), 1.0);
    assert_eq!(e.throttle_command(rpm_to_rad_s(1300.0), 0.2), 0.2);
    assert_eq!(e.throttle_command(rpm_to_rad_s(1150.0), 0.7), 0.7);
    // the study's engine has neither
    let paper = engine();
    assert_eq!(paper.friction_torque(500.0), 0.0);
    assert_eq!(paper.throttle_command(10.0, 0.3), 0.3);
}

#[test]
fn clutch_friction_and_engagement() {
    use motodyn::powertrain::clutch::{Clutch, ClutchEngagement, ClutchParams};
    let lever = Clutch::new(&ClutchParams {
        capacity_n_m: 120.0,
        slip_speed_rad_s: 1.0,
        ..ClutchParams::default()
    });
    // T = e·C·tanh(Δω/ωs)
    close(
        lever.torque(1.0, 300.0, 299.5),
        120.0 * 0.5f64.tanh(),
        1e-15,
    );
    close(lever.torque(1.0, 300.0, 100.0), 120.0, 1e-15);
    close(lever.torque(0.5, 100.0, 300.0), -60.0, 1e-15);
    assert_eq!(lever.torque(1.0, 200.0, 200.0), 0.0);
    // the lever: engaged released, open pulled
    assert_eq!(lever.engagement(100.0, 1.0), 1.0);
    assert_eq!(lever.engagement(100.0, 0.0), 0.0);
    // let in over T: e = s²(3 − 2s), s = t/T — hand values at a quarter, half, three
    // quarters of T = 0.8 s: 0.15625, 0.5, 0.84375; clamped before and after
    use motodyn::rider::lever_release;
    close(lever_release(0.2, 0.8), 0.15625, 1e-15);
    close(lever_release(0.4, 0.8), 0.5, 1e-15);
    close(lever_release(0.6, 0.8), 0.84375, 1e-15);
    assert_eq!(lever_release(-0.1, 0.8), 0.0);
    assert_eq!(lever_release(0.9, 0.8), 1.0);
    assert_eq!(lever_release(0.0, 0.0), 1.0);
    close(
        lever.engagement(100.0, lever_release(0.2, 0.8)),
        0.15625,
        1e-15,
    );
    // centrifugal shoes: e = (ω² − ωon²)/(ωfull² − ωon²) between 2500 and 4500 rpm
    let shoes = Clutch::new(&ClutchParams {
        engagement: ClutchEngagement::Centrifugal,
        engage_start_rpm: 2500.0,
        engage_full_rpm: 4500.0,
        ..ClutchParams::default()
    });
    let mid = ((2500f64.powi(2) + 4500f64.powi(2)) / 2.0).sqrt();
    close(shoes.engagement(rpm_to_rad_s(mid), 1.0), 0.5, 1e-12);
    assert_eq!(shoes.engagement(rpm_to_rad_s(2000.0), 1.0), 0.0);
    assert_eq!(shoes.engagement(rpm_to_rad_s(5000.0), 1.0), 1.0);
    // the pair rule names both keys
    let bad = ClutchParams {
        engagement: ClutchEngagement::Centrifugal,
        engage_start_rpm: 5000.0,
        ..ClutchParams::default()
    };
    let msg = bad.check("clutch").finish().unwrap_err().to_string();
    assert!(msg.contains("clutch.engage_start_rpm") && msg.contains("clutch.engage_full_rpm"));
}

#[test]
fn chain_ratio_and_efficiency_on_the_driven_side() {
    use motodyn::powertrain::chain::{Chain, ChainParams};
    use motodyn::powertrain::differential::FinalDrive;
    let c = Chain::new(&ChainParams {
        front_sprocket_teeth: 16,
        rear_sprocket_teeth: 43,
        efficiency: 0.97,
    });
    close(c.ratio, 43.0 / 16.0, 1e-15);
    let fd = FinalDrive::chain(&c);
    // driving (TD·ωD > 0): the wheel gets gC·(TD − (1 − η)·|TD|·tanh(ωD/1 rad/s)) ≈ η·gC·TD
    let (tf, tr) = fd.wheel_torques(10.0, 5.0);
    assert_eq!(tf, 0.0);
    close(tr, 43.0 / 16.0 * (10.0 - 0.03 * 10.0 * 5f64.tanh()), 1e-15);
    close(tr, 0.97 * 43.0 / 16.0 * 10.0, 1e-5);
    // engine braking: the wheel supplies (2 − η)·gC·|TD|
    let (_, tr) = fd.wheel_torques(-10.0, 5.0);
    close(tr, 43.0 / 16.0 * (-10.0 - 0.03 * 10.0 * 5f64.tanh()), 1e-15);
    // at rest no loss, and the torque is continuous through ωD = 0
    assert_eq!(fd.wheel_torques(10.0, 0.0).1, 43.0 / 16.0 * 10.0);
    let (a, b) = (
        fd.wheel_torques(10.0, 1e-9).1,
        fd.wheel_torques(10.0, -1e-9).1,
    );
    assert!((a - b).abs() < 1e-8);
    // loss = TD·ωD − Tr·ωr ≥ 0 for every sign, with ωr = ωD/gC
    for td in [10.0, -10.0] {
        for wd in [5.0, 0.3, -0.3, -5.0] {
            let (_, tr) = fd.wheel_torques(td, wd);
            assert!(td * wd - tr * wd / c.ratio >= 0.0);
        }
    }
    // the checks name the key
    let bad = ChainParams {
        front_sprocket_teeth: 3,
        efficiency: 1.2,
        ..ChainParams::default()
    };
    let msg = bad.check("chain").finish().unwrap_err().to_string();
    assert!(msg.contains("chain.front_sprocket_teeth") && msg.contains("chain.efficiency"));
}

#[test]
fn engine_coefficients_must_satisfy_eqs_4_5() {
    let mut p = EngineParams {
        kind: EngineKind::Diesel,
        ..Default::default()
    };
    assert!(
        p.check("engine").errors.is_empty(),
        "diesel p satisfies eqs 4-5"
    );
    p.kind = EngineKind::Custom;
    p.power_coefficients = [1.0, 1.0, 0.5];
    let errs = p.check("engine").errors;
    assert_eq!(errs.len(), 1);
    assert_eq!(errs[0].key, "engine.power_coefficients");
}

#[test]
fn engine_speed_window_pieces_are_the_window_inside_and_its_lines_past_a_kink() {
    let e = engine();
    // the paper's engine: stall 200 rpm, fade 20 rpm, maximum 7000 rpm
    let k = [180.0, 200.0, 7000.0, 7020.0].map(rpm_to_rad_s);
    for (a, b) in e.window_kinks().into_iter().zip(k) {
        close(a, b, 1e-15);
    }
    let k = e.window_kinks();
    let rpm = rpm_to_rad_s;
    // inside every piece the piece's line is the window, to the bit
    for (j, w) in [
        (0, 100.0),
        (1, 185.0),
        (1, 199.0),
        (2, 3000.0),
        (3, 7005.0),
        (3, 7019.0),
        (4, 8000.0),
    ] {
        assert_eq!(e.window_piece_at(rpm(w)), j);
        assert!(e.window_holds(j, rpm(w)));
        assert_eq!(
            e.speed_window_on(rpm(w), j),
            e.speed_window(rpm(w)),
            "{w} rpm"
        );
        let (down, up) = e.window_events(j, rpm(w));
        assert!(down < 0.0 && up < 0.0, "{w} rpm: {down} {up}");
    }
    // a kink belongs to both of its pieces, with its events zero there
    assert_eq!(e.window_piece_at(k[2]), 2);
    assert!(e.window_holds(2, k[2]) && e.window_holds(3, k[2]));
    assert_eq!(e.window_events(2, k[2]).1, 0.0);
    assert_eq!(e.window_events(3, k[2]).0, 0.0);
    assert!(!e.window_holds(2, rpm(7010.0)));
    // past a kink each piece goes on along its line: full torque at 7010 rpm on piece 2
    // (the window itself: (7020 − 7010)/20 = ½), (7020 − 6990)/20 = 1.5 on the fade-out
    // piece at 6990 rpm, (210 − 180)/20 = 1.5 on the fade-in piece at 210 rpm
    assert_eq!(e.speed_window_on(rpm(7010.0), 2), 1.0);
    close(e.speed_window(rpm(7010.0)), 0.5, 1e-9);
    close(e.speed_window_on(rpm(6990.0), 3), 1.5, 1e-9);
    close(e.speed_window_on(rpm(210.0), 1), 1.5, 1e-9);
    assert_eq!(e.speed_window_on(rpm(190.0), 0), 0.0);
    // beyond the neighbouring pieces a piece reads the window as a whole
    close(e.speed_window_on(rpm(7010.0), 1), 0.5, 1e-9);
    assert_eq!(e.speed_window_on(rpm(100.0), 2), 0.0);
    // the torque on a piece is u·Tmax·(that piece's window)
    let w = rpm(7010.0);
    close(
        e.torque_on(w, 0.5, 2),
        0.5 * e.full_throttle_torque(w),
        1e-15,
    );
}

fn converter() -> TorqueConverter {
    TorqueConverter::new(&TorqueConverterParams::default())
}

#[test]
fn converter_drive_mode_at_table_points() {
    let c = converter();
    // Rw = 0: TI = ωI²/K² = 1e4/12.2938², TT = 2.232·TI
    let t = c.torques(100.0, 0.0);
    close(t.impeller_n_m, 66.164_907_980_607_71, 1e-12);
    close(t.turbine_n_m, 147.680_074_612_712_7, 1e-12);
    // Rw = 0.97: K = 50 → TI = 1e4/2500 = 4, TT = 0.9983·4
    let t = c.torques(100.0, 97.0);
    close(t.impeller_n_m, 4.0, 1e-9);
    close(t.turbine_n_m, 3.9932, 1e-9);
    // Rw = 1: K = ∞ → no torque when the shafts turn together
    let t = c.torques(100.0, 100.0);
    assert_eq!(t.impeller_n_m, 0.0);
    assert_eq!(t.turbine_n_m, 0.0);
    // between 0.97 and 1, 1/K² is interpolated: half of 1/2500 at Rw = 0.985
    close(c.torques(100.0, 98.5).impeller_n_m, 2.0, 1e-9);
    // at rest
    assert_eq!(c.torques(0.0, 0.0).impeller_n_m, 0.0);
}

#[test]
fn converter_coast_mode_is_a_fluid_coupling() {
    let c = converter();
    // ωT = 100 > ωI = 90: ratio 0.9, 60 % between 0.87 (K 16.2675) and 0.92 (K 19.3503)
    let t = c.torques(90.0, 100.0);
    close(t.impeller_n_m, -31.139_536_440_382_567, 1e-9);
    assert_eq!(t.impeller_n_m, t.turbine_n_m);
    // it opposes the slip: turbine is braked, impeller is driven
    assert!(t.turbine_n_m < 0.0);
    // mirror symmetry for both shafts reversed
    let m = c.torques(-90.0, -100.0);
    close(m.turbine_n_m, -t.turbine_n_m, 1e-12);
}

#[test]
fn converter_kinks_of_the_paper_table() {
    let c = converter();
    // drive: the grid points below 1; then 1 (drive ↔ coast); then coast, where the ratio
    // ωI/ωT = 1/Rw crosses the inner grid points 0.97 … 0.5
    let mut want = vec![0.0, 0.5, 0.6, 0.7, 0.8, 0.87, 0.92, 0.94, 0.96, 0.97, 1.0];
    want.extend([0.97, 0.96, 0.94, 0.92, 0.87, 0.8, 0.7, 0.6, 0.5].map(|x: f64| 1.0 / x));
    assert_eq!(c.kinks(), &want[..]);
    // piece j lies between kinks j − 1 and j: Rw = 0.965 is on piece 9, 0.985 on 10
    assert_eq!(c.piece_at(100.0, 96.5), 9);
    assert_eq!(c.piece_at(100.0, 98.5), 10);
    assert_eq!(c.piece_at(95.0, 100.0), 13);
    assert_eq!(c.piece_at(10.0, 100.0), 20);
    assert_eq!(c.piece_at(100.0, -5.0), 0);
    // a kink belongs to both of its pieces; its events are zero there
    assert_eq!(c.piece_at(100.0, 97.0), 9);
    assert!(c.holds(9, 100.0, 97.0) && c.holds(10, 100.0, 97.0));
    assert!(!c.holds(9, 100.0, 98.5) && !c.holds(11, 100.0, 98.5));
    assert_eq!(c.piece_events(10, 100.0, 97.0).0, 0.0);
    assert_eq!(c.piece_events(9, 100.0, 97.0).1, 0.0);
    // a state a cut step left on a kink (from a run at rtol 1e-11): 0.97·ωI − ωT is 0 to the
    // bit while ωT/ωI rounds to 0.9700000000000001; the pieces are read in the events' terms,
    // so both pieces hold and the lower one is the state's (a division would have put it
    // past piece 9 and sent the run back and forth across the kink for ever)
    let (wi, wt) = (84.946_215_014_822_39, 82.397_828_564_377_72);
    assert!(wt / wi > 0.97 && 0.97 * wi - wt == 0.0);
    assert_eq!(c.piece_at(wi, wt), 9);
    assert!(c.holds(9, wi, wt) && c.holds(10, wi, wt));
    // inside a piece both events are negative; past a kink its event is positive
    let (down, up) = c.piece_events(10, 100.0, 98.5);
    close(down, 97.0 - 98.5, 1e-12);
    close(up, 98.5 - 100.0, 1e-12);
    assert!(c.piece_events(9, 100.0, 98.5).1 > 0.0);
    // the first and last pieces have one kink each
    assert_eq!(c.piece_events(0, 100.0, -5.0).0, -1.0);
    assert_eq!(c.piece_events(20, 10.0, 100.0).1, -1.0);
}

#[test]
fn converter_pieces_are_the_law_inside_and_its_linear_extension_past_a_kink() {
    let c = converter();
    let k = c.kinks().to_vec();
    // inside every piece, both branches: the piece's law is the law, to the bit
    for j in 0..=k.len() {
        let (lo, hi) = (
            if j == 0 { k[0] - 0.5 } else { k[j - 1] },
            if j == k.len() { k[j - 1] + 1.0 } else { k[j] },
        );
        for f in [0.0, 0.1, 0.37, 0.5, 0.9, 1.0] {
            let rw: f64 = lo + f * (hi - lo);
            // ωI = 120 rad/s, or ωT = 120 rad/s on the coast side
            let (wi, wt) = if rw <= 1.0 {
                (120.0, 120.0 * rw)
            } else {
                (120.0 / rw, 120.0)
            };
            let (a, b) = (c.torques(wi, wt), c.torques_on(wi, wt, j));
            if f > 0.0 && f < 1.0 {
                assert_eq!(a, b, "piece {j}, Rw {rw}");
            } else {
                // on a kink the neighbouring interval's end: equal to rounding
                close(b.impeller_n_m, a.impeller_n_m, 1e-12);
                close(b.turbine_n_m, a.turbine_n_m, 1e-12);
            }
        }
    }
    // drive piece 9 (0.96 ≤ Rw ≤ 0.97) read at Rw = 0.975, past its upper kink: 1/K² extended
    // from 1/29.9986² and 1/50² at 1.5 of the interval: 4.439 258 896e-5, times ωI² = 1e4,
    // TT = 0.9983·TI (the law itself, on 0.97 … 1, gives 1e4·(5/6)/2500 = 10/3 there)
    let (f96, f97) = (1.0 / (29.9986f64 * 29.9986), 1.0 / (50.0f64 * 50.0));
    let ti = 1e4 * (f96 + 1.5 * (f97 - f96));
    let t = c.torques_on(100.0, 97.5, 9);
    close(t.impeller_n_m, ti, 1e-12);
    close(t.turbine_n_m, 0.9983 * ti, 1e-12);
    close(c.torques(100.0, 97.5).impeller_n_m, 10.0 / 3.0, 1e-12);
    // coast piece 12 (ωI/ωT between 0.96 and 0.97) at ωI/ωT = 0.955: −ωT²/K² extended below 0.96
    let t = c.torques_on(95.5, 100.0, 12);
    close(
        t.impeller_n_m,
        -1e4 * (f96 + (0.955 - 0.96) / (0.97 - 0.96) * (f97 - f96)),
        1e-11,
    );
    assert_eq!(t.impeller_n_m, t.turbine_n_m);
    // beyond the neighbouring pieces, or at rest, a piece reads the law as a whole
    assert_eq!(c.torques_on(100.0, 50.0, 9), c.torques(100.0, 50.0));
    assert_eq!(c.torques_on(0.0, 0.0, 9), c.torques(0.0, 0.0));
}

#[test]
fn gear_ratio_and_efficiency() {
    let g = Gear::new(&GearParams::ideal(2.0));
    close(g.output_speed(100.0), 50.0, 1e-15);
    close(g.input_torque(10.0, 50.0), 5.0, 1e-15);
    let g = Gear::new(&GearParams {
        ratio: 2.0,
        efficiency: 0.9,
    });
    // driving: input supplies T_out/(η·N); driven back: η·T_out/N
    close(g.input_torque(10.0, 50.0), 10.0 / 1.8, 1e-12);
    close(g.input_torque(10.0, -50.0), 4.5, 1e-12);
}

#[test]
fn damper_eq_15_including_negative_slip() {
    let d = Damper::new(&DamperParams::default());
    // paper b = (1e-4, 0, 1e-5, 0, 1e-6), Δω = 2: 2e-4 + 8e-5 + 3.2e-5
    close(d.torque(2.0), 3.12e-4, 1e-12);
    close(d.torque(-2.0), -3.12e-4, 1e-12);
    assert_eq!(d.torque(0.0), 0.0);
    let d = Damper::new(&DamperParams {
        placement: DamperPlacement::Series,
        coefficients: [1.0, 2.0, 3.0, 4.0, 5.0],
    });
    // Δω = −2: −2 − 2·4 − 3·8 − 4·16 − 5·32 = −258 (sign() terms keep the sign)
    close(d.torque(-2.0), -258.0, 1e-12);
    close(d.torque(2.0), 258.0, 1e-12);
}

#[test]
fn differential_eq_16() {
    let d = Differential::new(&DifferentialParams::default());
    close(d.input_speed(10.0, 20.0), 60.0, 1e-15);
    close(d.side_torque(10.0), 20.0, 1e-15);
}

fn body_of(p: &BodyParams) -> Body {
    Body::new(p, &Environment::of(p))
}

fn body() -> Body {
    body_of(&BodyParams::default())
}

#[test]
fn body_drag_with_half_and_headwind_sign() {
    let b = body();
    // ½·0.4·1.18·3·20² = 283.2 N
    close(b.drag_force(20.0), 283.2, 1e-12);
    let b = body_of(&BodyParams {
        headwind_km_per_h: 36.0,
        ..Default::default()
    });
    // 10 m/s headwind: (20 + 10)² → 637.2 N; at standstill the wind pushes back
    close(b.drag_force(20.0), 637.2, 1e-12);
    close(b.drag_force(0.0), 70.8, 1e-12);
    close(body().drag_force(-5.0), -17.7, 1e-12);
}

#[test]
fn body_static_loads_and_load_transfer_identity() {
    let b = body();
    // at rest: Fzf = b·m·g/(a+b) = 1.6·1618.65/3, Fzr = 1.4·1618.65/3
    let (f, r) = b.normal_loads(0.0, 0.0);
    close(f, 863.28, 1e-12);
    close(r, 755.37, 1e-12);
    for &(muf, mur, fd) in &[
        (0.5, 0.8, 100.0),
        (-0.3, 0.9, 0.0),
        (0.9, -0.2, 300.0),
        (0.0, 0.0, 10.0),
    ] {
        let lt = b.solve_load_transfer(muf, mur, fd, 0.0, LiftOff::None);
        assert_eq!(lt.lift_off, LiftOff::None);
        assert_eq!(Body::lift_from_loads(&lt), LiftOff::None);
        assert!(b.lift_event(LiftOff::None, &lt, 0.0) < 0.0);
        // the loop closes: S from the forces reproduces the loads, and m·dv/dt balances
        let s = fd + b.grade_force(0.0) + b.mass_kg * lt.accel_m_s2;
        close(b.n * (lt.fx_front_n + lt.fx_rear_n), s, 1e-12);
        let (f, r) = b.normal_loads(s, 0.0);
        close(lt.fz_front_n, f, 1e-12);
        close(lt.fz_rear_n, r, 1e-12);
        near(lt.fx_front_n, muf * f, 1e-9);
        close(
            lt.fz_front_n + lt.fz_rear_n,
            b.normal_weight(0.0) / b.n,
            1e-12,
        );
    }
}

#[test]
fn body_wheelie_and_stoppie() {
    let b = body_of(&BodyParams {
        cg_height_m: 2.0,
        ..Default::default()
    });
    // μr = 0.9, μf = 0: S = 0.9·1.4·W/(3 − 1.8) = 1.05·W → Fzf = (−2·1.05 + 1.6)·W/3 < 0:
    // the both-wheels solution has a negative front load, so the front lifts
    let both = b.solve_load_transfer(0.0, 0.9, 0.0, 0.0, LiftOff::None);
    close(
        both.fz_front_n,
        (-2.0 * 1.05 + 1.6) * b.normal_weight(0.0) / 3.0,
        1e-12,
    );
    assert_eq!(Body::lift_from_loads(&both), LiftOff::Front);
    // μr = 1 lies past the lift point (S = 1.4·W > b·W/h = 0.8·W): the resultant is held at
    // 1.5·b·W/h there, so trial stages beyond the event stay bounded
    let both = b.solve_load_transfer(0.0, 1.0, 0.0, 0.0, LiftOff::None);
    let (f_held, _) = b.normal_loads(1.5 * 1.6 * b.normal_weight(0.0) / 2.0, 0.0);
    close(both.fz_front_n, f_held, 1e-12);
    assert_eq!(Body::lift_from_loads(&both), LiftOff::Front);
    assert!(b.lift_event(LiftOff::None, &both, 0.0) > 0.0);
    let lt = b.solve_load_transfer(0.0, 1.0, 0.0, 0.0, LiftOff::Front);
    assert_eq!(lt.lift_off, LiftOff::Front);
    assert_eq!(lt.fz_front_n, 0.0);
    close(lt.fz_rear_n, b.normal_weight(0.0), 1e-12);
    close(lt.accel_m_s2, 9.81, 1e-12);
    // front up stays up while b·W − h·S < 0: S = W here, 1.6·W − 2·W < 0
    assert!(b.lift_event(LiftOff::Front, &lt, 0.0) < 0.0);
    // with μr = 0.5 the front comes down: 1.6·W − 2·0.5·W > 0
    let lt = b.solve_load_transfer(0.0, 0.5, 0.0, 0.0, LiftOff::Front);
    assert!(b.lift_event(LiftOff::Front, &lt, 0.0) > 0.0);
    // hard front braking μf = −1: the rear load goes negative, stoppie, front carries W
    let both = b.solve_load_transfer(-1.0, 0.0, 0.0, 0.0, LiftOff::None);
    assert_eq!(Body::lift_from_loads(&both), LiftOff::Rear);
    let lt = b.solve_load_transfer(-1.0, 0.0, 0.0, 0.0, LiftOff::Rear);
    assert_eq!(lt.lift_off, LiftOff::Rear);
    close(lt.accel_m_s2, -9.81, 1e-12);
}

fn dry() -> motodyn::chassis::tire::MagicFormula {
    Surface::named("dry").unwrap().coefficients
}

#[test]
fn tire_magic_formula_values() {
    let mf = dry();
    assert_eq!(mf.friction_coefficient(0.0), 0.0);
    // κ = −1: z = −10, 0.03·z + 0.97·atan z = −1.7270, 1.9·atan(−1.7270) = −1.9872 → −0.91452
    near(mf.friction_coefficient(-1.0), -0.914_522, 1e-6);
    let wet = Surface::named("wet").unwrap().coefficients;
    near(wet.friction_coefficient(-1.0), -0.637_175, 1e-6);
    // slope at κ = 0 is B·C·D: the wet curve of docs/model.md §3 is stiffer than the dry one
    let slope = |m: &motodyn::chassis::tire::MagicFormula| m.friction_coefficient(1e-7) / 1e-7;
    near(slope(&mf), 19.0, 1e-4);
    near(slope(&wet), 12.0 * 2.3 * 0.82, 1e-4);
    // the peak is D where C·atan(x) = π/2, i.e. 0.03·z + 0.97·atan z = tan(π/3.8), z = 10κ
    let (k, mu) = mf.peak();
    near(mu, 1.0, 1e-12);
    let z = 10.0 * k;
    near(
        0.03 * z + 0.97 * z.atan(),
        (std::f64::consts::PI / 3.8).tan(),
        1e-6,
    );
    assert!(
        (0.17..0.19).contains(&k),
        "dry peak near κ = 0.181, got {k}"
    );
    // zero load: no force
    assert_eq!(longitudinal_force(&mf, 0.0, 0.2), 0.0);
    assert_eq!(longitudinal_force(&mf, -5.0, 0.2), 0.0);
    close(longitudinal_force(&mf, 1000.0, k), 1000.0, 1e-12);
}

#[test]
fn tire_slip_laws() {
    let t = Tire::new(&TireParams::default());
    // above vth: (r·ω − vx)/|vx|
    close(t.slip_ratio(110.0 / 3.0, 10.0), 0.1, 1e-12);
    // braking: locked wheel is −1
    close(t.slip_ratio(0.0, 10.0), -1.0, 1e-12);
    // below vth: 2·(r·ω − vx)/(vth + vx²/vth); vx = 0.05, r·ω = 0.1 → 2·0.05/0.125 = 0.8
    close(t.slip_ratio(0.1 / 0.3, 0.05), 0.8, 1e-12);
    // continuous at vth
    close(t.slip_ratio(1.0, 0.1), (0.3 - 0.1) / 0.1, 1e-12);
    // the paper's spike: wheels at 800/(2·4) rpm, vehicle at rest → 2·r·ω/vth = 62.83
    near(t.slip_ratio(rpm_to_rad_s(100.0), 0.0), 62.831_853, 1e-6);
}

#[test]
fn tire_contaminant_displacement_drag() {
    // Tc = r·½·Cc·b·ρc·d·vx·|vx| = 0.3·½·0.75·0.15·(1000·0.5e-3)·20² = 3.375 N·m
    let t = Tire::new(&TireParams {
        contaminant_width_m: 0.15,
        ..Default::default()
    });
    let wet = motodyn::road::Surface::named("wet").unwrap();
    close(wet.contaminant_kg_per_m2(), 0.5, 1e-15);
    close(t.contaminant_torque(0.5, 1000.0, 20.0), 3.375, 1e-12);
    close(t.contaminant_torque(0.5, 1000.0, -20.0), -3.375, 1e-12);
    // quadratic in speed; nothing in the air, on a clean road, or with the width at 0
    close(t.contaminant_torque(0.5, 1000.0, 10.0), 3.375 / 4.0, 1e-12);
    assert_eq!(t.contaminant_torque(0.5, 0.0, 20.0), 0.0);
    assert_eq!(t.contaminant_torque(0.0, 1000.0, 20.0), 0.0);
    let off = Tire::new(&TireParams::default());
    assert_eq!(off.contaminant_torque(0.5, 1000.0, 20.0), 0.0);
    // the snow default: 10 mm of dry snow at 200 kg/m³ = 2 kg/m², four times the wet film
    let snow = motodyn::road::Surface::named("snow").unwrap();
    close(snow.contaminant_kg_per_m2(), 2.0, 1e-15);
}

#[test]
fn tire_rolling_resistance_and_relaxation() {
    let t = Tire::new(&TireParams {
        rolling_resistance_coefficient: 0.015,
        relaxation_length_m: 0.5,
        ..Default::default()
    });
    // r·Crr·Fz = 0.3·0.015·1000 = 4.5 N·m, sign of vx
    close(t.rolling_resistance_torque(1000.0, 1.0), 4.5, 1e-12);
    close(t.rolling_resistance_torque(1000.0, -1.0), -4.5, 1e-12);
    assert_eq!(t.rolling_resistance_torque(1000.0, 0.0), 0.0);
    // σ·dκ'/dt = (r·ω − vx) − |vx|·κ': r·ω − vx = 1, κ' = 0 → 1/0.5
    close(t.lagged_slip_rate(0.0, 11.0 / 0.3, 10.0), 2.0, 1e-12);
    // steady state equals the slip ratio
    let k = t.slip_ratio(11.0 / 0.3, 10.0);
    near(t.lagged_slip_rate(k, 11.0 / 0.3, 10.0), 0.0, 1e-12);
}

#[test]
fn battery_curve_passes_both_points() {
    let b = Battery::new(&BatteryParams::default());
    // β = (V1 − V0·x1)/(V1·(1 − x1)) with V1 = 0.9583·72, x1 = 0.5
    near(b.beta, 0.9565, 1e-4);
    close(b.open_circuit_voltage(1.0), 72.0, 1e-12);
    close(b.open_circuit_voltage(0.5), 0.9583 * 72.0, 1e-12);
    assert_eq!(b.open_circuit_voltage(0.0), 0.0);
    close(b.terminal_voltage(1.0, 100.0), 67.0, 1e-12);
    close(b.soc(60.0 * 3600.0), 1.0, 1e-12);
    close(b.soc(30.0 * 3600.0), 0.5, 1e-12);
    assert_eq!(b.soc(-1.0), 0.0);
}

#[test]
fn pwm_bridge_and_motor() {
    let p = Pwm::new(&PwmParams::default());
    close(p.duty(36.0), 0.5, 1e-15);
    assert_eq!(p.duty(80.0), 1.0);
    assert_eq!(p.duty(-5.0), 0.0);
    close(p.reference_voltage(0.25), 18.0, 1e-15);
    let h = HBridge::new(&HBridgeParams::default());
    close(h.output_voltage(0.5, 72.0, 100.0), 35.0, 1e-12);
    close(h.input_current(0.5, 100.0), 50.0, 1e-15);
    let m = DcMotor::new(&DcMotorParams::default());
    close(m.back_emf(1000.0), 20.0, 1e-12);
    close(m.torque(100.0), 2.0, 1e-12);
    close(m.current_rate(72.0, 0.0, 0.0), 7.2e5, 1e-12);
    // steady stall current V/Ra
    near(m.current_rate(72.0, 72.0 / 0.05, 0.0), 0.0, 1e-6);
}

#[test]
fn parameter_checks_name_the_key() {
    let mut b = BodyParams {
        mass_kg: -1.0,
        ..Default::default()
    };
    b.cg_to_front_axle_m = -2.0;
    b.cg_to_rear_axle_m = 1.0;
    let errs = b.check("body").errors;
    let keys: Vec<&str> = errs.iter().map(|e| e.key.as_str()).collect();
    assert!(keys.contains(&"body.mass_kg"), "{keys:?}");
    // a constraint between two keys names both, with both values
    let wheelbase = errs
        .iter()
        .find(|e| e.expected.contains("wheelbase"))
        .unwrap();
    assert_eq!(wheelbase.key, "body.cg_to_front_axle_m");
    assert!(
        wheelbase.value.contains("body.cg_to_rear_axle_m = 1"),
        "{wheelbase}"
    );
    let p = PwmParams {
        min_reference_voltage_v: 72.0,
        max_reference_voltage_v: 10.0,
    };
    let e = &p.check("pwm").errors[0];
    assert_eq!(
        e.to_string(),
        "pwm.min_reference_voltage_v = 72 and pwm.max_reference_voltage_v = 10: expected min_reference_voltage_v < max_reference_voltage_v"
    );
    let mut c = TorqueConverterParams::default();
    c.speed_ratio[3] = 0.55;
    assert_eq!(
        c.check("torque_converter").errors[0].key,
        "torque_converter.speed_ratio[3]"
    );
    c = TorqueConverterParams::default();
    c.torque_ratio.pop();
    assert_eq!(
        c.check("torque_converter").errors[0].key,
        "torque_converter.torque_ratio"
    );
}

#[test]
fn final_drive_is_the_differential_law_for_the_paper_layout() {
    use motodyn::powertrain::differential::{Differential, DifferentialParams, FinalDrive};
    let d = Differential::new(&DifferentialParams { ratio: 4.0 });
    let fd = FinalDrive::open_differential(&d);
    // eq. (16) by hand: ωD = 4·(10 + 12)/2 = 44 rad/s; each side 4·30/2 = 60 N·m
    assert_eq!(fd.input_speed(10.0, 12.0), 44.0);
    assert_eq!(fd.input_speed(10.0, 12.0), d.input_speed(10.0, 12.0));
    assert_eq!(fd.axle_torques(30.0), (60.0, 60.0));
    assert_eq!(fd.axle_torques(30.0).0, d.side_torque(30.0));
    // a chain to the rear wheel only: all of gD·TD on the rear axle, ωD = gD·ωr
    let rear = FinalDrive::single(3.0, false);
    assert_eq!(rear.axle_torques(10.0), (0.0, 30.0));
    assert_eq!(rear.input_speed(99.0, 5.0), 15.0);
}

fn pmsm() -> motodyn::powertrain::pmsm::Pmsm {
    motodyn::powertrain::pmsm::Pmsm::new(&motodyn::powertrain::pmsm::PmsmParams::default())
}

#[test]
fn pmsm_envelope_regen_capacity_and_field_weakening_current() {
    let m = pmsm();
    // Tp 110 N·m, Pp 35 kW: ωb = 318.18 rad/s; ωmax = 9000 rpm = 942.478 rad/s, knee at 95 %
    close(m.base_speed, 35000.0 / 110.0, 1e-15);
    close(m.drive_envelope(100.0), 110.0, 1e-15);
    close(m.drive_envelope(-100.0), 110.0, 1e-15);
    close(m.drive_envelope(500.0), 70.0, 1e-15);
    let wmax = rpm_to_rad_s(9000.0);
    close(
        m.drive_envelope(920.0),
        35000.0 / 920.0 * (wmax - 920.0) / (0.05 * wmax),
        1e-12,
    );
    assert_eq!(m.drive_envelope(950.0), 0.0);
    // regeneration: 60 N·m to 15 kW / 60 N·m = 250 rad/s, faded below 300 rpm
    let fade = rpm_to_rad_s(300.0);
    close(m.regen_capacity(10.0), 60.0 * 10.0 / fade, 1e-12);
    close(m.regen_capacity(-10.0), 60.0 * 10.0 / fade, 1e-12);
    close(m.regen_capacity(100.0), 60.0, 1e-15);
    close(m.regen_capacity(500.0), 30.0, 1e-15);
    assert_eq!(m.regen_capacity(0.0), 0.0);
    // id = Ich·(1 − ωb/ω): half of 150 A at twice the base speed, none below it
    close(m.d_current(2.0 * m.base_speed), 75.0, 1e-12);
    assert_eq!(m.d_current(300.0), 0.0);
}

#[test]
fn pmsm_losses_and_dc_power_by_hand() {
    let m = pmsm();
    // T = 70 N·m at 500 rad/s: iq = 200 A, id = 150·(1 − 318.18/500) = 54.545 A
    let id = 150.0 * (1.0 - 35000.0 / 110.0 / 500.0);
    let i2 = 200.0 * 200.0 + id * id;
    let l = m.losses(70.0, 500.0);
    close(l.copper_w, 0.012 * i2, 1e-12);
    close(l.inverter_w, 0.004 * i2, 1e-12);
    close(
        l.iron_w,
        600.0 * (500.0 / rpm_to_rad_s(9000.0)).powi(2),
        1e-12,
    );
    close(
        m.dc_power(70.0, 500.0),
        35000.0 + 0.016 * i2 + l.iron_w,
        1e-12,
    );
    // regenerating, the machine returns the shaft power less the losses
    let g = m.losses(-30.0, 500.0);
    close(
        m.dc_power(-30.0, 500.0),
        -15000.0 + g.copper_w + g.iron_w + g.inverter_w,
        1e-12,
    );
}

#[test]
fn pmsm_battery_limits_are_met_exactly() {
    use motodyn::powertrain::pmsm::{DcLimits, Pmsm};
    let m = pmsm();
    let b = Battery::new(&BatteryParams::default());
    // full battery: V = 72 V, 400 A < V/(2·Rb) = 720 A, so (72 − 0.05·400)·400 = 20.8 kW;
    // no charge at SOC 1 (the limit fades over the 0.02 below regen_soc_limit = 1)
    let l = m.dc_limits(&b, 1.0);
    close(l.discharge_w, 20800.0, 1e-12);
    assert_eq!(l.charge_w, 0.0);
    let half = m.dc_limits(&b, 0.5);
    close(half.charge_w, (68.9976 + 0.05 * 100.0) * 100.0, 1e-12);
    // halfway into the fade band
    let v99 = b.open_circuit_voltage(0.99);
    close(
        m.dc_limits(&b, 0.99).charge_w,
        (v99 + 0.05 * 100.0) * 100.0 * 0.5,
        1e-12,
    );
    // the limited torque draws exactly the limit, and is below the command
    for w in [200.0, 300.0, 700.0] {
        let t_cmd = m.drive_envelope(w);
        let t = m.limit_torque(t_cmd, w, &l);
        assert!(t < t_cmd, "ω {w}: {t} vs {t_cmd}");
        close(m.dc_power(t, w), 20800.0, 1e-12);
        // inside the limits the command passes unchanged
        let wide = DcLimits {
            discharge_w: 1e9,
            charge_w: 1e9,
        };
        assert_eq!(m.limit_torque(t_cmd, w, &wide), t_cmd);
    }
    // charging: a 60 N·m regeneration at 300 rad/s (18 kW) against a 5 kW charge limit
    let c = DcLimits {
        discharge_w: 1e5,
        charge_w: 5000.0,
    };
    let t = m.limit_torque(-60.0, 300.0, &c);
    assert!(t > -60.0 && t < 0.0, "{t}");
    close(m.dc_power(t, 300.0), -5000.0, 1e-12);
    // backwards the mirror image holds
    let tb = m.limit_torque(60.0, -300.0, &c);
    close(tb, -t, 1e-12);
    // the battery current delivers the power: V·ib − Rb·ib² = P, charging too
    for p in [20800.0, 3000.0, 0.0, -5000.0] {
        let ib = Pmsm::battery_current(p, 72.0, 0.05);
        close(72.0 * ib - 0.05 * ib * ib, p, 1e-12);
    }
    close(
        Pmsm::battery_current(-5000.0, 72.0, 0.0),
        -5000.0 / 72.0,
        1e-14,
    );
}

#[test]
fn pmsm_blends_regeneration_with_the_coast_share_first() {
    use motodyn::powertrain::pmsm::{DcLimits, Pmsm, PmsmParams};
    let wide = DcLimits {
        discharge_w: 1e9,
        charge_w: 1e9,
    };
    let m = pmsm();
    // at 200 rad/s the capacity is 60 N·m: a 20 N·m request is met by the machine
    let op = m.operate(200.0, 0.0, 20.0, &wide);
    close(op.torque_n_m, -20.0, 1e-15);
    close(op.brake_regen_n_m, 20.0, 1e-15);
    close(op.q_current_a, -20.0 / 0.35, 1e-14);
    // a request beyond the capacity: the machine gives 60, the brakes the rest
    let op = m.operate(200.0, 0.0, 100.0, &wide);
    close(op.torque_n_m, -60.0, 1e-15);
    close(op.brake_regen_n_m, 60.0, 1e-15);
    // half throttle drives with half the envelope
    close(m.operate(200.0, 0.5, 0.0, &wide).torque_n_m, 55.0, 1e-15);
    // coast regeneration (fraction 0.5, throttle closed) comes first: 30 N·m, then the
    // brakes' 20 → 50 in all, 20 for the brakes; a 40 N·m request is cut at the capacity
    let c = Pmsm::new(&PmsmParams {
        coast_regen_fraction: 0.5,
        ..Default::default()
    });
    let op = c.operate(200.0, 0.0, 20.0, &wide);
    close(op.torque_n_m, -50.0, 1e-15);
    close(op.brake_regen_n_m, 20.0, 1e-15);
    let op = c.operate(200.0, 0.0, 40.0, &wide);
    close(op.torque_n_m, -60.0, 1e-15);
    close(op.brake_regen_n_m, 30.0, 1e-15);
    // rolling backwards the regeneration opposes the rotation
    close(m.operate(-200.0, 0.0, 20.0, &wide).torque_n_m, 20.0, 1e-15);
    // a full battery takes nothing: the brakes' share is only what the losses absorb
    let full = DcLimits {
        discharge_w: 1e9,
        charge_w: 0.0,
    };
    let op = m.operate(200.0, 0.0, 20.0, &full);
    near(op.dc_power_w, 0.0, 1e-9);
    assert!(op.brake_regen_n_m > 0.0 && op.brake_regen_n_m < 20.0);
}

#[test]
fn cvt_ratio_map_lag_and_belt_loss_by_hand() {
    use motodyn::powertrain::cvt::{Cvt, CvtParams};
    let c = Cvt::new(&CvtParams {
        ratio_map_rpm: vec![4000.0, 6000.0, 8000.0],
        ratio_map: vec![2.5, 1.5, 0.8],
        time_constant_s: 0.4,
        efficiency: 0.9,
    })
    .unwrap();
    assert!(Cvt::new(&CvtParams::default()).is_none());
    // constant beyond the ends, linear between the points
    assert_eq!(c.target_ratio(rpm_to_rad_s(1000.0)), 2.5);
    assert_eq!(c.target_ratio(rpm_to_rad_s(9000.0)), 0.8);
    close(c.target_ratio(rpm_to_rad_s(5000.0)), 2.0, 1e-12);
    close(c.target_ratio(rpm_to_rad_s(7000.0)), 1.15, 1e-12);
    // dr/dt = (r* − r)/τ
    close(
        c.ratio_rate(2.5, rpm_to_rad_s(5000.0)),
        (2.0 - 2.5) / 0.4,
        1e-12,
    );
    // driving at speed the input supplies T/(η·r); braking back it gets T·(2 − 1/η)/r; the
    // loss is never negative and vanishes at rest
    let (t, w, r) = (20.0, 300.0, 1.6);
    close(c.input_torque(t, w, r), t / (0.9 * r), 1e-12);
    close(c.input_torque(-t, w, r), -t * (2.0 - 1.0 / 0.9) / r, 1e-12);
    assert_eq!(c.input_torque(t, 0.0, r), t / r);
    for (t, w) in [(20.0, 3.0), (-20.0, 3.0), (20.0, -0.5), (-5.0, -40.0)] {
        let win = w * r;
        let loss = c.input_torque(t, w, r) * win - t * w;
        assert!(loss >= 0.0, "T {t} ω {w}: loss {loss}");
    }
    // the checks name the key
    let bad = CvtParams {
        ratio_map_rpm: vec![4000.0, 3000.0],
        ratio_map: vec![1.0, 2.0],
        ..Default::default()
    };
    let keys: Vec<String> = bad
        .check("cvt")
        .errors
        .iter()
        .map(|e| e.key.clone())
        .collect();
    assert!(
        keys.contains(&"cvt.ratio_map_rpm[1]".to_string()),
        "{keys:?}"
    );
    assert!(keys.contains(&"cvt.ratio_map[1]".to_string()), "{keys:?}");
}

#[test]
fn fuel_per_revolution_and_bsfc_map_by_hand() {
    use motodyn::powertrain::fuel::{Fuel, FuelModel, FuelParams};
    assert!(Fuel::new(&FuelParams::default()).is_none());
    // 10 mg per revolution at 600 rpm = 10 rev/s: 100 mg/s, whatever the torque
    let f = Fuel::new(&FuelParams {
        model: FuelModel::PerRevolution,
        per_revolution_mg: 10.0,
        ..Default::default()
    })
    .unwrap();
    close(f.mass_rate(rpm_to_rad_s(600.0), 0.0), 1e-4, 1e-12);
    close(f.mass_rate(rpm_to_rad_s(600.0), -20.0), 1e-4, 1e-12);
    // a 2×2 map: at its middle the bilinear BSFC is 325 g/kWh; 30 N·m at 3000 rpm is
    // 9.4248 kW, so 325 g/kWh × 9.4248 kW = 0.85085 g/s
    let m = Fuel::new(&FuelParams {
        model: FuelModel::BsfcMap,
        bsfc_map_rpm: vec![2000.0, 4000.0],
        bsfc_map_torque_n_m: vec![10.0, 50.0],
        bsfc_map_g_per_kwh: vec![400.0, 300.0, 350.0, 250.0],
        ..Default::default()
    })
    .unwrap();
    let w = rpm_to_rad_s(3000.0);
    close(m.bsfc(w, 30.0) * 3.6e9, 325.0, 1e-12);
    close(m.mass_rate(w, 30.0), 325.0 * 30.0 * w / 3.6e9, 1e-12);
    // constant beyond the edges; no fuel while the engine is driven
    close(m.bsfc(rpm_to_rad_s(5000.0), 60.0) * 3.6e9, 250.0, 1e-12);
    close(m.bsfc(rpm_to_rad_s(1000.0), 5.0) * 3.6e9, 400.0, 1e-12);
    assert_eq!(m.mass_rate(w, -5.0), 0.0);
    // the checks name the key
    let bad = FuelParams {
        model: FuelModel::BsfcMap,
        bsfc_map_rpm: vec![2000.0, 4000.0],
        bsfc_map_torque_n_m: vec![10.0, 50.0],
        bsfc_map_g_per_kwh: vec![400.0, 300.0, 350.0],
        ..Default::default()
    };
    let keys: Vec<String> = bad
        .check("fuel")
        .errors
        .iter()
        .map(|e| e.key.clone())
        .collect();
    assert_eq!(keys, vec!["fuel.bsfc_map_g_per_kwh".to_string()]);
}

#[test]
fn wheel_bearings_follow_the_catalogue_moment_and_fade_through_zero_speed() {
    use motodyn::chassis::wheel_bearing::{WheelBearing, WheelBearingParams};
    use motodyn::vehicle::hubs::{HubLaw, ENTRIES};
    // absent by default (the study's wheels): no law, no ledger state
    assert!(WheelBearing::build(&WheelBearingParams::default()).is_none());
    let p = WheelBearingParams {
        friction_coefficient: 0.0015,
        bore_diameter_m: 0.025,
        seal_torque_n_m: 0.1,
        hold_speed_rad_s: 0.1,
    };
    assert!(p.check("hub.wheel_bearing").errors.is_empty());
    let b = WheelBearing::build(&p).unwrap();
    // M = M_seal + ½·μ·d·Fz = 0.1 + 0.5·0.0015·0.025·1000 = 0.1 + 0.01875 N·m
    close(b.moment(1000.0), 0.118_75, 1e-14);
    // a wheel off the ground (Fz ≤ 0) keeps only the seal drag
    close(b.moment(-50.0), 0.1, 1e-15);
    // at speed the fade is complete: tanh(10/0.1) = 1 to the last bit
    close(b.torque(10.0, 1000.0), 0.118_75, 1e-14);
    close(b.torque(-10.0, 1000.0), -0.118_75, 1e-14);
    // at ω = ω_hold/2: tanh(0.5) = 0.462117157260010
    close(
        b.torque(0.05, 1000.0),
        0.118_75 * 0.462_117_157_260_010,
        1e-13,
    );
    assert_eq!(b.torque(0.0, 1000.0), 0.0);
    // the registry names its ledger entry after the law
    assert_eq!(ENTRIES[0].0, "wheel_bearing");
    // every problem named by its key
    let bad = WheelBearingParams {
        friction_coefficient: -0.001,
        bore_diameter_m: f64::NAN,
        seal_torque_n_m: 0.0,
        hold_speed_rad_s: 0.0,
    };
    let keys: Vec<String> = bad
        .check("hub.wheel_bearing")
        .errors
        .iter()
        .map(|e| e.message())
        .collect();
    assert_eq!(keys.len(), 3, "{keys:?}");
    assert!(keys[0].starts_with("hub.wheel_bearing.friction_coefficient = -0.001"));
    assert!(keys[1].starts_with("hub.wheel_bearing.bore_diameter_m = NaN"));
    assert!(keys[2].starts_with("hub.wheel_bearing.hold_speed_rad_s = 0"));
}

#[test]
fn the_ledger_table_puts_every_entry_at_its_slot() {
    use motodyn::vehicle::Entry;
    let mut names: Vec<&str> = Vec::new();
    for (i, e) in Entry::ALL.iter().enumerate() {
        assert_eq!(e.slot(), i, "{e:?}");
        names.push(e.name());
    }
    let n = names.len();
    names.sort();
    names.dedup();
    assert_eq!(names.len(), n, "entry names must be unique");
    assert_eq!(
        Entry::ALL.last().map(|e| e.name()),
        Some("wheel_bearing"),
        "the hub components follow the fixed entries"
    );
}

#[test]
fn the_upshift_line_is_linear_in_the_throttle_between_its_two_speeds() {
    use motodyn::powertrain::gearbox::{Gearbox, GearboxParams};
    use motodyn::units::rpm_to_rad_s;
    let p = GearboxParams {
        ratios: vec![2.846, 2.125, 1.632],
        upshift_rpm: 9500.0,
        part_throttle_upshift_rpm: 4500.0,
        downshift_rpm: 3000.0,
        ..GearboxParams::default()
    };
    assert!(p.check("transmission").finish().is_ok());
    let gb = Gearbox::new(&p).unwrap();
    // hand values: 4500 + (9500 − 4500)·u rpm, u clamped to [0, 1]
    for (u, rpm) in [
        (0.0, 4500.0),
        (0.3, 6000.0),
        (1.0, 9500.0),
        (-0.2, 4500.0),
        (1.5, 9500.0),
    ] {
        let w = gb.upshift_speed(u);
        assert!(
            (w - rpm_to_rad_s(rpm)).abs() < 1e-12 * w,
            "u {u}: {w} rad/s"
        );
    }
    // the event rises through zero on the line, in every gear but the top one
    let w = rpm_to_rad_s(6000.0);
    assert!(gb.upshift_event(w * (1.0 - 1e-9), 0.3, 0) < 0.0);
    assert!(gb.upshift_event(w * (1.0 + 1e-9), 0.3, 1) > 0.0);
    assert_eq!(gb.upshift_event(2.0 * w, 0.3, 2), -1.0);
    // without the closed-throttle speed the line is the full-throttle speed at every throttle
    let flat = Gearbox::new(&GearboxParams {
        part_throttle_upshift_rpm: 0.0,
        ..p.clone()
    })
    .unwrap();
    assert_eq!(flat.upshift_speed(0.0), rpm_to_rad_s(9500.0));
    // checks that name both keys: above the full-throttle speed, and so low that an upshift
    // at closed throttle would fall below the downshift speed (4000 × 2.125/2.846 < 3000)
    for (part, want) in [
        (9600.0, "part_throttle_upshift_rpm <= upshift_rpm"),
        (4000.0, "downshift_rpm < part_throttle_upshift_rpm"),
    ] {
        let bad = GearboxParams {
            part_throttle_upshift_rpm: part,
            ..p.clone()
        };
        let msg = bad.check("transmission").finish().unwrap_err().to_string();
        assert!(
            msg.contains("transmission.part_throttle_upshift_rpm") && msg.contains(want),
            "{part}: {msg}"
        );
    }
}
