//! The plant step allocates nothing: a counting global allocator watches a run of steps.
//! (Its own test binary, since the allocator is global.) Only allocations made by the watched
//! thread count: the test harness's own threads allocate whenever they like.

use rig_sim::integrator::FixedStep;
use rig_sim::model::rig::Setup;
use rig_sim::model::{RigModel, State};
use rig_sim::sim::Simulation;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};

struct Counting;
static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

thread_local! {
    // const-initialised: reading it never allocates.
    static WATCHED: Cell<bool> = const { Cell::new(false) };
}

fn watch(on: bool) {
    WATCHED.with(|w| w.set(on));
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if WATCHED.try_with(Cell::get).unwrap_or(false) {
            ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn stepping_the_plant_allocates_nothing() {
    let m = RigModel::default();
    let setup = Setup::passive(6.0);
    let mut sim = Simulation::new(
        m.plant,
        FixedStep::new(1e-3, 5),
        m.operating(&setup, 0.0),
        State::repeat(1e-3),
    );
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    watch(true);
    for n in 0..10_000 {
        sim.operating = m.operating(&setup, n as f64 * 1e-4);
        sim.step();
    }
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    // The counter works: a Vec allocates, and is counted exactly once.
    let v: Vec<u8> = Vec::with_capacity(16);
    let with_vec = ALLOCATIONS.load(Ordering::SeqCst);
    watch(false);
    assert!(sim.state.iter().all(|x| x.is_finite()));
    assert_eq!(after - before, 0, "allocations during 10 000 steps");
    assert_eq!(
        with_vec - after,
        1,
        "the counter missed a Vec ({})",
        v.capacity()
    );
}
