//! The frame service on real shared memory: a never-blocking publisher that counts what
//! it could not deliver, gap detection, the in-process logger thread, a separate-process
//! subscriber (`axode_logger record`) that receives every frame, limits and mismatched
//! settings. Every test uses its own iceoryx2 root, prefix and service name.
#![cfg(feature = "ipc")]

mod common;

use axode::frame::{FrameBuf, FrameShape, FrameStamp};
use axode::ipc::{FramePublisher, FrameSubscriber, IpcConfig, IpcError, SequenceCheck};
use axode::logger::source::FixtureSource;
use axode::logger::{Config, Format, LoggerConfig, LoggerThread};
use common::TempDir;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// A private iceoryx2 root (in a directory removed after the test), prefix and service
/// for one test.
fn private_ipc(tag: &str) -> (IpcConfig, TempDir) {
    let k = COUNTER.fetch_add(1, Ordering::Relaxed);
    let dir = TempDir::new(&format!("ipc_{tag}"));
    let cfg = IpcConfig {
        service_name: format!("axode/test/{tag}/{k}"),
        root_path: Some(dir.join("iox").display().to_string()),
        prefix: format!("t{}_{k}_", std::process::id()),
        subscriber_buffer: 256,
        history: 0,
        poll_interval_us: 200,
        ..IpcConfig::default()
    };
    (cfg, dir)
}

fn flyer() -> FixtureSource {
    FixtureSource::load(
        &common::fixtures_dir().join("planar_single_flyer.json"),
        "world",
    )
    .unwrap()
}

#[test]
fn full_queue_never_blocks_publisher_counts_and_subscriber_sees_the_gap() {
    let (mut cfg, _dir) = private_ipc("full");
    cfg.subscriber_buffer = 8;
    let mut publisher = FramePublisher::new(&cfg, "pub").unwrap();
    let mut sub = FrameSubscriber::new(&cfg, "sub", false).unwrap();
    let t0 = Instant::now();
    for i in 0..100u64 {
        publisher
            .publish_with(FrameShape::EMPTY, |f| f.stamp = FrameStamp::from_nanos(i))
            .unwrap();
    }
    assert!(t0.elapsed() < Duration::from_secs(2), "{:?}", t0.elapsed());
    let s = publisher.stats();
    assert_eq!(s.published, 100);
    assert_eq!(s.deliveries, 8);
    assert_eq!(s.undelivered, 92);
    let mut seqs = Vec::new();
    sub.receive(1000, |f, _| seqs.push(f.sequence)).unwrap();
    assert_eq!(seqs, (0..8).collect::<Vec<_>>());
    publisher
        .publish(&FrameBuf::new(FrameShape::EMPTY))
        .unwrap();
    let mut checks = Vec::new();
    sub.receive(1000, |f, c| checks.push((f.sequence, c)))
        .unwrap();
    assert_eq!(
        checks,
        vec![(100, SequenceCheck::Gap { first: 8, last: 99 })]
    );
    assert_eq!(sub.tracker().missing, 92);
    assert_eq!(sub.tracker().received, 9);
}

#[test]
fn subscriber_receives_frames_zero_copy_with_content() {
    let (cfg, _dir) = private_ipc("content");
    let mut src = flyer();
    let mut publisher = FramePublisher::new(&cfg, "pub").unwrap();
    let mut sub = FrameSubscriber::new(&cfg, "sub", false).unwrap();
    let mut sent = Vec::new();
    for i in 0..50u64 {
        let mut f = src.frame();
        src.fill(
            i,
            FrameStamp {
                sec: 10,
                nanosec: i as u32,
            },
            &mut f,
        )
        .unwrap();
        publisher.publish(&f).unwrap();
        sent.push(f);
    }
    let mut got = Vec::new();
    sub.receive(1000, |f, c| {
        assert!(matches!(
            c,
            SequenceCheck::First { sequence: 0 } | SequenceCheck::InOrder
        ));
        got.push(f.to_owned())
    })
    .unwrap();
    assert_eq!(got.len(), 50);
    for (i, (g, s)) in got.iter().zip(&sent).enumerate() {
        assert_eq!(g.sequence, i as u64);
        assert_eq!(g.stamp, s.stamp);
        assert_eq!(g.pairs(), s.pairs());
        assert_eq!(g.rates(), s.rates());
        assert_eq!(g.mechanism_hash, s.mechanism_hash);
        assert_eq!(g.link_name(7), Some("8"));
        assert!(g.publish_time_ns > 0);
    }
    // Different driver rates give different frames.
    assert_ne!(got[0].pairs()[5].rate, got[1].pairs()[5].rate);
}

