//! `ipc.subscriber_buffer: auto` (the default) on real shared memory with a generated
//! 200-link model: the publisher sizes the service for the model's frames (which the old
//! fixed 1024 could not hold in the default 1 GiB), subscribers take the service's
//! buffer, a separate `axode_logger` with the default settings records every frame with
//! its content, and losses with the smaller buffer are counted and reported exactly
//! (the logger stopped with SIGSTOP while the queue overflows: no timing involved).
#![cfg(feature = "ipc")]

mod common;
#[path = "common/logger.rs"]
mod logger_common;

use axode::frame::{FrameShape, FrameStamp};
use axode::generate::{Family, Generated};
use axode::ipc::{FramePublisher, FrameSubscriber, IpcConfig, SequenceCheck, AUTO_BUFFER_MAX};
use axode::logger::source::FixtureSource;
use common::TempDir;
use logger_common::{mcap_files, start_logger_with, Logger};
use std::path::Path;
use std::time::{Duration, Instant};

/// Default ipc settings but a private root, prefix and service name.
fn private_ipc(tag: &str, dir: &TempDir) -> IpcConfig {
    let pid = std::process::id();
    IpcConfig {
        service_name: format!("axode/test/auto/{tag}/{pid}"),
        root_path: Some(dir.join("iox").display().to_string()),
        prefix: format!("au{tag}{pid}_"),
        ..IpcConfig::default()
    }
}

/// The generated 200-link scissor lift at its reference pose, as a frame source.
fn lift_200() -> FixtureSource {
    let g = Generated::with_links(Family::ScissorLift, 200, 3);
    let model = axode::urdf::load_str(&g.urdf, "lift.urdf", None).unwrap();
    let posed = axode::urdf::PosedModel::new(model);
    let driver = posed.model.joints()[posed.model.joint_id(&g.driver).unwrap()].mech_joint;
    let inst = posed.freeze(driver).unwrap();
    let src = FixtureSource::from_instant(inst, "world").unwrap();
    assert!(src.shape().links >= 200, "{:?}", src.shape());
    src
}

/// One recorded axis array: its pairs' names and rates.
type Recorded = (Vec<(String, String)>, Vec<f64>);

/// Every `/axode/axes` message of the MCAP files in `out`.
fn recorded_axes(out: &Path) -> Vec<Recorded> {
    use axode::msg::axode::ScrewAxisArray;
    let mut v = Vec::new();
    for file in mcap_files(out) {
        let bytes = std::fs::read(&file).unwrap();
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            if m.channel.topic != "/axode/axes" {
                continue;
            }
            let axes: ScrewAxisArray = axode::msg::from_cdr(&m.data).unwrap();
            assert_eq!(axes.header.frame_id, "world");
            v.push((
                axes.axes
                    .iter()
                    .map(|a| (a.a.clone(), a.b.clone()))
                    .collect(),
                axes.axes.iter().map(|a| a.rate).collect(),
            ));
        }
    }
    v
}

/// Waits (at most 300 s: a debug build converts 19,900 pairs per frame) for the logger
/// to exit by itself (`--max-frames`), successfully.
fn wait_done(logger: &mut Logger) {
    let status = logger.wait_exit(Duration::from_secs(300));
    assert!(
        status.is_some_and(|s| s.success()),
        "{status:?}\n{}",
        logger.output()
    );
}

