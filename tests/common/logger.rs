//! Helpers of the logger tests (tests/logger_kill.rs, tests/logger_recover.rs): an
//! `axode_logger record` process on a private iceoryx2 service, and reading what it wrote.
#![allow(dead_code)]

use axode::ipc::IpcConfig;
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// `axode_logger record --format mcap --flush-ms 50` on `cfg`'s service, writing to `out`;
/// returns once it prints that it records (at most 30 s, then the test fails).
pub fn start_logger(cfg: &IpcConfig, out: &Path) -> Child {
    let mut child = Command::new(env!("CARGO_BIN_EXE_axode_logger"))
        .args(["record", "--format", "mcap", "--flush-ms", "50"])
        .args(["--service", &cfg.service_name])
        .args(["--root", cfg.root_path.as_deref().unwrap()])
        .args(["--prefix", &cfg.prefix])
        .args(["--buffer", &cfg.subscriber_buffer.to_string()])
        .args(["--history", &cfg.history.to_string()])
        .arg("--output-dir")
        .arg(out)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // The first line is printed once subscribed; read it on a thread so that a logger
    // that never gets there fails the test instead of hanging it. The thread then drains
    // stdout to its end: the pipe stays open for the logger's exit summary.
    let stdout = child.stdout.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let mut reader = BufReader::new(stdout);
        let mut line = String::new();
        let _ = reader.read_line(&mut line);
        let _ = tx.send(line);
        let _ = std::io::copy(&mut reader, &mut std::io::sink());
    });
    match rx.recv_timeout(Duration::from_secs(30)) {
        Ok(line) if line.contains("recording") => child,
        other => {
            let _ = child.kill();
            let _ = child.wait();
            panic!("the logger did not start: {other:?}");
        }
    }
}

/// The `.mcap` files in `dir`, sorted.
pub fn mcap_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    v.sort();
    v
}

/// Per-topic message counts and the `/axode/axes` sequence numbers of a (possibly cut)
/// MCAP file, by a linear read that stops at the first unreadable record.
pub fn linear_read(data: &[u8]) -> (BTreeMap<String, u64>, Vec<u32>) {
    let mut topics: BTreeMap<u16, String> = BTreeMap::new();
    let mut counts = BTreeMap::new();
    let mut seqs = Vec::new();
    for rec in mcap::read::LinearReader::new(data).unwrap() {
        let Ok(rec) = rec else { break }; // the unfinished tail
        let records: Vec<mcap::records::Record> = match rec {
            mcap::records::Record::Chunk { header, data } => {
                match mcap::read::ChunkReader::new(header, &data) {
                    Ok(r) => r.filter_map(Result::ok).map(|r| r.into_owned()).collect(),
                    Err(_) => break,
                }
            }
            mcap::records::Record::DataEnd(_) => break, // the summary repeats channels
            other => vec![other.into_owned()],
        };
        for r in records {
            match r {
                mcap::records::Record::Channel(c) => {
                    topics.insert(c.id, c.topic);
                }
                mcap::records::Record::Message { header, .. } => {
                    let topic = topics[&header.channel_id].clone();
                    if topic == "/axode/axes" {
                        seqs.push(header.sequence);
                    }
                    *counts.entry(topic).or_insert(0) += 1;
                }
                _ => {}
            }
        }
    }
    (counts, seqs)
}