#[test]
fn mismatched_settings_are_clear_errors() {
    let (cfg, _dir) = private_ipc("mismatch");
    let _publisher = FramePublisher::new(&cfg, "pub").unwrap();
    let bigger = IpcConfig {
        subscriber_buffer: cfg.subscriber_buffer * 4,
        ..cfg.clone()
    };
    let e = FrameSubscriber::new(&bigger, "sub", false)
        .err()
        .expect("mismatch");
    let msg = e.to_string();
    assert!(matches!(e, IpcError::Mismatch { .. }), "{msg}");
    assert!(
        msg.contains("subscriber_buffer") && msg.contains(&cfg.service_name),
        "{msg}"
    );
    let overflow = IpcConfig {
        safe_overflow: !cfg.safe_overflow,
        ..cfg.clone()
    };
    let msg = FrameSubscriber::new(&overflow, "sub", false)
        .err()
        .expect("mismatch")
        .to_string();
    assert!(msg.contains("safe_overflow"), "{msg}");
    let bad = IpcConfig {
        history: cfg.subscriber_buffer + 1,
        ..cfg.clone()
    };
    let msg = FrameSubscriber::new(&bad, "sub", false)
        .err()
        .expect("invalid")
        .to_string();
    assert!(msg.contains("history"), "{msg}");
}

