//! A query allocates nothing: counted with a global allocator in this test binary, on the
//! querying thread only (the test harness's own threads allocate when they like).

use fluentpick_policy::{DemoSample, Demonstration, MudsConfig, MudsPolicy};
use glam::{DQuat, DVec3};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    // `const`: reading it from inside the allocator allocates nothing itself.
    static COUNTED: Cell<bool> = const { Cell::new(false) };
}

fn count() {
    if COUNTED.try_with(Cell::get).unwrap_or(false) {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static A: Counting = Counting;

#[test]
fn queries_allocate_nothing() {
    let samples: Vec<DemoSample> = (0..500)
        .map(|i| {
            let t = i as f64 * 0.01;
            DemoSample {
                t_s: t,
                position: DVec3::new(0.5, 0.05 * t, 0.3),
                orientation: DQuat::IDENTITY,
                gripper_width: 0.08,
            }
        })
        .collect();
    let cfg = MudsConfig {
        restarts: 1,
        ..MudsConfig::default()
    };
    let mut p =
        MudsPolicy::train(&Demonstration::from_samples(&samples).unwrap(), &cfg, 1).unwrap();
    // After an insertion the workspace is resized once, outside the query.
    p.correct_attractor(DVec3::new(0.8, 0.1, 0.3), DVec3::X)
        .unwrap();
    let mut ws = p.gp().workspace();
    let before = ALLOCS.load(Ordering::SeqCst);
    COUNTED.set(true);
    let mut acc = 0.0;
    for k in 0..200 {
        let x = DVec3::new(0.5 + 0.001 * k as f64, 0.1, 0.3);
        let c = p.query(x, DQuat::IDENTITY);
        acc += c.position.x + c.gripper_width;
        let s = p.gp().query(&x.to_array(), &mut ws);
        acc += s.variance + ws.mean()[0] + ws.grad_variance()[1];
    }
    COUNTED.set(false);
    let after = ALLOCS.load(Ordering::SeqCst);
    assert!(acc.is_finite());
    assert_eq!(after - before, 0, "allocations during queries");
}
