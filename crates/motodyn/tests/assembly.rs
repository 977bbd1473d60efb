//! The assembled vehicles: energy balance, load transfer, convergence, the paper's slip
//! spike, and finite outputs over every configuration.

use crate::common::{near, run, run_params};
use motodyn::presets::preset;
use motodyn::road::SURFACE_NAMES;
use motodyn::simulate::RunOptions;
use motodyn::units::rpm_to_rad_s;
use motodyn::vehicle::{DriveLayout, InitialCondition, ModelParams};

const PRESETS: [&str; 2] = ["paper-icem", "paper-em"];

fn opts(rtol: f64) -> RunOptions {
    RunOptions {
        rtol,
        ..Default::default()
    }
}

#[test]
fn energy_balance_closes_over_full_paper_runs() {
    for name in PRESETS {
        for surface in ["dry", "wet"] {
            let r = run(name, surface, &opts(1e-6));
            let e = &r.summary.energy;
            assert!(e.source_j > 1e5, "{name} {surface}: source {}", e.source_j);
            // work in = Δ(kinetic + magnetic) + drag + slip + converter + damper + … losses
            assert!(
                e.relative_residual < 1e-5,
                "{name} {surface}: residual {:e} of {:e} J",
                e.residual_j,
                e.source_j
            );
            // every loss is a dissipation
            for (what, v) in [
                ("drag", e.j(motodyn::vehicle::Entry::Drag)),
                ("tire", e.j(motodyn::vehicle::Entry::TireSlip)),
                ("converter", e.j(motodyn::vehicle::Entry::Converter)),
                ("damper", e.j(motodyn::vehicle::Entry::Damper)),
                (
                    "electrical",
                    e.j(motodyn::vehicle::Entry::ElectricalAndFriction),
                ),
            ] {
                assert!(v >= -1e-6 * e.source_j, "{name} {surface}: {what} loss {v}");
            }
        }
    }
}

#[test]
fn energy_balance_closes_with_every_option_on() {
    // gear efficiency, ground damper, rolling resistance, relaxation length, grade, headwind
    for name in PRESETS {
        for placement in ["series", "ground"] {
            let mut p = preset(name, "wet").unwrap();
            p.gear.efficiency = 0.95;
            p.gearbox.efficiency = 0.95;
            p.damper.placement = serde_json::from_str(&format!("\"{placement}\"")).unwrap();
            p.tire.rolling_resistance_coefficient = 0.015;
            p.tire.relaxation_length_m = 0.3;
            p.body.grade_deg = 2.0;
            p.body.headwind_km_per_h = 10.0;
            p.layout = DriveLayout::Rear;
            let r = run_params(&p, &opts(1e-6));
            let e = &r.summary.energy;
            assert!(
                e.relative_residual < 1e-5,
                "{name} {placement}: residual {:e}",
                e.relative_residual
            );
            assert!(
                e.j(motodyn::vehicle::Entry::Gear) > 0.0
                    && e.j(motodyn::vehicle::Entry::RollingResistance) > 0.0
                    && e.j(motodyn::vehicle::Entry::Grade) > 0.0
            );
        }
    }
}

#[test]
fn load_transfer_identity_at_every_output_step() {
    for name in PRESETS {
        let p = preset(name, "wet").unwrap();
        let r = run_params(
            &p,
            &RunOptions {
                duration_s: 5.0,
                output_interval_s: 1e-3,
                rtol: 1e-8,
                ..Default::default()
            },
        );
        let m = p.body.mass_kg;
        let (a, b, h) = (
            p.body.cg_to_front_axle_m,
            p.body.cg_to_rear_axle_m,
            p.body.cg_height_m,
        );
        let w = m * p.body.gravity_m_s2;
        for s in &r.samples {
            let o = &s.obs;
            let sum = o.drag_n + m * o.accel_m_s2;
            // n·(Fxf + Fxr) = Fd + m·g·sin β + m·dv/dt (β = 0, n = 1)
            near(o.fx_front_n + o.fx_rear_n, sum, 1e-9 * w);
            // eqs. (20)–(21) with a in the rear numerator
            near(o.fz_front_n, (-h * sum + b * w) / (a + b), 1e-9 * w);
            near(o.fz_rear_n, (h * sum + a * w) / (a + b), 1e-9 * w);
        }
        // and that acceleration is the derivative of the integrated speed (central
        // differences on a 1 ms grid, away from the first 0.1 s where the slip spike decays)
        for win in r.samples.windows(3).skip(100) {
            let dv = (win[2].obs.vx_m_s - win[0].obs.vx_m_s) / (win[2].t - win[0].t);
            near(win[1].obs.accel_m_s2, dv, 1e-2);
        }
    }
}

