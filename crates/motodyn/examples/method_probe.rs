//! RODAS4 against Rodas5P on the vehicle (issue 12's "higher-order Rosenbrock" direction and
//! issue 13's steps per shift): for each tolerance, the work (steps, right-hand sides,
//! Jacobians), the solve time (median of repeats, speed sampled on the 0.01 s output grid)
//! and the worst speed error on that grid against a RODAS4 run at rtol 1e-10 (relative,
//! floor 1 % of the top speed, as docs/performance.md measures). For a preset with a
//! gearbox, also the steps from each shift's start to 0.2 s after its end.
//!
//! `cargo run --release -p motodyn --example method_probe -- [preset] [end s] [repeats] [rtol...]`
use motodyn::solver::{Method, SolverOptions};
use motodyn::vehicle::Vehicle;
use std::time::Instant;

/// Speed on the output grid, the solver's work, and the steps per shift.
fn run(v: &Vehicle, t_end: f64, options: SolverOptions) -> (Vec<f64>, [usize; 3], Vec<usize>) {
    let y0 = v.initial_state();
    let vx = v.idx.vx;
    let dt = 0.01;
    let rows = (t_end / dt).round() as usize + 1;
    let mut speed = Vec::with_capacity(rows);
    let mut buf = [0.0; motodyn::solver::MAX_STATES];
    speed.push(y0[vx]);
    let mut shifts: Vec<(f64, usize)> = Vec::new();
    let mut was_shifting = false;
    let end = motodyn::simulate::drive(v, 0.0, &y0, t_end, options, |s, mode| {
        while speed.len() < rows && speed.len() as f64 * dt <= s.t1() {
            s.interpolate(speed.len() as f64 * dt, &mut buf);
            speed.push(buf[vx]);
        }
        let shifting = mode.shift_end_s.is_some();
        if shifting && !was_shifting {
            shifts.push((mode.shift_end_s.unwrap(), 0));
        }
        if let Some(last) = shifts.last_mut() {
            if s.t0 < last.0 + 0.2 {
                last.1 += 1;
            }
        }
        was_shifting = shifting;
        true
    })
    .expect("a shipped preset runs");
    let st = end.stats;
    (
        speed,
        [st.steps, st.rhs_evaluations, st.jacobians],
        shifts.iter().map(|s| s.1).collect(),
    )
}

fn main() {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "paper-icem".into());
    let t_end: f64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(20.0);
    let repeats: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(7);
    let rtols: Vec<f64> = args.filter_map(|s| s.parse().ok()).collect();
    let rtols = if rtols.is_empty() {
        vec![1e-4, 1e-5, 1e-6, 1e-7, 1e-8]
    } else {
        rtols
    };
    let p = motodyn::presets::preset(&name, "dry").unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    let v = Vehicle::new(&p).expect("a shipped preset builds");
    let tight = SolverOptions {
        rtol: 1e-10,
        ..Default::default()
    };
    let (reference, _, _) = run(&v, t_end, tight);
    let top = reference.iter().cloned().fold(0.0, f64::max);
    println!("{name}, {t_end} s, top speed {:.3} m/s", top);
    println!("method   rtol   steps  rhs    jac   ms (median of {repeats})  worst speed error  steps per shift");
    for &rtol in &rtols {
        for method in [Method::Rodas4, Method::Rodas5p] {
            let options = SolverOptions {
                rtol,
                method,
                ..Default::default()
            };
            let mut times = Vec::new();
            let mut out = None;
            for _ in 0..repeats {
                let t = Instant::now();
                let r = run(&v, t_end, options);
                times.push(t.elapsed().as_secs_f64() * 1e3);
                out = Some(r);
            }
            times.sort_by(f64::total_cmp);
            let (speed, work, per_shift) = out.unwrap();
            let worst = motodyn::simulate::worst_speed_error(&speed, &reference);
            println!(
                "{:<8} {rtol:.0e} {:>6} {:>6} {:>5}   {:>8.3}            {worst:.1e}            {per_shift:?}",
                format!("{method:?}"),
                work[0],
                work[1],
                work[2],
                times[repeats / 2]
            );
        }
    }
}
