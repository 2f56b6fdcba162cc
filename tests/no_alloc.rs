//! The steady state does not allocate: after the first evaluation, analysing an instant,
//! solving the rates and filling the axis table touch no heap (counted by a global
//! allocator, on this thread only).

mod common;

use axode::axis_table::compute_axis_table;
use axode::fixture::Fixture;
use axode::velocity::{analyse, solve_rates};
use axode::Input;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if COUNTING.with(|c| c.get()) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        System.alloc(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        System.dealloc(p, l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        if COUNTING.with(|c| c.get()) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        System.realloc(p, l, n)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_during(f: impl FnOnce()) -> usize {
    COUNT.with(|c| c.set(0));
    COUNTING.with(|c| c.set(true));
    f();
    COUNTING.with(|c| c.set(false));
    COUNT.with(|c| c.get())
}

#[test]
fn axis_table_evaluation_does_not_allocate() {
    // The counter itself works.
    assert!(allocations_during(|| drop(std::hint::black_box(vec![1u8; 10]))) >= 1);
    for path in common::fixture_files() {
        let fx = Fixture::load(&path).unwrap();
        let mut inst = fx.instantiate().unwrap();
        let (mech, ws) = (&inst.mechanism, &mut inst.workspace);
        let input = [Input::unit(inst.driver.unwrap().0)];
        let mut evaluate = || {
            analyse(mech, ws, Some(1)).unwrap();
            solve_rates(mech, ws, &input).unwrap();
            std::hint::black_box(compute_axis_table(mech, ws).pairs().len());
        };
        evaluate(); // the first evaluation may warm anything up
        let n = allocations_during(|| {
            for _ in 0..100 {
                evaluate();
            }
        });
        assert_eq!(n, 0, "{}: {n} allocations in 100 evaluations", fx.name);
    }
}
