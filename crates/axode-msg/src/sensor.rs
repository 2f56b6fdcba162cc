//! `sensor_msgs`.

use super::ros_message;
use super::std::{def_header, def_time, Header};
use serde::{Deserialize, Serialize};

macro_rules! def_joint_state {
    () => {
        "# State of a set of joints: each array is empty or as long as name.\nstd_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n"
    };
}
macro_rules! def_compressed_image {
    () => {
        "# A compressed image.\nstd_msgs/Header header\nstring format\nuint8[] data\n"
    };
}
pub(crate) use def_compressed_image;

/// `sensor_msgs/msg/JointState`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    /// Stamp and frame.
    pub header: Header,
    /// Joint names.
    pub name: Vec<String>,
    /// Positions (rad or m), empty or one per name.
    pub position: Vec<f64>,
    /// Velocities, empty or one per name.
    pub velocity: Vec<f64>,
    /// Efforts, empty or one per name.
    pub effort: Vec<f64>,
}
ros_message!(JointState, "sensor_msgs", "JointState", def_joint_state,
    "std_msgs/Header" => def_header,
    "builtin_interfaces/Time" => def_time);

/// `sensor_msgs/msg/CompressedImage` (only as `Marker::texture`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CompressedImage {
    /// Stamp and frame.
    pub header: Header,
    /// `jpeg`, `png`, ...
    pub format: String,
    /// The compressed bytes.
    pub data: Vec<u8>,
}
ros_message!(CompressedImage, "sensor_msgs", "CompressedImage", def_compressed_image,
    "std_msgs/Header" => def_header,
    "builtin_interfaces/Time" => def_time);
