//! Is the paper run stiff? Integrates a preset's dry 20 s case with an explicit method,
//! Dormand–Prince 5(4) (Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.5; FSAL, elementary
//! step-size control), on the vehicle's own right-hand side, and compares the speed at every
//! accepted step with a RODAS4 run at rtol 1e-10 (the measure of docs/performance.md: relative,
//! floor 1 % of the top speed). A measurement for issue 12's "explicit method with stiffness
//! detection" direction, not a solver of motodyn: the run must have no events (checked).
//!
//! `cargo run --release -p motodyn --example explicit_probe -- [preset] [rtol]`
use motodyn::solver::OdeSystem;
use motodyn::vehicle::Running;

mod probe;

const C: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// 5th-order minus embedded 4th-order weights.
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

fn main() {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "paper-icem".into());
    let rtol: f64 = match args.next().map(|s| s.parse()) {
        None => 1e-6,
        Some(Ok(r)) => r,
        Some(Err(_)) => {
            eprintln!("rtol: expected a number");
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
    let scale: Vec<f64> = (0..n).map(|i| sys.scale(i)).collect();
    let vx = v.idx.vx;
    let (mut t, mut y, mut h): (f64, _, f64) = (0.0, y0.clone(), 1e-4);
    let mut k = vec![vec![0.0; n]; 7];
    sys.rhs(t, &y, &mut k[0]);
    let (mut rhs, mut accepted, mut rejected) = (1usize, 0usize, 0usize);
    // the speed at each accepted step, and the reference's there
    let (mut ends, mut steps) = (Vec::new(), Vec::new());
    let (mut stage, mut at) = (vec![0.0; n], vec![0.0; n]);
    while t < t_end {
        h = h.min(t_end - t);
        for s in 1..7 {
            for i in 0..n {
                stage[i] = y[i] + h * (0..s).map(|j| A[s][j] * k[j][i]).sum::<f64>();
            }
            sys.rhs(t + C[s] * h, &stage, &mut k[s]);
            rhs += 1;
        }
        let err = ((0..n)
            .map(|i| {
                let e = h * (0..7).map(|j| E[j] * k[j][i]).sum::<f64>();
                let sc = rtol * (scale[i] + y[i].abs().max(stage[i].abs()));
                (e / sc).powi(2)
            })
            .sum::<f64>()
            / n as f64)
            .sqrt();
        if err <= 1.0 {
            t += h;
            y.copy_from_slice(&stage);
            k.swap(0, 6); // first same as last
            accepted += 1;
            steps.push(h);
            ends.push((t, y[vx]));
        } else {
            rejected += 1;
        }
        h *= (0.9 * err.max(1e-10).powf(-0.2)).clamp(0.2, 5.0);
    }
    // the fastest mode: power iteration on the exact Jacobian of the dynamic states at a few
    // times of the reference run (its largest |eigenvalue| and the state it lives in)
    let nd = sys.dyn_dim();
    let mut modes = String::new();
    for &tq in &[0.5, 2.0, 10.0, 19.0] {
        let i = reference.iter().position(|s| s.t1() >= tq).unwrap_or(0);
        reference[i].interpolate(tq, &mut at);
        let mut f = [0.0; motodyn::solver::MAX_STATES];
        let mut jac = [[0.0; motodyn::solver::MAX_STATES]; motodyn::solver::MAX_DYN];
        if !sys.jacobian(tq, &at, &mut f[..n], &mut jac) {
            break;
        }
        let mut x = vec![1.0; nd];
        let mut lambda = 0.0;
        for _ in 0..500 {
            let jx: Vec<f64> = (0..nd)
                .map(|row| (0..nd).map(|col| jac[col][row] * x[col]).sum())
                .collect();
            let norm = jx.iter().map(|v| v * v).sum::<f64>().sqrt();
            let dot: f64 = (0..nd).map(|q| jx[q] * x[q]).sum::<f64>();
            lambda = dot / x.iter().map(|v| v * v).sum::<f64>();
            x = jx.iter().map(|v| v / norm).collect();
        }
        let big = (0..nd)
            .max_by(|&a, &b| x[a].abs().total_cmp(&x[b].abs()))
            .unwrap_or(0);
        modes.push_str(&format!(
            "\n  t = {tq} s: dominant eigenvalue {lambda:.0} 1/s, mostly state {big} \
             (front wheel {}, rear {}, vx {})",
            v.idx.omega_front, v.idx.omega_rear, vx
        ));
    }
    let worst = probe::speed_error(&reference, n, vx, &ends);
    steps.sort_by(f64::total_cmp);
    println!(
        "{name}, Dormand-Prince 5(4) at rtol {rtol:e}: {accepted} steps ({rejected} rejected), \
         {rhs} right-hand sides; step median {:.2e} s, largest {:.2e} s; worst speed error \
         {worst:.1e}; RODAS4 at rtol 1e-10 took {} steps",
        steps[steps.len() / 2],
        steps[steps.len() - 1],
        reference.len()
    );
    println!("{modes}");
}
