//! `motodyn run --timings`: where a run's wall time goes, phase by phase, on stderr.
//!
//! A whole `motodyn run` of the paper case takes a few milliseconds, most of them outside the
//! solver (docs/performance.md, issue 12); timing the process from outside mixes in the
//! start-up and a virtual machine's noise. The phases are marked where they end, from one
//! clock started first thing in `main`; off (one relaxed atomic load a mark) unless asked.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};

static START: OnceLock<Instant> = OnceLock::new();
static ON: AtomicBool = AtomicBool::new(false);
static MARKS: Mutex<Vec<(&'static str, Duration)>> = Mutex::new(Vec::new());

/// Start the clock (first thing in `main`).
pub fn start() {
    START.get_or_init(Instant::now);
}

/// Record the phases from now on (the marks before are not kept).
pub fn enable() {
    ON.store(true, Ordering::Relaxed);
    mark("start-up and arguments");
}

/// The phase `phase` ends now.
pub fn mark(phase: &'static str) {
    if !ON.load(Ordering::Relaxed) {
        return;
    }
    let at = START.get_or_init(Instant::now).elapsed();
    if let Ok(mut m) = MARKS.lock() {
        m.push((phase, at));
    }
}

/// The table of the phases recorded, or `None` if none was.
pub fn report() -> Option<String> {
    table(&MARKS.lock().ok()?)
}

/// The table of phases ending at the times `marks` (from the start of `main`): each phase's
/// time and share of the whole, and the whole.
fn table(marks: &[(&str, Duration)]) -> Option<String> {
    let total = marks.last()?.1.as_secs_f64();
    let mut out = String::from("timings (wall, from the start of main):\n");
    let mut before = Duration::ZERO;
    for &(phase, at) in marks {
        let took = at.saturating_sub(before).as_secs_f64();
        out.push_str(&format!(
            "  {phase:<34} {:>8.3} ms  {:>5.1} %\n",
            took * 1e3,
            100.0 * took / total.max(1e-12)
        ));
        before = at;
    }
    out.push_str(&format!("  {:<34} {:>8.3} ms\n", "in all", total * 1e3));
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_phase_is_the_time_since_the_one_before() {
        let ms = Duration::from_millis;
        let t = table(&[("a", ms(1)), ("b", ms(4)), ("c", ms(9))]).unwrap_or_default();
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines.len(), 5, "{t}");
        // 1, 3 and 5 ms of 9: 11.1 %, 33.3 %, 55.6 %
        for (line, (name, took, share)) in lines[1..4].iter().zip([
            ("a", "1.000", "11.1"),
            ("b", "3.000", "33.3"),
            ("c", "5.000", "55.6"),
        ]) {
            let words: Vec<&str> = line.split_whitespace().collect();
            assert_eq!(words, [name, took, "ms", share, "%"], "{t}");
        }
        assert_eq!(
            lines[4].split_whitespace().collect::<Vec<_>>(),
            ["in", "all", "9.000", "ms"]
        );
        assert!(table(&[]).is_none());
    }
}
