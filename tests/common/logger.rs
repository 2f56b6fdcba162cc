//! Helpers of the logger tests (tests/logger_kill.rs, tests/logger_recover.rs): an
//! `axode_logger record` process on a private iceoryx2 service, and reading what it wrote.
#![allow(dead_code)]

use axode::ipc::IpcConfig;
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// A running `axode_logger record`: its stdout is collected, its stderr goes to a file
/// beside its output directory; both are in [`Logger::output`] for assertion messages.
/// Killed and reaped on drop if still running.
pub struct Logger {
    child: Option<Child>,
    stdout: Arc<Mutex<String>>,
    stderr_path: PathBuf,
}

/// `axode_logger record --format mcap --flush-ms 50` on `cfg`'s service, writing to `out`
/// (stderr to `out` + `.stderr`); returns once it is ready: it printed that it records
/// (it has subscribed) and it catches SIGINT and SIGTERM (see [`catches_sigint_sigterm`]).
/// At most 30 s, then the test fails.
pub fn start_logger(cfg: &IpcConfig, out: &Path) -> Logger {
    start_logger_with(cfg, out, &["--format", "mcap"])
}

/// [`start_logger`] with other `record` arguments than `--format mcap` (`args`: the
/// formats, at least).
pub fn start_logger_with(cfg: &IpcConfig, out: &Path, args: &[&str]) -> Logger {
    let stderr_path = PathBuf::from(format!("{}.stderr", out.display()));
    if let Some(parent) = stderr_path.parent() {
        std::fs::create_dir_all(parent).unwrap();
    }
    let stderr = std::fs::File::create(&stderr_path)
        .unwrap_or_else(|e| panic!("{}: {e}", stderr_path.display()));
    let mut child = Command::new(env!("CARGO_BIN_EXE_axode_logger"))
        .arg("record")
        .args(args)
        .args(["--flush-ms", "50"])
        .args(["--service", &cfg.service_name])
        .args(["--root", cfg.root_path.as_deref().unwrap()])
        .args(["--prefix", &cfg.prefix])
        .args([
            "--buffer",
            &match cfg.is_auto() {
                true => "auto".to_string(),
                false => cfg.subscriber_buffer.to_string(),
            },
        ])
        .args(["--history", &cfg.history.to_string()])
        .arg("--output-dir")
        .arg(out)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(stderr)
        .spawn()
        .unwrap();
    // The first line is printed once subscribed; read it on a thread so that a logger
    // that never gets there fails the test instead of hanging it. The thread then
    // collects stdout to its end (the logger's exit summary).
    let mut reader = BufReader::new(child.stdout.take().unwrap());
    let stdout = Arc::new(Mutex::new(String::new()));
    let collected = stdout.clone();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let mut line = String::new();
        let _ = reader.read_line(&mut line);
        collected.lock().unwrap().push_str(&line);
        let _ = tx.send(line);
        let mut chunk = [0u8; 4096];
        while let Ok(n) = reader.read(&mut chunk) {
            if n == 0 {
                break;
            }
            collected
                .lock()
                .unwrap()
                .push_str(&String::from_utf8_lossy(&chunk[..n]));
        }
    });
    let mut logger = Logger {
        child: Some(child),
        stdout,
        stderr_path,
    };
    let deadline = Instant::now() + Duration::from_secs(30);
    match rx.recv_timeout(Duration::from_secs(30)) {
        Ok(line) if line.contains("recording") => {}
        other => {
            logger.kill9();
            panic!("the logger did not start: {other:?}\n{}", logger.output());
        }
    }
    while !catches_sigint_sigterm(logger.id()) {
        if Instant::now() > deadline {
            logger.kill9();
            panic!(
                "the logger does not catch SIGINT/SIGTERM after 30 s\n{}",
                logger.output()
            );
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    logger
}

/// True when process `pid` has handlers for SIGINT and SIGTERM (`SigCgt` of
/// /proc/PID/status). The logger's come from iceoryx2, which installs them lazily on the
/// first termination check of the receive loop, i.e. after the "recording" line: a
/// SIGINT between the two kills the logger (exit by signal, files unfinished).
pub fn catches_sigint_sigterm(pid: u32) -> bool {
    let Ok(status) = std::fs::read_to_string(format!("/proc/{pid}/status")) else {
        return false;
    };
    let caught = status
        .lines()
        .find_map(|l| l.strip_prefix("SigCgt:"))
        .and_then(|m| u64::from_str_radix(m.trim(), 16).ok())
        .unwrap_or(0);
    let bit = |sig: u32| 1u64 << (sig - 1);
    caught & bit(2) != 0 && caught & bit(15) != 0
}

impl Logger {
    pub fn id(&self) -> u32 {
        self.child.as_ref().expect("the logger runs").id()
    }

    /// SIGKILL, then reaped.
    pub fn kill9(&mut self) {
        if let Some(mut c) = self.child.take() {
            c.kill().unwrap();
            c.wait().unwrap();
        }
    }

    /// Sends SIGINT and waits (at most 30 s, then SIGKILL) for the exit; `None` when it
    /// had to be killed. Then waits (at most 5 s) for stdout's end (the exit summary).
    pub fn interrupt(&mut self) -> Option<ExitStatus> {
        let mut c = self.child.take().expect("the logger runs");
        assert_eq!(
            unsafe { libc_kill(c.id() as i32, 2) },
            0,
            "SIGINT to the logger"
        );
        let deadline = Instant::now() + Duration::from_secs(30);
        let status = loop {
            if let Some(st) = c.try_wait().unwrap() {
                break Some(st);
            }
            if Instant::now() > deadline {
                let _ = c.kill();
                let _ = c.wait();
                break None;
            }
            std::thread::sleep(Duration::from_millis(10));
        };
        let t0 = Instant::now();
        while !self.stdout().contains("axode_logger: stopped")
            && t0.elapsed() < Duration::from_secs(5)
        {
            std::thread::sleep(Duration::from_millis(10));
        }
        status
    }

    /// Waits (at most `timeout`) for the logger to exit by itself; `None` when it still
    /// runs (it is then left running). Then waits (at most 5 s) for stdout's end.
    pub fn wait_exit(&mut self, timeout: Duration) -> Option<ExitStatus> {
        let deadline = Instant::now() + timeout;
        let status = loop {
            let c = self.child.as_mut().expect("the logger runs");
            if let Some(st) = c.try_wait().unwrap() {
                break st;
            }
            if Instant::now() > deadline {
                return None;
            }
            std::thread::sleep(Duration::from_millis(10));
        };
        self.child = None;
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_secs(5) && Arc::strong_count(&self.stdout) > 1 {
            std::thread::sleep(Duration::from_millis(10));
        }
        Some(status)
    }

    /// True while the logger process runs.
    pub fn running(&mut self) -> bool {
        self.child
            .as_mut()
            .is_some_and(|c| c.try_wait().unwrap().is_none())
    }

    /// Everything the logger wrote to stdout so far.
    pub fn stdout(&self) -> String {
        self.stdout.lock().unwrap().clone()
    }

    /// Everything the logger wrote to stderr so far.
    pub fn stderr(&self) -> String {
        std::fs::read_to_string(&self.stderr_path).unwrap_or_default()
    }

    /// Both, labelled, for an assertion message.
    pub fn output(&self) -> String {
        format!(
            "logger stdout:\n{}\nlogger stderr ({}):\n{}",
            self.stdout(),
            self.stderr_path.display(),
            self.stderr()
        )
    }
}

impl Drop for Logger {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

extern "C" {
    #[link_name = "kill"]
    fn libc_kill(pid: i32, sig: i32) -> i32;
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

/// Runs `axode_logger recover ARGS`, killed after 60 s.
pub fn recover(args: &[&std::ffi::OsStr]) -> std::process::Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_axode_logger"))
        .arg("recover")
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(60);
    while child.try_wait().unwrap().is_none() {
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("axode_logger recover did not finish in 60 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}
