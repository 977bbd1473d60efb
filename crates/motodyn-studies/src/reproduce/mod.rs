//! Reproduction of the study: its four cases (ICEM and EM, dry and wet, 20 s), every number
//! it publishes beside the model's, and runs that explain each difference.
//!
//! [`published`] holds the paper's numbers (typed in once); this module runs the cases and
//! the analyses (every value of the findings comes from a run, a fit or a preset); the
//! report (Markdown, JSON, figures) is rendered from the result in [`Reproduction::markdown`]
//! and [`Reproduction::write`].

pub mod published;

use published::{value as paper, PaperCase, Quantity, PRINTED_MOTOR_CONSTANT_V_PER_RPM, PUBLISHED};

use crate::fit::{FitParam, FitProblem, Target};
use crate::plot::{self, Curve3Chart, LineChart, PlotError, Row, Series, Series3, Stack, PALETTE};
use motodyn::chassis::body::{Body, LiftOff};
use motodyn::chassis::tire::Tire;
use motodyn::presets::preset;
use motodyn::road::Environment;
use motodyn::road::{Surface, SURFACE_NAMES};
use motodyn::scenario::FORMAT_VERSION;
use motodyn::simulate::{simulate, Sample, Summary};
use motodyn::units::{km_h_to_m_s, m_s_to_km_h, rad_s_to_rpm};
use motodyn::vehicle::{ModelParams, Vehicle};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// One of the paper's cases.
#[derive(Debug, Clone)]
pub struct Case {
    /// Which of the paper's cases.
    pub id: PaperCase,
    /// `ICEM dry`, …
    pub name: String,
    /// Preset.
    pub preset: &'static str,
    /// Surface.
    pub surface: &'static str,
    /// Rows.
    pub samples: Vec<Sample>,
    /// Summary.
    pub summary: Summary,
}

/// One published number beside the model's.
#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    /// Case.
    pub case: String,
    /// Quantity.
    pub quantity: String,
    /// Published value.
    pub paper: f64,
    /// When the paper says it occurs, s.
    pub paper_time_s: Option<f64>,
    /// Model value.
    pub model: f64,
    /// When it occurs in the model, s.
    pub model_time_s: Option<f64>,
    /// (model − paper)/|paper|.
    pub relative_difference: f64,
}

/// The paper metric on one surface.
#[derive(Debug, Clone, Serialize)]
pub struct SurfaceMetric {
    /// Preset.
    pub preset: String,
    /// Surface.
    pub surface: String,
    /// Speed at the end of the 20 s full-throttle run, km/h.
    pub speed_km_per_h: f64,
    /// Settled front slip.
    pub slip_front: f64,
    /// Settled rear slip.
    pub slip_rear: f64,
    /// When the slips settle (2 % band), s (the later of the two).
    pub settled_at_s: Option<f64>,
}

/// A sensitivity or consistency finding, with the numbers behind it.
#[derive(Debug, Clone, Serialize)]
pub struct Finding {
    /// Short title.
    pub title: String,
    /// Explanation with the computed numbers.
    pub text: String,
    /// The numbers (name, value).
    pub numbers: Vec<(String, f64)>,
}

/// The whole reproduction.
#[derive(Debug, Clone)]
pub struct Reproduction {
    /// The four cases.
    pub cases: Vec<Case>,
    /// Published vs model.
    pub comparisons: Vec<Comparison>,
    /// The paper metric on every surface.
    pub surfaces: Vec<SurfaceMetric>,
    /// Explanations.
    pub findings: Vec<Finding>,
}

fn run_params(p: &ModelParams) -> (Vec<Sample>, Summary) {
    let v = Vehicle::new(p).expect("preset parameters are valid");
    let r = simulate(&v, &Default::default()).expect("paper runs finish");
    (r.samples, r.summary)
}

fn case(id: PaperCase) -> Case {
    let (samples, summary) = run_params(&preset(id.preset(), id.surface()).expect("preset"));
    Case {
        id,
        name: id.name().to_string(),
        preset: id.preset(),
        surface: id.surface(),
        samples,
        summary,
    }
}

