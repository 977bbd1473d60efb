//! Runs a preset's dry case N times (default 20; integration only) and prints the time per
//! run; used by `bench/scipy_paper_icem.py` and by profilers (`valgrind --tool=callgrind`).
//!
//! `profile_run [N] [preset] [exact|finite-difference]` — the preset defaults to paper-icem,
//! the Jacobian to exact.
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(20);
    let name = args.get(2).map_or("paper-icem", String::as_str);
    let jacobian = match args.get(3).map(String::as_str) {
        None | Some("exact") => motodyn::solver::JacobianKind::Exact,
        Some("finite-difference") => motodyn::solver::JacobianKind::FiniteDifference,
        Some(other) => {
            eprintln!("error: Jacobian {other:?}: expected exact or finite-difference");
            std::process::exit(2);
        }
    };
    let params = motodyn::presets::preset(name, "dry").unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(2);
    });
    let v = motodyn::vehicle::Vehicle::new(&params).expect("valid preset");
    let opts = motodyn::simulate::RunOptions {
        output_interval_s: 20.0,
        jacobian,
        ..Default::default()
    };
    let start = std::time::Instant::now();
    let mut speed = 0.0;
    for _ in 0..n {
        speed = motodyn::simulate::simulate_streaming(&v, &opts, |_| {})
            .expect("run finishes")
            .final_speed_km_per_h;
    }
    let per_run = start.elapsed().as_secs_f64() / n as f64;
    println!("speed at 20 s {speed} km/h");
    println!("seconds per run {per_run:e}");
}
