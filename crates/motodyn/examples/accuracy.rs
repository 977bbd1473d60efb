//! Worst relative speed difference between a run at rtol and one at 1e-10, every output row.
fn main() {
    for name in ["paper-icem", "paper-em"] {
        let v = motodyn::vehicle::Vehicle::new(&motodyn::presets::preset(name, "dry").unwrap())
            .unwrap();
        let run = |rtol: f64| {
            motodyn::simulate::simulate(
                &v,
                &motodyn::simulate::RunOptions {
                    rtol,
                    ..Default::default()
                },
            )
            .unwrap()
        };
        let reference = run(1e-10);
        for rtol in [1e-6, 1e-7, 1e-8] {
            let r = run(rtol);
            let speeds = |r: &motodyn::simulate::RunResult| -> Vec<f64> {
                r.samples.iter().map(|s| s.obs.vx_m_s).collect()
            };
            let (a, b) = (speeds(&r), speeds(&reference));
            let worst_floor = motodyn::simulate::worst_speed_error(&a, &b);
            // without the floor (the first row, where both start at the same speed, left out)
            let worst = a
                .iter()
                .zip(&b)
                .skip(1)
                .map(|(a, b)| (a - b).abs() / b.abs().max(1e-300))
                .fold(0.0, f64::max);
            println!("{name} rtol {rtol:e}: worst relative {worst:.2e}, with 1 % floor {worst_floor:.2e}, steps {}", r.summary.solver.steps);
        }
    }
}
