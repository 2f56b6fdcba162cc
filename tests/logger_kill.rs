//! kill -9 of `axode_logger`: the MCAP file stays readable up to the last flushed
//! chunk, and a restarted logger cleans up the dead one's iceoryx2 resources and
//! resumes, with the publisher's history covering the frames it missed.
#![cfg(feature = "ipc")]

mod common;
#[path = "common/logger.rs"]
mod logger_common;

use axode::frame::{AxisFrame, FrameStamp};
use axode::ipc::{FramePublisher, IpcConfig};
use axode::logger::source::FixtureSource;
use logger_common::{linear_read, mcap_files, start_logger};
use std::path::Path;
use std::time::{Duration, Instant};

/// Sequence numbers of `/axode/axes` readable from a (possibly truncated) MCAP file.
fn axes_sequences(path: &Path) -> Vec<u32> {
    linear_read(&std::fs::read(path).unwrap()).1
}

#[test]
fn kill9_then_restart_loses_nothing() {
    let dir = std::env::temp_dir().join(format!("axode_kill9_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let cfg = IpcConfig {
        service_name: format!("axode/test/kill9/{}", std::process::id()),
        root_path: Some(dir.join("iox").display().to_string()),
        prefix: format!("k{}_", std::process::id()),
        subscriber_buffer: 1024,
        history: 1000,
        ..IpcConfig::default()
    };
    let mut src = FixtureSource::load(
        &common::fixtures_dir().join("planar_single_flyer.json"),
        "world",
    )
    .unwrap();
    let (out1, out2) = (dir.join("out1"), dir.join("out2"));
    let mut first = start_logger(&cfg, &out1);
    let mut publisher = FramePublisher::new(&cfg, "pub").unwrap();
    let deadline = Instant::now() + Duration::from_secs(20);
    while publisher.subscriber_count() == 0 {
        assert!(Instant::now() < deadline);
        std::thread::sleep(Duration::from_millis(5));
    }
    let mut frame = AxisFrame::zeroed();
    let mut send = |publisher: &mut FramePublisher, i: u64| {
        src.fill(i, FrameStamp::from_nanos(i * 2_000_000), &mut frame)
            .unwrap();
        publisher.publish(&frame).unwrap();
        std::thread::sleep(Duration::from_millis(2));
    };
    for i in 0..300 {
        send(&mut publisher, i);
    }
    first.kill().unwrap(); // SIGKILL
    first.wait().unwrap();
    // The node keeps publishing while no logger runs.
    for i in 300..400 {
        send(&mut publisher, i);
    }
    let second = start_logger(&cfg, &out2);
    for i in 400..600 {
        send(&mut publisher, i);
    }
    std::thread::sleep(Duration::from_millis(300));
    // SIGINT finishes the second file.
    assert_eq!(
        unsafe { libc_kill(second.id() as i32, 2) },
        0,
        "SIGINT to the logger"
    );
    let out = second.wait_with_output().unwrap();
    assert!(out.status.success());

    let killed = mcap_files(&out1);
    assert_eq!(killed.len(), 1);
    let seq1 = axes_sequences(&killed[0]);
    assert!(seq1.len() >= 100, "only {} frames readable", seq1.len());
    assert_eq!(seq1, (0..seq1.len() as u32).collect::<Vec<_>>());
    let seq2 = axes_sequences(&mcap_files(&out2)[0]);
    // History: the restarted logger first gets the frames the publisher still holds.
    assert!(*seq2.first().unwrap() as usize <= seq1.len(), "{}", seq2[0]);
    assert_eq!(*seq2.last().unwrap(), 599);
    let mut all: Vec<u32> = seq1.iter().chain(&seq2).copied().collect();
    all.sort_unstable();
    all.dedup();
    assert_eq!(all, (0..600).collect::<Vec<_>>());
    // The summary of the restarted logger: the dead logger's node was cleaned up.
    let summary = std::fs::read_dir(&out2)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.to_string_lossy().ends_with("_summary.yaml"))
        .unwrap();
    let text = std::fs::read_to_string(summary).unwrap();
    assert!(text.contains("missing: 0"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

extern "C" {
    #[link_name = "kill"]
    fn libc_kill(pid: i32, sig: i32) -> i32;
}
