//! Does a W-method that keeps its Jacobian over several steps beat RODAS4? Integrates a preset's
//! dry 20 s case with ROS34PW2 (Rang & Angermann 2005, "New Rosenbrock W-methods of order 3 for
//! partial differential algebraic equations of index 1", BIT 45: 4 stages, order 3 for any
//! matrix in place of the Jacobian, embedded order 2, L-stable, stiffly accurate) on the
//! vehicle's own right-hand side and exact Jacobian, the Jacobian refreshed every K accepted
//! steps or after a step rejected with an old one (K = 1 is the plain Rosenbrock method), and
//! RODAS4 (motodyn's integrator) on the same case. A measurement for issue 12's "Jacobian reuse
//! across steps (W-methods)" direction, not a solver of motodyn: the run must have no events.
//!
//! Each line gives the work (steps, rejected, right-hand sides, Jacobians, LU factorisations,
//! triangular solves), the wall time of the integration alone (mean of `repeats`), the work
//! priced with motodyn's unit costs measured at t = 10 s of the run (the time an integrator
//! that cost nothing itself would take), and the worst speed error at the accepted steps'
//! ends against RODAS4 at rtol 1e-10 (relative, floor 1 % of the top speed, as
//! docs/performance.md).
//!
//! `cargo run --release -p motodyn --example wmethod_probe -- [preset] [repeats]`
use std::time::Instant;

use motodyn::solver::linalg::Lu;
use motodyn::solver::{OdeSystem, Rosenbrock, SolverOptions, MAX_DYN, MAX_STATES};
use motodyn::vehicle::Running;

mod probe;

/// ROS34PW2 in the untransformed form of the paper (and of PETSc's `TSROSWRA34PW2`):
/// `(I − hγJ)·k_i = h·f(y + Σ α_ij·k_j) + h·J·Σ γ_ij·k_j`, `y1 = y + Σ b_i·k_i`, the embedded
/// solution with `b̂`.
const GAMMA_II: f64 = 4.358_665_215_084_59e-1;
const ALPHA: [[f64; 4]; 4] = [
    [0.0; 4],
    [8.717_330_430_169_18e-1, 0.0, 0.0, 0.0],
    [
        8.445_706_001_536_942e-1,
        -1.129_906_423_648_418_5e-1,
        0.0,
        0.0,
    ],
    [0.0, 0.0, 1.0, 0.0],
];
const GAMMA: [[f64; 4]; 4] = [
    [GAMMA_II, 0.0, 0.0, 0.0],
    [-8.717_330_430_169_18e-1, GAMMA_II, 0.0, 0.0],
    [
        -9.033_805_701_304_408e-1,
        5.418_067_238_809_533e-2,
        GAMMA_II,
        0.0,
    ],
    [
        2.421_238_070_609_534_6e-1,
        -1.223_250_583_904_514_7,
        5.452_602_553_351_021e-1,
        GAMMA_II,
    ],
];
const B: [f64; 4] = [
    2.421_238_070_609_534_6e-1,
    -1.223_250_583_904_514_7,
    1.545_260_255_335_102,
    GAMMA_II,
];
const B_HAT: [f64; 4] = [
    3.781_090_314_581_937e-1,
    -9.604_229_221_242_318e-2,
    0.5,
    2.179_332_607_542_295e-1,
];

/// The method in Hairer & Wanner's transformed variables `u = Γ·k` (as motodyn's RODAS4):
/// `(I/(γh) − J)·u_i = f(y + Σ a_ij·u_j) + Σ (c_ij/h)·u_j`, `y1 = y + Σ m_i·u_i`, error
/// `Σ e_i·u_i`, with `a = α·Γ⁻¹`, `C = diag(1/γ) − Γ⁻¹`, `m = b·Γ⁻¹`, `e = (b − b̂)·Γ⁻¹`.
struct Transformed {
    a: [[f64; 4]; 4],
    c: [[f64; 4]; 4],
    m: [f64; 4],
    e: [f64; 4],
}

