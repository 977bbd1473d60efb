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
            let vmax = reference
                .samples
                .iter()
                .map(|s| s.obs.vx_m_s)
                .fold(0.0, f64::max);
            let mut worst: f64 = 0.0;
            let mut worst_floor: f64 = 0.0;
            for (a, b) in r.samples.iter().zip(&reference.samples).skip(1) {
                let d = (a.obs.vx_m_s - b.obs.vx_m_s).abs();
                worst = worst.max(d / b.obs.vx_m_s.abs().max(1e-300));
                worst_floor = worst_floor.max(d / b.obs.vx_m_s.abs().max(0.01 * vmax));
            }
            println!("{name} rtol {rtol:e}: worst relative {worst:.2e}, with 1 % floor {worst_floor:.2e}, steps {}", r.summary.solver.steps);
        }
    }
}
