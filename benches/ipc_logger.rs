//! Frame fan-out benchmark for the single-flyer eight-bar (28 pairs):
//! 1. publish -> logger receive latency through iceoryx2 (median, p99): the publisher
//!    stamps `publish_time_ns`, the subscriber (its own thread, its own iceoryx2 node,
//!    as the built-in logger) takes the difference on receipt;
//! 2. the sustained MCAP write rate (frames/s) of the logger's `Recorder` (axes +
//!    markers + 7 twists per frame, CDR, ROS 2 profile, rosbag2 directory).
//!
//! Run: `cargo bench --bench ipc_logger` (release). Fixture from `fixtures/`.
//! Numbers on the 2-core machine are in README.md.

use axode::frame::{FrameBuf, FrameStamp};
use axode::ipc::{FramePublisher, FrameSubscriber, IpcConfig};
use axode::logger::source::FixtureSource;
use axode::logger::{Format, LoggerConfig, Recorder};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

fn fixture() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join("planar_single_flyer.json")
}

fn percentile(sorted: &[u64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize] as f64 / 1000.0
}

fn latency(rate_hz: f64, count: u64, poll_us: u64) {
    let dir = std::env::temp_dir().join(format!("axode_bench_{}", std::process::id()));
    let cfg = IpcConfig {
        service_name: format!("axode/bench/{}", std::process::id()),
        root_path: Some(dir.join("iox").display().to_string()),
        prefix: format!("bench{}_", std::process::id()),
        poll_interval_us: poll_us,
        // The subscriber starts first: an explicit buffer lets it create the service.
        subscriber_buffer: 1024,
        ..IpcConfig::default()
    };
    let ready = Arc::new(AtomicBool::new(false));
    let r2 = ready.clone();
    let c2 = cfg.clone();
    let rx = std::thread::spawn(move || {
        let mut sub = FrameSubscriber::new(&c2, "bench_sub", false).unwrap();
        r2.store(true, Ordering::SeqCst);
        let mut lat = Vec::with_capacity(count as usize);
        let deadline = Instant::now() + Duration::from_secs(120);
        while (lat.len() as u64) < count && Instant::now() < deadline {
            let got = sub
                .receive(1024, |f, _| {
                    lat.push(axode::ipc::now_ns().saturating_sub(f.publish_time_ns))
                })
                .unwrap();
            if got == 0 {
                sub.wait();
            }
        }
        (lat, sub.tracker().missing)
    });
    while !ready.load(Ordering::SeqCst) {
        std::thread::sleep(Duration::from_millis(1));
    }
    let mut src = FixtureSource::load(&fixture(), "world").unwrap();
    let mut publisher = FramePublisher::new(&cfg, "bench_pub").unwrap();
    let shape = src.shape();
    publisher.reserve(shape).unwrap();
    let period = Duration::from_secs_f64(1.0 / rate_hz);
    let t0 = Instant::now();
    for i in 0..count {
        let due = t0 + period * i as u32;
        while Instant::now() < due {
            std::thread::sleep(due - Instant::now());
        }
        publisher
            .publish_with(shape, |f| {
                src.fill(i, FrameStamp::from_nanos(i), f).unwrap()
            })
            .unwrap();
    }
    let (mut lat, missing) = rx.join().unwrap();
    lat.sort_unstable();
    println!(
        "latency publish->receive @ {rate_hz} Hz, poll {poll_us} us, {} frames of {} B: median {:.1} us, p99 {:.1} us, max {:.1} us; missing {missing}, undelivered {}",
        lat.len(),
        shape.bytes(),
        percentile(&lat, 0.5),
        percentile(&lat, 0.99),
        percentile(&lat, 1.0),
        publisher.stats().undelivered
    );
    drop(publisher);
    let _ = std::fs::remove_dir_all(&dir);
}

fn write_rate(count: u64) {
    let dir = std::env::temp_dir().join(format!("axode_bench_out_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let cfg = LoggerConfig {
        output_dir: dir.clone(),
        formats: vec![Format::Rosbag2],
        ..LoggerConfig::default()
    };
    let mut src = FixtureSource::load(&fixture(), "world").unwrap();
    let frames: Vec<FrameBuf> = (0..1000u64)
        .map(|i| {
            let mut f = src.frame();
            src.fill(i, FrameStamp::from_nanos(i * 1_000_000), &mut f)
                .unwrap();
            f.sequence = i;
            f
        })
        .collect();
    let mut rec = Recorder::create(&cfg).unwrap();
    let t0 = Instant::now();
    for i in 0..count {
        let mut f = frames[(i % 1000) as usize].clone();
        f.sequence = i;
        rec.record(&f, axode::ipc::now_ns()).unwrap();
        rec.tick().unwrap();
    }
    let s = rec.finish(None).unwrap();
    let dt = t0.elapsed().as_secs_f64();
    let bytes: u64 = s
        .files
        .iter()
        .map(|p| std::fs::metadata(p).map(|m| m.len()).unwrap_or(0))
        .sum();
    println!(
        "MCAP write (rosbag2, axes + markers + 7 twists per frame): {} frames in {:.2} s = {:.0} frames/s, {:.0} messages/s, {:.1} MB/s",
        count,
        dt,
        count as f64 / dt,
        s.messages as f64 / dt,
        bytes as f64 / dt / 1e6
    );
    let _ = std::fs::remove_dir_all(&dir);
}

fn main() {
    // `cargo bench` passes --bench; `cargo test --benches` passes nothing: run small.
    let quick = !std::env::args().any(|a| a == "--bench");
    let n = if quick { 200 } else { 10_000 };
    latency(1000.0, n, 100);
    latency(1000.0, n, 500);
    write_rate(if quick { 200 } else { 20_000 });
}
