//! The node's work per JointState with cold caches, as the node meets it at 100 Hz: between
//! two inputs other processes run and evict the analysis's and the encoder's data and code
//! from the core's caches. Three cases, with ingest+compute and `encode_into` timed apart
//! (median and p99 of each): warm (nothing between updates); data cold (a sweep over a
//! buffer larger than the core's L2 cache before each update, AXODE_COLD_MB, default 8
//! MiB); data and code cold (the sweep and a URDF parsed and loaded, other code that
//! evicts the analysis's instructions and branch history); idle (a sleep of AXODE_IDLE_MS,
//! default 10 ms, the gap between two inputs at 100 Hz, before each update and nothing
//! else: what the core and the hypervisor do to an idle CPU's caches).
//!
//! Run: `cargo bench --bench node_update_cold` (feature `ros`, on by default).

use axode::msg::cdr::Encoded;
use axode::msg::std::Header;
use axode::msg::visualization::MarkerArray;
use axode::node::engine::IngestJointState;
use axode::node::markers::MarkerBuilder;
use axode::node::params::{defaults, NodeParams};
use std::hint::black_box;
use std::time::{Duration, Instant};

mod common;

const UPDATES: usize = 4000;
/// Updates of the idle case (each after a sleep).
const IDLE_UPDATES: usize = 1000;

fn quantiles(mut v: Vec<Duration>) -> (f64, f64) {
    v.sort();
    let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize].as_secs_f64() * 1e6;
    (at(0.5), at(0.99))
}

fn main() {
    // `cargo bench` passes `--bench`; any other argument is a name filter.
    let filter: Option<String> = std::env::args().skip(1).find(|a| !a.starts_with("--"));
    let mb: usize = std::env::var("AXODE_COLD_MB")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(8);
    let idle = Duration::from_millis(
        std::env::var("AXODE_IDLE_MS")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(10),
    );
    let mut sweep = vec![0u64; mb * 1024 * 1024 / 8];
    let p = NodeParams::from_params(&defaults()).unwrap();
    println!(
        "node_update_cold: {UPDATES} updates per case, a {mb} MiB sweep before each cold one; \
         {IDLE_UPDATES} after a sleep of {idle:?} each"
    );
    println!(
        "{:<34} {:>16} {:>18} {:>18} {:>18}",
        "median / p99 µs", "warm", "data cold", "data+code cold", "idle"
    );
    let other = common::urdf("planar_single_flyer.urdf");
    for (file, crank, range) in common::MECHANISMS {
        let name = file.trim_end_matches(".urdf");
        if filter.as_deref().is_some_and(|f| !name.contains(f)) {
            continue;
        }
        let mut engine = common::engine(file, &p);
        let mut builder = MarkerBuilder::new(p.marker.clone());
        let mut out = Encoded::<MarkerArray>::default();
        let mut input = common::Input::new(crank, range);
        let header = Header {
            stamp: input.last().header.stamp,
            frame_id: engine.base_frame().to_string(),
        };
        let mut row = Vec::new();
        for cold in [0, 1, 2, 3] {
            let updates = if cold == 3 { IDLE_UPDATES } else { UPDATES };
            let mut analysis = Vec::with_capacity(updates);
            let mut encoding = Vec::with_capacity(updates);
            for i in 0..updates + 100 {
                input.next();
                if cold == 3 {
                    std::thread::sleep(idle);
                }
                if cold == 1 || cold == 2 {
                    // Read-modify-write every cache line of the sweep buffer.
                    for w in sweep.iter_mut().step_by(8) {
                        *w = w.wrapping_add(1);
                    }
                    black_box(&sweep);
                }
                if cold == 2 {
                    // Other code, too: a URDF parsed and a model built (the caches of
                    // instructions and branch targets no longer hold the analysis's).
                    black_box(axode::urdf::load_file(&other).unwrap());
                }
                let t0 = Instant::now();
                engine.ingest_state(black_box(input.last())).unwrap();
                black_box(engine.compute().unwrap());
                let t1 = Instant::now();
                builder.encode_into(engine.snapshot().unwrap(), &header, &mut out);
                black_box(&out);
                let t2 = Instant::now();
                if i >= 100 {
                    analysis.push(t1 - t0);
                    encoding.push(t2 - t1);
                }
            }
            row.push([quantiles(analysis), quantiles(encoding)]);
        }
        for (part, k) in [("ingest+compute", 0), ("markers encode_into", 1)] {
            let [(wm, wp), (cm, cp), (om, op), (im, ip)] =
                [row[0][k], row[1][k], row[2][k], row[3][k]];
            println!(
                "{:<34} {wm:>7.2} / {wp:>6.2} {cm:>9.2} / {cp:>6.2} {om:>9.2} / {op:>6.2} {im:>9.2} / {ip:>6.2}",
                format!("{name}/{part}"),
            );
        }
    }
}
