//! Time of one scenario parse (a preset plus one override), as fit and sweep do per case.
fn main() {
    let n = 2000;
    let t = std::time::Instant::now();
    for i in 0..n {
        let o = vec![format!("body.mass_kg={}", 100.0 + i as f64 * 0.01)];
        std::hint::black_box(motodyn::scenario::from_preset("paper-icem", &o).unwrap());
    }
    println!(
        "{:.1} µs per parse",
        t.elapsed().as_secs_f64() / n as f64 * 1e6
    );
}