// the matrix products written by index, as in the formulas above
#[allow(clippy::needless_range_loop)]
fn transformed() -> Transformed {
    // Γ⁻¹ by forward substitution, column by column
    let mut inv = [[0.0; 4]; 4];
    for col in 0..4 {
        for row in 0..4 {
            let mut s = if row == col { 1.0 } else { 0.0 };
            for (j, inv_j) in inv.iter().enumerate().take(row) {
                s -= GAMMA[row][j] * inv_j[col];
            }
            inv[row][col] = s / GAMMA[row][row];
        }
    }
    let mut t = Transformed {
        a: [[0.0; 4]; 4],
        c: [[0.0; 4]; 4],
        m: [0.0; 4],
        e: [0.0; 4],
    };
    for i in 0..4 {
        for j in 0..4 {
            t.a[i][j] = (0..4).map(|l| ALPHA[i][l] * inv[l][j]).sum();
            t.c[i][j] = if i == j { 1.0 / GAMMA_II } else { 0.0 } - inv[i][j];
        }
        t.m[i] = (0..4).map(|l| B[l] * inv[l][i]).sum();
        t.e[i] = (0..4).map(|l| (B[l] - B_HAT[l]) * inv[l][i]).sum();
    }
    // the typed coefficients against the method's own properties: both solutions consistent
    // (Σb = Σb̂ = 1), stiffly accurate (b_j = α_4j + γ_4j), which the transformation must keep
    // (y1 is the last stage's point plus its u: m_j = a_4j, m_4 = 1)
    let near = |a: f64, b: f64| (a - b).abs() < 1e-14;
    assert!(near(B.iter().sum(), 1.0) && near(B_HAT.iter().sum(), 1.0));
    for j in 0..4 {
        assert!(near(B[j], ALPHA[3][j] + GAMMA[3][j]), "b{j}");
        let last = if j == 3 { 1.0 } else { t.a[3][j] };
        assert!(near(t.m[j], last), "m{j} = {} against {last}", t.m[j]);
    }
    t
}

#[derive(Default, Clone, Copy)]
struct Work {
    steps: usize,
    rejected: usize,
    rhs: usize,
    jacobians: usize,
    lu: usize,
    solves: usize,
}

