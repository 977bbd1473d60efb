//! Criterion benchmarks of sweeps (`cargo bench -p motodyn-studies`). Targets and results:
//! docs/performance.md.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use motodyn_studies::sweep::Sweep;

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

criterion_group!(benches, sweeps);
criterion_main!(benches);
