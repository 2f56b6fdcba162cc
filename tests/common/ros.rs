//! Helpers shared by the ROS 2 tests (`tests/ros_interop.rs`, `tests/ros_ipc.rs`):
//! paths, the venv's Python, and the JSON the Python peer (`tests/python/axode_peer.py`)
//! speaks.
#![allow(dead_code)]

use axode::math::{vec3, Vec3};
use serde_json::{json, Value};
use std::path::PathBuf;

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
