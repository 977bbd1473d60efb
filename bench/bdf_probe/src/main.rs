//! Issue 12's BDF direction, measured: the vehicle's own right-hand side and exact
//! (dual-number) Jacobian integrated by diffsol's variable-order BDF (orders 1–5, the NDF
//! formulas of MATLAB's ode15s and SciPy, modified Newton on an LU kept across steps), against
//! motodyn's RODAS4 and Rodas5P on the same case: the work (steps, right-hand sides, Jacobians,
//! LU factorisations, Newton iterations), the solve time (median of repeats, the speed sampled
//! on the 0.01 s output grid) and the worst speed error on that grid against a RODAS4 run at
//! rtol 1e-10 (relative, floor 1 % of the top speed, as docs/performance.md measures).
//!
//! diffsol's time is diffsol's (heap vectors, its own LU); what carries over to a BDF written
//! into motodyn is its work, so the probe also measures the unit costs of motodyn's own
//! right-hand side, Jacobian, LU and triangular solve and prices each method's work with them.
//!
//! The case must have no events (the probe integrates one mode; checked).
//!
//! `cargo run --release --manifest-path bench/bdf_probe/Cargo.toml -- [preset] [repeats] [rtol...]`
use diffsol::{NalgebraLU, NalgebraMat, OdeBuilder, OdeSolverMethod, OdeSolverStopReason};
use motodyn::solver::linalg::Lu;
use motodyn::solver::{Method, OdeSystem, SolverOptions, MAX_DYN, MAX_STATES};
use motodyn::vehicle::{Running, Vehicle};
use std::cell::{Cell, RefCell};
use std::hint::black_box;
use std::time::Instant;

const T_END: f64 = 20.0;
const DT: f64 = 0.01;

/// Work of one integration.
#[derive(Default, Clone, Copy)]
struct Work {
    steps: usize,
    rejected: usize,
    rhs: usize,
    jacobians: usize,
    factorisations: usize,
    /// Triangular solves with the LU (Newton iterations for BDF, stages for Rosenbrock).
    solves: usize,
    /// Events located (the Rosenbrock runs; the BDF integrates one mode).
    events: usize,
}

/// The exact Jacobian at the last point asked for: diffsol asks for J·v one column at a time
/// (n products at one point per Jacobian), so one dual-number evaluation serves a point.
struct JacCache {
    t: f64,
    y: [f64; MAX_STATES],
    jac: [[f64; MAX_STATES]; MAX_DYN],
    valid: bool,
}

fn rows() -> usize {
    (T_END / DT).round() as usize + 1
}

