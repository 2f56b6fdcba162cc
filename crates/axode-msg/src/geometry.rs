//! `geometry_msgs`.

use super::ros_message;
use super::std::{def_header, def_time, Header};
use serde::{Deserialize, Serialize};

macro_rules! def_point {
    () => {
        "# A position in free space.\nfloat64 x\nfloat64 y\nfloat64 z\n"
    };
}
macro_rules! def_vector3 {
    () => {
        "# A vector in free space (a direction, a velocity).\nfloat64 x\nfloat64 y\nfloat64 z\n"
    };
}
macro_rules! def_quaternion {
    () => {
        "# An orientation as a unit quaternion.\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
    };
}
macro_rules! def_pose {
    () => {
        "# A position and an orientation.\ngeometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n"
    };
}
macro_rules! def_twist {
    () => {
        "# Velocity in free space: linear and angular parts.\ngeometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n"
    };
}
macro_rules! def_twist_stamped {
    () => {
        "# A twist with a reference frame and a time stamp.\nstd_msgs/Header header\ngeometry_msgs/Twist twist\n"
    };
}
pub(crate) use def_point;
pub(crate) use def_pose;
pub(crate) use def_quaternion;
pub(crate) use def_twist;
pub(crate) use def_vector3;

/// `geometry_msgs/msg/Point`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}
ros_message!(Point, "geometry_msgs", "Point", def_point);

/// `geometry_msgs/msg/Vector3`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}
ros_message!(Vector3, "geometry_msgs", "Vector3", def_vector3);

/// `geometry_msgs/msg/Quaternion` (default: identity).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}
ros_message!(Quaternion, "geometry_msgs", "Quaternion", def_quaternion);

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

/// `geometry_msgs/msg/Pose`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position.
    pub position: Point,
    /// Orientation.
    pub orientation: Quaternion,
}
ros_message!(Pose, "geometry_msgs", "Pose", def_pose,
    "geometry_msgs/Point" => def_point,
    "geometry_msgs/Quaternion" => def_quaternion);

/// `geometry_msgs/msg/Twist`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    /// Linear velocity.
    pub linear: Vector3,
    /// Angular velocity.
    pub angular: Vector3,
}
ros_message!(Twist, "geometry_msgs", "Twist", def_twist, "geometry_msgs/Vector3" => def_vector3);

/// `geometry_msgs/msg/TwistStamped`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TwistStamped {
    /// Stamp and frame.
    pub header: Header,
    /// The twist.
    pub twist: Twist,
}
ros_message!(TwistStamped, "geometry_msgs", "TwistStamped", def_twist_stamped,
    "std_msgs/Header" => def_header,
    "builtin_interfaces/Time" => def_time,
    "geometry_msgs/Twist" => def_twist,
    "geometry_msgs/Vector3" => def_vector3);

impl From<axode_core::math::Vec3> for Point {
    fn from(v: axode_core::math::Vec3) -> Self {
        Point {
            x: v.x,
            y: v.y,
            z: v.z,
        }
    }
}

impl From<axode_core::math::Vec3> for Vector3 {
    fn from(v: axode_core::math::Vec3) -> Self {
        Vector3 {
            x: v.x,
            y: v.y,
            z: v.z,
        }
    }
}

impl From<axode_core::screw::Twist> for Twist {
    /// `[w; v_O]` to `{linear: v_O, angular: w}`.
    fn from(t: axode_core::screw::Twist) -> Self {
        Twist {
            linear: t.v.into(),
            angular: t.w.into(),
        }
    }
}
