//! `builtin_interfaces` and `std_msgs`.

use super::ros_message;
use serde::{Deserialize, Serialize};

macro_rules! def_time {
    () => {
        "# Time since the epoch (ROS time): seconds plus nanoseconds in [0, 1e9).\nint32 sec\nuint32 nanosec\n"
    };
}
macro_rules! def_duration {
    () => {
        "# A span of time: seconds plus nanoseconds in [0, 1e9).\nint32 sec\nuint32 nanosec\n"
    };
}
macro_rules! def_header {
    () => {
        "# Stamp and coordinate frame of data.\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
    };
}
macro_rules! def_color_rgba {
    () => {
        "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n"
    };
}
pub(crate) use def_color_rgba;
pub(crate) use def_duration;
pub(crate) use def_header;
pub(crate) use def_time;

/// `builtin_interfaces/msg/Time`.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, `0..1e9`.
    pub nanosec: u32,
}
ros_message!(Time, "builtin_interfaces", "Time", def_time);

impl Time {
    /// Seconds as a float.
    pub fn as_secs_f64(&self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }

    /// From nanoseconds since the epoch (saturating at the i32 range of seconds).
    pub fn from_nanos(ns: i128) -> Self {
        let sec = ns.div_euclid(1_000_000_000);
        let nanosec = ns.rem_euclid(1_000_000_000) as u32;
        Time {
            sec: sec.clamp(i32::MIN as i128, i32::MAX as i128) as i32,
            nanosec,
        }
    }

    /// The system clock now.
    pub fn now() -> Self {
        let d = ::std::time::SystemTime::now()
            .duration_since(::std::time::UNIX_EPOCH)
            .unwrap_or_default();
        Time::from_nanos(d.as_nanos() as i128)
    }
}

/// `builtin_interfaces/msg/Duration`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Duration {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, `0..1e9`.
    pub nanosec: u32,
}
ros_message!(Duration, "builtin_interfaces", "Duration", def_duration);

/// `std_msgs/msg/Header`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Header {
    /// Acquisition time.
    pub stamp: Time,
    /// Coordinate frame.
    pub frame_id: String,
}
ros_message!(Header, "std_msgs", "Header", def_header, "builtin_interfaces/Time" => def_time);

impl Header {
    /// Sets the stamp and the frame, the frame in the header's own buffer (no allocation
    /// once it is long enough: a header refilled for every message).
    pub fn set(&mut self, stamp: Time, frame_id: &str) {
        self.stamp = stamp;
        super::set_str(&mut self.frame_id, frame_id);
    }
}

/// `std_msgs/msg/ColorRGBA`, components in `[0, 1]`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ColorRGBA {
    /// Red.
    pub r: f32,
    /// Green.
    pub g: f32,
    /// Blue.
    pub b: f32,
    /// Alpha (opacity).
    pub a: f32,
}
ros_message!(ColorRGBA, "std_msgs", "ColorRGBA", def_color_rgba);

impl ColorRGBA {
    /// A colour from its components.
    pub const fn new(r: f32, g: f32, b: f32, a: f32) -> Self {
        ColorRGBA { r, g, b, a }
    }
}

macro_rules! def_string {
    () => {
        "string data\n"
    };
}

/// `std_msgs/msg/String` (the `/robot_description` topic).
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct RosString {
    /// The text.
    pub data: String,
}
ros_message!(RosString, "std_msgs", "String", def_string);
