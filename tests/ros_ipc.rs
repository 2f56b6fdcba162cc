//! The hook between axode_node and the frame fan-out: the node publishes one AxisFrame per
//! update on iceoryx2, a logger (the standalone `axode_logger`, or the node's built-in
//! thread) records them as a rosbag2 bag, and the bag, read back by Python `rosbags`
//! (tests/python/bag_dump.py), holds exactly the frames the node published, with the
//! values the foreign DDS peer (tests/python/axode_peer.py on Cyclone DDS) received on
//! `~/axes`. A logger that is killed -9 or fails never stops the node.
//!
//! Same conventions as tests/ros_interop.rs (whose helpers are repeated here): loopback
//! only, one ROS_DOMAIN_ID per test (181..), every process bounded in time, and per test a
//! private iceoryx2 root path, prefix and service name. The Python interpreter is
//! `$AXODE_PYTHON`, else `.venv/bin/python`.
#![cfg(all(feature = "ros", feature = "ipc"))]

#[path = "common/logger.rs"]
mod logger_common;
#[path = "common/ros.rs"]
mod ros_common;
use axode::isa::line_distance;
use logger_common::{catches_sigint_sigterm, linear_read, mcap_files};
use ros_common::{collect, js, peer, python, root, signal_and_wait, v3, NodeProcess};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// A private iceoryx2 root path, prefix and service name, and a scratch directory.
struct Ipc {
    dir: PathBuf,
    root: String,
    prefix: String,
    service: String,
}

impl Ipc {
    fn new(tag: &str) -> Ipc {
        let pid = std::process::id();
        let dir = std::env::temp_dir().join(format!("axode_ros_ipc_{tag}_{pid}"));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Ipc {
            root: dir.join("iox").display().to_string(),
            prefix: format!("ri{tag}{pid}_"),
            service: format!("axode/test/ros_ipc/{tag}/{pid}"),
            dir,
        }
    }

    /// The node's parameters for this service, with config/logger.yaml (as the logger).
    fn node_params(&self) -> Vec<String> {
        vec![
            "-p".into(),
            "logger_config:=config/logger.yaml".into(),
            "-p".into(),
            format!("ipc.root_path:={}", self.root),
            "-p".into(),
            format!("ipc.prefix:={}", self.prefix),
            "-p".into(),
            format!("ipc.service_name:={}", self.service),
        ]
    }
}

impl Drop for Ipc {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}

/// The node as these tests run it (`AXODE_STATUS=1`): `Node::start` and the readers
/// of its frame counts.
type Node = NodeProcess;

trait IpcNode {
    fn start(domain: u16, ros_args: &[String]) -> Node;
    fn start_with(domain: u16, options: &[&str], ros_args: &[String]) -> Node;
    fn status_frames(&self) -> u64;
    fn wait_frames(&self, n: u64);
    fn frame_totals(&self) -> [u64; 4];
}

impl IpcNode for NodeProcess {
    fn start(domain: u16, ros_args: &[String]) -> Node {
        Node::start_with(domain, &[], ros_args)
    }

    /// With own options (e.g. `--demo`) before `--ros-args`.
    fn start_with(domain: u16, options: &[&str], ros_args: &[String]) -> Node {
        NodeProcess::spawn(domain, options, ros_args, &[("AXODE_STATUS", Some("1"))])
    }

    /// The frame count of the newest status line (`frames N published`), 0 before any.
    fn status_frames(&self) -> u64 {
        self.stderr()
            .lines()
            .rev()
            .find_map(|l| l.split_once(", frames ")?.1.split_once(' ')?.0.parse().ok())
            .unwrap_or(0)
    }

