//! Runs the paper ICEM dry case N times (default 20) and prints the time per run; used by
//! `bench/scipy_paper_icem.py` and by profilers (`valgrind --tool=callgrind`).
fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(20);
    let params = motodyn::presets::preset("paper-icem", "dry").expect("preset");
    let v = motodyn::vehicle::Vehicle::new(&params).expect("valid preset");
    let opts = motodyn::simulate::RunOptions {
        output_interval_s: 20.0,
        ..Default::default()
    };
    let start = std::time::Instant::now();
    let mut speed = 0.0;
    for _ in 0..n {
        speed = motodyn::simulate::simulate_streaming(&v, &opts, |_| {})
            .expect("paper run finishes")
            .final_speed_km_per_h;
    }
    let per_run = start.elapsed().as_secs_f64() / n as f64;
    println!("speed at 20 s {speed} km/h");
    println!("seconds per run {per_run:e}");
}
