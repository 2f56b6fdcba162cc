//! Helpers shared by the ROS 2 tests (`tests/ros_interop.rs`, `tests/ros_ipc.rs`,
//! `tests/ros_params.rs`): paths, the venv's Python, the axode_node child process, the
//! Python peer (`tests/python/axode_peer.py`) and the JSON it speaks.
#![allow(dead_code)]

use axode::math::{vec3, Vec3};
use serde_json::{json, Value};
use std::ffi::OsStr;
use std::io::{Read, Write};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The checkout.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `$AXODE_PYTHON`, else the venv `tests/run` creates (cyclonedds, rosbags, mcap).
pub fn python() -> PathBuf {
    if let Some(p) = std::env::var_os("AXODE_PYTHON") {
        return p.into();
    }
    let p = root().join(".venv/bin/python");
    assert!(
        p.exists(),
        "no Python with cyclonedds and rosbags: run tests/run (it creates .venv) or set AXODE_PYTHON"
    );
    p
}

/// A JointState step for the peer.
pub fn js(stamp: [u32; 2], names: &[&str], pos: &[f64], vel: &[f64]) -> Value {
    json!({"stamp": stamp, "name": names, "position": pos, "velocity": vel})
}

/// A geometry_msgs Vector3/Point as the peer prints it.
pub fn v3(v: &Value) -> Vec3 {
    vec3(
        v["x"].as_f64().unwrap(),
        v["y"].as_f64().unwrap(),
        v["z"].as_f64().unwrap(),
    )
}

/// Collects a pipe into a shared string on a thread.
pub fn collect(r: impl Read + Send + 'static) -> Arc<Mutex<String>> {
    collect_joinable(r).0
}

/// [`collect`], with the thread's handle: it ends at the pipe's end of file, so a caller
/// that waits for it after the writer exited has every byte.
pub fn collect_joinable(
    mut r: impl Read + Send + 'static,
) -> (Arc<Mutex<String>>, std::thread::JoinHandle<()>) {
    let buf = Arc::new(Mutex::new(String::new()));
    let b2 = buf.clone();
    let handle = std::thread::spawn(move || {
        let mut chunk = [0u8; 4096];
        while let Ok(n) = r.read(&mut chunk) {
            if n == 0 {
                break;
            }
            b2.lock()
                .unwrap()
                .push_str(&String::from_utf8_lossy(&chunk[..n]));
        }
    });
    (buf, handle)
}

/// Sends `sig` to `child` and waits (at most 10 s) for its exit, killing and reaping it
/// after that; true on exit status 0.
pub fn signal_and_wait(child: &mut Child, sig: &str) -> bool {
    let _ = Command::new("kill")
        .args([&format!("-{sig}"), &child.id().to_string()])
        .status();
    let t0 = Instant::now();
    loop {
        if let Some(st) = child.try_wait().unwrap() {
            return st.success();
        }
        if t0.elapsed() > Duration::from_secs(10) {
            let _ = child.kill();
            let _ = child.wait();
            return false;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A running axode_node (`--exit-after 90`, on loopback, in the checkout, stderr
/// collected); killed and reaped on drop if still running.
pub struct NodeProcess {
    child: Option<Child>,
    stderr: Arc<Mutex<String>>,
    reader: Option<std::thread::JoinHandle<()>>,
}

impl NodeProcess {
    /// `axode_node <options> --exit-after 90 --ros-args <ros_args>` on ROS_DOMAIN_ID
    /// `domain` with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (ROS_LOCALHOST_ONLY removed);
    /// `env` sets a variable to `Some(value)` or removes it with `None`.
    pub fn spawn<S: AsRef<OsStr>>(
        domain: u16,
        options: &[&str],
        ros_args: &[S],
        env: &[(&str, Option<&str>)],
    ) -> NodeProcess {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_axode_node"));
        for (key, value) in env {
            match value {
                Some(value) => cmd.env(key, value),
                None => cmd.env_remove(key),
            };
        }
        let mut child = cmd
            .args(options)
            .args(["--exit-after", "90", "--ros-args"])
            .args(ros_args)
            .env("ROS_DOMAIN_ID", domain.to_string())
            .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
            .env_remove("ROS_LOCALHOST_ONLY")
            .current_dir(root())
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("axode_node starts");
        let (stderr, reader) = collect_joinable(child.stderr.take().unwrap());
        NodeProcess {
            child: Some(child),
            stderr,
            reader: Some(reader),
        }
    }

    pub fn pid(&self) -> u32 {
        self.child.as_ref().unwrap().id()
    }

    /// Everything the node wrote to stderr so far.
    pub fn stderr(&self) -> String {
        self.stderr.lock().unwrap().clone()
    }

    /// Sends `sig` and waits (bounded) for the exit; returns the exit status success.
    /// Then waits (at most 5 s) until stderr has been read to its end, so that the last
    /// lines (the exit summary) are in [`NodeProcess::stderr`].
    pub fn stop(&mut self, sig: &str) -> bool {
        let ok = signal_and_wait(&mut self.child.take().unwrap(), sig);
        if let Some(reader) = self.reader.take() {
            let t0 = Instant::now();
            while !reader.is_finished() && t0.elapsed() < Duration::from_secs(5) {
                std::thread::sleep(Duration::from_millis(10));
            }
        }
        ok
    }
}

impl Drop for NodeProcess {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// `tests/python/<script> <args>` on ROS_DOMAIN_ID `domain`, its stdin and stdout piped.
pub fn python_script(script: &str, args: &[&str], domain: u16) -> Child {
    Command::new(python())
        .arg(root().join("tests/python").join(script))
        .args(args)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("python starts")
}

/// Runs the peer (`axode_peer.py script`) with `spec`, bounded by `timeout`; returns its
/// JSON report.
pub fn peer(domain: u16, spec: &Value, timeout: Duration) -> Value {
    let mut child = python_script("axode_peer.py", &["script"], domain);
    child
        .stdin
        .take()
        .unwrap()
        .write_all(spec.to_string().as_bytes())
        .unwrap();
    let mut out = child.stdout.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        out.read_to_string(&mut s).unwrap();
        s
    });
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > timeout {
            let _ = child.kill();
            let _ = child.wait();
            panic!("the peer did not finish within {timeout:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let s = reader.join().unwrap();
    serde_json::from_str(s.trim()).unwrap_or_else(|e| panic!("peer output {s:?}: {e}"))
}
