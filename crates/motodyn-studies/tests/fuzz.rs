//! A time-bounded mutation fuzzer for the scenario parser and validator (cargo-fuzz needs a
//! nightly toolchain, which this project's machines do not have). It mutates the shipped
//! scenarios, sweep snippets, route and drive-cycle CSV files byte- and token-wise and checks
//! that parsing never panics, that whatever the parser accepts builds a vehicle and runs a
//! short simulation without panicking or producing NaN, and that a route or trace the CSV
//! readers accept holds finite numbers. Budget: `MOTODYN_FUZZ_SECONDS` (default 3; CI runs 60). Inputs that crash
//! are written to `target/fuzz-crashes/`; keep them in `tests/fuzz-regressions/` as regression
//! tests (every file there is replayed first).

use motodyn::scenario;
use motodyn::simulate::{simulate, RunOptions};
use motodyn_studies::sweep::Sweep;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;
use std::time::{Duration, Instant};

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        // xorshift64*
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const TOKENS: [&str; 27] = [
    "nan",
    "inf",
    "-inf",
    "-0.0",
    "0",
    "1e308",
    "-1e308",
    "1e-320",
    "18446744073709551616",
    "\"\"",
    "\"dry\"",
    "[]",
    "[1, 2]",
    "{}",
    "true",
    "=",
    "[",
    "]",
    "\n",
    "[body]",
    "\"é\"",
    "#",
    "'''",
    "9999999999",
    ",",
    "\"",
    "\r\n",
];

fn mutate(rng: &mut Rng, input: &[u8]) -> Vec<u8> {
    let mut v = input.to_vec();
    for _ in 0..1 + rng.below(4) {
        let pos = rng.below(v.len() + 1);
        match rng.below(6) {
            0 if !v.is_empty() => {
                let i = rng.below(v.len());
                v[i] = rng.next() as u8;
            }
            1 => {
                let t = TOKENS[rng.below(TOKENS.len())].as_bytes();
                v.splice(pos..pos, t.iter().copied());
            }
            2 if !v.is_empty() => {
                let end = (pos + rng.below(40)).min(v.len());
                v.drain(pos.min(end)..end);
            }
            3 => {
                // replace the number after the next '=' with a token
                if let Some(eq) = v[pos.min(v.len())..].iter().position(|&b| b == b'=') {
                    let start = pos + eq + 1;
                    let end = v[start..]
                        .iter()
                        .position(|&b| b == b'\n')
                        .map_or(v.len(), |e| start + e);
                    let t = format!(" {}", TOKENS[rng.below(TOKENS.len())]);
                    v.splice(start..end, t.bytes());
                }
            }
            4 if !v.is_empty() => {
                let a = rng.below(v.len());
                let b = (a + rng.below(200)).min(v.len());
                let chunk: Vec<u8> = v[a..b].to_vec();
                v.splice(pos.min(v.len())..pos.min(v.len()), chunk);
            }
            _ => v.push(rng.next() as u8),
        }
    }
    v
}

/// The property: no panic; accepted scenarios build and run briefly with finite outputs.
fn check(input: &[u8]) -> Result<(), String> {
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        let Ok(text) = std::str::from_utf8(input) else {
            return;
        };
        if let Ok(sc) = scenario::parse(text, &[]) {
            let v = sc.vehicle().expect("parse accepted it, so it builds");
            let opts = RunOptions {
                duration_s: sc.run.duration_s.min(0.05),
                output_interval_s: 0.01,
                max_steps: 20_000,
                ..sc.run
            };
            if let Ok(r) = simulate(&v, &opts) {
                for s in &r.samples {
                    let vals = motodyn::output::row_values(sc.params.powertrain, s);
                    assert!(vals.iter().all(|x| x.is_finite()), "non-finite output");
                }
            }
        }
        let _ = Sweep::parse(text, |_| Err("no files in the fuzzer".into()));
        // the CSV readers, which place their problems at a row's line and a cell's column
        let dry = motodyn::road::Surface::named("dry").expect("dry is a surface");
        for csv in [true, false] {
            match scenario::sections::read_route(text, csv, &dry) {
                Ok(route) => assert!(route.segment.iter().all(|s| s.start_m.is_finite()
                    && s.grade_percent.is_finite()
                    && s.friction_scale.is_finite())),
                Err(e) => assert!(!e.0.is_empty(), "a refused route says why"),
            }
        }
        if let Ok(trace) = motodyn::rider::SpeedTrace::from_csv("fuzz", text) {
            assert!(trace.duration_s().is_finite() && trace.duration_s() > 0.0);
        }
        let _ = scenario::from_preset("paper-em", &[text.lines().next().unwrap_or("").to_string()]);
    }));
    outcome.map_err(|e| {
        e.downcast_ref::<String>()
            .cloned()
            .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_else(|| "panic".into())
    })
}

