//! A counting global allocator proves that opening a table and running 10,000 selections (plain,
//! hysteresis, per-view, FOV conversion) allocate nothing. The only test in this binary, so no other
//! test's allocations interfere; counting is per thread, so the harness's own threads do not either.
#![allow(clippy::unwrap_used, clippy::indexing_slicing)]

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use facetlod_runtime::{Hysteresis, Query, Selector, VIEW_DIRECTIONS};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);
thread_local! {
    // `const` initialisation: reading it never allocates.
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

fn note() {
    if COUNTING.with(Cell::get) {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
    }
}

// SAFETY: forwards to the system allocator unchanged; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn open_and_ten_thousand_selections_allocate_nothing() {
    let plain = common::default_grid(5, false);
    let per_view = common::default_grid(5, true);
    let mut rng = common::Rng(77);
    let queries: Vec<Query> = (0..10_000)
        .map(|i| {
            let q = Query::new(
                (rng.unit() * 400.0) as f32,
                (rng.unit() * 4.0) as f32,
                (1.0 + rng.unit() * 80.0) as f32,
            );
            if i % 2 == 0 {
                q.with_view_direction(VIEW_DIRECTIONS[i % 24])
            } else {
                q
            }
        })
        .collect();
    let mut states = [Hysteresis::new(); 16];

    // Sanity: the counter works.
    COUNTING.with(|c| c.set(true));
    let probe = std::hint::black_box(vec![1u8; 8]);
    COUNTING.with(|c| c.set(false));
    drop(probe);
    assert_eq!(ALLOCATIONS.swap(0, Ordering::SeqCst), 1);

    COUNTING.with(|c| c.set(true));
    let a = Selector::open(&plain).unwrap();
    let b = Selector::open(&per_view).unwrap();
    let mut acc = 0usize;
    for (i, q) in queries.iter().enumerate() {
        let s = if i % 2 == 0 { &b } else { &a };
        let q = Query {
            camera_distance: s.reference_camera_distance(q.camera_distance, 1.2, 1440.0),
            ..*q
        };
        acc += s.select(&q, 0.3).lod;
        acc += states[i % 16].select(s, &q, 0.3, 0.05).lod;
        acc += usize::from(s.probability(i % 5, &q).is_some_and(|e| e.outside_grid));
    }
    COUNTING.with(|c| c.set(false));
    assert_eq!(
        ALLOCATIONS.load(Ordering::SeqCst),
        0,
        "allocations during open + 10,000 selections"
    );
    assert!(std::hint::black_box(acc) > 0);
}
