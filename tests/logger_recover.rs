//! `axode_logger recover` on what a real kill -9 leaves: the killed logger's MCAP file
//! has no summary or footer; the recovered one opens with mcap's indexed reader and
//! holds exactly the messages a linear read of the killed file yields.
#![cfg(feature = "ipc")]

mod common;
#[path = "common/logger.rs"]
mod logger_common;

use axode::frame::FrameStamp;
use axode::ipc::{FramePublisher, IpcConfig};
use axode::logger::source::FixtureSource;
use logger_common::{linear_read, mcap_files, recover, start_logger};
use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant};

/// A private iceoryx2 service, root and prefix per test (tests run in parallel).
fn ipc_config(dir: &Path, tag: &str) -> IpcConfig {
    let pid = std::process::id();
    IpcConfig {
        service_name: format!("axode/test/recover_{tag}/{pid}"),
        root_path: Some(dir.join("iox").display().to_string()),
        prefix: format!("r{tag}{pid}_"),
        subscriber_buffer: 1024,
        history: 0,
        ..IpcConfig::default()
    }
}

#[test]
fn recover_after_kill9_gives_an_indexed_file_with_every_flushed_message() {
    let dir = std::env::temp_dir().join(format!("axode_recover_kill9_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let cfg = ipc_config(&dir, "k");
    let mut src = FixtureSource::load(
        &common::fixtures_dir().join("planar_single_flyer.json"),
        "world",
    )
    .unwrap();
    let out = dir.join("out");
    let mut logger = start_logger(&cfg, &out);
    let mut publisher = FramePublisher::new(&cfg, "pub").unwrap();
    let deadline = Instant::now() + Duration::from_secs(20);
    while publisher.subscriber_count() == 0 {
        assert!(Instant::now() < deadline, "the logger never subscribed");
        std::thread::sleep(Duration::from_millis(5));
    }
    let mut frame = src.frame();
    let mut send = |publisher: &mut FramePublisher, i: u64| {
        src.fill(
            i,
            FrameStamp::from_nanos(1_000_000_000 + i * 2_000_000),
            &mut frame,
        )
        .unwrap();
        publisher.publish(&frame).unwrap();
        std::thread::sleep(Duration::from_millis(2));
    };
    for i in 0..300 {
        send(&mut publisher, i);
    }
    // Mid-stream: the frames of the last flush interval die with it. Killed once more
    // than 100 frames are flushed (a loaded machine may lag behind).
    let flushed = || {
        let files = mcap_files(&out);
        files
            .first()
            .map_or(0, |f| linear_read(&std::fs::read(f).unwrap()).1.len())
    };
    let deadline = Instant::now() + Duration::from_secs(30);
    while flushed() <= 100 {
        assert!(
            Instant::now() < deadline,
            "100 frames not flushed after 30 s\n{}",
            logger.output()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    logger.kill9();
    for i in 300..400 {
        send(&mut publisher, i);
    }
    // Gone before the directory with its iceoryx2 files is removed.
    drop(publisher);
    let killed = mcap_files(&out);
    assert_eq!(killed.len(), 1, "{killed:?}\n{}", logger.output());
    let killed = &killed[0];
    let killed_bytes = std::fs::read(killed).unwrap();
    // The problem being solved: no footer, so no summary for an indexed reader.
    assert!(mcap::read::footer(&killed_bytes).is_err());
    assert!(!matches!(mcap::Summary::read(&killed_bytes), Ok(Some(_))));
    let (counts, seqs) = linear_read(&killed_bytes);
    assert!(
        seqs.len() > 100,
        "only {} frames readable\n{}",
        seqs.len(),
        logger.output()
    );
    assert_eq!(seqs, (0..seqs.len() as u32).collect::<Vec<_>>());

    let o = recover(&[killed.as_os_str(), "--json".as_ref()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let recovered = killed.with_file_name(format!(
        "{}.recovered.mcap",
        killed.file_stem().unwrap().to_str().unwrap()
    ));
    assert_eq!(report["output"], recovered.to_str().unwrap());
    assert_eq!(report["complete"], false);
    assert_eq!(report["had_footer"], false);
    // The killed file is left as it was.
    assert_eq!(std::fs::read(killed).unwrap(), killed_bytes);

    // The recovered file: a summary, and every message through the indexed reader.
    let data = std::fs::read(&recovered).unwrap();
    let summary = mcap::Summary::read(&data).unwrap().expect("a summary");
    let mut got_counts: BTreeMap<String, u64> = BTreeMap::new();
    let mut got_seqs = Vec::new();
    for m in mcap::MessageStream::new(&data).unwrap() {
        let m = m.unwrap();
        if m.channel.topic == "/axode/axes" {
            got_seqs.push(m.sequence);
        }
        *got_counts.entry(m.channel.topic.clone()).or_insert(0) += 1;
    }
    // At least what the linear read gave: recover also salvages the complete records of
    // a chunk the kill cut (a streaming reader stops at that unfinished chunk).
    assert_eq!(&got_seqs[..seqs.len()], &seqs[..]);
    assert_eq!(got_seqs, (0..got_seqs.len() as u32).collect::<Vec<_>>());
    let salvaged = got_seqs.len() > seqs.len();
    if salvaged {
        assert!(
            report["stopped"]
                .as_str()
                .unwrap_or("")
                .contains("salvaged"),
            "{report}"
        );
    }
    for (topic, n) in &counts {
        assert!(got_counts.get(topic).unwrap_or(&0) >= n, "{topic}");
    }
    let counts = got_counts;
    let total: u64 = counts.values().sum();
    assert_eq!(summary.stats.as_ref().unwrap().message_count, total);
    assert_eq!(report["messages"], total);
    let json_counts: BTreeMap<String, u64> = report["topics"]
        .as_object()
        .unwrap()
        .iter()
        .map(|(k, v)| (k.clone(), v["messages"].as_u64().unwrap()))
        .collect();
    assert_eq!(json_counts, counts);
    assert_eq!(
        report["topics"]["/axode/axes"]["type_name"],
        "axode_msgs/msg/ScrewAxisArray"
    );
    let (input_bytes, readable, unreadable) = (
        report["input_bytes"].as_u64().unwrap(),
        report["readable_bytes"].as_u64().unwrap(),
        report["unreadable_bytes"].as_u64().unwrap(),
    );
    assert_eq!(input_bytes, killed_bytes.len() as u64);
    assert_eq!(readable + unreadable, input_bytes);

    // The human report, and an explicit output; a complete input is still rewritten.
    let again = dir.join("again.mcap");
    let o = recover(&[recovered.as_os_str(), "-o".as_ref(), again.as_os_str()]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{text}");
    assert!(text.contains("already complete"), "{text}");
    assert!(
        text.contains(&format!("recovered {total} messages")),
        "{text}"
    );
    assert!(mcap::Summary::read(&std::fs::read(&again).unwrap())
        .unwrap()
        .is_some());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn recover_refuses_what_is_not_mcap_with_one_line() {
    let dir = std::env::temp_dir().join(format!("axode_recover_bad_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("notes.mcap");
    std::fs::write(&bad, "not an mcap file\n").unwrap();
    let missing = dir.join("missing.mcap");
    for (args, what) in [
        (vec![bad.as_os_str()], "not an MCAP file"),
        (vec![missing.as_os_str()], "missing.mcap"),
        (vec![dir.as_os_str()], "no .mcap file"),
        (
            vec![dir.as_os_str(), "-o".as_ref(), bad.as_os_str()],
            "recovered in place",
        ),
    ] {
        let o = recover(&args);
        assert_eq!(o.status.code(), Some(1), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(
            err.starts_with("axode_logger: error: ") && err.contains(what),
            "{err}"
        );
    }
    assert!(!dir.join("notes.recovered.mcap").exists());
    assert!(!dir.join("notes.recovered.mcap.recovering").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// `recover` reads files only: its help lists no iceoryx2 option, while `record` keeps
/// them (after or before the subcommand).
#[test]
fn recover_help_has_no_iceoryx2_options() {
    let help = |args: &[&str]| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_axode_logger"))
            .args(args)
            .output()
            .unwrap();
        assert!(out.status.success(), "{args:?}");
        String::from_utf8(out.stdout).unwrap()
    };
    let recover = help(&["recover", "--help"]);
    assert!(recover.contains("--output"), "{recover}");
    for opt in ["--service", "--root", "--prefix", "--history", "--buffer"] {
        assert!(
            !recover.contains(opt),
            "recover --help lists {opt}:\n{recover}"
        );
        assert!(
            help(&["record", "--help"]).contains(opt),
            "record lacks {opt}"
        );
        assert!(help(&["--help"]).contains(opt), "the top level lacks {opt}");
    }
}