/// ROS34PW2 from `y0` to `t_end`, the Jacobian kept for `reuse` accepted steps (or until a step
/// fails with an old one); `on_step(t, y)` after each accepted step. The step-size control is
/// RODAS4's (motodyn's): the same error norm, safety factor, bounds and Gustafsson predictor.
fn ros34pw2<S: OdeSystem>(
    sys: &S,
    w: &Transformed,
    y0: &[f64],
    t_end: f64,
    rtol: f64,
    reuse: usize,
    mut on_step: impl FnMut(f64, &[f64]),
) -> Work {
    let n = sys.dim();
    let nd = sys.dyn_dim();
    assert!(
        sys.autonomous(),
        "the probe integrates autonomous runs only"
    );
    let mut scale = [0.0; MAX_STATES];
    for (i, s) in scale.iter_mut().enumerate().take(n) {
        *s = sys.scale(i);
    }
    let mut work = Work::default();
    let (mut t, mut h) = (0.0, 1e-4);
    let mut y = [0.0; MAX_STATES];
    y[..n].copy_from_slice(y0);
    let mut f0 = [0.0; MAX_STATES];
    let mut jac = [[0.0; MAX_STATES]; MAX_DYN];
    let mut u = [[0.0; MAX_STATES]; 4];
    let (mut ynew, mut dy) = ([0.0; MAX_STATES], [0.0; MAX_STATES]);
    let mut lu = Lu::zeroed();
    let (mut age, mut need_jac, mut f0_ready) = (0usize, true, false);
    let mut last_accepted: Option<(f64, f64)> = None;
    let mut last_rejected = false;
    while t < t_end {
        if need_jac {
            assert!(
                sys.jacobian(t, &y[..n], &mut f0[..n], &mut jac),
                "the probe needs the exact Jacobian"
            );
            work.jacobians += 1;
            work.rhs += 1;
            need_jac = false;
            f0_ready = true;
            age = 0;
        }
        if !f0_ready {
            sys.rhs(t, &y[..n], &mut f0[..n]);
            work.rhs += 1;
            f0_ready = true;
        }
        if t + h > t_end {
            h = t_end - t;
        }
        let fac = 1.0 / (GAMMA_II * h);
        {
            let e = lu.matrix_mut();
            for (i, row) in e.iter_mut().enumerate().take(nd) {
                for (j, v) in row.iter_mut().enumerate().take(nd) {
                    *v = -jac[j][i];
                }
                row[i] += fac;
            }
        }
        work.lu += 1;
        assert!(lu.refactor(nd), "singular iteration matrix at t = {t}");
        let solve = |rhs: &mut [f64; MAX_STATES]| {
            lu.solve(&mut rhs[..nd]);
            for i in nd..n {
                let mut s = rhs[i];
                for (j, col) in jac.iter().enumerate().take(nd) {
                    s += col[i] * rhs[j];
                }
                rhs[i] = s / fac;
            }
        };
        let mut tmp = f0;
        solve(&mut tmp);
        u[0] = tmp;
        for s in 1..4 {
            for i in 0..n {
                ynew[i] = y[i] + (0..s).map(|j| w.a[s][j] * u[j][i]).sum::<f64>();
            }
            sys.rhs(t, &ynew[..n], &mut dy[..n]);
            work.rhs += 1;
            for i in 0..n {
                tmp[i] = dy[i] + (0..s).map(|j| w.c[s][j] / h * u[j][i]).sum::<f64>();
            }
            solve(&mut tmp);
            u[s] = tmp;
        }
        work.solves += 4;
        let mut err = 0.0;
        for i in 0..n {
            ynew[i] = y[i] + (0..4).map(|j| w.m[j] * u[j][i]).sum::<f64>();
            let e = (0..4).map(|j| w.e[j] * u[j][i]).sum::<f64>();
            let sc = rtol * scale[i] + rtol * y[i].abs().max(ynew[i].abs());
            err += (e / sc) * (e / sc);
        }
        err = (err / n as f64).sqrt();
        let exponent = 1.0 / 3.0;
        let factor = (0.9 * err.max(1e-10).powf(-exponent)).clamp(0.2, 6.0);
        if err.is_finite() && err <= 1.0 {
            t += h;
            y = ynew;
            f0_ready = false;
            age += 1;
            need_jac = age >= reuse;
            work.steps += 1;
            on_step(t, &y[..n]);
            let mut factor = factor;
            if let Some((h_acc, err_acc)) = last_accepted {
                let e = err.max(1e-10);
                let gus = (0.9 * (h / h_acc) * (err_acc / (e * e)).powf(exponent)).clamp(0.2, 6.0);
                factor = factor.min(gus);
            }
            last_accepted = Some((h, err.max(1e-2)));
            if last_rejected {
                factor = factor.min(1.0);
            }
            last_rejected = false;
            h *= factor;
        } else {
            work.rejected += 1;
            last_rejected = true;
            // an old Jacobian may be why: take a fresh one at the same point
            if age > 0 {
                need_jac = true;
            }
            h *= if err.is_finite() {
                factor.min(1.0)
            } else {
                0.25
            };
        }
    }
    work
}

/// Mean seconds of `f` over `repeats` calls (after one call to warm up).
fn timed(repeats: usize, mut f: impl FnMut()) -> f64 {
    f();
    let start = Instant::now();
    for _ in 0..repeats {
        f();
    }
    start.elapsed().as_secs_f64() / repeats as f64
}

