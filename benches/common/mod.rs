//! What the node benchmarks (node_update, node_update_cold) drive: the mechanisms, their
//! engines, and the input — the crank oscillating within ±range by 0.01 rad steps, so
//! that every update is a small step on one branch, as a JointState stream gives.

use axode::msg::sensor::JointState;
use axode::msg::std::{Header, Time};
use axode::node::engine::Analyzer;
use axode::node::params::NodeParams;
use std::path::PathBuf;

/// (URDF file in urdf/, the driven joint, the half-range of its oscillation).
pub const MECHANISMS: [(&str, &str, f64); 2] = [
    ("fourbar.urdf", "crank_joint", 0.5),
    ("planar_single_flyer.urdf", "J12", 0.05),
];

/// The path of a URDF of the repository.
pub fn urdf(file: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("urdf")
        .join(file)
}

/// The node's engine for a URDF of the repository, with the node's parameters `p`.
pub fn engine(file: &str, p: &NodeParams) -> Analyzer {
    let model = axode::urdf::load_file(&urdf(file)).unwrap();
    Analyzer::new(model, &p.base_frame, &p.pairs).unwrap()
}

/// The oscillating input of one joint.
pub struct Input {
    js: JointState,
    angle: f64,
    dir: f64,
    range: f64,
}

impl Input {
    pub fn new(joint: &str, range: f64) -> Self {
        Input {
            js: JointState {
                header: Header {
                    stamp: Time { sec: 1, nanosec: 0 },
                    frame_id: String::new(),
                },
                name: vec![joint.to_string()],
                position: vec![0.0],
                ..Default::default()
            },
            angle: 0.0,
            dir: 1.0,
            range,
        }
    }

    /// The next JointState: one step further, the stamp one nanosecond later.
    pub fn next(&mut self) -> &JointState {
        if self.angle.abs() > self.range {
            self.dir = -self.dir;
        }
        self.angle += 0.01 * self.dir;
        self.js.position[0] = self.angle;
        let st = &mut self.js.header.stamp;
        st.nanosec = (st.nanosec + 1) % 1_000_000_000;
        &self.js
    }

    /// The last JointState.
    pub fn last(&self) -> &JointState {
        &self.js
    }
}
