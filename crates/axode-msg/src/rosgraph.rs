//! `rosgraph_msgs`: the simulated clock.

use super::ros_message;
use super::std::{def_time, Time};
use serde::{Deserialize, Serialize};

macro_rules! def_clock {
    () => {
        "# The time of a simulation (or of a played-back bag), published on /clock; nodes\n# with use_sim_time take it as their ROS time.\nbuiltin_interfaces/Time clock\n"
    };
}

/// `rosgraph_msgs/msg/Clock`, the message of `/clock`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Clock {
    /// The simulated time.
    pub clock: Time,
}
ros_message!(Clock, "rosgraph_msgs", "Clock", def_clock,
    "builtin_interfaces/Time" => def_time);
