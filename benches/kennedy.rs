//! The geometric engine (`kennedy::locate_axes`: primary, direct Kennedy, coupled
//! stage, parameter process with root confirmation) against the velocity analysis
//! (constraint QR + null space + rates + axis table), on the 8-link fixtures and, for
//! scale, on a determinate one.
//!
//! Run: `cargo bench --bench kennedy` (fixtures from `fixtures/`). After criterion's
//! runs it times the engine once per size on the generated families (scissor lift,
//! spatial chain; `AXODE_KENNEDY_LINKS=50,200` to choose the sizes), with the machine's
//! threads and with one, and fits the growth exponent; results in docs/BENCHMARKS.md.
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

mod growth;
use axode::axis_table::compute_axis_table;
use axode::fixture::Fixture;
use axode::generate::{Family, Generated};
use axode::kennedy::{locate_axes, locate_axes_with, AxisClass, Options};
use axode::position::PositionSolver;
use axode::velocity::{analyse, solve_rates};
use axode::{Input, Workspace};
use criterion::Criterion;
use growth::{sizes, slope};
use std::hint::black_box;
use std::path::PathBuf;
use std::time::{Duration, Instant};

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

/// CPU time of the whole process, every thread (`getrusage(RUSAGE_SELF)`).
fn process_cpu_seconds() -> f64 {
    // SAFETY: an all-zero rusage is a valid value for getrusage to overwrite.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: `ru` is a valid, writable rusage.
    unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut ru) };
    let tv = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    tv(ru.ru_utime) + tv(ru.ru_stime)
}

/// The geometric engine on the generated families (`axode_core::generate`, seed 3) at
/// their reference pose: one run per size and thread count (a run takes up to a second),
/// wall time and the CPU time of all threads, and the growth exponent of the wall time.
fn generated() {
    println!("\nkennedy on generated mechanisms (one run each; cpu: all threads)");
    println!(
        "{:<14} {:>6} {:>7} {:>8} {:>10} {:>10} {:>10}",
        "family", "links", "pairs", "threads", "wall", "cpu", "resolved"
    );
    for family in Family::ALL {
        let mut points = Vec::new();
        for &links in &sizes("AXODE_KENNEDY_LINKS", &[25, 50, 100, 200], &[10, 25]) {
            let g = Generated::with_links(family, links, 3);
            let model = axode::urdf::load_str(&g.urdf, "generated.urdf", None).unwrap();
            let solver = PositionSolver::new(&model);
            let mut ws = Workspace::new(model.mechanism());
            solver.write_screws(&model, &mut ws).unwrap();
            let n = model.mechanism().links().len();
            for threads in [0, 1] {
                let options = Options {
                    max_links: n,
                    threads,
                    ..Options::default()
                };
                let (t0, c0) = (Instant::now(), process_cpu_seconds());
                let table = locate_axes_with(model.mechanism(), &ws, &options).unwrap();
                let (wall, cpu) = (t0.elapsed().as_secs_f64(), process_cpu_seconds() - c0);
                let resolved = table
                    .pairs
                    .iter()
                    .filter(|p| p.class != AxisClass::Unresolved)
                    .count();
                println!(
                    "{:<14} {:>6} {:>7} {:>8} {:>8.1}ms {:>8.1}ms {:>10}",
                    family.name(),
                    n,
                    table.pairs.len(),
                    if threads == 0 {
                        "auto".to_string()
                    } else {
                        threads.to_string()
                    },
                    wall * 1e3,
                    cpu * 1e3,
                    resolved
                );
                if threads == 0 {
                    points.push((n as f64, wall));
                }
            }
        }
        if points.len() >= 2 {
            println!(
                "{:<14} growth exponent k (wall, auto threads): {:.2}",
                family.name(),
                slope(&points)
            );
        }
    }
}

fn main() {
    let mut c = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3))
        .configure_from_args();
    bench(&mut c);
    c.final_summary();
    generated();
}