fn main() {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "paper-icem".into());
    let repeats: usize = match args.next().map(|s| s.parse()) {
        None => 200,
        Some(Ok(r)) if r > 0 => r,
        _ => {
            eprintln!("repeats: expected a whole number above 0");
            std::process::exit(2);
        }
    };
    let (v, y0, reference) = probe::event_free_case(&name);
    let t_end = probe::T_END;
    let sys = Running {
        vehicle: &v,
        mode: v.initial_mode(0.0, &y0),
    };
    let n = sys.dim();
    let vx = v.idx.vx;
    let speed_error = |ends: &[(f64, f64)]| probe::speed_error(&reference, n, vx, ends);

    // motodyn's unit costs at t = 10 s of the reference run
    let mut y10 = vec![0.0; n];
    let i10 = reference.iter().position(|s| s.t1() >= 10.0).unwrap_or(0);
    reference[i10].interpolate(10.0, &mut y10);
    let mut f = [0.0; MAX_STATES];
    let mut jac = [[0.0; MAX_STATES]; MAX_DYN];
    let unit = 20_000;
    let c_rhs = timed(unit, || {
        sys.rhs(10.0, std::hint::black_box(&y10), &mut f[..n])
    });
    let c_jac = timed(unit, || {
        sys.jacobian(10.0, std::hint::black_box(&y10), &mut f[..n], &mut jac);
    });
    let nd = sys.dyn_dim();
    let mut lu = Lu::zeroed();
    let c_lu = timed(unit, || {
        let e = lu.matrix_mut();
        for (i, row) in e.iter_mut().enumerate().take(nd) {
            for (j, v) in row.iter_mut().enumerate().take(nd) {
                *v = -jac[j][i];
            }
            row[i] += 1e3;
        }
        std::hint::black_box(lu.refactor(nd));
    });
    let mut b = [1.0; MAX_STATES];
    let c_solve = timed(unit, || lu.solve(std::hint::black_box(&mut b[..nd])));
    println!(
        "{name}, dry, 20 s; unit costs at t = 10 s: right-hand side {:.3} µs, Jacobian {:.3} µs, \
         LU {:.3} µs, triangular solve {:.3} µs; integration alone, mean of {repeats}",
        c_rhs * 1e6,
        c_jac * 1e6,
        c_lu * 1e6,
        c_solve * 1e6
    );
    println!(
        "{:24} {:>6} {:>6} {:>5} {:>6} {:>5} {:>5} {:>6} {:>8} {:>9} {:>8}",
        "method",
        "rtol",
        "steps",
        "rej",
        "rhs",
        "jac",
        "LU",
        "solves",
        "ms/run",
        "priced ms",
        "error"
    );
    let price = |w: &Work| {
        (w.rhs as f64 * c_rhs
            + w.jacobians as f64 * c_jac
            + w.lu as f64 * c_lu
            + w.solves as f64 * c_solve)
            * 1e3
    };
    let print = |label: &str, rtol: f64, w: &Work, secs: f64, err: f64| {
        println!(
            "{label:24} {rtol:>6.0e} {:>6} {:>5} {:>6} {:>5} {:>5} {:>6} {:>8.3} {:>9.3} {err:>8.1e}",
            w.steps,
            w.rejected,
            w.rhs,
            w.jacobians,
            w.lu,
            w.solves,
            secs * 1e3,
            price(w)
        );
    };
    let tableau = transformed();
    for rtol in [1e-5, 1e-6, 1e-7, 1e-8] {
        // RODAS4, motodyn's integrator: the stages solve 6 times per attempt
        let solver = Rosenbrock::new(SolverOptions {
            rtol,
            ..Default::default()
        });
        let mut ends = Vec::new();
        let out = solver
            .integrate(&sys, 0.0, &y0, t_end, |s| {
                ends.push((s.t1(), s.end_state()[vx]));
                true
            })
            .expect("RODAS4 integrates the run");
        let s = out.stats;
        let w = Work {
            steps: s.steps,
            rejected: s.rejected_steps,
            rhs: s.rhs_evaluations,
            jacobians: s.jacobians,
            lu: s.factorisations,
            solves: 6 * (s.steps + s.rejected_steps),
        };
        let secs = timed(repeats, || {
            std::hint::black_box(solver.integrate(&sys, 0.0, &y0, t_end, |_| true).is_ok());
        });
        print("RODAS4", rtol, &w, secs, speed_error(&ends));
        for reuse in [1usize, 2, 4, 10, usize::MAX] {
            let mut ends = Vec::new();
            let w = ros34pw2(&sys, &tableau, &y0, t_end, rtol, reuse, |t, y| {
                ends.push((t, y[vx]))
            });
            let secs = timed(repeats, || {
                std::hint::black_box(ros34pw2(&sys, &tableau, &y0, t_end, rtol, reuse, |_, _| {}));
            });
            let label = match reuse {
                1 => "ROS34PW2, J every step".to_string(),
                usize::MAX => "ROS34PW2, J on rejection".to_string(),
                k => format!("ROS34PW2, J every {k}"),
            };
            print(&label, rtol, &w, secs, speed_error(&ends));
        }
    }
}