/// Speed on the output grid by diffsol's BDF, and its work.
fn bdf(sys: &Running, y0: &[f64], rtol: f64) -> (Vec<f64>, Work) {
    let n = sys.dim();
    let nd = sys.dyn_dim();
    let vx = sys.vehicle.idx.vx;
    let rhs_count = Cell::new(0usize);
    let jac_count = Cell::new(0usize);
    let cache = RefCell::new(JacCache {
        t: f64::NAN,
        y: [0.0; MAX_STATES],
        jac: [[0.0; MAX_STATES]; MAX_DYN],
        valid: false,
    });
    let atol: Vec<f64> = (0..n).map(|i| rtol * sys.scale(i)).collect();
    let y_init = y0.to_vec();
    let problem = OdeBuilder::<NalgebraMat<f64>>::new()
        .rtol(rtol)
        .atol(atol)
        .h0(1e-6)
        .rhs_implicit(
            |x: &[f64], _p: &[f64], t: f64, y: &mut [f64]| {
                rhs_count.set(rhs_count.get() + 1);
                sys.rhs(t, x, y);
            },
            |x: &[f64], _p: &[f64], t: f64, v: &[f64], y: &mut [f64]| {
                let mut c = cache.borrow_mut();
                if !(c.valid && c.t == t && c.y[..n] == x[..n]) {
                    let mut f = [0.0; MAX_STATES];
                    let ok = sys.jacobian(t, x, &mut f[..n], &mut c.jac);
                    assert!(ok, "the vehicle has an exact Jacobian");
                    c.t = t;
                    c.y[..n].copy_from_slice(x);
                    c.valid = true;
                    jac_count.set(jac_count.get() + 1);
                }
                for (i, yi) in y.iter_mut().enumerate().take(n) {
                    let mut s = 0.0;
                    for (j, vj) in v.iter().enumerate().take(nd) {
                        s += c.jac[j][i] * vj;
                    }
                    *yi = s;
                }
            },
        )
        .init(
            move |_p: &[f64], _t: f64, y: &mut [f64]| y.copy_from_slice(&y_init),
            n,
        )
        .build()
        .expect("the problem builds");
    let mut solver = problem.bdf::<NalgebraLU<f64>>().expect("the BDF solver");
    solver.set_stop_time(T_END).expect("a stop time");
    let rows = rows();
    let mut speed = Vec::with_capacity(rows);
    speed.push(y0[vx]);
    loop {
        let reason = solver.step().expect("BDF steps");
        let t_now = solver.state().t;
        while speed.len() < rows && speed.len() as f64 * DT <= t_now {
            let y = solver
                .interpolate(speed.len() as f64 * DT)
                .expect("interpolation within the last step");
            speed.push(y[vx]);
        }
        if matches!(reason, OdeSolverStopReason::TstopReached) {
            break;
        }
    }
    let st = solver.get_statistics();
    let work = Work {
        steps: st.number_of_steps,
        rejected: st.number_of_error_test_failures + st.number_of_nonlinear_solver_fails,
        rhs: rhs_count.get(),
        jacobians: jac_count.get(),
        factorisations: st.number_of_linear_solver_setups,
        solves: st.number_of_nonlinear_solver_iterations,
        events: 0,
    };
    (speed, work)
}

/// Speed on the output grid by motodyn's own integrator, and its work.
fn rosenbrock(v: &Vehicle, y0: &[f64], options: SolverOptions) -> (Vec<f64>, Work) {
    let vx = v.idx.vx;
    let rows = rows();
    let mut speed = Vec::with_capacity(rows);
    let mut buf = [0.0; MAX_STATES];
    speed.push(y0[vx]);
    let end = motodyn::simulate::drive(v, 0.0, y0, T_END, options, |s, _| {
        while speed.len() < rows && speed.len() as f64 * DT <= s.t1() {
            s.interpolate(speed.len() as f64 * DT, &mut buf);
            speed.push(buf[vx]);
        }
        true
    })
    .expect("a shipped preset runs");
    let st = end.stats;
    let stages = match options.method {
        Method::Rodas4 => 6,
        Method::Rodas5p => 8,
    };
    let work = Work {
        steps: st.steps,
        rejected: st.rejected_steps,
        rhs: st.rhs_evaluations,
        jacobians: st.jacobians,
        factorisations: st.factorisations,
        solves: stages * (st.steps + st.rejected_steps),
        events: st.events,
    };
    (speed, work)
}

/// Median time per call of `f` in µs over `n` calls, best of three rounds.
fn unit_cost(n: usize, mut f: impl FnMut()) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        let t = Instant::now();
        for _ in 0..n {
            f();
        }
        best = best.min(t.elapsed().as_secs_f64() * 1e6 / n as f64);
    }
    best
}

