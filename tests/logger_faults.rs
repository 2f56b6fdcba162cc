//! Faults of `axode_logger record` (issue 18, items 4, 6, 7): a full disk (a small tmpfs
//! the test mounts) ends it with one error naming ENOSPC, the file and the totals, its
//! files readable up to the cut and mended by `recover`; a kill -9 with a gap longer
//! than the publisher's history makes the restarted logger report the exact range it
//! missed; a publisher restart (sequence numbers from 0 again) is noted in the summary
//! and on the bag's events topic.
#![cfg(feature = "ipc")]

mod common;
#[path = "common/logger.rs"]
mod logger_common;

use axode::frame::FrameStamp;
use axode::ipc::{FramePublisher, IpcConfig};
use axode::logger::source::FixtureSource;
use axode::logger::ResumePoint;
use logger_common::{linear_read, mcap_files, recover, start_logger, start_logger_with};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// A private iceoryx2 service, root and prefix per test (tests run in parallel).
fn ipc_config(dir: &Path, tag: &str, history: usize) -> IpcConfig {
    let pid = std::process::id();
    IpcConfig {
        service_name: format!("axode/test/faults_{tag}/{pid}"),
        root_path: Some(dir.join("iox").display().to_string()),
        prefix: format!("f{tag}{pid}_"),
        subscriber_buffer: 1024,
        history,
        ..IpcConfig::default()
    }
}

fn source() -> FixtureSource {
    FixtureSource::load(
        &common::fixtures_dir().join("planar_single_flyer.json"),
        "world",
    )
    .unwrap()
}

/// Frame `i` of the fixture, published.
fn send(publisher: &mut FramePublisher, src: &mut FixtureSource, i: u64) {
    let mut frame = src.frame();
    src.fill(i, FrameStamp::from_nanos(1 + i * 5_000_000), &mut frame)
        .unwrap();
    publisher.publish(&frame).unwrap();
}

