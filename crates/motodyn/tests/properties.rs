//! Property tests over random valid scenarios within the documented ranges.

use motodyn::presets::preset;
use motodyn::road::Surface;
use motodyn::simulate::{simulate, RunOptions, RunResult};
use motodyn::vehicle::{DriveLayout, InitialCondition, ModelParams, Vehicle};
use proptest::prelude::*;

fn scenario() -> impl Strategy<Value = ModelParams> {
    (
        prop_oneof![Just("paper-icem"), Just("paper-em"), Just("scooter-125")],
        prop_oneof![
            Just("dry"),
            Just("wet"),
            Just("snow"),
            Just("ice"),
            Just("custom")
        ],
        (4.0..14.0f64, 1.2..2.5f64, 0.1..1.1f64, -1.0..1.0f64),
        prop_oneof![
            Just(DriveLayout::Differential),
            Just(DriveLayout::Rear),
            Just(DriveLayout::Front)
        ],
        prop_oneof![Just(InitialCondition::Paper), Just(InitialCondition::Rest)],
        (50.0..400.0f64, -5.0..8.0f64, -30.0..30.0f64, 0.2..1.0f64),
        (0.0..0.03f64, prop_oneof![Just(0.0), 0.05..0.5f64]),
    )
        .prop_map(
            |(
                name,
                surface,
                (b, c, d, e),
                layout,
                ic,
                (m, grade, wind, throttle),
                (crr, sigma),
            )| {
                let mut p =
                    preset(name, if surface == "custom" { "dry" } else { surface }).unwrap();
                if surface == "custom" {
                    p.surface = Surface {
                        name: "custom".into(),
                        coefficients: motodyn::chassis::tire::MagicFormula { b, c, d, e },
                        contaminant_depth_mm: 0.0,
                        contaminant_density_kg_per_m3: 1000.0,
                    };
                }
                p.layout = layout;
                p.initial_condition = ic;
                p.body.mass_kg = m;
                p.body.grade_deg = grade;
                p.body.headwind_km_per_h = wind;
                p.throttle = throttle;
                p.tire.rolling_resistance_coefficient = crr;
                p.tire.relaxation_length_m = sigma;
                p
            },
        )
}

/// Run; a solver that gives up must do so cleanly (time inside the run, finite rows so far),
/// and the case is then left out of the physical properties (`None`). Known to happen: a
/// motorcycle held at a standstill on a grade by rolling resistance (1 mm/s regularisation) with
/// a relaxation length — see docs/decisions.md.
fn run(p: &ModelParams, duration_s: f64) -> Option<RunResult> {
    let v = Vehicle::new(p).expect("strategy stays inside the documented ranges");
    let opts = RunOptions {
        duration_s,
        max_steps: 200_000,
        ..Default::default()
    };
    match simulate(&v, &opts) {
        Ok(r) => Some(r),
        Err(f) => {
            assert!(
                f.error.time_s() > 0.0 && f.error.time_s() <= duration_s,
                "{}",
                f.error
            );
            assert!(!f.summary.complete);
            for s in &f.samples {
                assert!(motodyn::output::row_values(p.powertrain, s)
                    .iter()
                    .all(|x| x.is_finite()));
            }
            None
        }
    }
}