#[test]
fn a_200_link_model_is_recorded_with_the_default_ipc_settings() {
    let dir = TempDir::new("auto200");
    let cfg = private_ipc("rec", &dir);
    assert!(cfg.is_auto());
    let mut src = lift_200();
    let shape = src.shape();
    let header = axode::ipc::sample_header_bytes();
    // Before auto: 4 x (1024 + 2) + 2 samples of 2 MiB, more than the 1 GiB default.
    assert!(cfg
        .with_buffer(1024)
        .check_shared_memory(shape.bytes(), header)
        .is_err());
    let mut publisher = FramePublisher::with_shape(&cfg, "pub", shape).unwrap();
    publisher.reserve(shape).unwrap();
    let buffer = publisher.subscriber_buffer().unwrap();
    // The largest that fits: 4 x (125 + 2) + 2 = 510 samples of 2 MiB.
    assert_eq!(buffer, cfg.auto_buffer(shape.bytes(), header).unwrap());
    assert!((100..AUTO_BUFFER_MAX).contains(&buffer), "{buffer}");
    cfg.with_buffer(buffer)
        .check_shared_memory(shape.bytes(), header)
        .unwrap();
    assert!(cfg
        .with_buffer(buffer + 1)
        .check_shared_memory(shape.bytes(), header)
        .is_err());
    let (_, _, need) = publisher.shared_memory(shape);
    assert!(need <= cfg.max_shared_memory, "{need}");

    // A separate logger with the default settings (`--buffer auto`), and one in-process
    // auto subscriber: both take the service's buffer.
    let frames = 20u64;
    let out = dir.join("out");
    let mut logger = start_logger_with(
        &cfg,
        &out,
        &["--format", "mcap", "--max-frames", &frames.to_string()],
    );
    let mut sub = FrameSubscriber::new(&cfg, "sub", false).unwrap();
    assert_eq!(sub.buffer_size(), buffer);
    let mut sent = Vec::new();
    for i in 0..frames {
        let mut rates = Vec::new();
        let n = publisher
            .publish_with(shape, |f| {
                src.fill(i, FrameStamp::from_nanos(1_000_000 * (i + 1)), f)
                    .unwrap();
                rates = f.pairs().iter().map(|r| r.rate).collect();
            })
            .unwrap();
        assert_eq!(n, 2, "frame {i}: both subscribers");
        sent.push(rates);
    }
    // Fewer frames than the buffer: nothing dropped, whatever the logger's speed.
    let s = publisher.stats();
    assert_eq!((s.undelivered, s.failed), (0, 0), "{s:?}");
    wait_done(&mut logger);
    let stdout = logger.stdout();
    assert!(
        stdout.contains(&format!("{frames} frames")) && stdout.contains(" 0 missing in 0 gaps"),
        "{stdout}"
    );
    let want = common::every_pair_names(src.mechanism());
    let got = recorded_axes(&out);
    assert_eq!(got.len() as u64, frames);
    for (k, (pairs, rates)) in got.iter().enumerate() {
        assert!(
            *pairs == want,
            "frame {k}: the pairs differ from the model's"
        );
        assert_eq!(
            rates, &sent[k],
            "frame {k}: the rates differ from those sent"
        );
    }
    // The in-process subscriber got the same frames, in order, whole.
    let mut seen = 0u64;
    sub.receive(usize::MAX, |f, check| {
        assert_eq!(f.sequence, seen);
        assert_eq!(f.pairs().len(), want.len());
        let rates: Vec<f64> = f.pairs().iter().map(|r| r.rate).collect();
        assert_eq!(rates, sent[seen as usize]);
        if seen > 0 {
            assert_eq!(check, SequenceCheck::InOrder);
        }
        seen += 1;
    })
    .unwrap();
    assert_eq!(seen, frames);
}

/// True when process `pid` is stopped (state `T` in /proc/PID/stat).
fn stopped(pid: u32) -> bool {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    stat.rsplit_once(')')
        .is_some_and(|(_, rest)| rest.trim_start().starts_with('T'))
}

extern "C" {
    fn kill(pid: i32, sig: i32) -> i32;
}

