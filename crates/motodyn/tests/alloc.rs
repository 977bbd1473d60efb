//! The hot path allocates nothing: no heap allocation per right-hand-side evaluation or per
//! solver step. A counting global allocator (per thread) sees every allocation of this binary.

use motodyn::presets::preset;
use motodyn::simulate::drive;
use motodyn::solver::{OdeSystem, SolverOptions};
use motodyn::stopping::stop_vehicle;
use motodyn::vehicle::{Running, Vehicle};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
    static LIVE: Cell<isize> = const { Cell::new(0) };
    static PEAK: Cell<isize> = const { Cell::new(0) };
}

fn grow(by: isize) {
    LIVE.with(|l| {
        l.set(l.get() + by);
        PEAK.with(|p| p.set(p.get().max(l.get())));
    });
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        grow(layout.size() as isize);
        // SAFETY: forwarded unchanged to the system allocator
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        grow(-(layout.size() as isize));
        // SAFETY: forwarded unchanged to the system allocator
        unsafe { System.dealloc(ptr, layout) }
    }
}

/// Largest growth of this thread's live heap while `f` runs, bytes.
fn peak_growth(f: impl FnOnce()) -> isize {
    let base = LIVE.with(|l| l.get());
    PEAK.with(|p| p.set(base));
    f();
    PEAK.with(|p| p.get()) - base
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(|c| c.get())
}

#[test]
fn rhs_and_solver_steps_do_not_allocate() {
    for name in ["paper-icem", "paper-em", "scooter-125"] {
        let v = Vehicle::new(&preset(name, "wet").unwrap()).unwrap();
        let y0 = v.initial_state();
        let mut dy = vec![0.0; y0.len()];
        let sys = Running {
            vehicle: &v,
            mode: v.initial_mode(0.0, &y0),
        };
        let mut g = [0.0; motodyn::vehicle::event::COUNT];
        let before = allocations();
        for _ in 0..1000 {
            sys.rhs(0.0, &y0, &mut dy);
            sys.rhs_events(0.0, &y0, &mut dy, &mut g);
        }
        assert_eq!(allocations(), before, "{name}: rhs allocated");
        let mut steps = 0;
        let before = allocations();
        let stats = drive(&v, 0.0, &y0, 20.0, SolverOptions::default(), |_, _| {
            steps += 1;
            true
        })
        .unwrap()
        .stats;
        assert_eq!(
            allocations(),
            before,
            "{name}: {} steps allocated",
            stats.steps
        );
        assert!(steps > 50);
    }
    let p = preset("scooter-125", "dry").unwrap();
    let b = stop_vehicle(&p, true).unwrap();
    let y0 = b.cruise_state(25.0);
    let before = allocations();
    let end = drive(&b, 0.0, &y0, 1.0, SolverOptions::default(), |_, _| true).unwrap();
    assert_eq!(allocations(), before, "braking with ABS allocated");
    assert!(end.stats.steps > 10);
}

#[test]
fn a_streamed_run_holds_bounded_memory_whatever_its_length() {
    // 2000 s at the default 0.01 s interval: 200 001 rows. The summary keeps at most
    // 32 768 slip blocks (1.6 MB) whatever the length; keeping every row's slips (24 bytes,
    // as before) needs 4.8 MB here, and more with the length.
    use motodyn::simulate::{simulate_streaming, RunOptions};
    let v = Vehicle::new(&preset("paper-icem", "dry").unwrap()).unwrap();
    let opts = RunOptions {
        duration_s: 2000.0,
        ..Default::default()
    };
    let mut rows = 0usize;
    let grown = peak_growth(|| {
        let s = simulate_streaming(&v, &opts, |_| rows += 1).unwrap();
        assert!(s.complete);
    });
    assert_eq!(rows, 200_001);
    assert!(
        grown < 3_000_000,
        "a 200 001-row run grew the heap by {grown} bytes"
    );
}

#[test]
fn a_sink_can_stop_the_run_at_once() {
    use motodyn::simulate::{simulate_streaming_until, RunOptions};
    let v = Vehicle::new(&preset("paper-icem", "dry").unwrap()).unwrap();
    let mut rows = 0usize;
    let s = simulate_streaming_until(&v, &RunOptions::default(), |_| {
        rows += 1;
        rows < 10
    })
    .unwrap();
    assert_eq!(rows, 10, "no row after the sink said stop");
    assert!(!s.complete, "a stopped run is not complete");
    // the integration ended with the rows: no more steps than a run of 0.1 s takes
    let short = motodyn::simulate::simulate_streaming(
        &v,
        &RunOptions {
            duration_s: 0.1,
            ..Default::default()
        },
        |_| {},
    )
    .unwrap();
    assert!(
        s.solver.steps <= short.solver.steps,
        "{:?} vs {:?}",
        s.solver,
        short.solver
    );
}