fn wait_subscribed(publisher: &FramePublisher, n: usize) {
    let deadline = Instant::now() + Duration::from_secs(30);
    while publisher.subscriber_count() < n {
        assert!(Instant::now() < deadline, "no subscriber after 30 s");
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Waits (at most 30 s) until `ok()`, else fails with `what` and `logs()`.
fn wait_until(what: &str, mut ok: impl FnMut() -> bool, logs: impl Fn() -> String) {
    let deadline = Instant::now() + Duration::from_secs(30);
    while !ok() {
        assert!(
            Instant::now() < deadline,
            "{what}: not after 30 s\n{}",
            logs()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn axes_sequences(path: &Path) -> Vec<u32> {
    linear_read(&std::fs::read(path).unwrap_or_default()).1
}

/// The summary YAML of the newest session in `dir`.
fn newest_summary(dir: &Path) -> Option<String> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .ok()?
        .map(|e| e.unwrap().path())
        .filter(|p| p.to_string_lossy().ends_with("_summary.yaml"))
        .collect();
    v.sort();
    std::fs::read_to_string(v.last()?).ok()
}

/// Payloads of `topic` in a complete MCAP file (mcap's indexed reader).
fn payloads(path: &Path, topic: &str) -> Vec<Vec<u8>> {
    let data = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&data)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == topic)
        .map(|m| m.data.into_owned())
        .collect()
}

/// A tmpfs of `size` mounted on a directory, unmounted on drop (also when the test fails).
struct Mount(PathBuf);

impl Mount {
    fn new(dir: &Path, size: &str) -> Result<Mount, String> {
        std::fs::create_dir_all(dir).map_err(|e| e.to_string())?;
        let out = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(dir)
            .output()
            .map_err(|e| format!("mount: {e}"))?;
        if !out.status.success() {
            return Err(format!(
                "mount -t tmpfs: {}",
                String::from_utf8_lossy(&out.stderr).trim()
            ));
        }
        Ok(Mount(dir.to_path_buf()))
    }

    /// Gives the file system `size` (what freeing space on a real disk does).
    fn resize(&self, size: &str) {
        let out = Command::new("mount")
            .args(["-o", &format!("remount,size={size}")])
            .arg(&self.0)
            .output()
            .unwrap();
        assert!(out.status.success(), "{out:?}");
    }
}

impl Drop for Mount {
    fn drop(&mut self) {
        let ok = Command::new("umount")
            .arg(&self.0)
            .status()
            .is_ok_and(|s| s.success());
        if !ok {
            let _ = Command::new("umount").arg("-l").arg(&self.0).status();
        }
    }
}

#[test]
fn a_full_disk_ends_the_logger_with_enospc_totals_and_recoverable_files() {
    let dir = common::TempDir::new("faults_full");
    let disk = dir.path().join("disk");
    let mount = match Mount::new(&disk, "512k") {
        Ok(m) => m,
        Err(reason) => {
            println!("skipped: cannot mount a small file system: {reason}");
            return;
        }
    };
    let cfg = ipc_config(dir.path(), "d", 0);
    let mut src = source();
    let mut logger = start_logger_with(&cfg, &disk, &["--format", "mcap", "--format", "rosbag2"]);
    let mut publisher = FramePublisher::new(&cfg, "pub").unwrap();
    wait_subscribed(&publisher, 1);
    // Published at about 500 Hz until the logger stops (the disk holds a few hundred
    // frames); at most 60 s.
    let t0 = Instant::now();
    let mut i = 0;
    let status = loop {
        if let Some(st) = logger.wait_exit(Duration::ZERO) {
            break st;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "the logger still runs after 60 s on a 512 KiB disk ({i} frames sent)\n{}",
            logger.output()
        );
        send(&mut publisher, &mut src, i);
        i += 1;
        std::thread::sleep(Duration::from_millis(2));
    };
    drop(publisher);
    let logs = logger.output();
    // One clear error, exit 1: no panic (101), no signal.
    assert_eq!(status.code(), Some(1), "{status:?}\n{logs}");
    let stderr = logger.stderr();
    assert!(!stderr.contains("panicked"), "{logs}");
    let error = stderr
        .lines()
        .find(|l| l.starts_with("axode_logger: error: "))
        .unwrap_or_else(|| panic!("no error line\n{logs}"));
    assert!(error.contains("disk full (ENOSPC)"), "{error}");
    assert!(error.contains(&disk.display().to_string()), "{error}");
    let recorded: u64 = error
        .split("stopped after ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no totals in: {error}"));
    assert!(recorded > 0, "{error}");
    assert!(error.contains("frames missing"), "{error}");
    // The summary: in its file if the disk took it, else on stderr.
    match newest_summary(&disk) {
        Some(y) => assert!(y.contains("disk full (ENOSPC)"), "{y}"),
        None => assert!(
            stderr.contains("could not be written") && stderr.contains("frames: "),
            "{logs}"
        ),
    }
    // Every file reads up to its cut (streaming readers: its complete chunks), the
    // frames in order from 0.
    let bag = std::fs::read_dir(&disk)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.is_dir())
        .unwrap_or_else(|| panic!("no bag directory\n{logs}"));
    let plain = mcap_files(&disk);
    let in_bag = mcap_files(&bag);
    assert_eq!((plain.len(), in_bag.len()), (1, 1), "{logs}");
    let mut cut = Vec::new();
    for f in [&plain[0], &in_bag[0]] {
        let seqs = axes_sequences(f);
        assert_eq!(
            seqs,
            (0..seqs.len() as u32).collect::<Vec<_>>(),
            "{}",
            f.display()
        );
        assert!(seqs.len() as u64 <= recorded, "{}: {seqs:?}", f.display());
        cut.push(seqs.len());
    }
    // On the still full disk, recovering in place fails and leaves the file as it was.
    let before = std::fs::read(&in_bag[0]).unwrap();
    let out = recover(&[bag.as_os_str()]);
    if !out.status.success() {
        assert_eq!(std::fs::read(&in_bag[0]).unwrap(), before);
        assert_eq!(out.status.code(), Some(1), "{out:?}");
    }
    // Room again: both recovered, indexed, with every frame before the cut (also those
    // of the chunk the disk cut, up to its last complete record).
    mount.resize("16m");
    let out = recover(&[bag.as_os_str()]);
    assert!(out.status.success(), "{out:?}");
    let recovered = dir.path().join("plain.recovered.mcap");
    let out = recover(&[plain[0].as_os_str(), "-o".as_ref(), recovered.as_os_str()]);
    assert!(out.status.success(), "{out:?}");
    for (f, streamed) in [(&recovered, cut[0]), (&in_bag[0], cut[1])] {
        let data = std::fs::read(f).unwrap();
        let seqs: Vec<u32> = mcap::MessageStream::new(&data)
            .unwrap()
            .map(|m| m.unwrap())
            .filter(|m| m.channel.topic == "/axode/axes")
            .map(|m| m.sequence)
            .collect();
        assert_eq!(
            seqs,
            (0..seqs.len() as u32).collect::<Vec<_>>(),
            "{}",
            f.display()
        );
        // A frame cut after its axes message counts once more than those recorded.
        assert!(
            !seqs.is_empty() && seqs.len() >= streamed && seqs.len() as u64 <= recorded + 1,
            "{}: {} frames recovered, {streamed} streamed, {recorded} recorded\n{}",
            f.display(),
            seqs.len(),
            String::from_utf8_lossy(&out.stdout)
        );
    }
    let meta = std::fs::read_to_string(bag.join("metadata.yaml")).unwrap();
    assert!(meta.contains("/axode/axes"), "{meta}");
    drop(mount);
}