/// Name of the thread a case runs on (its panics are expected and not printed).
const CASE_THREAD: &str = "fuzz-case";

/// [`check`] on its own thread, failing if it does not finish within `limit`: a hang is a
/// finding too (the hung thread is left behind; the test fails and saves the input).
fn check_within(input: &[u8], limit: Duration) -> Result<(), String> {
    let (tx, rx) = std::sync::mpsc::channel();
    let owned = input.to_vec();
    std::thread::Builder::new()
        .name(CASE_THREAD.into())
        .spawn(move || {
            let _ = tx.send(check(&owned));
        })
        .expect("spawn a fuzz case");
    match rx.recv_timeout(limit) {
        Ok(r) => r,
        Err(_) => Err(format!(
            "did not finish within {} s (a 0.05 s simulation)",
            limit.as_secs()
        )),
    }
}

fn corpus() -> Vec<Vec<u8>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios");
    let mut c: Vec<Vec<u8>> = std::fs::read_dir(root)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| std::fs::read(p).unwrap())
        .collect();
    c.push(b"format = 1\n[base]\npreset = \"paper-em\"\n[axes]\nsurface = [\"dry\"]\n\"body.mass_kg\" = { from = 60.0, to = 90.0, step = 10.0 }\n".to_vec());
    c.push(b"format = 1\n[surface]\nname = \"x\"\nb = 5\nc = 2\nd = 0.5\ne = 0.9\n".to_vec());
    // a route and a drive cycle as CSV (the cycle's first 40 rows), and a route with elevations
    c.push(
        std::fs::read(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/route-bends.csv"),
        )
        .unwrap(),
    );
    let wmtc = motodyn::rider::cycle::BUILTIN_CYCLES[0].2;
    c.push(
        wmtc.lines()
            .take(41)
            .collect::<Vec<_>>()
            .join("\n")
            .into_bytes(),
    );
    c.push(b"distance_m,surface,elevation_m,friction_scale\n0,dry,100,1\n200,\"wet\",104,0.8\n\n300,ice,104,\n".to_vec());
    c
}

#[test]
fn regressions_replay() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz-regressions");
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        let bytes = std::fs::read(&p).unwrap();
        if let Err(msg) = check(&bytes) {
            panic!("{} crashes again: {msg}", p.display());
        }
    }
}

/// Longest a single input may take (parse, build, a 0.05 s run), s.
const CASE_SECONDS: u64 = 5;

#[test]
fn fuzz_scenario_parser_for_a_bounded_time() {
    let seconds: u64 = std::env::var("MOTODYN_FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(3);
    let corpus = corpus();
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15 ^ seconds);
    let start = Instant::now();
    let mut n = 0u64;
    let mut accepted = 0u64;
    // silence the panic printout of this thread while we catch panics on purpose; other
    // tests running in parallel keep theirs
    let hook: std::sync::Arc<dyn Fn(&std::panic::PanicHookInfo<'_>) + Send + Sync> =
        std::panic::take_hook().into();
    let others = hook.clone();
    std::panic::set_hook(Box::new(move |info| {
        if std::thread::current().name() != Some(CASE_THREAD) {
            others(info)
        }
    }));
    let mut crash = None;
    while start.elapsed() < Duration::from_secs(seconds) {
        let base = &corpus[rng.below(corpus.len())];
        let input = mutate(&mut rng, base);
        if std::str::from_utf8(&input).is_ok_and(|t| scenario::parse(t, &[]).is_ok()) {
            accepted += 1;
        }
        if let Err(msg) = check_within(&input, Duration::from_secs(CASE_SECONDS)) {
            crash = Some((input, msg));
            break;
        }
        n += 1;
    }
    std::panic::set_hook(Box::new(move |info| hook(info)));
    if let Some((input, msg)) = crash {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/fuzz-crashes");
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(format!("crash-{n}.toml"));
        std::fs::write(&path, &input).unwrap();
        panic!(
            "input {n} crashed ({msg}); saved to {} — move it to tests/fuzz-regressions/",
            path.display()
        );
    }
    eprintln!("fuzz: {n} inputs in {seconds} s, {accepted} accepted by the parser, no crash");
    assert!(n > 100, "too few inputs: {n}");
}