#[test]
fn converges_between_tolerances() {
    for name in PRESETS {
        for surface in ["dry", "wet"] {
            let a = run(name, surface, &opts(1e-6));
            let b = run(name, surface, &opts(1e-10));
            assert_eq!(a.samples.len(), b.samples.len());
            let vmax = b.samples.iter().map(|s| s.obs.vx_m_s).fold(0.0, f64::max);
            let mut worst: f64 = 0.0;
            for (x, y) in a.samples.iter().zip(&b.samples) {
                let (v6, v10) = (x.obs.vx_m_s, y.obs.vx_m_s);
                // relative to the speed, floored at 1 % of the top speed (t ≈ 0 has v ≈ 0)
                worst = worst.max((v6 - v10).abs() / v10.abs().max(0.01 * vmax));
            }
            assert!(
                worst < 1e-5,
                "{name} {surface}: speed differs by {worst:e} relative"
            );
        }
    }
}

#[test]
fn paper_initial_slip_spike() {
    // wheels at 800/(gFB·gD) = 100 rpm, vehicle at rest: κ = 2·r·ω/vth = 62.83
    let expected = 2.0 * 0.3 * rpm_to_rad_s(100.0) / 0.1;
    near(expected, 62.83, 5e-3);
    for surface in ["dry", "wet"] {
        let r = run(
            "paper-icem",
            surface,
            &RunOptions {
                duration_s: 0.5,
                ..opts(1e-6)
            },
        );
        let s0 = &r.samples[0];
        near(s0.obs.slip_front, expected, 1e-9);
        near(s0.obs.slip_rear, expected, 1e-9);
        near(r.summary.peak_slip_front, expected, 1e-9);
        // and it collapses within a few tens of milliseconds
        assert!(r.samples[10].obs.slip_front < 1.0);
    }
}

#[test]
fn no_nan_or_inf_in_any_configuration() {
    for name in PRESETS {
        for surface in SURFACE_NAMES {
            for layout in DriveLayout::ALL {
                for ic in InitialCondition::ALL {
                    let mut p: ModelParams = preset(name, surface).unwrap();
                    p.layout = layout;
                    p.initial_condition = ic;
                    let r = run_params(&p, &opts(1e-6));
                    let tag = format!("{name} {surface} {} {}", layout.name(), ic.name());
                    assert_eq!(r.samples.len(), 2001, "{tag}");
                    for s in &r.samples {
                        let vals = motodyn::output::row_values(p.powertrain, s);
                        assert!(vals.iter().all(|v| v.is_finite()), "{tag} at t = {}", s.t);
                    }
                    let js = serde_json::to_value(&r.summary).unwrap();
                    assert!(!js.to_string().contains("NaN"), "{tag}");
                    assert!(r.summary.final_speed_km_per_h > 5.0, "{tag}: it moves");
                }
            }
        }
    }
}

#[test]
fn lower_friction_roads_cover_less_distance() {
    for name in PRESETS {
        let d = |s: &str| run(name, s, &opts(1e-6)).summary.distance_m;
        let (dry, wet, snow, ice) = (d("dry"), d("wet"), d("snow"), d("ice"));
        assert!(wet > snow && snow > ice, "{name}: {dry} {wet} {snow} {ice}");
        if name == "paper-icem" {
            // traction-limited: the lower peak friction of the wet road costs distance
            assert!(dry > wet, "{name}: dry {dry} wet {wet}");
        } else {
            // the EM never asks for more than ~0.04 slip, where the wet curve of docs/model.md §3 is
            // the stiffer one (B·C·D 22.6 vs 19.0): wet is within 1 % of dry, not below it
            assert!(
                (wet - dry).abs() < 0.01 * dry,
                "{name}: dry {dry} wet {wet}"
            );
        }
    }
}
