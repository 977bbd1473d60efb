//! Criterion benchmarks (`cargo bench -p motodyn`). Targets and results: docs/performance.md.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use motodyn::presets::preset;
use motodyn::simulate::{simulate_streaming, RunOptions};
use motodyn::solver::OdeSystem;
use motodyn::sweep::Sweep;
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
    }
}

fn kernels(c: &mut Criterion) {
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
    }
}

fn sweep_file(n_mass: usize) -> Sweep {
    let text = format!(
        "format = 1\n[base]\npreset = \"paper-icem\"\n[axes]\nsurface = [\"dry\", \"wet\", \"snow\", \"ice\"]\n\"body.mass_kg\" = {{ from = 100.0, to = 300.0, count = {n_mass} }}\n"
    );
    Sweep::parse(&text, |_| Err("none".into())).unwrap()
}

fn sweeps(c: &mut Criterion) {
    let s = sweep_file(250);
    let idx: Vec<usize> = (0..s.len()).collect();
    let mut g = c.benchmark_group("sweep of 1000 paper-icem runs");
    g.sample_size(10);
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        g.bench_function(format!("{threads} thread(s)"), |b| {
            b.iter_batched(
                || (),
                |_| pool.install(|| s.run(&idx, |_| {})),
                BatchSize::PerIteration,
            )
        });
    }
    g.finish();
}

criterion_group!(benches, runs, kernels, sweeps);
criterion_main!(benches);
