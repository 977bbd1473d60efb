//! Criterion benchmarks of the physics (`cargo bench -p motodyn`); the sweep's are in
//! `crates/motodyn-studies/benches/`. Targets and results: docs/performance.md.

use criterion::{criterion_group, criterion_main, Criterion};
use motodyn::presets::preset;
use motodyn::simulate::{drive, simulate_streaming, RunOptions};
use motodyn::solver::{JacobianKind, OdeSystem, SolverOptions, MAX_DYN, MAX_STATES};
use motodyn::vehicle::{Running, Vehicle};
use std::hint::black_box;

fn vehicle(name: &str) -> Vehicle {
    Vehicle::new(&preset(name, "dry").unwrap()).unwrap()
}

fn runs(c: &mut Criterion) {
    for name in ["paper-icem", "paper-em"] {
        let v = vehicle(name);
        // the full run as `motodyn run` does it: 2001 output rows from the dense output
        c.bench_function(&format!("{name} dry 20 s, rtol 1e-6, 0.01 s output"), |b| {
            b.iter(|| {
                simulate_streaming(black_box(&v), &RunOptions::default(), |s| {
                    black_box(s);
                })
            })
        });
        // the integration alone (one output row at the end)
        let solve_only = RunOptions {
            output_interval_s: 20.0,
            ..Default::default()
        };
        c.bench_function(&format!("{name} dry 20 s, rtol 1e-6, solve only"), |b| {
            b.iter(|| {
                simulate_streaming(black_box(&v), &solve_only, |s| {
                    black_box(s);
                })
            })
        });
        // what the peers of docs/performance.md return (issue 12's measure): the states at the
        // 2001 output times from the dense output, no observables, no rows
        let y0 = v.initial_state();
        let n = v.idx.dim;
        let mut states = vec![0.0; 2001 * n];
        c.bench_function(
            &format!("{name} dry 20 s, rtol 1e-6, states at 2001 times"),
            |b| {
                b.iter(|| {
                    let mut k = 1;
                    states[..n].copy_from_slice(&y0);
                    let end = drive(
                        black_box(&v),
                        0.0,
                        &y0,
                        20.0,
                        SolverOptions::default(),
                        |s, _| {
                            while k < 2001 && k as f64 * 0.01 <= s.t1() {
                                s.interpolate(k as f64 * 0.01, &mut states[k * n..(k + 1) * n]);
                                k += 1;
                            }
                            true
                        },
                    );
                    black_box((states[2000 * n], end.is_ok()))
                })
            },
        );
        // the same with the finite-difference Jacobian (the method before the exact one)
        let fd = RunOptions {
            jacobian: JacobianKind::FiniteDifference,
            ..solve_only
        };
        c.bench_function(
            &format!("{name} dry 20 s, rtol 1e-6, solve only, FD Jacobian"),
            |b| {
                b.iter(|| {
                    simulate_streaming(black_box(&v), &fd, |s| {
                        black_box(s);
                    })
                })
            },
        );
    }
}

/// A realistic preset following a WMTC part, its vehicle built as `motodyn cycle` builds it
/// (the scenario's setup, its `[follower]`), rows every 0.1 s as that command writes them.
fn cycles(c: &mut Criterion) {
    use motodyn::rider::{Rider, SpeedTrace};
    let mut g = c.benchmark_group("cycles");
    g.sample_size(10);
    for name in ["e-scooter-31kw", "naked-650"] {
        let trace = SpeedTrace::builtin("wmtc-part1").unwrap();
        let opts = RunOptions {
            duration_s: trace.duration_s(),
            output_interval_s: 0.1,
            ..Default::default()
        };
        let sc = motodyn::scenario::from_preset(name, &[]).unwrap();
        let mut setup = sc.setup();
        setup.rider = Rider::follow(trace, sc.params.follower.clone());
        let v = Vehicle::build(&sc.params, setup).unwrap();
        g.bench_function(
            format!("{name} WMTC part 1, rtol 1e-6, 0.1 s output"),
            |b| {
                b.iter(|| {
                    simulate_streaming(black_box(&v), &opts, |s| {
                        black_box(s);
                    })
                })
            },
        );
    }
    g.finish();
}

fn kernels(c: &mut Criterion) {
    // validation is linear in the number of problems (issue 11 item 6): 20 000 unknown keys
    let mut many = String::from("format = 1\npreset = \"paper-icem\"\n[body]\n");
    for i in 0..20_000 {
        many.push_str(&format!("k{i} = 1.0\n"));
    }
    c.bench_function("parse a file with 20 000 unknown keys", |b| {
        b.iter(|| motodyn::scenario::parse(black_box(&many), &[]).unwrap_err())
    });
    let mf = preset("paper-icem", "dry").unwrap().surface.coefficients;
    c.bench_function("tire force (Magic Formula)", |b| {
        b.iter(|| {
            motodyn::chassis::tire::longitudinal_force(&mf, black_box(800.0), black_box(0.08))
        })
    });
    for name in ["paper-icem", "paper-em"] {
        let v = vehicle(name);
        let mut y = v.initial_state();
        y[v.idx.vx] = 10.0;
        let mut dy = vec![0.0; y.len()];
        let sys = Running {
            vehicle: &v,
            mode: v.initial_mode(0.0, &y),
        };
        c.bench_function(&format!("{name} right-hand side"), |b| {
            b.iter(|| sys.rhs(0.0, black_box(&y), &mut dy))
        });
        let mut jac = [[0.0; MAX_STATES]; MAX_DYN];
        c.bench_function(&format!("{name} exact Jacobian (dual numbers)"), |b| {
            b.iter(|| sys.jacobian(0.0, black_box(&y), &mut dy, &mut jac))
        });
    }
}

criterion_group!(benches, runs, cycles, kernels);
criterion_main!(benches);