fn main() {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "paper-icem".into());
    let repeats: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(7);
    let rtols: Vec<f64> = args.filter_map(|s| s.parse().ok()).collect();
    let rtols = if rtols.is_empty() {
        vec![1e-5, 1e-6, 1e-7, 1e-8]
    } else {
        rtols
    };
    let p = motodyn::presets::preset(&name, "dry").unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    let v = Vehicle::new(&p).expect("a shipped preset builds");
    let y0 = v.initial_state();
    let tight = SolverOptions {
        rtol: 1e-10,
        ..Default::default()
    };
    let (reference, Work { events, .. }) = rosenbrock(&v, &y0, tight);
    if events > 0 {
        eprintln!("{name}: the run has {events} events; this probe integrates one mode only");
        std::process::exit(2);
    }
    let sys = Running {
        vehicle: &v,
        mode: v.initial_mode(0.0, &y0),
    };
    let n = sys.dim();
    let nd = sys.dyn_dim();
    let top = reference.iter().cloned().fold(0.0, f64::max);

    // unit costs of motodyn's own parts, at a point of the run (t = 10 s)
    let mut at = y0.clone();
    {
        let mut buf = [0.0; MAX_STATES];
        motodyn::simulate::drive(&v, 0.0, &y0, 10.0, SolverOptions::default(), |s, _| {
            buf[..n].copy_from_slice(s.end_state());
            true
        })
        .expect("the run to 10 s");
        at.copy_from_slice(&buf[..n]);
    }
    let mut f = [0.0; MAX_STATES];
    let mut jac = [[0.0; MAX_STATES]; MAX_DYN];
    let c_rhs = unit_cost(200_000, || sys.rhs(10.0, black_box(&at), &mut f[..n]));
    let c_jac = unit_cost(50_000, || {
        black_box(sys.jacobian(10.0, black_box(&at), &mut f[..n], &mut jac));
    });
    let mut lu = Lu::zeroed();
    let c_lu = unit_cost(200_000, || {
        let e = lu.matrix_mut();
        for (i, row) in e.iter_mut().enumerate().take(nd) {
            for (j, x) in row.iter_mut().enumerate().take(nd) {
                *x = -jac[j][i];
            }
            row[i] += 1e3;
        }
        black_box(lu.refactor(nd));
    });
    let mut b = [0.0; MAX_DYN];
    let c_solve = unit_cost(500_000, || {
        b[..nd].copy_from_slice(&f[..nd]);
        lu.solve(black_box(&mut b[..nd]));
    });
    println!(
        "{name}, dry, {T_END} s, {n} states ({nd} dynamic), top speed {top:.3} m/s; unit costs \
         (µs): rhs {c_rhs:.3}, exact Jacobian {c_jac:.3}, LU (fill + factorise) {c_lu:.3}, \
         solve {c_solve:.3}"
    );
    println!(
        "method     rtol    steps rej   rhs   jac   LU  solves   ms (median of {repeats})  \
         priced ms  worst speed error"
    );
    for &rtol in &rtols {
        let line = |label: &str, run: &mut dyn FnMut() -> (Vec<f64>, Work)| {
            let mut times = Vec::new();
            let mut out = None;
            for _ in 0..repeats {
                let t = Instant::now();
                let r = run();
                times.push(t.elapsed().as_secs_f64() * 1e3);
                out = Some(r);
            }
            times.sort_by(f64::total_cmp);
            let (speed, w) = out.expect("at least one repeat");
            let worst = motodyn::simulate::worst_speed_error(&speed, &reference);
            let priced = (w.rhs as f64 * c_rhs
                + w.jacobians as f64 * c_jac
                + w.factorisations as f64 * c_lu
                + w.solves as f64 * c_solve)
                * 1e-3;
            println!(
                "{label:<9} {rtol:.0e} {:>7} {:>3} {:>5} {:>5} {:>4} {:>6}   {:>8.3}            \
                 {priced:>6.3}     {worst:.1e}",
                w.steps,
                w.rejected,
                w.rhs,
                w.jacobians,
                w.factorisations,
                w.solves,
                times[repeats / 2]
            );
        };
        for method in [Method::Rodas4, Method::Rodas5p] {
            let options = SolverOptions {
                rtol,
                method,
                ..Default::default()
            };
            line(&format!("{method:?}"), &mut || rosenbrock(&v, &y0, options));
        }
        line("BDF", &mut || bdf(&sys, &y0, rtol));
    }
}