#[test]
fn a_restarted_logger_reports_the_range_it_missed_beyond_the_history() {
    let dir = common::TempDir::new("faults_gap");
    let out = dir.path().join("out");
    let cfg = ipc_config(dir.path(), "g", 50);
    let mut src = source();
    let mut first = start_logger(&cfg, &out);
    let mut publisher = FramePublisher::new(&cfg, "pub").unwrap();
    wait_subscribed(&publisher, 1);
    for i in 0..200 {
        send(&mut publisher, &mut src, i);
        std::thread::sleep(Duration::from_millis(1));
    }
    // Killed once all 200 are flushed: its resume point says so.
    wait_until(
        "resume point at frame 199",
        || ResumePoint::load(&out, &cfg.service_name).is_some_and(|r| r.last_sequence == 199),
        || first.output(),
    );
    first.kill9();
    let killed = mcap_files(&out);
    assert_eq!(killed.len(), 1);
    assert_eq!(
        axes_sequences(&killed[0]),
        (0..200).collect::<Vec<_>>(),
        "{}",
        first.output()
    );
    // 300 frames with no logger: more than the history (50) holds.
    for i in 200..500 {
        send(&mut publisher, &mut src, i);
    }
    let mut second = start_logger(&cfg, &out);
    // The history (frames 450..=499) goes to the new subscriber, then frames go on.
    publisher.update_connections().unwrap();
    for i in 500..600 {
        send(&mut publisher, &mut src, i);
        std::thread::sleep(Duration::from_millis(1));
    }
    let session2 = || mcap_files(&out).into_iter().find(|f| *f != killed[0]);
    wait_until(
        "frame 599 recorded",
        || session2().is_some_and(|f| axes_sequences(&f).last() == Some(&599)),
        || second.output(),
    );
    drop(publisher);
    let status = second.interrupt();
    let logs = second.output();
    assert!(status.is_some_and(|s| s.success()), "{status:?}\n{logs}");
    let seqs = axes_sequences(&session2().unwrap());
    assert_eq!(seqs, (450..600).collect::<Vec<_>>(), "{logs}");
    let y = newest_summary(&out).unwrap();
    assert!(y.contains("missing: 250\n"), "{y}");
    assert!(y.contains("gaps:\n  - [200, 449]\n"), "{y}");
    assert!(y.contains("last_sequence: 199}"), "{y}");
    assert!(y.contains("frames 200..=449 (250 frames) missing"), "{y}");
    assert!(logs.contains("frames 200..=449"), "{logs}");
    // The bag says so too, on the events topic.
    let events = payloads(&session2().unwrap(), "/axode/logger/events");
    assert_eq!(events.len(), 1, "{logs}");
    assert!(String::from_utf8_lossy(&events[0]).contains("frames 200..=449"));
}

#[test]
fn a_publisher_restart_is_noted_in_the_summary_and_the_bag() {
    let dir = common::TempDir::new("faults_restart");
    let out = dir.path().join("out");
    let cfg = ipc_config(dir.path(), "r", 0);
    let mut src = source();
    let mut logger = start_logger(&cfg, &out);
    let file = || mcap_files(&out).into_iter().next();
    let recorded = || file().map_or(0, |f| axes_sequences(&f).len());
    // The node, then the node again: the second publisher counts from 0.
    for (run, count) in [(0, 100), (1, 40)] {
        let mut publisher = FramePublisher::new(&cfg, &format!("pub{run}")).unwrap();
        wait_subscribed(&publisher, 1);
        let before = recorded();
        for i in 0..count {
            send(&mut publisher, &mut src, i);
            std::thread::sleep(Duration::from_millis(1));
        }
        wait_until(
            "every frame recorded",
            || recorded() == before + count as usize,
            || logger.output(),
        );
    }
    let status = logger.interrupt();
    let logs = logger.output();
    assert!(status.is_some_and(|s| s.success()), "{status:?}\n{logs}");
    let seqs = axes_sequences(&file().unwrap());
    let expect: Vec<u32> = (0..100).chain(0..40).collect();
    assert_eq!(seqs, expect, "{logs}");
    let y = newest_summary(&out).unwrap();
    assert!(y.contains("restarts: 1\n"), "{y}");
    assert!(y.contains("missing: 0\n"), "{y}");
    let spans: Vec<&str> = y
        .lines()
        .filter(|l| l.starts_with("  - {publisher: "))
        .collect();
    assert_eq!(spans.len(), 2, "{y}");
    assert!(spans[0].ends_with("first: 0, last: 99}"), "{y}");
    assert!(spans[1].ends_with("first: 0, last: 39}"), "{y}");
    assert!(
        y.contains("a new publisher starts at sequence 0 (the one before: last frame 99)"),
        "{y}"
    );
    let events = payloads(&file().unwrap(), "/axode/logger/events");
    assert_eq!(events.len(), 1, "{logs}");
    assert!(String::from_utf8_lossy(&events[0]).contains("publisher restarted"));
}
