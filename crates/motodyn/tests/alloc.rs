//! The hot path allocates nothing: no heap allocation per right-hand-side evaluation or per
//! solver step. A counting global allocator (per thread) sees every allocation of this binary.

use motodyn::presets::preset;
use motodyn::solver::{OdeSystem, Rodas4, SolverOptions};
use motodyn::vehicle::braking::BrakingVehicle;
use motodyn::vehicle::Vehicle;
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
        let before = allocations();
        for _ in 0..1000 {
            v.rhs(0.0, &y0, &mut dy);
        }
        assert_eq!(allocations(), before, "{name}: rhs allocated");
        let solver = Rodas4::new(SolverOptions::default());
        let mut steps = 0;
        let before = allocations();
        let stats = solver
            .integrate(&v, 0.0, &y0, 20.0, |_| {
                steps += 1;
                true
            })
            .unwrap();
        assert_eq!(
            allocations(),
            before,
            "{name}: {} steps allocated",
            stats.steps
        );
        assert!(steps > 50);
    }
    let p = preset("scooter-125", "dry").unwrap();
    let b = BrakingVehicle::new(&p, true);
    let y0 = b.initial_state(25.0);
    let before = allocations();
    Rodas4::new(SolverOptions::default())
        .integrate(&b, 0.0, &y0, 1.0, |_| true)
        .unwrap();
    assert_eq!(allocations(), before, "braking with ABS allocated");
}