    /// Waits (bounded) until the status line shows at least `n` frames.
    fn wait_frames(&self, n: u64) {
        let t0 = Instant::now();
        while self.status_frames() < n {
            assert!(
                t0.elapsed() < Duration::from_secs(40),
                "no {n} frames published:\n{}",
                self.stderr()
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// `frames: P published, D delivered, U undelivered, F failed` of the exit summary.
    fn frame_totals(&self) -> [u64; 4] {
        let err = self.stderr();
        let line = err
            .lines()
            .find(|l| l.contains("frames: ") && l.contains(" published, "))
            .unwrap_or_else(|| panic!("no frame summary in the node's stderr:\n{err}"));
        let nums: Vec<u64> = line
            .split_once("frames: ")
            .unwrap()
            .1
            .split(|c: char| !c.is_ascii_digit())
            .filter(|s| !s.is_empty())
            .take(4)
            .map(|s| s.parse().unwrap())
            .collect();
        [nums[0], nums[1], nums[2], nums[3]]
    }
}

/// A standalone `axode_logger record` writing a rosbag2 bag to `out`.
struct Logger {
    child: Child,
    stdout: Arc<Mutex<String>>,
    stderr: Arc<Mutex<String>>,
}

impl Logger {
    fn start(ipc: &Ipc, out: &Path) -> Logger {
        let mut child = Command::new(env!("CARGO_BIN_EXE_axode_logger"))
            .args(["record", "--config", "config/logger.yaml"])
            .args(["--root", &ipc.root, "--prefix", &ipc.prefix])
            .args(["--service", &ipc.service])
            .args(["--format", "rosbag2", "--flush-ms", "50"])
            .arg("--output-dir")
            .arg(out)
            .current_dir(root())
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("axode_logger starts");
        let stderr = collect(child.stderr.take().unwrap());
        // "recording ..." once subscribed: no frame published after it is missed.
        let mut out = BufReader::new(child.stdout.take().unwrap());
        let (tx, rx) = std::sync::mpsc::channel();
        let stdout = Arc::new(Mutex::new(String::new()));
        let s2 = stdout.clone();
        std::thread::spawn(move || {
            let mut line = String::new();
            let _ = out.read_line(&mut line);
            let _ = tx.send(line.clone());
            s2.lock().unwrap().push_str(&line);
            let mut rest = String::new();
            let _ = out.read_to_string(&mut rest);
            s2.lock().unwrap().push_str(&rest);
        });
        let line = rx.recv_timeout(Duration::from_secs(20)).unwrap_or_default();
        assert!(
            line.contains("recording"),
            "logger did not start: {line:?}\n{}",
            stderr.lock().unwrap()
        );
        // Ready once it catches SIGINT too: iceoryx2 installs the handler on the receive
        // loop's first termination check, after the "recording" line.
        let t0 = Instant::now();
        while !catches_sigint_sigterm(child.id()) {
            assert!(
                t0.elapsed() < Duration::from_secs(20),
                "logger does not catch SIGINT\n{}",
                stderr.lock().unwrap()
            );
            std::thread::sleep(Duration::from_millis(5));
        }
        Logger {
            child,
            stdout,
            stderr,
        }
    }

    /// Waits (at most 30 s) until the bag under `out` (flushed every 50 ms) shows frame
    /// `last`: recorded before a stop, which drains the queue but for a bounded time.
    fn wait_recorded(&self, out: &Path, last: u64) {
        let t0 = Instant::now();
        while recorded(out).last().map(|&s| s as u64) != Some(last) {
            assert!(
                t0.elapsed() < Duration::from_secs(30),
                "frame {last} not recorded in {}\n{}",
                out.display(),
                self.stderr.lock().unwrap()
            );
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// SIGINT: the logger drains its queue and finishes the bag; returns its stdout.
    fn stop(mut self) -> String {
        let ok = signal_and_wait(&mut self.child, "INT");
        // The exit summary, read by the stdout thread.
        let t0 = Instant::now();
        while !self
            .stdout
            .lock()
            .unwrap()
            .contains("axode_logger: stopped")
            && t0.elapsed() < Duration::from_secs(5)
        {
            std::thread::sleep(Duration::from_millis(10));
        }
        let out = self.stdout.lock().unwrap().clone();
        assert!(ok, "logger exit\n{out}\n{}", self.stderr.lock().unwrap());
        out
    }

    fn kill9(mut self) {
        self.child.kill().unwrap();
        self.child.wait().unwrap();
    }
}

/// The `/axode/axes` sequence numbers flushed so far to the bag(s) under `out`.
fn recorded(out: &Path) -> Vec<u32> {
    let Ok(entries) = std::fs::read_dir(out) else {
        return Vec::new();
    };
    let mut seqs = Vec::new();
    for bag in entries.map(|e| e.unwrap().path()).filter(|p| p.is_dir()) {
        for f in mcap_files(&bag) {
            seqs.extend(linear_read(&std::fs::read(f).unwrap()).1);
        }
    }
    seqs
}

/// The bag read back by rosbags (tests/python/bag_dump.py).
fn bag_dump(bag: &Path) -> Value {
    let out = Command::new(python())
        .arg(root().join("tests/python/bag_dump.py"))
        .arg(bag)
        .output()
        .expect("python starts");
    assert!(
        out.status.success(),
        "bag_dump {}: {}",
        bag.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// The one rosbag2 directory under `out`.
fn the_bag(out: &Path) -> PathBuf {
    let dirs: Vec<PathBuf> = std::fs::read_dir(out)
        .unwrap_or_else(|e| panic!("{}: {e}", out.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir())
        .collect();
    assert_eq!(dirs.len(), 1, "{dirs:?}");
    dirs[0].clone()
}

/// The peer's steps: a first state until the node answers (discovery), then `count`
/// states at `rate` Hz stamped (2, i), then the last one's answer awaited.
fn stream_spec(count: u32, rate: f64) -> Value {
    json!({"record_all": ["axes"], "steps": [
        {"publish": js([1, 0], &["crank_joint"], &[0.2], &[1.0]), "until_reply": true},
        {"stream": {"count": count, "rate": rate, "name": ["crank_joint"],
                    "start": 0.3, "step": 0.01, "sec": 2, "velocity": 1.5}},
        {"expect": [2, count - 1], "timeout": 20},
        {"wait_silence": 0.5},
    ]})
}

fn assert_ok(report: &Value, node: &Node) {
    assert!(
        report["ok"].as_bool().unwrap(),
        "peer: {}\nnode stderr:\n{}",
        report["errors"],
        node.stderr()
    );
}

fn stamp_of(header: &Value) -> [u64; 2] {
    [
        header["stamp"]["sec"].as_u64().unwrap(),
        header["stamp"]["nanosec"].as_u64().unwrap(),
    ]
}

/// The node's `~/axes` as the peer received them, by stamp.
fn dds_axes(report: &Value) -> BTreeMap<[u64; 2], Value> {
    report["all"]["axes"]
        .as_array()
        .expect("the peer recorded every axis array")
        .iter()
        .map(|e| {
            let s = &e["stamp"];
            (
                [s[0].as_u64().unwrap(), s[1].as_u64().unwrap()],
                e["msg"].clone(),
            )
        })
        .collect()
}

/// One bag axis array against the DDS one of the same stamp: every pair the node
/// published over DDS is in the frame with the same axis, pitch, rate, motion and class.
fn same_axes(bag: &Value, dds: &Value) {
    assert_eq!(bag["header"]["frame_id"], dds["header"]["frame_id"]);
    assert_eq!(bag["mechanism"], dds["mechanism"]);
    assert_eq!(bag["mobility"], dds["mobility"]);
    assert_eq!(bag["unit_rate"], dds["unit_rate"]);
    let list = bag["axes"].as_array().unwrap();
    let dlist = dds["axes"].as_array().unwrap();
    assert!(!dlist.is_empty());
    for d in dlist {
        let (a, b) = (d["a"].as_str().unwrap(), d["b"].as_str().unwrap());
        let m = list
            .iter()
            .find(|m| (m["a"] == a && m["b"] == b) || (m["a"] == b && m["b"] == a))
            .unwrap_or_else(|| panic!("pair {a}/{b} not in the bag"));
        let ctx = format!("{a}/{b} at {:?}", stamp_of(&bag["header"]));
        assert_eq!(m["motion"], d["motion"], "{ctx}");
        assert_eq!(m["axis_class"], d["axis_class"], "{ctx}: class");
        assert_eq!(m["has_axis"], d["has_axis"], "{ctx}");
        let (r1, r2) = (m["rate"].as_f64().unwrap(), d["rate"].as_f64().unwrap());
        assert!((r1 - r2).abs() <= 1e-9 * (1.0 + r2.abs()), "{ctx}: rate");
        if !d["has_axis"].as_bool().unwrap() {
            continue;
        }
        let (dm, dd) = (v3(&m["direction"]), v3(&d["direction"]));
        assert!(dm.cross(&dd).norm() < 1e-9, "{ctx}: direction");
        if d["motion"] != 1 {
            let dist = line_distance(v3(&m["point"]), dm, v3(&d["point"]), dd);
            assert!(dist < 1e-9, "{ctx}: axes {dist} apart");
            let (p1, p2) = (m["pitch"].as_f64().unwrap(), d["pitch"].as_f64().unwrap());
            assert!((p1 - p2).abs() < 1e-9, "{ctx}: pitch");
        }
    }
}

/// The bag holds frames 0..published, each with the values the peer received for its
/// stamp, and every stamp the peer received is in the bag.
fn check_bag_against_dds(dump: &Value, dds: &BTreeMap<[u64; 2], Value>, published: u64) {
    let seqs: Vec<u64> = dump["sequences"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_u64().unwrap())
        .collect();
    assert_eq!(seqs, (0..published).collect::<Vec<_>>(), "frame sequences");
    let axes = dump["axes"].as_array().unwrap();
    assert_eq!(axes.len() as u64, published, "axis arrays in the bag");
    assert_eq!(dump["counts"]["/axode/axes"].as_u64().unwrap(), published);
    let mut bag_stamps = std::collections::BTreeSet::new();
    for a in axes {
        let st = stamp_of(&a["header"]);
        bag_stamps.insert(st);
        let d = dds
            .get(&st)
            .unwrap_or_else(|| panic!("frame stamped {st:?} was never received over DDS"));
        same_axes(a, d);
    }
    let dds_stamps: std::collections::BTreeSet<[u64; 2]> = dds.keys().copied().collect();
    assert_eq!(
        bag_stamps, dds_stamps,
        "the same updates on DDS and in the bag"
    );
}

const T: Duration = Duration::from_secs(90);

#[test]
fn standalone_logger_bag_holds_exactly_the_frames_the_node_published() {
    let domain = 181;
    let ipc = Ipc::new("bag");
    let out = ipc.dir.join("out");
    let logger = Logger::start(&ipc, &out);
    let mut args = vec!["-p".into(), "urdf_path:=urdf/fourbar.urdf".into()];
    args.extend(["-p".into(), "max_rate:=0".into()]);
    args.extend(ipc.node_params());
    let mut node = Node::start(domain, &args);
    let n = 60;
    let r = peer(domain, &stream_spec(n, 20.0), T);
    assert_ok(&r, &node);
    let dds = dds_axes(&r);
    for i in 0..n as u64 {
        assert!(dds.contains_key(&[2, i]), "update (2, {i}) not answered");
    }
    // The node first: its exit summary counts the frames it published; the logger then
    // shows the last of them before its SIGINT.
    assert!(node.stop("TERM"), "clean exit\n{}", node.stderr());
    let [published, delivered, undelivered, failed] = node.frame_totals();
    logger.wait_recorded(&out, published - 1);
    let summary = logger.stop();
    assert!(published > n as u64, "{published} frames for {n} updates");
    assert_eq!((delivered, undelivered, failed), (published, 0, 0));
    assert!(
        summary.contains(&format!(": {published} frames,")) && summary.contains(" 0 missing"),
        "{summary}"
    );
    let dump = bag_dump(&the_bag(&out));
    eprintln!(
        "node: {published} frames published for {n} + discovery updates; bag: {} axis arrays",
        dump["axes"].as_array().unwrap().len()
    );
    assert_eq!(
        dump["topics"]["/axode/axes"], "axode_msgs/msg/ScrewAxisArray",
        "{}",
        dump["topics"]
    );
    check_bag_against_dds(&dump, &dds, published);
    // The status line counts the frames too.
    assert!(
        node.stderr().contains(" undelivered, 1 subscriber(s)"),
        "{}",
        node.stderr()
    );
}

#[test]
fn logger_killed_9_and_restarted_while_the_node_keeps_publishing() {
    let domain = 182;
    let ipc = Ipc::new("kill");
    let (out1, out2) = (ipc.dir.join("out1"), ipc.dir.join("out2"));
    let first = Logger::start(&ipc, &out1);
    let mut args = vec!["-p".into(), "urdf_path:=urdf/fourbar.urdf".into()];
    args.extend(["-p".into(), "max_rate:=0".into()]);
    args.extend(ipc.node_params());
    let mut node = Node::start(domain, &args);
    // 8 s of updates at 20 Hz; the logger is killed after ~3 s and restarted 1.5 s later.
    let n = 160;
    let spec = stream_spec(n, 20.0);
    let handle = std::thread::spawn(move || peer(domain, &spec, T));
    node.wait_frames(20);
    std::thread::sleep(Duration::from_secs(1));
    first.kill9();
    std::thread::sleep(Duration::from_millis(1500));
    let second = Logger::start(&ipc, &out2);
    let r = handle.join().unwrap();
    // The node answered every update over DDS, before, during and after the kill.
    assert_ok(&r, &node);
    let dds = dds_axes(&r);
    let missing: Vec<u64> = (0..n as u64)
        .filter(|i| !dds.contains_key(&[2, *i]))
        .collect();
    assert!(missing.is_empty(), "updates not answered: {missing:?}");
    // The node first (its exit summary counts the frames), then the logger once it shows
    // the last of them.
    assert!(node.stop("TERM"), "clean exit\n{}", node.stderr());
    let [published, _, undelivered, failed] = node.frame_totals();
    second.wait_recorded(&out2, published - 1);
    let summary = second.stop();
    assert_eq!((undelivered, failed), (0, 0), "{}", node.stderr());
    assert!(summary.contains(" 0 missing"), "{summary}");
    // The restarted logger received the frames after its start, and (ipc.history 256 of
    // config/logger.yaml) the ones it missed: the bag is complete.
    let dump = bag_dump(&the_bag(&out2));
    eprintln!(
        "node: {published} frames; restarted logger: {} frames from sequence {}; {summary}",
        dump["sequences"].as_array().unwrap().len(),
        dump["sequences"][0]
    );
    assert!(published <= 256, "{published} frames exceed the history");
    check_bag_against_dds(&dump, &dds, published);
    // The killed logger left its (unfinished) bag behind.
    let killed = the_bag(&out1);
    assert!(std::fs::read_dir(killed).unwrap().count() > 0);
}

#[test]
fn built_in_logger_records_in_process() {
    let domain = 183;
    let ipc = Ipc::new("builtin");
    let out = ipc.dir.join("out");
    let mut args = vec!["-p".into(), "urdf_path:=urdf/slider_crank.urdf".into()];
    args.extend(["-p".into(), "max_rate:=0".into()]);
    args.extend(["-p".into(), "base_frame:=crank".into()]);
    args.extend(ipc.node_params());
    args.extend(["-p".into(), "logger.enabled:=true".into()]);
    args.extend(["-p".into(), format!("logger.output_dir:={}", out.display())]);
    args.extend(["-p".into(), "logger.formats:=[rosbag2]".into()]);
    let mut node = Node::start(domain, &args);
    let n = 40;
    let r = peer(domain, &stream_spec(n, 20.0), T);
    assert_ok(&r, &node);
    // SIGTERM: the node stops the logger thread (it drains and finishes the bag).
    assert!(node.stop("TERM"), "clean exit\n{}", node.stderr());
    let err = node.stderr();
    let [published, delivered, undelivered, failed] = node.frame_totals();
    assert_eq!((delivered, undelivered, failed), (published, 0, 0), "{err}");
    assert!(
        err.contains(&format!("built-in logger: {published} frames, 0 missing")),
        "{err}"
    );
    // Every JointState the node ingested reached the logger (issue 17): the node's count
    // of inputs sent is the logger's of inputs written, at least the peer's n + 1.
    let sent: u64 = err
        .lines()
        .find_map(|l| {
            l.split_once("inputs to the logger: ")?
                .1
                .split_once(' ')?
                .0
                .parse()
                .ok()
        })
        .unwrap_or_else(|| panic!("no input count:\n{err}"));
    assert!(
        err.contains("inputs to the logger: ") && err.contains(" sent, 0 undelivered, 0 failed"),
        "{err}"
    );
    assert!(
        sent > n as u64,
        "{sent} inputs for {n} + discovery JointStates"
    );
    assert!(
        err.contains(&format!("; {sent} inputs, 0 missing; 1 model(s)")),
        "{err}"
    );
    let dump = bag_dump(&the_bag(&out));
    // Expressed in base_frame (`crank`, not the URDF root) like ~/axes.
    assert_eq!(dump["axes"][0]["header"]["frame_id"], "crank");
    check_bag_against_dds(&dump, &dds_axes(&r), published);
}

#[test]
fn built_in_logger_failure_does_not_stop_the_node() {
    let domain = 184;
    let ipc = Ipc::new("fail");
    let out = ipc.dir.join("out");
    // A file rotation every second; the output directory is removed while recording, so
    // the next rotation fails and the logger thread ends with an error.
    let cfg = ipc.dir.join("logger.yaml");
    std::fs::write(
        &cfg,
        format!(
            "ipc:\n  service_name: {}\n  root_path: {}\n  prefix: {}\nlogger:\n  output_dir: {}\n  formats: [rosbag2]\n  flush_interval_ms: 50\n  rotation:\n    max_bytes: 0\n    max_seconds: 1\n",
            ipc.service,
            ipc.root,
            ipc.prefix,
            out.display()
        ),
    )
    .unwrap();
    let args: Vec<String> = [
        "-p",
        "urdf_path:=urdf/fourbar.urdf",
        "-p",
        "max_rate:=0",
        "-p",
        &format!("logger_config:={}", cfg.display()),
        "-p",
        "logger.enabled:=true",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let mut node = Node::start(domain, &args);
    let n = 100;
    let spec = stream_spec(n, 20.0);
    let handle = std::thread::spawn(move || peer(domain, &spec, T));
    node.wait_frames(20);
    std::fs::remove_dir_all(&out).unwrap();
    let t1 = Instant::now();
    while !node.stderr().contains("built-in logger stopped") && t1.elapsed() < T {
        std::thread::sleep(Duration::from_millis(50));
    }
    let stopped_at = node
        .stderr()
        .lines()
        .filter(|l| l.contains("frames ") && l.contains(" published"))
        .count();
    let r = handle.join().unwrap();
    assert_ok(&r, &node);
    let err = node.stderr();
    assert!(
        err.contains("the built-in logger stopped:") && err.contains("keeps publishing"),
        "{err}"
    );
    let dds = dds_axes(&r);
    let missing: Vec<u64> = (0..n as u64)
        .filter(|i| !dds.contains_key(&[2, *i]))
        .collect();
    assert!(missing.is_empty(), "updates not answered: {missing:?}");
    eprintln!(
        "{}",
        err.lines()
            .find(|l| l.contains("built-in logger stopped"))
            .unwrap()
    );
    assert!(node.stop("TERM"), "clean exit\n{err}");
    // Frames went on after the logger died (status lines after it counted more).
    let [published, _, undelivered, failed] = node.frame_totals();
    assert!(published > n as u64, "{published}");
    assert_eq!((undelivered, failed), (0, 0));
    let later = node
        .stderr()
        .lines()
        .filter(|l| l.contains("frames ") && l.contains(" published"))
        .count();
    assert!(later > stopped_at, "status lines after the logger stopped");
}

/// Without a logger_config file or a service name, each node's frame service is named
/// after the node: two nodes on one machine (same iceoryx2 root and prefix) do not meet.
/// Each runs its demo and its built-in logger, which records exactly its own node's
/// frames (a shared service would mix both streams: more frames than published, gaps).
#[test]
fn two_nodes_on_one_machine_get_their_own_frame_services() {
    let domain = 185;
    let ipc = Ipc::new("two");
    let start = |ns: &str| {
        let out = ipc.dir.join(ns);
        let args: Vec<String> = [
            "-r".to_string(),
            format!("__ns:=/{ns}"),
            "-p".into(),
            format!("ipc.root_path:={}", ipc.root),
            "-p".into(),
            format!("ipc.prefix:={}", ipc.prefix),
            "-p".into(),
            "logger.enabled:=true".into(),
            "-p".into(),
            format!("logger.output_dir:={}", out.display()),
            "-p".into(),
            "logger.formats:=[csv]".into(),
        ]
        .into();
        Node::start_with(domain, &["--demo"], &args)
    };
    let mut a = start("ipc_a");
    let mut b = start("ipc_b");
    std::thread::sleep(Duration::from_secs(3));
    assert!(a.stop("TERM"), "{}", a.stderr());
    assert!(b.stop("TERM"), "{}", b.stderr());
    for (node, service) in [(&a, "ipc_a/axode/frames"), (&b, "ipc_b/axode/frames")] {
        let err = node.stderr();
        let [published, delivered, undelivered, failed] = node.frame_totals();
        assert!(published > 20, "{err}");
        assert_eq!((delivered, undelivered, failed), (published, 0, 0), "{err}");
        assert!(
            err.contains(&format!("built-in logger: {published} frames, 0 missing")),
            "{err}"
        );
        assert!(
            err.contains(&format!(
                "publishing frames on iceoryx2 service `{service}`"
            )),
            "{err}"
        );
    }
}

/// The demo shows the axes themselves, not only rates: with stderr not a terminal, one
/// compact line of every selected pair's axis follows each status line.
#[test]
fn demo_status_lists_the_axes() {
    let mut node = NodeProcess::spawn(198, &["--demo"], &["-p", "ipc.enabled:=false"], &[]);
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    let line = loop {
        let err = node.stderr();
        if let Some(l) = err.lines().find(|l| l.starts_with("axode: axes: ")) {
            break l.to_string();
        }
        assert!(std::time::Instant::now() < deadline, "no axes line:\n{err}");
        std::thread::sleep(std::time::Duration::from_millis(50));
    };
    assert!(node.stop("INT"));
    // The built-in crank-rocker, every pair of its four links (pairs: all).
    let pairs: Vec<&str> = line["axode: axes: ".len()..].split(" | ").collect();
    assert_eq!(pairs.len(), 6, "{line}");
    assert!(pairs[0].starts_with("ground/crank screw point"), "{line}");
    for p in &pairs {
        assert!(!p.contains("NaN") && !p.contains("inf"), "{line}");
    }
    // The crank turns about its joint (at the origin of the ground frame).
    let nums: Vec<f64> = pairs[0]
        .split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-'))
        .filter_map(|t| t.parse().ok())
        .collect();
    assert!(nums[..3].iter().all(|x| x.abs() < 1e-3), "{line}");
}