#[test]
fn losses_with_the_smaller_auto_buffer_are_counted_and_reported() {
    // A smaller budget, so that auto picks a small buffer and the test writes few frames.
    let dir = TempDir::new("autoloss");
    let cfg = IpcConfig {
        max_shared_memory: 96 << 20,
        ..private_ipc("loss", &dir)
    };
    let mut src = lift_200();
    let shape = src.shape();
    let mut publisher = FramePublisher::with_shape(&cfg, "pub", shape).unwrap();
    publisher.reserve(shape).unwrap();
    // 48 samples of 2 MiB: 4 x (9 + 2) + 2 = 46.
    let buffer = publisher.subscriber_buffer().unwrap();
    assert_eq!(buffer, 9);
    let lost = 5u64;
    let total = buffer as u64 + lost + 1;
    let out = dir.join("out");
    let mut logger = start_logger_with(
        &cfg,
        &out,
        &[
            "--format",
            "mcap",
            "--max-frames",
            &(buffer + 1).to_string(),
        ],
    );
    let pid = logger.id();
    // SIGSTOP: the logger takes nothing while its queue overflows.
    assert_eq!(unsafe { kill(pid as i32, 19) }, 0);
    let deadline = Instant::now() + Duration::from_secs(30);
    while !stopped(pid) {
        assert!(Instant::now() < deadline, "the logger did not stop");
        std::thread::sleep(Duration::from_millis(5));
    }
    let mut sent = Vec::new();
    let mut fill = |publisher: &mut FramePublisher, i: u64| {
        let mut rates = Vec::new();
        publisher
            .publish_with(shape, |f| {
                src.fill(i, FrameStamp::from_nanos(1_000_000 * (i + 1)), f)
                    .unwrap();
                rates = f.pairs().iter().map(|r| r.rate).collect();
            })
            .unwrap();
        rates
    };
    for i in 0..total - 1 {
        sent.push(fill(&mut publisher, i));
    }
    // The queue held `buffer` frames: the rest were not delivered, and counted.
    assert_eq!(publisher.stats().undelivered, lost);
    assert_eq!(unsafe { kill(pid as i32, 18) }, 0); // SIGCONT
                                                    // Sent only once the logger has taken the queue: while it is still full, this one
                                                    // would be dropped too (and counted), so send until it is delivered.
    let deadline = Instant::now() + Duration::from_secs(300);
    loop {
        let before = publisher.stats().undelivered;
        let i = publisher.next_sequence();
        let rates = fill(&mut publisher, i);
        if publisher.stats().undelivered == before {
            sent.push(rates);
            break;
        }
        sent.push(rates);
        assert!(Instant::now() < deadline, "the logger never took its queue");
        std::thread::sleep(Duration::from_millis(50));
    }
    let published = publisher.next_sequence();
    let undelivered = publisher.stats().undelivered;
    wait_done(&mut logger);
    let stdout = logger.stdout();
    // Received: 0..buffer-1, then the last one; missing: everything between, exactly
    // the frames the publisher could not deliver.
    let missing = published - (buffer as u64 + 1);
    assert_eq!(missing, undelivered);
    assert!(
        stdout.contains(&format!("{} frames, ", buffer + 1))
            && stdout.contains(&format!(" {missing} missing in 1 gaps")),
        "{stdout}"
    );
    let summary = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.to_string_lossy().ends_with("_summary.yaml"))
        .map(|p| std::fs::read_to_string(p).unwrap())
        .unwrap_or_default();
    for line in [
        format!("missing: {missing}\n"),
        format!("gaps:\n  - [{buffer}, {}]\n", published - 2),
        format!("first_sequence: 0\nlast_sequence: {}\n", published - 1),
    ] {
        assert!(
            summary.contains(&line),
            "{line:?} not in the summary:\n{summary}"
        );
    }
    let got = recorded_axes(&out);
    assert_eq!(got.len(), buffer + 1);
    for (k, (_, rates)) in got.iter().enumerate() {
        let seq = if k < buffer {
            k
        } else {
            published as usize - 1
        };
        assert_eq!(rates, &sent[seq], "frame {k} (sequence {seq})");
    }
}

