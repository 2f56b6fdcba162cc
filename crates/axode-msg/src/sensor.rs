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

impl crate::cdr::CdrEncode for JointState {
    /// The body `to_cdr` writes after its encapsulation header, byte for byte (a test
    /// compares them): the node forwards the JointStates it takes to the logger with it
    /// ([`crate::cdr::Encoded`], no allocation once the buffer has grown).
    fn encode(&self, w: &mut crate::cdr::CdrWriter) {
        self.header.encode(w);
        w.u32(self.name.len() as u32);
        for n in &self.name {
            w.str(n);
        }
        for v in [&self.position, &self.velocity, &self.effort] {
            w.u32(v.len() as u32);
            for x in v.iter() {
                w.f64s([*x]);
            }
        }
    }
}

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cdr::Encoded;
    use crate::std::Time;

    #[test]
    fn joint_state_encoding_is_serdes_byte_for_byte() {
        let full = JointState {
            header: Header {
                stamp: Time {
                    sec: 7,
                    nanosec: 123,
                },
                frame_id: "odd".into(),
            },
            name: vec!["a".into(), "bcd".into(), "efghi".into()],
            position: vec![0.1, -2.5, 1e-300],
            velocity: vec![3.0, f64::MAX, -0.0],
            effort: vec![],
        };
        let mut cases = vec![full.clone(), JointState::default()];
        for frame_id in ["", "x", "xy", "xyz"] {
            let mut js = full.clone();
            js.header.frame_id = frame_id.into();
            js.velocity.clear();
            js.effort = vec![1.0; 3];
            cases.push(js);
        }
        let mut enc = Encoded::default();
        for js in &cases {
            enc.encode(js);
            let serde = crate::to_cdr(js).unwrap();
            assert_eq!(enc.body(), &serde[4..], "{js:?}");
            assert_eq!(&crate::from_cdr::<JointState>(&serde).unwrap(), js);
        }
    }
}
