//! The geometric engine (`kennedy::locate_axes`: primary, direct Kennedy, coupled
//! stage, parameter process with root confirmation) against the velocity analysis
//! (constraint QR + null space + rates + axis table), on the 8-link fixtures and, for
//! scale, on a determinate one.
//!
//! Run: `cargo bench --bench kennedy` (fixtures from `fixtures/`).
//!
//! Results log (`cargo bench --bench kennedy`, release, 2-core Intel Xeon VM,
//! criterion median; 2026-12-14, final code of issue 4):
//!
//! | fixture | kennedy::locate_axes | velocity analysis + axis table |
//! |---|---|---|
//! | planar_single_flyer (8 links, parameter process) | 229 µs | 3.0 µs |
//! | spherical_eightbar_a (8 links, parameter process) | 262 µs | 3.6 µs |
//! | planar_sixbar (6 links, direct only) | 28 µs | 1.8 µs |
//! | schoenflies_rhhhr (5 links, coupled stage) | 19 µs | 1.2 µs |
//!
//! History: the first version (one SVD per subspace operation) took 7.0 ms / 4.2 ms on
//! the two eight-bars; the rank-revealing pivoted QR brought that to 0.55 / 0.85 ms on
//! a loaded machine, and rejecting seed-on-known-axis roots before their confirming
//! propagation to the numbers above. The engine stays ~15-75x slower than the velocity
//! analysis: it factorises a few thousand 6x12 matrices (every triangle of every pair,
//! plus one full propagation per candidate root), where the velocity analysis
//! factorises one. It answers a different question (how the axes follow from each
//! other and why), not the real-time one.

use axode::axis_table::compute_axis_table;
use axode::fixture::Fixture;
use axode::kennedy::locate_axes;
use axode::velocity::{analyse, solve_rates};
use axode::Input;
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::path::PathBuf;

const FIXTURES: [&str; 4] = [
    "planar_single_flyer",
    "spherical_eightbar_a",
    "planar_sixbar",
    "schoenflies_rhhhr",
];

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures")
}

fn bench(c: &mut Criterion) {
    for name in FIXTURES {
        let path = dir().join(format!("{name}.json"));
        let Ok(fx) = Fixture::load(&path) else {
            eprintln!("skipping {name}: not found in {}", dir().display());
            continue;
        };
        let mut inst = fx.instantiate().unwrap();
        let links = inst.mechanism.links().len();
        let mut group = c.benchmark_group(format!("{name} ({links} links)"));
        group.bench_function("kennedy::locate_axes", |b| {
            b.iter(|| {
                let t = locate_axes(&inst.mechanism, &inst.workspace).unwrap();
                black_box(t.pairs.len())
            })
        });
        let input = [Input::unit(inst.driver.unwrap().0)];
        group.bench_function("velocity analysis + axis table", |b| {
            b.iter(|| {
                let (mech, ws) = (&inst.mechanism, &mut inst.workspace);
                analyse(mech, ws, Some(1)).unwrap();
                solve_rates(mech, ws, &input).unwrap();
                black_box(compute_axis_table(mech, ws).pairs()[0].twist)
            })
        });
        group.finish();
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(std::time::Duration::from_millis(500))
        .measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
