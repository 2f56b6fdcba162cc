//! The node's clock: ROS time as rclcpp's `TimeSource` keeps it (the ROS 2 design article
//! "Clock and Time"). With `use_sim_time` false it is the system clock; with true it is
//! the newest `rosgraph_msgs/msg/Clock` received on `/clock`, and zero until the first one
//! arrives (as `rclcpp::Node::now()`).
//!
//! It stamps what the node itself originates: the demo's joint states, the parameter
//! events and the DELETEALL markers of a model or selection change. The computed outputs
//! (markers, axes, twists, frames) carry the stamp of the JointState they answer, so they
//! follow a simulation or a played-back bag with either setting.

use axode_msg::rosgraph::Clock;
use axode_msg::std::Time;
use ros2_client::Subscription;
use std::cell::Cell;

/// `/clock` samples taken per reading of the clock at most (the reader keeps the last
/// one only, so one take normally drains it).
const TAKES_PER_READ: usize = 64;

/// The system clock, or the simulated one of `/clock`.
pub struct NodeClock {
    /// The `/clock` reader while `use_sim_time` is on.
    sim: Option<Subscription<Clock>>,
    /// The newest `/clock` time received (kept when `use_sim_time` is switched off and
    /// on again, as rclcpp keeps its last message).
    latest: Cell<Time>,
}

impl std::fmt::Debug for NodeClock {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NodeClock")
            .field("simulated", &self.is_simulated())
            .field("latest", &self.latest.get())
            .finish()
    }
}

impl NodeClock {
    /// The system clock.
    pub fn system() -> NodeClock {
        NodeClock {
            sim: None,
            latest: Cell::new(Time::default()),
        }
    }

    /// True while the time comes from `/clock`.
    pub fn is_simulated(&self) -> bool {
        self.sim.is_some()
    }

    /// Switches to the simulated clock read from `sub` (`Some`), or back to the system
    /// clock (`None`).
    pub fn set_source(&mut self, sub: Option<Subscription<Clock>>) {
        self.sim = sub;
    }

    /// ROS time now: the system clock, or the newest `/clock` time (zero before the
    /// first).
    pub fn now(&self) -> Time {
        let Some(sub) = &self.sim else {
            return Time::now();
        };
        for _ in 0..TAKES_PER_READ {
            match sub.take() {
                Ok(Some((c, _))) => self.latest.set(c.clock),
                Ok(None) => break,
                Err(e) => {
                    crate::node_warn!("undecodable /clock sample: {e:?}");
                    break;
                }
            }
        }
        self.latest.get()
    }
}