fn model_value(c: &Case, quantity: Quantity) -> (f64, Option<f64>) {
    let s = &c.summary;
    match quantity {
        Quantity::SpeedAt20s => (s.final_speed_km_per_h, None),
        Quantity::FinalSlipFront => (s.final_slip_front, None),
        Quantity::FinalSlipRear => (s.final_slip_rear, None),
        Quantity::InitialSlipFront => (c.samples[0].obs.slip_front, Some(0.0)),
        Quantity::InitialSlipRear => (c.samples[0].obs.slip_rear, Some(0.0)),
        Quantity::PeakSlipFront => (s.peak_slip_front, Some(s.peak_slip_front_time_s)),
        Quantity::PeakSlipRear => (s.peak_slip_rear, Some(s.peak_slip_rear_time_s)),
    }
}

/// First time the rear slip falls to `level` after the start, by linear interpolation.
fn time_slip_falls_to(samples: &[Sample], level: f64, rear: bool) -> Option<f64> {
    let k = |s: &Sample| {
        if rear {
            s.obs.slip_rear
        } else {
            s.obs.slip_front
        }
    };
    samples.windows(2).find_map(|w| {
        let (a, b) = (k(&w[0]), k(&w[1]));
        (a >= level && b < level).then(|| w[0].t + (w[1].t - w[0].t) * (a - level) / (a - b))
    })
}

fn fit1(preset_name: &str, surface: &str, param: &str, target: f64) -> Option<(f64, f64, usize)> {
    let problem = FitProblem {
        scenario: format!(
            "format = {FORMAT_VERSION}\npreset = \"{preset_name}\"\nsurface = \"{surface}\"\n"
        ),
        overrides: vec![],
        params: vec![FitParam::parse(param).ok()?],
        targets: vec![Target::Scalar {
            field: "final_speed_km_per_h".into(),
            value: target,
        }],
    };
    let r = problem.solve().ok()?;
    Some((r.values[0].1, r.residuals[0].model, r.simulations))
}

/// Where a range of peak friction D sits among the surfaces of docs/model.md §3.
fn describe_friction(lo: f64, hi: f64) -> String {
    let wet_d = Surface::named("wet").expect("surface").coefficients.d;
    let near = |d: f64| {
        SURFACE_NAMES
            .iter()
            .filter_map(|n| Surface::named(n).map(|s| (n, s.coefficients.d)))
            .min_by(|a, b| (a.1 - d).abs().total_cmp(&(b.1 - d).abs()))
            .map(|(n, d)| format!("{n} (D = {d})"))
            .unwrap_or_default()
    };
    let (a, b) = (near(lo), near(hi));
    if a == b {
        format!("about the friction of {a}, not of wet tarmac (D = {wet_d})")
    } else {
        format!("the friction of {a} to {b}, not of wet tarmac (D = {wet_d})")
    }
}

fn pct(x: f64) -> String {
    format!("{:+.1} %", 100.0 * x)
}

/// Run the study and every analysis.
pub fn reproduce() -> Reproduction {
    let cases: Vec<Case> = PaperCase::ALL.into_iter().map(case).collect();
    let by = |id: PaperCase| cases.iter().find(|c| c.id == id).expect("case");
    let comparisons = PUBLISHED
        .iter()
        .map(|e| {
            let (model, mt) = model_value(by(e.case), e.quantity);
            Comparison {
                case: e.case.name().into(),
                quantity: e.quantity.label().into(),
                paper: e.value,
                paper_time_s: e.time_s,
                model,
                model_time_s: mt,
                relative_difference: (model - e.value) / e.value.abs(),
            }
        })
        .collect();

    let mut surfaces = Vec::new();
    for p in ["paper-icem", "paper-em"] {
        for s in SURFACE_NAMES {
            let (_, sum) = run_params(&preset(p, s).expect("preset"));
            surfaces.push(SurfaceMetric {
                preset: p.into(),
                surface: s.into(),
                speed_km_per_h: sum.final_speed_km_per_h,
                slip_front: sum.final_slip_front,
                slip_rear: sum.final_slip_rear,
                settled_at_s: sum
                    .slip_settle_time_front_s
                    .zip(sum.slip_settle_time_rear_s)
                    .map(|(f, r)| f.max(r)),
            });
        }
    }
    let findings = findings(&cases);
    Reproduction {
        cases,
        comparisons,
        surfaces,
        findings,
    }
}