#[test]
fn subscriber_limit_is_enforced() {
    let (mut cfg, _dir) = private_ipc("limit");
    cfg.max_subscribers = 1;
    let _a = FrameSubscriber::new(&cfg, "a", false).unwrap();
    let e = FrameSubscriber::new(&cfg, "b", false).err().expect("limit");
    assert!(
        matches!(
            e,
            IpcError::Limit {
                what: "subscribers",
                limit: 1,
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn built_in_logger_thread_records_every_frame() {
    let (cfg, dir) = private_ipc("thread");
    let config = Config {
        ipc: cfg.clone(),
        logger: LoggerConfig {
            output_dir: dir.join("out"),
            formats: vec![Format::Rosbag2],
            ..LoggerConfig::default()
        },
    };
    let logger = LoggerThread::spawn(config, "logger").unwrap();
    let mut publisher = FramePublisher::new(&cfg, "pub").unwrap();
    let mut src = flyer();
    let mut frame = src.frame();
    for i in 0..300u64 {
        src.fill(i, FrameStamp::from_nanos(1_000_000 * i), &mut frame)
            .unwrap();
        publisher.publish(&frame).unwrap();
        std::thread::sleep(Duration::from_micros(500));
    }
    assert_eq!(publisher.stats().undelivered, 0);
    let bag = logger.bag_dir().to_path_buf();
    let summary = logger.stop().unwrap();
    assert_eq!(summary.frames, 300);
    assert_eq!(summary.missing, 0);
    assert_eq!(
        (summary.first_sequence, summary.last_sequence),
        (Some(0), Some(299))
    );
    // axes + markers + 7 ground twists per frame
    assert_eq!(summary.messages, 300 * 9);
    let meta = std::fs::read_to_string(bag.join("metadata.yaml")).unwrap();
    assert!(meta.contains("message_count: 2700"), "{meta}");
    assert!(
        meta.contains("type: axode_msgs/msg/ScrewAxisArray"),
        "{meta}"
    );
    // The MCAP file is complete: the Rust reader sees every message.
    let file = std::fs::read(&summary.files[0]).unwrap();
    let n = mcap::MessageStream::new(&file).unwrap().count();
    assert_eq!(n, 2700);
}

#[test]
fn separate_process_subscriber_receives_every_frame() {
    let (cfg, dir) = private_ipc("proc");
    let out = dir.join("out");
    // The logger's stdout and stderr, shown when the test fails.
    let log_path = dir.join("logger.log");
    let log = std::fs::File::create(&log_path).unwrap();
    let logs = || std::fs::read_to_string(&log_path).unwrap_or_default();
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_axode_logger"))
        .args(["record", "--format", "csv", "--max-frames", "500"])
        .args(["--service", &cfg.service_name])
        .args(["--root", cfg.root_path.as_deref().unwrap()])
        .args(["--prefix", &cfg.prefix])
        .args(["--buffer", &cfg.subscriber_buffer.to_string()])
        .args(["--history", "0"])
        .arg("--output-dir")
        .arg(&out)
        .stdout(log.try_clone().unwrap())
        .stderr(log)
        .spawn()
        .unwrap();
    let mut publisher = FramePublisher::new(&cfg, "pub").unwrap();
    let deadline = Instant::now() + Duration::from_secs(20);
    while publisher.subscriber_count() == 0 {
        assert!(
            Instant::now() < deadline,
            "the logger never subscribed\n{}",
            logs()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    let mut src = flyer();
    let mut frame = src.frame();
    for i in 0..500u64 {
        src.fill(i, FrameStamp::from_nanos(i), &mut frame).unwrap();
        publisher.publish(&frame).unwrap();
        std::thread::sleep(Duration::from_micros(300));
    }
    assert_eq!(publisher.stats().undelivered, 0);
    let deadline = Instant::now() + Duration::from_secs(20);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("the logger did not stop after 500 frames\n{}", logs());
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(status.success(), "{status}\n{}", logs());
    let csv: Vec<PathBuf> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
        .collect();
    assert_eq!(csv.len(), 1, "{csv:?}\n{}", logs());
    let text = std::fs::read_to_string(&csv[0]).unwrap();
    let seqs: Vec<u64> = text
        .lines()
        .skip(1)
        .step_by(28)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(seqs, (0..500).collect::<Vec<_>>());
    assert_eq!(text.lines().count(), 1 + 500 * 28);
}

/// Publishes `n` single-flyer frames `gap` apart to a logger thread with `rotation` and
/// returns its summary and the directory holding its files.
fn record_with_rotation(
    tag: &str,
    rotation: axode::logger::Rotation,
    formats: Vec<Format>,
    n: u64,
    gap: Duration,
) -> (axode::logger::LoggerSummary, TempDir) {
    let (cfg, dir) = private_ipc(tag);
    let config = Config {
        ipc: cfg.clone(),
        logger: LoggerConfig {
            output_dir: dir.join("out"),
            formats,
            rotation,
            ..LoggerConfig::default()
        },
    };
    let logger = LoggerThread::spawn(config, "logger").unwrap();
    let mut publisher = FramePublisher::new(&cfg, "pub").unwrap();
    let mut src = flyer();
    let mut frame = src.frame();
    for i in 0..n {
        src.fill(i, FrameStamp::from_nanos(1_000_000 * i), &mut frame)
            .unwrap();
        publisher.publish(&frame).unwrap();
        std::thread::sleep(gap);
    }
    assert_eq!(publisher.stats().undelivered, 0);
    (logger.stop().unwrap(), dir)
}

#[test]
fn files_rotate_by_size_and_together_hold_every_message() {
    let rotation = axode::logger::Rotation {
        max_bytes: 400_000,
        max_seconds: 0,
    };
    let (s, _dir) = record_with_rotation(
        "rot_size",
        rotation,
        vec![Format::Mcap],
        300,
        Duration::from_micros(500),
    );
    assert_eq!((s.frames, s.missing), (300, 0));
    assert!(s.files.len() >= 3, "{} files: {:?}", s.files.len(), s.files);
    let mut total = 0;
    for f in &s.files {
        let bytes = std::fs::read(f).unwrap();
        // Each file is a complete MCAP (footer and all), readable on its own.
        let n = mcap::MessageStream::new(&bytes).unwrap().count();
        assert!(n > 0, "{f:?} is empty");
        total += n;
    }
    assert_eq!(total as u64, s.messages);
    assert_eq!(s.messages, 300 * 9);
}

#[test]
fn files_rotate_by_time() {
    let rotation = axode::logger::Rotation {
        max_bytes: 0,
        max_seconds: 1,
    };
    // 2.6 s of frames: at least three files.
    let (s, _dir) = record_with_rotation(
        "rot_time",
        rotation,
        vec![Format::Rosbag2],
        130,
        Duration::from_millis(20),
    );
    assert_eq!((s.frames, s.missing), (130, 0));
    assert!(s.files.len() >= 3, "{:?}", s.files);
    let total: usize = s
        .files
        .iter()
        .map(|f| {
            mcap::MessageStream::new(&std::fs::read(f).unwrap())
                .unwrap()
                .count()
        })
        .sum();
    assert_eq!(total as u64, s.messages);
    // metadata.yaml names every file of the bag.
    let meta = std::fs::read_to_string(s.files[0].parent().unwrap().join("metadata.yaml")).unwrap();
    for f in &s.files {
        let name = f.file_name().unwrap().to_str().unwrap();
        assert!(
            meta.contains(name),
            "{name} missing from metadata.yaml:\n{meta}"
        );
    }
}

/// A planar chain of `cells` four-bar cells, frozen at one instant: the ground, rockers
/// `r0..=r<cells>` pivoted on it about one metre apart, and couplers `c<i>` from `r<i-1>`
/// to `r<i>`: `2 cells + 2` links, `3 cells + 1` revolute joints, `cells` loops, mobility
/// 1 (driven at the ground pivot of `r0`). Every joint point is perturbed (a fixed
/// pseudo-random sequence) so that no two rockers are parallel and no instant is special.
fn four_bar_chain(cells: usize) -> axode::fixture::FrozenInstant {
    use axode::math::{vec3, Vec3};
    use axode::{JointId, JointKind, MechanismBuilder, Twist, Workspace};
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut jitter = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        0.1 * ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
    };
    let mut b = MechanismBuilder::new(format!("four_bar_chain_{cells}"));
    b.link("ground");
    for i in 0..=cells {
        b.link(format!("r{i}"));
    }
    for i in 1..=cells {
        b.link(format!("c{i}"));
    }
    let mut points = Vec::new();
    for i in 0..=cells {
        b.joint(
            format!("G{i}"),
            JointKind::Revolute,
            "ground",
            format!("r{i}"),
        );
        points.push(vec3(i as f64 + jitter(), jitter(), 0.0));
    }
    for i in 1..=cells {
        let x = (i - 1) as f64;
        b.joint(
            format!("A{i}"),
            JointKind::Revolute,
            format!("r{}", i - 1),
            format!("c{i}"),
        );
        points.push(vec3(x + 0.3 + jitter(), 0.6 + jitter(), 0.0));
        b.joint(
            format!("B{i}"),
            JointKind::Revolute,
            format!("c{i}"),
            format!("r{i}"),
        );
        points.push(vec3(x + 1.2 + jitter(), 1.0 + jitter(), 0.0));
    }
    let mechanism = b.build().unwrap();
    assert_eq!(mechanism.links().len(), 2 * cells + 2);
    let mut workspace = Workspace::new(&mechanism);
    for (j, p) in points.iter().enumerate() {
        workspace
            .set_joint_screws(
                &mechanism,
                JointId(j),
                &[Twist::rotation_about(Vec3::z(), *p)],
            )
            .unwrap();
    }
    axode::fixture::FrozenInstant {
        mechanism,
        workspace,
        driver: Some((JointId(0), 1.0)),
        nominal_mobility: Some(1),
    }
}

/// `frames` frames of a `links`-link four-bar chain, from the node's publisher (room made
/// once for the model, then one loan per update, filled in shared memory) through real
/// iceoryx2 to the built-in logger thread and its rosbag2 bag; read back, every frame's
/// axis array holds every pair of the mechanism, named, with the rate the frame carried.
/// Returns (frame bytes, mean publish time).
fn big_mechanism_end_to_end(links: usize, frames: u64) -> (usize, Duration) {
    use axode::msg::axode::ScrewAxisArray;
    let tag = format!("big{links}");
    let (mut cfg, dir) = private_ipc(&tag);
    // Every frame fits the logger's queue (no pacing needed); shared memory stays small.
    cfg.subscriber_buffer = frames as usize;
    cfg.max_subscribers = 2;
    let config = Config {
        ipc: cfg.clone(),
        logger: LoggerConfig {
            output_dir: dir.join("out"),
            formats: vec![Format::Rosbag2],
            marker_pairs: axode::logger::convert::TwistPairs::Ground,
            ..LoggerConfig::default()
        },
    };
    let mut src = FixtureSource::from_instant(four_bar_chain((links - 2) / 2), "world").unwrap();
    let shape = src.shape();
    assert_eq!(shape.links, links);
    let pairs = links * (links - 1) / 2;
    let logger = LoggerThread::spawn(config, "logger").unwrap();
    let mut publisher = FramePublisher::new(&cfg, "pub").unwrap();
    publisher.reserve(shape).unwrap();
    let mut sent: Vec<Vec<f64>> = Vec::new();
    let mut publishing = Duration::ZERO;
    for i in 0..frames {
        let t = Instant::now();
        let mut rates = Vec::new();
        let n = publisher
            .publish_with(shape, |f| {
                src.fill(i, FrameStamp::from_nanos(1_000_000 * i), f)
                    .unwrap();
                rates = f.pairs().iter().map(|r| r.rate).collect();
            })
            .unwrap();
        publishing += t.elapsed();
        assert_eq!(n, 1);
        assert_eq!(rates.len(), pairs);
        sent.push(rates);
    }
    assert_eq!(publisher.stats().undelivered, 0);
    assert_eq!(publisher.stats().failed, 0);
    let bag = logger.bag_dir().to_path_buf();
    let summary = logger.stop().unwrap();
    assert_eq!((summary.frames, summary.missing), (frames, 0));
    // axes + markers + one twist per link but the ground
    assert_eq!(summary.messages, frames * (2 + links as u64 - 1));
    let meta = std::fs::read_to_string(bag.join("metadata.yaml")).unwrap();
    assert!(
        meta.contains(&format!("message_count: {}", summary.messages)),
        "{meta}"
    );
    let want = common::every_pair_names(src.mechanism());
    let mut k = 0;
    for file in &summary.files {
        let bytes = std::fs::read(file).unwrap();
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            if m.channel.topic != "/axode/axes" {
                continue;
            }
            let axes: ScrewAxisArray = axode::msg::from_cdr(&m.data).unwrap();
            assert_eq!(axes.header.frame_id, "world");
            assert_eq!(axes.axes.len(), pairs, "frame {k}");
            let got: Vec<(String, String)> = axes
                .axes
                .iter()
                .map(|a| (a.a.clone(), a.b.clone()))
                .collect();
            assert!(
                got == want,
                "frame {k}: the pairs differ from the mechanism's"
            );
            for (a, rate) in axes.axes.iter().zip(&sent[k]) {
                assert_eq!(a.rate, *rate, "frame {k}: {} {}", a.a, a.b);
            }
            k += 1;
        }
    }
    assert_eq!(k as u64, frames);
    (shape.bytes(), publishing / frames as u32)
}

#[test]
fn a_50_link_mechanism_goes_through_iceoryx2_into_the_bag_with_every_pair() {
    let (bytes, t) = big_mechanism_end_to_end(50, 20);
    // 26 + 2 x 73 + 3 x 50 + 9 x 1225 + the names' words
    assert!((90_000..100_000).contains(&bytes), "{bytes}");
    eprintln!("50 links: frames of {bytes} B, {t:?} per publish (fill included)");
}

#[test]
fn a_200_link_mechanism_goes_through_iceoryx2_into_the_bag_with_every_pair() {
    let (bytes, t) = big_mechanism_end_to_end(200, 6);
    assert!((1_400_000..1_500_000).contains(&bytes), "{bytes}");
    eprintln!("200 links: frames of {bytes} B, {t:?} per publish (fill included)");
}

#[test]
fn frames_that_would_not_fit_the_shared_memory_budget_are_refused_by_name() {
    let (mut cfg, _dir) = private_ipc("budget");
    cfg.max_shared_memory = 64 << 20;
    let mut publisher = FramePublisher::new(&cfg, "pub").unwrap();
    // 200 links: 1.4 MB frames, 2 MiB samples, 4 x (256 + 2) + 2 of them.
    let shape = FrameShape {
        links: 200,
        freedoms: 298,
        names_bytes: 1000,
    };
    let e = publisher.reserve(shape).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, IpcError::SharedMemory { .. }), "{msg}");
    for what in [
        "ipc.max_shared_memory 67108864",
        "subscriber_buffer 256",
        "max_subscribers 4",
        "1034 samples of 2097152 bytes",
    ] {
        assert!(msg.contains(what), "`{what}` not in: {msg}");
    }
    // The update path refuses it too, counted as failed; a small frame still goes.
    assert!(publisher.publish_with(shape, |_| ()).is_err());
    assert_eq!(publisher.stats().failed, 1);
    publisher.publish_with(FrameShape::EMPTY, |_| ()).unwrap();
}

#[test]
fn a_subscriber_reads_frames_of_models_of_any_size_in_turn() {
    // One publisher, frames growing from 4 to 120 links and back: the data segment grows
    // under a connected subscriber, which reads every frame whole.
    let (mut cfg, _dir) = private_ipc("grow");
    cfg.subscriber_buffer = 8;
    let mut publisher = FramePublisher::new(&cfg, "pub").unwrap();
    let mut sub = FrameSubscriber::new(&cfg, "sub", false).unwrap();
    for links in [4usize, 16, 17, 60, 120, 8] {
        let shape = FrameShape {
            links,
            freedoms: links,
            names_bytes: 0,
        };
        publisher
            .publish_with(shape, |f| {
                f.mechanism_hash = links as u64;
                f.pair_count = shape.pairs() as u32;
                let parts = f.parts_mut();
                for (k, r) in parts.pairs.iter_mut().enumerate() {
                    r.rate = k as f64;
                }
            })
            .unwrap();
        let mut seen = 0;
        sub.receive(10, |f, _| {
            f.check().unwrap();
            assert_eq!(f.shape(), shape);
            assert_eq!(f.mechanism_hash, links as u64);
            assert_eq!(f.pairs().len(), shape.pairs());
            assert!(f
                .pairs()
                .iter()
                .enumerate()
                .all(|(k, r)| r.rate == k as f64));
            seen += 1;
        })
        .unwrap();
        assert_eq!(seen, 1, "{links} links");
    }
    assert_eq!(sub.tracker().missing, 0);
}