/// Whether a run asked more of a tire than its peak friction for at least half a second after
/// the start (the paper's initial condition spikes the slip for a few milliseconds).
fn traction_limited(p: &ModelParams, r: &RunResult) -> bool {
    let (k_peak, _) = p.surface.coefficients.peak();
    let dt = r.samples[1].t - r.samples[0].t;
    let over = r
        .samples
        .iter()
        .filter(|s| {
            s.t > 0.2 && (s.obs.slip_front.abs() > k_peak || s.obs.slip_rear.abs() > k_peak)
        })
        .count();
    over as f64 * dt >= 0.5
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, ..ProptestConfig::default() })]

    #[test]
    fn finite_outputs_energy_balance_and_load_transfer(p in scenario()) {
        let Some(r) = run(&p, 8.0) else { return Ok(()) };
        let n = p.body.wheels_per_axle as f64;
        let m = p.body.mass_kg;
        let g = p.body.gravity_m_s2;
        let beta = p.body.grade_deg.to_radians();
        for s in &r.samples {
            let v = motodyn::output::row_values(p.powertrain, s);
            prop_assert!(v.iter().all(|x| x.is_finite()), "non-finite at t = {}", s.t);
            let o = &s.obs;
            // n·(Fxf + Fxr) = Fd + m·g·sin β + m·dv/dt at every output step
            let lhs = n * (o.fx_front_n + o.fx_rear_n);
            let rhs = o.drag_n + m * g * beta.sin() + m * o.accel_m_s2;
            prop_assert!((lhs - rhs).abs() <= 1e-9 * m * g, "load transfer at t = {}: {lhs} vs {rhs}", s.t);
        }
        let e = &r.summary.energy;
        let scale = e.source_j.abs().max(e.stored_change_j.abs()).max(1.0);
        prop_assert!(e.residual_j.abs() <= 1e-5 * scale, "energy residual {} of {}", e.residual_j, scale);
    }

    #[test]
    fn no_road_gives_more_acceleration_than_its_friction_allows(p in scenario()) {
        // The issue asks "wet never accelerates faster than dry". That is false in this model:
        // with the coefficients of docs/model.md §3 the wet curve is the stiffer one below ~0.05 slip
        // (B·C·D 22.6 vs 19.0), and this property test found runs below the friction limit
        // that go further or peak higher on wet (docs/decisions.md). What holds on every road,
        // and is what makes a wet road slower when grip matters, is the friction bound:
        // m·a ≤ μpeak·W − Fd − m·g·sin β at every instant, with μpeak(wet) < μpeak(dry).
        let Some(r) = run(&p, 10.0) else { return Ok(()) };
        // the bound is D, the largest |μ| of the Magic Formula at any slip: `peak()` looks for
        // the peak within slips up to 1 (what an ABS can target), and a curve with C > 1 that
        // peaks beyond κ = 1 (e.g. B 4, C 1.2, E 0.91, found by this test) gives more there
        let mu_peak = p.surface.coefficients.d;
        let m = p.body.mass_kg;
        let beta = p.body.grade_deg.to_radians();
        let w = m * p.body.gravity_m_s2 * beta.cos();
        for s in &r.samples {
            let limit = (mu_peak * w - s.obs.drag_n - m * p.body.gravity_m_s2 * beta.sin()) / m;
            prop_assert!(s.obs.accel_m_s2 <= limit + 1e-9 * p.body.gravity_m_s2, "t = {}: a = {} > {}", s.t, s.obs.accel_m_s2, limit);
        }
    }

    #[test]
    fn more_mass_never_gives_a_higher_wheel_speed_unless_traction_limited(p in scenario(), extra in 10.0..100.0f64) {
        // The issue asks "more mass never gives a higher speed at 20 s". When the run ends at
        // the engine's speed limit, a heavier motorcycle needs less slip for the same drag, so
        // its *vehicle* speed can be a little higher (found by this test). The driven wheels'
        // rim speed r·ω, which the powertrain sets, never is.
        let mut light = p.clone();
        light.body.grade_deg = light.body.grade_deg.abs();
        let mut heavy = light.clone();
        heavy.body.mass_kg = (light.body.mass_kg + extra).min(500.0);
        let (Some(rl), Some(rh)) = (run(&light, 20.0), run(&heavy, 20.0)) else { return Ok(()) };
        if !traction_limited(&light, &rl) && !traction_limited(&heavy, &rh) {
            let rim = |r: &RunResult| {
                let o = &r.samples.last().unwrap().obs;
                let w = match light.layout {
                    DriveLayout::Differential => 0.5 * (o.omega_front + o.omega_rear),
                    DriveLayout::Rear | DriveLayout::Chain => o.omega_rear,
                    DriveLayout::Front => o.omega_front,
                };
                w * light.tire.rolling_radius_m
            };
            prop_assert!(rim(&rh) <= rim(&rl) * (1.0 + 1e-6) + 1e-9, "heavy rim speed {} > light {}", rim(&rh), rim(&rl));
        }
    }
}
