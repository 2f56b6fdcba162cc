//! The full AxisTable from the joint screws, for each thesis fixture:
//! constraint assembly + pivoted QR + null space + rates + link twists + every pair's ISA.
//!
//! Run: `cargo bench --bench axis_table` (the fixtures of `fixtures/`, plus those of
//! `$AXODE_FIXTURES` if set, see fixtures/README.md). Results on the 2-core CI-class
//! machine are in README.md.

use axode::axis_table::compute_axis_table;
use axode::fixture::Fixture;
use axode::velocity::{analyse, solve_rates};
use axode::Input;
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::path::PathBuf;

fn json_files(dir: &std::path::Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("fixtures directory {}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect()
}

/// The repository's fixtures, plus those of `$AXODE_FIXTURES` whose names are new.
fn fixtures() -> Vec<PathBuf> {
    let mut v = json_files(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures"));
    if let Some(extra) = std::env::var_os("AXODE_FIXTURES") {
        for f in json_files(&PathBuf::from(extra)) {
            if !v.iter().any(|g| g.file_name() == f.file_name()) {
                v.push(f);
            }
        }
    }
    v.sort_by(|a, b| a.file_name().cmp(&b.file_name()));
    v
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("axis_table");
    for path in fixtures() {
        let fx = Fixture::load(&path).unwrap();
        let mut inst = fx.instantiate().unwrap();
        let input = [Input::unit(inst.driver.unwrap().0)];
        let name = format!("{} ({} links)", fx.name, inst.mechanism.links().len());
        group.bench_function(name, |b| {
            b.iter(|| {
                let (mech, ws) = (&inst.mechanism, &mut inst.workspace);
                analyse(mech, ws, Some(1)).unwrap();
                solve_rates(mech, ws, &input).unwrap();
                black_box(compute_axis_table(mech, ws).pairs()[0].twist)
            })
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = bench
}
criterion_main!(benches);
