//! `axode_node --demo`: the node also publishes `/joint_states`, driving one joint of the
//! built-in mechanism (or of the loaded URDF) at a constant speed, and prints a live
//! status line on stderr.

use super::engine::Analyzer;
use super::params::NodeParams;
use axode_msg::sensor::JointState;
use axode_msg::std::{Header, Time};
use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

/// The built-in mechanism: the crank-rocker four-bar of urdf/fourbar.urdf.
pub const BUILTIN_URDF: &str = include_str!("../../../urdf/fourbar.urdf");

/// Errors choosing the demo's joint.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DemoError {
    /// `demo.joint` is empty and the model has no actuated joint.
    #[error("the model has no joint to drive")]
    NoJoint,
    /// `demo.joint` names no joint of the model.
    #[error("demo.joint `{joint}` is not a joint")]
    NotAJoint {
        /// The value of `demo.joint`.
        joint: String,
    },
}

/// The demo's joint-state generator.
#[derive(Debug)]
pub struct Demo {
    joint: String,
    speed: f64,
    period: Duration,
    start: Instant,
    /// When the next message is due.
    pub next: Instant,
}

impl Demo {
    /// Drives `demo.joint` (or the first actuated joint) at `demo.speed`, `demo.rate` Hz.
    pub fn new(e: &Analyzer, p: &NodeParams) -> Result<Demo, DemoError> {
        let joint = if p.demo_joint.is_empty() {
            e.actuated_joints()
                .into_iter()
                .next()
                .ok_or(DemoError::NoJoint)?
        } else {
            if e.model().joint_id(&p.demo_joint).is_none() {
                return Err(DemoError::NotAJoint {
                    joint: p.demo_joint.clone(),
                });
            }
            p.demo_joint.clone()
        };
        crate::node_info!(
            "demo: driving `{joint}` at {} per second, {} Hz",
            p.demo_speed,
            p.demo_rate
        );
        let now = Instant::now();
        Ok(Demo {
            joint,
            speed: p.demo_speed,
            period: Duration::from_secs_f64(1.0 / p.demo_rate),
            start: now,
            next: now,
        })
    }

    /// The next JointState, stamped `stamp` (the node's ROS time now). The motion
    /// follows the system clock (the demo's own steady time) either way.
    pub fn tick(&mut self, stamp: Time) -> JointState {
        let now = Instant::now();
        self.next += self.period;
        if self.next < now {
            self.next = now + self.period;
        }
        let t = now.duration_since(self.start).as_secs_f64();
        JointState {
            header: Header {
                stamp,
                frame_id: String::new(),
            },
            name: vec![self.joint.clone()],
            position: vec![self.speed * t],
            velocity: vec![self.speed],
            effort: vec![],
        }
    }
}

/// Prints the status line: in place on a terminal, one line per call otherwise.
pub fn status(line: &str) {
    let mut err = std::io::stderr();
    if err.is_terminal() {
        let _ = write!(err, "\r\x1b[2Kaxode: {line}");
        let _ = err.flush();
    } else {
        let _ = writeln!(err, "axode: {line}");
    }
}
