//! What the solver probes (`explicit_probe`, `wmethod_probe`) share: a preset's dry 20 s case,
//! its reference run at rtol 1e-10, and the speed error against it.
use motodyn::simulate::worst_speed_error;
use motodyn::solver::{SolverOptions, Step};
use motodyn::vehicle::Vehicle;

/// End of the probed run, s.
pub const T_END: f64 = 20.0;

/// The preset's dry case (its vehicle and initial state) and its RODAS4 steps at rtol 1e-10;
/// exits with status 2 for an unknown preset, or for a run with events (a probe integrates one
/// mode only).
pub fn event_free_case(name: &str) -> (Vehicle, Vec<f64>, Vec<Step>) {
    let p = match motodyn::presets::preset(name, "dry") {
        Ok(p) => p,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    let v = Vehicle::new(&p).expect("a shipped preset builds");
    let y0 = v.initial_state();
    let options = SolverOptions {
        rtol: 1e-10,
        ..Default::default()
    };
    let mut reference: Vec<Step> = Vec::new();
    let end = motodyn::simulate::drive(&v, 0.0, &y0, T_END, options, |s, _| {
        reference.push(*s);
        true
    })
    .expect("the reference run");
    if end.stats.events > 0 {
        eprintln!("{name}: the run has events; this probe integrates one mode only");
        std::process::exit(2);
    }
    (v, y0, reference)
}

/// The worst speed error of `(t, speed)` pairs (the state `vx` of `n`) against the reference
/// steps (relative, floor 1 % of the top speed: docs/performance.md's measure).
pub fn speed_error(reference: &[Step], n: usize, vx: usize, ends: &[(f64, f64)]) -> f64 {
    let mut at = vec![0.0; n];
    let mut r = 0;
    let (mut ours, mut theirs) = (Vec::new(), Vec::new());
    for &(t, speed) in ends {
        while r + 1 < reference.len() && reference[r].t1() < t {
            r += 1;
        }
        reference[r].interpolate(t, &mut at);
        ours.push(speed);
        theirs.push(at[vx]);
    }
    worst_speed_error(&ours, &theirs)
}