/// A logger with `--buffer auto` started before any publisher waits for the service
/// (saying so) instead of creating it, then records what the publisher sends.
#[test]
fn an_auto_logger_started_first_waits_for_the_publisher() {
    use std::io::{BufRead, BufReader};
    use std::process::{Command, Stdio};
    let dir = TempDir::new("autowait");
    let cfg = private_ipc("wait", &dir);
    let out = dir.join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_axode_logger"))
        .args([
            "record",
            "--format",
            "mcap",
            "--max-frames",
            "5",
            "--buffer",
            "auto",
        ])
        .args(["--service", &cfg.service_name])
        .args(["--root", cfg.root_path.as_deref().unwrap()])
        .args(["--prefix", &cfg.prefix])
        .arg("--output-dir")
        .arg(&out)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Its first stderr line says it waits (read on a thread: bounded by the channel).
    let stderr = BufReader::new(child.stderr.take().unwrap());
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in stderr.lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let first = rx.recv_timeout(Duration::from_secs(60));
    let waiting = first.as_deref().unwrap_or_default().to_string();
    if !waiting.contains("waiting for the frame service") {
        let _ = child.kill();
        panic!("{first:?}");
    }
    assert!(waiting.contains(&cfg.service_name), "{waiting}");
    let mut src = lift_200();
    let shape = src.shape();
    let mut publisher = FramePublisher::with_shape(&cfg, "pub", shape).unwrap();
    publisher.reserve(shape).unwrap();
    let deadline = Instant::now() + Duration::from_secs(60);
    while publisher.subscriber_count() == 0 {
        assert!(Instant::now() < deadline, "the logger never subscribed");
        std::thread::sleep(Duration::from_millis(10));
    }
    for i in 0..5 {
        publisher
            .publish_with(shape, |f| {
                src.fill(i, FrameStamp::from_nanos(1_000_000 * (i + 1)), f)
                    .unwrap()
            })
            .unwrap();
    }
    assert_eq!(publisher.stats().undelivered, 0);
    let deadline = Instant::now() + Duration::from_secs(300);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("the logger did not exit after 5 frames");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut stdout = String::new();
    std::io::Read::read_to_string(&mut child.stdout.take().unwrap(), &mut stdout).unwrap();
    assert!(status.success(), "{status:?}\n{stdout}");
    assert!(
        stdout.contains("recording")
            && stdout.contains("5 frames, ")
            && stdout.contains(" 0 missing"),
        "{stdout}"
    );
    assert_eq!(recorded_axes(&out).len(), 5);
}

/// Auto with no subscriber connected: a bigger model re-creates the service with the
/// buffer its frames fit, which an auto subscriber and another auto publisher (of a
/// smaller model) then take from the service.
#[test]
fn a_bigger_model_resizes_the_auto_service_while_no_one_subscribes() {
    let dir = TempDir::new("autogrow");
    let cfg = private_ipc("grow", &dir);
    let small = FrameShape {
        links: 4,
        freedoms: 4,
        names_bytes: 64,
    };
    let big = lift_200().shape();
    let mut publisher = FramePublisher::with_shape(&cfg, "pub", small).unwrap();
    publisher.reserve(small).unwrap();
    assert_eq!(publisher.subscriber_buffer(), Some(AUTO_BUFFER_MAX));
    publisher.reserve(big).unwrap();
    let header = axode::ipc::sample_header_bytes();
    let fitted = cfg.auto_buffer(big.bytes(), header).unwrap();
    assert_eq!(publisher.subscriber_buffer(), Some(fitted));
    let mut sub = FrameSubscriber::new(&cfg, "sub", false).unwrap();
    assert_eq!(sub.buffer_size(), fitted);
    publisher.publish_with(big, |_| ()).unwrap();
    let mut n = 0;
    sub.receive(10, |f, _| {
        assert_eq!(f.shape(), big);
        n += 1;
    })
    .unwrap();
    assert_eq!(n, 1);
    let mut other = FramePublisher::with_shape(&cfg, "pub2", small).unwrap();
    other.reserve(small).unwrap();
    assert_eq!(
        other.subscriber_buffer(),
        Some(fitted),
        "the existing service's"
    );
}
