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
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        // SAFETY: forwarded unchanged to the system allocator
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged to the system allocator
        unsafe { System.dealloc(ptr, layout) }
    }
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
        let mut g = [0.0; 16];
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