fn findings(cases: &[Case]) -> Vec<Finding> {
    use PaperCase::*;
    use Quantity::*;
    let by = |id: PaperCase| cases.iter().find(|c| c.id == id).expect("case");
    let mut out = Vec::new();
    let icem = preset("paper-icem", "dry").expect("preset");
    let em = preset("paper-em", "dry").expect("preset");
    let wet_d = Surface::named("wet").expect("surface").coefficients.d;
    let (idry, iwet, edry) = (by(IcemDry), by(IcemWet), by(EmDry));

    // 1. what limits the speed at 20 s
    let last = |c: &Case| *c.samples.last().expect("rows");
    let rpm_end = rad_s_to_rpm(last(idry).obs.prime_speed);
    let rpm_end_wet = rad_s_to_rpm(last(iwet).obs.prime_speed);
    let em_rpm = rad_s_to_rpm(last(edry).obs.prime_speed);
    let em_noload_rpm =
        rad_s_to_rpm(em.battery.nominal_voltage_v / em.motor.motor_constant_v_s_per_rad);
    let d_range = format!("surface.d=0.02:{wet_d}:0.5");
    let d_needed_icem = fit1("paper-icem", "wet", &d_range, paper(IcemWet, SpeedAt20s));
    let d_needed_em = fit1("paper-em", "wet", &d_range, paper(EmWet, SpeedAt20s));
    let mut text = format!(
        "In the model the ICEM is not traction-limited at the end of the run: its engine turns at {rpm_end:.0} rpm (dry) and \
         {rpm_end_wet:.0} rpm (wet) at 20 s, in the fade band just above its {:.0} rpm maximum speed, so the speed at 20 s is \
         fixed by the maximum engine speed, the ratios gFB·gD = {:.0}, the slip of the series damper and the tire slip. The road \
         only changes the small final slip; wet and dry end within {:.1} km/h of each other. The EM ends with its motor at \
         {em_rpm:.0} rpm against a no-load speed V0/k = {em_noload_rpm:.0} rpm: it is limited by back-EMF and drag, again not \
         by the road. ",
        icem.engine.max_speed_rpm,
        icem.gear.ratio * icem.differential.ratio,
        (idry.summary.final_speed_km_per_h - iwet.summary.final_speed_km_per_h).abs()
    );
    let mut numbers = vec![
        ("ICEM engine speed at 20 s, dry (rpm)".into(), rpm_end),
        ("ICEM engine speed at 20 s, wet (rpm)".into(), rpm_end_wet),
        ("EM motor speed at 20 s, dry (rpm)".into(), em_rpm),
    ];
    match (d_needed_icem, d_needed_em) {
        (Some((di, vi, ni)), Some((de, ve, ne))) => {
            text.push_str(&format!(
                "For the wet road to cost what the paper reports, the wet peak friction D would have to fall from {wet_d} to \
                 {di:.3} for the ICEM (giving {vi:.2} km/h, fitted in {ni} runs) and to {de:.3} for the EM ({ve:.2} km/h, {ne} runs) \
                 — {}. With the paper's printed inputs the \
                 wet-road speeds cannot be reached; they suggest the paper's runs were traction-limited, which its own driveline \
                 (full-throttle torque far above the friction limit, speed capped by the engine) does not give.",
                describe_friction(di.min(de), di.max(de))
            ));
            numbers.push(("wet D for the paper's ICEM wet speed".into(), di));
            numbers.push(("wet D for the paper's EM wet speed".into(), de));
        }
        _ => text.push_str(&format!(
            "The fit of the wet peak friction D to the paper's wet speeds did not converge within [0.02, {wet_d}]."
        )),
    }
    out.push(Finding {
        title: "Speed at 20 s: what limits it, and what the wet values would need".into(),
        text,
        numbers,
    });

    // 2. EM motor constant fitted to the dry case, wet predicted
    if let Some((k, v, n)) = fit1(
        "paper-em",
        "dry",
        &format!(
            "motor.motor_constant_v_s_per_rad=0.005:0.06:{}",
            em.motor.motor_constant_v_s_per_rad
        ),
        paper(EmDry, SpeedAt20s),
    ) {
        let printed_v_s_per_rad = PRINTED_MOTOR_CONSTANT_V_PER_RPM * 60.0 / std::f64::consts::TAU;
        let (dry_target, wet_target) = (paper(EmDry, SpeedAt20s), paper(EmWet, SpeedAt20s));
        let mut p = preset("paper-em", "wet").expect("preset");
        p.motor.motor_constant_v_s_per_rad = k;
        let (_, s) = run_params(&p);
        out.push(Finding {
            title: "EM: motor constant fitted to the dry case, wet case predicted".into(),
            text: format!(
                "`motodyn fit` of the motor constant k to the dry speed at 20 s ({dry_target} km/h) gives k = {k:.5} V·s/rad \
                 ({v:.3} km/h, {n} runs; the spec's traction-sized default is {}, the paper's printed {PRINTED_MOTOR_CONSTANT_V_PER_RPM:e} V/rpm \
                 = {printed_v_s_per_rad:.1e} V·s/rad cannot move the vehicle). With that k the wet case is predicted at {:.2} km/h against the paper's \
                 {wet_target} km/h ({}). The fitted motor reproduces the dry number by construction; the wet number stays out of reach \
                 for the reason of the first finding.",
                em.motor.motor_constant_v_s_per_rad,
                s.final_speed_km_per_h,
                pct((s.final_speed_km_per_h - wet_target) / wet_target)
            ),
            numbers: vec![
                ("fitted k (V·s/rad)".into(), k),
                ("EM wet predicted speed (km/h)".into(), s.final_speed_km_per_h),
            ],
        });
    }

    // 3. final slips: an open differential splits the torque equally
    let body = Body::new(&icem.body, &Environment::of(&icem.body));
    let tire = Tire::new(&icem.tire);
    let mut numbers = Vec::new();
    let mut parts = Vec::new();
    let em_params = preset("paper-em", "dry").expect("preset").body;
    let em_body = Body::new(&em_params, &Environment::of(&em_params));
    for (id, body) in [
        (IcemDry, body),
        (IcemWet, body),
        (EmDry, em_body),
        (EmWet, em_body),
    ] {
        let (name, surface, model) = (id.name(), id.surface(), by(id));
        let v_kmh = paper(id, SpeedAt20s);
        let (kf, kr) = (paper(id, FinalSlipFront), paper(id, FinalSlipRear));
        let mf = Surface::named(surface).expect("surface").coefficients;
        let v = km_h_to_m_s(v_kmh);
        let fd = body.drag_force(v);
        // quasi-static loads at the paper's speed with the paper's slips
        let lt = body.solve_load_transfer(
            mf.friction_coefficient(kf),
            mf.friction_coefficient(kr),
            fd,
            0.0,
            LiftOff::None,
        );
        let ratio = lt.fx_front_n / lt.fx_rear_n;
        let accel = lt.accel_m_s2;
        let o = last(model).obs;
        parts.push(format!(
            "{name}: the paper's slips {kf}/{kr} would need Fxf/Fxr = {ratio:.1} (front {:.0} N, rear {:.0} N); together they \
             push {:.0} N against {fd:.0} N of drag at {v_kmh} km/h, an acceleration of {accel:.2} m/s² where the paper's speed \
             is constant. The model's open differential gives Fxf/Fxr = {:.4} at 20 s (front {:.1} N, rear {:.1} N), which \
             balances the drag.",
            lt.fx_front_n,
            lt.fx_rear_n,
            lt.fx_front_n + lt.fx_rear_n,
            o.fx_front_n / o.fx_rear_n,
            o.fx_front_n,
            o.fx_rear_n
        ));
        numbers.push((
            format!("{name}: force ratio implied by the paper's slips"),
            ratio,
        ));
        numbers.push((
            format!("{name}: acceleration implied by the paper's slips (m/s²)"),
            accel,
        ));
    }
    out.push(Finding {
        title: "Final slips: an open differential cannot give front and rear slips that different".into(),
        text: format!(
            "An ideal open differential delivers gD·TD/2 to each side shaft, so with equal wheels the two tire forces are \
             equal at steady speed and the two slips differ only through the normal loads. {} The paper's final slips are \
             therefore not consistent with its own drivetrain and speeds: they match neither an equal torque split nor a \
             steady state.",
            parts.join(" ")
        ),
        numbers,
    });

    // 4. initial rear slip
    let r = tire.radius_m;
    let vth = tire.vth_m_s;
    let mut numbers = Vec::new();
    let mut parts = Vec::new();
    for id in [IcemDry, IcemWet] {
        let (name, target, model) = (id.name(), paper(id, InitialSlipRear), by(id));
        let t = time_slip_falls_to(&model.samples, target, true);
        let omega = target * vth / (2.0 * r);
        parts.push(format!(
            "{name}: the model's rear slip falls through {target} at t = {} s; a rear slip of {target} at t = 0 needs the rear \
             wheel at {:.1} rpm instead of the {:.1} rpm the ratios give.",
            t.map_or("—".into(), |t| format!("{t:.4}")),
            rad_s_to_rpm(omega),
            rad_s_to_rpm(model.samples[0].obs.omega_rear)
        ));
        numbers.push((
            format!("{name}: time the model's rear slip passes the paper's initial value (s)"),
            t.unwrap_or(f64::NAN),
        ));
    }
    let front0 = paper(IcemDry, InitialSlipFront);
    out.push(Finding {
        title: format!("Initial slips: {front0} on both wheels"),
        text: format!(
            "The front value {front0} = 2·r·ω/vth is reproduced exactly: the driveline starts at 800 rpm with the vehicle at rest \
             (docs/model.md §18). The paper's rear values cannot both start from the same driveline: the ideal differential turns both \
             wheels at the same speed when the damper carries no slip. {} The paper's rear values equal the model's a \
             few hundredths of a second into the model's decay (times above); whether the paper read them there cannot be \
             told from its text.",
            parts.join(" ")
        ),
        numbers,
    });

    // 5. EM early peak slip
    let mut rows = Vec::new();
    for (label, f) in [
        ("series damper (paper)", None),
        ("damper to ground (rigid coupling)", Some("ground")),
    ] {
        let mut p = preset("paper-em", "dry").expect("preset");
        if let Some(pl) = f {
            p.damper.placement = serde_json::from_str(&format!("\"{pl}\"")).expect("placement");
        }
        let (samples, s) = run_params(&p);
        let early = samples
            .iter()
            .take_while(|x| x.t <= 0.1)
            .map(|x| x.obs.slip_front)
            .fold(f64::NEG_INFINITY, f64::max);
        rows.push((label, s.peak_slip_front, s.peak_slip_front_time_s, early));
    }
    let (peak, peak_t) = (
        paper(EmDry, PeakSlipFront),
        published::time(EmDry, PeakSlipFront).unwrap_or(0.0),
    );
    out.push(Finding {
        title: format!("EM: the early front slip peak ({peak} at {peak_t} s)"),
        text: format!(
            "With the paper's series damper the motor torque reaches the wheels only as the coupling slips, so the front slip \
             peaks late: {:.3} at {:.2} s (largest within the first 0.1 s: {:.3}). With the damper to ground (motor rigidly \
             geared to the wheels) the stall torque reaches the wheels at once: peak {:.3} at {:.2} s (largest within 0.1 s: \
             {:.3}), {:.1} times below the paper's {peak}. An early peak needs the torque to arrive at once, which the \
             paper's printed series coupling does not give; its height needs more stall torque than the spec's motor has.",
            rows[0].1,
            rows[0].2,
            rows[0].3,
            rows[1].1,
            rows[1].2,
            rows[1].3,
            peak / rows[1].1
        ),
        numbers: vec![
            ("EM peak front slip, series".into(), rows[0].1),
            ("EM peak front slip time, series (s)".into(), rows[0].2),
            ("EM peak front slip, ground".into(), rows[1].1),
            ("EM peak front slip time, ground (s)".into(), rows[1].2),
        ],
    });

    // 6. EM wet peaks: the paper's wheelspin needs more torque than the model's EM has
    let ewet = by(EmWet);
    let (spin_f, spin_r) = (paper(EmWet, PeakSlipFront), paper(EmWet, PeakSlipRear));
    let spin_t = published::time(EmWet, PeakSlipRear).unwrap_or(0.0);
    let (_, mu_wet) = Surface::named("wet").expect("surface").coefficients.peak();
    let use_of_grip = |s: &Sample| {
        let f = if s.obs.fz_front_n > 0.0 {
            s.obs.fx_front_n.abs() / (mu_wet * s.obs.fz_front_n)
        } else {
            0.0
        };
        let r = if s.obs.fz_rear_n > 0.0 {
            s.obs.fx_rear_n.abs() / (mu_wet * s.obs.fz_rear_n)
        } else {
            0.0
        };
        f.max(r)
    };
    let (t_max, grip_max) = ewet
        .samples
        .iter()
        .map(|s| (s.t, use_of_grip(s)))
        .fold((0.0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
    out.push(Finding {
        title: format!("EM wet: the paper's wheelspin (front {spin_f}, rear {spin_r} at {spin_t} s)"),
        text: format!(
            "Slips of {spin_f} and {spin_r} mean spinning wheels, i.e. tire forces at the friction limit. In the model the EM on the \
             wet road uses at most {:.0} % of the available grip (largest |Fx|/(μpeak·Fz) of either wheel, at t = {t_max:.2} s), \
             so its slips stay at {:.3} (front) and {:.3} (rear): the motor's torque through the gearbox, the series damper \
             and the differential cannot spin a wheel on wet tarmac. The paper's values need a motor with more than {:.1} \
             times that torque at the wheels; with its printed k = {PRINTED_MOTOR_CONSTANT_V_PER_RPM:e} V/rpm it would have far less.",
            100.0 * grip_max,
            ewet.summary.peak_slip_front,
            ewet.summary.peak_slip_rear,
            1.0 / grip_max.max(1e-9)
        ),
        numbers: vec![
            ("EM wet: largest share of the wet grip used".into(), grip_max),
            ("EM wet: time of that largest share (s)".into(), t_max),
        ],
    });

    out
}

fn fmt_value(v: f64) -> String {
    if v.abs() >= 10.0 {
        format!("{v:.2}")
    } else if v.abs() >= 0.01 {
        format!("{v:.4}")
    } else {
        format!("{v:.5}")
    }
}

fn fmt_time(t: Option<f64>) -> String {
    t.map_or(String::new(), |t| format!(" at {t:.2} s"))
}

impl Reproduction {
    /// The report as Markdown; figures are linked as `{prefix}figN….png`; `command` is the
    /// command line that made it (the report says so).
    pub fn markdown(&self, prefix: &str, command: &str) -> String {
        let mut m = String::new();
        m.push_str("# Reproduction of the study\n\n");
        m.push_str(&format!("Generated by `{command}` — do not edit by hand. "));
        m.push_str(
            "The four cases of the paper \
             (ICEM and EM, dry and wet, 20 s at full throttle) are run with the presets `paper-icem` and `paper-em` \
             (`scenarios/`), which hold the values the paper prints and, where it prints none, the public Simscape \
             defaults fixed by the spec. Every number below is computed by the command.\n\n",
        );
        m.push_str("## Published values beside the model\n\n");
        m.push_str("| case | quantity | paper | model | difference |\n|---|---|---|---|---|\n");
        for c in &self.comparisons {
            m.push_str(&format!(
                "| {} | {} | {}{} | {}{} | {} |\n",
                c.case,
                c.quantity,
                fmt_value(c.paper),
                fmt_time(c.paper_time_s),
                fmt_value(c.model),
                fmt_time(c.model_time_s),
                pct(c.relative_difference)
            ));
        }
        let big = self
            .comparisons
            .iter()
            .filter(|c| c.relative_difference.abs() > 0.05)
            .count();
        m.push_str(&format!(
            "\n{} of {} published numbers are within 5 %; the other {big} are explained below, each by runs.\n\n",
            self.comparisons.len() - big,
            self.comparisons.len()
        ));
        m.push_str("## Figures\n\n");
        for (f, caption) in [
            (
                "fig2-slip",
                "Figure 2 — front and rear slip ratio vs time, (a) dry, (b) wet",
            ),
            (
                "fig3-speed",
                "Figure 3 — speed vs time, (a) dry, (b) wet; crosses: the paper's speeds at 20 s",
            ),
            (
                "fig4-icem-3d",
                "Figure 4 — ICEM slip ratio and speed through time, (a) dry, (b) wet",
            ),
            (
                "fig5-em-3d",
                "Figure 5 — EM slip ratio and speed through time, (a) dry, (b) wet",
            ),
        ] {
            m.push_str(&format!(
                "![{caption}]({prefix}{f}.png)\n\n*{caption}.*\n\n"
            ));
        }
        m.push_str("## Why the numbers differ\n\n");
        for f in &self.findings {
            m.push_str(&format!("### {}\n\n{}\n\n", f.title, f.text));
        }
        m.push_str("## The paper's metric on every surface\n\n");
        m.push_str(
            "\"Maximum suitable speed\": the speed at the end of the 20 s full-throttle run, with the settled slips.\n\n\
             | preset | surface | speed at 20 s (km/h) | settled slip front | settled slip rear | settled by (s) |\n|---|---|---|---|---|---|\n",
        );
        for s in &self.surfaces {
            m.push_str(&format!(
                "| {} | {} | {:.2} | {:.4} | {:.4} | {} |\n",
                s.preset,
                s.surface,
                s.speed_km_per_h,
                s.slip_front,
                s.slip_rear,
                s.settled_at_s
                    .map_or("not settled".into(), |t| format!("{t:.2}"))
            ));
        }
        m.push_str(
            "\nOn snow and ice the run is traction-limited and the metric falls with the friction; on dry and wet tarmac it is \
             set by the powertrain (first finding), which is why the paper's metric alone says little about safety on a wet \
             road — `motodyn advise` adds the stopping distances.\n",
        );
        m
    }

    /// The report as JSON.
    pub fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "comparisons": self.comparisons,
            "surfaces": self.surfaces,
            "findings": self.findings,
            "cases": self.cases.iter().map(|c| serde_json::json!({"case": c.name, "preset": c.preset, "surface": c.surface, "summary": c.summary})).collect::<Vec<_>>(),
        })
    }

    /// Write the figures (PNG and SVG) into `dir` as `{prefix}figN….`; returns the files.
    pub fn figures(&self, dir: &Path, prefix: &str) -> Result<Vec<PathBuf>, PlotError> {
        let by = |n: &str| self.cases.iter().find(|c| c.name == n).expect("case");
        let mut files = Vec::new();
        // Figure 2: one panel per road and powertrain (the EM slips are a hundredth of the
        // ICEM's and would be squeezed into a few pixels beside them); rear wheels dashed
        let slip_series = |case: &str, i: usize| -> Vec<Series> {
            let c = by(case);
            vec![
                Series::line(
                    "front",
                    c.samples.iter().map(|s| (s.t, s.obs.slip_front)).collect(),
                    PALETTE[2 * i],
                ),
                Series::dashed(
                    "rear",
                    c.samples.iter().map(|s| (s.t, s.obs.slip_rear)).collect(),
                    PALETTE[2 * i + 1],
                ),
            ]
        };
        let fit_range = |series: &[Series]| {
            let hi = series
                .iter()
                .flat_map(|s| s.points.iter().filter(|p| p.0 >= 0.1).map(|p| p.1))
                .fold(0.0, f64::max);
            (-0.05 * hi, 1.1 * hi)
        };
        let panels: Vec<(String, Vec<Series>)> = [
            ("(a)", "dry", "ICEM", 0),
            ("(b)", "dry", "EM", 1),
            ("(c)", "wet", "ICEM", 0),
            ("(d)", "wet", "EM", 1),
        ]
        .iter()
        .map(|&(tag, surface, kind, i)| {
            let series = slip_series(&format!("{kind} {surface}"), i);
            let start = by(&format!("{kind} {surface}")).samples[0].obs.slip_front;
            (
                format!("{tag} {kind}, {surface} road (axis fitted to t >= 0.1 s; starts at {start:.2})"),
                series,
            )
        })
        .collect();
        fn chart<'a>(p: &'a (String, Vec<Series>), y_range: (f64, f64)) -> LineChart<'a> {
            LineChart {
                title: &p.0,
                x_label: "time (s)",
                y_label: "slip ratio (-)",
                series: &p.1,
                y_range: Some(y_range),
                x_range: None,
                legend: None,
            }
        }
        let ranges: Vec<(f64, f64)> = panels.iter().map(|p| fit_range(&p.1)).collect();
        let fig2 = || {
            let top = [chart(&panels[0], ranges[0]), chart(&panels[1], ranges[1])];
            let bottom = [chart(&panels[2], ranges[2]), chart(&panels[3], ranges[3])];
            plot::draw(
                &dir.join(format!("{prefix}fig2-slip")),
                (1600, 1100),
                &Stack(&[plot::Row(&top), plot::Row(&bottom)]),
            )
        };
        let speed_series = |surface: &str| -> Vec<Series> {
            let mut v = Vec::new();
            for (i, kind) in ["ICEM", "EM"].iter().enumerate() {
                let c = by(&format!("{kind} {surface}"));
                // EM dashed: the two read apart in grayscale too
                let points = c
                    .samples
                    .iter()
                    .map(|s| (s.t, m_s_to_km_h(s.obs.vx_m_s)))
                    .collect();
                v.push(if i == 0 {
                    Series::line(format!("{kind} model"), points, PALETTE[i])
                } else {
                    Series::dashed(format!("{kind} model"), points, PALETTE[i])
                });
                let paper = published::value(c.id, Quantity::SpeedAt20s);
                v.push(Series::markers(
                    format!("{kind} paper at 20 s"),
                    vec![(20.0, paper)],
                    PALETTE[i],
                ));
            }
            v
        };
        let (sd, sw) = (speed_series("dry"), speed_series("wet"));
        let speed_panel = |title, series| LineChart {
            title,
            x_label: "time (s)",
            y_label: "speed (km/h)",
            series,
            y_range: Some((0.0, 100.0)),
            x_range: Some((0.0, 20.5)),
            legend: None,
        };
        let fig3 = || {
            plot::draw(
                &dir.join(format!("{prefix}fig3-speed")),
                (1200, 1100),
                &Stack(&[
                    speed_panel("(a) dry road — speed", &sd),
                    speed_panel("(b) wet road — speed", &sw),
                ]),
            )
        };
        let mut three_d = Vec::new();
        for (fig, kind) in [("fig4-icem-3d", "ICEM"), ("fig5-em-3d", "EM")] {
            let curves = |surface: &str| -> Vec<Series3> {
                let c = by(&format!("{kind} {surface}"));
                let pts = |rear: bool| {
                    c.samples
                        .iter()
                        .filter(|s| s.t >= 0.1)
                        .map(|s| {
                            (
                                s.t,
                                m_s_to_km_h(s.obs.vx_m_s),
                                if rear {
                                    s.obs.slip_rear
                                } else {
                                    s.obs.slip_front
                                },
                            )
                        })
                        .collect()
                };
                vec![
                    Series3 {
                        label: "front".into(),
                        points: pts(false),
                        color: PALETTE[0],
                    },
                    Series3 {
                        label: "rear".into(),
                        points: pts(true),
                        color: PALETTE[1],
                    },
                ]
            };
            let (a, b) = (curves("dry"), curves("wet"));
            let ta = format!("(a) {kind}, dry road (t >= 0.1 s)");
            let tb = format!("(b) {kind}, wet road (t >= 0.1 s)");
            three_d.push((fig, a, b, ta, tb));
        }
        let fig_3d = |k: usize| {
            let (fig, a, b, ta, tb) = &three_d[k];
            plot::draw(
                &dir.join(format!("{prefix}{fig}")),
                (1800, 800),
                &Row(&[
                    Curve3Chart {
                        title: ta,
                        labels: ("time (s)", "slip ratio (-)", "speed (km/h)"),
                        series: a,
                        z_range: None,
                    },
                    Curve3Chart {
                        title: tb,
                        labels: ("time (s)", "slip ratio (-)", "speed (km/h)"),
                        series: b,
                        z_range: None,
                    },
                ]),
            )
        };
        let (fig4, fig5) = (|| fig_3d(0), || fig_3d(1));
        // the four figures at once, the costliest first (plot::render_all): the 3-D pairs
        // (18–24 ms of one core on the development VM), the slip panels (20 ms), the speeds
        plot::render_all(&[&fig4, &fig5, &fig2, &fig3], &mut files)?;
        Ok(files)
    }
}
